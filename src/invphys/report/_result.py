"""The content of ``result.json``: every block, from the fit objects (no I/O here)."""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from ..fit._predictive import laplace_interval

__all__ = [
    "HINT_ALTERNATIVES",
    "MEASUREMENT_HINTS",
    "SCHEMA_VERSION",
    "covariance_dict",
    "identifiability_dict",
    "json_default",
    "mcmc_dict",
    "measurement_hint",
    "result_dict",
    "result_parameters",
    "result_schema",
    "sensor_kinds",
]


#: Version of the layout of ``result.json`` (its JSON Schema: ``result.schema.json``).
SCHEMA_VERSION = 1


def result_schema() -> dict:
    """The JSON Schema (draft 2020-12) of ``result.json``, shipped with invphys.

    Examples
    --------
    >>> result_schema()["properties"]["schema_version"]["const"] == SCHEMA_VERSION
    True
    """
    import json
    from importlib.resources import files

    text = files("invphys.report").joinpath("result.schema.json").read_text(encoding="utf-8")
    return json.loads(text)


def _finite(x):
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def result_parameters(params: Mapping, fit, posterior=None, best: Mapping | None = None) -> dict:
    """The ``parameters`` block of ``result.json``.

    ``best`` supplies best-fit values of parameters the least-squares result does not hold
    (the noise estimates of a two-step fit).
    """
    best = dict(best or {})
    out = {}
    flagged = set(fit.identifiability.flagged)
    for name, p in params.items():
        entry: dict[str, Any] = {
            "unit": p.unit or "",
            "fixed": bool(p.fixed),
            "initial": float(p.value),
            "lower": p.lower,
            "upper": p.upper,
        }
        if posterior is not None and name in posterior.values:
            entry["value"] = _finite(posterior.values[name])
            entry["stderr"] = None if p.fixed else _finite(posterior.stderr.get(name))
            ci = posterior.ci90.get(name)
            entry["ci90"] = None if (p.fixed or ci is None) else [float(ci[0]), float(ci[1])]
            entry["source"] = "posterior"
            entry["best_fit"] = _finite(fit.values.get(name)) if name in fit.values else None
            entry.update(_laplace_keys(p, fit, name))
        else:
            v = fit.values.get(name, best.get(name, p.value))
            se = None if p.fixed else _finite(fit.stderr.get(name))
            entry["value"] = _finite(v)
            entry["stderr"] = se
            entry["ci90"] = (
                None if (p.fixed or se is None) else list(laplace_interval(p, float(v), se) or [])
            ) or None
            entry["source"] = "least_squares"
        reason = fit.stderr_reason.get(name) if not p.fixed else None
        entry["stderr_reason"] = reason
        entry["at_bound"] = bool(fit.at_bound.get(name, False))
        entry["determined"] = not (name in flagged or reason == "singular direction")
        out[name] = entry
    return out


def _laplace_keys(p, fit, name: str) -> dict:
    """Beside a posterior estimate: the best fit's Laplace standard error and 90 % interval."""
    se = None if p.fixed or name not in fit.values else _finite(fit.stderr.get(name))
    ci = laplace_interval(p, float(fit.values[name]), se) if se is not None else None
    return {"best_fit_stderr": se, "best_fit_ci90": list(ci) if ci else None}


#: What measurement would pin a parameter down (for the report's plain-words section): by
#: parameter, the alternatives (the sensor kind that makes one, or ``None`` for a measurement
#: no run-file sensor stands for) and the words after them. :func:`measurement_hint` keeps
#: only the alternatives a run lacks.
HINT_ALTERNATIVES: Mapping[str, tuple[tuple[tuple[str | None, str], ...], str]] = MappingProxyType(
    {
        "albedo": (
            (("reflected_shortwave", "a downward-looking pyranometer (reflected shortwave)"),),
            "measures it directly",
        ),
        "emissivity": (
            (
                ("band_radiance", "a band-radiance camera beside the broadband pyrgeometer"),
                (None, "a lab emissivity measurement"),
            ),
            "separates ε from T_s",
        ),
        "r_value": (
            (("ground_heat_flux", "a heat-flux plate"), (None, "a subsurface thermometer")),
            "constrains the conduction",
        ),
        "heat_capacity": (
            (("ground_heat_flux", "a heat-flux plate"), (None, "a subsurface thermometer")),
            "constrains the storage",
        ),
        "thermal_inertia": (
            (
                ("ground_heat_flux", "a soil heat-flux plate"),
                (None, "temperatures at two depths"),
            ),
            "",
        ),
        "convection_scale": (
            (
                ("sensible_heat_flux", "a sensible-heat flux (eddy covariance)"),
                (None, "wind and air temperature at the surface's height"),
            ),
            "",
        ),
        "interior_temperature_initial": (
            ((None, "a subsurface or interior thermometer at the start"),),
            "",
        ),
        "moisture_availability": (
            (("latent_heat_flux", "a latent-heat flux"), (None, "soil-moisture measurement")),
            "",
        ),
    }
)


def measurement_hint(name: str, sensor_kinds: Collection[str] | None = None) -> str | None:
    """What would pin parameter ``name`` down, naming only what a run with sensors of
    ``sensor_kinds`` lacks (``None``: the run's sensors are not known, every alternative);
    ``None`` when there is no hint or the run already has every measurement named.

    Examples
    --------
    >>> measurement_hint("albedo")
    'a downward-looking pyranometer (reflected shortwave) measures it directly'
    >>> measurement_hint("albedo", {"longwave_up", "reflected_shortwave"}) is None
    True
    >>> measurement_hint("r_value", {"ground_heat_flux"})
    'a subsurface thermometer constrains the conduction'
    """
    entry = HINT_ALTERNATIVES.get(name.split(".")[-1])
    if entry is None:
        return None
    alternatives, tail = entry
    have = set(sensor_kinds) if sensor_kinds is not None else set()
    kept = [words for kind, words in alternatives if kind is None or kind not in have]
    return " or ".join(kept) + (f" {tail}" if tail else "") if kept else None


#: Every hint with all its alternatives, by parameter (:func:`measurement_hint` without the
#: run's sensors).
MEASUREMENT_HINTS: Mapping[str, str] = MappingProxyType(
    {k: h for k in HINT_ALTERNATIVES if (h := measurement_hint(k)) is not None}
)


def sensor_kinds(run) -> frozenset[str]:
    """The kinds of a run's sensors (``"rgb"`` for its RGB cameras)."""
    kinds = {s.kind for s in getattr(run, "sensors", ())}
    return frozenset(kinds | ({"rgb"} if getattr(run, "rgb_sensors", ()) else set()))


def identifiability_dict(fit, posterior=None, sensor_kinds: Collection[str] | None = None) -> dict:
    """The ``identifiability`` block of ``result.json``: the summary and one sentence per
    finding (weak directions, strong correlations, bounds, what would pin a parameter down:
    only measurements a run with sensors of ``sensor_kinds`` lacks)."""
    ident = fit.identifiability
    statements = []
    for wd in ident.weak_directions:
        statements.append(wd.sentence())
    for a, b, r in ident.strong_correlations:
        statements.append(
            f"{a} and {b} are strongly correlated (r = {r:+.3f}): the data "
            "constrain a combination of the two better than either."
        )
    for name in ident.at_bound:
        statements.append(f"{name} ended at a bound of its allowed range.")
    weak = set(ident.flagged) | set(ident.at_bound)
    for name in fit.free:
        v, se = fit.values.get(name), fit.stderr.get(name)
        if v and se and math.isfinite(se) and abs(se / v) > 0.25:
            weak.add(name)
    for name in sorted(weak):
        hint = measurement_hint(name, sensor_kinds)
        if hint:
            statements.append(
                f"{name} is poorly determined by these data; what would pin it down: {hint}."
            )
    return {
        "summary": ident.summary(),
        "statements": statements,
        "condition_number": _finite(ident.condition_number),
        "flagged": list(ident.flagged),
    }


def mcmc_dict(post) -> dict:
    """The ``mcmc`` block of ``result.json``: :meth:`invphys.fit.SampleResult.to_dict`."""
    return post.to_dict()


def _model_description(run) -> dict:
    m = run.model
    desc = (
        f"surface energy balance; shortwave {m.incoming_radiation}, sky longwave "
        f"{m.sky_longwave}, convection {m.convection}, conduction {m.conduction}"
        + (", latent heat" if m.latent_heat else "")
        + (", surface heat capacity" if m.surface_heat_capacity else "")
        + f"; step {m.time_step_seconds:g} s"
    )
    return {
        "description": desc,
        "incoming_radiation": m.incoming_radiation,
        "sky_longwave": m.sky_longwave,
        "convection": m.convection,
        "conduction": m.conduction,
        "latent_heat": m.latent_heat,
        "surface_heat_capacity": m.surface_heat_capacity,
        "time_step_s": m.time_step_seconds,
    }


def _noise_words(problem, pf) -> str:
    """Each sensor's noise model, in words."""
    words = []
    for o in problem.observations:
        if o.noise == "ar1":
            words.append(
                f"{o.name}: Gaussian AR(1) errors (σ and lag-1 ρ fitted; best-fit ρ = "
                f"{pf.rho[o.name]:.3f}), exact likelihood; best fit by two-step "
                "Prais–Winsten feasible GLS"
            )
        else:
            words.append(f"{o.name}: white Gaussian errors")
    return "; ".join(words)


def _robust_loss_warning(run, post) -> list[str]:
    """A robust loss shapes the best fit only; say so when a posterior was sampled too."""
    if post is None or run.fit.loss == "linear":
        return []
    return [
        f'[fit] loss = "{run.fit.loss}" shapes the best fit and its Laplace intervals only: '
        "the posterior samples the Gaussian likelihood, so outliers still pull it (and inflate "
        "the noise estimates)"
    ]


def _matrix(m) -> list[list[float | None]] | None:
    """A matrix as nested lists, NaN → ``None`` (JSON has no NaN)."""
    if m is None:
        return None
    return [[_finite(x) for x in row] for row in np.asarray(m, dtype=float)]


def covariance_dict(fit, post=None) -> dict:
    """The ``covariance`` block of ``result.json``: best fit (Laplace) and posterior.

    ``best_fit``: the Laplace (Gauss–Newton) covariance and correlation of the best fit's
    free parameters in their own units (rows of parameters without a standard error are
    ``null``), with its convention. ``posterior`` (``null`` without one): the sample
    covariance and correlation of the kept draws of every free parameter, noise parameters
    included. Each has ``parameters`` (the row order) and ``units``.
    """
    best = None
    if fit.covariance is not None:
        best = {
            "method": "laplace",
            "parameters": list(fit.free),
            "units": [fit.units.get(n) or "" for n in fit.free],
            "covariance": _matrix(fit.covariance),
            "correlation": _matrix(fit.correlation),
            "scaled_by_redchi": bool(fit.covariance_scaled),
            "convention": fit.covariance_convention,
        }
    posterior = None
    if post is not None and post.free:
        x = np.stack([np.asarray(post.samples[n], dtype=float) for n in post.free])
        cov = np.atleast_2d(np.cov(x))
        with np.errstate(invalid="ignore", divide="ignore"):
            sd = np.sqrt(np.diag(cov))
            corr = cov / np.outer(sd, sd)
        posterior = {
            "method": "samples",
            "parameters": list(post.free),
            "units": [post.params[n].unit or "" for n in post.free],
            "covariance": _matrix(cov),
            "correlation": _matrix(corr),
            "n_draws": int(x.shape[1]),
        }
    return {"best_fit": best, "posterior": posterior}


def _steps_dict(fit, max_steps: int) -> dict:
    """``fit.steps``: each internal solve's steps (each ≤ ``max_steps``) and their total."""
    solves = [int(k) for k in (fit.solve_steps or (fit.n_steps,))]
    return {
        "solves": solves,
        "final_solve": solves[-1],
        "total": sum(solves),
        "max_steps": max_steps,
    }


def _add_output_keys(result: dict, run, pf, post) -> dict:
    """The keys of the result-exchange layout: schema version, covariances, step counts."""
    result["fit"]["steps"] = _steps_dict(pf.result, int(run.fit.max_steps))
    result["covariance"] = covariance_dict(pf.result, post)
    return {"schema_version": SCHEMA_VERSION, **result}


def result_dict(run, problem, pf, post, rmse, figures, energy_warnings, title=None) -> dict:
    """The content of ``result.json`` (before the fusion comparison and any extra keys).

    ``run`` is the :class:`~invphys.build.Run`, ``problem`` the fitted
    :class:`~invphys.fit.Problem`, ``pf`` the best fit (:func:`invphys.fit.fit_problem`),
    ``post`` the posterior or ``None``, ``rmse`` each sensor's RMSE, ``figures`` the figures
    drawn, ``energy_warnings`` the energy-balance warnings.
    """
    from .. import __version__

    fit = pf.result
    result = {
        "invphys_version": __version__,
        "title": title or f"invphys fit: {Path(run.path).name}",
        "run_sha256": run.run_sha256,
        "model": _model_description(run),
        "parameters": result_parameters(problem.params, fit, post, best=pf.values),
        "fit": {
            "method": fit.method,
            "loss": fit.loss,
            "f_scale": float(run.fit.f_scale),
            "converged": bool(fit.converged),
            "n_data": int(problem.n_data),
            "n_free": int(fit.n_free),
            "rmse": dict(rmse),
            "rmse_unit": {o.name: o.unit for o in problem.observations},
            "message": fit.message,
            "chi2": _finite(fit.chi2),
            "aic": _finite(fit.aic),
            "bic": _finite(fit.bic),
            "noise": _noise_words(problem, pf),
            "noise_estimates": {"sigma": pf.sigma, "rho": pf.rho},
        },
        "mcmc": mcmc_dict(post) if post is not None else None,
        "identifiability": identifiability_dict(fit, post, sensor_kinds(run)),
        "warnings": list(run.warnings)
        + ([] if fit.converged else ["the best fit did not converge"])
        + (list(post.warnings) if post is not None else [])
        + _robust_loss_warning(run, post)
        + energy_warnings,
        "inputs": [{"role": i.role, "path": str(i.path), "sha256": i.sha256} for i in run.inputs],
        "figures": figures,
    }
    return _add_output_keys(result, run, pf, post)


def json_default(x):
    """What :func:`json.dumps` writes for NumPy values and paths."""
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, Path):
        return str(x)
    if hasattr(x, "item"):
        return x.item()
    return str(x)
