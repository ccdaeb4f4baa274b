"""Test configuration: float64 on, rank promotion raises (broadcasting must be explicit)."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_rank_promotion", "raise")

from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

REFERENCE = Path(__file__).resolve().parent / "reference_data"

# ArviZ once per worker, through invphys' import (which survives the race of two xdist
# workers writing ArviZ's once-a-day stamp file at the same moment); the test modules'
# own ``import arviz`` then finds it in sys.modules.
from invphys.fit._diagnostics import _arviz  # noqa: E402

_arviz()


@pytest.fixture(scope="session")
def reference_dir() -> Path:
    """Folder of vendored reference data (each file has a provenance header)."""
    return REFERENCE


@pytest.fixture(scope="session")
def check_result_schema():
    """``check(result)``: assert that a result.json content validates against the JSON
    Schema shipped in the package (jsonschema, draft 2020-12), listing the first errors."""
    import jsonschema

    from invphys.report import result_schema

    validator = jsonschema.Draft202012Validator(result_schema())

    def check(result: dict) -> None:
        errors = sorted(validator.iter_errors(result), key=lambda e: list(e.absolute_path))
        assert not errors, "\n".join(
            f"{'/'.join(map(str, e.absolute_path)) or '(top)'}: {e.message}" for e in errors[:10]
        )

    return check


@pytest.fixture(autouse=True, scope="module")
def _release_compiled_programs():
    """After each test module, drop JAX's compiled programs: a worker of the full suite
    otherwise keeps every program the suite compiled. Measured on tests/models in one
    process: peak RSS 4.1 GB kept, 1.5 GB released per module (and no slower); in the full
    suite a worker kept growing past 6 GB."""
    yield
    import gc

    jax.clear_caches()
    gc.collect()
