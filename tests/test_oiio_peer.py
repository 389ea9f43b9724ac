"""OpenImageIO's TextureSystem as a second opinion on lookups with given derivatives.

``make_texture`` builds a box-filtered MIP-mapped tiled file; ``texture()`` takes (s, t) and the
derivatives ds/dx, dt/dx, ds/dy, dt/dy in [0, 1] texture units. On a smooth texture (random
values blurred by a Gaussian of 3 texels, so a level changes little across half a level) the
filters agree within the LOD freedom both libraries have: OIIO's value lies in this project's
envelope over LOD biases in [-1/2, 1/2] (see test_gl_peer for why +-1/2), plus 5e-4: maketx
builds its own levels (its box filter and rounding), measured here to move values by at most
2.6e-4 on this texture (2026-12-13, OpenImageIO 3.2).
"""

import numpy as np
import OpenImageIO as oiio
import pytest
import scipy.ndimage as ndi

from aliasing.filters import FilterOptions, get_filter
from aliasing.texture import Texture


@pytest.fixture(scope="module")
def smooth(tmp_path_factory):
    rng = np.random.default_rng(0)
    arr = ndi.gaussian_filter(rng.random((256, 256, 3)), (3, 3, 0), mode="wrap").astype(np.float32)
    path = str(tmp_path_factory.mktemp("oiio") / "smooth.tx")
    cfg = oiio.ImageSpec()
    cfg.attribute("maketx:filtername", "box")
    assert oiio.ImageBufAlgo.make_texture(oiio.MakeTxTexture, oiio.ImageBuf(arr), path, cfg), oiio.geterror()
    return Texture(arr), path


def _oiio(path, mode, uv, jac, size):
    ts = oiio.TextureSystem()
    opt = oiio.TextureOpt()
    opt.mipmode = mode
    opt.interpmode = oiio.InterpMode.Bilinear
    opt.swrap = opt.twrap = oiio.Wrap.Periodic
    out = []
    for (s, t), j in zip(uv, jac / size):
        out.append(ts.texture(path, opt, float(s), float(t), float(j[0, 0]), float(j[1, 0]), float(j[0, 1]), float(j[1, 1]), 3))
    return np.array(out)


def test_trilinear_agrees_with_openimageio_texturesystem(smooth):
    tex, path = smooth
    rng = np.random.default_rng(1)
    n = 300
    uv = rng.random((n, 2))
    scale = 2.0 ** rng.uniform(0.0, 6.0, n)
    jac = np.stack([np.eye(2) * s for s in scale])
    theirs = _oiio(path, oiio.MipMode.Trilinear, uv, jac, 256)
    env = np.stack([get_filter("trilinear")(tex, uv, jac, options=FilterOptions(lod_bias=b)) for b in (-0.5, -0.25, 0, 0.25, 0.5)])
    inside = np.all((theirs >= env.min(0) - 5e-4) & (theirs <= env.max(0) + 5e-4), axis=1)
    assert inside.mean() >= 0.99, inside.mean()


def test_anisotropic_lookups_agree_with_openimageio_on_average(smooth):
    """OIIO's Aniso mode and this project's aniso/ewa use different probe layouts and weights,
    so only the average is compared: on the smooth texture both stay close to the footprint mean."""
    tex, path = smooth
    rng = np.random.default_rng(2)
    n = 300
    uv = rng.random((n, 2))
    major = 2.0 ** rng.uniform(2.0, 5.0, n)
    ang = rng.uniform(0, np.pi, n)
    jac = np.stack([[[m * np.cos(a), -1.0 * np.sin(a)], [m * np.sin(a), 1.0 * np.cos(a)]] for m, a in zip(major, ang)])
    theirs = _oiio(path, oiio.MipMode.Aniso, uv, jac, 256)
    for name in ("aniso", "ewa"):
        ours = get_filter(name)(tex, uv, jac, options=FilterOptions(max_aniso=32))
        assert np.abs(ours - theirs).mean() < 0.01, name
