"""``invphys demo --all-variants``: the soil-column structure in the demo's variants list
(the fits themselves are slow: docs/validation.md times them)."""

from invphys.build import load_run
from invphys.cli import build_parser
from invphys.demo import _demo_path, _variant_runs


def test_all_variants_adds_the_soil_column_structure():
    run = load_run(_demo_path())
    plain = _variant_runs(run)
    full = _variant_runs(run, all_variants=True)
    assert [v[0] for v in full[: len(plain)]] == [v[0] for v in plain]
    extra = full[len(plain) :]
    assert [noise for _, _, noise in extra] == ["ar1", "white"]
    soil = extra[0][1]
    assert soil.model.conduction == "soil_column" and soil.model.spin_up == "cyclic"
    assert soil.surfaces[0].albedo_model == "zenith"
    assert "uw_ir.offset" in soil.sensors[0].params
    assert soil.n_steps == run.n_steps  # the same day and steps as the demo
    assert build_parser().parse_args(["demo", "--all-variants"]).all_variants
    assert not build_parser().parse_args(["demo"]).all_variants
