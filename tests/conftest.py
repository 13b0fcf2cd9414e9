"""Shared fixtures: the app in-process, a live uvicorn server, headless Chromium.

In CI (``CI=true``) nothing may skip: a missing Chromium or EGL is an error
there, and ``make test`` installs both first.
"""

from __future__ import annotations

import contextlib
import functools
import os
import shutil
import subprocess
import sys
import threading
import time

import hypothesis
import pytest

from bench._common import free_port
from quatlab.app import create_app
from quatlab.settings import Settings, uvicorn_options

IN_CI = os.environ.get("CI", "").lower() in ("1", "true", "yes")

# One Hypothesis profile for the whole suite: no per-example deadline, since a loaded
# CI machine (2 cores, a browser and servers running beside) must not turn a slow
# example into a failure. Tests that need fewer examples still say so with @settings.
hypothesis.settings.register_profile("quatlab", deadline=None)
hypothesis.settings.load_profile("quatlab")

CHROMIUM_ARGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]


def chromium_path() -> str | None:
    for candidate in (os.environ.get("QUATLAB_CHROMIUM"), "/usr/bin/chromium",
                      shutil.which("chromium"), shutil.which("chromium-browser")):
        if candidate and os.path.exists(candidate):
            return candidate
    return None


def eventually(check, what: str, timeout: float = 15.0) -> None:
    """Poll ``check()`` until it is true, or fail after ``timeout`` s saying ``what`` was
    awaited: for what a server or a page does a little later (a page writes its URL 150 ms
    after the last state, a connection is let go after its client), which a fixed wait
    misses under load."""
    deadline = time.monotonic() + timeout
    while not check():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


SETUP = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "scripts", "setup.sh")


@functools.lru_cache(maxsize=None)
def _installed(requirement: str) -> bool:
    code = subprocess.run(["bash", SETUP, "--check", requirement], capture_output=True).returncode
    if code == 2:
        raise ValueError(f"{requirement!r} is no requirement of scripts/setup.sh")
    return code == 0


def need(requirement: str) -> None:
    """Skip locally, fail in CI, when the system requirement ``requirement`` is missing.

    The names are scripts/setup.sh's (``egl``, ``chromium``, ``nginx``...), the one list
    that ``make test`` installs from; tests/test_setup.py checks every name asked for here
    is in the Makefile's TEST_NEEDS."""
    if not _installed(requirement):
        skip_or_fail(f"{requirement} is not installed (`scripts/setup.sh {requirement}` installs it)")


def skip_or_fail(why: str) -> None:
    """Skip locally; fail in CI, where nothing may skip."""
    if IN_CI:
        pytest.fail(f"{why} (CI=true: nothing may skip; `make test` installs it)")
    pytest.skip(why)


@pytest.fixture()
def app():
    return create_app(Settings())


@pytest.fixture(scope="module")
def rclient():
    """One app (so one GL context) for a module's rendering tests; skips locally, fails in
    CI, without EGL."""
    from fastapi.testclient import TestClient

    app = create_app(Settings())
    with TestClient(app) as c:
        need("egl")
        assert app.state.renderer.available, f"EGL is installed, yet rendering is unavailable: {app.state.renderer.reason}"
        yield c


@pytest.fixture()
def client(app):
    """A synchronous HTTP client (httpx underneath) talking to the ASGI app."""
    from fastapi.testclient import TestClient

    with TestClient(app) as c:
        yield c


class LiveServer:
    """uvicorn serving create_app() on a free loopback port, in a thread."""

    def __init__(self, settings: Settings | None = None):
        import uvicorn

        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.ws_url = f"ws://127.0.0.1:{self.port}"
        settings = settings or Settings()
        # The same protocol-level options as `quatlab serve`, so tests see the server as deployed.
        config = uvicorn.Config(create_app(settings), host="127.0.0.1", port=self.port,
                                log_level="warning", **uvicorn_options(settings))
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(target=self.server.run, daemon=True)

    def __enter__(self):
        self.thread.start()
        deadline = time.monotonic() + 20
        while not self.server.started:
            if time.monotonic() > deadline or not self.thread.is_alive():
                raise RuntimeError("uvicorn did not start")
            time.sleep(0.02)
        return self

    def __exit__(self, *exc):
        self.server.should_exit = True
        self.thread.join(timeout=10)


@pytest.fixture(scope="session")
def quatlab_wheel(tmp_path_factory):
    """The wheel built from this checkout: what users and the autograders' images install."""
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(out), str(root)],
                   check=True, cwd=out, timeout=300)
    (built,) = out.glob("quatlab-*.whl")
    return built


@pytest.fixture(scope="session")
def live_server():
    with LiveServer() as server:
        yield server


@pytest.fixture(scope="session")
def playwright():
    """One Playwright per test process: its sync API runs an event loop of its own, and a
    second sync_playwright() started beside it refuses ("Sync API inside the asyncio loop")."""
    need("chromium")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        yield p


@pytest.fixture(scope="session")
def browser(playwright):
    b = playwright.chromium.launch(executable_path=chromium_path(), args=CHROMIUM_ARGS)
    yield b
    b.close()


@contextlib.contextmanager
def watched_page(browser, width: int = 1100, height: int = 760):
    """A page in a fresh browser context (a laptop of its own); any console error or
    warning on it fails the test when the block ends (``page.console_problems``)."""
    context = browser.new_context(viewport={"width": width, "height": height})
    pg = context.new_page()
    problems: list[str] = []
    pg.on("console", lambda m: problems.append(f"{m.type}: {m.text}") if m.type in ("error", "warning") else None)
    pg.on("pageerror", lambda e: problems.append(f"pageerror: {e}"))
    pg.console_problems = problems
    yield pg
    context.close()
    assert not problems, "console errors/warnings: " + "; ".join(problems)


@pytest.fixture()
def page(browser):
    """A fresh browser context and page; fails the test on any console error or warning."""
    with watched_page(browser) as pg:
        yield pg
