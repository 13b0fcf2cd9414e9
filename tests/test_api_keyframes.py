"""POST /keyframes/sample, the keyframes grading suite and POST /keyframes/render, over HTTP."""

from __future__ import annotations

import io

import numpy as np
import pytest
from fastapi.testclient import TestClient
from hypothesis import given
from PIL import Image

from quatlab.app import create_app
from quatlab.settings import Settings
from tests.api_helpers import FUZZ
from tests.test_keyframes import _away_from_half_turns, _keyframes, _same_rotation, fractions, oracle


@pytest.fixture(scope="module")
def api():
    app = create_app(Settings())
    with TestClient(app) as c:
        c.app_ = app
        yield c


def rbt(t, r=(1.0, 0.0, 0.0, 0.0)):
    return {"t": [float(c) for c in t], "r": [float(c) for c in r]}


def _json(kf):
    return [[rbt(t, r) for t, r in k] for k in kf]


@pytest.mark.parametrize("method", ["linear", "catmull_rom"])
@FUZZ
@given(kf=_keyframes(), f=fractions)
def test_sample_endpoint_agrees_with_the_course_solution(api, method, kf, f):
    if not _away_from_half_turns(kf):
        return
    t = [1 + (len(kf) - 3) * x for x in f]
    r = api.post("/api/v1/keyframes/sample", json={"keyframes": _json(kf), "method": method, "t": t})
    assert r.status_code == 200, r.text
    body = r.json()
    assert set(body) == {"result"}  # the contract's reply: nothing else for the contract's methods
    for row, want in zip(body["result"], oracle(kf, t, method)):
        assert len(row) == len(kf[0])
        for a, (wt, wrot, wsigned) in zip(row, want):
            assert np.allclose(a["t"], wt, atol=1e-6, rtol=1e-6)
            assert _same_rotation(np.array(a["r"]), wrot, 1e-6)
            assert np.allclose(a["r"], wsigned, atol=1e-6)


def test_matrix_lerp_reply_carries_the_squashed_matrices(api):
    half = [0.0, 0.0, 0.0, 1.0]  # a half turn about z
    kf = [[rbt((0, 0, 0))], [rbt((0, 0, 0))], [rbt((2, 0, 0), half)], [rbt((2, 0, 0), half)]]
    body = api.post("/api/v1/keyframes/sample", json={"keyframes": kf, "method": "matrix_lerp", "t": [1.5]}).json()
    m = np.array(body["matrices"][0][0])
    assert abs(np.linalg.det(m[:3, :3])) < 1e-12 and np.allclose(m[:3, 3], [1, 0, 0])
    assert np.allclose(body["result"][0][0]["t"], [1, 0, 0])  # the rigid part: the linear method's


_FOUR = [[rbt((float(i), 0, 0))] for i in range(4)]


@pytest.mark.parametrize("body, words", [
    ({"keyframes": _FOUR[:3], "method": "linear", "t": [1]}, "at least 4 keyframes"),
    ({"keyframes": _FOUR[:3] + [[rbt((0, 0, 0))] * 2], "method": "linear", "t": [1]}, "same number of RBTs"),
    ({"keyframes": _FOUR, "method": "linear", "t": [2.5]}, "outside the playback [1, 2]"),
    ({"keyframes": _FOUR, "method": "linear", "t": [0.999]}, "outside the playback"),
    ({"keyframes": _FOUR[:3] + [[rbt((0, 0, 0), (1, 1, 0, 0))]], "method": "linear", "t": [1]}, "unit"),
    ({"keyframes": _FOUR, "method": "bezier", "t": [1]}, "linear"),
    ({"keyframes": _FOUR, "method": "linear", "t": []}, "at least 1"),
    ({"keyframes": _FOUR, "method": "linear", "t": [1.0] * 2049}, "at most 2048"),
    ({"keyframes": [[rbt((0, 0, 0))] * 16] * 4, "method": "linear", "t": [1.0] * 1000}, "at most 2048"),
    ({"keyframes": [[rbt((0, 0, 0))] * 16] * 65, "method": "linear", "t": [1.0]}, "at most 1024"),
    ({"keyframes": [[rbt((0, 0, 0))] * 3] * 4, "method": "matrix_lerp", "t": [1.0] * 300}, "counts 3"),
    ({"keyframes": [[rbt((0, 0, 0))] * 17] * 4, "method": "linear", "t": [1.0]}, "at most 16"),
    ({"keyframes": [[rbt((0, 0, 0))]] * 257, "method": "linear", "t": [1.0]}, "at most 256"),
])
def test_bad_sample_requests_get_a_422_a_student_can_act_on(api, body, words):
    r = api.post("/api/v1/keyframes/sample", json=body)
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert isinstance(detail, list) and words in " ".join(d["msg"] for d in detail), detail


def test_nan_in_a_keyframe_is_a_422_not_a_500(api):
    raw = ('{"keyframes": [[{"t": [NaN, 0, 0], "r": [1, 0, 0, 0]}]], "method": "linear", "t": [1]}')
    r = api.post("/api/v1/keyframes/sample", content=raw, headers={"content-type": "application/json"})
    assert r.status_code == 422 and "NaN" in r.text


# ---------------------------------------------------------------- grading


def test_keyframes_suite_is_listed_and_graded_like_the_others(api):
    suites = {s["name"]: s for s in api.get("/api/v1/grade/suites").json()["suites"]}
    assert suites["keyframes"]["endpoint"] == "/keyframes/sample"
    cases = api.get("/api/v1/grade/keyframes/cases", params={"seed": 5, "n": 12}).json()["cases"]
    assert {c["input"]["method"] for c in cases} == {"linear", "catmull_rom"}
    answers = []
    for c in cases:
        reply = api.post("/api/v1/keyframes/sample", json=c["input"])
        assert reply.status_code == 200, reply.text
        answers.append({"id": c["id"], "output": reply.json()["result"]})
    graded = api.post("/api/v1/grade/keyframes", json={"seed": 5, "n": 12, "answers": answers}).json()
    assert graded["score"] == graded["max_score"] == 12
    # the same cases again: the generator is seeded
    assert api.get("/api/v1/grade/keyframes/cases", params={"seed": 5, "n": 12}).json()["cases"] == cases


def test_a_linear_answer_to_a_catmull_rom_case_fails_with_a_hint(api):
    cases = api.get("/api/v1/grade/keyframes/cases", params={"seed": 1, "n": 20}).json()["cases"]
    case = next(c for c in cases if c["input"]["method"] == "catmull_rom")
    wrong = api.post("/api/v1/keyframes/sample", json={**case["input"], "method": "linear"}).json()["result"]
    graded = api.post("/api/v1/grade/keyframes", json={"seed": 1, "n": 20, "answers": [
        {"id": case["id"], "output": wrong}]}).json()
    result = next(c for c in graded["cases"] if c["id"] == case["id"])
    assert not result["passed"] and "linear interpolation" in result["message"]


# ---------------------------------------------------------------- rendering

_HALF = (0.7071067811865476, 0.0, 0.7071067811865476, 0.0)  # a quarter turn about y


def scene_keyframes(n=4):
    """n keyframes of the live view's scene [sky, cube1, cube2]: cube 2 turns, cube 1 slides."""
    out = []
    for i in range(n):
        c, s = np.cos(np.pi / 4 * i), np.sin(np.pi / 4 * i)  # half-angle steps of 45: 90-degree turns
        out.append([rbt((0, 0.25, 4)), rbt((-1.5 + 0.5 * i, 0, 0)), rbt((1, 0, 0), (c, 0, s, 0))])
    return out


def test_render_gives_an_animated_webp_of_the_playback(rclient):
    r = rclient.post("/api/v1/keyframes/render", json={"keyframes": scene_keyframes(), "method": "catmull_rom",
                                                     "ms_between": 2000, "fps": 30, "width": 320, "height": 240})
    assert r.status_code == 200, r.text
    assert r.headers["content-type"] == "image/webp"
    im = Image.open(io.BytesIO(r.content))
    # 2 segments (k1 -> k2 -> k3... of 4 keyframes: k1 -> k2 only) of 2 s at 30 fps, both ends included
    assert im.size == (320, 240) and im.n_frames == 61 == int(r.headers["x-frames"])
    im.seek(0)
    first = np.asarray(im.convert("RGB"), dtype=float)
    im.seek(60)
    last = np.asarray(im.convert("RGB"), dtype=float)
    assert np.abs(first - last).mean() > 1.0  # the cubes moved


def test_render_matrix_lerp_draws_the_squash_and_gif_works(rclient):
    kf = scene_keyframes()
    kf[2][2] = rbt((1, 0, 0), (0, 0, 1, 0))  # cube 2: a half turn between k1 and k2: flat halfway
    r = rclient.post("/api/v1/keyframes/render", json={"keyframes": kf, "method": "matrix_lerp", "fps": 4,
                                                     "width": 64, "height": 48, "format": "gif"})
    assert r.status_code == 200 and r.headers["content-type"] == "image/gif"
    assert Image.open(io.BytesIO(r.content)).n_frames >= 5
    lin = rclient.post("/api/v1/keyframes/render", json={"keyframes": kf, "method": "linear", "fps": 4,
                                                       "width": 64, "height": 48, "format": "gif"})
    assert lin.content != r.content


@pytest.mark.parametrize("change, status, words", [
    ({"width": 2000}, 413, "at most 1024 pixels a side"),
    ({"fps": 60, "ms_between": 10000, "width": 640, "height": 480}, 413, "frames"),
    ({"width": 8}, 422, "at least 16"),
    ({"fps": 0}, 422, "greater than or equal to 1"),
    ({"ms_between": 50}, 422, "100"),
])
def test_render_limits_are_checked_before_anything_runs(api, change, status, words):
    """Without EGL too: the limits answer before the renderer is asked."""
    r = api.post("/api/v1/keyframes/render", json={"keyframes": scene_keyframes(), **change})
    assert r.status_code == status, r.text
    assert words in str(r.json()["detail"])


def test_render_needs_four_keyframes_of_three_rbts(api):
    r = api.post("/api/v1/keyframes/render", json={"keyframes": scene_keyframes(3)})
    assert r.status_code == 422 and "at least 4 keyframes" in r.text
    r = api.post("/api/v1/keyframes/render", json={"keyframes": [k[:2] for k in scene_keyframes()]})
    assert r.status_code == 422

