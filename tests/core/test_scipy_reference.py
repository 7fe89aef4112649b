"""A second, independent integration: tests/reference (sympy-derived equations, scipy
``solve_ivp`` DOP853 at rtol 1e-12 with its own event handling) against the compiled model."""

from __future__ import annotations

import math

import numpy as np
import pytest

from reference.scipy_model import simulate_reference, yoyo_closed_form
from spinweb.core.analytical import simulate
from spinweb.core.control import Control
from spinweb.core.system import paper_system

W0 = math.pi / 10.0
AGREE = 1e-6  # the issue's bound, relative to each series' largest magnitude
KEYS = ("omega_hub", "arm_length", "alpha", "tension", "torque", "omega_corner", "angular_momentum")

CASES = {
    "droop": (Control("droop", torque_max=126.0, omega_max=W0), W0, 300.0),
    "droop_off": (Control("droop", torque_max=126.0, omega_max=W0, off_time=120.0), W0, 300.0),
    "spin_up": (Control("spin_up", omega_max=W0, ramp_time=75.0), 0.0, 150.0),
    "uncontrolled": (Control("none"), W0, 45.0),
    "scheduled": (Control("scheduled", torque=200.0, until_fraction=0.4), W0, 200.0),
    # the torque stops at L = H, the coil-off: the law must switch off there too
    "scheduled_to_coil_off": (Control("scheduled", torque=200.0, until_fraction=1.0), W0, 200.0),
}


@pytest.mark.parametrize("arm_model", ["paper", "lagrange"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_agrees_with_independent_integration(case, arm_model):
    ctl, w0, t_end = CASES[case]
    system = paper_system(arm_model=arm_model)
    ours = simulate(system, ctl, t_end=t_end, omega_0=w0, samples=601, rtol=1e-12)
    assert ours.success, ours.message
    ref = simulate_reference(
        system, ctl, t_end=t_end, omega_0=w0, t_eval=ours.series["t"], rtol=1e-12, atol=1e-14
    )
    # a sample exactly at a control breakpoint: the compiled model reports the value after the
    # switch, the reference the one before; both are right, so those samples are left out
    keep = ~np.isin(ours.series["t"], ctl.breakpoints())
    for key in KEYS:
        a, b = ours.series[key][keep], ref[key][keep]
        scale = max(np.max(np.abs(b)), 1e-12)
        err = np.max(np.abs(a - b)) / scale
        assert err < AGREE, f"{case}/{arm_model}/{key}: {err:.2e}"
    np.testing.assert_array_equal(ours.series["phase"], ref["phase"])


@pytest.mark.parametrize("arm_model", ["paper", "lagrange"])
def test_scheduled_law_until_full_length_stops_at_coil_off(arm_model):
    """``until_fraction = 1``: L reaches H exactly at the coil-off, where the free phase
    starts with L = H; the law switches off there (its switching function is already 0 when
    the free phase starts, so it cannot fall to 0 later)."""
    ctl, w0, t_end = CASES["scheduled_to_coil_off"]
    res = simulate(paper_system(arm_model=arm_model), ctl, t_end=t_end, omega_0=w0, samples=201)
    s = res.summary
    assert s["t_coil_off"] is not None and s["t_coil_off"] < t_end
    assert s["t_torque_off"] == pytest.approx(s["t_coil_off"], rel=1e-9)
    t, torque = res.series["t"], res.series["torque"]
    assert np.all(torque[t > s["t_coil_off"]] == 0.0)
    assert np.all(torque[t < s["t_coil_off"]] == 200.0)


def test_default_rtol_agrees_too():
    """At the default rtol 1e-9 the compiled model still agrees to 1e-6."""
    ctl, w0, t_end = CASES["droop"]
    system = paper_system()
    ours = simulate(system, ctl, t_end=t_end, samples=601)
    ref = simulate_reference(system, ctl, t_end=t_end, omega_0=w0, t_eval=ours.series["t"])
    for key in KEYS:
        scale = np.max(np.abs(ref[key]))
        assert np.max(np.abs(ours.series[key] - ref[key])) / scale < AGREE, key


def test_yoyo_with_finite_stowed_length():
    """The exact yo-yo solution for a finite L_0 started at rest relative to the hub."""
    system = paper_system(web_mass=0.0)
    L0 = 0.01 * system.H
    t = np.linspace(0.0, 24.0, 241)
    ours = simulate(system, Control("none"), t_end=24.0, omega_0=W0, samples=241)
    exact = yoyo_closed_form(system, W0, t, initial_length=L0)
    for key in ("omega_hub", "arm_length", "tension"):
        scale = np.max(np.abs(exact[key]))
        assert np.max(np.abs(ours.series[key] - exact[key])) / scale < 1e-6, key
