"""The optimal deployment control (``spinweb.core.optimal``), checked against theory.

* Least time with only a torque bound: Pontryagin's principle makes the optimum bang-bang
  (the Hamiltonian is linear in M), so the knots sit on the bounds except next to a switch,
  and the switch beats either bound held throughout.
* Against the least droop law of the sizing search (pi/10 rad/s, r_h = 6.3 m, each arm
  model named): at that law's deployment time, with its peak torque and power as limits and
  the sizing's hub margin, the optimum uses no more hub energy and meets every limit on the
  replay; and the optimiser over the droop law's own M_max finds the sizing search's answer.
* Refining the table (40 -> 80 knots) changes the optimum by less than 1 %.
* Infeasible problems end with the binding constraint named; the settling and final-rate
  constraints hold on the replay; the result follows scipy's contract.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from spinweb.core.analytical import simulate
from spinweb.core.control import Control
from spinweb.core.errors import InvalidInput
from spinweb.core.optimal import Limits, Problem, optimize
from spinweb.core.sizing import PAPER_FLYWHEEL, Criteria, search_cell
from spinweb.core.system import paper_system

PI_10 = math.pi / 10.0
MARGIN = PI_10 / 20.0  # the sizing criterion |omega_h| > omega_max / 20
TOL = 1e-3  # the optimiser's feasibility tolerance (relative to each constraint's scale)


@pytest.fixture(scope="module", params=["paper", "lagrange"])
def least_droop(request):
    """The sizing search's least droop law at (pi/10 rad/s, 6.3 m) and its run on [0, 2 t_1]."""
    system = paper_system(arm_model=request.param)
    cell = search_cell(system, PI_10, Criteria(), PAPER_FLYWHEEL)
    law = Control("droop", torque_max=cell.torque_max, omega_max=PI_10)
    run = simulate(system, law, 2.0 * cell.t_deployed, samples=4001)
    return system, cell, law, run


def droop_limits(run, t_deployed):
    """The least droop law's own figures as the limits: its peak torque and power, its
    deployment time, and the sizing's hub margin."""
    return Limits(
        torque_max=run.summary["torque_peak"],
        power_max=run.summary["power_hub_peak"],
        omega_margin=MARGIN,
        t_deployed_max=t_deployed,
    )


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"limits": {"torque_max": 0.0}}, "limits.torque_max"),
        ({"limits": {"torque_max": 1.0, "torque_min": 2.0}}, "limits.torque_min"),
        ({"limits": {"torque_max": 1.0, "power_max": -1.0}}, "limits.power_max"),
        ({"limits": {"torque_max": 1.0, "omega_margin": math.nan}}, "limits.omega_margin"),
        ({"limits": {"torque_max": 1.0, "alpha_max": 0.1}}, "limits.settling_time"),
        (
            {"limits": {"torque_max": 1.0, "omega_final_min": 0.2, "omega_final_max": 0.1}},
            "limits.omega_final_max",
        ),
        ({"limits": {"torque_max": 1.0}}, "limits.t_deployed_max"),
        ({"objective": "comfort"}, "objective"),
        ({"knots": 1}, "knots"),
        ({"knots": 2.5}, "knots"),
        ({"omega_0": 0.0}, "omega_0"),
        ({"horizon": 0.5}, "horizon"),
        ({"t_end": 10.0}, "t_end"),
        ({"table_variable": "L"}, "table_variable"),
        ({"knot_spacing": "log"}, "knot_spacing"),
        ({"initial": [1.0, 2.0]}, "initial"),
        ({"variables": "droop"}, "droop"),
        (
            {
                "variables": "droop",
                "droop": Control("droop", torque_max=1.0, omega_max=0.3),
                "droop_parameters": ("gain",),
            },
            "droop_parameters",
        ),
        ({"objective": "time", "t_end": 50.0}, "t_end"),
        ({"objective": "time", "initial": [1.0] * 20}, "t_initial"),
    ],
)
def test_bad_problems_name_the_field(kwargs, field):
    args = {
        "system": paper_system(arm_model="lagrange"),
        "omega_0": PI_10,
        "limits": {"torque_max": 60.0, "t_deployed_max": 70.0},
    }
    args.update(kwargs)
    with pytest.raises(InvalidInput) as info:
        args["limits"] = Limits(**args["limits"])
        Problem(**args)
    assert info.value.field == field


@pytest.mark.slow
@pytest.mark.parametrize("arm_model", ["paper", "lagrange"])
def test_least_time_with_a_torque_bound_is_bang_bang(arm_model):
    """Least deployment time with only |M| <= 60 N m: the torque sits on +-60 N m except at
    the knots next to a switch (the first and last knots are left out: a torque at t = 0 or at
    T moves L(T) by nothing), it switches from +60 to -60 (spin the hub up, then brake it so the
    arms unwind faster), and it beats either bound held throughout."""
    system = paper_system(arm_model=arm_model)
    bound = 60.0
    problem = Problem(
        system=system,
        limits=Limits(torque_max=bound, hold_deployed=False),
        omega_0=PI_10,
        objective="time",
        knots=20,
        knot_spacing="uniform",
        horizon=1.0,
    )
    res = optimize(problem)
    assert res.success, res.message
    M = np.array(res.table["torque"])
    sign = np.sign(M)
    switches = [k for k in range(M.size - 1) if sign[k] != sign[k + 1]]
    off = [k for k in range(1, M.size - 1) if abs(abs(M[k]) - bound) > 0.01 * bound]
    assert switches and M[1] == pytest.approx(bound) and M[switches[0] + 1] < 0.0
    assert all(any(k in (s, s + 1) for s in switches) for k in off), (off, switches)
    assert len(off) <= 2 * len(switches)
    assert len(off) <= 4  # of 18 interior knots
    for held in (bound, -bound):
        law = Control("table", knots=[0.0, 1.0], knot_torques=[held, held])
        t_held = simulate(system, law, 200.0, PI_10, samples=201).summary["t_deployed"]
        assert res.fun < 0.95 * t_held


def test_beats_the_least_droop_law(least_droop):
    """The least droop law's deployment time, peak torque, peak power and the sizing's hub
    margin as the limits: the 20-knot optimum replayed meets all of them and uses less hub
    energy (at least a third less) over the same horizon [0, 2 t_1]."""
    system, cell, _law, run = least_droop
    t1 = cell.t_deployed
    res = optimize(Problem(system=system, limits=droop_limits(run, t1), omega_0=PI_10))
    assert res.success, res.message
    assert res.arm_model == system.arm_model
    rp = res.replay
    assert rp["t_end"] == pytest.approx(2.0 * t1)
    assert rp["energy_hub"] < (2.0 / 3.0) * run.summary["energy_hub"]
    assert rp["t_deployed"] <= t1 * (1.0 + TOL)
    assert rp["torque_peak"] <= run.summary["torque_peak"] * (1.0 + 1e-9)
    assert rp["power_hub_peak"] <= run.summary["power_hub_peak"] * (1.0 + TOL)
    assert rp["omega_hub_min"] >= MARGIN - TOL * PI_10
    assert not rp["hub_reversed"]
    L = res.analytical.series["arm_length"]
    after = res.analytical.series["t"] > rp["t_deployed"]
    assert L[after].min() >= 0.95 * system.H * (1.0 - TOL)
    assert res.model_runs < 1000  # (measured: 151 paper, 236 lagrange)


def test_droop_parameters_recover_the_sizing_search(least_droop):
    """Least hub energy over the droop law's M_max alone, with the sizing's hub margin and a
    loose deadline: the energy grows with M_max, so the optimum is the least M_max that keeps
    omega_h above the margin -- what the sizing search bisects for."""
    system, cell, _law, _run = least_droop
    problem = Problem(
        system=system,
        limits=Limits(
            torque_max=10.0 * cell.torque_max,
            omega_margin=MARGIN,
            t_deployed_max=1.2 * cell.t_deployed,
        ),
        omega_0=PI_10,
        variables="droop",
        droop=Control("droop", torque_max=2.0 * cell.torque_max, omega_max=PI_10),
    )
    res = optimize(problem)
    assert res.success, res.message
    assert res.control.law == "droop" and res.table is None
    # the sizing search stops at (hi - lo) <= 1e-3 hi with hi a success
    assert res.x[0] == pytest.approx(cell.torque_max, rel=2e-3)
    assert res.model_runs < 60


@pytest.mark.slow
def test_refining_the_table_changes_the_optimum_by_under_one_percent():
    """The lagrange least-droop problem with 40 and 80 knots: the objective changes by less
    than 1 % (measured 0.73 %; from 20 to 40 knots it is 3.8 %, see docs/optimal.md)."""
    system = paper_system(arm_model="lagrange")
    cell = search_cell(system, PI_10, Criteria(), PAPER_FLYWHEEL)
    run = simulate(
        system,
        Control("droop", torque_max=cell.torque_max, omega_max=PI_10),
        2.0 * cell.t_deployed,
        samples=4001,
    )
    lim = droop_limits(run, cell.t_deployed)
    f = []
    for knots in (40, 80):
        res = optimize(Problem(system=system, limits=lim, omega_0=PI_10, knots=knots, workers=2))
        assert res.success, res.message
        f.append(res.fun)
    assert abs(f[1] - f[0]) < 0.01 * f[0]
    assert f[1] <= f[0] * (1.0 + 1e-4)  # more knots can only do as well


def test_infeasible_deadline_names_the_binding_constraint():
    """Deployed by 15 s with |M| <= 60 N m while the hub keeps its margin: impossible (even the
    least time without the margin is 23 s); the result says so and names the deadline."""
    problem = Problem(
        system=paper_system(arm_model="paper"),
        limits=Limits(torque_max=60.0, omega_margin=MARGIN, t_deployed_max=15.0),
        omega_0=PI_10,
    )
    res = optimize(problem)
    assert res.status == 2 and not res.success
    assert res.binding_constraint == "deployment_time"
    assert "deployment_time" in res.message and res.violations
    assert res.constraint_violation == max(v["excess"] for v in res.violations) > TOL


def test_settling_and_final_rate_constraints_hold_on_the_replay():
    """The lagrange least-droop problem with, over the last quarter of the horizon,
    |alpha| <= 0.2 rad and |omega_h - omega_h(t_end)| <= 0.01 rad/s, and the final rate in
    [0.10, 0.12] rad/s: the replay meets them (without them |alpha| reaches 2 rad there)."""
    system = paper_system(arm_model="lagrange")
    cell = search_cell(system, PI_10, Criteria(), PAPER_FLYWHEEL)
    run = simulate(
        system,
        Control("droop", torque_max=cell.torque_max, omega_max=PI_10),
        2.0 * cell.t_deployed,
        samples=4001,
    )
    base = droop_limits(run, cell.t_deployed)
    window = 0.5 * cell.t_deployed
    lim = replace(
        base,
        settling_time=window,
        alpha_max=0.2,
        omega_deviation_max=0.01,
        omega_final_min=0.10,
        omega_final_max=0.12,
    )
    res = optimize(Problem(system=system, limits=lim, omega_0=PI_10))
    assert res.success, res.message
    S = res.analytical.series
    win = S["t"] >= S["t"][-1] - window
    assert np.abs(S["alpha"][win]).max() <= 0.2 * (1.0 + TOL)
    dev = np.abs(S["omega_hub"][win] - S["omega_hub"][-1]).max()
    assert dev <= 0.01 + TOL * PI_10
    assert 0.10 - TOL * PI_10 <= S["omega_hub"][-1] <= 0.12 + TOL * PI_10
    free = optimize(Problem(system=system, limits=base, omega_0=PI_10))
    assert free.replay["alpha_amplitude"] > 1.0  # the constraint is what settles it


def test_result_contract_progress_and_cancel():
    """The result carries scipy's fields and is JSON-ready; progress is reported after each
    iteration; a cancel raises InterruptedError."""
    system = paper_system(arm_model="lagrange")
    problem = Problem(
        system=system,
        limits=Limits(torque_max=4000.0, omega_margin=MARGIN, t_deployed_max=35.0),
        omega_0=PI_10,
        variables="droop",
        droop=Control("droop", torque_max=800.0, omega_max=PI_10),
    )
    seen = []
    res = optimize(problem, progress=lambda i, f: seen.append((i, f)))
    d = json.loads(json.dumps(res.as_dict()))
    for key in (
        "status", "message", "success", "method", "iterations", "model_runs", "fun", "x",
        "constraint_violation", "violations", "binding_constraint", "history", "replay",
        "control", "arm_model",
    ):  # fmt: skip
        assert key in d
    assert d["method"] == "SLSQP" and d["arm_model"] == "lagrange"
    assert d["replay"]["sizing_outcome"] in ("success", "hub_slow")
    assert len(res.history) == res.iterations + 1 and len(seen) == res.iterations
    assert res.history[-1] < res.history[0]
    assert res.model_runs > res.iterations
    with pytest.raises(InterruptedError):
        optimize(problem, cancel=lambda: True)
