"""``POST /api/v1/analytical/simulate``: the analytical 3-DOF model (Eqs. 10-29)."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Body, Query
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool

from spinweb import service
from spinweb.schemas import FIG7_FREE, FIG9_SPIN_UP, FIG10_DROOP, SimulateRequest, SimulateResult
from spinweb.settings import Settings

from ..deps import SettingsDep
from ..responses import result_response

router = APIRouter(prefix="/analytical", tags=["analytical"])

EXAMPLES = {
    "fig10_droop": {
        "summary": "Fig. 10: droop, 126 N m, pi/10 rad/s (the paper's arm equations)",
        "value": FIG10_DROOP,
    },
    "fig7_free": {
        "summary": "Fig. 7: uncontrolled from pi/10 rad/s (the paper's arm equations)",
        "value": FIG7_FREE,
    },
    "fig9_spin_up": {
        "summary": "Fig. 9: spin-up to pi/10 over 75 s (the paper's arm equations)",
        "value": FIG9_SPIN_UP,
    },
}


def _run(req: SimulateRequest, settings: Settings, fmt: str) -> Response:
    result = service.simulate(
        req,
        max_samples=settings.max_samples,
        max_t_end=settings.max_t_end,
        max_steps=settings.max_steps,
    )
    return result_response(result, fmt, "simulation.csv")


@router.post(
    "/simulate",
    response_model=SimulateResult,
    summary="Simulate a deployment with the analytical model",
    responses={
        200: {"content": {"text/csv": {}}, "description": "Result (JSON, or CSV series)."},
        422: {"description": "Bad input; `loc` names the field, `msg` the rule."},
    },
)
async def simulate(
    req: Annotated[SimulateRequest, Body(openapi_examples=EXAMPLES)],
    settings: SettingsDep,
    format: Annotated[
        Literal["json", "csv"],
        Query(description="json: the whole result; csv: the time series, one row per sample."),
    ] = "json",
) -> Response:
    """Arrays on the uniform grid of `samples` points over [0, t_end], `summary` and `warnings`.

    The arm equations are `system.arm_model`: 'lagrange' unless the body names 'paper' (the
    paper's printed equations, which the Fig. examples name to reproduce its figures); the
    result says which in `summary.arm_model`.

    The integration runs in a worker thread, so the API keeps answering meanwhile. A run that
    the integrator could not finish still answers 200, with `status` 'failed' or
    'limit_reached', `failure` (what stopped it), `message` and the samples computed.
    """
    return await run_in_threadpool(_run, req, settings, format)
