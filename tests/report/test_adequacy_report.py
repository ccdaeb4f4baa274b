"""The model-adequacy verdict in result.json and the report: the first sentence when it fails,
said once, with advice naming only options that exist (or labelled planned)."""

import json

from invphys.fit._adequacy import Adequacy, AdequacyTest, OffsetVariant
from invphys.report import render_report
from invphys.report._adequacy import NOT_ADEQUATE, adequacy_dict

from .test_report import _result

FIRST = "The model does not describe these data; the intervals are conditional on the model."


def _adequacy(slow_passed: bool, offset_passed: bool = True) -> Adequacy:
    off = OffsetVariant(
        offsets={"uw_ir": 2.5},
        offset_stderr={"uw_ir": 0.4},
        prior_sd={"uw_ir": 3.0},
        values={"albedo": 0.25},
        stderr={"albedo": 0.01},
        delta_log_likelihood=1.0 if offset_passed else 19.0,
        p_value=0.16 if offset_passed else 7e-10,
    )
    tests = (
        AdequacyTest("ljung_box", "uw_ir", 25.0, 19, 0.16, 0.48, None, True),
        AdequacyTest("runs", "uw_ir", -0.5, None, 0.6, 0.6, None, True),
        AdequacyTest(
            "offset",
            None,
            off.delta_log_likelihood,
            1,
            off.p_value,
            min(1.0, 3 * off.p_value),
            2.0,
            offset_passed,
        ),
        AdequacyTest("slow_misfit", "uw_ir", 3 * 3600.0, None, None, None, 3600.0, slow_passed),
    )
    return Adequacy(adequate=slow_passed and offset_passed, tests=tests, offset=off)


def _render(tmp_path, adequacy):
    block = adequacy_dict(
        adequacy, kinds={"uw_ir": "longwave_up"}, units={"uw_ir": "W m-2"}, conduction="slab"
    )
    (tmp_path / "result.json").write_text(json.dumps(_result(model_adequacy=block)))
    md, html = render_report(tmp_path)
    return block, md.read_text(), html.read_text()


def test_failed_verdict_is_the_first_sentence_once(tmp_path):
    block, md, html = _render(tmp_path, _adequacy(slow_passed=False, offset_passed=False))
    assert block["verdict"] == NOT_ADEQUATE
    summary = md.split("## Summary", 1)[1].lstrip()
    assert summary.startswith(FIRST)
    assert md.count("does not describe these data") == 1
    assert html.count("does not describe these data") == 1
    assert "correlation time 3.0 h" in summary and "Δ log L = 19" in summary
    # advice: the conduction models this fit did not use, the offset, the state-space likelihood
    assert '"soil_column" or "interior_node" or "semi_infinite"' in summary
    assert '"slab" or' not in summary  # this fit's own
    assert "[sensors.calibration] offset" in summary
    assert "reflected-shortwave" in summary
    assert "state-space likelihood for slow model error (`[model] process_noise = true`" in summary
    assert "planned" not in summary
    # the tests table of the diagnostics
    assert md.count("| FAILED |") == 2


def test_adequate_model_says_nothing_first(tmp_path):
    block, md, _ = _render(tmp_path, _adequacy(slow_passed=True))
    assert block["verdict"] == "adequate" and block["advice"] == []
    assert "does not describe" not in md
    assert md.split("## Summary", 1)[1].lstrip().startswith("Model:")


def test_no_fusion_advice_when_a_pyranometer_was_fitted(tmp_path):
    block = adequacy_dict(
        _adequacy(slow_passed=False),
        kinds={"uw_ir": "longwave_up", "uw_solar": "reflected_shortwave"},
        units={},
        conduction="interior_node",
    )
    text = " ".join(block["advice"])
    assert "reflected-shortwave" not in text and '"slab" or "semi_infinite"' in text
