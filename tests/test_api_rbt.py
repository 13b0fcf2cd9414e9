"""POST /rbt/*: rigid body transforms through HTTP, against 4x4 matrix algebra (scipy rotations)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fastapi.testclient import TestClient
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation, Slerp

from quat_core import rbt as R
from quatlab.app import create_app
from quatlab.settings import Settings
from tests.api_helpers import FUZZ, post, unit_quat, vec3

rbt = st.builds(lambda t, r: {"t": t, "r": r}, vec3, unit_quat)
cvec4 = st.builds(lambda v, w: v + [w], vec3, st.sampled_from([0.0, 1.0]))


@pytest.fixture(scope="module")
def api():
    with TestClient(create_app(Settings())) as c:
        yield c


def mat(a) -> np.ndarray:
    """T(t) R(r) as a 4x4 matrix, built with scipy (the oracle)."""
    m = np.eye(4)
    m[:3, :3] = Rotation.from_quat(a["r"], scalar_first=True).as_matrix()
    m[:3, 3] = a["t"]
    return m


def same(a, b, tol=1e-9):
    return np.allclose(mat(a), mat(b), atol=tol)


@FUZZ
@given(a=rbt, b=rbt)
def test_multiply_is_the_matrix_product(api, a, b):
    got = post(api, "/rbt/multiply", {"a": a, "b": b})
    assert np.allclose(mat(got), mat(a) @ mat(b), atol=1e-9)
    want = R.multiply((a["t"], a["r"]), (b["t"], b["r"]))
    assert got == {"t": list(want.t), "r": list(want.r)}


@FUZZ
@given(a=rbt)
def test_inverse_is_the_matrix_inverse(api, a):
    got = post(api, "/rbt/inverse", {"a": a})
    assert np.allclose(mat(got), np.linalg.inv(mat(a)), atol=1e-9)


@FUZZ
@given(a=rbt, v=cvec4)
def test_apply_is_matrix_times_vector(api, a, v):
    got = post(api, "/rbt/apply", {"a": a, "v": v})
    assert np.allclose(got, mat(a) @ np.asarray(v), atol=1e-9)
    assert got[3] == v[3]


@FUZZ
@given(a=rbt)
def test_to_matrix_and_back(api, a):
    m = post(api, "/rbt/to_matrix", {"a": a})
    assert np.allclose(m, mat(a), atol=1e-12)
    back = post(api, "/rbt/from_matrix", {"matrix": m})
    assert same(back, a) and back["r"][0] >= 0


@FUZZ
@given(o=rbt, e=rbt)
def test_mixed_frame_has_o_origin_and_e_axes(api, o, e):
    got = post(api, "/rbt/mixed_frame", {"o": o, "e": e})
    assert got["t"] == o["t"] and np.allclose(got["r"], e["r"], atol=1e-15)


@FUZZ
@given(m=rbt, o=rbt, a=rbt)
def test_do_m_to_o_wrt_a_is_a_m_a_inverse_o(api, m, o, a):
    got = post(api, "/rbt/do_m_to_o_wrt_a", {"m": m, "o": o, "a": a})
    assert np.allclose(mat(got), mat(a) @ mat(m) @ np.linalg.inv(mat(a)) @ mat(o), atol=1e-8)


@FUZZ
@given(a0=rbt, a1=rbt, alpha=st.floats(0, 1))
def test_interpolate_lerps_t_and_slerps_r(api, a0, a1, alpha):
    if abs(np.dot(a0["r"], a1["r"])) < 0.01:
        return  # near a half-turn transition the short way is a coin toss
    got = post(api, "/rbt/interpolate", {"a0": a0, "a1": a1, "alpha": alpha})
    assert np.allclose(got["t"], (1 - alpha) * np.asarray(a0["t"]) + alpha * np.asarray(a1["t"]), atol=1e-12)
    want = Slerp([0, 1], Rotation.from_quat([a0["r"], a1["r"]], scalar_first=True))([alpha])[0]
    assert np.allclose(Rotation.from_quat(got["r"], scalar_first=True).as_matrix(), want.as_matrix(), atol=1e-7)


def test_catmull_rom_passes_through_its_middle_keyframes(api):
    ks = [{"t": [i, i * i, 0], "r": list(Rotation.from_euler("y", 20 * i, degrees=True).as_quat(scalar_first=True))}
          for i in range(4)]
    body = dict(zip(("k0", "k1", "k2", "k3"), ks))
    assert same(post(api, "/rbt/catmull_rom", {**body, "alpha": 0}), ks[1])
    assert same(post(api, "/rbt/catmull_rom", {**body, "alpha": 1}), ks[2])
    mid = post(api, "/rbt/catmull_rom", {**body, "alpha": 0.5})
    # evenly spaced rotations about one axis: the curve is the slerp, halfway = 30 degrees
    assert math.isclose(Rotation.from_quat(mid["r"], scalar_first=True).as_euler("yxz", degrees=True)[0], 30,
                        abs_tol=1e-9)
    # t: the Bezier of 1, 1 + (4 - 0)/6, 4 - (9 - 1)/6, 4 at 1/2
    assert math.isclose(mid["t"][1], (1 + 3 * (1 + 4 / 6) + 3 * (4 - 8 / 6) + 4) / 8, abs_tol=1e-12)


def test_rbt_r_must_be_unit(api):
    r = api.post("/api/v1/rbt/inverse", json={"a": {"t": [0, 0, 0], "r": [2, 0, 0, 0]}})
    assert r.status_code == 422 and r.json()["detail"][0]["type"] == "not_unit"
    assert "a.r" in r.json()["detail"][0]["msg"]
