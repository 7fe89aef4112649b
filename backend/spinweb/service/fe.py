"""Use cases of the FE model: one run (jobs of kind ``fe``, ``spinweb fe``), an ensemble
(``spinweb fe --ensemble`` in one process; the job kind ``fe_ensemble`` fanned out over the
queue's workers, one member per task: :func:`ensemble_plan`, :func:`ensemble_chunk`,
:func:`ensemble_aggregate`) and the size of either before it runs."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

import orjson

from spinweb.core import fe as core_fe
from spinweb.core.fe import EnsembleResult, FEParams, FEResult
from spinweb.core.fe import vtk as core_vtk
from spinweb.schemas.errors import Loc, RequestInvalid, error
from spinweb.schemas.fe import FEEnsembleRequest, FERequest
from spinweb.settings import get_settings

from .errors import reported


def fe_params(req: FERequest, prefix: Loc = ()) -> FEParams:
    """The core's :class:`FEParams` of a validated request: the rules across fields (an even
    number of cells, four arms for a web, ``release_time`` before ``t_end``) checked by the
    core, errors under ``prefix``. ``threads`` left out: ``SPINWEB_FE_THREADS``."""
    params = req.to_params()
    params.setdefault("threads", get_settings().fe_threads)  # SPINWEB_FE_THREADS
    with reported(prefix):
        return FEParams.from_dict(params)


def estimate_fe(
    req: FERequest,
    max_node_steps: float | None = None,
    *,
    prefix: Loc = (),
    members: int = 1,
    what: str | None = None,
) -> dict[str, Any]:
    """Nodes, elements, steps, node-steps and the wall-time estimate [s] of a run (of an
    ensemble of ``members`` runs: of all of them, and ``members``); 422 at ``prefix`` when
    it is larger than ``max_node_steps`` (``SPINWEB_MAX_FE_NODE_STEPS``); ``what`` names the
    problem in that message."""
    p = fe_params(req, prefix)
    try:
        est = core_fe.estimate(p)
    except (ArithmeticError, ValueError, MemoryError) as exc:
        raise RequestInvalid(
            [error(prefix, f"the FE problem cannot be built ({type(exc).__name__}: {exc})")]
        ) from None
    est = {k: (float(v) if isinstance(v, float) else int(v)) for k, v in est.items()}
    name = what or "the FE problem"
    if members > 1:
        est["members"] = members
        est["node_steps"] *= members
        est["element_steps"] *= members
        est["wall_time_estimate"] *= members
        name = what or f"the FE ensemble ({members} members)"
    if max_node_steps is not None and est["node_steps"] > max_node_steps:
        raise RequestInvalid(
            [
                error(
                    prefix,
                    f"{name} is too large: {est['nodes']} nodes x {est['steps']} time "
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


def estimate_fe_ensemble(
    req: FEEnsembleRequest, max_node_steps: float | None = None
) -> dict[str, Any]:
    """:func:`estimate_fe` of all the members of an ensemble together."""
    return estimate_fe(req.fe, max_node_steps, prefix=("fe",), members=req.members)


def fe(req: FERequest, progress: Any = None, cancel: Any = None) -> FEResult:
    """One FE run; ``progress(fraction, message)``, ``cancel()`` polled between chunks."""
    return core_fe.run(fe_params(req), progress=progress, cancel=cancel)


def fe_ensemble(
    req: FEEnsembleRequest,
    *,
    workers: int | None = None,
    progress: Any = None,
    cancel: Any = None,
) -> EnsembleResult:
    """The ensemble of ``req.members`` runs with ``omega_0`` perturbed."""
    with reported():
        return core_fe.run_ensemble(
            fe_params(req.fe, ("fe",)),
            members=req.members,
            perturbation=req.perturbation,
            workers=workers,
            progress=progress,
            cancel=cancel,
        )


# ---- the ensemble's fan-out (job kind ``fe_ensemble``: one member per task) ----------------


def ensemble_plan(req: FEEnsembleRequest, chunk: int) -> list[tuple[int, int]]:
    """The tasks of an ensemble job: one member each (``chunk`` is the analytical
    dispersion's and does not apply)."""
    return [(k, k + 1) for k in range(req.members)]


def ensemble_chunk(
    req: FEEnsembleRequest,
    start: int,
    stop: int,
    worker: str,
    cancel: Callable[[], bool] | None = None,
) -> list[dict[str, Any]]:
    """Members ``start .. stop - 1`` of the ensemble run here, each recording ``worker``:
    their records (fewer when ``cancel()`` stopped one)."""
    with reported():
        return core_fe.run_members(
            fe_params(req.fe, ("fe",)),
            req.members,
            req.perturbation,
            range(start, stop),
            worker=worker,
            cancel=cancel,
        )


def ensemble_aggregate(
    req: FEEnsembleRequest, records: Iterable[Any], cancelled: bool = False
) -> EnsembleResult:
    """The ensemble's result from every member's record (with ``cancelled``: of the members
    that ran before a cancel, the others counted as cancelled)."""
    with reported():
        return core_fe.ensemble_result(
            fe_params(req.fe, ("fe",)), req.members, req.perturbation, records, cancelled
        )


def _fe_data(result: FEResult | Mapping[str, Any] | str | bytes) -> Mapping[str, Any]:
    if isinstance(result, FEResult):
        return result.to_data()
    if isinstance(result, str | bytes):
        data = orjson.loads(result)
        if not isinstance(data, Mapping):
            raise RequestInvalid([error(("snapshots",), "the result is not an FE result")])
        return data
    return result


def write_fe_vtk(
    result: FEResult | Mapping[str, Any] | str | bytes, directory: str | Path, name: str = "fe"
) -> Path:
    """The snapshots of an FE result (the result, its data or its JSON) as ParaView files:
    ``directory/NAME.pvd`` and one ``NAME_NNNN.vtu`` per snapshot; returns the ``.pvd``."""
    data = _fe_data(result)
    with reported():
        return core_vtk.write_vtk(data, directory, name)


def fe_vtk_zip(result: FEResult | Mapping[str, Any] | str | bytes, name: str = "fe") -> bytes:
    """:func:`write_fe_vtk`'s files as a zip archive, in a folder ``NAME/``."""
    data = _fe_data(result)
    with reported():
        return core_vtk.vtk_zip(data, name)
