"""Least squares (and MAP) fits of any JAX residual function.

``least_squares(residuals, params, args)`` minimises :math:`\\sum_i \\rho_i` of the
weighted residuals :math:`r_i(x)/\\sigma_i` of a user function
``residuals(values: dict, *args) -> 1-D array`` over the free parameters of
``params: dict[str, Param]``. The solve runs in the unconstrained space of
:class:`~invphys.fit.ParamSpace` (bounds enforced by smooth transforms); the uncertainty
is computed afterwards in the parameters' own (constrained) units from the exact Jacobian
(``jax.jacfwd``) at the optimum.

Default method ``"lm"``: optimistix's Levenberg–Marquardt, run twice — once on the
unconstrained vector ``z`` and once on the rescaled vector ``w = (z − z₀)/|z₀|`` (a
diagonal variable scaling; components with ``z₀ = 0`` keep scale 1) — and then
restarted from the better of the two end points; the best point found is returned.
This "scaling and restart inside the solver" is what lets the default settings pass all
27 NIST StRD nonlinear problems from both starting points.

Covariance convention: from the SVD of the column-equilibrated weighted Jacobian
:math:`J D^{-1} = U S V^\\mathsf{T}` (``D`` = column norms), singular values below
``rcond · S_max`` are treated as zero, and
:math:`C = s^2 D^{-1} V S^{-2} V^\\mathsf{T} D^{-1}` with :math:`s^2 = \\chi^2/(n-p)`
when no ``sigma`` is given (NIST's and lmfit's convention) and :math:`s^2 = 1` when it is.
``JᵀJ`` is never formed or inverted.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from functools import partial
from types import MappingProxyType
from typing import Any, cast

import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from ..internal import require_x64
from ._identifiability import analyse
from ._losses import check_loss
from ._params import Param, ParamSpace
from ._profile import profile_likelihood, set_solver
from ._results import LeastSquaresResult
from ._rows import RowSpec, initial_residual, raw, rows_x, rows_z, values_z
from ._status import FitStatus, from_optimistix

__all__ = ["least_squares"]

METHODS = ("lm", "dogleg", "gauss_newton", "indirect_lm", "bfgs", "nonlinear_cg", "lbfgsb")
NAN_POLICIES = ("raise", "omit")

_LS_SOLVERS = {
    "lm": optx.LevenbergMarquardt,
    "dogleg": optx.Dogleg,
    "gauss_newton": optx.GaussNewton,
    "indirect_lm": optx.IndirectLevenbergMarquardt,
}
_MINIMISERS = {"bfgs": optx.BFGS, "nonlinear_cg": optx.NonlinearCG}


# --------------------------------------------------------------------------- checks
def check_params(params, where: str, *, batched: bool = False) -> ParamSpace:
    """Validate ``params`` (a non-empty dict of Param) and build its ParamSpace."""
    if not isinstance(params, Mapping):
        raise TypeError(
            f"{where}: params must be a dict mapping names to invphys.fit.Param; got "
            f"{type(params).__name__}"
        )
    for name, p in params.items():
        if not isinstance(p, Param):
            raise TypeError(
                f"{where}: params[{name!r}] must be an invphys.fit.Param; got "
                f"{type(p).__name__} (wrap a number as Param({p!r}))"
            )
        if not batched and p.batch_size is not None:
            raise ValueError(
                f"{where}: params[{name!r}] has a batched (array) value of length "
                f"{p.batch_size}; use least_squares_batch for many problems"
            )
    return ParamSpace(params)


def check_method(method: str) -> None:
    """Raise for an unknown method name, listing the choices."""
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")


def check_nan_policy(nan_policy: str) -> None:
    """Raise for an unknown NaN policy."""
    if nan_policy not in NAN_POLICIES:
        raise ValueError(
            f"unknown nan_policy {nan_policy!r}; choose one of {', '.join(NAN_POLICIES)}"
        )


def check_args(args, where: str) -> tuple:
    """``args`` must be a tuple or list (of the extra arguments of ``residuals``)."""
    if not isinstance(args, tuple | list):
        raise TypeError(
            f"{where}: args must be a tuple of the extra arguments of residuals, e.g. "
            f"args=(x, y); got {type(args).__name__}"
        )
    return tuple(args)


def call_residuals(thunk, space: ParamSpace, where: str):
    """Run the first evaluation; a missing parameter name becomes a clear error."""
    try:
        return thunk()
    except KeyError as err:
        key = err.args[0] if err.args else None
        if isinstance(key, str) and key not in space.names:
            raise KeyError(
                f"{where}: residuals asked for parameter {key!r}, which is not in params "
                f"(params has {list(space.names)}); add it as a Param (fixed=True for a "
                "known value)"
            ) from None
        raise


def _nan_locations(args) -> list[str]:
    out = []
    for i, a in enumerate(args):
        try:
            arr = np.asarray(a, dtype=float)
        except (TypeError, ValueError):
            continue
        bad = np.argwhere(~np.isfinite(arr))
        if bad.size:
            idx = [tuple(int(v) for v in b) if arr.ndim > 1 else int(b[0]) for b in bad[:10]]
            more = f" (and {len(bad) - 10} more)" if len(bad) > 10 else ""
            out.append(f"args[{i}] (shape {arr.shape}) is NaN/inf at {idx}{more}")
    return out


def check_initial_residual(r0, args, nan_policy: str, where: str) -> np.ndarray:
    """Check shape and finiteness of the residual at the start; return the valid mask."""
    r0 = np.asarray(r0)
    if r0.ndim != 1:
        raise ValueError(
            f"{where}: residuals must return a 1-D array; got shape {r0.shape} "
            "(return jnp.ravel(...) of your residuals)"
        )
    if r0.size == 0:
        raise ValueError(f"{where}: residuals returned an empty array; nothing to fit")
    finite = np.isfinite(r0)
    if finite.all():
        return finite
    bad = np.flatnonzero(~finite)
    shown = bad[:10].tolist()
    more = f" (and {bad.size - 10} more)" if bad.size > 10 else ""
    locs = _nan_locations(args)
    if nan_policy == "raise" or not finite.any():
        if locs:
            cause = "; ".join(locs)
            fix = "remove those points or pass nan_policy='omit' to mask them"
        else:
            cause = "no NaN in args: the residual function itself is not finite there"
            fix = (
                "check the model at the initial values (or, if these are missing data held "
                "elsewhere, pass nan_policy='omit')"
            )
        if not finite.any():
            fix = "every residual is non-finite; " + fix
        raise ValueError(
            f"{where}: residuals are NaN/inf at the start at {bad.size} of {r0.size} "
            f"indices {shown}{more}; {cause}; {fix}"
        )
    return finite


def check_sigma(sigma, shape, where: str):
    """``sigma``: None, or positive finite values broadcastable to the residuals."""
    if sigma is None:
        return None
    s = np.asarray(sigma, dtype=float)
    try:
        s = np.broadcast_to(s, shape)
    except ValueError:
        raise ValueError(
            f"{where}: sigma of shape {np.shape(sigma)} does not match the residuals' shape {shape}"
        ) from None
    if not np.all(np.isfinite(s) & (s > 0)):
        bad = np.flatnonzero(~(np.isfinite(s) & (s > 0)))[:10].tolist()
        raise ValueError(f"{where}: sigma must be positive and finite; bad at indices {bad}")
    return s


# ------------------------------------------------------------------------- problem
@partial(jax.jit, static_argnums=0)
def _initial_residual(spec: RowSpec, z0, fixed_vec, args):
    return initial_residual(spec, z0, fixed_vec, args)


#: The rows' traced inputs: (fixed values, mask, weights).
_Dyn = tuple[jax.Array, jax.Array, jax.Array]


@partial(jax.jit, static_argnums=0)
def _post(spec: RowSpec, x, z, dyn: _Dyn, args):
    fixed_vec, mask, w = dyn
    return (
        jax.jacfwd(lambda xx: rows_x(spec, xx, fixed_vec, mask, w, args))(x),
        rows_x(spec, x, fixed_vec, mask, w, args),
        raw(spec, values_z(spec.space, z, fixed_vec), mask, args),
    )


@dataclasses.dataclass(frozen=True)
class _Problem:
    space: ParamSpace  # the user's (with initial values)
    spec: RowSpec
    dyn: _Dyn
    n_rows: int
    mask: np.ndarray

    def rows(self, z, args):
        return rows_z(self.spec, z, *self.dyn, args)

    def rows_x(self, x, args):
        return rows_x(self.spec, x, *self.dyn, args)


def build_problem(residuals, space, mask, sigma, loss, f_scale, use_priors) -> _Problem:
    """Wrap the user residual into the solver's row function (weights, mask, loss, priors)."""
    spec = RowSpec.build(
        residuals,
        space,
        loss=loss,
        f_scale=f_scale,
        use_priors=use_priors,
        masked=not bool(mask.all()),
        weighted=sigma is not None,
    )
    fixed_vec = jnp.asarray([float(space.params[n].value) for n in space.fixed], dtype=float)
    w = jnp.ones(mask.shape) if sigma is None else jnp.asarray(1.0 / sigma)
    dyn = (fixed_vec, jnp.asarray(mask), w)
    return _Problem(space, spec, dyn, int(mask.size), mask)


def _cost(fn, z, args):
    r = fn(z, args)
    c = 0.5 * jnp.sum(r * r)
    return jnp.where(jnp.isfinite(c), c, jnp.inf)


def _run(method, fn, y0, a, max_steps, rtol, atol):
    if method in _LS_SOLVERS:
        solver = _LS_SOLVERS[method](rtol=rtol, atol=atol)
        return optx.least_squares(fn, solver, y0, a, max_steps=max_steps, throw=False)
    solver = _MINIMISERS[method](rtol=rtol, atol=atol)

    def obj(y, aa):
        r = fn(y, aa)
        return 0.5 * jnp.sum(r * r)

    return optx.minimise(obj, solver, y0, a, max_steps=max_steps, throw=False)


@partial(jax.jit, static_argnums=(0, 1))
def _solve_jit(spec: RowSpec, opts: tuple, z0, dyn: _Dyn, args):
    method, max_steps, rtol, atol = opts

    def fn(z, a):
        return rows_z(spec, z, *dyn, a)

    if method != "lm":
        sol = _run(method, fn, z0, args, max_steps, rtol, atol)
        return sol.value, from_optimistix(sol.result), sol.stats["num_steps"][None]
    # three solves of one traced form (compiled once, inside a scan):
    # 0: z itself; 1: z scaled by |z0|; 2: restart from the better end point.
    ones = jnp.ones_like(z0)
    scales = jnp.stack([ones, jnp.where(jnp.abs(z0) > 0, jnp.abs(z0), 1.0), ones])

    def fn_w(wv, a):
        base, sc, aa = a
        return fn(base + sc * wv, aa)

    def one(carry, inp):
        z_best, c_best, _ = carry
        sc, i = inp
        base = jnp.where(i == 2, z_best, z0)
        sol = _run(method, fn_w, jnp.zeros_like(z0), (base, sc, args), max_steps, rtol, atol)
        z_i = base + sc * sol.value
        c_i = _cost(fn, z_i, args)
        better = c_i <= c_best
        z_best = jnp.where(better, z_i, z_best)
        c_best = jnp.where(better, c_i, c_best)
        # the status is the last (restart) solve's
        code = from_optimistix(sol.result)
        return (z_best, c_best, code), sol.stats["num_steps"]

    init = (z0, _cost(fn, z0, args), jnp.asarray(int(FitStatus.OK)))
    (z_final, _, code), steps = jax.lax.scan(one, init, (scales, jnp.arange(3)))
    return z_final, code, steps  # steps: one count per solve


def _solve_optx(problem: _Problem, method, z0, args, *, max_steps, rtol, atol):
    """Return ``(z, status, steps, detail)``; the status from optimistix's ``RESULTS``,
    ``steps`` one count per solve (``lm``: three, each at most ``max_steps``)."""
    opts = (method, int(max_steps), float(rtol), float(atol))
    z, code, steps = _solve_jit(problem.spec, opts, z0, problem.dyn, args)
    return z, FitStatus(int(code)), tuple(int(k) for k in np.asarray(steps)), ""


@partial(jax.jit, static_argnums=(0, 1))
def _lbfgsb_jit(spec: RowSpec, opts: tuple, x0, bounds, dyn: _Dyn, args):
    """jaxopt's L-BFGS-B on ½Σr² in the physical (bounded) space, compiled once per row
    function and options (the rounds of fit_problem and repeated fits reuse it)."""
    import jaxopt  # archived upstream: imported only for this bounded solver

    max_steps, rtol, atol = opts

    def rows(x, a):
        return rows_x(spec, x, *dyn, a)

    def obj(x, a):
        r = rows(x, a)
        return 0.5 * jnp.sum(r * r)

    # The gradient tolerance is relative to the largest gradient the residuals could give
    # at the start, max_j |J_j| |r| (≥ |g0|): relative to |g0| alone it is out of reach
    # when the start is already the optimum (g0 ≈ 0, e.g. the second round of fit_problem
    # with white noise), and the solver ran to max_steps and reported no convergence.
    g0 = jax.grad(obj)(x0, args)
    r0 = rows(x0, args)
    j0 = jax.jacfwd(rows)(x0, args)
    g_scale = jnp.maximum(
        jnp.max(jnp.abs(g0)), jnp.max(jnp.linalg.norm(j0, axis=0)) * jnp.linalg.norm(r0)
    )
    tol = jnp.maximum(atol, rtol * g_scale)
    # a traced tolerance (jaxopt compares it with the error inside its while_loop; its
    # annotation says float)
    solver = jaxopt.LBFGSB(fun=obj, maxiter=max_steps, tol=cast(float, tol))
    res = solver.run(x0, bounds=bounds, a=args)
    return res.params, res.state.iter_num, res.state.error, tol


def _solve_lbfgsb(problem: _Problem, z0, args, *, max_steps, rtol, atol):
    try:
        import jaxopt  # noqa: F401  (archived upstream: imported only for this solver)
    except ImportError as err:  # pragma: no cover - jaxopt is a core dependency
        raise ImportError("method='lbfgsb' needs jaxopt (pip install jaxopt)") from err
    space = problem.space
    lo = jnp.asarray(
        [-jnp.inf if space.params[n].lower is None else space.params[n].lower for n in space.free]
    )
    hi = jnp.asarray(
        [jnp.inf if space.params[n].upper is None else space.params[n].upper for n in space.free]
    )
    x0 = space.free_vector(space.to_values(z0))
    opts = (int(max_steps), float(rtol), float(atol))
    x, n_iter, err, tol = _lbfgsb_jit(problem.spec, opts, x0, (lo, hi), problem.dyn, args)
    # back to the unconstrained space, nudging points exactly on a bound just inside it
    span = jnp.where(jnp.isfinite(hi - lo), hi - lo, jnp.maximum(jnp.abs(x), 1.0))
    eps = 1e-12 * span
    x_in = jnp.clip(x, lo + eps, hi - eps)
    z = space.to_unconstrained({n: x_in[i] for i, n in enumerate(space.free)})
    n_iter, err, tol = int(n_iter), float(err), float(tol)
    # the status from jaxopt's state: the stopping test met, the iteration limit, or a stop
    # before either (a failed line search)
    if bool(err <= tol) and n_iter < max_steps:
        status, detail = FitStatus.OK, ""
    else:
        status = FitStatus.NOT_CONVERGED if n_iter >= max_steps else FitStatus.STALLED
        detail = f"projected-gradient norm {err:.3g} > {tol:.3g}"
    return z, status, (int(n_iter),), detail


# ----------------------------------------------------------------------- covariance
def covariance_from_jacobian(jw: np.ndarray, rcond: float):
    """Pseudo-inverse of ``JᵀJ`` from the SVD of the column-equilibrated ``J``.

    Returns ``(cov, singular)``: the covariance (scale 1) and a per-column flag for
    columns that load (``|v| > 0.05``) on a direction with a singular value below
    ``rcond · S_max``, or whose column is zero.
    """
    p = jw.shape[1]
    col = np.linalg.norm(jw, axis=0)
    zero = ~(col > 0)
    d = np.where(zero, 1.0, col)
    js = jw / d[None, :]
    _, s, vt = np.linalg.svd(js, full_matrices=True)
    s_full = np.zeros(p)
    s_full[: s.size] = s
    smax = s_full.max() if p else 0.0
    keep = s_full > rcond * smax
    inv = np.where(keep, 1.0 / np.where(keep, s_full, 1.0) ** 2, 0.0)
    cov_s = (vt.T * inv[None, :]) @ vt
    cov = cov_s / np.outer(d, d)
    dropped = vt[~keep]
    singular = zero.copy()
    if dropped.size:
        singular |= np.any(np.abs(dropped) > 0.05, axis=0)
    return cov, singular


def _finish(
    problem: _Problem,
    z,
    args,
    *,
    sigma,
    rcond,
    status: FitStatus,
    n_steps,
    max_steps,
    detail,
    method,
    loss,
) -> LeastSquaresResult:
    space = problem.space
    z = jnp.asarray(z)
    values_j = space.to_values(z)
    values = {n: float(values_j[n]) for n in space.names}
    initial = {n: float(space.params[n].value) for n in space.names}
    x = np.asarray([values[n] for n in space.free])
    jw, rows, r_raw = (
        np.asarray(v, dtype=float)
        for v in _post(problem.spec, jnp.asarray(x), z, problem.dyn, args)
    )
    n_rows = problem.n_rows
    mask = problem.mask
    r_raw = np.where(mask, r_raw, np.nan)
    rw = r_raw if sigma is None else r_raw / sigma
    n = int(mask.sum())
    p = space.n_free
    chi2 = float(np.nansum(rw * rw))
    dof = n - p
    redchi = chi2 / dof if dof > 0 else math.nan
    rmse = float(math.sqrt(np.nansum(r_raw * r_raw) / n))
    with np.errstate(divide="ignore"):
        aic = float(n * math.log(chi2 / n) + 2 * p) if chi2 > 0 else -math.inf
        bic = float(n * math.log(chi2 / n) + p * math.log(n)) if chi2 > 0 else -math.inf
    finite_end = bool(np.all(np.isfinite(rows)))
    if not finite_end and status.converged:
        status = FitStatus.STALLED

    # data rows scaled by 1/s when no sigma (prior rows are already absolute)
    scaled = sigma is None
    if scaled:
        s2_rows = float(np.sum(rows[:n_rows] ** 2)) / dof if dof > 0 else math.nan
    else:
        s2_rows = 1.0
    jw_scaled = jw.copy()
    if scaled and np.isfinite(s2_rows) and s2_rows > 0:
        jw_scaled[:n_rows] /= math.sqrt(s2_rows)

    at_bound = space.at_bound(values)
    reason: dict[str, str | None] = {n: None for n in space.names}
    col = np.linalg.norm(jw, axis=0)
    for j, name in enumerate(space.free):
        if at_bound[name]:
            reason[name] = "at a bound"
        elif col[j] == 0 and abs(x[j] - initial[name]) <= 1e-12 * max(abs(initial[name]), 1e-300):
            reason[name] = "unchanged from the start"
    use = [j for j, nme in enumerate(space.free) if reason[nme] is None]
    cov = np.full((p, p), np.nan)
    # an exact fit (χ² = 0) without sigma: the scaled covariance is exactly zero
    exact = scaled and s2_rows == 0.0
    if use and not (scaled and not np.isfinite(s2_rows)):
        sub = jw_scaled[:, use]
        if np.all(np.isfinite(sub)):
            c, singular = covariance_from_jacobian(sub, rcond)
            if exact:
                c = 0.0 * c
            good = [use[k] for k in range(len(use)) if not singular[k]]
            for k, j in enumerate(use):
                if singular[k]:
                    reason[space.free[j]] = "singular direction"
            gi = [k for k in range(len(use)) if not singular[k]]
            if good:
                cov[np.ix_(good, good)] = c[np.ix_(gi, gi)]
        else:
            for j in use:
                reason[space.free[j]] = "singular direction"
    elif use:
        for j in use:
            reason[space.free[j]] = "no degrees of freedom (n_data ≤ n_free)"
    se = np.sqrt(np.where(np.diag(cov) >= 0, np.diag(cov), np.nan))
    if np.all(np.isnan(se)):
        cov_out = corr = None
    else:
        cov_out = cov
        with np.errstate(invalid="ignore", divide="ignore"):
            corr = cov / np.outer(se, se)
    stderr = {n: math.nan for n in space.names}
    for j, name in enumerate(space.free):
        stderr[name] = float(se[j])
    convention = (
        "Gauss–Newton (Laplace) covariance from the SVD of the exact Jacobian at the optimum, "
        + (
            "scaled by the reduced chi-square chi2/(n-p) (no sigma given; NIST/lmfit convention)"
            if scaled
            else "not scaled (sigma given: absolute weights)"
        )
        + f"; singular values below rcond={rcond:g}·S_max dropped"
    )
    # converged with a rank-deficient Jacobian (as least_squares_batch: a zero column or
    # a singular direction)
    if status == FitStatus.OK and any(
        reason[nme] in ("singular direction", "unchanged from the start") for nme in space.free
    ):
        status = FitStatus.SINGULAR
    message = _message(status, n_steps, max_steps, detail)
    if not finite_end:
        message = "the residuals are not finite at the end point; " + message
    not_bound = [j for j, nme in enumerate(space.free) if not at_bound[nme]]
    ident = analyse(
        jw_scaled[:, not_bound],
        tuple(space.free[j] for j in not_bound),
        values,
        corr,
        space.free,
        tuple(nme for nme in space.free if at_bound[nme]),
        rcond=rcond,
    )
    return LeastSquaresResult(
        values=MappingProxyType(values),
        stderr=MappingProxyType(stderr),
        stderr_reason=MappingProxyType(reason),
        initial=MappingProxyType(initial),
        units=MappingProxyType(space.units()),
        free=space.free,
        covariance=cov_out,
        correlation=corr,
        covariance_scaled=scaled,
        covariance_convention=convention,
        at_bound=MappingProxyType(at_bound),
        status=status,
        converged=status.converged,
        message=message,
        method=method,
        loss=loss,
        n_data=n,
        n_free=p,
        chi2=chi2,
        redchi=redchi,
        rmse=rmse,
        aic=aic,
        bic=bic,
        residual=r_raw,
        n_steps=int(sum(n_steps)),
        solve_steps=tuple(int(k) for k in n_steps),
        identifiability=ident,
        unconstrained=np.asarray(z),
        jacobian=jw,
    )


def _scatter(where: np.ndarray, values: np.ndarray) -> np.ndarray:
    """A boolean array shaped as ``where``: ``values`` at its True entries, False elsewhere."""
    out = np.zeros(where.shape, dtype=bool)
    out[where] = values
    return out


def _message(status: FitStatus, n_steps: tuple[int, ...], max_steps: int, detail: str) -> str:
    """The result's message, from its status (and the solver's detail, if any).

    ``n_steps`` has one count per solve, each at most ``max_steps``; the status is the last
    solve's, so the message counts its steps and names the earlier solves separately.
    """
    last = n_steps[-1]
    steps = f"{last} step" + ("" if last == 1 else "s")
    if status == FitStatus.OK:
        msg = f"converged in {steps}"
    elif status == FitStatus.SINGULAR:
        msg = f"converged in {steps}; the Jacobian is rank deficient (see stderr_reason)"
    elif status == FitStatus.NOT_CONVERGED:
        msg = f"did not converge within max_steps={max_steps}"
    else:
        msg = f"stopped after {steps}: {status.message}"
    if len(n_steps) > 1:
        each = ", ".join(str(k) for k in n_steps[:-1]) + f" and {last}"
        msg += (
            f" (the last of {len(n_steps)} solves: {each} steps, each at most "
            f"max_steps={max_steps})"
        )
    return f"{msg} ({detail})" if detail else msg


# --------------------------------------------------------------------------- public
def least_squares(
    residuals: Callable[..., Any],
    params: Mapping[str, Param],
    args: tuple = (),
    *,
    method: str = "lm",
    loss: str = "linear",
    f_scale: float = 1.0,
    sigma=None,
    nan_policy: str = "raise",
    use_priors: bool = False,
    max_steps: int = 2000,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    rcond: float = 1e-10,
    profile: bool = False,
    row_mask=None,
) -> LeastSquaresResult:
    """Fit the free parameters of ``params`` by (robust, optionally MAP) least squares.

    Parameters
    ----------
    residuals
        ``residuals(values, *args) -> 1-D array``: ``values`` is a dict of every
        parameter's value (JAX scalars); returns model − data. Must be JAX-traceable.
        [the data's unit]
    params
        ``dict[str, Param]``: initial values, bounds, priors, fixed flags, units.
    args
        Extra arguments passed to ``residuals`` (data arrays, drivers).
    method
        ``"lm"`` (default; optimistix Levenberg–Marquardt with internal scaling and a
        restart, module docstring), ``"dogleg"``, ``"gauss_newton"``, ``"indirect_lm"``
        (optimistix least-squares solvers), ``"bfgs"``, ``"nonlinear_cg"`` (optimistix
        minimisers on ½Σr²), or ``"lbfgsb"`` (jaxopt's bounded L-BFGS-B, in constrained
        space with the bounds as a box).
    loss
        ``"linear"``, ``"soft_l1"``, ``"huber"``, ``"cauchy"``, ``"arctan"`` as
        :func:`scipy.optimize.least_squares` defines them (see ``invphys.fit._losses``).
    f_scale
        Soft margin between inlier and outlier residuals for robust losses, in units of
        the weighted residual (``r/σ``).
    sigma
        Standard deviation of each residual (scalar or array broadcastable to the
        residuals). [the data's unit] With ``sigma`` the covariance is absolute;
        without, it is scaled by ``chi2/(n − p)``.
    nan_policy
        ``"raise"`` (default): non-finite residuals at the start raise, naming the
        indices (and where NaN sits in ``args``). ``"omit"``: those residuals are masked
        out of the fit (``n_data`` counts the rest).
    use_priors
        Add each free parameter's prior as residual rows (a MAP fit): a Normal prior as
        ``(x − μ)/σ``, any other non-uniform prior as ``sqrt(−2 log p(x) + c)``
        (``invphys.fit._losses``).
    max_steps
        Step limit of each internal solve.
    rtol, atol
        Relative and absolute tolerances of the optimistix stopping rule (on the step in
        the unconstrained space and on the cost).
    rcond
        Relative singular-value cut-off of the covariance and identifiability analysis.
    profile
        Also compute profile likelihoods of the parameters the identifiability analysis
        flags (stored in ``result.identifiability.profiles``).
    row_mask
        Boolean, shaped as the residuals: the rows to fit. Rows outside it are ignored
        whatever their value (padding that lets problems of different lengths share one
        compiled solver, as :func:`~invphys.fit.fit_problem` does); ``n_data`` counts the
        rows inside it, and ``result.residual`` is NaN outside.

    Returns
    -------
    LeastSquaresResult
        Values, standard errors (or the reason there is none), covariance and
        correlation, statistics and the identifiability report. Nothing is printed.

    Examples
    --------
    >>> import jax, jax.numpy as jnp
    >>> jax.config.update("jax_enable_x64", True)
    >>> from invphys.fit import Param, least_squares
    >>> t = jnp.linspace(0.0, 4.0, 20)
    >>> y = 3.0 * jnp.exp(-0.7 * t)
    >>> def residuals(v, t, y):
    ...     return v["a"] * jnp.exp(-v["k"] * t) - y
    >>> fit = least_squares(residuals, {"a": Param(1.0), "k": Param(0.1, lower=0.0)}, (t, y))
    >>> fit.status.name, fit.converged, round(fit.values["a"], 6), round(fit.values["k"], 6)
    ('OK', True, 3.0, 0.7)
    """
    require_x64("least_squares")
    where = "least_squares"
    if not callable(residuals):
        raise TypeError(f"{where}: residuals must be callable; got {type(residuals).__name__}")
    check_method(method)
    check_loss(loss, f_scale)
    check_nan_policy(nan_policy)
    args = check_args(args, where)
    space = check_params(params, where)
    if not (isinstance(max_steps, int) and max_steps > 0):
        raise ValueError(f"{where}: max_steps must be a positive integer; got {max_steps!r}")
    z0 = space.z0
    mask = np.ones(1, dtype=bool)
    problem = build_problem(residuals, space, mask, None, loss, f_scale, use_priors)
    r0 = np.asarray(
        call_residuals(
            lambda: _initial_residual(problem.spec, z0, problem.dyn[0], args), space, where
        )
    )
    if row_mask is not None:
        row_mask = np.asarray(row_mask, dtype=bool)
        if row_mask.shape != r0.shape:
            raise ValueError(
                f"{where}: row_mask of shape {row_mask.shape} does not match the residuals' "
                f"shape {r0.shape}"
            )
        mask = _scatter(row_mask, check_initial_residual(r0[row_mask], args, nan_policy, where))
    else:
        mask = check_initial_residual(r0, args, nan_policy, where)
    sigma_arr = check_sigma(sigma, r0.shape, where)
    problem = build_problem(residuals, space, mask, sigma_arr, loss, f_scale, use_priors)
    if method == "lbfgsb":
        z, status, steps, detail = _solve_lbfgsb(
            problem, z0, args, max_steps=max_steps, rtol=rtol, atol=atol
        )
    else:
        z, status, steps, detail = _solve_optx(
            problem, method, z0, args, max_steps=max_steps, rtol=rtol, atol=atol
        )
    result = _finish(
        problem,
        z,
        args,
        sigma=sigma_arr,
        rcond=rcond,
        status=status,
        n_steps=steps,
        max_steps=max_steps,
        detail=detail,
        method=method,
        loss=loss,
    )
    if profile and result.identifiability.flagged:
        opts: dict[str, Any] = dict(
            method=method,
            loss=loss,
            f_scale=f_scale,
            sigma=sigma,
            nan_policy=nan_policy,
            use_priors=use_priors,
            max_steps=max_steps,
            rtol=rtol,
            atol=atol,
            rcond=rcond,
            row_mask=row_mask,
        )
        profiles = {
            name: profile_likelihood(residuals, params, name, args, result=result, **opts)
            for name in result.identifiability.flagged
        }
        ident = dataclasses.replace(result.identifiability, profiles=MappingProxyType(profiles))
        result = dataclasses.replace(result, identifiability=ident)
    return result


set_solver(least_squares)  # profile_likelihood's re-fits (without importing this module)
