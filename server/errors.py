"""Error replies: 422 bodies that never echo NaN, never a 500 (filled in by the API issue)."""


def install(app) -> None:
    pass
