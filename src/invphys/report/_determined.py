"""``determined`` and its ``reason`` for every free parameter of ``result.json`` (no I/O).

A parameter is *not determined* when any of these holds (the code in ``reasons``):

- ``at_bound``: it ended at a bound of its allowed range;
- ``near_bound``: its best fit lies within one Laplace standard error of a bound;
- ``bound_mass``: more than 10 % of its posterior mass lies in the outer 5 % of its range
  (at either end; both bounds finite, a posterior sampled; on a log scale when the range
  is positive and spans more than a decade, as an R-value's 0.001–5 does, so that a
  posterior at 0.06 is not called piled at 0.001);
- ``prior_width``: its 90 % interval spans more than half of its prior's central 90 %
  range (the prior, not the data, sets it; a parameter without a prior has the uniform
  one of its bounds);
- ``structural``: the model structures fitted to the same data (this fit — its best fit and
  its reported value — and each variant) spread it over more than its 90 % interval's width;
- ``weak_direction``: it loads on a direction of the Fisher information the data do not
  constrain (or its standard error is singular);
- ``misfit_offset``: the model fails its adequacy tests and the offset variant moves it by
  more than its interval's width (a parameter the misfit trades against);
- ``no_interval``: no interval could be computed.

A state-space fit (``[model] process_noise = true``; :mod:`invphys.report._statespace`)
adds two: ``not_white``, its innovations fail Ljung–Box, and ``conditional_on_bound``,
another physical parameter with an informative prior ended at a bound (this interval is
conditional on it).

The identifiability statements are rebuilt from the same verdicts (the weak directions
and correlations are said once, in the identifiability summary), so the statements, the
flags and the tables agree.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping
from typing import Any

import numpy as np

__all__ = ["apply_determined", "prior_central90", "reasons_for"]

_Z90 = 1.6448536269514722
BOUND_MASS = 0.10
"""Posterior mass in the outer 5 % of the range above which a parameter is at its bound."""


def prior_central90(param) -> tuple[float, float] | None:
    """The central 90 % range of a parameter's prior (uniform on its bounds when it has
    none); ``None`` for an improper flat prior. [the parameter's unit]"""
    from scipy import stats

    from ..fit import LogNormal, Normal, TruncatedNormal, Uniform

    pr = param.prior
    if isinstance(pr, Normal):
        return pr.mean - _Z90 * pr.sd, pr.mean + _Z90 * pr.sd
    if isinstance(pr, LogNormal):
        return math.exp(pr.mu - _Z90 * pr.sigma), math.exp(pr.mu + _Z90 * pr.sigma)
    if isinstance(pr, TruncatedNormal):
        a, b = (pr.lower - pr.mean) / pr.sd, (pr.upper - pr.mean) / pr.sd
        lo, hi = stats.truncnorm.ppf([0.05, 0.95], a, b, loc=pr.mean, scale=pr.sd)
        return float(lo), float(hi)
    lo, hi = param.lower, param.upper
    if isinstance(pr, Uniform):
        lo, hi = pr.lower, pr.upper
    if lo is None or hi is None or not (math.isfinite(lo) and math.isfinite(hi)):
        return None
    return lo + 0.05 * (hi - lo), hi - 0.05 * (hi - lo)


def _g(x: float) -> str:
    return f"{x:.3g}"


def reasons_for(
    name: str,
    entry: Mapping[str, Any],
    param,
    *,
    best: float,
    stderr: float,
    flagged: bool,
    samples=None,
    variants: Mapping[str, float] | None = None,
    offset_value: float | None = None,
    adequate: bool = True,
) -> list[tuple[str, str]]:
    """The ``(code, sentence)`` reasons a free parameter is not determined (module docstring).

    Parameters
    ----------
    name
        The parameter.
    entry
        Its ``result.json`` entry (``ci90``, ``at_bound``, ``stderr_reason``).
    param
        Its :class:`~invphys.fit.Param` (bounds, prior).
    best, stderr
        Best-fit value and Laplace standard error. [the parameter's unit]
    flagged
        It loads on a weak direction of the Fisher information.
    samples
        Posterior draws, or ``None``.
    variants
        Variant label → the variant's best fit of this parameter.
    offset_value
        Its best fit in the offset variant.
    adequate
        The model-adequacy verdict.
    """
    out: list[tuple[str, str]] = []
    lo, hi = param.lower, param.upper
    if entry.get("at_bound"):
        out.append(("at_bound", "it ended at a bound of its allowed range"))
    elif math.isfinite(stderr) and stderr > 0:
        near = [b for b in (lo, hi) if b is not None and abs(best - b) < stderr]
        if near:
            out.append(
                (
                    "near_bound",
                    f"its best fit {_g(best)} lies within one standard error ({_g(stderr)}) "
                    f"of its bound {_g(near[0])}",
                )
            )
    if samples is not None and lo is not None and hi is not None:
        x = np.asarray(samples, dtype=float)
        if lo > 0 and hi / lo > 10:  # a range of decades: its outer 5 % on a log scale
            x, lo_s, hi_s = np.log(x), math.log(lo), math.log(hi)
        else:
            lo_s, hi_s = lo, hi
        edge = 0.05 * (hi_s - lo_s)
        mass = float(np.mean((x < lo_s + edge) | (x > hi_s - edge))) if x.size else 0.0
        if mass > BOUND_MASS:
            out.append(
                (
                    "bound_mass",
                    f"{100 * mass:.0f} % of its posterior mass lies in the outer 5 % of its range",
                )
            )
    if flagged or entry.get("stderr_reason") == "singular direction":
        out.append(("weak_direction", "it loads on a direction the data do not constrain"))
    ci = entry.get("ci90")
    if not ci:
        if not out:
            out.append(("no_interval", "no interval could be computed"))
        return out
    width = float(ci[1]) - float(ci[0])
    prior = prior_central90(param)
    if prior is not None and width > 0.5 * (prior[1] - prior[0]):
        out.append(
            (
                "prior_width",
                f"its 90 % interval (width {_g(width)}) spans more than half of its prior's "
                f"central 90 % range [{_g(prior[0])}, {_g(prior[1])}]: the prior, not the data, "
                "sets it",
            )
        )
    if variants:
        # the structures fitted to the same data: this fit (its best fit and, after MCMC, its
        # reported median) and every variant; they disagree by more than the interval is wide
        points = {"this fit": best, **{k: float(v) for k, v in variants.items()}}
        if entry.get("value") is not None and math.isfinite(float(entry["value"])):
            points["this fit's reported value"] = float(entry["value"])
        lo_k = min(points, key=lambda k: points[k])
        hi_k = max(points, key=lambda k: points[k])
        if points[hi_k] - points[lo_k] > width:
            out.append(
                (
                    "structural",
                    f"the model structures fitted to the same data put it between "
                    f"{_g(points[lo_k])} ({lo_k}) and {_g(points[hi_k])} ({hi_k}), a spread "
                    f"wider than its interval ({_g(width)})",
                )
            )
    if not adequate and offset_value is not None and abs(offset_value - best) > width:
        out.append(
            (
                "misfit_offset",
                f"the model fails its adequacy tests and a free sensor offset moves it to "
                f"{_g(offset_value)}, by more than its interval's width {_g(width)}",
            )
        )
    return out


def _variant_values(variants, name: str) -> dict[str, float]:
    return {
        label: float(vals[name])
        for label, vals in (variants or {}).items()
        if name in vals and vals[name] is not None and math.isfinite(vals[name])
    }


def apply_determined(
    result: dict,
    params: Mapping[str, Any],
    fit,
    post=None,
    variants: Mapping[str, Mapping[str, float]] | None = None,
    sensor_kinds: Collection[str] | None = None,
) -> None:
    """Set ``determined``, ``reason`` and ``reasons`` of every parameter in ``result``, and
    rebuild the identifiability statements from them (in place).

    Parameters
    ----------
    result
        The ``result.json`` content (its ``parameters``, ``model_adequacy`` and
        ``identifiability`` blocks).
    params
        The fitted problem's parameters (:class:`~invphys.fit.Param` by name).
    fit
        The best fit's :class:`~invphys.fit.LeastSquaresResult`.
    post
        The posterior (:class:`~invphys.fit.SampleResult`), or ``None``.
    variants
        Model-structure variant label → ``{parameter: best fit}``.
    sensor_kinds
        The kinds of the run's sensors: the statements' measurement hints name only what
        the run lacks (``None``: every hint).
    """
    adequacy = result.get("model_adequacy") or {}
    adequate = adequacy.get("verdict") != "not adequate"
    offset = (adequacy.get("offset_variant") or {}).get("values") or {}
    flagged = set(fit.identifiability.flagged)
    samples = getattr(post, "samples", None) or {}
    for name, entry in result["parameters"].items():
        if entry.get("fixed") or name not in fit.free:  # fixed, or a noise parameter
            entry.setdefault("reason", None)
            entry.setdefault("reasons", [])
            continue
        found = reasons_for(
            name,
            entry,
            params[name],
            best=float(fit.values[name]),
            stderr=float(fit.stderr.get(name, math.nan)),
            flagged=name in flagged,
            samples=samples.get(name),
            variants=_variant_values(variants, name),
            offset_value=offset.get(name),
            adequate=adequate,
        )
        entry["determined"] = not found
        entry["reason"] = "; ".join(s for _, s in found) or None
        entry["reasons"] = [c for c, _ in found]
    undetermined = [n for n, e in result["parameters"].items() if e.get("determined") is False]
    result.setdefault("identifiability", {})["summary"] = fit.identifiability.summary(undetermined)
    _statements(result, fit, post, sensor_kinds)


def _statements(result: dict, fit, post, sensor_kinds=None) -> None:
    """The identifiability statements: one per parameter not determined, and what the
    Laplace intervals mean when one sits at a bound."""
    from ._result import measurement_hint

    ident = result.setdefault("identifiability", {})
    params = result["parameters"]
    out = []
    for name, e in params.items():
        if e.get("determined") is not False:
            continue
        words = f"{name} is not determined by these data: {e['reason']}."
        hint = measurement_hint(name, sensor_kinds)
        if hint:
            words += f" What would pin it down: {hint}."
        out.append(words)
    bound = [n for n, e in params.items() if "at_bound" in (e.get("reasons") or [])]
    if bound:
        others = [n for n in fit.free if n not in bound and n in params]
        words = (
            f"{', '.join(bound)} {'sits' if len(bound) == 1 else 'sit'} at a bound: the Laplace "
            "intervals of the other parameters are conditional on "
            f"{'it' if len(bound) == 1 else 'them'} staying there"
        )
        if post is not None and others:
            words += (
                "; the intervals in the table are the posterior's, which are not: "
                + ", ".join(f"{n} {_interval(params[n])}" for n in others)
            )
        elif others:
            words += " (sample the posterior, `[mcmc] enabled = true`, for intervals that are not)"
        out.append(words + ".")
    ident["statements"] = out


def _interval(entry: Mapping[str, Any]) -> str:
    ci = entry.get("ci90")
    return f"[{_g(ci[0])}, {_g(ci[1])}]" if ci else "(no interval)"
