"""quat_core.rbt: rigid body transforms T(t) R(r), checked against their 4x4 matrices."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from quat_core import quat as Q
from quat_core import rbt as B
from quat_core.errors import NotRotationError, NotUnitError, ShapeError

from .quat_strategies import close, cvec4, same_rbt, same_rotation, unit_alpha, units, vec3

FAST = settings(max_examples=150, deadline=None)

rbts = st.builds(B.RigTForm, vec3, units)


def M(a):
    return np.array(B.to_matrix(a))


# ---------------------------------------------------------------- algebra vs 4x4 matrices

@FAST
@given(rbts)
def test_to_matrix_is_translation_times_rotation(a):
    t = np.eye(4)
    t[:3, 3] = a.t
    assert close(M(a), t @ np.array(Q.to_matrix(a.r)), 1e-12)


@FAST
@given(rbts, rbts)
def test_product_is_the_matrix_product(a, b):
    assert close(M(B.multiply(a, b)), M(a) @ M(b), 1e-9)


@FAST
@given(rbts, rbts, rbts)
def test_product_is_associative(a, b, c):
    assert same_rbt(B.multiply(B.multiply(a, b), c), B.multiply(a, B.multiply(b, c)), 1e-9)


@FAST
@given(rbts)
def test_inverse_is_the_matrix_inverse(a):
    assert close(M(B.inverse(a)), np.linalg.inv(M(a)), 1e-9)
    assert same_rbt(B.multiply(a, B.inverse(a)), B.IDENTITY, 1e-9)


@FAST
@given(rbts, cvec4)
def test_apply_is_the_matrix_times_the_cvec4(a, c):
    assert close(B.apply(a, c), M(a) @ np.array(c), 1e-9)


def test_apply_moves_points_but_only_turns_vectors():
    a = B.RigTForm((1.0, 2.0, 3.0), Q.make_z_rotation(90))
    assert close(B.apply(a, (1.0, 0.0, 0.0, 1.0)), (1.0, 3.0, 3.0, 1.0), 1e-12)
    assert close(B.apply(a, (1.0, 0.0, 0.0, 0.0)), (0.0, 1.0, 0.0, 0.0), 1e-12)


@FAST
@given(rbts)
def test_from_matrix_inverts_to_matrix(a):
    back = B.from_matrix(M(a).tolist())
    assert same_rbt(back, a, 1e-9)
    assert back.r[0] >= 0


@FAST
@given(rbts)
def test_trans_fact_times_lin_fact_is_the_rbt(a):
    assert same_rbt(B.multiply(B.trans_fact(a), B.lin_fact(a)), a, 1e-12)
    assert close(M(B.trans_fact(a))[:3, :3], np.eye(3), 0)
    assert close(M(B.lin_fact(a))[:3, 3], np.zeros(3), 0)


@FAST
@given(rbts, rbts)
def test_mixed_frame_has_the_origin_of_o_and_the_axes_of_e(o, e):
    f = B.mixed_frame(o, e)
    assert same_rbt(f, B.multiply(B.trans_fact(o), B.lin_fact(e)), 1e-12)
    assert close(M(f)[:3, 3], M(o)[:3, 3], 1e-12)
    assert close(M(f)[:3, :3], M(e)[:3, :3], 1e-12)


@FAST
@given(rbts, rbts, rbts)
def test_do_m_to_o_wrt_a_is_a_m_a_inverse_o(m, o, a):
    expected = M(a) @ M(m) @ np.linalg.inv(M(a)) @ M(o)
    assert close(M(B.do_m_to_o_wrt_a(m, o, a)), expected, 1e-8)


def test_rotation_wrt_own_frame_keeps_the_origin_but_wrt_world_swings_it():
    o = B.RigTForm((2.0, 0.0, 0.0), Q.IDENTITY)
    spin = B.RigTForm((0.0, 0.0, 0.0), Q.make_z_rotation(90))
    in_place = B.do_m_to_o_wrt_a(spin, o, B.mixed_frame(o, B.IDENTITY))
    about_world = B.do_m_to_o_wrt_a(spin, o, B.IDENTITY)
    assert close(in_place.t, (2.0, 0.0, 0.0), 1e-12)
    assert close(about_world.t, (0.0, 2.0, 0.0), 1e-12)


# ---------------------------------------------------------------- interpolation

@FAST
@given(rbts, rbts)
def test_interpolate_hits_its_endpoints(a0, a1):
    assert same_rbt(B.interpolate(a0, a1, 0.0), a0, 1e-12)
    assert same_rbt(B.interpolate(a0, a1, 1.0), a1, 1e-9)


@FAST
@given(rbts, rbts, rbts, unit_alpha)
def test_rbt_interpolation_is_left_invariant(a0, a1, left, s):
    assume(abs(np.dot(a0.r, a1.r)) > 1e-6)
    moved = B.interpolate(B.multiply(left, a0), B.multiply(left, a1), s)
    assert same_rbt(moved, B.multiply(left, B.interpolate(a0, a1, s)), 1e-8)


def test_rbt_interpolation_is_not_right_invariant():
    # Turning about the object's own origin vs about a point one unit along its x axis:
    # lerp of t makes the second cut across the circle the origin should follow.
    a0, a1 = B.IDENTITY, B.RigTForm((0.0, 0.0, 0.0), Q.make_z_rotation(90))
    right = B.RigTForm((1.0, 0.0, 0.0), Q.IDENTITY)
    moved = B.interpolate(B.multiply(a0, right), B.multiply(a1, right), 0.5)
    plain = B.multiply(B.interpolate(a0, a1, 0.5), right)
    assert same_rotation(moved.r, plain.r, 1e-12)
    assert not close(moved.t, plain.t, 1e-3)
    assert close(plain.t, (np.sqrt(0.5), np.sqrt(0.5), 0.0), 1e-12)
    assert close(moved.t, (0.5, 0.5, 0.0), 1e-12)


# ---------------------------------------------------------------- Catmull-Rom

@FAST
@given(rbts, rbts, rbts, rbts)
def test_catmull_rom_hits_k1_at_0_and_k2_at_1(k0, k1, k2, k3):
    assert same_rbt(B.catmull_rom(k0, k1, k2, k3, 0.0), k1, 1e-9)
    assert same_rbt(B.catmull_rom(k0, k1, k2, k3, 1.0), k2, 1e-8)


@FAST
@given(vec3, vec3, st.floats(-40.0, 40.0), unit_alpha)
def test_catmull_rom_through_evenly_spaced_keys_moves_evenly(start, step, deg, s):
    # Keys equally spaced on a line and turning about one axis by equal steps:
    # the spline through them is the uniform motion itself.
    axis = (0.3, -0.4, 0.5)
    keys = [B.RigTForm(tuple(p + i * d for p, d in zip(start, step)), Q.from_axis_angle(axis, i * deg))
            for i in range(4)]
    got = B.catmull_rom(*keys, s)
    assert close(got.t, [p + (1 + s) * d for p, d in zip(start, step)], 1e-9)
    assert same_rotation(got.r, Q.from_axis_angle(axis, (1 + s) * deg), 1e-9)


def test_catmull_rom_of_equal_keys_stays_put():
    k = B.RigTForm((1.0, 2.0, 3.0), Q.make_x_rotation(33))
    for s in (0.0, 0.3, 0.7, 1.0):
        assert same_rbt(B.catmull_rom(k, k, k, k, s), k, 1e-12)


# ---------------------------------------------------------------- inputs, arrays, errors

@FAST
@given(st.lists(rbts, min_size=1, max_size=5), st.data())
def test_array_path_equals_single_path_element_wise(as_, data):
    n = len(as_)
    bs = data.draw(st.lists(rbts, min_size=n, max_size=n))
    cs = data.draw(st.lists(cvec4, min_size=n, max_size=n))
    s = data.draw(unit_alpha)

    def arr(items):
        return B.RigTForm(np.array([a.t for a in items]), np.array([a.r for a in items]))

    A, Bs = arr(as_), arr(bs)
    got = B.multiply(A, Bs)
    for i, (a, b) in enumerate(zip(as_, bs)):
        one = B.multiply(a, b)
        assert close(got.t[i], one.t, 1e-12) and close(got.r[i], one.r, 1e-12)
    assert close(B.apply(A, np.array(cs)), [B.apply(a, c) for a, c in zip(as_, cs)], 1e-12)
    assert close(B.to_matrix(A), [B.to_matrix(a) for a in as_], 1e-12)
    inv = B.inverse(A)
    assert close(inv.t, [B.inverse(a).t for a in as_], 1e-12)
    mid = B.interpolate(A, Bs, s)
    assert close(mid.r, [B.interpolate(a, b, s).r for a, b in zip(as_, bs)], 1e-12)
    back = B.from_matrix(B.to_matrix(A))
    assert close(back.r, [B.from_matrix(B.to_matrix(a)).r for a in as_], 1e-12)


def test_inputs_are_never_mutated():
    t = np.array([[1.0, 2.0, 3.0]])
    r = np.array([Q.make_y_rotation(20)])
    keep = t.copy(), r.copy()
    a = B.RigTForm(t, r)
    B.multiply(a, a), B.inverse(a), B.apply(a, np.array([[1.0, 1.0, 1.0, 1.0]]))
    B.interpolate(a, a, 0.5), B.catmull_rom(a, a, a, a, 0.5), B.do_m_to_o_wrt_a(a, a, a)
    assert np.array_equal(t, keep[0]) and np.array_equal(r, keep[1])


def test_single_rbts_come_back_as_tuples():
    a = B.multiply(B.RigTForm([1, 2, 3], [1, 0, 0, 0]), B.IDENTITY)
    assert isinstance(a, B.RigTForm) and type(a.t) is tuple and type(a.r) is tuple


def test_errors():
    with pytest.raises(NotUnitError):
        B.multiply(B.RigTForm((0, 0, 0), (2.0, 0, 0, 0)), B.IDENTITY)
    with pytest.raises(ShapeError):
        B.inverse(((1, 2), (1, 0, 0, 0)))
    with pytest.raises(ShapeError):
        B.inverse(42)
    with pytest.raises(NotRotationError):
        B.from_matrix([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [1, 0, 0, 1]])
    with pytest.raises(ShapeError):
        B.from_matrix([[1, 0, 0], [0, 1, 0], [0, 0, 1]])


def test_from_matrix_says_an_rbt_needs_a_4x4():
    """A 3x3 has no translation: the message must not offer 3x3 as an option."""
    with pytest.raises(ShapeError, match=r"must be 4x4, got 3 rows"):
        B.from_matrix([[1, 0, 0], [0, 1, 0], [0, 0, 1]])
