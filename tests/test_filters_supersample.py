"""The supersample filter (`aliasing.filters.supersample`): N x N stratified bilinear lookups.

Oracles: N = 1 is bilinear exactly (one offset, 0); a constant texture stays constant; bilinear
interpolation reproduces a function linear in (u, v) exactly, and the offsets are symmetric, so
on a ramp the mean is the ramp at the pixel centre (to float64 rounding, 1e-12); on the floor
scene the error against the exact reference falls as N grows (the box average it converges to is
the reference's definition).
"""

import tomllib
from pathlib import Path

import numpy as np
import pytest

from aliasing.errors import FilterError
from aliasing.filters import FilterOptions, get_filter
from aliasing.render import render
from aliasing.scene import parse_scene
from aliasing.texture import Texture

ss = get_filter("supersample")
RNG = np.random.default_rng(7)


def _jac(n):
    return RNG.normal(0, 3, (n, 2, 2))


def test_one_sample_is_bilinear():
    tex = Texture(RNG.random((12, 20, 3)))
    uv, jac = RNG.random((200, 2)), _jac(200)
    np.testing.assert_array_equal(ss(tex, uv, jac, options=FilterOptions(supersample=1)), get_filter("bilinear")(tex, uv, jac))


def test_a_constant_texture_stays_constant():
    tex = Texture(np.full((8, 8, 3), 0.3))
    out = ss(tex, RNG.random((50, 2)), _jac(50), options=FilterOptions(supersample=5))
    np.testing.assert_allclose(out, float(tex.linear[0, 0, 0]), rtol=0, atol=1e-12)  # texels are stored as float32


def test_a_linear_ramp_averages_to_its_centre_value():
    w, h = 64, 32
    j, i = np.mgrid[0:h, 0:w]
    tex = Texture(np.stack([(i + 0.5) / w, (j + 0.5) / h], -1)[..., [0, 1, 1]], wrap="clamp")
    uv = 0.3 + 0.4 * RNG.random((100, 2))
    jac = RNG.normal(0, 1.5, (100, 2, 2))  # small enough that every lookup stays inside the clamp-free interior
    out = ss(tex, uv, jac, options=FilterOptions(supersample=6))
    np.testing.assert_allclose(out[:, 0], uv[:, 0], atol=1e-12)
    np.testing.assert_allclose(out[:, 1], uv[:, 1], atol=1e-12)


def test_error_against_the_reference_falls_with_n():
    p = Path(__file__).resolve().parents[1] / "studies" / "oblique_plane.toml"
    d = tomllib.loads(p.read_text())
    d["camera"]["resolution"] = [96, 96]
    scene = parse_scene(d, base=p.parent)
    ref = render(scene, filter_name="reference")
    m = ref.mask

    def rmse(img):
        return float(np.sqrt(np.mean((img[m] - ref.image[m]) ** 2)))

    errs = [rmse(render(scene, filter_name="supersample", options=FilterOptions(supersample=n)).image)
            for n in (1, 2, 4, 8)]
    assert errs == sorted(errs, reverse=True) and errs[-1] < 0.5 * errs[0], errs


@pytest.mark.parametrize("bad", [0, 65, 2.5, True])
def test_n_is_validated(bad):
    with pytest.raises(FilterError, match="supersample must be a whole number"):
        FilterOptions(supersample=bad)
