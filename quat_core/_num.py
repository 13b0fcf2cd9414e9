"""One template for every formula, on two kinds of number.

A formula of quat_core is written once, on *components* (the ``w, x, y, z`` of a
quaternion, the rows of a matrix), with the backend ``xp`` as its first argument.
A public function picks the backend, validates its inputs and runs the formula::

    def normalize(q):
        xp = backend(q)
        return xp.run(F.normalize, xp.vec(q, 4, "q"))

* ``PY`` when every input is a plain list, tuple or number: the components are
  Python floats and the formula runs with ``math`` -- no numpy call at all, so a
  single product costs well under a microsecond. A result comes back as a tuple
  of floats (ints in, floats out).
* ``NP`` when any input is a numpy array: the components are arrays and the same
  formula runs element-wise, broadcasting as numpy does; the result is an array.

What a formula returns decides the shape of the result: a tuple of components is
a vector (a tuple; an array ``(..., k)``), a tuple of rows is a matrix (a tuple of
row tuples; an array ``(..., n, m)``), and a lone component is a number (a float;
an array ``(...)``). ``run`` refuses a result that is not finite: where a true
result lies beyond double precision (``|x| > 1.8e308``) the answer is
``OutOfRangeError``, never an inf or a NaN. Inputs are never modified.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .errors import NonFiniteError, OutOfRangeError, QuatError, ShapeError

#: Elements per block in NP.run: small enough that a block's temporaries stay in cache.
CHUNK = 8192

_isfinite = math.isfinite
_NO = object()  # "no argument" in PY.run


def _beyond_double() -> OutOfRangeError:
    return OutOfRangeError(
        "the result is beyond the range of double precision (|x| > 1.8e308); "
        "give smaller numbers")


def _too_big(name: str) -> OutOfRangeError:
    return OutOfRangeError(f"{name} holds a number too large for a double (|x| > 1.8e308)")


# ---------------------------------------------------------------- validating single values

def _floats(value, n: int, name: str) -> tuple:
    """A plain sequence of ``n`` finite real numbers, as a tuple of floats.

    Kept lean: it runs on every single-value call. The sum of the raw values refuses a
    non-number (TypeError, also from isfinite of a sum of strings) or an int beyond
    double range (OverflowError), and is finite when every value is, but for a
    huge-but-finite overflow of the sum itself: that one gets a second look.
    """
    try:
        if n == 4:
            w, x, y, z = value
            if _isfinite(w + x + y + z):
                return (w * 1.0, x * 1.0, y * 1.0, z * 1.0)  # ints to floats; -0.0 stays
        elif len(value) == n and _isfinite(sum(value)):
            return tuple(map(float, value))
        out = tuple(map(float, value))
    except OverflowError:
        raise _too_big(name) from None
    except (TypeError, ValueError):
        out = None
    if out is None or len(out) != n:
        try:
            count = len(value)
        except TypeError:
            count = n
        if count != n:
            raise ShapeError(f"{name} must have {n} numbers, got {count}") from None
        raise ShapeError(f"{name} must be a list of {n} numbers") from None
    if all(map(_isfinite, out)):
        return out
    raise NonFiniteError(f"{name} contains NaN or infinity; give finite numbers")


def _number(value, name: str) -> float:
    """A finite real parameter (alpha, an angle) as a float."""
    try:
        f = float(value)
    except OverflowError:
        raise _too_big(name) from None
    except (TypeError, ValueError):
        raise ShapeError(f"{name} must be a number") from None
    if not _isfinite(f):
        raise NonFiniteError(f"{name} must be a finite number, got {f}")
    return f


def _checked_py(r):
    """A single-value result, checked to be finite (see the module doc for its shapes)."""
    if type(r) is tuple:
        cells = [c for row in r for c in row] if r and type(r[0]) is tuple else r
        if _isfinite(sum(cells)) or all(map(_isfinite, cells)):
            return r
    elif _isfinite(r):
        return r
    raise _beyond_double()


# ---------------------------------------------------------------- validating arrays

def _array(value, n: int, name: str) -> np.ndarray:
    """An array of shape (..., n) of finite floats (a read-only view if possible)."""
    try:
        arr = np.asarray(value, dtype=float)
    except OverflowError:
        raise _too_big(name) from None
    if arr.ndim == 0 or arr.shape[-1] != n:
        raise ShapeError(f"{name} must have shape (..., {n}), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise NonFiniteError(f"{name} contains NaN or infinity; give finite numbers")
    return arr


def matrix_array(value, name: str, sizes=(3, 4)):
    """(array of shape (..., n, n) of finite floats, n) for n in sizes."""
    try:
        arr = np.asarray(value, dtype=float)
    except OverflowError:
        raise _too_big(name) from None
    if arr.ndim < 2 or arr.shape[-1] != arr.shape[-2] or arr.shape[-1] not in sizes:
        shapes = " or ".join(f"(..., {n}, {n})" for n in sizes)
        raise ShapeError(f"{name} must have shape {shapes}, got {arr.shape}")
    if not np.isfinite(arr).all():
        raise NonFiniteError(f"{name} contains NaN or infinity; give finite numbers")
    return arr, arr.shape[-1]


class Parts(NamedTuple):
    """An array argument of ``NP.run``: ``array`` split into components along its last axes.

    ``parts`` is ``(n,)`` for a vector (n components) or ``(n, m)`` for a matrix
    (n rows of m components).
    """

    array: np.ndarray
    parts: tuple


def _batch_shape(arg) -> tuple:
    if type(arg) is Parts:
        return arg.array.shape[:arg.array.ndim - len(arg.parts)]
    return np.shape(arg)


def _components(arg):
    """What a formula sees of one argument: component tuples (or rows), or the value as is."""
    if type(arg) is not Parts:
        return arg
    a = arg.array
    if len(arg.parts) == 1:
        return tuple(a[..., i] for i in range(arg.parts[0]))
    n, m = arg.parts
    return tuple(tuple(a[..., i, j] for j in range(m)) for i in range(n))


def _flat(arg, shape, total):
    """``arg`` broadcast to the batch ``shape`` and flattened: (total, cells) or (total,)."""
    if type(arg) is Parts:
        cells = math.prod(arg.parts)
        a = np.broadcast_to(arg.array, shape + arg.parts).reshape(total, cells)
        return Parts(a, arg.parts)
    if isinstance(arg, np.ndarray):
        return np.broadcast_to(arg, shape).reshape(total)
    return arg


def _block(arg, i, j):
    """Elements i..j of a flattened argument, as its formula sees them."""
    if type(arg) is Parts:
        cols = arg.array[i:j].T.copy()  # contiguous components: each ufunc streams in cache
        if len(arg.parts) == 1:
            return tuple(cols)
        n, m = arg.parts
        return tuple(tuple(cols[r * m + c] for c in range(m)) for r in range(n))
    if isinstance(arg, np.ndarray):
        return arg[i:j]
    return arg


def _cells(result):
    """(list of component arrays, trailing shape) of what a formula returned."""
    if type(result) is tuple:
        if result and type(result[0]) is tuple:
            return [c for row in result for c in row], (len(result), len(result[0]))
        return list(result), (len(result),)
    return [result], ()


# ---------------------------------------------------------------- the two backends

class _Py:
    """Backend for single values: Python floats and the math module."""

    sqrt = staticmethod(math.sqrt)
    sin = staticmethod(math.sin)
    cos = staticmethod(math.cos)
    atan2 = staticmethod(math.atan2)
    floor = staticmethod(math.floor)
    fmod = staticmethod(math.fmod)
    radians = staticmethod(math.radians)
    degrees = staticmethod(math.degrees)
    abs = staticmethod(abs)
    vec = staticmethod(_floats)
    number = staticmethod(_number)

    @staticmethod
    def hypot3(x, y, z):
        return math.hypot(x, y, z)

    @staticmethod
    def where(cond, a, b):
        return a if cond else b

    isfinite = staticmethod(math.isfinite)

    any = all = bool  # (a class as attribute: no method binding)

    @staticmethod
    def first_failing(q, ok):
        """The components of q where ``ok`` is false (for an error message)."""
        return q

    @staticmethod
    def fmax(a, b):
        return a if a > b else b

    @staticmethod
    def max_abs(*values):
        return max(map(abs, values))

    @staticmethod
    def pow2_exponent(m):
        """The exponent e with ``m = f 2^e``, ``0.5 <= f < 1`` (0 for m = 0)."""
        return math.frexp(m)[1]

    ldexp = staticmethod(math.ldexp)

    @staticmethod
    def matrix(value, name: str, sizes=(3, 4)):
        """(rows of a 3x3 or 4x4 matrix as tuples of floats, n)."""
        try:
            n = len(value)
        except TypeError:
            raise ShapeError(f"{name} must be a 3x3 or 4x4 list of rows") from None
        if n not in sizes:
            allowed = " or ".join(f"{k}x{k}" for k in sizes)
            raise ShapeError(f"{name} must be {allowed}, got {n} rows")
        return tuple(_floats(row, n, f"{name} row {i}") for i, row in enumerate(value)), n

    @staticmethod
    def run(formula, a, b=_NO, c=_NO, *more):
        """``formula(PY, *args)``, checked to be finite."""
        # Up to three arguments are passed without * (which costs a tenth of a product).
        try:
            if b is _NO:
                r = formula(PY, a)
            elif c is _NO:
                r = formula(PY, a, b)
            else:
                r = formula(PY, a, b, c, *more)
        except (ValueError, OverflowError) as e:
            if isinstance(e, QuatError):
                raise
            raise _beyond_double() from None  # math.sin(inf): "math domain error"
        try:
            if _isfinite(sum(r)):  # the hot case, a vector: one sum checks it
                return r
        except TypeError:  # a matrix (rows) or a number
            pass
        return _checked_py(r)

    @staticmethod
    def split(v, n: int):
        """(the first n components of a result, the rest: a number if only one is left)."""
        return v[:n], (v[n] if len(v) == n + 1 else v[n:])

    @staticmethod
    def unstack(v):
        """A result's components, one value each."""
        return v

    @staticmethod
    def no_axis(axis):
        """``None`` for an axis of zeros (the contract's "no axis"), else the axis."""
        return None if axis == (0.0, 0.0, 0.0) else axis


class _Np:
    """Backend for arrays of shape (..., n): numpy ufuncs, element-wise."""

    sqrt = staticmethod(np.sqrt)
    sin = staticmethod(np.sin)
    cos = staticmethod(np.cos)
    atan2 = staticmethod(np.arctan2)
    floor = staticmethod(np.floor)
    fmod = staticmethod(np.fmod)
    radians = staticmethod(np.radians)
    degrees = staticmethod(np.degrees)
    where = staticmethod(np.where)
    fmax = staticmethod(np.fmax)
    abs = staticmethod(np.abs)
    ldexp = staticmethod(np.ldexp)

    @staticmethod
    def hypot3(x, y, z):
        return np.hypot(np.hypot(x, y), z)

    @staticmethod
    def max_abs(first, *rest):
        out = np.abs(first)
        for v in rest:
            out = np.fmax(out, np.abs(v))
        return out

    isfinite = staticmethod(np.isfinite)

    @staticmethod
    def any(cond):
        return bool(np.any(cond))

    @staticmethod
    def all(cond):
        return bool(np.all(cond))

    @staticmethod
    def first_failing(q, ok):
        *parts, ok = np.broadcast_arrays(*q, ok)
        return tuple(float(c[~ok].flat[0]) for c in parts)

    @staticmethod
    def pow2_exponent(m):
        return np.frexp(m)[1]

    @staticmethod
    def vec(value, n: int, name: str) -> Parts:
        return Parts(_array(value, n, name), (n,))

    @staticmethod
    def number(value, name: str):
        """A float, or an array of shape (...) of finite floats (one per element)."""
        if not isinstance(value, (np.ndarray, list, tuple)):
            return _number(value, name)
        try:
            arr = np.asarray(value, dtype=float)
        except OverflowError:
            raise _too_big(name) from None
        if not np.isfinite(arr).all():
            raise NonFiniteError(f"{name} must be a finite number")
        return arr

    @staticmethod
    def matrix(value, name: str, sizes=(3, 4)):
        arr, n = matrix_array(value, name, sizes)
        return Parts(arr, (n, n)), n

    @staticmethod
    def run(formula, *args):
        """``formula(NP, ...)`` over the broadcast batch of the arguments, as one array.

        A ``Parts`` argument reaches the formula as its components, an array of
        shape (...) as one value per element, a float as it is. Large batches run
        in blocks of ``CHUNK`` elements: each ufunc in the formula then works on
        contiguous data that stays in the CPU cache, instead of streaming a fresh
        full-size temporary through memory for every ``+`` and ``*`` (two to three
        times faster at N = 10^6).
        """
        shape = np.broadcast_shapes(*map(_batch_shape, args))
        total = math.prod(shape)
        if total <= CHUNK:
            cells, trailing = _cells(formula(NP, *map(_components, args)))
            out = np.empty(shape + (len(cells),))
            for k, c in enumerate(cells):
                out[..., k] = c
            if not np.isfinite(out).all():
                raise _beyond_double()
            return out.reshape(shape + trailing)
        flat = [_flat(a, shape, total) for a in args]
        out = trailing = None
        for i in range(0, total, CHUNK):
            j = min(i + CHUNK, total)
            cells, trailing = _cells(formula(NP, *(_block(a, i, j) for a in flat)))
            if out is None:
                out = np.empty((total, len(cells)))
            block = out[i:j]
            for k, c in enumerate(cells):
                block[:, k] = c
            if not np.isfinite(block).all():
                raise _beyond_double()
        return out.reshape(shape + trailing)

    @staticmethod
    def split(v, n: int):
        return v[..., :n], (v[..., n] if v.shape[-1] == n + 1 else v[..., n:])

    @staticmethod
    def unstack(v):
        return tuple(v[..., i] for i in range(v.shape[-1]))

    @staticmethod
    def no_axis(axis):
        """NaN (the array's "null") in the rows of an axis of zeros, else the axis."""
        return np.where((axis == 0.0).all(axis=-1, keepdims=True), np.nan, axis)


PY = _Py()
NP = _Np()

_PLAIN = frozenset((tuple, list, float, int, type(None)))


def backend(a, b=None, c=None, *more):
    """NP if any value is a numpy array (or numpy scalar), else PY.

    Up to three values are checked without a loop: it runs on every call.
    """
    if type(a) in _PLAIN and type(b) in _PLAIN and type(c) in _PLAIN and not more:
        return PY
    for v in (a, b, c, *more):
        if isinstance(v, (np.ndarray, np.generic)):
            return NP
    return PY
