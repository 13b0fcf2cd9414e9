"""The course's projection, screen coordinates and eye units per pixel."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quat_core import projection as P
from quat_core.errors import NonFiniteError, OutOfRangeError, ShapeError

sizes = st.integers(1, 2000)
fovys = st.floats(5.0, 170.0)
depths = st.floats(-40.0, -0.05)


def glu_perspective(fovy_deg, aspect, near, far):
    """OpenGL's gluPerspective (positive near/far distances), written from its man page."""
    f = 1.0 / math.tan(math.radians(fovy_deg) / 2.0)
    return np.array([[f / aspect, 0, 0, 0],
                     [0, f, 0, 0],
                     [0, 0, (far + near) / (near - far), 2 * far * near / (near - far)],
                     [0, 0, -1, 0]])


def project(m, p):
    c = np.asarray(m) @ np.array([*p, 1.0])
    return c[:3] / c[3], c[3]


@given(fovys, st.floats(0.2, 5.0))
def test_make_projection_is_glu_perspective_with_depth_flipped(fovy, aspect):
    # The course passes near/far as negative z values; the only difference from
    # gluPerspective(fovy, aspect, 0.1, 50) is the sign of the depth row.
    course = np.array(P.make_projection(fovy, aspect))
    glu = glu_perspective(fovy, aspect, 0.1, 50.0)
    glu[2] *= -1.0
    assert np.allclose(course, glu, rtol=1e-12, atol=1e-12)


def test_near_plane_has_depth_plus_one_and_far_plane_minus_one():
    # Why the course renders with glDepthFunc(GL_GREATER) and glClearDepth(0).
    m = P.make_projection(60.0, 4 / 3)
    (_, _, z_near), w_near = project(m, (0.3, -0.2, P.Z_NEAR))
    (_, _, z_far), w_far = project(m, (5.0, 2.0, P.Z_FAR))
    assert z_near == pytest.approx(1.0, abs=1e-12)
    assert z_far == pytest.approx(-1.0, abs=1e-12)
    (_, _, z_mid), _ = project(m, (0.0, 0.0, -3.0))
    assert z_far < z_mid < z_near  # nearer is greater
    assert w_near == pytest.approx(0.1) and w_far == pytest.approx(50.0)  # w_clip = -z


@given(fovys, st.floats(0.2, 5.0), depths)
def test_frustum_edges_map_to_clip_plus_minus_one(fovy, aspect, z):
    m = P.make_projection(fovy, aspect)
    top = -z * math.tan(math.radians(fovy) / 2.0)
    (x, y, _), _ = project(m, (top * aspect, top, z))
    assert x == pytest.approx(1.0, abs=1e-9) and y == pytest.approx(1.0, abs=1e-9)
    (x, y, _), _ = project(m, (-top * aspect, -top, z))
    assert x == pytest.approx(-1.0, abs=1e-9) and y == pytest.approx(-1.0, abs=1e-9)


def test_course_fovy_is_60_for_landscape_and_square_windows():
    assert P.course_fovy(640, 480) == 60.0
    assert P.course_fovy(500, 500) == 60.0


@given(sizes, sizes)
def test_course_fovy_in_portrait_keeps_the_60_degree_horizontal_view(w, h):
    fovy = P.course_fovy(w, h)
    horizontal_half = math.degrees(math.atan(math.tan(math.radians(fovy) / 2.0) * w / h))
    if w >= h:
        assert fovy == 60.0
    else:
        assert fovy > 60.0
        assert horizontal_half == pytest.approx(30.0, abs=1e-9)


@given(sizes, sizes, depths)
def test_point_on_the_view_axis_projects_to_the_window_centre(w, h, z):
    m = P.make_projection(P.course_fovy(w, h), w / h)
    x, y = P.screen_space_coord((0.0, 0.0, z), m, w, h)
    assert x == pytest.approx((w - 1) / 2.0) and y == pytest.approx((h - 1) / 2.0)


def test_frustum_corner_projects_to_the_window_corner_edge():
    # clip x = 1 is the right edge of the last pixel: x_gl = width - 1/2.
    w, h, fovy = 640, 480, 60.0
    m = P.make_projection(fovy, w / h)
    z = -7.0
    top = -z * math.tan(math.radians(fovy / 2))
    x, y = P.screen_space_coord((top * w / h, top, z), m, w, h)
    assert x == pytest.approx(w - 0.5) and y == pytest.approx(h - 0.5)
    x, y = P.screen_space_coord((-top * w / h, -top, z), m, w, h)
    assert x == pytest.approx(-0.5) and y == pytest.approx(-0.5)


@settings(max_examples=60)
@given(sizes, sizes, fovys, st.floats(-5, 5), st.floats(-5, 5), depths,
       st.floats(-300, 300), st.floats(-300, 300))
def test_moving_a_point_by_scale_times_dx_moves_its_picture_dx_pixels(w, h, fovy, x, y, z, dx, dy):
    m = P.make_projection(fovy, w / h)
    s = P.screen_to_eye_scale(z, fovy, h)
    x0, y0 = P.screen_space_coord((x, y, z), m, w, h)
    x1, y1 = P.screen_space_coord((x + s * dx, y + s * dy, z), m, w, h)
    assert x1 - x0 == pytest.approx(dx, abs=1e-6 * (1 + abs(dx)))
    assert y1 - y0 == pytest.approx(dy, abs=1e-6 * (1 + abs(dy)))


def test_screen_to_eye_scale_grows_with_distance():
    near = P.screen_to_eye_scale(-1.0, 60.0, 480)
    far = P.screen_to_eye_scale(-4.0, 60.0, 480)
    assert far == pytest.approx(4.0 * near)
    # The window's height spans 2 |z| tan(fovy/2) eye units.
    assert near * 480 == pytest.approx(2.0 * math.tan(math.radians(30.0)))


@pytest.mark.parametrize("z", [0.0, 1e-9, -1e-9, 1.0, 5.0])
def test_points_not_in_front_of_the_eye_have_no_screen_position(z):
    m = P.make_projection(60.0, 1.0)
    with pytest.raises(OutOfRangeError, match="in front of the eye"):
        P.screen_space_coord((0.0, 0.0, z), m, 100, 100)
    with pytest.raises(OutOfRangeError, match="in front of the eye"):
        P.screen_to_eye_scale(z, 60.0, 100)


def test_a_point_just_past_eye_eps_is_in_front():
    m = P.make_projection(60.0, 1.0)
    assert P.screen_space_coord((0.0, 0.0, -2 * P.EYE_EPS), m, 101, 101) == pytest.approx((50.0, 50.0))
    assert P.screen_to_eye_scale(-2 * P.EYE_EPS, 60.0, 100) > 0


@given(st.floats(-1e4, 1e4), st.floats(-1e4, 1e4), sizes)
def test_to_gl_flips_y_and_from_gl_undoes_it(x, y, h):
    gx, gy = P.to_gl((x, y), h)
    assert gx == x and gy == pytest.approx(h - 1 - y)
    assert P.from_gl((gx, gy), h) == pytest.approx((x, y))


def test_top_left_pixel_is_the_top_row_in_gl():
    assert P.to_gl((0, 0), 480) == (0.0, 479.0)
    assert P.to_gl((0, 479), 480) == (0.0, 0.0)


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "640", None, float("nan"), float("inf")])
def test_window_sides_must_be_whole_numbers_of_at_least_one_pixel(bad):
    with pytest.raises(OutOfRangeError, match="whole number of pixels"):
        P.course_fovy(bad, 100)
    with pytest.raises(OutOfRangeError, match="whole number of pixels"):
        P.course_fovy(100, bad)


@pytest.mark.parametrize("fovy", [0.0, -10.0, 180.0, 200.0])
def test_fovy_must_lie_strictly_between_0_and_180(fovy):
    with pytest.raises(OutOfRangeError, match="between 0 and 180"):
        P.make_projection(fovy, 1.0)
    with pytest.raises(OutOfRangeError, match="between 0 and 180"):
        P.screen_to_eye_scale(-1.0, fovy, 100)


def test_non_finite_inputs_are_rejected():
    m = P.make_projection(60.0, 1.0)
    with pytest.raises(NonFiniteError):
        P.screen_space_coord((0.0, float("nan"), -1.0), m, 10, 10)
    with pytest.raises(NonFiniteError):
        P.make_projection(float("inf"), 1.0)
    with pytest.raises(OutOfRangeError, match="aspect"):
        P.make_projection(60.0, 0.0)


@pytest.mark.parametrize("bad", [None, [[1, 0, 0, 0]] * 3, [[1, 0, 0]] * 4])
def test_screen_space_coord_needs_a_4x4_projection(bad):
    with pytest.raises(ShapeError):
        P.screen_space_coord((0.0, 0.0, -1.0), bad, 10, 10)
