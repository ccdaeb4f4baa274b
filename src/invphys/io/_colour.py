"""Colour image stacks: ``(time, y, x, channel)`` in NetCDF, NPZ or HDF5, or a folder of
timestamped PNG/TIFF frames (:func:`read_colour_stack`); decoded to linear RGB at full scale 1
with the saturated (clipped) frames marked."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd

from ..internal._errors import InputError, MissingFileError, TimeError
from ._video import VIDEO_SUFFIXES, _as_utc, _check_size, _err

__all__ = ["COLOUR_ENCODINGS", "ColourStack", "read_colour_stack"]

#: ``encoding`` choices: the values as stored (RAW-derived linear) or sRGB-encoded.
COLOUR_ENCODINGS = ("linear", "srgb")
IMAGE_SUFFIXES = (".png", ".tif", ".tiff")
#: EXIF tags: DateTimeOriginal, OffsetTimeOriginal (in the Exif IFD 0x8769).
_EXIF_IFD, _DATETIME_ORIGINAL, _OFFSET_ORIGINAL, _DATETIME = 0x8769, 36867, 36881, 306


@dataclasses.dataclass(frozen=True)
class ColourStack:
    """A colour image stack, decoded.

    Attributes
    ----------
    path
        The file or folder it came from.
    time
        UTC ``DatetimeIndex`` of the frames (length n).
    values
        ``(n, ny, nx, 3)`` float64 linear RGB at full scale 1:
        ``(raw − black_level)/(white_level − black_level)``, then decoded when sRGB. [–]
    saturated
        ``(n, ny, nx)`` bool: a channel of the raw value at or above the saturation level.
    raw_dtype
        The stored values' dtype (``uint8``, ``uint16``, ``float32``, ...).
    """

    path: Path
    time: pd.DatetimeIndex
    values: np.ndarray
    saturated: np.ndarray
    raw_dtype: str

    @property
    def shape(self) -> tuple[int, int, int, int]:
        """``(n_frames, ny, nx, 3)``."""
        return tuple(self.values.shape)  # type: ignore[return-value]


# ------------------------------------------------------------------------- stack files
def _stack_array(path, raw, dims) -> np.ndarray:
    v = np.asarray(raw)
    if v.ndim != 4 or v.shape[-1] != 3:
        raise _err(
            path,
            "",
            key="observation",
            expected="a 4-D array (time, y, x, channel) with 3 channels (R, G, B)",
            found=f"shape {v.shape}" + (f", dimensions {dims}" if dims else ""),
        )
    if v.dtype.kind not in "fiu":
        raise _err(path, "", key="observation", expected="numbers", found=f"dtype {v.dtype}")
    return v


def _read_stack_file(path: Path, fmt: str):
    if fmt == "netcdf":
        import xarray as xr  # noqa: PLC0415

        try:
            ds = xr.open_dataset(path, decode_times=True, mask_and_scale=False)
        except Exception as e:  # noqa: BLE001 - any reader failure is bad input
            raise _err(
                path, "", expected="a NetCDF file", found=f"{type(e).__name__}: {e}"
            ) from None
        with ds:
            if "observation" not in ds.variables or "time" not in ds.coords:
                raise _err(
                    path,
                    "missing variable",
                    key="observation",
                    expected="a variable 'observation' (time, y, x, channel) and a time coordinate",
                    found=f"variables {sorted(map(str, ds.variables))}",
                )
            da = ds["observation"]
            _check_size(path, da.size)
            return ds["time"].values, _stack_array(path, da.values, tuple(da.dims))
    if fmt == "npz":
        with open(path, "rb") as fh:
            try:
                z = np.load(fh, allow_pickle=False)
                arrays = {k: z[k] for k in ("observation", "time") if k in z.files}
            except Exception as e:  # noqa: BLE001
                raise _err(
                    path, "", expected="an NPZ file", found=f"{type(e).__name__}: {e}"
                ) from None
    else:
        import h5py  # noqa: PLC0415

        try:
            with h5py.File(path, "r") as f:
                arrays = {k: f[k][()] for k in ("observation", "time") if k in f}  # pyright: ignore
        except Exception as e:  # noqa: BLE001
            raise _err(
                path, "", expected="an HDF5 file", found=f"{type(e).__name__}: {e}"
            ) from None
    for k in ("observation", "time"):
        if k not in arrays:
            raise _err(
                path, "missing array", key=k, expected="'observation' (time, y, x, channel), 'time'"
            )
    return arrays["time"], _stack_array(path, arrays["observation"], None)


# ------------------------------------------------------------------------- image folders
def _png_bit_depth(path: Path) -> int:
    with open(path, "rb") as fh:
        head = fh.read(26)
    return head[24] if head[:8] == b"\x89PNG\r\n\x1a\n" and len(head) >= 25 else 8


def _read_image(path: Path) -> np.ndarray:
    if path.suffix.lower() in (".tif", ".tiff"):
        import tifffile  # noqa: PLC0415

        try:
            a = np.asarray(tifffile.imread(path))
        except Exception as e:  # noqa: BLE001
            raise _err(
                path, "", expected="a TIFF image", found=f"{type(e).__name__}: {e}"
            ) from None
    else:
        from PIL import Image  # noqa: PLC0415

        if _png_bit_depth(path) == 16:
            return _rgb_only(path, _read_png16(path))
        try:
            with Image.open(path) as im:
                a = np.asarray(im.convert("RGB") if im.mode in ("P", "RGBA", "L") else im)
        except Exception as e:  # noqa: BLE001
            raise _err(path, "", expected="a PNG image", found=f"{type(e).__name__}: {e}") from None
    return _rgb_only(path, a)


def _rgb_only(path: Path, a: np.ndarray) -> np.ndarray:
    if a.ndim == 3 and a.shape[-1] == 4:
        a = a[..., :3]
    if a.ndim != 3 or a.shape[-1] != 3:
        raise _err(path, "", expected="an RGB image (y, x, 3)", found=f"shape {a.shape}")
    return a


def _read_png16(path: Path) -> np.ndarray:
    """A 16-bit PNG at full depth, by pypng (Pillow reads 16-bit colour PNG as 8-bit)."""
    import png  # noqa: PLC0415

    try:
        with open(path, "rb") as fh:
            width, height, rows, info = png.Reader(file=fh).asDirect()
            a = np.vstack([np.asarray(r, dtype=np.uint16) for r in rows])
    except Exception as e:  # noqa: BLE001 - pypng raises its own FormatError and others
        raise _err(path, "", expected="a PNG image", found=f"{type(e).__name__}: {e}") from None
    return a.reshape(height, width, int(info["planes"]))


def _exif_time(path: Path):
    from PIL import Image  # noqa: PLC0415

    try:
        with Image.open(path) as im:
            exif = im.getexif()
            sub = exif.get_ifd(_EXIF_IFD)
    except Exception:  # noqa: BLE001 - no EXIF: the caller reports the missing time
        return None
    stamp = sub.get(_DATETIME_ORIGINAL) or exif.get(_DATETIME)
    offset = sub.get(_OFFSET_ORIGINAL)
    if not stamp or not offset:
        return None
    try:
        return pd.Timestamp(f"{str(stamp).replace(':', '-', 2).replace(' ', 'T')}{offset}")
    except ValueError:
        return None


def _sidecar_times(csv: Path, files: list[Path]) -> list:
    try:
        df = pd.read_csv(csv, dtype=str)
    except Exception as e:  # noqa: BLE001
        raise _err(csv, "", expected="a CSV file", found=f"{type(e).__name__}: {e}") from None
    if not {"file", "time"} <= set(df.columns):
        raise _err(csv, "", expected="columns file, time", found=f"columns {list(df.columns)}")
    by = dict(zip(df["file"].str.strip(), df["time"].str.strip(), strict=True))
    missing = [f.name for f in files if f.name not in by]
    if missing:
        raise _err(
            csv, "", key="file", expected="one row per frame", found=f"no row for {missing[0]}"
        )
    out = []
    for i, f in enumerate(files):
        try:
            t = pd.Timestamp(by[f.name])
        except ValueError as e:
            raise TimeError("", file=str(csv), line=i + 2, key="time", found=str(e)) from None
        if t.tzinfo is None:
            raise TimeError(
                "",
                file=str(csv),
                key="time",
                expected="ISO-8601 times with a UTC offset (e.g. 2016-06-01T10:00:00Z)",
                found=f"naive time {by[f.name]!r} for {f.name}",
            )
        out.append(t)
    return out


def _read_folder(path: Path, times: Path | None):
    files = sorted(p for p in path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if not files:
        raise _err(path, "no frames", expected=f"image files ending in {', '.join(IMAGE_SUFFIXES)}")
    csv = times if times is not None else path / "times.csv"
    if csv.exists():
        stamps = _sidecar_times(csv, files)
    else:
        stamps = [_exif_time(f) for f in files]
        if any(s is None for s in stamps):
            bad = files[[s is None for s in stamps].index(True)]
            raise TimeError(
                "no frame time",
                file=str(bad),
                expected=f"EXIF DateTimeOriginal with OffsetTimeOriginal, or a sidecar {csv} "
                "with columns file, time",
            )
    first = _read_image(files[0])
    _check_size(path, first.size * len(files))
    frames = [first]
    for f in files[1:]:
        a = _read_image(f)
        if a.shape != first.shape or a.dtype != first.dtype:
            raise _err(
                f, "", expected=f"frames like the first: {first.shape} {first.dtype}",
                found=f"{a.shape} {a.dtype}",
            )  # fmt: skip
        frames.append(a)
    t = pd.DatetimeIndex([pd.Timestamp(s).tz_convert("UTC") for s in stamps])
    return t, np.stack(frames)


def read_colour_stack(
    path: str | Path,
    *,
    times: str | Path | None = None,
    encoding: str = "linear",
    black_level: float = 0.0,
    white_level: float | None = None,
    saturation: float | None = None,
) -> ColourStack:
    """Read a colour image stack and decode it to linear RGB at full scale 1.

    Parameters
    ----------
    path
        ``.nc`` (variable ``observation`` with dimensions ``(time, y, x, channel)``, a CF
        ``time`` coordinate), ``.npz``/``.h5`` (``observation`` and ``time``: ISO-8601 with
        an offset, or datetime64 = UTC), or a folder of PNG (8/16-bit) / TIFF (8/16-bit, float)
        frames in name order, each frame's time from the sidecar CSV (``times``; default
        ``FOLDER/times.csv``, columns ``file, time``) or the EXIF DateTimeOriginal with
        OffsetTimeOriginal.
    times
        The sidecar CSV of a folder.
    encoding
        ``"linear"`` (RAW-derived values, used as they are) or ``"srgb"`` (decoded with
        :func:`invphys.models.colour.linearise`, colour-science's IEC 61966-2-1 decoding).
    black_level, white_level
        The raw values of black and of full scale (default: the integer type's maximum,
        1 for floats). [raw units]
    saturation
        Raw level at or above which a channel is clipped (default ``white_level``); those
        pixels' frames are marked in ``saturated``. [raw units]

    Raises
    ------
    InputError
        Naming the file (or frame) and what was wrong.
    """
    from ..models.colour import linearise  # noqa: PLC0415

    path = Path(path)
    if not path.exists():
        raise MissingFileError("no such file", file=str(path), expected="a colour stack")
    if encoding not in COLOUR_ENCODINGS:
        raise ValueError(f"encoding must be one of {COLOUR_ENCODINGS}; got {encoding!r}")
    if path.is_dir():
        time, raw = _read_folder(path, None if times is None else Path(times))
    else:
        fmt = VIDEO_SUFFIXES.get(path.suffix.lower())
        if fmt is None:
            raise _err(
                path,
                "unknown colour stack format",
                expected=f"a folder of frames or a file ending in {', '.join(VIDEO_SUFFIXES)}",
                found=repr(path.suffix),
            )
        t_raw, raw = _read_stack_file(path, fmt)
        time = _as_utc(t_raw, path)
    if len(time) != raw.shape[0]:
        raise _err(path, "", key="time", expected=f"{raw.shape[0]} times", found=f"{len(time)}")
    if len(time) > 1 and not (pd.TimedeltaIndex(time[1:] - time[:-1]).total_seconds() > 0).all():
        raise TimeError("", file=str(path), key="time", expected="strictly increasing times")
    white = float(np.iinfo(raw.dtype).max if raw.dtype.kind in "iu" else 1.0)
    white = white if white_level is None else float(white_level)
    if not white > black_level:
        raise InputError(
            "", file=str(path), key="white_level", expected=f"> black_level ({black_level:g})"
        )
    clip = white if saturation is None else float(saturation)
    saturated = np.any(raw >= clip, axis=-1)
    values = (raw.astype(np.float64) - float(black_level)) / (white - float(black_level))
    if encoding == "srgb":
        finite = np.isfinite(values)
        values = np.where(finite, linearise(np.clip(np.where(finite, values, 0), 0, 1)), np.nan)
    values.setflags(write=False)
    saturated.setflags(write=False)
    return ColourStack(path, time, values, saturated, str(raw.dtype))
