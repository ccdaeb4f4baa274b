"""``invphys demo``: the embedded SURFRAD Alamosa day, fitted end to end.

Drivers measured (shortwave and longwave down, air temperature, humidity, wind,
pressure); observation = ``uw_ir``, the upwelling longwave of the downward-looking
pyrgeometer, in radiance space; free parameters albedo, emissivity (truncated normal
0.96 ± 0.02 on [0.85, 1]), the interior node's R and C, the initial interior temperature,
a convection scale, the interior node's process-noise intensity and the sensor's σ.

The headline fit is the grey-box state-space model (``[model] process_noise = true``;
run file ``invphys/io/data/demo/alamosa_state_space.toml``): the interior temperature
follows the physics plus process noise, the likelihood is the extended Kalman filter's
(an approximation: "EKF approximation" wherever it is shown), the best fit and joint
Laplace by BFGS, then a short emcee posterior. The same model with AR(1) errors and no
process noise (the former headline, ``alamosa.toml``) and the other structures of
:func:`_variant_runs` are fitted by least squares for the variants table.

The report puts the thermally inferred albedo next to the albedo the radiometers measured
directly (median of uw_solar / dw_solar where dw_solar > 200 W m⁻²) and compares the model
variants fitted (log-likelihood, AIC/BIC).
"""

from __future__ import annotations

import dataclasses
import math
import time
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["DEMO_RUN", "DEMO_STATE_SPACE_RUN", "measured_albedo", "run_demo"]

#: The demo's AR(1) run file (package data): the model of the headline without process
#: noise, AR(1) errors; a variant of the demo and the base of the others.
DEMO_RUN = "io/data/demo/alamosa.toml"
#: The demo's headline run file: the same model as a grey-box state space.
DEMO_STATE_SPACE_RUN = "io/data/demo/alamosa_state_space.toml"


def _demo_path() -> Path:
    return Path(str(resources.files("invphys").joinpath(DEMO_RUN)))


def _demo_state_space_path() -> Path:
    return Path(str(resources.files("invphys").joinpath(DEMO_STATE_SPACE_RUN)))


def measured_albedo(df=None, threshold: float = 200.0) -> tuple[float, int]:
    """The radiometers' albedo: median of uw_solar / dw_solar where dw_solar > threshold.

    Returns
    -------
    ``(albedo, n_minutes)``.
    """
    from .io import read_surfrad

    df = read_surfrad() if df is None else df
    down = np.asarray(df["shortwave_down"], dtype=float)
    up = np.asarray(df["shortwave_up"], dtype=float)
    m = down > threshold
    return float(np.median(up[m] / down[m])), int(np.count_nonzero(m))


#: The structure ``invphys demo --all-variants`` adds: the soil column, cyclic spin-up,
#: zenith albedo and a fitted pyrgeometer offset (docs/validation.md).
SOIL_RUN = "io/data/demo/alamosa_soil.toml"


def _soil_variants() -> list:
    """The soil-column structure, AR(1) and white (slow: about a minute a fit)."""
    from .build import load_run

    soil = load_run(Path(str(resources.files("invphys").joinpath(SOIL_RUN))))
    label = "soil column, cyclic spin-up, zenith albedo, pyrgeometer offset, flat plate × scale"
    return [(label, soil, "ar1"), (label + ", WHITE noise", soil, "white")]


#: The label of the AR(1) variant (the former headline) in the variants table.
AR1_LABEL = "interior node (R, C), flat plate × scale, AR(1) errors, no process noise"


def _variant_runs(run, all_variants: bool = False):
    """The model variants fitted for comparison (least squares only), in one list:
    ``(label, run, noise)`` with ``noise`` ``"ar1"`` or ``"white"``. ``run`` is the demo's
    AR(1) run file (:data:`DEMO_RUN`); append a structure here to add a row. ``all_variants`` adds the soil-column
    structure (:func:`_soil_variants`)."""
    from .fit import Param

    srf = run.surfaces[0]
    base = dict(srf.params)
    out = [(AR1_LABEL, run, "ar1")]
    # semi-infinite ground: one thermal inertia instead of R and C
    p = {k: v for k, v in base.items() if k not in ("r_value", "heat_capacity")}
    p["thermal_inertia"] = Param(1500.0, 50.0, 8000.0, unit="J m-2 K-1 s-1/2")
    out.append(
        (
            "semi-infinite ground (one thermal inertia), flat plate × scale, AR(1)",
            dataclasses.replace(
                run,
                model=dataclasses.replace(run.model, conduction="semi_infinite"),
                surfaces=(dataclasses.replace(srf, params=p),),
            ),
            "ar1",
        )
    )
    # the simple convection estimate of eq. 16 (times the scale)
    out.append(
        (
            "interior node, eq. 16 simple convection × scale, AR(1)",
            dataclasses.replace(run, model=dataclasses.replace(run.model, convection="simple")),
            "ar1",
        )
    )
    # the same model with a white-noise likelihood and no process noise (a naive fit)
    out.append(("interior node, flat plate × scale, WHITE noise, no process noise", run, "white"))
    return out + (_soil_variants() if all_variants else [])


def _ls_summary(problem, pf, noise: str) -> dict:
    """Exact log-likelihood at the best fit, AIC/BIC comparable across variants."""
    import jax.numpy as jnp

    values = {k: jnp.asarray(v) for k, v in pf.values.items()}
    if noise == "white":
        for o in problem.observations:
            values[f"rho_{o.name}"] = jnp.asarray(0.0)
    ll = float(problem.log_likelihood(values))
    k = pf.result.n_free + sum(1 for o in problem.observations) * (2 if noise == "ar1" else 1)
    n = problem.n_data
    return {
        "loglik": ll,
        "aic": 2 * k - 2 * ll,
        "bic": k * math.log(n) - 2 * ll,
        "k": k,
        "albedo": float(pf.result.values["albedo"]),
        "values": {
            k: float(v) for k, v in pf.result.values.items() if k in problem.physical_params
        },
        "albedo_stderr": float(pf.result.stderr["albedo"]),
        "converged": bool(pf.result.converged),
    }


#: The headline's label in the variants table.
HEADLINE_LABEL = (
    "THIS FIT: state space — interior node (R, C) with process noise, flat plate × scale, "
    "white noise; log-likelihood: EKF approximation"
)


def _state_space_summary(fit) -> dict:
    """The headline's row: the EKF log-likelihood at the best fit, AIC/BIC."""
    k = len(fit.free)
    ll = float(fit.log_likelihood)
    return {
        "loglik": ll,
        "aic": 2 * k - 2 * ll,
        "bic": k * math.log(fit.n_data) - 2 * ll,
        "k": k,
        "albedo": float(fit.values["albedo"]),
        "albedo_stderr": float(fit.stderr["albedo"]),
        "converged": bool(fit.converged),
    }


def _variants_table(fit, variant_stats: list) -> dict:
    """The variants table: the headline (state space) then every least-squares variant."""
    stats = [(HEADLINE_LABEL, _state_space_summary(fit)), *variant_stats]
    best_aic = min(s["aic"] for _, s in stats)
    rows = []
    for label, s in stats:
        se = s["albedo_stderr"]
        rows.append(
            [
                label,
                f"{s['albedo']:.3f} ± {se:.3f}" if math.isfinite(se) else f"{s['albedo']:.3f} ± —",
                f"{s['loglik']:.1f}",
                str(s["k"]),
                f"{s['aic']:.1f}",
                f"{s['aic'] - best_aic:+.1f}",
                f"{s['bic']:.1f}",
                "yes" if s["converged"] else "no",
            ]
        )
    return {
        "header": [
            "model variant",
            "albedo (best fit ± Laplace 1σ)",
            "log-likelihood",
            "k",
            "AIC",
            "ΔAIC",
            "BIC",
            "converged",
        ],
        "rows": rows,
        "note": "The headline is the state-space fit (BFGS on the full negative "
        "log-posterior of the extended Kalman filter, joint Laplace); its log-likelihood is "
        "the EKF approximation of the exact one (the filter linearises the model about its "
        "prediction at every step). The variants are least squares (MAP with the "
        "emissivity prior), their log-likelihood the exact Gaussian AR(1) (or white) "
        "likelihood at the best fit with the noise parameters estimated from its residuals. "
        "Both are likelihoods of the same uw_ir series, so the information criteria compare "
        "them (up to the EKF's approximation; docs/validation.md checks it against a "
        "bootstrap particle filter of 10⁴ particles on this day).",
    }


def _demo_sections(fitted: dict, fit, variant_stats: list, t0: float) -> dict:
    """The demo's own ``result.json`` sections: the variants table and the validation."""
    result: dict[str, Any] = {"variants": _variants_table(fit, variant_stats)}
    a_meas, n_meas = measured_albedo()
    p = fitted["parameters"]["albedo"]
    lo, hi = p["ci90"] if p.get("ci90") else (float("nan"), float("nan"))
    covers = bool(lo <= a_meas <= hi)
    src = "posterior" if fitted.get("mcmc") else "Laplace"
    statement = (
        f"Thermally inferred albedo (state space) {p['value']:.3f}, 90 % {src} interval "
        f"[{lo:.3f}, {hi:.3f}] (width {hi - lo:.3f}). The radiometers measured "
        f"{a_meas:.3f} directly (median of uw_solar/dw_solar over the {n_meas} minutes with "
        f"dw_solar > 200 W m⁻²). The interval "
        + ("COVERS" if covers else "DOES NOT COVER")
        + " the measured albedo."
    )
    mcmc = fitted.get("mcmc") or {}
    if mcmc and not mcmc.get("converged"):
        statement += (
            " The posterior chains are too short to have converged (see Diagnostics), so "
            "this interval is indicative only."
        )
    if p.get("determined") is False:
        statement += (
            f" result.json marks the albedo `determined: false`: {p.get('reason')}. "
            "docs/validation.md gives what in the model causes it."
        )
    elif not covers:
        statement += " The thermal fit does not recover the measured albedo."
    result["validation"] = {
        "statement": statement,
        "measured_albedo": a_meas,
        "measured_albedo_minutes": n_meas,
        "thermal_albedo": p["value"],
        "thermal_albedo_ci90": [lo, hi],
        "ci90_width": hi - lo,
        "covers": covers,
        "determined": p.get("determined"),
        "table": {
            "header": ["albedo", "value", "90 % interval", "how"],
            "rows": [
                [
                    "thermal (this fit: state space)",
                    f"{p['value']:.3f}",
                    f"[{lo:.3f}, {hi:.3f}]",
                    "energy balance with process noise fitted to uw_ir (Kalman filter)",
                ],
                [
                    "measured",
                    f"{a_meas:.3f}",
                    "—",
                    "median uw_solar/dw_solar, dw_solar > 200 W m⁻²",
                ],
            ],
        },
    }
    result["demo_seconds"] = round(time.perf_counter() - t0, 1)
    return result


def _fit_variants(run, quiet: bool, all_variants: bool = False) -> tuple[list, dict]:
    """Every :func:`_variant_runs` structure by least squares: the table's statistics and
    each one's physical best fit (the ``structural`` verdict's variants)."""
    from .build import build_problem
    from .fit._problem import fit_problem

    variant_stats = []
    structural = {}
    for label, vrun, noise in _variant_runs(run, all_variants):
        t = time.perf_counter()
        prob = build_problem(vrun)
        if noise == "white":
            prob = type(prob)(
                prob.predict,
                prob.physical_params,
                [dataclasses.replace(o, noise="white") for o in prob.observations],
                scene=prob.scene,
            )
        pf = fit_problem(prob, rounds=0 if noise == "white" else 1, use_priors=True)
        s = _ls_summary(prob, pf, noise)
        variant_stats.append((label, s))
        structural[label] = s["values"]  # the noise model is part of the structure too
        if not quiet:
            print(f"invphys demo: variant fitted in {time.perf_counter() - t:.0f} s: {label}")
    return variant_stats, structural


def run_demo(
    out: str | Path = "invphys-demo",
    *,
    quiet: bool = False,
    seed: int = 0,
    all_variants: bool = False,
) -> int:
    """Run the demo and write its result folder to ``out``; returns the exit status.
    ``all_variants`` adds the soil-column structure to the variants table (slower)."""
    from .build import load_run
    from .workflow import fit_run

    t0 = time.perf_counter()
    out = Path(out)
    run = load_run(_demo_state_space_path())
    if not quiet:
        print(
            f"invphys demo: SURFRAD Alamosa 2016-01-01, {run.n_steps} steps of "
            f"{run.model.time_step_seconds / 60:g} min; fitting uw_ir (upwelling longwave) "
            "with the state-space model (Kalman filter)"
        )
    # variants first (least squares), then the headline with the posterior
    variant_stats, structural = _fit_variants(load_run(_demo_path()), quiet, all_variants)
    outcome = fit_run(
        run,
        out,
        seed=seed,
        progress=not quiet,
        title="invphys demo: SURFRAD Alamosa, 2016-01-01 (grey-box state space)",
        extra=lambda result, fit: _demo_sections(result, fit, variant_stats, t0),
        variants=structural,
    )
    result = outcome.result
    statement = result["validation"]["statement"]
    if not quiet:
        from .report import format_summary

        print(format_summary(result, out))
        print(statement)
        print(f"invphys demo: done in {result['demo_seconds']:.0f} s")
    return 0
