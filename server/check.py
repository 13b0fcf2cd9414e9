"""``quatlab check PATH [SUITE ...]``: a student checks their own code at home, as with ``otter check``.

PATH is a ``quaternion.py``, a ``quaternion.cpp`` (``extern "C"``), or the course framework's
headers (a folder, or one of its ``.h`` files: the folder's headers are taken). Every suite the
code has a function for is run, or the ones named; the report says, per function, which cases
failed, with the input, the student's output, the expected output and the grader's hint. Exit 0
when everything passed, 1 when something failed, 2 when the check itself could not run.

It is the student's code on the student's machine, so there is **no sandbox** and no root: the
code runs in a plain subprocess (the same runner and the same C++ driver as ``quatlab autograde``)
with time and memory limits, and the report says so. The subprocess is given the case inputs only;
the expected outputs are computed here, in the parent, after it has finished, so nothing of the
references is within the student's process (``python -I``: no current folder or ``PYTHON*``
variables on its path). Grading itself is the autograder's (``autograde.grade_function``).
"""

from __future__ import annotations

import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

from . import autograde as ag

MAX_SHOWN = 3  #: failing cases printed per function (--json has them all)


class PlainRunner:
    """Runs commands in the student's folder copy as the student, with rlimits, no sandbox: what
    ``autograde.grade_function`` and ``autograde.build`` need of a ``Sandbox``."""

    def __init__(self, home: Path, limits: ag.Limits, python: str):
        self.home, self.limits, self.python = home, limits, python
        self.private = Path(tempfile.mkdtemp(prefix="quatlab-check-out-"))  # answers and logs, not in home

    def _limit(self, cpu_s: int, memory_bytes: int):
        resource.setrlimit(resource.RLIMIT_CPU, (cpu_s, cpu_s + 1))  # SIGXCPU first: "CPU time" is told
        for res, value in ((resource.RLIMIT_AS, memory_bytes), (resource.RLIMIT_FSIZE, self.limits.output_bytes),
                           (resource.RLIMIT_CORE, 0)):
            try:
                resource.setrlimit(res, (value, value))
            except (ValueError, OSError):  # e.g. RLIMIT_AS on macOS: the time limits still hold
                pass

    def run(self, argv, name, stdin: bytes = b"[]", wall_s=None, cpu_s=None, memory_bytes=None):
        lim = self.limits

        def start(argv, fin, flog, out_fd):
            return subprocess.Popen(argv, cwd=self.home, stdin=fin, stdout=flog, stderr=flog, pass_fds=(out_fd,),
                                    start_new_session=True,  # its own process group: killed with its children
                                    preexec_fn=lambda: self._limit(cpu_s or lim.cpu_s, memory_bytes or lim.memory_bytes))

        def stop(proc):
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass

        return ag.run_answering(self.private / name, argv, stdin, wall_s or lim.wall_s, lim.output_bytes, start, stop)

    def close(self):
        shutil.rmtree(self.private, ignore_errors=True)


def copy_code(paths: list[str], dst: Path) -> list[str]:
    """The student's files in ``dst`` (a copy: compiling leaves nothing in their folder); what was skipped."""
    first = Path(paths[0])
    if first.is_dir():
        return ag.copy_submission(str(first), dst, os.getuid(), os.getgid())
    if first.suffix == ".h":  # one header: the framework's headers live together, take the folder's
        skipped = ag.copy_submission(str(first.parent), dst, os.getuid(), os.getgid())
        for extra in paths[1:]:
            shutil.copyfile(extra, dst / Path(extra).name)
        for f in list(dst.iterdir()):  # only headers: a quaternion.py beside them must not change the kind
            if f.suffix != ".h":
                f.unlink()
        return skipped
    target = {".py": ag.MODULE, ".cpp": ag.CPP}.get(first.suffix)
    if target is None:
        raise ValueError(f"{first}: give a quaternion.py, a quaternion.cpp, or your course headers (a folder or a .h)")
    shutil.copyfile(first, dst / target)
    if first.suffix == ".py":  # the student's helper modules beside it
        for f in first.parent.glob("*.py"):
            if f.name != first.name and f.name != ag.MODULE:
                shutil.copyfile(f, dst / f.name)
    return []


def check(paths: list[str], suites: list[str], exercises: dict | None, seed: int, n: int, compare: str,
          limits: ag.Limits, python: str) -> dict:
    """Run and grade the student's functions: the report as a dict (``--json`` prints it)."""
    from .api.gen import GENERATOR
    from .api.suites import SUITES

    home = Path(tempfile.mkdtemp(prefix="quatlab-check-"))
    runner = PlainRunner(home, limits, python)
    try:
        skipped = copy_code(paths, home)
        kind = ag.submission_kind(home)
        if kind is None:
            raise ValueError(f"{paths[0]} has no {ag.MODULE}, {ag.CPP} or course headers (quat.h, rigtform.h…)")
        default = {"compare": compare, "n": n}
        specs = exercises or {s: default for s in SUITES}
        todo = {s: specs.get(s, default) for s in suites} if suites else ag.graded(specs, kind)
        report = {"path": paths[0], "kind": kind, "sandboxed": False, "seed": seed, "generator": GENERATOR,
                  "limits": {"wall_s": limits.wall_s, "cpu_s": limits.cpu_s, "memory_bytes": limits.memory_bytes},
                  "skipped": skipped, "build_error": None, "functions": []}
        (home / "runner.py").write_bytes(Path(ag.__file__).with_name("autograde_runner.py").read_bytes())
        report["build_error"] = ag.build(runner, kind)
        for suite, spec in todo.items() if report["build_error"] is None else ():
            r = ag.grade_function(runner, kind, suite, spec, seed)
            report["functions"].append({
                "suite": suite, "score": r["score"], "max_score": r["max_score"], "summary": r["summary"],
                "load_error": r["load_error"], "log": r["log"][:1500],
                "cases": [{k: t[k] for k in ("id", "passed", "input", "got", "expected")} | {"message": t["hint"]}
                          for t in r["tests"]]})
    finally:
        runner.close()
        shutil.rmtree(home, ignore_errors=True)
    report["score"] = sum(f["score"] for f in report["functions"])
    report["max_score"] = sum(f["max_score"] for f in report["functions"])
    report["passed"] = report["build_error"] is None and report["score"] == report["max_score"]
    return report


def _j(value) -> str:
    return ag._json(value)


def text(report: dict) -> str:
    """The report a student reads: a header saying how it ran, then a block per function."""
    what = {"python": "your Python module", "cpp": 'your extern "C" C++ file',
            "course": "your course headers, through the course's API (quat.h, rigtform.h…)"}[report["kind"]]
    lim = report["limits"]
    lines = [f"quatlab check: {report['path']}: {what}",
             f"Your code runs on this machine in a plain subprocess, not in a sandbox (it is your code on "
             f"your machine), limited to {lim['wall_s']:g} s, {lim['cpu_s']} s of CPU and "
             f"{lim['memory_bytes'] >> 20} MiB per function. It is given the inputs only; the expected outputs "
             f"are computed afterwards, outside it. Cases {report['generator']}, seed {report['seed']}.", ""]
    if report["skipped"]:
        lines.append(f"ignored: {', '.join(report['skipped'])}")
    if report["build_error"]:
        return "\n".join(lines + [report["build_error"], "", "FAILED: your code does not build."])
    perfect = 0
    for f in report["functions"]:
        failing = [c for c in f["cases"] if not c["passed"]]
        if not failing:
            perfect += 1
            lines.append(f"{f['suite']}: all {f['max_score']} cases passed")
            continue
        if f["load_error"]:
            lines += [f"{f['suite']}: not checked: {f['load_error'].strip()}", ""]
            continue
        lines.append(f"{f['suite']}: {f['score']} of {f['max_score']} cases passed")
        not_run = [c for c in failing if c["message"].startswith("not run:")]
        failing = [c for c in failing if c not in not_run]
        for c in failing[:MAX_SHOWN]:
            lines += [f"  {c['id']} FAILED: {c['message']}",
                      f"      input:    {_j(c['input'])}",
                      f"      yours:    {_j(c['got']) if c['got'] is not None else '(no answer)'}",
                      f"      expected: {_j(c['expected'])}"]
        if len(failing) > MAX_SHOWN:
            lines.append(f"  … and {len(failing) - MAX_SHOWN} more failing cases (--json lists every case)")
        if not_run:
            lines.append(f"  {len(not_run)} more cases not run: your code stopped on the one above")
        if f["log"].strip():
            lines.append("  what your code printed (start): " + f["log"].strip().splitlines()[0][:200])
        lines.append("")
    total = len(report["functions"])
    verdict = "PASSED" if report["passed"] else "FAILED"
    lines.append(f"{verdict}: {perfect} of {total} functions pass every case "
                 f"({report['score']} of {report['max_score']} cases).")
    return "\n".join(lines)


def main(args) -> int:
    from .api.suites import SUITES

    paths = [args.path] + [s for s in args.suites if s.endswith(".h")]
    suites = [s for s in args.suites if not s.endswith(".h")]
    unknown = [s for s in suites if s not in SUITES]
    if unknown:
        print(f"quatlab check: unknown suite(s) {', '.join(unknown)}; the suites are {', '.join(SUITES)}",
              file=sys.stderr)
        return 2
    if not (1 <= args.n <= 1000 and 0 <= args.seed < 2 ** 63):
        print("quatlab check: -n is 1 to 1000 and --seed 0 to 2**63 - 1", file=sys.stderr)
        return 2
    if not os.path.exists(args.path):
        print(f"quatlab check: {args.path}: no such file or folder", file=sys.stderr)
        return 2
    try:
        exercises = json.loads(Path(args.exercises).read_text()) if args.exercises else None
        limits = ag.Limits(wall_s=args.wall_s, cpu_s=args.cpu_s)
        report = check(paths, suites, exercises, args.seed, args.n, args.compare, limits, args.python)
    except (OSError, ValueError) as exc:
        print(f"quatlab check: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(report, indent=2) if args.json else text(report))
    return 0 if report["passed"] else 1


def add_parser(sub):
    p = sub.add_parser("check", help="check your own functions on your machine (no sandbox, no root): "
                                     "a report per function; exit 0 when all pass")
    p.add_argument("path", help="your quaternion.py, quaternion.cpp, or course headers (a folder or a .h file)")
    p.add_argument("suites", nargs="*", metavar="SUITE", help="only these (default: every function your code can have)")
    p.add_argument("--json", action="store_true", help="the whole report as JSON, every case")
    p.add_argument("--seed", type=int, default=0, help="which cases (default 0; the autograder uses your own)")
    p.add_argument("-n", type=int, default=10, help="cases per function (default 10)")
    p.add_argument("--compare", choices=["exact", "rotation"], default="exact",
                   help="exact (default: the sign of a quaternion counts) or rotation (q and −q both right)")
    p.add_argument("--exercises", default=None, help="your course's exercises.json (how each suite is compared)")
    p.add_argument("--wall-s", type=float, default=ag.Limits.wall_s, help="wall time per function")
    p.add_argument("--cpu-s", type=int, default=ag.Limits.cpu_s, help="CPU time per function")
    p.add_argument("--python", default=sys.executable, help="the Python that runs your module (default: this one)")
    p.set_defaults(func=main)
