"""Convergence of the thermal model's fixed-count Newton solve (issue 22).

Run on demand (not a test)::

    python benchmarks/newton_convergence.py            # every workload below
    python benchmarks/newton_convergence.py --pixels 128

For each workload, the largest |T_s(k iterations) - T_s(12 iterations)| [K] over every
step of every draw, for fixed counts k and for k iterations followed by up to e more while a
Newton step exceeds ``newton_tolerance`` (``k+e``); 12 iterations are the converged reference (from the previous T_s Newton reaches rounding
level in 4-7). Random parameters are drawn across the fit ranges; both convection models
(eq. 16 ``"simple"`` and the default flat plate). The workloads:

- ``video``: the bench_pixels video's drivers (SURFRAD day, 90 s, 760 steps), interior node,
  C of 5 cm concrete, parameters uniform in ``invphys.synthetic.TRUTH_RANGES``;
- ``mcmc``: bench_mcmc's drivers (2-min means, 720 steps), its six parameters across its
  prior ranges (R, C and the convection scale log-uniform);
- ``gaps``: the whole day at 90 s with four blocks of 40-120 steps dropped (the drivers jump
  by 1-3 h at each gap), MCMC ranges;
- ``noon``: 240 steps of 90 s from 18:00 UTC (local noon: the first step starts from the
  air temperature, 10-20 K below T_s), MCMC ranges plus ``surface_temperature_initial``
  uniform in T_a ± 20 K;
- ``tenmin``: the day at 10-min steps (144, the demo's), MCMC ranges.

Prints one table row per workload and convection model; each cell the largest error and, in
brackets, the step where it occurs.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from invphys.models.thermal import Drivers, ThermalModel  # noqa: E402
from invphys.synthetic import TRUTH_RANGES, material_heat_capacity, surfrad_drivers  # noqa: E402

MCMC_RANGES = {
    "albedo": (0.02, 0.8, "lin"),
    "emissivity": (0.8, 1.0, "lin"),
    "r_value": (0.005, 2.0, "log"),
    "heat_capacity": (1.0e4, 2.0e6, "log"),
    "interior_temperature_initial": (240.0, 290.0, "lin"),
    "convection_scale": (0.1, 10.0, "log"),
}


def draw(rng, n, ranges):
    out = {}
    for k, spec in ranges.items():
        lo, hi = spec[:2]
        kind = spec[2] if len(spec) > 2 else "lin"
        if kind == "log":
            out[k] = np.exp(rng.uniform(np.log(lo), np.log(hi), n))
        else:
            out[k] = rng.uniform(lo, hi, n)
    return out


def workloads(rng, n):
    video_t, video = surfrad_drivers(90.0, 760)
    p = draw(rng, n, TRUTH_RANGES)
    p["heat_capacity"] = np.full(n, material_heat_capacity("concrete", 0.05))
    yield "video", video, 90.0, p

    from invphys.io import read_surfrad

    df = read_surfrad().resample("2min").mean().interpolate(limit_direction="both")
    day2 = Drivers(
        shortwave=df["shortwave_down"].to_numpy(),  # pyright: ignore[reportArgumentType]
        longwave_down=df["longwave_down"].to_numpy(),  # pyright: ignore[reportArgumentType]
        air_temperature=df["air_temperature"].to_numpy(),  # pyright: ignore[reportArgumentType]
        wind_speed=df["wind_speed"].to_numpy(),  # pyright: ignore[reportArgumentType]
    )
    yield "mcmc", day2, 120.0, draw(rng, n, MCMC_RANGES)

    _, full = surfrad_drivers(90.0, 959)
    keep = np.ones(959, bool)
    for lo, hi in ((100, 140), (300, 420), (560, 640), (800, 880)):
        keep[lo:hi] = False
    gaps = Drivers(*(None if v is None else np.asarray(v)[keep] for v in full))
    yield "gaps", gaps, 90.0, draw(rng, n, MCMC_RANGES)

    _, noon = surfrad_drivers(90.0, 240, "2016-01-01 18:00+00:00")
    p = draw(rng, n, MCMC_RANGES)
    p["surface_temperature_initial"] = float(noon.air_temperature[0]) + rng.uniform(-20, 20, n)
    yield "noon", noon, 90.0, p

    _, ten = surfrad_drivers(600.0, 144)
    yield "tenmin", ten, 600.0, draw(rng, n, MCMC_RANGES)


def surface(model, params, drivers, dt):
    d = Drivers(*(None if v is None else jnp.asarray(v) for v in drivers))
    f = jax.jit(jax.vmap(lambda p: model.simulate(p, d, dt).surface_temperature))
    return np.asarray(f({k: jnp.asarray(v) for k, v in params.items()}))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--pixels", type=int, default=512, help="parameter draws per workload")
    ap.add_argument(
        "--iterations",
        default="2,3,4,5,6,3+9,4+8",
        help="k (fixed) or k+e (newton_iterations k, newton_extra_iterations e) per column",
    )
    ap.add_argument("--only", default="", help="comma-separated workload names")
    a = ap.parse_args(argv)
    load = " / ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"jax {jax.__version__}, load {load}; {a.pixels} draws per workload")
    ks = a.iterations.split(",")
    only = set(filter(None, a.only.split(",")))
    rng = np.random.default_rng(0)
    print("| workload | convection | " + " | ".join(ks) + " |")
    print("|---|---|" + "---|" * len(ks))
    t0 = time.perf_counter()
    for name, drivers, dt, params in workloads(rng, a.pixels):
        if only and name not in only:
            continue
        for conv in ("simple", "flat_plate"):
            base = dict(conduction="interior_node", convection=conv)
            ref_model = ThermalModel(**base, newton_iterations=12, newton_extra_iterations=0)
            ref = surface(ref_model, params, drivers, dt)
            cells = []
            for k in ks:
                n, _, e = k.partition("+")
                m = ThermalModel(
                    **base, newton_iterations=int(n), newton_extra_iterations=int(e or 0)
                )
                err = np.abs(surface(m, params, drivers, dt) - ref)
                worst = np.unravel_index(np.nanargmax(err), err.shape)[1]
                cells.append(f"{np.nanmax(err):.1e} ({worst})")
            print(f"| {name} | {conv} | " + " | ".join(cells) + " |", flush=True)
    load = " / ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"done in {time.perf_counter() - t0:.0f} s, load {load}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
