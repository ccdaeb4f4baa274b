"""Convergence diagnostics for MCMC chains, with a verdict in words.

Every :func:`invphys.fit.sample` / :func:`invphys.fit.sample_nuts` result carries a
:class:`Diagnostics` computed here:

- acceptance fraction (per walker and mean);
- integrated autocorrelation time τ per parameter, from
  :func:`emcee.autocorr.integrated_time` (``quiet=True``; the autocorrelation function is
  averaged over all walkers, as emcee does);
- the kept chain's length in units of τ;
- effective sample size (ArviZ rank-normalised bulk and tail ESS, ``az.ess``) with **every
  walker as one chain** — the layout ``arviz.from_emcee`` uses;
- split, rank-normalised R-hat (``az.rhat``) with **every independent ensemble as one
  chain**: the draws of an ensemble are its walkers' positions taken step by step
  (step-major), so the split halves are the first and the second half of the run, and the
  between-chain term compares *independent* ensembles. Walkers of one ensemble are not
  independent of each other (each move uses the others' positions), so R-hat over walkers
  would overstate the evidence; for NUTS every chain is its own "ensemble";
- Monte-Carlo standard error of the mean (``az.mcse``) and posterior summaries (mean, sd,
  median, 5 % and 95 % quantiles).

The verdict: a chain shorter than :data:`MIN_TAU_MULTIPLE` (50) τ, an R-hat above
:data:`RHAT_MAX` (1.01) or a bulk ESS below :data:`ESS_MIN` (400) for any free parameter is
**not converged**, and the verdict says which parameter failed which test and what to do.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["ESS_MIN", "MIN_TAU_MULTIPLE", "RHAT_MAX", "Diagnostics", "diagnose"]

MIN_TAU_MULTIPLE = 50.0
"""A kept chain shorter than this many autocorrelation times is not converged."""
RHAT_MAX = 1.01
"""Split rank-normalised R-hat above this value is not converged."""
ESS_MIN = 400.0
"""Bulk effective sample size below this value is not converged."""


def _arviz():
    """Import ArviZ quietly (0.x warns about its coming refactor on import).

    ArviZ 0.x writes a once-a-day stamp file on its first import of the day (a temporary
    file, then a rename); two processes importing it at that moment race, and the loser's
    import fails with ``FileNotFoundError``. The import is then tried again (up to three
    times), after the partly imported ``arviz`` modules are removed from ``sys.modules``;
    by then the other process has written the stamp.
    """
    for attempt in range(3):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                import arviz as az
            return az
        except OSError:
            if attempt == 2:
                raise
            import sys
            import time

            for name in [m for m in sys.modules if m == "arviz" or m.startswith("arviz.")]:
                del sys.modules[name]
            time.sleep(0.1)
    raise AssertionError("unreachable")  # pragma: no cover


def _quiet(fn, *a, **k):
    """Call an ArviZ/emcee statistic with its numerical warnings silenced.

    Constant or very short chains make ArviZ divide by zero; the NaN it returns is
    handled (and reported) by :func:`diagnose`.
    """
    # emcee (quiet=True) and ArviZ (shape checks) log to the terminal; nothing in fit prints
    logs = [logging.getLogger("emcee.autocorr"), logging.getLogger("arviz")]
    az_log = getattr(_arviz(), "_log", None)  # ArviZ 0.x logs through its own Logger object
    if isinstance(az_log, logging.Logger):
        logs.append(az_log)
    levels = [log.level for log in logs]
    for log in logs:
        log.setLevel(logging.CRITICAL)
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            return fn(*a, **k)
    finally:
        for log, level in zip(logs, levels, strict=True):
            log.setLevel(level)


@dataclasses.dataclass(frozen=True)
class Diagnostics:
    """Convergence diagnostics of one MCMC run (all per-parameter values are dicts).

    Attributes
    ----------
    acceptance_fraction
        Per walker (emcee) or per chain (NUTS: mean acceptance probability). [1]
    acceptance
        Mean of ``acceptance_fraction``. [1]
    tau
        Integrated autocorrelation time per free parameter. [steps]
    n_tau
        Kept chain length divided by τ. [1]
    ess_bulk, ess_tail
        ArviZ bulk and tail effective sample sizes (walkers as chains). [samples]
    rhat
        Split rank-normalised R-hat, independent ensembles (or NUTS chains) as chains. [1]
    mcse_mean
        Monte-Carlo standard error of the posterior mean. [parameter unit]
    summary
        ``{name: {"mean", "sd", "median", "q05", "q95"}}``. [parameter unit]
    n_steps, n_chains, n_groups
        Kept steps (draws per walker), walkers (or chains) in all, independent groups.
    converged
        ``True`` only when every free parameter passes all three tests.
    verdict
        The verdict in words, with what to do when not converged.
    problems
        One sentence per failed test.
    """

    acceptance_fraction: np.ndarray
    acceptance: float
    tau: dict[str, float]
    n_tau: dict[str, float]
    ess_bulk: dict[str, float]
    ess_tail: dict[str, float]
    rhat: dict[str, float]
    mcse_mean: dict[str, float]
    summary: dict[str, dict[str, float]]
    n_steps: int
    n_chains: int
    n_groups: int
    converged: bool
    verdict: str
    problems: tuple[str, ...]

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python (JSON-ready) form."""
        d = dataclasses.asdict(self)
        d["acceptance_fraction"] = [float(x) for x in self.acceptance_fraction]
        d["problems"] = list(self.problems)
        return d


def _fmt(x: float) -> str:
    return "nan" if not math.isfinite(x) else f"{x:.3g}"


def diagnose(
    samples: np.ndarray,
    names: Sequence[str],
    *,
    groups: int,
    acceptance_fraction: np.ndarray | None = None,
    sampler: str = "emcee",
) -> Diagnostics:
    """Diagnose a kept (post burn-in, thinned) chain and give a verdict in words.

    Parameters
    ----------
    samples
        Array ``(n_steps, n_chains, n_params)`` in the parameters' own (constrained)
        units; for emcee ``n_chains`` is all walkers of all ensembles, ensemble ``e``
        holding walkers ``e*W … (e+1)*W − 1``; for NUTS it is the chains.
    names
        Free-parameter names, one per last-axis entry.
    groups
        Number of independent ensembles (emcee) or chains (NUTS); ``n_chains`` must be a
        multiple of it.
    acceptance_fraction
        Per walker or chain. [1]
    sampler
        ``"emcee"`` or ``"nuts"`` (only changes the advice in the verdict).

    Returns
    -------
    The :class:`Diagnostics`.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> d = diagnose(rng.normal(size=(3000, 8, 1)), ["x"], groups=4)
    >>> d.converged, round(d.summary["x"]["mean"], 1)
    (True, 0.0)
    """
    from emcee.autocorr import integrated_time

    az = _arviz()
    x = np.asarray(samples, dtype=float)
    if x.ndim != 3 or x.shape[2] != len(names):
        raise ValueError(
            f"samples must have shape (n_steps, n_chains, {len(names)}); got {x.shape}"
        )
    n_steps, n_chains, _ = x.shape
    if groups < 1 or n_chains % groups:
        raise ValueError(f"n_chains={n_chains} is not a multiple of groups={groups}")
    per_group = n_chains // groups

    tau_arr = np.atleast_1d(_quiet(integrated_time, x, quiet=True)) if n_steps > 1 else None
    tau, n_tau, ess_b, ess_t, rhat, mcse, summary = {}, {}, {}, {}, {}, {}, {}
    for i, name in enumerate(names):
        xi = x[:, :, i]
        t = float(tau_arr[i]) if tau_arr is not None else math.nan
        tau[name] = t
        n_tau[name] = n_steps / t if t > 0 and math.isfinite(t) else math.nan
        by_walker = np.ascontiguousarray(xi.T)  # (chain=walker, draw=step)
        ess_b[name] = float(_quiet(az.ess, by_walker, method="bulk"))
        ess_t[name] = float(_quiet(az.ess, by_walker, method="tail"))
        mcse[name] = float(_quiet(az.mcse, by_walker, method="mean"))
        # (chain=ensemble, draw=step-major walker positions): step t of walker w -> t*W + w
        by_group = xi.reshape(n_steps, groups, per_group).transpose(1, 0, 2).reshape(groups, -1)
        rhat[name] = float(_quiet(az.rhat, by_group)) if groups > 1 else math.nan
        flat = xi.ravel()
        q05, q50, q95 = np.quantile(flat, [0.05, 0.5, 0.95])
        summary[name] = {
            "mean": float(flat.mean()),
            "sd": float(flat.std(ddof=1)) if flat.size > 1 else math.nan,
            "median": float(q50),
            "q05": float(q05),
            "q95": float(q95),
        }

    problems: list[str] = []
    short = [n for n in names if not n_tau[n] >= MIN_TAU_MULTIPLE]
    if short:
        worst = max(short, key=lambda n: tau[n] if math.isfinite(tau[n]) else math.inf)
        need = MIN_TAU_MULTIPLE * tau[worst]
        problems.append(
            "the kept chain is only "
            + ", ".join(
                f"{_fmt(n_tau[n])} τ long for {n!r} (τ = {_fmt(tau[n])} steps)" for n in short
            )
            + f"; it needs at least {MIN_TAU_MULTIPLE:g} τ"
            + (f" (≥ {math.ceil(need)} kept steps)" if math.isfinite(need) else "")
        )
    if groups < 2:
        problems.append("R-hat needs at least 2 independent ensembles or chains; got 1")
    else:
        bad_r = [n for n in names if not rhat[n] <= RHAT_MAX]
        if bad_r:
            problems.append(
                "the independent "
                + ("ensembles" if sampler == "emcee" else "chains")
                + " disagree: R-hat "
                + ", ".join(f"{_fmt(rhat[n])} for {n!r}" for n in bad_r)
                + f" (must be ≤ {RHAT_MAX:g})"
            )
    bad_e = [n for n in names if not ess_b[n] >= ESS_MIN]
    if bad_e:
        problems.append(
            "too few effective samples: bulk ESS "
            + ", ".join(f"{_fmt(ess_b[n])} for {n!r}" for n in bad_e)
            + f" (needs ≥ {ESS_MIN:g})"
        )
    acc = np.asarray(acceptance_fraction if acceptance_fraction is not None else [math.nan])
    acceptance = float(np.mean(acc))
    converged = not problems
    if converged:
        verdict = (
            f"converged: {n_steps} kept steps are ≥ {min(n_tau.values()):.0f} τ for every "
            f"parameter, R-hat ≤ {max(rhat.values()):.3f}, bulk ESS ≥ "
            f"{min(ess_b.values()):.0f} (thresholds: {MIN_TAU_MULTIPLE:g} τ, R-hat "
            f"{RHAT_MAX:g}, ESS {ESS_MIN:g})"
        )
    else:
        advice = (
            "Run longer (more steps, or more walkers for ESS); if R-hat stays high the "
            "posterior may have several modes or a ridge: start from a least-squares fit, "
            "re-parameterise (e.g. fit a product or a log), or fix a parameter the data "
            "cannot determine."
        )
        if sampler == "nuts":
            advice = (
                "Run longer (more num_samples / num_warmup); if R-hat stays high the "
                "posterior may have several modes or a ridge: re-parameterise or fix a "
                "parameter the data cannot determine."
            )
        verdict = "not converged: " + "; ".join(problems) + ". " + advice
    return Diagnostics(
        acceptance_fraction=acc,
        acceptance=acceptance,
        tau=tau,
        n_tau=n_tau,
        ess_bulk=ess_b,
        ess_tail=ess_t,
        rhat=rhat,
        mcse_mean=mcse,
        summary=summary,
        n_steps=int(n_steps),
        n_chains=int(n_chains),
        n_groups=int(groups),
        converged=converged,
        verdict=verdict,
        problems=tuple(problems),
    )
