"""Run files with ``conduction = "soil_column"``, ``spin_up`` and ``albedo_model`` (issue 23).

The reflected-shortwave prediction is checked against Briegleb et al. (1986)'s form evaluated
with pvlib's solar position (an independent implementation of the sun's zenith).
"""

import numpy as np
import pandas as pd
import pvlib
import pytest

from invphys.build import build_problem, load_run
from invphys.config import read_spec
from invphys.io import InputError, RunFileError
from invphys.models.materials import get_material

RUN = """
[site]
latitude = 37.70
longitude = -105.92
elevation = 2317.0
timezone = "UTC"
[logs.surfrad]
format = "surfrad"
[model]
conduction = "soil_column"
spin_up = "cyclic"
time_step = "30min"
[[surfaces]]
material = "dry_soil"
albedo_model = "zenith"
[surfaces.parameters.albedo]
[surfaces.parameters.thermal_inertia_top]
[[sensors]]
name = "uw_ir"
kind = "longwave_up"
log = "surfrad"
column = "uw_ir"
[[sensors]]
name = "uw_solar"
kind = "reflected_shortwave"
log = "surfrad"
column = "uw_solar"
"""


def test_soil_column_parameters_and_defaults(tmp_path):
    (tmp_path / "run.toml").write_text(RUN)
    spec = read_spec(tmp_path / "run.toml")
    assert spec.model.spin_up == "cyclic"
    srf = spec.surfaces[0]
    assert srf.albedo_model == "zenith"
    p = srf.params
    soil = get_material("dry_soil")
    assert p["thermal_inertia"].value == pytest.approx(soil.thermal_inertia)
    assert p["thermal_inertia_top"].value == pytest.approx(soil.thermal_inertia)
    assert not p["thermal_inertia_top"].fixed  # listed as a table: free
    assert p["top_layer_thickness"].value == 0.02 and p["top_layer_thickness"].fixed
    for k in ("volumetric_heat_capacity_top", "volumetric_heat_capacity"):
        assert p[k].value == pytest.approx(soil.density * soil.specific_heat) and p[k].fixed
    assert "deep_temperature" in p and "interior_temperature_initial" not in p


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ('conduction = "soil_column"', 'conduction = "semi_infinite"', "spin_up"),
        ('albedo_model = "zenith"', 'albedo_model = "zenith"\ntilt = 30.0', "albedo_model"),
        ('albedo_model = "zenith"', 'albedo_model = "lambertian"', "albedo_model"),
        ('spin_up = "cyclic"', 'spin_up = "previous_week"', "spin_up"),
    ],
)
def test_errors_name_the_key_and_line(tmp_path, old, new, key):
    text = RUN.replace(old, new)
    (tmp_path / "run.toml").write_text(text)
    with pytest.raises(RunFileError, match=key) as info:
        read_spec(tmp_path / "run.toml")
    line = next(i for i, t in enumerate(text.splitlines(), 1) if t.startswith(key))
    assert f"line {line}" in str(info.value)


@pytest.mark.slow
def test_reflected_shortwave_follows_the_zenith_albedo(tmp_path):
    (tmp_path / "run.toml").write_text(RUN)
    run = load_run(tmp_path / "run.toml")
    problem = build_problem(run)
    values = {k: p.value for k, p in problem.physical_params.items()}
    a, b = run.longest_segment
    out = problem.scene.predict(values)
    sw = np.asarray(problem.scene.surfaces[0].drivers.shortwave)
    day = sw > 200.0
    times = pd.DatetimeIndex(run.time[a:b])
    zen = pvlib.solarposition.get_solarposition(times, 37.70, -105.92, 2317.0)["zenith"]
    mu = np.cos(np.radians(np.asarray(zen)))
    expected = values["albedo"] * 1.4 / (1.0 + 0.8 * np.clip(mu, 0.0, 1.0)) * sw
    # invphys' default sun is Spencer's series (about 0.01 rad from pvlib's SPA)
    np.testing.assert_allclose(np.asarray(out["uw_solar"])[day], expected[day], rtol=3e-3)
    assert np.isfinite(np.asarray(out["uw_ir"])).all()


PLATE = """
[[sensors]]
name = "g"
kind = "ground_heat_flux"
log = "surfrad"
column = "uw_solar"
depth = 0.05
"""


def test_ground_heat_flux_depth(tmp_path):
    (tmp_path / "run.toml").write_text(RUN + PLATE)
    spec = read_spec(tmp_path / "run.toml")
    g = next(d.sensor for d in spec.sensors if d.sensor.name == "g")
    assert g.kind == "ground_heat_flux" and g.depth == 0.05
    assert spec.settings["sensors"][2]["depth"] == 0.05
    assert "depth" not in spec.settings["sensors"][0]


@pytest.mark.parametrize(
    ("old", "new", "found"),
    [
        ('conduction = "soil_column"\nspin_up = "cyclic"', 'conduction = "semi_infinite"', "semi"),
        ('kind = "ground_heat_flux"', 'kind = "sensible_heat_flux"', "sensible_heat_flux"),
        ("depth = 0.05", "depth = -0.05", "-0.05"),
    ],
)
def test_ground_heat_flux_depth_errors(tmp_path, old, new, found):
    text = (RUN + PLATE).replace(old, new).replace('albedo_model = "zenith"\n', "")
    (tmp_path / "run.toml").write_text(text)
    with pytest.raises(InputError, match="depth") as info:
        read_spec(tmp_path / "run.toml")
    assert found in str(info.value)
    line = next(i for i, t in enumerate(text.splitlines(), 1) if t.startswith("depth"))
    assert f"line {line}" in str(info.value)
