"""Render every golden case and write ``tests/golden/<name>.png``: ``python -m tests.golden.regenerate``.

Renders through the real HTTP route (in-process), exactly as the test does.
Look at the images before committing them.
"""

from __future__ import annotations

import sys

from fastapi.testclient import TestClient

from quatlab.app import create_app
from quatlab.settings import Settings

from . import CASES, path


def main() -> int:
    with TestClient(create_app(Settings())) as client:
        if not client.app.state.renderer.available:
            print(f"cannot render: {client.app.state.renderer.reason}", file=sys.stderr)
            return 1
        for name, (endpoint, body) in CASES.items():
            reply = client.post("/api/v1" + endpoint, json=body)
            if reply.status_code != 200:
                print(f"{name}: {reply.status_code} {reply.text}", file=sys.stderr)
                return 1
            path(name).write_bytes(reply.content)
            print(f"wrote {path(name)} ({len(reply.content)} bytes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
