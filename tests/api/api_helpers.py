"""Helpers of the REST API tests."""

from __future__ import annotations

import json
import warnings
from typing import Any

from request_edits import DELETE, with_changes  # noqa: F401  (DELETE is re-exported)

with warnings.catch_warnings():  # starlette's TestClient warns about httpx; not our concern
    warnings.filterwarnings("ignore", message=".*starlette.testclient", category=UserWarning)
    from fastapi.testclient import TestClient

body = with_changes  # the name these tests use


def make_client(app, raise_server_exceptions: bool = False) -> TestClient:
    """A TestClient that turns server errors into 500 answers (as a real server does)."""
    return TestClient(app, raise_server_exceptions=raise_server_exceptions)


def post_raw(client, url: str, text: str):
    """POST ``text`` as the JSON body (for NaN/Infinity literals that json= cannot send)."""
    return client.post(url, content=text, headers={"content-type": "application/json"})


def post_json(client, url: str, data: Any):
    """POST ``data`` encoded by Python's json (which writes NaN and Infinity literals)."""
    return post_raw(client, url, json.dumps(data))


def locs(response) -> list[list]:
    """The ``loc`` of every error of a 422 answer."""
    return [e["loc"] for e in response.json()["detail"]]
