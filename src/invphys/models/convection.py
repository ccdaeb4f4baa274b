r"""Convective heat transfer between a surface and the air (docs/physics.md §4).

Pure :mod:`jax.numpy` physics (layer 1), SI units (K, m, s, Pa, W m⁻²). Every function
broadcasts over its inputs (``*batch``) and is ``jit``-, ``vmap``- and ``grad``-safe.

Contents:

- dimensionless groups: :func:`reynolds_number` (eq. 10), :func:`prandtl_number`
  (eq. 14), :func:`rayleigh_number`;
- forced convection over a flat plate, average Nusselt numbers of Incropera & DeWitt:
  :func:`nusselt_flat_plate_laminar`, :func:`nusselt_flat_plate_turbulent`,
  :func:`nusselt_flat_plate_mixed` and the smoothly blended :func:`nusselt_flat_plate`;
- free convection from a horizontal plate: :func:`nusselt_free_horizontal_unstable`
  (0.54 Ra^¼ / 0.15 Ra^⅓), :func:`nusselt_free_horizontal_stable` (0.27 Ra^¼) and the
  blend in ΔT :func:`nusselt_free_horizontal`;
- :func:`heat_transfer_coefficient_from_nusselt` (eq. 15), the forced/free combination
  :func:`combine_heat_transfer_coefficients` (h = (h_F³ + h_N³)^⅓), the complete
  :func:`heat_transfer_coefficient_flat_plate` (finite, with finite gradients, at zero wind
  and at ΔT = 0; the paper's forced-only form with ``forced_only=True``), the simple
  estimate of eq. 16 :func:`heat_transfer_coefficient_simple`;
- air properties: constants at 300 K and temperature-dependent fits,
  :func:`air_properties`;
- :func:`convective_heat_flux` (eq. 9);
- the convection options of :class:`~invphys.models.thermal.ThermalModel` as components
  implementing :class:`AbstractConvection`: :class:`FlatPlate` (``"flat_plate"``),
  :class:`SimpleConvection` (``"simple"``), :class:`ForcedOnly` (``"forced_only"``) and
  :class:`MoninObukhov` (``"monin_obukhov"``);
- Monin–Obukhov similarity over a rough surface: :func:`psi_momentum`, :func:`psi_heat`
  (Paulson unstable, Beljaars–Holtslag stable), :func:`bulk_richardson_number`,
  :func:`obukhov_stability` (the Obukhov length, solved and differentiated implicitly),
  :func:`aerodynamic_resistance_heat`.

Sign convention: ΔT = T_s − T_a; a positive convective flux leaves the surface.

Every coefficient function takes a ``convection_scale`` factor (default 1): real sites are
not flat plates in a wind tunnel, and a fitted factor lets the data correct the
correlation's magnitude (docs/physics.md §4.7).
"""

from __future__ import annotations

import abc
import functools
import math
from collections.abc import Mapping
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import scipy.constants as _sc
from jaxtyping import Array, ArrayLike, Float

from invphys.constants import SPECIFIC_HEAT_AIR, STANDARD_PRESSURE
from invphys.internal._validation import check_positive

__all__ = [
    "REYNOLDS_TRANSITION",
    "AIR_KINEMATIC_VISCOSITY_300K",
    "AIR_THERMAL_CONDUCTIVITY_300K",
    "AIR_PRANDTL_300K",
    "AirProperties",
    "air_properties",
    "air_dynamic_viscosity",
    "air_thermal_conductivity",
    "air_density",
    "reynolds_number",
    "prandtl_number",
    "rayleigh_number",
    "nusselt_flat_plate_laminar",
    "nusselt_flat_plate_turbulent",
    "nusselt_flat_plate_mixed",
    "nusselt_flat_plate",
    "nusselt_free_horizontal_unstable",
    "nusselt_free_horizontal_stable",
    "nusselt_free_horizontal",
    "heat_transfer_coefficient_from_nusselt",
    "combine_heat_transfer_coefficients",
    "heat_transfer_coefficient_flat_plate",
    "heat_transfer_coefficient_simple",
    "convective_heat_flux",
    "AbstractConvection",
    "FlatPlate",
    "ForcedOnly",
    "SimpleConvection",
    "VON_KARMAN",
    "ROUGHNESS_LENGTH",
    "KB_INVERSE",
    "GRAVITY",
    "psi_momentum",
    "psi_heat",
    "bulk_richardson_number",
    "obukhov_stability",
    "aerodynamic_resistance_heat",
    "GUSTINESS_BETA",
    "MIXED_LAYER_DEPTH",
    "convective_velocity",
    "MoninObukhov",
]

BatchIn = Float[ArrayLike, "*batch"]
BatchOut = Float[Array, "*batch"]

#: Critical Reynolds number of the laminar–turbulent transition on a flat plate [1]
#: (Incropera & DeWitt, §7.2).
REYNOLDS_TRANSITION: float = 5.0e5
#: Kinematic viscosity of air at 300 K and 1 atm, ν [m² s⁻¹] (Incropera & DeWitt, Table A.4).
AIR_KINEMATIC_VISCOSITY_300K: float = 15.89e-6
#: Thermal conductivity of air at 300 K, k_f [W m⁻¹ K⁻¹] (Incropera & DeWitt, Table A.4).
AIR_THERMAL_CONDUCTIVITY_300K: float = 26.3e-3
#: Prandtl number of air at 300 K [1] (Incropera & DeWitt, Table A.4).
AIR_PRANDTL_300K: float = 0.707

# Sutherland's law coefficients for air (F. M. White, Viscous Fluid Flow, 3rd ed.,
# McGraw-Hill 2006, Table 1-2 (viscosity) and Table 1-3 (conductivity)).
_MU_REF = 1.716e-5  # Pa s at 273 K
_K_REF = 0.0241  # W m-1 K-1 at 273 K
_T_REF = 273.0  # K
_S_MU = 111.0  # K
_S_K = 194.0  # K
# Molar mass of dry air [kg mol-1] (U.S. Standard Atmosphere 1976, 28.9644 g/mol).
_MOLAR_MASS_DRY_AIR = 28.9644e-3
_R_DRY_AIR = _sc.R / _MOLAR_MASS_DRY_AIR  # J kg-1 K-1

_AIR_VARIANTS = ("constant", "sutherland")

_REF_INCROPERA = (
    "F. P. Incropera, D. P. DeWitt, T. L. Bergman and A. S. Lavine, *Fundamentals of "
    "Heat and Mass Transfer*, 6th ed. Hoboken, NJ, USA: Wiley, 2007"
)


def _smooth_step(x):
    """Smooth 0→1 step, 0.5 (1 + tanh x); C∞, exactly 1/2 at 0."""
    return 0.5 * (1.0 + jnp.tanh(x))


def _f(x):
    return jnp.asarray(x, dtype=float)


# ---------------------------------------------------------------------------------------
# air properties
# ---------------------------------------------------------------------------------------


class AirProperties(NamedTuple):
    """Transport properties of air at one (film) temperature.

    Fields: ``kinematic_viscosity`` [m² s⁻¹], ``thermal_conductivity`` [W m⁻¹ K⁻¹],
    ``prandtl_number`` [1], ``thermal_diffusivity`` [m² s⁻¹].
    """

    kinematic_viscosity: Array
    thermal_conductivity: Array
    prandtl_number: Array
    thermal_diffusivity: Array


def air_dynamic_viscosity(temperature: BatchIn) -> BatchOut:
    r"""Dynamic viscosity of air by Sutherland's law.

    Parameters
    ----------
    temperature
        Air (film) temperature. [K]

    Returns
    -------
    Dynamic viscosity μ. [Pa s]

    Notes
    -----
    .. math:: \mu = \mu_0 \left(\frac{T}{T_0}\right)^{3/2} \frac{T_0 + S}{T + S}

    with μ₀ = 1.716·10⁻⁵ Pa s, T₀ = 273 K, S = 111 K ([1]_, Table 1-2; ±2 % from 170 to
    1900 K). At 300 K it gives 1.847·10⁻⁵ Pa s (Incropera & DeWitt Table A.4: 1.846·10⁻⁵).

    References
    ----------
    .. [1] F. M. White, *Viscous Fluid Flow*, 3rd ed. New York, NY, USA: McGraw-Hill,
       2006, §1-3.

    Examples
    --------
    >>> round(float(air_dynamic_viscosity(300.0)) * 1e5, 3)
    1.847
    """
    check_positive(temperature, "temperature", "K")
    T = _f(temperature)
    return _MU_REF * (T / _T_REF) ** 1.5 * (_T_REF + _S_MU) / (T + _S_MU)


def air_thermal_conductivity(temperature: BatchIn) -> BatchOut:
    r"""Thermal conductivity of air by Sutherland's law.

    Parameters
    ----------
    temperature
        Air (film) temperature. [K]

    Returns
    -------
    Thermal conductivity k_f. [W m⁻¹ K⁻¹]

    Notes
    -----
    .. math:: k = k_0 \left(\frac{T}{T_0}\right)^{3/2} \frac{T_0 + S}{T + S}

    with k₀ = 0.0241 W m⁻¹ K⁻¹, T₀ = 273 K, S = 194 K ([1]_, Table 1-3; ±2 % from 160 to
    1000 K). At 300 K: 0.02625 (Incropera & DeWitt Table A.4: 0.0263).

    References
    ----------
    .. [1] F. M. White, *Viscous Fluid Flow*, 3rd ed. New York, NY, USA: McGraw-Hill,
       2006, §1-3.

    Examples
    --------
    >>> round(float(air_thermal_conductivity(300.0)), 4)
    0.0262
    """
    check_positive(temperature, "temperature", "K")
    T = _f(temperature)
    return _K_REF * (T / _T_REF) ** 1.5 * (_T_REF + _S_K) / (T + _S_K)


def air_density(temperature: BatchIn, pressure: BatchIn = STANDARD_PRESSURE) -> BatchOut:
    r"""Density of dry air from the ideal-gas law.

    Parameters
    ----------
    temperature
        Air temperature. [K]
    pressure
        Air pressure. [Pa]

    Returns
    -------
    Density ρ = p / (R_d T), R_d = R / M_d with M_d = 28.9644 g mol⁻¹ ([1]_). [kg m⁻³]

    Notes
    -----
    .. math:: \rho = \frac{p\, M_d}{R\, T}

    Moisture changes ρ by under 1 % near the surface and is ignored.

    References
    ----------
    .. [1] *U.S. Standard Atmosphere, 1976*, NOAA/NASA/USAF, Washington, DC, USA, 1976.

    Examples
    --------
    >>> round(float(air_density(288.15, 101325.0)), 4)
    1.225
    """
    check_positive(temperature, "temperature", "K")
    check_positive(pressure, "pressure", "Pa")
    return _f(pressure) / (_R_DRY_AIR * _f(temperature))


def air_properties(
    temperature: BatchIn,
    pressure: BatchIn = STANDARD_PRESSURE,
    *,
    variant: str = "constant",
) -> AirProperties:
    r"""Transport properties of air for the convection correlations.

    Parameters
    ----------
    temperature
        Film temperature (T_s + T_a)/2. [K] Ignored for ``variant="constant"`` (only its
        shape is used).
    pressure
        Air pressure. [Pa] Used by ``"sutherland"`` (ν = μ/ρ depends on it).
    variant
        ``"constant"``: the values at 300 K and 1 atm of Incropera & DeWitt Table A.4
        (ν = 15.89·10⁻⁶ m² s⁻¹, k_f = 0.0263 W m⁻¹ K⁻¹, Pr = 0.707; docs/physics.md §4.2).
        ``"sutherland"``: μ(T) and k(T) from Sutherland's law (White), ρ from the ideal-gas
        law, c_p = 1005 J kg⁻¹ K⁻¹.

    Returns
    -------
    :class:`AirProperties` (kinematic viscosity [m² s⁻¹], thermal conductivity
    [W m⁻¹ K⁻¹], Prandtl number [1], thermal diffusivity α = ν/Pr [m² s⁻¹]).

    Notes
    -----
    Pr = c_p μ / k_f (eq. 14). At the high-altitude SURFRAD site (p ≈ 776 hPa) ν is 30 %
    larger than at sea level, which only ``"sutherland"`` captures.

    References
    ----------
    .. [1] F. P. Incropera, D. P. DeWitt, T. L. Bergman and A. S. Lavine, *Fundamentals of
       Heat and Mass Transfer*, 6th ed. Hoboken, NJ, USA: Wiley, 2007, Table A.4.
    .. [2] F. M. White, *Viscous Fluid Flow*, 3rd ed. New York, NY, USA: McGraw-Hill, 2006.

    Examples
    --------
    >>> p = air_properties(300.0, variant="sutherland")
    >>> round(float(p.prandtl_number), 3)
    0.707
    """
    if variant not in _AIR_VARIANTS:
        raise ValueError(f"variant must be one of {_AIR_VARIANTS}; got {variant!r}")
    T = _f(temperature)
    if variant == "constant":
        shape = jnp.shape(T)
        nu = jnp.full(shape, AIR_KINEMATIC_VISCOSITY_300K)
        k = jnp.full(shape, AIR_THERMAL_CONDUCTIVITY_300K)
        pr = jnp.full(shape, AIR_PRANDTL_300K)
    else:
        mu = air_dynamic_viscosity(T)
        k = air_thermal_conductivity(T)
        nu = mu / air_density(T, pressure)
        pr = SPECIFIC_HEAT_AIR * mu / k
    return AirProperties(nu, k, pr, nu / pr)


# ---------------------------------------------------------------------------------------
# dimensionless groups
# ---------------------------------------------------------------------------------------


def reynolds_number(
    wind_speed: BatchIn, characteristic_length: BatchIn, kinematic_viscosity: BatchIn
) -> BatchOut:
    r"""Reynolds number of the flow over a plate.

    Parameters
    ----------
    wind_speed
        Free-stream air speed u_∞. [m s⁻¹]
    characteristic_length
        Plate length in the flow direction x. [m]
    kinematic_viscosity
        Kinematic viscosity of air ν. [m² s⁻¹]

    Returns
    -------
    Re = u_∞ x / ν. [1]

    Notes
    -----
    Eq. 10 of the paper; its "μ_∞" is the free-stream *velocity* (docs/physics.md §4.1). The
    transition to turbulence on a flat plate is at Re_c = 5·10⁵ ([1]_, §7.2).

    References
    ----------
    .. [1] F. P. Incropera, D. P. DeWitt, T. L. Bergman and A. S. Lavine, *Fundamentals of
       Heat and Mass Transfer*, 6th ed. Hoboken, NJ, USA: Wiley, 2007.

    Examples
    --------
    >>> round(float(reynolds_number(2.0, 1.0, 15.89e-6)))
    125865
    """
    check_positive(wind_speed, "wind_speed", "m s⁻¹", strict=False)
    check_positive(characteristic_length, "characteristic_length", "m")
    check_positive(kinematic_viscosity, "kinematic_viscosity", "m² s⁻¹")
    return _f(wind_speed) * _f(characteristic_length) / _f(kinematic_viscosity)


def prandtl_number(
    specific_heat: BatchIn, dynamic_viscosity: BatchIn, thermal_conductivity: BatchIn
) -> BatchOut:
    r"""Prandtl number of a fluid.

    Parameters
    ----------
    specific_heat
        Specific heat at constant pressure c_p. [J kg⁻¹ K⁻¹]
    dynamic_viscosity
        Dynamic viscosity μ. [Pa s]
    thermal_conductivity
        Thermal conductivity of the fluid k_f. [W m⁻¹ K⁻¹]

    Returns
    -------
    Pr = c_p μ / k_f. [1]

    Notes
    -----
    Eq. 14 of the paper; [1]_ eq. 6.55.

    References
    ----------
    .. [1] F. P. Incropera, D. P. DeWitt, T. L. Bergman and A. S. Lavine, *Fundamentals of
       Heat and Mass Transfer*, 6th ed. Hoboken, NJ, USA: Wiley, 2007.

    Examples
    --------
    >>> round(float(prandtl_number(1007.0, 184.6e-7, 0.0263)), 3)  # air, 300 K (Table A.4)
    0.707
    """
    check_positive(specific_heat, "specific_heat", "J kg⁻¹ K⁻¹")
    check_positive(dynamic_viscosity, "dynamic_viscosity", "Pa s")
    check_positive(thermal_conductivity, "thermal_conductivity", "W m⁻¹ K⁻¹")
    return _f(specific_heat) * _f(dynamic_viscosity) / _f(thermal_conductivity)


def rayleigh_number(
    temperature_difference: BatchIn,
    characteristic_length: BatchIn,
    kinematic_viscosity: BatchIn,
    thermal_diffusivity: BatchIn,
    film_temperature: BatchIn,
    *,
    temperature_difference_floor: float = 0.1,
) -> BatchOut:
    r"""Rayleigh number of free convection at a surface, smoothed at ΔT = 0.

    Parameters
    ----------
    temperature_difference
        Surface minus air temperature ΔT (either sign). [K]
    characteristic_length
        Length scale L (for a horizontal plate its area over perimeter). [m]
    kinematic_viscosity
        ν of air. [m² s⁻¹]
    thermal_diffusivity
        α of air. [m² s⁻¹]
    film_temperature
        Film temperature, giving the ideal-gas expansion coefficient β = 1/T_f. [K]
    temperature_difference_floor
        ΔT₀ of the smoothing √(ΔT² + ΔT₀²) (docs/physics.md §4.5); 0 gives the
        textbook |ΔT|, whose powers ¼ and ⅓ have infinite slope at ΔT = 0. [K]

    Returns
    -------
    Ra = g β √(ΔT² + ΔT₀²) L³ / (ν α). [1]

    Notes
    -----
    .. math:: \mathrm{Ra}_L = \frac{g\,\beta\,|T_s - T_\infty|\,L^3}{\nu\,\alpha}

    ([1]_, eq. 9.25) with g the standard gravity (scipy.constants).

    References
    ----------
    .. [1] F. P. Incropera, D. P. DeWitt, T. L. Bergman and A. S. Lavine, *Fundamentals of
       Heat and Mass Transfer*, 6th ed. Hoboken, NJ, USA: Wiley, 2007, §9.6.

    Examples
    --------
    >>> f"{float(rayleigh_number(10.0, 1.0, 15.89e-6, 22.5e-6, 300.0)):.3e}"
    '9.143e+08'
    """
    check_positive(characteristic_length, "characteristic_length", "m")
    check_positive(kinematic_viscosity, "kinematic_viscosity", "m² s⁻¹")
    check_positive(thermal_diffusivity, "thermal_diffusivity", "m² s⁻¹")
    check_positive(film_temperature, "film_temperature", "K")
    dT = _f(temperature_difference)
    mag = jnp.sqrt(dT**2 + temperature_difference_floor**2)
    L = _f(characteristic_length)
    return (
        _sc.g
        * mag
        * L**3
        / (_f(film_temperature) * _f(kinematic_viscosity) * _f(thermal_diffusivity))
    )


# ---------------------------------------------------------------------------------------
# forced convection, flat plate
# ---------------------------------------------------------------------------------------


def nusselt_flat_plate_laminar(reynolds: BatchIn, prandtl: BatchIn) -> BatchOut:
    r"""Average Nusselt number of laminar flow over an isothermal flat plate.

    Parameters
    ----------
    reynolds
        Reynolds number Re_L (< 5·10⁵). [1]
    prandtl
        Prandtl number (≥ 0.6). [1]

    Returns
    -------
    Nu = 0.664 Re^½ Pr^⅓. [1]

    Notes
    -----
    [1]_ eq. 7.30. The paper prints 0.664 Re^⅓ (wrong exponent, Pr missing;
    docs/physics.md §4.3, §12).

    References
    ----------
    .. [1] F. P. Incropera, D. P. DeWitt, T. L. Bergman and A. S. Lavine, *Fundamentals of
       Heat and Mass Transfer*, 6th ed. Hoboken, NJ, USA: Wiley, 2007, §7.2.

    Examples
    --------
    >>> round(float(nusselt_flat_plate_laminar(1e5, 0.707)), 2)
    187.06
    """
    return 0.664 * jnp.sqrt(_f(reynolds)) * _f(prandtl) ** (1.0 / 3.0)


def nusselt_flat_plate_turbulent(reynolds: BatchIn, prandtl: BatchIn) -> BatchOut:
    r"""Average Nusselt number of a flat plate turbulent from the leading edge.

    Parameters
    ----------
    reynolds
        Reynolds number Re_L. [1]
    prandtl
        Prandtl number (0.6–60). [1]

    Returns
    -------
    Nu = 0.037 Re^⅘ Pr^⅓. [1]

    Notes
    -----
    [1]_ eq. 7.38 with Re_{x,c} = 0 (a tripped boundary layer). The paper's 0.0592 is the
    constant of the turbulent friction coefficient (docs/physics.md §4.3, §12).

    References
    ----------
    .. [1] F. P. Incropera, D. P. DeWitt, T. L. Bergman and A. S. Lavine, *Fundamentals of
       Heat and Mass Transfer*, 6th ed. Hoboken, NJ, USA: Wiley, 2007, §7.2.

    Examples
    --------
    >>> round(float(nusselt_flat_plate_turbulent(1e6, 0.707)), 1)
    2079.7
    """
    return 0.037 * _f(reynolds) ** 0.8 * _f(prandtl) ** (1.0 / 3.0)


def nusselt_flat_plate_mixed(reynolds: BatchIn, prandtl: BatchIn) -> BatchOut:
    r"""Average Nusselt number of a flat plate with a laminar leading part (Re > 5·10⁵).

    Parameters
    ----------
    reynolds
        Reynolds number Re_L (5·10⁵ < Re ≤ 10⁸). [1]
    prandtl
        Prandtl number (0.6–60). [1]

    Returns
    -------
    Nu = (0.037 Re^⅘ − 871) Pr^⅓. [1]

    Notes
    -----
    [1]_ eq. 7.38 with Re_{x,c} = 5·10⁵ (A = 871). Meets the laminar value at Re_c to
    0.07 %, with a jump in slope (see :func:`nusselt_flat_plate`). Negative below
    Re ≈ 2.9·10⁵: outside its range.

    References
    ----------
    .. [1] F. P. Incropera, D. P. DeWitt, T. L. Bergman and A. S. Lavine, *Fundamentals of
       Heat and Mass Transfer*, 6th ed. Hoboken, NJ, USA: Wiley, 2007, §7.2.

    Examples
    --------
    >>> round(float(nusselt_flat_plate_mixed(1e6, 0.707)), 1)
    1303.8
    """
    return (0.037 * _f(reynolds) ** 0.8 - 871.0) * _f(prandtl) ** (1.0 / 3.0)


def nusselt_flat_plate(
    reynolds: BatchIn, prandtl: BatchIn, *, transition_width: float = 0.05
) -> BatchOut:
    r"""Average flat-plate Nusselt number, laminar blended smoothly into mixed at Re_c.

    Parameters
    ----------
    reynolds
        Reynolds number Re_L (> 0). [1]
    prandtl
        Prandtl number. [1]
    transition_width
        Width w of the blend in ln Re (0.05: the blend is complete within about ±30 %
        of Re_c). [1]

    Returns
    -------
    Average Nusselt number. [1]

    Notes
    -----
    .. math::
        \mathrm{Nu} = (1 - s)\,\mathrm{Nu}_\mathrm{lam} + s\,\mathrm{Nu}_\mathrm{mixed},
        \qquad s = \tfrac12\left[1 + \tanh\!\frac{\ln(\mathrm{Re}/\mathrm{Re}_c)}{w}\right]

    with Re_c = 5·10⁵ and the correlations of [1]_ (eqs. 7.30 and 7.38). Both meet at Re_c
    to 0.07 % but their slopes differ by a factor 4.6 there (docs/physics.md §4.3); the blend is
    C^∞, so value and gradient are continuous. Below 0.7 Re_c it equals the laminar value,
    above 1.4 Re_c the mixed one, to better than 10⁻⁶ (relative).

    References
    ----------
    .. [1] F. P. Incropera, D. P. DeWitt, T. L. Bergman and A. S. Lavine, *Fundamentals of
       Heat and Mass Transfer*, 6th ed. Hoboken, NJ, USA: Wiley, 2007, §7.2.

    Examples
    --------
    >>> round(float(nusselt_flat_plate(5e5, 0.707)), 1)
    418.4
    """
    re = _f(reynolds)
    s = _smooth_step(jnp.log(re / REYNOLDS_TRANSITION) / transition_width)
    return (1.0 - s) * nusselt_flat_plate_laminar(re, prandtl) + s * nusselt_flat_plate_mixed(
        re, prandtl
    )


# ---------------------------------------------------------------------------------------
# free convection, horizontal plate
# ---------------------------------------------------------------------------------------

# The laminar (0.54 Ra^1/4) and turbulent (0.15 Ra^1/3) upper-surface correlations cross at
# Ra* = (0.54/0.15)^12 ≈ 4.7e6 (not at the tabulated 1e7, where they differ by 6 %).
_RA_CROSS = (0.54 / 0.15) ** 12
_LOG_RA_CROSS = math.log(_RA_CROSS)
_STABILITY_WIDTH = 0.25  # K, the default width of the stable/unstable blend in ΔT


def nusselt_free_horizontal_unstable(
    rayleigh: BatchIn, *, transition_width: float = 0.5
) -> BatchOut:
    r"""Free-convection Nusselt number, upper surface of a hot plate (or lower of a cold one).

    Parameters
    ----------
    rayleigh
        Rayleigh number Ra_L (> 0), with L = area / perimeter. [1]
    transition_width
        Width of the laminar–turbulent blend in ln Ra. [1]

    Returns
    -------
    Average Nusselt number. [1]

    Notes
    -----
    [1]_ eqs. 9.30–9.31: Nu = 0.54 Ra^¼ (10⁴ ≲ Ra ≲ 10⁷) and Nu = 0.15 Ra^⅓
    (10⁷ ≲ Ra ≲ 10¹¹), blended with a tanh step in ln Ra centred where the two cross,
    Ra* = (0.54/0.15)¹² ≈ 4.7·10⁶, so that value and slope are continuous. The turbulent
    form makes h independent of L. Unstable stratification: surface warmer than the air.

    References
    ----------
    .. [1] F. P. Incropera, D. P. DeWitt, T. L. Bergman and A. S. Lavine, *Fundamentals of
       Heat and Mass Transfer*, 6th ed. Hoboken, NJ, USA: Wiley, 2007, §9.6.2.

    Examples
    --------
    >>> round(float(nusselt_free_horizontal_unstable(1e9)), 1)
    150.0
    """
    log_ra = jnp.log(_f(rayleigh))
    s = _smooth_step((log_ra - _LOG_RA_CROSS) / transition_width)
    # Powers as exp(p log Ra): one log for both (and the blend), no power in the derivative.
    return (1.0 - s) * 0.54 * jnp.exp(0.25 * log_ra) + s * 0.15 * jnp.exp(log_ra / 3.0)


def nusselt_free_horizontal_stable(rayleigh: BatchIn) -> BatchOut:
    r"""Free-convection Nusselt number, upper surface of a cold plate (stable; ground at night).

    Parameters
    ----------
    rayleigh
        Rayleigh number Ra_L (> 0). [1]

    Returns
    -------
    Nu = 0.27 Ra^¼ (10⁵ ≲ Ra ≲ 10¹⁰). [1]

    Notes
    -----
    [1]_ eq. 9.32 (lower surface of a hot plate or upper surface of a cold plate).

    References
    ----------
    .. [1] F. P. Incropera, D. P. DeWitt, T. L. Bergman and A. S. Lavine, *Fundamentals of
       Heat and Mass Transfer*, 6th ed. Hoboken, NJ, USA: Wiley, 2007, §9.6.2.

    Examples
    --------
    >>> round(float(nusselt_free_horizontal_stable(1e8)), 2)
    27.0
    """
    return 0.27 * jnp.exp(0.25 * jnp.log(_f(rayleigh)))


def nusselt_free_horizontal(
    rayleigh: BatchIn,
    temperature_difference: BatchIn,
    *,
    stability_width: float = _STABILITY_WIDTH,
) -> BatchOut:
    r"""Free-convection Nusselt number of an upward-facing plate, stable and unstable blended.

    Parameters
    ----------
    rayleigh
        Rayleigh number (from :func:`rayleigh_number`, which is smoothed at ΔT = 0). [1]
    temperature_difference
        Surface minus air temperature ΔT; > 0 unstable (heated from below). [K]
    stability_width
        Width δ of the smooth step in ΔT. [K]

    Returns
    -------
    Average Nusselt number. [1]

    Notes
    -----
    .. math::
        \mathrm{Nu} = (1 - s)\,\mathrm{Nu}_\mathrm{stable} + s\,\mathrm{Nu}_\mathrm{unstable},
        \qquad s = \tfrac12\,[1 + \tanh(\Delta T/\delta)]

    (docs/physics.md §4.4: a smooth step rather than a switch, so the gradient is
    finite at ΔT = 0), with :func:`nusselt_free_horizontal_stable` and
    :func:`nusselt_free_horizontal_unstable`.

    References
    ----------
    .. [1] F. P. Incropera, D. P. DeWitt, T. L. Bergman and A. S. Lavine, *Fundamentals of
       Heat and Mass Transfer*, 6th ed. Hoboken, NJ, USA: Wiley, 2007, §9.6.2.

    Examples
    --------
    >>> round(float(nusselt_free_horizontal(1e9, 5.0)), 1)
    150.0
    """
    s = _smooth_step(_f(temperature_difference) / stability_width)
    return (1.0 - s) * nusselt_free_horizontal_stable(rayleigh) + s * (
        nusselt_free_horizontal_unstable(rayleigh)
    )


# ---------------------------------------------------------------------------------------
# heat-transfer coefficients
# ---------------------------------------------------------------------------------------


def heat_transfer_coefficient_from_nusselt(
    nusselt: BatchIn, thermal_conductivity: BatchIn, characteristic_length: BatchIn
) -> BatchOut:
    r"""Heat-transfer coefficient from a Nusselt number.

    Parameters
    ----------
    nusselt
        Average Nusselt number. [1]
    thermal_conductivity
        Thermal conductivity of the air k_f. [W m⁻¹ K⁻¹]
    characteristic_length
        Length scale of the Nusselt number L. [m]

    Returns
    -------
    h = k_f Nu / L. [W m⁻² K⁻¹]

    Notes
    -----
    Eq. 15 of the paper ([1]_ eq. 6.50).

    References
    ----------
    .. [1] F. P. Incropera, D. P. DeWitt, T. L. Bergman and A. S. Lavine, *Fundamentals of
       Heat and Mass Transfer*, 6th ed. Hoboken, NJ, USA: Wiley, 2007.

    Examples
    --------
    >>> round(float(heat_transfer_coefficient_from_nusselt(187.06, 0.0263, 1.0)), 2)
    4.92
    """
    check_positive(characteristic_length, "characteristic_length", "m")
    check_positive(thermal_conductivity, "thermal_conductivity", "W m⁻¹ K⁻¹")
    return _f(thermal_conductivity) * _f(nusselt) / _f(characteristic_length)


def combine_heat_transfer_coefficients(
    forced: BatchIn, free: BatchIn, *, exponent: float = 3.0
) -> BatchOut:
    r"""Mixed (forced plus free) convection coefficient.

    Parameters
    ----------
    forced
        Forced-convection coefficient h_F. [W m⁻² K⁻¹]
    free
        Free-convection coefficient h_N. [W m⁻² K⁻¹]
    exponent
        n of the combination (3 for assisting or transverse flows). [1]

    Returns
    -------
    h = (h_F^n + h_N^n)^{1/n}. [W m⁻² K⁻¹]

    Notes
    -----
    [1]_ eq. 9.64 (Churchill's combination for mixed convection;
    docs/physics.md §4.5). Each coefficient carries its own length scale; combine coefficients, not
    Nusselt numbers.

    References
    ----------
    .. [1] F. P. Incropera, D. P. DeWitt, T. L. Bergman and A. S. Lavine, *Fundamentals of
       Heat and Mass Transfer*, 6th ed. Hoboken, NJ, USA: Wiley, 2007, §9.9.

    Examples
    --------
    >>> round(float(combine_heat_transfer_coefficients(3.0, 4.0)), 3)
    4.498
    """
    n = int(exponent) if float(exponent).is_integer() else exponent  # x**3: multiplications
    total = _f(forced) ** n + _f(free) ** n
    return jnp.exp(jnp.log(total) / exponent)  # total^(1/n); its derivative reuses the value


def heat_transfer_coefficient_flat_plate(
    surface_temperature: BatchIn,
    air_temperature: BatchIn,
    wind_speed: BatchIn,
    characteristic_length: BatchIn = 1.0,
    *,
    free_convection_length: BatchIn | None = None,
    pressure: BatchIn = STANDARD_PRESSURE,
    air: str = "constant",
    forced_only: bool = False,
    convection_scale: BatchIn = 1.0,
    wind_speed_floor: float = 0.1,
    temperature_difference_floor: float = 0.1,
    stability_width: float = _STABILITY_WIDTH,
) -> BatchOut:
    r"""Convection coefficient of an upward-facing plate: forced flat plate plus free convection.

    Parameters
    ----------
    surface_temperature
        Surface temperature T_s. [K]
    air_temperature
        Free-stream air temperature T_a. [K]
    wind_speed
        Wind speed u (≥ 0; exactly 0 is fine). [m s⁻¹]
    characteristic_length
        Plate length in the wind direction, for Re. [m]
    free_convection_length
        Length scale of free convection (area / perimeter); defaults to
        ``characteristic_length``. In the turbulent regime h_N does not depend on it. [m]
    pressure
        Air pressure (used by ``air="sutherland"``). [Pa]
    air
        Air properties, ``"constant"`` (300 K) or ``"sutherland"`` (at the film
        temperature); see :func:`air_properties`.
    forced_only
        The paper's form: forced convection only, no free convection (for reproduction;
        h → 0 as u → 0).
    convection_scale
        Factor multiplying h (a fitted correction of the correlation's magnitude). [1]
    wind_speed_floor
        u₀ of the wind regularisation √(u² + u₀²). [m s⁻¹]
    temperature_difference_floor
        ΔT₀ of the Rayleigh-number regularisation √(ΔT² + ΔT₀²). [K]
    stability_width
        Width of the smooth stable/unstable step in ΔT. [K]

    Returns
    -------
    Heat-transfer coefficient h. [W m⁻² K⁻¹]

    Notes
    -----
    .. math::
        h = s_c\left(h_F^3 + h_N^3\right)^{1/3},\quad
        h_F = \frac{k_f}{L}\,\mathrm{Nu}(\mathrm{Re}, \mathrm{Pr}),\quad
        h_N = \frac{k_f}{L_N}\,\mathrm{Nu}_N(\mathrm{Ra}, \Delta T)

    with Re from √(u² + u₀²) (eq. 10), the blended flat-plate Nusselt number
    (:func:`nusselt_flat_plate`, eqs. 11–13 as checked), the blended horizontal-plate free
    Nusselt number (:func:`nusselt_free_horizontal`), h from Nu by eq. 15 and the
    combination of :func:`combine_heat_transfer_coefficients` (docs/physics.md §4.5).
    Finite, with finite gradients in every argument, at u = 0 and at ΔT = 0.

    References
    ----------
    .. [1] F. P. Incropera, D. P. DeWitt, T. L. Bergman and A. S. Lavine, *Fundamentals of
       Heat and Mass Transfer*, 6th ed. Hoboken, NJ, USA: Wiley, 2007, §§7.2, 9.6, 9.9.

    Examples
    --------
    >>> round(float(heat_transfer_coefficient_flat_plate(290.0, 285.0, 0.0)), 2)
    3.15
    """
    check_positive(surface_temperature, "surface_temperature", "K")
    check_positive(air_temperature, "air_temperature", "K")
    check_positive(wind_speed, "wind_speed", "m s⁻¹", strict=False)
    check_positive(convection_scale, "convection_scale", strict=False)
    Ts = _f(surface_temperature)
    Ta = _f(air_temperature)
    L = _f(characteristic_length)
    film = 0.5 * (Ts + Ta)
    props = air_properties(film, pressure, variant=air)
    h_forced = _flat_plate_forced(wind_speed, L, props, wind_speed_floor)
    if forced_only:
        return _f(convection_scale) * h_forced
    h_free = _flat_plate_free(
        Ts,
        Ta,
        L if free_convection_length is None else _f(free_convection_length),
        props,
        temperature_difference_floor,
        stability_width,
    )
    return _f(convection_scale) * combine_heat_transfer_coefficients(h_forced, h_free)


def _flat_plate_forced(wind_speed, characteristic_length, props, wind_speed_floor):
    """Forced part of :func:`heat_transfer_coefficient_flat_plate` [W m⁻² K⁻¹].

    Independent of T_s when the air properties are constant (``air="constant"``), so a
    time loop can compute it once for the whole series.
    """
    u = jnp.sqrt(_f(wind_speed) ** 2 + wind_speed_floor**2)
    re = reynolds_number(u, characteristic_length, props.kinematic_viscosity)
    return heat_transfer_coefficient_from_nusselt(
        nusselt_flat_plate(re, props.prandtl_number),
        props.thermal_conductivity,
        characteristic_length,
    )


def _flat_plate_free(Ts, Ta, L_n, props, temperature_difference_floor, stability_width):
    """Free part of :func:`heat_transfer_coefficient_flat_plate` [W m⁻² K⁻¹]."""
    film = 0.5 * (Ts + Ta)
    dT = Ts - Ta
    ra = rayleigh_number(
        dT,
        L_n,
        props.kinematic_viscosity,
        props.thermal_diffusivity,
        film,
        temperature_difference_floor=temperature_difference_floor,
    )
    return heat_transfer_coefficient_from_nusselt(
        nusselt_free_horizontal(ra, dT, stability_width=stability_width),
        props.thermal_conductivity,
        L_n,
    )


def heat_transfer_coefficient_simple(
    surface_temperature: BatchIn,
    air_temperature: BatchIn,
    wind_speed: BatchIn,
    characteristic_length: BatchIn = 1.0,
    *,
    convection_scale: BatchIn = 1.0,
    wind_speed_floor: float = 0.1,
    temperature_difference_floor: float = 0.1,
) -> BatchOut:
    r"""Simple convection coefficient of the paper's eq. 16, smoothed at ΔT = 0 and u = 0.

    Parameters
    ----------
    surface_temperature
        Surface temperature T. [K]
    air_temperature
        Air temperature T_a. [K]
    wind_speed
        Wind speed V_a (≥ 0). [m s⁻¹]
    characteristic_length
        Length scale L. [m]
    convection_scale
        Factor multiplying h. [1]
    wind_speed_floor
        u₀ in √(V_a² + u₀²); 0 gives the printed V_a^0.8 (infinite slope at 0). [m s⁻¹]
    temperature_difference_floor
        ε in (ΔT² + ε²)^{1/6}; 0 gives the printed |ΔT|^⅓. [K]

    Returns
    -------
    Heat-transfer coefficient h. [W m⁻² K⁻¹]

    Notes
    -----
    .. math:: h = 1.7\,(\Delta T^2 + \varepsilon^2)^{1/6} + 6\,\frac{(V_a^2 + u_0^2)^{0.4}}{L^{0.2}}

    Eq. 16 of the paper (docs/physics.md §4.6), in SI units, consistent with turbulent free
    (0.15 Ra^⅓) plus forced (0.037 Re^0.8) convection in air near 300 K. The smoothing
    keeps h and its gradients finite at ΔT = 0 and V_a = 0.

    References
    ----------
    .. [1] F. P. Incropera, D. P. DeWitt, T. L. Bergman and A. S. Lavine, *Fundamentals of
       Heat and Mass Transfer*, 6th ed. Hoboken, NJ, USA: Wiley, 2007 (the correlations
       the simple form condenses).

    Examples
    --------
    >>> round(float(heat_transfer_coefficient_simple(298.0, 290.0, 2.0, 1.0)), 2)
    13.85
    """
    check_positive(surface_temperature, "surface_temperature", "K")
    check_positive(air_temperature, "air_temperature", "K")
    check_positive(wind_speed, "wind_speed", "m s⁻¹", strict=False)
    check_positive(characteristic_length, "characteristic_length", "m")
    free = _simple_free(_f(surface_temperature) - _f(air_temperature), temperature_difference_floor)
    forced = _simple_forced(wind_speed, characteristic_length, wind_speed_floor)
    return _f(convection_scale) * (free + forced)


def _simple_free(temperature_difference, floor):
    """Free part of eq. 16, 1.7 (ΔT² + ε²)^{1/6} [W m⁻² K⁻¹].

    Evaluated by :func:`_sixth_root` (no power, exp or log): this term sits inside every
    Newton iteration of the energy balance.
    """
    q = temperature_difference**2 + floor**2
    return 1.7 * _sixth_root(q)


@jax.custom_jvp
def _sixth_root(q):
    """q^(1/6) for q ≥ 0 without exp or log; relative error ≤ 2.1 ε in float64 and float32.

    √q (one hardware instruction), then its cube root: Kahan's exponent-bits estimate
    (bit pattern ÷ 3 plus a magic constant, a few per cent off) refined by Halley's cubically
    convergent iteration y ← y (y³ + 2s)/(2y³ + s), three times in float64 and twice in
    float32. On XLA's CPU backend this is about 20 % faster per Newton iteration of the
    energy balance than exp(log q / 6) and several times faster than ``q ** (1/6)`` or
    ``cbrt`` (``benchmarks/bench_mcmc.py``). The derivative is defined analytically,
    d(q^⅙) = q^⅙ dq / (6q), so autodiff never differentiates the iteration.
    """
    s = jnp.sqrt(q)
    if s.dtype == jnp.float32:
        bits = jax.lax.bitcast_convert_type(s, jnp.int32)
        y = jax.lax.bitcast_convert_type(bits // 3 + 709921077, jnp.float32)
        n = 2
    else:
        bits = jax.lax.bitcast_convert_type(s, jnp.int64)
        y = jax.lax.bitcast_convert_type(bits // 3 + 0x2A9F7893782DA1CE, jnp.float64)
        n = 3
    for _ in range(n):  # a fixed, unrolled count (not a loop over array values)
        y3 = y * y * y
        y = y * (y3 + 2.0 * s) / (2.0 * y3 + s)
    return jnp.where((s == 0) | jnp.isinf(s), s, y)


@_sixth_root.defjvp
def _sixth_root_jvp(primals, tangents):
    (q,), (dq,) = primals, tangents
    y = _sixth_root(q)
    return y, y * dq / (6.0 * q)


def _simple_forced(wind_speed, characteristic_length, floor):
    """Forced part of eq. 16, 6 (V_a² + u₀²)^0.4 / L^0.2 [W m⁻² K⁻¹] (independent of T_s)."""
    return 6.0 * (_f(wind_speed) ** 2 + floor**2) ** 0.4 / _f(characteristic_length) ** 0.2


def convective_heat_flux(
    heat_transfer_coefficient: BatchIn,
    surface_temperature: BatchIn,
    air_temperature: BatchIn,
) -> BatchOut:
    r"""Convective heat flux from a surface to the air.

    Parameters
    ----------
    heat_transfer_coefficient
        h. [W m⁻² K⁻¹]
    surface_temperature
        T_s. [K]
    air_temperature
        T_∞. [K]

    Returns
    -------
    E_cv = h (T_s − T_∞); positive when the surface loses heat. [W m⁻²]

    Notes
    -----
    Eq. 9 of the paper (Newton's law of cooling, [1]_ eq. 1.3a).

    References
    ----------
    .. [1] F. P. Incropera, D. P. DeWitt, T. L. Bergman and A. S. Lavine, *Fundamentals of
       Heat and Mass Transfer*, 6th ed. Hoboken, NJ, USA: Wiley, 2007.

    Examples
    --------
    >>> float(convective_heat_flux(10.0, 300.0, 290.0))
    100.0
    """
    return _f(heat_transfer_coefficient) * (_f(surface_temperature) - _f(air_temperature))


# ---------------------------------------------------------------------------------------
# the convection options of the thermal model, as components
# ---------------------------------------------------------------------------------------


class AbstractConvection(eqx.Module):
    r"""Interface of a convection option of :class:`~invphys.models.thermal.ThermalModel`.

    A component gives the heat-transfer coefficient h(T_s) of one step, split in two: the
    part that does not depend on the surface temperature, computed once for the whole
    series (:meth:`precompute`, vectorised, outside the time loop), and the rest, evaluated
    in every Newton iteration of every step (:meth:`coefficient`). Subclass it (equinox's
    abstract-or-final pattern: abstract bases, final concrete classes) and pass an
    instance as ``ThermalModel(convection=...)``. An instance is static configuration (every
    field ``eqx.field(static=True)``, hashable); the fitted factor ``convection_scale``
    (docs/physics.md §4.7) multiplies the coefficient in the thermal model, outside the
    component.

    Notes
    -----
    :meth:`~invphys.models.thermal.ThermalModel.simulate` calls, for the whole series,
    ``hoisted = component.precompute(T_a, u, p)`` (each value a series, leading axis the
    steps), then in every Newton iteration of step i
    ``h = convection_scale * component.coefficient(T_s, T_a,i, u_i, p_i, hoisted_i)`` with
    ``hoisted_i`` the step's slice. Both are pure JAX (no Python control flow on values).
    """

    def precompute(
        self, air_temperature: Array, wind_speed: Array, pressure: Array
    ) -> Mapping[str, Array]:
        """The part of h that does not depend on T_s, for the whole series.

        Parameters
        ----------
        air_temperature, wind_speed, pressure
            Series of T_a [K], u [m s⁻¹] and p [Pa], one value per step.

        Returns
        -------
        Dict of series of the same length (sliced per step by :func:`jax.lax.scan`);
        the default ``{}``: nothing to hoist.
        """
        del air_temperature, wind_speed, pressure
        return {}

    def required_params(self) -> tuple[str, ...]:
        """Names of the fitted parameters the component reads (default: none).

        The thermal model passes each, by name, in ``hoisted`` beside the step's slice of
        :meth:`precompute`.
        """
        return ()

    @abc.abstractmethod
    def coefficient(
        self,
        surface_temperature: Array,
        air_temperature: Array,
        wind_speed: Array,
        pressure: Array,
        hoisted: Mapping[str, Array],
    ) -> Array:
        """Heat-transfer coefficient h of one step (before ``convection_scale``).

        Parameters
        ----------
        surface_temperature, air_temperature, wind_speed, pressure
            T_s [K], T_a [K], u [m s⁻¹], p [Pa] of the step.
        hoisted
            The step's slice of :meth:`precompute`, and the parameters named by
            :meth:`required_params` (scalars).

        Returns
        -------
        h. [W m⁻² K⁻¹]
        """


def _check_plate(characteristic_length, air, wind_speed_floor):
    if air not in _AIR_VARIANTS:
        raise ValueError(f"air must be one of {_AIR_VARIANTS}; got {air!r}")
    if not characteristic_length > 0:
        raise ValueError(
            f"characteristic_length must be positive [m]; got {characteristic_length!r}"
        )
    if not wind_speed_floor >= 0:
        raise ValueError(f"wind_speed_floor must be >= 0 [m s⁻¹]; got {wind_speed_floor!r}")


class _AbstractFlatPlate(AbstractConvection):
    """Forced convection over a flat plate (docs/physics.md §4.3); abstract.

    With ``air="constant"`` the forced coefficient does not depend on T_s and is
    precomputed; with ``"sutherland"`` the air properties follow the film temperature and
    it is computed with them in every iteration.
    """

    characteristic_length: float = eqx.field(default=1.0, static=True)
    air: str = eqx.field(default="constant", static=True)
    wind_speed_floor: float = eqx.field(default=0.1, static=True)

    def __check_init__(self):
        _check_plate(self.characteristic_length, self.air, self.wind_speed_floor)

    def precompute(self, air_temperature, wind_speed, pressure):
        if self.air != "constant":  # the film temperature sets ν, k_f, Pr: nothing to hoist
            return {}
        props = air_properties(air_temperature, pressure, variant="constant")
        L = _f(self.characteristic_length)
        return {"h_forced": _flat_plate_forced(wind_speed, L, props, self.wind_speed_floor)}

    def _forced(self, wind_speed, props, hoisted):
        """h_F: hoisted (constant air) or from the film properties ``props``."""
        if "h_forced" in hoisted:
            return hoisted["h_forced"]
        L = _f(self.characteristic_length)
        return _flat_plate_forced(wind_speed, L, props, self.wind_speed_floor)


class FlatPlate(_AbstractFlatPlate):
    r"""Forced flat plate plus free convection, h = (h_F³ + h_N³)^⅓ (physics.md §4.5).

    ``ThermalModel(convection="flat_plate")`` (the default); the same h as
    :func:`heat_transfer_coefficient_flat_plate`. Finite, with finite gradients, at u = 0
    and at ΔT = 0.

    Attributes
    ----------
    characteristic_length
        Plate length in the wind direction, for Re. [m]
    free_convection_length
        Length scale of free convection; ``None``: ``characteristic_length``. [m]
    air
        ``"constant"`` (300 K) or ``"sutherland"`` (:func:`air_properties`).
    wind_speed_floor, temperature_difference_floor
        u₀ and ΔT₀ of the regularisations at u = 0 and ΔT = 0. [m s⁻¹], [K]
    stability_width
        Width of the stable/unstable blend of free convection. [K]

    Examples
    --------
    >>> fp = FlatPlate()
    >>> Ta, u, p = jnp.array([285.0]), jnp.array([0.0]), jnp.array([101325.0])
    >>> hoisted = {k: v[0] for k, v in fp.precompute(Ta, u, p).items()}
    >>> round(float(fp.coefficient(290.0, Ta[0], u[0], p[0], hoisted)), 2)
    3.15
    """

    free_convection_length: float | None = eqx.field(default=None, static=True)
    temperature_difference_floor: float = eqx.field(default=0.1, static=True)
    stability_width: float = eqx.field(default=_STABILITY_WIDTH, static=True)

    def __check_init__(self):
        L_n = self.free_convection_length
        if L_n is not None and not L_n > 0:
            raise ValueError(f"free_convection_length must be positive [m]; got {L_n!r}")

    def coefficient(self, surface_temperature, air_temperature, wind_speed, pressure, hoisted):
        Ts, Ta = surface_temperature, air_temperature
        props = air_properties(0.5 * (Ts + Ta), pressure, variant=self.air)
        L_n = self.free_convection_length
        free = _flat_plate_free(
            Ts,
            Ta,
            _f(self.characteristic_length if L_n is None else L_n),
            props,
            self.temperature_difference_floor,
            self.stability_width,
        )
        forced = self._forced(wind_speed, props, hoisted)
        return combine_heat_transfer_coefficients(forced, free)


class ForcedOnly(_AbstractFlatPlate):
    r"""Forced flat-plate convection only: the paper's form (physics.md §4.5).

    ``ThermalModel(convection="forced_only")``; the same h as
    :func:`heat_transfer_coefficient_flat_plate` with ``forced_only=True`` (h → 0 in calm
    air but for the wind floor). Kept for reproduction.

    Attributes
    ----------
    characteristic_length
        Plate length in the wind direction, for Re. [m]
    air
        ``"constant"`` (300 K) or ``"sutherland"`` (:func:`air_properties`).
    wind_speed_floor
        u₀ of the wind regularisation. [m s⁻¹]

    Examples
    --------
    >>> fo = ForcedOnly(air="sutherland")
    >>> round(float(fo.coefficient(290.0, 285.0, 2.0, 101325.0, {})), 2)
    5.55
    """

    def coefficient(self, surface_temperature, air_temperature, wind_speed, pressure, hoisted):
        film = 0.5 * (surface_temperature + air_temperature)
        props = air_properties(film, pressure, variant=self.air)
        return self._forced(wind_speed, props, hoisted)


class SimpleConvection(AbstractConvection):
    r"""The paper's simple estimate, eq. 16, smoothed at ΔT = 0 and u = 0 (physics.md §4.6).

    ``ThermalModel(convection="simple")``; the same h as
    :func:`heat_transfer_coefficient_simple`. The forced part 6 (u² + u₀²)^0.4 / L^0.2 does
    not depend on T_s and is precomputed.

    Attributes
    ----------
    characteristic_length
        Length scale L. [m]
    wind_speed_floor, temperature_difference_floor
        u₀ and ε of the smoothing. [m s⁻¹], [K]

    Examples
    --------
    >>> sc = SimpleConvection()
    >>> Ta, u, p = jnp.array([290.0]), jnp.array([2.0]), jnp.array([1e5])
    >>> hoisted = {k: v[0] for k, v in sc.precompute(Ta, u, p).items()}
    >>> round(float(sc.coefficient(298.0, Ta[0], u[0], p[0], hoisted)), 2)
    13.85
    """

    characteristic_length: float = eqx.field(default=1.0, static=True)
    wind_speed_floor: float = eqx.field(default=0.1, static=True)
    temperature_difference_floor: float = eqx.field(default=0.1, static=True)

    def __check_init__(self):
        if not self.characteristic_length > 0:
            raise ValueError(
                f"characteristic_length must be positive [m]; got {self.characteristic_length!r}"
            )

    def precompute(self, air_temperature, wind_speed, pressure):
        del air_temperature, pressure
        forced = _simple_forced(wind_speed, self.characteristic_length, self.wind_speed_floor)
        return {"h_forced": forced}

    def coefficient(self, surface_temperature, air_temperature, wind_speed, pressure, hoisted):
        del wind_speed, pressure
        free = _simple_free(
            surface_temperature - air_temperature, self.temperature_difference_floor
        )
        return free + hoisted["h_forced"]


# ---------------------------------------------------------------------------------------
# Monin–Obukhov similarity: bulk transfer over a rough surface (docs/physics.md §4.8)
# ---------------------------------------------------------------------------------------

#: von Kármán constant κ [1] (Högström 1996's review: 0.40 ± 0.01).
VON_KARMAN: float = 0.40
#: Standard acceleration of gravity g [m s⁻²] (CODATA, scipy.constants.g).
GRAVITY: float = _sc.g
#: Default roughness length for momentum z_0m [m]: short grass, 0.008–0.03 m in Wieringa
#: (1993)'s review (J. Wieringa, Boundary-Layer Meteorol. 63, 323-363, 1993, Table I).
ROUGHNESS_LENGTH: float = 0.01
#: Default kB⁻¹ = ln(z_0m/z_0h) [1]: ln 10, z_0h = z_0m/10 (Brutsaert 1982, §5.3; Garratt &
#: Hicks 1973 found kB⁻¹ ≈ 2 over vegetation).
KB_INVERSE: float = math.log(10.0)
#: Businger–Dyer γ of the unstable profiles, φ = (1 − γζ)^(−¼ or −½) (Dyer 1974). [1]
_GAMMA_UNSTABLE = 16.0
#: Beljaars & Holtslag (1991)'s stable coefficients a, b, c, d. [1]
_BH_A, _BH_B, _BH_C, _BH_D = 1.0, 2.0 / 3.0, 5.0, 0.35


def psi_momentum(stability: BatchIn) -> BatchOut:
    r"""Integrated stability function for momentum, ψ_m(ζ).

    Parameters
    ----------
    stability
        ζ = z/L, the height over the Obukhov length (negative unstable). [1]

    Returns
    -------
    ψ_m(ζ); zero at neutral, positive when unstable, negative when stable. [1]

    Notes
    -----
    Unstable (ζ < 0), Paulson (1970) ([1]_) integrated from the Businger–Dyer
    φ_m = (1 − 16ζ)^(−¼) ([3]_):

    .. math:: \psi_m = 2\ln\frac{1+x}{2} + \ln\frac{1+x^2}{2} - 2\arctan x + \frac{\pi}{2},
              \quad x = (1 - 16\zeta)^{1/4}

    Stable (ζ ≥ 0), Beljaars & Holtslag (1991) ([2]_), a = 1, b = 2/3, c = 5, d = 0.35:

    .. math:: \psi_m = -a\zeta - b\left(\zeta - \frac{c}{d}\right)e^{-d\zeta} - \frac{bc}{d}

    Both branches are evaluated on clamped arguments, so value and gradient are finite for
    every ζ (the slope jumps from −4 to −5 at ζ = 0).

    References
    ----------
    .. [1] C. A. Paulson, "The mathematical representation of wind speed and temperature
       profiles in the unstable atmospheric surface layer," J. Appl. Meteor., vol. 9,
       pp. 857-861, 1970, doi:10.1175/1520-0450(1970)009<0857:TMROWS>2.0.CO;2.
    .. [2] A. C. M. Beljaars and A. A. M. Holtslag, "Flux parameterization over land
       surfaces for atmospheric models," J. Appl. Meteor., vol. 30, pp. 327-341, 1991,
       doi:10.1175/1520-0450(1991)030<0327:FPOLSF>2.0.CO;2.
    .. [3] A. J. Dyer, "A review of flux-profile relationships," Boundary-Layer Meteorol.,
       vol. 7, pp. 363-372, 1974, doi:10.1007/BF00240838.

    Examples
    --------
    >>> round(float(psi_momentum(-1.0)), 4), round(float(psi_momentum(1.0)), 4)
    (1.1162, -4.2823)
    """
    zeta = _f(stability)
    zu = jnp.minimum(zeta, 0.0)
    zs = jnp.maximum(zeta, 0.0)
    x = (1.0 - _GAMMA_UNSTABLE * zu) ** 0.25
    unstable = (
        2.0 * jnp.log(0.5 * (1.0 + x))
        + jnp.log(0.5 * (1.0 + x * x))
        - 2.0 * jnp.arctan(x)
        + 0.5 * math.pi
    )
    a, b, c, d = _BH_A, _BH_B, _BH_C, _BH_D
    stable = -a * zs - b * (zs - c / d) * jnp.exp(-d * zs) - b * c / d
    return jnp.where(zeta < 0.0, unstable, stable)


def psi_heat(stability: BatchIn) -> BatchOut:
    r"""Integrated stability function for heat (and water vapour), ψ_h(ζ).

    Parameters
    ----------
    stability
        ζ = z/L (negative unstable). [1]

    Returns
    -------
    ψ_h(ζ); zero at neutral. [1]

    Notes
    -----
    Unstable, Paulson (1970) ([1]_) from φ_h = (1 − 16ζ)^(−½) (Dyer 1974):
    ψ_h = 2 ln((1 + x²)/2), x = (1 − 16ζ)^¼. Stable, Beljaars & Holtslag (1991) ([2]_):

    .. math:: \psi_h = -\left(1 + \frac{2a}{3}\zeta\right)^{3/2}
              - b\left(\zeta - \frac{c}{d}\right)e^{-d\zeta} - \frac{bc}{d} + 1

    The stable ψ_h grows as ζ^{3/2}, so the flux never collapses at a critical Richardson
    number (Beljaars & Holtslag's reason for the form).

    References
    ----------
    .. [1] C. A. Paulson, J. Appl. Meteor., vol. 9, pp. 857-861, 1970.
    .. [2] A. C. M. Beljaars and A. A. M. Holtslag, J. Appl. Meteor., vol. 30,
       pp. 327-341, 1991.

    Examples
    --------
    >>> round(float(psi_heat(-1.0)), 4), round(float(psi_heat(1.0)), 4)
    (1.8812, -4.4339)
    """
    zeta = _f(stability)
    zu = jnp.minimum(zeta, 0.0)
    zs = jnp.maximum(zeta, 0.0)
    unstable = 2.0 * jnp.log(0.5 * (1.0 + jnp.sqrt(1.0 - _GAMMA_UNSTABLE * zu)))
    a, b, c, d = _BH_A, _BH_B, _BH_C, _BH_D
    stable = (
        -((1.0 + 2.0 * a * zs / 3.0) ** 1.5) - b * (zs - c / d) * jnp.exp(-d * zs) - b * c / d + 1.0
    )
    return jnp.where(zeta < 0.0, unstable, stable)


def _profile_integrals(zeta, z, z0m, z0h):
    """Φ_m, Φ_h: ln(z/z0) − ψ(z/L) + ψ(z0/L), for momentum and heat [1]."""
    phi_m = jnp.log(z / z0m) - psi_momentum(zeta) + psi_momentum(zeta * z0m / z)
    phi_h = jnp.log(z / z0h) - psi_heat(zeta) + psi_heat(zeta * z0h / z)
    return phi_m, phi_h


def _stability_gap(zeta, args):
    """g(ζ) = ζ Φ_h(ζ) − Ri_b Φ_m(ζ)²: zero at the Obukhov stability of the bulk Ri_b."""
    rib, z, z0m, z0h = args
    phi_m, phi_h = _profile_integrals(zeta, z, z0m, z0h)
    return zeta * phi_h - rib * phi_m**2


def _gap_and_slope(zeta, args):
    """g(ζ) and dg/dζ, elementwise (forward mode: any shape)."""
    return jax.jvp(lambda x: _stability_gap(x, args), (zeta,), (jnp.ones_like(zeta),))


def _stability_newton(iterations, args):
    """ζ by Newton's method on t = ln|ζ| (the sign is Ri_b's): t = ln|Ri_b Φ_m²/Φ_h|.

    In t the equation is near-linear over the whole range (|ζ| from 10⁻⁶ to 10⁵): its
    slope is 1 minus the elasticity d ln|F|/d ln|ζ|, above 1 when unstable and between 0
    and 1 when stable; steps are capped at 3 in t.
    """
    rib, z, z0m, z0h = args
    neutral = rib == 0.0
    sign = jnp.where(rib < 0.0, -1.0, 1.0)
    magnitude = jnp.where(neutral, 1.0, jnp.abs(rib))

    def gap(t):
        phi_m, phi_h = _profile_integrals(sign * jnp.exp(t), z, z0m, z0h)
        return t - jnp.log(magnitude * phi_m**2 / phi_h)

    phi_m0, phi_h0 = _profile_integrals(jnp.zeros_like(magnitude), z, z0m, z0h)
    t0 = jnp.log(magnitude * phi_m0**2 / phi_h0)  # ln|ζ₀|, ζ₀ the neutral estimate

    def body(_, t):
        h, dh = jax.jvp(gap, (t,), (jnp.ones_like(t),))
        step = -h / jnp.where(dh > 0.05, dh, 0.05)
        return t + jnp.clip(jnp.where(jnp.isfinite(step), step, 0.0), -3.0, 3.0)

    t = jax.lax.fori_loop(0, iterations, body, t0)
    return jnp.where(neutral, 0.0, sign * jnp.exp(t))


@functools.partial(jax.custom_jvp, nondiff_argnums=(0,))
def _stability(iterations, args):
    return _stability_newton(iterations, args)


@_stability.defjvp
def _stability_jvp(iterations, primals, tangents):
    (args,) = primals
    (dargs,) = tangents
    zeta = _stability_newton(iterations, args)
    _, dg_dzeta = _gap_and_slope(zeta, args)
    _, dg = jax.jvp(lambda a: _stability_gap(zeta, a), (args,), (dargs,))
    return zeta, -dg / dg_dzeta  # the implicit-function theorem; iterations not unrolled


def bulk_richardson_number(
    surface_temperature: BatchIn,
    air_temperature: BatchIn,
    wind_speed: BatchIn,
    measurement_height: BatchIn,
) -> BatchOut:
    r"""Bulk Richardson number between the surface and the measurement height.

    Parameters
    ----------
    surface_temperature
        T_s. [K]
    air_temperature
        T_a at the measurement height. [K]
    wind_speed
        u at the measurement height (> 0). [m s⁻¹]
    measurement_height
        z of the wind and air temperature. [m]

    Returns
    -------
    Ri_b = g z (T_a − T_s) / (T_a u²); negative when the surface is warmer (unstable). [1]

    Notes
    -----
    Temperatures stand for potential temperatures: the dry-adiabatic correction Γ_d z is
    under 0.1 K at 10 m and is left out (docs/physics.md §4.8).

    Examples
    --------
    >>> round(float(bulk_richardson_number(300.0, 290.0, 2.0, 2.0)), 4)
    -0.1691
    """
    Ta = _f(air_temperature)
    u = _f(wind_speed)
    return GRAVITY * _f(measurement_height) * (Ta - _f(surface_temperature)) / (Ta * u * u)


def obukhov_stability(
    bulk_richardson: BatchIn,
    measurement_height: BatchIn,
    roughness_length: BatchIn,
    heat_roughness_length: BatchIn,
    *,
    iterations: int = 6,
) -> BatchOut:
    r"""The stability ζ = z/L that makes Monin–Obukhov profiles reproduce a bulk Ri_b.

    Parameters
    ----------
    bulk_richardson
        Ri_b (:func:`bulk_richardson_number`). [1]
    measurement_height
        z. [m]
    roughness_length
        z_0m, for momentum. [m]
    heat_roughness_length
        z_0h, for heat. [m]
    iterations
        Fixed count of safeguarded Newton iterations (jit-friendly). [1]

    Returns
    -------
    ζ = z/L. [1] Its derivatives are those of the root (the implicit-function theorem,
    :func:`jax.custom_jvp`), in forward and reverse mode; the iterations are not unrolled.

    Notes
    -----
    With u_* = κu/Φ_m and θ_* = κ(T_a − T_s)/Φ_h, L = u_*² T_a/(κ g θ_*), so

    .. math:: \zeta = \mathrm{Ri}_b\,\frac{\Phi_m(\zeta)^2}{\Phi_h(\zeta)},\qquad
              \Phi_x(\zeta) = \ln\frac{z}{z_{0x}} - \psi_x(\zeta) + \psi_x\!\left(
              \frac{z_{0x}}{z}\zeta\right)

    (e.g. [1]_ §4.2). It solves g(ζ) = ζ Φ_h − Ri_b Φ_m² = 0 by Newton's method from the
    neutral estimate Ri_b Φ_m(0)²/Φ_h(0), kept in the root's bracket ([ζ₀, 0] unstable,
    [ζ₀, ∞) stable). With Beljaars & Holtslag's stable functions a root exists for every
    Ri_b > 0.

    References
    ----------
    .. [1] J. R. Garratt, *The Atmospheric Boundary Layer*. Cambridge, U.K.: Cambridge Univ.
       Press, 1992, ch. 3-4.

    Examples
    --------
    >>> round(float(obukhov_stability(0.0, 10.0, 0.01, 0.001)), 6)
    0.0
    """
    shape = jnp.broadcast_shapes(
        *(
            jnp.shape(v)
            for v in (bulk_richardson, measurement_height, roughness_length, heat_roughness_length)
        )
    )
    args = tuple(
        jnp.broadcast_to(_f(v), shape)
        for v in (bulk_richardson, measurement_height, roughness_length, heat_roughness_length)
    )
    return _stability(int(iterations), args)


def aerodynamic_resistance_heat(
    surface_temperature: BatchIn,
    air_temperature: BatchIn,
    wind_speed: BatchIn,
    measurement_height: BatchIn,
    roughness_length: BatchIn,
    kb_inverse: BatchIn = 2.0,
    *,
    iterations: int = 6,
) -> BatchOut:
    r"""Aerodynamic resistance to heat transfer r_ah of Monin–Obukhov similarity.

    Parameters
    ----------
    surface_temperature
        T_s (radiometric surface temperature standing for the aerodynamic one). [K]
    air_temperature
        T_a at ``measurement_height``. [K]
    wind_speed
        u at ``measurement_height`` (> 0; floor it for calm air). [m s⁻¹]
    measurement_height
        z of wind and temperature above the surface (displacement height removed). [m]
    roughness_length
        z_0m. [m]
    kb_inverse
        kB⁻¹ = ln(z_0m/z_0h), so z_0h = z_0m e^(−kB⁻¹). [1]
    iterations
        Newton iterations of the stability (:func:`obukhov_stability`). [1]

    Returns
    -------
    r_ah = Φ_m Φ_h / (κ² u). [s m⁻¹] The sensible heat flux is H = ρ c_p (T_s − T_a)/r_ah.

    Notes
    -----
    Neutral limit: r_ah = ln(z/z_0m) ln(z/z_0h)/(κ² u) (the log law, [1]_ eq. 4.2.12).
    docs/physics.md §4.8.

    References
    ----------
    .. [1] W. Brutsaert, *Evaporation into the Atmosphere*. Dordrecht, The Netherlands:
       Reidel, 1982, ch. 4.
    .. [2] J. L. Monteith and M. H. Unsworth, *Principles of Environmental Physics*, 4th ed.
       Oxford, U.K.: Academic Press, 2013, ch. 16.

    Examples
    --------
    >>> r = aerodynamic_resistance_heat(290.0, 290.0, 2.0, 2.0, 0.01, 2.0)
    >>> round(float(r), 3)  # neutral: ln(200) ln(200 e^2) / (0.16 × 2)
    120.84
    """
    z = _f(measurement_height)
    z0m = _f(roughness_length)
    z0h = z0m * jnp.exp(-_f(kb_inverse))
    u = _f(wind_speed)
    rib = bulk_richardson_number(surface_temperature, air_temperature, u, z)
    zeta = obukhov_stability(rib, z, z0m, z0h, iterations=iterations)
    phi_m, phi_h = _profile_integrals(zeta, z, z0m, z0h)
    return phi_m * phi_h / (VON_KARMAN**2 * u)


#: Beljaars (1995)'s gustiness: β of u_eff² = u² + (β w_*)² and the mixed-layer depth z_i
#: of the convective velocity w_* = (g z_i H/(ρ c_p T))^⅓. [1], [m]
GUSTINESS_BETA: float = 1.0
MIXED_LAYER_DEPTH: float = 1000.0


def convective_velocity(
    sensible_heat_flux: BatchIn,
    air_temperature: BatchIn,
    density: BatchIn,
    mixed_layer_depth: float = MIXED_LAYER_DEPTH,
) -> BatchOut:
    r"""Deardorff's convective velocity scale w_* of an unstable surface layer.

    Parameters
    ----------
    sensible_heat_flux
        H, positive upwards (negative values count as 0). [W m⁻²]
    air_temperature
        T_a. [K]
    density
        ρ of the air. [kg m⁻³]
    mixed_layer_depth
        z_i. [m]

    Returns
    -------
    w_* = (g z_i max(H, 0)/(ρ c_p T_a))^⅓. [m s⁻¹]

    Notes
    -----
    Beljaars (1995) ([1]_) adds β w_* to the wind, u_eff² = u² + (β w_*)², β = 1,
    z_i = 1000 m, so that similarity keeps the free-convection flux of calm sunny hours
    instead of an h that runs away or vanishes as u → 0 (docs/physics.md §4.8).

    References
    ----------
    .. [1] A. C. M. Beljaars, "The parametrization of surface fluxes in large-scale
       models under free convection," Q. J. R. Meteorol. Soc., vol. 121, pp. 255-270,
       1995, doi:10.1002/qj.49712152203.

    Examples
    --------
    >>> round(float(convective_velocity(200.0, 300.0, 1.0)), 3)
    1.867
    """
    kinematic = jnp.maximum(_f(sensible_heat_flux), 0.0) / (_f(density) * SPECIFIC_HEAT_AIR)
    # cube root of a non-negative value; its derivative is finite where H > 0
    buoyancy = GRAVITY * mixed_layer_depth * kinematic / _f(air_temperature)
    return jnp.where(buoyancy > 0.0, jnp.cbrt(jnp.where(buoyancy > 0.0, buoyancy, 1.0)), 0.0)


class MoninObukhov(AbstractConvection):
    r"""Bulk transfer with Monin–Obukhov similarity, h = ρ c_p / r_ah (physics.md §4.8).

    ``ThermalModel(convection="monin_obukhov")``. The coefficient is ρ c_p/r_ah with
    :func:`aerodynamic_resistance_heat` (log profiles, Businger–Dyer/Paulson unstable and
    Beljaars–Holtslag stable functions, the Obukhov length solved in every evaluation),
    ρ = p/(R_d T_a). Calm air: the wind is u_eff = (u² + u₀² + (β w_*)²)^½ with Beljaars
    (1995)'s convective velocity w_* of the flux itself (:func:`convective_velocity`,
    ``gustiness_iterations`` fixed-point steps), the free-convection limit; stable calm
    air keeps u₀. The latent heat of the thermal model uses the same h, so the same
    resistance. Parameters (:meth:`required_params`): ``roughness_length`` z_0m [m] and
    ``kb_inverse`` kB⁻¹ = ln(z_0m/z_0h) [1].

    Attributes
    ----------
    measurement_height
        Height of the wind and air-temperature measurements above the displacement
        height. [m]
    wind_speed_floor
        u₀, which keeps Ri_b finite in calm stable air. [m s⁻¹]
    free_convection
        Add the convective velocity to the wind (default True).
    iterations
        Newton iterations of the stability. [1]
    gustiness_iterations
        Fixed-point steps of w_* (each contracts its error by ⅓ or more). [1]

    Examples
    --------
    >>> mo = MoninObukhov(measurement_height=2.0)
    >>> hoisted = {"roughness_length": 0.01, "kb_inverse": 2.0}
    >>> round(float(mo.coefficient(290.0, 290.0, 2.0, 101325.0, hoisted)), 3)
    10.136
    """

    measurement_height: float = eqx.field(default=2.0, static=True)
    wind_speed_floor: float = eqx.field(default=0.1, static=True)
    free_convection: bool = eqx.field(default=True, static=True)
    iterations: int = eqx.field(default=6, static=True)
    gustiness_iterations: int = eqx.field(default=4, static=True)

    def __check_init__(self):
        if not self.measurement_height > 0:
            raise ValueError(
                f"measurement_height must be positive [m]; got {self.measurement_height!r}"
            )
        if not self.wind_speed_floor > 0:
            raise ValueError(f"wind_speed_floor must be > 0 [m s⁻¹]; got {self.wind_speed_floor!r}")

    def required_params(self) -> tuple[str, ...]:
        return ("roughness_length", "kb_inverse")

    def coefficient(self, surface_temperature, air_temperature, wind_speed, pressure, hoisted):
        Ts, Ta = _f(surface_temperature), _f(air_temperature)
        rho_cp = air_density(Ta, pressure) * SPECIFIC_HEAT_AIR
        u2 = _f(wind_speed) ** 2 + self.wind_speed_floor**2

        def h_at(u):
            r_ah = aerodynamic_resistance_heat(
                Ts,
                Ta,
                u,
                self.measurement_height,
                hoisted["roughness_length"],
                hoisted["kb_inverse"],
                iterations=self.iterations,
            )
            return rho_cp / r_ah

        h = h_at(jnp.sqrt(u2))
        if not self.free_convection:
            return h
        rho = rho_cp / SPECIFIC_HEAT_AIR

        def gust(_, h):
            w = GUSTINESS_BETA * convective_velocity(h * (Ts - Ta), Ta, rho)
            return h_at(jnp.sqrt(u2 + w * w))

        return jax.lax.fori_loop(0, self.gustiness_iterations, gust, h)
