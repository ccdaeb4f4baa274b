"""Gradient-based posterior sampling: NUTS via blackjax (optional extra ``invphys[nuts]``).

The log-density is the same as :func:`invphys.fit.sample`'s (unconstrained space, priors
and the transform's log-Jacobian included, NaN → −∞); step size and a diagonal inverse mass
matrix are tuned per chain with ``blackjax.window_adaptation``, then ``num_samples`` NUTS
draws are taken. All chains run in one ``jit(vmap(...))`` program.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, cast

import jax
import jax.numpy as jnp
import numpy as np

from ..internal._validation import require_x64
from ._params import Param
from ._sample import (
    SampleResult,
    build_result,
    initial_positions,
    make_logdensity,
    resolve_model,
)

if TYPE_CHECKING:
    from blackjax.mcmc.hmc import HMCState
    from blackjax.mcmc.nuts import NUTSInfo

__all__ = ["forward_gradient", "sample_nuts"]


def _import_blackjax():
    try:
        import blackjax
    except ImportError as e:  # pragma: no cover - exercised by monkeypatching sys.modules
        raise ImportError(
            "sample_nuts needs blackjax, an optional dependency of invphys: "
            'pip install "invphys[nuts]"'
        ) from e
    return blackjax


def forward_gradient(fn: Callable[[jax.Array], jax.Array]) -> Callable[[jax.Array], jax.Array]:
    """``fn`` whose reverse-mode derivative is computed in forward mode.

    Parameters
    ----------
    fn
        A scalar function of one vector, ``fn(z) -> ()``, JAX-traceable (forward-mode
        differentiable).

    Returns
    -------
    The same function wrapped in a :func:`jax.custom_vjp`: ``jax.grad`` and
    ``jax.value_and_grad`` of it evaluate ``fn`` and its gradient in one
    ``jax.jacfwd`` pass (``len(z)`` tangent directions, vectorised), then scale the
    gradient by the cotangent. Not differentiable twice in reverse mode.
    """

    def value_and_gradient(z):
        grad, value = jax.jacfwd(lambda x: (fn(x), fn(x)), has_aux=True)(z)
        return value, grad

    @jax.custom_vjp
    def wrapped(z):
        return fn(z)

    def fwd(z):
        value, grad = value_and_gradient(z)
        return value, grad

    def bwd(grad, cotangent):
        return (cotangent * grad,)

    wrapped.defvjp(fwd, bwd)
    return wrapped


def sample_nuts(
    log_prob,
    init,
    *,
    params: Mapping[str, Param] | None = None,
    args: Sequence[Any] = (),
    num_warmup: int = 1000,
    num_samples: int = 1000,
    chains: int = 4,
    thin: int = 1,
    seed: int = 0,
    includes_prior: bool = False,
    target_accept: float = 0.8,
    init_scale: float = 0.1,
    autodiff: str = "reverse",
    dense_mass: bool = False,
) -> SampleResult:
    """Sample a posterior with the No-U-Turn Sampler (blackjax), several chains at once.

    Parameters
    ----------
    log_prob, init, params, args, includes_prior, init_scale
        As for :func:`invphys.fit.sample` (``log_prob`` must be differentiable with
        ``jax.grad``): a function, or a problem object such as a
        :class:`~invphys.fit.Problem` (its ``.log_likelihood`` and ``.params``), with
        starting values such as :attr:`~invphys.fit.ProblemFit.values`; ``init``
        per-walker arrays have shape ``(chains,)``.
    num_warmup
        Window-adaptation steps per chain (step size and diagonal mass matrix); discarded.
    num_samples
        Kept draws per chain.
    chains
        Independent chains (≥ 2; R-hat compares them).
    thin
        Keep every ``thin``-th draw for the summaries and diagnostics (``chain`` keeps
        every draw).
    seed
        Seeds the starting points and the JAX PRNG key.
    target_accept
        Target mean acceptance probability of the adaptation. [1]
    dense_mass
        Adapt a dense inverse mass matrix (the posterior covariance of the warm-up's slow
        windows) instead of a diagonal one: for strongly correlated posteriors.
    autodiff
        How the log-density's gradient is taken: ``"reverse"`` (``jax.grad``) or
        ``"forward"`` (``jax.jacfwd``, one pass per free parameter, behind a
        ``jax.custom_vjp`` so blackjax's ``value_and_grad`` uses it). Forward mode is for
        log-densities with few parameters that reverse mode differentiates slowly or not
        at all (a ``lax.while_loop`` outside a custom derivative). On the state-space
        demo's log-posterior (:class:`~invphys.fit.StateSpaceProblem`, eight parameters)
        the two agree to 4e-15 and cost about the same (2.6 ms forward, 3.0 ms reverse,
        load 4).

    Returns
    -------
    :class:`~invphys.fit.SampleResult` (``sampler="nuts"``); ``chain`` has shape
    ``(num_samples, chains, n_free)``, ``diagnostics.acceptance_fraction`` is each chain's
    mean acceptance probability, and divergent transitions are counted in ``warnings``.

    Raises
    ------
    ImportError
        When blackjax is not installed (``pip install "invphys[nuts]"``).

    Examples
    --------
    >>> from invphys.fit import Param
    >>> post = sample_nuts(lambda v: -0.5 * ((v["x"] - 1.0) / 0.5) ** 2, {"x": 0.0},
    ...                    params={"x": Param(0.0)}, num_warmup=300, num_samples=500)
    >>> abs(post.values["x"] - 1.0) < 0.1
    True
    """
    blackjax = _import_blackjax()
    from blackjax.adaptation.base import get_filter_adapt_info_fn

    require_x64("invphys.fit.sample_nuts")
    space, fn, includes_prior = resolve_model(log_prob, params, includes_prior)
    for name, v, lo in (
        ("chains", chains, 2),
        ("num_samples", num_samples, 2),
        ("num_warmup", num_warmup, 0),
        ("thin", thin, 1),
    ):
        if int(v) != v or v < lo:
            raise ValueError(f"{name} must be an integer ≥ {lo}; got {v!r}")
    if autodiff not in ("reverse", "forward"):
        raise ValueError(f"autodiff must be 'reverse' or 'forward'; got {autodiff!r}")
    chains, num_samples, num_warmup = int(chains), int(num_samples), int(num_warmup)
    thin = int(thin)
    base = make_logdensity(space, fn, includes_prior)
    args = tuple(args)

    def finite(z):
        v = base(z, args)
        return jnp.where(jnp.isnan(v), -jnp.inf, v)

    logdensity = finite if autodiff == "reverse" else forward_gradient(finite)

    rng = np.random.default_rng(seed)
    z0, warn = initial_positions(space, init, (chains,), rng, init_scale)
    lp0 = np.asarray(jax.jit(jax.vmap(logdensity))(jnp.asarray(z0)))
    if not np.all(np.isfinite(lp0)):
        raise ValueError(
            f"log_prob is -inf or NaN at {int(np.sum(~np.isfinite(lp0)))} of {chains} chain "
            "starting points; NUTS needs every chain to start where the density is finite "
            "(start from a least-squares fit or move the starting values)"
        )
    warmup = blackjax.window_adaptation(
        blackjax.nuts,
        logdensity,
        is_mass_matrix_diagonal=not dense_mass,
        target_acceptance_rate=float(target_accept),
        adaptation_info_fn=get_filter_adapt_info_fn(),
    )

    def one_chain(key, z):
        kw, ks = jax.random.split(key)
        # blackjax's RunFn protocol leaves out window_adaptation's num_steps argument
        (state, parameters), _ = warmup.run(kw, z, num_steps=num_warmup)  # pyright: ignore[reportCallIssue]
        kernel = blackjax.nuts(logdensity, **parameters).step

        def body(st, k):
            # blackjax types step() as returning bare NamedTuples; NUTS's are these
            st, info = cast("tuple[HMCState, NUTSInfo]", kernel(k, st))
            return st, (st.position, st.logdensity, info.acceptance_rate, info.is_divergent)

        _, out = jax.lax.scan(body, state, jax.random.split(ks, num_samples))
        return out

    keys = jax.random.split(jax.random.key(int(seed)), chains)
    pos, lp, acc, div = jax.jit(jax.vmap(one_chain))(keys, jnp.asarray(z0))
    chain_z = np.swapaxes(np.asarray(pos), 0, 1)  # (num_samples, chains, d)
    n_div = int(np.sum(np.asarray(div)))
    if n_div:
        warn.append(
            f"{n_div} of {chains * num_samples} NUTS transitions diverged: the posterior has "
            "regions of high curvature the step size cannot follow; re-parameterise, or raise "
            "target_accept (e.g. 0.95)"
        )
    return build_result(
        space=space,
        chain_z=chain_z,
        log_prob=np.swapaxes(np.asarray(lp), 0, 1),
        groups=chains,
        burn=0,
        thin=thin,
        acceptance_fraction=np.asarray(acc).mean(axis=1),
        sampler="nuts",
        settings={
            "chains": chains,
            "num_warmup": num_warmup,
            "num_samples": num_samples,
            "steps": num_samples,
            "seed": int(seed),
            "target_accept": float(target_accept),
            "includes_prior": includes_prior,
            "init_scale": float(init_scale),
            "divergences": n_div,
            "autodiff": autodiff,
            "dense_mass": bool(dense_mass),
        },
        warn=warn,
        n_nan=0,
    )
