"""``POST /api/v1/sizing/torque-power`` (Fig. 14) and ``POST /api/v1/sizing/mission``."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Body
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool

from spinweb import service
from spinweb.core.result import Result
from spinweb.schemas import (
    MISSION_EXAMPLE,
    SIZING_EXAMPLE,
    MissionRequest,
    MissionResult,
    SizingRequest,
    SizingResult,
)

from ..deps import SettingsDep

router = APIRouter(prefix="/sizing", tags=["sizing"])

_422 = {422: {"description": "Bad input or too many cells; `loc` names the field."}}


def _json(result: Result) -> Response:
    return Response(service.dumps(result.to_data()), media_type="application/json")


@router.post(
    "/torque-power",
    response_model=SizingResult,
    summary="Least droop torque and its power per (omega_max, r_h) cell (Fig. 14)",
    responses=_422,
)
async def torque_power(
    req: Annotated[
        SizingRequest,
        Body(
            openapi_examples={
                "fig14": {
                    "summary": "Fig. 14 grid (the paper's arm equations)",
                    "value": SIZING_EXAMPLE,
                }
            }
        ),
    ],
    settings: SettingsDep,
) -> Response:
    """For each cell, the least `M_max` of the droop law (Eq. 7) that deploys the arms by the
    criteria of docs/sizing.md, found by bracketing and bisection; with t_1, peak powers and
    energy. The runs use `system.arm_model` (default 'lagrange'; the Fig. 14 example names
    'paper', the model of the paper's figure), reported as `arm_model`. Up to
    `SPINWEB_MAX_SIZING_CELLS` cells answer here; larger grids are refused with 422 and run
    as jobs of kind `sizing`. Runs in worker threads, cells in parallel."""
    data = await run_in_threadpool(service.sizing, req, max_cells=settings.max_sizing_cells)
    return _json(data)


@router.post(
    "/mission",
    response_model=MissionResult,
    summary="Feasible (omega_max, r_h) for a mission's limits, and the least-energy design",
    responses=_422,
)
async def mission(
    req: Annotated[
        MissionRequest,
        Body(
            openapi_examples={
                "mission": {"summary": "10 min, 10 N m, 20 kW", "value": MISSION_EXAMPLE}
            }
        ),
    ],
    settings: SettingsDep,
) -> Response:
    """Every candidate is searched as in Fig. 14 with its least flywheel (Eqs. 8-9) and
    checked against the time window, the torque and power limits and the flywheel's burst
    speed; infeasible ones name their binding limit. The arm model is `system.arm_model`
    (default 'lagrange'), reported as `arm_model`."""
    data = await run_in_threadpool(service.mission, req, max_cells=settings.max_sizing_cells)
    return _json(data)
