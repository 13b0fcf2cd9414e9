"""Serving static/ (filled in by the live-view issue)."""


def mount(app) -> None:
    pass
