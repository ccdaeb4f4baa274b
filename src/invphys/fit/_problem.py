"""The problem: forward model + observations + noise model → residuals and likelihood.

A :class:`Problem` joins a prediction function ``predict(values) -> {sensor: array}`` with
the observed series of each sensor and its noise model, and exposes

- :meth:`Problem.residuals` — the whitened residual vector that :func:`least_squares`
  minimises (AR(1) innovations, each sensor scaled by its noise level);
- :meth:`Problem.log_likelihood` — the exact Gaussian (white or AR(1)) log-likelihood
  that :func:`sample` explores, with each sensor's σ (and ρ) as parameters;
- :attr:`Problem.params` — physical parameters plus the noise parameters
  ``sigma_<sensor>`` and ``rho_<sensor>``.

Least squares and the noise parameters
--------------------------------------
For the best fit the residuals are the AR(1) innovations :math:`e_t - \\rho e_{t-1}`
(Prais–Winsten: :math:`\\sqrt{1-\\rho^2}\\,e_0` at each segment start), divided by the
sensor's innovation scale. σ cannot be fitted by least squares (scaled residuals shrink
without bound as σ grows) and a jointly fitted ρ runs to 1 on smooth misfits, so
:func:`fit_problem` is two-step feasible GLS: a white fit, moment estimates of σ and ρ
from its residuals, then a fit with both held (see :func:`fit_problem`). The Laplace
covariance of that fit accounts for the autocorrelation. For the posterior, σ and ρ are
sampled with the physical parameters under the exact likelihood.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._noise import (
    ar1_log_likelihood,
    ar1_pointwise_log_likelihood,
    estimate_ar1,
    segment_starts,
    white_log_likelihood,
    white_pointwise_log_likelihood,
)
from ._params import LogNormal, Param, Uniform
from ._results import LeastSquaresResult

__all__ = ["Observation", "Problem", "fit_problem"]

#: Noise models of an :class:`Observation` (the run files' ``[sensors.noise] model``).
NOISE_MODELS = ("ar1", "white")
_NOISE_MODELS = NOISE_MODELS


@dataclasses.dataclass(frozen=True)
class Observation:
    """One sensor's observed series.

    Parameters
    ----------
    name
        Sensor name (used in parameter names ``sigma_<name>``, ``rho_<name>``).
    values
        Observed values, shape ``(n,)``; NaN where missing. [``unit``]
    mask
        Validity mask, shape ``(n,)``; default: the finite values.
    unit
        Unit string of ``values`` (for reports).
    noise
        ``"ar1"`` (default; errors with a fitted lag-1 correlation) or ``"white"``.
    sigma
        A fixed noise standard deviation, or ``None`` to fit it. [``unit``]
    """

    name: str
    values: np.ndarray
    mask: np.ndarray | None = None
    unit: str = ""
    noise: str = "ar1"
    sigma: float | None = None

    def __post_init__(self):
        v = np.asarray(self.values, dtype=float)
        if v.ndim != 1 or v.size < 3:
            raise ValueError(
                f"observation {self.name!r}: expected a 1-D series of at least 3 values; "
                f"got shape {v.shape}"
            )
        m = np.isfinite(v) if self.mask is None else (np.asarray(self.mask, bool) & np.isfinite(v))
        if m.shape != v.shape:
            raise ValueError(f"observation {self.name!r}: mask shape {m.shape} != {v.shape}")
        if m.sum() < 3:
            raise ValueError(f"observation {self.name!r}: fewer than 3 valid values")
        if self.noise not in _NOISE_MODELS:
            raise ValueError(
                f"observation {self.name!r}: noise must be one of {', '.join(_NOISE_MODELS)}; "
                f"got {self.noise!r}"
            )
        if self.sigma is not None and not (self.sigma > 0):
            raise ValueError(f"observation {self.name!r}: sigma must be positive")
        object.__setattr__(self, "values", np.where(m, v, 0.0))
        object.__setattr__(self, "mask", m)

    @property
    def n_valid(self) -> int:
        """Number of valid samples."""
        if self.mask is None:  # __post_init__ sets it: unreachable
            raise RuntimeError(f"observation {self.name!r} has no mask")
        return int(self.mask.sum())


class Problem:
    """Forward model + observations + noise models (module docstring).

    Parameters
    ----------
    predict
        ``predict(values: dict) -> dict[str, array]`` giving each sensor's predicted
        series (JAX-traceable).
    params
        The physical parameters, ``dict[str, Param]``.
    observations
        One :class:`Observation` per sensor.
    noise_priors
        Optional ``{param_name: Param}`` overriding the default noise-parameter specs
        (σ: log-normal around a data-based scale, bounded positive; ρ: uniform on
        (−0.999, 0.999); near 1 the errors behave like a random walk, which the report shows).
    scene
        The forward model ``predict`` belongs to, when it is a scene
        (:class:`invphys.scene.Scene`, as :func:`invphys.build.build_problem` makes): its
        ``simulate`` gives every intermediate quantity (the energy budget). ``None`` for a
        plain ``predict`` function.
    """

    def __init__(
        self,
        predict: Callable[[Mapping[str, jax.Array]], Mapping[str, jax.Array]],
        params: Mapping[str, Param],
        observations: list[Observation],
        *,
        noise_priors: Mapping[str, Param] | None = None,
        scales: Mapping[str, float] | None = None,
        scene: Any | None = None,
    ):
        if not observations:
            raise ValueError("a problem needs at least one observation")
        names = [o.name for o in observations]
        if len(set(names)) != len(names):
            raise ValueError(f"observation names must be unique; got {names}")
        self.predict = predict
        self.scene = scene
        self.physical_params = dict(params)
        self.observations = list(observations)
        self._starts = {o.name: segment_starts(o.mask) for o in observations}
        self.scales = dict(scales) if scales else {o.name: 1.0 for o in observations}
        noise: dict[str, Param] = {}
        for o in observations:
            s0 = o.sigma if o.sigma is not None else max(self.scales.get(o.name, 1.0), 1e-12)
            noise[f"sigma_{o.name}"] = Param(
                s0,
                prior=LogNormal(math.log(s0), 2.0),
                fixed=o.sigma is not None,
                unit=o.unit,
            )
            if o.noise == "ar1":
                noise[f"rho_{o.name}"] = Param(0.5, prior=Uniform(-0.999, 0.999), unit="")
        if noise_priors:
            noise.update(noise_priors)
        self.noise_params = noise
        self._noise_priors = dict(noise_priors) if noise_priors else {}
        self.params = {**self.physical_params, **self.noise_params}

    # ------------------------------------------------------------------------------------
    @property
    def has_informative_priors(self) -> bool:
        """Whether a physical parameter has a prior other than uniform (fits are then MAP)."""
        return any(
            p.prior is not None and not isinstance(p.prior, Uniform)
            for p in self.physical_params.values()
        )

    @property
    def n_data(self) -> int:
        """Total number of valid observations."""
        return sum(o.n_valid for o in self.observations)

    def ls_params(self) -> dict[str, Param]:
        """Parameters for least squares: physical + ρ (free), σ left out (fixed scales)."""
        out = dict(self.physical_params)
        for o in self.observations:
            if o.noise == "ar1":
                out[f"rho_{o.name}"] = self.noise_params[f"rho_{o.name}"]
        return out

    def with_scales(self, scales: Mapping[str, float], rho: Mapping[str, float] | None = None):
        """A copy with new per-sensor residual scales (and optionally starting ρ values)."""
        new = Problem(
            self.predict,
            self.physical_params,
            self.observations,
            noise_priors=self._noise_priors or None,
            scales=scales,
            scene=self.scene,
        )
        if rho:
            for k, r in rho.items():
                key = f"rho_{k}"
                if key in new.noise_params and not new.noise_params[key].fixed:
                    p = new.noise_params[key]
                    new.noise_params[key] = _inside(p, r)
            new.params = {**new.physical_params, **new.noise_params}
        return new

    def raw_residuals(self, values) -> dict[str, jax.Array]:
        """Observed − predicted for each sensor (zero where masked)."""
        pred = self.predict(values)
        out = {}
        for o in self.observations:
            e = jnp.asarray(o.values) - pred[o.name]
            out[o.name] = jnp.where(jnp.asarray(o.mask), e, 0.0)
        return out

    def residuals(self, values) -> jax.Array:
        """Scaled AR(1)-innovation (or white) residuals of all sensors, concatenated."""
        raw = self.raw_residuals(values)
        parts = []
        for o in self.observations:
            e = raw[o.name]
            m = jnp.asarray(o.mask)
            if o.noise == "ar1":
                rho = values[f"rho_{o.name}"]
                starts = jnp.asarray(self._starts[o.name])
                e_prev = jnp.concatenate([jnp.zeros((1,), e.dtype), e[:-1]])
                w = jnp.where(starts, jnp.sqrt(1.0 - rho * rho) * e, e - rho * e_prev)
            else:
                w = e
            parts.append(jnp.where(m, w, 0.0)[np.asarray(o.mask)] / self.scales[o.name])
        return jnp.concatenate(parts)

    def log_likelihood(self, values) -> jax.Array:
        """Exact Gaussian log-likelihood (AR(1) or white per sensor)."""
        raw = self.raw_residuals(values)
        total = jnp.zeros((), dtype=jnp.result_type(float))
        for o in self.observations:
            sigma = values[f"sigma_{o.name}"]
            m = jnp.asarray(o.mask)
            if o.noise == "ar1":
                rho = values[f"rho_{o.name}"]
                total = total + ar1_log_likelihood(
                    raw[o.name], sigma, rho, m, jnp.asarray(self._starts[o.name])
                )
            else:
                total = total + white_log_likelihood(raw[o.name], sigma, m)
        return jnp.where(jnp.isfinite(total), total, -jnp.inf)

    def pointwise_log_likelihood(self, values) -> dict[str, jax.Array]:
        """Each observation's conditional log-density given the earlier ones, per sensor.

        For AR(1) errors the term of step ``t`` is ``log p(e_t | e_{t-1})`` (the first of
        each segment: its marginal density); for white errors the plain density. The terms
        of all sensors sum to :meth:`log_likelihood`.

        Returns
        -------
        dict
            Sensor name → array of shape ``(n,)`` on the problem's steps, zero where the
            observation is masked. [log of 1/the sensor's unit]
        """
        raw = self.raw_residuals(values)
        out = {}
        for o in self.observations:
            sigma = values[f"sigma_{o.name}"]
            m = jnp.asarray(o.mask)
            if o.noise == "ar1":
                out[o.name] = ar1_pointwise_log_likelihood(
                    raw[o.name],
                    sigma,
                    values[f"rho_{o.name}"],
                    m,
                    jnp.asarray(self._starts[o.name]),
                )
            else:
                out[o.name] = white_pointwise_log_likelihood(raw[o.name], sigma, m)
        return out


def _inside(p: Param, x: float) -> Param:
    """``p`` with its initial value moved to ``x``, nudged strictly inside its bounds."""
    lo = -math.inf if p.lower is None else p.lower
    hi = math.inf if p.upper is None else p.upper
    if math.isfinite(lo) and math.isfinite(hi):
        margin = 1e-6 * (hi - lo)
    else:
        margin = 1e-9 * max(abs(x), 1.0)
    x = float(np.clip(x, lo + margin, hi - margin))
    return dataclasses.replace(p, value=x)


@dataclasses.dataclass(frozen=True)
class ProblemFit:
    """Result of :func:`fit_problem`: the least-squares result and the noise estimates."""

    result: LeastSquaresResult
    problem: Problem
    sigma: dict[str, float]
    rho: dict[str, float]

    @property
    def values(self) -> dict[str, float]:
        """Best-fit physical values plus the noise estimates (a full start for sampling)."""
        out = {k: float(v) for k, v in self.result.values.items()}
        for name, s in self.sigma.items():
            out[f"sigma_{name}"] = s
        for name, r in self.rho.items():
            out[f"rho_{name}"] = r
        return out


def fit_problem(problem: Problem, *, rounds: int = 1, **kwargs) -> ProblemFit:
    """Best fit of a :class:`Problem` with its noise model: two-step feasible GLS.

    Round 0 fits with white residuals to get moment estimates of each sensor's σ and
    lag-1 ρ from its residuals; each following round fixes ρ at that estimate and each
    sensor's innovation scale at σ√(1 − ρ²), fits the physical parameters to the
    Prais–Winsten-whitened residuals, and re-estimates σ and ρ from the new residuals
    (the two-step Prais–Winsten estimator for ``rounds=1``). ρ is *not* fitted jointly
    by least squares: conditional least squares drives ρ to 1 whenever the model's
    misfit is smooth (a random walk explains any slow error), which turns the fit into
    a fit of first differences. The posterior (:func:`invphys.fit.sample`) samples ρ
    and σ jointly with the physical parameters under the exact AR(1) likelihood.

    Compiled once per structure: the observations, the scales and the forward model's
    arrays (a scene's drivers) are passed to the solver as arguments, not baked in, and a
    scene's series are padded to a few lengths (:func:`padded_length`: at most 12.5 %
    longer, the padding masked out), so a loop over new logs of one run file — new
    :class:`Problem` objects of the same structure, of similar lengths — compiles the
    solver once per length bucket. A ``predict`` that is a plain function (not an
    equinox module, nor a scene's method) is part of the structure: a new function
    compiles anew.

    Parameters
    ----------
    problem
        The problem.
    rounds
        Number of whitened rounds after the white start (0: white least squares only).
    **kwargs
        Passed to :func:`invphys.fit.least_squares`.

    Returns
    -------
    :class:`ProblemFit` with the least-squares result of the last round, the problem with
    its final scales, and each sensor's σ and ρ.
    """

    def rho_fixed(values):
        return {
            f"rho_{o.name}": Param(float(values.get(o.name, 0.0)), fixed=True)
            for o in problem.observations
            if o.noise == "ar1"
        }

    res = _least_squares(problem, {**problem.physical_params, **rho_fixed({})}, kwargs)
    sigma, rho = _noise_estimates(problem, res.values)
    for _ in range(rounds):
        scales = {
            o.name: sigma[o.name] * math.sqrt(max(1.0 - rho[o.name] ** 2, 1e-6))
            for o in problem.observations
        }
        problem = problem.with_scales(scales, rho)
        params = {
            k: (_inside(p, float(res.values[k])) if k in res.values and not p.fixed else p)
            for k, p in problem.physical_params.items()
        }
        res = _least_squares(problem, {**params, **rho_fixed(rho)}, kwargs)
        sigma, rho = _noise_estimates(problem, res.values)
    return ProblemFit(result=res, problem=problem, sigma=sigma, rho=rho)


def _noise_estimates(problem: Problem, values) -> tuple[dict, dict]:
    data, _ = _problem_data(problem)
    raw = _raw_jit(data, {k: jnp.asarray(v) for k, v in values.items()})
    sigma, rho = {}, {}
    for o, e in zip(problem.observations, raw, strict=True):
        s, r = estimate_ar1(np.asarray(e)[: o.values.size], o.mask)
        sigma[o.name] = o.sigma if o.sigma is not None else s
        rho[o.name] = r if o.noise == "ar1" else 0.0
    return sigma, rho


# ---------------------------------------------------------------------------------------
# one compilation per structure: the data as arguments, the series padded to buckets
# ---------------------------------------------------------------------------------------
def padded_length(n: int) -> int:
    """The length a series of ``n`` steps is padded to: the next multiple of
    2^(⌊log₂ n⌋ − 3), so at most 12.5 % longer (``n`` itself below 64).

    >>> [padded_length(n) for n in (50, 64, 65, 700, 720, 1440)]
    [50, 64, 72, 704, 768, 1536]
    """
    if n < 64:
        return n
    q = 1 << (n.bit_length() - 4)
    return -(-n // q) * q


class _ProblemData(eqx.Module):
    """A problem's data as a pytree: the forward model (its arrays are leaves when it is an
    equinox module or its method), each sensor's series, mask, segment starts and scale,
    all of one (padded) length."""

    predict: Callable
    values: tuple
    masks: tuple
    starts: tuple
    scales: tuple
    names: tuple[str, ...] = eqx.field(static=True)
    noises: tuple[str, ...] = eqx.field(static=True)

    def raw(self, values) -> tuple:
        pred = self.predict(values)
        return tuple(
            jnp.where(m, y - pred[name], 0.0)
            for name, y, m in zip(self.names, self.values, self.masks, strict=True)
        )

    def residuals(self, values) -> jax.Array:
        parts = []
        for name, noise, e, m, st, sc in zip(
            self.names,
            self.noises,
            self.raw(values),
            self.masks,
            self.starts,
            self.scales,
            strict=True,
        ):
            if noise == "ar1":
                rho = values[f"rho_{name}"]
                e_prev = jnp.concatenate([jnp.zeros((1,), e.dtype), e[:-1]])
                e = jnp.where(st, jnp.sqrt(1.0 - rho * rho) * e, e - rho * e_prev)
            parts.append(jnp.where(m, e, 0.0) / sc)
        return jnp.concatenate(parts)


@dataclasses.dataclass(frozen=True)
class StaticResiduals:
    """The static half of a partitioned :class:`_ProblemData`, called with the dynamic half
    as the solver's argument; hashed by value (``RowSpec``), so problems of one structure
    share the compiled solver."""

    static: Any
    hash_by_value = True

    def __call__(self, values, dyn):
        return eqx.combine(dyn, self.static).residuals(values)


@eqx.filter_jit
def _raw_jit(data: _ProblemData, values):
    """:meth:`_ProblemData.raw`, compiled once per structure (its arrays are traced)."""
    return data.raw(values)


def _problem_data(problem: Problem) -> tuple[_ProblemData, np.ndarray]:
    """The problem's data, padded to :func:`padded_length` when its ``predict`` is its
    scene's own method; and the mask of the rows that are data (not padding)."""
    n = len(problem.observations[0].values)
    predict = problem.predict
    scene = problem.scene
    length = n
    if (
        scene is not None
        and getattr(predict, "__self__", None) is scene
        and hasattr(scene, "pad_steps")
        and all(o.values.size == n for o in problem.observations)
        and scene.n_steps == n
    ):
        padded = scene.pad_steps(padded_length(n))
        if padded is not scene:
            predict, length = padded.predict, padded_length(n)

    def pad(x, fill):
        x = np.asarray(x)
        if length == n:  # not padded (the observations may differ in length)
            return x
        return np.concatenate([x, np.full(length - x.size, fill, dtype=x.dtype)])

    masks = tuple(pad(o.mask, False) for o in problem.observations)
    data = _ProblemData(
        predict=predict,
        values=tuple(pad(o.values, 0.0) for o in problem.observations),
        masks=masks,
        starts=tuple(pad(problem._starts[o.name], False) for o in problem.observations),
        scales=tuple(np.asarray(float(problem.scales[o.name])) for o in problem.observations),
        names=tuple(o.name for o in problem.observations),
        noises=tuple(o.noise for o in problem.observations),
    )
    return data, np.concatenate(masks)


def _least_squares(problem: Problem, params: Mapping[str, Param], kwargs) -> LeastSquaresResult:
    """:func:`least_squares` of the problem's whitened residuals, through the shared
    compilation; the result's residual and Jacobian rows are the data rows only, as
    :meth:`Problem.residuals` gives them."""
    from ._least_squares import least_squares

    data, rows = _problem_data(problem)
    dyn, static = eqx.partition(data, eqx.is_array)
    res = least_squares(StaticResiduals(static), params, (dyn,), row_mask=rows, **kwargs)
    jac = res.jacobian
    if jac is not None:
        jac = np.concatenate([jac[: rows.size][rows], jac[rows.size :]])
    return dataclasses.replace(res, residual=np.asarray(res.residual)[rows], jacobian=jac)
