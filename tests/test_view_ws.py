"""The live view's WebSocket protocol (docs/view-protocol.md), spoken by a plain client.

A real uvicorn server (the ``live_server`` fixture) and the ``websockets``
client: every expected state is computed here with ``quat_core.scene`` from
the same pixels the client sends, so the server must apply the course's
motion rules in order, keep each connection's scene to itself, and survive
whatever a client sends.
"""

from __future__ import annotations

import io
import json
import math
import time

import pytest
from hypothesis import given
from hypothesis import settings as hsettings
from hypothesis import strategies as st
from PIL import Image
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import connect

from quat_core import scene
from quatlab.settings import Settings
from quatlab.view import protocol

from .conftest import LiveServer, need

PNG = b"\x89PNG\r\n\x1a\n"
JPEG = b"\xff\xd8"
W, H = 320, 240


def open_ws(url, **kw):
    """A plain client connection (websockets >= 17 asks for legacy=True to return one directly)."""
    kw.setdefault("proxy", None)
    try:
        return connect(url, legacy=True, **kw)
    except TypeError:  # websockets < 17: no such flag, and no warning
        return connect(url, **kw)


class Client:
    """A view client: sends messages with increasing ids, reads replies with their images."""

    def __init__(self, url, packed=False, **kw):
        self.packed = packed  # ?frames=packed: each frame one binary message
        self.ws = open_ws(url + "/api/v1/view" + ("?frames=packed" if packed else ""), compression=None, **kw)
        self.next_id = 1
        self.hello = json.loads(self.ws.recv(timeout=10))

    def send(self, **message) -> int:
        message["id"] = self.next_id
        self.next_id += 1
        self.ws.send(json.dumps(message))
        return message["id"]

    def read(self, timeout=10):
        """The next reply as (message, image bytes or None): a packed frame unpacked, the
        others as they come; a frame in the other framing than this client asked for fails."""
        data = self.ws.recv(timeout=timeout)
        if isinstance(data, bytes):
            assert self.packed, "a binary message without its state reply before it"
            length = int.from_bytes(data[:4], "big")
            reply = json.loads(data[4:4 + length])
            assert reply["type"] == "state" and reply["image"], reply
            return reply, data[4 + length:]
        reply = json.loads(data)
        image = None
        if reply.get("type") == "state" and reply.get("image"):
            assert not self.packed, "a packed connection got a frame's state reply as text"
            image = self.ws.recv(timeout=timeout)
            assert isinstance(image, bytes)
        return reply, image

    def until(self, pred, timeout=10):
        """Read replies until ``pred(reply, image)``; return that one."""
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            assert left > 0, "the expected reply did not come"
            reply, image = self.read(timeout=left)
            if pred(reply, image):
                return reply, image

    def state_for(self, ident, timeout=10):
        """The first state reply that includes message ``ident`` (replies carry the last id applied)."""
        return self.until(lambda r, i: r["type"] == "state" and (r["input"] or 0) >= ident, timeout)

    def close(self):
        self.ws.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


@pytest.fixture()
def view(live_server):
    with Client(live_server.ws_url) as c:
        c.send(type="viewport", width=W, height=H, dpr=1)
        first, image = c.until(lambda r, i: r["type"] == "state")
        need(first["image"] is not None,
             f"the renderer is not available: {first.get('render_error')}")
        yield c


def expected_after(drags, state=None, width=W, height=H):
    """The state quat_core gives for these drags of one gesture (the scale of its first event kept)."""
    state = state or scene.default_state()
    scale = None
    for button, a, b in drags:
        result = scene.drag(state, width, height, button, a, b, translation_scale=scale)
        if scale is None and result.motion is not None:
            scale = result.motion.translation_scale
        state = result.state
    return scene.state_to_dict(state)


def same_state(a, b, tol=1e-12):
    """Two JSON states equal, numbers within tol."""
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same_state(a[k], b[k], tol) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(same_state(x, y, tol) for x, y in zip(a, b))
    if isinstance(a, float) or isinstance(b, float):
        return math.isclose(a, b, rel_tol=0, abs_tol=tol)
    return a == b


# ---------------------------------------------------------------- the basics

def test_hello_then_a_png_still_of_the_initial_scene_at_the_viewport_size(view, live_server):
    assert view.hello["type"] == "hello" and view.hello["protocol"] == 1
    assert view.hello["limits"]["max_message_bytes"] == Settings().ws_max_message_bytes
    view.send(type="viewport", width=200, height=150, dpr=2)
    reply, image = view.until(lambda r, i: r["type"] == "state" and r["image"])
    assert reply["state"] == scene.state_to_dict(scene.default_state())
    assert reply["mode"] == scene.describe(scene.default_state())
    assert reply["image"]["still"] and reply["image"]["format"] == "png"
    assert image.startswith(PNG)
    assert Image.open(io.BytesIO(image)).size == (400, 300)  # device pixels: CSS size x dpr


def test_the_first_frame_is_the_clients_state_at_the_clients_size(live_server, monkeypatch):
    from quatlab.view import scheduler

    # The server waits FIRST_STILL_DELAY_S (0.1 s) for the viewport, then draws the default
    # size; a loaded machine can take that long to deliver the next message, so the test
    # gives it longer: what is tested is that nothing is drawn before the viewport.
    monkeypatch.setattr(scheduler, "FIRST_STILL_DELAY_S", 5.0)
    state, _ = scene.key(scene.default_state(), "v")
    with Client(live_server.ws_url) as c:
        c.send(type="state", state=scene.state_to_dict(state))
        time.sleep(0.03)  # the viewport comes a little later: nothing is drawn meanwhile
        c.send(type="viewport", width=200, height=100, dpr=1)
        first, image = c.until(lambda r, i: r["type"] == "state")
        assert first["state"] == scene.state_to_dict(state)
        assert first["image"] is None or (first["image"]["width"], first["image"]["height"]) == (200, 100)


def test_a_client_that_sends_nothing_gets_the_initial_scene_at_640x480(live_server):
    with Client(live_server.ws_url) as c:
        first, image = c.until(lambda r, i: r["type"] == "state")
        assert first["state"] == scene.state_to_dict(scene.default_state())
        assert first["image"] is None or (first["image"]["width"], first["image"]["height"]) == (640, 480)


def test_render_size_is_capped_at_the_max_side_keeping_the_aspect(view):
    view.send(type="viewport", width=3000, height=1500, dpr=1)
    reply, image = view.until(lambda r, i: r["type"] == "state" and r["image"])
    side = view.hello["limits"]["max_side"]
    assert (reply["image"]["width"], reply["image"]["height"]) == (side, side // 2)
    assert Image.open(io.BytesIO(image)).size == (side, side // 2)


@pytest.mark.parametrize("button", ["left", "right", "middle"])
def test_a_drag_moves_the_object_as_quat_core_says(view, button):
    drags = [(button, [160, 120], [171, 113]), (button, [171, 113], [185, 104]), (button, [185, 104], [190, 130])]
    view.send(type="down", button=button, at=[160, 120])
    for b, a, c in drags:
        last = view.send(type="drag", button=b, **{"from": a, "to": c})
    reply, _ = view.state_for(last)
    assert same_state(reply["state"], expected_after(drags))
    assert reply["state"]["cube1"] != scene.state_to_dict(scene.default_state())["cube1"]


def test_moving_frames_are_jpeg_and_the_still_after_release_is_png_of_the_same_state(view):
    ident = view.send(type="drag", button="left", **{"from": [100, 100], "to": [120, 90]})
    moving, image = view.state_for(ident)
    assert moving["image"] == {**moving["image"], "format": "jpeg", "still": False}
    assert image.startswith(JPEG)
    up = view.send(type="up")
    still, image = view.state_for(up)
    assert still["image"]["still"] and still["image"]["format"] == "png" and image.startswith(PNG)
    assert still["state"] == moving["state"]
    assert Image.open(io.BytesIO(image)).size == (W, H)


def test_a_still_follows_when_input_stops_even_without_release(view):
    ident = view.send(type="drag", button="left", **{"from": [100, 100], "to": [110, 95]})
    moving, _ = view.state_for(ident)
    assert not moving["image"]["still"]
    still, image = view.read(timeout=5)  # nothing sent: the server's idle timer makes the still
    assert still["image"]["still"] and image.startswith(PNG) and still["state"] == moving["state"]


def test_z_translation_keeps_the_scale_of_its_first_event(view):
    drags = [("middle", [160, 120], [160, 60]), ("middle", [160, 60], [160, 10]), ("middle", [160, 10], [160, 0])]
    expected = expected_after(drags)
    # The scale matters here: recomputing it at each event gives a different cube.
    naive = scene.default_state()
    for b, a, c in drags:
        naive = scene.drag(naive, W, H, b, a, c).state
    assert not same_state(expected, scene.state_to_dict(naive), 1e-6)
    view.send(type="down", button="middle", at=[160, 120])
    for b, a, c in drags:
        last = view.send(type="drag", button=b, **{"from": a, "to": c})
    reply, _ = view.state_for(last)
    assert same_state(reply["state"], expected)


def test_a_new_gesture_starts_a_new_scale(view):
    first = [("middle", [160, 120], [160, 40])]
    second = [("middle", [160, 120], [160, 100])]
    view.send(type="down", button="middle", at=[160, 120])
    view.send(type="drag", button="middle", **{"from": [160, 120], "to": [160, 40]})
    view.send(type="up")
    view.send(type="down", button="middle", at=[160, 120])
    last = view.send(type="drag", button="middle", **{"from": [160, 120], "to": [160, 100]})
    reply, _ = view.state_for(last)
    after_first = scene.state_from_dict(expected_after(first))
    assert same_state(reply["state"], expected_after(second, state=after_first))


def test_keys_change_the_state_as_quat_core_key_does(view):
    state = scene.default_state()
    for k in "vvomaov":
        ident = view.send(type="key", key=k)
        state, message = scene.key(state, k)
        reply, image = view.state_for(ident)
        assert reply["state"] == scene.state_to_dict(state)
        assert reply["message"] == message and reply["mode"] == scene.describe(state)
        assert reply["image"]["still"]  # a key is not a motion: straight to the still


def test_the_sky_cannot_move_while_the_eye_is_a_cube(view):
    state = scene.default_state()
    for k in "voo":  # eye: cube 1; object: cube 2, then the sky
        last = view.send(type="key", key=k)
        state, _ = scene.key(state, k)
    assert (state.eye, state.object) == ("cube1", "sky")
    view.state_for(last)
    ident = view.send(type="drag", button="left", **{"from": [100, 100], "to": [150, 130]})
    reply, image = view.state_for(ident)
    refused = scene.drag(state, W, H, "left", [100, 100], [150, 130])
    assert refused.motion is None
    assert reply["state"] == scene.state_to_dict(state)
    assert reply["message"] == refused.message and "cannot" in reply["message"]
    assert reply["frames"]["a"] is None


def test_frames_report_the_object_eye_aux_frame_and_modelview(view):
    from quat_core import rbt
    from quat_core.motion import MODES

    ident = view.send(type="drag", button="left", **{"from": [100, 100], "to": [140, 80]})
    reply, _ = view.state_for(ident)
    s = scene.state_from_dict(reply["state"])
    o, e = s.cube1, s.sky
    f = reply["frames"]
    assert f["object"]["name"] == "cube1" and f["eye"]["name"] == "sky"
    assert same_state(f["object"]["rbt"], {"t": list(o.t), "r": list(o.r)})
    assert same_state(f["a"], {"t": list(o.t), "r": list(e.r)})  # mixed_frame(O, E) = (O.t, E.r)
    a = MODES["arcball_on_object"].aux(o, e)
    assert same_state(f["a"], {"t": list(a.t), "r": list(a.r)})
    modelview = rbt.to_matrix(rbt.multiply(rbt.inverse(e), o))
    assert same_state(f["modelview"], [[float(c) for c in row] for row in modelview])


def test_set_state_and_reset(view):
    state = scene.state_from_dict(expected_after([("right", [10, 10], [60, 30])]))
    state, _ = scene.key(state, "a")
    ident = view.send(type="state", state=scene.state_to_dict(state))
    reply, _ = view.state_for(ident)
    assert reply["state"] == scene.state_to_dict(state)
    ident = view.send(type="reset")
    reply, _ = view.state_for(ident)
    assert reply["state"] == scene.state_to_dict(scene.default_state())


# ---------------------------------------------------------------- flow control

def test_fast_input_is_merged_into_few_frames_and_applied_in_order(view):
    drags = [("left", [100 + 3 * i, 100 + i], [103 + 3 * i, 101 + i]) for i in range(40)]
    for b, a, c in drags:  # as fast as the socket takes them, reading nothing meanwhile
        last = view.send(type="drag", button=b, **{"from": a, "to": c})
    frames = 0
    while True:
        reply, image = view.read()
        frames += image is not None
        if reply["type"] == "state" and reply["input"] == last:
            break
    assert same_state(reply["state"], expected_after(drags))
    assert frames < len(drags) / 2, f"{frames} frames for {len(drags)} drags: input was not merged"


def test_two_connections_keep_their_own_scenes(view, live_server):
    with Client(live_server.ws_url) as other:
        other.send(type="viewport", width=W, height=H, dpr=1)
        ident = view.send(type="drag", button="left", **{"from": [100, 100], "to": [160, 140]})
        moved, _ = view.state_for(ident)
        ident = other.send(type="key", key="v")
        reply, _ = other.state_for(ident)
        assert reply["state"] == scene.state_to_dict(scene.key(scene.default_state(), "v")[0])
        ident = view.send(type="still")
        mine, _ = view.state_for(ident)
        assert mine["state"] == moved["state"] and mine["state"]["eye"] == "sky"


# ---------------------------------------------------------------- bad input

NOT_UNIT = {**scene.state_to_dict(scene.default_state()), "cube1": {"t": [0, 0, 0], "r": [1, 1, 0, 0]}}

BAD = [
    ("not json", "invalid_json"),
    ("[1, 2]", "bad_message"),
    ('{"no": "type"}', "unknown_type"),
    ('{"type": "fly"}', "unknown_type"),
    ('{"type": "drag", "button": "left", "from": [1, 2]}', "bad_message"),
    ('{"type": "drag", "button": "up", "from": [1, 2], "to": [3, 4]}', "bad_message"),
    ('{"type": "drag", "button": "left", "from": [NaN, 2], "to": [3, 4]}', "finite_number"),
    ('{"type": "drag", "button": "left", "from": [1, 2, 3], "to": [3, 4]}', "bad_message"),
    ('{"type": "drag", "button": "left", "from": ["1", 2], "to": [3, 4]}', "bad_message"),
    ('{"type": "drag", "button": "left", "from": [1e300, 2], "to": [3, 4]}', "out_of_range"),
    ('{"type": "key", "key": "x"}', "bad_message"),
    ('{"type": "key", "key": "v", "extra": 1}', "bad_message"),
    ('{"type": "viewport", "width": 0, "height": 10}', "out_of_range"),
    ('{"type": "viewport", "width": 10.5, "height": 10}', "bad_message"),
    ('{"type": "viewport", "width": 10, "height": 10, "dpr": 100}', "out_of_range"),
    ('{"type": "key", "key": "v", "id": -1}', "bad_message"),
    ('{"type": "state", "state": 5}', "bad_message"),
    (json.dumps({"type": "state", "state": NOT_UNIT}), "not_unit"),
    (json.dumps({"type": "state", "state": {**NOT_UNIT, "cube1": {"t": [0, 0, 0], "r": [1, 0, 0, 0]}, "version": 2}}),
     "out_of_range"),
    ("[" * 100000, "invalid_json"),  # deep nesting: no RecursionError escapes
    (b"\x00\x01binary", "bad_message"),
]


@pytest.mark.parametrize("text,error_type", BAD, ids=[str(i) for i in range(len(BAD))])
def test_a_malformed_message_gets_an_error_and_the_connection_survives(view, text, error_type):
    if len(text) > 65536:
        text = text[:60000]
    view.ws.send(text)
    reply, _ = view.until(lambda r, i: r["type"] == "error")
    assert reply["error"]["type"] == error_type and reply["error"]["msg"]
    ident = view.send(type="key", key="v")
    reply, _ = view.state_for(ident)
    assert reply["state"]["eye"] == "cube1"  # the state was not touched by the bad message


HUGE = [10**400, -(10**400), 1e308, -1e308, 1.7976931348623157e308, 1e200, 5e-324]


@pytest.mark.parametrize("t", HUGE, ids=[str(i) for i in range(len(HUGE))])
def test_any_state_the_rest_api_takes_is_shown_or_refused_never_a_1011(view, t):
    """A 400-digit integer or a huge float in a state (the REST API accepts such states):
    the view shows it or answers an error, then keeps working through drags and keys."""
    state = {**DEFAULT_STATE, "cube1": {"t": [t, 0, 0], "r": [1, 0, 0, 0]}}
    ident = view.send(type="state", state=state)
    reply, _ = view.until(lambda r, i: (r.get("input") or 0) >= ident)
    if reply["type"] == "error":
        assert reply["error"]["type"] == "out_of_range" and "too large" in reply["error"]["msg"]
    for k in "aovoa":
        view.send(type="key", key=k)
        for button in ("left", "right", "middle"):
            view.send(type="drag", button=button, **{"from": [160, 120], "to": [170, 135]})
    ident = view.send(type="up")
    reply, _ = view.until(lambda r, i: r["type"] == "state" and (r["input"] or 0) >= ident)
    assert all(math.isfinite(x) for obj in ("sky", "cube1", "cube2") for x in reply["state"][obj]["t"])


def test_websocket_fuzz_never_closes_with_1011(view):
    """Random messages of every type with extreme numbers: errors, never a close."""
    import random

    rng = random.Random(12)
    numbers = [0, 1, -1, 0.5, 1e6, -1e6, 1e300, 10**400, float("nan"), "1", None, True, [], {}]
    def value():
        return rng.choice(numbers + [[rng.choice(numbers), rng.choice(numbers)], DEFAULT_STATE])
    fields = ["button", "from", "to", "at", "key", "width", "height", "dpr", "state"]
    for _ in range(300):
        message = {"type": rng.choice(sorted(protocol.FIELDS) + ["x"])}
        for name in rng.sample(fields, rng.randint(0, 3)):
            message[name] = rng.choice(["left", "v", value(), value()])
        if rng.random() < 0.3 and message["type"] == "state":
            message["state"] = {**DEFAULT_STATE, rng.choice(["sky", "cube1", "cube2"]):
                                {"t": [value(), 0, 0], "r": [1, 0, 0, 0]}}
        view.ws.send(json.dumps(message))  # NaN goes out as the JSON extension NaN: refused
    ident = view.send(type="key", key="v")
    reply, _ = view.until(lambda r, i: r["type"] == "state" and (r["input"] or 0) >= ident, timeout=30)
    assert reply["state"]["eye"] in ("sky", "cube1", "cube2")


def test_an_oversized_message_closes_with_1009_and_others_keep_being_served(view, live_server):
    with Client(live_server.ws_url) as big:
        big.ws.send(json.dumps({"type": "key", "key": "v", "pad": "x" * 70000}))
        with pytest.raises(ConnectionClosed) as closed:
            while True:
                big.read(timeout=10)
        assert closed.value.rcvd.code == 1009 and "limit" in closed.value.rcvd.reason
    ident = view.send(type="key", key="o")
    reply, _ = view.state_for(ident)
    assert reply["state"]["object"] == "cube2"


def test_a_websocket_to_an_unknown_path_is_closed_not_crashed(live_server):
    with pytest.raises((InvalidStatus, ConnectionClosed)):
        ws = open_ws(live_server.ws_url + "/nothing-here")
        ws.recv(timeout=5)


def test_a_server_bug_closes_with_1011_and_says_so(live_server, monkeypatch):
    from quatlab.view.session import ViewSession

    def broken(self):
        raise RuntimeError("a deliberate bug")

    with Client(live_server.ws_url) as c:
        monkeypatch.setattr(ViewSession, "frames", broken)  # the live server runs in this process
        c.send(type="key", key="v")
        with pytest.raises(ConnectionClosed) as closed:
            while True:
                c.read(timeout=10)
    assert closed.value.rcvd.code == 1011 and "internal error" in closed.value.rcvd.reason


# ---------------------------------------------------------------- renderer faults

def test_without_a_renderer_the_numbers_still_come_with_the_reason(live_server, monkeypatch):
    from quatlab.render.service import RenderUnavailable

    def unavailable(*args, **kwargs):
        raise RenderUnavailable("no EGL here", install="libegl1 libgl1-mesa-dri")

    renderer = live_server.server.config.app.state.renderer
    monkeypatch.setattr(renderer, "submit", unavailable)
    with Client(live_server.ws_url) as c:
        c.send(type="viewport", width=W, height=H, dpr=1)
        ident = c.send(type="drag", button="left", **{"from": [100, 100], "to": [130, 90]})
        reply, image = c.state_for(ident)
        assert image is None and reply["image"] is None
        assert reply["render_error"]["type"] == "render_unavailable"
        assert "no EGL here" in reply["render_error"]["msg"] and "libegl1" in reply["render_error"]["msg"]
        assert same_state(reply["state"], expected_after([("left", [100, 100], [130, 90])]))


def test_a_busy_renderer_gets_the_still_retried(live_server, monkeypatch):
    from quatlab.render.service import RenderBusy

    renderer = live_server.server.config.app.state.renderer
    real = renderer.submit
    calls = []

    def busy_once(*args, **kwargs):
        calls.append(kwargs.get("fmt"))
        if len(calls) == 1:
            raise RenderBusy(retry_after=0.05)
        return real(*args, **kwargs)

    monkeypatch.setattr(renderer, "submit", busy_once)
    with Client(live_server.ws_url) as c:
        ident = c.send(type="viewport", width=W, height=H, dpr=1)
        refused, _ = c.state_for(ident)
        assert refused["image"] is None and refused["render_error"]["type"] == "render_busy"
        still, image = c.until(lambda r, i: r["type"] == "state" and r["image"] is not None, timeout=5)
        assert still["image"]["still"] and image.startswith(PNG)
    assert calls[:2] == ["png", "png"]


# ---------------------------------------------------------------- the parser, fuzzed

JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=True) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4),
    max_leaves=12)
FIELD_NAMES = st.sampled_from(["type", "id", "button", "from", "to", "at", "key", "width", "height", "dpr", "state"])
MESSAGES = st.one_of(
    JSON,
    st.dictionaries(FIELD_NAMES, JSON, max_size=5),
    st.builds(lambda d, t: {**d, "type": t}, st.dictionaries(FIELD_NAMES, JSON, max_size=4),
              st.sampled_from(sorted(protocol.FIELDS)) | JSON),
)


@hsettings(max_examples=400, deadline=None)
@given(MESSAGES)
def test_the_parser_answers_any_json_with_a_message_or_a_protocol_error(value):
    try:
        text = json.dumps(value)
    except ValueError:
        return
    try:
        message = protocol.parse(text)
    except protocol.ProtocolError as e:
        assert e.type and e.msg
    else:
        assert message.type in protocol.FIELDS
        assert set(message.fields) <= protocol.FIELDS[message.type] | {"dpr"}


DEFAULT_STATE = scene.state_to_dict(scene.default_state())
STATE_VALUES = st.one_of(JSON, st.fixed_dictionaries({"t": st.lists(JSON, max_size=4), "r": st.lists(JSON, max_size=5)}))


@hsettings(max_examples=300, deadline=None)
@given(st.dictionaries(st.sampled_from(sorted(DEFAULT_STATE)), STATE_VALUES, max_size=3))
def test_any_state_object_is_applied_or_refused_with_a_quat_core_error(changes):
    from quatlab.view.session import ViewSession

    session = ViewSession(2048)
    message = protocol.Message("state", 1, {"state": {**DEFAULT_STATE, **changes}})
    step = session.apply([message])
    if step.errors:
        assert step.errors[0].type and session.state == scene.default_state()
    else:
        assert scene.state_to_dict(session.state) == scene.state_to_dict(scene.state_from_dict({**DEFAULT_STATE, **changes}))


def test_an_up_after_the_still_is_answered_without_an_image(view):
    """The pointer rests until its still is sent, then is released: the up gets a state
    reply of its own (no image: the still on screen is the current one), so every id a
    client sends is answered. (It got none, and a client waiting for it waited forever.)"""
    view.send(type="down", button="left", at=[150, 120])
    drag = view.send(type="drag", button="left", **{"from": [150, 120], "to": [170, 110]})
    view.until(lambda r, i: r["type"] == "state" and r["input"] == drag and r["image"] and r["image"]["still"])
    up = view.send(type="up")
    reply, image = view.state_for(up)
    assert reply["input"] == up and reply["image"] is None and image is None


def test_packed_frames_carry_the_same_reply_and_bytes_in_one_message(live_server):
    """``?frames=packed``: each frame is one binary message (its state reply's length, the
    reply, the image); the same drag and release give the same replies and the same still
    bytes as the split framing, and the replies without an image stay text."""
    with Client(live_server.ws_url, packed=True) as packed, Client(live_server.ws_url) as split:
        assert packed.hello["frames"] == "packed" and split.hello["frames"] == "split"
        seen = []
        for c in (packed, split):
            c.send(type="viewport", width=W, height=H, dpr=1)
            c.until(lambda r, i: r["type"] == "state" and i is not None)
            c.send(type="down", button="left", at=[150, 120])
            c.send(type="drag", button="left", **{"from": [150, 120], "to": [170, 110]})
            up = c.send(type="up")
            still = c.until(lambda r, i: r["type"] == "state" and i is not None and r["image"]["still"]
                            and r["input"] >= up)
            c.send(type="key", key="q")  # not a key of the view: an error, as text
            error = c.until(lambda r, i: r["type"] == "error")
            seen.append((still, error))
        (p_still, p_error), (s_still, s_error) = seen
        timings = ("render_ms", "queue_ms", "draw_ms", "encode_ms", "server_ms")
        def same(reply):
            return {**reply, "image": {k: v for k, v in reply["image"].items() if k not in timings}}
        assert same(p_still[0]) == same(s_still[0]) and p_still[1] == s_still[1]  # PNG: the same bytes
        assert Image.open(io.BytesIO(p_still[1])).size == (W, H)
        assert p_error[0]["error"] == s_error[0]["error"] and p_error[1] is None


# ---------------------------------------------------------------- budgets

def test_the_frame_budget_picks_the_best_level_that_fits_and_learns_the_machine():
    from quatlab.view.budget import LEVELS, MIN_SCALE, SMALL_VIEW_SCALE, FrameBudget, floor_scale

    budget = FrameBudget(4.0)
    for _ in range(20):  # a fast machine: 2 ms per Mpx plain, 5 with MSAA, 2 to encode
        budget.learn(640, 480, False, 2 * 0.3072, 2 * 0.3072)
        budget.learn(640, 480, True, 5 * 0.3072)
    fast = budget.choose(640, 480)
    assert (fast.width, fast.height, fast.msaa) == (640, 480, True)
    for _ in range(20):  # then the machine gets busy: 8 ms per Mpx
        budget.learn(640, 480, False, 8 * 0.3072, 2 * 0.3072)
        budget.learn(640, 480, True, 20 * 0.3072)
    slow = budget.choose(1280, 960)
    assert not slow.msaa and slow.scale < 1 and slow.width == round(1280 * slow.scale)
    assert budget.predict_ms(slow.width * slow.height / 1e6, False) <= 4.0
    floor = budget.choose(2048, 2048)  # nothing fits: the readable floor
    assert floor.scale == MIN_SCALE == LEVELS[-1][0] and floor.width == 1024
    small = budget.choose(640, 480)  # a small view (a lesson's embed) keeps 0.85 of its side
    assert small.scale == floor_scale(640, 480) == SMALL_VIEW_SCALE and small.width == 544
    assert floor_scale(896, 734) == MIN_SCALE  # a lecture window's view may go to half
    assert budget.choose(200, 150).scale == 1


def test_the_readable_floor_has_no_cliff_between_a_small_view_and_a_lecture_window():
    """As a window grows from a lesson's 640x480 view to a lecture window's, the floor's
    frame shrinks or grows by a few percent per step, never by half at some threshold
    (a 1366x768 laptop's projector view, 758x642, once got frames twice the size of a
    1280x800 window's)."""
    from quatlab.view.budget import MIN_SCALE, SMALL_VIEW_SCALE, FrameBudget, floor_scale

    budget = FrameBudget(0.0)  # nothing fits: every frame is at the floor
    frames = []
    for w in range(640, 1000, 8):
        h = round(w * 0.8)
        level = budget.choose(w, h)
        assert level.scale == floor_scale(w, h) and not level.msaa
        frames.append(level.width * level.height)
    steps = [b / a for a, b in zip(frames, frames[1:])]
    assert 0.9 < min(steps) and max(steps) < 1.1, steps  # 8 pixels wider: a few percent
    scales = [floor_scale(w, round(w * 0.8)) for w in range(640, 1000, 8)]
    assert scales == sorted(scales, reverse=True)
    assert floor_scale(640, 480) == SMALL_VIEW_SCALE and floor_scale(896, 734) == MIN_SCALE
    assert MIN_SCALE < floor_scale(758, 642) < SMALL_VIEW_SCALE


def test_a_connection_within_its_share_of_the_message_budget_never_waits():
    import asyncio

    from quatlab.view.budget import MessageBudget

    async def main():
        budget = MessageBudget(200)
        flood, calm = budget.join(), budget.join()
        t0 = time.monotonic()
        for _ in range(400):  # twice the whole budget's second: the flood waits
            await flood.admit()
        flooded = time.monotonic() - t0
        t0 = time.monotonic()
        for _ in range(50):  # within its share (100 a second): read at once, the bucket empty or not
            await calm.admit()
        return flooded, time.monotonic() - t0

    from .test_render import run_async  # Playwright may keep a loop running on this thread

    flooded, calm = run_async(main())
    assert flooded > 0.5 and calm < 0.1, (flooded, calm)


def test_the_stills_of_one_connection_share_a_pixel_rate():
    from quatlab.view.budget import PixelBucket

    bucket = PixelBucket(rate=1e6, burst=2e6)
    assert bucket.wait_s(1e6) == 0 and bucket.wait_s(1e6) == 0  # the burst
    assert 0.5 < bucket.wait_s(1e6) <= 1.0  # then a megapixel a second


BW, BH = 1280, 960  # a view large enough for the floor to be half its side


def _frames_with_budget(ms):
    with LiveServer(Settings(view_frame_budget_ms=ms)) as srv, Client(srv.ws_url) as c:
        c.send(type="viewport", width=BW, height=BH, dpr=1)
        c.until(lambda r, i: r["type"] == "state" and r["image"], timeout=30)  # a new server's first frame
        moving = []
        for i in range(6):
            ident = c.send(type="drag", button="left", **{"from": [100 + i, 100], "to": [101 + i, 100]})
            reply, image = c.state_for(ident)
            if reply["image"] and not reply["image"]["still"]:
                moving.append((reply["image"], Image.open(io.BytesIO(image)).size))
        up = c.send(type="up")
        still, image = c.until(lambda r, i: r["type"] == "state" and r["image"] and r["image"]["still"]
                               and r["input"] >= up)
        return moving, still["image"], Image.open(io.BytesIO(image)).size


def test_moving_frames_shrink_to_fit_the_frame_budget_and_the_still_is_full_size():
    from quatlab.view.budget import MIN_SCALE

    moving, still, size = _frames_with_budget(1e-6)  # nothing fits: the floor
    assert moving and all(m["scale"] == MIN_SCALE and not m["msaa"] for m, _ in moving)
    assert all(s == (round(BW * MIN_SCALE), round(BH * MIN_SCALE)) == (m["width"], m["height"]) for m, s in moving)
    assert all(m["draw_ms"] >= 0 and m["encode_ms"] >= 0 and m["queue_ms"] >= 0 for m, _ in moving)
    assert still["scale"] == 1 and still["msaa"] and size == (BW, BH)
    moving, still, size = _frames_with_budget(1e6)  # everything fits: full size, anti-aliased
    assert moving and all(m["scale"] == 1 and m["msaa"] and s == (BW, BH) for m, s in moving)


def test_a_client_that_stops_reading_is_dropped_and_the_log_says_so(caplog):
    """It drags at a large size and never reads nor answers pings (see also
    tests/test_reliability.py): uvicorn's ping timeout cuts it, and the view logs why."""
    import logging
    import socket

    from .test_reliability import RawWS

    caplog.set_level(logging.WARNING, logger="quatlab.view")
    with LiveServer(Settings(ws_ping_interval_s=0.3)) as srv:
        stuck = RawWS(srv.port)
        stuck.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        stuck.send(1, json.dumps({"type": "viewport", "width": 1024, "height": 768}).encode())
        deadline = time.monotonic() + 8
        try:
            for k in range(800):
                stuck.send(1, json.dumps({"type": "drag", "button": "left", "from": [100 + k % 40, 100],
                                          "to": [101 + k % 40, 101]}).encode())
                time.sleep(0.005)
                if "dropped" in caplog.text or time.monotonic() > deadline:
                    break
        except OSError:  # the server let us go while we were sending
            pass
        while "dropped" not in caplog.text and time.monotonic() < deadline:
            time.sleep(0.05)
        dropped_while_open = "dropped" in caplog.text  # before this client closed anything
        stuck.sock.close()
    assert dropped_while_open and "live view view-" in caplog.text and "ping timeout" in caplog.text, caplog.text
