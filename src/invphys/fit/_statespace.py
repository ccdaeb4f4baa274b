r"""Grey-box state-space inference: the Kalman-filter likelihood, its best fit and Laplace.

A :class:`StateSpaceProblem` joins a state-space model (a function of the parameter values
returning the transition, the observation function, the initial mean and each state's
process-noise intensity: :func:`invphys.scene.state_space` for a scene) with the sensors'
observations and white measurement noise ``sigma_<sensor>``. Its likelihood is the
extended (or unscented) Kalman filter's prediction-error decomposition
(:func:`~invphys.fit._kalman.kalman_filter`).

:func:`fit_state_space` minimises the **full** negative log-posterior,
Σ_k ½(log|2πS_k| + v_kᵀS_k⁻¹v_k) − log prior − log|dx/dz|, by BFGS (optimistix) in the
unconstrained space (least squares on the standardised innovations alone would leave out
the log-determinant, and the process noise would grow without bound). The objective is
the posterior density of the unconstrained vector z (the prior of x(z) times the
transform's Jacobian), because the Laplace approximation is Gaussian in z: its
covariance is the inverse Hessian over **every** free parameter jointly (the physical
ones, the process-noise intensities and the measurement σ's), and 90 % intervals map
z ± 1.645 sd_z through each parameter's monotone transform (so a positive parameter keeps
a positive interval). The reported values are x(z) at z's mode.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from ._kalman import FilterResult, SmootherResult, kalman_filter, rts_smoother
from ._params import LogNormal, Param, ParamSpace
from ._problem import Observation

__all__ = [
    "PROCESS_NOISE_PRIOR",
    "STATE_FILTERS",
    "StateSpaceFit",
    "StateSpaceProblem",
    "fit_state_space",
    "hessian",
    "innovation_diagnostics",
    "smoothed_interior",
    "state_space_series",
]

#: The default prior of every process-noise intensity: log-normal with median
#: 3·10⁻³ K s^-½ (a random walk of 0.9 K per day; 0.07 K stationary sd for a 20-min surface
#: layer) and a factor e² either way at one sd. [K s^-½]
PROCESS_NOISE_PRIOR = LogNormal(math.log(3e-3), 2.0)
_Z90 = 1.6448536269514722
#: The filters of a :class:`StateSpaceProblem` (the run files' ``[model] state_filter``).
STATE_FILTERS = ("ekf", "ukf")


class StateSpaceProblem:
    """A state-space model, the sensors' observations, white measurement noise (module doc).

    Parameters
    ----------
    state_space
        ``state_space(values)`` → an object with ``transition(x, k)``, ``observe(x, k)``
        (every sensor's reading, in the order of ``observations``), ``initial_mean``,
        ``intensity`` (per state, K s^-½) and ``interior_index``
        (:class:`invphys.scene.ThermalStateSpace`).
    params
        Physical parameters and the process-noise intensities, ``{name: Param}``.
    observations
        One :class:`~invphys.fit.Observation` per sensor, on the model's steps; their
        ``noise`` must be ``"white"`` (AR(1) errors and process noise cannot be told apart
        on one series).
    time_step
        Δt. [s]
    gaps
        Per step, the time missing before it (a restart after a driver gap; 0 elsewhere):
        the filtered covariance grows by q² × gap first (each state a random walk over the
        gap). Default none. [s]
    initial_state_sd
        Standard deviation of the conduction state before step 0 (0: known exactly). [K]
    method
        ``"ekf"`` or ``"ukf"``.
    noise_priors
        Optional ``{sigma_<sensor>: Param}`` overriding the default σ specs.
    scales
        Per sensor a data-based σ scale (the prior's median). [the sensor's unit]
    """

    def __init__(
        self,
        state_space: Callable[[Mapping[str, Any]], Any],
        params: Mapping[str, Param],
        observations: list[Observation],
        time_step: float,
        *,
        gaps: np.ndarray | None = None,
        initial_state_sd: float = 0.0,
        method: str = "ekf",
        noise_priors: Mapping[str, Param] | None = None,
        scales: Mapping[str, float] | None = None,
    ):
        if not observations:
            raise ValueError("a problem needs at least one observation")
        ar1 = [o.name for o in observations if o.noise != "white"]
        if ar1:
            raise ValueError(
                f"process noise with AR(1) measurement noise on {', '.join(ar1)}: the two "
                'cannot be told apart on one series; set [sensors.noise] model = "white"'
            )
        if method not in ("ekf", "ukf"):
            raise ValueError(f"method must be 'ekf' or 'ukf'; got {method!r}")
        lengths = {o.values.shape[0] for o in observations}
        if len(lengths) != 1:
            raise ValueError(f"observations have different lengths: {sorted(lengths)}")
        self.state_space = state_space
        self.observations = list(observations)
        self.time_step = float(time_step)
        self.method = method
        self.initial_state_sd = float(initial_state_sd)
        n = lengths.pop()
        self.gaps = np.zeros(n) if gaps is None else np.asarray(gaps, dtype=float)
        self.y = np.stack([o.values for o in observations], axis=1)
        self.mask = np.stack([np.asarray(o.mask, bool) for o in observations], axis=1)
        self.physical_params = dict(params)
        scales = dict(scales or {})
        noise: dict[str, Param] = {}
        for o in observations:
            s0 = o.sigma if o.sigma is not None else max(scales.get(o.name, 1.0), 1e-12)
            noise[f"sigma_{o.name}"] = Param(
                s0, prior=LogNormal(math.log(s0), 2.0), fixed=o.sigma is not None, unit=o.unit
            )
        noise.update(noise_priors or {})
        self.noise_params = noise
        self.params = {**self.physical_params, **noise}

    @property
    def n_data(self) -> int:
        """Number of observed values."""
        return int(self.mask.sum())

    def filter(self, values: Mapping[str, Any]) -> FilterResult:
        """The Kalman filter's run at ``values`` (:class:`~invphys.fit._kalman.FilterResult`)."""
        ss = self.state_space(values)
        m0 = jnp.asarray(ss.initial_mean, dtype=float)
        nx = m0.shape[0]
        sd0 = jnp.zeros((nx,)).at[1:].set(self.initial_state_sd)
        q = jnp.asarray(ss.intensity, dtype=float)
        r = jnp.stack([values[f"sigma_{o.name}"] ** 2 for o in self.observations])
        inflation = jnp.asarray(self.gaps)[:, None] * (q * q)[None, :]
        return kalman_filter(
            ss.transition,
            ss.observe,
            m0,
            jnp.diag(sd0 * sd0),
            q,
            r,
            jnp.asarray(self.y),
            jnp.asarray(self.mask),
            self.time_step,
            inflation=inflation,
            method=self.method,
        )

    def log_likelihood(self, values: Mapping[str, Any]) -> jax.Array:
        """The filter's log-likelihood (−inf where it is not finite)."""
        ll = self.filter(values).log_likelihood
        return jnp.where(jnp.isfinite(ll), ll, -jnp.inf)

    def smooth(self, values: Mapping[str, Any]) -> tuple[FilterResult, SmootherResult]:
        """The filter's run and its RTS smoothing at ``values``."""
        f = self.filter(values)
        return f, rts_smoother(f)

    def one_step_predictive(
        self, values: Mapping[str, Any]
    ) -> tuple[dict[str, jax.Array], dict[str, jax.Array], dict[str, jax.Array]]:
        """Per sensor the one-step predictive terms of the filter's run at ``values``.

        Returns
        -------
        ``(log_density, mean, sd)``, each ``{sensor: (n,)}``: the chain-rule terms of
        log N(v_k; 0, S_k) — with the Cholesky factor L_k of S_k and w_k = L_k⁻¹v_k, sensor
        j's term is −½(log 2π + 2 log L_k,jj + w_k,j²), sensor j given the earlier
        sensors of its step and every earlier step (0 where missing), so that the terms of
        all sensors and steps sum to :meth:`log_likelihood` —; the predicted reading
        h(m_k|k−1); and its marginal predictive sd √S_k,jj. [log of 1/unit; unit; unit]
        """
        f = self.filter(values)
        chol = jnp.linalg.cholesky(f.innovation_cov)
        w = jax.scipy.linalg.solve_triangular(chol, f.innovation[..., None], lower=True)[..., 0]
        diag = jnp.diagonal(chol, axis1=-2, axis2=-1)
        terms = -0.5 * (jnp.log(2.0 * jnp.pi) + 2.0 * jnp.log(diag) + w * w)
        terms = jnp.where(jnp.asarray(self.mask), terms, 0.0)
        sd = jnp.sqrt(jnp.diagonal(f.innovation_cov, axis1=-2, axis2=-1))
        names = [o.name for o in self.observations]
        return (
            {n: terms[:, j] for j, n in enumerate(names)},
            {n: f.predicted_observation[:, j] for j, n in enumerate(names)},
            {n: sd[:, j] for j, n in enumerate(names)},
        )

    def pointwise_log_likelihood(self, values: Mapping[str, Any]) -> dict[str, jax.Array]:
        """Each sensor's log-density terms (:meth:`one_step_predictive`; ArviZ's
        ``log_likelihood`` group). [log of 1/unit]"""
        return self.one_step_predictive(values)[0]

    def predict(self, values: Mapping[str, Any]) -> dict[str, jax.Array]:
        """Each sensor's one-step prediction h(m_k|k−1) (:meth:`one_step_predictive`)."""
        return self.one_step_predictive(values)[1]

    def predictive_sd(self, values: Mapping[str, Any]) -> dict[str, jax.Array]:
        """Each sensor's one-step predictive sd √S_k,jj (:meth:`one_step_predictive`)."""
        return self.one_step_predictive(values)[2]

    def interior_index(self, values: Mapping[str, Any]) -> int:
        """The index of the state reported as the interior temperature."""
        return int(self.state_space(values).interior_index)


@dataclasses.dataclass(frozen=True)
class StateSpaceFit:
    """Result of :func:`fit_state_space`. Immutable; nothing in it prints.

    Attributes
    ----------
    values
        x(ẑ) of every parameter by name, ẑ the mode of the unconstrained posterior
        (module doc). [unit]
    stderr
        Laplace standard deviation (delta method through the transform); NaN for fixed
        parameters or where the Hessian is not positive definite. [unit]
    interval90
        90 % interval, x(z ± 1.645 sd_z), by name. [unit]
    free
        The free parameters, in the order of ``covariance``.
    covariance
        Laplace covariance of the free parameters in their own units (NaN when the
        Hessian is not positive definite).
    log_likelihood
        The filter's log-likelihood at the best fit (the EKF/UKF approximation).
    log_posterior
        Log-likelihood plus log prior there.
    converged
        Whether BFGS met its tolerance within ``max_steps``.
    hessian_ok
        Whether the Hessian of the negative log-posterior was positive definite over every
        free parameter; when not, the parameters at a bound and those loading on its
        flattest directions get NaN and the others the inverse of their sub-block.
    n_steps
        BFGS steps taken.
    unconstrained
        The optimum in the unconstrained space.
    n_data
        Observed values.
    covariance_unconstrained
        The Laplace covariance in the unconstrained space (the inverse Hessian; NaN rows and
        columns for the parameters without an interval), in the order of ``free``.
    """

    values: Mapping[str, float]
    stderr: Mapping[str, float]
    interval90: Mapping[str, tuple[float, float]]
    free: tuple[str, ...]
    covariance: np.ndarray
    log_likelihood: float
    log_posterior: float
    converged: bool
    hessian_ok: bool
    n_steps: int
    unconstrained: np.ndarray
    n_data: int
    covariance_unconstrained: np.ndarray | None = None

    @property
    def aic(self) -> float:
        """−2 log L + 2 × free parameters."""
        return -2.0 * self.log_likelihood + 2.0 * len(self.free)


def _negative_log_posterior(problem: StateSpaceProblem, space: ParamSpace):
    """−log p(z | y) up to a constant: the posterior density **of the unconstrained z**.

    The log prior of x(z) plus the transform's log-Jacobian (:meth:`ParamSpace.log_jacobian`):
    the Laplace approximation is Gaussian in z and its interval is mapped back through x(z),
    so its mode and Hessian must be those of z's density. Without the Jacobian the mode is
    that of the density in x, where a log-normal prior (the process-noise intensities', the
    σ's) has its mode at e^{μ − s²} (e⁻⁴ × the median for s = 2): it pulls the intensity
    down, and every interval that depends on it gets too narrow (docs/validation.md,
    "State-space synthetic checks").
    """

    def nlp(z, args=None):
        del args
        values = space.to_values(z)
        out = -(problem.log_likelihood(values) + space.log_prior(values) + space.log_jacobian(z))
        return jnp.where(jnp.isfinite(out), out, 1e30)

    return nlp


def fit_state_space(
    problem: StateSpaceProblem,
    *,
    max_steps: int = 400,
    rtol: float = 1e-8,
    atol: float = 1e-8,
    start: Mapping[str, float] | None = None,
) -> StateSpaceFit:
    """Best fit (BFGS on the full negative log-posterior) and joint Laplace (module doc).

    Parameters
    ----------
    problem
        The :class:`StateSpaceProblem`.
    max_steps, rtol, atol
        BFGS's step limit and tolerances (optimistix; on the unconstrained vector and the
        objective).
    start
        Starting values (default the ``Param`` values).

    Returns
    -------
    :class:`StateSpaceFit`.
    """
    space = ParamSpace(problem.params)
    nlp = _negative_log_posterior(problem, space)
    z0 = space.z0 if start is None else space.to_unconstrained({**_initial(space), **start})
    solver = optx.BFGS(rtol=rtol, atol=atol)
    # Forward mode: a few parameters through a long scan of nested Jacobians, where it
    # is about 3× faster than reverse mode (docs/validation.md).
    opts = {"autodiff_mode": "fwd"}
    sol = jax.jit(
        lambda z: optx.minimise(nlp, solver, z, max_steps=max_steps, throw=False, options=opts)
    )(z0)
    z = np.asarray(sol.value)
    return _laplace(problem, space, z, hessian(nlp, z), sol)


def hessian(fn: Callable, z: np.ndarray, step: float = 1e-4) -> np.ndarray:
    """Hessian of a scalar ``fn`` at ``z``: central differences of its forward-mode gradient.

    Parameters
    ----------
    fn
        ``fn(z) -> scalar``, JAX-traceable.
    z
        The point (n,).
    step
        The difference step in each coordinate (z is unconstrained, of order 1).

    Returns
    -------
    The symmetrised (n, n) Hessian. Second-order accurate (error ~ step² × the fourth
    derivative); compiling the gradient once costs far less than a nested Jacobian of
    the filter's scan.
    """
    grad = jax.jit(jax.jacfwd(fn))
    z = np.asarray(z, dtype=float)
    n = z.shape[0]
    cols = []
    for i in range(n):
        e = np.zeros(n)
        e[i] = step
        cols.append((np.asarray(grad(z + e)) - np.asarray(grad(z - e))) / (2.0 * step))
    h = np.stack(cols, axis=1)
    return 0.5 * (h + h.T)


def _initial(space: ParamSpace) -> dict[str, float]:
    return {n: float(space.params[n].value) for n in space.free}


def _laplace(problem, space: ParamSpace, z, hess, sol) -> StateSpaceFit:
    """Joint Laplace over the free parameters; those at a bound (or on a direction the
    Hessian does not constrain) get NaN and the rest the inverse of their sub-block."""
    hess = 0.5 * (hess + hess.T)
    values = {k: float(v) for k, v in space.to_values(jnp.asarray(z)).items()}
    at_bound = space.at_bound(values)
    keep = np.array([not at_bound[n] for n in space.free]) & np.all(np.isfinite(hess), axis=1)
    cov_z = np.full(hess.shape, np.nan)
    ok = False
    while keep.any():
        sub = hess[np.ix_(keep, keep)]
        w, v = np.linalg.eigh(sub)
        if w.min() > 1e-10 * max(w.max(), 1e-300):
            cov_z[np.ix_(keep, keep)] = (v / w) @ v.T
            ok = bool(keep.all())
            break
        # drop the parameter that loads most on the flattest direction
        idx = np.flatnonzero(keep)
        keep[idx[int(np.argmax(np.abs(v[:, 0])))]] = False
    sd_z = np.sqrt(np.diag(cov_z))
    jac = np.asarray(jax.jacfwd(lambda zz: space.free_vector(space.to_values(zz)))(z))
    cov = jac @ np.where(np.isfinite(cov_z), cov_z, 0.0) @ jac.T
    cov[~np.isfinite(cov_z)] = np.nan
    stderr = {n: math.nan for n in space.names}
    interval = {n: (math.nan, math.nan) for n in space.names}
    for i, n in enumerate(space.free):
        if not keep[i]:
            continue
        p = space.params[n]
        stderr[n] = float(np.sqrt(cov[i, i]))
        lo = float(p.from_unconstrained(z[i] - _Z90 * sd_z[i]))
        hi = float(p.from_unconstrained(z[i] + _Z90 * sd_z[i]))
        interval[n] = (lo, hi)
    ll = float(problem.log_likelihood(values))
    converged = bool(sol.result == optx.RESULTS.successful)
    return StateSpaceFit(
        values=values,
        stderr=stderr,
        interval90=interval,
        free=space.free,
        covariance=cov,
        log_likelihood=ll,
        log_posterior=ll + float(space.log_prior(values)),
        converged=converged,
        hessian_ok=ok,
        n_steps=int(sol.stats["num_steps"]),
        unconstrained=z,
        n_data=problem.n_data,
        covariance_unconstrained=cov_z,
    )


def smoothed_interior(
    problem: StateSpaceProblem, space: ParamSpace, z: jax.Array, cov_z: jax.Array | None = None
) -> tuple[jax.Array, jax.Array]:
    r"""The smoothed interior temperature and its sd, with the parameters' uncertainty.

    Parameters
    ----------
    problem, space
        The problem and its :class:`~invphys.fit.ParamSpace` (``ParamSpace(problem.params)``).
    z
        The fit's unconstrained optimum (:attr:`StateSpaceFit.unconstrained`).
    cov_z
        Its Laplace covariance in z (the inverse Hessian); ``None``: the plug-in sd only.

    Returns
    -------
    ``(m, sd)``, per step: m_k|n at the optimum and
    sd = √(P_k|n + J_k Σ_z J_kᵀ), J_k = ∂m_k|n/∂z by forward mode: the law of total
    variance, E[Var(T_k | y, θ)] + Var(E[T_k | y, θ]), to first order in θ. The plug-in
    P_k|n alone is conditional on the fitted parameters; it leaves out above all the
    initial interior temperature's uncertainty (known exactly in the filter once fitted),
    and its band covers the true interior far less often than it says
    (docs/validation.md). JAX-traceable (vmap it over replicates). [K]
    """

    def mean_and_var(zz):
        values = space.to_values(zz)
        i = problem.interior_index(values)
        sm = rts_smoother(problem.filter(values))
        return sm.mean[:, i], sm.cov[:, i, i]

    m, var = mean_and_var(z)
    if cov_z is not None:
        jac = jax.jacfwd(lambda zz: mean_and_var(zz)[0])(z)
        var = var + jnp.einsum("ki,ij,kj->k", jac, cov_z, jac)
    return m, jnp.sqrt(jnp.maximum(var, 0.0))


def innovation_diagnostics(standardised: np.ndarray, max_lag: int = 10) -> dict[str, float | int]:
    r"""Whiteness of one sensor's standardised innovations (the residuals of record).

    Parameters
    ----------
    standardised
        v_k/√S_k,ii on the steps, NaN where missing. [1]
    max_lag
        Lags in the Ljung–Box statistic (fewer when the series is short: n/4 at most).

    Returns
    -------
    ``{"n", "mean", "sd", "lag1", "ljung_box_q", "ljung_box_lags", "ljung_box_p"}``: the
    lag-1 autocorrelation and Ljung & Box's Q = n(n+2) Σ_h r_h²/(n − h), χ² with as many
    degrees of freedom as lags. Missing steps are left out (the series is joined across
    them). For a correct model the innovations are white with unit variance.

    References
    ----------
    .. [1] G. M. Ljung and G. E. P. Box, "On a measure of lack of fit in time series
       models," Biometrika, vol. 65, no. 2, pp. 297-303, 1978, doi:10.1093/biomet/65.2.297.
    """
    from scipy.stats import chi2

    e = np.asarray(standardised, dtype=float)
    e = e[np.isfinite(e)]
    n = e.size
    lags = int(max(1, min(max_lag, n // 4)))
    d = e - e.mean()
    c0 = float(d @ d)
    r = np.array([float(d[h:] @ d[:-h]) / c0 for h in range(1, lags + 1)])
    q = float(n * (n + 2) * np.sum(r**2 / (n - np.arange(1, lags + 1))))
    return {
        "n": int(n),
        "mean": float(e.mean()),
        "sd": float(e.std(ddof=1)),
        "lag1": float(r[0]),
        "ljung_box_q": q,
        "ljung_box_lags": lags,
        "ljung_box_p": float(chi2.sf(q, lags)),
    }


def state_space_series(
    problem: StateSpaceProblem, values: Mapping[str, float], fit: StateSpaceFit | None = None
) -> dict:
    """The per-step series a state-space fit reports, at ``values``.

    Parameters
    ----------
    problem, values
        The problem and the parameter values (usually ``fit.values``).
    fit
        The fit, when its Laplace covariance should widen the smoothed band
        (:func:`smoothed_interior`); parameters without an interval count as known.

    Returns
    -------
    dict with ``"<sensor>_predicted"`` (one-step prediction h(m_k|k−1)),
    ``"<sensor>_innovation"`` (standardised; NaN where missing), ``"interior_filtered"`` and
    ``"interior_filtered_sd"`` (m_k|k, the estimate from the data up to step k, given the
    parameters), ``"interior_smoothed"`` and ``"interior_smoothed_sd"`` (m_k|n, from all
    data; with ``fit``, the sd includes the parameters' uncertainty, and
    ``"interior_smoothed_sd_given_parameters"`` is the plug-in P_k|n alone), each of the
    problem's length; and ``"innovation_diagnostics"``: per sensor
    :func:`innovation_diagnostics`. [data units; K]
    """
    v = {k: jnp.asarray(x) for k, x in values.items()}
    f, s = jax.jit(problem.smooth)(v)
    i = problem.interior_index(v)
    z = np.asarray(f.standardised_innovations(problem.mask))
    out: dict[str, Any] = {}
    diag = {}
    for j, o in enumerate(problem.observations):
        out[f"{o.name}_predicted"] = np.asarray(f.predicted_observation[:, j])
        out[f"{o.name}_innovation"] = z[:, j]
        diag[o.name] = innovation_diagnostics(z[:, j])
    out["interior_filtered"] = np.asarray(f.filtered_mean[:, i])
    out["interior_filtered_sd"] = np.sqrt(np.maximum(np.asarray(f.filtered_cov[:, i, i]), 0.0))
    out["interior_smoothed"] = np.asarray(s.mean[:, i])
    out["interior_smoothed_sd"] = np.sqrt(np.maximum(np.asarray(s.cov[:, i, i]), 0.0))
    cov_z = None if fit is None else fit.covariance_unconstrained
    if fit is not None and cov_z is not None and np.isfinite(cov_z).any():
        space = ParamSpace(problem.params)
        known = np.where(np.isfinite(cov_z), cov_z, 0.0)
        _, sd = jax.jit(smoothed_interior, static_argnums=(0, 1))(
            problem, space, jnp.asarray(fit.unconstrained), jnp.asarray(known)
        )
        out["interior_smoothed_sd_given_parameters"] = out["interior_smoothed_sd"]
        out["interior_smoothed_sd"] = np.asarray(sd)
    out["innovation_diagnostics"] = diag
    return out
