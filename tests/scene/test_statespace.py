"""The state-space form of a scene, against the deterministic simulation it must reduce to.

With no process noise and an exactly known initial state the filter's covariance stays zero,
so its one-step predictions are the plain simulation (:meth:`Scene.predict`, a separate code
path: one ``lax.scan`` over the whole series) and its likelihood is the white-noise density
of the simulation's residuals, computed here with scipy.
"""

from __future__ import annotations

import dataclasses
import re

import jax
import numpy as np
import pytest
from scipy.stats import norm

from invphys import scene as sc
from invphys.build import build_problem, build_state_space_problem, load_run
from invphys.demo import _demo_path
from invphys.fit._problem import Observation
from invphys.fit._statespace import StateSpaceProblem
from invphys.internal._errors import RunFileError
from invphys.models.thermal import ThermalModel

jax.config.update("jax_enable_x64", True)

SIGMA = 2.5


@pytest.fixture(scope="module")
def demo():
    run = load_run(_demo_path())
    prob = build_problem(run)
    values = {k: p.value for k, p in prob.physical_params.items()}
    return run, prob, values


def _with_model(scene: sc.Scene, **kw) -> sc.Scene:
    s = scene.surfaces[0]
    model = ThermalModel(**{**_fields(s.model), **kw})
    return sc.Scene((dataclasses.replace(s, model=model),), scene.sensors)


def _fields(model: ThermalModel) -> dict:
    return {
        f.name: getattr(model, f.name)
        for f in dataclasses.fields(model)
        if f.init and not f.name.startswith("_")
    }


def _check_reduces_to_simulation(scene, values, obs):
    pred = np.asarray(scene.predict(values)[obs.name])
    prob = StateSpaceProblem(
        lambda v: sc.state_space(scene, v),
        {},
        [dataclasses.replace(obs, noise="white")],
        600.0,
    )
    v = {**values, f"sigma_{obs.name}": SIGMA}
    res = jax.jit(prob.filter)(v)
    np.testing.assert_allclose(np.asarray(res.predicted_observation[:, 0]), pred, rtol=1e-11)
    m = np.asarray(obs.mask)
    exact = norm.logpdf(obs.values[m], pred[m], SIGMA).sum()
    assert float(res.log_likelihood) == pytest.approx(exact, rel=1e-10)


def test_interior_node_without_noise_is_the_simulation(demo):
    run, prob, values = demo
    values = {**values, "process_noise_interior": 0.0}
    _check_reduces_to_simulation(prob.scene, values, prob.observations[0])


def test_slab_with_surface_capacity_without_noise_is_the_simulation(demo):
    run, prob, values = demo
    scene = _with_model(
        prob.scene,
        conduction="slab",
        slab_n_cells=5,
        slab_thickness=0.2,
        surface_heat_capacity=True,
    )
    values = {
        **values,
        "thermal_conductivity": 0.8,
        "density": 1600.0,
        "specific_heat": 900.0,
        "surface_heat_capacity": 2e4,
        "surface_temperature_initial": 265.0,
    }
    ss = sc.state_space(scene, values)
    assert ss.state_names == ("surface_temperature", *(f"cell_{i}" for i in range(5)))
    assert sc.process_noise_names(scene) == (
        "process_noise_surface",
        "process_noise_top_cell",
        "process_noise_deep_cells",
    )
    _check_reduces_to_simulation(scene, values, prob.observations[0])


def test_process_noise_enters_only_the_states_with_memory(demo):
    run, prob, values = demo
    values = {**values, "process_noise_interior": 0.01}
    ss = sc.state_space(prob.scene, values)
    np.testing.assert_array_equal(np.asarray(ss.intensity), [0.0, 0.01])


def test_a_model_without_state_is_an_error_naming_surface_heat_capacity(demo):
    run, prob, values = demo
    scene = _with_model(prob.scene, conduction="r_value")
    with pytest.raises(ValueError, match="surface_heat_capacity = true"):
        sc.process_noise_names(scene)


def test_ar1_noise_with_process_noise_is_an_error(tmp_path):
    text = (
        _demo_path()
        .read_text()
        .replace('time_step = "10min"', 'time_step = "10min"\nprocess_noise = true')
    )
    text = text.replace("walkers = 16", "walkers = 32")
    path = tmp_path / "run.toml"
    path.write_text(text)
    with pytest.raises(RunFileError, match="white"):
        build_state_space_problem(load_run(path))


def test_invphys_check_applies_the_state_space_checks(tmp_path, capsys):
    """``invphys check`` builds the state-space problem for a process-noise run: the AR(1)
    conflict that ``invphys fit`` refuses is refused there too (exit 2, no traceback), and
    a valid run says which likelihood it would use."""
    from invphys.cli import main

    text = _demo_path().read_text()
    text = text.replace('time_step = "10min"', 'time_step = "10min"\nprocess_noise = true')
    (tmp_path / "ar1.toml").write_text(text.replace("walkers = 16", "walkers = 32"))
    assert main(["check", str(tmp_path / "ar1.toml")]) == 2
    err = capsys.readouterr().err
    assert "white" in err and "Traceback" not in err
    white = re.sub(r"noise = \{[^}]*\}", 'noise = { model = "white" }', text)
    (tmp_path / "white.toml").write_text(white.replace("walkers = 16", "walkers = 32"))
    assert main(["check", str(tmp_path / "white.toml")]) == 0
    out = capsys.readouterr().out
    assert "likelihood: state space, the EKF approximation" in out
    assert "process_noise_interior" in out and "sigma_uw_ir" in out


def test_run_file_r_value_without_state_names_surface_heat_capacity(tmp_path):
    text = _demo_path().read_text()
    text = text.replace('time_step = "10min"', 'time_step = "10min"\nprocess_noise = true')
    text = text.replace('conduction = "interior_node"', 'conduction = "r_value"')
    path = tmp_path / "run.toml"
    path.write_text(text)
    with pytest.raises(RunFileError, match="surface_heat_capacity = true"):
        load_run(path)


def test_observation_white_default_rejected_for_ar1():
    with pytest.raises(ValueError, match="white"):
        StateSpaceProblem(lambda v: None, {}, [Observation("x", np.ones(5))], 60.0)


def test_a_fitted_sensor_offset_is_a_parameter_of_the_state_space_fit(tmp_path):
    """`calibration = { offset = "fit" }` with process noise: `<sensor>.offset` is a physical
    parameter of the state-space problem, and the likelihood obeys the shift identity (an
    offset c on the model equals the data shifted by -c with no offset)."""
    text = _demo_path().read_text()
    text = re.sub(r"^\[model\]\s*$", "[model]\nprocess_noise = true", text, count=1, flags=re.M)
    text = re.sub(r"noise = \{[^}]*\}", 'noise = { model = "white", sigma = "fit" }', text)
    text = text.replace(
        'noise = { model = "white", sigma = "fit" }',
        'noise = { model = "white", sigma = "fit" }\n'
        'calibration = { offset = "fit", offset_sd = 3.0 }',
        1,
    )
    (tmp_path / "run.toml").write_text(text)
    prob = build_state_space_problem(load_run(tmp_path / "run.toml"))
    name = next(k for k in prob.physical_params if k.endswith(".offset"))
    assert name not in prob.noise_params
    sensor = name.split(".")[0]
    v = {k: p.value for k, p in prob.params.items()}
    shifted = [
        dataclasses.replace(o, values=np.where(o.mask, o.values - 3.0, np.nan), mask=None)
        if o.name == sensor
        else o
        for o in prob.observations
    ]
    other = StateSpaceProblem(
        prob.state_space, prob.physical_params, shifted, prob.time_step, gaps=prob.gaps
    )
    with_offset = float(prob.log_likelihood({**v, name: 3.0}))
    data_shifted = float(other.log_likelihood({**v, name: 0.0}))
    assert with_offset == pytest.approx(data_shifted, rel=1e-10)
    assert with_offset != pytest.approx(float(prob.log_likelihood({**v, name: 0.0})), rel=1e-6)
