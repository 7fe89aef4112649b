"""Why undamped arms gain energy (chatter), and what the energy-consistent slack/taut switch
does about it (docs/fe.md, "Chatter").

    PYTHONPATH=backend .venv/bin/python tests/fe/make_fe_chatter_study.py

The arms-only model of the paper's system (uncontrolled from pi/10, 40 elements, Eq. 17
masses, undamped, sticking contact) gains energy steadily without stiffness damping. To find
out why, :func:`attributed_run_jit` repeats the kernel's step (the same compiled cable
forces and switch correction, then the contact, hub and update of
:func:`spinweb.core.fe.kernels.advance_jit`) and splits the change of the scheme's energy

    H^n = sum m v^{n-1/2} . v^{n+1/2} / 2 + J w^{n-1/2} w^{n+1/2} / 2 + U(x^n)

exactly into the per-element trapezoid errors ``T = dU - dd . (F^{n-1} + F^n) / 2`` (by the
element's slack/taut state at both ends of the step: slack->taut, taut->slack, taut->taut;
slack->slack is zero) and the residuals of the nodes whose update is not the free leapfrog
(the rigid body of hub and attached nodes, releases, captures). With ``correct=False`` it is
the scheme without the switch correction (the kernel before it).

Experiments: the attribution of the gain, the gain per switch against the switch's phase
within the step (and the same for one mass bouncing on a one-sided spring), the step size
(cfl), the number of elements, the start (coiled or straight), the mass distribution (point
mass, uniform, heavy tip), without and with the correction; then the corrected undamped runs
against the damped ones and the analytical model ("without the correction" there: a damping
of 1e-300, which takes the kernel's damped path). About 20 min on 2 shared cores; results
are cached in tests/artifacts/fe_chatter_study (delete it to recompute). Prints the tables
quoted in docs/fe.md and writes docs/img/fe_chatter.png when matplotlib is installed.
"""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "backend"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from fe_cases import DROOP, PI_10, paper_system, with_changes  # noqa: E402

from spinweb.core import analytical  # noqa: E402
from spinweb.core._numba import njit  # noqa: E402
from spinweb.core.control import Control  # noqa: E402
from spinweb.core.control_kernels import torque_terms_jit  # noqa: E402
from spinweb.core.fe import FEParams, run, solver  # noqa: E402
from spinweb.core.fe import kernels as K  # noqa: E402
from spinweb.core.fe.fold import arms_model, initial_velocity  # noqa: E402
from spinweb.core.fe.mesh import lumped_masses  # noqa: E402
from spinweb.core.system import System  # noqa: E402

IMG = ROOT / "docs" / "img"
CACHE = ROOT / "tests" / "artifacts" / "fe_chatter_study"
H_ARM = 50.0
NB = 20  # phase bins
# a stiffness damping too small to act (beta ~ 1e-302 s): the kernel's damped path, which has
# no switch correction, i.e. the undamped kernel as it was before the correction
NO_SWITCH = 1e-300

# energy categories of one step [J]
A_TOTAL, A_ENTRY, A_EXIT, A_TAUT, A_SLACK, A_BODY, A_RELEASE, A_CAPTURE, A_FREE = range(9)
N_CAT = 9
CAT_NAMES = ("total", "slack->taut", "taut->slack", "taut->taut", "slack->slack", "rigid body",
             "releases", "captures", "free nodes")  # fmt: skip
# counters
C_ENTRIES, C_EXITS, C_RELEASES, C_CAPTURES = range(4)

BASE: dict[str, Any] = {
    "system": paper_system(),
    "control": {"law": "none"},
    "simulation": {"t_end": 30.0, "omega_0": PI_10, "samples": 301},
    "deployment": "arms",
    "arm_elements": 40,  # the study's arm (the default is 80: a variant below)
    "damping": 0.0,
    "mass_damping": 0.0,
    "contact_friction": None,
    "snapshots": 0,
}


@njit(cache=True)
def attributed_run_jit(x, v, mass, inv_mass, flag, elem, l0, kel, cross, beta, hub, ctrl, dt,
                       nsteps, r_h, hold, every, ne_arm, correct):  # fmt: skip
    """``nsteps`` steps of the kernel (sticking contact, no mass damping) with the energy
    attribution. Returns per sample (every ``every`` steps) the cumulative categories and
    ``H``; the counters; per element position along the arm the switch energy; and per phase
    bin of the entering switch the energy of whole slack-taut-slack episodes and their count.
    """
    P = x.shape[0]
    E = elem.shape[0]
    ns = nsteps // every + 1
    cum = np.zeros((ns, N_CAT))
    Hs = np.zeros(ns)
    Ws = np.zeros(ns)  # sum |M w| dt, for the solver's instability limit
    work_abs = 0.0
    counts = np.zeros(4)
    per_elem = np.zeros(ne_arm)
    episodes = np.zeros((NB, 2))
    ep_sum = np.zeros(E)
    ep_bin = np.full(E, -1)
    active = np.zeros(E, dtype=np.int32)
    impulse = np.zeros(E)
    fapp = np.zeros(E)  # extra (correction) force per chord length of this step
    fdp = np.zeros(E)  # cable_forces_jit's damping state (unused: undamped)
    force = np.zeros((P, 3))
    Fprev = np.zeros((P, 3))
    xprev = x.copy()
    vpp = v.copy()
    vh = v.copy()
    xh = x.copy()
    sprev = np.zeros(E)
    fprev = np.zeros(E)
    Uprev = np.zeros(E)
    dprev = np.zeros((E, 3))
    upd_prev = np.zeros(P, dtype=np.int64)
    upd = np.zeros(P, dtype=np.int64)
    om = hub[K.H_OMEGA]
    omp = hub[K.H_OMEGA_PREV]
    J = hub[K.H_J]
    rh2 = r_h * r_h
    ez = np.zeros(1)
    acc = np.zeros(N_CAT)
    Mprev = 0.0
    H0 = 0.0
    k_s = 0
    for step in range(nsteps):
        t = step * dt
        fapp[:] = 0.0
        if correct:  # the undamped kernel's forces and switch correction
            n_act = K.switch_forces_jit(x, elem, l0, kel, ez, False, force, cross, active)
            if n_act > 0:
                K.switch_impulses_jit(x, v, flag, inv_mass, elem, l0, kel, ez, False, cross,
                                      active, n_act, force, dt, impulse)  # fmt: skip
                for k in range(n_act):
                    fapp[active[k]] = impulse[k]
        else:  # the forces alone (the kernel before the correction; the damped kernel)
            K.cable_forces_jit(x, v, elem, l0, kel, ez, False, beta, force, fdp, dt)
        Ucur = 0.0
        for e in range(E):
            a = elem[e, 0]
            b = elem[e, 1]
            dx = x[b, 0] - x[a, 0]
            dy = x[b, 1] - x[a, 1]
            dz = x[b, 2] - x[a, 2]
            l2 = dx * dx + dy * dy + dz * dz
            ln = math.sqrt(l2)
            s = ln - l0[e]
            f = 0.0
            U = 0.0
            if l2 > l0[e] * l0[e]:
                f = max(kel[e] * (1.0 - l0[e] / ln), 0.0)
                if beta > 0.0:
                    rate = (dx * (v[b, 0] - v[a, 0]) + dy * (v[b, 1] - v[a, 1])
                            + dz * (v[b, 2] - v[a, 2])) / ln  # fmt: skip
                    f = max(f + beta * kel[e] * rate / ln, 0.0)
                U = 0.5 * kel[e] * s * s
            f += fapp[e]
            Ucur += U
            if step > 0:
                T = (
                    U
                    - Uprev[e]
                    - 0.5
                    * (
                        (dx - dprev[e, 0]) * (fprev[e] * dprev[e, 0] + f * dx)
                        + (dy - dprev[e, 1]) * (fprev[e] * dprev[e, 1] + f * dy)
                        + (dz - dprev[e, 2]) * (fprev[e] * dprev[e, 2] + f * dz)
                    )
                )
                was = sprev[e] > 0.0
                now = s > 0.0
                if now and not was:
                    acc[A_ENTRY] += T
                    counts[C_ENTRIES] += 1
                    per_elem[e % ne_arm] += T
                    phi = sprev[e] / (sprev[e] - s)
                    ep_bin[e] = min(int(phi * NB), NB - 1)
                    ep_sum[e] = T
                elif was and not now:
                    acc[A_EXIT] += T
                    counts[C_EXITS] += 1
                    per_elem[e % ne_arm] += T
                    if ep_bin[e] >= 0:
                        episodes[ep_bin[e], 0] += ep_sum[e] + T
                        episodes[ep_bin[e], 1] += 1
                    ep_bin[e] = -1
                elif was:
                    acc[A_TAUT] += T
                    ep_sum[e] += T
                else:
                    acc[A_SLACK] += T
            sprev[e] = s
            fprev[e] = f
            Uprev[e] = U
            dprev[e, 0] = dx
            dprev[e, 1] = dy
            dprev[e, 2] = dz
        # lift-off and the rigid body's sums (as advance_jit)
        I_att = 0.0
        L_att = 0.0
        tau = 0.0
        om2 = om * om
        for i in range(P):
            xi = x[i, 0]
            yi = x[i, 1]
            if flag[i] == 1:
                r = math.sqrt(xi * xi + yi * yi)
                fr = (force[i, 0] * xi + force[i, 1] * yi) / r
                if fr > (hold - 1.0) * mass[i] * om2 * r + K.LIFT_OFF_NOISE:
                    flag[i] = 0
                    counts[C_RELEASES] += 1
            if flag[i] == 0:
                continue
            I_att += mass[i] * (xi * xi + yi * yi)
            L_att += mass[i] * (xi * v[i, 1] - yi * v[i, 0])
            tau += xi * force[i, 1] - yi * force[i, 0]
        rhs = J * om + L_att + dt * tau
        m_a, m_b = torque_terms_jit(ctrl, t, 0.0, False)
        cM = -0.5 * m_b
        M0 = m_a + 0.5 * m_b * om
        target = rhs + dt * M0
        w = om
        for _it in range(8):
            g = J * w + I_att * math.sin(w * dt) / dt + dt * cM * w - target
            gp = J + I_att * math.cos(w * dt) + dt * cM
            dw = g / gp
            w -= dw
            if abs(dw) <= 1e-15 * (abs(w) + 1e-300):
                break
        torque = M0 - cM * w
        if not math.isfinite(w):
            break
        work_abs += abs(torque * 0.5 * (om + w)) * dt
        c = math.cos(w * dt)
        sn = math.sin(w * dt)
        vh[:] = v  # v^{n-1/2}
        xh[:] = x  # x^n
        for i in range(P):
            if flag[i] == 0:
                upd[i] = 0
                im = dt * inv_mass[i]
                v[i, 0] += force[i, 0] * im
                v[i, 1] += force[i, 1] * im
                v[i, 2] += force[i, 2] * im
                x[i, 0] += dt * v[i, 0]
                x[i, 1] += dt * v[i, 1]
                x[i, 2] += dt * v[i, 2]
                r2 = x[i, 0] * x[i, 0] + x[i, 1] * x[i, 1]
                if r2 < rh2:
                    lz = x[i, 0] * v[i, 1] - x[i, 1] * v[i, 0]
                    sc = r_h / math.sqrt(r2)
                    x[i, 0] *= sc
                    x[i, 1] *= sc
                    wn = lz / rh2
                    v[i, 0] = -wn * x[i, 1]
                    v[i, 1] = wn * x[i, 0]
                    v[i, 2] = 0.0
                    flag[i] = 1
                    counts[C_CAPTURES] += 1
                    upd[i] = 2
            else:
                upd[i] = 1
                xo = x[i, 0]
                yo = x[i, 1]
                xn = c * xo - sn * yo
                yn = sn * xo + c * yo
                v[i, 0] = (xn - xo) / dt
                v[i, 1] = (yn - yo) / dt
                v[i, 2] = 0.0
                x[i, 0] = xn
                x[i, 1] = yn
        if step > 0:
            # nodes whose update over [x^{n-1}, x^n] is not the free leapfrog
            body = 0.5 * J * om * (w - omp) - 0.5 * dt * om * (Mprev + torque)
            for i in range(P):
                r_i = 0.5 * mass[i] * (
                    vh[i, 0] * (v[i, 0] - vpp[i, 0])
                    + vh[i, 1] * (v[i, 1] - vpp[i, 1])
                    + vh[i, 2] * (v[i, 2] - vpp[i, 2])
                ) - 0.5 * (
                    (xh[i, 0] - xprev[i, 0]) * (Fprev[i, 0] + force[i, 0])
                    + (xh[i, 1] - xprev[i, 1]) * (Fprev[i, 1] + force[i, 1])
                    + (xh[i, 2] - xprev[i, 2]) * (Fprev[i, 2] + force[i, 2])
                )
                if upd_prev[i] == 0 and upd[i] == 0:
                    acc[A_FREE] += r_i
                elif upd_prev[i] == 1 and upd[i] == 1:
                    body += r_i
                elif upd_prev[i] == 1 and upd[i] == 0:
                    acc[A_RELEASE] += r_i
                else:
                    acc[A_CAPTURE] += r_i
            acc[A_BODY] += body
        Hn = 0.5 * J * om * w + Ucur
        for i in range(P):
            Hn += 0.5 * mass[i] * (vh[i, 0] * v[i, 0] + vh[i, 1] * v[i, 1] + vh[i, 2] * v[i, 2])
        if step == 0:
            H0 = Hn
        acc[A_TOTAL] = Hn - H0
        if step % every == 0:
            cum[k_s, :] = acc
            Hs[k_s] = Hn
            Ws[k_s] = work_abs
            k_s += 1
            if not Hn <= 1.5 * (Hs[0] + work_abs):  # the solver's instability verdict: stop
                break
        for i in range(P):
            Fprev[i, 0] = force[i, 0]
            Fprev[i, 1] = force[i, 1]
            Fprev[i, 2] = force[i, 2]
            force[i, 0] = 0.0
            force[i, 1] = 0.0
            force[i, 2] = 0.0
            upd_prev[i] = upd[i]
        xprev[:] = xh
        vpp[:] = vh
        Mprev = torque
        omp = om
        om = w
    return cum[:k_s], Hs[:k_s], Ws[:k_s], counts, per_elem, episodes


def uniform_arms(p: FEParams):
    """The arms with the web's mass spread evenly along them (instead of Eq. 17)."""
    m = arms_model(p)
    n, ne, H = p.system.arms, p.arm_elements, p.system.H
    gamma = p.system.web_mass / (n * H)
    mass = lumped_masses(m.n_nodes, m.elements, np.full(n * ne, gamma * H / ne))
    mass[m.corners] += p.system.corner_mass
    return replace(m, mass=mass, ea=np.full(n * ne, p.youngs_modulus * gamma / p.density))


def request(changes: dict[str, Any]) -> dict[str, Any]:
    return with_changes(BASE, {k: v for k, v in changes.items() if k != "uniform"})


def attributed(changes: dict[str, Any], correct: bool) -> dict[str, Any]:
    """One attributed run of ``BASE`` with ``changes`` (cached)."""
    tag = json.dumps({**changes, "correct": correct}, sort_keys=True)
    f = CACHE / "attributed.json"
    store = json.loads(f.read_text()) if f.exists() else {}
    if tag in store:
        return store[tag]
    req = request(changes)
    p = FEParams.from_dict(req)
    model = uniform_arms(p) if changes.get("uniform") else None
    pl = solver.plan(p, model)
    m = pl.model
    st = solver._State(m, m.x, initial_velocity(m, p.omega_0), m.flag)
    hub = np.zeros(K.H_SIZE)
    hub[K.H_OMEGA] = hub[K.H_OMEGA_PREV] = hub[K.H_OMEGA0] = p.omega_0
    hub[K.H_J] = m.hub_inertia
    beta = 2.0 * p.damping / m.omega_max() if p.damping > 0.0 else 0.0
    solver._half_step_start(st, hub, p.control, pl.dt, beta)
    cross = np.zeros((4, st.elem.shape[0]))
    K.switch_state_jit(st.x, st.v, st.elem, st.l0, st.ez, False, pl.dt, cross)
    t0 = time.perf_counter()
    cum, Hs, Ws, counts, per_elem, episodes = attributed_run_jit(
        st.x, st.v, st.mass, st.inv_mass, st.flag, st.elem, st.l0, st.kel, cross, beta, hub,
        p.control.pack(), pl.dt, pl.steps, m.hub_radius, p.hold_factor, pl.substeps,
        p.arm_elements, correct,
    )  # fmt: skip
    t = np.arange(Hs.size) * pl.dt * pl.substeps
    # the energy balance (H - H0 - torque work, the sum of the categories) over H0
    ratio = 1.0 + cum[:, A_TOTAL + 1 :].sum(axis=1) / Hs[0]
    over = np.flatnonzero(~(Hs <= 1.5 * (Hs[0] + Ws)))  # the solver's instability limit
    k = int(over[0]) if over.size else Hs.size - 1
    out = {
        "t": t[: k + 1].tolist(),
        "E_ratio": ratio[: k + 1].tolist(),
        "t_fail": float(t[k]) if over.size else None,
        "categories": cum[k].tolist(),
        "counts": counts.tolist(),
        "per_elem": per_elem.tolist(),
        "episodes": episodes.tolist(),
        "dt": pl.dt,
        "wall": time.perf_counter() - t0,
    }
    store[tag] = out
    CACHE.mkdir(parents=True, exist_ok=True)
    f.write_text(json.dumps(store))
    return out


def e_at(res: dict[str, Any], t: float) -> float | None:
    """E/E0 at time t (None when the run had failed before)."""
    tt = np.asarray(res["t"])
    if res["t_fail"] is not None and t > res["t_fail"]:
        return None
    return float(np.asarray(res["E_ratio"])[int(np.argmin(np.abs(tt - t)))])


def fmt_e(x: float | None) -> str:
    return "failed" if x is None else f"{x:.4f}" if abs(x - 1.0) > 1e-4 else f"{x:.6f}"


def bounce(w_dt: float, phases: np.ndarray) -> np.ndarray:
    """Leapfrog of one mass bouncing on a one-sided spring (w = sqrt(k/m)): the kinetic energy
    after the bounce over the one before, for an arrival that crosses the spring's end at
    ``phase`` of a step."""
    out = []
    for ph in phases:
        x, v = -ph * w_dt, 1.0  # units: w = 1, dt = w_dt, incoming speed 1
        while True:
            v -= w_dt * max(x, 0.0)
            x += w_dt * v
            if x < 0.0 and v < 0.0:
                break
        out.append(v * v)
    return np.asarray(out)


def fe_cached(name: str, req: dict[str, Any], model=None) -> dict[str, Any]:
    """Series of an FE run (with the kernel as it is now), cached."""
    f = CACHE / f"run_{name}.json"
    if f.exists():
        return json.loads(f.read_text())
    r = run(req, model=model)
    s = {k: np.asarray(v).tolist() for k, v in r.series.items()}
    out = {"status": r.status, "message": r.message, "series": s, "summary": r.summary}
    CACHE.mkdir(parents=True, exist_ok=True)
    f.write_text(json.dumps(out, default=float))
    return out


def analytical_series(req: dict[str, Any], L0: float, model: str) -> dict[str, np.ndarray]:
    sim = req["simulation"]
    a = analytical.simulate(
        System(**{**req["system"], "arm_model": model}),
        Control(**req["control"]),
        sim["t_end"],
        omega_0=sim["omega_0"],
        initial_length=L0,
        samples=sim["samples"],
    )
    return {k: np.asarray(v) for k, v in a.series.items()}


VARIANTS: dict[str, tuple[str, dict[str, Any]]] = {
    "paper": ("paper system, coiled, 40 elements", {}),
    "deployed": ("straight deployed start", {"initial_state": "deployed"}),
    "n20": ("20 elements", {"arm_elements": 20}),
    "n80": ("80 elements (the default arm)", {"arm_elements": 80}),
    "n160": (
        "160 elements",
        {"arm_elements": 160, "simulation.t_end": 12.0, "simulation.samples": 121},
    ),
    "point": (
        "point mass (web 0.04 kg), 80 elements",
        {"system.web_mass": 0.04, "arm_elements": 80},
    ),
    "uniform": ("uniform mass along the arm", {"uniform": True}),
    "tip10": ("corner mass 10 kg", {"system.corner_mass": 10.0}),
    "droop": (
        "droop 126 N m / π/10, 60 s",
        {"control": dict(DROOP), "simulation.t_end": 60.0, "simulation.samples": 601},
    ),
}


def main() -> None:
    print("1. Attribution of the energy change, paper system, uncontrolled, undamped, cfl 0.8")
    old = attributed({}, correct=False)
    new = attributed({}, correct=True)
    print(f"   without the correction the run fails at {old['t_fail']} s; at that time [J]:")
    print("| source | without the correction | with it (30 s) |")
    print("| --- | --- | --- |")
    for i, name in enumerate(CAT_NAMES):
        print(f"| {name} | {old['categories'][i]:+.3f} | {new['categories'][i]:+.2e} |")
    c_old, c_new = old["counts"], new["counts"]
    print(f"| switches slack->taut | {c_old[C_ENTRIES]:.0f} | {c_new[C_ENTRIES]:.0f} |")
    print(f"| releases / captures | {c_old[C_RELEASES]:.0f} / {c_old[C_CAPTURES]:.0f} | "
          f"{c_new[C_RELEASES]:.0f} / {c_new[C_CAPTURES]:.0f} |")  # fmt: skip
    pe = np.asarray(old["per_elem"])
    q = np.array_split(pe, 4)
    quarters = [round(float(x.sum()), 1) for x in q]
    print(f"   switch energy by quarter of the arm (root to tip) [J]: {quarters}, "
          f"tip element {pe[-1]:.2f}")  # fmt: skip
    ep = np.asarray(old["episodes"])
    print("\n2. Energy of a slack-taut-slack episode against the entering switch's phase in its")
    print("   step (0: just after x^{n-1}, 1: just before x^n), without the correction")
    print("| phase bin | episodes | sum [J] | mean [mJ] |")
    print("| --- | --- | --- | --- |")
    for b in range(NB):
        if b % 2 == 0:
            n_ep = ep[b, 1] + ep[b + 1, 1]
            s_ep = ep[b, 0] + ep[b + 1, 0]
            print(f"| {b / NB:.1f}-{(b + 2) / NB:.1f} | {n_ep:.0f} | {s_ep:+.1f} | "
                  f"{1e3 * s_ep / max(n_ep, 1):+.2f} |")  # fmt: skip
    print("\n   one mass bouncing on a one-sided spring, leapfrog: KE after / before")
    phases = (np.arange(200) + 0.5) / 200
    print("| ω dt | mean over phase | min | max | phase 0.05 / 0.5 / 0.95 |")
    print("| --- | --- | --- | --- | --- |")
    for w_dt in (0.2, 0.4, 0.8, 1.13, 1.6):
        r = bounce(w_dt, phases)
        r3 = bounce(w_dt, np.array([0.05, 0.5, 0.95]))
        print(f"| {w_dt} | {r.mean():.5f} | {r.min():.3f} | {r.max():.3f} | "
              f"{r3[0]:.3f} / {r3[1]:.3f} / {r3[2]:.3f} |")  # fmt: skip

    print("\n3. Step size: energy balance (E - torque work) / E0 at 8 / 16 / 26 s, without the")
    print("   correction (failed: the solver's instability limit)")
    print("| cfl | paper system, coiled | straight deployed start |")
    print("| --- | --- | --- |")
    cfl_rows = {}
    for cfl in (0.2, 0.3, 0.4, 0.6, 0.8):
        row = []
        for start in ({}, {"initial_state": "deployed"}):
            r = attributed({**start, "cfl": cfl}, correct=False)
            row.append(" / ".join(fmt_e(e_at(r, t)) for t in (8.0, 16.0, 26.0)))
        cfl_rows[cfl] = row
        print(f"| {cfl} | {row[0]} | {row[1]} |")

    print("\n4. Variants at cfl 0.8: energy balance / E0 at 8 / 16 / 26 s (or near the end),")
    print("   without and with the correction")
    print("| variant | without | fails at | with the correction | max deviation with |")
    print("| --- | --- | --- | --- | --- |")
    for label, ch in VARIANTS.values():
        r0 = attributed(ch, correct=False)
        r1 = attributed(ch, correct=True)
        t_end = ch.get("simulation.t_end", 30.0)
        times = (8.0, 16.0, 26.0) if t_end >= 26.0 else (4.0, 8.0, t_end - 0.1)
        s0 = " / ".join(fmt_e(e_at(r0, t)) for t in times)
        s1 = " / ".join(fmt_e(e_at(r1, t)) for t in times)
        dev = float(np.max(np.abs(np.asarray(r1["E_ratio"]) - 1.0)))
        fail = f"{r0['t_fail']:.1f} s" if r0["t_fail"] is not None else "-"
        print(f"| {label} | {s0} | {fail} | {s1} | {dev:.1e} |")

    print("\n5. The corrected undamped runs against ζ = 0.05 and the analytical model")
    print("| case | run | status | max ΔL/H vs ζ 0.05 | max Δω_h/ω_0 vs ζ 0.05 | "
          "max ΔL/H vs lagrange | max Δω_h/ω_0 vs lagrange | hub reversal [s] | "
          "energy_balance_max |")  # fmt: skip
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    cases = {
        "point mass (0.04 kg), none, 40 s": {"system.web_mass": 0.04, "arm_elements": 80,
                                              "simulation.t_end": 40.0,
                                              "simulation.samples": 801},
        "122 kg, none, 25 s": {"simulation.t_end": 25.0, "simulation.samples": 251},
        "122 kg, droop 126 N m, 25 s": {"control": dict(DROOP), "simulation.t_end": 25.0,
                                         "simulation.samples": 251},
    }  # fmt: skip
    point: dict[str, Any] = {}
    for label, ch in cases.items():
        req = request(ch)
        tag = label.split(",")[0].replace(" ", "_").replace("(", "").replace(")", "")
        tag += "_" + ch.get("control", {"law": "none"})["law"]
        runs = {
            "ζ 0": fe_cached(tag + "_z0", req),
            # a damping too small to act takes the kernel's plain path: no switch correction
            "ζ 0, no correction": fe_cached(tag + "_plain", {**req, "damping": NO_SWITCH}),
            "ζ 0.05": fe_cached(tag + "_z005", {**req, "damping": 0.05}),
        }
        L0 = runs["ζ 0"]["summary"]["initial_free_length"]
        A = analytical_series(req, L0, "lagrange")
        ref = runs["ζ 0.05"]["series"]
        if not point:
            point = {"runs": runs, "analytical": A, "label": label}
        for name, r in runs.items():
            s = {k: np.asarray(v) for k, v in r["series"].items()}
            n = s["t"].size
            dl = np.max(np.abs(s["arm_length"] - np.asarray(ref["arm_length"])[:n])) / H_ARM
            dw = np.max(np.abs(s["omega_hub"] - np.asarray(ref["omega_hub"])[:n])) / PI_10
            al = np.max(np.abs(s["arm_length"] - A["arm_length"][:n])) / H_ARM
            aw = np.max(np.abs(s["omega_hub"] - A["omega_hub"][:n])) / PI_10
            rev = r["summary"]["t_hub_reversal"]
            rev_s = "-" if rev is None else f"{rev:.1f}"
            eb = r["summary"].get("energy_balance_max", float("nan"))
            print(f"| {label} | {name} | {r['status']} at {s['t'][-1]:.1f} s | {dl:.3f} | "
                  f"{dw:.3f} | {al:.3f} | {aw:.3f} | {rev_s} | {eb:.1e} |")  # fmt: skip

    plot(old, new, point)


def plot(old: dict[str, Any], new: dict[str, Any], point: dict[str, Any]) -> None:
    try:
        import matplotlib
    except ImportError:
        print("\nmatplotlib is not installed: no figure written")
        return
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(20, 4.2))
    for res, label in ((old, "without the correction"), (new, "with the correction")):
        axes[0].plot(res["t"], res["E_ratio"], label=label)
    for cfl in (0.4, 0.6):
        r = attributed({"cfl": cfl}, correct=False)
        axes[0].plot(r["t"], r["E_ratio"], lw=0.8, ls="--", label=f"without, cfl {cfl}")
    axes[0].set_xlabel("t [s]")
    axes[0].set_ylabel("E / E0")
    axes[0].legend(fontsize=8)
    axes[0].set_title("paper system, uncontrolled, undamped")
    ep = np.asarray(old["episodes"])
    centres = (np.arange(NB) + 0.5) / NB
    axes[1].bar(centres, 1e3 * ep[:, 0] / np.maximum(ep[:, 1], 1), width=0.9 / NB)
    axes[1].set_xlabel("phase of the slack→taut switch in its step")
    axes[1].set_ylabel("energy per episode [mJ]")
    axes[1].set_title("gain per slack-taut-slack episode")
    phases = (np.arange(200) + 0.5) / 200
    for w_dt in (0.4, 1.13, 1.6):
        axes[2].plot(phases, bounce(w_dt, phases) - 1.0, label=f"ω dt = {w_dt}")
    axes[2].axhline(0.0, color="k", lw=0.6)
    axes[2].set_xlabel("phase of the switch in its step")
    axes[2].set_ylabel("KE after / before - 1")
    axes[2].set_title("one mass on a one-sided spring, leapfrog")
    axes[2].legend(fontsize=8)
    A = point["analytical"]
    axes[3].plot(A["t"], A["arm_length"] / H_ARM, "k", lw=2.5, alpha=0.35, label="analytical L/H")
    axes[3].plot(A["t"], A["omega_hub"] / PI_10, "k--", lw=2.5, alpha=0.35, label="analytical ω/ω0")
    for name, color in (("ζ 0, no correction", "C3"), ("ζ 0", "C0")):
        s = {k: np.asarray(v) for k, v in point["runs"][name]["series"].items()}
        label = "without the correction" if "no" in name else "with the correction"
        if "no" in name:
            label += f" (fails at {s['t'][-1]:.1f} s)"
        axes[3].plot(s["t"], s["arm_length"] / H_ARM, color=color, label=f"FE L/H, {label}")
        axes[3].plot(
            s["t"], s["omega_hub"] / PI_10, color=color, ls="--", label=f"FE ω/ω0, {label}"
        )
    axes[3].set_xlabel("t [s]")
    axes[3].set_title("point-mass limit, undamped, vs analytical")
    axes[3].legend(fontsize=7)
    fig.tight_layout()
    IMG.mkdir(parents=True, exist_ok=True)
    fig.savefig(IMG / "fe_chatter.png", dpi=90)
    print(f"wrote {IMG / 'fe_chatter.png'}")


if __name__ == "__main__":
    main()
