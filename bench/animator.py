"""Benchmark of the keyframe animator: playback in the page, and an animation rendered to WebP.

    .venv/bin/python bench/animator.py                 # both parts, 3 runs each
    .venv/bin/python bench/animator.py --part page --runs 5
    .venv/bin/python bench/animator.py --part render

It starts its own server (``quatlab serve``, in a separate process: bench/view.py's Server).

(1) Playback in the page: headless Chromium (Debian's) opens ``/`` with the view at
640x480 CSS pixels (devicePixelRatio 1), makes 5 keyframes with the animator (cube 1
and cube 2 moving and turning), and plays them by Catmull-Rom at 2,000 ms between
keyframes: 2 segments, 4 s, 241 frames at 60 a second. Measured in the page with its
own clock: the frames drawn on the canvas per second of playback
(``window.__viewStats.frames``), beside two floors measured in the same page in the same
run: requestAnimationFrame callbacks per second during the playback (what the browser can
show at most), and the frames drawn per second during a 4 s left-button drag at 60 mouse
moves a second (what the view's frame pipeline delivers for a drag on this machine now).
Target: >= 55 frames drawn per second.

(2) Render: POST /api/v1/keyframes/render of 4 keyframes, 2,000 ms apart, 320x240 at
30 fps (61 frames), as an animated WebP; wall time of the request, beside, in the same
run, the time Pillow alone takes to encode those 61 frames (the floor of the encoding
step). Target: < 5 s.

The figures are printed with the machine and its load average; run more than once.
"""

from __future__ import annotations

import argparse
import io
import json
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench._common import machine  # noqa: E402
from bench.view import CHROMIUM_ARGS, HEIGHT, WIDTH, Server  # noqa: E402


def _rbt(t, r=(1.0, 0.0, 0.0, 0.0)):
    return {"t": list(map(float, t)), "r": list(map(float, r))}


def keyframes(n: int) -> list:
    """n keyframes of [sky, cube1, cube2]: cube 1 slides and cube 2 turns 60 degrees a keyframe."""
    import math

    out = []
    for i in range(n):
        h = math.radians(30 * i)
        out.append([_rbt((0, 0.25, 4)), _rbt((-1.5 + 0.4 * i, 0.2 * (i % 2), 0), (math.cos(h / 2), math.sin(h / 2), 0, 0)),
                    _rbt((1, 0, 0), (math.cos(h), 0, math.sin(h), 0))])
    return out


PLAY = """async ([frames]) => {
    const a = window.__animator, stats = window.__viewStats;
    a.load({frames, ms: 2000, method: 'catmull_rom'});
    let raf = 0, counting = true;
    const count = () => { raf++; if (counting) requestAnimationFrame(count); };
    await new Promise((ok) => setTimeout(ok, 300));
    const f0 = stats.frames, s0 = a.stats.frames;
    a.handleKey(new KeyboardEvent('keydown', {key: 'y'}));
    const t0 = performance.now();
    requestAnimationFrame(count);
    while (a.playing) await new Promise((ok) => setTimeout(ok, 20));
    const seconds = (performance.now() - t0) / 1000;
    counting = false;
    return {seconds, drawn: stats.frames - f0, sent: a.stats.frames - s0, raf,
            fetch_ms: a.stats.fetchMs.slice(-3)};
}"""


def drag_fps(page, cx: float, cy: float, seconds: float = 4.0, rate: float = 60.0) -> float:
    """Frames drawn per second during a left drag on a slow circle, one mouse move per 1/rate s."""
    import math

    page.mouse.move(cx + 100, cy)
    page.mouse.down()
    before = page.evaluate("window.__viewStats.frames")
    start = time.perf_counter()
    for i in range(1, int(seconds * rate) + 1):
        delay = start + i / rate - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        page.mouse.move(cx + 100 * math.cos(i / rate), cy + 80 * math.sin(i / rate))
    elapsed = time.perf_counter() - start
    page.mouse.up()
    return (page.evaluate("window.__viewStats.frames") - before) / elapsed


def bench_page(server: Server, runs: int) -> list[dict]:
    from playwright.sync_api import sync_playwright

    from tests.conftest import chromium_path

    results = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium_path(), args=CHROMIUM_ARGS)
        page = browser.new_page(viewport={"width": WIDTH + 480, "height": HEIGHT + 200}, device_scale_factor=1)
        page.goto(server.url + "/")
        page.evaluate(f"""() => {{
            const v = document.querySelector('#view');
            v.style.flex = 'none'; v.style.width = '{WIDTH}px'; v.style.height = '{HEIGHT}px';
        }}""")
        page.wait_for_function(f"() => window.__view.size.width === {WIDTH} && window.__view.size.height === {HEIGHT}")
        box = page.evaluate("() => { const r = document.querySelector('[data-testid=view]').getBoundingClientRect();"
                            " return [r.left + r.width / 2, r.top + r.height / 2]; }")
        for _ in range(runs):
            r = page.evaluate(PLAY, [keyframes(5)])
            r["fps"] = r["drawn"] / r["seconds"]
            r["raf_fps"] = r["raf"] / r["seconds"]
            r["drag_fps"] = drag_fps(page, *box)
            results.append(r)
        browser.close()
    return results


def bench_render(server: Server, runs: int) -> list[dict]:
    import httpx
    from PIL import Image, ImageSequence

    body = {"keyframes": keyframes(4), "method": "catmull_rom", "ms_between": 2000, "fps": 30,
            "width": 320, "height": 240, "format": "webp"}
    out = []
    with httpx.Client(timeout=60) as client:
        for _ in range(runs):
            start = time.perf_counter()
            r = client.post(server.url + "/api/v1/keyframes/render", json=body)
            wall = time.perf_counter() - start
            r.raise_for_status()
            frames = [f.convert("RGB") for f in ImageSequence.Iterator(Image.open(io.BytesIO(r.content)))]
            start = time.perf_counter()
            frames[0].save(io.BytesIO(), "WEBP", save_all=True, append_images=frames[1:], duration=33, loop=0,
                           quality=80, method=0)
            encode = time.perf_counter() - start
            out.append({"seconds": wall, "frames": len(frames), "bytes": len(r.content), "encode_only_s": encode})
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--part", choices=["page", "render", "both"], default="both")
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args(argv)
    print(machine())
    with Server() as server:
        if args.part in ("page", "both"):
            rs = bench_page(server, args.runs)
            for r in rs:
                print(f"playback 640x480: {r['fps']:.1f} frames drawn/s ({r['drawn']} in {r['seconds']:.2f} s, "
                      f"{r['sent']} sent); floors: requestAnimationFrame {r['raf_fps']:.1f}/s, a drag "
                      f"{r['drag_fps']:.1f} frames drawn/s; "
                      f"sample fetch ms {[round(x, 1) for x in r['fetch_ms']]}")
            fps = [r["fps"] for r in rs]
            print(f"playback fps: median {statistics.median(fps):.1f}, min {min(fps):.1f}, max {max(fps):.1f} "
                  f"(target >= 55)  [{machine()}]")
        if args.part in ("render", "both"):
            rs = bench_render(server, args.runs)
            for r in rs:
                print(f"render 4 keyframes, 320x240, 30 fps: {r['seconds']:.2f} s for {r['frames']} frames, "
                      f"{r['bytes']} bytes WebP; floor: Pillow's WebP encode alone {r['encode_only_s']:.2f} s")
            s = [r["seconds"] for r in rs]
            print(f"render seconds: median {statistics.median(s):.2f}, min {min(s):.2f}, max {max(s):.2f} "
                  f"(target < 5)  [{machine()}]")
    print(json.dumps({"machine": machine()}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
