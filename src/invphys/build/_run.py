"""The validated run, and :func:`load_run`: config → data → :class:`Run`.

``run_sha256`` is the SHA-256 of the *normalised* settings (every key with its default filled
in, numbers as floats, written as canonical JSON: sorted keys, no whitespace), so comments,
key order and ``1`` versus ``1.0`` do not change it and any changed setting does. The input
files' own SHA-256 are listed separately in ``Run.inputs``.
"""

from __future__ import annotations

import dataclasses
import json
import warnings as _warnings
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any, cast

import numpy as np

from ..config._convert import settings_sha256
from ..config._objects import (
    ColourVideoSensor,
    LogSpec,
    ModelOptions,
    RGBSensor,
    Site,
    VideoSensor,
    _freeze,
)
from ..config._read import OutputSettings, read_spec
from ..config._schema import FitSpec, MCMCSpec, VariantsSpec
from ..fit._params import Param
from ._data import InputFile, RunData, _OnGrid, load_data
from ._plausibility import check_plausibility

__all__ = ["Run", "load_run", "register_problem_builder"]


@dataclasses.dataclass(frozen=True)
class _RunSource:
    """Run's first fields (before the ``_OnGrid`` ones): the run file,
    its settings and their hash, the input files and the site."""

    path: Path
    settings: Mapping[str, Any]
    run_sha256: str
    inputs: tuple[InputFile, ...]
    site: Site


@dataclasses.dataclass(frozen=True)
class Run(_OnGrid, _RunSource):
    """A validated run: settings, aligned data and parameter specifications (immutable).

    Attributes
    ----------
    path
        The run file.
    settings
        The normalised settings (every key, defaults filled in; JSON-serialisable, read-only).
    run_sha256
        SHA-256 of ``settings`` as canonical JSON.
    inputs
        The run file and every log, each with its SHA-256.
    site
        :class:`~invphys.config.Site`.
    time
        UTC ``DatetimeIndex`` of the model steps.
    drivers
        Quantity → float64 array on ``time`` in SI units (NaN where the logs had no data —
        never filled; see :meth:`bridged_drivers`).
    driver_mask
        True at steps where every driver the model needs is valid.
    observations
        Sensor name → :class:`~invphys.build.Observation`.
    segments
        ``(start, stop)`` index ranges of ``time`` the forward model runs over: split where the
        drivers are invalid for more than ``model.max_gap`` steps.
    gaps
        Counts: invalid driver steps, steps bridged inside segments, long gaps, per-sensor
        missing steps.
    alignment
        Log name → how it was aligned (``"average"`` / ``"interpolate"`` for samples,
        ``"interval_mean"`` for interval means), its median spacing in seconds and its
        ``time_label``.
    surfaces, sensors
        Tuples of :class:`~invphys.config.Surface` and :class:`~invphys.config.Sensor`.
    model, fit, mcmc, output
        :class:`~invphys.config.ModelOptions`, :class:`~invphys.config.FitSpec`,
        :class:`~invphys.config.MCMCSpec`, :class:`~invphys.config.OutputSettings`.
    warnings
        Everything the loader accepted but the user should know (clipped values, gaps,
        parameters the data cannot determine, ...).
    videos
        Video sensors (``[[sensors]]`` with ``video = "..."``), fitted per pixel by
        :func:`invphys.fit.fit_pixels`; not part of :func:`build_problem`'s problem.
    colour_videos
        Colour image stacks (``[[sensors]] kind = "rgb"`` with ``video``), fitted per pixel
        and per region by :func:`invphys.build.fit_run_colour`; not part of the problem.
    rgb_sensors
        Visible cameras (``[[sensors]] kind = "rgb"``): each adds three channel observations
        ``<name>_r``/``_g``/``_b`` to :attr:`observations` and to the problem.
    variants
        The ``[variants]`` table (:class:`~invphys.config.VariantsSpec`): model structures
        :func:`invphys.workflow.fit_run` refits for the ``structural`` verdict; ``None``
        without one.
    """

    # path, settings, run_sha256, inputs, site (_RunSource); time ... sensors (_OnGrid); then:
    model: ModelOptions
    fit: FitSpec
    mcmc: MCMCSpec
    output: OutputSettings
    logs: Mapping[str, LogSpec]
    warnings: tuple[str, ...]
    videos: tuple[VideoSensor, ...] = ()
    rgb_sensors: tuple[RGBSensor, ...] = ()
    colour_videos: tuple[ColourVideoSensor, ...] = ()
    variants: VariantsSpec | None = None

    @property
    def n_steps(self) -> int:
        """Number of model steps."""
        return len(self.time)

    @property
    def longest_segment(self) -> tuple[int, int]:
        """``(start, stop)`` of the longest segment: the one the forward model runs over."""
        return max(self.segments, key=lambda seg: seg[1] - seg[0])

    def params_by_name(self) -> dict[str, Param]:
        """Every surface parameter, named bare (``albedo``) for a single surface and
        ``surface.parameter`` when there are several (the names in ``result.json``)."""
        single = len(self.surfaces) == 1
        return {
            n if single else f"{s.name}.{n}": p for s in self.surfaces for n, p in s.params.items()
        }

    @property
    def params(self) -> dict[str, Param]:
        """:meth:`params_by_name` and the sensors' parameters (``sigma_<sensor>`` etc.)."""
        out = self.params_by_name()
        for sen in self.sensors:
            out.update(sen.params)
        return out

    def bridged_drivers(self) -> dict[str, np.ndarray]:
        """The drivers with short gaps *inside* segments linearly bridged, for the forward model.

        Steps outside every segment stay NaN. The bridged steps are already excluded from every
        observation's mask and are counted in ``gaps["bridged_steps"]``, so no data point is
        compared with a prediction at a filled step.
        """
        out = {}
        for q, v in self.drivers.items():
            w = np.array(v, copy=True)
            for a, b in self.segments:
                seg = w[a:b]
                bad = ~np.isfinite(seg)
                if bad.any() and (~bad).sum() >= 1:
                    x = np.arange(b - a)
                    seg[bad] = np.interp(x[bad], x[~bad], seg[~bad])
            out[q] = w
        return out

    @property
    def problem(self):
        """The ready :class:`invphys.fit.Problem`: :func:`invphys.build.build_problem` of this
        run (built anew on each access; call ``build_problem(run)`` once and keep it)."""
        return _PROBLEM_BUILDER["build"](self)


def _default_builder(run: Run):
    from ._problem import build_problem

    return build_problem(run)


_PROBLEM_BUILDER: dict[str, Any] = {"build": _default_builder}


def register_problem_builder(fn) -> None:
    """Deprecated: replace the builder behind :attr:`Run.problem` with ``fn(run) -> Problem``.

    Call your builder on the run instead; this hook goes in the next release.
    """
    _warnings.warn(
        "register_problem_builder is deprecated: call your builder with the Run instead",
        DeprecationWarning,
        stacklevel=2,
    )
    _PROBLEM_BUILDER["build"] = fn


def load_run(path: str | Path) -> Run:
    """Read, validate and align everything a run file describes.

    Three stages: :func:`invphys.config.read_spec` parses and checks the run file (no other
    file is read), :func:`invphys.build.load_data` reads and aligns the logs it names, and the
    two are joined into an immutable :class:`Run`.

    Parameters
    ----------
    path
        The TOML run file (``docs/run-files.md``). Log paths in it are relative to its folder.

    Returns
    -------
    Run
        Immutable: settings, hashes, site, model grid, drivers and observations in SI units
        with masks and segments, surfaces and sensors with their parameter specifications,
        fit/MCMC/output settings and the warnings.

    Raises
    ------
    InputError
        (a :class:`ValueError`) for anything wrong in the run file or the logs, naming the file,
        the key path or line, what was expected and what was found. Its subclasses
        :class:`~invphys.io.MissingFileError` (also a :class:`FileNotFoundError`),
        :class:`~invphys.io.RunFileError`, :class:`~invphys.io.LogError`,
        :class:`~invphys.io.ColumnError`, :class:`~invphys.io.TimeError`,
        :class:`~invphys.io.UnitError` and :class:`~invphys.io.PhysicalRangeError` say which
        kind of problem it is.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (folder / "run.toml").write_text('''
    ... [site]
    ... latitude = 37.70
    ... longitude = -105.92
    ... elevation = 2317.0
    ... [logs.surfrad]
    ... format = "surfrad"          # no path: the embedded Alamosa day
    ... [model]
    ... conduction = "semi_infinite"
    ... time_step = "2min"
    ... [[surfaces]]
    ... material = "dry_soil"
    ... [surfaces.parameters.albedo]
    ... [[sensors]]
    ... name = "uw_ir"
    ... kind = "longwave_up"
    ... log = "surfrad"
    ... column = "uw_ir"
    ... ''')
    >>> run = load_run(folder / "run.toml")
    >>> run.n_steps, run.alignment["surfrad"]["method"], run.surfaces[0].params["albedo"].fixed
    (720, 'average', False)
    """
    spec = read_spec(path)
    data = load_data(spec)
    return _join(spec, data)


def _frozen(mapping: Mapping[str, Any]) -> Mapping[str, Any]:
    """:func:`_freeze` of a mapping: a read-only mapping (``_freeze`` is unannotated, so its
    inferred return is the union over every input it takes)."""
    return cast(Mapping[str, Any], _freeze(mapping))


def _join(spec, data: RunData) -> Run:
    """The :class:`Run` of a checked spec and its data."""
    settings = json.loads(json.dumps(spec.settings))  # plain JSON types only
    # the drivers against the site's physics: a wrong unit the ranges let through
    plausible = check_plausibility(data.time, spec.site, data.drivers, spec.logs)
    return Run(
        path=spec.path,
        settings=_frozen(settings),
        run_sha256=settings_sha256(settings),
        inputs=data.inputs,
        site=spec.site,
        time=data.time,
        drivers=data.drivers,
        driver_mask=data.driver_mask,
        observations=data.observations,
        segments=data.segments,
        gaps=_frozen(data.gaps),
        alignment=_frozen(data.alignment),
        surfaces=data.surfaces,
        sensors=data.sensors,
        model=spec.model,
        fit=spec.fit,
        mcmc=spec.mcmc,
        output=spec.output,
        logs=MappingProxyType(dict(spec.logs)),
        warnings=type(data.warnings)([*data.warnings, *plausible]),
        videos=spec.videos,
        rgb_sensors=spec.rgb_sensors,
        colour_videos=spec.colour_videos,
        variants=spec.variants,
    )
