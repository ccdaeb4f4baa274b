"""``invphys demo``: the embedded SURFRAD Alamosa day, fitted end to end.

Drivers measured (shortwave and longwave down, air temperature, humidity, wind,
pressure); observation = ``uw_ir``, the upwelling longwave of the downward-looking
pyrgeometer, in radiance space; free parameters albedo, emissivity (truncated normal
0.96 ± 0.02 on [0.85, 1]), the interior node's R and C, the initial interior temperature
and a convection scale; AR(1) errors. The run file is ``invphys/io/data/demo/alamosa.toml``.

The report puts the thermally inferred albedo next to the albedo the radiometers measured
directly (median of uw_solar / dw_solar where dw_solar > 200 W m⁻²) and compares the model
variants fitted (least squares, exact AR(1) likelihood, AIC/BIC).
"""

from __future__ import annotations

import dataclasses
import math
import time
from importlib import resources
from pathlib import Path

import numpy as np

__all__ = ["DEMO_RUN", "measured_albedo", "run_demo"]

#: The demo's run file (package data).
DEMO_RUN = "io/data/demo/alamosa.toml"


def _demo_path() -> Path:
    return Path(str(resources.files("invphys").joinpath(DEMO_RUN)))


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


def _variant_runs(run, all_variants: bool = False):
    """Model variants fitted for comparison (least squares only); ``all_variants`` adds
    the soil-column structure (:func:`_soil_variants`)."""
    from .fit import Param

    srf = run.surfaces[0]
    base = dict(srf.params)
    out = []
    # 1. semi-infinite ground: one thermal inertia instead of R and C
    p = {k: v for k, v in base.items() if k not in ("r_value", "heat_capacity")}
    p["thermal_inertia"] = Param(1500.0, 50.0, 8000.0, unit="J m-2 K-1 s-1/2")
    out.append(
        (
            "semi-infinite ground (one thermal inertia), flat plate × scale",
            dataclasses.replace(
                run,
                model=dataclasses.replace(run.model, conduction="semi_infinite"),
                surfaces=(dataclasses.replace(srf, params=p),),
            ),
            "ar1",
        )
    )
    # 2. the simple convection estimate of eq. 16 (times the scale)
    out.append(
        (
            "interior node, eq. 16 simple convection × scale",
            dataclasses.replace(run, model=dataclasses.replace(run.model, convection="simple")),
            "ar1",
        )
    )
    # 3. the same model with a white-noise likelihood (what a naive fit does)
    out.append(("interior node, flat plate × scale, WHITE noise", run, "white"))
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


def _demo_sections(fitted: dict, fit, variant_stats: list, t0: float) -> dict:
    """The demo's own ``result.json`` sections: the variants table and the validation."""
    variant_stats = list(variant_stats)
    rows = []
    main = _ls_summary(fit.problem, fit, "ar1")
    variant_stats.insert(0, ("THIS FIT: interior node (R, C), flat plate × scale, AR(1)", main))
    best_aic = min(s["aic"] for _, s in variant_stats)
    for label, s in variant_stats:
        rows.append(
            [
                label,
                f"{s['albedo']:.3f} ± {s['albedo_stderr']:.3f}",
                f"{s['loglik']:.1f}",
                str(s["k"]),
                f"{s['aic']:.1f}",
                f"{s['aic'] - best_aic:+.1f}",
                f"{s['bic']:.1f}",
                "yes" if s["converged"] else "no",
            ]
        )
    result = {}
    result["variants"] = {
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
        "note": "least squares (MAP with the emissivity prior) per variant; the "
        "log-likelihood is the exact Gaussian AR(1) (or white) likelihood at the best fit "
        "with the noise parameters estimated from its residuals.",
    }
    a_meas, n_meas = measured_albedo()
    p = fitted["parameters"]["albedo"]
    lo, hi = p["ci90"] if p.get("ci90") else (float("nan"), float("nan"))
    covers = bool(lo <= a_meas <= hi)
    src = "posterior" if fitted.get("mcmc") else "Laplace"
    statement = (
        f"Thermally inferred albedo {p['value']:.3f}, 90 % {src} interval "
        f"[{lo:.3f}, {hi:.3f}] (width {hi - lo:.3f}). The radiometers measured "
        f"{a_meas:.3f} directly (median of uw_solar/dw_solar over the {n_meas} minutes with "
        f"dw_solar > 200 W m⁻²). The interval "
        + ("COVERS" if covers else "DOES NOT COVER")
        + " the measured albedo."
    )
    if not covers:
        statement += (
            " The thermal fit does not recover the measured albedo: with this model the "
            "residuals are strongly autocorrelated (a slow, structured misfit, not sensor "
            "noise), and the albedo trades off against the convection scale and the "
            "interior node's R and C (see 'What the data determine' and the variants table: "
            "the model structure moves the thermal albedo by more than its interval's "
            "width). docs/validation.md explains what in the model causes it."
        )
    result["validation"] = {
        "statement": statement,
        "measured_albedo": a_meas,
        "measured_albedo_minutes": n_meas,
        "thermal_albedo": p["value"],
        "thermal_albedo_ci90": [lo, hi],
        "ci90_width": hi - lo,
        "covers": covers,
        "table": {
            "header": ["albedo", "value", "90 % interval", "how"],
            "rows": [
                [
                    "thermal (this fit)",
                    f"{p['value']:.3f}",
                    f"[{lo:.3f}, {hi:.3f}]",
                    "energy balance fitted to uw_ir",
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


def run_demo(
    out: str | Path = "invphys-demo",
    *,
    quiet: bool = False,
    seed: int = 0,
    all_variants: bool = False,
) -> int:
    """Run the demo and write its result folder to ``out``; returns the exit status.
    ``all_variants`` adds the soil-column structure to the variants table (slower)."""
    from .build import build_problem, load_run
    from .fit._problem import fit_problem
    from .workflow import fit_run

    t0 = time.perf_counter()
    out = Path(out)
    run = load_run(_demo_path())
    if not quiet:
        print(
            f"invphys demo: SURFRAD Alamosa 2016-01-01, {run.n_steps} steps of "
            f"{run.model.time_step_seconds / 60:g} min; fitting uw_ir (upwelling longwave)"
        )
    # variants first (least squares), then the main fit with the posterior
    variant_stats = []
    structural = {}  # every variant: conduction, convection and the noise model
    for label, vrun, noise in _variant_runs(run, all_variants):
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
    outcome = fit_run(
        run,
        out,
        seed=seed,
        progress=not quiet,
        title="invphys demo: SURFRAD Alamosa, 2016-01-01",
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
