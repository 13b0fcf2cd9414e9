"""Every number in a grader message is the quantity it names (issue 22), checked against numbers
computed here independently (scipy for the angles): shared by the API, CLI and `quatlab check` tests."""

from __future__ import annotations

import copy
import math
import re

import numpy as np
from scipy.spatial.transform import Rotation

from quatlab.api.compare import SCALAR_LAST, SIGN_ADVICE, SIGN_ADVICE_DEFAULT, SIGN_MESSAGE
from quatlab.api.suites import SUITES

NUM = r"(-?\d+(?:\.\d+)?(?:e[-+]?\d+)?)"


def angle_deg(p, q) -> float:
    """The angle between the rotations of two quaternions [w, x, y, z], by scipy."""
    rp, rq = (Rotation.from_quat([v[1], v[2], v[3], v[0]]) for v in (p, q))
    return math.degrees((rp.inv() * rq).magnitude())


def numbers(value) -> list[float]:
    if isinstance(value, dict):
        return [x for k in value for x in numbers(value[k])]
    if isinstance(value, list):
        return [x for v in value for x in numbers(v)]
    return [float(value)]


def worst(expected, got) -> float:
    return max(abs(a - b) for a, b in zip(numbers(expected), numbers(got)))


def fixed_messages(suite: str) -> set[str]:
    """Messages that hold no computed number (the hints, the sign and scalar-last messages)."""
    signs = {SIGN_MESSAGE.format(advice=a) for a in (*SIGN_ADVICE.values(), SIGN_ADVICE_DEFAULT)}
    return {m for _, m in SUITES[suite].hints} | signs | {SCALAR_LAST}


def assert_numbers_named(suite: str, message: str, expected, got, atol: float, rtol: float):
    """Each number in ``message`` is what its words say; no other number is left in it."""
    if message in fixed_messages(suite):
        return
    kind = SUITES[suite].kind
    rest = message
    claims = [  # (pattern, the true value of what it names, relative precision of its printing)
        (r"each number may be off by up to " + NUM + r" plus " + NUM + r" times its expected size", (atol, rtol), 1e-6)
        if rtol else (r"each number may be off by up to " + NUM, atol, 1e-6),
    ]
    if kind == "rbt":
        claims += [(r"the rotations differ by " + NUM + "°", angle_deg(expected["r"], got["r"]), 1e-3),
                   (r"t is off by up to " + NUM, worst(expected["t"], got["t"]), 5e-3),
                   (r"r's numbers by up to " + NUM, worst(expected["r"], got["r"]), 5e-3)]
    elif kind == "quat":
        claims += [(NUM + "° away from the expected one", angle_deg(expected, got), 1e-3),
                   (r"the quaternion's length is " + NUM + " where " + NUM + " is expected",
                    (float(np.linalg.norm(got)), float(np.linalg.norm(expected))), 1e-5)]
    claims.append((r"^off by up to " + NUM, worst(expected, got), 5e-3))
    for pattern, truth, precision in claims:
        m = re.search(pattern, rest)
        if not m:
            continue
        said = [float(g) for g in m.groups()]
        for s, t in zip(said, truth if isinstance(truth, tuple) else (truth,)):
            assert math.isclose(s, t, rel_tol=precision, abs_tol=1e-3 if "°" in pattern else 1e-9), \
                (suite, message, pattern, s, t)
        rest = rest[:m.start()] + rest[m.end():]
    assert not re.search(r"\d", rest), f"{suite}: a number in {message!r} names nothing checked: {rest!r}"


def _turn(q, deg, axis=(0.0, 0.0, 1.0)):
    """q turned by ``deg`` more about ``axis`` (the product [cos, sin·axis]·q)."""
    h = math.radians(deg) / 2
    w1, x1, y1, z1 = math.cos(h), *(math.sin(h) * a for a in axis)
    w2, x2, y2, z2 = q
    return [w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 + y1 * w2 + z1 * x2 - x1 * z2, w1 * z2 + z1 * w2 + x1 * y2 - y1 * x2]


def _nudge_first(value, by=0.25):
    value = copy.deepcopy(value)
    box, key = value, None
    while isinstance(box, (list, dict)):
        parent, key = box, (next(iter(box)) if isinstance(box, dict) else 0)
        box = box[key]
    parent[key] = box + by
    return value


def wrong_answers(suite: str, expected) -> list:
    """Typical wrong answers of every shape the messages distinguish, for one expected output."""
    kind = SUITES[suite].kind
    if kind == "quat":
        return [_turn(expected, 90), _turn(expected, 0.3, (1.0, 0.0, 0.0)), [1.1 * c for c in expected],
                _nudge_first(expected)]
    if kind == "rbt":
        t, r = expected["t"], expected["r"]
        return [{"t": t, "r": _turn(r, 90)},  # issue 22: t right, r 90° off
                {"t": t, "r": [1.1 * c for c in r]},  # the same rotation, r not unit
                {"t": [t[0] + 0.5, t[1], t[2]], "r": r},
                {"t": [t[0] - 2, t[1], t[2]], "r": _turn(r, 30, (0.0, 1.0, 0.0))}]
    return [_nudge_first(expected), _nudge_first(expected, -3.0)]
