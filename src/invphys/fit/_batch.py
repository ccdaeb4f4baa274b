"""Many independent least-squares problems with one compiled solve.

``least_squares_batch(residuals, params, args)`` fits ``B`` problems that share one
residual function: every :class:`~invphys.fit.Param` may carry a 1-D array value (one
initial value per problem: the leading batch axis), and every argument in ``args`` with
``in_axes`` 0 carries a leading axis of length ``B`` (``in_axes=None`` shares it across
problems, as in :func:`jax.vmap`).

Solver: a hand-written Levenberg–Marquardt in pure JAX, ``vmap``-ped over problems.
Each step forms the small normal equations of the column-scaled problem
(Moré's scaling: ``D = diag(d)``, ``d_j`` the running maximum of the Jacobian's column
norms), solves :math:`(J_s^\\mathsf{T}J_s + \\lambda I)\\,\\delta_s = -J_s^\\mathsf{T} r`
by Cholesky, accepts the step when the gain ratio exceeds 1e-4 and updates
:math:`\\lambda` by Nielsen's rule. One Jacobian (``jax.jacfwd``) per step, computed at the
trial point together with its residual; only ``JᵀJ``, ``Jᵀr`` and the cost are carried,
so memory per problem is O(p²).

Stragglers: a ``vmap``-ped ``while_loop`` runs every lane until the slowest converges.
Here the solve runs in *rounds* of at most ``steps_per_round`` steps (a ``while_loop``;
converged lanes are frozen) that end as soon as no lane still runs or, in batches of 64 or
more, once at most a quarter of the lanes do. After each round the unconverged problems
are gathered into a smaller batch (padded to a power of two, so only a handful of shapes are
ever compiled) and the next round runs on those alone. The compiled round is cached on the residual function and
the static configuration, so repeated calls (chunks, frames) do not recompile.

Devices: every batched stage (the start, the rounds, the covariance's Jacobian) runs as one
``jax.shard_map`` computation over the local devices of the default backend (``fit._devices``;
one device: unchanged), each device on its block of lanes with its own round loop; the lane
count is padded to a multiple of the device count. A residual that calls LAPACK stays on one
device (XLA:CPU's batched LAPACK kernels deadlock its thread pool when several devices run
them at once), and the covariance's SVD runs on one device.

Covariance per problem: as :func:`~invphys.fit.least_squares` (SVD of the
column-equilibrated exact Jacobian in constrained units, scaled by χ²/(n − p) when no
``sigma`` is given).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from functools import partial
from types import MappingProxyType
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from ..internal import require_x64
from ._devices import lane_mesh, over_devices, padded
from ._least_squares import call_residuals, check_args, check_params
from ._losses import check_loss
from ._params import Param, ParamSpace
from ._rows import RowSpec, initial_residual, raw, rows_from_raw, rows_z, values_x, values_z
from ._status import BATCH_CODES, FitStatus

__all__ = ["BatchResult", "BatchStatus", "least_squares_batch"]

BATCH_NAN_POLICIES = ("raise", "omit", "mark")


#: Per-problem status of :func:`least_squares_batch`: :class:`~invphys.fit.FitStatus` under
#: its older name (codes 0–6; 7–9 are per-pixel codes this solver never sets).
BatchStatus = FitStatus


@dataclasses.dataclass(frozen=True)
class BatchResult:
    """Result of :func:`least_squares_batch`; every array has the batch axis first.

    Attributes
    ----------
    values, stderr
        Per parameter, arrays of shape ``(B,)``: best-fit values (NaN for problems that
        were not fitted) and one-sigma standard errors (NaN where not estimable and for
        every problem whose status is not ``OK``/``SINGULAR``). [unit]
    status
        ``(B,)`` int array of :class:`~invphys.fit.FitStatus` (``BatchStatus``) codes
        0–6.
    success
        ``status == OK``.
    stderr_singular
        Per free parameter, ``(B,)`` bool: its standard error was not estimable
        (singular direction).
    at_bound
        Per free parameter, ``(B,)`` bool.
    covariance
        ``(B, p, p)`` covariance of the free parameters (``free`` order).
    free
        Names of the free parameters.
    units
        Unit strings by name.
    n_valid
        ``(B,)`` number of finite residuals used.
    n_steps
        ``(B,)`` LM steps taken.
    chi2, redchi, rmse
        ``(B,)``: weighted χ², χ²/(n_valid − p), RMS of the unweighted residuals.
    covariance_scaled
        True when scaled by the reduced χ² (no ``sigma``).
    n_rounds
        Rounds run (see module docstring).
    """

    values: Mapping[str, np.ndarray]
    stderr: Mapping[str, np.ndarray]
    status: np.ndarray
    success: np.ndarray
    stderr_singular: Mapping[str, np.ndarray]
    at_bound: Mapping[str, np.ndarray]
    covariance: np.ndarray
    free: tuple[str, ...]
    units: Mapping[str, str | None]
    n_valid: np.ndarray
    n_steps: np.ndarray
    chi2: np.ndarray
    redchi: np.ndarray
    rmse: np.ndarray
    covariance_scaled: bool
    n_rounds: int

    @property
    def batch_size(self) -> int:
        """Number of problems."""
        return int(self.status.shape[0])

    def counts(self) -> dict[str, int]:
        """Number of problems per status name (the codes 0–6 this solver sets)."""
        return {s.name: int(np.sum(self.status == s)) for s in BATCH_CODES}

    def summary(self) -> str:
        """The status counts in words."""
        c = self.counts()
        parts = [f"{v} {k}" for k, v in c.items() if v]
        return f"{self.batch_size} problems: " + ", ".join(parts)


# ------------------------------------------------------------------ static configuration
@dataclasses.dataclass(frozen=True)
class _Config:
    """The static part of a batched solve: the rows (shared with least_squares) and the
    solver's settings; hashed on the residual function's identity (through ``rows``)."""

    rows: RowSpec
    in_axes: tuple
    steps_per_round: int
    rtol: float
    atol: float
    gtol: float
    rcond: float
    #: LM steps a problem may take in all (the rounds' budget). [1]
    step_cap: int = 2**31 - 1
    #: The local devices the lanes are split over (``None``: one device, no split).
    mesh: Any = None

    @property
    def lanes_multiple(self) -> int:
        """Every batch's lane count is a multiple of this (the mesh size)."""
        return 1 if self.mesh is None else int(self.mesh.size)

    @property
    def space(self) -> ParamSpace:
        return self.rows.space

    @property
    def weighted(self) -> bool:
        return self.rows.weighted


def _lane_rows(cfg, space, z, fixed_vec, mask, w, args):
    return rows_z(cfg.rows, z, fixed_vec, mask, w, args)


def _axes(cfg: _Config):
    return (0, 0, 0, 0 if cfg.weighted else None, *cfg.in_axes)


def _lane_jac(cfg, space, z, fixed_vec, mask, w, args):
    def f(zz):
        r = _lane_rows(cfg, space, zz, fixed_vec, mask, w, args)
        return r, r

    jac, r = jax.jacfwd(f, has_aux=True)(z)
    return r, jac


_RUNNING, _CONVERGED, _STALLED = 0, 1, 2
#: Batches of at least this many lanes end a round early when few lanes still run.
_SPLIT_BATCH = 64


def _lane_init(cfg, z, fixed_vec, mask, w, *args):
    space = cfg.space
    r, jac = _lane_jac(cfg, space, z, fixed_vec, mask, w, args)
    a = jac.T @ jac
    g = jac.T @ r
    c = 0.5 * jnp.sum(r * r)
    d = jnp.sqrt(jnp.diagonal(a))
    finite = jnp.isfinite(c) & jnp.all(jnp.isfinite(a)) & jnp.all(jnp.isfinite(g))
    return dict(
        z=z,
        a=a,
        g=g,
        c=c,
        d=d,
        lam=jnp.asarray(1e-3),
        nu=jnp.asarray(2.0),
        code=jnp.where(finite, _RUNNING, _STALLED),
        steps=jnp.asarray(0),
        finite=finite,
    )


def _live(cfg, s):
    """Lanes that still take steps: running and within the step budget."""
    return (s["code"] == _RUNNING) & (s["steps"] < cfg.step_cap)


#: Up to this many free parameters the damped normal equations are solved by an unrolled
#: Cholesky in plain JAX operations; above it by LAPACK (whose batched kernels, run from
#: several devices at once, can deadlock XLA:CPU's thread pool: then the lanes stay on one
#: device, see :func:`_has_lapack`).
_UNROLLED_CHOLESKY = 8


def _spd_solve(a, b):
    """``a⁻¹ b`` for one symmetric positive definite ``(p, p)`` matrix by Cholesky
    (NaN where ``a`` is not positive definite, as LAPACK's)."""
    p = a.shape[0]
    if p > _UNROLLED_CHOLESKY:
        return jax.scipy.linalg.cho_solve((jnp.linalg.cholesky(a), True), b)
    low: dict[tuple[int, int], Any] = {}
    for j in range(p):
        ljj = jnp.sqrt(a[j, j] - sum((low[j, k] ** 2 for k in range(j)), jnp.zeros_like(b[0])))
        low[j, j] = ljj
        for i in range(j + 1, p):
            acc = sum((low[i, k] * low[j, k] for k in range(j)), jnp.zeros_like(b[0]))
            low[i, j] = (a[i, j] - acc) / ljj
    y: list[Any] = []
    for i in range(p):
        acc = sum((low[i, k] * y[k] for k in range(i)), jnp.zeros_like(b[0]))
        y.append((b[i] - acc) / low[i, i])
    x: list[Any] = [None] * p
    for i in reversed(range(p)):
        acc = sum((low[k, i] * x[k] for k in range(i + 1, p)), jnp.zeros_like(b[0]))
        x[i] = (y[i] - acc) / low[i, i]
    return jnp.stack(x)


def _lane_step(cfg, s, fixed_vec, mask, w, *args):
    """One Levenberg–Marquardt step of one problem (a lane that is not live is unchanged)."""
    space = cfg.space
    p = s["z"].shape[0]
    eye = jnp.eye(p)
    running = _live(cfg, s)
    d = jnp.maximum(s["d"], jnp.sqrt(jnp.diagonal(s["a"])))
    dd = jnp.where(d > 0, d, 1.0)
    a_s = s["a"] / (dd[:, None] * dd[None, :])
    g_s = s["g"] / dd
    c = s["c"]
    # gradient test (scaled cosine, MINPACK's gtol)
    gnorm = jnp.max(jnp.abs(g_s)) / jnp.sqrt(jnp.maximum(2.0 * c, 1e-300))
    conv_g = (gnorm <= cfg.gtol) | (c <= cfg.atol)
    delta_s = -_spd_solve(a_s + s["lam"] * eye, g_s)
    delta = delta_s / dd
    pred = -(s["g"] @ delta + 0.5 * delta @ (s["a"] @ delta))
    z_t = s["z"] + delta
    r_t, j_t = _lane_jac(cfg, space, z_t, fixed_vec, mask, w, args)
    c_t = 0.5 * jnp.sum(r_t * r_t)
    a_t = j_t.T @ j_t
    g_t = j_t.T @ r_t
    ok = (
        jnp.isfinite(c_t)
        & jnp.all(jnp.isfinite(delta))
        & jnp.all(jnp.isfinite(a_t))
        & jnp.all(jnp.isfinite(g_t))
        & (pred > 0)
    )
    rho = jnp.where(ok, (c - c_t) / jnp.where(pred > 0, pred, 1.0), -1.0)
    accept = ok & (rho > 1e-4)
    lam_acc = s["lam"] * jnp.maximum(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)
    lam = jnp.where(accept, lam_acc, s["lam"] * s["nu"])
    lam = jnp.maximum(lam, 1e-16)
    nu = jnp.where(accept, 2.0, 2.0 * s["nu"])
    dnorm = jnp.linalg.norm(dd * delta)
    xnorm = jnp.linalg.norm(dd * s["z"])
    conv_x = accept & (dnorm <= cfg.rtol * (xnorm + cfg.rtol))
    # MINPACK's ftol test: it does not need the step to be accepted (at the optimum,
    # rounding can make the actual reduction slightly negative)
    conv_f = ok & (jnp.abs(c - c_t) <= cfg.rtol * c) & (pred <= cfg.rtol * c)
    conv_a = accept & (c_t <= cfg.atol)
    # no step reduces the cost any more: converged if the gradient is small, else stalled
    no_progress = lam > 1e16
    conv_stall = no_progress & (gnorm <= 1e-6)
    stalled = no_progress & ~conv_stall
    new = dict(
        z=jnp.where(accept, z_t, s["z"]),
        a=jnp.where(accept, a_t, s["a"]),
        g=jnp.where(accept, g_t, s["g"]),
        c=jnp.where(accept, c_t, c),
        d=d,
        lam=lam,
        nu=nu,
        steps=s["steps"] + 1,
        finite=s["finite"],
    )
    code = jnp.where(
        conv_g | conv_x | conv_f | conv_a | conv_stall,
        _CONVERGED,
        jnp.where(stalled, _STALLED, _RUNNING),
    )
    # a converged-by-gradient lane does not take the trial step
    new = {k: jnp.where(conv_g & (k in ("z", "a", "g", "c")), s[k], v) for k, v in new.items()}
    new["code"] = code
    return jax.tree_util.tree_map(lambda o, n_: jnp.where(running, n_, o), s, new)


def _lane_round(cfg, state, fixed_vec, mask, w, *args):
    """Up to ``steps_per_round`` steps of one problem (stops when it is no longer live)."""

    def cond(c):
        return (c[0] < cfg.steps_per_round) & _live(cfg, c[1])

    def body(c):
        return c[0] + 1, _lane_step(cfg, c[1], fixed_vec, mask, w, *args)

    return jax.lax.while_loop(cond, body, (0, state))[1]


def _lane_final(cfg, z, fixed_vec, mask, w, n_valid, *args):
    """The statistics of one problem and its Jacobian in constrained units, weighted and
    column-equilibrated (``js``, the column norms ``dcol``, the zero columns ``zero``):
    :func:`_lane_cov` takes its covariance (apart: the SVD is a LAPACK call)."""
    space = cfg.space
    values = values_z(space, z, fixed_vec)
    x = jnp.stack([values[n] for n in space.free])

    def rows_of_x(xx):
        # the rows and the raw residual from one model evaluation (the Jacobian's primal)
        vals = values_x(space, xx, fixed_vec)
        r = raw(cfg.rows, vals, mask, args)
        rows = rows_from_raw(cfg.rows, r, vals, w)
        return rows, (rows, r)

    jac, (rows, r_raw) = jax.jacfwd(rows_of_x, has_aux=True)(x)
    rw = r_raw if w is None else r_raw * w
    m = mask.shape[0]
    p = x.shape[0]
    dof = n_valid - p
    chi2 = jnp.sum(rw * rw)
    rss_rows = jnp.sum(rows[:m] ** 2)
    if cfg.weighted:
        s2 = jnp.asarray(1.0)
    else:
        s2 = jnp.where(dof > 0, rss_rows / jnp.maximum(dof, 1), jnp.nan)
    scale_rows = jnp.concatenate([jnp.full((m,), 1.0 / jnp.sqrt(s2)), jnp.ones(rows.shape[0] - m)])
    jw = jac * scale_rows[:, None]
    col = jnp.linalg.norm(jw, axis=0)
    zero = ~(col > 0)
    dcol = jnp.where(zero, 1.0, col)
    js = jw / dcol[None, :]
    rmse = jnp.sqrt(jnp.sum(r_raw * r_raw) / jnp.maximum(n_valid, 1))
    redchi = jnp.where(dof > 0, chi2 / jnp.maximum(dof, 1), jnp.nan)
    return dict(x=x, js=js, dcol=dcol, zero=zero, chi2=chi2, redchi=redchi, rmse=rmse)


def _lane_cov(rcond, js, dcol, zero):
    """Covariance in constrained units of one problem (SVD of its equilibrated Jacobian)
    and its singular directions."""
    _, sv, vt = jnp.linalg.svd(js, full_matrices=False)
    keep = sv > rcond * sv[0]
    inv = jnp.where(keep, 1.0 / jnp.where(keep, sv, 1.0) ** 2, 0.0)
    cov = (vt.T * inv[None, :]) @ vt / (dcol[:, None] * dcol[None, :])
    singular = zero | jnp.any(jnp.where(keep[:, None], 0.0, jnp.abs(vt)) > 0.05, axis=0)
    return cov, singular


@partial(jax.jit, static_argnums=0)
def _cov_batch(rcond, js, dcol, zero):
    """:func:`_lane_cov` over a batch, on one device (never split: a batched LAPACK kernel
    run from several devices at once can deadlock XLA:CPU's thread pool)."""
    return jax.vmap(partial(_lane_cov, rcond))(js, dcol, zero)


def _lane_flags(cfg: _Config, n_lead: int) -> tuple[bool, ...]:
    """Which of ``(*lead, *args)`` carry the lane axis: the ``n_lead`` leading arrays do."""
    return (True,) * n_lead + tuple(ax == 0 for ax in cfg.in_axes)


_LAPACK_SEEN: dict = {}


def _has_lapack(cfg: _Config, z0, fixed, args_j) -> bool:
    """Whether one lane's residual (or its LM step) calls a LAPACK kernel (cached per
    configuration). XLA:CPU runs a batched LAPACK kernel's batch on its intra-op thread
    pool and waits for it from a thread of the same pool: run from several devices at once
    it can deadlock, so such lanes are not split over devices."""
    key = cfg
    if len(_LAPACK_SEEN) > 64:  # the keys hold residual functions alive: keep it small
        _LAPACK_SEEN.clear()
    if key not in _LAPACK_SEEN:
        one = dataclasses.replace(cfg, mesh=None)
        sel = np.zeros(1, dtype=int)
        text = _initial_batch.lower(
            one, jnp.asarray(z0[sel]), jnp.asarray(fixed[sel]), _take_args(args_j, cfg.in_axes, sel)
        ).as_text()
        _LAPACK_SEEN[key] = "lapack" in text or cfg.space.n_free > _UNROLLED_CHOLESKY
    return _LAPACK_SEEN[key]


@partial(jax.jit, static_argnums=0)
def _initial_batch(cfg, z, fixed, args):
    def run(zz, fx, *a):
        def lane(z1, f1, *a1):
            return initial_residual(cfg.rows, z1, f1, a1)

        return jax.vmap(lane, in_axes=(0, 0, *cfg.in_axes))(zz, fx, *a)

    return over_devices(run, _lane_flags(cfg, 2), cfg.mesh)(z, fixed, *args)


@partial(jax.jit, static_argnums=0)
def _init_batch(cfg, z, fixed, mask, w, args):
    def run(*a):
        return jax.vmap(partial(_lane_init, cfg), in_axes=_axes(cfg))(*a)

    return over_devices(run, _lane_flags(cfg, 4), cfg.mesh)(z, fixed, mask, w, *args)


@partial(jax.jit, static_argnums=0)
def _round_batch(cfg, state, fixed, mask, w, args):
    """One round over a batch: LM steps of every live lane until ``steps_per_round`` steps,
    no live lane, or, in a batch of at least ``_SPLIT_BATCH`` lanes and after its first
    step, at most a quarter of the lanes live: the host then gathers those into a smaller
    batch instead of stepping finished lanes (below that size a step costs about the same
    whatever the lane count, and fewer batch shapes are compiled). With several devices
    (``mesh``) each runs this loop on its own block of lanes, the test on its block."""
    step = jax.vmap(partial(_lane_step, cfg), in_axes=(0, *_axes(cfg)[1:]))

    def run(st, fx, mk, ww, *a):
        n = st["code"].shape[0]

        def cond(c):
            k, s = c
            left = jnp.sum(_live(cfg, s))
            split = (n >= _SPLIT_BATCH) & (k > 0) & (4 * left <= n)
            return (k < cfg.steps_per_round) & (left > 0) & ~split

        def body(c):
            return c[0] + 1, step(c[1], fx, mk, ww, *a)

        return jax.lax.while_loop(cond, body, (0, st))[1]

    return over_devices(run, _lane_flags(cfg, 4), cfg.mesh)(state, fixed, mask, w, *args)


@partial(jax.jit, static_argnums=0)
def _final_batch(cfg, z, fixed, mask, w, n_valid, args):
    ax = _axes(cfg)

    def run(*a):
        return jax.vmap(partial(_lane_final, cfg), in_axes=(*ax[:4], 0, *ax[4:]))(*a)

    return over_devices(run, _lane_flags(cfg, 5), cfg.mesh)(z, fixed, mask, w, n_valid, *args)


def _take(tree, idx):
    return jax.tree_util.tree_map(lambda a: a[idx], tree)


def _take_args(args, in_axes, idx):
    return tuple(
        a if ax is None else jnp.asarray(a)[idx] for a, ax in zip(args, in_axes, strict=True)
    )


def _bucket(n: int, cap: int, k: int = 1) -> int:
    """The batch size for ``n`` lanes: a power of two (at most ``cap``, a multiple of ``k``)
    rounded up to a multiple of ``k``, the device count."""
    return padded(min(cap, 1 << max(0, math.ceil(math.log2(max(n, 1))))), k)


def _pad_to(idx: np.ndarray, k: int) -> np.ndarray:
    """``idx`` padded with copies of its first entry to a multiple of ``k`` entries."""
    return np.concatenate([idx, np.full(padded(idx.size, k) - idx.size, idx[0])])


def least_squares_batch(
    residuals: Callable[..., Any],
    params: Mapping[str, Param],
    args: tuple = (),
    *,
    in_axes=0,
    loss: str = "linear",
    f_scale: float = 1.0,
    sigma=None,
    nan_policy: str = "raise",
    use_priors: bool = False,
    max_steps: int = 200,
    steps_per_round: int = 10,
    rtol: float = 1e-10,
    atol: float = 1e-30,
    gtol: float = 1e-10,
    rcond: float = 1e-10,
    chunk_size: int | None = None,
) -> BatchResult:
    """Fit many independent problems that share one residual function (module docstring).

    Parameters
    ----------
    residuals
        ``residuals(values, *args) -> 1-D array`` for *one* problem (same contract as
        :func:`~invphys.fit.least_squares`); it is ``vmap``-ped over the batch.
    params
        ``dict[str, Param]``; a Param's ``value`` may be a ``(B,)`` array of per-problem
        initial (or, when fixed, per-problem fixed) values; scalars apply to all.
    args
        Extra arguments; those with ``in_axes`` 0 have a leading axis of length ``B``.
    in_axes
        ``0`` (all batched, default), ``None`` (all shared) or a tuple with one ``0`` /
        ``None`` per argument.
    loss, f_scale, use_priors, rcond
        As for :func:`~invphys.fit.least_squares`.
    sigma
        Residual standard deviation: scalar, ``(m,)`` (shared) or ``(B, m)``. [data unit]
    nan_policy
        ``"raise"`` (default): any non-finite residual at the start raises, naming the
        problems. ``"omit"``: non-finite residuals are masked per problem (problems with
        none left are ``NAN_DATA``; with fewer than ``p`` left, ``TOO_FEW_DATA``).
        ``"mark"``: a problem with any non-finite residual is not fitted (``NAN_DATA``).
    max_steps
        LM steps per problem at most.
    steps_per_round
        Steps per round before the unconverged problems are re-batched.
    rtol
        Relative tolerance on the step (``‖Dδ‖ ≤ rtol ‖Dz‖``) and on the actual and
        predicted relative cost reduction.
    atol
        Absolute tolerance on the cost ½Σr² (zero-residual problems).
    gtol
        Tolerance on the scaled gradient cosine ``max|J_sᵀr|/‖r‖``.
    chunk_size
        Solve at most this many problems at a time (memory); ``None``: all at once.

    Returns
    -------
    BatchResult
        Per-problem values, standard errors, status codes and statistics.

    Examples
    --------
    >>> import jax, jax.numpy as jnp, numpy as np
    >>> jax.config.update("jax_enable_x64", True)
    >>> from invphys.fit import Param, least_squares_batch
    >>> t = np.linspace(0.0, 3.0, 15)
    >>> k_true = np.array([0.5, 1.0, 2.0])
    >>> noise = 1e-3 * np.random.default_rng(0).standard_normal((3, 15))
    >>> y = np.exp(-k_true[:, None] * t[None, :]) + noise
    >>> def residuals(v, y, t):
    ...     return jnp.exp(-v["k"] * t) - y
    >>> out = least_squares_batch(residuals, {"k": Param(np.full(3, 0.8), lower=0.0)},
    ...                           (y, t), in_axes=(0, None))
    >>> out.status.tolist(), np.round(out.values["k"], 2).tolist()
    ([0, 0, 0], [0.5, 1.0, 2.0])

    (Noise-free data would fit exactly: χ² = 0 leaves no scale for the covariance, and a
    lane whose residuals round to exactly zero reports ``SINGULAR``.)
    """
    require_x64("least_squares_batch")
    where = "least_squares_batch"
    args, space, in_axes = _check_inputs(
        residuals, params, args, in_axes, loss, f_scale, nan_policy, max_steps, steps_per_round
    )
    bsz = _batch_size(params, args, in_axes, where)
    z0, fixed = _starts(params, space, bsz)
    args_j = tuple(jnp.asarray(a) for a in args)

    weighted = sigma is not None
    # the rows as least_squares builds them; every lane carries its own mask
    row_spec = RowSpec.build(
        residuals,
        space,
        loss=loss,
        f_scale=f_scale,
        use_priors=use_priors,
        masked=True,
        weighted=weighted,
    )
    cfg = _Config(
        rows=row_spec,
        in_axes=in_axes,
        steps_per_round=int(steps_per_round),
        rtol=float(rtol),
        atol=float(atol),
        gtol=float(gtol),
        rcond=float(rcond),
        step_cap=math.ceil(max_steps / steps_per_round) * int(steps_per_round),
        mesh=lane_mesh(),
    )
    if cfg.mesh is not None and _has_lapack(cfg, z0, fixed, args_j):
        cfg = dataclasses.replace(cfg, mesh=None)
    r0 = _initial_residuals(cfg, space, z0, fixed, args_j, where)
    m = r0.shape[1]
    mask, status, n_valid = _masks_and_status(r0, args, in_axes, nan_policy, space.n_free, where)
    w = _weights(sigma, bsz, m, where) if weighted else None

    fit_idx = np.flatnonzero(status < 0)
    mask_j = jnp.asarray(mask)
    fixed_j = jnp.asarray(fixed)
    end, n_rounds = _solve(
        cfg, z0, fixed_j, mask_j, w, args_j, fit_idx, chunk_size, max_steps, steps_per_round
    )
    status[fit_idx] = _fitted_status(end["code"][fit_idx], end["finite"][fit_idx])

    # covariance and statistics (all problems at once; unfitted ones are discarded)
    sel = _pad_to(np.arange(bsz), cfg.lanes_multiple)
    fin = _final_batch(
        cfg,
        jnp.asarray(end["z"][sel]),
        fixed_j[sel],
        mask_j[sel],
        None if w is None else w[sel],
        jnp.asarray(n_valid[sel]),
        _take_args(args_j, cfg.in_axes, sel),
    )
    fin = jax.tree_util.tree_map(lambda a: np.asarray(a)[:bsz], jax.device_get(fin))
    fin["cov"], fin["singular"] = jax.device_get(
        _cov_batch(cfg.rcond, fin.pop("js"), fin.pop("dcol"), fin.pop("zero"))
    )
    return _result(space, fin, fixed, status, n_valid, end["steps"], weighted, n_rounds)


def _check_inputs(
    residuals, params, args, in_axes, loss, f_scale, nan_policy, max_steps, steps_per_round
):
    """The checked ``args``, the parameter space and ``in_axes`` as one entry per argument."""
    where = "least_squares_batch"
    if not callable(residuals):
        raise TypeError(f"{where}: residuals must be callable; got {type(residuals).__name__}")
    check_loss(loss, f_scale)
    if nan_policy not in BATCH_NAN_POLICIES:
        raise ValueError(
            f"unknown nan_policy {nan_policy!r}; choose one of {', '.join(BATCH_NAN_POLICIES)}"
        )
    args = check_args(args, where)
    space = check_params(params, where, batched=True)
    if in_axes is None or in_axes == 0:
        in_axes = (in_axes,) * len(args)
    in_axes = tuple(in_axes)
    if len(in_axes) != len(args) or any(a not in (0, None) for a in in_axes):
        raise ValueError(
            f"{where}: in_axes must be 0, None or a tuple of 0/None, one per argument "
            f"({len(args)} args); got {in_axes!r}"
        )
    for name, n in (("max_steps", max_steps), ("steps_per_round", steps_per_round)):
        if not (isinstance(n, int) and n > 0):
            raise ValueError(f"{where}: {name} must be a positive integer; got {n!r}")
    return args, space, in_axes


def _batch_size(params, args, in_axes, where) -> int:
    """The batch size from the params and batched args, which must agree."""
    sizes = {f"params[{n!r}]": p.batch_size for n, p in params.items() if p.batch_size}
    for i, (a, ax) in enumerate(zip(args, in_axes, strict=True)):
        if ax == 0:
            shp = np.shape(a)
            if len(shp) == 0:
                raise ValueError(
                    f"{where}: args[{i}] is a scalar but in_axes says it is batched; "
                    "give it in_axes=None"
                )
            sizes[f"args[{i}]"] = shp[0]
    if not sizes:
        raise ValueError(
            f"{where}: nothing carries a batch axis; give Param values as (B,) arrays or "
            "batched args (or use least_squares for one problem)"
        )
    if len(set(sizes.values())) > 1:
        raise ValueError(
            f"{where}: batch sizes disagree: " + ", ".join(f"{k} has {v}" for k, v in sizes.items())
        )
    return next(iter(sizes.values()))


def _starts(params, space: ParamSpace, bsz: int) -> tuple[np.ndarray, np.ndarray]:
    """Per problem: the free parameters' unconstrained starts ``(B, p)`` and the fixed
    parameters' values ``(B, n_fixed)``."""

    def col(name):
        v = params[name].value
        return np.broadcast_to(np.asarray(v, dtype=float), (bsz,))

    x0 = {n: col(n) for n in space.names}
    z0 = np.stack(
        [np.asarray(space.params[n].to_unconstrained(jnp.asarray(x0[n]))) for n in space.free],
        axis=1,
    )
    fixed = np.stack([x0[n] for n in space.fixed], axis=1) if space.fixed else np.zeros((bsz, 0))
    return z0, fixed


def _initial_residuals(cfg: _Config, space, z0, fixed, args_j, where) -> np.ndarray:
    """The ``(B, m)`` residuals of every problem at its start (one vmapped, cached
    evaluation), checked to be one non-empty 1-D array per problem."""
    sel = _pad_to(np.arange(z0.shape[0]), cfg.lanes_multiple)
    r0 = np.asarray(
        call_residuals(
            lambda: _initial_batch(
                cfg,
                jnp.asarray(z0[sel]),
                jnp.asarray(fixed[sel]),
                _take_args(args_j, cfg.in_axes, sel),
            ),
            space,
            where,
        )
    )[: z0.shape[0]]
    if r0.ndim != 2:
        raise ValueError(
            f"{where}: residuals must return a 1-D array per problem; got shape "
            f"{r0.shape[1:]} (return jnp.ravel(...) of your residuals)"
        )
    if r0.shape[1] == 0:
        raise ValueError(f"{where}: residuals returned an empty array; nothing to fit")
    return r0


def _masks_and_status(r0, args, in_axes, nan_policy, p, where):
    """Per problem, from the starting residuals and ``nan_policy``: the mask of residuals
    used ``(B, m)``, the status of the problems not fitted (``-1``: to be fitted) and the
    number of residuals used."""
    bsz, m = r0.shape
    finite = np.isfinite(r0)
    data_nan = np.zeros(bsz, dtype=bool)
    for a, ax in zip(args, in_axes, strict=True):
        if ax == 0:
            arr = np.asarray(a)
            if np.issubdtype(arr.dtype, np.number):
                data_nan |= ~np.all(np.isfinite(arr.reshape(bsz, -1)), axis=1)
    bad_lane = ~finite.all(axis=1)
    if nan_policy == "raise" and bad_lane.any():
        lanes = np.flatnonzero(bad_lane)
        first = int(lanes[0])
        idx = np.flatnonzero(~finite[first])[:10].tolist()
        raise ValueError(
            f"{where}: residuals are NaN/inf at the start in {lanes.size} of {bsz} problems "
            f"(problems {lanes[:10].tolist()}; problem {first} at residual indices {idx}); "
            "pass nan_policy='omit' to mask those points, or 'mark' to skip those problems"
        )
    status = np.full(bsz, -1, dtype=int)
    if nan_policy == "mark":
        mask = np.broadcast_to(np.ones(m, dtype=bool), (bsz, m)).copy()
        status[bad_lane & data_nan] = BatchStatus.NAN_DATA
        status[bad_lane & ~data_nan] = BatchStatus.NAN_AT_START
    else:
        mask = finite.copy()
        status[bad_lane & ~data_nan] = BatchStatus.NAN_AT_START
    n_valid = mask.sum(axis=1)
    pending = status < 0
    status[pending & (n_valid == 0)] = BatchStatus.NAN_DATA
    status[(status < 0) & (n_valid < p)] = BatchStatus.TOO_FEW_DATA
    return mask, status, n_valid


def _weights(sigma, bsz: int, m: int, where):
    """``1 / sigma`` as a ``(B, m)`` array, ``sigma`` checked."""
    s = np.asarray(sigma, dtype=float)
    if s.ndim == 2:
        if s.shape != (bsz, m):
            raise ValueError(f"{where}: sigma of shape {s.shape} must be (B, m) = {(bsz, m)}")
    elif s.ndim <= 1:
        s = np.broadcast_to(s, (m,))
        s = np.broadcast_to(s, (bsz, m))
    if not np.all(np.isfinite(s) & (s > 0)):
        raise ValueError(f"{where}: sigma must be positive and finite")
    return jnp.asarray(1.0 / s)


def _solve(cfg, z0, fixed_j, mask_j, w, args_j, fit_idx, chunk_size, max_steps, steps_per_round):
    """Run the LM rounds over the problems ``fit_idx``, in chunks of at most ``chunk_size``.

    Returns the end state of every problem (``z``, ``code``, ``steps``, ``finite``; the
    problems not fitted keep their start, code 0 and no steps) and the number of rounds run.
    """
    bsz = z0.shape[0]
    cap = bsz if chunk_size is None else int(chunk_size)
    end = {
        "z": np.array(z0, dtype=float),
        "code": np.zeros(bsz, dtype=int),
        "steps": np.zeros(bsz, dtype=int),
        "finite": np.ones(bsz, dtype=bool),
    }
    n_rounds = 0
    max_rounds = math.ceil(max_steps / steps_per_round)
    for c0 in range(0, fit_idx.size, cap):
        chunk = fit_idx[c0 : c0 + cap]
        size = padded(chunk.size if chunk_size is None else cap, cfg.lanes_multiple)
        sel = np.concatenate([chunk, np.full(size - chunk.size, chunk[0])])
        state = _init_batch(
            cfg,
            jnp.asarray(z0[sel]),
            fixed_j[sel],
            mask_j[sel],
            None if w is None else w[sel],
            _take_args(args_j, cfg.in_axes, sel),
        )
        state = jax.device_get(state)
        state, rounds = _run_rounds(cfg, state, chunk, size, max_rounds, fixed_j, mask_j, w, args_j)
        n_rounds += rounds
        for key in end:
            end[key][chunk] = np.asarray(state[key])[: chunk.size]
    return end, n_rounds


def _run_rounds(cfg, state, chunk, size, max_rounds, fixed_j, mask_j, w, args_j):
    """Up to ``max_rounds`` rounds over one chunk, each on its still-running problems
    gathered into a bucket-sized batch; the chunk's state and the number of rounds run."""
    del max_rounds  # the budget is per problem: cfg.step_cap steps
    n_rounds = 0
    lanes = np.arange(chunk.size)  # positions in `chunk` still running
    while True:  # every round takes at least one step of every live lane
        code, steps = np.asarray(state["code"])[lanes], np.asarray(state["steps"])[lanes]
        running = lanes[(code == _RUNNING) & (steps < cfg.step_cap)]
        if running.size == 0:
            break
        n_rounds += 1
        bsel = _bucket(running.size, size, cfg.lanes_multiple)
        pos = np.concatenate([running, np.full(bsel - running.size, running[0])])
        gsel = chunk[pos]
        sub = _take(state, pos)
        sub = _round_batch(
            cfg,
            sub,
            fixed_j[gsel],
            mask_j[gsel],
            None if w is None else w[gsel],
            _take_args(args_j, cfg.in_axes, gsel),
        )
        sub = jax.device_get(sub)
        k = running.size
        for key in state:
            state[key] = np.array(state[key])
            state[key][running] = np.asarray(sub[key])[:k]
        lanes = running
    return state, n_rounds


def _fitted_status(code: np.ndarray, finite_start: np.ndarray) -> np.ndarray:
    """The statuses of the fitted problems from their end codes."""
    conv = code == _CONVERGED
    stalled = code == _STALLED
    st = np.where(conv, BatchStatus.OK, BatchStatus.NOT_CONVERGED)
    st = np.where(stalled, BatchStatus.STALLED, st)
    return np.where(~finite_start, BatchStatus.NAN_AT_START, st)


def _at_bound(space: ParamSpace, x: np.ndarray) -> dict[str, np.ndarray]:
    """Per free parameter: which problems' values lie within 1e-6 (of the bound interval,
    or of the value's magnitude) of a bound."""
    at_bound = {}
    for j, n in enumerate(space.free):
        q = space.params[n]
        xv = x[:, j]
        hit = np.zeros(x.shape[0], dtype=bool)
        if q.lower is not None and q.upper is not None:
            scale = q.upper - q.lower
        else:
            scale = np.maximum(np.abs(xv), 1.0)
        with np.errstate(invalid="ignore"):
            if q.lower is not None:
                hit |= xv - q.lower <= 1e-6 * scale
            if q.upper is not None:
                hit |= q.upper - xv <= 1e-6 * scale
        at_bound[n] = hit
    return at_bound


def _result(space, fin, fixed, status, n_valid, steps, weighted, n_rounds) -> BatchResult:
    """The :class:`BatchResult` from the final statistics ``fin`` (``status`` is updated:
    SINGULAR where a converged problem's Jacobian is rank-deficient)."""
    bsz = status.shape[0]
    x = np.array(fin["x"])
    cov = np.array(fin["cov"])
    singular = np.asarray(fin["singular"])
    fitted_ok = status == BatchStatus.OK
    sing_lane = fitted_ok & singular.any(axis=1)
    status[sing_lane] = BatchStatus.SINGULAR
    no_values = np.isin(
        status, [BatchStatus.NAN_DATA, BatchStatus.TOO_FEW_DATA, BatchStatus.NAN_AT_START]
    )
    has_se = np.isin(status, [BatchStatus.OK, BatchStatus.SINGULAR])
    x[no_values] = np.nan
    se = np.sqrt(np.clip(np.diagonal(cov, axis1=1, axis2=2), 0.0, None))
    se = np.where(has_se[:, None] & ~singular, se, np.nan)
    cov = np.where(has_se[:, None, None], cov, np.nan)
    bad = singular[:, :, None] | singular[:, None, :]
    cov = np.where(bad, np.nan, cov)
    values: dict[str, np.ndarray] = {}
    stderr: dict[str, np.ndarray] = {}
    for j, n in enumerate(space.free):
        values[n] = x[:, j]
        stderr[n] = se[:, j]
    for k, n in enumerate(space.fixed):
        values[n] = np.array(fixed[:, k])
        stderr[n] = np.full(bsz, np.nan)
    values = {n: values[n] for n in space.names}
    stderr = {n: stderr[n] for n in space.names}
    at_bound = _at_bound(space, x)
    chi2 = np.where(no_values, np.nan, np.asarray(fin["chi2"]))
    redchi = np.where(no_values, np.nan, np.asarray(fin["redchi"]))
    rmse = np.where(no_values, np.nan, np.asarray(fin["rmse"]))
    return BatchResult(
        values=MappingProxyType(values),
        stderr=MappingProxyType(stderr),
        status=status,
        success=status == BatchStatus.OK,
        stderr_singular=MappingProxyType(
            {n: singular[:, j] & has_se for j, n in enumerate(space.free)}
        ),
        at_bound=MappingProxyType(at_bound),
        covariance=cov,
        free=space.free,
        units=MappingProxyType(space.units()),
        n_valid=n_valid,
        n_steps=steps,
        chi2=chi2,
        redchi=redchi,
        rmse=rmse,
        covariance_scaled=not weighted,
        n_rounds=n_rounds,
    )
