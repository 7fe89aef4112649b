"""Helpers of the REST API tests."""

from __future__ import annotations

import copy
import json
import warnings
from typing import Any

with warnings.catch_warnings():  # starlette's TestClient warns about httpx; not our concern
    warnings.filterwarnings("ignore", message=".*starlette.testclient", category=UserWarning)
    from fastapi.testclient import TestClient

DELETE = object()


def body(example: dict[str, Any], **changes: Any) -> dict[str, Any]:
    """A deep copy of ``example`` with ``changes`` at dotted paths (``system__hub_mass=0``).

    Paths use ``__`` for the dot; the value :data:`DELETE` removes the key.
    """
    out = copy.deepcopy(example)
    for path, value in changes.items():
        *parents, last = path.split("__")
        node = out
        for p in parents:
            node = node.setdefault(p, {})
        if value is DELETE:
            node.pop(last, None)
        else:
            node[last] = value
    return out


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
