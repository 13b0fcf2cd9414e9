"""``quatlab autograde``: grade a student's submission with the student's code locked away.

The engine behind ``examples/gradescope`` and ``examples/prairielearn``; the
threat model and what each measure stops are in ``docs/grading.md``. In order:

1. **Cases first.** The seed is an HMAC of the course secret and the
   submission's identity (assignment and user ids), so every student has cases
   of their own. Only the case *inputs* are written down; the expected outputs
   are computed after the student phase, in this process.
2. **The student phase**, one sandboxed process per graded function, so a
   crash, a timeout or garbage fails that function only. Each runs
   ``autograde_runner.py`` under the student's Python (a submission of the course
   framework's headers: the driver ``course_api.py`` generated, compiled here as
   the student), as an unprivileged
   user, with no supplementary groups, an empty environment and limits on CPU
   time, wall time, memory, processes, open files and file size (output).
   A seccomp filter refuses ``socket()``, ``ptrace`` and the other ways into
   another process. Where the container allows it (root with namespaces, as
   here and in PrairieLearn's and Gradescope's containers when not locked
   down) the process also gets a network namespace with no interfaces and a
   root of its own: ``/usr``, ``/bin``, ``/lib*`` and ``/etc`` read-only, a
   small ``/tmp``, ``/dev/null`` and friends, its sandbox directory; nothing
   of QuatLab, the grader, the submission's original or the results. Without
   namespaces the grader checks that QuatLab and the secret are unreadable to
   the student user (``setup.sh`` installs them so) and refuses to grade
   otherwise. Answers go to a file descriptor the grader opened in a
   directory only root can enter; the grader never opens a path the student
   can name.
3. **Every process of the student user is killed** after each run (the
   ``kill(-1)`` of a process holding that uid, until none is left), so no
   daemon survives into the next phase.
4. **Grading and the results file**: the grader reads the answers as
   untrusted text (size-capped, one JSON line per case), grades them with the
   API's own grading (``server/api/grade.py``), and writes the results file
   itself, last, into a directory it made root-only-writable first.
"""

from __future__ import annotations

import ctypes
import dataclasses
import errno
import hashlib
import hmac
import json
import os
import platform
import pwd
import resource
import shutil
import signal
import stat
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from . import course_api

DEFAULT_USER = "quatlab-student"
DEFAULT_SECRET_FILE = "/etc/quatlab/course_secret"
DEFAULT_PYTHON = "/usr/bin/python3"
CPP = "quaternion.cpp"
MODULE = "quaternion.py"
MAX_SUBMISSION_BYTES = 1 << 20  # all files together
MAX_FEEDBACK_CHARS = 4000  # per case


@dataclasses.dataclass(frozen=True)
class Limits:
    wall_s: float = 5.0  #: per graded function (all its cases)
    cpu_s: int = 4
    memory_bytes: int = 1 << 30  #: address space per process
    processes: int = 32  #: processes of the student user at once (fork loops stop here)
    output_bytes: int = 1 << 20  #: largest file the student may write (stdout, answers, anything)
    open_files: int = 64
    compile_wall_s: float = 60.0
    compile_cpu_s: int = 60
    compile_memory_bytes: int = 2 << 30


# ---------------------------------------------------------------- per-student cases

def student_seed(secret: bytes, identity: str) -> int:
    """The seed of a submission: HMAC-SHA256(course secret, identity), 63 bits (the API's seed range)."""
    digest = hmac.new(secret, identity.encode(), hashlib.sha256).digest()
    return int.from_bytes(digest[:8], "big") >> 1


def gradescope_identity(metadata: dict) -> str:
    """Assignment and user ids of Gradescope's submission_metadata.json (a group: every member), and
    the attempt (how many submissions came before). Two students never share cases, a regrade of
    one submission gets the same ones, and each new attempt new ones: the references shown in one
    attempt's feedback are no lookup table for the next."""
    users = sorted(str(u.get("id")) for u in metadata.get("users") or [] if isinstance(u, dict))
    assignment = (metadata.get("assignment") or {}).get("id")
    if assignment is None or not users:
        raise ValueError("submission_metadata.json has no assignment id or no users")
    attempt = len(metadata.get("previous_submissions") or [])
    return f"gradescope\0{assignment}\0{','.join(users)}\0{attempt}"


def prairielearn_identity(data: dict) -> str:
    """PrairieLearn's data.json: the variant's seed (each student has variants of their own)."""
    seed = data.get("variant_seed")
    if seed is None:
        raise ValueError("data.json has no variant_seed")
    return f"prairielearn\0{seed}"


def read_secret(path: str | None) -> bytes:
    secret = os.environ.get("QUATLAB_COURSE_SECRET", "").encode()
    if not secret:
        with open(path or DEFAULT_SECRET_FILE, "rb") as f:
            secret = f.read().strip()
    if len(secret) < 16:
        raise ValueError("the course secret is shorter than 16 bytes")
    return secret


# ---------------------------------------------------------------- the sandbox

_libc = ctypes.CDLL(None, use_errno=True)
CLONE_NEWNS, CLONE_NEWNET = 0x00020000, 0x40000000
MS_RDONLY, MS_NOSUID, MS_NODEV, MS_REMOUNT, MS_BIND, MS_REC, MS_PRIVATE = 1, 2, 4, 32, 4096, 16384, 1 << 18
PR_SET_NO_NEW_PRIVS, PR_SET_SECCOMP, PR_SET_CHILD_SUBREAPER = 38, 22, 36
SECCOMP_MODE_FILTER = 2
#: What the student's process sees of the machine (read-only) when it has a root of its own.
SYSTEM_DIRS = ("usr", "bin", "sbin", "lib", "lib32", "lib64", "libx32", "etc")
DEVICES = ("null", "zero", "full", "random", "urandom")

#: Syscalls refused with EACCES (by architecture): sockets (any network, any local server),
#: and every way into another process or the kernel's attack surface a quaternion needs none of.
_DENIED = {
    "x86_64": (0xC000003E, {"socket": 41, "ptrace": 101, "process_vm_readv": 310, "process_vm_writev": 311,
                            "io_uring_setup": 425, "bpf": 321, "perf_event_open": 298, "userfaultfd": 323,
                            "keyctl": 250, "add_key": 248, "request_key": 249, "setns": 308, "unshare": 272,
                            "mount": 165, "pidfd_getfd": 438, "kcmp": 312}),
    "aarch64": (0xC00000B7, {"socket": 198, "ptrace": 117, "process_vm_readv": 270, "process_vm_writev": 271,
                             "io_uring_setup": 425, "bpf": 280, "perf_event_open": 241, "userfaultfd": 282,
                             "keyctl": 219, "add_key": 217, "request_key": 218, "setns": 268, "unshare": 97,
                             "mount": 40, "pidfd_getfd": 438, "kcmp": 272}),
}


def _seccomp_program() -> bytes | None:
    """A classic-BPF seccomp filter: other architectures killed, the _DENIED calls EACCES, the rest allowed."""
    arch = _DENIED.get(platform.machine())
    if arch is None:
        return None
    audit_arch, calls = arch
    ld, jeq, jge, ret = 0x20, 0x15, 0x35, 0x06
    allow, kill, refuse = 0x7FFF0000, 0x80000000, 0x00050000 | errno.EACCES
    nrs = sorted(set(calls.values()))
    prog = [(ld, 0, 0, 4), (jeq, 1, 0, audit_arch), (ret, 0, 0, kill), (ld, 0, 0, 0),
            (jge, len(nrs) + 1, 0, 0x40000000)]  # x32 calls (nr | 0x40000000) on x86_64: refused
    for k, nr in enumerate(nrs):
        prog.append((jeq, len(nrs) - k, 0, nr))  # jump to the refuse at the end
    prog += [(ret, 0, 0, allow), (ret, 0, 0, refuse)]
    return b"".join(struct.pack("HBBI", *f) for f in prog)


def _check(rc: int, what: str):
    if rc != 0:
        e = ctypes.get_errno()
        raise OSError(e, f"{what}: {os.strerror(e)}")


def _mount(src, target, fstype, flags, data=None):
    _check(_libc.mount(None if src is None else str(src).encode(), str(target).encode(),
                       None if fstype is None else fstype.encode(), ctypes.c_ulong(flags),
                       None if data is None else data.encode()), f"mount {target}")


def namespaces_available() -> bool:
    """Whether this process may give a child its own network and mount namespaces (root, not locked down)."""
    pid = os.fork()
    if pid == 0:
        try:
            os._exit(0 if _libc.unshare(CLONE_NEWNS | CLONE_NEWNET) == 0 else 1)
        except BaseException:
            os._exit(1)
    return os.waitpid(pid, 0)[1] == 0


def _readable_by(path: str, uid: int, gid: int) -> bool:
    """Whether a user (no supplementary groups) could read ``path``, judging by the mode bits on the way."""
    parts = Path(os.path.realpath(path)).parts
    for k in range(1, len(parts) + 1):
        p = os.path.join(*parts[:k])
        try:
            st = os.stat(p)
        except OSError:
            return False
        need = stat.S_IROTH if k == len(parts) else stat.S_IXOTH
        shift = 6 if st.st_uid == uid else 3 if st.st_gid == gid else 0
        if not st.st_mode & (need << shift):
            return False
    return True


class Sandbox:
    """Runs commands as the student user, locked in (see the module docstring), and cleans up after them."""

    def __init__(self, user: str, limits: Limits, python: str, hide: list[str], use_namespaces: bool | None):
        if user.isdigit():
            self.uid = self.gid = int(user)
        else:
            entry = pwd.getpwnam(user)  # KeyError: setup.sh creates the user
            self.uid, self.gid = entry.pw_uid, entry.pw_gid
        if self.uid == 0 or os.geteuid() != 0:
            raise PermissionError("the grader must run as root and the student user must not be root")
        self.limits, self.python = limits, python
        self.namespaces = namespaces_available() if use_namespaces is None else use_namespaces
        self.seccomp = _seccomp_program()
        if not self.namespaces:
            for path in hide:
                if _readable_by(path, self.uid, self.gid):
                    raise PermissionError(
                        f"{path} is readable by the student user and this container gives no namespaces to "
                        f"hide it: install QuatLab and the course secret readable by root only (setup.sh does)")
        self.base = Path(tempfile.mkdtemp(prefix="quatlab-grade-"))
        os.chmod(self.base, 0o711)  # the student may pass through (its home is inside), not list
        self.private = self.base / "private"  # inputs, answers, logs: root only
        self.private.mkdir(mode=0o700)
        self.root = self.base / "root"  # the mount point of the student's own root (namespaces)
        self.root.mkdir(mode=0o755)
        self.home = self.base / "home"
        self.home.mkdir(mode=0o700)
        self._home_mounted = False
        if self.namespaces:
            # A size-limited home: files the student writes cannot fill the grader's disk.
            _mount("tmpfs", self.home, "tmpfs", MS_NOSUID | MS_NODEV,
                   f"size={4 * limits.output_bytes + MAX_SUBMISSION_BYTES},mode=700")
            self._home_mounted = True
        os.chown(self.home, self.uid, self.gid)
        self.hide = [os.path.realpath(p) for p in hide]
        try:  # orphans of the student's processes are re-parented to us, so we can reap them
            _libc.prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0)
        except Exception:
            pass
        self.kill_all()

    # -- inside the child, between fork and exec (as root, then as the student)
    def _enter(self, cpu_s, memory_bytes):
        if self.namespaces:
            _check(_libc.unshare(CLONE_NEWNS | CLONE_NEWNET), "unshare")
            _mount(None, "/", None, MS_REC | MS_PRIVATE)
            r = self.root
            _mount("tmpfs", r, "tmpfs", MS_NOSUID | MS_NODEV, "size=1m,mode=755")
            for name in SYSTEM_DIRS:
                src = "/" + name
                if os.path.islink(src):
                    os.symlink(os.readlink(src), r / name)
                elif os.path.isdir(src):
                    (r / name).mkdir()
                    _mount(src, r / name, None, MS_BIND | MS_REC)
                    _mount(None, r / name, None, MS_REMOUNT | MS_BIND | MS_RDONLY | MS_NOSUID)
            for path in self.hide:  # QuatLab installed under /usr? cover it with an empty read-only tmpfs
                inside = r / path.lstrip("/")
                if os.path.isdir(inside) and not os.path.islink(inside):
                    _mount("tmpfs", inside, "tmpfs", MS_RDONLY | MS_NOSUID | MS_NODEV, "size=4k,mode=000")
            (r / "dev").mkdir()
            for name in DEVICES:
                (r / "dev" / name).touch()
                _mount("/dev/" + name, r / "dev" / name, None, MS_BIND)
            (r / "tmp").mkdir()
            _mount("tmpfs", r / "tmp", "tmpfs", MS_NOSUID | MS_NODEV, f"size={4 * self.limits.output_bytes},mode=1777")
            (r / "sandbox").mkdir()
            _mount(self.home, r / "sandbox", None, MS_BIND)
            _mount(None, r / "sandbox", None, MS_REMOUNT | MS_BIND | MS_NOSUID | MS_NODEV)
            os.chroot(r)
            os.chdir("/sandbox")
        else:
            os.chdir(self.home)
        os.setgroups([])
        os.setresgid(self.gid, self.gid, self.gid)
        os.setresuid(self.uid, self.uid, self.uid)
        lim = self.limits
        # CPU: SIGXCPU at the limit, so that the student is told it was the CPU time; SIGKILL
        # a second later for code that catches it (with soft = hard, the kernel sends only
        # SIGKILL, which reads as "out of time or memory").
        resource.setrlimit(resource.RLIMIT_CPU, (cpu_s, cpu_s + 1))
        for res, value in ((resource.RLIMIT_AS, memory_bytes),
                           (resource.RLIMIT_NPROC, lim.processes), (resource.RLIMIT_FSIZE, lim.output_bytes),
                           (resource.RLIMIT_NOFILE, lim.open_files), (resource.RLIMIT_CORE, 0)):
            resource.setrlimit(res, (value, value))
        _check(_libc.prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0), "no_new_privs")
        if self.seccomp is not None:
            buf = ctypes.create_string_buffer(self.seccomp)
            prog = struct.pack("HxxxxxxP", len(self.seccomp) // 8, ctypes.addressof(buf))
            _check(_libc.prctl(PR_SET_SECCOMP, SECCOMP_MODE_FILTER, ctypes.c_char_p(prog), 0, 0), "seccomp")

    def run(self, argv: list[str], name: str, stdin: bytes = b"[]", wall_s=None, cpu_s=None, memory_bytes=None):
        """Run ``argv`` in the sandbox. Returns (returncode, timed_out, answers text, log text).

        ``{fd}`` in ``argv`` becomes the number of the answers file descriptor. The answers are what
        the process wrote there, the log its stdout and stderr,
        each read back by the grader from files it opened itself, at most ``output_bytes``.
        """
        lim = self.limits
        env = {"PATH": "/usr/bin:/bin", "LANG": "C.UTF-8",  # nothing of the grader's environment
               "HOME": "/sandbox" if self.namespaces else str(self.home)}

        def start(argv, fin, flog, out_fd):
            return subprocess.Popen(
                argv, stdin=fin, stdout=flog, stderr=flog, env=env, close_fds=True, pass_fds=(out_fd,),
                preexec_fn=lambda: self._enter(cpu_s or lim.cpu_s, memory_bytes or lim.memory_bytes))

        return run_answering(self.private / name, argv, stdin, wall_s or lim.wall_s, lim.output_bytes,
                             start, stop=lambda proc: self.kill_all(), after=self._reap)

    def _pids(self) -> list[int]:
        """The live (not zombie) processes whose real uid is the student's."""
        pids = []
        for entry in os.listdir("/proc"):
            if not entry.isdigit():
                continue
            try:
                with open(f"/proc/{entry}/status") as f:
                    status = f.read()
            except OSError:
                continue
            fields = dict(line.split(":", 1) for line in status.splitlines() if ":" in line)
            if int(fields.get("Uid", "-1").split()[0]) == self.uid and not fields.get("State", "").strip().startswith("Z"):
                pids.append(int(entry))
        return pids

    def kill_all(self):
        """Kill every process of the student user: kill(-1, SIGKILL) from a process with that uid, until none is left."""
        for _ in range(200):
            if not self._pids():
                return
            pid = os.fork()
            if pid == 0:
                try:
                    os.setresgid(self.gid, self.gid, self.gid)
                    os.setresuid(self.uid, self.uid, self.uid)
                    os.kill(-1, signal.SIGKILL)
                finally:
                    os._exit(0)
            os.waitpid(pid, 0)
            self._reap()
            time.sleep(0.005)
        raise RuntimeError("the student's processes could not all be killed")

    @staticmethod
    def _reap():
        while True:
            try:
                pid, _ = os.waitpid(-1, os.WNOHANG)
            except ChildProcessError:
                return
            if pid == 0:
                return

    def close(self):
        self.kill_all()
        if self._home_mounted:
            _libc.umount2(str(self.home).encode(), 2)  # MNT_DETACH
        if not self.namespaces:  # files the student left in the shared temporary directories
            for tmp in ("/tmp", "/var/tmp", "/dev/shm"):
                try:
                    entries = os.listdir(tmp)
                except OSError:
                    continue
                for e in entries:
                    p = os.path.join(tmp, e)
                    try:
                        if os.lstat(p).st_uid == self.uid:
                            shutil.rmtree(p) if stat.S_ISDIR(os.lstat(p).st_mode) else os.unlink(p)
                    except OSError:
                        pass
        shutil.rmtree(self.base, ignore_errors=True)


def run_answering(base: Path, argv, stdin: bytes, wall_s: float, output_bytes: int, start, stop, after=None):
    """One run of the answers-file protocol, sandboxed or not (``Sandbox.run``,
    ``check.PlainRunner.run``): ``stdin`` in ``base.in``, the answers in ``base.out`` (its
    descriptor replaces ``{fd}`` in ``argv``), stdout and stderr in ``base.log``, all files the
    caller opened itself. ``start(argv, fin, flog, out_fd)`` starts the process; after
    ``wall_s`` or its end ``stop(proc)`` kills whatever is left of it, and ``after()`` runs once
    the files are closed. Returns (returncode, timed_out, answers, log), each read back at most
    ``output_bytes`` (the log 8,000)."""
    paths = {k: base.with_name(f"{base.name}.{k}") for k in ("in", "out", "log")}
    paths["in"].write_bytes(stdin)
    with open(paths["in"], "rb") as fin, open(paths["out"], "wb") as fout, open(paths["log"], "wb") as flog:
        out_fd = fout.fileno()
        proc = start([a.replace("{fd}", str(out_fd)) for a in argv], fin, flog, out_fd)
        timed_out = False
        try:
            proc.wait(timeout=wall_s)
        except subprocess.TimeoutExpired:
            timed_out = True
        stop(proc)
        proc.wait()
    if after is not None:
        after()
    return proc.returncode, timed_out, _head(paths["out"], output_bytes), _head(paths["log"], 8000)


def _head(path: Path, limit: int) -> str:
    with open(path, "rb") as f:
        return f.read(limit).decode("utf-8", "replace")


def copy_submission(src: str, dst: Path, uid: int, gid: int) -> list[str]:
    """Copy the submission's regular files (no links, no folders) into the sandbox; what was skipped.

    Read as root, so a link (``quaternion.py -> /etc/quatlab/course_secret``) is never followed.
    """
    skipped, total = [], 0
    for name in sorted(os.listdir(src)) if os.path.isdir(src) else []:
        try:
            fd = os.open(os.path.join(src, name), os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
        except OSError:
            skipped.append(name)
            continue
        with os.fdopen(fd, "rb") as f:
            if not stat.S_ISREG(os.fstat(fd).st_mode) or name.startswith("."):
                skipped.append(name)
                continue
            data = f.read(MAX_SUBMISSION_BYTES + 1 - total)
        total += len(data)
        if total > MAX_SUBMISSION_BYTES:
            skipped.append(name)
            continue
        target = dst / name
        target.write_bytes(data)
        os.chown(target, uid, gid)
    return skipped


# ---------------------------------------------------------------- grading

def read_answers(text: str, ids: list[str]) -> tuple[dict, dict, str | None]:
    """(outputs by id, errors by id, load error) from the runner's lines, read as untrusted text."""
    outputs, errors, load_error = {}, {}, None
    wanted = set(ids)
    for line in text.splitlines():
        try:
            item = json.loads(line)
        except (ValueError, RecursionError):
            continue
        if not isinstance(item, dict):
            continue
        if isinstance(item.get("load_error"), str) and load_error is None:
            load_error = item["load_error"][:MAX_FEEDBACK_CHARS]
        cid = item.get("id")
        if not isinstance(cid, str) or cid not in wanted or cid in outputs or cid in errors:
            continue
        if isinstance(item.get("error"), str):
            errors[cid] = item["error"][:MAX_FEEDBACK_CHARS]
        elif "output" in item:
            outputs[cid] = item["output"]
    return outputs, errors, load_error


def _crash_text(returncode: int, timed_out: bool, limits: Limits) -> str:
    if timed_out:
        return f"timed out: your code ran past {limits.wall_s:g} s on this case (an infinite loop?)"
    if returncode == -signal.SIGXCPU:
        return f"timed out: your code used more than {limits.cpu_s} s of CPU time on this case (an infinite loop?)"
    if returncode < 0:
        try:
            sig = signal.Signals(-returncode).name
        except ValueError:
            sig = f"signal {-returncode}"
        why = {"SIGSEGV": "a segmentation fault",
               "SIGKILL": "it was killed (out of time or memory)", "SIGXFSZ": "it wrote too much output"}.get(sig, "")
        return f"your code crashed ({sig}{': ' + why if why else ''}) on this case"
    return f"your code stopped (exit status {returncode}) on this case"


def _json(value) -> str:
    text = json.dumps(value)
    return text if len(text) <= 1000 else text[:1000] + "…"


def grade_function(sandbox: Sandbox, kind: str, suite_name: str, spec: dict, seed: int) -> dict:
    """Run the student's function of one suite in the sandbox (or ``check``'s plain runner) and grade
    it: {score, max_score, summary, tests, load_error}."""
    from .api.grade import GradeBody, cases, grade
    from .api.suites import SUITES

    suite, n = SUITES[suite_name], int(spec.get("n", 10))
    inputs = cases(suite, seed, n)
    ids = [c["id"] for c in inputs]
    rc, timed_out, out, log = 0, False, "", ""
    if kind == "course" and suite_name not in course_api.CALLS:  # named to `quatlab check`, say why
        out = json.dumps({"load_error": f"your headers have no {suite_name}: the course framework has no such "
                                        f"function (this suite is for {MODULE} or {CPP})"})
    elif kind == "course":
        rc, timed_out, out, log = sandbox.run(["./" + course_api.PROGRAM, suite_name, "{fd}"], suite_name,
                                              "".join(course_api.case_line(suite_name, c) for c in inputs).encode())
    else:
        rc, timed_out, out, log = sandbox.run(
            [sandbox.python, "-I", "runner.py", suite_name, kind, "{fd}"], suite_name, json.dumps(inputs).encode())
    outputs, errors, load_error = read_answers(out, ids)
    body = GradeBody.model_validate({
        "seed": seed, "n": n, "compare": spec.get("compare", "exact"), "atol": spec.get("atol", 1e-6),
        "rtol": spec.get("rtol", 1e-6), "answers": [{"id": i, "output": o} for i, o in outputs.items()]})
    g = grade(suite, body)
    stopped = rc != 0 or timed_out
    undefined = course_api.undefined_symbol(log) if kind == "course" and rc == 127 else None
    crash = (f"your code calls {undefined}, which your headers declare but define nowhere (the grader "
             f"looked for {course_api.CALLS[suite_name].signature})" if undefined
             else _crash_text(rc, timed_out, sandbox.limits))
    first_missing = True
    tests = []
    for case, verdict in zip(inputs, g["cases"]):
        cid = case["id"]
        if load_error is not None:
            message = load_error
        elif cid in errors:
            message = errors[cid]
        elif cid not in outputs and stopped:
            message = crash if first_missing else "not run: your code stopped on an earlier case"
            first_missing = False
        else:
            message = verdict["message"]
        lines = [message, f"input: {_json(case['input'])}"]
        if not verdict["passed"]:
            if cid in outputs:
                lines.append(f"your output: {_json(verdict['got'])}")
            lines.append(f"reference: {_json(verdict['expected'])}")
        tests.append({"name": f"{suite_name}: case {cid}", "points": int(verdict["passed"]), "max_points": 1,
                      "message": "\n".join(lines)[:MAX_FEEDBACK_CHARS], "passed": verdict["passed"],
                      "id": cid, "input": case["input"], "expected": verdict["expected"],
                      "got": verdict["got"] if cid in outputs else None, "hint": message})
    log_note = f"\nwhat your code printed (start):\n{log[:1500]}" if log.strip() and (stopped or g["score"] < n) else ""
    if tests and log_note:
        tests[0]["message"] = (tests[0]["message"] + log_note)[:MAX_FEEDBACK_CHARS]
    summary = (f"{suite_name}: {g['score']} of {n} cases passed (compare={body.compare}, "
               f"atol={body.atol:g}, rtol={body.rtol:g})")
    return {"score": g["score"], "max_score": n, "summary": summary, "tests": tests, "load_error": load_error,
            "log": log}


#: The kinds of submission, in the order they are looked for.
KINDS = ("python", "cpp", "course")


def submission_kind(folder: Path) -> str | None:
    """``python`` (quaternion.py), ``cpp`` (quaternion.cpp, extern "C") or ``course`` (the course
    framework's headers and no QuatLab-specific file); None when none of them is there."""
    names = os.listdir(folder)
    if MODULE in names:
        return "python"
    if CPP in names:
        return "cpp"
    return "course" if course_api.headers(names) else None


def answerable(kind: str):
    """The suites a kind of submission has a function for (Python: any function it defines)."""
    from .api.suites import SUITES
    from .autograde_runner import SIGNATURES
    return {"python": SUITES, "cpp": SIGNATURES, "course": course_api.CALLS}[kind]


def graded(exercises: dict, kind: str) -> dict:
    """The exercises graded for this kind of submission: a suite's ``kinds`` says which, by default
    every kind that has a function for it (the course's API has no lerp, for one)."""
    return {s: spec for s, spec in exercises.items()
            if kind in spec.get("kinds", [k for k in KINDS if s in answerable(k)])}


def build(sandbox: Sandbox, kind: str) -> str | None:
    """Compile a C++ submission as the student, in the sandbox; what to tell the student if it fails."""
    if kind == "python":
        return None
    lim = sandbox.limits
    cxx = os.environ.get("CXX", "/usr/bin/c++")
    if kind == "cpp":
        argv, what = [cxx, "-std=c++17", "-O2", "-shared", "-fPIC", "-o", "libstudent.so", CPP], f"Your {CPP} does"
    else:
        names = course_api.headers(os.listdir(sandbox.home))
        (sandbox.home / course_api.DRIVER).write_text(course_api.driver_source(names))
        argv, what = course_api.compile_argv(cxx), f"Your headers ({', '.join(names)}), with the grader's driver, do"
    # The compiler runs as the student, in the sandbox: an error message cannot quote a file the
    # student may not read (#include "/etc/quatlab/course_secret" finds nothing).
    rc, timed_out, _, log = sandbox.run(argv, "compile", wall_s=lim.compile_wall_s, cpu_s=lim.compile_cpu_s,
                                        memory_bytes=lim.compile_memory_bytes)
    if timed_out:
        return f"{what} not compile in time ({lim.compile_wall_s:g} s):\n{log[-3000:]}"
    if rc != 0:
        return f"{what} not compile:\n{log[-3000:]}"
    return None


def _missing_function(load_error: str) -> bool:
    """A function the submission lacks (fails its own suite only), not a module that cannot load."""
    return any(p in load_error for p in ("has no function", "has no extern", "your headers have no"))


def autograde(submission: str, exercises: dict, seed: int, sandbox: Sandbox) -> dict:
    """Grade a submission folder: {score, max_score, output, tests: [{name, points, max_points, message}]}."""
    skipped = copy_submission(submission, sandbox.home, sandbox.uid, sandbox.gid)
    runner = Path(__file__).with_name("autograde_runner.py").read_bytes()
    lines = []
    if skipped:
        lines.append(f"ignored (not a plain file, hidden, or over {MAX_SUBMISSION_BYTES} bytes): {', '.join(skipped)}")
    kind = submission_kind(sandbox.home)
    (sandbox.home / "runner.py").write_bytes(runner)
    exercises = graded(exercises, kind or "python")
    max_score = sum(int(s.get("n", 10)) for s in exercises.values())
    if kind is None:
        return {"score": 0, "max_score": max_score, "tests": [], "output": "\n".join(
            lines + [f"Your submission has neither {MODULE} nor {CPP} nor the course's headers (quat.h, rigtform.h…)."])}
    problem = build(sandbox, kind)
    if problem:
        return {"score": 0, "max_score": max_score, "tests": [], "output": "\n".join(lines + [problem])}
    score, tests, load_errors = 0, [], set()
    for suite_name, spec in exercises.items():
        r = grade_function(sandbox, kind, suite_name, spec, seed)
        score += r["score"]
        tests += [{k: t[k] for k in ("name", "points", "max_points", "message")} for t in r["tests"]]
        lines.append(r["summary"])
        if r["load_error"] and not _missing_function(r["load_error"]):
            load_errors.add(r["load_error"])
    if load_errors:
        lines.insert(0, f"Your {MODULE} could not be loaded:\n" + sorted(load_errors)[0])
    from . import __version__
    from .api.gen import GENERATOR
    what = {"python": MODULE, "cpp": CPP, "course": "the course's API (your headers)"}[kind]
    lines.insert(0, f"Graded by QuatLab {__version__} (cases {GENERATOR}, your own: every student has different ones), "
                    f"through {what}. Each case shows its input, your output and the reference.")
    return {"score": score, "max_score": max_score, "output": "\n".join(lines), "tests": tests}


def to_gradescope(r: dict) -> dict:
    return {"score": r["score"], "max_score": r["max_score"], "output": r["output"],
            "tests": [{"name": t["name"], "score": t["points"], "max_score": t["max_points"], "output": t["message"]}
                      for t in r["tests"]]}


def to_prairielearn(r: dict) -> dict:
    return {"gradable": True, "score": r["score"] / r["max_score"] if r["max_score"] else 0.0,
            "message": r["output"], "tests": r["tests"]}


def write_results(path: str, results: dict):
    """Write the results file: atomically, and only after the student's processes are gone."""
    tmp = f"{path}.{os.getpid()}.tmp"
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o644)
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        json.dump(results, f, indent=2)
    os.replace(tmp, path)  # replaces a link itself, never writes through one


def secure_results_dir(path: str):
    """The results folder: root's, writable by root only, with no old results.json in it."""
    os.makedirs(path, exist_ok=True)
    os.chown(path, 0, 0)
    os.chmod(path, 0o755)


def main(args) -> int:
    fmt = args.format
    results_dir = os.path.dirname(os.path.abspath(args.results))
    secure_results_dir(results_dir)
    try:
        os.unlink(args.results)
    except FileNotFoundError:
        pass
    shape = to_gradescope if fmt == "gradescope" else to_prairielearn

    def fail(message):  # the staff's problem, not the student's: say so, score nothing
        r = {"score": 0, "max_score": 0, "output": message, "tests": []}
        out = shape(r)
        if fmt == "prairielearn":
            out["gradable"] = False
        write_results(args.results, out)
        print(message, file=sys.stderr)
        return 2

    try:
        secret = read_secret(args.secret_file)
        if fmt == "gradescope":
            identity = gradescope_identity(json.loads(Path(args.metadata).read_text()))
        else:
            identity = prairielearn_identity(json.loads(Path(args.metadata).read_text()))
        exercises = json.loads(Path(args.exercises).read_text())
        if not isinstance(exercises, dict) or not exercises:
            raise ValueError(f"{args.exercises} is not an object {{suite: {{compare, n}}}}")
        from .api.suites import SUITES
        unknown = [s for s in exercises if s not in SUITES]
        if unknown:
            raise ValueError(f"unknown suites in the exercises: {unknown}")
        kinds = {k for spec in exercises.values() for k in spec.get("kinds", KINDS)}
        if not kinds <= set(KINDS):
            raise ValueError(f"unknown kinds in the exercises: {sorted(kinds - set(KINDS))} (kinds are {KINDS})")
        unanswerable = sorted(f"{s} ({k})" for s, spec in exercises.items() for k in spec.get("kinds", ())
                              if s not in answerable(k))
        if unanswerable:
            raise ValueError(f"kinds of submission that have no function for these suites: {unanswerable}")
    except (OSError, ValueError, KeyError) as exc:
        return fail(f"The autograder is misconfigured ({exc}); tell the course staff.")
    limits = Limits(**{k: t(v) for k, v, t in (("wall_s", args.wall_s, float), ("cpu_s", args.cpu_s, int))
                       if v is not None})
    import quat_core
    from . import __file__ as server_file
    hide = sorted({os.path.dirname(os.path.dirname(os.path.abspath(quat_core.__file__))),
                   os.path.dirname(os.path.dirname(os.path.abspath(server_file))),
                   os.path.abspath(args.secret_file or DEFAULT_SECRET_FILE)})
    hide = [p for p in hide if os.path.exists(p)] + [p for p in args.hide if os.path.exists(p)]
    use_ns = {"auto": None, "on": True, "off": False}[args.namespaces]
    try:
        sandbox = Sandbox(args.user, limits, args.student_python, hide, use_ns)
    except (KeyError, PermissionError, OSError) as exc:
        return fail(f"The autograder cannot isolate student code ({exc}); tell the course staff.")
    try:
        r = autograde(args.submission, exercises, student_seed(secret, identity), sandbox)
    except OSError as exc:  # e.g. no student Python: the image's fault, not the student's
        r = None
        problem = exc
    finally:
        sandbox.close()  # every student process is gone before the results are written
    if r is None:
        return fail(f"The autograder could not run student code ({problem}); tell the course staff.")
    write_results(args.results, shape(r))
    print(f"score {r['score']} / {r['max_score']} -> {args.results}")
    return 0


def add_parser(sub):
    p = sub.add_parser("autograde", help="grade a submission folder with the student's code sandboxed (root only)")
    p.add_argument("--format", choices=["gradescope", "prairielearn"], required=True)
    p.add_argument("--submission", required=True, help="the student's files (quaternion.py, quaternion.cpp, or the course's headers quat.h…)")
    p.add_argument("--metadata", required=True,
                   help="Gradescope's submission_metadata.json or PrairieLearn's data.json: the submission's identity")
    p.add_argument("--results", required=True, help="where to write the results file")
    p.add_argument("--exercises", required=True,
                   help="a JSON file {suite: {compare, n, atol?, rtol?}}: what is graded, and how")
    p.add_argument("--secret-file", default=None, help=f"the course secret (default {DEFAULT_SECRET_FILE}; "
                                                        "or QUATLAB_COURSE_SECRET)")
    p.add_argument("--user", default=os.environ.get("QUATLAB_STUDENT_USER", DEFAULT_USER),
                   help=f"the unprivileged user (or uid) student code runs as (default {DEFAULT_USER})")
    p.add_argument("--student-python", default=os.environ.get("QUATLAB_STUDENT_PYTHON", DEFAULT_PYTHON),
                   help=f"the Python that runs student code, without QuatLab (default {DEFAULT_PYTHON})")
    p.add_argument("--namespaces", choices=["auto", "on", "off"], default=os.environ.get("QUATLAB_NAMESPACES", "auto"),
                   help="network and mount namespaces for student code (auto: where the container allows)")
    p.add_argument("--hide", action="append", default=[], help="another path the student must not read")
    p.add_argument("--wall-s", type=float, default=os.environ.get("QUATLAB_WALL_S"),
                   help=f"wall time per graded function (default {Limits.wall_s:g}; QUATLAB_WALL_S)")
    p.add_argument("--cpu-s", type=int, default=os.environ.get("QUATLAB_CPU_S"),
                   help=f"CPU time per graded function (default {Limits.cpu_s}; QUATLAB_CPU_S)")
    p.set_defaults(func=main)
