"""Presenting and following (docs/presenting.md), spoken by plain WebSocket clients.

Real uvicorn servers and, for rooms shared across processes, a real
``redis-server`` on a free port (``bench._common.RedisServer``): a presenter
on one process, followers on another, and ``quatlab serve --workers 2
--broadcast redis://...`` itself.
"""

from __future__ import annotations

import io
import json
import os
import signal
import socket
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import pytest
import segno
from websockets.exceptions import ConnectionClosed

from bench._common import RedisServer, free_port
from quat_core import scene
from quatlab.settings import Settings
from quatlab.view import rooms as rooms_module
from quatlab.view.broker import Mailbox, Post, check_url
from quatlab.view.rooms import ROOM_PATTERN, key_digest, key_matches, new_key, new_room

from .conftest import LiveServer, need
from .test_view_ws import Client, open_ws

W, H = 320, 240
DRAG = {"button": "left", "from": [150, 120], "to": [170, 110]}


class Follower(Client):
    """A client of ``/api/v1/view?follow=ROOM``."""

    def __init__(self, url, room, packed=False, **kw):
        self.packed = packed
        self.ws = open_ws(f"{url}/api/v1/view?follow={room}" + ("&frames=packed" if packed else ""),
                          compression=None, **kw)
        self.next_id = 1
        self.hello = json.loads(self.ws.recv(timeout=10))

    def frame(self, pred=lambda r: True, timeout=10):
        return self.until(lambda r, i: r["type"] == "state" and i is not None and pred(r), timeout)


def present(url, viewport=(W, H)):
    """A presenter showing its first still: (client, presenting message)."""
    p = Client(url)
    p.send(type="viewport", width=viewport[0], height=viewport[1])
    p.until(lambda r, i: r["type"] == "state" and i is not None)
    p.send(type="present")
    return p, p.until(lambda r, i: r["type"] == "presenting")[0]


def followers_now(p, n, timeout=10):
    """Read the presenter's replies until a presenting message says ``n`` follow."""
    return p.until(lambda r, i: r["type"] == "presenting" and r["followers"] == n, timeout)[0]


def redis_server():
    need("redis")
    return RedisServer()


# ------------------------------------------------------------------ pure parts


def test_room_ids_are_url_safe_and_carry_at_least_64_random_bits():
    ids = {new_room() for _ in range(2000)}
    assert len(ids) == 2000
    for room in ids:
        assert ROOM_PATTERN.fullmatch(room)  # 16 characters of [A-Za-z0-9_-]: 96 bits
    assert rooms_module.ROOM_BYTES * 8 >= 64
    assert len(set("".join(ids))) > 60  # the whole alphabet is used, not a counter


def test_a_key_opens_only_its_own_room():
    key = new_key()
    digest = key_digest(key)
    assert key not in digest and key_matches(digest, key)
    assert not key_matches(digest, new_key())
    assert not key_matches(digest, key[:-1] + ("A" if key[-1] != "A" else "B"))


def test_a_mailbox_keeps_only_the_newest_frame():
    import asyncio

    async def scenario():
        box = Mailbox()
        for i in range(100):
            box.offer(Post("frame", f"f{i}", b"x"))
        box.offer(Post("note", "n1"))
        box.offer(Post("error", "e1"))
        box.offer(Post("left", "gone"))
        first = await box.next()
        assert [p.text for p in first] == ["f99", "n1", "e1", "gone"]
        box.offer(Post("left", "gone"))
        box.offer(Post("frame", "back", b"y"))  # the presenter is back: "left" no longer holds
        assert [p.text for p in await box.next()] == ["back"]
        assert box.latest.text == "back"
        box.close()
        assert await box.next() is None

    # Its own thread: a browser test in this process may hold this thread's event loop.
    with ThreadPoolExecutor(1) as pool:
        pool.submit(asyncio.run, scenario()).result()


def test_the_broadcast_setting_names_a_redis_server_or_nothing():
    assert check_url("") == "" and check_url("redis://127.0.0.1:6379/0")
    with pytest.raises(ValueError, match="broadcast"):
        Settings(broadcast="http://127.0.0.1:6379")


# ------------------------------------------------------------------ one process


def test_presenting_gives_a_room_and_a_key(live_server):
    p, reply = present(live_server.ws_url)
    with p.ws:
        assert ROOM_PATTERN.fullmatch(reply["room"]) and len(reply["key"]) >= 32
        assert reply["followers"] == 0
        p.send(type="present")  # again: the same room
        again = p.until(lambda r, i: r["type"] == "presenting")[0]
        assert (again["room"], again["key"]) == (reply["room"], reply["key"])


def test_followers_receive_the_presenters_frames_byte_for_byte(live_server):
    p, reply = present(live_server.ws_url)
    room = reply["room"]
    with p.ws:
        # One follower with the split framing, one with packed frames: the same frames.
        f1, f2 = Follower(live_server.ws_url, room), Follower(live_server.ws_url, room, packed=True)
        assert f1.hello["type"] == "hello" and f1.hello["following"] == room
        assert (f1.hello["frames"], f2.hello["frames"]) == ("split", "packed")
        # First the room's current picture, at the presenter's size.
        first, image = f1.frame()
        assert first["image"]["still"] and (first["image"]["width"], first["image"]["height"]) == (W, H)
        followers_now(p, 2)
        ident = p.send(type="drag", **DRAG)
        mine = p.until(lambda r, i: r["type"] == "state" and i is not None and r["input"] == ident)
        for f in (f1, f2):
            theirs = f.frame(lambda r: r["input"] == ident)
            assert theirs[0] == mine[0] and theirs[1] == mine[1]  # the same reply, the same bytes
        expected = scene.drag(scene.default_state(), W, H, "left", DRAG["from"], DRAG["to"]).state
        assert scene.state_from_dict(mine[0]["state"]) == expected
        f1.ws.close()
        followers_now(p, 1)
        f2.ws.close()
        followers_now(p, 0)


def test_a_frame_is_rendered_once_however_many_follow(live_server):
    renderer = live_server.server.config.app.state.renderer
    p, reply = present(live_server.ws_url)
    with p.ws:
        followers = [Follower(live_server.ws_url, reply["room"]) for _ in range(8)]
        followers_now(p, 8)
        for f in followers:
            f.frame()
        before = renderer.frames_rendered
        ident = None
        for k in range(10):
            ident = p.send(type="drag", button="left", **{"from": [100 + 5 * k, 100], "to": [105 + 5 * k, 100]})
        p.send(type="up")
        p.until(lambda r, i: r["type"] == "state" and i is not None and r["image"]["still"] and r["input"] > ident)
        presenter_frames = renderer.frames_rendered - before
        for f in followers:
            f.frame(lambda r: r["image"]["still"] and r["input"] > ident)
            f.ws.close()
        # Only the presenter's frames were drawn (other tests may render meanwhile; not 8x as many).
        assert presenter_frames <= 12


def test_a_followers_input_is_refused_and_changes_nothing(live_server):
    p, reply = present(live_server.ws_url)
    with p.ws:
        f = Follower(live_server.ws_url, reply["room"])
        first, _ = f.frame()
        for message in ({"type": "down", "button": "left", "at": [1, 1]}, {"type": "drag", **DRAG},
                        {"type": "up"}, {"type": "key", "key": "v"}, {"type": "reset"},
                        {"type": "state", "state": scene.state_to_dict(scene.default_state())},
                        {"type": "viewport", "width": 100, "height": 100}, {"type": "present"}):
            ident = f.send(**message)
            error = f.until(lambda r, i: r["type"] == "error")[0]
            assert error["error"]["type"] == "following" and error["input"] == ident
            assert "detach" in error["error"]["msg"]
        f.ws.send("not json")
        assert f.until(lambda r, i: r["type"] == "error")[0]["error"]["type"] == "invalid_json"
        # The presenter's view did not move.
        p.send(type="still")
        p.send(type="key", key="a")
        state = p.until(lambda r, i: r["type"] == "state")[0]["state"]
        assert state["sky"] == first["state"]["sky"] and state["cube1"] == first["state"]["cube1"]
        f.ws.close()


def test_detach_gives_an_own_view_starting_from_the_rooms_state(live_server):
    p, reply = present(live_server.ws_url)
    with p.ws:
        ident = p.send(type="drag", **DRAG)
        p.send(type="up")
        room_state = p.until(lambda r, i: r["type"] == "state" and i is not None and r["image"]["still"])[0]["state"]
        f = Follower(live_server.ws_url, reply["room"])
        assert f.frame()[0]["state"] == room_state
        followers_now(p, 1)
        f.send(type="detach")
        hello = f.until(lambda r, i: r["type"] == "hello")[0]
        assert "following" not in hello
        followers_now(p, 0)
        f.send(type="viewport", width=200, height=150)
        own = f.frame()[0]
        assert own["state"] == room_state and own["image"]["width"] == 200
        # Its drags move its own scene only.
        mine = f.send(type="drag", **DRAG)
        moved = f.frame(lambda r: r["input"] == mine)[0]["state"]
        assert moved != room_state
        p.send(type="still")
        p.send(type="key", key="a")
        assert p.until(lambda r, i: r["type"] == "state")[0]["state"]["cube1"] == room_state["cube1"]
        f.ws.close()


def test_an_unknown_room_is_an_error_then_a_close_with_a_reason(live_server):
    for room in ("AAAAAAAAAAAAAAAA", "nope", "x" * 5000, "../../etc"):
        ws = open_ws(f"{live_server.ws_url}/api/v1/view?follow={room}")
        assert json.loads(ws.recv(timeout=10))["type"] == "hello"
        error = json.loads(ws.recv(timeout=10))
        assert error["type"] == "error" and error["error"]["type"] == "unknown_room"
        with pytest.raises(ConnectionClosed) as closed:
            ws.recv(timeout=10)
        assert closed.value.rcvd.code == 4404 and "no room" in closed.value.rcvd.reason


def test_the_presenter_leaves_and_resumes_with_its_key(live_server):
    p, reply = present(live_server.ws_url)
    room, key = reply["room"], reply["key"]
    f = Follower(live_server.ws_url, room)
    last, last_image = f.frame()
    followers_now(p, 1)
    p.ws.close()
    assert f.until(lambda r, i: r["type"] == "presenter_left")[0] == {"type": "presenter_left"}
    # A follower joining now gets the last picture and the news.
    late = Follower(live_server.ws_url, room)
    assert late.frame()[1] == last_image
    assert late.until(lambda r, i: r["type"] == "presenter_left")
    # A wrong key does not open it; the right one does, and frames flow again.
    q = Client(live_server.ws_url)
    q.send(type="viewport", width=W, height=H)
    q.send(type="present", room=room, key=new_key())
    assert q.until(lambda r, i: r["type"] == "error")[0]["error"]["type"] == "wrong_key"
    # A refused resume leaves a presenter's own room alone.
    other, other_reply = present(live_server.ws_url)
    other.send(type="present", room=room, key=new_key())
    assert other.until(lambda r, i: r["type"] == "error")[0]["error"]["type"] == "wrong_key"
    other.send(type="present")
    assert other.until(lambda r, i: r["type"] == "presenting")[0]["room"] == other_reply["room"]
    other.ws.close()
    q.send(type="present", room="AAAAAAAAAAAAAAAA", key=key)
    assert q.until(lambda r, i: r["type"] == "error")[0]["error"]["type"] == "unknown_room"
    q.send(type="present", room=room, key=key)
    resumed = q.until(lambda r, i: r["type"] == "presenting")[0]
    assert (resumed["room"], resumed["key"], resumed["followers"]) == (room, key, 2)
    ident = q.send(type="drag", **DRAG)
    for follower in (f, late):
        assert follower.frame(lambda r: r["input"] == ident)
        follower.ws.close()
    q.ws.close()


def test_a_second_connection_with_the_key_takes_the_room_over(live_server):
    p, reply = present(live_server.ws_url)
    q = Client(live_server.ws_url)
    q.send(type="viewport", width=W, height=H)
    q.send(type="present", room=reply["room"], key=reply["key"])
    q.until(lambda r, i: r["type"] == "presenting")
    assert p.until(lambda r, i: r["type"] == "error")[0]["error"]["type"] == "taken_over"
    f = Follower(live_server.ws_url, reply["room"])
    f.frame()
    p.send(type="drag", **DRAG)  # the old presenter's drags no longer reach the room
    ident = q.send(type="drag", **{**DRAG, "to": [100, 50]})
    got = f.frame(lambda r: r["input"] == ident)[0]
    assert scene.state_from_dict(got["state"]) == scene.drag(
        scene.default_state(), W, H, "left", DRAG["from"], [100, 50]).state
    for c in (p, q, f):
        c.ws.close()


def test_detach_on_an_ordinary_view_is_refused(live_server):
    c = Client(live_server.ws_url)
    ident = c.send(type="detach")
    error = c.until(lambda r, i: r["type"] == "error")[0]
    assert error["error"]["type"] == "not_following" and error["input"] == ident
    c.send(type="present", room="x")  # a key is needed too
    assert c.until(lambda r, i: r["type"] == "error")[0]["error"]["type"] == "bad_message"
    c.ws.close()


def test_presenters_per_process_are_bounded(monkeypatch, live_server):
    monkeypatch.setattr(rooms_module, "MAX_ROOMS", len(live_server.server.config.app.state.rooms.hubs) + 1)
    p, _ = present(live_server.ws_url)
    q = Client(live_server.ws_url)
    q.send(type="present")
    assert q.until(lambda r, i: r["type"] == "error")[0]["error"]["type"] == "rooms_full"
    p.ws.close()
    q.ws.close()


def test_followers_per_room_are_bounded(monkeypatch, live_server):
    monkeypatch.setattr(rooms_module, "MAX_FOLLOWERS", 1)
    p, reply = present(live_server.ws_url)
    first = Follower(live_server.ws_url, reply["room"])
    second = Follower(live_server.ws_url, reply["room"])
    assert second.until(lambda r, i: r["type"] == "error")[0]["error"]["type"] == "room_full"
    with pytest.raises(ConnectionClosed) as closed:
        second.read()
    assert closed.value.rcvd.code == 1013
    followers_now(p, 1)  # the refused one is not counted
    first.frame()
    for c in (first, p):
        c.ws.close()


def test_a_slow_follower_slows_nobody_and_gets_no_backlog(live_server):
    p, reply = present(live_server.ws_url)
    room = reply["room"]
    # A follower that never reads, with the smallest receive buffer the kernel allows.
    slow = socket.create_connection(("127.0.0.1", live_server.port))
    slow.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    slow.sendall((f"GET /api/v1/view?follow={room} HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\n"
                  "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                  "Sec-WebSocket-Version: 13\r\n\r\n").encode())
    fast = Follower(live_server.ws_url, room)
    fast.frame()
    followers_now(p, 2)
    sent = []
    started = time.monotonic()
    for k in range(60):
        sent.append(p.send(type="drag", button="left", **{"from": [100 + k, 100], "to": [101 + k, 100]}))
        p.until(lambda r, i: r["type"] == "state" and i is not None and r["input"] == sent[-1])
    presenter_s = time.monotonic() - started
    got = 0
    while True:
        reply, _ = fast.frame()
        got += 1
        if reply["input"] == sent[-1]:
            break
    assert got >= 30, f"the reading follower got only {got} of 60 frames"
    assert presenter_s < 30
    # The slow follower's mailbox holds at most the newest frame: no backlog.
    hub = live_server.server.config.app.state.rooms.hubs[room]
    assert all(len(box.posts) <= 2 for box in hub.mailboxes)
    slow.close()
    fast.ws.close()
    p.ws.close()


def test_a_class_that_vanishes_at_once_costs_a_line_of_log_not_a_line_each(live_server, caplog):
    """A hall's Wi-Fi blips: 40 followers gone without a close frame. The log says so once a
    second with a count (a line each filled a 64 kB pipe nobody read, and blocked the server)."""
    import struct

    p, reply = present(live_server.ws_url)
    upgrade = (f"GET /api/v1/view?follow={reply['room']} HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\n"
               "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
               "Sec-WebSocket-Version: 13\r\n\r\n").encode()
    socks = []
    for _ in range(40):
        s = socket.create_connection(("127.0.0.1", live_server.port))
        s.sendall(upgrade)
        socks.append(s)
    followers_now(p, 40, timeout=30)
    time.sleep(1.1)  # an earlier test's dropped line is more than a second old
    with caplog.at_level("WARNING", logger="quatlab.view"):
        for s in socks:  # a reset, no close frame
            s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
            s.close()
        followers_now(p, 0, timeout=30)
    dropped = [r for r in caplog.records if "dropped" in r.getMessage()]
    assert 1 <= len(dropped) <= 3, [r.getMessage() for r in dropped]
    assert "since the last such line" in dropped[0].getMessage()
    p.ws.close()


# ------------------------------------------------------------------ QR code


def test_the_follow_link_as_a_qr_code(live_server):
    import httpx

    p, reply = present(live_server.ws_url)
    room = reply["room"]
    r = httpx.get(f"{live_server.url}/api/v1/view/rooms/{room}/qr.svg")
    assert r.status_code == 200 and r.headers["content-type"].startswith("image/svg+xml")
    link = f"{live_server.url}/?follow={room}"
    expected = io.BytesIO()
    segno.make(link, error="m").save(expected, kind="svg", scale=4, border=4, xmldecl=False,
                                     title=f"QuatLab: follow {link}")
    assert r.text == expected.getvalue().decode() and 'xmlns="http://www.w3.org/2000/svg"' in r.text
    assert r.headers.get("cache-control")
    for bad in ("AAAAAAAAAAAAAAAA", "nope"):
        missing = httpx.get(f"{live_server.url}/api/v1/view/rooms/{bad}/qr.svg")
        assert missing.status_code == 404 and missing.json()["detail"][0]["type"] == "unknown_room"
    p.ws.close()


# ------------------------------------------------------------------ across processes


def test_rooms_shared_through_redis_between_two_servers():
    with redis_server() as redis, LiveServer(Settings(broadcast=redis.url)) as a, \
            LiveServer(Settings(broadcast=redis.url)) as b:
        p, reply = present(a.ws_url)
        room = reply["room"]
        f = Follower(b.ws_url, room)  # on the other process
        first, image = f.frame()
        assert first["image"]["still"] and image.startswith(b"\x89PNG")
        followers_now(p, 1)
        near = Follower(a.ws_url, room)
        followers_now(p, 2)
        ident = p.send(type="drag", **DRAG)
        mine = p.until(lambda r, i: r["type"] == "state" and i is not None and r["input"] == ident)
        assert f.frame(lambda r: r["input"] == ident) == mine
        assert near.frame(lambda r: r["input"] == ident) == mine
        f.send(type="key", key="v")
        assert f.until(lambda r, i: r["type"] == "error")[0]["error"]["type"] == "following"
        # The presenter leaves; a follower on the other process hears it; the
        # presenter comes back through the *other* process with its key.
        p.ws.close()
        assert f.until(lambda r, i: r["type"] == "presenter_left")
        q = Client(b.ws_url)
        q.send(type="viewport", width=W, height=H)
        q.send(type="present", room=room, key=reply["key"])
        assert q.until(lambda r, i: r["type"] == "presenting")[0]["followers"] == 2
        again = q.send(type="drag", **DRAG)
        assert f.frame(lambda r: r["input"] == again) and near.frame(lambda r: r["input"] == again)
        # Detach on process b starts from the room's state.
        f.send(type="detach")
        f.until(lambda r, i: r["type"] == "hello")
        assert followers_now(q, 1)
        for c in (q, f, near):
            c.ws.close()


def test_redis_going_away_is_an_error_message_never_a_1011():
    with redis_server() as redis, LiveServer(Settings(broadcast=redis.url)) as server:
        p, reply = present(server.ws_url)
        redis.proc.kill()
        redis.proc.wait()
        # The presenter's own view goes on; its frames simply reach no other process.
        ident = p.send(type="drag", **DRAG)
        assert p.until(lambda r, i: r["type"] == "state" and i is not None and r["input"] == ident)
        p.send(type="present", room="AAAAAAAAAAAAAAAA", key=new_key())  # Redis is asked: down
        assert p.until(lambda r, i: r["type"] == "error")[0]["error"]["type"] == "unavailable"
        f = Follower(server.ws_url, reply["room"])
        assert f.until(lambda r, i: r["type"] == "error")[0]["error"]["type"] == "unavailable"
        with pytest.raises(ConnectionClosed) as closed:
            f.read()
        assert closed.value.rcvd.code == 1013
        p.ws.close()


def test_quatlab_serve_with_two_workers_and_redis(tmp_path):
    need("redis")
    with redis_server() as redis:
        port = free_port()
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [os.getcwd(), os.environ.get("PYTHONPATH")]))}
        log = open(tmp_path / "serve.log", "wb")
        # Its own process group: the workers go with it, whatever happens (no orphan holds a port).
        proc = subprocess.Popen([sys.executable, "-m", "quatlab.cli", "serve", "--port", str(port), "--workers", "2",
                                 "--broadcast", redis.url], stdout=log, stderr=log, env=env, start_new_session=True)
        try:
            deadline = time.monotonic() + 90
            while True:
                try:
                    socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
                    break
                except OSError:
                    assert proc.poll() is None, "quatlab serve ended: " + (tmp_path / "serve.log").read_text()[-2000:]
                    assert time.monotonic() < deadline, "quatlab serve did not listen in 90 s"
                    time.sleep(0.2)
            url = f"ws://127.0.0.1:{port}"
            time.sleep(1.0)  # both workers up
            p, reply = present(url)
            followers = [Follower(url, reply["room"]) for _ in range(8)]
            followers_now(p, 8, timeout=30)
            ident = p.send(type="drag", **DRAG)
            mine = p.until(lambda r, i: r["type"] == "state" and i is not None and r["input"] == ident, timeout=30)
            for f in followers:
                assert f.frame(lambda r: r["input"] == ident, timeout=30) == mine
                f.ws.close()
            p.ws.close()
        finally:
            for sig in (signal.SIGTERM, signal.SIGKILL):
                try:
                    os.killpg(proc.pid, sig)
                    proc.wait(timeout=30)
                    break
                except ProcessLookupError:  # the group is gone already
                    break
                except subprocess.TimeoutExpired:
                    continue
            log.close()


def test_serve_refuses_a_broadcast_url_it_cannot_use():
    out = subprocess.run([sys.executable, "-m", "quatlab.cli", "serve", "--broadcast", "http://x"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode != 0 and "broadcast must be" in out.stderr and "Traceback" not in out.stderr
