"""Serving a lecture: the class reaches the server on a LAN address, and follows it as video.

Everything runs inside a lecture hall's network namespace (tests/hall.py): the
server (``quatlab serve --lecture``), Chromium, and redis-server for rooms
across processes. Students open ``http://198.18.0.10:PORT`` -- not a secure
context, so no WebCodecs: the follower's page plays the room's H.264 through
Media Source Extensions, one of them phone-sized with touch. The presenter is
a page on ``http://127.0.0.1`` (its link must still name the LAN address) or,
where the drag must be steady, a protocol client on a socket opened inside.
"""

from __future__ import annotations

import json
import re
import threading
import time

import pytest

from quatlab import lan

from . import hall as hall_module
from .conftest import CHROMIUM_ARGS, chromium_path, eventually, need, skip_or_fail
from .test_video_ws import need_video
from .test_view_ws import Client

LAN = hall_module.ADDRESS
PORT = 8000
PHONE = {"viewport": {"width": 390, "height": 844}, "device_scale_factor": 3, "is_mobile": True, "has_touch": True}


@pytest.fixture(scope="module")
def hall():
    need("ip")
    why = hall_module.skip_reason()
    if why:
        skip_or_fail(why)
    with hall_module.Hall() as h:
        yield h


@pytest.fixture(scope="module")
def lecture(hall):
    with hall.serve("--lecture", port=PORT) as server:
        yield server


@pytest.fixture(scope="module")
def hall_browser(hall, playwright):
    b = playwright.chromium.launch(executable_path=hall.chromium(chromium_path()), args=CHROMIUM_ARGS)
    yield b
    b.close()


class Student:
    """A page in its own browser context (a laptop or a phone of its own); console errors fail."""

    def __init__(self, browser, **context):
        self.context = browser.new_context(**({"viewport": {"width": 1000, "height": 700}} | context))
        self.page = self.context.new_page()
        self.problems: list[str] = []
        self.page.on("console", lambda m: self.problems.append(f"{m.type}: {m.text}")
                     if m.type in ("error", "warning") else None)
        self.page.on("pageerror", lambda e: self.problems.append(f"pageerror: {e}"))

    def stats(self, expr="window.__viewStats"):
        return self.page.evaluate(f"() => JSON.parse(JSON.stringify({expr}))")

    def close(self):
        self.context.close()
        # None at all: not even Chromium's "Cross-Origin-Opener-Policy header has been ignored"
        # (server/security.py sends it only on https or localhost).
        assert not self.problems, "console errors/warnings: " + "; ".join(self.problems)


def presenter_client(hall, server):
    """A protocol presenter on a socket inside the hall, showing its first still: (client, room)."""
    p = Client(server.ws_url, packed=True, sock=hall.connect(server.port))  # a frame: one message
    p.send(type="viewport", width=640, height=480)
    p.until(lambda r, i: r["type"] == "state" and i is not None)
    p.send(type="present")
    return p, p.until(lambda r, i: r["type"] == "presenting")[0]


def drag_for(p, seconds, step=3, window=8):
    """Drag at 60 Hz for ``seconds`` with the page's flow control (docs/view-protocol.md: at most
    ``window`` drags unanswered), so the server sees one movement however slow its replies."""
    end = time.monotonic() + seconds
    x, direction, acked, ident = 200, 1, 0, 0
    while time.monotonic() < end:
        if not 100 < x < 540:
            direction = -direction
        if ident - acked < window:
            ident = p.send(type="drag", button="left", **{"from": [x, 240], "to": [x + direction * step, 238]})
            x += direction * step
        due = time.monotonic() + 1 / 60
        while (left := due - time.monotonic()) > 0 or ident - acked >= window:
            try:
                reply, _ = p.read(timeout=max(left, 0.001) if ident - acked < window else 10)
            except TimeoutError:
                break
            acked = max(acked, reply.get("input") or 0)
    p.state_for(ident, timeout=30)
    return ident


def wait_followers(p, n, timeout=30):
    return p.until(lambda r, i: r["type"] == "presenting" and r["followers"] == n, timeout)[0]


def follow(student, url, room):
    student.page.goto(f"{url}/?follow={room}")
    student.page.wait_for_function("() => window.__viewStats && window.__viewStats.stills >= 1", timeout=60000)


# ------------------------------------------------------------------ addresses


def test_a_local_server_names_no_address_and_a_wildcard_names_the_interfaces():
    assert lan.addresses("127.0.0.1", 8000) == [] and lan.addresses("::1", 8000) == []
    assert lan.addresses("192.0.2.7", 80) == ["http://192.0.2.7:80"]
    assert lan.addresses("2001:db8::7", 80) == ["http://[2001:db8::7]:80"]
    for url in lan.addresses("0.0.0.0", 8000):
        assert not url.startswith("http://127.")


def test_the_lecture_server_prints_and_serves_the_halls_address(hall, lecture):
    assert f"http://{LAN}:{PORT}/" in lecture.output()  # the URL, and its QR code in the terminal
    assert "█" in lecture.output() or "▀" in lecture.output()
    status, body = hall.get_json(PORT, "/api/v1/view/addresses")
    assert status == 200 and body == {"listening": "0.0.0.0", "addresses": [f"http://{LAN}:{PORT}"]}
    # The terminal keeps its QR code on screen: no line per request or per connection.
    for _ in range(20):
        hall.get_json(PORT, "/api/v1/version")
    assert "GET /api/v1" not in lecture.output() and "connection open" not in lecture.output()


def test_the_qr_code_takes_only_an_address_the_server_has(hall, lecture):
    p, presenting = presenter_client(hall, lecture)
    room = presenting["room"]
    status, svg = hall.get(PORT, f"/api/v1/view/rooms/{room}/qr.svg?at=http://{LAN}:{PORT}")
    assert status == 200 and b"<svg" in svg and f"http://{LAN}:{PORT}/?follow={room}".encode() in svg
    for bad in ("http://evil.example", "javascript:alert(1)", "x" * 2000):
        status, body = hall.get(PORT, f"/api/v1/view/rooms/{room}/qr.svg?at={bad}")
        assert status == 422 and json.loads(body)["detail"][0]["type"] == "unknown_address"
    # No Host header makes the link: without ?at= it is the hall's address too.
    with hall.connect(PORT) as s:
        s.sendall(f"GET /api/v1/view/rooms/{room}/qr.svg HTTP/1.1\r\nHost: evil.example\r\n"
                  "Connection: close\r\n\r\n".encode())
        data = b""
        while chunk := s.recv(65536):
            data += chunk
    svg = data.partition(b"\r\n\r\n")[2]
    assert b"evil.example" not in svg and f"http://{LAN}:{PORT}/?follow=".encode() in svg
    p.close()


def test_the_presenter_on_localhost_gets_a_link_the_class_can_open(hall_browser, lecture):
    presenter = Student(hall_browser)
    page = presenter.page
    page.goto(f"http://127.0.0.1:{PORT}/")  # the instructor's own laptop: a secure context
    page.wait_for_function("() => window.__viewStats && window.__viewStats.stills >= 1")
    page.click('[data-testid="present"]')
    page.wait_for_function("() => (document.querySelector('[data-testid=\"follow-link\"]').href || '')"
                           ".includes('?follow=')")
    link = page.get_attribute('[data-testid="follow-link"]', "href")
    assert re.fullmatch(rf"http://{re.escape(LAN)}:{PORT}/\?follow=[A-Za-z0-9_-]{{16}}", link), link
    page.wait_for_function("() => { const q = document.querySelector('[data-testid=\"qr\"]');"
                           " return q.complete && q.naturalWidth > 100; }")
    assert page.get_attribute('[data-testid="qr"]', "src").endswith(f"?at=http%3A%2F%2F{LAN}%3A{PORT}")
    assert page.is_hidden('[data-testid="follow-reach"]')
    presenter.close()


def test_a_server_on_loopback_only_says_so_plainly(hall, hall_browser):
    with hall.serve("--host", "127.0.0.1", port=PORT + 1, host="127.0.0.1"):
        presenter = Student(hall_browser)
        page = presenter.page
        page.goto(f"http://127.0.0.1:{PORT + 1}/")
        page.wait_for_function("() => window.__viewStats && window.__viewStats.stills >= 1")
        page.click('[data-testid="present"]')
        page.wait_for_selector('[data-testid="follow-reach"]:not([hidden])')
        assert "make lecture" in page.text_content('[data-testid="follow-reach"]')
        assert page.get_attribute('[data-testid="follow-link"]', "href").startswith(f"http://127.0.0.1:{PORT + 1}/")
        presenter.close()


# ------------------------------------------------------------------ following on the LAN


def test_followers_on_the_lan_play_the_drag_as_video_a_phone_too(hall, lecture, hall_browser):
    need_video()
    p, presenting = presenter_client(hall, lecture)
    room = presenting["room"]
    laptop, phone = Student(hall_browser), Student(hall_browser, **PHONE)
    for s in (laptop, phone):
        follow(s, lecture.url, room)
        # Plain http on a LAN address: no secure context, no WebCodecs; MSE plays the video.
        assert s.page.evaluate("() => [isSecureContext, typeof VideoDecoder]") == [False, "undefined"]
    assert phone.page.evaluate("() => [innerWidth, matchMedia('(pointer: coarse)').matches]") == [390, True]
    # On the instructor's own machine (localhost: a secure context) the page decodes with WebCodecs.
    local = Student(hall_browser)
    follow(local, f"http://127.0.0.1:{PORT}", room)
    wait_followers(p, 3)
    before = [s.stats("window.__viewStats.video") for s in (laptop, phone)]
    local_before = local.stats("window.__viewStats.video")
    drag_for(p, 4.0)
    eventually(lambda: local.stats("window.__viewStats.video")["frames"] >= local_before["frames"] + 3,
               "the localhost follower shows video frames", timeout=30)
    assert local.stats("window.__viewStats.video")["mode"] == "webcodecs"
    local.close()
    # How many frames a loaded 2-core machine makes is bench/follow.py's; here: they come, they play.
    for s, b in zip((laptop, phone), before):
        eventually(lambda: s.stats("window.__viewStats.video")["received"] >= b["received"] + 5
                   and s.stats("window.__viewStats.video")["frames"] >= b["frames"] + 3,
                   "the follower shows the video frames", timeout=30)
        v = s.stats("window.__viewStats.video")
        assert v["mode"] == "mse" and v["keyframes"] >= 1 and v["errors"] == 0, v
        assert s.page.evaluate("() => document.querySelector('video.view-video').getVideoPlaybackQuality()"
                               ".totalVideoFrames") >= 3  # Chromium's own count of frames it decoded
    # After the drag, the still: lossless PNG on the canvas, the video hidden.
    for s in (laptop, phone):
        s.page.wait_for_function("() => window.__view.reply.image && window.__view.reply.image.still"
                                 " && getComputedStyle(document.querySelector('.view-video')).opacity === '0'",
                                 timeout=30000)
    laptop.close(), phone.close()
    p.close()


def test_a_page_that_decodes_no_video_gets_jpeg_frames(hall, lecture, hall_browser):
    p, presenting = presenter_client(hall, lecture)
    old = Student(hall_browser)
    # A browser without Media Source Extensions (and so without WebCodecs on http).
    old.page.add_init_script("delete window.MediaSource; delete window.ManagedMediaSource;")
    follow(old, lecture.url, presenting["room"])
    wait_followers(p, 1)
    frames = old.stats()["frames"]
    drag_for(p, 1.5)
    eventually(lambda: old.stats()["frames"] > frames + 10, "JPEG frames reach the follower", timeout=30)
    assert old.page.evaluate("() => document.querySelector('.view-video')") is None
    assert old.stats()["video"] is None
    old.close()
    p.close()


def test_a_follower_joining_mid_drag_and_a_presenter_reconnecting(hall, lecture, hall_browser):
    need_video()
    p, presenting = presenter_client(hall, lecture)
    room, key = presenting["room"], presenting["key"]
    first = Student(hall_browser)
    follow(first, lecture.url, room)
    wait_followers(p, 1)
    stop = threading.Event()

    def keep_dragging():  # until the late follower has its video (a page loads slowly on a loaded machine)
        deadline = time.monotonic() + 90
        while not stop.is_set() and time.monotonic() < deadline:
            drag_for(p, 0.5)

    dragging = threading.Thread(target=keep_dragging)
    dragging.start()
    try:
        time.sleep(1.0)
        late = Student(hall_browser, **PHONE)
        late.page.goto(f"{lecture.url}/?follow={room}")  # mid-drag: a picture at once, then video from a keyframe
        late.page.wait_for_function("() => window.__viewStats && window.__viewStats.video"
                                    " && window.__viewStats.video.frames >= 3", timeout=80000)
        v = late.stats("window.__viewStats.video")
        assert v["keyframes"] >= 1 and v["errors"] == 0, v
    finally:
        stop.set()
        dragging.join()
    # The presenter's connection drops; a new one resumes the room with its key.
    p.ws.close()
    p2 = Client(lecture.ws_url, packed=True, sock=hall.connect(lecture.port))
    p2.send(type="viewport", width=640, height=480)
    p2.until(lambda r, i: r["type"] == "state" and i is not None)
    p2.send(type="present", room=room, key=key)
    assert p2.until(lambda r, i: r["type"] == "presenting")[0]["room"] == room
    shown = [s.stats("window.__viewStats.video")["frames"] for s in (first, late)]
    drag_for(p2, 3.0)
    for s, n in zip((first, late), shown):
        eventually(lambda: s.stats("window.__viewStats.video")["frames"] >= n + 3,
                   "video flows again after the presenter is back", timeout=30)
    first.close(), late.close()
    p2.close()


def test_rooms_across_processes_through_redis_in_the_hall(hall, hall_browser):
    need_video()
    need("redis")
    redis_port = 6390
    redis = hall.popen(["redis-server", "--port", str(redis_port), "--bind", "127.0.0.1", "--save", "",
                        "--appendonly", "no", "--loglevel", "warning"])
    try:
        url = f"redis://127.0.0.1:{redis_port}/0"
        with hall.serve("--lecture", "--broadcast", url, port=PORT + 2) as a, \
                hall.serve("--lecture", "--broadcast", url, port=PORT + 3) as b:
            p, presenting = presenter_client(hall, a)
            student = Student(hall_browser)
            follow(student, b.url, presenting["room"])  # another process than the presenter's
            wait_followers(p, 1)
            frames = student.stats("window.__viewStats.video")["frames"]
            drag_for(p, 3.0)
            eventually(lambda: student.stats("window.__viewStats.video")["frames"] >= frames + 3,
                       "video crosses processes through Redis", timeout=30)
            student.close()
            p.close()
    finally:
        redis.terminate()
        redis.wait(timeout=10)
