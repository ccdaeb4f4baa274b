"""Sensor classes of invphys.scene follow equinox's abstract-or-final rule.

Every sensor class is either abstract (named ``Abstract*``, not instantiable) or final (no
subclasses); the interface (``name``, ``surface``, ``gain``, ``offset``, ``unit``,
``predict``) is declared on :class:`~invphys.scene.AbstractSensor`, so code that holds any
sensor reads those without getattr/hasattr.
"""

import dataclasses
import inspect

import jax.numpy as jnp
import numpy as np
import pytest

import invphys.scene as sc
from invphys.scene import _scene


def _all_subclasses(cls):
    for sub in cls.__subclasses__():
        yield sub
        yield from _all_subclasses(sub)


def _sensor_classes():
    """Every sensor class invphys.scene defines: the exported ones and any private one."""
    exported = {
        obj
        for _, obj in inspect.getmembers(sc, inspect.isclass)
        if issubclass(obj, sc.AbstractSensor)
    }
    defined = {c for c in _all_subclasses(sc.AbstractSensor) if c.__module__ == _scene.__name__}
    return exported | defined | {sc.AbstractSensor}


def _is_abstract(cls):
    return inspect.isabstract(cls) or bool(getattr(cls, "__abstractvars__", None))


def test_every_sensor_class_is_abstract_or_final():
    classes = _sensor_classes()
    assert len(classes) >= 10  # the eight final sensors and their abstract bases
    for cls in classes:
        subs = [c for c in cls.__subclasses__() if c.__module__.startswith("invphys")]
        if _is_abstract(cls):
            assert cls.__name__.startswith("Abstract"), cls
            with pytest.raises(TypeError):
                cls(name="x", surface="y")
        else:
            assert not cls.__name__.startswith("Abstract"), cls
            assert subs == [], f"{cls.__name__} is concrete and subclassed by {subs}"


def test_every_exported_sensor_is_exported_once_and_public():
    assert len(sc.__all__) == len(set(sc.__all__))
    assert set(_scene.__all__) <= set(sc.__all__)
    for cls in _sensor_classes():
        assert cls.__name__ in sc.__all__, cls


@pytest.mark.parametrize(
    "cls, unit",
    [
        (sc.LongwaveUpSensor, "W m-2"),
        (sc.SurfaceTemperatureSensor, "K"),
        (sc.BandRadianceSensor, "W m-2 sr-1"),
        (sc.CameraTemperatureSensor, "K"),
        (sc.ReflectedShortwaveSensor, "W m-2"),
        (sc.RGBCameraSensor, "camera"),
        (sc.RGBChannelSensor, "camera"),
    ],
)
def test_final_sensors_declare_the_interface(cls, unit):
    s = cls("cam", "ground")
    assert isinstance(s, sc.AbstractSensor)
    assert (s.name, s.surface, s.gain, s.offset, s.unit) == ("cam", "ground", 1.0, 0.0, unit)
    # positional order of the constructor: the base's fields first
    assert [f.name for f in dataclasses.fields(cls)][:4] == ["name", "surface", "gain", "offset"]
    assert "predict" not in getattr(cls, "__abstractmethods__", ())


def test_camera_sensors_share_the_band_radiance():
    from invphys.models.thermal import Drivers, ThermalResult

    n = 3
    Ts = jnp.array([280.0, 290.0, 300.0])
    zeros = jnp.zeros(n)
    result = ThermalResult(Ts, *(zeros,) * 10)
    drivers = Drivers(zeros, jnp.full(n, 300.0), jnp.full(n, 285.0), zeros)
    values = {"emissivity": 1.0}
    radiance = sc.BandRadianceSensor("r", "g").predict(result, values, drivers)
    temperature = sc.CameraTemperatureSensor("t", "g").predict(result, values, drivers)
    assert isinstance(sc.BandRadianceSensor("r", "g"), sc.AbstractBandRadianceSensor)
    assert isinstance(sc.CameraTemperatureSensor("t", "g"), sc.AbstractBandRadianceSensor)
    assert radiance.shape == (n,)
    # a black body seen by a camera that assumes ε = 1 reads its own temperature
    np.testing.assert_allclose(temperature, Ts, rtol=1e-9)
