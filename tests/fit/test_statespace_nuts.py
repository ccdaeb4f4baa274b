"""NUTS on a state-space likelihood, against an exact posterior computed independently.

The model: one Ornstein–Uhlenbeck state of time constant τ = 1 h observed every 10 min
with white noise, x_k = μ + a (x_{k−1} − μ) + w_k, a = e^{−Δt/τ}, w_k ~ N(0, q² τ (1 − a²)/2),
y_k = x_k + v_k, v_k ~ N(0, σ²), x_{−1} = μ. It is linear and Gaussian, so the Kalman
filter's likelihood is exact and equals the dense multivariate normal of y, whose
covariance is written out here from the OU process (Cov(x_j, x_k) = a^{|k−j|} Var x_min,
Var x_k = Q (1 − a^{2(k+1)}) / (1 − a²)) and evaluated with numpy's Cholesky factor. The
posterior of (μ, q, σ) — a normal prior on μ, log-normal on q and σ — is integrated on a
grid with that dense likelihood; NUTS (``sample_nuts`` with the forward-mode gradient, as
``fit_run`` uses on the state-space problem) must reproduce its means and sds within Monte
Carlo error.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from invphys.fit import LogNormal, Normal, Observation, Param, StateSpaceProblem
from invphys.fit._nuts import forward_gradient

pytest.importorskip("blackjax")

DT, TAU, N = 600.0, 3600.0, 60
A = math.exp(-DT / TAU)
TRUE = {"mu": 2.0, "q": 0.01, "sigma": 0.2}
PRIORS = {
    "mu": Normal(0.0, 5.0),
    "q": LogNormal(math.log(0.01), 1.0),
    "sigma": LogNormal(math.log(0.2), 1.0),
}


class _OU:
    def __init__(self, values):
        self.mu = values["mu"]
        self.intensity = jnp.stack([values["q"]])
        self.initial_mean = jnp.stack([self.mu])
        self.interior_index = 0

    def transition(self, x, k):
        return self.mu + A * (x - self.mu)

    def observe(self, x, k):
        return x


def _data() -> np.ndarray:
    rng = np.random.default_rng(11)
    q_var = TRUE["q"] ** 2 * TAU * (1 - A * A) / 2
    x, ys = TRUE["mu"], []
    for _ in range(N):
        x = TRUE["mu"] + A * (x - TRUE["mu"]) + math.sqrt(q_var) * rng.standard_normal()
        ys.append(x + TRUE["sigma"] * rng.standard_normal())
    return np.asarray(ys)


def _problem(y: np.ndarray) -> StateSpaceProblem:
    obs = [Observation("y", y, np.ones(N, bool), unit="K", noise="white")]
    params = {"mu": Param(1.0, prior=PRIORS["mu"]), "q": Param(0.01, prior=PRIORS["q"])}
    sigma = {"sigma_y": Param(0.2, prior=PRIORS["sigma"], unit="K")}
    return StateSpaceProblem(_OU, params, obs, DT, noise_priors=sigma)


def _dense_loglik(y, mu, q, sigma) -> np.ndarray:
    """log N(y; μ 1, C(q) + σ² I) by Cholesky, vectorised over the leading axes of mu/q/sigma."""
    k = np.arange(N)
    qv = q[..., None, None] ** 2 * TAU * (1 - A * A) / 2
    var = qv * (1 - A ** (2 * (np.minimum.outer(k, k) + 1))) / (1 - A * A)
    cov = A ** np.abs(np.subtract.outer(k, k)) * var + sigma[..., None, None] ** 2 * np.eye(N)
    chol = np.linalg.cholesky(cov)
    r = y - mu[..., None]
    u = np.linalg.solve(chol, r[..., None])[..., 0]
    logdet = 2 * np.sum(np.log(np.diagonal(chol, axis1=-2, axis2=-1)), axis=-1)
    return -0.5 * (np.sum(u * u, axis=-1) + logdet + N * math.log(2 * math.pi))


def _log_prior(mu, q, sigma):
    """log p(μ) + log p(q) + log p(σ) with the densities written out."""

    def lognormal(x, p):
        return -((np.log(x) - p.mu) ** 2) / (2 * p.sigma**2) - np.log(
            x * p.sigma * math.sqrt(2 * math.pi)
        )

    m = PRIORS["mu"]
    lp_mu = -((mu - m.mean) ** 2) / (2 * m.sd**2) - math.log(m.sd * math.sqrt(2 * math.pi))
    return lp_mu + lognormal(q, PRIORS["q"]) + lognormal(sigma, PRIORS["sigma"])


def test_the_filter_likelihood_is_the_dense_gaussian_one():
    y = _data()
    problem = _problem(y)
    for mu, q, s in ((2.0, 0.01, 0.2), (1.5, 0.02, 0.1), (2.5, 0.005, 0.4)):
        got = float(problem.log_likelihood({"mu": mu, "q": q, "sigma_y": s}))
        want = float(_dense_loglik(y, np.array(mu), np.array(q), np.array(s)))
        assert got == pytest.approx(want, rel=1e-10, abs=1e-8)


def test_forward_gradient_matches_reverse_mode_and_finite_differences():
    def f(z):
        return jnp.sum(jnp.sin(z) * z**2) + jnp.prod(z)

    z = jnp.array([0.3, -1.2, 2.0])
    v, g = jax.value_and_grad(forward_gradient(f))(z)
    assert float(v) == pytest.approx(float(f(z)), rel=1e-14)
    np.testing.assert_allclose(g, jax.grad(f)(z), rtol=1e-12)
    fd = [(f(z.at[i].add(1e-6)) - f(z.at[i].add(-1e-6))) / 2e-6 for i in range(3)]
    np.testing.assert_allclose(g, fd, rtol=1e-7)


def _grid_posterior(y):
    """Posterior means and sds of μ, q, σ from a grid in (μ, log q, log σ) with the dense
    likelihood; the grid spans ±6 sd of a first, coarse pass."""
    centre = np.array([TRUE["mu"], math.log(TRUE["q"]), math.log(TRUE["sigma"])])
    half = np.array([2.0, 2.5, 2.5])
    for n in (21, 41):
        axes = [np.linspace(c - h, c + h, n) for c, h in zip(centre, half, strict=True)]
        mu, lq, ls = np.meshgrid(*axes, indexing="ij")
        q, s = np.exp(lq), np.exp(ls)
        lp = np.concatenate(
            [
                _dense_loglik(y, m, qq, ss)
                for m, qq, ss in zip(
                    np.array_split(mu.ravel(), 40),
                    np.array_split(q.ravel(), 40),
                    np.array_split(s.ravel(), 40),
                    strict=True,
                )
            ]
        ).reshape(mu.shape)
        lp = lp + _log_prior(mu, q, s) + lq + ls  # density in (μ, log q, log σ)
        w = np.exp(lp - lp.max())
        w /= w.sum()
        coords = (mu, lq, ls)
        mean = np.array([np.sum(w * c) for c in coords])
        sd = np.sqrt([np.sum(w * (c - m) ** 2) for c, m in zip(coords, mean, strict=True)])
        centre, half = mean, 6.0 * sd
    moments = {}
    for name, x in (("mu", mu), ("q", q), ("sigma_y", s)):
        m = float(np.sum(w * x))
        moments[name] = (m, float(np.sqrt(np.sum(w * (x - m) ** 2))))
    return moments


@pytest.mark.slow  # compiling NUTS over the filter's scan
def test_nuts_reproduces_the_exact_state_space_posterior():
    import arviz as az

    from invphys.fit import sample_nuts

    y = _data()
    exact = _grid_posterior(y)
    post = sample_nuts(
        _problem(y),
        {"mu": 1.9, "q": 0.01, "sigma_y": 0.2},
        chains=4,
        num_warmup=400,
        num_samples=600,
        seed=5,
        autodiff="forward",
    )
    assert post.settings["divergences"] == 0
    for j, name in enumerate(post.free):
        draws = post.chain[:, :, j].T  # (chain, draw)
        mean, sd = float(draws.mean()), float(draws.std())
        mcse = float(az.mcse(draws, method="mean"))
        mcse_sd = float(az.mcse(draws, method="sd"))
        m0, s0 = exact[name]
        assert abs(mean - m0) < 4 * mcse + 1e-3 * s0, (name, mean, m0, mcse)
        assert abs(sd - s0) < 4 * mcse_sd + 1e-3 * s0, (name, sd, s0, mcse_sd)


def test_fit_run_refuses_nuts_on_the_state_space_model(tmp_path):
    """Until NUTS agrees with emcee on a real state-space posterior (docs/validation.md),
    ``[mcmc] sampler = "nuts"`` with ``process_noise = true`` is a run-file error."""
    from invphys.build import load_run
    from invphys.demo import _demo_state_space_path
    from invphys.internal._errors import RunFileError
    from invphys.workflow import fit_run

    text = _demo_state_space_path().read_text().replace("[mcmc]\n", '[mcmc]\nsampler = "nuts"\n')
    (tmp_path / "run.toml").write_text(text)
    with pytest.raises(RunFileError, match="not validated against emcee"):
        fit_run(load_run(tmp_path / "run.toml"), tmp_path / "out", progress=False)
