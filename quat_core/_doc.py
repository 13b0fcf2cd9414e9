"""The numpydoc sections that many public functions share, each written once.

A docstring names a shared section by a line ``%(name)s`` of its own (the way
scipy.ndimage's ``docfiller`` does it); ``@shared_doc`` puts the section there,
indented like the line, so that ``help()`` and the doctests see whole numpydoc
sections. A section that says something of its own function is written out in
that function's docstring instead.
"""

from __future__ import annotations

import re
import textwrap

SECTIONS = {
    "params_q": """\
Parameters
----------
q : sequence of 4 floats, or array_like of shape (..., 4)""",
    "returns_quat": """\
Returns
-------
tuple of 4 floats, or ndarray of shape (..., 4)""",
    "returns_rbt": """\
Returns
-------
RigTForm""",
    "raises_zero_norm": """\
Raises
------
ZeroNormError
    Where ``|q| <= 1e-8``.""",
    "params_m3": """\
Parameters
----------
m : 3x3 nested sequence, or array_like of shape (..., 3, 3)""",
    "returns_number": """\
Returns
-------
float, or ndarray of shape (...)""",
}

_SLOT = re.compile(r"^( *)%\((\w+)\)s$", re.MULTILINE)


def shared_doc(fn):
    """``fn`` with each ``%(name)s`` line of its docstring replaced by ``SECTIONS[name]``."""
    if fn.__doc__:  # None under python -OO
        fn.__doc__ = _SLOT.sub(lambda m: textwrap.indent(SECTIONS[m[2]], m[1]), fn.__doc__)
    return fn
