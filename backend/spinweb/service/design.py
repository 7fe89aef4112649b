"""Use cases in closed form: the budgets of a free deployment (``POST /api/v1/budgets``) and
the flywheel sizing (``POST /api/v1/flywheel``)."""

from __future__ import annotations

import math

from spinweb.core.budgets import Budget, free_deployment, inertia_final
from spinweb.core.flywheel import FlywheelDesign, size
from spinweb.core.result import Result
from spinweb.schemas.budgets import BudgetsRequest
from spinweb.schemas.errors import Loc, RequestInvalid, error
from spinweb.schemas.flywheel import FlywheelRequest

from .errors import reported


def finite_result(result: Result, loc: Loc = ()) -> None:
    """:class:`RequestInvalid` (overflow) when a closed-form result holds a non-finite
    number: finite but absurd inputs (a mass of 1e300 kg) overflow the formulas."""
    bad = sorted(
        k
        for k, v in result.payload().items()
        if isinstance(v, float | int) and not isinstance(v, bool) and not math.isfinite(v)
    )
    if bad:
        raise RequestInvalid(
            [
                error(
                    loc,
                    "the numbers are out of range for the computation: "
                    f"{', '.join(bad)} would not be finite",
                )
            ]
        )


def budgets(req: BudgetsRequest) -> Budget:
    """Budgets of a free deployment (Eqs. 1-4)."""
    with reported(("system",)):
        system = req.system.to_core()
    with reported():
        budget = free_deployment(system, req.omega_0)
    finite_result(budget)
    return budget


def flywheel(req: FlywheelRequest) -> FlywheelDesign:
    """Flywheel sizing for the deployed system's J_s1 at ``omega_web_final`` (Eqs. 8, 9)."""
    with reported(("system",)):
        system = req.system.to_core()
        inertia_web = inertia_final(system)
    with reported(("material",)):
        material = req.material.to_core()
    with reported(rename={"inertia_web": ("system",)}):  # J_s1 is derived from the system
        design = size(
            material,
            req.radius,
            req.safety_factor,
            inertia_web,
            req.omega_web_final,
            thickness=req.thickness,
        )
    finite_result(design)
    return design
