"""A calibration script's loop: 20 fits of new data through ``build_problem`` + ``fit_problem``.

Run on demand (not a test)::

    python benchmarks/bench_loop.py            # 20 fits, and 2 fits the old way (~3 min)
    python benchmarks/bench_loop.py --quick    # 6 fits, 1 the old way

Workload: the embedded SURFRAD Alamosa day (2016-01-01) through
``examples/surfrad-alamosa/run.toml`` at 2-minute steps, written anew for each fit with a
different ``[model] end`` (17:00 to 23:20 UTC, 511 to 701 steps): each fit reads its run
file, builds a new ``Problem`` (new scene arrays, new observations) and fits it, as a
script looping over logs of one station does. Four free parameters (albedo, emissivity,
thermal inertia, initial interior temperature), AR(1) noise, two rounds of feasible GLS.

Reported: the time of each fit, the number of compilations of the solver (entries added
to its jit cache), the first fit in each length bucket against the warm refit of the same
problem, the resident memory after each fit, and the bound the issue sets — the loop costs
at most one compilation per bucket plus 20 warm fits × 1.5. "The old way" is the same fit
with the data baked into the residual function as constants (``least_squares`` on
``Problem.residuals``, as every ``fit_problem`` call compiled before), for the ratio.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import invphys  # noqa: E402
from invphys.build import build_problem  # noqa: E402
from invphys.fit import Param, fit_problem, least_squares  # noqa: E402
from invphys.fit import _least_squares as ls_mod  # noqa: E402
from invphys.fit._problem import padded_length  # noqa: E402

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "surfrad-alamosa" / "run.toml"


def rss_mb() -> float:
    """Current resident memory of this process. [MiB]"""
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def run_file(folder: Path, minutes: int) -> Path:
    """The example's run file with ``[model] end`` at ``minutes`` after midnight UTC."""
    text = EXAMPLE.read_text().replace(
        "[model]\n",
        '[model]\nstart = "2016-01-01T00:00:00+00:00"\n'
        f'end = "2016-01-01T{minutes // 60:02d}:{minutes % 60:02d}:00+00:00"\n',
        1,
    )
    path = folder / f"run_{minutes}.toml"
    path.write_text(text)
    return path


def old_way(problem) -> float:
    """The fit with the data as constants of the residual function (a compile per call)."""
    t = time.perf_counter()
    params = dict(problem.physical_params)
    for o in problem.observations:
        if o.noise == "ar1":
            params[f"rho_{o.name}"] = Param(0.0, fixed=True)
    least_squares(problem.residuals, params)
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="6 fits and 1 old-way fit")
    opts = ap.parse_args()
    n_fits, n_old = (6, 1) if opts.quick else (20, 2)
    ends = [17 * 60 + round(k * 380 / max(n_fits - 1, 1)) for k in range(n_fits)]
    print(
        f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"load {os.getloadavg()[0]:.2f}; jax {jax.__version__}; python {sys.version.split()[0]}"
    )
    rows, problems = [], []
    with tempfile.TemporaryDirectory() as tmp:
        t_loop = time.perf_counter()
        for minutes in ends:
            t0 = time.perf_counter()
            problem = build_problem(invphys.load_run(run_file(Path(tmp), minutes)))
            t1 = time.perf_counter()
            before = ls_mod._solve_jit._cache_size()
            fit_problem(problem)
            t2 = time.perf_counter()
            n = len(problem.observations[0].values)
            compiled = ls_mod._solve_jit._cache_size() - before
            rows.append((minutes, n, padded_length(n), t1 - t0, t2 - t1, compiled, rss_mb()))
            problems.append(problem)
        t_loop = time.perf_counter() - t_loop
    warm = []
    for problem in problems:
        t = time.perf_counter()
        fit_problem(problem)
        warm.append(time.perf_counter() - t)

    print(
        "\n| fit | end (UTC) | steps | bucket | build (s) | fit (s) | warm refit (s) | "
        "compilations | RSS (MiB) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for i, (m, n, b, tb, tf, c, r) in enumerate(rows):
        print(
            f"| {i + 1} | {m // 60:02d}:{m % 60:02d} | {n} | {b} | {tb:.2f} | {tf:.2f} | "
            f"{warm[i]:.2f} | {c} | {r:.0f} |"
        )
    buckets = sorted({r[2] for r in rows})
    first = {b: next(i for i, r in enumerate(rows) if r[2] == b) for b in buckets}
    compile_cost = sum(rows[i][4] - warm[i] for i in first.values())
    fit_total = sum(r[4] for r in rows)
    bound = compile_cost + 1.5 * sum(warm)
    rest = [rows[i][4] / warm[i] for i in range(len(rows)) if i not in first.values()]
    print(
        f"\n{len(rows)} fits in {len(buckets)} length buckets: "
        f"{sum(r[5] for r in rows)} compilations of the solver"
    )
    print(
        f"loop {t_loop:.1f} s (fits {fit_total:.1f} s); bound = compilations "
        f"{compile_cost:.1f} s + 1.5 × warm {sum(warm):.1f} s = {bound:.1f} s: "
        f"{'met' if fit_total <= bound else 'NOT met'}"
    )
    if rest:
        print(
            f"non-first fits / their warm refit: median {sorted(rest)[len(rest) // 2]:.2f}, "
            f"worst {max(rest):.2f}"
        )
    print(
        f"resident memory: {rows[0][6]:.0f} MiB after fit 1, {rows[-1][6]:.0f} MiB after "
        f"fit {len(rows)}"
    )
    old = [old_way(problems[i]) for i in range(n_old)]
    mean_new = sum(rows[i][4] for i in range(len(rows)) if i not in first.values()) / max(
        1, len(rows) - len(first)
    )
    print(
        f"the old way (data as constants, one white round): {', '.join(f'{t:.1f}' for t in old)} s "
        f"per fit; a new-data fit now {mean_new:.2f} s (two rounds): "
        f"{sum(old) / len(old) / mean_new:.0f}× less"
    )


if __name__ == "__main__":
    main()
