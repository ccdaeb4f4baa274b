"""Benchmark: per-pixel fits of a thermal video. Run on demand, not a test.

    python benchmarks/bench_pixels.py                # everything below (~30 min on 2 cores)
    python benchmarks/bench_pixels.py --no-scaling   # the ratios in one run (~20 min)
    python benchmarks/bench_pixels.py --same-physics-only
                                                     # fit_pixels vs the same-physics scipy
                                                     # loop (eq. 16) only
    python benchmarks/bench_pixels.py --float32 --pixels 1024
                                                     # dtype="float32" against float64
    taskset -c 0 python benchmarks/bench_pixels.py --same-physics-only
                                                     # the same, the process on one core
    python benchmarks/bench_pixels.py --scaling-only # the scaling tables (~12 min)
    python benchmarks/bench_pixels.py --scaling-only --scaling-pixels 76800 --scaling-steps ""
                                                     # the full 320 x 240 x 760 video only
    python benchmarks/bench_pixels.py --scaling-only --steps 76 --scaling-pixels 2560 \
        --scaling-steps ""                           # 76 steps of 90 s (night only)

Ratios (defaults): fit_pixels on 2560 pixels (8 x 320), optimistix on 256 random ones of
them, scipy on 200 random ones, the NumPy LM on 256 random ones; chunk 256 for ours and
optimistix; the same data, starts and bounds. Scaling, one fresh process per point:
pixels 256 / 2560 / 25 600 / 76 800 (the full video, 240 x 320) at 760 steps of 90 s;
steps 76 / 240 / 760 / 7600 at 2560 pixels over the same 19 h of the day (steps of 900 /
285 / 90 / 9 s, the 1-min SURFRAD records interpolated), so the problem (and its LM step
count) stays the same and only the series length changes. Each point reports the warm
time net of any compilation JAX reports inside it, the mean Levenberg-Marquardt steps per
pixel, the peak RSS of the fit (kernel VmHWM reset after the video is generated, the
stack itself included) and ru_maxrss of the whole process.

Workload: 760 steps of 1.5 min (19 h) of the SURFRAD Alamosa day (2016-01-01 00:00 UTC on;
the 1-min records linearly interpolated to the 90-s step, not repeated), a synthetic video
from invphys's own ThermalModel(conduction="interior_node", flat-plate
convection with the measured wind) with smooth known maps of the four free parameters
(albedo, emissivity, interior-node R, initial interior temperature; C fixed from the
concrete preset, 5 cm), Gaussian noise 0.3 K. Every method gets the same noisy data and the
same starting values (invphys.synthetic.video_params).

Methods, each timed warm (compilation excluded, reported separately):
  ours        invphys.fit.fit_pixels (least_squares_batch: hand-written vmapped LM, rounds
              with straggler re-batching), chunk_size pixels per solve;
  optimistix  jax.jit(jax.vmap(optimistix.least_squares)) with
              LevenbergMarquardt(rtol=1e-8, atol=1e-8), throw=False, max_steps=256, the same
              JAX forward model, the same bound transform (invphys.fit.ParamSpace), the same
              chunk size;
  scipy       scipy.optimize.least_squares(method="trf", bounds=...), default 2-point
              Jacobian and tolerances, looped over a random sample of pixels and extrapolated,
              on the same model written in NumPy (numpy_model below: identical to
              invphys's ThermalModel to ~1e-13 K; a Python loop over the steps);
  numpy       a Levenberg-Marquardt written in NumPy, vectorised over pixels (numpy_model on
              (B,) arrays, forward-difference Jacobian), on --numpy-pixels pixels.

Same physics (first table): the same maps simulated with ThermalModel(conduction=
"interior_node", convection="simple") (eq. 16) plus the same noise;
fit_pixels with that model against scipy.optimize.least_squares(method="trf") looped over a
random sample of pixels on python_model_simple (the same equations on Python floats, the
same safeguarded Newton with the analytic derivative; checked against invphys to < 1e-8 K),
both at fit_pixels' tolerances (1e-8 on the step and the cost, gtol 1e-10). Agreement there:
the largest |ours - scipy| / stderr_ours over the four parameters, <= 0.1 per pixel.

Agreement: a parameter agrees when |a - b| <= max(1e-5 |b|, 0.01 stderr_ours); a pixel
agrees when all four do.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import resource
import subprocess
import sys
import time
import types

import numpy as np

FREE = ("albedo", "emissivity", "r_value", "interior_temperature_initial")


_COMPILE_S = [0.0]  # seconds JAX reports spent tracing/lowering/compiling, running total


_THREADS = [None]  # --threads: the CPU devices (cores) fit_pixels splits its lanes over


def _setup(threads=None):
    """x64 and, before JAX starts its backend, one CPU device per usable core (or
    ``threads``), as the ``invphys`` command sets them: the defaults a user gets. Under
    ``taskset -c 0`` that is one device."""
    from invphys.cli import host_devices

    host_devices(threads)
    import jax

    jax.config.update("jax_enable_x64", True)

    def listen(name, secs, **_):
        if name.startswith("/jax/core/compile/"):
            _COMPILE_S[0] += secs

    jax.monitoring.register_event_duration_secs_listener(listen)


def layout(pixels: int) -> tuple[int, int]:
    """(ny, nx) of a video of ``pixels`` pixels: rows of the camera's 320 where they fit
    (76 800 -> 240 x 320, the full video), else rows of 16."""
    nx = 320 if pixels % 320 == 0 else 16 if pixels % 16 == 0 else pixels
    return pixels // nx, nx


def make(pixels: int, steps: int, seed: int = 0, time_step: float = 90.0):
    from invphys.synthetic import synthetic_video, video_params

    ny, nx = layout(pixels)
    v = synthetic_video(
        ny=ny,
        nx=nx,
        n_steps=steps,
        time_step=time_step,
        n_dead=0,
        n_saturated=0,
        n_nan=0,
        seed=seed,
    )
    return v, video_params(v)


class LMSteps:
    """Records the Levenberg-Marquardt steps of every pixel fit_pixels solves (a wrapper
    around the least_squares_batch that invphys.fit._pixels calls; benchmark-only
    instrumentation, the solve itself is untouched)."""

    def __enter__(self):
        from invphys.fit import _pixels

        self._mod, self._orig, self.steps, self.rounds = _pixels, _pixels.least_squares_batch, [], 0

        def wrapped(*args, **kw):
            res = self._orig(*args, **kw)
            self.steps.append(np.asarray(res.n_steps))
            self.rounds += int(res.n_rounds)
            return res

        _pixels.least_squares_batch = wrapped
        return self

    def __exit__(self, *exc):
        self._mod.least_squares_batch = self._orig


def run_ours(v, params, chunk, dtype="float64", warmup_pixels=1024, model=None):
    """fit_pixels on the whole video, warm. The warm-up fits the first rows (at least
    ``warmup_pixels`` pixels, whole rows, at most the video) so that the chunk solve and
    most of the straggler rounds' bucket shapes are compiled; a shape first met in the
    timed fit compiles there, and that time (JAX's own compile events) is reported and
    taken off. Returns (maps, warm seconds net of compilation, compile seconds of the
    warm-up, compile seconds inside the timed fit, mean LM steps per pixel, LM rounds)."""
    from invphys.fit import fit_pixels

    chunk = chunk or None  # 0 / None: fit_pixels' default (256 per CPU device)
    kw = dict(time_step=v.time_step, params=params, chunk_size=chunk, dtype=dtype, model=model)
    ny, nx = v.values.shape[1:]
    if chunk is None:
        from invphys.fit._devices import n_devices

        chunk = 256 * n_devices()
    rows = min(ny, max(1, -(-max(chunk, warmup_pixels) // nx)))
    t = time.perf_counter()
    fit_pixels(v.drivers, v.values[:, :rows], **kw)
    t_warm = time.perf_counter() - t
    c0 = _COMPILE_S[0]
    with LMSteps() as rec:
        t = time.perf_counter()
        m = fit_pixels(v.drivers, v.values, **kw)
        dt = time.perf_counter() - t
    c_in = _COMPILE_S[0] - c0
    # the padded lanes sit at the end of each chunk's n_steps; keep the real ones
    # (with several threads the chunks finish in any order: count them all when no lane
    # was padded)
    lanes = np.concatenate(rec.steps)
    if lanes.size != ny * nx:
        lanes = np.concatenate(
            [s[: min(chunk, ny * nx - i * chunk)] for i, s in enumerate(rec.steps)]
        )
    steps = float(lanes.mean())
    return m, dt - c_in, t_warm, c_in, steps, rec.rounds


def _model_fns(v, params):
    import jax
    import jax.numpy as jnp

    from invphys.fit import ParamSpace
    from invphys.models.thermal import ThermalModel

    model = ThermalModel(conduction="interior_node")
    drv = type(v.drivers)(*(None if d is None else jnp.asarray(d) for d in v.drivers))
    space = ParamSpace(params)
    fixed = {k: p.value for k, p in params.items() if p.fixed}

    def predict(values):
        return model.simulate({**fixed, **values}, drv, v.time_step).surface_temperature

    return jax, jnp, space, predict


def run_optimistix(v, params, chunk, idx):
    import optimistix as optx

    jax, jnp, space, predict = _model_fns(v, params)
    solver = optx.LevenbergMarquardt(rtol=1e-8, atol=1e-8)

    def resid(z, y):
        vals = space.to_values(z)
        return predict({k: vals[k] for k in FREE}) - y

    def one(z0, y):
        sol = optx.least_squares(resid, solver, z0, args=y, throw=False, max_steps=256)
        return sol.value

    f = jax.jit(jax.vmap(one))
    flat = v.values.reshape(v.values.shape[0], -1)
    z0 = np.asarray(space.z0)
    t = time.perf_counter()
    f(jnp.tile(z0, (chunk, 1)), jnp.asarray(flat[:, idx[:chunk]].T)).block_until_ready()
    t_compile = time.perf_counter() - t
    out = []
    t = time.perf_counter()
    for lo in range(0, idx.size, chunk):
        ii = idx[lo : lo + chunk]
        pad = np.concatenate([ii, np.full(chunk - ii.size, ii[0])])
        z = f(jnp.tile(z0, (chunk, 1)), jnp.asarray(flat[:, pad].T))
        out.append(np.asarray(z)[: ii.size])
    dt = time.perf_counter() - t
    z = np.concatenate(out)
    vals = jax.vmap(space.to_values)(jnp.asarray(z))
    return {k: np.asarray(vals[k]) for k in FREE}, dt, t_compile


def run_scipy(v, params, idx):
    from scipy.optimize import least_squares

    sim = numpy_model(v.drivers, v.time_step)
    C = params["heat_capacity"].value

    def f(x):
        return sim(x[0], x[1], x[2], C, x[3])

    x0 = np.array([params[k].value for k in FREE], float)
    lo, hi = _bounds(params)
    flat = v.values.reshape(v.values.shape[0], -1)
    out = np.empty((idx.size, 4))
    nfev = 0
    t = time.perf_counter()
    for j, i in enumerate(idx):
        y = flat[:, i]
        r = least_squares(lambda x, y=y: f(x) - y, x0, method="trf", bounds=(lo, hi))
        out[j] = r.x
        nfev += r.nfev
    dt = time.perf_counter() - t
    return {k: out[:, j] for j, k in enumerate(FREE)}, dt, nfev


# ------------------------------------------- the same-physics baseline: eq. 16, Python floats
SIMPLE_MODEL = dict(conduction="interior_node", convection="simple")
# ThermalModel's default Newton solve, which the ports below repeat: NEWTON iterations a step,
# then up to NEWTON_EXTRA more while the last step exceeded NEWTON_TOL [K]
NEWTON, NEWTON_EXTRA, NEWTON_TOL = 3, 9, 1e-5


def simple_video(v, seed=1):
    """The video ``v``'s truth maps simulated with eq. 16 convection (SIMPLE_MODEL) plus
    Gaussian noise of the same sigma: the workload of the same-physics comparison."""
    import jax
    import jax.numpy as jnp

    from invphys.models.thermal import ThermalModel

    model = ThermalModel(**SIMPLE_MODEL)
    drv = type(v.drivers)._make(None if d is None else jnp.asarray(d) for d in v.drivers)
    n, ny, nx = v.values.shape
    truth = {k: jnp.asarray(np.asarray(t).reshape(-1)) for k, t in v.truth.items()}
    sim = jax.jit(jax.vmap(lambda p: model.simulate(p, drv, v.time_step).surface_temperature))
    clean = np.asarray(sim(truth)).T
    rng = np.random.default_rng(seed)
    values = (clean + v.sigma * rng.standard_normal(clean.shape)).reshape(n, ny, nx)
    return types.SimpleNamespace(
        drivers=v.drivers, values=values, time_step=v.time_step, truth=v.truth, sigma=v.sigma
    ), model


def python_model_simple(drivers, time_step):
    """ThermalModel(**SIMPLE_MODEL) for one pixel on Python floats (``math``): eq. 16
    convection (forced part hoisted), the exact-exponential interior node, the same
    safeguarded Newton (NEWTON iterations from the previous T_s, then up to NEWTON_EXTRA
    more while a step exceeds NEWTON_TOL; bracket 150-450 K) with the
    analytic derivative. ``simulate(albedo, emissivity, r_value, heat_capacity, t_int0)``
    -> (n,) T_s [K]."""
    from invphys.constants import STEFAN_BOLTZMANN as SIGMA

    sw = [float(x) for x in np.asarray(drivers.shortwave, float)]
    lw = [float(x) for x in np.asarray(drivers.longwave_down, float)]
    ta = [float(x) for x in np.asarray(drivers.air_temperature, float)]
    u = np.asarray(drivers.wind_speed, float)
    forced = [float(x) for x in 6.0 * (u * u + 0.1**2) ** 0.4]  # L = 1 m
    eps2 = 0.1**2
    dt = float(time_step)

    def simulate(albedo, emissivity, r_value, heat_capacity, t_int0):
        g = 1.0 / r_value
        arg = dt * g / heat_capacity
        decay = math.exp(-arg)
        g1 = g * (-math.expm1(-arg) / arg)
        es = emissivity * SIGMA
        tint, ts = t_int0, ta[0]
        out = np.empty(len(ta))
        for i, tai in enumerate(ta):
            base = (1.0 - albedo) * sw[i] + emissivity * lw[i] + g1 * tint
            x = min(max(ts, 150.0), 450.0)
            lo, hi = 150.0, 450.0
            for it in range(NEWTON + NEWTON_EXTRA):
                x_old = x
                d = x - tai
                q = d * d + eps2
                q6 = q ** (1.0 / 6.0)
                h = 1.7 * q6 + forced[i]
                x3 = x * x * x
                f = base - es * x3 * x - h * d - g1 * x
                df = -4.0 * es * x3 - h - 1.7 * q6 * d * d / (3.0 * q) - g1
                if f > 0:
                    lo = x
                else:
                    hi = x
                xn = x - f / (df if df != 0 else -1.0)
                if f != 0:
                    x = xn if lo <= xn <= hi and math.isfinite(xn) else 0.5 * (lo + hi)
                if it + 1 >= NEWTON and not abs(x - x_old) > NEWTON_TOL:
                    break
            ts = x
            out[i] = ts
            tint = ts + (tint - ts) * decay
        return out

    return simulate


def check_simple_port(v, model):
    """python_model_simple against invphys's ThermalModel(**SIMPLE_MODEL) at three truth
    pixels: max |dT_s| (asserted below 1e-8 K)."""
    import jax.numpy as jnp

    drv = type(v.drivers)._make(None if d is None else jnp.asarray(d) for d in v.drivers)
    sim = python_model_simple(v.drivers, v.time_step)
    names = (*FREE[:3], "heat_capacity", FREE[3])
    worst = 0.0
    for i in (0, v.values.shape[2] // 2, -1):
        p = {k: float(np.asarray(v.truth[k])[0, i]) for k in names}
        ref = np.asarray(model.simulate(p, drv, v.time_step).surface_temperature)
        worst = max(worst, float(np.abs(sim(*(p[k] for k in names)) - ref).max()))
    print(f"same-physics Python model vs invphys: max |dT_s| = {worst:.1e} K", flush=True)
    assert worst < 1e-8, worst


def run_scipy_simple(v, params, idx, ftol=1e-8, xtol=1e-8, gtol=1e-10):
    """scipy.optimize.least_squares(method="trf") per pixel on python_model_simple, the
    tolerances of fit_pixels (rtol 1e-8 on the step and the cost, gtol 1e-10), the default
    2-point Jacobian. Returns (values, seconds, evaluations per pixel)."""
    from scipy.optimize import least_squares

    sim = python_model_simple(v.drivers, v.time_step)
    C = float(params["heat_capacity"].value)
    x0 = np.array([params[k].value for k in FREE], float)
    lo, hi = _bounds(params)
    flat = v.values.reshape(v.values.shape[0], -1)
    out = np.empty((idx.size, 4))
    nfev = 0
    t = time.perf_counter()
    for j, i in enumerate(idx):
        y = flat[:, i]

        def resid(x, y=y):
            return sim(x[0], x[1], x[2], C, x[3]) - y

        r = least_squares(resid, x0, method="trf", bounds=(lo, hi), ftol=ftol, xtol=xtol, gtol=gtol)
        out[j] = r.x
        nfev += r.nfev + 4 * r.njev  # the 2-point Jacobian: one evaluation per parameter
    dt = time.perf_counter() - t
    return {k: out[:, j] for j, k in enumerate(FREE)}, dt, nfev / idx.size


def agreement_se(ours, stderr, other, idx):
    """Per pixel, the largest |ours - other| / stderr_ours over the four parameters."""
    worst = np.zeros(idx.size)
    for k in FREE:
        a = np.asarray(ours[k]).reshape(-1)[idx]
        s = np.asarray(stderr[k]).reshape(-1)[idx]
        worst = np.maximum(worst, np.abs(a - other[k]) / s)
    return worst


def _n_devices() -> int:
    import jax

    return len(jax.local_devices())


def ratios_simple(a):
    """fit_pixels against the same-physics scipy loop (eq. 16, Python floats)."""
    v0, params = make(a.pixels, a.steps)
    v, model = simple_video(v0)
    npix = a.pixels
    check_simple_port(v, model)
    m, t_ours, tc, c_in, lm, _ = run_ours(v, params, a.chunk, model=model)
    rng = np.random.default_rng(2)
    idx = np.sort(rng.choice(npix, size=min(a.scipy_pixels, npix), replace=False))
    sp, t_sp, nfev = run_scipy_simple(v, params, idx)
    worst = agreement_se(m.values, m.stderr, sp, idx)
    per_ours, per_sp = t_ours / npix, t_sp / idx.size
    print(
        f"\neq. 16 workload ({SIMPLE_MODEL}), {npix} pixels, chunk {a.chunk or 'default'}, "
        f"CPU cores this process may use {len(os.sched_getaffinity(0))}, JAX devices "
        f"{_n_devices()}; load {os.getloadavg()[0]:.2f} (1-min):\n"
        "| method | pixels timed | per pixel | fit_pixels faster by | pixels within 0.1 SE "
        "(largest |diff|/SE) |\n|---|---|---|---|---|"
    )
    print(
        f"| invphys.fit.fit_pixels ({lm:.1f} LM steps per pixel, {m.counts()['OK']} OK; "
        f"warm-up {tc:.1f} s, {c_in:.1f} s compile taken off) | {npix} | "
        f"{per_ours * 1e3:.3f} ms | 1 | - |"
    )
    print(
        f"| scipy.optimize.least_squares(trf) loop, same physics on Python floats "
        f"({nfev:.0f} model evaluations per pixel) | {idx.size} | {per_sp * 1e3:.1f} ms | "
        f"**{per_sp / per_ours:.0f}x** | {np.mean(worst <= 0.1) * 100:.1f} % "
        f"({worst.max():.3f}) |",
        flush=True,
    )


def float32_check(a):
    """fit_pixels(dtype="float32") against float64 on the same video: CPU time of a warm
    fit and the parameter differences in units of the float64 standard error."""
    from invphys.fit import fit_pixels

    v, params = make(a.pixels, a.steps)
    maps = {}
    for dtype in ("float64", "float32"):
        kw = dict(time_step=v.time_step, params=params, dtype=dtype)
        fit_pixels(v.drivers, v.values, **kw)  # warm: every bucket shape compiled
        t, c = time.perf_counter(), time.process_time()
        maps[dtype] = fit_pixels(v.drivers, v.values, **kw)
        print(
            f"{dtype}: warm fit {time.perf_counter() - t:.2f} s wall, "
            f"{time.process_time() - c:.2f} s CPU, {maps[dtype].counts()['OK']} OK; load "
            f"{os.getloadavg()[0]:.2f}",
            flush=True,
        )
    m64, m32 = maps["float64"], maps["float32"]
    ok = (m64.status == 0) & (m32.status == 0)
    for k in FREE:
        d = (np.abs(m32.values[k] - m64.values[k]) / m64.stderr[k])[ok]
        r = (m32.stderr[k] / m64.stderr[k])[ok]
        print(
            f"{k}: |f32 - f64| / SE median {np.median(d):.2e}, max {d.max():.2e}; "
            f"SE ratio median {np.median(r):.4f}"
        )


# ------------------------------------------------------------------ the model in NumPy
def numpy_model(drivers, time_step):
    """ThermalModel(conduction="interior_node", flat-plate convection,
    constant air properties, L = 1 m) written in NumPy, vectorised over pixels: returns
    ``simulate(albedo, emissivity, r_value, heat_capacity, t_int0) -> (B, n)`` T_s [K].
    The same equations as invphys.models (docs/physics.md §4–6); Newton's slope by a central
    difference (0.01 K) instead of autodiff, same bracket safeguard and iterations (NEWTON,
    then while any pixel's step exceeds NEWTON_TOL, at most NEWTON_EXTRA more)."""
    from scipy.constants import g as G

    from invphys.constants import STEFAN_BOLTZMANN as SIGMA
    from invphys.models import convection as cv

    nu, k, pr = (
        cv.AIR_KINEMATIC_VISCOSITY_300K,
        cv.AIR_THERMAL_CONDUCTIVITY_300K,
        cv.AIR_PRANDTL_300K,
    )
    kappa = nu / pr
    sw = np.asarray(drivers.shortwave, float)
    lw = np.asarray(drivers.longwave_down, float)
    ta = np.asarray(drivers.air_temperature, float)
    uu = np.sqrt(np.asarray(drivers.wind_speed, float) ** 2 + 0.1**2)
    re = uu / nu  # L = 1 m
    s = 0.5 * (1 + np.tanh(np.log(re / cv.REYNOLDS_TRANSITION) / 0.05))
    h_forced = k * ((1 - s) * 0.664 * np.sqrt(re) + s * (0.037 * re**0.8 - 871.0)) * pr ** (1 / 3)

    def h(ts, i):
        dT = ts - ta[i]
        film = 0.5 * (ts + ta[i])
        ra = G * np.sqrt(dT**2 + 0.1**2) / (film * nu * kappa)
        s3 = 0.5 * (1 + np.tanh(np.log(ra / cv._RA_CROSS) / 0.5))
        unstable = (1 - s3) * 0.54 * ra**0.25 + s3 * 0.15 * ra ** (1 / 3)
        s2 = 0.5 * (1 + np.tanh(dT / 0.25))
        h_free = k * ((1 - s2) * 0.27 * ra**0.25 + s2 * unstable)
        return (h_forced[i] ** 3 + h_free**3) ** (1 / 3)

    def simulate(albedo, emissivity, r_value, heat_capacity, t_int0):
        b = np.broadcast(albedo, emissivity, r_value, t_int0).shape
        n = ta.size
        g1 = 1.0 / r_value
        a = time_step * g1 / heat_capacity
        decay = np.exp(-a)
        phi = -np.expm1(-a) / a
        tint = np.broadcast_to(np.asarray(t_int0, float), b).copy()
        ts = np.full(b, ta[0])
        out = np.empty((*b, n))
        for i in range(n):
            sw_abs = (1 - albedo) * sw[i]
            c0 = -g1 * phi * tint
            c1 = g1 * phi

            def f(x, i=i, sw_abs=sw_abs, c0=c0, c1=c1):
                return (
                    sw_abs
                    + emissivity * lw[i]
                    - emissivity * SIGMA * x**4
                    - h(x, i) * (x - ta[i])
                    - (c0 + c1 * x)
                )

            x = np.clip(np.where(np.isfinite(ts), ts, ta[i]), 150.0, 450.0)
            lo = np.full(b, 150.0)
            hi = np.full(b, 450.0)
            for it in range(NEWTON + NEWTON_EXTRA):
                x_old = x
                fx = f(x)
                df = (f(x + 0.005) - f(x - 0.005)) / 0.01
                lo = np.where(fx > 0, x, lo)
                hi = np.where(fx > 0, hi, x)
                xn = x - fx / np.where(df == 0, -1.0, df)
                ok = (xn >= lo) & (xn <= hi) & np.isfinite(xn)
                x = np.where(fx == 0, x, np.where(ok, xn, 0.5 * (lo + hi)))
                if it + 1 >= NEWTON and not np.any(np.abs(x - x_old) > NEWTON_TOL):
                    break
            ts = x
            tint = ts + (tint - ts) * decay
            out[..., i] = ts
        return out

    return simulate


def _bounds(params):
    lo = np.array([params[k].lower for k in FREE], float)
    hi = np.array([params[k].upper for k in FREE], float)
    return lo, hi


def run_numpy_vectorised(v, params, idx, max_iter=60):
    """A Levenberg-Marquardt in NumPy vectorised over pixels: the NumPy model above, a
    forward-difference Jacobian in the logistic-transformed space, per-pixel damping."""
    sim = numpy_model(v.drivers, v.time_step)
    C = params["heat_capacity"].value
    lo, hi = _bounds(params)
    flat = v.values.reshape(v.values.shape[0], -1)[:, idx].T  # (B, n)
    B = idx.size

    def x_of(z):
        return lo + (hi - lo) / (1 + np.exp(-z))

    def resid(z):
        x = x_of(z)
        return sim(x[:, 0], x[:, 1], x[:, 2], C, x[:, 3]) - flat

    x0 = np.array([params[k].value for k in FREE], float)
    z = np.tile(np.log((x0 - lo) / (hi - x0)), (B, 1))
    r = resid(z)
    cost = 0.5 * (r**2).sum(1)
    lam = np.full(B, 1e-3)
    active = np.ones(B, bool)
    t = time.perf_counter()
    for _ in range(max_iter):
        if not active.any():
            break
        a = np.flatnonzero(active)
        za, ra = z[a], r[a]
        J = np.empty((a.size, ra.shape[1], 4))
        for j in range(4):
            hstep = 1e-7 * (1 + np.abs(za[:, j]))
            zz = za.copy()
            zz[:, j] += hstep
            rr = sim(*(x_of(zz)[:, q] for q in (0, 1, 2)), C, x_of(zz)[:, 3]) - flat[a]
            J[:, :, j] = (rr - ra) / hstep[:, None]
        A = np.einsum("bni,bnj->bij", J, J)
        g = np.einsum("bni,bn->bi", J, ra)
        D = np.einsum("bii->bi", A)
        D = np.maximum(D, 1e-12 * D.max(1, keepdims=True) + 1e-300)  # a column of zeros
        step = np.linalg.solve(A + (lam[a, None] * D)[:, :, None] * np.eye(4), -g[..., None])[
            ..., 0
        ]
        zt = za + step
        rt = resid_sub(zt, flat[a], sim, x_of, C)
        ct = 0.5 * (rt**2).sum(1)
        better = ct < cost[a]
        rel = (cost[a] - ct) / cost[a]
        z[a[better]] = zt[better]
        r[a[better]] = rt[better]
        cost[a[better]] = ct[better]
        lam[a] = np.where(better, lam[a] / 10, lam[a] * 10)
        done = (better & (rel < 1e-12)) | (lam[a] > 1e12)
        active[a[done]] = False
    dt = time.perf_counter() - t
    x = x_of(z)
    return {k: x[:, j] for j, k in enumerate(FREE)}, dt


def resid_sub(z, y, sim, x_of, C):
    x = x_of(z)
    return sim(x[:, 0], x[:, 1], x[:, 2], C, x[:, 3]) - y


def agreement(ours, stderr, other, idx):
    ok = np.ones(idx.size, bool)
    for k in FREE:
        a = np.asarray(ours[k]).reshape(-1)[idx]
        s = np.asarray(stderr[k]).reshape(-1)[idx]
        b = other[k]
        ok &= np.abs(a - b) <= np.maximum(1e-5 * np.abs(b), 0.01 * s)
    return float(ok.mean())


def _vm_kib(field: str) -> int | None:
    """A ``Vm*`` line of /proc/self/status [KiB] (Linux), or None."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(field + ":"):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


def _reset_peak_rss() -> bool:
    """Reset the kernel's peak-RSS mark (VmHWM) of this process (Linux >= 4.0:
    ``echo 5 > /proc/self/clear_refs``); False where that is not possible."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def scaling_point(pixels, steps, chunk, time_step, threads=None):
    """One scaling point in this (fresh) process; prints one JSON line.

    The synthetic video is made first (its generation holds the clean and the noisy
    stack and temporaries: that peak is the generator's, not fit_pixels'); then only the
    noisy stack and the drivers are kept, the peak-RSS mark is reset and fit_pixels
    runs (compile + warm fit). ``peak_fit_mib``: the peak RSS of the fit, the video stack
    it reads included; ``maxrss_mib``: ru_maxrss of the whole process, generation
    included."""
    import gc
    import types

    _setup(threads)
    t_gen = time.perf_counter()
    v, params = make(pixels, steps, time_step=time_step)
    t_gen = time.perf_counter() - t_gen
    v = types.SimpleNamespace(drivers=v.drivers, values=v.values, time_step=v.time_step)
    gc.collect()
    reset = _reset_peak_rss()
    rss_before = _vm_kib("VmRSS")
    m, dt, tc, c_in, lm, rounds = run_ours(v, params, chunk)
    hwm = _vm_kib("VmHWM") if reset else None
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # MiB (Linux: KiB)
    print(
        json.dumps(
            dict(
                pixels=pixels,
                steps=steps,
                time_step=time_step,
                chunk=chunk,
                seconds=dt,
                warmup=tc,
                compile_in_timed=c_in,
                generate=t_gen,
                lm_steps=lm,
                rounds=rounds,
                n_chunks=m.n_chunks,
                rss_before_fit_mib=None if rss_before is None else rss_before / 1024,
                peak_fit_mib=None if hwm is None else hwm / 1024,
                maxrss_mib=rss,
                stack_mib=v.values.nbytes / 2**20,
                ok=int(m.counts()["OK"]),
                devices=_n_devices(),
                load=os.getloadavg()[0],
            )
        )
    )


def _ints(s: str) -> list[int]:
    return [int(x) for x in s.split(",") if x.strip()]


def _run_point(px, st, chunk, ts, log, threads=None):
    commit = _commit()
    out = subprocess.run(
        [
            sys.executable,
            __file__,
            "--scaling-point",
            str(px),
            str(st),
            str(chunk),
            repr(float(ts)),
            *(["--threads", str(threads)] if threads else []),
        ],
        capture_output=True,
        text=True,
    )
    if out.returncode != 0:
        raise RuntimeError(f"scaling point {px} x {st} failed:\n{out.stderr[-3000:]}")
    d = json.loads(out.stdout.strip().splitlines()[-1])
    if log:
        with open(log, "a") as f:
            f.write(json.dumps({**d, "src_commit": commit}) + "\n")
    return d


def _commit() -> str:
    """The last commit that touched src/ (the code measured), or "?"."""
    try:
        return subprocess.run(
            ["git", "log", "-1", "--format=%h", "--", "src"],
            capture_output=True,
            text=True,
            cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
        ).stdout.strip()
    except OSError:
        return "?"


def _print_point(d):
    px, st = d["pixels"], d["steps"]
    pk = "-" if d["peak_fit_mib"] is None else f"{d['peak_fit_mib']:.0f}"
    print(
        f"| {px} | {st} x {d['time_step']:g} s | {d['devices']} | {d['chunk'] or 'default'} | "
        f"{d['seconds']:.2f} | "
        f"{d['seconds'] / (px * st) * 1e6:.2f} | {d['lm_steps']:.1f} | "
        f"{d['seconds'] / (px * st * d['lm_steps']) * 1e9:.2f} | {d['compile_in_timed']:.1f} | "
        f"{d['stack_mib']:.0f} | {pk} | {d['maxrss_mib']:.0f} | {d['load']:.2f} |",
        flush=True,
    )


_HEAD = (
    "| pixels | steps x step | devices (cores) | chunk | seconds | us/(pixel*step) | "
    "mean LM steps/pixel | ns/(pixel*step*LM step) | compile in timed fit s (taken off) | "
    "stack MiB | peak RSS of the fit MiB | ru_maxrss MiB (generation incl.) | load |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|---|---|"
)


def scaling(a):
    """The scaling tables: pixels at a.steps x 90 s, then steps over a fixed span."""
    head = _HEAD
    print(f"\nscaling in pixels (fresh process per point; warm time; src/ at {_commit()}):")
    print(head)
    for px in _ints(a.scaling_pixels):
        _print_point(_run_point(px, a.steps, a.scaling_chunk or a.chunk, 90.0, a.log))
    span = a.span
    print(
        f"\nscaling in steps: {a.scaling_step_pixels} pixels, the same {span:g} s of the day "
        "at a shorter step (fresh process per point):"
    )
    print(head)
    for st in _ints(a.scaling_steps):
        d = _run_point(a.scaling_step_pixels, st, a.scaling_chunk or a.chunk, span / st, a.log)
        _print_point(d)


def video(a):
    """The full 320 x 240 x 760 video with the defaults (every usable core, the default
    chunk and flat-plate model), then a fixed subset of its rows on one core and on every
    core (the 1 vs all-cores speed-up on the same pixels); a fresh process per point."""
    print(f"\nthe full video and the cores (fresh process per point; src/ at {_commit()}):")
    print(_HEAD)
    _print_point(_run_point(a.video_pixels, a.steps, a.chunk, 90.0, a.log, a.threads))
    for threads in (1, a.threads or len(os.sched_getaffinity(0))):
        _print_point(_run_point(a.video_subset, a.steps, a.chunk, 90.0, a.log, threads))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--pixels", type=int, default=2560, help="pixels fitted by ours")
    ap.add_argument("--steps", type=int, default=760)
    ap.add_argument(
        "--chunk",
        type=int,
        default=0,
        help="chunk size (ours and optimistix; 0: fit_pixels' default, 256 per CPU device)",
    )
    ap.add_argument(
        "--threads",
        type=int,
        default=None,
        help="CPU devices (cores) for fit_pixels (default: every usable core, as the "
        "invphys command; under taskset -c 0 one)",
    )
    ap.add_argument(
        "--video",
        action="store_true",
        help="the full 320 x 240 x 760 video (time, peak memory) and a subset on 1 vs all cores",
    )
    ap.add_argument(
        "--video-pixels", type=int, default=76800, help="pixels of the video (320 x 240)"
    )
    ap.add_argument(
        "--video-subset", type=int, default=5120, help="pixels of the 1-core subset (16 rows)"
    )
    ap.add_argument(
        "--optimistix-pixels", type=int, default=256, help="random pixels for optimistix"
    )
    ap.add_argument("--scipy-pixels", type=int, default=200, help="random pixels for scipy")
    ap.add_argument("--numpy-pixels", type=int, default=256, help="random pixels, NumPy LM")
    ap.add_argument("--no-scaling", action="store_true", help="the ratios only")
    ap.add_argument("--float32", action="store_true", help="only dtype float32 against float64")
    ap.add_argument(
        "--same-physics-only",
        action="store_true",
        help="only fit_pixels against the same-physics scipy loop (eq. 16)",
    )
    ap.add_argument("--scaling-only", action="store_true", help="the scaling tables only")
    ap.add_argument(
        "--scaling-pixels", default="256,2560,25600,76800", help="pixel counts (760 steps)"
    )
    ap.add_argument("--scaling-steps", default="76,240,760,7600", help="step counts")
    ap.add_argument(
        "--scaling-step-pixels", type=int, default=2560, help="pixels for the step scaling"
    )
    ap.add_argument("--scaling-chunk", type=int, default=0, help="chunk (default --chunk)")
    ap.add_argument(
        "--span", type=float, default=68400.0, help="span of the step scaling [s] (19 h)"
    )
    ap.add_argument("--log", default=None, help="append each scaling point (JSON) here")
    ap.add_argument("--scaling-point", nargs=4, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.scaling_point:
        px, st, ch, ts = a.scaling_point
        return scaling_point(int(px), int(st), int(ch), float(ts), a.threads)
    _setup(a.threads)
    import jax

    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs "
        f"(shared), {platform.system()}; jax {jax.__version__} on {jax.devices()[0].platform}, "
        f"{len(jax.devices())} device(s), cores this process may use "
        f"{len(os.sched_getaffinity(0))}; load average at start "
        f"{' / '.join(f'{x:.2f}' for x in os.getloadavg())} (1/5/15 min); "
        f"src/ at commit {_commit()}",
        flush=True,
    )
    if a.float32:
        return float32_check(a)
    if a.video:
        video(a)
        print(f"load average at the end {os.getloadavg()[0]:.2f}")
        return None
    if a.same_physics_only:
        ratios_simple(a)
    elif not a.scaling_only:
        ratios_simple(a)
        ratios(a)
    if not (a.no_scaling or a.same_physics_only):
        scaling(a)
    print(f"load average at the end {os.getloadavg()[0]:.2f}")


def ratios(a):
    v, params = make(a.pixels, a.steps)
    npix = a.pixels
    print(
        f"workload measured: {npix} pixels {layout(npix)} x {a.steps} steps of 90 s, "
        f"chunk {a.chunk}",
        flush=True,
    )
    m, t_ours, tc_ours, c_in, lm, _ = run_ours(v, params, a.chunk)
    print(
        f"ours: {t_ours:.2f} s warm ({t_ours / npix * 1e3:.2f} ms/pixel; {c_in:.1f} s of "
        f"compilation inside the timed fit taken off), warm-up fit {tc_ours:.1f} s, mean LM "
        f"steps/pixel {lm:.1f}, {m.counts()}",
        flush=True,
    )
    rng = np.random.default_rng(0)

    def sample(k):
        return np.sort(rng.choice(npix, size=min(k, npix), replace=False))

    idx_ox = sample(a.optimistix_pixels)
    ox, t_ox, tc_ox = run_optimistix(v, params, a.chunk or 256, idx_ox)
    print(
        f"optimistix: {t_ox:.2f} s warm for {idx_ox.size} random pixels "
        f"({t_ox / idx_ox.size * 1e3:.2f} ms/pixel), compile {tc_ox:.1f} s",
        flush=True,
    )
    idx_sp = sample(a.scipy_pixels)
    sp, t_sp, nfev = run_scipy(v, params, idx_sp)
    print(
        f"scipy trf: {t_sp:.2f} s for {idx_sp.size} random pixels "
        f"({t_sp / idx_sp.size * 1e3:.1f} ms/pixel, nfev {nfev / idx_sp.size:.0f}/pixel "
        "not counting the 2-point Jacobian's 4 evaluations per iteration)",
        flush=True,
    )
    idx_np = sample(a.numpy_pixels)
    nv, t_np = run_numpy_vectorised(v, params, idx_np)
    print(f"numpy vectorised LM: {t_np:.2f} s for {idx_np.size} random pixels", flush=True)
    per = {
        "ours": (t_ours / npix, npix),
        "optimistix": (t_ox / idx_ox.size, idx_ox.size),
        "scipy": (t_sp / idx_sp.size, idx_sp.size),
        "numpy": (t_np / idx_np.size, idx_np.size),
    }
    agree = {
        "ours": float("nan"),
        "optimistix": agreement(m.values, m.stderr, ox, idx_ox),
        "scipy": agreement(m.values, m.stderr, sp, idx_sp),
        "numpy": agreement(m.values, m.stderr, nv, idx_np),
    }
    full = 320 * 240
    print(
        "\n| method | pixels timed | s/pixel | full 320x240 video (extrapolated) | "
        "ours faster by | pixels agreeing |"
    )
    print("|---|---|---|---|---|---|")
    for k in per:
        t, n = per[k]
        print(
            f"| {k} | {n} | {t * 1e3:.2f} ms | {t * full / 60:.1f} min | "
            f"{t / per['ours'][0]:.1f}x | {agree[k] * 100:.1f} % |"
        )


if __name__ == "__main__":
    main()
