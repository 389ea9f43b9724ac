"""Image metrics against the ground-truth reference, all reduced in float64.

Every metric takes linear-light frames (H, W, 3) and the coverage mask of the pixels that show the
surface; pixels outside the mask are ignored (both frames show the background there).

- `aliasing_error`: RMS error against the reference over the *under-sampled* pixels, those whose
  footprint spans more than one check (the checker's fundamental frequency n / 2 cycles per texture
  unit exceeds the pixel Nyquist rate of 1/2 cycle per pixel along some screen axis): the error a
  filter leaves where it must pre-filter.
- `moire_energy`: the spectral energy the frame has that the reference lacks,
  sum_k max(|F_k|^2 - |R_k|^2, 0) / sum_k |R_k|^2 over the luminance spectra without DC: aliased
  frequencies show up as energy the ground truth does not have.
- `blur`: loss of contrast where the checks are resolvable (a check at least `RESOLVABLE_PX` pixels
  wide): 1 - G(frame) / G(reference) with G the sum of squared luminance gradients over those
  pixels. 0 is as sharp as the reference, 1 is flat; negative means extra (aliased or ringing) detail.
- `rmse`: RMS error over all covered pixels; `psnr`, `ssim` through scikit-image with
  ``data_range=1`` on the luminance (the whole frame, background included); `delta_e`: mean CIEDE2000
  through colour-science, for colour textures.
- `flicker`: temporal aliasing, from frames under sub-pixel camera motion: the mean per-pixel
  temporal standard deviation of the frames minus that of the reference frames (0: no more
  shimmering than the ground truth).

A metric with nothing to measure -- no covered pixel, no under-sampled pixel for
`aliasing_error`, no resolvable pixel for `blur` -- is NaN, never a perfect score; `nothing_to_measure`
says which and why, and a study's row records the pixel counts each metric was taken over
(``pixels``, ``undersampled_px``, ``resolvable_px``) and that note (``notes``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import colour
import numpy as np
from skimage.metrics import peak_signal_noise_ratio, structural_similarity

__all__ = [
    "METRICS",
    "Metric",
    "MetricInputs",
    "metric_names",
    "get_metric",
    "luminance",
    "undersampled_mask",
    "resolvable_mask",
    "aliasing_error",
    "moire_energy",
    "blur",
    "rmse",
    "psnr",
    "ssim",
    "delta_e",
    "flicker",
    "RESOLVABLE_PX",
    "nothing_to_measure",
]

#: A check at least this many pixels wide counts as resolvable for `blur` (Nyquist needs 2 pixels
#: per cycle, i.e. one per check; 2 leaves the transition band out).
RESOLVABLE_PX = 2.0

_REC709 = np.array([0.2126, 0.7152, 0.0722])


def luminance(image: np.ndarray) -> np.ndarray:
    """Relative luminance Y of linear Rec. 709 / sRGB primaries (float64)."""
    return np.asarray(image, dtype=np.float64)[..., :3] @ _REC709


def check_width_px(duv: np.ndarray, checks) -> np.ndarray:
    """Width of a check in pixels along the screen axis where it is smallest: 1 / (n |d(u, v)/dx|)
    maximised over both screen axes and both texture axes (duv in uv units per pixel)."""
    nu, nv = checks
    per_px = np.maximum(np.abs(duv[..., 0, :]) * nu, np.abs(duv[..., 1, :]) * nv).max(axis=-1)
    with np.errstate(divide="ignore"):
        return np.where(per_px > 0, 1.0 / per_px, np.inf)


def undersampled_mask(duv, checks, mask) -> np.ndarray:
    """Covered pixels whose footprint spans more than one check (check narrower than a pixel)."""
    return mask & (check_width_px(duv, checks) < 1.0)


def resolvable_mask(duv, checks, mask) -> np.ndarray:
    """Covered pixels where a check is at least `RESOLVABLE_PX` pixels wide."""
    return mask & (check_width_px(duv, checks) >= RESOLVABLE_PX)


def nothing_to_measure(mask, undersampled=None, resolvable=None) -> dict:
    """{metric: why} for the metrics that have no pixel to measure (and are therefore NaN)."""
    out = {}
    if not np.any(mask):
        why = "no covered pixel (the surface is not in view)"
        for m in METRICS:
            if m != "uv_error":  # a property of the interpolation, not of the pixels shown
                out[m] = why
        return out
    if undersampled is not None and not np.any(undersampled):
        out["aliasing_error"] = "no under-sampled pixel (every check is wider than a pixel)"
    if resolvable is not None and not np.any(resolvable):
        out["blur"] = f"no resolvable pixel (no check is {RESOLVABLE_PX:g} pixels wide)"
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


def blur(frame, reference, resolvable) -> float:
    """1 - G(frame) / G(reference), G the luminance gradient energy over resolvable pixels (whose
    right and lower neighbours are resolvable too); NaN where nothing is resolvable."""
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


def psnr(frame, reference, mask=None) -> float:
    """PSNR in dB of the luminance, data range 1 (scikit-image); inf for identical frames, NaN
    when ``mask`` is given and covers no pixel."""
    if mask is not None and not np.any(mask):
        return float("nan")
    f, r = luminance(frame), luminance(reference)
    if np.array_equal(f, r):
        return float("inf")
    return float(peak_signal_noise_ratio(r, f, data_range=1.0))


def ssim(frame, reference, mask=None) -> float:
    """Mean SSIM of the luminance, data range 1 (scikit-image, 7 x 7 window); NaN when ``mask``
    is given and covers no pixel."""
    if mask is not None and not np.any(mask):
        return float("nan")
    f, r = luminance(frame), luminance(reference)
    win = min(7, min(f.shape) - (1 - min(f.shape) % 2))
    if win < 3:
        return 1.0 if np.array_equal(f, r) else 0.0
    return float(structural_similarity(r, f, data_range=1.0, win_size=win))


def _lab(linear_rgb):
    xyz = colour.RGB_to_XYZ(np.clip(linear_rgb, 0, None), colour.RGB_COLOURSPACES["sRGB"], apply_cctf_decoding=False)
    return colour.XYZ_to_Lab(xyz)


def delta_e(frame, reference, mask) -> float:
    """Mean CIEDE2000 difference over covered pixels (colour-science), frames in linear sRGB."""
    if not mask.any():
        return float("nan")
    return float(np.mean(colour.delta_E(_lab(frame[mask]), _lab(reference[mask]), method="CIE 2000")))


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
    """What a metric may read of one (scenario, filter) cell: the frame, the reference, the
    pixel sets, and, on demand, the frames under sub-pixel motion (``moving()`` -> (frames,
    references, mask of pixels covered in every frame)) and the uv error of the interpolation."""

    image: np.ndarray
    reference: np.ndarray
    mask: np.ndarray
    undersampled: np.ndarray
    resolvable: np.ndarray
    moving: Callable | None = None
    uv_error: float = float("nan")


@dataclass(frozen=True)
class Metric:
    """One metric: ``compute(inputs) -> float``, the pixel set it is taken over (a column of the
    study's table: ``pixels``, ``undersampled_px``, ``resolvable_px``, ``flicker_px``), which way
    is better (``lower``, ``higher``, or ``zero`` for a signed measure whose ideal is 0), whether
    a study computes it by default, and its definition for the report."""

    name: str
    compute: Callable
    pixels: str
    direction: str
    definition: str
    default: bool = True
    needs_motion: bool = False


def _psnr_cell(x: MetricInputs) -> float:
    m = x.mask[..., None]
    return psnr(np.where(m, x.image, 0.0), np.where(m, x.reference, 0.0), x.mask)


def _flicker_cell(x: MetricInputs) -> float:
    frames, refs, common = x.moving()
    return flicker(frames, refs, common)


METRICS = {m.name: m for m in (
    Metric("aliasing_error", lambda x: aliasing_error(x.image, x.reference, x.undersampled), "undersampled_px", "lower",
           "RMS error against the reference over the under-sampled pixels (a check narrower than a pixel)"),
    Metric("moire", lambda x: moire_energy(x.image, x.reference, x.mask), "pixels", "lower",
           "spectral energy of the frame's luminance that the reference lacks, over the reference's energy"),
    Metric("blur", lambda x: blur(x.image, x.reference, x.resolvable), "resolvable_px", "zero",
           f"1 - gradient energy of the frame / of the reference where checks are at least {RESOLVABLE_PX:g} px wide "
           "(negative: extra, aliased detail)"),
    Metric("rmse", lambda x: rmse(x.image, x.reference, x.mask), "pixels", "lower", "RMS error over every covered pixel"),
    Metric("psnr", _psnr_cell, "pixels", "higher", "peak signal-to-noise ratio in dB (scikit-image, data range 1)"),
    Metric("ssim", lambda x: ssim(x.image, x.reference, x.mask), "pixels", "higher", "structural similarity of the luminance (scikit-image)"),
    Metric("delta_e", lambda x: delta_e(x.image, x.reference, x.mask), "pixels", "lower", "mean CIEDE2000 (colour-science)",
           default=False),
    Metric("flicker", _flicker_cell, "flicker_px", "lower",
           "temporal std of the luminance under sub-pixel camera motion minus the reference's", needs_motion=True),
    Metric("uv_error", lambda x: x.uv_error, "pixels", "lower",
           "RMS texel distance of the interpolated (u, v) from the exact values", default=False),
)}


def metric_names() -> list[str]:
    return list(METRICS)


def get_metric(name: str) -> Metric:
    """The metric registered as ``name``; an unknown name lists the valid ones."""
    from aliasing.errors import AliasingError, suggest

    if isinstance(name, str) and name in METRICS:
        return METRICS[name]
    raise AliasingError(f"unknown metric {name!r}{suggest(name, METRICS) if isinstance(name, str) else ''}; "
                        f"valid metrics: {', '.join(METRICS)}")
