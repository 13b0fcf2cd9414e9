"""Where the pages and their assets lie once installed: the data package ``quatlab.static``.

Found through the installed package (inside the wheel, or the checkout's ``static/`` when
installed editable: pyproject.toml maps it), never through a path relative to this file.
A module of its own, importing nothing of QuatLab, so that the renderer (its label font)
and the page server (everything else) can both use it.
"""

import importlib.util
from pathlib import Path

STATIC_DIR = Path(importlib.util.find_spec("quatlab.static").origin).resolve().parent
