"""Layer 2, scenes: surfaces and sensors composed into one forward model."""

from . import _scene
from ._camera import pinhole_to_viewer as pinhole_to_viewer
from ._scene import *  # noqa: F403  (the names of ``_scene.__all__``, listed once there)
from ._spectral import DEFAULT_CAMERA as DEFAULT_CAMERA
from ._spectral import broadband_albedo as broadband_albedo
from ._spectral import solar_band_weights as solar_band_weights
from ._statespace import PROCESS_NOISE_NAMES as PROCESS_NOISE_NAMES
from ._statespace import ThermalStateSpace as ThermalStateSpace
from ._statespace import process_noise_names as process_noise_names
from ._statespace import state_space as state_space

__all__ = [
    "DEFAULT_CAMERA",
    "PROCESS_NOISE_NAMES",
    "ThermalStateSpace",
    "broadband_albedo",
    "pinhole_to_viewer",
    "process_noise_names",
    "solar_band_weights",
    "state_space",
]
__all__ += _scene.__all__
