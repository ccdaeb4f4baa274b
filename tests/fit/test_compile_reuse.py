"""fit_problem compiles once per structure and length bucket (issue: reused compiled solves).

Each case builds its problems anew from run files on the embedded SURFRAD day, as a
calibration script looping over logs does: new ``Run``, new scene arrays, new
observations. The padded, data-as-argument path must give the same fit as
``least_squares`` on the problem's own (unpadded) residuals.
"""

from __future__ import annotations

import math
from pathlib import Path

import jax
import numpy as np
import pytest

import invphys
from invphys.build import build_problem
from invphys.fit import Param, fit_problem, least_squares
from invphys.fit import _least_squares as ls_mod
from invphys.fit._problem import padded_length

jax.config.update("jax_enable_x64", True)

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "surfrad-alamosa" / "run.toml"


def _run(tmp_path: Path, end_hour: int, step: str = "10min"):
    text = EXAMPLE.read_text()
    text = text.replace('time_step = "2min"', f'time_step = "{step}"')
    text = text.replace(
        "[model]\n",
        '[model]\nstart = "2016-01-01T00:00:00+00:00"\n'
        f'end = "2016-01-01T{end_hour:02d}:00:00+00:00"\n',
        1,
    )
    path = tmp_path / f"run_{end_hour}.toml"
    path.write_text(text)
    return invphys.load_run(path)


def test_padded_length_is_at_most_an_eighth_longer():
    for n in range(1, 5000):
        b = padded_length(n)
        assert b >= n
        assert b <= max(n, math.floor(n * 1.125))
    # few buckets: every length from 600 to 720 steps falls in at most three
    assert len({padded_length(n) for n in range(600, 721)}) <= 3


def test_new_problems_of_one_bucket_reuse_the_compiled_solver(tmp_path):
    run_a = _run(tmp_path, 22)
    run_b = _run(tmp_path, 23)
    pa, pb = build_problem(run_a), build_problem(run_b)
    na, nb = (len(p.observations[0].values) for p in (pa, pb))
    assert na != nb and padded_length(na) == padded_length(nb)

    fa = fit_problem(pa)
    cached = ls_mod._solve_jit._cache_size()
    fb = fit_problem(pb)
    assert ls_mod._solve_jit._cache_size() == cached, "a new Problem of the same bucket retraced"
    assert fa.result.converged and fb.result.converged

    # a length in another bucket compiles once more, and only once
    run_c = _run(tmp_path, 16)
    pc = build_problem(run_c)
    assert padded_length(len(pc.observations[0].values)) != padded_length(na)
    fit_problem(pc)
    assert ls_mod._solve_jit._cache_size() == cached + 1


@pytest.mark.parametrize("end_hour", [23])
def test_padded_fit_equals_the_unpadded_least_squares(tmp_path, end_hour):
    """Independent path: least_squares on Problem.residuals (no padding, data as constants)
    at the same noise scales gives the same best fit, chi-square and standard errors."""
    problem = build_problem(_run(tmp_path, end_hour))
    n = len(problem.observations[0].values)
    assert padded_length(n) > n  # the case pads
    pf = fit_problem(problem)
    scaled = pf.problem  # the last round's scales and rho
    params = {**scaled.physical_params}
    for o in scaled.observations:
        if o.noise == "ar1":
            rho = scaled.noise_params[f"rho_{o.name}"].value  # the last round's rho
            params[f"rho_{o.name}"] = Param(rho, fixed=True)
    ref = least_squares(scaled.residuals, params)
    got = pf.result
    assert got.n_data == ref.n_data == sum(o.n_valid for o in scaled.observations)
    assert got.residual.shape == ref.residual.shape
    assert got.jacobian.shape == ref.jacobian.shape
    for k in ref.free:
        assert math.isclose(got.values[k], ref.values[k], rel_tol=1e-7, abs_tol=1e-9), k
        assert math.isclose(got.stderr[k], ref.stderr[k], rel_tol=1e-5), k
    assert math.isclose(got.chi2, ref.chi2, rel_tol=1e-8)
    # residuals in W m-2 agree to the solvers' tolerance (values to 1e-7 relative)
    np.testing.assert_allclose(got.residual, ref.residual, rtol=1e-6, atol=1e-6)
