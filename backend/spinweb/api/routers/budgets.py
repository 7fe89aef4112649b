"""``POST /api/v1/budgets``: angular momentum and energy of a free deployment (Eqs. 1-4)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Body
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool

from spinweb import service
from spinweb.schemas import BUDGET_EXAMPLE, BudgetsRequest, BudgetsResult

router = APIRouter(tags=["budgets"])


@router.post("/budgets", response_model=BudgetsResult, summary="Free-deployment budgets")
async def budgets(
    req: Annotated[
        BudgetsRequest,
        Body(
            openapi_examples={
                "paper": {
                    "summary": "Paper: S = 100 m, r_h = 1 m, omega_0 = 12.6 rad/s",
                    "value": BUDGET_EXAMPLE,
                }
            }
        ),
    ],
) -> Response:
    """Stowed and deployed inertia, final rate and kinetic energies with no torque."""
    result = await run_in_threadpool(service.budgets, req)
    return Response(service.dumps(result.to_data()), media_type="application/json")
