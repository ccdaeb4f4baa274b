"""From a run to the problem the fit solves: drivers per plane, the scene, the observations.

:func:`build_problem` is a short sequence of named steps: the longest segment, the sun, the
radiation on each plane (:mod:`invphys.scene._drivers`), the thermal model, the scene with
one sensor model per sensor, and :class:`invphys.fit.Problem` with each sensor's noise model.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import jax
import jax.numpy as jnp
import numpy as np

from .. import scene as sc
from ..config._parameters import RGB_PARAMS
from ..fit._params import Param
from ..fit._problem import Observation as FitObservation
from ..fit._problem import Problem
from ..fit._statespace import StateSpaceProblem
from ..internal._errors import RunFileError
from ..models import solar
from ..models.reflectance import sun_direction, surface_normal
from ..models.thermal import Drivers, ThermalModel
from ..scene._drivers import (
    horizontal_shortwave,
    plane_irradiance,
    sky_longwave,
)

if TYPE_CHECKING:
    from ._run import Run

__all__ = ["build_problem", "build_state_space_problem", "thermal_model"]


def build_problem(run: Run) -> Problem:
    """The problem of a run: thermal model + observation models + noise models.

    The forward model runs over the **longest segment** of ``run.segments`` (a restart after a
    long gap would need its own initial state; the other segments are left out). On it:

    * shortwave on the plane: logged global horizontal (``measured``) or Model 1 / Model 2;
      a tilted surface gets :func:`invphys.models.solar.irradiance_tilted` (isotropic sky,
      ground albedo 0.2) from logged direct-normal and diffuse or the model's split;
    * long-wave down: logged or a sky model (Idso–Jackson, Brutsaert, Swinbank);
    * :class:`invphys.models.thermal.ThermalModel` with the run's options gives T_s;
    * each sensor: ``surface_temperature`` → T_s (a camera's converted temperature with
      ``assumed_emissivity``/``reflected_temperature`` → the reading that camera would show,
      :func:`~invphys.models.radiation.reinterpret_camera_temperature`, default band),
      ``longwave_up`` → ε σ T_s⁴ + (1 − ε) L↓, ``reflected_shortwave`` → albedo × shortwave,
      ``band_radiance`` → :func:`~invphys.models.radiation.camera_band_radiance` with the sky's
      brightness temperature as the reflected temperature; then ``gain × · + offset``;
    * :class:`invphys.fit.Problem` with each sensor's noise model (``sigma_<sensor>``,
      ``rho_<sensor>``).

    Parameter names: bare for one surface, ``surface.parameter`` for several.
    """
    a, b = run.longest_segment
    scene, params, observations, (zen, az, sw) = _scene_on(run, slice(a, b))
    params, noise_priors = _with_sensor_params(run, params)
    if run.rgb_sensors:
        scene, params, observations = _add_rgb(
            run, scene, params, observations, (a, b), zen, az, sw
        )
    return Problem(
        scene.predict, params, observations, noise_priors=noise_priors or None, scene=scene
    )


def _with_sensor_params(run: Run, params: dict) -> tuple[dict, dict]:
    """The surface parameters with each sensor's calibration parameters (``<sensor>.offset``:
    fitted with the physics), and the sensors' noise parameters (``sigma_<sensor>``,
    ``rho_<sensor>``: the noise model's)."""
    sensor_params = {k: p for sen in run.sensors for k, p in sen.params.items()}
    params = {**params, **{k: p for k, p in sensor_params.items() if "." in k}}
    return params, {k: p for k, p in sensor_params.items() if "." not in k}


def _scene_on(run: Run, sel):
    """The scene, the surface parameters, the observations on the steps ``sel`` (a slice
    or an index array) and the sun's ``(zenith, azimuth, horizontal shortwave)`` there."""
    drv = {k: v[sel] for k, v in run.bridged_drivers().items()}
    pos = solar.solar_position(
        run.time[sel], run.site.latitude, run.site.longitude, run.model.solar_position
    )
    zen = np.asarray(pos["zenith"], dtype=float)
    az = np.asarray(pos["azimuth"], dtype=float)
    sw = horizontal_shortwave(
        run.model.incoming_radiation, zen, pos["day_angle"], drv, times=run.time[sel]
    )
    lw = sky_longwave(run.model.sky_longwave, drv)
    planes = {s.name: plane_irradiance(zen, az, s.tilt, s.azimuth, sw, lw) for s in run.surfaces}
    cos_zen = {s.name: np.cos(zen) if s.albedo_model == "zenith" else None for s in run.surfaces}
    scene = _scene(run, {n: _drivers(run, p, drv, cos_zen[n]) for n, p in planes.items()})
    return scene, run.params_by_name(), _observations(run, sel), (zen, az, sw)


def thermal_model(run: Run, albedo_model: str = "constant") -> ThermalModel:
    """The :class:`~invphys.models.thermal.ThermalModel` of the run's ``[model]`` choices
    (and a surface's ``albedo_model``)."""
    m = run.model
    return ThermalModel(
        albedo_model=albedo_model,
        conduction=m.conduction,
        convection=m.convection,
        latent_heat=m.latent_heat,
        surface_heat_capacity=m.surface_heat_capacity,
        shading=m.shading == "logged",
        characteristic_length=m.characteristic_length,
        measurement_height=m.measurement_height,
        slab_bottom=m.slab_bottom or "adiabatic",
        slab_thickness=m.slab_thickness,
        slab_n_cells=m.slab_n_cells,
        spin_up=m.spin_up,
        # The model's default Newton solve (three iterations from the previous step's
        # T_s, more only where a step is still above 1e-5 K: within 5e-11 K of the root
        # on 90 s to 10 min steps, BENCHMARKS.md); fitting re-runs the model thousands of
        # times, so this is the hot path. The workflow checks the energy residual of the
        # final simulation and warns above 1e-6 W m-2.
    )


def _a(x) -> jax.Array:
    """A required driver as a float JAX array."""
    return jnp.asarray(x, dtype=float)


def _f(x) -> jax.Array | None:
    """An optional driver as a float JAX array, or ``None``."""
    return None if x is None else jnp.asarray(x, dtype=float)


def _drivers(run: Run, plane, drv, cos_zenith=None) -> Drivers:
    """The thermal model's drivers on one plane (JAX arrays)."""
    m = run.model
    shaded = m.shading == "logged"
    return Drivers(
        shortwave=_a(plane.shortwave),
        longwave_down=_a(plane.longwave),
        air_temperature=_a(drv["air_temperature"]),
        wind_speed=_a(drv["wind_speed"]),
        relative_humidity=_f(drv.get("relative_humidity")),
        pressure=_f(drv.get("pressure")),
        shortwave_direct=_f(plane.direct) if shaded else None,
        shaded_fraction=_f(drv.get("shaded_fraction")) if shaded else None,
        interior_air_temperature=_f(drv.get("interior_air_temperature"))
        if m.far_side == "logged"
        else None,
        cos_zenith=_f(cos_zenith),
    )


def _scene(run: Run, drivers: dict[str, Drivers]) -> sc.Scene:
    """One scene surface per surface, one sensor model per log sensor."""
    dt = run.model.time_step_seconds
    albedo = {s.name: s.albedo_model for s in run.surfaces}
    surfaces = tuple(
        sc.Surface(s.name, thermal_model(run, s.albedo_model), drivers[s.name], dt)
        for s in run.surfaces
    )
    models = {s.name: s.model for s in surfaces}
    sensors = tuple(
        _sensor_model(sen, albedo[sen.surface], models[sen.surface]) for sen in run.sensors
    )
    return sc.Scene(surfaces, sensors)


def _sensor_model(sen, albedo_model: str = "constant", model=None):
    """The scene's observation model of one log sensor."""
    c = sen.calibration
    common = dict(name=sen.name, surface=sen.surface, gain=c.gain, offset=c.offset)
    if sen.kind == "surface_temperature" and c.assumed_emissivity is None:
        return sc.SurfaceTemperatureSensor(**common)
    if sen.kind == "surface_temperature":
        return sc.CameraTemperatureSensor(
            **common,
            assumed_emissivity=c.assumed_emissivity,
            assumed_reflected_temperature=c.reflected_temperature,
        )
    if sen.kind == "longwave_up":
        return sc.LongwaveUpSensor(**common)
    if sen.kind == "reflected_shortwave":
        return sc.ReflectedShortwaveSensor(**common, albedo_model=albedo_model)
    if sen.kind in sc.FLUX_KINDS and sen.depth > 0:
        column = model.conduction_component if model is not None else None
        return sc.SurfaceFluxSensor(**common, flux=sen.kind, depth=sen.depth, conduction=column)
    if sen.kind in sc.FLUX_KINDS:
        return sc.SurfaceFluxSensor(**common, flux=sen.kind)
    kw: dict[str, Any] = {} if sen.band is None else {"band": tuple(sen.band)}
    return sc.BandRadianceSensor(**common, **kw)


def _observations(run: Run, sel) -> list[FitObservation]:
    """The log sensors' series on the steps ``sel``, with their noise models."""
    out = []
    for sen in run.sensors:
        o = run.observations[sen.name]
        out.append(
            FitObservation(
                sen.name,
                np.asarray(o.values[sel]),
                np.asarray(o.mask[sel]),
                unit=o.unit,
                noise=sen.noise,
                sigma=sen.sigma,
            )
        )
    return out


def _add_rgb(run: Run, scene, params, observations, seg, zen, az, sw):
    """Add the run's rgb sensors to the scene (a :class:`~invphys.scene.LinkedScene`), their
    surfaces' visible parameters to ``params`` (``albedo`` then comes from the spectral link)
    and their channel observations; returns ``(scene, params, observations)``."""
    a, b = seg
    dni, dhi = sw.direct_normal, sw.diffuse
    if dni is None or dhi is None:
        raise RunFileError(
            "an rgb sensor needs the direct-normal and diffuse irradiance",
            key="[logs] columns",
            expected="shortwave_direct_normal and shortwave_diffuse logged, or "
            '[model] incoming_radiation = "model1" / "model2"',
            found="not available",
        )
    single = len(run.surfaces) == 1
    by_name = {s.name: s for s in run.surfaces}
    to_sun = sun_direction(jnp.asarray(zen), jnp.asarray(az))
    sensors = list(scene.sensors)
    params = dict(params)
    for rs in run.rgb_sensors:
        srf = by_name[rs.surface]
        pre = "" if single else f"{srf.name}."
        params.pop(f"{pre}albedo", None)
        for k, (v0, lo, hi) in RGB_PARAMS.items():
            params.setdefault(f"{pre}{k}", Param(v0, lower=lo, upper=hi, unit=""))
        sky = np.asarray(dhi, dtype=float) * (1.0 + math.cos(srf.tilt)) / 2.0
        for ch, obs in enumerate(rs.channel_names):
            sensors.append(
                sc.RGBChannelSensor(
                    obs,
                    rs.surface,
                    normal=surface_normal(srf.tilt, srf.azimuth),
                    to_viewer=sun_direction(rs.view_zenith, rs.view_azimuth),
                    to_sun=to_sun,
                    direct_normal_irradiance=jnp.asarray(np.clip(dni, 0.0, None), dtype=float),
                    sky_irradiance=jnp.asarray(np.clip(sky, 0.0, None), dtype=float),
                    illuminant_colour=rs.illuminant_colour,
                    sky_colour=rs.sky_colour,
                    variant=rs.variant,
                    channel=ch,
                )
            )
            o = run.observations[obs]
            observations.append(
                FitObservation(
                    obs,
                    np.asarray(o.values[a:b]),
                    np.asarray(o.mask[a:b]),
                    unit="1",
                    noise=rs.noise,
                )
            )
    return sc.LinkedScene(scene.surfaces, tuple(sensors)), params, observations


def build_state_space_problem(run: Run) -> StateSpaceProblem:
    """The grey-box state-space problem of a run with ``[model] process_noise = true``.

    Every segment of ``run.segments`` is used, one after another: each starts from the
    previous one's filtered state, its covariance grown over the gap as a random walk of
    each state's intensity (``gaps``). The scene is built on the concatenated steps
    (:func:`build_problem`'s pieces); the state-space form is
    :func:`invphys.scene.state_space`; each sensor's noise must be white.

    Raises
    ------
    RunFileError
        A sensor with AR(1) noise (the two cannot be told apart on one series), or an rgb
        sensor (not supported in this mode).
    """
    ar1 = [sen.name for sen in run.sensors if sen.noise != "white"]
    if ar1 or run.rgb_sensors:
        raise RunFileError(
            "process noise needs white measurement noise"
            if ar1
            else "process noise does not support rgb sensors",
            key="[sensors.noise] model" if ar1 else "[[sensors]] kind",
            expected='model = "white" (AR(1) errors and process noise cannot be told apart '
            "on one series)"
            if ar1
            else "thermal sensors only",
            found=f"AR(1) on {', '.join(ar1)}" if ar1 else "an rgb sensor",
        )
    idx = np.concatenate([np.arange(a, b) for a, b in run.segments])
    gaps = np.zeros(idx.size)
    starts = np.cumsum([b - a for a, b in run.segments])[:-1]
    gaps[starts] = (idx[starts] - idx[starts - 1] - 1) * run.model.time_step_seconds
    scene, params, observations, _ = _scene_on(run, idx)
    params, noise_priors = _with_sensor_params(run, params)
    return StateSpaceProblem(
        lambda values: sc.state_space(scene, values),
        params,
        observations,
        run.model.time_step_seconds,
        gaps=gaps,
        initial_state_sd=run.model.initial_state_sd,
        method=run.model.state_filter,
        noise_priors=noise_priors or None,
        scales=_sigma_scales(observations),
    )


def _sigma_scales(observations: list[FitObservation]) -> dict[str, float]:
    """Per sensor a data-based σ scale: the sd of the first differences over √2."""
    out = {}
    for o in observations:
        v = np.where(np.asarray(o.mask, dtype=bool), o.values, np.nan)
        d = np.diff(v)
        sd = float(np.nanstd(d) / np.sqrt(2.0)) if np.isfinite(d).sum() > 2 else 1.0
        out[o.name] = sd if sd > 0 else 1.0
    return out
