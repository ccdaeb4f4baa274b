"""The verdicts' error rates over synthetic replicates on the real SURFRAD Alamosa drivers
(issue 18): the combined adequacy verdict's false-alarm rate when the model is right, the
power of ``determined`` for the parameters the design makes identifiable, and the
detection rate of two wrong models (a thick soil slab fitted with the interior node — in
its periodic state, and, as a documented failure, started isothermal; a 3 W m⁻²
pyrgeometer offset).

Every replicate is the upwelling longwave ``LW↑ = εσT_s⁴ + (1 − ε)LW↓`` of a simulated
surface (10-min steps over the day, the embedded drivers of
:func:`invphys.synthetic.surfrad_drivers`) plus AR(1) sensor noise (σ = 0.5 W m⁻²,
ρ = 0.5 at 10 min: a 14-min correlation time). Each is fitted as :func:`~invphys.fit.
fit_problem` fits a run (a white least-squares fit with the emissivity prior; moment
estimates of σ and ρ; the Prais–Winsten-whitened refit with both held), all replicates of
a case in one :func:`~invphys.fit.least_squares_batch` call per round; the verdicts are
then those of :func:`invphys.fit._adequacy.adequacy_verdict` (Ljung–Box, runs, the offset
variant with the pyrgeometer's 3 W m⁻² accuracy, Holm, slow misfit) and of
:func:`invphys.report._determined.reasons_for`, from the same residuals and Jacobians.

``python tests/fit/test_verdict_rates.py`` prints the rates; ``… --slabs`` the detection
rate for other physical slabs (:data:`OTHER_SLABS`).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import stats

from invphys.constants import STEFAN_BOLTZMANN
from invphys.fit import Param, TruncatedNormal, least_squares_batch
from invphys.fit._adequacy import (
    SensorResiduals,
    adequacy_verdict,
    offset_step,
    unit_offset_rows,
)
from invphys.fit._identifiability import analyse
from invphys.fit._noise import ar1_whiten, estimate_ar1
from invphys.fit._predictive import laplace_interval
from invphys.models.thermal import ThermalModel
from invphys.report._determined import reasons_for
from invphys.synthetic import surfrad_drivers

jax.config.update("jax_enable_x64", True)

DT, N = 600.0, 144  # the day at 10-min steps
# the sensor noise [W m-2]: the high-frequency part of the day's 10-min uw_ir means (their
# second differences give 0.51 W m-2; the 1-min record's first differences 0.33), and its
# lag-1 correlation at 10 min (a 14-min correlation time)
SIGMA, RHO = 0.5, 0.5
OFFSET_SD = 3.0  # the pyrgeometer's stated accuracy [W m-2] (the offset variant's prior)
REPLICATES = 200
EMISSIVITY_PRIOR = TruncatedNormal(0.96, 0.02, 0.85, 1.0)  # the run files' prior

TRUTH = {
    "albedo": 0.25,
    "emissivity": 0.95,
    "r_value": 0.3,
    "heat_capacity": 1.0e5,
    "interior_temperature_initial": 266.0,
}
PARAMS = {  # as the demo's run file declares them (bounds, starts, the emissivity prior)
    "albedo": Param(0.3, 0.02, 0.9, unit="1"),
    "emissivity": Param(0.96, 0.85, 1.0, prior=EMISSIVITY_PRIOR, unit="1"),
    "r_value": Param(0.1, 0.001, 5.0, unit="m2 K W-1"),
    "heat_capacity": Param(1.0e5, 1.0e3, 1.0e7, unit="J m-2 K-1"),
    "interior_temperature_initial": Param(265.0, 230.0, 300.0, unit="K"),
}
NAMES = tuple(PARAMS)
#: The wrong-structure truth: a thick ground of dry sandy soil (Oke 1987 Table 4.1, 40 %
#: pore space: k 0.30 W m-1 K-1, rho 1600 kg m-3, c_p 800 J kg-1 K-1, the ``dry_soil``
#: preset; thermal inertia 620 J m-2 K-1 s-1/2), on the model's default graded grid: at least
#: five diurnal damping depths (sqrt(2 kappa / omega) = 8.0 cm), 19 cells from 3.1 mm at the
#: surface growing by 1.2 to 0.48 m, adiabatic bottom (the diurnal wave is 0.7 % of its
#: surface amplitude there).
SLAB = {
    "albedo": 0.25,
    "emissivity": 0.95,
    "thermal_conductivity": 0.3,
    "density": 1600.0,
    "specific_heat": 800.0,
    "interior_temperature_initial": 266.0,
}
#: Its initial state: the periodic state of the day's drivers repeated (``spin_up =
#: "cyclic"``), the profile a ground has after days of like weather; the ``"isothermal"``
#: case starts the whole 0.48 m column at 266 K instead (a state no ground is in at the
#: start of a day).
SLAB_STARTS = {"slab": "cyclic", "slab_isothermal": "none"}
#: Other slabs a user meets (script mode only): saturated sandy soil (Oke 1987 Table 4.1,
#: the ``wet_soil`` preset; 19 cells to 0.85 m), in its periodic state and isothermal; a
#: 0.20 m concrete roof slab (the ``concrete`` preset: k 0.8, rho 2300, c_p 880) over a room
#: at 293 K through the interior film (0.13 m2 K W-1), periodic.
OTHER_SLABS = {
    "wet_soil": (
        {"spin_up": "cyclic"},
        {"thermal_conductivity": 2.2, "density": 2000.0, "specific_heat": 1480.0},
    ),
    "wet_soil_isothermal": (
        {},
        {"thermal_conductivity": 2.2, "density": 2000.0, "specific_heat": 1480.0},
    ),
    "concrete_roof": (
        {"spin_up": "cyclic", "slab_bottom": "film", "slab_thickness": 0.2},
        {
            "thermal_conductivity": 0.8,
            "density": 2300.0,
            "specific_heat": 880.0,
            "bottom_temperature": 293.0,
        },
    ),
}

_TIMES, _DRV = surfrad_drivers(DT, N)
DRIVERS = type(_DRV)._make(None if v is None else jnp.asarray(v) for v in _DRV)
NODE = ThermalModel(conduction="interior_node", newton_iterations=4)


def longwave_up(model, values):
    """``εσT_s⁴ + (1 − ε)LW↓`` of ``model`` on the day. [W m-2]"""
    ts = model.simulate(values, DRIVERS, DT).surface_temperature
    eps = values["emissivity"]
    return eps * STEFAN_BOLTZMANN * ts**4 + (1.0 - eps) * DRIVERS.longwave_down


def ar1_noise(rng, shape, sigma=SIGMA, rho=RHO):
    e = np.empty(shape)
    e[:, 0] = rng.normal(scale=sigma, size=shape[0])
    innov = rng.normal(scale=sigma * math.sqrt(1 - rho * rho), size=shape)
    for t in range(1, shape[1]):
        e[:, t] = rho * e[:, t - 1] + innov[:, t]
    return e


def rows(v, y, rho, scale):
    """The least-squares rows of one replicate, as ``Problem.residuals`` makes them with
    the emissivity prior appended (``least_squares(use_priors=True)``): the Prais–Winsten
    innovations of observed − predicted over the innovation scale, then ``(ε − μ)/sd``."""
    e = y - longwave_up(NODE, {**v, "convection_scale": 1.0})
    w = jnp.concatenate([jnp.sqrt(1.0 - rho * rho) * e[:1], e[1:] - rho * e[:-1]]) / scale
    prior = (v["emissivity"] - EMISSIVITY_PRIOR.mean) / EMISSIVITY_PRIOR.sd
    return jnp.concatenate([w, prior[None]])


def _jacobians(x, y, rho, scale):
    """``(B, N + 1, p)`` Jacobians of :func:`rows` in the physical parameters."""

    def one(xx, yy, r, s):
        return jax.jacfwd(lambda z: rows(dict(zip(NAMES, z, strict=True)), yy, r, s))(xx)

    return np.asarray(jax.jit(jax.vmap(one))(x, y, rho, scale))


def _ar1_estimates(e):
    est = [estimate_ar1(row, np.ones(N, bool)) for row in e]
    return np.array([s for s, _ in est]), np.array([r for _, r in est])


def fit_replicates(y):
    """Two-step feasible GLS of every replicate (:func:`invphys.fit.fit_problem`'s
    ``rounds=1``); the verdicts of each.

    Returns
    -------
    dict of ``adequate`` (B,), ``tests`` (each replicate's failed test names), ``reasons``
    (each replicate's ``{parameter: [codes]}``), ``values`` (B, p) and ``status``.
    """
    bsz = y.shape[0]
    zero, one = np.zeros(bsz), np.ones(bsz)
    white = least_squares_batch(rows, PARAMS, (y, zero, one), max_steps=300)
    x0 = np.stack([white.values[k] for k in NAMES], axis=1)
    e0 = y - np.asarray(jax.jit(jax.vmap(lambda x: longwave_up(NODE, _v(x))))(x0))
    sigma0, rho0 = _ar1_estimates(e0)
    scale0 = sigma0 * np.sqrt(np.clip(1.0 - rho0**2, 1e-6, None))
    starts = {
        k: Param(np.clip(white.values[k], p.lower + 1e-6, p.upper - 1e-6), p.lower, p.upper)
        for k, p in PARAMS.items()
    }
    starts["emissivity"] = Param(
        np.clip(white.values["emissivity"], 0.85 + 1e-6, 1.0 - 1e-6),
        0.85,
        1.0,
        prior=EMISSIVITY_PRIOR,
    )
    fit = least_squares_batch(rows, starts, (y, rho0, scale0), max_steps=300)
    x = np.stack([fit.values[k] for k in NAMES], axis=1)
    e = y - np.asarray(jax.jit(jax.vmap(lambda xx: longwave_up(NODE, _v(xx))))(x))
    sigma, rho = _ar1_estimates(e)
    jac = _jacobians(x, y, rho0, scale0)
    out = {"adequate": [], "failed": [], "reasons": [], "values": x, "status": fit.status}
    out.update(white=[], rho=rho, gain=[])
    starts_mask = np.zeros(N, bool)
    starts_mask[0] = True
    for b in range(bsz):
        w = np.asarray(ar1_whiten(e[b], sigma[b], rho[b], np.ones(N, bool), starts_mask))
        # the data rows of :func:`rows` at the fit (Prais–Winsten with the ρ it held)
        pw = np.concatenate(
            [[math.sqrt(1 - rho0[b] ** 2) * e[b, 0]], e[b, 1:] - rho0[b] * e[b, :-1]]
        )
        r_b = pw / scale0[b]
        a = unit_offset_rows(rho0[b], starts_mask, scale0[b])[:, None]
        delta, c, gain, _ = offset_step(jac[b], r_b, a, [OFFSET_SD])
        off = _Offset(gain, float(stats.chi2.sf(max(2 * gain, 0.0), 1)))
        verdict = adequacy_verdict([SensorResiduals("uw_ir", w, "ar1", float(rho[b]), N)], DT, off)
        out["white"].append(w)
        out["gain"].append(gain)
        out["adequate"].append(verdict.adequate)
        out["failed"].append(sorted({t.test for t in verdict.failed}))
        out["reasons"].append(_reasons(fit, b, x[b], jac[b], x[b] + delta, verdict.adequate))
    out["adequate"] = np.array(out["adequate"])
    return out


class _Offset:
    """What :func:`adequacy_verdict` reads of an :class:`~invphys.fit._adequacy.OffsetVariant`."""

    def __init__(self, gain, p):
        self.delta_log_likelihood, self.p_value, self.offsets = gain, p, {"uw_ir": 0.0}


def _v(x):
    return {**dict(zip(NAMES, x, strict=True)), "convection_scale": 1.0}


def _reasons(fit, b, xb, jac_b, offset_x, adequate):
    """Each parameter's ``determined: false`` codes, as ``apply_determined`` finds them."""
    values = dict(zip(NAMES, xb, strict=True))
    ident = analyse(jac_b, NAMES, values, None, (), (), rcond=1e-10)
    out = {}
    for j, k in enumerate(NAMES):
        se = float(fit.stderr[k][b])
        ci = laplace_interval(PARAMS[k], float(xb[j]), se)
        entry = {
            "ci90": list(ci) if ci else None,
            "at_bound": bool(fit.at_bound[k][b]),
            "value": float(xb[j]),
            "stderr_reason": "singular direction" if fit.stderr_singular[k][b] else None,
        }
        found = reasons_for(
            k,
            entry,
            PARAMS[k],
            best=float(xb[j]),
            stderr=se,
            flagged=k in ident.flagged,
            offset_value=float(offset_x[j]),
            adequate=adequate,
        )
        out[k] = [c for c, _ in found]
    return out


def identifiable_by_design():
    """The parameters this design identifies: from the expected Fisher information at the
    truth with the true noise (no replicate enters), those on no weak direction whose
    expected 90 % interval is narrower than half their prior's central range and whose
    truth lies more than one expected standard error inside its bounds."""
    from invphys.report._determined import prior_central90

    x = np.array([TRUTH[k] for k in NAMES])
    y = np.asarray(longwave_up(NODE, _v(x)))[None]
    scale = SIGMA * math.sqrt(1 - RHO * RHO)
    jac = _jacobians(x[None], y, np.array([RHO]), np.array([scale]))[0]
    cov = np.linalg.inv(jac.T @ jac)
    ident = analyse(jac, NAMES, dict(zip(NAMES, x, strict=True)), None, (), (), rcond=1e-10)
    out = []
    for j, k in enumerate(NAMES):
        se = math.sqrt(cov[j, j])
        prior = prior_central90(PARAMS[k])
        p = PARAMS[k]
        wide = prior is not None and 2 * 1.645 * se > 0.5 * (prior[1] - prior[0])
        near = min(x[j] - p.lower, p.upper - x[j]) < se
        if k not in ident.flagged and not wide and not near:
            out.append(k)
    return out


def slab_longwave_up(model_kw, material=None):
    """The noise-free LW↑ of :data:`SLAB` (``material`` replacing its k, ρ, c_p). [W m-2]"""
    model = ThermalModel(conduction="slab", newton_iterations=4, **model_kw)
    return np.asarray(longwave_up(model, {**SLAB, **(material or {}), "convection_scale": 1.0}))


def _cases():
    rng = np.random.default_rng(20261222)
    clean = np.asarray(longwave_up(NODE, _v(np.array([TRUTH[k] for k in NAMES]))))
    noise = ar1_noise(rng, (3 * REPLICATES, N))
    out = {"correct": clean[None] + noise[:REPLICATES]}
    for case, start in SLAB_STARTS.items():  # both slabs see the same noise (paired)
        out[case] = slab_longwave_up({"spin_up": start})[None] + noise[REPLICATES : 2 * REPLICATES]
    out["offset"] = clean[None] + 3.0 + noise[2 * REPLICATES :]
    return out


@pytest.fixture(scope="module")
def fitted():
    return {case: fit_replicates(y) for case, y in _cases().items()}


def rates(fitted, identifiable):
    out = {}
    for case, f in fitted.items():
        ok = np.asarray(f["status"]) <= 1
        out[case] = {
            "replicates": int(ok.sum()),
            "not_adequate": float(np.mean(~f["adequate"][ok])),
            "determined": {
                k: float(np.mean([not r[k] for r, g in zip(f["reasons"], ok) if g])) for k in NAMES
            },
        }
    out["identifiable"] = identifiable
    return out


@pytest.mark.slow
def test_false_alarm_rate_of_a_correct_model(fitted):
    f = fitted["correct"]
    assert len(f["adequate"]) >= 200
    assert np.mean(~f["adequate"]) <= 0.10


@pytest.mark.slow
def test_identifiable_parameters_are_determined(fitted):
    identifiable = identifiable_by_design()
    assert identifiable, "the design identifies nothing: the power test would be empty"
    reasons = fitted["correct"]["reasons"]
    for k in identifiable:
        assert np.mean([not r[k] for r in reasons]) >= 0.90, k


@pytest.mark.slow
@pytest.mark.parametrize(
    "case",
    [
        "slab",
        pytest.param(
            "slab_isothermal",
            marks=pytest.mark.xfail(
                strict=True,
                reason="not met for a slab started isothermal: 72.5 % of the 200 replicates "
                "are detected (slow misfit 65.5 %, Ljung-Box 19.5 %); the interior node's "
                "misfit to it looks like AR(1) noise with a 53-77 min correlation time "
                "(5-95 %), which only the 1-h slow-misfit limit separates from sensor noise "
                "(docs/validation.md)",
            ),
        ),
        "offset",
    ],
)
def test_a_wrong_model_is_detected(fitted, case):
    f = fitted[case]
    assert np.mean(~f["adequate"]) >= 0.90


if __name__ == "__main__":
    import json
    import sys
    import time
    from collections import Counter

    args = [a for a in sys.argv[1:] if a != "--slabs"]
    if args:
        REPLICATES = int(args[0])
    t0 = time.perf_counter()
    cases = _cases()
    if "--slabs" in sys.argv:
        noise = cases["slab"] - slab_longwave_up({"spin_up": "cyclic"})[None]
        for case, (kw, mat) in OTHER_SLABS.items():
            cases[case] = slab_longwave_up(kw, mat)[None] + noise
    fits = {case: fit_replicates(y) for case, y in cases.items()}
    print(json.dumps(rates(fits, identifiable_by_design()), indent=1))
    for case, f in fits.items():
        print(case, Counter(t for fl in f["failed"] for t in fl))
        print(case, Counter(c for r in f["reasons"] for cs in r.values() for c in cs))
        print(case, "status", Counter(np.asarray(f["status"]).tolist()))
    print(f"{time.perf_counter() - t0:.0f} s")
