"""MIP and RIP pyramids: sizes, means, linear-light averaging, storage, laziness."""

import numpy as np
import pytest

from aliasing.texture import Texture, checkerboard
from aliasing.texture.colour_space import encode
from aliasing.texture.pyramid import MIP_STORAGE_LIMIT, RIP_STORAGE_LIMIT, MipPyramid, RipPyramid, mip_level_count


@pytest.mark.parametrize("w, h", [(256, 256), (256, 64), (37, 53), (1, 9), (100, 3), (1, 1)])
def test_mip_level_count_sizes_and_mean(w, h):
    rng = np.random.default_rng(w * 1000 + h)
    tex = Texture(rng.random((h, w, 3)))
    pyr = MipPyramid(tex)
    assert pyr.n_levels == int(np.floor(np.log2(max(w, h)))) + 1 == mip_level_count(w, h)
    mean = tex.linear.astype(np.float64).mean(axis=(0, 1))
    for k in range(pyr.n_levels):
        lv = pyr.level(k)
        assert lv.shape == (max(1, h >> k), max(1, w >> k), 3)
        # exact area averaging keeps the mean; float32 storage bounds the drift to ~1e-7 per level
        np.testing.assert_allclose(lv.astype(np.float64).mean(axis=(0, 1)), mean, atol=1e-6)
    assert pyr.level(pyr.n_levels - 1).shape[:2] == (1, 1)


def test_rip_levels_reduce_each_axis_on_its_own():
    rng = np.random.default_rng(2)
    tex = Texture(rng.random((32, 64, 2)))
    rip = RipPyramid(tex)
    assert (rip.n_levels_u, rip.n_levels_v) == (7, 6)
    mean = tex.linear.astype(np.float64).mean(axis=(0, 1))
    for i in range(7):
        for j in range(6):
            lv = rip.level(i, j)
            assert lv.shape == (max(1, 32 >> j), max(1, 64 >> i), 2)
            np.testing.assert_allclose(lv.mean(axis=(0, 1)), mean, atol=1e-6)
    # the diagonal of the RIP map is the MIP map
    mip = MipPyramid(tex)
    for k in range(6):
        np.testing.assert_allclose(rip.level(k, k), mip.level(k), atol=1e-6)


def test_checker_coarse_level_is_half_linear_light_not_half_encoded():
    tex = checkerboard(64, 8, encoding="srgb")
    coarse = MipPyramid(tex).level(6)
    assert coarse.shape == (1, 1, 3)
    np.testing.assert_allclose(coarse, 0.5, atol=1e-7)
    # displayed: 0.5 linear is 188 in 8-bit sRGB (IEC 61966-2-1), not 128
    assert round(float(encode(np.array([0.5]), "srgb")[0]) * 255) == 188
    wrong = MipPyramid(tex, linear_light=False).level(6)
    # averaging encoded values gives 0.5 encoded = 0.214 linear (128 when displayed)
    np.testing.assert_allclose(wrong, 0.21404114, atol=1e-6)


@pytest.mark.parametrize("size", [8, 256, 1024])
def test_storage_measured_from_arrays_matches_finite_sums_and_closed_forms(size):
    tex = Texture(np.zeros((size, size, 3), np.float32))
    mip, rip = MipPyramid(tex), RipPyramid(tex)
    assert mip.storage_ratio() == pytest.approx(mip.finite_storage_ratio(), rel=1e-12)
    assert rip.storage_ratio() == pytest.approx(rip.finite_storage_ratio(), rel=1e-12)
    # finite sums fall short of the limits by the missing tail: 4/3 - sum_{k<L} 4^-k = (1/3) 4^(1-L)
    n = mip.n_levels
    assert MIP_STORAGE_LIMIT - mip.finite_storage_ratio() == pytest.approx(4 ** (1 - n) / 3, rel=1e-9)
    s = 2 - 2.0 ** (1 - n)  # 1 + 1/2 + ... + 2^(1-n)
    assert rip.finite_storage_ratio() == pytest.approx(s * s, rel=1e-12) and rip.finite_storage_ratio() < RIP_STORAGE_LIMIT


def test_levels_are_built_lazily():
    tex = checkerboard(256, 8)
    pyr = MipPyramid(tex)
    assert pyr.built_keys() == [0]
    pyr.level(3)
    assert pyr.built_keys() == [0, 1, 2, 3]
    assert pyr.nbytes(built_only=True) < pyr.nbytes()


@pytest.mark.parametrize("encoding", ["linear", "srgb"])
def test_packed_levels_are_the_levels_and_one_copy_serves_every_coarsest_level(encoding):
    """``MipPyramid.packed(k)`` holds levels 0..k as the kernels read them (level i at
    ``buf[off[i]:]``, h w C values row-major) for either ``linear_light``; one packing is kept,
    of the levels asked for so far, and a smaller k gets views of it: a study's frames asking for
    different coarsest levels keep one copy of the chain, and levels no frame asked for are not
    built."""
    rng = np.random.default_rng(5)
    tex = Texture(rng.random((24, 40, 3)), encoding=encoding)
    for linear_light in (True, False):
        pyr = tex.mip(linear_light)
        two = pyr.packed(2)
        assert pyr.nbytes(built_only=True) == sum(pyr.level(i).nbytes for i in range(3)) or not linear_light
        assert np.shares_memory(pyr.packed(1)[0], two[0]) and np.shares_memory(pyr.packed(0)[0], two[0])
        full = pyr.packed(pyr.n_levels - 1)
        assert not np.shares_memory(full[0], two[0])  # asked for more levels: packed again
        for k in range(pyr.n_levels):
            buf, off, widths, heights = pyr.packed(k)
            assert len(off) == len(widths) == len(heights) == k + 1 and np.shares_memory(buf, full[0])
            assert buf.size == off[k] + widths[k] * heights[k] * 3
            for i in range(k + 1):
                lv = buf[off[i]: off[i] + heights[i] * widths[i] * 3].reshape(heights[i], widths[i], 3)
                np.testing.assert_array_equal(lv, pyr.level(i))
        assert pyr.packed(99)[0].size == full[0].size and pyr.packed(-5)[0].size == 24 * 40 * 3  # clamped to the levels there are


def test_levels_handed_out_are_read_only():
    """A caller writing into a level it was given would change every later frame of the texture."""
    from aliasing.texture import checkerboard

    tex = checkerboard(64, 8)
    for lv in (tex.mip().level(1), tex.rip().level(1, 0)):
        with pytest.raises(ValueError, match="read-only"):
            lv[0, 0, 0] = 5.0
    assert tex.mip().level(1).max() <= 1.0
