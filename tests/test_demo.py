"""The demo end to end on the embedded real day (its acceptance criteria, measured here)."""

import json
import re

import pytest

from invphys.cli import main
from invphys.demo import measured_albedo
from invphys.report._adequacy import adequacy_sentence


def test_measured_albedo_is_the_documented_one():
    a, n = measured_albedo()
    assert a == pytest.approx(0.184, abs=5e-4)
    assert n == 426


@pytest.fixture(scope="module")
def demo_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo") / "demo"
    assert main(["demo", "--out", str(out), "--quiet"]) == 0
    return out


@pytest.mark.slow
def test_demo_end_to_end(demo_out, check_result_schema):
    out = demo_out
    r = json.loads((out / "result.json").read_text())
    check_result_schema(r)
    assert (out / "posterior.nc").is_file()
    for key in (
        "invphys_version",
        "run_sha256",
        "model",
        "parameters",
        "fit",
        "mcmc",
        "identifiability",
        "warnings",
        "inputs",
        "validation",
        "variants",
        "innovations",
        "model_adequacy",
    ):
        assert key in r, key
    # the headline is the state-space fit; its likelihood is labelled an approximation
    assert r["mode"] == "state_space"
    assert r["fit"]["log_likelihood_kind"] == "EKF approximation"
    assert "EKF approximation" in r["variants"]["rows"][0][0]
    assert any("AR(1)" in row[0] for row in r["variants"]["rows"][1:])
    alb = r["parameters"]["albedo"]
    assert alb["source"] == "posterior"
    lo, hi = alb["ci90"]
    assert lo < alb["value"] < hi
    md = (out / "report.md").read_text()
    if not r["mcmc"]["converged"]:  # the report must say so
        assert "The posterior sample did NOT pass the convergence checks" in md
        assert "too short to have converged" in r["validation"]["statement"]
    v = r["validation"]
    assert v["measured_albedo"] == pytest.approx(0.184, abs=5e-4)
    assert v["covers"] == (lo <= v["measured_albedo"] <= hi)
    # the interval covers the radiometers' albedo, or the albedo is not determined, with why
    assert v["covers"] or (alb["determined"] is False and alb["reason"])
    if alb["determined"] is False:
        assert "`determined: false`" in v["statement"] and alb["reason"] in v["statement"]
    assert "0.184" in md, "the report states the measured albedo"
    verdict = "COVERS" if v["covers"] else "DOES NOT COVER"
    assert f"The interval {verdict} the measured albedo" in md
    # the report opens with the adequacy verdict when the model fails it
    summary = md.split("## Summary", 1)[1].split("##", 1)[0]
    first = adequacy_sentence(r)
    if r["model_adequacy"]["verdict"] == "not adequate":
        assert first and summary.strip().startswith(first[:60])
    assert md.count("![") >= 3
    assert "AR(1)" in md and "EKF approximation" in md
    for fig in r["figures"]:
        assert (out / fig["path"]).stat().st_size > 5000
    # every sentence is built from typed values: no Python reprs or dict dumps leak through
    html = (out / "report.html").read_text()
    text = json.dumps(r, ensure_ascii=False)
    for name, doc in (("result.json", text), ("report.md", md), ("report.html", html)):
        for pattern in (r"mappingproxy", r"\b[A-Z][A-Za-z]+\([a-z_]+=", r"<function ", r"\{'"):
            hit = re.search(pattern, doc)
            assert hit is None, f"{name}: {doc[max(0, hit.start() - 60) : hit.end() + 60]!r}"
    assert (out / "result.json").read_text().count('"validation"') == 1
    print(f"demo: {r['demo_seconds']} s; {v['statement']}")


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="the state-space demo's chains (2 × 16 walkers × 4000 steps; the demo took 102 s "
    "idle) are 26-37 autocorrelation times long (bulk ESS 315 for emissivity), short of the "
    "50 τ and the ESS the convergence check asks; 7000 steps gave 38-47 τ (τ grows with the "
    "chain) in 115 s (issue 17, BENCHMARKS.md)",
)
def test_demo_posterior_converged(demo_out):
    r = json.loads((demo_out / "result.json").read_text())
    assert r["mcmc"]["converged"], r["mcmc"]["verdict"]
    assert all(v <= 1.01 for v in r["mcmc"]["rhat"].values())
    assert all(v >= 400 for v in r["mcmc"]["ess"].values())
    assert all(v >= 50 for v in r["mcmc"]["length_in_tau"].values())
