"""The state-space fit on the demo day (SURFRAD Alamosa, 2016-01-01) through ``fit_run``.

The run file is the demo's with ``[model] process_noise = true`` and white noise. The
albedo's 90 % interval must cover the radiometers' value (median of uw_solar/dw_solar,
an independent measurement) or result.json must say ``determined: false`` with a reason;
the result folder must hold the innovations' diagnostics and the interior-temperature
series the filter tracked.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pandas as pd
import pytest

from invphys.build import load_run
from invphys.demo import _demo_path, measured_albedo
from invphys.workflow import fit_run

pytestmark = pytest.mark.slow  # one state-space fit of 144 steps: ~2 min on one core


def state_space_text(text: str) -> str:
    """The run file with process noise on and white sensor noise."""
    text = re.sub(r"^\[model\]\s*$", "[model]\nprocess_noise = true", text, count=1, flags=re.M)
    return re.sub(r"noise = \{[^}]*\}", 'noise = { model = "white" }', text)


@pytest.fixture(scope="module")
def demo_result(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ss_demo")
    text = state_space_text(_demo_path().read_text()).replace("walkers = 16", "walkers = 32")
    assert "process_noise = true" in text and 'model = "white"' in text
    (tmp / "run.toml").write_text(text)
    fit_run(load_run(tmp / "run.toml"), tmp / "out", progress=False, mcmc=False)
    return tmp / "out"


def test_demo_likelihood_is_labelled_the_ekf_approximation(demo_result):
    result = json.loads((demo_result / "result.json").read_text())
    assert result["fit"]["log_likelihood_kind"] == "EKF approximation"
    # the demo's one process-noise intensity: the intervals are the nested Laplace's
    assert result["fit"]["interval_method"] == "nested_laplace"


@pytest.mark.xfail(
    strict=True,
    reason="issue 17: with the transform's log-Jacobian in the objective, the demo day's "
    "Laplace-only state-space albedo is 0.322 [0.234, 0.425] and called determined while "
    "the radiometers measure 0.184; the emcee posterior of the same model (the demo's "
    "headline) is 0.302 [0.177, 0.393] and covers it. The Laplace interval is known to "
    "under-cover albedo (0.77 in the correct-model check, docs/validation.md). The nested "
    "Laplace over q (the default intervals since) gives 0.322 [0.234, 0.424]: q is well "
    "determined that day (0.0125 [0.0117, 0.0139]), and it misses 0.184 as well",
)
def test_demo_albedo_covers_the_radiometers_or_is_not_determined(demo_result):
    result = json.loads((demo_result / "result.json").read_text())
    albedo = result["parameters"]["albedo"]
    measured = measured_albedo()[0]
    lo, hi = albedo["ci90"]
    assert (lo <= measured <= hi) or (albedo["determined"] is False and albedo["reason"])


def test_demo_result_folder_has_innovations_and_interior_series(demo_result):
    result = json.loads((demo_result / "result.json").read_text())
    d = result["innovations"]["uw_ir"]
    assert d["n"] == 144 and 0.0 <= d["ljung_box_p"] <= 1.0
    series = pd.read_csv(demo_result / "series.csv")
    for col in ("interior_filtered", "interior_filtered_sd", "uw_ir_innovation"):
        assert np.isfinite(series[col]).all()
    assert (demo_result / "figures" / "interior_temperature.png").is_file()


def test_emcee_samples_the_filter_likelihood(demo_result):
    """``sample`` on the state-space problem: its stored log-density of a walker equals the
    filter's log-likelihood plus the log prior and the transform's Jacobian there."""
    import jax

    from invphys.build import build_state_space_problem
    from invphys.fit import ParamSpace, sample

    problem = build_state_space_problem(load_run(demo_result.parent / "run.toml"))
    result = json.loads((demo_result / "result.json").read_text())
    start = {k: v["value"] for k, v in result["parameters"].items()}
    # away from the bounds (the best fit's emissivity sits at 1, where the constrained
    # value cannot carry the unconstrained one's precision)
    start.update(emissivity=0.96, sigma_uw_ir=2.0)
    space = ParamSpace(problem.params)
    post = sample(problem, start, walkers=2 * space.n_free, ensembles=2, steps=6, burn=0, seed=1)
    x = post.chain[-1, 0]
    values = {**start, **dict(zip(space.free, (float(v) for v in x), strict=True))}
    z = space.to_unconstrained(values)
    expect = float(jax.jit(problem.log_likelihood)(space.to_values(z)))
    expect += float(space.log_prior_unconstrained(z))
    assert float(post.log_prob[-1, 0]) == pytest.approx(expect, rel=1e-9, abs=1e-7)


ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]


def thermal_only_state_space_text(text: str) -> str:
    """A shipped run file with process noise on, white noise and only its thermal sensor
    (a reflected-shortwave pyranometer would measure the albedo itself)."""
    text = state_space_text(text)
    blocks = re.split(r"(?=^\[\[sensors\]\])", text, flags=re.M)
    return "".join(b for b in blocks if 'kind = "reflected_shortwave"' not in b)


def _payerne_measured(run) -> float:
    """swu/ghi by least squares through the origin where ghi > 200 W m-2 (the two BSRN
    pyranometers, on the run's steps)."""
    swu = np.asarray(run.observations["swu"].values, float)
    ghi = np.asarray(run.drivers["shortwave_down"], float)
    m = np.isfinite(swu) & np.isfinite(ghi) & (ghi > 200.0)
    return float(np.sum(swu[m] * ghi[m]) / np.sum(ghi[m] ** 2))


@pytest.mark.parametrize("example", ["payerne-bsrn", "your-own-csv"])
def test_real_day_albedo_covers_the_radiometers_or_is_not_determined(example, tmp_path):
    """The Payerne day (thermal sensor only; the BSRN pyranometers measure the albedo) and
    examples/your-own-csv (the demo's SURFRAD day as user CSVs; radiometers 0.184)."""
    src = ROOT / "examples" / example
    measured = (
        _payerne_measured(load_run(src / "run.toml"))
        if example == "payerne-bsrn"
        else measured_albedo()[0]
    )
    for f in src.glob("*.csv"):
        (tmp_path / f.name).write_bytes(f.read_bytes())
    (tmp_path / "run.toml").write_text(
        thermal_only_state_space_text((src / "run.toml").read_text())
    )
    run = load_run(tmp_path / "run.toml")
    assert run.model.process_noise and [s.kind for s in run.sensors] in (
        ["longwave_up"],
        ["surface_temperature"],
    )
    fit_run(run, tmp_path / "out", progress=False, mcmc=False)
    result = json.loads((tmp_path / "out" / "result.json").read_text())
    albedo = result["parameters"]["albedo"]
    ci = albedo["ci90"]
    covers = ci is not None and ci[0] <= measured <= ci[1]
    assert covers or (albedo["determined"] is False and albedo["reason"]), (albedo, measured)
    assert result["fit"]["log_likelihood_kind"] == "EKF approximation"
