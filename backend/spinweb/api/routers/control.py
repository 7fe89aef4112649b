"""``POST /api/v1/control/optimize``: the optimal deployment control (docs/optimal.md)."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Body, Query
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool

from spinweb import service
from spinweb.schemas.optimal import (
    OPTIMIZE_EXAMPLE,
    OPTIMIZE_LIMITS_EXAMPLE,
    OptimizeRequest,
    OptimizeResult,
)
from spinweb.settings import Settings

from ..deps import SettingsDep
from ..responses import result_response

router = APIRouter(prefix="/control", tags=["control"])

EXAMPLES = {
    "least_droop": {
        "summary": "Least hub energy under the least droop law's limits (paper's system)",
        "value": OPTIMIZE_EXAMPLE,
    },
    "limits": {
        "summary": "Least hub energy, 390 N m, 32 W, deployed by 30 s",
        "value": OPTIMIZE_LIMITS_EXAMPLE,
    },
}


def _run(req: OptimizeRequest, settings: Settings, fmt: str) -> Response:
    result = service.optimize(
        req,
        max_variables=settings.max_optimize_variables,
        time_limit=settings.optimize_time_limit,
    )
    return result_response(result, fmt, "optimal-table.csv")


@router.post(
    "/optimize",
    response_model=OptimizeResult,
    summary="The optimal hub torque history under the mission's limits",
    responses={
        200: {"content": {"text/csv": {}}, "description": "Result (JSON, or the table as CSV)."},
        422: {
            "description": "Bad input (`loc` names the field), or more decision variables "
            "than SPINWEB_MAX_OPTIMIZE_VARIABLES (submit a job of kind 'optimize')."
        },
    },
)
async def optimize(
    req: Annotated[OptimizeRequest, Body(openapi_examples=EXAMPLES)],
    settings: SettingsDep,
    format: Annotated[
        Literal["json", "csv"],
        Query(description="json: the whole result; csv: the optimal table (knot, torque)."),
    ] = "json",
) -> Response:
    """SLSQP over the compiled analytical model: the knot torques of a table law (or the
    droop law's parameters) that minimise the objective under the limits; the optimum is
    replayed and every constraint checked on the replay.

    The answer: `status` ('succeeded', 'failed' with `failure` 'infeasible' and the binding
    constraint named in `message`, 'limit_reached'), scipy's fields (`x`, `fun`,
    `iterations`, `model_runs`, `constraint_violation`, `history`), `control` (the optimal law
    as a request's control: paste it into an analytical or FE request), `table`, `replay`
    (its figures), `run` (the replayed series on `output_samples` points) and, with
    `limits_from`, `reference` (the least droop law). Up to SPINWEB_MAX_OPTIMIZE_VARIABLES
    decision variables answer here (more: 422, run a job of kind 'optimize', which reports
    its iterations as progress and can be cancelled); a run longer than
    SPINWEB_OPTIMIZE_TIME_LIMIT answers its best point with `status` 'limit_reached'."""
    return await run_in_threadpool(_run, req, settings, format)
