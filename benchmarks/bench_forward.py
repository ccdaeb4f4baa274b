"""Forward-model timings: one jitted 720-step ``ThermalModel.simulate`` and 1000 vmapped.

Run on demand (not a test)::

    python benchmarks/bench_forward.py

Drivers: the embedded SURFRAD Alamosa day (``invphys.io.read_surfrad()``) averaged onto
2-min steps (720 steps); the run files' default model (flat-plate convection, constant air
properties, 6 Newton iterations); parameters jittered by 1 % across the 1000 series. Prints
a Markdown table (medians of repeated warm calls; compilation excluded).
"""

from __future__ import annotations

import time

import jax
import jax.numpy as jnp
import numpy as np

from invphys.io import read_surfrad
from invphys.models.thermal import Drivers, ThermalModel

PARAMS = dict(
    albedo=0.25,
    emissivity=0.95,
    r_value=0.07,
    heat_capacity=2e5,
    interior_temperature_initial=268.0,
    thermal_inertia=1200.0,
    thermal_conductivity=1.0,
    density=1600.0,
    specific_heat=1400.0,
)


def _median_time(f, arg, repeats):
    f(arg).block_until_ready()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        f(arg).block_until_ready()
        times.append(time.perf_counter() - t)
    return float(np.median(times))


def main() -> None:
    jax.config.update("jax_enable_x64", True)
    df = read_surfrad().resample("2min").mean().interpolate(limit_direction="both")
    drivers = Drivers(
        shortwave=jnp.asarray(df["shortwave_down"].to_numpy()),
        longwave_down=jnp.asarray(df["longwave_down"].to_numpy()),
        air_temperature=jnp.asarray(df["air_temperature"].to_numpy()),
        wind_speed=jnp.asarray(df["wind_speed"].to_numpy()),
    )
    rng = np.random.default_rng(0)
    batch = {k: jnp.asarray(v * (1 + 0.01 * rng.standard_normal(1000))) for k, v in PARAMS.items()}
    print(f"jax {jax.__version__} on {jax.devices()[0].platform}, {len(df)} steps")
    print("| conduction | one jitted 720-step simulate | vmap over 1000 series |")
    print("|---|---|---|")
    for conduction in ("semi_infinite", "interior_node", "slab"):
        model = ThermalModel(conduction=conduction)

        def run(p, model=model):
            return model.simulate(p, drivers, 120.0).surface_temperature

        one = _median_time(jax.jit(run), PARAMS, 20)
        many = _median_time(jax.jit(jax.vmap(run)), batch, 3)
        print(f"| {conduction} | {1e3 * one:.2f} ms | {many:.3f} s |")


if __name__ == "__main__":
    main()
