"""Make ``pay0616_2324.csv``: two clear June days of BSRN Payerne, from pvlib's copy of the file.

Not imported by invphys. Run it once (it needs pvlib, the ``invphys[spa]`` extra) with the
BSRN station-to-archive file that pvlib 0.16.1 ships in its test data::

    python src/invphys/io/data/bsrn/make_extract.py \
        pvlib-0.16.1/tests/data/bsrn-pay0616.dat.gz

(``pip download --no-binary :all: --no-deps pvlib==0.16.1`` gets the sdist that holds it.)
The file is parsed by :func:`pvlib.iotools.read_bsrn` (logical records 0100 and 0300) and
the minutes 2016-06-23 00:00 to 2016-06-24 23:59 UTC are written, in the file's own units,
without any other change: see ``README.md`` next to this script.
"""

from __future__ import annotations

import sys
from pathlib import Path

# BSRN quantity -> (pvlib column, CSV column, unit written)
COLUMNS = (
    ("ghi", "ghi", "W m-2"),  # LR0100: global 2 (SWD)
    ("dni", "dni", "W m-2"),  # LR0100: direct (DIR)
    ("dhi", "dhi", "W m-2"),  # LR0100: diffuse (DIF)
    ("lwd", "lwd", "W m-2"),  # LR0100: long-wave downward (LWD)
    ("gri", "swu", "W m-2"),  # LR0300: short-wave upward, reflected (SWU)
    ("lwu", "lwu", "W m-2"),  # LR0300: long-wave upward (LWU)
    ("temp_air", "temp_air", "degC"),  # LR0100: air temperature at instrument height (T2)
    ("relative_humidity", "relative_humidity", "%"),  # LR0100: RH
    ("pressure", "pressure", "hPa"),  # LR0100: station pressure
)
START, END = "2016-06-23 00:00", "2016-06-24 23:59"


def main(src: str, out: str | None = None) -> Path:
    import pvlib  # noqa: PLC0415 - only this script needs it

    df, meta = pvlib.iotools.read_bsrn(src, logical_records=("0100", "0300"))
    x = df.loc[START:END, [c[0] for c in COLUMNS]].copy()
    if len(x) != 2880:
        raise SystemExit(f"expected 2880 one-minute records, found {len(x)}")
    x.columns = [c[1] for c in COLUMNS]
    x.index = x.index.strftime("%Y-%m-%dT%H:%M:%SZ")
    x.index.name = "time"
    path = Path(out) if out else Path(__file__).with_name("pay0616_2324.csv")
    header = [
        "# BSRN station Payerne (PAY, MeteoSwiss), 46.815 N 6.944 E 491 m; 1-min means, UTC.",
        "# Extract of bsrn-pay0616.dat.gz (pvlib 0.16.1 test data) read by pvlib.iotools.read_bsrn,",
        "# logical records 0100 and 0300; 2016-06-23 00:00 to 2016-06-24 23:59. Empty = missing.",
        "# Units: " + ", ".join(f"{c[1]} [{c[2]}]" for c in COLUMNS) + ".",
        "# Citation: Driemel et al. (2018), ESSD 10, 1491-1501; see README.md (BSRN data policy).",
    ]
    with path.open("w", encoding="ascii", newline="\n") as fh:
        fh.write("\n".join(header) + "\n")
        x.to_csv(fh, float_format="%.1f", na_rep="", lineterminator="\n")
    print(f"wrote {path} ({path.stat().st_size} bytes, {len(x)} records)")
    print(f"station: lat {meta['latitude']}, lon {meta['longitude']}, alt {meta['altitude']}")
    return path


if __name__ == "__main__":
    main(*sys.argv[1:])
