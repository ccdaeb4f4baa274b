"""The Kalman filter core on linear-Gaussian models, against independent exact computations.

The exact likelihood is built here from the model's definition alone: the joint covariance
of all states by the recursion Cov(x_k, x_j) = A^{k−j} Var(x_j), then the observed entries'
multivariate normal density (scipy). The smoother is checked against the exact conditional
mean and covariance of the states given all observations from the same joint Gaussian.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.stats import multivariate_normal

from invphys.fit._kalman import (
    kalman_filter,
    process_noise_covariance,
    rts_smoother,
    van_loan,
)

jax.config.update("jax_enable_x64", True)

DT = 300.0
N = 40


def _model(seed=0):
    rng = np.random.default_rng(seed)
    A = np.array([[0.9, 0.05], [0.08, 0.97]])
    b = rng.normal(0.0, 0.3, (N, 2))
    C = np.array([[1.0, 0.0], [0.4, 0.7], [0.0, 2.0]])
    d = rng.normal(0.0, 1.0, (N, 3))
    r = np.array([0.2, 0.5, 0.1])
    q = np.array([0.02, 0.01])
    m0 = np.array([1.0, -0.5])
    P0 = np.array([[0.3, 0.05], [0.05, 0.2]])
    y = rng.normal(0.0, 1.0, (N, 3))
    mask = rng.random((N, 3)) > 0.25
    mask[5] = False  # a step with no observation at all
    return A, b, C, d, r, q, m0, P0, y, mask


def _fns(A, b, C, d):
    A, b, C, d = (jnp.asarray(x) for x in (A, b, C, d))
    return (lambda x, k: A @ x + b[k]), (lambda x, k: C @ x + d[k])


def _joint(A, b, C, d, r, Qd, m0, P0, inflation=None):
    """Mean and covariance of (x_0..x_{N-1}) and of (y_0..y_{N-1}), exactly."""
    nx = A.shape[0]
    g = np.zeros((N, nx)) if inflation is None else inflation
    means, vars_ = [], []
    m, P = m0, P0
    for k in range(N):
        m = A @ m + b[k]
        P = A @ (P + np.diag(g[k])) @ A.T + Qd
        means.append(m)
        vars_.append(P)
    Sx = np.zeros((N * nx, N * nx))
    for k in range(N):
        for j in range(k + 1):
            c = np.linalg.matrix_power(A, k - j) @ vars_[j]
            Sx[k * nx : (k + 1) * nx, j * nx : (j + 1) * nx] = c
            Sx[j * nx : (j + 1) * nx, k * nx : (k + 1) * nx] = c.T
    mx = np.concatenate(means)
    Cb = np.kron(np.eye(N), C)
    my = Cb @ mx + d.ravel()
    Sy = Cb @ Sx @ Cb.T + np.diag(np.tile(r, N))
    return mx, Sx, my, Sy, Cb


def _exact_loglik(model):
    A, b, C, d, r, q, m0, P0, y, mask = model
    Qd = np.diag(q**2 * DT * (1 - np.diag(A) ** 2) / (-2 * np.log(np.diag(A))))
    _, _, my, Sy, _ = _joint(A, b, C, d, r, Qd, m0, P0)
    sel = mask.ravel()
    return multivariate_normal(my[sel], Sy[np.ix_(sel, sel)]).logpdf(y.ravel()[sel])


def _run(model, method="ekf", q=None):
    A, b, C, d, r, q0, m0, P0, y, mask = model
    f, h = _fns(A, b, C, d)
    return kalman_filter(f, h, m0, P0, q0 if q is None else q, r, y, mask, DT, method=method)


def test_one_node_process_noise_equals_van_loan():
    tau, q = 7200.0, 0.013
    F, Qd = van_loan(np.array([[-1.0 / tau]]), np.array([[q * q]]), DT)
    assert float(F[0, 0]) == pytest.approx(np.exp(-DT / tau), rel=1e-13)
    closed = q * q * tau * (1 - np.exp(-2 * DT / tau)) / 2
    assert float(Qd[0, 0]) == pytest.approx(closed, rel=1e-12)
    assert float(process_noise_covariance(q, F[0, 0], DT)) == pytest.approx(closed, rel=1e-12)
    # the random-walk limit and a state with no memory
    assert float(process_noise_covariance(q, 1.0, DT)) == pytest.approx(q * q * DT, rel=1e-14)
    assert float(process_noise_covariance(q, 0.0, DT)) == 0.0


def test_linear_loglik_equals_exact_multivariate_normal():
    model = _model()
    ll = float(_run(model).log_likelihood)
    assert ll == pytest.approx(_exact_loglik(model), rel=1e-8)


def test_inflation_before_a_step_equals_the_exact_likelihood():
    """A restart after a gap: variance added to the state before step 20."""
    A, b, C, d, r, q, m0, P0, y, mask = _model(6)
    g = np.zeros((N, 2))
    g[20] = [0.4, 0.1]
    Qd = np.diag(q**2 * DT * (1 - np.diag(A) ** 2) / (-2 * np.log(np.diag(A))))
    _, _, my, Sy, _ = _joint(A, b, C, d, r, Qd, m0, P0, g)
    sel = mask.ravel()
    exact = multivariate_normal(my[sel], Sy[np.ix_(sel, sel)]).logpdf(y.ravel()[sel])
    f, h = _fns(A, b, C, d)
    ll = kalman_filter(f, h, m0, P0, q, r, y, mask, DT, inflation=g).log_likelihood
    assert float(ll) == pytest.approx(exact, rel=1e-8)


def test_ukf_equals_kf_on_a_linear_model():
    model = _model(1)
    kf, uk = _run(model), _run(model, "ukf")
    assert float(uk.log_likelihood) == pytest.approx(float(kf.log_likelihood), rel=1e-10)
    np.testing.assert_allclose(uk.filtered_mean, kf.filtered_mean, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(uk.filtered_cov, kf.filtered_cov, rtol=1e-9, atol=1e-12)


def test_smoother_equals_exact_conditional_distribution():
    model = _model(2)
    A, b, C, d, r, q, m0, P0, y, mask = model
    Qd = np.diag(q**2 * DT * (1 - np.diag(A) ** 2) / (-2 * np.log(np.diag(A))))
    mx, Sx, my, Sy, Cb = _joint(A, b, C, d, r, Qd, m0, P0)
    sel = mask.ravel()
    cxy = (Sx @ Cb.T)[:, sel]
    gain = np.linalg.solve(Sy[np.ix_(sel, sel)], cxy.T).T
    mean = mx + gain @ (y.ravel()[sel] - my[sel])
    cov = Sx - gain @ cxy.T
    sm = rts_smoother(_run(model))
    np.testing.assert_allclose(np.asarray(sm.mean).ravel(), mean, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(
        np.asarray(sm.cov)[:, [0, 1], [0, 1]].ravel(),
        np.diag(cov),
        rtol=1e-8,
        atol=1e-12,
    )


def test_gradient_matches_finite_differences():
    model = _model(3)
    A, b, C, d, r, q, m0, P0, y, mask = model

    def ll(theta):
        a11, log_q0, log_r0 = theta
        Am = jnp.asarray(A).at[0, 0].set(a11)
        f, h = _fns(Am, b, C, d)
        qq = jnp.asarray(q).at[0].set(jnp.exp(log_q0))
        rr = jnp.asarray(r).at[0].set(jnp.exp(log_r0))
        return kalman_filter(f, h, m0, P0, qq, rr, y, mask, DT).log_likelihood

    ll = jax.jit(ll)
    theta = jnp.array([0.9, np.log(0.02), np.log(0.2)])
    grad = np.asarray(jax.jit(jax.grad(ll))(theta))
    for i in range(3):
        e = np.zeros(3)
        e[i] = 1e-6
        fd = (float(ll(theta + e)) - float(ll(theta - e))) / 2e-6
        assert grad[i] == pytest.approx(fd, rel=1e-6, abs=1e-6)


def test_vmap_over_64_parameter_sets_equals_single_calls():
    model = _model(4)
    rng = np.random.default_rng(5)
    qs = np.abs(rng.normal(0.02, 0.01, (64, 2))) + 1e-3
    one = jax.jit(lambda qq: _run(model, q=qq).log_likelihood)
    batched = jax.jit(jax.vmap(one))(jnp.asarray(qs))
    single = np.array([float(one(jnp.asarray(qq))) for qq in qs])
    np.testing.assert_allclose(np.asarray(batched), single, rtol=1e-12, atol=0)
