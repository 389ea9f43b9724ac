"""What a peer family is: `PeerFamily` (a prefix, its modes, the optional component it needs and
how it draws a scene) and `PeerImage` (what a draw returns). `aliasing.methods` registers the
families; `aliasing.render.render` turns a `PeerImage` into a `Frame`.

A peer draws the scene's own meshes, camera and textures (no resampling of this project's
frames): it receives this project's rasterization (``fragments``) only for what the peer's API
takes per pixel (OpenImageIO's lookups take uv and the Jacobian) and never for coverage, which the
peer decides itself and `aliasing.alignment` checks against ours.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from aliasing.errors import FilterError

__all__ = ["PeerFamily", "PeerImage", "MethodInfo", "composite", "check_wrap", "black_border", "wrap_support", "check_peer_wrap",
           "integer_suffix"]


@dataclass(frozen=True, eq=False)
class PeerImage:
    """A peer's frame: ``image`` linear-light (H, W, 3) float64, row 0 at the top, the scene's
    background where ``coverage`` (bool (H, W): pixels the peer drew) is False; ``timings`` in
    seconds: "setup" (contexts, uploads, MIP builds) and "shade" (the frame itself)."""

    image: np.ndarray
    coverage: np.ndarray
    timings: dict = field(default_factory=dict)


@dataclass(frozen=True)
class MethodInfo:
    """What the toolkit knows about a method that is not one of our filters: the fields of
    `aliasing.filters.FilterDescriptor` the planner, the study and the report read."""

    name: str
    summary: str = ""
    citation: str = ""
    module: str = ""
    reads: frozenset = frozenset()
    storage: str = "1"
    #: storage against the texture as a number (the closed form: a peer's own arrays are not visible)
    storage_ratio: float = 1.0
    cost: float = 1.0
    texels: float | None = None
    diagnostics: tuple = ()
    maps: tuple = ()
    compile_group: str = ""
    compile_cost: float = 0.0
    shade: Callable | None = None
    family: str = ""
    #: the filter of ours whose rule the peer implements (for agreement tables), "" if none
    closest: str = ""

    @property
    def footprint(self) -> bool:
        return "footprint" in self.reads

    def storage_bytes(self, texture, options) -> int:
        return int(round(texture.nbytes * self.storage_ratio))


@dataclass(frozen=True)
class PeerFamily:
    """A family of peer methods named ``PREFIX:MODE``.

    ``parse(mode_text) -> mode`` refuses an unknown spelling with a `FilterError` listing the valid
    ones; ``draw(scene, mode, fragments, options) -> PeerImage``; ``describe(mode) -> MethodInfo``;
    ``modes``: the canonical names listed by `aliasing.methods.method_names`; ``grammar``: one
    line saying how modes are spelled; ``component``: the `aliasing.components` feature whose
    modules ``draw`` imports; ``options``: the `FilterOptions` fields the family honours (a
    study or scene setting any other away from its default is refused, not silently ignored);
    ``versions() -> dict``: what identifies the renderer behind the family beyond its Python
    modules' versions (a GL driver's renderer and version strings), part of its cells'
    fingerprint (`aliasing.fingerprint`); None when the modules' versions say it all;
    ``wraps(texture) -> {wrap mode: the renderer's spelling}``: the wrap modes it reproduces for
    that texture (`check_wrap` refuses the others; a study checks every texture against it before
    any work, `check_peer_wrap`); None: not declared, nothing checked ahead of the draw.
    """

    prefix: str
    summary: str
    component: str
    modes: tuple
    grammar: str
    parse: Callable
    draw: Callable
    describe: Callable
    options: tuple = ()
    versions: Callable | None = None
    wraps: Callable | None = None


def composite(rgb: np.ndarray, coverage: np.ndarray, background) -> np.ndarray:
    """(H, W, 3) float64: ``rgb`` where covered, ``background`` elsewhere."""
    out = np.empty(coverage.shape + (3,))
    out[...] = np.asarray(background, dtype=np.float64)
    out[coverage] = rgb[coverage]
    return out


def check_wrap(texture, supported: dict, method: str, name: str = "") -> str:
    """The peer's spelling of ``texture.wrap``, or a FilterError naming what the peer lacks (and
    the texture, when its ``name`` is given). Reads ``texture.wrap`` only."""
    if texture.wrap not in supported:
        which = f"the texture {name!r}'s" if name else "the texture"
        raise FilterError(f"{method} cannot reproduce {which} wrap mode {texture.wrap!r} (it supports "
                          f"{', '.join(supported) or 'none for this texture'}); give the texture one of those, or use this project's filters")
    return supported[texture.wrap]


def black_border(texture) -> bool:
    """Whether ``texture``'s border colour is black in its colour channels (the one border some
    renderers have)."""
    return not np.any(np.asarray(texture.border_linear, dtype=np.float64)[:3])


#: What the built-in families reproduce, for those whose `PeerFamily` does not declare ``wraps``:
#: the spellings their ``draw`` hands to `check_wrap` (tests/test_peer_preflight.py checks that each
#: family's draw refuses exactly the modes missing here). GL: REPEAT or CLAMP_TO_EDGE (no border
#: colour or mirror is set up); Mitsuba's bitmap: repeat, clamp, mirror.
_BUILTIN_WRAPS = {
    "gl": lambda texture: {"repeat": True, "clamp": False},
    "mitsuba": lambda texture: {"repeat": "repeat", "clamp": "clamp", "mirror": "mirror"},
}


def wrap_support(family: PeerFamily, texture) -> dict | None:
    """{wrap mode: spelling} the peer ``family`` reproduces for ``texture`` (its ``wraps``, else the
    built-in table), None where it declares nothing. Reads ``texture.wrap`` and ``border_linear``."""
    wraps = family.wraps or _BUILTIN_WRAPS.get(family.prefix)
    return None if wraps is None else dict(wraps(texture))


def check_peer_wrap(family: PeerFamily, texture, method: str, name: str = "") -> None:
    """`check_wrap` of ``texture`` against what ``family`` reproduces (`wrap_support`), ahead of
    any draw: a study's texture a peer cannot wrap is refused before the first cell, by name."""
    supported = wrap_support(family, texture)
    if supported is not None:
        check_wrap(texture, supported, method, name)


def integer_suffix(text: str, prefix: str, lo: int, hi: int, method: str, valid: str) -> int | None:
    """N of ``prefix`` + N (an integer in [lo, hi], ASCII digits) in ``text``; None if ``text``
    does not start with prefix. ASCII only: ``str.isdigit`` accepts superscripts ("aniso²"),
    which ``int`` refuses; a tail of thousands of digits would pass ``int``'s own digit limit."""
    if not text.startswith(prefix):
        return None
    tail = text[len(prefix):]
    if not (tail.isascii() and tail.isdigit()) or len(tail) > len(str(hi)) + 3 or not lo <= int(tail) <= hi:
        raise FilterError(f"{method}: {prefix}N needs a whole number N in [{lo}, {hi}] (ASCII digits), got {tail!r}; valid: {valid}")
    return int(tail)
