"""mip_nearest and trilinear: level selection, clamps, LOD bounds, grazing planes."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aliasing.camera import Camera
from aliasing.filters import FilterOptions, get_filter
from aliasing.filters.lod import lod
from aliasing.geometry import checker_plane
from aliasing.raster import rasterize
from aliasing.texture import Texture, checkerboard


def _iso(scale, n=1):
    return np.tile(np.eye(2) * scale, (n, 1, 1))


def test_zero_derivatives_give_the_base_level_and_no_nan():
    tex = checkerboard(64, 8)
    uv = np.array([[0.01, 0.01], [0.2, 0.01]])
    for name in ("mip_nearest", "trilinear"):
        out = get_filter(name)(tex, uv, np.zeros((2, 2, 2)))
        np.testing.assert_array_equal(out, get_filter("bilinear")(tex, uv, None))
    assert np.all(lod(np.zeros((3, 2, 2)), FilterOptions()) == 0.0)


def test_lod_log2_is_within_an_ulp_of_libm_over_the_whole_range():
    """The LOD's log2 (`aliasing.filters.lod.log2`, straight-line arithmetic) against
    ``math.log2``: within one ulp of the result plus 3.9e-16 (its docstring derives the bound),
    exact at powers of two, and the special values IEEE log2 gives."""
    from numba import njit

    from aliasing.filters.lod import log2

    @njit
    def many(x, out):
        for k in range(x.shape[0]):
            out[k] = log2(x[k])

    rng = np.random.default_rng(11)
    x = np.concatenate([np.exp2(rng.uniform(-1074, 1024, 200_000)), rng.uniform(0.5, 2.0, 200_000), 1.0 + rng.uniform(-1e-9, 1e-9, 20_000),
                        2.0 ** np.arange(-1074, 1024), [5e-324, 2.0**-1022 * 0.75, 1.7976931348623157e308]])
    x = x[np.isfinite(x) & (x > 0)]
    got = np.empty_like(x)
    many(x, got)
    want = np.array([math.log2(v) for v in x])
    assert np.all(np.abs(got - want) <= np.spacing(np.abs(want)) + 3.9e-16)
    np.testing.assert_array_equal(got[-2101:-3], np.arange(-1074, 1024))  # powers of two: exact
    special = np.array([0.0, -0.0, -1.0, np.inf, np.nan, -np.inf])
    out = np.empty_like(special)
    many(special, out)
    np.testing.assert_array_equal(out, [-np.inf, -np.inf, np.nan, np.inf, np.nan, np.nan])


@pytest.mark.parametrize("k", range(0, 7))
def test_isotropic_scale_two_to_the_k_selects_level_k(k):
    """J = 2^k I gives lambda = k; with a texture whose box levels are known analytically (a
    256^2 checker of 8 checks keeps 0/1 checks down to level 5 and is 0.5 from level 6 on),
    trilinear equals bilinear in level k exactly."""
    tex = checkerboard(256, 8)
    pyr = tex.mip()
    uv = np.random.default_rng(k).random((200, 2))
    lam = lod(_iso(2.0**k, 200), FilterOptions())
    np.testing.assert_allclose(lam, k, atol=1e-12)
    got = get_filter("trilinear")(tex, uv, _iso(2.0**k, 200))
    lv = Texture(pyr.level(k))
    np.testing.assert_allclose(got, get_filter("bilinear")(lv, uv, None), atol=1e-12)


@pytest.mark.parametrize(
    "opts, scale, want",
    [
        (dict(lod_bias=1.0), 4.0, 3.0),
        (dict(lod_bias=-1.5), 4.0, 0.5),
        (dict(min_lod=3.0), 2.0, 3.0),
        (dict(max_lod=1.25), 64.0, 1.25),
        (dict(lod_bias=2.0, max_lod=3.0), 4.0, 3.0),
    ],
)
def test_bias_and_clamps(opts, scale, want):
    assert lod(_iso(scale), FilterOptions(**opts))[0] == pytest.approx(want)


def test_lambda_is_clamped_to_the_coarsest_level():
    tex = checkerboard(16, 4)
    out = get_filter("trilinear")(tex, [[0.3, 0.3]], _iso(1e9))
    np.testing.assert_allclose(out, 0.5, atol=1e-7)


@settings(max_examples=500, deadline=None)
@given(j=st.lists(st.floats(-1e3, 1e3), min_size=4, max_size=4))
def test_gl_lambda_within_vk_gl_cts_bounds(j):
    """VK-GL-CTS tcuTexLookupVerifier: per axis max(|du|, |dv|) <= scale <= |du| + |dv|, so
    lambda lies in [log2 max_axis max(|du|,|dv|), log2 max_axis (|du| + |dv|)]."""
    jac = np.array(j).reshape(1, 2, 2)
    lo = max(max(abs(jac[0, 0, 0]), abs(jac[0, 1, 0])), max(abs(jac[0, 0, 1]), abs(jac[0, 1, 1])))
    hi = max(abs(jac[0, 0, 0]) + abs(jac[0, 1, 0]), abs(jac[0, 0, 1]) + abs(jac[0, 1, 1]))
    lam = lod(jac, FilterOptions(min_lod=-1e9))[0]
    if lo == 0:  # lo is the largest |entry|: J = 0, the base level (min_lod)
        assert lam == -1e9
        return
    assert math.log2(lo) - 1e-12 <= lam <= math.log2(hi) + 1e-12


@settings(max_examples=300, deadline=None)
@given(j=st.lists(st.floats(-100, 100), min_size=4, max_size=4), u=st.floats(-10, 10), v=st.floats(-10, 10))
def test_mip_results_within_the_texel_range(j, u, v):
    rng = np.random.default_rng(17)
    data = rng.random((16, 8, 1))
    tex = Texture(data)
    for name in ("mip_nearest", "trilinear"):
        out = get_filter(name)(tex, [[u, v]], np.array(j).reshape(1, 2, 2))[0, 0]
        assert data.min() - 1e-7 <= out <= data.max() + 1e-7


def test_trilinear_removes_the_moire_of_bilinear_on_the_example_scene():
    """Far rows of the example plane: bilinear keeps full-contrast noise (aliasing), trilinear
    tends to the checker mean 0.5 (blur, no aliasing)."""
    cam = Camera(width=128, height=128, fov_y=60)
    mesh = checker_plane(cam, size=40.0, repeats=20.0, distance=4.0, obliquity=75.0)
    f = rasterize(mesh, cam)
    tex = checkerboard(512, 8)
    jac = f.texel_jacobian(512, 512)
    far = f.mask.copy()
    rows = np.nonzero(f.mask.any(axis=1))[0]
    far[rows[10]:] = False  # the ten rows nearest the horizon
    sel = far[f.mask]
    tri = get_filter("trilinear")(tex, f.uv[f.mask], jac)[sel, 0]
    bil = get_filter("bilinear")(tex, f.uv[f.mask], jac)[sel, 0]
    assert np.std(bil) > 0.3 and np.std(tri) < 0.1
    assert abs(tri.mean() - 0.5) < 0.05


@settings(max_examples=300, deadline=None)
@given(j=st.lists(st.floats(-1e6, 1e6), min_size=4, max_size=4))
def test_major_axis_rule_is_the_largest_singular_value(j):
    jac = np.array(j).reshape(1, 2, 2)
    want = np.linalg.svd(jac[0], compute_uv=False)[0]
    rho = 2.0 ** lod(jac, FilterOptions(lod_rule="major", min_lod=-2000))[0]
    if want == 0:
        assert rho == 2.0**-2000
    else:
        assert rho == pytest.approx(want, rel=1e-9)


@pytest.mark.parametrize("obliquity", [0.0, 60.0])
def test_quad_derivatives_are_differences_of_the_exact_map(obliquity):
    """Coarse quad derivatives equal the exact Jacobian where uv is affine (a fronto-parallel
    plane) and differ from it by the second-order term under perspective: |dJ| <= |J'| (1 px)."""
    from aliasing.raster.derivatives import quad_jacobian
    from aliasing.raster.projective import projective_maps

    cam = Camera(width=32, height=32, fov_y=60)
    mesh = checker_plane(cam, size=2.0, repeats=2.0, distance=2.0, obliquity=obliquity)
    f = rasterize(mesh, cam)
    idx = np.flatnonzero(f.mask)
    quad = quad_jacobian(projective_maps([mesh], cam), f.triangle_id, idx, 64, 64)
    exact = f.texel_jacobian(64, 64)
    if obliquity == 0:
        np.testing.assert_allclose(quad, exact, atol=1e-9)
    else:
        rel = np.abs(quad - exact).max() / np.abs(exact).max()
        assert 1e-4 < rel < 0.2
    # all four pixels of a quad share the derivative (coarse)
    r, c = np.divmod(idx, 32)
    key = (r // 2) * 16 + c // 2
    for q in np.unique(key)[:50]:
        sel = key == q
        np.testing.assert_allclose(quad[sel], np.broadcast_to(quad[sel][0], quad[sel].shape), rtol=1e-9)  # (both triangles of the plane: same map up to rounding)


@pytest.mark.parametrize("name", ["trilinear", "mip_nearest"])
@pytest.mark.parametrize("channels", [1, 3, 4])
def test_fused_render_pass_equals_the_public_filter(rng, name, channels):
    """The renderer's fused MIP pass (LOD from the uv Jacobian buffer in place, lookups written
    straight into the image) gives the colours and diagnostics of ``sample`` on the gathered uv
    and Jacobians, to rounding: the two compiled copies of the LOD arithmetic may contract
    multiply-adds differently, a few ulps of lambda (1e-15) and so of the colours, whose slope in
    lambda is below 1. 4-channel textures take the unfused path."""
    from aliasing.camera import Camera
    from aliasing.filters import FilterOptions, get_filter
    from aliasing.geometry import checker_plane
    from aliasing.raster import rasterize
    from aliasing.render import shade
    from aliasing.texture import Texture

    cam = Camera(width=96, height=80, fov_y=60.0, near=0.01, far=100.0)
    mesh = checker_plane(cam, size=10.0, repeats=4.0, distance=3.0, obliquity=70.0, rotation=20.0)
    frags = rasterize([mesh], cam)
    tex = Texture(rng.random((64, 48, channels)), wrap="mirror")
    opts = FilterOptions(lod_bias=0.3, min_lod=0.2)
    d_fused = {}
    img = shade(frags, [tex], name, opts, (0.1, 0.2, 0.3), diagnostics=d_fused)
    d_ref = {}
    want = get_filter(name)(tex, frags.uv[frags.mask], frags.texel_jacobian(tex.width, tex.height), options=opts, diagnostics=d_ref)
    want = np.repeat(want, 3, axis=1) if channels == 1 else want[:, :3]
    np.testing.assert_allclose(img[frags.mask], want, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(img[~frags.mask], np.broadcast_to([0.1, 0.2, 0.3], img[~frags.mask].shape))
    np.testing.assert_allclose(d_fused["lod"], d_ref["lod"], rtol=0, atol=1e-14)
    np.testing.assert_array_equal(d_fused["texels"], d_ref["texels"])


@pytest.mark.parametrize("wrap, size", [("repeat", (64, 32)), ("mirror", (32, 64)), ("clamp", (64, 32)), ("clamp", (40, 24))])
@pytest.mark.parametrize("nearest", [True, False])
def test_vector_lookups_equal_the_per_pixel_loop(rng, wrap, size, nearest):
    """The MIP lookups' vector path (`_mip_blocks`: blocks of pixels set up in a loop LLVM makes
    vector code of) gives bit for bit what the per-pixel loop (`_mip_pixels`) gives, for every
    wrap it serves (repeat and mirror of powers of two, clamp of any size), uv far outside [0, 1),
    blocks whose pixels read one level and blocks that mix levels, lambda <= 0, integer lambda
    (one level of the blend), fractional lambda and lambda past the coarsest level."""
    from aliasing.filters import _mip

    w, h = size
    tex = Texture(rng.random((h, w, 3)), wrap=wrap)
    pyr = tex.mip(True)
    q = pyr.n_levels - 1
    buf, off, widths, heights = pyr.packed(q)
    n = 5000
    uv_image = (rng.random((1, n, 2)) * 6.0 - 3.0)
    lam = np.concatenate([
        np.full(1500, 1.25),                                  # one level pair: uniform blocks
        rng.uniform(-1.0, q + 1.0, 1500),                     # mixed blocks
        rng.integers(-1, q + 2, 1000).astype(np.float64),     # whole lambda: f = 0, clamps at both ends
        np.repeat(rng.uniform(0.0, q, 20), 50),               # runs of one level, starting mid-block
    ])
    idx = rng.permutation(n).astype(np.int64)
    assert _mip._vector_path(tex, widths, heights, np.empty((1, 1, 3)))
    a = np.full((1, n, 3), np.nan)
    b = np.full((1, n, 3), np.nan)
    _mip._mip_blocks(buf, off, widths, heights, uv_image, idx, lam, tex.wrap_code, nearest, a)
    _mip._mip_pixels(buf, off, widths, heights, 3, uv_image, idx, lam, tex.wrap_code, tex.border_linear, nearest, b)
    assert not np.isnan(a).any()
    np.testing.assert_array_equal(a, b)


def test_vector_lookups_are_not_used_where_they_do_not_apply(rng):
    from aliasing.filters import _mip

    image = np.empty((1, 1, 3))
    for wrap, size, channels in (("border", 64, 3), ("repeat", 48, 3), ("mirror", 48, 3), ("repeat", 64, 1), ("clamp", 64, 4)):
        tex = Texture(rng.random((size, size, channels)), wrap=wrap)
        _, _, widths, heights = tex.mip(True).packed(tex.mip(True).n_levels - 1)
        assert not _mip._vector_path(tex, widths, heights, image), (wrap, size, channels)
