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

__all__ = ["WRAP_MODES", "wrap_code", "wrap_index", "wrap_index_select", "texel_coordinate", "REPEAT", "MIRROR", "CLAMP", "BORDER"]

REPEAT, MIRROR, CLAMP, BORDER = 0, 1, 2, 3
WRAP_MODES = {"repeat": REPEAT, "mirror": MIRROR, "clamp": CLAMP, "border": BORDER}


def wrap_code(mode: str) -> int:
    """The integer code a kernel uses for a wrap mode name (validated by `Texture`)."""
    return WRAP_MODES[mode]


@njit(cache=True, inline="always")
def _repeat_pow2(i, n):
    return i & (n - 1)  # two's-complement AND is the floor modulo


@njit(cache=True, inline="always")
def _mirror_pow2(i, n):
    k = i & (2 * n - 1)
    return k if k < n else 2 * n - 1 - k


@njit(cache=True, inline="always")
def _clamp(i, n):
    return min(max(i, 0), n - 1)


@njit(cache=True, inline="always")
def wrap_index_select(i, n, mode):
    """`wrap_index` without a branch on i or on the mode, for repeat and mirror of a power of two
    n and clamp of any n (the caller checks: `aliasing.filters._common.fast_wrap`): the three
    branch-free forms computed and one selected (for n not a power of two only clamp's is
    meaningful, and only it is selected). Repeat: two's-complement AND is the floor modulo;
    mirror: the same on period 2n, reflected; clamp: min and max. A loop of these over texels is
    vector code whatever the mode, in one compiled copy: one copy per mode, the mode a constant
    in each, had tripled the first compile of the loops using it."""
    r = _repeat_pow2(i, n)
    m = _mirror_pow2(i, n)
    c = _clamp(i, n)
    return r if mode == REPEAT else (m if mode == MIRROR else c)


@njit(cache=True, inline="always")
def wrap_index(i, n, mode):
    """Texel index i (any integer) wrapped into [0, n), or -1 for the border colour.

    repeat: i mod n (floor modulo); mirror: period 2n, reflected (GL mirror(a) = a if a >= 0 else
    -(1 + a), then (n - 1) - mirror((i mod 2n) - n)); clamp: min(max(i, 0), n - 1); border: i when
    0 <= i < n, else -1.
    """
    # The forms without a branch on i come first: they hold in range too, and a branch on whether
    # i is in range, taken one way or the other across a frame, made a 1024^2 trilinear frame's
    # lookups 1.20x slower (bilinear 1.21x, point 1.12x; the example frame, paired, same values).
    pow2 = n & (n - 1) == 0
    if mode == REPEAT and pow2:
        return _repeat_pow2(i, n)
    if mode == MIRROR and pow2:
        return _mirror_pow2(i, n)
    if mode == CLAMP:
        return _clamp(i, n)
    if 0 <= i < n:
        return i  # in range: every mode leaves it alone (no division)
    if mode == REPEAT:
        return i % n  # numba follows Python: the floor modulo, non-negative for n > 0
    if mode == MIRROR:
        k = i % (2 * n)
        return k if k < n else 2 * n - 1 - k
    return -1  # border


@njit(cache=True, inline="always")
def texel_coordinate(u, n):
    """Continuous texel coordinate x = u n - 0.5 whose integer values are texel centres.

    Texel i has its centre at u = (i + 0.5) / n (docs/texture-mapping.md); bilinear interpolation takes
    i = floor(x) and the fraction a = x - i.
    """
    return u * n - 0.5
