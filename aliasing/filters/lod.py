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
from aliasing.filters.options import LOD_RULES

__all__ = ["lod", "anisotropy", "rho_of", "lambda_of", "probe_setup", "probe_offset", "LOD_RULE_CODES"]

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


@njit(cache=True, inline="always")
def lambda_of(rho, bias, min_lod, max_lod):
    """lambda' = clamp(log2 rho + bias, min_lod, max_lod); rho = 0 gives min_lod."""
    lam = math.log2(rho) + bias if rho > 0.0 else -math.inf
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
