"""One torque law for every solver (``spinweb.core.control_kernels``).

The analytical integrator, the sizing search (through it), the FE kernel and
``Control.torque_at`` take the hub torque and the prescribed spin-up rate from the same compiled
functions. These tests check the law itself against Eq. 7 and the other laws' definitions,
and that both models apply it: the same ``spin_up`` ramp from a nonzero omega_0, and the droop
torque the FE kernel actually puts on the hub, step by step.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from spinweb.core import fe
from spinweb.core.analytical import simulate
from spinweb.core.control import Control
from spinweb.core.control_kernels import prescribed_rate_jit, torque_jit, torque_terms_jit
from spinweb.core.fe import kernels as FK
from spinweb.core.fe.fold import initial_velocity
from spinweb.core.system import System

PI_10 = math.pi / 10.0

SMALL = {
    "hub_mass": 100.0,
    "hub_radius": 2.0,
    "web_side": 20.0,
    "web_mass": 0.5,
    "corner_mass": 0.2,
    "arms": 4,
}


def test_droop_is_eq7_and_off_after_off_time() -> None:
    c = Control("droop", torque_max=126.0, omega_max=PI_10, off_time=50.0)
    C = c.pack()
    for w in (-0.2, 0.0, 0.1, PI_10, 0.5):
        assert torque_jit(C, 10.0, w, 3.0, False) == pytest.approx(126.0 * (1.0 - w / PI_10))
        assert c.torque_at(10.0, w) == pytest.approx(126.0 * (1.0 - w / PI_10))
    assert torque_terms_jit(C, 50.0, 3.0, False) == (0.0, 0.0)
    assert c.torque_at(60.0, 0.1) == 0.0


def test_scheduled_and_none() -> None:
    c = Control("scheduled", torque=40.0, until_fraction=0.5)
    assert c.torque_at(1.0, 0.3) == 40.0
    assert c.torque_at(1.0, 0.3, switched_off=True) == 0.0
    assert Control("none").torque_at(1.0, 0.3) == 0.0
    with pytest.raises(ValueError):
        Control("spin_up", omega_max=1.0, ramp_time=2.0).torque_at(0.0, 0.0)


def test_spin_up_ramp_from_omega_0() -> None:
    C = Control("spin_up", omega_max=0.5, ramp_time=10.0).pack()
    assert prescribed_rate_jit(C, 0.0, 0.1) == (pytest.approx(0.1), pytest.approx(0.04))
    assert prescribed_rate_jit(C, 5.0, 0.1)[0] == pytest.approx(0.3)
    assert prescribed_rate_jit(C, 12.0, 0.1) == (0.5, 0.0)


def test_spin_up_ramp_is_the_same_in_both_models() -> None:
    """A spin-up from 0.1 rad/s: the analytical and the FE hub rate follow the same ramp (the
    FE's spin_up used to ramp from 0 whatever omega_0 was)."""
    ctl = {"law": "spin_up", "omega_max": 0.6, "ramp_time": 4.0}
    t_end, n = 6.0, 61
    ana = simulate(System(**SMALL), Control(**ctl), t_end=t_end, omega_0=0.1, samples=n)
    res = fe.run(
        {
            "system": SMALL,
            "control": ctl,
            "simulation": {"t_end": t_end, "samples": n, "omega_0": 0.1},
            "deployment": "arms",
            "arm_elements": 8,
            "snapshots": 0,
        }
    )
    assert res.status == "succeeded", res.message
    t = np.asarray(ana.series["t"])
    ramp = np.where(t < 4.0, 0.1 + 0.125 * t, 0.6)
    np.testing.assert_allclose(ana.series["omega_hub"], ramp, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.series["omega_hub"], ramp, rtol=0, atol=1e-9)


def test_fe_kernel_applies_the_droop_law_at_the_mid_step_rate() -> None:
    """Step by step, the torque the FE kernel applies is Eq. 7 at the mid-step rate, and 0
    after ``off_time`` (the same terms as the analytical integrator)."""
    params = fe.FEParams.from_dict(
        {
            "system": SMALL,
            "control": {"law": "droop", "torque_max": 30.0, "omega_max": 1.0, "off_time": 0.05},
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
    checked_on = checked_off = 0
    for step in range(int(0.1 / pl.dt)):
        t = step * pl.dt
        om = hub[FK.H_OMEGA]
        FK.advance_jit(
            x, v, v.copy(), mass, 1.0 / mass, flag, elem, l0, kel, np.zeros(1), False,
            0.0, force, hub, ctrl, pl.dt, 1, m.hub_radius, 1.0, 0.0, math.inf, t,
            np.zeros(len(l0)), np.zeros((len(x), 2)),
        )  # fmt: skip
        w = hub[FK.H_OMEGA]
        expected = 30.0 * (1.0 - 0.5 * (om + w)) if t < 0.05 else 0.0
        assert hub[FK.H_TORQUE] == pytest.approx(expected, rel=1e-12, abs=1e-12)
        checked_on += t < 0.05
        checked_off += t >= 0.05
    assert checked_on > 10 and checked_off > 10
