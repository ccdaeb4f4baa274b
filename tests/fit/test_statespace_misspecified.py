"""Misspecified synthetic check of the state-space fit (issue #17): albedo's coverage.

The data: a 5-cell dry-soil slab (``_ss_synthetic.SLAB_TRUTH``: 0.5 m, k 0.3 W m⁻¹ K⁻¹,
ρc 1.28 MJ m⁻³ K⁻¹, adiabatic bottom) under the demo's drivers at 10-min steps, albedo
0.25, LW↑ with a +3 W m⁻² offset and white σ = 1 W m⁻², 100 replicates, fixed seed. Both
fits use the interior node (R and C free, emissivity and convection scale at the truth):
the AR(1) least-squares fit (:func:`invphys.fit.fit_problem`, 90 % interval
albedo ± 1.645 stderr) and the state-space fit (interior process noise and σ free, joint
Laplace). The issue's rule: the state space covers albedo 0.25 in ≥ 80 % of the
replicates, **or** every replicate whose interval misses has albedo ``determined: false``.
The Monte-Carlo sd of a coverage estimate near 0.8 over 100 replicates is 4 %.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from invphys.build import build_problem, load_run
from invphys.fit import Observation, Param, fit_problem
from invphys.fit._problem import Problem

from ._ss_synthetic import (
    SLAB_TRUTH,
    Z90,
    demo_scene,
    determined,
    fit_params,
    fit_replicates,
    intervals,
    slab_data,
)

jax.config.update("jax_enable_x64", True)

N_REP = 100
ALBEDO = SLAB_TRUTH["albedo"]


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("mis")
    ys = slab_data(tmp, N_REP, seed=20260418)
    scene, n, dt = demo_scene(tmp, "10min")
    return tmp, ys, scene, n, dt


@pytest.fixture(scope="module")
def ar1(data):
    """Per replicate the AR(1) fit's albedo and its standard error."""
    tmp, ys, *_ = data
    node = build_problem(load_run(tmp / "run_10min.toml"))
    params = dict(node.physical_params)
    params["emissivity"] = Param(SLAB_TRUTH["emissivity"], fixed=True)
    params["convection_scale"] = Param(SLAB_TRUTH["convection_scale"], fixed=True)
    params["albedo"] = Param(ALBEDO, lower=0.02, upper=0.9)
    unit = node.observations[0].unit
    out = []
    for y in ys:
        obs = Observation("uw_ir", y, unit=unit, noise="ar1")
        f = fit_problem(Problem(node.predict, params, [obs], scene=node.scene))
        out.append((float(f.result.values["albedo"]), float(f.result.stderr["albedo"])))
    return np.array(out)


@pytest.fixture(scope="module")
def state_space(data):
    _, ys, scene, n, dt = data
    params = fit_params()
    params["heat_capacity"] = Param(1.0e5, lower=1.0e3, upper=1.0e7)
    fits = fit_replicates(scene, n, dt, jnp.asarray(ys), params)
    iv = intervals(fits, params)["albedo"]
    inside = (iv[:, 0] <= ALBEDO) & (ALBEDO <= iv[:, 1])
    return inside, determined(fits, params, "albedo")


@pytest.mark.slow
def test_ar1_albedo_interval_misses_the_slab(ar1):
    """The AR(1) fit of the wrong model is confidently wrong (the issue's motivation):
    its 90 % interval covers the true albedo in under half the replicates."""
    cover = np.mean(np.abs(ar1[:, 0] - ALBEDO) <= Z90 * ar1[:, 1])
    assert cover < 0.5, cover


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="measured 100 replicates: state-space coverage 0.00 (albedo 0.134 +- 0.011 against "
    "0.25), albedo determined in 100 of the 100 misses (white innovations, nothing at a bound); "
    "AR(1) coverage 0.00; docs/validation.md",
)
def test_state_space_albedo_covers_or_says_not_determined(state_space):
    inside, det = state_space
    assert inside.mean() >= 0.80 or not np.any(det & ~inside), (
        inside.mean(),
        int(np.sum(det & ~inside)),
    )
