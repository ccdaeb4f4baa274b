"""The thermal-only and fused albedos of docs/validation.md ("Thermal-only and fused albedos ...").

Fits, on the demo day (SURFRAD Alamosa 2016-01-01, 10-min steps) and on the Payerne day
(BSRN, 2016-06-23, 15-min steps), each structure thermal-only (the upward pyrgeometer alone)
and fused (with the reflected-shortwave pyranometer), white and AR(1) errors, and prints
AIC, ΔAIC against the day's baseline structure with the same sensors, the AR(1) ρ, the
albedo, the emissivity and the pyrgeometer offset. Least squares (MAP with the priors),
scored by the exact likelihood at the best fit as the demo's variants table. The albedo
of the zenith form is its value at a 60° zenith (physics.md §3.5).

    python examples/payerne-bsrn/soil_albedos.py [demo|payerne] [row numbers ...]

Takes one to two hours on a 2-core CPU (about 4 minutes a soil-column fit).
"""

import sys
import tempfile
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "surfrad-alamosa"))

from soil_variants import fit  # noqa: E402

from invphys.build import load_run  # noqa: E402
from invphys.demo import _demo_path  # noqa: E402

#: The pyrgeometer's offset freed with a prior of the instrument's accuracy (3 W m-2).
OFFSET_INLINE = 'calibration = { offset = "fit", offset_sd = 3.0 }'
AR1 = 'noise = { model = "ar1", sigma = "fit", rho = "fit" }'
#: The demo day's reflected-shortwave pyranometer, as a second sensor.
UW_SOLAR = f"""
[[sensors]]
name = "uw_solar"
kind = "reflected_shortwave"
log = "surfrad"
column = "uw_solar"
surface = "ground"
{AR1}
"""


def _sub(text, old, new):
    if old not in text:
        raise SystemExit(f"{old!r} is not in the run file")
    return text.replace(old, new)


def demo_rows():
    """The demo day: the demo's structure and the soil column + zenith + offset."""
    base = _demo_path().read_text()
    soil = (HERE.parent / "surfrad-alamosa" / "soil_column.toml").read_text()
    soil_offset = _sub(soil, 'column = "uw_ir"', 'column = "uw_ir"\n' + OFFSET_INLINE)
    fused = {"demo structure": base, "soil column, cyclic, zenith + offset": soil_offset}
    rows = {}
    for name, text in fused.items():
        rows[f"{name}, thermal only"] = text
    for name, text in fused.items():
        text = _sub(text, "[fit]", UW_SOLAR + "\n[fit]")
        rows[f"{name}, fused"] = text
    return rows


def payerne_soil(text):
    """Payerne's run.toml with the soil column, cyclic spin-up and the zenith albedo."""
    text = _sub(
        text, 'conduction = "semi_infinite"', 'conduction = "soil_column"\nspin_up = "cyclic"'
    )
    text = _sub(text, 'material = "grass"', 'material = "grass"\nalbedo_model = "zenith"')
    old = "[surfaces.parameters.interior_temperature_initial]\nlower = 270.0\nupper = 310.0\n"
    new = (
        "[surfaces.parameters.thermal_inertia_top]\nlower = 50.0\nupper = 5000.0\n\n"
        "[surfaces.parameters.deep_temperature]\nlower = 270.0\nupper = 310.0\n"
    )
    return _sub(text, old, new)


def payerne_rows():
    """The Payerne day at 15-min steps: the example's structure, the soil column, + offset."""
    text = (HERE / "run.toml").read_text()
    text = _sub(text, 'time_step = "5min"', 'time_step = "15min"')
    swu = text[text.index('[[sensors]]\nname = "swu"') : text.index("[fit]")]
    text = _sub(text, swu, swu.rstrip() + "\n" + AR1 + "\n\n")
    soil = payerne_soil(text)
    offset = _sub(soil, 'column = "lwu"', 'column = "lwu"\n' + OFFSET_INLINE)
    structures = {
        "example (semi-infinite node)": text,
        "soil column, cyclic, zenith": soil,
        "soil column, cyclic, zenith + offset": offset,
    }
    rows = {}
    for name, t in structures.items():
        rows[f"{name}, thermal only"] = t.replace(swu.rstrip() + "\n" + AR1 + "\n\n", "")
    for name, t in structures.items():
        rows[f"{name}, fused"] = t
    return rows


def main():
    day = sys.argv[1] if len(sys.argv) > 1 else "demo"
    rows = demo_rows() if day == "demo" else payerne_rows()
    rows = {
        k: v.replace("[mcmc]\nenabled = true", "[mcmc]\nenabled = false") for k, v in rows.items()
    }
    only = sys.argv[2:]
    with tempfile.TemporaryDirectory() as tmp:
        for i, (name, text) in enumerate(rows.items()):
            if only and str(i) not in only:
                continue
            path = Path(tmp) / f"row{i}.toml"
            path.write_text(text)
            run = load_run(path)
            for noise in ("white", "ar1"):
                t0 = time.perf_counter()
                s = fit(run, noise)
                v = s["values"]
                print(
                    f"{day} [{i}] {name:48s} {noise:5s} AIC {s['aic']:7.1f} k {s['k']} "
                    f"rho {s['rho']} albedo {v['albedo']:.3f} emissivity {v['emissivity']:.3f} "
                    f"offset {v.get('uw_ir.offset', v.get('lwu.offset', float('nan'))):.2f} "
                    f"converged {s['converged']} {time.perf_counter() - t0:.0f} s {v}",
                    flush=True,
                )


if __name__ == "__main__":
    main()
