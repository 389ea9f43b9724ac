"""Footprint filters (mip_nearest, trilinear, rip, aniso, ewa, sat): hard cases and CTS-style checks."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aliasing.camera import Camera
from aliasing.filters import FilterOptions, filter_names, get_filter
from aliasing.geometry import checker_plane
from aliasing.raster import rasterize
from aliasing.texture import Texture, checkerboard
from oracles import wrapped

FOOTPRINT = ["mip_nearest", "trilinear", "rip", "aniso", "ewa", "sat"]


def _iso(scale, n=1):
    return np.tile(np.eye(2) * scale, (n, 1, 1))


def _oblique(obliquity=60.0, checks=16, size=128, rotation=0.0):
    cam = Camera(width=size, height=size, fov_y=60)
    mesh = checker_plane(cam, size=6.0, repeats=2.0, distance=3.0, obliquity=obliquity, rotation=rotation)
    f = rasterize(mesh, cam)
    tex = checkerboard(256, checks)
    return tex, f.uv[f.mask], f.texel_jacobian(256, 256)


@pytest.mark.parametrize("name", FOOTPRINT)
def test_zero_derivatives_give_base_level_and_no_nan(name):
    tex = checkerboard(64, 8)
    uv = np.random.default_rng(1).random((100, 2))
    out = get_filter(name)(tex, uv, np.zeros((100, 2, 2)))
    assert np.all(np.isfinite(out))
    # sat's smallest box is one texel wide: the box average of the box-reconstructed texture over
    # a texel-sized box is exactly bilinear interpolation (up to the table's rounding)
    np.testing.assert_allclose(out, get_filter("bilinear")(tex, uv, None), atol=1e-12 if name != "sat" else 1e-9)


@pytest.mark.parametrize("name", ["mip_nearest", "trilinear"])
@pytest.mark.parametrize("k", range(6))
@pytest.mark.parametrize("opts, level_of", [
    ({}, lambda k: k),
    ({"lod_bias": 1.0}, lambda k: min(k + 1, 6)),
    ({"lod_bias": -2.0}, lambda k: max(k - 2, 0)),
    ({"max_lod": 2.0}, lambda k: min(k, 2)),
    ({"min_lod": 3.0}, lambda k: max(k, 3)),
])
def test_piglit_miplevel_selection(name, k, opts, level_of):
    """piglit tex-miplevel-selection: level k filled with colour k, a screen-aligned footprint
    scaled by 2^k returns colour k; bias and min/max LOD clamps move it as GL says."""
    tex = Texture(np.zeros((64, 64, 1)))
    pyr = tex.mip()
    pyr.set_levels([np.full((64 >> j, 64 >> j, 1), float(j)) for j in range(1, 7)])
    uv = np.random.default_rng(k).random((50, 2))
    out = get_filter(name)(tex, uv, _iso(2.0**k, 50), options=FilterOptions(**opts))
    np.testing.assert_allclose(out, level_of(k), atol=1e-12)


def test_rip_equals_trilinear_for_isotropic_axis_aligned_footprints():
    """At integer lambda both read the same level ((k, k) of the RIP map is MIP level k); at
    fractional lambda RIP also reads the off-diagonal levels: the difference is bounded by
    f (1 - f) |T(k+1, k) + T(k, k+1) - T(k) - T(k+1)| and is small on a smooth texture."""
    rng = np.random.default_rng(4)
    tex = Texture(rng.random((64, 64, 3)))
    uv = rng.random((300, 2))
    for k in range(5):
        j = _iso(2.0**k, 300)
        np.testing.assert_allclose(get_filter("rip")(tex, uv, j), get_filter("trilinear")(tex, uv, j), atol=1e-6)
    j = _iso(2.0**2.5, 300)
    assert np.abs(get_filter("rip")(tex, uv, j) - get_filter("trilinear")(tex, uv, j)).max() < 0.1


def test_anisotropic_filters_differ_from_trilinear_by_2_to_5_percent():
    """VK-GL-CTS texture.filtering.anisotropy: on an oblique plane anisotropic filtering must
    visibly differ from isotropic (mean |difference| > 0.02) without breaking it (< 0.05).
    Plane at 75 degrees, 16 checks on a 256^2 texture (0.043 / 0.023 / 0.030 measured)."""
    tex, uv, jac = _oblique(obliquity=75.0)
    tri = get_filter("trilinear")(tex, uv, jac)
    for name in ("aniso", "rip", "ewa"):
        d = np.abs(get_filter(name)(tex, uv, jac) - tri).mean()
        assert 0.02 < d < 0.05, (name, d)


def test_rip_loses_its_advantage_under_in_plane_rotation():
    """RIP maps only handle axis-aligned anisotropy. Against the ground truth, RIP beats trilinear
    on the plane whose anisotropy is along v (measured RMS 0.044 vs 0.067) but not when the
    texture is rotated 45 degrees in the plane (0.067 vs 0.068), where EWA still does."""
    from aliasing.reference import reference_image

    err = {}
    for rot in (0.0, 45.0):
        cam = Camera(width=128, height=128, fov_y=60)
        mesh = checker_plane(cam, size=6.0, repeats=2.0, distance=3.0, obliquity=60.0, rotation=rot)
        f = rasterize(mesh, cam)
        tex = checkerboard(256, 16)
        ref = reference_image(f, [mesh], cam, [tex], (0, 0, 0))[f.mask]
        uv, jac = f.uv[f.mask], f.texel_jacobian(256, 256)
        err[rot] = {n: np.sqrt(np.mean((get_filter(n)(tex, uv, jac) - ref) ** 2)) for n in ("trilinear", "rip", "ewa")}
    assert err[0.0]["rip"] < 0.8 * err[0.0]["trilinear"]
    assert err[45.0]["rip"] > 0.9 * err[45.0]["trilinear"]
    assert err[45.0]["ewa"] < 0.9 * err[45.0]["trilinear"]


@pytest.mark.parametrize("obliquity", [89.0, 89.9, 89.99])
def test_grazing_planes_every_footprint_filter(obliquity):
    cam = Camera(width=48, height=48, fov_y=60)
    mesh = checker_plane(cam, size=200.0, repeats=100.0, distance=2.0, obliquity=obliquity)
    f = rasterize(mesh, cam)
    tex = checkerboard(64, 8)
    jac = f.texel_jacobian(64, 64)
    for name in FOOTPRINT:
        diag = {}
        kw = {"diagnostics": diag}
        out = get_filter(name)(tex, f.uv[f.mask], jac, options=FilterOptions(max_aniso=16), **kw)
        assert np.all(np.isfinite(out)) and out.min() >= -1e-9 and out.max() <= 1 + 1e-9
        if "lod" in diag:
            assert np.all(np.isfinite(diag["lod"])) and diag["lod"].max() <= tex.mip().n_levels - 1
        if "probes" in diag:
            assert diag["probes"].max() <= 16
        if name == "trilinear":  # where the footprint exceeds the whole texture: the checker mean
            beyond = diag["lod"] >= tex.mip().n_levels - 1
            if beyond.any():
                np.testing.assert_allclose(out[beyond], 0.5, atol=1e-3)


@settings(max_examples=300, deadline=None)
@given(j=st.lists(st.floats(-1e4, 1e4), min_size=4, max_size=4), u=st.floats(-100, 100), v=st.floats(-100, 100),
       name=st.sampled_from(sorted(filter_names())))
def test_every_filter_stays_within_the_texel_range(j, u, v, name):
    data = np.random.default_rng(23).random((8, 16, 1)).astype(np.float32)  # exactly the texels
    out = get_filter(name)(Texture(data), [[u, v]], np.array(j).reshape(1, 2, 2))[0, 0]
    assert data.min() - 1e-9 <= out <= data.max() + 1e-9


@pytest.mark.parametrize("name", ["bilinear", "trilinear", "ewa"])
def test_float32_and_float64_uv_agree_within_the_precision_bound(name):
    """u = 1e4 + f: float32 keeps u to ulp(1e4)/2 = 4.9e-4, i.e. 4.9e-4 W texels; a filter that
    is Lipschitz with constant G (value change per texel) moves by at most G 4.9e-4 W."""
    rng = np.random.default_rng(8)
    w = 64
    data = rng.random((w, w, 1))
    tex = Texture(data)
    f = rng.random(500)
    uv64 = np.stack([1e4 + f, 0.37 + 0 * f], 1)
    uv32 = uv64.astype(np.float32).astype(np.float64)
    jac = _iso(1.5, 500)
    d = np.abs(get_filter(name)(tex, uv64, jac) - get_filter(name)(tex, uv32, jac)).max()
    bound = 1.0 * (np.spacing(np.float32(1e4)) / 2) * w  # G <= 1 per texel for data in [0, 1]
    assert d <= bound + 1e-12


def test_diagnostics_are_reported():
    tex, uv, jac = _oblique()
    for name, keys in {"trilinear": {"lod", "texels"}, "rip": {"lod_u", "lod_v", "texels"},
                       "aniso": {"lod", "anisotropy", "probes", "texels"}, "ewa": {"lod", "anisotropy", "texels"},
                       "sat": {"texels"}}.items():
        diag = {}
        get_filter(name)(tex, uv, jac, diagnostics=diag)
        assert keys <= set(diag), name
        for key in keys:
            assert len(diag[key]) == len(uv)
    diag = {}
    get_filter("aniso")(tex, uv, jac, diagnostics=diag)
    assert diag["probes"].max() > 1 and np.all(diag["probes"] <= 16)


def test_no_seam_across_level_boundaries():
    """Trilinear is continuous in lambda: crossing an integer level changes the result by no more
    than the blend weight's step (here 2e-6 of a level) allows; mip_nearest jumps there."""
    rng = np.random.default_rng(9)
    tex = Texture(rng.random((64, 64, 1)))
    uv = rng.random((400, 2))
    for k in (1, 2, 3):
        lo = get_filter("trilinear")(tex, uv, _iso(2.0 ** (k - 1e-6), 400))
        hi = get_filter("trilinear")(tex, uv, _iso(2.0 ** (k + 1e-6), 400))
        assert np.abs(hi - lo).max() < 1e-5
    lo = get_filter("mip_nearest")(tex, uv, _iso(2.0 ** (1.5 - 1e-6), 400))
    hi = get_filter("mip_nearest")(tex, uv, _iso(2.0 ** (1.5 + 1e-6), 400))
    assert np.abs(hi - lo).max() > 0.05


@pytest.mark.parametrize("jac", [[[3.0, 0.0], [0.0, 0.7]], [[1.2, -2.5], [0.9, 4.0]], [[0.3, 0.1], [-0.2, 0.4]], [[40.0, 3.0], [2.0, 1.5]]])
def test_ewa_weights_are_what_ewa_sample_averages(rng, jac):
    """`ewa.weights` (the footprint views' EWA panel) lists exactly the texels and weights
    `ewa.sample` averages: their weighted sum over the wrapped texels of each level equals the
    lookup (a random texture, so any wrong texel or weight shows)."""
    from aliasing.filters import ewa

    tex = Texture(rng.random((64, 64, 3)), wrap="repeat")
    uv = rng.random((1, 2))
    j = np.array(jac)[None]
    got = ewa.sample(tex, uv, j)[0]
    entries = ewa.weights(tex, uv, j)
    assert entries, "the lookup should filter, not fall back"
    pyr = tex.mip()
    want = sum((e["weight"][:, None] * pyr.level(e["level"])[e["t"] % pyr.size(e["level"])[1], e["s"] % pyr.size(e["level"])[0]]).sum(axis=0)
               for e in entries)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


@pytest.mark.parametrize("wrap", ["repeat", "mirror", "clamp", "border"])
@pytest.mark.parametrize("channels", [1, 3, 4])
def test_ewa_is_its_weighted_texels_in_every_wrap_mode(rng, wrap, channels):
    """Each `ewa.sample` lookup equals the weighted sum of the texels `ewa.weights` lists, each
    texel wrapped here by numpy: lookups inside the texture, across its edges and whole periods
    away (negative too), so both of the kernel's reads are compared with the same oracle, the
    direct one (a box within one period of a repeating level, or inside a level) and the wrapped
    one (each texel wrapped, or the border colour)."""
    from aliasing.filters import ewa

    tex = Texture(rng.random((32, 48, channels)), wrap=wrap, border=tuple(rng.random(channels)))
    pyr = tex.mip()
    n_direct = n_levels = 0
    for k in range(80):
        uv = np.array([[rng.uniform(-0.1, 1.1), rng.uniform(-0.1, 1.1)]]) + (rng.integers(-3, 4, 2) if k % 2 else 0)
        angle = rng.uniform(0, np.pi)
        rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
        j = (rot @ np.diag([rng.uniform(0.5, 12.0), rng.uniform(0.3, 3.0)]))[None]
        entries = ewa.weights(tex, uv, j)
        if not entries:
            continue
        want = np.zeros(channels)
        for e in entries:
            lw, lh = e["size"]
            si, ti = wrapped(e["s"], lw, wrap), wrapped(e["t"], lh, wrap)
            texels = np.where(((si < 0) | (ti < 0))[:, None], np.asarray(tex.border), pyr.level(e["level"])[ti, si])
            want += (e["weight"][:, None] * texels).sum(axis=0)
            # the level's box, and whether the kernel reads it directly
            axes = ewa.ewa_axes(*j[0].ravel(), float(tex.width), float(tex.height), FilterOptions().max_aniso)[:4]
            s0, s1, t0, t1 = ewa.ewa_ellipse(uv[0, 0], uv[0, 1], *axes, lw, lh)[5:]
            if wrap == "repeat":
                n_direct += int(s0 // lw == s1 // lw and t0 // lh == t1 // lh)
            else:
                n_direct += int(s0 >= 0 and s1 < lw and t0 >= 0 and t1 < lh)
            n_levels += 1
        np.testing.assert_allclose(ewa.sample(tex, uv, j)[0], want, rtol=0, atol=1e-12)
    assert 0.1 < n_direct / n_levels < 0.9, (n_direct, n_levels)  # both reads were compared


@pytest.mark.parametrize("name", ["rip", "aniso", "ewa", "sat"])
@pytest.mark.parametrize("channels,wrap", [(1, "mirror"), (3, "clamp"), (3, "border"), (4, "repeat")])
def test_fused_render_pass_equals_the_public_filter(rng, name, channels, wrap):
    """The renderer's fused pass of each footprint filter (uv and Jacobian read in place from the
    fragments, colours written straight into the image) gives the colours and diagnostics of
    ``sample`` on the gathered uv and Jacobians, exactly: ``sample`` runs the same compiled kernel
    on a 1 x N image with the Jacobian scale 1, and scaling the uv Jacobian by the texture size
    is the same multiplication in both (``texel_jacobian``). 4-channel textures take the gather
    path. The default options and a biased, clamped LOD both."""
    from aliasing.render import shade

    cam = Camera(width=96, height=80, fov_y=60.0, near=0.01, far=100.0)
    mesh = checker_plane(cam, size=10.0, repeats=4.0, distance=3.0, obliquity=70.0, rotation=20.0)
    frags = rasterize([mesh], cam)
    tex = Texture(rng.random((64, 48, channels)), wrap=wrap, **({"border": (0.2, 0.4, 0.6)} if wrap == "border" else {}))
    for opts in (FilterOptions(), FilterOptions(lod_bias=0.3, min_lod=0.2, max_aniso=4)):
        d_fused = {}
        img = shade(frags, [tex], name, opts, (0.1, 0.2, 0.3), diagnostics=d_fused)
        d_ref = {}
        want = get_filter(name)(tex, frags.uv[frags.mask], frags.texel_jacobian(tex.width, tex.height), options=opts, diagnostics=d_ref)
        want = np.repeat(want, 3, axis=1) if channels == 1 else want[:, :3]
        np.testing.assert_array_equal(img[frags.mask], want)
        np.testing.assert_array_equal(img[~frags.mask], np.broadcast_to([0.1, 0.2, 0.3], img[~frags.mask].shape))
        assert d_fused.keys() == d_ref.keys()
        for key in d_ref:
            np.testing.assert_array_equal(d_fused[key], d_ref[key])


def _box_oracle(tex, x0, x1, y0, y1):
    """The mean of the box-reconstructed texture over [x0, x1] x [y0, y1] (texel units), by
    brute force: each unwrapped texel cell's overlap with the rectangle, the cell's texel by the
    wrap mode's rule (`aliasing.texture.wrap.wrap_index`), the border colour outside a bordered
    texture."""
    from aliasing.texture.wrap import wrap_index

    lin = np.concatenate([tex.linear, tex.border_linear[None, None, :]], axis=None).reshape(-1, tex.channels)
    code = tex.wrap_code

    def axis(lo, hi, n):
        cells = np.arange(np.floor(lo), np.ceil(hi), dtype=np.int64)
        length = np.minimum(cells + 1, hi) - np.maximum(cells, lo)
        return np.array([wrap_index(int(c), n, code) for c in cells]), length

    ix, lx = axis(x0, x1, tex.width)
    iy, ly = axis(y0, y1, tex.height)
    flat = np.where((iy[:, None] < 0) | (ix[None, :] < 0), tex.width * tex.height, iy[:, None] * tex.width + ix[None, :])
    return np.einsum("y,x,yxc->c", ly, lx, lin[flat]) / ((x1 - x0) * (y1 - y0))


def test_ewa_weight_table_is_within_its_derived_bound_of_the_gaussian():
    """EWA's texel weight, exp(-2 r^2) - exp(-2) interpolated in a 1025-entry table, against the
    exact function on a dense grid and at random points: within `WEIGHT_ERROR` (linear
    interpolation's h^2/8 max|f''| = 4/(8 * 1024^2) = 4.8e-7, plus roundings), exact at the
    table's nodes, never negative, and 0 at the ellipse's edge."""
    from aliasing.filters.ewa import ALPHA, WEIGHT_ERROR, WEIGHT_STEPS, WEIGHT_TABLE, gaussian_weights

    r2 = np.concatenate([np.linspace(0.0, 1.0, 1_000_001), np.random.default_rng(5).random(100_000)])
    got = gaussian_weights(r2)
    exact = np.exp(-ALPHA * r2) - np.exp(-ALPHA)
    err = np.abs(got - exact)
    assert err.max() <= WEIGHT_ERROR and err.max() > 0.5 * (ALPHA * ALPHA / (8 * WEIGHT_STEPS ** 2))  # the bound is tight
    nodes = np.arange(WEIGHT_STEPS + 1) / WEIGHT_STEPS
    np.testing.assert_array_equal(gaussian_weights(nodes), WEIGHT_TABLE)
    assert got.min() >= 0.0 and gaussian_weights(np.array([1.0]))[0] == 0.0


@pytest.mark.parametrize("jac", [[[3.0, 0.0], [0.0, 0.7]], [[1.2, -2.5], [0.9, 4.0]], [[40.0, 3.0], [2.0, 1.5]]])
def test_ewa_is_within_the_table_bound_of_the_exact_gaussian_average(rng, jac):
    """`ewa.sample` against the same texels averaged with the exact Gaussian weights (np.exp):
    each level's mean moves by at most WEIGHT_ERROR * n / sum(w) for n texels of values in
    [0, 1] (|sum d_i (c_i - m)| / sum w with |d_i| <= WEIGHT_ERROR, |c_i - m| <= 1)."""
    from aliasing.filters import ewa

    tex = Texture(rng.random((64, 64, 3)), wrap="repeat")
    uv = rng.random((1, 2))
    j = np.array(jac)[None]
    got = ewa.sample(tex, uv, j)[0]
    pyr = tex.mip()
    want, tol = 0.0, 0.0
    for e in ewa.weights(tex, uv, j):
        ss, tt, a, b, c = e["ellipse"]
        ds, dt = e["s"] - ss, e["t"] - tt
        w = np.exp(-ewa.ALPHA * (a * ds * ds + b * ds * dt + c * dt * dt)) - np.exp(-ewa.ALPHA)
        share = e["weight"].sum()
        lw, lh = e["size"]
        texels = pyr.level(e["level"])[e["t"] % lh, e["s"] % lw]
        want = want + share * (w[:, None] * texels).sum(axis=0) / w.sum()
        tol += share * ewa.WEIGHT_ERROR * len(w) / w.sum()
    assert np.abs(got - want).max() <= tol + 1e-14 and tol < 1e-5


@pytest.mark.parametrize("wrap", ["repeat", "mirror", "clamp", "border"])
def test_sat_is_the_exact_box_mean_inside_and_across_periods(rng, wrap):
    """sat gives the box mean over the footprint's bounding rectangle, against brute force, for
    rectangles inside the texture, across its edge, starting or ending exactly on it, several
    periods wide and wholly outside: the kernel takes its four-value path for those inside one
    period (for mirror the table's period is 2W x 2H; inside the texture for clamp and border) and
    the general formula for the rest, and both must give the exact mean. A diagonal Jacobian
    diag(2 e_u, 2 e_v) gives half-extents e_u, e_v. Tolerance: the table's values are at most
    its period's W H max|T| <= 4 * 35 = 140 (mirror) and each box is a few dozen float64
    operations on them, error < 100 * 2^-53 * 140 / area <= 1.6e-12 for areas >= 1 (the boxes here)."""
    tex = Texture(rng.random((5, 7, 3)), wrap=wrap, **({"border": (0.2, 0.4, 0.6)} if wrap == "border" else {}))
    # (u, v, half-extents in uv)
    boxes = [(0.31, 0.52, 0.12, 0.2), (0.5, 0.5, 0.45, 0.45),     # inside the texture
             (0.97, 0.40, 0.1, 0.15), (0.5, 0.05, 0.2, 0.2),       # across an edge
             (0.25, 0.3, 0.25, 0.15), (0.75, 0.5, 0.25, 0.1),      # from u = 0, to u = 1 exactly (x0 = 0, x1 = W)
             (0.5, 0.5, 4.3, 0.3), (3.7, -2.2, 1.4, 6.8),          # several periods
             (-1.6, 2.3, 0.3, 0.4)]                                # outside
    uv = np.array([(u, v) for u, v, _, _ in boxes])
    half = np.array([(eu, ev) for _, _, eu, ev in boxes])
    jac = np.zeros((len(boxes), 2, 2))
    jac[:, 0, 0] = 2 * half[:, 0] * tex.width
    jac[:, 1, 1] = 2 * half[:, 1] * tex.height
    got = get_filter("sat")(tex, uv, jac)
    for k, (u, v, eu, ev) in enumerate(boxes):
        cx, cy, ex, ey = u * tex.width, v * tex.height, eu * tex.width, ev * tex.height
        np.testing.assert_allclose(got[k], _box_oracle(tex, cx - ex, cx + ex, cy - ey, cy + ey), rtol=0, atol=1.6e-12, err_msg=f"box {k}")


def test_rip_lods_are_the_log2_of_the_box_extents_per_axis():
    """`rip.rip_lods` (public): lambda_u = log2(|du/dx| + |du/dy|), lambda_v = log2(|dv/dx| +
    |dv/dy|) in texels, clamped to each axis' coarsest level (a 64 x 64 texture: 6)."""
    from aliasing.filters.rip import rip_lods

    tex = checkerboard(64, 8)
    jac = np.array([[[4.0, 0.0], [0.0, 1.0]], [[2.0, 2.0], [0.5, -1.5]], [[1e3, 0.0], [0.0, 8.0]]])
    got = rip_lods(tex, jac, FilterOptions())
    np.testing.assert_allclose(got, [[2.0, 0.0], [2.0, 1.0], [6.0, 3.0]], atol=1e-12)
