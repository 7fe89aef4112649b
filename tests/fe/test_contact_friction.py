"""Coulomb friction between the hub and re-captured nodes (``contact_friction``): the block
on a spinning drum in closed form, first order in the time step, angular momentum kept
through slip and stick, the sticking contact as its limit, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fe_cases import PI_10, UNDAMPED, paper_system, rejected_field, uncontrolled_arms

from spinweb.core.fe import TIED, FEParams, Model, reference, run
from spinweb.core.fe.mesh import CONTACT, GRIP, SLIP

R_H = 1.0  # [m]
MASS = 1.0  # [kg] the sliding node
EA = 1e4  # [N]
STRAIN = 1e-3  # of the radial cable that presses the node on the hub
OMEGA_HUB = 2.0  # [rad/s], held by a huge J_h
MU = 0.2


def _drum(
    mu: float | None,
    cfl: float = 0.8,
    hub_inertia: float = 1e15,
    flag: int = SLIP,
    control: dict | None = None,
    omega_0: float = OMEGA_HUB,
    velocity: np.ndarray | None = None,
    strain: float = STRAIN,
    t_end: float = 3.0,
):
    """A node of 1 kg at rest on the surface of a hub spinning at 2 rad/s, pulled onto it by
    a radial cable from a node tied at the axis (tension T = EA strain). The normal force is
    ``T - m w_n^2 r_h``, so ``m r_h dw_n/dt = mu (T - m w_n^2 r_h)``:
    ``w_n = a tanh(mu a t)`` with ``a = sqrt(T / (m r_h))``, until ``w_n`` reaches the
    hub's rate and the node sticks."""
    l0 = R_H * (1.0 - strain)
    model = Model(
        x=np.array([[0.0, 0.0, 0.0], [R_H, 0.0, 0.0]]),
        mass=np.array([1.0, MASS]),
        flag=np.array([TIED, flag], dtype=np.int8),
        elements=np.array([[0, 1]], dtype=np.int32),
        rest_length=np.array([l0]),
        ea=np.array([EA]),
        hub_inertia=hub_inertia,
        hub_radius=R_H,
        corners=np.array([1]),
        chains=[np.arange(2)],
        chain_arm=np.array([0]),
        chain_root_angle=np.array([0.0]),
        arm_material=R_H,
        n_arms=1,
    )
    p = {
        "system": paper_system(hub_radius=R_H, web_side=4.0),
        "control": control or {"law": "none"},
        "simulation": {"t_end": t_end, "samples": 301, "omega_0": omega_0},
        "deployment": "arms",
        "snapshots": 0,
        "cfl": cfl,
        **UNDAMPED,  # the closed forms have no damping
        "contact_friction": mu,
    }
    r = run(p, model=model, velocity=np.zeros((2, 3)) if velocity is None else velocity)
    assert r.status == "succeeded", r.message
    tension = max(EA * (R_H - l0) / l0, 0.0)  # slack for a negative strain
    a = math.sqrt(tension / (MASS * R_H))
    return r, a


def test_block_on_a_spinning_drum_closed_form():
    r, a = _drum(MU)
    t = r.series["t"]
    w = r.series["omega_corner"]
    assert OMEGA_HUB < a  # the friction can bring it up to the hub's rate
    exact = np.minimum(a * np.tanh(MU * a * t), OMEGA_HUB)
    assert np.abs(w - exact).max() <= 0.01 * OMEGA_HUB
    # it sticks once it has caught up, at the closed-form time, and stays on the surface
    t_stick = math.atanh(OMEGA_HUB / a) / (MU * a)
    late = t > t_stick + 0.05
    assert np.abs(w[late] - OMEGA_HUB).max() <= 1e-3 * OMEGA_HUB
    early = t < t_stick - 0.05
    assert w[early].max() < OMEGA_HUB * 0.99
    assert np.abs(r.series["corner_radius"] - R_H).max() < 1e-12


@pytest.mark.parametrize("J", [2.0, 0.5, 0.05])
def test_friction_clutch_keeps_momentum_and_takes_the_closed_form_energy(J):
    """A light hub brings the node up to a common rate by friction alone: with L conserved,
    w_f = J w_0 / (J + m r_h^2), and the heat is the kinetic energy lost,
    J w_0^2 / 2 - (J + m r_h^2) w_f^2 / 2. With J below m r_h^2 the hub's recoil is larger
    than the node's own change: the stick test must count it, or the pair never locks."""
    r, _ = _drum(MU, hub_inertia=J)
    s = r.series
    w_f = J * OMEGA_HUB / (J + MASS * R_H**2)
    assert s["omega_hub"][-1] == pytest.approx(w_f, rel=1e-3)
    assert s["omega_corner"][-1] == pytest.approx(w_f, rel=1e-3)
    L = s["angular_momentum"]
    assert np.abs(L - L[0]).max() <= 1e-12 * abs(L[0])
    heat = 0.5 * J * OMEGA_HUB**2 - 0.5 * (J + MASS * R_H**2) * w_f**2
    # the dissipation the kernel tracks (friction heat while sliding, the merge when it
    # sticks) is the closed form, and balances the scheme's energy throughout the slide
    assert s["energy_dissipated"][-1] == pytest.approx(heat, rel=1e-5)
    assert r.summary["energy_dissipated_friction"] > 0.8 * heat
    assert r.summary["energy_balance_max"] < 1e-4
    assert r.summary["momentum_balance_max"] < 1e-12


def test_many_sliding_nodes_lock_onto_a_very_light_hub():
    """Eight nodes pressed by different tensions slide on a hub of J = 0.05 kg m^2 (1/160 of
    their m r_h^2): together their friction recoil overshoots what each node's own stick test
    sees, so only the check for a slip that reversed within the step locks them, at the
    common rate J w_0 / (J + sum m r_h^2)."""
    k, J = 8, 0.05
    ang = 2.0 * np.pi * np.arange(k) / k
    x = np.zeros((k + 1, 3))
    x[1:, 0] = R_H * np.cos(ang)
    x[1:, 1] = R_H * np.sin(ang)
    model = Model(
        x=x,
        mass=np.full(k + 1, MASS),
        flag=np.array([TIED] + [SLIP] * k, dtype=np.int8),
        elements=np.array([[0, i] for i in range(1, k + 1)], dtype=np.int32),
        rest_length=R_H * (1.0 - STRAIN * np.linspace(0.5, 3.0, k)),
        ea=np.full(k, EA),
        hub_inertia=J,
        hub_radius=R_H,
        corners=np.arange(1, k + 1),
        chains=[np.array([0, i]) for i in range(1, k + 1)],
        chain_arm=np.arange(k),
        chain_root_angle=ang,
        arm_material=R_H,
        n_arms=k,
    )
    p = {
        "system": paper_system(hub_radius=R_H, web_side=4.0, arms=k),
        "control": {"law": "none"},
        "simulation": {"t_end": 3.0, "samples": 301, "omega_0": OMEGA_HUB},
        "deployment": "arms",
        "snapshots": 0,
        **UNDAMPED,
        "contact_friction": MU,
    }
    r = run(p, model=model, velocity=np.zeros((k + 1, 3)))
    assert r.status == "succeeded", r.message
    w_f = J * OMEGA_HUB / (J + k * MASS * R_H**2)
    assert r.series["omega_hub"][-1] == pytest.approx(w_f, rel=1e-3)
    assert r.series["omega_corner"][-1] == pytest.approx(w_f, rel=1e-3)
    assert (r.final_state["flag"][1:] == GRIP).all()
    # the scheme's energy is the closed form's at the end, but the lock-up is one violent step
    # (the eight nodes' friction swings the light hub from 2 to -3.6 rad/s within it), and the
    # energy balance shows that step's error: about 5 % of the energy (1e-9 for one node)
    heat = 0.5 * J * OMEGA_HUB**2 - 0.5 * (J + k * MASS * R_H**2) * w_f**2
    E = r.series["kinetic_energy"] + r.series["strain_energy"]
    assert E[0] - E[-1] == pytest.approx(heat, rel=1e-6)
    assert 0.01 < r.summary["energy_balance_max"] < 0.06


def test_gripped_node_slips_when_the_hub_outruns_friction_and_grips_again():
    """Hub spun up at alpha = 1 rad/s^2 to 2 rad/s (spin_up), the node gripped at rest with it.
    It follows while m r alpha <= mu N = mu (T - m w^2 r), i.e. up to w_1^2 = a^2 - alpha / mu,
    then slides with dw/dt = mu (a^2 - w^2), w = a tanh(mu a (t - t_1) + atanh(w_1 / a)), and
    grips again once it has caught up with the hub at 2 rad/s."""
    mu, alpha = 0.12, 1.0
    ctrl = {"law": "spin_up", "omega_max": OMEGA_HUB, "ramp_time": OMEGA_HUB / alpha}
    r, a = _drum(mu, flag=GRIP, control=ctrl, omega_0=0.0)
    t = r.series["t"]
    w_1 = math.sqrt(a * a - alpha / mu)
    t_1 = w_1 / alpha
    slide = a * np.tanh(mu * a * (t - t_1) + math.atanh(w_1 / a))
    exact = np.where(t <= t_1, alpha * t, np.minimum(slide, OMEGA_HUB))
    assert 1.0 < t_1 < OMEGA_HUB / alpha  # it lets go before the hub stops accelerating
    hub = np.minimum(alpha * t, OMEGA_HUB)
    assert np.abs(exact - hub).max() > 0.04 * OMEGA_HUB  # so the slip is seen
    assert np.abs(r.series["omega_corner"] - exact).max() <= 0.01 * OMEGA_HUB
    assert r.final_state["flag"][1] == GRIP


def test_axial_slip_stops_at_the_closed_form_distance():
    """A node co-rotating with the hub but sliding along its axis at 5 cm/s decelerates at
    mu N / m (N = T - m w^2 r) and stops after v_0^2 m / (2 mu N)."""
    v0 = 0.05
    v = np.zeros((2, 3))
    v[1] = (0.0, OMEGA_HUB * R_H, v0)
    r, a = _drum(MU, cfl=0.02, velocity=v, t_end=0.2)
    normal = MASS * (a * a - OMEGA_HUB**2 * R_H)
    stop = v0**2 * MASS / (2.0 * MU * normal)
    fs = r.final_state
    assert fs["x"][1, 2] == pytest.approx(stop, rel=0.03)
    assert fs["flag"][1] == GRIP and abs(fs["v"][1, 2]) < 1e-12
    assert np.abs(r.series["omega_corner"] - OMEGA_HUB).max() <= 1e-3 * OMEGA_HUB


@pytest.mark.parametrize("strain", [STRAIN, -STRAIN])
def test_friction_states_without_friction_are_the_sticking_contact(strain):
    """A state from a friction run (nodes flagged SLIP or GRIP) restarted with the default
    contact: the nodes stick (taut or slack cable), nothing turns non-finite."""
    for flag in (SLIP, GRIP):
        r, _ = _drum(None, flag=flag, strain=strain, t_end=0.5)
        assert r.status == "succeeded", r.message
        assert np.abs(r.series["omega_corner"][2:] - OMEGA_HUB).max() <= 1e-3 * OMEGA_HUB
        assert r.final_state["flag"][1] == CONTACT


def test_drum_converges_at_first_order_in_the_time_step():
    """The Coulomb force is discontinuous in the slip, so the scheme is first order there."""
    errs, steps = [], []
    for cfl in (0.8, 0.4, 0.2):
        r, a = _drum(MU, cfl)
        t = r.series["t"]
        exact = np.minimum(a * np.tanh(MU * a * t), OMEGA_HUB)
        errs.append(np.abs(r.series["omega_corner"] - exact).max())
        steps.append(r.summary["time_step"])
    order = np.polyfit(np.log(steps), np.log(errs), 1)[0]
    assert order == pytest.approx(1.0, abs=0.15)


def test_without_friction_the_hub_cannot_drag_the_node():
    r, _ = _drum(0.0)
    assert np.abs(r.series["omega_corner"]).max() < 1e-9


@pytest.mark.parametrize("mu", [0.0, 0.3, 3.0])
def test_angular_momentum_is_kept_through_slip_and_stick(mu):
    """M = 0: the arms coil off, the hub reverses, the arms wind back onto it and slide; the
    friction impulse on a node is put into the hub, so L is kept to rounding."""
    r = run(uncontrolled_arms(damping=0.05, contact_friction=mu))
    assert r.status == "succeeded", r.message
    L = r.series["angular_momentum"]
    assert r.summary["captures"] > 10 and r.summary["releases"] > 10
    assert np.abs(L - L[0]).max() <= 1e-9 * abs(L[0])
    assert r.summary["momentum_balance_max"] <= 1e-9
    assert (r.summary["energy_dissipated_friction"] > 0.0) == (mu > 0.0)
    # they only take energy (the cable damping's booking, paired with the scheme's energy,
    # may step back by rounding-level amounts, ~1e-9 J, in a quiet interval)
    assert np.diff(r.series["energy_dissipated"]).min() > -1e-6
    assert r.summary["energy_balance_max"] < 0.01


def test_large_friction_approaches_the_sticking_contact():
    """The paper's kinematic contact is the limit mu -> inf. Uncontrolled arms, 0-40 s: they
    coil off, the hub reverses and winds them back; with mu = 100 the arm length and the hub
    rate follow the sticking contact, with mu = 0.3 the hub cannot drag the wound arms."""
    p = uncontrolled_arms(damping=0.05)
    stick = run({**p, "contact_friction": None}).series

    def gap(mu):
        s = run({**p, "contact_friction": mu}).series
        return (
            np.abs(s["arm_length"] - stick["arm_length"]).max() / 45.0,
            np.abs(s["omega_hub"] - stick["omega_hub"]).max() / PI_10,
        )

    d_len, d_om = gap(100.0)
    assert d_len <= 0.03 and d_om <= 0.05, (d_len, d_om)
    assert gap(0.3)[0] >= 0.1


@pytest.mark.parametrize("value", [-0.1, 101.0, float("nan"), "x", True])
def test_contact_friction_is_validated(value):
    assert rejected_field("contact_friction", value) == "contact_friction"


def test_default_is_coulomb_friction_and_null_the_sticking_contact():
    p = {"system": paper_system(), "control": {"law": "none"}}
    p["simulation"] = {"t_end": 1.0, "omega_0": PI_10}
    fp = FEParams.from_dict(p)
    assert fp.contact_friction == 0.3 and fp.friction_coefficient == 0.3
    stick = FEParams.from_dict({**p, "contact_friction": None})
    assert stick.contact_friction is None and stick.friction_coefficient == math.inf
    for q in (fp, stick):
        assert FEParams.from_dict(q.as_dict()) == q


def test_numpy_reference_refuses_friction():
    with pytest.raises(ValueError, match="sticking contact only"):
        reference.advance_numpy(*([None] * 20), 0.3, 0.0, None)
