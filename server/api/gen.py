"""The grading case generator ``quatlab-gen-1``: the same cases on every machine, forever.

A case is a function of ``(suite, seed, index)`` alone. Its k-th random number is

    u_k = top 53 bits of SHA-256("quatlab-gen-1\\0" suite "\\0" seed "\\0" index "\\0" k) / 2**53

a float in [0, 1) that no library version can change (unlike ``random`` or
numpy's generators, which promise no stream stability). Everything built from
the u_k uses only ``+ - * /``, ``sqrt`` and ``round`` -- operations IEEE 754
rounds exactly -- never ``sin``/``cos``, whose last bit varies between C
libraries. Because case ``i`` does not depend on ``n``, the first k cases of n
are the k cases of k.

Changing anything here changes the cases: bump :data:`GENERATOR` then.
"""

from __future__ import annotations

import hashlib
import math

GENERATOR = "quatlab-gen-1"

#: |cos(half-angle)| below this is within 1 degree of a 180-degree transition,
#: where the short way is a coin toss (cn flips on rounding): such draws are redrawn.
#: (= sin(0.5 degrees), written out so that no libm is involved.)
NEAR_HALF_TURN = 0.008726535498373935


class Draws:
    """The random numbers of one case, drawn in order."""

    def __init__(self, suite: str, seed: int, index: int):
        self._prefix = f"{GENERATOR}\0{suite}\0{seed}\0{index}\0".encode()
        self._k = 0

    def uniform(self, lo: float = 0.0, hi: float = 1.0) -> float:
        digest = hashlib.sha256(self._prefix + str(self._k).encode()).digest()
        self._k += 1
        u = (int.from_bytes(digest[:8], "big") >> 11) / 9007199254740992.0  # 2**53
        return lo + (hi - lo) * u

    def number(self, lo: float, hi: float, digits: int = 3) -> float:
        """A uniform number rounded to ``digits`` decimals (readable in a test case)."""
        return round(self.uniform(lo, hi), digits) + 0.0  # + 0.0: no -0.0

    def integer(self, lo: int, hi: int) -> int:
        """A whole number in [lo, hi]."""
        return lo + min(int(self.uniform() * (hi - lo + 1)), hi - lo)

    def choice(self, options):
        return options[self.integer(0, len(options) - 1)]

    def vec3(self, scale: float = 5.0) -> list:
        return [self.number(-scale, scale) for _ in range(3)]

    def quat(self) -> list:
        """Any quaternion (not unit), components in [-2, 2], norm at least 0.2."""
        while True:
            q = [self.number(-2.0, 2.0) for _ in range(4)]
            if sum(c * c for c in q) >= 0.04:
                return q

    def unit_quat(self, digits: int | None = 7) -> list:
        """A unit quaternion, uniform in direction (rejection from the 4-cube, then normalized).

        Rounded to ``digits`` decimals for readability (7 keeps the norm within 2e-7 of 1,
        well inside the API's 1e-6), or exact to the last bit with ``digits=None``.
        """
        while True:
            q = [self.uniform(-1.0, 1.0) for _ in range(4)]
            n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]
            if 0.01 <= n2 <= 1.0:
                n = math.sqrt(n2)
                return [c / n if digits is None else round(c / n, digits) + 0.0 for c in q]

    def unit_quat_away_from_half_turn(self) -> list:
        """A unit quaternion whose w is not within a degree of 0 (cn's sign is clear)."""
        while True:
            q = self.unit_quat()
            if abs(q[0]) >= NEAR_HALF_TURN:
                return q

    def unit_pair(self) -> tuple[list, list]:
        """Two unit quaternions whose transition q1 q0⁻¹ is not within a degree of 180."""
        q0 = self.unit_quat()
        while True:
            q1 = self.unit_quat()
            if abs(sum(a * b for a, b in zip(q0, q1))) >= NEAR_HALF_TURN:
                return q0, q1

    def small_rotation(self, max_component: float = 0.2) -> list:
        """A unit quaternion near the identity (a turn of at most about 2·asin(0.35) ≈ 40°)."""
        q = [1.0] + [self.uniform(-max_component, max_component) for _ in range(3)]
        n = math.sqrt(sum(c * c for c in q))
        return [round(c / n, 7) + 0.0 for c in q]

    def rbt(self, scale: float = 5.0) -> dict:
        return {"t": self.vec3(scale), "r": self.unit_quat()}


def rotation_matrix(q) -> list:
    """The 3x3 matrix of a unit quaternion, by arithmetic only (part of the generator)."""
    w, x, y, z = q
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]
