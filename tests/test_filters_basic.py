"""point and bilinear: the bilinear formula, texel centres, wrap modes, a scipy peer."""

import math

import numpy as np
import pytest
import scipy.ndimage as ndi
from hypothesis import given, settings
from hypothesis import strategies as st

from aliasing.errors import FilterError
from aliasing.filters import FilterOptions, filter_names, get_filter
from aliasing.texture import Texture
from oracles import wrapped

EPS = np.finfo(np.float64).eps


def _index_texture(w, h, wrap="repeat"):
    """A texture whose texel (column i, row j) holds (i, j, 100 i + j): lookups reveal indices."""
    j, i = np.mgrid[0:h, 0:w]
    return Texture(np.stack([i, j, 100 * i + j], -1).astype(np.float32), wrap=wrap, border=(-1, -1, -1))


def _oracle_index(k, n, mode):
    """Floor-modulo wrap oracle, written independently of the kernel (plain Python ints)."""
    if mode == "repeat":
        return k - n * math.floor(k / n)
    if mode == "mirror":
        m = k - 2 * n * math.floor(k / (2 * n))
        return m if m < n else 2 * n - 1 - m
    if mode == "clamp":
        return min(max(k, 0), n - 1)
    return k if 0 <= k < n else None


@pytest.mark.parametrize("mode", ["repeat", "mirror", "clamp", "border"])
@pytest.mark.parametrize("u", [-1e6 + 0.5, -EPS, 0.0, 1 - EPS, 1.0, 0.37, -0.37, 2.9])
def test_point_wrap_matches_floor_modulo_oracle(mode, u):
    w, h = 8, 5
    tex = _index_texture(w, h, mode)
    for v in (0.3, u):
        got = get_filter("point")(tex, [[u, v]], None)[0]
        i = _oracle_index(math.floor(u * w), w, mode)
        j = _oracle_index(math.floor(v * h), h, mode)
        if i is None or j is None:
            np.testing.assert_array_equal(got, [-1, -1, -1])
        else:
            np.testing.assert_array_equal(got, [i, j, 100 * i + j])


@pytest.mark.parametrize("mode", ["repeat", "mirror", "clamp", "border"])
@pytest.mark.parametrize("n", [1, 2, 5, 8, 12, 64])
def test_wrap_index_matches_floor_modulo_oracle_in_range_and_out(mode, n):
    """Every index from -5n to 5n and some far ones, for powers of two (the kernel's forms
    without a branch on i) and other sizes (its in-range test, then a division)."""
    from aliasing.texture.wrap import WRAP_MODES, wrap_index

    for k in [*range(-5 * n, 5 * n + 1), -(2**40) - 3, 2**40 + 7, -(2**52), 2**52 - 1]:
        want = _oracle_index(k, n, mode)
        assert wrap_index(k, n, WRAP_MODES[mode]) == (-1 if want is None else want), (k, n, mode)


@pytest.mark.parametrize("mode", ["repeat", "mirror", "clamp"])
@pytest.mark.parametrize("u", [-1e6 + 0.5, -EPS, 0.0, 1 - EPS, 1.0])
def test_bilinear_wrap_matches_floor_modulo_oracle(mode, u):
    w, h = 8, 5
    tex = _index_texture(w, h, mode)
    rng = np.random.default_rng(3)
    data = rng.random((h, w, 1))
    tex = Texture(data, wrap=mode)
    x = u * w - 0.5
    i0 = math.floor(x)
    a = x - i0
    v = 0.55
    y = v * h - 0.5
    j0 = math.floor(y)
    b = y - j0
    T = lambda i, j: data[_oracle_index(j, h, mode), _oracle_index(i, w, mode), 0]
    want = (1 - a) * (1 - b) * T(i0, j0) + a * (1 - b) * T(i0 + 1, j0) + (1 - a) * b * T(i0, j0 + 1) + a * b * T(i0 + 1, j0 + 1)
    got = get_filter("bilinear")(tex, [[u, v]], None)[0, 0]
    assert got == pytest.approx(want, abs=1e-6)


@pytest.mark.parametrize("size", [(8, 4), (4, 16), (5, 3), (7, 11)])
def test_bilinear_at_texel_centres_returns_the_texel(size):
    w, h = size
    rng = np.random.default_rng(7)
    tex = Texture(rng.random((h, w, 3)).astype(np.float32))
    j, i = np.mgrid[0:h, 0:w]
    uv = np.stack([(i.ravel() + 0.5) / w, (j.ravel() + 0.5) / h], 1)
    got = get_filter("bilinear")(tex, uv, None)
    want = tex.linear.reshape(-1, 3).astype(np.float64)
    if w & (w - 1) == 0 and h & (h - 1) == 0:
        np.testing.assert_array_equal(got, want)  # (i + 0.5)/W * W - 0.5 is exact for powers of two
    else:
        # u = (i + 0.5)/W is rounded by half an ulp, so the fraction a is off by at most
        # W * ulp(u) ~ 2 eps max(W, H): the neighbour leaks in with that weight.
        np.testing.assert_allclose(got, want, rtol=0, atol=4 * EPS * max(w, h))


def test_bilinear_equals_scipy_map_coordinates_grid_wrap():
    """scipy's ``mode='grid-wrap'`` is the periodic one (``'wrap'`` is not); its coordinates
    put texel centres on integers, i.e. x = u W - 0.5 as here."""
    rng = np.random.default_rng(11)
    h, w = 37, 53
    data = rng.random((h, w, 3))
    tex = Texture(data)
    uv = rng.uniform(-3, 4, (5000, 2))
    got = get_filter("bilinear")(tex, uv, None)
    lin = tex.linear.astype(np.float64)
    want = np.stack([ndi.map_coordinates(lin[..., c], [uv[:, 1] * h - 0.5, uv[:, 0] * w - 0.5], order=1, mode="grid-wrap") for c in range(3)], 1)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-6)


@pytest.mark.parametrize("name", filter_names())
@pytest.mark.parametrize("mode", ["repeat", "mirror", "clamp", "border"])
def test_constant_texture_stays_constant(name, mode):
    c = np.float32(0.3)
    tex = Texture(np.full((6, 10, 3), c), wrap=mode, border=(c, c, c))
    rng = np.random.default_rng(5)
    uv = rng.uniform(-50, 50, (2000, 2))
    jac = rng.normal(0, 10, (2000, 2, 2))
    out = get_filter(name)(tex, uv, jac, options=FilterOptions())
    # weights sum to 1 in float64: the result is c to 1 ulp of float64 at c
    np.testing.assert_allclose(out, float(c), rtol=0, atol=2 * np.spacing(float(c)))


@settings(max_examples=200, deadline=None)
@given(u=st.floats(-1e4, 1e4), v=st.floats(-1e4, 1e4))
def test_bilinear_result_within_range_of_the_texels_read(u, v):
    rng = np.random.default_rng(13)
    data = rng.random((4, 6, 1))
    out = get_filter("bilinear")(Texture(data), [[u, v]], None)[0, 0]
    assert data.min() - 1e-7 <= out <= data.max() + 1e-7


def test_unknown_filter_lists_the_valid_ones():
    with pytest.raises(FilterError, match=r"unknown filter 'bilinaer' \(did you mean 'bilinear'\?\); valid filters: point, bilinear"):
        get_filter("bilinaer")


def test_bad_filter_inputs():
    tex = Texture(np.zeros((2, 2)))
    with pytest.raises(FilterError, match="uv must have shape"):
        get_filter("point")(tex, np.zeros((3, 3)), None)
    with pytest.raises(FilterError, match="jacobian must have shape"):
        get_filter("point")(tex, np.zeros((3, 2)), np.zeros((3, 2)))
    with pytest.raises(FilterError, match="NaN"):
        get_filter("bilinear")(tex, [[np.nan, 0.0]], None)
    with pytest.raises(FilterError, match="unknown option 'lod_bais'.*did you mean 'lod_bias'"):
        FilterOptions.from_mapping({"lod_bais": 1})


@pytest.mark.parametrize("name", ["point", "bilinear", "trilinear", "sat", "ewa"])
def test_uv_beyond_the_last_sub_texel_position_is_refused(name):
    """At 2^51 texels a coordinate has no fraction left: sat's box there had zero area and, with
    the kernels' numpy error model, a pixel would have been 0/0 = NaN. Refused by name instead;
    just inside the bound the lookup stays finite."""
    from aliasing.texture import checkerboard

    tex = checkerboard(1024, 8)
    jac = np.eye(2)[None] * 2.0
    with pytest.raises(FilterError, match=r"uv holds coordinates beyond \+-2.2e\+12 \(2\^51 texels"):
        get_filter(name)(tex, [[1e13, 0.25]], jac)
    assert np.isfinite(get_filter(name)(tex, [[2.0**51 / 1024 / 2, 0.25]], jac)).all()


def _numpy_lookup(tex, uv, name):
    """point (GL NEAREST) or bilinear (the bilinear formula) in plain numpy, texel by texel."""
    h, w = tex.height, tex.width
    lin = tex.linear.astype(np.float64)

    def at(i, j):
        i, j = wrapped(i, w, tex.wrap), wrapped(j, h, tex.wrap)
        return np.where(((i < 0) | (j < 0))[:, None], tex.border_linear, lin[np.maximum(j, 0), np.maximum(i, 0)])

    if name == "point":
        return at(np.floor(uv[:, 0] * w).astype(np.int64), np.floor(uv[:, 1] * h).astype(np.int64))
    x, y = uv[:, 0] * w - 0.5, uv[:, 1] * h - 0.5
    i, j = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
    a, b = (x - i)[:, None], (y - j)[:, None]
    return (1 - a) * (1 - b) * at(i, j) + a * (1 - b) * at(i + 1, j) + (1 - a) * b * at(i, j + 1) + a * b * at(i + 1, j + 1)


@pytest.mark.parametrize("name", ["point", "bilinear"])
@pytest.mark.parametrize("channels,wrap", [(1, "mirror"), (3, "repeat"), (3, "border"), (4, "clamp"), (4, "repeat")])
def test_footprint_free_frames_and_lookups_equal_a_numpy_oracle(name, channels, wrap):
    """point and bilinear, public ``sample`` and the renderer's fused pass, against the rule in
    numpy for 1-, 3- and 4-channel textures: the frames' loops read `Texture.frame_texels` with 3
    channels as a constant (grey repeated, alpha dropped), the lookups' loops the texture's own
    channels as a variable; both must give the rule's colours. The plane crosses texture periods,
    so lookups fall inside the texture, across its edges and whole periods away."""
    from aliasing.camera import Camera
    from aliasing.geometry import checker_plane
    from aliasing.raster import rasterize
    from aliasing.render import shade

    cam = Camera(width=96, height=80, fov_y=60.0, near=0.01, far=100.0)
    frags = rasterize([checker_plane(cam, size=10.0, repeats=4.0, distance=3.0, obliquity=70.0, rotation=20.0)], cam)
    rng = np.random.default_rng(17)
    tex = Texture(rng.random((24, 40, channels)), wrap=wrap, **({"border": (0.2, 0.4, 0.6, 0.8)[:channels]} if wrap == "border" else {}))
    uv = frags.uv[frags.mask]
    assert (np.abs(uv) > 1).any() and ((uv > 0) & (uv < 1)).any()  # inside, across edges, periods away
    want = _numpy_lookup(tex, uv, name)
    np.testing.assert_allclose(get_filter(name)(tex, uv, None), want, rtol=0, atol=1e-12)
    img = shade(frags, [tex], name, FilterOptions(), (0.1, 0.2, 0.3))
    np.testing.assert_allclose(img[frags.mask], np.repeat(want, 3, axis=1) if channels == 1 else want[:, :3], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(img[~frags.mask], np.broadcast_to([0.1, 0.2, 0.3], img[~frags.mask].shape))


@pytest.mark.parametrize("wrap, size", [("repeat", (64, 32)), ("mirror", (32, 64)), ("clamp", (64, 32)), ("clamp", (40, 24))])
@pytest.mark.parametrize("channels", [1, 3, 4])
def test_bilinear_vector_path_equals_the_per_lookup_loop(rng, wrap, size, channels):
    """The public bilinear lookups' vector path (`_fused._bilinear_blocks`: blocks of lookups set
    up in a loop LLVM makes vector code of, the next block's texels prefetched) gives bit for bit
    what the per-lookup loop gives, for every wrap it serves, uv far outside [0, 1) and a count
    that leaves a part block."""
    from aliasing.filters import _fused
    from aliasing.filters._common import fast_wrap

    w, h = size
    tex = Texture(rng.random((h, w, channels)), wrap=wrap)
    assert fast_wrap(tex, w, h)
    n = 3000 + 17
    uv = np.ascontiguousarray(rng.random((n, 2)) * 6.0 - 3.0)
    a, b = np.full((n, channels), np.nan), np.full((n, channels), np.nan)
    _fused._points(_fused.BILINEAR, tex.linear, tex.wrap_code, tex.border_linear, uv, a, True)
    _fused._points(_fused.BILINEAR, tex.linear, tex.wrap_code, tex.border_linear, uv, b, False)
    assert not np.isnan(a).any()
    np.testing.assert_array_equal(a, b)


def test_bilinear_vector_path_is_not_used_where_it_does_not_apply(rng):
    from aliasing.filters._common import fast_wrap

    for wrap, w, h in (("border", 64, 64), ("repeat", 48, 64), ("mirror", 64, 48)):
        assert not fast_wrap(Texture(rng.random((h, w, 3)), wrap=wrap), w, h), (wrap, w, h)
