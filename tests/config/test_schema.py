"""The run-file schema: generated docs, the converter's errors, one declaration per key."""

import dataclasses
import pathlib

import numpy as np
import pytest

from invphys.config import _schema, read_spec
from invphys.config._convert import keys_of
from invphys.config._docs import render
from invphys.io import PhysicalRangeError, RunFileError
from invphys.models.atmosphere import standard_pressure

ROOT = pathlib.Path(__file__).resolve().parents[2]

SCHEMA_CLASSES = [
    obj
    for obj in vars(_schema).values()
    if isinstance(obj, type) and dataclasses.is_dataclass(obj) and keys_of(obj)
]

MINIMAL = """
[site]
latitude = 37.70
longitude = -105.92
elevation = 2317.0
[logs.surfrad]
format = "surfrad"
[model]
conduction = "semi_infinite"
time_step = "2min"
[[surfaces]]
material = "dry_soil"
[surfaces.parameters.albedo]
[[sensors]]
name = "uw_ir"
kind = "longwave_up"
log = "surfrad"
column = "uw_ir"
"""


def test_run_files_page_is_generated_from_the_schema():
    page = (ROOT / "docs" / "run-files.md").read_text(encoding="utf-8")
    assert render(page) == page, "docs/run-files.md is stale: run python -m invphys.config"


def test_every_schema_class_has_a_table_in_the_page():
    page = (ROOT / "docs" / "run-files.md").read_text(encoding="utf-8")
    for cls in SCHEMA_CLASSES:
        assert f"<!-- keys: {cls.__name__} -->" in page, cls.__name__
    assert "<!-- keys: PARAMETERS -->" in page


def test_every_key_is_documented():
    for cls in SCHEMA_CLASSES:
        for name, k in keys_of(cls):
            assert k.doc.strip(), f"{cls.__name__}.{name} has no documentation"


def test_settings_are_the_schema_fields(tmp_path):
    """The normalised settings hold exactly the declared keys, defaults filled in."""
    (tmp_path / "run.toml").write_text(MINIMAL)
    spec = read_spec(tmp_path / "run.toml")
    for section, cls in (
        ("fit", _schema.FitSpec),
        ("mcmc", _schema.MCMCSpec),
        ("output", _schema.OutputSpec),
        ("site", _schema.SiteSpec),
    ):
        assert set(spec.settings[section]) == {n for n, _ in keys_of(cls)}
    assert spec.settings["mcmc"]["moves"] == "de"
    assert spec.settings["fit"] == {
        "method": "lm",
        "loss": "linear",
        "f_scale": 1.0,
        "max_steps": 2000,
        "sensor_contributions": None,  # on for 2-3 sensors (workflow decides)
    }


@pytest.mark.parametrize(
    ("section", "line", "error", "message"),
    [
        (
            "[fit]",
            "f_scale = 0",
            RunFileError,
            r"\[fit\] f_scale = 0.0: expected a positive number; found 0",
        ),
        ("[fit]", "method = 'doglegg'", RunFileError, r'did you mean "dogleg"'),
        ("[mcmc]", "walkers = 31", RunFileError, r"walkers = 31: expected an even number"),
        ("[mcmc]", "burn = 5000", RunFileError, r"expected 0 <= burn < steps = 2000"),
        ("[mcmc]", "moves = 'walk'", RunFileError, r"expected one of de, stretch"),
        ("[mcmc]", "sampler = 'nut'", RunFileError, r'did you mean "nuts"'),
        ("[mcmc]", "thin = 0", RunFileError, r"thin = 0: expected an integer >= 1"),
        ("[output]", "folder = 'x'", RunFileError, r'unknown key.*did you mean "dir"|unknown key'),
    ],
)
def test_converter_errors_name_key_line_and_expectation(tmp_path, section, line, error, message):
    text = MINIMAL + f"\n{section}\n{line}\n"
    (tmp_path / "run.toml").write_text(text)
    with pytest.raises(error, match=message) as info:
        read_spec(tmp_path / "run.toml")
    n = text.splitlines().index(line) + 1
    assert f"line {n}" in str(info.value)


def test_site_ranges_are_physical_errors(tmp_path):
    (tmp_path / "run.toml").write_text(MINIMAL.replace("latitude = 37.70", "latitude = 97.0"))
    with pytest.raises(PhysicalRangeError, match=r"latitude = 97.0: expected a latitude in"):
        read_spec(tmp_path / "run.toml")


def test_read_spec_reads_no_log(tmp_path):
    """The config stage checks the run file only: a missing log is the build stage's error."""
    text = MINIMAL.replace('format = "surfrad"', 'format = "surfrad"\npath = "nowhere.dat"')
    (tmp_path / "run.toml").write_text(text)
    spec = read_spec(tmp_path / "run.toml")
    assert spec.logs["surfrad"].path == tmp_path / "nowhere.dat"


def test_standard_pressure_matches_the_1976_standard_atmosphere():
    """U.S. Standard Atmosphere 1976 (NOAA-S/T 76-1562), Table I, geopotential altitude."""
    z = np.array([0.0, 1000.0, 2000.0, 5000.0, 8000.0])
    published = np.array([101325.0, 89874.6, 79495.2, 54019.9, 35599.8])
    np.testing.assert_allclose(standard_pressure(z), published, rtol=2e-6)


def test_standard_pressure_agrees_with_pvlib():
    pvlib = pytest.importorskip("pvlib")
    z = np.linspace(-400.0, 9000.0, 50)
    np.testing.assert_allclose(standard_pressure(z), pvlib.atmosphere.alt2pres(z), rtol=5e-5)


def test_nuts_needs_adaptation_and_no_walker_count(tmp_path):
    (tmp_path / "run.toml").write_text(MINIMAL + "\n[mcmc]\nsampler = 'nuts'\nburn = 0\n")
    with pytest.raises(RunFileError, match=r'burn >= 1 with sampler = "nuts"'):
        read_spec(tmp_path / "run.toml")
    # walkers = 2 is too few for emcee's 3 free parameters, and irrelevant to NUTS
    (tmp_path / "run.toml").write_text(MINIMAL + "\n[mcmc]\nwalkers = 2\n")
    with pytest.raises(RunFileError, match=r"walkers = 2: expected at least 2 x the 3 free"):
        read_spec(tmp_path / "run.toml")
    (tmp_path / "run.toml").write_text(MINIMAL + "\n[mcmc]\nsampler = 'nuts'\nwalkers = 2\n")
    assert read_spec(tmp_path / "run.toml").mcmc.sampler == "nuts"


def test_variants_table(tmp_path):
    """[variants]: each entry one variant, in the file's order; absent, the settings (and so
    run_sha256) are those of a run without the key."""
    (tmp_path / "run.toml").write_text(MINIMAL)
    plain = read_spec(tmp_path / "run.toml")
    assert "variants" not in plain.settings and plain.variants.labels == ()
    (tmp_path / "run.toml").write_text(
        MINIMAL + '\n[variants]\nnoise = ["white"]\nconvection = ["simple", "forced_only"]\n'
    )
    spec = read_spec(tmp_path / "run.toml")
    assert [(f, c) for _, f, c in spec.variants.labels] == [
        ("noise", "white"),
        ("convection", "simple"),
        ("convection", "forced_only"),
    ]
    assert spec.settings["variants"] == {
        "noise": ["white"],
        "convection": ["simple", "forced_only"],
        "stacking": False,
        "automatic": True,
    }


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ('noise = ["red"]', r"expected an array of noise models: ar1, white; found 'red'"),
        ('convection = ["simple", "simple"]', r"expected distinct convection models"),
        ('noise = "white"', r"expected an array"),
        ('conduction = ["slab"]', r"unknown key"),
    ],
)
def test_variants_errors(tmp_path, line, message):
    (tmp_path / "run.toml").write_text(MINIMAL + f"\n[variants]\n{line}\n")
    with pytest.raises(RunFileError, match=message):
        read_spec(tmp_path / "run.toml")
