"""Ground truth: what each pixel should show, with its own measured error.

The reference gives each covered pixel the average of the texture's continuous pattern over the
pixel's footprint (a box pixel filter): the pixel square [c, c+1) x [r, r+1) mapped onto the
surface through the exact projective map of the pixel-centre triangle's plane
(`aliasing.raster.projective`). The pattern is piecewise constant -- the analytic checkerboard's
checks when the texture knows them (`Texture.analytic`), else its texels (box reconstruction) --
and wrapped by the texture's wrap mode.

Method (exact): along a horizontal sub-scanline at height y, u(x) = U(x) / W(x) and v(x) are
projective, hence monotone, so the x where u crosses a cell boundary i / n_u (and v one of j / n_v)
are found in closed form, x = (g b_W - b_U) / (a_U - g a_W); between consecutive crossings the
pattern is constant, so each sub-scanline's integral is exact. Cell boundaries are straight lines
in screen space (a projective map keeps lines), so between the y breakpoints -- where a boundary
line crosses the pixel's left or right side, and the cell corners inside the pixel (mapped back
through M^-1) -- the scanline integral is linear in y: one sub-scanline at the middle of each piece
integrates it exactly. The result is the exact box average, to rounding.

Fallback (stratified): a pixel the exact method cannot treat (a corner past the far plane or the
horizon, or more than `MAX_BREAKS` breakpoints) is integrated over K = samples x max(1,
ceil(rho_y)) sub-scanlines at y_k = r + (k + 1/2) / K, rho_y the cell boundaries crossed per pixel
height (at most `MAX_ROWS`); its error is O(1 / K) where a cell edge crosses the pixel nearly
horizontally. ``method="stratified"`` uses it everywhere, to measure its convergence;
`reference_error` compares a run against a denser one.

The part of a pixel that sees the plane beyond the far plane or past the horizon is left out and
the average taken over the rest; partial coverage at an object's outline is not modelled (the
pixel is treated as the centre's object), so metrics compare textures, not silhouettes. A
sub-scanline with more than ``MAX_CROSSINGS`` cell crossings (only possible at grazing angles with
a very far far plane) falls back to 1024 stratified point samples, counted in ``fallbacks``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from aliasing.jit import CHUNK, n_chunks
from aliasing.limits import MAX_REFERENCE_SAMPLES, REFERENCE_PIXEL_WORK
from aliasing.footprint import apply_map, global_triangles
from aliasing.raster.projective import depth_limits, object_offsets, projective_maps
from aliasing.texture.wrap import wrap_index

__all__ = ["reference_image", "reference_error", "DEFAULT_SAMPLES", "MAX_CROSSINGS"]

#: Sub-scanlines per cell row for the stratified fallback (the exact path needs none): the exact
#: result is within 1e-3 RMS of a 1024-sample stratified run (`tests/test_reference.py`).
DEFAULT_SAMPLES = 8
MAX_CROSSINGS = 1 << 16
#: Most cell rows per pixel the sub-scanline count adapts to (samples x this many sub-scanlines).
MAX_ROWS = 512
#: Most breakpoints in y an exact pixel may have (cell corners inside it plus side crossings).
MAX_BREAKS = 4096
#: |u n| beyond this has no fractional digits left in float64 (2^52): a cell index there is
#: meaningless, and its conversion to an integer undefined.
_HUGE = 4.0e15


@njit(cache=True, inline="always")
def _cell_colour(cells, u, v, mode, border, acc, weight):
    nv, nu, nc = cells.shape
    fu = u * nu
    fv = v * nv
    # NaN or beyond 2^52 (a point at the horizon): cell 0, never an undefined integer conversion
    if not abs(fu) < _HUGE:
        fu = 0.0
    if not abs(fv) < _HUGE:
        fv = 0.0
    i = wrap_index(np.int64(math.floor(fu)), nu, mode)
    j = wrap_index(np.int64(math.floor(fv)), nv, mode)
    for ch in range(nc):
        acc[ch] += weight * (border[ch] if (i < 0 or j < 0) else cells[j, i, ch])


@njit(cache=True, inline="always")
def _next_line(a_g, b_g, a_w, b_w, idx, n, step, x_cur, x_end):
    """x where the coordinate crosses the cell boundary idx / n (clamped to [x_cur, x_end])."""
    g = idx / n
    den = a_g - g * a_w
    if den == 0.0:
        return x_end
    x = (g * b_w - b_g) / den
    return min(max(x, x_cur), x_end)


@njit(cache=True)
def _scanline(m, lim, y, x0, x1, cells, mode, border, acc, scale, cap):
    """Integrate the pattern along y over [x0, x1], times ``scale``, into acc; returns
    (visible length, whether it fell back to point samples). More than ``cap`` cell crossings
    (or coordinates too large for a cell index) fall back to min(1024, cap) point samples."""
    nv, nu, nc = cells.shape
    a_u, b_u = m[0, 0], m[0, 1] * y + m[0, 2]
    a_v, b_v = m[1, 0], m[1, 1] * y + m[1, 2]
    a_w, b_w = m[2, 0], m[2, 1] * y + m[2, 2]
    sgn, w_far, w_near = lim[0], lim[1], lim[2]
    # visible part: w_far <= sgn W(x) <= w_near, W linear in x
    xa, xb = x0, x1
    sa = sgn * a_w
    sb = sgn * b_w
    if sa == 0.0:
        if sb < w_far or sb > w_near:
            return 0.0, False
    else:
        lo = (w_far - sb) / sa
        hi = (w_near - sb) / sa
        if sa < 0.0:
            lo, hi = hi, lo
        xa = max(xa, lo)
        xb = min(xb, hi)
    if not xb > xa:
        return 0.0, False
    wa = a_w * xa + b_w
    wb = a_w * xb + b_w
    ua, ub = (a_u * xa + b_u) / wa, (a_u * xb + b_u) / wb
    va, vb = (a_v * xa + b_v) / wa, (a_v * xb + b_v) / wb
    # cell boundaries crossed, in order of increasing x
    span = abs(ub - ua) * nu + abs(vb - va) * nv
    huge = not (abs(ua * nu) < _HUGE and abs(ub * nu) < _HUGE and abs(va * nv) < _HUGE and abs(vb * nv) < _HUGE)
    if huge or not span <= cap:
        k = min(1024, cap)
        for s in range(k):
            x = xa + (s + 0.5) * (xb - xa) / k
            w = a_w * x + b_w
            _cell_colour(cells, (a_u * x + b_u) / w, (a_v * x + b_v) / w, mode, border, acc, scale * (xb - xa) / k)
        return xb - xa, True
    iu_a, iu_b = math.floor(ua * nu), math.floor(ub * nu)
    iv_a, iv_b = math.floor(va * nv), math.floor(vb * nv)
    su = 1 if iu_b > iu_a else -1
    sv = 1 if iv_b > iv_a else -1
    # the next boundary index: increasing u crosses floor+1, decreasing crosses the floor itself
    nu_idx = iu_a + 1 if su > 0 else iu_a
    nv_idx = iv_a + 1 if sv > 0 else iv_a
    left_u = abs(iu_b - iu_a)
    left_v = abs(iv_b - iv_a)
    x = xa
    while True:
        xu = _next_line(a_u, b_u, a_w, b_w, nu_idx, nu, su, x, xb) if left_u > 0 else xb
        xv = _next_line(a_v, b_v, a_w, b_w, nv_idx, nv, sv, x, xb) if left_v > 0 else xb
        nxt = min(xu, xv)
        if nxt > x:
            xm = 0.5 * (x + nxt)
            wm = a_w * xm + b_w
            _cell_colour(cells, (a_u * xm + b_u) / wm, (a_v * xm + b_v) / wm, mode, border, acc, scale * (nxt - x))
        x = nxt
        if left_u > 0 and xu <= nxt:
            nu_idx += su
            left_u -= 1
        elif left_v > 0 and xv <= nxt:
            nv_idx += sv
            left_v -= 1
        if (left_u == 0 and left_v == 0) or x >= xb:
            break
    if xb > x:
        xm = 0.5 * (x + xb)
        wm = a_w * xm + b_w
        _cell_colour(cells, (a_u * xm + b_u) / wm, (a_v * xm + b_v) / wm, mode, border, acc, scale * (xb - x))
    return xb - xa, False




@njit(cache=True, inline="always")
def _visible(lim, w):
    sw = lim[0] * w
    return sw >= lim[1] and sw <= lim[2]


@njit(cache=True)
def _side_crossings(m, x, r, n_cells, row, out, count):
    """y in (r, r+1) where the coordinate ``row`` (0: u, 1: v) crosses k / n_cells along x = const."""
    ga, _ = apply_map(m, x, float(r))[row], 0
    gb, _ = apply_map(m, x, float(r + 1))[row], 0
    if not (abs(ga * n_cells) < _HUGE and abs(gb * n_cells) < _HUGE) or abs(gb - ga) * n_cells > out.shape[0]:
        return out.shape[0]  # more crossings than breakpoints: the caller falls back
    ka = math.floor(ga * n_cells)
    kb = math.floor(gb * n_cells)
    lo, hi = min(ka, kb) + 1, max(ka, kb)
    for k in range(lo, hi + 1):
        if count >= out.shape[0]:
            return count
        g = k / n_cells
        # (m_row . (x, y, 1)) = g (m_2 . (x, y, 1)), linear in y
        a = m[row, 1] - g * m[2, 1]
        b = m[row, 0] * x + m[row, 2] - g * (m[2, 0] * x + m[2, 2])
        if a != 0.0:
            y = -b / a
            if r < y < r + 1:
                out[count] = y
                count += 1
    return count


@njit(cache=True)
def _exact_pixel(m, minv, lim, r, c, cells, mode, border, acc, ys):
    """Exact box average over pixel (c, r): returns the visible area, or -1 where the pixel is not
    entirely in view (a corner past the horizon or the far plane) or has too many breakpoints."""
    nv, nu, nc = cells.shape
    umin, umax, vmin, vmax = math.inf, -math.inf, math.inf, -math.inf
    for cx in (float(c), float(c + 1)):
        for cy in (float(r), float(r + 1)):
            u, v, w = apply_map(m, cx, cy)
            if not _visible(lim, w):
                return -1.0
            umin, umax = min(umin, u), max(umax, u)
            vmin, vmax = min(vmin, v), max(vmax, v)
    # bound the work before any integer is formed: the cells the pixel's box spans (in float, no
    # overflow), their corners, and the crossings of every sub-scanline
    span_u = (umax - umin) * nu + 1.0
    span_v = (vmax - vmin) * nv + 1.0
    if not (abs(umin * nu) < _HUGE and abs(umax * nu) < _HUGE and abs(vmin * nv) < _HUGE and abs(vmax * nv) < _HUGE):
        return -1.0
    if span_u * span_v + 2.0 * (span_u + span_v) > ys.shape[0] or span_u * span_v * (span_u + span_v) > REFERENCE_PIXEL_WORK:
        return -1.0
    n = 0
    ys[n] = float(r)
    n += 1
    ys[n] = float(r + 1)
    n += 1
    # cell boundary lines crossing the pixel's left and right sides
    for x in (float(c), float(c + 1)):
        n = _side_crossings(m, x, r, nu, 0, ys, n)
        n = _side_crossings(m, x, r, nv, 1, ys, n)
    if n >= ys.shape[0]:
        return -1.0
    # cell corners inside the pixel
    i0, i1 = math.floor(umin * nu) + 1, math.floor(umax * nu)
    j0, j1 = math.floor(vmin * nv) + 1, math.floor(vmax * nv)
    if float(i1 - i0 + 1) * float(j1 - j0 + 1) + n > ys.shape[0]:
        return -1.0
    for i in range(i0, i1 + 1):
        for j in range(j0, j1 + 1):
            gu, gv = i / nu, j / nv
            px = minv[0, 0] * gu + minv[0, 1] * gv + minv[0, 2]
            py = minv[1, 0] * gu + minv[1, 1] * gv + minv[1, 2]
            pw = minv[2, 0] * gu + minv[2, 1] * gv + minv[2, 2]
            if pw != 0.0:
                x, y = px / pw, py / pw
                if c < x < c + 1 and r < y < r + 1:
                    ys[n] = y
                    n += 1
    if n >= ys.shape[0]:
        return -1.0
    yy = np.sort(ys[:n])
    area = 0.0
    for k in range(n - 1):
        h = yy[k + 1] - yy[k]
        if h > 0.0:
            # the scanline integral is linear in y between breakpoints: the midpoint is exact
            length, _ = _scanline(m, lim, 0.5 * (yy[k] + yy[k + 1]), float(c), float(c + 1), cells, mode, border, acc, h, MAX_CROSSINGS)
            area += length * h
    return area


@njit(cache=True, parallel=True)
def _reference_kernel(maps, inverses, limits, gtri, idx, width, cells, mode, border, samples, exact, image, fallbacks):
    n = idx.shape[0]
    for c in prange(n_chunks(n)):  # serial rows in a parallel driver: see aliasing.jit.CHUNK
        _reference_rows(c * CHUNK, min(n, (c + 1) * CHUNK), maps, inverses, limits, gtri, idx, width, cells, mode, border, samples, exact,
                        image, fallbacks)


@njit(cache=True)
def _reference_rows(k0, k1, maps, inverses, limits, gtri, idx, width, cells, mode, border, samples, exact, image, fallbacks):
    nc = cells.shape[2]
    acc = np.zeros(4)  # scratch, once per range (a heap allocation per pixel cost more than many pixels' work)
    ys = np.empty(MAX_BREAKS)
    for k in range(k0, k1):
        p = idx[k]
        r = p // width
        c = p - r * width
        t = gtri[r, c]
        m = maps[t]
        for ch in range(4):
            acc[ch] = 0.0
        total = -1.0
        fb = 0
        if exact:
            total = _exact_pixel(m, inverses[t], limits[t], r, c, cells, mode, border, acc, ys)
            if total < 0.0:
                fb = 1
                for ch in range(4):
                    acc[ch] = 0.0
        if total < 0.0:
            # stratified sub-scanlines, adapted to the cell rows the footprint crosses vertically
            xc, yc = c + 0.5, r + 0.5
            uc, vc, wc = apply_map(m, xc, yc)
            rows = abs((m[0, 1] - uc * m[2, 1]) / wc) * cells.shape[1] + abs((m[1, 1] - vc * m[2, 1]) / wc) * cells.shape[0]
            n_sub = samples * max(1, min(MAX_ROWS, np.int64(math.ceil(rows)) if math.isfinite(rows) and rows < MAX_ROWS else MAX_ROWS))
            # the pixel's work is bounded: crossings per sub-scanline before point sampling
            cap = min(MAX_CROSSINGS, max(16, REFERENCE_PIXEL_WORK // n_sub))
            total = 0.0
            for s in range(n_sub):
                y = r + (s + 0.5) / n_sub
                length, fell = _scanline(m, limits[t], y, float(c), float(c + 1), cells, mode, border, acc, 1.0 / n_sub, cap)
                total += length / n_sub
        fallbacks[k] = fb
        if total > 0.0 and math.isfinite(total):
            for ch in range(3):
                image[r, c, ch] = acc[min(ch, nc - 1)] / total
        else:  # the whole footprint is beyond the far plane: the first cell (never NaN)
            for ch in range(3):
                image[r, c, ch] = cells[0, 0, min(ch, nc - 1)]


def reference_image(fragments, meshes, camera, textures, background, *, samples: int = DEFAULT_SAMPLES, method: str = "exact", stats=None) -> np.ndarray:
    """The reference frame (H, W, 3), linear light; uncovered pixels get ``background``.

    ``textures[k]`` belongs to object k (as for `aliasing.render.shade`). ``stats``, if a dict,
    receives ``fallbacks``: how many pixels the exact method left to sub-scanlines.
    ``method="stratified"`` uses sub-scanlines everywhere (to measure their convergence).
    """
    if method not in ("exact", "stratified"):
        raise ValueError(f"reference method must be 'exact' or 'stratified', got {method!r}")
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or not 1 <= samples <= MAX_REFERENCE_SAMPLES:
        raise ValueError(f"reference samples must be a whole number in [1, {MAX_REFERENCE_SAMPLES}], got {samples!r}")
    h, w = fragments.shape
    image = np.empty((h, w, 3))
    image[...] = np.asarray(background, dtype=np.float64)
    maps = projective_maps(meshes, camera)
    inverses = np.zeros_like(maps)
    ok = np.abs(np.linalg.det(maps)) > 0
    inverses[ok] = np.linalg.inv(maps[ok])
    limits = depth_limits(meshes, camera)
    ids = fragments.object_id
    gtri = global_triangles(fragments.mask, ids, fragments.triangle_id, object_offsets(meshes))
    total_fb = 0
    for k, tex in enumerate(textures):
        idx = fragments.pixel_indices(ids == k)
        if not len(idx):
            continue
        fb = np.zeros(len(idx), dtype=np.int64)
        _reference_kernel(maps, inverses, limits, gtri, idx, w, np.ascontiguousarray(tex.cells()), tex.wrap_code, tex.border_linear,
                          int(samples), method == "exact", image, fb)
        total_fb += int(fb.sum())
    if stats is not None:
        stats["fallbacks"] = total_fb
    return image


def reference_error(fragments, meshes, camera, textures, *, samples: int = DEFAULT_SAMPLES, dense: int | None = None) -> float:
    """RMS difference over covered pixels between the reference at ``samples`` and at ``dense``
    (default 16 x samples) sub-scanlines: the reference's own error estimate."""
    dense = dense or 16 * samples
    a = reference_image(fragments, meshes, camera, textures, (0, 0, 0), samples=samples)
    b = reference_image(fragments, meshes, camera, textures, (0, 0, 0), samples=dense)
    m = fragments.mask
    return float(np.sqrt(np.mean((a[m] - b[m]) ** 2)))
