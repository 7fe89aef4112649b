"""The numerical error on every FE result: the energy balance ``(K + U + D - E0 - W) / E_scale``
and the angular-momentum balance ``(L - L0 - int M dt) / L_scale`` (docs/fe.md, "Numerical
error"). The dissipation ``D`` the kernel books is checked against closed forms (captures;
friction and mass damping in their own test files), the balances against conservation, and
the warnings against a run that chatters."""

from __future__ import annotations

import numpy as np
import pytest
from fe_cases import DROOP, PI_10, UNDAMPED, paper_system, uncontrolled_arms

from spinweb.core.fe import FREE, SERIES_UNITS, TIED, Model, run
from spinweb.core.fe.solver import BALANCE_WARNING


def _thrown_node(v0, J=2.0, omega_0=1.0, t_end=1.0):
    """A free node of 1 kg at 1.05 m from the axis thrown at a hub of radius 1 m (inertia J,
    spinning at omega_0), its cable to a node tied at the axis slack: it flies straight, hits
    the hub and sticks (the sticking contact)."""
    model = Model(
        x=np.array([[0.0, 0.0, 0.0], [1.05, 0.0, 0.0]]),
        mass=np.array([1.0, 1.0]),
        flag=np.array([TIED, FREE], dtype=np.int8),
        elements=np.array([[0, 1]], dtype=np.int32),
        rest_length=np.array([10.0]),
        ea=np.array([1e4]),
        hub_inertia=J,
        hub_radius=1.0,
        corners=np.array([1]),
        chains=[np.arange(2)],
        chain_arm=np.array([0]),
        chain_root_angle=np.array([0.0]),
        arm_material=1.0,
        n_arms=1,
    )
    p = {
        "system": paper_system(hub_radius=1.0, web_side=4.0),
        "control": {"law": "none"},
        "simulation": {"t_end": t_end, "samples": 1001, "omega_0": omega_0},
        "deployment": "arms",
        "snapshots": 0,
        **UNDAMPED,
    }
    v = np.zeros((2, 3))
    v[1] = v0
    r = run(p, model=model, velocity=v)
    assert r.status == "succeeded", r.message
    return r


def test_capture_dissipates_the_closed_form():
    """A perfectly inelastic capture: the node's radial and axial velocity are lost, and its
    rate merges with the hub's. With L = J w0 + m (x x v)_z kept, the loss is
    m |v0|^2 / 2 + J w0^2 / 2 - L^2 / (2 (J + m r_h^2)), whatever the angles."""
    J, w0, r_h = 2.0, 1.0, 1.0
    for v0 in ((-0.5, 0.3, 0.2), (-2.0, 2.5, 0.0), (-0.3, -0.4, -0.1)):
        r = _thrown_node(v0, J=J, omega_0=w0)
        assert r.summary["captures"] == 1 and r.summary["releases"] == 0
        lz = 1.05 * v0[1]
        L = J * w0 + lz
        closed = 0.5 * float(np.dot(v0, v0)) + 0.5 * J * w0**2 - 0.5 * L**2 / (J + r_h**2)
        s = r.series
        assert r.summary["energy_dissipated_capture"] == pytest.approx(closed, rel=1e-6)
        assert s["energy_dissipated"][-1] == pytest.approx(closed, rel=1e-6)
        assert s["omega_hub"][-1] == pytest.approx(L / (J + r_h**2), rel=1e-6)
        assert r.summary["momentum_balance_max"] < 1e-12
        # the energy balance is 1e-7 before and after; the one sample taken right after the
        # capture step pairs the velocities across the jump (the scheme's energy is a product
        # of two half steps) and shows a transient of the capture's size
        eb = np.abs(s["energy_balance"])
        assert np.delete(eb, np.argmax(eb)).max() < 1e-6
        assert eb.max() < 1e-3


def test_balance_fields_units_and_scales():
    """The series and summary fields, their units, and the scales as documented:
    E_scale = initial energy + int |M w| dt, L_scale = |L0| + int |M| dt; with the droop
    torque on the arms, L changes by exactly int M dt."""
    p = {
        "system": paper_system(),
        "control": dict(DROOP),
        "simulation": {"t_end": 20.0, "samples": 201},
        "deployment": "arms",
        "arm_elements": 40,
        "snapshots": 0,
    }
    r = run(p)
    assert r.status == "succeeded", r.message
    s, sm = r.series, r.summary
    assert SERIES_UNITS["energy_balance"] == SERIES_UNITS["momentum_balance"] == "1"
    assert s["energy_balance"].shape == s["momentum_balance"].shape == s["t"].shape
    assert s["energy_balance"][0] == s["momentum_balance"][0] == 0.0
    E0 = s["kinetic_energy"][0] + s["strain_energy"][0]
    assert sm["energy_balance_scale"] == pytest.approx(E0 + sm["energy_hub"], rel=1e-12)
    L = s["angular_momentum"]
    assert sm["impulse_torque"] > 100.0  # [N m s] the torque is on
    assert sm["momentum_balance_scale"] > abs(L[0]) + sm["impulse_torque"] * (1 - 1e-12)
    assert L[-1] - L[0] == pytest.approx(sm["impulse_torque"], rel=1e-9)
    assert sm["momentum_balance_max"] < 1e-9  # rounding over 1e5 steps
    assert sm["energy_balance_max"] == pytest.approx(np.abs(s["energy_balance"]).max())
    assert sm["energy_balance_max"] < 1e-3
    assert not any("numerical error" in w for w in r.warnings)
    d = r.to_dict()
    assert d["units"]["energy_balance"] == "1" and len(d["momentum_balance"]) == 201
    assert "energy_balance [1]" in r.to_csv().splitlines()[0].split(",")


def test_undamped_arms_chatter_and_the_result_says_so():
    """Undamped, the arms' cables chatter between slack and taut and the scheme gains energy
    (docs/fe.md, "Chatter"): the result warns with the time, the cause and the remedy, long
    before the instability verdict. Damped as by default, the same run has no such warning."""
    p = uncontrolled_arms(simulation={"t_end": 20.0, "samples": 201, "omega_0": PI_10})
    bare = run({**p, **UNDAMPED})
    assert bare.status == "succeeded"  # not yet a blow-up ...
    assert bare.summary["energy_balance_max"] > BALANCE_WARNING  # ... but a numerical gain
    (w,) = [w for w in bare.warnings if w.startswith("numerical error: the energy balance")]
    assert "chatter" in w and "set damping" in w and "from t = " in w
    damped = run(p)
    assert damped.summary["energy_balance_max"] < BALANCE_WARNING
    assert not any(w.startswith("numerical error") for w in damped.warnings)
    for r in (bare, damped):
        assert r.summary["momentum_balance_max"] < 1e-9
