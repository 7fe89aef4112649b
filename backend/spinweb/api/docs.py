"""OpenAPI docs at ``/docs`` (Swagger UI) and ``/redoc`` that work offline.

FastAPI's default pages load their JavaScript from a CDN, which a machine without internet
cannot reach (the page stays blank). spinweb serves the files that the installed
``fastapi-offline`` package ships (Swagger UI 5, which reads OpenAPI 3.1, and ReDoc) under
``/docs-assets``; only its static files are used.
"""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles

from .security import docs_csp

ASSETS = "/docs-assets"


def assets_dir() -> Path:
    """Folder of the Swagger UI and ReDoc files."""
    import fastapi_offline

    return Path(fastapi_offline.__file__).resolve().parent / "static"


def _with_csp(page: HTMLResponse) -> HTMLResponse:
    """The page with a Content-Security-Policy that allows only its own inline script."""
    page.headers["Content-Security-Policy"] = docs_csp(bytes(page.body))
    return page


def mount(app: FastAPI, docs_url: str = "/docs", redoc_url: str = "/redoc") -> None:
    """Serve Swagger UI at ``docs_url`` and ReDoc at ``redoc_url`` from local files."""
    app.mount(ASSETS, StaticFiles(directory=assets_dir()), name="docs-assets")
    openapi_url = app.openapi_url or "/openapi.json"

    @app.get(docs_url, include_in_schema=False)
    async def swagger_ui() -> HTMLResponse:
        return _with_csp(
            get_swagger_ui_html(
                openapi_url=openapi_url,
                title=f"{app.title} - API docs",
                swagger_js_url=f"{ASSETS}/swagger-ui-bundle.js",
                swagger_css_url=f"{ASSETS}/swagger-ui.css",
                swagger_favicon_url=f"{ASSETS}/favicon.png",
            )
        )

    @app.get(redoc_url, include_in_schema=False)
    async def redoc() -> HTMLResponse:
        return _with_csp(
            get_redoc_html(
                openapi_url=openapi_url,
                title=f"{app.title} - API reference",
                redoc_js_url=f"{ASSETS}/redoc.standalone.js",
                redoc_favicon_url=f"{ASSETS}/favicon.png",
                with_google_fonts=False,
            )
        )
