"""Synthetic thermal videos from the project's own forward model, for tests and benchmarks.

:func:`synthetic_video` runs :class:`~invphys.models.thermal.ThermalModel`
(``conduction="interior_node"``) on the real SURFRAD Alamosa day
(:func:`invphys.io.read_surfrad`, linearly interpolated to the step) for every pixel of
an image with smoothly varying known parameters, adds Gaussian noise and plants a few
dead (constant), saturated (frames at the saturation level) and NaN pixels.
:func:`write_video` writes the stack as NetCDF, NPZ or HDF5 in the layout
:func:`invphys.io.read_video` reads.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd

__all__ = [
    "SyntheticVideo",
    "surfrad_drivers",
    "synthetic_video",
    "video_params",
    "write_video",
]

#: Free parameters of the per-pixel problem and the range each synthetic map spans.
TRUTH_RANGES = {
    "albedo": (0.12, 0.40),
    "emissivity": (0.86, 0.97),
    "r_value": (0.15, 0.45),
    "interior_temperature_initial": (262.0, 272.0),
}
UNITS = {
    "albedo": "1",
    "emissivity": "1",
    "r_value": "m2 K W-1",
    "heat_capacity": "J m-2 K-1",
    "interior_temperature_initial": "K",
}


def material_heat_capacity(material: str = "concrete", thickness: float = 0.05) -> float:
    """Interior-node C = thickness × ρ × c_p of a material preset. [J m⁻² K⁻¹]"""
    from .models.materials import get_material  # noqa: PLC0415

    m = get_material(material)
    return float(thickness * m.density * m.specific_heat)


def surfrad_drivers(time_step: float, n_steps: int, start: str | None = None):
    """The SURFRAD Alamosa day's drivers, linearly interpolated to ``n_steps`` steps of
    ``time_step`` seconds from ``start`` (default the first record, 2016-01-01 00:00 UTC).

    A span longer than the day (24 h) is refused: the record is not repeated.

    Returns
    -------
    (times, drivers)
        UTC ``DatetimeIndex`` and :class:`~invphys.models.thermal.Drivers` (shortwave
        clipped ≥ 0, long-wave down, air temperature, wind speed; numpy float64).
    """
    from .io import read_surfrad  # noqa: PLC0415
    from .models.thermal import Drivers  # noqa: PLC0415

    df = read_surfrad()
    t0 = df.index[0] if start is None else pd.Timestamp(start)
    times = t0 + pd.to_timedelta(np.arange(n_steps) * float(time_step), unit="s")
    if times[-1] > df.index[-1]:
        raise ValueError(
            f"surfrad_drivers: {n_steps} steps of {time_step} s from {t0} end at {times[-1]}, "
            f"after the SURFRAD record ({df.index[-1]}); expected a span inside the day"
        )
    # index - time is a TimedeltaIndex (pandas' hints say Index: made explicit for pyright)
    xs = pd.TimedeltaIndex(df.index - t0).total_seconds().to_numpy()
    x = (times - t0).total_seconds().to_numpy()

    def at(col):
        return np.interp(x, xs, df[col].to_numpy(dtype=float))

    # NumPy drivers by design (documented above); Drivers' fields are annotated jax.Array
    drv = Drivers(
        shortwave=np.clip(at("shortwave_down"), 0.0, None),  # pyright: ignore[reportArgumentType]
        longwave_down=at("longwave_down"),  # pyright: ignore[reportArgumentType]
        air_temperature=at("air_temperature"),  # pyright: ignore[reportArgumentType]
        wind_speed=np.clip(at("wind_speed"), 0.0, None),  # pyright: ignore[reportArgumentType]
    )
    return pd.DatetimeIndex(times), drv


@dataclasses.dataclass(frozen=True)
class SyntheticVideo:
    """A synthetic video and what made it.

    Attributes
    ----------
    time
        UTC frame times.
    values
        ``(n, ny, nx)`` observed surface temperature (noise, dead, saturated, NaN). [K]
    clean
        The noiseless model temperatures. [K]
    truth
        Parameter name → ``(ny, nx)`` true map (``heat_capacity`` constant).
    drivers
        :class:`~invphys.models.thermal.Drivers` on ``time``.
    time_step
        [s]
    sigma
        Noise standard deviation. [K]
    saturation
        Saturation level [K]: the saturated pixels read it on their hottest frames.
    dead, saturated, nan
        ``(ny, nx)`` bool maps of the planted bad pixels.
    """

    time: pd.DatetimeIndex
    values: np.ndarray
    clean: np.ndarray
    truth: Mapping[str, np.ndarray]
    drivers: object
    time_step: float
    sigma: float
    saturation: float
    dead: np.ndarray
    saturated: np.ndarray
    nan: np.ndarray


def synthetic_video(
    ny: int = 10,
    nx: int = 12,
    n_steps: int = 144,
    time_step: float = 600.0,
    *,
    sigma: float = 0.3,
    n_dead: int = 2,
    n_saturated: int = 2,
    n_nan: int = 2,
    saturated_fraction: float = 0.1,
    material: str = "concrete",
    thickness: float = 0.05,
    seed: int = 0,
    start: str | None = None,
    chunk_size: int = 8192,
) -> SyntheticVideo:
    """A ``(n_steps, ny, nx)`` surface-temperature video with known parameter maps.

    Parameters
    ----------
    ny, nx, n_steps, time_step
        Image size, frame count and spacing [s] (the span must fit in the SURFRAD day).
    sigma
        Gaussian noise standard deviation. [K]
    n_dead, n_saturated, n_nan
        Planted bad pixels: constant series, series whose hottest ``saturated_fraction``
        of frames read the saturation level, all-NaN series.
    material, thickness
        The preset and thickness [m] that give the (fixed) heat capacity.
    seed
        Random seed (noise, bad-pixel positions).
    start
        First frame time (UTC; default the day's first record).
    chunk_size
        Pixels simulated at a time.

    Returns
    -------
    SyntheticVideo
    """
    import jax  # noqa: PLC0415
    import jax.numpy as jnp  # noqa: PLC0415

    from .models.thermal import ThermalModel  # noqa: PLC0415

    rng = np.random.default_rng(seed)
    times, drv = surfrad_drivers(time_step, n_steps, start)
    yy, xx = np.meshgrid(np.linspace(0, 1, ny), np.linspace(0, 1, nx), indexing="ij")
    shapes = {
        "albedo": xx,
        "emissivity": yy,
        "r_value": 0.5 * (1 + np.sin(2 * np.pi * (xx + yy) / 1.5)),
        "interior_temperature_initial": (1 - xx) * yy + 0.5 * xx * (1 - yy),
    }
    truth = {}
    for k, (lo, hi) in TRUTH_RANGES.items():
        f = shapes[k]
        f = (f - f.min()) / max(np.ptp(f), 1e-12)
        truth[k] = lo + (hi - lo) * f
    truth["heat_capacity"] = np.full((ny, nx), material_heat_capacity(material, thickness))
    model = ThermalModel(conduction="interior_node")
    sim = jax.jit(
        jax.vmap(lambda p, d: model.simulate(p, d, time_step).surface_temperature, (0, None))
    )
    jdrv = type(drv)._make(None if v is None else jnp.asarray(v) for v in drv)
    flat = {k: v.reshape(-1) for k, v in truth.items()}
    npix = ny * nx
    clean = np.empty((n_steps, npix))
    for lo in range(0, npix, chunk_size):
        sl = slice(lo, min(lo + chunk_size, npix))
        clean[:, sl] = np.asarray(sim({k: jnp.asarray(v[sl]) for k, v in flat.items()}, jdrv)).T
    values = clean + sigma * rng.standard_normal(clean.shape)
    n_bad = n_dead + n_saturated + n_nan
    pick = rng.choice(npix, size=n_bad, replace=False)
    dead_i, sat_i, nan_i = np.split(pick, [n_dead, n_dead + n_saturated])
    values[:, dead_i] = np.round(clean[0, dead_i], 1)
    saturation = float(np.ceil(clean.max() + 5.0))
    k_sat = max(1, int(round(saturated_fraction * n_steps)))
    for i in sat_i:
        hot = np.argsort(clean[:, i])[-k_sat:]
        values[hot, i] = saturation
    values[:, nan_i] = np.nan

    def m(ii):
        b = np.zeros(npix, bool)
        b[ii] = True
        return b.reshape(ny, nx)

    return SyntheticVideo(
        time=times,
        values=values.reshape(n_steps, ny, nx),
        clean=clean.reshape(n_steps, ny, nx),
        truth=truth,
        drivers=drv,
        time_step=float(time_step),
        sigma=float(sigma),
        saturation=saturation,
        dead=m(dead_i),
        saturated=m(sat_i),
        nan=m(nan_i),
    )


def video_params(video: SyntheticVideo | None = None, heat_capacity: float | None = None):
    """The per-pixel parameter specs: four free (albedo, emissivity, r_value,
    interior_temperature_initial) with bounds and one start for every pixel, heat_capacity
    fixed (from ``video.truth`` or ``heat_capacity`` [J m⁻² K⁻¹], default concrete 5 cm)."""
    from .fit import Param  # noqa: PLC0415

    if heat_capacity is None:
        heat_capacity = (
            float(video.truth["heat_capacity"].flat[0])
            if video is not None
            else material_heat_capacity()
        )
    return {
        "albedo": Param(0.25, 0.0, 1.0, unit="1"),
        "emissivity": Param(0.9, 0.5, 1.0, unit="1"),
        "r_value": Param(0.3, 1e-3, 10.0, unit="m2 K W-1"),
        "heat_capacity": Param(heat_capacity, fixed=True, unit="J m-2 K-1"),
        "interior_temperature_initial": Param(267.0, 200.0, 330.0, unit="K"),
    }


def write_video(path: str | Path, time, values, unit: str = "K") -> Path:
    """Write a ``(time, y, x)`` stack as ``.nc`` (CF time), ``.npz`` (ISO-8601 ``time``) or
    ``.h5`` (ISO-8601 ``time`` dataset) — the layouts :func:`invphys.io.read_video` reads.

    Written atomically (temporary file, then renamed).
    """
    from .io._atomic import atomic_write_with  # noqa: PLC0415

    path = Path(path)
    t = pd.DatetimeIndex(time)
    if t.tz is None:
        raise ValueError("write_video: time must be timezone-aware (UTC)")
    t = t.tz_convert("UTC")
    v = np.asarray(values, dtype=float)
    iso = np.array([s.strftime("%Y-%m-%dT%H:%M:%S.%fZ") for s in t])
    suffix = path.suffix.lower()
    if suffix in (".nc", ".nc4"):
        import xarray as xr  # noqa: PLC0415

        ds = xr.Dataset(
            {"observation": (("time", "y", "x"), v, {"units": unit})},
            coords={"time": t.tz_localize(None).to_numpy()},
        )
        ds["time"].encoding.update(units="seconds since 1970-01-01T00:00:00Z", dtype="float64")

        def w(p):
            ds.to_netcdf(p, engine="netcdf4")

    elif suffix == ".npz":

        def w(p):
            with open(p, "wb") as f:
                np.savez(f, observation=v, time=iso, units=np.array(unit))

    elif suffix in (".h5", ".hdf5"):
        import h5py  # noqa: PLC0415

        def w(p):
            with h5py.File(p, "w") as f:
                d = f.create_dataset("observation", data=v)
                d.attrs["units"] = unit
                f.create_dataset("time", data=iso.astype("S"))

    else:
        raise ValueError(f"write_video: unknown suffix {path.suffix!r}; expected .nc, .npz or .h5")
    return atomic_write_with(path, w)
