"""The radiation a surface's plane receives, from logged or modelled irradiance.

One function per choice of the run files' ``[model] incoming_radiation`` and
``sky_longwave``, and :func:`plane_irradiance` for a tilted plane. Everything here runs once,
before a fit, in NumPy (the fitted forward model receives the results as arrays).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import jax
import numpy as np

from ..constants import STEFAN_BOLTZMANN
from ..models import solar

__all__ = [
    "INCOMING_RADIATION_MODELS",
    "SKY_LONGWAVE_MODELS",
    "HorizontalShortwave",
    "PlaneIrradiance",
    "horizontal_shortwave",
    "plane_irradiance",
    "sky_brightness_temperature",
    "sky_longwave",
]

#: Choices of the incoming shortwave: logged, or docs/physics.md's Model 1 / Model 2.
INCOMING_RADIATION_MODELS = ("measured", "model1", "model2", "erbs", "dirint")
#: The choices that split a logged global horizontal shortwave with a pvlib decomposition.
DECOMPOSITION_MODELS = ("erbs", "dirint")
#: Choices of the sky's long-wave irradiance: logged, or one of three clear-sky models.
SKY_LONGWAVE_MODELS = ("measured", "idso_jackson", "brutsaert", "swinbank")


class HorizontalShortwave(NamedTuple):
    """Shortwave on a horizontal plane and its split. [W m⁻²]

    ``direct_normal`` and ``diffuse`` are ``None`` when measured shortwave has no logged split.
    """

    global_horizontal: np.ndarray
    direct_normal: np.ndarray | None
    diffuse: np.ndarray | None


class PlaneIrradiance(NamedTuple):
    """What one plane receives. [W m⁻²]

    ``shortwave``: total shortwave on the plane; ``direct``: its beam part (``None`` when
    unknown); ``longwave``: long-wave from the sky (and, tilted, the ground). NumPy arrays,
    JAX arrays on a tilted plane (:func:`invphys.models.solar.irradiance_tilted`'s)."""

    shortwave: np.ndarray | jax.Array
    direct: np.ndarray | jax.Array | None
    longwave: np.ndarray | jax.Array


def _decomposed(model, zenith, day_angle, drivers, times) -> HorizontalShortwave:
    """The logged global horizontal split into beam and diffuse by pvlib (Erbs or DIRINT)."""
    try:
        from pvlib import irradiance  # noqa: PLC0415
    except ImportError as e:  # pragma: no cover - pvlib is in the test and spa extras
        raise ImportError(
            f'incoming_radiation = "{model}" needs pvlib: pip install "invphys[spa]"'
        ) from e
    ghi = np.clip(np.asarray(drivers["shortwave_down"], dtype=float), 0.0, None)
    zen_deg = np.degrees(np.asarray(zenith, dtype=float))
    if model == "erbs":
        doy = 1.0 + np.asarray(day_angle, dtype=float) * 365.0 / (2.0 * np.pi)
        out = irradiance.erbs(ghi, zen_deg, doy)
        dni, dhi = np.asarray(out["dni"], float), np.asarray(out["dhi"], float)
    else:
        if times is None:
            raise ValueError('incoming_radiation = "dirint" needs the steps\' times')
        import pandas as pd  # noqa: PLC0415

        idx = pd.DatetimeIndex(times)
        p = drivers.get("pressure")
        dni = np.asarray(
            irradiance.dirint(
                pd.Series(ghi, index=idx),
                pd.Series(zen_deg, index=idx),
                idx,
                # pvlib documents a float; a series of the steps' pressures is accepted too
                pressure=101325.0 if p is None else pd.Series(np.asarray(p, float), index=idx),  # pyright: ignore[reportArgumentType]
            ),
            dtype=float,
        )
        dni = np.nan_to_num(dni, nan=0.0)
        cosz = np.clip(np.cos(np.asarray(zenith, dtype=float)), 0.0, None)
        dhi = np.clip(ghi - dni * cosz, 0.0, None)
    return HorizontalShortwave(ghi, np.clip(np.nan_to_num(dni), 0.0, None), np.nan_to_num(dhi))


def horizontal_shortwave(
    model: str,
    zenith: np.ndarray,
    day_angle: np.ndarray,
    drivers: Mapping[str, np.ndarray],
    times=None,
) -> HorizontalShortwave:
    """Shortwave on the horizontal, as ``[model] incoming_radiation`` chooses.

    Parameters
    ----------
    model
        ``"measured"`` (the logged global horizontal, with the logged direct-normal and
        diffuse when present), ``"model1"`` (:func:`invphys.models.solar.irradiance_model1`:
        needs ``pressure``, ``air_temperature``, ``relative_humidity``) or ``"model2"``
        (:func:`invphys.models.solar.irradiance_model2`), or ``"erbs"`` / ``"dirint"``: the
        logged global horizontal split into direct-normal and diffuse by
        :func:`pvlib.irradiance.erbs` (Erbs et al. 1982, the clearness index alone) or
        :func:`pvlib.irradiance.dirint` (Perez et al. 1992: clearness, its change between
        steps and the pressure).
    zenith, day_angle
        Solar zenith and day angle. [rad]
    drivers
        The logged drivers in SI units (``shortwave_down`` [W m⁻²], ``air_temperature`` [K],
        ``relative_humidity`` [1], ``pressure`` [Pa], ...).
    times
        The steps' times (``DatetimeIndex``; ``"dirint"`` only).
    """
    if model not in INCOMING_RADIATION_MODELS:
        raise ValueError(f"model must be one of {INCOMING_RADIATION_MODELS}; got {model!r}")
    if model in DECOMPOSITION_MODELS:
        return _decomposed(model, zenith, day_angle, drivers, times)
    if model == "measured":
        return HorizontalShortwave(
            drivers["shortwave_down"],
            drivers.get("shortwave_direct_normal"),
            drivers.get("shortwave_diffuse"),
        )
    ta = drivers["air_temperature"]
    if model == "model1":
        e1 = solar.irradiance_model1(
            zenith, np.asarray(day_angle), drivers["pressure"], ta, drivers["relative_humidity"]
        )
        return HorizontalShortwave(
            np.asarray(e1.global_horizontal),
            np.asarray(e1.direct_normal),
            np.asarray(e1.diffuse_horizontal),
        )
    e2 = solar.irradiance_model2(zenith, ta)
    direct_h = np.asarray(e2.direct)
    cosz = np.clip(np.cos(zenith), 0.0, None)
    dni = np.where(cosz > 1e-3, direct_h / np.where(cosz > 1e-3, cosz, 1.0), 0.0)
    return HorizontalShortwave(direct_h + np.asarray(e2.skylight), dni, np.asarray(e2.skylight))


def sky_longwave(model: str, drivers: Mapping[str, np.ndarray]) -> np.ndarray:
    """Downwelling long-wave from the sky, as ``[model] sky_longwave`` chooses. [W m⁻²]

    ``"measured"`` (logged ``longwave_down``), ``"idso_jackson"``, ``"brutsaert"`` (from the
    vapour pressure of ``relative_humidity``) or ``"swinbank"`` (docs/physics.md §3).
    """
    if model not in SKY_LONGWAVE_MODELS:
        raise ValueError(f"model must be one of {SKY_LONGWAVE_MODELS}; got {model!r}")
    if model == "measured":
        return np.asarray(drivers["longwave_down"], dtype=float)
    ta = drivers["air_temperature"]
    if model == "idso_jackson":
        return np.asarray(solar.sky_longwave_irradiance_idso_jackson(ta))
    if model == "brutsaert":
        ea = solar.vapour_pressure(ta, drivers["relative_humidity"])
        return np.asarray(solar.sky_longwave_irradiance_brutsaert(ta, ea))
    return np.asarray(solar.sky_longwave_irradiance_swinbank(ta))


def sky_brightness_temperature(longwave_down: np.ndarray) -> np.ndarray:
    """The black-body temperature that emits the sky's long-wave, (L↓/σ)^¼. [K]"""
    return (np.asarray(longwave_down, dtype=float) / STEFAN_BOLTZMANN) ** 0.25


def plane_irradiance(
    zenith: np.ndarray,
    azimuth: np.ndarray,
    tilt: float,
    plane_azimuth: float,
    sw: HorizontalShortwave,
    longwave_down: np.ndarray,
) -> PlaneIrradiance:
    """Shortwave and long-wave on a plane of ``tilt`` and ``plane_azimuth`` [rad].

    A horizontal plane (tilt ≤ 1e-9 rad) receives the horizontal values; a tilted one
    :func:`invphys.models.solar.irradiance_tilted` (isotropic sky, ground albedo 0.2), which
    needs the direct-normal and diffuse split.
    """
    cosz = np.clip(np.cos(zenith), 0.0, None)
    if tilt > 1e-9:
        if sw.direct_normal is None or sw.diffuse is None:
            raise ValueError(
                "plane_irradiance: a tilted plane needs the shortwave's direct-normal and "
                "diffuse split (logged, or from incoming_radiation model1/model2)"
            )
        t = solar.irradiance_tilted(
            zenith,
            azimuth,
            tilt,
            plane_azimuth,
            sw.direct_normal,
            sw.diffuse,
            sw.global_horizontal,
            longwave_down,
        )
        return PlaneIrradiance(t.shortwave, t.direct, t.longwave_sky + t.longwave_ground)
    direct = None if sw.direct_normal is None else sw.direct_normal * cosz
    return PlaneIrradiance(sw.global_horizontal, direct, longwave_down)
