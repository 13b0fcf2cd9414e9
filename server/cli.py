"""The ``quatlab`` command: ``quatlab serve`` (and more subcommands later)."""

from __future__ import annotations

import argparse
import sys

from .settings import add_arguments, from_args, to_env


def _serve(args) -> int:
    import os

    import uvicorn

    try:
        settings = from_args(args)
    except ValueError as e:  # a bad flag or QUATLAB_* value: say which, no traceback
        raise SystemExit(f"quatlab serve: {e}") from None
    # uvicorn builds the app in each worker process (factory=True): the settings
    # travel there as QUATLAB_* variables, which create_app() reads.
    os.environ.update(to_env(settings))
    uvicorn.run(
        "server.app:create_app", factory=True, host=args.host, port=args.port, workers=args.workers,
        ws_max_size=settings.ws_max_message_bytes,  # the protocol layer closes 1009 beyond
        ws_ping_interval=settings.ws_ping_interval_s, ws_ping_timeout=settings.ws_ping_interval_s,
        # On SIGTERM/Ctrl-C: stop accepting, close live views (1012 "service restart"),
        # let HTTP requests in flight finish for up to this long.
        timeout_graceful_shutdown=settings.shutdown_timeout_s,
    )
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="quatlab", description="QuatLab: learn, teach and grade quaternions.")
    sub = parser.add_subparsers(dest="command", required=True)
    serve = sub.add_parser("serve", help="run the web app and API")
    serve.add_argument("--host", default="127.0.0.1")
    serve.add_argument("--port", type=int, default=8000)
    serve.add_argument("--workers", type=int, default=1, metavar="N",
                       help="processes to run, each with its own renderer (default 1; see docs/deployment.md)")
    add_arguments(serve)  # one flag per Settings field (server/settings.py)
    serve.set_defaults(func=_serve)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
