"""quat_core.euler: XYZ Euler angles R = Rx(a) Ry(b) Rz(c), and why interpolating them is a bad idea."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from quat_core import euler as E
from quat_core import quat as Q
from quat_core.errors import NonFiniteError, NotUnitError

from .quat_strategies import from_scipy, same_rotation, to_scipy, unit_alpha, units

FAST = settings(max_examples=150, deadline=None)
angles = st.tuples(st.floats(-180, 180), st.floats(-90, 90), st.floats(-180, 180))


def rx(d):
    c, s = math.cos(math.radians(d)), math.sin(math.radians(d))
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(d):
    c, s = math.cos(math.radians(d)), math.sin(math.radians(d))
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rz(d):
    c, s = math.cos(math.radians(d)), math.sin(math.radians(d))
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def mat3(q):
    return np.array(Q.to_matrix(q))[:3, :3]


@FAST
@given(angles)
def test_from_euler_xyz_is_rx_ry_rz(abc):
    a, b, c = abc
    assert np.allclose(mat3(E.from_euler_xyz(a, b, c)), rx(a) @ ry(b) @ rz(c), atol=1e-12)


@FAST
@given(angles)
def test_from_euler_xyz_matches_scipy_intrinsic_xyz(abc):
    # scipy: capital "XYZ" = intrinsic rotations = Rx(a) Ry(b) Rz(c).
    expected = from_scipy(Rotation.from_euler("XYZ", abc, degrees=True))
    assert same_rotation(E.from_euler_xyz(*abc), expected, 1e-12)


@FAST
@given(units)
def test_to_euler_xyz_matches_scipy_away_from_gimbal_lock(q):
    a, b, c = E.to_euler_xyz(q)
    assume(abs(b) < 89.0)
    gap = np.subtract((a, b, c), to_scipy(q).as_euler("XYZ", degrees=True))
    assert np.allclose((gap + 180.0) % 360.0 - 180.0, 0.0, atol=1e-7)  # -180 and 180 are one angle
    assert -180 < a <= 180 and -180 < c <= 180


@FAST
@given(units)
def test_from_euler_xyz_inverts_to_euler_xyz_up_to_sign(q):
    a, b, c = E.to_euler_xyz(q)
    assert -180 < a <= 180 and -90 <= b <= 90 and -180 < c <= 180
    assert same_rotation(E.from_euler_xyz(a, b, c), q, 1e-9)


@FAST
@given(units)
def test_q_and_minus_q_have_the_same_euler_angles(q):
    assert np.allclose(E.to_euler_xyz(q), E.to_euler_xyz(tuple(-x for x in q)), atol=1e-9)


@FAST
@given(st.floats(-180, 180), st.sampled_from([90.0, -90.0]), st.floats(-180, 180))
def test_gimbal_lock_sets_c_to_zero_and_keeps_the_rotation(a, b, c):
    q = E.from_euler_xyz(a, b, c)
    a2, b2, c2 = E.to_euler_xyz(q)
    assert c2 == 0.0
    assert math.isclose(b2, b, abs_tol=1e-6)
    assert same_rotation(E.from_euler_xyz(a2, b2, c2), q, 1e-9)


def test_gimbal_lock_loses_a_degree_of_freedom():
    # At b = 90 only a + c matters: (10, 90, 20) and (30, 90, 0) are one rotation.
    assert same_rotation(E.from_euler_xyz(10, 90, 20), E.from_euler_xyz(30, 90, 0), 1e-12)
    assert np.allclose(E.to_euler_xyz(E.from_euler_xyz(10, 90, 20)), (30, 90, 0), atol=1e-9)


@FAST
@given(units, units)
def test_euler_lerp_hits_its_endpoints(q0, q1):
    assert same_rotation(E.euler_lerp(q0, q1, 0.0), q0, 1e-9)
    assert same_rotation(E.euler_lerp(q0, q1, 1.0), q1, 1e-9)


@FAST
@given(st.floats(-170, 170), st.floats(-170, 170), unit_alpha)
def test_euler_lerp_about_x_alone_is_slerp(a0, a1, s):
    q0, q1 = Q.make_x_rotation(a0), Q.make_x_rotation(a1)
    assume(abs(a1 - a0) < 179)
    assert same_rotation(E.euler_lerp(q0, q1, s), Q.slerp(q0, q1, s), 1e-9)


def test_euler_lerp_is_not_left_invariant():
    # From the identity to a quarter turn about y, seen in a world frame turned 40 about z:
    # slerp gives the same frames either way, the Euler angles do not.
    q0, q1, left = Q.IDENTITY, Q.make_y_rotation(90), Q.make_z_rotation(40)
    plain = E.euler_lerp(q0, q1, 0.5)
    moved = Q.multiply(Q.conjugate(left), E.euler_lerp(Q.multiply(left, q0), Q.multiply(left, q1), 0.5))
    assert not same_rotation(plain, moved, 1e-3)
    assert same_rotation(plain, Q.make_y_rotation(45), 1e-12)
    slerped = Q.multiply(Q.conjugate(left), Q.slerp(Q.multiply(left, q0), Q.multiply(left, q1), 0.5))
    assert same_rotation(slerped, Q.slerp(q0, q1, 0.5), 1e-12)


def test_euler_lerp_is_not_right_invariant():
    q0, q1, right = Q.IDENTITY, Q.make_y_rotation(90), Q.make_x_rotation(40)
    plain = Q.multiply(E.euler_lerp(q0, q1, 0.5), right)
    moved = E.euler_lerp(Q.multiply(q0, right), Q.multiply(q1, right), 0.5)
    assert not same_rotation(plain, moved, 1e-3)


def test_euler_lerp_goes_the_long_way_across_180():
    # a = 170 to a = -170 is 20 degrees apart, but the angles pass through 0.
    mid = E.euler_lerp(Q.make_x_rotation(170), Q.make_x_rotation(-170), 0.5)
    assert same_rotation(mid, Q.IDENTITY, 1e-12)
    assert same_rotation(Q.slerp(Q.make_x_rotation(170), Q.make_x_rotation(-170), 0.5),
                         Q.make_x_rotation(180), 1e-12)


def test_array_path_equals_single_path():
    rng = np.random.default_rng(5)
    q = rng.normal(size=(8, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    q[0] = E.from_euler_xyz(20, 90, 0)  # one at gimbal lock
    p = q[::-1].copy()
    a, b, c = E.to_euler_xyz(q)
    assert a.shape == (8,)
    for i in range(8):
        assert np.allclose((a[i], b[i], c[i]), E.to_euler_xyz(q[i].tolist()), atol=1e-12)
    assert np.allclose(E.from_euler_xyz(a, b, c), [E.from_euler_xyz(*abc) for abc in zip(a, b, c)], atol=1e-15)
    lerped = E.euler_lerp(q, p, 0.3)
    assert np.allclose(lerped, [E.euler_lerp(u.tolist(), v.tolist(), 0.3) for u, v in zip(q, p)], atol=1e-12)
    assert E.from_euler_xyz(np.zeros((2, 3)), 0.0, 10.0).shape == (2, 3, 4)


def test_errors():
    with pytest.raises(NotUnitError):
        E.to_euler_xyz((2.0, 0.0, 0.0, 0.0))
    with pytest.raises(NotUnitError):
        E.euler_lerp(Q.IDENTITY, (0.5, 0.0, 0.0, 0.0), 0.5)
    with pytest.raises(NonFiniteError):
        E.from_euler_xyz(float("nan"), 0, 0)
