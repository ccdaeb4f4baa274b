"""The EKF log-likelihood of the demo day against a bootstrap particle filter (10⁴ particles).

Run: ``PYTHONPATH=src python benchmarks/statespace_particle_check.py [seeds] [--values
FILE.json] [--sigma S]``. Fits the demo's state-space run file
(``alamosa_state_space.toml``: BFGS, the best fit; or takes the parameter values from
``FILE.json``, e.g. this script's own ``values``), optionally replaces the pyrgeometer's σ
by ``S`` [W m-2], then evaluates the extended Kalman filter's log-likelihood and the
particle filter's estimate (:func:`invphys.fit._particle.particle_log_likelihood`) over
``seeds`` seeds (default 5). Prints one JSON line: the EKF value, the PF mean, its sd over
the seeds and the gap EKF − PF (docs/validation.md).
"""

from __future__ import annotations

import json
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

jax.config.update("jax_enable_x64", True)

from invphys.build import build_state_space_problem, load_run  # noqa: E402
from invphys.demo import _demo_state_space_path  # noqa: E402
from invphys.fit import fit_state_space  # noqa: E402
from invphys.fit._particle import particle_log_likelihood  # noqa: E402


def main(seeds=5, n_particles=10_000, given=None, sigma=None) -> dict:
    problem = build_state_space_problem(load_run(_demo_state_space_path()))
    t0 = time.perf_counter()
    best = dict(given) if given is not None else dict(fit_state_space(problem).values)
    t_fit = time.perf_counter() - t0
    if sigma is not None:
        best["sigma_uw_ir"] = float(sigma)
    values = {k: jnp.asarray(v) for k, v in best.items()}
    ekf = float(jax.jit(problem.log_likelihood)(values))
    pf = jax.jit(lambda key: particle_log_likelihood(problem, values, key, n_particles=n_particles))
    t0 = time.perf_counter()
    est = np.array([float(pf(jax.random.PRNGKey(s))) for s in range(seeds)])
    t_pf = time.perf_counter() - t0
    return {
        "values": best,
        "ekf_log_likelihood": ekf,
        "pf_log_likelihood_mean": float(est.mean()),
        "pf_log_likelihood_sd": float(est.std(ddof=1)),
        "pf_log_likelihood": est.tolist(),
        "gap_ekf_minus_pf": ekf - float(est.mean()),
        "n_particles": n_particles,
        "seeds": seeds,
        "fit_seconds": t_fit,
        "pf_seconds": t_pf,
    }


if __name__ == "__main__":
    argv = sys.argv[1:]
    opts = {argv[i]: argv[i + 1] for i in range(len(argv) - 1) if argv[i].startswith("--")}
    pos = [
        a
        for i, a in enumerate(argv)
        if not a.startswith("--") and (i == 0 or not argv[i - 1].startswith("--"))
    ]
    given = json.loads(open(opts["--values"]).read())["values"] if "--values" in opts else None
    sig = float(opts["--sigma"]) if "--sigma" in opts else None
    print(json.dumps(main(int(pos[0]) if pos else 5, given=given, sigma=sig)), flush=True)
