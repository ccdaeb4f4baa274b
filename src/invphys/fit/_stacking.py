"""Model weights by stacking of blocked cross-validation predictive densities.

Stacking [1]_ chooses the weights ``w`` on the simplex that maximise the held-out score of
the mixture of the models' predictive distributions,
:math:`\\max_w \\sum_k a_k \\log \\sum_m w_m p_{km}`, with :math:`p_{km}` the joint predictive
density of held-out block ``k`` under model ``m`` (``a_k = 1``). Leave-one-out by Pareto-
smoothed importance sampling is not valid for autocorrelated errors, so the blocks are
contiguous (:func:`cv_blocks`): each at least three correlation times and two hours long,
with one correlation time either side dropped from the training data as well, so that the
held-out errors are nearly independent of the training errors. Each model is refitted by
MAP on each fold (:func:`blocked_log_densities`) and the block scored by its joint density
under the model's own noise model (white or AR(1), with the σ and ρ of the training fit).

The weights' uncertainty is a Bayesian bootstrap over blocks [2]_: Dirichlet(1, …, 1)
block weights ``a`` and the stacking weights recomputed for each draw
(:func:`bootstrap_weights`).

The optimiser (:func:`stacking_weights`) is the EM fixed point of mixture weights,
:math:`w_m \\leftarrow \\sum_k a_k r_{km} / \\sum_k a_k` with responsibilities
:math:`r_{km} = w_m p_{km} / \\sum_j w_j p_{kj}`: the objective is concave in ``w`` and each
step increases it.

Nothing here reads, writes or prints.

References
----------
.. [1] Y. Yao, A. Vehtari, D. Simpson and A. Gelman, "Using stacking to average Bayesian
   predictive distributions," *Bayesian Analysis* 13(3), 917–1007, 2018.
.. [2] D. B. Rubin, "The Bayesian bootstrap," *Ann. Statist.* 9(1), 130–134, 1981.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np

__all__ = [
    "Stacking",
    "blocked_log_densities",
    "bootstrap_weights",
    "cv_blocks",
    "mixture_interval",
    "stack",
    "stacking_objective",
    "stacking_weights",
]

MIN_BLOCK_SECONDS = 7200.0
"""Shortest held-out block. [s]"""
MIN_BLOCK_TAUS = 3.0
"""Shortest held-out block in correlation times."""


def stacking_objective(lpd, w, block_weights=None) -> float:
    """``Σ_k a_k log Σ_m w_m exp(lpd[k, m])`` (``a`` normalised to sum 1)."""
    lpd = np.asarray(lpd, dtype=float)
    a = _block_weights(lpd.shape[0], block_weights)
    shift = lpd.max(axis=1)
    mix = np.exp(lpd - shift[:, None]) @ np.asarray(w, dtype=float)
    return float(a @ (np.log(np.maximum(mix, 1e-300)) + shift))


def _block_weights(k: int, a) -> np.ndarray:
    a = np.ones(k) if a is None else np.asarray(a, dtype=float)
    return a / a.sum()


def stacking_weights(lpd, block_weights=None, *, tol: float = 1e-12, max_iter: int = 100_000):
    """The stacking weights of held-out log densities (module docstring).

    Parameters
    ----------
    lpd
        ``(K, M)`` log predictive density of each held-out block under each model.
    block_weights
        ``(K,)`` weights of the blocks (the Bayesian bootstrap's); default all 1.
    tol
        Stop when no weight changes by more than this in a step.
    max_iter
        EM steps at most.

    Returns
    -------
    ``(M,)`` weights, non-negative, summing to 1.

    Examples
    --------
    >>> import numpy as np
    >>> stacking_weights(np.log([[0.9, 0.1], [0.8, 0.2]])).round(6).tolist()
    [1.0, 0.0]
    """
    lpd = np.asarray(lpd, dtype=float)
    if lpd.ndim != 2 or lpd.shape[1] < 1 or lpd.shape[0] < 1:
        raise ValueError(f"stacking_weights: lpd must be (blocks, models); got {lpd.shape}")
    a = _block_weights(lpd.shape[0], block_weights)
    p = np.exp(lpd - lpd.max(axis=1, keepdims=True))
    w = np.full(lpd.shape[1], 1.0 / lpd.shape[1])
    for _ in range(max_iter):
        r = p * w[None, :]
        r /= r.sum(axis=1, keepdims=True)
        new = a @ r
        if np.max(np.abs(new - w)) < tol:
            w = new
            break
        w = new
    return w / w.sum()


def bootstrap_weights(lpd, n_draws: int = 1000, seed: int = 0) -> np.ndarray:
    """Stacking weights under ``n_draws`` Bayesian-bootstrap draws of the block weights.

    Returns
    -------
    ``(n_draws, M)``.
    """
    lpd = np.asarray(lpd, dtype=float)
    rng = np.random.default_rng(seed)
    a = rng.dirichlet(np.ones(lpd.shape[0]), size=n_draws)
    return np.stack([stacking_weights(lpd, ak, tol=1e-9) for ak in a])


def cv_blocks(
    n: int,
    dt: float,
    tau: float,
    *,
    min_seconds: float = MIN_BLOCK_SECONDS,
    min_taus: float = MIN_BLOCK_TAUS,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Contiguous held-out blocks and their training masks (module docstring).

    Parameters
    ----------
    n, dt
        Steps of the series and the step. [s]
    tau
        The errors' correlation time (``−Δt/ln ρ``). [s]

    Returns
    -------
    ``[(held_out, train)]``: boolean masks of length ``n``; each block is
    ``max(min_taus · τ, min_seconds)`` long (the last one takes the remainder), and
    ``train`` drops the block and ``⌈τ/Δt⌉`` steps either side. Empty when fewer than two
    blocks fit.

    Examples
    --------
    >>> blocks = cv_blocks(144, 600.0, 1800.0)  # 2-h blocks (> 3 τ), 3 steps dropped each side
    >>> len(blocks), [(int(h.sum()), int(t.sum())) for h, t in blocks[:2]]
    (12, [(12, 129), (12, 126)])
    """
    tau = 0.0 if not math.isfinite(tau) else max(tau, 0.0)
    length = max(1, math.ceil(max(min_taus * tau, min_seconds) / dt - 1e-9))
    gap = math.ceil(tau / dt - 1e-9)
    k = n // length
    if k < 2:
        return []
    out = []
    for i in range(k):
        lo, hi = i * length, (n if i == k - 1 else (i + 1) * length)
        held = np.zeros(n, bool)
        held[lo:hi] = True
        train = np.ones(n, bool)
        train[max(0, lo - gap) : min(n, hi + gap)] = False
        out.append((held, train))
    return out


def _inside(p, v) -> bool:
    return (p.lower is None or v > p.lower) and (p.upper is None or v < p.upper)


def _masked(problem, keep: np.ndarray, start: Mapping[str, float] | None = None):
    """``problem`` with every observation's mask and'ed with ``keep``, its free parameters
    starting from ``start`` where given and strictly inside their bounds."""
    from ._problem import Problem

    params = dict(problem.physical_params)
    for k, v in (start or {}).items():
        p = params.get(k)
        if p is not None and not p.fixed and math.isfinite(float(v)) and _inside(p, float(v)):
            params[k] = dataclasses.replace(p, value=float(v))
    obs = [dataclasses.replace(o, mask=np.asarray(o.mask) & keep) for o in problem.observations]
    return Problem(
        problem.predict,
        params,
        obs,
        noise_priors=problem._noise_priors or None,
        scene=problem.scene,
    )


def blocked_log_densities(
    problems, blocks, fit_kw: Mapping | None = None, starts: Mapping | None = None
) -> np.ndarray:
    """``(K, M)`` joint held-out log density of each block under each model, each model
    refitted by MAP (:func:`~invphys.fit.fit_problem`; one round for AR(1) errors, none for
    white) on the block's training data and scored by its exact Gaussian likelihood on the
    block with the training fit's σ and ρ.

    Parameters
    ----------
    problems
        Label → :class:`~invphys.fit.Problem`, the same observations (grid and sensors).
    blocks
        :func:`cv_blocks`.
    fit_kw
        Keyword arguments of :func:`~invphys.fit.fit_problem`.
    starts
        Label → the model's full-data best fit: each fold's fit starts there (the fold's
        optimum is near it; fewer solver steps). Default: the problems' own starts.
    """
    import jax.numpy as jnp

    from ._problem import fit_problem

    fit_kw = dict(fit_kw or {})
    out = np.empty((len(blocks), len(problems)))
    starts = starts or {}
    for m, (label, prob) in enumerate(problems.items()):
        white = all(o.noise == "white" for o in prob.observations)
        for k, (held, train) in enumerate(blocks):
            fold = _masked(prob, train, starts.get(label))
            pf = fit_problem(fold, rounds=0 if white else 1, **fit_kw)
            values = {n: jnp.asarray(v) for n, v in pf.values.items()}
            out[k, m] = float(_masked(prob, held).log_likelihood(values))
    return out


def mixture_interval(means, sds, weights, level: float = 0.9) -> tuple[float, float, float]:
    """Median and central ``level`` interval of a mixture of normals. [the unit]"""
    from scipy import optimize, stats

    mu, sd, w = (np.asarray(x, dtype=float) for x in (means, sds, weights))
    keep = (w > 0) & np.isfinite(mu) & np.isfinite(sd) & (sd > 0)
    mu, sd, w = mu[keep], sd[keep], w[keep] / w[keep].sum()

    def q(p) -> float:
        lo, hi = float(np.min(mu - 10 * sd)), float(np.max(mu + 10 * sd))
        x = optimize.brentq(lambda x: float(w @ stats.norm.cdf(x, mu, sd)) - p, lo, hi)
        return float(x)  # pyright: ignore[reportArgumentType]

    tail = (1.0 - level) / 2
    return q(0.5), q(tail), q(1.0 - tail)


@dataclasses.dataclass(frozen=True)
class Stacking:
    """Stacking weights of model structures and their Bayesian-bootstrap spread.

    Attributes
    ----------
    labels
        The models, in order.
    weights
        The stacking weights.
    weights_ci90
        Each weight's 5–95 % range over the bootstrap draws.
    log_densities
        The ``(K, M)`` held-out log densities.
    block_hours
        Each held-out block's length. [h]
    """

    labels: tuple[str, ...]
    weights: np.ndarray
    weights_ci90: np.ndarray
    log_densities: np.ndarray
    block_hours: tuple[float, ...]


def stack(
    problems,
    dt: float,
    tau: float,
    fit_kw=None,
    *,
    n_draws: int = 1000,
    seed: int = 0,
    starts: Mapping | None = None,
):
    """Blocked cross-validation stacking of ``problems`` (module docstring); ``None`` when
    the series holds fewer than two blocks. ``starts``: :func:`blocked_log_densities`."""
    n = next(iter(problems.values())).observations[0].values.size
    blocks = cv_blocks(n, dt, tau)
    if not blocks:
        return None
    lpd = blocked_log_densities(problems, blocks, fit_kw, starts)
    draws = bootstrap_weights(lpd, n_draws, seed)
    return Stacking(
        labels=tuple(problems),
        weights=stacking_weights(lpd),
        weights_ci90=np.quantile(draws, [0.05, 0.95], axis=0).T,
        log_densities=lpd,
        block_hours=tuple(float(h.sum()) * dt / 3600.0 for h, _ in blocks),
    )
