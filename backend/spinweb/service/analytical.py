"""Use case: one run of the analytical model (``POST /api/v1/analytical/simulate``,
``spinweb simulate``)."""

from __future__ import annotations

from spinweb.core.analytical import AnalyticalResult
from spinweb.core.analytical import simulate as core_simulate
from spinweb.schemas.analytical import SimulateRequest
from spinweb.schemas.errors import RequestInvalid, error

from .errors import reported


def _within(value: float, limit: float | None, loc: tuple[str, str], fmt: str) -> list[dict]:
    if limit is None or value <= limit:
        return []
    return [
        error(
            loc, f"Input should be less than or equal to {limit:{fmt}}", "less_than_equal", le=limit
        )
    ]


def check_limits(req: SimulateRequest, max_samples: int | None, max_t_end: float | None) -> None:
    """The settings' tighter limits on ``samples`` and ``t_end`` (422 in pydantic's words)."""
    sim = req.simulation
    problems = _within(sim.samples, max_samples, ("simulation", "samples"), "d")
    problems += _within(sim.t_end, max_t_end, ("simulation", "t_end"), "g")
    if problems:
        raise RequestInvalid(problems)


def simulate(
    req: SimulateRequest,
    *,
    max_samples: int | None = None,
    max_t_end: float | None = None,
    max_steps: int | None = None,
) -> AnalyticalResult:
    """Run the analytical model on a validated request.

    ``max_samples`` and ``max_t_end`` tighten the schema's hard limits, ``max_steps`` caps the
    integrator's work (all from the settings; None: the core's own limits). The core checks
    the rules across fields (r_h < H, L_0 < H, the default ``omega_0`` of the law) and names
    the field; :func:`~spinweb.service.errors.reported` puts it under its section.
    """
    check_limits(req, max_samples, max_t_end)
    sim = req.simulation
    with reported(("system",)):
        system = req.system.to_core()
    with reported(("control",)):
        control = req.control.to_core()
    fly = req.flywheel
    allowable = None
    if fly is not None:
        with reported(("flywheel",)):
            allowable = fly.allowable_rate()  # given, or Eq. 9 of the disc's material
    with reported():  # the core names these fields with their section: simulation.t_end
        return core_simulate(
            system,
            control,
            sim.t_end,
            omega_0=sim.omega_0,
            initial_length=sim.initial_length,
            samples=sim.samples,
            rtol=sim.rtol,
            flywheel_inertia=None if fly is None else fly.inertia,
            flywheel_omega_0=None if fly is None else fly.omega_0,
            flywheel_omega_allowable=allowable,
            power_limit=None if fly is None else fly.power_limit,
            **({} if max_steps is None else {"max_steps": max_steps}),
        )
