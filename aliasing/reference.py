"""Ground truth: what each pixel should show, with its own measured error.

The reference gives each pixel the exact box-filtered image of the scene: the area-weighted average,
over the pixel square [c, c+1) x [r, r+1), of every visible surface's texture over the part of the
square it covers, plus the background over the rest. Each surface's pattern is piecewise constant
-- the analytic checkerboard's checks when the texture knows them (`Texture.analytic`), else its
texels (box reconstruction) -- wrapped by the texture's wrap mode, and seen through the exact
projective map of its triangle's plane (`aliasing.raster.projective`).

Method (exact; every step is a cut of a convex polygon by a straight line of the screen):

1. Visibility. The triangles are clipped like the rasterizer's (near plane, guard band) and binned
   to the pixels their projection overlaps. Each overlapping triangle t, in scene order, takes
   T = the square within its three edges and its near and far planes (a depth key k(x, y), -1/z
   in perspective, z orthographic, is affine in screen space, `depth_keys`), less the parts of
   earlier pieces whose owner is nearer there (k_t - k_owner is affine too: a half-plane), and
   those pieces lose what t takes. The pieces are convex and disjoint and, with the background
   (what no piece covers), partition the square, whatever the overlaps (interpenetrating planes
   included); equal depth keeps the earlier triangle, as the rasterizer's strict z-test does. A
   mesh without overlaps cuts nothing: one piece per triangle in the pixel.
2. Integration. A cell boundary u = i / n_u is the line U - g W = 0 of the screen (projective maps
   keep lines), so each piece is cut into strips between consecutive lines of one coordinate
   (the one fewer of whose lines cross it), and each strip swept along the other: the part of
   the strip below the line g is its vertices below g (a chain from its lowest vertex) and two
   crossing points, so every cell costs two points and three cross products, and adds (its
   area) x (its cell's colour). The cell index of a piece is the strip's and band's, never a
   rounded evaluation, and u, v are quasi-linear on a convex piece (extremes at its vertices),
   so the strips and bands to visit are known from the vertices. A pixel inside one cell costs
   four map evaluations.

The result is exact to rounding (the areas of a pixel's pieces sum to 1 to ~1e-16).

Fallback (stratified): a piece touching more than `CELL_BUDGET` cells (only a plane seen nearly
edge-on out to a very far far plane) is integrated along K horizontal sub-scanlines, each exact
along x (the crossings of the projective map in closed form); its error is at most
h w (dc n_lines + 2 |c|max) for sub-scanline spacing h, piece width w, n_lines cell boundaries
crossing it and colour range dc (the midpoint rule's error is at most h times the total
variation of the scanline integral). A pixel with more than `MAX_PIECES` visible pieces (a mesh
of many sub-pixel triangles) is point sampled on a 16 x 16 grid and its bound is the colour range.
Each pixel's bound is returned (``stats["error_bound"]``, zero where exact) and every frame
reports its largest; ``method="stratified"`` uses sub-scanlines everywhere, to measure their
convergence, and `reference_error` compares a run against a denser one.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from aliasing.jit import n_chunks
from aliasing.limits import MAX_REFERENCE_SAMPLES, REFERENCE_PIXEL_WORK
from aliasing.raster.clip import clip_triangles
from aliasing.raster.projective import depth_keys, depth_limits, object_offsets, projective_maps
from aliasing.texture.wrap import wrap_index

__all__ = ["reference_image", "reference_error", "DEFAULT_SAMPLES", "MAX_CROSSINGS", "CELL_BUDGET", "MAX_PIECES"]

#: Sub-scanlines per cell boundary for the stratified fallback (the exact path needs none): the
#: exact result is within 1e-3 RMS of a 1024-sample stratified run (`tests/test_reference.py`).
DEFAULT_SAMPLES = 8
MAX_CROSSINGS = 1 << 16
#: Most cell rows per pixel the sub-scanline count adapts to (samples x this many sub-scanlines).
MAX_ROWS = 512
#: Most cells one piece of a pixel is integrated over exactly (one polygon cut each, ~50 ns):
#: beyond it the piece falls back to sub-scanlines.
CELL_BUDGET = REFERENCE_PIXEL_WORK // 16
#: Most visible pieces (and vertices per piece) a pixel's visibility keeps before it falls back.
MAX_PIECES = 96
MAX_VERTS = 32
#: Point samples per side of the visibility fallback.
FALLBACK_GRID = 16
#: |u n| beyond this has no fractional digits left in float64 (2^52): a cell index there is
#: meaningless, and its conversion to an integer undefined.
_HUGE = 4.0e15
#: Pixel's status (``stats["status"]``): exact, sub-scanlines, point-sampled visibility.
EXACT, STRATIFIED, SAMPLED = 0, 1, 2
#: Relative size below which two depth keys count as the same plane (no cut: the earlier wins).
_SAME_PLANE = 1e-12
#: A piece of at most this area is rounding (a sliver where two pieces share an edge): dropped.
_SLIVER = 1e-15
#: Coverage within this of 0 or 1 is rounding (a pixel's pieces' areas, each to ~1e-16): it snaps.
_SNAP = 1e-12


# ---------------------------------------------------------------------------------------------
# polygons: rows of two scratch tables X, Y (a polygon is a row index and a vertex count; rows,
# not array views, are passed around: a view per call costs a reference count each time)
# ---------------------------------------------------------------------------------------------


@njit(cache=True)
def _split(X, Y, s, n, a, b, c, lo, hi):
    """Cut the convex polygon in row s (n vertices) by the line a x + b y + c = 0
    (Sutherland-Hodgman, both sides at once): where a x + b y + c >= 0 into row hi, the rest into
    row lo. Both parts get the same intersection points, so their areas add up to the polygon's.
    Returns (n_low, n_high); (-1, -1) when a part would overflow its row."""
    cap = X.shape[1]
    nl = 0
    nh = 0
    px, py = X[s, n - 1], Y[s, n - 1]
    fp = a * px + b * py + c
    for k in range(n):
        qx, qy = X[s, k], Y[s, k]
        fq = a * qx + b * qy + c
        if nl + 2 > cap or nh + 2 > cap:
            return -1, -1
        if (fp >= 0.0) != (fq >= 0.0):
            t = fp / (fp - fq)
            ix = px + t * (qx - px)
            iy = py + t * (qy - py)
            X[lo, nl], Y[lo, nl] = ix, iy
            X[hi, nh], Y[hi, nh] = ix, iy
            nl += 1
            nh += 1
        if fq >= 0.0:
            X[hi, nh], Y[hi, nh] = qx, qy
            nh += 1
        else:
            X[lo, nl], Y[lo, nl] = qx, qy
            nl += 1
        px, py, fp = qx, qy, fq
    return nl, nh


@njit(cache=True)
def _side(X, Y, s, n, a, b, c):
    """1 when polygon s lies in a x + b y + c >= 0, -1 when wholly in < 0, 0 when the line cuts it."""
    pos = 0
    for k in range(n):
        if a * X[s, k] + b * Y[s, k] + c >= 0.0:
            pos += 1
    return 1 if pos == n else (-1 if pos == 0 else 0)


@njit(cache=True)
def _area(X, Y, s, n):
    """Signed shoelace area (positive for the pixel square's vertex order and every piece cut from it)."""
    acc = 0.0
    for k in range(n):
        j = k + 1 if k + 1 < n else 0
        acc += X[s, k] * Y[s, j] - X[s, j] * Y[s, k]
    return 0.5 * acc


@njit(cache=True)
def _copy(X, Y, s, n, d):
    for k in range(n):
        X[d, k] = X[s, k]
        Y[d, k] = Y[s, k]


@njit(cache=True)
def _square(X, Y, s):
    """The pixel square in pixel-local coordinates, into row s."""
    X[s, 0], Y[s, 0] = 0.0, 0.0
    X[s, 1], Y[s, 1] = 1.0, 0.0
    X[s, 2], Y[s, 2] = 1.0, 1.0
    X[s, 3], Y[s, 3] = 0.0, 1.0


# ---------------------------------------------------------------------------------------------
# the pattern: cells of object o, flat (off + (j n_u + i) n_c + ch), wrapped
# ---------------------------------------------------------------------------------------------


@njit(cache=True)
def _add_cell(cells, info, borders, o, i, j, acc, weight):
    """acc[0:3] += weight x colour of cell (i, j) of object o (wrapped; the border colour outside a
    border texture)."""
    nu, nv, nc, mode = info[o, 1], info[o, 2], info[o, 3], info[o, 4]
    iw = wrap_index(i, nu, mode)
    jw = wrap_index(j, nv, mode)
    if iw < 0 or jw < 0:
        for ch in range(3):
            acc[ch] += weight * borders[o, min(ch, nc - 1)]
    else:
        base = info[o, 0] + (jw * nu + iw) * nc
        for ch in range(3):
            acc[ch] += weight * cells[base + min(ch, nc - 1)]


@njit(cache=True)
def _add_point(cells, info, borders, o, u, v, acc, weight):
    """acc += weight x the pattern's colour at (u, v) (cell 0 for a NaN or beyond-2^52 coordinate)."""
    fu = u * info[o, 1]
    fv = v * info[o, 2]
    if not abs(fu) < _HUGE:
        fu = 0.0
    if not abs(fv) < _HUGE:
        fv = 0.0
    _add_cell(cells, info, borders, o, np.int64(math.floor(fu)), np.int64(math.floor(fv)), acc, weight)


# ---------------------------------------------------------------------------------------------
# exact integration of one convex piece: strips between u lines, cells between v lines
# ---------------------------------------------------------------------------------------------


@njit(cache=True)
def _coord_range(X, Y, s, n, m, row):
    """(min, max) of coordinate ``row`` (0: u, 1: v) over polygon s's vertices: a projective
    coordinate is quasi-linear where W keeps its sign, so these are its extremes over the polygon."""
    lo, hi = math.inf, -math.inf
    for k in range(n):
        x, y = X[s, k], Y[s, k]
        g = (m[row, 0] * x + m[row, 1] * y + m[row, 2]) / (m[2, 0] * x + m[2, 1] * y + m[2, 2])
        lo = min(lo, g)
        hi = max(hi, g)
    return lo, hi


@njit(cache=True)
def _cross(ax, ay, bx, by):
    return ax * by - ay * bx


@njit(cache=True)
def _band_cells(X, Y, s, n, m, rb, nb, jb0, jb1, ia, swapped, cells, info, borders, o, part, tmp):
    """Add the cells jb0 .. jb1 (along coordinate ``rb``, nb cells per unit) of the convex strip in
    row s, whose cell index along the other coordinate is ia, to ``part``; returns the strip's area.

    The part of the strip below the line g = (j + 1) / nb is a convex polygon: the strip's vertices
    below it (a chain through the lowest vertex: g is quasi-linear, so it rises monotonically
    along both sides from there) and the two points where the line crosses the sides. As g steps
    up, the chain grows by whole vertices and its shoelace sum by their terms, so each cell costs
    the two crossing points and three cross products: area(below g_{j+1}) - area(below g_j)."""
    vr, wr = tmp, tmp + 1  # rows holding G = m_rb . (x, y, 1), W and g = G / W per vertex
    lo = 0
    for k in range(n):
        G = m[rb, 0] * X[s, k] + m[rb, 1] * Y[s, k] + m[rb, 2]
        W = m[2, 0] * X[s, k] + m[2, 1] * Y[s, k] + m[2, 2]
        X[vr, k], Y[vr, k], X[wr, k] = G, W, G / W
        if X[wr, k] < X[wr, lo]:
            lo = k
    total = _area(X, Y, s, n)
    f = lo   # the chain's last vertex going forwards (k + 1) ...
    b = lo   # ... and backwards (k - 1) from the lowest one
    chain = 0.0  # shoelace terms along the chain b -> ... -> lo -> ... -> f (forward order)
    below = 0.0
    steps = 0
    for j in range(jb0, jb1):
        g = (j + 1) / nb
        # grow the chain by every vertex below g, on either side (each vertex once)
        while steps < n - 1:
            fn = f + 1 if f + 1 < n else 0
            if X[wr, fn] <= g:
                chain += _cross(X[s, f], Y[s, f], X[s, fn], Y[s, fn])
                f = fn
                steps += 1
                continue
            bp = b - 1 if b > 0 else n - 1
            if X[wr, bp] <= g:
                chain += _cross(X[s, bp], Y[s, bp], X[s, b], Y[s, b])
                b = bp
                steps += 1
                continue
            break
        if steps >= n - 1:  # the whole strip is below g (rounding at its top vertex)
            a_new = total
        else:
            # where the line G - g W = 0 crosses the side f -> f + 1 and the side b - 1 -> b
            fn = f + 1 if f + 1 < n else 0
            bp = b - 1 if b > 0 else n - 1
            ha = X[vr, f] - g * Y[vr, f]
            hb = X[vr, fn] - g * Y[vr, fn]
            t = ha / (ha - hb) if ha != hb else 0.0
            fx, fy = X[s, f] + t * (X[s, fn] - X[s, f]), Y[s, f] + t * (Y[s, fn] - Y[s, f])
            ha = X[vr, bp] - g * Y[vr, bp]
            hb = X[vr, b] - g * Y[vr, b]
            t = ha / (ha - hb) if ha != hb else 1.0
            bx, by = X[s, bp] + t * (X[s, b] - X[s, bp]), Y[s, bp] + t * (Y[s, b] - Y[s, bp])
            a_new = 0.5 * (chain + _cross(bx, by, X[s, b], Y[s, b]) + _cross(X[s, f], Y[s, f], fx, fy) + _cross(fx, fy, bx, by))
        if swapped:
            _add_cell(cells, info, borders, o, j, ia, part, a_new - below)
        else:
            _add_cell(cells, info, borders, o, ia, j, part, a_new - below)
        below = a_new
    if swapped:
        _add_cell(cells, info, borders, o, jb1, ia, part, total - below)
    else:
        _add_cell(cells, info, borders, o, ia, jb1, part, total - below)
    return total


@njit(cache=True)
def _exact_piece(X, Y, s, n, m, sgn, cells, info, borders, o, acc, part, budget, tmp):
    """Add the exact integral of object o's pattern over the convex piece in row s (pixel-local
    coordinates, ``m`` the local map, sgn W > 0 on it) to acc; returns (its area, True), or
    (0, False) with acc untouched when it touches more than ``budget`` cells or its coordinates
    are too large for a cell index. The piece is cut into strips between the lines of the
    coordinate fewer of whose lines cross it, each strip swept along the other (`_band_cells`).
    Uses rows tmp .. tmp + 4 and ``part`` as scratch."""
    nu, nv = info[o, 1], info[o, 2]
    umin, umax = _coord_range(X, Y, s, n, m, 0)
    vmin, vmax = _coord_range(X, Y, s, n, m, 1)
    if not (abs(umin * nu) < _HUGE and abs(umax * nu) < _HUGE and abs(vmin * nv) < _HUGE and abs(vmax * nv) < _HUGE):
        return 0.0, False
    i0, i1 = np.int64(math.floor(umin * nu)), np.int64(math.floor(umax * nu))
    j0, j1 = np.int64(math.floor(vmin * nv)), np.int64(math.floor(vmax * nv))
    if i0 == i1 and j0 == j1:  # the whole piece in one cell: the common case, no cut
        area = _area(X, Y, s, n)
        _add_cell(cells, info, borders, o, i0, j0, acc, area)
        return area, True
    swapped = i1 - i0 > j1 - j0
    if swapped:  # strips between v lines, cells along u
        ra, na, a0, a1, rb, nb = 1, nv, j0, j1, 0, nu
    else:
        ra, na, a0, a1, rb, nb = 0, nu, i0, i1, 1, nv
    if a1 - a0 + 1 > budget:
        return 0.0, False
    part[0] = part[1] = part[2] = 0.0
    rest, strip, spare = tmp, tmp + 1, tmp + 2
    _copy(X, Y, s, n, rest)
    nr = n
    work = 0
    area = 0.0
    for ia in range(a0, a1 + 1):
        # the strip between the lines ia / na and (ia + 1) / na: cut off the part below the upper one
        if ia < a1:
            g = (ia + 1) / na
            ns, nt = _split(X, Y, rest, nr, sgn * (m[ra, 0] - g * m[2, 0]), sgn * (m[ra, 1] - g * m[2, 1]),
                            sgn * (m[ra, 2] - g * m[2, 2]), strip, spare)
            if ns < 0:
                return 0.0, False
            rest, spare = spare, rest
            nr = nt
            srow = strip
        else:
            srow, ns = rest, nr
        if ns < 3:
            continue
        ga, gb = _coord_range(X, Y, srow, ns, m, rb)
        ja, jb = np.int64(math.floor(ga * nb)), np.int64(math.floor(gb * nb))
        work += jb - ja + 1
        if work > budget:
            return 0.0, False
        if ja == jb:
            a = _area(X, Y, srow, ns)
            if swapped:
                _add_cell(cells, info, borders, o, ja, ia, part, a)
            else:
                _add_cell(cells, info, borders, o, ia, ja, part, a)
            area += a
        else:
            area += _band_cells(X, Y, srow, ns, m, rb, nb, ja, jb, ia, swapped, cells, info, borders, o, part, tmp + 3)
    for ch in range(3):
        acc[ch] += part[ch]
    return area, True


# ---------------------------------------------------------------------------------------------
# the fallback: sub-scanlines, each exact along x
# ---------------------------------------------------------------------------------------------


@njit(cache=True)
def _next_line(a_g, b_g, a_w, b_w, idx, n, x_cur, x_end):
    """x where the coordinate crosses the cell boundary idx / n (clamped to [x_cur, x_end])."""
    g = idx / n
    den = a_g - g * a_w
    if den == 0.0:
        return x_end
    x = (g * b_w - b_g) / den
    return min(max(x, x_cur), x_end)


@njit(cache=True)
def _scanline(m, y, xa, xb, cells, info, borders, o, acc, scale, cap):
    """Integrate object o's pattern along y over [xa, xb], times ``scale``, into acc: between the
    x where u or v crosses a cell boundary (closed form, x = (g b_W - b_U) / (a_U - g a_W)) the
    pattern is constant. Returns whether it fell back to point samples (more than ``cap`` cell
    crossings, or coordinates too large for a cell index: min(1024, cap) point samples then)."""
    nu, nv = info[o, 1], info[o, 2]
    a_u, b_u = m[0, 0], m[0, 1] * y + m[0, 2]
    a_v, b_v = m[1, 0], m[1, 1] * y + m[1, 2]
    a_w, b_w = m[2, 0], m[2, 1] * y + m[2, 2]
    if not xb > xa:
        return False
    wa = a_w * xa + b_w
    wb = a_w * xb + b_w
    ua, ub = (a_u * xa + b_u) / wa, (a_u * xb + b_u) / wb
    va, vb = (a_v * xa + b_v) / wa, (a_v * xb + b_v) / wb
    span = abs(ub - ua) * nu + abs(vb - va) * nv
    huge = not (abs(ua * nu) < _HUGE and abs(ub * nu) < _HUGE and abs(va * nv) < _HUGE and abs(vb * nv) < _HUGE)
    if huge or not span <= cap:
        k = min(1024, cap)
        for q in range(k):
            x = xa + (q + 0.5) * (xb - xa) / k
            w = a_w * x + b_w
            _add_point(cells, info, borders, o, (a_u * x + b_u) / w, (a_v * x + b_v) / w, acc, scale * (xb - xa) / k)
        return True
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
        xu = _next_line(a_u, b_u, a_w, b_w, nu_idx, nu, x, xb) if left_u > 0 else xb
        xv = _next_line(a_v, b_v, a_w, b_w, nv_idx, nv, x, xb) if left_v > 0 else xb
        nxt = min(xu, xv)
        if nxt > x:
            xm = 0.5 * (x + nxt)
            wm = a_w * xm + b_w
            _add_point(cells, info, borders, o, (a_u * xm + b_u) / wm, (a_v * xm + b_v) / wm, acc, scale * (nxt - x))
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
        _add_point(cells, info, borders, o, (a_u * xm + b_u) / wm, (a_v * xm + b_v) / wm, acc, scale * (xb - x))
    return False


@njit(cache=True)
def _stratified_piece(X, Y, s, n, m, cells, info, borders, colours, o, samples, acc):
    """Integrate the convex piece in row s along K sub-scanlines (each exact along x) into acc;
    returns (its area, the error bound of the added integral). K = samples x the cell boundaries
    crossing the piece (at most MAX_ROWS of them), within REFERENCE_PIXEL_WORK crossings. The
    bound is h w (dc n_lines + 2 |c|max): the midpoint rule's error is at most h times the total
    variation of the scanline integral, to which a cell boundary adds at most dc times its
    horizontal extent w and the piece's two sides at most |c|max w each (a scanline point sampled
    instead adds dc h w), and never more than dc area + |c|max |estimated area - area| (both
    the estimate and the integral average the colours)."""
    area = _area(X, Y, s, n)
    nu, nv = info[o, 1], info[o, 2]
    umin, umax = _coord_range(X, Y, s, n, m, 0)
    vmin, vmax = _coord_range(X, Y, s, n, m, 1)
    lines = (np.floor(umax * nu) - np.floor(umin * nu)) + (np.floor(vmax * nv) - np.floor(vmin * nv))
    if not lines <= 1e15:  # NaN or past any count: the bound says nothing, the work stays bounded
        lines = 1e15
    rows = max(1.0, min(float(MAX_ROWS), lines))
    k = max(1, min(np.int64(samples * rows), np.int64(REFERENCE_PIXEL_WORK // (min(lines, 1e12) + 2.0))))
    cap = np.int64(min(float(MAX_CROSSINGS), lines + 16.0))
    ymin, ymax, xmin, xmax = math.inf, -math.inf, math.inf, -math.inf
    for q in range(n):
        ymin, ymax = min(ymin, Y[s, q]), max(ymax, Y[s, q])
        xmin, xmax = min(xmin, X[s, q]), max(xmax, X[s, q])
    h = (ymax - ymin) / k
    dc, cabs = colours[o, 1] - colours[o, 0], colours[o, 2]
    bound = h * (xmax - xmin) * (dc * lines + 2.0 * cabs)
    length = 0.0  # the sub-scanlines' estimate of the area
    for q in range(k):
        y = ymin + (q + 0.5) * h
        # the piece's extent along this scanline: where it crosses the polygon's edges
        xl, xr = math.inf, -math.inf
        for e in range(n):
            e2 = e + 1 if e + 1 < n else 0
            ya, yb = Y[s, e], Y[s, e2]
            if (ya <= y <= yb or yb <= y <= ya) and ya != yb:
                x = X[s, e] + (y - ya) * (X[s, e2] - X[s, e]) / (yb - ya)
                xl, xr = min(xl, x), max(xr, x)
        if xr > xl:
            length += h * (xr - xl)
            if _scanline(m, y, xl, xr, cells, info, borders, o, acc, h, cap):
                bound += dc * h * (xr - xl)
    # both the estimate and the integral are averages of the colours times an area: never
    # further apart than dc times the area plus |c|max times the two areas' difference
    return area, min(bound, dc * area + cabs * abs(length - area))


# ---------------------------------------------------------------------------------------------
# one pixel: visibility (pieces), then each piece through its own map
# ---------------------------------------------------------------------------------------------


@njit(cache=True)
def _local_map(maps, t, c, r, out):
    """Triangle t's map of pixel-local coordinates (x - c, y - r)."""
    for k in range(3):
        out[k, 0] = maps[t, k, 0]
        out[k, 1] = maps[t, k, 1]
        out[k, 2] = maps[t, k, 0] * c + maps[t, k, 1] * r + maps[t, k, 2]


@njit(cache=True)
def _sampled_pixel(r, c, s0, s1, items, edges, tri_src, tri_obj, maps, keys, cells, info, borders, acc):
    """Point-sampled visibility (FALLBACK_GRID^2 stratified points): the nearest triangle at each
    point, its pattern there. Returns the covered fraction."""
    g = FALLBACK_GRID
    hit = 0
    wgt = 1.0 / (g * g)
    for sy in range(g):
        y = r + (sy + 0.5) / g
        for sx in range(g):
            x = c + (sx + 0.5) / g
            best, best_k = -1, math.inf
            for q in range(s0, s1):
                t = items[q]
                ok = True
                for e in range(3):
                    if edges[t, e, 0] * x + edges[t, e, 1] * y + edges[t, e, 2] < 0.0:
                        ok = False
                if not ok:
                    continue
                s = tri_src[t]
                k = keys[s, 0] * x + keys[s, 1] * y + keys[s, 2]
                if keys[s, 3] <= k <= keys[s, 4] and k < best_k:
                    best, best_k = t, k
            if best >= 0:
                hit += 1
                s = tri_src[best]
                w = maps[s, 2, 0] * x + maps[s, 2, 1] * y + maps[s, 2, 2]
                _add_point(cells, info, borders, tri_obj[best], (maps[s, 0, 0] * x + maps[s, 0, 1] * y + maps[s, 0, 2]) / w,
                           (maps[s, 1, 0] * x + maps[s, 1, 1] * y + maps[s, 1, 2]) / w, acc, wgt)
    return hit * wgt


@njit(cache=True)
def _emit(X, Y, pn, po, qbase, nq, s, n, owner):
    """Append polygon s (when it has an area past rounding) to the list at rows qbase..; returns the
    new count, -1 on overflow."""
    if n < 3 or _area(X, Y, s, n) <= _SLIVER:
        return nq
    if nq >= MAX_PIECES or n > MAX_VERTS:
        return -1
    _copy(X, Y, s, n, qbase + nq)
    pn[qbase + nq] = n
    po[qbase + nq] = owner
    return nq + 1


@njit(cache=True)
def _edge_line(X, Y, s, n, e):
    """(a, b, c) of polygon s's edge e as a line, a x + b y + c >= 0 on the polygon's side (its
    pieces are all positively oriented, inside to the left)."""
    e2 = e + 1 if e + 1 < n else 0
    ax, ay, bx, by = X[s, e], Y[s, e], X[s, e2], Y[s, e2]
    a, b = -(by - ay), bx - ax
    return a, b, -(a * ax + b * ay)


@njit(cache=True)
def _cut_outside(X, Y, s, n, poly, npoly, owner, pn, po, qbase, nq, cur, nxt, out):
    """Cut polygon s by the edge lines of the convex polygon ``poly``: the parts outside go to the
    list at qbase (with ``owner``). Returns (count, vertices of the part inside poly, its row:
    ``cur`` or ``nxt``); count -1 on overflow."""
    _copy(X, Y, s, n, cur)
    for e in range(npoly):
        a, b, c = _edge_line(X, Y, poly, npoly, e)
        if a == 0.0 and b == 0.0:
            continue  # a repeated vertex
        side = _side(X, Y, cur, n, a, b, c)
        if side == 1:
            continue
        if side == -1:
            return _emit(X, Y, pn, po, qbase, nq, cur, n, owner), 0, cur
        nl, nh = _split(X, Y, cur, n, a, b, c, out, nxt)
        if nl < 0:
            return -1, 0, cur
        nq = _emit(X, Y, pn, po, qbase, nq, out, nl, owner)
        if nq < 0:
            return -1, 0, cur
        cur, nxt = nxt, cur
        n = nh
        if n < 3:
            return nq, 0, cur
    return nq, n, cur


@njit(cache=True)
def _visible_pieces(r, c, s0, s1, items, edges, tri_src, keys, X, Y, pn, po, tmp):
    """The parts of the pixel square that triangles cover, as convex pieces each owned by the
    nearest triangle over it (the rest is background). Returns (count, first row) of the list,
    count -1 on overflow.

    Each triangle in turn: T = the square inside its three edges and between its near and far
    planes; every earlier piece p overlapping T keeps p outside T, and inside T the part where its
    owner is nearer (a half-plane of k_owner - k_t); T less those parts becomes the new
    triangle's. Pieces of one surface only share edges, so a mesh without overlaps adds one piece
    per triangle and cuts nothing. Lists live in rows [0, 2 MAX_PIECES) (current and next), the
    new triangle's pieces in [2, 4) x MAX_PIECES, scratch in tmp .. tmp + 4."""
    base, qbase, ta, tb = 0, MAX_PIECES, 2 * MAX_PIECES, 3 * MAX_PIECES
    cur, nxt, out, trow, back = tmp, tmp + 1, tmp + 2, tmp + 3, tmp + 4
    npieces = 0
    for q in range(s0, s1):
        t = items[q]
        s = tri_src[t]
        kx, ky = keys[s, 0], keys[s, 1]
        k1 = keys[s, 2] + kx * c + ky * r
        # T: the square within t's edges and its near and far planes
        _square(X, Y, cur)
        n = 4
        for h in range(5):
            if h < 3:
                a, b = edges[t, h, 0], edges[t, h, 1]
                cc = edges[t, h, 2] + a * c + b * r
            elif h == 3:  # k >= k_min
                a, b, cc = kx, ky, k1 - keys[s, 3]
            else:  # k <= k_max
                a, b, cc = -kx, -ky, keys[s, 4] - k1
            side = _side(X, Y, cur, n, a, b, cc)
            if side == 1:
                continue
            if side == -1:
                n = 0
                break
            nl, nh = _split(X, Y, cur, n, a, b, cc, out, nxt)
            if nl < 0:
                return -1, 0
            cur, nxt = nxt, cur
            n = nh
            if n < 3:
                break
        if n < 3 or _area(X, Y, cur, n) <= _SLIVER or n > MAX_VERTS:
            if n > MAX_VERTS:
                return -1, 0
            continue
        _copy(X, Y, cur, n, trow)
        nT = n
        _copy(X, Y, trow, nT, ta)
        pn[ta] = nT
        nt = 1
        nq = 0
        for p in range(base, base + npieces):
            owner = po[p]
            nq, ni, irow = _cut_outside(X, Y, p, pn[p], trow, nT, owner, pn, po, qbase, nq, cur, nxt, out)
            if nq < 0:
                return -1, 0
            if ni < 3:
                continue
            # inside T: the owner keeps where it is nearer (k_owner - k_t < 0)
            so = tri_src[owner]
            a, b = keys[so, 0] - kx, keys[so, 1] - ky
            cc = keys[so, 2] + keys[so, 0] * c + keys[so, 1] * r - k1
            if abs(a) + abs(b) + abs(cc) <= _SAME_PLANE * (abs(kx) + abs(ky) + abs(k1)):
                nb = ni  # the same plane: the earlier keeps it all
                _copy(X, Y, irow, ni, back)
            else:
                other = nxt if irow == cur else cur
                nb, _ = _split(X, Y, irow, ni, a, b, cc, back, other)
                if nb < 0:
                    return -1, 0
            if nb < 3 or _area(X, Y, back, nb) <= _SLIVER:
                continue
            nq = _emit(X, Y, pn, po, qbase, nq, back, nb, owner)
            if nq < 0:
                return -1, 0
            # ... and t loses it: its pieces less the back part
            ntn = 0
            for k in range(nt):
                ntn, _, _ = _cut_outside(X, Y, ta + k, pn[ta + k], back, nb, t, pn, po, tb, ntn, cur, nxt, out)
                if ntn < 0:
                    return -1, 0
            ta, tb = tb, ta
            nt = ntn
        # the new list: the earlier pieces as cut, then t's
        for k in range(nt):
            nq = _emit(X, Y, pn, po, qbase, nq, ta + k, pn[ta + k], t)
            if nq < 0:
                return -1, 0
        base, qbase = qbase, base
        npieces = nq
        ta, tb = 2 * MAX_PIECES, 3 * MAX_PIECES
    return npieces, base


@njit(cache=True, parallel=True)
def _reference_kernel(work, width, start, items, edges, tri_src, tri_obj, maps, lims, keys, cells, info, borders, colours, background,
                      samples, exact, image, bound, coverage, status):
    n = work.shape[0]
    nch = n_chunks(n)
    for ch in prange(nch):  # serial pixels in a parallel driver: see aliasing.jit.CHUNK
        _reference_rows(ch, nch, work, width, start, items, edges, tri_src, tri_obj, maps, lims, keys, cells, info, borders, colours,
                        background, samples, exact, image, bound, coverage, status)


@njit(cache=True)
def _reference_rows(ch, nch, work, width, start, items, edges, tri_src, tri_obj, maps, lims, keys, cells, info, borders, colours,
                    background, samples, exact, image, bound, coverage, status):
    """Pixels ch, ch + nch, ch + 2 nch, ... of the work list: strided, so that every range mixes
    the image's rows (the costly pixels crowd near the horizon; contiguous ranges would leave one
    thread with all of them)."""
    acc = np.zeros(3)  # scratch, once per range (a heap allocation per pixel cost more than many pixels' work)
    part = np.zeros(3)
    rows = 4 * MAX_PIECES + 8
    X = np.empty((rows, MAX_VERTS + 8))
    Y = np.empty((rows, MAX_VERTS + 8))
    pn = np.zeros(rows, np.int64)
    po = np.zeros(rows, np.int64)
    tmp = 4 * MAX_PIECES
    ml = np.empty((3, 3))
    for k in range(ch, work.shape[0], nch):
        p = work[k]
        r = p // width
        c = p - r * width
        s0, s1 = start[p], start[p + 1]
        acc[0] = acc[1] = acc[2] = 0.0
        # visibility: a square inside one triangle, with nothing else over it, needs no cut
        npieces, base = 1, 0
        t0 = items[s0]
        _square(X, Y, 0)
        pn[0] = 4
        po[0] = t0
        simple = s1 - s0 == 1
        if simple:
            for e in range(3):
                a, b = edges[t0, e, 0], edges[t0, e, 1]
                if _side(X, Y, 0, 4, a, b, edges[t0, e, 2] + a * c + b * r) != 1:
                    simple = False
            s = tri_src[t0]
            kx, ky = keys[s, 0], keys[s, 1]
            k1 = keys[s, 2] + kx * c + ky * r
            if _side(X, Y, 0, 4, kx, ky, k1 - keys[s, 3]) != 1 or _side(X, Y, 0, 4, -kx, -ky, keys[s, 4] - k1) != 1:
                simple = False
        if not simple:
            npieces, base = _visible_pieces(r, c, s0, s1, items, edges, tri_src, keys, X, Y, pn, po, tmp)
        err = 0.0
        st = EXACT
        covered = 0.0
        if npieces < 0:  # too many pieces: point-sampled visibility, bounded by the colour range
            st = SAMPLED
            covered = _sampled_pixel(r, c, s0, s1, items, edges, tri_src, tri_obj, maps, keys, cells, info, borders, acc)
            lo, hi = min(background[0], min(background[1], background[2])), max(background[0], max(background[1], background[2]))
            for q in range(s0, s1):
                o = tri_obj[items[q]]
                lo, hi = min(lo, colours[o, 0]), max(hi, colours[o, 1])
            err = hi - lo
        else:
            for q in range(base, base + npieces):
                t = po[q]
                if t < 0:
                    continue
                s = tri_src[t]
                o = tri_obj[t]
                _local_map(maps, s, float(c), float(r), ml)
                area, ok = 0.0, False
                if exact:
                    area, ok = _exact_piece(X, Y, q, pn[q], ml, lims[s, 0], cells, info, borders, o, acc, part, CELL_BUDGET, tmp)
                if not ok:
                    st = STRATIFIED
                    area, e = _stratified_piece(X, Y, q, pn[q], ml, cells, info, borders, colours, o, samples, acc)
                    err += e
                covered += area
        # the pieces' areas sum to the square's up to rounding: snap within _SNAP to none or all
        covered = 0.0 if covered < _SNAP else (1.0 if covered > 1.0 - _SNAP else covered)
        for chn in range(3):
            image[r, c, chn] = acc[chn] + (1.0 - covered) * background[chn]
        bound[r, c] = err
        coverage[r, c] = covered
        status[r, c] = st


# ---------------------------------------------------------------------------------------------
# binning: which triangles' projections overlap each pixel square
# ---------------------------------------------------------------------------------------------

#: Rows per task of the binning passes (a band owns its rows: no race on the counts).
_BIN_ROWS = 8


@njit(cache=True)
def _slab_extent(sx, sy, t, y0, y1):
    """[x_lo, x_hi] of triangle t within the horizontal slab y0 <= y <= y1 (lo > hi: none)."""
    lo, hi = math.inf, -math.inf
    for k in range(3):
        ax, ay = sx[t, k], sy[t, k]
        if y0 <= ay <= y1:
            lo, hi = min(lo, ax), max(hi, ax)
        k2 = k + 1 if k < 2 else 0
        bx, by = sx[t, k2], sy[t, k2]
        for yy in (y0, y1):
            if (ay - yy) * (by - yy) < 0.0:
                x = ax + (yy - ay) * (bx - ax) / (by - ay)
                lo, hi = min(lo, x), max(hi, x)
    return lo, hi


@njit(cache=True, parallel=True)
def _bin(sx, sy, live, height, width, count, start, items):
    """Pass 1 (``items`` empty): count[r, c] = triangles whose projection overlaps pixel (c, r)
    with an area; pass 2: their indices, in scene order, into items[start[p]:start[p + 1]]. A
    triangle overlaps a pixel of a row iff its part in the row's slab overlaps the pixel's columns."""
    fill = items.shape[0] > 0
    n_bands = (height + _BIN_ROWS - 1) // _BIN_ROWS
    for band in prange(n_bands):
        r_lo = band * _BIN_ROWS
        r_hi = min(height, r_lo + _BIN_ROWS)
        for t in range(sx.shape[0]):
            if not live[t]:
                continue
            ymin = min(sy[t, 0], min(sy[t, 1], sy[t, 2]))
            ymax = max(sy[t, 0], max(sy[t, 1], sy[t, 2]))
            if not (ymax > r_lo and ymin < r_hi):
                continue
            ra = max(r_lo, int(math.floor(max(ymin, -1.0))))
            rb = min(r_hi - 1, int(math.ceil(min(ymax, height + 1.0))) - 1)
            for r in range(ra, rb + 1):
                lo, hi = _slab_extent(sx, sy, t, float(r), float(r + 1))
                if not hi > lo:
                    continue
                ca = max(0, int(math.floor(max(lo, -1.0))))
                cb = min(width - 1, int(math.ceil(min(hi, width + 1.0))) - 1)
                for c in range(ca, cb + 1):
                    if fill:
                        p = r * width + c
                        items[start[p] + count[r, c]] = t
                    count[r, c] += 1


def _screen_triangles(meshes, camera):
    """The triangles as the rasterizer sees them (clipped by the near plane and the guard band,
    projected): pixel x, y (T, 3), source triangle (global index), object, whether it has an
    area, and each edge's line (a, b, c), a x + b y + c the signed distance, >= 0 inside."""
    from aliasing.raster import GUARD_BAND_PX

    planes = camera.clip_planes(GUARD_BAND_PX)
    offsets = object_offsets(meshes)
    scr, src, obj = [], [], []
    for k, mesh in enumerate(meshes):
        pos, uv = mesh.corners()
        cam = camera.to_camera(pos.reshape(-1, 3)).reshape(-1, 3, 3)
        cam, _, s = clip_triangles(cam, uv, planes)
        scr.append(camera.project(cam).reshape(-1, 3, 2))
        src.append(offsets[k] + s)
        obj.append(np.full(len(s), k, dtype=np.int64))
    scr = np.concatenate(scr) if scr else np.zeros((0, 3, 2))
    x, y = np.ascontiguousarray(scr[..., 0]), np.ascontiguousarray(scr[..., 1])
    x0, x1, x2, y0, y1, y2 = x[:, 0], x[:, 1], x[:, 2], y[:, 0], y[:, 1], y[:, 2]
    area = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0)
    scale = np.maximum(1.0, np.abs(scr).max(axis=(1, 2), initial=0.0))
    live = np.isfinite(area) & (np.abs(area) > 16.0 * np.finfo(float).eps * scale * scale)  # as the rasterizer: no slivers
    sign = np.where(area < 0, -1.0, 1.0)
    edges = np.zeros((len(x), 3, 3))
    for e in range(3):
        ax, ay, bx, by = x[:, e], y[:, e], x[:, (e + 1) % 3], y[:, (e + 1) % 3]
        a, b = -(by - ay) * sign, (bx - ax) * sign
        norm = np.hypot(a, b)
        norm[norm == 0] = 1.0
        edges[:, e, 0], edges[:, e, 1], edges[:, e, 2] = a / norm, b / norm, -(a * ax + b * ay) / norm
    edges[~live] = [0.0, 0.0, -1.0]
    return x, y, np.concatenate(src).astype(np.int64) if src else np.zeros(0, np.int64), \
        np.concatenate(obj) if obj else np.zeros(0, np.int64), live, edges


def _patterns(textures):
    """The textures' cells, flat and concatenated, and per object (offset, n_u, n_v, channels,
    wrap) , the border colour (padded to 4) and (min, max, max |c|) of the colours it can show."""
    flat = [np.ascontiguousarray(t.cells(), dtype=np.float64) for t in textures]
    info = np.zeros((len(textures), 5), dtype=np.int64)
    borders = np.zeros((len(textures), 4))
    colours = np.zeros((len(textures), 3))
    off = 0
    for k, (t, cl) in enumerate(zip(textures, flat)):
        nv, nu, nc = cl.shape
        info[k] = (off, nu, nv, nc, t.wrap_code)
        b = np.asarray(t.border_linear, dtype=np.float64).reshape(-1)[:4]
        borders[k, : len(b)] = b
        vals = cl[..., :3].reshape(-1)
        if t.wrap == "border":
            vals = np.concatenate([vals, b[: min(3, nc)]])
        colours[k] = (vals.min(), vals.max(), np.abs(vals).max())
        off += cl.size
    cells = flat[0].reshape(-1) if len(flat) == 1 else np.concatenate([f.reshape(-1) for f in flat]) if flat else np.zeros(1)
    return cells, info, borders, colours


def reference_image(fragments, meshes, camera, textures, background, *, samples: int = DEFAULT_SAMPLES, method: str = "exact", stats=None) -> np.ndarray:
    """The reference frame (H, W, 3), linear light: each pixel the exact box average of what it
    sees (every visible surface over the part of the square it covers, ``background`` over the rest).

    ``textures[k]`` belongs to object k (as for `aliasing.render.shade`); ``fragments`` gives the
    frame's shape (the reference finds each pixel's triangles itself, the centre's or not).
    ``stats``, if a dict, receives ``fallbacks`` (pixels not integrated exactly), ``error_bound``
    (H, W: each pixel's error bound, 0 where exact, in the colour's units), ``max_error_bound``,
    ``coverage`` (H, W: the fraction of each pixel some surface covers), ``edge_pixels`` (pixels
    partly covered) and ``status`` (H, W: `EXACT`, `STRATIFIED` or `SAMPLED`).
    ``method="stratified"`` uses sub-scanlines everywhere (to measure their convergence).
    """
    if method not in ("exact", "stratified"):
        raise ValueError(f"reference method must be 'exact' or 'stratified', got {method!r}")
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or not 1 <= samples <= MAX_REFERENCE_SAMPLES:
        raise ValueError(f"reference samples must be a whole number in [1, {MAX_REFERENCE_SAMPLES}], got {samples!r}")
    h, w = fragments.shape
    bg = np.asarray(background, dtype=np.float64).reshape(-1)[:3]
    image = np.empty((h, w, 3))
    image[...] = bg
    bound = np.zeros((h, w))
    coverage = np.zeros((h, w))
    status = np.zeros((h, w), dtype=np.int8)
    sx, sy, tri_src, tri_obj, live, edges = _screen_triangles(meshes, camera)
    if len(textures) and live.any():
        count = np.zeros((h, w), dtype=np.int64)
        _bin(sx, sy, live, h, w, count, np.zeros(1, np.int64), np.zeros(0, np.int64))
        start = np.zeros(h * w + 1, dtype=np.int64)
        np.cumsum(count.reshape(-1), out=start[1:])
        items = np.empty(int(start[-1]), dtype=np.int64)
        count[...] = 0
        _bin(sx, sy, live, h, w, count, start, items)
        work = np.flatnonzero(start[1:] > start[:-1])
        maps = projective_maps(meshes, camera)
        lims = depth_limits(meshes, camera)
        keys = depth_keys(meshes, camera)
        cells, info, borders, colours = _patterns(textures)
        _reference_kernel(work, w, start, items, edges, tri_src, tri_obj, maps, lims, keys, cells, info, borders, colours, bg, int(samples),
                          method == "exact", image, bound, coverage, status)
    if stats is not None:
        stats["fallbacks"] = int(np.count_nonzero(status))
        stats["error_bound"] = bound
        stats["max_error_bound"] = float(bound.max(initial=0.0))
        stats["coverage"] = coverage
        stats["edge_pixels"] = int(np.count_nonzero((coverage > 0.0) & (coverage < 1.0)))
        stats["status"] = status
    return image


def reference_error(fragments, meshes, camera, textures, *, samples: int = DEFAULT_SAMPLES, dense: int | None = None) -> float:
    """RMS difference over covered pixels between the reference at ``samples`` and at ``dense``
    (default 16 x samples) sub-scanlines: the reference's own error estimate (zero where every
    pixel is exact; `reference_image`'s ``stats["error_bound"]`` bounds it per pixel)."""
    dense = dense or 16 * samples
    a = reference_image(fragments, meshes, camera, textures, (0, 0, 0), samples=samples)
    b = reference_image(fragments, meshes, camera, textures, (0, 0, 0), samples=dense)
    m = fragments.mask
    return float(np.sqrt(np.mean((a[m] - b[m]) ** 2)))
