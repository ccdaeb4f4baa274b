"""Reader for BSRN (Baseline Surface Radiation Network) station data, and the embedded Payerne days.

The embedded file ``pay0616_2324.csv`` holds two real clear summer days (2016-06-23 and
2016-06-24, 2880 one-minute records, UTC) of the BSRN station Payerne (PAY; MeteoSwiss,
Switzerland; 46.815 N, 6.944 E, 491 m; grassland), extracted from the station-to-archive file
``bsrn-pay0616.dat.gz`` that pvlib ships in its test data. Its provenance (which records,
columns, units, the BSRN data-use policy and citation) is in
``invphys/io/data/bsrn/README.md``; the script that made it sits next to it.

BSRN measures the radiation budget, air temperature, humidity and pressure, but **no wind**:
a run on BSRN logs declares an assumed wind (``[model] wind_speed``) and fits the convection
(``convection_scale = "fit"``); see ``docs/run-files.md``.

Column mapping (file column → DataFrame column, unit conversion):

=====================  ========================  ======================================
file (extract/pvlib)   invphys column            conversion
=====================  ========================  ======================================
ghi                    shortwave_down            W m⁻²; night-time negatives clipped to 0
swu (pvlib: gri)       shortwave_up              W m⁻²; negatives clipped to 0
dni                    shortwave_direct_normal   W m⁻²; negatives clipped to 0
dhi                    shortwave_diffuse         W m⁻²; negatives clipped to 0
lwd                    longwave_down             W m⁻²
lwu                    longwave_up               W m⁻²
temp_air               air_temperature           °C → K
relative_humidity      relative_humidity         % → fraction
pressure               pressure                  hPa → Pa
=====================  ========================  ======================================

The BSRN data-set abbreviations (SWD, SWU, DIR, DIF, LWD, LWU, T2, RH, PoPoPoPo) are accepted
as column names too (:data:`BSRN_COLUMNS`).
"""

from __future__ import annotations

import gzip
import io as _io
import re
from importlib import resources
from pathlib import Path
from typing import cast

import numpy as np
import pandas as pd

from ..internal._errors import LogError, MissingFileError
from ..internal._stations import BSRN_COLUMNS

__all__ = ["BSRN_COLUMNS", "read_bsrn"]


# extract column -> (invphys column, scale, offset, clip negatives)
_EXTRACT = {
    "ghi": ("shortwave_down", 1.0, 0.0, True),
    "swu": ("shortwave_up", 1.0, 0.0, True),
    "dni": ("shortwave_direct_normal", 1.0, 0.0, True),
    "dhi": ("shortwave_diffuse", 1.0, 0.0, True),
    "lwd": ("longwave_down", 1.0, 0.0, False),
    "lwu": ("longwave_up", 1.0, 0.0, False),
    "temp_air": ("air_temperature", 1.0, 273.15, False),
    "relative_humidity": ("relative_humidity", 0.01, 0.0, False),
    "pressure": ("pressure", 100.0, 0.0, False),
}
_PVLIB_NAMES = {"swu": "gri"}
_SITE_RE = re.compile(
    r"BSRN station (?P<name>[^(]+?) \((?P<code>[A-Z]{3})[^)]*\),\s*"
    r"(?P<lat>[-\d.]+) N (?P<lon>[-\d.]+) E (?P<elev>[-\d.]+) m"
)
_EMBEDDED = "pay0616_2324.csv"


def _embedded_path() -> Path:
    return Path(str(resources.files("invphys.io").joinpath(f"data/bsrn/{_EMBEDDED}")))


def _open_text(path: Path) -> str:
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise MissingFileError(
            "no such BSRN file", file=path, expected="an existing file", found="nothing"
        ) from None
    if raw[:2] == b"\x1f\x8b":
        try:
            raw = gzip.decompress(raw)
        except (OSError, EOFError) as e:
            raise LogError(
                "not a readable gzip file", file=path, expected="a gzip file", found=str(e)
            ) from None
    try:
        return raw.decode("ascii")
    except UnicodeDecodeError as e:
        line = raw[: e.start].count(b"\n") + 1
        raise LogError(
            "not a BSRN text file",
            file=path,
            line=line,
            expected="ASCII text",
            found=f"byte 0x{raw[e.start]:02x}",
        ) from None


def _finish(df: pd.DataFrame, path: Path, site: dict | None, lines: np.ndarray) -> pd.DataFrame:
    idx = df.index
    if not isinstance(idx, pd.DatetimeIndex):  # both readers index the frame by time
        raise TypeError(f"{path}: expected a time index, found {type(idx).__name__}")
    if not idx.is_monotonic_increasing or idx.has_duplicates:
        bad = int(np.argmax(np.diff(idx.asi8) <= 0)) + 1
        raise LogError(
            "records are not in strictly increasing time order",
            file=path,
            line=int(lines[bad]),
            # idx[int] is a Timestamp; pandas' own hints type Index.__getitem__ as Self | Any
            expected=f"a time after {idx[bad - 1].isoformat()}",  # pyright: ignore[reportAttributeAccessIssue]
            found=idx[bad].isoformat(),  # pyright: ignore[reportAttributeAccessIssue]
        )
    df.attrs["source"] = str(path)
    df.attrs["lines"] = lines
    if site is not None:
        df.attrs["site"] = site
        df.attrs["latitude"] = site["latitude"]
        df.attrs["longitude"] = site["longitude"]
        df.attrs["elevation"] = site["elevation"]
    return df


def _read_extract(path: Path, text: str) -> pd.DataFrame:
    all_lines = text.splitlines()
    n_comment = 0
    site = None
    for ln in all_lines:
        if not ln.startswith("#"):
            break
        n_comment += 1
        m = _SITE_RE.search(ln)
        if m and site is None:
            site = {
                "name": m["name"].strip(),
                "code": m["code"],
                "latitude": float(m["lat"]),
                "longitude": float(m["lon"]),
                "elevation": float(m["elev"]),
            }
    header_line = n_comment + 1
    if len(all_lines) <= n_comment + 1:
        raise LogError(
            "no data records",
            file=path,
            line=header_line,
            expected="a header line and one-minute records",
            found=f"{len(all_lines)} line(s)",
        )
    header = [h.strip() for h in all_lines[n_comment].split(",")]
    need = ["time", *_EXTRACT]
    missing = [c for c in need if c not in header]
    if missing:
        raise LogError(
            "not a BSRN extract (header)",
            file=path,
            line=header_line,
            expected="the columns " + ", ".join(need),
            found=", ".join(header) + f" (missing {', '.join(missing)})",
        )
    body = "\n".join(all_lines[n_comment:])
    raw = pd.read_csv(_io.StringIO(body), dtype=str, keep_default_na=False)
    lines = np.arange(header_line + 1, header_line + 1 + len(raw), dtype=np.int64)
    try:
        time = pd.DatetimeIndex(pd.to_datetime(raw["time"], utc=True, format="ISO8601"))
    except (ValueError, TypeError):
        bad = next(
            i
            for i, s in enumerate(raw["time"])
            if pd.isna(pd.to_datetime(s, utc=True, errors="coerce"))
        )
        raise LogError(
            "bad timestamp",
            file=path,
            line=int(lines[bad]),
            column="time",
            expected="an ISO 8601 UTC time such as 2016-06-23T12:00:00Z",
            found=repr(raw["time"].iloc[bad]),
        ) from None
    out = {}
    for col, (name, scale, offset, clip) in _EXTRACT.items():
        s = raw[col].str.strip()
        # to_numeric of a Series is a Series (its stub's return type covers scalars too)
        v = cast(pd.Series, pd.to_numeric(s.where(s != "", "nan"), errors="coerce")).to_numpy(
            dtype=float
        )
        bad = np.isnan(v) & (s.to_numpy() != "") & (s.str.lower().to_numpy() != "nan")
        if bad.any():
            i = int(np.argmax(bad))
            raise LogError(
                "not a number",
                file=path,
                line=int(lines[i]),
                column=col,
                expected="a number or an empty cell (missing)",
                found=repr(s.iloc[i]),
            )
        v = v * scale + offset
        if clip:
            v = np.where(v < 0, 0.0, v)
        out[name] = v
    df = pd.DataFrame(out, index=pd.DatetimeIndex(time, name="time").as_unit("ns"))
    return _finish(df, path, site, lines)


def _read_archive(path: Path) -> pd.DataFrame:
    try:
        from pvlib.iotools import read_bsrn as _pv_read_bsrn  # noqa: PLC0415
    except ImportError:  # pragma: no cover - pvlib is a test dependency
        raise ImportError(
            f"{path}: reading a BSRN station-to-archive file needs pvlib "
            "(pip install 'invphys[spa]'); the embedded extract (path=None) does not"
        ) from None
    try:
        data, meta = _pv_read_bsrn(str(path), logical_records=("0100", "0300"))
    except Exception as e:  # noqa: BLE001 - pvlib raises many types for a bad file
        raise LogError(
            "not a readable BSRN station-to-archive file",
            file=path,
            expected="logical records 0100 and 0300 (pvlib.iotools.read_bsrn)",
            found=f"{type(e).__name__}: {e}",
        ) from None
    out = {}
    for col, (name, scale, offset, clip) in _EXTRACT.items():
        src = _PVLIB_NAMES.get(col, col)
        if src not in data.columns:
            raise LogError(
                "BSRN file lacks a quantity",
                file=path,
                column=src,
                expected="logical records 0100 (radiation, T, RH, p) and 0300 (SWU, LWU)",
                found=", ".join(map(str, data.columns)),
            )
        v = data[src].to_numpy(dtype=float) * scale + offset
        if clip:
            v = np.where(v < 0, 0.0, v)
        out[name] = v
    idx = pd.DatetimeIndex(data.index, name="time").tz_convert("UTC").as_unit("ns")
    df = pd.DataFrame(out, index=idx)
    site = {
        "name": f"BSRN station {meta.get('station identification number', '?')}",
        "code": None,
        "address": str(meta.get("address", "")),
        "latitude": float(meta["latitude"]),
        "longitude": round(float(meta["longitude"]), 6),
        "elevation": float(meta["altitude"]),
    }
    return _finish(df, path, site, np.arange(1, len(df) + 1, dtype=np.int64))


def read_bsrn(path: str | Path | None = None) -> pd.DataFrame:
    """Read BSRN station data into a DataFrame in SI units, indexed by UTC time.

    Parameters
    ----------
    path
        ``None`` reads the embedded Payerne extract (2016-06-23 and 2016-06-24, 1-min;
        see the package's ``io/data/bsrn/README.md``). A file in that extract's CSV form
        (``make_extract.py``), or a BSRN station-to-archive file (``*.dat`` or ``*.dat.gz``,
        logical records 0100 and 0300, parsed by :func:`pvlib.iotools.read_bsrn`; needs
        pvlib, the ``invphys[spa]`` extra).

    Returns
    -------
    pandas.DataFrame
        Indexed by a timezone-aware UTC ``DatetimeIndex`` named ``time``; the columns of
        :func:`invphys.io.read_surfrad` that BSRN measures, in SI units: ``shortwave_down``,
        ``shortwave_up`` (reflected), ``shortwave_direct_normal``, ``shortwave_diffuse``,
        ``longwave_down``, ``longwave_up`` [W m⁻²], ``air_temperature`` [K],
        ``relative_humidity`` [fraction], ``pressure`` [Pa]. No ``wind_speed``: BSRN does not
        measure wind. Missing values are NaN; negative shortwave readings (the
        pyranometers' night-time offset) are clipped to 0. ``df.attrs`` holds the site
        (name, latitude, east-positive longitude [deg], elevation [m]) and the source path.

    Raises
    ------
    MissingFileError, LogError
        With the file, the line and what was expected and found.

    Examples
    --------
    >>> df = read_bsrn()
    >>> len(df), str(df.index.tz), "wind_speed" in df
    (2880, 'UTC', False)
    >>> df.attrs["site"]["name"], df.attrs["latitude"], df.attrs["elevation"]
    ('Payerne', 46.815, 491.0)
    >>> noon = df.loc["2016-06-23 12:00"]
    >>> round(float(noon["shortwave_up"] / noon["shortwave_down"]), 3)  # 185 / 934 W m-2
    0.198
    """
    path = _embedded_path() if path is None else Path(path)
    text = _open_text(path)
    head = text.lstrip()[:6]
    if head.startswith(("*U0001", "*C0001")):
        return _read_archive(path)
    return _read_extract(path, text)
