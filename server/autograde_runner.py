"""The student side of the autograder: runs inside the sandbox, as the student, with no QuatLab.

``server/autograde.py`` copies this file into the sandbox and runs it once per
graded function::

    python3 -I runner.py SUITE KIND FD  < inputs.json

It reads ``[{id, input}, ...]`` on stdin, loads the student's function (``KIND``
``python``: ``SUITE`` from ``quaternion.py``; ``cpp``: ``ql_SUITE`` from
``libstudent.so``), calls it on each input and writes one JSON line per case to
file descriptor ``FD``: ``{"id", "output"}`` or ``{"id", "error"}``, or one
``{"load_error"}`` line when the function cannot be loaded. Each line is flushed
at once, so the cases answered before a crash or a timeout still count.

Standard library only (it runs under the student's Python, which has no
QuatLab), and trusted with nothing: whatever the student's code does to this
process only changes the student's own answers, which the grader reads as
untrusted text afterwards.
"""

import ctypes
import importlib.util
import json
import os
import sys
import traceback

MODULE = "quaternion.py"
LIBRARY = "./libstudent.so"
MAX_MESSAGE = 2000

# C++ submissions: extern "C" ql_<suite> on plain arrays (examples/gradescope/sample_submission_cpp):
# a quaternion or Cvec4 double[4], an RBT t[3] then r[4], a 4x4 matrix double[16] row-major;
# results go to out-parameters. suite -> (argument kinds, result kind).
SIGNATURES = {
    "multiply": (("q", "q"), "q"), "inverse": (("q",), "q"), "apply": (("q", "v4"), "v4"),
    "make_rotation": (("char", "d"), "q"), "to_matrix": (("q",), "m4"), "pow": (("q", "d"), "q"),
    "cn": (("q",), "q"), "slerp": (("q", "q", "d"), "q"), "lerp": (("q", "q", "d"), "q"),
    "rbt_multiply": (("rbt", "rbt"), "rbt"), "rbt_inverse": (("rbt",), "rbt"),
    "rbt_apply": (("rbt", "v4"), "v4"), "mixed_frame": (("rbt", "rbt"), "rbt"),
    "do_m_to_o_wrt_a": (("rbt", "rbt", "rbt"), "rbt"),
}


def python_function(suite):
    if not os.path.exists(MODULE):
        raise LookupError(f"your submission has no {MODULE}")
    sys.path.insert(0, os.getcwd())  # the student's own helper modules
    spec = importlib.util.spec_from_file_location("quaternion", MODULE)
    module = importlib.util.module_from_spec(spec)
    sys.modules["quaternion"] = module
    spec.loader.exec_module(module)
    fn = getattr(module, suite, None)
    if not callable(fn):
        raise LookupError(f"your {MODULE} has no function {suite}()")
    return fn


def cpp_function(suite):
    lib = ctypes.CDLL(LIBRARY)
    if suite not in SIGNATURES or not hasattr(lib, "ql_" + suite):
        raise LookupError(f"your quaternion.cpp has no extern \"C\" function ql_{suite}")
    kinds, result = SIGNATURES[suite]
    fn = getattr(lib, "ql_" + suite)

    def arrays(values):
        return [(ctypes.c_double * len(v))(*v) for v in values]

    def call(**inputs):
        args = []
        for kind, value in zip(kinds, inputs.values()):
            if kind == "rbt":
                args += arrays([value["t"], value["r"]])
            elif kind == "char":
                args.append(ctypes.c_char(value.encode()))
            elif kind == "d":
                args.append(ctypes.c_double(value))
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
    """The output as JSON (numpy arrays and tuples become lists; other objects their repr)."""
    return json.loads(json.dumps(value, default=lambda o: o.tolist() if hasattr(o, "tolist") else repr(o)))


def main():
    suite, kind, fd = sys.argv[1], sys.argv[2], int(sys.argv[3])
    out = os.fdopen(fd, "w", encoding="utf-8")
    cases = json.load(sys.stdin)

    def emit(line):
        out.write(json.dumps(line) + "\n")
        out.flush()

    try:
        fn = (cpp_function if kind == "cpp" else python_function)(suite)
    except BaseException as exc:  # noqa: BLE001 -- whatever the student's module raises, say it
        text = str(exc) if isinstance(exc, LookupError) else traceback.format_exc(limit=4)
        emit({"load_error": text[-MAX_MESSAGE:]})
        return
    for case in cases:
        try:
            emit({"id": case["id"], "output": plain(fn(**case["input"]))})
        except BaseException as exc:  # noqa: BLE001 -- the student's bug: report it on this case, go on
            args = ", ".join(case["input"])
            emit({"id": case["id"], "error": f"{suite}({args}) raised {type(exc).__name__}: {exc}"[:MAX_MESSAGE]})


if __name__ == "__main__":
    main()
