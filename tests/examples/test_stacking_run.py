"""Stacking end to end on a real run file (issue 18): ``examples/surfrad-alamosa/run.toml``
with ``[variants] stacking = true``, fitted as ``invphys fit --no-mcmc`` fits it.

The checks are the issue's block rules (every held-out block ≥ 2 h and ≥ 3 correlation
times of the fit's own ρ), the weights on the simplex with their Bayesian-bootstrap range,
and the model-averaged interval of each shared parameter: recomputed here from the
structures' best fits, standard errors and the weights as the quantiles of the normal
mixture on a fine grid (independent of the code's root finder), and printed in report.md
beside the best model's value and interval.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from invphys import load_run
from invphys.workflow import fit_run

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def stacked(tmp_path_factory):
    path = EXAMPLES / "surfrad-alamosa" / "run.toml"
    text = path.read_text(encoding="utf-8")
    line = 'convection = ["simple"]'
    assert line in text and "stacking" not in text
    tmp = tmp_path_factory.mktemp("alamosa-stacking")
    (tmp / "run.toml").write_text(text.replace(line, line + "\nstacking = true"), "utf-8")
    run = load_run(tmp / "run.toml")
    assert run.variants.stacking
    # each sensor alone against the fusion is not what this tests: skipped for time
    out = fit_run(run, tmp / "out", mcmc=False, progress=False, fusion=False)
    return out.result, (tmp / "out" / "report.md").read_text(encoding="utf-8"), run


def test_the_blocks_follow_the_issue_rules(stacked):
    result, _, run = stacked
    st = result["stacking"]
    dt = run.model.time_step_seconds
    rho = max(result["fit"]["noise_estimates"]["rho"].values())
    tau = -dt / math.log(rho)
    assert st["correlation_time_s"] == pytest.approx(tau, rel=1e-9)
    assert len(st["block_hours"]) >= 2
    for h in st["block_hours"]:
        assert h * 3600 >= max(7200.0, 3 * tau) - dt / 2


def test_the_weights_and_their_bootstrap_range(stacked, check_result_schema):
    result, _, _ = stacked
    check_result_schema(result)
    st = result["stacking"]
    labels = ["this fit", *result["model_variants"]]
    assert sorted(st["weights"]) == sorted(labels)
    w = np.array([st["weights"][k] for k in labels])
    assert np.all(w >= 0) and w.sum() == pytest.approx(1.0, abs=1e-9)
    for k in labels:
        lo, hi = st["weights_ci90"][k]
        assert 0.0 <= lo <= hi <= 1.0


def _mixture_quantiles(means, sds, weights, qs):
    lo = min(m - 12 * s for m, s in zip(means, sds, strict=True))
    hi = max(m + 12 * s for m, s in zip(means, sds, strict=True))
    x = np.linspace(lo, hi, 400_001)
    cdf = sum(w * stats.norm.cdf(x, m, s) for m, s, w in zip(means, sds, weights, strict=True))
    return [float(np.interp(q, cdf, x)) for q in qs]


def test_the_averaged_interval_is_the_weighted_mixture(stacked):
    result, _, _ = stacked
    st, variants = result["stacking"], result["model_variants"]
    albedo = result["parameters"]["albedo"]
    assert "averaged" in albedo
    fits = {"this fit": (albedo["value"], albedo["stderr"])}
    fits.update({k: (v["values"]["albedo"], v["stderr"]["albedo"]) for k, v in variants.items()})
    keep = [k for k in fits if st["weights"][k] > 0]
    means = [fits[k][0] for k in keep]
    sds = [fits[k][1] for k in keep]
    w = np.array([st["weights"][k] for k in keep])
    med, lo, hi = _mixture_quantiles(means, sds, w / w.sum(), [0.5, 0.05, 0.95])
    avg = albedo["averaged"]
    assert avg["median"] == pytest.approx(med, abs=1e-5)
    assert avg["ci90"] == pytest.approx([lo, hi], abs=1e-5)


def _numbers(text):
    return [float(x) for x in re.findall(r"-?\d+(?:\.\d+)?(?:e[-+]?\d+)?", text)]


def test_the_report_gives_it_beside_the_best_model(stacked):
    """The albedo's row of report.md: the best model's interval, then the averaged one."""
    result, md, _ = stacked
    albedo = result["parameters"]["albedo"]
    row = next(line for line in md.splitlines() if line.startswith("| albedo |"))
    best, averaged = row.split("model-averaged (stacking)")
    got = _numbers(averaged)[:3]
    assert got == pytest.approx(
        [albedo["averaged"]["median"], *albedo["averaged"]["ci90"]], rel=1e-3
    )
    intervals = re.findall(r"\[([^\]]+)\]", best)
    assert any(_numbers(iv) == pytest.approx(albedo["ci90"], rel=1e-3) for iv in intervals), row
