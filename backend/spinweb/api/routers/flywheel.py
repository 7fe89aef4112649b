"""``POST /api/v1/flywheel``: size a counter-rotating disc (Eqs. 8, 9, 36)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Body
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool

from spinweb import service
from spinweb.schemas import FLYWHEEL_EXAMPLE, FlywheelRequest, FlywheelResult

router = APIRouter(tags=["flywheel"])


@router.post("/flywheel", response_model=FlywheelResult, summary="Flywheel sizing")
async def flywheel(
    req: Annotated[
        FlywheelRequest,
        Body(
            openapi_examples={
                "paper": {
                    "summary": "Paper: Ti-6Al-4V, SF 1.3, r_f = 0.4 m, 35 mm, 0.25 rpm",
                    "value": FLYWHEEL_EXAMPLE,
                }
            }
        ),
    ],
) -> Response:
    """Allowable and required disc spin, least thickness, mass, inertia, energies, feasibility.

    The web's inertia is J_s1 (Eq. 4) of `system`; the total angular momentum is zero.
    """
    result = await run_in_threadpool(service.flywheel, req)
    return Response(service.dumps(result.to_data()), media_type="application/json")
