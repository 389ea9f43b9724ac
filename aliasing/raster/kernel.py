"""The compiled rasterizer kernel: coverage, z-buffer, interpolation and Jacobian per pixel.

Read top to bottom: per triangle, (1) set up canonical edge functions and the top-left rule,
(2) per row, find the exact span of pixel centres it covers, (3) compute screen barycentrics
alpha', (4) perspective-correct them with the perspective-correct formula (docs/texture-mapping.md), (5) depth test on z', (6) write uv,
the triangle, the depth z the exact Jacobian is made of and the barycentrics. Rows are split
into bands run in parallel; a band owns its rows, so there is no race on the z-buffer. Where nothing is depth-tested (one surface: the
plan knows) there is no z-buffer to write, and a span is written by a loop without branches,
which compiles to SIMD code.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from aliasing.camera import depth_from_z
from aliasing.jit import KERNEL
from aliasing.raster.interpolate import perspective_barycentrics

__all__ = ["raster_kernel", "jacobian_terms", "BAND_ROWS"]

BAND_ROWS = 8
_EPS = 2.220446049250313e-16


@njit(cache=True, inline="always")
def _less(ax, ay, bx, by):
    return ax < bx or (ax == bx and ay < by)


@njit(cache=True, inline="always")
def _edge(ax, ay, bx, by, px, py):
    """Edge function of the directed edge a->b at p, evaluated with the endpoints in canonical
    (lexicographic) order so that the two triangles sharing an edge get exactly opposite values."""
    if _less(bx, by, ax, ay):
        return -((ax - bx) * (py - by) - (ay - by) * (px - bx))
    return (bx - ax) * (py - ay) - (by - ay) * (px - ax)


@njit(cache=True, inline="always")
def _edge_setup(ax, ay, bx, by):
    """The directed edge a->b in `_edge`'s canonical order, as (start x, start y, dx, dy, sign):
    `_edge` at p is sign * (dx (py - y) - dy (px - x)), the same operations in the same order
    (bitwise the same value), with the order decided once per triangle instead of per pixel."""
    if _less(bx, by, ax, ay):
        return bx, by, ax - bx, ay - by, -1.0
    return ax, ay, bx - ax, by - ay, 1.0


@njit(cache=True, inline="always")
def _inside(e, top_left):
    return e > 0.0 or (e == 0.0 and top_left)


@njit(cache=True, inline="always")
def _is_top_left(ax, ay, bx, by):
    """Top-left rule in y-down pixel coordinates for edges of a triangle with positive area
    (interior where the edge function is > 0): a top edge is horizontal and runs to +x, a left
    edge runs upwards (dy < 0)."""
    dy = by - ay
    return dy < 0.0 or (dy == 0.0 and bx > ax)


@njit(cache=True, inline="always")
def _covers(px, s0, t0r, d0y, p0x, tl0, s1, t1r, d1y, p1x, tl1, s2, t2r, d2y, p2x, tl2):
    """Pixel centre column px of the row inside all three edges (top-left rule)."""
    return (_inside(s0 * (t0r - d0y * (px - p0x)), tl0) and _inside(s1 * (t1r - d1y * (px - p1x)), tl1)
            and _inside(s2 * (t2r - d2y * (px - p2x)), tl2))


@njit(cache=True, inline="always")
def _bary_at(px, s0, t0r, d0y, p0x, s1, t1r, d1y, p1x, inv_area, persp_t, za, zb, zc):
    """Screen barycentrics (alpha'0, alpha'1) and perspective-correct ones (alpha0, alpha1) at
    pixel centre column px of the row, as the per-pixel loop computes them."""
    a0s = (s0 * (t0r - d0y * (px - p0x))) * inv_area
    a1s = (s1 * (t1r - d1y * (px - p1x))) * inv_area
    if persp_t:
        a0, a1 = perspective_barycentrics(a0s, a1s, za, zb, zc)
    else:
        a0, a1 = a0s, a1s
    return a0s, a1s, a0, a1


@njit(**KERNEL)  # no zero-division branches (`aliasing.jit`)
def _raster_band(
    band, sx, sy, z, uv, near, far, perspective, affine, want_z, want_extra,
    persp_auto, depth_test, depth, zcam, tri_out, uv_out, bary_out, mask, counts,
):
    """One band of BAND_ROWS rows, all triangles (serial: the parallel driver runs the bands)."""
    height, width = mask.shape
    n_tri = sx.shape[0]
    r_lo = band * BAND_ROWS
    r_hi = min(height, r_lo + BAND_ROWS)
    # flat views for the span loops' unsigned indices (`aliasing.jit`, "SIMD")
    tri_f = tri_out.reshape(-1)
    mask_f = mask.reshape(-1)
    uv_f = uv_out.reshape(-1)
    z_f = zcam.reshape(-1)
    U1, U2 = np.uint64(1), np.uint64(2)
    # counters kept in registers and written once per band (per-pixel writes to the shared
    # array were measured to triple the kernel's time through false sharing)
    n_persp = 0
    n_tests = 0
    n_written = 0
    # the band's rows start uncovered (and, for the depth test, infinitely far); the buffers
    # come uninitialised (np.empty), so this first touch is spread over the threads
    for r in range(r_lo, r_hi):
        for c in range(width):
            mask[r, c] = False
        if depth_test:
            for c in range(width):
                depth[r, c] = np.inf
    for t in range(n_tri):
        x0, x1, x2 = sx[t, 0], sx[t, 1], sx[t, 2]
        y0, y1, y2 = sy[t, 0], sy[t, 1], sy[t, 2]
        # (1) bounding box of pixel centres, clipped to this band
        ymin = min(y0, min(y1, y2))
        ymax = max(y0, max(y1, y2))
        r0 = max(r_lo, int(np.ceil(max(ymin - 0.5, -1.0))))
        r1 = min(r_hi - 1, int(np.floor(min(ymax - 0.5, height + 1.0))))
        if r0 > r1:
            continue
        xmin = min(x0, min(x1, x2))
        xmax = max(x0, max(x1, x2))
        c0 = max(0, int(np.ceil(max(xmin - 0.5, -1.0))))
        c1 = min(width - 1, int(np.floor(min(xmax - 0.5, width + 1.0))))
        if c0 > c1:
            continue
        area = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0)
        scale = max(1.0, max(max(abs(x0), abs(x1)), max(abs(x2), max(abs(y0), max(abs(y1), abs(y2))))))
        if abs(area) <= 16.0 * _EPS * scale * scale:
            continue  # degenerate: repeated or collinear vertices, or a numerical sliver
        # edges opposite v0, v1, v2, directed so that the interior is positive
        flip = area < 0.0
        if flip:
            area = -area
            ea = (x2, y2, x1, y1, x0, y0, x2, y2, x1, y1, x0, y0)
        else:
            ea = (x1, y1, x2, y2, x2, y2, x0, y0, x0, y0, x1, y1)
        tl0 = _is_top_left(ea[0], ea[1], ea[2], ea[3])
        tl1 = _is_top_left(ea[4], ea[5], ea[6], ea[7])
        tl2 = _is_top_left(ea[8], ea[9], ea[10], ea[11])
        # each edge in its canonical direction, once per triangle (the same values `_edge` gives)
        p0x, p0y, d0x, d0y, s0 = _edge_setup(ea[0], ea[1], ea[2], ea[3])
        p1x, p1y, d1x, d1y, s1 = _edge_setup(ea[4], ea[5], ea[6], ea[7])
        p2x, p2y, d2x, d2y, s2 = _edge_setup(ea[8], ea[9], ea[10], ea[11])
        za, zb, zc = z[t, 0], z[t, 1], z[t, 2]
        persp_t = perspective and not (persp_auto and za == zb and zb == zc)
        inv_area = 1.0 / area
        u0, u1, u2 = uv[t, 0, 0], uv[t, 1, 0], uv[t, 2, 0]
        v0, v1, v2 = uv[t, 0, 1], uv[t, 1, 1], uv[t, 2, 1]
        t32 = np.int32(t)
        for r in range(r0, r1 + 1):
            py = r + 0.5
            # the row's span from the three edges' crossings, widened: the exact test decides
            lo = xmin - 0.5
            hi = xmax + 0.5
            for k in range(3):
                ax, ay, bx, by = ea[4 * k], ea[4 * k + 1], ea[4 * k + 2], ea[4 * k + 3]
                slope = ay - by  # dE/dpx
                if slope != 0.0:
                    cross = ax + (bx - ax) * (py - ay) / (by - ay)
                    if slope > 0.0:
                        lo = max(lo, cross)
                    else:
                        hi = min(hi, cross)
            cs = max(c0, int(np.floor(max(lo, -2.0) - 0.5)) - 2)
            ce = min(c1, int(np.ceil(min(hi, width + 2.0) - 0.5)) + 2)
            # the row's part of each edge function
            t0r = d0x * (py - p0y)
            t1r = d1x * (py - p1y)
            t2r = d2x * (py - p2y)
            # (2) coverage with the top-left rule, as an exact span: each edge value is computed
            # from px by rounded operations that are monotone in px, so along a row the pixels
            # inside one edge are an interval, and so are those inside all three; walking in from
            # the widened span's ends with the exact test finds its ends (the same pixels a test
            # per pixel finds), and the body below runs without a coverage branch
            while cs <= ce and not _covers(cs + 0.5, s0, t0r, d0y, p0x, tl0, s1, t1r, d1y, p1x, tl1, s2, t2r, d2y, p2x, tl2):
                cs += 1
            while ce >= cs and not _covers(ce + 0.5, s0, t0r, d0y, p0x, tl0, s1, t1r, d1y, p1x, tl1, s2, t2r, d2y, p2x, tl2):
                ce -= 1
            if cs > ce:
                continue
            n_span = ce - cs + 1
            if persp_t:
                n_persp += n_span
            # without a depth test a span whose two ends are nearer than the far plane by far
            # more than rounding (depth is monotone along a row of a triangle; the computed z'
            # is within a few ulps of it) has every pixel nearer: it is written without a branch
            if not depth_test and not want_extra:
                _, _, b0, b1 = _bary_at(cs + 0.5, s0, t0r, d0y, p0x, s1, t1r, d1y, p1x, inv_area, persp_t, za, zb, zc)
                _, _, c0_, c1_ = _bary_at(ce + 0.5, s0, t0r, d0y, p0x, s1, t1r, d1y, p1x, inv_area, persp_t, za, zb, zc)
                zd0 = depth_from_z(b0 * za + b1 * zb + (1.0 - b0 - b1) * zc, near, far)
                zd1 = depth_from_z(c0_ * za + c1_ * zb + (1.0 - c0_ - c1_) * zc, near, far)
                margin = 1e-9 * (near + 2.0 * far)
                if max(zd0, zd1) <= far - margin:
                    n_written += n_span
                    # flat, unsigned indices, so that the loop below compiles to SIMD code
                    # (`aliasing.jit`); px = (cs + 0.5) + k is exactly c + 0.5
                    ub = np.uint64(r * width + cs)
                    pc = cs + 0.5
                    nn = np.uint64(n_span)
                    screen_uv = affine or not persp_t
                    for k in range(nn):
                        a0s, a1s, a0, a1 = _bary_at(pc + k, s0, t0r, d0y, p0x, s1, t1r, d1y, p1x, inv_area, persp_t, za, zb, zc)
                        a2 = 1.0 - a0 - a1
                        i = ub + k
                        tri_f[i] = t32
                        mask_f[i] = True
                        # uv from the screen barycentrics (affine, or constant depth) or the
                        # perspective-correct ones
                        w0 = a0s if screen_uv else a0
                        w1 = a1s if screen_uv else a1
                        w2 = (1.0 - a0s - a1s) if screen_uv else a2
                        uv_f[U2 * i] = w0 * u0 + w1 * u1 + w2 * u2
                        uv_f[U2 * i + U1] = w0 * v0 + w1 * v1 + w2 * v2
                        if want_z:  # the depth the Jacobian is made of (`uv_jacobian_at`)
                            z_f[i] = a0 * za + a1 * zb + a2 * zc
                    continue
            for c in range(cs, ce + 1):
                px = c + 0.5
                e0 = s0 * (t0r - d0y * (px - p0x))
                e1 = s1 * (t1r - d1y * (px - p1x))
                # (3) screen-space barycentrics alpha'
                a0s = e0 * inv_area
                a1s = e1 * inv_area
                a2s = 1.0 - a0s - a1s
                # (4) world-space barycentrics alpha (the perspective-correct formula) and depth
                if persp_t:
                    a0, a1 = perspective_barycentrics(a0s, a1s, za, zb, zc)
                else:
                    a0, a1 = a0s, a1s
                a2 = 1.0 - a0 - a1
                zz = a0 * za + a1 * zb + a2 * zc
                zd = depth_from_z(zz, near, far)
                # (5) z-buffer on z'
                if zd > far:
                    continue
                if depth_test:
                    n_tests += 1
                    if not (zd < depth[r, c]):
                        continue
                    depth[r, c] = zd
                n_written += 1
                tri_out[r, c] = t32
                mask[r, c] = True
                if want_z:
                    zcam[r, c] = zz
                if want_extra:
                    bary_out[r, c, 0] = a0
                    bary_out[r, c, 1] = a1
                    bary_out[r, c, 2] = a2
                # (6) uv (its exact Jacobian is made where it is read: `uv_jacobian_at`)
                if affine or not persp_t:
                    uv_out[r, c, 0] = a0s * u0 + a1s * u1 + a2s * u2
                    uv_out[r, c, 1] = a0s * v0 + a1s * v1 + a2s * v2
                else:
                    uv_out[r, c, 0] = a0 * u0 + a1 * u1 + a2 * u2
                    uv_out[r, c, 1] = a0 * v0 + a1 * v1 + a2 * v2
    # the pixels no triangle covered get the empty values, while the band is still in cache
    # (writing them up front would write every covered pixel's uv and depth twice)
    for r in range(r_lo, r_hi):
        for c in range(width):
            if mask[r, c]:
                continue
            if depth_test:
                depth[r, c] = np.inf
            tri_out[r, c] = -1
            uv_out[r, c, 0] = 0.0
            uv_out[r, c, 1] = 0.0
            if want_z:
                zcam[r, c] = np.inf
            if want_extra:
                for i in range(3):
                    bary_out[r, c, i] = 0.0
    counts[band, 0] = n_persp
    counts[band, 1] = n_tests
    counts[band, 2] = n_written


@njit(cache=True, parallel=True)
def raster_kernel(
    sx, sy, z, uv, near, far, perspective, affine, want_z, want_extra,
    persp_auto, depth_test, depth, zcam, tri_out, uv_out, bary_out, mask, counts,
):
    """Rasterize T triangles given in pixel coordinates into preallocated buffers.

    sx, sy, z : (T, 3) pixel column, pixel row and camera-space depth per vertex
    uv : (T, 3, 2) texture coordinates per vertex
    perspective : perspective camera (else orthographic: screen barycentrics are world ones)
    affine : interpolate uv with the screen barycentrics (the affine distortion: straight texture lines bend where depth varies)
    want_z, want_extra : write ``zcam`` / ``bary_out`` (else they may be dummies); the Jacobian
        is made of z (`jacobian_terms`, `aliasing.raster.interpolate.uv_jacobian_at`)
    persp_auto : skip perspective correction for triangles of constant depth (it is the identity there)
    depth_test : compare with the z-buffer (off when the plan knows nothing overlaps)
    counts : (bands, 3) int64 instrumentation per band: pixels interpolated perspective-correctly,
        depth tests made, pixels written
    Outputs (H, W, ...) : depth z' (inf where empty; written only with ``depth_test``, else it
    may be a dummy), camera z (inf where empty), the index t of the rasterized triangle (-1
    where empty), uv, perspective-correct barycentrics, the coverage mask; all may come
    uninitialised: the kernel writes every pixel.
    """
    height = mask.shape[0]
    n_bands = (height + BAND_ROWS - 1) // BAND_ROWS
    for band in prange(n_bands):
        # the band's body is a serial function, the pattern `aliasing.jit` describes (the parfor
        # passes then see a small loop; the per-pixel speed was measured the same either way)
        # (band as int64: numba's parallel lowering otherwise compiles the band a second time for
        # an unsigned index, doubling the first run's compile of the largest kernel)
        _raster_band(np.int64(band), sx, sy, z, uv, near, far, perspective, affine, want_z, want_extra, persp_auto, depth_test, depth, zcam, tri_out, uv_out,
                     bary_out, mask, counts)


@njit(**KERNEL)
def jacobian_terms(sx, sy, z, uv, perspective, affine, persp_auto):
    """The per-triangle half of the exact uv Jacobian (`aliasing.raster.interpolate.uv_jacobian_at`
    the per-pixel half): for triangle t, ``coef[t]`` and ``dd[t]``, with ``persp[t]`` whether the
    pixel's uv is perspective-correct there (``raster_kernel``'s choice, the same test).

    With alpha'_i the screen barycentrics, whose derivatives are constant over the triangle: where
    uv is perspective-correct, coef = (dN_u/dx, dN_u/dy, dN_v/dx, dN_v/dy) and dd = (dD/dx, dD/dy)
    for D = sum alpha'_i / z_i and N_u = sum alpha'_i u_i / z_i (N_v likewise); elsewhere (affine
    interpolation, constant depth) coef is the constant Jacobian (du/dx, du/dy, dv/dx, dv/dy) and dd
    is 0. A degenerate triangle's row may hold inf or nan: the kernel covers no pixel with it.
    """
    n = sx.shape[0]
    coef = np.zeros((n, 4))
    dd = np.zeros((n, 2))
    persp = np.zeros(n, dtype=np.bool_)
    for t in range(n):
        x0, x1, x2 = sx[t, 0], sx[t, 1], sx[t, 2]
        y0, y1, y2 = sy[t, 0], sy[t, 1], sy[t, 2]
        za, zb, zc = z[t, 0], z[t, 1], z[t, 2]
        persp_t = perspective and not (persp_auto and za == zb and zb == zc)
        # d(alpha'_i)/dx and /dy are constant over the triangle
        dax0 = (y1 - y2) / ((x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0))
        day0 = (x2 - x1) / ((x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0))
        dax1 = (y2 - y0) / ((x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0))
        day1 = (x0 - x2) / ((x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0))
        dax2 = -dax0 - dax1
        day2 = -day0 - day1
        u0, u1, u2 = uv[t, 0, 0], uv[t, 1, 0], uv[t, 2, 0]
        v0, v1, v2 = uv[t, 0, 1], uv[t, 1, 1], uv[t, 2, 1]
        if affine or not persp_t:
            coef[t, 0] = dax0 * u0 + dax1 * u1 + dax2 * u2
            coef[t, 1] = day0 * u0 + day1 * u1 + day2 * u2
            coef[t, 2] = dax0 * v0 + dax1 * v1 + dax2 * v2
            coef[t, 3] = day0 * v0 + day1 * v1 + day2 * v2
        else:
            persp[t] = True
            dd[t, 0] = dax0 / za + dax1 / zb + dax2 / zc
            dd[t, 1] = day0 / za + day1 / zb + day2 / zc
            coef[t, 0] = dax0 * u0 / za + dax1 * u1 / zb + dax2 * u2 / zc
            coef[t, 1] = day0 * u0 / za + day1 * u1 / zb + day2 * u2 / zc
            coef[t, 2] = dax0 * v0 / za + dax1 * v1 / zb + dax2 * v2 / zc
            coef[t, 3] = day0 * v0 / za + day1 * v1 / zb + day2 * v2 / zc
    return coef, dd, persp
