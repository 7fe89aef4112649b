"""The browser frontend: ``frontend/`` served at ``/``, Plotly.js from the ``plotly`` package.

Static files only (no build step). ``/`` answers ``index.html``; the rest of ``frontend/``
is under ``/static`` (Starlette's :class:`StaticFiles`: no path traversal, no directory
listing); ``/vendor/plotly.min.js`` is the copy inside the installed ``plotly`` Python
package, so the page works offline. The mount is a sub-path, so it never shadows API
routes added after it. ``SPINWEB_FRONTEND_DIR`` points at another ``frontend/`` (e.g. in
an installed, non-editable deployment); without one the page is simply not served.
"""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.responses import FileResponse, PlainTextResponse, Response
from fastapi.staticfiles import StaticFiles

# Plotly's WebGL traces (scatter3d) compile shaders with ``new Function``: 'unsafe-eval'.
CSP = (
    "default-src 'self'; script-src 'self' 'unsafe-eval'; style-src 'self' 'unsafe-inline'; "
    "img-src 'self' data: blob:; connect-src 'self'; font-src 'self' data:; "
    "worker-src 'self' blob:; object-src 'none'; base-uri 'none'; frame-ancestors 'none'; "
    "form-action 'self'"
)
SECURITY_HEADERS = {
    "Content-Security-Policy": CSP,
    "X-Content-Type-Options": "nosniff",
    "X-Frame-Options": "DENY",
    "Referrer-Policy": "no-referrer",
}


def frontend_dir() -> Path | None:
    """``SPINWEB_FRONTEND_DIR``, else the repository's ``frontend/`` beside ``backend/``."""
    env = os.environ.get("SPINWEB_FRONTEND_DIR")
    candidates = [Path(env)] if env else []
    candidates.append(Path(__file__).resolve().parents[3] / "frontend")
    for path in candidates:
        if (path / "index.html").is_file():
            return path
    return None


def plotly_js() -> Path | None:
    """``plotly.min.js`` inside the installed ``plotly`` package, if there is one."""
    spec = importlib.util.find_spec("plotly")
    if spec is None or not spec.submodule_search_locations:
        return None
    for root in spec.submodule_search_locations:
        path = Path(root) / "package_data" / "plotly.min.js"
        if path.is_file():
            return path
    return None


class _SecureStatic(StaticFiles):
    """StaticFiles with the security headers on every answer."""

    async def get_response(self, path: str, scope) -> Response:  # type: ignore[no-untyped-def]
        response = await super().get_response(path, scope)
        response.headers.update(SECURITY_HEADERS)
        response.headers.setdefault("Cache-Control", "no-cache")
        return response


def mount(app: FastAPI) -> None:
    """Serve the page at ``/``, its files at ``/static`` and Plotly at ``/vendor``."""
    root = frontend_dir()
    if root is None:
        return
    index = root / "index.html"
    app.mount("/static", _SecureStatic(directory=root), name="frontend")

    @app.api_route("/", methods=["GET", "HEAD"], include_in_schema=False)
    def page() -> FileResponse:
        return FileResponse(index, headers={**SECURITY_HEADERS, "Cache-Control": "no-cache"})

    @app.get("/favicon.ico", include_in_schema=False)
    def favicon() -> FileResponse:
        return FileResponse(root / "favicon.svg", media_type="image/svg+xml")

    @app.api_route("/vendor/plotly.min.js", methods=["GET", "HEAD"], include_in_schema=False)
    def plotly(request: Request) -> Response:
        path = plotly_js()
        if path is None:
            return PlainTextResponse(
                "plotly.min.js not found: install the 'plotly' Python package",
                status_code=404,
            )
        return FileResponse(
            path,
            media_type="text/javascript",
            headers={"Cache-Control": "public, max-age=86400", **SECURITY_HEADERS},
        )
