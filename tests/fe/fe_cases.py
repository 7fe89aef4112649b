"""Shared helpers of the FE tests."""

from __future__ import annotations

import math
from typing import Any

from spinweb.core.system import paper_system as core_paper_system

PI_10 = math.pi / 10.0


def paper_system(**over: Any) -> dict[str, Any]:
    """The paper's system (:func:`spinweb.core.system.paper_system`) as a request dict, with
    ``over`` applied unvalidated (so a test can send a bad value to the FE checks)."""
    return {**core_paper_system().as_dict(), **over}


DROOP = {"law": "droop", "torque_max": 126.0, "omega_max": PI_10}

#: The undamped, frictionless model with the paper's sticking (kinematic) contact: what the
#: conservation and closed-form tests need (the defaults damp and have Coulomb friction).
UNDAMPED: dict[str, Any] = {"damping": 0.0, "mass_damping": 0.0, "contact_friction": None}


def uncontrolled_arms(**over: Any) -> dict[str, Any]:
    """Arms-only params, M = 0 from pi/10 for 40 s: they coil off, the hub reverses and winds
    them back (contact events of every kind). 40 elements per arm (not the default 80): the
    tests that use it check conservation and contact events, not the agreement with the
    analytical model, so the cheaper arm does."""
    return {
        "system": paper_system(),
        "control": {"law": "none"},
        "simulation": {"t_end": 40.0, "samples": 401, "omega_0": PI_10},
        "deployment": "arms",
        "arm_elements": 40,
        "snapshots": 0,
        **over,
    }


def rejected_field(key: str, value: Any) -> str:
    """The field :class:`~spinweb.core.errors.InvalidInput` names when the FE params get
    ``key = value`` (fails the test when they are accepted)."""
    import pytest

    from spinweb.core.errors import InvalidInput
    from spinweb.core.fe import FEParams

    p = {"system": paper_system(), "control": {"law": "none"}, key: value}
    p["simulation"] = {"t_end": 1.0, "omega_0": PI_10}
    with pytest.raises(InvalidInput) as e:
        FEParams.from_dict(p)
    return str(e.value.field)


def with_changes(request: dict[str, Any], changes: dict[str, Any]) -> dict[str, Any]:
    """A deep copy of the FE ``request`` with ``changes`` applied, each keyed ``"name"`` (top
    level) or ``"section.name"`` (e.g. ``"simulation.t_end"``, ``"control.off_time"``)."""
    import json

    p: dict[str, Any] = json.loads(json.dumps(request))
    for key, value in changes.items():
        section, _, name = key.rpartition(".")
        (p[section] if section else p)[name] = value
    return p
