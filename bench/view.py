"""Benchmark of the live view: latency in the page, and capacity with many clients.

    .venv/bin/python bench/view.py                 # both parts
    .venv/bin/python bench/view.py --part page     # (1) only
    .venv/bin/python bench/view.py --part capacity --clients 1 4 16 --seconds 5

It starts its own server (``quatlab serve``'s uvicorn settings, in a separate
process, so the clients do not compete with it for the GIL) on a free port.

(1) In the page: headless Chromium (Debian's, as the tests use) opens ``/``
with the view at 640x480 CSS pixels (devicePixelRatio 1) and drags with the
left button, one mouse move every 1/60 s for 5 s, then releases; then five
short drags, each released. The page measures with its own clock
(``window.__viewStats``, see static/js/view/view.js): the time from each
pointer event's ``timeStamp`` to the moment the frame that includes it is
drawn on the canvas; frames drawn per input event; and the time from each
release to its still (PNG) being drawn.
Targets: median event-to-frame < 8 ms, >= 0.9 frames per input event, the
still within 50 ms of the release.

(2) Capacity: N Python WebSocket clients speaking docs/view-protocol.md, each
dragging at 60 Hz at 640x480 for S seconds, in one asyncio process. Per
client: frames per second received, and the latency from sending a drag to
receiving the frame that includes it. Targets: 4 clients >= 55 fps each;
16 clients fair (each within 20% of the mean) with >= 200 fps in total.

Timings depend on the machine and on what else runs on it; the figures are
printed with the machine's description.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import statistics
import subprocess
import sys
import time
from pathlib import Path

try:
    from websockets.asyncio.client import connect
except ImportError:  # websockets < 13
    from websockets import connect

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench._common import free_port, machine, percentile, wait_listening  # noqa: E402

WIDTH, HEIGHT = 640, 480
CHROMIUM_ARGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]


# ---------------------------------------------------------------- the server

class Server:
    """``quatlab serve`` on a free loopback port, in its own process."""

    def __init__(self, deflate: bool = True):
        self.deflate = deflate
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.ws_url = f"ws://127.0.0.1:{self.port}"

    def __enter__(self):
        code = ("import sys; from server.cli import main; "
                f"sys.exit(main(['serve', '--host', '127.0.0.1', '--port', '{self.port}']))")
        if not self.deflate:  # the same app, with uvicorn told not to compress WebSocket messages
            code = ("import uvicorn; uvicorn.run('server.app:create_app', factory=True, host='127.0.0.1', "
                    f"port={self.port}, log_level='warning', ws_per_message_deflate=False)")
        self.proc = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT,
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
        self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


# ---------------------------------------------------------------- (1) the page

def bench_page(server: Server, seconds: float, rate: float) -> dict:
    from playwright.sync_api import sync_playwright

    from tests.conftest import chromium_path

    path = chromium_path()
    if path is None:
        raise SystemExit("Chromium is not installed (apt-get install chromium)")
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=path, args=CHROMIUM_ARGS)
        page = browser.new_page(viewport={"width": WIDTH + 480, "height": HEIGHT + 200}, device_scale_factor=1)
        problems = []
        page.on("console", lambda m: problems.append(m.text) if m.type in ("error", "warning") else None)
        page.goto(server.url + "/")
        # The view at exactly 640x480 CSS pixels (CSSOM styles are allowed by the page's CSP).
        page.evaluate(f"""() => {{
            const v = document.querySelector('#view');
            v.style.flex = 'none'; v.style.width = '{WIDTH}px'; v.style.height = '{HEIGHT}px';
        }}""")
        page.wait_for_function(f"() => window.__view.size.width === {WIDTH} && window.__view.size.height === {HEIGHT}")
        raw = page.evaluate("'onpointerrawupdate' in window")
        box = page.evaluate("() => { const r = document.querySelector('[data-testid=view]').getBoundingClientRect();"
                            " return [r.left, r.top]; }")
        cx, cy = box[0] + WIDTH / 2, box[1] + HEIGHT / 2

        def at(t):  # a slow circle around the centre: the arcball turns the cube
            return cx + 120 * math.cos(t * 2.0), cy + 90 * math.sin(t * 2.0)

        # The long drag.
        page.mouse.move(*at(0))
        page.mouse.down()
        page.evaluate("window.__viewStats.clear()")
        start = time.perf_counter()
        n = int(seconds * rate)
        for i in range(1, n + 1):
            target = start + i / rate
            delay = target - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            page.mouse.move(*at(i / rate))
        page.mouse.up()
        page.wait_for_timeout(300)
        long = page.evaluate("() => ({events: __viewStats.events, frames: __viewStats.frames,"
                             " latencies: __viewStats.latencies, stillDelays: __viewStats.stillDelays,"
                             " drawMs: __viewStats.drawMs})")
        # Short drags, each released: the still's delay.
        stills = list(long["stillDelays"])
        for k in range(5):
            page.mouse.move(cx, cy)
            page.mouse.down()
            for i in range(1, 11):
                page.mouse.move(cx + 4 * i, cy - 2 * i * (1 if k % 2 else -1))
                time.sleep(1 / rate)
            page.evaluate("window.__viewStats.stillDelays.length = 0")
            page.mouse.up()
            page.wait_for_function("() => window.__viewStats.stillDelays.length > 0", timeout=5000)
            stills += page.evaluate("window.__viewStats.stillDelays")
        browser.close()
    lat = long["latencies"]
    return {
        "source": "pointerrawupdate" if raw else "pointermove",
        "mouse_moves": n, "events": long["events"], "frames": long["frames"],
        "frames_per_event": long["frames"] / max(1, long["events"]),
        "latency_ms": {"median": percentile(lat, 50), "p90": percentile(lat, 90), "p99": percentile(lat, 99), "max": max(lat, default=float("nan"))},
        "still_ms": stills,
        "draw_ms_median": percentile(long["drawMs"], 50),
        "console_problems": problems,
    }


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

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--part", choices=["page", "capacity", "both"], default="both")
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--rate", type=float, default=60.0, help="input events per second per client")
    ap.add_argument("--clients", type=int, nargs="+", default=[1, 4, 16])
    ap.add_argument("--json", help="also write the figures to this file")
    ap.add_argument("--no-deflate", action="store_true",
                    help="serve without permessage-deflate (browsers ask for it; frames are JPEG/PNG already)")
    args = ap.parse_args(argv)

    print(f"machine: {machine()}")
    print("caveat: timings depend on everything else running on this machine; rerun on a quiet one.")
    figures: dict = {"machine": machine()}
    if args.no_deflate:
        print("server: uvicorn with ws_per_message_deflate=False")
    with Server(deflate=not args.no_deflate) as server:
        if args.part in ("page", "both"):
            r = bench_page(server, args.seconds, args.rate)
            figures["page"] = r
            lat = r["latency_ms"]
            print(f"\n(1) in the page, {WIDTH}x{HEIGHT}, {args.rate:g} mouse moves/s for {args.seconds:g} s,"
                  f" input from {r['source']}")
            print(f"  event-to-frame: median {lat['median']:.1f} ms, p90 {lat['p90']:.1f} ms, p99 {lat['p99']:.1f} ms,"
                  f" max {lat['max']:.1f} ms   (target: median < 8 ms)")
            print(f"    of which decoding and drawing the frame in the page: median {r['draw_ms_median']:.1f} ms")
            print(f"  frames per input event: {r['frames_per_event']:.2f} ({r['frames']} frames, {r['events']} events"
                  f" from {r['mouse_moves']} mouse moves)   (target: >= 0.9)")
            st = r["still_ms"]
            print("  still after release: " + ", ".join(f"{s:.0f}" for s in st) + " ms"
                  f" (median {percentile(st, 50):.0f}, max {max(st, default=float('nan')):.0f})   (target: <= 50 ms)")
            if r["console_problems"]:
                print("  console problems:", r["console_problems"])
        if args.part in ("capacity", "both"):
            figures["capacity"] = {}
            print(f"\n(2) capacity: Python clients dragging at {args.rate:g} Hz, {WIDTH}x{HEIGHT}, {args.seconds:g} s")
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
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
