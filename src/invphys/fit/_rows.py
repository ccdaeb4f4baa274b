"""The residual rows the least-squares solvers minimise, one implementation for all.

:func:`~invphys.fit.least_squares` and :func:`~invphys.fit.least_squares_batch` (one
problem per lane) both minimise ``½ Σ rows²`` with the rows built here from the user's
``residuals(values, *args)``:

1. the parameter values: the free ones from the solver's vector — unconstrained ``z``
   through each :class:`~invphys.fit.Param`'s bound transform (:func:`values_z`), or
   constrained ``x`` as they are (:func:`values_x`, for Jacobians in the parameters' own
   units) — and the fixed ones from ``fixed_vec``;
2. the raw residual, masked entries set to 0 (:func:`raw`);
3. times the weights ``1/σ`` when there is a ``sigma``;
4. through the robust loss (:func:`~invphys.fit._losses.robust_residual`);
5. the prior rows appended for a MAP fit (:func:`~invphys.fit._losses.prior_rows`).

:class:`RowSpec` is the static (compile-time) part; the dynamic part is
``(fixed_vec, mask, w)``.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable

import jax.numpy as jnp

from ._losses import prior_rows, robust_residual
from ._params import Param, ParamSpace

__all__ = [
    "RowSpec",
    "raw",
    "rows_from_raw",
    "rows_from_values",
    "rows_x",
    "rows_z",
    "values_x",
    "values_z",
]


def inside(lo, hi) -> float:
    """A value strictly inside the bounds ``(lo, hi)`` (either may be None)."""
    if lo is not None and hi is not None:
        return 0.5 * (lo + hi)
    if lo is not None:
        return lo + 1.0
    if hi is not None:
        return hi - 1.0
    return 0.0


@dataclasses.dataclass(frozen=True, eq=False)
class RowSpec:
    """The static part of the rows; hashed on the residual function's identity, so repeated
    fits of one model with new data, initial values or fixed values reuse the compiled
    solver. A residual function whose class sets ``hash_by_value = True`` (the static half
    of a partitioned problem, :class:`invphys.fit._problem.StaticResiduals`) is hashed and
    compared by value instead, so equal structures built anew share one compilation."""

    residuals: Callable
    params: tuple  # (name, lower, upper, prior, fixed) per parameter
    loss: str
    f_scale: float
    use_priors: bool
    masked: bool  # apply the mask (False: every residual is used)
    weighted: bool  # multiply by w = 1/sigma

    @classmethod
    def build(
        cls, residuals, space: ParamSpace, *, loss, f_scale, use_priors, masked, weighted
    ) -> RowSpec:
        """The spec of ``space``'s parameters; the prior rows are built here (outside any
        trace: they evaluate the priors' modes)."""
        spec = cls(
            residuals=residuals,
            params=tuple((n, q.lower, q.upper, q.prior, q.fixed) for n, q in space.params.items()),
            loss=loss,
            f_scale=float(f_scale),
            use_priors=bool(use_priors),
            masked=bool(masked),
            weighted=bool(weighted),
        )
        _ = spec.prior_fn
        return spec

    def _fn_key(self):
        fn = self.residuals
        return fn if getattr(type(fn), "hash_by_value", False) else id(fn)

    def _key(self):
        return (
            self._fn_key(),
            self.params,
            self.loss,
            self.f_scale,
            self.use_priors,
            self.masked,
            self.weighted,
        )

    def __hash__(self):
        return hash(self._key())

    def __eq__(self, other):
        return (
            isinstance(other, RowSpec)
            and type(self.residuals) is type(other.residuals)
            and self._key() == other._key()
        )

    @functools.cached_property
    def space(self) -> ParamSpace:
        """The parameters (bounds, priors, fixed flags; the values are placeholders)."""
        return ParamSpace(
            {
                n: Param(inside(lo, hi), lower=lo, upper=hi, prior=pr, fixed=fx)
                for n, lo, hi, pr, fx in self.params
            }
        )

    @functools.cached_property
    def prior_fn(self):
        """``values -> prior rows`` for a MAP fit, else None."""
        return prior_rows(self.space) if self.use_priors else None


def values_z(space: ParamSpace, z, fixed_vec) -> dict:
    """Every parameter's value: free ones from the unconstrained ``z``, fixed from
    ``fixed_vec`` (both in ``space``'s order)."""
    out = {}
    i = k = 0
    for name in space.names:
        if space.params[name].fixed:
            out[name] = fixed_vec[k]
            k += 1
        else:
            out[name] = space.params[name].from_unconstrained(z[i])
            i += 1
    return out


def values_x(space: ParamSpace, x, fixed_vec) -> dict:
    """As :func:`values_z` with the free values ``x`` in their own (constrained) units."""
    out = {}
    i = k = 0
    for name in space.names:
        if space.params[name].fixed:
            out[name] = fixed_vec[k]
            k += 1
        else:
            out[name] = x[i]
            i += 1
    return out


def raw(spec: RowSpec, values, mask, args):
    """The user's residual at ``values`` (masked entries 0 when ``spec.masked``)."""
    r = jnp.asarray(spec.residuals(values, *args), dtype=float)
    return jnp.where(mask, r, 0.0) if spec.masked else r


def rows_from_values(spec: RowSpec, values, mask, w, args):
    """The solver's rows at ``values``: masked, weighted, robust loss, prior rows last."""
    return rows_from_raw(spec, raw(spec, values, mask, args), values, w)


def rows_from_raw(spec: RowSpec, r, values, w):
    """The solver's rows from the masked user residual ``r`` at ``values``."""
    if spec.weighted:
        r = r * w
    r = robust_residual(r, spec.loss, spec.f_scale)
    if spec.prior_fn is not None:
        r = jnp.concatenate([r, spec.prior_fn(values)])
    return r


def rows_z(spec: RowSpec, z, fixed_vec, mask, w, args):
    """The rows at the unconstrained vector ``z``."""
    return rows_from_values(spec, values_z(spec.space, z, fixed_vec), mask, w, args)


def rows_x(spec: RowSpec, x, fixed_vec, mask, w, args):
    """The rows at the constrained free values ``x``."""
    return rows_from_values(spec, values_x(spec.space, x, fixed_vec), mask, w, args)


def initial_residual(spec: RowSpec, z, fixed_vec, args):
    """The user's residual at ``z``, unmasked (the start-point checks)."""
    return jnp.asarray(spec.residuals(values_z(spec.space, z, fixed_vec), *args), dtype=float)
