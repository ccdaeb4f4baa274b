"""A camera's geometry: each pixel's direction towards the camera (a pinhole model)."""

from __future__ import annotations

import numpy as np

__all__ = ["pinhole_to_viewer"]


def _axis(zenith: float, azimuth: float) -> np.ndarray:
    """Unit ENU vector of a direction given by its zenith and azimuth (from north,
    clockwise). [rad]"""
    return np.array(
        [np.sin(zenith) * np.sin(azimuth), np.sin(zenith) * np.cos(azimuth), np.cos(zenith)]
    )


def pinhole_to_viewer(
    shape: tuple[int, int],
    view_zenith: float,
    view_azimuth: float,
    *,
    roll: float = 0.0,
    focal_length: float | None = None,
    principal_point: tuple[float, float] | None = None,
) -> np.ndarray:
    """Unit vectors from each pixel's scene point towards the camera, ``(ny, nx, 3)`` (ENU).

    Parameters
    ----------
    shape
        ``(ny, nx)`` of the image.
    view_zenith, view_azimuth
        The optical axis, as the direction from the scene to the camera (azimuth from
        north, clockwise). [rad]
    roll
        Rotation of the image about the optical axis (positive: the image's right side
        turns down). [rad]
    focal_length
        Pinhole focal length ``f`` in pixels; ``None``: a distant camera (every pixel the
        axis' direction). [pixels]
    principal_point
        ``(cx, cy)``: the axis' pixel (column, row; default the image centre). [pixels]

    Notes
    -----
    The camera looks along :math:`\\mathbf f = -\\mathbf a` (the axis reversed); its image
    x axis is :math:`\\mathbf r = \\mathbf f \\times \\hat z` normalised (east for a camera
    looking north; :math:`\\mathbf f\\times\\hat y` for a camera looking straight down), its
    y axis (rows, downwards) :math:`\\mathbf d = \\mathbf f \\times \\mathbf r`, both turned
    by ``roll`` about :math:`\\mathbf f`. Pixel ``(row i, column j)``'s ray is
    :math:`\\mathbf f + ((j - c_x)\\mathbf r + (i - c_y)\\mathbf d)/f` and the vector towards
    the camera its reverse, normalised. The scene is taken as distant next to the camera's
    own size (the camera's position does not enter).

    Examples
    --------
    >>> v = pinhole_to_viewer((3, 3), 0.0, 0.0, focal_length=1.0)
    >>> [round(float(x), 3) for x in v[1, 1]], [round(float(x), 3) for x in v[1, 2]]
    ([0.0, 0.0, 1.0], [-0.707, 0.0, 0.707])
    """
    ny, nx = (int(s) for s in shape)
    a = _axis(view_zenith, view_azimuth)
    if focal_length is None:
        return np.broadcast_to(a, (ny, nx, 3)).copy()
    f = -a
    ref = np.array([0.0, 0.0, 1.0]) if abs(f[2]) < 1.0 - 1e-9 else np.array([0.0, 1.0, 0.0])
    r = np.cross(f, ref)
    r /= np.linalg.norm(r)
    d = np.cross(f, r)
    c, s = np.cos(roll), np.sin(roll)
    r, d = c * r + s * d, -s * r + c * d
    cx, cy = ((nx - 1) / 2.0, (ny - 1) / 2.0) if principal_point is None else principal_point
    jj, ii = np.meshgrid(np.arange(nx, dtype=float), np.arange(ny, dtype=float))
    ray = f + (((jj - cx)[..., None] * r) + ((ii - cy)[..., None] * d)) / float(focal_length)
    return -ray / np.linalg.norm(ray, axis=-1, keepdims=True)
