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
from fastapi.exceptions import RequestValidationError
from sse_starlette.sse import EventSourceResponse
from starlette.concurrency import run_in_threadpool

from spinweb.jobs.backend import JobsBackend, open_backend
from spinweb.jobs.db import JobView, SQLAlchemyError
from spinweb.jobs.submit import cancel, submit
from spinweb.schemas.dispersion import DISPERSION_JOB_EXAMPLE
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
from spinweb.service import check_job, fe_vtk_zip
from spinweb.settings import Settings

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


def _checked(req: JobCreate, settings: Settings) -> tuple[dict[str, Any], dict[str, Any]]:
    return check_job(
        req,
        max_fe_node_steps=settings.max_fe_node_steps,
        max_dispersion_members=settings.max_dispersion_members,
        max_t_end=settings.max_t_end,
        max_samples=settings.max_samples,
    )


_422 = {422: {"description": "Bad params (`loc` names the field), or a limit (named) is hit."}}
QUEUE_FULL_RETRY_AFTER = 30  # [s] the Retry-After of a full queue's 429 (docs/api.md)


@router.post(
    "",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=JobCreated,
    summary="Submit a job (fe, fe_ensemble, sizing or dispersion)",
    responses={
        202: {"description": "Queued; `Location` is the job's URL."},
        **_422,
        429: {
            "description": "The queue is full (`SPINWEB_MAX_QUEUED_JOBS` jobs waiting); "
            "`Retry-After` says when to try again [s]."
        },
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
                "dispersion": {
                    "summary": "The paper's droop case under tolerances, 1000 members",
                    "value": DISPERSION_JOB_EXAMPLE,
                },
            }
        ),
    ],
    request: Request,
    response: Response,
    settings: SettingsDep,
    jobs: JobsDep,
) -> JobCreated:
    """Check `params` for the kind (422 naming the field), then queue the job.

    Limits: at most `SPINWEB_MAX_QUEUED_JOBS` jobs waiting (429 with `Retry-After` beyond,
    the body is not at fault); an `fe` job of at most
    `SPINWEB_MAX_FE_NODE_STEPS` nodes x time steps (the refusal shows the estimate); a
    `dispersion` study of at most `SPINWEB_MAX_DISPERSION_MEMBERS` members (an FE study's
    size counts every member). A dispersion job's members run as tasks on every worker."""
    params, estimate = _checked(req, settings)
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
    if job is None:  # not the body's fault: 429, as HTTP (RFC 6585) and OGC API-Processes say
        limit = settings.max_queued_jobs
        raise HTTPException(
            status.HTTP_429_TOO_MANY_REQUESTS,
            detail=f"the queue is full: {limit} job{'s are' if limit != 1 else ' is'} waiting, "
            "the limit "
            f"SPINWEB_MAX_QUEUED_JOBS = {limit}; try again when some have started",
            headers={"Retry-After": str(QUEUE_FULL_RETRY_AFTER)},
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
    _, estimate = _checked(req, settings)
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
    summary="The result of a finished job (JSON, CSV, or VTK for ParaView)",
    responses={
        200: {
            "content": {"application/json": {}, "text/csv": {}, "application/zip": {}},
            "description": "The result (also the series so far of a failed or cancelled FE "
            "run, whose `status` says so); `format=vtk`: a zip of the FE snapshots as a "
            "ParaView time series (`job-ID/job-ID.pvd` and one `.vtu` per snapshot).",
        },
        404: {"description": "No such job."},
        409: {"description": "Not finished yet, or ended without a result (or snapshots)."},
        422: {"description": "`format=vtk` for a job that is not of kind `fe`."},
    },
)
def get_result(
    job_id: str,
    jobs: JobsDep,
    format: Annotated[
        Literal["json", "csv", "vtk"],
        Query(
            description="json: the whole result; csv: the time series (fe), the cells "
            "(sizing) or the members (dispersion, fe_ensemble); vtk (fe only): the snapshots "
            "as VTK files for ParaView, zipped (docs/fe.md)."
        ),
    ] = "json",
) -> Response:
    """409 until the job has finished; fe: the simulation result, sizing: `{"cells": [...]}`,
    dispersion: the aggregate (probability, percentiles, sensitivities; its members as CSV)
    (docs/api.md)."""
    job = _get(jobs, job_id)
    if format == "vtk" and job.kind != "fe":
        raise RequestValidationError(
            [
                error(
                    ("query", "format"),
                    f"only fe jobs have snapshots for VTK; job {job_id} is of kind {job.kind!r}",
                    "no_vtk",
                )
            ]
        )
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
    if format == "vtk":
        try:
            archive = fe_vtk_zip(res.json_text, f"job-{job_id}")
        except RequestInvalid as exc:
            why = "; ".join(e["msg"] for e in exc.errors)
            raise HTTPException(
                status.HTTP_409_CONFLICT, detail=f"job {job_id} has no VTK form: {why}"
            ) from None
        headers["Content-Disposition"] = f'attachment; filename="job-{job_id}-vtk.zip"'
        return Response(archive, media_type="application/zip", headers=headers)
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
    seconds (its worker polls the flag) and ends `cancelled`. A dispersion job's remaining
    members stop; its result is the aggregate of the members that ran (status cancelled)."""
    _get(jobs, job_id)
    with _database():
        job = cancel(jobs.store, jobs.huey, job_id)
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
