"""Layer 3, inference: parameters, least squares, sampling, uncertainty."""

from ._arviz import ensemble_rhat as ensemble_rhat
from ._arviz import to_inference_data as to_inference_data
from ._batch import BatchResult as BatchResult
from ._batch import BatchStatus as BatchStatus
from ._batch import least_squares_batch as least_squares_batch
from ._chain import ChainFileError as ChainFileError
from ._chain import ChainStore as ChainStore
from ._chain import Checkpoint as Checkpoint
from ._chain import MemoryChain as MemoryChain
from ._colour import ColourMaps as ColourMaps
from ._colour import RegionFit as RegionFit
from ._colour import fit_colour_pixels as fit_colour_pixels
from ._colour import fit_colour_regions as fit_colour_regions
from ._diagnostics import Diagnostics as Diagnostics
from ._diagnostics import diagnose as diagnose
from ._fusion import FusionReport as FusionReport
from ._fusion import sensor_contributions as sensor_contributions
from ._identifiability import Identifiability as Identifiability
from ._identifiability import WeakDirection as WeakDirection
from ._least_squares import least_squares as least_squares
from ._noise import ar1_log_likelihood as ar1_log_likelihood
from ._noise import estimate_ar1 as estimate_ar1
from ._noise import white_log_likelihood as white_log_likelihood
from ._nuts import sample_nuts as sample_nuts
from ._params import LogNormal as LogNormal
from ._params import Normal as Normal
from ._params import Param as Param
from ._params import ParamSpace as ParamSpace
from ._params import Prior as Prior
from ._params import TruncatedNormal as TruncatedNormal
from ._params import Uniform as Uniform
from ._pixels import PixelMaps as PixelMaps
from ._pixels import PixelStatus as PixelStatus
from ._pixels import fit_pixels as fit_pixels
from ._predictive import laplace_interval as laplace_interval
from ._predictive import posterior_predictive as posterior_predictive
from ._problem import Observation as Observation
from ._problem import Problem as Problem
from ._problem import ProblemFit as ProblemFit
from ._problem import fit_problem as fit_problem
from ._profile import ProfileLikelihood as ProfileLikelihood
from ._profile import profile_likelihood as profile_likelihood
from ._results import LeastSquaresResult as LeastSquaresResult
from ._sample import EnsembleDEMove as EnsembleDEMove
from ._sample import EnsembleStretchMove as EnsembleStretchMove
from ._sample import SampleResult as SampleResult
from ._sample import sample as sample
from ._statespace import StateSpaceFit as StateSpaceFit
from ._statespace import StateSpaceProblem as StateSpaceProblem
from ._statespace import fit_state_space as fit_state_space
from ._statespace import innovation_diagnostics as innovation_diagnostics
from ._statespace import state_space_series as state_space_series
from ._status import FitStatus as FitStatus

__all__ = [
    "BatchResult",
    "BatchStatus",
    "ChainFileError",
    "ColourMaps",
    "RegionFit",
    "fit_colour_pixels",
    "fit_colour_regions",
    "ChainStore",
    "Checkpoint",
    "MemoryChain",
    "Diagnostics",
    "EnsembleDEMove",
    "EnsembleStretchMove",
    "FitStatus",
    "FusionReport",
    "Identifiability",
    "LeastSquaresResult",
    "LogNormal",
    "Normal",
    "Observation",
    "Param",
    "ParamSpace",
    "PixelMaps",
    "PixelStatus",
    "Prior",
    "Problem",
    "ProblemFit",
    "ProfileLikelihood",
    "SampleResult",
    "StateSpaceFit",
    "StateSpaceProblem",
    "TruncatedNormal",
    "Uniform",
    "WeakDirection",
    "ar1_log_likelihood",
    "diagnose",
    "ensemble_rhat",
    "estimate_ar1",
    "fit_state_space",
    "innovation_diagnostics",
    "state_space_series",
    "fit_pixels",
    "fit_problem",
    "laplace_interval",
    "least_squares",
    "least_squares_batch",
    "posterior_predictive",
    "profile_likelihood",
    "sample",
    "sample_nuts",
    "sensor_contributions",
    "to_inference_data",
    "white_log_likelihood",
]


def __getattr__(name: str):
    if name == "write_maps":  # moved to invphys.io (fit writes no files); alias for one release
        import warnings

        from ..io._maps import write_maps

        warnings.warn(
            "invphys.fit.write_maps moved to invphys.io.write_maps; the old name goes in the "
            "next release",
            DeprecationWarning,
            stacklevel=2,
        )
        return write_maps
    raise AttributeError(f"module 'invphys.fit' has no attribute {name!r}")
