"""Does a frame made elsewhere line up with the scene? The check every peer frame passes and
``aliasing score`` runs first, naming the likely mismatch instead of scoring a bad frame.

The frame is compared with this project's own bilinear frame of the same scene (the filter
closest to what any renderer does where it magnifies), on the pixels both cover, away from the
silhouettes. Each hypothesis transforms the frame (or names our frame of a variant scene) and the
smallest difference wins:

============================  ===================================================================
hypothesis                    what it catches
============================  ===================================================================
aligned                       the frame as given
mirrored left-right           x or handedness reversed (a left-handed camera, x = -x)
upside down                   rows counted from the bottom (GL's read-back unflipped)
texture v flipped             v running from the bottom texture row (OpenGL's t = 1 - v habit)
texture u flipped             u reversed
shifted half a pixel (dir)    pixel centres at integers instead of c + 1/2
shifted one pixel (dir)       an off-by-one in the viewport or the principal point
sRGB-encoded                  a display-encoded frame where linear light is expected
============================  ===================================================================

Differences are the mean absolute difference after a 3 x 3 box blur (so filters that alias
differently still agree on the picture; a half-pixel shift of an edge survives the blur) over
covered pixels two pixels or more from a silhouette. A hypothesis other than "aligned" is the
verdict only where it explains the frame at least twice as well (``RATIO``) and "aligned" is off
by more than ``FLOOR`` (frames that agree that closely are aligned whatever else fits): a
symmetric scene, where the mirror fits as well, stays "aligned". Coverage, where the frame has it,
must agree with ours except within one pixel of a silhouette (``COVERAGE``). Square frames are
also tried transposed, and any frame as 8-bit code values (0..255, linear or sRGB) read as light.

Before any comparison, a frame holding NaN or inf pixels is refused, with their count: no metric
of it would mean anything (the mean difference itself would be NaN and pass every rule).

The ceiling. The rules above are relative: a frame of another scene (another obliquity, rotation,
field of view), a black one or a transposed one fits no hypothesis better than "aligned" and would
pass. So "aligned" also needs the difference below an absolute ceiling derived from the scene
(`ceiling`). A frame of this scene is some filter's picture of it; filters range from no
prefilter at all (point sampling: the most aliased) to more blur than any renderer's default
(trilinear one level coarser, a box twice the footprint's major axis: ``lod_bias = +1``). We render
those two brackets ourselves and take their differences from our bilinear frame, D_point and
D_blur (same blur, same pixels). A renderer's frame differs from ours by its aliasing (at most
about point's, whose samples land anywhere in the footprint) or its blur (at most about the
over-blurred bracket's). A factor of 2 over the larger bracket holds every right frame of every
method measured (docs/benchmarks-log.md, "The alignment ceiling"), with

    ceiling = CEILING_FACTOR * max(D_point, D_blur) + FLOOR + contrast / 255,

with ``contrast`` the largest range of the scene's texels (and border colour) over a channel, so
that an 8-bit frame's rounding (half a code, at most about 1/255 of the range once decoded) and a
constant texture (both brackets 0) never refuse a right frame. Without brackets (a caller that has
none) the ceiling is the contrast itself plus FLOOR: no two frames of the scene, each within the
range of its texels, differ by more. A frame beyond the ceiling is "constant" where it shows one
value over the compared pixels (a renderer that drew no texture: a black frame), else "another
scene".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from aliasing.errors import AlignmentError
from aliasing.texture.colour_space import decode, encode

__all__ = ["Alignment", "diagnose", "check_aligned", "ceiling", "RATIO", "FLOOR", "COVERAGE", "CEILING_FACTOR"]

#: how much better a mismatch must explain the frame than "aligned" to be the verdict
RATIO = 0.5
#: below this mean absolute difference (linear light, after the blur) a frame is aligned
FLOOR = 2e-3
#: least fraction of pixels off the silhouettes' one-pixel band whose coverage agrees
COVERAGE = 0.995
#: how far past the larger of our two bracketing frames' differences a frame of the scene may be (`ceiling`)
CEILING_FACTOR = 2.0

FIXES = {
    "mirrored left-right": "the camera's x axis is reversed (a left-handed camera?): x runs to the right, y up, z forward",
    "upside down": "rows are counted from the bottom: row 0 is the top of the frame (flip the read-back)",
    "texture v flipped": "v runs from the bottom of the texture: v = 0 is texture row 0, the top (do not flip t = 1 - v)",
    "texture u flipped": "u is reversed: u = 0 is texture column 0, the left edge",
    "sRGB-encoded": "the frame holds display-encoded values: write linear light (EXR), or decode it before scoring",
    "transposed": "rows and columns are swapped: store the frame as H rows of W pixels, row 0 at the top (not W x H)",
    "8-bit values (0..255)": "the frame holds 8-bit code values read as linear light: divide by 255, or write float linear light (EXR)",
    "8-bit sRGB values (0..255)": "the frame holds 8-bit sRGB code values read as linear light: divide by 255 and decode sRGB, "
                                  "or write float linear light (EXR)",
}


@dataclass(frozen=True)
class Alignment:
    """The verdict ("aligned" or the likely mismatch), the difference under each hypothesis, the
    coverage agreement (NaN where the frame has no coverage) and the pixels compared."""

    verdict: str
    errors: dict = field(default_factory=dict)
    coverage_agreement: float = float("nan")
    pixels: int = 0
    message: str = ""

    @property
    def aligned(self) -> bool:
        return self.verdict == "aligned"


def _erode(m: np.ndarray, k: int = 1) -> np.ndarray:
    for _ in range(k):
        p = np.pad(m, 1, constant_values=False)
        m = p[1:-1, 1:-1] & p[:-2, 1:-1] & p[2:, 1:-1] & p[1:-1, :-2] & p[1:-1, 2:]
    return m


def _dilate(m: np.ndarray) -> np.ndarray:
    p = np.pad(m, 1, constant_values=False)
    return p[1:-1, 1:-1] | p[:-2, 1:-1] | p[2:, 1:-1] | p[1:-1, :-2] | p[1:-1, 2:]


def _blur(img: np.ndarray) -> np.ndarray:
    """3 x 3 box blur, edges replicated."""
    p = np.pad(img, ((1, 1), (1, 1), (0, 0)), mode="edge")
    h, w = img.shape[:2]
    return sum(p[i:i + h, j:j + w] for i in range(3) for j in range(3)) / 9.0


def _shift(img: np.ndarray, dx: float, dy: float) -> np.ndarray:
    """``img`` sampled (dx, dy) pixels further right/down (linear interpolation, edges replicated):
    what a renderer shows when its pixel centres sit (dx, dy) away from ours."""
    out = img
    for axis, d in ((1, dx), (0, dy)):
        if d == 0:
            continue
        n = int(np.floor(d))
        f = d - n
        a = _roll(out, n, axis)
        b = _roll(out, n + 1, axis)
        out = (1 - f) * a + f * b
    return out


def _roll(img, n, axis):
    """img[i + n] along ``axis`` with the edge replicated."""
    idx = np.clip(np.arange(img.shape[axis]) + n, 0, img.shape[axis] - 1)
    return np.take(img, idx, axis=axis)


def _coverage_verdict(coverage, mask) -> tuple[float, str]:
    band = _dilate(mask) & ~_erode(mask)
    off = ~band
    agree = float(np.mean(coverage[off] == mask[off])) if off.any() else 1.0
    if agree >= COVERAGE:
        return agree, ""
    tests = {"mirrored left-right": coverage[:, ::-1], "upside down": coverage[::-1]}
    if coverage.shape[0] == coverage.shape[1]:
        tests["transposed"] = coverage.T
    for what, c in tests.items():
        if np.mean(c[off] == mask[off]) >= COVERAGE:
            return agree, what
    return agree, "coverage"


def ceiling(brackets: dict, contrast: float | None) -> float:
    """The largest mean difference (after the blur, on the compared pixels) a frame of the scene
    may have from our bilinear frame: ``CEILING_FACTOR * max(brackets) + FLOOR + contrast / 255``,
    ``brackets`` {name: that difference of our own bracketing frame} (the module docstring's
    D_point and D_blur); without brackets ``contrast + FLOOR``; inf with neither."""
    if brackets:
        return CEILING_FACTOR * max(brackets.values()) + FLOOR + (contrast or 0.0) / 255.0
    return math.inf if contrast is None else float(contrast) + FLOOR


def _non_finite(img) -> Alignment | None:
    """"non-finite" for a frame holding NaN or inf, or finite values past `limits.MAX_COLOUR`
    (light of no scene, whose squares would overflow every metric); None for a frame of numbers."""
    from aliasing.limits import MAX_COLOUR

    bad = ~np.isfinite(img).all(axis=2)
    n = int(bad.sum())
    if not n:
        with np.errstate(invalid="ignore"):
            huge = (np.abs(img) > MAX_COLOUR).any(axis=2)
        if not huge.any():
            return None
        r, c = (int(x) for x in np.argwhere(huge)[0])
        return Alignment("non-finite", message=f"holds {int(huge.sum())} pixels beyond +-{MAX_COLOUR:g} (the first at column {c}, "
                                              f"row {r}: {float(np.abs(img[r, c]).max()):g}): not linear light of any scene, no "
                                              f"metric of such a frame means anything")
    r, c = (int(x) for x in np.argwhere(bad)[0])
    return Alignment("non-finite", message=f"holds NaN or inf in {n} of its {bad.size} pixels (the first at column {c}, row {r}): "
                                          f"every pixel must be finite, no metric of such a frame means anything (check the "
                                          f"renderer's output for a division by zero or an unwritten buffer)")


def diagnose(image, ours, mask, *, coverage=None, variants=None, brackets=None, contrast=None) -> Alignment:
    """The likely alignment of ``image`` (H, W, >=3) with ``ours`` (our bilinear frame of the
    scene, (H, W, 3)) on ``mask`` (our coverage). ``coverage``: the pixels the frame covers, if
    known; ``variants``: {hypothesis: our frame of a variant scene} (e.g. "texture v flipped");
    ``brackets``: {name: our frame of the scene by a bracketing filter} and ``contrast`` (the
    scene's largest texel range over a channel), for the absolute ceiling (`ceiling`). A frame
    holding NaN or inf is "non-finite" before anything else is compared."""
    image = np.asarray(image, dtype=np.float64)
    mask = np.asarray(mask, bool)
    if image.ndim == 2:
        image = image[:, :, None]
    if image.shape[:2] != mask.shape:
        h, w = mask.shape
        got_h, got_w = image.shape[:2]
        extra = " (transposed: width and height swapped)" if (got_h, got_w) == (w, h) else ""
        return Alignment("wrong size", message=f"the frame is {got_w}x{got_h} but the scene's camera renders {w}x{h}{extra}; "
                                               f"render at camera.resolution = [{w}, {h}]")
    img = image[:, :, :3] if image.shape[2] >= 3 else np.repeat(image[:, :, :1], 3, axis=2)
    bad = _non_finite(image)
    if bad is not None:
        return bad
    agree, cov_what = (float("nan"), "") if coverage is None else _coverage_verdict(np.asarray(coverage, bool), mask)
    if cov_what:
        msg = (f"its coverage is {cov_what}: " + FIXES[cov_what]) if cov_what in FIXES else (
            f"its coverage agrees with the scene's at only {agree:.1%} of the pixels off the silhouettes: check the field of view "
            f"(vertical, fov_y), the aspect W/H, the near plane and the camera's position and look-at")
        return Alignment(cov_what if cov_what in FIXES else "coverage differs", coverage_agreement=agree, message=msg)
    inner = _erode(mask if coverage is None else mask & np.asarray(coverage, bool), 2)
    if not inner.any():
        return Alignment("aligned", coverage_agreement=agree, message="nothing to compare: no pixel away from the silhouettes")
    ob = _blur(ours)
    hyps = {"aligned": img, "mirrored left-right": img[:, ::-1], "upside down": img[::-1]}
    for dx, dy, what in ((0.5, 0, "right"), (-0.5, 0, "left"), (0, 0.5, "down"), (0, -0.5, "up")):
        hyps[f"shifted half a pixel {what}"] = _shift(img, dx, dy)
    for dx, dy, what in ((1, 0, "right"), (-1, 0, "left"), (0, 1, "down"), (0, -1, "up")):
        hyps[f"shifted one pixel {what}"] = _shift(img, dx, dy)
    if img.shape[0] == img.shape[1]:
        hyps["transposed"] = img.transpose(1, 0, 2)
    if np.max(img[inner]) > 2.0 * max(float(np.max(ours[inner])), 1.0 / 255):  # values past the scene's: 8-bit codes?
        hyps["8-bit values (0..255)"] = img / 255.0
        hyps["8-bit sRGB values (0..255)"] = decode(np.clip(img / 255.0, 0.0, 1.0), "srgb")
    errors = {k: float(np.mean(np.abs(_blur(v) - ob)[inner])) for k, v in hyps.items()}
    errors["sRGB-encoded"] = float(np.mean(np.abs(_blur(img) - _blur(encode(np.clip(ours, 0, None), "srgb")))[inner]))
    for k, v in (variants or {}).items():
        errors[k] = float(np.mean(np.abs(_blur(img) - _blur(np.asarray(v, float)))[inner]))
    spread = {k: float(np.mean(np.abs(_blur(np.asarray(v, float)) - ob)[inner])) for k, v in (brackets or {}).items()}
    top = ceiling(spread, contrast)
    best = min(errors, key=errors.get)
    base = errors["aligned"]
    n = int(inner.sum())
    if best != "aligned" and base > FLOOR and errors[best] < RATIO * base and errors[best] <= top:
        fix = FIXES.get(best, "pixel centres are at (c + 1/2, r + 1/2), the frame's column c = W/2 + x', row r = H/2 - y'")
        return Alignment(best, errors, agree, n, f"it looks {best} (mean difference {errors[best]:.4f} that way against {base:.4f} as given): {fix}")
    if base > top:
        why = (f"its mean difference from our bilinear frame is {base:.4f}, above the {top:.4f} any frame of this scene can have "
               + (f"({CEILING_FACTOR:g} x the larger of our point-sampled and over-blurred frames' differences, {max(spread.values()):.4f}, "
                  f"plus rounding)"
                  if spread else "(the texels' contrast)"))
        shown = img[inner]

        def flat(a):
            return float(np.max(np.ptp(a, axis=0))) <= 1e-6 * max(1.0, float(np.max(np.abs(a))))

        if flat(shown) and not flat(ours[inner]):
            return Alignment("constant", errors, agree, n, f"it is one constant colour {tuple(round(float(x), 4) for x in shown[0])} where "
                                                           f"the scene shows its texture ({why}): the renderer drew no texture (could it "
                                                           f"not use it: too large, an unsupported format?)")
        return Alignment("another scene", errors, agree, n, f"it matches no frame of this scene: {why}; is it a frame of another scene "
                                                            f"(camera, field of view, an object's distance, obliquity or rotation) or of "
                                                            f"another texture?")
    return Alignment("aligned", errors, agree, n, f"aligned (mean difference {base:.4f} from our bilinear frame)")


def check_aligned(image, ours, mask, *, coverage=None, variants=None, brackets=None, contrast=None,
                  what: str = "the frame") -> Alignment:
    """`diagnose`, raising `AlignmentError` ("<what> does not line up with the scene: ...") unless aligned."""
    a = diagnose(image, ours, mask, coverage=coverage, variants=variants, brackets=brackets, contrast=contrast)
    if a.verdict == "non-finite":
        raise AlignmentError(f"{what} {a.message}")
    if not a.aligned:
        raise AlignmentError(f"{what} does not line up with the scene: {a.message}")
    return a
