"""Layer 1, physics: pure JAX functions, one published equation each, SI units.

Submodules: :mod:`~invphys.models.radiation`, :mod:`~invphys.models.solar`,
:mod:`~invphys.models.convection`, :mod:`~invphys.models.conduction`,
:mod:`~invphys.models.thermal`, :mod:`~invphys.models.materials`,
:mod:`~invphys.models.reflectance`, :mod:`~invphys.models.colour`,
:mod:`~invphys.models.atmosphere`.
"""

import importlib as _importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # imported lazily at run time (__getattr__); named here for type checkers
    from . import (
        atmosphere,
        colour,
        conduction,
        convection,
        materials,
        radiation,
        reflectance,
        solar,
        thermal,
    )

__all__ = [
    "atmosphere",
    "radiation",
    "solar",
    "convection",
    "conduction",
    "thermal",
    "materials",
    "reflectance",
    "colour",
]
_SUBMODULES = frozenset(__all__)  # imported on first access


def __getattr__(name):
    if name in _SUBMODULES:
        return _importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
