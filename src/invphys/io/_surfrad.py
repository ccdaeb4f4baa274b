"""Reader for NOAA SURFRAD daily files, and the embedded Alamosa day.

The embedded file ``slv16001.dat`` is one real day (2016-01-01, 1440 one-minute
records, UTC) from the SURFRAD station at Alamosa, Colorado (NOAA, public domain; the copy
the pvlib project ships as ``tests/data/surfrad-slv16001.dat``). Its provenance is in
``invphys/io/data/surfrad/README.md``.

Column mapping (file column → DataFrame column, unit conversion):

==============  =====================  ===========================================
file            invphys column         conversion
==============  =====================  ===========================================
zen             solar_zenith           degrees → radians (apparent zenith)
dw_solar        shortwave_down         W m⁻²; night-time negatives clipped to 0
uw_solar        shortwave_up           W m⁻²; night-time negatives clipped to 0
direct_n        shortwave_direct_normal W m⁻²; negatives clipped to 0
diffuse         shortwave_diffuse      W m⁻²; negatives clipped to 0
dw_ir           longwave_down          W m⁻²
uw_ir           longwave_up            W m⁻²
temp            air_temperature        °C → K
rh              relative_humidity      % → fraction
windspd         wind_speed             m s⁻¹
winddir         wind_direction         degrees → radians
pressure        pressure               hPa → Pa
netsolar etc.   net_shortwave, net_longwave, net_radiation   W m⁻²
==============  =====================  ===========================================

Missing values (``-9999.9``) and values whose QC flag is not 0 become NaN.
"""

from __future__ import annotations

import io as _io
from importlib import resources
from pathlib import Path

import numpy as np
import pandas as pd

from ..internal._stations import SURFRAD_COLUMNS

__all__ = ["SURFRAD_COLUMNS", "read_surfrad", "surfrad_site"]

# The 20 quantities of a SURFRAD daily record, in file order; each is followed by a QC flag.
_QUANTITIES = (
    "dw_solar",
    "uw_solar",
    "direct_n",
    "diffuse",
    "dw_ir",
    "dw_casetemp",
    "dw_dometemp",
    "uw_ir",
    "uw_casetemp",
    "uw_dometemp",
    "uvb",
    "par",
    "netsolar",
    "netir",
    "totalnet",
    "temp",
    "rh",
    "windspd",
    "winddir",
    "pressure",
)


_SHORTWAVE = ("dw_solar", "uw_solar", "direct_n", "diffuse")
_MISSING = -9999.9


def _embedded_path() -> Path:
    return Path(str(resources.files("invphys.io").joinpath("data/surfrad/slv16001.dat")))


def _read_text(path: Path) -> str:
    try:
        return path.read_text(encoding="ascii", errors="strict")
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no such SURFRAD file") from None
    except UnicodeDecodeError as e:
        raise ValueError(f"{path}: not a SURFRAD text file (non-ASCII byte at {e.start})") from None


def surfrad_site(path: str | Path | None = None) -> dict:
    """Station name and location from a SURFRAD file's two header lines.

    Parameters
    ----------
    path
        A SURFRAD daily file; ``None`` reads the embedded Alamosa day.

    Returns
    -------
    ``{"name", "latitude", "longitude", "elevation"}`` with latitude and
    **east-positive** longitude in degrees (the file writes west longitudes as positive
    numbers) and elevation in metres.

    Examples
    --------
    >>> site = surfrad_site()
    >>> site["name"], site["latitude"], site["longitude"], site["elevation"]
    ('Alamosa', 37.7, -105.92, 2317.0)
    """
    path = _embedded_path() if path is None else Path(path)
    lines = _read_text(path).splitlines()
    if len(lines) < 3:
        raise ValueError(
            f"{path}: a SURFRAD file has two header lines and records; found {len(lines)} line(s)"
        )
    parts = lines[1].split()
    try:
        lat, lon_w, elev = float(parts[0]), float(parts[1]), float(parts[2])
    except (IndexError, ValueError):
        raise ValueError(
            f"{path}, line 2: expected 'latitude longitude elevation'; found {lines[1]!r}"
        ) from None
    return {"name": lines[0].strip(), "latitude": lat, "longitude": -lon_w, "elevation": elev}


def read_surfrad(path: str | Path | None = None) -> pd.DataFrame:
    """Read a SURFRAD daily file into a DataFrame in SI units, indexed by UTC time.

    Parameters
    ----------
    path
        A SURFRAD daily file (``*.dat``); ``None`` reads the embedded Alamosa day
        (2016-01-01, NOAA public domain; see the package's ``io/data/surfrad/README.md``).

    Returns
    -------
    pandas.DataFrame
        Indexed by a timezone-aware UTC ``DatetimeIndex`` named ``time``; columns named
        from ``docs/nomenclature.md`` (:data:`SURFRAD_COLUMNS`) in SI units: W m⁻², K,
        Pa, m s⁻¹, radians, humidity as a fraction. Missing values and values with a
        non-zero QC flag are NaN; small negative shortwave readings (the pyranometers'
        night-time thermopile offset) are clipped to 0. ``df.attrs`` holds the site
        (:func:`surfrad_site`) and the source path.

    Examples
    --------
    >>> df = read_surfrad()
    >>> len(df), str(df.index.tz)
    (1440, 'UTC')
    >>> round(float(df["air_temperature"].iloc[0]), 2)  # -7.6 °C
    265.55
    """
    path = _embedded_path() if path is None else Path(path)
    site = surfrad_site(path)
    text = _read_text(path)
    body = "\n".join(text.splitlines()[2:])
    names = ["year", "jday", "month", "day", "hour", "minute", "dt", "zen"]
    for q in _QUANTITIES:
        names += [q, f"qc_{q}"]
    try:
        raw = pd.read_csv(_io.StringIO(body), sep=r"\s+", header=None, names=names, dtype=float)
    except (ValueError, pd.errors.ParserError) as e:
        raise ValueError(f"{path}: not a SURFRAD daily file ({e})") from None
    short = raw.isna().any(axis=1).to_numpy()
    if raw.shape[1] != len(names) or short.any():
        line = int(np.argmax(short)) + 3 if short.any() else 3
        raise ValueError(
            f"{path}, line {line}: expected {len(names)} whitespace-separated fields per "
            "SURFRAD record (8 time fields, then 20 value/QC pairs)"
        )
    time = pd.to_datetime(
        pd.DataFrame(
            {
                "year": raw["year"].astype(int),
                "month": raw["month"].astype(int),
                "day": raw["day"].astype(int),
                "hour": raw["hour"].astype(int),
                "minute": raw["minute"].astype(int),
            }
        ),
        utc=True,
    )
    out = {}
    for q in _QUANTITIES:
        v = raw[q].to_numpy(copy=True)
        bad = (raw[f"qc_{q}"].to_numpy() != 0) | np.isclose(v, _MISSING)
        v[bad] = np.nan
        if q in _SHORTWAVE:
            v = np.where(v < 0, 0.0, v)
        out[q] = v
    zen = raw["zen"].to_numpy(copy=True)
    zen[np.isclose(zen, _MISSING)] = np.nan
    df = pd.DataFrame(
        {
            "solar_zenith": np.deg2rad(zen),
            "shortwave_down": out["dw_solar"],
            "shortwave_up": out["uw_solar"],
            "shortwave_direct_normal": out["direct_n"],
            "shortwave_diffuse": out["diffuse"],
            "longwave_down": out["dw_ir"],
            "longwave_up": out["uw_ir"],
            "air_temperature": out["temp"] + 273.15,
            "relative_humidity": out["rh"] / 100.0,
            "wind_speed": out["windspd"],
            "wind_direction": np.deg2rad(out["winddir"]),
            "pressure": out["pressure"] * 100.0,
            "net_shortwave": out["netsolar"],
            "net_longwave": out["netir"],
            "net_radiation": out["totalnet"],
        },
        index=pd.DatetimeIndex(time, name="time"),
    )
    if not df.index.is_monotonic_increasing or df.index.has_duplicates:
        raise ValueError(f"{path}: records are not in strictly increasing time order")
    df.attrs["site"] = site
    df.attrs["source"] = str(path)
    df.attrs["latitude"] = site["latitude"]
    df.attrs["longitude"] = site["longitude"]
    df.attrs["elevation"] = site["elevation"]
    return df
