"""The QuatLab application: every router, mount and middleware, wired in one place."""

from __future__ import annotations

from contextlib import asynccontextmanager

from fastapi import FastAPI
from starlette.middleware import Middleware

from . import __version__, api_docs, errors, pages, pool, security
from .api import router as api_router
from .api.grade import GraderGate
from .api.pipeline import OpsRoute
from .middleware import BodyLimit, HeadAsGet
from .pool import WorkPool
from .render import lesson_views
from .render.routes import router as render_router
from .render.service import RenderService
from .settings import Settings
from .view.broker import make_broker
from .view.rooms import Rooms
from .view.routes import router as view_router


def middleware(settings: Settings) -> list[Middleware]:
    """What every request passes before a route, outermost first (as Starlette lists its own):

    - the security layers (``server/security.py``): the WebSocket guard, then the security
      headers, so that every answer below carries them, errors included; CORS if configured;
    - a hosted grader's gate (``--grader-token``), before anything reads the body;
    - the body limit (413/408), before any parser sees the body;
    - HEAD answered as GET without the body;
    - the worker pool's admission (it remembers the request for ``pool.offload``);
    - the catch-all 500, innermost: whatever escapes FastAPI's exception handlers,
      ``OpsRoute`` included (it is a route), is the JSON error shape inside the headers.
    """
    gate = [Middleware(GraderGate, token=settings.grader_token)] if settings.grader_token else []
    return [
        *security.layers(settings),
        *gate,
        Middleware(BodyLimit, max_bytes=settings.max_body_bytes, timeout_s=settings.body_timeout_s),
        Middleware(HeadAsGet),
        Middleware(pool.Admission),
        Middleware(errors.CatchAll),
    ]


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or Settings.from_env()
    # The GL context starts lazily on the first render, on its own thread, so
    # an app used only for math (or without EGL) never touches GL.
    renderer = RenderService(settings)
    # Worker processes for heavy requests, started on the first one (server/pool.py).
    work = WorkPool(settings.work_processes, settings.work_queue, settings.work_per_address)
    rooms = Rooms(make_broker(settings.broadcast))  # presenting and following (docs/presenting.md)

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        await rooms.start()
        yield
        work.close()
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
        middleware=middleware(settings),
        exception_handlers=errors.HANDLERS,
    )
    app.state.settings = settings
    app.state.renderer = renderer
    app.state.pool = work
    app.state.rooms = rooms

    # First: an operation found with one dict lookup, ahead of FastAPI's routes (see OpsRoute).
    app.router.routes.insert(0, OpsRoute("/api/v1"))
    app.include_router(api_router, prefix="/api/v1")
    app.include_router(render_router, prefix="/api/v1")
    app.include_router(lesson_views.router, prefix="/api/v1")  # the lessons' pictures
    app.include_router(view_router, prefix="/api/v1")
    api_docs.install(app)
    pages.mount(app)  # last: the catch-all for the pages
    return app
