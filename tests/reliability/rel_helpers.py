"""Helpers of the reliability tests: apps with small limits and raw ASGI requests."""

from __future__ import annotations

import asyncio
import warnings
from collections.abc import Iterable
from pathlib import Path
from typing import Any

with warnings.catch_warnings():  # starlette's TestClient warns about httpx; not our concern
    warnings.filterwarnings("ignore", message=".*starlette.testclient", category=UserWarning)
    from fastapi.testclient import TestClient

from request_edits import DELETE, with_changes  # noqa: F401  (DELETE is re-exported)
from spinweb.api import create_app
from spinweb.settings import Settings


def small_settings(data_dir: Path, **changes: Any) -> Settings:
    """Settings with tiny limits: every accepted request is cheap, no job ever runs."""
    values: dict[str, Any] = {
        "data_dir": data_dir,
        "api_key": None,
        "workers": 0,
        "max_samples": 101,
        "max_t_end": 50.0,
        "max_steps": 5000,
        "max_sizing_cells": 1,
        "max_queued_jobs": 10_000,
        "max_fe_node_steps": 1e6,
    }
    values.update(changes)
    return Settings(**values)


def client_for(settings: Settings) -> TestClient:
    """A TestClient on a new app that answers server errors as 500 (as a real server)."""
    return TestClient(create_app(settings), raise_server_exceptions=False)


def raw_request(
    app: Any,
    method: str,
    path: str,
    *,
    raw_path: bytes | None = None,
    headers: Iterable[tuple[bytes, bytes]] = (),
    chunks: Iterable[bytes] = (),
) -> tuple[int, dict[str, str], bytes]:
    """Call the ASGI ``app`` directly: ``path`` as a server decodes it, not normalised.

    ``chunks`` is the body, one ``http.request`` message each (no Content-Length unless
    ``headers`` has one: a chunked upload). Returns status, headers (lower-case), body.
    """
    parts = list(chunks)
    scope = {
        "type": "http",
        "asgi": {"version": "3.0"},
        "http_version": "1.1",
        "method": method,
        "scheme": "http",
        "path": path,
        "raw_path": raw_path if raw_path is not None else path.encode(),
        "query_string": b"",
        "root_path": "",
        "headers": [(b"host", b"testserver"), *headers],
        "client": ("127.0.0.1", 12345),
        "server": ("testserver", 80),
        "state": {},
    }
    messages: list[dict[str, Any]] = [
        {"type": "http.request", "body": c, "more_body": i < len(parts) - 1}
        for i, c in enumerate(parts)
    ] or [{"type": "http.request", "body": b"", "more_body": False}]
    sent: list[dict[str, Any]] = []

    async def receive() -> dict[str, Any]:
        if messages:
            return messages.pop(0)
        await asyncio.sleep(3600)  # a client that never finishes its body
        return {"type": "http.disconnect"}

    async def send(message: dict[str, Any]) -> None:
        sent.append(message)

    async def run() -> None:
        await asyncio.wait_for(app(scope, receive, send), timeout=30)

    asyncio.run(run())
    start = next(m for m in sent if m["type"] == "http.response.start")
    body = b"".join(m.get("body", b"") for m in sent if m["type"] == "http.response.body")
    hdrs = {k.decode().lower(): v.decode() for k, v in start["headers"]}
    return start["status"], hdrs, body


changed = with_changes  # the name these tests use
