"""NUTS against a long emcee reference on the state-space demo posterior (docs/validation.md).

The demo's headline posterior (the embedded SURFRAD Alamosa day, 144 ten-minute steps, the
EKF likelihood, 8 free parameters) sampled twice in the same unconstrained space, priors
and the transform's log-Jacobian included:

* ``--emcee``: a long emcee reference (``--walkers`` walkers, differential-evolution
  moves, seeded), run in blocks of ``--block`` steps; after every block the whole chain is
  saved to ``OUT/emcee_chain.npy``, so the reference can be stopped at any time and
  the comparison uses what was saved (``--burn`` steps discarded).
* ``--nuts``: :func:`invphys.fit.sample_nuts` (``--chains`` chains, forward-mode gradient
  through the filter), its draws saved to ``OUT/nuts_chain.npy``.
* ``--compare``: for every parameter, the posterior mean and the 5/50/95 % quantiles of
  both, their difference in posterior sd, and each one's Monte Carlo standard error (the
  mean's: sd / sqrt(ESS_bulk); a quantile's: ArviZ's ``mcse(method="quantile")``), in
  physical units. Prints a Markdown table.

Run: ``PYTHONPATH=src python benchmarks/statespace_nuts_check.py --emcee --out OUT``
(in the background; hours for 20000 steps on a loaded 2-core CPU), then
``--nuts --out OUT`` and ``--compare --out OUT``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

from invphys.build import build_state_space_problem, load_run  # noqa: E402
from invphys.demo import _demo_state_space_path  # noqa: E402
from invphys.fit import ParamSpace, fit_state_space  # noqa: E402
from invphys.fit._sample import initial_positions, vectorised_logdensity  # noqa: E402


def _setup():
    from invphys.workflow import _inside_bounds

    run = load_run(_demo_state_space_path())
    problem = build_state_space_problem(run)
    fit = fit_state_space(problem, max_steps=run.fit.max_steps)
    start = {**fit.values, **_inside_bounds(problem.params, fit.values, fit.free)}
    import dataclasses

    return run, problem, dataclasses.replace(fit, values=start)


def gradient_check(shift: float = 0.3, step: float = 1e-5) -> None:
    """The forward-mode gradient of the log-posterior (the one NUTS uses) against central
    differences, at the best fit shifted by ``shift`` in every unconstrained coordinate."""
    from invphys.fit._nuts import forward_gradient
    from invphys.fit._sample import make_logdensity

    _, problem, fit = _setup()
    space = ParamSpace(problem.params)
    base = make_logdensity(space, problem.log_likelihood, False)
    f = jax.jit(lambda z: base(z, ()))
    g = jax.jit(jax.grad(forward_gradient(lambda z: base(z, ()))))
    z = np.asarray(space.to_unconstrained(dict(fit.values))) + shift
    grad = np.asarray(g(z))
    e = np.eye(z.size) * step
    fd = np.array([(float(f(z + e[i])) - float(f(z - e[i]))) / (2 * step) for i in range(z.size)])
    print("| parameter | forward mode | central difference | relative difference |")
    print("|---|---|---|---|")
    for name, a, b in zip(space.free, grad, fd, strict=True):
        print(f"| {name} | {a:.8g} | {b:.8g} | {abs(a - b) / max(abs(b), 1e-300):.1e} |")


def run_emcee(out: Path, walkers: int, steps: int, block: int, seed: int) -> None:
    import emcee

    _, problem, fit = _setup()
    space = ParamSpace(problem.params)
    ld = vectorised_logdensity(space, problem.log_likelihood, False)
    rng = np.random.default_rng(seed)
    z0, _ = initial_positions(space, fit, (walkers,), rng, 0.1)

    def logp(z):
        v = np.asarray(ld(z, ()))
        return np.where(np.isnan(v), -np.inf, v)

    moves = [(emcee.moves.DEMove(), 0.8), (emcee.moves.StretchMove(), 0.2)]
    sampler = emcee.EnsembleSampler(walkers, space.n_free, logp, vectorize=True, moves=moves)
    sampler.random_state = np.random.RandomState(seed)
    state = z0
    t0 = time.perf_counter()
    done = 0
    while done < steps:
        state = sampler.run_mcmc(state, min(block, steps - done), progress=False)
        done = sampler.iteration
        np.save(out / "emcee_chain.npy", sampler.get_chain())  # (steps, walkers, d)
        meta = {
            "walkers": walkers,
            "steps": done,
            "seed": seed,
            "free": list(space.free),
            "seconds": time.perf_counter() - t0,
            "acceptance": float(np.mean(sampler.acceptance_fraction)),
        }
        (out / "emcee_meta.json").write_text(json.dumps(meta))
        print(f"emcee {done}/{steps} steps, {meta['seconds']:.0f} s", flush=True)


def run_nuts(
    out: Path,
    chains: int,
    warmup: int,
    samples: int,
    seed: int,
    dense: bool,
    accept: float,
    from_emcee: bool,
) -> None:
    """NUTS from the best fit's Laplace ball (as ``fit_run``), or (``from_emcee``) from the
    last positions of ``chains`` emcee walkers (already in the posterior's bulk)."""
    from invphys.fit import sample_nuts

    _, problem, fit = _setup()
    init = fit
    if from_emcee:
        space = ParamSpace(problem.params)
        last = _physical(space, np.load(out / "emcee_chain.npy")[-1:, :chains])[0]
        init = {n: last[:, j] for j, n in enumerate(space.free)}
    t0 = time.perf_counter()
    post = sample_nuts(
        problem,
        init,
        chains=chains,
        num_warmup=warmup,
        num_samples=samples,
        seed=seed,
        autodiff="forward",
        dense_mass=dense,
        target_accept=accept,
    )
    seconds = time.perf_counter() - t0
    np.save(out / "nuts_chain.npy", post.chain)  # physical units
    meta = {
        "chains": chains,
        "warmup": warmup,
        "samples": samples,
        "seed": seed,
        "seconds": seconds,
        "free": list(post.free),
        "dense_mass": dense,
        "target_accept": accept,
        "from_emcee": from_emcee,
        "divergences": post.settings["divergences"],
        "verdict": post.verdict,
        "acceptance": np.asarray(post.diagnostics.acceptance_fraction).tolist(),
    }
    (out / "nuts_meta.json").write_text(json.dumps(meta))
    print(json.dumps(meta, indent=1))


def _physical(space: ParamSpace, chain_z: np.ndarray) -> np.ndarray:
    flat = chain_z.reshape(-1, chain_z.shape[-1])
    f = jax.jit(jax.vmap(lambda z: space.free_vector(space.to_values(z))))
    return np.asarray(f(flat)).reshape(chain_z.shape)


def _summary(x: np.ndarray) -> dict:
    """x: (draws, chains) of one parameter, physical units."""
    import arviz as az

    d = x.T  # arviz: (chain, draw)
    sd = float(np.std(x))
    ess = float(az.ess(d, method="bulk"))
    row = {"mean": float(np.mean(x)), "sd": sd, "ess": ess, "mcse_mean": sd / np.sqrt(ess)}
    for q in (0.05, 0.5, 0.95):
        row[f"q{round(q * 100):02d}"] = float(np.quantile(x, q))
        row[f"mcse_q{round(q * 100):02d}"] = float(az.mcse(d, method="quantile", prob=q))
    return row


def compare(out: Path, burn: int) -> None:
    _, problem, _ = _setup()
    space = ParamSpace(problem.params)
    ez = np.load(out / "emcee_chain.npy")[burn:]
    nz = np.load(out / "nuts_chain.npy")
    e, n = _physical(space, ez), nz
    emeta = json.loads((out / "emcee_meta.json").read_text())
    nmeta = json.loads((out / "nuts_meta.json").read_text())
    print(
        f"emcee: {emeta['walkers']} walkers x {ez.shape[0]} kept steps (burn {burn}), "
        f"{emeta['seconds']:.0f} s; NUTS: {nmeta['chains']} chains x {nmeta['samples']} "
        f"draws after {nmeta['warmup']} warm-up, {nmeta['seconds']:.0f} s, "
        f"{nmeta['divergences']} divergences"
    )
    print("| parameter | statistic | emcee | NUTS | (NUTS − emcee) / sd | MC error / sd |")
    print("|---|---|---|---|---|---|")
    worst = 0.0
    table = {}
    for j, name in enumerate(space.free):
        a, b = _summary(e[..., j]), _summary(n[..., j])
        sd = a["sd"]
        table[name] = {"emcee": a, "nuts": b}
        for key, label in (("mean", "mean"), ("q05", "5 %"), ("q50", "50 %"), ("q95", "95 %")):
            mc = "mcse_mean" if key == "mean" else f"mcse_{key}"
            err = np.hypot(a[mc], b[mc]) / sd
            dev = (b[key] - a[key]) / sd
            worst = max(worst, abs(dev))
            print(f"| {name} | {label} | {a[key]:.5g} | {b[key]:.5g} | {dev:+.3f} | {err:.3f} |")
        print(f"| {name} | ESS (bulk) | {a['ess']:.0f} | {b['ess']:.0f} | | |")
    print(f"largest |difference| / sd: {worst:.3f}")
    (out / "comparison.json").write_text(json.dumps(table, indent=1))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--emcee", action="store_true")
    p.add_argument("--nuts", action="store_true")
    p.add_argument("--compare", action="store_true")
    p.add_argument("--gradient", action="store_true")
    p.add_argument("--dense", action="store_true", help="NUTS: adapt a dense mass matrix")
    p.add_argument("--accept", type=float, default=0.8, help="NUTS: target acceptance")
    p.add_argument("--from-emcee", action="store_true", help="NUTS: start at emcee's last walkers")
    p.add_argument("--walkers", type=int, default=64)
    p.add_argument("--steps", type=int, default=20000)
    p.add_argument("--block", type=int, default=250)
    p.add_argument("--burn", type=int, default=2000)
    p.add_argument("--chains", type=int, default=4)
    p.add_argument("--warmup", type=int, default=500)
    p.add_argument("--samples", type=int, default=1000)
    p.add_argument("--seed", type=int, default=1)
    a = p.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    if a.gradient:
        gradient_check()
    if a.emcee:
        run_emcee(a.out, a.walkers, a.steps, a.block, a.seed)
    if a.nuts:
        run_nuts(a.out, a.chains, a.warmup, a.samples, a.seed, a.dense, a.accept, a.from_emcee)
    if a.compare:
        compare(a.out, a.burn)


if __name__ == "__main__":
    main()
