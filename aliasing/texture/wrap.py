"""Wrap modes: one definition of how an integer texel index outside [0, n) is brought back.

Floor-modulo, not truncation: index -1 of a repeating texture is n - 1 (GL REPEAT), of a mirrored
one 0 (GL MIRRORED_REPEAT), of a clamped one 0 (CLAMP_TO_EDGE); with ``border`` it is -1, meaning
"the border colour" (CLAMP_TO_BORDER).

References
----------
.. [1] OpenGL 4.6 core specification, section 8.14.2 "Coordinate Wrapping and Texel Selection",
   table 8.20.
"""

from __future__ import annotations

from numba import njit

__all__ = ["WRAP_MODES", "wrap_code", "wrap_index", "texel_coordinate", "REPEAT", "MIRROR", "CLAMP", "BORDER"]

REPEAT, MIRROR, CLAMP, BORDER = 0, 1, 2, 3
WRAP_MODES = {"repeat": REPEAT, "mirror": MIRROR, "clamp": CLAMP, "border": BORDER}


def wrap_code(mode: str) -> int:
    """The integer code a kernel uses for a wrap mode name (validated by `Texture`)."""
    return WRAP_MODES[mode]


@njit(cache=True, inline="always")
def wrap_index(i, n, mode):
    """Texel index i (any integer) wrapped into [0, n), or -1 for the border colour.

    repeat: i mod n (floor modulo); mirror: period 2n, reflected (GL mirror(a) = a if a >= 0 else
    -(1 + a), then (n - 1) - mirror((i mod 2n) - n)); clamp: min(max(i, 0), n - 1); border: i when
    0 <= i < n, else -1.
    """
    if 0 <= i < n:
        return i  # in range: every mode leaves it alone (the common case, no division)
    if mode == REPEAT:
        if n & (n - 1) == 0:
            return i & (n - 1)  # power of two: two's-complement AND is the floor modulo
        return i % n  # numba follows Python: the floor modulo, non-negative for n > 0
    if mode == MIRROR:
        k = i % (2 * n)
        return k if k < n else 2 * n - 1 - k
    if mode == CLAMP:
        return 0 if i < 0 else (n - 1 if i >= n else i)
    return i if 0 <= i < n else -1


@njit(cache=True, inline="always")
def texel_coordinate(u, n):
    """Continuous texel coordinate x = u n - 0.5 whose integer values are texel centres.

    Texel i has its centre at u = (i + 0.5) / n (``DESIGN.md``); bilinear interpolation takes
    i = floor(x) and the fraction a = x - i.
    """
    return u * n - 0.5
