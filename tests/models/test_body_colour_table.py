"""The source paper's body-colour table (tests/reference_data) and per-region body colour
(eqs. 22–23) on a rendered, labelled image of measured spectra.

The scene: the 24 ColorChecker N Ohta reflectances, CIE test colour sample 14 ("leaf green",
a measured foliage spectrum: grass-like) and a smooth, slightly rising concrete-like grey
(0.20 at 380 nm to 0.32 at 780 nm), under CIE D65, seen by the NPL-measured Nikon 5100
(all shipped with colour-science). Each region's pixels are 0.6 m_b c_b + h c_s + noise with
m_b ~ U(0.2, 1), highlight strength h ~ U(0.01, 0.5) on 20 % of the pixels and noise
σ = 0.002; the truth is the rendered body colour.
"""

from pathlib import Path

import colour
import numpy as np
import pandas as pd
import pytest
from colour.quality import SDS_TCS

from invphys.models import colour as C

TABLE = Path(__file__).parents[1] / "reference_data" / "body_colour_paper_table.csv"
CAMERA = colour.MSDS_CAMERA_SENSITIVITIES["Nikon 5100 (NPL)"]
D65 = colour.SDS_ILLUMINANTS["D65"]


@pytest.fixture(scope="module")
def table():
    return pd.read_csv(TABLE, comment="#").set_index("surface")


def test_table_rows_are_unit_vectors_to_print_precision(table):
    norms = np.linalg.norm(table[["r", "g", "b"]].to_numpy(), axis=1)
    # printed to three decimals, but digits were lost in print: unit length to about 2 %
    assert np.all(np.abs(norms - 1.0) < 0.02), norms
    assert list(table.index) == list("ABCDEF")


def test_grass_surfaces_are_closer_to_each_other_than_to_concrete_or_brick(table):
    v = table[["r", "g", "b"]].to_numpy()
    ang = np.asarray(C.angular_error_deg(v[:, None, :], v[None, :, :]))
    idx = {s: i for i, s in enumerate(table.index)}
    grass = table.index[table["class"] == "grass"]
    others = table.index[table["class"].isin(["concrete", "brick"])]
    assert set(grass) == {"C", "E"} and set(others) == {"A", "B", "F"}
    ce = ang[idx["C"], idx["E"]]
    nearest_other = min(ang[idx[g], idx[o]] for g in grass for o in others)
    assert ce < nearest_other / 5, (ce, nearest_other)


def _concrete_like():
    wl = np.arange(380.0, 781.0, 5.0)
    return colour.SpectralDistribution(dict(zip(wl, 0.20 + 0.12 * (wl - 380) / 400, strict=True)))


def _labelled_scene(rng, fraction=0.20, m=400, noise=0.002):
    sds = [*colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"].values()]
    sds += [SDS_TCS["CIE 1995"]["TCS14"], _concrete_like()]
    cb = C.render_camera_rgb(sds, D65, CAMERA)
    cb = cb / np.linalg.norm(cb, axis=1, keepdims=True)
    cs = C.render_camera_rgb(None, D65, CAMERA)
    cs = cs / np.linalg.norm(cs)
    pix, lab = [], []
    for k, c in enumerate(cb):
        m_b = rng.uniform(0.2, 1.0, m)
        h = np.zeros(m)
        h[: int(fraction * m)] = rng.uniform(0.01, 0.5, int(fraction * m))
        pix.append(0.6 * m_b[:, None] * c + h[:, None] * cs + rng.normal(0, noise, (m, 3)))
        lab.append(np.full(m, k + 1))
    order = rng.permutation(len(cb) * m)  # the regions interleaved, as in an image
    return np.concatenate(pix)[order], np.concatenate(lab)[order], cb


def test_rendered_regions_recover_body_colour_within_half_a_degree():
    rng = np.random.default_rng(21)
    pix, lab, truth = _labelled_scene(rng)
    rows = pd.DataFrame(C.body_colour_regions(pix, lab))
    assert list(rows.columns) == list(C.BODY_COLOUR_COLUMNS)
    for method, worst_max in (("robust", 0.5), ("svd", None)):
        sub = rows[rows["method"] == method].set_index("region")
        got = sub[["r", "g", "b"]].to_numpy()
        err = np.asarray(C.angular_error_deg(got, truth[sub.index - 1]))
        print(f"{method}: median {np.median(err):.3f}°, worst {err.max():.3f}°")
        np.testing.assert_allclose(np.linalg.norm(got, axis=1), 1.0, rtol=1e-12)
        if worst_max is not None:
            assert err.max() <= worst_max
        else:  # the plain SVD is tilted by the highlights, and σ₂/σ₁ says so (the greys'
            # highlights lie along their body colour: no tilt, no σ₂)
            assert np.median(err) > 1.0
            assert (sub["ratio_21"][err > 1.0] > 0.02).all()
    # the checks: σ₃/σ₁ at the noise floor (the two-colour model holds)
    assert (rows["ratio_31"] < 0.02).all()
    # plausibility against the paper's table (white-balanced, as a camera's output): the
    # rendered grass-like surface is nearest a grass row, the concrete-like one a concrete row
    table = pd.read_csv(TABLE, comment="#").set_index("surface")
    rob = rows[rows["method"] == "robust"].set_index("region")
    white = C.render_camera_rgb(None, D65, CAMERA)
    for region, cls in ((25, "grass"), (26, "concrete")):
        wb = rob.loc[region, ["r", "g", "b"]].to_numpy(float) / white
        ang = np.asarray(C.angular_error_deg(wb, table[["r", "g", "b"]].to_numpy()))
        assert table["class"].iloc[int(np.argmin(ang))] == cls, (cls, ang)


def test_regions_clipped_rows_dropped_by_robust_and_counted():
    rng = np.random.default_rng(3)
    pix, lab, truth = _labelled_scene(rng, fraction=0.0, m=200)
    pix = pix.copy()
    sat = np.zeros(len(pix), bool)
    sat[:40] = True
    pix[:40] = 1.0  # clipped white
    rows = pd.DataFrame(C.body_colour_regions(pix, lab, saturated=sat))
    assert rows.groupby("method")["n_clipped"].sum().tolist() == [40, 40]
    rob = rows[rows["method"] == "robust"].set_index("region")
    err = np.asarray(C.angular_error_deg(rob[["r", "g", "b"]].to_numpy(), truth[rob.index - 1]))
    assert err.max() < 0.2
    assert rows["flags"].str.contains(C.FLAG_CLIPPED).sum() >= 1
    few = C.body_colour_regions(pix[:2], np.array([5, 5]))
    assert few[0]["flags"] == "too few pixels" and np.isnan(few[0]["r"])
