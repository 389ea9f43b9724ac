"""Image metrics against the ground-truth reference, all reduced in float64.

Every metric takes linear-light frames (H, W, 3) and the mask of the pixels it counts; pixels
outside the mask are ignored. Which pixels: a *pixel set* (`aliasing.pixel_sets`, one rule for
every metric): ``interior`` (the default: covered pixels away from every silhouette and object
boundary, so that texture filters are compared on texture, not on geometric edge aliasing),
``edges`` (the band a silhouette passes through) or ``all`` (both). `measure` computes a study
row's metrics over each set asked for.

The pattern's *cells*: the checks of an analytic checkerboard, else the texels of an image texture
(`Texture.cell_counts`: n_u cells along u, n_v along v). A cell is narrower than a pixel when
max(n_u |du/dx|, n_u |du/dy|, n_v |dv/dx|, n_v |dv/dy|) > 1, i.e. the cell frequency n / 2 cycles
per texture unit exceeds the pixel lattice's Nyquist rate of 1/2 cycle per pixel along a screen
axis (for an image: the pixel spans more than one texel along x or y). One definition for
checkers and images (`check_width_px`).

- `aliasing_error`: RMS error against the reference over the *under-sampled* pixels, those whose
  footprint spans more than one cell (a cell narrower than a pixel): the error a filter leaves where
  it must pre-filter.
- `moire_energy`: the spectral energy the frame has that the reference lacks,
  sum_k max(|F_k|^2 - |R_k|^2, 0) / sum_k |R_k|^2 over the luminance spectra without DC: aliased
  frequencies show up as energy the ground truth does not have.
- `blur`: the share of the reference's detail that the frame lacks, band by band up to the pixel
  grid's Nyquist rate, magnified and minified cells alike. Take the luminance's forward differences
  along x and along y between the pixel pairs of the set (0 for a pair not wholly in it), split each
  into the radial frequency bands of `BLUR_BANDS` (octaves [0, 1/32], ..., (1/4, Nyquist] cycles per
  pixel: a partition of the DFT, so by Parseval the band energies add up to the gradient energy) and
  sum each band's energy over tiles `BLUR_TILE_CYCLES` periods of its lowest frequency wide: E_abt
  for axis a, band b, tile t. Then
  blur = sum_abt max(E_abt(reference) - E_abt(frame), 0) / sum_abt E_abt(reference), in [0, 1]:
  0 keeps every band's energy everywhere, 1 is flat.
  Nyquist: frames sampled on the pixel grid hold frequencies up to 1/2 cycle per pixel along each
  axis and none above, so the reference's energy there is exactly the detail a frame could have
  kept (detail finer than a pixel is averaged out of the reference too): no cell need be
  resolvable. The gradient weights a frequency f by |2 sin(pi f)|^2 (fine detail over slow
  shading), and summed over bands and tiles the denominator is the gradient energy G(reference)
  of `blur_magnified` taken over every pair of the set, so a frame that loses energy in every term
  scores 1 - G(frame) / G(reference).
  A frame g_sigma * R blurred by a Gaussian, transfer function H(f) = exp(-2 pi^2 sigma^2 |f|^2),
  loses in every term: blur = sum_f (1 - H(f)^2) w(f) P_R(f) / sum_f w(f) P_R(f) (w the gradient
  weight, P_R the reference's power), 1 - exp(-4 pi^2 sigma^2 |f|^2) for a reference of one
  frequency |f|. Aliasing: energy the frame has beyond the reference's in a (band, tile, axis)
  scores 0 there and offsets no loss elsewhere; it is `moire`'s, the mirror measure (energy the
  frame has and the reference lacks). Limits: within one band, place and axis energy is energy,
  so aliasing that lands where detail was lost hides that loss (phase would tell them apart, but
  would score an aliased frame that keeps the contrast as having lost it, which is
  `aliasing_error`'s reading); the reference is the box average over each pixel, so a kernel
  smoother than the box (EWA's Gaussian) reads as blur; the FFT is periodic, so a tile at the
  frame's edge sees a little of the opposite edge's band-passed detail.
- `blur_magnified`: the blur measure `blur` replaced, loss of contrast where the cells are
  resolvable (a cell at least `RESOLVABLE_PX` pixels wide): 1 - G(frame) / G(reference) with G the
  sum of squared luminance gradients over those pixels. 0 is as sharp as the reference, 1 is flat;
  negative means extra (aliased or ringing) detail. On an image texture a cell is a texel, so it
  reads only magnified texels.
- `rmse`: RMS error over the pixel set; `psnr` of the luminance over the set (data range 1, as
  scikit-image defines it); `ssim`: scikit-image's SSIM map of the luminance (data range 1, 7 x 7
  window), averaged over the set less the frame's outer 3 pixels (where scikit-image's own mean
  leaves them out too), so that the whole frame gives scikit-image's value; a window near an edge
  still sees it. `delta_e`: mean CIEDE2000 through colour-science, for colour textures.
- `flip`: mean NVIDIA FLIP (Andersson et al. 2020, the `flip-evaluator` package) of the frame
  against the reference over the set, both sRGB-encoded and clipped to [0, 1] as FLIP's LDR mode
  expects, viewed at `FLIP_PPD` pixels per degree; `flip_map` is its per-pixel map (FLIP filters
  spatially: a pixel's value depends on neighbours within a few pixels).
- `flicker`: temporal aliasing, from frames under sub-pixel camera motion: the mean per-pixel
  temporal standard deviation of the frames minus that of the reference frames (0: no more
  shimmering than the ground truth), over the pixels in the set in every one of the frames.

A metric with nothing to measure -- no pixel in the set, no under-sampled pixel for
`aliasing_error`, no resolvable pixel for `blur_magnified`, no pair of neighbouring pixels in the
set or a reference flat over it for `blur` -- is NaN, never a perfect score; `nothing_to_measure`
says which and why, and a study's row records the pixel set (``pixel_set``), the pixel counts each
metric was taken over (``pixels``, ``undersampled_px``, ``resolvable_px``, ``flicker_px``; the
suffixed ``pixels_edges`` ... for the other sets asked for), ``covered_px`` and ``edge_px``, and that
note (``notes``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import colour
import numpy as np
from skimage.metrics import structural_similarity

from aliasing.pixel_sets import DEFAULT_PIXEL_SET, PIXEL_SETS, check_pixel_set, edge_mask, pixel_set_mask, pixel_set_suffix
from aliasing.texture.colour_space import encode

__all__ = [
    "METRICS",
    "Metric",
    "MetricInputs",
    "metric_names",
    "get_metric",
    "measure",
    "metric_column",
    "luminance",
    "check_width_px",
    "undersampled_mask",
    "resolvable_mask",
    "aliasing_error",
    "moire_energy",
    "blur",
    "blur_by_band",
    "blur_magnified",
    "BLUR_BANDS",
    "BLUR_TILE_CYCLES",
    "rmse",
    "psnr",
    "ssim",
    "delta_e",
    "flip",
    "flip_map",
    "FLIP_PPD",
    "flicker",
    "RESOLVABLE_PX",
    "PIXEL_SETS",
    "DEFAULT_PIXEL_SET",
    "nothing_to_measure",
]

#: A cell at least this many pixels wide counts as resolvable for `blur_magnified` (Nyquist needs 2 pixels
#: per cycle, i.e. one per cell; 2 leaves the transition band out).
RESOLVABLE_PX = 2.0

#: `blur`'s radial band edges, in cycles per pixel: octaves below the pixel grid's Nyquist rate of
#: 1/2 cycle per pixel, five bands [0, 1/32], (1/32, 1/16], (1/16, 1/8], (1/8, 1/4] and above 1/4.
BLUR_BANDS = (1 / 32, 1 / 16, 1 / 8, 1 / 4)
#: `blur` compares a band's energy over square tiles this many periods of the band's lowest
#: frequency wide (16 px for the top band, then 32, 64, 128; the lowest band: the whole frame): a
#: band of width f localises to about 1/f pixels, and a fixed number of periods gives every tile
#: about as many independent coefficients (about a hundred) whatever the band, so no tile's energy is noise.
BLUR_TILE_CYCLES = 4.0

#: FLIP's viewing condition, in pixels per degree of visual angle: FLIP's own default, a 0.7 m wide
#: 3840-pixel display seen from 0.7 m (0.7 * 3840 / 0.7 * pi / 180 = 67.02; Andersson et al. 2020,
#: section 5). Stated with every FLIP value (the report's definitions).
FLIP_PPD = 67.02064514160156

_REC709 = np.array([0.2126, 0.7152, 0.0722])


def luminance(image: np.ndarray) -> np.ndarray:
    """Relative luminance Y of linear Rec. 709 / sRGB primaries (float64)."""
    return np.asarray(image, dtype=np.float64)[..., :3] @ _REC709


def check_width_px(duv: np.ndarray, checks) -> np.ndarray:
    """Width of a pattern cell in pixels along the screen axis where it is smallest:
    1 / max(n_u |du/dx|, n_u |du/dy|, n_v |dv/dx|, n_v |dv/dy|) (duv in uv units per pixel;
    ``checks`` = (n_u, n_v), the cells per texture: `Texture.cell_counts`, checks or texels)."""
    nu, nv = checks
    per_px = np.maximum(np.abs(duv[..., 0, :]) * nu, np.abs(duv[..., 1, :]) * nv).max(axis=-1)
    with np.errstate(divide="ignore"):
        return np.where(per_px > 0, 1.0 / per_px, np.inf)


def undersampled_mask(duv, checks, mask) -> np.ndarray:
    """Pixels of ``mask`` whose footprint spans more than one cell (a cell narrower than a pixel
    along a screen axis; ``checks`` = (n_u, n_v) cells per texture, `Texture.cell_counts`)."""
    return mask & (check_width_px(duv, checks) < 1.0)


def resolvable_mask(duv, checks, mask) -> np.ndarray:
    """Pixels of ``mask`` where a cell is at least `RESOLVABLE_PX` pixels wide."""
    return mask & (check_width_px(duv, checks) >= RESOLVABLE_PX)


def nothing_to_measure(mask, undersampled=None, resolvable=None, pixel_set: str = DEFAULT_PIXEL_SET, covered=None,
                       reference=None) -> dict:
    """{metric: why} for the metrics that have no pixel of ``mask`` (the pixels of ``pixel_set``)
    to measure (and are therefore NaN); ``covered``: whether any pixel shows a surface at all
    (default: whether ``mask`` holds any); ``reference``: the reference frame, for `blur` (no
    pair of neighbouring pixels in the set, or no detail of the reference over them)."""
    out = {}
    if not np.any(mask):
        if not (np.any(mask) if covered is None else covered):
            why = "no covered pixel (the surface is not in view)"
        elif pixel_set == "edges":
            why = "no pixel in the edges set (no silhouette or object boundary in view)"
        else:
            why = f"no pixel in the {pixel_set} set (only the surface's edges are in view)"
        for m in METRICS:
            if METRICS[m].per_pixel_set:  # uv_error is a property of the interpolation, not of the pixels shown
                out[m] = why
        return out
    if undersampled is not None and not np.any(undersampled):
        out["aliasing_error"] = "no under-sampled pixel (every cell is wider than a pixel)"
    if resolvable is not None and not np.any(resolvable):
        out["blur_magnified"] = f"no resolvable pixel (no cell is {RESOLVABLE_PX:g} pixels wide)"
    if reference is not None:
        m = np.asarray(mask, dtype=bool)
        if not ((m[:, :-1] & m[:, 1:]).any() or (m[:-1, :] & m[1:, :]).any()):
            out["blur"] = f"no two neighbouring pixels in the {pixel_set} set"
        elif not _reference_detail(reference, m) > 0:
            out["blur"] = f"the reference is flat over the {pixel_set} set (no detail to lose)"
    return out


def _rms(a, b, sel) -> float:
    if not np.any(sel):
        return float("nan")
    d = np.asarray(a, np.float64)[sel] - np.asarray(b, np.float64)[sel]
    return float(np.sqrt(np.mean(d * d)))


def rmse(frame, reference, mask) -> float:
    """RMS error over covered pixels and channels."""
    return _rms(frame, reference, mask)


def aliasing_error(frame, reference, undersampled) -> float:
    """RMS error against the reference over the under-sampled pixels (NaN where there are none)."""
    return _rms(frame, reference, undersampled)


def moire_energy(frame, reference, mask) -> float:
    """Spectral energy of the frame's luminance absent from the reference's, relative to the
    reference's energy (DC excluded); the covered region only (background set to the mean)."""
    f = luminance(frame)
    r = luminance(reference)
    if not mask.any():
        return float("nan")
    mean = r[mask].mean()
    f = np.where(mask, f, mean) - mean
    r = np.where(mask, r, mean) - mean
    pf = np.abs(np.fft.rfft2(f)) ** 2
    pr = np.abs(np.fft.rfft2(r)) ** 2
    pf[0, 0] = pr[0, 0] = 0.0
    total = pr.sum()
    return float(np.maximum(pf - pr, 0.0).sum() / total) if total > 0 else 0.0


def _gradient_energy(y, sel) -> float:
    gx = np.zeros_like(y)
    gy = np.zeros_like(y)
    gx[:, :-1] = y[:, 1:] - y[:, :-1]
    gy[:-1, :] = y[1:, :] - y[:-1, :]
    return float(np.sum((gx * gx + gy * gy)[sel]))


def blur_magnified(frame, reference, resolvable) -> float:
    """1 - G(frame) / G(reference), G the luminance gradient energy over resolvable pixels (whose
    right and lower neighbours are resolvable too); NaN where nothing is resolvable. Kept beside
    `blur` so that results taken before it can be compared."""
    sel = resolvable.copy()
    sel[:, :-1] &= resolvable[:, 1:]
    sel[:-1, :] &= resolvable[1:, :]
    sel[-1, :] = False
    sel[:, -1] = False
    if not sel.any():
        return float("nan")
    g_ref = _gradient_energy(luminance(reference), sel)
    if g_ref <= 0:
        return 0.0
    return 1.0 - _gradient_energy(luminance(frame), sel) / g_ref


def _set_gradients(y, mask):
    """Forward differences of ``y`` (gx, gy), 0 where the pixel pair is not wholly in ``mask``."""
    gx = np.zeros_like(y)
    gy = np.zeros_like(y)
    gx[:, :-1] = np.where(mask[:, :-1] & mask[:, 1:], y[:, 1:] - y[:, :-1], 0.0)
    gy[:-1, :] = np.where(mask[:-1, :] & mask[1:, :], y[1:, :] - y[:-1, :], 0.0)
    return gx, gy


def _band_tile_energies(y, mask) -> list:
    """Per band of `BLUR_BANDS` (lowest first): an array (2, tiles) of the energy of each gradient
    axis (x, y) of ``y`` over ``mask`` band-passed to that band, summed over the band's tiles
    (`BLUR_TILE_CYCLES`). The bands partition the frequency plane, so the energies add up to the
    gradient energy (Parseval)."""
    h, w = y.shape
    gx, gy = _set_gradients(np.asarray(y, dtype=np.float64), mask)
    rho = np.hypot(np.fft.fftfreq(h)[:, None], np.fft.rfftfreq(w)[None, :])
    band = np.searchsorted(np.asarray(BLUR_BANDS), rho, side="left")
    spectra = (np.fft.rfft2(gx), np.fft.rfft2(gy))
    out = []
    for b, lo in enumerate((0.0,) + tuple(BLUR_BANDS)):
        tile = int(round(BLUR_TILE_CYCLES / lo)) if lo > 0 else max(h, w)
        rows, cols = np.arange(0, h, tile), np.arange(0, w, tile)
        per_axis = []
        for spec in spectra:
            e = np.fft.irfft2(np.where(band == b, spec, 0.0), s=(h, w)) ** 2
            per_axis.append(np.add.reduceat(np.add.reduceat(e, rows, axis=0), cols, axis=1).ravel())
        out.append(np.stack(per_axis))
    return out


def blur_by_band(frame, reference, mask) -> list:
    """`blur` band by band: per band of `BLUR_BANDS` (lowest first) a dict with the band's
    frequencies ``lo``, ``hi`` (cycles per pixel; the top band's ``hi`` is the grid's corner,
    1/sqrt(2)), ``lost`` (the energy the frame lacks in it, over the band's reference energy;
    NaN where the reference has none there) and ``share`` (the band's part of the reference's
    energy). ``blur`` is the sum of lost x share."""
    mask = np.asarray(mask, dtype=bool)
    er = _band_tile_energies(luminance(reference), mask)
    ef = _band_tile_energies(luminance(frame), mask)
    total = sum(float(e.sum()) for e in er)
    edges = (0.0,) + tuple(BLUR_BANDS) + (float(np.sqrt(0.5)),)
    out = []
    for b, (r, f) in enumerate(zip(er, ef, strict=True)):
        e = float(r.sum())
        out.append({"lo": edges[b], "hi": edges[b + 1], "lost": float(np.maximum(r - f, 0.0).sum() / e) if e > 0 else float("nan"),
                    "share": e / total if total > 0 else float("nan")})
    return out


def blur(frame, reference, mask) -> float:
    """The share of the reference's band-limited luminance gradient energy that the frame lacks:
    sum over bands, tiles and gradient axes of max(E_ref - E_frame, 0), over sum E_ref (the
    module docstring derives it). 0: as sharp as the reference, 1: flat; the frame's extra
    (aliased) energy is `moire`'s, never offset against a loss. NaN where the set has no pair of
    neighbouring pixels or the reference has no detail over them (`nothing_to_measure`)."""
    mask = np.asarray(mask, dtype=bool)
    er = _band_tile_energies(luminance(reference), mask)
    total = sum(float(e.sum()) for e in er)
    if not total > 0:
        return float("nan")
    ef = _band_tile_energies(luminance(frame), mask)
    return float(sum(float(np.maximum(r - f, 0.0).sum()) for r, f in zip(er, ef, strict=True)) / total)


def _reference_detail(reference, mask) -> float:
    """The reference's luminance gradient energy over the pixel pairs of ``mask`` (`blur`'s denominator)."""
    gx, gy = _set_gradients(luminance(reference), np.asarray(mask, dtype=bool))
    return float(np.sum(gx * gx) + np.sum(gy * gy))


def _all(frame, mask):
    return np.ones(np.shape(frame)[:2], dtype=bool) if mask is None else np.asarray(mask, dtype=bool)


def psnr(frame, reference, mask=None) -> float:
    """PSNR in dB of the luminance over ``mask`` (default: every pixel), data range 1:
    10 log10(1 / MSE), as scikit-image's ``peak_signal_noise_ratio`` defines it; inf for identical
    frames, NaN when ``mask`` covers no pixel."""
    sel = _all(frame, mask)
    if not sel.any():
        return float("nan")
    d = luminance(frame)[sel] - luminance(reference)[sel]
    mse = float(np.mean(d * d))
    return float("inf") if mse == 0.0 else float(10.0 * np.log10(1.0 / mse))


def ssim(frame, reference, mask=None) -> float:
    """Mean SSIM of the luminance, data range 1 (scikit-image, 7 x 7 window), over ``mask``
    (default: every pixel) less the outer (window - 1) / 2 pixels of the frame, which
    scikit-image's own mean leaves out (so no mask gives its value); NaN when ``mask`` covers no
    pixel. A frame under 3 pixels a side (no 3 x 3 window fits) is one window: `_ssim_window` of
    the set's pixels, so that a 1 x 1 frame equal to 2.4e-15 scores 1 - 6e-26, not 0."""
    sel = _all(frame, mask)
    if not sel.any():
        return float("nan")
    f, r = luminance(frame), luminance(reference)
    win = min(7, min(f.shape) - (1 - min(f.shape) % 2))
    if win < 3:
        return _ssim_window(f[sel], r[sel])
    _, smap = structural_similarity(r, f, data_range=1.0, win_size=win, full=True)
    pad = (win - 1) // 2
    inner = np.zeros_like(sel)
    inner[pad:sel.shape[0] - pad, pad:sel.shape[1] - pad] = True
    keep = sel & inner if (sel & inner).any() else sel  # a set only in the outer band: its own pixels
    return float(np.mean(smap[keep], dtype=np.float64))


def _ssim_window(f, r) -> float:
    """SSIM of one window holding the pixels ``f`` and ``r`` (luminance), scikit-image's formula
    and constants (K1 = 0.01, K2 = 0.03, data range 1, sample covariance N / (N - 1); a single
    pixel has no variance): ((2 mf mr + C1)(2 cov + C2)) / ((mf^2 + mr^2 + C1)(vf + vr + C2)).
    scikit-image's map at the centre of a 3 x 3 frame is this of its nine pixels."""
    f, r = np.asarray(f, np.float64).ravel(), np.asarray(r, np.float64).ravel()
    c1, c2 = 0.01 ** 2, 0.03 ** 2
    mf, mr = f.mean(), r.mean()
    norm = len(f) / (len(f) - 1) if len(f) > 1 else 0.0
    vf, vr, cov = norm * np.mean((f - mf) ** 2), norm * np.mean((r - mr) ** 2), norm * np.mean((f - mf) * (r - mr))
    return float((2 * mf * mr + c1) * (2 * cov + c2) / ((mf * mf + mr * mr + c1) * (vf + vr + c2)))


def _lab(linear_rgb):
    xyz = colour.RGB_to_XYZ(np.clip(linear_rgb, 0, None), colour.RGB_COLOURSPACES["sRGB"], apply_cctf_decoding=False)
    return colour.XYZ_to_Lab(xyz)


def delta_e(frame, reference, mask) -> float:
    """Mean CIEDE2000 difference over covered pixels (colour-science), frames in linear sRGB."""
    if not mask.any():
        return float("nan")
    return float(np.mean(colour.delta_E(_lab(frame[mask]), _lab(reference[mask]), method="CIE 2000")))


def _ldr(image) -> np.ndarray:
    """A linear-light frame as FLIP's LDR input: clipped to [0, 1], sRGB-encoded
    (colour-science), float32 (H, W, 3)."""
    a = np.asarray(image, dtype=np.float64)
    if a.ndim == 2:
        a = a[..., None]
    a = a[..., :3] if a.shape[-1] >= 3 else np.repeat(a[..., :1], 3, axis=-1)
    return np.ascontiguousarray(encode(np.clip(a, 0.0, 1.0), "srgb"), dtype=np.float32)


def flip_map(frame, reference, *, ppd: float = FLIP_PPD) -> np.ndarray:
    """Per-pixel FLIP error (H, W) in [0, 1] of ``frame`` against ``reference`` (linear light,
    (H, W, 3)), through NVIDIA's ``flip_evaluator`` in its LDR mode: both images clipped to
    [0, 1] and sRGB-encoded first, viewed at ``ppd`` pixels per degree (default `FLIP_PPD`).

    References
    ----------
    .. [1] P. Andersson, J. Nilsson, T. Akenine-Moller, M. Oskarsson, K. Astrom, M. D. Fairchild,
       "FLIP: A Difference Evaluator for Alternating Images", Proc. ACM Comput. Graph. Interact.
       Tech. 3(2), 2020.
    """
    import flip_evaluator

    from aliasing.errors import AliasingError

    if np.shape(frame) != np.shape(reference):
        raise AliasingError(f"flip_map needs frame and reference of one shape, got {np.shape(frame)} and {np.shape(reference)}")
    if not (isinstance(ppd, (int, float)) and not isinstance(ppd, bool) and np.isfinite(ppd) and ppd > 0):
        raise AliasingError(f"flip_map: ppd (pixels per degree) must be a finite number > 0, got {ppd!r}")
    if min(np.shape(frame)[:2]) < 1:
        return np.zeros(np.shape(frame)[:2])
    err, _, _ = flip_evaluator.evaluate(_ldr(reference), _ldr(frame), "LDR", inputsRGB=True, applyMagma=False,
                                        computeMeanError=False, parameters={"ppd": float(ppd)})
    return np.asarray(err, dtype=np.float64).reshape(np.shape(frame)[:2])


def flip(frame, reference, mask=None, *, ppd: float = FLIP_PPD, error_map=None) -> float:
    """Mean FLIP error over ``mask`` (default: every pixel) of `flip_map` (or of ``error_map``, a
    map already computed); NaN when ``mask`` covers no pixel. With no mask it equals
    ``flip_evaluator``'s own mean."""
    sel = _all(frame, mask)
    if not sel.any():
        return float("nan")
    m = flip_map(frame, reference, ppd=ppd) if error_map is None else error_map
    return float(np.mean(m[sel], dtype=np.float64))


def flicker(frames, references, mask) -> float:
    """Mean temporal std of the frames' luminance minus the references', over pixels covered in
    every frame (``mask``); frames and references are sequences of (H, W, 3). NaN when no pixel
    is covered in every frame or there is a single frame."""
    if not mask.any() or len(frames) < 2:
        return float("nan")
    f = np.stack([luminance(x) for x in frames])
    r = np.stack([luminance(x) for x in references])
    return float(f.std(axis=0)[mask].mean() - r.std(axis=0)[mask].mean())


# -- the registry --------------------------------------------------------------------------------
@dataclass
class MetricInputs:
    """What a metric may read of one (scenario, filter) cell over one pixel set: the frame, the
    reference, the set's pixels (``mask``) and its under-sampled and resolvable pixels, and, on
    demand, the frames under sub-pixel motion (``moving()`` -> (frames, references, mask of the
    pixels in the set in every frame)) and the uv error of the interpolation. ``cache`` is shared
    by one cell's pixel sets (FLIP's map is computed once)."""

    image: np.ndarray
    reference: np.ndarray
    mask: np.ndarray
    undersampled: np.ndarray
    resolvable: np.ndarray
    moving: Callable | None = None
    uv_error: float = float("nan")
    pixel_set: str = DEFAULT_PIXEL_SET
    cache: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Metric:
    """One metric: ``compute(inputs) -> float``, the pixel set it is taken over (a column of the
    study's table: ``pixels``, ``undersampled_px``, ``resolvable_px``, ``flicker_px``), which way
    is better (``lower``, ``higher``, or ``zero`` for a signed measure whose ideal is 0), whether
    a study computes it by default, its definition for the report, whether it depends on the
    pixel set (``per_pixel_set``: measured once per set asked for), and the absolute
    ``tolerance`` `aliasing check` allows it where the study's ``[tolerances]`` names none (the
    kernels are deterministic: it covers floating-point differences between machines)."""

    name: str
    compute: Callable
    pixels: str
    direction: str
    definition: str
    default: bool = True
    needs_motion: bool = False
    per_pixel_set: bool = True
    tolerance: float = 1e-9


def _flicker_cell(x: MetricInputs) -> float:
    frames, refs, common = x.moving()
    return flicker(frames, refs, common)


def _flip_cell(x: MetricInputs) -> float:
    if "flip_map" not in x.cache:
        x.cache["flip_map"] = flip_map(x.image, x.reference) if np.any(x.mask) else None
    return flip(x.image, x.reference, x.mask, error_map=x.cache["flip_map"])


METRICS = {m.name: m for m in (
    Metric("aliasing_error", lambda x: aliasing_error(x.image, x.reference, x.undersampled), "undersampled_px", "lower",
           "RMS error against the reference over the under-sampled pixels (a check or texel narrower than a pixel)",
           tolerance=1e-9),  # [0, 1] scale: float64 rounding of a mean over pixels stays far below it
    Metric("moire", lambda x: moire_energy(x.image, x.reference, x.mask), "pixels", "lower",
           "spectral energy of the frame's luminance that the reference lacks, over the reference's energy",
           tolerance=1e-9),  # a ratio of energies, order 1: as for the [0, 1] metrics
    Metric("blur", lambda x: blur(x.image, x.reference, x.mask), "pixels", "lower",
           "share of the reference's luminance gradient energy the frame lacks, band by band up to the pixel grid's Nyquist "
           f"(octaves from {BLUR_BANDS[-1]:g} cycle/px down, local tiles; the frame's extra energy, aliasing, never offsets a loss)",
           tolerance=1e-9),  # a ratio in [0, 1]: as for the [0, 1] metrics
    Metric("blur_magnified", lambda x: blur_magnified(x.image, x.reference, x.resolvable), "resolvable_px", "zero",
           f"1 - gradient energy of the frame / of the reference where checks or texels are at least {RESOLVABLE_PX:g} px wide "
           "(negative: extra, aliased detail); the blur measure before `blur`", tolerance=1e-9),  # a ratio near [-1, 1]
    Metric("rmse", lambda x: rmse(x.image, x.reference, x.mask), "pixels", "lower", "RMS error over the pixel set",
           tolerance=1e-9),  # [0, 1] scale
    Metric("psnr", lambda x: psnr(x.image, x.reference, x.mask), "pixels", "higher",
           "peak signal-to-noise ratio of the luminance in dB over the pixel set (data range 1)",
           tolerance=1e-6),  # dB: d(psnr) = 8.7 d(rms) / rms, ~1e-6 dB for a 1e-9 change of an RMS error near 0.01
    Metric("ssim", lambda x: ssim(x.image, x.reference, x.mask), "pixels", "higher",
           "structural similarity of the luminance (scikit-image), averaged over the pixel set",
           tolerance=1e-9),  # [0, 1] scale
    Metric("delta_e", lambda x: delta_e(x.image, x.reference, x.mask), "pixels", "lower", "mean CIEDE2000 (colour-science)",
           default=False, tolerance=1e-7),  # CIEDE2000 units, L* spans 0..100: the [0, 1] tolerance times 100
    Metric("flip", _flip_cell, "pixels", "lower",
           f"mean NVIDIA FLIP (flip-evaluator, LDR: sRGB-encoded, clipped to [0, 1]) at {FLIP_PPD:.0f} pixels per degree",
           default=False, tolerance=1e-9),  # [0, 1] scale
    Metric("flicker", _flicker_cell, "flicker_px", "lower",
           "temporal std of the luminance under sub-pixel camera motion minus the reference's", needs_motion=True,
           tolerance=1e-9),  # a difference of luminance stds, [0, 1] scale
    Metric("uv_error", lambda x: x.uv_error, "pixels", "lower",
           "RMS texel distance of the interpolated (u, v) from the exact values", default=False, per_pixel_set=False,
           tolerance=1e-6),  # texels: 1e-9 of the [0, 1] uv range times textures of up to ~1000 texels
)}


def metric_column(metric: str, pixel_set: str = DEFAULT_PIXEL_SET) -> str:
    """The study column of ``metric`` (or of a pixel count such as ``pixels``) over ``pixel_set``:
    ``rmse`` for the default set, ``rmse_edges`` and ``rmse_all`` for the others."""
    return f"{metric}{pixel_set_suffix(pixel_set)}"


def measure(names, image, reference, fragments, cells, *, pixel_sets=(DEFAULT_PIXEL_SET,), moving=None,
            uv_error: float = float("nan")) -> dict:
    """One study row's metric columns: every metric of ``names`` over every pixel set of
    ``pixel_sets`` (the default set always, its columns unsuffixed; `metric_column`).

    ``fragments``: the frame's `Fragments` (``object_id`` for the pixel sets, ``duv`` for the
    under-sampled and resolvable pixels); ``cells``: (n_u, n_v) pattern cells per texture
    (`Texture.cell_counts`); ``moving``: None, or a callable returning (frames, references,
    object-id arrays) under sub-pixel motion, called once. Returns the metrics, the pixel counts
    they were taken over (``pixels``, ``undersampled_px``, ``resolvable_px``, ``flicker_px`` when
    there is motion, each suffixed per set), ``pixel_set`` (the default set's name),
    ``covered_px``, ``edge_px`` and ``notes`` (why a metric is NaN).
    """
    for n in names:
        get_metric(n)
    sets = [DEFAULT_PIXEL_SET] + [check_pixel_set(s) for s in dict.fromkeys(pixel_sets) if s != DEFAULT_PIXEL_SET]
    ids = np.asarray(fragments.object_id)
    duv = fragments.duv
    cache: dict = {}

    def motion():
        if "motion" not in cache:
            cache["motion"] = moving() if moving is not None else ([], [], [])
        return cache["motion"]

    row = {"pixel_set": DEFAULT_PIXEL_SET, "covered_px": int((ids >= 0).sum()), "edge_px": int(edge_mask(ids).sum())}
    notes = []
    for s in sets:
        sel = pixel_set_mask(ids, s)
        covered = sel & (ids >= 0)
        under = undersampled_mask(duv, cells, covered) if duv is not None else np.zeros_like(sel)
        resolv = resolvable_mask(duv, cells, covered) if duv is not None else np.zeros_like(sel)

        def moving_in_set(s=s):
            frames, refs, id_list = motion()
            if not id_list:
                return [], [], np.zeros_like(ids, dtype=bool)
            return frames, refs, np.logical_and.reduce([pixel_set_mask(i, s) for i in id_list])

        inputs = MetricInputs(image, reference, sel, under, resolv, moving_in_set, uv_error, s, cache)
        row.update({metric_column("pixels", s): int(sel.sum()), metric_column("undersampled_px", s): int(under.sum()),
                    metric_column("resolvable_px", s): int(resolv.sum())})
        for n in names:
            if METRICS[n].per_pixel_set or s == DEFAULT_PIXEL_SET:
                row[metric_column(n, s)] = METRICS[n].compute(inputs)
        empty = nothing_to_measure(sel, under, resolv, pixel_set=s, covered=bool(row["covered_px"]),
                                   reference=reference if "blur" in names else None)
        if moving is not None and "flicker" in names:
            common = moving_in_set()[2]
            row[metric_column("flicker_px", s)] = int(common.sum())
            if not common.any():
                empty.setdefault("flicker", f"no pixel in the {s} set in every moving frame")
        notes += [f"{metric_column(k, s)}: NaN, {why}" for k, why in empty.items() if k in names]
    row["notes"] = "; ".join(notes)
    return row


def metric_names() -> list[str]:
    return list(METRICS)


def get_metric(name: str) -> Metric:
    """The metric registered as ``name``; an unknown name lists the valid ones."""
    from aliasing.errors import AliasingError, suggest

    if isinstance(name, str) and name in METRICS:
        return METRICS[name]
    raise AliasingError(f"unknown metric {name!r}{suggest(name, METRICS) if isinstance(name, str) else ''}; "
                        f"valid metrics: {', '.join(METRICS)}")
