"""The exceptions quat_core raises, one per way an input can be wrong.

Each carries a ``type``: the machine-readable name the HTTP API puts in its 422
reply (``zero_norm``, ``not_unit``, ...). Messages are written for a student:
they say what was wrong and what to do about it.
"""


class QuatError(ValueError):
    """Base class: an input quat_core cannot work with."""

    type = "value_error"


class ShapeError(QuatError):
    """Wrong number of components, or something that is not a number."""

    type = "shape"


class NonFiniteError(QuatError):
    """NaN or infinity where a real number is needed."""

    type = "finite_number"


class ZeroNormError(QuatError):
    """A quaternion or axis too close to zero to be normalized or inverted."""

    type = "zero_norm"


class NotUnitError(QuatError):
    """A quaternion that should be unit length (a rotation) is not."""

    type = "not_unit"


class NotRotationError(QuatError):
    """A matrix that should be a rotation (or rigid motion) is not."""

    type = "not_rotation"


class UndefinedAxisError(QuatError):
    """``pow`` of ``[-1, 0, 0, 0]`` to a non-integer power: no axis to turn about."""

    type = "undefined_axis"


class OutOfRangeError(QuatError):
    """A parameter outside the values the operation accepts."""

    type = "out_of_range"
