"""The arcball: sphere points, the quaternion [0, v1][0, -v0], and whole drags."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quat_core import arcball as B
from quat_core import quat as Q
from quat_core import rbt as R
from quat_core.errors import NotUnitError, ZeroNormError
from tests.quat_strategies import angle_between, same_rotation, to_scipy

pixel = st.floats(-2000.0, 2000.0, allow_nan=False)
pixels = st.tuples(pixel, pixel)
radii = st.floats(1.0, 500.0)


def unit3(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


unit_vectors = st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)).filter(
    lambda v: np.linalg.norm(v) > 0.1).map(lambda v: tuple(unit3(v)))

EYE = R.RigTForm((0.0, 0.25, 4.0), Q.IDENTITY)  # the default sky camera


# ---------------------------------------------------------------- sphere points

@given(pixels, pixels, radii)
def test_sphere_point_is_a_unit_vector(p, c, r):
    v = B.sphere_point(p, c, r)
    assert np.linalg.norm(v) == pytest.approx(1.0, abs=1e-12)


@given(pixels, radii, st.floats(0.0, 0.999), st.floats(0.0, 2 * math.pi))
def test_sphere_point_inside_the_disc_lies_on_the_front_of_the_ball(c, r, frac, phi):
    d = frac * r
    p = (c[0] + d * math.cos(phi), c[1] + d * math.sin(phi))
    v = B.sphere_point(p, c, r)
    dx, dy = p[0] - c[0], p[1] - c[1]
    # The unnormalized point (dx, dy, z) lies on the sphere of radius r.
    assert v[0] * r == pytest.approx(dx, abs=1e-6) and v[1] * r == pytest.approx(dy, abs=1e-6)
    assert v[2] >= 0.0
    assert v[2] == pytest.approx(math.sqrt(max(0.0, 1.0 - (dx * dx + dy * dy) / (r * r))), abs=1e-6)


@given(pixels, radii, st.floats(1.001, 20.0), st.floats(0.0, 2 * math.pi))
def test_sphere_point_outside_the_disc_goes_to_the_silhouette(c, r, k, phi):
    d = k * r
    p = (c[0] + d * math.cos(phi), c[1] + d * math.sin(phi))
    v = B.sphere_point(p, c, r)
    assert v[2] == 0.0
    assert v[0] == pytest.approx(math.cos(phi), abs=1e-6) and v[1] == pytest.approx(math.sin(phi), abs=1e-6)


def test_sphere_point_under_the_centre_points_at_the_viewer():
    assert B.sphere_point((10.0, 20.0), (10.0, 20.0), 50.0) == (0.0, 0.0, 1.0)


def test_sphere_point_needs_a_positive_radius():
    with pytest.raises(ZeroNormError):
        B.sphere_point((1.0, 1.0), (0.0, 0.0), 0.0)


# ---------------------------------------------------------------- the quaternion

@given(unit_vectors, unit_vectors)
def test_arcball_quat_is_the_product_of_two_pure_quaternions(v0, v1):
    expected = Q.multiply((0.0, *v1), (0.0, *(-c for c in v0)))
    assert np.allclose(B.arcball_quat(v0, v1), expected, atol=1e-12)


@given(unit_vectors, unit_vectors)
def test_arcball_rotation_angle_is_twice_the_angle_between_sphere_points(v0, v1):
    q = B.arcball_quat(v0, v1)
    assert Q.norm(q) == pytest.approx(1.0, abs=1e-9)
    theta = math.atan2(np.linalg.norm(np.cross(v0, v1)), np.dot(v0, v1))
    twice = 2.0 * theta  # in [0, 2 pi]; scipy reports the short way, in [0, pi]
    assert to_scipy(q).magnitude() == pytest.approx(min(twice, 2 * math.pi - twice), abs=1e-6)


@given(unit_vectors, unit_vectors)
def test_arcball_rotation_maps_v0_to_its_mirror_image_across_v1(v0, v1):
    # A turn by 2 theta in the v0-v1 plane takes v0 past v1 to 2 (v0.v1) v1 - v0.
    q = B.arcball_quat(v0, v1)
    v0, v1 = np.asarray(v0), np.asarray(v1)
    assert np.allclose(to_scipy(q).apply(v0), 2 * np.dot(v0, v1) * v1 - v0, atol=1e-9)


@given(unit_vectors)
def test_arcball_quat_of_no_movement_is_the_identity(v):
    assert same_rotation(B.arcball_quat(v, v), Q.IDENTITY, tol=1e-12)


# ---------------------------------------------------------------- the /arcball endpoint

def test_screen_radius_is_a_quarter_of_the_smaller_side_and_at_least_one_pixel():
    assert B.screen_radius(640, 480) == 120.0
    assert B.screen_radius(480, 640) == 120.0
    assert B.screen_radius(3, 2) == 1.0


def test_centre_on_the_view_axis_is_at_the_window_centre_in_top_left_pixels():
    res = B.arcball(640, 480, EYE, (0.0, 0.25, 0.0), (100, 100), (100, 100))
    assert res.center_px == pytest.approx((319.5, 239.5))
    assert res.radius_px == 120.0


def test_centre_px_is_in_top_left_coordinates():
    # A centre above the view axis appears above the window's centre: smaller top-left y.
    res = B.arcball(640, 480, EYE, (1.0, 1.25, 0.0), (0, 0), (0, 0))
    assert res.center_px[0] > 319.5 and res.center_px[1] < 239.5


def test_drag_right_from_the_centre_turns_the_front_of_the_ball_right():
    # Turning about +y (eye coordinates) carries the front point +z towards +x.
    res = B.arcball(640, 480, EYE, (0.0, 0.25, 0.0), (319.5, 239.5), (379.5, 239.5))
    front = to_scipy(res.quat).apply([0.0, 0.0, 1.0])
    assert front[0] > 0.1 and abs(front[1]) < 1e-12
    axis = to_scipy(res.quat).as_rotvec()
    assert axis[1] > 0 and abs(axis[0]) < 1e-12 and abs(axis[2]) < 1e-12


def test_drag_up_on_screen_turns_the_front_of_the_ball_up():
    # Browser y decreases upwards; in eye coordinates y is up.
    res = B.arcball(640, 480, EYE, (0.0, 0.25, 0.0), (319.5, 239.5), (319.5, 200.0))
    assert to_scipy(res.quat).apply([0.0, 0.0, 1.0])[1] > 0.1


@pytest.mark.parametrize("center", [(0.0, 0.25, 4.0), (0.0, 0.25, 9.0), (3.0, -2.0, 4.0 + 1e-12)])
def test_centre_behind_or_level_with_the_eye_gives_the_identity(center):
    res = B.arcball(640, 480, EYE, center, (10, 10), (300, 200))
    assert res.quat == Q.IDENTITY
    assert res.center_px is None and res.v0 is None and res.v1 is None
    assert res.radius_px == 120.0


def test_arcball_in_a_turned_eye_works_in_eye_coordinates():
    # The same picture from an eye turned 90 degrees about y gives the same eye-space rotation.
    turned = R.RigTForm((4.0, 0.25, 0.0), Q.make_y_rotation(90))
    a = B.arcball(640, 480, EYE, (0.0, 0.25, 0.0), (300, 250), (400, 150))
    b = B.arcball(640, 480, turned, (0.0, 0.25, 0.0), (300, 250), (400, 150))
    assert np.allclose(a.quat, b.quat, atol=1e-12) and a.center_px == pytest.approx(b.center_px)


def test_arcball_rejects_a_non_unit_eye():
    with pytest.raises(NotUnitError):
        B.arcball(640, 480, ((0, 0, 4), (2, 0, 0, 0)), (0, 0, 0), (0, 0), (1, 1))


# ---------------------------------------------------------------- whole drags

def drag(points, w=640, h=480, eye=EYE, center=(0.0, 0.25, 0.0)):
    """Compose the rotations of a drag through ``points``, one motion event per step."""
    total = Q.IDENTITY
    for a, b in zip(points, points[1:]):
        total = Q.multiply(B.arcball(w, h, eye, center, a, b).quat, total)
    return total


# Pixels anywhere in (and well outside) the 640x480 window: inside and outside the disc.
window_points = st.tuples(st.floats(-200, 840), st.floats(-200, 680))


@settings(max_examples=50)
@given(st.lists(window_points, min_size=2, max_size=12))
def test_arcball_closed_loop_returns_to_start(points):
    # Successive events share their sphere points, so the product telescopes to
    # [0, v0][0, -v0] = identity (up to sign) -- inside the disc, outside it, or both.
    loop = points + [points[0]]
    assert same_rotation(drag(loop), Q.IDENTITY, tol=1e-9)


@settings(max_examples=50)
@given(window_points, window_points, st.lists(window_points, max_size=8),
       st.lists(window_points, max_size=8))
def test_arcball_drag_depends_only_on_its_endpoints(start, end, via1, via2):
    a = drag([start, *via1, end])
    b = drag([start, *via2, end])
    assert angle_between(a, b) < 1e-7


def test_arcball_drag_through_the_silhouette_is_continuous():
    # Crossing the disc's rim moves the sphere point only a little.
    c = (319.5, 239.5)
    inside = B.sphere_point((c[0] + 119.999, c[1]), c, 120.0)
    outside = B.sphere_point((c[0] + 120.001, c[1]), c, 120.0)
    assert np.linalg.norm(np.subtract(inside, outside)) < 1e-2
