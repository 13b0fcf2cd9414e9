"""Rooms nobody can squat or evict (server/view/rooms.py, broker.py), through real WebSockets
from other loopback addresses, and Redis records bounded, against a real redis-server."""

from __future__ import annotations

import pytest

from bench._common import RedisServer
from quatlab.settings import Settings
from quatlab.view import broker as broker_module
from quatlab.view import rooms as rooms_module

from .conftest import LiveServer, eventually, need
from .test_rooms import DRAG, H, W, Follower
from .test_view_ws import Client


def present_from(url, source="127.0.0.1", **message):
    """A presenter connected from ``source``: (client, its presenting or error reply)."""
    p = Client(url, source_address=(source, 0))
    p.send(type="viewport", width=W, height=H)
    p.until(lambda r, i: r["type"] == "state" and i is not None)
    p.send(type="present", **message)
    return p, p.until(lambda r, i: r["type"] in ("presenting", "error"))[0]


def test_one_address_presents_at_most_its_quota_the_instructor_still_presents(live_server):
    squat = [present_from(live_server.ws_url, "127.0.0.2") for _ in range(rooms_module.MAX_ROOMS_PER_ADDRESS)]
    assert all(reply["type"] == "presenting" for _, reply in squat)
    extra, reply = present_from(live_server.ws_url, "127.0.0.2")
    assert reply["type"] == "error" and reply["error"]["type"] == "rooms_full"
    assert "this address" in reply["error"]["msg"]
    instructor, reply = present_from(live_server.ws_url, "127.0.0.1")
    assert reply["type"] == "presenting"
    for c, _ in [*squat, (extra, None), (instructor, None)]:
        c.ws.close()


def test_churn_never_evicts_a_followed_room_whose_presenter_may_resume(monkeypatch, live_server):
    monkeypatch.setattr(broker_module, "MAX_RECORDS", 6)
    lecturer, lecture = present_from(live_server.ws_url)
    follower = Follower(live_server.ws_url, lecture["room"])
    follower.frame()
    lecturer.ws.close()  # the lecturer's Wi-Fi blips
    assert follower.until(lambda r, i: r["type"] == "presenter_left")
    for _ in range(20):  # another client churns create-and-close, from another machine
        c, reply = present_from(live_server.ws_url, "127.0.0.3")
        assert reply["type"] == "presenting"
        c.ws.close()
    back, reply = present_from(live_server.ws_url, room=lecture["room"], key=lecture["key"])
    assert reply["type"] == "presenting" and reply["room"] == lecture["room"]
    ident = back.send(type="drag", **DRAG)
    assert follower.frame(lambda r: r["input"] == ident)
    late = Follower(live_server.ws_url, lecture["room"])  # and new followers get in
    assert late.frame()
    for c in (back, follower, late):
        c.ws.close()


def test_churn_evicts_the_churners_rooms_not_a_lecture_whose_presenter_blipped(monkeypatch, live_server):
    """No follower yet: the room is kept because another address, not its own, made the churn."""
    monkeypatch.setattr(broker_module, "MAX_RECORDS", 6)
    lecturer, lecture = present_from(live_server.ws_url, "127.0.0.5")
    lecturer.ws.close()  # the lecturer's Wi-Fi blips before anyone follows
    eventually(lambda: not live_server.server.config.app.state.rooms.broker.rooms[lecture["room"]]["present"],
               "the room's presenter to have left", 5)
    for _ in range(20):  # another machine churns create-and-close
        c, reply = present_from(live_server.ws_url, "127.0.0.6")
        assert reply["type"] == "presenting"
        c.ws.close()
    back, reply = present_from(live_server.ws_url, "127.0.0.5", room=lecture["room"], key=lecture["key"])
    assert reply["type"] == "presenting" and reply["room"] == lecture["room"]
    assert len(live_server.server.config.app.state.rooms.broker.rooms) <= 6 + 1  # bounded, the churner's own went
    back.ws.close()


@pytest.fixture(scope="module")
def redis():
    need("redis")
    with RedisServer() as r:
        yield r


def test_redis_records_of_churned_rooms_are_tiny_and_all_expire(redis):
    import redis as redis_client

    db = redis_client.Redis.from_url(redis.url)
    with LiveServer(Settings(broadcast=redis.url)) as srv:
        lecturer, lecture = present_from(srv.ws_url)
        follower = Follower(srv.ws_url, lecture["room"])
        follower.frame()
        before = db.info("memory")["used_memory"]
        for _ in range(30):  # create, show a still, close
            c, reply = present_from(srv.ws_url, "127.0.0.4")
            assert reply["type"] == "presenting"
            c.ws.close()

        def churned_frames():
            return [k for k in db.keys(b"quatlab:room:*:frame") if lecture["room"].encode() not in k]

        eventually(lambda: not churned_frames(), "the churned rooms' stills deleted", 10)
        assert db.exists(f"quatlab:room:{lecture['room']}:frame")  # the followed room keeps its still
        still = db.strlen(f"quatlab:room:{lecture['room']}:frame")
        grown = db.info("memory")["used_memory"] - before
        assert grown < 30 * still / 3, (grown, still)  # digests and counts only, not a still per room
        for key in db.keys(b"quatlab:*"):  # every record expires, within the room's lifetime
            assert 0 < db.ttl(key) <= broker_module.ROOM_LIVE_S, key
        for c in (lecturer, follower):
            c.ws.close()
    db.close()
