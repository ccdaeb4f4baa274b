"""The thermal model's default Newton solve (three iterations, then more only while a step is
still larger than ``newton_tolerance``) against an independent converged reference: twelve
fixed iterations of the same safeguarded Newton, which from the previous step's T_s are at
rounding level (quadratic convergence), and a closed-form root for the solver alone.

Workloads: the real SURFRAD Alamosa drivers (2016-01-01) at 45 s to 10 min steps, random
parameters across the fit ranges of ``invphys.synthetic.TRUTH_RANGES`` and of the MCMC
benchmark, both convection models; they include the series' first step from a guess 20 K
off and steps after gaps in the drivers (blocks of records dropped), where a fixed count of
three or four iterations is not enough (benchmarks/newton_convergence.py measures more).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from invphys.constants import STEFAN_BOLTZMANN
from invphys.models.thermal import Drivers, ThermalModel, solve_surface_temperature
from invphys.synthetic import TRUTH_RANGES, material_heat_capacity, surfrad_drivers

N_DRAWS = 48
WIDE = {  # bench_mcmc's prior ranges; (lower, upper, log-uniform)
    "albedo": (0.02, 0.8, False),
    "emissivity": (0.8, 1.0, False),
    "r_value": (0.005, 2.0, True),
    "heat_capacity": (1.0e4, 2.0e6, True),
    "interior_temperature_initial": (240.0, 290.0, False),
    "convection_scale": (0.1, 10.0, True),
}


def _draw(rng, ranges):
    out = {}
    for k, (lo, hi, log) in ranges.items():
        u = rng.uniform(np.log(lo), np.log(hi), N_DRAWS) if log else rng.uniform(lo, hi, N_DRAWS)
        out[k] = np.exp(u) if log else u
    return out


def _cases():
    """(name, drivers, time step [s], params) with 480 steps (the 10-min day: 144)."""
    rng = np.random.default_rng(22)
    pixel = {k: (lo, hi, False) for k, (lo, hi) in TRUTH_RANGES.items()}
    p = _draw(rng, pixel)
    p["heat_capacity"] = np.full(N_DRAWS, material_heat_capacity("concrete", 0.05))
    # 90 s through sunrise (the hardest steps of the bench_pixels video)
    yield "video", surfrad_drivers(90.0, 480, "2016-01-01 10:00+00:00")[1], 90.0, p
    yield "2-min", surfrad_drivers(120.0, 480, "2016-01-01 08:00+00:00")[1], 120.0, _draw(rng, WIDE)
    # the day at 90 s with four blocks of records dropped: the drivers jump by 1.5-3 h
    full = surfrad_drivers(90.0, 840)[1]
    keep = np.ones(840, bool)
    for lo, hi in ((100, 160), (300, 420), (560, 600), (700, 760)):
        keep[lo:hi] = False
    gaps = Drivers(*(None if v is None else np.asarray(v)[keep][:480] for v in full))
    yield "gaps", gaps, 90.0, _draw(rng, WIDE)
    # local noon, the first step from a guess up to 20 K off
    noon = surfrad_drivers(45.0, 480, "2016-01-01 17:50+00:00")[1]
    p = _draw(rng, WIDE)
    p["surface_temperature_initial"] = noon.air_temperature[0] + rng.uniform(-20, 20, N_DRAWS)
    yield "noon", noon, 45.0, p
    yield "10-min", surfrad_drivers(600.0, 144)[1], 600.0, _draw(rng, WIDE)


def _runner(model):
    @jax.jit
    def run(p, d, dt):
        r = jax.vmap(lambda q: model.simulate(q, d, dt))(p)
        return r.surface_temperature, r.residual

    return run


@pytest.mark.parametrize("convection", ["simple", "flat_plate"])
def test_default_newton_equals_a_converged_solve(convection):
    default = _runner(ThermalModel(conduction="interior_node", convection=convection))
    reference = _runner(
        ThermalModel(
            conduction="interior_node",
            convection=convection,
            newton_iterations=12,
            newton_extra_iterations=0,
        )
    )
    three = _runner(
        ThermalModel(conduction="interior_node", convection=convection, newton_extra_iterations=0)
    )
    worst = {}
    for name, drivers, dt, params in _cases():
        d = Drivers(*(None if v is None else jnp.asarray(v) for v in drivers))
        p = {k: jnp.asarray(v) for k, v in params.items()}
        ts, res = default(p, d, dt)
        ts_ref, _ = reference(p, d, dt)
        worst[name] = float(jnp.max(jnp.abs(ts - ts_ref)))
        assert worst[name] <= 1e-8, (name, worst[name])
        assert float(jnp.max(jnp.abs(res))) <= 1e-6  # the balance closes (W m-2)
        if name in ("noon", "gaps"):
            # three fixed iterations are not enough there: the extra ones did the work
            ts3, _ = three(p, d, dt)
            assert float(jnp.max(jnp.abs(ts3 - ts_ref))) > 1e-6, name
    print(f"\n{convection}: max |T_s(default) - T_s(12 iterations)| [K]", worst)


def test_extra_iterations_reach_the_closed_form_root():
    # f = q - σ x⁴ has the root (q/σ)^(1/4); from 160 K Newton needs ~7 iterations
    def f(x, a):
        return a["q"] - STEFAN_BOLTZMANN * x**4

    q = jnp.asarray(600.0)
    root = (600.0 / STEFAN_BOLTZMANN) ** 0.25
    x = solve_surface_temperature(f, 160.0, {"q": q}, iterations=1, extra_iterations=15)
    assert abs(float(x) - root) < 1e-9
    x1 = solve_surface_temperature(f, 160.0, {"q": q}, iterations=1, extra_iterations=0)
    assert abs(float(x1) - root) > 1.0  # one iteration alone is far off
    # the tolerance stops the extra iterations: a loose one leaves a larger error
    loose = solve_surface_temperature(
        f, 160.0, {"q": q}, iterations=1, extra_iterations=15, tolerance=5.0
    )
    assert 1e-9 < abs(float(loose) - root) < 5.0
    # the implicit derivative is unchanged: dx/dq = 1 / (4 σ x³)
    g = jax.grad(
        lambda a: solve_surface_temperature(f, 160.0, a, iterations=1, extra_iterations=15)
    )({"q": q})
    assert float(g["q"]) == pytest.approx(1.0 / (4 * STEFAN_BOLTZMANN * root**3), rel=1e-9)


def test_newton_settings_are_checked():
    with pytest.raises(ValueError, match="newton_extra_iterations"):
        ThermalModel(newton_extra_iterations=-1)
    with pytest.raises(ValueError, match="newton_tolerance"):
        ThermalModel(newton_tolerance=0.0)
    with pytest.raises(ValueError, match="extra_iterations"):
        solve_surface_temperature(lambda x, a: a - x, 300.0, jnp.asarray(1.0), extra_iterations=-1)


def test_second_derivatives_of_the_solve_by_every_mode():
    """x(q) = (q/σ)^(1/4): d²x/dq² = -3/16 q^(-7/4) σ^(-1/4), by forward-over-forward,
    reverse-over-forward (the gradient of a forward-mode Jacobian, as the EKF's
    likelihood gradient takes it) and reverse-over-reverse; the solve's early-stopping
    while_loop must never be differentiated."""

    def f(x, q):
        return q - STEFAN_BOLTZMANN * x**4

    def x_of(q):
        return solve_surface_temperature(f, 250.0, q, iterations=2, extra_iterations=15)

    q = jnp.asarray(600.0)
    exact = -3.0 / 16.0 * 600.0 ** (-7.0 / 4.0) * STEFAN_BOLTZMANN ** (-0.25)
    for name, d2 in (
        ("fwd-fwd", jax.jacfwd(jax.jacfwd(x_of))),
        ("rev-fwd", jax.grad(lambda qq: jax.jacfwd(x_of)(qq))),
        ("rev-rev", jax.grad(jax.grad(x_of))),
    ):
        assert float(d2(q)) == pytest.approx(exact, rel=1e-8), name


def test_gradient_of_the_forward_jacobian_of_a_simulation():
    """Reverse mode over forward mode through ThermalModel.simulate (the state-space
    likelihood's pattern), checked against central differences of the forward Jacobian."""
    model = ThermalModel(conduction="interior_node")
    drivers = surfrad_drivers(600.0, 72)[1]
    base = {
        "albedo": 0.25,
        "emissivity": 0.95,
        "r_value": 0.1,
        "heat_capacity": 1.0e5,
        "interior_temperature_initial": 270.0,
        "convection_scale": 1.0,
    }

    def jac_sum(a):  # d(sum T_s)/d(albedo) by forward mode
        def ts(al):
            r = model.simulate({**base, "albedo": al}, drivers, 600.0)
            return jnp.sum(r.surface_temperature)

        return jax.jacfwd(ts)(a)

    g = float(jax.grad(jac_sum)(jnp.asarray(0.25)))
    h = 1e-4
    fd = (float(jac_sum(jnp.asarray(0.25 + h))) - float(jac_sum(jnp.asarray(0.25 - h)))) / (2 * h)
    assert g == pytest.approx(fd, rel=1e-5)
