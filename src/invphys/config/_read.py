"""Read and check a run file: the config stage (no file is read but the run file).

:func:`read_spec` parses the TOML, fills each section's schema class
(:mod:`invphys.config._schema`) and resolves it into the objects the build stage uses, in SI
units (:class:`~invphys.config.Site`, :class:`~invphys.config.ModelOptions`, the surfaces'
:class:`~invphys.fit.Param` specifications, the sensors). What needs data — the initial
temperatures taken from the air temperature, the logs' alignment — is left to
:func:`invphys.build.load_data`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any

from ..fit._params import LogNormal, Normal, Param, TruncatedNormal, Uniform
from ..internal._errors import InputError, MissingFileError, PhysicalRangeError, did_you_mean
from ..internal._logspec import ColumnRequest, parse_timezone
from ..internal._stations import (
    BSRN_COLUMNS,
    FLUX_DRIVER_COLUMNS,
    FLUX_FORMATS,
    FLUX_OPTIONAL,
    SURFRAD_COLUMNS,
)
from ..internal._units import QUANTITIES, SI_UNITS, get_unit
from ..models import materials as _materials_mod
from ..models.conduction import TOP_LAYER_THICKNESS
from ..models.convection import KB_INVERSE, ROUGHNESS_LENGTH
from ._convert import (
    REQUIRED,
    _Ctx,
    _parse_toml,
    _read_run_text,
    _Table,
    _toml_repr,
    _type_word,
    convert,
)
from ._objects import (
    Calibration,
    ColourVideoSensor,
    LogSpec,
    ModelOptions,
    RGBSensor,
    Sensor,
    Site,
    Surface,
    VideoSensor,
)
from ._parameters import CONDUCTION_PARAMS, PARAMETERS, ParamInfo
from ._schema import (
    DRIVER_QUANTITIES,
    PRIOR_SPECS,
    SENSOR_KINDS,
    SENSOR_QUANTITY,
    STATION_FORMATS,
    CalibrationSpec,
    ColourVideoSensorSpec,
    ColumnSpec,
    FitSpec,
    LogFileSpec,
    MCMCSpec,
    ModelSpec,
    NoiseSpec,
    OutputSpec,
    ParamSpec,
    RGBNoiseSpec,
    RGBSensorSpec,
    SensorSpec,
    SiteSpec,
    SurfaceSpec,
    VariantsSpec,
    VideoSensorSpec,
    _name_is_identifier,
    as_timedelta,
    model_times,
)

__all__ = [
    "STATION_DRIVER_COLUMNS",
    "OutputSettings",
    "RunSpec",
    "SensorDraft",
    "material_presets",
    "read_spec",
]

#: The drivers each station format provides, by the column its reader names them.
STATION_DRIVER_COLUMNS = {
    fmt: {q: c for c, q in table.items() if q in DRIVER_QUANTITIES and q != "wind_direction"}
    for fmt, table in (("surfrad", SURFRAD_COLUMNS), ("bsrn", BSRN_COLUMNS))
} | {fmt: dict(FLUX_DRIVER_COLUMNS) for fmt in FLUX_FORMATS}


@dataclasses.dataclass(frozen=True)
class OutputSettings:
    """``[output]`` resolved: the result folder (absolute; relative to the run file)."""

    dir: Path


@dataclasses.dataclass(frozen=True)
class SensorDraft:
    """A log sensor before its data are read: the resolved :class:`Sensor` and its unit."""

    sensor: Sensor
    unit_text: str


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """A checked run file: the settings as written and their resolved, SI form.

    ``settings`` is the normalised settings dict (every key with its default; the input of
    ``run_sha256``). ``from_data`` lists ``(surface index, parameter)`` whose initial value
    the build stage takes from the air temperature. ``required`` are the drivers the model
    choices need.
    """

    path: Path
    text_sha256: str
    settings: Mapping[str, Any]
    site: Site
    site_tz: Any
    logs: Mapping[str, LogSpec]
    log_tzs: Mapping[str, Any]
    model: ModelOptions
    required: tuple[str, ...]
    surfaces: tuple[Surface, ...]
    from_data: tuple[tuple[int, str], ...]
    sensors: tuple[SensorDraft, ...]
    videos: tuple[VideoSensor, ...]
    rgb_sensors: tuple[RGBSensor, ...]
    fit: FitSpec
    mcmc: MCMCSpec
    output: OutputSettings
    warnings: tuple[str, ...]
    ctx: _Ctx = dataclasses.field(repr=False, compare=False)
    colour_videos: tuple[ColourVideoSensor, ...] = ()
    variants: VariantsSpec | None = None


def read_spec(path: str | Path) -> RunSpec:
    """Parse and check a run file; read nothing else (see :func:`invphys.build.load_run`)."""
    path = Path(path)
    text = _read_run_text(path)
    data = _parse_toml(path, text)
    ctx = _Ctx(path, text)
    root = _Table(ctx, data, "", "", ((), -1))
    site, site_s, site_tz = _read_site(ctx, root)
    logs, logs_s, log_tzs = _read_logs(ctx, root)
    model, model_s, required = _read_model(ctx, root, site_tz, logs)
    raw_surfaces = _array_of_tables(
        ctx, root, "surfaces", 'at least one [[surfaces]] table with name = "..."'
    )
    raw_sensors = _array_of_tables(ctx, root, "sensors", "at least one [[sensors]] table")
    fit = convert(_section(ctx, root, "fit"), FitSpec)
    mc_t = _section(ctx, root, "mcmc")
    mcmc = convert(mc_t, MCMCSpec)
    out = convert(_section(ctx, root, "output"), OutputSpec)
    variants = convert(_section(ctx, root, "variants"), VariantsSpec)
    surf_tables = _surface_tables(ctx, raw_surfaces)
    sensor_tables = _sensor_tables(ctx, raw_sensors)
    names = tuple(n for n, _ in surf_tables)
    sensors, videos, rgbs, sensors_s = _read_sensors(
        ctx, sensor_tables, logs, names, model.conduction
    )
    colour_videos = sensors_s.pop("colour_objects")
    root.done()
    surfaces, from_data, surfaces_s = _read_surfaces(ctx, surf_tables, model, logs)
    _enough_walkers(mc_t, mcmc, surfaces, [d.sensor for d in sensors])
    settings = {
        "site": site_s,
        "logs": logs_s,
        "model": model_s,
        "surfaces": surfaces_s,
        "sensors": sensors_s["log"],
        "fit": dataclasses.asdict(fit),
        "mcmc": dataclasses.asdict(mcmc),
        "output": dataclasses.asdict(out),
    }
    if variants.labels:  # only when declared: the settings (and run_sha256) of other runs
        settings["variants"] = dataclasses.asdict(variants)
    if sensors_s["video"]:
        settings["video_sensors"] = sensors_s["video"]
    if sensors_s["rgb"]:
        settings["rgb_sensors"] = sensors_s["rgb"]
    if sensors_s["colour_video"]:
        settings["colour_video_sensors"] = sensors_s["colour_video"]
    return RunSpec(
        path=path,
        text_sha256=hashlib.sha256(text.encode("utf-8")).hexdigest(),
        settings=settings,
        site=site,
        site_tz=site_tz,
        logs=MappingProxyType(logs),
        log_tzs=MappingProxyType(log_tzs),
        model=model,
        required=tuple(required),
        surfaces=tuple(surfaces),
        from_data=tuple(from_data),
        sensors=tuple(sensors),
        videos=tuple(videos),
        rgb_sensors=tuple(rgbs),
        fit=fit,
        mcmc=mcmc,
        output=OutputSettings((ctx.dir / out.dir).resolve()),
        warnings=tuple(ctx.warnings),
        variants=variants,
        ctx=ctx,
        colour_videos=tuple(colour_videos),
    )


def _enough_walkers(t: _Table, mcmc: MCMCSpec, surfaces, sensors) -> None:
    """emcee needs at least two walkers per free parameter (surface and noise)."""
    if mcmc.sampler != "emcee":
        return
    n_free = sum(not p.fixed for s in surfaces for p in s.params.values())
    n_noise = sum((s.sigma is None) + (s.noise == "ar1" and s.rho is None) for s in sensors)
    if mcmc.enabled and mcmc.walkers < 2 * (n_free + n_noise):
        raise t.err(
            "walkers",
            value=mcmc.walkers,
            expected=f"at least 2 x the {n_free + n_noise} free parameters "
            f"(surface and noise) = {2 * (n_free + n_noise)}",
            found=str(mcmc.walkers),
        )


# =============================================================================================
# sections
# =============================================================================================
def _section(ctx: _Ctx, root: _Table, name: str) -> _Table:
    """The optional top-level table ``[name]`` (empty when absent)."""
    t = root.table(name) or _Table(ctx, {}, "")
    t.header, t.prefix, t.block = f"[{name}]", "", ((name,), -1)
    return t


def _array_of_tables(ctx: _Ctx, root: _Table, name: str, expected: str) -> list:
    root.allowed.append(name)
    raw = root.data.get(name)
    if raw is None:
        raise ctx.error(
            key="top level", what=f"missing [[{name}]]", expected=expected, found="none"
        )
    if not isinstance(raw, list):
        raise ctx.error(
            key=name,
            expected=f"[[{name}]] tables (an array of tables)",
            found=_type_word(raw),
        )
    return raw


def _read_site(ctx: _Ctx, root: _Table) -> tuple[Site, dict, Any]:
    t = root.table("site", required=True)
    t.header, t.prefix, t.block = "[site]", "", (("site",), -1)
    s = convert(t, SiteSpec)
    tz = None
    if s.timezone is not None:
        tz = parse_timezone(
            s.timezone,
            file=ctx.label,
            key=f'[site] timezone = "{s.timezone}"',
            line=ctx.line_of((("site",), -1), "timezone"),
        )
    lon = s.longitude if s.longitude <= 180 else s.longitude - 360.0
    site = Site(s.latitude, lon, s.elevation, s.timezone)
    return site, dataclasses.asdict(s), tz


def _log_entries(ctx: _Ctx, root: _Table) -> list[tuple[str, dict, str, tuple]]:
    """``(name, table, header, block)`` of each log, from ``[logs.NAME]`` or ``[[logs]]``."""
    root.allowed.append("logs")
    raw = root.data.get("logs")
    if raw is None:
        raise ctx.error(
            key="top level",
            what="missing required table logs",
            expected='at least one [logs.NAME] table (or [[logs]] with name = "...")',
            found="none",
        )
    entries = []
    if isinstance(raw, list):
        for i, item in enumerate(raw):
            header = f"[[logs]] #{i + 1}"
            if not isinstance(item, dict):
                raise ctx.error(key=header, expected="a table", found=_type_word(item))
            name = item.get("name")
            if not isinstance(name, str) or not name:
                raise ctx.error(
                    key=header,
                    what="missing name",
                    expected='name = "..."',
                    found=_toml_repr(name) if name is not None else "none",
                )
            item = {k: v for k, v in item.items() if k != "name"}
            entries.append((name, item, f'[[logs]] "{name}"', (("logs",), i)))
    elif isinstance(raw, dict):
        for name, item in raw.items():
            if not isinstance(item, dict):
                raise ctx.error(
                    key=f"[logs] {name}", expected="a table [logs.NAME]", found=_type_word(item)
                )
            entries.append((name, item, f"[logs.{name}]", (("logs", name), -1)))
    else:
        raise ctx.error(key="logs", expected="[logs.NAME] tables", found=_type_word(raw))
    names = [e[0] for e in entries]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise ctx.error(
            key=f'[[logs]] "{dup}"',
            what="duplicate log name",
            expected="unique names",
            found=f'"{dup}" twice',
        )
    return entries


def _read_logs(ctx: _Ctx, root: _Table) -> tuple[dict[str, LogSpec], dict, dict]:
    specs, settings, tzs = {}, {}, {}
    for name, item, header, block in _log_entries(ctx, root):
        t = _Table(ctx, item, header, "", block)
        s = convert(t, LogFileSpec, skip=("name",), extra={"name": name})
        tzs[name] = (
            None
            if s.timezone is None
            else parse_timezone(
                s.timezone,
                file=ctx.label,
                key=f'{header} timezone = "{s.timezone}"',
                line=ctx.line_of(block, "timezone"),
            )
        )
        columns, col_settings = _read_columns(ctx, t, s.format, header, block)
        specs[name] = LogSpec(
            name,
            None if s.path is None else ctx.dir / s.path,
            s.format,
            s.time_column,
            s.time_format,
            s.timezone,
            columns,
            s.delimiter,
            s.decimal,
            s.comment,
            s.skip_lines,
            tuple(s.missing),
            s.time_label,
        )
        settings[name] = {**dataclasses.asdict(s), "columns": col_settings}
        del settings[name]["name"]
    return specs, settings, tzs


def _read_columns(ctx: _Ctx, t: _Table, fmt: str, header: str, block) -> tuple[dict, dict]:
    """A log's ``columns``: quantity → :class:`ColumnRequest` (station formats: all drivers)."""
    columns: dict[str, ColumnRequest] = {}
    col_settings: dict[str, dict] = {}
    raw = t.data.get("columns")
    if raw is None:
        for q, c in STATION_DRIVER_COLUMNS.get(fmt, {}).items():
            optional = fmt in FLUX_FORMATS and q in FLUX_OPTIONAL
            columns[q] = ColumnRequest(c, None, q, f"{header} columns.{q}", optional)
            col_settings[q] = {"column": c, "unit": SI_UNITS[QUANTITIES[q].kind]}
        return columns, col_settings
    cols_t = _Table(ctx, raw, header, "columns.", block)
    for q, spec in cols_t.data.items():
        cols_t.allowed.append(q)
        if q not in DRIVER_QUANTITIES:
            obs = q in SENSOR_QUANTITY.values() or q in SENSOR_QUANTITY
            raise cols_t.err(
                q,
                what="unknown quantity",
                expected=f"one of {', '.join(DRIVER_QUANTITIES)}"
                + ("; observations are named in [[sensors]] (log, column, unit)" if obs else ""),
                found=q,
                hint=did_you_mean(q, DRIVER_QUANTITIES),
            )
        ckey = f"{header} columns.{q}"
        if isinstance(spec, str) and fmt in STATION_FORMATS:
            spec = {"column": spec}
        if not isinstance(spec, dict):
            raise cols_t.err(
                q, value=spec, expected='{ column = "NAME", unit = "UNIT" }', found=_type_word(spec)
            )
        c = convert(_Table(ctx, spec, header, f"columns.{q}.", block), ColumnSpec, {"format": fmt})
        if c.unit is not None:
            get_unit(
                c.unit,
                QUANTITIES[q].kind,
                file=ctx.label,
                key=f'{ckey}.unit = "{c.unit}"',
                line=ctx.line_of(block, f"columns.{q}.unit"),
            )
        columns[q] = ColumnRequest(c.column, c.unit, q, ckey)
        col_settings[q] = dataclasses.asdict(c)
    return columns, col_settings


def _read_model(ctx: _Ctx, root: _Table, site_tz, logs: Mapping[str, LogSpec]):
    t = _section(ctx, root, "model")
    mapped = {q for spec in logs.values() for q in spec.columns}
    s = convert(t, ModelSpec, {"mapped": mapped, "site_tz": site_tz})
    step = as_timedelta(s.time_step)
    max_gap = int(as_timedelta(s.max_gap) // step) if isinstance(s.max_gap, str) else s.max_gap
    start, end = model_times(dataclasses.asdict(s), site_tz)
    required = _required_drivers(ctx, s, mapped)
    opts = ModelOptions(
        incoming_radiation=s.incoming_radiation,
        sky_longwave=s.sky_longwave,
        convection=s.convection,
        convection_scale=s.convection_scale,
        conduction=s.conduction,
        far_side=s.far_side,
        slab_bottom=s.slab_bottom,
        slab_thickness=s.slab_thickness,
        slab_n_cells=s.slab_n_cells,
        characteristic_length=s.characteristic_length,
        latent_heat=s.latent_heat,
        surface_heat_capacity=s.surface_heat_capacity,
        shading=s.shading,
        solar_position=s.solar_position,
        time_step=step,
        max_gap=max_gap,
        start=start,
        end=end,
        wind_speed=s.wind_speed,
        spin_up=s.spin_up,
        process_noise=s.process_noise,
        initial_state_sd=s.initial_state_sd,
        state_filter=s.state_filter,
        measurement_height=s.measurement_height,
    )
    settings = dataclasses.asdict(s)
    if s.wind_speed is None:
        del settings["wind_speed"]  # only an assumed wind is a setting
    return opts, settings, required


def _required_drivers(ctx: _Ctx, s: ModelSpec, mapped: set[str]) -> list[str]:
    """The drivers the model choices need; an error names the first one no log maps."""
    if s.wind_speed is None and "wind_speed" not in mapped:
        raise ctx.error(
            key="[model] wind_speed",
            what="no wind speed: the convection model needs one",
            expected="a logged wind_speed ([logs.NAME] columns.wind_speed = { column = ..., "
            "unit = ... }) or, for a station that measures no wind (BSRN), an assumed constant "
            '[model] wind_speed = 2.0 [m s-1] with convection_scale = "fit"',
            found="no log maps wind_speed and [model] has no wind_speed",
        )
    need = [("air_temperature", "always")]
    if s.wind_speed is None:
        need.append(("wind_speed", "always"))
    if s.incoming_radiation in ("measured", "erbs", "dirint"):
        need.append(("shortwave_down", f'incoming_radiation = "{s.incoming_radiation}"'))
    if s.incoming_radiation == "model1":
        need.append(("relative_humidity", 'incoming_radiation = "model1" (precipitable water)'))
    if s.sky_longwave == "measured":
        need.append(("longwave_down", 'sky_longwave = "measured"'))
    if s.sky_longwave == "brutsaert":
        need.append(("relative_humidity", 'sky_longwave = "brutsaert" (vapour pressure)'))
    if s.latent_heat:
        need.append(("relative_humidity", "latent_heat = true"))
    if s.far_side == "logged":
        need.append(("interior_air_temperature", 'far_side = "logged"'))
    if s.shading == "logged":
        need.append(("shaded_fraction", 'shading = "logged"'))
        if s.incoming_radiation == "measured":
            need.append(
                ("shortwave_direct_normal", 'shading = "logged" with measured shortwave (the beam)')
            )
    for q, why in need:
        if q not in mapped:
            raise ctx.error(
                key="[model]" if why != "always" else "[logs]",
                what=f"the model needs a logged {q}" + ("" if why == "always" else f" ({why})"),
                expected=f"a [logs.NAME] columns.{q} = {{ column = ..., unit = ... }} entry",
                found="none in any log",
            )
    return sorted({q for q, _ in need})


# =============================================================================================
# surfaces and their parameters
# =============================================================================================
def _named_tables(ctx: _Ctx, raw: list, section: str, default_name: Any, check=None):
    """``(name, table)`` of each ``[[section]]`` table; names unique (``check`` validates one)."""
    out: list[tuple[str, _Table]] = []
    for i, item in enumerate(raw):
        if not isinstance(item, dict):
            raise ctx.error(
                key=f"[[{section}]] #{i + 1}", expected="a table", found=_type_word(item)
            )
        nm = item.get("name")
        header = f"[[{section}]] #{i + 1}" + (f' ("{nm}")' if isinstance(nm, str) else "")
        st = _Table(ctx, item, header, "", ((section,), i))
        name = st.take("name", "str", default_name)
        if check is not None:
            check(st, {"name": name}, {})
        if name in (n for n, _ in out):
            what = section.removesuffix("s")
            raise st.err("name", value=name, expected=f"a unique {what} name", found="a duplicate")
        out.append((name, st))
    return out


def _surface_tables(ctx: _Ctx, raw_surfaces: list) -> list[tuple[str, _Table]]:
    default = "surface" if len(raw_surfaces) == 1 else REQUIRED
    return _named_tables(ctx, raw_surfaces, "surfaces", default)


def material_presets() -> dict[str, dict[str, float]]:
    """The presets of :mod:`invphys.models.materials` as plain dicts of run-file keys."""
    keys = (
        "albedo",
        "emissivity",
        "thermal_conductivity",
        "density",
        "specific_heat",
        "thickness",
        "r_value",
        "heat_capacity",
        "thermal_inertia",
        "moisture_availability",
        "roughness_length",
        "kb_inverse",
    )
    out: dict[str, dict[str, float]] = {}
    for name in _materials_mod.MATERIALS:
        raw = _materials_mod.get_material(name).params()
        out[str(name)] = {
            k: float(v)
            for k in keys
            if isinstance(v := raw.get(k), int | float)
            and not isinstance(v, bool)
            and math.isfinite(v)
        }
    return out


def _read_surfaces(ctx: _Ctx, surf_tables, model: ModelOptions, logs: Mapping[str, LogSpec]):
    presets = material_presets()
    mapped = {q for spec in logs.values() for q in spec.columns}
    surfaces, from_data, settings = [], [], []
    for name, st in surf_tables:
        s = convert(
            st,
            SurfaceSpec,
            {"n_surfaces": len(surf_tables)},
            skip=("parameters",),
            extra={"parameters": None},
            done=False,
        )
        _material_known(st, s.material, presets)
        _tilted_needs_split(st, s.tilt, model, mapped)
        if s.albedo_model == "zenith" and s.tilt > 0:
            raise st.err(
                "albedo_model",
                value=s.albedo_model,
                what="the zenith-dependent albedo is a horizontal surface's",
                expected='albedo_model = "constant" on a tilted surface',
                found=f"tilt = {s.tilt:g}",
            )
        defaults = _parameter_defaults(s, presets, model)
        pt = st.table("parameters") or _Table(ctx, {}, st.header, "parameters.", st.block)
        st.done()
        params, p_settings, data_based = _read_parameters(pt, defaults, model)
        from_data.extend((len(surfaces), k) for k in data_based)
        surfaces.append(
            Surface(
                name,
                s.material,
                math.radians(s.tilt),
                math.radians(s.azimuth),
                MappingProxyType(params),
                s.thickness,
                s.albedo_model,
            )
        )
        settings.append({**dataclasses.asdict(s), "name": name, "parameters": p_settings})
    return surfaces, from_data, settings


def _material_known(st: _Table, material: str | None, presets: Mapping) -> None:
    if material is not None and material not in presets:
        raise st.err(
            "material",
            value=material,
            expected=f"one of the presets: {', '.join(sorted(presets))}",
            found=_toml_repr(material),
            hint=did_you_mean(material, presets),
        )


def _tilted_needs_split(st: _Table, tilt: float, model: ModelOptions, mapped: set) -> None:
    """A tilted plane with measured shortwave needs the logged beam/diffuse split."""
    if not (tilt > 0 and model.incoming_radiation == "measured"):
        return
    lacking = [q for q in ("shortwave_direct_normal", "shortwave_diffuse") if q not in mapped]
    if lacking:
        raise st.err(
            "tilt",
            value=tilt,
            what="a tilted surface with measured shortwave needs the beam/diffuse split",
            expected=f"logged {' and '.join(lacking)} (docs/physics.md §3.4), or "
            'incoming_radiation = "model1"',
            found="only the global horizontal shortwave",
        )


#: Placeholder initial temperature [K]; the build stage replaces it from the data.
_INIT_T = 288.15
_FROM_DATA = "mean air temperature of the first 3 h"


def _parameter_defaults(s: SurfaceSpec, presets: Mapping, model: ModelOptions) -> dict:
    """Every parameter this surface has under the model choices: default value and source."""
    pre = dict(presets.get(s.material, {})) if s.material else {}
    if s.thickness is not None:
        pre["thickness"] = s.thickness
    if "r_value" not in pre and {"thickness", "thermal_conductivity"} <= pre.keys():
        pre["r_value"] = pre["thickness"] / pre["thermal_conductivity"]
    if "heat_capacity" not in pre and {"thickness", "density", "specific_heat"} <= pre.keys():
        pre["heat_capacity"] = pre["thickness"] * pre["density"] * pre["specific_heat"]
    if (
        "thermal_inertia" not in pre
        and {
            "thermal_conductivity",
            "density",
            "specific_heat",
        }
        <= pre.keys()
    ):
        pre["thermal_inertia"] = math.sqrt(
            pre["thermal_conductivity"] * pre["density"] * pre["specific_heat"]
        )
    if "thermal_inertia" in pre:
        pre.setdefault("thermal_inertia_top", pre["thermal_inertia"])
    if {"density", "specific_heat"} <= pre.keys():
        for k in ("volumetric_heat_capacity_top", "volumetric_heat_capacity"):
            pre.setdefault(k, pre["density"] * pre["specific_heat"])
    pre.setdefault("top_layer_thickness", TOP_LAYER_THICKNESS)
    mat = f"material {s.material}"
    d: dict[str, tuple[float | None, str]] = {
        k: (pre.get(k), mat) for k in ("albedo", "emissivity")
    }
    d["convection_scale"] = (
        1.0 if model.convection_scale == "fit" else float(model.convection_scale),
        "[model]",
    )
    for k in CONDUCTION_PARAMS[model.conduction]:
        from_data = k in ("interior_temperature_initial", "deep_temperature")
        d[k] = (_INIT_T, _FROM_DATA) if from_data else (pre.get(k), mat)
    if model.conduction == "interior_node" and model.far_side != "none":
        d["far_side_r_value"] = (pre.get("r_value"), mat)
    if model.far_side == "fit":
        far = {
            "r_value": "interior_temperature",
            "interior_node": "far_side_temperature",
            "slab": "bottom_temperature",
        }[model.conduction]
        d[far] = (_INIT_T, _FROM_DATA)
    if model.conduction == "slab" and model.slab_bottom == "film":
        from ..models.thermal import INTERIOR_FILM_COEFFICIENT

        d["interior_film_coefficient"] = (INTERIOR_FILM_COEFFICIENT, "ISO 6946 R_si = 0.13 m2K/W")
    if model.convection == "monin_obukhov":
        for k, fallback in (("roughness_length", ROUGHNESS_LENGTH), ("kb_inverse", KB_INVERSE)):
            known = k in pre
            d[k] = (pre.get(k, fallback), mat if known else "default")
    if model.latent_heat:
        d["moisture_availability"] = (pre.get("moisture_availability", 0.2), "default")
    if model.surface_heat_capacity:
        d["surface_heat_capacity"] = (1e4, "default")
    if model.process_noise:
        for k in _process_noise_names(model):
            d[k] = (PROCESS_NOISE_MEDIAN, "default (free, log-normal prior)")
    return d


#: The median of the default prior of every process-noise intensity. [K s^-½]
PROCESS_NOISE_MEDIAN = 3e-3


def _process_noise_names(model: ModelOptions) -> list[str]:
    """The process-noise intensities of the model's states (docs/physics.md §10.4)."""
    names = ["process_noise_surface"] if model.surface_heat_capacity else []
    if model.conduction in ("interior_node", "semi_infinite"):
        names.append("process_noise_interior")
    elif model.conduction in ("slab", "soil_column"):
        names += ["process_noise_top_cell", "process_noise_deep_cells"]
    return names


def _read_parameters(pt: _Table, defaults: Mapping, model: ModelOptions):
    """The surface's parameters; also which initial temperatures come from the data."""
    for k in pt.data:
        if k not in defaults:
            why = (
                ""
                if k not in PARAMETERS
                else f' (not used with conduction = "{model.conduction}" and these options)'
            )
            raise pt.err(
                k,
                what=f"unknown parameter{why}",
                expected=f"one of {', '.join(defaults)}",
                found=k,
                hint=did_you_mean(k, defaults),
            )
    params: dict[str, Param] = {}
    settings: dict[str, Any] = {}
    for k, (dv, src) in defaults.items():
        free_default = k == "convection_scale" and model.convection_scale == "fit"
        if k.startswith("process_noise_") and k not in pt.data:
            pt.allowed.append(k)
            params[k] = Param(
                dv, prior=LogNormal(math.log(dv), 2.0), unit=SI_UNITS[PARAMETERS[k].kind]
            )
            settings[k] = dict(value=dv, fixed=False, source=src)
            continue
        p, spec = _read_param(pt, k, PARAMETERS[k], dv, default_free=free_default, default_from=src)
        params[k] = p
        if k in pt.data or free_default:
            settings[k] = spec
    pt.done()
    data_based = [
        k
        for k in (
            "interior_temperature_initial",
            "deep_temperature",
            "interior_temperature",
            "far_side_temperature",
            "bottom_temperature",
        )
        if k in params
        and not (
            isinstance(pt.data.get(k), dict)
            and "value" in pt.data[k]
            or isinstance(pt.data.get(k), int | float)
        )
    ]
    return params, settings, data_based


def _range_error(t: _Table, key: str, raw, v: float, info: ParamInfo, what: str):
    lo, hi = info.hard
    si = SI_UNITS[info.kind]
    rng = f"[{lo:g}, {hi:g}]" if math.isfinite(hi) else f"> {lo:g}"
    return t.err(
        key,
        value=raw,
        cls=PhysicalRangeError,
        expected=f"{info.description} {what} within {rng} {si}",
        found=f"{v:g} {si}",
    )


def _physical(info: ParamInfo, v: float, what: str) -> bool:
    lo, hi = info.hard
    positive = lo == 0 and not math.isfinite(hi) and what != "lower bound"
    return lo <= v <= hi and not (positive and v <= 0)


def _read_param(t: _Table, name, info: ParamInfo, default_value, *, default_free, default_from):
    """One parameter: a bare number (fixed) or a table (free unless ``fixed = true``)."""
    t.allowed.append(name)
    raw = t.data.get(name, REQUIRED)
    si = SI_UNITS[info.kind]
    if raw is REQUIRED or isinstance(raw, int | float) and not isinstance(raw, bool):
        return _fixed_or_default_param(
            t, name, info, raw, default_value, default_free, default_from
        )
    if not isinstance(raw, dict):
        raise t.err(
            name,
            value=raw,
            expected="a number (fixed) or a table { value, lower, upper, prior, fixed, unit }",
            found=_type_word(raw),
        )
    pt = _Table(t.ctx, raw, t.header, f"{t.prefix}{name}.", t.block)
    s = convert(pt, ParamSpec, skip=("prior",), extra={"prior": None}, done=False)
    unit = None
    if s.unit is not None:
        unit = get_unit(
            s.unit,
            info.kind,
            file=t.ctx.label,
            key=f'{t.where(name)}.unit = "{s.unit}"',
            line=t.ctx.line_of(t.block, f"{t.prefix}{name}.unit"),
        )
    conv = (lambda x: None if x is None else float(unit.to_si(x))) if unit else (lambda x: x)
    value, lower, upper = conv(s.value), conv(s.lower), conv(s.upper)
    for v, raw_v, what, k in (
        (value, s.value, "value", "value"),
        (lower, s.lower, "lower bound", "lower"),
        (upper, s.upper, "upper bound", "upper"),
    ):
        if v is not None and not _physical(info, v, what):
            raise _range_error(pt, k, raw_v, v, info, what)
    if lower is not None and upper is not None and not lower < upper:
        kind = "inverted" if lower > upper else "empty"
        raise pt.err(
            "upper",
            value=s.upper,
            expected=f"upper > lower = {s.lower:g}",
            found=f"{kind} bounds (lower = {s.lower:g}, upper = {s.upper:g}; "
            "they are never swapped)",
        )
    prior, prior_s = _read_prior(pt, unit, (lower, upper))
    pt.done()
    if prior is not None:
        plo, phi = prior.support()
        lower = lower if lower is not None else (plo if math.isfinite(plo) else None)
        upper = upper if upper is not None else (phi if math.isfinite(phi) else None)
    lower = info.default_bounds[0] if lower is None else lower
    upper = info.default_bounds[1] if upper is None else upper
    if not lower < upper:
        raise pt.err(
            "upper" if s.upper is not None else "lower",
            expected=f"lower < upper (with the default bounds [{info.default_bounds[0]:g}, "
            f"{info.default_bounds[1]:g}] {si} for the one not given)",
            found=f"lower = {lower:g}, upper = {upper:g} {si}",
        )
    if value is None:
        value = _initial_value(pt, name, default_value, s.fixed, lower, upper, prior)
    try:
        p = Param(value, lower=lower, upper=upper, prior=prior, fixed=s.fixed, unit=si)
    except ValueError as e:
        raise pt.err(
            "value",
            value=s.value if s.value is not None else value,
            expected="a valid parameter",
            found=str(e).removeprefix("Param: "),
        ) from None
    return p, {**dataclasses.asdict(s), "prior": prior_s}


def _fixed_or_default_param(t, name, info, raw, default_value, default_free, default_from):
    """A parameter given as a bare number (fixed), or not given (its default)."""
    si = SI_UNITS[info.kind]
    value = default_value if raw is REQUIRED else float(raw)
    if value is None:
        raise t.err(
            name,
            what=f"no value for {name}",
            expected=f"{name} = a value in {si}"
            + (
                ", or a material and the surface's thickness (R = L/k, C = rho c L)"
                if name in ("r_value", "heat_capacity", "far_side_r_value")
                else ", or a material preset that provides it"
            ),
            found="none",
        )
    if not _physical(info, value, "value"):
        raise _range_error(t, name, value, value, info, "value")
    fixed = raw is not REQUIRED or not default_free
    lo, hi = info.default_bounds
    try:
        p = (
            Param(value, fixed=True, unit=si)
            if fixed
            else Param(value, lower=lo, upper=hi, unit=si)
        )
    except ValueError as e:
        raise t.err(name, value=value, expected="a valid parameter", found=str(e)) from None
    source = "run file" if raw is not REQUIRED else default_from
    return p, dict(value=value, fixed=fixed, source=source)


def _initial_value(pt, name, default_value, fixed, lower, upper, prior) -> float:
    """The default, or the prior's mean when the default lies outside the bounds."""
    value = default_value
    inside = value is not None and (fixed or lower < value < upper)
    if not inside and prior is not None and prior.mean_sd() is not None:
        m = prior.mean_sd()[0]
        if lower < m < upper:
            value = m
    if value is None:
        raise pt.err(
            "value", expected=f"an initial value (no material preset gives {name})", found="none"
        )
    return value


def _read_prior(t: _Table, unit, bounds):
    """A parameter's ``prior`` table → the prior (SI) and its settings."""
    pt = t.table("prior")
    if pt is None:
        return None, None
    kind = pt.take("kind", "str", REQUIRED, tuple(PRIOR_SPECS))
    s = dataclasses.asdict(convert(pt, PRIOR_SPECS[kind]))
    aff = (lambda x: float(unit.to_si(x))) if unit else (lambda x: x)
    sca = (lambda x: float(unit.difference_to_si(x))) if unit else (lambda x: x)
    lo_b, hi_b = bounds

    def box(lo, hi):
        lo_si = aff(lo) if lo is not None else lo_b
        hi_si = aff(hi) if hi is not None else hi_b
        return lo_si, hi_si

    try:
        if kind == "normal":
            return Normal(aff(s["mean"]), sca(s["sd"])), s
        if kind == "lognormal":
            if unit is not None and unit.offset != 0:
                raise pt.err(
                    "mu",
                    value=s["mu"],
                    expected="a unit without an offset for a log-normal "
                    "prior (write the parameter in SI units)",
                    found=f'"{unit.name}"',
                )
            shift = math.log(unit.scale) if unit else 0.0
            return LogNormal(s["mu"] + shift, s["sigma"]), s
        lo_si, hi_si = box(s["lower"], s["upper"])
        if kind == "truncnormal":
            lo_si = -math.inf if lo_si is None else lo_si
            hi_si = math.inf if hi_si is None else hi_si
            return TruncatedNormal(aff(s["mean"]), sca(s["sd"]), lo_si, hi_si), s
        if lo_si is None or hi_si is None:
            raise pt.err(
                "lower",
                expected="finite lower and upper for a uniform prior "
                "(here or as the parameter's bounds)",
                found="none",
            )
        return Uniform(lo_si, hi_si), s
    except ValueError as e:
        if isinstance(e, InputError):
            raise
        raise pt.err("kind", value=kind, expected="a valid prior", found=str(e)) from None


# =============================================================================================
# sensors
# =============================================================================================
def _sensor_tables(ctx: _Ctx, raw_sensors: list) -> list[tuple[str, _Table]]:
    return _named_tables(ctx, raw_sensors, "sensors", REQUIRED, _name_is_identifier)


def _read_sensors(
    ctx: _Ctx, sensor_tables, logs: Mapping[str, LogSpec], surface_names, conduction=None
):
    """Every ``[[sensors]]`` table: log sensors, video sensors and visible cameras."""
    drafts, videos, rgbs = [], [], []
    settings: dict[str, list] = {
        "log": [], "video": [], "rgb": [], "colour_video": [], "colour_objects": []
    }  # fmt: skip
    context = {"logs": logs, "surface_names": surface_names, "conduction": conduction}
    for _name, st in sensor_tables:
        kind = st.take("kind", "str", REQUIRED, SENSOR_KINDS)
        if kind == "rgb" and st.has("video"):
            cs, cset = _read_colour_video_sensor(ctx, st, context)
            settings["colour_objects"].append(cs)
            settings["colour_video"].append(cset)
        elif kind == "rgb":
            rs, rset = _read_rgb_sensor(ctx, st, context)
            rgbs.append(rs)
            settings["rgb"].append(rset)
        elif st.has("video"):
            vs, vset = _read_video_sensor(ctx, st, context)
            videos.append(vs)
            settings["video"].append(vset)
        else:
            draft, sset = _read_log_sensor(ctx, st, kind, context)
            drafts.append(draft)
            settings["log"].append(sset)
    return drafts, videos, rgbs, settings


def _band_si(ctx: _Ctx, st: _Table, band: list | None, band_unit: str):
    if band is None:
        return None
    bu = get_unit(band_unit, "length", file=ctx.label, key=f'{st.header} band_unit = "{band_unit}"')
    lo, hi = (float(bu.to_si(b)) for b in band)
    return (lo, hi)


def _read_log_sensor(ctx: _Ctx, st: _Table, kind: str, context: Mapping):
    quantity = SENSOR_QUANTITY[kind]
    qkind = QUANTITIES[quantity].kind
    s = convert(
        st,
        SensorSpec,
        {**context, "si_unit": SI_UNITS[qkind]},
        skip=("noise", "calibration"),
        extra={"noise": None, "calibration": None},
        done=False,
    )
    unit = get_unit(
        s.unit,
        qkind,
        file=ctx.label,
        key=f'{st.header} unit = "{s.unit}"',
        line=ctx.line_of(st.block, "unit"),
    )
    noise, nparams = _read_noise(st, s.name, unit)
    cal, cal_s = _read_calibration(ctx, st, kind, unit)
    if cal.offset_fit and cal.offset_sd is not None:
        nparams[f"{s.name}.offset"] = Param(
            0.0, prior=Normal(0.0, cal.offset_sd), unit=SI_UNITS[qkind]
        )
    st.done()
    sensor = Sensor(
        s.name,
        kind,
        quantity,
        s.log,
        s.column,
        s.unit,
        SI_UNITS[qkind],
        s.surface,
        noise.model,
        None if noise.sigma == "fit" else float(unit.difference_to_si(noise.sigma)),
        None if not isinstance(noise.rho, float) else noise.rho,
        cal,
        _band_si(ctx, st, s.band, s.band_unit),
        MappingProxyType(nparams),
        float(s.depth),
    )
    sset = {
        **dataclasses.asdict(s),
        "noise": dataclasses.asdict(noise),
        "calibration": cal_s,
    }
    if s.band is None:
        del sset["band"], sset["band_unit"]
    if kind != "ground_heat_flux":
        del sset["depth"]
    return SensorDraft(sensor, s.unit), sset


def _read_noise(st: _Table, name: str, unit) -> tuple[NoiseSpec, dict[str, Param]]:
    nt = st.table("noise")
    if nt is None:
        return NoiseSpec("ar1", "fit", "fit"), {}
    n = convert(nt, NoiseSpec)
    nparams = {}
    if isinstance(n.rho, float):
        nparams[f"rho_{name}"] = Param(n.rho, fixed=True, unit="")
    return n, nparams


def _read_calibration(ctx: _Ctx, st: _Table, kind: str, unit) -> tuple[Calibration, dict]:
    ct = st.table("calibration")
    if ct is None:
        none = dict(
            gain=1.0,
            offset=0.0,
            offset_sd=None,
            assumed_emissivity=None,
            reflected_temperature=None,
        )
        return Calibration(1.0, 0.0, None, None), none
    c = convert(ct, CalibrationSpec, {"kind": kind})
    rtemp = None
    if c.reflected_temperature is not None:
        ru = get_unit(
            c.reflected_temperature_unit,
            "temperature",
            file=ctx.label,
            key=f"{st.header} calibration.reflected_temperature_unit",
        )
        rtemp = float(ru.to_si(c.reflected_temperature))
        if not 150 <= rtemp <= 400:
            raise ct.err(
                "reflected_temperature",
                value=c.reflected_temperature,
                cls=PhysicalRangeError,
                expected="a temperature within [150, 400] K",
                found=f"{rtemp:g} K",
            )
    fit = c.offset == "fit"
    offset = 0.0 if fit else float(unit.difference_to_si(float(c.offset)))
    sd = None if c.offset_sd is None else float(unit.difference_to_si(c.offset_sd))
    cal = Calibration(c.gain, offset, c.assumed_emissivity, rtemp, offset_sd=sd, offset_fit=fit)
    return cal, dataclasses.asdict(c)


def _read_video_sensor(ctx: _Ctx, st: _Table, context: Mapping):
    """``[[sensors]]`` with ``video``: a ``(time, y, x)`` stack fitted pixel by pixel."""
    s = convert(st, VideoSensorSpec, context)
    quantity = SENSOR_QUANTITY[s.kind]
    qkind = QUANTITIES[quantity].kind
    vpath = _existing(ctx, st, "video", s.video, "an existing file")
    unit = None
    if s.unit is not None:
        unit = get_unit(
            s.unit,
            qkind,
            file=ctx.label,
            key=f'{st.header} unit = "{s.unit}"',
            line=ctx.line_of(st.block, "unit"),
        )
    u = unit if unit is not None else get_unit(SI_UNITS[qkind], qkind)
    mask = None if s.mask is None else _existing(ctx, st, "mask", s.mask, "an existing .npy file")
    vs = VideoSensor(
        s.name,
        s.kind,
        quantity,
        vpath,
        s.unit,
        SI_UNITS[qkind],
        s.surface,
        None if s.saturation is None else float(u.to_si(s.saturation)),
        None if s.sigma is None else float(u.difference_to_si(s.sigma)),
        mask,
        _band_si(ctx, st, s.band, s.band_unit),
    )
    return vs, dataclasses.asdict(s)


def _read_colour_video_sensor(ctx: _Ctx, st: _Table, context: Mapping):
    """``[[sensors]] kind = "rgb"`` with ``video``: a colour image stack."""
    s = convert(st, ColourVideoSensorSpec, context)
    npy = "an existing .npy file"

    def opt(k: str, v: str | None, expected: str = npy) -> Path | None:
        return None if v is None else _existing(ctx, st, k, v, expected)

    sensor = ColourVideoSensor(
        name=s.name,
        path=_existing(ctx, st, "video", s.video, "an existing file or folder of frames"),
        times=opt("times", s.times, "an existing CSV file"),
        encoding=s.encoding,
        black_level=float(s.black_level),
        white_level=None if s.white_level is None else float(s.white_level),
        saturation=None if s.saturation is None else float(s.saturation),
        dark_level=float(s.dark_level),
        surface=s.surface,
        mask=opt("mask", s.mask),
        labels=opt("labels", s.labels),
        normals=opt("normals", s.normals),
        view_zenith=math.radians(s.view_zenith),
        view_azimuth=math.radians(s.view_azimuth % 360.0),
        roll=math.radians(s.roll),
        focal_length=s.focal_length,
        principal_point=None
        if s.principal_point is None
        else (float(s.principal_point[0]), float(s.principal_point[1])),
        illuminant_colour=tuple(s.illuminant_colour),  # pyright: ignore[reportArgumentType]
        sky_colour=None if s.sky_colour is None else tuple(s.sky_colour),  # pyright: ignore
        brdf=s.brdf,
        variant=s.variant,
        sigma=s.sigma,
    )
    return sensor, dataclasses.asdict(s)


def _existing(ctx: _Ctx, st: _Table, key: str, name: str, expected: str) -> Path:
    p = (ctx.dir / name).resolve()
    if not p.exists():
        raise st.err(key, value=name, cls=MissingFileError, expected=expected, found=f"no file {p}")
    return p


def _read_rgb_sensor(ctx: _Ctx, st: _Table, context: Mapping):
    """``[[sensors]] kind = "rgb"``: the validated :class:`RGBSensor` and its settings."""
    s = convert(st, RGBSensorSpec, context, skip=("noise",), extra={"noise": None}, done=False)
    nt = st.table("noise")
    noise = convert(nt, RGBNoiseSpec).model if nt is not None else "white"
    st.done()
    sensor = RGBSensor(
        s.name,
        s.log,
        tuple(s.columns),
        s.encoding,
        s.surface,
        math.radians(s.view_zenith),
        math.radians(s.view_azimuth % 360.0),
        tuple(s.illuminant_colour),
        None if s.sky_colour is None else tuple(s.sky_colour),
        s.variant,
        noise,
    )
    return sensor, {**dataclasses.asdict(s), "noise": {"model": noise}}
