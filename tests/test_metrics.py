"""Metrics on cases with a known answer."""

import numpy as np
import pytest
import scipy.ndimage as ndi

from aliasing.camera import Camera
from aliasing.geometry import checker_plane
from aliasing.metrics import aliasing_error, blur, flicker, moire_energy, psnr, resolvable_mask, rmse, ssim, undersampled_mask, delta_e
from aliasing.raster import rasterize
from aliasing.reference import reference_image
from aliasing.render import shade
from aliasing.texture import checkerboard


@pytest.fixture(scope="module")
def plane():
    cam = Camera(width=128, height=128, fov_y=60)
    mesh = checker_plane(cam, size=40.0, repeats=20.0, distance=4.0, obliquity=75.0)
    f = rasterize(mesh, cam)
    tex = checkerboard(256, 16)
    ref = reference_image(f, [mesh], cam, [tex], (0, 0, 0))
    under = undersampled_mask(f.duv, (16, 16), f.mask)
    resolv = resolvable_mask(f.duv, (16, 16), f.mask)
    assert under.sum() > 500 and resolv.sum() > 500
    return cam, mesh, f, tex, ref, under, resolv


def test_a_frame_equal_to_the_reference_has_no_error(plane):
    _, _, f, _, ref, under, resolv = plane
    assert aliasing_error(ref, ref, under) == 0.0
    assert blur(ref, ref, resolv) == 0.0
    assert moire_energy(ref, ref, f.mask) == 0.0
    assert rmse(ref, ref, f.mask) == 0.0 and psnr(ref, ref) == np.inf and ssim(ref, ref) == pytest.approx(1.0)
    assert delta_e(ref, ref, f.mask) == 0.0


def test_gaussian_blur_raises_blur_monotonically_with_little_aliasing_error(plane):
    _, _, f, _, ref, under, resolv = plane
    values = []
    m = f.mask.astype(float)[..., None]
    for sigma in (0.5, 1.0, 2.0, 4.0):
        # normalised (masked) Gaussian: the surface blurred without the background leaking in
        b = ndi.gaussian_filter(ref * m, (sigma, sigma, 0)) / np.maximum(ndi.gaussian_filter(m, (sigma, sigma, 0)), 1e-12)
        values.append((blur(b, ref, resolv), aliasing_error(b, ref, under), moire_energy(b, ref, f.mask)))
    blurs = [v[0] for v in values]
    assert all(np.diff(blurs) > 0) and 0 < blurs[0] < blurs[-1] < 1
    assert all(v[1] < 0.15 for v in values)  # far pixels are near the mean already: little error there
    assert all(v[2] < 0.02 for v in values)  # blurring adds (almost) no energy the reference lacks


def test_point_sampling_far_away_aliases_with_little_blur(plane):
    cam, mesh, f, tex, ref, under, resolv = plane
    point = shade(f, [tex], "point", None, (0, 0, 0))
    tri = shade(f, [tex], "trilinear", __import__("aliasing.filters", fromlist=["FilterOptions"]).FilterOptions(), (0, 0, 0))
    assert aliasing_error(point, ref, under) > 0.3
    assert aliasing_error(point, ref, under) > 3 * aliasing_error(tri, ref, under)
    assert blur(point, ref, resolv) < 0.05  # no loss of contrast (negative: extra, aliased detail)
    assert blur(tri, ref, resolv) > 0.1  # trilinear trades aliasing for blur
    assert moire_energy(point, ref, f.mask) > 10 * moire_energy(tri, ref, f.mask)


def test_flicker_is_zero_for_the_reference_itself_and_positive_for_noise():
    rng = np.random.default_rng(0)
    frames = [np.full((8, 8, 3), 0.5) for _ in range(4)]
    m = np.ones((8, 8), bool)
    assert flicker(frames, frames, m) == 0.0
    noisy = [x + rng.normal(0, 0.1, x.shape) for x in frames]
    assert flicker(noisy, frames, m) > 0.05


def test_psnr_and_ssim_over_every_pixel_are_scikit_images():
    """With no mask (or every pixel) the masked PSNR and SSIM are scikit-image's own values (the
    SSIM mean leaves the outer (7 - 1) / 2 pixels out, as scikit-image's does); float64 sums in a
    different order: 1e-12."""
    from skimage.metrics import peak_signal_noise_ratio, structural_similarity

    from aliasing.metrics import luminance

    rng = np.random.default_rng(3)
    a = rng.uniform(0, 1, (40, 56, 3))
    b = np.clip(a + rng.normal(0, 0.05, a.shape), 0, 1)
    full = np.ones((40, 56), bool)
    want_p = peak_signal_noise_ratio(luminance(a), luminance(b), data_range=1.0)
    want_s = structural_similarity(luminance(a), luminance(b), data_range=1.0, win_size=7)
    assert psnr(b, a) == pytest.approx(want_p, rel=1e-12) and psnr(b, a, full) == pytest.approx(want_p, rel=1e-12)
    assert ssim(b, a) == pytest.approx(want_s, rel=1e-12) and ssim(b, a, full) == pytest.approx(want_s, rel=1e-12)
    half = full.copy()
    half[:, 28:] = False
    b2 = b.copy()
    b2[:, 28:] = 1 - b2[:, 28:]  # damage outside the mask only: PSNR over the left half is unchanged
    assert psnr(b2, a, half) == pytest.approx(psnr(b, a, half), rel=1e-12)
    assert np.isnan(psnr(b, a, ~full)) and np.isnan(ssim(b, a, ~full))


def test_flip_is_zero_for_identical_frames_and_flip_evaluators_own_mean_otherwise():
    """FLIP (flip-evaluator): 0 for identical frames; with no mask the mean of our map is
    flip_evaluator's own mean of the same sRGB-encoded pair (float32 map: 1e-6); a mask averages
    the map over its pixels; an empty mask is NaN; more noise, more FLIP."""
    import flip_evaluator

    from aliasing.metrics import FLIP_PPD, flip, flip_map
    from aliasing.texture.colour_space import encode

    rng = np.random.default_rng(4)
    ref = rng.uniform(0, 1, (48, 64, 3)) ** 2.2  # linear light
    frame = np.clip(ref + rng.normal(0, 0.05, ref.shape), 0, 1)
    assert flip(ref, ref) == 0.0 and np.all(flip_map(ref, ref) == 0.0)
    ldr = [encode(x, "srgb").astype(np.float32) for x in (ref, frame)]
    _, want, params = flip_evaluator.evaluate(ldr[0], ldr[1], "LDR", inputsRGB=True, applyMagma=False, parameters={"ppd": FLIP_PPD})
    assert params["ppd"] == pytest.approx(FLIP_PPD) and want > 0.01
    assert flip(frame, ref) == pytest.approx(want, rel=1e-6)
    m = flip_map(frame, ref)
    assert m.shape == (48, 64) and 0 <= m.min() and m.max() <= 1
    sel = np.zeros((48, 64), bool)
    sel[10:20, 5:40] = True
    assert flip(frame, ref, sel) == pytest.approx(m[sel].mean(), rel=1e-12)
    assert np.isnan(flip(frame, ref, np.zeros((48, 64), bool)))
    worse = np.clip(ref + rng.normal(0, 0.2, ref.shape), 0, 1)
    assert flip(worse, ref) > flip(frame, ref)
