"""MCMC coverage of the state-space posterior on correct-model synthetic replicates.

Issue 17's MCMC check (docs/validation.md, "State-space synthetic checks"; not a CI test).
The data are those of ``tests/fit/test_statespace_coverage.py``: the demo's scene and
drivers at 10-min steps, the interior node at the truth ``TRUTH`` (q = 0.005 K s^-½,
σ = 1 W m⁻²), drawn from the stochastic model by ``_ss_synthetic.simulate``, replicate r
from ``jax.random.split(PRNGKey(seed), pool)[r]`` (the test's seed and pool of 200, so
replicate r here is replicate r of the test). Every replicate is fitted as the test fits it
(``fit_replicates``: BFGS, the joint Laplace, the nested Laplace over log q; one vmapped
call), then sampled with emcee through ``invphys.fit.sample`` as the run-file workflow's
state-space path does (``workflow._state_space_posterior``: the start is the best fit
moved inside its bounds, a ball of 0.1 × the joint Laplace covariance; ``moves="de"``;
``burn = steps // 4``; ensembles × walkers). The log-density sampled is the state-space
problem's log-likelihood plus the parameters' priors and the transform's log-Jacobian
(what ``sample(problem, ...)`` builds from ``problem.log_likelihood``), with the replicate's
data passed as ``args`` so that one compiled program serves every replicate.

Per replicate and free parameter it records whether the 5-95 % posterior interval, the
nested Laplace's and the joint Laplace's 90 % intervals cover the truth, their widths,
the BFGS estimate, and the chains' diagnostics (τ multiple, R-hat, bulk ESS, acceptance,
the verdict). Prints a summary (coverage with its binomial standard error, the median
MCMC / nested-Laplace width ratio, the albedo in the quarter of replicates with the
smallest fitted q) and writes the per-replicate JSON to ``--out``.

Run: ``PYTHONPATH=src python benchmarks/statespace_mcmc_coverage.py --replicates 20``
(``--help`` for the options).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import jax
import jax.numpy as jnp
import numpy as np

jax.config.update("jax_enable_x64", True)

_ROOT = Path(__file__).resolve().parents[1]
if str(_ROOT) not in sys.path:  # the shared synthetic harness lives in tests/fit
    sys.path.insert(0, str(_ROOT))

from tests.fit._ss_synthetic import (  # noqa: E402
    TRUTH,
    demo_scene,
    fit_params,
    fit_replicates,
    intervals,
    simulate,
)

from invphys import scene as sc  # noqa: E402
from invphys.fit import Observation, StateSpaceProblem, sample  # noqa: E402
from invphys.workflow import _inside_bounds  # noqa: E402

#: The coverage test's seed and replicate pool (tests/fit/test_statespace_coverage.py).
SEED = 20260417
POOL = 200

_PROBLEM: dict[str, StateSpaceProblem] = {}


def _log_likelihood(values, y):
    """The state-space problem's log-likelihood of one replicate's data ``y`` (n, 1)."""
    prob = _PROBLEM["p"]
    prob.y = y  # traced: the replicate's data, every step observed
    return prob.log_likelihood(values)


def binomial_se(p: float, n: int) -> float:
    """Standard error √(p (1 − p) / n) of a coverage estimate from ``n`` replicates."""
    if n <= 0:
        return math.nan
    return math.sqrt(max(p * (1.0 - p), 0.0) / n)


def covers(interval, truth: float) -> bool:
    """Whether the closed interval ``(lo, hi)`` contains ``truth`` (False where NaN)."""
    lo, hi = float(interval[0]), float(interval[1])
    return bool(lo <= truth <= hi)


def summarise(rows: list[dict], names, methods=("mcmc", "nested", "laplace")) -> dict:
    """Coverage (with binomial se) per method and parameter, the median MCMC / nested width
    ratio, and the albedo in the quarter of ``rows`` with the smallest fitted q."""
    n = len(rows)
    out: dict = {"replicates": n, "coverage": {}, "width_ratio_mcmc_over_nested": {}}
    for m in methods:
        out["coverage"][m] = {}
        for name in names:
            c = float(np.mean([r[name][m]["covers"] for r in rows])) if n else math.nan
            out["coverage"][m][name] = {"coverage": c, "se": binomial_se(c, n)}
    for m in methods:
        conv = [r for r in rows if r["mcmc"]["converged"]]
        if m == "mcmc":
            out["coverage_converged_only"] = {
                name: float(np.mean([r[name]["mcmc"]["covers"] for r in conv]))
                if conv
                else math.nan
                for name in names
            }
            out["converged"] = len(conv)
    for name in names:
        ratio = [r[name]["mcmc"]["width"] / r[name]["nested"]["width"] for r in rows]
        out["width_ratio_mcmc_over_nested"][name] = {
            "median": float(np.median(ratio)) if ratio else math.nan,
            "min": float(np.min(ratio)) if ratio else math.nan,
            "max": float(np.max(ratio)) if ratio else math.nan,
        }
        shift = [
            max(abs(r[name]["mcmc"][e] - r[name]["nested"][e]) for e in ("lo", "hi"))
            / r[name]["nested"]["width"]
            for r in rows
        ]
        out.setdefault("mcmc_vs_nested", {})[name] = {
            "verdicts_differ": int(
                sum(r[name]["mcmc"]["covers"] != r[name]["nested"]["covers"] for r in rows)
            ),
            "median_endpoint_shift_over_width": float(np.median(shift)) if shift else math.nan,
            "max_endpoint_shift_over_width": float(np.max(shift)) if shift else math.nan,
        }
    qname = "process_noise_interior"
    if n:
        q = np.array([r[qname]["estimate"] for r in rows])
        low = np.argsort(q)[: max(1, n // 4)]
        out["low_q_quarter"] = {
            "replicates": [int(rows[i]["replicate"]) for i in low],
            "q_hat_max": float(q[low].max()),
            "albedo_coverage": {
                m: float(np.mean([rows[i]["albedo"][m]["covers"] for i in low])) for m in methods
            },
        }
        miss = [r for r in rows if not r["albedo"]["nested"]["covers"]]
        out["albedo_nested_misses"] = {
            "replicates": [int(r["replicate"]) for r in miss],
            "also_missed_by_mcmc": [
                int(r["replicate"]) for r in miss if not r["albedo"]["mcmc"]["covers"]
            ],
        }
    return out


CSV_COLUMNS = (
    "replicate set in_pool_low_q_quarter converged acceptance seconds parameter truth "
    "estimate mcmc_lo mcmc_hi mcmc_covers nested_lo nested_hi nested_covers laplace_lo "
    "laplace_hi laplace_covers tau n_tau rhat ess_bulk"
).split()


def write_csv(path: Path, rows: list[dict], names) -> None:
    """One line per replicate and free parameter (6 significant digits)."""

    def fmt(x):
        if isinstance(x, bool) or x is None:
            return "" if x is None else str(int(x))
        return f"{x:.6g}" if isinstance(x, float) else str(x)

    lines = [",".join(CSV_COLUMNS)]
    for r in rows:
        for name in names:
            c = r[name]
            vals = [r["replicate"], r.get("set"), r.get("in_pool_low_q_quarter")]
            vals += [r["mcmc"]["converged"], r["mcmc"]["acceptance"], r["mcmc"]["seconds"]]
            vals += [name, float(c["truth"]), c["estimate"]]
            for m in ("mcmc", "nested", "laplace"):
                vals += [c[m]["lo"], c[m]["hi"], c[m]["covers"]]
            vals += [c["tau"], c["n_tau"], c["rhat"], c["ess_bulk"]]
            lines.append(",".join(fmt(v) for v in vals))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--replicates", type=int, default=20, help="replicates (default 20)")
    ap.add_argument("--first", type=int, default=0, help="first replicate index (default 0)")
    ap.add_argument(
        "--seed", type=int, default=SEED, help=f"data seed (default {SEED}, the test's)"
    )
    ap.add_argument("--pool", type=int, default=POOL, help=f"keys split from the seed ({POOL})")
    ap.add_argument("--steps", type=int, default=2000, help="emcee steps per walker (2000)")
    ap.add_argument("--walkers", type=int, default=32, help="walkers per ensemble (32)")
    ap.add_argument("--ensembles", type=int, default=4, help="independent ensembles (4)")
    ap.add_argument("--burn", type=int, default=None, help="burn-in steps (steps // 4)")
    ap.add_argument("--mcmc-seed", type=int, default=0, help="sampler seed + replicate (0)")
    ap.add_argument(
        "--low-q",
        type=int,
        default=0,
        help="after the random replicates, also sample this many of the pool's replicates "
        "with the smallest fitted q (fits the whole pool; default 0)",
    )
    ap.add_argument(
        "--out",
        type=Path,
        default=None,
        help="per-replicate JSON, rewritten after every replicate (default none)",
    )
    ap.add_argument("--csv", type=Path, default=None, help="also a per-replicate CSV")
    ap.add_argument(
        "--summarise",
        type=Path,
        default=None,
        help="only summarise this JSON (an --out file; its summary rewritten)",
    )
    a = ap.parse_args(argv)
    if a.summarise is not None:
        result = json.loads(a.summarise.read_text())
        result["summary"] = full_summary(result["rows"], result["free"])
        a.summarise.write_text(json.dumps(result, indent=1) + "\n")  # the summary added
        if a.csv is not None:
            write_csv(a.csv, result["rows"], result["free"])
        print(json.dumps(result["summary"], indent=1))
        return result
    if not (0 <= a.first and a.first + a.replicates <= a.pool):
        ap.error("--first + --replicates must not exceed --pool")

    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        scene, n, dt = demo_scene(Path(tmp), "10min")
    ss_true = sc.state_space(scene, TRUTH)
    keys = jax.random.split(jax.random.PRNGKey(a.seed), a.pool)
    if not a.low_q:  # fit only the replicates sampled
        keys = keys[a.first : a.first + a.replicates]
    xs, ys = jax.jit(jax.vmap(lambda k: simulate(ss_true, k, n, TRUTH["sigma_uw_ir"], dt)))(keys)
    ys = np.asarray(ys[:, :, 0])
    params = fit_params()
    fits = fit_replicates(scene, n, dt, ys, params)
    iv = intervals(fits, params)
    space = fits.space
    t_fit = time.perf_counter() - t_start
    print(
        f"fits: {len(keys)} replicates in {t_fit:.0f} s; all ok: {bool(fits.ok.all())}, "
        f"all Hessians pd: {bool(fits.pd.all())}",
        flush=True,
    )
    offset = 0 if a.low_q else a.first  # pool index of fits' row 0
    todo = [(i, "random") for i in range(a.first, a.first + a.replicates)]
    q_hat = iv["process_noise_interior:estimate"]
    quarter = np.argsort(q_hat)[: len(q_hat) // 4] if a.low_q else np.array([], int)
    chosen = {i for i, _ in todo}
    todo += [(int(i), "low_q") for i in quarter if int(i) not in chosen][: a.low_q]
    lowq_set = {int(i) for i in quarter}

    obs = [Observation("uw_ir", np.zeros(n), unit="W m-2", noise="white")]
    _PROBLEM["p"] = StateSpaceProblem(lambda v: sc.state_space(scene, v), params, obs, dt)
    rows = []
    result = {
        "settings": {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(a).items()},
        "free": list(space.free),
        "fit_seconds": t_fit,
        "pool_low_q_quarter_q_hat_max": float(q_hat[quarter].max()) if a.low_q else None,
        "rows": rows,
    }
    for k in ("out", "summarise", "csv"):
        result["settings"].pop(k, None)
    for pool_index, which in todo:
        r = pool_index - offset
        t0 = time.perf_counter()
        z = jnp.asarray(fits.z[r])
        values = {k: float(v) for k, v in space.to_values(z).items()}
        jac = np.exp([float(params[nm].log_det_jacobian(z[i])) for i, nm in enumerate(space.free)])
        sd_z = np.sqrt(np.diagonal(fits.cov[r]))
        start = SimpleNamespace(
            values=_inside_bounds(params, values, space.free),
            stderr={nm: float(sd_z[i] * jac[i]) for i, nm in enumerate(space.free)},
            covariance=fits.cov[r],  # over z: sample uses its correlations only
            free=space.free,
        )
        post = sample(
            _log_likelihood,
            start,
            params=params,
            args=(jnp.asarray(ys[r][:, None]),),
            walkers=a.walkers,
            steps=a.steps,
            ensembles=a.ensembles,
            burn=a.burn,
            seed=a.mcmc_seed + pool_index,
            moves="de",
        )
        d = post.diagnostics
        row = {
            "replicate": pool_index,
            "set": which,
            "in_pool_low_q_quarter": (pool_index in lowq_set) if a.low_q else None,
            "mcmc": {
                "converged": bool(post.converged),
                "acceptance": float(d.acceptance),
                "seconds": time.perf_counter() - t0,
                "verdict": post.verdict,
            },
        }
        for name in space.free:
            truth = TRUTH[name]
            ci = post.ci90[name]
            row[name] = {
                "truth": truth,
                "estimate": float(iv[name + ":estimate"][r]),
                "mcmc": {
                    "lo": ci[0],
                    "hi": ci[1],
                    "covers": covers(ci, truth),
                    "median": post.values[name],
                },
                "nested": {
                    "lo": float(iv[name][r, 0]),
                    "hi": float(iv[name][r, 1]),
                    "covers": covers(iv[name][r], truth),
                },
                "laplace": {
                    "lo": float(iv[name + ":laplace"][r, 0]),
                    "hi": float(iv[name + ":laplace"][r, 1]),
                    "covers": covers(iv[name + ":laplace"][r], truth),
                },
                "tau": float(d.tau[name]),
                "n_tau": float(d.n_tau[name]),
                "rhat": float(d.rhat[name]),
                "ess_bulk": float(d.ess_bulk[name]),
            }
            for m in ("mcmc", "nested", "laplace"):
                row[name][m]["width"] = row[name][m]["hi"] - row[name][m]["lo"]
        rows.append(row)
        worst = min(space.free, key=lambda nm: row[nm]["n_tau"])
        print(
            f"replicate {pool_index} ({which}): {row['mcmc']['seconds']:.0f} s, "
            f"{'converged' if post.converged else 'NOT converged'}, min n_tau "
            f"{row[worst]['n_tau']:.0f} ({worst}), max R-hat "
            f"{max(row[nm]['rhat'] for nm in space.free):.3f}, min ESS "
            f"{min(row[nm]['ess_bulk'] for nm in space.free):.0f}, albedo covers "
            f"mcmc/nested/laplace {row['albedo']['mcmc']['covers']:d}/"
            f"{row['albedo']['nested']['covers']:d}/{row['albedo']['laplace']['covers']:d}",
            flush=True,
        )
        result["total_seconds"] = time.perf_counter() - t_start
        if a.out is not None:  # partial results survive an interrupted run
            a.out.parent.mkdir(parents=True, exist_ok=True)
            a.out.write_text(json.dumps(result, indent=1) + "\n")

    result["summary"] = full_summary(rows, space.free)
    print(json.dumps({k: result[k] for k in ("settings", "summary", "total_seconds")}, indent=1))
    if a.out is not None:
        a.out.write_text(json.dumps(result, indent=1) + "\n")
    if a.csv is not None:
        write_csv(a.csv, rows, space.free)
    return result


def full_summary(rows: list[dict], names) -> dict:
    """:func:`summarise` of the random replicates, of the low-q ones (random or added) and
    of all."""
    out = {"random": summarise([r for r in rows if r.get("set", "random") == "random"], names)}
    low = [r for r in rows if r.get("in_pool_low_q_quarter")]
    if low:
        out["pool_low_q_quarter"] = summarise(low, names)
        out["pool_low_q_quarter"].pop("low_q_quarter", None)
    return out


if __name__ == "__main__":
    main()
