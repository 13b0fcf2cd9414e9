"""POST /interpolate, /arcball, /motion and the /scene endpoints through HTTP."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fastapi.testclient import TestClient
from scipy.spatial.transform import Rotation, Slerp

from quat_core import arcball as A
from quat_core import interpolation as I
from quat_core import motion as M
from quat_core import scene as S
from quatlab.app import create_app
from quatlab.settings import Settings

V1 = "/api/v1"
VP = {"width": 640, "height": 480}
EYE = {"t": [0.0, 0.25, 4.0], "r": [1.0, 0.0, 0.0, 0.0]}
CUBE = {"t": [-1.0, 0.0, 0.0], "r": [1.0, 0.0, 0.0, 0.0]}


@pytest.fixture(scope="module")
def api():
    with TestClient(create_app(Settings())) as c:
        yield c


def ok(api, path, body):
    r = api.post(V1 + path, json=body)
    assert r.status_code == 200, r.text
    return r.json()


def q_of(rot):
    return list(rot.as_quat(scalar_first=True))


R0 = q_of(Rotation.from_euler("x", 10, degrees=True))
R1 = q_of(Rotation.from_euler("zy", [80, 70], degrees=True))


@pytest.mark.parametrize("method", ["matrix_lerp", "euler_xyz", "slerp", "lerp"])
def test_interpolate_matches_quat_core(api, method):
    res = ok(api, "/interpolate", {"r0": R0, "r1": R1, "alpha": 0.3, "method": method})["result"]
    want = I.interpolate(R0, R1, 0.3, method)
    assert res == {"matrix": [list(r) for r in want.matrix], "is_rotation": want.is_rotation, "det": want.det,
                   "orthogonality_error": want.orthogonality_error,
                   "quat": None if want.quat is None else list(want.quat)}


def test_interpolate_slerp_is_scipys_slerp_and_matrix_lerp_is_not_a_rotation(api):
    res = ok(api, "/interpolate", {"r0": R0, "r1": R1, "alpha": 0.4, "method": "slerp"})["result"]
    want = Slerp([0, 1], Rotation.from_quat([R0, R1], scalar_first=True))([0.4])[0]
    assert np.allclose(res["matrix"], want.as_matrix(), atol=1e-12) and res["is_rotation"]
    half_turn = q_of(Rotation.from_euler("z", 180, degrees=True))
    lerped = ok(api, "/interpolate", {"r0": [1, 0, 0, 0], "r1": half_turn, "alpha": 0.5,
                                      "method": "matrix_lerp"})["result"]
    assert lerped["is_rotation"] is False and lerped["quat"] is None
    assert np.allclose(lerped["matrix"], np.diag([0, 0, 1]), atol=1e-12) and abs(lerped["det"]) < 1e-12


def test_interpolate_left_right_invariance_of_slerp_and_not_of_euler(api):
    left = q_of(Rotation.from_euler("y", 50, degrees=True))
    right = q_of(Rotation.from_euler("x", -35, degrees=True))
    base = {"r0": R0, "r1": R1, "alpha": 0.5}
    for method, invariant in (("slerp", True), ("euler_xyz", False)):
        plain = ok(api, "/interpolate", {**base, "method": method})["result"]["matrix"]
        moved = ok(api, "/interpolate", {**base, "method": method, "left": left, "right": right})["result"]["matrix"]
        assert np.allclose(plain, moved, atol=1e-9) == invariant, method


def test_arcball_matches_quat_core_and_is_unit(api):
    body = {"viewport": VP, "eye": EYE, "center": [-1, 0, 0], "from": [200, 240], "to": [230, 200]}
    res = ok(api, "/arcball", body)
    want = A.arcball(640, 480, (EYE["t"], EYE["r"]), [-1, 0, 0], [200, 240], [230, 200])
    assert res["result"] == list(want.quat) and res["radius_px"] == want.radius_px == 120
    assert res["center_px"] == list(want.center_px)
    assert math.isclose(np.linalg.norm(res["result"]), 1, abs_tol=1e-12)
    # v0, v1 lie on the unit sphere and the rotation takes v0's direction towards v1's
    v0, v1 = np.asarray(res["v0"]), np.asarray(res["v1"])
    assert math.isclose(np.linalg.norm(v0), 1) and math.isclose(np.linalg.norm(v1), 1)
    turned = Rotation.from_quat(res["result"], scalar_first=True).apply(v0)
    assert turned @ v1 > v0 @ v1


def test_arcball_behind_the_eye_is_the_identity_with_nulls(api):
    body = {"viewport": VP, "eye": EYE, "center": [0, 0, 10], "from": [200, 240], "to": [230, 200]}
    res = ok(api, "/arcball", body)
    assert res["result"] == [1.0, 0.0, 0.0, 0.0]
    assert res["center_px"] is None and res["v0"] is None and res["v1"] is None


@pytest.mark.parametrize("mode", ["arcball_on_object", "arcball_on_world", "ego"])
@pytest.mark.parametrize("button", ["left", "right", "middle"])
@pytest.mark.parametrize("arcball", [True, False])
def test_motion_matches_quat_core(api, mode, button, arcball):
    target = EYE if mode == "ego" else CUBE
    body = {"viewport": VP, "eye": EYE, "target": target, "mode": mode, "button": button,
            "arcball": arcball, "from": [300, 200], "to": [320, 230]}
    res = ok(api, "/motion", body)
    want = M.motion(640, 480, (EYE["t"], EYE["r"]), (target["t"], target["r"]), mode, button,
                    [300, 200], [320, 230], arcball=arcball)
    assert res["result"] == {"t": list(want.result.t), "r": list(want.result.r)}
    assert res["m"] == {"t": list(want.m.t), "r": list(want.m.r)}
    assert res["a"] == {"t": list(want.a.t), "r": list(want.a.r)}
    assert res["translation_scale"] == want.translation_scale
    assert (res["arcball"] is None) == (want.arcball is None)


def test_motion_right_drag_moves_in_eye_x_by_the_given_scale(api):
    body = {"viewport": VP, "eye": EYE, "target": CUBE, "mode": "arcball_on_object", "button": "right",
            "from": [100, 100], "to": [110, 100], "translation_scale": 0.02}
    res = ok(api, "/motion", body)
    assert res["translation_scale"] == 0.02
    assert np.allclose(res["result"]["t"], [-1 + 10 * 0.02, 0, 0], atol=1e-12)
    assert res["result"]["r"] == CUBE["r"]


def test_scene_default_is_the_contracts(api):
    r = api.get(V1 + "/scene/default")
    assert r.status_code == 200
    state = r.json()["state"]
    assert state == S.state_to_dict(S.default_state())
    assert state["sky"]["t"] == [0, 0.25, 4] and state["version"] == 1


def test_scene_keys_cycle_and_toggle(api):
    state = api.get(V1 + "/scene/default").json()["state"]
    eyes = []
    for _ in range(3):
        res = ok(api, "/scene/key", {"state": state, "key": "v"})
        state = res["state"]
        eyes.append(state["eye"])
        assert res["message"]
    assert eyes == ["cube1", "cube2", "sky"]
    assert ok(api, "/scene/key", {"state": state, "key": "a"})["state"]["arcball"] is False
    assert ok(api, "/scene/key", {"state": state, "key": "m"})["state"]["sky_frame"] == "sky-sky"
    r = api.post(V1 + "/scene/key", json={"state": state, "key": "q"})
    assert r.status_code == 422


def test_scene_drag_moves_the_object_like_motion(api):
    state = api.get(V1 + "/scene/default").json()["state"]
    body = {"state": state, "viewport": VP, "button": "left", "from": [200, 240], "to": [230, 200]}
    res = ok(api, "/scene/drag", body)
    want = S.drag(S.state_from_dict(state), 640, 480, "left", [200, 240], [230, 200])
    assert res["state"] == S.state_to_dict(want.state) and res["message"] == want.message
    assert res["state"]["cube1"] != state["cube1"] and res["state"]["cube2"] == state["cube2"]


def test_scene_drag_keeps_a_given_translation_scale(api):
    state = api.get(V1 + "/scene/default").json()["state"]
    body = {"state": state, "viewport": VP, "button": "middle", "from": [200, 240], "to": [200, 230],
            "translation_scale": 0.5}
    moved = ok(api, "/scene/drag", body)["state"]["cube1"]["t"]
    assert np.allclose(moved, [-1, 0, -5.0], atol=1e-9)  # dy = +10 px up, z moves by -dy s in eye z


def test_scene_refuses_the_sky_while_the_eye_is_a_cube(api):
    state = {**api.get(V1 + "/scene/default").json()["state"], "eye": "cube1", "object": "sky"}
    res = ok(api, "/scene/drag", {"state": state, "viewport": VP, "button": "left", "from": [1, 1], "to": [9, 9]})
    assert res["state"] == state and "press v" in res["message"]


@pytest.mark.parametrize("patch, type_", [
    ({"version": 2}, "literal_error"),
    ({"colour": "red"}, "extra_forbidden"),
    ({"cube1": {"t": [0, 0, 0], "r": [2, 0, 0, 0]}}, "not_unit"),
    ({"eye": "moon"}, "literal_error"),
])
def test_scene_bad_states_are_422(api, patch, type_):
    state = {**api.get(V1 + "/scene/default").json()["state"], **patch}
    r = api.post(V1 + "/scene/key", json={"state": state, "key": "v"})
    assert r.status_code == 422 and r.json()["detail"][0]["type"] == type_
