"""Bad input to the core raises InvalidInput naming the field."""

from __future__ import annotations

import math

import pytest

from spinweb.core.analytical import MAX_SAMPLES, MAX_T_END, simulate
from spinweb.core.control import Control
from spinweb.core.errors import InvalidInput
from spinweb.core.system import System, paper_system

GOOD = {
    "hub_mass": 100.0,
    "hub_radius": 6.3,
    "web_side": 100.0,
    "web_mass": 122.0,
    "corner_mass": 1.0,
}


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("hub_mass", 0.0),
        ("hub_mass", -1.0),
        ("corner_mass", 0.0),
        ("web_mass", -1.0),
        ("web_side", 0.0),
        ("hub_radius", -6.3),
        ("hub_radius", 50.0),  # r_h >= H = S/2
        ("hub_mass", math.nan),
        ("web_mass", math.inf),
        ("hub_inertia", 0.0),
        ("arm_length", -1.0),
        ("arms", 1),
        ("arms", 2.5),
        ("arm_model", "euler"),
    ],
)
def test_system_rejects(field, value):
    with pytest.raises(InvalidInput) as info:
        System(**{**GOOD, field: value})
    assert info.value.field == field


def test_arm_length_vs_radius():
    with pytest.raises(InvalidInput) as info:
        System(**GOOD, arm_length=6.0)
    assert info.value.field == "arm_length"


def test_web_mass_zero_is_the_point_mass_limit():
    s = System(**{**GOOD, "web_mass": 0.0})
    assert s.a(10.0) == s.b(10.0) == s.c(10.0) == 1.0


def test_derived_quantities():
    s = paper_system()
    assert s.H == 50.0
    assert s.J_h == pytest.approx(0.5 * 100 * 6.3**2)
    L = 20.0
    assert s.a(L) == pytest.approx(1 + 122 * L**2 / (4 * 50**2))  # Eq. 22
    assert s.b(L) == pytest.approx(1 + 122 * L**2 / (3 * 4 * 50**2))  # Eq. 23


@pytest.mark.parametrize(
    ("law", "kwargs", "field"),
    [
        ("magic", {}, "law"),
        ("droop", {"omega_max": 0.3}, "torque_max"),
        ("droop", {"torque_max": 1.0}, "omega_max"),
        ("droop", {"torque_max": 1.0, "omega_max": 0.0}, "omega_max"),
        ("droop", {"torque_max": -1.0, "omega_max": 0.3}, "torque_max"),
        ("spin_up", {"omega_max": 0.3}, "ramp_time"),
        ("spin_up", {"omega_max": 0.3, "ramp_time": 0.0}, "ramp_time"),
        ("scheduled", {"torque": 200.0}, "until_fraction"),
        ("scheduled", {"torque": 200.0, "until_fraction": 1.5}, "until_fraction"),
        ("scheduled", {"torque": math.nan, "until_fraction": 0.4}, "torque"),
    ],
)
def test_control_rejects(law, kwargs, field):
    with pytest.raises(InvalidInput) as info:
        Control(law, **kwargs)
    assert info.value.field == field


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"t_end": 0.0}, "simulation.t_end"),
        ({"t_end": -1.0}, "simulation.t_end"),
        ({"t_end": 2 * MAX_T_END}, "simulation.t_end"),
        ({"t_end": math.inf}, "simulation.t_end"),
        ({"samples": 0}, "simulation.samples"),
        ({"samples": 10**9}, "simulation.samples"),
        ({"samples": MAX_SAMPLES + 1}, "simulation.samples"),
        ({"omega_0": None}, "simulation.omega_0"),
        ({"omega_0": -0.1}, "simulation.omega_0"),
        ({"omega_0": math.nan}, "simulation.omega_0"),
        ({"initial_length": 60.0}, "simulation.initial_length"),
        ({"rtol": 1.0}, "simulation.rtol"),
    ],
)
def test_simulate_rejects(kwargs, field):
    args = {"t_end": 10.0, "omega_0": 0.3, **kwargs}
    with pytest.raises(InvalidInput) as info:
        simulate(paper_system(), Control("none"), **args)
    assert info.value.field == field


def test_omega_0_defaults():
    droop = simulate(paper_system(), Control("droop", torque_max=1.0, omega_max=0.2), t_end=1.0)
    assert droop.series["omega_hub"][0] == 0.2
    spin = simulate(paper_system(), Control("spin_up", omega_max=0.2, ramp_time=5.0), t_end=1.0)
    assert spin.series["omega_hub"][0] == 0.0


def test_result_serialises():
    res = simulate(paper_system(), Control("none"), t_end=5.0, omega_0=0.3, samples=11)
    d = res.to_dict()
    assert len(d["t"]) == 11 and d["status"] == "succeeded" and d["success"]
    # the Coriolis ratio is undefined where dL/dt = 0 and comes out as None, not NaN
    assert d["coriolis_ratio"][0] is None
    csv = res.to_csv().splitlines()
    assert csv[0].startswith("t [s],arm_length [m],alpha [rad],omega_hub [rad/s]")
    assert len(csv) == 12


def test_rates_beyond_the_limit_name_their_field():
    from spinweb.core.analytical import MAX_RATE

    fast = Control("droop", torque_max=1.0, omega_max=2 * MAX_RATE)
    with pytest.raises(InvalidInput) as info:
        simulate(paper_system(), fast, t_end=1.0)  # omega_0 would default to omega_max
    assert info.value.field == "control.omega_max"
    with pytest.raises(InvalidInput) as info:
        simulate(paper_system(), Control("none"), t_end=1.0, omega_0=2 * MAX_RATE)
    assert info.value.field == "simulation.omega_0"
