"""The pure helpers of ``benchmarks/statespace_mcmc_coverage.py`` (the MCMC run itself is a
benchmark, not a test: docs/validation.md)."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest

_PATH = Path(__file__).resolve().parents[2] / "benchmarks" / "statespace_mcmc_coverage.py"


@pytest.fixture(scope="module")
def mod():
    spec = importlib.util.spec_from_file_location("statespace_mcmc_coverage", _PATH)
    m = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(m)
    return m


def test_binomial_se(mod):
    assert mod.binomial_se(0.9, 100) == pytest.approx(0.03)
    assert mod.binomial_se(1.0, 20) == 0.0
    assert math.isnan(mod.binomial_se(0.5, 0))


def test_covers_is_closed_and_false_on_nan(mod):
    assert mod.covers((1.0, 2.0), 1.0) and mod.covers((1.0, 2.0), 2.0)
    assert not mod.covers((1.0, 2.0), 2.5)
    assert not mod.covers((float("nan"), float("nan")), 1.0)


def _row(i, q, covers_mcmc, covers_nested, converged=True):
    cell = {
        "estimate": q,
        "mcmc": {"covers": covers_mcmc, "width": 2.0, "lo": 0.0, "hi": 2.0},
        "nested": {"covers": covers_nested, "width": 1.0, "lo": 0.5, "hi": 1.5},
        "laplace": {"covers": False, "width": 0.5},
    }
    return {
        "replicate": i,
        "set": "random",
        "mcmc": {"converged": converged},
        "albedo": cell,
        "process_noise_interior": cell,
    }


def test_summarise_counts_coverage_ratio_and_the_low_q_quarter(mod):
    rows = [
        _row(0, 0.001, False, False),
        _row(1, 0.004, True, True),
        _row(2, 0.005, True, False, converged=False),
        _row(3, 0.006, True, True),
    ]
    s = mod.summarise(rows, ("albedo", "process_noise_interior"))
    assert s["coverage"]["mcmc"]["albedo"]["coverage"] == 0.75
    assert s["coverage"]["mcmc"]["albedo"]["se"] == pytest.approx(math.sqrt(0.75 * 0.25 / 4))
    assert s["coverage"]["nested"]["albedo"]["coverage"] == 0.5
    assert s["coverage"]["laplace"]["albedo"]["coverage"] == 0.0
    assert s["converged"] == 3
    assert s["coverage_converged_only"]["albedo"] == pytest.approx(2 / 3)
    assert s["width_ratio_mcmc_over_nested"]["albedo"]["median"] == 2.0
    assert s["mcmc_vs_nested"]["albedo"]["verdicts_differ"] == 1
    assert s["mcmc_vs_nested"]["albedo"]["max_endpoint_shift_over_width"] == 0.5
    assert s["low_q_quarter"]["replicates"] == [0]
    assert s["low_q_quarter"]["albedo_coverage"]["mcmc"] == 0.0
    assert s["albedo_nested_misses"] == {"replicates": [0, 2], "also_missed_by_mcmc": [0]}
