"""Rotations and generators against their definitions in MODEL.md."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from roadheader.model.rotations import Ry, Rz, Sy, Sz, apply, wrap_angle

angles = st.floats(-10, 10, allow_nan=False)


@given(angles)
def test_rotations_are_proper_and_about_their_axes(a):
    for R, axis in ((Ry(a), 1), (Rz(a), 2)):
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-15)
        assert np.isclose(np.linalg.det(R), 1.0)
        np.testing.assert_allclose(R[:, axis], np.eye(3)[axis], atol=1e-15)


def test_sign_conventions():
    """Ry(+90 deg) takes x to -z and z to x; Rz(+90 deg) takes x to y (MODEL.md matrices)."""
    q = np.pi / 2
    np.testing.assert_allclose(apply(Ry(q), [1, 0, 0]), [0, 0, -1], atol=1e-15)
    np.testing.assert_allclose(apply(Ry(q), [0, 0, 1]), [1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(apply(Rz(q), [1, 0, 0]), [0, 1, 0], atol=1e-15)


@given(angles)
def test_generators_are_derivatives(a):
    """d/da R(a) = R(a) S, by central differences with the h^2 error law."""
    for R, S in ((Ry, Sy), (Rz, Sz)):
        errs = [np.abs((R(a + h) - R(a - h)) / (2 * h) - R(a) @ S).max() for h in (1e-3, 5e-4)]
        assert errs[0] < 2e-7 and errs[1] < errs[0] / 3 + 1e-12


def test_generators_are_skew_and_square_to_minus_projection():
    for S, axis in ((Sy, 1), (Sz, 2)):
        np.testing.assert_array_equal(S, -S.T)
        P = np.eye(3)
        P[axis, axis] = 0
        np.testing.assert_array_equal(S @ S, -P)


def test_vectorized_shapes():
    a = np.linspace(-1, 1, 12).reshape(3, 4)
    assert Ry(a).shape == (3, 4, 3, 3) and Rz(a).shape == (3, 4, 3, 3)
    np.testing.assert_allclose(Rz(a)[1, 2], Rz(a[1, 2]))


@given(st.floats(-100, 100, allow_nan=False))
def test_wrap_angle_range_and_equivalence(a):
    w = wrap_angle(a)
    assert -np.pi < w <= np.pi
    assert np.isclose(np.cos(w), np.cos(a)) and np.isclose(np.sin(w), np.sin(a), atol=1e-12)


def test_wrap_angle_edges():
    assert wrap_angle(np.pi) == np.pi
    assert wrap_angle(-np.pi) == np.pi
    assert np.isnan(wrap_angle(np.nan))
