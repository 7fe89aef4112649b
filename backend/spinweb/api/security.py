"""Security middleware of the app (docs/reliability.md): body size limit, headers, CORS.

Pure ASGI middleware, so they also see what a route never reads (a chunked body that is
never complete, a static file):

- :class:`BodySizeLimit`: a request body larger than ``SPINWEB_MAX_BODY_BYTES`` answers
  **413** ``{"detail": "request body larger than the limit of N bytes ..."}`` — at once from
  ``Content-Length``, and for a chunked body (no ``Content-Length``) as soon as the bytes
  received pass the limit, before the route has parsed anything.
- :class:`SecurityHeaders`: ``X-Content-Type-Options: nosniff``, ``X-Frame-Options: DENY``
  and ``Referrer-Policy: no-referrer`` on every answer that has none, and a strict
  ``Content-Security-Policy`` on any HTML answer without its own (the page and the docs set
  theirs: :data:`spinweb.api.frontend.CSP`, :func:`docs_csp`).
- :func:`install`: both, and ``CORSMiddleware`` only when ``SPINWEB_CORS_ORIGINS`` is set
  (closed by default: no CORS headers, a preflight is refused).
"""

from __future__ import annotations

import base64
import hashlib
import json
import re
from typing import Any

from fastapi import FastAPI, HTTPException, status
from starlette.datastructures import MutableHeaders
from starlette.middleware.cors import CORSMiddleware
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from spinweb.settings import Settings

BASE_HEADERS = {
    "X-Content-Type-Options": "nosniff",
    "X-Frame-Options": "DENY",
    "Referrer-Policy": "no-referrer",
}
HTML_CSP = "default-src 'none'; frame-ancestors 'none'; base-uri 'none'; form-action 'none'"
"""CSP of an HTML answer that sets none of its own (nothing may load or frame it)."""


def too_large_detail(limit: int) -> str:
    """The message of a 413."""
    return (
        f"request body larger than the limit of {limit} bytes (SPINWEB_MAX_BODY_BYTES); "
        "send less, or run large grids as jobs"
    )


class BodyTooLarge(HTTPException):
    """Raised from ``receive`` once a body passes the limit; FastAPI answers it as a 413."""

    def __init__(self, limit: int) -> None:
        super().__init__(status.HTTP_413_CONTENT_TOO_LARGE, detail=too_large_detail(limit))


async def _send_413(send: Send, limit: int) -> None:
    body = json.dumps({"detail": too_large_detail(limit)}).encode()
    headers = [
        (b"content-type", b"application/json"),
        (b"content-length", str(len(body)).encode()),
        (b"connection", b"close"),
    ]
    await send({"type": "http.response.start", "status": 413, "headers": headers})
    await send({"type": "http.response.body", "body": body})


class BodySizeLimit:
    """413 for a request body of more than ``max_bytes`` (Content-Length or counted)."""

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        limit = self.max_bytes
        for name, value in scope.get("headers", ()):
            if name == b"content-length":
                try:
                    declared = int(value)
                except ValueError:
                    declared = 0  # the server refuses a bad Content-Length; count instead
                if declared > limit:
                    await _send_413(send, limit)
                    return
        received = 0
        started = False

        async def counting_receive() -> Message:
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > limit:
                    raise BodyTooLarge(limit)
            return message

        async def tracking_send(message: Message) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, counting_receive, tracking_send)
        except BodyTooLarge:
            if started:
                raise
            await _send_413(send, limit)


class SecurityHeaders:
    """The :data:`BASE_HEADERS` on every answer, :data:`HTML_CSP` on HTML without a CSP."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return

        async def send_with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                headers = MutableHeaders(scope=message)
                for name, value in BASE_HEADERS.items():
                    headers.setdefault(name, value)
                html = headers.get("content-type", "").startswith("text/html")
                if html and "content-security-policy" not in headers:
                    headers["Content-Security-Policy"] = HTML_CSP
            await send(message)

        await self.app(scope, receive, send_with_headers)


_INLINE_SCRIPT = re.compile(rb"<script>(.*?)</script>", re.DOTALL)


def docs_csp(html: bytes) -> str:
    """CSP of a docs page: own files only, its inline scripts allowed by their SHA-256."""
    hashes = " ".join(
        "'sha256-" + base64.b64encode(hashlib.sha256(m).digest()).decode() + "'"
        for m in _INLINE_SCRIPT.findall(html)
    )
    return (
        f"default-src 'self'; script-src 'self' {hashes}; style-src 'self' 'unsafe-inline'; "
        "img-src 'self' data: blob:; connect-src 'self'; font-src 'self' data:; "
        "worker-src 'self' blob:; object-src 'none'; base-uri 'none'; frame-ancestors 'none'; "
        "form-action 'self'"
    )


def cors_options(settings: Settings) -> dict[str, Any]:
    """Keyword arguments of ``CORSMiddleware`` for ``SPINWEB_CORS_ORIGINS``."""
    return {
        "allow_origins": list(settings.cors_origins),
        "allow_methods": ["GET", "POST"],
        "allow_headers": ["Content-Type", "X-API-Key", "Authorization", "Last-Event-ID"],
        "expose_headers": ["Location", "X-Job-Status", "Content-Disposition"],
        "allow_credentials": False,
        "max_age": 600,
    }


def install(app: FastAPI, settings: Settings) -> None:
    """Add the middleware (the last added is the outermost: CORS, headers, body limit)."""
    app.add_middleware(BodySizeLimit, max_bytes=settings.max_body_bytes)
    app.add_middleware(SecurityHeaders)
    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, **cors_options(settings))
