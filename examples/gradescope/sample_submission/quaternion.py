"""A student's quaternion functions (Gortler ch. 7), graded by ../run_autograder.

Plain Python, no libraries: quaternions are lists [w, x, y, z], vectors
[x, y, z], Cvec4s [x, y, z, w], RBTs dicts {"t": [x, y, z], "r": [w, x, y, z]},
matrices row-major lists of rows. Each function is named after the QuatLab
grading suite that checks it and takes that suite's case input as keyword
arguments.
"""

import math


def multiply(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return [w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 + y1 * w2 + z1 * x2 - x1 * z2,
            w1 * z2 + z1 * w2 + x1 * y2 - y1 * x2]


def conjugate(q):
    return [q[0], -q[1], -q[2], -q[3]]


def inverse(q):
    n2 = sum(c * c for c in q)
    return [c / n2 for c in conjugate(q)]


def apply(q, v):
    c = [0.0, v[0], v[1], v[2]]
    r = multiply(multiply(q, c), inverse(q))
    return [r[1], r[2], r[3], v[3]]


def make_rotation(axis, angle_deg):
    h = math.radians(angle_deg) / 2
    q = [math.cos(h), 0.0, 0.0, 0.0]
    q["xyz".index(axis) + 1] = math.sin(h)
    return q


def to_matrix(q):
    n2 = sum(c * c for c in q)
    w, x, y, z = q
    s = 2.0 / n2
    return [[1 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y), 0.0],
            [s * (x * y + w * z), 1 - s * (x * x + z * z), s * (y * z - w * x), 0.0],
            [s * (x * z - w * y), s * (y * z + w * x), 1 - s * (x * x + y * y), 0.0],
            [0.0, 0.0, 0.0, 1.0]]


def cn(q):
    return [-c for c in q] if q[0] < 0 else list(q)


def pow(q, alpha):  # noqa: A001 - the book's name
    w, x, y, z = q
    s = math.sqrt(x * x + y * y + z * z)
    if s == 0:
        return [math.cos(alpha * math.pi), 0.0, 0.0, 0.0] if w < 0 else [1.0, 0.0, 0.0, 0.0]
    phi = math.atan2(s, w)  # half-angle; atan2, not acos, keeps tiny angles
    k = math.sin(alpha * phi) / s
    return [math.cos(alpha * phi), x * k, y * k, z * k]


def slerp(q0, q1, alpha):
    return multiply(pow(cn(multiply(q1, inverse(q0))), alpha), q0)


def lerp(q0, q1, alpha):
    if sum(a * b for a, b in zip(q0, q1)) < 0:
        q1 = [-c for c in q1]
    m = [(1 - alpha) * a + alpha * b for a, b in zip(q0, q1)]
    n = math.sqrt(sum(c * c for c in m))
    return [c / n for c in m]


def _rotate(r, t):
    return apply(r, list(t) + [0.0])[:3]


def rbt_multiply(a, b):
    rt = _rotate(a["r"], b["t"])
    return {"t": [u + v for u, v in zip(a["t"], rt)], "r": multiply(a["r"], b["r"])}


def rbt_inverse(a):
    ri = inverse(a["r"])
    return {"t": [-c for c in _rotate(ri, a["t"])], "r": ri}


def rbt_apply(a, v):
    rc = _rotate(a["r"], v[:3])
    return [c + v[3] * t for c, t in zip(rc, a["t"])] + [v[3]]


def rbt_to_matrix(a):
    m = to_matrix(a["r"])
    for i in range(3):
        m[i][3] = a["t"][i]
    return m


def mixed_frame(o, e):
    return {"t": list(o["t"]), "r": list(e["r"])}


def do_m_to_o_wrt_a(m, o, a):
    return rbt_multiply(rbt_multiply(a, m), rbt_multiply(rbt_inverse(a), o))
