"""The dispersible fields of an analytical request and their limits, against the REST models.

The core cannot import pydantic; the study's limits come from the core's one table of each
input (``core.system.LIMITS``, ``core.control.LIMITS``, ``core.analytical.LIMITS``), which
the request models read too. This test derives the limits from the pydantic models as
pydantic sees them and checks that the study lists the same fields (but those that do not
enter a judged member) with the same limits, or tighter where the core has a rule the
models do not state (the 1000 rad/s rate cap of the analytical run's control law)."""

from __future__ import annotations

import math
import typing

import annotated_types as at
import pytest

from spinweb.core.analytical import LIMITS as ANALYTICAL_LIMITS
from spinweb.core.dispersion import FieldLimits, Study
from spinweb.core.dispersion.fields import catalogue
from spinweb.core.limits import MAX_TORQUE, SYSTEM_LIMITS
from spinweb.schemas.analytical import SimulationFlywheel, SimulationParams
from spinweb.schemas.control import DroopControl, ScheduledControl, SpinUpControl
from spinweb.schemas.system import SystemSpec

CORE_ONLY = {  # limits the core adds to the models' (analytical.MAX_RATE)
    ("droop", "control.omega_max"),
    ("spin_up", "control.omega_max"),
    ("droop", "simulation.omega_0"),
    ("spin_up", "simulation.omega_0"),
    ("scheduled", "simulation.omega_0"),
}


def _is_real(annotation) -> bool:
    """float, an Annotated float, or either or None."""
    if annotation is float:
        return True
    if typing.get_origin(annotation) is typing.Annotated:
        return _is_real(typing.get_args(annotation)[0])
    return any(_is_real(a) for a in typing.get_args(annotation))


def model_limits(model, prefix: str) -> dict[str, FieldLimits]:
    """``{path: FieldLimits}`` of the real-valued fields of a pydantic model."""
    out = {}
    for name, f in model.model_fields.items():
        if not _is_real(f.annotation):
            continue
        lo, lo_inc, hi, hi_inc = -math.inf, True, math.inf, True
        for m in f.metadata:
            if isinstance(m, at.Gt):
                lo, lo_inc = float(m.gt), False
            elif isinstance(m, at.Ge):
                lo, lo_inc = float(m.ge), True
            elif isinstance(m, at.Lt):
                hi, hi_inc = float(m.lt), False
            elif isinstance(m, at.Le):
                hi, hi_inc = float(m.le), True
        out[f"{prefix}.{name}"] = FieldLimits(lo, lo_inc, hi, hi_inc)
    return out


# The physical ranges' bounds (core.limits, docs/reliability.md) are checked on each
# member's request by the core; a study does not ask a distribution's tail to stay below them
# (a normal of torque_max around 100 N m would need an upper bound at 1e7 N m otherwise).
PHYSICAL_UPPER = {
    *(f"system.{k}" for k in SYSTEM_LIMITS),
    *(f"control.{k}" for k in ("torque_max", "off_time", "ramp_time", "torque")),
    *(k for k in ANALYTICAL_LIMITS if k.startswith("flywheel.")),
    "flywheel.radius",
    "flywheel.safety_factor",
}

# the flywheel's allowable rate and power limit only raise warnings of a full run: a judged
# member does not read them, so they are not dispersible
NOT_DISPERSED = {
    "flywheel.omega_allowable",
    "flywheel.radius",
    "flywheel.safety_factor",
    "flywheel.power_limit",
}

LAWS = {"droop": DroopControl, "spin_up": SpinUpControl, "scheduled": ScheduledControl}


@pytest.mark.parametrize("law", sorted(LAWS))
def test_core_table_matches_the_rest_models(law):
    models = {
        **model_limits(SystemSpec, "system"),
        **model_limits(LAWS[law], "control"),
        **model_limits(SimulationParams, "simulation"),
        **model_limits(SimulationFlywheel, "flywheel"),
    }
    core = catalogue("analytical", {"control": {"law": law}})
    assert set(core) == set(models) - NOT_DISPERSED
    for path, lim in models.items():
        if path in NOT_DISPERSED:
            continue
        mine = core[path].limits
        if path in PHYSICAL_UPPER:  # a range, not a rule: compare the rule (0 or more, ...)
            lo = (lim.lower, lim.lower_inclusive) if lim.lower >= 0 else (-math.inf, True)
            lim = FieldLimits(*lo, mine.upper, mine.upper_inclusive)
        assert mine.tighter(lim) == mine, (path, mine, lim)  # never looser than the model
        if (law, path) not in CORE_ONLY:
            assert mine == lim, (path, mine, lim)


def test_model_limits_passed_as_data_are_accepted_and_applied():
    base = {
        "system": {
            "hub_mass": 100.0,
            "hub_radius": 6.3,
            "web_side": 100.0,
            "web_mass": 122.0,
            "corner_mass": 1.0,
            "arm_model": "paper",
        },
        "control": {"law": "scheduled", "torque": 50.0, "until_fraction": 0.5},
        "simulation": {"t_end": 300.0, "omega_0": 0.3},
    }
    limits = {**model_limits(ScheduledControl, "control"), **model_limits(SystemSpec, "system")}
    st = Study.from_dict(
        {
            "base": base,
            "dispersed": [
                {
                    "path": "control.until_fraction",
                    "distribution": "uniform",
                    "lower": 0.4,
                    "upper": 1.0,
                },
                {  # the models' range of the torque bounds it: a normal must be truncated
                    "path": "control.torque",
                    "distribution": "truncated_normal",
                    "mean": 50,
                    "std": 5,
                    "lower": 0,
                    "upper": 100,
                },
            ],
            "members": 8,
        },
        limits=limits,
    )
    assert st.dispersed[0].limits == FieldLimits(0.0, False, 1.0, True)
    assert st.dispersed[1].limits == FieldLimits(-MAX_TORQUE, True, MAX_TORQUE, True)
