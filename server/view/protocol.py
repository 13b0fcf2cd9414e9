"""The messages of the live view's WebSocket, checked one by one.

The page speaks JSON text messages, one object each, with a ``"type"``; the
server answers with JSON text and binary image frames. The full format, with
examples, is in ``docs/view-protocol.md``; this module is its executable
half: ``parse(text)`` turns one client message into a ``Message`` or raises
``ProtocolError`` with a ``type`` and a ``msg`` a student can act on. The
scene state itself is checked by ``quat_core.scene.state_from_dict``, so the
WebSocket accepts exactly the state object of the REST API and the URL.

Nothing here does I/O: it is plain data in, plain data out, so the rules can
be tested without a server.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

#: Bumped whenever a message changes meaning; sent in the server's hello.
PROTOCOL_VERSION = 1

BUTTONS = ("left", "right", "middle")
KEYS = ("v", "o", "m", "a")
#: Client message types and the fields each may carry (besides "type" and "id").
FIELDS = {
    "viewport": {"width", "height", "dpr"},
    "down": {"button", "at"},
    "drag": {"button", "from", "to"},
    "up": set(),
    "key": {"key"},
    "reset": set(),
    "state": {"state", "moving", "matrices"},
    "still": set(),
    # Presenting and following (docs/presenting.md): server/view/rooms.py, follow.py.
    "present": {"room", "key"},
    "detach": set(),
}

#: A viewport side in CSS pixels must lie in [1, MAX_CSS_SIDE].
MAX_CSS_SIDE = 16384
#: Pixel positions further than this off the view are refused (a typo, not a drag).
MAX_PIXEL = 1e6
#: Objects whose matrix a state message may override (the animator's matrix lerp), and the
#: largest entry allowed in such a matrix.
MATRIX_OBJECTS = ("cube1", "cube2")
MAX_MATRIX_ENTRY = 1e6
#: Device pixel ratios outside this range are refused.
DPR_RANGE = (0.25, 8.0)

# Every close code of this endpoint (RFC 6455 section 7.4.1; docs/view-protocol.md and
# docs/presenting.md), the guard's in server/security.py included (it also refuses a wrong
# Origin with HTTP 403). One name per meaning, whatever the code.
CLOSE_POLICY = 1008  # the guard: a rule of this server was broken (message rate, a client that stopped reading)
CLOSE_BACKLOG = 1008  # more messages waiting than stream.MAX_PENDING: the client floods a stuck server
CLOSE_TOO_BIG = 1009  # a message larger than settings.ws_max_message_bytes
CLOSE_INTERNAL = 1011  # a bug: the server logged it
CLOSE_TRY_AGAIN = 1013  # too many connections, a full room, or the broker unreachable: try again later
CLOSE_UNKNOWN_ROOM = 4404  # a follower's room does not exist (the 4000s are the application's)
#: Longest close reason RFC 6455 allows, in UTF-8 bytes (a control frame holds 125, 2 for the code).
MAX_REASON_BYTES = 123

#: ``/api/v1/view?frames=packed``: each frame comes as one binary message, its state reply
#: first (:func:`pack_frame`), instead of a text message and a binary one (docs/view-protocol.md).
PACKED = "packed"


def packed_frames(websocket) -> bool:
    """Whether the client of this connection asked for packed frames."""
    return websocket.query_params.get("frames") == PACKED


def json_text(obj) -> str:
    """The JSON text of a message to a client (compact, no NaN: a reply holds finite numbers only)."""
    return json.dumps(obj, separators=(",", ":"), allow_nan=False)


def reason_text(reason: str) -> str:
    """``reason`` cut to what a close frame holds (:data:`MAX_REASON_BYTES`), whole characters only."""
    return reason.encode()[:MAX_REASON_BYTES].decode("utf-8", "ignore")


def hello(settings, packed: bool, following: str | None = None, codecs=None) -> dict:
    """The server's first message on every connection: the protocol, the limits, the timing,
    the frame layout, for a follower (``?follow=ROOM``) the room, and the frame encodings
    this connection may get (``?codecs=``; ``video.parse_codecs``)."""
    from .scheduler import STILL_DELAY_S  # scheduling is the scheduler's; the hello only reports it

    s = settings
    out = {
        "type": "hello",
        "protocol": PROTOCOL_VERSION,
        "limits": {"max_message_bytes": s.ws_max_message_bytes,
                   "max_messages_per_s": s.ws_max_messages_per_s,
                   "max_side": s.max_image_side},
        "still_delay_ms": STILL_DELAY_S * 1000,
        "frame_budget_ms": s.view_frame_budget_ms,
        "frames": PACKED if packed else "split",
    }
    if following is not None:
        out["following"] = following
    if isinstance(codecs, frozenset):
        out["codecs"] = sorted(codecs)
    return out


def error_message(error: "ProtocolError", input_id: int | None) -> dict:
    """The ``error`` message that refuses one client message (``input``: its id, if it had one)."""
    return {"type": "error", "error": error.to_json(), "input": input_id}


class Close(Exception):
    """The connection must end with this close code and reason (raised by the receive)."""

    def __init__(self, code: int, reason: str):
        super().__init__(reason)
        self.code, self.reason = code, reason


def pack_frame(text: str, image: bytes) -> bytes:
    """A state reply (JSON text) and its image as one binary message: the reply's length in
    UTF-8 bytes (4 bytes, big-endian), the reply, the image."""
    reply = text.encode()
    return len(reply).to_bytes(4, "big") + reply + image


class ProtocolError(ValueError):
    """A client message the server cannot use; the connection stays open."""

    def __init__(self, type_: str, msg: str):
        super().__init__(msg)
        self.type = type_
        self.msg = msg

    def to_json(self) -> dict:
        return {"type": self.type, "msg": self.msg}


@dataclass(frozen=True)
class Message:
    """One checked client message: its type, its fields, and the client's id for it."""

    type: str
    id: int | None = None
    fields: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, name):
        return self.fields[name]


def _number(value, where: str, lo: float = -MAX_PIXEL, hi: float = MAX_PIXEL) -> float:
    # bool is an int in Python; true is not a coordinate.
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ProtocolError("bad_message", f"{where} must be a number, got {json.dumps(value)[:40]}")
    if not math.isfinite(value):
        raise ProtocolError("finite_number", f"{where} must be a finite number")
    if not lo <= value <= hi:
        raise ProtocolError("out_of_range", f"{where} must lie in [{lo:g}, {hi:g}], got {value:g}")
    return float(value)


def _point(value, where: str) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise ProtocolError("bad_message", f"{where} must be a pixel position [x, y]")
    return (_number(value[0], f"{where}[0]"), _number(value[1], f"{where}[1]"))


def _side(value, where: str) -> int:
    number = _number(value, where, 1, MAX_CSS_SIDE)
    if number != int(number):
        raise ProtocolError("bad_message", f"{where} must be a whole number of CSS pixels, got {number:g}")
    return int(number)


def _choice(value, where: str, choices) -> str:
    if not isinstance(value, str) or value not in choices:
        raise ProtocolError("bad_message", f"{where} must be one of {', '.join(map(repr, choices))}, got {json.dumps(value)[:40]}")
    return value


def parse(text: str) -> Message:
    """Check one client text message and return it as a ``Message``.

    Raises ``ProtocolError`` for anything that is not one of the documented
    messages; the scene state of a ``state`` message is returned as the
    plain dict it was sent as (``quat_core.scene.state_from_dict`` checks it).
    """
    try:
        data = json.loads(text)
    except (ValueError, RecursionError):
        raise ProtocolError("invalid_json", "a message must be one JSON object, e.g. {\"type\": \"key\", \"key\": \"v\"}") from None
    if not isinstance(data, dict):
        raise ProtocolError("bad_message", "a message must be a JSON object with a \"type\"")
    kind = data.get("type")
    if not isinstance(kind, str) or kind not in FIELDS:
        raise ProtocolError("unknown_type", f"unknown message type {json.dumps(kind)[:40]}; known: {', '.join(FIELDS)}")
    ident = data.get("id")
    if ident is not None and (isinstance(ident, bool) or not isinstance(ident, int) or not 0 <= ident < 2**53):
        raise ProtocolError("bad_message", "id must be a whole number in [0, 2^53) chosen by the client")
    extra = set(data) - FIELDS[kind] - {"type", "id"}
    if extra:
        raise ProtocolError("bad_message", f"a {kind} message has no field {', '.join(sorted(map(repr, extra)))}")

    f: dict[str, Any] = {}
    if kind == "viewport":
        for name in ("width", "height"):
            if name not in data:
                raise ProtocolError("bad_message", f"a viewport message needs {name} (CSS pixels)")
            f[name] = _side(data[name], name)
        f["dpr"] = _number(data.get("dpr", 1), "dpr", *DPR_RANGE)
    elif kind in ("drag", "down"):
        f["button"] = _choice(data.get("button"), "button", BUTTONS)
        points = ("from", "to") if kind == "drag" else ("at",)
        for name in points:
            if name not in data:
                raise ProtocolError("bad_message", f"a {kind} message needs {name!r}: a pixel position [x, y]")
            f[name] = _point(data[name], name)
    elif kind == "key":
        f["key"] = _choice(data.get("key"), "key", KEYS)
    elif kind == "state":
        if not isinstance(data.get("state"), dict):
            raise ProtocolError("bad_message", "a state message needs state: the scene state object (see GET /api/v1/scene/default)")
        f["state"] = data["state"]
        if "moving" in data:
            if not isinstance(data["moving"], bool):
                raise ProtocolError("bad_message", "moving must be true or false")
            f["moving"] = data["moving"]
        if "matrices" in data:
            f["matrices"] = _matrices(data["matrices"])
    elif kind == "present" and ("room" in data or "key" in data):
        for name in ("room", "key"):  # rooms.py checks their exact form
            if not isinstance(data.get(name), str) or not 0 < len(data[name]) <= 64:
                raise ProtocolError("bad_message", "to resume a room, send both room and key as the presenting message gave them")
            f[name] = data[name]
    return Message(kind, ident, f)


def _matrices(value) -> dict:
    """``{"cube1": 4x4, "cube2": 4x4}`` (either optional): object matrices drawn instead of the
    state's RBTs, for a frame of the animator's matrix lerp (not rigid, so not an RBT)."""
    if not isinstance(value, dict) or not set(value) <= set(MATRIX_OBJECTS):
        raise ProtocolError("bad_message", f"matrices must be an object with keys among {', '.join(MATRIX_OBJECTS)}")
    out = {}
    for name, m in value.items():
        if not (isinstance(m, list) and len(m) == 4 and all(isinstance(row, list) and len(row) == 4 for row in m)):
            raise ProtocolError("bad_message", f"matrices.{name} must be a 4x4 matrix, a list of 4 rows of 4 numbers")
        rows = tuple(tuple(_number(c, f"matrices.{name}[{i}][{j}]", -MAX_MATRIX_ENTRY, MAX_MATRIX_ENTRY)
                           for j, c in enumerate(row)) for i, row in enumerate(m))
        if rows[3] != (0.0, 0.0, 0.0, 1.0):
            raise ProtocolError("bad_message", f"matrices.{name} must have the bottom row [0, 0, 0, 1]")
        out[name] = rows
    return out
