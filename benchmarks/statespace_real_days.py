"""The state-space fit on the three real days: the albedo against the radiometers' value.

Run: ``PYTHONPATH=src python benchmarks/statespace_real_days.py [demo|payerne|csv ...]
[--ar1]``. Each run file is the shipped one with ``[model] process_noise = true``, white
sensor noise and only the thermal sensor (Payerne's reflected-shortwave pyranometer left
out: a thermal-only albedo). With ``--ar1`` the same thermal-only run file keeps its AR(1)
errors and no process noise instead (the least-squares best fit, two-step feasible GLS,
and its Laplace interval), and the residuals of record are the Prais–Winsten innovations
(e_t − ρ e_{t−1})/(σ√(1 − ρ²)). Prints one JSON line per day (docs/validation.md).
"""

from __future__ import annotations

import json
import re
import sys
import tempfile
import time
from pathlib import Path

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

from invphys.build import build_state_space_problem, load_run  # noqa: E402
from invphys.demo import _demo_path, measured_albedo  # noqa: E402
from invphys.fit import fit_state_space, state_space_series  # noqa: E402
from invphys.report._statespace import state_space_verdicts  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def thermal_only_text(text: str) -> str:
    """A run file's text without its reflected-shortwave sensor."""
    blocks = re.split(r"(?=^\[\[sensors\]\])", text, flags=re.M)
    return "".join(b for b in blocks if 'kind = "reflected_shortwave"' not in b)


def state_space_text(text: str) -> str:
    """A run file's text with process noise on, white noise, no reflected-shortwave sensor."""
    text = re.sub(r"^\[model\]\s*$", "[model]\nprocess_noise = true", text, count=1, flags=re.M)
    text = re.sub(r"noise = \{[^}]*\}", 'noise = { model = "white" }', text)
    return thermal_only_text(text)


def payerne_albedo() -> float:
    """swu/ghi by least squares through the origin where ghi > 200 W m-2."""
    run = load_run(ROOT / "examples" / "payerne-bsrn" / "run.toml")
    swu = np.asarray(run.observations["swu"].values, float)
    ghi = np.asarray(run.drivers["shortwave_down"], float)
    m = np.isfinite(swu) & np.isfinite(ghi) & (ghi > 200.0)
    return float(np.sum(swu[m] * ghi[m]) / np.sum(ghi[m] ** 2))


DAYS = {
    "demo": (lambda: _demo_path(), lambda: measured_albedo()[0]),
    "payerne": (lambda: ROOT / "examples" / "payerne-bsrn" / "run.toml", payerne_albedo),
    "csv": (lambda: ROOT / "examples" / "your-own-csv" / "run.toml", lambda: measured_albedo()[0]),
}


def fit_day(name: str) -> dict:
    path, measured = DAYS[name]
    src = Path(path())
    with tempfile.TemporaryDirectory() as tmp:
        run_path = Path(tmp) / "run.toml"
        text = state_space_text(src.read_text())
        text = text.replace("walkers = 16", "walkers = 32")
        run_path.write_text(text)
        for f in src.parent.glob("*.csv"):
            (Path(tmp) / f.name).write_bytes(f.read_bytes())
        t0 = time.perf_counter()
        problem = build_state_space_problem(load_run(run_path))
        fit = fit_state_space(problem)
        series = state_space_series(problem, fit.values)
    diag = series["innovation_diagnostics"]
    verdict = state_space_verdicts(problem.params, fit, diag)
    a = measured()
    lo, hi = fit.interval90["albedo"]
    return {
        "day": name,
        "measured_albedo": a,
        "albedo": fit.values["albedo"],
        "ci90": [lo, hi],
        "covers": bool(lo <= a <= hi),
        "determined": verdict["albedo"][0],
        "reason": verdict["albedo"][1],
        "emissivity": fit.values.get("emissivity"),
        "values": fit.values,
        "log_likelihood_ekf": fit.log_likelihood,
        "innovations": diag,
        "converged": fit.converged,
        "seconds": time.perf_counter() - t0,
    }


def fit_day_ar1(name: str) -> dict:
    """The AR(1) least-squares fit of the thermal-only run file (no process noise)."""
    import jax.numpy as jnp

    from invphys.build import build_problem
    from invphys.fit import innovation_diagnostics, laplace_interval
    from invphys.fit._problem import fit_problem

    path, measured = DAYS[name]
    src = Path(path())
    with tempfile.TemporaryDirectory() as tmp:
        run_path = Path(tmp) / "run.toml"
        run_path.write_text(thermal_only_text(src.read_text()))
        for f in src.parent.glob("*.csv"):
            (Path(tmp) / f.name).write_bytes(f.read_bytes())
        t0 = time.perf_counter()
        run = load_run(run_path)
        problem = build_problem(run)
        pf = fit_problem(problem, use_priors=problem.has_informative_priors)
    o = problem.observations[0]
    pred = np.asarray(problem.predict({k: jnp.asarray(v) for k, v in pf.values.items()})[o.name])
    e = np.where(o.mask, o.values - pred, np.nan)
    rho, sigma = pf.rho[o.name], pf.sigma[o.name]
    u = (e[1:] - rho * e[:-1]) / (sigma * np.sqrt(1.0 - rho**2))
    a = measured()
    v, se = pf.result.values["albedo"], pf.result.stderr["albedo"]
    ci = (
        laplace_interval(problem.params["albedo"], float(v), float(se)) if np.isfinite(se) else None
    )
    return {
        "day": name,
        "likelihood": "ar1",
        "measured_albedo": a,
        "albedo": float(v),
        "ci90": list(ci) if ci else None,
        "covers": bool(ci is not None and ci[0] <= a <= ci[1]),
        "emissivity": float(pf.values.get("emissivity", np.nan)),
        "rho": rho,
        "sigma": sigma,
        "innovations": innovation_diagnostics(u),
        "converged": bool(pf.result.converged),
        "seconds": time.perf_counter() - t0,
    }


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--ar1"]
    fit = fit_day_ar1 if "--ar1" in sys.argv else fit_day
    for day in args or list(DAYS):
        print(json.dumps(fit(day), default=float), flush=True)
