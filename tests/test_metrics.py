"""Metrics on cases with a known answer."""

import numpy as np
import pytest
import scipy.ndimage as ndi

from aliasing.camera import Camera
from aliasing.geometry import checker_plane
from aliasing.metrics import (aliasing_error, blur, blur_magnified, delta_e, flicker, moire_energy, psnr, resolvable_mask, rmse, ssim,
                              undersampled_mask)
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
    assert blur(ref, ref, f.mask) == 0.0 and blur_magnified(ref, ref, resolv) == 0.0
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
        values.append((blur(b, ref, f.mask), aliasing_error(b, ref, under), moire_energy(b, ref, f.mask), blur_magnified(b, ref, resolv)))
    for blurs in ([v[0] for v in values], [v[3] for v in values]):
        assert all(np.diff(blurs) > 0) and 0 < blurs[0] < blurs[-1] < 1
    assert all(v[1] < 0.15 for v in values)  # far pixels are near the mean already: little error there
    assert all(v[2] < 0.02 for v in values)  # blurring adds (almost) no energy the reference lacks


def test_point_sampling_far_away_aliases_with_little_blur(plane):
    cam, mesh, f, tex, ref, under, resolv = plane
    point = shade(f, [tex], "point", None, (0, 0, 0))
    tri = shade(f, [tex], "trilinear", __import__("aliasing.filters", fromlist=["FilterOptions"]).FilterOptions(), (0, 0, 0))
    assert aliasing_error(point, ref, under) > 0.3
    assert aliasing_error(point, ref, under) > 3 * aliasing_error(tri, ref, under)
    assert blur(point, ref, f.mask) < 0.01  # no loss of contrast: its extra, aliased energy is moire's, not offset
    assert blur_magnified(point, ref, resolv) < 0.05  # (negative: the extra, aliased detail counted as sharpness)
    assert blur(tri, ref, f.mask) > 0.1 and blur_magnified(tri, ref, resolv) > 0.1  # trilinear trades aliasing for blur
    assert moire_energy(point, ref, f.mask) > 10 * moire_energy(tri, ref, f.mask)


def _gaussian_transfer_bound(sigma, f) -> float:
    """Bound on |H_d(f) - H(f)| along one axis for scipy's Gaussian filter (sampled at the
    integers, truncated at r = int(4 sigma + 1/2), renormalised) against the continuous transfer
    function H(f) = exp(-2 pi^2 sigma^2 f^2). By Poisson summation the untruncated sampled kernel's
    DTFT is sum_m H(f + m) and its sum S = sum_m H(m); truncation removes a mass T <= erfc(r /
    (sigma sqrt 2)) (the density is decreasing beyond r), so |H_d - H| <= (e_alias + e_0 + 2 T) / (1 - T)
    with e_alias = sum_(m != 0) H(f + m) and e_0 = S - 1."""
    from math import erfc, exp, pi, sqrt

    h = lambda x: exp(-2 * pi * pi * sigma * sigma * x * x)  # noqa: E731
    r = int(4.0 * sigma + 0.5)
    t = erfc(r / (sigma * sqrt(2)))
    e_alias = sum(h(f + m) for m in range(-6, 7) if m)
    e_0 = sum(h(m) for m in range(-6, 7) if m)
    return (e_alias + e_0 + 2 * t) / (1 - t)


def _stripes(n, terms, along="x"):
    """An (n, n, 3) periodic frame 0.5 + sum a cos(2 pi k i / n + phase) over the pixel index i along one axis."""
    i = np.arange(n, dtype=float)
    y = 0.5 + sum(a * np.cos(2 * np.pi * k * i / n + ph) for a, k, ph in terms)
    y = np.broadcast_to(y[None, :] if along == "x" else y[:, None], (n, n))
    return np.repeat(y[..., None], 3, axis=-1).copy()


@pytest.mark.parametrize("sigma", [1.0, 2.0])
@pytest.mark.parametrize("k", [(16, 0), (16, 16), (24, 8), (40, 8)])
def test_blur_of_a_gaussian_blurred_frame_is_the_gaussians_transfer_function(sigma, k):
    """A periodic reference of one spatial frequency |f| (two transposed cosines, f = (kx, ky) / n
    and (ky, kx) / n), blurred by a Gaussian of sigma pixels (scipy, wrapped): the frame is the
    reference scaled by H_d(fx) H_d(fy) about its mean, so every (band, tile, axis) loses 1 - H_d^2
    of its energy and blur = 1 - (H_d(fx) H_d(fy))^2, the continuous transfer function's
    1 - exp(-4 pi^2 sigma^2 |f|^2) to within 2 (d(fx) + d(fy)) (`_gaussian_transfer_bound`;
    |a^2 - b^2| <= 2 |a - b| on [0, 1]). The reference itself scores 0."""
    n = 128
    yy, xx = np.mgrid[0:n, 0:n].astype(float)
    kx, ky = k
    y = 0.5 + 0.2 * np.cos(2 * np.pi * (kx * xx + ky * yy) / n + 0.3) + 0.1 * np.cos(2 * np.pi * (ky * xx + kx * yy) / n + 1.1)
    ref = np.repeat(y[..., None], 3, axis=-1)
    frame = ndi.gaussian_filter(ref, (sigma, sigma, 0), mode="wrap")
    full = np.ones((n, n), bool)
    fx, fy = kx / n, ky / n
    want = 1.0 - np.exp(-4 * np.pi ** 2 * sigma ** 2 * (fx * fx + fy * fy))
    tol = 2 * (_gaussian_transfer_bound(sigma, fx) + _gaussian_transfer_bound(sigma, fy)) + 1e-12
    assert tol < 1e-3  # the bound is tight enough to test against
    assert blur(frame, ref, full) == pytest.approx(want, abs=tol)
    assert blur(ref, ref, full) == 0.0


def test_added_aliasing_energy_scores_no_blur_and_offsets_none():
    """Energy the reference lacks, added and nothing removed (the reference varies along x only,
    the added "aliasing" along y only, in a low and the top band): blur 0 (to rounding), where
    moire counts it and the old gradient ratio reads it as sharpness (negative). Added to a
    Gaussian-blurred frame it offsets none of the loss: blur stays 1 - H^2."""
    n = 128
    ref = _stripes(n, [(0.2, 24, 0.4)], "x")
    alias = _stripes(n, [(0.15, 50, 0.0), (0.1, 3, 1.0)], "y") - 0.5
    full = np.ones((n, n), bool)
    assert blur(ref + alias, ref, full) <= 1e-12
    assert moire_energy(ref + alias, ref, full) > 0.5 and blur_magnified(ref + alias, ref, full) < -0.5
    sigma, f = 1.0, 24 / n
    blurred = ndi.gaussian_filter(ref, (sigma, sigma, 0), mode="wrap")
    want = 1.0 - np.exp(-4 * np.pi ** 2 * sigma ** 2 * f * f)
    tol = 4 * _gaussian_transfer_bound(sigma, f) + 1e-12
    assert blur(blurred, ref, full) == pytest.approx(want, abs=tol)
    assert blur(blurred + alias, ref, full) == pytest.approx(blur(blurred, ref, full), abs=1e-12)
    assert blur_magnified(blurred + alias, ref, full) < 0 < want  # the old measure: the aliasing cancels the loss


def test_blur_is_undefined_only_where_nothing_can_be_measured():
    """NaN, with the reason, where the set has no pair of neighbouring pixels or the reference is
    flat over it; a flat frame against a detailed reference is 1 (all lost)."""
    from aliasing.metrics import nothing_to_measure

    n = 32
    ref = _stripes(n, [(0.2, 5, 0.0)], "x")
    flat = np.full_like(ref, 0.5)
    full = np.ones((n, n), bool)
    assert blur(flat, ref, full) == pytest.approx(1.0)
    assert np.isnan(blur(ref, flat, full))
    assert nothing_to_measure(full, reference=flat)["blur"].startswith("the reference is flat")
    isolated = (np.add.outer(np.arange(n), np.arange(n)) % 2 == 0)  # a checkerboard of pixels: no two are neighbours
    assert np.isnan(blur(flat, ref, isolated))
    assert nothing_to_measure(isolated, reference=ref)["blur"].startswith("no two neighbouring pixels")
    assert "blur" not in nothing_to_measure(full, reference=ref)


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


def test_trilinear_is_blurrier_than_aniso_on_the_default_study_at_80_and_89_degrees(tmp_path):
    """The default study's grazing scenarios (studies/default.toml's scene and axes at obliquities
    80 and 89, trilinear and aniso only): trilinear loses more of the reference's detail than aniso
    in every scenario, by `blur` as by the magnified-cell `blur_magnified` that showed it first."""
    import tomllib
    from pathlib import Path

    from aliasing.study.runner import run_study
    from aliasing.study.spec import parse_study

    root = Path(__file__).resolve().parents[1]
    data = tomllib.loads((root / "studies" / "default.toml").read_text())
    data["axes"]["obliquity"] = [80, 89]
    data["filters"] = [{"name": "trilinear"}, {"name": "aniso"}]
    data["metrics"] = {"compute": ["blur", "blur_magnified"], "repeats": 1}
    df = run_study(parse_study(data, name="default_grazing", base=root / "studies"), tmp_path / "r", workers=1, progress=False)
    scen = ["obliquity", "distance", "rotation"]
    for col in ("blur", "blur_magnified"):
        wide = df.pivot_table(index=scen, columns="filter", values=col)
        assert len(wide) == 2 * len(data["axes"]["distance"]) * len(data["axes"]["rotation"]) and wide.notna().all().all()
        assert (wide["trilinear"] > wide["aniso"]).all(), (col, wide)
    means = df.groupby(["obliquity", "filter"])["blur"].mean().unstack()
    assert (means["trilinear"] > 1.5 * means["aniso"]).all(), means  # measurably, not by a hair
