"""`FrameBuffers`: frames made into reused memory equal frames made into new memory, and the
memory really is reused (the next frame overwrites the last)."""

import tomllib
from pathlib import Path

import numpy as np
import pytest

from aliasing.raster import FrameBuffers, rasterize
from aliasing.render import render
from aliasing.scene import parse_scene


ROOT = Path(__file__).resolve().parents[1]


def _scene(filter_name, obliquity=60.0, res=48):
    data = tomllib.loads((ROOT / "studies" / "oblique_plane.toml").read_text())
    data["camera"]["resolution"] = [res, res]
    data["textures"]["checker"]["size"] = 64
    data["objects"][0].update(obliquity=obliquity, rotation=20.0)
    data["render"] = {"filter": filter_name, "background": [0.2, 0.3, 0.4]}
    return parse_scene(data, base=ROOT / "studies")


@pytest.mark.parametrize("name", ["point", "trilinear", "aniso"])
def test_reused_buffers_give_the_same_frame(name):
    scene = _scene(name)
    fresh = render(scene)
    buffers = FrameBuffers()
    render(_scene(name, obliquity=10.0), buffers=buffers)  # another frame first: every pixel must be rewritten
    reused = render(scene, buffers=buffers)
    assert np.array_equal(fresh.image, reused.image)
    for field in ("mask", "uv", "duv", "triangle_id", "object_id"):
        a, b = getattr(fresh.fragments, field), getattr(reused.fragments, field)
        assert (a is None) == (b is None)
        if a is not None:
            assert np.array_equal(a, b), field


def test_buffers_are_reused_and_resized():
    scene = _scene("bilinear")
    buffers = FrameBuffers()
    a = rasterize([o.mesh for o in scene.objects], scene.camera, buffers=buffers)
    b = rasterize([o.mesh for o in scene.objects], scene.camera, buffers=buffers)
    assert a.uv is b.uv and a.mask is b.mask  # the same memory, as documented
    big = _scene("bilinear", res=64)
    c = rasterize([o.mesh for o in big.objects], big.camera, buffers=buffers)
    assert c.uv.shape == (64, 64, 2) and c.uv is not a.uv
    assert buffers.nbytes() >= c.uv.nbytes


def test_buffers_of_the_wrong_type_are_named():
    scene = _scene("bilinear")
    with pytest.raises(TypeError, match="buffers must be an aliasing.raster.FrameBuffers"):
        render(scene, buffers={})
