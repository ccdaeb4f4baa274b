"""Conversion of sampling results to ArviZ ``InferenceData`` (the one place its API lives).

On Python 3.11 the resolver gives ArviZ 0.x, whose ``InferenceData`` this module builds;
ArviZ 1.x replaced it with ``xarray.DataTree``. Keeping the conversion behind
:func:`to_inference_data` means only this module changes when invphys moves on.

Two things differ from what ArviZ assumes by default (docs/outputs.md says the same):

- **R-hat.** ``az.rhat`` / ``az.summary`` treat every chain of the ``posterior`` group as
  an independent chain. For emcee every *walker* is a chain there, but the walkers of one
  ensemble move using each other's positions, so they are not independent and a
  walker-as-chain R-hat is closer to 1 than the evidence warrants. The report's R-hat takes
  every independent *ensemble* as one chain (its walkers' positions step by step); the
  ``ensemble`` coordinate of the ``chain`` dimension records the grouping and
  :func:`ensemble_rhat` computes that R-hat from the ``InferenceData`` alone.
- **log_likelihood.** Each observation's term is its log-density *given the earlier
  observations* (AR(1) errors: ``log p(e_t | e_{t-1})``), so the terms sum to the model's
  log-likelihood and ArviZ's tools accept them. With autocorrelated errors the observations
  are not exchangeable: PSIS-LOO (``az.loo``) and WAIC on these terms do not estimate
  out-of-sample accuracy; leave out blocks of time instead.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from ._diagnostics import _arviz, _quiet
from ._predictive import ar1_noise

__all__ = ["ensemble_rhat", "to_inference_data"]


def _kept(result) -> tuple[np.ndarray, np.ndarray, int, int]:
    """The kept chain ``(draws, chains, n_free)``, its log-density, burn and thin."""
    burn = int(result.settings.get("burn", 0))
    thin = int(result.settings.get("thin", 1))
    return np.asarray(result.chain)[burn::thin], np.asarray(result.log_prob)[burn::thin], burn, thin


def _ensembles(result, n_chains: int) -> np.ndarray:
    """The independent ensemble of every chain: emcee walker ``e·W + w`` → ``e``."""
    walkers = result.settings.get("walkers") if result.sampler == "emcee" else None
    if not walkers:
        return np.arange(n_chains)
    return np.arange(n_chains) // int(walkers)


def _accepted(result, burn: int, thin: int) -> np.ndarray:
    """Whether each kept emcee step moved its walker (1.0, 0.0; NaN for the very first)."""
    chain = np.asarray(result.chain)
    moved = np.full(chain.shape[:2], np.nan)
    moved[1:] = np.any(chain[1:] != chain[:-1], axis=2)
    return np.ascontiguousarray(moved[burn::thin].T)


def _attr(v: Any) -> Any:
    """An attribute NetCDF can store: numbers and strings as they are, the rest as JSON."""
    if isinstance(v, bool):
        return int(v)
    if isinstance(v, (int, float, str)):
        return v
    return json.dumps(v, default=str)


def _pointwise(problem, result, kept: np.ndarray, pointwise_draws: int, seed: int):
    """log_likelihood, posterior_predictive and observed_data on a thinned set of draws.

    Returns the three dicts, their dims and coords, and the kept-draw indices used.
    """
    n_draw, n_chain, _ = kept.shape
    stride = max(1, math.ceil(n_draw * n_chain / max(int(pointwise_draws), 1)))
    sel = np.arange(0, n_draw, stride)
    pts = kept[sel]  # (draws, chains, n_free)
    flat = pts.reshape(-1, pts.shape[-1])
    fixed = {k: jnp.asarray(v) for k, v in result.values.items() if k not in result.free}
    draws = {n: jnp.asarray(flat[:, i]) for i, n in enumerate(result.free)}

    one_step = getattr(problem, "one_step_predictive", None)  # a state-space problem

    def one(d):
        v = {**fixed, **d}
        if one_step is not None:
            return one_step(v)
        return problem.pointwise_log_likelihood(v), problem.predict(v), {}

    ll, pred, pred_sd = jax.jit(jax.vmap(one))(draws)
    rng = np.random.default_rng(seed)
    log_lik, ppc, obs = {}, {}, {}
    for o in problem.observations:
        m = np.asarray(o.mask)
        shape = (len(sel), n_chain, int(m.sum()))

        def grouped(a, shape=shape):
            return np.ascontiguousarray(np.asarray(a).reshape(shape).transpose(1, 0, 2))

        log_lik[o.name] = grouped(np.asarray(ll[o.name])[:, m])
        mu = np.asarray(pred[o.name])
        n = len(flat)
        sig = np.asarray(
            draws.get(f"sigma_{o.name}", jnp.full(n, fixed.get(f"sigma_{o.name}", 0.0)))
        )
        rho = np.asarray(draws.get(f"rho_{o.name}", jnp.zeros(n)))
        if o.name in pred_sd:  # one-step predictive: mean h(m_k|k-1), sd sqrt(S_k,jj)
            noise = np.asarray(pred_sd[o.name]) * rng.standard_normal(mu.shape)
        else:
            noise = ar1_noise(mu.shape, sig, rho, rng)
        ppc[o.name] = grouped((mu + noise)[:, m])
        obs[o.name] = np.asarray(o.values)[m]
    return log_lik, ppc, obs, sel


def to_inference_data(
    result,
    problem=None,
    *,
    time: Sequence[Any] | np.ndarray | None = None,
    pointwise_draws: int = 2000,
    seed: int = 1,
    attrs: Mapping[str, Any] | None = None,
):
    """Convert a :class:`~invphys.fit.SampleResult` to an ``arviz.InferenceData``.

    Parameters
    ----------
    result
        The result of :func:`~invphys.fit.sample` or :func:`~invphys.fit.sample_nuts`.
    problem
        The :class:`~invphys.fit.Problem` that was sampled. With it the ``log_likelihood``,
        ``posterior_predictive`` and ``observed_data`` groups are added; without it only
        ``posterior`` and ``sample_stats``.
    time
        Coordinate values of the problem's steps, length ``n`` (e.g. ``numpy.datetime64``
        in UTC); default: the step index.
    pointwise_draws
        At most this many draws (all chains together) enter ``log_likelihood`` and
        ``posterior_predictive``: every ``k``-th kept draw of every chain, ``k`` the
        smallest stride that meets it; their ``draw`` coordinate names the posterior draws
        used.
    seed
        Seeds the noise of the posterior-predictive draws.
    attrs
        Extra attributes for every group (the run's settings and SHA-256s; values that are
        not numbers or strings are stored as JSON text).

    Returns
    -------
    arviz.InferenceData
        The groups listed in Notes, with the sampler, its settings, the verdict, the units,
        the ensemble structure (``walkers``, ``ensembles``, ``rhat_chains``) and ``attrs``
        as attributes. Write it with ``idata.to_netcdf(path)``; read it back with
        ``arviz.from_netcdf(path)``.

    Notes
    -----
    The groups:

    - ``posterior``: one variable per free parameter, dims ``(chain, draw)``, in the
    parameter's unit (``units`` attribute); the kept steps after burn-in and thinning;
    for emcee every walker is one chain, walker ``e * walkers + w`` belonging to ensemble
    ``e`` — the ``ensemble`` coordinate on ``chain`` (see :func:`ensemble_rhat`).
    - ``sample_stats``: ``lp``, the log target density in the unconstrained space, and for
    emcee ``accepted`` (1 when the step moved the walker, 0 when the proposal was
    rejected).
    - with ``problem``: ``log_likelihood``, one variable per sensor, dims
    ``(chain, draw, time_<sensor>)`` over the sensor's valid observations, each
    observation's log-density given the earlier ones (they sum to the model's
    log-likelihood; module docstring on why PSIS-LOO is not valid for them);
    ``posterior_predictive`` (model + AR(1) or white noise, the sensor's unit; for a
    :class:`~invphys.fit.StateSpaceProblem` the one-step predictive of the Kalman filter,
    h(m_k|k−1) + √S_k,jj × N(0, 1), and the log-likelihood terms its prediction-error
    decomposition, :meth:`~invphys.fit.StateSpaceProblem.one_step_predictive`) and
    ``observed_data`` on the same time axis.

    Examples
    --------
    >>> import jax.numpy as jnp
    >>> from invphys.fit import Param
    >>> from invphys.fit._sample import sample
    >>> post = sample(lambda v: -0.5 * v["x"] ** 2, {"x": 0.1},
    ...               params={"x": Param(0.1)}, walkers=4, steps=200, progress=False)
    >>> idata = to_inference_data(post)
    >>> dict(idata.posterior.sizes)
    {'chain': 16, 'draw': 150}
    >>> idata.posterior.ensemble.values[:6].tolist()
    [0, 0, 0, 0, 1, 1]
    """
    az = _arviz()
    kept, lp_kept, burn, thin = _kept(result)
    n_draw, n_chain, _ = kept.shape
    posterior = {n: np.ascontiguousarray(kept[:, :, i].T) for i, n in enumerate(result.free)}
    stats = {"lp": np.ascontiguousarray(lp_kept.T)}
    if result.sampler == "emcee":
        stats["accepted"] = _accepted(result, burn, thin)
    units = {n: (result.params[n].unit or "") for n in result.free}
    groups: dict[str, Any] = {}
    coords: dict[str, Any] = {"chain": np.arange(n_chain)}
    dims: dict[str, list[str]] = {}
    if problem is not None:
        log_lik, ppc, obs, sel = _pointwise(problem, result, kept, pointwise_draws, seed)
        steps = np.arange(len(problem.observations[0].values)) if time is None else time
        steps = np.asarray(steps)
        for o in problem.observations:
            coords[f"time_{o.name}"] = steps[np.asarray(o.mask)]
            dims[o.name] = [f"time_{o.name}"]
        groups = {"log_likelihood": log_lik, "posterior_predictive": ppc, "observed_data": obs}
    ensembles = _ensembles(result, n_chain)
    meta = {
        "created_by": "invphys.fit.to_inference_data",
        "sampler": result.sampler,
        "settings": result.settings,
        "units": units,
        "converged": bool(result.converged),
        "verdict": result.verdict,
        "warnings": list(result.warnings),
        "walkers": int(result.settings.get("walkers") or 1),
        "ensembles": int(ensembles.max() + 1),
        "rhat_chains": "ensemble" if result.sampler == "emcee" else "chain",
        "acceptance_fraction": [float(a) for a in result.diagnostics.acceptance_fraction],
        **dict(attrs or {}),
    }
    idata: Any = _quiet(  # ArviZ's groups are dynamic attributes
        az.from_dict,
        posterior=posterior,
        sample_stats=stats,
        coords=coords,
        dims=dims,
        attrs={k: _attr(v) for k, v in meta.items()},  # the file's own (top-level) attributes
        **groups,
    )
    idata.posterior = idata.posterior.assign_coords(ensemble=("chain", ensembles))
    for name in idata.groups():  # and every group's, which from_dict's attrs do not reach
        idata[name].attrs.update({k: _attr(v) for k, v in meta.items()})
    for n in result.free:
        if units[n]:
            idata.posterior[n].attrs["units"] = units[n]
    if problem is not None:
        for name in ("log_likelihood", "posterior_predictive"):
            setattr(idata, name, idata[name].assign_coords(draw=sel))  # the draws used
        for o in problem.observations:
            for name in ("posterior_predictive", "observed_data"):
                if o.unit:
                    idata[name][o.name].attrs["units"] = o.unit
    return idata


def ensemble_rhat(idata, var_names: Sequence[str] | None = None) -> dict[str, float]:
    """Split rank-normalised R-hat with every independent ensemble as one chain.

    The R-hat of the report (``result.json``'s ``mcmc.rhat``), from the ``posterior`` group
    of :func:`to_inference_data` (or ``arviz.from_netcdf`` of ``posterior.nc``): the chains
    of one ``ensemble`` (emcee's walkers) are merged into one chain, step by step, before
    ``az.rhat``. For NUTS every chain is its own ensemble and this is ``az.rhat``.

    Parameters
    ----------
    idata
        An ``InferenceData`` whose ``posterior`` has the ``ensemble`` coordinate.
    var_names
        Variables to use (default: all of the ``posterior``).

    Returns
    -------
    dict
        Variable name → R-hat. [1]
    """
    az = _arviz()
    post = idata.posterior
    if "ensemble" not in post.coords:
        raise ValueError(
            "the posterior has no 'ensemble' coordinate: it was not written by "
            "invphys.fit.to_inference_data (use az.rhat, which takes every chain as independent)"
        )
    ens = np.asarray(post.coords["ensemble"])
    out = {}
    for name in var_names or list(post.data_vars):
        x = np.asarray(post[name].transpose("chain", "draw").values)  # (chains, draws)
        rows = [x[ens == e].T.reshape(-1) for e in np.unique(ens)]  # step-major per ensemble
        out[name] = float(_quiet(az.rhat, np.stack(rows)))
    return out
