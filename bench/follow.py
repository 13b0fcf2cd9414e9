"""Benchmark of presenting and following (docs/presenting.md): one presenter, many followers.

    .venv/bin/python bench/follow.py                       # all parts, 2 runs each
    .venv/bin/python bench/follow.py --part overhead --runs 3
    .venv/bin/python bench/follow.py --part redis
    .venv/bin/python bench/follow.py --part capacity --capacity 30 60 100 150 200

It starts its own servers (``quatlab serve`` in their own processes) on free
ports, and for ``redis`` a real ``redis-server``; the presenter is a Python
client in this process that drags at 60 Hz at 640x480 with the page's flow
control (docs/view-protocol.md: at most 8 messages unanswered, drags merged
beyond); the followers live in another process, each a minimal WebSocket
reader (it parses frame headers and counts, nothing else, so that many of
them cost the machine little) that records when each image arrives and how
many bytes it has read.

(1) overhead, one process, rooms in memory: the presenter alone for S seconds
before and after (its *solo* frame rate: the mean of both), and between them the presenter with 30 followers and one more
that reads slowly (a link of ``--slow-kbps``, 40 KB/s by default, with the
smallest receive buffer: a fraction of what the room sends while it moves). Targets
(issue 13): the presenter keeps >= 90% of its solo frame rate; the median
follower receives >= 80% of the presenter's frames; the slow one pulls no
other follower below 50%.

(2) redis: the same with two server processes that share rooms through
Redis (``--broadcast redis://...``), the presenter on the first, the
followers alternating between both. (``quatlab serve --workers 2 --broadcast``
runs the same two processes on one port, where the kernel picks the process of
each connection; two ports make the spread exact. tests/test_rooms.py runs
``--workers 2`` itself.)

(3) capacity: N followers of one process (no slow one), the presenter at
60 Hz: each follower's frames per second, and bytes per second per follower.
The figure: the largest N at which every follower gets >= 25 fps.

(4) codecs (issue 24), in this process, no server: an object drag and a camera
orbit at a 640x480 view and a 1280x800 window's (896x734), each frame against
the still of the same state (4x MSAA, lossless): bytes, PSNR and encode ms of
today's moving JPEG (q60, at full size and at the budget's 0.85 scale), of the
server's H.264 (``server/view/video.py``'s encoder itself) and of VP8, VP9 and
AV1 from the same PyAV; then how much a pure-Python loop keeps of its speed
beside a thread that encodes (the GIL).

(5) hall: ``--hall`` followers (200) of one process share one ``--link-mb-s``
(20 MB/s) link, a token bucket in the follower process; the presenter drags
at 60 Hz in a 1280x800 window's view: the median follower's fps and bytes/s,
JPEG followers, then video ones (``&codecs=h264,jpeg,png``), drag and orbit; packed
frames (``&frames=packed``, as the page asks), and the CPU of the server and of the
bench's own followers.

(6a) presenter: the presenter's frame rate and latency (a drag's send to its frame's
image, median) alone, with 2 JPEG followers, with 2 video followers, at both view sizes.

(6) join: while the presenter drags, followers join one after another: the
time to each one's first picture and (video) to its first keyframe.

(7) lan (root): Chromium followers, a laptop and a phone, on plain http on a
LAN address inside a hall's network namespace (``tests/hall.py``): the video
frames each page shows per second (MSE: not a secure context).

    .venv/bin/python bench/follow.py --part video --runs 2   # (4) to (7)

The machine is shared: every figure is printed with its load average, each
part runs ``--runs`` times, and the spread (min..max over runs) is printed.
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import json
import math
import multiprocessing as mp
import os
import socket
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench._common import RedisServer, ServeProcess, http_once, machine, percentile, ws_frame  # noqa: E402

try:
    from websockets.asyncio.client import connect
except ImportError:  # websockets < 13
    from websockets import connect

WIDTH, HEIGHT = 640, 480
MAX_OUTSTANDING = 8  # the page's window (docs/view-protocol.md)
#: Seconds after the presenter's last frame that a follower's frame still counts.
GRACE_S = 0.25


# ---------------------------------------------------------------- servers

class Server(ServeProcess):
    """``quatlab serve`` on a free port, in its own process (``flags``: more flags), with one
    render made so the GL context exists before anything is timed. Its log goes to a file
    (its warnings printed at the end, if any): a pipe nobody reads fills at 64 kB
    and then blocks the server's event loop on its next log line."""

    def __init__(self, *flags: str):
        self.log_file = tempfile.NamedTemporaryFile(prefix="quatlab-bench-", suffix=".log", delete=False)
        super().__init__(*flags, log=Path(self.log_file.name))

    def __enter__(self):
        super().__enter__()
        from quat_core import scene

        body = {"state": scene.state_to_dict(scene.default_state()), "width": WIDTH, "height": HEIGHT, "format": "jpeg"}
        status, text = http_once(self.port, "POST", "/api/v1/render", body, timeout=60)
        if status != 200:
            raise SystemExit(f"the server cannot render ({status}): {text[:300]}")
        return self

    def __exit__(self, *exc):
        super().__exit__(*exc)
        lines = Path(self.log_file.name).read_text("utf-8", "replace").splitlines()
        warnings = [line for line in lines if not line.startswith("INFO:")]
        if warnings:
            print(f"  the server logged {len(warnings)} warnings ({self.log_file.name}); the last:\n    "
                  + "\n    ".join(warnings[-10:]), flush=True)
        else:
            os.unlink(self.log_file.name)


# ---------------------------------------------------------------- the presenter

def _comm(proc_dir: Path) -> str:
    try:
        return (proc_dir / "comm").read_text().strip()
    except OSError:  # gone meanwhile
        return ""


def cpu_s(pids) -> float:
    """CPU seconds (user + system, all threads) the processes ``pids`` have used so far."""
    tick = os.sysconf("SC_CLK_TCK")
    total = 0
    for pid in pids:
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:  # gone meanwhile (a browser's helper process)
            continue
        total += int(fields[11]) + int(fields[12])  # utime, stime (fields 14 and 15 of stat)
    return total / tick


async def present(url: str, room_ready, seconds: float, rate: float = 60.0, hold: float = 0.0,
                  pids=(), size=(WIDTH, HEIGHT), orbit: bool = False, during=None) -> dict:
    """Present, call ``room_ready(room, key)``, wait ``hold`` s, then drag at ``rate`` Hz for
    ``seconds``: the arrival times of this client's images, and the CPU the server
    processes ``pids`` used during the drag. ``size``: the view's CSS pixels; ``orbit``: the
    drag moves the sky camera (every pixel changes) instead of cube 1; ``during(room)``: a
    coroutine run beside the drag (followers joining mid-drag)."""
    arrivals: list[float] = []
    sent: dict[int, float] = {}  # drag id -> when it was sent
    latencies: list[float] = []  # ms from a drag's send to its frame's image
    acked = 0
    WIDTH, HEIGHT = size  # noqa: N806 - the drag's geometry follows the view
    async with connect(url + "/api/v1/view", compression=None, max_size=None, proxy=None) as ws:
        json.loads(await ws.recv())  # hello
        ident = 1
        await ws.send(json.dumps({"type": "viewport", "width": WIDTH, "height": HEIGHT, "dpr": 1, "id": ident}))
        for _ in range(2 if orbit else 0):  # the object: cube 1 -> cube 2 -> the sky
            ident += 1
            await ws.send(json.dumps({"type": "key", "key": "o", "id": ident}))
        presenting = asyncio.get_running_loop().create_future()
        ready = asyncio.Event()

        async def reader():
            nonlocal acked
            framed = None  # the input of the state message whose image comes next
            async for message in ws:
                if isinstance(message, bytes):
                    arrivals.append(time.monotonic())
                    if framed in sent:
                        latencies.append((arrivals[-1] - sent.pop(framed)) * 1e3)
                    continue
                reply = json.loads(message)
                framed = reply.get("input") if reply.get("image") else None
                if reply.get("input") is not None:
                    acked = max(acked, reply["input"])
                    ready.set()
                if reply["type"] == "presenting" and not presenting.done():
                    presenting.set_result((reply["room"], reply["key"]))

        task = asyncio.create_task(reader())
        ident += 1
        await ws.send(json.dumps({"type": "present", "id": ident}))
        got = await asyncio.wait_for(presenting, 30)
        await room_ready(*got)
        await asyncio.sleep(hold)
        x, y = WIDTH / 2, HEIGHT / 2
        ident += 1
        await ws.send(json.dumps({"type": "down", "button": "left", "at": [x, y], "id": ident}))
        begin, cpu_begin = time.monotonic(), cpu_s(pids)
        arrivals.clear()
        side = asyncio.create_task(during(got[0])) if during else None
        held, n = None, int(seconds * rate)
        for i in range(1, n + 1):
            delay = begin + i / rate - time.monotonic()
            if delay > 0:
                await asyncio.sleep(delay)
            held = (WIDTH / 2 + 150 * math.cos(i / rate * 2.0), HEIGHT / 2 + 110 * math.sin(i / rate * 2.0))
            if ident - acked < MAX_OUTSTANDING:  # else merged: the next drag goes to the newest point
                ident += 1
                await ws.send(json.dumps({"type": "drag", "button": "left", "from": [x, y], "to": list(held),
                                          "id": ident}))
                sent[ident] = time.monotonic()
                x, y = held
        await asyncio.sleep(GRACE_S)
        end, cpu = time.monotonic() - GRACE_S, cpu_s(pids) - cpu_begin
        task.cancel()
        side_result = await side if side else None
    shown = [t for t in arrivals if begin <= t <= end + GRACE_S]  # the same window as the followers'
    return {"begin": begin, "end": end, "frames": len(shown), "fps": len(shown) / (end - begin), "room": got,
            "latency_ms": statistics.median(latencies) if latencies else float("nan"),
            "server_cpu_per_s": cpu / (end - begin + GRACE_S), "during": side_result}


# ---------------------------------------------------------------- followers

class _Reader(asyncio.Protocol):
    """A minimal WebSocket follower: the handshake, then frame headers; counts images and bytes.

    ``kbps`` > 0 makes it a slow link: it reads at most that many KB a second
    (pausing the transport), so TCP pushes back on the server.
    """

    def __init__(self, path: str, host: str, kbps: float = 0.0, link: "SharedLink | None" = None):
        self.request = (f"GET {path} HTTP/1.1\r\nHost: {host}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                        f"Sec-WebSocket-Key: {base64.b64encode(os.urandom(16)).decode()}\r\n"
                        "Sec-WebSocket-Version: 13\r\n\r\n").encode()
        self.kbps = kbps
        self.link = link  # a link shared with other followers (the hall's Wi-Fi)
        self.buf = bytearray()
        self.upgraded = False
        self.arrivals: list[float] = []  # when each binary message (an image) was complete
        self.totals: list[int] = []  # and the bytes read by then
        self.bytes = 0
        self.texts = 0
        self.closed = asyncio.get_running_loop().create_future()
        self.opened = asyncio.get_running_loop().create_future()
        self.pictured = asyncio.get_running_loop().create_future()  # the first image (the room's still) came

    def connection_made(self, transport):
        self.transport = transport
        transport.write(self.request)

    def data_received(self, data: bytes):
        self.bytes += len(data)
        self.buf += data
        if not self.upgraded:
            end = self.buf.find(b"\r\n\r\n")
            if end < 0:
                return
            if not self.buf.startswith(b"HTTP/1.1 101"):
                self.opened.set_exception(RuntimeError(bytes(self.buf[:200]).decode(errors="replace")))
                self.transport.close()
                return
            del self.buf[:end + 4]
            self.upgraded = True
            self.opened.set_result(True)
        self._frames()
        if self.kbps > 0:  # a slow link: as long a pause as these bytes take at kbps
            self.transport.pause_reading()
            asyncio.get_running_loop().call_later(len(data) / (self.kbps * 1000), self._resume)
        elif self.link is not None:
            wait = self.link.take(len(data))
            if wait > 0:  # the shared link is busy: this reader waits its turn, TCP pushes back
                self.transport.pause_reading()
                asyncio.get_running_loop().call_later(wait, self._resume)

    def _resume(self):
        if not self.transport.is_closing():
            self.transport.resume_reading()

    def _frames(self):
        buf = self.buf
        while len(buf) >= 2:
            opcode, n, head = buf[0] & 0x0F, buf[1] & 0x7F, 2
            if n == 126:
                if len(buf) < 4:
                    return
                n, head = int.from_bytes(buf[2:4], "big"), 4
            elif n == 127:
                if len(buf) < 10:
                    return
                n, head = int.from_bytes(buf[2:10], "big"), 10
            if len(buf) < head + n:
                return
            if opcode == 0x2:
                self.arrivals.append(time.monotonic())
                self.totals.append(self.bytes)
                if not self.pictured.done():
                    self.pictured.set_result(True)
            elif opcode == 0x1:
                self.texts += 1
            elif opcode == 0x9:  # ping: pong, as any client must
                self.transport.write(ws_frame(0xA, bytes(buf[head:head + n])))
            elif opcode == 0x8:
                self.transport.close()
            del buf[:head + n]

    def connection_lost(self, exc):
        if not self.closed.done():
            self.closed.set_result(exc)


class SharedLink:
    """One token bucket for every follower of a process: a hall's Wi-Fi of ``rate`` bytes/s
    (with 50 ms of burst). ``take(n)``: the seconds the reader of ``n`` bytes must wait."""

    def __init__(self, rate: float):
        self.rate, self.burst = rate, rate * 0.05
        self.level, self.at = self.burst, time.monotonic()

    def take(self, n: int) -> float:
        now = time.monotonic()
        self.level = min(self.burst, self.level + (now - self.at) * self.rate) - n
        self.at = now
        return -self.level / self.rate if self.level < 0 else 0.0


async def _followers(specs, conn, link_rate: float = 0.0, query: str = "") -> None:
    """Open the followers of ``specs`` [(port, room, kbps)], say "ready", wait for "stop", report.
    ``link_rate``: bytes/s of one link all of them share (0: none); ``query``: added to each URL."""
    loop = asyncio.get_running_loop()
    opening = asyncio.Semaphore(16)  # a class arriving, not a SYN flood
    link = SharedLink(link_rate) if link_rate else None

    async def open_one(port, room, kbps):
        async with opening:
            sock = socket.socket()
            if kbps or link:
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096 if kbps else 32768)
            sock.setblocking(False)
            await loop.sock_connect(sock, ("127.0.0.1", port))
            _, reader = await loop.create_connection(
                lambda: _Reader(f"/api/v1/view?follow={room}{query}", f"127.0.0.1:{port}", kbps, link), sock=sock)
            await asyncio.wait_for(reader.opened, 120)
            return reader

    async def pictured(reader):
        await asyncio.wait_for(reader.pictured, 120)

    try:
        readers = await asyncio.gather(*(open_one(*spec) for spec in specs))
        # Ready once every follower shows the room's still: a class joins before the drag it
        # watches (a hall's 200 first stills take over a second of a 20 MB/s link; bench
        # ``join`` times joining).
        await asyncio.gather(*(pictured(r) for r, (_, _, kbps) in zip(readers, specs) if not kbps))
    except Exception as e:
        conn.send(f"failed: {type(e).__name__} {e}")
        return
    conn.send("ready")
    t0, c0 = time.monotonic(), os.times()
    await loop.run_in_executor(None, conn.recv)  # "stop"
    c1 = os.times()
    cpu_per_s = (c1.user + c1.system - c0.user - c0.system) / (time.monotonic() - t0)  # the readers' own CPU
    conn.send({"cpu_per_s": cpu_per_s,
               "readers": [{"arrivals": r.arrivals, "totals": r.totals, "slow": bool(specs[i][2])}
                           for i, r in enumerate(readers)]})
    for r in readers:  # a close frame (1000), as a page that leaves sends
        r.transport.write(ws_frame(0x8, (1000).to_bytes(2, "big")))
        r.transport.close()


def _follower_process(specs, conn, link_rate=0.0, query="") -> None:
    asyncio.run(_followers(specs, conn, link_rate, query))


async def one_run(present_url: str, specs: list, seconds: float, pids=(), link_rate: float = 0.0, query: str = "",
                  **presenting) -> dict:
    """The presenter on ``present_url``; followers per ``specs`` [(port, kbps)] in another process
    (``link_rate``, ``query``: see ``_followers``; ``presenting``: ``present``'s options)."""
    loop = asyncio.get_running_loop()
    parent, child = mp.Pipe()
    proc = None

    async def room_ready(room, key):
        nonlocal proc
        if not specs:
            return
        proc = mp.get_context("spawn").Process(target=_follower_process,
                                              args=([(port, room, kbps) for port, kbps in specs], child,
                                                    link_rate, query))
        proc.start()
        said = await loop.run_in_executor(None, lambda: parent.recv() if parent.poll(300) else "no answer")
        if said != "ready":
            proc.kill()
            raise SystemExit(f"the followers could not connect: {said}")

    p = await present(present_url, room_ready, seconds, hold=0.5 if specs else 0.0, pids=pids, **presenting)
    followers, readers_cpu = [], 0.0
    if proc is not None:
        parent.send("stop")
        said = await loop.run_in_executor(None, parent.recv)
        followers, readers_cpu = said["readers"], said["cpu_per_s"]
        proc.join(10)
    span = p["end"] - p["begin"]
    for f in followers:
        window = [i for i, t in enumerate(f["arrivals"]) if p["begin"] <= t <= p["end"] + GRACE_S]
        f["frames"] = len(window)
        f["share"] = len(window) / max(1, p["frames"])
        f["fps"] = len(window) / span
        # The images of the drag (the window's), not the stills before it.
        before = f["totals"][window[0] - 1] if window and window[0] > 0 else 0
        f["bytes_per_s"] = ((f["totals"][window[-1]] - before) if window else 0) / (span + GRACE_S)
        del f["arrivals"], f["totals"]
    return {"presenter": p, "followers": followers, "readers_cpu_per_s": readers_cpu}


# ---------------------------------------------------------------- parts

def spread(values, fmt="{:.0f}"):
    values = [v for v in values if v == v]
    if not values:
        return "n/a"
    if len(values) == 1:
        return fmt.format(values[0])
    return f"{fmt.format(statistics.median(values))} (runs {', '.join(fmt.format(v) for v in values)})"


def overhead(urls: list[tuple[str, int]], n: int, slow_kbps: float, seconds: float, runs: int, label: str,
             pids=()) -> dict:
    """Solo vs with n followers + 1 slow, followers spread over ``urls`` [(ws_url, port)]."""
    rows = []
    for run in range(runs):
        # Solo before and after (the machine's load drifts): their mean is the solo rate.
        before = asyncio.run(one_run(urls[0][0], [], seconds, pids))["presenter"]
        specs = [(urls[i % len(urls)][1], 0.0) for i in range(n)] + [(urls[n % len(urls)][1], slow_kbps)]
        r = asyncio.run(one_run(urls[0][0], specs, seconds, pids))
        after = asyncio.run(one_run(urls[0][0], [], seconds, pids))["presenter"]
        solo = {"fps": (before["fps"] + after["fps"]) / 2,
                "cpu": (before["server_cpu_per_s"] + after["server_cpu_per_s"]) / 2}
        p = r["presenter"]
        # What the followers cost the servers: CPU per follower per frame, beyond the solo presenter's.
        fanout_us = (p["server_cpu_per_s"] - solo["cpu"]) / max(1e-9, p["fps"]) / (n + 1) * 1e6
        fast = [f for f in r["followers"] if not f["slow"]]
        slow = [f for f in r["followers"] if f["slow"]]
        row = {
            "load": os.getloadavg()[0],
            "solo_fps": solo["fps"], "fps": r["presenter"]["fps"], "kept": r["presenter"]["fps"] / solo["fps"],
            "median_share": statistics.median(f["share"] for f in fast),
            "min_share": min(f["share"] for f in fast),
            "slow_share": slow[0]["share"] if slow else float("nan"),
            "follower_fps_median": statistics.median(f["fps"] for f in fast),
            "bytes_per_s_median": statistics.median(f["bytes_per_s"] for f in fast),
            "server_cpu_solo": solo["cpu"], "server_cpu": p["server_cpu_per_s"], "fanout_us": fanout_us,
        }
        rows.append(row)
        print(f"  {label} run {run + 1}: load {row['load']:.2f}; presenter solo {row['solo_fps']:.1f} fps, "
              f"with {n}+1 followers {row['fps']:.1f} fps = {100 * row['kept']:.0f}% (target >= 90%); "
              f"followers: median {100 * row['median_share']:.0f}% of its frames (>= 80%), "
              f"lowest {100 * row['min_share']:.0f}% (>= 50%), slow one {100 * row['slow_share']:.0f}%; "
              f"median follower {row['follower_fps_median']:.1f} fps, {row['bytes_per_s_median'] / 1e6:.2f} MB/s; "
              f"server CPU {row['server_cpu_solo']:.2f} -> {row['server_cpu']:.2f} s/s "
              f"({row['fanout_us']:.0f} us per follower per frame)", flush=True)
    print(f"  {label}: presenter kept {spread([100 * r['kept'] for r in rows])}% of solo; median follower "
          f"{spread([100 * r['median_share'] for r in rows])}%, lowest {spread([100 * r['min_share'] for r in rows])}%, "
          f"slow {spread([100 * r['slow_share'] for r in rows])}%; bytes/s per follower "
          f"{spread([r['bytes_per_s_median'] / 1e6 for r in rows], '{:.2f}')} MB/s; server CPU per follower "
          f"per frame {spread([r['fanout_us'] for r in rows])} us")
    return {"label": label, "runs": rows}


def capacity(url: tuple[str, int], counts: list[int], seconds: float, runs: int, pids=()) -> dict:
    out = []
    for n in counts:
        rows = []
        for _ in range(runs):
            r = asyncio.run(one_run(url[0], [(url[1], 0.0)] * n, seconds, pids))
            fps = [f["fps"] for f in r["followers"]]
            rows.append({"n": n, "load": os.getloadavg()[0], "presenter_fps": r["presenter"]["fps"],
                         "min_fps": min(fps), "p10_fps": percentile(fps, 10), "median_fps": statistics.median(fps),
                         "bytes_per_s_median": statistics.median(f["bytes_per_s"] for f in r["followers"]),
                         "server_cpu": r["presenter"]["server_cpu_per_s"]})
            row = rows[-1]
            print(f"  {n} followers: load {row['load']:.2f}; presenter {row['presenter_fps']:.1f} fps; followers "
                  f"min {row['min_fps']:.1f}, p10 {row['p10_fps']:.1f}, median {row['median_fps']:.1f} fps; "
                  f"{row['bytes_per_s_median'] / 1e6:.2f} MB/s each, {n * row['bytes_per_s_median'] / 1e6:.1f} MB/s in all; "
                  f"server CPU {row['server_cpu']:.2f} s/s",
                  flush=True)
        out.append(rows)
    held = [rows[0]["n"] for rows in out if all(r["min_fps"] >= 25 for r in rows)]
    print(f"  one process holds {max(held) if held else 'fewer than ' + str(counts[0])} followers at >= 25 fps each "
          f"(every follower, every run, of {counts})")
    return {"counts": out, "held_at_25fps": max(held) if held else None}


# ---------------------------------------------------------------- video (issue 24)

#: The views measured: the issue's 640x480, and a 1280x800 presenter window's view.
VIDEO_SIZES = ((640, 480), (896, 734))
#: The alternatives beside H.264, with realtime settings (bench only: the server encodes H.264).
OTHER_CODECS = {
    "vp8": ("libvpx", {"deadline": "realtime", "cpu-used": "8", "lag-in-frames": "0"}),
    "vp9": ("libvpx-vp9", {"deadline": "realtime", "cpu-used": "8", "crf": "45", "b": "0", "lag-in-frames": "0",
                           "row-mt": "1"}),
    "av1": ("libsvtav1", {"preset": "12", "crf": "45", "svtav1-params": "pred-struct=1:lookahead=0"}),
}


def motion_states(kind: str, width: int, height: int, n: int):
    """``n`` states of a drag at 60 Hz: cube 1 turning (``drag``), or the sky camera orbiting."""
    from quat_core import scene as S

    state = S.default_state()
    if kind == "orbit":  # the object: cube 1 -> cube 2 -> the sky, whose drag orbits the camera
        state = S.key(S.key(state, "o")[0], "o")[0]
    out = []
    for _ in range(n):
        state = S.drag(state, width, height, "left", (width * 0.5, height * 0.5),
                       (width * 0.5 + 4, height * 0.5 - 1)).state
        out.append(state)
    return out


def _psnr(a, b) -> float:
    import numpy as np

    d = a.astype(np.float64) - b
    return 10 * math.log10(255 ** 2 / max(float((d * d).mean()), 1e-12))


def codecs_part(frames: int, runs: int) -> dict:
    """Bytes, PSNR against the still of the same state, and encode ms per frame: JPEG q60 (the
    moving frames of today, at full size and at the budget's 0.85 scale), the server's H.264
    settings, and VP8/VP9/AV1 beside them; then whether libav lets the event loop run."""
    import io

    import av
    import numpy as np
    from PIL import Image

    from quatlab.render import drawlist, encode
    from quatlab.render.gl import GLRenderer
    from quatlab.view import video

    av.logging.set_level(av.logging.ERROR)
    gl = GLRenderer()

    def rgb(state, w, h, msaa=True):
        buf = bytearray(w * h * encode.BYTES_PER_PIXEL)
        gl.render(drawlist.scene_frame(state, w, h), buf, msaa)
        return np.asarray(encode.image_from_gl(buf, w, h).convert("RGB"))

    def other(name, opts, pics, stills, w, h):
        ctx = av.CodecContext.create(name, "w")
        ctx.width, ctx.height, ctx.pix_fmt, ctx.gop_size, ctx.thread_count = w, h, "yuv420p", 1 << 30, 1
        import fractions
        ctx.time_base = fractions.Fraction(1, 60)
        ctx.options = dict(opts)
        dec = av.CodecContext.create({"libvpx": "vp8", "libvpx-vp9": "vp9", "libsvtav1": "libdav1d"}[name], "r")
        sizes, ms, ps = [], [], []
        for i, pic in enumerate(pics):
            f = av.VideoFrame.from_ndarray(pic, format="rgb24")
            f.pts = i
            t0 = time.perf_counter()
            packets = ctx.encode(f)
            ms.append((time.perf_counter() - t0) * 1e3)
            for pk in packets:
                sizes.append(pk.size)
                for d in dec.decode(pk):
                    ps.append(_psnr(d.to_ndarray(format="rgb24"), stills[len(ps)]))
        return sizes, ms, ps

    out = {}
    print("| motion | view | codec | first frame kB | kB/frame | kB/s at 60 fps | PSNR dB vs still | encode ms (median) |")
    print("|---|---|---|---|---|---|---|---|")
    for kind in ("drag", "orbit"):
        for w, h in VIDEO_SIZES:
            states = motion_states(kind, w, h, frames)
            pics = [rgb(s, w, h) for s in states]
            stills = [p.astype(np.float64) for p in pics]  # the still: the same state, MSAA, lossless
            rows = {}
            for label, scale in (("jpeg q60", 1.0), ("jpeg q60 @0.85", 0.85)):
                sizes, ms, ps = [], [], []
                for st, still in zip(states, stills):
                    sw, sh = round(w * scale), round(h * scale)
                    im = Image.fromarray(rgb(st, sw, sh, scale == 1.0))
                    b = io.BytesIO()
                    t0 = time.perf_counter()
                    im.save(b, "JPEG", quality=60, subsampling=encode.JPEG_SUBSAMPLING)
                    ms.append((time.perf_counter() - t0) * 1e3)
                    sizes.append(b.tell())
                    back = Image.open(io.BytesIO(b.getvalue())).convert("RGB").resize((w, h), Image.BILINEAR)
                    ps.append(_psnr(np.asarray(back), still))
                rows[label] = (sizes[0], statistics.mean(sizes), statistics.mean(ps), statistics.median(ms))
            for run in range(runs):  # the server's encoder, as it runs (video.Encoder)
                enc, sizes, ms, ps = video.Encoder(w, h), [], [], []
                dec = av.CodecContext.create("h264", "r")
                for i, pic in enumerate(pics):
                    t0 = time.perf_counter()
                    data, _ = enc.encode(pic.tobytes(), i == 0)
                    ms.append((time.perf_counter() - t0) * 1e3)
                    sizes.append(len(data))
                    for pk in dec.parse(data):
                        for d in dec.decode(pk):
                            ps.append(_psnr(d.to_ndarray(format="rgb24"), stills[len(ps)]))
                rows[f"h264 (server) run {run + 1}"] = (sizes[0], statistics.mean(sizes[1:]), statistics.mean(ps),
                                                         statistics.median(ms))
            for label, (name, opts) in OTHER_CODECS.items():
                try:
                    sizes, ms, ps = other(name, opts, pics, stills, w, h)
                    rows[label] = (sizes[0], statistics.mean(sizes[1:]), statistics.mean(ps), statistics.median(ms))
                except Exception as e:  # an encoder missing from this PyAV
                    print(f"  ({label}: {e})")
            for label, (first, mean, psnr, ms) in rows.items():
                print(f"| {kind} | {w}x{h} | {label} | {first / 1e3:.1f} | {mean / 1e3:.2f} | {mean * 60 / 1e3:.0f} |"
                      f" {psnr:.2f} | {ms:.2f} |", flush=True)
            out[f"{kind} {w}x{h}"] = rows
    # The GIL: a pure-Python loop on the main thread while a thread encodes 1280x800 frames.
    import threading

    enc, pic = video.Encoder(896, 734), rgb(motion_states("orbit", 896, 734, 1)[0], 896, 734).tobytes()

    def count(seconds):
        n, end = 0, time.perf_counter() + seconds
        while time.perf_counter() < end:
            n += 1
        return n

    alone = count(1.0)
    stop_flag = []

    def encoding():
        i = 0
        while not stop_flag:
            enc.encode(pic, i % 30 == 0)
            i += 1

    t = threading.Thread(target=encoding)
    t.start()
    beside = count(1.0)
    stop_flag.append(1)
    t.join()
    print(f"  a pure-Python loop beside a thread encoding 896x734 H.264 without pause runs at "
          f"{100 * beside / alone:.0f}% of its speed alone (100%: the encoder holds no GIL; 50% would be "
          f"the 2 cores shared; load {os.getloadavg()[0]:.2f})")
    out["gil_share"] = beside / alone
    return out


def hall_part(url: tuple[str, int], n: int, link_mb_s: float, seconds: float, runs: int, pids=(),
              motions=("drag", "orbit")) -> dict:
    """``n`` followers of one process sharing one ``link_mb_s`` MB/s link (a token bucket in the
    follower process): the median follower's fps and bytes/s, JPEG followers then video ones,
    for a 1280x800 presenter window's view (896x734), an object drag and a camera orbit."""
    out = []
    for orbit in [m == "orbit" for m in motions]:
        # Packed frames, as the page asks for (one binary message a frame, not a state message and an image).
        for label, query in (("jpeg", "&frames=packed"), ("video", "&frames=packed&codecs=h264,jpeg,png")):
            for run in range(runs):
                r = asyncio.run(one_run(url[0], [(url[1], 0.0)] * n, seconds, pids, link_rate=link_mb_s * 1e6,
                                        query=query, size=VIDEO_SIZES[1], orbit=orbit))
                fps = [f["fps"] for f in r["followers"]]
                row = {"motion": "orbit" if orbit else "drag", "codec": label, "n": n, "load": os.getloadavg()[0],
                       "presenter_fps": r["presenter"]["fps"], "presenter_latency_ms": r["presenter"]["latency_ms"],
                       "median_fps": statistics.median(fps),
                       "p10_fps": percentile(fps, 10), "server_cpu_per_s": r["presenter"]["server_cpu_per_s"],
                       "readers_cpu_per_s": r["readers_cpu_per_s"],
                       "bytes_per_s_median": statistics.median(f["bytes_per_s"] for f in r["followers"])}
                out.append(row)
                print(f"  {row['motion']}, {label}: {n} followers on {link_mb_s:g} MB/s, run {run + 1}: load "
                      f"{row['load']:.2f}; presenter {row['presenter_fps']:.1f} fps, {row['presenter_latency_ms']:.0f} ms; followers median "
                      f"{row['median_fps']:.1f} fps (target >= 50), p10 {row['p10_fps']:.1f}; "
                      f"{row['bytes_per_s_median'] / 1e3:.0f} kB/s each; CPU cores: server "
                      f"{row['server_cpu_per_s']:.2f}, the bench's followers {row['readers_cpu_per_s']:.2f}", flush=True)
    return {"rows": out}


def presenter_part(url: tuple[str, int], followers: int, seconds: float, runs: int) -> dict:
    """The presenter's own frame rate and latency (a drag's send to its frame's image, median)
    alone, with ``followers`` JPEG followers and with as many video followers, at each of
    VIDEO_SIZES: what the room's second render and its encoder cost the presenter."""
    rows = []
    for size in VIDEO_SIZES:
        for label, n, query in (("alone", 0, ""), ("jpeg", followers, ""), ("video", followers, "&codecs=h264,jpeg,png")):
            fps, lat, got = [], [], []
            for _ in range(runs):
                r = asyncio.run(one_run(url[0], [(url[1], 0.0)] * n, seconds, query=query, size=size))
                fps.append(r["presenter"]["fps"])
                lat.append(r["presenter"]["latency_ms"])
                got.append(statistics.median(f["fps"] for f in r["followers"]) if n else float("nan"))
            rows.append({"size": size, "followers": label, "load": os.getloadavg()[0], "presenter_fps": fps,
                         "latency_ms": lat, "follower_fps": got})
            print(f"  {size[0]}x{size[1]}, {label:5s} ({n} followers): presenter {spread(fps, '{:.1f}')} fps, latency "
                  f"median {spread(lat)} ms; followers {spread(got, '{:.1f}')} fps; load {os.getloadavg()[0]:.2f}",
                  flush=True)
    return {"rows": rows}


async def _first_pictures(url: str, port: int, joins: int, codecs: str) -> list:
    """While the presenter drags: ``joins`` followers join one after another; for each, the ms
    to its first image and to its first video keyframe."""
    await asyncio.sleep(0.5)
    out = []

    async def one(room):
        t0 = time.monotonic()
        first = key = None
        async with connect(f"{url}/api/v1/view?follow={room}&frames=packed{codecs}", compression=None,
                           max_size=None, proxy=None) as ws:
            while time.monotonic() - t0 < 5 and (key is None if codecs else first is None):
                message = await asyncio.wait_for(ws.recv(), 5)
                if isinstance(message, bytes):
                    n = int.from_bytes(message[:4], "big")
                    image = json.loads(message[4:4 + n])["image"]
                    now = (time.monotonic() - t0) * 1e3
                    first = first if first is not None else now
                    if image["format"] == "h264" and image["key"] and key is None:
                        key = now
        return first, key

    return one


def join_part(url: tuple[str, int], joins: int, runs: int) -> dict:
    """A new follower's first picture while the presenter drags (1280x800 window's view)."""
    rows = []
    for label, codecs in (("jpeg", ""), ("video", "&codecs=h264,jpeg,png")):
        firsts, keys = [], []
        for _ in range(runs):
            async def during(room):
                one = await _first_pictures(url[0], url[1], joins, codecs)
                got = []
                for _ in range(joins):
                    got.append(await one(room))
                    await asyncio.sleep(0.3)
                return got

            r = asyncio.run(one_run(url[0], [(url[1], 0.0)], 1.0 + joins * 1.5, (), size=VIDEO_SIZES[1],
                                    during=during))
            for first, key in r["presenter"]["during"]:
                firsts.append(first if first is not None else float("nan"))
                keys.append(key if key is not None else float("nan"))
        row = {"codec": label, "load": os.getloadavg()[0], "first_ms": firsts, "key_ms": keys}
        rows.append(row)
        ok = [f for f in firsts if f == f]
        print(f"  {label}: first picture of a follower joining mid-drag: median {statistics.median(ok):.0f} ms, "
              f"max {max(ok):.0f} ms over {len(ok)} joins (target <= 500)"
              + (f"; first keyframe median {statistics.median([k for k in keys if k == k] or [float('nan')]):.0f} ms, "
                 f"max {max([k for k in keys if k == k] or [float('nan')]):.0f} ms" if codecs else "")
              + f"; load {row['load']:.2f}", flush=True)
    return {"rows": rows}


def lan_part(seconds: float, runs: int) -> dict:
    """Chromium followers on plain http on a LAN address (a hall's namespace, tests/hall.py):
    the frames per second each page shows while a presenter drags at 60 Hz (video through
    MSE: not a secure context), a laptop-sized page and a phone-sized touch one."""
    from playwright.sync_api import sync_playwright

    from tests.conftest import CHROMIUM_ARGS
    from tests.hall import Hall, skip_reason
    from tests.test_lecture import PHONE, drag_for, presenter_client, wait_followers

    why = skip_reason()
    if why:
        print(f"  skipped: {why}")
        return {"skipped": why}
    rows = []
    with Hall() as hall, hall.serve("--lecture", port=8000) as server, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=hall.chromium(), args=CHROMIUM_ARGS)
        for run in range(runs):
            p, presenting = presenter_client(hall, server)
            pages = []
            for context in ({"viewport": {"width": 1000, "height": 700}}, PHONE):
                page = browser.new_context(**context).new_page()
                page.goto(f"{server.url}/?follow={presenting['room']}")
                page.wait_for_function("() => window.__viewStats && window.__viewStats.stills >= 1", timeout=60000)
                pages.append(page)
            wait_followers(p, len(pages))
            drag_for(p, 1.0)  # the first keyframe, the decoder warm
            counts = "() => [window.__viewStats.video.frames, window.__viewStats.video.received]"
            before = [pg.evaluate(counts) for pg in pages]
            browsers = [int(d.name) for d in Path("/proc").iterdir() if d.name.isdigit()
                        and _comm(d) == "chromium"]
            t0, cpu0 = time.monotonic(), (cpu_s([server.proc.pid]), cpu_s(browsers))
            drag_for(p, seconds)
            span = time.monotonic() - t0
            server_cpu, browser_cpu = ((cpu_s(pids) - c) / span for pids, c in
                                       (([server.proc.pid], cpu0[0]), (browsers, cpu0[1])))
            after = [pg.evaluate(counts) for pg in pages]
            fps = [(a[0] - b[0]) / span for a, b in zip(after, before)]  # shown
            came = [(a[1] - b[1]) / span for a, b in zip(after, before)]  # received from the server
            mode = pages[0].evaluate("() => [window.__viewStats.video.mode, isSecureContext]")
            row = {"run": run + 1, "load": os.getloadavg()[0], "laptop_fps": fps[0], "phone_fps": fps[1],
                   "laptop_received_fps": came[0], "phone_received_fps": came[1], "mode": mode,
                   "server_cpu_per_s": server_cpu, "chromium_cpu_per_s": browser_cpu}
            rows.append(row)
            print(f"  run {run + 1}: load {row['load']:.2f}; video frames shown per second on "
                  f"http://{hall.address}:8000 ({mode[0]}, secure context: {mode[1]}): laptop {fps[0]:.1f}, "
                  f"phone {fps[1]:.1f} (target >= 50); received {came[0]:.1f} and {came[1]:.1f}; CPU cores: server "
                  f"{server_cpu:.2f}, the two Chromiums {browser_cpu:.2f}", flush=True)
            for pg in pages:
                pg.context.close()
            p.close()
        browser.close()
    return {"rows": rows}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--part", choices=["overhead", "redis", "capacity", "codecs", "hall", "presenter", "join", "lan", "video",
                                       "all"],
                    default="all", help="video: codecs, hall, join and lan (issue 24)")
    ap.add_argument("--seconds", type=float, default=6.0)
    ap.add_argument("--runs", type=int, default=2)
    ap.add_argument("--followers", type=int, default=30)
    ap.add_argument("--slow-kbps", type=float, default=40.0, help="the slow follower's link, KB/s")
    ap.add_argument("--capacity", type=int, nargs="+", default=[30, 60, 100, 150, 200])
    ap.add_argument("--hall", type=int, default=200, help="followers sharing the hall's link")
    ap.add_argument("--link-mb-s", type=float, default=20.0, help="the hall's shared link, MB/s")
    ap.add_argument("--hall-motions", nargs="+", choices=["drag", "orbit"], default=["drag", "orbit"])
    ap.add_argument("--codec-frames", type=int, default=90, help="frames per motion in --part codecs")
    ap.add_argument("--json", help="also write the figures to this file")
    args = ap.parse_args(argv)
    print("machine:", machine())
    results = {}
    if args.part in ("overhead", "all"):
        print(f"(1) one process, rooms in memory: presenter at 60 Hz, {args.seconds:g} s, "
              f"{args.followers} followers + 1 slow ({args.slow_kbps:g} KB/s)")
        with Server() as s:
            results["overhead"] = overhead([(s.ws_url, s.port)], args.followers, args.slow_kbps,
                                           args.seconds, args.runs, "memory", [s.proc.pid])
    if args.part in ("redis", "all"):
        print(f"(2) two processes sharing rooms through redis-server: followers alternate between them")
        with RedisServer() as r, Server("--broadcast", r.url) as a, Server("--broadcast", r.url) as b:
            results["redis"] = overhead([(a.ws_url, a.port), (b.ws_url, b.port)], args.followers, args.slow_kbps,
                                        args.seconds, args.runs, "redis", [a.proc.pid, b.proc.pid, r.proc.pid])
    if args.part in ("capacity", "all"):
        print(f"(3) capacity of one process: N followers, presenter at 60 Hz, {args.seconds:g} s")
        with Server() as s:
            results["capacity"] = capacity((s.ws_url, s.port), args.capacity, args.seconds, max(1, args.runs - 1),
                                           [s.proc.pid])
    if args.part in ("codecs", "video", "all"):
        print(f"(4) codecs: {args.codec_frames} frames of each motion, 60 Hz, against the still of each state")
        results["codecs"] = codecs_part(args.codec_frames, args.runs)
    if args.part in ("hall", "video", "all"):
        print(f"(5) a hall: {args.hall} followers of one process sharing one {args.link_mb_s:g} MB/s link")
        with Server() as s:
            results["hall"] = hall_part((s.ws_url, s.port), args.hall, args.link_mb_s, args.seconds, args.runs,
                                        [s.proc.pid], args.hall_motions)
    if args.part in ("presenter", "video", "all"):
        print("(6a) the presenter's frame rate and latency while followers watch, at 640x480 and a 1280x800 window's view")
        with Server() as s:
            results["presenter"] = presenter_part((s.ws_url, s.port), 2, args.seconds, args.runs)
    if args.part in ("join", "video", "all"):
        print("(6) a follower joining mid-drag: its first picture")
        with Server() as s:
            results["join"] = join_part((s.ws_url, s.port), 5, args.runs)
    if args.part in ("lan", "video", "all"):
        print("(7) Chromium followers on plain http on a LAN address (a hall's network namespace; root)")
        results["lan"] = lan_part(args.seconds, args.runs)
    print("machine (end):", machine())
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
