"""Units of logged columns and run-file values, their conversion to SI, and the physical range of
each quantity.

Every unit in the registry is affine: ``si = value * scale + offset`` (kelvin from °C and °F, Pa
from hPa, m s⁻¹ from km/h, radians from degrees, a fraction from %, ...). Conversion factors come
from :mod:`scipy.constants` (CODATA and the exact SI definitions), never retyped.

A unit string is looked up exactly, then case-insensitively among the aliases; an unknown unit is
a :class:`~invphys.io.UnitError` that lists the known units of the expected kind and suggests the
closest. :data:`QUANTITIES` holds the physical range of each logged quantity in SI units; values
outside it are errors, except the two that real sensors do report (relative humidity of 100–105 %
in fog, small negative night-time pyranometer readings), which are clipped with a warning.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
import scipy.constants as sc

from ._errors import PhysicalRangeError, UnitError, did_you_mean

__all__ = [
    "QUANTITIES",
    "SI_UNITS",
    "UNITS",
    "Quantity",
    "Unit",
    "CountedWarning",
    "check_range",
    "convert",
    "get_unit",
    "known_units",
]

#: The SI unit (as invphys writes it) of each kind of unit.
SI_UNITS: dict[str, str] = {
    "temperature": "K",
    "irradiance": "W/m2",
    "radiance": "W/m2/sr",
    "fraction": "fraction",
    "pressure": "Pa",
    "speed": "m/s",
    "angle": "rad",
    "length": "m",
    "time": "s",
    "r_value": "m2K/W",
    "areal_heat_capacity": "J/m2/K",
    "thermal_conductivity": "W/m/K",
    "density": "kg/m3",
    "specific_heat": "J/kg/K",
    "thermal_inertia": "J/m2/K/s0.5",
    "volumetric_heat_capacity": "J/m3/K",
    "heat_transfer_coefficient": "W/m2/K",
    "process_noise": "K/s0.5",
}


@dataclasses.dataclass(frozen=True)
class Unit:
    """One unit: its canonical name, kind and the affine map to SI (``value*scale + offset``)."""

    name: str
    kind: str
    scale: float
    offset: float = 0.0
    aliases: tuple[str, ...] = ()

    @property
    def si(self) -> str:
        """The SI unit of this unit's kind."""
        return SI_UNITS[self.kind]

    def to_si(self, value):
        """Convert a value (number or array) to SI (one too large for a float becomes ±inf,
        which the range checks then report)."""
        with np.errstate(over="ignore", invalid="ignore"):
            return np.asarray(value, dtype=float) * self.scale + self.offset

    def difference_to_si(self, value):
        """Convert a *difference* or a spread (σ of a noise model) to SI: scale only."""
        return np.asarray(value, dtype=float) * self.scale


_F = 5.0 / 9.0
_BTU_R = sc.foot**2 * _F * sc.hour / sc.Btu  # 1 ft² °F h / Btu in m² K / W (US R-value)

_UNIT_LIST = (
    # temperature
    Unit("K", "temperature", 1.0, 0.0, ("kelvin", "Kelvin")),
    Unit("degC", "temperature", 1.0, sc.zero_Celsius, ("°C", "C", "celsius", "Celsius", "deg_C")),
    Unit(
        "degF",
        "temperature",
        _F,
        sc.zero_Celsius - 32.0 * _F,
        ("°F", "F", "fahrenheit", "Fahrenheit", "deg_F"),
    ),
    # irradiance
    Unit("W/m2", "irradiance", 1.0, 0.0, ("W m-2", "W/m^2", "W m^-2", "Wm-2", "W/m²", "W m⁻²")),
    Unit("kW/m2", "irradiance", 1e3, 0.0, ("kW m-2", "kW/m^2")),
    # radiance (band-integrated)
    Unit("W/m2/sr", "radiance", 1.0, 0.0, ("W m-2 sr-1", "W/(m2 sr)", "W/m^2/sr")),
    # dimensionless
    Unit("fraction", "fraction", 1.0, 0.0, ("1", "ratio", "-", "dimensionless")),
    Unit("%", "fraction", 0.01, 0.0, ("percent", "pct")),
    # pressure
    Unit("Pa", "pressure", 1.0, 0.0, ("pascal",)),
    Unit("hPa", "pressure", 100.0, 0.0, ()),
    Unit("kPa", "pressure", 1e3, 0.0, ()),
    Unit("mbar", "pressure", 100.0, 0.0, ("mb", "millibar")),
    Unit("bar", "pressure", sc.bar, 0.0, ()),
    Unit("mmHg", "pressure", sc.mmHg, 0.0, ("torr", "Torr")),
    Unit("inHg", "pressure", sc.mmHg * sc.inch / 1e-3, 0.0, ("in Hg",)),
    # speed
    Unit("m/s", "speed", 1.0, 0.0, ("m s-1", "m s^-1", "mps")),
    Unit("km/h", "speed", 1e3 / sc.hour, 0.0, ("kph", "kmh", "km h-1")),
    Unit("knots", "speed", sc.knot, 0.0, ("knot", "kn", "kt", "kts")),
    Unit("mph", "speed", sc.mile / sc.hour, 0.0, ("mi/h",)),
    Unit("ft/s", "speed", sc.foot, 0.0, ("fps",)),
    # angle
    Unit("rad", "angle", 1.0, 0.0, ("radian", "radians")),
    Unit("deg", "angle", sc.degree, 0.0, ("°", "degree", "degrees")),
    # length
    Unit("m", "length", 1.0, 0.0, ("metre", "meter")),
    Unit("cm", "length", 1e-2, 0.0, ()),
    Unit("mm", "length", 1e-3, 0.0, ()),
    Unit("um", "length", sc.micron, 0.0, ("µm", "μm", "micron", "microns")),
    Unit("nm", "length", sc.nano, 0.0, ()),
    Unit("km", "length", 1e3, 0.0, ()),
    Unit("ft", "length", sc.foot, 0.0, ("foot", "feet")),
    Unit("in", "length", sc.inch, 0.0, ("inch", "inches")),
    # time
    Unit("s", "time", 1.0, 0.0, ("sec", "second", "seconds")),
    Unit("min", "time", sc.minute, 0.0, ("minute", "minutes")),
    Unit("h", "time", sc.hour, 0.0, ("hour", "hours", "hr")),
    # thermal properties
    Unit("m2K/W", "r_value", 1.0, 0.0, ("m2 K/W", "m2 K W-1", "m^2 K/W", "m²K/W", "RSI")),
    Unit("ft2.degF.h/Btu", "r_value", _BTU_R, 0.0, ("R-US", "ft2 F h/Btu", "h ft2 F/Btu")),
    Unit("J/m2/K", "areal_heat_capacity", 1.0, 0.0, ("J m-2 K-1", "J/(m2 K)")),
    Unit("kJ/m2/K", "areal_heat_capacity", 1e3, 0.0, ("kJ m-2 K-1",)),
    Unit("W/m/K", "thermal_conductivity", 1.0, 0.0, ("W m-1 K-1", "W/(m K)")),
    Unit("kg/m3", "density", 1.0, 0.0, ("kg m-3", "kg/m^3")),
    Unit("g/cm3", "density", 1e3, 0.0, ("g cm-3",)),
    Unit("J/kg/K", "specific_heat", 1.0, 0.0, ("J kg-1 K-1", "J/(kg K)")),
    Unit("kJ/kg/K", "specific_heat", 1e3, 0.0, ("kJ kg-1 K-1",)),
    Unit("J/m3/K", "volumetric_heat_capacity", 1.0, 0.0, ("J m-3 K-1", "J/(m3 K)")),
    Unit("MJ/m3/K", "volumetric_heat_capacity", 1e6, 0.0, ("MJ m-3 K-1",)),
    Unit("J/m2/K/s0.5", "thermal_inertia", 1.0, 0.0, ("J m-2 K-1 s-1/2", "tiu", "TIU")),
    Unit("W/m2/K", "heat_transfer_coefficient", 1.0, 0.0, ("W m-2 K-1", "W/(m2 K)")),
    Unit("K/s0.5", "process_noise", 1.0, 0.0, ("K s-1/2", "K s^-1/2", "K/sqrt(s)")),
)

#: Every unit by canonical name.
UNITS: dict[str, Unit] = {u.name: u for u in _UNIT_LIST}

_EXACT: dict[str, Unit] = {}
for _u in _UNIT_LIST:
    for _a in (_u.name, *_u.aliases):
        _EXACT[_a] = _u
_FOLDED: dict[str, list[Unit]] = {}
for _a, _u in _EXACT.items():
    _FOLDED.setdefault(_a.lower(), [])
    if _u not in _FOLDED[_a.lower()]:
        _FOLDED[_a.lower()].append(_u)


def known_units(kind: str | None = None) -> list[str]:
    """Canonical names of the known units, of one kind or all."""
    return [u.name for u in _UNIT_LIST if kind is None or u.kind == kind]


def get_unit(name: str, kind: str | None = None, *, file=None, key=None, line=None) -> Unit:
    """Look up a unit by name or alias, checking its kind.

    Parameters
    ----------
    name
        Unit string as written (``"degC"``, ``"°C"``, ``"W/m2"``, ``"%"``, ``"km/h"``, ...).
    kind
        The kind the quantity needs (``"temperature"``, ``"pressure"``, ...; :data:`SI_UNITS`),
        or ``None`` to accept any.
    file, key, line
        Where the unit was written, for the error message.

    Raises
    ------
    UnitError
        The unit is unknown (the message lists the known units of ``kind`` and suggests the
        closest), or of another kind.

    Examples
    --------
    >>> u = get_unit("degF", "temperature")
    >>> round(float(u.to_si(32.0)), 2)
    273.15
    """
    unit = _EXACT.get(str(name).strip())
    if unit is None:
        folded = _FOLDED.get(str(name).strip().lower(), [])
        if len(folded) == 1:
            unit = folded[0]
    if unit is None:
        choices = known_units(kind) or known_units()
        raise UnitError(
            "unknown unit",
            file=file,
            line=line,
            key=key,
            expected=f"one of {', '.join(choices)}",
            found=f'"{name}"',
            hint=did_you_mean(str(name), [a for a, u in _EXACT.items() if kind in (None, u.kind)]),
        )
    if kind is not None and unit.kind != kind:
        raise UnitError(
            f"unit of the wrong kind ({unit.kind})",
            file=file,
            line=line,
            key=key,
            expected=f"a {kind.replace('_', ' ')} unit: {', '.join(known_units(kind))}",
            found=f'"{name}"',
        )
    return unit


def convert(value, from_unit: str, to_unit: str | None = None):
    """Convert ``value`` between two units of the same kind (to SI when ``to_unit`` is None).

    Examples
    --------
    >>> float(convert(1013.25, "hPa"))
    101325.0
    >>> round(float(convert(36.0, "km/h", "m/s")), 12)
    10.0
    """
    u = get_unit(from_unit)
    si = u.to_si(value)
    if to_unit is None:
        return si
    v = get_unit(to_unit, u.kind)
    return (si - v.offset) / v.scale


@dataclasses.dataclass(frozen=True)
class Quantity:
    """A logged quantity: the kind of its unit and its physical range in SI units.

    ``lower``/``upper`` are hard limits (values outside are errors). ``clip_below`` /
    ``clip_above`` mark the soft zones that are accepted, clipped to ``clip_to`` and counted
    in a warning: ``(clip_below, 0)`` → 0 for shortwave, ``(1, clip_above]`` → 1 for humidity.
    """

    name: str
    kind: str
    lower: float
    upper: float
    clip_low: tuple[float, float] | None = None  # values in [a, b) are set to b
    clip_high: tuple[float, float] | None = None  # values in (a, b] are set to a
    description: str = ""


def _sw(name, description, upper=1500.0):
    return Quantity(name, "irradiance", -50.0, upper, (-50.0, 0.0), None, description)


#: Quantities a log column can hold, with their unit kind and physical range (SI).
QUANTITIES: dict[str, Quantity] = {
    q.name: q
    for q in (
        Quantity(
            "air_temperature",
            "temperature",
            150.0,
            350.0,
            None,
            None,
            "screen-level air temperature",
        ),
        Quantity(
            "relative_humidity", "fraction", 0.0, 1.05, None, (1.0, 1.05), "relative humidity"
        ),
        Quantity("wind_speed", "speed", 0.0, 75.0, None, None, "wind speed"),
        Quantity(
            "wind_direction",
            "angle",
            0.0,
            2 * math.pi,
            None,
            None,
            "wind direction (from north, clockwise)",
        ),
        Quantity("pressure", "pressure", 30_000.0, 110_000.0, None, None, "station (air) pressure"),
        _sw("shortwave_down", "global horizontal shortwave irradiance (pyranometer)"),
        _sw("shortwave_direct_normal", "direct-normal shortwave irradiance (pyrheliometer)"),
        _sw("shortwave_diffuse", "diffuse horizontal shortwave irradiance"),
        _sw("shortwave_up", "reflected (upwelling) shortwave irradiance", 1500.0),
        Quantity(
            "longwave_down",
            "irradiance",
            50.0,
            700.0,
            None,
            None,
            "downwelling longwave irradiance (pyrgeometer)",
        ),
        Quantity(
            "longwave_up", "irradiance", 50.0, 1000.0, None, None, "upwelling longwave irradiance"
        ),
        Quantity(
            "sensible_heat_flux", "irradiance", -600.0, 1200.0, None, None, "sensible heat flux H"
        ),
        Quantity(
            "latent_heat_flux", "irradiance", -400.0, 1200.0, None, None, "latent heat flux LE"
        ),
        Quantity("ground_heat_flux", "irradiance", -600.0, 800.0, None, None, "ground heat flux G"),
        Quantity("net_radiation", "irradiance", -400.0, 1400.0, None, None, "net radiation R_n"),
        Quantity(
            "interior_air_temperature",
            "temperature",
            150.0,
            400.0,
            None,
            None,
            "far-side (interior) temperature",
        ),
        Quantity(
            "surface_temperature", "temperature", 150.0, 400.0, None, None, "surface temperature"
        ),
        Quantity("band_radiance", "radiance", 0.0, 1e4, None, None, "band-integrated radiance"),
        Quantity(
            "shaded_fraction",
            "fraction",
            0.0,
            1.0,
            None,
            None,
            "shaded fraction of the surface (direct beam)",
        ),
        Quantity("solar_zenith", "angle", 0.0, math.pi, None, None, "solar zenith angle"),
    )
}


def _hint_for(quantity: Quantity, unit: Unit, bad_si: float) -> str | None:
    """A guess at the intended unit, when another unit of the same kind fits the range."""
    raw = (bad_si - unit.offset) / unit.scale
    for other in _UNIT_LIST:
        if other.kind != quantity.kind or other is unit:
            continue
        with np.errstate(over="ignore", invalid="ignore"):
            v = raw * other.scale + other.offset
        if quantity.lower <= v <= quantity.upper:
            return f'is the column in {other.name}? then write unit = "{other.name}"'
    return None


class CountedWarning(str):
    """A warning that counts records (``"{n} value(s) … clipped"``), with the records it
    counts, so that it can be counted again over a part of the log (the fitted window).

    Parameters
    ----------
    template
        The text with ``{n}`` where the count goes.
    rows
        Boolean, one per record of the log: the records counted.
    """

    rows: np.ndarray
    template: str

    def __new__(cls, template: str, rows: np.ndarray):
        rows = np.asarray(rows, dtype=bool)
        self = super().__new__(cls, template.replace("{n}", str(int(rows.sum()))))
        self.rows = rows
        self.template = template
        return self

    def within(self, keep: np.ndarray) -> CountedWarning | None:
        """The warning counted over the records where ``keep`` holds; ``None`` if none."""
        rows = self.rows & np.asarray(keep, dtype=bool)
        if not rows.any():
            return None
        text = self.template
        if int(rows.sum()) != int(self.rows.sum()):
            text += f" (in the fitted window; {int(self.rows.sum())} in the whole log)"
        return CountedWarning(text, rows)


def check_range(
    values: np.ndarray,
    quantity: str,
    unit: Unit,
    *,
    file=None,
    column=None,
    key=None,
    lines: Sequence[int] | None = None,
    row_word: str = "line",
) -> tuple[np.ndarray, list[str]]:
    """Check SI ``values`` against the physical range of ``quantity``; clip the soft zones.

    Parameters
    ----------
    values
        Values in SI units (NaN = missing, not a range error).
    quantity
        A name in :data:`QUANTITIES`.
    unit
        The unit the values were declared in (for the message and the hint).
    file, column, key
        Where they came from, for messages.
    lines
        The file line (or row) number of each value, to name the first bad one.
    row_word
        ``"line"`` for text files, ``"row"`` for Parquet.

    Returns
    -------
    (values, warnings)
        The values with the soft zones clipped (a copy), and one warning per clipped zone
        with its count.

    Raises
    ------
    PhysicalRangeError
        A value outside the hard range; the message names the first one and its line.
    """
    q = QUANTITIES[quantity]
    v = np.array(values, dtype=float, copy=True)
    with np.errstate(invalid="ignore"):
        bad = ~np.isnan(v) & ((v < q.lower) | (v > q.upper))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raw = (v[i] - unit.offset) / unit.scale
        where = None if lines is None else int(lines[i])
        lo = (q.lower - unit.offset) / unit.scale
        hi = (q.upper - unit.offset) / unit.scale
        si = SI_UNITS[q.kind]
        rng = f"[{q.lower:g}, {q.upper:g}] {si}"
        if unit.si != unit.name:
            rng += f" = [{lo:.4g}, {hi:.4g}] {unit.name}"
        more = int(bad.sum()) - 1
        found = f"{raw:g} {unit.name}"
        if where is not None and row_word != "line":
            found += f" at {row_word} {where}"
        if more:
            found += f" ({more} more value(s) out of range)"
        raise PhysicalRangeError(
            f"{quantity} outside its physical range",
            file=file,
            line=where if row_word == "line" else None,
            column=column,
            key=key,
            expected=f"{q.description or quantity} within {rng}",
            found=found,
            hint=_hint_for(q, unit, v[i]),
        )
    warnings: list[str] = []
    src = ", ".join(str(p) for p in (file, f"column {column!r}" if column else None) if p)
    if q.clip_low is not None:
        a, b = q.clip_low
        with np.errstate(invalid="ignore"):
            m = (v >= a) & (v < b)
        if m.any():
            warnings.append(
                CountedWarning(
                    f"{src}: {{n}} {quantity} value(s) in [{a:g}, {b:g}) {SI_UNITS[q.kind]} "
                    f"(sensor offset) clipped to {b:g}",
                    m,
                )
            )
            v[m] = b
    if q.clip_high is not None:
        a, b = q.clip_high
        with np.errstate(invalid="ignore"):
            m = (v > a) & (v <= b)
        if m.any():
            warnings.append(
                CountedWarning(
                    f"{src}: {{n}} {quantity} value(s) in ({a:g}, {b:g}] "
                    f"(e.g. fog) clipped to {a:g}",
                    m,
                )
            )
            v[m] = a
    return v, warnings
