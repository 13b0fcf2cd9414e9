"""The pages and their assets, installed as the data package ``quatlab.static``.

This file only makes the folder a package, so that ``importlib`` finds it both in
the wheel and in an editable checkout; ``quatlab.pages`` never serves a ``.py`` file.
"""
