"""An instructor's solutions to the lessons' exercises, written from the lessons' own text.

Each function takes a case's ``input`` (as the exercise shows it) and applies
the formulas the lesson gives before its exercise, in plain numpy: no
quat_core, no server. If one of them fails the grader, the lesson does not
teach enough to solve its exercise (tests/test_lessons.py checks them for
many seeds, in portrait and landscape windows).
"""

from __future__ import annotations

import math

import numpy as np


def qmul(a, b):
    """Lesson 3/6: [w1 w2 − c1·c2, w1 c2 + w2 c1 + c1×c2]."""
    w1, c1, w2, c2 = a[0], np.asarray(a[1:], float), b[0], np.asarray(b[1:], float)
    return [w1 * w2 - c1 @ c2, *(w1 * c2 + w2 * c1 + np.cross(c1, c2))]


def conj(q):
    return [q[0], -q[1], -q[2], -q[3]]


def rotate(q, v):
    """Lesson 1's rule for a unit q = [w, c]: v + 2w (c×v) + 2 c×(c×v)."""
    w, c, v = q[0], np.asarray(q[1:], float), np.asarray(v, float)
    return list(v + 2 * w * np.cross(c, v) + 2 * np.cross(c, np.cross(c, v)))


def sandwich(q, v):
    """Lesson 6: the vector part of q [0, v] q⁻¹."""
    return qmul(qmul(q, [0.0, *v]), conj(q))[1:]


def rbt_mul(a, b):
    """Lesson 10: (t1 + r1 t2, r1 r2)."""
    return {"t": list(np.add(a["t"], sandwich(a["r"], b["t"]))), "r": qmul(a["r"], b["r"])}


def rbt_inv(a):
    """Lesson 1/10: (−r⁻¹t, r⁻¹)."""
    rinv = conj(a["r"])
    return {"t": [-x for x in rotate(rinv, a["t"])], "r": rinv}


def cn(q):
    """Lesson 7: −q when w < 0."""
    return [-x for x in q] if q[0] < 0 else list(q)


def power(q, alpha):
    """Lesson 7: θ = 2 atan2(|c|, w), k = c/|c|, q^α = [cos(αθ/2), sin(αθ/2) k]."""
    c = np.asarray(q[1:], float)
    s = float(np.linalg.norm(c))
    if s == 0:
        return [1.0, 0.0, 0.0, 0.0]
    half = math.atan2(s, q[0]) * alpha
    return [math.cos(half), *(math.sin(half) * c / s)]


def slerp(q0, q1, alpha):
    """Lesson 8: cn(q1 q0⁻¹)^α q0."""
    return qmul(power(cn(qmul(q1, conj(q0))), alpha), q0)


def normalize(v):
    return list(np.asarray(v, float) / np.linalg.norm(v))


def arcball(i):
    """Lesson 11's six rules."""
    w, h = i["viewport"]["width"], i["viewport"]["height"]
    e = i["eye"]
    c_e = rotate(conj(e["r"]), np.subtract(i["center"], e["t"]))  # rule 1: r⁻¹(c − t)
    fovy = math.radians(60) if w >= h else 2 * math.atan(math.tan(math.radians(30)) * h / w)  # rule 2
    f, a = 1 / math.tan(fovy / 2), w / h
    clip = (f / a * c_e[0] / -c_e[2], f * c_e[1] / -c_e[2])  # rule 3
    centre = (clip[0] * w / 2 + (w - 1) / 2, clip[1] * h / 2 + (h - 1) / 2)  # rule 4
    rho = min(w, h) / 4

    def v(px):  # rules 5 and 6
        dx, dy = px[0] - centre[0], (h - 1 - px[1]) - centre[1]
        d2 = dx * dx + dy * dy
        return normalize([dx, dy, math.sqrt(rho * rho - d2) if d2 < rho * rho else 0.0])

    v0, v1 = v(i["from"]), v(i["to"])
    return [float(np.dot(v0, v1)), *np.cross(v0, v1)]


def frame_inverse_matrix(e):
    """Lesson 1, with matrices: E = [R t; 0 1] gives E⁻¹ = [Rᵗ −Rᵗt; 0 1]."""
    e = np.asarray(e, float)
    rt = e[:3, :3].T
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = rt, -rt @ e[:3, 3]
    return out.tolist()


def _to_matrix(q):
    """Lesson 4's matrix of a unit quaternion."""
    w, x, y, z = q
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y), 0],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x), 0],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y), 0],
            [0, 0, 0, 1]]


def _make_rotation(i):
    """Lesson 5: [cos θ/2, sin θ/2 k̂] about a coordinate axis, θ in degrees."""
    half = math.radians(i["angle_deg"]) / 2
    k = {"x": [1, 0, 0], "y": [0, 1, 0], "z": [0, 0, 1]}[i["axis"]]
    return [math.cos(half), *(math.sin(half) * np.asarray(k, float))]


def _lerp(i):
    """Lesson 9: the short way (negate q1 when q0·q1 < 0), then normalize((1−α) q0 + α q1)."""
    q0, q1, a = np.asarray(i["q0"], float), np.asarray(i["q1"], float), i["alpha"]
    q1 = -q1 if q0 @ q1 < 0 else q1
    return normalize((1 - a) * q0 + a * q1)


def _rbt_interpolate(i):
    """Lesson 10: lerp the translation, slerp the rotation."""
    a = i["alpha"]
    return {"t": list((1 - a) * np.asarray(i["a0"]["t"]) + a * np.asarray(i["a1"]["t"])),
            "r": slerp(i["a0"]["r"], i["a1"]["r"], a)}


def _rbt_apply(i):
    """Lesson 12: [r c + w t, w]."""
    a, v = i["a"], i["v"]
    return [*np.add(sandwich(a["r"], v[:3]), np.multiply(v[3], a["t"])), v[3]]


SOLVE = {
    "rbt_inverse": lambda i: rbt_inv(i["a"]),
    "mixed_frame": lambda i: {"t": i["o"]["t"], "r": i["e"]["r"]},
    "multiply": lambda i: qmul(i["a"], i["b"]),
    "to_matrix": lambda i: _to_matrix(i["q"]),
    "make_rotation": _make_rotation,
    "apply": lambda i: [*sandwich(i["q"], i["v"][:3]), i["v"][3]],
    "inverse": lambda i: list(np.asarray(conj(i["q"])) / np.dot(i["q"], i["q"])),
    "pow": lambda i: power(i["q"], i["alpha"]),
    "cn": lambda i: cn(i["q"]),
    "slerp": lambda i: slerp(i["q0"], i["q1"], i["alpha"]),
    "lerp": _lerp,
    "rbt_multiply": lambda i: rbt_mul(i["a"], i["b"]),
    "do_m_to_o_wrt_a": lambda i: rbt_mul(i["a"], rbt_mul(i["m"], rbt_mul(rbt_inv(i["a"]), i["o"]))),
    "rbt_interpolate": _rbt_interpolate,
    "arcball": arcball,
    "rbt_apply": _rbt_apply,
}


def solve(suite: str, case_input: dict):
    """The instructor's answer as plain JSON numbers."""
    out = SOLVE[suite](case_input)

    def plain(v):
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        if isinstance(v, (list, tuple, np.ndarray)):
            return [plain(x) for x in v]
        return float(v)
    return plain(out)


def as_fields(shape: str, answer) -> list[str]:
    """The answer as text for the exercise's fields (six decimals, as a student would type)."""
    row = lambda v: ", ".join(f"{x:.6f}" for x in v)  # noqa: E731
    if shape == "rbt":
        return [row(answer["t"]), row(answer["r"])]
    if shape == "matrix4":  # typed a row at a time
        return [row(r) for r in np.asarray(answer, float)]
    return [row(answer)]
