"""``maps.nc``: per-pixel maps written as NetCDF, atomically."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ._atomic import atomic_write_with

if TYPE_CHECKING:
    from ..fit._colour import ColourMaps
    from ..fit._pixels import PixelMaps

__all__ = ["write_maps"]


def write_maps(
    maps: PixelMaps | ColourMaps, path: str | Path, attrs: Mapping[str, Any] | None = None
) -> Path:
    """Write ``maps`` to a NetCDF file (``maps.nc``) atomically.

    Parameters
    ----------
    maps
        From :func:`invphys.fit.fit_pixels` (or :func:`invphys.fit.fit_colour_pixels`: with
        ``n_dark`` and the regions' ``region_<parameter>`` on a ``region`` axis).
    path
        Output file; written to a temporary file in the same folder and renamed.
    attrs
        Extra global attributes (strings or numbers).

    Returns
    -------
    The path written. Variables: ``<name>``, ``<name>_stderr`` per free parameter,
    ``status`` (codes in its ``codes`` attribute and the file's ``status_codes``),
    ``rmse``, ``n_valid``, ``n_saturated``; each with ``units``.
    """
    ds = maps.to_dataset(attrs)
    return atomic_write_with(path, lambda p: ds.to_netcdf(p, engine="netcdf4", format="NETCDF4"))
