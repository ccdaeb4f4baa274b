"""Clipping warnings count the values of the fitted window, not of the whole log."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pandas as pd

import invphys
from invphys.internal._units import QUANTITIES, CountedWarning, check_range, get_unit

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "your-own-csv"


def _copy_with_offsets(tmp_path: Path, rows: list[int]) -> Path:
    """The example's logs with SW_down = -5 W/m2 (a pyranometer's night offset, clipped to
    0) at the given data rows of weather.csv."""
    dst = tmp_path / "run"
    shutil.copytree(EXAMPLE, dst)
    lines = (dst / "weather.csv").read_text().splitlines()
    header = next(i for i, ln in enumerate(lines) if ln.startswith("timestamp"))
    for r in rows:
        cells = lines[header + 1 + r].split(",")
        cells[5] = "-5"
        lines[header + 1 + r] = ",".join(cells)
    (dst / "weather.csv").write_text("\n".join(lines) + "\n")
    return dst


def _sw_warning(run) -> str | None:
    hits = [w for w in run.warnings if "shortwave_down" in w and "clipped" in w]
    assert len(hits) <= 1
    return hits[0] if hits else None


def test_clipped_values_outside_the_window_are_not_counted(tmp_path):
    # rows 0-9 are the first 100 min of the log (17:00-18:30 local); rows 60-64 at 03:00-03:40
    dst = _copy_with_offsets(tmp_path, [*range(10), *range(60, 65)])
    whole = invphys.load_run(dst / "run.toml")
    w = _sw_warning(whole)
    assert w is not None and re.search(r"\b15 shortwave_down value", w), w

    text = (
        (dst / "run.toml")
        .read_text()
        .replace("[model]\n", '[model]\nstart = "2016-01-01T00:00"\nend = "2016-01-01T12:00"\n', 1)
    )
    (dst / "window.toml").write_text(text)
    windowed = invphys.load_run(dst / "window.toml")
    w = _sw_warning(windowed)
    assert w is not None, windowed.warnings
    assert re.search(r"\b5 shortwave_down value", w) and "15 in the whole log" in w, w

    text = text.replace('start = "2016-01-01T00:00"', 'start = "2016-01-01T06:00"')
    (dst / "late.toml").write_text(text)
    assert _sw_warning(invphys.load_run(dst / "late.toml")) is None


def test_counted_warning_recounts_its_records():
    q = "shortwave_down"
    unit = get_unit("W/m2", QUANTITIES[q].kind)
    v = np.array([-5.0, 10.0, -1.0, np.nan, -2.0])
    out, warnings = check_range(v, q, unit, file="f.csv", column="sw")
    np.testing.assert_array_equal(out[[0, 2, 4]], 0.0)
    (w,) = warnings
    assert isinstance(w, CountedWarning) and w.startswith("f.csv, column 'sw': 3 ")
    keep = pd.Series([True, True, False, True, True]).to_numpy()
    part = w.within(keep)
    assert part is not None and part.startswith("f.csv, column 'sw': 2 ")
    assert w.within(np.zeros(5, bool)) is None
