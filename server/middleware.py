"""Request limits and headers (filled in by the API and reliability issues)."""


def install(app, settings) -> None:
    pass
