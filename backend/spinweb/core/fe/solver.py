"""The explicit FE run: set-up, time loop in compiled chunks, sampling, result.

The time step is the CFL-stable step of the model (:meth:`Model.stable_time_step`, with the
damping ratio) times the safety factor ``cfl``, shortened so that every output interval
``t_end / (samples - 1)`` holds a whole number of steps: the samples fall on steps.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..control import Control
from ..result import Status
from ..timegrid import output_grid
from . import kernels as K
from .fold import build_model, initial_velocity
from .mesh import CONTACT, FREE, GRIP, SLIP, TIED, Model
from .params import DEFAULT_DAMPING, FEParams
from .results import SERIES_UNITS, FEResult, Snapshots

Progress = Callable[[float, str], None]
Cancel = Callable[[], bool]

CHUNK_STEPS = 4096  # most steps per compiled call (progress / cancel latency)
SCHEDULED_CHECK = 0.05  # [s] the scheduled law's switch is checked at least this often
ENERGY_BLOWUP = 1.5  # fail when K + U exceeds this times (initial energy + sum |M w| dt)
DEPLOYED_FRACTION = 0.95
# A result warns when its energy or angular-momentum balance (docs/fe.md, "Numerical error")
# exceeds this share of its scale. 1 %: the chatter (a damping too light, or the undamped step
# without its switch correction) passes it within seconds (the uncontrolled arms at 8 s, long
# before the instability verdict's 50 %, ENERGY_BLOWUP; corrected, they keep 1e-7), the
# angular momentum never comes near it (rounding, 1e-9); the damped web at cfl 0.8 reaches
# 1-3 % while it is slack (the scheme's loss at the slack/taut switches), and says so.
BALANCE_WARNING = 0.01
# A result warns when a cable's strain exceeds this (at the output samples). 1 %: the
# arms' and the web's length grow by their strain, so 1 % is the tolerance of the figures
# that docs/fe.md's reduced-stiffness study holds them to (t_deployed, the corner radius); the
# paper's web at full stiffness stays near 2e-4 (1.4 % at E/1000), Zylon breaks near 3.5 %.
STRAIN_WARNING = 0.01
# the default model on the reference machine: 6.1 ns for the example's, x 1.15 for the damping
# passes with their bookkeeping, some more for a taut web (docs/benchmarks.md, "FE")
NS_PER_ELEMENT_STEP = 7.5


@dataclass
class Plan:
    """Model(s) and time discretisation of a run."""

    params: FEParams
    model: Model  # full model
    hold: Model | None  # reduced model while the web is held folded (two_step)
    node_map: np.ndarray | None  # full node -> reduced node
    dt: float
    dt_stable: float  # CFL limit (before the safety factor)
    substeps: int  # steps per output interval
    steps: int
    release_step: int | None


def plan(params: FEParams | Mapping[str, Any], model: Model | None = None) -> Plan:
    """Build the model(s) (or take ``model``) and choose the time step."""
    p = FEParams.coerce(params)
    if model is None:
        model = build_model(p)
    hold: Model | None = None
    node_map = None
    dt_crit = model.stable_time_step(p.damping)
    if p.deployment == "two_step":
        hold, node_map = model.grouped()
        dt_crit = min(dt_crit, hold.stable_time_step(p.damping))
    interval = p.t_end / (p.samples - 1)
    dt_target = p.cfl * dt_crit
    substeps = max(1, math.ceil(interval / dt_target * (1.0 - 1e-12)))
    dt = interval / substeps
    steps = substeps * (p.samples - 1)
    release_step = None
    if p.deployment == "two_step" and p.release_time is not None:
        release_step = min(steps, max(1, round(p.release_time / dt)))
    return Plan(p, model, hold, node_map, dt, dt_crit, substeps, steps, release_step)


def estimate(params: FEParams | Mapping[str, Any]) -> dict[str, Any]:
    """Size and cost of a run without running it (for the job queue's limits)."""
    pl = plan(params)
    m = pl.model
    work = m.n_elements * pl.steps
    return {
        "nodes": m.n_nodes,
        "elements": m.n_elements,
        "time_step": pl.dt,
        "stable_time_step": pl.dt_stable,
        "steps": pl.steps,
        "node_steps": m.n_nodes * pl.steps,
        "element_steps": work,
        "memory_bytes": int(
            m.n_nodes * (3 * 8 * 4 + 16)
            + m.n_elements * (8 + 8 + 8 + 8)
            + pl.params.snapshots * m.n_nodes * 12
            + pl.params.samples * 17 * 8
        ),
        "wall_time_estimate": work * NS_PER_ELEMENT_STEP * 1e-9,
    }


class _State:
    """Arrays the kernel works on, for the full or the reduced (held) model."""

    def __init__(self, model: Model, x: np.ndarray, v: np.ndarray, flag: np.ndarray) -> None:
        self.model = model
        self.x = np.array(x, dtype=np.float64, order="C")
        self.v = np.array(v, dtype=np.float64, order="C")
        self.vprev = self.v.copy()
        self.flag = np.array(flag, dtype=np.int8, order="C")
        self.force = np.zeros_like(self.x)
        # elements with both ends tied are inside the rigid hub: left out of the dynamics
        live = ~model.internal
        self.elem = np.ascontiguousarray(model.elements[live], dtype=np.int32)
        self.l0 = np.ascontiguousarray(model.rest_length[live], dtype=np.float64)
        self.kel = np.ascontiguousarray(model.stiffness()[live], dtype=np.float64)
        self.mass = np.ascontiguousarray(model.mass, dtype=np.float64)
        self.inv_mass = 1.0 / self.mass
        self.internal = np.zeros(self.elem.shape[0], dtype=np.bool_)
        self.use_ez = model.element_dz is not None
        self.ez = (
            np.ascontiguousarray(model.element_dz[live], dtype=np.float64)
            if model.element_dz is not None
            else np.zeros(1)
        )
        self.tension = np.zeros(self.elem.shape[0])
        self.strain_per_tension = 1.0 / (self.kel * self.l0)  # [1/N]: strain = N / (E A)
        # each cable's damping force of the last step (the kernel's dissipation accounting)
        self.fdprev = np.zeros(self.elem.shape[0])
        self.fric = np.zeros((self.x.shape[0], 2))  # friction force on sliding nodes (scratch)

    def diagnostics(self, hub: np.ndarray, dt: float) -> np.ndarray:
        """``diagnostics_jit`` of the current state (energies, L, taut count, ...); fills
        ``self.tension`` with the element forces."""
        return K.diagnostics_jit(
            self.x,
            self.v,
            self.vprev,
            self.mass,
            self.flag,
            self.elem,
            self.l0,
            self.kel,
            self.ez,
            self.use_ez,
            self.internal,
            hub,
            dt,
            self.tension,
        )

    def kernel_arrays(self) -> tuple[Any, ...]:
        """The state arrays that ``advance_jit`` (and ``advance_numpy``) take first, in order:
        x, v, vprev, mass, inv_mass, flag, elem, l0, kel, ez, use_ez."""
        return (
            self.x,
            self.v,
            self.vprev,
            self.mass,
            self.inv_mass,
            self.flag,
            self.elem,
            self.l0,
            self.kel,
            self.ez,
            self.use_ez,
        )


def dissipated(hub: np.ndarray) -> float:
    """Energy the model's mechanisms have dissipated so far [J]: cable damping, mass damping,
    friction heat and inelastic captures, as the kernel accumulates them (``hub`` state)."""
    return float(
        hub[K.H_DISS_DAMPING] + hub[K.H_DISS_MASS] + hub[K.H_DISS_FRICTION] + hub[K.H_DISS_CAPTURE]
    )


def _ratio(residual: float, scale: float) -> float:
    """``residual / scale`` (0 while the scale is still 0: nothing has happened)."""
    return float(residual / scale) if scale > 0.0 else 0.0


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def measure_arms(
    model: Model,
    x: np.ndarray,
    flag: np.ndarray,
    theta: float,
    alpha_prev: np.ndarray | None = None,
) -> tuple[float, float]:
    """Mean ``arm_length`` [m] and ``alpha`` [rad] over the model's chains (docs/fe.md).

    With ``alpha_prev`` (each arm's alpha at the previous sample, updated in place) every arm's
    alpha is taken on the branch nearest its previous value before the mean is formed, so an
    arm swinging past +-pi does not make the mean jump.

    ``arm_length`` = arm material minus the material still on the hub: the chain attached
    contiguously from the root, plus the part of the next element up to where the line from
    the first free node touches the hub. ``alpha`` = angle of the line from that lift-off
    point to the corner, from the radial direction at the arm's root, unwrapped along the
    coil (Eq. 29).
    """
    r_h = model.hub_radius
    Ls = []
    alphas = []
    for chain, root in zip(model.chains, model.chain_root_angle, strict=True):
        seg = model.arm_material / (chain.shape[0] - 1)
        att = flag[chain] != 0
        base = theta + float(root)
        if not att[0]:
            js = -1
        else:
            off = np.flatnonzero(~att)
            js = int(off[0]) - 1 if off.size else chain.shape[0] - 1
        coiled = 0.0
        rel = 0.0  # unwrapped hub angle of the lift-off point from the root
        if js < 0:
            P = (r_h * math.cos(base), r_h * math.sin(base))
        else:
            prev = base
            for q in range(js + 1):
                n = chain[q]
                a = math.atan2(x[n, 1], x[n, 0])
                rel += _wrap(a - prev)
                prev = a
            coiled = js * seg
            s = chain[js]
            P = (float(x[s, 0]), float(x[s, 1]))
            if js < chain.shape[0] - 1:
                f = chain[js + 1]
                rf = math.hypot(x[f, 0], x[f, 1])
                psi_f = math.atan2(x[f, 1], x[f, 0])
                psi_s = math.atan2(P[1], P[0])
                toward = _wrap(psi_f - psi_s)
                # the line from f touches the hub at T, behind f on the side of s; the part of
                # the element s-f not in that straight line is on the hub
                g = math.acos(min(1.0, r_h / rf)) if rf > r_h else 0.0
                tangent = math.sqrt(max(rf * rf - r_h * r_h, 0.0))
                part = min(max(seg - tangent, 0.0), seg)
                if part > 0.0:
                    dpsi = _wrap(psi_f - math.copysign(g, toward) - psi_s)
                    if dpsi * toward < 0.0:
                        dpsi = 0.0
                    coiled += part
                    rel += dpsi
                    pa = psi_s + dpsi
                    P = (r_h * math.cos(pa), r_h * math.sin(pa))
            else:
                coiled = model.arm_material
        c = chain[-1]
        ang = math.atan2(x[c, 1] - P[1], x[c, 0] - P[0])
        alphas.append(rel + _wrap(ang - (base + rel)))
        Ls.append(model.arm_material - coiled)
    each = np.asarray(alphas)
    if alpha_prev is not None:
        known = np.isfinite(alpha_prev)
        turns = np.round((alpha_prev[known] - each[known]) / (2.0 * math.pi))
        each[known] += 2.0 * math.pi * turns
        alpha_prev[:] = each
    return float(np.mean(Ls)), float(np.mean(each))


def _corner_stats(model: Model, x: np.ndarray, ve: np.ndarray) -> tuple[float, float]:
    c = model.corners
    r2 = x[c, 0] ** 2 + x[c, 1] ** 2
    wz = (x[c, 0] * ve[c, 1] - x[c, 1] * ve[c, 0]) / r2
    return float(np.mean(wz)), float(np.mean(np.sqrt(r2)))


def run(
    params: FEParams | Mapping[str, Any],
    progress: Progress | None = None,
    cancel: Cancel | None = None,
    *,
    model: Model | None = None,
    velocity: np.ndarray | None = None,
) -> FEResult:
    """Run an FE deployment (see :mod:`spinweb.core.fe`).

    ``progress(fraction, message)`` is called periodically; ``cancel()`` is polled between
    compiled chunks and stops the run with status ``"cancelled"`` and the series so far.
    ``model`` and ``velocity`` (verification only) replace the model built from ``params``
    and its initial rigid spin.
    """
    wall0 = time.perf_counter()
    pl = plan(params, model)
    p = pl.params
    full = pl.model
    v0 = initial_velocity(full, p.omega_0) if velocity is None else np.asarray(velocity, float)
    held = pl.hold is not None
    if held:
        assert pl.hold is not None and pl.node_map is not None
        _, first = np.unique(pl.node_map, return_index=True)
        st = _State(pl.hold, pl.hold.x, v0[first], pl.hold.flag)
    else:
        st = _State(full, full.x, v0, full.flag)
    if p.contact_friction is None:
        st.flag[st.flag >= SLIP] = CONTACT  # friction states (a restart) as sticking contact
    control: Control = p.control
    ctrl = control.pack()
    hub = np.zeros(K.H_SIZE)
    hub[K.H_OMEGA] = p.omega_0
    hub[K.H_OMEGA_PREV] = p.omega_0
    hub[K.H_J] = full.hub_inertia
    hub[K.H_OMEGA0] = p.omega_0
    beta = 0.0
    if p.damping > 0.0:
        beta = 2.0 * p.damping / full.omega_max()

    _half_step_start(st, hub, control, pl.dt, beta)

    n = p.samples
    names = list(SERIES_UNITS)
    S = {k: np.full(n, np.nan) for k in names}
    alpha_arms = np.full(len(full.chains), np.nan)  # each arm's alpha, kept continuous in time
    t_grid = output_grid(p.t_end, n)
    snap_idx = (
        np.unique(np.round(np.linspace(0, n - 1, p.snapshots)).astype(int))
        if p.snapshots > 0
        else np.zeros(0, dtype=int)
    )
    snap_times: list[float] = []
    snap_pos: list[np.ndarray] = []
    snap_flags: list[np.ndarray] = []  # contact state of each node (docs/fe.md, "Snapshots")
    snap_tension: list[np.ndarray] = []  # elastic tension of each element [N]
    warnings = list(p.warnings)
    H_arm = full.arm_material

    def full_state() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        ve = 1.5 * st.v - 0.5 * st.vprev
        if held and st.model is not full:
            m = pl.node_map
            assert m is not None
            xf = st.x[m]
            xf[:, 2] += full.x[:, 2]
            return xf, ve[m], st.flag[m]
        return st.x, ve, st.flag

    E0 = math.nan
    L0 = math.nan
    strain = {"strain_max": 0.0, "t_strain_max": 0.0}

    def sample(k: int) -> str | None:
        nonlocal E0, L0
        d = st.diagnostics(hub, pl.dt)
        if st.tension.size:
            eps = float(np.max(st.tension * st.strain_per_tension))
            if eps > strain["strain_max"]:
                strain["strain_max"] = eps
                strain["t_strain_max"] = float(t_grid[k])
        x, ve, flag = full_state()
        if not (np.isfinite(d).all() and np.isfinite(x).all()):
            return f"instability at t = {t_grid[k]:.6g} s: non-finite node positions or velocities"
        L, alpha = measure_arms(full, x, flag, float(hub[K.H_THETA]), alpha_arms)
        hub[K.H_ARM_LENGTH] = L
        wc, rc = _corner_stats(full, x, ve)
        om = float(d[K.D_OMEGA])
        if control.law == "spin_up":
            M = float(hub[K.H_TORQUE])
        else:
            M = control.torque_at(float(t_grid[k]), om, bool(hub[K.H_SWITCHED]), L)
        if k == 0:
            M = M if control.law != "spin_up" else 0.0
        E = float(d[K.D_KINETIC] + d[K.D_STRAIN])
        Lz = float(d[K.D_ANGMOM])
        if k == 0:
            E0 = E
            L0 = Lz
        D = dissipated(hub)
        S["t"][k] = t_grid[k]
        S["arm_length"][k] = L
        S["alpha"][k] = alpha
        S["omega_hub"][k] = om
        S["omega_corner"][k] = wc
        S["torque"][k] = M
        S["tension"][k] = d[K.D_HUB_TENSION] / full.n_arms
        S["power_hub"][k] = abs(M * om)
        S["energy_hub"][k] = hub[K.H_WORK_ABS]
        S["angular_momentum"][k] = d[K.D_ANGMOM]
        S["kinetic_energy"][k] = d[K.D_KINETIC]
        S["strain_energy"][k] = d[K.D_STRAIN]
        S["energy_dissipated"][k] = D
        S["energy_balance"][k] = _ratio(E + D - E0 - hub[K.H_WORK], E0 + hub[K.H_WORK_ABS])
        S["momentum_balance"][k] = _ratio(
            Lz - L0 - hub[K.H_IMPULSE], abs(L0) + hub[K.H_IMPULSE_ABS]
        )
        S["taut_fraction"][k] = d[K.D_TAUT] / max(d[K.D_COUNTED], 1.0)
        S["corner_radius"][k] = rc
        S["hub_angle"][k] = hub[K.H_THETA]
        S["attached_nodes"][k] = np.count_nonzero(flag)  # full-model nodes, held or not
        if k in snap_set:
            snap_times.append(float(t_grid[k]))
            snap_pos.append(x.astype(np.float32))
            snap_flags.append(flag.astype(np.int8))
            snap_tension.append(full.elastic_tension(x).astype(np.float32))
        if E > ENERGY_BLOWUP * (E0 + hub[K.H_WORK_ABS]) + 1e-9:
            return (
                f"instability at t = {t_grid[k]:.6g} s: the energy {E:.6g} J exceeds "
                f"{ENERGY_BLOWUP:g} x (initial energy + torque work) = "
                f"{ENERGY_BLOWUP * (E0 + hub[K.H_WORK_ABS]):.6g} J"
            )
        return None

    snap_set = set(int(i) for i in snap_idx)
    kernel = _Kernel(kernel_threads(p.threads, beta))
    status = "succeeded"
    message = "The run reached t_end."
    last = 0
    err = sample(0)
    step = 0
    chunk = CHUNK_STEPS
    if control.uses_arm_length:  # scheduled, or a table on L: L refreshed at this cadence
        chunk = max(1, min(chunk, int(SCHEDULED_CHECK / pl.dt)))
    wall_last = time.perf_counter()
    kernel_time = 0.0
    if err is not None:
        status, message = "failed", err
    else:
        for k in range(1, n):
            target = k * pl.substeps
            while step < target:
                nsteps = min(target - step, chunk)
                if held and pl.release_step is not None and step < pl.release_step:
                    nsteps = min(nsteps, pl.release_step - step)
                tk = time.perf_counter()
                done = kernel.advance(
                    st,
                    *st.kernel_arrays(),
                    beta,
                    st.force,
                    hub,
                    ctrl,
                    pl.dt,
                    nsteps,
                    full.hub_radius,
                    p.hold_factor,
                    p.mass_damping,
                    p.friction_coefficient,
                    step * pl.dt,
                    st.fdprev,
                    st.fric,
                )
                kernel_time += time.perf_counter() - tk
                step += int(done)
                if done < nsteps or not math.isfinite(hub[K.H_OMEGA]):
                    err = f"instability at t = {step * pl.dt:.6g} s: the hub rate became non-finite"
                    break
                if held and pl.release_step is not None and step == pl.release_step:
                    st = _release(pl, st)
                    held = False
                    if p.release_control is not None:
                        control = p.release_control
                        ctrl = control.pack()
                if control.uses_arm_length and hub[K.H_SWITCHED] == 0.0:
                    x, _, flag = full_state()
                    L, _ = measure_arms(full, x, flag, float(hub[K.H_THETA]))
                    hub[K.H_ARM_LENGTH] = L
                    frac = control.until_fraction or 1.0
                    if control.law == "scheduled" and L >= frac * H_arm:
                        hub[K.H_SWITCHED] = 1.0
                if cancel is not None and cancel():
                    status, message = "cancelled", f"Cancelled at t = {step * pl.dt:.6g} s."
                    break
            if err is not None or status == "cancelled":
                if err is not None:
                    status, message = "failed", err
                break
            err = sample(k)
            last = k
            if err is not None:
                status, message = "failed", err
                break
            now = time.perf_counter()
            if progress is not None and (now - wall_last > 0.2 or k == n - 1):
                wall_last = now
                progress(k / (n - 1), f"t = {t_grid[k]:.1f} s of {p.t_end:g} s")
    wall = time.perf_counter() - wall0
    keep = last + 1
    series = {name: arr[:keep].copy() for name, arr in S.items()}
    summary = _summary(pl, series, hub, wall, kernel_time, step)
    summary.update(strain)
    warnings.extend(_warnings(pl, series, summary, status))
    if status != "succeeded":
        message += f" Series kept up to t = {series['t'][-1]:.6g} s."
    if progress is not None and status == "succeeded":
        progress(1.0, "done")
    xf, vf, ff = full_state()
    final_state = {
        "x": np.array(xf, dtype=float),
        "v": np.array(vf, dtype=float),
        "flag": np.array(ff, dtype=np.int8),
        "omega": float(hub[K.H_OMEGA]),
        "theta": float(hub[K.H_THETA]),
    }
    P, E = full.n_nodes, full.n_elements
    snaps = Snapshots(
        np.array(snap_times),
        np.stack(snap_pos) if snap_pos else np.zeros((0, P, 3), dtype=np.float32),
        flags=np.stack(snap_flags) if snap_flags else np.zeros((0, P), dtype=np.int8),
        tension=np.stack(snap_tension) if snap_tension else np.zeros((0, E), dtype=np.float32),
        rest_positions=(
            full.rest_positions if full.rest_positions is not None else np.zeros((0, 3))
        ),
        rest_length=full.rest_length.copy(),
        axial_stiffness=full.ea.copy(),
    )
    return FEResult(
        status=Status(status),
        # every way this loop fails is an instability of the explicit scheme (the messages
        # say which sign of it: non-finite motion, a non-finite hub rate, an energy blow-up)
        failure="instability" if status == Status.FAILED else None,
        message=message,
        series=series,
        summary=summary,
        warnings=warnings,
        snapshots=snaps,
        elements=full.elements.copy(),
        inputs=p.as_dict(),
        final_state=final_state,
    )


def kernel_threads(threads: int, beta: float) -> int:
    """Threads the run's kernel uses: ``threads`` for a damped run, 1 (the serial kernel)
    undamped, whose slack/taut switch correction stays serial (docs/fe.md, "Threads")."""
    return threads if beta > 0.0 else 1


class _Kernel:
    """The step kernel of a run: :func:`~spinweb.core.fe.kernels.advance_jit` on one thread,
    :class:`~spinweb.core.fe.parallel.ParallelStepper` on several (one per state: the held
    model of a two-step run has its own nodes)."""

    def __init__(self, threads: int) -> None:
        self.threads = threads
        self._stepper: Any = None
        self._state: _State | None = None

    def advance(self, st: _State, *args: Any) -> int:
        if self.threads <= 1:
            return int(K.advance_jit(*args))
        if self._state is not st:
            from .parallel import ParallelStepper

            self._stepper = ParallelStepper(st.elem, st.x.shape[0], self.threads)
            self._state = st
        return int(self._stepper.advance(*args))


def _half_step_start(st: _State, hub: np.ndarray, control: Control, dt: float, beta: float) -> None:
    """Shift the initial velocities to ``t = -dt/2`` (``v - dt/2 a``) so the start is second
    order; the hub rate too, with the rigid body's inertia and the torque at ``t = 0``."""
    scratch = np.zeros_like(st.fdprev)  # the damping forces at t = 0 are not a step's
    K.cable_forces_jit(
        st.x, st.v, st.elem, st.l0, st.kel, st.ez, st.use_ez, beta, st.force, scratch, dt
    )
    free = st.flag == FREE
    st.v[free] -= 0.5 * dt * st.force[free] * st.inv_mass[free, None]
    att = np.isin(st.flag, (CONTACT, TIED, GRIP))  # moving with the hub; SLIP keeps its own
    xa = st.x[att]
    J = float(hub[K.H_J] + np.sum(st.mass[att] * (xa[:, 0] ** 2 + xa[:, 1] ** 2)))
    tau = float(np.sum(xa[:, 0] * st.force[att, 1] - xa[:, 1] * st.force[att, 0]))
    w0 = float(hub[K.H_OMEGA])
    M = 0.0 if control.law == "spin_up" else control.torque_at(0.0, w0, False)
    if control.law != "spin_up":
        wh = w0 - 0.5 * dt * (M + tau) / J
        hub[K.H_OMEGA] = wh
        hub[K.H_OMEGA_PREV] = wh
        st.v[att, 0] = -wh * st.x[att, 1]
        st.v[att, 1] = wh * st.x[att, 0]
    st.vprev[:] = st.v
    st.force[:] = 0.0


def _release(pl: Plan, st: _State) -> _State:
    """End of the hold: every node takes its group's state; the web is free."""
    m = pl.node_map
    assert m is not None
    full = pl.model
    flag = st.flag[m].copy()
    flag[flag == 2] = 1  # held on the hub with a tied node: now in contact ...
    flag[full.flag == 2] = 2  # ... except the nodes tied for good
    x = st.x[m]
    x[:, 2] += full.x[:, 2]
    new = _State(full, x, st.v[m], flag)
    new.vprev = st.vprev[m].copy()
    return new


def _first_time(t: np.ndarray, mask: np.ndarray) -> float | None:
    idx = np.flatnonzero(mask)
    return float(t[idx[0]]) if idx.size else None


def _summary(
    pl: Plan,
    s: dict[str, np.ndarray],
    hub: np.ndarray,
    wall: float,
    kernel_time: float,
    steps: int,
) -> dict[str, Any]:
    p = pl.params
    m = pl.model
    t = s["t"]
    H = m.arm_material
    L = s["arm_length"]
    w = s["omega_hub"]
    R_dep = (
        p.system.web_side / math.sqrt(2.0)
        if p.deployment != "arms"
        else p.system.hub_radius + p.system.H
    )
    Lz = s["angular_momentum"]
    ne = m.n_elements
    summary: dict[str, Any] = {
        "t_deployed": _first_time(t, L >= DEPLOYED_FRACTION * H),
        "deployed_fraction": DEPLOYED_FRACTION,
        "arm_material": H,
        # the FE arm's full length H_fe [m]: S/2 less the web tied to the hub (45 m of the
        # paper's 50 m at w = 2.5 m); t_deployed is its first L >= deployed_fraction H_fe
        "arm_length_full": H,
        "omega_hub_min": float(np.min(w)) if w.size else None,
        "t_omega_hub_min": float(t[int(np.argmin(w))]) if w.size else None,
        "omega_hub_final": float(w[-1]) if w.size else None,
        "torque_peak": float(np.max(np.abs(s["torque"]))) if t.size else None,
        "power_hub_peak": float(np.max(s["power_hub"])) if t.size else None,
        "energy_hub": float(hub[K.H_WORK_ABS]),
        "work_torque": float(hub[K.H_WORK]),
        "hub_reversed": bool((w < 0.0).any()),
        "t_hub_reversal": _first_time(t, w < 0.0),
        "corner_radius_final": float(s["corner_radius"][-1]) if t.size else None,
        "corner_radius_deployed": R_dep,
        "corner_radius_max": float(np.max(s["corner_radius"])) if t.size else None,
        "taut_fraction_final": float(s["taut_fraction"][-1]) if t.size else None,
        "arm_length_final": float(L[-1]) if t.size else None,
        "alpha_final": float(s["alpha"][-1]) if t.size else None,
        "angular_momentum_initial": float(Lz[0]) if t.size else None,
        "angular_momentum_final": float(Lz[-1]) if t.size else None,
        "kinetic_energy_initial": float(s["kinetic_energy"][0]) if t.size else None,
        "energy_dissipated_final": float(s["energy_dissipated"][-1]) if t.size else None,
        "energy_dissipated_damping": float(hub[K.H_DISS_DAMPING]),
        "energy_dissipated_mass_damping": float(hub[K.H_DISS_MASS]),
        "energy_dissipated_friction": float(hub[K.H_DISS_FRICTION]),
        "energy_dissipated_capture": float(hub[K.H_DISS_CAPTURE]),
        **_balance("energy_balance", t, s["energy_balance"]),
        "energy_balance_scale": float(s["kinetic_energy"][0] + s["strain_energy"][0])
        + float(hub[K.H_WORK_ABS])
        if t.size
        else None,
        **_balance("momentum_balance", t, s["momentum_balance"]),
        "momentum_balance_scale": abs(float(Lz[0])) + float(hub[K.H_IMPULSE_ABS])
        if t.size
        else None,
        "impulse_torque": float(hub[K.H_IMPULSE]),
        "deployed": bool(
            t.size
            and p.deployment != "arms"
            and s["corner_radius"][-1] >= DEPLOYED_FRACTION * R_dep
            and s["taut_fraction"][-1] >= 0.9
        )
        if p.deployment != "arms"
        else bool(t.size and L[-1] >= DEPLOYED_FRACTION * H),
        **_wound_back(t, L >= DEPLOYED_FRACTION * H, s["attached_nodes"]),
        "captures": int(hub[K.H_CAPTURES]),
        "releases": int(hub[K.H_RELEASES]),
        "nodes": m.n_nodes,
        "elements": ne,
        "time_step": pl.dt,
        "stable_time_step": pl.dt_stable,
        "cfl": p.cfl,
        "stiffness_scale": p.stiffness_scale,
        "threads": p.threads,
        "steps": steps,
        "release_step": pl.release_step,
        "tie_ring": m.info.get("tie_ring"),
        "cross_section": m.info.get("cross_section"),
        "initial_free_length": m.info.get("initial_free_length"),
        "wall_time": wall,
        "kernel_time": kernel_time,
        "ns_per_element_step": kernel_time / max(1, steps * ne) * 1e9,
    }
    return summary


def _balance(name: str, t: np.ndarray, b: np.ndarray) -> dict[str, Any]:
    """``NAME_max`` (the largest ``|b|``) and ``t_NAME_max`` (its time) of a balance series."""
    ok = np.isfinite(b)
    if not ok.any():
        return {f"{name}_max": None, f"t_{name}_max": None}
    i = int(np.argmax(np.where(ok, np.abs(b), -1.0)))
    return {f"{name}_max": float(abs(b[i])), f"t_{name}_max": float(t[i])}


def _wound_back(t: np.ndarray, deployed: np.ndarray, attached: np.ndarray) -> dict[str, Any]:
    """Nodes the hub winds back onto itself after the arms first reach ``DEPLOYED_FRACTION``:
    the largest rise of ``attached_nodes`` over its least value since that time, and when."""
    if not deployed.any():
        return {"nodes_wound_back": 0, "t_nodes_wound_back": None}
    i0 = int(np.argmax(deployed))
    rise = attached[i0:] - np.minimum.accumulate(attached[i0:])
    k = int(np.argmax(rise))
    n = int(max(rise[k], 0.0))
    return {"nodes_wound_back": n, "t_nodes_wound_back": float(t[i0 + k]) if n > 0 else None}


def _warnings(
    pl: Plan, s: dict[str, np.ndarray], summary: dict[str, Any], status: str
) -> list[str]:
    out: list[str] = []
    if summary["hub_reversed"]:
        out.append(f"hub reversal: omega_h changes sign at t = {summary['t_hub_reversal']:.4g} s")
    out.extend(_balance_warnings(pl, s, summary))
    if summary.get("strain_max", 0.0) > STRAIN_WARNING:
        out.append(
            f"large strain: a cable reaches {summary['strain_max']:.3g} at "
            f"t = {summary['t_strain_max']:.4g} s, above {STRAIN_WARNING:.0%}"
            + (
                f" (stiffness_scale = {pl.params.stiffness_scale:g}: the reduced stiffness "
                "lengthens the web; use a larger stiffness_scale, docs/fe.md, "
                '"Reduced stiffness")'
                if pl.params.stiffness_scale < 1.0
                else ""
            )
        )
    ring = 8 * int(summary["tie_ring"] or 1)
    if pl.params.deployment != "arms" and summary["nodes_wound_back"] > ring:
        out.append(
            f"the hub wound {summary['nodes_wound_back']} nodes of the web back onto itself "
            f"after the arms were out (by t = {summary['t_nodes_wound_back']:.4g} s; the hub "
            "runs ahead of a slack web)"
        )
    if status == "succeeded" and pl.params.deployment != "arms" and not summary["deployed"]:
        out.append(
            "not deployed: at t_end the corners are at "
            f"{summary['corner_radius_final']:.4g} m of {summary['corner_radius_deployed']:.4g} m "
            f"and {summary['taut_fraction_final']:.1%} of the cables are taut"
        )
    return out


# Chatter (docs/fe.md, "Chatter"): the least cable damping that takes the slack/taut switches'
# energy gain out of a damped run, and the step that keeps it below BALANCE_WARNING without
# damping (the uncontrolled arms at cfl 0.4: 3e-5 in 30 s)
CHATTER_DAMPING = 0.05
CHATTER_CFL = 0.4


def chatter_cause(damping: float, gain: bool = True) -> str:
    """The cause and the remedy of an energy balance beyond ``BALANCE_WARNING`` that comes from
    the slack/taut switches (docs/fe.md, "Chatter"): a gain at ``damping`` below
    ``CHATTER_DAMPING`` (the chatter), or (``gain`` false) a loss of an undamped run."""
    impact = (
        "a switch within a time step is an impact that the explicit (central-difference) step "
        "gets wrong"
    )
    if damping == 0.0:
        where = (
            'the undamped step\'s switch correction (docs/fe.md, "Chatter") leaves a small '
            "residual per switch, which adds up over millions of switches"
        )
    else:
        where = (
            f"the damping {damping:g} is too light to take it out (the switch correction is "
            "for undamped runs, damping 0)"
        )
    if not gain:
        return (
            f"the scheme loses energy at the cables' switches between slack and taut: {impact}, "
            f"and {where}; set cfl <= {CHATTER_CFL:g} (the uncontrolled arms over 150 s: "
            "-2.3 % at cfl 0.8, -0.4 % at 0.4)"
        )
    return (
        f"the cables chatter between slack and taut: {impact}, with a net energy gain, and "
        f"{where}; set damping >= {CHATTER_DAMPING:g} (the default is {DEFAULT_DAMPING:g}) or "
        f"cfl <= {CHATTER_CFL:g}"
    )


def _balance_warnings(pl: Plan, s: dict[str, np.ndarray], summary: dict[str, Any]) -> list[str]:
    """Warnings for an energy or angular-momentum balance beyond ``BALANCE_WARNING``."""
    out: list[str] = []
    t = s["t"]
    eb = s["energy_balance"]
    over = np.flatnonzero(np.abs(np.nan_to_num(eb)) > BALANCE_WARNING)
    if over.size:
        i = int(np.argmax(np.abs(np.nan_to_num(eb))))
        gain = eb[i] > 0.0
        scale = float(s["kinetic_energy"][0] + s["strain_energy"][0] + s["energy_hub"][i])
        text = (
            f"numerical error: the energy balance (K + U + D - E0 - W) exceeds "
            f"{BALANCE_WARNING:.0%} of its scale (initial energy + integral of |M w| dt) from "
            f"t = {t[over[0]]:.4g} s, up to {eb[i]:+.2%} of {scale:.4g} J at t = {t[i]:.4g} s"
        )
        if gain and pl.params.damping < CHATTER_DAMPING:
            text += ": " + chatter_cause(pl.params.damping)
        elif pl.params.damping == 0.0:
            text += ": " + chatter_cause(0.0, gain=False)
        elif gain:
            text += ": the scheme gains energy; try a smaller cfl or more damping"
        else:
            text += (
                ": the scheme loses energy beyond the modelled dissipation, at the cables' "
                "switches between slack and taut (first order in the time step: a smaller cfl "
                "reduces it, 0.4 by about 3x)"
            )
        out.append(text)
    mb = s["momentum_balance"]
    overm = np.flatnonzero(np.abs(np.nan_to_num(mb)) > BALANCE_WARNING)
    if overm.size:
        i = int(np.argmax(np.abs(np.nan_to_num(mb))))
        out.append(
            f"numerical error: the angular momentum balance (L - L0 - integral of M dt) "
            f"exceeds {BALANCE_WARNING:.0%} of its scale (|L0| + integral of |M| dt) from "
            f"t = {t[overm[0]]:.4g} s, up to {mb[i]:+.2%} at t = {t[i]:.4g} s (the scheme keeps "
            "L exactly: a non-finite state or a defect)"
        )
    return out
