"""The FE step on several threads (docs/fe.md, "Threads") computes what the serial kernel
computes, to rounding: the same state after a few hundred steps of the paper's web (with
contact, friction, mass and cable damping, the default model) and of the arms, on 2 and 3
threads, and the same to the bit on one thread; the energy of nodes joining the rigid body
(summed over the threads) as the serial kernel books it. Over long runs the chaotic web's two
runs drift apart from their rounding, as any two orders of a sum would; that is not tested.
About 15 s (mostly the first compilation)."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from fe_cases import DROOP, paper_system

from spinweb.core.fe import kernels as K
from spinweb.core.fe import run
from spinweb.core.fe import solver as S
from spinweb.core.fe.fold import initial_velocity
from spinweb.core.fe.parallel import ParallelStepper, Partition, split_nodes

WEB = {"system": paper_system(), "control": DROOP, "deployment": "one_step"}
ARMS = {"system": paper_system(), "control": DROOP, "deployment": "arms"}


def _start(req: dict):
    """The run's state after the half-step start, as :func:`solver.run` makes it."""
    pl = S.plan(req)
    p, m = pl.params, pl.model
    st = S._State(m, m.x, initial_velocity(m, p.omega_0), m.flag)
    hub = np.zeros(K.H_SIZE)
    hub[K.H_OMEGA] = hub[K.H_OMEGA_PREV] = hub[K.H_OMEGA0] = p.omega_0
    hub[K.H_J] = m.hub_inertia
    beta = 2.0 * p.damping / m.omega_max()
    S._half_step_start(st, hub, p.control, pl.dt, beta)
    return pl, st, hub, beta


def _args(pl, st, hub, beta, nsteps: int, t0: float) -> tuple:
    p = pl.params
    return (
        *st.kernel_arrays(),
        beta,
        st.force,
        hub,
        p.control.pack(),
        pl.dt,
        nsteps,
        pl.model.hub_radius,
        p.hold_factor,
        p.mass_damping,
        p.friction_coefficient,
        t0,
        st.fdprev,
        st.fric,
    )


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(a)), 1e-300))


@pytest.mark.parametrize(("req", "threads"), [(WEB, 2), (ARMS, 2), (ARMS, 3)])
def test_parallel_step_is_the_serial_step(req, threads):
    """400 steps in two chunks (the state carried between calls as in a run): positions,
    velocities, contact flags and the hub's angle, rate, work and impulse agree with the
    serial kernel to rounding; the energy booked by each mechanism to rounding of the energy
    scale (a cable at its rest length, as the fold's are, may be booked slack in one run and
    taut in the other)."""
    serial = _start(req)
    par = copy.deepcopy(serial)
    pl, st, hub, _ = serial
    stepper = ParallelStepper(par[1].elem, par[1].x.shape[0], threads)
    t0 = 0.0
    for n in (150, 250):
        assert K.advance_jit(*_args(*serial, n, t0)) == n
        assert stepper.advance(*_args(*par, n, t0)) == n
        t0 += n * pl.dt
    pst, phub = par[1], par[2]
    assert _rel(st.x, pst.x) < 1e-12
    assert _rel(st.v, pst.v) < 1e-9
    assert _rel(st.vprev, pst.vprev) < 1e-9
    np.testing.assert_array_equal(st.flag, pst.flag)
    assert not pst.force.any()  # zero on exit, as the serial kernel leaves it
    for h in (K.H_THETA, K.H_OMEGA, K.H_OMEGA_PREV):
        assert phub[h] == pytest.approx(hub[h], rel=1e-10, abs=1e-14)
    for h in (K.H_WORK, K.H_WORK_ABS, K.H_IMPULSE, K.H_IMPULSE_ABS, K.H_TORQUE):
        assert phub[h] == pytest.approx(hub[h], rel=1e-7)
    for h in (K.H_CAPTURES, K.H_RELEASES, K.H_JOINING):
        assert phub[h] == hub[h]
    d = st.diagnostics(hub, pl.dt)
    scale = float(d[K.D_KINETIC] + d[K.D_STRAIN])
    for h in (K.H_DISS_DAMPING, K.H_DISS_MASS, K.H_DISS_FRICTION, K.H_DISS_CAPTURE):
        assert abs(phub[h] - hub[h]) <= 1e-9 * scale
    assert hub[K.H_RELEASES] > 0  # the arms lift off within these steps: contact is exercised


@pytest.mark.parametrize("req", [WEB, ARMS])
def test_parallel_kernel_on_one_thread_is_the_serial_kernel_to_the_bit(req):
    """On one thread the parallel kernel runs the serial kernel's loops in the same order (its
    elements copied into its own arrays, its nodes a view from 0): after 400 steps in two
    chunks the state, the damping states and the hub's dynamics are the same to the bit, the
    energy booked by each mechanism the same to rounding."""
    serial = _start(req)
    par = copy.deepcopy(serial)
    pl, st, hub, _ = serial
    stepper = ParallelStepper(par[1].elem, par[1].x.shape[0], 1)
    t0 = 0.0
    for n in (150, 250):
        assert K.advance_jit(*_args(*serial, n, t0)) == n
        assert stepper.advance(*_args(*par, n, t0)) == n
        t0 += n * pl.dt
    pst, phub = par[1], par[2]
    for name in ("x", "v", "vprev", "flag", "fdprev", "fric", "force"):
        np.testing.assert_array_equal(getattr(pst, name), getattr(st, name), err_msg=name)
    energies = (K.H_DISS_DAMPING, K.H_DISS_MASS, K.H_DISS_FRICTION, K.H_DISS_CAPTURE)
    energies += (K.H_MASS_PENDING, K.H_FRICTION_PENDING)
    for h in range(K.H_SIZE):
        if h not in energies:
            assert phub[h] == hub[h], h
    d = st.diagnostics(hub, pl.dt)
    scale = float(d[K.D_KINETIC] + d[K.D_STRAIN])
    for h in energies:
        assert abs(phub[h] - hub[h]) <= 1e-13 * scale, h
    assert hub[K.H_DISS_DAMPING] > 0.0 and hub[K.H_RELEASES] > 0


def _joining_start(joining: bool = True) -> tuple:
    """The web's start (sticking contact) with nodes joining the rigid body in both threads'
    halves: five nodes on the hub turning 1 % faster than it in each (they merge at the first
    step when ``joining``: nodes joined at the last update) and two nodes of the second half
    lifted off just inside the hub: captured in the first update, they merge with the nodes of
    both halves at the next step."""
    serial = _start({**WEB, "contact_friction": None})
    pl, st, hub, _ = serial
    part = Partition(st.elem, st.x.shape[0], 2)
    for lo, hi in part.node_range:
        on_hub = lo + np.flatnonzero(st.flag[lo:hi] == 1)
        st.v[on_hub[:5], :2] *= 1.01
    for i in on_hub[-2:]:
        st.flag[i] = 0
        st.x[i, :2] *= 0.999 * pl.model.hub_radius / np.hypot(*st.x[i, :2])
    hub[K.H_JOINING] = 1.0 if joining else 0.0
    return serial


def test_merge_with_the_rigid_body_is_booked_across_threads():
    """The energy of the captures and merges of :func:`_joining_start` (the members' sum taken
    in the contact loop), summed over 2 threads, is the serial kernel's to rounding; the state
    agrees as in the other tests. The merges count: without the first step's, the serial
    kernel books less."""
    serial = _joining_start()
    par = copy.deepcopy(serial)
    _, st, hub, _ = serial
    pst, phub = par[1], par[2]
    stepper = ParallelStepper(pst.elem, pst.x.shape[0], 2)
    assert K.advance_jit(*_args(*serial, 20, 0.0)) == 20
    assert stepper.advance(*_args(*par, 20, 0.0)) == 20
    assert hub[K.H_CAPTURES] == phub[K.H_CAPTURES] == 2
    assert phub[K.H_DISS_CAPTURE] == pytest.approx(hub[K.H_DISS_CAPTURE], rel=1e-10)
    assert _rel(st.x, pst.x) < 1e-12
    np.testing.assert_array_equal(st.flag, pst.flag)
    without = _joining_start(joining=False)
    assert K.advance_jit(*_args(*without, 20, 0.0)) == 20
    assert without[2][K.H_DISS_CAPTURE] < 0.99 * hub[K.H_DISS_CAPTURE]


def test_nodes_sticking_in_the_contact_pass_merge_across_threads():
    """Friction holds a sliding node in the step's contact pass (it joins the rigid body in
    that step: the members' sum then taken in a pass of its own, behind a barrier of that
    step). Two halves of a small model, each a node tied to the hub, a node on the hub that a
    taut cable from it presses onto the hub, sliding with the hub's motion (friction holds
    it), and a node on the hub turning 1 % faster than it: on 2 threads the merge energy is
    the serial kernel's to rounding, and it is booked."""
    pl = S.plan(WEB)
    r_h, w0 = pl.model.hub_radius, pl.params.omega_0
    ang = np.array([0.3, 0.5, 0.4, 2.3, 2.5, 2.4])  # per half: tied, sliding, fast
    rad = np.array([0.5, 1.0, 1.0] * 2) * r_h
    x = np.stack([rad * np.cos(ang), rad * np.sin(ang), np.zeros(6)], axis=1)
    v = w0 * np.stack([-x[:, 1], x[:, 0], np.zeros(6)], axis=1)
    v[[2, 5], :2] *= 1.01
    flag = np.array([2, 3, 1] * 2, dtype=np.int8)
    elem = np.array([[0, 1], [3, 4]], dtype=np.int32)
    l0 = 0.9 * np.linalg.norm(x[[1, 4]] - x[[0, 3]], axis=1)

    def state() -> tuple:
        mass = np.full(6, 0.01)
        hub = np.zeros(K.H_SIZE)
        hub[K.H_OMEGA] = hub[K.H_OMEGA_PREV] = hub[K.H_OMEGA0] = w0
        hub[K.H_J] = pl.model.hub_inertia
        arrays = (x.copy(), v.copy(), v.copy(), mass, 1.0 / mass, flag.copy(), elem, l0)
        arrays += (np.full(2, 1e3), np.zeros(1), False, 1e-5, np.zeros((6, 3)), hub)
        arrays += (pl.params.control.pack(), pl.dt, 1, r_h, 1.0, 0.0, 0.3, 0.0)
        return (*arrays, np.zeros(2), np.zeros((6, 2)))

    serial, par = state(), state()
    assert ParallelStepper(elem, 6, 2).part.n_nodes.tolist() == [3, 3]
    assert K.advance_jit(*serial) == 1
    assert ParallelStepper(elem, 6, 2).advance(*par) == 1
    np.testing.assert_array_equal(serial[5], [2, 4, 1] * 2)  # both held: they stick
    np.testing.assert_array_equal(par[5], serial[5])
    cap = serial[13][K.H_DISS_CAPTURE]
    assert cap > 0.0 and par[13][K.H_DISS_CAPTURE] == pytest.approx(cap, rel=1e-12)
    assert np.max(np.abs(par[0] - serial[0])) <= 1e-15 * r_h


def test_partition_covers_every_node_and_element_once():
    """Each node has one owner; each element is computed by the owners of its nodes, its
    force added once to each node; the two halves of the web share one line of elements."""
    st = _start(WEB)[1]
    P, E = st.x.shape[0], st.elem.shape[0]
    part = Partition(st.elem, P, 2)
    owner = split_nodes(st.elem, P, 2)
    lo, hi = part.node_range[:, 0], part.node_range[:, 1]
    assert lo[0] == 0 and hi[-1] == P and (lo[1:] == hi[:-1]).all()
    for t in range(2):
        assert (owner[lo[t] : hi[t]] == t).all()
        assert (part.side[t, : part.n_inner[t]] == 3).all()  # its own elements first
    adds = np.zeros((E, 2), dtype=int)
    for t in range(2):
        for e, s in zip(
            part.elist[t, : part.n_elem[t]], part.side[t, : part.n_elem[t]], strict=True
        ):
            adds[e, 0] += bool(s & 1) and owner[st.elem[e, 0]] == t
            adds[e, 1] += bool(s & 2) and owner[st.elem[e, 1]] == t
    assert (adds == 1).all()
    assert 0 < part.shared_elements < 0.03 * E
    assert abs(int(part.n_elem[0]) - int(part.n_elem[1])) < 0.03 * E


def test_threads_parameter_runs_the_parallel_kernel():
    """``threads`` 2 through :func:`run`: the same short deployment (2 s of the paper's arms)
    to rounding; an undamped run keeps the serial kernel (its switch correction)."""
    req = {**ARMS, "simulation": {"t_end": 2.0, "samples": 21}, "snapshots": 0}
    one = run(req)
    two = run({**req, "threads": 2})
    assert two.summary["threads"] == 2
    for key in ("arm_length", "omega_hub", "kinetic_energy"):
        np.testing.assert_allclose(two.series[key], one.series[key], rtol=1e-9, atol=1e-12)
    assert S.kernel_threads(2, 0.0) == 1 and S.kernel_threads(2, 1e-3) == 2


def test_setting_chooses_the_threads_of_a_request_without_them(monkeypatch):
    """``SPINWEB_FE_THREADS`` applies where the request leaves ``threads`` out; the request's
    own value wins; unset it is 1 (the serial kernel, as the job workers want it)."""
    from spinweb.schemas.fe import FERequest
    from spinweb.service import fe_params
    from spinweb.settings import get_settings

    body = {**ARMS, "simulation": {"t_end": 2.0}}
    monkeypatch.delenv("SPINWEB_FE_THREADS", raising=False)
    get_settings.cache_clear()
    assert fe_params(FERequest(**body)).threads == 1
    monkeypatch.setenv("SPINWEB_FE_THREADS", "2")
    get_settings.cache_clear()
    try:
        assert fe_params(FERequest(**body)).threads == 2
        assert fe_params(FERequest(**body, threads=1)).threads == 1
    finally:
        monkeypatch.delenv("SPINWEB_FE_THREADS")
        get_settings.cache_clear()
