"""Grade a student's quaternion functions against a QuatLab server; write Gradescope's results.json.

For each exercise below: fetch seeded cases (``GET /api/v1/grade/SUITE/cases``),
call the student's function of the same name on each case's ``input``
(as keyword arguments), post the outputs (``POST /api/v1/grade/SUITE
?format=gradescope``) and merge the replies into one results.json. Only the
standard library is used, so any Python 3 image can run it.

The submission is ``quaternion.py`` (Python functions named after the suites) or
``quaternion.cpp`` (``extern "C"`` functions ``ql_<suite>`` on plain arrays, compiled
here with ``c++``). A function that is missing, or raises, fails its cases with the
reason in the test output; the submission still gets a score. (A C++ crash takes the
grader down with it: run_autograder then writes a results.json that says so.) Edit ``EXERCISES`` to change
what is graded and how (``compare``: "exact" where the sign of a quaternion
matters, as after cn; "rotation" where q and -q are both right).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import sys
import time
import traceback
import urllib.error
import urllib.request

#: suite -> (compare mode, number of cases). The student's function has the suite's name.
EXERCISES = {
    "multiply": ("exact", 10),
    "inverse": ("exact", 10),
    "apply": ("exact", 10),
    "make_rotation": ("exact", 10),
    "to_matrix": ("exact", 10),
    "pow": ("exact", 10),
    "cn": ("exact", 10),
    "slerp": ("exact", 10),  # the book's slerp has a definite sign: pow(cn(q1 q0^-1), a) q0
    "lerp": ("rotation", 10),
    "rbt_multiply": ("rotation", 10),
    "rbt_inverse": ("rotation", 10),
    "rbt_apply": ("exact", 10),
    "mixed_frame": ("exact", 10),
    "do_m_to_o_wrt_a": ("rotation", 10),
}
#: The same cases for every student (change it per assignment or per term).
SEED = int(os.environ.get("QUATLAB_SEED", "2026"))
MODULE = "quaternion.py"


def call_api(url, path, body=None, timeout=60.0):
    req = urllib.request.Request(url.rstrip("/") + "/api/v1" + path,
                                 data=None if body is None else json.dumps(body).encode(),
                                 headers={"content-type": "application/json"})
    with urllib.request.urlopen(req, timeout=timeout) as reply:
        return json.loads(reply.read())


def wait_for(url, seconds=30.0):
    """Wait until the server answers /version (it may have just been started)."""
    deadline = time.monotonic() + seconds
    while True:
        try:
            return call_api(url, "/version", timeout=5)
        except (urllib.error.URLError, OSError):
            if time.monotonic() > deadline:
                raise
            time.sleep(0.25)


def load_student(directory):
    """The student's functions: quaternion.py imported, or quaternion.cpp compiled and wrapped."""
    if not os.path.exists(os.path.join(directory, MODULE)) and os.path.exists(os.path.join(directory, CPP)):
        return CppStudent(os.path.join(directory, CPP))
    path = os.path.join(directory, MODULE)
    spec = importlib.util.spec_from_file_location("student_quaternion", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# ---------------------------------------------------------------- C++ submissions
# The student's extern "C" functions take plain arrays (see sample_submission_cpp/): a
# quaternion double[4], a Cvec4 double[4], an RBT t[3] then r[4], a 4x4 matrix double[16]
# row-major; results go to out-parameters. SIGNATURES: suite -> (argument kinds, result kind).
CPP = "quaternion.cpp"
SIGNATURES = {
    "multiply": (("q", "q"), "q"), "inverse": (("q",), "q"), "apply": (("q", "v4"), "v4"),
    "make_rotation": (("char", "d"), "q"), "to_matrix": (("q",), "m4"), "pow": (("q", "d"), "q"),
    "cn": (("q",), "q"), "slerp": (("q", "q", "d"), "q"), "lerp": (("q", "q", "d"), "q"),
    "rbt_multiply": (("rbt", "rbt"), "rbt"), "rbt_inverse": (("rbt",), "rbt"),
    "rbt_apply": (("rbt", "v4"), "v4"), "mixed_frame": (("rbt", "rbt"), "rbt"),
    "do_m_to_o_wrt_a": (("rbt", "rbt", "rbt"), "rbt"),
}


class CppStudent:
    """quaternion.cpp compiled to a shared library; each ``ql_<suite>`` wrapped as ``<suite>(**input)``."""

    def __init__(self, source):
        import ctypes
        import subprocess
        import tempfile

        self._c = ctypes
        lib = os.path.join(tempfile.mkdtemp(prefix="quatlab-"), "libstudent.so")
        compiler = os.environ.get("CXX", "c++")
        out = subprocess.run([compiler, "-std=c++17", "-O2", "-shared", "-fPIC", "-o", lib, source],
                             capture_output=True, text=True)
        if out.returncode != 0:
            raise RuntimeError(f"{CPP} does not compile:\n{out.stderr[-3000:]}")
        self._lib = ctypes.CDLL(lib)

    def __getattr__(self, suite):
        if suite not in SIGNATURES or not hasattr(self._lib, "ql_" + suite):
            raise AttributeError(suite)
        kinds, result = SIGNATURES[suite]
        fn = getattr(self._lib, "ql_" + suite)
        c = self._c

        def arrays(values):
            return [(c.c_double * len(v))(*v) for v in values]

        def call(**inputs):
            args = []
            for kind, value in zip(kinds, inputs.values()):
                if kind == "rbt":
                    args += arrays([value["t"], value["r"]])
                elif kind == "char":
                    args.append(c.c_char(value.encode()))
                elif kind == "d":
                    args.append(c.c_double(value))
                else:
                    args += arrays([value])
            outs = arrays([[0.0] * 3, [0.0] * 4] if result == "rbt" else [[0.0] * (16 if result == "m4" else 4)])
            fn(*args, *outs)
            if result == "rbt":
                return {"t": list(outs[0]), "r": list(outs[1])}
            if result == "m4":
                return [list(outs[0][4 * i:4 * i + 4]) for i in range(4)]
            return list(outs[0])

        return call


def plain(value):
    """The student's output as JSON would carry it (tuples become lists; odd objects fail later)."""
    return json.loads(json.dumps(value, default=lambda o: repr(o)))


def grade_suite(url, module, suite, compare, n):
    cases = call_api(url, f"/grade/{suite}/cases?seed={SEED}&n={n}")["cases"]
    fn = getattr(module, suite, None)
    answers, raised = [], {}
    for case in cases:
        if fn is None:
            raised[case["id"]] = f"your submission has no function {suite}() (ql_{suite} in C++)"
            continue
        try:
            answers.append({"id": case["id"], "output": plain(fn(**case["input"]))})
        except Exception as exc:  # the student's bug: report it on this case, go on
            raised[case["id"]] = f"{suite}({', '.join(case['input'])}) raised {type(exc).__name__}: {exc}"
    body = {"seed": SEED, "n": n, "compare": compare, "answers": answers}
    reply = call_api(url, f"/grade/{suite}?format=gradescope", body)
    for test, case in zip(reply["tests"], cases):
        test["name"] = f"{suite}: case {case['id']}"
        if case["id"] in raised:
            test["output"] = raised[case["id"]] + "\ninput: " + json.dumps(case["input"])
        elif test["score"] < test["max_score"]:
            test["output"] += "\ninput: " + json.dumps(case["input"])
    return reply


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--submission", required=True, help="the folder holding the student's quaternion.py")
    parser.add_argument("--results", required=True, help="where to write results.json")
    parser.add_argument("--url", default="http://127.0.0.1:8000", help="the QuatLab server")
    args = parser.parse_args(argv)

    results = {"score": 0, "max_score": sum(n for _, n in EXERCISES.values()), "output": "", "tests": []}
    try:
        version = wait_for(args.url)
        module = load_student(args.submission)
    except (urllib.error.URLError, OSError) as exc:
        results["output"] = f"The grading server at {args.url} could not be reached ({exc}); tell the course staff."
    except Exception:  # the submission does not even import (or compile)
        results["output"] = f"Your {MODULE} (or {CPP}) could not be loaded:\n{traceback.format_exc(limit=3)}"
    else:
        lines = [f"Graded by QuatLab API {version['api']} (package {version['package']}, "
                 f"cases {version['generator']}, seed {SEED})."]
        for suite, (compare, n) in EXERCISES.items():
            reply = grade_suite(args.url, module, suite, compare, n)
            results["score"] += reply["score"]
            results["tests"].extend(reply["tests"])
            lines.append(reply["output"].splitlines()[0])
        results["output"] = "\n".join(lines)
    with open(args.results, "w", encoding="utf-8") as f:
        json.dump(results, f, indent=2)
    print(f"score {results['score']} / {results['max_score']} -> {args.results}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
