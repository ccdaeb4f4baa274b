"""invphys batch on a real dask.distributed LocalCluster with two workers (no mocks)."""

import shutil
from pathlib import Path

import pandas as pd
import pytest

pytest.importorskip("dask.distributed")

from invphys import cli, load_run  # noqa: E402
from invphys.batch import format_table, result_folder_names, run_batch, up_to_date  # noqa: E402

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "your-own-csv"


def _runs(tmp_path):
    paths = []
    for name, edit in (
        ("site_a", None),
        ("site_b", ('time_step = "5min"', 'time_step = "10min"')),
        ("broken", ('column = "T_air_C"', 'column = "T_air_degC"')),
    ):
        d = tmp_path / name
        shutil.copytree(EXAMPLE, d)
        if edit:
            p = d / "run.toml"
            text = p.read_text()
            assert edit[0] in text
            p.write_text(text.replace(edit[0], edit[1]))
        paths.append(d / "run.toml")
    return paths


@pytest.mark.slow
def test_batch_with_broken_log_and_resume(tmp_path):
    paths = _runs(tmp_path)
    out = tmp_path / "batch"
    rows = run_batch(paths, out, workers=2, mcmc=False, progress=False)
    status = {Path(r.run).parent.name: r for r in rows}
    assert status["site_a"].status == "ok" and status["site_b"].status == "ok"
    assert status["broken"].status == "failed"
    assert "T_air_degC" in status["broken"].message  # the message names the bad column
    for name in ("site_a", "site_b"):
        folder = Path(status[name].folder)
        assert (folder / "result.json").is_file() and (folder / "report.html").is_file()
        assert "albedo=" in status[name].estimates
    # a best-fit-only result is not up to date for a run that asks for a posterior
    run_a = load_run(paths[0])
    folder_a = Path(status["site_a"].folder)
    assert up_to_date(run_a, folder_a, mcmc=False)
    assert not up_to_date(run_a, folder_a, mcmc=True)
    assert not up_to_date(run_a, folder_a)  # the example's [mcmc] enabled = true
    table = pd.read_csv(out / "batch.csv")
    assert len(table) == 3 and set(table["status"]) == {"ok", "failed"}
    print(format_table(rows))

    # resumed batch: the good runs are up to date and skipped, the broken one fails again
    again = run_batch(paths, out, workers=2, mcmc=False, progress=False)
    st = {Path(r.run).parent.name: r.status for r in again}
    assert st == {"site_a": "skipped", "site_b": "skipped", "broken": "failed"}

    # a changed input is not up to date any more
    log = tmp_path / "site_a" / "surface.csv"
    log.write_text(log.read_text() + "\n")
    third = run_batch(paths[:1], out, workers=2, mcmc=False, progress=False)
    assert third[0].status == "ok"


@pytest.mark.slow
def test_cli_batch_with_a_failed_run_exits_1(tmp_path, capsys):
    broken = _runs(tmp_path)[2]
    argv = ["batch", str(broken), "--out", str(tmp_path / "b"), "--no-mcmc", "--workers", "1"]
    assert cli.main([*argv, "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "1 of 1 run(s) failed" in err and "batch.csv" in err and "Traceback" not in err
    assert (tmp_path / "b" / "batch.csv").is_file()


def test_folder_names_are_distinct():
    names = result_folder_names([Path("a/run.toml"), Path("b/run.toml"), Path("c/other.toml")])
    assert names == ["a_run", "b_run", "other"]


def test_no_runs_is_an_error(tmp_path):
    with pytest.raises(ValueError, match="no run files"):
        run_batch([], tmp_path)
    with pytest.raises(FileNotFoundError, match="nope.toml"):
        run_batch([tmp_path / "nope.toml"], tmp_path)


def test_cli_batch_without_runs_exits_2(tmp_path, capsys):
    from invphys.cli import main

    assert main(["batch", "--glob", str(tmp_path / "*.toml"), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "give run files" in err and "Traceback" not in err


VIDEO_RUN = (Path(__file__).parent / "data" / "video_run.toml").read_text().format(video="stack.nc")


@pytest.mark.slow
def test_tiled_video_matches_single_process(tmp_path):
    """fit-pixels split into row tiles on a two-worker LocalCluster == one process, to 1e-8."""
    import numpy as np

    from invphys import load_run
    from invphys.batch import fit_pixels_tiled, tile_rows
    from invphys.build import fit_run_pixels
    from invphys.synthetic import synthetic_video, write_video

    assert tile_rows(7, 3) == [(0, 2), (2, 5), (5, 7)]
    video = synthetic_video(ny=6, nx=4, n_steps=144, time_step=600.0, seed=3)
    (tmp_path / "run.toml").write_text(VIDEO_RUN)
    write_video(tmp_path / "stack.nc", video.time, video.values - 273.15, unit="degC")
    single = fit_run_pixels(load_run(tmp_path / "run.toml"), chunk_size=64)
    tiled = fit_pixels_tiled(tmp_path / "run.toml", tiles=3, workers=2, chunk_size=64)
    np.testing.assert_array_equal(tiled.status, single.status)
    np.testing.assert_array_equal(tiled.n_valid, single.n_valid)
    for name in single.free:
        a, b = np.asarray(tiled.values[name]), np.asarray(single.values[name])
        ok = np.isfinite(b)
        assert ok.sum() >= 18
        np.testing.assert_allclose(a[ok], b[ok], rtol=1e-8, atol=0)
        np.testing.assert_allclose(
            np.asarray(tiled.stderr[name])[ok], np.asarray(single.stderr[name])[ok], rtol=1e-6
        )
