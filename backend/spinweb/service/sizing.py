"""Use cases: the Fig. 14 torque and power search (``POST /api/v1/sizing/torque-power``,
``spinweb sizing``, jobs of kind ``sizing``) and the mission sizing (``POST
/api/v1/sizing/mission``, ``spinweb mission``)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from spinweb.core.mission import Mission, MissionResult, size_mission
from spinweb.core.sizing import (
    Criteria,
    FlywheelSpec,
    SizingResult,
    check_axes,
    torque_power_search,
)
from spinweb.core.system import System
from spinweb.schemas.errors import RequestInvalid, error
from spinweb.schemas.sizing import MissionRequest, SizingRequest

from .errors import reported


def check_cells(req: SizingRequest | MissionRequest, max_cells: int | None) -> None:
    """A synchronous request may hold at most ``max_cells`` cells (a setting)."""
    if max_cells is not None and req.cells > max_cells:
        raise RequestInvalid(
            [
                error(
                    ("omega_max",),
                    f"the grid has {len(req.omega_max)} x {len(req.hub_radius)} = {req.cells} "
                    f"cells, more than the limit of {max_cells} for a synchronous request "
                    "(SPINWEB_MAX_SIZING_CELLS); submit it as a job of kind 'sizing'",
                    "too_many_cells",
                    limit=max_cells,
                    cells=req.cells,
                )
            ]
        )


@dataclass(frozen=True)
class SizingInputs:
    """The core objects of a sizing request, each built once."""

    system: System
    criteria: Criteria
    flywheel: FlywheelSpec


def sizing_inputs(req: SizingRequest) -> SizingInputs:
    """Build the core objects of ``req`` (errors at their fields), the grid axes checked."""
    with reported(("system",)):
        system = req.system.to_core()
    with reported(("criteria",)):
        criteria = Criteria(**req.criteria.model_dump())
    fw = req.flywheel
    with reported(("flywheel", "material")):
        material = fw.material.to_core() if fw.material is not None else None
    with reported():  # FlywheelSpec names its fields flywheel.*
        spec = FlywheelSpec(
            inertia=fw.inertia,
            material=material,
            radius=fw.radius,
            safety_factor=fw.safety_factor,
            omega_web_final=fw.omega_web_final,
        )
    with reported():  # omega_max[i], hub_radius[j]
        check_axes(system, req.omega_max, req.hub_radius)
    return SizingInputs(system, criteria, spec)


def sizing(
    req: SizingRequest,
    *,
    max_cells: int | None = None,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    cancel: Callable[[], bool] | None = None,
) -> SizingResult:
    """The Fig. 14 search of a validated request (``cancelled`` with the cells so far when
    ``cancel()`` turns true)."""
    check_cells(req, max_cells)
    inp = sizing_inputs(req)
    with reported():
        return torque_power_search(
            inp.system,
            req.omega_max,
            req.hub_radius,
            criteria=inp.criteria,
            flywheel=inp.flywheel,
            tolerance=req.tolerance,
            rtol=req.rtol,
            workers=workers,
            progress=progress,
            cancel=cancel,
        )


def mission(
    req: MissionRequest,
    *,
    max_cells: int | None = None,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> MissionResult:
    """Inverse mission sizing of a validated request."""
    check_cells(req, max_cells)
    with reported(("system",)):
        system = req.system.to_core()
    with reported(("criteria",)):
        criteria = Criteria(**req.criteria.model_dump())
    with reported(("flywheel", "material")):
        material = req.flywheel.material.to_core()
    r = req.requirements
    with reported(("requirements",)):
        plan = Mission(
            t_deployed_max=r.t_deployed_max,
            t_deployed_min=r.t_deployed_min,
            torque_limit=r.torque_limit,
            power_limit=r.power_limit,
            omega_web_final=r.omega_web_final,
            rank_by=r.rank_by,
            material=material,
            flywheel_radius=req.flywheel.radius,
            safety_factor=req.flywheel.safety_factor,
        )
    with reported():
        return size_mission(
            system,
            plan,
            req.omega_max,
            req.hub_radius,
            criteria=criteria,
            tolerance=req.tolerance,
            workers=workers,
            progress=progress,
        )


def cell_estimate(req: SizingRequest) -> dict[str, Any]:
    """The size of a sizing job: ``{"cells": n}``."""
    return {"cells": req.cells}
