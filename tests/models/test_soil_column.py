"""Tests of the two-layer soil column and the cyclic spin-up (docs/physics.md §5.7-5.8).

References are analytic and physical, not this code's output:

- the periodic solution of a layer over a half-space (Carslaw & Jaeger §3.7 composite
  medium; its limits are the homogeneous half-space of §2.6, T = T₀ + θ e^{−z/δ}
  cos(ωt − z/δ), surface flux I√ω θ with a 45° lead): the formulas are checked against
  that classical solution, then the finite-difference column, driven by a prescribed
  surface temperature, against the formulas at the surface and at depth;
- energy conservation of a coupled step (heat conducted in = change of Σ C Δx T + the
  heat leaving at the fixed bottom);
- the cyclic spin-up is a fixed point: one more period from it returns to it;
- gradients through a short simulate against central differences.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from invphys.models import conduction as cd
from invphys.models.thermal import Drivers, ThermalModel

P = 86400.0
W = 2 * math.pi / P
I1, I2, D = 400.0, 1200.0, 0.02  # a loose dry top over a moister body
C1, C2 = 1.0e6, 1.6e6
PARAMS = {
    "thermal_inertia_top": I1,
    "thermal_inertia": I2,
    "top_layer_thickness": D,
    "deep_temperature": 280.0,
    "volumetric_heat_capacity_top": C1,
    "volumetric_heat_capacity": C2,
}


def _harmonic(t, y):
    """Complex amplitude c of y ≈ Re(c e^{iωt}) + b (least squares)."""
    a = np.stack([np.cos(W * t), np.sin(W * t), np.ones_like(t)], axis=1)
    (c0, c1, _), *_ = np.linalg.lstsq(a, np.asarray(y), rcond=None)
    return c0 - 1j * c1


def test_two_layer_formulas_reduce_to_the_half_space():
    # equal layers: the classical half-space (Carslaw & Jaeger §2.6)
    i, c = 900.0, 1.3e6
    delta = math.sqrt(2 * (i / c) ** 2 / W)
    y = complex(cd.two_layer_admittance(i, i, D, c))
    assert abs(y) == pytest.approx(i * math.sqrt(W), rel=1e-12)
    assert np.angle(y) == pytest.approx(math.pi / 4, abs=1e-12)
    for z in (0.0, 0.01, D, 0.05, 0.3):
        r = complex(cd.two_layer_temperature_ratio(z, i, i, D, c, c))
        assert r == pytest.approx(complex(math.exp(-z / delta)) * np.exp(-1j * z / delta))
    # a vanishing top layer shows the body, a thick one the top
    assert abs(complex(cd.two_layer_admittance(I1, I2, 1e-9, C1))) == pytest.approx(
        I2 * math.sqrt(W), rel=1e-6
    )
    assert abs(complex(cd.two_layer_admittance(I1, I2, 5.0, C1))) == pytest.approx(
        I1 * math.sqrt(W), rel=1e-9
    )


def test_grid_reaches_five_damping_depths_with_the_interface_on_a_face():
    col = cd.SoilColumn()
    dx, k, cap = col.properties({k: jnp.asarray(v) for k, v in PARAMS.items()})
    delta2 = math.sqrt(2 * (I2 / C2) ** 2 / W)
    assert float(jnp.sum(dx[:5])) == pytest.approx(D, rel=1e-12)
    assert float(jnp.sum(dx)) >= D + 5 * delta2
    np.testing.assert_allclose(np.sqrt(k * cap)[:5], I1, rtol=1e-12)
    np.testing.assert_allclose(np.sqrt(k * cap)[5:], I2, rtol=1e-12)


@pytest.mark.parametrize(
    ("dt", "amp_tol", "phase_tol"), [(60.0, 3e-3, 3e-3), (600.0, 1.5e-2, 2.5e-2)]
)
def test_column_matches_the_periodic_two_layer_solution(dt, amp_tol, phase_tol):
    """Amplitude and phase of the surface flux and of temperatures at depth."""
    col = cd.SoilColumn()
    p = {k: jnp.asarray(v) for k, v in PARAMS.items()}
    init = col.init(p, None, jnp.asarray(dt))
    dx = np.asarray(init.constants[0])
    z = np.cumsum(dx) - dx / 2  # cell centres
    theta = 10.0
    ratio = np.asarray(cd.two_layer_temperature_ratio(z, I1, I2, D, C1, C2))
    y = complex(cd.two_layer_admittance(I1, I2, D, C1))
    # start on the analytic periodic profile, run two days, compare the second
    n = int(round(2 * P / dt))
    t = dt * np.arange(1, n + 1)  # backward Euler: T_s, flux and profile at the step's end

    def step(s, ts):
        g0, g1 = col.flux_coefficients(s, init.constants, {})
        s_next = col.advance(s, ts, init.constants, {})
        return s_next, (g0 + g1 * ts, s_next)

    ts = 280.0 + theta * np.cos(W * t)
    _, (flux, cells) = jax.lax.scan(step, 280.0 + np.real(theta * ratio), jnp.asarray(ts))
    last = slice(n // 2, n)
    g = _harmonic(t[last], np.asarray(flux)[last]) / theta
    assert abs(g) == pytest.approx(abs(y), rel=amp_tol)
    assert np.angle(g) == pytest.approx(np.angle(y), abs=phase_tol)
    for j in (2, 5, 10, 15):  # in the top layer, just below it, 0.06 m, 0.16 m
        h = _harmonic(t[last], np.asarray(cells)[last, j]) / theta
        assert abs(h) == pytest.approx(abs(ratio[j]), rel=amp_tol)
        assert np.angle(h) == pytest.approx(np.angle(ratio[j]), abs=phase_tol)


def _drivers(n=144, dt=600.0):
    t = dt * np.arange(n)
    sw = np.clip(800 * np.sin(2 * np.pi * (t / P - 0.25)), 0.0, None)
    ta = 275 + 5 * np.sin(2 * np.pi * (t / P - 0.375))
    return Drivers(
        shortwave=jnp.asarray(sw),
        longwave_down=jnp.full(n, 280.0),
        air_temperature=jnp.asarray(ta),
        wind_speed=jnp.full(n, 2.0),
    )


SURFACE = {"albedo": 0.2, "emissivity": 0.95, **PARAMS}


def test_coupled_step_conserves_energy():
    dt = 600.0
    r = ThermalModel(conduction="soil_column").simulate(SURFACE, _drivers(), dt)
    col = cd.SoilColumn()
    dx, k, cap = (np.asarray(a) for a in col.properties(SURFACE))
    cells = np.asarray(r.slab_temperature)
    prev = np.vstack([np.full((1, dx.size), 280.0), cells[:-1]])
    stored = (cap * dx * (cells - prev)).sum(axis=1) / dt
    bottom = 2 * k[-1] / dx[-1] * (cells[:, -1] - 280.0)  # out of the fixed bottom face
    np.testing.assert_allclose(np.asarray(r.conduction), stored + bottom, atol=1e-9)
    assert float(jnp.max(jnp.abs(r.residual))) < 1e-6
    np.testing.assert_allclose(np.asarray(r.interior_temperature), cells[:, -1])


@pytest.mark.slow
def test_cyclic_spin_up_is_periodic_and_differentiable():
    dt, d = 3600.0, _drivers(n=24, dt=3600.0)  # one day at 1-h steps: a cheap program
    spun = ThermalModel(conduction="soil_column", spin_up="cyclic")
    plain = ThermalModel(conduction="soil_column")

    def total(p):
        return jnp.sum(spun.simulate(p, d, dt).surface_temperature)

    @jax.jit  # one compiled program for every check (compiles dominate the cost)
    def checks(p):
        # one more period from the spun-up state comes back to it
        ts0, s0 = spun.initial_state(p, d, dt)
        step, _, inputs = plain._prepare(p, d, dt)
        (_, s1), _ = jax.lax.scan(step, (ts0, s0), inputs)
        change = jnp.max(jnp.abs(s1 - s0))
        moved = jnp.max(jnp.abs(s0 - p["deep_temperature"]))
        return change, moved, *jax.value_and_grad(total)(p)

    p = {k: jnp.asarray(v) for k, v in SURFACE.items()}
    change, moved, _, grad = checks(p)
    assert float(change) < 0.01  # the target
    assert float(moved) > 1.0  # the spun-up profile is not the uniform start
    assert all(bool(jnp.isfinite(v)) for v in grad.values())
    for name, eps in (("thermal_inertia_top", 1e-2), ("deep_temperature", 1e-4)):
        up = checks({**p, name: p[name] + eps})[2]
        down = checks({**p, name: p[name] - eps})[2]
        assert float(grad[name]) == pytest.approx(float((up - down) / (2 * eps)), rel=1e-5)


def test_cyclic_spin_up_errors():
    d = _drivers(n=10)
    m = ThermalModel(conduction="soil_column", spin_up="cyclic")
    with pytest.raises(ValueError, match="at least one period"):
        m.simulate(SURFACE, d, 600.0)
    with pytest.raises(ValueError, match="spin_up must be one of"):
        ThermalModel(spin_up="previous_week")


@pytest.mark.slow
def test_previous_day_spin_up_is_the_limit_of_a_long_run_and_differentiable():
    """Spun up over the day before the window (``previous_day``), the column starts the window
    as a plain run (no spin-up, from the uniform deep temperature) does after 40 days of the
    same periodic forcing: to 0.01 K in every cell and in T_s over the window."""
    dt, n_day, days = 3600.0, 24, 40
    day = _drivers(n=n_day, dt=dt)
    repeat = jax.tree_util.tree_map(lambda v: None if v is None else jnp.tile(v, days), day)
    two = jax.tree_util.tree_map(lambda v: None if v is None else jnp.tile(v, 2), day)
    spun = ThermalModel(conduction="soil_column", spin_up="previous_day")
    plain = ThermalModel(conduction="soil_column")

    @jax.jit
    def window(p):  # the window: the second day, after the spin-up day
        r = spun.simulate(p, two, dt)
        return r.surface_temperature[n_day:], r.slab_temperature[n_day - 1]

    p = {k: jnp.asarray(v) for k, v in SURFACE.items()}
    ts, cells = window(p)
    long = plain.simulate(p, repeat, dt)
    ts_long = long.surface_temperature[-n_day:]
    cells_long = long.slab_temperature[-n_day - 1]
    assert float(jnp.max(jnp.abs(cells - cells_long))) < 0.01
    assert float(jnp.max(jnp.abs(ts - ts_long))) < 0.01
    # the long run has converged: its last two days agree (else the comparison is moot)
    prev = long.surface_temperature[-2 * n_day : -n_day]
    assert float(jnp.max(jnp.abs(prev - ts_long))) < 1e-3
    assert float(jnp.max(jnp.abs(cells - p["deep_temperature"]))) > 1.0  # not the start

    # differentiable through the spin-up: the window's mean T_s against central differences
    def mean_ts(q):
        return jnp.mean(window(q)[0])

    grad = jax.jit(jax.grad(mean_ts))(p)
    for name, eps in (("thermal_inertia_top", 1e-2), ("deep_temperature", 1e-4), ("albedo", 1e-6)):
        up = mean_ts({**p, name: p[name] + eps})
        down = mean_ts({**p, name: p[name] - eps})
        assert float(grad[name]) == pytest.approx(float((up - down) / (2 * eps)), rel=1e-5)


@pytest.mark.parametrize(
    ("dt", "depths", "amp_tol", "phase_tol"),
    [
        (60.0, (0.0, 0.01, 0.02, 0.05, 0.08, 0.1), 1e-2, 5e-3),
        (600.0, (0.0, 0.02, 0.05, 0.08, 0.1), 1.5e-2, 1.5e-2),
        (60.0, (0.2, 0.3), 3e-2, 1e-2),  # 1.6 and 2.4 damping depths: coarse cells
    ],
)
def test_flux_at_depth_matches_the_homogeneous_half_space(dt, depths, amp_tol, phase_tol):
    """G at a plate depth z in a homogeneous column driven by T_s = T₀ + θ cos ωt: the
    half-space's G(z) = I √ω θ e^{−z/d} cos(ωt + π/4 − z/d) (Carslaw & Jaeger §2.6), d the
    damping depth. Tolerances: backward Euler's phase error ≈ ωΔt/2 (2e-3 at 60 s, 2e-2 at
    600 s) and the graded grid's interpolation between faces."""
    i, c = 1200.0, 1.6e6
    p = {**PARAMS, "thermal_inertia_top": i, "thermal_inertia": i}
    p.update(volumetric_heat_capacity_top=c, volumetric_heat_capacity=c)
    p = {k: jnp.asarray(v) for k, v in p.items()}
    d = math.sqrt(2 * (i / c) ** 2 / W)
    col = cd.SoilColumn()
    init = col.init(p, None, jnp.asarray(dt))
    dx = np.asarray(init.constants[0])
    z = np.cumsum(dx) - dx / 2
    theta, n = 10.0, int(round(2 * P / dt))
    t = dt * np.arange(1, n + 1)

    def step(s, ts):
        g0, g1 = col.flux_coefficients(s, init.constants, {})
        s_next = col.advance(s, ts, init.constants, {})
        return s_next, (g0 + g1 * ts, s_next)

    ts = jnp.asarray(280.0 + theta * np.cos(W * t))
    start = jnp.asarray(280.0 + theta * np.exp(-z / d) * np.cos(-z / d))
    _, (surface_flux, cells) = jax.lax.scan(step, start, ts)
    # at depth 0: the surface G of the energy balance, to rounding
    g0 = col.flux_at_depth(cells, ts, p, 0.0)
    np.testing.assert_allclose(np.asarray(g0), np.asarray(surface_flux), rtol=0, atol=1e-9)
    last = slice(n // 2, n)
    for depth in depths:
        g = _harmonic(t[last], np.asarray(col.flux_at_depth(cells, ts, p, depth))[last]) / theta
        exact = i * math.sqrt(W) * math.exp(-depth / d) * np.exp(1j * (math.pi / 4 - depth / d))
        assert abs(g) == pytest.approx(abs(exact), rel=amp_tol), depth
        assert np.angle(g / exact) == pytest.approx(0.0, abs=phase_tol), depth
    with pytest.raises(ValueError, match="below the soil column's bottom"):
        col.flux_at_depth(cells, ts, p, 10.0)


def test_ground_heat_flux_sensor_at_depth():
    """The scene's G sensor: depth 0 is the surface G; depth > 0 the column's flux there;
    a depth without a soil column is refused with the supported model named."""
    from invphys.scene import Scene, Surface, SurfaceFluxSensor

    model = ThermalModel(conduction="soil_column")
    col = model.conduction_component
    d = _drivers(n=12)
    at5 = SurfaceFluxSensor("g5", "ground", flux="ground_heat_flux", depth=0.05, conduction=col)
    scene = Scene(
        (Surface("ground", model, d, 600.0),),
        (SurfaceFluxSensor("g0", "ground", flux="ground_heat_flux"), at5),
    )
    out = scene.predict(SURFACE)
    r = model.simulate(SURFACE, d, 600.0)
    np.testing.assert_allclose(np.asarray(out["g0"]), np.asarray(r.conduction))
    p = {k: jnp.asarray(v) for k, v in SURFACE.items()}
    dx, k, _ = cd.SoilColumn().properties(p)
    faces = np.cumsum(np.asarray(dx))
    j = int(np.searchsorted(faces, 0.05)) - 1  # the faces around 5 cm, by hand
    cells = np.asarray(r.slab_temperature)
    kk, xx = np.asarray(k), np.asarray(dx)

    def face_flux(m):  # between cells m and m + 1 (series conductance)
        return (cells[:, m] - cells[:, m + 1]) / (xx[m] / (2 * kk[m]) + xx[m + 1] / (2 * kk[m + 1]))

    w = (0.05 - faces[j]) / (faces[j + 1] - faces[j])
    expected = (1 - w) * face_flux(j) + w * face_flux(j + 1)
    np.testing.assert_allclose(np.asarray(out["g5"]), expected, rtol=1e-10)
    with pytest.raises(ValueError, match="SoilColumn"):
        SurfaceFluxSensor("g", "ground", flux="ground_heat_flux", depth=0.05)
    with pytest.raises(ValueError, match="only for ground_heat_flux"):
        SurfaceFluxSensor("h", "ground", flux="sensible_heat_flux", depth=0.05, conduction=col)
    other = ThermalModel(conduction="semi_infinite")
    with pytest.raises(ValueError, match="conduction component"):
        Scene((Surface("ground", other, d, 600.0),), (at5,))
