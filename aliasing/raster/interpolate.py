"""The perspective-correct barycentric formula (docs/texture-mapping.md) and the exact UV Jacobian.

Both are scalar functions compiled with numba so that the rasterizer kernel calls the very code
that the tests check against analytic oracles; neither is re-derived anywhere else.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["perspective_barycentrics", "projective_derivative", "uv_jacobian_at"]


@njit(cache=True, inline="always")
def perspective_barycentrics(a0s, a1s, z0, z1, z2):
    """World-space barycentrics (alpha0, alpha1) from screen-space ones (alpha'0, alpha'1).

    Notes
    -----
    With d = z0 z1 + z1 (z2 - z0) alpha'0 + z0 (z2 - z1) alpha'1 (the determinant of the
    2 x 2 system that inverts the forward map),

        alpha0 = z1 z2 alpha'0 / d,    alpha1 = z0 z2 alpha'1 / d,    alpha2 = 1 - alpha0 - alpha1,

    where z0, z1, z2 are the camera-space depths of the triangle's vertices. Equivalently
    alpha_i = (alpha'_i / z_i) / sum_j (alpha'_j / z_j).

    References
    ----------
    .. [1] P. Heckbert and H. Moreton, "Interpolation for Polygon Texture Mapping and Shading", in State of
       the Art in Computer Graphics, Springer, 1991 (rational-linear interpolation of attributes).
    """
    d = z0 * z1 + z1 * (z2 - z0) * a0s + z0 * (z2 - z1) * a1s
    inv = 1.0 / d  # one division per pixel, not two (the rasterizer's hot path)
    return z1 * z2 * a0s * inv, z0 * z2 * a1s * inv


@njit(cache=True, inline="always")
def projective_derivative(value, dnum, dden, inv_den):
    """Derivative of a quotient q = N / D given q, dN, dD and 1 / D: dq = (dN - q dD) / D.

    Under perspective, attribute / z and 1 / z are affine in screen space (N = sum alpha'_i a_i / z_i,
    D = sum alpha'_i / z_i), so this is the exact derivative of a perspective-correct attribute with
    respect to a pixel coordinate, not a finite difference. It takes 1 / D, shared by the four
    derivatives of (u, v): divisions dominated the rasterizer's time per pixel.
    """
    return (dnum - value * dden) * inv_den


@njit(cache=True, inline="always")
def uv_jacobian_at(terms, uv, p):
    """The exact d(u, v)/d(x, y) of flat pixel p, (du/dx, du/dy, dv/dx, dv/dy), from the frame's
    Jacobian terms (`aliasing.raster.JacobianTerms.args`: per pixel its rasterized triangle and
    camera depth z, per triangle the constant derivatives) and the pixel's uv (``uv`` the flat
    (P, 2) view).

    Under perspective the four are `projective_derivative` of u and v with dN and dD constant over
    the triangle and 1 / D = z, the perspective-correct depth; where uv is affine in screen space
    (affine interpolation, constant depth) they are the triangle's constants. The rasterizer used
    to write these four numbers per pixel (32 of its 57 bytes); they are the same operations on
    the same values, so the same bits, computed where they are read.
    """
    tri, z, coef, dd, persp = terms
    t = np.uint64(tri[p])
    if persp[t]:
        zz = z[p]
        uu = uv[p, 0]
        vv = uv[p, 1]
        return (projective_derivative(uu, coef[t, 0], dd[t, 0], zz), projective_derivative(uu, coef[t, 1], dd[t, 1], zz),
                projective_derivative(vv, coef[t, 2], dd[t, 0], zz), projective_derivative(vv, coef[t, 3], dd[t, 1], zz))
    return coef[t, 0], coef[t, 1], coef[t, 2], coef[t, 3]
