"""The tabulated control law (``law="table"``): torque piecewise-linear in t or in L.

Checked against its definition (interpolation, held ends, the packed layout), against the other
laws where they coincide (a constant table is the scheduled law; a time table through a droop
run's M(t), and an L table through its M(L), reproduce that run, with the error falling as the
square of the knot spacing), against exact balances (``h - h_0 = int M dt`` with the table's
integral in closed form), and in the FE model (the same torque at every step; the arms follow
the analytical model; an L table is fed the measured arm length at its own cadence).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from spinweb.core import fe
from spinweb.core.analytical import simulate
from spinweb.core.control import C_SIZE, C_TABLE, C_TORQUE_MAX, Control
from spinweb.core.control_kernels import table_torque_jit, torque_terms_jit
from spinweb.core.errors import InvalidInput
from spinweb.core.fe import kernels as FK
from spinweb.core.fe.fold import initial_velocity
from spinweb.core.sizing import judge_control, judge_run
from spinweb.core.system import System, paper_system

PI_10 = math.pi / 10.0
SMALL = {
    "hub_mass": 100.0,
    "hub_radius": 2.0,
    "web_side": 20.0,
    "web_mass": 0.5,
    "corner_mass": 0.2,
    "arms": 4,
}


def test_interpolates_and_holds_the_end_values():
    c = Control("table", knots=[2.0, 4.0, 8.0], knot_torques=[10.0, -2.0, 6.0])
    expected = {0.0: 10.0, 2.0: 10.0, 3.0: 4.0, 4.0: -2.0, 6.0: 2.0, 8.0: 6.0, 100.0: 6.0}
    for t, m in expected.items():
        assert c.torque_at(t, 0.3) == pytest.approx(m, abs=1e-12)
        assert c.torque_at(t, -5.0) == pytest.approx(m, abs=1e-12)  # no rate feedback
    assert c.breakpoints() == [2.0, 4.0, 8.0]  # the kinks: the integrator stops there
    g = Control("table", table_variable="arm_length", knots=[0.0, 10.0], knot_torques=[0.0, 5.0])
    assert g.torque_at(100.0, 0.3, arm_length=4.0) == pytest.approx(2.0)
    assert g.torque_at(0.0, 0.3, arm_length=40.0) == 5.0
    assert g.breakpoints() == []
    assert g.uses_arm_length and not c.uses_arm_length


def test_packed_table_follows_the_header():
    """The knots and torques follow the fixed header; the sizing kernels' write of
    ``C[C_TORQUE_MAX]`` (the droop's stall torque) leaves the table alone."""
    c = Control("table", knots=[0.0, 1.0, 3.0], knot_torques=[5.0, 1.0, 2.0])
    C = c.pack()
    assert C.shape == (C_SIZE + 6,) and C_TABLE == C_SIZE
    np.testing.assert_array_equal(C[C_TABLE:], [0.0, 1.0, 3.0, 5.0, 1.0, 2.0])
    C[C_TORQUE_MAX] = 1e9
    assert table_torque_jit(C, 2.0) == pytest.approx(1.5)
    assert torque_terms_jit(C, 2.0, 0.0, False) == (pytest.approx(1.5), 0.0)
    assert Control("droop", torque_max=1.0, omega_max=1.0).pack().shape == (C_SIZE,)
    d = c.as_dict()
    assert d["knots"] == [0.0, 1.0, 3.0] and d["knot_torques"] == [5.0, 1.0, 2.0]
    assert "knots" not in Control("none").as_dict()  # the other laws' dicts are unchanged


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"knot_torques": [1.0, 2.0]}, "knots"),
        ({"knots": [0.0, 1.0]}, "knot_torques"),
        ({"knots": [0.0], "knot_torques": [1.0]}, "knots"),
        ({"knots": [0.0, 1.0, 2.0], "knot_torques": [1.0, 2.0]}, "knot_torques"),
        ({"knots": [0.0, 2.0, 2.0], "knot_torques": [1.0, 2.0, 3.0]}, "knots[2]"),
        ({"knots": [0.0, 2.0, 1.0], "knot_torques": [1.0, 2.0, 3.0]}, "knots[2]"),
        ({"knots": [0.0, math.nan], "knot_torques": [1.0, 2.0]}, "knots[1]"),
        ({"knots": [-1.0, 1.0], "knot_torques": [1.0, 2.0]}, "knots[0]"),
        ({"knots": [0.0, 1.0], "knot_torques": [math.inf, 2.0]}, "knot_torques[0]"),
        ({"knots": [0.0, 1.0], "knot_torques": [1.0, "x"]}, "knot_torques[1]"),
        ({"knots": "0,1", "knot_torques": [1.0, 2.0]}, "knots"),
        (
            {"knots": [0.0, 1.0], "knot_torques": [1.0, 2.0], "table_variable": "L"},
            "table_variable",
        ),
        (
            {"knots": [0.0, 1.0], "knot_torques": [1.0, -3.0], "torque_max": 2.0},
            "knot_torques[1]",
        ),
        ({"knots": [0.0, 1.0], "knot_torques": [1.0, 1.0], "torque_max": -2.0}, "torque_max"),
    ],
)
def test_bad_tables_name_the_field(kwargs, field):
    with pytest.raises(InvalidInput) as info:
        Control("table", **kwargs)
    assert info.value.field == field


def test_constant_table_is_the_scheduled_law():
    """Until the scheduled law switches off (L = 0.8 H), a constant table is the same law."""
    system = paper_system(arm_model="paper")
    sched = simulate(
        system, Control("scheduled", torque=126.0, until_fraction=0.8), 60.0, PI_10, samples=601
    )
    table = simulate(
        system, Control("table", knots=[0.0, 100.0], knot_torques=[126.0, 126.0]), 60.0, PI_10,
        samples=601,
    )  # fmt: skip
    t_off = sched.summary["t_torque_off"]
    assert t_off is not None and 10.0 < t_off < 60.0
    before = sched.series["t"] < t_off
    for name in ("omega_hub", "arm_length", "alpha", "energy_hub"):
        np.testing.assert_allclose(
            table.series[name][before], sched.series[name][before], rtol=1e-10, atol=1e-12
        )
    assert np.all(table.series["torque"] == 126.0)


@pytest.mark.parametrize("arm_model", ["paper", "lagrange"])
def test_time_table_through_a_droop_run_reproduces_it(arm_model):
    """M(t) of the paper's 126 N m droop run as a time table: the run comes back, and the
    error falls as the square of the knot spacing (linear interpolation)."""
    system = paper_system(arm_model=arm_model)
    droop = simulate(
        system, Control("droop", torque_max=126.0, omega_max=PI_10), 100.0, samples=4001
    )
    t, M = droop.series["t"], droop.series["torque"]
    err = []
    for n in (201, 401):
        idx = np.linspace(0, t.size - 1, n).round().astype(int)
        law = Control("table", knots=list(t[idx]), knot_torques=list(M[idx]))
        run = simulate(system, law, 100.0, PI_10, samples=4001)
        err.append(np.abs(run.series["omega_hub"] - droop.series["omega_hub"]).max())
    assert err[1] < 5e-4 * PI_10  # 0.8e-4 (paper), 2.0e-4 (lagrange)
    assert 3.5 < err[0] / err[1] < 4.5  # second order: x4 for half the spacing (4.00, 4.01)


@pytest.mark.parametrize("arm_model", ["paper", "lagrange"])
def test_arm_length_table_through_a_droop_run_reproduces_it(arm_model):
    """While the arms unwind (L increases), a droop run's torque is a function of L: as an
    L table it gives the same run up to the deployment."""
    system = paper_system(arm_model=arm_model)
    droop = simulate(
        system, Control("droop", torque_max=126.0, omega_max=PI_10), 100.0, samples=8001
    )
    t_dep = droop.summary["t_deployed"]
    L = droop.series["arm_length"]
    M = droop.series["torque"]
    rising = droop.series["t"] <= t_dep
    assert np.all(np.diff(L[rising]) > 0.0)
    Lk = np.linspace(L[0], L[rising][-1], 400)
    law = Control(
        "table",
        table_variable="arm_length",
        knots=list(Lk),
        knot_torques=list(np.interp(Lk, L[rising], M[rising])),
    )
    run = simulate(system, law, 100.0, PI_10, samples=8001)
    assert run.summary["t_deployed"] == pytest.approx(t_dep, rel=1e-4)
    dw = np.abs(run.series["omega_hub"][rising] - droop.series["omega_hub"][rising]).max()
    assert dw < 5e-5 * PI_10  # 4e-6, 3e-6


def test_angular_momentum_gain_is_the_tables_integral():
    """Lagrange arms conserve angular momentum, so h(t) - h(0) is the table's integral,
    a sum of trapezoids: exact, through every kink (the knots are breakpoints)."""
    knots = [0.0, 3.0, 7.5, 12.0, 20.0]
    torques = [0.0, 80.0, 20.0, 60.0, 0.0]
    law = Control("table", knots=knots, knot_torques=torques)
    run = simulate(paper_system(arm_model="lagrange"), law, 30.0, PI_10, samples=301)
    h = run.series["angular_momentum"]
    impulse = float(np.trapezoid(torques, knots))  # 0 after the last knot
    assert h[-1] - h[0] == pytest.approx(impulse, rel=1e-7)
    i = int(np.searchsorted(run.series["t"], 7.5))
    partial = 0.5 * 3.0 * 80.0 + 0.5 * 4.5 * (80.0 + 20.0)
    assert h[i] - h[0] == pytest.approx(partial, rel=1e-7)


def test_fe_kernel_applies_the_time_table_at_every_step():
    """Step by step the FE hub gets the table's torque at the step's time (the same function
    as the analytical integrator: no rate term, so nothing implicit)."""
    law = {"law": "table", "knots": [0.0, 0.02, 0.05], "knot_torques": [5.0, 30.0, -10.0]}
    params = fe.FEParams.from_dict(
        {
            "system": SMALL,
            "control": law,
            "simulation": {"t_end": 1.0, "samples": 11, "omega_0": 0.4},
            "deployment": "arms",
            "arm_elements": 6,
            "snapshots": 0,
        }
    )
    pl = fe.plan(params)
    m = pl.model
    x = m.x.astype(float).copy()
    v = initial_velocity(m, params.omega_0)
    flag = m.flag.astype(np.int8).copy()
    live = ~m.internal
    elem = np.ascontiguousarray(m.elements[live], dtype=np.int32)
    l0 = np.ascontiguousarray(m.rest_length[live])
    kel = np.ascontiguousarray(m.stiffness()[live])
    hub = np.zeros(FK.H_SIZE)
    hub[FK.H_OMEGA] = hub[FK.H_OMEGA_PREV] = hub[FK.H_OMEGA0] = params.omega_0
    hub[FK.H_J] = m.hub_inertia
    force = np.zeros_like(x)
    ctrl = params.control.pack()
    mass = m.mass.astype(float)
    seen = set()
    for step in range(int(0.08 / pl.dt)):
        t = step * pl.dt
        FK.advance_jit(
            x, v, v.copy(), mass, 1.0 / mass, flag, elem, l0, kel, np.zeros(1), False,
            0.0, force, hub, ctrl, pl.dt, 1, m.hub_radius, 1.0, 0.0, math.inf, t,
            np.zeros(elem.shape[0]), np.zeros((x.shape[0], 2)),
        )  # fmt: skip
        expected = np.interp(t, law["knots"], law["knot_torques"])
        assert hub[FK.H_TORQUE] == pytest.approx(expected, rel=1e-12, abs=1e-12)
        seen.add(int(t > 0.02) + int(t > 0.05))
    assert seen == {0, 1, 2}


def _fe_arms(law: dict, samples: int):
    return fe.run(
        {
            "system": SMALL,
            "control": law,
            "simulation": {"t_end": 12.0, "samples": samples, "omega_0": 0.5},
            "deployment": "arms",
            "arm_elements": 20,
            "damping": 0.05,
            "snapshots": 0,
        }
    )


def _analytical(law: dict, L0: float, samples: int):
    system = System(**SMALL, arm_model="lagrange")
    return simulate(system, Control(**law), 12.0, 0.5, initial_length=L0, samples=samples)


def test_fe_arms_follow_the_analytical_model_on_a_time_table():
    """The same time table in both models: the same torque at every sample (one function),
    and the FE arms (20 elements each) follow the analytical "lagrange" arms."""
    law = {
        "law": "table",
        "knots": [0.0, 2.0, 5.0, 8.0, 12.0],
        "knot_torques": [0.0, 6.0, 2.0, 4.0, 0.0],
    }
    res = _fe_arms(law, 121)
    assert res.status == "succeeded", res.message
    ana = _analytical(law, res.summary["initial_free_length"], 121)
    np.testing.assert_array_equal(res.series["torque"], ana.series["torque"])
    assert np.abs(res.series["omega_hub"] - ana.series["omega_hub"]).max() < 0.01 * 0.5
    assert np.abs(res.series["arm_length"] - ana.series["arm_length"]).max() < 0.05 * 10.0


def test_fe_feeds_an_arm_length_table_the_measured_length():
    """An L table in the FE: the solver measures L at least every 0.05 s for it, so the run
    does not depend on the output cadence (with the length refreshed only at the samples, 7
    samples over 12 s gave 0.028 rad/s from the analytical run instead of 0.007) and it
    follows the analytical "lagrange" arms."""
    law = {
        "law": "table",
        "table_variable": "arm_length",
        "knots": [0.0, 3.0, 6.0, 9.0, 10.0],
        "knot_torques": [0.0, 8.0, 1.0, 5.0, 0.0],
    }
    sparse = _fe_arms(law, 7)
    dense = _fe_arms(law, 121)
    assert sparse.status == dense.status == "succeeded"
    np.testing.assert_allclose(
        sparse.series["omega_hub"], dense.series["omega_hub"][::20], rtol=0, atol=1e-3
    )
    ana = _analytical(law, sparse.summary["initial_free_length"], 7)
    assert np.abs(sparse.series["omega_hub"] - ana.series["omega_hub"]).max() < 0.012


def test_sizing_judges_any_law():
    """``judge_control`` is the sizing search's success test for any law: on a droop law it
    gives ``judge_run``'s verdict on both sides of the least M_max, and on a time table
    through the least droop run's M(t) the same deployment time."""
    system = paper_system(arm_model="paper")
    for M in (60.0, 61.0):
        droop = Control("droop", torque_max=M, omega_max=PI_10)
        assert judge_control(system, droop)[0] == judge_run(system, PI_10, M)
    ok, t1 = judge_control(system, Control("droop", torque_max=61.0, omega_max=PI_10))
    assert ok == "success"
    run = simulate(
        system, Control("droop", torque_max=61.0, omega_max=PI_10), 2.2 * t1, samples=4001
    )
    law = Control("table", knots=list(run.series["t"]), knot_torques=list(run.series["torque"]))
    outcome, t1_table = judge_control(system, law, PI_10)
    assert outcome == "success" and t1_table == pytest.approx(t1, rel=1e-5)
