"""Jobs (docs/design.md, "Jobs"): the request body of each kind, the job record as the API
shows it.

``POST /api/v1/jobs`` takes :data:`JobCreate`, a union discriminated by ``kind``: an ``fe``
job's ``params`` are an :class:`~spinweb.schemas.fe.FERequest`, an ``fe_ensemble`` job's an
:class:`~spinweb.schemas.fe.FEEnsembleRequest`, a ``sizing`` job's a
:class:`~spinweb.schemas.sizing.SizingRequest`; OpenAPI shows every field of each, and the
worker validates the stored params again with the same model (:func:`parse_job`). A kind
is one model here, one service function and one entry of ``spinweb.service.jobs.KINDS``.
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Annotated, Any, Literal, get_args

from pydantic import ConfigDict, Field, PlainSerializer, TypeAdapter, WithJsonSchema

from .common import RequestModel, ResultModel
from .errors import parse, union_tags
from .fe import FEEnsembleRequest, FERequest
from .sizing import SIZING_EXAMPLE, SizingRequest

JobStatus = Literal["queued", "running", "succeeded", "failed", "cancelled"]
"""Where a job stands (the job store's statuses are these: ``spinweb.jobs.db``)."""
JOB_STATUSES: tuple[str, ...] = get_args(JobStatus)

FE_JOB_EXAMPLE: dict[str, Any] = {
    "kind": "fe",
    "params": {
        "system": {
            "hub_mass": 100.0,
            "hub_radius": 2.0,
            "web_side": 20.0,
            "web_mass": 2.0,
            "corner_mass": 0.1,
            "arms": 4,
        },
        "control": {"law": "droop", "torque_max": 5.0, "omega_max": 2.0},
        "simulation": {"t_end": 20.0, "samples": 101},
        "deployment": "one_step",
        "mesh_width": 2.5,
        "damping": 0.05,
        "snapshots": 5,
    },
}
"""A small FE job (a 20 m web, 8 x 8 cells, 20 s): seconds on a laptop."""

SIZING_JOB_EXAMPLE: dict[str, Any] = {"kind": "sizing", "params": SIZING_EXAMPLE}


class FEJob(RequestModel):
    """An FE deployment (docs/fe.md)."""

    kind: Literal["fe"] = Field(description="'fe' [-].")
    params: FERequest = Field(description="The FE request (SI units).")

    model_config = ConfigDict(json_schema_extra={"examples": [FE_JOB_EXAMPLE]})


class FEEnsembleJob(RequestModel):
    """The same FE request run several times with omega_0 perturbed in its ninth digit: the
    spread of a chaotic deployment (docs/fe.md)."""

    kind: Literal["fe_ensemble"] = Field(description="'fe_ensemble' [-].")
    params: FEEnsembleRequest = Field(description="The FE params, members, perturbation.")


class SizingJob(RequestModel):
    """A Fig. 14 torque and power search over a grid of any size (docs/sizing.md)."""

    kind: Literal["sizing"] = Field(description="'sizing' [-].")
    params: SizingRequest = Field(description="The body of POST /api/v1/sizing/torque-power.")

    model_config = ConfigDict(json_schema_extra={"examples": [SIZING_JOB_EXAMPLE]})


JOB_MODELS = (FEJob, FEEnsembleJob, SizingJob)
"""One model per job kind; a new kind is a new model here."""

JOB_KINDS: tuple[str, ...] = tuple(
    get_args(m.model_fields["kind"].annotation)[0] for m in JOB_MODELS
)
JobKind = Literal[JOB_KINDS]  # type: ignore[valid-type]
"""The kinds of job (the job store's kinds are these: ``spinweb.jobs.db``)."""
union_tags("", JOB_KINDS)

JobCreate = Annotated[
    FEJob | FEEnsembleJob | SizingJob,
    Field(discriminator="kind", description="What to run: 'kind' and its 'params'."),
]
"""``POST /api/v1/jobs``: what to run."""

_JOB_ADAPTER: TypeAdapter[Any] = TypeAdapter(JobCreate)


def parse_job(data: Any) -> FEJob | FEEnsembleJob | SizingJob:
    """A job body validated (errors as :class:`~spinweb.schemas.errors.RequestInvalid`)."""
    return parse(_JOB_ADAPTER, data)


def iso_time(t: datetime) -> str:
    """A stored (naive UTC) time as ISO 8601 with ``Z``."""
    return t.replace(tzinfo=UTC).isoformat().replace("+00:00", "Z")


Time = Annotated[
    datetime,
    PlainSerializer(iso_time, return_type=str),
    WithJsonSchema({"type": "string", "format": "date-time"}),
]
"""A stored (naive UTC) time, written as ISO 8601 with ``Z``."""


class JobCreated(ResultModel):
    """Answer of ``POST /api/v1/jobs`` (202, ``Location: /api/v1/jobs/{id}``)."""

    id: str = Field(description="Job id [-].")
    status: JobStatus = Field(description="'queued' [-].")


class JobEstimate(ResultModel):
    """Answer of ``POST /api/v1/jobs/estimate``: the cost of a job that was not queued."""

    kind: JobKind = Field(description="fe, fe_ensemble or sizing [-].")
    estimate: dict[str, Any] = Field(
        description="fe: nodes, elements, time_step [s], stable_time_step [s], steps, "
        "node_steps, element_steps, memory_bytes, wall_time_estimate [s]; fe_ensemble: the "
        "same for all members together, and members; sizing: cells [-]."
    )
    max_fe_node_steps: float | None = Field(
        description="The server's limit SPINWEB_MAX_FE_NODE_STEPS on nodes x steps [-]."
    )


class JobInfo(ResultModel):
    """A job as ``GET /api/v1/jobs/{id}`` shows it (times are ISO 8601 UTC); built from the
    job store's record with ``JobInfo.model_validate(view)``."""

    id: str = Field(description="Job id [-].")
    kind: JobKind = Field(description="fe, fe_ensemble or sizing [-].")
    status: JobStatus = Field(description="queued, running, succeeded, failed or cancelled [-].")
    progress: float = Field(description="Fraction done, 0 to 1 [-].")
    message: str = Field(description="What the job is doing or how it ended [-].")
    created_at: Time = Field(description="Submitted [ISO 8601 UTC].")
    started_at: Time | None = Field(description="Latest attempt started [ISO 8601 UTC].")
    finished_at: Time | None = Field(description="Ended [ISO 8601 UTC].")
    heartbeat_at: Time | None = Field(description="Last sign of life of its worker [UTC].")
    error: str | None = Field(description="Why it failed, naming the limit if one [-].")
    attempts: int = Field(description="Attempts started (a lost worker's job is retried) [-].")
    max_attempts: int = Field(description="Attempts allowed (SPINWEB_JOB_MAX_ATTEMPTS) [-].")
    cancel_requested: bool = Field(description="A cancel was asked for [-].")
    worker: str | None = Field(description="host:pid of the worker of the latest attempt [-].")
    estimate: dict[str, Any] | None = Field(
        description="fe: nodes, elements, steps, node_steps, wall_time_estimate [s]; "
        "fe_ensemble: the same for all members together, and members; sizing: cells [-]."
    )
    result_available: bool = Field(description="GET .../result answers 200 [-].")
    result_bytes: int | None = Field(description="Size of the stored result [bytes].")
    history: list[dict[str, Any]] = Field(description="Attempts: worker, start, end [-].")

    model_config = ConfigDict(from_attributes=True)


class JobDetail(JobInfo):
    """One job with its params."""

    params: dict[str, Any] = Field(
        description="The params as validated: every field, the defaults filled in."
    )


class JobList(ResultModel):
    """``GET /api/v1/jobs``."""

    data: list[JobInfo] = Field(description="Jobs, newest first [-].")
    count: int = Field(description="Jobs matching the filters (all pages) [-].")
