"""The nested Laplace over one hyperparameter against brute-force quadrature.

A linear regression y_i = a + b x_i + N(0, e^{2t}) with flat priors on a and b and
t ~ N(0, 2²): given t the posterior of (a, b) is exactly Gaussian, so the marginal of t is
∝ e^{-(n-2)t} exp(−RSS/(2e^{2t})) N(t; 0, 2²) in closed form and the marginal of a is the
continuous mixture ∫ N(a; â, e^{2t}(XᵀX)⁻¹_aa) p(t | y) dt. Both are integrated here on a
fine grid of t with NumPy (no Newton, no finite differences, no node weights), and the
nested Laplace's 90 % intervals (eight nodes, one Laplace sd apart) must agree with the
quadrature's 5 % and 95 % quantiles to a small fraction of the interval's width.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from scipy.stats import norm

from invphys.fit._statespace import hessian, nested_laplace

jax.config.update("jax_enable_x64", True)

_rng = np.random.default_rng(12)
N = 40
X = np.linspace(-1.0, 1.0, N)
Y = 0.3 + 1.5 * X + 0.4 * _rng.normal(size=N)
T_PRIOR_SD = 2.0


def nlp(z, args=None):
    del args
    a, b, t = z[0], z[1], z[2]
    r = jnp.asarray(Y) - a - b * jnp.asarray(X)
    return N * t + 0.5 * jnp.sum(r * r) * jnp.exp(-2.0 * t) + 0.5 * (t / T_PRIOR_SD) ** 2


def _mode():
    design = np.stack([np.ones(N), X], axis=1)
    coef, rss = np.linalg.lstsq(design, Y, rcond=None)[:2]
    # d/dt [N t + rss/2 e^{-2t} + t²/(2 s²)] = 0, solved by Newton
    t = 0.5 * np.log(rss[0] / N)
    for _ in range(50):
        g = N - rss[0] * np.exp(-2 * t) + t / T_PRIOR_SD**2
        h = 2 * rss[0] * np.exp(-2 * t) + 1 / T_PRIOR_SD**2
        t -= g / h
    return np.array([coef[0], coef[1], t]), design, float(rss[0])


def _quantiles(x, density):
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(x))])
    cdf /= cdf[-1]
    return np.interp([0.05, 0.95], cdf, x)


def _brute_force():
    _, design, rss = _mode()
    coef = np.linalg.lstsq(design, Y, rcond=None)[0]
    xtx_inv = np.linalg.inv(design.T @ design)
    t = np.linspace(-4.0, 2.0, 20001)
    log_p = -(N - 2) * t - 0.5 * rss * np.exp(-2 * t) - 0.5 * (t / T_PRIOR_SD) ** 2
    p_t = np.exp(log_p - log_p.max())
    p_t /= np.trapezoid(p_t, t)
    out = {"t": _quantiles(t, p_t)}
    for i, name in enumerate(("a", "b")):
        grid = np.linspace(coef[i] - 3.0, coef[i] + 3.0, 4001)
        sd = np.exp(t) * np.sqrt(xtx_inv[i, i])
        dens = np.trapezoid(norm.pdf(grid[:, None], coef[i], sd[None, :]) * p_t, t, axis=1)
        out[name] = _quantiles(grid, dens)
    return out


def test_nested_laplace_matches_quadrature_of_a_regression_with_unknown_noise():
    z, _, _ = _mode()
    h = hessian(nlp, z)
    nl = jax.jit(lambda zz, hh: nested_laplace(nlp, zz, hh, 2))(jnp.asarray(z), jnp.asarray(h))
    exact = _brute_force()
    assert np.max(np.asarray(nl.gradient_max)) < 1e-6  # the conditional modes are reached
    for i, name in enumerate(("a", "b", "t")):
        lo, hi = exact[name]
        got = np.array([float(nl.lower[i]), float(nl.upper[i])])
        assert np.all(np.abs(got - [lo, hi]) <= 0.02 * (hi - lo)), (name, got, (lo, hi))


def test_the_joint_laplace_is_too_narrow_where_the_nested_one_is_not():
    """The test above can fail: the joint Laplace's z ± 1.645 sd misses the quadrature's
    interval of a by more than the tolerance (the noise's uncertainty widens a's
    marginal into a Student-like law)."""
    z, _, _ = _mode()
    h = hessian(nlp, z)
    sd = np.sqrt(np.diag(np.linalg.inv(h)))
    lo, hi = _brute_force()["a"]
    laplace = np.array([z[0] - 1.6448536269514722 * sd[0], z[0] + 1.6448536269514722 * sd[0]])
    assert np.max(np.abs(laplace - [lo, hi])) > 0.02 * (hi - lo)
