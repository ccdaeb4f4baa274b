r"""A bootstrap particle filter: a Monte-Carlo check of the Kalman filter's log-likelihood.

The extended Kalman filter's log-likelihood (:func:`~invphys.fit._kalman.kalman_filter`) is
exact for a linear-Gaussian model and an approximation otherwise (it linearises the model
about its prediction at every step). The bootstrap particle filter of Gordon, Salmond &
Smith (1993) estimates the same model's likelihood without linearising: N particles drawn
from the initial state, each propagated through the transition with its own process
noise, weighted by the measurement density of each step's observations and resampled
(systematic resampling, every step). The estimate

.. math:: \log \hat L = \sum_k \log \frac1N \sum_i p(y_k \mid x_k^{(i)})

is unbiased for L (not for log L: it is low by about half its variance) and consistent as
N → ∞; its Monte-Carlo sd is measured over seeds.

The stochastic model is the one the Kalman filter assumes (its module docstring): x₋₁ ~
N(m₀, P₀); before step k the state gets the gap inflation d_k ~ N(0, diag g_k); x_k =
f_k(x_{k−1} + d_k) + w_k with w_k ~ N(0, Q_k), Q_k the diagonal
:func:`~invphys.fit._kalman.process_noise_covariance` of each state's intensity and its own
decay ∂f_k,i/∂x_i (evaluated at the particle, where the filter evaluates it at its mean);
y_k = h_k(x_k) + v_k, v_k ~ N(0, diag r_k), missing entries left out. One
:func:`jax.lax.scan` over the steps, the particles vectorised with :func:`jax.vmap`.

References
----------
.. [1] N. J. Gordon, D. J. Salmond and A. F. M. Smith, "Novel approach to
   nonlinear/non-Gaussian Bayesian state estimation," IEE Proc. F, vol. 140, no. 2,
   pp. 107-113, 1993, doi:10.1049/ip-f-2.1993.0015.
.. [2] A. Doucet and A. M. Johansen, "A tutorial on particle filtering and smoothing:
   fifteen years later," in The Oxford Handbook of Nonlinear Filtering, 2011 (systematic
   resampling, §3.4).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import jax
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike

from ._kalman import process_noise_covariance

__all__ = ["bootstrap_particle_filter", "particle_log_likelihood", "systematic_resample"]

_LOG_2PI = 1.8378770664093453


def systematic_resample(key: Array, log_weights: Array) -> Array:
    """Indices of N particles drawn by systematic resampling from normalised-or-not
    ``log_weights`` (N,): one uniform u, the points (u + i)/N, i = 0…N−1, located in
    the weights' cumulative sum."""
    n = log_weights.shape[0]
    w = jnp.exp(log_weights - jax.scipy.special.logsumexp(log_weights))
    cdf = jnp.cumsum(w)
    u = (jax.random.uniform(key) + jnp.arange(n)) / n
    return jnp.clip(jnp.searchsorted(cdf, u * cdf[-1]), 0, n - 1)


def bootstrap_particle_filter(
    transition: Callable[[Array, Array], Array],
    observe: Callable[[Array, Array], Array],
    initial_mean: ArrayLike,
    initial_cov: ArrayLike,
    intensity: ArrayLike,
    measurement_variance: ArrayLike,
    observations: ArrayLike,
    mask: ArrayLike,
    time_step: ArrayLike,
    key: Array,
    *,
    n_particles: int = 10_000,
    inflation: ArrayLike | None = None,
) -> Array:
    """The bootstrap particle filter's log-likelihood estimate (module docstring).

    The arguments are :func:`~invphys.fit._kalman.kalman_filter`'s (the same model),
    plus ``key`` (a JAX PRNG key) and ``n_particles``.

    Returns
    -------
    log L̂, a scalar. [log of 1/the data's units]
    """
    m0 = jnp.asarray(initial_mean, dtype=float)
    y, msk = jnp.asarray(observations, dtype=float), jnp.asarray(mask, bool)
    shape = (y.shape[0], m0.shape[0])  # (steps, states)
    nx = shape[1]
    q = jnp.broadcast_to(jnp.asarray(intensity, dtype=float), (nx,))
    r = jnp.broadcast_to(jnp.asarray(measurement_variance, dtype=float), y.shape)
    g = (
        jnp.zeros(shape)
        if inflation is None
        else jnp.broadcast_to(jnp.asarray(inflation, dtype=float), shape)
    )
    dt = jnp.asarray(time_step, dtype=float)
    P0 = jnp.asarray(initial_cov, dtype=float)
    L0 = jnp.linalg.cholesky(P0 + 1e-300 * jnp.eye(nx) + 1e-12 * jnp.diag(jnp.diag(P0)))
    key, k0 = jax.random.split(key)
    x0 = m0[None, :] + jax.random.normal(k0, (n_particles, nx)) @ L0.T

    def propagate(x, k, eps):
        F, fx = jax.jacfwd(lambda xx: (transition(xx, k), transition(xx, k)), has_aux=True)(x)
        sd = jnp.sqrt(process_noise_covariance(q, jnp.diagonal(F), dt))
        return fx + sd * eps

    def step(carry, inp):
        x, key = carry
        k, yk, mk, rk, gk = inp
        key, k_gap, k_noise, k_res = jax.random.split(key, 4)
        x = x + jnp.sqrt(gk)[None, :] * jax.random.normal(k_gap, x.shape)
        x = jax.vmap(propagate, in_axes=(0, None, 0))(x, k, jax.random.normal(k_noise, x.shape))
        yhat = jax.vmap(observe, in_axes=(0, None))(x, k)
        rr = jnp.where(mk, rk, 1.0)
        terms = -0.5 * (_LOG_2PI + jnp.log(rr)[None, :] + (yk[None, :] - yhat) ** 2 / rr[None, :])
        logw = jnp.sum(jnp.where(mk[None, :], terms, 0.0), axis=1)
        ll = jax.scipy.special.logsumexp(logw) - jnp.log(n_particles)
        x = x[systematic_resample(k_res, logw)]
        return (x, key), ll

    _, lls = jax.lax.scan(step, (x0, key), (jnp.arange(shape[0]), y, msk, r, g))
    return jnp.sum(lls)


def particle_log_likelihood(
    problem: Any, values: Mapping[str, Any], key: Array, *, n_particles: int = 10_000
) -> Array:
    """The bootstrap particle filter's log-likelihood of a
    :class:`~invphys.fit.StateSpaceProblem` at ``values`` (the model its
    :meth:`~invphys.fit.StateSpaceProblem.filter` runs the Kalman filter on)."""
    ss = problem.state_space(values)
    mean = jnp.asarray(ss.initial_mean, dtype=float)
    sd = jnp.zeros(mean.shape).at[1:].set(problem.initial_state_sd)
    q = jnp.asarray(ss.intensity, dtype=float)
    variances = jnp.stack([values[f"sigma_{o.name}"] ** 2 for o in problem.observations])
    return bootstrap_particle_filter(
        ss.transition,
        ss.observe,
        mean,
        jnp.diag(sd**2),
        q,
        variances,
        jnp.asarray(problem.y),
        jnp.asarray(problem.mask),
        problem.time_step,
        key,
        n_particles=n_particles,
        inflation=jnp.asarray(problem.gaps)[:, None] * (q**2)[None, :],
    )
