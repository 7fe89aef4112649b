"""Angular momentum and energy of both arm models."""

from __future__ import annotations

import math

import numpy as np
import pytest

from spinweb.core.analytical import simulate
from spinweb.core.control import Control
from spinweb.core.system import paper_system

W0 = math.pi / 10.0


def rel_drift(a):
    return float(np.max(np.abs(a - a[0])) / abs(a[0]))


def coil_off_window(res):
    t_off = res.summary["t_coil_off"]
    assert t_off is not None, "the arms never coil off"
    return res.series["t"] <= t_off


@pytest.mark.parametrize("arm_model", ["paper", "lagrange"])
def test_point_mass_limit_conserves(arm_model):
    system = paper_system(web_mass=0.0, arm_model=arm_model)
    res = simulate(system, Control("none"), t_end=60.0, omega_0=W0, samples=3001)
    s = res.series
    assert rel_drift(s["angular_momentum"]) < 1e-7
    assert rel_drift(s["kinetic_energy"]) < 1e-7
    assert res.summary["t_coil_off"] is not None  # the window includes the free phase


@pytest.mark.parametrize("arm_model", ["paper", "lagrange"])
def test_angular_momentum_rate_equals_torque(arm_model):
    """d(h)/dt = M: h(t) - h(0) equals the integral of M, which the model carries."""
    system = paper_system(web_mass=0.0, arm_model=arm_model)
    ctl = Control("droop", torque_max=126.0, omega_max=W0)
    res = simulate(system, ctl, t_end=200.0, samples=2001, flywheel_inertia=6.26)
    s = res.series
    h = s["angular_momentum"]
    # omega_f = omega_f0 - int(M dt)/J_f, so int(M dt) = J_f (omega_f0 - omega_f)
    int_M = 6.26 * (s["omega_flywheel"][0] - s["omega_flywheel"])
    assert np.max(np.abs(h - h[0] - int_M)) / np.max(np.abs(h)) < 1e-7
    # hub + web + flywheel is constant; Eq. 3 pre-spins the flywheel against J_s0 omega_0,
    # which leaves only the stowed arms' own n I_2(L_0) omega_0 uncancelled
    total = h + 6.26 * s["omega_flywheel"]
    assert np.ptp(total) / np.max(np.abs(h)) < 1e-7
    I2_0 = system.c(system.H * 0.01) * (system.H * 0.01) ** 2
    assert total[0] == pytest.approx(system.arms * I2_0 * W0, rel=1e-9)


def test_lagrange_conserves_with_web_mass():
    system = paper_system(arm_model="lagrange")
    res = simulate(system, Control("none"), t_end=40.0, omega_0=W0, samples=4001)
    m = coil_off_window(res)
    s = res.series
    assert rel_drift(s["angular_momentum"][m]) < 1e-7
    assert rel_drift(s["kinetic_energy"][m]) < 1e-7
    # beyond coil-off, free phase and wrap-back included
    assert rel_drift(s["angular_momentum"]) < 1e-7
    assert rel_drift(s["kinetic_energy"]) < 1e-7


def test_lagrange_energy_balance_with_torque():
    """Kinetic energy gained = work of the torque, int M omega dt (no dissipation)."""
    system = paper_system(arm_model="lagrange")
    ctl = Control("scheduled", torque=50.0, until_fraction=0.4)
    res = simulate(system, ctl, t_end=24.0, omega_0=W0, samples=2401)
    s = res.series
    # the model integrates E = int |M omega| dt; with M omega >= 0 that is the work done
    assert np.min(s["torque"] * s["omega_hub"]) >= 0.0
    K = s["kinetic_energy"]
    assert res.summary["t_torque_off"] is not None
    assert np.max(np.abs(K - K[0] - s["energy_hub"])) / K[0] < 1e-7
    off = s["t"] > res.summary["t_torque_off"] + 0.02
    assert np.ptp(K[off]) / K[0] < 1e-7  # no torque: energy constant


def test_paper_model_loses_angular_momentum_documented():
    """The paper's Eqs. 21/28 with web mass do not conserve h; the loss is measured here.

    docs/analytical.md quotes this figure; if it changes the doc must change too.
    """
    system = paper_system(arm_model="paper")
    res = simulate(system, Control("none"), t_end=30.0, omega_0=W0, samples=3001)
    h = res.series["angular_momentum"]
    loss = 1.0 - h[-1] / h[0]
    assert 0.9 < loss < 1.1  # it loses about all of it within 30 s (docs/design.md §2)
    # with the coiled mass counted on the hub the loss is still large
    res2 = simulate(
        paper_system(arm_model="paper", coiled_mass_on_hub=True),
        Control("none"),
        t_end=30.0,
        omega_0=W0,
        samples=3001,
    )
    h2 = res2.series["angular_momentum"]
    assert abs(1.0 - h2[-1] / h2[0]) > 0.1


def test_models_agree_in_point_mass_limit():
    runs = {}
    for model in ("paper", "lagrange"):
        runs[model] = simulate(
            paper_system(web_mass=0.0, arm_model=model),
            Control("droop", torque_max=126.0, omega_max=W0),
            t_end=300.0,
            samples=601,
        ).series
    for key in ("omega_hub", "arm_length", "alpha", "tension", "torque"):
        a, b = runs["paper"][key], runs["lagrange"][key]
        scale = max(np.max(np.abs(a)), 1e-12)
        assert np.max(np.abs(a - b)) / scale < 1e-7, key


def test_models_differ_with_web_mass():
    """The two arm models are different physics once the arms carry web mass."""
    out = {}
    for model in ("paper", "lagrange"):
        out[model] = simulate(
            paper_system(arm_model=model), Control("none"), t_end=30.0, omega_0=W0, samples=301
        ).series["omega_hub"]
    assert np.max(np.abs(out["paper"] - out["lagrange"])) > 0.05
