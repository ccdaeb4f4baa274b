"""The soil-column rows of docs/validation.md ("A layered soil column ..."), reproduced.

Fits ``uw_ir`` on the demo day with the demo's structure and with
``soil_column.toml`` (with and without ``albedo_model = "zenith"``), white and AR(1) errors,
and prints AIC, ΔAIC, the AR(1) ρ and the best-fit values. Least squares only (MAP with the
emissivity prior), scored by the exact likelihood at the best fit as the demo's variants
table. Takes 10–40 minutes on a 2-core CPU.

    python examples/surfrad-alamosa/soil_variants.py
"""

import dataclasses
import sys
import tempfile
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

from invphys.build import build_problem, load_run  # noqa: E402
from invphys.demo import _demo_path, _ls_summary  # noqa: E402
from invphys.fit._problem import fit_problem  # noqa: E402

HERE = Path(__file__).resolve().parent

#: The pyrgeometer's offset freed with a prior of the instrument's accuracy (3 W m-2).
OFFSET = """
[sensors.calibration]
offset = "fit"
offset_sd = 3.0
"""


def monin_obukhov(text):
    """soil_column.toml with Monin-Obukhov convection (SURFRAD: wind and T_a at 10 m)."""
    text = text.replace('convection = "flat_plate"', 'convection = "monin_obukhov"')
    text = text.replace('convection_scale = "fit"', "measurement_height = 10.0")
    old = text[text.index("[surfaces.parameters.convection_scale]") :]
    old = old[: old.index("[[sensors]]")]
    new = "[surfaces.parameters.roughness_length]\nvalue = 0.01\nlower = 1e-4\nupper = 0.5\n\n"
    return text.replace(old, new)


def fit(run, noise):
    prob = build_problem(run)
    if noise == "white":
        obs = [dataclasses.replace(o, noise="white") for o in prob.observations]
        prob = type(prob)(prob.predict, prob.physical_params, obs, scene=prob.scene)
    pf = fit_problem(prob, rounds=0 if noise == "white" else 1, use_priors=True)
    s = _ls_summary(prob, pf, noise)
    s["rho"] = {k: round(float(v), 3) for k, v in pf.values.items() if k.startswith("rho_")}
    s["values"] = {k: round(float(v), 4) for k, v in pf.result.values.items()}
    return s


def main():
    text = (HERE / "soil_column.toml").read_text()
    with tempfile.TemporaryDirectory() as tmp:
        constant = Path(tmp) / "soil_constant_albedo.toml"
        constant.write_text(text.replace('albedo_model = "zenith"', 'albedo_model = "constant"'))
        offset = Path(tmp) / "soil_offset.toml"
        offset.write_text(text + OFFSET)
        mo = Path(tmp) / "soil_offset_mo.toml"
        mo.write_text(monin_obukhov(text) + OFFSET)
        runs = {
            "demo (interior node)": load_run(_demo_path()),
            "soil column, cyclic": load_run(constant),
            "soil column, cyclic, zenith albedo": load_run(HERE / "soil_column.toml"),
            "  + pyrgeometer offset (sd 3 W m-2)": load_run(offset),
            "  + offset + Monin-Obukhov": load_run(mo),
        }
        only = sys.argv[1:]
        if only:
            runs = {k: v for i, (k, v) in enumerate(runs.items()) if str(i) in only or i == 0}
        base = {}
        for name, run in runs.items():
            for noise in ("white", "ar1"):
                s = fit(run, noise)
                base.setdefault(noise, s["aic"])
                print(
                    f"{name:36s} {noise:5s} AIC {s['aic']:7.1f} (Δ {s['aic'] - base[noise]:+6.1f}) "
                    f"rho {s['rho']} {s['values']}",
                    flush=True,
                )


if __name__ == "__main__":
    main()
