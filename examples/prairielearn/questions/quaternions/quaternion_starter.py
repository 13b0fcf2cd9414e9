"""Chapter 7: quaternions and rigid body transforms. Fill in each function.

Quaternions are lists [w, x, y, z] (scalar first), Cvec4s [x, y, z, w], RBTs
{"t": [x, y, z], "r": [w, x, y, z]}, matrices row-major lists of rows.
"""


def multiply(a, b):
    """The quaternion product a·b."""
    raise NotImplementedError


def inverse(q):
    """q⁻¹ = conj(q) / |q|² (q need not be unit)."""
    raise NotImplementedError


def apply(q, v):
    """The Cvec4 v = [c, w] rotated by the unit quaternion q: [q c q⁻¹, w]."""
    raise NotImplementedError


def make_rotation(axis, angle_deg):
    """makeXRotation/makeYRotation/makeZRotation: axis is "x", "y" or "z"."""
    raise NotImplementedError


def to_matrix(q):
    """The 4×4 rotation matrix of the unit quaternion q."""
    raise NotImplementedError


def cn(q):
    """Conditional negation: −q if w < 0, else q."""
    raise NotImplementedError


def pow(q, alpha):  # noqa: A001 - the book's name
    """q^α: α times the angle about the same axis (no cn)."""
    raise NotImplementedError


def slerp(q0, q1, alpha):
    """pow(cn(q1 q0⁻¹), α) q0."""
    raise NotImplementedError


def lerp(q0, q1, alpha):
    """normalize((1 − α) q0 + α q1), the short way."""
    raise NotImplementedError


def rbt_multiply(a, b):
    """(t1 + r1 t2, r1 r2)."""
    raise NotImplementedError


def rbt_inverse(a):
    """(−r⁻¹ t, r⁻¹)."""
    raise NotImplementedError


def rbt_apply(a, v):
    """[r c + w t, w] for the Cvec4 v = [c, w]."""
    raise NotImplementedError


def mixed_frame(o, e):
    """transFact(O)·linFact(E)."""
    raise NotImplementedError


def do_m_to_o_wrt_a(m, o, a):
    """A M A⁻¹ O."""
    raise NotImplementedError
