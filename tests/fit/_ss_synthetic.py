"""Shared machinery of the state-space synthetic checks (not a test module).

Everything a replicate study needs, vmapped over the replicates and compiled once: the
data drawn from the stochastic model (the filter's own transition, Q_d and observation
model, so that the correct-model check tests the inference and nothing else), BFGS on the
library's negative log-posterior from a given start, the Hessian by central differences of
the forward gradient, and the smoothed interior band with the parameters' uncertainty.
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from invphys import scene as sc
from invphys.build import build_problem, load_run
from invphys.demo import _demo_path
from invphys.fit import LogNormal, Observation, Param, ParamSpace
from invphys.fit._kalman import process_noise_covariance
from invphys.fit._statespace import (
    PROCESS_NOISE_PRIOR,
    StateSpaceProblem,
    _negative_log_posterior,
    innovation_diagnostics,
    nested_laplace,
    smoothed_interior,
    smoothed_interior_nested,
)
from invphys.report._statespace import state_space_verdicts

Z90 = 1.6448536269514722
#: The correct model's truth (the demo's interior node; emissivity, C, convection fixed).
TRUTH = {
    "albedo": 0.25,
    "emissivity": 0.96,
    "convection_scale": 1.0,
    "r_value": 0.05,
    "heat_capacity": 1.0e5,
    "interior_temperature_initial": 265.0,
    "process_noise_interior": 0.005,
    "sigma_uw_ir": 1.0,
}
FREE = ("albedo", "r_value", "interior_temperature_initial", "process_noise_interior")


def demo_scene(
    tmp: Path, time_step: str = "10min", edits: dict[str, str] | None = None
) -> tuple[sc.Scene, int, float]:
    """The demo run file's scene (the embedded SURFRAD day), at ``time_step``, with
    ``edits`` (line → replacement) applied to its text."""
    text = Path(_demo_path()).read_text()
    text = text.replace('time_step = "10min"', f'time_step = "{time_step}"')
    for old, new in (edits or {}).items():
        assert old in text, old
        text = text.replace(old, new)
    path = tmp / f"run_{time_step}.toml"
    path.write_text(text)
    prob = build_problem(load_run(path))
    scene = prob.scene
    assert scene is not None
    return scene, prob.observations[0].values.shape[0], float(scene.surfaces[0].time_step)


def fit_params(start: dict[str, float] | None = None) -> dict[str, Param]:
    """The fitted interior-node model's parameters (the demo's bounds, the default priors)."""
    v = {**TRUTH, **(start or {})}
    out = {k: Param(x, fixed=True) for k, x in v.items()}
    out["albedo"] = Param(v["albedo"], lower=0.02, upper=0.9)
    out["r_value"] = Param(v["r_value"], lower=1e-3, upper=5.0)
    out["interior_temperature_initial"] = Param(
        v["interior_temperature_initial"], lower=230.0, upper=300.0
    )
    out["process_noise_interior"] = Param(v["process_noise_interior"], prior=PROCESS_NOISE_PRIOR)
    out["sigma_uw_ir"] = Param(v["sigma_uw_ir"], prior=LogNormal(0.0, 2.0))
    return out


def simulate(ss, key, n, sigma, dt):
    """One draw of the states and the LW↑ data from the stochastic model: the filter's
    transition, its Q_d (process_noise_covariance of the transition's own decay at the
    true state), its observation model, white N(0, σ²) on top."""
    k1, k2 = jax.random.split(key)
    eps = jax.random.normal(k1, (n, ss.initial_mean.shape[0]))

    def step(x, inp):
        k, e = inp
        F = jax.jacfwd(ss.transition)(x, k)
        q = jnp.sqrt(process_noise_covariance(ss.intensity, jnp.diagonal(F), dt))
        x = ss.transition(x, k) + q * e
        return x, (x, ss.observe(x, k))

    _, (xs, ys) = jax.lax.scan(step, ss.initial_mean, (jnp.arange(n), eps))
    return xs, ys + sigma * jax.random.normal(k2, ys.shape)


def fit_replicates(scene, n, dt, ys, params, *, max_steps=400, nested=True):
    """BFGS from the ``params``' values on every replicate's data ``ys`` (R, n), the
    Hessian, the smoothed interior band (plug-in and with the parameters' uncertainty)
    and the standardised innovations; with ``nested``, the library's nested Laplace over
    q (:func:`~invphys.fit._statespace.nested_laplace`, what ``fit_state_space`` reports
    by default) and its band; one compiled, vmapped call each."""
    space = ParamSpace(params)
    obs = [Observation("uw_ir", np.zeros(n), unit="W m-2", noise="white")]
    prob = StateSpaceProblem(lambda v: sc.state_space(scene, v), params, obs, dt)

    def nlp(z, y):
        prob.y = y  # the replicate's data (traced); every step observed
        return _negative_log_posterior(prob, space)(z)

    solver = optx.BFGS(rtol=1e-8, atol=1e-8)
    opts = {"autodiff_mode": "fwd"}

    def best(y):
        sol = optx.minimise(
            nlp, solver, space.z0, y, max_steps=max_steps, throw=False, options=opts
        )
        return sol.value, sol.result == optx.RESULTS.successful, sol.stats["num_steps"]

    z, ok, steps = jax.jit(jax.vmap(best))(ys)
    grad = jax.jit(jax.vmap(jax.jacfwd(nlp)))
    g_end = grad(z, ys)
    cols = []
    for e in np.eye(z.shape[1]):
        step = 1e-4 * jnp.asarray(e)[None, :]
        cols.append((grad(z + step, ys) - grad(z - step, ys)) / 2e-4)
    h = np.asarray(jnp.stack(cols, axis=2))
    h = 0.5 * (h + np.swapaxes(h, 1, 2))
    pd = np.linalg.eigvalsh(h).min(axis=1) > 0
    cov = np.where(
        pd[:, None, None], np.linalg.inv(np.where(pd[:, None, None], h, np.eye(h.shape[1]))), np.nan
    )

    def band(z, c, y):
        prob.y = y
        m, sd_plug = smoothed_interior(prob, space, z)
        _, sd_tot = smoothed_interior(prob, space, z, c)
        innov = prob.filter(space.to_values(z)).standardised_innovations(prob.mask)[:, 0]
        return m, sd_plug, sd_tot, innov

    m, sd_plug, sd_tot, innov = jax.jit(jax.vmap(band))(z, jnp.nan_to_num(cov), ys)
    extra = {}
    if nested:
        (iq,) = (i for i, name in enumerate(space.free) if name.startswith("process_noise_"))

        def nested_one(z, h, y):
            nl = nested_laplace(nlp, z, h, iq, y)
            prob.y = y
            _, sd = smoothed_interior_nested(prob, space, z, nl.modes, nl.covariance, nl.weights)
            return nl, sd

        nl, sd_nested = jax.jit(jax.vmap(nested_one))(z, jnp.asarray(h), ys)
        extra = {
            "nested": jax.tree_util.tree_map(np.asarray, nl),
            "sd_nested": np.asarray(sd_nested),
        }
    return SimpleNamespace(
        **extra,
        space=space,
        z=np.asarray(z),
        hess=h,
        cov=cov,
        pd=pd,
        ok=np.asarray(ok),
        steps=np.asarray(steps),
        grad_max=np.abs(np.asarray(g_end)).max(axis=1),
        m_int=np.asarray(m),
        sd_plugin=np.asarray(sd_plug),
        sd_total=np.asarray(sd_tot),
        innovations=np.asarray(innov),
    )


def intervals(fits, params) -> dict[str, np.ndarray]:
    """Per free parameter the (R, 2) 90 % intervals the library reports (the nested
    Laplace's when ``fits`` has them, mapped back through the transform; NaN where the
    Hessian is not positive definite), the joint Laplace's, z ± 1.645 sd_z mapped back,
    under ``name + ":laplace"``, and the (R,) estimates."""
    space = fits.space
    out = {}
    for i, name in enumerate(space.free):
        p = params[name]
        sd = np.sqrt(np.diagonal(fits.cov, axis1=1, axis2=2)[:, i])
        z = fits.z[:, i]
        lo = np.asarray(p.from_unconstrained(jnp.asarray(z - Z90 * sd)))
        hi = np.asarray(p.from_unconstrained(jnp.asarray(z + Z90 * sd)))
        out[name + ":laplace"] = np.stack([lo, hi], axis=1)
        out[name] = out[name + ":laplace"]
        nl = getattr(fits, "nested", None)
        if nl is not None:
            lo = np.asarray(p.from_unconstrained(jnp.asarray(nl.lower[:, i])))
            hi = np.asarray(p.from_unconstrained(jnp.asarray(nl.upper[:, i])))
            bad = ~fits.pd
            out[name] = np.where(bad[:, None], np.nan, np.stack([lo, hi], axis=1))
        out[name + ":estimate"] = np.asarray(p.from_unconstrained(jnp.asarray(z)))
    return out


def determined(fits, params, name: str) -> np.ndarray:
    """Per replicate, whether ``name`` is ``determined`` as the state-space report scores
    it (:func:`invphys.report._statespace.state_space_verdicts`: a finite Laplace sd, not
    at a bound, white innovations)."""
    space = fits.space
    out = []
    for r in range(fits.z.shape[0]):
        values = {k: float(v) for k, v in space.to_values(jnp.asarray(fits.z[r])).items()}
        bound = space.at_bound(values)
        sd = np.sqrt(np.diagonal(fits.cov[r]))
        stderr = {
            n: (float(sd[i]) if fits.pd[r] and not bound[n] else float("nan"))
            for i, n in enumerate(space.free)
        }
        fit = SimpleNamespace(free=space.free, stderr=stderr)
        innov = {"uw_ir": innovation_diagnostics(fits.innovations[r])}
        out.append(state_space_verdicts(params, fit, innov)[name][0])
    return np.array(out)


#: The misspecified check's truth: a 5-cell dry-soil slab, 0.5 m over an adiabatic bottom
#: (k 0.3 W m⁻¹ K⁻¹, ρ 1600 kg m⁻³, c 800 J kg⁻¹ K⁻¹: the ``dry_soil`` material, Oke
#: 1987's dry sandy soil; diffusivity
#: 2.3·10⁻⁷ m² s⁻¹, a diurnal skin depth of 8 cm, so 0.5 m is ~6 skin depths).
SLAB_TRUTH = {
    "albedo": 0.25,
    "emissivity": 0.96,
    "convection_scale": 1.0,
    "thermal_conductivity": 0.3,
    "density": 1600.0,
    "specific_heat": 800.0,
    "interior_temperature_initial": 265.0,
}
LW_OFFSET = 3.0  # W m⁻², added to every LW↑ value
_SLAB_EDITS = {
    'conduction = "interior_node"': 'conduction = "slab"\nslab_n_cells = 5\nslab_thickness = 0.5\n'
    'slab_bottom = "adiabatic"',
    "[surfaces.parameters.r_value]\nvalue = 0.05\nlower = 0.001\nupper = 5.0\n\n"
    "[surfaces.parameters.heat_capacity]\nvalue = 1.0e5\nlower = 1.0e3\nupper = 1.0e7\n": "".join(
        f"[surfaces.parameters.{k}]\nvalue = {SLAB_TRUTH[k]}\nfixed = true\n\n"
        for k in ("thermal_conductivity", "density", "specific_heat")
    ),
}


def slab_data(tmp: Path, n_rep: int, seed: int, sigma: float = 1.0) -> np.ndarray:
    """(n_rep, n) LW↑ series: the slab's noise-free prediction at :data:`SLAB_TRUTH`, plus
    :data:`LW_OFFSET`, plus white N(0, σ²). [W m⁻²]"""
    text = Path(_demo_path()).read_text()
    for old, new in _SLAB_EDITS.items():
        assert old in text, old
        text = text.replace(old, new)
    path = tmp / "slab.toml"
    path.write_text(text)
    prob = build_problem(load_run(path))
    assert prob.scene is not None
    assert prob.scene.surfaces[0].model.conduction_component.n_cells == 5
    values = {k: jnp.asarray(p.value) for k, p in prob.physical_params.items()}
    values.update({k: jnp.asarray(x) for k, x in SLAB_TRUTH.items()})
    clean = np.asarray(prob.predict(values)["uw_ir"])
    rng = np.random.default_rng(seed)
    return clean[None, :] + LW_OFFSET + rng.normal(0.0, sigma, (n_rep, clean.size))
