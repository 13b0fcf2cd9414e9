"""quat_core.keyframes against an independent implementation of the course's animator.

The oracle is written here from the formulas of the course (asst5/asst6), with scipy's
``Rotation`` and ``Slerp`` for the rotations: it shares no code with quat_core. scipy
gives rotations (q ~ -q); the sign of quat_core's quaternions is checked against the
same formulas spelled out in plain numpy (the course's ``cn`` makes the sign part of
the answer).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation, Slerp

from quat_core import keyframes as K
from quat_core.errors import NotUnitError, OutOfRangeError, ShapeError
from quat_core.rbt import RigTForm
from quat_core.euler import euler_lerp
from tests.quat_strategies import from_scipy, to_scipy, units, vec3

# ---------------------------------------------------------------- the oracle


def qmul(a, b):  # the book's product [w1 w2 - c1.c2, w1 c2 + w2 c1 + c1 x c2]
    w1, c1, w2, c2 = a[0], np.asarray(a[1:]), b[0], np.asarray(b[1:])
    return np.concatenate([[w1 * w2 - c1 @ c2], w1 * c2 + w2 * c1 + np.cross(c1, c2)])


def qinv(q):
    return np.concatenate([[q[0]], -np.asarray(q[1:])])  # unit q


def qpow(q, a):  # [cos(a phi), sin(a phi) axis], phi = atan2(|c|, w)
    c = np.asarray(q[1:])
    n = np.linalg.norm(c)
    if n == 0:
        return np.array([1.0, 0, 0, 0])
    phi = np.arctan2(n, q[0])
    return np.concatenate([[np.cos(a * phi)], np.sin(a * phi) * c / n])


def cn(q):
    return -np.asarray(q) if q[0] < 0 else np.asarray(q)


def slerp_course(q0, q1, a):  # pow(cn(q1 q0^-1), a) q0: the sign the course gets
    return qmul(qpow(cn(qmul(q1, qinv(q0))), a), q0)


def scipy_slerp(q0, q1, a):
    """The rotation of slerp by scipy (the short way; scipy picks its own sign)."""
    return Slerp([0.0, 1.0], to_scipy(np.array([q0, q1])))([a])[0]


def scipy_pow6(q2, q0):  # pow(cn(q2 q0^-1), 1/6) as a rotation: a sixth of the short turn
    return Rotation.from_rotvec((to_scipy(q2) * to_scipy(q0).inv()).as_rotvec() / 6.0)


def oracle(keyframes, t, method):
    """[[(t, q_rotation_by_scipy, q_with_course_sign)] per time]."""
    m = len(keyframes)
    out = []
    for s in t:
        i = min(int(np.floor(s)), m - 3)
        a = s - i
        row = []
        for j in range(len(keyframes[0])):
            c = [np.asarray(keyframes[i + o][j][0], float) for o in (-1, 0, 1, 2)]
            q = [np.asarray(keyframes[i + o][j][1], float) for o in (-1, 0, 1, 2)]
            if method == "linear":
                tt = (1 - a) * c[1] + a * c[2]
                rot = scipy_slerp(q[1], q[2], a)
                signed = slerp_course(q[1], q[2], a)
            else:
                d, e = c[1] + (c[2] - c[0]) / 6, c[2] - (c[3] - c[1]) / 6
                p = [c[1], d, e, c[2]]
                while len(p) > 1:  # de Casteljau
                    p = [(1 - a) * u + a * v for u, v in zip(p, p[1:])]
                tt = p[0]
                rq = [to_scipy(q[1]), scipy_pow6(q[2], q[0]) * to_scipy(q[1]),
                      scipy_pow6(q[3], q[1]).inv() * to_scipy(q[2]), to_scipy(q[2])]
                while len(rq) > 1:
                    rq = [Slerp([0, 1], Rotation.concatenate([u, v]))([a])[0] for u, v in zip(rq, rq[1:])]
                rot = rq[0]
                qd = qmul(qpow(cn(qmul(q[2], qinv(q[0]))), 1 / 6), q[1])
                qe = qmul(qinv(qpow(cn(qmul(q[3], qinv(q[1]))), 1 / 6)), q[2])
                s4 = [q[1], qd, qe, q[2]]
                while len(s4) > 1:
                    s4 = [slerp_course(u, v, a) for u, v in zip(s4, s4[1:])]
                signed = s4[0]
            row.append((tt, from_scipy(rot), signed))
        out.append(row)
    return out


# ---------------------------------------------------------------- strategies

#: Keyframes of 1 to 3 RBTs; consecutive rotations kept short of a half turn apart so that
#: the short way (cn) is well defined (at exactly 180 degrees either way is right).
def _keyframes(min_m=4, max_m=7):
    return st.integers(1, 3).flatmap(lambda n: st.lists(
        st.lists(st.tuples(vec3, units), min_size=n, max_size=n), min_size=min_m, max_size=max_m))


def _times(m, draw_fraction):
    return [1 + (m - 3) * f for f in draw_fraction]


fractions = st.lists(st.floats(0, 1, allow_nan=False), min_size=1, max_size=6)


def _away_from_half_turns(kf):
    for a, b in zip(kf, kf[1:]):
        for (_, p), (_, q) in zip(a, b):
            if abs(np.dot(p, q)) < 1e-3:
                return False
    for a, c in zip(kf, kf[2:]):  # pow(cn(q2 q0^-1)) of the Catmull-Rom control points
        for (_, p), (_, q) in zip(a, c):
            if abs(np.dot(p, q)) < 1e-3:
                return False
    return True


def _same_rotation(p, q, tol):
    return np.allclose(p, q, atol=tol) or np.allclose(p, -q, atol=tol)


# ---------------------------------------------------------------- agreement with the course


@pytest.mark.parametrize("method", ["linear", "catmull_rom"])
@settings(max_examples=60, deadline=None)
@given(kf=_keyframes(), f=fractions)
def test_sample_agrees_with_the_course_solution(method, kf, f):
    if not _away_from_half_turns(kf):
        return
    t = _times(len(kf), f)
    got = K.sample(kf, t, method)
    for row, want_row in zip(got, oracle(kf, t, method)):
        for a, (wt, wrot, wsigned) in zip(row, want_row):
            assert np.allclose(a.t, wt, atol=1e-6, rtol=1e-6)
            assert _same_rotation(np.array(a.r), wrot, 1e-6)  # scipy: the rotation
            assert np.allclose(a.r, wsigned, atol=1e-6)  # the course's formulas: the sign too


def test_sample_worked_example():
    """A cube moving along x while turning about z, 90 degrees per keyframe."""
    kf = [[RigTForm((float(j), 0.0, 0.0), tuple(from_scipy(Rotation.from_euler("z", 90 * j, degrees=True))))]
          for j in range(5)]
    lin = K.sample(kf, [1.5], "linear")[0][0]
    assert np.allclose(lin.t, [1.5, 0, 0])
    assert _same_rotation(np.array(lin.r), from_scipy(Rotation.from_euler("z", 135, degrees=True)), 1e-12)
    # Equally spaced, equal turns: Catmull-Rom is the same uniform motion.
    cr = K.sample(kf, [1.5, 2.25], "catmull_rom")
    assert np.allclose(cr[0][0].t, [1.5, 0, 0]) and np.allclose(cr[1][0].t, [2.25, 0, 0])
    assert _same_rotation(np.array(cr[1][0].r), from_scipy(Rotation.from_euler("z", 202.5, degrees=True)), 1e-12)


# ---------------------------------------------------------------- properties


@pytest.mark.parametrize("method", K.RIGID_METHODS)
@settings(max_examples=40, deadline=None)
@given(kf=_keyframes())
def test_sample_interpolates_the_keyframes_at_integer_times(method, kf):
    m = len(kf)
    got = K.sample(kf, list(range(1, m - 1)), method)
    for i, row in enumerate(got, start=1):
        for a, (t, r) in zip(row, kf[i]):
            assert np.allclose(a.t, t, atol=1e-9)
            # exactly the keyframe at alpha = 0; at t = m - 2 (alpha = 1) up to the sign, and
            # Euler angles give back the rotation but not the quaternion's sign
            if i < m - 2 and method != "euler_xyz":
                assert np.allclose(a.r, r, atol=1e-9)
            assert _same_rotation(np.array(a.r), np.array(r), 1e-9)


@pytest.mark.parametrize("method", K.RIGID_METHODS)
@settings(max_examples=40, deadline=None)
@given(kf=_keyframes(), f=fractions)
def test_sampled_rotations_are_unit(method, kf, f):
    for row in K.sample(kf, _times(len(kf), f), method):
        for a in row:
            assert abs(np.linalg.norm(a.r) - 1) < 1e-12


def _angular_velocity(q0, q1, h):
    """The rotation vector of q1 q0^-1 over h: the angular velocity between two samples."""
    return (to_scipy(q1) * to_scipy(q0).inv()).as_rotvec() / h


@settings(max_examples=40, deadline=None)
@given(kf=_keyframes(5, 7))
def test_catmull_rom_is_continuous_with_continuous_velocity(kf):
    """C1 at every interior keyframe: position, velocity and angular velocity agree from the
    segment before and the segment after (finite differences, h = 1e-6)."""
    if not _away_from_half_turns(kf):
        return
    h = 1e-6
    m = len(kf)
    for i in range(2, m - 2):
        before, at, after = K.sample(kf, [i - h, i, i + h], "catmull_rom")
        for j in range(len(kf[0])):
            b, c, a = before[j], at[j], after[j]
            scale = 1 + max(np.abs(np.asarray(k[j][0])).max() for k in kf)
            assert np.allclose(b.t, c.t, atol=1e-4 * scale) and np.allclose(a.t, c.t, atol=1e-4 * scale)
            v_left = (np.subtract(c.t, b.t)) / h
            v_right = (np.subtract(a.t, c.t)) / h
            assert np.allclose(v_left, v_right, atol=1e-3 * scale)
            w_left, w_right = _angular_velocity(b.r, c.r, h), _angular_velocity(c.r, a.r, h)
            assert np.allclose(w_left, w_right, atol=2e-3 * (1 + np.linalg.norm(w_left)))


def test_linear_velocity_jumps_at_a_keyframe_where_catmull_rom_does_not():
    """The reason for Catmull-Rom: linear interpolation turns a corner at each keyframe."""
    kf = [[((0.0, 0.0, 0.0), (1.0, 0, 0, 0))], [((1.0, 0.0, 0.0), (1.0, 0, 0, 0))],
          [((1.0, 1.0, 0.0), (1.0, 0, 0, 0))], [((0.0, 1.0, 0.0), (1.0, 0, 0, 0))],
          [((0.0, 0.0, 0.0), (1.0, 0, 0, 0))]]
    h = 1e-6
    for method, jumps in (("linear", True), ("catmull_rom", False)):
        b, c, a = (row[0].t for row in K.sample(kf, [2 - h, 2, 2 + h], method))
        jump = np.linalg.norm((np.subtract(a, c) - np.subtract(c, b)) / h)
        assert bool(jump > 0.5) == jumps, (method, jump)


# ---------------------------------------------------------------- the bad ideas


def test_euler_xyz_lerps_the_angles_of_each_segment():
    kf = [[((0.0, 0, 0), tuple(from_scipy(Rotation.from_euler("xyz", [10 * j, 20 * j, 5 * j], degrees=True))))]
          for j in range(4)]
    got = K.sample(kf, [1.25], "euler_xyz")[0][0]
    assert np.allclose(got.r, euler_lerp(kf[1][0][1], kf[2][0][1], 0.25), atol=1e-12)


def test_matrix_lerp_squashes_the_cube_and_rigid_methods_do_not():
    half = tuple(from_scipy(Rotation.from_euler("z", 180, degrees=True)))
    kf = [[((0.0, 0, 0), (1.0, 0, 0, 0))], [((0.0, 0, 0), (1.0, 0, 0, 0))],
          [((2.0, 0, 0), half)], [((2.0, 0, 0), half)]]
    m = K.matrices(kf, [1.5], "matrix_lerp")[0, 0]
    assert abs(np.linalg.det(m[:3, :3])) < 1e-12  # flattened to a segment
    assert np.allclose(m[:3, 3], [1, 0, 0]) and np.allclose(m[3], [0, 0, 0, 1])
    for method in K.RIGID_METHODS:
        r = K.matrices(kf, [1.5], method)[0, 0]
        assert np.allclose(r[:3, :3].T @ r[:3, :3], np.eye(3), atol=1e-12)
        assert np.isclose(np.linalg.det(r[:3, :3]), 1.0)


def test_matrices_of_a_rigid_method_are_its_frames():
    kf = [[((float(j), 0.5, -1.0), tuple(from_scipy(Rotation.from_euler("y", 40 * j, degrees=True))))]
          for j in range(4)]
    frame = K.sample(kf, [1.3], "catmull_rom")[0][0]
    m = K.matrices(kf, [1.3], "catmull_rom")[0, 0]
    assert np.allclose(m[:3, 3], frame.t)
    assert np.allclose(m[:3, :3], to_scipy(frame.r).as_matrix())


# ---------------------------------------------------------------- input errors


_K = [[((0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))]] * 4


@pytest.mark.parametrize("keyframes, t, error, words", [
    (_K[:3], [1], OutOfRangeError, "at least 4 keyframes"),
    (_K, [0.5], OutOfRangeError, "outside the playback [1, 2]"),
    (_K, [2.0001], OutOfRangeError, "outside the playback"),
    (_K[:3] + [[((0.0, 0.0, 0.0), (1.0, 0, 0, 0))] * 2], [1], ShapeError, "same number of RBTs"),
    (_K[:3] + [[((0.0, 0.0, 0.0), (2.0, 0, 0, 0))]], [1], NotUnitError, "keyframe 3, RBT 0"),
    (_K, [float("nan")], OutOfRangeError, "finite"),
])
def test_bad_input_is_refused_with_a_clear_message(keyframes, t, error, words):
    with pytest.raises(error, match=None) as info:
        K.sample(keyframes, t, "linear")
    assert words in str(info.value)


def test_unknown_method_and_the_non_rigid_one_are_refused_by_sample():
    with pytest.raises(OutOfRangeError):
        K.sample(_K, [1], "spline")
    with pytest.raises(OutOfRangeError, match="not rigid"):
        K.sample(_K, [1], "matrix_lerp")


def test_playback_times_run_from_the_second_keyframe_to_the_one_before_last():
    t = K.playback_times(6, 2000, 60)
    assert t[0] == 1 and t[-1] == 4 and len(t) == 3 * 120 + 1
    assert np.allclose(np.diff(t), 1 / 120)


def test_doctests():
    import doctest

    assert doctest.testmod(K).failed == 0
