"""The FastAPI application (``spinweb.api:app``), made by :func:`create_app`."""

from __future__ import annotations

from fastapi import FastAPI

from spinweb import __version__
from spinweb.settings import Settings, get_settings

from . import docs, errors, frontend, security
from .deps import ApiKeyDep
from .routers import analytical, budgets, fe, flywheel, health, jobs, sizing

API_PREFIX = "/api/v1"

DESCRIPTION = """\
Spin deployment of a square space web from a hub driven by a feedback torque.

All quantities are SI (kg, m, s, rad, N, W, J). Bad input answers **422** with
`{"detail": [{"loc": [...], "msg": "...", "type": "..."}]}`, where `loc` is the path of the
offending field in the request body and `msg` the rule it breaks.
"""


def create_app(settings: Settings | None = None) -> FastAPI:
    """A new app; ``settings`` default to :func:`spinweb.settings.get_settings`."""
    settings = settings if settings is not None else get_settings()
    app = FastAPI(
        title="spinweb",
        version=__version__,
        description=DESCRIPTION,
        docs_url=None,  # served from local files by docs.mount (no CDN)
        redoc_url=None,
        openapi_url="/openapi.json",
    )
    app.state.settings = settings
    errors.install(app)
    security.install(app, settings)  # body limit, security headers, CORS if configured
    docs.mount(app)
    app.include_router(health.router, prefix=API_PREFIX)
    protected = [ApiKeyDep]
    app.include_router(analytical.router, prefix=API_PREFIX, dependencies=protected)
    app.include_router(budgets.router, prefix=API_PREFIX, dependencies=protected)
    app.include_router(flywheel.router, prefix=API_PREFIX, dependencies=protected)
    app.include_router(sizing.router, prefix=API_PREFIX, dependencies=protected)
    app.include_router(jobs.router, prefix=API_PREFIX, dependencies=protected)
    app.include_router(fe.router, prefix=API_PREFIX, dependencies=protected)
    frontend.mount(app)  # the page at / (frontend/), Plotly at /vendor
    return app
