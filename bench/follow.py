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
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench._common import RedisServer, free_port, machine, percentile, stop, wait_listening, ws_frame  # noqa: E402

try:
    from websockets.asyncio.client import connect
except ImportError:  # websockets < 13
    from websockets import connect

WIDTH, HEIGHT = 640, 480
MAX_OUTSTANDING = 8  # the page's window (docs/view-protocol.md)
#: Seconds after the presenter's last frame that a follower's frame still counts.
GRACE_S = 0.25


# ---------------------------------------------------------------- servers

class Server:
    """``quatlab serve`` on a free port, in its own process (``extra``: more flags)."""

    def __init__(self, *extra: str):
        self.port = free_port()
        self.ws_url = f"ws://127.0.0.1:{self.port}"
        self.http = f"http://127.0.0.1:{self.port}"
        self.extra = list(extra)

    def __enter__(self):
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
        self.proc = subprocess.Popen([sys.executable, "-m", "quatlab.cli", "serve", "--host", "127.0.0.1",
                                      "--port", str(self.port), *self.extra],
                                     cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        wait_listening(self.proc, self.port, timeout=60)
        import httpx

        from quat_core import scene

        # One render so the GL context exists before anything is timed.
        body = {"state": scene.state_to_dict(scene.default_state()), "width": WIDTH, "height": HEIGHT, "format": "jpeg"}
        r = httpx.post(self.http + "/api/v1/render", json=body, timeout=60)
        if r.status_code != 200:
            raise SystemExit(f"the server cannot render ({r.status_code}): {r.text[:300]}")
        return self

    def __exit__(self, *exc):
        stop(self.proc, timeout=15)


# ---------------------------------------------------------------- the presenter

def cpu_s(pids) -> float:
    """CPU seconds (user + system, all threads) the processes ``pids`` have used so far."""
    tick = os.sysconf("SC_CLK_TCK")
    total = 0
    for pid in pids:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        total += int(fields[11]) + int(fields[12])  # utime, stime (fields 14 and 15 of stat)
    return total / tick


async def present(url: str, room_ready, seconds: float, rate: float = 60.0, hold: float = 0.0,
                  pids=()) -> dict:
    """Present, call ``room_ready(room, key)``, wait ``hold`` s, then drag at ``rate`` Hz for
    ``seconds``: the arrival times of this client's images, and the CPU the server
    processes ``pids`` used during the drag."""
    arrivals: list[float] = []
    acked = 0
    async with connect(url + "/api/v1/view", compression=None, max_size=None, proxy=None) as ws:
        json.loads(await ws.recv())  # hello
        ident = 1
        await ws.send(json.dumps({"type": "viewport", "width": WIDTH, "height": HEIGHT, "dpr": 1, "id": ident}))
        presenting = asyncio.get_running_loop().create_future()
        ready = asyncio.Event()

        async def reader():
            nonlocal acked
            async for message in ws:
                if isinstance(message, bytes):
                    arrivals.append(time.monotonic())
                    continue
                reply = json.loads(message)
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
                x, y = held
        await asyncio.sleep(GRACE_S)
        end, cpu = time.monotonic() - GRACE_S, cpu_s(pids) - cpu_begin
        task.cancel()
    shown = [t for t in arrivals if begin <= t <= end + GRACE_S]  # the same window as the followers'
    return {"begin": begin, "end": end, "frames": len(shown), "fps": len(shown) / (end - begin), "room": got,
            "server_cpu_per_s": cpu / (end - begin + GRACE_S)}


# ---------------------------------------------------------------- followers

class _Reader(asyncio.Protocol):
    """A minimal WebSocket follower: the handshake, then frame headers; counts images and bytes.

    ``kbps`` > 0 makes it a slow link: it reads at most that many KB a second
    (pausing the transport), so TCP pushes back on the server.
    """

    def __init__(self, path: str, host: str, kbps: float = 0.0):
        self.request = (f"GET {path} HTTP/1.1\r\nHost: {host}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                        f"Sec-WebSocket-Key: {base64.b64encode(os.urandom(16)).decode()}\r\n"
                        "Sec-WebSocket-Version: 13\r\n\r\n").encode()
        self.kbps = kbps
        self.buf = bytearray()
        self.upgraded = False
        self.arrivals: list[float] = []  # when each binary message (an image) was complete
        self.bytes = 0
        self.texts = 0
        self.closed = asyncio.get_running_loop().create_future()
        self.opened = asyncio.get_running_loop().create_future()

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


async def _followers(specs, conn) -> None:
    """Open the followers of ``specs`` [(port, room, kbps)], say "ready", wait for "stop", report."""
    loop = asyncio.get_running_loop()
    opening = asyncio.Semaphore(16)  # a class arriving, not a SYN flood

    async def open_one(port, room, kbps):
        async with opening:
            sock = socket.socket()
            if kbps:
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
            sock.setblocking(False)
            await loop.sock_connect(sock, ("127.0.0.1", port))
            _, reader = await loop.create_connection(
                lambda: _Reader(f"/api/v1/view?follow={room}", f"127.0.0.1:{port}", kbps), sock=sock)
            await asyncio.wait_for(reader.opened, 120)
            return reader

    try:
        readers = await asyncio.gather(*(open_one(*spec) for spec in specs))
    except Exception as e:
        conn.send(f"failed: {type(e).__name__} {e}")
        return
    conn.send("ready")
    await loop.run_in_executor(None, conn.recv)  # "stop"
    conn.send([{"arrivals": r.arrivals, "bytes": r.bytes, "slow": bool(specs[i][2])} for i, r in enumerate(readers)])
    for r in readers:
        r.transport.close()


def _follower_process(specs, conn) -> None:
    asyncio.run(_followers(specs, conn))


async def one_run(present_url: str, specs: list, seconds: float, pids=()) -> dict:
    """The presenter on ``present_url``; followers per ``specs`` [(port, kbps)] in another process."""
    loop = asyncio.get_running_loop()
    parent, child = mp.Pipe()
    proc = None

    async def room_ready(room, key):
        nonlocal proc
        if not specs:
            return
        proc = mp.get_context("spawn").Process(target=_follower_process,
                                              args=([(port, room, kbps) for port, kbps in specs], child))
        proc.start()
        said = await loop.run_in_executor(None, lambda: parent.recv() if parent.poll(300) else "no answer")
        if said != "ready":
            proc.kill()
            raise SystemExit(f"the followers could not connect: {said}")

    p = await present(present_url, room_ready, seconds, hold=0.5 if specs else 0.0, pids=pids)
    followers = []
    if proc is not None:
        parent.send("stop")
        followers = await loop.run_in_executor(None, parent.recv)
        proc.join(10)
    span = p["end"] - p["begin"]
    for f in followers:
        got = [t for t in f["arrivals"] if p["begin"] <= t <= p["end"] + GRACE_S]
        f["frames"] = len(got)
        f["share"] = len(got) / max(1, p["frames"])
        f["fps"] = len(got) / span
        f["bytes_per_s"] = f["bytes"] / (span + 0.5 + GRACE_S)  # the whole connection: hold, drag, grace
        del f["arrivals"]
    return {"presenter": p, "followers": followers}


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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--part", choices=["overhead", "redis", "capacity", "all"], default="all")
    ap.add_argument("--seconds", type=float, default=6.0)
    ap.add_argument("--runs", type=int, default=2)
    ap.add_argument("--followers", type=int, default=30)
    ap.add_argument("--slow-kbps", type=float, default=40.0, help="the slow follower's link, KB/s")
    ap.add_argument("--capacity", type=int, nargs="+", default=[30, 60, 100, 150, 200])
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
    print("machine (end):", machine())
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
