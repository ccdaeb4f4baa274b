"""Per-pixel fits of a thermal video: one model, every pixel fitted independently.

:func:`fit_pixels` fits the same :class:`~invphys.models.thermal.ThermalModel` and sensor
to every pixel of a ``(time, y, x)`` stack (or those of a mask) with
:func:`~invphys.fit.least_squares_batch`: one compiled batched Levenberg–Marquardt solve
per chunk of ``chunk_size`` pixels, every chunk padded to the same size (one compilation
for the whole video), so the working memory is that of one chunk whatever the pixel count.

Bad pixels never stop or poison the batch: NaN frames are left out per pixel
(``nan_policy="omit"``), frames at or above the saturation level are left out and counted,
constant (dead) pixels and pixels outside the mask are not fitted; each gets its
:class:`PixelStatus` code.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

import jax.numpy as jnp
import numpy as np
from jaxtyping import Bool, Float

from ..models.thermal import Drivers, ThermalModel
from ._batch import BatchStatus, least_squares_batch
from ._devices import n_devices
from ._params import Param

__all__ = ["PixelMaps", "PixelStatus", "fit_pixels"]

VIDEO_SENSOR_KINDS = ("surface_temperature", "band_radiance")
#: Size of one block of the dead/saturation pre-pass over the stack. [bytes]
_PREPASS_BYTES = 32 * 2**20
SENSOR_UNITS = {"surface_temperature": "K", "band_radiance": "W m-2 sr-1"}
#: The default ``chunk_size`` on the CPU backend and on an accelerator. [pixels]
_CPU_CHUNK, _ACCELERATOR_CHUNK = 256, 2048

#: jaxtyping shape annotations (aliases keep ruff's F722 away from the shape strings).
VideoArray = Float[np.ndarray, "time y x"]
PixelMask = Bool[np.ndarray, "y x"]


#: Per-pixel status of :func:`fit_pixels`: :class:`~invphys.fit.FitStatus` under its older
#: name (codes 0–6 are :func:`least_squares_batch`'s; 7–9 are set here only).
PixelStatus = BatchStatus


def status_table() -> str:
    """The status codes as one line per code (``"0 OK: ..."``), for file attributes."""
    words = {
        0: "converged; values and stderr valid",
        1: "step budget spent; values are the last iterate, no stderr",
        2: "no finite frame (NaN pixel); not fitted",
        3: "fewer usable frames than free parameters; not fitted",
        4: "model not finite at the starting values; not fitted",
        5: "no step reduces the cost but the gradient is not small",
        6: "converged, rank-deficient Jacobian (some stderr NaN)",
        7: "outside the mask; not fitted",
        8: "constant series (dead pixel); not fitted",
        9: "converged with saturated frames left out; values and stderr valid",
    }
    return "; ".join(f"{s.value} {s.name}: {words[s.value]}" for s in PixelStatus)


@dataclasses.dataclass(frozen=True)
class PixelMaps:
    """Per-pixel maps from :func:`fit_pixels`; every map has shape ``(ny, nx)``.

    Attributes
    ----------
    values, stderr
        Per parameter (free and fixed): best-fit values [unit] and one-sigma standard
        errors (NaN where not fitted or not estimable; fixed parameters have NaN stderr).
    status
        :class:`PixelStatus` codes (int).
    rmse
        RMS of the residuals of the fitted frames. [data unit]
    n_valid
        Number of frames used.
    n_saturated
        Number of frames left out as saturated.
    free
        Names of the free parameters.
    units
        Unit string by parameter name.
    data_unit
        Unit of the observations (``"K"`` or ``"W m-2 sr-1"``).
    sensor
        ``"surface_temperature"`` or ``"band_radiance"``.
    n_chunks
        Number of batched solves run.
    """

    values: Mapping[str, np.ndarray]
    stderr: Mapping[str, np.ndarray]
    status: np.ndarray
    rmse: np.ndarray
    n_valid: np.ndarray
    n_saturated: np.ndarray
    free: tuple[str, ...]
    units: Mapping[str, str | None]
    data_unit: str
    sensor: str
    n_chunks: int

    @property
    def shape(self) -> tuple[int, int]:
        """``(ny, nx)``."""
        return tuple(self.status.shape)  # type: ignore[return-value]

    def counts(self) -> dict[str, int]:
        """Number of pixels per status name."""
        return {s.name: int(np.sum(self.status == s)) for s in PixelStatus}

    def to_dataset(self, attrs: Mapping[str, Any] | None = None):
        """The maps as an :class:`xarray.Dataset` on ``(y, x)`` (what :func:`write_maps`
        writes)."""
        import xarray as xr  # noqa: PLC0415

        ny, nx = self.shape
        data = {}
        for n in self.free:
            u = self.units.get(n) or "1"
            data[n] = (("y", "x"), np.asarray(self.values[n], float), {"units": u})
            data[f"{n}_stderr"] = (
                ("y", "x"),
                np.asarray(self.stderr[n], float),
                {"units": u, "long_name": f"one-sigma standard error of {n}"},
            )
        data["status"] = (
            ("y", "x"),
            np.asarray(self.status, np.int32),
            {
                "units": "1",
                "flag_values": np.arange(len(PixelStatus), dtype=np.int32),
                "flag_meanings": " ".join(s.name for s in PixelStatus),
                "codes": status_table(),
            },
        )
        data["rmse"] = (("y", "x"), np.asarray(self.rmse, float), {"units": self.data_unit})
        data["n_valid"] = (("y", "x"), np.asarray(self.n_valid, np.int32), {"units": "1"})
        data["n_saturated"] = (
            ("y", "x"),
            np.asarray(self.n_saturated, np.int32),
            {"units": "1"},
        )
        fixed = {n: float(np.nanmean(self.values[n])) for n in self.values if n not in self.free}
        ds = xr.Dataset(
            data,
            coords={"y": np.arange(ny), "x": np.arange(nx)},
            attrs={
                "title": "invphys per-pixel fit maps",
                "sensor": self.sensor,
                "data_unit": self.data_unit,
                "free_parameters": " ".join(self.free),
                "status_codes": status_table(),
                **{f"fixed_{k}": v for k, v in fixed.items()},
                **{f"fixed_{k}_units": self.units.get(k) or "1" for k in fixed},
                **dict(attrs or {}),
            },
        )
        return ds


# ---------------------------------------------------------------------------------- residual
@functools.lru_cache(maxsize=32)
def _residual_fn(model, sensor, dtype_name: str, fields: tuple[str, ...]):
    """The per-pixel residual for one (model, sensor, dtype, driver fields); cached so the
    batch solver's compiled functions (keyed on the function's identity) are reused."""

    dtype = jnp.dtype(dtype_name)

    def residual(values, obs, stacked, time_step):
        drivers = Drivers(**{f: stacked[i] for i, f in enumerate(fields)})
        vals = {k: jnp.asarray(v).astype(dtype) for k, v in values.items()}
        res = model.simulate(vals, drivers, time_step)
        pred = sensor.predict(res, vals, drivers)
        return pred - obs

    return residual


def _sensor_object(kind: str, band, reflected_temperature):
    from .. import scene as sc  # noqa: PLC0415

    if kind == "surface_temperature":
        return sc.SurfaceTemperatureSensor(name="video", surface="pixel")
    kw: dict[str, Any] = {} if band is None else {"band": tuple(float(b) for b in band)}
    if reflected_temperature is not None:
        kw["reflected_temperature"] = float(reflected_temperature)
    return sc.BandRadianceSensor(name="video", surface="pixel", **kw)


def _stack_drivers(drivers, dtype):
    """The non-None driver fields and their ``(k, n)`` stack (the batch solver's args are
    arrays)."""
    d = {f: v for f, v in drivers._asdict().items() if v is not None}
    return tuple(d), jnp.stack([jnp.asarray(v, dtype=dtype) for v in d.values()])


def _pixel_values(p: Param, ny: int, nx: int, name: str) -> np.ndarray:
    v = np.asarray(p.value, dtype=float)
    if v.ndim == 0:
        return np.full(ny * nx, float(v))
    if v.shape == (ny, nx):
        return v.reshape(-1)
    if v.shape == (ny * nx,):
        return v
    raise ValueError(
        f"fit_pixels: params[{name!r}].value has shape {v.shape}; expected a scalar or a "
        f"({ny}, {nx}) map (one value per pixel)"
    )


def _check_call(drivers, observation, time_step, sensor, dtype, chunk_size):
    """The checked library call of :func:`fit_pixels`: ``time_step`` and ``chunk_size`` as
    numbers and the observation as a ``(n, ny, nx)`` array with one driver value per frame."""
    if sensor not in VIDEO_SENSOR_KINDS:
        raise ValueError(
            f"fit_pixels: sensor = {sensor!r}; expected one of {', '.join(VIDEO_SENSOR_KINDS)}"
        )
    if dtype not in ("float64", "float32"):
        raise ValueError(f"fit_pixels: dtype = {dtype!r}; expected 'float64' or 'float32'")
    time_step = float(time_step)
    if not time_step > 0:
        raise ValueError(f"fit_pixels: time_step = {time_step!r}; expected a positive number [s]")
    if chunk_size is None:  # measured: 256 per core is the fastest on a CPU (BENCHMARKS.md)
        import jax  # noqa: PLC0415

        cpu = jax.default_backend() == "cpu"
        chunk_size = _CPU_CHUNK * n_devices() if cpu else _ACCELERATOR_CHUNK * n_devices()
    chunk_size = int(chunk_size)
    if chunk_size < 1:
        raise ValueError(f"fit_pixels: chunk_size = {chunk_size}; expected ≥ 1")
    obs = np.asarray(observation)
    if obs.ndim != 3:
        raise ValueError(f"fit_pixels: observation has shape {obs.shape}; expected (time, y, x)")
    n, ny, nx = obs.shape
    lengths = {f: len(np.asarray(v)) for f, v in drivers._asdict().items() if v is not None}
    bad = {f: m for f, m in lengths.items() if m != n}
    if bad:
        raise ValueError(
            f"fit_pixels: the video has {n} frames but drivers {bad} (name: length) do not; "
            "expected one driver value per frame"
        )
    return time_step, chunk_size, obs


def _prepass(flat, idx_sel, dead_tolerance, saturation, status, n_sat) -> np.ndarray:
    """Mark the dead pixels among ``idx_sel`` in ``status`` and count each one's saturated
    frames in ``n_sat``; the pixels left to fit (flat indices).

    The ``(n, npix)`` stack ``flat`` is read in blocks of about ``_PREPASS_BYTES`` of float64
    whatever the frame count: the copy and its temporaries stay small next to the stack
    (65 536 pixels x 760 frames were 0.8 GB).
    """
    n = flat.shape[0]
    todo = []
    block_px = max(1, _PREPASS_BYTES // (8 * max(n, 1)))
    for lo in range(0, idx_sel.size, block_px):
        ii = idx_sel[lo : lo + block_px]
        block = flat[:, ii]
        finite = np.isfinite(block)
        with np.errstate(invalid="ignore"):
            hi_ = np.where(finite, block, -np.inf).max(axis=0)
            lo_ = np.where(finite, block, np.inf).min(axis=0)
        dead = finite.any(axis=0) & (hi_ - lo_ <= dead_tolerance)
        status[ii[dead]] = PixelStatus.DEAD
        if saturation is not None:
            with np.errstate(invalid="ignore"):
                n_sat[ii] = (finite & (block >= saturation)).sum(axis=0)
        todo.append(ii[~dead])
    return np.concatenate(todo) if todo else np.zeros(0, int)


def _solve_chunk(
    lo, *, flat, todo, chunk_size, saturation, starts, params, residual, args, dtype, solver
):
    """The pixels ``todo[lo : lo + chunk_size]`` and their batched solve (padded to
    ``chunk_size`` with copies of the first pixel)."""
    ii = todo[lo : lo + chunk_size]
    m = ii.size
    pad = np.concatenate([ii, np.full(chunk_size - m, ii[0])]) if m < chunk_size else ii
    y = np.array(flat[:, pad].T, dtype=float)  # (chunk, n)
    if saturation is not None:
        with np.errstate(invalid="ignore"):
            y[y >= saturation] = np.nan
    cparams = {k: dataclasses.replace(params[k], value=starts[k][pad]) for k in params}
    res = least_squares_batch(
        residual,
        cparams,
        (jnp.asarray(y, dtype=dtype), *args),
        # least_squares_batch takes a tuple of 0/None; its unannotated in_axes=0 reads int
        in_axes=(0, None, None),  # pyright: ignore[reportArgumentType]  # tuple is documented
        nan_policy="omit",
        chunk_size=None,
        **solver,
    )
    return ii, res


def fit_pixels(
    drivers: Any,
    observation: VideoArray | None = None,
    *,
    time_step: float | None = None,
    params: Mapping[str, Param] | None = None,
    sensor: str = "surface_temperature",
    model: Any = None,
    mask: PixelMask | None = None,
    saturation: float | None = None,
    dead_tolerance: float = 0.0,
    sigma: float | None = None,
    band: tuple[float, float] | None = None,
    reflected_temperature: float | None = None,
    chunk_size: int | None = None,
    dtype: str = "float64",
    max_steps: int = 100,
    steps_per_round: int = 10,
    rtol: float = 1e-8,
    video: Any = None,
) -> PixelMaps:
    r"""Fit the same thermal model to every pixel of a video, independently.

    Two ways to call it:

    * ``fit_pixels(drivers, observation, time_step=..., params=...)``: a library call with
      :class:`~invphys.models.thermal.Drivers` (series of length n), the ``(n, ny, nx)``
      video values and a ``dict[str, Param]`` (e.g. free ``albedo``, ``emissivity``,
      ``r_value``, ``interior_temperature_initial``; ``heat_capacity`` fixed from a
      material preset);
    * ``fit_pixels(run)`` (deprecated: use :func:`invphys.build.fit_run_pixels`): a loaded
      :class:`invphys.build.Run` whose run file declares a
      video sensor (``[[sensors]] video = "stack.nc"``, docs/run-files.md); drivers, time
      step, model options, parameters, saturation level and mask file come from it (any
      keyword given here overrides the run's).

    Parameters
    ----------
    drivers
        :class:`~invphys.models.thermal.Drivers` on the frames' times, or a ``Run``.
    observation
        ``(n, ny, nx)`` observed values (NaN = missing) [K for ``surface_temperature``,
        W m⁻² sr⁻¹ for ``band_radiance``]; ``None`` with a ``Run``.
    time_step
        Model step Δt (the frame spacing). [s]
    params
        ``dict[str, Param]``: the model's parameters; a free parameter's ``value`` (the
        start) and a fixed one's value may be a scalar or a ``(ny, nx)`` map.
    sensor
        ``"surface_temperature"`` (T_s) or ``"band_radiance"`` (grey-body band radiance,
        the sky's brightness temperature reflected).
    model
        A :class:`~invphys.models.thermal.ThermalModel`; default
        ``ThermalModel(conduction="interior_node")`` (its default Newton solve: three
        iterations a step, more only where a step is still large).
    mask
        ``(ny, nx)`` bool, True for the pixels to fit (default all).
    saturation
        Saturation level [data unit]: frames with a value ≥ this are left out of that
        pixel's fit and counted in ``n_saturated``. ``None``: no check.
    dead_tolerance
        A pixel whose finite values span ≤ this [data unit] is dead (constant).
    sigma
        Known noise standard deviation [data unit] (absolute covariance); ``None``: the
        covariance is scaled by each pixel's reduced χ².
    band, reflected_temperature
        For ``band_radiance``: the camera band [m] and a fixed reflected temperature [K]
        (default: the sky's (LW↓/σ)^¼ of each step).
    chunk_size
        Pixels per batched solve (the working memory); every chunk is
        padded to this size so one compilation serves all. ``None``: 256 per CPU device
        (the fastest per pixel there; larger chunks are slower), 2048 on an
        accelerator.
    dtype
        ``"float64"`` (default) or ``"float32"``: the precision of the forward model
        (for accelerators); the solver's normal equations stay float64.
    max_steps, steps_per_round, rtol
        Passed to :func:`~invphys.fit.least_squares_batch`.
    video
        With a ``Run`` only: an already read :class:`invphys.io.Video` to use instead of
        the run file's.

    Returns
    -------
    PixelMaps
        ``(ny, nx)`` maps of every parameter, its standard error, the status code,
        RMSE and frame counts.

    Notes
    -----
    **Cores.** A chunk's pixels are split over the local devices of JAX's default backend
    (one ``jax.shard_map`` computation; one accelerator: no split). On a CPU JAX shows one
    device unless the count is set before its backend starts, e.g. first thing in a
    script::

        import os, jax
        jax.config.update("jax_num_cpu_devices", len(os.sched_getaffinity(0)))

    (or ``XLA_FLAGS=--xla_force_host_platform_device_count=N`` in the environment). The
    ``invphys`` command does this (``--threads N``, ``INVPHYS_THREADS``); the library never
    does. The maps do not depend on the device count beyond rounding.

    Each pixel minimises :math:`\sum_i (m_i(\theta) - y_i)^2` over its usable frames
    (finite, below ``saturation``), where :math:`m_i` is the sensor's prediction from
    :meth:`~invphys.models.thermal.ThermalModel.simulate` with the pixel's parameters
    :math:`\theta`; standard errors from the Jacobian at the optimum, as in
    :func:`~invphys.fit.least_squares_batch`.

    Examples
    --------
    >>> import numpy as np
    >>> from invphys.fit import Param, fit_pixels
    >>> from invphys.models.thermal import Drivers, ThermalModel
    >>> n = 48
    >>> t = np.arange(n) * 1800.0
    >>> sw = np.clip(600 * np.sin(2 * np.pi * (t / 86400 - 0.25)), 0, None)
    >>> drv = Drivers(sw, np.full(n, 280.0), np.full(n, 275.0), np.full(n, 2.0))
    >>> model = ThermalModel(conduction="interior_node")
    >>> truth = {"albedo": 0.3, "emissivity": 0.9, "r_value": 0.2,
    ...          "heat_capacity": 2e5, "interior_temperature_initial": 278.0}
    >>> ts = np.asarray(model.simulate(truth, drv, 1800.0).surface_temperature)
    >>> video = np.broadcast_to(ts[:, None, None], (n, 2, 3)).copy()
    >>> params = {"albedo": Param(0.2, 0.0, 1.0), "emissivity": Param(0.9, fixed=True),
    ...           "r_value": Param(0.2, fixed=True), "heat_capacity": Param(2e5, fixed=True),
    ...           "interior_temperature_initial": Param(278.0, fixed=True)}
    >>> maps = fit_pixels(drv, video, time_step=1800.0, params=params, model=model)
    >>> bool(np.allclose(maps.values["albedo"], 0.3, atol=1e-6))
    True
    """
    if not isinstance(drivers, Drivers):  # a Run: the deprecated form of build.fit_run_pixels
        import warnings

        from ..build._pixels import fit_run_pixels

        warnings.warn(
            "fit_pixels(run) is deprecated: use invphys.build.fit_run_pixels(run)",
            DeprecationWarning,
            stacklevel=2,
        )
        return fit_run_pixels(
            drivers,
            video=video,
            **dict(
                params=params,
                model=model,
                mask=mask,
                saturation=saturation,
                dead_tolerance=dead_tolerance,
                sigma=sigma,
                chunk_size=chunk_size,
                dtype=dtype,
                max_steps=max_steps,
                steps_per_round=steps_per_round,
                rtol=rtol,
                band=band,
                reflected_temperature=reflected_temperature,
            ),
        )
    if observation is None or time_step is None or params is None:
        raise TypeError(
            "fit_pixels: give drivers, observation (time, y, x), time_step= and params= "
            "(or a loaded Run as the only argument)"
        )
    time_step, chunk_size, obs = _check_call(
        drivers, observation, time_step, sensor, dtype, chunk_size
    )
    n, ny, nx = obs.shape
    model = ThermalModel(conduction="interior_node") if model is None else model
    sen = _sensor_object(sensor, band, reflected_temperature)
    fields, drv = _stack_drivers(drivers, dtype)
    residual = _residual_fn(model, sen, dtype, fields)
    npix = ny * nx
    sel = np.ones(npix, bool) if mask is None else np.asarray(mask, bool).reshape(-1)
    if mask is not None and sel.shape != (npix,):  # no mask: all npix selected
        raise ValueError(f"fit_pixels: mask has shape {np.shape(mask)}; expected ({ny}, {nx})")
    flat = obs.reshape(n, npix)
    names = tuple(params)
    free = tuple(k for k in names if not params[k].fixed)
    starts = {k: _pixel_values(params[k], ny, nx, k) for k in names}
    units = {k: params[k].unit for k in names}

    status = np.full(npix, int(PixelStatus.NOT_SELECTED), np.int32)
    vals = {k: np.full(npix, np.nan) for k in names}
    errs = {k: np.full(npix, np.nan) for k in names}
    rmse = np.full(npix, np.nan)
    n_valid = np.zeros(npix, np.int32)
    n_sat = np.zeros(npix, np.int32)
    for k in names:
        if params[k].fixed:
            vals[k][:] = starts[k]

    # dead pixels (constant finite series) and saturation, over the selected pixels
    todo = _prepass(flat, np.flatnonzero(sel), dead_tolerance, saturation, status, n_sat)

    solve = functools.partial(
        _solve_chunk,
        flat=flat,
        todo=todo,
        chunk_size=chunk_size,
        saturation=saturation,
        starts=starts,
        params=params,
        residual=residual,
        args=(drv, jnp.asarray(time_step, dtype=dtype)),
        dtype=dtype,
        solver=dict(sigma=sigma, max_steps=max_steps, steps_per_round=steps_per_round, rtol=rtol),
    )
    n_chunks = 0
    for ii, res in map(solve, range(0, todo.size, chunk_size)):
        m = ii.size
        n_chunks += 1
        st = np.asarray(res.status[:m], np.int32)
        fitted_sat = (n_sat[ii] > 0) & (st == BatchStatus.OK)
        st = np.where(fitted_sat, int(PixelStatus.SATURATED), st)
        status[ii] = st
        for k in names:
            if not params[k].fixed:
                vals[k][ii] = np.asarray(res.values[k][:m])
                errs[k][ii] = np.asarray(res.stderr[k][:m])
        rmse[ii] = np.asarray(res.rmse[:m])
        n_valid[ii] = np.asarray(res.n_valid[:m])

    def shp(a):
        a = a.reshape(ny, nx)
        a.setflags(write=False)
        return a

    return PixelMaps(
        values=MappingProxyType({k: shp(v) for k, v in vals.items()}),
        stderr=MappingProxyType({k: shp(v) for k, v in errs.items()}),
        status=shp(status),
        rmse=shp(rmse),
        n_valid=shp(n_valid),
        n_saturated=shp(n_sat),
        free=free,
        units=MappingProxyType(units),
        data_unit=SENSOR_UNITS[sensor],
        sensor=sensor,
        n_chunks=n_chunks,
    )
