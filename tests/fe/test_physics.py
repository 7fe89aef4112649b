"""Exact solutions and conservation: chain tension, axial vibration, angular momentum,
energy, time-step convergence."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from fe_cases import UNDAMPED, paper_system, uncontrolled_arms

from spinweb.core.fe import FREE, TIED, FEParams, Model, build_model, run


def _rigid(x, w):
    v = np.zeros_like(x)
    v[:, 0] = -w * x[:, 1]
    v[:, 1] = w * x[:, 0]
    return v


def test_spinning_chain_root_tension_closed_form():
    """Radial Eq. 17 arms with a tip mass at constant spin.

    Root tension N = w^2 (m_c R + m_w/n (r_h + H/3)).
    """
    w = 0.5
    p = {
        "system": paper_system(hub_inertia=1e12),
        "simulation": {"t_end": 4.0, "samples": 401, "omega_0": w},
        "deployment": "arms",
        "initial_state": "deployed",
        "damping": 0.3,  # settles the axial vibration that the rest-length start excites
        "arm_elements": 40,  # (with 80 the fundamental is damped less and settles later)
        "snapshots": 0,
    }
    r = run(p)
    assert r.status == "succeeded"
    H, rh, mw, mc, n = 50.0, 6.3, 122.0, 1.0, 4
    closed = w * w * (mc * (rh + H) + mw / n * (rh + H / 3.0))
    N = r.series["tension"][r.series["t"] > 2.0]
    assert np.mean(N) == pytest.approx(closed, rel=0.01)
    assert np.ptp(N) < 0.01 * closed


def _bar_model(n_el=20, length=10.0, r_h=1.0, area=1e-6, tip_mass=None, E=180e9, rho=1540.0):
    m_el = rho * area * length / n_el
    x = np.zeros((n_el + 1, 3))
    x[:, 0] = r_h + np.linspace(0.0, length, n_el + 1)
    mass = np.full(n_el + 1, m_el)
    mass[0] = mass[-1] = 0.5 * m_el
    M = rho * area * length if tip_mass is None else tip_mass
    mass[-1] += M
    elements = np.stack([np.arange(n_el), np.arange(1, n_el + 1)], axis=1).astype(np.int32)
    flag = np.full(n_el + 1, FREE, dtype=np.int8)
    flag[0] = TIED
    return Model(
        x=x,
        mass=mass,
        flag=flag,
        elements=elements,
        rest_length=np.full(n_el, length / n_el),
        ea=np.full(n_el, E * area),
        hub_inertia=1e15,
        hub_radius=r_h,
        corners=np.array([n_el]),
        chains=[np.arange(n_el + 1)],
        chain_arm=np.array([0]),
        chain_root_angle=np.array([0.0]),
        arm_material=length,
        n_arms=1,
    ), M


def test_axial_vibration_period_of_cable_with_end_mass():
    """Fixed-free cable (mass m) with an end mass M: beta tan beta = m / M, omega = beta c / L.

    The cable spins slowly about the hub so it stays taut (centrifugal correction ~1e-6)."""
    length, n_el, area, E, rho = 10.0, 20, 1e-6, 180e9, 1540.0
    model, M = _bar_model(n_el, length, area=area, E=E, rho=rho)
    spin = 2.0
    # static centrifugal stretch, then the first mode on top of it
    x = model.x.copy()
    k = E * area / (length / n_el)
    for _ in range(5):
        F = spin**2 * model.mass * x[:, 0]
        N = np.cumsum(F[::-1])[::-1][1:]  # tension of element j carries the nodes beyond it
        x[1:, 0] = model.x[0, 0] + np.cumsum(length / n_el + N / k)
    ratio = rho * area * length / M
    beta = 0.8603335890193798  # root of beta tan beta = 1
    assert beta * math.tan(beta) == pytest.approx(ratio, rel=1e-9)
    xi = (model.x[:, 0] - model.x[0, 0]) / length
    static_tip = x[-1, 0] - model.x[-1, 0]
    x[:, 0] += 0.2 * static_tip * np.sin(beta * xi)
    model = dataclasses.replace(model, x=x)
    c = math.sqrt(E / rho)
    period = 2 * math.pi * length / (beta * c)
    t_end = 12 * period
    p = {
        "system": paper_system(hub_radius=1.0, web_side=40.0),
        "simulation": {"t_end": t_end, "samples": 2401, "omega_0": spin},
        "deployment": "arms",
        "snapshots": 0,
        "cfl": 0.5,
        **UNDAMPED,  # the closed form is the undamped mode
    }
    r = run(p, model=model, velocity=_rigid(x, spin))
    assert r.status == "succeeded"
    y = r.series["corner_radius"] - np.mean(r.series["corner_radius"])
    t = r.series["t"]
    up = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    tc = t[up] - y[up] * (t[up + 1] - t[up]) / (y[up + 1] - y[up])
    measured = np.mean(np.diff(tc))
    assert measured == pytest.approx(period, rel=0.01)


def test_angular_momentum_conserved_with_contact_events():
    """M = 0, undamped, sticking contact: arms coil off, the hub reverses, arms wind back
    (coil-back). L is kept to rounding through every capture and release, and the result's
    momentum_balance says so."""
    r = run(uncontrolled_arms(**UNDAMPED))
    L = r.series["angular_momentum"]
    assert r.summary["captures"] > 0 and r.summary["releases"] > 0
    assert np.abs(L - L[0]).max() <= 1e-9 * abs(L[0])
    assert r.summary["momentum_balance_max"] <= 1e-9
    assert r.summary["impulse_torque"] == 0.0


def test_angular_momentum_conserved_web_one_step():
    p = {
        "system": paper_system(),
        "control": {"law": "none"},
        "simulation": {"t_end": 8.0, "samples": 81, "omega_0": math.pi / 10},
        "snapshots": 0,
        **UNDAMPED,
    }
    r = run(p)
    L = r.series["angular_momentum"]
    assert r.summary["releases"] > 0
    assert np.abs(L - L[0]).max() <= 1e-9 * abs(L[0])
    assert r.summary["momentum_balance_max"] <= 1e-9


def _relaxed_deployed(p_relax, seconds=10.0):
    """Spinning deployed state at rest in the rotating frame (damped run from rest lengths)."""
    r = run(
        dict(
            p_relax,
            simulation=dict(p_relax["simulation"], t_end=seconds, samples=11),
            damping=0.3,
            snapshots=0,
        )
    )
    st = r.final_state
    c, s = math.cos(-st["theta"]), math.sin(-st["theta"])
    x = st["x"].copy()
    x[:, 0] = c * st["x"][:, 0] - s * st["x"][:, 1]
    x[:, 1] = s * st["x"][:, 0] + c * st["x"][:, 1]
    model = dataclasses.replace(build_model(FEParams.from_dict(p_relax)), x=x)
    return model, st["omega"]


def test_energy_of_spinning_deployed_web_without_damping():
    """Undamped, no contact event, every cable taut: the scheme's energy is conserved and the
    energy balance of the result is rounding (nothing dissipated, no torque)."""
    base = {
        "system": paper_system(),
        "simulation": {"t_end": 100.0, "samples": 201, "omega_0": 0.1},
        "initial_state": "deployed",
        "snapshots": 0,
        **UNDAMPED,
    }
    model, w = _relaxed_deployed(base)
    r = run(
        dict(base, simulation={"t_end": 100.0, "samples": 201, "omega_0": w}),
        model=model,
        velocity=_rigid(model.x, w),
    )
    s = r.series
    assert r.summary["captures"] == 0 and r.summary["releases"] == 0
    E = s["kinetic_energy"] + s["strain_energy"]
    assert np.abs(E - E[0]).max() < 0.005 * E[0]
    assert s["taut_fraction"].min() > 0.99
    assert np.all(s["energy_dissipated"] == 0.0)
    assert r.summary["energy_balance_max"] < 1e-8
    assert r.summary["momentum_balance_max"] < 1e-12
    assert r.warnings == []


def test_second_order_in_the_time_step():
    """Axial vibration of the spinning cable with an end mass (all cables taut, no contact):
    the tip position at a fixed time converges with order 2 in dt."""
    length, n_el = 10.0, 20
    model, _M = _bar_model(n_el, length)
    spin = 2.0
    x = model.x.copy()
    k = 180e9 * 1e-6 / (length / n_el)
    for _ in range(5):
        F = spin**2 * model.mass * x[:, 0]
        N = np.cumsum(F[::-1])[::-1][1:]
        x[1:, 0] = model.x[0, 0] + np.cumsum(length / n_el + N / k)
    xi = (model.x[:, 0] - model.x[0, 0]) / length
    x[:, 0] += 0.2 * (x[-1, 0] - model.x[-1, 0]) * np.sin(0.8603335890193798 * xi)
    model = dataclasses.replace(model, x=x)
    p = {
        "system": paper_system(hub_radius=1.0, web_side=40.0),
        "simulation": {"t_end": 0.02, "samples": 3, "omega_0": spin},
        "deployment": "arms",
        "snapshots": 0,
        **UNDAMPED,  # the order of the undamped scheme
    }
    out = {}
    for cfl in (0.8, 0.4, 0.2, 0.05):
        r = run(dict(p, cfl=cfl), model=model, velocity=_rigid(x, spin))
        out[cfl] = (r.summary["time_step"], float(np.hypot(*r.final_state["x"][-1, :2])))
    ref = out[0.05][1]
    e = {c: abs(out[c][1] - ref) for c in (0.8, 0.4, 0.2)}
    for c1, c2 in ((0.8, 0.4), (0.4, 0.2)):
        order = math.log(e[c1] / e[c2]) / math.log(out[c1][0] / out[c2][0])
        assert 1.8 < order < 2.3, (e, order)
