"""The bootstrap particle filter against the exact likelihood of a linear-Gaussian model.

For x_k = a x_{k-1} + b_k + w_k, y_k = c x_k + d + v_k the observations are jointly normal;
their exact log-density is computed here with scipy from the mean and covariance written
out in closed form (the process-noise variance of an Ornstein-Uhlenbeck state re-derived:
q² τ (1 − e^{−2Δt/τ})/2 with a = e^{−Δt/τ}), steps with a missing observation left out.
The particle filter must equal it within its Monte-Carlo error over several seeds.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import stats

from invphys.fit._kalman import kalman_filter
from invphys.fit._particle import bootstrap_particle_filter, systematic_resample

A, C, D, DT, Q, SIGMA, M0, P0 = 0.9, 1.5, 2.0, 600.0, 0.004, 0.3, 1.0, 0.5
N = 40


def _model():
    rng = np.random.default_rng(3)
    b = rng.normal(0.0, 0.5, N)
    tau = -DT / math.log(A)
    qd = Q * Q * tau * (1.0 - math.exp(-2.0 * DT / tau)) / 2.0
    x, ys = rng.normal(M0, math.sqrt(P0)), []
    for k in range(N):
        x = A * x + b[k] + rng.normal(0.0, math.sqrt(qd))
        ys.append(C * x + D + rng.normal(0.0, SIGMA))
    mask = np.ones(N, bool)
    mask[[7, 8, 21]] = False
    return b, qd, np.array(ys), mask


def _exact(b, qd, y, mask) -> float:
    mu = np.empty(N)
    m = M0
    for k in range(N):
        m = A * m + b[k]
        mu[k] = m
    k = np.arange(N)
    cov = np.outer(A ** (k + 1), A ** (k + 1)) * P0
    for j in range(N):  # w_j reaches step k >= j as a^(k-j) w_j
        v = np.where(k >= j, A ** (k - j), 0.0)
        cov += np.outer(v, v) * qd
    ycov = C * C * cov + SIGMA**2 * np.eye(N)
    sel = np.flatnonzero(mask)
    return float(stats.multivariate_normal(C * mu[sel] + D, ycov[np.ix_(sel, sel)]).logpdf(y[sel]))


def _functions(b):
    bj = jnp.asarray(b)

    def transition(x, k):
        return A * x + bj[k]

    def observe(x, k):
        return C * x + D

    return transition, observe


def test_systematic_resampling_keeps_the_expected_counts():
    w = jnp.log(jnp.array([0.5, 0.25, 0.125, 0.125]))
    counts = np.bincount(np.asarray(systematic_resample(jax.random.PRNGKey(0), w)), minlength=4)
    # systematic resampling gives each particle floor or ceil of N w_i = (2, 1, ½, ½) copies
    assert counts[0] == 2 and counts[1] == 1 and counts[2] + counts[3] == 1


@pytest.mark.slow  # compiling the vmapped filter: ~40 s on a loaded 2-core CPU
def test_particle_filter_equals_the_exact_likelihood_within_its_mc_error():
    b, qd, y, mask = _model()
    exact = _exact(b, qd, y, mask)
    f, h = _functions(b)
    args = (jnp.array([M0]), jnp.array([[P0]]), jnp.array([Q]), jnp.array([SIGMA**2]))
    data = (jnp.asarray(y)[:, None], jnp.asarray(mask)[:, None], DT)
    kf = kalman_filter(f, h, *args, *data).log_likelihood
    assert float(kf) == pytest.approx(exact, rel=1e-9)  # the model is the filter's

    def pf(key):
        return bootstrap_particle_filter(f, h, *args, *data, key, n_particles=4000)

    keys = jax.random.split(jax.random.PRNGKey(11), 8)
    est = np.asarray(jax.jit(jax.vmap(pf))(keys))
    sd = est.std(ddof=1)
    assert 0.0 < sd < 0.5
    # within 4 standard errors of the mean over seeds, plus the estimator's low bias
    # of about half its variance (Jensen: the likelihood, not its log, is unbiased)
    assert abs(est.mean() - exact) < 4.0 * sd / math.sqrt(len(est)) + 0.5 * sd**2 + 1e-3
