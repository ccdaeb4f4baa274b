"""Newton iterations per step of the thermal model: kernels and time, A/B in one process.

Run on demand (not a test)::

    python benchmarks/bench_newton.py                 # both workloads, 5 rounds
    python benchmarks/bench_newton.py --rounds 9 --no-pixels

Configurations (``k``: ``newton_iterations``; ``k+e``: then up to e more while a Newton
step exceeds ``newton_tolerance``, ``newton_extra_iterations=e``), compared on

1. one jitted, vmapped 64-walker log-probability call, bench_mcmc's model (SURFRAD day at
   2-min steps, 720 steps, interior node, eq. 16 convection, the upwelling long wave against
   the logged one): the walkers drawn around bench_mcmc's starting values;
2. ``fit_pixels`` on a 1024-pixel bench_pixels video (760 steps of 90 s, flat plate, four
   free parameters), one CPU device, default chunk; warm (each configuration fitted once
   before the timed rounds).

Defaults: 6 (the model's old default), 4 and 3+9 (the new one) for 1; 4 (fit_pixels' old
default) and 3+9 for 2. For each: the kernels of the compiled program's loop bodies (HLO instructions other than
parameters, tuples, constants and bitcasts in each while body: the time scan's body and the
Newton loops inside it), then rounds in which every configuration runs in turn (so a change
of the machine's load hits all alike): the median wall and CPU (``time.process_time``)
seconds per call, and the largest difference of the results from the first configuration.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import time

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from invphys.constants import STEFAN_BOLTZMANN  # noqa: E402
from invphys.models.thermal import Drivers, ThermalModel  # noqa: E402

TRIVIAL = {"parameter", "get-tuple-element", "tuple", "constant", "bitcast"}


def load():
    return " / ".join(f"{x:.2f}" for x in os.getloadavg())


def parse(cfg: str) -> dict:
    n, _, e = cfg.partition("+")
    return {"newton_iterations": int(n), "newton_extra_iterations": int(e or 0)}


def loop_kernels(hlo: str) -> list[tuple[str, int]]:
    """(name, kernels) of every while body in a compiled module's text."""
    bodies = set(re.findall(r"while\(.*?\), condition=%?[\w.\-]+, body=%?([\w.\-]+)", hlo))
    out = []
    for comp in re.split(r"\n(?=\S)", hlo):
        m = re.match(r"%?([\w.\-]+) ", comp)
        if not m or m.group(1) not in bodies:
            continue
        n = 0
        for line in comp.splitlines()[1:]:
            op = re.search(r"= \S+ ([\w\-]+)\(", line)
            if op and op.group(1) not in TRIVIAL:
                n += 1
        out.append((m.group(1), n))
    return out


def report_kernels(label, fn, *args):
    hlo = fn.lower(*args).compile().as_text()
    loops = loop_kernels(hlo)
    desc = ", ".join(f"{name} {n}" for name, n in loops)
    print(f"  {label}: {len(loops)} while bodies, kernels each [{desc}]")


def rounds(fns, args_of, n_calls, n_rounds):
    wall = {k: [] for k in fns}
    cpu = {k: [] for k in fns}
    for _ in range(n_rounds):
        for k, f in fns.items():
            args = args_of(k)
            t, c = time.perf_counter(), time.process_time()
            for _ in range(n_calls):
                jax.block_until_ready(f(*args))
            wall[k].append((time.perf_counter() - t) / n_calls)
            cpu[k].append((time.process_time() - c) / n_calls)
    return wall, cpu


def print_rounds(wall, cpu, unit=1e3, name="ms"):
    first = next(iter(wall))
    for k in wall:
        w, c = np.median(wall[k]), np.median(cpu[k])
        rw = np.median(np.array(wall[k]) / np.array(wall[first]))
        rc = np.median(np.array(cpu[k]) / np.array(cpu[first]))
        print(
            f"| {k} | {unit * w:.3f} | {unit * c:.3f} | {rw:.3f} | {rc:.3f} |"
            f" {', '.join(f'{unit * x:.2f}' for x in wall[k])} |"
        )


def extra_steps(make_fn, args, label, tolerance=1e-5):
    """The share of steps on which the default solve (3, then more while a step exceeds
    ``tolerance``) iterates a 4th time under vmap: the step of the 3rd iteration, |T_s(3) -
    T_s(2)| with fixed counts, above the tolerance in some lane (estimated on the two
    fixed-count trajectories, which agree to well below the tolerance)."""
    t2 = np.asarray(make_fn(2)(args)[1])
    t3 = np.asarray(make_fn(3)(args)[1])
    share = np.mean(np.max(np.abs(t3 - t2), axis=0) > tolerance)
    print(f"  steps with a 4th iteration ({label}): {100 * share:.1f} %")


def mcmc(configs, n_rounds):
    from invphys.io import read_surfrad

    df = read_surfrad().resample("2min").mean().interpolate(limit_direction="both")
    d = Drivers(
        shortwave=jnp.asarray(df["shortwave_down"].to_numpy()),
        longwave_down=jnp.asarray(df["longwave_down"].to_numpy()),
        air_temperature=jnp.asarray(df["air_temperature"].to_numpy()),
        wind_speed=jnp.asarray(df["wind_speed"].to_numpy()),
    )
    obs = jnp.asarray(df["longwave_up"].to_numpy())
    rng = np.random.default_rng(0)
    start = {
        "albedo": 0.2,
        "emissivity": 0.95,
        "r_value": 0.07,
        "heat_capacity": 2.0e5,
        "interior_temperature_initial": 268.0,
        "convection_scale": 1.0,
    }
    walkers = {k: jnp.asarray(v * (1 + 0.05 * rng.standard_normal(64))) for k, v in start.items()}
    walkers["emissivity"] = jnp.clip(walkers["emissivity"], 0.8, 1.0)

    def make(cfg):
        model = ThermalModel(conduction="interior_node", convection="simple", **parse(cfg))

        def logp(p):
            ts = model.simulate(p, d, 120.0).surface_temperature
            pred = p["emissivity"] * STEFAN_BOLTZMANN * ts**4 + (1 - p["emissivity"]) * d[1]
            return -0.5 * jnp.sum(((pred - obs) / 3.0) ** 2), ts

        return jax.jit(jax.vmap(logp))

    fns = {c: make(c) for c in configs}
    print(f"\n1. 64-walker log-probability (eq. 16, 720 steps of 120 s); load {load()}")
    for c, f in fns.items():
        report_kernels(c, f, walkers)
    extra_steps(lambda k: make(str(k)), walkers, "64 walkers")
    ref = np.asarray(fns[configs[0]](walkers)[1])
    for c, f in fns.items():
        lp, ts = f(walkers)
        print(f"  {c}: max |ΔT_s| vs {configs[0]} = {np.max(np.abs(np.asarray(ts) - ref)):.1e} K")
    wall, cpu = rounds(fns, lambda _: (walkers,), 40, n_rounds)
    print(f"  {n_rounds} rounds × 40 calls, load at the end {load()}")
    print(
        "| config | wall ms per call | CPU ms | wall ÷ first (per-round median) | CPU ÷ first |"
        " wall ms per round |"
    )
    print("|---|---|---|---|---|---|")
    print_rounds(wall, cpu)


def pixels(configs, n_rounds, n_pixels):
    from invphys.fit import fit_pixels
    from invphys.synthetic import synthetic_video, video_params

    v = synthetic_video(
        ny=n_pixels // 16, nx=16, n_steps=760, time_step=90.0, n_dead=0, n_saturated=0, n_nan=0
    )
    params = video_params(v)
    fns, maps = {}, {}
    drv = Drivers(*(None if x is None else jnp.asarray(x) for x in v.drivers))
    lanes = {k: jnp.asarray(np.asarray(t).reshape(-1)[:256]) for k, t in v.truth.items()}

    def jac_fn(cfg):
        model = ThermalModel(conduction="interior_node", **parse(str(cfg)))

        def sim(p):
            return model.simulate(p, drv, v.time_step).surface_temperature

        def both(p):
            free = {k: p[k] for k in ("albedo", "emissivity", "r_value")}
            rest = {k: x for k, x in p.items() if k not in free}
            jac = jax.jacfwd(lambda f: sim({**rest, **f}))(free)
            return jac, sim(p)

        return jax.jit(jax.vmap(both))

    print("  the vmapped forward-mode Jacobian of one simulation, 256 lanes (as fit_pixels):")
    for c in configs:
        report_kernels(c, jac_fn(c), lanes)
    extra_steps(jac_fn, lanes, "256 pixels")
    for c in configs:
        model = ThermalModel(conduction="interior_node", **parse(c))
        fns[c] = lambda m=model: fit_pixels(
            v.drivers, v.values, time_step=v.time_step, params=params, model=m
        )
    print(f"\n2. fit_pixels, {n_pixels} px of the bench_pixels video (flat plate); load {load()}")
    for c, f in fns.items():
        t = time.perf_counter()
        maps[c] = f()
        print(f"  {c}: first fit (compiles) {time.perf_counter() - t:.1f} s")
    first = maps[configs[0]]
    names = ("albedo", "emissivity", "r_value", "interior_temperature_initial")
    for c in configs:
        rel = max(
            float(
                np.nanmax(
                    np.abs(np.asarray(maps[c].values[n]) - np.asarray(first.values[n]))
                    / np.abs(np.asarray(first.values[n]))
                )
            )
            for n in names
        )
        print(f"  {c}: largest relative difference of the four maps from {configs[0]}: {rel:.1e}")
    wall, cpu = rounds({c: (lambda f=f: f()) for c, f in fns.items()}, lambda _: (), 1, n_rounds)
    print(f"  {n_rounds} rounds × 1 fit, load at the end {load()}")
    print(
        "| config | wall s per fit | CPU s | wall ÷ first (per-round median) | CPU ÷ first |"
        " wall s per round |"
    )
    print("|---|---|---|---|---|---|")
    print_rounds(wall, cpu, unit=1.0, name="s")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--mcmc-configs", default="6,4,3+9")
    ap.add_argument("--pixel-configs", default="4,3+9")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--pixels", type=int, default=1024)
    ap.add_argument("--no-mcmc", action="store_true")
    ap.add_argument("--no-pixels", action="store_true")
    a = ap.parse_args(argv)
    print(
        f"jax {jax.__version__}, {os.cpu_count()} CPUs, {len(jax.devices())} device(s), "
        f"load {load()}"
    )
    if not a.no_mcmc:
        mcmc(a.mcmc_configs.split(","), a.rounds)
    if not a.no_pixels:
        pixels(a.pixel_configs.split(","), a.rounds, a.pixels)
    return 0


if __name__ == "__main__":
    sys.exit(main())
