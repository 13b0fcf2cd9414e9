"""POST /quat/*: every endpoint through HTTP, against quat_core and independent oracles.

Oracles: scipy's Rotation (matrices, rotating vectors, axis-angle, Slerp) and
numpy-quaternion (the product, the inverse, powers, sign included).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import quaternion as npq
from fastapi.testclient import TestClient
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation, Slerp

from quat_core import quat as Q
from quatlab.app import create_app
from quatlab.settings import Settings
from tests.api_helpers import FUZZ, any_quat, post, unit_quat, vec3
from tests.quat_strategies import same_rotation

@pytest.fixture(scope="module")
def api():
    with TestClient(create_app(Settings())) as c:
        yield c


def rot(q):
    return Rotation.from_quat(q, scalar_first=True)


def npquat(q):
    return npq.quaternion(*q)


def as_list(q):
    return [q.w, q.x, q.y, q.z]


@FUZZ
@given(a=any_quat, b=any_quat)
def test_multiply_matches_numpy_quaternion_and_quat_core(api, a, b):
    got = post(api, "/quat/multiply", {"a": a, "b": b})
    assert np.allclose(got, as_list(npquat(a) * npquat(b)), atol=1e-12)
    assert got == list(Q.multiply(a, b))


@FUZZ
@given(a=unit_quat, b=unit_quat)
def test_multiply_composes_rotations_like_scipy(api, a, b):
    got = post(api, "/quat/multiply", {"a": a, "b": b})
    assert np.allclose(rot(got).as_matrix(), (rot(a) * rot(b)).as_matrix(), atol=1e-9)


@FUZZ
@given(q=any_quat)
def test_inverse_conjugate_norm_normalize_cn(api, q):
    assert np.allclose(post(api, "/quat/inverse", {"q": q}), as_list(npquat(q).inverse()), atol=1e-12)
    assert post(api, "/quat/conjugate", {"q": q}) == [q[0], -q[1], -q[2], -q[3]]
    assert math.isclose(post(api, "/quat/norm", {"q": q}), npquat(q).abs(), rel_tol=1e-12)
    assert np.allclose(post(api, "/quat/normalize", {"q": q}), as_list(npquat(q).normalized()), atol=1e-12)
    c = post(api, "/quat/cn", {"q": q})
    assert c == ([-x for x in q] if q[0] < 0 else q)


@FUZZ
@given(q=any_quat, v=vec3, w=st.sampled_from([0.0, 1.0]))
def test_apply_rotates_like_scipy_and_copies_w(api, q, v, w):
    got = post(api, "/quat/apply", {"q": q, "v": v + [w]})
    assert np.allclose(got[:3], rot(q).apply(v), atol=1e-9)
    assert got[3] == w


@pytest.mark.parametrize("axis", ["x", "y", "z"])
@pytest.mark.parametrize("deg", [-270.0, -30.0, 0.0, 45.0, 90.0, 180.0, 359.0])
def test_make_rotation_is_the_books_make_x_rotation(api, axis, deg):
    got = post(api, "/quat/make_rotation", {"axis": axis, "angle_deg": deg})
    h = math.radians(deg) / 2
    want = [math.cos(h), 0, 0, 0]
    want["xyz".index(axis) + 1] = math.sin(h)
    assert np.allclose(got, want, atol=1e-15)
    assert same_rotation(got, rot_to_list(Rotation.from_euler(axis, deg, degrees=True)))


def rot_to_list(r):
    return list(r.as_quat(scalar_first=True))


@FUZZ
@given(axis=vec3.filter(lambda v: sum(c * c for c in v) > 0.01), deg=st.floats(-720, 720))
def test_from_axis_angle_matches_scipy_rotvec(api, axis, deg):
    got = post(api, "/quat/from_axis_angle", {"axis": axis, "angle_deg": deg})
    k = np.asarray(axis) / np.linalg.norm(axis)
    assert same_rotation(got, rot_to_list(Rotation.from_rotvec(k * math.radians(deg))))


@FUZZ
@given(q=unit_quat)
def test_to_axis_angle_round_trips_and_matches_scipy(api, q):
    got = post(api, "/quat/to_axis_angle", {"q": q})
    assert 0 <= got["angle_deg"] <= 360
    if got["axis"] is None:
        assert q[1:] == [0, 0, 0]
        return
    back = Rotation.from_rotvec(np.asarray(got["axis"]) * math.radians(got["angle_deg"]))
    assert same_rotation(rot_to_list(back), q, 1e-8)
    assert math.isclose(math.radians(got["angle_deg"]) % (2 * math.pi),
                        rot(q).magnitude() if q[0] >= 0 else 2 * math.pi - rot(q).magnitude(), abs_tol=1e-8)


def test_to_axis_angle_axis_is_null_without_vector_part(api):
    assert post(api, "/quat/to_axis_angle", {"q": [1, 0, 0, 0]}) == {"axis": None, "angle_deg": 0.0}
    assert post(api, "/quat/to_axis_angle", {"q": [-1, 0, 0, 0]}) == {"axis": None, "angle_deg": 360.0}


@FUZZ
@given(q=any_quat)
def test_to_matrix_matches_scipy(api, q):
    m = np.asarray(post(api, "/quat/to_matrix", {"q": q}))
    assert m.shape == (4, 4)
    assert np.allclose(m[:3, :3], rot(q).as_matrix(), atol=1e-9)
    assert np.array_equal(m[3], [0, 0, 0, 1]) and np.array_equal(m[:3, 3], [0, 0, 0])


@FUZZ
@given(q=unit_quat, four=st.booleans())
def test_from_matrix_matches_scipy_with_w_nonnegative(api, q, four):
    m = rot(q).as_matrix()
    if four:
        m4 = np.eye(4)
        m4[:3, :3] = m
        m4[:3, 3] = [5, 6, 7]  # ignored
        m = m4
    got = post(api, "/quat/from_matrix", {"matrix": m.tolist()})
    assert got[0] >= 0
    assert same_rotation(got, q, 1e-8)


def test_from_matrix_half_turn_sign_rule(api):
    # 180 degrees about -y: w = 0, so the first non-zero of x, y, z is made positive.
    got = post(api, "/quat/from_matrix", {"matrix": Rotation.from_rotvec([0, -math.pi, 0]).as_matrix().tolist()})
    assert np.allclose(got, [0, 0, 1, 0], atol=1e-12)


@FUZZ
@given(q=unit_quat, alpha=st.floats(-3, 3))
def test_pow_matches_numpy_quaternion(api, q, alpha):
    if q[0] < 0 and q[1:] == [0, 0, 0] and alpha != int(alpha):  # [-1, 0, 0, 0]: no axis (the contract)
        r = api.post("/api/v1/quat/pow", json={"q": q, "alpha": alpha})
        assert r.status_code == 422 and r.json()["detail"][0]["type"] == "undefined_axis"
        return
    got = post(api, "/quat/pow", {"q": q, "alpha": alpha})
    assert np.allclose(got, as_list(npquat(q) ** alpha), atol=1e-9)


def test_pow_keeps_tiny_angles(api):
    # a 2e-8 rad turn: acos(w) would round it to 0, atan2 keeps it
    q = [math.cos(1e-8), math.sin(1e-8), 0, 0]
    got = post(api, "/quat/pow", {"q": q, "alpha": 0.5})
    assert math.isclose(got[1], math.sin(0.5e-8), rel_tol=1e-9)


@FUZZ
@given(q0=unit_quat, q1=unit_quat, alpha=st.floats(0, 1), method=st.sampled_from(["power", "formula"]))
def test_slerp_matches_scipy_and_the_books_sign(api, q0, q1, alpha, method):
    d = abs(np.dot(q0, q1))
    if d < 0.01:  # within about a degree of a half-turn transition: the short way is a coin toss
        return
    got = post(api, "/quat/slerp", {"q0": q0, "q1": q1, "alpha": alpha, "method": method})
    want = Slerp([0, 1], Rotation.from_quat([q0, q1], scalar_first=True))([alpha])[0]
    assert same_rotation(got, rot_to_list(want), 1e-7)
    # the book's form pow(cn(q1 q0^-1), alpha) q0, with numpy-quaternion
    t = npquat(q1) * npquat(q0).inverse()
    if t.w < 0:
        t = -t
    assert np.allclose(got, as_list(t ** alpha * npquat(q0)), atol=1e-7)


@FUZZ
@given(q0=unit_quat, q1=unit_quat, alpha=st.floats(0, 1), short_way=st.booleans())
def test_lerp_is_normalized_blend(api, q0, q1, alpha, short_way):
    a, b = np.asarray(q0), np.asarray(q1)
    if short_way and a @ b < 0:
        b = -b
    mix = (1 - alpha) * a + alpha * b
    if np.linalg.norm(mix) < 1e-3:
        return
    got = post(api, "/quat/lerp", {"q0": q0, "q1": q1, "alpha": alpha, "short_way": short_way})
    assert np.allclose(got, mix / np.linalg.norm(mix), atol=1e-9)


def test_lerp_short_way_defaults_to_true(api):
    q0, q1 = [1, 0, 0, 0], [-0.8, 0.6, 0, 0]
    assert post(api, "/quat/lerp", {"q0": q0, "q1": q1, "alpha": 0.5}) == \
        post(api, "/quat/lerp", {"q0": q0, "q1": q1, "alpha": 0.5, "short_way": True})


def test_blend_aligns_signs_with_the_first(api):
    a = [1, 0, 0, 0]
    b = rot_to_list(Rotation.from_euler("x", 60, degrees=True))
    neg_b = [-c for c in b]
    got = post(api, "/quat/blend", {"quats": [a, neg_b], "weights": [1, 1]})
    want = Slerp([0, 1], Rotation.from_quat([a, b], scalar_first=True))([0.5])[0]
    assert np.allclose(got, rot_to_list(want), atol=1e-12)
    assert got[0] > 0


def test_every_worked_example_in_the_docs_is_what_the_endpoint_answers(api):
    doc = api.get("/openapi.json").json()
    for path, item in doc["paths"].items():
        op = item.get("post")
        if not op or not path.startswith("/api/v1/quat/"):
            continue
        body = op["requestBody"]["content"]["application/json"]["schema"]
        ref = body["$ref"].split("/")[-1]
        example = doc["components"]["schemas"][ref]["examples"][0]
        reply = op["responses"]["200"]["content"]["application/json"]["example"]
        r = api.post(path, json=example)
        assert r.status_code == 200 and r.json() == reply, path
