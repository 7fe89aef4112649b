"""From a validated request to a result: the one code path of the REST API and the CLI.

Schema validation (types, ranges, unknown fields) happens in the models; the rules across
fields (r_h < H, L_0 < H, a required ``omega_0``), the configured limits and numerical
overflow of absurd but finite inputs are checked here or by the core, and every violation
comes out as :class:`~spinweb.schemas.errors.RequestInvalid` whose ``loc`` names the field in
the request body (or the object the overflow came from).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

from spinweb.core.errors import InvalidInput

from .analytical import SimulateRequest
from .budgets import BudgetsRequest, BudgetsResult
from .control import DroopControl, NoControl, ScheduledControl, SpinUpControl
from .errors import Loc, RequestInvalid, error, from_invalid_input, normalize
from .flywheel import FlywheelRequest, FlywheelResult
from .sizing import MissionRequest, SizingRequest
from .system import SystemSpec

M = TypeVar("M", bound=BaseModel)

_SYSTEM_FIELDS = set(SystemSpec.model_fields)
_CONTROL_FIELDS = set().union(
    *(c.model_fields for c in (NoControl, DroopControl, SpinUpControl, ScheduledControl))
)
_TOP_LEVEL = ("system", "control", "simulation", "flywheel", "material")


def parse(model: type[M], data: Any) -> M:
    """Validate ``data`` (decoded JSON) against ``model``; errors as :class:`RequestInvalid`."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise RequestInvalid(normalize(exc.errors(include_url=False))) from None


def _fixed(prefix: Loc) -> Callable[[str], Loc]:
    return lambda field: () if field.split(".", 1)[0] in _TOP_LEVEL else prefix


@contextmanager
def _reported(where: Loc | Callable[[str], Loc] = ()) -> Iterator[None]:
    """Turn the core's ``InvalidInput`` and arithmetic overflow into :class:`RequestInvalid`.

    ``where`` is the path the core's field names are relative to, or a function of the field.
    """
    prefix_of = where if callable(where) else _fixed(where)
    try:
        yield
    except InvalidInput as exc:
        field = str(exc.field)
        if field.startswith("flywheel_"):  # a keyword of core.analytical.simulate
            exc = InvalidInput("flywheel." + field.removeprefix("flywheel_"), exc.rule)
        raise from_invalid_input(exc, prefix_of(str(exc.field))) from None
    except ArithmeticError as exc:  # OverflowError & co. from absurd but finite inputs
        loc = where if not callable(where) else ()
        raise RequestInvalid(
            [error(loc, f"the numbers are out of range for the computation ({exc})")]
        ) from None


def _simulate_loc(field: str) -> Loc:
    head = field.split(".", 1)[0]
    if head in _TOP_LEVEL:
        return ()
    if head in _SYSTEM_FIELDS:
        return ("system",)
    if head in _CONTROL_FIELDS:
        return ("control",)
    return ("simulation",)


def _core_simulate(*args: Any, **kwargs: Any) -> Any:
    """``spinweb.core.analytical.simulate`` (imported on first use; tests may replace it)."""
    from spinweb.core.analytical import simulate

    return simulate(*args, **kwargs)


def _limits(req: SimulateRequest, max_samples: int | None, max_t_end: float | None) -> None:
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


def simulate(
    req: SimulateRequest,
    *,
    max_samples: int | None = None,
    max_t_end: float | None = None,
    max_steps: int | None = None,
) -> Any:
    """Run the analytical model; returns the core's ``AnalyticalResult``.

    ``max_samples`` and ``max_t_end`` tighten the schema's hard limits, ``max_steps`` caps the
    integrator's work (all from the settings; None: the core's own limits).
    """
    _limits(req, max_samples, max_t_end)
    sim = req.simulation
    with _reported(("system",)):
        system = req.system.to_core()
    with _reported(("control",)):
        control = req.control.to_core()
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
    extra: dict[str, float] = {} if max_steps is None else {"max_steps": max_steps}
    if req.flywheel is not None:
        extra["flywheel_inertia"] = req.flywheel.inertia
        if req.flywheel.omega_0 is not None:
            extra["flywheel_omega_0"] = req.flywheel.omega_0
        with _reported(lambda field: ("flywheel",)):
            allowable = req.flywheel.allowable_rate()
        if allowable is not None:
            extra["flywheel_omega_allowable"] = allowable
        if req.flywheel.power_limit is not None:
            extra["power_limit"] = req.flywheel.power_limit
    with _reported(_simulate_loc):
        return _core_simulate(
            system,
            control,
            sim.t_end,
            omega_0=omega_0,
            initial_length=sim.initial_length,
            samples=sim.samples,
            rtol=sim.rtol,
            **extra,
        )


def result_dict(result: Any) -> dict[str, Any]:
    """The JSON-ready dict of an ``AnalyticalResult`` (non-finite numbers as null)."""
    out = result.to_dict()
    out.setdefault("status", int(result.status))
    out.setdefault("message", str(result.message))
    return out


def dumps(data: Any, indent: int | None = None) -> str:
    """Strict JSON (no NaN/Infinity literals): non-finite floats become null.

    Without ``indent``, long lists are encoded in chunks: the C encoder holds the GIL for a
    whole call, and a result of 1e5 samples would otherwise stall other threads (the API's
    event loop) for most of a second.
    """
    if indent is not None or not isinstance(data, dict):
        return _dumps(data, indent)
    parts = []
    for key, value in data.items():
        if isinstance(value, list) and len(value) > _CHUNK:
            chunks = (_dumps(value[i : i + _CHUNK])[1:-1] for i in range(0, len(value), _CHUNK))
            encoded = "[" + ", ".join(chunks) + "]"
        else:
            encoded = _dumps(value)
        parts.append(f"{_dumps(str(key))}: {encoded}")
    return "{" + ", ".join(parts) + "}"


_CHUNK = 4096


def _dumps(data: Any, indent: int | None = None) -> str:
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


def _checked(data: dict[str, Any], loc: Loc = ()) -> dict[str, Any]:
    """``data`` if all its numbers are finite, else :class:`RequestInvalid` (overflow)."""
    bad = sorted(
        k
        for k, v in data.items()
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
    return data


def budgets(req: BudgetsRequest) -> BudgetsResult:
    """Budgets of a free deployment (Eqs. 1-4)."""
    from spinweb.core.budgets import free_deployment

    with _reported(("system",)):
        system = req.system.to_core()
    with _reported(lambda field: () if field == "omega_0" else ("system",)):
        budget = free_deployment(system, req.omega_0)
    return BudgetsResult.model_validate(_checked(budget.as_dict()))


def flywheel(req: FlywheelRequest) -> FlywheelResult:
    """Flywheel sizing for the deployed system's J_s1 at ``omega_web_final`` (Eqs. 8, 9)."""
    from spinweb.core.budgets import inertia_final
    from spinweb.core.flywheel import size

    with _reported(("system",)):
        system = req.system.to_core()
        inertia_web = inertia_final(system)
    with _reported(("material",)):
        material = req.material.to_core()

    def where(field: str) -> Loc:
        if field == "inertia_web":  # derived from the system
            return ("system",)
        return _fixed(())(field)

    with _reported(where):
        design = size(
            material,
            req.radius,
            req.safety_factor,
            inertia_web,
            req.omega_web_final,
            thickness=req.thickness,
        )
    return FlywheelResult.model_validate(_checked(design.as_dict()))


def _grid_loc(field: str) -> Loc:
    """A core field such as ``omega_max[3]`` or ``hub_radius`` as a body path."""
    m = re.fullmatch(r"(\w+)\[(\d+)\]", field)
    if m:
        return (m.group(1), int(m.group(2)))
    return tuple(p for p in field.split(".") if p)


def _reported_grid() -> Any:
    @contextmanager
    def ctx() -> Iterator[None]:
        try:
            yield
        except InvalidInput as exc:
            raise RequestInvalid([error(_grid_loc(str(exc.field)), exc.rule)]) from None
        except ArithmeticError as exc:
            raise RequestInvalid(
                [error((), f"the numbers are out of range for the computation ({exc})")]
            ) from None

    return ctx()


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


def _criteria(req: SizingRequest | MissionRequest) -> Any:
    from spinweb.core.sizing import Criteria

    with _reported(("criteria",)):
        return Criteria(**req.criteria.model_dump())


def run_sizing(
    req: SizingRequest,
    *,
    max_cells: int | None = None,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    cancel: Callable[[], bool] | None = None,
) -> dict[str, Any]:
    """The Fig. 14 search of a validated request; a JSON-ready dict (non-finite as null)."""
    from spinweb.core.sizing import FlywheelSpec, torque_power_search

    check_cells(req, max_cells)
    with _reported(("system",)):
        system = req.system.to_core()
    criteria = _criteria(req)
    fw = req.flywheel
    with _reported(("flywheel",)):
        material = fw.material.to_core() if fw.material is not None else None
        spec = FlywheelSpec(
            inertia=fw.inertia,
            material=material,
            radius=fw.radius,
            safety_factor=fw.safety_factor,
            omega_web_final=fw.omega_web_final,
        )
    with _reported_grid():
        result = torque_power_search(
            system,
            req.omega_max,
            req.hub_radius,
            criteria=criteria,
            flywheel=spec,
            tolerance=req.tolerance,
            rtol=req.rtol,
            workers=workers,
            progress=progress,
            cancel=cancel,
        )
    return _finite(result.as_dict())


def run_mission(
    req: MissionRequest,
    *,
    max_cells: int | None = None,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Inverse mission sizing of a validated request; a JSON-ready dict."""
    from spinweb.core.mission import Mission, size_mission

    check_cells(req, max_cells)
    with _reported(("system",)):
        system = req.system.to_core()
    criteria = _criteria(req)
    with _reported(("flywheel", "material")):
        material = req.flywheel.material.to_core()
    r = req.requirements
    with _reported(("requirements",)):
        mission = Mission(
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
    with _reported_grid():
        result = size_mission(
            system,
            mission,
            req.omega_max,
            req.hub_radius,
            criteria=criteria,
            tolerance=req.tolerance,
            workers=workers,
            progress=progress,
        )
    return _finite(result.as_dict())
