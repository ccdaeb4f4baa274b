"""Stacking weights (Yao et al. 2018): the EM optimiser against scipy on fixed log-density
matrices, the blocks, the mixture interval, and a constructed case with a known answer —
data from one of two non-nested structures: its weight goes to 1."""

import math

import jax.numpy as jnp
import numpy as np
import pytest
from scipy import optimize, stats

from invphys.fit import Observation, Param, Problem
from invphys.fit._stacking import (
    bootstrap_weights,
    cv_blocks,
    mixture_interval,
    stack,
    stacking_objective,
    stacking_weights,
)


def _scipy_weights(lpd):
    """The same maximum by SLSQP on the simplex (an independent optimiser)."""
    m = lpd.shape[1]
    res = optimize.minimize(
        lambda w: -stacking_objective(lpd, np.clip(w, 0, None)),
        np.full(m, 1.0 / m),
        method="SLSQP",
        bounds=[(0.0, 1.0)] * m,
        constraints=[{"type": "eq", "fun": lambda w: w.sum() - 1.0}],
        options={"ftol": 1e-14, "maxiter": 1000},
    )
    assert res.success, res.message
    return res.x


@pytest.mark.parametrize("seed", range(6))
def test_weights_match_scipy(seed):
    rng = np.random.default_rng(seed)
    k, m = rng.integers(3, 12), rng.integers(2, 5)
    lpd = rng.normal(scale=3.0, size=(k, m)) - 50.0
    w = stacking_weights(lpd)
    ref = _scipy_weights(lpd)
    assert w.sum() == pytest.approx(1.0) and np.all(w >= 0)
    assert stacking_objective(lpd, w) >= stacking_objective(lpd, ref) - 1e-7
    np.testing.assert_allclose(w, ref, atol=2e-3)


def test_weights_by_hand():
    # two blocks, each preferring one model by the same factor: equal weights
    lpd = np.log([[0.8, 0.2], [0.2, 0.8]])
    np.testing.assert_allclose(stacking_weights(lpd), [0.5, 0.5], atol=1e-9)
    # one model better on every block: all weight on it
    np.testing.assert_allclose(
        stacking_weights(np.log([[0.9, 0.1], [0.7, 0.3]])), [1, 0], atol=1e-6
    )
    # duplicated models share the weight of the one
    lpd = np.log([[0.9, 0.9, 0.1], [0.6, 0.6, 0.4]])
    w = stacking_weights(lpd)
    assert w[2] == pytest.approx(0.0, abs=1e-6) and w[0] + w[1] == pytest.approx(1.0)


def test_bootstrap_weights_on_the_simplex():
    lpd = np.random.default_rng(1).normal(size=(8, 3))
    draws = bootstrap_weights(lpd, 200, seed=3)
    assert draws.shape == (200, 3)
    np.testing.assert_allclose(draws.sum(axis=1), 1.0, atol=1e-9)
    assert np.all(draws >= -1e-12)
    assert np.array_equal(draws, bootstrap_weights(lpd, 200, seed=3))  # seeded


@pytest.mark.parametrize(("tau", "dt"), [(600.0, 300.0), (3 * 3600.0, 600.0), (0.0, 60.0)])
def test_blocks_are_long_and_buffered(tau, dt):
    n = int(86400 / dt)
    blocks = cv_blocks(n, dt, tau)
    gap = math.ceil(tau / dt)
    assert len(blocks) >= 2
    covered = np.zeros(n, int)
    for held, train in blocks:
        idx = np.flatnonzero(held)
        assert np.all(np.diff(idx) == 1)  # contiguous
        assert idx.size * dt >= max(3 * tau, 7200.0) - 1e-9
        assert not np.any(train & held)
        lo, hi = idx[0], idx[-1]
        assert not np.any(train[max(0, lo - gap) : hi + gap + 1])  # one τ either side
        covered += held
    assert np.all(covered == 1)


def test_too_short_for_two_blocks():
    assert cv_blocks(20, 600.0, 3600.0) == []


def test_mixture_interval():
    med, lo, hi = mixture_interval([1.0, 5.0], [0.5, 0.5], [1.0, 0.0])
    assert (med, lo, hi) == pytest.approx((1.0, *stats.norm(1.0, 0.5).ppf([0.05, 0.95])))
    rng = np.random.default_rng(0)
    n = 400_000
    x = np.where(rng.uniform(size=n) < 0.3, rng.normal(0.0, 1.0, n), rng.normal(3.0, 0.5, n))
    ref = np.quantile(x, [0.5, 0.05, 0.95])
    np.testing.assert_allclose(mixture_interval([0.0, 3.0], [1.0, 0.5], [0.3, 0.7]), ref, atol=0.02)


# -- a constructed case: data from one of two structures ------------------------------------
DT = 600.0
N = 72  # half a day of 10-min steps: six 2-h blocks
T = np.arange(N) * DT
DAY = np.sin(2 * np.pi * T / 43200.0)


def _ar1(n, rho, sigma, rng):
    e = np.empty(n)
    e[0] = rng.normal(scale=sigma)
    for t in range(1, n):
        e[t] = rho * e[t - 1] + rng.normal(scale=sigma * math.sqrt(1 - rho * rho))
    return e


def _problems(y):
    """The half-day wave (the truth) and a straight line, both a + b·shape with AR(1) errors."""
    out = {}
    for label, shape in (("wave", DAY), ("trend", T / T[-1] - 0.5)):

        def predict(v, shape=jnp.asarray(shape)):
            return {"s": v["a"] + v["b"] * shape}

        params = {"a": Param(0.0, -50.0, 50.0), "b": Param(1.0, -50.0, 50.0)}
        out[label] = Problem(predict, params, [Observation("s", y, unit="K")])
    return out


@pytest.mark.slow  # 2 structures × 6 blocks, each a two-round fit that compiles (1-5 min)
def test_the_true_structure_takes_the_weight():
    rng = np.random.default_rng(7)
    y = 3.0 + 2.0 * DAY + _ar1(N, 0.5, 0.3, rng)
    tau = -DT / math.log(0.5)
    st = stack(_problems(y), DT, tau, n_draws=300)
    assert st is not None and st.labels == ("wave", "trend")
    assert len(st.block_hours) == 6 and min(st.block_hours) >= 2.0
    assert st.weights[0] > 0.99
    assert st.weights_ci90[0][0] > 0.5  # the truth is favoured in 95 % of bootstrap draws
    # the held-out densities prefer the truth overall, on their own
    assert st.log_densities[:, 0].sum() > st.log_densities[:, 1].sum()
