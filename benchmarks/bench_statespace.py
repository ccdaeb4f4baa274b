"""The Kalman-filter likelihood against the plain simulation on the SURFRAD demo day.

Run: ``PYTHONPATH=src python benchmarks/bench_statespace.py``. 144 ten-minute steps, the
interior node; one call, and 64 parameter sets vmapped (an emcee ensemble's walkers).
Prints median wall times of the compiled functions (BENCHMARKS.md).
"""

from __future__ import annotations

import time

import jax
import jax.numpy as jnp
import numpy as np

jax.config.update("jax_enable_x64", True)

from invphys import scene as sc  # noqa: E402
from invphys.build import build_problem, load_run  # noqa: E402
from invphys.demo import _demo_path  # noqa: E402
from invphys.fit import Observation, StateSpaceProblem  # noqa: E402


def _median_time(fn, *args, repeat=20):
    jax.block_until_ready(fn(*args))
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        jax.block_until_ready(fn(*args))
        ts.append(time.perf_counter() - t)
    return float(np.median(ts))


def main():
    prob = build_problem(load_run(_demo_path()))
    o = prob.observations[0]
    obs = [Observation(o.name, o.values, o.mask, unit=o.unit, noise="white")]
    ssp = StateSpaceProblem(lambda v: sc.state_space(prob.scene, v), {}, obs, 600.0)
    base = {k: p.value for k, p in prob.physical_params.items()}
    base.update(process_noise_interior=3e-3, sigma_uw_ir=2.0)
    rng = np.random.default_rng(0)
    batch = {k: jnp.asarray(v * (1 + 0.01 * rng.standard_normal(64))) for k, v in base.items()}
    one = {k: jnp.asarray(v) for k, v in base.items()}
    sim = jax.jit(lambda v: prob.predict(v)[o.name])
    ll = jax.jit(ssp.log_likelihood)
    rows = [
        ("simulation, 1 set", _median_time(sim, one)),
        ("EKF log-likelihood, 1 set", _median_time(ll, one)),
        ("simulation, 64 sets vmapped", _median_time(jax.jit(jax.vmap(sim)), batch)),
        ("EKF log-likelihood, 64 sets vmapped", _median_time(jax.jit(jax.vmap(ll)), batch)),
    ]
    for name, t in rows:
        print(f"{name:40s} {t * 1e3:9.3f} ms")
    print(f"ratio (1 set): {rows[1][1] / rows[0][1]:.2f}; (64 sets): {rows[3][1] / rows[2][1]:.2f}")


if __name__ == "__main__":
    main()
