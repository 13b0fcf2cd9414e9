"""The QuatLab application: every router and mount, wired in one place."""

from __future__ import annotations

from fastapi import FastAPI

from . import __version__
from .settings import Settings


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or Settings.from_env()
    app = FastAPI(
        title="QuatLab API",
        version=__version__,
        description="Quaternions and rigid body transforms of Gortler's chapter 7: "
        "reference answers, seeded test cases and grading. Conventions: "
        "quaternions [w, x, y, z], row-major matrices, degrees, pixel "
        "coordinates from the top-left.",
    )
    app.state.settings = settings
    return app
