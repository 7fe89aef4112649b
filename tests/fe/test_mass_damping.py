"""Mass damping relative to the rigid rotation (``mass_damping``): no torque about the axis,
and every mode of small out-of-plane motion decays at the exact rate ``c / 2``."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fe_cases import PI_10, UNDAMPED, paper_system, rejected_field, uncontrolled_arms

from spinweb.core.fe import FREE, FEParams, build_model, run
from spinweb.core.fe.fold import initial_velocity


def test_mass_damping_keeps_angular_momentum_with_contact_events():
    """M = 0: the arms coil off, the hub reverses, the arms wind back; the damping forces
    have no moment about the axis, so L is kept as exactly as without them, while energy is
    taken out."""
    p = uncontrolled_arms(**{**UNDAMPED, "mass_damping": 0.2})
    r = run(p)
    L = r.series["angular_momentum"]
    assert r.summary["captures"] > 0 and r.summary["releases"] > 0
    assert np.abs(L - L[0]).max() <= 1e-9 * abs(L[0])
    assert r.summary["momentum_balance_max"] <= 1e-9
    assert r.summary["energy_dissipated_mass_damping"] > 1.0
    undamped = run({**p, "mass_damping": 0.0})
    assert undamped.summary["energy_dissipated_mass_damping"] == 0.0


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


def _coasting_node(c: float, v0: tuple[float, float, float], t_end: float = 20.0):
    """One free node of 1 kg at 3 m from the axis, its cable to a node tied at the axis slack
    (longer than the distance), on a hub of 1 m radius at rest: no cable force, no contact,
    no torque. The mass damping acts on its velocity relative to its own rotation."""
    from spinweb.core.fe import TIED, Model

    model = Model(
        x=np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0]]),
        mass=np.array([1.0, 1.0]),
        flag=np.array([TIED, FREE], dtype=np.int8),
        elements=np.array([[0, 1]], dtype=np.int32),
        rest_length=np.array([100.0]),
        ea=np.array([1e4]),
        hub_inertia=10.0,
        hub_radius=1.0,
        corners=np.array([1]),
        chains=[np.arange(2)],
        chain_arm=np.array([0]),
        chain_root_angle=np.array([0.0]),
        arm_material=3.0,
        n_arms=1,
    )
    p = {
        "system": paper_system(hub_radius=1.0, web_side=8.0),
        "control": {"law": "none"},
        "simulation": {"t_end": t_end, "samples": 2001, "omega_0": 0.0},  # dt = t_end / 2000
        "deployment": "arms",
        "snapshots": 0,
        **UNDAMPED,
        "mass_damping": c,
    }
    v = np.zeros((2, 3))
    v[1] = v0
    r = run(p, model=model, velocity=v)
    assert r.status == "succeeded", r.message
    return r


def test_mass_damping_dissipation_is_the_closed_form():
    """A node drifting along the axis at v0: the mass damping slows it as exp(-c t) and
    dissipates m v0^2 (1 - exp(-2 c t)) / 2; the tracked dissipation is that up to the scheme's
    first step (its energy at t = 0 pairs no earlier damping force: an offset of
    c dt m v0^2 / 2, 1e-3 of the total here), and the energy balance is rounding (the booking
    pairs the damping force as the scheme's energy does)."""
    c, v0 = 0.1, 0.5
    r = _coasting_node(c, (0.0, 0.0, v0))
    s = r.series
    closed = 0.5 * v0**2 * (1.0 - np.exp(-2.0 * c * s["t"]))
    offset = 0.5 * c * r.summary["time_step"] * v0**2
    assert np.abs(s["energy_dissipated"] - closed).max() <= 1.1 * offset
    assert r.summary["energy_dissipated_mass_damping"] == pytest.approx(closed[-1], rel=2e-3)
    assert r.summary["energy_balance_max"] < 1e-9
    # a node coasting round the axis is not damped: the damping is relative to its own
    # rotation (Omega = L / I of the free nodes); only its radial drift is
    spin = _coasting_node(c, (0.0, 0.6, 0.0), t_end=0.2)
    assert spin.summary["energy_dissipated_final"] < 1e-3 * 0.5 * 0.6**2
    assert spin.summary["energy_balance_max"] < 1e-9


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
