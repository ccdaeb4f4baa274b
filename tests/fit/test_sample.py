"""invphys.fit.sample: analytic posterior, one compile, independent ensembles, bad input."""

import dataclasses
import types
import warnings

import emcee
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.stats import norm, truncnorm

from invphys.fit._diagnostics import _arviz
from invphys.fit._params import Param, ParamSpace
from invphys.fit._sample import (
    EnsembleStretchMove,
    SampleResult,
    initial_positions,
    sample,
)
from invphys.io import ChainFile
from invphys.report import progress_bar

# --- the analytic posterior ---------------------------------------------------------------
# Likelihood N(MU, COV) in (a, b, c) with flat priors. a is unbounded, b has both bounds
# (sigmoid transform) > 30 sd away, c a lower bound at 0 (log transform) 4 sd away.
NAMES = ("a", "b", "c")
MU = np.array([1.0, 2.0, 4.0])
SD = np.array([1.0, 1.5, 1.0])
CORR = np.array([[1.0, 0.5, -0.3], [0.5, 1.0, 0.4], [-0.3, 0.4, 1.0]])
COV = CORR * np.outer(SD, SD)
PREC = np.linalg.inv(COV)
PARAMS = {"a": Param(0.8), "b": Param(2.2, lower=-46.0, upper=50.0), "c": Param(4.1, lower=0.0)}


def log_like(values):
    x = jnp.stack([values[n] for n in NAMES]) - jnp.asarray(MU)
    return -0.5 * x @ jnp.asarray(PREC) @ x


def exact_moments():
    """Exact posterior means and sds.

    The flat priors truncate the Gaussian only at c > 0 (4 sd) and b in (-46, 50)
    (> 30 sd). c's marginal is then exactly a truncated normal (scipy); the truncation
    moves a and b by COV[i, c] / COV[c, c] × (shift of c) ≈ 1e-4 sd, far below the
    Monte-Carlo error, so their Gaussian moments are exact for the purpose. (Without
    the log-Jacobian of c's transform its mean would move by ≈ −sd²/mean = −0.25,
    ~30 Monte-Carlo errors: the test sees a missing Jacobian.)
    """
    tc = truncnorm((0.0 - MU[2]) / SD[2], np.inf, loc=MU[2], scale=SD[2])
    mean, sd = MU.copy(), SD.copy()
    mean[2], sd[2] = tc.mean(), tc.std()
    q = np.array([norm.ppf([0.05, 0.95], MU[i], SD[i]) for i in range(3)])
    q[2] = tc.ppf([0.05, 0.95])
    return mean, sd, q


@pytest.fixture(scope="module")
def gauss_result():
    return sample(
        log_like,
        {"a": 0.8, "b": 2.2, "c": 4.1},
        params=PARAMS,
        walkers=16,
        steps=4000,
        ensembles=4,
        seed=1,
        progress=False,
    )


def test_gaussian_posterior_moments_within_mcse(gauss_result):
    r = gauss_result
    az = _arviz()
    mean, sd, q = exact_moments()
    assert r.converged, r.verdict
    for i, n in enumerate(NAMES):
        draws = r.chain[r.settings["burn"] :, :, i].T  # (walker-chain, draw)
        mcse_mean = az.mcse(draws, method="mean")
        mcse_sd = az.mcse(draws, method="sd")
        mcse_q05 = az.mcse(draws, method="quantile", prob=0.05)
        mcse_q95 = az.mcse(draws, method="quantile", prob=0.95)
        est_mean = r.diagnostics.summary[n]["mean"]
        print(
            f"{n}: mean {est_mean:.4f} vs {mean[i]:.4f} (mcse {mcse_mean:.4f}); "
            f"sd {r.stderr[n]:.4f} vs {sd[i]:.4f} (mcse {mcse_sd:.4f}); "
            f"ESS {r.diagnostics.ess_bulk[n]:.0f}, R-hat {r.diagnostics.rhat[n]:.4f}, "
            f"tau {r.diagnostics.tau[n]:.1f}"
        )
        # 4 Monte-Carlo standard errors: a fixed-seed test with ~1e-4 false-alarm rate
        assert abs(est_mean - mean[i]) < 4 * mcse_mean
        assert abs(r.stderr[n] - sd[i]) < 4 * mcse_sd
        assert abs(r.ci90[n][0] - q[i, 0]) < 4 * mcse_q05
        assert abs(r.ci90[n][1] - q[i, 1]) < 4 * mcse_q95
        assert r.diagnostics.mcse_mean[n] == pytest.approx(mcse_mean, rel=1e-12)
    # the correlations: sample correlation of 256k draws (ESS ~ 10^4): sd ≈ (1-ρ²)/√ESS ≈ 0.01
    x = np.stack([r.samples[n] for n in NAMES])
    np.testing.assert_allclose(np.corrcoef(x), CORR, atol=0.04)


def test_result_is_immutable_and_complete(gauss_result):
    r = gauss_result
    assert isinstance(r, SampleResult)
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.values = {}
    assert r.chain.shape == (4000, 64, 3)
    assert r.log_prob.shape == (4000, 64)
    assert r.samples["a"].shape == (3000 * 64,)
    assert set(r.values) == set(NAMES) and set(r.ci90) == set(NAMES)
    assert r.settings["walkers"] == 16 and r.settings["ensembles"] == 4
    assert r.settings["burn"] == 1000 and r.settings["thin"] == 1
    d = r.diagnostics
    assert 0.2 < d.acceptance < 0.8
    assert d.acceptance_fraction.shape == (64,)
    for n in NAMES:
        assert d.n_tau[n] == pytest.approx(3000 / d.tau[n])
    assert r.verdict.startswith("converged")
    # the chain is in parameter units: c > 0, b inside its bounds
    assert r.chain[..., 2].min() > 0
    assert r.to_dict()["converged"] is True


def test_log_prob_compiles_once(tmp_path):
    traces = []

    def counted(values, shift):
        traces.append(1)  # runs only when JAX traces the function
        return log_like({n: values[n] - shift[i] for i, n in enumerate(NAMES)})

    r = sample(
        counted,
        {"a": 0.8, "b": 2.2, "c": 4.1},
        params=PARAMS,
        args=(jnp.zeros(3),),
        walkers=8,
        steps=300,
        checkpoint_every=50,
        backend=ChainFile(tmp_path / "c.h5"),
        progress=False,
    )
    assert r.chain.shape[0] == 300
    print(f"traces of the log-probability in 300 steps: {len(traces)}")
    assert len(traces) == 1
    # new data through args, same function and params: the compiled program is reused
    r2 = sample(
        counted,
        {"a": 0.8, "b": 2.2, "c": 4.1},
        params=PARAMS,
        args=(jnp.full(3, 0.5),),
        walkers=8,
        steps=100,
        progress=False,
    )
    assert len(traces) == 1
    assert r2.chain[-1, :, 0].mean() > r.chain[-1, :, 0].mean()  # it did see the new data


def _per_walker_init(E, W, centres, spread, seed):
    rng = np.random.default_rng(seed)
    x = np.asarray(centres)[:, None, :] + spread * rng.standard_normal((E, W, len(spread)))
    return x


def test_ensembles_are_independent():
    """Ensemble 0's chain must not depend on where the other ensembles are.

    The random numbers drawn do not depend on positions, so with the other ensembles
    moved elsewhere ensemble 0 must follow the very same chain, bit for bit.
    """
    E, W = 4, 8
    params = {"a": Param(0.0), "b": Param(0.0)}

    def ll(v):
        return -0.5 * (v["a"] ** 2 + (v["b"] - v["a"]) ** 2)

    x1 = _per_walker_init(E, W, [[0, 0]] * 4, np.array([0.5, 0.5]), 0)
    x2 = x1.copy()
    x2[1:] += 3.0  # move ensembles 1..3 only
    r1, r2 = (
        sample(
            ll,
            {"a": x[..., 0], "b": x[..., 1]},
            params=params,
            walkers=W,
            ensembles=E,
            steps=200,
            progress=False,
        )
        for x in (x1, x2)
    )
    assert np.array_equal(r1.chain[:, :W], r2.chain[:, :W])
    assert not np.allclose(r1.chain[:, W:], r2.chain[:, W:])

    # control: emcee's own stretch move over all walkers mixes the ensembles
    def run_plain(x):
        s = emcee.EnsembleSampler(
            E * W,
            2,
            lambda z: -0.5 * (z[:, 0] ** 2 + (z[:, 1] - z[:, 0]) ** 2),
            vectorize=True,
            moves=[emcee.moves.StretchMove()],
        )
        s._random.seed(0)
        s.run_mcmc(x.reshape(-1, 2), 50)
        return s.get_chain()

    assert not np.array_equal(run_plain(x1)[:, :W], run_plain(x2)[:, :W])


def test_move_partners_stay_in_ensemble():
    """Every proposal of ensemble e lies on a line through a walker of ensemble e."""
    E, W, d = 3, 6, 2
    move = EnsembleStretchMove(W, E)
    coords = np.concatenate(
        [np.random.default_rng(e).normal(10.0 * e, 1.0, (W, d)) for e in range(E)]
    )
    seen = []

    def lp(q):
        seen.append(q.copy())
        return -0.5 * np.sum(q**2, axis=1) * 0, None

    model = types.SimpleNamespace(random=np.random.RandomState(0), compute_log_prob_fn=lp)
    state = emcee.State(coords.copy(), log_prob=np.zeros(E * W))
    move.propose(model, state)
    for q in seen:
        assert q.shape == (E * W // 2, d)  # one call with half of every ensemble
        # the stretch factor is in [1/a, a] = [0.5, 2]: ensemble e's proposals stay near 10 e
        centre = q.reshape(E, W // 2, d).mean(axis=(1, 2))
        np.testing.assert_allclose(centre, 10.0 * np.arange(E), atol=6.0)


def test_bimodal_posterior_is_not_converged():
    params = {"a": Param(0.0), "b": Param(0.0)}

    def ll(v):
        a = v["a"]
        modes = jnp.logaddexp(-0.5 * (a - 8.0) ** 2, -0.5 * (a + 8.0) ** 2)
        return modes - 0.5 * v["b"] ** 2

    x = _per_walker_init(4, 8, [[-8, 0], [-8, 0], [8, 0], [8, 0]], np.array([0.3, 0.3]), 2)
    r = sample(
        ll, {"a": x[..., 0], "b": x[..., 1]}, params=params, walkers=8, steps=1500, progress=False
    )
    print("bimodal:", r.verdict)
    assert not r.converged
    assert r.verdict.startswith("not converged")
    assert "R-hat" in r.verdict and "'a'" in r.verdict
    assert r.diagnostics.rhat["a"] > 1.5
    assert "Run longer" in r.verdict and "fix a parameter" in r.verdict
    assert any("not converged" in w for w in r.warnings)


def test_unidentifiable_product_is_not_converged():
    """y = a·b·t: only the product is determined, the posterior is a curved ridge."""
    t = jnp.linspace(0.0, 1.0, 20)
    y = 2.0 * t
    params = {"a": Param(1.5, 0.1, 10.0), "b": Param(1.5, 0.1, 10.0)}

    def ll(v, t, y):
        return -0.5 * jnp.sum(((v["a"] * v["b"] * t - y) / 0.05) ** 2)

    r = sample(
        ll, {"a": 1.4, "b": 1.4}, params=params, args=(t, y), walkers=8, steps=800, progress=False
    )
    print("a*b:", r.verdict)
    assert not r.converged
    # the product itself is well determined
    prod = r.samples["a"] * r.samples["b"]
    assert np.median(prod) == pytest.approx(2.0, rel=0.02)


def test_nan_log_prob_is_minus_inf_with_counted_warning():
    params = {"a": Param(0.0), "b": Param(0.0)}

    def ll(v):
        lp = -0.5 * (v["a"] ** 2 + v["b"] ** 2)
        return jnp.where(v["a"] > 1.0, jnp.nan, lp)

    with pytest.warns(RuntimeWarning, match=r"NaN \(or \+inf\) in [1-9]\d* of \d+ evaluations"):
        r = sample(ll, {"a": 0.0, "b": 0.0}, params=params, walkers=8, steps=1500, progress=False)
    assert r.n_nan > 0
    assert r.chain[..., 0].max() <= 1.0
    assert any("NaN" in w for w in r.warnings)
    # standard normal truncated to a <= 1 (scipy reference); 5 % tolerance >> MCSE
    assert np.mean(r.samples["a"]) == pytest.approx(truncnorm(-np.inf, 1.0).mean(), abs=0.05)


def test_problem_object_and_least_squares_init():
    class Problem:
        params = PARAMS

        def log_likelihood(self, values):
            return log_like(values)

    fit = types.SimpleNamespace(
        values=dict(zip(NAMES, MU)),
        stderr=dict(zip(NAMES, SD)),
        covariance=COV[::-1, ::-1].copy(),  # in the result's own order, reversed here
        free=NAMES[::-1],
    )
    r = sample(Problem(), fit, walkers=8, steps=600, progress=False)
    assert r.values["a"] == pytest.approx(1.0, abs=0.2)
    # the starting ball: init_scale (0.1) × the covariance, mapped through the transform
    space = ParamSpace(PARAMS)
    z = initial_positions(space, fit, (4000,), np.random.default_rng(0), 0.1)[0]
    x = np.stack([np.asarray(space.to_values(zi)[n]) for zi in z[:2000] for n in NAMES]).reshape(
        -1, 3
    )
    np.testing.assert_allclose(x.std(axis=0), 0.1 * SD, rtol=0.1)
    np.testing.assert_allclose(np.corrcoef(x.T), CORR, atol=0.08)


def test_least_squares_init_with_a_missing_stderr():
    """A parameter at a bound has no stderr: it starts in a small ball, the others from σ."""
    fit = types.SimpleNamespace(
        values=dict(zip(NAMES, MU)),
        stderr={"a": 1.0, "b": float("nan"), "c": 1.0},
        covariance=np.full((3, 3), np.nan),
        free=NAMES,
    )
    space = ParamSpace(PARAMS)
    z, notes = initial_positions(space, fit, (2000,), np.random.default_rng(0), 0.1)
    assert any("no usable standard error for 'b'" in n for n in notes)
    sd = z.std(axis=0)
    assert sd[0] == pytest.approx(0.1, rel=0.1)  # a: unbounded, 0.1 × stderr
    assert sd[1] < 1e-2 * sd[0]  # b: the small fallback ball
    # c: log transform, σ_z = 0.1 × σ_x / x = 0.025
    assert sd[2] == pytest.approx(0.1 * 1.0 / 4.0, rel=0.1)


def test_problem_object_with_log_prob_and_includes_prior():
    class Problem:
        params = {"a": Param(0.5, prior=None)}

        def log_prob(self, values):
            return -0.5 * (values["a"] - 3.0) ** 2

    r = sample(Problem(), {"a": 0.5}, walkers=4, steps=1500, progress=False, includes_prior=True)
    assert r.values["a"] == pytest.approx(3.0, abs=0.15)


# --- bad input ----------------------------------------------------------------------------
def test_too_few_walkers_says_what_to_do():
    with pytest.raises(ValueError, match=r"walkers=4 is too few for 3 free parameters.*2 × 3 = 6"):
        sample(
            log_like,
            {"a": 0.8, "b": 2.2, "c": 4.1},
            params=PARAMS,
            walkers=4,
            steps=10,
            progress=False,
        )


def test_odd_walkers():
    with pytest.raises(ValueError, match="walkers must be even"):
        sample(
            log_like,
            {"a": 0.8, "b": 2.2, "c": 4.1},
            params=PARAMS,
            walkers=7,
            steps=10,
            progress=False,
        )


def test_start_outside_support():
    with pytest.raises(ValueError, match=r"init\['c'\] = -1 is outside the support of 'c'"):
        sample(
            log_like,
            {"a": 0.8, "b": 2.2, "c": -1.0},
            params=PARAMS,
            walkers=8,
            steps=10,
            progress=False,
        )


def test_identical_starts():
    same = {"a": np.full((4, 8), 0.8), "b": np.full((4, 8), 2.2), "c": np.full((4, 8), 4.1)}
    with pytest.raises(ValueError, match="starting points of ensemble 0 are all identical"):
        sample(log_like, same, params=PARAMS, walkers=8, steps=10, progress=False)
    flat = dict(same)
    flat["a"] = np.random.default_rng(0).normal(size=(4, 8))
    with pytest.raises(ValueError, match="lower-dimensional subspace"):
        sample(log_like, flat, params=PARAMS, walkers=8, steps=10, progress=False)


def test_missing_start_and_all_nan():
    # (a 10-step chain is not converged: that is in the verdict, not an error)
    # a missing start falls back to the Param's initial value, with a note
    r = sample(
        log_like, {"a": 0.8, "b": 2.2}, params=PARAMS, walkers=8, steps=10, burn=0, progress=False
    )
    assert any("no starting value for 'c'" in w for w in r.warnings)
    assert np.median(r.chain[0, :, 2]) == pytest.approx(PARAMS["c"].value, rel=1e-2)
    with pytest.raises(ValueError, match="-inf or NaN at every starting point"):
        sample(
            lambda v: jnp.nan * v["a"],
            {"a": 0.8, "b": 2.2, "c": 4.1},
            params=PARAMS,
            walkers=8,
            steps=10,
            progress=False,
        )


def test_bad_log_prob_type_and_shape():
    with pytest.raises(TypeError, match="params is required"):
        sample(log_like, {"a": 0.8}, walkers=8, steps=10, progress=False)
    with pytest.raises(ValueError, match="must return a scalar"):
        sample(
            lambda v: jnp.stack([v["a"], v["a"]]),
            {"a": 0.8},
            params={"a": Param(0.8)},
            walkers=8,
            steps=10,
            progress=False,
        )


def test_not_converged_short_chain_has_tau_advice():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = sample(
            log_like,
            {"a": 0.8, "b": 2.2, "c": 4.1},
            params=PARAMS,
            walkers=8,
            steps=120,
            progress=False,
        )
    assert not r.converged
    assert "τ long" in r.verdict and "needs at least 50 τ" in r.verdict


def test_with_invphys_problem_and_least_squares_result():
    """End to end with the real Problem and least_squares: linear regression, known σ.

    With flat priors the posterior of (slope, intercept) is Gaussian with mean the OLS
    estimate and covariance σ² (XᵀX)⁻¹ (numpy.linalg reference).
    """
    from invphys.fit._least_squares import least_squares
    from invphys.fit._problem import Observation, Problem

    rng = np.random.default_rng(11)
    t = np.linspace(0.0, 10.0, 40)
    sigma = 0.3
    y = 1.5 * t - 2.0 + sigma * rng.standard_normal(t.size)
    params = {"slope": Param(1.0, -10.0, 10.0), "intercept": Param(0.0)}
    problem = Problem(
        lambda v: {"y": v["slope"] * jnp.asarray(t) + v["intercept"]},
        params,
        [Observation("y", y, noise="white", sigma=sigma)],
    )
    fit = least_squares(
        lambda v: (v["slope"] * jnp.asarray(t) + v["intercept"] - y) / sigma, params
    )
    r = sample(problem, fit, walkers=8, steps=2500, progress=False)
    X = np.stack([t, np.ones_like(t)], axis=1)
    beta = np.linalg.lstsq(X, y, rcond=None)[0]
    cov = sigma**2 * np.linalg.inv(X.T @ X)
    for i, n in enumerate(("slope", "intercept")):
        mcse = r.diagnostics.mcse_mean[n]
        assert abs(r.mean[n] - beta[i]) < 4 * mcse + 1e-12
        assert r.stderr[n] == pytest.approx(np.sqrt(cov[i, i]), rel=0.05)
    assert "sigma_y" in r.values and r.values["sigma_y"] == sigma  # fixed noise parameter


def test_progress_is_reported_through_the_callback(capsys):
    start = {"a": 0.8, "b": 2.2, "c": 4.1}
    kw = dict(params=PARAMS, walkers=8, steps=20, burn=0)
    seen = []
    r = sample(log_like, start, progress=lambda done, total: seen.append((done, total)), **kw)
    assert r.chain.shape[0] == 20
    assert seen == [(i, 20) for i in range(21)]
    assert capsys.readouterr().err == ""  # fit itself prints nothing
    with progress_bar("invphys.fit.sample") as bar:
        sample(log_like, start, progress=bar, **kw)
    err = capsys.readouterr().err
    assert "invphys.fit.sample" in err and "20/20" in err
    with pytest.warns(FutureWarning, match="draws no progress bar"):
        sample(log_like, start, progress=True, **kw)
    assert capsys.readouterr().err == ""
