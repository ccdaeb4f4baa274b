"""The convection options of ThermalModel as components (invphys.models.convection).

Each component (``precompute`` over the series, then ``coefficient`` per step) is checked
against the public coefficient functions of the module, which compute h in one call with no
hoisting: a separate path through the same correlations. The registry of string options is
checked against ``CONVECTION_MODELS``, and the thermal model's reported h against the public
functions at the solved surface temperature.
"""

import inspect

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from invphys.models import convection as cv
from invphys.models import thermal as th
from invphys.models.convection import (
    AbstractConvection,
    FlatPlate,
    ForcedOnly,
    MoninObukhov,
    SimpleConvection,
)
from invphys.models.thermal import CONVECTION_MODELS, Drivers, ThermalModel

EXPECTED = {
    "flat_plate": FlatPlate,
    "simple": SimpleConvection,
    "forced_only": ForcedOnly,
    "monin_obukhov": MoninObukhov,
}
#: The plate correlations, checked here against the public coefficient functions
#: (``monin_obukhov`` against an independent solve in test_monin_obukhov.py).
PLATE_MODELS = ("flat_plate", "simple", "forced_only")


def _grid():
    """T_s, T_a, u, p on a grid with calm air, ΔT = 0, both signs of ΔT and two pressures."""
    Ts, Ta, u, p = np.meshgrid(
        [250.0, 285.0, 290.0, 330.0],
        [260.0, 285.0, 300.0],
        [0.0, 0.05, 2.0, 12.0],
        [77_600.0, 101_325.0],
        indexing="ij",
    )
    return tuple(jnp.asarray(x.ravel()) for x in (Ts, Ta, u, p))


def _component_h(component, Ts, Ta, u, p):
    hoisted = component.precompute(Ta, u, p)
    for v in hoisted.values():
        assert v.shape == Ta.shape  # one value per step
    return component.coefficient(Ts, Ta, u, p, hoisted)


# --- the registry ---------------------------------------------------------------------------


def test_registry_covers_exactly_the_convection_options():
    assert CONVECTION_MODELS == ("flat_plate", "simple", "forced_only", "monin_obukhov")
    assert tuple(th._CONVECTION_SHORTHANDS) == CONVECTION_MODELS
    for name, cls in EXPECTED.items():
        component = ThermalModel(convection=name).convection_component
        assert type(component) is cls
    concrete = {
        obj
        for _, obj in inspect.getmembers(cv, inspect.isclass)
        if issubclass(obj, AbstractConvection) and not inspect.isabstract(obj)
    }
    assert concrete == set(EXPECTED.values())  # every component has its option


def test_components_are_abstract_or_final():
    def walk(cls):
        for sub in cls.__subclasses__():
            yield sub
            yield from walk(sub)

    for cls in walk(AbstractConvection):
        if cls.__module__ != cv.__name__:
            continue  # classes a test elsewhere defines
        if inspect.isabstract(cls):
            assert cls.__name__.lstrip("_").startswith("Abstract")
        else:
            assert not [s for s in cls.__subclasses__() if s.__module__ == cv.__name__]
    with pytest.raises(TypeError):
        AbstractConvection()


def test_shorthand_carries_the_model_fields():
    m = ThermalModel(
        convection="flat_plate",
        characteristic_length=2.5,
        free_convection_length=0.4,
        air="sutherland",
        wind_speed_floor=0.2,
        temperature_difference_floor=0.3,
    )
    assert m.convection_component == FlatPlate(
        characteristic_length=2.5,
        free_convection_length=0.4,
        air="sutherland",
        wind_speed_floor=0.2,
        temperature_difference_floor=0.3,
    )
    m = ThermalModel(convection="forced_only", characteristic_length=2.5, air="sutherland")
    assert m.convection_component == ForcedOnly(characteristic_length=2.5, air="sutherland")
    m = ThermalModel(convection="simple", characteristic_length=2.5, wind_speed_floor=0.2)
    assert m.convection_component == SimpleConvection(
        characteristic_length=2.5, wind_speed_floor=0.2
    )
    hash(m)  # static configuration


def test_bad_options_raise():
    with pytest.raises(ValueError, match="convection must be one of"):
        ThermalModel(convection="mixed")
    with pytest.raises(ValueError, match="air must be one of"):
        FlatPlate(air="humid")
    with pytest.raises(ValueError, match="characteristic_length"):
        SimpleConvection(characteristic_length=0.0)
    with pytest.raises(ValueError, match="free_convection_length"):
        FlatPlate(free_convection_length=-1.0)
    with pytest.raises(ValueError, match="set them on the component"):
        ThermalModel(convection=FlatPlate(), characteristic_length=2.0)


# --- each component against the public functions ------------------------------------------


@pytest.mark.parametrize("air", ["constant", "sutherland"])
@pytest.mark.parametrize("L, L_n", [(1.0, None), (2.5, 0.4)])
def test_flat_plate_matches_public_function(air, L, L_n):
    Ts, Ta, u, p = _grid()
    comp = FlatPlate(
        characteristic_length=L,
        free_convection_length=L_n,
        air=air,
        wind_speed_floor=0.2,
        temperature_difference_floor=0.3,
    )
    ref = cv.heat_transfer_coefficient_flat_plate(
        Ts,
        Ta,
        u,
        L,
        free_convection_length=L_n,
        pressure=p,
        air=air,
        wind_speed_floor=0.2,
        temperature_difference_floor=0.3,
    )
    np.testing.assert_allclose(_component_h(comp, Ts, Ta, u, p), ref, rtol=1e-14, atol=0)


@pytest.mark.parametrize("air", ["constant", "sutherland"])
def test_forced_only_matches_public_function(air):
    Ts, Ta, u, p = _grid()
    comp = ForcedOnly(characteristic_length=2.5, air=air, wind_speed_floor=0.2)
    ref = cv.heat_transfer_coefficient_flat_plate(
        Ts, Ta, u, 2.5, pressure=p, air=air, forced_only=True, wind_speed_floor=0.2
    )
    np.testing.assert_allclose(_component_h(comp, Ts, Ta, u, p), ref, rtol=1e-14, atol=0)


@pytest.mark.parametrize("L", [1.0, 2.5])
def test_simple_matches_public_function(L):
    Ts, Ta, u, p = _grid()
    comp = SimpleConvection(
        characteristic_length=L, wind_speed_floor=0.2, temperature_difference_floor=0.3
    )
    ref = cv.heat_transfer_coefficient_simple(
        Ts, Ta, u, L, wind_speed_floor=0.2, temperature_difference_floor=0.3
    )
    np.testing.assert_allclose(_component_h(comp, Ts, Ta, u, p), ref, rtol=1e-14, atol=0)


@pytest.mark.parametrize(
    "comp, public",
    [
        (FlatPlate(air="sutherland"), {"air": "sutherland"}),
        (FlatPlate(), {}),
        (ForcedOnly(), {"forced_only": True}),
    ],
)
def test_slope_in_surface_temperature_matches_public_function(comp, public):
    # dh/dT_s (what the Newton solve and the implicit derivatives use), at ΔT = 0 too
    Ta, u, p = jnp.asarray(285.0), jnp.asarray(0.5), jnp.asarray(90_000.0)
    hoisted = {k: v[0] for k, v in comp.precompute(Ta[None], u[None], p[None]).items()}
    for Ts in (270.0, 285.0, 300.0):
        mine = jax.grad(lambda t: comp.coefficient(t, Ta, u, p, hoisted))(Ts)
        ref = jax.grad(
            lambda t: cv.heat_transfer_coefficient_flat_plate(t, Ta, u, pressure=p, **public)
        )(Ts)
        assert np.isfinite(float(mine))
        assert float(mine) == pytest.approx(float(ref), rel=1e-12, abs=1e-15)


# --- inside the thermal model -------------------------------------------------------------


def _drivers(n=12):
    t = jnp.linspace(0.0, 1.0, n)
    return Drivers(
        shortwave=600.0 * jnp.sin(jnp.pi * t) ** 2,
        longwave_down=300.0 + 10.0 * t,
        air_temperature=283.0 + 6.0 * t,
        wind_speed=jnp.where(t < 0.3, 0.0, 3.0 * t),
        pressure=jnp.full(n, 85_000.0),
    )


PARAMS = {
    "albedo": 0.2,
    "emissivity": 0.95,
    "thermal_inertia": 1400.0,
    "interior_temperature_initial": 284.0,
    "convection_scale": 1.3,
}


@pytest.mark.parametrize("convection", PLATE_MODELS)
@pytest.mark.parametrize("air", ["constant", "sutherland"])
def test_model_h_is_the_public_h_at_the_solved_temperature(convection, air):
    d = _drivers()
    m = ThermalModel(
        conduction="semi_infinite",
        convection=convection,
        air=air,
        characteristic_length=2.0,
        free_convection_length=0.5,
    )
    r = m.simulate(PARAMS, d, 600.0)
    if convection == "simple":
        ref = cv.heat_transfer_coefficient_simple(
            r.surface_temperature, d.air_temperature, d.wind_speed, 2.0, convection_scale=1.3
        )
    else:
        ref = cv.heat_transfer_coefficient_flat_plate(
            r.surface_temperature,
            d.air_temperature,
            d.wind_speed,
            2.0,
            free_convection_length=0.5,
            pressure=d.pressure,
            air=air,
            forced_only=convection == "forced_only",
            convection_scale=1.3,
        )
    np.testing.assert_allclose(r.heat_transfer_coefficient, ref, rtol=1e-13, atol=0)
    np.testing.assert_allclose(
        r.convection, ref * (r.surface_temperature - d.air_temperature), rtol=1e-12, atol=1e-12
    )


def test_component_object_equals_its_shorthand():
    d = _drivers()
    by_name = ThermalModel(
        conduction="semi_infinite", convection="flat_plate", air="sutherland"
    ).simulate(PARAMS, d, 600.0)
    by_object = ThermalModel(
        conduction="semi_infinite", convection=FlatPlate(air="sutherland")
    ).simulate(PARAMS, d, 600.0)
    for a, b in zip(by_name, by_object, strict=True):
        if a is not None:
            np.testing.assert_array_equal(a, b)


def test_a_user_component_plugs_in():
    class ConstantH(AbstractConvection):
        """h fixed (a test component): 7 W m⁻² K⁻¹."""

        value: float = eqx.field(default=7.0, static=True)

        def coefficient(self, surface_temperature, air_temperature, wind_speed, pressure, hoisted):
            return jnp.zeros_like(surface_temperature) + self.value

    r = ThermalModel(conduction="semi_infinite", convection=ConstantH()).simulate(
        PARAMS, _drivers(), 600.0
    )
    np.testing.assert_allclose(r.heat_transfer_coefficient, 1.3 * 7.0, rtol=1e-15)
    assert float(jnp.max(jnp.abs(r.residual))) < 1e-6
