"""The range of each physical input: defined once (``spinweb.core.limits`` and the cores'
``LIMITS``), read by the request models and by the core, and documented.

- every bounded field of the request models carries exactly its table's bounds;
- the core refuses a value past the upper bound by itself (a Python caller, no pydantic),
  naming the field and the rule;
- the table in docs/reliability.md is the one rendered from the tables here
  (``python tests/reliability/test_input_ranges.py`` prints it).
"""

from __future__ import annotations

import sys
from pathlib import Path

import annotated_types as at
import pytest

from spinweb.core.analytical import LIMITS as ANALYTICAL
from spinweb.core.budgets import free_deployment
from spinweb.core.control import Control
from spinweb.core.errors import InvalidInput
from spinweb.core.fe.params import LIMITS as FE
from spinweb.core.flywheel import TI_6AL_4V, Material
from spinweb.core.limits import (
    BUDGET_RATE,
    CONTROL_LIMITS,
    FLYWHEEL_LIMITS,
    MISSION_LIMITS,
    SYSTEM_LIMITS,
    Limit,
)
from spinweb.core.mission import Mission
from spinweb.core.system import System
from spinweb.schemas.analytical import SimulationFlywheel
from spinweb.schemas.budgets import BudgetsRequest
from spinweb.schemas.control import DroopControl, ScheduledControl, SpinUpControl
from spinweb.schemas.fe import CableSpec
from spinweb.schemas.flywheel import FlywheelRequest, MaterialSpec
from spinweb.schemas.sizing import MissionFlywheel, Requirements, SizingFlywheel
from spinweb.schemas.system import PAPER_SYSTEM, SystemSpec

DOC = Path(__file__).resolve().parents[2] / "docs" / "reliability.md"
START, END = "<!-- input-ranges: start -->", "<!-- input-ranges: end -->"

# (request model, its field, the limit it must carry, the path in the docs)
FIELDS: list[tuple[type, str, Limit, str]] = [
    *((SystemSpec, k, lim, f"every: system.{k}") for k, lim in SYSTEM_LIMITS.items()),
    (DroopControl, "torque_max", CONTROL_LIMITS["torque_max"], "simulate, fe: control.torque_max"),
    (DroopControl, "off_time", CONTROL_LIMITS["off_time"], "simulate, fe: control.off_time"),
    (SpinUpControl, "omega_max", CONTROL_LIMITS["omega_max"], "simulate, fe: control.omega_max"),
    (SpinUpControl, "ramp_time", CONTROL_LIMITS["ramp_time"], "simulate, fe: control.ramp_time"),
    (ScheduledControl, "torque", CONTROL_LIMITS["torque"], "simulate, fe: control.torque"),
    *(
        (SimulationFlywheel, k.split(".")[1], ANALYTICAL[k], f"simulate: {k}")
        for k in ANALYTICAL
        if k.startswith("flywheel.")
    ),
    *(
        (MaterialSpec, k.split(".")[1], lim, f"every flywheel: {k}")
        for k, lim in FLYWHEEL_LIMITS.items()
        if k.startswith("material.")
    ),
    *(
        (SimulationFlywheel, k, FLYWHEEL_LIMITS[k], f"simulate: flywheel.{k}")
        for k in ("radius", "safety_factor")
    ),
    *(
        (FlywheelRequest, k, FLYWHEEL_LIMITS[k], f"flywheel: {k}")
        for k in ("safety_factor", "radius", "thickness", "omega_web_final")
    ),
    *(
        (SizingFlywheel, k, FLYWHEEL_LIMITS[k], f"sizing: flywheel.{k}")
        for k in ("inertia", "radius", "safety_factor", "omega_web_final")
    ),
    *(
        (MissionFlywheel, k, FLYWHEEL_LIMITS[k], f"mission: flywheel.{k}")
        for k in ("radius", "safety_factor")
    ),
    *((Requirements, k, lim, f"mission: requirements.{k}") for k, lim in MISSION_LIMITS.items()),
    (BudgetsRequest, "omega_0", BUDGET_RATE, "budgets: omega_0"),
    (CableSpec, "youngs_modulus", FE["cable.youngs_modulus"], "fe: cable.youngs_modulus"),
    (CableSpec, "density", FE["cable.density"], "fe: cable.density"),
]

_KINDS = {at.Gt: "gt", at.Ge: "ge", at.Lt: "lt", at.Le: "le"}


def model_bounds(model: type, name: str) -> dict[str, float]:
    """The bounds pydantic checks on ``model.name`` (and OpenAPI shows)."""
    out = {}
    for m in model.model_fields[name].metadata:  # type: ignore[attr-defined]
        for cls, key in _KINDS.items():
            if isinstance(m, cls):
                out[key] = getattr(m, key)
    return out


@pytest.mark.parametrize("model,name,limit,path", FIELDS, ids=[f[3] for f in FIELDS])
def test_the_model_carries_the_cores_range(model, name, limit, path):
    assert model_bounds(model, name) == limit.bounds(), path
    assert limit.le is not None or limit.lt is not None, f"{path} has no upper bound"


def test_the_droop_rate_is_the_common_range_above_zero():
    """Droop's no-load rate must be > 0 (the law divides by it); its upper bound is the
    common one."""
    assert model_bounds(DroopControl, "omega_max") == {
        "gt": 0,
        "le": CONTROL_LIMITS["omega_max"].le,
    }


def _past(limit: Limit) -> float:
    assert limit.le is not None
    return 10.0 * limit.le if limit.le > 0 else limit.le + 1.0


@pytest.mark.parametrize("key", sorted(SYSTEM_LIMITS))
def test_the_core_system_refuses_past_the_range(key):
    values = {**PAPER_SYSTEM, key: _past(SYSTEM_LIMITS[key])}
    values.pop("coiled_mass_on_hub", None)
    with pytest.raises(InvalidInput) as info:
        System(**values)
    assert info.value.field == key and "must be at most" in info.value.rule


@pytest.mark.parametrize(
    "law,key,others",
    [
        ("droop", "torque_max", {"omega_max": 1.0}),
        ("droop", "off_time", {"torque_max": 1.0, "omega_max": 1.0}),
        ("spin_up", "omega_max", {"ramp_time": 10.0}),
        ("spin_up", "ramp_time", {"omega_max": 1.0}),
        ("scheduled", "torque", {"until_fraction": 0.5}),
    ],
)
def test_the_core_control_refuses_past_the_range(law, key, others):
    with pytest.raises(InvalidInput) as info:
        Control(law, **{key: _past(CONTROL_LIMITS[key]), **others})
    assert info.value.field == key and "must be at most" in info.value.rule


def test_the_core_flywheel_mission_and_budgets_refuse_past_the_range():
    with pytest.raises(InvalidInput) as info:
        Material(density=1e300, poisson_ratio=0.3, ultimate_strength=1e9)
    assert info.value.field == "material.density"
    with pytest.raises(InvalidInput) as info:
        Mission(t_deployed_max=600.0, omega_web_final=0.1, material=TI_6AL_4V,
                flywheel_radius=0.4, torque_limit=1e30)  # fmt: skip
    assert info.value.field == "torque_limit" and "at most 1e+07 N m" in info.value.rule
    with pytest.raises(InvalidInput) as info:
        free_deployment(System(**{k: v for k, v in PAPER_SYSTEM.items()}), 1e300)
    assert info.value.field == "omega_0"


def render_table() -> str:
    """The markdown table of the ranges, as in docs/reliability.md."""
    lines = ["| request | input | range | unit |", "| --- | --- | --- | --- |"]
    seen = set()
    for _, _, limit, path in FIELDS:
        if path in seen:
            continue
        seen.add(path)
        text = Limit(limit.gt, limit.ge, limit.lt, limit.le, limit.integer).text()
        where, name = path.split(": ")
        lines.append(f"| {where} | `{name}` | {text} | {limit.unit or '-'} |")
    return "\n".join(lines)


def test_doc_matches_the_ranges():
    text = DOC.read_text()
    assert START in text and END in text, f"{DOC} lacks the range table's markers"
    doc_table = text.split(START, 1)[1].split(END, 1)[0].strip()
    assert doc_table == render_table(), (
        "docs/reliability.md's range table differs: "
        "python tests/reliability/test_input_ranges.py prints the current one"
    )


if __name__ == "__main__":
    sys.exit(print(render_table()))
