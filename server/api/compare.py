"""Comparing a student's answer with the expected output, and saying what is wrong.

Two modes (the contract's):

* ``exact``: every number as it is, ``|got − expected| ≤ atol + rtol·|expected|``.
  The sign of a quaternion counts (it matters after ``cn``, and in ``slerp``).
* ``rotation``: ``q`` and ``−q`` are one rotation, so a quaternion passes as
  either sign, and an RBT's ``r`` likewise (its ``t`` element-wise); ``error``
  is then the angle between the rotations in degrees.

An answer that cannot be read (wrong shape, a string, NaN) fails its case
with a message; it is never an error of the request. The message is meant
for a student: when the answer matches a typical mistake (``b·a`` for
``a·b``, scalar last, the long way round) it says so.
"""

from __future__ import annotations

import math

SIGN_MESSAGE = ("right rotation, wrong sign: −q is the same rotation as q, but this exercise checks the "
                "sign (compare=exact); {advice}")
#: What fixes the sign depends on the operation: cn is the advice only where the book applies it;
#: a quaternion built from an angle has its sign fixed by [cos θ/2, sin θ/2 k̂] itself.
SIGN_ADVICE = {
    "make_rotation": "[cos θ/2, sin θ/2 k̂] fixes the sign: check the half angle θ/2 and the axis's direction",
    "from_axis_angle": "[cos θ/2, sin θ/2 k̂/|k̂|] fixes the sign: check the half angle θ/2 and the axis's direction",
    "cn": "cn(q) is −q exactly when q's w is negative, and q itself otherwise",
    "slerp": "slerp takes cn of q1 q0⁻¹ before the power (the short way)",
    "rbt_interpolate": "the rotation's slerp takes cn of r1 r0⁻¹ before the power (the short way)",
    "keyframes": "each slerp takes cn of its quotient before the power (the short way)",
    "arcball": "the arcball's rotation is [0, v1][0, −v0]: check the order and the sign of v0",
}
SIGN_ADVICE_DEFAULT = "check the formula's signs term by term"
SCALAR_LAST = "looks like [x, y, z, w]: QuatLab writes quaternions scalar first, [w, x, y, z]"


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _fits_double(n: int) -> bool:
    try:
        float(n)
    except OverflowError:  # beyond ~1.8e308: JSON allows it, a double cannot hold it
        return False
    return True


def shape_problem(expected, got, where: str = "output"):
    """A message if ``got`` is not shaped like ``expected`` (finite numbers where it has numbers)."""
    if expected is None:
        return None if got is None else f"{where} should be null"
    if _is_num(expected):
        if not _is_num(got):
            return f"{where} should be a number, got {type(got).__name__ if got is not None else 'null'}"
        if isinstance(got, int) and not _fits_double(got):
            return f"{where} is an integer too large for a double; every answer must be a finite number"
        if not math.isfinite(got):
            return f"{where} is NaN or infinite; every answer must be a finite number"
        return None
    if isinstance(expected, (list, tuple)):
        if not isinstance(got, list):
            return f"{where} should be a list of {len(expected)}"
        if len(got) != len(expected):
            return f"{where} should have {len(expected)} entries, got {len(got)}"
        for k, (e, g) in enumerate(zip(expected, got)):
            problem = shape_problem(e, g, f"{where}[{k}]")
            if problem:
                return problem
        return None
    if isinstance(expected, dict):
        if not isinstance(got, dict):
            return f"{where} should be an object with keys {sorted(expected)}"
        for key, e in expected.items():
            if key not in got:
                return f"{where} is missing {key!r}"
            problem = shape_problem(e, got[key], f"{where}.{key}")
            if problem:
                return problem
        return None
    return None


def _pairs(expected, got):
    """(expected, got) number pairs in order (shapes already checked)."""
    if _is_num(expected):
        yield float(expected), float(got)
    elif isinstance(expected, (list, tuple)):
        for e, g in zip(expected, got):
            yield from _pairs(e, g)
    elif isinstance(expected, dict):
        for key, e in expected.items():
            yield from _pairs(e, got[key])


def close(expected, got, atol, rtol) -> tuple[bool, float]:
    """(every element within atol + rtol·|e|, the largest element-wise difference)."""
    ok, worst = True, 0.0
    for e, g in _pairs(expected, got):
        d = abs(g - e)
        worst = max(worst, d)
        if not d <= atol + rtol * abs(e):
            ok = False
    return ok, worst


def _neg(q):
    return [-c for c in q]


def _length(q) -> float:
    return math.sqrt(sum(c * c for c in q))


def _unit(q):
    n = _length(q)
    return [c / n for c in q]


def rotation_angle_deg(p, q) -> float | None:
    """The angle between the rotations of two non-zero quaternions, in degrees (q ~ −q)."""
    np_, nq = _length(p), _length(q)
    if np_ == 0 or nq == 0 or not (math.isfinite(np_) and math.isfinite(nq)):
        return None
    a = [c / np_ for c in p]
    b = [c / nq for c in q]
    if sum(u * v for u, v in zip(a, b)) < 0:
        b = _neg(b)
    # atan2(|a - b|, |a + b|): accurate for tiny and large angles alike (acos is not).
    diff = math.sqrt(sum((u - v) ** 2 for u, v in zip(a, b)))
    summ = math.sqrt(sum((u + v) ** 2 for u, v in zip(a, b)))
    # The unit quaternions are 2·atan2(...) apart on the sphere; the rotations twice that.
    return math.degrees(4.0 * math.atan2(diff, summ))


def _match(kind, expected, got, compare, atol, rtol):
    """(passed, error, negated): the comparison itself, by kind and mode."""
    if compare == "rotation" and kind == "quat":
        ok = close(expected, got, atol, rtol)[0]
        flipped = not ok and close(_neg(expected), got, atol, rtol)[0]
        return ok or flipped, rotation_angle_deg(expected, got), flipped
    if compare == "rotation" and kind == "rbt":
        t_ok = close(expected["t"], got["t"], atol, rtol)[0]
        r_ok = close(expected["r"], got["r"], atol, rtol)[0]
        flipped = not r_ok and close(_neg(expected["r"]), got["r"], atol, rtol)[0]
        return t_ok and (r_ok or flipped), rotation_angle_deg(expected["r"], got["r"]), flipped
    ok, worst = close(expected, got, atol, rtol)
    return ok, worst, False


def _negated(kind, value):
    if kind == "quat":
        return _neg(value)
    if kind == "rbt":
        return {"t": value["t"], "r": _neg(value["r"])}
    return None


def grade_case(suite, case_input, expected, got, compare, atol, rtol, answered=True) -> dict:
    """``{passed, error, message}`` for one answer (``got``) to one case."""
    if not answered:
        return {"passed": False, "error": None, "message": "no answer for this case"}
    problem = shape_problem(expected, got)
    if problem:
        return {"passed": False, "error": None, "message": f"cannot read the answer: {problem}"}
    kind = suite.kind
    passed, error, flipped = _match(kind, expected, got, compare, atol, rtol)
    if error is not None and not math.isfinite(error):
        error = None  # a difference beyond the doubles (got ~ 1e308): no number to report
    if passed:
        return {"passed": True, "error": error,
                "message": "correct (as −q, the same rotation)" if flipped else "correct"}
    return {"passed": False, "error": error, "message": _explain(suite, case_input, expected, got, compare,
                                                                   atol, rtol, error)}


def _explain(suite, case_input, expected, got, compare, atol, rtol, error) -> str:
    kind = suite.kind
    negated = _negated(kind, expected)
    if compare == "exact" and negated is not None and close(negated, got, atol, rtol)[0]:
        return SIGN_MESSAGE.format(advice=SIGN_ADVICE.get(suite.name, SIGN_ADVICE_DEFAULT))
    for wrong, message in suite.hints:
        try:
            guess = wrong(case_input)
        except Exception:  # a hint that does not apply to this input (e.g. undefined axis)
            continue
        if shape_problem(expected, guess) is None and _match(kind, guess, got, compare, atol, rtol)[0]:
            return message
    if kind == "quat" and _match(kind, [expected[1], expected[2], expected[3], expected[0]], got,
                                 compare, atol, rtol)[0]:
        return SCALAR_LAST
    tol = (f"each number may be off by up to {atol:g}" if rtol == 0 else
           f"each number may be off by up to {atol:g} plus {rtol:g} times its expected size")
    if kind == "rbt":
        # Every number names its own quantity: an angle is the angle between the rotations
        # (whatever the mode: ``error`` is the largest element-wise difference in exact mode),
        # a difference of t or r is per number.
        t_ok, t_worst = close(expected["t"], got["t"], atol, rtol)
        r_ok = _match("quat", expected["r"], got["r"], compare, atol, rtol)[0]
        r_text = _r_text(expected["r"], got["r"], compare)
        if t_ok and not r_ok:
            return f"t is right, r is not: {r_text}"
        if r_ok and not t_ok:
            return f"r is right, t is off by up to {t_worst:.3g} ({tol})"
        return f"t and r are both wrong: t is off by up to {t_worst:.3g}, {r_text}"
    if kind == "quat" and compare == "rotation":
        # Same direction (either sign), another length: say so, not "wrong rotation: 0° away".
        if error is not None and any(close(_unit(expected), u, atol, rtol)[0]
                                     for u in (_unit(got), _neg(_unit(got)))):
            return (f"the right rotation, but the quaternion's length is {_length(got):.6g} where "
                    f"{_length(expected):.6g} is expected")
        return f"wrong rotation: {_deg(error)} away from the expected one ({tol})"
    worst = close(expected, got, atol, rtol)[1]
    return f"off by up to {worst:.3g} ({tol})"


def _r_text(expected_r, got_r, compare) -> str:
    """What is wrong with an RBT's r: the angle between the rotations, and in exact mode also
    the largest difference of its numbers (r can be off with no angle: not unit, or −r)."""
    turn = f"the rotations differ by {_deg(rotation_angle_deg(expected_r, got_r))}"
    if compare == "rotation":
        return turn
    return f"{turn}, and r's numbers by up to {close(expected_r, got_r, 0, 0)[1]:.3g}"


def _deg(angle) -> str:
    return "an undefined angle (a zero quaternion)" if angle is None else f"{angle:.4g}°"
