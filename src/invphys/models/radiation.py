r"""Thermal radiation: Planck, Stefan–Boltzmann, camera bands and observation models.

Pure :mod:`jax.numpy` physics (layer 1, docs/physics.md §1): SI units (K, m, W m⁻²,
W m⁻² sr⁻¹), constants from :mod:`invphys.constants` (CODATA 2018). Every function
broadcasts over its inputs (``*batch``) and is ``jit``-, ``vmap``- and ``grad``-safe.
Value checks (negative absolute temperature, emissivity outside [0, 1], ...) run only on
concrete inputs and raise :class:`ValueError`; inside compiled code they are no-ops.

A thermal camera measures band radiance, not temperature:
:func:`band_radiance` integrates Planck's law over the camera band (default 7.5–13 µm,
the paper's FLIR SC2000 microbolometer) with fixed Gauss–Legendre nodes, and
:func:`brightness_temperature` inverts it (a monotone 1-D root find, differentiated by
the implicit-function theorem).
"""

from __future__ import annotations

import functools

import jax
import jax.core  # jax imports it, but pyright only sees submodules imported by name
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from invphys.constants import BOLTZMANN, PLANCK, SPEED_OF_LIGHT, STEFAN_BOLTZMANN
from invphys.internal._validation import check_in_range, check_positive

__all__ = [
    "DEFAULT_BAND",
    "planck_spectral_radiance",
    "planck_energy_density",
    "blackbody_exitance",
    "greybody_exitance",
    "band_radiance",
    "band_radiance_derivative",
    "brightness_temperature",
    "pyrgeometer_longwave_up",
    "camera_band_radiance",
    "camera_temperature_to_band_radiance",
    "reinterpret_camera_temperature",
]

#: jaxtyping shape annotations (aliases keep ruff's F722 away from the shape strings).
BatchIn = Float[ArrayLike, "*batch"]
BatchOut = Float[Array, "*batch"]

#: Default camera band [m]: 7.5–13 µm, the long-wave window of uncooled microbolometers
#: (the paper's FLIR SC2000).
DEFAULT_BAND: tuple[float, float] = (7.5e-6, 13e-6)

#: Gauss–Legendre nodes for band integrals. 64 nodes integrate Planck's law over
#: 7.5–13 µm to < 1e-12 relative from 100 K to 6000 K (checked against
#: scipy.integrate.quad in tests/models/test_radiation.py); the requirement is 1e-8.
_N_NODES = 64

_C1 = 2.0 * PLANCK * SPEED_OF_LIGHT**2  # first radiation constant for radiance [W m² sr⁻¹]
_C2 = PLANCK * SPEED_OF_LIGHT / BOLTZMANN  # second radiation constant [m K]


def _check_temperature(x, name: str) -> None:
    check_positive(x, name, "K")


def _check_emissivity(x, name: str = "emissivity") -> None:
    check_in_range(x, name, 0.0, 1.0, "(fraction)")


def _check_band(band) -> tuple[float, float]:
    try:
        lo, hi = (float(b) for b in band)
    except (TypeError, ValueError):
        raise ValueError(
            f"band must be a pair of wavelengths (lower, upper) in metres; got {band!r}"
        ) from None
    if not (0.0 < lo < hi):
        raise ValueError(
            f"band must satisfy 0 < lower < upper (metres, e.g. (7.5e-6, 13e-6)); got {band!r}"
        )
    return lo, hi


def _planck(wavelength, temperature):
    """B_λ in a form that neither overflows nor gives NaN gradients for large c₂/(λT)."""
    x = _C2 / (wavelength * temperature)
    # exp(-x) / (1 - exp(-x)) = 1 / (exp(x) - 1), finite for any x > 0
    return _C1 / wavelength**5 * jnp.exp(-x) / (-jnp.expm1(-x))


def _planck_dT(wavelength, temperature):
    """∂B_λ/∂T, in the same overflow-free form."""
    x = _C2 / (wavelength * temperature)
    em = jnp.exp(-x)
    return _C1 / wavelength**5 * (x / temperature) * em / jnp.expm1(-x) ** 2


def planck_spectral_radiance(wavelength: BatchIn, temperature: BatchIn) -> BatchOut:
    r"""Spectral radiance of a black body (Planck's law), per unit wavelength.

    Parameters
    ----------
    wavelength
        Wavelength in vacuum λ. [m]
    temperature
        Absolute temperature T. [K]

    Returns
    -------
    Spectral radiance :math:`B_\lambda(T)`. [W m⁻² sr⁻¹ m⁻¹]

    Notes
    -----
    docs/physics.md §1.2; CODATA 2018 constants:

    .. math:: B_\lambda(T) = \frac{2hc^2}{\lambda^5}\,\frac{1}{e^{hc/(\lambda k_B T)} - 1}

    Evaluated as :math:`e^{-x}/(1 - e^{-x})`, :math:`x = hc/(\lambda k_B T)`, which
    neither overflows nor gives NaN gradients at short wavelengths and low temperatures.
    The paper's η_λ is the spectral energy density (:func:`planck_energy_density`).

    References
    ----------
    .. [1] M. Planck, "Ueber das Gesetz der Energieverteilung im Normalspectrum,"
       Ann. Phys., vol. 309, no. 3, pp. 553-563, 1901, doi:10.1002/andp.19013090310.

    Examples
    --------
    >>> round(float(planck_spectral_radiance(10e-6, 300.0)) * 1e-6, 3)  # W m⁻² sr⁻¹ µm⁻¹
    9.924
    """
    check_positive(wavelength, "wavelength", "m")
    _check_temperature(temperature, "temperature")
    lam = jnp.asarray(wavelength, dtype=float)
    T = jnp.asarray(temperature, dtype=float)
    return _planck(lam, T)


def planck_energy_density(wavelength: BatchIn, temperature: BatchIn) -> BatchOut:
    r"""Spectral energy density of black-body radiation, per unit wavelength.

    Parameters
    ----------
    wavelength
        Wavelength in vacuum λ. [m]
    temperature
        Absolute temperature T. [K]

    Returns
    -------
    Spectral energy density :math:`\eta_\lambda(T)`. [J m⁻³ m⁻¹]

    Notes
    -----
    The paper's η_λ (docs/physics.md §1.2):

    .. math:: \eta_\lambda = \frac{8\pi hc}{\lambda^5}\,\frac{1}{e^{hc/(\lambda k_B T)} - 1}
              = \frac{4\pi}{c}\,B_\lambda(T)

    Examples
    --------
    >>> round(float(planck_energy_density(10e-6, 300.0)), 3)
    0.416
    """
    return (4.0 * np.pi / SPEED_OF_LIGHT) * planck_spectral_radiance(wavelength, temperature)


def blackbody_exitance(temperature: BatchIn) -> BatchOut:
    r"""Radiant exitance of a black body (Stefan–Boltzmann law).

    Parameters
    ----------
    temperature
        Absolute temperature T. [K]

    Returns
    -------
    :math:`E_b = \sigma T^4`, hemispherical, all wavelengths. [W m⁻²]

    Notes
    -----
    The paper's eq. 6, with CODATA 2018 σ = 5.670374419e-8 W m⁻² K⁻⁴ (the paper's
    5.669e-8 is an old rounded value). :math:`\pi\int B_\lambda\,d\lambda = \sigma T^4`.

    Examples
    --------
    >>> round(float(blackbody_exitance(300.0)), 2)
    459.3
    """
    _check_temperature(temperature, "temperature")
    T = jnp.asarray(temperature, dtype=float)
    return STEFAN_BOLTZMANN * T**4


def greybody_exitance(temperature: BatchIn, emissivity: BatchIn) -> BatchOut:
    r"""Radiant exitance of a grey body.

    Parameters
    ----------
    temperature
        Absolute temperature T. [K]
    emissivity
        Broadband (hemispherical) emissivity ε in [0, 1]. [1]

    Returns
    -------
    :math:`\varepsilon\sigma T^4`. [W m⁻²]

    Notes
    -----
    docs/physics.md §1.3 (eq. 6 with a grey emissivity; Kirchhoff, eq. 7: α = ε).

    Examples
    --------
    >>> round(float(greybody_exitance(300.0, 0.95)), 2)
    436.34
    """
    _check_emissivity(emissivity)
    return jnp.asarray(emissivity, dtype=float) * blackbody_exitance(temperature)


@functools.lru_cache(maxsize=8)
def _gauss_legendre(lo: float, hi: float, n: int = _N_NODES):
    t, w = np.polynomial.legendre.leggauss(n)
    half = 0.5 * (hi - lo)
    return half * t + 0.5 * (hi + lo), half * w


def _band_integral(integrand, temperature, band):
    lo, hi = _check_band(band)
    nodes, weights = _gauss_legendre(lo, hi)
    T = jnp.asarray(temperature, dtype=float)
    shape = (1,) * T.ndim + (nodes.size,)  # explicit broadcast (rank promotion raises)
    lam = jnp.asarray(nodes).reshape(shape)
    w = jnp.asarray(weights).reshape(shape)
    return jnp.sum(w * integrand(lam, T[..., None]), axis=-1)


def band_radiance(temperature: BatchIn, band: tuple[float, float] = DEFAULT_BAND) -> BatchOut:
    r"""Black-body radiance integrated over a camera band.

    Parameters
    ----------
    temperature
        Absolute temperature T. [K]
    band
        ``(lower, upper)`` wavelengths of the band (static Python floats). [m]

    Returns
    -------
    :math:`L_{band}(T) = \int_{\lambda_1}^{\lambda_2} B_\lambda(T)\,d\lambda`.
    [W m⁻² sr⁻¹]

    Notes
    -----
    docs/physics.md §1.5. A flat (unit) spectral response over the band is assumed; a camera's
    measured response curve would weight the integrand. Integrated with 64 fixed
    Gauss–Legendre nodes (relative error < 1e-12 from 100 K to 6000 K on 7.5–13 µm),
    so the function is smooth in T and costs 64 Planck evaluations per value.

    Examples
    --------
    >>> round(float(band_radiance(300.0)), 3)
    51.477
    """
    _check_temperature(temperature, "temperature")
    return _band_integral(_planck, temperature, band)


def band_radiance_derivative(
    temperature: BatchIn, band: tuple[float, float] = DEFAULT_BAND
) -> BatchOut:
    r"""Temperature derivative of the band radiance, :math:`dL_{band}/dT`.

    Parameters
    ----------
    temperature
        Absolute temperature T. [K]
    band
        ``(lower, upper)`` wavelengths of the band. [m]

    Returns
    -------
    :math:`\int_{\lambda_1}^{\lambda_2} \partial B_\lambda/\partial T\,d\lambda`
    (analytic integrand, same quadrature as :func:`band_radiance`). [W m⁻² sr⁻¹ K⁻¹]

    Examples
    --------
    >>> round(float(band_radiance_derivative(300.0)), 4)
    0.8327
    """
    _check_temperature(temperature, "temperature")
    return _band_integral(_planck_dT, temperature, band)


def _log_band_radiance_and_slope(temperature, band):
    """ln L_band(T) and d ln L_band / d ln T, in log space (no underflow at any T)."""
    lo, hi = band
    nodes, weights = _gauss_legendre(lo, hi)
    T = jnp.asarray(temperature, dtype=float)
    shape = (1,) * T.ndim + (nodes.size,)
    lam = jnp.asarray(nodes).reshape(shape)
    log_w = jnp.log(jnp.asarray(weights)).reshape(shape)
    x = _C2 / (lam * T[..., None])
    one_minus = -jnp.expm1(-x)  # 1 − e^{−x} > 0
    log_b = np.log(_C1) - 5.0 * jnp.log(lam) - x - jnp.log(one_minus)
    a = log_w + log_b
    log_L = jax.scipy.special.logsumexp(a, axis=-1)
    p = jnp.exp(a - log_L[..., None])  # each node's share of the band radiance
    # d ln B_λ / d ln T = x / (1 − e^{−x}) ≥ 1, so the slope is ≥ 1 as well
    slope = jnp.sum(p * x / one_minus, axis=-1)
    return log_L, slope


def _brightness_initial_guess(log_radiance, lo, hi):
    """Invert Planck's law at the band centre for the mean spectral radiance (in logs)."""
    lam = 0.5 * (lo + hi)
    z = np.log(_C1) - 5.0 * np.log(lam) - (log_radiance - np.log(hi - lo))
    return jnp.clip(_C2 / (lam * jnp.logaddexp(0.0, z)), 1.0, 1e6)  # logaddexp(0, z) = ln(1 + e^z)


#: Newton steps in (ln T, ln L): each step is clipped to a factor e in T, so a start
#: 100× off needs 5 steps before quadratic convergence sets in.
_NEWTON_STEPS = 16
#: Floor on the radiance inside the solve [W m⁻² sr⁻¹] (non-positive input in a trace).
_MIN_RADIANCE = 1e-300


@functools.partial(jax.custom_jvp, nondiff_argnums=(1,))
def _brightness_temperature(radiance, band):
    lo, hi = band
    log_target = jnp.log(jnp.maximum(radiance, _MIN_RADIANCE))
    v0 = jnp.log(_brightness_initial_guess(log_target, lo, hi))

    def step(_, v):
        log_L, slope = _log_band_radiance_and_slope(jnp.exp(v), band)
        return v - jnp.clip((log_L - log_target) / jnp.maximum(slope, 1.0), -1.0, 1.0)

    return jnp.exp(jax.lax.fori_loop(0, _NEWTON_STEPS, step, v0))


@_brightness_temperature.defjvp
def _brightness_temperature_jvp(band, primals, tangents):
    (radiance,) = primals
    (dradiance,) = tangents
    T = _brightness_temperature(radiance, band)
    # implicit-function theorem: L(T) = radiance  ⇒  dT = dL / L'(T), with
    # L'(T) = L · (d ln L/d ln T) / T evaluated at the solution
    _, slope = _log_band_radiance_and_slope(T, band)
    L = jnp.maximum(radiance, _MIN_RADIANCE)
    return T, dradiance * T / (jnp.maximum(slope, 1.0) * L)


def brightness_temperature(radiance: BatchIn, band: tuple[float, float] = DEFAULT_BAND) -> BatchOut:
    r"""Brightness temperature: the black-body temperature with the given band radiance.

    Parameters
    ----------
    radiance
        Band radiance :math:`L_{band}` (> 0). [W m⁻² sr⁻¹]
    band
        ``(lower, upper)`` wavelengths of the band (static Python floats). [m]

    Returns
    -------
    T such that ``band_radiance(T, band) == radiance``. [K]

    Notes
    -----
    The inverse of :func:`band_radiance` (docs/physics.md §1.5), a monotone 1-D root find:
    a start from Planck's law inverted at the band centre, then 16 Newton steps on
    :math:`\ln L` against :math:`\ln T` (computed in log space, so nothing underflows at
    low temperatures; each step clipped to a factor e), with the analytic slope
    :math:`d\ln L/d\ln T \ge 1`. The round trip is exact to ~1e-12 relative from 30 K to
    6000 K on thermal and visible bands. It is differentiated by the
    implicit-function theorem, :math:`dT/dL = 1/L'(T)` (a ``jax.custom_jvp``), not by
    unrolling the iterations, and is safe under ``jit``, ``vmap`` and ``grad``.
    Non-positive radiance is rejected for concrete input; inside a trace it is floored
    at 1e-300 W m⁻² sr⁻¹ (returning a very low temperature, never NaN).

    Examples
    --------
    >>> round(float(brightness_temperature(band_radiance(300.0))), 9)
    300.0
    """
    check_positive(radiance, "radiance", "W m⁻² sr⁻¹")
    band = _check_band(band)
    return _brightness_temperature(jnp.asarray(radiance, dtype=float), band)


def pyrgeometer_longwave_up(
    surface_temperature: BatchIn, emissivity: BatchIn, longwave_down: BatchIn
) -> BatchOut:
    r"""Upwelling long-wave seen by a downward-looking broadband pyrgeometer.

    Parameters
    ----------
    surface_temperature
        Surface temperature :math:`T_s`. [K]
    emissivity
        Broadband emissivity ε of the (opaque, grey) surface. [1]
    longwave_down
        Downwelling sky long-wave LW↓ (reflected with 1 − ε). [W m⁻²]

    Returns
    -------
    :math:`LW_\uparrow = \varepsilon\sigma T_s^4 + (1 - \varepsilon)\,LW_\downarrow`
    (e.g. SURFRAD ``uw_ir``). [W m⁻²]

    Notes
    -----
    docs/physics.md §1.6 (Kirchhoff, eq. 7: opaque grey body, ρ = 1 − ε).

    Examples
    --------
    >>> round(float(pyrgeometer_longwave_up(270.0, 0.97, 180.0)), 2)
    297.71
    """
    _check_emissivity(emissivity)
    eps = jnp.asarray(emissivity, dtype=float)
    return greybody_exitance(surface_temperature, emissivity) + (1.0 - eps) * jnp.asarray(
        longwave_down, dtype=float
    )


def camera_band_radiance(
    surface_temperature: BatchIn,
    emissivity: BatchIn,
    reflected_temperature: BatchIn,
    path_transmittance: BatchIn = 1.0,
    path_temperature: BatchIn | None = None,
    band: tuple[float, float] = DEFAULT_BAND,
) -> BatchOut:
    r"""Band radiance reaching a thermal camera from an opaque grey surface.

    Parameters
    ----------
    surface_temperature
        Surface temperature :math:`T_s`. [K]
    emissivity
        In-band emissivity ε of the surface. [1]
    reflected_temperature
        Effective temperature of the surroundings reflected by the surface,
        :math:`T_{refl}` (a cold sky for an upward-facing surface). [K]
    path_transmittance
        In-band transmittance :math:`\tau_p` of the air path to the camera. [1]
    path_temperature
        Temperature of the air path :math:`T_{path}` (usually the air temperature).
        [K] ``None`` (only valid with ``path_transmittance = 1``) omits the path
        emission.
    band
        ``(lower, upper)`` wavelengths of the camera band. [m]

    Returns
    -------
    Band radiance at the camera. [W m⁻² sr⁻¹]

    Notes
    -----
    docs/physics.md §1.7:

    .. math:: L_{obs} = \tau_p\,[\varepsilon L(T_s) + (1 - \varepsilon) L(T_{refl})]
              + (1 - \tau_p)\,L(T_{path})

    with :math:`L` = :func:`band_radiance`. Fitting in radiance space keeps ε and
    :math:`T_s` from being confounded by a camera's pre-assumed ε.

    Examples
    --------
    >>> L = camera_band_radiance(300.0, 0.95, 250.0)
    >>> round(float(brightness_temperature(L)), 2)  # what a camera set to ε = 1 reports
    298.08
    """
    _check_emissivity(emissivity)
    check_in_range(path_transmittance, "path_transmittance", 0.0, 1.0, "(fraction)")
    _check_temperature(reflected_temperature, "reflected_temperature")
    eps = jnp.asarray(emissivity, dtype=float)
    tau = jnp.asarray(path_transmittance, dtype=float)
    surface = eps * band_radiance(surface_temperature, band) + (1.0 - eps) * band_radiance(
        reflected_temperature, band
    )
    if path_temperature is None:
        if not isinstance(tau, jax.core.Tracer) and np.any(np.asarray(tau) != 1.0):
            raise ValueError(
                "path_temperature is required when path_transmittance < 1 "
                f"(got path_transmittance={np.asarray(tau)!s}); pass e.g. the air temperature [K]"
            )
        return tau * surface
    _check_temperature(path_temperature, "path_temperature")
    return tau * surface + (1.0 - tau) * band_radiance(path_temperature, band)


def camera_temperature_to_band_radiance(
    camera_temperature: BatchIn,
    assumed_emissivity: BatchIn,
    assumed_reflected_temperature: BatchIn,
    band: tuple[float, float] = DEFAULT_BAND,
) -> BatchOut:
    r"""Recover the band radiance a camera saw from the temperature it reported.

    Parameters
    ----------
    camera_temperature
        Temperature the camera reported, :math:`T_{cam}`. [K]
    assumed_emissivity
        Emissivity set in the camera when it converted radiance to temperature. [1]
    assumed_reflected_temperature
        Reflected (background) temperature set in the camera. [K]
    band
        ``(lower, upper)`` wavelengths of the camera band. [m]

    Returns
    -------
    The band radiance that the camera's conversion maps to :math:`T_{cam}`.
    [W m⁻² sr⁻¹]

    Notes
    -----
    A camera solves :math:`L_{obs} = \varepsilon_{cam} L(T_{cam}) + (1 - \varepsilon_{cam})
    L(T_{refl,cam})` for :math:`T_{cam}` (docs/physics.md §1.7), so
    the same expression gives back :math:`L_{obs}`. (Path corrections set in the camera
    are not modelled; with a camera's distance/humidity correction switched off the
    path is part of :math:`L_{obs}`.)

    Examples
    --------
    >>> round(float(camera_temperature_to_band_radiance(300.0, 1.0, 250.0)), 3)
    51.477
    """
    _check_emissivity(assumed_emissivity, "assumed_emissivity")
    _check_temperature(camera_temperature, "camera_temperature")
    _check_temperature(assumed_reflected_temperature, "assumed_reflected_temperature")
    eps = jnp.asarray(assumed_emissivity, dtype=float)
    return eps * band_radiance(camera_temperature, band) + (1.0 - eps) * band_radiance(
        assumed_reflected_temperature, band
    )


def reinterpret_camera_temperature(
    camera_temperature: BatchIn,
    assumed_emissivity: BatchIn,
    assumed_reflected_temperature: BatchIn,
    emissivity: BatchIn,
    reflected_temperature: BatchIn,
    band: tuple[float, float] = DEFAULT_BAND,
) -> BatchOut:
    r"""Surface temperature implied by a camera reading under another emissivity.

    Parameters
    ----------
    camera_temperature
        Temperature the camera reported. [K]
    assumed_emissivity
        Emissivity set in the camera. [1]
    assumed_reflected_temperature
        Reflected temperature set in the camera. [K]
    emissivity
        The model's in-band emissivity ε of the surface (> 0). [1]
    reflected_temperature
        The model's reflected temperature. [K]
    band
        ``(lower, upper)`` wavelengths of the camera band. [m]

    Returns
    -------
    Surface temperature :math:`T_s` with
    :math:`\varepsilon L(T_s) + (1 - \varepsilon) L(T_{refl}) = L_{obs}`. [K]

    Notes
    -----
    docs/physics.md §1.7: recover :math:`L_{obs}` (:func:`camera_temperature_to_band_radiance`),
    then :math:`T_s = L^{-1}\{[L_{obs} - (1 - \varepsilon) L(T_{refl})]/\varepsilon\}`
    (:func:`brightness_temperature`). If the reflected part exceeds what the camera saw
    (no physical solution) the result is a very low temperature, never NaN.

    Examples
    --------
    >>> # camera set to ε = 1 reports 298.08 K; the surface has ε = 0.95 under a 250 K sky
    >>> round(float(reinterpret_camera_temperature(298.08, 1.0, 250.0, 0.95, 250.0)), 1)
    300.0
    """
    _check_emissivity(emissivity)
    check_positive(emissivity, "emissivity", "(fraction)")
    _check_temperature(reflected_temperature, "reflected_temperature")
    L_obs = camera_temperature_to_band_radiance(
        camera_temperature, assumed_emissivity, assumed_reflected_temperature, band
    )
    eps = jnp.asarray(emissivity, dtype=float)
    L_surface = (L_obs - (1.0 - eps) * band_radiance(reflected_temperature, band)) / eps
    return _brightness_temperature(jnp.maximum(L_surface, _MIN_RADIANCE), _check_band(band))
