"""``/api/v1/jobs``: the job queue (docs/design.md, "Jobs") for FE runs and large sizing grids.

The records live in the job database (``SPINWEB_DATABASE_URL``), so any API process answers
for any job, whichever worker ran it; the messages go to ``SPINWEB_QUEUE_URL``.
"""

from __future__ import annotations

import asyncio
import json
import threading
from collections.abc import AsyncIterator, Iterator
from contextlib import contextmanager
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Body, Depends, HTTPException, Query, Request, Response, status
from sse_starlette.sse import EventSourceResponse
from starlette.concurrency import run_in_threadpool

from spinweb.jobs.backend import JobsBackend, open_backend
from spinweb.jobs.db import JobView, SQLAlchemyError
from spinweb.jobs.submit import submit
from spinweb.schemas.errors import RequestInvalid, error
from spinweb.schemas.jobs import (
    FE_JOB_EXAMPLE,
    SIZING_JOB_EXAMPLE,
    JobCreate,
    JobCreated,
    JobDetail,
    JobEstimate,
    JobInfo,
    JobKind,
    JobList,
    JobStatus,
)
from spinweb.service import check_job

from ..deps import SettingsDep

router = APIRouter(prefix="/jobs", tags=["jobs"])

MAX_OFFSET = 2**31 - 1  # a larger offset overflowed the database's integer (a 500)
EVENTS_POLL = 0.5  # seconds between reads of the record by the event stream
_lock = threading.Lock()


def jobs_backend(request: Request, settings: SettingsDep) -> JobsBackend:
    backend = getattr(request.app.state, "jobs", None)
    if backend is None:
        with _lock:
            backend = getattr(request.app.state, "jobs", None)
            if backend is None:
                backend = request.app.state.jobs = open_backend(settings)
    return backend


JobsDep = Annotated[JobsBackend, Depends(jobs_backend)]


@contextmanager
def _database() -> Iterator[None]:
    """A database that cannot be reached is 503 (not a 500)."""
    try:
        yield
    except SQLAlchemyError as exc:
        raise HTTPException(
            status.HTTP_503_SERVICE_UNAVAILABLE,
            detail=f"the job database is not available ({type(exc).__name__}); try again",
        ) from None


def _get(jobs: JobsBackend, job_id: str) -> JobView:
    with _database():
        job = jobs.store.get(job_id)
    if job is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, detail=f"no job with id {job_id!r}")
    return job


_422 = {422: {"description": "Bad params (`loc` names the field), or a limit (named) is hit."}}


@router.post(
    "",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=JobCreated,
    summary="Submit a job (fe, fe_ensemble or sizing)",
    responses={
        202: {"description": "Queued; `Location` is the job's URL."},
        **_422,
        503: {"description": "The job database is not available."},
    },
)
def create_job(
    req: Annotated[
        JobCreate,
        Body(
            openapi_examples={
                "fe": {"summary": "A small FE deployment", "value": FE_JOB_EXAMPLE},
                "sizing": {"summary": "A Fig. 14 grid", "value": SIZING_JOB_EXAMPLE},
            }
        ),
    ],
    request: Request,
    response: Response,
    settings: SettingsDep,
    jobs: JobsDep,
) -> JobCreated:
    """Check `params` for the kind (422 naming the field), then queue the job.

    Limits: at most `SPINWEB_MAX_QUEUED_JOBS` jobs waiting; an `fe` job of at most
    `SPINWEB_MAX_FE_NODE_STEPS` nodes x time steps (the refusal shows the estimate)."""
    params, estimate = check_job(req, max_fe_node_steps=settings.max_fe_node_steps)
    with _database():
        job = submit(
            jobs.store,
            jobs.huey,
            req.kind,
            params,
            estimate=estimate,
            max_attempts=settings.job_max_attempts,
            max_queued=settings.max_queued_jobs,
        )
    if job is None:
        limit = settings.max_queued_jobs
        raise RequestInvalid(
            [
                error(
                    (),
                    f"the queue is full: {limit} jobs are waiting, the limit "
                    f"SPINWEB_MAX_QUEUED_JOBS = {limit}; try again when some have started",
                    "queue_full",
                    limit=limit,
                )
            ]
        )
    response.headers["Location"] = f"{request.url.path.rstrip('/')}/{job.id}"
    return JobCreated(id=job.id, status=job.status)  # type: ignore[arg-type]


@router.post(
    "/estimate",
    response_model=JobEstimate,
    summary="Check a job body and estimate its cost, without queueing it",
    responses={200: {"description": "The params are valid; the estimate."}, **_422},
)
def estimate_job(req: JobCreate, settings: SettingsDep) -> JobEstimate:
    """The same checks as `POST /jobs` (422 naming the field, or the size limit with the
    estimate), but nothing is queued: `fe` answers nodes, elements, time step, steps,
    node-steps and the expected wall time [s] of one worker; `fe_ensemble` the same for all
    members; `sizing` the number of cells."""
    _, estimate = check_job(req, max_fe_node_steps=settings.max_fe_node_steps)
    return JobEstimate(
        kind=req.kind, estimate=estimate, max_fe_node_steps=settings.max_fe_node_steps
    )


@router.get("", response_model=JobList, summary="List jobs, newest first")
def list_jobs(
    jobs: JobsDep,
    status_: Annotated[
        list[JobStatus] | None,
        Query(alias="status", description="Only these statuses (repeat for several)."),
    ] = None,
    kind: Annotated[
        list[JobKind] | None, Query(description="Only these kinds (repeat for several).")
    ] = None,
    limit: Annotated[int, Query(ge=1, le=500, description="Page size [-].")] = 50,
    offset: Annotated[int, Query(ge=0, le=MAX_OFFSET, description="Jobs to skip [-].")] = 0,
) -> JobList:
    """`data` is one page, `count` the number of all jobs that match the filters."""
    with _database():
        rows, count = jobs.store.list(
            statuses=status_ or (), kinds=kind or (), limit=limit, offset=offset
        )
    return JobList(data=[JobInfo.model_validate(j) for j in rows], count=count)


@router.get(
    "/{job_id}",
    response_model=JobDetail,
    summary="Status and progress of a job",
    responses={404: {"description": "No such job."}},
)
def get_job(job_id: str, jobs: JobsDep) -> JobDetail:
    """`status` is queued, running, succeeded, failed or cancelled; `progress` 0 to 1."""
    return JobDetail.model_validate(_get(jobs, job_id))


@router.get(
    "/{job_id}/result",
    summary="The result of a finished job (JSON, or CSV)",
    responses={
        200: {
            "content": {"application/json": {}, "text/csv": {}},
            "description": "The result (also the series so far of a failed or cancelled FE "
            "run, whose `status` says so).",
        },
        404: {"description": "No such job."},
        409: {"description": "Not finished yet, or ended without a result."},
    },
)
def get_result(
    job_id: str,
    jobs: JobsDep,
    format: Annotated[
        Literal["json", "csv"],
        Query(description="json: the whole result; csv: the time series (fe) or the cells."),
    ] = "json",
) -> Response:
    """409 until the job has finished; fe: the simulation result, sizing: `{"cells": [...]}`
    (docs/api.md)."""
    job = _get(jobs, job_id)
    if not job.terminal:
        raise HTTPException(
            status.HTTP_409_CONFLICT,
            detail=f"job {job_id} is {job.status}; its result is there once it has finished",
        )
    with _database():
        res = jobs.store.result(job_id) if job.result_bytes is not None else None
    if res is None:
        why = f": {job.error}" if job.error else ""
        raise HTTPException(
            status.HTTP_409_CONFLICT, detail=f"job {job_id} {job.status} without a result{why}"
        )
    headers = {"X-Job-Status": job.status}
    if format == "csv":
        if res.csv_text is None:
            raise HTTPException(
                status.HTTP_409_CONFLICT, detail=f"job {job_id} has no CSV form of its result"
            )
        headers["Content-Disposition"] = f'attachment; filename="job-{job_id}.csv"'
        return Response(res.csv_text, media_type="text/csv", headers=headers)
    return Response(res.json_text, media_type="application/json", headers=headers)


@router.post(
    "/{job_id}/cancel",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=JobCreated,
    summary="Cancel a job",
    responses={404: {"description": "No such job."}, 409: {"description": "Already ended."}},
)
def cancel_job(job_id: str, jobs: JobsDep) -> JobCreated:
    """A queued job is cancelled at once and never starts; a running one stops within a few
    seconds (its worker polls the flag) and ends `cancelled`."""
    _get(jobs, job_id)
    with _database():
        job = jobs.store.request_cancel(job_id)
    assert job is not None
    if job.status in ("succeeded", "failed"):
        raise HTTPException(
            status.HTTP_409_CONFLICT, detail=f"job {job_id} has already {job.status}"
        )
    return JobCreated(id=job.id, status=job.status)  # type: ignore[arg-type]


@router.get(
    "/{job_id}/events",
    summary="Status and progress as server-sent events",
    responses={
        200: {"content": {"text/event-stream": {}}, "description": "The event stream."},
        404: {"description": "No such job."},
    },
)
async def job_events(job_id: str, request: Request, jobs: JobsDep) -> EventSourceResponse:
    """A `status` event (data: the job as `GET /jobs/{id}`) on every change of status,
    progress or message, then one `end` event when the job has ended; the stream closes."""
    await run_in_threadpool(_get, jobs, job_id)

    async def stream() -> AsyncIterator[dict[str, str]]:
        last: tuple[Any, ...] | None = None
        n = 0
        while not await request.is_disconnected():
            try:
                job = await run_in_threadpool(jobs.store.get, job_id)
            except SQLAlchemyError:
                await asyncio.sleep(EVENTS_POLL * 4)
                continue
            if job is None:
                return
            state = (job.status, round(float(job.progress or 0.0), 4), job.message, job.attempts)
            if state != last:
                last = state
                n += 1
                data = JobInfo.model_validate(job).model_dump_json()
                yield {"event": "status", "id": str(n), "data": data}
            if job.terminal:
                end = {"id": job.id, "status": job.status, "error": job.error}
                yield {"event": "end", "id": str(n + 1), "data": json.dumps(end)}
                return
            await asyncio.sleep(EVENTS_POLL)

    return EventSourceResponse(stream(), ping=15)
