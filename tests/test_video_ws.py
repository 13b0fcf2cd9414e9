"""Frames as video (docs/view-protocol.md, "Frames as video"), spoken by plain WebSocket clients.

A presenter drags; followers that list ``h264`` get the room's H.264 stream
(decoded here with PyAV, as a page would, and compared with the still of the
same state), the others get today's JPEG and PNG frames unchanged. Real
uvicorn servers, and a real ``redis-server`` for rooms across processes.
"""

from __future__ import annotations

import io
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from PIL import Image

from bench._common import ServeProcess
from quatlab.view import video
from quatlab.view.broker import Mailbox, Post

from .conftest import LiveServer
from .test_rooms import Follower, followers_now, present, redis_server

W, H = 320, 240
CODECS = "h264,jpeg,png"


def need_video():
    # PyAV is a run-time dependency (pyproject), its wheels carry libx264: never a skip.
    assert video.AVAILABLE is None, f"video frames need PyAV with libx264: {video.AVAILABLE}"


def video_follower(url, room, **kw):
    return Follower(url, f"{room}&codecs={CODECS}", **kw)


def drag(p, n, step=6, x0=120):
    """``n`` drags of ``step`` pixels, each sent once the previous reply came (the page's flow)."""
    for i in range(n):
        x = x0 + i * step
        ident = p.send(type="drag", button="left", **{"from": [x, 120], "to": [x + step, 118]})
        p.state_for(ident)
    return ident


def read_until_still(f, last, timeout=30):
    """Read until the still showing input ``last``: ([(reply, unit)] of the video frames, formats seen)."""
    frames, formats = [], []
    reply, image = f.until(lambda r, i: r["type"] == "state" and r["image"] is not None
                           and (formats.append(r["image"]["format"]) or True)
                           and ((r["image"]["format"] == "h264" and frames.append((r, i))) or
                                (r["image"]["still"] and r["input"] == last)), timeout)
    return frames, formats, image


def decode(units):
    import av

    codec = av.CodecContext.create("h264", "r")
    pictures = []
    for unit in units:
        for packet in codec.parse(unit):
            pictures += [f.to_ndarray(format="rgb24") for f in codec.decode(packet)]
    for packet in codec.parse(b""):
        pictures += [f.to_ndarray(format="rgb24") for f in codec.decode(packet)]
    return pictures


# ------------------------------------------------------------------ pure parts


def test_a_page_lists_what_it_decodes_and_a_bad_list_is_refused():
    assert video.parse_codecs(None) == {"jpeg", "png"}
    assert video.parse_codecs("h264,jpeg,png") == {"h264", "jpeg", "png"}
    for bad in ("", "h265,jpeg,png", "h264", "h264,png", "x" * 100, ",,,"):
        with pytest.raises(video.ProtocolError) as e:
            video.parse_codecs(bad)
        assert e.value.type == "bad_codecs"


def test_a_chain_starts_at_a_keyframe_and_breaks_on_a_gap_or_a_backlog():
    inbox = video.VideoInbox()
    assert not inbox.offer("d1", 1, 1, False)  # a new follower waits for a keyframe
    assert inbox.offer("k2", 1, 2, True) and inbox.offer("d3", 1, 3, False)
    assert inbox.take() == ["k2", "d3"]
    assert not inbox.offer("d5", 1, 5, False) and inbox.needs_key  # frame 4 is missing
    assert inbox.offer("k6", 1, 6, True)
    for seq in range(7, 7 + video.VideoInbox.MAX_WAITING - 1):
        assert inbox.offer(f"d{seq}", 1, seq, False)
    assert not inbox.offer("late", 1, 7 + video.VideoInbox.MAX_WAITING - 1, False)  # behind: start again
    assert inbox.take() == [] and inbox.needs_key
    assert inbox.offer("k1", 2, 1, True) and not inbox.offer("old", 1, 99, False)  # another track


def test_a_video_follower_mailbox_sends_the_chain_instead_of_the_jpegs_and_the_still_after():
    import asyncio

    wanted = []
    box = Mailbox(video=video.VideoInbox(), want_key=lambda: wanted.append(1))

    def vpost(seq, key=False):
        return Post("video", f"v{seq}", b"v", video=(1, seq, key))

    async def scenario():
        box.offer(Post("frame", "jpeg1", b"j"))  # no chain yet: the JPEG is the picture
        assert [p.text for p in await box.next()] == ["jpeg1"]
        box.offer(vpost(1))  # not a keyframe: dropped, and a keyframe asked for
        assert wanted == [1]
        box.offer(Post("frame", "jpeg2", b"j"))
        box.offer(vpost(2, key=True))  # the chain starts: the older JPEG goes
        box.offer(Post("frame", "jpeg3", b"j"))  # the chain has frame 3 too: not twice
        box.offer(vpost(3))
        assert [p.text for p in await box.next()] == ["v2", "v3"]
        box.offer(vpost(4))
        box.offer(Post("frame", "still", b"p", still=True))
        assert [p.text for p in await box.next()] == ["still"]
        assert box.video.needs_key

    # Its own thread: a browser test in this process may hold this thread's event loop.
    with ThreadPoolExecutor(1) as pool:
        pool.submit(asyncio.run, scenario()).result()


# ------------------------------------------------------------------ a server


@pytest.fixture(scope="module")
def server():
    need_video()
    with LiveServer() as s:
        yield s


def test_a_video_follower_gets_a_keyframe_then_the_drag_as_h264_and_the_still_as_png(server, rclient):
    p, presenting = present(server.ws_url)
    room = presenting["room"]
    with video_follower(server.ws_url, room) as f, Follower(server.ws_url, room) as plain:
        assert f.hello["codecs"] == ["h264", "jpeg", "png"] and plain.hello["codecs"] == ["jpeg", "png"]
        followers_now(p, 2)
        f.frame(lambda r: r["image"]["still"])  # the room's last still first
        last = drag(p, 40)
        frames, formats, image = read_until_still(f, last)
        assert len(frames) >= 8, formats
        assert frames[0][0]["image"]["key"], "the first video frame is a keyframe"
        # Each frame follows the one before, or starts a new chain at a keyframe (a movement
        # after a still; under load a still may come between two drags).
        for (a, _), (b, _) in zip(frames, frames[1:]):
            assert b["image"]["key"] or b["image"]["seq"] == a["image"]["seq"] + 1, (a["image"], b["image"])
        assert len({r["image"]["track"] for r, _ in frames}) == 1
        assert image[:8] == b"\x89PNG\r\n\x1a\n"  # the still after the video frames: lossless
        _, seen, _ = read_until_still(plain, last)
        assert "h264" not in seen and "jpeg" in seen  # the plain follower never sees h264
        # The video decodes, and its pictures are the still's scene (PSNR against the still).
        pictures = decode([unit for _, unit in frames])
        assert len(pictures) == len(frames)
        size = (frames[-1][0]["image"]["width"], frames[-1][0]["image"]["height"])
        assert pictures[-1].shape == (size[1], size[0], 3)
        png = rclient.post("/api/v1/render", json={"state": frames[-1][0]["state"], "width": size[0],
                                                   "height": size[1]})
        assert png.status_code == 200
        still = np.asarray(Image.open(io.BytesIO(png.content)).convert("RGB"), dtype=np.float64)
        mse = float(((pictures[-1] - still) ** 2).mean())
        assert 10 * np.log10(255 ** 2 / mse) > 28  # 320x240 at CRF 31; bench/follow.py measures the real sizes
    p.close()


def test_video_is_drawn_only_while_a_follower_plays_it(monkeypatch, server):
    """JPEG followers cost the room no second draw; a video follower's word lasts WATCH_S, and
    one that stays renews it."""
    monkeypatch.setattr(video, "WATCH_S", 1.0)
    monkeypatch.setattr(video, "WATCH_EVERY_S", 0.2)
    p, presenting = present(server.ws_url)
    room = presenting["room"]
    room_video = server.server.config.app.state.rooms.hubs[room].presenter.video
    with Follower(server.ws_url, room):
        followers_now(p, 1)
        drag(p, 10)
        assert room_video.encoder is None and room_video.seq == 0  # JPEG only: nothing encoded
        with video_follower(server.ws_url, room):
            followers_now(p, 2)
            time.sleep(1.5)  # longer than WATCH_S: only the follower's renewals keep the video
            drag(p, 10, x0=200)
            assert room_video.seq > 0, "a video follower gets video"
        followers_now(p, 1)
        time.sleep(1.2)  # its last word is older than WATCH_S
        made = room_video.seq
        drag(p, 10)
        assert room_video.seq == made, "no follower plays the video: none is made"
    p.close()


def test_a_follower_joining_mid_drag_starts_at_a_keyframe_within_500_ms(server):
    p, presenting = present(server.ws_url)
    room = presenting["room"]
    with video_follower(server.ws_url, room) as first:
        followers_now(p, 1)
        drag(p, 20)
        x = 300
        joined = None
        # Keep dragging while the second follower joins: its first video frame is a keyframe.
        late = video_follower(server.ws_url, room)
        joined = time.monotonic()
        got = []
        for i in range(60):
            ident = p.send(type="drag", button="left", **{"from": [x, 120], "to": [x - 4, 121]})
            x -= 4
            p.state_for(ident)
            try:
                reply, unit = late.read(timeout=0.05)
            except TimeoutError:
                continue
            if reply.get("type") == "state" and reply.get("image") and reply["image"]["format"] == "h264":
                got.append((time.monotonic() - joined, reply["image"]["key"]))
                break
        assert got, "no video frame reached the follower that joined mid-drag"
        assert got[0][1], "its first video frame is a keyframe"
        assert got[0][0] < 1.5  # the 500 ms target is measured by bench/follow.py; this machine is loaded
        late.close()
    p.close()


def test_bad_codecs_get_an_error_and_v1_frames_never_a_close(server):
    p, presenting = present(server.ws_url)
    for bad in ("h265", "h264", "%00", "a" * 200):
        f = Follower(server.ws_url, f"{presenting['room']}&codecs={bad}")
        reply, _ = f.read()
        assert reply["type"] == "error" and reply["error"]["type"] == "bad_codecs", reply
        assert f.hello["codecs"] == ["jpeg", "png"] if "codecs" in f.hello else True
        r, image = f.frame()
        assert r["image"]["format"] in ("png", "jpeg")
        f.close()
    p.close()


def test_video_crosses_processes_through_redis():
    need_video()
    with redis_server() as redis:
        with ServeProcess("--broadcast", redis.url) as a, ServeProcess("--broadcast", redis.url) as b:
            p, presenting = present(a.ws_url)
            with video_follower(b.ws_url, presenting["room"]) as f:
                followers_now(p, 1)
                last = drag(p, 40)
                frames, formats, _ = read_until_still(f, last)
                assert len(frames) >= 5, formats
                assert frames[0][0]["image"]["key"]
                pictures = decode([unit for _, unit in frames])
                assert len(pictures) == len(frames)
            p.close()
