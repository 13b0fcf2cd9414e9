"""Renderer benchmark: per-frame time split into draw, read-back and encode.

    .venv/bin/python bench/render.py [--frames N] [--quick]

For 640x480 and 1280x720, with and without 4x MSAA, it times many frames of
the course's scene (the cubes turning a little each frame, so nothing is
cached) and prints the median and 90th percentile of

* draw: clear, draw calls, MSAA resolve, and ``glFinish`` (llvmpipe
  rasterizes asynchronously; without the finish its work would be billed to
  the read-back). The renderer calls it through ctypes, without the GIL;
* read-back: ``glReadPixels`` into a reused buffer;
* PNG and JPEG encode (Pillow, the server's settings);
* frame: draw + read-back + JPEG, what a moving live view pays per frame;
* service: the same JPEG frame through ``RenderService`` (queue, GL thread,
  encoder pool, asyncio future), one at a time, i.e. the latency a client sees;
* throughput: frames per second through ``RenderService`` with 4 requests in
  flight (drawing frame N+1 overlaps encoding frame N).

    .venv/bin/python bench/render.py --jpeg

prints instead how the live view's moving-frame settings were chosen: for a
view of 640x480, 896x734 (a 1280x800 window) and 1312x986 (a full-HD
projector window), each render scale of the frame budget with and without
MSAA, and JPEG quality 50..85 at chroma 4:2:0, 4:2:2 and 4:4:4: the draw and
encode times, the bytes, and the PSNR of the frame (scaled back up, bilinear,
as the browser does) against the still of the same state (full size, MSAA, PNG).

    .venv/bin/python bench/render.py --still

splits a still (full size, 4x MSAA, PNG) at the two lecture sizes into the
multisampled clear (done ahead, while the render thread is idle), the raster,
the MSAA resolve, the read-back and the PNG (``encode.png_bytes``, and the same
rows copied and deflated as one stream, as before, for comparison), with a
pause before each as after a release.

The first lines name the machine (CPU model, cores, GL renderer). Timings on a
shared machine are noisy: compare figures from the same run only.
"""

from __future__ import annotations

import argparse
import asyncio
import io
import math
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench._common import machine, percentile  # noqa: E402
from quat_core import quat as Q  # noqa: E402
from quat_core import rbt  # noqa: E402
from quat_core import scene as S  # noqa: E402
from quatlab.render import drawlist, encode  # noqa: E402
from quatlab.render.gl import GLRenderer  # noqa: E402
from quatlab.render.service import RenderService  # noqa: E402
from quatlab.settings import Settings  # noqa: E402

SIZES = ((640, 480), (1280, 720))


def states(n: int):
    """n scene states, cube 1 turning 1 degree a frame (as while dragging)."""
    base = S.default_state()
    out = []
    for i in range(n):
        r = Q.make_y_rotation(float(i % 360))
        out.append(S.SceneState(**{**base.__dict__, "cube1": rbt.RigTForm(base.cube1.t, r)}))
    return out


def stats(samples) -> str:
    """'median / p90 (min)' in ms; the minimum shows the uncontended cost on a busy machine."""
    ms = [s * 1e3 for s in samples]
    return f"{percentile(ms, 50):.2f} / {percentile(ms, 90):.2f} ({min(ms):.2f})"


def bench_split(renderer: GLRenderer, width: int, height: int, msaa: bool, frames: int) -> dict:
    buffer = bytearray(width * height * encode.BYTES_PER_PIXEL)
    t = {k: [] for k in ("build", "draw", "read", "png", "jpeg", "frame")}
    for i, state in enumerate(states(frames + 5)):
        t0 = time.perf_counter()
        frame = drawlist.scene_frame(state, width, height)
        t1 = time.perf_counter()
        fbo = renderer.draw(frame, msaa)
        renderer.finish()
        t2 = time.perf_counter()
        renderer.read_into(fbo, buffer, width, height)
        t3 = time.perf_counter()
        jpeg = encode.encode(buffer, width, height, "jpeg", 85)
        t4 = time.perf_counter()
        png = encode.encode(buffer, width, height, "png")
        t5 = time.perf_counter()
        if i < 5:  # warm-up: framebuffers, shader, caches
            continue
        t["build"].append(t1 - t0)
        t["draw"].append(t2 - t1)
        t["read"].append(t3 - t2)
        t["jpeg"].append(t4 - t3)
        t["png"].append(t5 - t4)
        t["frame"].append(t4 - t0)
    t["sizes"] = (len(jpeg), len(png))
    return t


async def bench_service(width: int, height: int, msaa: bool, frames: int):
    svc = RenderService(Settings())
    if not svc.available:
        raise SystemExit(f"cannot render: {svc.reason}")
    seq = states(frames + 5)
    try:
        latency = []
        for i, state in enumerate(seq):
            t0 = time.perf_counter()
            await svc.render(state, width, height, fmt="jpeg", msaa=msaa, client="bench")
            if i >= 5:
                latency.append(time.perf_counter() - t0)
        # throughput: keep 4 frames in flight, as 4 clients would
        t0 = time.perf_counter()
        pending = set()
        for i, state in enumerate(seq):
            pending.add(asyncio.ensure_future(svc.render(state, width, height, fmt="jpeg", msaa=msaa,
                                                         client=i % 4)))
            if len(pending) >= 4:
                done, pending = await asyncio.wait(pending, return_when=asyncio.FIRST_COMPLETED)
        await asyncio.gather(*pending)
        fps = len(seq) / (time.perf_counter() - t0)
    finally:
        await svc.close()
    return latency, fps


async def bench_loop_lateness(width: int, height: int, msaa: bool, frames: int):
    """How late a 1 ms asyncio timer fires while the service renders ``frames`` frames:
    what every other request on the event loop waits for while the renderer works."""
    svc = RenderService(Settings())
    if not svc.available:
        raise SystemExit(f"cannot render: {svc.reason}")
    late, done = [], False

    async def ticker():
        loop = asyncio.get_running_loop()
        while not done:
            t0 = loop.time()
            await asyncio.sleep(0.001)
            late.append(loop.time() - t0 - 0.001)

    task = asyncio.ensure_future(ticker())
    try:
        for state in states(frames):
            await svc.render(state, width, height, fmt="jpeg", msaa=msaa, client="bench")
    finally:
        done = True
        await task
        await svc.close()
    return late


def psnr(a, b) -> float:
    import numpy as np

    d = np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)
    return 10 * math.log10(255 ** 2 / max(float((d * d).mean()), 1e-12))


def bench_jpeg(renderer: GLRenderer, frames: int) -> None:
    """The table behind the live view's JPEG_QUALITY, JPEG_SUBSAMPLING and budget LEVELS."""
    from PIL import Image

    from quatlab.view.budget import LEVELS

    state = S.drag(S.default_state(), 640, 480, "left", (320, 240), (380, 200)).state  # a turned cube
    print("| view | scale | msaa | chroma | quality | draw ms | encode ms | bytes | PSNR dB |")
    print("|---|---|---|---|---|---|---|---|---|")
    for width, height in ((640, 480), (896, 734), (1312, 986)):
        still_buf = bytearray(width * height * encode.BYTES_PER_PIXEL)
        renderer.render(drawlist.scene_frame(state, width, height), still_buf, True)
        still = encode.image_from_gl(still_buf, width, height).convert("RGB")
        for scale, msaa in LEVELS:
            w, h = round(width * scale), round(height * scale)
            frame, buf = drawlist.scene_frame(state, w, h), bytearray(w * h * encode.BYTES_PER_PIXEL)
            draw = []
            for _ in range(max(3, frames // 20)):
                t0 = time.perf_counter()
                renderer.render(frame, buf, msaa)
                draw.append(time.perf_counter() - t0)
            im = encode.image_from_gl(buf, w, h)
            for chroma, sub in (("4:2:0", 2), ("4:2:2", 1), ("4:4:4", 0)):
                for quality in (50, 60, 70, 85):
                    enc = []
                    for _ in range(5):
                        out = io.BytesIO()
                        t0 = time.perf_counter()
                        im.save(out, "JPEG", quality=quality, subsampling=sub)
                        enc.append(time.perf_counter() - t0)
                    data = out.getvalue()
                    moving = Image.open(io.BytesIO(data)).convert("RGB").resize((width, height), Image.BILINEAR)
                    print(f"| {width}x{height} | {scale:g} | {'4x' if msaa else 'off'} | {chroma} | {quality} |"
                          f" {percentile(draw, 50) * 1e3:.2f} | {percentile(enc, 50) * 1e3:.2f} | {len(data)} |"
                          f" {psnr(moving, still):.2f} |", flush=True)


def bench_still(renderer: GLRenderer, frames: int) -> None:
    """Where a still's server time goes (the live view's release-to-still delay)."""
    import zlib

    import numpy as np

    if renderer._gil_free.blit_framebuffer is None:  # the resolve is moderngl's, inside draw()
        raise SystemExit("--still needs glBlitFramebuffer through EGL (libEGL not found by ctypes)")
    state = S.drag(S.default_state(), 640, 480, "left", (320, 240), (380, 200)).state
    resolve = renderer._gil_free.resolve
    parts = {}

    def timed_resolve(*args, **kwargs):  # finish the raster first, so each part is its own
        t0 = time.perf_counter()
        renderer.finish()
        t1 = time.perf_counter()
        resolve(*args, **kwargs)
        renderer.finish()
        parts["raster"].append(t1 - t0)
        parts["resolve"].append(time.perf_counter() - t1)

    renderer._gil_free.resolve = timed_resolve
    print("| view | clear (ahead) | draw calls + raster | resolve | read-back | PNG (two halves) | PNG before (one stream) | bytes |")
    print("|---|---|---|---|---|---|---|---|")
    for width, height in ((896, 734), (1312, 986)):
        frame, buf = drawlist.scene_frame(state, width, height), bytearray(width * height * encode.BYTES_PER_PIXEL)
        parts.update(clear=[], calls=[], raster=[], resolve=[], read=[], png=[], one=[])
        for _ in range(max(5, frames // 10)):
            renderer._dirty = (renderer._key(width, height, True), frame.clear_colour)
            time.sleep(0.05)
            t0 = time.perf_counter()
            renderer.preclear()
            t1 = time.perf_counter()
            fbo = renderer.draw(frame, True)
            t2 = time.perf_counter()
            renderer.read_into(fbo, buf, width, height)
            t3 = time.perf_counter()
            rgb = np.frombuffer(buf, np.uint8).reshape(height, width, 4)[::-1, :, :3]
            data = encode.png_bytes(rgb)
            t4 = time.perf_counter()
            rows = np.empty((height, 1 + 3 * width), np.uint8)
            rows[:, 0] = 0
            rows[:, 1:].reshape(height, width, 3)[...] = rgb
            zlib.compress(rows, encode.PNG_COMPRESS_LEVEL)
            t5 = time.perf_counter()
            parts["clear"].append(t1 - t0)
            parts["calls"].append(t2 - t1 - parts["resolve"][-1])
            parts["read"].append(t3 - t2)
            parts["png"].append(t4 - t3)
            parts["one"].append(t5 - t4)
        cells = [stats(parts[k]) for k in ("clear", "calls", "resolve", "read", "png", "one")]
        print(f"| {width}x{height} | {' | '.join(cells)} | {len(data)} |", flush=True)
    renderer._gil_free.resolve = resolve
    print("\ntimes in ms as 'median / p90 (min)'; the live view pays all but the clear, then the page's decode.")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=200, help="frames per configuration (default 200)")
    ap.add_argument("--quick", action="store_true", help="30 frames, for a smoke run")
    ap.add_argument("--jpeg", action="store_true", help="the moving frames' size/MSAA/JPEG table instead")
    ap.add_argument("--still", action="store_true", help="a still's parts at the lecture sizes instead")
    args = ap.parse_args()
    frames = 30 if args.quick else args.frames

    renderer = GLRenderer()
    print("machine:", machine(f"GL: {renderer.renderer_name} ({renderer.ctx.info.get('GL_VERSION', '?')})",
                              f"LP_NUM_THREADS={os.environ.get('LP_NUM_THREADS', 'default')}"))
    if args.jpeg or args.still:
        (bench_jpeg if args.jpeg else bench_still)(renderer, frames)
        renderer.release()
        return 0
    print(f"{frames} frames per row; times in ms as 'median / p90 (min)'. Noisy on a shared machine.")
    print()
    head = ("size", "msaa", "build", "draw", "read-back", "PNG", "JPEG q85", "frame (JPEG)", "service", "fps")
    print(f"| {' | '.join(head)} |")
    print("|" + "---|" * len(head))
    for width, height in SIZES:
        for msaa in (False, True):
            t = bench_split(renderer, width, height, msaa, frames)
            latency, fps = asyncio.run(bench_service(width, height, msaa, frames))
            cells = (f"{width}x{height}", f"{renderer.max_samples}x" if msaa else "off",
                     stats(t["build"]), stats(t["draw"]), stats(t["read"]), stats(t["png"]),
                     stats(t["jpeg"]), stats(t["frame"]), stats(latency), f"{fps:.0f}")
            print(f"| {' | '.join(cells)} |", flush=True)
    print()
    print("frame = build + draw + read-back + JPEG on one thread; service = one JPEG request through")
    print("RenderService (queue, GL thread, encoder pool); fps = RenderService with 4 frames in flight.")
    print()
    print("event loop while rendering 640x480 JPEG frames: lateness of a 1 ms asyncio timer, ms")
    for msaa in (False, True):
        late = asyncio.run(bench_loop_lateness(640, 480, msaa, frames))
        print(f"  msaa {'on ' if msaa else 'off'}: {stats(late)}  ({len(late)} ticks)")
    renderer.release()
    return 0


if __name__ == "__main__":
    sys.exit(main())
