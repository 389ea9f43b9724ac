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

from aliasing.filters._common import flat_views, sample_on_row, shade_fused, write_pixel, pixel_jacobian
from aliasing.footprint import FootprintShape, UNIT_SQUARE
from aliasing.filters.descriptor import FilterDescriptor
from aliasing.jit import CHUNK, KERNEL, n_chunks
from aliasing.filters._mip import level_channel, level_setup, levels_read, linear_levels, top_level
from aliasing.filters.lod import LOD_RULE_CODES, lambda_of, probe_offset, probe_setup
from aliasing.filters.options import FilterOptions

__all__ = ["sample", "shade_pixels", "probe_setup", "probe_offset", "DESCRIPTOR"]


@njit(parallel=True, **KERNEL)
def _aniso_lods(jac, uv_image, idx, jw, jh, rule, max_aniso, bias, min_lod, max_lod, q, lam_out, n_out, ratio_out):
    """lambda, probe count and anisotropy for flat pixel indices straight from the Jacobian's
    terms and the (H, W, 2) uv buffer, scaled by (jw, jh) to texels per pixel on the fly."""
    uv = uv_image.reshape(-1, 2)
    for k in prange(idx.shape[0]):
        p = np.uint64(idx[k])
        j00, j01, j10, j11 = pixel_jacobian(jac, uv, p, jw, jh)
        n, pmax, pmin, _, _ = probe_setup(j00, j01, j10, j11, rule, max_aniso)
        lam_out[k] = min(lambda_of(pmax / n, bias, min_lod, max_lod), q)
        n_out[k] = n
        ratio_out[k] = pmax / pmin if pmin > 0.0 else (math.inf if pmax > 0.0 else 1.0)


@njit(**KERNEL)
def _aniso_rows(k0, k1, buf, off, widths, heights, nc, q, w0, h0, uv_image, jac, idx, jw, jh, rule, max_aniso, lam, mode, border, image):
    uv, out, px = flat_views(uv_image, image)
    first = np.zeros(4)  # scratch, once per range: allocating per pixel cost 30% of the frame
    # unsigned indices; each probe's trilinear lookup, (1 - f) level d1 + f level d2 (d2 not read
    # when f = 0), set up once for all channels and its values used in place (`level_channel`)
    for k in range(np.uint64(k0), np.uint64(k1)):
        p_ = np.uint64(idx[k])
        for ch in range(nc):
            px[ch] = 0.0
        j00, j01, j10, j11 = pixel_jacobian(jac, uv, p_, jw, jh)
        n, _, _, ax, ay = probe_setup(j00, j01, j10, j11, rule, max_aniso)
        d1, d2, f = linear_levels(lam[k], q)
        u0 = uv[p_, 0]
        v0 = uv[p_, 1]
        for p in range(n):
            t = probe_offset(p, n)
            u = u0 + t * ax / w0
            v = v0 + t * ay / h0
            base, w, i0, i1, j0, j1, w00, w10, w01, w11 = level_setup(off, widths, heights, d1, u, v, mode, 1.0 - f)
            # level d2 set up even where f = 0 and it is not read: a branch around it measured 6-7% slower
            base2, w2, i02, i12, j02, j12, x00, x10, x01, x11 = level_setup(off, widths, heights, d2, u, v, mode, f)
            for ch in range(nc):
                val = level_channel(buf, base, w, nc, i0, i1, j0, j1, w00, w10, w01, w11, ch, border)
                if f > 0.0:
                    val += level_channel(buf, base2, w2, nc, i02, i12, j02, j12, x00, x10, x01, x11, ch, border)
                if p == 0:
                    first[ch] = val
                # mean accumulated relative to the first probe: exact for a constant texture
                px[ch] += (val - first[ch]) / n
        for ch in range(nc):
            px[ch] += first[ch]
        write_pixel(out, p_, px, nc)


@njit(parallel=True, **KERNEL)
def _aniso_kernel(buf, off, widths, heights, nc, q, w0, h0, uv_image, jac, idx, jw, jh, rule, max_aniso, lam, mode, border, image):
    n = idx.shape[0]
    for c in prange(n_chunks(n)):
        _aniso_rows(c * CHUNK, min(n, (c + 1) * CHUNK), buf, off, widths, heights, nc, q, w0, h0, uv_image, jac, idx, jw, jh, rule,
                    max_aniso, lam, mode, border, image)


def _shade(texture, uv_image, jac, idx, jw, jh, image, options, diagnostics):
    """The one body of `sample` and `shade_pixels`: levels and probe counts from the Jacobian's
    terms, then the probes' mean written into ``image`` at the flat pixel indices ``idx``."""
    pyr = texture.mip(options.linear_light)
    q = pyr.n_levels - 1
    rule = LOD_RULE_CODES[options.lod_rule]
    n = len(idx)
    lam = np.empty(n)
    probes = np.empty(n, dtype=np.int64)
    ratio = np.empty(n)
    _aniso_lods(jac, uv_image, idx, jw, jh, rule, options.max_aniso, options.lod_bias, options.min_lod, options.max_lod, float(q), lam, probes, ratio)
    top = 0 if not n else top_level(lam.max(), q)
    buf, off, widths, heights = pyr.packed(top)  # only the levels this frame touches
    _aniso_kernel(buf, off, widths, heights, texture.channels, min(q, top), float(texture.width), float(texture.height), uv_image, jac, idx,
                  jw, jh, rule, options.max_aniso, lam, texture.wrap_code, texture.border_linear, image)
    if diagnostics is not None:
        diagnostics.update(lod=lam, anisotropy=ratio, probes=probes, texels=probes * 4 * levels_read(lam, q))


def sample(texture, uv, jacobian, *, options=None, diagnostics=None) -> np.ndarray:
    """Anisotropic lookups at uv (N, 2) with Jacobians (N, 2, 2) in texels per pixel; (N, C).

    ``diagnostics``, if a dict, receives ``lod``, ``anisotropy`` (P_max / P_min, unclamped),
    ``probes`` and ``texels`` (texels read) per pixel.
    """
    options = options or FilterOptions()
    return sample_on_row(_shade, texture, uv, jacobian, options, diagnostics)[0]


def shade_pixels(texture, fragments, idx, image, options, diagnostics=None) -> bool:
    """The renderer's fused pass (`aliasing.filters._common.shade_fused`); False where it does not apply."""
    return shade_fused(_shade, texture, fragments, idx, image, options, diagnostics)


def view(texture, uv, jacobian, options) -> FootprintShape:
    """The N probes along the major axis, each a trilinear lookup standing for a square of side
    2^lambda texels (the same `probe_setup` and `probe_offset` as the kernel)."""
    options = options or FilterOptions()
    d = {}
    sample(texture, uv, jacobian, options=options, diagnostics=d)
    j = np.asarray(jacobian, float).reshape(2, 2)
    n, _, _, ax, ay = probe_setup(j[0, 0], j[0, 1], j[1, 0], j[1, 1], LOD_RULE_CODES[options.lod_rule], options.max_aniso)
    centre = np.asarray(uv, float)[0] * [texture.width, texture.height]
    probes = np.array([centre + probe_offset(k, n) * np.array([ax, ay]) for k in range(n)])
    lam, ratio = float(d["lod"][0]), float(d["anisotropy"][0])
    side = 2.0 ** lam
    return FootprintShape("anisotropic: probes", f"{n} at level {lam:.2f}, anisotropy {ratio:.2f}",
                          curves=tuple((p + UNIT_SQUARE * side, "probe") for p in probes[:64]), points=probes, point_style="probe",
                          extent_points=np.vstack([probes + side / 2, probes - side / 2]), grid=(int(math.floor(lam)),) * 2,
                          values={"lod": lam, "anisotropy": ratio, "probes": probes, "axis": np.array([ax, ay])})


DESCRIPTOR = FilterDescriptor(
    "aniso", sample, reads=frozenset({"footprint", "mip"}), storage="4/3", cost=8.0, diagnostics=("lod", "anisotropy", "probes", "texels"),
    shade=shade_pixels, compile_cost=7.5, citation="EXT_texture_filter_anisotropic; Vulkan 1.3, section 16.5.6",
    summary="GPU-style: N = min(ceil(Pmax/Pmin), max_aniso) trilinear probes along the major axis",
    maps=(("anisotropy", "anisotropy P_max/P_min (log2)", "cividis"), ("probes", "aniso probes N", "cividis")), view=view,
    honours=("lod_bias", "min_lod", "max_lod", "max_aniso", "lod_rule", "derivatives", "linear_light"))
