"""Use case: the optimal deployment control (``POST /api/v1/control/optimize``, ``spinweb
optimize``, jobs of kind ``optimize``; docs/optimal.md)."""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from spinweb.core.least_droop import LeastDroop, least_droop, with_horizon
from spinweb.core.optimal import Limits, OptimalResult, Problem
from spinweb.core.optimal import optimize as core_optimize
from spinweb.schemas.errors import RequestInvalid, error
from spinweb.schemas.optimal import OptimizeRequest

from .errors import reported

# the core's names of the problem's fields -> their path in the request
_RENAME: dict[str, tuple[str | int, ...]] = {
    "knots": ("table", "knots"),
    "table_variable": ("table", "variable"),
    "knot_spacing": ("table", "spacing"),
    "samples": ("solver", "samples"),
    "rtol": ("solver", "rtol"),
    "max_iterations": ("solver", "max_iterations"),
    "tolerance": ("solver", "tolerance"),
    "workers": ("solver", "workers"),
    "flywheel_inertia": ("flywheel", "inertia"),
}


def check_size(req: OptimizeRequest, max_variables: int | None) -> None:
    """A synchronous request may have at most ``max_variables`` decision variables (the
    setting ``SPINWEB_MAX_OPTIMIZE_VARIABLES``); more: 422 that tells to submit a job."""
    n = req.variable_count
    if max_variables is not None and n > max_variables:
        raise RequestInvalid(
            [
                error(
                    ("table", "knots") if req.variables == "table" else ("droop_parameters",),
                    f"the problem has {n} decision variables, more than the limit of "
                    f"{max_variables} for a synchronous request "
                    "(SPINWEB_MAX_OPTIMIZE_VARIABLES); submit it as a job of kind 'optimize'",
                    "too_many_variables",
                    limit=max_variables,
                    variables=n,
                )
            ]
        )


@dataclass(frozen=True)
class OptimizeInputs:
    """The core problem of a request, and the least droop law its limits came from."""

    problem: Problem
    reference: LeastDroop | None


def optimize_inputs(req: OptimizeRequest, *, max_workers: int | None = None) -> OptimizeInputs:
    """The core :class:`Problem` of a validated request (errors at their fields); with
    ``limits_from`` (or without a torque limit), the sizing search's least droop law is found
    first (one sizing cell)."""
    missing = req.missing()
    if missing:
        raise RequestInvalid(missing)
    with reported(("system",)):
        system = req.system.to_core()
    given = req.limits.model_dump()
    reference = None
    if req.limits_source == "least_droop":
        with reported():  # omega_0: no droop law deploys from there
            reference = least_droop(system, req.omega_0, with_horizon(None, req.horizon))
        # the limits not given (or given as null, omega_margin aside) are the law's
        filled = {k: v for k, v in given.items() if v is not None}
        given = {**reference.limits, **filled}
        if req.limits.omega_margin is None:  # an explicit null: no margin
            given["omega_margin"] = None
    with reported():  # Limits names its fields limits.*
        limits = Limits(**given)
    initial: Any = None
    rename = dict(_RENAME)
    if req.initial_torques is not None:
        initial = list(req.initial_torques)
        rename["initial"] = ("initial_torques",)
    elif req.initial is not None:
        with reported(("initial",)):
            initial = req.initial.to_core()
    droop = None
    if req.droop is not None:
        with reported(("droop",)):
            droop = req.droop.to_core()
    workers = req.solver.workers
    if max_workers is not None:
        workers = max(1, min(workers, max_workers))
    fw = None if req.flywheel is None else req.flywheel.inertia
    with reported(rename=rename):
        problem = Problem(
            system=system,
            limits=limits,
            omega_0=req.omega_0,
            objective=req.objective,
            variables=req.variables,
            knots=req.table.knots,
            table_variable=req.table.variable,
            knot_spacing=req.table.spacing,
            t_end=req.t_end,
            horizon=req.horizon,
            droop=droop,
            droop_parameters=tuple(req.droop_parameters),
            initial=initial,
            t_initial=req.t_initial,
            flywheel_inertia=fw,
            initial_length=req.initial_length,
            samples=req.solver.samples,
            rtol=req.solver.rtol,
            max_iterations=req.solver.max_iterations,
            tolerance=req.solver.tolerance,
            workers=workers,
            output_samples=req.output_samples,
        )
    return OptimizeInputs(problem, reference)


def optimize(
    req: OptimizeRequest,
    *,
    max_variables: int | None = None,
    time_limit: float | None = None,
    max_workers: int | None = None,
    progress: Callable[[int, float], None] | None = None,
    cancel: Callable[[], bool] | None = None,
) -> OptimalResult:
    """Solve a validated request; the result holds the optimum, its verdict, the replayed run
    and (with ``limits_from``) the reference law.

    ``max_variables`` (422 above it) and ``time_limit`` [s] (a result with ``status =
    "limit_reached"`` after it) bound a synchronous request; ``max_workers`` caps the
    finite-difference threads (default: the machine's cores).
    """
    check_size(req, max_variables)
    cap = max_workers if max_workers is not None else (os.cpu_count() or 1)
    inp = optimize_inputs(req, max_workers=cap)
    with reported():
        result = core_optimize(inp.problem, progress=progress, cancel=cancel, time_limit=time_limit)
    if inp.reference is not None:
        result.reference = inp.reference.as_dict()
    return result


def optimize_estimate(req: OptimizeRequest) -> dict[str, Any]:
    """The size of an optimize job: decision variables, knots, the iteration limit."""
    missing = req.missing()
    if missing:
        raise RequestInvalid(missing)
    with reported(("system",)):
        req.system.to_core()
    return {
        "variables": req.variable_count,
        "knots": req.table.knots if req.variables == "table" else None,
        "max_iterations": req.solver.max_iterations,
    }


OBJECTIVE_UNITS = {"energy_hub": "J", "energy_motor": "J", "power_peak": "W", "time": "s"}


def progress_text(objective: str, iteration: int, value: float, max_iterations: int) -> str:
    """``iteration 7 (of at most 200): energy_hub = 113.3 J``."""
    unit = OBJECTIVE_UNITS.get(objective, "")
    return f"iteration {iteration} (of at most {max_iterations}): {objective} = {value:.6g} {unit}"
