"""The physics of the analytical model, compiled: the arm's mass distribution, the phase's
3x3 system in (d omega/dt, q_ddot, N) or, when the hub rate is prescribed (``spin_up``),
in (M, q_ddot, N), the state derivative and the output row of a sample.

The physics takes the state as scalars and returns scalars or tuples (no work arrays); its
parts are compiled with ``inline="always"``, so that :func:`deriv_jit` is one piece of
straight code. The integrator's step inlines :func:`deriv_jit` itself (six evaluations a
step, then without a call or a reference count: :mod:`.driver`); the output row
(:func:`outputs_jit`), the release test (:func:`release_value_jit`) and :func:`rhs_jit`
(restarts) are functions of their own: inlined too, each would cost the integrator some
seconds of compile time more for a few per cent of run time (docs/benchmarks.md).
"""

from __future__ import annotations

import math

import numpy as np

from .._numba import njit
from ..control_kernels import prescribed_rate_jit, prescribes_rate_jit, torque_jit
from .layout import (
    COILED,
    FREE,
    HELD,
    MODEL_LAGRANGE,
    O_ALPHA,
    O_ANG_MOM,
    O_CORIOLIS,
    O_ENERGY,
    O_ENERGY_M,
    O_INERTIAL,
    O_KIN,
    O_L,
    O_L_DOT,
    O_OMEGA,
    O_OMEGA_C,
    O_OMEGA_C_DOT,
    O_OMEGA_F,
    O_PHASE,
    O_POWER,
    O_POWER_F,
    O_POWER_M,
    O_T,
    O_TENSION,
    O_TORQUE,
    P_COILED_ON_HUB,
    P_H,
    P_JF,
    P_JH,
    P_MC,
    P_MODEL,
    P_MW,
    P_N,
    P_OMEGA0,
    P_RH,
    P_SIZE,
    P_WF0,
)


@njit(cache=True, nogil=True, error_model="numpy")
def params_jit(P):
    """The parameter array as a tuple (the physics reads either; a tuple is passed by value)."""
    return (P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7], P[8], P[9], P[10], P[11], P[12])


if P_SIZE != 13:  # pragma: no cover - params_jit names every slot of the layout
    raise ImportError("params_jit must list every P_* slot of the parameter array")


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def arm_weights_jit(P, L):
    """(a, b, c) of the deployed arm part of length L (Eqs. 22, 23 and the 2nd moment)."""
    k = P[P_MW] * L * L / (P[P_N] * P[P_H] * P[P_H])
    return P[P_MC] + k, P[P_MC] + k / 3.0, P[P_MC] + k / 6.0


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def hub_inertia_coiled_jit(P, L):
    """J of the hub in the coiled phase: J_h, plus the coiled web mass when counted."""
    J = P[P_JH]
    if P[P_COILED_ON_HUB] > 0.5 or P[P_MODEL] == MODEL_LAGRANGE:
        J += P[P_MW] * (1.0 - L * L / (P[P_H] * P[P_H])) * P[P_RH] * P[P_RH]
    return J


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def held_inertia_jit(P, L):
    """Hub inertia with the arms held at the stowed stop (docs/design.md §2)."""
    r = P[P_RH]
    n = P[P_N]
    a, _b, c = arm_weights_jit(P, L)
    J = hub_inertia_coiled_jit(P, L)
    if P[P_MODEL] == MODEL_LAGRANGE:
        # the Lagrange kinetic energy with phi fixed: J_tot + n I_2(L)
        return J + n * (a * r * r + c * L * L)
    return J + n * a * (r * r + L * L)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def arm_length_jit(P, mode, s, q):
    """Deployed arm length L [m] (Eq. 24); H in the free phase."""
    if mode == FREE:
        return P[P_H]
    return P[P_H] - P[P_RH] * s * q


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def control_jit(t, omega, L, sched_off, P, C):
    """(prescribed, M, omega_dot, omega): a torque law's torque, or the prescribed rate
    (:mod:`spinweb.core.control_kernels`, the one definition every solver uses).

    For ``spin_up`` the hub rate is the exact ramp from omega_h(0), not the integrated state.
    """
    if prescribes_rate_jit(C):
        w, wdot = prescribed_rate_jit(C, t, P[P_OMEGA0])
        return True, 0.0, wdot, w
    return False, torque_jit(C, t, omega, L, sched_off), 0.0, omega


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def solve3_jit(a00, a01, a02, a10, a11, a12, a20, a21, a22, r0, r1, r2):
    """(ok, x0, x1, x2): the 3x3 system A x = r by Cramer's rule; ok False if singular."""
    c0 = a11 * a22 - a12 * a21
    c1 = a10 * a22 - a12 * a20
    c2 = a10 * a21 - a11 * a20
    det = a00 * c0 - a01 * c1 + a02 * c2
    scale = max(abs(a00), abs(a01), abs(a02), abs(a10), abs(a11), abs(a12))
    scale = max(scale, abs(a20), abs(a21), abs(a22))
    if det == 0.0 or not math.isfinite(det) or abs(det) < 1e-300 * scale**3:
        return False, 0.0, 0.0, 0.0
    x0 = (r0 * c0 - a01 * (r1 * a22 - a12 * r2) + a02 * (r1 * a21 - a11 * r2)) / det
    x1 = (a00 * (r1 * a22 - a12 * r2) - r0 * c1 + a02 * (a10 * r2 - r1 * a20)) / det
    x2 = (a00 * (a11 * r2 - r1 * a21) - a01 * (a10 * r2 - r1 * a20) + r0 * c2) / det
    return True, x0, x1, x2


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def assemble_jit(mode, s, omega, q, qd, P):
    """The phase's equations in the unknowns (omega_dot, q_ddot, N, M) as three rows
    ``(u0, u1, u2, u3, v)`` with ``u . x = v``: returned as a flat 15-tuple, row by row."""
    r = P[P_RH]
    n = P[P_N]
    H = P[P_H]
    lagrange = P[P_MODEL] == MODEL_LAGRANGE
    if mode == FREE:
        a, b, c = arm_weights_jit(P, H)
        sp = math.sin(q)
        cp = math.cos(q)
        wa = omega + qd
        # Eq. 20: radial balance, the tension N
        row1 = (a * r * sp, 0.0, 1.0, 0.0, a * r * omega * omega * cp + b * H * wa * wa)
        if lagrange:
            S1 = H * b
            I2 = H * H * c
            u00 = P[P_JH] + n * a * r * r + n * r * S1 * cp
            row0 = (u00, n * r * S1 * cp, 0.0, -1.0, n * r * S1 * wa * wa * sp)
            row2 = (I2 + r * S1 * cp, I2, 0.0, 0.0, -r * S1 * omega * omega * sp)
        else:
            # Eq. 10 and Eq. 21 (L'' = L' = 0)
            row0 = (P[P_JH], 0.0, -n * r * sp, -1.0, 0.0)
            row2 = (a * r * cp + b * H, b * H, 0.0, 0.0, -a * r * omega * omega * sp)
        return row0 + row1 + row2
    L = H - r * s * q
    a, b, c = arm_weights_jit(P, L)
    if mode == HELD:
        row0 = (held_inertia_jit(P, L), 0.0, 0.0, -1.0, 0.0)
        row1 = (0.0, 1.0, 0.0, 0.0, 0.0)  # q_ddot = 0
        # Eq. 27 with phi_dot = 0 gives the tension
        row2 = (s * a * r, 0.0, 1.0, 0.0, b * L * omega * omega)
        return row0 + row1 + row2
    beta = omega + qd
    # Eq. 26: J omega' = M + s n N r
    row0 = (hub_inertia_coiled_jit(P, L), 0.0, -s * n * r, -1.0, 0.0)
    # Eq. 27: N = -s a r omega' + b L (omega + phi')^2
    row1 = (s * a * r, 0.0, 1.0, 0.0, b * L * beta * beta)
    if lagrange:
        # d/dt(I_2 beta) = dT/dphi with I_2 = c L^2, I_2' = 2 b L
        row2 = (c * L, c * L, 0.0, 0.0, -s * b * r * (omega * omega - qd * qd))
    else:
        # Eq. 28: s a r (omega^2 - phi'^2) + b L (omega' + phi'') = 0
        row2 = (b * L, b * L, 0.0, 0.0, -s * a * r * (omega * omega - qd * qd))
    return row0 + row1 + row2


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def accel_jit(t, w, q, qd, mode, s, sched_off, P, C):
    """(ok, omega_dot, q_ddot, N, M, omega) at the state (w, q, qd); ok False if the phase's
    system is singular. ``omega`` is the hub rate the dynamics use (the prescribed one for
    ``spin_up``, else ``w``)."""
    L = arm_length_jit(P, mode, s, q)
    prescribed, M, wdot, omega = control_jit(t, w, L, sched_off, P, C)
    e = assemble_jit(mode, s, omega, q, qd, P)
    # unknown columns: (omega_dot | M, q_ddot, N); the known one moves to the right side
    if prescribed:
        ok, x0, x1, x2 = solve3_jit(
            e[3], e[1], e[2], e[8], e[6], e[7], e[13], e[11], e[12],
            e[4] - e[0] * wdot, e[9] - e[5] * wdot, e[14] - e[10] * wdot,
        )  # fmt: skip
        return ok, wdot, x1, x2, x0, omega
    ok, x0, x1, x2 = solve3_jit(
        e[0], e[1], e[2], e[5], e[6], e[7], e[10], e[11], e[12],
        e[4] - e[3] * M, e[9] - e[8] * M, e[14] - e[13] * M,
    )  # fmt: skip
    return ok, x0, x1, x2, M, omega


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def deriv_jit(t, w, q, qd, int_m, mode, s, sched_off, P, C):
    """The state derivative at the state (omega, q, q_dot, ., int M dt, .), with the tension
    [N], torque [N m] and hub rate [rad/s] there: (ok, d0, ..., d5, N, M, omega); ok False
    if singular. Scalars in, a tuple out: inlined in the step, it touches no array."""
    ok, wd, qdd, N, M, om = accel_jit(t, w, q, qd, mode, s, sched_off, P, C)
    wf = flywheel_rate_jit(P, int_m)
    return ok, wd, qd, qdd, abs(M * om), M, abs(M * (om - wf)), N, M, om


@njit(cache=True, nogil=True, error_model="numpy")
def rhs_jit(t, y, mode, s, sched_off, P, C, dy):
    """dy/dt of the state into ``dy``; returns (ok, N, M, omega): ok False if singular,
    the tension [N], the torque [N m] and the hub rate [rad/s] at this state."""
    ok, d0, d1, d2, d3, d4, d5, N, M, w = deriv_jit(
        t, y[0], y[1], y[2], y[4], mode, s, sched_off, P, C
    )
    dy[0] = d0
    dy[1] = d1
    dy[2] = d2
    dy[3] = d3
    dy[4] = d4
    dy[5] = d5
    return ok, N, M, w


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def flywheel_rate_jit(P, int_m):
    """omega_f = omega_f0 - int(M dt) / J_f [rad/s] from ``int_m`` = int(M dt) [N m s] (the
    state's y[4]); 0 without a flywheel (the motor's stator)."""
    if P[P_JF] > 0.0:
        return P[P_WF0] - int_m / P[P_JF]
    return 0.0


@njit(cache=True, nogil=True, error_model="numpy")
def release_value_jit(t, y, s, sched_off, P, C):
    """s * phi_ddot of the coiled equations with phi_dot = 0: > 0 winds, <= 0 unwinds."""
    _ok, _wd, qdd, _N, _M, _w = accel_jit(t, y[0], y[1], 0.0, COILED, s, sched_off, P, C)
    return s * qdd


@njit(cache=True, nogil=True, error_model="numpy")
def outputs_jit(t, y, mode, s, sched_off, P, C, row):
    """One output row (columns O_*) at the state y."""
    r = P[P_RH]
    n = P[P_N]
    H = P[P_H]
    q = y[1]
    qd = y[2]
    _ok, wd, qdd, N, M, w = accel_jit(t, y[0], q, qd, mode, s, sched_off, P, C)
    row[O_T] = t
    row[O_OMEGA] = w
    row[O_TORQUE] = M
    row[O_TENSION] = N
    row[O_POWER] = abs(M * w)
    row[O_ENERGY] = y[3]
    row[O_PHASE] = mode
    nan = np.nan
    if mode == FREE:
        a, b, c = arm_weights_jit(P, H)
        S1 = H * b
        I2 = H * H * c
        L = H
        wa = w + qd
        cp = math.cos(q)
        sp = math.sin(q)
        row[O_L] = H
        row[O_ALPHA] = q
        row[O_L_DOT] = 0.0
        row[O_ANG_MOM] = (P[P_JH] + n * a * r * r) * w + n * I2 * wa + n * r * S1 * cp * (w + wa)
        row[O_KIN] = 0.5 * P[P_JH] * w * w + 0.5 * n * (
            a * r * r * w * w + I2 * wa * wa + 2.0 * r * S1 * w * wa * cp
        )
        num = r * r * w + L * L * wa + r * L * (w + wa) * cp
        den = r * r + L * L + 2.0 * r * L * cp
        wad = wd + qdd
        num_d = r * r * wd + L * L * wad + r * L * ((wad + wd) * cp - (wa + w) * sp * qd)
        den_d = -2.0 * r * L * sp * qd
        row[O_CORIOLIS] = nan
    else:
        L = H - r * s * q
        Ld = -r * s * qd
        a, b, c = arm_weights_jit(P, L)
        row[O_L] = L
        row[O_ALPHA] = q + s * 0.5 * math.pi
        row[O_L_DOT] = Ld
        if mode == HELD:
            Jheld = held_inertia_jit(P, L)
            row[O_ANG_MOM] = Jheld * w
            row[O_KIN] = 0.5 * Jheld * w * w
            num = w
            den = 1.0
            num_d = wd
            den_d = 0.0
            row[O_CORIOLIS] = nan
        else:
            Jc = hub_inertia_coiled_jit(P, L)
            beta = w + qd
            I2 = c * L * L
            row[O_ANG_MOM] = Jc * w + n * (a * r * r * w + I2 * beta)
            row[O_KIN] = 0.5 * Jc * w * w + 0.5 * n * (a * r * r * w * w + I2 * beta * beta)
            num = r * r * w + L * L * beta
            den = r * r + L * L
            num_d = r * r * wd + 2.0 * L * Ld * beta + L * L * (wd + qdd)
            den_d = 2.0 * L * Ld
            if Ld != 0.0:
                row[O_CORIOLIS] = abs(w * L / (2.0 * Ld))
            else:
                row[O_CORIOLIS] = nan
    row[O_OMEGA_C] = num / den
    wcd = (num_d * den - num * den_d) / (den * den)
    row[O_OMEGA_C_DOT] = wcd
    row[O_INERTIAL] = abs(w * w / wcd) if wcd != 0.0 else nan
    wf = flywheel_rate_jit(P, y[4])
    if P[P_JF] > 0.0:
        row[O_OMEGA_F] = wf
        row[O_POWER_F] = abs(M * wf)
    else:
        row[O_OMEGA_F] = nan
        row[O_POWER_F] = nan
    row[O_POWER_M] = abs(M * (w - wf))
    row[O_ENERGY_M] = y[5]
