"""The surface parameters a run file can set: unit kind, physical range, default bounds.

The key table of ``docs/run-files.md``'s *Surface parameters* section is generated from
:data:`PARAMETERS`.
"""

from __future__ import annotations

import dataclasses
import math

__all__ = ["CONDUCTION_PARAMS", "PARAMETERS", "RGB_PARAMS", "ParamInfo"]


@dataclasses.dataclass(frozen=True)
class ParamInfo:
    """What a run file may say about one surface parameter."""

    kind: str  # unit kind (SI_UNITS key)
    hard: tuple[float, float]  # physical range (inclusive)
    default_bounds: tuple[float, float]
    description: str
    #: When a surface has it (the model choices that add it).
    used_with: str = "always"


#: Surface parameters invphys knows: unit kind, physical range and default bounds (SI).
PARAMETERS: dict[str, ParamInfo] = {
    "albedo": ParamInfo("fraction", (0.0, 1.0), (0.0, 1.0), "shortwave albedo"),
    "emissivity": ParamInfo("fraction", (0.0, 1.0), (0.0, 1.0), "broadband thermal emissivity"),
    "convection_scale": ParamInfo(
        "fraction",
        (0.0, math.inf),
        (0.05, 20.0),
        "factor on the convection coefficient h",
        used_with='always (free when `convection_scale = "fit"`)',
    ),
    "r_value": ParamInfo(
        "r_value",
        (0.0, math.inf),
        (1e-3, 50.0),
        "thermal resistance R = L/k",
        used_with="`r_value`, `interior_node`",
    ),
    "heat_capacity": ParamInfo(
        "areal_heat_capacity",
        (0.0, math.inf),
        (1e2, 1e7),
        "interior-node heat capacity C",
        used_with="`interior_node`",
    ),
    "thermal_inertia": ParamInfo(
        "thermal_inertia",
        (0.0, math.inf),
        (10.0, 1e5),
        "thermal inertia I = sqrt(k rho c) (of the deep layer with `soil_column`)",
        used_with="`semi_infinite`, `soil_column`",
    ),
    "thermal_inertia_top": ParamInfo(
        "thermal_inertia",
        (0.0, math.inf),
        (10.0, 1e5),
        "thermal inertia of the soil column's top layer",
        used_with="`soil_column` (default: the material's)",
    ),
    "top_layer_thickness": ParamInfo(
        "length",
        (0.0, math.inf),
        (1e-3, 0.5),
        "thickness of the soil column's top layer",
        used_with="`soil_column` (default 0.02 m, fixed)",
    ),
    "deep_temperature": ParamInfo(
        "temperature",
        (150.0, 400.0),
        (200.0, 350.0),
        "temperature held at the soil column's bottom (≥ 5 damping depths)",
        used_with="`soil_column` (default: the mean air temperature of the first 3 h)",
    ),
    "volumetric_heat_capacity_top": ParamInfo(
        "volumetric_heat_capacity",
        (0.0, math.inf),
        (1e5, 5e6),
        "volumetric heat capacity rho c of the top layer",
        used_with="`soil_column` (default: the material's rho c, fixed)",
    ),
    "volumetric_heat_capacity": ParamInfo(
        "volumetric_heat_capacity",
        (0.0, math.inf),
        (1e5, 5e6),
        "volumetric heat capacity rho c of the deep layer",
        used_with="`soil_column` (default: the material's rho c, fixed)",
    ),
    "thermal_conductivity": ParamInfo(
        "thermal_conductivity",
        (0.0, math.inf),
        (1e-3, 500.0),
        "thermal conductivity k",
        used_with="`slab`",
    ),
    "density": ParamInfo(
        "density", (0.0, math.inf), (1.0, 2.5e4), "density rho", used_with="`slab`"
    ),
    "specific_heat": ParamInfo(
        "specific_heat", (0.0, math.inf), (100.0, 1e4), "specific heat c", used_with="`slab`"
    ),
    "interior_temperature_initial": ParamInfo(
        "temperature",
        (150.0, 400.0),
        (200.0, 350.0),
        "interior (node) temperature at the start",
        used_with="`interior_node`, `semi_infinite`, `slab` (default: the mean air temperature of the first 3 h)",
    ),
    "interior_temperature": ParamInfo(
        "temperature",
        (150.0, 400.0),
        (200.0, 350.0),
        "constant far-side temperature (r_value)",
        used_with='`r_value` with `far_side = "fit"`',
    ),
    "far_side_r_value": ParamInfo(
        "r_value",
        (0.0, math.inf),
        (1e-3, 50.0),
        "resistance from the node to the far side",
        used_with="`interior_node` with a far side",
    ),
    "far_side_temperature": ParamInfo(
        "temperature",
        (150.0, 400.0),
        (200.0, 350.0),
        "constant far-side temperature (node)",
        used_with='`interior_node` with `far_side = "fit"`',
    ),
    "bottom_temperature": ParamInfo(
        "temperature",
        (150.0, 400.0),
        (200.0, 350.0),
        "constant temperature below the slab",
        used_with='`slab`, bottom `fixed`/`film`, `far_side = "fit"`',
    ),
    "interior_film_coefficient": ParamInfo(
        "heat_transfer_coefficient",
        (0.0, math.inf),
        (0.1, 100.0),
        "film coefficient below the slab",
        used_with="`slab`, bottom `film` (default 1/0.13)",
    ),
    "roughness_length": ParamInfo(
        "length",
        (0.0, 10.0),
        (1e-5, 2.0),
        "roughness length for momentum z0m",
        used_with="`monin_obukhov` (default: the material's, else 0.01 m)",
    ),
    "kb_inverse": ParamInfo(
        "fraction",
        (-5.0, 30.0),
        (-2.0, 20.0),
        "kB^-1 = ln(z0m/z0h), the heat roughness length's offset",
        used_with="`monin_obukhov` (default: the material's, else ln 10 = 2.30)",
    ),
    "moisture_availability": ParamInfo(
        "fraction",
        (0.0, 1.0),
        (0.0, 1.0),
        "latent-heat moisture availability beta",
        used_with="`latent_heat = true` (default 0.2)",
    ),
    "surface_heat_capacity": ParamInfo(
        "areal_heat_capacity",
        (0.0, math.inf),
        (1.0, 1e6),
        "surface-layer heat capacity C_s",
        used_with="`surface_heat_capacity = true` (default 10⁴)",
    ),
    "process_noise_surface": ParamInfo(
        "process_noise",
        (0.0, math.inf),
        (1e-7, 1.0),
        "process-noise intensity of the surface temperature",
        used_with="`process_noise = true` with `surface_heat_capacity = true` (default: free, "
        "log-normal prior, median 3e-3)",
    ),
    "process_noise_interior": ParamInfo(
        "process_noise",
        (0.0, math.inf),
        (1e-7, 1.0),
        "process-noise intensity of the interior node",
        used_with="`process_noise = true` with `interior_node` or `semi_infinite` (default: "
        "free, log-normal prior, median 3e-3)",
    ),
    "process_noise_top_cell": ParamInfo(
        "process_noise",
        (0.0, math.inf),
        (1e-7, 1.0),
        "process-noise intensity of the top cell",
        used_with="`process_noise = true` with `slab` or `soil_column` (default: free, "
        "log-normal prior, median 3e-3)",
    ),
    "process_noise_deep_cells": ParamInfo(
        "process_noise",
        (0.0, math.inf),
        (1e-7, 1.0),
        "process-noise intensity shared by the cells below the top one",
        used_with="`process_noise = true` with `slab` or `soil_column` (default: free, "
        "log-normal prior, median 3e-3)",
    ),
}

#: The parameters each conduction model adds.
CONDUCTION_PARAMS = {
    "r_value": ("r_value",),
    "interior_node": ("r_value", "heat_capacity", "interior_temperature_initial"),
    "semi_infinite": ("thermal_inertia", "interior_temperature_initial"),
    "soil_column": (
        "thermal_inertia_top",
        "thermal_inertia",
        "top_layer_thickness",
        "deep_temperature",
        "volumetric_heat_capacity_top",
        "volumetric_heat_capacity",
    ),
    "slab": (
        "thermal_conductivity",
        "density",
        "specific_heat",
        "interior_temperature_initial",
    ),
}


#: Default specifications of the visible parameters a surface seen by an ``rgb`` sensor gets
#: (the thermal ``albedo`` is then the spectral link of them, docs/physics.md §7).
RGB_PARAMS = {
    "reflectance_r": (0.3, 0.005, 0.995),
    "reflectance_g": (0.3, 0.005, 0.995),
    "reflectance_b": (0.3, 0.005, 0.995),
    "nir_reflectance": (0.3, 0.005, 0.995),
    "specular_reflectance": (0.05, 1e-4, 0.5),
    "roughness": (0.15, 0.02, 0.5),
}
