"""The use case of each job kind, for the API (check and size a job before it is queued)
and for the worker (run it): adding a kind is one request model in
:mod:`spinweb.schemas.jobs`, one service function, and one :class:`JobKind` here."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel

from spinweb.core.result import Result
from spinweb.schemas.errors import RequestInvalid
from spinweb.schemas.fe import FEEnsembleRequest, FERequest
from spinweb.schemas.jobs import JobCreate, parse_job
from spinweb.schemas.sizing import SizingRequest

from .errors import under
from .fe import estimate_fe, estimate_fe_ensemble, fe, fe_ensemble
from .sizing import cell_estimate, sizing, sizing_inputs


@dataclass
class JobRun:
    """What a running job gets from its worker: where to report progress, whether to stop,
    how many threads it may use."""

    progress: Callable[[float, str], None]
    cancel: Callable[[], bool]
    workers: int


@dataclass(frozen=True)
class JobKind:
    """One kind of job: its size before it runs, and the run itself."""

    estimate: Callable[[Any, float | None], dict[str, Any]]
    run: Callable[[Any, JobRun], Result]


def _run_fe(req: FERequest, job: JobRun) -> Result:
    return fe(req, progress=job.progress, cancel=job.cancel)


def _run_fe_ensemble(req: FEEnsembleRequest, job: JobRun) -> Result:
    return fe_ensemble(req, workers=job.workers, progress=job.progress, cancel=job.cancel)


def _run_sizing(req: SizingRequest, job: JobRun) -> Result:
    def progress(done: int, total: int) -> None:
        job.progress(done / total if total else 1.0, f"{done} of {total} cells")

    return sizing(req, workers=job.workers, progress=progress, cancel=job.cancel)


def _sizing_estimate(req: SizingRequest, max_fe_node_steps: float | None) -> dict[str, Any]:
    sizing_inputs(req)  # the core's checks of the grid, at their fields
    return cell_estimate(req)


KINDS: dict[str, JobKind] = {
    "fe": JobKind(lambda req, limit: estimate_fe(req, limit), _run_fe),
    "fe_ensemble": JobKind(estimate_fe_ensemble, _run_fe_ensemble),
    "sizing": JobKind(_sizing_estimate, _run_sizing),
}


def check_job(
    job: JobCreate, *, max_fe_node_steps: float | None = None
) -> tuple[dict[str, Any], dict[str, Any]]:
    """A validated job body: (its params to store, normalised; its estimate), or
    :class:`RequestInvalid` with ``loc`` under ``params``."""
    params: BaseModel = job.params
    try:
        estimate = KINDS[job.kind].estimate(params, max_fe_node_steps)
    except RequestInvalid as exc:
        raise under(("params",), exc) from None
    return params.model_dump(mode="json"), estimate


def run_job(kind: str, params: dict[str, Any], job: JobRun) -> Result:
    """Run a stored job: its params validated again with the same model, then its kind's
    use case."""
    req = parse_job({"kind": kind, "params": params})
    return KINDS[req.kind].run(req.params, job)
