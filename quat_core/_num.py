"""One formula, two kinds of number: plain floats or numpy arrays.

Every operation in quat_core is written once, on components (``w, x, y, z``).
``split`` turns the inputs into components and picks a backend:

* ``PY`` when every input is a plain sequence (list or tuple): the components
  are Python floats and the formula runs with ``math`` -- no numpy call at
  all, so a single product costs well under a microsecond;
* ``NP`` when any input is a numpy array of shape ``(..., n)``: the components
  are arrays and the same formula runs element-wise, broadcasting as numpy does.

``backend.join`` turns the result components back into a tuple (``PY``) or
an array with the components on the last axis (``NP``). Inputs are never
modified.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import NonFiniteError, ShapeError


class _Py:
    """Backend for single values: Python floats and the math module."""

    array = False
    sqrt = staticmethod(math.sqrt)
    hypot3 = staticmethod(math.hypot)
    sin = staticmethod(math.sin)
    cos = staticmethod(math.cos)
    atan2 = staticmethod(math.atan2)
    floor = staticmethod(math.floor)
    radians = staticmethod(math.radians)
    degrees = staticmethod(math.degrees)

    @staticmethod
    def where(cond, a, b):
        return a if cond else b

    @staticmethod
    def any(cond):
        return bool(cond)

    @staticmethod
    def join(parts):
        return tuple(parts)

    @staticmethod
    def join_matrix(rows):
        return tuple(tuple(r) for r in rows)

    @staticmethod
    def fmax(a, b):
        return a if a > b else b

    @staticmethod
    def max_abs(*values):
        return max(map(abs, values))

    @staticmethod
    def abs(a):
        return abs(a)


class _Np:
    """Backend for arrays of shape (..., n): numpy ufuncs, element-wise."""

    array = True
    sqrt = staticmethod(np.sqrt)

    @staticmethod
    def hypot3(x, y, z):
        return np.hypot(np.hypot(x, y), z)

    sin = staticmethod(np.sin)
    cos = staticmethod(np.cos)
    atan2 = staticmethod(np.arctan2)
    floor = staticmethod(np.floor)
    radians = staticmethod(np.radians)
    degrees = staticmethod(np.degrees)
    where = staticmethod(np.where)
    fmax = staticmethod(np.fmax)
    abs = staticmethod(np.abs)

    @staticmethod
    def max_abs(first, *rest):
        out = np.abs(first)
        for v in rest:
            out = np.fmax(out, np.abs(v))
        return out

    @staticmethod
    def any(cond):
        return bool(np.any(cond))

    @staticmethod
    def join(parts):
        return np.stack(np.broadcast_arrays(*parts), axis=-1)

    @staticmethod
    def join_matrix(rows):
        cells = np.broadcast_arrays(*(c for r in rows for c in r))
        n, m = len(rows), len(rows[0])
        out = np.stack(cells, axis=-1)
        return out.reshape(out.shape[:-1] + (n, m))

    @staticmethod
    def map(body, *args):
        """``join(body(*groups))`` over arrays, a block of elements at a time.

        Each argument is ``(array, n)``: an array of shape ``(..., n)`` split
        into its n components (``n = 0``: an array of shape ``(...)`` passed
        whole), or ``(float, None)`` passed as it is. The batch shapes
        broadcast. Large batches run in blocks of ``CHUNK`` elements: each
        ufunc in ``body`` then works on contiguous data that stays in the CPU
        cache, instead of streaming a fresh full-size temporary through memory
        for every ``+`` and ``*`` (two to three times faster at N = 10^6).
        Returns an array of shape ``(..., k)`` for the k results of body.
        """
        shape = np.broadcast_shapes(*(a.shape[:-1] if n else a.shape
                                      for a, n in args if n is not None))
        total = math.prod(shape)
        if total <= CHUNK:
            return NP.join(body(*(a if n is None else tuple(np.moveaxis(a, -1, 0)) if n else a
                                  for a, n in args)))
        flat = []
        for a, n in args:
            if n is not None:
                a = np.broadcast_to(a, shape + ((n,) if n else ())).reshape((total, n) if n else total)
            flat.append((a, n))
        out = None
        for i in range(0, total, CHUNK):
            j = min(i + CHUNK, total)
            res = body(*(a if n is None else tuple(a[i:j].T.copy()) if n else a[i:j]
                         for a, n in flat))
            if out is None:
                out = np.empty((total, len(res)))
            for k, r in enumerate(res):
                out[i:j, k] = r
        return out.reshape(shape + (out.shape[-1],))


#: Elements per block in NP.map: small enough that a block's temporaries stay in cache.
CHUNK = 8192

PY = _Py()
NP = _Np()


def _single(value, n: int, name: str):
    """A plain sequence of ``n`` finite real numbers, returned as it is.

    Ints pass through (they compute like floats); anything else is refused.
    Kept lean: this runs on every single-value call.
    """
    try:
        # One sum checks them all: NaN and infinity survive it (inf - inf is NaN), and a
        # non-number raises TypeError. Only a huge-but-finite overflow needs a second look.
        if len(value) == n and _isfinite(sum(value)):
            return value
        ok = len(value) == n and all(map(_isfinite, value))
    except TypeError:
        raise ShapeError(f"{name} must be a list of {n} numbers") from None
    if not ok:
        if len(value) != n:
            raise ShapeError(f"{name} must have {n} numbers, got {len(value)}")
        raise NonFiniteError(f"{name} contains NaN or infinity; give finite numbers")
    return value


def _array(value, n: int, name: str) -> np.ndarray:
    """An array of shape (..., n) of finite floats (a read-only view if possible)."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0 or arr.shape[-1] != n:
        raise ShapeError(f"{name} must have shape (..., {n}), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise NonFiniteError(f"{name} contains NaN or infinity; give finite numbers")
    return arr


_PLAIN = frozenset((tuple, list, float, int))
_isfinite = math.isfinite


def backend(*values):
    """NP if any value is a numpy array (or numpy scalar), else PY."""
    for v in values:
        if type(v) not in _PLAIN and isinstance(v, (np.ndarray, np.generic)):
            return NP
    return PY


def components(value, n: int, name: str, xp) -> tuple:
    """Split one input into its n components for backend ``xp``."""
    if xp is PY:
        return _single(value, n, name)
    arr = _array(value, n, name)
    return tuple(arr[..., i] for i in range(n))


def scalar(value, name: str, xp):
    """A finite real parameter (alpha, an angle): a float, or an array for NP."""
    if xp is NP and isinstance(value, (np.ndarray, list, tuple)):
        arr = np.asarray(value, dtype=float)
        if not np.isfinite(arr).all():
            raise NonFiniteError(f"{name} must be a finite number")
        return arr
    try:
        f = float(value)
    except (TypeError, ValueError):
        raise ShapeError(f"{name} must be a number") from None
    if not math.isfinite(f):
        raise NonFiniteError(f"{name} must be a finite number, got {f}")
    return f


def matrix_array(value, name: str, sizes=(3, 4)):
    """(array of shape (..., n, n) of finite floats, n) for n in sizes."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim < 2 or arr.shape[-1] != arr.shape[-2] or arr.shape[-1] not in sizes:
        shapes = " or ".join(f"(..., {n}, {n})" for n in sizes)
        raise ShapeError(f"{name} must have shape {shapes}, got {arr.shape}")
    if not np.isfinite(arr).all():
        raise NonFiniteError(f"{name} contains NaN or infinity; give finite numbers")
    return arr, arr.shape[-1]


def matrix_cells(value, name: str, xp, sizes=(3, 4)) -> tuple:
    """Rows of a 3x3 or 4x4 matrix, each a tuple of components, plus its size."""
    if xp is PY:
        try:
            n = len(value)
        except TypeError:
            raise ShapeError(f"{name} must be a 3x3 or 4x4 list of rows") from None
        if n not in sizes:
            allowed = " or ".join(f"{k}x{k}" for k in sizes)
            raise ShapeError(f"{name} must be {allowed}, got {n} rows")
        return tuple(_single(row, n, f"{name} row {i}") for i, row in enumerate(value)), n
    arr, n = matrix_array(value, name, sizes)
    return tuple(tuple(arr[..., i, j] for j in range(n)) for i in range(n)), n
