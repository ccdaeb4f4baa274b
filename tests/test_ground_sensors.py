"""Issue 23: flux sensors (H, LE, G, R_n) and a sensor offset fitted under a prior.

Synthetic data: the project's forward model on the real SURFRAD Alamosa day's weather
(examples/your-own-csv/weather.csv, at 30-minute steps) with ``convection = "monin_obukhov"``
and the latent heat on, at known parameters (``TRUTH``), plus Gaussian noise. The tests
check what must hold whatever the code computes: the closure R_n = H + LE + G of the
predicted fluxes (energy conservation), that intervals cover the truth, and that eddy-
covariance H and LE beside LW↑ narrow the convection parameters' intervals.
"""

import math
import shutil
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pandas as pd
import pytest

from invphys.build import build_problem, load_run
from invphys.config import read_spec
from invphys.fit import Normal, Observation, Problem
from invphys.fit._problem import fit_problem
from invphys.io import RunFileError

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "your-own-csv"
TRUTH = {"roughness_length": 0.03, "moisture_availability": 0.15, "thermal_inertia": 900.0}
SIGMA = {"lw": 1.5, "h": 15.0, "le": 12.0, "g": 10.0, "rn": 8.0}

RUN = """
[site]
latitude = 37.70
longitude = -105.92
elevation = 2317.0
timezone = "America/Denver"

[logs.weather]
path = "weather.csv"
time_column = "timestamp"
[logs.weather.columns]
air_temperature   = {{ column = "T_air_C",     unit = "degC" }}
relative_humidity = {{ column = "RH_pct",      unit = "%" }}
pressure          = {{ column = "P_hPa",       unit = "hPa" }}
wind_speed        = {{ column = "wind_ms",     unit = "m/s" }}
shortwave_down    = {{ column = "SW_down_Wm2", unit = "W/m2" }}
longwave_down     = {{ column = "LW_down_Wm2", unit = "W/m2" }}

[logs.flux]
path = "flux.csv"
time_column = "timestamp"

[model]
convection = "monin_obukhov"
measurement_height = 10.0
conduction = "semi_infinite"
latent_heat = true
time_step = "30min"

[[surfaces]]
name = "ground"
material = "dry_soil"
[surfaces.parameters]
albedo = 0.25
emissivity = 0.96
kb_inverse = 2.3
[surfaces.parameters.roughness_length]
lower = 0.001
upper = 0.3
[surfaces.parameters.moisture_availability]
[surfaces.parameters.thermal_inertia]
lower = 200.0
upper = 3000.0
{sensors}
"""

SENSOR = """
[[sensors]]
name = "{name}"
kind = "{kind}"
log = "flux"
column = "{name}"
unit = "W/m2"
surface = "ground"
noise = {{ model = "white", sigma = {sigma} }}
{calibration}
"""

KINDS = {
    "lw": "longwave_up",
    "h": "sensible_heat_flux",
    "le": "latent_heat_flux",
    "g": "ground_heat_flux",
    "rn": "net_radiation",
}


def _sensors(names, calibration=""):
    return "".join(
        SENSOR.format(
            name=n,
            kind=KINDS[n],
            sigma=SIGMA[n],
            calibration=calibration if n == "lw" else "",
        )
        for n in names
    )


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    """weather.csv and a placeholder flux.csv (every column 0 at every weather time)."""
    d = tmp_path_factory.mktemp("ground")
    shutil.copy(EXAMPLE / "weather.csv", d / "weather.csv")
    w = pd.read_csv(d / "weather.csv", comment="#")
    flux = pd.DataFrame({"timestamp": w["timestamp"], **{n: 0.0 for n in KINDS}})
    flux["lw"] = 300.0  # inside the longwave range check
    flux.to_csv(d / "flux.csv", index=False)
    return d


def _problem(folder: Path, names, calibration="", tag="run"):
    path = folder / f"{tag}.toml"
    path.write_text(RUN.format(sensors=_sensors(names, calibration)))
    return build_problem(load_run(path))


def _synthetic(problem: Problem, truth, seed=3, offset=0.0):
    """The problem with its observations replaced by predictions at ``truth`` + noise."""
    values = {k: jnp.asarray(p.value) for k, p in problem.params.items()}
    values.update({k: jnp.asarray(v) for k, v in truth.items()})
    pred = problem.predict(values)
    rng = np.random.default_rng(seed)
    obs = []
    for o in problem.observations:
        y = np.asarray(pred[o.name]) + SIGMA[o.name] * rng.standard_normal(o.values.size)
        if o.name == "lw":
            y = y + offset
        obs.append(Observation(o.name, y, unit=o.unit, noise="white", sigma=SIGMA[o.name]))
    scales = {o.name: SIGMA[o.name] for o in obs}  # residuals in units of each sensor's σ
    new = Problem(problem.predict, problem.physical_params, obs, scales=scales, scene=problem.scene)
    return new, pred


def test_flux_predictions_close_the_energy_budget(folder):
    problem = _problem(folder, list(KINDS), tag="all")
    values = {k: jnp.asarray(p.value) for k, p in problem.params.items()}
    values.update({k: jnp.asarray(v) for k, v in TRUTH.items()})
    pred = {k: np.asarray(v) for k, v in problem.predict(values).items()}
    # R_n = H + LE + G: the balance the model solves (no surface heat capacity here)
    np.testing.assert_allclose(pred["rn"], pred["h"] + pred["le"] + pred["g"], atol=1e-6)
    assert pred["h"].max() > 50.0 and pred["le"].max() > 5.0  # a sunny day's fluxes
    assert pred["rn"].min() < 0.0 < pred["rn"].max()  # night loss, day gain


@pytest.mark.slow
def test_eddy_covariance_narrows_the_convection_parameters(folder):
    alone, _ = _synthetic(_problem(folder, ["lw"], tag="lw"), TRUTH)
    fused, _ = _synthetic(_problem(folder, ["lw", "h", "le"], tag="fused"), TRUTH)
    fit_a = fit_problem(alone, rounds=0).result
    fit_f = fit_problem(fused, rounds=0).result
    for name in ("roughness_length", "moisture_availability"):
        se_a, se_f = fit_a.stderr[name], fit_f.stderr[name]
        print(
            f"{name}: se LW alone {se_a:.4g}, fused {se_f:.4g} (x{se_a / se_f:.1f}); "
            f"fused {fit_f.values[name]:.4g}, truth {TRUTH[name]:.4g}"
        )
        assert se_a >= 3.0 * se_f, (name, se_a, se_f)
        assert abs(fit_f.values[name] - TRUTH[name]) < 3.0 * se_f, (name, fit_f.values[name])


@pytest.mark.slow
def test_fitted_offset_has_the_instruments_prior_and_covers_the_truth(folder):
    cal = 'calibration = { offset = "fit", offset_sd = 3.0 }'
    base = _problem(folder, ["lw", "h", "le"], calibration=cal, tag="offset")
    p = base.physical_params["lw.offset"]
    assert isinstance(p.prior, Normal) and (p.prior.mean, p.prior.sd) == (0.0, 3.0)
    assert not p.fixed and p.value == 0.0
    problem, _ = _synthetic(base, TRUTH, offset=4.0)
    fit = fit_problem(problem, rounds=0, use_priors=True).result
    est, se = fit.values["lw.offset"], fit.stderr["lw.offset"]
    print(f"lw.offset: {est:.3g} ± {se:.3g} W m-2 (truth 4, prior sd 3)")
    assert se < 3.0  # the data add to the prior
    assert abs(est - 4.0) < 3.0 * se, (est, se)
    # the MAP estimate is pulled towards the prior mean 0, never past the truth
    assert est < 4.0 + 3.0 * se


def test_fitted_offset_needs_the_instruments_accuracy(folder):
    text = RUN.format(sensors=_sensors(["lw"], 'calibration = { offset = "fit" }'))
    (folder / "bad.toml").write_text(text)
    with pytest.raises(RunFileError, match="offset_sd"):
        read_spec(folder / "bad.toml")


def test_monin_obukhov_parameters_and_measurement_height_reach_the_model(folder):
    path = folder / "mo.toml"
    path.write_text(RUN.format(sensors=_sensors(["lw"])))
    run = load_run(path)
    p = run.surfaces[0].params
    assert p["kb_inverse"].fixed and p["kb_inverse"].value == pytest.approx(2.3)
    assert not p["roughness_length"].fixed
    model = build_problem(run).scene.surfaces[0].model
    assert model.convection_component.measurement_height == 10.0
    assert math.isclose(model.measurement_height, 10.0)


def test_offset_variant_takes_the_run_files_accuracy():
    from types import SimpleNamespace

    from invphys.config._objects import Calibration
    from invphys.report._adequacy import STATED_ACCURACY, offset_accuracy

    sensors = [
        SimpleNamespace(name="a", kind="longwave_up", calibration=Calibration(1, 0, None, None)),
        SimpleNamespace(
            name="b", kind="longwave_up", calibration=Calibration(1, 0, None, None, offset_sd=7.0)
        ),
        SimpleNamespace(
            name="c",
            kind="longwave_up",
            calibration=Calibration(1, 0, None, None, offset_sd=3.0, offset_fit=True),
        ),
    ]
    # the stated accuracy where the run file gives it; no variant for a fitted offset
    assert offset_accuracy(sensors) == {"a": STATED_ACCURACY["longwave_up"], "b": 7.0}
