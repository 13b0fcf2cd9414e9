"""The motion callback: modes, inversion rules, scales and the contract's edge cases.

Expected results are built independently, from 4x4 matrices with numpy
(``A M A^-1 O``) and scipy rotations, not from ``rbt.do_m_to_o_wrt_a``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from quat_core import arcball as B
from quat_core import motion as Mo
from quat_core import projection as P
from quat_core import quat as Q
from quat_core import rbt as R
from quat_core.errors import NotUnitError, OutOfRangeError
from tests.quat_strategies import same_rbt, same_rotation, to_scipy, units

W, H = 640, 480
SKY = R.RigTForm((0.0, 0.25, 4.0), Q.IDENTITY)
CUBE = R.RigTForm((-1.0, 0.0, 0.0), Q.make_z_rotation(20))

pixel = st.tuples(st.floats(0, W - 1), st.floats(0, H - 1))
buttons = st.sampled_from(Mo.BUTTONS)


def mat(a):
    """The 4x4 matrix of an RBT, built with scipy (independent of quat_core)."""
    m = np.eye(4)
    m[:3, :3] = to_scipy(a.r).as_matrix()
    m[:3, 3] = a.t
    return m


def expected_aux(mode, target, eye):
    """The contract's table, written out by hand as matrices."""
    if mode == "arcball_on_object":  # transFact(target) linFact(eye)
        a = np.eye(4)
        a[:3, :3] = to_scipy(eye.r).as_matrix()
        a[:3, 3] = target.t
        return a
    if mode == "arcball_on_world":  # linFact(eye)
        a = np.eye(4)
        a[:3, :3] = to_scipy(eye.r).as_matrix()
        return a
    return mat(eye)  # ego


# A target in front of the sky camera, an arbitrary eye rotation for the world mode.
fronts = st.tuples(st.floats(-2, 2), st.floats(-2, 2), st.floats(-3, 2))


@settings(max_examples=40)
@given(st.sampled_from(list(Mo.MODES)), buttons, pixel, pixel, fronts, units, st.booleans())
def test_motion_is_a_m_a_inverse_o_with_the_tables_aux_frame(mode, button, p0, p1, t, r, ball):
    eye = SKY
    target = eye if mode == "ego" else R.RigTForm(t, r)
    res = Mo.motion(W, H, eye, target, mode, button, p0, p1, arcball=ball)
    a = expected_aux(mode, target, eye)
    assert np.allclose(mat(res.a), a, atol=1e-9)
    expected = a @ mat(res.m) @ np.linalg.inv(a) @ mat(target)
    assert np.allclose(mat(res.result), expected, atol=1e-9)


@given(st.sampled_from(list(Mo.MODES)), pixel, pixel)
def test_arcball_off_rotation_is_x_of_minus_dy_times_y_of_dx(mode, p0, p1):
    res = Mo.motion(W, H, SKY, SKY if mode == "ego" else CUBE, mode, "left", p0, p1, arcball=False)
    dx, dy = p1[0] - p0[0], -(p1[1] - p0[1])  # GL y is up
    m = Rotation.from_euler("x", -dy, degrees=True) * Rotation.from_euler("y", dx, degrees=True)
    if Mo.MODES[mode].invert_rotation:
        m = m.inv()
    assert same_rotation(res.m.r, np.roll(m.as_quat(), 1), tol=1e-9)
    assert res.arcball is None


def test_mouse_rotation_is_one_degree_per_pixel():
    assert to_scipy(Mo.mouse_rotation(1, 0)).magnitude() == pytest.approx(math.radians(1))
    assert to_scipy(Mo.mouse_rotation(0, -7)).as_rotvec() == pytest.approx([math.radians(7), 0, 0])


@given(pixel, pixel)
def test_arcball_on_object_uses_the_arcball_quaternion_uninverted(p0, p1):
    res = Mo.motion(W, H, SKY, CUBE, "arcball_on_object", "left", p0, p1)
    alone = B.arcball(W, H, SKY, CUBE.t, p0, p1)
    assert np.allclose(res.m.r, alone.quat, atol=1e-12) and res.m.t == (0.0, 0.0, 0.0)
    assert res.arcball.center_px == pytest.approx(alone.center_px)


@given(pixel, pixel)
def test_arcball_on_world_inverts_the_rotation(p0, p1):
    res = Mo.motion(W, H, SKY, SKY, "arcball_on_world", "left", p0, p1)
    alone = B.arcball(W, H, SKY, (0.0, 0.0, 0.0), p0, p1)
    assert same_rotation(Q.multiply(res.m.r, alone.quat), Q.IDENTITY)


@pytest.mark.parametrize("mode, rotation_inverted, translation_inverted", [
    ("arcball_on_object", False, False),
    ("arcball_on_world", True, True),
    ("ego", True, False),
])
def test_inversion_rules_follow_the_table(mode, rotation_inverted, translation_inverted):
    target = SKY if mode != "arcball_on_object" else CUBE
    p0, p1 = (300, 200), (340, 170)
    left = Mo.motion(W, H, SKY, target, mode, "left", p0, p1, arcball=False)
    raw = Mo.mouse_rotation(40, 30)
    assert same_rotation(left.m.r, Q.inverse(raw) if rotation_inverted else raw)
    right = Mo.motion(W, H, SKY, target, mode, "right", p0, p1, arcball=False)
    sign = -1.0 if translation_inverted else 1.0
    assert right.m.t == pytest.approx((sign * 40 * 0.01, sign * 30 * 0.01, 0.0))
    middle = Mo.motion(W, H, SKY, target, mode, "middle", p0, p1, arcball=False)
    assert middle.m.t == pytest.approx((0.0, 0.0, -sign * 30 * 0.01))
    assert right.m.r == Q.IDENTITY and middle.m.r == Q.IDENTITY


def test_mouse_up_is_positive_dy():
    res = Mo.motion(W, H, SKY, CUBE, "arcball_on_object", "right", (100, 100), (100, 90), arcball=False)
    assert res.m.t == pytest.approx((0.0, 0.1, 0.0))


@settings(max_examples=40)
@given(pixel, pixel, fronts)
def test_right_drag_keeps_the_object_under_the_mouse(p0, p1, t):
    # With the arcball's scale, the cube's origin moves on screen exactly as the mouse did.
    cube = R.RigTForm(t, Q.make_y_rotation(30))
    res = Mo.motion(W, H, SKY, cube, "arcball_on_object", "right", p0, p1)
    proj = P.make_projection(P.course_fovy(W, H), W / H)

    def on_screen(c):
        e = np.linalg.inv(mat(SKY)) @ np.array([*c.t, 1.0])
        return np.array(P.from_gl(P.screen_space_coord(e[:3], proj, W, H), H))

    assert np.allclose(on_screen(res.result) - on_screen(cube), np.subtract(p1, p0), atol=1e-6)


def test_arcball_scale_is_screen_to_eye_scale_at_the_centre_depth():
    res = Mo.motion(W, H, SKY, CUBE, "arcball_on_object", "middle", (0, 0), (0, 10))
    z = CUBE.t[2] - SKY.t[2]
    assert res.translation_scale == pytest.approx(-z * math.tan(math.radians(30)) * 2 / H)
    assert res.arcball is not None  # in use for every button
    assert res.m.t == pytest.approx((0.0, 0.0, 10 * res.translation_scale))


@pytest.mark.parametrize("mode", ["ego", "arcball_on_object"])
def test_without_the_arcball_the_scale_is_one_hundredth(mode):
    target = SKY if mode == "ego" else CUBE
    res = Mo.motion(W, H, SKY, target, mode, "right", (0, 0), (5, 0), arcball=(mode == "ego"))
    # (ego has no arcball, so arcball=True changes nothing there)
    assert res.translation_scale == 0.01 and res.m.t == pytest.approx((0.05, 0.0, 0.0))


def test_given_translation_scale_wins():
    res = Mo.motion(W, H, SKY, SKY, "ego", "right", (0, 0), (5, 0), translation_scale=0.02)
    assert res.translation_scale == 0.02 and res.m.t == pytest.approx((0.1, 0.0, 0.0))
    res = Mo.motion(W, H, SKY, CUBE, "arcball_on_object", "right", (0, 0), (5, 0), translation_scale=0.5)
    assert res.translation_scale == 0.5 and res.arcball is not None


def test_centre_behind_the_eye_gives_no_rotation_and_no_arcball():
    behind = R.RigTForm((0.0, 0.0, 6.0), Q.IDENTITY)
    res = Mo.motion(W, H, SKY, behind, "arcball_on_object", "left", (100, 100), (300, 200))
    assert res.m.r == Q.IDENTITY and res.result == behind
    assert res.arcball is None and res.translation_scale == 0.01
    # With the arcball off, the same drag does rotate.
    off = Mo.motion(W, H, SKY, behind, "arcball_on_object", "left", (100, 100), (300, 200), arcball=False)
    assert not same_rotation(off.m.r, Q.IDENTITY)


def test_arcball_on_world_rotation_keeps_the_world_origin_in_place_on_screen():
    sky = R.RigTForm((1.0, 2.0, 5.0), Q.normalize((0.9, 0.1, -0.3, 0.05)))
    res = Mo.motion(W, H, sky, sky, "arcball_on_world", "left", (100, 300), (400, 100))
    before = np.linalg.inv(mat(sky)) @ [0, 0, 0, 1.0]
    after = np.linalg.inv(mat(res.result)) @ [0, 0, 0, 1.0]
    assert np.allclose(before, after, atol=1e-9)
    assert not same_rotation(res.result.r, sky.r)


def test_arcball_on_object_rotation_keeps_the_object_origin():
    res = Mo.motion(W, H, SKY, CUBE, "arcball_on_object", "left", (100, 300), (400, 100))
    assert res.result.t == pytest.approx(CUBE.t)


def run_drag(eye, target, mode, points, ball=True, moves_eye=False):
    for a, b in zip(points, points[1:]):
        res = Mo.motion(W, H, eye, target, mode, "left", a, b, arcball=ball)
        target = res.result
        if moves_eye:
            eye = target
    return target


loops = st.lists(st.tuples(st.floats(-100, 740), st.floats(-100, 580)), min_size=2, max_size=10)


@settings(max_examples=30)
@given(loops)
def test_arcball_closed_loop_returns_the_object_to_its_start(points):
    end = run_drag(SKY, CUBE, "arcball_on_object", points + [points[0]])
    assert same_rbt(end, CUBE, tol=1e-8)


@settings(max_examples=30)
@given(loops)
def test_arcball_closed_loop_returns_the_sky_camera_to_its_start(points):
    # The eye moves at each event, yet the world origin stays put on screen, so
    # the events still share their sphere points and the loop closes.
    end = run_drag(SKY, SKY, "arcball_on_world", points + [points[0]], moves_eye=True)
    assert same_rbt(end, SKY, tol=1e-8)


def test_mouse_rotation_closed_loop_does_not_return_to_start():
    # Without the arcball, a square drag leaves a net turn (rotations do not commute).
    square = [(300, 200), (400, 200), (400, 300), (300, 300), (300, 200)]
    end = run_drag(SKY, CUBE, "arcball_on_object", square, ball=False)
    assert to_scipy(Q.multiply(end.r, Q.inverse(CUBE.r))).magnitude() > math.radians(1)


def test_ego_accepts_the_eye_with_its_quaternion_negated():
    flipped = R.RigTForm(SKY.t, tuple(-c for c in SKY.r))
    res = Mo.motion(W, H, SKY, flipped, "ego", "left", (0, 0), (10, 0))
    assert res.arcball is None


@pytest.mark.parametrize("target", [
    R.RigTForm((0.0, 0.25, 4.0 + 1e-8), Q.IDENTITY),
    R.RigTForm((0.0, 0.25, 4.0), Q.make_y_rotation(0.001)),
    CUBE,
])
def test_ego_with_a_target_that_is_not_the_eye_is_refused(target):
    with pytest.raises(OutOfRangeError, match="ego motion"):
        Mo.motion(W, H, SKY, target, "ego", "left", (0, 0), (10, 0))


@pytest.mark.parametrize("field, value, match", [
    ("mode", "orbit", "mode must be one of"),
    ("mode", None, "mode must be one of"),
    ("button", "LEFT", "button must be one of"),
    ("width", 0, "whole number of pixels"),
    ("height", -3, "whole number of pixels"),
    ("fovy_deg", 180.0, "between 0 and 180"),
    ("arcball", "yes", "arcball must be true or false"),
])
def test_bad_parameters_are_refused_with_a_message(field, value, match):
    kw = dict(width=W, height=H, eye=SKY, target=CUBE, mode="arcball_on_object", button="left",
              from_px=(0, 0), to_px=(1, 1))
    kw[field] = value
    with pytest.raises(OutOfRangeError, match=match):
        Mo.motion(**kw)


def test_non_unit_frames_are_refused():
    with pytest.raises(NotUnitError):
        Mo.motion(W, H, SKY, ((0, 0, 0), (1, 1, 0, 0)), "arcball_on_object", "left", (0, 0), (1, 1))


def test_modes_table_is_the_contracts():
    assert set(Mo.MODES) == {"arcball_on_object", "arcball_on_world", "ego"}
    assert Mo.MODES["ego"].center is None
    inverted = {name: (m.invert_rotation, m.invert_translation) for name, m in Mo.MODES.items()}
    assert inverted == {"arcball_on_object": (False, False), "arcball_on_world": (True, True),
                        "ego": (True, False)}
