"""The example Gradescope autograder, run for real against a live server."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

from tests.conftest import need

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "gradescope"


def run_autograder(submission: Path, results: Path, url: str) -> dict:
    env = {**os.environ, "SUBMISSION_DIR": str(submission), "RESULTS_DIR": str(results),
           "QUATLAB_URL": url, "PYTHON": sys.executable}
    out = subprocess.run([str(EXAMPLE / "run_autograder")], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    return json.loads((results / "results.json").read_text())


def check_gradescope_shape(results: dict):
    assert set(results) >= {"score", "max_score", "output", "tests"}
    for t in results["tests"]:
        assert set(t) >= {"name", "score", "max_score", "output"} and 0 <= t["score"] <= t["max_score"]
    assert results["score"] == sum(t["score"] for t in results["tests"])


def test_the_sample_submission_gets_full_marks(live_server, tmp_path):
    results = run_autograder(EXAMPLE / "sample_submission", tmp_path, live_server.url)
    check_gradescope_shape(results)
    assert results["max_score"] == 140 and results["score"] == 140
    assert "quatlab-gen-1" in results["output"]


def test_a_buggy_submission_gets_partial_marks_and_useful_messages(live_server, tmp_path):
    sub = tmp_path / "submission"
    sub.mkdir()
    code = (EXAMPLE / "sample_submission" / "quaternion.py").read_text()
    # three classic mistakes: slerp without cn, a non-commutative product swapped, a crash
    code = code.replace("return multiply(pow(cn(multiply(q1, inverse(q0))), alpha), q0)",
                        "return multiply(pow(multiply(q1, inverse(q0)), alpha), q0)")
    code = code.replace("def rbt_multiply(a, b):\n    rt = _rotate(a[\"r\"], b[\"t\"])",
                        "def rbt_multiply(a, b):\n    rt = b[\"t\"]")
    code += "\n\ndef mixed_frame(o, e):\n    raise NotImplementedError('todo')\n"
    (sub / "quaternion.py").write_text(code)
    out = tmp_path / "out"
    results = run_autograder(sub, out, live_server.url)
    check_gradescope_shape(results)
    by_suite = {}
    for t in results["tests"]:
        by_suite.setdefault(t["name"].split(":")[0], []).append(t)
    assert all(t["score"] == 1 for t in by_suite["multiply"])
    assert all(t["score"] == 0 for t in by_suite["mixed_frame"])
    assert "NotImplementedError: todo" in by_suite["mixed_frame"][0]["output"]
    assert all(t["score"] == 0 for t in by_suite["rbt_multiply"])
    assert "r1 t2" in by_suite["rbt_multiply"][0]["output"]
    slerp_fails = [t for t in by_suite["slerp"] if t["score"] == 0]
    assert slerp_fails and all("long way" in t["output"] for t in slerp_fails)
    # do_m_to_o_wrt_a uses the broken rbt_multiply too
    assert results["score"] < 140 - 10 - 10


def test_an_unimportable_submission_still_gets_a_results_file(live_server, tmp_path):
    sub = tmp_path / "submission"
    sub.mkdir()
    (sub / "quaternion.py").write_text("def multiply(a, b):\n    return [\n")
    results = run_autograder(sub, tmp_path / "out", live_server.url)
    assert results["score"] == 0 and "could not be loaded" in results["output"]


def test_the_cpp_sample_submission_gets_full_marks(live_server, tmp_path):
    need(shutil.which("c++") is not None, "a C++ compiler (c++) is needed to grade C++ submissions")
    results = run_autograder(EXAMPLE / "sample_submission_cpp", tmp_path, live_server.url)
    check_gradescope_shape(results)
    assert (results["score"], results["max_score"]) == (140, 140)


def test_cpp_that_does_not_compile_or_crashes_still_gets_a_results_file(live_server, tmp_path):
    need(shutil.which("c++") is not None, "a C++ compiler (c++) is needed to grade C++ submissions")
    sub = tmp_path / "broken"
    sub.mkdir()
    (sub / "quaternion.cpp").write_text('extern "C" void ql_multiply(const double* a) { return 1; }\n')
    results = run_autograder(sub, tmp_path / "out1", live_server.url)
    assert results["score"] == 0 and "does not compile" in results["output"]
    crash = tmp_path / "crash"
    crash.mkdir()
    source = (EXAMPLE / "sample_submission_cpp" / "quaternion.cpp").read_text()
    source = source.replace("void ql_inverse(const double* q, double* out) { inv(q, out); }",
                            "void ql_inverse(const double* q, double* out) { *(volatile int*)0 = 1; }")
    (crash / "quaternion.cpp").write_text(source)
    results = run_autograder(crash, tmp_path / "out2", live_server.url)
    assert results["score"] == 0 and "crashed" in results["output"]
