"""The build stage: read the logs a checked run file names and assemble the problem.

:func:`load_run` = :func:`invphys.config.read_spec` (the run file) → :func:`load_data` (the
logs, aligned onto the model grid) → :class:`Run`; :func:`build_problem` turns a run into the
:class:`invphys.fit.Problem` the fit and the sampler use.
"""

from ._colour import colour_run_inputs as colour_run_inputs
from ._colour import fit_run_colour as fit_run_colour
from ._colour import run_body_colour as run_body_colour
from ._data import InputFile as InputFile
from ._data import Observation as Observation
from ._data import RunData as RunData
from ._data import load_data as load_data
from ._pixels import fit_run_pixels as fit_run_pixels
from ._pixels import run_pixel_inputs as run_pixel_inputs
from ._problem import build_problem as build_problem
from ._problem import build_state_space_problem as build_state_space_problem
from ._problem import thermal_model as thermal_model
from ._run import Run as Run
from ._run import load_run as load_run
from ._run import register_problem_builder as register_problem_builder

__all__ = [
    "InputFile",
    "Observation",
    "Run",
    "RunData",
    "build_problem",
    "build_state_space_problem",
    "colour_run_inputs",
    "fit_run_colour",
    "fit_run_pixels",
    "load_data",
    "load_run",
    "register_problem_builder",
    "run_body_colour",
    "run_pixel_inputs",
    "thermal_model",
]
