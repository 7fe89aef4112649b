"""Inverse mission sizing against a direct search."""

from __future__ import annotations

import math

import pytest

from spinweb.core.errors import InvalidInput
from spinweb.core.flywheel import TI_6AL_4V
from spinweb.core.mission import Mission, size_mission
from spinweb.core.sizing import FlywheelSpec, torque_power_search
from spinweb.core.system import paper_system

RPM = 2 * math.pi / 60
WS = [0.02, 0.05, 0.1, 0.2, 0.4]
RS = [2.0, 4.0, 6.3]


def mission(**kw):
    base = {
        "t_deployed_max": 600.0,
        "omega_web_final": 0.25 * RPM,
        "material": TI_6AL_4V,
        "flywheel_radius": 0.4,
        "safety_factor": 1.3,
        "torque_limit": 10.0,
        "power_limit": 2.0e4,
    }
    base.update(kw)
    return Mission(**base)


@pytest.fixture(scope="module")
def direct():
    """The same grid searched directly, with the same per-cell flywheel."""
    spec = FlywheelSpec(
        material=TI_6AL_4V, radius=0.4, safety_factor=1.3, omega_web_final=0.25 * RPM
    )
    return torque_power_search(paper_system(), WS, RS, flywheel=spec)


def test_recommendation_matches_direct_search(direct):
    m = mission()
    res = size_mission(paper_system(), m, WS, RS)
    # filter the direct search by hand
    ok = [
        c
        for c in direct.cells
        if c.found
        and c.t_deployed <= m.t_deployed_max
        and c.torque_max <= m.torque_limit
        and c.power_motor_peak <= m.power_limit
        and c.omega_flywheel_peak <= res.candidates[0].flywheel_omega_allowable
    ]
    assert ok, "the chosen limits leave no feasible design: the test would not test anything"
    assert len(ok) < len(direct.cells), "every design is feasible: the limits do not bind"
    best = min(ok, key=lambda c: c.energy_hub)
    rec = res.recommended
    assert rec is not None and rec.feasible
    assert (rec.cell.omega_max, rec.cell.hub_radius) == (best.omega_max, best.hub_radius)
    assert rec.cell.torque_max == pytest.approx(best.torque_max, rel=1e-12)
    assert sum(c.feasible for c in res.candidates) == len(ok)
    # every infeasible candidate names a binding limit among its violations
    for c in res.candidates:
        if not c.feasible:
            assert c.binding_limit in {v["limit"] for v in c.violations}
    # the flywheel of each candidate is the least disc of Eqs. 8-9
    assert rec.flywheel_thickness_min == pytest.approx(0.030, abs=0.002)
    assert rec.flywheel_mass == pytest.approx(
        TI_6AL_4V.density * math.pi * 0.4**2 * rec.flywheel_thickness_min
    )


def test_rank_by_motor_energy(direct):
    res = size_mission(paper_system(), mission(rank_by="energy_motor"), WS, RS)
    feas = [c for c in res.candidates if c.feasible]
    assert res.recommended.cell.energy_motor == min(c.cell.energy_motor for c in feas)


@pytest.mark.parametrize(
    ("kw", "binding"),
    [
        ({"torque_limit": 1e-4}, "torque_limit"),
        ({"t_deployed_max": 1.0}, "deployment_time"),
        ({"power_limit": 1e-6, "torque_limit": None}, "power_limit"),
    ],
)
def test_infeasible_names_the_binding_limit(kw, binding):
    res = size_mission(paper_system(), mission(**kw), [0.1, 0.2], [4.0])
    assert res.recommended is None
    assert all(not c.feasible for c in res.candidates)
    assert all(c.binding_limit == binding for c in res.candidates)
    assert binding in res.warnings[-1]


def test_flywheel_speed_limit_binds_fast_deployments():
    # a fast, high-rate deployment needs far more angular momentum than the flywheel sized for
    # 0.25 rpm can give within its burst speed
    res = size_mission(paper_system(), mission(torque_limit=None, power_limit=None), [0.5], [6.3])
    (c,) = res.candidates
    assert c.binding_limit == "flywheel_speed"
    assert c.cell.omega_flywheel_peak > c.flywheel_omega_allowable


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"t_deployed_max": 0.0}, "t_deployed_max"),
        ({"t_deployed_min": 700.0}, "t_deployed_min"),
        ({"torque_limit": -1.0}, "torque_limit"),
        ({"rank_by": "mass"}, "rank_by"),
        ({"flywheel_radius": math.nan}, "flywheel_radius"),
    ],
)
def test_mission_validation(kw, field):
    with pytest.raises(InvalidInput) as info:
        mission(**kw)
    assert info.value.field == field
