"""The energy-consistent slack/taut switch of the undamped kernel (docs/fe.md, "Chatter")."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fe_cases import PI_10, UNDAMPED, paper_system, uncontrolled_arms

from spinweb.core import analytical
from spinweb.core.control import Control
from spinweb.core.fe import FREE, FEParams, reference, run, solver
from spinweb.core.fe import kernels as K
from spinweb.core.fe.fold import initial_velocity
from spinweb.core.fe.mesh import Model
from spinweb.core.system import System

# a stiffness damping too small to act: the kernel's plain (damped) path, which has no switch
# correction, i.e. the undamped kernel as it was before the correction
NO_SWITCH = 1e-300


def _pair(m_a: float, m_b: float) -> Model:
    """Two free nodes joined by one cable (1 m, EA = 1.8e5 N), far from a small hub."""
    x = np.array([[50.0, 0.0, 0.0], [50.999, 0.0, 0.0]])
    return Model(
        x=x,
        mass=np.array([m_a, m_b]),
        flag=np.array([FREE, FREE], dtype=np.int8),
        elements=np.array([[0, 1]], dtype=np.int32),
        rest_length=np.array([1.0]),
        ea=np.array([1.8e5]),
        hub_inertia=1.0,
        hub_radius=1.0,
        corners=np.array([1]),
        chains=[np.array([0, 1])],
        chain_arm=np.array([0]),
        chain_root_angle=np.array([0.0]),
        arm_material=1.0,
        n_arms=1,
    )


def _bounce(model: Model, phase: float, beta: float, fn=K.advance_jit) -> tuple[float, float]:
    """The pair separating at 1 m/s relative, slack, so that the cable goes taut at ``phase``
    of a step (cfl 0.8); free flight after the cable has pulled them back together. Returns
    the kinetic energy after over before and the momentum change [kg m/s]."""
    m = model.mass
    k = model.ea[0] / model.rest_length[0]
    dt = 0.8 * 2.0 / math.sqrt(k * (1.0 / m[0] + 1.0 / m[1]))
    st = solver._State(model, model.x, np.zeros((2, 3)), model.flag)
    u = 1.0
    st.v[0, 0] = -u * m[1] / (m[0] + m[1])
    st.v[1, 0] = u * m[0] / (m[0] + m[1])
    st.x[1, 0] = st.x[0, 0] + 1.0 - (1.0 + phase) * u * dt  # taut at ``phase`` of step 1
    ke0 = 0.5 * float(np.sum(m * st.v[:, 0] ** 2))
    p0 = float(np.sum(m * st.v[:, 0]))
    hub = np.zeros(K.H_SIZE)
    hub[K.H_J] = 1.0
    ctrl = Control(law="none").pack()
    args = [*st.kernel_arrays(), beta, st.force, hub, ctrl, dt, 40, 1.0, 1.0, 0.0, math.inf, 0.0]
    fn(*args, st.fdprev, *([st.fric] if fn is K.advance_jit else []))
    assert np.hypot(*(st.x[1] - st.x[0])[:2]) < 1.0  # slack again, flying apart no more
    ke1 = 0.5 * float(np.sum(m * np.sum(st.v**2, axis=1)))
    return ke1 / ke0, float(np.sum(m * st.v[:, 0])) - p0


@pytest.mark.parametrize("masses", [(1.0, 1.0), (1.0, 1e-3)])
def test_switch_correction_makes_a_bounce_elastic(masses):
    """A slack cable between two masses snapping taut and back: the free leapfrog gets the
    rebound energy wrong by up to tens of per cent, depending on where in the step the cable
    goes taut; with the correction it is elastic to rounding, momentum exact."""
    model = _pair(*masses)
    phases = np.linspace(0.05, 0.95, 7)
    corrected = [_bounce(model, ph, 0.0) for ph in phases]
    plain = [_bounce(model, ph, NO_SWITCH)[0] for ph in phases]
    twin = [_bounce(model, ph, 0.0, reference.advance_numpy)[0] for ph in phases]
    assert max(abs(r - 1.0) for r, _ in corrected) < 1e-9
    assert max(abs(dp) for _, dp in corrected) < 1e-12
    assert max(abs(r - 1.0) for r in plain) > 0.05  # the error the correction removes
    assert np.allclose(twin, [r for r, _ in corrected], rtol=0.0, atol=1e-9)


def test_undamped_arms_keep_their_energy():
    """The paper's system, uncontrolled from pi/10, undamped: without the correction (a
    damping too small to act takes the kernel's plain path) the arms gain tens of per cent by
    20 s (docs/fe.md, "Chatter"); with it the energy balance stays below 1e-6 with no warning,
    and the arms follow the damped run (zeta = 0.05)."""
    p = uncontrolled_arms(**UNDAMPED, simulation={"t_end": 30.0, "samples": 301, "omega_0": PI_10})
    r = run(p)
    s = r.series
    assert r.status == "succeeded"
    assert r.summary["energy_balance_max"] < 1e-6
    assert not any(w.startswith("numerical error") for w in r.warnings)
    L = s["angular_momentum"]
    assert np.abs(L - L[0]).max() <= 1e-9 * abs(L[0])
    d = run({**p, "damping": 0.05}).series
    assert np.abs(s["arm_length"] - d["arm_length"]).max() < 0.01 * 50.0
    assert np.abs(s["omega_hub"] - d["omega_hub"]).max() < 0.005 * PI_10
    plain = run({**p, "damping": NO_SWITCH, "simulation": {**p["simulation"], "t_end": 20.0}})
    assert plain.summary["energy_balance_max"] > 0.1  # the chatter the correction removes


def test_undamped_point_mass_limit_matches_analytical():
    """Web mass near zero (0.04 kg), uncontrolled, undamped, the default 80 elements per arm:
    without the correction the run fails ("instability") within 5 s; with it, it succeeds and
    meets the bounds the damped run meets: L within 2 % of H and omega_h within 1 % of
    omega_0 of the analytical model (lagrange, from the FE's initial free length) over
    0-30 s, the hub reversing at its time. About 15 s."""
    sysd = paper_system(web_mass=0.04)
    p = {
        "system": sysd,
        "control": {"law": "none"},
        "simulation": {"t_end": 30.0, "samples": 601, "omega_0": PI_10},
        "deployment": "arms",
        "snapshots": 0,
        **UNDAMPED,
    }
    plain = run({**p, "damping": NO_SWITCH})
    assert plain.status == "failed" and "instability" in plain.message
    assert plain.series["t"][-1] < 5.0
    r = run(p)
    assert r.status == "succeeded"
    assert r.summary["energy_balance_max"] < 1e-3
    a = analytical.simulate(
        System(**{**sysd, "arm_model": "lagrange"}),
        Control(law="none"),
        30.0,
        omega_0=PI_10,
        initial_length=r.summary["initial_free_length"],
        samples=601,
    )
    s, A = r.series, a.series
    assert np.abs(s["arm_length"] - A["arm_length"]).max() <= 0.02 * 50.0
    assert np.abs(s["omega_hub"] - A["omega_hub"]).max() <= 0.01 * PI_10
    assert r.summary["t_hub_reversal"] == pytest.approx(a.summary["t_hub_reversal"], abs=0.5)


def test_kernel_matches_numpy_reference_through_switches():
    """Straight arms started at rest length spin up and vibrate axially, elements switching
    between slack and taut after about 100 steps: over 200 steps kernel and numpy twin agree,
    and the correction changes the motion by far more than they differ."""
    p = FEParams.from_dict(uncontrolled_arms(initial_state="deployed", **UNDAMPED))
    pl = solver.plan(p)
    m = pl.model
    out = []
    for fn, beta in (
        (K.advance_jit, 0.0),
        (reference.advance_numpy, 0.0),
        (K.advance_jit, NO_SWITCH),
    ):
        st = solver._State(m, m.x, initial_velocity(m, p.omega_0), m.flag)
        hub = np.zeros(K.H_SIZE)
        hub[K.H_OMEGA] = hub[K.H_OMEGA_PREV] = p.omega_0
        hub[K.H_J] = m.hub_inertia
        args = (beta, st.force, hub, p.control.pack(), pl.dt, 200, m.hub_radius, 1.0, 0.0)
        extra = (st.fric,) if fn is K.advance_jit else ()
        fn(*st.kernel_arrays(), *args, math.inf, 0.0, st.fdprev, *extra)
        out.append((st.x.copy(), st.v.copy()))
    (x1, v1), (x2, v2), (_, v3) = out
    assert np.abs(x1 - x2).max() < 1e-10
    assert np.abs(v1 - v2).max() < 1e-7
    assert np.abs(v1 - v3).max() > 1e-5
