r"""Material presets with sources: thermal and radiative properties of common surfaces.

Each preset is a frozen :class:`Material` with the thermal conductivity k, density ρ,
specific heat c_p, broadband thermal emissivity ε, a shortwave albedo range and where
each value comes from. Presets are starting values and prior centres for fits, not
measurements of a particular site: real soils vary with moisture by a factor of several
in k, and albedo with colour, age and wetness.

Presets: ``grass`` and ``concrete`` (the paper's experiment: grass k = 1.2 W m⁻¹ K⁻¹,
ε = 0.97; concrete k = 0.8, ε = 0.92 — docs/physics.md §11.2), ``asphalt``, ``brick``,
``dry_soil``, ``wet_soil``, ``snow``, and the vegetation seen by flux towers: ``crop``
(agricultural crops), ``grassland`` (natural grassland, drier than watered turf) and
``forest_canopy``.

A vegetated surface's albedo and emissivity are the canopy's; its k, ρ and c_p are those of
the soil (or forest floor) beneath, which stores the heat that the ``semi_infinite`` model's
thermal inertia describes. The canopy's own heat storage (biomass, air) is not in these
numbers: for tall canopies add ``surface_heat_capacity = true`` and fit the thermal inertia.
The soil and vegetation presets carry a roughness length for momentum z_0m and kB⁻¹ =
ln(z_0m/z_0h) for ``convection = "monin_obukhov"`` (docs/physics.md §4.8); the plate
correlations' ``characteristic_length`` and ``convection_scale`` stand for them otherwise.

Sources (abbreviated in each preset's ``source``):

- [Oke] T. R. Oke, *Boundary Layer Climates*, 2nd ed. London, U.K.: Methuen/Routledge,
  1987, doi:10.4324/9780203407219 — Table 1.1 (radiative properties of natural
  materials), Table 4.1 (thermal properties of natural materials) and the urban-materials
  table of its urban chapter.
- [Incropera] F. P. Incropera, D. P. DeWitt, T. L. Bergman and A. S. Lavine,
  *Fundamentals of Heat and Mass Transfer*, 6th ed. Hoboken, NJ, USA: Wiley, 2007,
  Table A.3 (structural building materials).
- [paper] the reproduced paper's experiment (docs/physics.md §11.2).
- [Monteith] J. L. Monteith, "The reflection of short-wave radiation by vegetation",
  *Q. J. R. Meteorol. Soc.* 85, 386–392, 1959, doi:10.1002/qj.49708536607 — crop albedos
  (maximum reflection coefficients of grass, lucerne, potatoes, sugar beet and wheat 0.25–0.27,
  lower in early growth).
- [Wieringa] J. Wieringa, "Representative roughness parameters for homogeneous terrain",
  *Boundary-Layer Meteorol.* 63, 323–363, 1993, doi:10.1007/BF00705357 — z_0m of bare
  soil (0.001–0.005 m), short grass (0.008–0.03 m), crops (0.04–0.2 m), forests (0.8–1.6 m).
- [Garratt] J. R. Garratt and B. B. Hicks, "Momentum, heat and water vapour transfer to and
  from natural and artificial surfaces", *Q. J. R. Meteorol. Soc.* 99, 680–687, 1973,
  doi:10.1002/qj.49709942209 — kB⁻¹ ≈ 2 over vegetation; larger (≈ 5–10) over bluff-rough
  bare surfaces (Brutsaert 1982, *Evaporation into the Atmosphere*, §5.3).
- [Sutherland] R. A. Sutherland, "Broadband and spectral emissivities (2–18 µm) of some
  natural soils and vegetation", *J. Atmos. Oceanic Technol.* 3, 199–202, 1986 — grass
  broadband emissivity 0.97–0.99.

Where a value is assumed rather than tabulated, the preset's ``notes`` say so.
"""

from __future__ import annotations

import dataclasses
import math
from types import MappingProxyType

from invphys.constants import DIURNAL_PERIOD

__all__ = ["Material", "MATERIALS", "get_material", "material_names"]


@dataclasses.dataclass(frozen=True)
class Material:
    """Thermal and radiative properties of a surface material (SI units).

    Attributes
    ----------
    name
        Preset name.
    thermal_conductivity
        k. [W m⁻¹ K⁻¹]
    density
        ρ. [kg m⁻³]
    specific_heat
        c_p. [J kg⁻¹ K⁻¹]
    emissivity
        Broadband thermal emissivity ε. [1]
    albedo_range
        (low, high) shortwave albedo. [1]
    source
        Where the values come from.
    notes
        Assumptions and caveats.
    roughness_length
        z_0m for Monin–Obukhov convection, or ``None``. [m]
    kb_inverse
        kB⁻¹ = ln(z_0m/z_0h), or ``None``. [1]
    """

    name: str
    thermal_conductivity: float
    density: float
    specific_heat: float
    emissivity: float
    albedo_range: tuple[float, float]
    source: str
    notes: str = ""
    #: Roughness length for momentum z_0m [m] (``None``: not tabulated).
    roughness_length: float | None = None
    #: kB⁻¹ = ln(z_0m/z_0h) [1] (``None``: not tabulated).
    kb_inverse: float | None = None

    def __post_init__(self):
        for field in ("thermal_conductivity", "density", "specific_heat"):
            value = getattr(self, field)
            if not value > 0:
                raise ValueError(f"{field} must be positive; got {value!r}")
        if not 0.0 <= self.emissivity <= 1.0:
            raise ValueError(f"emissivity must lie in [0, 1]; got {self.emissivity!r}")
        lo, hi = self.albedo_range
        if not 0.0 <= lo <= hi <= 1.0:
            raise ValueError(
                f"albedo_range must be 0 <= low <= high <= 1; got {self.albedo_range!r}"
            )

    @property
    def albedo(self) -> float:
        """Middle of the albedo range. [1]"""
        return 0.5 * (self.albedo_range[0] + self.albedo_range[1])

    @property
    def volumetric_heat_capacity(self) -> float:
        """ρ c_p. [J m⁻³ K⁻¹]"""
        return self.density * self.specific_heat

    @property
    def thermal_diffusivity(self) -> float:
        """κ = k/(ρ c_p) (eq. 19). [m² s⁻¹]"""
        return self.thermal_conductivity / self.volumetric_heat_capacity

    @property
    def thermal_inertia(self) -> float:
        """I = √(k ρ c_p). [J m⁻² K⁻¹ s⁻½]"""
        return math.sqrt(self.thermal_conductivity * self.volumetric_heat_capacity)

    def thermal_depth(self, period: float = DIURNAL_PERIOD) -> float:
        """Skin depth √(2κ/ω), ω = 2π/period (eq. 21). [m]"""
        return math.sqrt(2.0 * self.thermal_diffusivity * period / (2.0 * math.pi))

    def r_value(self, thickness: float) -> float:
        """R = L/k of a layer of this material (eq. 18), ``thickness`` in m. [m² K W⁻¹]"""
        if not thickness > 0:
            raise ValueError(f"thickness must be positive [m]; got {thickness!r}")
        return thickness / self.thermal_conductivity

    def params(self) -> dict[str, float]:
        """Starting values for :class:`invphys.models.thermal.ThermalModel` params.

        Returns ``albedo`` (mid-range), ``emissivity``, ``thermal_conductivity``,
        ``density``, ``specific_heat`` and ``thermal_inertia``, and ``roughness_length``
        and ``kb_inverse`` where the preset has them.
        """
        out = {
            "albedo": self.albedo,
            "emissivity": self.emissivity,
            "thermal_conductivity": self.thermal_conductivity,
            "density": self.density,
            "specific_heat": self.specific_heat,
            "thermal_inertia": self.thermal_inertia,
        }
        for k in ("roughness_length", "kb_inverse"):
            if getattr(self, k) is not None:
                out[k] = getattr(self, k)
        return out


_PRESETS = (
    Material(
        name="grass",
        thermal_conductivity=1.2,
        density=1800.0,
        specific_heat=1200.0,
        emissivity=0.97,
        albedo_range=(0.16, 0.26),
        source=(
            "k and ε: the paper (docs/physics.md §11.2); albedo: Oke 1987 Table 1.1 "
            "(grass, long 1.0 m to short 0.02 m)"
        ),
        notes=(
            "ρ and c_p assumed: moist soil under turf, between Oke's Table 4.1 dry and "
            "saturated soils (ρ 1600-2000 kg m⁻³, c 800-1550 J kg⁻¹ K⁻¹). The paper's k is "
            "high for turf; it describes the soil beneath."
        ),
        roughness_length=0.01,
        kb_inverse=2.0,  # Wieringa 1993 (short grass 0.008-0.03 m); Garratt & Hicks 1973 (kB⁻¹ ≈ 2)
    ),
    Material(
        name="concrete",
        thermal_conductivity=0.8,
        density=2300.0,
        specific_heat=880.0,
        emissivity=0.92,
        albedo_range=(0.10, 0.35),
        source=(
            "k and ε: the paper (docs/physics.md §11.2); ρ and c_p: Incropera Table A.3 "
            "(concrete, "
            "stone mix, 300 K); albedo: Oke 1987 urban-materials table"
        ),
        notes=(
            "Incropera's k for stone-mix concrete is 1.4 W m⁻¹ K⁻¹; the paper's 0.8 is kept. "
            "The paper gives no thickness: an R-value needs an assumed L."
        ),
    ),
    Material(
        name="asphalt",
        thermal_conductivity=0.75,
        density=2110.0,
        specific_heat=920.0,
        emissivity=0.95,
        albedo_range=(0.05, 0.20),
        source="Oke 1987 urban-materials table (asphalt): k, ρ, c_p, ε and albedo",
        notes=(
            "Values recalled from Oke's table, not re-checked against the book in this "
            "session. Incropera's Table A.3 'asphalt' (k 0.062) is not paving asphalt."
        ),
    ),
    Material(
        name="brick",
        thermal_conductivity=0.72,
        density=1920.0,
        specific_heat=835.0,
        emissivity=0.90,
        albedo_range=(0.20, 0.40),
        source=(
            "k, ρ, c_p: Incropera Table A.3 (brick, common, 300 K); ε and albedo: Oke 1987 "
            "urban-materials table"
        ),
        notes="ε within Oke's 0.90-0.92 for brick; the lower value is used.",
    ),
    Material(
        name="dry_soil",
        thermal_conductivity=0.30,
        density=1600.0,
        specific_heat=800.0,
        emissivity=0.92,
        albedo_range=(0.20, 0.40),
        source="Oke 1987 Table 4.1 (sandy soil, 40 % pore space, dry); Table 1.1 (soils)",
        notes=(
            "Oke's soil albedo spans 0.05 (dark, wet) to 0.40 (light, dry) and ε 0.90-0.98; "
            "the split into a dry range and ε = 0.92 is assumed."
        ),
        roughness_length=0.003,
        kb_inverse=5.0,  # Wieringa 1993 (bare soil 0.001-0.005 m); kB⁻¹ from the 5-10 of bluff-rough bare surfaces (Brutsaert 1982), its low end
    ),
    Material(
        name="wet_soil",
        thermal_conductivity=2.20,
        density=2000.0,
        specific_heat=1480.0,
        emissivity=0.98,
        albedo_range=(0.05, 0.15),
        source="Oke 1987 Table 4.1 (sandy soil, 40 % pore space, saturated); Table 1.1 (soils)",
        notes="The wet albedo range and ε = 0.98 are the wet end of Oke's soil ranges (assumed).",
        roughness_length=0.003,
        kb_inverse=5.0,  # as dry_soil
    ),
    Material(
        name="crop",
        thermal_conductivity=1.58,
        density=2000.0,
        specific_heat=1550.0,
        emissivity=0.95,
        albedo_range=(0.18, 0.25),
        source=(
            "albedo and ε: Oke 1987 Table 1.1 (agricultural crops: albedo 0.18-0.25, ε "
            "0.90-0.99), albedo consistent with Monteith 1959 (full crops 0.25-0.27); k, ρ, "
            "c_p: Oke 1987 Table 4.1 (clay soil, 40 % pore space, saturated)"
        ),
        notes=(
            "Moist (irrigated or rain-fed) cropland soil is assumed: Oke's dry clay soil has "
            "k = 0.25, ρ 1600, c_p 890. ε = 0.95 is the middle of Oke's range. Oke's values "
            "are recalled from the book's tables, not re-checked against it in this session."
        ),
        roughness_length=0.08,
        kb_inverse=2.0,  # Wieringa 1993 (crops 0.04-0.2 m); Garratt & Hicks 1973
    ),
    Material(
        name="grassland",
        thermal_conductivity=0.25,
        density=1600.0,
        specific_heat=890.0,
        emissivity=0.98,
        albedo_range=(0.16, 0.26),
        source=(
            "albedo: Oke 1987 Table 1.1 (grass, long 1.0 m to short 0.02 m); ε: Sutherland "
            "1986 (grass 0.97-0.99); k, ρ, c_p: Oke 1987 Table 4.1 (clay soil, 40 % pore "
            "space, dry)"
        ),
        notes=(
            "Natural (unwatered) grassland over a dry mineral soil is assumed; the `grass` "
            "preset is the paper's watered turf over moist soil (k 1.2). Oke's values are "
            "recalled from the book's tables, not re-checked against it in this session."
        ),
        roughness_length=0.02,
        kb_inverse=2.0,  # Wieringa 1993 (grass 0.008-0.03 m, longer grass more); Garratt & Hicks 1973
    ),
    Material(
        name="forest_canopy",
        thermal_conductivity=0.50,
        density=1100.0,
        specific_heat=3650.0,
        emissivity=0.98,
        albedo_range=(0.05, 0.20),
        source=(
            "albedo: Oke 1987 Table 1.1 (forests: coniferous 0.05-0.15, deciduous 0.15-0.20); "
            "ε: Oke 1987 Table 1.1 (forests 0.97-0.99); k, ρ, c_p: Oke 1987 Table 4.1 (peat "
            "soil, 80 % pore space, saturated) for a moist organic forest floor"
        ),
        notes=(
            "The albedo range spans coniferous and deciduous canopies; the thermal properties "
            "are the forest floor's, not the canopy's (a canopy stores heat in its biomass and "
            "air: add surface_heat_capacity). Oke's values are recalled from the book's tables, "
            "not re-checked against it in this session."
        ),
        roughness_length=1.0,
        kb_inverse=2.0,  # Wieringa 1993 (forests 0.8-1.6 m); Garratt & Hicks 1973
    ),
    Material(
        name="snow",
        thermal_conductivity=0.42,
        density=480.0,
        specific_heat=2090.0,
        emissivity=0.98,
        albedo_range=(0.40, 0.95),
        source="Oke 1987 Table 4.1 (old snow); Table 1.1 (snow: old 0.40 to fresh 0.95)",
        notes=(
            "Old (settled) snow; fresh snow has ρ ≈ 100 kg m⁻³ and k ≈ 0.08. Oke lists ε "
            "0.82 (old) to 0.99 (fresh); 0.98 is assumed, as is usual in the thermal "
            "infrared."
        ),
    ),
)

#: Read-only mapping of preset name → :class:`Material`.
MATERIALS = MappingProxyType({m.name: m for m in _PRESETS})


def material_names() -> tuple[str, ...]:
    """Names of the presets, in a stable order."""
    return tuple(MATERIALS)


def get_material(name: str) -> Material:
    """Material preset by name.

    Parameters
    ----------
    name
        One of :func:`material_names` (case-insensitive; ``-`` and spaces read as ``_``).

    Returns
    -------
    The frozen :class:`Material`.

    Examples
    --------
    >>> m = get_material("concrete")
    >>> m.thermal_conductivity, m.emissivity
    (0.8, 0.92)
    >>> round(m.thermal_inertia)
    1272
    """
    key = str(name).strip().lower().replace("-", "_").replace(" ", "_")
    if key not in MATERIALS:
        raise ValueError(f"unknown material {name!r}; choose one of {material_names()}")
    return MATERIALS[key]
