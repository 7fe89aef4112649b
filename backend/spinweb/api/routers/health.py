"""``GET /api/v1/health``."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter
from fastapi.responses import Response
from pydantic import BaseModel, Field

from spinweb import __version__
from spinweb.service.encode import dumps

router = APIRouter(tags=["health"])


class Health(BaseModel):
    """Liveness of the API."""

    status: Literal["ok"] = Field("ok", description="Always 'ok' when the API answers [-].")
    version: str = Field(__version__, description="spinweb version [-].")


_ANSWER = dumps(Health().model_dump())  # the same bytes every time: encoded once


@router.get("/health", response_model=Health, summary="Liveness and version")
async def health() -> Response:
    """Answers at once, also while simulations run (they run in worker threads)."""
    return Response(_ANSWER, media_type="application/json")
