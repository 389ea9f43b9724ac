"""Elliptical weighted average (Heckbert 1989) with a Gaussian weight, as in pbrt-v4.

Notes
-----
The footprint's two axes are the Jacobian's columns in (s, t) = (u, v) units, dst0 = J e_x,
dst1 = J e_y; the longer is the major axis. If minor * max_aniso < major the minor axis is scaled up
to major / max_aniso (bounding the work); a minor axis of length 0 falls back to bilinear at the
base level. The level is lambda = max(0, (L - 1) + log2(minor) + bias) (clamped), and the filter
blends EWA at floor(lambda) and floor(lambda) + 1; at the coarsest level (the footprint covers
the whole texture) the 1 x 1 level is returned, as pbrt does. Within a level of w x h texels, with the
footprint in texel units, the implicit ellipse A s^2 + B s t + C t^2 < 1 uses

    A = dst0_t^2 + dst1_t^2 + 1,   B = -2 (dst0_s dst0_t + dst1_s dst1_t),   C = dst0_s^2 + dst1_s^2 + 1,

divided by F = A C - B^2 / 4 (the "+1" adds a unit reconstruction radius so that the ellipse never
falls between texel centres). Each texel centre inside gets weight exp(-alpha r^2) - exp(-alpha)
with alpha = 2, read from a table as pbrt's MIPFilterLUT is, but of 1025 entries and interpolated
linearly (within 4.8e-7 of the exact weight; `gaussian_weight`), and the result is the weighted mean.

References
----------
.. [1] P. S. Heckbert, "Fundamentals of Texture Mapping and Image Warping", MS thesis, UC Berkeley,
   1989, section 3.5.8.
.. [2] pbrt-v4, ``src/pbrt/util/mipmap.cpp``, ``MIPMap::Filter`` and ``MIPMap::EWA``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from aliasing.filters._common import check_inputs, sample_on_row, shade_fused, texel_flat, pixel_jacobian
from aliasing.filters.descriptor import FilterDescriptor
from aliasing.jit import CHUNK, KERNEL, n_chunks
from aliasing.filters._mip import bilinear_in_level
from aliasing.filters.options import FilterOptions
from aliasing.filters.lod import column_length
from aliasing.footprint import FootprintShape
from aliasing.texture.wrap import REPEAT, wrap_index

__all__ = ["sample", "shade_pixels", "weights", "ALPHA", "DESCRIPTOR"]

ALPHA = 2.0
MAX_EXTENT = 2048.0


@njit(cache=True, inline="always")
def ewa_axes(j00, j01, j10, j11, w0, h0, max_aniso):
    """Major and minor axes (d0s, d0t, d1s, d1t) in (s, t) units with the minor one scaled up to
    major / max_aniso, the minor length after that clamp and the unclamped ratio major / minor."""
    d0s, d0t = j00 / w0, j10 / h0
    d1s, d1t = j01 / w0, j11 / h0
    l0 = column_length(d0s, d0t)
    l1 = column_length(d1s, d1t)
    if l0 < l1:
        d0s, d0t, d1s, d1t = d1s, d1t, d0s, d0t
        l0, l1 = l1, l0
    ratio = l0 / l1 if l1 > 0.0 else (math.inf if l0 > 0.0 else 1.0)
    if l1 * max_aniso < l0 and l1 > 0.0:
        scale = l0 / (l1 * max_aniso)
        d1s *= scale
        d1t *= scale
        l1 *= scale
    return d0s, d0t, d1s, d1t, l1, ratio


@njit(cache=True, inline="always")
def ewa_lambda(l1, n_levels, bias, min_lod, max_lod):
    """lambda = max(0, (L - 1) + log2(minor) + bias), clamped to [min_lod, min(max_lod, L - 1)] and
    then to the levels there are, [0, L - 1]: a negative min_lod or max_lod (or a bias of -inf)
    gives level 0, as the other MIP filters do, never a level below the pyramid."""
    lam = (n_levels - 1) + math.log2(l1) + bias
    lam = min(max(max(lam, 0.0), min_lod), min(max_lod, float(n_levels - 1)))
    return min(max(lam, 0.0), float(n_levels - 1)) if lam == lam else 0.0


@njit(cache=True)
def ewa_ellipse(s, t, d0s, d0t, d1s, d1t, w, h):
    """The implicit ellipse in a w x h level: centre (ss, tt) in texel-centre units, coefficients
    (A, B, C) normalised so that r^2 = A ds^2 + B ds dt + C dt^2 < 1 inside, and the texel range
    (s0, s1, t0, t1) of its bounding box."""
    ss = s * w - 0.5
    tt = t * h - 0.5
    a0s, a0t, a1s, a1t = d0s * w, d0t * h, d1s * w, d1t * h
    A = a0t * a0t + a1t * a1t + 1.0
    B = -2.0 * (a0s * a0t + a1s * a1t)
    C = a0s * a0s + a1s * a1s + 1.0
    inv_f = 1.0 / (A * C - B * B * 0.25)
    A *= inv_f
    B *= inv_f
    C *= inv_f
    det = -B * B + 4.0 * A * C
    inv_det = 1.0 / det
    u_sqrt = math.sqrt(max(det * C, 0.0))
    v_sqrt = math.sqrt(max(A * det, 0.0))
    # the ellipse's bounding box, at most MAX_EXTENT texels across (only reachable with a huge
    # max_aniso: the level choice keeps the minor axis near one texel)
    ru = min(2.0 * inv_det * u_sqrt, MAX_EXTENT)
    rv = min(2.0 * inv_det * v_sqrt, MAX_EXTENT)
    s0 = np.int64(math.ceil(ss - ru))
    s1 = np.int64(math.floor(ss + ru))
    t0 = np.int64(math.ceil(tt - rv))
    t1 = np.int64(math.floor(tt + rv))
    return ss, tt, A, B, C, s0, s1, t0, t1


#: Entries of `WEIGHT_TABLE` per unit of r^2.
WEIGHT_STEPS = 1024
#: The weight exp(-ALPHA r^2) - exp(-ALPHA) at r^2 = k / WEIGHT_STEPS, k = 0 .. WEIGHT_STEPS (the
#: last is 0: the weight falls to zero at the ellipse's edge).
WEIGHT_TABLE = np.exp(-ALPHA * (np.arange(WEIGHT_STEPS + 1) / WEIGHT_STEPS)) - np.exp(-ALPHA)
#: How far `gaussian_weight` may be from the exact weight: linear interpolation's h^2 / 8 max |f''|
#: with h = 1 / WEIGHT_STEPS and f'' = ALPHA^2 exp(-ALPHA r^2) <= ALPHA^2 (4.8e-7), and a few
#: roundings of values below 1.
WEIGHT_ERROR = ALPHA * ALPHA / (8.0 * WEIGHT_STEPS * WEIGHT_STEPS) + 1e-15


@njit(cache=True, inline="always")
def gaussian_weight(r2):
    """The texel weight exp(-ALPHA r^2) - exp(-ALPHA) for 0 <= r^2 <= 1, interpolated linearly in
    `WEIGHT_TABLE` (within `WEIGHT_ERROR`, never negative: the chords of a convex function lie
    above it). pbrt-v4 reads its 128-entry MIPFilterLUT without interpolation (within ~1.6e-2).
    ``math.exp`` per texel was a third of an EWA frame: the example 1024^2 frame took 407 ms with
    it and 273-280 ms with this (paired runs, the 2-core machine), its colours moving by 1.5e-7 at
    most there (each level's mean moves by at most WEIGHT_ERROR n / sum(w) times the range of its
    n texels' values). An inline exp accurate to 1 ulp (a table and a polynomial) was no faster
    than the libm call: the loop's inside test mispredicts at the ellipse's edges, exposing any
    chain's latency."""
    x = r2 * WEIGHT_STEPS
    k = min(max(np.int64(x), 0), WEIGHT_STEPS - 1)
    lo = WEIGHT_TABLE[np.uint64(k)]
    return lo + (x - k) * (WEIGHT_TABLE[np.uint64(k + 1)] - lo)


@njit(cache=True)
def gaussian_weights(r2):
    """`gaussian_weight` of each r^2 (`weights`, the tests)."""
    out = np.empty(r2.shape[0])
    for k in range(r2.shape[0]):
        out[k] = gaussian_weight(r2[k])
    return out


@njit(cache=True, inline="always")
def row_terms(B, C, dt):
    """(B dt, C dt^2) of a texel row dt from the ellipse's centre: along it
    r^2 = A ds^2 + B ds dt + C dt^2 is evaluated as (A ds + B dt) ds + C dt^2, the row's terms
    computed once (`_ewa_level`, `weights`: the same expression, so the same texels)."""
    return B * dt, C * dt * dt


@njit(cache=True, inline="always")
def _ewa_level(buf, off, widths, heights, nc, lev, s, t, d0s, d0t, d1s, d1t, mode, border):
    """EWA in one level: (m0, m1, m2, m3, texels read), the weighted mean per channel (unused
    channels 0). Read from the packed levels by index and returned, not added into an array:
    neither a per-level array view nor a scratch array per pixel. Inlined into the pixel loop at
    one call site, the two levels a loop over it: inlined at two call sites it took the ewa
    kernels' first compile from 26 to 95 s; not inlined, the frame ran 1.06x slower. A box that
    lies within one period of a repeating level is read by index directly, without wrapping or
    the border test per texel: with `row_terms` and the diagnostics written only when asked for,
    the example 1024^2 frame ran 1.07-1.18x faster (four paired runs, the 2-core machine; its uv
    span 3-17 periods, so few boxes lie inside [0, w) x [0, h) itself). Tried
    and dropped (paired): each row's span of the sheared ellipse (36 instead of 82 iterations a
    pixel, 0.98-1.02x: the cost is per row and per inside texel, not per box texel), r^2 updated
    by differences along a row (0.99x), and four channel lanes read unconditionally from a padded
    buffer (1.00x; LLVM did not vectorise them)."""
    w = widths[lev]
    h = heights[lev]
    base = off[lev]
    ss, tt, A, B, C, s0, s1, t0, t1 = ewa_ellipse(s, t, d0s, d0t, d1s, d1t, w, h)
    # weighted mean accumulated relative to the texel nearest the centre: exact for a constant texture
    ri = wrap_index(np.int64(math.floor(ss + 0.5)), w, mode)
    rj = wrap_index(np.int64(math.floor(tt + 0.5)), h, mode)
    r0 = texel_flat(buf, base, w, ri, rj, nc, 0, border)
    r1 = texel_flat(buf, base, w, ri, rj, nc, 1, border) if nc > 1 else 0.0
    r2_ = texel_flat(buf, base, w, ri, rj, nc, 2, border) if nc > 2 else 0.0
    r3 = texel_flat(buf, base, w, ri, rj, nc, 3, border) if nc > 3 else 0.0
    # one scalar sum per channel (at most four), kept in registers across the texel loop
    s0_ = 0.0
    s1_ = 0.0
    s2_ = 0.0
    s3_ = 0.0
    sum_w = 0.0
    count = 0
    # the box within one period of the level (a repeating texture's whole periods taken off) or,
    # in the other modes, inside the level: its texels read by index, without wrapping each one
    # or testing it for the border colour
    ws0 = wrap_index(s0, w, mode) if mode == REPEAT else s0
    wt0 = wrap_index(t0, h, mode) if mode == REPEAT else t0
    if ws0 >= 0 and ws0 + (s1 - s0) < w and wt0 >= 0 and wt0 + (t1 - t0) < h:
        # texel (i, j) at base + ((j - t0 + wt0) w + i - s0 + ws0) nc
        for it in range(t0, t1 + 1):
            bdt, cdt = row_terms(B, C, it - tt)
            row = base + ((it - t0 + wt0) * w + ws0 - s0) * nc
            for i_s in range(s0, s1 + 1):
                ds = i_s - ss
                r2 = (A * ds + bdt) * ds + cdt
                if r2 < 1.0:
                    wgt = gaussian_weight(r2)
                    q = np.uint64(row + i_s * nc)
                    s0_ += wgt * (np.float64(buf[q]) - r0)
                    if nc > 1:
                        s1_ += wgt * (np.float64(buf[q + np.uint64(1)]) - r1)
                        if nc > 2:
                            s2_ += wgt * (np.float64(buf[q + np.uint64(2)]) - r2_)
                            if nc > 3:
                                s3_ += wgt * (np.float64(buf[q + np.uint64(3)]) - r3)
                    sum_w += wgt
                    count += 1
    else:
        for it in range(t0, t1 + 1):
            bdt, cdt = row_terms(B, C, it - tt)
            jj = wrap_index(it, h, mode)
            for i_s in range(s0, s1 + 1):
                ds = i_s - ss
                r2 = (A * ds + bdt) * ds + cdt
                if r2 < 1.0:
                    wgt = gaussian_weight(r2)
                    ii = wrap_index(i_s, w, mode)
                    s0_ += wgt * (texel_flat(buf, base, w, ii, jj, nc, 0, border) - r0)
                    if nc > 1:
                        s1_ += wgt * (texel_flat(buf, base, w, ii, jj, nc, 1, border) - r1)
                        if nc > 2:
                            s2_ += wgt * (texel_flat(buf, base, w, ii, jj, nc, 2, border) - r2_)
                            if nc > 3:
                                s3_ += wgt * (texel_flat(buf, base, w, ii, jj, nc, 3, border) - r3)
                    sum_w += wgt
                    count += 1
    if sum_w > 0.0:
        return r0 + s0_ / sum_w, r1 + s1_ / sum_w, r2_ + s2_ / sum_w, r3 + s3_ / sum_w, count
    # cannot happen with the unit radius; keep the result defined: bilinear in the level
    return bilinear_in_level(buf, off, widths, heights, nc, lev, s, t, mode, border) + (4,)


@njit(**KERNEL)
def _ewa_rows(k0, k1, buf, off, widths, heights, nc, n_levels, uv_image, jac, idx, jw, jh, w0, h0, max_aniso, bias, min_lod, max_lod, mode,
              border, image, record, lam_out, ratio_out, texels_out):
    uv = uv_image.reshape(-1, 2)
    out = image.reshape(-1, image.shape[2])
    q = widths.shape[0] - 1  # the coarsest level packed
    for k in range(np.uint64(k0), np.uint64(k1)):
        p = np.uint64(idx[k])
        u = uv[p, 0]
        v = uv[p, 1]
        j00, j01, j10, j11 = pixel_jacobian(jac, uv, p, jw, jh)
        d0s, d0t, d1s, d1t, l1, ratio = ewa_axes(j00, j01, j10, j11, w0, h0, max_aniso)
        if l1 == 0.0:
            lam = 0.0
            a0, a1, a2, a3 = bilinear_in_level(buf, off, widths, heights, nc, 0, u, v, mode, border)
            n_read = 4
        else:
            lam = ewa_lambda(l1, n_levels, bias, min_lod, max_lod)
            if lam >= n_levels - 1 and q == n_levels - 1:
                # the footprint covers the whole texture: the coarsest level's texel (pbrt does the same)
                a0, a1, a2, a3 = bilinear_in_level(buf, off, widths, heights, nc, q, u, v, mode, border)
                n_read = 1
            else:
                il = np.int64(math.floor(lam))
                f = lam - il
                i0 = min(il, q)
                i1 = min(il + 1, q)
                # (1 - f) EWA in level i0 + f EWA in level i1, i1 not read when f = 0
                a0 = a1 = a2 = a3 = 0.0
                n_read = 0
                for second in range(2):
                    if second and not f > 0.0:
                        break
                    share = f if second else 1.0 - f
                    m0, m1, m2, m3, n_lev = _ewa_level(buf, off, widths, heights, nc, i1 if second else i0, u, v, d0s, d0t, d1s, d1t, mode,
                                                       border)
                    a0 += share * m0
                    a1 += share * m1
                    a2 += share * m2
                    a3 += share * m3
                    n_read += n_lev
        if record:  # the diagnostics, when asked for (three arrays the size of the frame)
            lam_out[k] = lam
            ratio_out[k] = ratio
            texels_out[k] = n_read
        out[p, 0] = a0
        if nc > 1:
            out[p, 1] = a1
            if nc > 2:
                out[p, 2] = a2
                if nc > 3:
                    out[p, 3] = a3
        for ch in range(nc, out.shape[1]):
            out[p, np.uint64(ch)] = a0  # grey textures fill every channel


@njit(parallel=True, **KERNEL)
def _ewa_kernel(buf, off, widths, heights, nc, n_levels, uv_image, jac, idx, jw, jh, w0, h0, max_aniso, bias, min_lod, max_lod, mode, border,
                image, record, lam_out, ratio_out, texels_out):
    n = idx.shape[0]
    for c in prange(n_chunks(n)):
        _ewa_rows(c * CHUNK, min(n, (c + 1) * CHUNK), buf, off, widths, heights, nc, n_levels, uv_image, jac, idx, jw, jh, w0, h0, max_aniso,
                  bias, min_lod, max_lod, mode, border, image, record, lam_out, ratio_out, texels_out)


@njit(**KERNEL)
def _minor_axis_rows(k0, k1, jac, uv, idx, jw, jh, w0, h0, max_aniso):
    top = 0.0
    for k in range(np.uint64(k0), np.uint64(k1)):
        p = np.uint64(idx[k])
        j00, j01, j10, j11 = pixel_jacobian(jac, uv, p, jw, jh)
        top = max(top, ewa_axes(j00, j01, j10, j11, w0, h0, max_aniso)[4])  # the kernel's minor axis, the same bits
    return top


@njit(parallel=True, **KERNEL)
def _minor_axes(jac, uv_image, idx, jw, jh, w0, h0, max_aniso, tops):
    """``tops[c]``: the largest minor axis (in (s, t) units, at least major / max_aniso) of range
    c of the pixels, what sets the coarsest level a frame can ask for; each range's largest
    kept as `aliasing.filters._mip`'s LOD pass keeps its largest lambda, no per-pixel array."""
    uv = uv_image.reshape(-1, 2)
    n = idx.shape[0]
    for c in prange(n_chunks(n)):
        tops[c] = _minor_axis_rows(c * CHUNK, min(n, (c + 1) * CHUNK), jac, uv, idx, jw, jh, w0, h0, max_aniso)


def _shade(texture, uv_image, jac, idx, jw, jh, image, options, diagnostics):
    """The one body of `sample` and `shade_pixels`: EWA from the uv buffer and the Jacobian's terms in place,
    written into ``image`` at the flat pixel indices ``idx``."""
    pyr = texture.mip(options.linear_light)
    L = pyr.n_levels
    n = len(idx)
    w0, h0 = float(texture.width), float(texture.height)
    # the coarsest level any pixel can ask for: the kernel's own lambda of the largest minor axis
    # (lambda grows with it; a zero axis reads level 0)
    tops = np.zeros(n_chunks(n))
    _minor_axes(jac, uv_image, idx, jw, jh, w0, h0, float(options.max_aniso), tops)
    minor = float(tops.max()) if n else 0.0
    lam_top = ewa_lambda(minor, L, options.lod_bias, options.min_lod, options.max_lod) if minor > 0.0 else 0.0
    top = int(min(L - 1, math.floor(lam_top) + 1))
    buf, off, widths, heights = pyr.packed(top)
    record = diagnostics is not None
    m = n if record else 1
    lam = np.empty(m)
    ratio = np.empty(m)
    texels = np.empty(m, dtype=np.int64)
    _ewa_kernel(buf, off, widths, heights, texture.channels, L, uv_image, jac, idx, jw, jh, w0, h0, options.max_aniso, options.lod_bias,
                options.min_lod, options.max_lod, texture.wrap_code, texture.border_linear, image, record, lam, ratio, texels)
    if record:
        diagnostics.update(lod=lam, anisotropy=ratio, texels=texels)


def sample(texture, uv, jacobian, *, options=None, diagnostics=None) -> np.ndarray:
    """EWA lookups at uv (N, 2) with Jacobians (N, 2, 2) in texels per pixel; (N, C) float64.

    ``diagnostics``, if a dict, receives ``lod``, ``anisotropy`` (major / minor, before the clamp)
    and ``texels`` (texels read) per pixel.
    """
    options = options or FilterOptions()
    if texture.channels > 4:
        raise ValueError("ewa supports at most 4 channels")
    return sample_on_row(_shade, texture, uv, jacobian, options, diagnostics)[0]


def shade_pixels(texture, fragments, idx, image, options, diagnostics=None) -> bool:
    """The renderer's fused pass (`aliasing.filters._common.shade_fused`); False where it does not apply."""
    return shade_fused(_shade, texture, fragments, idx, image, options, diagnostics)


def weights(texture, uv, jacobian, *, options=None) -> list[dict]:
    """The texels one EWA lookup reads and their normalised weights, level by level: a list of
    ``{"level", "size", "ellipse", "s", "t", "weight"}``: the level's (w, h), its ellipse
    (ss, tt, A, B, C) in texel-centre units, unwrapped texel indices and weights summing to the
    level's share of the blend (1 - f and f). The same axes, level and ellipse as
    `sample` (`ewa_axes`, `ewa_lambda`, `ewa_ellipse`), for showing what the filter keeps; the
    fallbacks (a degenerate minor axis, the coarsest level) return an empty list."""
    options = options or FilterOptions()
    uv, jac = check_inputs(texture, np.atleast_2d(uv), np.reshape(jacobian, (-1, 2, 2)))
    if len(uv) != 1:
        raise ValueError(f"ewa.weights takes one lookup, got {len(uv)}")
    L = texture.mip(options.linear_light).n_levels
    d0s, d0t, d1s, d1t, l1, _ = ewa_axes(*jac[0].ravel(), float(texture.width), float(texture.height), options.max_aniso)
    if l1 == 0.0:
        return []
    lam = ewa_lambda(l1, L, options.lod_bias, options.min_lod, options.max_lod)
    if lam >= L - 1:
        return []
    il = int(math.floor(lam))
    f = lam - il
    out = []
    for lev, share in ((il, 1.0 - f), (min(il + 1, L - 1), f)):
        if share <= 0.0:
            continue
        w, h = texture.mip(options.linear_light).size(lev)
        ss, tt, A, B, C, s0, s1, t0, t1 = ewa_ellipse(uv[0, 0], uv[0, 1], d0s, d0t, d1s, d1t, w, h)
        si, ti = np.meshgrid(np.arange(s0, s1 + 1), np.arange(t0, t1 + 1))
        ds = si - ss
        bdt, cdt = row_terms(B, C, ti - tt)
        r2 = (A * ds + bdt) * ds + cdt  # `_ewa_level`'s expression, the same bits
        inside = r2 < 1.0
        wgt = gaussian_weights(r2[inside])
        out.append({"level": lev, "size": (w, h), "ellipse": (ss, tt, A, B, C), "s": si[inside], "t": ti[inside],
                    "weight": share * wgt / wgt.sum()})
    return out


def contour(entry, width: int, height: int, n: int = 96) -> np.ndarray:
    """The boundary r^2 = 1 of one level's ellipse (an entry of `weights`) in base-level texels of
    a width x height texture: with Q = [[A, B/2], [B/2, C]] = L L^T, the points L^-T (cos a, sin a)
    have r^2 = 1."""
    ss, tt, a, b, c = entry["ellipse"]
    lw, lh = entry["size"]
    chol = np.linalg.cholesky(np.array([[a, b / 2], [b / 2, c]]))
    ang = np.linspace(0, 2 * np.pi, n + 1)[:-1]
    d = np.linalg.solve(chol.T, np.stack([np.cos(ang), np.sin(ang)]))
    return np.stack([(ss + d[0] + 0.5) * width / lw, (tt + d[1] + 0.5) * height / lh], 1)


def view(texture, uv, jacobian, options) -> FootprintShape:
    """The ellipse at each level EWA reads and the texels inside it, coloured by weight (`weights`)."""
    options = options or FilterOptions()
    d = {}
    sample(texture, uv, jacobian, options=options, diagnostics=d)
    lam = float(d["lod"][0])
    entries = weights(texture, uv, jacobian, options=options)
    pts, wgt = np.zeros((0, 2)), np.zeros(0)
    for entry in entries:
        lw, lh = entry["size"]
        sx, sy = texture.width / lw, texture.height / lh
        pts = np.vstack([pts, np.stack([(entry["s"] + 0.5) * sx, (entry["t"] + 0.5) * sy], 1)])
        wgt = np.concatenate([wgt, entry["weight"]])
    curves = tuple((contour(entry, texture.width, texture.height), "ellipse" if k == 0 else "ellipse_next")
                   for k, entry in enumerate(entries))
    if len(entries) > 1:
        caption = f"level {lam:.2f}, {len(wgt)} texels (2 levels)"
    elif entries:
        caption = f"level {lam:.2f}, {len(wgt)} texels"
    else:
        caption = f"level {lam:.2f}: coarsest level or degenerate axis, one texel"
    return FootprintShape("EWA: ellipse and weights", caption, curves=curves, points=pts, point_style="weighted", weights=wgt,
                          grid=((entries[0]["level"],) * 2 if entries else (0, 0)), values={"lod": lam, "entries": entries})


DESCRIPTOR = FilterDescriptor(
    "ewa", sample, reads=frozenset({"footprint", "mip"}), storage="4/3", cost=20.0, diagnostics=("lod", "anisotropy", "texels"),
    shade=shade_pixels, compile_cost=11.0, citation="Heckbert 1989, section 3.5.8; pbrt-v4 MIPMap::EWA",
    summary="Heckbert's elliptical weighted average, Gaussian weight, as in pbrt-v4", view=view,
    honours=("lod_bias", "min_lod", "max_lod", "max_aniso", "derivatives", "linear_light"))
