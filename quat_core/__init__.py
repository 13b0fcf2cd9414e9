"""quat_core: the mathematics of Gortler's chapter 7, in numpy and plain Python.

Modules, one per idea of the chapter:

* ``quat``          quaternions ``[w, x, y, z]``: product, inverse, apply, matrices,
                    cn, pow, slerp, lerp, blend (re-exported here: ``quat_core.slerp``)
* ``rbt``           rigid body transforms ``RigTForm(t, r) = T(t) R(r)``, mixed_frame,
                    do_m_to_o_wrt_a, interpolation, Catmull-Rom
* ``euler``         XYZ Euler angles, and their (bad) interpolation
* ``interpolation`` the chapter's comparison: matrix lerp, Euler, slerp, lerp, and
                    frame changes to test invariance
* ``projection``    the course's perspective projection, and eye space <-> pixels
* ``arcball``       a mouse drag as a rotation on a ball around a centre
* ``motion``        the motion callback: a drag moves a frame (arcball or ego, A M A^-1 O)
* ``scene``         "Hello World 3D": ground, two cubes, a sky camera, as one JSON state
* ``errors``        one exception per kind of bad input, each with the API's 422 ``type``

Every function takes single values as lists/tuples (and returns tuples, on a
plain-Python path) or numpy arrays of shape ``(..., 4)`` (and returns arrays).
Inputs are never modified.

>>> import quat_core as qc
>>> [round(c, 12) for c in qc.slerp(qc.IDENTITY, qc.make_x_rotation(90), 0.5)]
[0.923879532511, 0.382683432365, 0.0, 0.0]
"""

from . import errors, euler, interpolation, quat, rbt
from .errors import (NonFiniteError, NotRotationError, NotUnitError, OutOfRangeError, QuatError,
                     ShapeError, UndefinedAxisError, ZeroNormError)
from .quat import (IDENTITY, apply, blend, cn, conjugate, from_axis_angle, from_matrix, inverse,
                   lerp, make_rotation, make_x_rotation, make_y_rotation, make_z_rotation,
                   multiply, norm, normalize, pow, slerp, to_axis_angle, to_matrix)
from .rbt import RigTForm

__all__ = [
    "errors", "euler", "interpolation", "quat", "rbt", "RigTForm",
    "QuatError", "ShapeError", "NonFiniteError", "ZeroNormError", "NotUnitError",
    "NotRotationError", "UndefinedAxisError", "OutOfRangeError",
    "IDENTITY", "apply", "blend", "cn", "conjugate", "from_axis_angle", "from_matrix",
    "inverse", "lerp", "make_rotation", "make_x_rotation", "make_y_rotation",
    "make_z_rotation", "multiply", "norm", "normalize", "pow", "slerp", "to_axis_angle",
    "to_matrix",
]
