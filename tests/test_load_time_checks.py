"""Load-time checks: the result folder, the data count, `invphys check`, stale temporaries.

Each runs before anything is computed or written: exit 2 and a message with the fix.
"""

from pathlib import Path

import pytest

from invphys import cli, load_run
from invphys.internal._errors import InputError
from invphys.workflow import check_output_folder

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "your-own-csv" / "run.toml"


@pytest.fixture(scope="module")
def run():
    return load_run(EXAMPLE)


def test_a_file_a_path_under_a_file_and_an_input_are_refused(tmp_path, run):
    f = tmp_path / "results.txt"
    f.write_text("not a folder\n")
    with pytest.raises(InputError, match=r"results\.txt is a file; give a folder with --out"):
        check_output_folder(f, run)
    with pytest.raises(InputError, match=r"results\.txt is a file, so no folder can be made"):
        check_output_folder(f / "a" / "b", run)
    with pytest.raises(InputError, match="is the run input file"):
        check_output_folder(EXAMPLE, run)
    with pytest.raises(InputError, match="is the log weather input file"):
        check_output_folder(EXAMPLE.parent / "weather.csv", run)
    assert f.read_text() == "not a folder\n"


def test_names_too_long_for_the_file_system(tmp_path):
    with pytest.raises(InputError, match="a name of 300 bytes .* allows 255"):
        check_output_folder(tmp_path / ("x" * 300))
    deep = tmp_path.joinpath(*["d" * 200] * 25)
    with pytest.raises(InputError, match="allows 4096"):
        check_output_folder(deep)


def test_a_new_folder_under_a_writable_one_is_fine(tmp_path, run):
    out = check_output_folder(tmp_path / "new" / "results", run)
    assert out == tmp_path / "new" / "results" and not out.exists()  # checked, not created


def test_the_command_exits_2_before_fitting(tmp_path, capsys):
    f = tmp_path / "out"
    f.write_text("")
    assert cli.main(["fit", str(EXAMPLE), "--out", str(f), "--no-mcmc", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "is a file; give a folder with --out" in err and "Traceback" not in err
    assert cli.main(["simulate", str(EXAMPLE), "--out", str(f / "sim"), "--quiet"]) == 2
    assert "so no folder can be made under it" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_too_few_observations_for_the_free_parameters_exit_2(tmp_path, capsys):
    """5 free parameters (albedo, thermal inertia, initial temperature, σ, ρ) and 4 usable
    5-minute steps: refused before the fit, naming the window and the count."""
    import shutil

    d = tmp_path / "run"
    shutil.copytree(EXAMPLE.parent, d)
    text = (d / "run.toml").read_text()
    assert 'time_step = "5min"' in text
    text = text.replace(
        'time_step = "5min"',
        'time_step = "5min"\nstart = "2015-12-31T17:00-07:00"\nend = "2015-12-31T17:15-07:00"',
    )
    (d / "run.toml").write_text(text)
    out = tmp_path / "out"
    assert cli.main(["fit", str(d / "run.toml"), "--out", str(out), "--no-mcmc", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "usable observation(s) (radiometer: " in err and "for 5 free parameters" in err
    assert "a fit needs more observations than parameters" in err and "Traceback" not in err
    assert not out.exists()


def test_invphys_check_says_what_a_fit_would_use_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "results"
    assert cli.main(["check", str(EXAMPLE), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "window: 2016-01-01 00:00:00+00:00 to 2016-01-01 23:50:00+00:00 (287 steps" in text
    assert "free parameters: albedo [fraction], thermal_inertia" in text
    assert "sigma_radiometer [K], rho_radiometer" in text
    assert "radiometer (285 usable, noise ar1)" in text  # 2 of 287 steps have no value
    assert "posterior: emcee, 4 × 32 walkers, 2000 steps; chain.h5: new" in text
    assert "every load-time check passed" in text
    assert not out.exists()
    f = tmp_path / "file"
    f.write_text("")
    assert cli.main(["check", str(EXAMPLE), "--out", str(f / "x")]) == 2
    assert "is a file, so no folder can be made under it" in capsys.readouterr().err


def test_temporaries_a_killed_run_left_are_removed_on_the_next_run(tmp_path):
    from invphys.workflow import _result_folder

    out = tmp_path / "out"
    (out / "figures").mkdir(parents=True)
    stale = [out / ".result.json.k2j4h1a0.tmp", out / "figures" / ".fit_x.png.abcd_123.tmp"]
    for p in stale:
        p.write_text("half")
    keep = [out / "notes.tmp", out / ".hidden", out / "result.json"]
    for p in keep:
        p.write_text("mine")
    _result_folder(out)
    assert not any(p.exists() for p in stale)
    assert all(p.read_text() == "mine" for p in keep)


@pytest.mark.parametrize("seed", ["-1", "4294967296"])
def test_seeds_outside_numpys_range_are_refused_at_load_time(tmp_path, capsys, seed):
    import shutil

    d = tmp_path / "run"
    shutil.copytree(EXAMPLE.parent, d)
    text = (d / "run.toml").read_text()
    assert "\nseed = 0" in text
    (d / "run.toml").write_text(text.replace("\nseed = 0", f"\nseed = {seed}"))
    assert cli.main(["check", str(d / "run.toml")]) == 2
    err = capsys.readouterr().err
    assert f"[mcmc] seed = {seed}: expected an integer in [0, 4294967295]" in err
    assert "run.toml, line " in err
    with pytest.raises(SystemExit) as e:  # the command line's --seed: argparse, status 2
        cli.main(["fit", str(EXAMPLE), "--seed", seed])
    assert e.value.code == 2
    assert "expected an integer in [0, 4294967295]" in capsys.readouterr().err


def test_deep_nesting_and_huge_run_files_are_refused_in_words(tmp_path, capsys):
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 5000 + "]" * 5000 + "\n")  # tomllib recursed to death
    assert cli.main(["check", str(deep)]) == 2
    assert "nested too deeply: expected at most 32 levels" in capsys.readouterr().err
    big = tmp_path / "big.toml"
    with big.open("wb") as f:
        f.truncate(17 * 2**20)  # sparse: no memory or disk spent
    assert cli.main(["check", str(big)]) == 2
    err = capsys.readouterr().err
    assert "too large to be a run file" in err and "17.0 MiB" in err


@pytest.mark.parametrize(
    ("old", "new", "expect"),
    [
        ("latitude = 37.70", "latitud = 37.70", 'line 19: [site] latitud: unknown key; the '
         'required key latitude is missing: expected latitude = a number; found latitud (did '
         'you mean "latitude"?)'),
        ('kind = "surface_temperature"', 'kinds = "surface_temperature"', '[[sensors]] #1 '
         '("radiometer") kinds: unknown key; the required key kind is missing'),
    ],
)  # fmt: skip
def test_a_misspelt_required_key_is_named_with_its_line(tmp_path, capsys, old, new, expect):
    import shutil

    d = tmp_path / "run"
    shutil.copytree(EXAMPLE.parent, d)
    text = (d / "run.toml").read_text()
    assert "\n" + old in text
    (d / "run.toml").write_text(text.replace("\n" + old, "\n" + new, 1))
    assert cli.main(["check", str(d / "run.toml")]) == 2
    assert expect in capsys.readouterr().err


def test_a_pickled_video_array_is_refused_naming_the_file_and_array(tmp_path):
    import numpy as np

    from invphys.io import read_video

    path = tmp_path / "stack.npz"
    obs = np.empty((2, 2, 2), dtype=object)
    obs[...] = 300.0
    np.savez(path, observation=obs, time=np.arange(2))
    with pytest.raises(InputError, match=r"stack\.npz: observation: expected a plain numeric"):
        read_video(path)


def _unix_log(tmp_path, factor):
    import numpy as np

    seconds = 1451606400 + 600 * np.arange(50)
    rows = [f"{int(s * factor)},{t:.2f}" for s, t in zip(seconds, np.linspace(-5, 5, 50))]
    path = tmp_path / "log.csv"
    path.write_text("t,T\n" + "\n".join(rows) + "\n")
    return path


def test_unix_times_in_milliseconds_are_named_as_such(tmp_path):
    from invphys.io import ColumnRequest, TimeError, read_log

    cols = {"air_temperature": ColumnRequest("T", "degC", "air_temperature")}
    ok = read_log(_unix_log(tmp_path, 1), time_column="t", time_format="unix", columns=cols)
    assert str(ok.time[0]) == "2016-01-01 00:00:00+00:00"
    with pytest.raises(TimeError) as e:
        read_log(_unix_log(tmp_path, 1000), time_column="t", time_format="unix", columns=cols)
    msg = str(e.value)
    assert "log.csv, line 2, column 't': unix time out of range" in msg
    assert "found 1451606400000" in msg and "look like milliseconds since 1970" in msg


def test_skip_lines_longer_than_the_file(tmp_path):
    from invphys.io import ColumnRequest, LogError, read_log

    cols = {"air_temperature": ColumnRequest("T", "degC", "air_temperature")}
    path = _unix_log(tmp_path, 1)
    with pytest.raises(LogError, match=r"skip_lines = 80 skips the whole file.*51 line"):
        read_log(path, time_column="t", time_format="unix", skip_lines=80, columns=cols)
