"""Plausibility checks of the drivers: a wrong unit that the ranges let through is caught.

No false alarm on the repository's real data (the SURFRAD Alamosa day, the BSRN Payerne
day, every example); the usual unit mistakes on the same real day are errors that name the
file, the column, the declared unit and the fix.
"""

from pathlib import Path

import numpy as np
import pytest

from invphys import load_run
from invphys.build._plausibility import check_plausibility
from invphys.constants import ZERO_CELSIUS
from invphys.internal._errors import PhysicalRangeError

ROOT = Path(__file__).resolve().parents[1]
REAL_RUNS = [
    ROOT / "examples" / "your-own-csv" / "run.toml",
    ROOT / "examples" / "surfrad-alamosa" / "run.toml",
    ROOT / "examples" / "payerne-bsrn" / "run.toml",
    ROOT / "src" / "invphys" / "io" / "data" / "demo" / "alamosa.toml",
]


@pytest.mark.parametrize("path", REAL_RUNS, ids=lambda p: p.parent.name)
def test_no_false_alarm_on_real_data(path):
    run = load_run(path)
    assert check_plausibility(run.time, run.site, run.drivers, run.logs) == []


@pytest.fixture(scope="module")
def csv_run():
    return load_run(REAL_RUNS[0])  # the real SURFRAD day as a user's own CSV logs


def _check(run, **changed):
    return check_plausibility(run.time, run.site, {**run.drivers, **changed}, run.logs)


def test_kilowatts_logged_as_watts_on_a_clear_day(csv_run):
    sw = np.asarray(csv_run.drivers["shortwave_down"]) / 1000.0
    with pytest.raises(PhysicalRangeError) as e:
        _check(csv_run, shortwave_down=sw)
    msg = str(e.value)
    assert "weather.csv, column 'SW_down_Wm2': declared unit 'W/m2'" in msg
    assert "far too dim for a clear day" in msg and 'declare unit = "kW/m2"' in msg


def test_kilowatts_without_a_longwave_to_say_clear_is_a_warning(csv_run):
    sw = np.asarray(csv_run.drivers["shortwave_down"]) / 1000.0
    drivers = {k: v for k, v in csv_run.drivers.items() if k != "longwave_down"}
    drivers["shortwave_down"] = sw
    (w,) = check_plausibility(csv_run.time, csv_run.site, drivers, csv_run.logs)
    assert "peaks at 0.58 W m⁻²" in w and "kW m⁻²" in w


def test_a_shortwave_above_the_top_of_the_atmosphere(csv_run):
    sw = np.asarray(csv_run.drivers["shortwave_down"]) * 1.5  # e.g. a wrong calibration
    with pytest.raises(PhysicalRangeError, match=r"peaks above the top of the atmosphere"):
        _check(csv_run, shortwave_down=sw)


def test_fahrenheit_logged_as_celsius(csv_run):
    # The real day (median −14 °C) written in °F and read as °C: 6.8 "°C", within the
    # ranges; the longwave from the sky cannot come from air that warm.
    ta = np.asarray(csv_run.drivers["air_temperature"])
    as_f = (ta - ZERO_CELSIUS) * 1.8 + 32.0 + ZERO_CELSIUS
    with pytest.raises(PhysicalRangeError) as e:
        _check(csv_run, air_temperature=as_f)
    msg = str(e.value)
    assert "column 'T_air_C': declared unit 'degC'" in msg
    assert "does not fit the longwave from the sky" in msg and 'declare unit = "degF"' in msg


def test_a_summer_day_in_fahrenheit_is_too_hot(csv_run):
    as_f = np.full(csv_run.n_steps, ZERO_CELSIUS + 85.0)  # 85 °F read as °C: within 150–350 K
    with pytest.raises(PhysicalRangeError, match=r"hotter than any station's day.*29\.4 °C"):
        _check(csv_run, air_temperature=as_f)


def test_the_command_refuses_kilowatts_at_load_time(tmp_path, capsys):
    import shutil

    from invphys import cli

    d = tmp_path / "run"
    shutil.copytree(REAL_RUNS[0].parent, d)
    lines = (d / "weather.csv").read_text().splitlines()
    h = next(i for i, line in enumerate(lines) if line.startswith("timestamp,"))
    j = lines[h].split(",").index("SW_down_Wm2")
    for i in range(h + 1, len(lines)):
        cells = lines[i].split(",")
        cells[j] = f"{float(cells[j]) / 1000:.4f}"  # the logger wrote kW m⁻²
        lines[i] = ",".join(cells)
    (d / "weather.csv").write_text("\n".join(lines) + "\n")
    assert cli.main(["check", str(d / "run.toml"), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "column 'SW_down_Wm2': declared unit 'W/m2'" in err and "kW/m2" in err
    assert not (tmp_path / "out").exists()
