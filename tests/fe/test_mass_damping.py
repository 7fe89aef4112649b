"""Mass damping relative to the rigid rotation (``mass_damping``): no torque about the axis,
and every mode of small out-of-plane motion decays at the exact rate ``c / 2``."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fe_cases import PI_10, paper_system, rejected_field, uncontrolled_arms

from spinweb.core.fe import FREE, FEParams, build_model, run
from spinweb.core.fe.fold import initial_velocity


def test_mass_damping_keeps_angular_momentum_with_contact_events():
    """M = 0: the arms coil off, the hub reverses, the arms wind back; the damping forces
    have no moment about the axis, so L is kept as exactly as without them, while energy is
    taken out."""
    p = uncontrolled_arms(mass_damping=0.2)
    r = run(p)
    L = r.series["angular_momentum"]
    assert r.summary["captures"] > 0 and r.summary["releases"] > 0
    assert np.abs(L - L[0]).max() <= 1e-9 * abs(L[0])
    undamped = run({**p, "mass_damping": 0.0})
    assert r.series["energy_dissipated"][-1] > undamped.series["energy_dissipated"][-1] + 1.0


def _tip_z(c: float) -> tuple[np.ndarray, np.ndarray]:
    """Deployed radial arms spinning at pi/10 with a small axial velocity on every free node;
    the z of the corner nodes over 60 s."""
    p = {
        "system": paper_system(web_mass=40.0),
        "control": {"law": "none"},
        "simulation": {"t_end": 60.0, "samples": 241, "omega_0": PI_10},
        "deployment": "arms",
        "initial_state": "deployed",
        "arm_elements": 20,
        "damping": 0.005,
        "snapshots": 241,
        "mass_damping": c,
    }
    fp = FEParams.from_dict(p)
    model = build_model(fp)
    v = initial_velocity(model, PI_10)
    free = model.flag == FREE
    s = np.linspace(0.0, 1.0, free.sum())
    v[free, 2] = 1e-3 * np.sin(0.5 * math.pi * s)  # [m/s], out of plane
    r = run(fp, model=model, velocity=v)
    assert r.status == "succeeded"
    z = r.snapshots.positions[:, model.corners, 2].astype(float)
    return r.snapshots.times, z


def test_mass_damping_decays_out_of_plane_modes_at_half_its_rate():
    """Mass-proportional damping is modal: each small out-of-plane mode, at any frequency
    w_i, decays as exp(-c t / 2) with its frequency shifted by only (c / 2 w_i)^2 / 2, so the
    damped motion is the undamped one times exp(-c t / 2)."""
    c = 0.02
    t, z0 = _tip_z(0.0)
    _, zc = _tip_z(c)
    amp = np.abs(z0).max()
    assert amp > 1e-3  # the perturbation moves the tips
    err = np.abs(zc - np.exp(-0.5 * c * t)[:, None] * z0).max()
    assert err <= 0.03 * amp, err / amp
    # and the decay is really there: at 60 s the motion is down to exp(-0.6) = 0.55
    late = t > 45.0
    ratio = np.abs(zc[late]).max() / np.abs(z0[late]).max()
    assert ratio == pytest.approx(math.exp(-0.5 * c * 52.5), rel=0.1)


@pytest.mark.parametrize("value", [-0.1, 11.0, float("nan"), "x"])
def test_mass_damping_is_validated(value):
    assert rejected_field("mass_damping", value) == "mass_damping"


def test_wound_back_counts_nodes_attached_after_deployment():
    from spinweb.core.fe.solver import _wound_back

    t = np.arange(6.0)
    deployed = np.array([False, False, True, True, True, True])
    attached = np.array([1677.0, 40.0, 25.0, 30.0, 123.0, 100.0])
    assert _wound_back(t, deployed, attached) == {"nodes_wound_back": 98, "t_nodes_wound_back": 4.0}
    assert _wound_back(t, deployed, np.full(6, 25.0))["nodes_wound_back"] == 0
    # the count is taken from the least value since deployment, not from the value then
    later = np.array([1677.0, 600.0, 580.0, 50.0, 350.0, 25.0])
    assert _wound_back(t, deployed, later) == {"nodes_wound_back": 300, "t_nodes_wound_back": 4.0}
    assert _wound_back(t, np.zeros(6, bool), attached)["t_nodes_wound_back"] is None
