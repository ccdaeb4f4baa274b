"""Readers for flux-network half-hourly files: AmeriFlux BASE and FLUXNET (FLUXNET2015 /
ONEFlux FULLSET and SUBSET, ``HH`` and ``HR``).

Both are CSV files of **interval means** with the variable names of the FLUXNET/AmeriFlux
"FP-Standard" (AmeriFlux, *Data Variables*, https://ameriflux.lbl.gov/data/aboutdata/data-variables/):

* ``TIMESTAMP_START`` and ``TIMESTAMP_END``, ``YYYYMMDDHHMM``, in **local standard time** (no
  daylight saving): each record is the mean over [start, end]. The offset comes from the log's
  or the ``[site] timezone``: a fixed offset (``"-06:00"``), or an IANA name, which stands for
  that zone's *standard* offset (its daylight-saving shift is never applied). With only one of
  the two columns, the interval is the median spacing (:mod:`invphys.io._intervals`).
* ``-9999`` is a missing value.
* AmeriFlux BASE files begin with comment lines (``# Site: US-xxx``, ``# Version: ...``),
  skipped; FLUXNET files have none.

Variables and their units (FP-Standard; invphys converts them to SI):

===========  ==========================  ========  ======================================
variable     invphys quantity            unit      meaning
===========  ==========================  ========  ======================================
TA           air_temperature             °C        air temperature
RH           relative_humidity           %         relative humidity
PA           pressure                    kPa       atmospheric (station) pressure
WS           wind_speed                  m s⁻¹     wind speed
WD           wind_direction              deg       wind direction
SW_IN        shortwave_down              W m⁻²     incoming shortwave
SW_OUT       shortwave_up                W m⁻²     outgoing (reflected) shortwave
LW_IN        longwave_down               W m⁻²     incoming longwave
LW_OUT       longwave_up                 W m⁻²     outgoing longwave
SW_DIF       shortwave_diffuse           W m⁻²     diffuse incoming shortwave
T_CANOPY     surface_temperature         °C        canopy (surface) temperature, IR thermometer
H            sensible_heat_flux          W m⁻²     sensible heat flux (eddy covariance), upwards
LE           latent_heat_flux            W m⁻²     latent heat flux (eddy covariance), upwards
G            ground_heat_flux            W m⁻²     soil heat flux (plates), into the soil
NETRAD       net_radiation               W m⁻²     net radiation, downwards
===========  ==========================  ========  ======================================

The fluxes are what the sensors of kinds ``sensible_heat_flux``, ``latent_heat_flux``,
``ground_heat_flux`` and ``net_radiation`` read (their signs are the model's: H and LE
positive upwards, G into the ground, R_n downwards). The other soil variables (``TS``,
``SWC``, ...) have no invphys quantity and are not read. ``SW_DIR`` is not mapped: the FP-Standard does not say whether it is
direct-normal or direct-horizontal.

Which column a variable name picks (:func:`resolve_column`)
    A column named exactly (``TA_1_2_1``, ``TA_PI_F_1_1_1``, ``TA_F_MDS``) is that column.
    A variable name (``TA``) or an invphys quantity name (``air_temperature``):

    * ``ameriflux``: among the columns of that variable that are *measured* (no ``_F``
      gap-filling qualifier) and not statistics (``_SD``, ``_N``), the network's own before the
      PI's (``_PI``), then by position: the lowest horizontal index H, the lowest vertical
      index V (the FP-Standard numbers positions from the top, so the highest sensor: above
      the canopy), a replicate average (``_H_V_A``) before single replicates, the lowest
      replicate R; a name without qualifier counts as ``_1_1_1``; a layer aggregate
      (``TA_1``) comes after positional columns. When several exist, a warning names the one
      chosen and the others: name one in ``columns`` (or a sensor's ``column``) to choose.
    * ``fluxnet``: ``VAR_F`` (the consolidated, gap-filled variable), else ``VAR_F_MDS``
      (the fluxes' marginal-distribution-sampling gap filling: ``H_F_MDS``, ``LE_F_MDS``,
      ``G_F_MDS``), each with only its measured records kept (``..._QC == 0``; filled
      records become NaN), else ``VAR``.

    For any column, a ``COLUMN_QC`` column next to it masks every record whose flag is not 0.
"""

from __future__ import annotations

import datetime as _dt
import math
import re
from collections.abc import Mapping
from pathlib import Path
from typing import cast

import numpy as np
import pandas as pd

from ..internal._errors import ColumnError, LogError, TimeError, did_you_mean
from ..internal._logspec import ColumnRequest
from ..internal._stations import FLUX_FORMATS, FLUX_VARIABLES
from ..internal._units import QUANTITIES, SI_UNITS, check_range, get_unit
from ._intervals import record_intervals
from ._logs import LogTable, _check_file, _numeric, _read_csv_table, file_sha256

__all__ = ["FLUX_FORMATS", "FLUX_VARIABLES", "read_flux_log", "resolve_column"]


_BY_QUANTITY = {q: v for v, (q, _) in FLUX_VARIABLES.items()}
_MISSING = -9999.0
_STAMP = "%Y%m%d%H%M"


def _variable_of(column: str) -> str | None:
    """The FP-Standard variable a column name starts with (the longest that fits)."""
    fits = [v for v in FLUX_VARIABLES if column == v or column.startswith(v + "_")]
    return max(fits, key=len) if fits else None


def _ameriflux_rank(variable: str, column: str) -> tuple | None:
    """The sort key of an AmeriFlux column of ``variable`` (module docstring), or ``None`` when
    it is not a measured column of it (gap-filled, a statistic, another variable)."""
    m = re.fullmatch(
        re.escape(variable)
        + r"(?P<pi>_PI)?(?P<f>_F)?(?:_(?P<h>\d+)_(?P<v>\d+)_(?P<r>\d+|A)|_(?P<layer>\d+))?"
        r"(?P<stat>_SD|_N)?",
        column,
    )
    if m is None or m["f"] or m["stat"]:
        return None
    pi = 1 if m["pi"] else 0
    if m["layer"]:
        return (pi, 1, math.inf, int(m["layer"]), 0)
    if m["h"] is None:
        return (pi, 0, 1, 1, 1)
    r = 0 if m["r"] == "A" else int(m["r"])
    return (pi, 0, int(m["h"]), int(m["v"]), r)


def resolve_column(fmt: str, name: str, header: list[str]) -> tuple[str | None, list[str]]:
    """The column of ``header`` that the requested ``name`` picks (module docstring), and the
    other candidates it was chosen over.

    Parameters
    ----------
    fmt
        ``"ameriflux"`` or ``"fluxnet"``.
    name
        A column name, an FP-Standard variable (``"TA"``) or an invphys quantity
        (``"air_temperature"``).
    header
        The file's column names.

    Returns
    -------
    (column, others)
        ``column`` is ``None`` when nothing fits.

    Examples
    --------
    >>> h = ["TIMESTAMP_START", "TA_1_2_1", "TA_1_1_1", "TA_PI_F_1_1_1", "TA_1_1_1_SD"]
    >>> resolve_column("ameriflux", "TA", h)
    ('TA_1_1_1', ['TA_1_2_1'])
    >>> resolve_column("ameriflux", "TA_1_2_1", h)
    ('TA_1_2_1', [])
    >>> resolve_column("fluxnet", "air_temperature", ["TA_F", "TA_F_QC", "TA_ERA"])
    ('TA_F', [])
    """
    if name in header:
        return name, []
    variable = _BY_QUANTITY.get(name, name)
    if variable not in FLUX_VARIABLES:
        return None, []
    if fmt == "fluxnet":
        found = [c for c in (f"{variable}_F", f"{variable}_F_MDS", variable) if c in header]
        return (found[0], []) if found else (None, [])
    ranked = sorted((rank, c) for c in header if (rank := _ameriflux_rank(variable, c)) is not None)
    if not ranked:
        return None, []
    return ranked[0][1], [c for _, c in ranked[1:]]


def _standard_offset(timezone, first: pd.Timestamp) -> _dt.tzinfo:
    """The fixed standard-time offset of ``timezone`` (an IANA zone's, without its DST)."""
    if isinstance(timezone, _dt.timezone):
        return timezone
    naive = first.to_pydatetime()
    off = timezone.utcoffset(naive)
    dst = timezone.dst(naive) or _dt.timedelta(0)
    if off is None:  # pragma: no cover - every zone parse_timezone returns has an offset
        return _dt.UTC
    return _dt.timezone(off - dst)


def _stamps(df: pd.DataFrame, col: str, lines: np.ndarray, path: Path, key) -> pd.DatetimeIndex:
    """``YYYYMMDDHHMM`` texts → naive times; a bad one is an error naming its line."""
    s = df[col].astype(str).str.strip().str.removesuffix(".0")
    t = pd.to_datetime(s.where(s.str.fullmatch(r"\d{12}")), format=_STAMP, errors="coerce")
    bad = np.asarray(t.isna())
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise TimeError(
            "cannot parse timestamp",
            file=path,
            line=int(lines[i]),
            column=col,
            key=key,
            expected="YYYYMMDDHHMM (e.g. 201606011230), local standard time",
            found=repr(df[col].iloc[i]),
        )
    return pd.DatetimeIndex(t)


def _times(df, lines, path, key, timezone):
    """The records' UTC label times and intervals from TIMESTAMP_START and/or _END."""
    have = [c for c in ("TIMESTAMP_START", "TIMESTAMP_END") if c in df.columns]
    if not have:
        raise ColumnError(
            "no timestamp column",
            file=path,
            line=int(lines[0]) - 1,
            key=key,
            expected="TIMESTAMP_START and TIMESTAMP_END (YYYYMMDDHHMM, local standard time)",
            found=", ".join(list(df.columns)[:8]) + (", ..." if len(df.columns) > 8 else ""),
        )
    if timezone is None:
        raise TimeError(
            "flux-network times are local standard time, and no timezone is given",
            file=path,
            column=have[0],
            key=key,
            expected='the site\'s standard UTC offset: [site] timezone = "-07:00" (or an IANA '
            "name, of which the standard offset is used; the files have no daylight saving)",
            found="no [site] or log timezone",
            hint=None,
        )
    naive = {c: _stamps(df, c, lines, path, key) for c in have}
    tz = _standard_offset(timezone, cast(pd.Timestamp, naive[have[0]][0]))  # an element
    utc = {c: t.tz_localize(tz).tz_convert("UTC").as_unit("ns") for c, t in naive.items()}
    first = utc[have[0]]
    d = np.diff(first.asi8)
    if (d <= 0).any():
        i = int(np.flatnonzero(d <= 0)[0]) + 1
        raise TimeError(
            "timestamps not in increasing order" if d[i - 1] < 0 else "duplicate timestamp",
            file=path,
            line=int(lines[i]),
            column=have[0],
            key=key,
            expected=f"a time after line {int(lines[i - 1])}'s {df[have[0]].iloc[i - 1]}",
            found=repr(df[have[0]].iloc[i]),
        )
    if len(have) == 2:
        lo, hi = utc["TIMESTAMP_START"], utc["TIMESTAMP_END"]
        bad = hi.asi8 <= lo.asi8
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise TimeError(
                "TIMESTAMP_END not after TIMESTAMP_START",
                file=path,
                line=int(lines[i]),
                column="TIMESTAMP_END",
                key=key,
                expected="the end of the interval that starts at TIMESTAMP_START",
                found=f"{df['TIMESTAMP_START'].iloc[i]} to {df['TIMESTAMP_END'].iloc[i]}",
            )
        return lo, (lo.rename("time"), hi.rename("time"))
    label = "start" if have[0] == "TIMESTAMP_START" else "end"
    return first, record_intervals(first, label, path=path, lines=lines, key=key)


def read_flux_log(
    fmt: str,
    path: str | Path,
    columns: Mapping[str, ColumnRequest],
    *,
    timezone=None,
    key: str | None = None,
) -> LogTable:
    """Read an AmeriFlux BASE or FLUXNET half-hourly file (module docstring) in SI units.

    Parameters
    ----------
    fmt
        ``"ameriflux"`` or ``"fluxnet"``.
    path
        The CSV file.
    columns
        Output name → :class:`ColumnRequest`; its ``column`` is a column name, an FP-Standard
        variable or an invphys quantity (:func:`resolve_column`); ``unit`` must be ``None`` or
        the SI one (the standard fixes each variable's unit). An ``optional`` request whose
        variable the file lacks is left out.
    timezone
        The site's timezone (``tzinfo``): its standard offset turns the local standard
        times into UTC.
    key
        The run-file key of the log, for messages.

    Returns
    -------
    LogTable
        ``time`` is each record's interval start; ``intervals`` hold (start, end).

    Raises
    ------
    MissingFileError, LogError, ColumnError, TimeError, UnitError, PhysicalRangeError
        With the file, the line and what was expected and found.
    """
    path = Path(path)
    _check_file(path, "log file", key)
    df, lines = _read_csv_table(
        path, delimiter=",", decimal=".", comment="#", skip_lines=0, missing=(), key=key
    )
    time, intervals = _times(df, lines, path, key, timezone)
    header = list(df.columns)
    warnings: list[str] = []
    out = {}
    for name, req in columns.items():
        col, others = resolve_column(fmt, req.column, header)
        if col is None:
            if req.optional:
                continue
            raise _no_variable(fmt, req, header, path, int(lines[0]) - 1)
        if others:
            warnings.append(
                f"{path.name}: {req.key or name}: {req.column} read from {col} (of "
                f"{', '.join([col, *others])}); name a column to choose another"
            )
        v, w = _flux_values(df, col, req, path, lines)
        warnings += w
        out[name] = v
    return LogTable(path, time, out, lines, tuple(warnings), file_sha256(path), None, intervals)


def _no_variable(fmt, req: ColumnRequest, header, path, header_line) -> ColumnError:
    variable = _BY_QUANTITY.get(req.column, req.column)
    known = variable in FLUX_VARIABLES or req.column in header
    shown = [c for c in header if not c.startswith("TIMESTAMP")]
    return ColumnError(
        f"no {fmt} column for {req.column}" if known else "unknown flux-network variable",
        file=path,
        line=header_line,
        key=req.key,
        expected=(
            f"a column of {variable} (e.g. {variable}, {variable}_1_1_1"
            + (f", {variable}_F" if fmt == "fluxnet" else "")
            + ")"
            if known
            else "an FP-Standard variable (" + ", ".join(FLUX_VARIABLES) + ") or a column name"
        )
        + f"; the file has {', '.join(shown[:12])}"
        + (", ..." if len(shown) > 12 else ""),
        found="none" if known else repr(req.column),
        hint=did_you_mean(req.column, [*FLUX_VARIABLES, *header]),
    )


def _flux_values(df, col: str, req: ColumnRequest, path: Path, lines):
    """One column in SI units: -9999 and flagged (``COLUMN_QC`` ≠ 0) records NaN."""
    variable = _variable_of(col)
    q = QUANTITIES[req.quantity]
    si = SI_UNITS[q.kind]
    if variable is None or FLUX_VARIABLES[variable][0] != req.quantity:
        raise ColumnError(
            "column measures another quantity",
            file=path,
            column=col,
            key=req.key,
            expected=f"a column of {_BY_QUANTITY.get(req.quantity, req.quantity)} ({req.quantity})",
            found=f"{col}" + (f" ({FLUX_VARIABLES[variable][0]})" if variable else ""),
        )
    if req.unit is not None and get_unit(req.unit, q.kind, key=req.key).name != si:
        raise LogError(
            "flux-network columns are read in the units of the FP-Standard",
            file=path,
            key=req.key,
            expected=f'no unit, or unit = "{si}"',
            found=f'"{req.unit}"',
        )
    vals = _numeric(
        df[col],
        path=path,
        column=col,
        lines=lines,
        key=req.key,
        decimal=".",
        missing=(),
        row_word="line",
    )
    vals = np.where(np.isclose(vals, _MISSING), np.nan, vals)
    if f"{col}_QC" in df.columns:
        qc = _numeric(
            df[f"{col}_QC"],
            path=path,
            column=f"{col}_QC",
            lines=lines,
            key=req.key,
            decimal=".",
            missing=(),
            row_word="line",
        )
        vals = np.where(qc == 0, vals, np.nan)
    unit = get_unit(FLUX_VARIABLES[variable][1], q.kind)
    return check_range(
        unit.to_si(vals), req.quantity, unit, file=path, column=col, key=req.key, lines=lines
    )
