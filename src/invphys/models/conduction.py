r"""Heat conduction into a surface and the interior temperature (docs/physics.md §5).

Pure :mod:`jax.numpy` physics (layer 1), SI units (K, m, s, W m⁻², J m⁻² K⁻¹), all fluxes
per unit area. ``jit``-, ``vmap``- and ``grad``-safe; value checks (negative R, C, k,
thickness, a time step that is not positive) run on concrete inputs only and raise
:class:`ValueError`, inside compiled code they are no-ops.

Contents:

- material groups: :func:`r_value` (eq. 18), :func:`thermal_diffusivity` (eq. 19),
  :func:`thermal_inertia`, :func:`thermal_depth` (eq. 21 with the period);
- :func:`conductive_heat_flux` (eq. 17);
- the **interior node** C dT_int/dt = (T_s − T_int)/R (the consistent reading of eq. 20):
  :func:`interior_node_update` (exact exponential, stable for any step),
  :func:`interior_node_flux_coefficients` (the step-average conductive flux, affine in
  T_s, as the surface energy balance needs it), and the **semi-infinite tie**
  :func:`semi_infinite_node` (ω R C = 1, one thermal inertia);
- the **multi-layer 1-D slab**: :func:`slab_grid` (graded grid), :func:`slab_step`
  (backward-Euler step, a tridiagonal solve) and :func:`slab_step_response` (the same
  step, affine in the surface temperature), with a fixed, adiabatic or film bottom
  boundary.

Sign convention: a positive conductive flux leaves the surface into the body.
"""

# No ``from __future__ import annotations`` here: equinox's ``AbstractClassVar`` (the
# declared class variables of :class:`AbstractConduction`) cannot be a string annotation.
import abc
import math
from collections.abc import Mapping
from typing import ClassVar, NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
from equinox import AbstractClassVar
from jaxtyping import Array, ArrayLike, Float

from invphys.constants import DIURNAL_PERIOD
from invphys.internal._validation import _concrete, check_positive

__all__ = [
    "r_value",
    "thermal_diffusivity",
    "thermal_inertia",
    "thermal_depth",
    "conductive_heat_flux",
    "interior_node_update",
    "interior_node_flux_coefficients",
    "semi_infinite_node",
    "SLAB_BOTTOMS",
    "slab_grid",
    "SlabResponse",
    "slab_step_response",
    "slab_step",
    "INTERIOR_FILM_COEFFICIENT",
    "ConductionInit",
    "AbstractConduction",
    "InteriorNode",
    "SemiInfinite",
    "RValue",
    "Slab",
    "SOIL_VOLUMETRIC_HEAT_CAPACITY",
    "TOP_LAYER_THICKNESS",
    "soil_column_grid",
    "two_layer_admittance",
    "two_layer_temperature_ratio",
    "SoilColumn",
]

BatchIn = Float[ArrayLike, "*batch"]
BatchOut = Float[Array, "*batch"]
Cells = Float[ArrayLike, "n_cells"]
CellsOut = Float[Array, "n_cells"]
CellProperty = Float[ArrayLike, "n_cells"] | float

#: Bottom boundary conditions of the slab.
SLAB_BOTTOMS = ("fixed", "adiabatic", "film")


def _f(x):
    return jnp.asarray(x, dtype=float)


def _omega(period):
    return 2.0 * jnp.pi / _f(period)


# ---------------------------------------------------------------------------------------
# material groups (eqs. 17-21)
# ---------------------------------------------------------------------------------------


def r_value(thickness: BatchIn, thermal_conductivity: BatchIn) -> BatchOut:
    r"""Thermal resistance (R-value) of a layer per unit area.

    Parameters
    ----------
    thickness
        Layer thickness L. [m]
    thermal_conductivity
        Thermal conductivity k. [W m⁻¹ K⁻¹]

    Returns
    -------
    R = L / k. [m² K W⁻¹]

    Notes
    -----
    Eq. 18 of the paper. Tabulated building R-values often include the surface films
    (ISO 6946: R_se = 0.04, R_si = 0.13 m² K W⁻¹); with explicit convection the exterior
    film is then counted twice — pass the material's own R (docs/physics.md §5.1).

    References
    ----------
    .. [1] F. P. Incropera, D. P. DeWitt, T. L. Bergman and A. S. Lavine, *Fundamentals of
       Heat and Mass Transfer*, 6th ed. Hoboken, NJ, USA: Wiley, 2007, eq. 3.6.

    Examples
    --------
    >>> float(r_value(0.2, 0.8))
    0.25
    """
    check_positive(thickness, "thickness", "m")
    check_positive(thermal_conductivity, "thermal_conductivity", "W m⁻¹ K⁻¹")
    return _f(thickness) / _f(thermal_conductivity)


def thermal_diffusivity(
    thermal_conductivity: BatchIn, density: BatchIn, specific_heat: BatchIn
) -> BatchOut:
    r"""Thermal diffusivity of a material.

    Parameters
    ----------
    thermal_conductivity
        k. [W m⁻¹ K⁻¹]
    density
        ρ. [kg m⁻³]
    specific_heat
        c_p. [J kg⁻¹ K⁻¹]

    Returns
    -------
    κ = k / (ρ c_p). [m² s⁻¹]

    Notes
    -----
    Eq. 19 of the paper.

    References
    ----------
    .. [1] F. P. Incropera, D. P. DeWitt, T. L. Bergman and A. S. Lavine, *Fundamentals of
       Heat and Mass Transfer*, 6th ed. Hoboken, NJ, USA: Wiley, 2007, eq. 2.19.

    Examples
    --------
    >>> round(float(thermal_diffusivity(0.8, 2300.0, 880.0)) * 1e7, 3)
    3.953
    """
    check_positive(thermal_conductivity, "thermal_conductivity", "W m⁻¹ K⁻¹")
    check_positive(density, "density", "kg m⁻³")
    check_positive(specific_heat, "specific_heat", "J kg⁻¹ K⁻¹")
    return _f(thermal_conductivity) / (_f(density) * _f(specific_heat))


def thermal_inertia(
    thermal_conductivity: BatchIn, density: BatchIn, specific_heat: BatchIn
) -> BatchOut:
    r"""Thermal inertia (thermal effusivity) of a material.

    Parameters
    ----------
    thermal_conductivity
        k. [W m⁻¹ K⁻¹]
    density
        ρ. [kg m⁻³]
    specific_heat
        c_p. [J kg⁻¹ K⁻¹]

    Returns
    -------
    I = √(k ρ c_p). [J m⁻² K⁻¹ s⁻½]

    Notes
    -----
    A periodic surface temperature of amplitude θ and angular frequency ω drives a
    surface flux of amplitude I √ω θ into a semi-infinite solid ([1]_, §2.6); I is the one
    thermal property a diurnal series of surface temperature constrains (Price [2]_).

    References
    ----------
    .. [1] H. S. Carslaw and J. C. Jaeger, *Conduction of Heat in Solids*, 2nd ed. Oxford,
       U.K.: Clarendon Press, 1959.
    .. [2] J. C. Price, "Thermal inertia mapping: a new view of the Earth," J. Geophys.
       Res., vol. 82, no. 18, pp. 2582-2590, 1977, doi:10.1029/JB082i018p02582.

    Examples
    --------
    >>> round(float(thermal_inertia(0.8, 2300.0, 880.0)), 1)
    1272.5
    """
    check_positive(thermal_conductivity, "thermal_conductivity", "W m⁻¹ K⁻¹")
    check_positive(density, "density", "kg m⁻³")
    check_positive(specific_heat, "specific_heat", "J kg⁻¹ K⁻¹")
    return jnp.sqrt(_f(thermal_conductivity) * _f(density) * _f(specific_heat))


def thermal_depth(
    thermal_conductivity: BatchIn,
    density: BatchIn,
    specific_heat: BatchIn,
    period: BatchIn = DIURNAL_PERIOD,
) -> BatchOut:
    r"""Thermal (skin) depth of a periodic temperature wave.

    Parameters
    ----------
    thermal_conductivity
        k. [W m⁻¹ K⁻¹]
    density
        ρ. [kg m⁻³]
    specific_heat
        c_p. [J kg⁻¹ K⁻¹]
    period
        Period P of the forcing (86 400 s: the diurnal cycle). [s]

    Returns
    -------
    h_d = √(2κ/ω), ω = 2π/P; the amplitude falls by 1/e per h_d. [m]

    Notes
    -----
    .. math:: h_d = \sqrt{\frac{2\kappa}{\omega}} = \sqrt{\frac{2k}{\omega\rho c_p}}

    Eq. 21 of the paper with the period the printed "2π" lacks (docs/physics.md §5.2, §12).

    References
    ----------
    .. [1] H. S. Carslaw and J. C. Jaeger, *Conduction of Heat in Solids*, 2nd ed. Oxford,
       U.K.: Clarendon Press, 1959, §2.6.

    Examples
    --------
    >>> round(float(thermal_depth(0.8, 2300.0, 880.0)), 4)
    0.1043
    """
    check_positive(period, "period", "s")
    kappa = thermal_diffusivity(thermal_conductivity, density, specific_heat)
    return jnp.sqrt(2.0 * kappa / _omega(period))


def conductive_heat_flux(
    surface_temperature: BatchIn, interior_temperature: BatchIn, r_value: BatchIn
) -> BatchOut:
    r"""Conductive heat flux from the surface through a resistance.

    Parameters
    ----------
    surface_temperature
        T_s. [K]
    interior_temperature
        Temperature behind the resistance T_int. [K]
    r_value
        R-value R. [m² K W⁻¹]

    Returns
    -------
    E_cd = (T_s − T_int) / R; positive into the body. [W m⁻²]

    Notes
    -----
    Eq. 17 of the paper, per unit area.

    References
    ----------
    .. [1] F. P. Incropera, D. P. DeWitt, T. L. Bergman and A. S. Lavine, *Fundamentals of
       Heat and Mass Transfer*, 6th ed. Hoboken, NJ, USA: Wiley, 2007, §3.1.

    Examples
    --------
    >>> float(conductive_heat_flux(300.0, 295.0, 0.25))
    20.0
    """
    check_positive(r_value, "r_value", "m² K W⁻¹")
    return (_f(surface_temperature) - _f(interior_temperature)) / _f(r_value)


# ---------------------------------------------------------------------------------------
# interior node (eq. 20, consistent form)
# ---------------------------------------------------------------------------------------


def _check_node(r_value, heat_capacity, time_step, far_side_r_value=None):
    check_positive(r_value, "r_value", "m² K W⁻¹")
    check_positive(heat_capacity, "heat_capacity", "J m⁻² K⁻¹")
    check_positive(time_step, "time_step", "s")
    if far_side_r_value is not None:
        check_positive(far_side_r_value, "far_side_r_value", "m² K W⁻¹")


def _node_terms(r_value, heat_capacity, time_step, far_side_temperature, far_side_r_value):
    """Equilibrium weights and decay of the node over one step.

    Returns (alpha, beta, decay, phi) with T_eq = alpha T_s + beta, T_next = T_eq +
    (T - T_eq) decay and the step-mean node temperature T_eq + (T - T_eq) phi.
    """
    g1 = 1.0 / _f(r_value)
    if far_side_r_value is None:
        g2 = jnp.zeros_like(g1)
        tf = jnp.zeros_like(g1)
    else:
        g2 = 1.0 / _f(far_side_r_value)
        tf = _f(far_side_temperature)
    gt = g1 + g2
    a = _f(time_step) * gt / _f(heat_capacity)
    decay = jnp.exp(-a)
    phi = -jnp.expm1(-a) / a  # (1 - e^-a)/a, → 1 as a → 0
    return g1 / gt, g2 * tf / gt, decay, phi, g1


def interior_node_update(
    interior_temperature: BatchIn,
    surface_temperature: BatchIn,
    r_value: BatchIn,
    heat_capacity: BatchIn,
    time_step: BatchIn,
    *,
    far_side_temperature: BatchIn | None = None,
    far_side_r_value: BatchIn | None = None,
) -> BatchOut:
    r"""Advance the interior node one step, exactly for a surface temperature held over the step.

    Parameters
    ----------
    interior_temperature
        Node temperature at the start of the step T_int. [K]
    surface_temperature
        Surface temperature of the step T_s (from the step's energy balance). [K]
    r_value
        Resistance between surface and node R. [m² K W⁻¹]
    heat_capacity
        Heat capacity of the node per unit area C. [J m⁻² K⁻¹]
    time_step
        Δt. [s]
    far_side_temperature
        Temperature on the far side of a wall (logged interior air or a fitted constant),
        used with ``far_side_r_value``. [K]
    far_side_r_value
        Resistance from the node to the far side; ``None``: no far side (the ground, or a
        body whose far side is insulated). [m² K W⁻¹]

    Returns
    -------
    Node temperature at the end of the step. [K]

    Notes
    -----
    The node obeys C dT_int/dt = (T_s − T_int)/R [+ (T_f − T_int)/R_f] (docs/physics.md §5.3, the
    consistent form of eq. 20). With T_s and T_f held over the step the solution is exact:

    .. math::
        T_\mathrm{int} \leftarrow T_\mathrm{eq} + (T_\mathrm{int} - T_\mathrm{eq})\,
        e^{-\Delta t/\tau},\quad
        T_\mathrm{eq} = \frac{T_s/R + T_f/R_f}{1/R + 1/R_f},\quad
        \tau = \frac{C}{1/R + 1/R_f}

    (T_eq = T_s without a far side), stable and non-oscillating for any Δt.

    References
    ----------
    .. [1] H. S. Carslaw and J. C. Jaeger, *Conduction of Heat in Solids*, 2nd ed. Oxford,
       U.K.: Clarendon Press, 1959 (lumped capacity).

    Examples
    --------
    >>> round(float(interior_node_update(280.0, 290.0, 0.1, 1e5, 1e4)), 4)
    286.3212
    """
    _check_node(r_value, heat_capacity, time_step, far_side_r_value)
    alpha, beta, decay, _, _ = _node_terms(
        r_value, heat_capacity, time_step, far_side_temperature, far_side_r_value
    )
    return _node_advance(interior_temperature, surface_temperature, alpha, beta, decay)


def interior_node_flux_coefficients(
    interior_temperature: BatchIn,
    r_value: BatchIn,
    heat_capacity: BatchIn,
    time_step: BatchIn,
    *,
    far_side_temperature: BatchIn | None = None,
    far_side_r_value: BatchIn | None = None,
) -> tuple[BatchOut, BatchOut]:
    r"""Step-mean conductive flux into the interior node as an affine function of T_s.

    Parameters
    ----------
    interior_temperature
        Node temperature at the start of the step. [K]
    r_value
        Resistance between surface and node R. [m² K W⁻¹]
    heat_capacity
        Heat capacity of the node C. [J m⁻² K⁻¹]
    time_step
        Δt. [s]
    far_side_temperature, far_side_r_value
        Optional far side, as in :func:`interior_node_update`. [K], [m² K W⁻¹]

    Returns
    -------
    ``(g0, g1)``: the mean flux leaving the surface over the step is g0 + g1 T_s.
    [W m⁻²], [W m⁻² K⁻¹]

    Notes
    -----
    The flux is (T_s − T̄_int)/R with T̄_int the node's exact mean temperature over the step,
    so that the energy the surface conducts over the step equals, to rounding, what the
    node and the far side take up (:func:`interior_node_update`). Without a far side

    .. math:: E_{cd} = \frac{C\,(1 - e^{-\Delta t/(RC)})}{\Delta t}\,(T_s - T_\mathrm{int}),

    which tends to (T_s − T_int)/R (eq. 17) as Δt → 0.

    References
    ----------
    .. [1] H. S. Carslaw and J. C. Jaeger, *Conduction of Heat in Solids*, 2nd ed. Oxford,
       U.K.: Clarendon Press, 1959.

    Examples
    --------
    >>> g0, g1 = interior_node_flux_coefficients(280.0, 0.1, 1e5, 60.0)
    >>> round(float(g0 + g1 * 290.0), 3)  # ≈ (290 − 280)/0.1
    99.701
    """
    _check_node(r_value, heat_capacity, time_step, far_side_r_value)
    alpha, beta, _, phi, g = _node_terms(
        r_value, heat_capacity, time_step, far_side_temperature, far_side_r_value
    )
    return _node_flux(interior_temperature, alpha, beta, phi, g)


def _node_flux(interior_temperature, alpha, beta, phi, g):
    """(g0, g1) from :func:`_node_terms` (split so a time loop can hoist the terms)."""
    g1 = g * (1.0 - alpha * (1.0 - phi))
    g0 = -g * (beta * (1.0 - phi) + phi * _f(interior_temperature))
    return g0, g1


def _node_advance(interior_temperature, surface_temperature, alpha, beta, decay):
    """The exact node update from :func:`_node_terms`."""
    t_eq = alpha * _f(surface_temperature) + beta
    return t_eq + (_f(interior_temperature) - t_eq) * decay


def semi_infinite_node(
    thermal_inertia: BatchIn, period: BatchIn = DIURNAL_PERIOD
) -> tuple[BatchOut, BatchOut]:
    r"""Resistance and heat capacity of the node that mimics a semi-infinite solid at ω.

    Parameters
    ----------
    thermal_inertia
        I = √(k ρ c_p). [J m⁻² K⁻¹ s⁻½]
    period
        Forcing period P (86 400 s: diurnal), ω = 2π/P. [s]

    Returns
    -------
    ``(r_value, heat_capacity)``: R = 1/(I √(2ω)) [m² K W⁻¹] and C = I √(2/ω)
    [J m⁻² K⁻¹].

    Notes
    -----
    With R = h_d/(2k) and C = ρ c_p h_d (ω R C = 1) one node reproduces the semi-infinite
    solid's periodic surface flux exactly at ω: magnitude I √ω |θ| and a 45° lead over
    the surface temperature (docs/physics.md §5.4; the consistent form of the paper's eq. 20).
    The node temperature is then an effective temperature about one skin depth down
    (amplitude 1/√2 of the surface's, lagging 45°), not a thermometer reading. Other
    frequencies are not exact (the node under-damps the harmonics).

    References
    ----------
    .. [1] H. S. Carslaw and J. C. Jaeger, *Conduction of Heat in Solids*, 2nd ed. Oxford,
       U.K.: Clarendon Press, 1959, §2.6.

    Examples
    --------
    >>> r, c = semi_infinite_node(1272.5)
    >>> round(float(r), 5), round(float(c) / 1e5, 4)
    (0.06516, 2.1103)
    """
    check_positive(thermal_inertia, "thermal_inertia", "J m⁻² K⁻¹ s⁻½")
    check_positive(period, "period", "s")
    w = _omega(period)
    inertia = _f(thermal_inertia)
    return 1.0 / (inertia * jnp.sqrt(2.0 * w)), inertia * jnp.sqrt(2.0 / w)


# ---------------------------------------------------------------------------------------
# multi-layer slab
# ---------------------------------------------------------------------------------------


def _grid_cells_semi_infinite(cells_per_skin_depth: int, growth: float, skin_depths: float):
    """Static cell count and fractions (of one skin depth) of the graded grid."""
    m = int(cells_per_skin_depth)
    g = float(growth)
    if g == 1.0:
        n = int(math.ceil(skin_depths * m))
        return [1.0 / m] * n
    first = (g - 1.0) / (g**m - 1.0)
    n = int(math.ceil(math.log(1.0 + skin_depths * (g**m - 1.0)) / math.log(g) - 1e-12))
    return [first * g**i for i in range(n)]


def slab_grid(
    skin_depth: BatchIn,
    *,
    thickness: float | None = None,
    cells_per_skin_depth: int = 10,
    growth: float = 1.2,
    skin_depths: float = 5.0,
    n_cells: int | None = None,
) -> CellsOut:
    r"""Cell thicknesses of a graded 1-D grid, fine at the surface.

    Parameters
    ----------
    skin_depth
        Thermal depth h_d of the forcing (:func:`thermal_depth`). [m] May be traced (the
        cell count never depends on it when ``thickness`` is ``None``).
    thickness
        Total thickness of a wall (a concrete float). ``None``: a thick body (the
        ground), the grid then reaches at least ``skin_depths`` × h_d. [m]
    cells_per_skin_depth
        Number of cells in the first skin depth (about 10 is enough for 1 %). [1]
    growth
        Ratio of successive cell thicknesses (≥ 1). [1]
    skin_depths
        Depth of a thick body's grid in skin depths (3–5: the bottom then sees under
        5 % / 0.7 % of the surface amplitude). [1]
    n_cells
        Cell count of a wall grid; by default the smallest count with about
        ``cells_per_skin_depth`` cells in its first skin depth (needs a concrete
        ``skin_depth``). [1]

    Returns
    -------
    Thicknesses of the cells from the surface down. [m]

    Notes
    -----
    Geometric grading Δx_i = Δx₀ gⁱ (docs/physics.md §5.6). For a thick body
    Δx₀ = h_d (g − 1)/(g^m − 1) puts exactly m cells in the first skin depth and the cell
    count is ⌈log(1 + s(g^m − 1))/log g⌉, fixed by the dimensionless settings alone, so a
    traced h_d (a fitted conductivity) keeps the program's shapes static. For a wall the
    grading is rescaled so the cells add up to the thickness.

    References
    ----------
    .. [1] S. V. Patankar, *Numerical Heat Transfer and Fluid Flow*. Washington, DC, USA:
       Hemisphere, 1980, ch. 4.

    Examples
    --------
    >>> dx = slab_grid(0.1)
    >>> dx.shape, round(float(dx[:10].sum()), 6), float(dx.sum()) >= 0.5
    ((19,), 0.1, True)
    """
    check_positive(skin_depth, "skin_depth", "m")
    if growth < 1.0:
        raise ValueError(f"growth must be >= 1; got {growth!r}")
    if cells_per_skin_depth < 1:
        raise ValueError(f"cells_per_skin_depth must be >= 1; got {cells_per_skin_depth!r}")
    hd = _f(skin_depth)
    if thickness is None:
        frac = _grid_cells_semi_infinite(cells_per_skin_depth, growth, skin_depths)
        return hd * jnp.asarray(frac)
    check_positive(thickness, "thickness", "m")
    if n_cells is None:
        h = _concrete(skin_depth)
        if h is None:
            raise ValueError("slab_grid with a thickness needs n_cells when skin_depth is traced")
        frac = _grid_cells_semi_infinite(
            cells_per_skin_depth, growth, float(thickness) / float(h) + 1e-9
        )
        n_cells = len(frac)
    rel = jnp.asarray([growth**i for i in range(int(n_cells))])
    return float(thickness) * rel / jnp.sum(rel)


class SlabResponse(NamedTuple):
    """One implicit slab step as an affine function of the surface temperature T_s.

    The cell temperatures at the end of the step are ``offset + slope * T_s``; the flux
    leaving the surface into the slab is ``flux_offset + flux_slope * T_s``.
    """

    offset: Array
    slope: Array
    flux_offset: Array
    flux_slope: Array


def _check_slab(cell_thickness, thermal_conductivity, density, specific_heat, time_step):
    check_positive(cell_thickness, "cell_thickness", "m")
    check_positive(thermal_conductivity, "thermal_conductivity", "W m⁻¹ K⁻¹")
    check_positive(density, "density", "kg m⁻³")
    check_positive(specific_heat, "specific_heat", "J kg⁻¹ K⁻¹")
    check_positive(time_step, "time_step", "s")


def slab_step_response(
    temperatures: Cells,
    cell_thickness: Cells,
    thermal_conductivity: CellProperty,
    density: CellProperty,
    specific_heat: CellProperty,
    time_step: float | Array,
    *,
    bottom: str = "adiabatic",
    bottom_temperature: float | Array | None = None,
    bottom_film_coefficient: float | Array | None = None,
) -> SlabResponse:
    r"""One backward-Euler step of the slab, as an affine function of the surface temperature.

    Parameters
    ----------
    temperatures
        Cell temperatures at the start of the step, surface cell first. [K]
    cell_thickness
        Cell thicknesses (:func:`slab_grid`). [m]
    thermal_conductivity, density, specific_heat
        Per cell (arrays) or uniform (scalars): k [W m⁻¹ K⁻¹], ρ [kg m⁻³],
        c_p [J kg⁻¹ K⁻¹]. Layers of different materials are cells with different values.
    time_step
        Δt (any positive step: backward Euler is unconditionally stable). [s]
    bottom
        ``"fixed"`` (the bottom face held at ``bottom_temperature``), ``"adiabatic"``
        (no flux) or ``"film"`` (a film coefficient ``bottom_film_coefficient`` to an
        interior air temperature ``bottom_temperature``).
    bottom_temperature
        Bottom or interior-air temperature at the end of the step. [K]
    bottom_film_coefficient
        Interior film coefficient (e.g. 7.7 W m⁻² K⁻¹, ISO 6946's R_si = 0.13). [W m⁻² K⁻¹]

    Returns
    -------
    :class:`SlabResponse`: the end-of-step temperatures and the surface flux, each affine
    in the end-of-step surface temperature T_s (two tridiagonal solves).

    Notes
    -----
    Finite volumes, cell-centred; the surface temperature sits on the top face, half a
    cell above the first node (conductance 2k₀/Δx₀), cell faces use the series
    conductance 1/(Δx_i/2k_i + Δx_{i+1}/2k_{i+1}). Backward Euler:

    .. math::
        \frac{\rho_i c_i \Delta x_i}{\Delta t}(T_i' - T_i) = K_{i-\frac12}(T_{i-1}' - T_i')
        - K_{i+\frac12}(T_i' - T_{i+1}'),\quad T_{-1}' = T_s

    The step conserves energy exactly: the surface flux times Δt equals the change of
    Σ ρ c Δx T plus the energy leaving at the bottom. Solved with
    :func:`jax.lax.linalg.tridiagonal_solve`.

    References
    ----------
    .. [1] S. V. Patankar, *Numerical Heat Transfer and Fluid Flow*. Washington, DC, USA:
       Hemisphere, 1980, ch. 4.

    Examples
    --------
    >>> dx = slab_grid(0.1)
    >>> r = slab_step_response(jnp.full(dx.shape, 280.0), dx, 0.8, 2300.0, 880.0, 60.0)
    >>> round(float(r.flux_offset + r.flux_slope * 280.0), 9)  # isothermal: no flux
    0.0
    """
    if bottom not in SLAB_BOTTOMS:
        raise ValueError(f"bottom must be one of {SLAB_BOTTOMS}; got {bottom!r}")
    if bottom in ("fixed", "film") and bottom_temperature is None:
        raise ValueError(f"bottom={bottom!r} needs bottom_temperature")
    if bottom == "film" and bottom_film_coefficient is None:
        raise ValueError("bottom='film' needs bottom_film_coefficient")
    _check_slab(cell_thickness, thermal_conductivity, density, specific_heat, time_step)
    T = _f(temperatures)
    dx = _f(cell_thickness)
    n = dx.shape[0]
    if T.shape != (n,):
        raise ValueError(f"temperatures has shape {T.shape}; expected ({n},) like cell_thickness")
    k = jnp.broadcast_to(_f(thermal_conductivity), (n,))
    cap = jnp.broadcast_to(_f(density) * _f(specific_heat), (n,)) * dx / _f(time_step)
    half = dx / (2.0 * k)  # half-cell resistances
    k_top = 1.0 / half[0]
    k_face = 1.0 / (half[:-1] + half[1:])  # (n-1,)
    if bottom == "adiabatic":
        k_bot = jnp.zeros(())
        tb = jnp.zeros(())
    elif bottom == "fixed":
        k_bot = 1.0 / half[-1]
        tb = _f(bottom_temperature)
    else:
        check_positive(bottom_film_coefficient, "bottom_film_coefficient", "W m⁻² K⁻¹")
        k_bot = 1.0 / (half[-1] + 1.0 / _f(bottom_film_coefficient))
        tb = _f(bottom_temperature)
    zero = jnp.zeros((1,))
    upper_k = jnp.concatenate([k_face, jnp.reshape(k_bot, (1,))])  # conductance below cell i
    lower_k = jnp.concatenate([jnp.reshape(k_top, (1,)), k_face])  # conductance above cell i
    d = cap + upper_k + lower_k
    dl = jnp.concatenate([zero, -k_face])
    du = jnp.concatenate([-k_face, zero])
    e0 = jnp.zeros((n,)).at[0].set(1.0)
    en = jnp.zeros((n,)).at[-1].set(1.0)
    rhs = jnp.stack([cap * T + en * (k_bot * tb), e0 * k_top], axis=-1)  # (n, 2)
    sol = jax.lax.linalg.tridiagonal_solve(dl, d, du, rhs)
    u, v = sol[:, 0], sol[:, 1]
    return SlabResponse(u, v, -k_top * u[0], k_top * (1.0 - v[0]))


def slab_step(
    temperatures: Cells,
    surface_temperature: float | Array,
    cell_thickness: Cells,
    thermal_conductivity: CellProperty,
    density: CellProperty,
    specific_heat: CellProperty,
    time_step: float | Array,
    *,
    bottom: str = "adiabatic",
    bottom_temperature: float | Array | None = None,
    bottom_film_coefficient: float | Array | None = None,
) -> tuple[CellsOut, Array]:
    r"""One backward-Euler step of the slab under a given end-of-step surface temperature.

    Parameters
    ----------
    temperatures
        Cell temperatures at the start of the step. [K]
    surface_temperature
        Surface (top-face) temperature at the end of the step. [K]
    cell_thickness, thermal_conductivity, density, specific_heat, time_step, bottom, bottom_temperature, bottom_film_coefficient
        As in :func:`slab_step_response`.

    Returns
    -------
    ``(temperatures, surface_flux)``: the cell temperatures at the end of the step [K] and
    the heat flux entering the slab at its top face over the step [W m⁻²].

    Notes
    -----
    :func:`slab_step_response` evaluated at ``surface_temperature``.

    References
    ----------
    .. [1] S. V. Patankar, *Numerical Heat Transfer and Fluid Flow*. Washington, DC, USA:
       Hemisphere, 1980, ch. 4.

    Examples
    --------
    >>> dx = slab_grid(0.1)
    >>> T, q = slab_step(jnp.full(dx.shape, 280.0), 281.0, dx, 0.8, 2300.0, 880.0, 60.0)
    >>> bool(q > 0) and bool(T[0] > 280.0)
    True
    """
    r = slab_step_response(
        temperatures,
        cell_thickness,
        thermal_conductivity,
        density,
        specific_heat,
        time_step,
        bottom=bottom,
        bottom_temperature=bottom_temperature,
        bottom_film_coefficient=bottom_film_coefficient,
    )
    ts = _f(surface_temperature)
    return r.offset + r.slope * ts, r.flux_offset + r.flux_slope * ts


# ---------------------------------------------------------------------------------------
# conduction back-ends as components of ThermalModel
# ---------------------------------------------------------------------------------------

#: ISO 6946 interior surface resistance R_si = 0.13 m² K W⁻¹ as a film coefficient.
INTERIOR_FILM_COEFFICIENT = 1.0 / 0.13


class ConductionInit(NamedTuple):
    """What :meth:`AbstractConduction.init` hands to the time loop.

    Attributes
    ----------
    state
        The state before the first step (scalar or 1-D; see the component's
        ``state_names`` and ``state_units``).
    constants
        Pytree of step-independent values, computed once before the time loop (the node's
        weights and decay, the slab's grid and properties, the R-value).
    forcing
        Pytree of per-step series (leading axis: the steps; e.g. the far-side
        temperature), sliced by :func:`jax.lax.scan`; ``{}`` when there are none.
    """

    state: Array
    constants: object
    forcing: object


class AbstractConduction(eqx.Module):
    r"""Interface of a conduction back-end of :class:`~invphys.models.thermal.ThermalModel`.

    A back-end turns the heat conducted into the body over one step into an affine
    function of the step's surface temperature, E_cd = g₀ + g₁ T_s (docs/physics.md §5),
    and advances its own state once T_s is solved. Subclass it (equinox's
    abstract-or-final pattern: abstract bases, final concrete classes) and pass an
    instance as ``ThermalModel(conduction=...)``. An instance is static configuration
    (every field ``eqx.field(static=True)``, hashable); the values to fit come in
    ``params``.

    Attributes
    ----------
    parameters
        Class variable: the ``params`` keys the back-end needs, mapped to their units.
    optional_parameters
        Class variable: the ``params`` keys it reads when present, mapped to their units.
    state_names, state_units
        Class variables: the names and units of the state's components (the state is a
        scalar, a 1-D array, or ``()``-shaped dummy when there is none).

    Notes
    -----
    :meth:`~invphys.models.thermal.ThermalModel.simulate` calls, for the whole series,
    ``init = component.init(params, drivers, time_step)`` (once, outside the time loop),
    then in every step of one :func:`jax.lax.scan`, with ``x`` the step's slice of
    ``init.forcing``:

    1. ``g0, g1 = component.flux_coefficients(state, init.constants, x)``;
    2. T_s solves the balance with E_cd = g0 + g1 T_s (safeguarded Newton, implicit
       differentiation);
    3. ``state = component.advance(state, T_s, init.constants, x)``;
    4. ``component.interior_temperature(state, init.constants, x)`` and
       ``component.cell_temperatures(state)`` go to the result.

    Every method is pure JAX on the state (no Python control flow on values).
    """

    parameters: AbstractClassVar[Mapping[str, str]]
    optional_parameters: AbstractClassVar[Mapping[str, str]]
    state_names: AbstractClassVar[tuple[str, ...]]
    state_units: AbstractClassVar[tuple[str, ...]]

    def required_params(self) -> tuple[str, ...]:
        """Names ``params`` must hold for this back-end (``parameters``' keys)."""
        return tuple(self.parameters)

    def check(self, params: Mapping, drivers) -> None:
        """Raise :class:`ValueError` when ``params``/``drivers`` lack what the back-end needs
        beyond :meth:`required_params` (e.g. a far side); the default checks nothing."""
        del params, drivers

    @abc.abstractmethod
    def init(self, params: Mapping[str, Array], drivers, time_step: Array) -> ConductionInit:
        """Initial state, hoisted constants and per-step forcing.

        Parameters
        ----------
        params
            The model's parameter dict (values already float arrays).
        drivers
            The :class:`~invphys.models.thermal.Drivers` of the run (n steps).
        time_step
            Δt. [s]

        Returns
        -------
        :class:`ConductionInit`.
        """

    @abc.abstractmethod
    def flux_coefficients(self, state: Array, constants, forcing) -> tuple[Array, Array]:
        """``(g0, g1)``: the step's conducted flux is g0 + g1 T_s. [W m⁻²], [W m⁻² K⁻¹]"""

    @abc.abstractmethod
    def advance(self, state: Array, surface_temperature: Array, constants, forcing) -> Array:
        """The state at the end of the step, with the solved T_s [K] held over it."""

    def interior_temperature(self, state: Array, constants, forcing) -> Array:
        """``ThermalResult.interior_temperature`` after the step; default the state. [K]"""
        del constants, forcing
        return state

    def cell_temperatures(self, state: Array) -> Array | None:
        """``ThermalResult.slab_temperature`` after the step; default ``None``. [K]"""
        del state
        return None


def _series(drivers, value) -> Array:
    return jnp.zeros(drivers.air_temperature.shape[:1]) + value


class _AbstractNode(AbstractConduction):
    """One lumped node behind a resistance (docs/physics.md §5.3-5.4); abstract."""

    state_names: ClassVar[tuple[str, ...]] = ("interior_temperature",)
    state_units: ClassVar[tuple[str, ...]] = ("K",)

    @abc.abstractmethod
    def _node(self, params: Mapping) -> tuple[Array, Array, Array | None]:
        """(R, C, R_f or None) from the params."""

    def init(self, params, drivers, time_step):
        R, C, R2 = self._node(params)
        t_init = params["interior_temperature_initial"]  # a required parameter
        far = None
        if R2 is not None:
            if drivers.interior_air_temperature is not None:
                far = _f(drivers.interior_air_temperature)
            else:
                far = _series(drivers, params.get("far_side_temperature", t_init))
        # The node's weights and decay depend on R, C and Δt only (β also on the far
        # side's series): computed once, before the time loop, not in every step.
        _check_node(R, C, time_step, R2)
        alpha, beta, decay, phi, g = _node_terms(R, C, time_step, far, R2)
        return ConductionInit(t_init, (alpha, decay, phi, g), {"beta": _series(drivers, beta)})

    def flux_coefficients(self, state, constants, forcing):
        alpha, _, phi, g = constants
        return _node_flux(state, alpha, forcing["beta"], phi, g)

    def advance(self, state, surface_temperature, constants, forcing):
        alpha, decay, _, _ = constants
        return _node_advance(state, surface_temperature, alpha, forcing["beta"], decay)


class InteriorNode(_AbstractNode):
    r"""Interior node C dT_int/dt = (T_s − T_int)/R [+ (T_f − T_int)/R_f] (physics.md §5.3).

    ``ThermalModel(conduction="interior_node")``. Exact exponential update
    (:func:`interior_node_update`), step-mean flux (:func:`interior_node_flux_coefficients`).

    Parameters: ``r_value`` [m² K W⁻¹], ``heat_capacity`` [J m⁻² K⁻¹],
    ``interior_temperature_initial`` [K]; optional ``far_side_r_value`` [m² K W⁻¹] to a far
    side at ``Drivers.interior_air_temperature``, else ``far_side_temperature`` [K], else
    ``interior_temperature_initial``. State: ``interior_temperature`` [K].

    Examples
    --------
    >>> node = InteriorNode()
    >>> p = {"r_value": jnp.asarray(0.1), "heat_capacity": jnp.asarray(1e5),
    ...      "interior_temperature_initial": jnp.asarray(280.0)}
    >>> class D(NamedTuple):
    ...     air_temperature: Array
    ...     interior_air_temperature: Array | None = None
    >>> init = node.init(p, D(jnp.zeros(2)), jnp.asarray(1e4))
    >>> round(float(node.advance(init.state, 290.0, init.constants,
    ...                          {"beta": init.forcing["beta"][0]})), 4)
    286.3212
    """

    parameters: ClassVar[Mapping[str, str]] = {
        "r_value": "m² K W⁻¹",
        "heat_capacity": "J m⁻² K⁻¹",
        "interior_temperature_initial": "K",
    }
    optional_parameters: ClassVar[Mapping[str, str]] = {
        "far_side_r_value": "m² K W⁻¹",
        "far_side_temperature": "K",
    }

    def _node(self, params):
        return params["r_value"], params["heat_capacity"], params.get("far_side_r_value")


class SemiInfinite(_AbstractNode):
    r"""The node tied to a semi-infinite solid at the forcing frequency (physics.md §5.4).

    ``ThermalModel(conduction="semi_infinite")``: R = 1/(I√(2ω)), C = I√(2/ω)
    (:func:`semi_infinite_node`), ω = 2π/``period``.

    Parameters: ``thermal_inertia`` [J m⁻² K⁻¹ s⁻½], ``interior_temperature_initial`` [K].
    State: ``interior_temperature`` [K] (an effective temperature about one skin depth
    down).

    Attributes
    ----------
    period
        Forcing period P. [s]

    Examples
    --------
    >>> SemiInfinite().required_params()
    ('thermal_inertia', 'interior_temperature_initial')
    """

    period: float = eqx.field(default=DIURNAL_PERIOD, static=True)
    parameters: ClassVar[Mapping[str, str]] = {
        "thermal_inertia": "J m⁻² K⁻¹ s⁻½",
        "interior_temperature_initial": "K",
    }
    optional_parameters: ClassVar[Mapping[str, str]] = {}

    def _node(self, params):
        R, C = semi_infinite_node(params["thermal_inertia"], self.period)
        return R, C, None


class RValue(AbstractConduction):
    r"""A pure resistance, no storage: E_cd = (T_s − T_far)/R (physics.md §5.5).

    ``ThermalModel(conduction="r_value")``. The far side is ``Drivers.interior_air_temperature``,
    else ``params["interior_temperature"]``, else ``interior_temperature_initial`` [K].

    Parameters: ``r_value`` [m² K W⁻¹]. State: none (a ``()``-shaped zero);
    ``ThermalResult.interior_temperature`` is the far-side temperature.

    Examples
    --------
    >>> rv = RValue()
    >>> g0, g1 = rv.flux_coefficients(jnp.zeros(()), 0.5, {"far": jnp.asarray(280.0)})
    >>> float(g0), float(g1)  # E_cd = (T_s − 280)/0.5
    (-560.0, 2.0)
    """

    parameters: ClassVar[Mapping[str, str]] = {"r_value": "m² K W⁻¹"}
    optional_parameters: ClassVar[Mapping[str, str]] = {
        "interior_temperature": "K",
        "interior_temperature_initial": "K",
    }
    state_names: ClassVar[tuple[str, ...]] = ()
    state_units: ClassVar[tuple[str, ...]] = ()

    def check(self, params, drivers):
        if drivers.interior_air_temperature is None:
            if not ({"interior_temperature", "interior_temperature_initial"} & set(params)):
                raise ValueError(
                    "conduction='r_value' needs Drivers.interior_air_temperature or "
                    "params['interior_temperature']"
                )

    def init(self, params, drivers, time_step):
        del time_step
        if drivers.interior_air_temperature is not None:
            far = _f(drivers.interior_air_temperature)
        else:
            far = _series(
                drivers,
                params.get("interior_temperature", params.get("interior_temperature_initial")),
            )
        return ConductionInit(jnp.zeros(()), params["r_value"], {"far": far})

    def flux_coefficients(self, state, constants, forcing):
        R = constants
        return -forcing["far"] / R, 1.0 / R

    def advance(self, state, surface_temperature, constants, forcing):
        return state

    def interior_temperature(self, state, constants, forcing):
        return forcing["far"]


class Slab(AbstractConduction):
    r"""Implicit multi-layer 1-D slab on a graded grid (physics.md §5.6).

    ``ThermalModel(conduction="slab", slab_bottom=..., slab_thickness=..., ...)`` or
    ``ThermalModel(conduction=Slab(bottom=..., thickness=..., n_cells=...))``. One
    backward-Euler step per time step (:func:`slab_step_response`) on the grid of
    :func:`slab_grid` from the skin depth of the params' k, ρ, c_p at ``period``.

    Parameters: ``thermal_conductivity`` [W m⁻¹ K⁻¹], ``density`` [kg m⁻³],
    ``specific_heat`` [J kg⁻¹ K⁻¹], ``interior_temperature_initial`` [K] (the uniform initial
    profile); with a ``"fixed"`` or ``"film"`` bottom, ``Drivers.interior_air_temperature``,
    else ``bottom_temperature`` [K], else ``interior_temperature_initial``; with ``"film"``,
    ``interior_film_coefficient`` [W m⁻² K⁻¹] (default 1/0.13). State:
    ``cell_temperature`` [K], shape (cells,), surface cell first (also
    ``ThermalResult.interior_temperature`` and ``slab_temperature``).

    Attributes
    ----------
    bottom
        One of :data:`SLAB_BOTTOMS`.
    thickness
        Wall thickness; ``None``: a thick body ``skin_depths`` deep. [m]
    n_cells
        Cell count of a wall (``None``: 20 with a thickness). [1]
    cells_per_skin_depth, growth, skin_depths
        Grid settings of :func:`slab_grid`. [1]
    period
        Forcing period of the skin depth. [s]

    Examples
    --------
    >>> Slab(bottom="film", thickness=0.2).required_params()[:2]
    ('thermal_conductivity', 'density')
    """

    bottom: str = eqx.field(default="adiabatic", static=True)
    thickness: float | None = eqx.field(default=None, static=True)
    n_cells: int | None = eqx.field(default=None, static=True)
    cells_per_skin_depth: int = eqx.field(default=10, static=True)
    growth: float = eqx.field(default=1.2, static=True)
    skin_depths: float = eqx.field(default=5.0, static=True)
    period: float = eqx.field(default=DIURNAL_PERIOD, static=True)

    parameters: ClassVar[Mapping[str, str]] = {
        "thermal_conductivity": "W m⁻¹ K⁻¹",
        "density": "kg m⁻³",
        "specific_heat": "J kg⁻¹ K⁻¹",
        "interior_temperature_initial": "K",
    }
    optional_parameters: ClassVar[Mapping[str, str]] = {
        "bottom_temperature": "K",
        "interior_film_coefficient": "W m⁻² K⁻¹",
    }
    state_names: ClassVar[tuple[str, ...]] = ("cell_temperature",)
    state_units: ClassVar[tuple[str, ...]] = ("K",)

    def __check_init__(self):
        if self.bottom not in SLAB_BOTTOMS:
            raise ValueError(f"bottom must be one of {SLAB_BOTTOMS}; got {self.bottom!r}")
        if self.thickness is not None and self.thickness <= 0:
            raise ValueError(f"thickness must be positive [m]; got {self.thickness!r}")

    def check(self, params, drivers):
        if self.bottom == "film":
            if drivers.interior_air_temperature is None and "bottom_temperature" not in params:
                raise ValueError(
                    "slab_bottom='film' needs Drivers.interior_air_temperature or "
                    "params['bottom_temperature']"
                )

    def init(self, params, drivers, time_step):
        k, rho, c = params["thermal_conductivity"], params["density"], params["specific_heat"]
        hd = thermal_depth(k, rho, c, self.period)
        n_cells = self.n_cells
        if self.thickness is not None and n_cells is None:
            n_cells = 20
        dx = slab_grid(
            hd,
            thickness=self.thickness,
            cells_per_skin_depth=self.cells_per_skin_depth,
            growth=self.growth,
            skin_depths=self.skin_depths,
            n_cells=n_cells,
        )
        t_init = params["interior_temperature_initial"]  # a required parameter
        forcing = {}
        if self.bottom != "adiabatic":
            if drivers.interior_air_temperature is not None:
                forcing["far"] = _f(drivers.interior_air_temperature)
            else:
                forcing["far"] = _series(drivers, params.get("bottom_temperature", t_init))
        film = params.get("interior_film_coefficient", INTERIOR_FILM_COEFFICIENT)
        constants = (dx, k, rho, c, time_step, film)
        return ConductionInit(jnp.zeros(dx.shape) + t_init, constants, forcing)

    def _response(self, state, constants, forcing):
        dx, k, rho, c, dt, film = constants
        return slab_step_response(
            state,
            dx,
            k,
            rho,
            c,
            dt,
            bottom=self.bottom,
            bottom_temperature=forcing.get("far"),
            bottom_film_coefficient=film,
        )

    def flux_coefficients(self, state, constants, forcing):
        r = self._response(state, constants, forcing)
        return r.flux_offset, r.flux_slope

    def advance(self, state, surface_temperature, constants, forcing):
        r = self._response(state, constants, forcing)
        return r.offset + r.slope * surface_temperature

    def cell_temperatures(self, state):
        return state


# ---------------------------------------------------------------------------------------
# the two-layer soil column
# ---------------------------------------------------------------------------------------

#: Volumetric heat capacity ρc of a soil layer when ``params`` has none: Oke's dry sandy
#: soil (ρ = 1600 kg m⁻³, c = 800 J kg⁻¹ K⁻¹, Table 4.1). [J m⁻³ K⁻¹]
SOIL_VOLUMETRIC_HEAT_CAPACITY = 1.28e6
#: Default thickness of the soil column's distinct top layer. [m]
TOP_LAYER_THICKNESS = 0.02


def soil_column_grid(
    top_layer_thickness: BatchIn,
    skin_depth: BatchIn,
    *,
    top_cells: int = 5,
    cells_per_skin_depth: int = 10,
    growth: float = 1.2,
    skin_depths: float = 5.0,
) -> CellsOut:
    r"""Cell thicknesses of a two-layer soil column: a uniform top layer over a graded body.

    Parameters
    ----------
    top_layer_thickness
        Thickness d of the top layer (may be traced). [m]
    skin_depth
        Damping depth h_d of the deep layer at the forcing period (may be traced). [m]
    top_cells
        Number of equal cells in the top layer (static). [1]
    cells_per_skin_depth, growth, skin_depths
        The graded grid below the top layer (:func:`slab_grid` of ``skin_depth``): it
        reaches ``skin_depths`` h_d below the interface. [1]

    Returns
    -------
    Thicknesses of the cells from the surface down; the first ``top_cells`` belong to the
    top layer, so the interface is a cell face. [m]

    Notes
    -----
    The cell count depends on the static settings only, so fitted d and h_d keep the
    program's shapes static (docs/physics.md §5.7).

    References
    ----------
    .. [1] S. V. Patankar, *Numerical Heat Transfer and Fluid Flow*. Washington, DC, USA:
       Hemisphere, 1980, ch. 4.

    Examples
    --------
    >>> dx = soil_column_grid(0.02, 0.1)
    >>> dx.shape, round(float(dx[:5].sum()), 6), float(dx.sum()) >= 0.52
    ((24,), 0.02, True)
    """
    check_positive(top_layer_thickness, "top_layer_thickness", "m")
    if top_cells < 1:
        raise ValueError(f"top_cells must be >= 1; got {top_cells!r}")
    below = slab_grid(
        skin_depth,
        cells_per_skin_depth=cells_per_skin_depth,
        growth=growth,
        skin_depths=skin_depths,
    )
    top = jnp.full((int(top_cells),), 1.0) * _f(top_layer_thickness) / int(top_cells)
    return jnp.concatenate([top, below])


def two_layer_admittance(
    thermal_inertia_top: BatchIn,
    thermal_inertia: BatchIn,
    top_layer_thickness: BatchIn,
    volumetric_heat_capacity_top: BatchIn,
    period: BatchIn = DIURNAL_PERIOD,
) -> BatchOut:
    r"""Surface admittance of a layer over a half-space under periodic forcing (complex).

    Parameters
    ----------
    thermal_inertia_top, thermal_inertia
        I₁ of the top layer and I₂ of the half-space below. [J m⁻² K⁻¹ s⁻½]
    top_layer_thickness
        d. [m]
    volumetric_heat_capacity_top
        C₁ = ρ₁c₁ of the top layer. [J m⁻³ K⁻¹]
    period
        P, ω = 2π/P. [s]

    Returns
    -------
    Y = Ĝ/θ̂: the complex amplitude of the heat flux into the ground per unit complex
    amplitude of the surface temperature, θ(0, t) = Re(θ̂ e^{iωt}). [W m⁻² K⁻¹]

    Notes
    -----
    With q_j = (1 + i)/δ_j, δ_j = √(2κ_j/ω), κ₁ = I₁²/C₁², and the effusivities
    e_j = k_j q_j = I_j √(iω), continuity of temperature and flux at z = d gives
    ([1]_ §3.7, the composite slab; docs/physics.md §5.7)

    .. math::
        Y = e_1\,\frac{e_2 + e_1\tanh(q_1 d)}{e_1 + e_2\tanh(q_1 d)},

    which is e₂ for d → 0 and e₁ for d → ∞ (a homogeneous half-space: |Y| = I√ω, a 45°
    lead).

    References
    ----------
    .. [1] H. S. Carslaw and J. C. Jaeger, *Conduction of Heat in Solids*, 2nd ed. Oxford,
       U.K.: Clarendon Press, 1959, §2.6 and §3.7.

    Examples
    --------
    >>> y = two_layer_admittance(800.0, 800.0, 0.02, 1.28e6)
    >>> round(float(abs(y)), 3), round(float(jnp.angle(y, deg=True)), 3)  # I√ω, a 45° lead
    (6.822, 45.0)
    """
    w = _omega(period)
    i1 = _f(thermal_inertia_top).astype(complex)
    i2 = _f(thermal_inertia).astype(complex)
    s = jnp.sqrt(1j * w)
    e1, e2 = i1 * s, i2 * s
    kappa1 = (i1 / _f(volumetric_heat_capacity_top)) ** 2
    q1 = s / jnp.sqrt(kappa1)
    t = jnp.tanh(q1 * _f(top_layer_thickness))
    return e1 * (e2 + e1 * t) / (e1 + e2 * t)


def two_layer_temperature_ratio(
    depth: BatchIn,
    thermal_inertia_top: BatchIn,
    thermal_inertia: BatchIn,
    top_layer_thickness: BatchIn,
    volumetric_heat_capacity_top: BatchIn,
    volumetric_heat_capacity: BatchIn,
    period: BatchIn = DIURNAL_PERIOD,
) -> BatchOut:
    r"""θ̂(z)/θ̂(0) of a layer over a half-space under periodic forcing (complex).

    Parameters
    ----------
    depth
        z ≥ 0. [m]
    thermal_inertia_top, thermal_inertia, top_layer_thickness, volumetric_heat_capacity_top
        As in :func:`two_layer_admittance`.
    volumetric_heat_capacity
        C₂ of the half-space. [J m⁻³ K⁻¹]
    period
        P. [s]

    Returns
    -------
    The complex temperature amplitude at depth z per unit surface amplitude: its modulus
    is the damping, its argument the phase (negative: a lag). [1]

    Notes
    -----
    .. math::
        \frac{\hat\theta(z)}{\hat\theta(0)} =
        \frac{\cosh q_1(d - z) + (e_2/e_1)\sinh q_1(d - z)}{\cosh q_1 d + (e_2/e_1)\sinh q_1 d}
        \;(z \le d),\qquad
        \frac{\hat\theta(d)}{\hat\theta(0)}\,e^{-q_2 (z - d)}\;(z > d)

    (docs/physics.md §5.7; [1]_ §3.7).

    References
    ----------
    .. [1] H. S. Carslaw and J. C. Jaeger, *Conduction of Heat in Solids*, 2nd ed. Oxford,
       U.K.: Clarendon Press, 1959, §3.7.

    Examples
    --------
    >>> r = two_layer_temperature_ratio(0.1, 800.0, 800.0, 0.02, 1.28e6, 1.28e6)
    >>> round(float(abs(r)), 4)  # one material: e^{-z/δ}, δ = 0.1036 m
    0.3811
    """
    w = _omega(period)
    s = jnp.sqrt(1j * w)
    i1 = _f(thermal_inertia_top).astype(complex)
    i2 = _f(thermal_inertia).astype(complex)
    q1 = s * _f(volumetric_heat_capacity_top) / i1
    q2 = s * _f(volumetric_heat_capacity) / i2
    d = _f(top_layer_thickness)
    z = _f(depth)
    r = i2 / i1

    def inside(zz):
        return jnp.cosh(q1 * (d - zz)) + r * jnp.sinh(q1 * (d - zz))

    top = inside(0.0)
    return jnp.where(
        z <= d, inside(jnp.minimum(z, d)) / top, jnp.exp(-q2 * jnp.maximum(z - d, 0.0)) / top
    )


class SoilColumn(AbstractConduction):
    r"""Implicit two-layer soil column on a graded grid, fixed deep temperature (physics.md §5.7).

    ``ThermalModel(conduction="soil_column")`` or ``ThermalModel(conduction=SoilColumn(...))``.
    A top layer of thickness d (``top_cells`` equal cells) over a deep layer graded to
    ``skin_depths`` of its damping depth (:func:`soil_column_grid`); one backward-Euler step
    per time step (:func:`slab_step_response`, a tridiagonal solve), the bottom face held at
    ``deep_temperature``. Each layer's conductivity is k = I²/C from its thermal inertia I
    and volumetric heat capacity C.

    Parameters: ``thermal_inertia_top``, ``thermal_inertia`` [J m⁻² K⁻¹ s⁻½],
    ``top_layer_thickness`` [m], ``deep_temperature`` [K] (the bottom, and the uniform
    initial profile without a spin-up); optional ``volumetric_heat_capacity_top`` and
    ``volumetric_heat_capacity`` [J m⁻³ K⁻¹] (default
    :data:`SOIL_VOLUMETRIC_HEAT_CAPACITY`). State: ``cell_temperature`` [K], shape
    (cells,), surface cell first (also ``ThermalResult.slab_temperature``);
    ``ThermalResult.interior_temperature`` is the deepest cell's.

    Attributes
    ----------
    top_cells
        Cells in the top layer. [1]
    cells_per_skin_depth, growth, skin_depths
        Grid below the top layer (:func:`slab_grid`). [1]
    period
        Forcing period of the damping depth. [s]

    Notes
    -----
    Backward Euler rather than Crank–Nicolson: the top cells (4 mm) relax in tens of
    seconds, far shorter than 1–10 min model steps, and Crank–Nicolson (A- but not
    L-stable) lets those modes ring from step to step, which the surface energy balance
    would see as a sawtooth in T_s; backward Euler damps them, matches the end-of-step
    surface balance, and its first-order phase error (≈ ωΔt/2, 2 min of a day at 10-min
    steps) is checked against the analytic solution in the tests.

    Examples
    --------
    >>> SoilColumn().required_params()[:2]
    ('thermal_inertia_top', 'thermal_inertia')
    """

    top_cells: int = eqx.field(default=5, static=True)
    cells_per_skin_depth: int = eqx.field(default=10, static=True)
    growth: float = eqx.field(default=1.2, static=True)
    skin_depths: float = eqx.field(default=5.0, static=True)
    period: float = eqx.field(default=DIURNAL_PERIOD, static=True)

    parameters: ClassVar[Mapping[str, str]] = {
        "thermal_inertia_top": "J m⁻² K⁻¹ s⁻½",
        "thermal_inertia": "J m⁻² K⁻¹ s⁻½",
        "top_layer_thickness": "m",
        "deep_temperature": "K",
    }
    optional_parameters: ClassVar[Mapping[str, str]] = {
        "volumetric_heat_capacity_top": "J m⁻³ K⁻¹",
        "volumetric_heat_capacity": "J m⁻³ K⁻¹",
    }
    state_names: ClassVar[tuple[str, ...]] = ("cell_temperature",)
    state_units: ClassVar[tuple[str, ...]] = ("K",)

    def __check_init__(self):
        if self.top_cells < 1:
            raise ValueError(f"top_cells must be >= 1; got {self.top_cells!r}")

    def properties(self, params: Mapping) -> tuple[Array, Array, Array]:
        """``(dx, k, C)`` per cell: thicknesses [m], conductivities [W m⁻¹ K⁻¹] and
        volumetric heat capacities [J m⁻³ K⁻¹] from the params."""
        i1, i2 = _f(params["thermal_inertia_top"]), _f(params["thermal_inertia"])
        check_positive(i1, "thermal_inertia_top", "J m⁻² K⁻¹ s⁻½")
        check_positive(i2, "thermal_inertia", "J m⁻² K⁻¹ s⁻½")
        c1 = _f(params.get("volumetric_heat_capacity_top", SOIL_VOLUMETRIC_HEAT_CAPACITY))
        c2 = _f(params.get("volumetric_heat_capacity", SOIL_VOLUMETRIC_HEAT_CAPACITY))
        check_positive(c1, "volumetric_heat_capacity_top", "J m⁻³ K⁻¹")
        check_positive(c2, "volumetric_heat_capacity", "J m⁻³ K⁻¹")
        k1, k2 = i1**2 / c1, i2**2 / c2
        hd = jnp.sqrt(2.0 * (k2 / c2) / _omega(self.period))
        dx = soil_column_grid(
            params["top_layer_thickness"],
            hd,
            top_cells=self.top_cells,
            cells_per_skin_depth=self.cells_per_skin_depth,
            growth=self.growth,
            skin_depths=self.skin_depths,
        )
        is_top = jnp.arange(dx.shape[0]) < self.top_cells
        return dx, jnp.where(is_top, k1, k2), jnp.where(is_top, c1, c2)

    def flux_at_depth(
        self, cells: Array, surface_temperature: Array, params: Mapping, depth: float
    ) -> Array:
        r"""The conduction flux at ``depth`` below the surface (a heat-flux plate). [W m⁻²]

        Parameters
        ----------
        cells
            Cell temperatures, ``(..., cells)`` (``ThermalResult.slab_temperature``). [K]
        surface_temperature
            T_s of the same steps, ``(...)``. [K]
        params
            The column's parameters (the grid and the conductivities).
        depth
            The plate's depth, ≥ 0 and within the column. [m]

        Returns
        -------
        The downward flux at ``depth``, shape ``(...)``; at depth 0 the surface flux G.

        Notes
        -----
        The finite-volume fluxes of :func:`slab_step_response` on the cell faces (the
        surface face 2k₀/Δx₀ (T_s − T₀), the inner faces the series conductance times
        T_i − T_{i+1}, the bottom face 2k/Δx (T_{N−1} − T_deep)), linearly interpolated
        in depth between the two faces around ``depth``: inside a cell the storage rate
        C ∂T/∂t is uniform, so ∂F/∂z is constant there (docs/physics.md §5.7).
        """
        dx, k, _ = self.properties(params)
        faces = jnp.concatenate([jnp.zeros(1), jnp.cumsum(dx)])
        if not isinstance(depth, (int, float)) or depth < 0:
            raise ValueError(f"depth must be a number >= 0 [m]; got {depth!r}")
        total = _concrete(faces[-1])
        if total is not None and depth > float(total):
            raise ValueError(
                f"depth = {depth:g} m is below the soil column's bottom ({float(total):.3g} m)"
            )
        ts = jnp.asarray(surface_temperature)[..., None]
        deep = jnp.broadcast_to(_f(params["deep_temperature"]), ts.shape)
        temps = jnp.concatenate([ts, cells, deep], axis=-1)
        # conductances of the faces: surface, inner (series), bottom
        inner = 1.0 / (dx[:-1] / (2 * k[:-1]) + dx[1:] / (2 * k[1:]))
        cond = jnp.concatenate([2 * k[:1] / dx[:1], inner, 2 * k[-1:] / dx[-1:]])
        diff = temps[..., :-1] - temps[..., 1:]
        flux = jnp.broadcast_to(cond, diff.shape) * diff  # (..., cells + 1), at ``faces``
        j = jnp.clip(jnp.searchsorted(faces, depth, side="right") - 1, 0, faces.shape[0] - 2)
        w = (depth - faces[j]) / (faces[j + 1] - faces[j])
        return (1.0 - w) * flux[..., j] + w * flux[..., j + 1]

    def init(self, params, drivers, time_step):
        dx, k, cap = self.properties(params)
        deep = _f(params["deep_temperature"])
        # slab_step_response takes ρ and c separately; ρc = C with "c" = 1.
        constants = (dx, k, cap, time_step, deep)
        return ConductionInit(jnp.zeros(dx.shape) + deep, constants, {})

    def _response(self, state, constants):
        dx, k, cap, dt, deep = constants
        return slab_step_response(
            state, dx, k, cap, 1.0, dt, bottom="fixed", bottom_temperature=deep
        )

    def flux_coefficients(self, state, constants, forcing):
        r = self._response(state, constants)
        return r.flux_offset, r.flux_slope

    def advance(self, state, surface_temperature, constants, forcing):
        r = self._response(state, constants)
        return r.offset + r.slope * surface_temperature

    def interior_temperature(self, state, constants, forcing):
        return state[-1]

    def cell_temperatures(self, state):
        return state
