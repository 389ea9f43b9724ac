"""The same scenes drawn by OpenGL on Mesa llvmpipe (the gl: methods, `aliasing.peers.gl`) and by
this project, each frame made by `aliasing.render.render`.

Tolerances, derived:
- point and bilinear: GL interpolates uv in float32 (relative 6e-8, i.e. 6e-8 x 20 repeats x 512
  texels = 6e-4 texel here): a pixel can only differ where its uv sits within that distance of a
  texel boundary, which on a 256^2 frame is a handful of pixels: at least 99.5% within 1/255
  (the 8-bit quantisation of GL's float framebuffer is not involved: the target is float32).
- mip_nearest and trilinear: the GL spec lets implementations approximate the scale factor; the
  VK-GL-CTS verifier accepts any lambda in [log2 max-abs, log2 sum-abs] of the derivatives, which
  is within +-1/2 of the exact log2 |J e| (max-abs >= |a|/sqrt 2, sum-abs <= sqrt 2 |a|). So every GL
  pixel must lie in the envelope of this project's result over LOD biases in [-1/2, 1/2]
  (sampled at 5 biases; the result is piecewise linear in lambda) plus 2/255 for float32 uv.
"""

import tomllib
from pathlib import Path

import numpy as np
import pytest

from aliasing.filters import FilterOptions
from aliasing.peers import GLRenderer
from aliasing.render import render
from aliasing.scene import parse_scene

EXAMPLE = Path(__file__).resolve().parents[1] / "studies" / "oblique_plane.toml"


@pytest.fixture(scope="module")
def scene():
    data = tomllib.loads(EXAMPLE.read_text())
    data["camera"]["resolution"] = [256, 256]
    return parse_scene(data, base=EXAMPLE.parent)


#: our filter -> the GL state that implements its rule
CLOSEST = {"point": "gl:nearest", "bilinear": "gl:linear", "mip_nearest": "gl:linear_mipmap_nearest", "trilinear": "gl:trilinear"}


def test_the_peer_is_mesa_llvmpipe():
    assert "llvmpipe" in GLRenderer(8, 8).renderer


@pytest.mark.parametrize("name", ["point", "bilinear"])
def test_point_and_bilinear_agree_with_opengl(scene, name):
    ref = render(scene, filter_name=CLOSEST[name]).image
    frame = render(scene, filter_name=name)
    m = frame.mask
    d = np.abs(ref[m] - frame.image[m]).max(axis=1)
    assert np.mean(d <= 1 / 255) >= 0.995, np.mean(d <= 1 / 255)


@pytest.mark.parametrize("name", ["mip_nearest", "trilinear"])
def test_mip_filters_agree_with_opengl_within_the_lod_approximations_gl_permits(scene, name):
    ref = render(scene, filter_name=CLOSEST[name]).image
    m = render(scene, filter_name=name).mask
    env = np.stack([render(scene.with_render(options=FilterOptions(lod_bias=b)), filter_name=name).image[m]
                    for b in (-0.5, -0.25, 0.0, 0.25, 0.5)])
    lo, hi = env.min(axis=0) - 2 / 255, env.max(axis=0) + 2 / 255
    inside = np.all((ref[m] >= lo) & (ref[m] <= hi), axis=1)
    assert inside.mean() >= 0.999, inside.mean()
