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
a positive interval). The reported values are x(z) at z's mode. By default the reported
intervals are instead those of the integrated nested Laplace over the one free
process-noise intensity (:func:`nested_laplace`; ``StateSpaceFit.interval_method``): the
posterior is not Gaussian in q, and the joint Laplace's intervals under-cover
(docs/validation.md, "State-space synthetic checks").
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from ._kalman import FilterResult, SmootherResult, kalman_filter, rts_smoother
from ._params import LogNormal, Param, ParamSpace
from ._problem import Observation

__all__ = [
    "NESTED_NODES",
    "PROCESS_NOISE_PRIOR",
    "STATE_FILTERS",
    "NestedLaplace",
    "StateSpaceFit",
    "StateSpaceProblem",
    "fit_state_space",
    "hessian",
    "innovation_diagnostics",
    "nested_laplace",
    "smoothed_interior",
    "smoothed_interior_nested",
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
    interval_method
        How ``interval90`` was computed: ``"nested_laplace"`` (:func:`nested_laplace` over
        the one free process-noise intensity: the default when there is exactly one and
        the joint Hessian is positive definite) or ``"laplace"`` (z ± 1.645 sd_z of the
        joint Laplace).
    interval90_laplace
        The joint Laplace's 90 % intervals, x(z ± 1.645 sd_z), by name (equal to
        ``interval90`` when ``interval_method`` is ``"laplace"``). [unit]
    nested
        The :class:`NestedLaplace` (NumPy arrays) when ``interval_method`` is
        ``"nested_laplace"``, else ``None``.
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
    interval_method: str = "laplace"
    interval90_laplace: Mapping[str, tuple[float, float]] | None = None
    nested: NestedLaplace | None = None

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
    intervals: str = "nested_laplace",
) -> StateSpaceFit:
    """Best fit (BFGS on the full negative log-posterior), joint Laplace, 90 % intervals.

    Parameters
    ----------
    problem
        The :class:`StateSpaceProblem`.
    max_steps, rtol, atol
        BFGS's step limit and tolerances (optimistix; on the unconstrained vector and the
        objective).
    start
        Starting values (default the ``Param`` values).
    intervals
        ``"nested_laplace"`` (default): the 90 % intervals of the integrated nested Laplace
        over the process-noise intensity (:func:`nested_laplace`) when exactly one is free
        and the joint Hessian is positive definite, else the joint Laplace's;
        ``"laplace"``: the joint Laplace's always. ``stderr`` and ``covariance`` are the
        joint Laplace's either way (the MCMC start and :func:`smoothed_interior` use them).

    Returns
    -------
    :class:`StateSpaceFit` (its ``interval_method`` says which).
    """
    if intervals not in ("nested_laplace", "laplace"):
        raise ValueError(f"intervals must be 'nested_laplace' or 'laplace'; got {intervals!r}")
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
    hess = hessian(nlp, z)
    fit = _laplace(problem, space, z, hess, sol)
    hyper = [i for i, n in enumerate(space.free) if n.startswith("process_noise_")]
    if intervals == "nested_laplace" and len(hyper) == 1 and fit.hessian_ok:
        nl = jax.jit(lambda zz, hh: nested_laplace(nlp, zz, hh, hyper[0]))(
            jnp.asarray(z), jnp.asarray(hess)
        )
        fit = _with_nested(fit, space, NestedLaplace(*(np.asarray(a) for a in nl)))
    return fit


def _with_nested(fit: StateSpaceFit, space: ParamSpace, nl: NestedLaplace) -> StateSpaceFit:
    """``fit`` with the nested Laplace's 90 % intervals (the joint Laplace's kept)."""
    interval = dict(fit.interval90)
    for i, n in enumerate(space.free):
        lo, hi = float(nl.lower[i]), float(nl.upper[i])
        if math.isfinite(lo) and math.isfinite(hi) and math.isfinite(fit.stderr[n]):
            p = space.params[n]
            interval[n] = (float(p.from_unconstrained(lo)), float(p.from_unconstrained(hi)))
    return dataclasses.replace(
        fit,
        interval90=interval,
        interval90_laplace=dict(fit.interval90),
        interval_method="nested_laplace",
        nested=nl,
    )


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


#: The nested Laplace's nodes in the hyperparameter (the process-noise intensity's
#: unconstrained coordinate), in units of its joint Laplace sd about the joint mode:
#: −3 … +4, half an sd apart within −1 … +2 (where the marginal's mode and its steep upper
#: side lie: the maximum of a variance component is biased low, and its log density falls
#: off far faster above than below). [1]
NESTED_NODES = np.array([-3.0, -2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0])


class NestedLaplace(NamedTuple):
    """The integrated nested Laplace over one hyperparameter (:func:`nested_laplace`).

    Attributes
    ----------
    nodes
        The hyperparameter's unconstrained values at the nodes (K,).
    log_density
        The Laplace-approximated log marginal posterior density of the hyperparameter at
        the nodes, up to a constant (K,).
    weights
        The nodes' mixture weights, normalised (K,).
    modes
        Per node the conditional mode of every unconstrained coordinate (K, n) (the
        hyperparameter's own coordinate is the node).
    covariance
        Per node the conditional Laplace covariance in z (K, n, n), zero in the
        hyperparameter's row and column.
    lower, upper
        The 90 % interval of every unconstrained coordinate (n,): the 5 % and 95 %
        quantiles of the mixture Σ_k w_k N(modes_k, covariance_k) for the others, of the
        interpolated marginal density for the hyperparameter.
    gradient_max
        Per node the largest |∂(−log p)/∂θ| before the last Newton step's correction (K,)
        (how well the conditional modes were reached).
    """

    nodes: jax.Array | np.ndarray
    log_density: jax.Array | np.ndarray
    weights: jax.Array | np.ndarray
    modes: jax.Array | np.ndarray
    covariance: jax.Array | np.ndarray
    lower: jax.Array | np.ndarray
    upper: jax.Array | np.ndarray
    gradient_max: jax.Array | np.ndarray


def nested_laplace(
    nlp: Callable,
    z: jax.Array,
    hess: jax.Array,
    index: int,
    args: Any = None,
    *,
    nodes: np.ndarray = NESTED_NODES,
    newton_steps: int = 3,
    step: float = 1e-4,
) -> NestedLaplace:
    r"""Integrated nested Laplace approximation over one hyperparameter (INLA-style).

    The posterior of z = (θ, t), t the hyperparameter's unconstrained coordinate, is
    integrated over t on a grid: at each node t_k the conditional mode θ̂(t_k) (Newton from
    the joint Laplace's linear predictor, the Hessian by central differences of the
    forward gradient) and the conditional Hessian H_k give the Laplace approximation of the
    marginal posterior

    log p̃(t_k | y) = −nlp(θ̂_k, t_k) − ½ log|H_k|  (+ const),

    and the marginal of each θ_i is the mixture Σ_k w_k N(θ̂_k,i, (H_k⁻¹)_ii) with
    w_k ∝ p̃(t_k | y). For t itself the 90 % interval comes from the log density
    interpolated between the nodes (cubic Hermite). Unlike the joint Laplace, this lets
    the other parameters' spread follow the hyperparameter (for a process-noise
    intensity q, the albedo's sd grows with q), and the ½ log|H_k| term integrates the
    other parameters out of t's marginal, as restricted maximum likelihood does for a
    variance component, so that t's interval is not centred on the biased-low maximum.
    JAX-traceable (vmap it over replicates).

    Parameters
    ----------
    nlp
        ``nlp(z, args)`` → −log p(z | y) up to a constant (the objective of the fit).
    z
        The joint mode (n,).
    hess
        The joint Hessian of ``nlp`` there (n, n), positive definite.
    index
        The hyperparameter's position in z (static).
    args
        Passed to ``nlp``.
    nodes
        The nodes in units of t's joint Laplace sd about the mode (static).
    newton_steps
        Newton steps at each node before the last Hessian (static); a last step's
        quadratic correction enters the log density and the mode.
    step
        The central-difference step in z.

    Returns
    -------
    :class:`NestedLaplace`.
    """
    z = jnp.asarray(z, dtype=float)
    n = z.shape[0]
    rest = np.array([i for i in range(n) if i != index])
    hess = 0.5 * (hess + hess.T)
    cov = jnp.linalg.inv(hess)
    sd_t = jnp.sqrt(cov[index, index])
    t_nodes = z[index] + jnp.asarray(nodes, dtype=float) * sd_t
    h_rr = hess[np.ix_(rest, rest)]
    h_rt = hess[rest, index]
    grad = jax.jacfwd(nlp)
    eye = jnp.eye(n)[rest] * step  # (m, n) perturbations of the conditional coordinates

    def full(theta, t):
        return z.at[rest].set(theta).at[index].set(t)

    def grad_and_hessian(theta, t):
        zz = full(theta, t)
        gp = jax.vmap(lambda e: grad(zz + e, args))(eye)[:, rest]
        gm = jax.vmap(lambda e: grad(zz - e, args))(eye)[:, rest]
        h = (gp - gm) / (2.0 * step)
        # the gradient at zz: the mean of the pairs, error O(step²) like the Hessian's
        return 0.5 * (gp + gm).mean(axis=0), 0.5 * (h + h.T)

    slope0 = -jnp.linalg.solve(h_rr, h_rt)  # dθ̂/dt of the joint Gaussian
    alphas = jnp.array([1.0, 0.5, 0.25, 0.1, 0.0])

    def newton(theta, t):
        g, h = grad_and_hessian(theta, t)
        d = jnp.linalg.solve(h, g)
        cand = theta[None, :] - alphas[:, None] * d[None, :]
        f = jax.vmap(lambda th: nlp(full(th, t), args))(cand)
        f = jnp.where(jnp.isfinite(f), f, jnp.inf)
        return cand[jnp.argmin(f)]

    def at_node(carry, t):
        theta_prev, slope, t_prev = carry
        theta = theta_prev + slope * (t - t_prev)
        for _ in range(newton_steps):
            theta = newton(theta, t)
        g, h = grad_and_hessian(theta, t)
        delta = jnp.linalg.solve(h, g)
        chol = jnp.linalg.cholesky(h)
        logdet = 2.0 * jnp.sum(jnp.log(jnp.diagonal(chol)))
        ld = -nlp(full(theta, t), args) + 0.5 * g @ delta - 0.5 * logdet
        c = jnp.zeros((n, n)).at[np.ix_(rest, rest)].set(jnp.linalg.inv(h))
        # a node counts where its Hessian is positive definite and Newton has (nearly)
        # converged: the last step's decrement gᵀH⁻¹g below 1 (its correction to the log
        # density below ½); elsewhere the continuation has lost the conditional mode
        ok = jnp.all(jnp.isfinite(chol)) & (g @ delta < 1.0)
        theta = jnp.where(ok, theta - delta, theta)
        dt = t - t_prev
        new_slope = jnp.where(
            dt != 0.0, (theta - theta_prev) / jnp.where(dt != 0.0, dt, 1.0), slope
        )
        out = (full(theta, t), c, jnp.where(ok, ld, -jnp.inf), jnp.max(jnp.abs(g)))
        return (theta, new_slope, t), out

    # Continuation outward from the joint mode (each node starts from its neighbour's
    # conditional mode, extrapolated), upward and downward.
    nodes = np.asarray(nodes, dtype=float)
    if not (np.all(np.diff(nodes) > 0) and np.any(nodes == 0.0)):
        raise ValueError("nodes must be increasing and include 0")
    c0 = int(np.flatnonzero(nodes == 0.0)[0])
    start = (z[rest], slope0, z[index])
    _, up = jax.lax.scan(at_node, start, t_nodes[c0:])
    _, down = jax.lax.scan(at_node, start, t_nodes[:c0][::-1])
    modes, covs, ld, gmax = (jnp.concatenate([d[::-1], u]) for d, u in zip(down, up, strict=True))
    # nodes without a conditional mode get density 0 (floored at e⁻¹⁰⁰ of the largest, so
    # that the interpolation stays finite)
    ld = jnp.where(jnp.isfinite(ld), ld, -jnp.inf)
    ld = jnp.maximum(ld - jnp.max(ld), -100.0)
    # trapezoid weights of the (unequally spaced) nodes
    gaps = jnp.diff(t_nodes)
    span = 0.5 * (jnp.concatenate([gaps, jnp.zeros(1)]) + jnp.concatenate([jnp.zeros(1), gaps]))
    w = jnp.exp(ld) * span
    w = w / jnp.sum(w)
    sds = jnp.sqrt(jnp.diagonal(covs, axis1=1, axis2=2))  # (K, n)
    good = jnp.all(jnp.isfinite(modes), axis=1) & jnp.all(jnp.isfinite(sds[:, rest]), axis=1)
    w = jnp.where(good, w, 0.0)
    w = w / jnp.sum(w)
    modes = jnp.where(good[:, None], modes, z[None, :])
    sds = jnp.where(good[:, None] & (sds > 0), sds, 1.0)

    def mixture_quantiles(mu, s):
        lo0 = jnp.min(mu - 10.0 * s)
        hi0 = jnp.max(mu + 10.0 * s)

        def quantile(p):
            def body(_, ab):
                a, b = ab
                c = 0.5 * (a + b)
                below = jnp.sum(w * jax.scipy.stats.norm.cdf((c - mu) / s)) < p
                return jnp.where(below, c, a), jnp.where(below, b, c)

            a, b = jax.lax.fori_loop(0, 100, body, (lo0, hi0))
            return 0.5 * (a + b)

        return quantile(0.05), quantile(0.95)

    lo_r, hi_r = jax.vmap(mixture_quantiles, in_axes=(1, 1))(modes[:, rest], sds[:, rest])
    lo_t, hi_t = _interpolated_quantiles(t_nodes, ld)
    lower = jnp.zeros(n).at[rest].set(lo_r).at[index].set(lo_t)
    upper = jnp.zeros(n).at[rest].set(hi_r).at[index].set(hi_t)
    return NestedLaplace(t_nodes, ld, w, modes, covs, lower, upper, gmax)


def _interpolated_quantiles(t: jax.Array, ld: jax.Array, n_fine: int = 1601):
    """The 5 % and 95 % quantiles of the density exp(ld) interpolated between the
    increasing nodes ``t`` by a cubic Hermite spline of ld (slopes by second-order
    differences on the unequal spacing), zero outside them."""
    slope = jnp.gradient(ld, t)
    tt = jnp.linspace(t[0], t[-1], n_fine)
    j = jnp.clip(jnp.searchsorted(t, tt, side="right") - 1, 0, t.shape[0] - 2)
    h = t[j + 1] - t[j]
    u = (tt - t[j]) / h
    h00 = 2 * u**3 - 3 * u**2 + 1
    h10 = u**3 - 2 * u**2 + u
    h01 = -2 * u**3 + 3 * u**2
    h11 = u**3 - u**2
    f = h00 * ld[j] + h10 * h * slope[j] + h01 * ld[j + 1] + h11 * h * slope[j + 1]
    d = jnp.exp(f - jnp.max(f))
    cdf = jnp.concatenate([jnp.zeros(1), jnp.cumsum(0.5 * (d[1:] + d[:-1]))])
    cdf = cdf / cdf[-1]
    return jnp.interp(0.05, cdf, tt), jnp.interp(0.95, cdf, tt)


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
        interval90_laplace=dict(interval),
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


def smoothed_interior_nested(
    problem: StateSpaceProblem,
    space: ParamSpace,
    z: jax.Array,
    modes: jax.Array,
    covariance: jax.Array,
    weights: jax.Array,
) -> tuple[jax.Array, jax.Array]:
    r"""The smoothed interior temperature and its sd under the nested Laplace's mixture.

    Parameters
    ----------
    problem, space
        As for :func:`smoothed_interior`.
    z
        The fit's unconstrained optimum (the band's centre is the smoothed mean there).
    modes, covariance, weights
        The :class:`NestedLaplace`'s per-node conditional modes (K, n), conditional
        covariances in z (K, n, n) and weights (K,).

    Returns
    -------
    ``(m, sd)``, per step: m = m_k|n at ``z`` (as :func:`smoothed_interior`) and
    sd² = Σ_j w_j (s_j,k² + (m_j,k − m_k)²), with m_j,k and s_j,k node j's
    :func:`smoothed_interior` (its conditional mode and covariance: the hyperparameter
    fixed at the node): the mixture's second moment about the best fit's smoothed mean,
    so that the process-noise intensity's uncertainty (the plug-in and the joint
    Laplace's first-order term condition on one q) enters the band. JAX-traceable. [K]
    """
    m, _ = smoothed_interior(problem, space, z)
    mj, sj = jax.vmap(lambda zz, cc: smoothed_interior(problem, space, zz, cc))(modes, covariance)
    w = weights[:, None]
    var = jnp.sum(w * (sj * sj + (mj - m[None, :]) ** 2), axis=0)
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
    data; with ``fit``, the sd includes the parameters' uncertainty —
    :func:`smoothed_interior_nested` when the fit has a nested Laplace, else
    :func:`smoothed_interior` with the joint Laplace covariance — and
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
    if fit is not None and fit.nested is not None:
        space = ParamSpace(problem.params)
        nl = fit.nested
        _, sd = jax.jit(smoothed_interior_nested, static_argnums=(0, 1))(
            problem,
            space,
            jnp.asarray(fit.unconstrained),
            jnp.asarray(nl.modes),
            jnp.asarray(nl.covariance),
            jnp.asarray(nl.weights),
        )
        out["interior_smoothed_sd_given_parameters"] = out["interior_smoothed_sd"]
        out["interior_smoothed_sd"] = np.asarray(sd)
    elif fit is not None and cov_z is not None and np.isfinite(cov_z).any():
        space = ParamSpace(problem.params)
        known = np.where(np.isfinite(cov_z), cov_z, 0.0)
        _, sd = jax.jit(smoothed_interior, static_argnums=(0, 1))(
            problem, space, jnp.asarray(fit.unconstrained), jnp.asarray(known)
        )
        out["interior_smoothed_sd_given_parameters"] = out["interior_smoothed_sd"]
        out["interior_smoothed_sd"] = np.asarray(sd)
    out["innovation_diagnostics"] = diag
    return out
