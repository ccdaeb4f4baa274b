"""File formats: log and station readers, videos, unit conversion, atomic writes.

Every problem in a log or run file raises an :class:`InputError` (a ``ValueError``) whose
message names the file, the line or column, what was expected and what was found.
"""

from ..internal._errors import ColumnError as ColumnError
from ..internal._errors import InputError as InputError
from ..internal._errors import LogError as LogError
from ..internal._errors import MissingFileError as MissingFileError
from ..internal._errors import PhysicalRangeError as PhysicalRangeError
from ..internal._errors import RunFileError as RunFileError
from ..internal._errors import TimeError as TimeError
from ..internal._errors import UnitError as UnitError
from ..internal._units import QUANTITIES as QUANTITIES
from ..internal._units import SI_UNITS as SI_UNITS
from ..internal._units import UNITS as UNITS
from ..internal._units import Unit as Unit
from ..internal._units import check_range as check_range
from ..internal._units import convert as convert
from ..internal._units import get_unit as get_unit
from ..internal._units import known_units as known_units
from ._atomic import atomic_write_bytes as atomic_write_bytes
from ._atomic import atomic_write_text as atomic_write_text
from ._bsrn import BSRN_COLUMNS as BSRN_COLUMNS
from ._bsrn import read_bsrn as read_bsrn
from ._chain import ChainFile as ChainFile
from ._colour import ColourStack as ColourStack
from ._colour import read_colour_stack as read_colour_stack
from ._flux import FLUX_VARIABLES as FLUX_VARIABLES
from ._flux import read_flux_log as read_flux_log
from ._logs import ColumnRequest as ColumnRequest
from ._logs import LogTable as LogTable
from ._logs import align as align
from ._logs import file_sha256 as file_sha256
from ._logs import find_segments as find_segments
from ._logs import model_grid as model_grid
from ._logs import parse_timezone as parse_timezone
from ._logs import read_log as read_log
from ._maps import write_maps as write_maps
from ._surfrad import SURFRAD_COLUMNS as SURFRAD_COLUMNS
from ._surfrad import read_surfrad as read_surfrad
from ._surfrad import surfrad_site as surfrad_site
from ._video import Video as Video
from ._video import check_video_time as check_video_time
from ._video import read_video as read_video

__all__ = [
    "BSRN_COLUMNS",
    "ChainFile",
    "ColumnError",
    "ColumnRequest",
    "FLUX_VARIABLES",
    "InputError",
    "LogError",
    "LogTable",
    "MissingFileError",
    "PhysicalRangeError",
    "QUANTITIES",
    "RunFileError",
    "SI_UNITS",
    "SURFRAD_COLUMNS",
    "TimeError",
    "UNITS",
    "Unit",
    "UnitError",
    "Video",
    "align",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_video_time",
    "ColourStack",
    "read_colour_stack",
    "check_range",
    "convert",
    "file_sha256",
    "find_segments",
    "get_unit",
    "known_units",
    "model_grid",
    "parse_timezone",
    "read_bsrn",
    "read_flux_log",
    "read_log",
    "read_surfrad",
    "read_video",
    "surfrad_site",
    "write_maps",
]

#: Names that moved to :mod:`invphys.config` and :mod:`invphys.build` (aliases for one release).
_MOVED = {
    "Calibration": "config",
    "FitSettings": "config",
    "LogSpec": "config",
    "MCMCSettings": "config",
    "ModelOptions": "config",
    "OutputSettings": "config",
    "Sensor": "config",
    "Site": "config",
    "Surface": "config",
    "settings_sha256": "config",
    "InputFile": "build",
    "Observation": "build",
    "Run": "build",
    "build_problem": "build",
    "load_run": "build",
    "register_problem_builder": "build",
}


def __getattr__(name: str):
    if name not in _MOVED:
        raise AttributeError(f"module 'invphys.io' has no attribute {name!r}")
    import importlib
    import warnings

    where = _MOVED[name]
    warnings.warn(
        f"invphys.io.{name} moved to invphys.{where}.{name}"
        + (" (also invphys.load_run)" if name == "load_run" else "")
        + "; the old name goes in the next release",
        DeprecationWarning,
        stacklevel=2,
    )
    return getattr(importlib.import_module(f"invphys.{where}"), name)
