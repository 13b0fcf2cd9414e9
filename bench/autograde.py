"""Seconds per submission of the example Gradescope autograder, graded in a row, as deployed.

    sudo .venv/bin/python bench/autograde.py [--submissions 40] [--cpp 5] [--course 5]

Runs ``examples/gradescope/run_autograder`` (``quatlab autograde``: per-student cases,
14 sandboxed functions of 10 cases each) once per submission, each a different student, on the
correct sample submission (Python), then the C++ sample, then the course-API sample (the course
framework's headers: 13 functions, the driver compiled in the sandbox); prints the spread of the
wall time per submission beside its floors: the grader's own start (``python -c "import
quatlab.api.grade"``), 14 bare starts of the student's Python (``python3 -I -c pass``), the least
any sandboxed per-function design pays, and for the course kind the compile of its driver alone,
unsandboxed. Root is needed (the grader drops to the student user itself).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from bench._common import machine  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "gradescope"


def spread(label: str, seconds: list[float]) -> str:
    return (f"{label}: median {statistics.median(seconds):.2f} s, mean {statistics.mean(seconds):.2f} s, "
            f"min {min(seconds):.2f} s, max {max(seconds):.2f} s (n={len(seconds)})")


CPU: list[float] = []  #: CPU seconds (user + system, the whole process tree) of each timed run


def timed(argv, env=None) -> float:
    """Wall seconds of one run; its CPU seconds go to CPU (less hurt by a loaded machine than wall time)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.monotonic()
    subprocess.run(argv, env=env, check=True, capture_output=True)
    wall = time.monotonic() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    CPU.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return wall


def grade_in_a_row(submission: Path, count: int, tmp: Path, uid: int, first_user: int,
                   full: int = 140) -> list[float]:
    secret = tmp / "course_secret"
    secret.write_text("a benchmark course secret, 32 chars\n")
    secret.chmod(0o600)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "QUATLAB_PYTHON": sys.executable, "QUATLAB_STUDENT_USER": str(uid),
           "QUATLAB_SECRET_FILE": str(secret), "SUBMISSION_DIR": str(submission), "RESULTS_DIR": str(tmp / "out"),
           "METADATA": str(tmp / "metadata.json")}
    seconds = []
    CPU.clear()
    for k in range(count):
        (tmp / "metadata.json").write_text(json.dumps({"assignment": {"id": 1}, "users": [{"id": first_user + k}]}))
        seconds.append(timed([str(EXAMPLE / "run_autograder")], env))
        results = json.loads((tmp / "out" / "results.json").read_text())
        assert results["score"] == results["max_score"] == full, results["output"]
    return seconds, list(CPU)


def compile_driver_alone(tmp: Path, runs: int = 3) -> list[float]:
    """The compile of the course sample's driver, as the grader runs it, outside the sandbox."""
    from quatlab import course_api
    folder = tmp / "course-floor"
    shutil.copytree(EXAMPLE / "sample_submission_course", folder)
    (folder / course_api.DRIVER).write_text(course_api.driver_source(os.listdir(folder)))
    cxx = os.environ.get("CXX", "/usr/bin/c++")
    seconds = []
    for _ in range(runs):
        start = time.monotonic()
        subprocess.run(course_api.compile_argv(cxx), cwd=folder, check=True, capture_output=True)
        seconds.append(time.monotonic() - start)
    return seconds


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--submissions", type=int, default=40)
    parser.add_argument("--cpp", type=int, default=5, help="C++ submissions after the Python ones (0: none)")
    parser.add_argument("--course", type=int, default=5, help="course-API submissions after those (0: none)")
    parser.add_argument("--uid", type=int, default=390000 + os.getpid() % 10000)
    args = parser.parse_args()
    if os.geteuid() != 0:
        raise SystemExit("run as root: the autograder drops to the student user itself")
    print(machine("start"))
    CPU.clear()
    floor_grader = [timed([sys.executable, "-c", "import quatlab.api.grade, quatlab.api.suites"],
                          {**os.environ, "PYTHONPATH": str(ROOT)}) for _ in range(3)]
    floor_grader_cpu = list(CPU)
    floor_student = [sum(timed(["/usr/bin/python3", "-I", "-c", "pass"]) for _ in range(14)) for _ in range(3)]
    with tempfile.TemporaryDirectory() as tmp:
        py, py_cpu = grade_in_a_row(EXAMPLE / "sample_submission", args.submissions, Path(tmp), args.uid, 1000)
        cpp, cpp_cpu = (grade_in_a_row(EXAMPLE / "sample_submission_cpp", args.cpp, Path(tmp), args.uid, 5000)
                        if args.cpp else ([], []))
        course, course_cpu = (grade_in_a_row(EXAMPLE / "sample_submission_course", args.course, Path(tmp), args.uid,
                                             8000, full=130) if args.course else ([], []))
        floor_compile = compile_driver_alone(Path(tmp)) if args.course else []
    print(spread("floor: the grader's start (import QuatLab's grading), wall", floor_grader))
    print(spread("              the same, CPU", floor_grader_cpu))
    print(spread("floor: 14 bare starts of the student's python3 -I, wall", floor_student))
    print(spread("Python submissions graded in a row (140 cases each), wall", py))
    print(spread("              the same, CPU (grader and student processes)", py_cpu))
    if cpp:
        print(spread("C++ submissions graded in a row (compile included), wall", cpp))
        print(spread("              the same, CPU", cpp_cpu))
    if course:
        print(spread("floor: compiling the course driver alone (unsandboxed), wall", floor_compile))
        print(spread("course-API submissions graded in a row (compile included, 130 cases), wall", course))
        print(spread("              the same, CPU", course_cpu))
    print(f"total {sum(py) + sum(cpp) + sum(course):.1f} s for {len(py) + len(cpp) + len(course)} submissions")
    print(machine("end"))


if __name__ == "__main__":
    main()
