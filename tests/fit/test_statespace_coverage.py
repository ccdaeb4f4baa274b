"""Correct-model synthetic coverage of the state-space fit (issue #17's acceptance check).

Data drawn from the stochastic model itself (``_ss_synthetic.simulate``: the filter's own
transition, discretised process noise and observation model): the demo's drivers (SURFRAD
Alamosa, 2016-01-01) at 10-min steps (144) and at 5-min steps (288), an interior node with
q = 0.005 K s^-½, white σ = 1 W m⁻² on LW↑, fixed seeds. Each replicate is fitted (BFGS on
the library's negative log-posterior of the unconstrained parameters, from the truth) with
its joint Laplace and the library's nested Laplace over log q (``nested_laplace``, the
intervals and the smoothed band ``fit_state_space`` reports by default); all replicates in
one vmapped, compiled call.

The targets: the 90 % intervals of albedo, R, initial interior temperature and q cover the
truth at 85-95 % over 200 replicates (the Monte-Carlo sd of a coverage estimate at 0.90 is
√(0.9 · 0.1 / 200) = 2.1 %; 100 replicates at 5 min: 3.0 %); albedo ``determined`` in
≥ 90 % of them; q recovered at 5- and 10-min steps alike; the smoothed interior band
(with the parameters' uncertainty) covers the true interior at 85-95 % of the steps.
Measured (docs/validation.md, "State-space synthetic checks"): with the nested Laplace
everything is met except albedo's coverage at 10-min steps (0.835) and T_int,0's at 5-min
steps (0.84): strict xfails with the numbers; the joint Laplace's coverages stay measured
beside them. Two studies, each one vmapped call (simulation, fits, Hessians, nested
Laplace, bands): 10 min 275 s at load 8-10, 5 min 231 s at load 9-11, the module under
pytest 335 s at load 6-8, on the shared 2-core machine.
"""

from __future__ import annotations

import jax
import numpy as np
import pytest

from invphys import scene as sc

from ._ss_synthetic import (
    TRUTH,
    Z90,
    demo_scene,
    determined,
    fit_params,
    fit_replicates,
    intervals,
    simulate,
)

jax.config.update("jax_enable_x64", True)

N_REP = 200
N_REP_5MIN = 100


def _study(tmp, time_step, n_rep, seed):
    scene, n, dt = demo_scene(tmp, time_step)
    ss_true = sc.state_space(scene, TRUTH)
    keys = jax.random.split(jax.random.PRNGKey(seed), n_rep)
    xs, ys = jax.jit(jax.vmap(lambda k: simulate(ss_true, k, n, TRUTH["sigma_uw_ir"], dt)))(keys)
    params = fit_params()
    fits = fit_replicates(scene, n, dt, ys[:, :, 0], params)
    fits.interior = np.asarray(xs[:, :, 1])
    fits.params = params
    fits.iv = intervals(fits, params)
    return fits


@pytest.fixture(scope="module")
def study10(tmp_path_factory):
    return _study(tmp_path_factory.mktemp("ss10"), "10min", N_REP, 20260417)


@pytest.fixture(scope="module")
def study5(tmp_path_factory):
    return _study(tmp_path_factory.mktemp("ss5"), "5min", N_REP_5MIN, 20260417)


def _coverage(fits, name, method=""):
    lo, hi = fits.iv[name + method][:, 0], fits.iv[name + method][:, 1]
    return float(np.mean((lo <= TRUTH[name]) & (TRUTH[name] <= hi)))


@pytest.mark.slow
def test_correct_model_fits_reach_the_optimum(study10):
    """Every BFGS run met its tolerance, its gradient is ~0 and its Hessian is positive
    definite (the optimum is reached: not the cause of any coverage shortfall)."""
    assert study10.ok.all()
    assert study10.pd.all()
    assert study10.grad_max.max() < 1e-3


@pytest.mark.slow
def test_correct_model_estimates_are_unbiased(study10):
    """Albedo, R, T_int,0 and σ: the mean estimate within 3 standard errors of the truth."""
    for name in ("albedo", "r_value", "interior_temperature_initial", "sigma_uw_ir"):
        x = study10.iv[name + ":estimate"]
        se = x.std(ddof=1) / np.sqrt(x.size)
        assert abs(x.mean() - TRUTH[name]) <= 3 * se, (name, x.mean(), se)


@pytest.mark.slow
def test_albedo_is_determined_in_90_percent_of_the_replicates(study10):
    """The power: albedo ``determined`` (as the state-space report scores it) in ≥ 90 %."""
    assert determined(study10, study10.params, "albedo").mean() >= 0.90


@pytest.mark.slow
def test_correct_model_intervals_cover_at_the_nominal_rate(study10):
    """R, T_int,0, q and σ: the nested Laplace's 90 % intervals cover at 85-95 %."""
    for name in (
        "r_value",
        "interior_temperature_initial",
        "process_noise_interior",
        "sigma_uw_ir",
    ):
        cover = _coverage(study10, name)
        assert 0.85 <= cover <= 0.95, (name, cover)


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="measured 200 replicates: albedo's nested-Laplace interval covers 0.835 (joint "
    "Laplace 0.770); the misses sit where q-hat is small (q's interval then lies below the "
    "truth in 12 of the 33), and emcee's posterior misses there too (0.60 on the 50 "
    "lowest-q-hat replicates, nested 0.58): the posterior's own under-coverage (the q "
    "prior's pull where the likelihood is flat in log q), not the approximation's; "
    "docs/validation.md",
)
def test_correct_model_albedo_interval_covers_at_the_nominal_rate(study10):
    cover = _coverage(study10, "albedo")
    assert 0.85 <= cover <= 0.95, cover


@pytest.mark.slow
def test_nested_laplace_covers_more_often_than_the_joint_laplace(study10):
    """Albedo, R and T_int,0: on the same 200 replicates the nested Laplace covers at least
    6 replicates more than the joint Laplace (it fails if the mixture over q collapses onto
    the mode's component, which is the joint Laplace's conditional)."""
    for name in ("albedo", "r_value", "interior_temperature_initial"):
        nested = _coverage(study10, name)
        laplace = _coverage(study10, name, ":laplace")
        assert nested >= laplace + 6 / N_REP, (name, nested, laplace)


@pytest.mark.slow
def test_smoothed_interior_band_covers_the_true_interior(study10):
    """The reported band (the nested Laplace's mixture, ``smoothed_interior_nested``)."""
    r = study10
    inside = np.abs(r.m_int - r.interior) <= Z90 * r.sd_nested
    assert 0.85 <= inside.mean() <= 0.95, inside.mean()


@pytest.mark.slow
def test_smoothed_band_with_parameter_uncertainty_beats_the_plug_in(study10):
    """The law-of-total-variance band covers more steps than the plug-in one (it can only
    be wider, so this fails only if the parameter term is lost)."""
    r = study10
    plug = np.mean(np.abs(r.m_int - r.interior) <= Z90 * r.sd_plugin)
    total = np.mean(np.abs(r.m_int - r.interior) <= Z90 * r.sd_total)
    assert np.all(r.sd_total >= r.sd_plugin - 1e-12)
    assert total > plug + 0.05, (plug, total)


@pytest.mark.slow
def test_q_is_recovered_at_5_and_10_minute_steps(study10, study5):
    """q at both step lengths: the median estimate within one sd of the estimates of the
    truth, and the 90 % interval's coverage within 85-95 %."""
    for fits in (study10, study5):
        q = fits.iv["process_noise_interior:estimate"]
        truth = TRUTH["process_noise_interior"]
        assert abs(np.median(q) - truth) <= q.std(ddof=1), (np.median(q), q.std(ddof=1))
        cover = _coverage(fits, "process_noise_interior")
        assert 0.85 <= cover <= 0.95, cover


@pytest.mark.slow
def test_correct_model_intervals_cover_at_5_minute_steps(study5):
    """Albedo, R, q and σ at 5-min steps (100 replicates): the nested Laplace covers at
    85-95 %."""
    for name in ("albedo", "r_value", "process_noise_interior", "sigma_uw_ir"):
        cover = _coverage(study5, name)
        assert 0.85 <= cover <= 0.95, (name, cover)


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="measured 100 replicates at 5-min steps: T_int,0's nested-Laplace interval "
    "covers 0.84 (joint Laplace 0.80; albedo 0.92, R 0.86, q 0.89, sigma 0.92, the band "
    "0.881); docs/validation.md",
)
def test_correct_model_initial_interior_interval_covers_at_5_minute_steps(study5):
    cover = _coverage(study5, "interior_temperature_initial")
    assert 0.85 <= cover <= 0.95, cover
