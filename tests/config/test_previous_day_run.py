"""``[model] spin_up = "previous_day"``: the fitted window, its spin-up day, and the errors.

On the embedded Payerne days (BSRN, 2016-06-23 and -24): the window is the second day, the
grid begins 24 h earlier, and the spin-up rows drive the model without being fitted.
"""

import numpy as np
import pandas as pd
import pytest

from invphys.build import load_run
from invphys.cli import main
from invphys.io import RunFileError

RUN = """
[site]
latitude = 46.815
longitude = 6.944
elevation = 491.0
timezone = "UTC"
[logs.bsrn]
format = "bsrn"
[model]
convection = "flat_plate"
wind_speed = 0.0
conduction = "soil_column"
spin_up = "previous_day"
time_step = "30min"
start = "2016-06-24T00:00:00Z"
end = "2016-06-24T12:00:00Z"
[[surfaces]]
material = "grass"
[surfaces.parameters.albedo]
[[sensors]]
name = "lwu"
kind = "longwave_up"
log = "bsrn"
column = "lwu"
"""


def _write(tmp_path, text):
    path = tmp_path / "run.toml"
    path.write_text(text)
    return path


def test_the_window_starts_after_a_day_of_spin_up(tmp_path):
    run = load_run(_write(tmp_path, RUN))
    t = pd.DatetimeIndex(run.time)
    assert t[0] == pd.Timestamp("2016-06-23T00:00Z")  # 24 h before [model] start
    assert t[-1] == pd.Timestamp("2016-06-24T12:00Z")
    n_spin = run.gaps["spin_up_steps"]
    assert n_spin == 48 and t[n_spin] == pd.Timestamp("2016-06-24T00:00Z")
    mask = run.observations["lwu"].mask
    assert not mask[:n_spin].any()  # the spin-up rows are not fitted
    assert mask[n_spin:].sum() == 25  # every step of the window is
    assert run.segments == ((0, len(t)),)
    # the default deep temperature: the mean air temperature of the window's first 3 h
    ta = run.drivers["air_temperature"][n_spin : n_spin + 6]
    assert run.surfaces[0].params["deep_temperature"].value == pytest.approx(np.mean(ta))


def test_without_start_the_window_begins_a_day_after_the_logs(tmp_path):
    text = RUN.replace('start = "2016-06-24T00:00:00Z"\n', "")
    run = load_run(_write(tmp_path, text))
    n_spin = run.gaps["spin_up_steps"]
    t = pd.DatetimeIndex(run.time)
    assert t[n_spin] - t[0] == pd.Timedelta("1D")
    assert not run.observations["lwu"].mask[:n_spin].any()


@pytest.mark.parametrize(
    ("start", "time_step", "key", "found"),
    [
        ("2016-06-23T12:00:00Z", "30min", '[model] spin_up = "previous_day"', "12.0 h before"),
        ("2016-06-24T00:00:00Z", "7min", "[model] time_step", "0 days 00:07:00"),
    ],
)
def test_too_little_spin_up_is_a_clear_error(tmp_path, capsys, start, time_step, key, found):
    text = RUN.replace("2016-06-24T00:00:00Z", start).replace('"30min"', f'"{time_step}"')
    path = _write(tmp_path, text)
    with pytest.raises(RunFileError) as info:
        load_run(path)
    msg = str(info.value)
    assert str(path) in msg and key in msg and found in msg
    assert "expected" in msg and "found" in msg
    assert main(["check", str(path)]) == 2  # the CLI: the message, exit status 2
    assert key in capsys.readouterr().err


def test_previous_day_needs_the_soil_column(tmp_path):
    text = RUN.replace('conduction = "soil_column"', 'conduction = "semi_infinite"')
    with pytest.raises(RunFileError, match="spin_up"):
        load_run(_write(tmp_path, text))
