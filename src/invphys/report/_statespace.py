"""The result of a grey-box state-space fit: ``result.json`` content, verdicts, figure.

``[model] process_noise = true`` (docs/physics.md §10.4). The residuals of record are the
standardised innovations; the interior temperature is reported as the filter tracked it
(each step from the data up to it) and as the RTS smoother gives it (all data), both with
90 % bands.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ._figures import _plt, _save

__all__ = [
    "add_posterior",
    "complete_result",
    "innovation_adequacy",
    "plot_interior_temperature",
    "state_space_result",
    "state_space_verdicts",
]

_Z90 = 1.6448536269514722
#: Ljung–Box p below which the innovations count as not white.
WHITENESS_P = 0.01


def plot_interior_temperature(time, filtered, filtered_sd, smoothed, smoothed_sd, path) -> Path:
    """The interior temperature the filter tracked and the smoothed one, with 90 % bands.

    Parameters
    ----------
    time
        Step times.
    filtered, filtered_sd
        m_k|k and its sd. [K]
    smoothed, smoothed_sd
        m_k|n and its sd. [K]
    path
        PNG file.
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 3.6))
    f, fs = np.asarray(filtered), np.asarray(filtered_sd)
    s, ss = np.asarray(smoothed), np.asarray(smoothed_sd)
    ax.fill_between(time, f - _Z90 * fs, f + _Z90 * fs, alpha=0.25, label="filtered, 90 %")
    ax.plot(time, f, lw=1.2, label="filtered (data up to each step)")
    ax.fill_between(time, s - _Z90 * ss, s + _Z90 * ss, alpha=0.25, label="smoothed, 90 %")
    ax.plot(time, s, lw=1.0, ls="--", label="smoothed (all data)")
    ax.set_ylabel("interior temperature [K]")
    ax.legend(fontsize=8)
    fig.autofmt_xdate()
    return _save(fig, Path(path))


def state_space_verdicts(
    params: Mapping[str, Any], fit: Any, innovations: Mapping[str, Mapping[str, float]]
) -> dict[str, tuple[bool, str | None]]:
    """Per free parameter ``(determined, reason)`` of a state-space fit.

    Not determined: no Laplace interval (at a bound, or on a direction the Hessian does
    not constrain); the innovations of a sensor not white (Ljung–Box p < 0.01: the model
    is wrong in a way the noise does not absorb, and every interval is too narrow); or a
    physical parameter with an informative prior pushed to a bound (the fit compensates a
    structural misfit there, and the others' intervals are conditional on it).
    """
    coded = _coded_verdicts(params, fit, innovations)
    return {n: (d, reason) for n, (d, reason, _) in coded.items()}


def _coded_verdicts(
    params: Mapping[str, Any], fit: Any, innovations: Mapping[str, Mapping[str, float]]
) -> dict[str, tuple[bool, str | None, str | None]]:
    """:func:`state_space_verdicts` with the reason's code (result.schema.json's
    ``reasons``): ``no_interval``, ``not_white`` or ``conditional_on_bound``."""
    out: dict[str, tuple[bool, str | None, str | None]] = {}
    bad_white = [
        f"{name} (Ljung-Box p = {d['ljung_box_p']:.2g})"
        for name, d in innovations.items()
        if d["ljung_box_p"] < WHITENESS_P
    ]
    pushed = [
        n
        for n in fit.free
        if not math.isfinite(fit.stderr[n])
        and params[n].prior is not None
        and type(params[n].prior).__name__ not in ("Uniform", "LogNormal")
    ]
    for n in fit.free:
        if not math.isfinite(fit.stderr[n]):
            out[n] = (
                False,
                "no Laplace interval: at a bound or not constrained by the data",
                "no_interval",
            )
        elif bad_white:
            out[n] = (False, "innovations not white: " + ", ".join(bad_white), "not_white")
        elif pushed and not n.startswith(("sigma_", "process_noise_")):
            out[n] = (
                False,
                f"{', '.join(pushed)} ended at a bound against its prior: the model "
                "compensates a structural misfit there, and this interval is conditional "
                "on it",
                "conditional_on_bound",
            )
        else:
            out[n] = (True, None, None)
    return out


def state_space_result(
    problem: Any,
    fit: Any,
    innovations: Mapping[str, Mapping[str, float]],
    figures: list[dict[str, str]],
    warnings: list[str],
    *,
    title: str | None = None,
    version: str = "",
) -> dict[str, Any]:
    """The ``result.json`` content of a state-space fit (docs/outputs.md)."""
    verdicts = _coded_verdicts(problem.params, fit, innovations)
    parameters = {}
    for name, p in problem.params.items():
        entry: dict[str, Any] = {
            "value": fit.values[name],
            "unit": p.unit or "",
            "fixed": bool(p.fixed),
        }
        if not p.fixed:
            lo, hi = fit.interval90[name]
            se = fit.stderr[name]
            entry["stderr"] = se if math.isfinite(se) else None
            entry["ci90"] = [lo, hi] if math.isfinite(lo) and math.isfinite(hi) else None
            entry["determined"], reason, code = verdicts[name]
            if reason:
                entry["reason"] = reason
                entry["reasons"] = [code]
        parameters[name] = entry
    return {
        "invphys_version": version,
        "title": title or "invphys state-space fit",
        "identifiability": {"statements": _statements(parameters)},
        "mode": "state_space",
        "parameters": parameters,
        "fit": {
            "converged": fit.converged,
            "message": f"BFGS on the full negative log-posterior, {fit.n_steps} steps"
            + ("" if fit.converged else " (not converged)"),
            "method": "bfgs",
            "filter": problem.method,
            "log_likelihood": fit.log_likelihood,
            "log_likelihood_kind": f"{problem.method.upper()} approximation",
            "hessian_positive_definite": fit.hessian_ok,
            "interval_method": getattr(fit, "interval_method", "laplace"),
            "n_data": fit.n_data,
            "aic": fit.aic,
        },
        "innovations": dict(innovations),
        "figures": figures,
        "warnings": warnings,
    }


def _statements(parameters: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """One sentence per free parameter that is not determined, with its reason."""
    return [
        f"{name} is not determined by these data: {e['reason']}."
        for name, e in parameters.items()
        if e.get("determined") is False and e.get("reason")
    ]


def add_posterior(
    result: dict[str, Any],
    params: Mapping[str, Any],
    fit: Any,
    post: Any,
    variants: Mapping[str, Mapping[str, float]] | None = None,
) -> None:
    """Put an emcee posterior of a state-space fit into its ``result.json`` content (in place).

    Every free parameter's ``value``, ``stderr`` and ``ci90`` become the posterior median,
    sd and 5–95 % quantiles (``source: "posterior"``), the best fit and its Laplace σ and
    interval moving to ``best_fit``, ``best_fit_stderr`` and ``best_fit_ci90``; the
    ``mcmc`` block is the sampler's (:meth:`~invphys.fit.SampleResult.to_dict`, its
    diagnostics and verdict). Beside the Laplace verdicts (:func:`state_space_verdicts`)
    a physical parameter is not determined when more than 10 % of its posterior lies in
    the outer 5 % of its range, or when the model-structure ``variants`` (label →
    ``{parameter: best fit}``) spread it wider than its posterior interval
    (:func:`invphys.report._determined.reasons_for`'s ``bound_mass`` and ``structural``).
    """
    from ._determined import reasons_for

    for name, e in result["parameters"].items():
        if e.get("fixed") or name not in post.values:
            continue
        e["best_fit"], e["best_fit_stderr"], e["best_fit_ci90"] = (
            e["value"],
            e.get("stderr"),
            e.get("ci90"),
        )
        lo, hi = post.ci90[name]
        e.update(
            value=float(post.values[name]),
            stderr=float(post.stderr[name]),
            ci90=[float(lo), float(hi)],
            source="posterior",
        )
        if name.startswith(("sigma_", "process_noise_")):
            continue
        vals = {
            label: float(v[name])
            for label, v in (variants or {}).items()
            if name in v and v[name] is not None and math.isfinite(v[name])
        }
        found = [
            (code, words)
            for code, words in reasons_for(
                name,
                e,
                params[name],
                best=float(fit.values[name]),
                stderr=float(fit.stderr[name]),
                flagged=False,
                samples=post.samples.get(name),
                variants=vals,
            )
            if code in ("bound_mass", "structural")
        ]
        if found:
            e["determined"] = False
            e["reason"] = "; ".join(w for w in (e.get("reason"), *(w for _, w in found)) if w)
            e["reasons"] = [*(e.get("reasons") or []), *(c for c, _ in found)]
    result["mcmc"] = post.to_dict()
    result["identifiability"] = {"statements": _statements(result["parameters"])}
    if not post.converged:
        result["warnings"].append("the posterior sample did not converge: " + post.verdict)


def innovation_adequacy(innovations: Mapping[str, Mapping[str, float]]) -> dict[str, Any]:
    """The ``model_adequacy`` block of a state-space fit: Ljung–Box on each sensor's
    standardised innovations (the residuals of record), Holm-adjusted over the sensors.

    A correct model's innovations are white with unit variance; p < :data:`WHITENESS_P`
    after the adjustment fails the test (the model is not adequate).
    """
    names = list(innovations)
    ps = np.array([float(innovations[n]["ljung_box_p"]) for n in names])
    order = np.argsort(ps)
    adjusted = np.empty_like(ps)
    running = 0.0
    for rank, i in enumerate(order):  # Holm's step-down adjustment
        running = max(running, min(1.0, (len(ps) - rank) * ps[i]))
        adjusted[i] = running
    tests = []
    for j, n in enumerate(names):
        d = innovations[n]
        passed = bool(adjusted[j] >= WHITENESS_P)
        tests.append(
            {
                "test": "ljung_box_innovations",
                "sensor": n,
                "statistic": float(d["ljung_box_q"]),
                "df": int(d["ljung_box_lags"]),
                "p_value": float(ps[j]),
                "p_adjusted": float(adjusted[j]),
                "threshold": WHITENESS_P,
                "passed": passed,
                "description": f"{n}: the standardised innovations are "
                + ("white" if passed else "autocorrelated")
                + f" (lag-1 {d['lag1']:+.2f}, Ljung–Box over {d['ljung_box_lags']} lags, "
                f"p = {ps[j]:.2g})",
            }
        )
    failed = [t for t in tests if not t["passed"]]
    return {
        "verdict": "not adequate" if failed else "adequate",
        "alpha": WHITENESS_P,
        "tests": tests,
        "advice": [
            "the filter's innovations keep a structure the process noise does not absorb: "
            "try another conduction model (soil_column, slab) or a fitted sensor offset "
            '(calibration = { offset = "fit" })'
        ]
        if failed
        else [],
        "offset_variant": None,
    }


def _block(method: str, names, units, cov) -> dict[str, Any]:
    cov = np.atleast_2d(np.asarray(cov, dtype=float))
    with np.errstate(invalid="ignore", divide="ignore"):
        sd = np.sqrt(np.diag(cov))
        corr = cov / np.outer(sd, sd)

    def m(a):
        return [[float(x) if math.isfinite(x) else None for x in row] for row in a]

    return {
        "method": method,
        "parameters": list(names),
        "units": list(units),
        "covariance": m(cov),
        "correlation": m(corr),
    }


def complete_result(
    result: dict[str, Any], run: Any, problem: Any, fit: Any, post: Any = None
) -> dict[str, Any]:
    """The keys every ``result.json`` carries (result.schema.json), for a state-space fit:
    the schema version, the run's SHA-256, model and inputs, each parameter's bounds and
    initial value, the step counts and the covariances (joint Laplace, and the posterior
    draws' when sampled)."""
    from ._result import SCHEMA_VERSION, _model_description

    model = _model_description(run)
    model["description"] += (
        f"; grey-box state space (process noise, {problem.method.upper()} likelihood)"
    )
    model["process_noise"] = True
    for name, e in result["parameters"].items():
        p = problem.params[name]
        e.setdefault("stderr", None)
        e.setdefault("ci90", None)
        e.setdefault("source", "least_squares")
        e.update(initial=float(p.value), lower=p.lower, upper=p.upper)
        e["at_bound"] = bool(
            not p.fixed and name in fit.free and not math.isfinite(fit.stderr[name])
            and any(b is not None and abs(fit.values[name] - b) <= 1e-6 * max(1.0, abs(b))
                    for b in (p.lower, p.upper))
        )  # fmt: skip
    f = result["fit"]
    f["loss"] = "linear"
    f["steps"] = {
        "solves": [int(fit.n_steps)],
        "final_solve": int(fit.n_steps),
        "total": int(fit.n_steps),
        "max_steps": int(run.fit.max_steps),
    }
    units = [problem.params[n].unit or "" for n in fit.free]
    covariance = {"best_fit": _block("laplace", fit.free, units, fit.covariance), "posterior": None}
    if post is not None and post.free:
        x = np.stack([np.asarray(post.samples[n], dtype=float) for n in post.free])
        block = _block(
            "samples", post.free, [post.params[n].unit or "" for n in post.free], np.cov(x)
        )
        covariance["posterior"] = {**block, "n_draws": int(x.shape[1])}
    ident = result.setdefault("identifiability", {"statements": []})
    bad = [n for n, e in result["parameters"].items() if e.get("determined") is False]
    ident["summary"] = (
        "Not determined by these data: " + ", ".join(bad) + "." if bad
        else "Every free parameter is determined by these data."
    )  # fmt: skip
    result["warnings"] = list(run.warnings) + list(result["warnings"])
    result.setdefault("mcmc", None)
    return {
        "schema_version": SCHEMA_VERSION,
        **result,
        "run_sha256": run.run_sha256,
        "model": model,
        "covariance": covariance,
        "inputs": [{"role": i.role, "path": str(i.path), "sha256": i.sha256} for i in run.inputs],
    }
