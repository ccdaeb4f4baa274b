"""Speed changes that must not change results (issue 22): the early end of a batched
round of least_squares_batch."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from invphys.fit import Param, least_squares_batch

T = np.linspace(0.0, 4.0, 40)


def _problems(n, seed=0):
    """n decaying exponentials with noise; every eighth starts far off (a straggler)."""
    rng = np.random.default_rng(seed)
    k = rng.uniform(0.3, 2.0, n)
    y = 2.0 * np.exp(-k[:, None] * T[None, :]) + 0.01 * rng.standard_normal((n, T.size))
    k0 = np.where(np.arange(n) % 8 == 0, 30.0, 1.0)
    return y, {"a": Param(np.full(n, 1.0)), "k": Param(k0, lower=0.0)}


def _model(v, y, t):
    return v["a"] * jnp.exp(-v["k"] * t) - y


def test_early_round_end_matches_one_step_rounds():
    """A round that ends when few lanes still run (at 64+ lanes) leaves every problem on the
    path it takes when the host re-batches after every single step (steps_per_round=1):
    the lanes are independent, so values, steps and status agree exactly."""
    jax.config.update("jax_enable_x64", True)
    y, params = _problems(128)
    fast = least_squares_batch(_model, params, (y, T), in_axes=(0, None))
    ref = least_squares_batch(_model, params, (y, T), in_axes=(0, None), steps_per_round=1)
    assert np.all(fast.success)
    np.testing.assert_array_equal(fast.n_steps, ref.n_steps)
    np.testing.assert_array_equal(fast.status, ref.status)
    for name in ("a", "k"):
        np.testing.assert_array_equal(fast.values[name], ref.values[name])
        np.testing.assert_array_equal(fast.stderr[name], ref.stderr[name])
    assert fast.n_steps.max() > 2 * np.median(fast.n_steps)  # there were stragglers
