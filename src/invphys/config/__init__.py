"""The run-file schema and its reader: parse and check a run file, read nothing else.

Every key is declared once, in :mod:`invphys.config._schema` (type, default, unit, choices,
documentation); :func:`read_spec` fills those declarations from a TOML file and resolves them
into SI units. ``docs/run-files.md``'s key tables are generated from the same declarations
(``python -m invphys.config docs/run-files.md``).
"""

from ._convert import Key as Key
from ._convert import settings_sha256 as settings_sha256
from ._objects import RGB_CHANNELS as RGB_CHANNELS
from ._objects import Calibration as Calibration
from ._objects import ColourVideoSensor as ColourVideoSensor
from ._objects import LogSpec as LogSpec
from ._objects import ModelOptions as ModelOptions
from ._objects import RGBSensor as RGBSensor
from ._objects import Sensor as Sensor
from ._objects import Site as Site
from ._objects import Surface as Surface
from ._objects import VideoSensor as VideoSensor
from ._parameters import PARAMETERS as PARAMETERS
from ._read import OutputSettings as OutputSettings
from ._read import RunSpec as RunSpec
from ._read import read_spec as read_spec
from ._schema import DRIVER_QUANTITIES as DRIVER_QUANTITIES
from ._schema import SENSOR_KINDS as SENSOR_KINDS
from ._schema import CalibrationSpec as CalibrationSpec
from ._schema import ColourVideoSensorSpec as ColourVideoSensorSpec
from ._schema import FitSettings as FitSettings
from ._schema import FitSpec as FitSpec
from ._schema import LogFileSpec as LogFileSpec
from ._schema import MCMCSettings as MCMCSettings
from ._schema import MCMCSpec as MCMCSpec
from ._schema import ModelSpec as ModelSpec
from ._schema import NoiseSpec as NoiseSpec
from ._schema import OutputSpec as OutputSpec
from ._schema import ParamSpec as ParamSpec
from ._schema import RGBSensorSpec as RGBSensorSpec
from ._schema import SensorSpec as SensorSpec
from ._schema import SiteSpec as SiteSpec
from ._schema import SurfaceSpec as SurfaceSpec
from ._schema import VariantsSpec as VariantsSpec
from ._schema import VideoSensorSpec as VideoSensorSpec

__all__ = [
    "DRIVER_QUANTITIES",
    "PARAMETERS",
    "RGB_CHANNELS",
    "SENSOR_KINDS",
    "Calibration",
    "CalibrationSpec",
    "FitSettings",
    "FitSpec",
    "Key",
    "LogFileSpec",
    "LogSpec",
    "MCMCSettings",
    "MCMCSpec",
    "ModelOptions",
    "ModelSpec",
    "NoiseSpec",
    "OutputSettings",
    "OutputSpec",
    "VariantsSpec",
    "ParamSpec",
    "RGBSensor",
    "RGBSensorSpec",
    "RunSpec",
    "Sensor",
    "SensorSpec",
    "Site",
    "SiteSpec",
    "Surface",
    "SurfaceSpec",
    "ColourVideoSensor",
    "ColourVideoSensorSpec",
    "VideoSensor",
    "VideoSensorSpec",
    "read_spec",
    "settings_sha256",
]
