r"""Kalman filtering of a nonlinear state-space model: EKF, UKF, RTS smoother (pure JAX).

The model (continuous-discrete, discretised by the caller's transition):

.. math::
    x_k = f_k(x_{k-1} + d_k) + w_k,\quad w_k \sim N(0, Q_k);\qquad
    y_k = h_k(x_k) + v_k,\quad v_k \sim N(0, \mathrm{diag}(r_k))

with x₋₁ ~ N(m₀, P₀), d_k ~ N(0, diag(g_k)) a covariance inflation applied before step k
(zero except where a series restarts after a gap), Q_k from each state's continuous
intensity (:func:`process_noise_covariance`) and the entries of y_k that are missing
dropped from the update and from the likelihood. The log-likelihood is the prediction-error
decomposition

.. math:: \log L = -\tfrac12 \sum_k \bigl(\log|2\pi S_k| + v_k^\top S_k^{-1} v_k\bigr)

over the observed entries; it is exact for a linear model and the extended (first-order)
or unscented approximation otherwise. Every function is one :func:`jax.lax.scan`,
differentiable end to end and :func:`jax.vmap`-able over parameter sets.

The update is Joseph's form, P⁺ = (I − KH)P(I − KH)ᵀ + K R Kᵀ, symmetric and positive
semi-definite in floating point (Bucy & Joseph 1968). Written here rather than taken from
dynamax (docs/physics.md §10.4): dynamax's nonlinear filters have no missing observations
(a NaN poisons the series), no per-step covariance inflation, and its update is not the
Joseph form; it also pulls in a nightly TensorFlow Probability build.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike

__all__ = [
    "FilterResult",
    "SmootherResult",
    "kalman_filter",
    "process_noise_covariance",
    "rts_smoother",
    "van_loan",
]

_LOG_2PI = 1.8378770664093453
#: Relative jitter added to covariances before a Cholesky factor or a solve (a state with no
#: noise of its own, the algebraic surface temperature, makes P singular at the start).
_JITTER = 1e-12


class FilterResult(NamedTuple):
    """Output of :func:`kalman_filter`; leading axis: the n steps.

    Attributes
    ----------
    log_likelihood
        Σ_k of :attr:`step_log_likelihood`. [log of 1/the data's units]
    step_log_likelihood
        −½(log|2πS_k| + v_kᵀS_k⁻¹v_k) over step k's observed entries (0 where none).
    predicted_mean, predicted_cov
        m_k|k−1, P_k|k−1: the state before step k's data. [state units]
    filtered_mean, filtered_cov
        m_k|k, P_k|k: after step k's data.
    innovation
        v_k = y_k − h(m_k|k−1) (0 where missing). [data units]
    innovation_cov
        S_k (identity rows and columns where missing).
    predicted_observation
        h(m_k|k−1). [data units]
    transition_jacobian
        F_k = ∂f_k/∂x at the previous filtered mean (the RTS smoother's linearisation).
    """

    log_likelihood: Array
    step_log_likelihood: Array
    predicted_mean: Array
    predicted_cov: Array
    filtered_mean: Array
    filtered_cov: Array
    innovation: Array
    innovation_cov: Array
    predicted_observation: Array
    transition_jacobian: Array

    def standardised_innovations(self, mask: ArrayLike) -> Array:
        """v_k,i / √S_k,ii, NaN where missing: the residuals of record. [1]"""
        d = jnp.sqrt(jnp.diagonal(self.innovation_cov, axis1=-2, axis2=-1))
        return jnp.where(jnp.asarray(mask, bool), self.innovation / d, jnp.nan)


class SmootherResult(NamedTuple):
    """Output of :func:`rts_smoother`: m_k|n and P_k|n for every step. [state units]"""

    mean: Array
    cov: Array


def _safe_phi(x):
    """(1 − e^{−x})/x with its limit 1 at x = 0 (gradient-safe double where)."""
    small = jnp.abs(x) < 1e-8
    xs = jnp.where(small, 1.0, x)
    return jnp.where(small, 1.0 - 0.5 * x, -jnp.expm1(-xs) / xs)


def process_noise_covariance(intensity: ArrayLike, decay: ArrayLike, time_step: ArrayLike) -> Array:
    r"""Discretised process-noise variances of independent first-order states.

    Parameters
    ----------
    intensity
        q_i, each state's continuous-time noise intensity (dx = … dt + q dW). [state unit
        s^-½]
    decay
        F_ii, the state's own decay over one step, e^{−Δt/τ} (∂x_k,i/∂x_k−1,i). [1]
    time_step
        Δt. [s]

    Returns
    -------
    Q_d, diagonal: q² τ (1 − e^{−2Δt/τ})/2 = q² Δt (1 − F²)/(−2 ln F). [state unit²]

    Notes
    -----
    The exact variance of an Ornstein–Uhlenbeck state of time constant τ after Δt
    (Van Loan's integral ∫₀^Δt e^{−2s/τ} q² ds; :func:`van_loan` for one state gives the
    same). It tends to q² Δt (a random walk) as F → 1 and to 0 as F → 0, so a state with
    no memory of its own (the surface temperature without heat capacity) gets none.

    Examples
    --------
    >>> round(float(process_noise_covariance(0.01, 1.0, 600.0)), 6)
    0.06
    """
    q = jnp.asarray(intensity, dtype=float)
    F = jnp.abs(jnp.asarray(decay, dtype=float))
    x = -2.0 * jnp.log(jnp.maximum(F, 1e-300))
    return jnp.where(F > 0.0, q * q * jnp.asarray(time_step, dtype=float) * _safe_phi(x), 0.0)


def van_loan(drift: ArrayLike, intensity: ArrayLike, time_step: ArrayLike) -> tuple[Array, Array]:
    r"""Exact discretisation of dx = A x dt + L dW by Van Loan's matrix exponential.

    Parameters
    ----------
    drift
        A, (n, n). [s⁻¹]
    intensity
        Q_c = L Lᵀ, the continuous noise covariance per unit time, (n, n). [unit² s⁻¹]
    time_step
        Δt. [s]

    Returns
    -------
    ``(F, Q_d)`` with F = e^{AΔt} and Q_d = ∫₀^Δt e^{As} Q_c e^{Aᵀs} ds.

    References
    ----------
    .. [1] C. F. Van Loan, "Computing integrals involving the matrix exponential," IEEE
       Trans. Automat. Control, vol. 23, no. 3, pp. 395-404, 1978, doi:10.1109/TAC.1978.1101743.
    """
    A = jnp.asarray(drift, dtype=float)
    Qc = jnp.asarray(intensity, dtype=float)
    n = A.shape[0]
    M = jnp.block([[-A, Qc], [jnp.zeros((n, n)), A.T]]) * jnp.asarray(time_step, dtype=float)
    E = jax.scipy.linalg.expm(M)
    F = E[n:, n:].T
    return F, F @ E[:n, n:]


def _sym(P):
    return 0.5 * (P + jnp.swapaxes(P, -1, -2))


def _jitter(P):
    n = P.shape[-1]
    scale = jnp.trace(P) / n
    return P + (_JITTER * scale + 1e-300) * jnp.eye(n)


def _sigma_points(m, P, alpha, beta, kappa):
    """Merwe's scaled sigma points and their mean and covariance weights."""
    n = m.shape[0]
    lam = alpha**2 * (n + kappa) - n
    L = jnp.linalg.cholesky(_jitter(_sym(P)))
    cols = jnp.sqrt(n + lam) * L.T
    pts = jnp.concatenate([m[None, :], m[None, :] + cols, m[None, :] - cols])
    wm = jnp.full((2 * n + 1,), 0.5 / (n + lam)).at[0].set(lam / (n + lam))
    wc = wm.at[0].add(1.0 - alpha**2 + beta)
    return pts, wm, wc


def _jacobian_and_value(fn, x, k):
    """(∂fn/∂x, fn(x)) in one forward-mode pass."""
    return jax.jacfwd(lambda xx: (fn(xx, k), fn(xx, k)), has_aux=True)(x)


def _update(m, P, y, yhat, H_cross, S_model, r, mask, joseph_H):
    """The measurement update on the observed entries; returns (m⁺, P⁺, v, S, ll).

    ``H_cross`` is P Hᵀ (EKF) or the sigma points' cross-covariance (UKF); ``S_model`` is
    H P Hᵀ (or its sigma-point estimate) before the measurement noise; ``joseph_H``: the
    Jacobian H for Joseph's form, or ``None`` (UKF: P − K S Kᵀ).
    """
    mk = jnp.asarray(mask, bool)
    mf = mk.astype(P.dtype)
    v = jnp.where(mk, y - yhat, 0.0)
    outer = mf[:, None] * mf[None, :]
    S = S_model * outer + jnp.diag(jnp.where(mk, r, 1.0))
    C = H_cross * mf[None, :]
    L = jnp.linalg.cholesky(_sym(S))
    K = jax.scipy.linalg.cho_solve((L, True), C.T).T
    m_new = m + K @ v
    if joseph_H is None:
        P_new = P - K @ S @ K.T
    else:
        IKH = jnp.eye(P.shape[0]) - K @ (joseph_H * mf[:, None])
        P_new = IKH @ P @ IKH.T + (K * jnp.where(mk, r, 0.0)[None, :]) @ K.T
    w = jax.scipy.linalg.solve_triangular(L, v, lower=True)
    logdet = 2.0 * jnp.sum(jnp.log(jnp.diagonal(L)))
    ll = -0.5 * (jnp.sum(mf) * _LOG_2PI + logdet + w @ w)
    return m_new, _sym(P_new), v, S, ll


def kalman_filter(
    transition: Callable[[Array, Array], Array],
    observe: Callable[[Array, Array], Array],
    initial_mean: ArrayLike,
    initial_cov: ArrayLike,
    intensity: ArrayLike,
    measurement_variance: ArrayLike,
    observations: ArrayLike,
    mask: ArrayLike,
    time_step: ArrayLike,
    *,
    inflation: ArrayLike | None = None,
    method: str = "ekf",
    ukf_alpha: float = 1.0,
    ukf_beta: float = 0.0,
    ukf_kappa: float = 0.0,
) -> FilterResult:
    r"""Run the extended or unscented Kalman filter (module docstring).

    Parameters
    ----------
    transition
        ``f(x, k) -> x_next``: the state after step k (an int array) from the state
        before it. JAX-traceable. [state units]
    observe
        ``h(x, k) -> y``: step k's noise-free observations, shape (p,). [data units]
    initial_mean, initial_cov
        m₀ (n,) and P₀ (n, n) of the state before step 0.
    intensity
        q (n,): each state's continuous process-noise intensity (0 for none). [state unit
        s^-½]
    measurement_variance
        r, (p,) or (steps, p): white measurement-noise variances. [data unit²]
    observations
        y, (steps, p); any value where missing.
    mask
        (steps, p) booleans: the entries observed.
    time_step
        Δt. [s]
    inflation
        (steps, n): variance added to the filtered state before step k's transition (a
        restart after a gap); default none. [state unit²]
    method
        ``"ekf"`` (Jacobians by forward-mode autodiff) or ``"ukf"`` (Merwe's scaled
        sigma points; ``ukf_alpha``, ``ukf_beta``, ``ukf_kappa``).

    Returns
    -------
    :class:`FilterResult`.

    Notes
    -----
    The process noise of step k is :func:`process_noise_covariance` with each state's
    decay F_k,ii of the transition linearised at the previous filtered mean (both
    methods). For a linear model both methods are exact and agree to rounding.
    """
    if method not in ("ekf", "ukf"):
        raise ValueError(f"method must be 'ekf' or 'ukf'; got {method!r}")
    y = jnp.asarray(observations, dtype=float)
    msk = jnp.asarray(mask, bool)
    n_steps = y.shape[0]
    m0 = jnp.asarray(initial_mean, dtype=float)
    nx = m0.shape[0]
    q = jnp.broadcast_to(jnp.asarray(intensity, dtype=float), (nx,))
    r = jnp.broadcast_to(jnp.asarray(measurement_variance, dtype=float), y.shape)
    g = (
        jnp.zeros((n_steps, nx))
        if inflation is None
        else jnp.broadcast_to(jnp.asarray(inflation, dtype=float), (n_steps, nx))
    )
    dt = jnp.asarray(time_step, dtype=float)
    ks = jnp.arange(n_steps)
    ukf = (ukf_alpha, ukf_beta, ukf_kappa)

    def step(carry, inp):
        m, P = carry
        k, yk, mk, rk, gk = inp
        P = P + jnp.diag(gk)
        F, fm = _jacobian_and_value(transition, m, k)
        Q = jnp.diag(process_noise_covariance(q, jnp.diagonal(F), dt))
        if method == "ekf":
            m_pred = fm
            P_pred = _sym(F @ P @ F.T + Q)
            H, yhat = _jacobian_and_value(observe, m_pred, k)
            upd = _update(m_pred, P_pred, yk, yhat, P_pred @ H.T, H @ P_pred @ H.T, rk, mk, H)
        else:
            pts, wm, wc = _sigma_points(m, P, *ukf)
            fx = jax.vmap(transition, in_axes=(0, None))(pts, k)
            m_pred = wm @ fx
            dx = fx - m_pred[None, :]
            P_pred = _sym((dx * wc[:, None]).T @ dx + Q)
            pts, wm, wc = _sigma_points(m_pred, P_pred, *ukf)
            hy = jax.vmap(observe, in_axes=(0, None))(pts, k)
            yhat = wm @ hy
            dy = hy - yhat[None, :]
            dxp = pts - m_pred[None, :]
            cross = (dxp * wc[:, None]).T @ dy
            upd = _update(m_pred, P_pred, yk, yhat, cross, (dy * wc[:, None]).T @ dy, rk, mk, None)
        m_f, P_f, v, S, ll = upd
        out = (ll, m_pred, P_pred, m_f, P_f, v, S, yhat, F)
        return (m_f, P_f), out

    carry0 = (m0, _sym(jnp.asarray(initial_cov, dtype=float)))
    _, outs = jax.lax.scan(step, carry0, (ks, y, msk, r, g))
    ll = outs[0]
    return FilterResult(jnp.sum(ll), *outs)


def rts_smoother(result: FilterResult) -> SmootherResult:
    r"""Rauch–Tung–Striebel smoothing of a :func:`kalman_filter` run.

    Parameters
    ----------
    result
        The filter's output.

    Returns
    -------
    :class:`SmootherResult`: m_k|n, P_k|n.

    Notes
    -----
    G_k = P_k|k F_k+1ᵀ P_k+1|k⁻¹; m_k|n = m_k|k + G_k (m_k+1|n − m_k+1|k);
    P_k|n = P_k|k + G_k (P_k+1|n − P_k+1|k) G_kᵀ, with F_k+1 the filter's linearisation
    (exact for a linear model; first order for a nonlinear one, UKF runs included). A
    covariance inflation before step k+1 is independent of x_k, so the cross-covariance
    stays P_k|k F_k+1ᵀ.
    Rauch, Tung & Striebel, AIAA J. 3(8), 1445-1450, 1965, doi:10.2514/3.3166.
    """
    mf, Pf = result.filtered_mean, result.filtered_cov

    def back(carry, inp):
        ms, Ps = carry
        m, P, m_pred, P_pred, F = inp
        cross = P @ F.T
        G = jnp.linalg.solve(_jitter(P_pred), cross.T).T
        m_s = m + G @ (ms - m_pred)
        P_s = _sym(P + G @ (Ps - P_pred) @ G.T)
        return (m_s, P_s), (m_s, P_s)

    inputs = (
        mf[:-1],
        Pf[:-1],
        result.predicted_mean[1:],
        result.predicted_cov[1:],
        result.transition_jacobian[1:],
    )
    _, (ms, Ps) = jax.lax.scan(back, (mf[-1], Pf[-1]), inputs, reverse=True)
    return SmootherResult(jnp.concatenate([ms, mf[-1:]]), jnp.concatenate([Ps, Pf[-1:]]))
