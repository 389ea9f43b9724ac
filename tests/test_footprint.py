"""The footprint maths (aliasing.footprint) against independent oracles: numpy's SVD for the
singular values, the definition for the bounding box, the projective map against its formula."""

import numpy as np
from hypothesis import given, settings, strategies as st

from aliasing.footprint import apply_map, box_extents, global_triangles, sigma_max, singular_values, singular_values_of

finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)


@settings(max_examples=300, deadline=None)
@given(finite, finite, finite, finite)
def test_singular_values_match_numpy_svd(a, b, c, d):
    j = np.array([[a, b], [c, d]])
    s = np.linalg.svd(j, compute_uv=False)
    smax, smin = singular_values(a, b, c, d)
    scale = max(np.abs(j).max(), 1e-300)
    # both are backward stable: agreement to a few ulps of the matrix's scale
    assert abs(smax - s[0]) <= 1e-12 * scale
    assert abs(smin - s[1]) <= 1e-9 * scale
    assert sigma_max(a, b, c, d) == smax


def test_singular_values_near_equal_keep_their_digits():
    # a rotation scaled by 3 plus a tiny shear: both singular values 3 to 1e-12 (the eigenvalue
    # form lost ~1e-9 here)
    t = 0.3
    j = 3.0 * np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]]) + np.array([[1e-12, 0.0], [0.0, 0.0]])
    smax, smin = singular_values(*j.ravel())
    assert abs(smax - 3.0) < 1e-11 and abs(smin - 3.0) < 1e-11


def test_array_form_equals_scalar_form():
    rng = np.random.default_rng(5)
    jac = rng.normal(size=(50, 2, 2)) * 10 ** rng.uniform(-3, 3, size=(50, 1, 1))
    out = singular_values_of(jac)
    for k in range(50):
        assert tuple(out[k]) == singular_values(*jac[k].ravel())


def test_box_extents_bound_the_parallelogram():
    j = np.array([[2.0, -0.5], [0.25, 3.0]])
    corners = np.array([[x, y] for x in (-0.5, 0.5) for y in (-0.5, 0.5)]) @ j.T
    bu, bv = box_extents(*j.ravel())
    assert np.isclose(bu, np.ptp(corners[:, 0])) and np.isclose(bv, np.ptp(corners[:, 1]))


def test_apply_map_is_the_homogeneous_division():
    m = np.array([[1.0, 2.0, 3.0], [0.5, -1.0, 2.0], [0.1, 0.2, 1.0]])
    u, v, w = apply_map(m, 2.0, 3.0)
    hom = m @ [2.0, 3.0, 1.0]
    assert np.allclose([u, v, w], [hom[0] / hom[2], hom[1] / hom[2], hom[2]], rtol=0, atol=1e-15)


def test_global_triangles_offsets_each_object():
    mask = np.array([[True, True, False]])
    obj = np.array([[0, 1, -1]])
    tri = np.array([[1, 2, 0]])
    assert global_triangles(mask, obj, tri, [0, 10]).tolist() == [[1, 12, 0]]
