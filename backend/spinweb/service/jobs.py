"""The use case of each job kind, for the API (check and size a job before it is queued)
and for the worker (run it): adding a kind is one request model in
:mod:`spinweb.schemas.jobs`, one service function, and one :class:`JobKind` here.

A kind with a :class:`FanOut` (``dispersion``, ``fe_ensemble``) is not run as one job: the
worker that takes it splits it into chunks (:func:`fan_out_plan`), every chunk runs as a task
of its own on any worker (:func:`run_task`), and the job's last attempt makes the result from
every chunk's records (:func:`aggregate_job`); the job queue keeps the books
(``spinweb.jobs``)."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel

from spinweb.core.result import Result
from spinweb.schemas.dispersion import DispersionRequest
from spinweb.schemas.errors import RequestInvalid
from spinweb.schemas.fe import FEEnsembleRequest, FERequest
from spinweb.schemas.jobs import JobCreate, parse_job
from spinweb.schemas.optimal import OptimizeRequest
from spinweb.schemas.sizing import SizingRequest

from .dispersion import aggregate_members, plan, run_chunk
from .dispersion import dispersion as run_dispersion
from .dispersion import estimate as dispersion_estimate
from .errors import under
from .fe import (
    ensemble_aggregate,
    ensemble_chunk,
    ensemble_plan,
    estimate_fe,
    estimate_fe_ensemble,
    fe,
    fe_ensemble,
)
from .optimal import optimize, optimize_estimate, progress_text
from .sizing import cell_estimate, sizing, sizing_inputs


@dataclass
class JobRun:
    """What a running job gets from its worker: where to report progress, whether to stop,
    how many threads it may use."""

    progress: Callable[[float, str], None]
    cancel: Callable[[], bool]
    workers: int


@dataclass(frozen=True)
class JobLimits:
    """The settings' limits a job is checked against before it is queued."""

    max_fe_node_steps: float | None = None
    max_dispersion_members: int | None = None
    max_t_end: float | None = None
    max_samples: int | None = None


@dataclass(frozen=True)
class FanOut:
    """How a kind runs as tasks: its chunks ``(start, stop)`` (given the analytical chunk
    size), one chunk's records (fewer than its members: cancelled), the result from every
    chunk's records (``cancelled``: of the members that ran before a cancel)."""

    plan: Callable[[Any, int], list[tuple[int, int]]]
    run_chunk: Callable[[Any, int, int, str, Callable[[], bool]], list[Any]]
    aggregate: Callable[[Any, Iterable[Any], bool], Result]


@dataclass(frozen=True)
class JobKind:
    """One kind of job: its size before it runs, and the run itself (one process); a kind
    with ``fanout`` runs as tasks on the queue instead."""

    estimate: Callable[[Any, JobLimits], dict[str, Any]]
    run: Callable[[Any, JobRun], Result]
    fanout: FanOut | None = None


def _run_fe(req: FERequest, job: JobRun) -> Result:
    return fe(req, progress=job.progress, cancel=job.cancel)


def _run_fe_ensemble(req: FEEnsembleRequest, job: JobRun) -> Result:
    return fe_ensemble(req, workers=job.workers, progress=job.progress, cancel=job.cancel)


def _run_sizing(req: SizingRequest, job: JobRun) -> Result:
    def progress(done: int, total: int) -> None:
        job.progress(done / total if total else 1.0, f"{done} of {total} cells")

    return sizing(req, workers=job.workers, progress=progress, cancel=job.cancel)


def _sizing_estimate(req: SizingRequest, limits: JobLimits) -> dict[str, Any]:
    sizing_inputs(req)  # the core's checks of the grid, at their fields
    return cell_estimate(req)


def _run_optimize(req: OptimizeRequest, job: JobRun) -> Result:
    n = req.solver.max_iterations

    def progress(iteration: int, value: float) -> None:
        job.progress(min(iteration / n, 1.0), progress_text(req.objective, iteration, value, n))

    return optimize(req, max_workers=job.workers, progress=progress, cancel=job.cancel)


def _dispersion_estimate(req: DispersionRequest, limits: JobLimits) -> dict[str, Any]:
    return dispersion_estimate(
        req,
        max_fe_node_steps=limits.max_fe_node_steps,
        max_members=limits.max_dispersion_members,
        max_t_end=limits.max_t_end,
        max_samples=limits.max_samples,
    )


def _run_dispersion(req: DispersionRequest, job: JobRun) -> Result:
    def progress(done: int, total: int) -> None:
        job.progress(done / total if total else 1.0, f"{done} of {total} members")

    return run_dispersion(req, workers=job.workers, progress=progress, cancel=job.cancel)


KINDS: dict[str, JobKind] = {
    "fe": JobKind(lambda req, limits: estimate_fe(req, limits.max_fe_node_steps), _run_fe),
    "fe_ensemble": JobKind(
        lambda req, limits: estimate_fe_ensemble(req, limits.max_fe_node_steps),
        _run_fe_ensemble,  # in one job (a fan-out's reference); the queue fans it out
        FanOut(ensemble_plan, ensemble_chunk, ensemble_aggregate),
    ),
    "sizing": JobKind(_sizing_estimate, _run_sizing),
    "optimize": JobKind(lambda req, limits: optimize_estimate(req), _run_optimize),
    "dispersion": JobKind(
        _dispersion_estimate,
        _run_dispersion,
        FanOut(plan, run_chunk, aggregate_members),
    ),
}


def check_job(
    job: JobCreate,
    *,
    max_fe_node_steps: float | None = None,
    max_dispersion_members: int | None = None,
    max_t_end: float | None = None,
    max_samples: int | None = None,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """A validated job body: (its params to store, normalised; its estimate), or
    :class:`RequestInvalid` with ``loc`` under ``params``."""
    params: BaseModel = job.params
    limits = JobLimits(max_fe_node_steps, max_dispersion_members, max_t_end, max_samples)
    try:
        estimate = KINDS[job.kind].estimate(params, limits)
    except RequestInvalid as exc:
        raise under(("params",), exc) from None
    return params.model_dump(mode="json"), estimate


def run_job(kind: str, params: dict[str, Any], job: JobRun) -> Result:
    """Run a stored job: its params validated again with the same model, then its kind's
    use case."""
    req = parse_job({"kind": kind, "params": params})
    return KINDS[req.kind].run(req.params, job)


def fans_out(kind: str) -> bool:
    """True for a kind that runs as tasks on the queue."""
    entry = KINDS.get(kind)
    return entry is not None and entry.fanout is not None


def _fanout(kind: str, params: dict[str, Any]) -> tuple[FanOut, Any]:
    req = parse_job({"kind": kind, "params": params})
    fan = KINDS[req.kind].fanout
    assert fan is not None, kind
    return fan, req.params


def fan_out_plan(kind: str, params: dict[str, Any], chunk: int) -> list[tuple[int, int]]:
    """The chunks ``(start, stop)`` of a stored job of a fan-out kind."""
    fan, req = _fanout(kind, params)
    return fan.plan(req, chunk)


def run_task(
    kind: str,
    params: dict[str, Any],
    start: int,
    stop: int,
    worker: str,
    cancel: Callable[[], bool],
) -> list[Any]:
    """One chunk of a stored job of a fan-out kind: the records of its members that ran
    (all of them unless ``cancel()`` stopped it)."""
    fan, req = _fanout(kind, params)
    return fan.run_chunk(req, start, stop, worker, cancel)


def aggregate_job(
    kind: str, params: dict[str, Any], records: Iterable[Any], cancelled: bool = False
) -> Result:
    """The result of a stored job of a fan-out kind from every chunk's records (with
    ``cancelled``: of the members that ran before a cancel, status ``cancelled``)."""
    fan, req = _fanout(kind, params)
    return fan.aggregate(req, records, cancelled)
