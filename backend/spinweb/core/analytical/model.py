"""The physics of the analytical model, compiled: the arm's mass distribution, the phase's
3x3 system in (d omega/dt, q_ddot, N) or, when the hub rate is prescribed (``spin_up``),
in (M, q_ddot, N), the state derivative and the output row of a sample."""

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
    NY,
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
    P_WF0,
)


@njit(cache=True, nogil=True)
def arm_weights_jit(P, L):
    """(a, b, c) of the deployed arm part of length L (Eqs. 22, 23 and the 2nd moment)."""
    k = P[P_MW] * L * L / (P[P_N] * P[P_H] * P[P_H])
    return P[P_MC] + k, P[P_MC] + k / 3.0, P[P_MC] + k / 6.0


@njit(cache=True, nogil=True)
def hub_inertia_coiled_jit(P, L):
    """J of the hub in the coiled phase: J_h, plus the coiled web mass when counted."""
    J = P[P_JH]
    if P[P_COILED_ON_HUB] > 0.5 or P[P_MODEL] == MODEL_LAGRANGE:
        J += P[P_MW] * (1.0 - L * L / (P[P_H] * P[P_H])) * P[P_RH] * P[P_RH]
    return J


@njit(cache=True, nogil=True)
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


@njit(cache=True, nogil=True)
def arm_length_jit(P, mode, s, q):
    """Deployed arm length L [m] (Eq. 24); H in the free phase."""
    if mode == FREE:
        return P[P_H]
    return P[P_H] - P[P_RH] * s * q


@njit(cache=True, nogil=True)
def control_jit(t, omega, L, sched_off, P, C):
    """(prescribed, M, omega_dot, omega): a torque law's torque, or the prescribed rate
    (:mod:`spinweb.core.control_kernels`, the one definition every solver uses).

    For ``spin_up`` the hub rate is the exact ramp from omega_h(0), not the integrated state.
    """
    if prescribes_rate_jit(C):
        w, wdot = prescribed_rate_jit(C, t, P[P_OMEGA0])
        return True, 0.0, wdot, w
    return False, torque_jit(C, t, omega, L, sched_off), 0.0, omega


@njit(cache=True, nogil=True)
def solve3_jit(A, rhs, out):
    """Solve the 3x3 system A x = rhs by Cramer's rule (no allocation); False if singular."""
    a00, a01, a02 = A[0, 0], A[0, 1], A[0, 2]
    a10, a11, a12 = A[1, 0], A[1, 1], A[1, 2]
    a20, a21, a22 = A[2, 0], A[2, 1], A[2, 2]
    r0, r1, r2 = rhs[0], rhs[1], rhs[2]
    c0 = a11 * a22 - a12 * a21
    c1 = a10 * a22 - a12 * a20
    c2 = a10 * a21 - a11 * a20
    det = a00 * c0 - a01 * c1 + a02 * c2
    scale = max(abs(a00), abs(a01), abs(a02), abs(a10), abs(a11), abs(a12))
    scale = max(scale, abs(a20), abs(a21), abs(a22))
    if det == 0.0 or not math.isfinite(det) or abs(det) < 1e-300 * scale**3:
        return False
    out[0] = (r0 * c0 - a01 * (r1 * a22 - a12 * r2) + a02 * (r1 * a21 - a11 * r2)) / det
    out[1] = (a00 * (r1 * a22 - a12 * r2) - r0 * c1 + a02 * (a10 * r2 - r1 * a20)) / det
    out[2] = (a00 * (a11 * r2 - r1 * a21) - a01 * (a10 * r2 - r1 * a20) + r0 * c2) / det
    return True


@njit(cache=True, nogil=True)
def assemble_jit(mode, s, omega, q, qd, P, rows, rhs):
    """Rows of the phase's equations in (omega_dot, q_ddot, N, M): rows @ x = rhs."""
    r = P[P_RH]
    n = P[P_N]
    H = P[P_H]
    lagrange = P[P_MODEL] == MODEL_LAGRANGE
    for i in range(3):
        rhs[i] = 0.0
        for j in range(4):
            rows[i, j] = 0.0
    if mode == FREE:
        a, b, c = arm_weights_jit(P, H)
        sp = math.sin(q)
        cp = math.cos(q)
        wa = omega + qd
        # Eq. 20: radial balance, the tension N
        rows[1, 0] = a * r * sp
        rows[1, 2] = 1.0
        rhs[1] = a * r * omega * omega * cp + b * H * wa * wa
        if lagrange:
            S1 = H * b
            I2 = H * H * c
            rows[0, 0] = P[P_JH] + n * a * r * r + n * r * S1 * cp
            rows[0, 1] = n * r * S1 * cp
            rows[0, 3] = -1.0
            rhs[0] = n * r * S1 * wa * wa * sp
            rows[2, 0] = I2 + r * S1 * cp
            rows[2, 1] = I2
            rhs[2] = -r * S1 * omega * omega * sp
        else:
            # Eq. 10 and Eq. 21 (L'' = L' = 0)
            rows[0, 0] = P[P_JH]
            rows[0, 2] = -n * r * sp
            rows[0, 3] = -1.0
            rows[2, 0] = a * r * cp + b * H
            rows[2, 1] = b * H
            rhs[2] = -a * r * omega * omega * sp
        return
    L = H - r * s * q
    a, b, c = arm_weights_jit(P, L)
    if mode == HELD:
        rows[0, 0] = held_inertia_jit(P, L)
        rows[0, 3] = -1.0
        rows[1, 1] = 1.0  # q_ddot = 0
        rows[2, 0] = s * a * r  # Eq. 27 with phi_dot = 0 gives the tension
        rows[2, 2] = 1.0
        rhs[2] = b * L * omega * omega
        return
    beta = omega + qd
    # Eq. 26: J omega' = M + s n N r
    rows[0, 0] = hub_inertia_coiled_jit(P, L)
    rows[0, 2] = -s * n * r
    rows[0, 3] = -1.0
    # Eq. 27: N = -s a r omega' + b L (omega + phi')^2
    rows[1, 0] = s * a * r
    rows[1, 2] = 1.0
    rhs[1] = b * L * beta * beta
    if lagrange:
        # d/dt(I_2 beta) = dT/dphi with I_2 = c L^2, I_2' = 2 b L
        rows[2, 0] = c * L
        rows[2, 1] = c * L
        rhs[2] = -s * b * r * (omega * omega - qd * qd)
    else:
        # Eq. 28: s a r (omega^2 - phi'^2) + b L (omega' + phi'') = 0
        rows[2, 0] = b * L
        rows[2, 1] = b * L
        rhs[2] = -s * a * r * (omega * omega - qd * qd)


@njit(cache=True, nogil=True)
def accel_jit(t, y, mode, s, sched_off, P, C, work, acc):
    """acc = (omega_dot, q_ddot, N, M, omega); False if the phase's system is singular."""
    rows = work[0:3, 0:4]
    A = work[3:6, 0:3]
    rhs = work[6, 0:3]
    x = work[7, 0:3]
    L = arm_length_jit(P, mode, s, y[1])
    prescribed, M, wdot, omega = control_jit(t, y[0], L, sched_off, P, C)
    acc[4] = omega
    assemble_jit(mode, s, omega, y[1], y[2], P, rows, rhs)
    # unknown columns: (omega_dot | M, q_ddot, N)
    for i in range(3):
        A[i, 1] = rows[i, 1]
        A[i, 2] = rows[i, 2]
        if prescribed:
            A[i, 0] = rows[i, 3]
            rhs[i] -= rows[i, 0] * wdot
        else:
            A[i, 0] = rows[i, 0]
            rhs[i] -= rows[i, 3] * M
    if not solve3_jit(A, rhs, x):
        return False
    if prescribed:
        acc[0] = wdot
        acc[3] = x[0]
    else:
        acc[0] = x[0]
        acc[3] = M
    acc[1] = x[1]
    acc[2] = x[2]
    return True


@njit(cache=True, nogil=True)
def rhs_jit(t, y, mode, s, sched_off, P, C, work, acc, dy):
    """dy/dt of the state; False if singular."""
    ok = accel_jit(t, y, mode, s, sched_off, P, C, work, acc)
    dy[0] = acc[0]
    dy[1] = y[2]
    dy[2] = acc[1]
    dy[3] = abs(acc[3] * acc[4])
    dy[4] = acc[3]
    dy[5] = abs(acc[3] * (acc[4] - flywheel_rate_jit(P, y)))
    return ok


@njit(cache=True, nogil=True)
def flywheel_rate_jit(P, y):
    """omega_f = omega_f0 - int(M dt) / J_f; 0 without a flywheel (the motor's stator)."""
    if P[P_JF] > 0.0:
        return P[P_WF0] - y[4] / P[P_JF]
    return 0.0


@njit(cache=True, nogil=True)
def release_value_jit(t, y, s, sched_off, P, C, work, acc):
    """s * phi_ddot of the coiled equations with phi_dot = 0: > 0 winds, <= 0 unwinds."""
    yy = work[8, 0:NY]
    for i in range(NY):
        yy[i] = y[i]
    yy[2] = 0.0
    accel_jit(t, yy, COILED, s, sched_off, P, C, work, acc)
    return s * acc[1]


@njit(cache=True, nogil=True)
def outputs_jit(t, y, mode, s, sched_off, P, C, work, acc, row):
    """One output row (columns O_*) at the state y."""
    r = P[P_RH]
    n = P[P_N]
    H = P[P_H]
    accel_jit(t, y, mode, s, sched_off, P, C, work, acc)
    w = acc[4]
    q = y[1]
    qd = y[2]
    wd = acc[0]
    qdd = acc[1]
    M = acc[3]
    row[O_T] = t
    row[O_OMEGA] = w
    row[O_TORQUE] = M
    row[O_TENSION] = acc[2]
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
    wf = flywheel_rate_jit(P, y)
    if P[P_JF] > 0.0:
        row[O_OMEGA_F] = wf
        row[O_POWER_F] = abs(M * wf)
    else:
        row[O_OMEGA_F] = nan
        row[O_POWER_F] = nan
    row[O_POWER_M] = abs(M * (w - wf))
    row[O_ENERGY_M] = y[5]
