"""Level of detail from the footprint: the scale rho of the Jacobian and lambda = log2 rho.

Notes
-----
With J = [[du/dx, du/dy], [dv/dx, dv/dy]] in texels per pixel:

- ``gl``: rho = max(|J e_x|, |J e_y|) = max(sqrt(du/dx^2 + dv/dx^2), sqrt(du/dy^2 + dv/dy^2))
  (OpenGL 4.6 section 8.14.1, equation 8.9, the "max-axis" scale);
- ``major``: rho = the largest singular value of J, the exact major semi-axis of the footprint's
  ellipse (the pixel's unit circle mapped by J);
- ``vulkan``: Vulkan 1.3 section 16.5.6: rho_max = max(|J e_x|, |J e_y|), rho_min the other,
  eta = min(rho_max / rho_min, max_aniso) and lambda = log2(rho_max / eta); isotropic filters use
  max_aniso = 1, where it equals ``gl``.

Then lambda' = clamp(log2 rho + bias, min_lod, max_lod). A zero footprint (rho = 0) gives
lambda = -inf before clamping, i.e. the base level, never NaN. lambda <= 0 is magnification.

References
----------
.. [1] OpenGL 4.6 core specification, sections 8.14.1 (scale factor and LOD) and 8.14.3 (mipmapping).
.. [2] Vulkan 1.3 specification, section 16.5.6 "Scale Factor Operation, LOD Operation and Image
   Level(s) Selection".
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from aliasing.footprint import sigma_max, singular_values
from aliasing.jit import bits_float, float_bits
from aliasing.filters.options import LOD_RULES

__all__ = ["lod", "anisotropy", "rho_of", "lambda_of", "log2", "probe_setup", "probe_offset", "LOD_RULE_CODES"]

LOD_RULE_CODES = {name: k for k, name in enumerate(LOD_RULES)}
GL, MAJOR, VULKAN = LOD_RULE_CODES["gl"], LOD_RULE_CODES["major"], LOD_RULE_CODES["vulkan"]


@njit(cache=True, inline="always")
def column_length(a, b):
    """|(a, b)|: the square root of a^2 + b^2 (a hypot call per Jacobian column cost a 1024^2
    aniso frame, whose two passes each take both lengths, 9% of its shading, paired), through
    hypot only where the square would overflow or lose digits to underflow."""
    s = a * a + b * b
    if 1e-300 < s < 1e300:
        return math.sqrt(s)
    return math.hypot(a, b)


@njit(cache=True, inline="always")
def rho_of(j00, j01, j10, j11, rule, max_aniso):
    """The footprint scale rho of J by ``rule`` (see the module notes)."""
    if rule == MAJOR:
        return sigma_max(j00, j01, j10, j11)  # cancellation-free (aliasing.footprint)
    if rule == GL:
        # max(column_length(j00, j10), column_length(j01, j11)) with one square root where the
        # larger square is in range (sqrt is monotone and correctly rounded: the same bits); 3% of
        # a mip_nearest frame's shading
        m = max(j00 * j00 + j10 * j10, j01 * j01 + j11 * j11)
        if 1e-300 < m < 1e300:
            return math.sqrt(m)
    rx = column_length(j00, j10)
    ry = column_length(j01, j11)
    hi = max(rx, ry)
    if rule == GL:
        return hi
    lo = min(rx, ry)
    eta = max_aniso if lo * max_aniso <= hi else (hi / lo if lo > 0.0 else 1.0)
    return hi / max(eta, 1.0)  # VULKAN


#: log2 x's series in s = (x - 1) / (x + 1): log2 x = (2 / ln 2) s sum_k s^(2k) / (2k + 1), for
#: x in [1/sqrt 2, sqrt 2] (|s| <= 3 - 2 sqrt 2 = 0.1716, s^2 <= 0.02944); the terms past k = 10 add
#: less than 0.02944^11 / 23 * 2 * 0.1716 / ln 2 = 3e-19.
_SERIES = tuple(1.0 / (2 * k + 1) for k in range(11))
_TWO_OVER_LN2 = 2.0 / math.log(2.0)
_SQRT2 = math.sqrt(2.0)
_SMALLEST_NORMAL = 2.2250738585072014e-308


@njit(cache=True, inline="always")
def log2(x):
    """log2 x in arithmetic without a branch or a call, so that a loop of lambdas becomes vector
    code: ``math.log2`` is a libm call per pixel, 3.7 of the 6.8 ms a 1024^2 frame's LOD pass
    took (the pass: 6.7 -> 4.7 ms, paired). x = 2^e m with m in [1/sqrt 2, sqrt 2] from the bits
    (`aliasing.jit.float_bits`), then e + log2 m by the series `_SERIES`. Exact at powers of two
    (m = 1: s = 0), so J = 2^k I still gives lambda = k. Error: s = (m - 1) / (m + 1) carries 2
    roundings (m - 1 is exact, Sterbenz), the constant, the products and the Horner sum of
    positive terms about 5 more, so |log2 m| <= 1/2 is within 7 u / 2 = 3.9e-16 (u = 2^-52), and
    the sum with e rounds once: within half an ulp of the result plus 3.9e-16 of log2 x, and so
    within one ulp plus 3.9e-16 of ``math.log2`` (tested; 1 ulp + 1.1e-16 the largest seen over
    2.1 million values). 0 gives -inf, a negative x or NaN gives NaN, inf inf; subnormals are
    scaled by 2^54 first."""
    sub = x < _SMALLEST_NORMAL
    xs = x * 18014398509481984.0 if sub else x  # 2^54
    b = float_bits(xs)
    e = (b >> 52) - (1023 + 54 if sub else 1023)
    m = bits_float((b & 0xFFFFFFFFFFFFF) | 0x3FF0000000000000)  # [1, 2)
    up = m > _SQRT2
    m = m * 0.5 if up else m
    e = e + 1 if up else e
    s = (m - 1.0) / (m + 1.0)  # m - 1 exact (Sterbenz)
    z = s * s
    p = _SERIES[10]
    p = p * z + _SERIES[9]
    p = p * z + _SERIES[8]
    p = p * z + _SERIES[7]
    p = p * z + _SERIES[6]
    p = p * z + _SERIES[5]
    p = p * z + _SERIES[4]
    p = p * z + _SERIES[3]
    p = p * z + _SERIES[2]
    p = p * z + _SERIES[1]
    p = p * z + _SERIES[0]
    r = np.float64(e) + (s * _TWO_OVER_LN2) * p
    return r if 0.0 < x < math.inf else (x if x == math.inf else (-math.inf if x == 0.0 else math.nan))


@njit(cache=True, inline="always")
def lambda_of(rho, bias, min_lod, max_lod):
    """lambda' = clamp(log2 rho + bias, min_lod, max_lod); rho = 0 gives min_lod."""
    lam = log2(rho) + bias if rho > 0.0 else -math.inf
    return min(max(lam, min_lod), max_lod)


@njit(cache=True, parallel=True)
def _lod(jac, rule, max_aniso, bias, min_lod, max_lod, out):
    for k in prange(jac.shape[0]):
        rho = rho_of(jac[k, 0, 0], jac[k, 0, 1], jac[k, 1, 0], jac[k, 1, 1], rule, max_aniso)
        out[k] = lambda_of(rho, bias, min_lod, max_lod)


def lod(jacobian: np.ndarray, options, *, isotropic: bool = True) -> np.ndarray:
    """lambda per pixel (N,) for Jacobians (N, 2, 2) in texels per pixel, by ``options.lod_rule``
    with bias and min/max clamps applied (not yet the pyramid's coarsest level)."""
    out = np.empty(len(jacobian))
    max_aniso = 1.0 if isotropic else options.max_aniso
    _lod(np.ascontiguousarray(jacobian, dtype=np.float64), LOD_RULE_CODES[options.lod_rule], max_aniso,
         options.lod_bias, options.min_lod, options.max_lod, out)
    return out


@njit(cache=True, inline="always")
def probe_setup(j00, j01, j10, j11, rule, max_aniso):
    """(N, P_max, P_min, axis_u, axis_v): probe count, extents and the major axis in texels."""
    if rule == MAJOR:
        s = max(max(abs(j00), abs(j01)), max(abs(j10), abs(j11)))
        if s == 0.0:
            return 1, 0.0, 0.0, 0.0, 0.0
        a00, a01, a10, a11 = j00 / s, j01 / s, j10 / s, j11 / s
        # P_max, P_min: J's singular values, cancellation-free (aliasing.footprint); the major axis:
        # the eigenvector of J^T J = [[p, r], [r, q]] for the eigenvalue l1 = (P_max / s)^2
        pmax, pmin = singular_values(j00, j01, j10, j11)
        p = a00 * a00 + a10 * a10
        q = a01 * a01 + a11 * a11
        r = a00 * a01 + a10 * a11
        l1 = (pmax / s) * (pmax / s)
        if abs(r) > 0.0:
            vx, vy = l1 - q, r
        elif p >= q:
            vx, vy = 1.0, 0.0
        else:
            vx, vy = 0.0, 1.0
        nv = math.hypot(vx, vy)
        vx /= nv
        vy /= nv
        ax, ay = j00 * vx + j01 * vy, j10 * vx + j11 * vy
    else:
        px = column_length(j00, j10)
        py = column_length(j01, j11)
        if px >= py:
            pmax, pmin, ax, ay = px, py, j00, j10
        else:
            pmax, pmin, ax, ay = py, px, j01, j11
    if pmax == 0.0:
        return 1, 0.0, 0.0, 0.0, 0.0
    if pmin * max_aniso <= pmax:
        n = np.int64(math.floor(max_aniso))
    else:
        n = np.int64(math.ceil(pmax / pmin - 1e-12))
    return max(n, 1), pmax, pmin, ax, ay


@njit(cache=True, inline="always")
def probe_offset(p, n):
    """Where probe p of n sits along the major axis, as a fraction of it: (p + 1/2) / n - 1/2."""
    return (p + 0.5) / n - 0.5


@njit(cache=True, parallel=True)
def _anisotropy(jac, rule, out):
    for k in prange(jac.shape[0]):
        _, pmax, pmin, _, _ = probe_setup(jac[k, 0, 0], jac[k, 0, 1], jac[k, 1, 0], jac[k, 1, 1], rule, 1.0)
        out[k] = pmax / pmin if pmin > 0.0 else (math.inf if pmax > 0.0 else 1.0)


def anisotropy(jacobian: np.ndarray, options) -> np.ndarray:
    """P_max / P_min per pixel (N,) under ``options.lod_rule`` (`probe_setup`'s extents; unclamped,
    inf for a footprint collapsed to a line, 1 for a point)."""
    out = np.empty(len(jacobian))
    _anisotropy(np.ascontiguousarray(jacobian, dtype=np.float64), LOD_RULE_CODES[options.lod_rule], out)
    return out
