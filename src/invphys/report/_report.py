"""Posterior and fit reports: ``report.md`` and ``report.html`` from ``result.json``.

The report is rendered from the result dictionary alone (plus the PNG figures that sit
beside it), so ``invphys report DIR`` can re-render any complete result folder.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from ._adequacy import adequacy_rows, adequacy_sentence
from ._document import Document

__all__ = [
    "REQUIRED_KEYS",
    "ResultFolderError",
    "format_report",
    "load_result",
    "render_report",
]

#: Top-level keys every ``result.json`` has.
REQUIRED_KEYS = (
    "invphys_version",
    "run_sha256",
    "model",
    "parameters",
    "fit",
    "identifiability",
    "warnings",
    "inputs",
)


class ResultFolderError(ValueError):
    """A result folder that is incomplete, damaged or from another version."""


def _fmt(x: Any, digits: int = 4) -> str:
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    try:
        v = float(x)
    except (TypeError, ValueError):
        return str(x)
    if not math.isfinite(v):
        return "not estimated"
    if v == 0:
        return "0"
    return f"{v:.{digits}g}"


def load_result(folder: str | Path) -> dict:
    """Read and check ``folder/result.json``.

    Raises
    ------
    ResultFolderError
        When the folder or its ``result.json`` is missing, unreadable, lacks a required
        key, or was written by another major.minor version of invphys.
    """
    from .._version import __version__

    folder = Path(folder)
    path = folder / "result.json"
    if not folder.is_dir():
        raise ResultFolderError(f"{folder}: no such result folder")
    if not path.is_file():
        raise ResultFolderError(
            f"{folder}: no result.json — the run did not complete (or this is not a result folder)"
        )
    try:
        result = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as e:
        raise ResultFolderError(
            f"{path}, line {e.lineno}, column {e.colno}: not valid JSON ({e.msg})"
        ) from None
    if not isinstance(result, dict):
        raise ResultFolderError(f"{path}: expected a JSON object at the top level")
    missing = [k for k in REQUIRED_KEYS if k not in result]
    if missing:
        raise ResultFolderError(f"{path}: incomplete result, missing key(s): {', '.join(missing)}")
    theirs = str(result["invphys_version"]).split(".")[:2]
    ours = __version__.split(".")[:2]
    if theirs != ours:
        raise ResultFolderError(
            f"{path}: written by invphys {result['invphys_version']}, this is {__version__}; "
            "re-run the fit with this version (or use the matching invphys to render it)"
        )
    return result


#: The reasons a parameter is not determined, in the estimates table's words.
_REASON_WORDS = {
    "at_bound": "at a bound",
    "near_bound": "within 1σ of a bound",
    "bound_mass": "posterior piles at a bound",
    "prior_width": "set by the prior",
    "structural": "moved by the model structure",
    "weak_direction": "weak direction",
    "misfit_offset": "moved by a sensor offset",
    "no_interval": "no interval",
    "not_white": "innovations not white",
    "conditional_on_bound": "conditional on a parameter at a bound",
}


def _estimates_table(result: dict) -> tuple[list[str], list[list[str]]]:
    """The estimates; after MCMC the best fit's Laplace value, σ and interval beside them."""
    params = result["parameters"]
    laplace = any(p.get("source") == "posterior" for p in params.values())
    header = ["parameter", "estimate", "± 1σ", "90 % interval"]
    if laplace:
        header += ["best fit ± 1σ (Laplace)", "Laplace 90 % interval"]
    header += ["unit", "initial", "notes"]
    rows = []
    for name, p in params.items():
        notes = []
        if p.get("fixed"):
            notes.append("fixed")
        posterior = p.get("source") == "posterior"
        if p.get("at_bound"):
            notes.append("best fit at a bound" if posterior else "at a bound")
        reason = p.get("stderr_reason")
        if reason and reason != "at a bound" and not posterior:
            notes.append(str(reason))
        if p.get("determined") is False:
            codes = [str(_REASON_WORDS.get(c, c)) for c in p.get("reasons") or []]
            notes.append("NOT DETERMINED" + (f" ({', '.join(codes)})" if codes else ""))
        avg = p.get("averaged")
        if avg:
            notes.append(
                f"model-averaged (stacking) {_fmt(avg['median'])} {_interval(avg['ci90'])}"
            )
        row = [
            name,
            _fmt(p.get("value")),
            "—" if p.get("fixed") else _fmt(p.get("stderr"), 2),
            _interval(p.get("ci90")),
        ]
        if laplace:
            row += _laplace_cells(p)
        rows.append(row + [p.get("unit") or "", _fmt(p.get("initial")), "; ".join(notes)])
    return header, rows


def _interval(ci) -> str:
    return "—" if not ci else f"[{_fmt(ci[0])}, {_fmt(ci[1])}]"


def _laplace_cells(p: dict) -> list[str]:
    """Best fit ± Laplace σ, and the Laplace 90 % interval (``—`` where there is none)."""
    if p.get("fixed") or p.get("best_fit") is None:
        return ["—", "—"]
    se = p.get("best_fit_stderr")
    value = _fmt(p["best_fit"]) + (f" ± {_fmt(se, 2)}" if se is not None else "")
    if se is None and p.get("stderr_reason"):
        value += f" ({p['stderr_reason']})"
    return [value, _interval(p.get("best_fit_ci90"))]


#: Correlations stronger than this (in absolute value) are shown in bold.
STRONG_CORRELATION = 0.8


def _correlation_table(result: dict):
    """The correlation matrix of the free parameters (posterior, else Laplace), or ``None``.

    Returns ``(words, header, rows, strong)``; ``strong`` marks |r| > 0.8 off the diagonal.
    """
    cov = result.get("covariance") or {}
    block = cov.get("posterior") or cov.get("best_fit")
    if not block or not block.get("correlation") or len(block["parameters"]) < 2:
        return None
    names, corr = block["parameters"], block["correlation"]
    rows, strong = [], set()
    for i, (name, row) in enumerate(zip(names, corr, strict=True)):
        cells = [name]
        for j, r in enumerate(row):
            cells.append("—" if r is None else ("1" if i == j else f"{r:+.2f}"))
            if r is not None and i != j and abs(r) > STRONG_CORRELATION:
                strong.add((i, j + 1))
        rows.append(cells)
    source = (
        "the posterior draws"
        if block.get("method") == "samples"
        else "the Laplace covariance at the best fit"
    )
    words = (
        f"Correlation between the free parameters, from {source}. |r| > "
        f"{STRONG_CORRELATION:g} is in bold: the data constrain a combination of those "
        "parameters better than each alone."
    )
    return words, ["", *names], rows, strong


def _rmse_words(fit: dict) -> str:
    """Each sensor's RMSE with its unit (``fit.rmse`` is ``{sensor: value}``)."""
    rmse, unit = fit.get("rmse"), fit.get("rmse_unit", "")
    if not isinstance(rmse, dict):  # a result from before schema_version 1
        return f"{_fmt(rmse, 3)} {unit}".strip()
    units = unit if isinstance(unit, dict) else {}
    return ", ".join(
        f"{name} {_fmt(v, 3)} {units.get(name, '')}".strip() for name, v in rmse.items()
    )


def _summary_words(result: dict) -> list[str]:
    """The sentences of the report's summary: model and data, the fit, the sampling."""
    fit = result.get("fit", {})
    mcmc = result.get("mcmc")
    words = []
    misfit = adequacy_sentence(result)
    if misfit:
        words.append(misfit)
    words.append(
        f"Model: {result.get('model', {}).get('description', 'see the model section')}. "
        f"{fit.get('n_free', '?')} free parameter{'' if fit.get('n_free') == 1 else 's'} "
        f"fitted to {fit.get('n_data', '?')} "
        f"observations by {fit.get('method', '?')}"
        + (
            f" with the robust {fit['loss']} loss (f_scale {_fmt(fit.get('f_scale'), 3)})."
            if fit.get("loss") not in (None, "linear")
            else "."
        )
    )
    if fit.get("converged"):
        words.append(f"The best fit converged; residual RMSE {_rmse_words(fit)}.")
    else:
        words.append(
            "The best fit did NOT converge: treat every number below as unreliable "
            f"({fit.get('message', 'no message')})."
        )
    if mcmc:
        if mcmc.get("converged"):
            words.append(
                "The posterior sample passed every convergence check (chain ≥ 50 τ, "
                "R-hat ≤ 1.01, ESS ≥ 400): the intervals below are posterior 5–95 % quantiles."
            )
        else:
            words.append(
                "The posterior sample did NOT pass the convergence checks; its intervals are "
                "not trustworthy. " + str(mcmc.get("verdict", ""))
            )
    else:
        how = "Hessian" if result.get("mode") == "state_space" else "Gauss–Newton"
        words.append(
            f"No posterior sampling was run: uncertainties are the Laplace ({how}) "
            "approximation at the best fit, mapped through each parameter's bound transform."
        )
    noise = fit.get("noise")
    if noise:
        words.append(f"Likelihood: {noise}.")
    return words


def _diagnostics_items(fit: dict, mcmc: dict | None) -> list[str]:
    """The diagnostics bullets: the best fit, its χ² and criteria, the sampler and verdict."""
    items = [
        f"Best fit: {'converged' if fit.get('converged') else 'not converged'} — "
        f"{fit.get('message', '')}",
        f"χ² = {_fmt(fit.get('chi2'))}, AIC = {_fmt(fit.get('aic'))}, BIC = {_fmt(fit.get('bic'))}",
    ]
    if mcmc and mcmc.get("sampler") == "nuts":
        items.append(
            f"Sampler: NUTS (blackjax) — {mcmc.get('chains', '?')} independent chains × "
            f"{mcmc.get('num_samples', '?')} draws after {mcmc.get('num_warmup', '?')} "
            f"window-adaptation steps (thinning {mcmc.get('thin', 1)}); mean acceptance "
            f"probability {_fmt(mcmc.get('acceptance'), 3)}, "
            f"{mcmc.get('divergences', '?')} divergent transitions."
        )
        items.append(f"Verdict: {mcmc.get('verdict', '')}")
    elif mcmc:
        items.append(
            f"Sampler: {mcmc.get('sampler')} — {mcmc.get('ensembles', '?')} independent "
            f"ensembles × {mcmc.get('walkers', '?')} walkers × {mcmc.get('steps', '?')} steps "
            f"(burn-in {mcmc.get('burn', '?')}, thinning {mcmc.get('thin', 1)}); "
            f"acceptance {_fmt(mcmc.get('acceptance'), 3)}."
        )
        items.append(f"Verdict: {mcmc.get('verdict', '')}")
    return items


def _chain_rows(mcmc: dict, walker_rhat: dict | None = None) -> list[list[str]]:
    """Per parameter: autocorrelation time, chain length in τ, ESS and R-hat (and, from
    ``posterior.nc``, ArviZ's walker-as-chain R-hat)."""
    rows = []
    for name in mcmc["tau"]:
        tau = mcmc["tau"].get(name)
        length = mcmc.get("length_in_tau", {}).get(name)
        rows.append(
            [
                name,
                _fmt(tau, 3),
                _fmt(length, 3),
                _fmt(mcmc.get("ess", {}).get(name), 4),
                _fmt(mcmc.get("rhat", {}).get(name), 4),
            ]
            + ([_fmt(walker_rhat.get(name), 4)] if walker_rhat is not None else [])
        )
    return rows


def posterior_file_summary(folder: str | Path, result: dict) -> dict | None:
    """What the report uses from ``folder/posterior.nc``: its groups and ArviZ's R-hat.

    ``None`` when there is no such file or it belongs to another run (its ``run_sha256``
    differs from ``result.json``'s). ``walker_rhat`` is ``az.rhat`` with every chain of the
    file (for emcee: every walker) as one chain, the number ``az.summary`` shows.
    """
    path = Path(folder) / "posterior.nc"
    if not path.is_file() or not result.get("mcmc"):
        return None
    from ..fit._diagnostics import _arviz, _quiet

    az = _arviz()
    try:
        idata: Any = _quiet(az.from_netcdf, str(path))  # groups are dynamic attributes
    except (OSError, ValueError) as e:
        raise ResultFolderError(f"{path}: not a readable NetCDF file ({e})") from None
    if idata.posterior.attrs.get("run_sha256") != result.get("run_sha256"):
        return None
    rhat: Any = _quiet(az.rhat, idata)
    return {
        "groups": list(idata.groups()),
        "walker_rhat": {str(k): float(rhat[k]) for k in rhat.data_vars},
        "chains": int(idata.posterior.sizes["chain"]),
    }


def _posterior_file_words(mcmc: dict, pf: dict) -> str:
    """What posterior.nc holds and why its default R-hat differs from the report's."""
    text = (
        "posterior.nc holds the posterior as ArviZ InferenceData (groups: "
        + ", ".join(pf["groups"])
        + "); open it with arviz.from_netcdf. "
    )
    if mcmc.get("sampler") == "emcee":
        text += (
            f"ArviZ takes each of its {pf['chains']} chains, i.e. every walker, as an "
            "independent chain (last column); the walkers of one ensemble move together, so "
            "the R-hat above takes each independent ensemble as one chain "
            "(invphys.fit.ensemble_rhat gives it from the file). "
        )
    return text + (
        "Its log_likelihood terms are conditional on the earlier observations: with "
        "autocorrelated errors PSIS-LOO and WAIC on them are not valid."
    )


def format_report(
    result: dict,
    figures: list[tuple[str, str]] | None = None,
    posterior_file: dict | None = None,
) -> Document:
    """Build the report document from a result dictionary.

    Parameters
    ----------
    result
        The content of ``result.json``.
    figures
        ``(relative_png_path, caption)`` pairs to include.
    posterior_file
        :func:`posterior_file_summary` of the folder's ``posterior.nc``, or ``None``.
    """
    title = result.get("title") or "invphys fit report"
    doc = Document(title)
    fit = result.get("fit", {})
    mcmc = result.get("mcmc")

    # -- summary in words ---------------------------------------------------------------
    doc.heading("Summary")
    doc.paragraph(" ".join(_summary_words(result)))

    # -- estimates ----------------------------------------------------------------------
    doc.heading("Estimates")
    header, rows = _estimates_table(result)
    doc.table(header, rows)
    src = "posterior median and 5–95 % quantiles" if mcmc else "best fit and Laplace interval"
    laplace = (
        "Laplace standard error (covariance from the SVD of the Jacobian, scaled by the "
        "residual variance χ²/(n − p))"
        if result.get("mode") != "state_space"
        else "Laplace standard error (the inverse Hessian of the full negative log-posterior "
        "of the Kalman filter, over every free parameter jointly, noise included)"
    )
    doc.paragraph(
        f"Estimate = {src}; ± 1σ = "
        + (
            f"posterior standard deviation. The Laplace columns are the best fit with its {laplace}."
            if mcmc
            else f"{laplace}."
        )
    )
    corr = _correlation_table(result)
    if corr is not None:
        doc.paragraph(corr[0])
        doc.table(corr[1], corr[2], strong=corr[3])

    # -- validation against an independent measurement -----------------------------------
    val = result.get("validation")
    if val:
        doc.heading("Validation against an independent measurement")
        doc.paragraph(val.get("statement", ""))
        if val.get("table"):
            doc.table(val["table"]["header"], val["table"]["rows"])

    # -- diagnostics --------------------------------------------------------------------
    doc.heading("Diagnostics")
    doc.bullets(_diagnostics_items(fit, mcmc))
    if mcmc and mcmc.get("tau"):
        walker_rhat = (posterior_file or {}).get("walker_rhat")
        header = ["parameter", "τ (steps)", "chain / τ", "ESS", "R-hat"]
        if walker_rhat is not None:
            header.append("R-hat, every chain of posterior.nc")
        doc.table(header, _chain_rows(mcmc, walker_rhat))
    if posterior_file:
        doc.paragraph(_posterior_file_words(mcmc or {}, posterior_file))
    for w in (mcmc or {}).get("warnings", []):
        doc.paragraph(f"Warning: {w}")
    if result.get("model_adequacy"):
        doc.heading("Model adequacy (whitened residuals)", 3)
        doc.table(["test", "p", "p (Holm)", "result"], adequacy_rows(result))

    # -- identifiability ----------------------------------------------------------------
    ident = result.get("identifiability") or {}
    doc.heading("What the data determine")
    if ident.get("summary"):
        doc.paragraph(str(ident["summary"]))
    doc.bullets([str(s) for s in ident.get("statements", [])])
    if (
        ident.get("condition_number") is not None
        and "condition number" not in str(ident.get("summary", "")).lower()
    ):
        doc.paragraph(
            f"Condition number of the (scaled) Fisher information: "
            f"{_fmt(ident['condition_number'], 3)}."
        )
    if ident.get("fusion"):
        doc.heading("Posterior width by sensor", 3)
        f = ident["fusion"]
        doc.table(f["header"], f["rows"])

    # -- model variants -----------------------------------------------------------------
    variants = result.get("variants")
    if variants:
        doc.heading("Model structure: the variants fitted")
        doc.paragraph(
            "The same data fitted with other model structures. The structure matters: compare "
            "the information criteria (lower is better; differences above ~10 are decisive) "
            "and how far the key parameter moves."
        )
        doc.table(variants["header"], variants["rows"])

    # -- figures ------------------------------------------------------------------------
    if figures:
        doc.heading("Figures")
        for path, caption in figures:
            doc.figure(path, caption)

    # -- warnings and inputs ------------------------------------------------------------
    if result.get("warnings"):
        doc.heading("Warnings")
        doc.bullets([str(w) for w in result["warnings"]])
    doc.heading("Provenance")
    doc.paragraph(
        f"invphys {result.get('invphys_version')}; run settings SHA-256 {result.get('run_sha256')}."
    )
    inputs = result.get("inputs") or []
    if inputs:
        doc.table(["input", "SHA-256"], [[i.get("path", ""), i.get("sha256", "")] for i in inputs])
    return doc


def render_report(folder: str | Path, result: dict | None = None) -> tuple[Path, Path]:
    """Write ``report.md`` and ``report.html`` into a result folder (atomically).

    The figures listed in ``result["figures"]`` must exist in the folder.

    Returns
    -------
    The paths of the Markdown and HTML reports.
    """
    from ..io._atomic import atomic_write_text

    folder = Path(folder)
    if result is None:
        result = load_result(folder)
    figures = []
    for fig in result.get("figures", []):
        if not (folder / fig["path"]).is_file():
            raise ResultFolderError(
                f"{folder}: figure {fig['path']} listed in result.json is missing; "
                "the folder is incomplete"
            )
        figures.append((fig["path"], fig["caption"]))
    doc = format_report(result, figures, posterior_file_summary(folder, result))
    md = atomic_write_text(folder / "report.md", doc.to_markdown())
    html = atomic_write_text(folder / "report.html", doc.to_html())
    return md, html
