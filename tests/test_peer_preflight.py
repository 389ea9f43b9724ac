"""Peers checked before any work, and the oiio: MIP cache (issue 36): a study whose texture a peer
cannot wrap is refused before the first cell, naming the texture and the peer; the wrap table the
check reads agrees with what each family's draw refuses; the oiio: cache is per user, keyed by
the texels and maketx's settings, and verified: a corrupt or planted file is rebuilt, with a note."""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np
import pytest

from aliasing import methods
from aliasing.errors import FilterError
from aliasing.filters import FilterOptions
from aliasing.peers.base import check_peer_wrap, wrap_support
from aliasing.render import render
from aliasing.study.runner import run_study
from aliasing.study.spec import parse_study
from aliasing.texture import Texture
from peer_scenes import asymmetric_scene, asymmetric_texture

FAMILIES = {"gl": ("moderngl", "linear"), "mitsuba": ("mitsuba", "spp4"), "oiio": ("OpenImageIO", "nomip")}


def _texture(wrap, border=(0.0, 0.0, 0.0)):
    t = asymmetric_texture(16, 8)
    return Texture(t.data, wrap=wrap, border=border)


@pytest.mark.parametrize("prefix", sorted(FAMILIES))
@pytest.mark.parametrize("wrap, border", [("repeat", 0.0), ("clamp", 0.0), ("mirror", 0.0), ("border", 0.0), ("border", 0.5)])
def test_the_preflight_table_agrees_with_each_family_draw(prefix, wrap, border):
    """The oracle: the family's own draw, on a small scene with that texture, refuses exactly the
    wrap modes `wrap_support` leaves out (a table that drifted from a draw would let a study start
    and fail at its first cell again, or refuse what the peer can do)."""
    module, mode = FAMILIES[prefix]
    pytest.importorskip(module)
    family = methods.parse_method(f"{prefix}:{mode}").family
    tex = _texture(wrap, (border,) * 3)
    scene = asymmetric_scene(24, 16, texture=tex)
    frags = render(scene, filter_name="bilinear", diagnostics=True).fragments
    try:
        family.draw(scene, mode, frags, FilterOptions())
        drew = True
    except FilterError as e:
        assert "cannot reproduce" in str(e)
        drew = False
    assert (wrap in wrap_support(family, tex)) == drew, (prefix, wrap, border)
    if not drew:
        with pytest.raises(FilterError, match=rf"{prefix}:{mode} cannot reproduce the texture 'mine''s wrap mode '{wrap}'"):
            check_peer_wrap(family, tex, f"{prefix}:{mode}", "mine")


def test_a_study_whose_texture_a_peer_cannot_wrap_fails_before_any_work(tmp_path):
    """Was: the study started, and failed only when that scenario ran, naming neither texture nor filter."""
    data = {"axes": {"distance": [4.0], "obliquity": [60.0], "resolution": [8], "texture_size": [16], "checks": [4],
                     "texture": ["checker", "bricks"]},
            "textures": {"bricks": {"kind": "skimage", "image": "brick", "wrap": "mirror"}},
            "filters": ["bilinear", "gl:linear"], "metrics": {"compute": ["rmse"], "repeats": 1}}
    study = parse_study(data, name="wraps")
    with pytest.raises(FilterError) as e:
        run_study(study, tmp_path / "out", workers=1, progress=False)
    msg = str(e.value)
    assert "\n" not in msg and "gl:linear cannot reproduce the texture 'bricks''s wrap mode 'mirror'" in msg, msg
    assert not (tmp_path / "out").exists()  # nothing started
    # a black border is one oiio: reproduces; another colour is refused, by name, up front too
    data["textures"]["bricks"] = {"kind": "skimage", "image": "brick", "wrap": "border", "border": [0.2]}  # (brick is grey)
    data["filters"] = ["oiio:nomip"]
    with pytest.raises(FilterError, match="oiio:nomip cannot reproduce the texture 'bricks''s wrap mode 'border'"):
        run_study(parse_study(data, name="wraps"), tmp_path / "out2", workers=1, progress=False)
    assert not (tmp_path / "out2").exists()


# -- the oiio: MIP cache ------------------------------------------------------------------------------

@pytest.fixture
def oiio_cache(tmp_path, monkeypatch):
    pytest.importorskip("OpenImageIO")
    from aliasing.peers import oiio as peer

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setattr(peer, "_VERIFIED", {})
    return peer


def _frame(scene, frags):
    return render(scene, filter_name="oiio:trilinear", fragments=frags).image


def test_the_oiio_cache_is_per_user_private_and_keyed_by_texels_and_settings(oiio_cache, tmp_path, monkeypatch):
    peer = oiio_cache
    tex = _texture("repeat")
    path = peer.texture_file(tex)
    folder = tmp_path / "cache" / "aliasing" / "oiio"
    assert os.path.dirname(path) == str(folder)
    st = folder.stat()
    assert st.st_uid == os.getuid() and st.st_mode & 0o077 == 0
    assert peer.texture_file(Texture(tex.data, wrap="clamp")) == path  # the same texels: the same file
    other = Texture(np.asarray(tex.data) * 0.5)
    assert peer.texture_file(other) != path
    monkeypatch.setattr(peer, "MAKETX_SETTINGS", (("maketx:filtername", "gaussian"),))
    assert peer.texture_file(tex) != path  # another maketx setting: another file
    os.chmod(folder, 0o777)  # a folder others may write in is refused, by name
    try:
        with pytest.raises(FilterError, match="writable by others"):
            peer.texture_file(tex)
    finally:
        os.chmod(folder, 0o700)


@pytest.mark.parametrize("damage", ["truncate", "garbage", "plant"])
def test_a_corrupt_or_planted_cache_file_is_rebuilt_with_a_note(oiio_cache, damage):
    peer = oiio_cache
    scene = asymmetric_scene(48, 32)
    frags = render(scene, filter_name="bilinear", diagnostics=True).fragments
    right = _frame(scene, frags)
    tex = scene.textures["t"]
    path = peer.texture_file(tex)
    if damage == "truncate":
        with open(path, "r+b") as f:
            f.truncate(os.path.getsize(path) // 2)
    elif damage == "garbage":
        with open(path, "wb") as f:
            f.write(b"not a texture")
    else:  # another texture's file under this one's name, with a digest that matches it (a planted pair)
        planted = peer.texture_file(Texture(np.asarray(tex.data)[::-1].copy()))
        os.replace(planted, path)
        os.replace(planted[:-3] + ".sha256", path[:-3] + ".sha256")
    peer._VERIFIED.clear()  # (as a new process: nothing verified yet)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        again = _frame(scene, frags)
    notes = [str(w.message) for w in caught if "cached MIP file" in str(w.message)]
    assert len(notes) == 1 and path in notes[0] and "rebuilt" in notes[0], [str(w.message) for w in caught]
    np.testing.assert_array_equal(again, right)
    assert peer._why_not(Path(path), np.ascontiguousarray(tex.linear, dtype=np.float32)) == ""
