"""Benchmark of the live view: the page at lecture sizes, the frames, and capacity.

    .venv/bin/python bench/view.py                  # all parts
    .venv/bin/python bench/view.py --part page      # (1) only
    .venv/bin/python bench/view.py --part page --window 1600x900 --window "1366x768/?mode=projector"
    .venv/bin/python bench/view.py --part frames    # (2) only
    .venv/bin/python bench/view.py --part capacity --clients 1 4 16 --seconds 5

It starts its own server (``quatlab serve``'s uvicorn settings, in a separate
process, so the clients do not compete with it for the GIL) on a free port.

(1) In the page: headless Chromium (Debian's, as the tests use) opens the
view in each of :data:`PAGES` -- a 640x480 view, a 1280x800 window at ``/``,
a 1920x1080 window at ``/?mode=projector`` -- and drags with the left button,
one mouse move every 1/60 s for 5 s, then releases; then five short drags,
each released. The page measures with its own clock (``window.__viewStats``,
see static/js/view/stats.js): the time from each pointer event's ``timeStamp``
to the moment the frame that includes it is drawn on the canvas; moving
frames drawn per second and per input event; input events per second (a busy
main thread gets fewer than 60); moving-frame bytes per second; and the time
from each release to its still (PNG) being drawn. In the same run, the same
drag on a zero-work echo page (a WebSocket that echoes each pointer event's
stamp, from its own process) gives the floor: what the browser, the harness
and this machine's load cost before QuatLab does anything. Right after each
page, the same page on a render-free server (:data:`RENDER_FREE`: QuatLab's
server with no GL work or encoding, sending each size's first frame again,
frames of the readable floor's size) gives the page's floor: what QuatLab's
page, protocol and server loop cost with a renderer that takes no time
(``--no-render-free`` skips it). Where the time goes: the median time from an
event to its frame's bytes arriving in the page, the part of it spent in the server (``image.server_ms``: from reading the input
to sending the frame) and in drawing (``image.render_ms``), and the page's
decode + draw; and the CPU each process below the benchmark used during the
long drag, per frame (server, Chromium's page, compositor, network and browser
processes, Playwright's driver): with two cores, 33 ms a frame is all there is
at 60 fps, and what the floor's processes use of it is the harness's.
Targets (issue 12): 1280x800 median < 8 ms, >= 55 fps, >= 0.95 frames per
input, still <= 50 ms; 1920x1080 projector < 12 ms, >= 55 fps, >= 0.9,
still <= 80 ms.

(2) Frames: a Python client drags at 60 Hz at 640x480 as the page does and
keeps every moving frame; for a sample of them, the still of the same state
(``POST /api/v1/render``, PNG, MSAA) is the reference, and the moving frame,
scaled to it as the browser does (bilinear), is compared by PSNR. Also what
per-message deflate would cost and save on these frames (zlib, raw deflate at
the level ``websockets`` uses) -- why the server turns it off.
Target: <= 1.2 MB/s at PSNR >= 27 dB.

(3) Capacity: N Python WebSocket clients speaking docs/view-protocol.md, each
dragging at 60 Hz at 640x480 for S seconds, in one asyncio process. Per
client: frames per second received, and the latency from sending a drag to
receiving the frame that includes it. Targets: 4 clients >= 55 fps each;
16 clients fair (each within 20% of the mean) with >= 200 fps in total.

Timings depend on the machine and on what else runs on it; the figures are
printed with the machine's description (load average included), and the echo
floor of the same run says how much of a figure is the machine's.
"""

from __future__ import annotations

import argparse
import asyncio
import io
import json
import math
import os
import statistics
import subprocess
import sys
import time
import zlib
from pathlib import Path

try:
    from websockets.asyncio.client import connect
except ImportError:  # websockets < 13
    from websockets import connect

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench._common import free_port, machine, percentile, stop, wait_listening  # noqa: E402

WIDTH, HEIGHT = 640, 480
CHROMIUM_ARGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]
#: The page configurations of part (1): name, window size, path, view size forced (or None).
PAGES = (
    ("640x480 view", (WIDTH + 480, HEIGHT + 200), "/", (WIDTH, HEIGHT)),
    ("1280x800 window, /", (1280, 800), "/", None),
    ("1920x1080 window, /?mode=projector", (1920, 1080), "/?mode=projector", None),
)
#: Also with --all-pages: the full-HD window without the projector mode (a larger view).
MORE_PAGES = (("1920x1080 window, /", (1920, 1080), "/", None),)


# ---------------------------------------------------------------- the servers

#: The render-free server of the page's floor: QuatLab's server with the GL work and the
#: encoding taken out. Each size's first frame is drawn and encoded for real; later frames of
#: that size send its bytes again. With the frame budget at zero every moving frame has the
#: readable floor's size, which is what the real server picks at the lecture sizes here.
RENDER_FREE = """
from quatlab.render import encode, gl
_draw, _encode, _drawn, _encoded = gl.GLRenderer.render, encode.encode, set(), {}
def render(self, frame, buffer, msaa=True):
    if (frame.width, frame.height, msaa) not in _drawn:
        _drawn.add((frame.width, frame.height, msaa))
        _draw(self, frame, buffer, msaa)
def encode_once(buffer, width, height, fmt="png", quality=85, labels=()):
    key = (width, height, fmt, quality, labels)
    if key not in _encoded:
        _encoded[key] = _encode(buffer, width, height, fmt, quality, labels)
    return _encoded[key]
gl.GLRenderer.render, encode.encode = render, encode_once
"""


class Server:
    """``quatlab serve`` on a free loopback port, in its own process (``render_free``: the
    page's floor, :data:`RENDER_FREE`)."""

    def __init__(self, deflate: bool = False, root: Path = ROOT, render_free: bool = False):
        self.deflate = deflate
        self.render_free = render_free
        self.root = root  # another checkout's server and pages, for an A/B run (--server-root)
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.ws_url = f"ws://127.0.0.1:{self.port}"

    def __enter__(self):
        code = ("import sys; from quatlab.cli import main; "
                f"sys.exit(main(['serve', '--host', '127.0.0.1', '--port', '{self.port}']))")
        if self.deflate:  # the same app, with uvicorn told to offer per-message deflate
            code = ("import uvicorn; from quatlab.settings import Settings, uvicorn_options; "
                    "o = {**uvicorn_options(Settings.from_env()), 'ws_per_message_deflate': True}; "
                    "uvicorn.run('quatlab.app:create_app', factory=True, host='127.0.0.1', "
                    f"port={self.port}, log_level='warning', **o)")
        env = {**os.environ, "PYTHONPATH": str(self.root)}
        if self.render_free:
            code = RENDER_FREE + code
            env["QUATLAB_VIEW_FRAME_BUDGET_MS"] = "1e-6"
        self.proc = subprocess.Popen([sys.executable, "-c", code], cwd=self.root, env=env,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        wait_listening(self.proc, self.port)
        self._warm()
        return self

    def _warm(self):
        """One render so the GL context exists before anything is timed."""
        import httpx

        from quat_core import scene

        body = {"state": scene.state_to_dict(scene.default_state()), "width": WIDTH, "height": HEIGHT,
                "format": "jpeg"}
        r = httpx.post(self.url + "/api/v1/render", json=body, timeout=60)
        if r.status_code != 200:
            raise RuntimeError(f"the server cannot render ({r.status_code}): {r.text[:300]}")

    def __exit__(self, *exc):
        stop(self.proc)


#: The echo server also serves its page over http://127.0.0.1 (a secure context, like
#: QuatLab's page): Chromium offers pointerrawupdate only there, and pointermove, aligned
#: to animation frames, would add ~10 ms to the floor.
ECHO_SERVER = """
import asyncio, sys
from http import HTTPStatus
from websockets.asyncio.server import serve
PAGE = sys.stdin.read()
async def echo(ws):
    async for message in ws:
        await ws.send(message)
def page(connection, request):
    if request.headers.get("Upgrade", "").lower() != "websocket":
        response = connection.respond(HTTPStatus.OK, PAGE)
        response.headers["Content-Type"] = "text/html; charset=utf-8"
        return response
async def main():
    async with serve(echo, "127.0.0.1", int(sys.argv[1]), compression=None, process_request=page):
        await asyncio.Future()
asyncio.run(main())
"""

#: The zero-work page: each pointer event's stamp goes out on a WebSocket and comes back.
ECHO_PAGE = """<!doctype html><html><body style="margin:0">
<div id="pad" style="position:fixed;inset:0;background:#8cf"></div>
<script>
const stats = {events: 0, frames: 0, latencies: [], clear() { this.events = 0; this.frames = 0; this.latencies = []; }};
window.__viewStats = stats;
const ws = new WebSocket("ws://127.0.0.1:PORT/");
ws.onmessage = (e) => { stats.frames++; stats.latencies.push(performance.now() - Number(e.data)); };
const raw = "onpointerrawupdate" in window;
document.getElementById("pad").addEventListener(raw ? "pointerrawupdate" : "pointermove", (e) => {
  if (!e.buttons || ws.readyState !== 1) return;
  stats.events++;
  ws.send(String(e.timeStamp));
});
</script></body></html>"""


class EchoServer:
    """A WebSocket echo server in its own process (as QuatLab's server is)."""

    def __enter__(self):
        self.port = free_port()
        self.proc = subprocess.Popen([sys.executable, "-c", ECHO_SERVER, str(self.port)], cwd=ROOT,
                                     stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        self.proc.stdin.write(ECHO_PAGE.replace("PORT", str(self.port)).encode())
        self.proc.stdin.close()
        wait_listening(self.proc, self.port)
        return self

    def __exit__(self, *exc):
        stop(self.proc)


# ---------------------------------------------------------------- (1) the page

#: What each process below this benchmark is, by its command line (first match wins).
PROCESS_KINDS = (("quatlab.cli", "server"), ("websockets.asyncio.server", "server"), ("--type=renderer", "page"),
                 ("--type=gpu-process", "compositor"), ("--type=utility", "network"), ("chromium", "browser"),
                 ("playwright", "harness"))


def cpu_seconds() -> dict:
    """CPU seconds (user + system) so far of every process descending from this one, summed by
    :data:`PROCESS_KINDS` (the server, Chromium's page, compositor (its "GPU process", which
    composites in software here), network and browser processes, Playwright's driver)."""
    procs = {}
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            stat = Path(f"/proc/{pid}/stat").read_text()
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace")
        except (OSError, ValueError):
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        procs[int(pid)] = (int(fields[1]), (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK"), cmd)
    mine, totals = {os.getpid()}, {}
    for _ in range(8):  # parents before children, whatever the pid order: a few passes
        mine |= {pid for pid, (ppid, _, _) in procs.items() if ppid in mine}
    for pid in mine - {os.getpid()}:
        _, seconds, cmd = procs[pid]
        kind = next((k for key, k in PROCESS_KINDS if key in cmd), None)
        if kind:
            totals[kind] = totals.get(kind, 0.0) + seconds
    return totals


def _measured_drag(page, box, seconds, rate):
    """:func:`_drag`, and the CPU seconds each kind of process used meanwhile (:func:`cpu_seconds`)."""
    before = cpu_seconds()
    moves, elapsed = _drag(page, box, seconds, rate)
    return moves, elapsed, {k: v - before.get(k, 0.0) for k, v in cpu_seconds().items()}


def _per_frame_ms(cpu: dict, frames: int) -> dict:
    return {k: 1000 * v / max(1, frames) for k, v in sorted(cpu.items())}


def _drag(page, box, seconds, rate):
    """The long drag: a slow circle around the view's centre, one move every 1/rate s."""
    cx, cy = box[0] + box[2] / 2, box[1] + box[3] / 2
    rx, ry = 0.19 * box[2], 0.19 * box[3]

    def at(t):
        return cx + rx * math.cos(t * 2.0), cy + ry * math.sin(t * 2.0)

    page.mouse.move(*at(0))
    page.mouse.down()
    page.evaluate("window.__viewStats.clear()")
    start = time.perf_counter()
    n = int(seconds * rate)
    for i in range(1, n + 1):
        delay = start + i / rate - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        page.mouse.move(*at(i / rate))
    elapsed = time.perf_counter() - start
    page.mouse.up()
    return n, elapsed


def _figures(stats: dict, moves: int, elapsed: float) -> dict:
    lat = stats["latencies"]
    return {
        "mouse_moves": moves, "events": stats["events"], "frames": stats["frames"],
        "events_per_s": stats["events"] / elapsed, "fps": stats["frames"] / elapsed,
        "frames_per_event": stats["frames"] / max(1, stats["events"]),
        "latency_ms": {"median": percentile(lat, 50), "p90": percentile(lat, 90), "p99": percentile(lat, 99),
                       "max": max(lat, default=float("nan"))},
    }


def bench_page(browser, server: Server, name, window, path, view, seconds, rate) -> dict:
    page = browser.new_page(viewport={"width": window[0], "height": window[1]}, device_scale_factor=1)
    problems = []
    page.on("console", lambda m: problems.append(m.text) if m.type in ("error", "warning") else None)
    page.goto(server.url + path)
    if view is not None:  # the view at exactly this CSS size (CSSOM styles are allowed by the page's CSP)
        page.evaluate(f"""() => {{
            const v = document.querySelector('#view');
            v.style.flex = 'none'; v.style.width = '{view[0]}px'; v.style.height = '{view[1]}px';
        }}""")
        page.wait_for_function(f"() => window.__view.size.width === {view[0]} && window.__view.size.height === {view[1]}")
    else:
        page.wait_for_function("() => window.__view && window.__view.size.width > 0")
    box = page.evaluate("() => { const r = document.querySelector('[data-testid=view]').getBoundingClientRect();"
                        " return [r.left, r.top, r.width, r.height]; }")
    raw = page.evaluate("'onpointerrawupdate' in window")
    moves, elapsed, cpu = _measured_drag(page, box, seconds, rate)
    page.wait_for_timeout(300)
    stats = page.evaluate("() => ({...window.__viewStats})")
    stills = list(stats["stillDelays"])
    cx, cy = box[0] + box[2] / 2, box[1] + box[3] / 2
    for k in range(5):  # short drags, each released: the still's delay
        page.mouse.move(cx, cy)
        page.mouse.down()
        for i in range(1, 11):
            page.mouse.move(cx + 4 * i, cy - 2 * i * (1 if k % 2 else -1))
            time.sleep(1 / rate)
        page.evaluate("window.__viewStats.stillDelays.length = 0")
        page.mouse.up()
        page.wait_for_function("() => window.__viewStats.stillDelays.length > 0", timeout=5000)
        stills += page.evaluate("window.__viewStats.stillDelays")
    size = page.evaluate("window.__view.size")
    page.close()
    return {
        "name": name, "window": window, "view": [size["width"], size["height"]],
        "source": "pointerrawupdate" if raw else "pointermove", "off_thread": stats.get("offThread"),
        **_figures(stats, moves, elapsed),
        "moving_bytes_per_s": stats.get("movingBytes", 0) / elapsed, "dropped": stats.get("dropped", 0),
        "still_ms": stills, "draw_ms_median": percentile(stats["drawMs"], 50),
        "arrival_ms_median": percentile(stats.get("arrivals", []), 50),
        "server_ms_median": percentile(stats.get("serverMs", []), 50),
        "render_ms_median": percentile(stats.get("renderMs", []), 50),
        "scale_median": percentile(stats.get("scales", []), 50),
        "console_problems": problems,
        "cpu_ms_per_frame": _per_frame_ms(cpu, stats["frames"]),
    }


def bench_echo(browser, echo: EchoServer, seconds, rate) -> dict:
    page = browser.new_page(viewport={"width": 1280, "height": 800}, device_scale_factor=1)
    page.goto(f"http://127.0.0.1:{echo.port}/")
    page.wait_for_function("() => window.__viewStats !== undefined")
    raw = page.evaluate("'onpointerrawupdate' in window")
    page.wait_for_timeout(200)  # the WebSocket opens
    moves, elapsed, cpu = _measured_drag(page, [0, 0, 1280, 800], seconds, rate)
    page.wait_for_timeout(200)
    stats = page.evaluate("() => ({...window.__viewStats})")
    page.close()
    return {"name": "zero-work echo page (floor)", "source": "pointerrawupdate" if raw else "pointermove",
            **_figures(stats, moves, elapsed),
            "cpu_ms_per_frame": _per_frame_ms(cpu, stats["frames"])}


def print_page(r: dict) -> None:
    lat = r["latency_ms"]
    print(f"  {r['name']}, input from {r['source']}" + (
        f" (view {r['view'][0]}x{r['view'][1]}, frames drawn"
        f" {'in a worker' if r['off_thread'] else 'on the main thread'})" if "view" in r else ""))
    print(f"    event-to-frame: median {lat['median']:.1f} ms, p90 {lat['p90']:.1f}, p99 {lat['p99']:.1f},"
          f" max {lat['max']:.1f}")
    print(f"    fps {r['fps']:.1f} for {r['events_per_s']:.1f} input events/s; frames per input"
          f" {r['frames_per_event']:.2f} ({r['frames']} frames, {r['events']} events, {r['mouse_moves']} mouse moves)")
    cpu = r["cpu_ms_per_frame"]
    print("    CPU per frame: " + ", ".join(f"{k} {v:.1f}" for k, v in cpu.items())
          + f" ms; all {sum(cpu.values()):.1f} ms (two cores have 33 ms a frame at 60 fps)")
    if "still_ms" in r:
        st = r["still_ms"]
        print(f"    moving frames {r['moving_bytes_per_s'] / 1e6:.2f} MB/s at scale {r['scale_median']:.2f} (median);"
              f" {r['dropped']} frames dropped (newest wins)")
        print(f"    where the time goes (medians): event to bytes in the page {r['arrival_ms_median']:.1f} ms"
              f" (of which in the server {r['server_ms_median']:.1f}, queue+draw+encode {r['render_ms_median']:.1f}),"
              f" decode+draw {r['draw_ms_median']:.1f} ms")
        print("    still after release: " + ", ".join(f"{s:.0f}" for s in st) + " ms"
              f" (median {percentile(st, 50):.0f}, max {max(st, default=float('nan')):.0f})")
        if r["console_problems"]:
            print("    console problems:", r["console_problems"])


def run_pages(server: Server, pages, seconds, rate, free: Server | None = None) -> list[dict]:
    """Each page on ``server``, after the echo floor; then on ``free`` (the render-free
    server), if given, right after it."""
    from playwright.sync_api import sync_playwright

    from tests.conftest import chromium_path

    path = chromium_path()
    if path is None:
        raise SystemExit("Chromium is not installed (apt-get install chromium)")
    results = []
    with sync_playwright() as p, EchoServer() as echo:
        browser = p.chromium.launch(executable_path=path, args=CHROMIUM_ARGS)
        results.append(bench_echo(browser, echo, seconds, rate))
        print_page(results[-1])
        for name, window, url, view in pages:
            results.append(bench_page(browser, server, name, window, url, view, seconds, rate))
            print_page(results[-1])
            if free is not None:
                results.append(bench_page(browser, free, f"{name}: render-free floor", window, url, view,
                                          seconds, rate))
                print_page(results[-1])
        browser.close()
    return results


# ---------------------------------------------------------------- (2) the frames

def psnr(a, b) -> float:
    import numpy as np

    d = np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)
    mse = float((d * d).mean())
    return float("inf") if mse == 0 else 10 * math.log10(255 ** 2 / mse)


async def _collect_frames(url: str, seconds: float, rate: float) -> tuple[list, float]:
    """Drag at ``rate`` Hz at 640x480 (one message each, waiting for nothing) and keep every
    moving frame as (its state reply, its bytes)."""
    frames = []
    async with connect(url + "/api/v1/view", compression=None, max_size=None, proxy=None) as ws:
        json.loads(await ws.recv())
        await ws.send(json.dumps({"type": "viewport", "width": WIDTH, "height": HEIGHT, "dpr": 1, "id": 0}))

        async def reader():
            pending = None
            async for message in ws:
                if isinstance(message, str):
                    reply = json.loads(message)
                    pending = reply if reply["type"] == "state" and reply["image"] else None
                elif pending is not None and not pending["image"]["still"]:
                    frames.append((pending, message))

        task = asyncio.create_task(reader())
        await asyncio.sleep(0.3)
        x, y = WIDTH / 2 + 150, HEIGHT / 2
        await ws.send(json.dumps({"type": "down", "button": "left", "at": [x, y], "id": 1}))
        begin = time.perf_counter()
        n = int(seconds * rate)
        for i in range(1, n + 1):
            await asyncio.sleep(max(0.0, begin + i / rate - time.perf_counter()))
            to = (WIDTH / 2 + 150 * math.cos(i / rate * 2.0), HEIGHT / 2 + 110 * math.sin(i / rate * 2.0))
            await ws.send(json.dumps({"type": "drag", "button": "left", "from": [x, y], "to": list(to), "id": i + 1}))
            x, y = to
        await asyncio.sleep(0.05)
        elapsed = time.perf_counter() - begin
        task.cancel()
    return frames, elapsed


def bench_frames(server: Server, seconds: float, rate: float, samples: int = 12) -> dict:
    import httpx
    from PIL import Image

    frames, elapsed = asyncio.run(_collect_frames(server.ws_url, seconds, rate))
    if not frames:
        raise SystemExit("no moving frames came")
    step = max(1, len(frames) // samples)
    scores, levels = [], {}
    with httpx.Client(base_url=server.url, timeout=60) as c:
        for reply, data in frames[::step]:
            r = c.post("/api/v1/render", json={"state": reply["state"], "width": WIDTH, "height": HEIGHT,
                                                "format": "png"})
            still = Image.open(io.BytesIO(r.content)).convert("RGB")
            moving = Image.open(io.BytesIO(data)).convert("RGB")
            if moving.size != still.size:
                moving = moving.resize(still.size, Image.BILINEAR)
            scores.append(psnr(moving, still))
    for reply, _ in frames:
        key = f"{reply['image']['width']}x{reply['image']['height']}{' msaa' if reply['image']['msaa'] else ''}"
        levels[key] = levels.get(key, 0) + 1
    sizes = [len(d) for _, d in frames]
    # What permessage-deflate would do (websockets' default: level 6, the context kept
    # between messages): to the frames, and to the JSON state replies beside them.
    deflate_ms, deflated, text_ratio = [], [], []
    z = zlib.compressobj(6, zlib.DEFLATED, -15)
    for reply, data in frames[:60]:
        t0 = time.perf_counter()
        out = z.compress(data) + z.flush(zlib.Z_SYNC_FLUSH)
        deflate_ms.append((time.perf_counter() - t0) * 1000)
        deflated.append(len(out) / len(data))
        text = json.dumps(reply, separators=(",", ":")).encode()
        text_ratio.append(len(z.compress(text) + z.flush(zlib.Z_SYNC_FLUSH)) / len(text))
    return {
        "frames": len(frames), "fps": len(frames) / elapsed, "bytes_per_s": sum(sizes) / elapsed,
        "bytes_median": percentile(sizes, 50), "psnr_db": scores, "levels": levels,
        "draw_ms_median": percentile([r["image"]["draw_ms"] for r, _ in frames], 50),
        "encode_ms_median": percentile([r["image"]["encode_ms"] for r, _ in frames], 50),
        "deflate_ms_median": percentile(deflate_ms, 50), "deflate_ratio_median": percentile(deflated, 50),
        "deflate_text_ratio_median": percentile(text_ratio, 50),
        "text_bytes_median": percentile([len(json.dumps(r, separators=(",", ":"))) for r, _ in frames], 50),
    }


def print_frames(r: dict) -> None:
    print(f"  {r['frames']} moving frames, {r['fps']:.1f} fps, {r['bytes_per_s'] / 1e6:.2f} MB/s"
          f" (median {r['bytes_median'] / 1e3:.1f} kB a frame)   (target: <= 1.2 MB/s)")
    print("  sizes chosen by the frame budget: " + ", ".join(f"{k}: {v}" for k, v in sorted(r["levels"].items())))
    print(f"  server: draw median {r['draw_ms_median']:.2f} ms, JPEG {r['encode_ms_median']:.2f} ms")
    ps = r["psnr_db"]
    print(f"  PSNR against the still of the same state: median {percentile(ps, 50):.1f} dB,"
          f" min {min(ps):.1f}, max {max(ps):.1f} ({len(ps)} frames)   (target: >= 27 dB)")
    print(f"  per-message deflate (level 6, context kept): {r['deflate_ms_median']:.2f} ms a frame to save"
          f" {(1 - r['deflate_ratio_median']) * 100:.1f}% of its bytes (median); the {r['text_bytes_median'] / 1e3:.1f} kB"
          f" state reply beside it would shrink by {(1 - r['deflate_text_ratio_median']) * 100:.0f}%")


# ---------------------------------------------------------------- (2) capacity

#: As the page (static/js/view/view.js): at most this many messages unanswered; drags merge meanwhile.
MAX_OUTSTANDING = 8


async def one_client(url: str, seconds: float, rate: float, index: int, start_at: float) -> dict:
    """One viewer dragging at ``rate`` Hz; flow control as docs/view-protocol.md recommends."""
    sent: dict[int, list[float]] = {}  # id -> the times of the mouse events it carries
    latencies: list[float] = []
    render_ms: list[float] = []
    timeline: list[tuple] = []
    frames = 0
    acked = 0
    async with connect(url + "/api/v1/view", compression=None, max_size=None, proxy=None) as ws:
        json.loads(await ws.recv())  # hello
        await ws.send(json.dumps({"type": "viewport", "width": WIDTH, "height": HEIGHT, "dpr": 1, "id": 0}))
        done = asyncio.Event()
        ready = asyncio.Event()  # a reply came: the window may have room
        begin = time.perf_counter()

        async def reader():
            nonlocal frames, acked
            pending = None
            async for message in ws:
                if isinstance(message, str):
                    reply = json.loads(message)
                    if reply.get("input") is not None:
                        acked = max(acked, reply["input"])
                        ready.set()
                    if reply["type"] == "state" and reply["image"]:
                        pending = reply
                    continue
                reply, pending = pending, None
                if reply is None or reply["image"]["still"] or done.is_set():
                    continue
                now = time.perf_counter()
                frames += 1
                render_ms.append(reply["image"]["render_ms"])
                for ident in [k for k in sent if k <= (reply["input"] or 0)]:
                    for t in sent.pop(ident):
                        latencies.append((now - t) * 1000)
                        timeline.append((now - begin, latencies[-1]))

        task = asyncio.create_task(reader())
        loop = asyncio.get_running_loop()
        await asyncio.sleep(max(0.0, start_at - loop.time()) + index * (1 / rate) / 16)
        begin = time.perf_counter()
        x, y, ident = WIDTH / 2, HEIGHT / 2, 1
        await ws.send(json.dumps({"type": "down", "button": "left", "at": [x, y], "id": ident}))
        held = None  # [to, times]: a drag waiting for room in the window
        n = int(seconds * rate)
        i = 0
        while i < n or held:
            if i < n:
                target = begin + (i + 1) / rate
                delay = target - time.perf_counter()
                if delay > 0 and not (held and ident - acked < MAX_OUTSTANDING):
                    ready.clear()
                    try:
                        await asyncio.wait_for(ready.wait(), delay) if held else await asyncio.sleep(delay)
                    except asyncio.TimeoutError:
                        pass
                if time.perf_counter() >= target:
                    i += 1
                    to = (WIDTH / 2 + 150 * math.cos(i / rate * 2.0), HEIGHT / 2 + 110 * math.sin(i / rate * 2.0))
                    if held:
                        held = [to, held[1] + [time.perf_counter()]]
                    else:
                        held = [to, [time.perf_counter()]]
            elif ident - acked >= MAX_OUTSTANDING:
                ready.clear()
                try:
                    await asyncio.wait_for(ready.wait(), 1.0)
                except asyncio.TimeoutError:
                    break
            if held and ident - acked < MAX_OUTSTANDING:
                ident += 1
                sent[ident] = held[1]
                await ws.send(json.dumps({"type": "drag", "button": "left", "from": [x, y], "to": list(held[0]),
                                          "id": ident}))
                x, y = held[0]
                held = None
        await asyncio.sleep(0.05)  # the last frames
        elapsed = time.perf_counter() - begin
        done.set()
        await ws.send(json.dumps({"type": "up"}))
        task.cancel()
    return {"fps": frames / elapsed, "frames": frames, "events": n, "drags_sent": ident - 1,
            "latency_median_ms": percentile(latencies, 50), "latency_p90_ms": percentile(latencies, 90),
            "render_median_ms": percentile(render_ms, 50),
            "latency_last_second_ms": percentile([l for t, l in timeline if t > elapsed - 1.05], 50)}


async def bench_capacity(server: Server, clients: int, seconds: float, rate: float) -> list[dict]:
    loop = asyncio.get_running_loop()
    start_at = loop.time() + 0.3
    return await asyncio.gather(*(one_client(server.ws_url, seconds, rate, i, start_at) for i in range(clients)))


# ---------------------------------------------------------------- report

def window_page(text: str) -> tuple:
    """``--window`` ``WxH[/PATH]`` -> a page configuration of :data:`PAGES`' shape."""
    size, _, path = text.partition("/")
    try:
        width, height = (int(v) for v in size.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WxH[/PATH], e.g. 1600x900, got {text!r}") from None
    return (f"{width}x{height} window, /{path}", (width, height), "/" + path, None)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--part", choices=["page", "frames", "capacity", "all"], default="all")
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--rate", type=float, default=60.0, help="input events per second per client")
    ap.add_argument("--clients", type=int, nargs="+", default=[1, 4, 16])
    ap.add_argument("--all-pages", action="store_true", help="also the 1920x1080 window at / (a larger view)")
    ap.add_argument("--window", action="append", type=window_page, metavar="WxH[/PATH]",
                    help="instead of the standard pages, a window of this size at PATH (default /), e.g. "
                         "1600x900 or 1920x1080/?mode=projector; may be given more than once")
    ap.add_argument("--json", help="also write the figures to this file")
    ap.add_argument("--server-root", type=Path, default=ROOT,
                    help="serve another checkout (e.g. `git worktree`/`git archive` of main) for an A/B run")
    ap.add_argument("--no-render-free", action="store_true",
                    help="skip the render-free floor (each page again with no GL work or encoding)")
    ap.add_argument("--deflate", action="store_true",
                    help="serve with per-message deflate on (the default server has it off: frames are JPEG/PNG)")
    args = ap.parse_args(argv)

    print(f"machine: {machine()}")
    print("caveat: timings depend on everything else running on this machine; compare with the echo floor.")
    figures: dict = {"machine": machine()}
    if args.deflate:
        print("server: uvicorn with ws_per_message_deflate=True")
    if args.server_root != ROOT:
        print(f"server and pages: {args.server_root}")
    with Server(deflate=args.deflate, root=args.server_root) as server:
        if args.part in ("page", "all"):
            print(f"\n(1) in the page, {args.rate:g} mouse moves/s for {args.seconds:g} s, then 5 released drags")
            pages = args.window or PAGES + (MORE_PAGES if args.all_pages else ())
            if args.no_render_free:
                figures["page"] = run_pages(server, pages, args.seconds, args.rate)
            else:
                with Server(deflate=args.deflate, root=args.server_root, render_free=True) as free:
                    figures["page"] = run_pages(server, pages, args.seconds, args.rate, free)
        if args.part in ("frames", "all"):
            print(f"\n(2) moving frames of a {WIDTH}x{HEIGHT} drag at {args.rate:g} Hz for {args.seconds:g} s")
            figures["frames"] = bench_frames(server, args.seconds, args.rate)
            print_frames(figures["frames"])
        if args.part in ("capacity", "all"):
            figures["capacity"] = {}
            print(f"\n(3) capacity: Python clients dragging at {args.rate:g} Hz, {WIDTH}x{HEIGHT}, {args.seconds:g} s")
            print(f"  {'clients':>7} {'fps/client min/mean/max':>24} {'total fps':>9} {'spread':>7}"
                  f" {'latency median (p90) ms, per client'}")
            for n in args.clients:
                results = asyncio.run(bench_capacity(server, n, args.seconds, args.rate))
                figures["capacity"][n] = results
                fps = [c["fps"] for c in results]
                mean = statistics.fmean(fps)
                spread = max(abs(f - mean) for f in fps) / mean * 100 if mean else float("nan")
                lat = " ".join(f"{c['latency_median_ms']:.0f}({c['latency_p90_ms']:.0f})" for c in results)
                lat += f"   [server: render incl. queue, median {statistics.median(c['render_median_ms'] for c in results):.1f} ms]"
                print(f"  {n:>7} {min(fps):>8.1f} {mean:>6.1f} {max(fps):>6.1f}   {sum(fps):>9.1f} {spread:>6.0f}%  {lat}")
            print("  targets: 4 clients >= 55 fps each; 16 clients each within 20% of the mean, >= 200 fps total")
    print(f"\nmachine after the run: {machine()}")
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
