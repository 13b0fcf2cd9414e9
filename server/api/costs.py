"""What each request costs, known before it runs: models calibrated against measured time.

``server/pool.py`` runs a request inline when its estimate is at most ``pool.INLINE_US``
and in a worker process otherwise, so an estimate that is too low puts heavy work on
the event loop (a 4 kB ``/keyframes/sample`` of 2,048 ``euler_xyz`` samples was once
estimated at 0.4 ms from its size and took 36 ms inline). Each model below was
measured (``python bench/costs.py`` prints every figure beside its estimate), and
``tests/test_costs.py`` fails when an estimate is off by more than 2x on the inputs
that cost most: long sample lists in every method, big batches of every op, blends of
10,000 quaternions, grading 300 cases of every suite.

The constants are CPU microseconds on the machine they were measured on (an Intel
Xeon vCPU, 23 Dec 2026); :func:`speed` measures this machine against it once (a
probe of ~10 ms, the first time an estimate is needed), so the estimates follow the
machine they run on.

* one operation: its measured time at its example (``BASE_US``) plus ``PER_BYTE_US``
  for each byte beyond (parsing and validating numbers: a blend of 10,000 quaternions,
  861 kB, takes 16 ms);
* ``/keyframes/sample``: a fixed part and a part per (time, RBT) sample by method
  (``SAMPLE_US``), read from the body (parsed here when it is under ``PARSE_BYTES``:
  larger bodies are estimated at the most a sample request can cost);
* ``/batch``: the sum of its ops' ``BASE_US`` (times ``BATCH_SHARE``) plus ``PER_BYTE_US`` per byte. The ops are
  counted in the first ``PARSE_BYTES`` of the body without parsing it (a pattern scan),
  the count scaled to the whole body (anything that large is heavy anyway);
* grading: cases times the suite's measured cost per case (``GRADE_US``).
"""

from __future__ import annotations

import functools
import json
import re
import time

#: Bodies up to this size are read (parsed or scanned) to estimate them.
PARSE_BYTES = 64 * 1024

#: CPU microseconds of one op at its example, alone.
BASE_US = {
    "quat.multiply": 12, "quat.inverse": 9, "quat.conjugate": 7, "quat.norm": 8, "quat.normalize": 10,
    "quat.apply": 9, "quat.make_rotation": 8, "quat.from_axis_angle": 10, "quat.to_axis_angle": 10,
    "quat.to_matrix": 15, "quat.from_matrix": 26, "quat.cn": 9, "quat.pow": 11, "quat.slerp": 17,
    "quat.lerp": 15, "quat.blend": 155, "rbt.multiply": 28, "rbt.inverse": 21, "rbt.apply": 17,
    "rbt.to_matrix": 21, "rbt.from_matrix": 32, "rbt.mixed_frame": 23, "rbt.do_m_to_o_wrt_a": 44,
    "rbt.interpolate": 31, "rbt.catmull_rom": 84, "interpolate": 52, "arcball": 86, "motion": 205,
    "scene.drag": 295, "scene.key": 86,
}
#: An op inside a batch costs this share of its time alone (one parse and one reply for the
#: whole batch): measured 0.6-0.8 across the ops, on two machines.
BATCH_SHARE = 0.7
#: An op this table does not know (new ones: add them; bench/costs.py measures them).
UNKNOWN_OP_US = 300
#: Parsing, validating and answering each byte of a body beyond its example.
PER_BYTE_US = 0.02
#: /keyframes/sample: fixed, and per (time, RBT) sample by method.
SAMPLE_BASE_US = 1300
SAMPLE_US = {"linear": 3.9, "catmull_rom": 4.6, "euler_xyz": 3.8, "matrix_lerp": 8.9}
#: CPU microseconds per graded case, by suite (answers given; the slowest suites build keyframes).
GRADE_US = {
    "multiply": 30, "inverse": 20, "conjugate": 21, "normalize": 22, "apply": 48, "make_rotation": 16,
    "from_axis_angle": 23, "to_axis_angle": 45, "to_matrix": 49, "from_matrix": 56, "cn": 38, "pow": 40,
    "slerp": 71, "lerp": 74, "rbt_multiply": 97, "rbt_inverse": 58, "rbt_apply": 65, "mixed_frame": 100,
    "do_m_to_o_wrt_a": 161, "rbt_to_matrix": 60, "rbt_interpolate": 121, "keyframes": 1660, "arcball": 120, "motion": 200,
}
#: A suite this table does not know.
UNKNOWN_SUITE_US = 1700
#: The speed probe: /quat/slerp's example, PROBE_CALLS times in each of PROBE_ROUNDS rounds, took PROBE_US each at best where the
#: constants were measured (measured by speed() itself, in the same session as the constants).
PROBE_ROUNDS, PROBE_CALLS = 15, 40
PROBE_US = 12.4

_OP_NAME = re.compile(rb'"op"\s*:\s*"([A-Za-z_.]{1,40})"')


def probe_us() -> float:
    """One round of the speed probe: CPU microseconds per call of /quat/slerp's example."""
    from .pipeline import op_answer

    raw = json.dumps({"q0": [1, 0, 0, 0], "q1": [0.7071067811865476, 0, 0.7071067811865476, 0],
                      "alpha": 0.5}).encode()
    start = time.thread_time_ns()
    for _ in range(PROBE_CALLS):
        op_answer("/quat/slerp", raw)
    return (time.thread_time_ns() - start) / 1000 / PROBE_CALLS


@functools.cache
def speed() -> float:
    """How much slower this machine is than the one the constants were measured on (CPU time)."""
    # The best of many short rounds: on a shared machine a round is often slowed down (CPU
    # time too: a busy sibling hyperthread), and one long round misjudged it by 2x.
    return min(probe_us() for _ in range(PROBE_ROUNDS)) / PROBE_US


def op_us(path: str, raw: bytes) -> float:
    """The estimated cost of ``POST /api/v1<path>`` with the body ``raw``."""
    if path == "/keyframes/sample":
        return sample_us(raw) * speed()
    from ._ops import ROUTES

    op = ROUTES.get(path)
    base = BASE_US.get(op.name, UNKNOWN_OP_US) if op is not None else UNKNOWN_OP_US
    return (base + PER_BYTE_US * len(raw)) * speed()


def sample_us(raw: bytes) -> float:
    """/keyframes/sample: from its keyframes, times and method (the most it can cost when unreadable)."""
    from .keyframes import MAX_SAMPLES, WEIGHT

    most = SAMPLE_BASE_US + MAX_SAMPLES * max(SAMPLE_US.values()) + PER_BYTE_US * len(raw)
    if len(raw) > PARSE_BYTES:
        return most
    try:
        body = json.loads(raw)
        method = body["method"]
        rbts = len(body["keyframes"][0])
        times = len(body["t"])
        per_sample = SAMPLE_US[method]
    except (ValueError, KeyError, TypeError, IndexError):
        return SAMPLE_BASE_US  # refused by validation, which costs little
    samples = min(times * rbts, MAX_SAMPLES // WEIGHT.get(method, 1))
    return min(most, SAMPLE_BASE_US + per_sample * samples + PER_BYTE_US * len(raw))


def batch_us(raw: bytes) -> float:
    """/batch: its ops (counted in the first PARSE_BYTES, scaled to the whole body) and its bytes."""
    head = raw[:PARSE_BYTES]
    names = _OP_NAME.findall(head)
    base = BATCH_SHARE * sum(BASE_US.get(name.decode(), UNKNOWN_OP_US) for name in names)
    return (base * (len(raw) / max(1, len(head))) + PER_BYTE_US * len(raw)) * speed()


def grade_us(suite: str, n: int) -> float:
    """Grading ``n`` cases of ``suite``."""
    return GRADE_US.get(suite, UNKNOWN_SUITE_US) * n * speed()
