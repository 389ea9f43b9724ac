"""GPU-style anisotropic filtering: N trilinear probes along the footprint's major axis.

Notes
-----
As in EXT_texture_filter_anisotropic (and Vulkan's eta): with P_x = |J e_x|, P_y = |J e_y| in
texels, P_max = max(P_x, P_y), P_min = min(P_x, P_y),

    N = min(ceil(P_max / P_min), max_aniso),     lambda = log2(P_max / N) (+ bias, clamped),

and N trilinear probes at lambda are averaged, placed evenly along the major axis J e_major (the
screen axis with the larger P) through the pixel centre: uv + ((k + 1/2) / N - 1/2) J e_major for
k = 0 .. N - 1. The extension leaves the probe placement to the implementation; this is the
common choice. With ``lod_rule="major"`` the axes are J's singular vectors instead (P_max, P_min
the singular values). P_min = 0 gives N = max_aniso; a zero footprint one probe at the base level.

References
----------
.. [1] EXT_texture_filter_anisotropic, OpenGL extension registry (rev. 2017), "Texture Filtering".
.. [2] Vulkan 1.3 specification, section 16.5.6 (eta and the anisotropic LOD).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from aliasing.filters._common import check_inputs
from aliasing.footprint import singular_values
from aliasing.filters.descriptor import FilterDescriptor
from aliasing.jit import CHUNK, n_chunks
from aliasing.filters._mip import bilinear_in_level, levels_read, linear_levels, top_level
from aliasing.filters.lod import MAJOR, LOD_RULE_CODES, lambda_of
from aliasing.filters.options import FilterOptions

__all__ = ["sample", "probe_setup", "probe_offset", "DESCRIPTOR"]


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
        px = math.hypot(j00, j10)
        py = math.hypot(j01, j11)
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
def _aniso_lods(jac, rule, max_aniso, bias, min_lod, max_lod, q, lam_out, n_out, ratio_out):
    for k in prange(jac.shape[0]):
        n, pmax, pmin, _, _ = probe_setup(jac[k, 0, 0], jac[k, 0, 1], jac[k, 1, 0], jac[k, 1, 1], rule, max_aniso)
        lam_out[k] = min(lambda_of(pmax / n, bias, min_lod, max_lod), q)
        n_out[k] = n
        ratio_out[k] = pmax / pmin if pmin > 0.0 else (math.inf if pmax > 0.0 else 1.0)


@njit(cache=True)
def _aniso_rows(k0, k1, buf, off, widths, heights, q, w0, h0, uv, jac, rule, max_aniso, lam, mode, border, out):
    nc = out.shape[1]
    first = np.zeros(4)  # scratch, once per range: allocating per pixel cost 30% of the frame
    probe = np.zeros(4)
    for k in range(k0, k1):
        for ch in range(nc):
            out[k, ch] = 0.0
        n, _, _, ax, ay = probe_setup(jac[k, 0, 0], jac[k, 0, 1], jac[k, 1, 0], jac[k, 1, 1], rule, max_aniso)
        d1, d2, f = linear_levels(lam[k], q)
        for p in range(n):
            t = probe_offset(p, n)
            u = uv[k, 0] + t * ax / w0
            v = uv[k, 1] + t * ay / h0
            for ch in range(nc):
                probe[ch] = 0.0
            bilinear_in_level(buf, off, widths, heights, nc, d1, u, v, mode, border, probe, 1.0 - f)
            if f > 0.0:
                bilinear_in_level(buf, off, widths, heights, nc, d2, u, v, mode, border, probe, f)
            if p == 0:
                for ch in range(nc):
                    first[ch] = probe[ch]
            # mean accumulated relative to the first probe: exact for a constant texture
            for ch in range(nc):
                out[k, ch] += (probe[ch] - first[ch]) / n
        for ch in range(nc):
            out[k, ch] += first[ch]


@njit(cache=True, parallel=True)
def _aniso_kernel(buf, off, widths, heights, q, w0, h0, uv, jac, rule, max_aniso, lam, mode, border, out):
    n = uv.shape[0]
    for c in prange(n_chunks(n)):
        _aniso_rows(c * CHUNK, min(n, (c + 1) * CHUNK), buf, off, widths, heights, q, w0, h0, uv, jac, rule, max_aniso, lam, mode,
                    border, out)


def sample(texture, uv, jacobian, *, options=None, diagnostics=None) -> np.ndarray:
    """Anisotropic lookups at uv (N, 2) with Jacobians (N, 2, 2) in texels per pixel; (N, C).

    ``diagnostics``, if a dict, receives ``lod``, ``anisotropy`` (P_max / P_min, unclamped),
    ``probes`` and ``texels`` (texels read) per pixel.
    """
    options = options or FilterOptions()
    uv, jac = check_inputs(texture, uv, jacobian)
    pyr = texture.mip(options.linear_light)
    q = pyr.n_levels - 1
    rule = LOD_RULE_CODES[options.lod_rule]
    lam = np.empty(len(uv))
    probes = np.empty(len(uv), dtype=np.int64)
    ratio = np.empty(len(uv))
    _aniso_lods(jac, rule, options.max_aniso, options.lod_bias, options.min_lod, options.max_lod, float(q), lam, probes, ratio)
    top = 0 if not len(lam) else top_level(lam.max(), q)
    buf, off, widths, heights = pyr.packed(top)  # only the levels this frame touches
    out = np.empty((len(uv), texture.channels))
    _aniso_kernel(buf, off, widths, heights, min(q, top), float(texture.width), float(texture.height), uv, jac,
                  rule, options.max_aniso, lam, texture.wrap_code, texture.border_linear, out)
    if diagnostics is not None:
        diagnostics.update(lod=lam, anisotropy=ratio, probes=probes, texels=probes * 4 * levels_read(lam, q))
    return out


DESCRIPTOR = FilterDescriptor(
    "aniso", sample, reads=frozenset({"footprint", "mip"}), storage="4/3", cost=8.0, diagnostics=("lod", "anisotropy", "probes", "texels"),
    compile_cost=7.5, citation="EXT_texture_filter_anisotropic; Vulkan 1.3, section 16.5.6",
    summary="GPU-style: N = min(ceil(Pmax/Pmin), max_aniso) trilinear probes along the major axis",
    maps=(("anisotropy", "anisotropy P_max/P_min (log2)", "cividis"), ("probes", "aniso probes N", "cividis")))
