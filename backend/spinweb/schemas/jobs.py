"""Jobs (design.md §5): the request body, the job record as the API shows it, and the check
of a job's ``params`` by kind before it is queued.

``fe`` params are checked by :meth:`spinweb.core.fe.FEParams.from_dict` and sized with
:func:`spinweb.core.fe.estimate` (nodes x time steps, against ``SPINWEB_MAX_FE_NODE_STEPS``);
``sizing`` params are a :class:`~spinweb.schemas.sizing.SizingRequest`. Every error is a
:class:`~spinweb.schemas.errors.RequestInvalid` whose ``loc`` starts with ``"params"``.
"""

from __future__ import annotations

import re
from typing import Any, Literal

from pydantic import ConfigDict, Field

from spinweb.core.errors import InvalidInput

from .common import RequestModel, ResultModel
from .errors import Loc, RequestInvalid, error, from_invalid_input
from .service import parse
from .sizing import SIZING_EXAMPLE, SizingRequest

JobKind = Literal["fe", "fe_ensemble", "sizing"]
JobStatus = Literal["queued", "running", "succeeded", "failed", "cancelled"]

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


class JobCreate(RequestModel):
    """``POST /api/v1/jobs``: what to run."""

    kind: JobKind = Field(
        description="'fe': an FE deployment (design.md §4); 'fe_ensemble': the same FE "
        "request run several times with omega_0 perturbed in its ninth digit (the spread of a "
        "chaotic deployment, docs/fe.md); 'sizing': a Fig. 14 torque and power search over a "
        "grid of any size (design.md §3) [-]."
    )
    params: dict[str, Any] = Field(
        description="The request of the kind: for 'fe' the FE params (system, control, "
        "simulation, deployment, release_time, mesh_width, cable, damping, ...), for "
        "'fe_ensemble' {'fe': FE params, 'members': 1-64 (8), 'perturbation': relative step "
        "of omega_0 between members, at most 1e-3 (1e-9)}, for 'sizing' the body of POST "
        "/api/v1/sizing/torque-power. SI units."
    )

    model_config = ConfigDict(json_schema_extra={"examples": [FE_JOB_EXAMPLE, SIZING_JOB_EXAMPLE]})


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
    """A job as ``GET /api/v1/jobs/{id}`` shows it (times are ISO 8601 UTC)."""

    id: str = Field(description="Job id [-].")
    kind: JobKind = Field(description="fe, fe_ensemble or sizing [-].")
    status: JobStatus = Field(description="queued, running, succeeded, failed or cancelled [-].")
    progress: float = Field(description="Fraction done, 0 to 1 [-].")
    message: str = Field(description="What the job is doing or how it ended [-].")
    created_at: str = Field(description="Submitted [ISO 8601 UTC].")
    started_at: str | None = Field(description="Latest attempt started [ISO 8601 UTC].")
    finished_at: str | None = Field(description="Ended [ISO 8601 UTC].")
    heartbeat_at: str | None = Field(description="Last sign of life of its worker [UTC].")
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


class JobDetail(JobInfo):
    """One job with its params."""

    params: dict[str, Any] = Field(description="The params as submitted (sizing: normalised).")


class JobList(ResultModel):
    """``GET /api/v1/jobs``."""

    data: list[JobInfo] = Field(description="Jobs, newest first [-].")
    count: int = Field(description="Jobs matching the filters (all pages) [-].")


def _field_loc(field: str) -> Loc:
    """A core field name (``cable.density``, ``omega_max[2]``) as a path."""
    out: list[str | int] = []
    for part in field.split("."):
        m = re.fullmatch(r"(\w+)\[(\d+)\]", part)
        if m:
            out += [m.group(1), int(m.group(2))]
        elif part:
            out.append(part)
    return tuple(out)


def _core_error(exc: InvalidInput, prefix: Loc) -> RequestInvalid:
    loc = (*prefix, *_field_loc(str(exc.field)))
    return RequestInvalid([error(loc, str(exc.rule))])


def check_fe(
    params: dict[str, Any],
    max_node_steps: float | None,
    *,
    prefix: Loc = ("params",),
    members: int = 1,
) -> dict[str, Any]:
    """Validate FE ``params`` and size them; returns :func:`spinweb.core.fe.estimate` (for an
    ensemble of ``members`` runs: node-steps and wall time of all of them, and ``members``)."""
    from spinweb.core import fe

    try:
        p = fe.FEParams.from_dict(params)
        est = fe.estimate(p)
    except InvalidInput as exc:
        raise _core_error(exc, prefix) from None
    except (ArithmeticError, ValueError, MemoryError) as exc:
        raise RequestInvalid(
            [error(prefix, f"the FE problem cannot be built ({type(exc).__name__}: {exc})")]
        ) from None
    est = {k: (float(v) if isinstance(v, float) else int(v)) for k, v in est.items()}
    what = "the FE problem"
    if members > 1:
        est["members"] = members
        est["node_steps"] *= members
        est["element_steps"] *= members
        est["wall_time_estimate"] *= members
        what = f"the FE ensemble ({members} members)"
    if max_node_steps is not None and est["node_steps"] > max_node_steps:
        raise RequestInvalid(
            [
                error(
                    prefix,
                    f"{what} is too large: {est['nodes']} nodes x {est['steps']} time "
                    f"steps{f' x {members} members' if members > 1 else ''} = "
                    f"{est['node_steps']:.3g} node-steps (about "
                    f"{est['wall_time_estimate']:.3g} s), more than the limit "
                    f"SPINWEB_MAX_FE_NODE_STEPS = {max_node_steps:.3g}; use a coarser "
                    "mesh_width, a shorter simulation.t_end or fewer simulation.samples"
                    f"{' or fewer members' if members > 1 else ''}",
                    "too_large",
                    limit=max_node_steps,
                    estimate=est,
                )
            ]
        )
    return est


ENSEMBLE_KEYS = ("fe", "members", "perturbation")


def check_fe_ensemble(
    params: dict[str, Any], max_node_steps: float | None
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Validate ``fe_ensemble`` params ``{"fe": <fe params>, "members", "perturbation"}``;
    (params with the defaults filled in, estimate of the whole ensemble)."""
    from spinweb.core.fe import ensemble

    extra = [k for k in params if k not in ENSEMBLE_KEYS]
    if extra:
        raise RequestInvalid(
            [error(("params", extra[0]), "Extra inputs are not permitted", "extra_forbidden")]
        )
    fe_params = params.get("fe")
    if not isinstance(fe_params, dict):
        raise RequestInvalid(
            [error(("params", "fe"), "must be an object: the FE params of every member")]
        )
    try:
        members = ensemble.check_members(params.get("members", ensemble.DEFAULT_MEMBERS))
        eps = ensemble.check_perturbation(params.get("perturbation", ensemble.DEFAULT_PERTURBATION))
    except InvalidInput as exc:
        raise _core_error(exc, ("params",)) from None
    est = check_fe(fe_params, max_node_steps, prefix=("params", "fe"), members=members)
    return {"fe": fe_params, "members": members, "perturbation": eps}, est


def check_sizing(params: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """Validate sizing ``params``; (normalised params, estimate ``{"cells": n}``)."""
    from spinweb.core.sizing import Criteria, FlywheelSpec, cell_system

    try:
        req = parse(SizingRequest, params)
    except RequestInvalid as exc:
        raise RequestInvalid([{**e, "loc": ["params", *e["loc"]]} for e in exc.errors]) from None
    try:
        system = req.system.to_core()
    except InvalidInput as exc:
        raise from_invalid_input(exc, ("params", "system")) from None
    for i, r in enumerate(req.hub_radius):
        try:
            cell_system(system, r)
        except InvalidInput as exc:
            raise RequestInvalid([error(("params", "hub_radius", i), str(exc.rule))]) from None
    try:
        Criteria(**req.criteria.model_dump())
    except InvalidInput as exc:
        raise _core_error(exc, ("params",)) from None
    fw = req.flywheel
    try:
        FlywheelSpec(
            inertia=fw.inertia,
            material=fw.material.to_core() if fw.material is not None else None,
            radius=fw.radius,
            safety_factor=fw.safety_factor,
            omega_web_final=fw.omega_web_final,
        )
    except InvalidInput as exc:
        field = str(exc.field)
        prefix: Loc = ("params",) if field.startswith("flywheel") else ("params", "flywheel")
        raise _core_error(exc, prefix) from None
    return req.model_dump(mode="json"), {"cells": req.cells}


def check_job(
    kind: str, params: dict[str, Any], *, max_fe_node_steps: float | None = None
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Validate a job's params: (params to store, estimate); :class:`RequestInvalid` else."""
    if kind == "fe":
        return params, check_fe(params, max_fe_node_steps)
    if kind == "fe_ensemble":
        return check_fe_ensemble(params, max_fe_node_steps)
    if kind == "sizing":
        return check_sizing(params)
    raise RequestInvalid(
        [error(("kind",), "Input should be 'fe', 'fe_ensemble' or 'sizing'", "literal_error")]
    )
