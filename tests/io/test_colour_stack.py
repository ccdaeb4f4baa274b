"""Colour image stacks: the same frames through every format, levels, sRGB, times, errors.

The reference decoding is colour-science's own sRGB EOTF inverse (``colour.models.eotf_inverse_sRGB``
is the encoder; decoding checked against the IEC 61966-2-1 formula written out here).
"""

import numpy as np
import pandas as pd
import pytest
import tifffile
import xarray as xr
from PIL import Image

from invphys.internal._errors import InputError, TimeError
from invphys.io import read_colour_stack

TIMES = pd.date_range("2016-06-01T10:00Z", periods=3, freq="10min")
ISO = np.array([t.strftime("%Y-%m-%dT%H:%M:%SZ") for t in TIMES])


def _srgb_decode(v):
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)


@pytest.fixture(scope="module")
def frames():
    rng = np.random.default_rng(0)
    return rng.integers(0, 256, (3, 4, 5, 3)).astype(np.uint8)


def test_npz_nc_h5_and_png_folder_agree(tmp_path, frames):
    import h5py

    np.savez(tmp_path / "s.npz", observation=frames, time=ISO)
    xr.Dataset(
        {"observation": (("time", "y", "x", "channel"), frames)},
        coords={"time": TIMES.tz_convert(None)},
    ).to_netcdf(tmp_path / "s.nc")
    with h5py.File(tmp_path / "s.h5", "w") as f:
        f["observation"] = frames
        f["time"] = ISO.astype("S")
    folder = tmp_path / "frames"
    folder.mkdir()
    for i, fr in enumerate(frames):
        Image.fromarray(fr).save(folder / f"f{i:03d}.png")
    pd.DataFrame({"file": [f"f{i:03d}.png" for i in range(3)], "time": ISO}).to_csv(
        folder / "times.csv", index=False
    )
    ref = _srgb_decode(frames / 255.0)
    for p in ("s.npz", "s.nc", "s.h5", "frames"):
        st = read_colour_stack(tmp_path / p, encoding="srgb")
        assert st.shape == (3, 4, 5, 3) and st.raw_dtype == "uint8", p
        np.testing.assert_allclose(st.values, ref, atol=1e-12, err_msg=p)
        assert (st.time == TIMES).all(), p
        np.testing.assert_array_equal(st.saturated, np.any(frames == 255, axis=-1))


def test_16_bit_tiff_black_level_and_saturation(tmp_path):
    folder = tmp_path / "tiff"
    folder.mkdir()
    raw = np.full((2, 3, 4, 3), 2048, np.uint16)
    raw[0, 0, 0] = [60000, 100, 2048]  # clipped red
    raw[1, 1, 1] = [256, 256, 256]  # black
    for i, fr in enumerate(raw):
        tifffile.imwrite(folder / f"{i}.tif", fr, photometric="rgb")
    pd.DataFrame({"file": ["0.tif", "1.tif"], "time": ISO[:2]}).to_csv(
        folder / "times.csv", index=False
    )
    st = read_colour_stack(folder, black_level=256, white_level=60000.0, saturation=59000)
    assert st.raw_dtype == "uint16"
    np.testing.assert_allclose(st.values[1, 1, 1], 0.0)
    np.testing.assert_allclose(st.values[0, 2, 3], (2048 - 256) / (60000 - 256))
    assert st.saturated.sum() == 1 and st.saturated[0, 0, 0]


def test_exif_times_and_missing_times(tmp_path, frames):
    folder = tmp_path / "exif"
    folder.mkdir()
    for i, fr in enumerate(frames):
        im = Image.fromarray(fr)
        exif = Image.Exif()
        local = TIMES[i].tz_convert("Europe/Zurich")  # summer time: +02:00
        exif[0x8769] = {36867: local.strftime("%Y:%m:%d %H:%M:%S"), 36881: "+02:00"}
        im.save(folder / f"{i}.tif", exif=exif.tobytes())
    st = read_colour_stack(folder)
    assert (st.time == TIMES).all()
    np.testing.assert_allclose(st.values, frames / 255.0)
    bare = tmp_path / "bare"
    bare.mkdir()
    Image.fromarray(frames[0]).save(bare / "a.png")
    with pytest.raises(TimeError, match="a.png.*EXIF DateTimeOriginal"):
        read_colour_stack(bare)


def test_bad_stacks_name_the_file(tmp_path, frames):
    np.savez(tmp_path / "grey.npz", observation=frames[..., 0], time=ISO)
    with pytest.raises(InputError, match=r"grey\.npz.*\(time, y, x, channel\)"):
        read_colour_stack(tmp_path / "grey.npz")
    np.savez(tmp_path / "naive.npz", observation=frames, time=ISO.astype("U19"))
    with pytest.raises(TimeError, match="naive"):
        read_colour_stack(tmp_path / "naive.npz")
    folder = tmp_path / "mixed"
    folder.mkdir()
    Image.fromarray(frames[0]).save(folder / "a.png")
    Image.fromarray(frames[0][:2]).save(folder / "b.png")
    pd.DataFrame({"file": ["a.png", "b.png"], "time": ISO[:2]}).to_csv(folder / "times.csv")
    with pytest.raises(InputError, match=r"b\.png.*frames like the first"):
        read_colour_stack(folder)
    np.savez(tmp_path / "ok.npz", observation=frames, time=ISO)
    with pytest.raises(InputError, match="white_level"):  # 8-bit full scale 255 < black
        read_colour_stack(tmp_path / "ok.npz", black_level=300.0)


def test_16_bit_png_is_read_at_full_depth(tmp_path):
    """A 16-bit RGB(A) PNG (written by pypng) reads as the same uint16 frames as a TIFF."""
    import png

    rng = np.random.default_rng(3)
    raw = rng.integers(0, 65536, size=(2, 3, 4, 3), dtype=np.uint16)
    pngs, tiffs = tmp_path / "png", tmp_path / "tif"
    pngs.mkdir()
    tiffs.mkdir()
    for i, fr in enumerate(raw):
        rgba = np.concatenate([fr, np.full(fr.shape[:2] + (1,), 65535, np.uint16)], axis=-1)
        writer = png.Writer(width=4, height=3, bitdepth=16, greyscale=False, alpha=i == 1)
        with open(pngs / f"{i}.png", "wb") as fh:
            writer.write(fh, (rgba if i == 1 else fr).reshape(3, -1).tolist())
        tifffile.imwrite(tiffs / f"{i}.tif", fr, photometric="rgb")
    for folder, ext in ((pngs, "png"), (tiffs, "tif")):
        pd.DataFrame({"file": [f"0.{ext}", f"1.{ext}"], "time": ISO[:2]}).to_csv(
            folder / "times.csv", index=False
        )
    a, b = read_colour_stack(pngs), read_colour_stack(tiffs)
    assert a.raw_dtype == b.raw_dtype == "uint16"
    np.testing.assert_array_equal(a.values, b.values)
    np.testing.assert_allclose(a.values[0, 1, 2], raw[0, 1, 2] / 65535.0)
