"""Plausibility of the logged drivers: values no real sensor gives in the declared unit.

The unit table's ranges (``internal._units.QUANTITIES``) catch values outside what the
quantity can ever be. A value in the wrong unit often passes them: kW m⁻² logged as W m⁻²
is a dim but possible irradiance; a winter day's °F logged as °C is a warm but possible air
temperature. These checks compare each day with physics the run already knows — the
top-of-atmosphere irradiance for the site and date, and the longwave the sky sends for an
air temperature — and tell two classes apart:

- **errors** (:class:`~invphys.internal._errors.PhysicalRangeError`, exit status 2): values no
  sensor gives in the declared unit — a shortwave daily peak above the top-of-atmosphere
  irradiance, or below 2 % of it on a day the longwave says is clear; an air temperature
  whose daily median is above 48 °C, or whose level makes the sky's effective emissivity
  impossible (below 0.58) while the same numbers read as °F make it ordinary;
- **warnings** (returned, printed with the run's other warnings): what may be genuine — a
  day darker than 2 % of the top of the atmosphere without a longwave to tell clear from
  overcast, an effective sky emissivity outside [0.6, 1.1].

Each message names the log file, its column and declared unit, the day, what was found,
what was expected and the likely fix.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..constants import SOLAR_CONSTANT, STEFAN_BOLTZMANN, ZERO_CELSIUS
from ..internal._errors import PhysicalRangeError

__all__ = ["check_plausibility"]

_TOA_ABOVE = 1.1  # × the day's top-of-atmosphere peak (+ _TOA_SLACK): cloud enhancement
_TOA_SLACK = 25.0  # W m⁻²
_DARK = 0.02  # × the top-of-atmosphere peak: a peak below this is no daylight reading
_CLEAR_EMISSIVITY = 0.8  # effective sky emissivity below this: a clear sky
_HOT = ZERO_CELSIUS + 48.0  # K: no screen-level daily median is hotter
_EPS_ERROR = 0.58  # effective sky emissivity below this: no real sky (0.6 is very dry, clear)
_EPS_WARN = (0.6, 1.1)


def _source(logs: Mapping[str, Any], quantity: str) -> tuple[str, str, str]:
    """``(file, column, unit)`` of the log column that gives ``quantity``."""
    for spec in logs.values():
        req = (spec.columns or {}).get(quantity)
        if req is not None:
            return str(spec.path), str(req.column), str(req.unit or "SI")
    return "the logs", quantity, "SI"


def _days(time) -> list[tuple[str, np.ndarray]]:
    """The model steps of each UTC day, as index arrays."""
    day = np.asarray(time.tz_convert("UTC").strftime("%Y-%m-%d"))
    return [(d, np.flatnonzero(day == d)) for d in dict.fromkeys(day)]


def _toa(time, site) -> np.ndarray:
    """Top-of-atmosphere irradiance on a horizontal plane at each step. [W m⁻²]"""
    from ..models.solar import solar_position

    pos = solar_position(time, site.latitude, site.longitude)
    cosz = np.cos(np.asarray(pos["zenith"], dtype=float))
    return SOLAR_CONSTANT * np.asarray(pos["distance_factor"], dtype=float) * np.maximum(cosz, 0)


def _error(what: str, file: str, column: str, unit: str, expected: str, found: str, fix: str):
    return PhysicalRangeError(
        what,
        file=file,
        column=column,
        key=f"declared unit {unit!r}",
        expected=expected,
        found=found,
        hint=fix,
    )


def _effective_emissivity(lw: np.ndarray, ta: np.ndarray) -> float:
    ok = np.isfinite(lw) & np.isfinite(ta) & (ta > 0)
    if ok.sum() < 3:
        return float("nan")
    return float(np.median(lw[ok] / (STEFAN_BOLTZMANN * ta[ok] ** 4)))


def _check_shortwave(time, site, drivers, logs, warnings: list[str]) -> None:
    sw = np.asarray(drivers["shortwave_down"], dtype=float)
    lw = drivers.get("longwave_down")
    ta = drivers.get("air_temperature")
    toa = _toa(time, site)
    file, column, unit = _source(logs, "shortwave_down")
    for day, idx in _days(time):
        day_sw, day_toa = sw[idx], toa[idx]
        lit = day_toa > 0.5 * day_toa.max()
        if day_toa.max() < 300.0 or np.isfinite(day_sw[lit]).sum() < 3:
            continue  # polar night, or the day's bright hours not logged
        peak, toa_peak = float(np.nanmax(day_sw[lit])), float(day_toa.max())
        if peak > _TOA_ABOVE * toa_peak + _TOA_SLACK:
            raise _error(
                f"the shortwave on {day} peaks above the top of the atmosphere",
                file,
                column,
                unit,
                f"a peak below {toa_peak:.0f} W m⁻² (the top-of-atmosphere irradiance at "
                f"{site.latitude:g}°, {site.longitude:g}° that day)",
                f"{peak:.0f} W m⁻²",
                "check the column's unit (the values read as W m⁻²) and [site] latitude",
            )
        if peak >= _DARK * toa_peak:
            continue
        eps = float("nan")
        if lw is not None and ta is not None:
            eps = _effective_emissivity(
                np.asarray(lw, float)[idx][lit], np.asarray(ta, float)[idx][lit]
            )
        found = f"{peak:.3g} W m⁻², {100 * peak / toa_peak:.2g} % of the top of the atmosphere"
        if np.isfinite(eps) and eps < _CLEAR_EMISSIVITY:
            raise _error(
                f"the shortwave on {day} is far too dim for a clear day",
                file,
                column,
                unit,
                f"a peak above {_DARK * toa_peak:.0f} W m⁻² on a day whose longwave says the "
                f"sky is clear (effective emissivity {eps:.2f})",
                found,
                'the values look like kW m⁻²: declare unit = "kW/m2"',
            )
        warnings.append(
            f"{file} column {column!r}: the shortwave on {day} peaks at {found} "
            "(a very overcast day, a covered sensor, or another unit such as kW m⁻²)"
        )


def _check_air_temperature(time, drivers, logs, warnings: list[str]) -> None:
    ta = np.asarray(drivers["air_temperature"], dtype=float)
    lw = drivers.get("longwave_down")
    file, column, unit = _source(logs, "air_temperature")
    celsius = unit.replace("°", "deg").lower() in ("degc", "c", "celsius")
    for day, idx in _days(time):
        t = ta[idx]
        if np.isfinite(t).sum() < 3:
            continue
        median = float(np.nanmedian(t))
        as_f = (median - ZERO_CELSIUS - 32.0) / 1.8 + ZERO_CELSIUS  # the numbers read as °F
        if median > _HOT:
            raise _error(
                f"the air temperature on {day} is hotter than any station's day",
                file,
                column,
                unit,
                f"a daily median below {_HOT - ZERO_CELSIUS:.0f} °C",
                f"{median - ZERO_CELSIUS:.1f} °C",
                f'read as °F it would be {as_f - ZERO_CELSIUS:.1f} °C: declare unit = "degF"'
                if celsius
                else "check the column's unit",
            )
        if lw is None:
            continue
        eps = _effective_emissivity(np.asarray(lw, float)[idx], t)
        if not np.isfinite(eps):
            continue
        eps_f = eps * (median / as_f) ** 4
        if celsius and eps < _EPS_ERROR and _EPS_WARN[0] <= eps_f <= _EPS_WARN[1]:
            raise _error(
                f"the air temperature on {day} does not fit the longwave from the sky",
                file,
                column,
                unit,
                f"an effective sky emissivity LW↓ / σT⁴ in [{_EPS_WARN[0]}, {_EPS_WARN[1]}]",
                f"{eps:.2f} at a median {median - ZERO_CELSIUS:.1f} °C; the same numbers read "
                f"as °F give {eps_f:.2f}",
                'the values look like °F: declare unit = "degF"',
            )
        if not _EPS_WARN[0] <= eps <= _EPS_WARN[1]:
            warnings.append(
                f"{file} column {column!r}: on {day} the longwave from the sky is {eps:.2f} × "
                f"σT⁴ of the air (expected {_EPS_WARN[0]}–{_EPS_WARN[1]}); check the air "
                "temperature's and the longwave's units"
            )


def check_plausibility(time, site, drivers: Mapping[str, Any], logs: Mapping[str, Any]) -> list:
    """Check the drivers against the physics of the site and dates; the warnings.

    Parameters
    ----------
    time
        The model grid (tz-aware :class:`pandas.DatetimeIndex`).
    site
        ``latitude``, ``longitude`` [degrees, east-positive].
    drivers
        Driver name → series on the grid, SI (``shortwave_down`` [W m⁻²],
        ``longwave_down`` [W m⁻²], ``air_temperature`` [K]); absent drivers are not checked.
    logs
        Log name → its :class:`~invphys.config.LogSpec` (to name the file, column and unit).

    Raises
    ------
    PhysicalRangeError
        For values no sensor gives in the declared unit (see the module docstring).
    """
    warnings: list[str] = []
    if "shortwave_down" in drivers:
        _check_shortwave(time, site, drivers, logs, warnings)
    if "air_temperature" in drivers:
        _check_air_temperature(time, drivers, logs, warnings)
    return warnings
