"""Posterior sampling with emcee, a jitted and vectorised JAX log-probability.

Design
------
- **Space.** Walkers move in the unconstrained space of :class:`~invphys.fit.ParamSpace`;
  the target density there is ``log p(data | x(z)) + log prior(x(z)) + log |dx/dz|``.
- **One call per half-step.** The log-density of one point is wrapped as
  ``jax.jit(jax.vmap(f))`` and evaluated on the half of *all* walkers of *all* ensembles
  that a stretch move updates: emcee's ``vectorize=True`` hands it one ``(n, dim)`` array.
  Every call has the same shape (``ensembles × walkers / 2`` rows; the starting points are
  evaluated in two such halves too), so the function is traced and compiled exactly once.
- **Independent ensembles.** One :class:`emcee.EnsembleSampler` holds
  ``ensembles × walkers`` walkers and one move, :class:`EnsembleStretchMove`, a
  :class:`emcee.moves.StretchMove` whose red/blue split and complementary walkers stay
  inside each ensemble. No ensemble ever reads another's positions, so the ensembles are
  independent chains that share only the random-number stream (the draws consumed do not
  depend on any position), and R-hat compares them (:mod:`invphys.fit._diagnostics`).
- **Checkpoints, no files.** The chain goes to a chain store (:mod:`invphys.fit._chain`): an
  emcee backend with checkpoints every ``checkpoint_every`` steps (the number of finished
  steps, the random state at that step and the sampler settings). The caller chooses it: in
  memory by default, :class:`~invphys.fit.MemoryChain` to continue after an exception,
  :class:`invphys.io.ChainFile` (HDF5) to continue after a kill. A store that already holds
  a chain is checked and continued from its last complete checkpoint with the stored random
  state, so an interrupted and resumed run is the same chain, bit for bit, as an
  uninterrupted run with the same seed; one drawn with other settings raises
  :class:`ChainFileError`. Progress goes to a ``progress(done, total)`` callback: this
  module reads, writes and prints nothing.
"""

from __future__ import annotations

import collections
import dataclasses
import inspect
import json
import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from emcee.moves import StretchMove

from ..internal._validation import require_x64
from ._chain import ChainFileError, ChainStore, MemoryChain
from ._diagnostics import Diagnostics, diagnose
from ._params import Param, ParamSpace

__all__ = ["ChainFileError", "EnsembleStretchMove", "SampleResult", "sample"]

_FORMAT = 1


# ------------------------------------------------------------------------------------------
# Result
# ------------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class SampleResult:
    """Immutable result of :func:`sample` or :func:`~invphys.fit.sample_nuts`.

    Attributes
    ----------
    values
        Posterior median of every parameter (fixed ones at their value). [parameter unit]
    stderr
        Posterior standard deviation (0 for fixed parameters). [parameter unit]
    ci90
        ``(5 %, 95 %)`` posterior quantiles. [parameter unit]
    samples
        Free parameter name → kept draws, flattened over walkers/chains, shape
        ``(n_kept_steps * n_chains,)`` (step-major). [parameter unit]
    chain
        The raw chain in the parameters' units, every step (burn-in included), shape
        ``(steps, n_chains, n_free)``; for emcee chain ``e * walkers + w`` is walker ``w``
        of ensemble ``e``.
    log_prob
        Log target density (unconstrained space, Jacobian included) of every stored
        point, shape ``(steps, n_chains)``.
    diagnostics
        :class:`~invphys.fit._diagnostics.Diagnostics`.
    converged
        The diagnostics' verdict as a bool.
    verdict
        The verdict in words.
    warnings
        Everything the user should read (NaN counts, low acceptance, resumed runs, …).
    free, names
        Free and all parameter names, in order.
    params
        The :class:`~invphys.fit.Param` specs used.
    sampler
        ``"emcee"`` or ``"nuts"``.
    settings
        Sampler settings (walkers, ensembles, steps, burn, thin, seed, ``chain`` — the
        store's location, ``None`` in memory —, …).
    n_nan
        Number of log-probability evaluations that returned NaN (treated as −∞).
    """

    values: dict[str, float]
    stderr: dict[str, float]
    ci90: dict[str, tuple[float, float]]
    samples: dict[str, np.ndarray]
    chain: np.ndarray
    log_prob: np.ndarray
    diagnostics: Diagnostics
    converged: bool
    verdict: str
    warnings: tuple[str, ...]
    free: tuple[str, ...]
    names: tuple[str, ...]
    params: dict[str, Param]
    sampler: str
    settings: dict[str, Any]
    n_nan: int = 0

    @property
    def mean(self) -> dict[str, float]:
        """Posterior mean of every free parameter. [parameter unit]"""
        return {n: self.diagnostics.summary[n]["mean"] for n in self.free}

    def to_dict(self) -> dict[str, Any]:
        """The ``mcmc`` block of ``result.json``, JSON-ready (non-finite numbers as ``None``).

        The sampler's settings (emcee: ``moves``, ``walkers``, ``ensembles``, ``steps``,
        ``burn``, ``thin``; NUTS: ``chains``, ``num_warmup``, ``num_samples``, ``thin``,
        ``target_accept``, ``divergences``, with the emcee keys that have a NUTS meaning
        filled in and the others ``None``), then the diagnostics per parameter (``tau``,
        ``length_in_tau``, ``ess``, ``ess_tail``, ``rhat``), ``converged``, ``verdict`` and
        ``warnings``.
        """
        d = self.diagnostics
        s = self.settings
        if self.sampler == "nuts":
            sampler_keys = {
                "sampler": "nuts",
                "walkers": None,
                "moves": None,
                "ensembles": s.get("chains"),
                "chains": s.get("chains"),
                "steps": s.get("num_warmup", 0) + s.get("num_samples", 0),
                "burn": s.get("num_warmup"),
                "thin": s.get("thin", 1),
                "num_warmup": s.get("num_warmup"),
                "num_samples": s.get("num_samples"),
                "target_accept": s.get("target_accept"),
                "divergences": s.get("divergences"),
                "chain_file": None,
            }
        else:
            sampler_keys = {
                "sampler": self.sampler,
                "moves": s.get("moves"),
                "walkers": s.get("walkers"),
                "ensembles": s.get("ensembles"),
                "steps": s.get("steps"),
                "burn": s.get("burn"),
                "thin": s.get("thin", 1),
            }
        return {
            **sampler_keys,
            "acceptance": _finite(d.acceptance),
            "tau": {k: _finite(v) for k, v in d.tau.items()},
            "length_in_tau": {k: _finite(v) for k, v in d.n_tau.items()},
            "ess": {k: _finite(v) for k, v in d.ess_bulk.items()},
            "ess_tail": {k: _finite(v) for k, v in d.ess_tail.items()},
            "rhat": {k: _finite(v) for k, v in d.rhat.items()},
            "converged": bool(self.converged),
            "verdict": self.verdict,
            "warnings": list(self.warnings),
        }


def _finite(x) -> float | None:
    """``x`` as a float, or ``None`` when it is not a finite number (JSON has no NaN)."""
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def build_result(
    *,
    space: ParamSpace,
    chain_z: np.ndarray,
    log_prob: np.ndarray,
    groups: int,
    burn: int,
    thin: int,
    acceptance_fraction: np.ndarray,
    sampler: str,
    settings: dict[str, Any],
    warn: list[str],
    n_nan: int,
) -> SampleResult:
    """Map an unconstrained chain to parameter units, diagnose it and build the result."""
    steps, n_chains, n_free = chain_z.shape
    flat = jnp.asarray(chain_z.reshape(-1, n_free))
    vals = jax.vmap(space.to_values)(flat)
    chain = np.stack([np.asarray(vals[n]) for n in space.free], axis=-1).reshape(chain_z.shape)
    kept = chain[burn::thin]
    if kept.shape[0] < 2:
        raise ValueError(
            f"burn={burn} and thin={thin} leave {kept.shape[0]} of {steps} steps; "
            "lower burn or thin, or run more steps"
        )
    diag = diagnose(
        kept, space.free, groups=groups, acceptance_fraction=acceptance_fraction, sampler=sampler
    )
    values, stderr, ci90 = {}, {}, {}
    for name in space.names:
        p = space.params[name]
        if p.fixed:
            values[name], stderr[name], ci90[name] = p.value, 0.0, (p.value, p.value)
        else:
            s = diag.summary[name]
            values[name], stderr[name], ci90[name] = s["median"], s["sd"], (s["q05"], s["q95"])
    samples = {n: kept[:, :, i].reshape(-1) for i, n in enumerate(space.free)}
    acc = diag.acceptance
    if sampler == "emcee" and math.isfinite(acc) and acc < 0.15:
        warn.append(
            f"mean acceptance fraction {acc:.2f} is low (the stretch move usually accepts "
            "0.2–0.7): the walkers are stuck, e.g. started where the posterior is tiny, or "
            "the posterior is very narrow or curved; start from a least-squares fit or "
            "re-parameterise"
        )
    if not diag.converged:
        warn.append(diag.verdict)
    settings = dict(settings, burn=int(burn), thin=int(thin))
    return SampleResult(
        values=values,
        stderr=stderr,
        ci90=ci90,
        samples=samples,
        chain=chain,
        log_prob=np.asarray(log_prob),
        diagnostics=diag,
        converged=diag.converged,
        verdict=diag.verdict,
        warnings=tuple(warn),
        free=space.free,
        names=space.names,
        params=dict(space.params),
        sampler=sampler,
        settings=settings,
        n_nan=int(n_nan),
    )


# ------------------------------------------------------------------------------------------
# Model: log_prob + params → log-density of the unconstrained vector
# ------------------------------------------------------------------------------------------
def resolve_model(log_prob, params, includes_prior):
    """Return ``(space, fn, includes_prior)`` for a callable or a problem object."""
    fn = None
    if not callable(log_prob) or hasattr(log_prob, "params"):
        if hasattr(log_prob, "log_likelihood"):
            fn, includes_prior = log_prob.log_likelihood, False
        elif hasattr(log_prob, "log_posterior"):
            fn, includes_prior = log_prob.log_posterior, True
        elif hasattr(log_prob, "log_prob"):
            fn = log_prob.log_prob
        elif callable(log_prob):
            fn = log_prob
        if params is None:
            params = getattr(log_prob, "params", None)
    else:
        fn = log_prob
    if fn is None:
        raise TypeError(
            "log_prob must be a function log_prob(values: dict, *args) -> log-likelihood, "
            "or a problem object with .log_likelihood(values, *args) (or .log_prob) and "
            f".params; got {type(log_prob).__name__}"
        )
    if params is None:
        raise TypeError(
            "params is required: pass params={name: Param(...)} (or a problem object with .params)"
        )
    space = params if isinstance(params, ParamSpace) else ParamSpace(params)
    return space, fn, bool(includes_prior)


def make_logdensity(space: ParamSpace, fn: Callable, includes_prior: bool) -> Callable:
    """Log target density of one unconstrained vector ``z``: ``f(z, args) -> scalar``."""

    def logdensity(z, args):
        values = space.to_values(z)
        ll = jnp.asarray(fn(values, *args), dtype=z.dtype)
        if ll.shape != ():
            raise ValueError(
                f"log_prob must return a scalar for one set of values; it returned shape "
                f"{ll.shape} (sum over the data points)"
            )
        if includes_prior:
            return ll + space.log_jacobian(z)
        return ll + space.log_prior_unconstrained(z)

    return logdensity


def _space_spec(space: ParamSpace) -> dict:
    return {
        n: {
            "lower": p.lower,
            "upper": p.upper,
            "fixed": p.fixed,
            "value": p.value if p.fixed else None,
            "prior": repr(p.prior),
        }
        for n, p in space.params.items()
    }


# (fn, param spec, includes_prior) -> jitted vmapped log-density, a small LRU. Calling
# sample() again with the same function and parameter specs (e.g. new data passed through
# ``args``) reuses the compiled program instead of tracing a new closure. The cache holds
# at most _JIT_CACHE_SIZE functions alive; bound methods (new objects on every access)
# are not cached.
_JIT_CACHE: collections.OrderedDict = collections.OrderedDict()
_JIT_CACHE_SIZE = 8


def _jit_vmapped(space: ParamSpace, fn: Callable, includes_prior: bool) -> Callable:
    """The jitted, vmapped log-density, on one device. Not split over several devices
    (unlike least_squares_batch's lanes): measured on 2 CPU cores (BENCHMARKS.md), a
    64-walker call split over 2 host devices took 15.0 ms per emcee step against 9.9 ms on
    one device."""
    return jax.jit(jax.vmap(make_logdensity(space, fn, includes_prior), in_axes=(0, None)))


def vectorised_logdensity(space: ParamSpace, fn: Callable, includes_prior: bool) -> Callable:
    """``jax.jit(jax.vmap(logdensity))`` over walkers, cached per (fn, params) pair."""
    key = (fn, json.dumps(_space_spec(space), sort_keys=True), bool(includes_prior))
    if inspect.ismethod(fn):
        return _jit_vmapped(space, fn, includes_prior)
    try:
        hit = _JIT_CACHE.get(key)
    except TypeError:  # unhashable callable
        return _jit_vmapped(space, fn, includes_prior)
    if hit is None:
        hit = _jit_vmapped(space, fn, includes_prior)
        _JIT_CACHE[key] = hit
        while len(_JIT_CACHE) > _JIT_CACHE_SIZE:
            _JIT_CACHE.popitem(last=False)
    else:
        _JIT_CACHE.move_to_end(key)
    return hit


def _strong(a):
    """Array-like leaves as strongly typed arrays (a weak type would mean a new compile)."""
    if isinstance(a, (jax.Array, np.ndarray, np.generic, float, int)) and not isinstance(a, bool):
        return jnp.asarray(np.asarray(a))
    return a


class _VectorisedLogProb:
    """emcee's ``vectorize=True`` log-probability: one jitted, vmapped call; NaN → −∞."""

    def __init__(self, vectorised: Callable, args: tuple):
        self._f = vectorised
        self.args = jax.tree_util.tree_map(_strong, tuple(args))
        self.n_nan = 0
        self.n_eval = 0

    def __call__(self, z):
        lp = np.array(self._f(jnp.asarray(z), self.args), dtype=float)
        bad = np.isnan(lp) | (lp == np.inf)
        self.n_eval += lp.size
        if bad.any():
            self.n_nan += int(bad.sum())
            lp[bad] = -np.inf
        return lp


# ------------------------------------------------------------------------------------------
# The move
# ------------------------------------------------------------------------------------------
class EnsembleStretchMove(StretchMove):
    """Goodman–Weare stretch move run independently in each of ``ensembles`` ensembles.

    The sampler's walkers are ``ensembles`` consecutive blocks of ``walkers``. Each step
    splits every block at random into two halves of ``walkers / 2``; the first halves of
    *all* blocks are proposed and evaluated in one vectorised call, each walker stretched
    towards a random walker of the *other half of its own block*, then the second halves.
    A walker never sees another block, so the blocks are independent chains.

    Parameters
    ----------
    walkers
        Walkers per ensemble (even, ≥ 2 × dimension).
    ensembles
        Number of ensembles.
    a
        Stretch scale (Goodman & Weare's ``a``). [1]
    """

    def __init__(self, walkers: int, ensembles: int, a: float = 2.0):
        super().__init__(a=a)
        self.walkers = int(walkers)
        self.ensembles = int(ensembles)
        if self.walkers % 2:
            raise ValueError(f"walkers must be even; got {walkers}")

    def _proposal(self, rng, coords, s_idx, c_idx):
        """Stretch proposals for the walkers ``s_idx`` and their log acceptance offset."""
        E, half = s_idx.shape
        ndim = coords.shape[1]
        zz = ((self.a - 1.0) * rng.rand(E, half) + 1.0) ** 2 / self.a
        pick = rng.randint(half, size=(E, half))
        partner = coords[np.take_along_axis(c_idx, pick, axis=1)]
        q = (partner - (partner - coords[s_idx]) * zz[..., None]).reshape(-1, ndim)
        return q, (ndim - 1.0) * np.log(zz).reshape(-1)

    def _start_step(self, rng, ndim):
        """Hook run once per step before the two halves (nothing for the stretch move)."""

    def propose(self, model, state):
        """One step: both halves of every ensemble, each in one vectorised call."""
        from emcee.state import State

        W, E = self.walkers, self.ensembles
        coords = np.array(state.coords, dtype=float)
        logp = np.array(state.log_prob, dtype=float)
        nw, ndim = coords.shape
        if nw != W * E:
            raise ValueError(f"sampler has {nw} walkers; the move expects {E} x {W}")
        rng = model.random
        half = W // 2
        offsets = (np.arange(E) * W)[:, None]
        perm = np.argsort(rng.random_sample((E, W)), axis=1) + offsets
        groups = (perm[:, :half], perm[:, half:])
        accepted = np.zeros(nw, dtype=bool)
        self._start_step(rng, ndim)
        for split in (0, 1):
            s_idx, c_idx = groups[split], groups[1 - split]
            q, log_offset = self._proposal(rng, coords, s_idx, c_idx)
            flat = s_idx.reshape(-1)
            new_lp, _ = model.compute_log_prob_fn(q)
            with np.errstate(invalid="ignore"):
                diff = log_offset + new_lp - logp[flat]
                acc = diff > np.log(rng.rand(flat.size))
            coords[flat[acc]] = q[acc]
            logp[flat[acc]] = new_lp[acc]
            accepted[flat[acc]] = True
        return State(coords, log_prob=logp, blobs=None), accepted


class EnsembleDEMove(EnsembleStretchMove):
    """Differential-evolution move (ter Braak 2006) run independently in each ensemble.

    Like :class:`EnsembleStretchMove`, every ensemble is split at random into two halves;
    each walker of one half proposes ``x + γ (x_j − x_k) + ε`` with ``x_j ≠ x_k`` drawn
    from the other half of its own ensemble, ``γ = 2.38/√(2d)`` (``γ = 1`` on one step in
    ten, for jumps between modes) and ``ε ~ N(0, 10⁻⁵)``. The proposal is symmetric, so the
    acceptance ratio is the density ratio. Mixed with the stretch move (``moves="de"``:
    80 % DE, 20 % stretch, as the emcee documentation suggests) it typically shortens the
    autocorrelation time of a correlated, roughly Gaussian posterior two- to threefold.

    References
    ----------
    .. [1] C. J. F. ter Braak, "A Markov chain Monte Carlo version of the genetic
       algorithm Differential Evolution," Stat. Comput., vol. 16, pp. 239–249, 2006,
       doi:10.1007/s11222-006-8769-1.
    """

    def _start_step(self, rng, ndim):
        self._gamma = 1.0 if rng.rand() < 0.1 else 2.38 / np.sqrt(2.0 * ndim)

    def _proposal(self, rng, coords, s_idx, c_idx):
        """DE proposals ``x + γ (x_j − x_k) + ε`` (symmetric: zero log offset)."""
        E, half = s_idx.shape
        ndim = coords.shape[1]
        j = rng.randint(half, size=(E, half))
        k = (j + 1 + rng.randint(half - 1, size=(E, half))) % half  # k != j
        xj = coords[np.take_along_axis(c_idx, j, axis=1)]
        xk = coords[np.take_along_axis(c_idx, k, axis=1)]
        eps = 1e-5 * rng.randn(E, half, ndim)
        q = (coords[s_idx] + self._gamma * (xj - xk) + eps).reshape(-1, ndim)
        return q, np.zeros(q.shape[0])


# ------------------------------------------------------------------------------------------
# Starting points
# ------------------------------------------------------------------------------------------
def _values_of(init) -> tuple[Mapping[str, Any], Any, Any]:
    """``(values, stderr, covariance)`` from a dict or a least-squares-like result."""
    if isinstance(init, Mapping):
        return init, None, None
    if hasattr(init, "values"):
        return init.values, getattr(init, "stderr", None), getattr(init, "covariance", None)
    raise TypeError(
        "init must be a dict of starting values (name -> value, or name -> array of shape "
        f"(ensembles, walkers)) or a least-squares result with .values; got {type(init).__name__}"
    )


def _check_support(space: ParamSpace, name: str, x: np.ndarray) -> None:
    p = space.params[name]
    lo = -math.inf if p.lower is None else p.lower
    hi = math.inf if p.upper is None else p.upper
    bad = x[~((x > lo) & (x < hi))]
    if bad.size:
        raise ValueError(
            f"init[{name!r}] = {bad.ravel()[0]:g} is outside the support of {name!r}: it must "
            f"lie strictly inside ({lo:g}, {hi:g}); move the starting value inside the bounds"
        )


def initial_positions(
    space: ParamSpace, init, shape: tuple[int, ...], rng: np.random.Generator, init_scale: float
) -> tuple[np.ndarray, list[str]]:
    """Unconstrained starting points, shape ``shape + (n_free,)``, and any warnings.

    A scalar value per parameter starts a Gaussian ball of relative width ``init_scale``
    in the unconstrained space; a least-squares result with finite ``stderr`` (and a
    ``covariance`` over the free parameters, when its shape fits) starts a ball of
    ``init_scale`` × its covariance, mapped to the unconstrained space through the
    transform's Jacobian; arrays of shape ``shape`` give every walker's start.
    """
    values, stderr, cov = _values_of(init)
    notes: list[str] = []
    d = space.n_free
    missing = [n for n in space.free if n not in values]
    if missing:  # e.g. noise parameters a least-squares fit did not estimate
        values = {**values, **{n: space.params[n].value for n in missing}}
        notes.append(
            "init has no starting value for "
            + ", ".join(map(repr, missing))
            + "; those start at their Param's initial value"
        )
    explicit = {}
    centre = np.empty(d)
    for i, n in enumerate(space.free):
        x = np.asarray(values[n], dtype=float)
        if not np.all(np.isfinite(x)):
            raise ValueError(f"init[{n!r}] is not finite ({x.ravel()[:3]}); give a finite value")
        _check_support(space, n, x)
        if x.ndim == 0:
            centre[i] = float(space.params[n].to_unconstrained(float(x)))
        elif x.shape == tuple(shape) or x.shape == (int(np.prod(shape)),):
            explicit[n] = np.asarray(space.params[n].to_unconstrained(x.reshape(shape)))
        else:
            raise ValueError(
                f"init[{n!r}] has shape {x.shape}; give a scalar (a Gaussian ball is drawn "
                f"around it) or one start per walker, shape {tuple(shape)}"
            )
    if explicit and len(explicit) < d:
        raise ValueError(
            "init gives per-walker arrays for some free parameters but scalars for others "
            f"({', '.join(sorted(set(space.free) - set(explicit)))}); give arrays for all or none"
        )
    if explicit:
        return np.stack([explicit[n] for n in space.free], axis=-1), notes
    # Gaussian ball: least-squares sd where usable, a small relative ball elsewhere
    small = init_scale * 1e-2 * np.maximum(np.abs(centre), 1.0)
    chol = np.diag(small)
    if stderr is not None:
        sx = np.full(d, np.nan)
        for i, n in enumerate(space.free):
            try:
                sx[i] = float(np.asarray(stderr[n]))
            except (KeyError, TypeError, ValueError):
                pass
        good = np.isfinite(sx) & (sx > 0)
        if good.any():
            z = jnp.asarray(centre)
            logjac = [
                float(space.params[n].log_det_jacobian(z[i])) for i, n in enumerate(space.free)
            ]
            sz = np.where(good, np.where(good, sx, 1.0) / np.exp(logjac) * init_scale, small)
            corr = np.eye(d)
            c = None if cov is None else np.asarray(cov, dtype=float)
            order = getattr(init, "free", None)
            if c is not None and order is not None and len(order) == c.shape[0]:
                order = list(order)
                if all(n in order for n in space.free):  # rows are in the result's order
                    idx = [order.index(n) for n in space.free]
                    c = c[np.ix_(idx, idx)]
            if c is not None and c.shape == (d, d):
                with np.errstate(all="ignore"):
                    sd = np.sqrt(np.diag(c))
                    cc = c / np.outer(sd, sd)
                ok = np.outer(good, good) & np.isfinite(cc)
                corr = np.where(ok, np.clip(cc, -1.0, 1.0), 0.0)
                np.fill_diagonal(corr, 1.0)
            cz = corr * np.outer(sz, sz)
            try:
                chol = np.linalg.cholesky(cz + 1e-12 * np.diag(np.diag(cz)))
            except np.linalg.LinAlgError:
                chol = np.diag(sz)
        if not good.all():
            bad = [n for n, g in zip(space.free, good, strict=True) if not g]
            notes.append(
                "init has no usable standard error for "
                + ", ".join(map(repr, bad))
                + " (missing, zero or non-finite, e.g. at a bound); those walkers start in a "
                "small ball around its value"
            )
    eps = rng.standard_normal(tuple(shape) + (d,))
    return centre + eps @ chol.T, notes


def _check_spread(z: np.ndarray, what: str) -> None:
    """Each ensemble's starting points must span the full dimension."""
    E, W, d = z.shape
    for e in range(E):
        ze = z[e]
        if np.all(ze == ze[0]):
            raise ValueError(
                f"the starting points of {what} {e} are all identical; the stretch move can "
                "never leave them. Give scalar starting values (a Gaussian ball is drawn) or "
                "spread the per-walker starts"
            )
        dev = ze - ze.mean(axis=0)
        s = np.linalg.svd(dev / np.maximum(dev.std(axis=0), 1e-300), compute_uv=False)
        if s.size < d or s[-1] < 1e-8 * s[0] or np.any(dev.std(axis=0) == 0):
            raise ValueError(
                f"the starting points of {what} {e} lie in a lower-dimensional subspace "
                f"(a parameter does not vary, or starts are linearly dependent); the stretch "
                "move cannot leave it. Spread the starts in every parameter"
            )


# ------------------------------------------------------------------------------------------
# sample
# ------------------------------------------------------------------------------------------
def _check_counts(
    space: ParamSpace, walkers, ensembles, steps, thin, checkpoint_every, burn, moves
):
    """The sampler's integer settings, checked; ``(walkers, ensembles, steps, thin, burn)``."""
    d = space.n_free
    for name, v, lo in (
        ("walkers", walkers, 2),
        ("ensembles", ensembles, 2),
        ("steps", steps, 2),
        ("thin", thin, 1),
        ("checkpoint_every", checkpoint_every, 1),
    ):
        if int(v) != v or v < lo:
            raise ValueError(f"{name} must be an integer ≥ {lo}; got {v!r}")
    walkers, ensembles, steps, thin = int(walkers), int(ensembles), int(steps), int(thin)
    if moves not in ("stretch", "de"):
        raise ValueError(f"moves must be 'stretch' or 'de'; got {moves!r}")
    if walkers < 2 * d:
        raise ValueError(
            f"walkers={walkers} is too few for {d} free parameters: emcee's stretch move needs "
            f"at least 2 × {d} = {2 * d} walkers per ensemble (better ≥ {4 * d}); raise walkers "
            "or fix a parameter"
        )
    if walkers % 2:
        raise ValueError(f"walkers must be even (each ensemble splits in halves); got {walkers}")
    burn = steps // 4 if burn is None else int(burn)
    if not 0 <= burn < steps - 1:
        raise ValueError(f"burn must lie in [0, steps - 1); got burn={burn}, steps={steps}")
    return walkers, ensembles, steps, thin, burn


def _progress_callback(progress) -> Callable[[int, int], Any] | None:
    """``progress(done, total)`` or ``None``; a bool (the old bar switch) draws nothing."""
    if progress is None or progress is False:
        return None
    if progress is True:
        warnings.warn(
            "sample(progress=True): invphys.fit draws no progress bar; pass a callable "
            "progress(done, total), e.g. invphys.report.progress_bar(), or leave it out",
            FutureWarning,
            stacklevel=3,
        )
        return None
    if not callable(progress):
        raise TypeError(f"progress must be a callable progress(done, total); got {progress!r}")
    return progress


def _start(store: ChainStore, settings, space, init, shape, seed, init_scale, eval_halves, warn):
    """Where the walkers start: the store's last complete checkpoint, or a fresh ball.

    Returns ``(complete, coords, log_prob, random_state)`` and begins or rewinds the store —
    after the starting points are checked, so a bad start leaves a new store untouched.
    """
    ensembles, walkers = shape
    nw, d = ensembles * walkers, space.n_free
    cp = store.resume(settings)
    if cp is not None:
        if cp.written != cp.complete:
            warn.append(
                f"chain file: discarded {cp.written - cp.complete} step(s) written after the "
                f"last complete checkpoint (step {cp.complete})"
            )
        if cp.complete:
            warn.append(f"resumed from the chain file's checkpoint at step {cp.complete}")
        complete, initial, coords = cp.complete, cp.initial, cp.coords
        last_lp, rng_state = cp.log_prob, cp.random_state
    else:
        rng = np.random.default_rng(seed)
        z0, notes = initial_positions(space, init, shape, rng, init_scale)
        warn.extend(notes)
        _check_spread(z0, "ensemble")
        initial = coords = z0.reshape(nw, d)
        complete, last_lp = 0, None
        rng_state = np.random.RandomState(int(seed)).get_state()
    if last_lp is None:
        last_lp = eval_halves(coords)
        if not np.any(np.isfinite(last_lp)):
            raise ValueError(
                "log_prob is -inf or NaN at every starting point; check the model and data at "
                "the starting values (or start from a least-squares fit)"
            )
        n_bad = int(np.sum(~np.isfinite(last_lp)))
        if n_bad:
            warn.append(f"{n_bad} of {nw} walkers start where log_prob is -inf or NaN")
    if cp is None:
        store.start(nw, d, initial, rng_state, settings)
    elif cp.written != cp.complete:
        store.rewind(cp)
    return complete, initial, coords, last_lp, rng_state


def _steps(sampler, state, store, done, steps, checkpoint_every, callback, progress):
    """Advance ``sampler`` from step ``done`` to ``steps``, checkpointing the store."""
    if progress is not None:
        progress(done, steps)
    while done < steps:
        n = min(checkpoint_every, steps - done)
        for st in sampler.sample(
            state, iterations=n, store=True, skip_initial_state_check=True, progress=False
        ):
            done += 1
            state = st
            if callback is not None:
                callback(done, np.array(st.coords))
            if progress is not None:
                progress(done, steps)
        store.checkpoint(sampler.random_state)


def sample(
    log_prob,
    init,
    *,
    params: Mapping[str, Param] | None = None,
    args: Sequence[Any] = (),
    walkers: int = 32,
    steps: int = 2000,
    ensembles: int = 4,
    burn: int | None = None,
    thin: int = 1,
    seed: int = 0,
    backend: ChainStore | None = None,
    checkpoint_every: int = 100,
    progress: Callable[[int, int], Any] | None = None,
    includes_prior: bool = False,
    init_scale: float = 0.1,
    stretch: float = 2.0,
    moves: str = "stretch",
    callback: Callable[[int, np.ndarray], Any] | None = None,
    chain_path: Any = None,
) -> SampleResult:
    r"""Sample a posterior with emcee, driven by a jitted, vectorised JAX log-probability.

    Parameters
    ----------
    log_prob
        ``log_prob(values, *args) -> scalar``: the **log-likelihood** of one set of
        parameter values (``values`` maps every parameter name to a scalar; JAX-traceable).
        invphys adds the ``Param`` priors and the transform's log-Jacobian; pass
        ``includes_prior=True`` when the function is already the log-posterior. Or a problem
        object with ``.params`` and ``.log_likelihood(values, *args)`` (priors added),
        ``.log_posterior(values, *args)`` (priors included) or ``.log_prob(values, *args)``
        (as a plain function: ``includes_prior`` decides).
    init
        Starting values: a dict name → value (walkers start in a Gaussian ball around it
        in the unconstrained space, relative width ``init_scale × 1 %``), name → array of
        shape ``(ensembles, walkers)`` (every walker's start), or a least-squares result
        (``.values``, ``.stderr``, optionally ``.covariance`` over the free parameters in
        order): a ball of ``init_scale`` × its covariance, mapped to the unconstrained space.
    params
        ``{name: Param}``; taken from a problem object when omitted.
    args
        Extra arguments of ``log_prob`` (arrays; passed to the compiled function as
        arguments, not baked in as constants).
    walkers
        Walkers per ensemble: even and at least 2 × the number of free parameters.
    steps
        Total steps per walker (a resumed run continues up to this number).
    ensembles
        Independent ensembles (≥ 2; R-hat compares them).
    burn
        Steps discarded at the start before the diagnostics and summaries (default
        ``steps // 4``).
    thin
        Keep every ``thin``-th step after ``burn`` (the chain file keeps every step).
    seed
        Seeds the starting ball and emcee's random state.
    backend
        Where the chain goes: a :class:`~invphys.fit.ChainStore`, i.e. an emcee backend
        with checkpoints. ``None``: in memory, for this call only. A
        :class:`~invphys.fit.MemoryChain` or :class:`invphys.io.ChainFile` that already
        holds a chain is checked and continued from its last complete checkpoint; one
        that is damaged or was drawn with other settings raises :class:`ChainFileError`.
        (``sample`` itself reads and writes no files.)
    checkpoint_every
        Steps between checkpoints of the store (flushes of a chain file).
    progress
        ``progress(done, total)``, called at the start and after every step (e.g.
        :func:`invphys.report.progress_bar`, a tqdm bar). ``sample`` prints nothing.
    includes_prior
        ``log_prob`` already includes the priors (only the log-Jacobian is added).
    init_scale
        Width of the starting ball (fraction of the least-squares standard errors). [1]
    stretch
        Stretch-move scale ``a``. [1]
    moves
        ``"stretch"`` (Goodman–Weare, the default) or ``"de"`` (80 % differential
        evolution, 20 % stretch; :class:`EnsembleDEMove`), both restricted to each
        ensemble.
    callback
        ``callback(step, coords)`` after every step (``coords`` unconstrained, shape
        ``(ensembles*walkers, n_free)``); an exception raised in it stops the run, and the
        store keeps its last complete checkpoint.
    chain_path
        Removed: pass ``backend=invphys.io.ChainFile(chain_path)``.

    Returns
    -------
    :class:`SampleResult`, with posterior medians, sd, 90 % intervals, the chain and the
    diagnostics and verdict (:mod:`invphys.fit._diagnostics`).

    Notes
    -----
    The walkers sample :math:`\log p(z) = \log L(x(z)) + \log\pi(x(z)) + \log|dx/dz|`.
    A log-probability that returns NaN (or +inf) counts as :math:`-\infty`; the number of
    such evaluations is reported in a ``RuntimeWarning`` and in ``result.warnings``.

    Examples
    --------
    >>> import jax.numpy as jnp
    >>> from invphys.fit import Param
    >>> def log_like(v):
    ...     return -0.5 * ((v["mu"] - 1.0) / 0.5) ** 2
    >>> post = sample(log_like, {"mu": 0.0}, params={"mu": Param(0.0, -10.0, 10.0)},
    ...               walkers=8, steps=1500)
    >>> abs(post.values["mu"] - 1.0) < 0.1, abs(post.stderr["mu"] - 0.5) < 0.05
    (True, True)
    """
    import emcee

    if chain_path is not None:
        raise TypeError(
            "sample(chain_path=...) was removed (invphys.fit writes no files): pass "
            "backend=invphys.io.ChainFile(chain_path) for the same resumable HDF5 chain"
        )
    require_x64("invphys.fit.sample")
    space, fn, includes_prior = resolve_model(log_prob, params, includes_prior)
    walkers, ensembles, steps, thin, burn = _check_counts(
        space, walkers, ensembles, steps, thin, checkpoint_every, burn, moves
    )
    progress = _progress_callback(progress)
    store = MemoryChain() if backend is None else backend
    if not isinstance(store, ChainStore):
        raise TypeError(
            "backend must be an invphys.fit.ChainStore (MemoryChain, invphys.io.ChainFile); "
            f"got {type(store).__name__}"
        )
    nw, d = walkers * ensembles, space.n_free
    warn: list[str] = []

    vlp = _VectorisedLogProb(vectorised_logdensity(space, fn, includes_prior), tuple(args))

    def eval_halves(z):  # the compiled shape is always (nw / 2, d)
        return np.concatenate([vlp(z[: nw // 2]), vlp(z[nw // 2 :])])

    settings = {
        "format": _FORMAT,
        "sampler": "emcee-ensemble-stretch",
        "walkers": walkers,
        "ensembles": ensembles,
        "seed": int(seed),
        "stretch": float(stretch),
        **({} if moves == "stretch" else {"moves": moves}),
        "includes_prior": includes_prior,
        "free": list(space.free),
        "params": _space_spec(space),
    }
    complete, initial, coords, last_lp, rng_state = _start(
        store, settings, space, init, (ensembles, walkers), seed, init_scale, eval_halves, warn
    )

    move = EnsembleStretchMove(walkers, ensembles, a=stretch)
    if moves == "stretch":
        move_mix = [(move, 1.0)]
    else:
        move_mix = [(EnsembleDEMove(walkers, ensembles, a=stretch), 0.8), (move, 0.2)]
    sampler = emcee.EnsembleSampler(nw, d, vlp, moves=move_mix, vectorize=True, backend=store)
    sampler.random_state = rng_state
    state = emcee.State(
        np.array(coords, dtype=float),
        log_prob=np.array(last_lp, dtype=float),
        random_state=rng_state,
    )
    _steps(sampler, state, store, complete, steps, checkpoint_every, callback, progress)

    chain_z = np.asarray(store.get_chain())[:steps]
    lp_all = np.asarray(store.get_log_prob())[:steps]
    prev = np.concatenate([initial[None], chain_z[:-1]], axis=0)
    acc_frac = np.mean(np.any(chain_z != prev, axis=2), axis=0)

    if vlp.n_nan:
        msg = (
            f"log_prob returned NaN (or +inf) in {vlp.n_nan} of {vlp.n_eval} evaluations this "
            "run; each was treated as -inf (rejected). Make the log-likelihood return -inf "
            "outside its valid domain, or check the model for overflow at those values"
        )
        warnings.warn(msg, RuntimeWarning, stacklevel=2)
        warn.append(msg)

    return build_result(
        space=space,
        chain_z=chain_z,
        log_prob=lp_all,
        groups=ensembles,
        burn=burn,
        thin=thin,
        acceptance_fraction=acc_frac,
        sampler="emcee",
        settings={
            "walkers": walkers,
            "ensembles": ensembles,
            "steps": steps,
            "seed": int(seed),
            "chain": None if backend is None else store.location,
            "checkpoint_every": int(checkpoint_every),
            "stretch": float(stretch),
            "moves": moves,
            "includes_prior": includes_prior,
            "init_scale": float(init_scale),
        },
        warn=warn,
        n_nan=vlp.n_nan,
    )
