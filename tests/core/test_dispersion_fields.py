"""The dispersible fields of an analytical request and their limits, against the REST models.

The core cannot import pydantic, so it keeps its own table of the analytical request's real
fields and their limits. This test derives the same table from the pydantic models (the
way the service layer passes the models' limits to a study) and checks that both list the
same fields and that the core's limits are those of the models, or tighter where the core
has a rule the models do not state (the 1000 rad/s rate cap of the analytical run)."""

from __future__ import annotations

import math
import typing

import annotated_types as at
import pytest

from spinweb.core.dispersion import FieldLimits, Study
from spinweb.core.dispersion.fields import catalogue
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
    assert set(core) == set(models)
    for path, lim in models.items():
        mine = core[path].limits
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
                {"path": "control.torque", "distribution": "normal", "mean": 50, "std": 5},
            ],
            "members": 8,
        },
        limits=limits,
    )
    assert st.dispersed[0].limits == FieldLimits(0.0, False, 1.0, True)
    assert st.dispersed[1].limits == FieldLimits()  # unbounded: a normal is fine there
