"""Parameters, priors and the transform to an unconstrained space.

A :class:`Param` is a specification: initial value, bounds, prior, fixed or free, unit.
A :class:`ParamSpace` turns a ``dict[str, Param]`` into the flat unconstrained vector
that solvers and samplers work on, and back.

Transforms (documented in ``docs/api.md``; all smooth and strictly monotone):

=====================  ==========================================  ==========================
bounds                 x(z)                                        log |dx/dz|
=====================  ==========================================  ==========================
none                   z                                           0
lower a                a + exp(z)                                  z
upper b                b − exp(z)                                  z
both a < b             a + (b − a) · sigmoid(z)                    log(b − a) + log σ(z) + log σ(−z)
=====================  ==========================================  ==========================

Bounds are therefore never reached in the unconstrained space; a fit that ends
"at a bound" ends within a small relative distance of it, which
:meth:`ParamSpace.at_bound` reports.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

__all__ = [
    "LogNormal",
    "Normal",
    "Param",
    "ParamSpace",
    "Prior",
    "TruncatedNormal",
    "Uniform",
]

_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


class Prior:
    """Base class of the priors: a log density in the parameter's own (constrained) units.

    Subclasses implement :meth:`log_prob`, which is JAX-traceable and returns ``-inf``
    outside the support (never NaN).
    """

    def log_prob(self, x):  # pragma: no cover - abstract
        """Log density at ``x`` (up to an additive constant for improper priors)."""
        raise NotImplementedError

    def support(self) -> tuple[float, float]:
        """The prior's support as ``(lower, upper)``; infinite ends allowed."""
        return (-math.inf, math.inf)

    def mean_sd(self) -> tuple[float, float] | None:
        """Approximate mean and standard deviation, where finite (used for reports)."""
        return None


@dataclasses.dataclass(frozen=True)
class Uniform(Prior):
    """Uniform prior on ``[lower, upper]`` (the default for a bounded :class:`Param`)."""

    lower: float
    upper: float

    def __post_init__(self):
        _check_bounds(self.lower, self.upper, "Uniform prior")
        if not (math.isfinite(self.lower) and math.isfinite(self.upper)):
            raise ValueError("Uniform prior needs finite lower and upper bounds")

    def log_prob(self, x):
        """Log density: ``−log(upper − lower)`` inside, ``−inf`` outside."""
        inside = (x >= self.lower) & (x <= self.upper)
        return jnp.where(inside, -math.log(self.upper - self.lower), -jnp.inf)

    def support(self):
        """``(lower, upper)``."""
        return (self.lower, self.upper)

    def mean_sd(self):
        """Mean and sd of the uniform distribution."""
        return (0.5 * (self.lower + self.upper), (self.upper - self.lower) / math.sqrt(12.0))


@dataclasses.dataclass(frozen=True)
class Normal(Prior):
    """Normal prior N(mean, sd²)."""

    mean: float
    sd: float

    def __post_init__(self):
        if not (self.sd > 0 and math.isfinite(self.sd)):
            raise ValueError(f"Normal prior needs a positive finite sd; got {self.sd!r}")

    def log_prob(self, x):
        """Log density of N(mean, sd²)."""
        u = (x - self.mean) / self.sd
        return -0.5 * u * u - math.log(self.sd) - _LOG_SQRT_2PI

    def mean_sd(self):
        """``(mean, sd)``."""
        return (self.mean, self.sd)


@dataclasses.dataclass(frozen=True)
class LogNormal(Prior):
    """Log-normal prior: ``log x ~ N(mu, sigma²)``; support ``x > 0``."""

    mu: float
    sigma: float

    def __post_init__(self):
        if not (self.sigma > 0 and math.isfinite(self.sigma)):
            raise ValueError(f"LogNormal prior needs a positive finite sigma; got {self.sigma!r}")

    def log_prob(self, x):
        """Log density, ``-inf`` for ``x <= 0``."""
        pos = x > 0
        xs = jnp.where(pos, x, 1.0)
        lx = jnp.log(xs)
        u = (lx - self.mu) / self.sigma
        lp = -0.5 * u * u - lx - math.log(self.sigma) - _LOG_SQRT_2PI
        return jnp.where(pos, lp, -jnp.inf)

    def support(self):
        """``(0, inf)``."""
        return (0.0, math.inf)

    def mean_sd(self):
        """Mean and sd of the log-normal distribution."""
        m = math.exp(self.mu + 0.5 * self.sigma**2)
        v = (math.exp(self.sigma**2) - 1.0) * math.exp(2 * self.mu + self.sigma**2)
        return (m, math.sqrt(v))


@dataclasses.dataclass(frozen=True)
class TruncatedNormal(Prior):
    """Normal prior N(mean, sd²) truncated to ``[lower, upper]`` (normalised)."""

    mean: float
    sd: float
    lower: float = -math.inf
    upper: float = math.inf

    def __post_init__(self):
        if not (self.sd > 0 and math.isfinite(self.sd)):
            raise ValueError(f"TruncatedNormal prior needs a positive finite sd; got {self.sd!r}")
        _check_bounds(self.lower, self.upper, "TruncatedNormal prior")

    def _log_z(self) -> float:
        from scipy.stats import norm

        a = (self.lower - self.mean) / self.sd
        b = (self.upper - self.mean) / self.sd
        z = norm.cdf(b) - norm.cdf(a)
        if z <= 0:
            raise ValueError("TruncatedNormal prior has no mass inside its bounds")
        return math.log(z)

    def log_prob(self, x):
        """Normalised log density, ``-inf`` outside ``[lower, upper]``."""
        u = (x - self.mean) / self.sd
        lp = -0.5 * u * u - math.log(self.sd) - _LOG_SQRT_2PI - self._log_z()
        inside = (x >= self.lower) & (x <= self.upper)
        return jnp.where(inside, lp, -jnp.inf)

    def support(self):
        """``(lower, upper)``."""
        return (self.lower, self.upper)

    def mean_sd(self):
        """Mean and sd of the truncated distribution (from scipy)."""
        from scipy.stats import truncnorm

        a = (self.lower - self.mean) / self.sd
        b = (self.upper - self.mean) / self.sd
        d = truncnorm(a, b, loc=self.mean, scale=self.sd)
        return (float(d.mean()), float(d.std()))


def _check_bounds(lower, upper, what: str) -> None:
    if lower is None or upper is None:
        return
    if math.isnan(lower) or math.isnan(upper):
        raise ValueError(f"{what}: bounds must not be NaN; got lower={lower}, upper={upper}")
    if not lower < upper:
        kind = "inverted" if lower > upper else "empty"
        raise ValueError(
            f"{what}: bounds are {kind} (lower={lower!r}, upper={upper!r}); "
            "lower must be strictly less than upper (they are never swapped)"
        )


@dataclasses.dataclass(frozen=True)
class Param:
    """Specification of one scalar parameter.

    Parameters
    ----------
    value
        Initial value (the fixed value when ``fixed``). [the parameter's unit]
        For :func:`~invphys.fit.least_squares_batch` only, a 1-D array of one value
        per problem (a leading batch axis); every other function needs a scalar.
    lower, upper
        Bounds, or ``None`` for unbounded. Enforced through a smooth transform
        (module docstring). Inverted or empty bounds raise ``ValueError``.
    prior
        A :class:`Prior`; by default uniform within finite bounds (improper flat
        otherwise). A prior with a restricted support (``LogNormal``,
        ``TruncatedNormal``, ``Uniform``) supplies the bounds when none are given.
    fixed
        Keep the parameter at ``value`` and out of the solve.
    unit
        Unit string for reports (e.g. ``"m2 K / W"``).

    Examples
    --------
    >>> from invphys.fit import Param, TruncatedNormal
    >>> p = Param(0.96, prior=TruncatedNormal(0.96, 0.02, 0.85, 1.0))
    >>> p.lower, p.upper
    (0.85, 1.0)
    >>> Param(1.0, lower=2.0, upper=0.0)
    Traceback (most recent call last):
    ...
    ValueError: Param: bounds are inverted (lower=2.0, upper=0.0); lower must be strictly less than upper (they are never swapped)
    """

    value: float
    lower: float | None = None
    upper: float | None = None
    prior: Prior | None = None
    fixed: bool = False
    unit: str | None = None

    def __post_init__(self):
        if np.ndim(self.value) == 0:
            value = float(self.value)
            if not math.isfinite(value):
                raise ValueError(f"Param: the initial value must be finite; got {self.value!r}")
        else:
            # Batched initial values (one per problem) for least_squares_batch.
            value = np.array(self.value, dtype=float)
            if value.ndim != 1 or value.size == 0:
                raise ValueError(
                    "Param: a batched value must be a non-empty 1-D array (one initial value "
                    f"per problem); got shape {value.shape}"
                )
            if not np.all(np.isfinite(value)):
                bad = np.flatnonzero(~np.isfinite(value))[:5].tolist()
                raise ValueError(
                    f"Param: the initial values must be finite; non-finite at problem(s) {bad}"
                )
            value.setflags(write=False)
        lower = None if self.lower is None else float(self.lower)
        upper = None if self.upper is None else float(self.upper)
        if self.prior is not None and not isinstance(self.prior, Prior):
            raise TypeError(f"Param: prior must be an invphys.fit Prior; got {self.prior!r}")
        if self.prior is not None:
            plo, phi = self.prior.support()
            if lower is None and math.isfinite(plo):
                lower = plo
            if upper is None and math.isfinite(phi):
                upper = phi
        if lower is not None and not math.isfinite(lower):
            lower = None
        if upper is not None and not math.isfinite(upper):
            upper = None
        _check_bounds(lower, upper, "Param")
        if not self.fixed:
            below = np.asarray(value <= lower) if lower is not None else np.asarray(False)
            above = np.asarray(value >= upper) if upper is not None else np.asarray(False)
            if np.any(below | above):
                shown = value if np.ndim(value) == 0 else np.asarray(value)[below | above][:3]
                raise ValueError(
                    f"Param: the initial value {shown!r} must lie strictly inside the bounds "
                    f"({lower!r}, {upper!r})"
                )
        object.__setattr__(self, "value", value)
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)
        object.__setattr__(self, "fixed", bool(self.fixed))

    # -- transforms (JAX-traceable, scalar or array z) --------------------------------
    def from_unconstrained(self, z):
        """Map an unconstrained ``z`` to the parameter's value (module docstring)."""
        lo, hi = self.lower, self.upper
        if lo is not None and hi is not None:
            return lo + (hi - lo) * jax.nn.sigmoid(z)
        if lo is not None:
            return lo + jnp.exp(z)
        if hi is not None:
            return hi - jnp.exp(z)
        return z

    def to_unconstrained(self, x):
        """Inverse of :meth:`from_unconstrained`; ``x`` must lie strictly inside the bounds."""
        lo, hi = self.lower, self.upper
        if lo is not None and hi is not None:
            u = (x - lo) / (hi - lo)
            return jnp.log(u) - jnp.log1p(-u)
        if lo is not None:
            return jnp.log(x - lo)
        if hi is not None:
            return jnp.log(hi - x)
        return x

    def log_det_jacobian(self, z):
        """``log |dx/dz|`` of :meth:`from_unconstrained` at ``z``."""
        lo, hi = self.lower, self.upper
        if lo is not None and hi is not None:
            return math.log(hi - lo) + jax.nn.log_sigmoid(z) + jax.nn.log_sigmoid(-z)
        if lo is not None or hi is not None:
            return z
        return jnp.zeros_like(z)

    def log_prior(self, x):
        """Log prior density at ``x`` (``-inf`` outside the bounds)."""
        if self.prior is not None:
            lp = self.prior.log_prob(x)
        elif self.lower is not None and self.upper is not None:
            lp = jnp.full_like(jnp.asarray(x, dtype=float), -math.log(self.upper - self.lower))
        else:
            lp = jnp.zeros_like(jnp.asarray(x, dtype=float))
        inside = jnp.ones_like(jnp.asarray(x, dtype=float), dtype=bool)
        if self.lower is not None:
            inside = inside & (x >= self.lower)
        if self.upper is not None:
            inside = inside & (x <= self.upper)
        return jnp.where(inside, lp, -jnp.inf)

    @property
    def batch_size(self) -> int | None:
        """Length of a batched ``value``, or ``None`` for a scalar value."""
        return None if np.ndim(self.value) == 0 else int(np.asarray(self.value).shape[0])

    def __eq__(self, other):
        if not isinstance(other, Param):
            return NotImplemented
        return all(
            np.array_equal(getattr(self, f.name), getattr(other, f.name))
            if f.name == "value"
            else getattr(self, f.name) == getattr(other, f.name)
            for f in dataclasses.fields(self)
        )

    def __hash__(self):
        v = self.value if np.ndim(self.value) == 0 else tuple(np.asarray(self.value).tolist())
        return hash((v, self.lower, self.upper, self.prior, self.fixed, self.unit))

    @property
    def bounded(self) -> bool:
        """True when the parameter has at least one bound."""
        return self.lower is not None or self.upper is not None


class ParamSpace:
    """The free parameters of a ``dict[str, Param]`` as one flat unconstrained vector.

    Parameters
    ----------
    params
        Mapping from parameter name to :class:`Param`. Order is preserved.

    Examples
    --------
    >>> import jax
    >>> jax.config.update("jax_enable_x64", True)
    >>> from invphys.fit import Param, ParamSpace
    >>> space = ParamSpace({"a": Param(0.3, 0.0, 1.0), "b": Param(2.0, fixed=True)})
    >>> space.free
    ('a',)
    >>> v = space.to_values(space.z0)
    >>> round(float(v["a"]), 12), float(v["b"])
    (0.3, 2.0)
    """

    def __init__(self, params: Mapping[str, Param]):
        if not isinstance(params, Mapping) or not params:
            raise TypeError("params must be a non-empty dict mapping names to Param")
        for name, p in params.items():
            if not isinstance(name, str):
                raise TypeError(f"parameter names must be strings; got {name!r}")
            if not isinstance(p, Param):
                raise TypeError(
                    f"params[{name!r}] must be an invphys.fit.Param; got {type(p).__name__} "
                    f"(wrap a number as Param({p!r}))"
                )
        self.params: dict[str, Param] = dict(params)
        self.names: tuple[str, ...] = tuple(self.params)
        self.free: tuple[str, ...] = tuple(n for n, p in self.params.items() if not p.fixed)
        self.fixed: tuple[str, ...] = tuple(n for n, p in self.params.items() if p.fixed)
        if not self.free:
            raise ValueError("every parameter is fixed: nothing to fit")

    @property
    def n_free(self) -> int:
        """Number of free parameters."""
        return len(self.free)

    @property
    def z0(self) -> jax.Array:
        """The initial values of the free parameters, unconstrained."""
        return self.to_unconstrained({n: self.params[n].value for n in self.free})

    def to_values(self, z) -> dict[str, Any]:
        """Unconstrained vector (shape ``(n_free,)``) → dict of all parameter values."""
        out: dict[str, Any] = {}
        i = 0
        for name in self.names:
            p = self.params[name]
            if p.fixed:
                out[name] = jnp.asarray(p.value, dtype=jnp.result_type(float))
            else:
                out[name] = p.from_unconstrained(z[i])
                i += 1
        return out

    def to_unconstrained(self, values: Mapping[str, Any]) -> jax.Array:
        """Dict of (at least the free) values → unconstrained vector."""
        missing = [n for n in self.free if n not in values]
        if missing:
            raise KeyError(f"values are missing free parameter(s): {', '.join(missing)}")
        return jnp.stack(
            [
                jnp.asarray(self.params[n].to_unconstrained(values[n]), dtype=float)
                for n in self.free
            ]
        )

    def free_vector(self, values: Mapping[str, Any]) -> jax.Array:
        """Dict of values → the free values as a vector (constrained units)."""
        return jnp.stack([jnp.asarray(values[n], dtype=float) for n in self.free])

    def log_jacobian(self, z) -> jax.Array:
        """Sum of ``log |dx/dz|`` over the free parameters."""
        return sum(
            (self.params[n].log_det_jacobian(z[i]) for i, n in enumerate(self.free)),
            jnp.zeros((), dtype=jnp.result_type(float)),
        )

    def log_prior(self, values: Mapping[str, Any]) -> jax.Array:
        """Sum of the free parameters' log priors in constrained units."""
        return sum(
            (self.params[n].log_prior(values[n]) for n in self.free),
            jnp.zeros((), dtype=jnp.result_type(float)),
        )

    def log_prior_unconstrained(self, z) -> jax.Array:
        """Log prior density of ``z``: prior of ``x(z)`` plus the transform's log-Jacobian."""
        return self.log_prior(self.to_values(z)) + self.log_jacobian(z)

    def at_bound(self, values: Mapping[str, Any], rtol: float = 1e-6) -> dict[str, bool]:
        """Which free parameters sit within ``rtol`` (relative to the bound range) of a bound."""
        out = {}
        for n in self.names:
            p = self.params[n]
            if p.fixed:
                out[n] = False
                continue
            x = float(np.asarray(values[n]))
            scale = (
                (p.upper - p.lower)
                if (p.lower is not None and p.upper is not None)
                else max(abs(x), 1.0)
            )
            hit = False
            if p.lower is not None and x - p.lower <= rtol * scale:
                hit = True
            if p.upper is not None and p.upper - x <= rtol * scale:
                hit = True
            out[n] = hit
        return out

    def units(self) -> dict[str, str | None]:
        """Unit of each parameter."""
        return {n: p.unit for n, p in self.params.items()}
