"""``GET /api/v1/health``."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter
from pydantic import BaseModel, Field

from spinweb import __version__

router = APIRouter(tags=["health"])


class Health(BaseModel):
    """Liveness of the API."""

    status: Literal["ok"] = Field("ok", description="Always 'ok' when the API answers [-].")
    version: str = Field(__version__, description="spinweb version [-].")


@router.get("/health", response_model=Health, summary="Liveness and version")
async def health() -> Health:
    """Answers at once, also while simulations run (they run in worker threads)."""
    return Health()
