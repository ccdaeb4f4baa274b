"""Effective samples per second of the MCMC back-ends on the thermal model.

Run on demand (not a test)::

    python benchmarks/bench_mcmc.py            # full run (~10-15 min on 2 busy cores)
    python benchmarks/bench_mcmc.py --quick    # smoke run
    python benchmarks/bench_mcmc.py --no-nuts  # the emcee ratios, the defaults a user gets
                                               # (every core), for BENCHMARKS.md

Problem: the real SURFRAD Alamosa day (``invphys.io.read_surfrad()``, 2016-01-01),
resampled to 2-minute steps (720 steps); the thermal model ``ThermalModel(conduction=
"interior_node", convection="simple")`` (eq. 16 convection: the NumPy port below is of
this configuration); observation: the upwelling long-wave irradiance
``ε σ T_s⁴ + (1 − ε) L↓`` against the logged ``longwave_up`` with 3 W m⁻² Gaussian noise;
6 free parameters (albedo, emissivity, R, C, initial interior temperature, convection
scale) with uniform priors; 32 walkers × 4 ensembles (128 walkers).

Compared, all with the same emcee sampler and the same move (``EnsembleStretchMove``),
so the chains are statistically identical and ESS per step is the same:

1. emcee + the jitted, vmapped JAX log-probability (``invphys.fit.sample``);
2. emcee + a per-walker NumPy/Python port of the same physics (``vectorize=False``):
   timed over a few steps and extrapolated (ESS per step taken from run 1);
3. emcee + a NumPy port vectorised over walkers (timed likewise);
4. NUTS (``invphys.fit.sample_nuts``, blackjax), 4 chains.

The NumPy ports are checked against the JAX model (surface temperature and
log-probability, to ~1e-8) before timing.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time

if "--cpu" in sys.argv:  # pin before JAX starts its threads
    os.sched_setaffinity(0, {int(sys.argv[sys.argv.index("--cpu") + 1])})

if "--xla-legacy-runtime" in sys.argv:  # must be set before JAX initialises its CPU backend
    os.environ["XLA_FLAGS"] = (
        os.environ.get("XLA_FLAGS", "") + " --xla_cpu_use_thunk_runtime=false"
    ).strip()

from invphys.cli import host_devices  # noqa: E402

# before JAX starts its backend: one CPU device per usable core, as the invphys command
# (the defaults a user gets; --threads N limits it, --cpu K pins to one core: one device)
host_devices(int(sys.argv[sys.argv.index("--threads") + 1]) if "--threads" in sys.argv else None)

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)

import emcee  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from invphys.constants import STEFAN_BOLTZMANN  # noqa: E402
from invphys.fit._least_squares import least_squares  # noqa: E402
from invphys.fit._nuts import sample_nuts  # noqa: E402
from invphys.fit._params import Param, ParamSpace  # noqa: E402
from invphys.fit._sample import EnsembleStretchMove, sample  # noqa: E402
from invphys.io import read_surfrad  # noqa: E402
from invphys.models.thermal import Drivers, ThermalModel  # noqa: E402

DT = 120.0  # s
NOISE = 3.0  # W m-2
WALKERS, ENSEMBLES = 32, 4
# ThermalModel's default Newton solve, repeated by the ports: NEWTON iterations a step, then
# up to NEWTON_EXTRA more while the last step exceeded NEWTON_TOL [K] (vectorised: in any walker)
NEWTON, NEWTON_EXTRA, NEWTON_TOL = 3, 9, 1e-5
BRACKET = (150.0, 450.0)
U0, EPS_DT, LENGTH = 0.1, 0.1, 1.0  # wind_speed_floor, temperature_difference_floor, L

PARAMS = {
    "albedo": Param(0.2, 0.02, 0.8),
    "emissivity": Param(0.95, 0.8, 1.0),
    "r_value": Param(0.07, 0.005, 2.0, unit="m2 K / W"),
    "heat_capacity": Param(2.0e5, 1.0e4, 2.0e6, unit="J / m2 K"),
    "interior_temperature_initial": Param(268.0, 240.0, 290.0, unit="K"),
    "convection_scale": Param(1.0, 0.1, 10.0),
}
NAMES = tuple(PARAMS)
SPACE = ParamSpace(PARAMS)


def load_day():
    df = read_surfrad().resample("2min").mean().interpolate(limit_direction="both")
    assert len(df) == 720, len(df)
    return {
        "sw": df["shortwave_down"].to_numpy(),
        "lw": df["longwave_down"].to_numpy(),
        "ta": df["air_temperature"].to_numpy(),
        "u": df["wind_speed"].to_numpy(),
        "lw_up": df["longwave_up"].to_numpy(),
    }


DAY = load_day()
DRIVERS = Drivers(
    shortwave=jnp.asarray(DAY["sw"]),
    longwave_down=jnp.asarray(DAY["lw"]),
    air_temperature=jnp.asarray(DAY["ta"]),
    wind_speed=jnp.asarray(DAY["u"]),
)
MODEL = ThermalModel(conduction="interior_node", convection="simple")


# ------------------------------------------------------------------------------------------
# JAX model
# ------------------------------------------------------------------------------------------
def jax_surface_temperature(v):
    return MODEL.simulate(v, DRIVERS, DT).surface_temperature


def jax_predicted_lw_up(v):
    ts = jax_surface_temperature(v)
    eps = v["emissivity"]
    return eps * STEFAN_BOLTZMANN * ts**4 + (1.0 - eps) * DRIVERS.longwave_down


def jax_log_like(v, obs):
    return -0.5 * jnp.sum(((jax_predicted_lw_up(v) - obs) / NOISE) ** 2)


def jax_residuals(v, obs):
    return jax_predicted_lw_up(v) - obs


# ------------------------------------------------------------------------------------------
# NumPy ports of the same physics (thermal.py + conduction.py + convection.py, simple h)
# ------------------------------------------------------------------------------------------
_BOUNDS = np.array([[PARAMS[n].lower, PARAMS[n].upper] for n in NAMES])
_LOG_RANGE = np.log(_BOUNDS[:, 1] - _BOUNDS[:, 0])


def np_values(z):
    """Unconstrained z (..., 6) -> values (..., 6) and log-Jacobian (...) (sigmoid maps)."""
    s = 1.0 / (1.0 + np.exp(-z))
    x = _BOUNDS[:, 0] + (_BOUNDS[:, 1] - _BOUNDS[:, 0]) * s
    logjac = np.sum(_LOG_RANGE - np.logaddexp(0.0, -z) - np.logaddexp(0.0, z), axis=-1)
    return x, logjac


def _log_uniform_prior():
    return -float(np.sum(_LOG_RANGE))


def np_surface_temperature_one(x):
    """Per walker: Python floats (math) in the time loop, one walker at a time."""
    a, eps, R, C, tint, scale = (float(t) for t in x)
    sw, lw, ta, u = DAY["sw"], DAY["lw"], DAY["ta"], DAY["u"]
    n = len(ta)
    out = np.empty(n)
    g = 1.0 / R
    arg = DT * g / C
    decay = math.exp(-arg)
    phi = -math.expm1(-arg) / arg
    g1 = g * phi  # interior_node_flux_coefficients, no far side (alpha = 1, beta = 0)
    ts = ta[0]
    sig = STEFAN_BOLTZMANN
    lo0, hi0 = BRACKET
    for i in range(n):
        tai = ta[i]
        forced = 6.0 * (u[i] * u[i] + U0 * U0) ** 0.4 / LENGTH**0.2
        base = (1.0 - a) * sw[i] + eps * lw[i] + g * phi * tint
        x = min(max(ts, lo0), hi0)
        lo, hi = lo0, hi0
        for it in range(NEWTON + NEWTON_EXTRA):
            x_old = x
            dT = x - tai
            q = dT * dT + EPS_DT * EPS_DT
            free = 1.7 * q ** (1.0 / 6.0)
            h = scale * (free + forced)
            f = base - eps * sig * x**4 - h * dT - g1 * x
            dh = scale * 1.7 * (1.0 / 6.0) * q ** (-5.0 / 6.0) * 2.0 * dT
            df = -4.0 * eps * sig * x**3 - h - dh * dT - g1
            if f > 0:
                lo = x
            else:
                hi = x
            xn = x - f / (df if df != 0 else -1.0)
            ok = lo <= xn <= hi and math.isfinite(xn)
            x = x if f == 0 else (xn if ok else 0.5 * (lo + hi))
            if it + 1 >= NEWTON and not abs(x - x_old) > NEWTON_TOL:
                break
        ts = x
        out[i] = ts
        tint = ts + (tint - ts) * decay  # interior_node_update
    return out


def np_log_prob_one(z):
    x, logjac = np_values(np.asarray(z))
    ts = np_surface_temperature_one(x)
    eps = x[1]
    pred = eps * STEFAN_BOLTZMANN * ts**4 + (1.0 - eps) * DAY["lw"]
    return -0.5 * np.sum(((pred - DAY["lw_up"]) / NOISE) ** 2) + _log_uniform_prior() + logjac


def np_surface_temperature_vec(x):
    """Vectorised over walkers: x (n_walkers, 6); NumPy arrays, loop over time."""
    a, eps, R, C, tint, scale = (x[:, j].copy() for j in range(6))
    sw, lw, ta, u = DAY["sw"], DAY["lw"], DAY["ta"], DAY["u"]
    n, m = len(ta), x.shape[0]
    out = np.empty((m, n))
    g = 1.0 / R
    arg = DT * g / C
    decay = np.exp(-arg)
    phi = -np.expm1(-arg) / arg
    g1 = g * phi
    ts = np.full(m, ta[0])
    sig = STEFAN_BOLTZMANN
    lo0, hi0 = BRACKET
    for i in range(n):
        tai = ta[i]
        forced = 6.0 * (u[i] * u[i] + U0 * U0) ** 0.4 / LENGTH**0.2
        base = (1.0 - a) * sw[i] + eps * lw[i] + g * phi * tint
        xx = np.clip(ts, lo0, hi0)
        lo = np.full(m, lo0)
        hi = np.full(m, hi0)
        active = np.ones(m, bool)
        for it in range(NEWTON + NEWTON_EXTRA):
            x_old = xx
            dT = xx - tai
            q = dT * dT + EPS_DT * EPS_DT
            h = scale * (1.7 * q ** (1.0 / 6.0) + forced)
            f = base - eps * sig * xx**4 - h * dT - g1 * xx
            dh = scale * 1.7 * (1.0 / 6.0) * q ** (-5.0 / 6.0) * 2.0 * dT
            df = -4.0 * eps * sig * xx**3 - h - dh * dT - g1
            pos = f > 0
            lo = np.where(pos, xx, lo)
            hi = np.where(pos, hi, xx)
            with np.errstate(all="ignore"):
                xn = xx - f / np.where(df == 0, -1.0, df)
            ok = (xn >= lo) & (xn <= hi) & np.isfinite(xn)
            xx = np.where(f == 0, xx, np.where(ok, xn, 0.5 * (lo + hi)))
            if it + 1 >= NEWTON:
                xx = np.where(active, xx, x_old)  # as JAX's vmapped loop: done walkers kept
                active = active & (np.abs(xx - x_old) > NEWTON_TOL)
                if not active.any():
                    break
        ts = xx
        out[:, i] = ts
        tint = ts + (tint - ts) * decay
    return out


def np_log_prob_vec(z):
    x, logjac = np_values(np.asarray(z))
    ts = np_surface_temperature_vec(x)
    eps = x[:, 1:2]
    pred = eps * STEFAN_BOLTZMANN * ts**4 + (1.0 - eps) * DAY["lw"][None, :]
    ll = -0.5 * np.sum(((pred - DAY["lw_up"][None, :]) / NOISE) ** 2, axis=1)
    return ll + _log_uniform_prior() + logjac


# ------------------------------------------------------------------------------------------
def check_ports(z):
    """NumPy ports against the JAX model: surface temperature and log-probability."""
    from invphys.fit._sample import make_logdensity

    f = jax.jit(jax.vmap(make_logdensity(SPACE, jax_log_like, False), in_axes=(0, None)))
    lp_jax = np.asarray(f(jnp.asarray(z), (jnp.asarray(DAY["lw_up"]),)))
    lp_vec = np_log_prob_vec(z)
    lp_one = np.array([np_log_prob_one(zi) for zi in z[:4]])
    x, _ = np_values(z)
    ts_jax = np.asarray(
        jax.vmap(jax_surface_temperature)({n: jnp.asarray(x[:, j]) for j, n in enumerate(NAMES)})
    )
    ts_vec = np_surface_temperature_vec(x)
    ts_one = np.stack([np_surface_temperature_one(xi) for xi in x[:4]])
    err_ts = max(np.max(np.abs(ts_vec - ts_jax)), np.max(np.abs(ts_one - ts_jax[:4])))
    err_lp = max(
        np.max(np.abs(lp_vec - lp_jax) / np.abs(lp_jax)),
        np.max(np.abs(lp_one - lp_jax[:4]) / np.abs(lp_jax[:4])),
    )
    print(f"NumPy ports vs JAX: max |ΔT_s| = {err_ts:.2e} K, max rel. Δlog p = {err_lp:.2e}")
    assert err_ts < 1e-8 and err_lp < 1e-8, (err_ts, err_lp)


def time_emcee_numpy(fn, vectorize, z0, lp0, n_steps):
    sampler = emcee.EnsembleSampler(
        WALKERS * ENSEMBLES,
        6,
        fn,
        vectorize=vectorize,
        moves=[EnsembleStretchMove(WALKERS, ENSEMBLES)],
    )
    sampler._random.seed(0)
    t = time.perf_counter()
    sampler.run_mcmc(emcee.State(z0, log_prob=lp0), n_steps, skip_initial_state_check=True)
    return (time.perf_counter() - t) / n_steps


def machine():
    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    load = " / ".join(f"{x:.2f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "?"
    cores = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    return (
        f"{cpu}, {os.cpu_count()} logical CPUs (load {load}, 1/5/15 min; this process on cores "
        f"{cores}), Python "
        f"{platform.python_version()}, jax {jax.__version__} on {jax.devices()[0].platform} "
        f"({len(jax.devices())} device(s); the log-probability runs on one), "
        f"numpy {np.__version__}, emcee {emcee.__version__}"
    )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="short smoke run")
    ap.add_argument(
        "--threads",
        type=int,
        default=None,
        help="CPU devices (cores) for JAX (default: every usable core, as the invphys command)",
    )
    ap.add_argument("--steps", type=int, default=2000, help="emcee steps (JAX run)")
    ap.add_argument(
        "--numpy-steps",
        type=int,
        default=10,
        help="scales the steps timed per round (JAX 10x, vectorised NumPy 2x, per-walker x/5)",
    )
    ap.add_argument("--rounds", type=int, default=5, help="interleaved timing rounds")
    ap.add_argument("--nuts-warmup", type=int, default=150)
    ap.add_argument("--no-nuts", action="store_true", help="skip the NUTS run")
    ap.add_argument(
        "--xla-legacy-runtime",
        action="store_true",
        help="XLA_FLAGS=--xla_cpu_use_thunk_runtime=false (faster small while-loops on CPU)",
    )
    ap.add_argument("--nuts-samples", type=int, default=250)
    ap.add_argument(
        "--cpu",
        type=int,
        default=None,
        help="pin the whole benchmark (every back-end) to this one CPU core",
    )
    a = ap.parse_args(argv)
    if a.quick:
        a.steps, a.numpy_steps, a.nuts_warmup, a.nuts_samples, a.rounds = 400, 2, 100, 100, 2
    print("machine:", machine())
    obs = jnp.asarray(DAY["lw_up"])

    # -- starting point: least squares (the other half of invphys.fit) ------------------
    t = time.perf_counter()
    fit = least_squares(jax_residuals, PARAMS, (obs,), sigma=NOISE)
    print(
        f"least squares: {time.perf_counter() - t:.1f} s, converged={fit.converged}, "
        + ", ".join(f"{n}={fit.values[n]:.4g}±{fit.stderr[n]:.2g}" for n in NAMES)
    )

    # -- 1. emcee + vectorised JAX ---------------------------------------------------------
    t = time.perf_counter()
    sample(
        jax_log_like,
        fit,
        params=PARAMS,
        args=(obs,),
        walkers=WALKERS,
        ensembles=ENSEMBLES,
        steps=2,
        burn=0,
        progress=False,
    )  # compile (cached after)
    t_compile = time.perf_counter() - t
    t = time.perf_counter()
    post = sample(
        jax_log_like,
        fit,
        params=PARAMS,
        args=(obs,),
        walkers=WALKERS,
        ensembles=ENSEMBLES,
        steps=a.steps,
        progress=False,
    )
    t_jax = time.perf_counter() - t
    d = post.diagnostics
    ess_min = min(d.ess_bulk.values())
    ess_per_step = ess_min / a.steps  # the burn-in steps count as cost
    jax_step = t_jax / a.steps
    print(
        f"emcee+JAX: {a.steps} steps in {t_jax:.1f} s ({1e3 * jax_step:.2f} ms/step; "
        f"compile {t_compile:.1f} s), min bulk ESS {ess_min:.0f}, acceptance "
        f"{d.acceptance:.2f}, τ max {max(d.tau.values()):.0f}; {post.verdict[:120]}"
    )
    print(
        "posterior: " + ", ".join(f"{n}={post.values[n]:.4g}±{post.stderr[n]:.2g}" for n in NAMES)
    )

    # -- NumPy ports: check, then time from the final JAX state ---------------------------
    z_end = np.array(post.chain[-1])
    z_end = np.stack(
        [
            np.asarray(SPACE.to_unconstrained({n: z_end[w, j] for j, n in enumerate(NAMES)}))
            for w in range(z_end.shape[0])
        ]
    )
    check_ports(z_end[:16])
    lp_end = np_log_prob_vec(z_end)
    # Interleaved timing: the three log-probabilities drive the same emcee sampler and
    # move from the same state, in alternating short blocks, so that a change in the
    # machine's load (shared CPUs) hits all three alike; medians over the rounds.
    from invphys.fit._sample import _VectorisedLogProb, resolve_model, vectorised_logdensity

    space, fn, inc = resolve_model(jax_log_like, PARAMS, False)
    vlp = _VectorisedLogProb(vectorised_logdensity(space, fn, inc), (obs,))
    n_jax, n_vec, n_one = 10 * a.numpy_steps, 2 * a.numpy_steps, max(a.numpy_steps // 5, 1)
    times = {"jax": [], "vec": [], "one": []}
    for _ in range(a.rounds):
        times["jax"].append(time_emcee_numpy(vlp, True, z_end, lp_end, n_jax))
        times["vec"].append(time_emcee_numpy(np_log_prob_vec, True, z_end, lp_end, n_vec))
        times["one"].append(time_emcee_numpy(np_log_prob_one, False, z_end, lp_end, n_one))
    t_jax_i, t_vec, t_one = (float(np.median(times[k])) for k in ("jax", "vec", "one"))
    print(
        f"interleaved, {a.rounds} rounds (median s/step): JAX {t_jax_i:.4f} ({n_jax} steps "
        f"per round), vectorised NumPy {t_vec:.4f} ({n_vec}), per-walker NumPy {t_one:.4f} "
        f"({n_one}; {a.rounds * n_one} steps in all, extrapolated to the run's length)"
    )
    print("  per round:", {k: [round(x, 4) for x in v] for k, v in times.items()})
    # The ratio within each round (the same load for both) is the fairest statistic on a
    # shared machine; the table's ratios use the medians above, these show their spread.
    r_one = np.array(times["one"]) / np.array(times["jax"])
    r_vec = np.array(times["vec"]) / np.array(times["jax"])
    print(
        f"  per-round ratios: per-walker/JAX median {np.median(r_one):.0f}× "
        f"(range {r_one.min():.0f}–{r_one.max():.0f}), vectorised/JAX median "
        f"{np.median(r_vec):.1f}× (range {r_vec.min():.1f}–{r_vec.max():.1f})"
    )
    jax_step = t_jax_i  # the sampler loop alone, like the NumPy runs

    rows = [
        ("emcee + vectorised JAX (invphys)", ess_per_step / jax_step),
        ("emcee + per-walker NumPy", ess_per_step / t_one),
        ("emcee + walker-vectorised NumPy", ess_per_step / t_vec),
    ]
    if not a.no_nuts:
        rows.append(run_nuts(a, fit, obs))
    base = rows[0][1]
    print(f"\nXLA_FLAGS={os.environ.get('XLA_FLAGS', '')!r}")
    print("| sampler | ESS/s (min over params) | JAX emcee ÷ this |")
    print("|---|---|---|")
    for name, v in rows:
        print(f"| {name} | {v:.3g} | {base / v:.3g} |")
    print(
        f"\nratio JAX / per-walker NumPy = {base / rows[1][1]:.0f}× (target ≥ 100×); "
        f"JAX / vectorised NumPy = {base / rows[2][1]:.1f}× (target ≥ 10×)"
        + (f"; NUTS / emcee-JAX = {rows[3][1] / base:.2f}" if len(rows) > 3 else "")
    )
    return 0


def run_nuts(a, fit, obs):
    t = time.perf_counter()
    nuts = sample_nuts(
        jax_log_like,
        fit,
        params=PARAMS,
        args=(obs,),
        num_warmup=a.nuts_warmup,
        num_samples=a.nuts_samples,
        chains=4,
        seed=0,
    )
    t_nuts = time.perf_counter() - t
    nd = nuts.diagnostics
    ess_nuts = min(nd.ess_bulk.values())
    print(
        f"NUTS: {a.nuts_warmup}+{a.nuts_samples} × 4 chains in {t_nuts:.1f} s (incl. "
        f"compile and warm-up), min bulk ESS {ess_nuts:.0f}, divergences "
        f"{nuts.settings['divergences']}; {nuts.verdict[:120]}"
    )

    return ("NUTS (blackjax, incl. compile+warm-up)", ess_nuts / t_nuts)


if __name__ == "__main__":
    sys.exit(main())
