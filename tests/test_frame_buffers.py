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
    other = render(_scene(name, obliquity=10.0), buffers=buffers)  # another frame first: every pixel must be rewritten
    # its ids and Jacobian made too (on first use, into the same buffers): the next frame's must be its own
    assert other.fragments.object_id is not None and other.fragments.triangle_id is not None
    other_duv = other.fragments.duv
    reused = render(scene, buffers=buffers)
    assert np.array_equal(fresh.image, reused.image)
    for field in ("mask", "uv", "duv", "triangle_id", "object_id"):
        a, b = getattr(fresh.fragments, field), getattr(reused.fragments, field)
        assert (a is None) == (b is None)
        if a is not None:
            assert np.array_equal(a, b), field
    if other_duv is not None:
        assert reused.fragments.duv is other_duv, "the Jacobian was made into new memory, not the frame's buffers"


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


def test_the_memory_check_is_skipped_only_when_every_array_of_the_frame_is_held(monkeypatch):
    """Buffers that hold every array a frame writes allocate nothing, so its memory check is
    skipped; buffers kept from a leaner frame (no Jacobian, no z-buffer, no extras) still send a
    full frame of the same size through the check."""
    import aliasing.camera
    from aliasing.errors import CameraError

    scene = _scene("bilinear")
    meshes = [o.mesh for o in scene.objects]
    lean, full = FrameBuffers(), FrameBuffers()
    rasterize(meshes, scene.camera, jacobian=False, extras=False, depth_test=False, buffers=lean)
    rasterize(meshes, scene.camera, buffers=full)
    monkeypatch.setattr(aliasing.camera, "available_memory", lambda: 1)  # memory is now short
    with pytest.raises(CameraError, match="camera.resolution"):
        rasterize(meshes, scene.camera, buffers=lean)
    rasterize(meshes, scene.camera, buffers=full)  # nothing new to allocate: not refused
    rasterize(meshes, scene.camera, jacobian=False, extras=False, depth_test=False, buffers=lean)


def test_buffers_of_the_wrong_type_are_named():
    scene = _scene("bilinear")
    with pytest.raises(TypeError, match="buffers must be an aliasing.raster.FrameBuffers"):
        render(scene, buffers={})


@pytest.mark.parametrize("shape", [(0, 0), (1, 1), (3, 5), (17, 33), (40, 16)])
def test_fill_and_index_is_fill_uncovered_and_flatnonzero(shape):
    """The one-texture frame's pass: the background where the mask is False, the covered pixels'
    flat indices in row-major order, as `fill_uncovered` and numpy's flatnonzero give them, into
    kept memory or new; an image it cannot write by rows takes the two apart."""
    from aliasing.raster.fragments import fill_and_index, fill_uncovered

    rng = np.random.default_rng(23)
    for p in (0.0, 0.4, 1.0):
        mask = rng.random(shape) < p
        colour = np.array([0.1, 0.2, 0.3])
        want = rng.random(shape + (3,))
        got = want.copy()
        fill_uncovered(want, mask, colour)
        kept = np.full(max(1, mask.size) + 3, -7, dtype=np.int64)
        for out in (kept, None):
            np.testing.assert_array_equal(fill_and_index(got, mask, colour, out), np.flatnonzero(mask))
            np.testing.assert_array_equal(got, want)
        strided = np.repeat(want, 2, axis=2)[:, :, ::2]  # not C-contiguous
        np.testing.assert_array_equal(fill_and_index(strided, mask, colour), np.flatnonzero(mask))
        np.testing.assert_array_equal(strided, want)


def test_fill_and_index_takes_any_truthy_mask_and_refuses_a_mismatched_image_or_colour():
    """A mask of another dtype (255 for covered) lists each covered pixel once, as flatnonzero
    does (the parallel pass counts a band by adding bool values: it must not see 255); an image
    whose rows and columns are not the mask's is refused by name."""
    from aliasing.raster.fragments import fill_and_index, fill_uncovered

    mask = np.zeros((4, 6), np.uint8)
    mask[0, 0] = mask[3, 5] = 255
    image = np.ones((4, 6, 3))
    np.testing.assert_array_equal(fill_and_index(image, mask, [0.0, 0.0, 0.0], np.empty(24, np.int64)), [0, 23])
    assert image[0, 1, 0] == 0.0 and image[0, 0, 0] == 1.0
    with pytest.raises(ValueError, match=r"image \(6, 4, 3\) must be \(H, W, C\) with the mask's \(4, 6\)"):
        fill_and_index(np.ones((6, 4, 3)), mask.astype(bool), [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"image \(4, 6\) must be \(H, W, C\)"):
        fill_and_index(np.ones((4, 6)), mask.astype(bool), [0.0, 0.0, 0.0])
    for fill in (fill_and_index, fill_uncovered):  # the kernels read colour[0..C-1] unchecked
        with pytest.raises(ValueError, match=r"colour must hold 3 numbers, one per channel of the image, got shape \(2,\)"):
            fill(np.ones((4, 6, 3)), mask.astype(bool), [0.0, 0.0])


def test_fragments_of_an_overwritten_frame_refuse_to_make_ids_or_the_jacobian():
    """Once a later frame is rasterized into the same buffers, an earlier frame's per-pixel
    triangles are the later frame's: its ids and Jacobian are refused with a clear error
    instead of being made from tables that do not describe them (the kernels check no bounds)."""
    from aliasing.filters import FilterOptions
    from aliasing.render import shade

    buffers = FrameBuffers()
    first = _scene("trilinear")
    a = rasterize([o.mesh for o in first.objects], first.camera, buffers=buffers)
    kept = a.object_id.copy()  # made while current: fine
    second = _scene("trilinear", obliquity=10.0)
    rasterize([o.mesh for o in second.objects], second.camera, buffers=buffers)
    assert np.array_equal(a.object_id, kept)  # made before: kept (a cached value)
    for make in (lambda: a.triangle_id, lambda: a.duv, lambda: a.texel_jacobian(64, 64),
                 lambda: shade(a, [first.textures[o.texture] for o in first.objects], "trilinear", FilterOptions(), (0.0, 0.0, 0.0))):
        with pytest.raises(ValueError, match="FrameBuffers now hold a later frame"):
            make()


def test_texel_jacobian_is_zero_where_no_triangle_covers():
    scene = _scene("trilinear")
    f = rasterize([o.mesh for o in scene.objects], scene.camera)
    assert (~f.mask).any()
    np.testing.assert_array_equal(f.texel_jacobian(64, 64, where=~f.mask), 0.0)
    np.testing.assert_array_equal(f.texel_jacobian(64, 64), f.duv[f.mask] * np.array([[64.0], [64.0]]))
