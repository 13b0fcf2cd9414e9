"""quat_core.interpolation: the chapter's comparison of ways to interpolate rotations."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from quat_core import euler as E
from quat_core import interpolation as I
from quat_core import quat as Q
from quat_core.errors import NotUnitError, OutOfRangeError, ShapeError

from .quat_strategies import same_rotation, unit_alpha, units

FAST = settings(max_examples=100, deadline=None)


def mat3(q):
    return np.array(Q.to_matrix(q))[:3, :3]


def same_result(r, s, tol=1e-9):
    return np.allclose(r.matrix, s.matrix, atol=tol) and r.is_rotation == s.is_rotation


# ---------------------------------------------------------------- bad idea 1: matrix lerp

@FAST
@given(units, units, unit_alpha)
def test_matrix_lerp_is_the_element_wise_lerp(q0, q1, a):
    expected = (1 - a) * mat3(q0) + a * mat3(q1)
    assert np.allclose(I.matrix_lerp(mat3(q0).tolist(), mat3(q1).tolist(), a), expected, atol=1e-15)


@FAST
@given(units, units, unit_alpha)
def test_matrix_lerp_shrinks_the_matrix_in_between(q0, q1, a):
    # det((1-a) R0 + a R1) <= 1, with equality only at the ends or when R0 = R1.
    assume(0.05 < a < 0.95 and not same_rotation(q0, q1, 1e-3))
    m = I.matrix_lerp(mat3(q0), mat3(q1), a)
    assert I.determinant(m) < 1.0 - 1e-9
    assert I.orthogonality_error(m) > 1e-9


def test_matrix_lerp_halfway_to_a_half_turn_is_singular():
    r = I.interpolate(Q.IDENTITY, Q.make_z_rotation(180), 0.5, "matrix_lerp")
    assert abs(r.det) < 1e-15 and not r.is_rotation and r.quat is None
    assert np.allclose(np.array(r.matrix) @ (1.0, 0.0, 0.0), 0.0)  # x is squashed to a point


@FAST
@given(st.lists(st.floats(-3, 3), min_size=9, max_size=9))
def test_orthogonality_error_and_determinant_match_numpy(cells):
    m = np.array(cells).reshape(3, 3)
    assert np.isclose(I.determinant(m.tolist()), np.linalg.det(m), atol=1e-9)
    assert np.isclose(I.orthogonality_error(m.tolist()), np.abs(m.T @ m - np.eye(3)).max(), atol=1e-12)
    assert np.isclose(I.determinant(m), np.linalg.det(m), atol=1e-9)


# ---------------------------------------------------------------- frames and invariance

@FAST
@given(units, units, units)
def test_change_frames_is_left_q_right(q, left, right):
    assert np.allclose(I.change_frames(q, left, right), Q.multiply(Q.multiply(left, q), right), atol=1e-15)
    assert I.change_frames(q) == tuple(q)


@FAST
@given(units, units, units, units, unit_alpha, st.sampled_from(["slerp", "lerp", "matrix_lerp"]))
def test_slerp_lerp_and_matrix_lerp_are_left_and_right_invariant(r0, r1, left, right, a, method):
    assume(abs(np.dot(r0, r1)) > 1e-3)  # keep away from the two-way 180-degree case
    plain = I.interpolate(r0, r1, a, method)
    assert same_result(I.interpolate(r0, r1, a, method, left=left), plain)
    assert same_result(I.interpolate(r0, r1, a, method, right=right), plain)
    assert same_result(I.interpolate(r0, r1, a, method, left=left, right=right), plain)


@pytest.mark.parametrize("frames", [dict(left=Q.make_z_rotation(40)), dict(right=Q.make_x_rotation(40))])
def test_euler_interpolation_is_not_invariant(frames):
    r0, r1 = Q.IDENTITY, Q.make_y_rotation(90)
    plain = I.interpolate(r0, r1, 0.5, "euler_xyz")
    moved = I.interpolate(r0, r1, 0.5, "euler_xyz", **frames)
    assert plain.is_rotation and moved.is_rotation
    assert not same_rotation(plain.quat, moved.quat, 1e-3)
    # ... while slerp in the same frames does not care.
    assert same_rotation(I.interpolate(r0, r1, 0.5, "slerp", **frames).quat, plain.quat, 1e-12)


# ---------------------------------------------------------------- the good ideas and the result record

@FAST
@given(units, units, unit_alpha)
def test_slerp_and_lerp_results_are_rotations_of_their_quaternions(r0, r1, a):
    assume(abs(np.dot(r0, r1)) > 1e-3)
    for method, q in (("slerp", Q.slerp(r0, r1, a)), ("lerp", Q.lerp(r0, r1, a)),
                      ("euler_xyz", E.euler_lerp(r0, r1, a))):
        r = I.interpolate(r0, r1, a, method)
        assert r.is_rotation and abs(r.det - 1.0) < 1e-9 and r.orthogonality_error < 1e-9
        assert np.allclose(r.matrix, mat3(q), atol=1e-9)
        assert same_rotation(r.quat, q, 1e-9) and r.quat[0] >= 0


@FAST
@given(units, units, st.sampled_from(I.METHODS))
def test_every_method_hits_the_endpoints(r0, r1, method):
    assert np.allclose(I.interpolate(r0, r1, 0.0, method).matrix, mat3(r0), atol=1e-9)
    assert np.allclose(I.interpolate(r0, r1, 1.0, method).matrix, mat3(r1), atol=1e-9)


def test_result_is_plain_json_ready_values():
    r = I.interpolate([1, 0, 0, 0], Q.make_x_rotation(90), 0.25, "matrix_lerp")
    assert type(r.matrix) is tuple and len(r.matrix) == 3
    assert all(type(row) is tuple and len(row) == 3 and all(type(c) is float for c in row) for row in r.matrix)
    assert type(r.is_rotation) is bool and type(r.det) is float and type(r.orthogonality_error) is float
    assert r._fields == ("matrix", "is_rotation", "det", "orthogonality_error", "quat")


@pytest.mark.parametrize("method", I.METHODS)
def test_inputs_just_inside_the_unit_tolerance_are_accepted(method):
    # Each of left, r0, right off unit by 0.9e-6: their product is off by 2.7e-6.
    k = 1.0 + 0.9e-6
    r0, r1 = [k * c for c in Q.make_x_rotation(10)], [k * c for c in Q.make_y_rotation(70)]
    left, right = [k * c for c in Q.make_z_rotation(30)], [k * c for c in Q.make_x_rotation(-20)]
    r = I.interpolate(r0, r1, 0.5, method, left=left, right=right)
    assert np.isfinite(np.array(r.matrix)).all()


def test_errors():
    with pytest.raises(OutOfRangeError) as e:
        I.interpolate(Q.IDENTITY, Q.IDENTITY, 0.5, "squad")
    assert "slerp" in str(e.value)
    with pytest.raises(NotUnitError):
        I.interpolate((2.0, 0, 0, 0), Q.IDENTITY, 0.5, "slerp")
    with pytest.raises(NotUnitError):
        I.interpolate(Q.IDENTITY, Q.IDENTITY, 0.5, "slerp", left=(0.5, 0, 0, 0))
    with pytest.raises(ShapeError):
        I.matrix_lerp([[1, 0], [0, 1]], [[1, 0], [0, 1]], 0.5)


def test_inputs_are_never_mutated():
    r0, r1, left = [1.0, 0.0, 0.0, 0.0], list(Q.make_x_rotation(30)), list(Q.make_y_rotation(10))
    keep = (list(r0), list(r1), list(left))
    for method in I.METHODS:
        I.interpolate(r0, r1, 0.5, method, left=left, right=left)
    m = np.eye(3)
    I.matrix_lerp(m, m, 0.5)
    assert (r0, r1, left) == keep and np.array_equal(m, np.eye(3))


# ---------------------------------------------------------------- slerp's formula = its power form

nearly = st.floats(-9e-7, 9e-7)  # unit within the tolerance (1e-6): accepted as unit


@settings(max_examples=300, deadline=None)
@given(units, units, nearly, nearly, st.one_of(st.floats(-1e4, 1e4), st.sampled_from([1e4, -1e4, 0.5, 1e3])))
def test_slerps_formula_equals_its_power_form_for_nearly_unit_inputs(q0, q1, e0, e1, a):
    q0 = [c * (1 + e0) for c in q0]
    q1 = [c * (1 + e1) for c in q1]
    formula, power = np.array(Q.slerp(q0, q1, a, "formula")), np.array(Q.slerp(q0, q1, a, "power"))
    # Never off the sphere of |q0| (by more than rounding, which grows with alpha).
    assert abs(np.linalg.norm(formula) - np.linalg.norm(q0)) < 1e-13 * max(1.0, abs(a))
    if abs(np.dot(q0, q1)) < 0.9999999:  # a defined arc (else both are q0 up to noise times alpha)
        assert np.allclose(formula, power, atol=1e-11 * max(1.0, abs(a))), (formula, power)


def test_the_reported_case_stays_unit():
    q = Q.slerp([0.9999995, 0, 0, 0], [1.0000005, 0, 0, 0], 1e4, "formula")
    assert np.allclose(q, Q.slerp([0.9999995, 0, 0, 0], [1.0000005, 0, 0, 0], 1e4, "power"), atol=1e-15)
    assert abs(np.linalg.norm(q) - 0.9999995) < 1e-15
