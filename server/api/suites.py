"""The grading suites: which endpoint each grades and how its cases are drawn.

A suite is an exercise: "write ``slerp``". Its cases are bodies for its
endpoint, drawn by ``gen`` from (suite, seed, index); the expected output is
that endpoint's ``result``, computed by the very handler that serves it.
``kind`` says how ``compare="rotation"`` reads an output: a quaternion
(``q`` or ``-q``), an RBT (``r`` up to sign, ``t`` element-wise) or a plain
value (element-wise). ``hints`` are typical wrong answers, each with the
message a student gets when their answer matches it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from quat_core import keyframes as KF
from quat_core import arcball as AB
from quat_core import quat as Q
from quat_core import rbt as R

from . import gen
from ._ops import ROUTES


@dataclass(frozen=True)
class Suite:
    name: str
    op: str  #: the name of the endpoint graded ("quat.slerp"; its path with "." for "/")
    description: str
    make: Callable[[gen.Draws], dict]  #: one case's input body
    kind: str = "value"  #: "quat", "rbt" or "value"
    hints: tuple = field(default=())  #: (wrong_answer(input) -> output, message)

    @property
    def entry(self):
        """The graded endpoint's registered operation (batchable or not, e.g. /keyframes/sample)."""
        return ROUTES["/" + self.op.replace(".", "/")]

    @property
    def endpoint(self) -> str:
        return self.entry.path

    def __reduce__(self):  # pickled by name, for the worker processes (its functions are lambdas)
        return (named, (self.name,))

    def case(self, seed: int, index: int) -> dict:
        return {"id": f"{self.name}-{index}", "input": self.make(gen.Draws(self.name, seed, index))}

    def expected(self, case_input: dict):
        entry = self.entry
        return entry.handler(entry.body.model_validate(case_input))["result"]


def _rbt(d):
    return (d["t"], d["r"])


def _rbt_out(a):
    return {"t": list(a.t), "r": list(a.r)}


def _viewport(d: gen.Draws) -> dict:
    return d.choice([{"width": 640, "height": 480}, {"width": 800, "height": 600},
                     {"width": 512, "height": 512}, {"width": 480, "height": 640}])


def _pixel(d: gen.Draws, vp: dict) -> list:
    return [d.integer(0, vp["width"] - 1), d.integer(0, vp["height"] - 1)]


def _eye(d: gen.Draws) -> dict:
    return {"t": [d.number(-1, 1), d.number(-1, 1), d.number(4, 8)], "r": d.small_rotation()}


def _motion(d: gen.Draws) -> dict:
    vp = _viewport(d)
    mode = d.choice(["arcball_on_object", "arcball_on_world", "ego"])
    eye = _eye(d)
    # An object of its own for arcball_on_object; ego and arcball_on_world move the eye.
    target = ({"t": [d.number(-1.5, 1.5), d.number(-1, 1), d.number(-1, 1)], "r": d.unit_quat()}
              if mode == "arcball_on_object" else eye)
    p0 = _pixel(d, vp)
    p1 = [p0[0] + d.integer(-40, 40), p0[1] + d.integer(-40, 40)]
    return {"viewport": vp, "eye": eye, "target": target, "mode": mode,
            "arcball": d.choice([True, True, False]), "button": d.choice(["left", "left", "right", "middle"]),
            "from": p0, "to": p1}


def _arcball(d: gen.Draws) -> dict:
    vp = _viewport(d)
    p0 = _pixel(d, vp)
    return {"viewport": vp, "eye": _eye(d), "center": [d.number(-1, 1), d.number(-1, 1), d.number(-1, 1)],
            "from": p0, "to": [p0[0] + d.integer(-60, 60), p0[1] + d.integer(-60, 60)]}


def _keyframes(d: gen.Draws) -> dict:
    """4 to 6 keyframes of 1 to 3 RBTs, each rotation a turn of at most about 40 degrees from the
    one before (so no transition is near a half turn, where cn's choice would be a coin toss), and
    3 to 5 times in the playback [1, m - 2], by linear or Catmull-Rom."""
    m, n = d.integer(4, 6), d.integer(1, 3)
    rs = [d.unit_quat() for _ in range(n)]
    frames = []
    for _ in range(m):
        frames.append([{"t": d.vec3(), "r": r} for r in rs])
        rs = [[round(c, 9) for c in Q.normalize(Q.multiply(d.small_rotation(0.35), r))] for r in rs]
    return {"keyframes": frames, "method": d.choice(["linear", "catmull_rom"]),
            "t": [d.number(1, m - 2) for _ in range(d.integer(3, 5))]}


def _keyframes_linear(i):  # a Catmull-Rom case answered by the linear method
    if i["method"] != "catmull_rom":
        raise ValueError("not a Catmull-Rom case")
    return [[_rbt_out(a) for a in row] for row in
            KF.sample([[_rbt(a) for a in k] for k in i["keyframes"]], i["t"], "linear")]


def _slerp_no_cn(i):  # the long way: pow(q1 q0^-1, a) q0 without cn
    return list(Q.multiply(Q.pow(Q.multiply(i["q1"], Q.conjugate(i["q0"])), i["alpha"]), i["q0"]))


def _arcball_with(i, shift=(0.0, 0.0), flip_y=False):
    # The drag's pixels moved (shift, or y read as y_gl) so that the reference
    # computes what a student with that slip computes.
    h = i["viewport"]["height"]
    px = [[x + shift[0], (h - 1 - y if flip_y else y) + shift[1]] for x, y in (i["from"], i["to"])]
    return list(AB.arcball(i["viewport"]["width"], h, _rbt(i["eye"]), i["center"], *px).quat)


_ARCBALL_HINTS = (
    (lambda i: list(Q.conjugate(_arcball_with(i))),
     "this is the inverse rotation, [0, v0][0, −v1]: the end point v1 comes first, q = [0, v1][0, −v0]"),
    (lambda i: _arcball_with(i, flip_y=True),
     "the pixels' y is not flipped: the window's y grows downwards, GL's upwards, y_gl = h − 1 − y"),
    (lambda i: _arcball_with(i, shift=(-0.5, 0.5)),
     "half a pixel off: the window's centre is at ((w − 1)/2, (h − 1)/2), not (w/2, h/2)"),
)


def _cn_w_only(i):
    w, x, y, z = i["q"]
    if w >= 0:
        raise ValueError("cn leaves this q as it is")
    return [-w, x, y, z]


def _rbt_interp(i, alpha, long_way=False):  # lerp of t, slerp of r (without cn: the long way)
    a0, a1 = i["a0"], i["a1"]
    t = [(1 - alpha) * u + alpha * v for u, v in zip(a0["t"], a1["t"])]
    r = (_slerp_no_cn({"q0": a0["r"], "q1": a1["r"], "alpha": alpha}) if long_way
         else list(Q.slerp(a0["r"], a1["r"], alpha)))
    return {"t": t, "r": r}


SUITES: dict[str, Suite] = {s.name: s for s in [
    Suite("multiply", "quat.multiply", "the quaternion product a·b",
          lambda d: {"a": d.quat(), "b": d.quat()}, "quat",
          ((lambda i: list(Q.multiply(i["b"], i["a"])),
            "this is b·a: the product is not commutative, the cross product c1×c2 changes sign"),)),
    Suite("inverse", "quat.inverse", "q⁻¹ = conj(q)/|q|² (q not unit)",
          lambda d: {"q": d.quat()}, "quat",
          ((lambda i: list(Q.conjugate(i["q"])), "this is conj(q): for a non-unit q divide by |q|² too"),)),
    Suite("conjugate", "quat.conjugate", "[w, −x, −y, −z]", lambda d: {"q": d.quat()}, "quat"),
    Suite("normalize", "quat.normalize", "q/|q|", lambda d: {"q": d.quat()}, "quat"),
    Suite("apply", "quat.apply", "rotate a Cvec4 [c, w] by q (w copied through)",
          lambda d: {"q": d.unit_quat(), "v": d.vec3() + [float(d.integer(0, 1))]}, "value",
          ((lambda i: list(Q.apply(Q.conjugate(i["q"]), i["v"])),
            "this is the rotation by q⁻¹: compute q [0, c] q⁻¹, in that order"),)),
    Suite("make_rotation", "quat.make_rotation", "makeX/Y/ZRotation(θ) = [cos θ/2, sin θ/2 · axis]",
          lambda d: {"axis": d.choice(["x", "y", "z"]), "angle_deg": d.number(-360, 360, 2)}, "quat",
          ((lambda i: list(Q.make_rotation(i["axis"], 2 * i["angle_deg"])),
            "this turns by 2θ: the quaternion holds the half-angle, cos(θ/2) and sin(θ/2)"),)),
    Suite("from_axis_angle", "quat.from_axis_angle", "[cos θ/2, sin θ/2 · axis/|axis|]",
          lambda d: {"axis": d.vec3(2), "angle_deg": d.number(-360, 360, 2)}, "quat"),
    Suite("to_axis_angle", "quat.to_axis_angle", "axis and angle θ = 2·atan2(|xyz|, w)",
          lambda d: {"q": d.unit_quat()}),
    Suite("to_matrix", "quat.to_matrix", "the 4×4 rotation matrix of q", lambda d: {"q": d.unit_quat()},
          "value",
          ((lambda i: [list(r) for r in zip(*Q.to_matrix(i["q"]))],
            "this is the transpose (the inverse rotation): rows and columns are swapped; "
            "QuatLab matrices are row-major m[row][col] for column vectors"),)),
    Suite("from_matrix", "quat.from_matrix", "the unit quaternion (w ≥ 0) of a 3×3 rotation matrix",
          lambda d: {"matrix": gen.rotation_matrix(d.unit_quat(digits=None))}, "quat"),
    Suite("cn", "quat.cn", "conditional negation: −q if w < 0",
          lambda d: {"q": d.unit_quat_away_from_half_turn()}, "quat",
          ((_cn_w_only, "cn negates the whole quaternion, w and x, y, z: −q, not [−w, x, y, z]"),)),
    Suite("pow", "quat.pow", "q^α: α times the angle about the same axis",
          lambda d: {"q": d.unit_quat_away_from_half_turn(), "alpha": d.number(-2, 2)}, "quat",
          ((lambda i: list(Q.pow(Q.cn(i["q"]), i["alpha"])),
            "you applied cn first: pow itself does not pick the short way (slerp does, with cn)"),)),
    Suite("slerp", "quat.slerp", "pow(cn(q1 q0⁻¹), α) q0",
          lambda d: dict(zip(("q0", "q1"), d.unit_pair()), alpha=d.number(0, 1)), "quat",
          ((_slerp_no_cn, "this is the long way round: apply cn to the transition q1 q0⁻¹ before pow"),)),
    Suite("lerp", "quat.lerp", "normalize((1−α) q0 + α q1), the short way",
          lambda d: dict(zip(("q0", "q1"), d.unit_pair()), alpha=d.number(0, 1)), "quat",
          ((lambda i: list(Q.lerp(i["q0"], i["q1"], i["alpha"], short_way=False)),
            "the long way round: negate q1 first when q0·q1 < 0"),)),
    Suite("rbt_multiply", "rbt.multiply", "(t1 + r1 t2, r1 r2)",
          lambda d: {"a": d.rbt(), "b": d.rbt()}, "rbt",
          ((lambda i: {"t": [u + v for u, v in zip(i["a"]["t"], i["b"]["t"])],
                       "r": list(Q.multiply(i["a"]["r"], i["b"]["r"]))},
            "t1 + t2 is not enough: the second translation turns with r1, t = t1 + r1 t2"),)),
    Suite("rbt_inverse", "rbt.inverse", "(−r⁻¹ t, r⁻¹)", lambda d: {"a": d.rbt()}, "rbt",
          ((lambda i: {"t": [-c for c in i["a"]["t"]], "r": list(Q.inverse(i["a"]["r"]))},
            "−t is not enough: the inverse translation is −r⁻¹ t"),)),
    Suite("rbt_apply", "rbt.apply", "[r c + w t, w]",
          lambda d: {"a": d.rbt(), "v": d.vec3() + [float(d.integer(0, 1))]}, "value",
          ((lambda i: list(R.apply(_rbt(i["a"]), i["v"][:3] + [1.0]))[:3] + [i["v"][3]],
            "a vector (w = 0) is not translated: [r c + w t, w]"),)),
    Suite("rbt_to_matrix", "rbt.to_matrix", "the 4×4 matrix T(t) R(r) of an RBT (rigTFormToMatrix)",
          lambda d: {"a": d.rbt()}, "value",
          ((lambda i: [list(row) for row in R.to_matrix((i["a"]["t"], Q.conjugate(i["a"]["r"])))],
            "the rotation block is transposed (the inverse rotation): QuatLab matrices are row-major "
            "m[row][col] for column vectors, the translation in the last column"),
           (lambda i: [list(row) for row in zip(*R.to_matrix(_rbt(i["a"])))],
            "this is the transpose: the translation belongs in the last column, not the last row"))),
    Suite("mixed_frame", "rbt.mixed_frame", "transFact(O)·linFact(E) = (O.t, E.r)",
          lambda d: {"o": d.rbt(), "e": d.rbt()}, "rbt",
          ((lambda i: _rbt_out(R.mixed_frame(_rbt(i["e"]), _rbt(i["o"]))),
            "O and E are swapped: the mixed frame has O's origin and E's axes"),)),
    Suite("do_m_to_o_wrt_a", "rbt.do_m_to_o_wrt_a", "A M A⁻¹ O",
          lambda d: {"m": d.rbt(1), "o": d.rbt(), "a": d.rbt()}, "rbt",
          ((lambda i: _rbt_out(R.multiply(R.multiply(R.inverse(_rbt(i["a"])), _rbt(i["m"])),
                                          R.multiply(_rbt(i["a"]), _rbt(i["o"])))),
            "this is A⁻¹ M A O: the motion is expressed in A, so it is A M A⁻¹ O"),)),
    Suite("rbt_interpolate", "rbt.interpolate", "lerp of t, slerp of r",
          lambda d: (lambda p: {"a0": {"t": d.vec3(), "r": p[0]}, "a1": {"t": d.vec3(), "r": p[1]},
                                "alpha": d.number(0, 1)})(d.unit_pair()), "rbt",
          ((lambda i: _rbt_interp(i, i["alpha"], long_way=True),
            "r went the long way round: slerp applies cn to the transition r1 r0⁻¹ before pow"),
           (lambda i: _rbt_interp(i, 1 - i["alpha"]),
            "α is reversed: α = 0 gives a0 and α = 1 gives a1, t = (1 − α) t0 + α t1"))),
    Suite("keyframes", "keyframes.sample", "the animator's frames at times t: linear or Catmull-Rom",
          _keyframes, "value",
          ((_keyframes_linear, "this is linear interpolation (lerp t, slerp r between k_i and k_i+1): "
                               "Catmull-Rom goes through the Bézier control points d and e of each segment"),)),
    Suite("arcball", "arcball", "the arcball rotation [0, v1][0, −v0] of a drag", _arcball, "quat",
          _ARCBALL_HINTS),
    Suite("motion", "motion", "one event of the motion callback: the moved target", _motion, "rbt"),
]}


def named(name: str) -> Suite:
    """The suite called ``name`` (how a Suite is unpickled in a worker process)."""
    return SUITES[name]
