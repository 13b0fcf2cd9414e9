"""Reliability under a classroom's load, hostile clients, faults and scale-out, with figures.

    .venv/bin/python bench/reliability.py                    # every part, full length
    .venv/bin/python bench/reliability.py --quick            # every part, short
    .venv/bin/python bench/reliability.py --part hostile
    .venv/bin/python bench/reliability.py --part scale --json /tmp/scale.json

Parts (each starts ``quatlab serve`` in its own process on a free loopback port, through
``bench/_common.ServeProcess``, and stops it by itself; the clients are ``bench/clients.py``
and speak only HTTP and the view's WebSocket protocol):

hostile   A bystander live view dragging at 60 Hz at 640x480, and ``GET /api/v1/version``
          every 20 ms, for 30 s (--quick: 10 s) alone, then as long beside a hostile mix:
          two clients looping ``POST /grade/motion`` with n = 1000, two looping a
          10,000-op ``/batch`` of ``motion``, two live views with a 16384x16384 viewport
          pressing keys 30 times a second. Targets: the bystander keeps >= 50% of its solo
          frame rate, /version p99 <= 100 ms, no 5xx other than 503, the server answers
          afterwards.
attacks   Below the request (bench/attacks.py, issue 25), from other loopback addresses
          (127.0.0.2 and up) against a server whose FD limit is 1,024, 15 s each (--quick:
          8 s): connections that never speak (900, then 3,000), WebSockets flooding pings,
          costly small bodies in a loop, rooms squatted and churned, hostile Host headers.
          Per attack: /version p99 and the bystander's fps (127.0.0.1), the server's RSS
          growth and log growth, and whether the instructor resumes the lecture's room and
          opens a new one. Targets: p99 <= 100 ms, RSS <= 150 MiB, log <= 1 MB, both rooms.
load      50 view clients dragging at 60 Hz (one of them "furious": 600 messages
          a second) plus an HTTP client sending API requests, for 60 s (--quick:
          10 s). Pass: no errors, no client below half its fair share of frames
          (fair share: the frames of all clients but the furious one, divided
          equally), the furious one not above twice its share. Reports frames per
          client (min/median/max), drag-to-frame latency and the API's p50/p99.
soak      20,000 frames (--quick: 3,000) in one server process, clients
          reconnecting every 400 frames; the server's resident memory (VmRSS)
          sampled throughout. Pass: growth < 5% from the end of warm-up (the
          first 15% of the frames) to the end.
faults    Under load from a bystander view client and three HTTP /render clients:
          100 clients that vanish mid-frame, 20 that send half a message, 5 that
          stop reading, oversized, malformed, binary and invalid-UTF-8 messages.
          Pass: every render request answered (200 or 503, none slower than 5 s),
          the bystander served throughout, each bad message answered with an error
          or a close that says why, and the server's open files and threads back
          to where they were. (Faults inside the server -- a killed render thread,
          a lost GL context -- need its internals: tests/test_reliability.py
          provokes them.)
scale     ``/quat/multiply`` requests per second and view frames per second,
          with ``--workers 1`` and ``--workers 2``, as a ratio. The load
          generators run in separate processes.
capacity  How many dragging viewers one core holds: the server pinned to one
          CPU (taskset), N clients dragging at 60 Hz, N doubling until the
          median client gets fewer than 20 frames a second.

Figures depend on the machine and on what else runs on it (on a shared
2-core machine: a lot); each part prints the machine and its load.
"""

from __future__ import annotations

import argparse
import asyncio
import gc
import json
import multiprocessing
import os
import shutil
import signal
import statistics
import struct
import sys
import time
from contextlib import contextmanager
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench._common import RawWS, ServeProcess, http_once, machine, percentile, ws_frame  # noqa: E402
from bench.clients import (MULTIPLY, RATE_HZ, VIEW, KeyPresser, ViewClient, api_client, api_mix,  # noqa: E402
                           request_loop, warm_render)

FURIOUS_HZ = 600  # a client dragging as fast as it may (the default limit is 1000/s)


# ---------------------------------------------------------------- the server and its census

@contextmanager
def serve(*flags: str, workers: int = 1, cpus: str | None = None):
    """``quatlab serve`` with ``flags``, its GL contexts made before anything is timed."""
    with ServeProcess(*flags, "--workers", str(workers), cpus=cpus) as server:
        warm_render(server.port, 4 * workers)
        yield server


def rss_kib(pid: int) -> int:
    """Resident memory of a process in KiB (VmRSS)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise RuntimeError(f"no VmRSS for {pid}")


def open_fds(pid: int) -> int:
    return len(os.listdir(f"/proc/{pid}/fd"))


def thread_count(pid: int) -> int:
    return len(os.listdir(f"/proc/{pid}/task"))


def children(pid: int) -> list[int]:
    try:
        return [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def tree_rss_kib(pid: int) -> int:
    """VmRSS of a process and its children (uvicorn's workers)."""
    return rss_kib(pid) + sum(tree_rss_kib(c) for c in children(pid))


def report(title: str, rows: dict) -> None:
    print(f"\n== {title}")
    for key, value in rows.items():
        if isinstance(value, float):
            value = f"{value:.3g}" if abs(value) < 1000 else f"{value:.0f}"
        print(f"  {key:38s} {value}")


# ---------------------------------------------------------------- hostile

#: The body of POST /motion (its worked example): one event of the motion callback.
MOTION = {"viewport": {"width": 640, "height": 480}, "eye": {"t": [0, 0.25, 4], "r": [1, 0, 0, 0]},
          "target": {"t": [-1, 0, 0], "r": [1, 0, 0, 0]}, "mode": "arcball_on_object", "button": "left",
          "from": [200, 240], "to": [220, 230]}


def hostile_clients(port: int, ws_url: str, stop_at: float, statuses: dict, views: int = 2) -> list:
    """The hostile mix: coroutines that loop the heaviest requests there are until ``stop_at``
    (``views``: how many of the key-pressing 16384x16384 live views)."""
    batch = json.dumps({"ops": [{"op": "motion", "args": MOTION}] * 10_000}).encode()
    grade = {"n": 1000, "answers": []}
    loops = [request_loop(port, stop_at, "POST", "/api/v1/grade/motion", grade, statuses=statuses)
             for _ in range(2)]
    loops += [request_loop(port, stop_at, "POST", "/api/v1/batch", batch, statuses=statuses) for _ in range(2)]
    loops += [KeyPresser(ws_url).run(stop_at) for _ in range(views)]
    return loops


def _hostile_process(port: int, ws_url: str, seconds: float, views: int, queue) -> None:
    """The hostile mix in a process and a session of its own: hostile students are other
    programs on other machines. (Linux's autogroup scheduler shares the CPU between sessions
    first: in the bench's own session the mix's client-side work would come out of the
    server's share.)"""
    os.setsid()

    async def main():
        statuses: dict = {}
        clients = [asyncio.ensure_future(c) for c in
                   hostile_clients(port, ws_url, asyncio.get_running_loop().time() + seconds, statuses, views)]
        _, late = await asyncio.wait(clients, timeout=seconds + 10)
        for task in late:  # still waiting for an answer 10 s after the end: counted, then dropped
            task.cancel()
        if late:
            statuses["unanswered 10 s after the end"] = len(late)
        return statuses

    queue.put(asyncio.run(main()))


async def bystander_phase(server, seconds: float, mix=None, mix_args=(), connected_first: bool = False) -> dict:
    """The bystander's frame rate, /version's latency and the server's peak memory for
    ``seconds``, alone or beside ``mix(*mix_args, queue)`` in a process of its own (whatever
    it puts on the queue is returned as ``hostile_statuses``). ``connected_first``: the
    bystander's connections are open before the mix starts (a class already in the lecture
    when the attack begins), and ``new_connection_ms`` says how long a new one took during it."""
    loop = asyncio.get_running_loop()
    hostile_statuses: dict = {}
    ramp = 1.5  # the mix under way (or the bystander connected) before anything is measured
    stop = loop.time() + seconds + ramp
    bystander = ViewClient(server.ws_url, size=(640, 480), name="bystander")
    version_ms: list[float] = []
    version_statuses: dict = {}
    peak = [tree_rss_kib(server.proc.pid)]
    tasks = []

    async def sample_memory():
        while loop.time() < stop:
            peak[0] = max(peak[0], tree_rss_kib(server.proc.pid))
            await asyncio.sleep(0.25)

    def start_bystander():
        tasks.extend([asyncio.ensure_future(bystander.run(stop)), asyncio.ensure_future(sample_memory()),
                      asyncio.ensure_future(request_loop(server.port, stop, "GET", "/api/v1/version",
                                                         statuses=version_statuses, latencies=version_ms,
                                                         every_s=0.02))])

    if connected_first:
        start_bystander()
    if mix is not None:
        ctx = multiprocessing.get_context("spawn")
        queue = ctx.Queue()
        attacker = ctx.Process(target=mix, args=(*mix_args, queue))
        attacker.start()
    await asyncio.sleep(ramp)
    if not connected_first:
        start_bystander()
    frames0, requests0 = bystander.frames, len(version_ms)
    new_connection_ms = None
    if connected_first:
        await asyncio.sleep(seconds / 2)
        t0 = time.perf_counter()
        try:
            await asyncio.to_thread(http_once, server.port, "GET", "/api/v1/version", None, seconds)
            new_connection_ms = (time.perf_counter() - t0) * 1000
        except OSError:
            new_connection_ms = float("inf")
    await asyncio.gather(*tasks)
    if mix is not None:
        hostile_statuses = await asyncio.to_thread(queue.get, True, 120)
        attacker.join(timeout=30)
    measured = version_ms[requests0:]
    return {"fps": (bystander.frames - frames0) / seconds, "stills": bystander.stills,
            "drag_to_frame_ms_p50": percentile(bystander.latencies, 50),
            "version_ms_p50": percentile(measured, 50), "version_ms_p99": percentile(measured, 99),
            "version_statuses": version_statuses, "hostile_statuses": hostile_statuses,
            "peak_rss_kib": peak[0], "new_connection_ms": new_connection_ms, "errors": bystander.errors[:5]}


def part_hostile(args) -> dict:
    seconds = 10 if args.quick else 30
    with serve() as server:
        solo = asyncio.run(bystander_phase(server, seconds))
        mixed = asyncio.run(bystander_phase(server, seconds, _hostile_process,
                                            (server.port, server.ws_url, seconds + 1, args.hostile_views)))
        answers_after = http_once(server.port, "GET", "/api/v1/version")[0]
    statuses = {**mixed["hostile_statuses"]}
    for k, v in mixed["version_statuses"].items():
        statuses[k] = statuses.get(k, 0) + v
    bad_5xx = sum(n for s, n in statuses.items() if not isinstance(s, int) or (s >= 500 and s != 503))
    out = {
        "machine": machine(), "seconds_per_phase": seconds, "hostile_views": args.hostile_views,
        "bystander_fps_solo": solo["fps"], "bystander_fps_hostile": mixed["fps"],
        "bystander_share": mixed["fps"] / solo["fps"] if solo["fps"] else 0.0,
        "bystander_drag_to_frame_ms_p50_solo": solo["drag_to_frame_ms_p50"],
        "bystander_drag_to_frame_ms_p50_hostile": mixed["drag_to_frame_ms_p50"],
        "version_ms_p50_solo": solo["version_ms_p50"], "version_ms_p99_solo": solo["version_ms_p99"],
        "version_ms_p50_hostile": mixed["version_ms_p50"], "version_ms_p99_hostile": mixed["version_ms_p99"],
        "hostile_statuses": mixed["hostile_statuses"], "version_statuses_hostile": mixed["version_statuses"],
        "5xx_other_than_503": bad_5xx, "answers_afterwards": answers_after,
        "bystander_errors": solo["errors"] + mixed["errors"],
    }
    out["pass"] = (out["bystander_share"] >= 0.5 and out["version_ms_p99_hostile"] <= 100 and bad_5xx == 0
                   and answers_after == 200)
    report(f"hostile: bystander and /version alone, then beside the hostile mix ({seconds} s each)", out)
    return out


# ---------------------------------------------------------------- attacks below the request

#: Each attack of bench/attacks.py with its size: (name, keyword arguments, what it is).
ATTACK_PLAN = [
    ("silent", {"n": 900}, "900 connections that never speak (under the budget of 960)"),
    ("silent", {"n": 3000}, "3,000 connections that never speak (the server's FD limit is 1,024)"),
    ("ping_flood", {"n": 8}, "8 WebSockets flooding pings, never reading"),
    ("costly", {"n": 4}, "4 clients looping 2,048 euler_xyz samples in 6 kB"),
    ("rooms", {"squatters": 64}, "64 presenters from 2 addresses holding rooms, a third churning"),
    ("hosts", {"n": 4}, "4 clients looping 3,000-byte and 60 kB Host headers"),
]


def _instructor(port: int, **present) -> tuple[str, dict]:
    """The instructor (127.0.0.1) asks to present (a new room, or ``room`` and ``key`` to
    resume): ("presenting", the reply) or (the error's type, the reply)."""
    ws = RawWS(port, timeout=30)
    try:
        ws.send(1, json.dumps({"type": "viewport", "width": 320, "height": 240}).encode())
        ws.send(1, json.dumps({"type": "present", "id": 1, **present}).encode())
        while True:
            opcode, payload = ws.read()
            if opcode == 8:
                return "closed", {}
            if opcode == 1:
                reply = json.loads(payload)
                if reply.get("type") == "presenting":
                    return "presenting", reply
                if reply.get("type") == "error":
                    return reply["error"]["type"], reply
    finally:
        ws.abort()  # a Wi-Fi blip: the room waits for the resume


def part_attacks(args) -> dict:
    from bench import attacks

    seconds = 8 if args.quick else 15
    log = Path(os.environ.get("TMPDIR", "/tmp")) / f"quatlab-attacks-{os.getpid()}.log"
    rows = []
    with ServeProcess(nofile=1024, log=log) as server:
        warm_render(server.port, 4)
        state, room = _instructor(server.port)  # the lecture's room, resumed after every attack
        solo = asyncio.run(bystander_phase(server, seconds))
        base_rss = tree_rss_kib(server.proc.pid)
        for name, kwargs, what in ATTACK_PLAN:
            log_before = log.stat().st_size
            got = asyncio.run(bystander_phase(server, seconds, attacks.run,
                                              (name, server.port, seconds + 2, kwargs), connected_first=True))
            time.sleep(0.5)
            resumed, _ = _instructor(server.port, room=room.get("room"), key=room.get("key"))
            fresh, _ = _instructor(server.port)  # and a new room: presenting is available
            rows.append({"attack": what, "version_ms_p99": got["version_ms_p99"], "bystander_fps": got["fps"],
                         "rss_growth_mib": (got["peak_rss_kib"] - base_rss) / 1024,
                         "log_growth_bytes": log.stat().st_size - log_before,
                         "new_connection_ms": got["new_connection_ms"],
                         "instructor_resumes": resumed, "instructor_presents": fresh,
                         "attacker_saw": got["hostile_statuses"], "version_statuses": got["version_statuses"]})
        answers_after = http_once(server.port, "GET", "/api/v1/version")[0]
    log.unlink(missing_ok=True)
    print(f"\n== attacks below the request ({seconds} s each; attackers 127.0.0.2+, bystander 127.0.0.1)")
    print(f"  alone: bystander {solo['fps']:.1f} fps, /version p99 {solo['version_ms_p99']:.1f} ms; "
          f"the lecture's room: {state}")
    print(f"  {'attack':66s} {'p99 ms':>7s} {'fps':>5s} {'RSS MiB':>8s} {'log B':>7s} {'new conn':>8s}"
          f"  room resumed / new")
    ok = state == "presenting" and answers_after == 200
    for r in rows:
        print(f"  {r['attack']:66s} {r['version_ms_p99']:7.1f} {r['bystander_fps']:5.1f} "
              f"{r['rss_growth_mib']:8.1f} {r['log_growth_bytes']:7d} {r['new_connection_ms']:6.0f}ms"
              f"  {r['instructor_resumes']} / "
              f"{r['instructor_presents']}")
        print(f"  {'':66s} attacker saw {r['attacker_saw']}")
        ok = ok and (r["version_ms_p99"] <= 100 and r["rss_growth_mib"] <= 150 and r["log_growth_bytes"] <= 1e6
                     and r["instructor_resumes"] == "presenting" and r["instructor_presents"] == "presenting")
    return {"machine": machine(), "seconds_per_attack": seconds, "solo_fps": solo["fps"],
            "solo_version_ms_p99": solo["version_ms_p99"], "attacks": rows, "answers_afterwards": answers_after,
            "pass": ok}


# ---------------------------------------------------------------- load

def part_load(args) -> dict:
    seconds = 10 if args.quick else 60
    clients = args.clients
    with serve() as server:
        async def alone():  # the API's latency with no view clients: the baseline
            latencies, errors = [], []
            await api_client(server.port, asyncio.get_running_loop().time() + (3 if args.quick else 5),
                             api_mix(), latencies, errors)
            return latencies

        baseline = asyncio.run(alone())

        async def main():
            loop = asyncio.get_running_loop()
            stop = loop.time() + seconds
            views = [ViewClient(server.ws_url, name=f"v{i}") for i in range(clients - 1)]
            furious = ViewClient(server.ws_url, hz=FURIOUS_HZ, name="furious")
            latencies, errors = [], []
            await asyncio.gather(*(v.run(stop) for v in views + [furious]),
                                 api_client(server.port, stop, api_mix(), latencies, errors))
            return views, furious, latencies, errors

        views, furious, latencies, api_errors = asyncio.run(main())
    frames = [v.frames / seconds for v in views]
    share = statistics.mean(frames)
    view_errors = [e for v in views + [furious] for e in v.errors]
    lat = [x for v in views for x in v.latencies]
    out = {
        "machine": machine(), "seconds": seconds, "view_clients": clients,
        "frames_per_s_total": sum(frames) + furious.frames / seconds,
        "frames_per_s_per_client_min": min(frames), "frames_per_s_per_client_median": statistics.median(frames),
        "frames_per_s_per_client_max": max(frames), "furious_frames_per_s": furious.frames / seconds,
        "lowest_client_share": min(frames) / share if share else 0.0,
        "furious_share": (furious.frames / seconds) / share if share else 0.0,
        "drag_to_frame_ms_median": percentile(lat, 50), "drag_to_frame_ms_p99": percentile(lat, 99),
        "render_busy_replies": sum(len(v.render_errors) for v in views + [furious]),
        "view_errors": len(view_errors), "api_requests": len(latencies),
        "api_requests_per_s": len(latencies) / seconds,
        "api_ms_p50": percentile(latencies, 50), "api_ms_p99": percentile(latencies, 99), "api_ms_max": max(latencies or [0]),
        "api_alone_ms_p50": percentile(baseline, 50), "api_alone_ms_p99": percentile(baseline, 99),
        "api_errors": len(api_errors),
    }
    out["pass"] = (not view_errors and not api_errors and out["lowest_client_share"] >= 0.5
                   and out["furious_share"] <= 2.0)
    report("load: %d view clients (one furious) + an API client, %d s" % (clients, seconds), out)
    for e in (view_errors + api_errors)[:10]:
        print("  error:", e)
    return out


# ---------------------------------------------------------------- soak

def part_soak(args) -> dict:
    target = 3000 if args.quick else 20_000
    clients, per_connection = 6, 400
    warm_up = int(target * 0.15)
    with serve() as server:
        pid = server.proc.pid
        samples: list[tuple[int, int]] = []  # (frames so far, RSS KiB)
        handles: list[tuple[int, int, int]] = []  # (frames so far, open fds, threads)
        counted = {"frames": 0, "connections": 0}
        errors: list[str] = []

        async def sampler(done: asyncio.Event):
            while not done.is_set():
                samples.append((counted["frames"], tree_rss_kib(pid)))
                handles.append((counted["frames"], open_fds(pid), thread_count(pid)))
                try:
                    await asyncio.wait_for(done.wait(), 0.5)
                except asyncio.TimeoutError:
                    pass
            samples.append((counted["frames"], tree_rss_kib(pid)))
            handles.append((counted["frames"], open_fds(pid), thread_count(pid)))

        async def worker(i):
            while counted["frames"] < target:
                v = ViewClient(server.ws_url, name=f"s{i}")
                await v.run(asyncio.get_running_loop().time() + 600, max_frames=per_connection)
                counted["frames"] += v.frames + v.stills
                counted["connections"] += 1
                errors.extend(v.errors)
                if v.errors:
                    return

        async def main():
            done = asyncio.Event()
            t = asyncio.create_task(sampler(done))
            t0 = time.perf_counter()
            await asyncio.gather(*(worker(i) for i in range(clients)))
            elapsed = time.perf_counter() - t0
            await asyncio.sleep(1.0)  # let the server settle after the last connection
            gc.collect()
            done.set()
            await t
            return elapsed

        elapsed = asyncio.run(main())
    after_warm = next(rss for frames, rss in samples if frames >= warm_up)
    peak = max(rss for frames, rss in samples if frames >= warm_up)
    final = samples[-1][1]
    out = {
        "machine": machine(), "frames": counted["frames"], "seconds": elapsed,
        "connections": counted["connections"], "frames_per_s": counted["frames"] / elapsed,
        "rss_start_mib": samples[0][1] / 1024, "rss_after_warm_up_mib": after_warm / 1024,
        "rss_peak_mib": peak / 1024, "rss_end_mib": final / 1024,
        "growth_after_warm_up_pct": 100 * (final - after_warm) / after_warm, "errors": len(errors),
        "open_fds_after_warm_up_max_end": "%d / %d / %d" % (
            next(f for n, f, _ in handles if n >= warm_up), max(f for _, f, _ in handles), handles[-1][1]),
        "threads_after_warm_up_max_end": "%d / %d / %d" % (
            next(t for n, _, t in handles if n >= warm_up), max(t for _, _, t in handles), handles[-1][2]),
    }
    out["pass"] = out["growth_after_warm_up_pct"] < 5 and not errors
    report(f"soak: {out['frames']} frames in one process", out)
    for e in errors[:5]:
        print("  error:", e)
    return out


# ---------------------------------------------------------------- faults

def vanish_mid_frame(port: int, n: int = 100) -> dict:
    """Clients that send a drag and drop the TCP connection, some before the frame, some during."""
    for i in range(n):
        ws = RawWS(port)
        ws.send(1, json.dumps({"type": "drag", "button": "left", "from": [10, 10], "to": [40 + i, 30]}).encode())
        time.sleep(0.002 * (i % 10))
        ws.abort()
    return {"clients_vanished_mid_frame": n}


def half_messages(port: int, n: int = 20) -> dict:
    """Clients that send a third of a frame, then go."""
    whole = ws_frame(1, b'{"type": "key", "key": "v"}' + b" " * 1000)
    for _ in range(n):
        ws = RawWS(port)
        ws.send_raw(whole[: len(whole) // 3])
        ws.abort()
    return {"half_messages": n}


def stop_reading(port: int, seconds: float, n: int = 5) -> dict:
    """Clients that drag at 60 Hz and never read a frame, then vanish."""
    stuck = [RawWS(port) for _ in range(n)]
    for k in range(int(seconds * RATE_HZ)):
        for j, ws in enumerate(stuck):
            ws.send(1, json.dumps({"type": "drag", "button": "left", "from": [100, 100],
                                   "to": [100 + k % 50, 90 + j]}).encode())
        time.sleep(1 / RATE_HZ)
    for ws in stuck:
        ws.abort()
    return {"clients_stopped_reading": n}


def _first_answer(ws: RawWS):
    """('error', type) or ('close', code, reason): the first thing the server said back."""
    while True:
        opcode, payload = ws.read()
        if opcode == 8:
            code = struct.unpack("!H", payload[:2])[0] if len(payload) >= 2 else 1005
            return ("close", code, payload[2:].decode("utf-8", "replace"))
        if opcode == 1 and json.loads(payload).get("type") == "error":
            return ("error", json.loads(payload)["error"]["type"])


def bad_messages(port: int, rounds: int, limit: int) -> dict:
    """Oversized, malformed, binary, invalid UTF-8: each answered with an error, or a close with a reason.

    uvicorn itself answers invalid UTF-8 with close 1007 (no reason), and a message over the
    limit with 1009 as soon as it reads the frame's length; either may reach the client as a
    reset, since the client's unsent bytes are still on their way."""
    cases = [("oversized", 1, b'{"type":"key","key":"' + b"v" * (limit + 10) + b'"}'),
             ("invalid_json", 1, b'{"type": "drag", '), ("not_an_object", 1, b"[1, 2, 3]"),
             ("unknown_type", 1, b'{"type": "explode"}'),
             ("nan", 1, b'{"type": "drag", "button": "left", "from": [NaN, 0], "to": [1, 1]}'),
             ("binary", 2, os.urandom(300)), ("invalid_utf8", 1, b'{"type": "\xff\xfe"}')]
    bare_ok = {"invalid_utf8": 1007, "oversized": 1009}
    answers: dict[str, int] = {}
    failures = []
    for _ in range(rounds):
        for name, opcode, payload in cases:
            ws = RawWS(port)
            try:
                ws.send(opcode, payload)
                answer = _first_answer(ws)
            except (TimeoutError, OSError) as e:
                answer = ("reset" if isinstance(e, ConnectionError) else "nothing", type(e).__name__)
            key = f"{name} -> {' '.join(map(str, answer[:2]))}"
            answers[key] = answers.get(key, 0) + 1
            bare = name in bare_ok and (answer[0] == "reset" or answer[:2] == ("close", bare_ok[name]))
            if not bare and (answer[0] in ("nothing", "reset")
                             or (answer[0] == "close" and (answer[1] == 1011 or not answer[2]))):
                failures.append(f"{name}: {answer}")
            ws.abort()
    return {"bad_messages": answers, "bad_message_failures": failures}


def census(pid: int) -> dict:
    """What must come back to its idle value after the faults: the server's open files and threads."""
    return {"open_fds": open_fds(pid), "threads": thread_count(pid)}


def part_faults(args) -> dict:
    from quat_core import scene

    limit = 64 * 1024
    phase = 1.5 if args.quick else 3.0
    render_body = {"state": scene.state_to_dict(scene.default_state()), "width": 320, "height": 240,
                   "format": "jpeg"}
    out: dict = {"machine": machine()}
    with serve("--ws-max-message-bytes", str(limit)) as server:
        pid = server.proc.pid
        idle = census(pid)

        async def main():
            loop = asyncio.get_running_loop()
            stop = loop.time() + 3600  # moved earlier once the faults are done
            bystander = ViewClient(server.ws_url, name="bystander")
            renders: dict = {}
            render_ms: list = []
            by = asyncio.create_task(bystander.run(stop))
            rc = [asyncio.create_task(request_loop(server.port, stop, "POST", "/api/v1/render",
                                                   render_body, statuses=renders, latencies=render_ms))
                  for _ in range(3)]
            await asyncio.sleep(phase)
            for fault, fault_args in ((vanish_mid_frame, ()), (half_messages, ()), (stop_reading, (phase,)),
                                      (bad_messages, (10 if args.quick else 30, limit))):
                out.update(await asyncio.to_thread(fault, server.port, *fault_args))
            await asyncio.sleep(phase)
            for task in rc:  # mid-request: the server must not mind
                task.cancel()
            await asyncio.gather(*rc, return_exceptions=True)
            bystander.stop_at = loop.time()
            await by
            return bystander, renders, render_ms

        bystander, renders, render_ms = asyncio.run(main())
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and census(pid) != idle:
            time.sleep(0.2)
        after = census(pid)
    failures = list(out.pop("bad_message_failures"))
    out.update({"render_requests": renders, "render_slowest_ms": max(render_ms or [0]),
                "bystander_frames": bystander.frames + bystander.stills,
                "bystander_longest_gap_s": max(bystander.gaps or [0]), "bystander_errors": bystander.errors,
                "idle_before": idle, "idle_after": after})
    if set(renders) - {200, 503}:
        failures.append(f"render statuses {renders}")
    if out["render_slowest_ms"] > 5000:
        failures.append(f"a render took {out['render_slowest_ms'] / 1000:.1f} s")
    if bystander.errors or bystander.frames == 0:
        failures.append(f"bystander: {bystander.errors[:3]}")
    if after["open_fds"] > idle["open_fds"] or after["threads"] > idle["threads"] + 2:
        failures.append(f"not back to idle: {idle} before, {after} after")
    out["failures"] = failures
    out["pass"] = not failures
    report("faults", {k: v for k, v in out.items() if k != "bad_messages"})
    for key, n in sorted(out["bad_messages"].items()):
        print(f"    {key:44s} x{n}")
    return out


# ---------------------------------------------------------------- scale

def _http_load_process(port, seconds, connections, queue):
    async def main():
        loop = asyncio.get_running_loop()
        latencies, errors = [], []
        await api_client(port, loop.time() + seconds, [("/api/v1/quat/multiply", MULTIPLY)], latencies,
                         errors, connections)
        return len(latencies), len(errors)

    queue.put(asyncio.run(main()))


def _view_load_process(ws_url, seconds, clients, queue):
    async def main():
        loop = asyncio.get_running_loop()
        views = [ViewClient(ws_url) for _ in range(clients)]
        stop = loop.time() + 0.5 + seconds
        await asyncio.gather(*(v.run(stop) for v in views))
        return sum(v.frames for v in views), sum(len(v.errors) for v in views)

    queue.put(asyncio.run(main()))


def _in_processes(target, arguments, processes):
    ctx = multiprocessing.get_context("spawn")
    queue = ctx.Queue()
    procs = [ctx.Process(target=target, args=(*arguments, queue)) for _ in range(processes)]
    for p in procs:
        p.start()
    results = [queue.get(timeout=600) for _ in procs]
    for p in procs:
        p.join(timeout=30)
    return [sum(r[0] for r in results), sum(r[1] for r in results)]


def part_scale(args) -> dict:
    seconds = 5 if args.quick else 15
    out: dict = {"machine": machine(), "seconds": seconds}
    for workers in (1, 2):
        with serve(workers=workers) as server:
            n, errors = _in_processes(_http_load_process, (server.port, seconds, 16), args.load_processes)
            out[f"multiply_per_s_{workers}w"] = n / seconds
            out[f"multiply_errors_{workers}w"] = errors
            frames, errors = _in_processes(_view_load_process, (server.ws_url, seconds, 8), args.load_processes)
            out[f"view_frames_per_s_{workers}w"] = frames / seconds
            out[f"view_errors_{workers}w"] = errors
    out["multiply_ratio_2w_over_1w"] = out["multiply_per_s_2w"] / out["multiply_per_s_1w"]
    out["view_ratio_2w_over_1w"] = out["view_frames_per_s_2w"] / out["view_frames_per_s_1w"]
    out["pass"] = not any(out[k] for k in out if "errors" in k)
    report("scale: 1 vs 2 workers (%d load processes)" % args.load_processes, out)
    return out


# ---------------------------------------------------------------- capacity

def part_capacity(args) -> dict:
    seconds = 4 if args.quick else 8
    out: dict = {"machine": machine(), "seconds": seconds, "server_cpus": "0 (taskset)", "steps": []}
    pinned = "0" if shutil.which("taskset") and (os.cpu_count() or 1) > 1 else None
    if pinned is not None:  # the clients keep off the server's core
        os.sched_setaffinity(0, set(range(1, os.cpu_count())))
    else:
        out["server_cpus"] = "all (no taskset)"
    with serve(cpus=pinned) as server:
        held = 0
        n = 1
        while n <= args.max_viewers:
            async def main():
                loop = asyncio.get_running_loop()
                views = [ViewClient(server.ws_url, size=(640, 480)) for _ in range(n)]
                await asyncio.gather(*(v.run(loop.time() + seconds) for v in views))
                return views

            views = asyncio.run(main())
            fps = [v.frames / seconds for v in views]
            lat = [x for v in views for x in v.latencies]
            step = {"viewers": n, "fps_median": statistics.median(fps), "fps_min": min(fps),
                    "latency_ms_p95": percentile(lat, 95), "errors": sum(len(v.errors) for v in views)}
            out["steps"].append(step)
            print("  capacity: %(viewers)3d dragging viewers: median %(fps_median).1f fps, min %(fps_min).1f fps, "
                  "p95 drag-to-frame %(latency_ms_p95).0f ms, %(errors)d errors" % step)
            if step["fps_median"] < 20 or step["errors"]:
                break
            held = n
            n *= 2
        out["dragging_viewers_per_core_at_20fps"] = held
        out["frames_per_s_one_core_max"] = max(st["fps_median"] * st["viewers"] for st in out["steps"])
        # Viewers who watch and drag now and then: what each costs while connected.
        idle = args.idle_viewers

        async def connected():
            from websockets.asyncio.client import connect

            before = rss_kib(server.proc.pid)
            t0 = time.perf_counter()
            sockets = []
            for _ in range(idle):
                ws = await connect(server.ws_url + VIEW, compression=None, max_size=None, proxy=None)
                await ws.recv()  # hello
                sockets.append(ws)

            async def first_still(ws):
                while not isinstance(await ws.recv(), bytes):
                    pass

            await asyncio.gather(*(first_still(ws) for ws in sockets))
            served = time.perf_counter() - t0
            await asyncio.sleep(0.5)
            after = rss_kib(server.proc.pid)
            await asyncio.gather(*(ws.close() for ws in sockets))
            return served, (after - before) / idle

        served, per_viewer = asyncio.run(connected())
        out["idle_viewers"] = idle
        out["idle_viewers_first_frames_s"] = served
        out["rss_kib_per_connected_viewer"] = per_viewer
    out["pass"] = held > 0
    report("capacity: one core", {k: v for k, v in out.items() if k != "steps"})
    return out


PARTS = {"hostile": part_hostile, "attacks": part_attacks, "load": part_load, "soak": part_soak, "faults": part_faults,
         "scale": part_scale, "capacity": part_capacity}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--part", action="append", choices=list(PARTS), help="run only this part (repeatable)")
    parser.add_argument("--quick", action="store_true", help="short durations (minutes, not a quarter hour)")
    parser.add_argument("--clients", type=int, default=50, help="view clients of the load part (default 50)")
    parser.add_argument("--load-processes", type=int, default=2, help="load generator processes (scale part)")
    parser.add_argument("--max-viewers", type=int, default=128, help="capacity: stop the doubling here")
    parser.add_argument("--idle-viewers", type=int, default=200, help="capacity: connected viewers not dragging")
    parser.add_argument("--hostile-views", type=int, default=2,
                        help="hostile: key-pressing live views with a 16384x16384 viewport (default 2)")
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON")
    args = parser.parse_args(argv)
    # SIGTERM ends the bench like Ctrl-C: the servers it started are stopped on the way out.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    print("machine:", machine())
    results, ok = {}, True
    for name in args.part or list(PARTS):
        results[name] = PARTS[name](args)
        ok = ok and results[name].get("pass", False)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2, default=str))
    print("\nall passed" if ok else "\nSOME PART FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
