"""Every validated run-file setting is used: [fit] method/loss/f_scale and
[mcmc] sampler/moves reach the solver and the sampler, and result.json records them.

The data are synthetic: the project's forward model (``simulate_run``) on the real
SURFRAD Alamosa day's weather log (examples/your-own-csv/weather.csv) at 30-minute steps,
with known albedo and interior temperature (``TRUTH``), white noise of ``SIGMA`` and three
+8 K outliers. Each test writes a run file into a temporary folder and fits it with
:func:`invphys.workflow.fit_run`.
"""

import json
import shutil
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pandas as pd
import pytest

from invphys import load_run
from invphys.fit import Observation, Param, Problem
from invphys.fit._least_squares import METHODS
from invphys.fit._problem import fit_problem
from invphys.workflow import fit_run, simulate_run

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "your-own-csv"
TRUTH = {"albedo": 0.3, "interior_temperature": 270.0}
SIGMA = 0.3  # K, white noise
OUTLIERS = (20, 26, 30)  # steps with +8 K added (night: they pull T_interior up)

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

[logs.surface]
path = "surface.csv"
time_column = "time"

[model]
incoming_radiation = "measured"
sky_longwave = "measured"
convection = "simple"
conduction = "r_value"
time_step = "30min"

[[surfaces]]
name = "ground"
material = "dry_soil"

[surfaces.parameters]
emissivity = 0.96
r_value = 0.3
[surfaces.parameters.albedo]
lower = 0.05
upper = 0.6
[surfaces.parameters.interior_temperature]
value = 265.0
lower = 240.0
upper = 290.0

[[sensors]]
name = "radiometer"
kind = "surface_temperature"
log = "surface"
column = "surface_temp_C"
unit = "degC"
surface = "ground"
noise = {{ model = "white", sigma = "fit" }}
{extra_sensor}
[fit]
{fit}

[mcmc]
{mcmc}
"""

SECOND_SENSOR = """
[[sensors]]
name = "logger"
kind = "surface_temperature"
log = "surface"
column = "surface_temp_C"
unit = "degC"
surface = "ground"
noise = { model = "white", sigma = "fit" }
"""


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    """weather.csv and a synthetic surface.csv generated with TRUTH."""
    d = tmp_path_factory.mktemp("live")
    shutil.copy(EXAMPLE / "weather.csv", d / "weather.csv")
    # a placeholder log (two valid values) so that the run loads for the simulation
    (d / "surface.csv").write_text(
        "time,surface_temp_C\n2016-01-01T00:00+00:00,0\n2016-01-02T00:00+00:00,0\n"
    )
    (d / "run.toml").write_text(RUN.format(extra_sensor="", fit="", mcmc=""))
    sim = pd.read_csv(
        simulate_run(load_run(d / "run.toml"), d / "sim", values=TRUTH),
        index_col=0,
        parse_dates=True,
    )
    y = sim["predicted_radiometer"].to_numpy() - 273.15
    y = y + SIGMA * np.random.default_rng(1).standard_normal(y.size)
    y[list(OUTLIERS)] += 8.0
    lines = ["time,surface_temp_C"] + [
        f"{t.isoformat()},{v:.4f}" for t, v in zip(sim.index, y, strict=True)
    ]
    (d / "surface.csv").write_text("\n".join(lines) + "\n")
    return d


_CACHE: dict[str, object] = {}

# The tests share ``folder`` and these fit_run outcomes (each fit_run compiles the model
# afresh, 20-50 s on 2 cores); pyproject.toml's ``--dist loadfile`` keeps this file on one
# xdist worker, so no fit runs twice.


def _fit(folder: Path, name: str, *, fit: str = "", mcmc: str = "", do_mcmc: bool = False):
    """fit_run of the run file with these [fit] / [mcmc] lines (cached per name)."""
    if name not in _CACHE:
        path = folder / f"{name}.toml"
        path.write_text(RUN.format(extra_sensor="", fit=fit, mcmc=mcmc))
        _CACHE[name] = fit_run(load_run(path), folder / name, mcmc=do_mcmc, progress=False)
    return _CACHE[name]


def _saved(outcome) -> dict:
    return json.loads((outcome.folder / "result.json").read_text())


def _value(result: dict, name: str) -> float:
    return result["parameters"][name]["value"]


# ------------------------------------------------------------------------------ [fit]
@pytest.mark.slow
def test_robust_loss_reaches_the_fit(folder):
    lin = _saved(_fit(folder, "linear"))
    cau = _saved(_fit(folder, "cauchy", fit='loss = "cauchy"\nf_scale = 0.5'))
    assert lin["fit"]["loss"] == "linear" and lin["fit"]["f_scale"] == 1.0
    assert cau["fit"]["loss"] == "cauchy" and cau["fit"]["f_scale"] == 0.5
    assert cau["fit"]["converged"] and lin["fit"]["converged"]
    for name, tol in (("albedo", 0.01), ("interior_temperature", 0.5)):
        err_lin = abs(_value(lin, name) - TRUTH[name])
        err_cau = abs(_value(cau, name) - TRUTH[name])
        print(f"{name}: linear {_value(lin, name):.5g}, cauchy {_value(cau, name):.5g}")
        # the outliers pull the linear fit away; the Cauchy loss discounts them
        assert err_cau < tol < err_lin
    # the robust fit is (near) the linear fit of the data without the outliers
    clean = load_run(folder / "cauchy.toml").problem
    o = clean.observations[0]
    mask = o.mask.copy()
    mask[list(OUTLIERS)] = False
    clean = Problem(
        clean.predict,
        clean.physical_params,
        [Observation(o.name, np.where(mask, o.values, np.nan), unit=o.unit, noise="white")],
    )
    # white least squares (rounds=0): the whitened round of fit_problem divides the rows of
    # this single white sensor by one constant, which moves neither the minimum nor the values
    ref = fit_problem(clean, rounds=0).values
    assert _value(cau, "albedo") == pytest.approx(ref["albedo"], abs=3e-3)
    assert _value(cau, "interior_temperature") == pytest.approx(
        ref["interior_temperature"], abs=0.2
    )
    assert "cauchy loss" in (folder / "cauchy" / "report.md").read_text()


@pytest.mark.slow
def test_method_reaches_the_fit(folder):
    """[fit] method = "dogleg" (in the emcee runs' files, whose best fit starts the chains)
    gives the best fit of the default Levenberg-Marquardt run."""
    lm = _saved(_fit(folder, "linear"))
    dog = _saved(_emcee(folder, "de"))
    assert lm["fit"]["method"] == "lm" and dog["fit"]["method"] == "dogleg"
    assert dog["fit"]["converged"]
    for name in TRUTH:
        assert dog["parameters"][name]["source"] == "posterior"
        assert dog["parameters"][name]["best_fit"] == pytest.approx(_value(lm, name), rel=1e-6)


@pytest.mark.slow
def test_fit_settings_reach_the_fusion_refits(folder, monkeypatch):
    """The per-sensor refits of sensor_contributions get method, loss and f_scale too."""
    import invphys.fit._fusion as fusion

    seen = {}

    class Stop(Exception):
        pass

    def spy(problem, **kwargs):
        seen.update(kwargs)
        raise Stop

    monkeypatch.setattr(fusion, "sensor_contributions", spy)
    path = folder / "two_sensors.toml"
    path.write_text(
        RUN.format(
            extra_sensor=SECOND_SENSOR,
            fit='method = "dogleg"\nloss = "huber"\nf_scale = 2.0\nmax_steps = 500',
            mcmc="",
        )
    )
    with pytest.raises(Stop):
        fit_run(load_run(path), folder / "two", mcmc=False, progress=False)
    assert seen["method"] == "dogleg" and seen["loss"] == "huber"
    assert seen["f_scale"] == 2.0 and seen["max_steps"] == 500


_SLOW_METHODS = ("lm", "indirect_lm", "lbfgsb")  # over 20 s each on a 2-core machine


@pytest.mark.parametrize(
    "method",
    [pytest.param(m, marks=pytest.mark.slow) if m in _SLOW_METHODS else m for m in METHODS],
)
def test_every_method_fits_a_problem_with_a_robust_loss(method):
    """fit_problem (two-step GLS) with each solver, linear and Cauchy loss: a straight
    line with white noise and two gross outliers; truth slope 2, intercept 1. (White noise:
    the second round starts at the first round's optimum, where lbfgsb's gradient
    tolerance, relative to the starting gradient, used to be out of reach.)"""
    t = np.linspace(0.0, 1.0, 60)
    rng = np.random.default_rng(3)
    y = 1.0 + 2.0 * t + 0.05 * rng.standard_normal(t.size)
    y[[10, 40]] += 3.0
    tj = jnp.asarray(t)

    def predict(v):
        return {"y": v["a"] + v["b"] * tj}

    params = {"a": Param(0.0, lower=-10.0, upper=10.0), "b": Param(0.5)}
    prob = Problem(predict, params, [Observation("y", y, noise="white")])
    lin = fit_problem(prob, method=method, max_steps=5000)
    rob = fit_problem(prob, method=method, loss="cauchy", f_scale=1.0, max_steps=5000)
    assert rob.result.method == method and rob.result.loss == "cauchy"
    assert rob.result.converged, rob.result.message
    assert lin.result.converged, lin.result.message
    # least squares on the line without the outliers (numpy), the robust fit's target
    keep = np.ones(t.size, bool)
    keep[[10, 40]] = False
    b_ref, a_ref = np.polyfit(t[keep], y[keep], 1)
    assert rob.values["a"] == pytest.approx(a_ref, abs=0.02)
    assert rob.values["b"] == pytest.approx(b_ref, abs=0.04)
    assert abs(lin.values["a"] - a_ref) > 0.05  # the outliers do move the linear fit


# ----------------------------------------------------------------------------- [mcmc]
MCMC = "walkers = 8\nsteps = {steps}\nensembles = 2\nseed = 3\n"


def _emcee(folder: Path, moves: str):
    """The emcee run with these moves ("de": the default, no ``moves`` line). Both runs'
    best fits use [fit] method = "dogleg" (test_method_reaches_the_fit reads it), so the
    chains of the two start at one point."""
    return _fit(
        folder,
        f"emcee_{moves}",
        fit='method = "dogleg"',
        mcmc=MCMC.format(steps=600) + ("" if moves == "de" else f'moves = "{moves}"'),
        do_mcmc=True,
    )


@pytest.mark.slow
def test_moves_reach_the_sampler(folder):
    de = _emcee(folder, "de")
    st = _emcee(folder, "stretch")
    assert _saved(de)["mcmc"]["sampler"] == "emcee" and _saved(de)["mcmc"]["moves"] == "de"
    assert _saved(st)["mcmc"]["moves"] == "stretch"
    assert de.posterior.settings["moves"] == "de" and st.posterior.settings["moves"] == "stretch"
    # same seed, same start: only the move differs, so the chains differ
    assert de.posterior.chain.shape == st.posterior.chain.shape
    assert not np.allclose(de.posterior.chain[-1], st.posterior.chain[-1])
    assert (de.folder / "chain.h5").exists()


@pytest.mark.slow
def test_nuts_sampler(folder):
    emc = _emcee(folder, "de")
    nuts = _fit(
        folder,
        "nuts",
        mcmc=MCMC.format(steps=500) + 'sampler = "nuts"\nburn = 200\nthin = 2',
        do_mcmc=True,
    )
    r = _saved(nuts)
    m = r["mcmc"]
    assert m["sampler"] == "nuts" and nuts.posterior.sampler == "nuts"
    # the documented mapping: chains = ensembles, warm-up = burn, draws = steps - burn
    assert (m["chains"], m["num_warmup"], m["num_samples"], m["thin"]) == (2, 200, 300, 2)
    assert m["walkers"] is None and m["moves"] is None and m["chain_file"] is None
    assert nuts.posterior.chain.shape == (300, 2, 3)
    assert len(nuts.posterior.samples["albedo"]) == 150 * 2
    assert not (nuts.folder / "chain.h5").exists()
    # posterior medians agree with emcee's and with the truth within Monte-Carlo error
    for name in TRUTH:
        p_n, p_e = nuts.posterior, emc.posterior
        sd = max(p_n.stderr[name], p_e.stderr[name])
        print(
            f"{name}: NUTS {p_n.values[name]:.5g} ± {p_n.stderr[name]:.3g}, "
            f"emcee {p_e.values[name]:.5g} ± {p_e.stderr[name]:.3g}, truth {TRUTH[name]}"
        )
        assert abs(p_n.values[name] - p_e.values[name]) < 0.5 * sd
        assert abs(p_n.values[name] - TRUTH[name]) < 3 * p_n.stderr[name]
        assert r["parameters"][name]["source"] == "posterior"
    # the outliers inflate the white-noise sigma: about sqrt(SIGMA² + 3·8²/48) = 2.0 K
    assert nuts.posterior.values["sigma_radiometer"] == pytest.approx(2.0, rel=0.25)
    series = pd.read_csv(nuts.folder / "series.csv", index_col=0)
    assert (series["radiometer_p05"] < series["radiometer_p95"]).all()
    for fig in ("corner.png", "chains.png"):
        assert (nuts.folder / "figures" / fig).stat().st_size > 0
    assert "NUTS (blackjax)" in (nuts.folder / "report.md").read_text()
