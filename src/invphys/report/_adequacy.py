"""The ``model_adequacy`` block of ``result.json`` and its sentences (no I/O here).

Built from :func:`invphys.fit._adequacy.model_adequacy`; the report's first sentence when the
verdict fails, and the tests table of its diagnostics, come from this block alone.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = [
    "ADEQUATE",
    "NOT_ADEQUATE",
    "STATED_ACCURACY",
    "adequacy_dict",
    "adequacy_rows",
    "adequacy_sentence",
    "offset_accuracy",
]

ADEQUATE = "adequate"
NOT_ADEQUATE = "not adequate"
_FIRST = "The model does not describe these data; the intervals are conditional on the model."

#: The stated (1σ) offset accuracy assumed for a sensor kind when the offset variant frees
#: the sensor's calibration offset, in SI units: field pyrgeometers and pyranometers are
#: specified to a few W m⁻², infrared thermometers to a few tenths of a kelvin. Kinds not
#: listed (band radiance, RGB channels) get no offset variant.
STATED_ACCURACY: Mapping[str, float] = {
    "longwave_up": 3.0,  # W m-2
    "reflected_shortwave": 5.0,  # W m-2
    "surface_temperature": 0.5,  # K
}

_UNITS = {"longwave_up": "W m-2", "reflected_shortwave": "W m-2", "surface_temperature": "K"}


def offset_accuracy(sensors: Sequence[Any]) -> dict[str, float]:
    """Sensor name → stated offset accuracy for a run's log sensors: the run file's
    ``[sensors.calibration] offset_sd`` where given, else :data:`STATED_ACCURACY`; none for a
    sensor whose offset is already fitted (``offset = "fit"``)."""
    out = {}
    for s in sensors:
        cal = getattr(s, "calibration", None)
        if getattr(cal, "offset_fit", False):
            continue
        stated = getattr(cal, "offset_sd", None)
        if stated is not None:
            out[s.name] = float(stated)
        elif s.kind in STATED_ACCURACY:
            out[s.name] = STATED_ACCURACY[s.kind]
    return out


def _g(x: float | None, digits: int = 3) -> str:
    if x is None or not math.isfinite(x):
        return "—"
    return f"{x:.{digits}g}"


def _hours(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "unbounded"
    return f"{seconds / 60:.0f} min" if seconds < 5400 else f"{seconds / 3600:.1f} h"


def _describe(t, offset, units: Mapping[str, str]) -> str:
    """One test in words."""
    if t.test == "ljung_box":
        return (
            f"Ljung–Box on {t.sensor}'s whitened residuals: Q = {_g(t.statistic, 4)} on "
            f"{t.df} degrees of freedom"
        )
    if t.test == "runs":
        return f"runs test on the signs of {t.sensor}'s whitened residuals: z = {_g(t.statistic)}"
    if t.test == "periodogram":
        return (
            f"cumulative periodogram of {t.sensor}'s whitened residuals (Bartlett): "
            f"KS distance {_g(t.statistic)} from white noise's"
        )
    if t.test == "slow_misfit":
        return (
            f"{t.sensor}'s residual correlation time {_hours(t.statistic)} (limit "
            f"{_hours(t.threshold)}: 1 h or 10 % of the window)"
        )
    shifts = ", ".join(
        f"{s} {offset.offsets[s]:+.3g} ± {_g(offset.offset_stderr[s], 2)} {units.get(s, '')}".rstrip()
        for s in offset.offsets
    )
    return (
        f"offset variant (calibration offset free, prior sd = the stated accuracy; one "
        "Gauss–Newton step from the best fit): "
        f"Δ log L = {_g(t.statistic)} (limit {t.threshold:g}); fitted offset {shifts}"
    )


def _advice(failed: Sequence[Any], kinds: Mapping[str, str], conduction: str) -> list[str]:
    """What to try, for the failed tests: only options this version has, or labelled planned."""
    out = []
    if any(t.test == "offset" for t in failed):
        out.append(
            "check the sensor's calibration, or set its `[sensors.calibration] offset` "
            "(the offset variant's value is above), or fit it with a prior from the "
            'instrument\'s stated accuracy (`calibration = { offset = "fit", offset_sd = … }`)'
        )
    if any(t.test != "offset" for t in failed):
        if "reflected_shortwave" not in kinds.values():
            out.append(
                'fusion with a reflected-shortwave sensor (`kind = "reflected_shortwave"`, '
                "a downward-looking pyranometer): it measures the albedo directly"
            )
        others = [
            c for c in ("soil_column", "slab", "interior_node", "semi_infinite") if c != conduction
        ]
        out.append(
            "a richer conduction model (`[model] conduction = "
            + " or ".join(f'"{c}"' for c in others)
            + f"`; this fit used {conduction!r})"
        )
        out.append(
            "a state-space likelihood for slow model error (`[model] process_noise = true`: "
            "process noise on the model's states, the Kalman-filter likelihood)"
        )
    return out


def adequacy_dict(
    adequacy, *, kinds: Mapping[str, str], units: Mapping[str, str], conduction: str
) -> dict:
    """The ``model_adequacy`` block of ``result.json``.

    Parameters
    ----------
    adequacy
        :class:`invphys.fit._adequacy.Adequacy`.
    kinds, units
        Sensor name → kind, and → unit (for the sentences).
    conduction
        The run's ``[model] conduction`` (the advice names the others).
    """
    off = adequacy.offset
    tests = []
    for t in adequacy.tests:
        tests.append(
            {
                "test": t.test,
                "sensor": t.sensor,
                "statistic": t.statistic if math.isfinite(t.statistic) else None,
                "df": t.df,
                "p_value": t.p_value,
                "p_adjusted": t.p_adjusted,
                "threshold": t.threshold,
                "passed": t.passed,
                "description": _describe(t, off, units),
            }
        )
    failed = adequacy.failed
    return {
        "verdict": ADEQUATE if adequacy.adequate else NOT_ADEQUATE,
        "alpha": adequacy.alpha,
        "tests": tests,
        "advice": _advice(failed, kinds, conduction) if failed else [],
        "offset_variant": None
        if off is None
        else {
            "offsets": dict(off.offsets),
            "offset_stderr": dict(off.offset_stderr),
            "prior_sd": dict(off.prior_sd),
            "values": dict(off.values),
            "stderr": dict(off.stderr),
            "delta_log_likelihood": off.delta_log_likelihood,
        },
    }


def adequacy_sentence(result: Mapping[str, Any]) -> str | None:
    """The report's first sentence(s) when the model fails its adequacy tests, else ``None``."""
    block = result.get("model_adequacy") or {}
    if block.get("verdict") != NOT_ADEQUATE:
        return None
    failed = [t["description"] for t in block.get("tests", []) if not t.get("passed")]
    words = _FIRST + " Failed: " + "; ".join(failed) + "."
    advice = block.get("advice") or []
    if advice:
        words += " What to try: " + "; ".join(advice) + "."
    return words


def adequacy_rows(result: Mapping[str, Any]) -> list[list[str]]:
    """The diagnostics table: one row per adequacy test."""
    rows = []
    for t in (result.get("model_adequacy") or {}).get("tests", []):
        rows.append(
            [
                t["description"],
                _g(t.get("p_value"), 3),
                _g(t.get("p_adjusted"), 3),
                "passed" if t.get("passed") else "FAILED",
            ]
        )
    return rows
