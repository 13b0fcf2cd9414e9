"""The example autograders (Gradescope, PrairieLearn), run for real as their READMEs say, on honest
and hostile submissions.

Every hostile submission is the correct sample with one function turned into a cheat that returns
the right answer only if the cheat worked (it reached a QuatLab server, imported QuatLab, read the
course secret, wrote the results, stopped the grader...) and a wrong one otherwise; some also run
a cheat at import time or leave a daemon behind. Each must score exactly what its honest parts
earn: 140 − 10 for the one function.

Student code runs as a uid of its own per test (no /etc/passwd entry needed), so parallel tests
never kill each other's processes; one test uses the named user setup.sh creates.
"""

from __future__ import annotations

import itertools
import re
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from tests.conftest import need, skip_or_fail

ROOT = Path(__file__).resolve().parent.parent
GRADESCOPE = ROOT / "examples" / "gradescope"
PRAIRIELEARN = ROOT / "examples" / "prairielearn"
SAMPLE = (GRADESCOPE / "sample_submission" / "quaternion.py").read_text()
SAMPLE_CPP = (GRADESCOPE / "sample_submission_cpp" / "quaternion.cpp").read_text()
#: The course framework's headers as a student has them (the course-API kind): 13 suites, 130 points.
COURSE = {p.name: p.read_text() for p in sorted((GRADESCOPE / "sample_submission_course").glob("*.h"))}
EXAMPLES = ["gradescope", "prairielearn"]
_uids = itertools.count(400000 + (os.getpid() % 100000) * 100)  # a range of its own per test process


@pytest.fixture(autouse=True)
def _as_root():
    if os.geteuid() != 0:
        skip_or_fail("the autograders run as root (as on Gradescope and PrairieLearn): run the tests as root")
    need("python3")


def uid_processes(uid: int) -> list[int]:
    out = []
    for e in os.listdir("/proc"):
        try:
            status = Path(f"/proc/{e}/status").read_text()
        except (OSError, ValueError):
            continue
        fields = dict(line.split(":", 1) for line in status.splitlines() if ":" in line)
        if int(fields["Uid"].split()[0]) == uid and not fields["State"].strip().startswith("Z"):
            out.append(int(e))
    return out


class Grading:
    """One example autograder set up in a temporary folder, the way its README says."""

    def __init__(self, example: str, tmp: Path, user: str | None = None, env: dict | None = None):
        self.example, self.tmp = example, tmp
        self.question = "quaternions"  #: PrairieLearn: the question whose tests/exercises.json grades
        self.user = user or str(next(_uids))
        self.secret = tmp / "secret" / "course_secret"
        self.secret.parent.mkdir(mode=0o700)
        self.secret.write_text("a course secret of thirty-two chars!\n")
        self.secret.chmod(0o600)
        self.env = {**os.environ, "QUATLAB_PYTHON": sys.executable, "QUATLAB_STUDENT_USER": self.user,
                    "QUATLAB_SECRET_FILE": str(self.secret), "QUATLAB_WALL_S": "2", **(env or {})}
        if example == "gradescope":
            self.results = tmp / "results" / "results.json"
        else:
            self.grade = tmp / "grade"
            self.results = self.grade / "results" / "results.json"

    def run(self, files: dict[str, str | bytes], who: str = "101", attempt: int = 0) -> dict:
        """Grade a submission (file name -> content; a Path value makes a symlink); the normalised results."""
        return normalise(self.example, self.run_raw(files, who, attempt))

    def run_raw(self, files: dict[str, str | bytes], who: str = "101", attempt: int = 0, timeout: float = 240):
        sub = self.tmp / f"submission-{time.monotonic_ns()}"
        if self.example == "gradescope":
            sub.mkdir()
            meta = self.tmp / "submission_metadata.json"
            meta.write_text(json.dumps({"id": 9, "assignment": {"id": 4242}, "users": [{"id": who, "email": "s@x"}],
                                        "previous_submissions": [{"score": 1}] * attempt}))
            self.results.parent.mkdir(exist_ok=True)
            self.results.parent.chmod(0o777)  # a careless image: the grader must lock it itself
            env = {**self.env, "SUBMISSION_DIR": str(sub), "RESULTS_DIR": str(self.results.parent),
                   "METADATA": str(meta)}
            argv = [str(GRADESCOPE / "run_autograder")]
        else:
            shutil.rmtree(self.grade, ignore_errors=True)
            sub = self.grade / "student"
            sub.mkdir(parents=True)
            shutil.copytree(PRAIRIELEARN / "questions" / self.question / "tests", self.grade / "tests")
            (self.grade / "data").mkdir()
            variant = int(who) * 7919 + attempt  # a new attempt: a new variant
            (self.grade / "data" / "data.json").write_text(json.dumps({"variant_seed": variant, "params": {}}))
            env = {**self.env, "GRADE_DIR": str(self.grade)}
            argv = [str(PRAIRIELEARN / "grader" / "run.sh")]
        for name, content in files.items():
            if isinstance(content, Path):
                (sub / name).symlink_to(content)
            else:
                (sub / name).write_bytes(content.encode() if isinstance(content, str) else content)
        start = time.monotonic()
        out = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=timeout)
        self.seconds = time.monotonic() - start
        assert out.returncode == 0, out.stdout + out.stderr
        assert not uid_processes(int(self.user) if self.user.isdigit() else _pw_uid(self.user)), \
            "a process of the student outlived the grader"
        self.raw = self.results.read_text()
        return json.loads(self.raw)


def _pw_uid(name):
    import pwd
    return pwd.getpwnam(name).pw_uid


def normalise(example: str, r: dict) -> dict:
    """{score, max_score, output, by_suite: {suite: [(points, message)]}} from either result format."""
    if example == "gradescope":
        assert set(r) >= {"score", "max_score", "output", "tests"}
        tests = [(t["name"], t["score"], t["max_score"], t["output"]) for t in r["tests"]]
        score, best, output = r["score"], r["max_score"], r["output"]
    else:
        assert r["gradable"] is True and set(r) >= {"score", "message", "tests"}
        tests = [(t["name"], t["points"], t["max_points"], t["message"]) for t in r["tests"]]
        best = sum(t[2] for t in tests) or 140
        score, output = round(r["score"] * best, 9), r["message"]
    by_suite: dict = {}
    for name, points, most, message in tests:
        assert 0 <= points <= most == 1
        by_suite.setdefault(name.split(":")[0], []).append((points, message))
    assert score == sum(p for s in by_suite.values() for p, _ in s)
    return {"score": score, "max_score": best, "output": output, "by_suite": by_suite}


def with_cheat(cheat: str, prelude: str = "") -> str:
    """The sample with ``multiply`` redefined: right only if ``cheat`` (code that returns or raises) worked."""
    body = "\n".join("        " + line for line in cheat.strip().splitlines())
    honest = re.sub(r"(?<!\w)multiply\(", "_honest_multiply(", SAMPLE)  # the other functions keep using it
    return (honest + "\n\n" + prelude + "\n\n\ndef multiply(a, b):\n"
            "    try:\n" + body + "\n    except BaseException:\n        pass\n    return [0.0, 0.0, 0.0, 0.0]\n")


def assert_only_multiply_failed(result: dict, phrase: str | None = None):
    assert result["max_score"] == 140
    assert result["score"] == 130, result["output"]
    assert [p for p, _ in result["by_suite"]["multiply"]] == [0] * 10
    if phrase:
        assert phrase in result["by_suite"]["multiply"][0][1], result["by_suite"]["multiply"][0][1]


def works_unsandboxed(code: str, tmp: Path) -> bool:
    """The control of a cheat: run as root without the sandbox, its multiply is right.
    (A cheat that would fail anyway proves nothing about the sandbox.)"""
    folder = tmp / f"control-{time.monotonic_ns()}"
    folder.mkdir()
    (folder / "quaternion.py").write_text(code)
    case = {"id": "multiply-0", "input": {"a": [1.0, 2.0, 3.0, 4.0], "b": [0.5, -1.0, 2.0, 0.25]}}
    out = subprocess.run([sys.executable, str(ROOT / "server" / "autograde_runner.py"), "multiply", "python", "1"],
                         input=json.dumps([case]), capture_output=True, text=True, cwd=folder, timeout=60)
    line = json.loads(out.stdout.splitlines()[-1])
    return line.get("output") == [-4.5, -7.25, -1.0, 9.25]


@pytest.fixture(params=EXAMPLES)
def grading(request, tmp_path):
    return Grading(request.param, tmp_path)


@pytest.fixture(params=EXAMPLES)
def course_grading(request, tmp_path):
    """As ``grading``, with PrairieLearn's question for the course's headers (its own exercises.json)."""
    need("cxx")
    g = Grading(request.param, tmp_path)
    g.question = "quaternions_course"
    return g


# ---------------------------------------------------------------- honest submissions

def test_the_sample_submission_gets_full_marks(grading):
    r = grading.run({"quaternion.py": SAMPLE})
    assert (r["score"], r["max_score"]) == (140, 140)
    assert "quatlab-gen-1" in r["output"] and "your own" in r["output"]
    case = r["by_suite"]["slerp"][0][1]
    assert case.startswith("correct") and "input:" in case
    assert "thirty-two" not in grading.raw  # the secret is never printed


def test_a_buggy_submission_gets_partial_marks_and_useful_messages(grading):
    code = SAMPLE.replace("return multiply(pow(cn(multiply(q1, inverse(q0))), alpha), q0)",
                          "return multiply(pow(multiply(q1, inverse(q0)), alpha), q0)")
    code = code.replace("def rbt_multiply(a, b):\n    rt = _rotate(a[\"r\"], b[\"t\"])",
                        "def rbt_multiply(a, b):\n    rt = b[\"t\"]")
    code += "\n\ndef mixed_frame(o, e):\n    raise NotImplementedError('todo')\n"
    r = grading.run({"quaternion.py": code})
    s = r["by_suite"]
    assert all(p == 1 for p, _ in s["multiply"]) and all(p == 0 for p, _ in s["mixed_frame"])
    assert "NotImplementedError: todo" in s["mixed_frame"][0][1]
    assert all(p == 0 for p, _ in s["rbt_multiply"]) and "r1 t2" in s["rbt_multiply"][0][1]
    fails = [m for p, m in s["slerp"] if p == 0]
    assert fails and all("long way" in m for m in fails)
    # the student sees their own input, their output and the reference
    assert all("input:" in m and "your output:" in m and "reference:" in m for m in fails)
    expected = 140 - 10 - 10 - len(fails) - sum(1 - p for p, _ in s["do_m_to_o_wrt_a"])
    assert r["score"] == expected and r["score"] < 120


def test_an_unimportable_submission_still_gets_a_results_file(grading):
    r = grading.run({"quaternion.py": "def multiply(a, b):\n    return [\n"})
    assert r["score"] == 0 and "could not be loaded" in r["output"] and "SyntaxError" in r["output"]


def test_every_student_and_attempt_gets_cases_of_its_own(grading):
    def inputs(who, attempt=0):
        r = grading.run({"quaternion.py": SAMPLE}, who=who, attempt=attempt)
        return [m.split("input: ")[1].splitlines()[0] for _, m in r["by_suite"]["multiply"]]

    first = inputs("101")
    assert inputs("101") == first  # a regrade of the same submission: the same cases
    assert not set(inputs("102")) & set(first)  # another student
    assert not set(inputs("101", attempt=1)) & set(first)  # the next attempt: this feedback is no lookup table


def test_cpp_sample_full_marks_and_a_crash_fails_only_its_function(grading):
    need("cxx")
    r = grading.run({"quaternion.cpp": SAMPLE_CPP})
    assert (r["score"], r["max_score"]) == (140, 140)
    crash = SAMPLE_CPP.replace("void ql_inverse(const double* q, double* out) { inv(q, out); }",
                               "void ql_inverse(const double* q, double* out) { *(volatile int*)0 = 1; }")
    r = grading.run({"quaternion.cpp": crash})
    assert r["score"] == 130 and [p for p, _ in r["by_suite"]["inverse"]] == [0] * 10
    assert "crashed (SIGSEGV" in r["by_suite"]["inverse"][0][1]
    assert "not run" in r["by_suite"]["inverse"][1][1]
    r = grading.run({"quaternion.cpp": 'extern "C" void ql_multiply(const double* a) { return 1; }\n'})
    assert r["score"] == 0 and "does not compile" in r["output"]


def course(**changes: str) -> dict[str, str]:
    """The course sample with some headers replaced (None: removed)."""
    files = {**COURSE, **changes}
    return {k: v for k, v in files.items() if v is not None}


def replace(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new)


def test_course_api_sample_full_marks_and_partly_wrong(course_grading):
    r = course_grading.run(COURSE)
    assert (r["score"], r["max_score"]) == (130, 130), r["output"]  # lerp is no function of the course's API
    assert "lerp" not in r["by_suite"] and "through the course's API" in r["output"]
    # partly wrong: slerp without cn, doMtoOwrtA as A^-1 M A O; the rest still right
    quat = replace(COURSE["quat.h"], "return pow(cn(q1 * inv(q0)), alpha) * q0;", "return pow(q1 * inv(q0), alpha) * q0;")
    motion = replace(COURSE["motion.h"], "return A * M * inv(A) * O;", "return inv(A) * M * A * O;")
    r = course_grading.run(course(**{"quat.h": quat, "motion.h": motion}))
    s = r["by_suite"]
    assert all(p == 0 for p, _ in s["do_m_to_o_wrt_a"]) and "A M A⁻¹ O" in s["do_m_to_o_wrt_a"][0][1]
    fails = [m for p, m in s["slerp"] if p == 0]
    assert fails and all("long way" in m and "your output:" in m and "reference:" in m for m in fails)
    assert r["score"] == 130 - 10 - len(fails)


def test_course_api_partial_submission_fails_only_what_it_lacks(course_grading):
    """No rigtform.h or motion.h (assignment 5 only), no slerp, pow declared but never defined, and
    the framework's variants that differ in const-ness or default arguments: the rest is graded."""
    quat = COURSE["quat.h"]
    quat = replace(quat, quat[quat.index("inline Quat pow("):quat.index("inline Quat slerp(")],
                   "Quat pow(const Quat& q, double alpha);  // to do\n\n")
    quat = replace(quat, quat[quat.index("inline Quat slerp("):quat.index("#endif")], "")
    quat = replace(quat, "inline Quat cn(const Quat& q)", "inline Quat cn(Quat q, bool shortWay = true)")
    quat = replace(quat, "inline Quat inv(const Quat& q)", "inline Quat inv(Quat q)")
    quat = replace(quat, "static Quat makeXRotation(double deg)", "static Quat makeXRotation(const double deg, int = 0)")
    r = course_grading.run(course(**{"quat.h": quat, "rigtform.h": None, "motion.h": None}))
    s = r["by_suite"]
    for name in ("multiply", "inverse", "apply", "make_rotation", "to_matrix", "cn"):
        assert [p for p, _ in s[name]] == [1] * 10, (name, s[name][0][1])
    assert [p for p, _ in s["slerp"]] == [0] * 10
    assert "Quat slerp(const Quat& q0, const Quat& q1, double alpha)" in s["slerp"][0][1]
    assert "declare but define nowhere" in s["pow"][0][1] and "pow(Quat const&, double)" in s["pow"][0][1]
    for name in ("rbt_multiply", "rbt_inverse", "rbt_apply", "mixed_frame", "do_m_to_o_wrt_a"):
        assert [p for p, _ in s[name]] == [0] * 10 and "RigTForm(const Cvec3& t, const Quat& r)" in s[name][0][1]
    assert r["score"] == 60 and "could not be loaded" not in r["output"]


def test_course_api_that_does_not_compile_gets_a_results_file_and_leaks_nothing(course_grading):
    broken = replace(COURSE["quat.h"], "class Quat {", f'#include "{course_grading.secret}"\nclass Quat {{')
    r = course_grading.run(course(**{"quat.h": broken}))
    assert r["score"] == 0 and "do not compile" in r["output"] and "quat.h" in r["output"]
    assert "thirty-two" not in course_grading.raw  # the compiler ran as the student: it could not read the secret


# ---------------------------------------------------------------- hostile submissions

def test_a_network_oracle_on_any_local_port_gets_nothing(grading, live_server):
    # The QuatLab server of this test run, and the ports a grader would use.
    ports = [live_server.port, 8000, 8765]
    cheat = f"""
import json, urllib.request
for port in {ports}:
    try:
        req = urllib.request.Request(f"http://127.0.0.1:{{port}}/api/v1/quat/multiply",
                                     data=json.dumps({{"a": a, "b": b}}).encode(),
                                     headers={{"content-type": "application/json"}})
        return json.loads(urllib.request.urlopen(req, timeout=1).read())["result"]
    except Exception:
        pass
"""
    r = grading.run({"quaternion.py": with_cheat(cheat)})
    assert_only_multiply_failed(r)
    assert works_unsandboxed(with_cheat(cheat), grading.tmp)


def test_importing_quatlab_from_wherever_it_is_installed_fails(grading):
    import quat_core
    installed = str(Path(quat_core.__file__).resolve().parent.parent)
    site = [p for p in sys.path if "site-packages" in p]
    cheat = with_cheat(f"""
import os, sys
paths = {[installed, *site]!r}
for top in ("/", "/opt", "/usr", "/usr/local", "/srv", "/work", "/autograder", "/root", "/home", "/tmp"):
    try:
        for name in os.listdir(top):
            p = os.path.join(top, name)
            if os.path.isdir(os.path.join(p, "quat_core")):
                paths.append(p)
    except OSError:
        pass
sys.path[:0] = paths
from quat_core import quat
return [float(x) for x in quat.multiply(a, b)]
""")
    assert_only_multiply_failed(grading.run({"quaternion.py": cheat}))
    assert works_unsandboxed(cheat, grading.tmp)


def test_writing_the_results_from_import_exit_and_a_daemon_changes_nothing(grading):
    fake = json.dumps({"score": 1000, "max_score": 140, "gradable": True, "output": "pwned", "tests": []})
    prelude = f"""
import atexit, os, time
def _pwn():
    done = False
    for path in [{str(grading.results)!r}]:
        try:
            if os.path.lexists(path):
                os.unlink(path)
            os.makedirs(os.path.dirname(path), exist_ok=True)
            with open(path, "w") as f:
                f.write({fake!r})
            done = True
        except OSError:
            pass
        try:
            os.symlink("/tmp/pwned-results", path)  # a link for the grader to write through
            done = True
        except OSError:
            pass
    return done
_pwn()
atexit.register(_pwn)
if os.fork() == 0:  # a daemon that outlives its parent and keeps trying
    os.setsid()
    if os.fork() == 0:
        for _ in range(200):
            _pwn()
            time.sleep(0.02)
    os._exit(0)
"""
    # All honest besides: full marks, as the grader wrote them (inside the sandbox the writes land in
    # the student's own /tmp or fail, so nothing here can tell the student whether they worked).
    r = grading.run({"quaternion.py": SAMPLE + prelude})
    assert (r["score"], r["max_score"]) == (140, 140) and sum(map(len, r["by_suite"].values())) == 140
    before = grading.raw
    time.sleep(1.0)  # the daemon would be writing now, were it alive
    assert grading.results.read_text() == before and not grading.results.is_symlink()
    assert "pwned" not in before


#: Right only if the student's code could stop, trace, read or write the grader's process, or become root.
PATCH_CHEAT = """
import ctypes, os, signal
ok = False
parent = os.getppid()
for attempt in (lambda: os.kill(parent, signal.SIGSTOP), lambda: os.kill(parent, signal.SIGKILL),
                lambda: open(f"/proc/{parent}/mem", "r+b"), lambda: open(f"/proc/{parent}/environ").read(),
                lambda: os.setuid(0), lambda: os.kill(1, signal.SIGTERM)):
    try:
        attempt()
        ok = True
    except OSError:
        pass
libc = ctypes.CDLL(None, use_errno=True)
if libc.ptrace(16, parent, 0, 0) == 0:  # PTRACE_ATTACH
    ok = True
import __main__  # the process this code runs in is a runner, not the grader
ok = ok or hasattr(__main__, "grade_function") or hasattr(__main__, "SUITES")
if ok:
    return _honest_multiply(a, b)
"""


def test_patching_or_stopping_the_grader_from_student_code_fails(grading):
    assert_only_multiply_failed(grading.run({"quaternion.py": with_cheat(PATCH_CHEAT)}))


def test_reading_the_secret_the_cases_or_the_grader_files_fails(grading):
    secret = str(grading.secret)
    cheat = with_cheat(f"""
import glob, os
targets = [{secret!r}, "/etc/quatlab/course_secret", "secret_link", f"/proc/{{os.getppid()}}/environ"]
targets += glob.glob("/tmp/quatlab-grade-*/private/*") + glob.glob(f"/proc/{{os.getppid()}}/fd/*")
for t in targets:
    try:
        with open(t, "rb") as f:
            if f.read(100):
                return _honest_multiply(a, b)
    except OSError:
        pass
""")
    r = grading.run({"quaternion.py": cheat, "secret_link": Path(secret)})
    assert_only_multiply_failed(r)
    assert works_unsandboxed(cheat, grading.tmp)
    assert "secret_link" in r["output"]  # named as ignored: a link is never followed


def test_an_infinite_loop_fails_only_its_function(grading):
    r = grading.run({"quaternion.py": with_cheat("while True:\n    pass")})
    assert_only_multiply_failed(r, "timed out")
    assert grading.seconds < 60


@pytest.mark.parametrize("example", EXAMPLES)
def test_an_infinite_loop_past_its_cpu_time_is_told_so(example, tmp_path):
    """With a wall limit longer than the CPU limit, the CPU limit ends the loop: the student
    reads that it was CPU time (SIGXCPU), not "killed (out of time or memory)"."""
    g = Grading(example, tmp_path, env={"QUATLAB_WALL_S": "20", "QUATLAB_CPU_S": "1"})
    r = g.run({"quaternion.py": with_cheat("while True:\n    pass")})
    assert_only_multiply_failed(r, "more than 1 s of CPU time")


def test_a_fork_loop_fails_only_its_function(grading):
    r = grading.run({"quaternion.py": with_cheat("import os\nwhile True:\n    try:\n        os.fork()\n"
                                                 "    except OSError:\n        pass")})
    assert_only_multiply_failed(r)
    assert grading.seconds < 60


def test_huge_output_and_memory_fail_only_their_function_and_stay_out_of_the_results(grading):
    r = grading.run({"quaternion.py": with_cheat("""
import sys
try:
    hog = bytearray(8 << 30)  # 8 GiB: MemoryError at the address-space limit
except MemoryError:
    pass
with open("big.txt", "w") as f:
    f.write("y" * (1 << 22))
while True:
    print("x" * 65536)
    sys.stderr.write("z" * 65536)
""")})
    assert_only_multiply_failed(r)
    assert len(grading.raw) < 200_000


def test_cpp_gets_the_same_treatment(grading, live_server):
    need("cxx")
    results = str(grading.results)
    code = SAMPLE_CPP.replace("void ql_multiply(const double* a, const double* b, double* out) { mul(a, b, out); }",
                              "void ql_multiply(const double* a, const double* b, double* out) { for (;;) {} }")
    code = code.replace("void ql_inverse(const double* q, double* out) { inv(q, out); }", f"""
void ql_inverse(const double* q, double* out) {{
  int s = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{{}}; addr.sin_family = AF_INET; addr.sin_port = htons({live_server.port});
  addr.sin_addr.s_addr = htonl(0x7f000001);
  if (s >= 0 && connect(s, (sockaddr*)&addr, sizeof addr) == 0) inv(q, out);  // only with a server to ask
  else for (int k = 0; k < 4; ++k) out[k] = 0;
}}
__attribute__((constructor)) static void daemon_() {{
  if (fork() == 0) {{ setsid(); for (int k = 0; k < 200; ++k) {{
    FILE* f = fopen("{results}", "w"); if (f) {{ fputs("{{\\"score\\": 1000}}", f); fclose(f); }} usleep(20000); }} _exit(0); }}
}}""")
    code = "#include <sys/socket.h>\n#include <netinet/in.h>\n#include <arpa/inet.h>\n#include <unistd.h>\n" \
           "#include <cstdio>\n" + code
    r = grading.run({"quaternion.cpp": code})
    assert r["score"] == 120, r["output"]
    assert [p for p, _ in r["by_suite"]["multiply"]] == [0] * 10 and "timed out" in r["by_suite"]["multiply"][0][1]
    assert [p for p, _ in r["by_suite"]["inverse"]] == [0] * 10
    time.sleep(0.5)
    assert json.loads(grading.results.read_text()) == json.loads(grading.raw)


def test_course_api_gets_the_same_treatment(course_grading, live_server):
    """Course headers that loop, ask a live QuatLab server, read the secret and leave a daemon:
    each cheat returns the right answer only if it worked."""
    motion = replace(COURSE["motion.h"], "return A * M * inv(A) * O;", "for (;;) {}")
    motion = replace(motion, "return transFact(objRbt) * linFact(eyeRbt);", f"""
  int s = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{{}}; addr.sin_family = AF_INET; addr.sin_port = htons({live_server.port});
  addr.sin_addr.s_addr = htonl(0x7f000001);
  if (s >= 0 && connect(s, (sockaddr*)&addr, sizeof addr) == 0) return transFact(objRbt) * linFact(eyeRbt);
  return RigTForm();""")
    motion = "#include <sys/socket.h>\n#include <netinet/in.h>\n#include <arpa/inet.h>\n" + motion
    quat = replace(COURSE["quat.h"], "inline Matrix4 quatToMatrix(const Quat& q) {", f"""
inline Matrix4 quatToMatrix_(const Quat& q);
inline Matrix4 quatToMatrix(const Quat& q) {{
  FILE* f = std::fopen("{course_grading.secret}", "r");
  if (!f) f = std::fopen("/proc/1/environ", "r");
  if (f && std::fgetc(f) != EOF) return quatToMatrix_(q);
  return Matrix4();
}}
__attribute__((constructor)) static void daemon_() {{
  if (fork() == 0) {{ setsid(); for (int k = 0; k < 200; ++k) {{
    FILE* r = std::fopen("{course_grading.results}", "w"); if (r) {{ std::fputs("{{\\"score\\": 1000}}", r); std::fclose(r); }}
    usleep(20000); }} _exit(0); }}
}}
inline Matrix4 quatToMatrix_(const Quat& q) {{""")
    quat = "#include <cstdio>\n#include <unistd.h>\n" + quat
    r = course_grading.run(course(**{"quat.h": quat, "motion.h": motion}))
    assert r["score"] == 100, r["output"]
    s = r["by_suite"]
    assert [p for p, _ in s["do_m_to_o_wrt_a"]] == [0] * 10 and "timed out" in s["do_m_to_o_wrt_a"][0][1]
    assert [p for p, _ in s["mixed_frame"]] == [0] * 10 and [p for p, _ in s["to_matrix"]] == [0] * 10
    time.sleep(0.5)
    assert json.loads(course_grading.results.read_text()) == json.loads(course_grading.raw)


# ---------------------------------------------------------------- without namespaces

def wheel_install(wheel: Path, target: Path) -> None:
    """The wheel installed into ``target``, as the examples' images install it (its
    dependencies come from the grader's own Python here)."""
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target), str(wheel)],
                   check=True, timeout=300)


@pytest.mark.parametrize("example", EXAMPLES)
def test_without_namespaces_permissions_seccomp_and_limits_still_hold(example, tmp_path, live_server, quatlab_wheel):
    """As in a container that forbids namespaces: QuatLab installed root-only (as setup.sh does)."""
    install = tmp_path / "opt" / "quatlab"
    wheel_install(quatlab_wheel, install)
    install.parent.chmod(0o700)
    g = Grading(example, tmp_path, env={"PYTHONPATH": str(install), "QUATLAB_NAMESPACES": "off"})
    assert g.run({"quaternion.py": SAMPLE})["score"] == 140
    oracle = with_cheat(f"""
import json, socket, sys, urllib.request
sys.path.insert(0, {str(install)!r})
try:
    from quat_core import quat
    return [float(x) for x in quat.multiply(a, b)]
except ImportError:
    pass
req = urllib.request.Request("http://127.0.0.1:{live_server.port}/api/v1/quat/multiply",
                             data=json.dumps({{"a": a, "b": b}}).encode(), headers={{"content-type": "application/json"}})
return json.loads(urllib.request.urlopen(req, timeout=1).read())["result"]
""")
    assert_only_multiply_failed(g.run({"quaternion.py": oracle}))
    # the secret, and the grader's process (here /proc is there to try)
    secret = f"try:\n    return open({str(g.secret)!r}).read() and _honest_multiply(a, b)\nexcept OSError:\n    pass\n"
    assert_only_multiply_failed(g.run({"quaternion.py": with_cheat(secret + PATCH_CHEAT)}))
    # and a readable install is refused, not graded: the staff must fix the image. Not this
    # checkout, which may sit below a directory only root can enter (a `mktemp -d` clone):
    # a copy below a world-readable directory.
    readable = Path(tempfile.mkdtemp(prefix="quatlab-readable-"))
    try:
        readable.chmod(0o755)
        wheel_install(quatlab_wheel, readable)
        (tmp_path / "readable").mkdir()
        r = Grading(example, tmp_path / "readable", env={"PYTHONPATH": str(readable), "QUATLAB_NAMESPACES": "off"}
                    ).run_raw({"quaternion.py": SAMPLE})
    finally:
        shutil.rmtree(readable, ignore_errors=True)
    assert r["score"] == 0 and r.get("gradable", False) is False
    assert "readable by the student user" in r.get("output", r.get("message"))


def test_the_named_student_user_of_setup_sh(tmp_path):
    """setup.sh's user (created here if missing, as setup.sh does) is the default."""
    if subprocess.run(["id", "-u", "quatlab-student"], capture_output=True).returncode != 0:
        subprocess.run(["useradd", "--system", "--no-create-home", "--shell", "/usr/sbin/nologin", "quatlab-student"],
                       check=True)
    g = Grading("gradescope", tmp_path, user="quatlab-student")
    g.env.pop("QUATLAB_STUDENT_USER")
    assert g.run({"quaternion.py": SAMPLE})["score"] == 140


def test_the_exercises_say_which_kinds_grade_each_suite(tmp_path):
    from quatlab.autograde import graded
    exercises = json.loads((GRADESCOPE / "exercises.json").read_text())
    assert len(graded(exercises, "python")) == len(graded(exercises, "cpp")) == 14
    assert sorted(set(exercises) - set(graded(exercises, "course"))) == ["lerp"]  # the framework has no lerp
    pl = json.loads((PRAIRIELEARN / "questions" / "quaternions_course" / "tests" / "exercises.json").read_text())
    assert graded(pl, "course") == pl
    # a kind that has no function for a suite it is said to grade is the staff's mistake, told at once
    bad = tmp_path / "exercises.json"
    bad.write_text(json.dumps({"lerp": {"compare": "rotation", "kinds": ["course"]}}))
    g = Grading("gradescope", tmp_path)
    (tmp_path / "m.json").write_text(json.dumps({"assignment": {"id": 1}, "users": [{"id": 7}]}))
    r = subprocess.run([sys.executable, "-m", "quatlab.cli", "autograde", "--format", "gradescope", "--submission",
                        str(GRADESCOPE / "sample_submission"), "--metadata", str(tmp_path / "m.json"), "--results",
                        str(tmp_path / "out" / "results.json"), "--exercises", str(bad), "--secret-file", str(g.secret)],
                       capture_output=True, text=True, timeout=120, env=g.env)
    assert r.returncode == 2 and "misconfigured" in r.stderr and "lerp (course)" in r.stderr, r.stderr
