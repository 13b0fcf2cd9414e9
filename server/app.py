"""The QuatLab application: every router and mount, wired in one place."""

from __future__ import annotations

from contextlib import asynccontextmanager

from fastapi import FastAPI

from . import __version__, api_docs, errors, middleware, pages, security
from .api import grade as grader_gate
from .api import router as api_router
from .pool import WorkPool
from .render import lesson_views
from .render.routes import router as render_router
from .render.service import RenderService
from .settings import Settings
from .view.broker import make_broker
from .view.rooms import Rooms
from .view.routes import router as view_router


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or Settings.from_env()
    # The GL context starts lazily on the first render, on its own thread, so
    # an app used only for math (or without EGL) never touches GL.
    renderer = RenderService(settings)
    # Worker processes for heavy requests, started on the first one (server/pool.py).
    pool = WorkPool(settings.work_processes, settings.work_queue, settings.work_per_address)
    rooms = Rooms(make_broker(settings.broadcast))  # presenting and following (docs/presenting.md)

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        await rooms.start()
        yield
        pool.close()
        await rooms.close()
        await renderer.close()

    app = FastAPI(
        title="QuatLab API",
        version=__version__,
        description="Quaternions and rigid body transforms of Gortler's chapter 7: "
        "reference answers, seeded test cases and grading. Conventions: "
        "quaternions [w, x, y, z], row-major matrices, degrees, pixel "
        "coordinates from the top-left.",
        lifespan=lifespan,
        docs_url=None,  # served by api_docs from static/vendor, not a CDN
        redoc_url=None,
    )
    app.state.settings = settings
    app.state.renderer = renderer
    app.state.pool = pool
    app.state.rooms = rooms

    errors.install(app)
    middleware.install(app, settings)
    grader_gate.install(app, settings)  # a hosted grader: only the token holder gets answers
    security.install(app, settings)  # outermost: headers on every answer, WebSocket guard
    app.include_router(api_router, prefix="/api/v1")
    app.include_router(render_router, prefix="/api/v1")
    app.include_router(lesson_views.router, prefix="/api/v1")  # the lessons' pictures
    app.include_router(view_router, prefix="/api/v1")
    api_docs.install(app)
    pages.mount(app)  # last: the catch-all for the pages
    return app
