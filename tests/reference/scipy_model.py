"""Independent reference implementation of the analytical 3-DOF model (docs/analytical.md).

Written apart from ``spinweb.core.analytical`` so that tests can check the compiled model
against it. Pure Python + SciPy: ``solve_ivp`` (DOP853 by default, tight tolerances) with a
terminal event at every phase change and restarts after it; the ``"lagrange"`` equations of
motion are derived with SymPy from the kinetic energies of docs/analytical.md and lambdified.
A system that names no ``arm_model`` gets ``"lagrange"``, as in ``spinweb.core.system``.

Symbols: ``r`` hub radius, ``H`` arm length, ``n`` arms, ``m_w`` web mass, ``m_c`` corner mass,
``s`` coiling sign (-1: trailing arms), ``phi`` coiling angle (coiled, ``L = H - r s phi``),
``psi`` the paper's varphi (free phase, L = H). ``omega`` is the hub rate, ``omega_a`` the arm
rate (``omega + dphi/dt`` or ``omega + dpsi/dt``).

Arm mass distribution (Eq. 17) on the deployed length L, ``gamma(l) = 2 m_w/(n H^2) (L - l)``:
mass ``A = a(L) = m_c + m_w L^2/(n H^2)``, first moment ``S1 = b(L) L``,
second moment ``I2 = c(L) L^2`` with ``c = m_c + m_w L^2/(6 n H^2)`` (all computed with SymPy).

Choices the design leaves open, made here:

* ``t_eval=None`` samples 1001 equally spaced times on ``[0, t_end]``.
* ``spin_up`` ignores ``omega_0``: the rate is ``omega_max * min(t / ramp_time, 1)``. When an arm
  hits the stowed stop under a prescribed rate the hub rate cannot jump; the arm just stops
  (the drive absorbs the impulse).
* While held, the reported tension is Eq. 27 with ``dphi/dt = 0`` and the held hub
  acceleration.
* A sample at a phase-change instant reports the state just before the change.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

HELD, COILED, FREE = 0, 1, 2
HALF_PI = 0.5 * math.pi


# --------------------------------------------------------------------------------------
# inputs
# --------------------------------------------------------------------------------------
def _as_dict(obj: Any) -> dict[str, Any]:
    if isinstance(obj, dict):
        return dict(obj)
    if hasattr(obj, "as_dict"):
        return dict(obj.as_dict())
    raise TypeError(f"expected a dict, got {type(obj).__name__}")


class _Params:
    def __init__(self, system: Any) -> None:
        sd = _as_dict(system)
        self.m_h = float(sd["hub_mass"])
        self.r = float(sd["hub_radius"])
        self.S = float(sd["web_side"])
        self.m_w = float(sd["web_mass"])
        self.m_c = float(sd["corner_mass"])
        self.n = int(sd.get("arms", 4))
        hl = sd.get("arm_length")
        self.H = float(hl) if hl is not None else 0.5 * self.S
        ji = sd.get("hub_inertia")
        self.J_h = float(ji) if ji is not None else 0.5 * self.m_h * self.r**2
        self.coiled_mass_on_hub = bool(sd.get("coiled_mass_on_hub", False))
        self.model = sd.get("arm_model", "lagrange") or "lagrange"
        if self.model not in ("paper", "lagrange"):
            raise ValueError(f"unknown arm_model {self.model!r}")
        self.J_tot = self.J_h + (self.m_w + self.n * self.m_c) * self.r**2

    # Eq. 22, 23 and the second moment
    def a(self, L: float) -> float:
        return self.m_c + self.m_w * L * L / (self.n * self.H**2)

    def b(self, L: float) -> float:
        return self.m_c + self.m_w * L * L / (3.0 * self.n * self.H**2)

    def I2(self, L: float) -> float:
        return L * L * (self.m_c + self.m_w * L * L / (6.0 * self.n * self.H**2))

    def J_coiled(self, L: float) -> float:
        """Hub inertia J_c of the coiled phase (hub + still-coiled web where counted)."""
        if self.model == "lagrange" or self.coiled_mass_on_hub:
            return self.J_h + self.m_w * (1.0 - L * L / self.H**2) * self.r**2
        return self.J_h

    def J_held(self, L0: float) -> float:
        if self.model == "lagrange":
            return self.J_tot + self.n * self.I2(L0)
        return self.J_coiled(L0) + self.n * self.a(L0) * (self.r**2 + L0**2)

    def args(self) -> tuple[float, ...]:
        return (self.J_h, self.n, self.r, self.H, self.m_c, self.m_w)


class _Law:
    def __init__(self, control: Any) -> None:
        cd = _as_dict(control)
        self.law = cd.get("law", "none") or "none"
        if self.law not in ("none", "droop", "spin_up", "scheduled"):
            raise ValueError(f"unknown control law {self.law!r}")
        self.torque_max = float(cd.get("torque_max") or 0.0)
        self.omega_max = float(cd.get("omega_max") or 0.0)
        off = cd.get("off_time")
        self.off_time = math.inf if off is None else float(off)
        self.ramp_time = float(cd.get("ramp_time") or 1.0)
        self.torque = float(cd.get("torque") or 0.0)
        self.until_fraction = float(cd.get("until_fraction") or 1.0)

    @property
    def prescribed(self) -> bool:
        return self.law == "spin_up"

    def breakpoints(self) -> list[float]:
        if self.law == "droop" and math.isfinite(self.off_time):
            return [self.off_time]
        if self.law == "spin_up":
            return [self.ramp_time]
        return []


# --------------------------------------------------------------------------------------
# Lagrange equations with SymPy
# --------------------------------------------------------------------------------------
@lru_cache(maxsize=1)
def lagrange_equations() -> dict[str, Any]:
    """Derive the ``"lagrange"`` equations of motion symbolically.

    Returns a dict with, per phase ("coiled", "free"), the mass matrix ``Mq`` and the
    right-hand side ``f`` of ``Mq @ [domega/dt, q''] = f + [M, 0]`` (q = phi or psi), as SymPy
    expressions and as lambdified functions of ``(w, x, qd, s, J_h, n, r, H, m_c, m_w)``
    with ``x = L`` (coiled; the coiled expressions are written in L, phi = s (H - L)/r) or
    ``x = psi`` (free).
    """
    t = sp.Symbol("t")
    l, Ls = sp.symbols("l L", positive=True)
    J_h, r, H, m_c, m_w, n = sp.symbols("J_h r H m_c m_w n", positive=True)
    s = sp.Symbol("s")  # +-1
    w, q, qd, wd, qdd = sp.symbols("w q qd wd qdd")
    th = sp.Function("theta")(t)
    qf = sp.Function("q")(t)

    gamma = 2 * m_w / (n * H**2) * (Ls - l)  # Eq. 17
    A = m_c + sp.integrate(gamma, (l, 0, Ls))
    S1 = m_c * Ls + sp.integrate(gamma * l, (l, 0, Ls))
    I2 = m_c * Ls**2 + sp.integrate(gamma * l**2, (l, 0, Ls))
    J_tot = J_h + (m_w + n * m_c) * r**2

    def derive(T: sp.Expr) -> tuple[sp.Matrix, sp.Matrix]:
        eqs = []
        for coord in (th, qf):
            e = sp.diff(sp.diff(T, sp.diff(coord, t)), t) - sp.diff(T, coord)
            eqs.append(e)
        rep = {
            sp.diff(th, t, 2): wd,
            sp.diff(qf, t, 2): qdd,
        }
        rep2 = {sp.diff(th, t): w, sp.diff(qf, t): qd}
        out = []
        for e in eqs:
            e = e.subs(rep).subs(rep2).subs(qf, q)
            out.append(sp.expand(e))
        Mq, b = sp.linear_eq_to_matrix(out, [wd, qdd])  # Mq x = b  (EOM with Q = 0)
        # with generalized forces Q = (M, 0): Mq x = b + Q
        return Mq, b

    def in_terms_of_L(e: sp.Expr) -> sp.Expr:
        # coiled: write phi = s (H - L)/r (s = +-1) so that nothing cancels for L << H
        e = sp.expand(e.subs(q, s * (H - Ls) / r))
        for k in range(8, 1, -1):
            e = e.subs(s**k, s ** (k % 2))
        return sp.factor(sp.expand(e))

    # coiled: L = H - r s phi
    L_c = H - r * s * qf
    T_c = (
        sp.Rational(1, 2) * J_tot * sp.diff(th, t) ** 2
        + sp.Rational(1, 2) * n * I2.subs(Ls, L_c) * (sp.diff(th, t) + sp.diff(qf, t)) ** 2
    )
    Mq_c, f_c = derive(T_c)
    Mq_c, f_c = Mq_c.applyfunc(in_terms_of_L), f_c.applyfunc(in_terms_of_L)

    # free: L = H
    wa = sp.diff(th, t) + sp.diff(qf, t)
    Af, S1f, I2f = (x.subs(Ls, H) for x in (A, S1, I2))
    T_f = sp.Rational(1, 2) * J_h * sp.diff(th, t) ** 2 + sp.Rational(1, 2) * n * (
        Af * r**2 * sp.diff(th, t) ** 2
        + I2f * wa**2
        + 2 * r * S1f * sp.diff(th, t) * wa * sp.cos(qf)
    )
    Mq_f, f_f = derive(T_f)

    # x is the arm length L (coiled) or the angle psi (free)
    args_c = (w, Ls, qd, s, J_h, n, r, H, m_c, m_w)
    args_f = (w, q, qd, s, J_h, n, r, H, m_c, m_w)
    res: dict[str, Any] = {
        "symbols": {"A": sp.factor(A), "S1": sp.factor(S1), "I2": sp.factor(I2)},
        "coiled": {"Mq": Mq_c, "f": f_c},
        "free": {"Mq": Mq_f, "f": f_f},
    }
    for ph, args in (("coiled", args_c), ("free", args_f)):
        res[ph]["Mq_fn"] = sp.lambdify(args, res[ph]["Mq"].tolist(), modules="math")
        res[ph]["f_fn"] = sp.lambdify(args, res[ph]["f"].tolist(), modules="math")
    return res


# --------------------------------------------------------------------------------------
# the model
# --------------------------------------------------------------------------------------
class _Model:
    def __init__(self, p: _Params, law: _Law, L0: float) -> None:
        self.p = p
        self.law = law
        self.L0 = L0
        self.lag = lagrange_equations() if p.model == "lagrange" else None

    # ---- control -------------------------------------------------------------------
    def torque(self, w: float, mode: dict[str, bool]) -> float:
        lw = self.law
        if lw.law == "droop":
            return lw.torque_max * (1.0 - w / lw.omega_max) if mode["on"] else 0.0
        if lw.law == "scheduled":
            return lw.torque if mode["on"] else 0.0
        return 0.0

    def prescribed(self, t: float, mode: dict[str, bool]) -> tuple[float, float]:
        lw = self.law
        if mode["ramp"]:
            return lw.omega_max * t / lw.ramp_time, lw.omega_max / lw.ramp_time
        return lw.omega_max, 0.0

    # ---- equations: rows @ [domega, qdd, N, M] = rhs --------------------------------
    def rows(self, phase: int, s: float, w: float, q: float, qd: float):
        p = self.p
        r, n = p.r, p.n
        if phase == COILED:
            L = p.H - r * s * q
            a, b = p.a(L), p.b(L)
            wa = w + qd
            tension = ([s * a * r, 0.0, 1.0, 0.0], b * L * wa * wa)  # Eq. 27
            if self.lag is None:
                J = p.J_coiled(L)
                R = np.array(
                    [
                        [J, 0.0, -s * n * r, -1.0],  # Eq. 26
                        tension[0],
                        [b * L, b * L, 0.0, 0.0],  # Eq. 28
                    ]
                )
                rhs = np.array([0.0, tension[1], -s * a * r * (w * w - qd * qd)])
                return R, rhs
            key = "coiled"
        else:
            L = p.H
            a, b = p.a(L), p.b(L)
            wa = w + qd
            sn, cs = math.sin(q), math.cos(q)
            # Eq. 20 with dL/dt = 0
            tension = ([a * r * sn, 0.0, 1.0, 0.0], a * r * w * w * cs + b * L * wa * wa)
            if self.lag is None:
                R = np.array(
                    [
                        [p.J_h, 0.0, -n * r * sn, -1.0],  # Eq. 10
                        tension[0],
                        [a * r * cs + b * L, b * L, 0.0, 0.0],  # Eq. 21
                    ]
                )
                rhs = np.array([0.0, tension[1], -a * r * w * w * sn])
                return R, rhs
            key = "free"
        x = L if phase == COILED else q
        args = (w, x, qd, s, *p.args())
        Mq = self.lag[key]["Mq_fn"](*args)
        f = self.lag[key]["f_fn"](*args)
        R = np.array(
            [
                [Mq[0][0], Mq[0][1], 0.0, -1.0],
                [Mq[1][0], Mq[1][1], 0.0, 0.0],
                tension[0],
            ],
            dtype=float,
        )
        rhs = np.array([f[0][0], f[1][0], tension[1]], dtype=float)
        return R, rhs

    def accel(self, phase, s, t, w, q, qd, mode):
        """(w, domega, qdd, N, M) for the coiled or free phase."""
        if self.law.prescribed:
            w, wd = self.prescribed(t, mode)
            R, rhs = self.rows(phase, s, w, q, qd)
            x = np.linalg.solve(R[:, 1:], rhs - R[:, 0] * wd)
            return w, wd, x[0], x[1], x[2]
        R, rhs = self.rows(phase, s, w, q, qd)
        M = self.torque(w, mode)
        x = np.linalg.solve(R[:, :3], rhs - R[:, 3] * M)
        return w, x[0], x[1], x[2], M

    def held_phi(self, s: float) -> float:
        return s * (self.p.H - self.L0) / self.p.r

    def held_accel(self, s, t, w, mode):
        """Held arm: (w, domega, N, M, release indicator -s*phi'' of the coiled eqs)."""
        Jh = self.p.J_held(self.L0)
        if self.law.prescribed:
            w, wd = self.prescribed(t, mode)
            M = Jh * wd
        else:
            M = self.torque(w, mode)
            wd = M / Jh
        # tension: Eq. 27 with dphi/dt = 0
        p, L = self.p, self.L0
        N = -s * p.a(L) * p.r * wd + p.b(L) * L * w * w
        # release test: coiled equations with dphi/dt = 0 (same M or same prescribed rate)
        _, _, qdd, _, _ = self.accel(COILED, s, t, w, self.held_phi(s), 0.0, mode)
        return w, wd, N, M, -s * qdd

    # ---- invariants ----------------------------------------------------------------
    def momentum_energy(self, phase, s, w, q, qd):
        p = self.p
        if phase == HELD:
            Jh = p.J_held(self.L0)
            return Jh * w, 0.5 * Jh * w * w
        if phase == COILED:
            L = p.H - p.r * s * q
            Jk = p.J_coiled(L) + p.n * p.a(L) * p.r**2
            wa = w + qd
            I2 = p.I2(L)
            return Jk * w + p.n * I2 * wa, 0.5 * Jk * w * w + 0.5 * p.n * I2 * wa * wa
        L = p.H
        A, S1, I2 = p.a(L), p.b(L) * L, p.I2(L)
        wa = w + qd
        cs = math.cos(q)
        mom = p.J_h * w + p.n * (A * p.r**2 * w + I2 * wa + p.r * S1 * (w + wa) * cs)
        ke = 0.5 * p.J_h * w * w + 0.5 * p.n * (
            A * p.r**2 * w * w + I2 * wa * wa + 2.0 * p.r * S1 * w * wa * cs
        )
        return mom, ke


def simulate_reference(
    system: dict,
    control: dict,
    t_end: float,
    omega_0: float,
    initial_length: float | None = None,
    t_eval=None,
    rtol: float = 1e-11,
    atol: float = 1e-12,
    method: str = "DOP853",
    return_events: bool = False,
) -> dict[str, np.ndarray]:
    """Integrate the analytical model with SciPy; see the module docstring.

    Returns arrays sampled on ``t_eval``: t, omega_hub, arm_length, alpha, tension, torque,
    omega_corner, angular_momentum, kinetic_energy, phase (0 held, 1 coiled, 2 free).
    With ``return_events`` also ``event_t`` and ``event_kind`` (str: coiled_off, stowed,
    release, wrap, schedule, breakpoint) and, per event, the angular momentum and kinetic
    energy just before (``event_mom_before``, ``event_ke_before``) and just after
    (``event_mom_after``, ``event_ke_after``) it.
    """
    p = _Params(system)
    law = _Law(control)
    L0 = 0.01 * p.H if initial_length is None else float(initial_length)
    model = _Model(p, law, L0)
    t_end = float(t_end)
    t_eval = np.linspace(0.0, t_end, 1001) if t_eval is None else np.asarray(t_eval, float)

    bps = sorted(b for b in law.breakpoints() if 0.0 < b < t_end)

    def mode_at(t0: float, switched_off: bool) -> dict[str, bool]:
        if law.law == "droop":
            on = t0 < law.off_time
        elif law.law == "scheduled":
            on = not switched_off
        else:
            on = False
        return {"on": on, "ramp": law.law == "spin_up" and t0 < law.ramp_time}

    # ---- initial state -------------------------------------------------------------
    s = -1.0
    switched_off = law.law == "scheduled" and L0 >= law.until_fraction * p.H
    w0 = 0.0 if law.prescribed else float(omega_0)
    phi0 = -(p.H - L0) / p.r
    mode = mode_at(0.0, switched_off)
    _, _, _, _, g0 = model.held_accel(s, 0.0, w0, mode)
    if g0 > 0.0:
        phase, y = COILED, np.array([w0, phi0, 0.0])
    else:
        phase, y = HELD, np.array([w0])

    segments: list[tuple[float, float, Any, int, float, dict[str, bool]]] = []
    log: list[tuple[float, str, float, float, float, float]] = []

    def invariants(ph: int, sg: float, yy: np.ndarray) -> tuple[float, float]:
        if ph == HELD:
            return model.momentum_energy(HELD, sg, float(yy[0]), 0.0, 0.0)
        return model.momentum_energy(ph, sg, float(yy[0]), float(yy[1]), float(yy[2]))

    t = 0.0
    guard = 0
    while t < t_end:
        guard += 1
        if guard > 10000:
            raise RuntimeError("too many phase changes")
        t_stop = next((b for b in bps if b > t), t_end)
        mode = mode_at(t, switched_off)
        if phase == HELD and t > 0.0 and model.held_accel(s, t, float(y[0]), mode)[4] > 0.0:
            # the law changed at a breakpoint (e.g. end of the ramp) and now pulls the arm off
            mb = invariants(HELD, s, y)
            phase, y = COILED, np.array([float(y[0]), model.held_phi(s), 0.0])
            log.append((t, "release", *mb, *invariants(COILED, s, y)))
        sched_active = law.law == "scheduled" and not switched_off
        L_sched = law.until_fraction * p.H

        if phase == HELD:

            def rhs(tt, yy, s=s, mode=mode):
                _, wd, _, _, _ = model.held_accel(s, tt, yy[0], mode)
                return [wd]

            def ev_release(tt, yy, s=s, mode=mode):
                return model.held_accel(s, tt, yy[0], mode)[4]

            ev_release.terminal, ev_release.direction = True, 1.0
            events = [ev_release]
            names = ["release"]
        elif phase == COILED:

            def rhs(tt, yy, s=s, mode=mode):
                _, wd, qdd, _, _ = model.accel(COILED, s, tt, yy[0], yy[1], yy[2], mode)
                return [wd, yy[2], qdd]

            def ev_off(tt, yy):
                return yy[1]

            ev_off.terminal, ev_off.direction = True, -s

            def ev_stop(tt, yy, s=s):
                return (p.H - p.r * s * yy[1]) - L0

            ev_stop.terminal, ev_stop.direction = True, -1.0
            events, names = [ev_off, ev_stop], ["coiled_off", "stowed"]
            if sched_active:

                def ev_sched(tt, yy, s=s, L_sched=L_sched):
                    return (p.H - p.r * s * yy[1]) - L_sched

                ev_sched.terminal, ev_sched.direction = True, 0.0
                events.append(ev_sched)
                names.append("schedule")
        else:

            def rhs(tt, yy, mode=mode):
                _, wd, qdd, _, _ = model.accel(FREE, 1.0, tt, yy[0], yy[1], yy[2], mode)
                return [wd, yy[2], qdd]

            def ev_wrap(tt, yy):
                return abs(yy[1]) - HALF_PI

            ev_wrap.terminal, ev_wrap.direction = True, 1.0
            events, names = [ev_wrap], ["wrap"]

        sol = solve_ivp(
            rhs,
            (t, t_stop),
            y,
            method=method,
            rtol=rtol,
            atol=atol,
            events=events,
            dense_output=True,
        )
        if sol.status < 0:
            raise RuntimeError(f"solve_ivp failed: {sol.message}")
        t_new = float(sol.t[-1])
        y_new = sol.y[:, -1].copy()
        segments.append((t, t_new, sol.sol, phase, s, mode))
        t = t_new
        if sol.status != 1:
            y = y_new
            if t < t_end:
                mb = invariants(phase, s, y)
                log.append((t, "breakpoint", *mb, *mb))
            continue
        fired = [
            names[i]
            for i, te in enumerate(sol.t_events)
            if len(te) and abs(te[-1] - t_new) <= 1e-12 * max(1.0, abs(t_new))
        ]
        if law.prescribed and phase != HELD:
            y_new[0] = model.prescribed(t, mode)[0]
        y = y_new
        before = invariants(phase, s, y_new)
        phase_before = phase
        if "schedule" in fired:
            switched_off = True
        if "coiled_off" in fired:
            phase, y = FREE, np.array([y_new[0], s * HALF_PI, y_new[2]])
            if law.law == "scheduled":
                switched_off = True  # L = H >= until_fraction * H
        elif "stowed" in fired:
            mom, _ = model.momentum_energy(COILED, s, y_new[0], y_new[1], y_new[2])
            w_new = y_new[0] if law.prescribed else mom / p.J_held(L0)
            phase, y = HELD, np.array([w_new])
            mode2 = mode_at(t, switched_off)
            if model.held_accel(s, t, w_new, mode2)[4] > 0.0:
                phase, y = COILED, np.array([w_new, model.held_phi(s), 0.0])
        elif "release" in fired:
            phase, y = COILED, np.array([y_new[0], model.held_phi(s), 0.0])
        elif "wrap" in fired:
            s = 1.0 if y_new[1] > 0.0 else -1.0
            phase, y = COILED, np.array([y_new[0], 0.0, y_new[2]])
        kinds = [k for k in ("schedule", "coiled_off", "stowed", "release", "wrap") if k in fired]
        if "stowed" in fired and phase == COILED and phase_before == COILED:
            kinds.append("release")
        log.append((t, "+".join(kinds), *before, *invariants(phase, s, y)))

    # ---- sampling --------------------------------------------------------------------
    keys = (
        "omega_hub",
        "arm_length",
        "alpha",
        "tension",
        "torque",
        "omega_corner",
        "angular_momentum",
        "kinetic_energy",
        "phase",
    )
    out = {k: np.full(t_eval.shape, np.nan) for k in keys}
    done = np.zeros(t_eval.shape, bool)
    for ta, tb, dense, ph, sg, md in segments:
        sel = np.nonzero((~done) & (t_eval >= ta - 1e-14) & (t_eval <= tb + 1e-14))[0]
        for i in sel:
            tt = float(np.clip(t_eval[i], ta, tb))
            yy = dense(tt)
            r = p.r
            if ph == HELD:
                w, _wd, N, M, _ = model.held_accel(sg, tt, float(yy[0]), md)
                L, qd = L0, 0.0
                alpha = model.held_phi(sg) + sg * HALF_PI
                wc = w
                mom, ke = model.momentum_energy(HELD, sg, w, 0.0, 0.0)
            else:
                w, _wd, _qdd, N, M = model.accel(
                    ph, sg, tt, float(yy[0]), float(yy[1]), float(yy[2]), md
                )
                q, qd = float(yy[1]), float(yy[2])
                mom, ke = model.momentum_energy(ph, sg, w, q, qd)
                if ph == COILED:
                    L = p.H - r * sg * q
                    alpha = q + sg * HALF_PI
                    wc = (w * r * r + (w + qd) * L * L) / (r * r + L * L)
                else:
                    L = p.H
                    alpha = q
                    R2 = r * r + L * L + 2.0 * r * L * math.cos(q)
                    wc = w + L * qd * (L + r * math.cos(q)) / R2
            out["omega_hub"][i] = w
            out["arm_length"][i] = L
            out["alpha"][i] = alpha
            out["tension"][i] = N
            out["torque"][i] = M
            out["omega_corner"][i] = wc
            out["angular_momentum"][i] = mom
            out["kinetic_energy"][i] = ke
            out["phase"][i] = ph
            done[i] = True
    out["t"] = t_eval.copy()
    if return_events:
        out["event_t"] = np.array([e[0] for e in log], float)
        out["event_kind"] = np.array([e[1] for e in log], dtype=object)
        for j, key in enumerate(
            ("event_mom_before", "event_ke_before", "event_mom_after", "event_ke_after")
        ):
            out[key] = np.array([e[2 + j] for e in log], float)
    return out


# --------------------------------------------------------------------------------------
# yo-yo closed form (web mass 0, M = 0)
# --------------------------------------------------------------------------------------
def yoyo_closed_form(
    system: dict, omega_0: float, t, initial_length: float = 0.0
) -> dict[str, np.ndarray]:
    """Classic yo-yo despin (point masses m_c, no web mass, no torque), coiled phase.

    With ``c = (J_h + n m_c r^2)/(n m_c)``, ``D = L^2``, ``D0 = L0^2`` and ``dphi/dt(0) = 0``
    the two invariants (angular momentum and energy) give

        L(t)     = sqrt(L0^2 + k^2 t^2),  k = r omega_0 sqrt(1 + L0^2/c)
        omega    = omega_0 [(c + D0) - sqrt(D (D - D0) (c + D0)/c)] / (c + D)
        N        = -J_h (domega/dt) / (n r)            (Eq. 26, s = -1)
                 = m_c [L (omega + dphi/dt)^2 + r domega/dt]   (Eq. 27, a = b = m_c)

    For ``L0 = 0`` (the default) this is the classic ``L = r omega_0 t``,
    ``omega = omega_0 (c - L^2)/(c + L^2)``, ``omega + dphi/dt = 2 c omega_0/(c + L^2)`` and

        N = 4 m_c c (c - r^2) omega_0^2 L / (c + L^2)^2 = 4 c J_h omega_0^2 L / (n (c + L^2)^2).

    Times past the coil-off (L > H) give NaN. Returns t, omega_hub, arm_length, tension,
    omega_arm.
    """
    p = _Params(system)
    if p.m_w != 0.0:
        raise ValueError("the yo-yo closed form needs web_mass = 0")
    t = np.asarray(t, float)
    r, m, n, J = p.r, p.m_c, p.n, p.J_h
    c = (J + n * m * r * r) / (n * m)
    w0 = float(omega_0)
    D0 = float(initial_length) ** 2
    q = math.sqrt((c + D0) / c)
    k = r * w0 * q
    D = D0 + (k * t) ** 2
    sD = np.sqrt(D)
    L = sD
    kt = k * t
    w = w0 * ((c + D0) - q * sD * kt) / (c + D)
    # d omega/dt: d/dt [sqrt(D) k t] = k (D + (k t)^2)/sqrt(D), dD/dt = 2 k^2 t
    with np.errstate(invalid="ignore", divide="ignore"):
        dnum = np.where(sD > 0.0, -q * k * (D + kt * kt) / np.where(sD > 0.0, sD, 1.0), 0.0)
    wd = w0 * (dnum * (c + D) - ((c + D0) - q * sD * kt) * 2.0 * k * kt) / (c + D) ** 2
    P = (c + D0) * w0
    with np.errstate(invalid="ignore", divide="ignore"):
        # arm rate from the angular momentum; 2 omega_0 in the limit D -> 0 (L0 = 0)
        wa = np.where(D > 0.0, (P - c * w) / np.where(D > 0.0, D, 1.0), 2.0 * w0)
    N = -J * wd / (n * r)
    bad = L > p.H * (1.0 + 1e-12)
    for arr in (w, L, N, wa):
        arr[bad] = np.nan
    return {"t": t, "omega_hub": w, "arm_length": L, "tension": N, "omega_arm": wa}
