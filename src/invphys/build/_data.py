"""The data of a run: the logs it names, read and aligned onto the model grid.

:func:`load_data` takes a checked :class:`~invphys.config.RunSpec` and returns
:class:`RunData`: the model grid, the drivers and every sensor's series in SI units with their
masks and segments, the surfaces with their data-based initial temperatures, and the
warnings a user should read. It reads files through :mod:`invphys.io` only and computes
physics through :mod:`invphys.models` only.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any, cast

import numpy as np
import pandas as pd

from ..config._objects import RGBSensor, Sensor, Site, Surface
from ..config._read import RunSpec
from ..config._schema import STATION_FORMATS
from ..internal._errors import RunFileError
from ..internal._units import QUANTITIES, SI_UNITS, CountedWarning
from ..io._logs import (
    ColumnRequest,
    LogTable,
    align,
    file_sha256,
    find_segments,
    model_grid,
    read_log,
)
from ..io._surfrad import surfrad_site
from ..models.atmosphere import standard_pressure
from ..models.colour import linearise
from ..models.solar import solar_position

__all__ = ["InputFile", "Observation", "RunData", "load_data"]


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True)
    a.flags.writeable = False
    return a


@dataclasses.dataclass(frozen=True)
class InputFile:
    """An input file and its SHA-256 (``role``: ``"run"``, ``"log:NAME"``, ``"video:NAME"``)."""

    role: str
    path: Path
    sha256: str


@dataclasses.dataclass(frozen=True)
class Observation:
    """One sensor's series on the model grid: ``values`` in SI (NaN kept), ``mask`` True where
    the value and every driver are valid, and the segments of its valid steps (split at gaps
    longer than ``max_gap`` steps)."""

    sensor: str
    quantity: str
    unit: str
    values: np.ndarray
    mask: np.ndarray
    segments: tuple[tuple[int, int], ...]

    @property
    def n_valid(self) -> int:
        """Number of usable data points."""
        return int(self.mask.sum())


@dataclasses.dataclass(frozen=True)
class _OnGrid:
    """The model grid and what the logs put on it: the fields :class:`RunData` and
    :class:`invphys.build.Run` share (documented there), declared once.

    A base class only for those two: each lists its own fields before these by deriving
    from a second base *after* this one (``class RunData(_OnGrid, _Inputs)``), so both keep
    their field order (their positional arguments, ``repr`` and ``__match_args__``).
    """

    time: pd.DatetimeIndex
    drivers: Mapping[str, np.ndarray]
    driver_mask: np.ndarray
    observations: Mapping[str, Observation]
    segments: tuple[tuple[int, int], ...]
    gaps: Mapping[str, Any]
    alignment: Mapping[str, Mapping[str, Any]]
    surfaces: tuple[Surface, ...]
    sensors: tuple[Sensor, ...]


@dataclasses.dataclass(frozen=True)
class _Inputs:
    """RunData's first field (before the ``_OnGrid`` ones)."""

    inputs: tuple[InputFile, ...]


@dataclasses.dataclass(frozen=True)
class RunData(_OnGrid, _Inputs):
    """What the logs of a run give, on the model grid (see :class:`invphys.build.Run`).

    Fields, in order: ``inputs``, the ``_OnGrid`` fields (``time`` ... ``sensors``),
    ``warnings``.
    """

    warnings: tuple[str, ...]


def load_data(spec: RunSpec) -> RunData:
    """Read every log ``spec`` names, align them onto the model grid and check the result."""
    warnings: list[str] = list(spec.warnings)
    inputs = [InputFile("run", spec.path.resolve(), spec.text_sha256)]
    inputs += [InputFile(f"video:{v.name}", v.path, file_sha256(v.path)) for v in spec.videos]
    inputs += [
        InputFile(f"colour_video:{v.name}", v.path, file_sha256(v.path))
        for v in spec.colour_videos
        if v.path.is_file()
    ]
    tables = _read_logs(spec, _column_requests(spec), inputs, warnings)
    grid = _model_grid(spec, tables)
    n_spin = _spin_up_steps(spec, tables, grid)
    warnings = _counted_in_window(warnings, tables, grid, spec.model.time_step)
    drivers, obs_raw, alignment = _align(spec, tables, grid)
    _fill_unlogged(spec, drivers, len(grid), warnings)
    driver_ok, segments, gaps = _segments(spec, drivers, len(grid), warnings)
    _check_spin_up_drivers(spec, grid, n_spin, segments)
    if n_spin and len(segments) > 1:
        warnings.append(
            f'spin_up = "previous_day": only the first segment of drivers (steps 0-'
            f"{segments[0][1]}, the spin-up day and the window's start) is modelled; the "
            f"{len(segments) - 1} after the long gap(s) would need a spin-up of their own"
        )
        segments = segments[:1]
    gaps["spin_up_steps"] = n_spin
    # the spin-up day's rows drive the model but are not fitted: no observation there
    fitted = driver_ok & (np.arange(len(grid)) >= n_spin)
    observations = _observations(spec, obs_raw, fitted, gaps, warnings)
    observations.update(_rgb_observations(spec.rgb_sensors, obs_raw, fitted, spec.model.max_gap))
    surfaces = _initial_temperatures(spec, drivers["air_temperature"][n_spin:])
    sensors = tuple(d.sensor for d in spec.sensors)
    warnings += _undetermined(spec, surfaces, sensors, observations, drivers, driver_ok, grid)
    return RunData(
        inputs=tuple(inputs),
        time=grid,
        drivers=MappingProxyType({k: _ro(v) for k, v in drivers.items()}),
        driver_mask=_ro(driver_ok),
        observations=MappingProxyType(observations),
        segments=tuple(segments),
        gaps=gaps,
        alignment=alignment,
        surfaces=surfaces,
        sensors=sensors,
        warnings=tuple(warnings),
    )


def _counted_in_window(warnings: list, tables: Mapping, grid, time_step) -> list:
    """The logs' counted warnings (values clipped…) counted again over the records within
    one model step of the fitted window; those with no such record dropped."""
    lo, hi = grid[0] - pd.Timedelta(time_step), grid[-1] + pd.Timedelta(time_step)
    recount = {}
    for tab in tables.values():
        keep = np.asarray((tab.time >= lo) & (tab.time <= hi))
        for w in tab.warnings:
            if isinstance(w, CountedWarning) and w.rows.shape == keep.shape:
                recount[id(w)] = w.within(keep)
    out = []
    for w in warnings:
        w = recount.get(id(w), w)
        if w is not None:
            out.append(w)
    return out


def _column_requests(spec: RunSpec) -> dict[str, dict[str, ColumnRequest]]:
    """Per log: the driver columns, then each sensor's (``sensor:NAME``)."""
    requests = {n: dict(s.columns) for n, s in spec.logs.items()}
    for d in spec.sensors:
        sen = d.sensor
        station = spec.logs[sen.log].format in STATION_FORMATS
        requests[sen.log][f"sensor:{sen.name}"] = ColumnRequest(
            sen.column,
            None if station else d.unit_text,
            sen.quantity,
            f'[[sensors]] "{sen.name}" column = "{sen.column}"',
        )
    for rs in spec.rgb_sensors:
        station = spec.logs[rs.log].format in STATION_FORMATS
        for col, obs in zip(rs.columns, rs.channel_names, strict=True):
            requests[rs.log][f"sensor:{obs}"] = ColumnRequest(
                col,
                None if station else "fraction",
                "shaded_fraction",  # a [0, 1] fraction: camera values normalised to full scale
                f'[[sensors]] "{rs.name}" columns = "{col}"',
            )
    return requests


def _read_logs(spec: RunSpec, requests, inputs: list, warnings: list) -> dict[str, LogTable]:
    label = spec.ctx.label
    tables = {}
    for name, log in spec.logs.items():
        if not requests[name]:
            warnings.append(f"{label}: [logs.{name}] maps no column the run uses; not read")
            continue
        own_tz = spec.log_tzs[name] is not None
        tab = read_log(
            log.path,
            requests[name],
            format=log.format,
            time_column=log.time_column,
            time_format=log.time_format,
            timezone=spec.log_tzs[name] if own_tz else spec.site_tz,
            timezone_key=f"[logs.{name}] timezone" if own_tz else "[site] timezone",
            delimiter=log.delimiter,
            decimal=log.decimal,
            comment=log.comment,
            skip_lines=log.skip_lines,
            missing=log.missing,
            key=f"[logs.{name}]",
            time_label=log.time_label,
        )
        tables[name] = tab
        warnings.extend(tab.warnings)
        inputs.append(InputFile(f"log:{name}", tab.path.resolve(), tab.sha256))
        station = surfrad_site(log.path) if log.format == "surfrad" else tab.site
        if log.format in STATION_FORMATS and station is not None:
            _check_station(label, spec.site, station, log.format.upper(), warnings)
    return tables


def _check_station(label: str, site: Site, station: Mapping, what: str, warnings: list) -> None:
    """Warn when the station's position is more than 0.1° from ``[site]``."""
    if (
        abs(station["latitude"] - site.latitude) > 0.1
        or abs(station["longitude"] - site.longitude) > 0.1
    ):
        warnings.append(
            f"{label}: [site] ({site.latitude:g}, {site.longitude:g}) differs from the "
            f"{what} file's station {station['name']} "
            f"({station['latitude']:g}, {station['longitude']:g})"
        )


def _model_grid(spec: RunSpec, tables: Mapping[str, LogTable]) -> pd.DatetimeIndex:
    """The model steps over the logs' overlap, within ``[model] start``/``end``."""
    m = spec.model
    # an int index of a DatetimeIndex is a Timestamp (pandas annotates Self | Any)
    spans = {n: _span(t) for n, t in tables.items()}
    start = max(a for a, _ in spans.values())
    end = min(b for _, b in spans.values())
    first = start
    start = start if m.start is None else max(start, m.start)
    end = end if m.end is None else min(end, m.end)
    if m.spin_up == "previous_day":
        window_start = start if m.start is not None else cast(pd.Timestamp, first + DAY)
        start = _spin_up_start(spec, first, window_start, end)
    grid = model_grid(start, end, m.time_step)
    if len(grid) - _spin_up_steps(spec, tables, grid) < 3:
        found = "; ".join(f"{n}: {a.isoformat()} to {b.isoformat()}" for n, (a, b) in spans.items())
        raise RunFileError(
            "the logs (and [model] start/end) leave fewer than 3 model steps",
            file=spec.ctx.label,
            key=f'[model] time_step = "{spec.settings["model"]["time_step"]}"',
            expected="logs that overlap in time for at least 3 steps",
            found=found,
        )
    return grid


#: The spin-up of ``spin_up = "previous_day"``: the day before the fitted window.
DAY = pd.Timedelta(days=1)


def _spin_up_start(
    spec: RunSpec, first: pd.Timestamp, start: pd.Timestamp, end: pd.Timestamp
) -> pd.Timestamp:
    """The grid's first time with ``spin_up = "previous_day"``: a day before the fitted
    window's first step (``start`` on the grid); an error when the logs begin later."""
    window = model_grid(start, end, spec.model.time_step)
    if not len(window):
        return start  # too short a window: the caller's check reports it
    w0 = cast(pd.Timestamp, window[0])
    if w0 - DAY < first:
        raise RunFileError(
            "fewer than 24 h of drivers precede the fitted window",
            file=spec.ctx.label,
            key='[model] spin_up = "previous_day"',
            expected=f"logs that begin by {(w0 - DAY).isoformat()} (24 h before the fitted "
            f"window's first step, {w0.isoformat()}), or an earlier [model] start",
            found=f"the logs overlap from {first.isoformat()}: "
            f"{(w0 - first).total_seconds() / 3600:.1f} h before the window",
        )
    return cast(pd.Timestamp, w0 - DAY)


def _spin_up_steps(spec: RunSpec, tables, grid: pd.DatetimeIndex) -> int:
    """The grid's leading spin-up steps: a day with ``spin_up = "previous_day"``, else 0."""
    if spec.model.spin_up != "previous_day":
        return 0
    step_s = pd.Timedelta(spec.model.time_step).total_seconds()
    if DAY.total_seconds() % step_s:
        raise RunFileError(
            "the spin-up day is not a whole number of model steps",
            file=spec.ctx.label,
            key=f'[model] time_step = "{spec.settings["model"]["time_step"]}"',
            expected='a time step that divides 24 h, with spin_up = "previous_day"',
            found=f"{pd.Timedelta(spec.model.time_step)}",
        )
    return min(int(round(DAY.total_seconds() / step_s)), len(grid))


def _check_spin_up_drivers(spec: RunSpec, grid, n_spin: int, segments) -> None:
    """The spin-up day and the window's start in one segment of valid drivers."""
    if n_spin == 0 or any(a == 0 and b > n_spin for a, b in segments):
        return
    raise RunFileError(
        "the drivers of the spin-up day have a gap longer than [model] max_gap",
        file=spec.ctx.label,
        key='[model] spin_up = "previous_day"',
        expected=f"valid drivers (gaps of at most max_gap = {spec.model.max_gap} steps) from "
        f"{grid[0].isoformat()} to the window's first step, {grid[n_spin].isoformat()}",
        found=f"the drivers' segments (steps): {', '.join(f'{a}-{b}' for a, b in segments)}",
    )


def _span(table: LogTable) -> tuple[pd.Timestamp, pd.Timestamp]:
    """The first and last time a log covers: its first and last record, or for interval
    means the start of the first interval and the end of the last."""
    lo, hi = table.intervals if table.intervals is not None else (table.time, table.time)
    # an int index of a DatetimeIndex is a Timestamp (pandas annotates Self | Any)
    return cast(pd.Timestamp, lo[0]), cast(pd.Timestamp, hi[-1])


def _align(spec: RunSpec, tables: Mapping[str, LogTable], grid: pd.DatetimeIndex):
    """Every logged series on the grid: drivers, raw sensor values, how each log aligned."""
    m = spec.model
    max_gap_td = m.time_step * max(m.max_gap, 1)
    drivers: dict[str, np.ndarray] = {}
    obs_raw: dict[str, np.ndarray] = {}
    alignment: dict[str, dict] = {}
    for name, tab in tables.items():
        how = None
        spacing = float(np.median(np.diff(tab.time.asi8))) / 1e9 if len(tab.time) > 1 else math.nan
        for k, v in tab.values.items():
            a, how = align(tab.time, v, grid, m.time_step, max_gap_td, intervals=tab.intervals)
            if k.startswith("sensor:"):
                obs_raw[k.removeprefix("sensor:")] = a
                continue
            if k in drivers:
                raise RunFileError(
                    f"{k} is mapped in two logs",
                    file=spec.ctx.label,
                    key=f"[logs.{name}] columns.{k}",
                    expected="each quantity in one log",
                    found="a second mapping",
                )
            drivers[k] = a
        alignment[name] = {
            "method": how,
            "spacing_s": spacing,
            # flux-network files: each record's interval from TIMESTAMP_START/_END
            "time_label": "file"
            if tab.intervals is not None and spec.logs[name].time_label == "instant"
            else spec.logs[name].time_label,
        }
    return drivers, obs_raw, alignment


def _fill_unlogged(spec: RunSpec, drivers: dict, n: int, warnings: list) -> None:
    """Pressure from the elevation and an assumed constant wind, where the run needs them."""
    m = spec.model
    if (m.incoming_radiation == "model1" or m.latent_heat) and "pressure" not in drivers:
        p0 = float(standard_pressure(spec.site.elevation))
        drivers["pressure"] = np.full(n, p0)
        warnings.append(
            f"pressure is not logged: the standard-atmosphere value for "
            f"{spec.site.elevation:g} m, {p0:.0f} Pa, is used at every step"
        )
    if m.wind_speed is not None:
        drivers["wind_speed"] = np.full(n, m.wind_speed)
        warnings.append(
            f"wind_speed is not logged: the assumed constant [model] wind_speed = "
            f"{m.wind_speed:g} m s-1 is used at every step"
            + (
                ""
                if m.convection_scale == "fit"
                else ' (convection_scale is fixed: set convection_scale = "fit" to fit the '
                "convection instead of trusting the assumed wind)"
            )
        )


def _segments(spec: RunSpec, drivers: Mapping, n: int, warnings: list):
    """Steps where every needed driver is valid, the segments they form, and gap counts."""
    max_gap = spec.model.max_gap
    required = [q for q in spec.required if q in drivers]
    driver_ok = np.ones(n, dtype=bool)
    for q in required:
        driver_ok &= np.isfinite(drivers[q])
    segments = find_segments(driver_ok, max_gap)
    if not segments:
        raise RunFileError(
            "no model step has every driver the model needs",
            file=spec.ctx.label,
            key="[logs]",
            expected=f"valid {', '.join(required)}",
            found="NaN at every step",
        )
    in_seg = np.zeros(n, dtype=bool)
    for a, b in segments:
        in_seg[a:b] = True
    bridged = int((in_seg & ~driver_ok).sum())
    gaps: dict[str, Any] = {
        "steps": n,
        "driver_invalid_steps": int((~driver_ok).sum()),
        "bridged_steps": bridged,
        "segments": len(segments),
        "long_gaps": max(len(segments) - 1, 0),
        "outside_segments": int((~in_seg).sum()),
        "observation_missing_steps": {},
    }
    if gaps["driver_invalid_steps"]:
        warnings.append(
            f"drivers ({', '.join(required)}) are missing at {gaps['driver_invalid_steps']} of "
            f"{n} steps: {bridged} inside segments are bridged for the model and masked "
            f"in every observation; {len(segments)} segment(s) (gaps longer than "
            f"{max_gap} step(s) split the series)"
        )
    return driver_ok, segments, gaps


def _observations(spec: RunSpec, obs_raw, driver_ok, gaps, warnings) -> dict[str, Observation]:
    """Each log sensor's series, masked where it or a driver is missing."""
    out: dict[str, Observation] = {}
    n = len(driver_ok)
    for d in spec.sensors:
        sen = d.sensor
        v = obs_raw[sen.name]
        ok = np.isfinite(v) & driver_ok
        nmiss = int((~np.isfinite(v)).sum())
        gaps["observation_missing_steps"][sen.name] = nmiss
        if ok.sum() < 3:
            raise RunFileError(
                "fewer than 3 usable observations on the model grid",
                file=spec.ctx.label,
                key=f'[[sensors]] "{sen.name}"',
                expected="at least 3 steps with the sensor's value and every driver valid",
                found=f"{int(ok.sum())}",
            )
        if nmiss:
            warnings.append(
                f'sensor "{sen.name}": {nmiss} of {n} steps have no value (masked, not filled)'
            )
        out[sen.name] = Observation(
            sen.name,
            sen.quantity,
            SI_UNITS[QUANTITIES[sen.quantity].kind],
            _ro(v),
            _ro(ok),
            tuple(find_segments(ok, spec.model.max_gap)),
        )
    return out


def _rgb_observations(
    rgb_sensors: tuple[RGBSensor, ...], obs_raw, driver_ok, max_gap
) -> dict[str, Observation]:
    """The visible cameras' channels, decoded to linear values."""
    out = {}
    for rs in rgb_sensors:
        for obs in rs.channel_names:
            v = np.asarray(obs_raw[obs], dtype=float)
            if rs.encoding == "srgb":
                good = np.isfinite(v)
                v = np.where(good, v, np.nan)
                v[good] = linearise(np.clip(v[good], 0.0, 1.0), "sRGB")
            ok = np.isfinite(v) & driver_ok
            if ok.sum() < 3:
                raise RunFileError(
                    "fewer than 3 usable camera values on the model grid",
                    key=f'[[sensors]] "{rs.name}"',
                    expected="at least 3 steps with the channel's value and every driver valid",
                    found=f"{int(ok.sum())}",
                )
            out[obs] = Observation(
                obs, "camera_rgb", "1", _ro(v), _ro(ok), tuple(find_segments(ok, max_gap))
            )
    return out


def _initial_temperatures(spec: RunSpec, t_air: np.ndarray) -> tuple[Surface, ...]:
    """Initial and far-side temperatures not given: the mean air temperature of the first 3 h
    (docs/physics.md §5)."""
    first = slice(0, max(1, int(round(3 * 3600 / spec.model.time_step_seconds))))
    init_t = (
        float(np.nanmean(t_air[first]))
        if np.isfinite(t_air[first]).any()
        else float(np.nanmean(t_air))
    )
    surfaces = list(spec.surfaces)
    for i, k in spec.from_data:
        old = surfaces[i]
        try:
            p_new = dataclasses.replace(old.params[k], value=init_t)
        except ValueError as e:
            raise RunFileError(
                f"the data-based initial value of {k} does not fit its bounds",
                file=spec.ctx.label,
                key=f'[[surfaces]] "{old.name}" parameters.{k}',
                expected="bounds that contain the mean air temperature of the first 3 h",
                found=str(e).removeprefix("Param: "),
            ) from None
        params = MappingProxyType({**old.params, k: p_new})
        surfaces[i] = dataclasses.replace(old, params=params)
    return tuple(surfaces)


def _undetermined(spec, surfaces, sensors, observations, drivers, driver_ok, grid) -> list[str]:
    """Warnings for free parameters the data cannot determine."""
    out = []
    seen = {s.surface for s in sensors} | {v.surface for v in (*spec.videos, *spec.colour_videos)}
    for s in surfaces:
        free = [n for n, p in s.params.items() if not p.fixed]
        if s.name not in seen and free:
            out.append(
                f'surface "{s.name}" is seen by no sensor: its free parameters '
                f"({', '.join(free)}) cannot be determined"
            )
        if "albedo" not in free:
            continue
        day, what = _daylight(spec, observations, drivers, driver_ok, grid)
        if not day:
            out.append(
                f'surface "{s.name}": albedo is free but the data cannot determine it: '
                f"{what} (no daylight in the log); fix it (albedo = VALUE) or add daytime data"
            )
    if sum(not p.fixed for s in surfaces for p in s.params.values()) == 0:
        out.append(
            "every surface parameter is fixed: a fit has only noise parameters; "
            "list a parameter as a table (e.g. [surfaces.parameters.albedo]) to fit it"
        )
    return out


def _daylight(spec, observations, drivers, driver_ok, grid) -> tuple[bool, str]:
    """Whether any usable step has daylight, and what the check found."""
    usable = np.zeros(len(grid), dtype=bool)
    for o in observations.values():
        usable |= o.mask
    if spec.videos or spec.colour_videos:
        usable |= driver_ok
    if spec.model.incoming_radiation == "measured":
        sw = drivers["shortwave_down"]
        most = np.nanmax(np.where(usable, sw, np.nan), initial=0.0) if usable.any() else 0.0
        return most > 10.0, f"the logged shortwave_down never exceeds 10 W/m2 (max {most:.1f})"
    site = spec.site
    cz = np.cos(np.asarray(solar_position(grid, site.latitude, site.longitude)["zenith"]))
    return (
        bool((cz[usable] > 0.05).any()),
        "the sun is below 3 degrees elevation at every usable step",
    )
