"""``python -m quatlab``: the same as the ``quatlab`` command."""

import sys

from .cli import main

sys.exit(main())
