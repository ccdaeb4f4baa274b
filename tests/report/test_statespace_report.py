"""The state-space result's pieces: the innovations' adequacy block (Holm over sensors) and
the one-step predictive terms that go into posterior.nc."""

from __future__ import annotations

import types

import jax.numpy as jnp
import numpy as np
import pytest
from scipy import stats

from invphys.fit import Observation, Param, StateSpaceProblem
from invphys.report._statespace import innovation_adequacy


def _diag(p):
    return {"ljung_box_p": p, "ljung_box_q": 1.0, "ljung_box_lags": 10, "lag1": 0.1}


def test_innovation_adequacy_holm_adjusts_over_the_sensors():
    block = innovation_adequacy({"a": _diag(0.004), "b": _diag(0.03)})
    t = {x["sensor"]: x for x in block["tests"]}
    # Holm: the smallest p times 2, the next max(that, p × 1)
    assert t["a"]["p_adjusted"] == pytest.approx(0.008)
    assert t["b"]["p_adjusted"] == pytest.approx(0.03)
    assert not t["a"]["passed"] and t["b"]["passed"]
    assert block["verdict"] == "not adequate" and block["advice"]
    assert innovation_adequacy({"a": _diag(0.5)})["verdict"] == "adequate"


def test_one_step_terms_sum_to_the_log_likelihood_by_the_chain_rule():
    """Two sensors of one linear state: the per-sensor terms sum to the filter's
    log-likelihood, and the first sensor's term is its marginal normal density."""
    rng = np.random.default_rng(0)
    n = 30
    y1 = rng.normal(1.0, 0.5, n)
    y2 = 2.0 * y1 + rng.normal(0.0, 0.3, n)

    def model(values):
        a = values["a"]
        return types.SimpleNamespace(
            transition=lambda x, k: a * x + 0.1,
            observe=lambda x, k: jnp.stack([x[0], 2.0 * x[0]]),
            initial_mean=jnp.array([1.0]),
            intensity=jnp.array([0.01]),
            interior_index=0,
        )

    obs = [
        Observation("s1", y1, unit="K", noise="white", sigma=0.4),
        Observation("s2", y2, unit="K", noise="white", sigma=0.6),
    ]
    mask2 = np.ones(n, bool)
    mask2[[3, 4]] = False
    obs[1] = Observation("s2", y2, mask=mask2, unit="K", noise="white", sigma=0.6)
    prob = StateSpaceProblem(model, {"a": Param(0.9, 0.0, 1.0)}, obs, 600.0, initial_state_sd=0.0)
    values = {"a": jnp.asarray(0.9), "sigma_s1": jnp.asarray(0.4), "sigma_s2": jnp.asarray(0.6)}
    terms, mean, sd = prob.one_step_predictive(values)
    total = float(sum(jnp.sum(t) for t in terms.values()))
    assert total == pytest.approx(float(prob.log_likelihood(values)), rel=1e-12)
    f = prob.filter(values)
    s11 = np.asarray(f.innovation_cov)[:, 0, 0]
    v1 = np.asarray(f.innovation)[:, 0]
    np.testing.assert_allclose(
        np.asarray(terms["s1"]), stats.norm.logpdf(v1, scale=np.sqrt(s11)), rtol=1e-12
    )
    assert np.all(np.asarray(terms["s2"])[[3, 4]] == 0.0)
    np.testing.assert_allclose(np.asarray(sd["s1"]), np.sqrt(s11), rtol=1e-12)


def test_each_state_space_reason_has_its_code():
    """One constructed fit per state-space reason: no Laplace interval, innovations not
    white, and an informative-prior parameter at a bound (the others then conditional)."""
    from invphys.fit import Normal
    from invphys.report._statespace import _coded_verdicts

    params = {
        "albedo": Param(0.2, 0.05, 0.6),
        "emissivity": Param(0.95, 0.8, 1.0, prior=Normal(0.95, 0.02)),
        "r_value": Param(0.5, 0.001, 5.0),
    }
    nan = float("nan")
    fit = types.SimpleNamespace(
        free=("albedo", "emissivity", "r_value"),
        stderr={"albedo": 0.01, "emissivity": nan, "r_value": 0.1},
    )
    white = {"uw_ir": _diag(0.4)}
    coded = _coded_verdicts(params, fit, white)
    assert coded["emissivity"][2] == "no_interval"
    assert coded["albedo"][2] == coded["r_value"][2] == "conditional_on_bound"
    assert "conditional on it" in coded["albedo"][1]
    coded = _coded_verdicts(params, fit, {"uw_ir": _diag(0.001)})
    assert coded["albedo"][:1] == (False,) and coded["albedo"][2] == "not_white"
    free = types.SimpleNamespace(
        free=fit.free, stderr={"albedo": 0.01, "emissivity": 0.01, "r_value": 0.1}
    )
    assert all(v == (True, None, None) for v in _coded_verdicts(params, free, white).values())
