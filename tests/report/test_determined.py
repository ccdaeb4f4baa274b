"""`determined: false` and its reason: one constructed case per rule, and the statements,
flags and tables agreeing on a real (small) fit."""

import math

import jax.numpy as jnp
import numpy as np
import pytest
from scipy import stats

from invphys.fit import LogNormal, Normal, Param, TruncatedNormal, Uniform, least_squares
from invphys.report._determined import apply_determined, prior_central90, reasons_for
from invphys.report._report import format_report
from invphys.report._summary import format_summary

from .test_report import _result


def _codes(entry, param, **kw):
    kw.setdefault("best", 0.5)
    kw.setdefault("stderr", 0.01)
    kw.setdefault("flagged", False)
    return [c for c, _ in reasons_for("x", entry, param, **kw)]


def _entries(fit, params) -> dict:
    """result.json's ``parameters`` entries of a least-squares fit, before the verdicts."""
    return {
        n: {
            "value": float(fit.values[n]),
            "stderr": None,
            "ci90": None,
            "unit": "",
            "fixed": False,
            "at_bound": bool(fit.at_bound[n]),
            "stderr_reason": fit.stderr_reason[n],
            "initial": float(params[n].value),
            "determined": True,
        }
        for n in params
    }


P = Param(0.5, lower=0.0, upper=1.0)
TIGHT = {"ci90": [0.48, 0.52], "at_bound": False}


def test_a_tight_interior_parameter_is_determined():
    assert _codes(TIGHT, P) == []


def test_at_a_bound():
    assert _codes({**TIGHT, "at_bound": True}, P, best=1.0) == ["at_bound"]


def test_within_one_stderr_of_a_bound():
    assert _codes(TIGHT, P, best=0.995, stderr=0.01) == ["near_bound"]


def test_posterior_mass_in_the_outer_five_percent():
    rng = np.random.default_rng(0)
    piled = np.concatenate([rng.uniform(0.4, 0.6, 850), rng.uniform(0.96, 1.0, 150)])
    assert _codes(TIGHT, P, samples=piled) == ["bound_mass"]
    inside = rng.uniform(0.4, 0.6, 1000)
    assert _codes(TIGHT, P, samples=inside) == []


def test_posterior_mass_at_a_bound_of_a_range_of_decades_is_on_a_log_scale():
    """R in [0.001, 5]: a posterior at 0.05–0.08 lies in the linear outer 5 % (below
    0.251) but is 50× the bound; on the log scale the outer 5 % ends at 0.0015."""
    r = Param(0.06, lower=0.001, upper=5.0)
    rng = np.random.default_rng(1)
    entry = {"ci90": [0.05, 0.08], "at_bound": False}
    inside = rng.uniform(0.05, 0.08, 1000)
    assert _codes(entry, r, best=0.06, stderr=0.01, samples=inside) == []
    piled = np.concatenate([rng.uniform(0.05, 0.08, 800), rng.uniform(0.001, 0.0014, 200)])
    assert _codes(entry, r, best=0.06, stderr=0.01, samples=piled) == ["bound_mass"]


def test_interval_wider_than_half_the_prior():
    # uniform on [0, 1]: central 90 % is [0.05, 0.95], half of it 0.45 wide
    assert _codes({**TIGHT, "ci90": [0.2, 0.7]}, P) == ["prior_width"]
    assert _codes({**TIGHT, "ci90": [0.3, 0.7]}, P) == []


def test_prior_central_range_against_scipy():
    assert prior_central90(Param(0.0, prior=Normal(1.0, 2.0))) == pytest.approx(
        stats.norm(1.0, 2.0).ppf([0.05, 0.95])
    )
    assert prior_central90(Param(1.0, prior=LogNormal(0.5, 0.3))) == pytest.approx(
        stats.lognorm(0.3, scale=math.exp(0.5)).ppf([0.05, 0.95])
    )
    a, b = (0.85 - 0.96) / 0.02, (1.0 - 0.96) / 0.02
    assert prior_central90(
        Param(0.96, prior=TruncatedNormal(0.96, 0.02, 0.85, 1.0))
    ) == pytest.approx(stats.truncnorm(a, b, loc=0.96, scale=0.02).ppf([0.05, 0.95]))
    assert prior_central90(Param(1.0, prior=Uniform(0.0, 10.0))) == pytest.approx((0.5, 9.5))
    assert prior_central90(Param(1.0)) is None  # improper flat: no range


def test_moved_by_the_structural_variants():
    moved = {"semi-infinite ground": 0.62, "simple convection": 0.51}
    assert _codes(TIGHT, P, variants=moved) == ["structural"]
    assert _codes(TIGHT, P, variants={"simple convection": 0.51}) == []
    # each variant within the width of the best fit, but spread wider than the interval
    assert _codes(TIGHT, P, variants={"a": 0.47, "b": 0.53}) == ["structural"]
    # the reported value (a posterior median) counts as this fit's
    assert _codes({**TIGHT, "value": 0.56}, P, variants={"a": 0.51}) == ["structural"]


def test_loads_on_a_weak_direction():
    assert _codes(TIGHT, P, flagged=True) == ["weak_direction"]
    assert _codes({**TIGHT, "stderr_reason": "singular direction"}, P) == ["weak_direction"]


def test_misfit_and_the_offset_variant_move_it():
    assert _codes(TIGHT, P, adequate=False, offset_value=0.58) == ["misfit_offset"]
    assert _codes(TIGHT, P, adequate=True, offset_value=0.58) == []  # adequate: no trade
    assert _codes(TIGHT, P, adequate=False, offset_value=0.51) == []  # within its width


# -- a real fit: the statements, flags and tables agree -----------------------------------
X = np.linspace(0.0, 1.0, 40)
Y = 6.0 * X + 0.3 + 0.02 * np.sin(37.0 * X)


@pytest.fixture(scope="module")
def fitted():
    """y = a·b·x + c with c bounded below 0.35 and the data wanting 0.3 + more: a and b only
    as a product, c ends at its bound."""

    def residuals(v, x, y):
        return v["a"] * v["b"] * x + v["c"] - y

    params = {
        "a": Param(1.0, lower=0.1, upper=10.0),
        "b": Param(1.5, lower=0.1, upper=10.0),
        "c": Param(0.5, lower=0.35, upper=2.0),
    }
    fit = least_squares(residuals, params, (jnp.asarray(X), jnp.asarray(Y)))
    r = _result()
    r["parameters"] = _entries(fit, params)
    apply_determined(r, params, fit)
    return r, fit


def test_every_undetermined_parameter_is_said_once(fitted):
    r, fit = fitted
    assert fit.at_bound["c"]
    p = r["parameters"]
    assert [n for n in p if p[n]["determined"] is False] == ["a", "b", "c"]
    assert p["c"]["reasons"][0] == "at_bound" and "weak_direction" in p["a"]["reasons"]
    statements = r["identifiability"]["statements"]
    for n in "abc":
        assert sum(s.startswith(f"{n} is not determined") for s in statements) == 1
    conditional = [s for s in statements if "conditional on" in s]
    assert len(conditional) == 1 and conditional[0].startswith("c sits at a bound")
    assert "[mcmc] enabled = true" in conditional[0]
    assert "identified by the data" not in r["identifiability"]["summary"]
    md = format_report(r).to_markdown()
    assert md.count("NOT DETERMINED") == 3
    assert md.count("is not determined by these data") == 3
    assert md.count("Not constrained by these data: the combination") == 1  # said once
    text = format_summary(r, "out")
    assert text.count("not determined") == 3


@pytest.mark.parametrize(("weight", "said"), [(1e-2, True), (1e-6, False)])
def test_only_the_ratio_when_the_ratio_is_constrained(weight, said):
    """p/q^0.7 seen through one residual row: with weight 1e-2 the ratio is constrained
    (relative sd ≈ 0.6) and said; at 1e-6 the data touch neither, and no "only the ratio"
    (or the product) is printed — it once was, for both weak directions."""

    def residuals(v, x, y):
        tie = weight * (jnp.log(v["p"]) - 0.7 * jnp.log(v["q"]) - 0.2)
        return jnp.concatenate([v["k"] * x - y, tie[None]])

    params = {
        "k": Param(1.0),
        "p": Param(2.0, lower=0.1, upper=10.0),
        "q": Param(3.0, lower=0.1, upper=10.0),
    }
    y = 2.0 * X + 0.01 * np.sin(37.0 * X)
    fit = least_squares(residuals, params, (jnp.asarray(X), jnp.asarray(y)))
    text = fit.identifiability.summary()
    assert ("Only the ratio p/q^0.70 is constrained" in text) is said
    assert "Only the product" not in text


def test_fusion_does_not_call_an_undetermined_parameter_resolved():
    from invphys.fit._fusion import _unresolve

    s = (
        "With uw_ir alone albedo trades with r_value; fitted with all sensors together it is "
        "resolved (albedo ± 0.01, convection_scale ± 2)."
    )
    out = _unresolve(s, {"convection_scale": "it ended at a bound of its allowed range"})
    assert "it is resolved (albedo ± 0.01); convection_scale is still not determined" in out
    out = _unresolve(s, {"albedo": "x", "convection_scale": "y"})
    assert "resolved (" not in out and "that degeneracy is gone, but albedo" in out
    assert _unresolve(s, {"r_value": "z"}) == s


def test_no_interval():
    assert _codes({"ci90": None, "at_bound": False}, P) == ["no_interval"]
    # another reason already explains it: no second word for the missing interval
    assert _codes({"ci90": None, "at_bound": True}, P, best=1.0) == ["at_bound"]


def test_at_a_bound_gives_the_posterior_intervals_instead(fitted):
    """With a posterior, the conditional sentence gives the others' posterior intervals."""
    import copy
    from types import SimpleNamespace

    r, fit = fitted
    r = copy.deepcopy(r)
    params = {
        "a": Param(1.0, lower=0.1, upper=10.0),
        "b": Param(1.5, lower=0.1, upper=10.0),
        "c": Param(0.5, lower=0.35, upper=2.0),
    }
    r["parameters"]["a"]["ci90"] = [1.5, 2.5]
    r["parameters"]["b"]["ci90"] = [1.25, 3.75]
    apply_determined(r, params, fit, post=SimpleNamespace(samples={}))
    (conditional,) = [s for s in r["identifiability"]["statements"] if "conditional on" in s]
    assert conditional.startswith("c sits at a bound")
    assert "the intervals in the table are the posterior's" in conditional
    assert "a [1.5, 2.5]" in conditional and "b [1.25, 3.75]" in conditional
    assert "[mcmc] enabled = true" not in conditional


def test_the_model_averaged_interval_beside_this_fit(fitted):
    import copy

    r, _ = fitted
    r = copy.deepcopy(r)
    r["parameters"]["a"]["averaged"] = {"median": 2.25, "ci90": [1.5, 3.5]}
    md = format_report(r).to_markdown()
    row = next(line for line in md.splitlines() if line.startswith("| a |"))
    assert "model-averaged (stacking) 2.25 [1.5, 3.5]" in row


def _albedo_at_its_bound():
    """y = albedo·x with the data wanting 0.5 and albedo bounded at 0.3; r_value scaled by
    1e-9 into the residuals (a direction the data do not constrain)."""

    def residuals(v, x, y):
        return v["albedo"] * x + 1e-9 * v["r_value"] - y

    params = {
        "albedo": Param(0.2, lower=0.05, upper=0.3),
        "r_value": Param(0.5, lower=0.01, upper=5.0),
    }
    fit = least_squares(residuals, params, (jnp.asarray(X), jnp.asarray(0.5 * X)))
    r = _result()
    r["parameters"] = _entries(fit, params)
    return r, params, fit


@pytest.mark.parametrize(
    ("kinds", "pyranometer", "plate"),
    [
        (None, True, True),  # the run's sensors unknown: every measurement
        ({"longwave_up"}, True, True),
        ({"longwave_up", "reflected_shortwave"}, False, True),
        ({"longwave_up", "reflected_shortwave", "ground_heat_flux"}, False, False),
    ],
)
def test_the_hints_name_only_what_the_run_lacks(kinds, pyranometer, plate):
    import copy

    r, params, fit = _albedo_at_its_bound()
    r = copy.deepcopy(r)
    assert fit.at_bound["albedo"]
    apply_determined(r, params, fit, sensor_kinds=kinds)
    p = r["parameters"]
    assert p["albedo"]["determined"] is False and p["r_value"]["determined"] is False
    said = " ".join(r["identifiability"]["statements"])
    assert ("downward-looking pyranometer" in said) is pyranometer
    assert ("heat-flux plate" in said) is plate
    # a measurement no sensor kind stands for is always named
    assert "a subsurface thermometer constrains the conduction" in said
    md = format_report(r).to_markdown()
    assert ("downward-looking pyranometer" in md) is pyranometer
