"""Plain run files on real days (issue 18): no albedo whose 90 % interval misses the
radiometers' value is called determined, and the report opens with the misfit when the
adequacy tests find one.

The measured albedo is independent of every fit: the least-squares slope through the
origin of the radiometers' SW↑ on SW↓ over the day (the constant albedo that a model
``SW↑ = albedo × SW↓`` with white errors implies — the quantity a constant-albedo fit
estimates; as tests/test_payerne.py), from the station files embedded in invphys (SURFRAD
Alamosa 2016-01-01 — ``examples/your-own-csv`` re-expresses the same day — and BSRN
Payerne 2016-06-23). At Alamosa it equals the median of SW↑/SW↓ above 200 W m⁻²
(0.184, :func:`invphys.demo.measured_albedo`); at Payerne, where the grass albedo varies
with the sun (hourly medians 0.197–0.268), the two differ (0.212 and 0.222). Each run is
:func:`invphys.workflow.fit_run` without MCMC (the Laplace intervals), the run file as
shipped (Payerne at 15-min steps instead of 5, for time).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from invphys import load_run
from invphys.io import read_bsrn, read_surfrad
from invphys.workflow import fit_run

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

# each a full best fit (and its [variants] and fusion refits): 1-5 min on a loaded 2-core CPU
pytestmark = pytest.mark.slow


def _through_origin(df) -> float:
    x = np.clip(df["shortwave_down"].to_numpy(dtype=float), 0.0, None)
    y = df["shortwave_up"].to_numpy(dtype=float)
    ok = np.isfinite(x) & np.isfinite(y)
    return float(np.sum(x[ok] * y[ok]) / np.sum(x[ok] ** 2))


def _alamosa():
    return _through_origin(read_surfrad())


def _payerne():
    return _through_origin(read_bsrn().loc["2016-06-23"])


CASES = {
    "surfrad-alamosa": ("surfrad-alamosa/run.toml", _alamosa, None),
    "your-own-csv": ("your-own-csv/run.toml", _alamosa, None),
    "payerne-bsrn": (
        "payerne-bsrn/run.toml",
        _payerne,
        ('time_step = "5min"', 'time_step = "15min"'),
    ),
}


@pytest.fixture(scope="module", params=sorted(CASES))
def fitted(request, tmp_path_factory):
    rel, measured, edit = CASES[request.param]
    path = EXAMPLES / rel
    tmp = tmp_path_factory.mktemp(request.param)
    if edit is not None:
        text = path.read_text(encoding="utf-8")
        assert edit[0] in text
        for other in path.parent.glob("*.csv"):
            (tmp / other.name).write_bytes(other.read_bytes())
        path = tmp / "run.toml"
        path.write_text(text.replace(*edit), encoding="utf-8")
    run = load_run(path)
    out = fit_run(run, tmp / "out", mcmc=False, progress=False)
    files = {f: (tmp / "out" / f).read_text(encoding="utf-8") for f in FILES}
    return request.param, out.result, files, measured()


FILES = ("report.md", "report.html", "result.json")
REPRS = (r"mappingproxy", r"\b[A-Z][A-Za-z0-9]*\([a-z_]+=", r"<function ", r"\{'")


def test_an_albedo_that_misses_the_radiometers_is_not_determined(fitted, check_result_schema):
    name, result, _, measured = fitted
    check_result_schema(result)
    albedo = result["parameters"]["albedo"]
    lo, hi = albedo["ci90"]
    covers = lo <= measured <= hi
    print(
        f"\n{name}: albedo {albedo['value']:.3f} [{lo:.3f}, {hi:.3f}], measured {measured:.3f}, "
        f"determined {albedo['determined']} {albedo['reasons']}"
    )
    assert covers or (albedo["determined"] is False and albedo["reasons"]), albedo


def test_the_report_opens_with_the_misfit(fitted):
    _, result, files, _ = fitted
    summary = files["report.md"].split("## Summary", 1)[1].strip().split("\n\n", 1)[0]
    failed = result["model_adequacy"]["verdict"] == "not adequate"
    assert summary.startswith("The model does not describe these data") is failed
    if failed:
        for t in result["model_adequacy"]["tests"]:
            if not t["passed"]:
                assert t["description"] in summary or t["test"] == "offset", t


def test_no_reprs_or_dict_dumps(fitted):
    for f, text in fitted[2].items():
        for pattern in REPRS:
            assert not re.search(pattern, text), (f, pattern, re.search(pattern, text))


def test_one_verdict_in_one_place(fitted):
    """The adequacy verdict is said once in each file (the report's first sentence when it
    fails, never elsewhere; one ``verdict`` in result.json), and each parameter's
    ``determined: false`` once among the statements."""
    _, result, files, _ = fitted
    failed = result["model_adequacy"]["verdict"] == "not adequate"
    for f in ("report.md", "report.html"):
        assert files[f].count("does not describe these data") == int(failed), f
    assert len(re.findall(r'"verdict":', files["result.json"])) == 1
    statements = result["identifiability"]["statements"]
    for name, entry in result["parameters"].items():
        said = sum(s.startswith(f"{name} is not determined") for s in statements)
        assert said == int(entry.get("determined") is False), name
        assert files["report.md"].count(f"{name} is not determined by these data") == said


@pytest.fixture(scope="module")
def plain_csv(tmp_path_factory):
    """``examples/your-own-csv`` with its ``[variants]`` table removed: the offset variant
    (one of the adequacy tests) and the automatic variants are the structures the rules
    see."""
    path = EXAMPLES / "your-own-csv" / "run.toml"
    text = path.read_text(encoding="utf-8")
    start, end = text.index("[variants]"), text.index("[mcmc]")
    tmp = tmp_path_factory.mktemp("plain-csv")
    for other in path.parent.glob("*.csv"):
        (tmp / other.name).write_bytes(other.read_bytes())
    (tmp / "run.toml").write_text(text[:start] + text[end:], encoding="utf-8")
    run = load_run(tmp / "run.toml")
    assert not run.variants.labels
    return fit_run(run, tmp / "out", mcmc=False, progress=False).result


def test_a_plain_run_file_applies_the_offset_rule(plain_csv):
    """Without ``[variants]`` the misfit-offset rule is still evaluated: the adequacy tests
    fail, the offset variant is fitted (with the radiometer's stated 0.5 K) and gives the
    albedo its own best fit, and the albedo's interval misses the radiometers' value."""
    adequacy = plain_csv["model_adequacy"]
    assert adequacy["verdict"] == "not adequate"
    assert adequacy["offset_variant"]["prior_sd"] == {"radiometer": 0.5}
    assert "albedo" in adequacy["offset_variant"]["values"]
    lo, hi = plain_csv["parameters"]["albedo"]["ci90"]
    assert not lo <= _alamosa() <= hi


def test_a_plain_run_file_fits_the_automatic_variants(plain_csv):
    """The model fails the adequacy tests and the file declares no variant, so the two
    automatic structures are fitted: the other noise model (this run is AR(1): white) and
    the other convection (this run is flat plate: simple)."""
    variants = plain_csv["model_variants"]
    assert {(v["field"], v["choice"]) for v in variants.values()} == {
        ("noise", "white"),
        ("convection", "simple"),
    }
    assert all("(automatic)" in label for label in variants)


def test_a_plain_run_file_does_not_call_the_wrong_albedo_determined(plain_csv):
    albedo = plain_csv["parameters"]["albedo"]
    assert albedo["determined"] is False and albedo["reasons"], albedo
