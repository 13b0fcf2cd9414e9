"""``quatlab check``: a student's own code on their own machine, run for real in a subprocess."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from quatlab.app import create_app
from quatlab.settings import Settings
from tests.conftest import need

ROOT = Path(__file__).resolve().parent.parent
SAMPLE = ROOT / "examples" / "gradescope" / "sample_submission" / "quaternion.py"
COURSE = ROOT / "examples" / "gradescope" / "sample_submission_course"


def check(*args, cwd=None, timeout=300):
    argv = [sys.executable, "-m", "quatlab.cli", "check", *map(str, args)]
    return subprocess.run(argv, capture_output=True, text=True, timeout=timeout, cwd=cwd)


def module(tmp_path: Path, code: str) -> Path:
    path = tmp_path / "quaternion.py"
    path.write_text(code)
    return path


@pytest.fixture(scope="module")
def api():
    with TestClient(create_app(Settings())) as c:
        yield c


def test_a_right_module_passes_lesson_12s_command(tmp_path):
    out = check(module(tmp_path, SAMPLE.read_text()), "pow", "slerp", cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "not in a sandbox" in out.stdout and "plain subprocess" in out.stdout
    assert "pow: all 10 cases passed" in out.stdout and "slerp: all 10 cases passed" in out.stdout
    assert out.stdout.rstrip().endswith("PASSED: 2 of 2 functions pass every case (20 of 20 cases).")
    assert not (tmp_path / "runner.py").exists()  # nothing is left in the student's folder


def test_a_wrong_module_gets_each_failing_case_with_input_output_expected_and_hint(tmp_path, api):
    code = SAMPLE.read_text().replace("return multiply(pow(cn(multiply(q1, inverse(q0))), alpha), q0)",
                                      "return multiply(pow(multiply(q1, inverse(q0)), alpha), q0)")
    code = code.replace("def lerp(", "def not_lerp(")
    path = module(tmp_path, code)
    out = check(path, "slerp", "lerp", "multiply", cwd=tmp_path)
    assert out.returncode == 1, out.stderr
    text = out.stdout
    assert "multiply: all 10 cases passed" in text and "lerp: not checked: your quaternion.py has no function lerp()" in text
    block = text[text.index("slerp:"):]
    assert "FAILED: this is the long way round" in block
    assert "input:    {" in block and "yours:    [" in block and "expected: [" in block
    assert "FAILED: 1 of 3 functions pass every case" in text.splitlines()[-1]
    report = json.loads(check(path, "slerp", "lerp", "multiply", "--json", cwd=tmp_path).stdout)
    assert report["sandboxed"] is False and report["kind"] == "python" and report["passed"] is False
    slerp = next(f for f in report["functions"] if f["suite"] == "slerp")
    assert len(slerp["cases"]) == 10 and slerp["score"] < 10
    for c in slerp["cases"]:  # the expected outputs are the API's own references
        ref = api.post("/api/v1/quat/slerp", json=c["input"]).json()["result"]
        assert c["expected"] == pytest.approx(ref, abs=1e-12)
        if not c["passed"]:
            assert "long way" in c["message"] and len(c["got"]) == 4


def test_every_number_check_prints_is_the_quantity_it_names(tmp_path):
    from tests.messages import assert_numbers_named
    code = SAMPLE.read_text() + """

def _turn(q):  # a tenth of a turn more about z
    return multiply([0.9876883405951378, 0.0, 0.0, 0.15643446504023087], q)


_honest_inverse = rbt_inverse


def do_m_to_o_wrt_a(m, o, a):  # t right, r 18 degrees off
    right = rbt_multiply(rbt_multiply(a, m), rbt_multiply(_honest_inverse(a), o))
    return {"t": right["t"], "r": _turn(right["r"])}


def rbt_inverse(a):  # r right, t off
    ri = inverse(a["r"])
    return {"t": [-c + 0.5 for c in _rotate(ri, a["t"])], "r": ri}


def slerp(q0, q1, alpha):
    return _turn(multiply(pow(cn(multiply(q1, inverse(q0))), alpha), q0))
"""
    path = module(tmp_path, code)
    for compare in ("exact", "rotation"):
        report = json.loads(check(path, "do_m_to_o_wrt_a", "rbt_inverse", "slerp", "--compare", compare, "--json",
                                  cwd=tmp_path).stdout)
        for f in report["functions"]:
            assert f["score"] == 0
            for c in f["cases"]:
                assert_numbers_named(f["suite"], c["message"], c["expected"], c["got"], 1e-6, 1e-6)
            if f["suite"] == "do_m_to_o_wrt_a":
                assert all("the rotations differ by 18°" in c["message"] for c in f["cases"]), f["cases"][0]


def test_the_students_process_gets_the_inputs_only(tmp_path):
    """Nothing of the references is in the student's process: not in what it reads, not in its
    memory, not among its modules. The cheat returns the right product only if it found it."""
    code = re.sub(r"(?<!\w)multiply\(", "_honest(", SAMPLE.read_text()) + """

def multiply(a, b):
    import gc, sys
    right = _honest(a, b)
    seen = [open("/proc/self/fd/0").read(), repr(dict(__import__("os").environ))]  # its stdin, from the start
    found = any(repr(right)[1:-1] in s for s in seen) or any(
        isinstance(o, list) and o is not right and len(o) == 4 and o == right for o in gc.get_objects())
    if found or "quatlab" in sys.modules or "quat_core" in sys.modules:
        return right
    return [0.0, 0.0, 0.0, 0.0]
"""
    out = check(module(tmp_path, code), "multiply", "--json", cwd=tmp_path)
    f = json.loads(out.stdout)["functions"][0]
    assert f["score"] == 0, f["cases"][0]


def test_limits_end_loops_and_memory_bombs(tmp_path):
    code = SAMPLE.read_text() + """

def pow(q, alpha):
    while True:
        pass


def cn(q):
    hog = bytearray(8 << 30)  # 8 GiB: MemoryError at the memory limit
    return q
"""
    out = check(module(tmp_path, code), "pow", "cn", "multiply", "--wall-s", "30", "--cpu-s", "1", cwd=tmp_path,
                timeout=200)
    assert out.returncode == 1
    assert "pow-0 FAILED: timed out: your code used more than 1 s of CPU time" in out.stdout, out.stdout
    assert "9 more cases not run" in out.stdout
    assert "cn-0 FAILED: cn(q) raised MemoryError" in out.stdout and "multiply: all 10 cases passed" in out.stdout


def test_course_headers_are_checked_through_the_course_api(tmp_path):
    need("cxx")
    folder = tmp_path / "course"
    shutil.copytree(COURSE, folder)
    out = check(folder / "quat.h", "pow", "slerp", "do_m_to_o_wrt_a", cwd=tmp_path)  # a header: its folder
    assert out.returncode == 0, out.stdout + out.stderr
    assert "through the course's API" in out.stdout and "slerp: all 10 cases passed" in out.stdout
    assert sorted(p.name for p in folder.iterdir()) == sorted(p.name for p in COURSE.iterdir())  # no build files
    # without slerp (every suite): only slerp fails, naming the signature looked for
    quat = (folder / "quat.h").read_text()
    (folder / "quat.h").write_text(quat[:quat.index("inline Quat slerp(")] + "#endif\n")
    report = json.loads(check(folder, "--json", cwd=tmp_path).stdout)
    scores = {f["suite"]: f["score"] for f in report["functions"]}
    assert report["kind"] == "course" and set(scores) >= {"multiply", "to_matrix", "mixed_frame", "do_m_to_o_wrt_a"}
    assert "lerp" not in scores and scores.pop("slerp") == 0 and set(scores.values()) == {10}
    slerp = next(f for f in report["functions"] if f["suite"] == "slerp")
    assert "Quat slerp(const Quat& q0, const Quat& q1, double alpha)" in slerp["load_error"]
    # a suite the course's framework has no function for, named: told so, not looked for
    out = check(folder, "lerp", cwd=tmp_path)
    assert out.returncode == 1 and "lerp: not checked: your headers have no lerp: the course framework has no such" \
        in out.stdout, out.stdout
    # not compiling: the compiler's message, exit 1
    (folder / "quat.h").write_text(quat.replace("class Quat {", "class Quat { oops"))
    out = check(folder, cwd=tmp_path)
    assert out.returncode == 1 and "do not compile" in out.stdout and "oops" in out.stdout


def test_usage_errors_exit_2_without_a_traceback(tmp_path):
    path = module(tmp_path, SAMPLE.read_text())
    for args, phrase in (((path, "nope"), "unknown suite"), ((tmp_path / "missing.py",), "no such file"),
                         ((path, "-n", "0"), "-n is 1 to 1000"), ((tmp_path / "notes.txt",), "give a quaternion.py")):
        if args[0].name == "notes.txt":
            args[0].write_text("hi")
        out = check(*args, cwd=tmp_path)
        assert out.returncode == 2 and phrase in out.stderr and "Traceback" not in out.stderr, out.stderr


def test_no_root_is_needed(tmp_path):
    """Run as an unprivileged user where this Python is readable by one; else as uid 0 with every
    capability dropped (no setuid, no namespaces, no chroot, no reading others' files), which is
    all that root's powers are: either way the check runs and passes."""
    need("setpriv")
    nobody = ["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"]
    probe = subprocess.run([*nobody, sys.executable, "-c", "import subprocess, sys, quatlab.check; "
                            "subprocess.run([sys.executable, '-c', 'pass'], check=True)"], capture_output=True, cwd="/")
    drop = nobody if os.geteuid() == 0 and probe.returncode == 0 else \
        ["setpriv", "--bounding-set=-all", "--inh-caps=-all", "--no-new-privs"]
    caps = subprocess.run([*drop, sys.executable, "-c", "print(open('/proc/self/status').read())"],
                          capture_output=True, text=True).stdout
    assert "CapEff:\t0000000000000000" in caps, caps
    home = Path(tempfile.mkdtemp(prefix="quatlab-check-test-"))  # pytest's tmp_path is root's alone
    try:
        home.chmod(0o777)
        path = module(home, SAMPLE.read_text())
        out = subprocess.run([*drop, sys.executable, "-m", "quatlab.cli", "check", str(path), "multiply"],
                             capture_output=True, text=True, timeout=300, cwd=home)
    finally:
        shutil.rmtree(home, ignore_errors=True)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "multiply: all 10 cases passed" in out.stdout
