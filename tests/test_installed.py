"""The installed product, not the checkout: the wheel built from this tree, installed into
a fresh virtualenv outside it, served by ``quatlab serve`` from an unrelated folder.

This is how a student (``pipx install``, ``uv tool install``) and the autograders'
``setup.sh`` get QuatLab, and what the checkout's editable install cannot show: that the
pages and every vendored asset are inside the wheel and found through the package, and
that the wheel adds no generic top-level module (``server``) to the user's environment.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time
import urllib.error
import urllib.request
import zipfile
from pathlib import Path
from urllib.parse import urljoin, urlparse

import pytest

from bench._common import free_port

from .conftest import need

ROOT = Path(__file__).resolve().parent.parent
LESSONS = sorted(p.name for p in (ROOT / "static" / "lessons").glob("*.html") if p.name != "index.html")
PAGES = ["/", "/lessons/", *(f"/lessons/{name}" for name in LESSONS), "/docs", "/?mode=projector"]


@pytest.fixture(scope="module")
def wheel(quatlab_wheel) -> Path:
    return quatlab_wheel


@pytest.fixture(scope="module")
def installed(wheel, tmp_path_factory) -> Path:
    """A fresh virtualenv, outside the checkout, with the wheel and its dependencies (pip's
    cache holds them after `make test`'s own install, so this needs no download there)."""
    venv = tmp_path_factory.mktemp("fresh") / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    subprocess.run([sys.executable, "-m", "pip", "--python", str(venv / "bin" / "python"), "install", "-q",
                    "--disable-pip-version-check", str(wheel)], check=True, timeout=600)
    return venv


def clean_env() -> dict:
    """No trace of the checkout: no PYTHONPATH, no virtualenv of ours on PATH."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep) if str(ROOT) not in p)
    return env


def test_the_wheel_holds_the_pages_and_every_vendored_asset_under_quatlab(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    tops = {name.split("/")[0] for name in names if not name.split("/")[0].endswith(".dist-info")}
    assert tops == {"quat_core", "quatlab"}, f"the wheel installs top-level names {sorted(tops)}"
    for path in (ROOT / "static").rglob("*"):
        if path.is_file() and "__pycache__" not in path.parts:
            assert f"quatlab/static/{path.relative_to(ROOT / 'static')}" in names, f"{path} is not in the wheel"


@pytest.fixture(scope="module")
def served(installed, tmp_path_factory):
    """``quatlab serve`` of the fresh virtualenv, run from a folder that has nothing of ours."""
    elsewhere = tmp_path_factory.mktemp("elsewhere")
    port = free_port()
    proc = subprocess.Popen([str(installed / "bin" / "quatlab"), "serve", "--host", "127.0.0.1", "--port", str(port)],
                            cwd=elsewhere, env=clean_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 60
    while True:
        try:
            urllib.request.urlopen(url + "/api/v1/version", timeout=2).read()
            break
        except OSError:
            if proc.poll() is not None or time.monotonic() > deadline:
                proc.kill()
                raise AssertionError(f"quatlab serve did not start: {proc.stderr.read().decode()[-2000:]}")
            time.sleep(0.2)
    yield url
    proc.terminate()
    try:
        proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()


def test_the_installed_package_comes_from_the_fresh_virtualenv(installed, tmp_path):
    code = ("import importlib.util, json, quatlab, quat_core; from quatlab.assets import STATIC_DIR; "
            "print(json.dumps([quatlab.__file__, quat_core.__file__, str(STATIC_DIR), "
            "importlib.util.find_spec('server') is not None]))")
    out = subprocess.run([str(installed / "bin" / "python"), "-c", code], cwd=tmp_path, env=clean_env(),
                         capture_output=True, text=True, check=True).stdout
    package, core, static, has_server = json.loads(out)
    for path in (package, core, static):
        assert Path(path).is_relative_to(installed), f"{path} is not from the installed wheel"
    assert not has_server, "the wheel must not install a top-level module named server"
    run = subprocess.run([str(installed / "bin" / "python"), "-m", "quatlab", "--help"], cwd=tmp_path,
                         env=clean_env(), capture_output=True, text=True)
    assert run.returncode == 0 and "serve" in run.stdout


def fetch(url: str) -> tuple[int, str, bytes]:
    try:
        with urllib.request.urlopen(url, timeout=30) as r:
            return r.status, r.headers.get("content-type", ""), r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.headers.get("content-type", ""), e.read()


ASSET = re.compile(rb'''(?:src|href)\s*=\s*["']([^"'#]+)["']''')
MODULE = re.compile(rb'''(?:\bimport\s*(?:[\w*{}\s,]+\s*from\s*)?|\bimport\(\s*|new\s+Worker\(\s*(?:new\s+URL\(\s*)?)["']([^"']+)["']''')
# A @font-face's src lists fallbacks; a browser loads the first it can (KaTeX's woff2), so
# only the first url() of each src counts.
CSS_URL = re.compile(rb'''(?<![-\w])(?:src\s*:\s*)?url\(\s*["']?([^"')]+)["']?\s*\)(?:[^;}]*)''')


def linked(url: str, kind: str, body: bytes) -> list[str]:
    """The same-site URLs a page, module or stylesheet loads."""
    pattern = {"html": [ASSET, MODULE], "js": [MODULE], "css": [CSS_URL]}[kind]
    found = [m.decode() for p in pattern for m in p.findall(body)]
    out = []
    for ref in found:
        if ref.startswith(("data:", "mailto:", "javascript:")) or "${" in ref:
            continue
        absolute = urljoin(url, ref)
        if urlparse(absolute).netloc == urlparse(url).netloc:
            out.append(absolute.split("?")[0] if kind != "html" else absolute)
    return out


def test_every_page_and_every_asset_it_loads_answer_from_the_installed_wheel(served):
    seen, todo, failed = set(), [served + p for p in PAGES] + [served + "/favicon.ico"], []
    while todo:
        url = todo.pop()
        if url in seen:
            continue
        seen.add(url)
        status, ctype, body = fetch(url)
        if status != 200:
            failed.append(f"{url}: {status}")
            continue
        kind = ("html" if "html" in ctype else "js" if "javascript" in ctype
                else "css" if "css" in ctype else None)
        if kind and "/api/" not in url and not (kind == "js" and "/vendor/" in url):  # bundles, not modules
            todo.extend(linked(url, kind, body))
    assert not failed, failed
    assert len(seen) > 60, f"only {len(seen)} URLs were found: the crawl is broken"
    assert any("/vendor/katex/" in u for u in seen) and any("/vendor/swagger-ui/" in u for u in seen)


def test_a_render_and_a_websocket_view_work_installed(served):
    need("egl")
    from websockets.sync.client import connect

    _, _, body = fetch(served + "/api/v1/scene/default")
    req = urllib.request.Request(served + "/api/v1/render", method="POST",
                                 data=json.dumps({"state": json.loads(body)["state"], "width": 64, "height": 48}).encode(),
                                 headers={"content-type": "application/json"})
    with urllib.request.urlopen(req, timeout=60) as r:
        assert r.status == 200 and r.read().startswith(b"\x89PNG")
    with connect(served.replace("http", "ws") + "/api/v1/view", proxy=None) as ws:
        assert json.loads(ws.recv(timeout=10))["type"] == "hello"
        ws.send(json.dumps({"type": "viewport", "width": 160, "height": 120, "dpr": 1, "id": 1}))
        deadline = time.monotonic() + 60
        while True:
            message = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
            if isinstance(message, bytes):
                assert message[:2] == b"\xff\xd8" or message.startswith(b"\x89PNG")
                break


def test_the_pages_load_in_chromium_without_a_failed_request(served, browser):
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    bad = []
    page.on("response", lambda r: r.status >= 400 and bad.append(f"{r.status} {r.url}"))
    page.on("requestfailed", lambda r: bad.append(f"failed {r.url}"))
    page.on("console", lambda m: m.type == "error" and bad.append(f"console: {m.text}"))
    try:
        for path in ["/", "/lessons/", f"/lessons/{LESSONS[4]}", "/docs"]:
            page.goto(served + path, wait_until="networkidle")
    finally:
        page.close()
    assert not bad, bad
