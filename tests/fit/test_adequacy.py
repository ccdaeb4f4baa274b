"""Adequacy tests: Ljung–Box, runs and Holm against statsmodels (independent); the combined
verdict on small synthetic problems whose truth is known (a correct model, an offset, a slow
misfit)."""

import math

import jax.numpy as jnp
import numpy as np
import pytest
from scipy import stats
from statsmodels.sandbox.stats.runs import runstest_1samp
from statsmodels.stats.diagnostic import acorr_ljungbox
from statsmodels.stats.multitest import multipletests

from invphys.fit import Normal, Observation, Param, Problem, fit_problem, least_squares
from invphys.fit._adequacy import (
    correlation_time,
    cumulative_periodogram,
    holm,
    ljung_box,
    model_adequacy,
    offset_variant,
    runs_test,
)


def _ar1(n, rho, sigma, rng):
    e = np.empty(n)
    e[0] = rng.normal(scale=sigma)
    for t in range(1, n):
        e[t] = rho * e[t - 1] + rng.normal(scale=sigma * math.sqrt(1 - rho * rho))
    return e


@pytest.mark.parametrize(("rho", "lags", "model_df"), [(0.0, 20, 0), (0.3, 20, 1), (0.6, 7, 2)])
def test_ljung_box_matches_statsmodels(rho, lags, model_df):
    x = _ar1(300, rho, 1.0, np.random.default_rng(3)) + 0.4  # a mean: both demean
    q, p, df = ljung_box(x, lags, model_df)
    ref = acorr_ljungbox(x, lags=[lags], model_df=model_df)
    assert df == lags - model_df
    assert q == pytest.approx(float(ref["lb_stat"].iloc[0]), rel=1e-12)
    assert p == pytest.approx(float(ref["lb_pvalue"].iloc[0]), rel=1e-9)


def test_ljung_box_refuses_no_degrees_of_freedom():
    with pytest.raises(ValueError, match="lags − model_df"):
        ljung_box(np.arange(10.0), 1, 1)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_runs_test_matches_statsmodels(seed):
    x = _ar1(400, 0.4 * seed, 1.0, np.random.default_rng(seed))
    z, p, _ = runs_test(x, 0.0)
    z_ref, p_ref = runstest_1samp(x, cutoff=0.0, correction=False)
    assert z == pytest.approx(z_ref, rel=1e-12)
    assert p == pytest.approx(p_ref, rel=1e-9)


def test_runs_test_by_hand():
    # signs + + − − + − : 4 runs, n+ = n− = 3 → μ = 2·9/6 + 1 = 4, z = 0
    z, p, runs = runs_test([1.0, 2.0, -1.0, -3.0, 0.5, -0.2])
    assert (runs, z, p) == (4, 0.0, 1.0)
    # + − + − + − : 6 runs, σ² = 2·9·(18 − 6)/(36·5) = 1.2 → z = 2/√1.2
    z, _, runs = runs_test([1, -1, 1, -1, 1, -1])
    assert runs == 6 and z == pytest.approx(2 / math.sqrt(1.2))


def test_holm_matches_statsmodels():
    p = np.random.default_rng(5).uniform(size=9) ** 3
    ref = multipletests(p, alpha=0.05, method="holm")[1]
    np.testing.assert_allclose(holm(p), ref, rtol=1e-12)


def test_correlation_time():
    assert correlation_time(math.exp(-1), 60.0) == pytest.approx(60.0)
    assert correlation_time(-0.2, 60.0) == 0.0


# -- the combined verdict on a small problem ------------------------------------------------
N, DT = 288, 300.0  # one day of 5-minute steps
T = np.arange(N) * DT
DAY = np.sin(2 * np.pi * T / 86400.0)


def _problem(y):
    def predict(v):
        return {"s": v["a"] + v["b"] * jnp.asarray(DAY)}

    params = {"a": Param(0.0, -50.0, 50.0), "b": Param(1.0, -50.0, 50.0)}
    return Problem(predict, params, [Observation("s", y, unit="K")])


def _data(seed, extra=0.0):
    rng = np.random.default_rng(seed)
    return 3.0 + 8.0 * DAY + _ar1(N, 0.5, 0.3, rng) + extra


@pytest.fixture(scope="module")
def verdicts():
    """The verdict for a correct model, a sensor offset (fitted as a free 'a' cannot see it:
    'a' fixed) and a slow misfit (a half-day wave the model lacks)."""

    def fit(y, fix_a=False):
        prob = _problem(y)
        if fix_a:
            prob = Problem(
                prob.predict,
                {"a": Param(3.0, fixed=True), "b": Param(1.0, -50.0, 50.0)},
                prob.observations,
            )
        pf = fit_problem(prob)
        return model_adequacy(pf, DT, offset_sd={"s": 0.5})

    slow = 1.5 * np.sin(2 * np.pi * T / 43200.0)
    return {
        "correct": fit(_data(1)),
        "offset": fit(_data(2, extra=1.0), fix_a=True),
        "slow": fit(_data(3, extra=slow)),
    }


@pytest.mark.slow  # fits small models (about 20–60 s on 2 shared cores)
def test_correct_model_is_adequate(verdicts):
    v = verdicts["correct"]
    assert v.adequate, v.failed
    assert {t.test for t in v.tests} == {
        "ljung_box",
        "runs",
        "periodogram",
        "offset",
        "slow_misfit",
    }
    lb = next(t for t in v.tests if t.test == "ljung_box")
    assert lb.df == 20 - 1  # lags min(20, n/5) less the AR(1) ρ


@pytest.mark.slow  # fits small models (about 20–60 s on 2 shared cores)
def test_offset_is_detected(verdicts):
    v = verdicts["offset"]
    assert not v.adequate
    off = next(t for t in v.tests if t.test == "offset")
    assert not off.passed and off.statistic > 2
    assert v.offset is not None and v.offset.offsets["s"] == pytest.approx(1.0, abs=0.3)


@pytest.mark.slow  # fits small models (about 20–60 s on 2 shared cores)
def test_slow_misfit_is_detected(verdicts):
    v = verdicts["slow"]
    assert not v.adequate
    assert any(t.test in ("slow_misfit", "ljung_box", "runs") for t in v.failed)


@pytest.mark.slow  # fits small models (about 20–60 s on 2 shared cores)
def test_offset_step_matches_a_nonlinear_refit():
    """The offset variant's Gauss–Newton step against the converged refit with the offset
    as a parameter (least squares, Normal prior): a nonlinear decay, a 0.8 K offset (the
    exact refit of a linear model is test_offset_is_detected)."""
    rng = np.random.default_rng(11)
    t = np.linspace(0.0, 10.0, 200)
    y = 5.0 * np.exp(-0.3 * t) + 0.8 + _ar1(200, 0.4, 0.2, rng)

    def predict(v):
        return {"s": v["a"] * jnp.exp(-v["b"] * jnp.asarray(t))}

    params = {"a": Param(4.0, 0.1, 50.0), "b": Param(0.2, 0.01, 5.0)}
    pf = fit_problem(Problem(predict, params, [Observation("s", y)]))
    off = offset_variant(pf, {"s": 1.0})

    prob = pf.problem

    def predict_c(v):
        return {"s": predict(v)["s"] + v["c"]}

    p_c = {
        "a": Param(float(pf.result.values["a"]), 0.1, 50.0),
        "b": Param(float(pf.result.values["b"]), 0.01, 5.0),
        "c": Param(0.0, prior=Normal(0.0, 1.0)),
        "rho_s": Param(float(pf.result.values["rho_s"]), fixed=True),
    }
    prob_c = Problem(predict_c, {k: p_c[k] for k in "abc"}, prob.observations, scales=prob.scales)
    ref = least_squares(prob_c.residuals, p_c, use_priors=True)
    # one step from the optimum: the likelihood gain is close; the shifts are within half
    # the 90 % interval width (1.645σ) that the `determined` rule compares them with
    ss0 = float(jnp.sum(prob.residuals(dict(pf.result.values)) ** 2))
    ss1 = float(jnp.sum(prob_c.residuals(dict(ref.values)) ** 2))
    assert off.delta_log_likelihood == pytest.approx(0.5 * (ss0 - ss1), rel=0.1)
    assert abs(off.offsets["s"] - float(ref.values["c"])) < 1.645 * off.offset_stderr["s"]
    for k in "ab":
        assert abs(off.values[k] - float(ref.values[k])) < 1.645 * off.stderr[k]
    assert off.delta_log_likelihood > 2


def test_cumulative_periodogram_by_its_null_and_a_slow_wave():
    """White noise: the p-values are uniform (KS over 400 series); a slow wave the AR(1)
    whitening left behind is rejected."""
    rng = np.random.default_rng(4)
    p = [cumulative_periodogram(rng.normal(size=144))[1] for _ in range(400)]
    assert stats.kstest(p, "uniform").pvalue > 0.01
    t = np.arange(144)
    slow = rng.normal(size=144) + 1.5 * np.sin(2 * np.pi * t / 72.0)  # half its power in one bin
    assert cumulative_periodogram(slow)[1] < 1e-3
