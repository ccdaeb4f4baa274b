"""Per-pixel and per-region colour fits: recovery of known maps from rendered image stacks.

The stacks are rendered with the forward model (Ward BRDF, sun + isotropic sky) from known
maps of ρ_d (band reflectances), ρ_s and σ on two surfaces seen by one pinhole camera: a
planar one (one normal; the highlight sweeps across it as the sun moves) and a curved one
(a normal map: each column's normal the sun-camera bisector of its own frame, tilted ±4°
along the rows). Gaussian noise of known σ is added, highlights above full scale are clipped
(saturated frames), and a patch of pixels is in shadow (dark). The checks are statistical
(interval coverage), by physics (the √N gain of a shared fit) and by counts.
"""

import numpy as np
import pytest

from invphys.fit import FitStatus, Param, fit_colour_pixels
from invphys.fit._colour import render_colour_stack
from invphys.models.reflectance import sun_direction
from invphys.scene import pinhole_to_viewer

ILLUM = (0.0025, 0.0025, 0.0023)
SIGMA = 0.004
NAMES = ("reflectance_r", "reflectance_g", "reflectance_b", "specular_reflectance", "roughness")


def _params(brdf="ward"):
    p = {k: Param(0.3, 0.005, 0.995) for k in NAMES[:3]}
    if brdf != "lambert":
        p["specular_reflectance"] = Param(0.05, 1e-4, 0.5)
    if brdf == "ward":
        p["roughness"] = Param(0.15, 0.02, 0.5)
    if brdf == "phong":
        p["shininess"] = Param(20.0, 1.0, 2000.0)
    return p


def _scene(ny=16, nx=32, n=30):
    zen = np.radians(np.linspace(65, 30, n))
    az = np.radians(np.linspace(110, 190, n))
    to_sun = np.asarray(sun_direction(zen, az))
    view = pinhole_to_viewer((ny, nx), np.radians(45.0), np.radians(330.0), focal_length=200.0)
    # the bisector of sun and camera at each frame (for the centre pixel)
    h = to_sun + view[ny // 2, nx // 2]
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    normal = np.zeros((ny, nx, 3))
    normal[:, : nx // 2] = h[n // 2]  # planar
    cols = np.linspace(3, n - 4, nx - nx // 2).round().astype(int)
    off = np.radians(np.linspace(-4, 4, ny))
    for j, k in enumerate(cols):  # curved
        e = np.cross(h[k], [0.0, 0.0, 1.0])
        e /= np.linalg.norm(e)
        normal[:, nx // 2 + j] = np.cos(off)[:, None] * h[k] + np.sin(off)[:, None] * e
    labels = np.ones((ny, nx), np.int64)
    labels[ny // 2 :, : nx // 2] = 2
    labels[:, nx // 2 :] = 3
    labels[ny // 2 :, nx // 2 :] = 4
    return dict(
        to_sun=to_sun,
        direct_normal=np.linspace(650.0, 850.0, n),
        diffuse=np.linspace(120.0, 90.0, n),
        normal=normal,
        to_viewer=view,
    ), labels


TRUTH = {  # per region 1-4
    "reflectance_r": (0.45, 0.20, 0.35, 0.60),
    "reflectance_g": (0.40, 0.35, 0.30, 0.55),
    "reflectance_b": (0.30, 0.10, 0.25, 0.45),
    "specular_reflectance": (0.05, 0.08, 0.04, 0.06),
    "roughness": (0.10, 0.18, 0.14, 0.22),
}


@pytest.fixture(scope="module")
def fitted():
    geo, labels = _scene()
    truth = {k: np.asarray(v)[labels - 1] for k, v in TRUTH.items()}
    img = render_colour_stack(truth, illuminant_colour=ILLUM, **geo)
    rng = np.random.default_rng(2026)
    obs = img + rng.normal(0.0, SIGMA, img.shape)
    saturated = np.any(obs >= 1.0, axis=-1)
    obs = np.clip(obs, None, 1.0)
    obs[:, :2, :3] = rng.normal(0.0, SIGMA / 4, (obs.shape[0], 2, 3, 3))  # a shadowed patch
    saturated[:, :2, :3] = False
    maps = fit_colour_pixels(
        obs,
        params=_params(),
        illuminant_colour=ILLUM,
        saturated=saturated,
        dark_level=0.01,
        sigma=SIGMA,
        labels=labels,
        chunk_size=256,
        **geo,
    )
    return maps, truth, labels, saturated


@pytest.mark.slow
def test_per_pixel_90_percent_intervals_cover_85_to_95_percent(fitted):
    maps, truth, _, _ = fitted
    m = maps.maps
    ok = np.isin(m.status, (FitStatus.OK, FitStatus.SATURATED))
    assert ok.sum() > 0.9 * (ok.size - 6)  # all but the shadowed patch converge
    inside = []
    for k in NAMES:
        z = (m.values[k] - truth[k]) / m.stderr[k]
        inside.append(np.abs(z[ok]) < 1.6449)
        print(
            f"{k}: coverage {inside[-1].mean():.3f}, median stderr {np.median(m.stderr[k][ok]):.2g}"
        )
    cover = np.mean(np.concatenate(inside))
    print(f"all five parameters: 90 % intervals cover {cover:.3f} of {ok.sum()} pixels")
    assert 0.85 <= cover <= 0.95
    for cov in inside:  # no parameter badly off on its own
        assert 0.80 <= cov.mean() <= 0.97


@pytest.mark.slow
def test_region_fit_is_tighter_than_pixels_and_recovers_truth(fitted):
    maps, truth, labels, _ = fitted
    r = maps.regions
    assert r is not None and r.labels.tolist() == [1, 2, 3, 4]
    assert np.all(r.status == FitStatus.OK)
    m = maps.maps
    ok = np.isin(m.status, (FitStatus.OK, FitStatus.SATURATED))
    for j, lab in enumerate(r.labels):
        for k in NAMES:
            z = (r.values[k][j] - TRUTH[k][j]) / r.stderr[k][j]
            assert abs(z) < 4.0, (lab, k, r.values[k][j], TRUTH[k][j], r.stderr[k][j])
        px = np.median(m.stderr["roughness"][ok & (labels == lab)])
        ratio = px / r.stderr["roughness"][j]
        print(f"region {lab}: σ {r.values['roughness'][j]:.4f} ± {r.stderr['roughness'][j]:.2g}"
              f" (truth {TRUTH['roughness'][j]}); median per-pixel stderr {px:.2g}: {ratio:.0f}×")  # fmt: skip
        assert ratio >= 5.0


@pytest.mark.slow
def test_saturated_and_dark_pixels_are_reported(fitted):
    maps, _, _, saturated = fitted
    m = maps.maps
    n_sat = saturated.sum(axis=0)
    np.testing.assert_array_equal(m.n_saturated, n_sat)
    assert (n_sat > 0).sum() > 10  # the rendering has clipped highlights
    # a pixel with saturated frames never reads plain OK: SATURATED when it converged
    assert not np.any(m.status[m.n_saturated > 0] == FitStatus.OK)
    assert np.sum(m.status == FitStatus.SATURATED) > 10
    # the shadowed patch: every frame dark, not fitted, counted
    assert np.all(maps.n_dark[:2, :3] == 30) and np.all(maps.n_dark[2:] == 0)
    assert np.all(m.status[:2, :3] == FitStatus.NAN_DATA)
    assert maps.counts()["DARK"] == 6
    ds = maps.to_dataset()
    assert {"n_dark", "region_roughness", "region_roughness_stderr"} <= set(ds.variables)
    assert ds.attrs["brdf"] == "ward"


@pytest.mark.slow
def test_lambert_and_phong_brdfs_recover_their_parameters():
    rng = np.random.default_rng(5)
    geo, _ = _scene(ny=4, nx=8, n=20)
    for brdf, extra in (
        ("lambert", {}),
        ("phong", {"specular_reflectance": 0.06, "shininess": 40.0}),
    ):
        truth = {"reflectance_r": 0.5, "reflectance_g": 0.3, "reflectance_b": 0.2, **extra}
        img = render_colour_stack(truth, brdf=brdf, illuminant_colour=ILLUM, **geo)
        obs = img + rng.normal(0.0, SIGMA, img.shape)
        maps = fit_colour_pixels(
            np.clip(obs, None, 0.999), params=_params(brdf), brdf=brdf, illuminant_colour=ILLUM,
            sigma=SIGMA, chunk_size=32, **geo,
        )  # fmt: skip
        m = maps.maps
        assert set(m.free) == set(truth)
        ok = m.status == FitStatus.OK
        assert ok.mean() > 0.9
        for k, v in truth.items():
            z = (m.values[k][ok] - v) / m.stderr[k][ok]
            assert np.mean(np.abs(z) < 3.0) > 0.9, (brdf, k)


def test_pinhole_rays_against_the_angle_from_the_axis():
    f = 120.0
    v = pinhole_to_viewer((9, 13), np.radians(30.0), np.radians(200.0), focal_length=f, roll=0.3)
    axis = np.asarray(sun_direction(np.radians(30.0), np.radians(200.0)))
    np.testing.assert_allclose(v[4, 6], axis, atol=1e-12)  # the principal point
    jj, ii = np.meshgrid(np.arange(13) - 6.0, np.arange(9) - 4.0)
    expected = np.arctan(np.hypot(jj, ii) / f)  # the pinhole's off-axis angle
    got = np.arccos(np.clip(v @ axis, -1, 1))
    np.testing.assert_allclose(got, expected, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(v, axis=-1), 1.0, atol=1e-12)
    # a camera looking north: pixels right of centre see points to the east
    north = pinhole_to_viewer((3, 3), np.radians(90.0), np.radians(180.0), focal_length=1.0)
    assert north[1, 2, 0] < 0 < north[1, 0, 0]
