"""The ``quatlab`` command.

* ``quatlab serve`` runs the web app and the API (``--lecture``: for a hall, on the network);
* ``quatlab cases SUITE --seed S -n N`` prints the test cases of a grading suite;
* ``quatlab grade SUITE ANSWERS.json`` grades a file of answers: a line per failing case
  with its message, then the score (``--json``: the whole reply, for scripts);
* ``quatlab autograde`` grades a submission with the student's code sandboxed
  (``server/autograde.py``; the engine of ``examples/gradescope`` and ``examples/prairielearn``);
* ``quatlab check PATH [SUITE ...]`` runs a student's own code on their machine, unsandboxed, and
  reports each function's failing cases (``server/check.py``).

``cases`` and ``grade`` talk to a running server (``--url``, default
``http://127.0.0.1:8000``) with nothing but the standard library, so an
autograder image needs only Python to use them. ``grade`` exits 0 when every
case passed, 1 when some failed, 2 when the request itself failed.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import urllib.error
import urllib.parse
import urllib.request

from . import lan
from .settings import add_arguments, from_args, to_env, uvicorn_options

DEFAULT_URL = "http://127.0.0.1:8000"


def _serve(args) -> int:
    import uvicorn

    try:
        settings = from_args(args)
    except ValueError as e:  # a bad flag or QUATLAB_* value: say which, no traceback
        raise SystemExit(f"quatlab serve: {e}") from None
    if args.workers > 1 and not settings.broadcast:
        print("quatlab serve: with several workers, presenting and following need --broadcast redis://HOST:PORT/DB "
              "(a follower may land on another worker; see docs/presenting.md)", file=sys.stderr)
    # uvicorn builds the app in each worker process (factory=True): the settings
    # travel there as QUATLAB_* variables, which create_app() reads.
    os.environ.update(to_env(settings))
    host = args.host or (lan.LECTURE_HOST if args.lecture else "127.0.0.1")
    os.environ[lan.LISTEN_ENV] = host  # the app tells the page where the class can reach it
    quiet = {}
    if args.lecture:
        _print_lecture(host, args.port)
        # A class of 200 loading the page and following makes thousands of per-request and
        # per-connection lines, which would scroll the QR code off the projected terminal:
        # only warnings (and the dropped-connection counts, once a second) are printed.
        quiet = {"log_level": "warning", "access_log": False}
    uvicorn.run("quatlab.app:create_app", factory=True, host=host, port=args.port,
                workers=args.workers, **uvicorn_options(settings), **quiet)
    return 0


def _print_lecture(host: str, port: int) -> None:
    """The addresses the class can open, each with its QR code, before the server starts."""
    urls = lan.addresses(host, port)
    print(f"quatlab serve --lecture: listening on {host}:{port}, reachable by anyone on these networks "
          "(docs/presenting.md, \"Serving a lecture\": what that exposes).")
    if not urls:
        print("No network address found (only loopback): students cannot reach this machine. "
              "Connect it to the hall's network and start again.")
    for url in urls:
        print(f"\n  The class opens {url}/  (Present gives the follow link of a room)")
        try:
            import segno

            segno.make(url + "/", error="m").terminal(compact=True)
        except Exception:  # a terminal that cannot show it: the URL is enough
            pass
    print("\nReady when the class can open it; only warnings are printed from here on (Ctrl-C ends the lecture).")
    sys.stdout.flush()


class ApiError(Exception):
    pass


def request(url: str, path: str, body=None, params=None, timeout: float = 60.0):
    """GET (or POST ``body`` as JSON) ``url + /api/v1 + path``; the decoded JSON reply."""
    full = url.rstrip("/") + "/api/v1" + path
    if params:
        full += "?" + urllib.parse.urlencode(params)
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(full, data=data, method="GET" if body is None else "POST",
                                 headers={"content-type": "application/json", "accept": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=timeout) as reply:
            return json.loads(reply.read())
    except urllib.error.HTTPError as exc:
        text = exc.read().decode(errors="replace")
        try:
            detail = json.loads(text).get("detail", text)
        except ValueError:
            detail = text
        raise ApiError(f"{exc.code} from {full}: {json.dumps(detail) if not isinstance(detail, str) else detail}")
    except (urllib.error.URLError, OSError) as exc:
        raise ApiError(f"cannot reach {full}: {exc}; is `quatlab serve` running (--url)?")


def _cases(args) -> int:
    try:
        reply = request(args.url, f"/grade/{urllib.parse.quote(args.suite)}/cases",
                        params={"seed": args.seed, "n": args.n})
    except ApiError as exc:
        print(f"quatlab cases: {exc}", file=sys.stderr)
        return 2
    json.dump(reply, sys.stdout, indent=args.indent)
    print()
    return 0


def _grade(args) -> int:
    try:
        with open(args.answers, encoding="utf-8") as f:
            data = json.load(f)
    except (OSError, ValueError) as exc:
        print(f"quatlab grade: cannot read {args.answers}: {exc}", file=sys.stderr)
        return 2
    # Either a whole grading request {seed, n, answers, ...} or just the list of answers.
    body = dict(data) if isinstance(data, dict) else {"answers": data}
    if not isinstance(data, dict):
        body["n"] = len(data) if isinstance(data, list) and data else 10
    for key in ("seed", "n", "compare", "atol", "rtol"):
        value = getattr(args, key)
        if value is not None:
            body[key] = value
    params = {} if args.format == "json" else {"format": args.format}
    try:
        reply = request(args.url, f"/grade/{urllib.parse.quote(args.suite)}", body, params)
    except ApiError as exc:
        print(f"quatlab grade: {exc}", file=sys.stderr)
        return 2
    if args.json or args.format != "json":  # for scripts: the reply itself, nothing else
        json.dump(reply, sys.stdout, indent=args.indent)
        print()
    else:
        print(summary(reply))
    if args.format == "prairielearn":
        return 0 if reply.get("score") == 1 else 1
    return 0 if reply.get("score") == reply.get("max_score") else 1


def summary(g: dict) -> str:
    """What a TA reads at a terminal: a line per failing case with its message, the notes, the score."""
    lines = [f"FAIL {c['id']}: {c['message']}" for c in g["cases"] if not c["passed"]]
    lines += [f"note: {n}" for n in g["notes"]]
    lines.append(f"score: {g['score']} / {g['max_score']} ({g['suite']}, seed {g['seed']}, compare={g['compare']}, "
                 f"atol={g['atol']:g}, rtol={g['rtol']:g})")
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="quatlab", description="QuatLab: learn, teach and grade quaternions.")
    sub = parser.add_subparsers(dest="command", required=True)
    serve = sub.add_parser("serve", help="run the web app and API")
    serve.add_argument("--host", default=None,
                       help="the address to listen on (default 127.0.0.1: this machine only; --lecture: 0.0.0.0)")
    serve.add_argument("--lecture", action="store_true",
                       help="serve a lecture hall: listen on the network and print the addresses the class can "
                            "open, with QR codes (docs/presenting.md)")
    serve.add_argument("--port", type=int, default=8000)
    serve.add_argument("--workers", type=int, default=1, metavar="N",
                       help="processes to run, each with its own renderer (default 1; see docs/deployment.md)")
    add_arguments(serve)  # one flag per Settings field (server/settings.py)
    serve.set_defaults(func=_serve)

    def client(p):
        p.add_argument("--url", default=DEFAULT_URL, help=f"the QuatLab server (default {DEFAULT_URL})")
        p.add_argument("--indent", type=int, default=2, help="JSON indentation of the output")

    cases = sub.add_parser("cases", help="print the seeded test cases of a grading suite (JSON)")
    cases.add_argument("suite", help="a suite name: slerp, rbt_multiply, ... (GET /api/v1/grade/suites)")
    cases.add_argument("--seed", type=int, default=0, help="0 <= seed < 2**63 (default 0)")
    cases.add_argument("-n", type=int, default=10, help="number of cases, 1 to 1000 (default 10)")
    client(cases)
    cases.set_defaults(func=_cases)

    grade = sub.add_parser("grade", help="grade a JSON file of answers; exit 0 if all passed, 1 if not")
    grade.add_argument("suite")
    grade.add_argument("answers", help='a JSON file: {"seed", "n", "answers": [{id, output}]} or just the list')
    grade.add_argument("--seed", type=int, default=None, help="override the file's seed")
    grade.add_argument("-n", type=int, default=None, help="override the file's n (default: the number of answers)")
    grade.add_argument("--compare", choices=["exact", "rotation"], default=None)
    grade.add_argument("--atol", type=float, default=None)
    grade.add_argument("--rtol", type=float, default=None)
    grade.add_argument("--format", choices=["json", "gradescope", "prairielearn"], default="json",
                       help="gradescope/prairielearn: print that system's result file (JSON)")
    grade.add_argument("--json", action="store_true", help="print the whole JSON reply instead of the summary")
    client(grade)
    grade.set_defaults(func=_grade)
    try:
        from .autograde import add_parser as add_autograde
    except (ImportError, OSError):  # pwd, resource, libc: the sandbox is Linux's; serve and grade run anywhere
        pass
    else:
        add_autograde(sub)
        from .check import add_parser as add_check  # shares the autograder's runner and grading
        add_check(sub)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        code = args.func(args)
        sys.stdout.flush()
    except BrokenPipeError:  # `quatlab cases slerp | head`: the reader has all it wants; end quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit
        return 128 + signal.SIGPIPE
    return code


if __name__ == "__main__":
    sys.exit(main())
