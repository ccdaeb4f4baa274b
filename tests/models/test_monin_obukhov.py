"""``convection = "monin_obukhov"``: bulk transfer with Monin–Obukhov similarity (issue 23).

The component is checked against an independent solve written here from the published
flux-profile relations, not from the module's integrated forms: the gradient functions φ of
Businger–Dyer (unstable, Dyer 1974: φ_m = (1 − 16ζ)^(−¼), φ_h = (1 − 16ζ)^(−½)) and of
Beljaars & Holtslag (1991, eqs. 28–29, stable) are integrated numerically (scipy ``quad``)
from z_0 to z, and the Obukhov length is found with scipy's ``brentq`` on
L = u_*² T/(κ g θ_*). The neutral limit is checked against the published grass-reference
value of FAO-56 (Allen et al. 1998, eq. 4 and its example: r_a = 208/u₂ s m⁻¹).
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from invphys.models import convection as cv
from invphys.models.convection import MoninObukhov
from invphys.models.thermal import Drivers, ThermalModel

KAPPA = 0.40
G = 9.80665
R_DRY = 8.314462618 / 28.9644e-3
CP = 1005.0
A, B, C, D = 1.0, 2.0 / 3.0, 5.0, 0.35  # Beljaars & Holtslag (1991)


def phi_m(zeta):
    if zeta < 0:
        return (1.0 - 16.0 * zeta) ** -0.25
    return 1.0 + zeta * (A + B * math.exp(-D * zeta) * (1.0 + C - D * zeta))


def phi_h(zeta):
    if zeta < 0:
        return (1.0 - 16.0 * zeta) ** -0.5
    return 1.0 + zeta * (
        A * math.sqrt(1.0 + 2.0 * A * zeta / 3.0) + B * math.exp(-D * zeta) * (1.0 + C - D * zeta)
    )


def profile(phi, z, z0, inv_L):
    """∫_{z0}^{z} φ(z'/L) dz'/z', in ln z' (smooth integrand)."""
    val, _ = quad(
        lambda s: phi(math.exp(s) * inv_L), math.log(z0), math.log(z), epsabs=0, epsrel=1e-13
    )
    return val


def reference_h(Ts, Ta, u, p, z, z0m, kb):
    """h = H/(T_s − T_a) of Monin–Obukhov similarity, solved independently."""
    z0h = z0m * math.exp(-kb)

    def fluxes(inv_L):
        fm = profile(phi_m, z, z0m, inv_L)
        fh = profile(phi_h, z, z0h, inv_L)
        ustar = KAPPA * u / fm
        tstar = KAPPA * (Ta - Ts) / fh
        return ustar, tstar

    def mismatch(zeta):  # z/L − z κ g θ_*/(u_*² T_a)
        ustar, tstar = fluxes(zeta / z)
        return zeta - z * KAPPA * G * tstar / (ustar**2 * Ta)

    if Ts == Ta:
        zeta = 0.0
    elif Ts > Ta:  # unstable
        zeta = brentq(mismatch, -1e4, -1e-14, xtol=1e-300, rtol=1e-15, maxiter=500)
    else:
        zeta = brentq(mismatch, 1e-14, 1e8, xtol=1e-300, rtol=1e-15, maxiter=500)
    fm = profile(phi_m, z, z0m, zeta / z)
    fh = profile(phi_h, z, z0h, zeta / z)
    rho = p / (R_DRY * Ta)
    return rho * CP * KAPPA**2 * u / (fm * fh), zeta


CASES = [
    # T_s, T_a, u, z, z0m, kB⁻¹  (unstable: sunny afternoons; stable: clear nights)
    (310.0, 295.0, 1.5, 10.0, 0.01, math.log(10.0)),
    (300.0, 298.0, 5.0, 2.0, 0.03, 2.0),
    (325.0, 300.0, 0.6, 10.0, 0.05, 5.0),
    (295.0, 290.0, 3.0, 10.0, 0.5, 0.0),
    (270.0, 278.0, 2.0, 10.0, 0.01, math.log(10.0)),
    (280.0, 281.0, 6.0, 2.0, 0.03, 2.0),
    (265.0, 275.0, 0.8, 10.0, 0.01, 8.0),
    (283.0, 285.0, 1.0, 2.0, 0.1, 0.0),
]


@pytest.mark.parametrize("case", CASES)
def test_equals_an_independent_solve_of_the_published_profiles(case):
    Ts, Ta, u, z, z0m, kb = case
    p = 85_000.0
    ref, zeta_ref = reference_h(Ts, Ta, u, p, z, z0m, kb)
    mo = MoninObukhov(measurement_height=z, wind_speed_floor=1e-9, free_convection=False)
    h = mo.coefficient(Ts, Ta, u, p, {"roughness_length": z0m, "kb_inverse": kb})
    np.testing.assert_allclose(float(h), ref, rtol=1e-6)
    z0h = z0m * math.exp(-kb)
    rib = cv.bulk_richardson_number(Ts, Ta, u, z)
    zeta = cv.obukhov_stability(rib, z, z0m, z0h)
    np.testing.assert_allclose(float(zeta), zeta_ref, rtol=1e-6)
    assert (zeta_ref < 0) == (Ts > Ta)  # both stabilities covered, by the sign of ΔT


def test_integrated_functions_are_the_integrals_of_the_gradient_functions():
    for zeta in (-20.0, -1.0, -0.01, 0.01, 0.5, 3.0, 40.0):
        for phi, psi in ((phi_m, cv.psi_momentum), (phi_h, cv.psi_heat)):
            ref, _ = quad(lambda x, phi=phi: (1.0 - phi(x)) / x, 0.0, zeta, epsrel=1e-13)
            np.testing.assert_allclose(float(psi(zeta)), ref, rtol=1e-9, atol=1e-12)


def test_neutral_limit_is_fao56_grass_reference_resistance():
    # FAO-56 eq. 4 for the 0.12 m grass reference: z = 2 m, d = 2/3 h, z_om = 0.123 h,
    # z_oh = 0.1 z_om, κ = 0.41 gives r_a = 208/u₂ (rounded to 3 figures).
    h_grass = 0.12
    z = 2.0 - 2.0 / 3.0 * h_grass
    for u2 in (1.0, 2.0, 4.0):
        r = cv.aerodynamic_resistance_heat(290.0, 290.0, u2, z, 0.123 * h_grass, math.log(10.0))
        r_fao_kappa = float(r) * (cv.VON_KARMAN / 0.41) ** 2
        assert r_fao_kappa == pytest.approx(208.0 / u2, rel=2.5e-3)


def test_stability_root_over_the_whole_range():
    rib = jnp.asarray(np.concatenate([-np.logspace(-5, 3, 25), [0.0], np.logspace(-5, 4, 28)]))
    for z0m, kb in ((1e-4, 10.0), (0.01, 2.3), (0.5, -1.0)):
        z0h = z0m * math.exp(-kb)
        zeta = cv.obukhov_stability(rib, 10.0, z0m, z0h)
        pm, ph = cv._profile_integrals(zeta, 10.0, z0m, z0h)
        gap = np.asarray(zeta * ph - rib * pm**2)
        np.testing.assert_allclose(
            gap / np.maximum(np.abs(np.asarray(zeta * ph)), 1e-30), 0.0, atol=1e-9
        )
        assert np.all(np.sign(np.asarray(zeta)) == np.sign(np.asarray(rib)))


@pytest.mark.parametrize("rib", [-2.0, -0.05, 0.05, 0.8])
def test_implicit_derivative_equals_finite_differences(rib):
    def zeta(r, z0m):
        return cv.obukhov_stability(r, 10.0, z0m, z0m / 10.0)

    d_rib, d_z0 = jax.grad(zeta, argnums=(0, 1))(rib, 0.02)
    e = 1e-6
    fd_rib = (zeta(rib + e * abs(rib), 0.02) - zeta(rib - e * abs(rib), 0.02)) / (2 * e * abs(rib))
    fd_z0 = (zeta(rib, 0.02 * (1 + e)) - zeta(rib, 0.02 * (1 - e))) / (2 * e * 0.02)
    np.testing.assert_allclose(float(d_rib), float(fd_rib), rtol=1e-5)
    np.testing.assert_allclose(float(d_z0), float(fd_z0), rtol=1e-5)


PARAMS = {"roughness_length": 0.02, "kb_inverse": 2.3}


@pytest.mark.parametrize(("Ts", "u"), [(290.0, 2.0), (290.0, 0.0), (300.0, 0.0), (280.0, 0.0)])
def test_gradients_finite_at_neutral_and_calm(Ts, u):
    mo = MoninObukhov(measurement_height=10.0)

    def h(Ts, Ta, u, z0m, kb):
        return mo.coefficient(Ts, Ta, u, 85_000.0, {"roughness_length": z0m, "kb_inverse": kb})

    value = h(Ts, 290.0, u, 0.02, 2.3)
    grads = jax.grad(h, argnums=(0, 1, 2, 3, 4))(Ts, 290.0, u, 0.02, 2.3)
    assert np.isfinite(float(value)) and float(value) > 0
    assert all(np.isfinite(float(g)) for g in grads)


@pytest.mark.parametrize(("Ts", "u"), [(305.0, 0.0), (300.0, 0.5), (295.0, 3.0)])
def test_calm_wind_free_convection_limit_is_beljaars_gustiness(Ts, u):
    # Beljaars (1995): u_eff² = u² + u₀² + (β w_*)², w_* = (g z_i H/(ρ c_p T))^⅓, β = 1,
    # z_i = 1000 m; solved here by brentq on w_* with the independent similarity solve.
    Ta, p, z, z0m, kb, u0 = 290.0, 1e5, 10.0, 0.02, 2.3, 0.1
    rho = p / (R_DRY * Ta)

    def h_of(w):
        return reference_h(Ts, Ta, math.sqrt(u * u + u0 * u0 + w * w), p, z, z0m, kb)[0]

    def mismatch(w):
        return w - (G * 1000.0 * h_of(w) * (Ts - Ta) / (rho * CP * Ta)) ** (1 / 3)

    w = brentq(mismatch, 1e-6, 20.0, xtol=1e-14, rtol=1e-14)
    ref = h_of(w)
    tight = MoninObukhov(measurement_height=z, gustiness_iterations=40)
    np.testing.assert_allclose(float(tight.coefficient(Ts, Ta, u, p, PARAMS)), ref, rtol=1e-6)
    default = MoninObukhov(measurement_height=z)  # 4 fixed-point steps
    np.testing.assert_allclose(float(default.coefficient(Ts, Ta, u, p, PARAMS)), ref, rtol=1e-3)


@pytest.mark.slow  # compiles the simulation and its gradient (about 1-5 min on 2 cores)
def test_thermal_model_with_monin_obukhov_closes_the_balance_and_differentiates():
    n = 96
    t = np.arange(n) * 900.0
    sw = np.clip(800.0 * np.sin(2 * np.pi * (t / 86400.0 - 0.25)), 0.0, None)
    wind = np.where(np.arange(n) % 7 == 0, 0.0, 2.5)  # calm steps included
    d = Drivers(
        jnp.asarray(sw),
        jnp.full(n, 300.0),
        jnp.asarray(285.0 + 8.0 * np.sin(2 * np.pi * (t / 86400.0 - 0.375))),
        jnp.asarray(wind),
        relative_humidity=jnp.full(n, 0.4),
        pressure=jnp.full(n, 8e4),
    )
    params = {
        "albedo": 0.2,
        "emissivity": 0.97,
        "thermal_inertia": 1200.0,
        "interior_temperature_initial": 285.0,
        "moisture_availability": 0.2,
        **PARAMS,
    }
    m = ThermalModel(
        conduction="semi_infinite",
        convection="monin_obukhov",
        measurement_height=10.0,
        latent_heat=True,
    )
    assert set(PARAMS) <= set(m.required_params())
    r = m.simulate(params, d, 900.0)
    assert float(jnp.max(jnp.abs(r.residual))) < 1e-6
    # H = ρ c_p (T_s − T_a)/r_ah: the reported h is the component's at the solved T_s.
    h = MoninObukhov(measurement_height=10.0).coefficient(
        r.surface_temperature, d.air_temperature, d.wind_speed, d.pressure, PARAMS
    )
    np.testing.assert_allclose(r.heat_transfer_coefficient, h, rtol=1e-12)

    def total(p):
        return jnp.sum(m.simulate(p, d, 900.0).surface_temperature)

    g = jax.grad(total)(params)
    assert all(np.isfinite(float(v)) for v in g.values())
    e = 1e-6
    for k in PARAMS:
        up, dn = dict(params), dict(params)
        up[k] = params[k] * (1 + e)
        dn[k] = params[k] * (1 - e)
        fd = (total(up) - total(dn)) / (2 * e * params[k])
        np.testing.assert_allclose(float(g[k]), float(fd), rtol=1e-4)
