"""A run's colour image stack: the geometry and irradiance of each pixel and frame, the
per-pixel and per-region fits (:func:`fit_run_colour`) and the body colour per region
(:func:`run_body_colour`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..config._parameters import RGB_PARAMS
from ..fit._colour import ColourMaps, colour_parameter_names, fit_colour_pixels
from ..fit._params import Param
from ..internal._errors import InputError
from ..io._colour import ColourStack, read_colour_stack
from ..io._video import Video, check_video_time
from ..models import solar
from ..models.colour import body_colour_regions
from ..models.reflectance import sun_direction, surface_normal
from ..scene._camera import pinhole_to_viewer
from ..scene._drivers import horizontal_shortwave
from ._run import Run

__all__ = ["colour_run_inputs", "fit_run_colour", "run_body_colour"]

#: Phong's exponent: start and bounds (the other visible parameters: ``RGB_PARAMS``).
SHININESS = (20.0, 1.0, 2000.0)


def _sensor(run: Run):
    if not run.colour_videos:
        raise InputError(
            "no colour image stack",
            file=str(run.path),
            key="[[sensors]]",
            expected='a sensor with kind = "rgb" and video = "FILE or FOLDER" (docs/run-files.md)',
        )
    return run.colour_videos[0]


def _read_stack(cs) -> ColourStack:
    return read_colour_stack(
        cs.path,
        times=cs.times,
        encoding=cs.encoding,
        black_level=cs.black_level,
        white_level=cs.white_level,
        saturation=cs.saturation,
    )


def _npy(path, shape: tuple, what: str, kinds: str) -> np.ndarray | None:
    if path is None:
        return None
    try:
        a = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as e:
        raise InputError("", file=str(path), expected=f"a .npy {what}", found=str(e)) from None
    if a.shape != shape or a.dtype.kind not in kinds:
        raise InputError(
            "",
            file=str(path),
            expected=f"a {what} of shape {shape}",
            found=f"shape {a.shape}, dtype {a.dtype}",
        )
    return a


def _normals(cs, surface, shape) -> np.ndarray:
    ny, nx = shape
    n = _npy(cs.normals, (ny, nx, 3), "(y, x, 3) normal map", "f")
    if n is None:
        n0 = np.asarray(surface_normal(surface.tilt, surface.azimuth), dtype=float)
        return np.broadcast_to(n0, (ny, nx, 3)).copy()
    norm = np.linalg.norm(n, axis=-1)
    if not np.all(np.abs(norm - 1.0) < 1e-3):
        raise InputError(
            "", file=str(cs.normals), expected="unit normals (|n| = 1 within 1e-3)",
            found=f"|n| from {norm.min():.4g} to {norm.max():.4g}",
        )  # fmt: skip
    return np.asarray(n, dtype=float)


def _params(cs, surface) -> dict[str, Param]:
    out = {}
    for k in colour_parameter_names(cs.brdf):
        if k in surface.params:
            out[k] = surface.params[k]
        else:
            v0, lo, hi = SHININESS if k == "shininess" else RGB_PARAMS[k]
            out[k] = Param(v0, lower=lo, upper=hi, unit="")
    return out


def colour_run_inputs(run: Run, stack: ColourStack | None = None) -> dict[str, Any]:
    """What :func:`~invphys.fit.fit_colour_pixels` fits for a run with a colour stack.

    The run's first colour stack is read (unless ``stack`` is given) and checked frame by
    frame against the run's model grid, cut to the longest driver segment; the sun from the
    site and the frames' times; the direct-normal and diffuse irradiance from the run's
    ``incoming_radiation``; normals and view directions per pixel.

    Returns
    -------
    dict
        ``observation`` (n, y, x, 3), ``saturated`` (n, y, x), ``to_sun`` (n, 3),
        ``direct_normal``, ``diffuse`` (n,) [W m⁻²], ``normal``, ``to_viewer`` (y, x, 3),
        ``mask``, ``labels``, ``params``, ``sensor``, ``time``.
    """
    cs = _sensor(run)
    st = _read_stack(cs) if stack is None else stack
    stand_in = Video(st.path, st.time, np.zeros((len(st.time), 0, 0)), None)
    check_video_time(stand_in, run.time, what=f"the run's model grid ({run.path.name})")
    a, b = run.longest_segment
    drv = {k: v[a:b] for k, v in run.bridged_drivers().items()}
    time = run.time[a:b]
    pos = solar.solar_position(
        time, run.site.latitude, run.site.longitude, run.model.solar_position
    )
    zen = np.asarray(pos["zenith"], dtype=float)
    sw = horizontal_shortwave(run.model.incoming_radiation, zen, pos["day_angle"], drv, times=time)
    if sw.direct_normal is None or sw.diffuse is None:
        raise InputError(
            "a colour stack needs the direct-normal and diffuse irradiance",
            file=str(run.path),
            key="[model] incoming_radiation",
            expected="shortwave_direct_normal and shortwave_diffuse logged, or "
            'incoming_radiation = "erbs", "dirint", "model1" or "model2"',
            found="only the global horizontal shortwave",
        )
    obs = np.array(st.values[a:b])
    obs[~np.asarray(run.driver_mask[a:b], bool)] = np.nan
    shape = obs.shape[1:3]
    surface = next(s for s in run.surfaces if s.name == cs.surface)
    return dict(
        observation=obs,
        saturated=np.asarray(st.saturated[a:b]),
        to_sun=np.asarray(sun_direction(zen, np.asarray(pos["azimuth"], dtype=float))),
        direct_normal=np.clip(np.nan_to_num(np.asarray(sw.direct_normal, float)), 0.0, None),
        diffuse=np.clip(np.nan_to_num(np.asarray(sw.diffuse, float)), 0.0, None),
        normal=_normals(cs, surface, shape),
        to_viewer=pinhole_to_viewer(
            shape,
            cs.view_zenith,
            cs.view_azimuth,
            roll=cs.roll,
            focal_length=cs.focal_length,
            principal_point=cs.principal_point,
        ),
        mask=_npy(cs.mask, shape, "bool (y, x) mask", "b"),
        labels=_npy(cs.labels, shape, "integer (y, x) label map", "iu"),
        params=_params(cs, surface),
        sensor=cs,
        time=time,
    )


def fit_run_colour(run: Run, *, inputs: dict | None = None, **overrides: Any) -> ColourMaps:
    """Fit every pixel (and, with ``labels``, every region) of a run's colour stack
    (:func:`invphys.fit.fit_colour_pixels`); keywords given here override the run's."""
    inp = colour_run_inputs(run) if inputs is None else inputs
    cs = inp["sensor"]
    kw: dict[str, Any] = dict(
        to_sun=inp["to_sun"],
        direct_normal=inp["direct_normal"],
        diffuse=inp["diffuse"],
        normal=inp["normal"],
        to_viewer=inp["to_viewer"],
        params=inp["params"],
        brdf=cs.brdf,
        variant=cs.variant,
        illuminant_colour=cs.illuminant_colour,
        sky_colour=cs.sky_colour,
        mask=inp["mask"],
        saturated=inp["saturated"],
        dark_level=cs.dark_level,
        sigma=cs.sigma,
        labels=inp["labels"],
    )
    kw.update({k: v for k, v in overrides.items() if v is not None})
    return fit_colour_pixels(inp["observation"], **kw)


def run_body_colour(run: Run, *, stack: ColourStack | None = None) -> list[dict]:
    """Body colour (eqs. 22–23) of each labelled region of a run's colour stack, by the
    plain and the robust SVD (:func:`invphys.models.colour.body_colour_regions`): every
    pixel and frame of a region is one row of its C (masked-out pixels and dark frames,
    every channel at or below ``dark_level``, left out).

    Needs only the stack, its ``labels`` (and ``mask``): no sun or irradiance.
    """
    cs = _sensor(run)
    st = _read_stack(cs) if stack is None else stack
    n, ny, nx, _ = st.shape
    labels = _npy(cs.labels, (ny, nx), "integer (y, x) label map", "iu")
    if labels is None:
        raise InputError(
            "body colour needs the regions",
            file=str(run.path),
            key=f"[[sensors]] {cs.name} labels",
            expected='labels = "SEGMENTS.npy": an integer (y, x) map, 0 = no region',
        )
    mask = _npy(cs.mask, (ny, nx), "bool (y, x) mask", "b")
    lab = np.where(mask, labels, 0) if mask is not None else labels
    if not np.any(lab > 0):
        raise InputError(
            "", file=str(cs.labels), expected="at least one region (a label > 0)", found="none"
        )
    px = np.asarray(st.values).reshape(-1, 3)
    with np.errstate(invalid="ignore"):
        dark = np.all(px <= cs.dark_level, axis=1)  # night, shadow: no colour to read
    rows = body_colour_regions(
        np.where(dark[:, None], np.nan, px),
        np.broadcast_to(lab, (n, ny, nx)).reshape(-1),
        saturated=np.asarray(st.saturated).reshape(-1),
    )
    return rows
