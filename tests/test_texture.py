import os

import numpy as np
import pytest
import colour

from aliasing.errors import TextureError
from aliasing.texture import Texture, checker_value, checkerboard, read_image, read_texture, write_image


def test_checkerboard_texels_are_the_analytic_checker_at_texel_centres():
    t = checkerboard((64, 32), (8, 4), ((0.1, 0.2, 0.3), (0.9, 0.8, 0.7)))
    assert (t.width, t.height) == (64, 32)
    u = (np.arange(64) + 0.5) / 64
    v = (np.arange(32) + 0.5) / 32
    want = checker_value(u[None, :], v[:, None], (8, 4), ((0.1, 0.2, 0.3), (0.9, 0.8, 0.7)))
    np.testing.assert_array_equal(t.linear, want.astype(np.float32))
    # check (0, 0) has colour 0, checks are W / n_u = 8 texels wide along u (columns)
    assert t.linear[0, 0, 0] == np.float32(0.1) and t.linear[0, 8, 0] == np.float32(0.9) and t.linear[8, 0, 0] == np.float32(0.9)
    # the analytic form is periodic with period 1
    np.testing.assert_array_equal(checker_value(u + 3, v[:5, None] - 2, (8, 4), ((0,), (1,))), checker_value(u, v[:5, None], (8, 4), ((0,), (1,))))


def test_srgb_textures_are_decoded_through_colour_science():
    data = np.linspace(0, 1, 12, dtype=np.float32).reshape(2, 2, 3)
    t = Texture(data, encoding="srgb")
    np.testing.assert_allclose(t.linear, colour.models.eotf_sRGB(data), rtol=1e-6)
    # IEC 61966-2-1: 0.5 encoded is 0.214 linear
    assert float(Texture(np.full((1, 1), 0.5), encoding="srgb").linear[0, 0, 0]) == pytest.approx(0.21404, abs=1e-5)
    np.testing.assert_array_equal(Texture(data).linear, data)


@pytest.mark.parametrize("ext, encoding, tol", [(".png", "srgb", 0.5 / 255), (".tif", "srgb", 0.5 / 65535), (".exr", "linear", 0.0)])
def test_image_round_trip_through_openimageio(tmp_path, ext, encoding, tol):
    rng = np.random.default_rng(1)
    lin = rng.random((5, 7, 3))
    p = write_image(tmp_path / f"img{ext}", lin)
    arr, enc = read_image(p)
    assert enc == encoding and arr.shape == (5, 7, 3)
    if encoding == "linear":
        np.testing.assert_array_equal(arr, lin.astype(np.float32))
    else:  # stored encoded and rounded: the encoded values are within half a code value
        np.testing.assert_allclose(arr, colour.models.eotf_inverse_sRGB(lin), atol=tol + 1e-6)
        np.testing.assert_allclose(read_texture(p).linear, colour.models.eotf_sRGB(arr), rtol=1e-5)
    assert not list(tmp_path.glob(".img*"))  # no temporary file left behind
    umask = os.umask(0)
    os.umask(umask)
    assert p.stat().st_mode & 0o777 == 0o666 & ~umask  # ordinary permissions, not mkstemp's 0600


def test_bad_texture_files(tmp_path):
    with pytest.raises(TextureError, match="does not exist"):
        read_texture(tmp_path / "nope.png")
    (tmp_path / "empty.png").write_bytes(b"")
    with pytest.raises(TextureError, match="empty"):
        read_texture(tmp_path / "empty.png")
    (tmp_path / "text.png").write_text("this is not an image")
    with pytest.raises(TextureError, match="cannot read"):
        read_texture(tmp_path / "text.png")
    good = write_image(tmp_path / "good.png", np.random.default_rng(0).random((64, 64, 3)))
    (tmp_path / "cut.png").write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(TextureError, match="truncated|corrupt|cannot read"):
        read_texture(tmp_path / "cut.png")


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"data": np.zeros((0, 4, 3))}, "at least one texel"),
        ({"data": np.zeros((4, 4, 5))}, "C in 1..4"),
        ({"data": np.full((2, 2), np.nan)}, "NaN"),
        ({"data": np.zeros((2, 2)), "encoding": "srgbb"}, "did you mean 'srgb'"),
        ({"data": np.zeros((2, 2)), "wrap": "clamp_to_edge"}, "wrap must be one of"),
        ({"data": np.array([["a"]])}, "numeric"),
    ],
)
def test_bad_textures(kwargs, match):
    with pytest.raises(TextureError, match=match):
        Texture(**kwargs)


def test_integer_textures_are_scaled_to_unit_range():
    t = Texture(np.array([[0, 255]], dtype=np.uint8))
    np.testing.assert_array_equal(t.linear.ravel(), [0.0, 1.0])


@pytest.mark.parametrize("channels", [1, 2, 3, 4])
def test_frame_texels_show_channel_c_or_channel_0_and_are_kept(channels):
    """A frame's 3 channels of a C-channel texture: channel c where c < C, else channel 0 (grey
    repeats, alpha is dropped: `scatter_rows`' rule), the border colour likewise; an RGB
    texture's own array; built once."""
    data = np.arange(5 * 7 * channels, dtype=np.float32).reshape(5, 7, channels) / 300
    tex = Texture(data, wrap="border", border=tuple(0.1 * (c + 1) for c in range(channels)))
    texels, border = tex.frame_texels()
    pick = [c if c < channels else 0 for c in range(3)]
    np.testing.assert_array_equal(texels, tex.linear[:, :, pick])
    np.testing.assert_array_equal(border, np.asarray(tex.border)[pick])
    assert texels.dtype == np.float32 and texels.flags.c_contiguous
    assert (texels is tex.linear) == (channels == 3)
    assert tex.frame_texels()[0] is texels


@pytest.mark.parametrize("channels", [1, 3, 4])
def test_a_texture_keeps_its_own_texels(channels):
    """A texture is a value: writing into the float32 array it was made from afterwards changes
    neither its texels nor what it built from them (its frame texels, its pyramid), whatever its
    channel count (the frame texels of grey and RGBA are copies, an RGB texture's are its own)."""
    data = np.full((8, 8, channels), 0.25, dtype=np.float32)
    tex = Texture(data)
    through_buffer = Texture(memoryview(data))  # not an ndarray, the same memory
    texels, _ = tex.frame_texels()
    level1 = tex.mip().level(1).copy()
    data[...] = 0.75
    assert np.all(tex.linear == 0.25) and np.all(texels == 0.25) and np.all(tex.frame_texels()[0] == 0.25)
    assert np.all(through_buffer.linear == 0.25) and np.all(through_buffer.data == 0.25)
    np.testing.assert_array_equal(tex.mip().level(0), 0.25)
    np.testing.assert_array_equal(tex.mip().level(1), level1)
