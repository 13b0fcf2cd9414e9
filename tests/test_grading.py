"""Grading: seeded cases, both compare modes, malformed answers, messages, result formats."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from quatlab.api import gen
from quatlab.api.compare import SIGN_ADVICE, SIGN_ADVICE_DEFAULT
from quatlab.api.suites import SUITES
from quatlab.app import create_app
from quatlab.settings import Settings

V1 = "/api/v1"
REQUIRED = ["multiply", "inverse", "apply", "make_rotation", "to_matrix", "pow", "cn", "slerp", "lerp",
            "rbt_multiply", "rbt_inverse", "rbt_apply", "rbt_to_matrix", "mixed_frame", "do_m_to_o_wrt_a", "arcball",
            "motion"]


@pytest.fixture(scope="module")
def api():
    with TestClient(create_app(Settings())) as c:
        yield c


def cases(api, suite, seed=0, n=10):
    r = api.get(f"{V1}/grade/{suite}/cases", params={"seed": seed, "n": n})
    assert r.status_code == 200, r.text
    return r.json()["cases"]


def reference(api, suite, case):
    """The expected output, asked of the suite's endpoint over HTTP."""
    endpoint = {s["name"]: s["endpoint"] for s in api.get(V1 + "/grade/suites").json()["suites"]}[suite]
    r = api.post(V1 + endpoint, json=case["input"])
    assert r.status_code == 200, (suite, case, r.text)
    return r.json()["result"]


def grade(api, suite, answers, seed=0, n=10, fmt=None, **kw):
    r = api.post(f"{V1}/grade/{suite}", params={"format": fmt} if fmt else {},
                 json={"seed": seed, "n": n, "answers": answers, **kw})
    assert r.status_code == 200, r.text
    return r.json()


def negate(kind, out):
    if kind == "quat":
        return [-c for c in out]
    return {"t": out["t"], "r": [-c for c in out["r"]]}


def test_suites_list_every_required_name_with_schemas(api):
    suites = {s["name"]: s for s in api.get(V1 + "/grade/suites").json()["suites"]}
    assert set(REQUIRED) <= set(suites)
    for s in suites.values():
        assert s["endpoint"].startswith("/") and s["description"]
        assert s["input_schema"]["type"] == "object" and s["output_schema"]


@pytest.mark.parametrize("suite", sorted(SUITES))
def test_correct_answers_score_full_marks_in_both_modes(api, suite):
    cs = cases(api, suite, seed=11, n=8)
    answers = [{"id": c["id"], "output": reference(api, suite, c)} for c in cs]
    for compare in ("exact", "rotation"):
        g = grade(api, suite, answers, seed=11, n=8, compare=compare)
        assert (g["score"], g["max_score"]) == (8, 8), g
        assert all(c["message"].startswith("correct") for c in g["cases"]) and g["notes"] == []


@pytest.mark.parametrize("suite", [s for s in sorted(SUITES) if SUITES[s].kind in ("quat", "rbt")])
def test_negated_answers_pass_rotation_and_fail_exact_with_the_sign_message(api, suite):
    cs = cases(api, suite, seed=5, n=6)
    kind = SUITES[suite].kind
    answers = [{"id": c["id"], "output": negate(kind, reference(api, suite, c))} for c in cs]
    rot = grade(api, suite, answers, seed=5, n=6, compare="rotation")
    assert rot["score"] == 6
    assert all(c["error"] is not None and c["error"] < 1e-6 for c in rot["cases"])
    exact = grade(api, suite, answers, seed=5, n=6, compare="exact")
    assert exact["score"] == 0
    advice = SIGN_ADVICE.get(suite, SIGN_ADVICE_DEFAULT)
    assert all("wrong sign" in c["message"] and advice in c["message"] for c in exact["cases"])


def test_the_sign_advice_names_cn_only_where_the_book_applies_it():
    """make_rotation's sign comes from [cos θ/2, sin θ/2 k̂], not from cn (taught later)."""
    assert "cn" not in SIGN_ADVICE["make_rotation"] and "θ/2" in SIGN_ADVICE["make_rotation"]
    assert all("cn" in SIGN_ADVICE[s] for s in ("slerp", "rbt_interpolate", "keyframes"))


def test_perturbed_answers_fail_and_report_the_angle(api):
    cs = cases(api, "slerp", seed=2, n=4)
    tilt = np.radians(0.1)  # a tenth of a degree
    answers = []
    for c in cs:
        q = np.asarray(reference(api, "slerp", c))
        dq = np.array([math.cos(tilt / 2), math.sin(tilt / 2), 0, 0])
        w1, x1, y1, z1 = dq
        w2, x2, y2, z2 = q
        prod = [w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                w1 * y2 + y1 * w2 + z1 * x2 - x1 * z2, w1 * z2 + z1 * w2 + x1 * y2 - y1 * x2]
        answers.append({"id": c["id"], "output": prod})
    g = grade(api, "slerp", answers, seed=2, n=4, compare="rotation")
    assert g["score"] == 0
    for c in g["cases"]:
        assert math.isclose(c["error"], 0.1, rel_tol=1e-6)
        assert "0.1°" in c["message"]
    # with a loose tolerance the same answers pass, and atol/rtol are echoed
    g = grade(api, "slerp", answers, seed=2, n=4, compare="rotation", atol=1e-2, rtol=0)
    assert g["score"] == 4 and g["atol"] == 1e-2 and g["rtol"] == 0


def test_exact_mode_reports_the_largest_elementwise_difference(api):
    c = cases(api, "multiply", seed=1, n=1)[0]
    out = reference(api, "multiply", c)
    out[2] += 0.25
    g = grade(api, "multiply", [{"id": c["id"], "output": out}], seed=1, n=1)
    assert g["cases"][0]["passed"] is False and math.isclose(g["cases"][0]["error"], 0.25, rel_tol=1e-9)
    assert g["compare"] == "exact" and g["atol"] == 1e-6 and g["rtol"] == 1e-6


@pytest.mark.parametrize("output, phrase", [
    ([1, 2, 3], "4 entries"),
    ("[1, 0, 0, 0]", "list"),
    ([1, 0, "x", 0], "number"),
    ([1, 0, True, 0], "number"),
    (None, "list"),
    ({"w": 1}, "list"),
])
def test_malformed_answers_fail_their_case_with_a_message(api, output, phrase):
    cs = cases(api, "multiply", seed=3, n=2)
    good = {"id": cs[1]["id"], "output": reference(api, "multiply", cs[1])}
    for compare in ("exact", "rotation"):
        g = grade(api, "multiply", [{"id": cs[0]["id"], "output": output}, good], seed=3, n=2, compare=compare)
        bad = g["cases"][0]
        assert g["score"] == 1 and bad["passed"] is False and bad["error"] is None
        assert "cannot read" in bad["message"] and phrase in bad["message"]


def test_nan_answers_fail_and_are_echoed_as_strings(api):
    c = cases(api, "cn", n=1)[0]
    text = json.dumps({"seed": 0, "n": 1, "answers": [{"id": c["id"], "output": [float("nan"), 0, 0, 1e400]}]})
    r = api.post(V1 + "/grade/cn", content=text, headers={"content-type": "application/json"})
    assert r.status_code == 200
    case = r.json()["cases"][0]
    assert case["passed"] is False and case["got"] == ["NaN", 0, 0, "Infinity"] and "finite" in case["message"]


def test_missing_unknown_and_repeated_ids(api):
    cs = cases(api, "inverse", n=3)
    right = [{"id": c["id"], "output": reference(api, "inverse", c)} for c in cs]
    answers = [right[0], {"id": cs[0]["id"], "output": [9, 9, 9, 9]}, right[2], {"id": "inverse-99", "output": 1},
               "junk", {"output": [1, 0, 0, 0]}]
    g = grade(api, "inverse", answers, n=3)
    assert [c["passed"] for c in g["cases"]] == [True, False, True]
    assert g["cases"][1]["message"] == "no answer for this case"
    notes = " | ".join(g["notes"])
    assert "repeated" in notes and "inverse-99" in notes and "answer 4" in notes and "answer 5" in notes


@pytest.mark.parametrize("body", [
    {"seed": -1, "answers": []}, {"seed": 2 ** 63, "answers": []}, {"n": 0, "answers": []},
    {"n": 1001, "answers": []}, {"answers": {}}, {"compare": "approx", "answers": []},
    {"atol": -1, "answers": []}, {"rtol": "big", "answers": []}, {"seed": 1},
])
def test_only_an_invalid_envelope_is_422(api, body):
    assert api.post(V1 + "/grade/slerp", json=body).status_code == 422


def test_hints_name_typical_mistakes(api):
    def ask(suite, wrong):
        c = cases(api, suite, seed=4, n=1)[0]
        return grade(api, suite, [{"id": c["id"], "output": wrong(c["input"], reference(api, suite, c))}],
                     seed=4, n=1)["cases"][0]["message"]

    from quat_core import quat as Q
    assert "not commutative" in ask("multiply", lambda i, e: list(Q.multiply(i["b"], i["a"])))
    assert "scalar first" in ask("multiply", lambda i, e: e[1:] + e[:1])
    assert "r1 t2" in ask("rbt_multiply", lambda i, e: {"t": [a + b for a, b in zip(i["a"]["t"], i["b"]["t"])],
                                                         "r": e["r"]})
    assert "r is right, t is off" in ask("rbt_inverse", lambda i, e: {"t": [0, 0, 0], "r": e["r"]})


def test_slerp_long_way_hint(api):
    # find a case whose transition needs cn, and answer it without cn
    from quat_core import quat as Q
    for c in cases(api, "slerp", seed=9, n=20):
        t = Q.multiply(c["input"]["q1"], Q.conjugate(c["input"]["q0"]))
        if t[0] < 0:
            long_way = list(Q.multiply(Q.pow(t, c["input"]["alpha"]), c["input"]["q0"]))
            g = grade(api, "slerp", [{"id": c["id"], "output": long_way}], seed=9, n=20, compare="rotation")
            msg = next(x for x in g["cases"] if x["id"] == c["id"])["message"]
            assert "long way" in msg and "cn" in msg
            return
    pytest.fail("no case with a long-way transition in 20: the generator is not mixing signs")


def test_gradescope_and_prairielearn_formats(api):
    cs = cases(api, "cn", seed=8, n=3)
    answers = [{"id": c["id"], "output": reference(api, "cn", c)} for c in cs[:2]]
    gs = grade(api, "cn", answers, seed=8, n=3, fmt="gradescope")
    assert (gs["score"], gs["max_score"]) == (2, 3) and "2 of 3" in gs["output"]
    assert [t["score"] for t in gs["tests"]] == [1, 1, 0]
    assert all(set(t) == {"name", "score", "max_score", "output"} and t["max_score"] == 1 for t in gs["tests"])
    assert "no answer" in gs["tests"][2]["output"]
    pl = grade(api, "cn", answers, seed=8, n=3, fmt="prairielearn")
    assert pl["gradable"] is True and math.isclose(pl["score"], 2 / 3)
    assert [t["points"] for t in pl["tests"]] == [1, 1, 0] and all(t["max_points"] == 1 for t in pl["tests"])
    assert pl["message"]
    assert api.post(V1 + "/grade/cn", params={"format": "moodle"}, json={"answers": []}).status_code == 422


def test_cases_are_prefix_stable_and_seed_dependent(api):
    ten = cases(api, "motion", seed=123, n=10)
    assert cases(api, "motion", seed=123, n=4) == ten[:4]
    assert cases(api, "motion", seed=124, n=4) != ten[:4]
    assert [c["id"] for c in ten] == [f"motion-{i}" for i in range(10)]


def test_cases_are_valid_bodies_for_the_endpoint(api):
    for suite in SUITES:
        for c in cases(api, suite, seed=77, n=30):
            reference(api, suite, c)  # asserts a 200


def test_no_transition_within_a_degree_of_a_half_turn(api):
    for suite in ("slerp", "lerp", "rbt_interpolate"):
        for c in cases(api, suite, seed=1, n=300):
            i = c["input"]
            q0, q1 = (i["q0"], i["q1"]) if "q0" in i else (i["a0"]["r"], i["a1"]["r"])
            half_angle = math.degrees(math.acos(min(1.0, abs(float(np.dot(q0, q1))))))
            assert half_angle < 89.5, (suite, c)  # the transition turns less than 179 degrees
    for c in cases(api, "cn", seed=1, n=300):
        assert abs(c["input"]["q"][0]) >= gen.NEAR_HALF_TURN


_DUMP = """
import json, sys
from quatlab.api.grade import cases
from quatlab.api.suites import SUITES
print(json.dumps({s: cases(SUITES[s], 2**62 + 5, 5) for s in sorted(SUITES)}, sort_keys=True))
"""


def test_cases_are_identical_in_another_process():
    root = Path(__file__).resolve().parent.parent
    outs = [subprocess.run([sys.executable, "-c", _DUMP], capture_output=True, text=True, check=True, cwd=root,
                           env={"PYTHONHASHSEED": str(k), "PATH": ""}).stdout for k in (1, 2)]
    assert outs[0] == outs[1]
    from quatlab.api.grade import cases as here
    assert json.loads(outs[0]) == json.loads(json.dumps({s: here(SUITES[s], 2 ** 62 + 5, 5) for s in sorted(SUITES)}))


def test_generator_draws_are_pinned():
    # The stream is part of the versioned contract ("quatlab-gen-1"): any change must bump GENERATOR.
    import hashlib
    digest = hashlib.sha256(b"quatlab-gen-1\0slerp\x007\x000\x000").digest()
    u = (int.from_bytes(digest[:8], "big") >> 11) / 2 ** 53
    assert gen.Draws("slerp", 7, 0).uniform() == u


@pytest.mark.parametrize("suite", [s for s in sorted(SUITES) if SUITES[s].hints])
def test_every_hint_fires_on_its_own_mistake(api, suite):
    s = SUITES[suite]
    cs = cases(api, suite, seed=31, n=20)
    for wrong, message in s.hints:
        fired = 0
        for c in cs:
            expected = s.expected(c["input"])
            try:
                guess = json.loads(json.dumps(wrong(c["input"])))
            except Exception:
                continue
            g = grade(api, suite, [{"id": c["id"], "output": guess}], seed=31, n=20)
            verdict = next(x for x in g["cases"] if x["id"] == c["id"])
            if verdict["passed"] or "wrong sign" in verdict["message"]:
                continue  # the mistake makes no difference (or only the sign) on this case
            assert verdict["message"] == message, (suite, c, verdict)
            fired += 1
        assert fired >= 3, (suite, message)  # a hint that never fires is dead code
    assert expected is not None


# ---------------------------------------------------------------- grading itself, pinned directly
# Each test below was missing once: a mutated grader (rotation mode reading only w, a tolerance
# without rtol, a changed generator constant, an RBT whose t was not compared) passed the suite.

def test_rotation_mode_fails_a_wrong_rotation_with_the_same_w(api):
    # The conjugate has the same w (and so the same angle) but turns the other way round.
    cs = cases(api, "multiply", seed=6, n=5)
    answers = []
    for c in cs:
        e = reference(api, "multiply", c)
        answers.append({"id": c["id"], "output": [e[0], -e[1], -e[2], -e[3]]})
    g = grade(api, "multiply", answers, seed=6, n=5, compare="rotation")
    assert g["score"] == 0
    assert all(c["error"] > 1 and "wrong rotation" in c["message"] for c in g["cases"])
    # and the same for an RBT's r
    cs = cases(api, "rbt_multiply", seed=6, n=5)
    answers = []
    for c in cs:
        e = reference(api, "rbt_multiply", c)
        answers.append({"id": c["id"], "output": {"t": e["t"], "r": [e["r"][0]] + [-x for x in e["r"][1:]]}})
    g = grade(api, "rbt_multiply", answers, seed=6, n=5, compare="rotation")
    assert g["score"] == 0 and all("t is right, r is not" in c["message"] for c in g["cases"])


def test_rbt_in_rotation_mode_with_the_right_r_and_a_wrong_t_fails(api):
    cs = cases(api, "rbt_inverse", seed=12, n=5)
    answers = []
    for c in cs:
        e = reference(api, "rbt_inverse", c)
        answers.append({"id": c["id"], "output": {"t": [e["t"][0] + 0.01, e["t"][1], e["t"][2]],
                                                  "r": [-x for x in e["r"]]}})  # r right (as -r), t off
    g = grade(api, "rbt_inverse", answers, seed=12, n=5, compare="rotation")
    assert g["score"] == 0
    assert all(c["error"] < 1e-6 and "r is right, t is off by up to 0.01" in c["message"] for c in g["cases"])


def test_rtol_scales_with_the_expected_value(api):
    from quatlab.api.compare import close
    # Large values: 0.5 off 1e6 is within rtol=1e-6 (allowed 1e-6 + 1), not within rtol=1e-7 (0.1).
    assert close([1e6, 2e6], [1e6 + 0.5, 2e6], atol=1e-6, rtol=1e-6) == (True, 0.5)
    assert close([1e6, 2e6], [1e6 + 0.5, 2e6], atol=1e-6, rtol=1e-7) == (False, 0.5)
    assert close([-1e6], [-1e6 - 0.5], atol=0, rtol=1e-6)[0]  # |expected|, not expected
    # Through the API, relative error only (atol=0) on rbt_apply, whose outputs reach ~10:
    # each number off by 0.5e-3 of itself passes rtol=1e-3 and fails the default 1e-6.
    cs = cases(api, "rbt_apply", seed=3, n=6)
    answers = [{"id": c["id"], "output": [x * (1 + 5e-4) for x in reference(api, "rbt_apply", c)]} for c in cs]
    assert grade(api, "rbt_apply", answers, seed=3, n=6, atol=0, rtol=1e-3)["score"] == 6
    assert grade(api, "rbt_apply", answers, seed=3, n=6)["score"] == 0
    twice = [{"id": a["id"], "output": [x * (1 + 3e-3) for x in a["output"]]} for a in answers]
    assert grade(api, "rbt_apply", twice, seed=3, n=6, atol=0, rtol=1e-3)["score"] == 0


#: sha256 (first 32 hex digits) of the cases of each suite for three seeds: quatlab-gen-1 promises
#: these forever. A change here means the generator changed: bump gen.GENERATOR instead.
#: A new suite is pinned by adding its line (print them with the snippet in the test).
CASE_DIGESTS = {
    "keyframes": "9486d922a424a973be97435517bfac70",
    "apply": "ea39f14c79aaaaf302d9c1277c275a07",
    "arcball": "3128b299a3c5337ac290af9af461dd82",
    "cn": "1a9735ad24e0e9cdfc34d72413624b63",
    "conjugate": "189a3880ef2004c84e12523b31066c07",
    "do_m_to_o_wrt_a": "16bda7ab345aaa3e4b0dbc33077f5e81",
    "from_axis_angle": "a5ed3aab5fb9f2215e25ed86230714c2",
    "from_matrix": "4a66377d5c09589594c139643a7b6867",
    "inverse": "edc560125842cbb2d4a588ea7b4ec7d5",
    "lerp": "f39ed3bd9b47d5f20e741eaf09d28df2",
    "make_rotation": "1a40a54ab58cd7f8f826ac404d32125c",
    "mixed_frame": "0ecb85b442f2c4fcee1f917398f83375",
    "motion": "abb84e439bc177d3da2990dc9f651b52",
    "multiply": "55802afe3438ece3d3c3ae951c5515a4",
    "normalize": "8dbe4404921747ffb85cce8e1cb80695",
    "pow": "963a039652a50d95553f5a0e2bb6e703",
    "rbt_apply": "3f566b70730ae2ee83531fbae2b3d9d4",
    "rbt_interpolate": "298503029aefd003716579bd8fa02827",
    "rbt_inverse": "cc679476f80eb576267ce1bc0d4e1c75",
    "rbt_multiply": "2181b77d77ced522980ad2875f624e57",
    "rbt_to_matrix": "4fa675f52bb392b2a2efff7d048bfbf6",
    "slerp": "939de2f548aae632fa6fbbf99b7f71ce",
    "to_axis_angle": "8da39d63c149a972b410a43ae081338c",
    "to_matrix": "1363e417fbbc60053d2d79c0f9fa900e",
}


def case_digest(suite: str) -> str:
    import hashlib

    from quatlab.api.grade import cases as make
    blob = json.dumps([make(SUITES[suite], seed, 12) for seed in (0, 1, 2 ** 62 + 5)], sort_keys=True).encode()
    return hashlib.sha256(blob).hexdigest()[:32]


@pytest.mark.parametrize("suite", sorted(SUITES))
def test_the_cases_of_every_suite_are_pinned(suite):
    assert gen.GENERATOR == "quatlab-gen-1"
    assert suite in CASE_DIGESTS, f'pin the new suite: "{suite}": "{case_digest(suite)}",'
    assert case_digest(suite) == CASE_DIGESTS[suite], f"the cases of {suite} changed: bump gen.GENERATOR"


def test_an_integer_beyond_double_range_is_an_unreadable_answer(api):
    c = cases(api, "cn", n=2)
    good = {"id": c[1]["id"], "output": reference(api, "cn", c[1])}
    for compare in ("exact", "rotation"):
        text = ('{"n": 2, "compare": "%s", "answers": [{"id": "cn-0", "output": [1%s, 0, 0, 0]}, %s]}'
                % (compare, "0" * 400, json.dumps(good)))
        r = api.post(V1 + "/grade/cn", content=text, headers={"content-type": "application/json"})
        assert r.status_code == 200, r.text
        bad = r.json()["cases"][0]
        assert r.json()["score"] == 1 and bad["passed"] is False and "too large for a double" in bad["message"]


# ---------------------------------------------------------------- a hosted grader

def test_a_hosted_grader_answers_only_its_token_holder():
    token = "t0ken-of-the-course"
    with TestClient(create_app(Settings(grader_token=token))) as c:
        body = {"seed": 1, "n": 2, "answers": [], "atol": 1e300}
        for method, path, kw in [("post", "/grade/slerp", {"json": body}),
                                 ("post", "/quat/multiply", {"json": {"a": [1, 0, 0, 0], "b": [1, 0, 0, 0]}}),
                                 ("post", "/quat/multiply", {"content": b'{"a": [1,0,0,0], "b": [1,0,0,0]}'}),
                                 ("post", "/batch", {"json": {"ops": []}})]:
            for headers in ({}, {"authorization": "Bearer wrong"}, {"authorization": token}):
                r = getattr(c, method)(V1 + path, headers=headers, **kw)
                assert r.status_code == 401 and "grader token" in r.json()["detail"][0]["msg"], (path, headers, r.text)
                assert r.json()["detail"][0]["type"] == "unauthorized"
                assert r.headers["www-authenticate"] == "Bearer"
        auth = {"authorization": f"Bearer {token}"}
        assert c.post(V1 + "/quat/multiply", headers=auth,
                      json={"a": [1, 0, 0, 0], "b": [1, 0, 0, 0]}).json()["result"] == [1, 0, 0, 0]
        g = c.post(V1 + "/grade/cn", headers=auth, json={"n": 1, "answers": [], "atol": 0.5}).json()
        assert g["atol"] == 0.5 and g["max_score"] == 1  # the holder sets the tolerances
        # what answers nothing stays open: the version, the suites, the cases (inputs only)
        for path in ("/version", "/grade/suites", "/grade/slerp/cases?seed=3&n=2"):
            assert c.get(V1 + path).status_code == 200
        with pytest.raises(Exception):
            with c.websocket_connect(V1 + "/view"):
                pass
    with TestClient(create_app(Settings())) as c:  # the default server stays open
        assert c.post(V1 + "/grade/cn", json={"n": 1, "answers": []}).status_code == 200


# ---------------------------------------------------------------- every number a message says (issue 22)

@pytest.mark.parametrize("suite", sorted(SUITES))
@pytest.mark.parametrize("compare", ["exact", "rotation"])
def test_every_number_in_a_message_is_the_quantity_it_names(api, suite, compare):
    from tests.messages import assert_numbers_named, wrong_answers
    cs = cases(api, suite, seed=4, n=2)
    wrong = {c["id"]: wrong_answers(suite, reference(api, suite, c)) for c in cs}
    for k in range(len(wrong[cs[0]["id"]])):  # one request per kind of mistake (the ids are unique)
        g = grade(api, suite, [{"id": i, "output": w[k]} for i, w in wrong.items()], seed=4, n=2,
                  compare=compare, atol=1e-6, rtol=1e-6)
        for c in g["cases"]:
            assert not c["passed"], (suite, c)
            assert_numbers_named(suite, c["message"], c["expected"], c["got"], 1e-6, 1e-6)


def test_an_rbt_with_t_right_and_r_90_degrees_off_is_told_90_degrees_in_both_modes(api):
    c = cases(api, "do_m_to_o_wrt_a", seed=1, n=1)[0]
    from tests.messages import wrong_answers
    e = reference(api, "do_m_to_o_wrt_a", c)
    out = wrong_answers("do_m_to_o_wrt_a", e)[0]
    for compare in ("exact", "rotation"):
        m = grade(api, "do_m_to_o_wrt_a", [{"id": c["id"], "output": out}], n=1, seed=1,
                  compare=compare)["cases"][0]["message"]
        assert m.startswith("t is right, r is not: the rotations differ by 90°"), m
