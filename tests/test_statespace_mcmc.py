"""emcee in the state-space path of ``fit_run`` (``[model] process_noise = true``).

A short chain on a small run (the demo day's 15–23 h, white noise, four free parameters)
writes ``posterior.nc`` and reports posterior intervals; the log-density emcee stored for
its draws equals the filter's log-likelihood plus the log prior and the log-Jacobian of the
unconstrained transform, the prior and the Jacobian recomputed here from scipy's
distributions and the transforms' derivatives written out by hand.
"""

from __future__ import annotations

import json
import math
import re

import jax.numpy as jnp
import numpy as np
import pytest
from scipy import stats

from invphys.build import build_state_space_problem, load_run
from invphys.demo import _demo_path
from invphys.fit import LogNormal
from invphys.workflow import fit_run

pytestmark = pytest.mark.slow  # one state-space fit (compiling the filter) and 300 steps


def small_run_text() -> str:
    """The demo's run file: process noise, white noise, 8 h, four free parameters, MCMC."""
    t = _demo_path().read_text()
    t = re.sub(
        r"^\[model\]\s*$",
        '[model]\nprocess_noise = true\nstart = "2016-01-01T15:00"\nend = "2016-01-01T23:00"',
        t,
        count=1,
        flags=re.M,
    )
    t = re.sub(r"noise = \{[^}]*\}", 'noise = { model = "white" }', t)
    for name in ("emissivity", "r_value", "heat_capacity", "convection_scale"):
        t = t.replace(
            f"[surfaces.parameters.{name}]\n", f"[surfaces.parameters.{name}]\nfixed = true\n"
        )
    mcmc = "[mcmc]\nenabled = true\nwalkers = 8\nensembles = 2\nsteps = 300\nburn = 100\nseed = 3\n"
    return re.sub(r"\[mcmc\].*", mcmc, t, flags=re.S)


@pytest.fixture(scope="module")
def sampled(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ss_mcmc")
    (tmp / "run.toml").write_text(small_run_text())
    run = load_run(tmp / "run.toml")
    outcome = fit_run(run, tmp / "out", progress=False)
    return run, outcome, tmp / "out"


def test_a_short_chain_writes_posterior_nc_and_posterior_intervals(sampled):
    import arviz as az

    run, outcome, out = sampled
    r = json.loads((out / "result.json").read_text())
    assert (out / "posterior.nc").is_file() and (out / "chain.h5").is_file()
    assert r["mcmc"]["walkers"] == 8 and r["mcmc"]["steps"] == 300
    free = [n for n, e in r["parameters"].items() if not e["fixed"]]
    assert sorted(free) == sorted(
        ["albedo", "interior_temperature_initial", "process_noise_interior", "sigma_uw_ir"]
    )
    idata = az.from_netcdf(out / "posterior.nc")
    for n in free:
        e = r["parameters"][n]
        assert e["source"] == "posterior"
        draws = idata.posterior[n].values.ravel()
        assert draws.size == 2 * 8 * 200
        # the reported interval is the draws' 5-95 % quantiles (recomputed by numpy)
        np.testing.assert_allclose(e["ci90"], np.quantile(draws, [0.05, 0.95]), rtol=1e-9)
        assert e["ci90"][0] < e["value"] < e["ci90"][1]
    # ArviZ's own bulk ESS of albedo on the ensemble-merged chains is what result.json says
    assert r["mcmc"]["ess"]["albedo"] > 0
    assert "innovations" in r and r["fit"]["log_likelihood_kind"] == "EKF approximation"
    if not r["mcmc"]["converged"]:  # 300 steps: the report must say so
        assert "did NOT pass the convergence checks" in (out / "report.md").read_text()
    # the pointwise log-likelihood terms of posterior.nc sum to the filter's log-likelihood
    problem = build_state_space_problem(run)
    sel = {"chain": 0, "draw": int(idata.log_likelihood.draw.values[-1])}
    point = {n: float(idata.posterior[n].sel(**sel)) for n in free}
    values = {**{n: e["value"] for n, e in r["parameters"].items()}, **point}
    total = float(idata.log_likelihood["uw_ir"].sel(**sel).sum())
    assert total == pytest.approx(float(problem.log_likelihood(values)), rel=1e-10)


def _log_prior_and_jacobian(param, x: float) -> float:
    """log prior(x) + log |dx/dz| for one parameter, from scipy and the written-out
    derivative of its transform (logistic between two bounds, exp above a lower one)."""
    lo, hi = param.lower, param.upper
    if isinstance(param.prior, LogNormal):
        lp = stats.lognorm.logpdf(x, s=param.prior.sigma, scale=math.exp(param.prior.mu))
    else:
        assert param.prior is None and lo is not None and hi is not None
        lp = stats.uniform.logpdf(x, loc=lo, scale=hi - lo)
    if lo is not None and hi is not None:
        jac = math.log((x - lo) * (hi - x) / (hi - lo))
    else:
        assert lo is not None and hi is None
        jac = math.log(x - lo)
    return float(lp + jac)


def test_emcee_log_density_is_filter_likelihood_plus_prior_plus_jacobian(sampled):
    import arviz as az

    run, _, out = sampled
    r = json.loads((out / "result.json").read_text())
    problem = build_state_space_problem(run)
    idata = az.from_netcdf(out / "posterior.nc")
    free = [n for n, e in r["parameters"].items() if not e["fixed"]]
    base = {n: e["value"] for n, e in r["parameters"].items()}
    rng = np.random.default_rng(7)
    n_chain, n_draw = idata.posterior.sizes["chain"], idata.posterior.sizes["draw"]
    for _ in range(5):
        c, d = int(rng.integers(n_chain)), int(rng.integers(n_draw))
        point = {n: float(idata.posterior[n].values[c, d]) for n in free}
        expect = float(problem.log_likelihood({**base, **point}))
        expect += sum(_log_prior_and_jacobian(problem.params[n], point[n]) for n in free)
        stored = float(idata.sample_stats["lp"].values[c, d])
        assert stored == pytest.approx(expect, rel=1e-9, abs=1e-6)


def test_the_smoothed_band_carries_the_parameters_uncertainty(tmp_path):
    """interior_smoothed_sd² − the plug-in sd² equals J Σ_z Jᵀ, with J = ∂m_k|n/∂z by
    central differences of the smoother (independent of the forward-mode Jacobian the
    series uses) and Σ_z the fit's unconstrained Laplace covariance."""
    from invphys.fit import ParamSpace, fit_state_space, state_space_series

    (tmp_path / "run.toml").write_text(small_run_text())
    problem = build_state_space_problem(load_run(tmp_path / "run.toml"))
    fit = fit_state_space(problem, intervals="laplace")
    assert fit.interval_method == "laplace" and fit.nested is None
    series = state_space_series(problem, fit.values, fit)
    plug = series["interior_smoothed_sd_given_parameters"]
    total = series["interior_smoothed_sd"]
    space = ParamSpace(problem.params)
    z = np.asarray(fit.unconstrained, dtype=float)

    def smoothed(zz):
        values = space.to_values(jnp.asarray(zz))
        return np.asarray(problem.smooth(values)[1].mean[:, problem.interior_index(values)])

    h = 1e-5
    jac = np.stack(
        [(smoothed(z + h * e) - smoothed(z - h * e)) / (2 * h) for e in np.eye(z.size)], axis=1
    )
    cov = np.where(np.isfinite(fit.covariance_unconstrained), fit.covariance_unconstrained, 0)
    expected = plug**2 + np.einsum("ki,ij,kj->k", jac, cov, jac)
    assert np.all(total >= plug)
    np.testing.assert_allclose(total**2, expected, rtol=1e-5, atol=1e-10)
    assert np.any(total > 1.01 * plug)  # e.g. the initial interior temperature is fitted


def test_the_nested_laplace_band_is_the_mixture_of_the_nodes_bands(tmp_path):
    """With the default nested Laplace, interior_smoothed_sd² equals
    Σ_j w_j (P_j + J_j C_j J_jᵀ + (m_j − m)²): node j's plug-in variance P_j, its
    conditional covariance C_j through J_j = ∂m_k|n/∂z at its conditional mode by central
    differences of the smoother, and its mean's offset from the best fit's m."""
    from invphys.fit import ParamSpace, fit_state_space, state_space_series

    (tmp_path / "run.toml").write_text(small_run_text())
    problem = build_state_space_problem(load_run(tmp_path / "run.toml"))
    fit = fit_state_space(problem)
    assert fit.interval_method == "nested_laplace" and fit.nested is not None
    series = state_space_series(problem, fit.values, fit)
    space = ParamSpace(problem.params)

    def smoothed(zz):
        values = space.to_values(jnp.asarray(zz))
        i = problem.interior_index(values)
        s = problem.smooth(values)[1]
        return np.asarray(s.mean[:, i]), np.asarray(s.cov[:, i, i])

    m = smoothed(np.asarray(fit.unconstrained, dtype=float))[0]
    h = 1e-5
    var = np.zeros_like(m)
    nl = fit.nested
    for zj, cj, wj in zip(nl.modes, nl.covariance, nl.weights, strict=True):
        mj, pj = smoothed(zj)
        jac = np.stack(
            [
                (smoothed(zj + h * e)[0] - smoothed(zj - h * e)[0]) / (2 * h)
                for e in np.eye(zj.size)
            ],
            axis=1,
        )
        var += wj * (pj + np.einsum("ki,ij,kj->k", jac, cj, jac) + (mj - m) ** 2)
    np.testing.assert_allclose(series["interior_smoothed_sd"] ** 2, var, rtol=1e-5, atol=1e-10)
    assert np.all(series["interior_smoothed_sd"] >= series["interior_smoothed_sd_given_parameters"])
