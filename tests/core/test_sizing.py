"""The Fig. 14 torque/power search (docs/sizing.md), under both arm models: the default
("lagrange") and the paper's printed equations ("paper"), which its Fig. 14 was computed with."""

from __future__ import annotations

import math

import numpy as np
import pytest

from spinweb.core.analytical import simulate
from spinweb.core.control import Control
from spinweb.core.errors import InvalidInput
from spinweb.core.sizing import (
    PAPER_FLYWHEEL,
    Criteria,
    FlywheelSpec,
    judge_run,
    search_cell,
    torque_power_search,
)
from spinweb.core.system import paper_system

TOL = 1e-3
W = math.pi / 10.0


@pytest.fixture(scope="module", params=["lagrange", "paper"])
def grid(request):
    """A 3 x 3 grid on the paper's system, with each arm model."""
    system = paper_system(arm_model=request.param)
    result = torque_power_search(system, [0.1, 0.2, 0.4], [2.0, 4.0, 6.3], tolerance=TOL)
    assert result.arm_model == request.param  # the result names its model
    return result


def grid_system(grid, hub_radius):
    """The system of one column of ``grid`` (its arm model, that hub radius)."""
    return paper_system(hub_radius=hub_radius, arm_model=grid.arm_model)


def cell_at(result, omega_max, hub_radius):
    (c,) = [c for c in result.cells if c.omega_max == omega_max and c.hub_radius == hub_radius]
    return c


@pytest.mark.parametrize("arm_model", ["paper", "lagrange"])
def test_self_similarity(arm_model):
    """r_h and masses fixed: omega -> 2 omega gives M x 4, t_1 x 1/2, P_h x 8."""
    system = paper_system(arm_model=arm_model)
    a = search_cell(system, 0.15, Criteria(), PAPER_FLYWHEEL, tolerance=TOL)
    b = search_cell(system, 0.30, Criteria(), PAPER_FLYWHEEL, tolerance=TOL)
    assert a.found and b.found
    assert b.torque_max / a.torque_max == pytest.approx(4.0, rel=2 * TOL)
    assert b.t_deployed / a.t_deployed == pytest.approx(0.5, rel=2 * TOL)
    assert b.power_hub_peak / a.power_hub_peak == pytest.approx(8.0, rel=2 * TOL)
    # the energy to the hub scales as M omega t = omega^2
    assert b.energy_hub / a.energy_hub == pytest.approx(4.0, rel=2 * TOL)


def criteria_hold(system, omega_max, torque_max):
    """Judge a run from the plain simulation's samples, independently of the search."""
    crit = Criteria()
    t1_probe = simulate(
        system,
        Control("droop", torque_max=torque_max, omega_max=omega_max),
        t_end=2000.0,
        samples=20001,
    )
    t1 = t1_probe.summary["t_deployed"]
    if t1 is None:
        return False
    res = simulate(
        system,
        Control("droop", torque_max=torque_max, omega_max=omega_max),
        t_end=crit.horizon * t1,
        samples=20001,
    )
    s = res.series
    after = s["t"] > t1 * (1 + 1e-6)
    return bool(
        np.all(s["arm_length"][after] > crit.deployed_fraction * system.H)
        and np.all(np.abs(s["omega_hub"]) > crit.omega_fraction * omega_max)
        and res.summary["omega_hub_min"] > crit.omega_fraction * omega_max
    )


def test_returned_torque_succeeds_and_just_below_fails(grid):
    system = paper_system()
    for c in grid.cells:
        assert c.found and c.monotone, c
        sysc = grid_system(grid, c.hub_radius)
        assert judge_run(sysc, c.omega_max, c.torque_max) == "success"
        assert judge_run(sysc, c.omega_max, c.torque_max * (1 - 2 * TOL)) != "success"
        assert c.bracket_low is not None and c.bracket_low < c.torque_max
        assert (c.torque_max - c.bracket_low) <= TOL * c.torque_max
        assert c.bracket_low_outcome in ("hub_slow", "retracted", "not_deployed")
    # an independent check of one cell from the plain simulation's samples
    c = cell_at(grid, 0.2, 4.0)
    sysc = grid_system(grid, 4.0)
    assert criteria_hold(sysc, 0.2, c.torque_max * 1.01)
    assert not criteria_hold(sysc, 0.2, c.torque_max * 0.97)
    assert system.H == 50.0


def test_success_is_monotone_over_a_scan(grid):
    for c in grid.cells:
        sysc = grid_system(grid, c.hub_radius)
        scan = np.geomspace(0.05 * c.torque_max, 20 * c.torque_max, 40)
        ok = np.array([judge_run(sysc, c.omega_max, m) == "success" for m in scan])
        # a step function: failures then successes, switching at the returned value
        switch = np.argmax(ok)
        assert ok[switch:].all() and not ok[:switch].any(), (c.omega_max, c.hub_radius, ok)
        assert scan[switch - 1] < c.torque_max <= scan[switch] * (1 + TOL)


def test_fig14_trends(grid):
    ws, rs = [0.1, 0.2, 0.4], [2.0, 4.0, 6.3]
    t = np.array([[cell_at(grid, w, r).t_deployed for r in rs] for w in ws])
    M = np.array([[cell_at(grid, w, r).torque_max for r in rs] for w in ws])
    P = np.array([[cell_at(grid, w, r).power_hub_peak for r in rs] for w in ws])
    assert np.all(np.diff(t, axis=0) < 0) and np.all(np.diff(t, axis=1) < 0)
    assert np.all(np.diff(M, axis=0) > 0) and np.all(np.diff(M, axis=1) > 0)
    assert np.all(np.diff(P, axis=0) > 0)
    # the flywheel spins much faster than the hub: it takes far more power (paper: ~1e4 x)
    Pf = np.array([[cell_at(grid, w, r).power_flywheel_peak for r in rs] for w in ws])
    assert np.all(Pf > 100 * P)


def test_flywheel_sized_by_eq8():
    from spinweb.core.budgets import inertia_final
    from spinweb.core.flywheel import TI_6AL_4V, omega_allowable

    spec = FlywheelSpec(material=TI_6AL_4V, radius=0.4, safety_factor=1.3, omega_web_final=0.02)
    system = paper_system()
    J_f = spec.inertia_for(system)
    assert J_f * omega_allowable(TI_6AL_4V, 0.4, 1.3) == pytest.approx(inertia_final(system) * 0.02)
    c = search_cell(system, W, Criteria(), spec)
    assert c.flywheel_inertia == J_f
    assert c.omega_flywheel_initial == pytest.approx(-system.inertia_stowed() * W / J_f)


@pytest.mark.parametrize(
    ("omega_max", "hub_radius", "field"),
    [
        ([], [1.0], "omega_max"),
        ([0.1], [], "hub_radius"),
        ([0.0], [1.0], "omega_max[0]"),
        ([0.1, -1.0], [1.0], "omega_max[1]"),
        ([math.nan], [1.0], "omega_max[0]"),
        ([0.1], [math.inf], "hub_radius[0]"),
        ([0.1], [1.0, 60.0], "hub_radius[1]"),
    ],
)
def test_bad_grids(omega_max, hub_radius, field):
    with pytest.raises(InvalidInput) as info:
        torque_power_search(paper_system(), omega_max, hub_radius)
    assert info.value.field == field


def test_criteria_validation():
    with pytest.raises(InvalidInput):
        Criteria(deployed_fraction=1.5)
    with pytest.raises(InvalidInput):
        Criteria(horizon=0.5)
