r"""Surface energy balance and the time series of surface temperature (docs/physics.md §6).

Pure JAX physics (layer 1), SI units. At every time step the surface temperature T_s
solves

.. math::
    (1 - a)\,E_\mathrm{SW} + \varepsilon E_{\mathrm{LW}\downarrow}
    = \varepsilon\sigma T_s^4 + h(T_s)\,(T_s - T_a) + E_\mathrm{cd}(T_s)
      \;[+\;LE(T_s) + C_s (T_s - T_s^{-})/\Delta t]

(absorbed = radiated + convected + conducted [+ latent + storage]; Figure 3 of the paper).
The left side does not depend on T_s and the right side increases with it, so one
safeguarded Newton solve from the previous step's T_s converges in a few iterations.

Contents:

- :func:`energy_balance_residual` — absorbed minus lost, for given fluxes;
- :func:`latent_heat_flux` — the bulk latent-heat flux of §6 (moisture availability β);
- :func:`solve_surface_temperature` — a safeguarded Newton solve (a fixed count, then more
  only while the steps are large) of any monotone scalar balance, differentiated by the
  implicit-function theorem (:func:`jax.custom_jvp`), not by unrolling;
- :class:`Drivers`, :class:`ThermalResult`, :class:`ThermalModel` — the configured model
  (static choices) and its :meth:`ThermalModel.simulate` (:func:`jax.lax.scan` over time;
  batch surfaces or pixels with :func:`jax.vmap`), and the plain-function form
  :func:`simulate`.

The conduction term of every option is affine in T_s over a step (g₀ + g₁ T_s): a fixed
R-value, the exact-exponential interior node, the semi-infinite node, and the implicit
multi-layer slab all reduce to that, which keeps the per-step root problem scalar. Each is
a component implementing :class:`~invphys.models.conduction.AbstractConduction`
(:class:`~invphys.models.conduction.InteriorNode`,
:class:`~invphys.models.conduction.SemiInfinite`, :class:`~invphys.models.conduction.RValue`,
:class:`~invphys.models.conduction.Slab`, re-exported here); ``ThermalModel(conduction=...)``
takes one, or its string shorthand, and :meth:`ThermalModel.simulate` runs one
:func:`jax.lax.scan` that calls its ``flux_coefficients`` and ``advance``. Convection is
the same: each option is a component implementing
:class:`~invphys.models.convection.AbstractConvection`
(:class:`~invphys.models.convection.FlatPlate`,
:class:`~invphys.models.convection.SimpleConvection`,
:class:`~invphys.models.convection.ForcedOnly`, re-exported here), whose ``precompute``
hoists the part of h that does not depend on T_s out of the time loop and whose
``coefficient`` gives h in every Newton iteration; ``ThermalModel(convection=...)`` takes
one, or its string shorthand.

Tilted surfaces: pass the plane-of-array irradiance, computed by the caller with
:func:`invphys.models.solar.irradiance_tilted` (docs/physics.md §3.4), as
``Drivers.shortwave`` (and its beam part as ``Drivers.shortwave_direct`` when shading is
on), and the long-wave incident on the plane as ``Drivers.longwave_down``.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import Any, NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Float

from invphys.constants import (
    DIURNAL_PERIOD,
    LATENT_HEAT_VAPORISATION,
    SPECIFIC_HEAT_AIR,
    STANDARD_PRESSURE,
    STEFAN_BOLTZMANN,
)
from invphys.internal._validation import (
    _concrete,
    check_finite,
    check_in_range,
    check_positive,
)
from invphys.models import conduction as _cd
from invphys.models.conduction import (
    AbstractConduction,
    InteriorNode,
    RValue,
    SemiInfinite,
    Slab,
    SoilColumn,
)
from invphys.models.convection import (
    AbstractConvection,
    FlatPlate,
    ForcedOnly,
    MoninObukhov,
    SimpleConvection,
)
from invphys.models.solar import (
    saturation_vapour_pressure,
    specific_humidity,
    vapour_pressure,
)

__all__ = [
    "AbstractConduction",
    "InteriorNode",
    "SemiInfinite",
    "RValue",
    "Slab",
    "SoilColumn",
    "AbstractConvection",
    "FlatPlate",
    "SimpleConvection",
    "ForcedOnly",
    "MoninObukhov",
    "CONDUCTION_MODELS",
    "CONVECTION_MODELS",
    "Drivers",
    "ThermalResult",
    "ThermalModel",
    "ALBEDO_MODELS",
    "ZENITH_ALBEDO_STRENGTH",
    "zenith_albedo",
    "surface_albedo",
    "energy_balance_residual",
    "latent_heat_flux",
    "solve_surface_temperature",
    "simulate",
]

BatchIn = Float[ArrayLike, "*batch"]
BatchOut = Float[Array, "*batch"]


def _slab_from_model(model: ThermalModel) -> Slab:
    return Slab(
        bottom=model.slab_bottom,
        thickness=model.slab_thickness,
        n_cells=model.slab_n_cells,
        cells_per_skin_depth=model.slab_cells_per_skin_depth,
        growth=model.slab_growth,
        skin_depths=model.slab_skin_depths,
        period=model.period,
    )


#: The string shorthands of ``ThermalModel(conduction=...)``: each name and the
#: component it stands for, built from the model's own fields (``period``, ``slab_*``).
_CONDUCTION_SHORTHANDS: Mapping[str, Callable[[ThermalModel], AbstractConduction]] = (
    MappingProxyType(
        {
            "interior_node": lambda model: InteriorNode(),
            "semi_infinite": lambda model: SemiInfinite(period=model.period),
            "r_value": lambda model: RValue(),
            "slab": _slab_from_model,
            "soil_column": lambda model: SoilColumn(period=model.period),
        }
    )
)
#: Conduction options of :class:`ThermalModel` (string shorthands of the components).
CONDUCTION_MODELS = tuple(_CONDUCTION_SHORTHANDS)
#: Initial-state options of :class:`ThermalModel` (``spin_up``).
SPIN_UP_MODES = ("none", "cyclic", "previous_day")

#: The string shorthands of ``ThermalModel(convection=...)``: each name and the component
#: it stands for, built from the model's own fields (``characteristic_length``, ``air``, ...).
_CONVECTION_SHORTHANDS: Mapping[str, Callable[[ThermalModel], AbstractConvection]] = (
    MappingProxyType(
        {
            "flat_plate": lambda model: FlatPlate(
                characteristic_length=model.characteristic_length,
                free_convection_length=model.free_convection_length,
                air=model.air,
                wind_speed_floor=model.wind_speed_floor,
                temperature_difference_floor=model.temperature_difference_floor,
            ),
            "simple": lambda model: SimpleConvection(
                characteristic_length=model.characteristic_length,
                wind_speed_floor=model.wind_speed_floor,
                temperature_difference_floor=model.temperature_difference_floor,
            ),
            "forced_only": lambda model: ForcedOnly(
                characteristic_length=model.characteristic_length,
                air=model.air,
                wind_speed_floor=model.wind_speed_floor,
            ),
            "monin_obukhov": lambda model: MoninObukhov(
                measurement_height=model.measurement_height,
                wind_speed_floor=model.wind_speed_floor,
            ),
        }
    )
)
#: Convection options of :class:`ThermalModel` (string shorthands of the components).
CONVECTION_MODELS = tuple(_CONVECTION_SHORTHANDS)
#: The fields of :class:`ThermalModel` the convection shorthands are built from.
_CONVECTION_FIELDS = (
    "characteristic_length",
    "free_convection_length",
    "air",
    "wind_speed_floor",
    "temperature_difference_floor",
    "measurement_height",
)

#: ISO 6946 interior surface resistance R_si = 0.13 m² K W⁻¹ as a film coefficient.
INTERIOR_FILM_COEFFICIENT = _cd.INTERIOR_FILM_COEFFICIENT
_INTERIOR_FILM_COEFFICIENT = INTERIOR_FILM_COEFFICIENT


def _f(x):
    return jnp.asarray(x, dtype=float)


# ---------------------------------------------------------------------------------------
# the balance and its pieces
# ---------------------------------------------------------------------------------------


def energy_balance_residual(
    surface_temperature: BatchIn,
    shortwave_absorbed: BatchIn,
    longwave_down: BatchIn,
    air_temperature: BatchIn,
    emissivity: BatchIn,
    heat_transfer_coefficient: BatchIn,
    conduction: BatchIn,
    latent_heat: BatchIn = 0.0,
    storage: BatchIn = 0.0,
) -> BatchOut:
    r"""Surface energy balance residual: absorbed minus radiated, convected, conducted, ….

    Parameters
    ----------
    surface_temperature
        T_s. [K]
    shortwave_absorbed
        Absorbed short-wave (1 − a) E_SW. [W m⁻²]
    longwave_down
        Incident long-wave E_LW↓ (absorbed as ε E_LW↓, Kirchhoff). [W m⁻²]
    air_temperature
        T_a. [K]
    emissivity
        Broadband thermal emissivity ε, in [0, 1]. [1]
    heat_transfer_coefficient
        h (evaluated at T_s). [W m⁻² K⁻¹]
    conduction
        Conductive flux into the body E_cd. [W m⁻²]
    latent_heat
        Latent-heat flux LE (positive: evaporation). [W m⁻²]
    storage
        Heat stored in the surface layer C_s dT_s/dt. [W m⁻²]

    Returns
    -------
    Residual f = absorbed − (radiated + convected + conducted + latent + storage); zero
    at the solution, positive when the surface is too cold. [W m⁻²]

    Notes
    -----
    .. math::
        f = (1 - a)E_\mathrm{SW} + \varepsilon E_{\mathrm{LW}\downarrow} - \varepsilon\sigma
        T_s^4 - h(T_s - T_a) - E_\mathrm{cd} - LE - C_s\dot T_s

    docs/physics.md §6.1 (the paper's energy equilibrium, Figure 3, with the options of
    §6.4–6.5).
    σ from :data:`invphys.constants.STEFAN_BOLTZMANN` (CODATA 2018).

    References
    ----------
    .. [1] T. R. Oke, *Boundary Layer Climates*, 2nd ed. London, U.K.: Methuen, 1987, ch. 2.

    Examples
    --------
    >>> round(float(energy_balance_residual(280.0, 300.0, 250.0, 275.0, 0.95, 10.0, 20.0)), 3)
    136.394
    """
    check_in_range(emissivity, "emissivity", 0.0, 1.0)
    check_positive(surface_temperature, "surface_temperature", "K")
    Ts = _f(surface_temperature)
    eps = _f(emissivity)
    return (
        _f(shortwave_absorbed)
        + eps * _f(longwave_down)
        - eps * STEFAN_BOLTZMANN * Ts**4
        - _f(heat_transfer_coefficient) * (Ts - _f(air_temperature))
        - _f(conduction)
        - _f(latent_heat)
        - _f(storage)
    )


def latent_heat_flux(
    surface_temperature: BatchIn,
    air_temperature: BatchIn,
    relative_humidity: BatchIn,
    pressure: BatchIn,
    heat_transfer_coefficient: BatchIn,
    moisture_availability: BatchIn,
) -> BatchOut:
    r"""Latent-heat flux by the heat/mass-transfer analogy, with moisture availability.

    Parameters
    ----------
    surface_temperature
        T_s. [K]
    air_temperature
        T_a. [K]
    relative_humidity
        Relative humidity of the air, a fraction. [1]
    pressure
        Air pressure. [Pa]
    heat_transfer_coefficient
        Convective h (the same one as the sensible flux). [W m⁻² K⁻¹]
    moisture_availability
        β ∈ [0, 1]; 0 is a dry surface, 1 a wet one. [1]

    Returns
    -------
    LE; positive when the surface evaporates, negative when dew forms. [W m⁻²]

    Notes
    -----
    .. math:: LE = \beta\,\frac{h}{c_p}\,L_v\,\bigl(q_\mathrm{sat}(T_s) - q_a\bigr)

    docs/physics.md §6.4, with L_v = 2.45·10⁶ J kg⁻¹, c_p = 1005 J kg⁻¹ K⁻¹ and q from Bolton's
    e_s (:mod:`invphys.models.solar`). Condensation (q_sat(T_s) < q_a) is allowed.

    References
    ----------
    .. [1] T. R. Oke, *Boundary Layer Climates*, 2nd ed. London, U.K.: Methuen, 1987, ch. 4.
    .. [2] D. Bolton, "The computation of equivalent potential temperature," Mon. Wea.
       Rev., vol. 108, no. 7, pp. 1046-1053, 1980,
       doi:10.1175/1520-0493(1980)108<1046:TCOEPT>2.0.CO;2.

    Examples
    --------
    >>> round(float(latent_heat_flux(300.0, 295.0, 0.5, 101325.0, 10.0, 1.0)), 1)
    339.1
    """
    check_in_range(moisture_availability, "moisture_availability", 0.0, 1.0)
    q_sat = specific_humidity(saturation_vapour_pressure(surface_temperature), pressure)
    q_air = specific_humidity(vapour_pressure(air_temperature, relative_humidity), pressure)
    return (
        _f(moisture_availability)
        * _f(heat_transfer_coefficient)
        / SPECIFIC_HEAT_AIR
        * LATENT_HEAT_VAPORISATION
        * (q_sat - q_air)
    )


# ---------------------------------------------------------------------------------------
# the albedo's dependence on the solar zenith angle
# ---------------------------------------------------------------------------------------

#: Albedo options of :class:`ThermalModel` (``albedo_model``).
ALBEDO_MODELS = ("constant", "zenith")
#: Briegleb et al. (1986)'s d for surfaces of strong zenith dependence (grass, crops, bare
#: soil); 0.1 is their weak class (forest, desert). [1]
ZENITH_ALBEDO_STRENGTH = 0.4


def zenith_albedo(
    albedo: BatchIn, cos_zenith: BatchIn, strength: BatchIn = ZENITH_ALBEDO_STRENGTH
) -> BatchOut:
    r"""Albedo at a solar zenith angle from its value at 60° (Briegleb et al. 1986).

    Parameters
    ----------
    albedo
        The albedo at the reference zenith 60° (cos θ = 0.5): the fitted ``albedo``. [1]
    cos_zenith
        cos θ of the solar zenith angle; values below 0 (night) count as 0. [1]
    strength
        d, the strength of the zenith dependence (0.4 strong, 0.1 weak). [1]

    Returns
    -------
    α(μ) = α(0.5) (1 + d)/(1 + 2dμ), μ = max(cos θ, 0), capped at 1. [1]

    Notes
    -----
    Briegleb et al.'s form ([1]_): the
    albedo rises towards low sun, 1.4 × α(0.5) at the horizon and 0.78 × α(0.5) at the
    zenith for d = 0.4, and equals the fitted value at μ = 0.5 exactly, so it adds no free
    parameter (docs/physics.md §3.5).

    References
    ----------
    .. [1] B. P. Briegleb, P. Minnis, V. Ramanathan and E. Harrison, "Comparison of regional
       clear-sky albedos inferred from satellite observations and model computations,"
       J. Climate Appl. Meteor., vol. 25, no. 2, pp. 214-226, 1986,
       doi:10.1175/1520-0450(1986)025<0214:CORCSA>2.0.CO;2.

    Examples
    --------
    >>> round(float(zenith_albedo(0.2, 1.0)), 4), round(float(zenith_albedo(0.2, 0.5)), 4)
    (0.1556, 0.2)
    """
    check_in_range(albedo, "albedo", 0.0, 1.0)
    mu = jnp.clip(_f(cos_zenith), 0.0, 1.0)
    d = _f(strength)
    return jnp.minimum(_f(albedo) * (1.0 + d) / (1.0 + 2.0 * d * mu), 1.0)


def surface_albedo(
    albedo: BatchIn, albedo_model: str = "constant", cos_zenith: BatchIn | None = None
) -> BatchOut:
    r"""The albedo series the shortwave budget uses under an ``albedo_model``.

    Parameters
    ----------
    albedo
        The ``albedo`` parameter. [1]
    albedo_model
        ``"constant"`` (the parameter itself) or ``"zenith"`` (:func:`zenith_albedo`).
    cos_zenith
        cos θ series, needed with ``"zenith"``. [1]

    Returns
    -------
    The albedo, broadcast against ``cos_zenith`` with ``"zenith"``. [1]

    Notes
    -----
    docs/physics.md §3.5; one function for the thermal model and the reflected-shortwave
    sensor, so a fusion sees one shape.

    References
    ----------
    .. [1] B. P. Briegleb, P. Minnis, V. Ramanathan and E. Harrison, J. Climate Appl.
       Meteor., vol. 25, pp. 214-226, 1986.

    Examples
    --------
    >>> float(surface_albedo(0.2))
    0.2
    """
    if albedo_model not in ALBEDO_MODELS:
        raise ValueError(f"albedo_model must be one of {ALBEDO_MODELS}; got {albedo_model!r}")
    if albedo_model == "constant":
        return _f(albedo)
    if cos_zenith is None:
        raise ValueError("albedo_model='zenith' needs the cosine of the solar zenith angle")
    return zenith_albedo(albedo, cos_zenith)


# ---------------------------------------------------------------------------------------
# the scalar solve, differentiated by the implicit-function theorem
# ---------------------------------------------------------------------------------------


def _newton(residual, bracket, iterations, x0, args, tail=(0, 0.0)):
    lo0, hi0 = bracket
    extra, tolerance = tail
    value_and_slope = jax.value_and_grad(residual)

    def body(carry):
        x, lo, hi = carry
        f, df = value_and_slope(x, args)
        # The residual decreases with x: f > 0 means the root lies above x.
        lo = jnp.where(f > 0, x, lo)
        hi = jnp.where(f > 0, hi, x)
        x_newton = x - f / jnp.where(df == 0, -1.0, df)
        ok = (x_newton >= lo) & (x_newton <= hi) & jnp.isfinite(x_newton)
        x_next = jnp.where(f == 0, x, jnp.where(ok, x_newton, 0.5 * (lo + hi)))
        return x_next, lo, hi

    x0 = jnp.clip(_f(x0), lo0, hi0)
    lo = jnp.full_like(x0, lo0)
    hi = jnp.full_like(x0, hi0)
    if extra == 0:
        x, _, _ = jax.lax.fori_loop(0, iterations, lambda _, c: body(c), (x0, lo, hi))
        return x
    carry = jax.lax.fori_loop(0, iterations - 1, lambda _, c: body(c), (x0, lo, hi))
    # The last fixed iteration, then up to ``extra`` more while the step was larger than
    # the tolerance (under vmap: while any lane's was).
    carry = (*body(carry), carry[0], 0)

    def more(c):
        x, _, _, x_prev, k = c
        return (k < extra) & (jnp.abs(x - x_prev) > tolerance)

    def step(c):
        x, lo, hi, _, k = c
        return (*body((x, lo, hi)), x, k + 1)

    x, *_ = jax.lax.while_loop(more, step, carry)
    return x


@functools.partial(jax.custom_jvp, nondiff_argnums=(0, 1, 2, 5))
def _solve(residual, bracket, iterations, x0, args, tail):
    return _newton(residual, bracket, iterations, x0, args, tail)


@_solve.defjvp
def _solve_jvp(residual, bracket, iterations, tail, primals, tangents):
    x0, args = primals
    _, dargs = tangents
    # the root through _solve itself, not _newton: every higher derivative (a Hessian, the
    # gradient of the EKF's forward-mode Jacobians) is then the implicit-function theorem's
    # again, and reverse mode never meets the solve's while_loop
    x = _solve(residual, bracket, iterations, x0, args, tail)
    df_dx = jax.grad(residual)(x, args)
    _, df_dargs = jax.jvp(lambda a: residual(x, a), (args,), (dargs,))
    return x, -df_dargs / df_dx  # implicit-function theorem; the guess x0 has no effect


def solve_surface_temperature(
    residual: Callable[[Array, Any], Array],
    initial_guess: BatchIn,
    args: Any,
    *,
    bracket: tuple[float, float] = (150.0, 450.0),
    iterations: int = 8,
    extra_iterations: int = 0,
    tolerance: float = 1e-5,
) -> Array:
    r"""Root of a monotonically decreasing scalar balance, with implicit differentiation.

    Parameters
    ----------
    residual
        ``residual(x, args) -> f`` for one scalar ``x`` [K]; must decrease with x and change
        sign inside ``bracket`` (true of the surface energy balance). Use :func:`jax.vmap`
        for many roots.
    initial_guess
        Starting point, e.g. the previous step's surface temperature. [K]
    args
        Pytree of array inputs of the residual (the values derivatives are taken in).
    bracket
        ``(lower, upper)`` with f(lower) > 0 > f(upper); the default 150–450 K holds for
        every terrestrial surface. [K]
    iterations
        Iterations always made (a fixed count: no data-dependent loop). [1]
    extra_iterations
        At most this many more, made only while the last Newton step was larger than
        ``tolerance`` (under :func:`jax.vmap`: while any root's was). 0: none, the count
        is fixed. [1]
    tolerance
        Step size below which the extra iterations stop. After a step of size δ a Newton
        iterate is within about C δ² of the root (C = |f″/2f′|, measured 0.1–0.3 K⁻¹ for
        the surface energy balance), so 1e-5 K leaves ≲ 1e-10 K. [K]

    Returns
    -------
    The root x*. [K] Its derivative with respect to ``args`` is dx*/dθ = −(∂f/∂θ)/(∂f/∂x)
    at the root (the implicit-function theorem, docs/physics.md §6.2), in forward and reverse
    mode; the iterations are never differentiated.

    Notes
    -----
    Newton's method safeguarded by a bracket: each iterate narrows [lower, upper] by the
    sign of f, and a Newton step that leaves the bracket is replaced by bisection. From
    the previous step's T_s Newton converges quadratically: on SURFRAD drivers four
    iterations are within 4e-12 K of the root at 90-120 s steps, but leave up to 3e-7 K
    after a gap in the drivers, 9e-8 K at 10-min steps and 2e-3 K from a first guess 20 K
    off, which need five or six (BENCHMARKS.md, "Per Newton iteration");
    ``extra_iterations`` adds those only where they are needed. Check the residual of the
    result if the guess may be far off.

    References
    ----------
    .. [1] W. H. Press, S. A. Teukolsky, W. T. Vetterling and B. P. Flannery, *Numerical
       Recipes*, 3rd ed. Cambridge, U.K.: Cambridge Univ. Press, 2007, §9.4 (rtsafe).

    Examples
    --------
    >>> f = lambda x, a: a["q"] - 5.670374419e-8 * x**4
    >>> round(float(solve_surface_temperature(f, 280.0, {"q": jnp.asarray(400.0)})), 4)
    289.8091
    """
    lo, hi = (float(b) for b in bracket)
    if not lo < hi:
        raise ValueError(f"bracket must be (lower, upper) with lower < upper; got {bracket!r}")
    if iterations < 1 or extra_iterations < 0:
        raise ValueError(
            f"iterations must be >= 1 and extra_iterations >= 0; got {iterations!r}, "
            f"{extra_iterations!r}"
        )
    tail = (int(extra_iterations), float(tolerance))
    return _solve(residual, (lo, hi), int(iterations), _f(initial_guess), args, tail)


# ---------------------------------------------------------------------------------------
# drivers and results
# ---------------------------------------------------------------------------------------


class Drivers(NamedTuple):
    """Time series that drive the surface, all 1-D of one length (one value per step).

    Attributes
    ----------
    shortwave
        Short-wave irradiance incident on the surface plane (global: beam + diffuse
        [+ ground-reflected]). For a horizontal surface the pyranometer's reading (clip
        night-time negatives to 0); for a tilted one the plane-of-array irradiance from
        :func:`invphys.models.solar.irradiance_tilted`. [W m⁻²]
    longwave_down
        Long-wave irradiance incident on the plane (pyrgeometer or a sky model). [W m⁻²]
    air_temperature
        Screen-level air temperature. [K]
    wind_speed
        Wind speed (≥ 0; calm readings of 0 are fine). [m s⁻¹]
    relative_humidity
        Fraction; needed with ``latent_heat=True``. [1]
    pressure
        Station pressure; needed with ``latent_heat=True`` (default 101 325 Pa otherwise).
        [Pa]
    shortwave_direct
        The beam part of ``shortwave`` on the plane; needed with ``shading=True``. [W m⁻²]
    shaded_fraction
        Fraction of the surface in shadow, in [0, 1]; with ``shading=True`` it removes
        that fraction of the beam only. [1]
    interior_air_temperature
        Logged temperature on the far side (room air behind a wall): the far side of
        ``conduction="r_value"`` and of an interior node with ``far_side_r_value``, and the
        bottom of a ``"fixed"`` or ``"film"`` slab. [K]
    cos_zenith
        Cosine of the solar zenith angle (negative at night); needed with
        ``albedo_model="zenith"``. [1]
    """

    shortwave: Array
    longwave_down: Array
    air_temperature: Array
    wind_speed: Array
    relative_humidity: Array | None = None
    pressure: Array | None = None
    shortwave_direct: Array | None = None
    shaded_fraction: Array | None = None
    interior_air_temperature: Array | None = None
    cos_zenith: Array | None = None


class ThermalResult(NamedTuple):
    """Output of :meth:`ThermalModel.simulate`: the surface temperature and the budget.

    Every field is a 1-D series of the drivers' length (``slab_temperature`` is
    (time, cells)). Fluxes in W m⁻²; on every step

    ``shortwave_absorbed + longwave_absorbed = longwave_emitted + convection + conduction
    + latent_heat + storage + residual``

    with ``residual`` the balance left after the solve (rounding level). ``latent_heat``
    and ``storage`` are zero when their options are off.

    Attributes
    ----------
    surface_temperature
        T_s. [K]
    interior_temperature
        Node temperature (``"interior_node"``, ``"semi_infinite"``; after the step), the
        far-side temperature (``"r_value"``), or the deepest cell's (``"slab"``,
        ``"soil_column"``). [K]
    shortwave_absorbed
        (1 − a) × shortwave (after shading). [W m⁻²]
    longwave_absorbed
        ε × longwave_down. [W m⁻²]
    longwave_emitted
        ε σ T_s⁴. [W m⁻²]
    convection
        h (T_s − T_a), positive away from the surface. [W m⁻²]
    conduction
        Heat conducted into the body over the step. [W m⁻²]
    latent_heat
        LE. [W m⁻²]
    storage
        C_s (T_s − T_s,prev)/Δt. [W m⁻²]
    heat_transfer_coefficient
        h. [W m⁻² K⁻¹]
    residual
        Energy balance residual after the solve. [W m⁻²]
    slab_temperature
        Cell temperatures (``"slab"`` and ``"soil_column"``, else ``None``). [K]
    """

    surface_temperature: Array
    interior_temperature: Array
    shortwave_absorbed: Array
    longwave_absorbed: Array
    longwave_emitted: Array
    convection: Array
    conduction: Array
    latent_heat: Array
    storage: Array
    heat_transfer_coefficient: Array
    residual: Array
    slab_temperature: Array | None = None


# ---------------------------------------------------------------------------------------
# the model
# ---------------------------------------------------------------------------------------


def _need(params: Mapping, names, why: str):
    missing = [n for n in names if n not in params]
    if missing:
        raise ValueError(
            f"params is missing {missing} (needed by {why}); got keys {sorted(params)}"
        )


class ThermalModel(eqx.Module):
    """Configured surface thermal model; :meth:`simulate` runs it over a driver series.

    Every field is static configuration (it changes the program, not a value to fit).

    Attributes
    ----------
    conduction
        A conduction component (:class:`~invphys.models.conduction.AbstractConduction`:
        :class:`~invphys.models.conduction.InteriorNode`,
        :class:`~invphys.models.conduction.SemiInfinite`,
        :class:`~invphys.models.conduction.RValue`,
        :class:`~invphys.models.conduction.Slab`, or your own subclass), or its string
        shorthand, one of :data:`CONDUCTION_MODELS` (built with this model's ``period`` and
        ``slab_*`` fields): ``"interior_node"`` (default; params ``r_value`` [m² K W⁻¹], ``heat_capacity``
        [J m⁻² K⁻¹], ``interior_temperature_initial`` [K], optional ``far_side_r_value``
        [m² K W⁻¹] to a far side at ``Drivers.interior_air_temperature`` or
        ``params["far_side_temperature"]``), ``"semi_infinite"`` (params
        ``thermal_inertia`` [J m⁻² K⁻¹ s⁻½], ``interior_temperature_initial``), ``"r_value"``
        (no storage: params ``r_value``; far side at ``Drivers.interior_air_temperature``,
        else ``params["interior_temperature"]``, else ``interior_temperature_initial``),
        ``"slab"`` (params ``thermal_conductivity``, ``density``, ``specific_heat``,
        ``interior_temperature_initial`` = the uniform initial profile). With a component
        object, ``slab_*`` must keep their defaults and ``period`` its default or the
        component's (set them on the component). The resolved component is
        :attr:`conduction_component`.
    convection
        A convection component (:class:`~invphys.models.convection.AbstractConvection`:
        :class:`~invphys.models.convection.FlatPlate`,
        :class:`~invphys.models.convection.SimpleConvection`,
        :class:`~invphys.models.convection.ForcedOnly`, or your own subclass), or its
        string shorthand, one of :data:`CONVECTION_MODELS` (built with this model's
        ``characteristic_length``, ``free_convection_length``, ``air`` and floors):
        ``"flat_plate"`` (forced flat plate + free convection, default), ``"simple"``
        (eq. 16), ``"forced_only"`` (the paper's form, for reproduction),
        ``"monin_obukhov"`` (bulk transfer with Monin–Obukhov similarity at
        ``measurement_height``; params ``roughness_length`` [m] and ``kb_inverse`` [1]). With
        a component
        object those fields must keep their defaults (set them on the component). The
        resolved component is :attr:`convection_component`.
    latent_heat
        Add LE (params ``moisture_availability`` ∈ [0, 1]; drivers ``relative_humidity`` and
        ``pressure``).
    surface_heat_capacity
        Add C_s dT_s/dt (param ``surface_heat_capacity`` [J m⁻² K⁻¹]; initial T_s from
        ``surface_temperature_initial``, default the first air temperature).
    shading
        Remove ``shaded_fraction`` × ``shortwave_direct`` from the shortwave.
    characteristic_length
        Plate length for forced convection. [m]
    free_convection_length
        Length scale of free convection (``None``: ``characteristic_length``). [m]
    air
        Air properties for the flat plate: ``"constant"`` (300 K) or ``"sutherland"``.
    newton_iterations
        Newton iterations made on every step, from the previous step's T_s. [1]
    newton_extra_iterations, newton_tolerance
        After them, up to ``newton_extra_iterations`` more while the last Newton step
        exceeded ``newton_tolerance`` [K] (under :func:`jax.vmap`: in any lane), so that a
        step after a gap in the drivers, a long step or a first guess far off still
        converges. The defaults (3, 9, 1e-5 K) agree with a 12-iteration solve to
        ≲ 5e-11 K on SURFRAD drivers at 90 s to 10 min steps, after gaps and from a first
        guess 20 K off (BENCHMARKS.md, "Per Newton iteration"); 0 extra iterations make
        the count fixed. [1], [K]
    bracket
        Safeguard bracket of the solve. [K]
    period
        Forcing period of the semi-infinite tie and of the slab's skin depth. [s]
    slab_bottom
        ``"adiabatic"``, ``"fixed"`` (at ``Drivers.interior_air_temperature``, else
        ``params["bottom_temperature"]``, else ``interior_temperature_initial``) or
        ``"film"`` (coefficient ``params["interior_film_coefficient"]``, default 1/0.13
        W m⁻² K⁻¹ (ISO 6946 R_si), to the same temperature).
    slab_thickness
        Wall thickness (``None``: a thick body, ``slab_skin_depths`` deep). [m]
    slab_cells_per_skin_depth, slab_growth, slab_skin_depths, slab_n_cells
        Grid of :func:`invphys.models.conduction.slab_grid` (``slab_n_cells`` defaults
        to 20 for a wall).
    wind_speed_floor, temperature_difference_floor
        Smoothing of the convection coefficient at u = 0 and ΔT = 0. [m s⁻¹], [K]
    measurement_height
        Height of the wind and air temperature, for ``"monin_obukhov"``. [m]
    albedo_model
        ``"constant"`` (the ``albedo`` parameter) or ``"zenith"`` (Briegleb et al.'s zenith
        dependence with ``albedo`` its value at 60°, :func:`zenith_albedo`; needs
        ``Drivers.cos_zenith``).
    spin_up
        The initial state: ``"none"`` (the component's, from the params) or ``"cyclic"``
        (the periodic state of the first ``period`` of drivers repeated: ``spin_up_iterations``
        Newton steps on the one-period map, docs/physics.md §5.8; needs a concrete
        ``time_step`` and at least one period of drivers) or ``"previous_day"`` (the same
        periodic state of the first period, which is then the day *before* the fitted
        window: the drivers begin with that day and the run masks its observations, so the
        window starts from the profile spun up over the previous day's drivers, §5.8).
    spin_up_iterations
        Newton steps of the cyclic spin-up. [1]

    Parameters common to all options: ``albedo`` ∈ [0, 1], ``emissivity`` ∈ [0, 1],
    optional ``convection_scale`` (default 1) and ``surface_temperature_initial`` [K].
    """

    conduction: str | AbstractConduction = eqx.field(default="interior_node", static=True)
    convection: str | AbstractConvection = eqx.field(default="flat_plate", static=True)
    latent_heat: bool = eqx.field(default=False, static=True)
    surface_heat_capacity: bool = eqx.field(default=False, static=True)
    shading: bool = eqx.field(default=False, static=True)
    characteristic_length: float = eqx.field(default=1.0, static=True)
    free_convection_length: float | None = eqx.field(default=None, static=True)
    air: str = eqx.field(default="constant", static=True)
    newton_iterations: int = eqx.field(default=3, static=True)
    newton_extra_iterations: int = eqx.field(default=9, static=True)
    newton_tolerance: float = eqx.field(default=1e-5, static=True)
    bracket: tuple[float, float] = eqx.field(default=(150.0, 450.0), static=True)
    period: float = eqx.field(default=DIURNAL_PERIOD, static=True)
    slab_bottom: str = eqx.field(default="adiabatic", static=True)
    slab_thickness: float | None = eqx.field(default=None, static=True)
    slab_cells_per_skin_depth: int = eqx.field(default=10, static=True)
    slab_growth: float = eqx.field(default=1.2, static=True)
    slab_skin_depths: float = eqx.field(default=5.0, static=True)
    slab_n_cells: int | None = eqx.field(default=None, static=True)
    wind_speed_floor: float = eqx.field(default=0.1, static=True)
    temperature_difference_floor: float = eqx.field(default=0.1, static=True)
    measurement_height: float = eqx.field(default=2.0, static=True)
    albedo_model: str = eqx.field(default="constant", static=True)
    spin_up: str = eqx.field(default="none", static=True)
    spin_up_iterations: int = eqx.field(default=3, static=True)
    _conduction: AbstractConduction = eqx.field(init=False, static=True, repr=False)
    _convection: AbstractConvection = eqx.field(init=False, static=True, repr=False)

    def __post_init__(self):
        choices = {
            "conduction": CONDUCTION_MODELS,
            "convection": CONVECTION_MODELS,
            "air": ("constant", "sutherland"),
            "slab_bottom": _cd.SLAB_BOTTOMS,
            "spin_up": SPIN_UP_MODES,
            "albedo_model": ALBEDO_MODELS,
        }
        components = {"conduction": AbstractConduction, "convection": AbstractConvection}
        for name, allowed in choices.items():
            value = getattr(self, name)
            if name in components and isinstance(value, components[name]):
                continue
            if not isinstance(value, str) or value not in allowed:
                also = f" or an {components[name].__name__}" if name in components else ""
                raise ValueError(f"{name} must be one of {allowed}{also}; got {value!r}")
        if self.characteristic_length <= 0:
            raise ValueError(
                f"characteristic_length must be positive [m]; got {self.characteristic_length!r}"
            )
        if self.spin_up_iterations < 1:
            raise ValueError(f"spin_up_iterations must be >= 1; got {self.spin_up_iterations!r}")
        if self.newton_iterations < 1:
            raise ValueError(f"newton_iterations must be >= 1; got {self.newton_iterations!r}")
        if self.newton_extra_iterations < 0:
            raise ValueError(
                f"newton_extra_iterations must be >= 0; got {self.newton_extra_iterations!r}"
            )
        if not self.newton_tolerance > 0:
            raise ValueError(f"newton_tolerance must be > 0 [K]; got {self.newton_tolerance!r}")
        if self.slab_thickness is not None and self.slab_thickness <= 0:
            raise ValueError(f"slab_thickness must be positive [m]; got {self.slab_thickness!r}")
        self._convection = self._resolve_convection()
        # The conduction component, resolved once (string shorthand: one table).
        if isinstance(self.conduction, str):
            self._conduction = _CONDUCTION_SHORTHANDS[self.conduction](self)
            return
        defaults = {
            f.name: f.default for f in dataclasses.fields(self) if f.name.startswith("slab_")
        }
        changed = [name for name, value in defaults.items() if getattr(self, name) != value]
        period = getattr(self.conduction, "period", self.period)
        if self.period not in (DIURNAL_PERIOD, period):
            changed.append("period")
        if changed:
            raise ValueError(
                f"{changed} apply to the string shorthands of conduction; with "
                f"conduction={self.conduction!r} set them on the component"
            )
        self._conduction = self.conduction

    def _resolve_convection(self) -> AbstractConvection:
        """The convection component, resolved once (string shorthand: one table)."""
        if isinstance(self.convection, str):
            return _CONVECTION_SHORTHANDS[self.convection](self)
        defaults = {f.name: f.default for f in dataclasses.fields(self)}
        changed = [n for n in _CONVECTION_FIELDS if getattr(self, n) != defaults[n]]
        if changed:
            raise ValueError(
                f"{changed} apply to the string shorthands of convection; with "
                f"convection={self.convection!r} set them on the component"
            )
        return self.convection

    @property
    def conduction_component(self) -> AbstractConduction:
        """The conduction component this model runs (the shorthand resolved)."""
        return self._conduction

    @property
    def convection_component(self) -> AbstractConvection:
        """The convection component this model runs (the shorthand resolved)."""
        return self._convection

    # -- parameters --------------------------------------------------------------------

    def required_params(self) -> tuple[str, ...]:
        """Names ``params`` must hold for this configuration."""
        need = ["albedo", "emissivity"]
        need += self._conduction.required_params()
        need += self._convection.required_params()
        if self.latent_heat:
            need.append("moisture_availability")
        if self.surface_heat_capacity:
            need.append("surface_heat_capacity")
        return tuple(need)

    def _validate(self, params: Mapping, drivers: Drivers, time_step) -> int:
        if not isinstance(drivers, Drivers):
            raise TypeError(f"drivers must be a Drivers; got {type(drivers).__name__}")
        _need(params, self.required_params(), f"ThermalModel(conduction={self.conduction!r})")
        self._conduction.check(params, drivers)
        if self.latent_heat and (drivers.relative_humidity is None or drivers.pressure is None):
            raise ValueError(
                "latent_heat=True needs Drivers.relative_humidity and Drivers.pressure"
            )
        if self.albedo_model == "zenith" and drivers.cos_zenith is None:
            raise ValueError("albedo_model='zenith' needs Drivers.cos_zenith")
        if self.shading and (drivers.shortwave_direct is None or drivers.shaded_fraction is None):
            raise ValueError(
                "shading=True needs Drivers.shortwave_direct and Drivers.shaded_fraction"
            )
        lengths = {
            name: jnp.shape(value) for name, value in drivers._asdict().items() if value is not None
        }
        bad = {n: s for n, s in lengths.items() if len(s) != 1}
        if bad:
            raise ValueError(f"drivers must be 1-D series (vmap for batches); got shapes {bad}")
        sizes = {n: s[0] for n, s in lengths.items()}
        if len(set(sizes.values())) != 1:
            raise ValueError(f"drivers have different lengths: {sizes}")
        for name, value in params.items():
            if jnp.ndim(value) != 0:
                raise ValueError(
                    f"params[{name!r}] must be a scalar (vmap over surfaces); got shape "
                    f"{jnp.shape(value)}"
                )
        check_positive(time_step, "time_step", "s")
        check_in_range(params["albedo"], "albedo", 0.0, 1.0)
        check_in_range(params["emissivity"], "emissivity", 0.0, 1.0)
        for name, unit in (
            ("r_value", "m² K W⁻¹"),
            ("heat_capacity", "J m⁻² K⁻¹"),
            ("thermal_inertia", "J m⁻² K⁻¹ s⁻½"),
            ("thermal_conductivity", "W m⁻¹ K⁻¹"),
            ("density", "kg m⁻³"),
            ("specific_heat", "J kg⁻¹ K⁻¹"),
            ("surface_heat_capacity", "J m⁻² K⁻¹"),
            ("thermal_inertia_top", "J m⁻² K⁻¹ s⁻½"),
            ("top_layer_thickness", "m"),
            ("deep_temperature", "K"),
            ("volumetric_heat_capacity_top", "J m⁻³ K⁻¹"),
            ("volumetric_heat_capacity", "J m⁻³ K⁻¹"),
            ("far_side_r_value", "m² K W⁻¹"),
            ("interior_film_coefficient", "W m⁻² K⁻¹"),
            ("interior_temperature_initial", "K"),
            ("interior_temperature", "K"),
            ("surface_temperature_initial", "K"),
            ("bottom_temperature", "K"),
            ("far_side_temperature", "K"),
            ("roughness_length", "m"),
        ):
            if name in params:
                check_positive(params[name], name, unit)
        if "convection_scale" in params:
            check_positive(params["convection_scale"], "convection_scale", strict=False)
        if "moisture_availability" in params:
            check_in_range(params["moisture_availability"], "moisture_availability", 0.0, 1.0)
        for name, value in drivers._asdict().items():
            if value is not None:
                check_finite(value, f"drivers.{name}")
        for name, value in params.items():
            check_finite(value, f"params[{name!r}]")
        for name in ("air_temperature", "interior_air_temperature"):
            value = getattr(drivers, name)
            if value is not None:
                check_positive(value, f"drivers.{name}", "K")
        check_positive(drivers.wind_speed, "drivers.wind_speed", "m s⁻¹", strict=False)
        if drivers.shaded_fraction is not None:
            check_in_range(drivers.shaded_fraction, "drivers.shaded_fraction", 0.0, 1.0)
        return next(iter(sizes.values()))

    # -- pieces ------------------------------------------------------------------------

    def _h(self, Ts, a):
        """h at T_s for the step inputs ``a``: the component's coefficient times the scale."""
        hoisted = {**a["convection"], **a["convection_params"]}
        cv = self._convection.coefficient(Ts, a["Ta"], a["u"], a["p"], hoisted)
        return a["scale"] * cv

    def _fluxes(self, Ts, a):
        """Every flux of the balance at T_s for the step inputs ``a`` (a dict)."""
        h = self._h(Ts, a)
        emitted = a["eps"] * STEFAN_BOLTZMANN * Ts**4
        convection = h * (Ts - a["Ta"])
        conduction = a["g0"] + a["g1"] * Ts
        if self.latent_heat:
            latent = latent_heat_flux(Ts, a["Ta"], a["rh"], a["p"], h, a["beta"])
        else:
            latent = jnp.zeros_like(Ts)
        if self.surface_heat_capacity:
            storage = a["cs"] * (Ts - a["Ts_prev"]) / a["dt"]
        else:
            storage = jnp.zeros_like(Ts)
        residual = energy_balance_residual(
            Ts, a["sw_abs"], a["lw"], a["Ta"], a["eps"], h, conduction, latent, storage
        )
        return h, emitted, convection, conduction, latent, storage, residual

    def _residual(self, Ts, a):
        return self._fluxes(Ts, a)[-1]

    # -- simulation --------------------------------------------------------------------

    def simulate(
        self, params: Mapping[str, ArrayLike], drivers: Drivers, time_step: float | Array
    ) -> ThermalResult:
        r"""Surface temperature and energy budget over a driver series.

        Parameters
        ----------
        params
            Dict of scalars (see the class docstring for the names each option needs;
            unknown extra keys are ignored). ``vmap`` over a dict of arrays to batch
            surfaces, pixels or MCMC walkers.
        drivers
            :class:`Drivers`, each field a 1-D series of one length n (step i's values).
        time_step
            Δt between samples (scalar; may be traced). [s]

        Returns
        -------
        :class:`ThermalResult`, each field of length n.

        Notes
        -----
        :func:`jax.lax.scan` over the steps. Step i: the conduction term over the step is
        affine in T_s from the state left by step i − 1 (initial state: the params);
        T_s,i solves the balance (:func:`solve_surface_temperature`, ``newton_iterations``
        iterations from T_s,i−1, the first from ``surface_temperature_initial`` or the
        first air temperature, then up to ``newton_extra_iterations`` more while a step
        exceeds ``newton_tolerance``); the state then advances with T_s,i held over the step
        (exact exponential for the nodes, backward Euler for the slab). Checks on
        concrete values raise :class:`ValueError` (including NaN or infinite drivers:
        bridge or drop gaps first); under ``jit`` only the shape and name checks run (they
        raise at trace time), and a NaN driver gives NaN fluxes at its step and, through
        the conduction state, at the steps after it.

        References
        ----------
        .. [1] docs/physics.md §§4–6 (checked equations of the paper's infrared model).

        Examples
        --------
        >>> m = ThermalModel(conduction="semi_infinite")
        >>> p = {"albedo": 0.2, "emissivity": 0.95, "thermal_inertia": 1200.0,
        ...      "interior_temperature_initial": 285.0}
        >>> n = 4
        >>> d = Drivers(shortwave=jnp.full(n, 500.0), longwave_down=jnp.full(n, 300.0),
        ...             air_temperature=jnp.full(n, 288.0), wind_speed=jnp.full(n, 2.0))
        >>> r = m.simulate(p, d, 60.0)
        >>> bool(jnp.max(jnp.abs(r.residual)) < 1e-6), r.surface_temperature.shape
        (True, (4,))
        """
        step, carry, inputs = self._prepare(params, drivers, time_step)
        _, ys = jax.lax.scan(step, carry, inputs)
        return ThermalResult(*ys)

    def initial_state(
        self, params: Mapping[str, ArrayLike], drivers: Drivers, time_step: float | Array
    ) -> tuple[Array, Array]:
        r"""The state :meth:`simulate` starts from, after the ``spin_up``.

        Parameters
        ----------
        params, drivers, time_step
            As in :meth:`simulate`.

        Returns
        -------
        ``(surface_temperature, state)``: the first Newton guess (and, with
        ``surface_heat_capacity``, the previous T_s) [K] and the conduction component's
        state (its ``state_units``).

        Notes
        -----
        With ``spin_up="cyclic"`` the state is a fixed point of the map M that runs the
        first period of the drivers (n = round(period/Δt) steps): z = M(z). It takes
        ``spin_up_iterations`` Newton steps z ← z + (I − J)⁻¹(M(z) − z) from the
        component's initial state, with the Jacobian J = ∂M/∂z computed once there
        (forward mode, held constant: no derivative is taken through it); the steps
        themselves are differentiated, so the derivative of the result tends to the
        implicit one, (I − ∂M/∂z)⁻¹ ∂M/∂θ. Conduction is linear in the state and the
        balance only mildly nonlinear, so three steps bring a soil column from a
        uniform profile to periodic within 0.01 K (docs/physics.md §5.8).

        References
        ----------
        .. [1] docs/physics.md §5.8.
        """
        _, carry, _ = self._prepare(params, drivers, time_step)
        return carry

    def _prepare(self, params, drivers, time_step):
        """(step function, initial carry after the spin-up, scanned inputs) of a run."""
        self._validate(params, drivers, time_step)
        P = {k: _f(v) for k, v in params.items()}
        dt = _f(time_step)
        d = drivers
        n = d.air_temperature.shape[0]
        zeros = jnp.zeros((n,))

        def series(x, default):
            return zeros + (default if x is None else _f(x))

        sw = series(d.shortwave, 0.0)
        if self.shading:
            sw = sw - _f(d.shaded_fraction) * _f(d.shortwave_direct)
        xs: dict[str, Any] = {
            "sw_abs": (1.0 - surface_albedo(P["albedo"], self.albedo_model, d.cos_zenith)) * sw,
            "lw": series(d.longwave_down, 0.0),
            "Ta": series(d.air_temperature, 0.0),
            "u": series(d.wind_speed, 0.0),
            "p": series(d.pressure, STANDARD_PRESSURE),
            "rh": series(d.relative_humidity, 0.0),
        }
        # Convection terms that do not depend on T_s, computed once for the whole series
        # (vectorised) instead of in every Newton iteration of every step.
        xs["convection"] = self._convection.precompute(xs["Ta"], xs["u"], xs["p"])

        # The conduction component: initial state, hoisted constants, per-step forcing.
        cond = self._conduction
        init = cond.init(P, d, dt)
        constants = init.constants

        Ts0 = P.get("surface_temperature_initial", xs["Ta"][0])
        const = {
            "eps": P["emissivity"],
            "scale": P.get("convection_scale", _f(1.0)),
            "beta": P.get("moisture_availability", _f(0.0)),
            "cs": P.get("surface_heat_capacity", _f(0.0)),
            "dt": dt,
            "convection_params": {k: P[k] for k in self._convection.required_params()},
        }

        def step(carry, x):
            Ts_prev, state = carry
            xb, xc = x
            g0, g1 = cond.flux_coefficients(state, constants, xc)
            a = {**const, **xb}
            a.update(g0=g0, g1=g1, Ts_prev=Ts_prev)
            guess = jnp.where(jnp.isfinite(Ts_prev), Ts_prev, xb["Ta"])
            Ts = solve_surface_temperature(
                self._residual,
                jax.lax.stop_gradient(guess),
                a,
                bracket=self.bracket,
                iterations=self.newton_iterations,
                extra_iterations=self.newton_extra_iterations,
                tolerance=self.newton_tolerance,
            )
            h, emitted, conv, cd_flux, latent, storage, res = self._fluxes(Ts, a)
            state = cond.advance(state, Ts, constants, xc)
            shown = cond.interior_temperature(state, constants, xc)
            out = (Ts, shown, a["sw_abs"], a["eps"] * a["lw"], emitted, conv, cd_flux, latent)
            out = out + (storage, h, res, cond.cell_temperatures(state))
            return (Ts, state), out

        carry = (_f(Ts0), _f(init.state))
        inputs = (xs, init.forcing)
        if self.spin_up in ("cyclic", "previous_day"):
            carry = self._cyclic(step, carry, inputs, time_step, n)
        return step, carry, inputs

    def _cyclic(self, step, carry, inputs, time_step, n):
        """The periodic initial carry of the first period (see :meth:`initial_state`)."""
        dt_value = _concrete(time_step)
        if dt_value is None:
            raise ValueError(f"spin_up={self.spin_up!r} needs a concrete time_step (not traced)")
        n_period = int(round(self.period / float(dt_value)))
        if n_period < 1 or n < n_period:
            raise ValueError(
                f"spin_up={self.spin_up!r} needs at least one period of drivers ({n_period} steps of "
                f"{float(dt_value):g} s); got {n} steps"
            )
        period = jax.tree_util.tree_map(lambda v: v[:n_period], inputs)
        ts0, s0 = carry
        shape = jnp.shape(s0)

        def one_period(z):
            (ts, s), _ = jax.lax.scan(step, (z[0], jnp.reshape(z[1:], shape)), period)
            return jnp.concatenate([jnp.reshape(ts, (1,)), jnp.ravel(s)])

        z = jnp.concatenate([jnp.reshape(ts0, (1,)), jnp.ravel(s0)])
        jac = jax.lax.stop_gradient(jax.jacfwd(one_period)(jax.lax.stop_gradient(z)))
        a = jnp.eye(z.shape[0]) - jac
        # a loop, not unrolled: one compiled copy of the period for every Newton step (the
        # compile time of a fit is most of its cost); the steps are differentiated as before
        z = jax.lax.fori_loop(
            0, self.spin_up_iterations, lambda _, z: z + jnp.linalg.solve(a, one_period(z) - z), z
        )
        return z[0], jnp.reshape(z[1:], shape)


def simulate(
    params: Mapping[str, ArrayLike],
    drivers: Drivers,
    time_step: float | Array,
    **config: Any,
) -> ThermalResult:
    r"""Plain-function form of :meth:`ThermalModel.simulate`.

    Parameters
    ----------
    params
        Parameter dict (see :class:`ThermalModel`).
    drivers
        :class:`Drivers`.
    time_step
        Δt. [s]
    **config
        Static configuration, the fields of :class:`ThermalModel` (``conduction=...``,
        ``convection=...``, ...). Under ``jit`` bind them with :func:`functools.partial`.

    Returns
    -------
    :class:`ThermalResult`.

    Notes
    -----
    ``simulate(p, d, dt, **cfg) == ThermalModel(**cfg).simulate(p, d, dt)``.

    References
    ----------
    .. [1] docs/physics.md §§4–6.

    Examples
    --------
    >>> d = Drivers(jnp.zeros(3), jnp.full(3, 250.0), jnp.full(3, 270.0), jnp.zeros(3))
    >>> r = simulate({"albedo": 0.3, "emissivity": 0.9, "r_value": 0.5,
    ...               "interior_temperature": 280.0}, d, 60.0, conduction="r_value")
    >>> bool(r.surface_temperature[0] < 280.0)
    True
    """
    return ThermalModel(**config).simulate(params, drivers, time_step)
