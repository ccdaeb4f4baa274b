"""Lanes split over several JAX host devices give the one-device results.

XLA reads the host device count when JAX starts its CPU backend, and this test process has
started it already: each case runs in a fresh interpreter with ``jax_num_cpu_devices`` set
first, once with one device and once with two, and the two answers are compared (the
split must not change any lane's arithmetic beyond rounding: ≤ 1e-10 relative).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

SRC = str(Path(__file__).resolve().parents[2] / "src")

SCRIPT = textwrap.dedent(
    """
    import json, sys
    import jax
    jax.config.update("jax_num_cpu_devices", int(sys.argv[1]))
    jax.config.update("jax_enable_x64", True)
    jax.config.update("jax_numpy_rank_promotion", "raise")
    import jax.numpy as jnp
    import numpy as np
    from invphys.fit import Param, fit_pixels, least_squares_batch
    from invphys.fit._batch import _has_lapack
    from invphys.fit._devices import lane_mesh
    from invphys.fit._sample import vectorised_logdensity
    from invphys.fit._params import ParamSpace
    from invphys.models.thermal import Drivers, ThermalModel

    out = {"devices": len(jax.devices()), "mesh": lane_mesh() is not None}
    # a thermal video: 7 pixels of different albedo (an odd count: padded lanes)
    n = 48
    t = np.arange(n) * 1800.0
    sw = np.clip(600 * np.sin(2 * np.pi * (t / 86400 - 0.25)), 0, None)
    drv = Drivers(sw, np.full(n, 280.0), np.full(n, 275.0), np.full(n, 2.0))
    model = ThermalModel(conduction="interior_node", newton_iterations=4)
    alb = np.linspace(0.15, 0.6, 7)
    noise = np.random.default_rng(0).normal(0.0, 0.2, (n, 1, 7))
    ts = np.stack([np.asarray(model.simulate({"albedo": a, "emissivity": 0.9, "r_value": 0.2,
        "heat_capacity": 2e5, "interior_temperature_initial": 278.0}, drv, 1800.0)
        .surface_temperature) for a in alb], axis=1)[:, None, :] + noise
    params = {"albedo": Param(0.3, 0.0, 1.0), "emissivity": Param(0.85, 0.5, 1.0),
              "r_value": Param(0.2, fixed=True), "heat_capacity": Param(2e5, fixed=True),
              "interior_temperature_initial": Param(278.0, fixed=True)}
    m = fit_pixels(drv, ts, time_step=1800.0, params=params, model=model, chunk_size=4)
    out["pixels"] = {k: np.asarray(m.values[k]).ravel().tolist() for k in ("albedo", "emissivity")}
    out["pixels_se"] = {k: np.asarray(m.stderr[k]).ravel().tolist() for k in ("albedo", "emissivity")}
    out["pixels_status"] = np.asarray(m.status).ravel().tolist()
    out["truth"] = alb.tolist()

    # least_squares_batch, 5 problems (odd), exponential decay
    tt = np.linspace(0.0, 3.0, 15)
    k = np.array([0.5, 0.8, 1.0, 1.5, 2.0])
    y = np.exp(-k[:, None] * tt[None, :]) + 1e-3 * np.random.default_rng(1).normal(size=(5, 15))
    def residuals(v, y, t):
        return jnp.exp(-v["k"] * t) - y
    b = least_squares_batch(residuals, {"k": Param(np.full(5, 0.8), lower=0.0)}, (y, tt),
                            in_axes=(0, None))
    out["batch"] = b.values["k"].tolist()
    out["batch_se"] = b.stderr["k"].tolist()
    def lapack_res(v, y, t):  # a residual through a LAPACK solve stays on one device
        a = jnp.array([[2.0, v["k"]], [0.0, 1.0]])
        return jnp.linalg.solve(a, jnp.stack([y[0], y[1]])) - 0.5 + 0.0 * t[:2]
    from invphys.fit._batch import RowSpec, _Config
    from invphys.fit._least_squares import check_params
    space = check_params({"k": Param(np.full(5, 0.8), lower=0.0)}, "test", batched=True)
    out["lapack_kept_on_one"] = bool(_has_lapack(
        _Config(rows=RowSpec.build(lapack_res, space, loss="linear", f_scale=1.0,
                                   use_priors=False, masked=True, weighted=False),
                in_axes=(0, None), steps_per_round=10, rtol=1e-8, atol=1e-30, gtol=1e-10,
                rcond=1e-10, mesh=lane_mesh()),
        np.zeros((5, 1)), np.zeros((5, 0)), (jnp.asarray(y), jnp.asarray(tt))))

    # the MCMC's vectorised log-probability over 9 walkers (odd)
    sp = ParamSpace({"a": Param(1.0, 0.0, 5.0), "b": Param(0.0, -3.0, 3.0)})
    def log_like(v, x, yy):
        return -0.5 * jnp.sum((v["a"] * x + v["b"] - yy) ** 2)
    x = np.linspace(0, 1, 20)
    f = vectorised_logdensity(sp, log_like, False)
    z = np.random.default_rng(2).normal(size=(9, 2))
    out["logp"] = np.asarray(f(jnp.asarray(z), (jnp.asarray(x), jnp.asarray(2 * x + 1)))).tolist()
    print(json.dumps(out))
    """
)


def _run(devices: int) -> dict:
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    env.pop("XLA_FLAGS", None)
    env.pop("JAX_NUM_CPU_DEVICES", None)
    r = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(devices)],
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


def _close(a, b, rtol=1e-10):
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert np.array_equal(np.isnan(a), np.isnan(b))
    ok = ~np.isnan(a)
    np.testing.assert_allclose(a[ok], b[ok], rtol=rtol, atol=0.0)


@pytest.mark.slow
def test_two_host_devices_give_the_one_device_results():
    one, two = _run(1), _run(2)
    assert (one["devices"], one["mesh"]) == (1, False)
    assert (two["devices"], two["mesh"]) == (2, True)
    # the fits themselves are right (truth within a few standard errors) ...
    alb, se = np.asarray(one["pixels"]["albedo"]), np.asarray(one["pixels_se"]["albedo"])
    assert one["pixels_status"] == [0] * 7
    assert np.all(np.abs(alb - np.asarray(one["truth"])) < 5 * se)
    # ... and the split changes nothing but rounding
    assert two["pixels_status"] == one["pixels_status"]
    for k in ("albedo", "emissivity"):
        _close(two["pixels"][k], one["pixels"][k])
        _close(two["pixels_se"][k], one["pixels_se"][k])
    _close(two["batch"], one["batch"])
    _close(two["batch_se"], one["batch_se"])
    _close(two["logp"], one["logp"], rtol=1e-12)
    # a residual through LAPACK is kept on one device (the deadlock guard)
    assert two["lapack_kept_on_one"] is True
