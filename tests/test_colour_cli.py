"""`invphys body-colour` and `invphys fit-pixels` on a colour stack, end to end.

A real run file on the embedded SURFRAD day (its logged direct-normal and diffuse irradiance,
the sun from the site and time) with a colour sensor: a pinhole camera north of a tilted,
south-facing surface of two labelled materials. The stack is rendered from known values
through the run's own geometry (invphys.build.colour_run_inputs), with noise, and stored as
16-bit integers; the commands must recover the body colours and the shared roughness.
"""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from invphys import cli
from invphys.build import colour_run_inputs, load_run
from invphys.fit._colour import render_colour_stack
from invphys.models.colour import angular_error_deg

RUN = (Path(__file__).parent / "data" / "video_run.toml").read_text()
ILLUM = (0.0030, 0.0030, 0.0027)
SENSOR = """
[[sensors]]
name = "cam"
kind = "rgb"
video = "stack.npz"
labels = "labels.npy"
view_zenith = 20.0
view_azimuth = 0.0
focal_length = 25.0
illuminant_colour = [0.0030, 0.0030, 0.0027]
sigma = 0.002
"""
TRUTH = {  # regions 1 and 2
    "reflectance_r": (0.40, 0.20),
    "reflectance_g": (0.35, 0.30),
    "reflectance_b": (0.25, 0.10),
    "specular_reflectance": (0.06, 0.08),
    "roughness": (0.12, 0.20),
}


def _run_text(extra_model: str = "") -> str:
    head = RUN[: RUN.index("[[sensors]]")]
    head = head.replace('time_step = "10min"', f'time_step = "30min"{extra_model}')
    head = head.replace('name = "wall"\n', 'name = "wall"\ntilt = 20.0\nazimuth = 180.0\n')
    return head + SENSOR


def _write_stack(folder: Path, values: np.ndarray, time) -> None:
    iso = np.array([t.strftime("%Y-%m-%dT%H:%M:%SZ") for t in time])
    np.savez(folder / "stack.npz", observation=values, time=iso)


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    d = tmp_path_factory.mktemp("colour_run")
    (d / "run.toml").write_text(_run_text())
    ny, nx = 6, 8
    labels = np.ones((ny, nx), np.int64)
    labels[:, nx // 2 :] = 2
    np.save(d / "labels.npy", labels)
    _write_stack(d, np.zeros((1, ny, nx, 3), np.uint16), pd.DatetimeIndex(["2000-01-01"]))
    grid = load_run(d / "run.toml").time  # the run's model steps: the frames' times
    _write_stack(d, np.zeros((len(grid), ny, nx, 3), np.uint16), grid)
    run = load_run(d / "run.toml")
    inp = colour_run_inputs(run)
    truth = {k: np.asarray(v)[labels - 1] for k, v in TRUTH.items()}
    geo = {k: inp[k] for k in ("to_sun", "direct_normal", "diffuse", "normal", "to_viewer")}
    img = render_colour_stack(truth, illuminant_colour=ILLUM, **geo)
    rng = np.random.default_rng(7)
    a, b = run.longest_segment
    full = np.zeros((len(grid), ny, nx, 3))
    full[a:b] = img + rng.normal(0.0, 0.002, img.shape)
    _write_stack(d, np.round(np.clip(full, 0, 1) * 65535).astype(np.uint16), grid)
    return d, img


def test_body_colour_command_writes_the_table(scene, capsys):
    d, _ = scene
    out = d / "bc"
    assert cli.main(["body-colour", str(d / "run.toml"), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "| region | method | C_b (R, G, B) | σ₂/σ₁ | σ₃/σ₁ |" in printed
    rows = pd.read_csv(out / "body_colour.csv")
    assert sorted(set(rows["region"])) == [1, 2] and set(rows["method"]) == {"svd", "robust"}
    rob = rows[rows["method"] == "robust"].set_index("region")
    for j, region in enumerate((1, 2)):
        cb = np.array([TRUTH[f"reflectance_{c}"][j] * ILLUM[i] for i, c in enumerate("rgb")])
        err = float(angular_error_deg(rob.loc[region, ["r", "g", "b"]].to_numpy(float), cb))
        assert err <= 0.5, (region, err)
    assert (rows["ratio_31"] < 0.02).all()


@pytest.mark.slow
def test_fit_pixels_on_a_colour_stack(scene, capsys):
    d, img = scene
    out = d / "maps"
    assert (
        cli.main(["fit-pixels", str(d / "run.toml"), "--out", str(out), "--chunk-size", "64"]) == 0
    )
    printed = capsys.readouterr().out
    assert "colour pixels" in printed and "region 1: roughness" in printed
    with xr.open_dataset(out / "maps.nc") as ds:
        for k in TRUTH:
            assert k in ds and f"{k}_stderr" in ds and f"region_{k}" in ds
        assert {"status", "n_dark", "n_saturated", "n_valid"} <= set(ds.variables)
        assert ds.attrs["brdf"] == "ward" and int(ds["n_dark"].max()) > 0  # the night
        for j in range(2):
            for k, v in TRUTH.items():
                z = (float(ds[f"region_{k}"][j]) - v[j]) / float(ds[f"region_{k}_stderr"][j])
                assert abs(z) < 4.0, (k, j, float(ds[f"region_{k}"][j]), v[j])
    regions = pd.read_csv(out / "regions.csv")
    assert regions["region"].tolist() == [1, 2] and (regions["status"] == 0).all()


def test_bad_colour_inputs_exit_2_and_write_nothing(scene, tmp_path, capsys):
    d, _ = scene
    for name in ("stack.npz",):
        (tmp_path / name).write_bytes((d / name).read_bytes())
    np.save(tmp_path / "labels.npy", np.ones((3, 3), np.int64))  # wrong shape
    (tmp_path / "run.toml").write_text(_run_text())
    out = tmp_path / "out"
    assert cli.main(["body-colour", str(tmp_path / "run.toml"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "labels.npy" in err and "(6, 8)" in err and "Traceback" not in err
    assert not out.exists()
    (tmp_path / "run.toml").write_text(_run_text().replace("focal_length", "focal_lenght"))
    assert cli.main(["fit-pixels", str(tmp_path / "run.toml"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "focal_lenght" in err and "focal_length" in err and "line" in err
    assert not out.exists()


def test_erbs_and_dirint_split_a_logged_global_shortwave(scene):
    d, _ = scene
    for model in ("erbs", "dirint"):
        (d / f"{model}.toml").write_text(_run_text(f'\nincoming_radiation = "{model}"'))
        run = load_run(d / f"{model}.toml")
        inp = colour_run_inputs(run)
        cosz = np.clip(inp["to_sun"][:, 2], 0.0, None)
        a, b = run.longest_segment
        ghi = np.clip(run.bridged_drivers()["shortwave_down"][a:b], 0.0, None)
        day = cosz > 0.1
        # the decomposition closes: beam on the horizontal plus diffuse is the global
        np.testing.assert_allclose(
            (inp["direct_normal"] * cosz + inp["diffuse"])[day], ghi[day], atol=1.0
        )
        # and agrees with the station's own measured split within broad bounds (clear day)
        measured = run.bridged_drivers()["shortwave_direct_normal"][a:b]
        rel = np.median(np.abs(inp["direct_normal"][day] - measured[day]) / measured[day])
        assert rel < 0.25, (model, rel)


def test_check_describes_the_stack_and_fit_points_to_fit_pixels(scene, capsys):
    d, _ = scene
    assert cli.main(["check", str(d / "run.toml"), "--out", str(d / "chk")]) == 0
    out = capsys.readouterr().out
    assert "colour stack:" in out and "2 labelled regions" in out and "colour model: ward" in out
    assert cli.main(["fit", str(d / "run.toml"), "--out", str(d / "fit"), "--no-mcmc"]) == 2
    assert "invphys fit-pixels" in capsys.readouterr().err
    assert not (d / "fit").exists()
