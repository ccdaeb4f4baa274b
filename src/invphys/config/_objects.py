"""The resolved run: what a run file says, checked, in SI units, before any log is read.

:func:`invphys.config.read_spec` returns these inside a :class:`~invphys.config.RunSpec`;
the build stage (:mod:`invphys.build`) reads the logs they name and assembles the problem.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any, NoReturn

import pandas as pd

from ..fit._params import Param
from ..internal._logspec import ColumnRequest

__all__ = [
    "RGB_CHANNELS",
    "Calibration",
    "ColourVideoSensor",
    "LogSpec",
    "ModelOptions",
    "RGBSensor",
    "Sensor",
    "Site",
    "Surface",
    "VideoSensor",
]

#: The camera channels of an ``rgb`` sensor; its observations are ``<name>_r`` etc.
RGB_CHANNELS = ("r", "g", "b")


class _FrozenDict(dict):
    """A dict that refuses changes (still a dict, so ``json.dumps`` writes it)."""

    def _refuse(self: Any, *a: Any, **k: Any) -> NoReturn:  # self: Any fits each overload
        raise TypeError("Run settings are immutable")

    __setitem__ = __delitem__ = clear = pop = popitem = setdefault = update = _refuse
    __ior__ = _refuse

    def __hash__(self):  # pragma: no cover - not needed, but frozen things hash
        return hash(json.dumps(self, sort_keys=True, default=str))


def _freeze(obj):
    if isinstance(obj, Mapping):
        return _FrozenDict({k: _freeze(v) for k, v in obj.items()})
    if isinstance(obj, list | tuple):
        return tuple(_freeze(v) for v in obj)
    return obj


@dataclasses.dataclass(frozen=True)
class Site:
    """Where the surfaces are: latitude [deg, north-positive], longitude [deg, east-positive],
    elevation [m], and the timezone (an IANA name or offset; ``None`` when every log carries
    UTC offsets)."""

    latitude: float
    longitude: float
    elevation: float
    timezone: str | None


@dataclasses.dataclass(frozen=True)
class LogSpec:
    """One ``[logs.NAME]`` entry: where the file is and how to read it."""

    name: str
    path: Path | None
    format: str
    time_column: str
    time_format: str
    timezone: str | None
    columns: Mapping[str, ColumnRequest]
    delimiter: str
    decimal: str
    comment: str | None
    skip_lines: int
    missing: tuple[str, ...]
    time_label: str = "instant"  # or "start", "end", "middle": interval-mean records


@dataclasses.dataclass(frozen=True)
class ModelOptions:
    """The ``[model]`` choices (see ``docs/run-files.md``)."""

    incoming_radiation: str
    sky_longwave: str
    convection: str
    convection_scale: float | str
    conduction: str
    far_side: str
    slab_bottom: str | None
    slab_thickness: float | None
    slab_n_cells: int | None
    characteristic_length: float
    latent_heat: bool
    surface_heat_capacity: bool
    shading: str
    solar_position: str
    time_step: pd.Timedelta
    max_gap: int
    start: pd.Timestamp | None
    end: pd.Timestamp | None
    wind_speed: float | None = None  # assumed constant wind [m s-1] when no log has wind
    spin_up: str = "none"  # the initial state: "none" or "cyclic" (soil_column only)
    process_noise: bool = False  # the grey-box state-space fit (docs/physics.md §10.4)
    initial_state_sd: float = 0.0  # sd of the conduction state before the first step [K]
    state_filter: str = "ekf"  # "ekf" or "ukf"
    measurement_height: float = 2.0  # wind and air temperature height [m] (monin_obukhov)

    @property
    def time_step_seconds(self) -> float:
        """The model step Δ. [s]"""
        return self.time_step.total_seconds()


@dataclasses.dataclass(frozen=True)
class Surface:
    """One surface: its parameters (``dict[str, Param]``, SI units), material preset and
    orientation (``tilt`` from horizontal, ``azimuth`` from north clockwise). [rad]"""

    name: str
    material: str | None
    tilt: float
    azimuth: float
    params: Mapping[str, Param]
    #: Layer thickness [m] (``None``: not given).
    thickness: float | None = None
    #: ``"constant"`` or ``"zenith"`` (docs/physics.md §3.5).
    albedo_model: str = "constant"


@dataclasses.dataclass(frozen=True)
class Calibration:
    """A sensor's calibration: ``signal = gain × model + offset`` (offset in SI units of the
    sensor's quantity); ``assumed_emissivity`` and ``reflected_temperature`` [K] are what a camera
    that already converted radiance to temperature assumed (``None``: not converted)."""

    gain: float
    offset: float
    assumed_emissivity: float | None
    reflected_temperature: float | None
    #: The instrument's stated accuracy (1 sd of its offset), SI; ``None``: not given.
    offset_sd: float | None = None
    #: Whether the offset is a free parameter ``<sensor>.offset`` (prior N(0, offset_sd)).
    offset_fit: bool = False


@dataclasses.dataclass(frozen=True)
class Sensor:
    """One sensor: what it measured, from which log column, which surface it sees, its noise
    model and calibration. ``params`` holds any noise or calibration parameter the run file
    made a fitted or explicitly specified :class:`~invphys.fit.Param`: the noise ones named
    as :class:`invphys.fit.Problem` names them (``sigma_<sensor>``, ``rho_<sensor>``), a
    fitted calibration offset as the scene reads it (``<sensor>.offset``)."""

    name: str
    kind: str
    quantity: str
    log: str
    column: str
    unit: str
    si_unit: str
    surface: str
    noise: str
    sigma: float | None
    rho: float | None
    calibration: Calibration
    band: tuple[float, float] | None
    params: Mapping[str, Param]
    depth: float = 0.0  # ground_heat_flux: the plate's depth below the surface [m]


@dataclasses.dataclass(frozen=True)
class VideoSensor:
    """A ``[[sensors]]`` table with ``video = "FILE"``: a ``(time, y, x)`` stack (read by
    :func:`invphys.io.read_video`) fitted pixel by pixel by :func:`invphys.fit.fit_pixels`.
    ``unit`` is the run file's (``None``: the file's ``units`` attribute, else SI);
    ``saturation`` [SI] and ``sigma`` [SI] are ``None`` when not given; ``mask`` a ``.npy``
    bool ``(y, x)`` file of the pixels to fit."""

    name: str
    kind: str
    quantity: str
    path: Path
    unit: str | None
    si_unit: str
    surface: str
    saturation: float | None
    sigma: float | None
    mask: Path | None
    band: tuple[float, float] | None


@dataclasses.dataclass(frozen=True)
class ColourVideoSensor:
    """A ``[[sensors]]`` table with ``kind = "rgb"`` and ``video``: a colour image stack (read
    by :func:`invphys.io.read_colour_stack`) fitted per pixel and per labelled region.
    Angles in radians; ``mask``, ``labels``, ``normals`` are ``.npy`` files or ``None``;
    levels in raw units, ``dark_level`` and ``sigma`` at full scale 1."""

    name: str
    path: Path
    times: Path | None
    encoding: str
    black_level: float
    white_level: float | None
    saturation: float | None
    dark_level: float
    surface: str
    mask: Path | None
    labels: Path | None
    normals: Path | None
    view_zenith: float
    view_azimuth: float
    roll: float
    focal_length: float | None
    principal_point: tuple[float, float] | None
    illuminant_colour: tuple[float, float, float]
    sky_colour: tuple[float, float, float] | None
    brdf: str
    variant: str
    sigma: float | None


@dataclasses.dataclass(frozen=True)
class RGBSensor:
    """A ``[[sensors]]`` table with ``kind = "rgb"``: one surface patch's linear camera RGB per
    log row (``columns`` R, G, B normalised to full scale 1), decoded from ``encoding``.
    ``view_zenith``/``view_azimuth`` [rad] point from the surface to the camera;
    ``illuminant_colour``/``sky_colour`` are the camera's response to a white diffuser's
    radiance under the sun / the sky [full scale per W m⁻² sr⁻¹]."""

    name: str
    log: str
    columns: tuple[str, str, str]
    encoding: str
    surface: str
    view_zenith: float
    view_azimuth: float
    illuminant_colour: tuple[float, float, float]
    sky_colour: tuple[float, float, float] | None
    variant: str
    noise: str

    @property
    def channel_names(self) -> tuple[str, str, str]:
        """Observation names of the three channels (``<name>_r``, ``_g``, ``_b``)."""
        r, g, b = RGB_CHANNELS
        return (f"{self.name}_{r}", f"{self.name}_{g}", f"{self.name}_{b}")
