"""quat_core.quat: the algebra of quaternions, checked by its properties and against scipy.

scipy.spatial.transform is the independent oracle (scalar-LAST: see quat_strategies).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation, Slerp

from quat_core import quat as Q
from quat_core.errors import (NonFiniteError, NotRotationError, NotUnitError, OutOfRangeError,
                              ShapeError, UndefinedAxisError, ZeroNormError)

from .quat_strategies import (alpha, angle_between, angle_deg, close, cvec4, from_scipy, quats,
                              same_rotation, to_scipy, unit_alpha, units, vec3)

# deadline=None: a loaded CI machine must not turn a slow example into a failure.
FAST = settings(max_examples=150, deadline=None)


# ---------------------------------------------------------------- algebra

@FAST
@given(quats, quats, quats)
def test_product_is_associative(p, q, r):
    left = Q.multiply(Q.multiply(p, q), r)
    right = Q.multiply(p, Q.multiply(q, r))
    scale = Q.norm(p) * Q.norm(q) * Q.norm(r)
    assert close(np.divide(left, scale), np.divide(right, scale), 1e-12)


@FAST
@given(quats)
def test_q_times_its_inverse_is_one_for_non_unit_q_too(q):
    assert close(Q.multiply(q, Q.inverse(q)), Q.IDENTITY, 1e-12)
    assert close(Q.multiply(Q.inverse(q), q), Q.IDENTITY, 1e-12)


@FAST
@given(quats, quats)
def test_norm_of_product_is_product_of_norms(p, q):
    assert math.isclose(Q.norm(Q.multiply(p, q)), Q.norm(p) * Q.norm(q), rel_tol=1e-12)


def test_product_of_units_is_not_commutative():
    i, j, k = (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1)
    assert Q.multiply(i, j) == (0, 0, 0, 1)
    assert Q.multiply(j, i) == (0, 0, 0, -1)
    assert Q.multiply(k, k) == (-1, 0, 0, 0)


@FAST
@given(quats)
def test_conjugate_is_inverse_times_norm_squared(q):
    n2 = Q.norm(q) ** 2
    assert close(Q.conjugate(q), np.multiply(Q.inverse(q), n2), 1e-12)


@FAST
@given(quats)
def test_normalize_gives_unit_same_direction(q):
    u = Q.normalize(q)
    assert math.isclose(Q.norm(u), 1.0, rel_tol=1e-14)
    assert close(np.multiply(u, Q.norm(q)), q)


@FAST
@given(quats)
def test_cn_makes_w_non_negative_and_keeps_the_rotation(q):
    c = Q.cn(q)
    assert c[0] >= 0
    assert c == q or c == tuple(-x for x in q)


def test_cn_leaves_w_zero_alone():
    assert Q.cn((0.0, -1.0, 0.0, 0.0)) == (0.0, -1.0, 0.0, 0.0)
    assert Q.cn((-0.5, 0.5, -0.5, 0.5)) == (0.5, -0.5, 0.5, -0.5)


# ---------------------------------------------------------------- rotations and matrices

@FAST
@given(quats, cvec4)
def test_apply_agrees_with_the_matrix(q, c):
    m = np.array(Q.to_matrix(q))
    assert close(Q.apply(q, c), m @ np.array(c), 1e-9)


@FAST
@given(quats, cvec4)
def test_apply_of_non_unit_q_rotates_by_q_over_its_norm(q, c):
    assert close(Q.apply(q, c), Q.apply(Q.normalize(q), c), 1e-9)


@FAST
@given(units, cvec4)
def test_apply_copies_the_fourth_coordinate(q, c):
    assert Q.apply(q, c)[3] == c[3]


@FAST
@given(quats)
def test_q_and_minus_q_give_one_matrix(q):
    assert close(Q.to_matrix(q), Q.to_matrix(tuple(-c for c in q)), 1e-14)


@FAST
@given(quats)
def test_to_matrix_is_a_rotation(q):
    r = np.array(Q.to_matrix(q))[:3, :3]
    assert close(r.T @ r, np.eye(3), 1e-12)
    assert math.isclose(np.linalg.det(r), 1.0, rel_tol=1e-12)


@FAST
@given(units)
def test_from_matrix_inverts_to_matrix_up_to_sign_with_w_non_negative(q):
    back = Q.from_matrix(Q.to_matrix(q))
    assert same_rotation(back, q, 1e-12)
    assert back[0] >= 0


@pytest.mark.parametrize("q, expected", [
    # 180-degree turns: w = 0, so the first non-zero of x, y, z is made positive.
    ((0.0, -1.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0)),
    ((0.0, 0.0, -1.0, 0.0), (0.0, 0.0, 1.0, 0.0)),
    ((0.0, 0.0, 0.0, -1.0), (0.0, 0.0, 0.0, 1.0)),
    ((0.0, 0.0, -0.6, 0.8), (0.0, 0.0, 0.6, -0.8)),
    ((0.0, -0.6, 0.0, 0.8), (0.0, 0.6, 0.0, -0.8)),
    ((0.0, 0.6, -0.8, 0.0), (0.0, 0.6, -0.8, 0.0)),
    ((-1.0, 0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0)),
])
def test_from_matrix_sign_rule_for_half_turns(q, expected):
    back = Q.from_matrix(Q.to_matrix(q))
    assert close(back, expected, 1e-12)
    lead = next(c for c in back if abs(c) > 1e-12)
    assert lead > 0


@FAST
@given(units)
def test_from_matrix_accepts_4x4_and_ignores_translation(q):
    m = np.array(Q.to_matrix(q))
    m[:3, 3] = (1.0, -2.0, 3.0)
    assert close(Q.from_matrix(m.tolist()), Q.from_matrix(Q.to_matrix(q)), 1e-15)
    assert close(Q.from_matrix(m[:3, :3].tolist()), Q.from_matrix(Q.to_matrix(q)), 1e-15)


@FAST
@given(st.sampled_from("xyz"), angle_deg)
def test_make_rotation_is_from_axis_angle_about_a_basis_axis(axis, deg):
    k = [1.0 if a == axis else 0.0 for a in "xyz"]
    assert close(Q.make_rotation(axis, deg), Q.from_axis_angle(k, deg), 1e-15)
    assert Q.make_rotation(axis, deg) == getattr(Q, f"make_{axis}_rotation")(deg)


@FAST
@given(vec3, st.floats(0.0, 360.0))
def test_to_axis_angle_inverts_from_axis_angle(axis, deg):
    assume(np.linalg.norm(axis) > 0.1 and 1e-6 < deg < 360 - 1e-6)
    k, back = Q.to_axis_angle(Q.from_axis_angle(axis, deg))
    assert math.isclose(back, deg, rel_tol=1e-9, abs_tol=1e-9)
    assert close(k, np.divide(axis, np.linalg.norm(axis)), 1e-9)


def test_to_axis_angle_of_identity_and_minus_one_has_no_axis():
    assert Q.to_axis_angle((1.0, 0.0, 0.0, 0.0)) == (None, 0.0)
    assert Q.to_axis_angle((-1.0, 0.0, 0.0, 0.0)) == (None, 360.0)


# ---------------------------------------------------------------- scipy as the oracle

@FAST
@given(units, units)
def test_product_matches_scipy_composition(p, q):
    expected = from_scipy(to_scipy(p) * to_scipy(q))
    assert same_rotation(Q.multiply(p, q), expected, 1e-12)


@FAST
@given(units, vec3)
def test_apply_matches_scipy_rotation_of_a_vector(q, v):
    expected = to_scipy(q).apply(v)
    assert close(Q.apply(q, (*v, 0.0))[:3], expected, 1e-9)


@FAST
@given(units)
def test_to_matrix_matches_scipy(q):
    assert close(np.array(Q.to_matrix(q))[:3, :3], to_scipy(q).as_matrix(), 1e-12)


@FAST
@given(units)
def test_from_matrix_matches_scipy(q):
    m = to_scipy(q).as_matrix()
    assert same_rotation(Q.from_matrix(m.tolist()), from_scipy(Rotation.from_matrix(m)), 1e-12)


@FAST
@given(units, units, unit_alpha)
def test_slerp_matches_scipy_slerp(q0, q1, a):
    # scipy's Slerp also takes the short way between the two rotations.
    assume(abs(np.dot(q0, q1)) > 1e-6)  # exactly 180 degrees has two short ways
    expected = from_scipy(Slerp([0.0, 1.0], to_scipy(np.array([q0, q1])))([a]))[0]
    assert same_rotation(Q.slerp(q0, q1, a), expected, 1e-9)
    assert same_rotation(Q.slerp(q0, q1, a, method="formula"), expected, 1e-9)


# ---------------------------------------------------------------- pow and slerp

@FAST
@given(units, unit_alpha)
def test_pow_scales_the_angle_about_the_same_axis(q, a):
    q = Q.cn(q)
    assume(Q.norm(q[1:] + (0.0,)) > 1e-6)
    k, deg = Q.to_axis_angle(q)
    assert same_rotation(Q.pow(q, a), Q.from_axis_angle(k, a * deg), 1e-12)


@FAST
@given(units, alpha, alpha)
def test_pow_adds_exponents(q, a, b):
    assume(any(q[1:]) or q[0] > 0)  # [-1, 0, 0, 0] has no axis (tested below)
    assert close(Q.multiply(Q.pow(q, a), Q.pow(q, b)), Q.pow(q, a + b), 1e-9)


@FAST
@given(units, units)
def test_slerp_hits_its_endpoints(q0, q1):
    assert close(Q.slerp(q0, q1, 0.0), q0, 1e-12)
    assert same_rotation(Q.slerp(q0, q1, 1.0), q1, 1e-12)


@FAST
@given(units, units, unit_alpha, unit_alpha)
def test_slerp_has_constant_angular_speed(q0, q1, a, b):
    assume(abs(np.dot(q0, q1)) > 1e-6)
    total = angle_between(q0, q1)
    step = angle_between(Q.slerp(q0, q1, a), Q.slerp(q0, q1, b))
    assert math.isclose(step, abs(a - b) * total, abs_tol=1e-7)


@FAST
@given(units, units, alpha)
def test_slerp_power_equals_formula_sign_included(q0, q1, a):
    assume(abs(np.dot(q0, q1)) > 1e-9)  # the short way must be unique
    assert close(Q.slerp(q0, q1, a, method="power"), Q.slerp(q0, q1, a, method="formula"), 1e-9)


@FAST
@given(units, units, units, unit_alpha)
def test_slerp_is_left_invariant(q0, q1, left, a):
    assume(abs(np.dot(q0, q1)) > 1e-6)
    moved = Q.slerp(Q.multiply(left, q0), Q.multiply(left, q1), a)
    assert close(moved, Q.multiply(left, Q.slerp(q0, q1, a)), 1e-9)


@FAST
@given(units, units, units, unit_alpha)
def test_slerp_is_right_invariant(q0, q1, right, a):
    assume(abs(np.dot(q0, q1)) > 1e-6)
    moved = Q.slerp(Q.multiply(q0, right), Q.multiply(q1, right), a)
    assert close(moved, Q.multiply(Q.slerp(q0, q1, a), right), 1e-9)


@FAST
@given(units, units, unit_alpha)
def test_lerp_follows_the_slerp_path(q0, q1, a):
    assume(abs(np.dot(q0, q1)) > 1e-3)
    q = Q.lerp(q0, q1, a)
    # On the same great circle: q = slerp(q0, q1, beta) for the beta of its angle from q0.
    total = angle_between(q0, q1)
    assume(total > 1e-3)
    beta = angle_between(q0, q) / total
    assert close(q, Q.slerp(q0, q1, beta), 1e-7)


def test_lerp_is_not_constant_speed():
    q0, q1 = Q.IDENTITY, Q.make_z_rotation(160)
    quarter = angle_between(q0, Q.lerp(q0, q1, 0.25))
    assert math.degrees(quarter) < 0.25 * 160 - 5  # slow at the ends, fast in the middle
    assert math.isclose(math.degrees(angle_between(q0, Q.slerp(q0, q1, 0.25))), 40.0)


def test_lerp_short_way_flips_q1():
    q0, q1 = Q.IDENTITY, tuple(-c for c in Q.make_x_rotation(90))
    assert close(Q.lerp(q0, q1, 0.5), Q.make_x_rotation(45), 1e-12)
    # The long way round: halfway through the 270-degree turn from q0 to -q1 in R^4.
    assert close(Q.lerp(q0, q1, 0.5, short_way=False), Q.make_x_rotation(-135), 1e-12)


@FAST
@given(units, units, unit_alpha)
def test_blend_of_two_is_lerp(q0, q1, a):
    assume(abs(np.dot(q0, q1)) > 1e-3)
    assert close(Q.blend([q0, q1], [1.0 - a, a]), Q.lerp(q0, q1, a), 1e-12)


@FAST
@given(st.lists(units, min_size=1, max_size=5), st.data())
def test_blend_ignores_the_sign_of_later_quaternions_and_scale_of_weights(qs, data):
    ws = data.draw(st.lists(st.floats(0.1, 10.0), min_size=len(qs), max_size=len(qs)))
    flipped = [qs[0]] + [tuple(-c for c in q) for q in qs[1:]]
    out = Q.blend(qs, ws)
    try:
        assert close(Q.blend(flipped, ws), out, 1e-12)
        assert close(Q.blend(qs, [3.0 * w for w in ws]), out, 1e-12)
    except ZeroNormError:  # pragma: no cover - the weighted sum can cancel; then both raise
        pass
    assert math.isclose(Q.norm(out), 1.0)


def test_blend_array_matches_single():
    rng = np.random.default_rng(1)
    q = rng.normal(size=(6, 3, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    w = rng.uniform(0.1, 1.0, size=(6, 3))
    out = Q.blend(q, w)
    assert out.shape == (6, 4)
    for i in range(6):
        assert close(out[i], Q.blend(q[i].tolist(), w[i].tolist()), 1e-12)


@pytest.mark.parametrize("weights", [[1.0, -1.0], [0.0, 0.0], [1.0], [float("nan"), 1.0]])
def test_blend_rejects_bad_weights(weights):
    with pytest.raises(OutOfRangeError):
        Q.blend([Q.IDENTITY, Q.make_x_rotation(10)], weights)


# ---------------------------------------------------------------- edge cases from the chapter

@FAST
@given(units, alpha)
def test_slerp_of_q_and_q_is_q(q, a):
    assert close(Q.slerp(q, q, a), q, 1e-12)
    assert close(Q.slerp(q, q, a, method="formula"), q, 1e-12)


@FAST
@given(units, alpha)
def test_slerp_of_q_and_minus_q_stays_at_q(q, a):
    # -q is the same rotation: the short way does not move at all.
    minus = tuple(-c for c in q)
    assert close(Q.slerp(q, minus, a), q, 1e-12)
    assert close(Q.slerp(q, minus, a, method="formula"), q, 1e-12)


@FAST
@given(units, st.sampled_from([1e-7, 1e-9, 1e-11]))
def test_slerp_of_near_identical_inputs_moves_by_alpha_times_the_gap(q, eps_deg):
    q1 = Q.multiply(Q.from_axis_angle((1.0, 2.0, 3.0), eps_deg), q)
    for method in ("power", "formula"):
        mid = Q.slerp(q, q1, 0.5, method=method)
        assert math.isclose(Q.norm(mid), 1.0, rel_tol=1e-14)
        expected = Q.multiply(Q.from_axis_angle((1.0, 2.0, 3.0), eps_deg / 2), q)
        assert close(mid, expected, 1e-14)


@pytest.mark.parametrize("axis", [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, -2, 3)])
def test_slerp_across_exactly_180_degrees(axis):
    q0 = Q.make_y_rotation(30)
    q1 = Q.multiply(Q.from_axis_angle(axis, 180), q0)  # transition w = cos 90 = 0
    for method in ("power", "formula"):
        mid = Q.slerp(q0, q1, 0.5, method=method)
        assert close(mid, Q.multiply(Q.from_axis_angle(axis, 90), q0), 1e-12)
        assert same_rotation(Q.slerp(q0, q1, 1.0, method=method), q1, 1e-12)


@pytest.mark.parametrize("a", [0.0, 1.0, -3.0, 0.5, 0.3, 2.7])
def test_pow_of_identity_is_identity(a):
    assert Q.pow(Q.IDENTITY, a) == (1.0, 0.0, 0.0, 0.0)


@pytest.mark.parametrize("a", [0, 1, 2, 3, -1, 4.0])
def test_pow_of_minus_one_to_integer_alpha_is_cos_alpha_pi(a):
    assert close(Q.pow((-1.0, 0.0, 0.0, 0.0), a), (math.cos(a * math.pi), 0.0, 0.0, 0.0), 1e-15)


@pytest.mark.parametrize("a", [0.5, 0.25, -1.5, 1e-9])
def test_pow_of_minus_one_to_non_integer_alpha_has_no_axis(a):
    with pytest.raises(UndefinedAxisError):
        Q.pow((-1.0, 0.0, 0.0, 0.0), a)
    with pytest.raises(UndefinedAxisError):
        Q.pow(np.array([[1.0, 0, 0, 0], [-1.0, 0, 0, 0]]), a)


def test_tiny_angles_survive_pow_axis_angle_and_slerp():
    theta = 2e-8  # radians
    q = Q.from_axis_angle((0.0, 0.0, 1.0), math.degrees(theta))
    k, deg = Q.to_axis_angle(q)
    assert k == (0.0, 0.0, 1.0)
    assert math.isclose(math.radians(deg), theta, rel_tol=1e-9)
    half = Q.pow(q, 0.5)
    assert half[3] != 0.0
    assert math.isclose(2 * math.atan2(half[3], half[0]), theta / 2, rel_tol=1e-9)
    for method in ("power", "formula"):
        mid = Q.slerp(Q.IDENTITY, q, 0.5, method=method)
        assert math.isclose(2 * math.atan2(mid[3], mid[0]), theta / 2, rel_tol=1e-8)
    arr = Q.pow(np.array([q]), 0.5)
    assert math.isclose(arr[0, 3], half[3], rel_tol=1e-12)


@pytest.mark.parametrize("tiny", [1e-160, 2.2e-313, 1e-320])
def test_a_subnormal_vector_part_still_has_an_axis(tiny):
    # Its square underflows to 0, so |xyz| must not be computed as sqrt(x^2 + y^2 + z^2).
    assert Q.to_axis_angle((1.0, 0.0, 0.0, tiny))[0] == (0.0, 0.0, 1.0)
    assert Q.to_axis_angle(np.array([[1.0, 0.0, 0.0, tiny]]))[0].tolist() == [[0.0, 0.0, 1.0]]
    assert Q.pow((1.0, 0.0, 0.0, tiny), 0.5)[3] > 0.0
    # Close to a full turn about z: half of it is a half turn about z, not "no axis".
    half = Q.pow((-1.0, 0.0, 0.0, tiny), 0.5)
    assert close(half, (0.0, 0.0, 0.0, 1.0), 1e-15)
    assert close(Q.pow(np.array([-1.0, 0.0, 0.0, tiny]), 0.5), half, 1e-15)


# ---------------------------------------------------------------- errors

@pytest.mark.parametrize("call", [
    lambda: Q.normalize((0.0, 0.0, 0.0, 0.0)),
    lambda: Q.inverse((1e-9, 0.0, 0.0, 0.0)),
    lambda: Q.apply((0.0, 0.0, 0.0, 0.0), (1.0, 2.0, 3.0, 1.0)),
    lambda: Q.to_matrix(np.zeros((3, 4))),
    lambda: Q.from_axis_angle((0.0, 0.0, 0.0), 30.0),
    lambda: Q.lerp(Q.IDENTITY, (-1.0, 0.0, 0.0, 0.0), 0.5, short_way=False),
])
def test_zero_norm_raises_zero_norm_error(call):
    with pytest.raises(ZeroNormError) as e:
        call()
    assert e.value.type == "zero_norm"


@pytest.mark.parametrize("bad", [(float("nan"), 0, 0, 0), (1.0, float("inf"), 0, 0)])
def test_nan_and_inf_raise_non_finite_error(bad):
    for call in (Q.multiply, Q.slerp):
        with pytest.raises(NonFiniteError):
            call(bad, Q.IDENTITY) if call is Q.multiply else call(bad, Q.IDENTITY, 0.5)
    with pytest.raises(NonFiniteError):
        Q.normalize(np.array([bad]))
    with pytest.raises(NonFiniteError):
        Q.pow(Q.IDENTITY, float("nan"))


@pytest.mark.parametrize("call", [
    lambda: Q.pow((2.0, 0.0, 0.0, 0.0), 0.5),
    lambda: Q.slerp((1.0, 0.0, 0.0, 0.0), (0.0, 1.1, 0.0, 0.0), 0.5),
    lambda: Q.lerp((0.9, 0.0, 0.0, 0.0), Q.IDENTITY, 0.5),
    lambda: Q.to_axis_angle(np.array([[1.0, 0, 0, 0], [1.0, 1.0, 0, 0]])),
    lambda: Q.blend([(1.0, 1.0, 0.0, 0.0)], [1.0]),
])
def test_non_unit_where_a_rotation_is_needed_raises_not_unit_error(call):
    with pytest.raises(NotUnitError) as e:
        call()
    assert e.value.type == "not_unit" and "normalize" in str(e.value)


@pytest.mark.parametrize("m", [
    [[2, 0, 0], [0, 2, 0], [0, 0, 2]],                      # scaled
    [[-1, 0, 0], [0, 1, 0], [0, 0, 1]],                     # a reflection
    [[1, 1, 0], [0, 1, 0], [0, 0, 1]],                      # a shear
    [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]],  # bottom row not [0, 0, 0, 1]
])
def test_non_rotation_matrix_raises_not_rotation_error(m):
    with pytest.raises(NotRotationError) as e:
        Q.from_matrix(m)
    assert e.value.type == "not_rotation"
    with pytest.raises(NotRotationError):
        Q.from_matrix(np.array([np.eye(len(m)), m]))


@pytest.mark.parametrize("call", [
    lambda: Q.multiply((1, 2, 3), (1, 0, 0, 0)),
    lambda: Q.multiply("abcd", (1, 0, 0, 0)),
    lambda: Q.multiply(np.zeros((2, 3)), np.zeros(4)),
    lambda: Q.from_matrix([[1, 0], [0, 1]]),
    lambda: Q.pow(Q.IDENTITY, "half"),
])
def test_malformed_input_raises_shape_error(call):
    with pytest.raises(ShapeError):
        call()


def test_unknown_names_raise_out_of_range_error():
    with pytest.raises(OutOfRangeError):
        Q.make_rotation("w", 10)
    with pytest.raises(OutOfRangeError):
        Q.slerp(Q.IDENTITY, Q.IDENTITY, 0.5, method="acos")


def test_each_error_has_its_own_type():
    types = {cls.type for cls in (ShapeError, NonFiniteError, ZeroNormError, NotUnitError,
                                  NotRotationError, UndefinedAxisError, OutOfRangeError)}
    assert len(types) == 7


# ---------------------------------------------------------------- inputs, arrays, broadcasting

def test_inputs_are_never_mutated():
    rng = np.random.default_rng(7)
    q0 = rng.normal(size=(5, 4))
    q0 /= np.linalg.norm(q0, axis=-1, keepdims=True)
    q1 = -q0[::-1].copy()
    v = rng.normal(size=(5, 4))
    m = Q.to_matrix(q0)
    keep = [x.copy() for x in (q0, q1, v, m)]
    lists = [q0[0].tolist(), q1[0].tolist(), v[0].tolist(), m[0].tolist()]
    keep_lists = [list(map(list, x)) if isinstance(x[0], list) else list(x) for x in lists]
    for a, b, c, mm in ((q0, q1, v, m), tuple(lists)):
        Q.multiply(a, b), Q.inverse(a), Q.normalize(a), Q.cn(b), Q.apply(a, c)
        Q.pow(a, 0.3), Q.slerp(a, b, 0.4), Q.slerp(a, b, 0.4, method="formula")
        Q.lerp(a, b, 0.6), Q.to_matrix(a), Q.from_matrix(mm), Q.to_axis_angle(a)
    for x, y in zip((q0, q1, v, m), keep):
        assert np.array_equal(x, y)
    assert lists == keep_lists


arrays_of = st.integers(1, 6).flatmap(lambda n: st.lists(units, min_size=n, max_size=n))


@FAST
@given(arrays_of, st.data())
def test_array_path_equals_single_path_element_wise(qs, data):
    n = len(qs)
    ps = data.draw(st.lists(units, min_size=n, max_size=n))
    vs = data.draw(st.lists(cvec4, min_size=n, max_size=n))
    a = data.draw(unit_alpha)
    A, P, V = np.array(qs), np.array(ps), np.array(vs)
    cases = [
        (Q.multiply(A, P), [Q.multiply(q, p) for q, p in zip(qs, ps)]),
        (Q.inverse(A), [Q.inverse(q) for q in qs]),
        (Q.cn(A), [Q.cn(q) for q in qs]),
        (Q.apply(A, V), [Q.apply(q, v) for q, v in zip(qs, vs)]),
        (Q.to_matrix(A), [Q.to_matrix(q) for q in qs]),
        (Q.from_matrix(Q.to_matrix(A)), [Q.from_matrix(Q.to_matrix(q)) for q in qs]),
        (Q.pow(Q.cn(A), a), [Q.pow(Q.cn(q), a) for q in qs]),
        (Q.slerp(A, P, a), [Q.slerp(q, p, a) for q, p in zip(qs, ps)]),
        (Q.slerp(A, P, a, method="formula"), [Q.slerp(q, p, a, method="formula") for q, p in zip(qs, ps)]),
        (Q.to_axis_angle(A)[1], [Q.to_axis_angle(q)[1] for q in qs]),
    ]
    if all(abs(np.dot(q, p)) > 1e-3 for q, p in zip(qs, ps)):
        cases.append((Q.lerp(A, P, a), [Q.lerp(q, p, a) for q, p in zip(qs, ps)]))
    for got, want in cases:
        assert isinstance(got, np.ndarray)
        assert close(got, np.array(want, dtype=float), 1e-12)


def test_single_values_come_back_as_tuples_of_floats():
    for out in (Q.multiply([1, 0, 0, 0], [0, 1, 0, 0]), Q.slerp(Q.IDENTITY, Q.make_x_rotation(90), 0.5),
                Q.from_matrix([[1, 0, 0], [0, 1, 0], [0, 0, 1]])):
        assert type(out) is tuple and all(type(c) is float or type(c) is int for c in out)
    m = Q.to_matrix([1, 0, 0, 0])
    assert type(m) is tuple and all(type(r) is tuple for r in m)


def test_broadcasting():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(5, 1, 4))
    b = rng.normal(size=(3, 4))
    out = Q.multiply(a, b)
    assert out.shape == (5, 3, 4)
    assert close(out[4, 2], Q.multiply(a[4, 0].tolist(), b[2].tolist()), 1e-12)
    # one single quaternion against many
    assert Q.multiply(a[0, 0], b).shape == (3, 4)
    assert Q.multiply(list(a[0, 0]), b).shape == (3, 4)
    # many alphas, one pair
    q1 = Q.make_z_rotation(90)
    alphas = np.linspace(0.0, 1.0, 7)
    path = Q.slerp(np.array(Q.IDENTITY), np.array(q1), alphas)
    assert path.shape == (7, 4)
    assert close(path, [Q.make_z_rotation(90 * t) for t in alphas], 1e-12)
    assert Q.pow(np.array(q1), alphas[:, None] * np.ones((1, 2))).shape == (7, 2, 4)
    assert Q.to_matrix(a).shape == (5, 1, 4, 4)
    assert Q.norm(a).shape == (5, 1)


def test_large_arrays_run_in_blocks_with_the_same_results():
    # Past quat_core._num.CHUNK elements the NP path works block by block; the answer
    # must not change, including at block edges, under broadcasting, and for errors.
    from quat_core import _num

    n = 2 * _num.CHUNK + 123
    rng = np.random.default_rng(11)
    q0 = rng.normal(size=(n, 4))
    q0 /= np.linalg.norm(q0, axis=-1, keepdims=True)
    q1 = rng.normal(size=(n, 4))
    q1 /= np.linalg.norm(q1, axis=-1, keepdims=True)
    v = rng.normal(size=(n, 4))
    a = rng.uniform(size=n)
    pick = [0, _num.CHUNK - 1, _num.CHUNK, n - 1]
    m = Q.to_matrix(q0)
    assert m.shape == (n, 4, 4)
    cases = [
        (Q.multiply(q0, q1), lambda i: Q.multiply(q0[i].tolist(), q1[i].tolist())),
        (Q.multiply(q0, Q.IDENTITY), lambda i: Q.multiply(q0[i].tolist(), Q.IDENTITY)),
        (Q.apply(q0, v), lambda i: Q.apply(q0[i].tolist(), v[i].tolist())),
        (m, lambda i: Q.to_matrix(q0[i].tolist())),
        (Q.from_matrix(m), lambda i: Q.from_matrix(m[i].tolist())),
        (Q.slerp(q0, q1, a), lambda i: Q.slerp(q0[i].tolist(), q1[i].tolist(), a[i])),
        (Q.slerp(q0, q1, 0.25, method="formula"),
         lambda i: Q.slerp(q0[i].tolist(), q1[i].tolist(), 0.25, method="formula")),
        (Q.pow(Q.cn(q0), a), lambda i: Q.pow(Q.cn(q0[i].tolist()), a[i])),
        (Q.inverse(q0), lambda i: Q.inverse(q0[i].tolist())),
    ]
    for got, one in cases:
        assert got.shape[0] == n
        for i in pick:
            assert close(got[i], one(i), 1e-12)
    assert close(Q.multiply(q0.reshape(n, 1, 4), q1[:2]).reshape(-1, 4)[-1],
                 Q.multiply(q0[-1].tolist(), q1[1].tolist()), 1e-12)
    bad = q0.copy()
    bad[n - 5] *= 1.5
    with pytest.raises(NotUnitError):
        Q.slerp(bad, q1, 0.5)
    assert np.array_equal(bad[:-5], q0[:-5])  # nothing written back


def test_docstring_examples_run():
    # The examples in help(quat_core.slerp) and friends are part of the documentation:
    # they must stay true.
    import doctest

    import quat_core
    from quat_core import euler, formulas, interpolation, quat, rbt

    for module in (quat_core, quat, formulas, rbt, euler, interpolation):
        result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
        assert result.failed == 0, module.__name__
