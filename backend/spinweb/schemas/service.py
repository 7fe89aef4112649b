"""From a validated request to a result: the one code path of the REST API and the CLI.

Schema validation (types, ranges, unknown fields) happens in the models; the rules across
fields (r_h < H, L_0 < H, a required ``omega_0``) and the configured limits are checked here or
by the core, and every violation comes out as :class:`~spinweb.schemas.errors.RequestInvalid`
whose ``loc`` names the field in the request body.
"""

from __future__ import annotations

import json
import math
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

from spinweb.core.errors import InvalidInput

from .analytical import SimulateRequest
from .budgets import BudgetsRequest, BudgetsResult
from .control import DroopControl, NoControl, ScheduledControl, SpinUpControl
from .errors import RequestInvalid, error, from_invalid_input, normalize
from .flywheel import FlywheelRequest, FlywheelResult
from .system import SystemSpec

M = TypeVar("M", bound=BaseModel)

_SYSTEM_FIELDS = set(SystemSpec.model_fields)
_CONTROL_FIELDS = set().union(
    *(c.model_fields for c in (NoControl, DroopControl, SpinUpControl, ScheduledControl))
)


def parse(model: type[M], data: Any) -> M:
    """Validate ``data`` (decoded JSON) against ``model``; errors as :class:`RequestInvalid`."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise RequestInvalid(normalize(exc.errors(include_url=False))) from None


def _core_simulate(*args: Any, **kwargs: Any) -> Any:
    """``spinweb.core.analytical.simulate`` (imported on first use; tests may replace it)."""
    from spinweb.core.analytical import simulate

    return simulate(*args, **kwargs)


def _simulate_loc(field: str) -> tuple[str, ...]:
    head = field.split(".", 1)[0]
    if head in ("system", "control", "simulation", "flywheel"):
        return ()
    if head in _SYSTEM_FIELDS:
        return ("system",)
    if head in _CONTROL_FIELDS:
        return ("control",)
    return ("simulation",)


def simulate(
    req: SimulateRequest, *, max_samples: int | None = None, max_t_end: float | None = None
) -> Any:
    """Run the analytical model; returns the core's ``AnalyticalResult``.

    ``max_samples`` and ``max_t_end`` tighten the schema's hard limits (from the settings).
    """
    sim = req.simulation
    problems = []
    if max_samples is not None and sim.samples > max_samples:
        problems.append(
            error(
                ("simulation", "samples"),
                f"Input should be less than or equal to {max_samples}",
                "less_than_equal",
                le=max_samples,
            )
        )
    if max_t_end is not None and sim.t_end > max_t_end:
        problems.append(
            error(
                ("simulation", "t_end"),
                f"Input should be less than or equal to {max_t_end:g}",
                "less_than_equal",
                le=max_t_end,
            )
        )
    if problems:
        raise RequestInvalid(problems)
    try:
        system = req.system.to_core()
    except InvalidInput as exc:
        raise from_invalid_input(exc, ("system",)) from None
    try:
        control = req.control.to_core()
    except InvalidInput as exc:
        raise from_invalid_input(exc, ("control",)) from None
    omega_0 = sim.omega_0 if sim.omega_0 is not None else control.default_omega_0()
    if omega_0 is None:
        raise RequestInvalid(
            [
                error(
                    ("simulation", "omega_0"),
                    f"Field required for the {control.law!r} control law (it has no default)",
                    "missing",
                )
            ]
        )
    flywheel: dict[str, float] = {}
    if req.flywheel is not None:
        flywheel["flywheel_inertia"] = req.flywheel.inertia
        if req.flywheel.omega_0 is not None:
            flywheel["flywheel_omega_0"] = req.flywheel.omega_0
    try:
        return _core_simulate(
            system,
            control,
            sim.t_end,
            omega_0=omega_0,
            initial_length=sim.initial_length,
            samples=sim.samples,
            rtol=sim.rtol,
            **flywheel,
        )
    except InvalidInput as exc:
        field = str(exc.field)
        if field.startswith("flywheel_"):  # keyword name -> request path
            exc = InvalidInput("flywheel." + field.removeprefix("flywheel_"), exc.rule)
        raise from_invalid_input(exc, _simulate_loc(str(exc.field))) from None


def result_dict(result: Any) -> dict[str, Any]:
    """The JSON-ready dict of an ``AnalyticalResult`` (non-finite numbers as null)."""
    out = result.to_dict()
    out.setdefault("status", int(result.status))
    out.setdefault("message", str(result.message))
    return out


def dumps(data: Any, indent: int | None = None) -> str:
    """Strict JSON (no NaN/Infinity literals): non-finite floats become null."""
    try:
        return json.dumps(data, allow_nan=False, indent=indent)
    except ValueError:
        return json.dumps(_finite(data), allow_nan=False, indent=indent)


def _finite(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    if hasattr(value, "tolist"):  # numpy array or scalar
        return _finite(value.tolist())
    return value


def budgets(req: BudgetsRequest) -> BudgetsResult:
    """Budgets of a free deployment (Eqs. 1-4)."""
    from spinweb.core.budgets import free_deployment

    try:
        system = req.system.to_core()
    except InvalidInput as exc:
        raise from_invalid_input(exc, ("system",)) from None
    try:
        budget = free_deployment(system, req.omega_0)
    except InvalidInput as exc:
        raise from_invalid_input(exc) from None
    return BudgetsResult.model_validate(_finite(budget.as_dict()))


def flywheel(req: FlywheelRequest) -> FlywheelResult:
    """Flywheel sizing for the deployed system's J_s1 at ``omega_web_final`` (Eqs. 8, 9)."""
    from spinweb.core.budgets import inertia_final
    from spinweb.core.flywheel import size

    try:
        system = req.system.to_core()
    except InvalidInput as exc:
        raise from_invalid_input(exc, ("system",)) from None
    try:
        material = req.material.to_core()
    except InvalidInput as exc:
        field = str(exc.field)
        loc = () if field.startswith("material.") else ("material",)
        raise from_invalid_input(exc, loc) from None
    try:
        design = size(
            material,
            req.radius,
            req.safety_factor,
            inertia_final(system),
            req.omega_web_final,
            thickness=req.thickness,
        )
    except InvalidInput as exc:
        if exc.field == "inertia_web":  # derived from the system
            raise from_invalid_input(exc, ("system",)) from None
        raise from_invalid_input(exc) from None
    return FlywheelResult.model_validate(_finite(design.as_dict()))
