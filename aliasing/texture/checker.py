"""Checkerboards: a texture of given size and check count, and the analytic c(u, v) it samples.

A checkerboard has a known, exact continuous
form, which is what the ground-truth reference integrates.
"""

from __future__ import annotations

import numpy as np

from aliasing.errors import TextureError
from aliasing.limits import MAX_CHECKS, MAX_COLOUR
from aliasing.texture.texture import Texture

__all__ = ["checkerboard", "checker_value", "CheckerSpec"]


def _pair(name: str, value) -> tuple:
    v = np.atleast_1d(np.asarray(value))
    if v.size == 1:
        v = np.repeat(v, 2)
    if v.shape != (2,) or v.dtype.kind not in "ui" or np.any(v < 1):
        raise TextureError(f"checker {name} must be a positive whole number or a pair [along u, along v], got {value!r}")
    return int(v[0]), int(v[1])


class CheckerSpec:
    """Parameters of a checkerboard: checks along u and v and the two colours (linear light)."""

    def __init__(self, checks=8, colors=((0.0, 0.0, 0.0), (1.0, 1.0, 1.0))):
        self.checks = _pair("checks", checks)
        c = np.asarray(colors, dtype=np.float64)
        if c.ndim == 1:
            c = c[:, None]
        if max(self.checks) > MAX_CHECKS:
            raise TextureError(f"checker checks must be at most {MAX_CHECKS} per axis (the reference holds one cell per check), "
                               f"got {checks!r}")
        if c.shape[0] != 2 or not 1 <= c.shape[1] <= 4 or not np.all(np.isfinite(c)) or np.max(np.abs(c)) > MAX_COLOUR:
            raise TextureError(f"checker colors must be two colours of 1 to 4 finite channels within +-{MAX_COLOUR:g}, got {colors!r}")
        self.colors = c

    def __call__(self, u, v) -> np.ndarray:
        return checker_value(u, v, self.checks, self.colors)


def checker_value(u, v, checks, colors) -> np.ndarray:
    """Analytic checkerboard c(u, v) = colors[(floor(u n_u) + floor(v n_v)) mod 2], period 1.

    The check containing (0, 0) has ``colors[0]``; u runs along columns, v along rows.
    Returns an array of shape ``np.shape(u) + (C,)``.
    """
    nu, nv = checks
    parity = (np.floor(np.asarray(u) * nu) + np.floor(np.asarray(v) * nv)).astype(np.int64) % 2
    return np.asarray(colors)[parity]


def checkerboard(size=256, checks=8, colors=((0.0, 0.0, 0.0), (1.0, 1.0, 1.0)), *, encoding="linear", wrap="repeat") -> Texture:
    """A checkerboard texture of ``size`` = W or (W, H) texels with ``checks`` per axis.

    Texel (i, j) takes the analytic value at its centre, c((i + 0.5)/W, (j + 0.5)/H), so texture and
    `checker_value` agree exactly wherever W is a multiple of the check count (each check is then
    W / n_u texels wide); otherwise the texture is the checkerboard point-sampled at texel centres.
    ``colors`` are given in the texture's ``encoding``; for black and white both encodings agree.
    """
    w, h = _pair("size", size)
    spec = CheckerSpec(checks, colors)
    u = (np.arange(w) + 0.5) / w
    v = (np.arange(h) + 0.5) / h
    data = checker_value(u[None, :], v[:, None], spec.checks, spec.colors)
    return Texture(data, encoding=encoding, wrap=wrap, analytic=spec)
