"""Compiled kernels of the three-degree-of-freedom arm model (Eqs. 10-29).

Everything here runs under numba (``_jit`` suffix, no default arguments, ``cache=True``,
``nogil=True``). The Python-facing wrapper is :mod:`spinweb.core.analytical`.

State vector ``y`` (length ``NY``)::

    y[0] omega     hub rate omega_h [rad/s]
    y[1] q         coiled/held: coiling angle phi [rad]; free: arm angle varphi [rad]
    y[2] q_dot     its rate [rad/s]
    y[3] E         energy to the hub, integral of |M omega_h| dt [J]
    y[4] I_M       integral of M dt [N m s] (the flywheel loses it)
    y[5] E_m       energy through the motor, integral of |M (omega_h - omega_f)| dt [J]

Phases (``mode``): ``HELD`` (stowed stop, the arm rides with the hub), ``COILED``
(Eqs. 26-28), ``FREE`` (Eqs. 10, 20, 21 with L = H). ``s`` is the coiling sign of Eq. 26
(-1: trailing). Each phase is a 3x3 linear system in (d omega/dt, q_ddot, N), or in
(M, q_ddot, N) when the hub rate is prescribed (``spin_up``).

The integrator is the Dormand-Prince 5(4) pair with its 4th-order dense output (Hairer,
Norsett & Wanner, *Solving ODEs I*, II.5), event location by the Illinois method on the dense
output, and sampling of the uniform output grid from the dense output.
"""

from __future__ import annotations

import math

import numpy as np

from ._numba import njit
from .control import C_LAW, C_UNTIL_FRACTION, LAW_SCHEDULED
from .control_kernels import prescribed_rate_jit, prescribes_rate_jit, torque_jit

# ---- parameter array -----------------------------------------------------------------
P_RH = 0  # hub radius r_h [m]
P_H = 1  # arm length H [m]
P_JH = 2  # hub inertia J_h [kg m^2]
P_N = 3  # number of arms n
P_MW = 4  # web mass m_w [kg]
P_MC = 5  # corner mass m_c [kg]
P_MODEL = 6  # 0 paper, 1 lagrange
P_COILED_ON_HUB = 7  # 1: coiled web mass counted on the hub (always for lagrange)
P_L0 = 8  # stowed length L_0 [m]
P_JF = 9  # flywheel inertia J_f [kg m^2] (0: none)
P_WF0 = 10  # flywheel initial rate [rad/s]
P_OMEGA0 = 11  # omega_h(0) [rad/s]
P_DEPLOYED_FRACTION = 12  # t_deployed: first time L >= fraction * H
P_SIZE = 13

MODEL_PAPER = 0
MODEL_LAGRANGE = 1

HELD = 0
COILED = 1
FREE = 2

NY = 6

# ---- output columns --------------------------------------------------------------------
O_T = 0
O_L = 1
O_ALPHA = 2
O_OMEGA = 3
O_OMEGA_C = 4
O_TORQUE = 5
O_TENSION = 6
O_POWER = 7
O_ENERGY = 8
O_ANG_MOM = 9
O_KIN = 10
O_CORIOLIS = 11
O_INERTIAL = 12
O_PHASE = 13
O_OMEGA_F = 14
O_POWER_F = 15
O_L_DOT = 16
O_OMEGA_C_DOT = 17
O_POWER_M = 18
O_ENERGY_M = 19
NOUT = 20

# ---- events (terminal ones change the phase or the law; all fire when g falls to <= 0) --
E_COILOFF = 0  # coiled: s*phi -> 0, the arm leaves the hub
E_STOP = 1  # coiled: L - L_0 -> 0, stowed stop
E_WRAP = 2  # free: pi/2 - |varphi| -> 0, the arm wraps back onto the hub
E_RELEASE = 3  # held: s*phi_ddot (coiled eqs, phi_dot = 0) -> 0, unwinding starts
E_SCHED = 4  # scheduled law: until_fraction*H - L -> 0, torque off
E_CRIT_W = 5  # criteria mode: |omega_h| - omega_min -> 0, the run fails (docs/design.md §3)
E_CRIT_L = 6  # criteria mode, after t_1: L - fraction*H -> 0, the run fails
E_REVERSAL = 7  # omega_h -> 0 (non-terminal)
E_DEPLOYED = 8  # fraction*H - L -> 0 (non-terminal)
E_COILBACK = 9  # coiled: dL/dt -> 0 from above, the arm starts winding back (non-terminal)
NEV = 10
N_TERMINAL = 7

# ---- criteria array (the success test of a deployment, docs/design.md §3) ---------------------
K_ENABLED = 0  # 1: stop at the verdict
K_OMEGA_MIN = 1  # |omega_h| must stay above this [rad/s] on [0, horizon t_1]
K_HORIZON = 2  # the run is judged on [0, K_HORIZON * t_1]
K_SIZE = 3

CRIT_NONE = 0  # not judged
CRIT_SUCCESS = 1
CRIT_HUB_SLOW = -1  # |omega_h| fell to omega_min (the hub slows down or reverses)
CRIT_RETRACTED = -2  # L fell back below fraction * H after t_1
CRIT_NOT_DEPLOYED = -3  # L never reached fraction * H by t_end

# ---- info array --------------------------------------------------------------------------
I_STATUS = 0
I_T_REACHED = 1
I_NSTEPS = 2
I_NREJECT = 3
I_NFEV = 4
I_T_REVERSAL = 5
I_N_REVERSAL = 6
I_T_DEPLOYED = 7
I_T_COILBACK = 8
I_N_COILBACK = 9
I_N_STOP = 10
I_N_RELEASE = 11
I_N_COILOFF = 12
I_T_COILOFF = 13
I_T_SCHED_OFF = 14
I_N_WRAP = 15
I_T_WRAP = 16
I_TENSION_MIN = 17
I_T_TENSION_MIN = 18
I_OMEGA_MIN = 19
I_TORQUE_PEAK = 20
I_POWER_PEAK = 21
I_CRIT = 22
I_T_CRIT = 23
I_POWER_F_PEAK = 24
I_POWER_M_PEAK = 25
I_ENERGY_HUB = 26
I_ENERGY_M = 27
I_INT_M = 28
I_SIZE = 29

STATUS_OK = 0
STATUS_MAX_STEPS = -1
STATUS_STEP_TOO_SMALL = -2
STATUS_NON_FINITE = -3
STATUS_SINGULAR = -4

SAFETY = 0.9  # step-size safety factor of the controller
FAC_MIN = 0.2  # least step ratio after a step
FAC_MAX = 10.0  # largest step ratio after a step
EVENT_XTOL = 1e-13  # relative time tolerance of event location (times t scale)
EVENT_MAXITER = 100  # Illinois iterations at most

# Dormand-Prince 5(4) tableau
A21 = 1.0 / 5.0
A31, A32 = 3.0 / 40.0, 9.0 / 40.0
A41, A42, A43 = 44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0
A51, A52, A53, A54 = 19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0
A61, A62, A63, A64, A65 = (
    9017.0 / 3168.0,
    -355.0 / 33.0,
    46732.0 / 5247.0,
    49.0 / 176.0,
    -5103.0 / 18656.0,
)
A71, A73, A74, A75, A76 = 35.0 / 384.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0
C2, C3, C4, C5 = 0.2, 0.3, 0.8, 8.0 / 9.0
E1, E3, E4, E5, E6, E7 = (
    71.0 / 57600.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
)
D1, D3, D4, D5, D6, D7 = (
    -12715105075.0 / 11282082432.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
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
def events_jit(t, y, mode, s, sched_off, P, C, K, t1, work, acc, g):
    """Event function values g[k]; an event fires when g[k] falls from > 0 to <= 0."""
    for k in range(NEV):
        g[k] = 1.0
    L = arm_length_jit(P, mode, s, y[1])
    if mode == COILED:
        g[E_COILOFF] = s * y[1]
        g[E_STOP] = L - P[P_L0]
        g[E_COILBACK] = -P[P_RH] * s * y[2]
    elif mode == FREE:
        g[E_WRAP] = 0.5 * math.pi - abs(y[1])
    else:
        g[E_RELEASE] = release_value_jit(t, y, s, sched_off, P, C, work, acc)
    if int(C[C_LAW]) == LAW_SCHEDULED and not sched_off:
        g[E_SCHED] = C[C_UNTIL_FRACTION] * P[P_H] - L
    g[E_REVERSAL] = y[0]
    g[E_DEPLOYED] = P[P_DEPLOYED_FRACTION] * P[P_H] - L
    if K[K_ENABLED] > 0.5:
        g[E_CRIT_W] = abs(y[0]) - K[K_OMEGA_MIN]
        if math.isfinite(t1):
            g[E_CRIT_L] = L - P[P_DEPLOYED_FRACTION] * P[P_H]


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


@njit(cache=True, nogil=True)
def dense_jit(rc, t_old, h, t, out):
    """Evaluate the DOPRI5 dense output at t in [t_old, t_old + h]."""
    th = (t - t_old) / h
    th1 = 1.0 - th
    for i in range(NY):
        out[i] = rc[0, i] + th * (rc[1, i] + th1 * (rc[2, i] + th * (rc[3, i] + th1 * rc[4, i])))


@njit(cache=True, nogil=True)
def err_norm_jit(v, sc):
    acc = 0.0
    for i in range(NY):
        e = v[i] / sc[i]
        acc += e * e
    return math.sqrt(acc / NY)


@njit(cache=True, nogil=True)
def initial_step_jit(t, y, f0, mode, s, sched_off, P, C, work, acc, atol, rtol, h_max):
    """Starting step size (Hairer's HINIT for a 5th-order method)."""
    sc = np.empty(NY)
    for i in range(NY):
        sc[i] = atol[i] + rtol * abs(y[i])
    d0 = err_norm_jit(y, sc)
    d1 = err_norm_jit(f0, sc)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = min(h0, h_max)
    y1 = np.empty(NY)
    f1 = np.empty(NY)
    for i in range(NY):
        y1[i] = y[i] + h0 * f0[i]
    rhs_jit(t + h0, y1, mode, s, sched_off, P, C, work, acc, f1)
    df = np.empty(NY)
    for i in range(NY):
        df[i] = f1[i] - f0[i]
    d2 = err_norm_jit(df, sc) / h0
    dm = max(d1, d2)
    if dm <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / dm) ** 0.2
    return min(100.0 * h0, h1, h_max)


@njit(cache=True, nogil=True)
def locate_jit(
    k, rc, t_old, h, t_hi, g_lo, g_hi, mode, s, sched_off, P, C, K, t1, work, acc, g, yb
):
    """Root of event k in [t_old, t_hi] on the dense output (Illinois method)."""
    a = t_old
    b = t_hi
    fa = g_lo
    fb = g_hi
    side = 0
    tol = EVENT_XTOL * max(1.0, abs(t_hi))
    for _ in range(EVENT_MAXITER):
        if b - a <= tol:
            break
        if fa == fb:
            m = 0.5 * (a + b)
        else:
            m = b - fb * (b - a) / (fb - fa)
            if m <= a or m >= b:
                m = 0.5 * (a + b)
        dense_jit(rc, t_old, h, m, yb)
        events_jit(m, yb, mode, s, sched_off, P, C, K, t1, work, acc, g)
        fm = g[k]
        if fm <= 0.0:
            b = m
            fb = fm
            if side == -1:
                fa *= 0.5
            side = -1
        else:
            a = m
            fa = fm
            if side == 1:
                fb *= 0.5
            side = 1
    return b


@njit(cache=True, nogil=True)
def integrate_jit(
    y0, mode0, s0, P, C, K, t_final, t_grid, breaks, rtol, atol, max_steps, out, info
):
    """Integrate from t = 0 to t_final through every phase change; fill ``out`` on ``t_grid``.

    With ``K[K_ENABLED]`` the run is judged as docs/design.md §3 says and stops at the verdict:
    failure when |omega_h| falls to ``K[K_OMEGA_MIN]`` or L falls back below the deployed
    fraction after t_1; success at ``K[K_HORIZON] * t_1``; ``info[I_CRIT]`` holds it.
    Returns the number of output rows written (all of them on success).
    """
    t_end = t_final
    t1 = np.nan
    judged = K[K_ENABLED] > 0.5
    for i in range(I_SIZE):
        info[i] = 0.0
    info[I_T_REVERSAL] = np.nan
    info[I_T_DEPLOYED] = np.nan
    info[I_T_COILBACK] = np.nan
    info[I_T_COILOFF] = np.nan
    info[I_T_SCHED_OFF] = np.nan
    info[I_T_WRAP] = np.nan
    info[I_TENSION_MIN] = np.inf
    info[I_T_TENSION_MIN] = np.nan
    info[I_OMEGA_MIN] = np.inf

    work = np.zeros((9, NY))
    acc = np.zeros(5)
    y = y0.copy()
    ynew = np.empty(NY)
    ytmp = np.empty(NY)
    yb = np.empty(NY)
    k1 = np.empty(NY)
    k2 = np.empty(NY)
    k3 = np.empty(NY)
    k4 = np.empty(NY)
    k5 = np.empty(NY)
    k6 = np.empty(NY)
    k7 = np.empty(NY)
    errv = np.empty(NY)
    sc = np.empty(NY)
    rc = np.empty((5, NY))
    g_old = np.empty(NEV)
    g_new = np.empty(NEV)
    g_tmp = np.empty(NEV)
    row = np.empty(NOUT)

    mode = mode0
    s = s0
    sched_off = False
    t = 0.0
    n_grid = t_grid.shape[0]
    k_out = 0
    n_break = breaks.shape[0]
    i_break = 0
    while i_break < n_break and breaks[i_break] <= 0.0:
        i_break += 1
    h_max = t_final
    nfev = 0
    nsteps = 0
    nreject = 0
    status = STATUS_OK

    # sample the start
    if n_grid > 0 and t_grid[0] <= 0.0:
        outputs_jit(0.0, y, mode, s, sched_off, P, C, work, acc, row)
        for j in range(NOUT):
            out[0, j] = row[j]
        k_out = 1

    restart = True
    h = 0.0
    while t < t_end:
        if restart:
            # a held arm whose coiled equations now unwind it (e.g. at the end of a spin-up
            # ramp, where the winding acceleration vanishes) is released at once
            if mode == HELD and release_value_jit(t, y, s, sched_off, P, C, work, acc) <= 0.0:
                mode = COILED
                y[2] = 0.0
                info[I_N_RELEASE] += 1
            if not rhs_jit(t, y, mode, s, sched_off, P, C, work, acc, k1):
                status = STATUS_SINGULAR
                break
            nfev += 1
            h = initial_step_jit(t, y, k1, mode, s, sched_off, P, C, work, acc, atol, rtol, h_max)
            nfev += 1
            if not (h > 0.0 and math.isfinite(h)):
                status = STATUS_NON_FINITE
                break
            events_jit(t, y, mode, s, sched_off, P, C, K, t1, work, acc, g_old)
            restart = False
        if nsteps >= max_steps:
            status = STATUS_MAX_STEPS
            break
        t_stop = t_end
        if i_break < n_break and breaks[i_break] < t_stop:
            t_stop = breaks[i_break]
        hit_stop = False
        if t + h >= t_stop:
            h = t_stop - t
            hit_stop = True
        if h <= 1e-14 * max(1.0, abs(t)):
            if hit_stop:
                # tiny remainder up to a breakpoint or t_end: jump there
                t = t_stop
                if i_break < n_break and breaks[i_break] <= t:
                    i_break += 1
                restart = True
                continue
            status = STATUS_STEP_TOO_SMALL
            break
        # ---- one Dormand-Prince step --------------------------------------------------
        for i in range(NY):
            ytmp[i] = y[i] + h * A21 * k1[i]
        rhs_jit(t + C2 * h, ytmp, mode, s, sched_off, P, C, work, acc, k2)
        for i in range(NY):
            ytmp[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i])
        rhs_jit(t + C3 * h, ytmp, mode, s, sched_off, P, C, work, acc, k3)
        for i in range(NY):
            ytmp[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i])
        rhs_jit(t + C4 * h, ytmp, mode, s, sched_off, P, C, work, acc, k4)
        for i in range(NY):
            ytmp[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i])
        rhs_jit(t + C5 * h, ytmp, mode, s, sched_off, P, C, work, acc, k5)
        for i in range(NY):
            ytmp[i] = y[i] + h * (
                A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]
            )
        rhs_jit(t + h, ytmp, mode, s, sched_off, P, C, work, acc, k6)
        for i in range(NY):
            ynew[i] = y[i] + h * (
                A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]
            )
        rhs_jit(t + h, ynew, mode, s, sched_off, P, C, work, acc, k7)
        N7 = acc[2]  # tension, torque and hub rate at the step end (FSAL evaluation)
        M7 = acc[3]
        w7 = acc[4]
        nfev += 6
        finite = True
        for i in range(NY):
            errv[i] = h * (
                E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]
            )
            sc[i] = atol[i] + rtol * max(abs(y[i]), abs(ynew[i]))
            if not (math.isfinite(ynew[i]) and math.isfinite(k7[i])):
                finite = False
        err = err_norm_jit(errv, sc) if finite else np.inf
        if not math.isfinite(err) or err > 1.0:
            nreject += 1
            if math.isfinite(err):
                h *= max(FAC_MIN, SAFETY * err ** (-0.2))
            else:
                h *= FAC_MIN
            if not h > 1e-14 * max(1.0, abs(t)):  # NaN-safe
                status = STATUS_NON_FINITE if not finite else STATUS_STEP_TOO_SMALL
                break
            continue
        nsteps += 1
        # ---- accepted: dense output coefficients ----------------------------------------
        for i in range(NY):
            rc[0, i] = y[i]
            dy = ynew[i] - y[i]
            rc[1, i] = dy
            bspl = h * k1[i] - dy
            rc[2, i] = bspl
            rc[3, i] = dy - h * k7[i] - bspl
            rc[4, i] = h * (
                D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i] + D7 * k7[i]
            )
        t_old = t
        t_new = t + h
        events_jit(t_new, ynew, mode, s, sched_off, P, C, K, t1, work, acc, g_new)
        # earliest terminal event in the step
        k_term = -1
        t_term = t_new
        for k in range(N_TERMINAL):
            if g_old[k] > 0.0 and g_new[k] <= 0.0:
                tk = locate_jit(
                    k,
                    rc,
                    t_old,
                    h,
                    t_new,
                    g_old[k],
                    g_new[k],
                    mode,
                    s,
                    sched_off,
                    P,
                    C,
                    K,
                    t1,
                    work,
                    acc,
                    g_tmp,
                    yb,
                )
                if k_term < 0 or tk < t_term:
                    t_term = tk
                    k_term = k
        t_end_step = t_term if k_term >= 0 else t_new
        # non-terminal events up to the end of the (possibly truncated) step
        for k in range(N_TERMINAL, NEV):
            if g_old[k] > 0.0 and g_new[k] <= 0.0:
                tk = locate_jit(
                    k,
                    rc,
                    t_old,
                    h,
                    t_new,
                    g_old[k],
                    g_new[k],
                    mode,
                    s,
                    sched_off,
                    P,
                    C,
                    K,
                    t1,
                    work,
                    acc,
                    g_tmp,
                    yb,
                )
                if tk <= t_end_step:
                    if k == E_REVERSAL:
                        if info[I_N_REVERSAL] == 0:
                            info[I_T_REVERSAL] = tk
                        info[I_N_REVERSAL] += 1
                    elif k == E_DEPLOYED:
                        if not math.isfinite(info[I_T_DEPLOYED]):
                            info[I_T_DEPLOYED] = tk
                            if judged:
                                t1 = tk
                                t_end = min(t_end, K[K_HORIZON] * t1)
                    elif k == E_COILBACK:
                        if info[I_N_COILBACK] == 0:
                            info[I_T_COILBACK] = tk
                        info[I_N_COILBACK] += 1
        # samples on the grid up to the end of this step
        while k_out < n_grid and t_grid[k_out] <= t_end_step:
            tk = t_grid[k_out]
            if tk >= t_end_step:
                if k_term >= 0:
                    dense_jit(rc, t_old, h, tk, yb)
                else:
                    for i in range(NY):
                        yb[i] = ynew[i]
            else:
                dense_jit(rc, t_old, h, tk, yb)
            outputs_jit(tk, yb, mode, s, sched_off, P, C, work, acc, row)
            for j in range(NOUT):
                out[k_out, j] = row[j]
            if row[O_TENSION] < info[I_TENSION_MIN]:
                info[I_TENSION_MIN] = row[O_TENSION]
                info[I_T_TENSION_MIN] = tk
            k_out += 1
        if k_term < 0:
            # step end: also track extremes between samples
            if N7 < info[I_TENSION_MIN]:
                info[I_TENSION_MIN] = N7
                info[I_T_TENSION_MIN] = t_new
            info[I_OMEGA_MIN] = min(info[I_OMEGA_MIN], w7)
            info[I_TORQUE_PEAK] = max(info[I_TORQUE_PEAK], abs(M7))
            info[I_POWER_PEAK] = max(info[I_POWER_PEAK], abs(M7 * w7))
            wf7 = flywheel_rate_jit(P, ynew)
            if P[P_JF] > 0.0:
                info[I_POWER_F_PEAK] = max(info[I_POWER_F_PEAK], abs(M7 * wf7))
            info[I_POWER_M_PEAK] = max(info[I_POWER_M_PEAK], abs(M7 * (w7 - wf7)))
            t = t_new
            for i in range(NY):
                y[i] = ynew[i]
                k1[i] = k7[i]
            for kk in range(NEV):
                g_old[kk] = g_new[kk]
            err_c = max(err, 1e-10)
            fac = min(FAC_MAX, max(FAC_MIN, SAFETY * err_c ** (-0.2)))
            if hit_stop:
                t = t_stop  # exact
                if i_break < n_break and breaks[i_break] <= t:
                    i_break += 1
                    restart = True
            h = min(h * fac, h_max)
            continue
        # ---- terminal event: change phase or law at t_term --------------------------------
        dense_jit(rc, t_old, h, t_term, yb)
        for i in range(NY):
            y[i] = yb[i]
        t = t_term
        info[I_OMEGA_MIN] = min(info[I_OMEGA_MIN], y[0])
        if k_term == E_COILOFF:
            # Eqs. 20-21 from here: varphi = s pi/2, varphi_dot = phi_dot
            mode = FREE
            y[1] = s * 0.5 * math.pi
            info[I_N_COILOFF] += 1
            if info[I_N_COILOFF] == 1:
                info[I_T_COILOFF] = t
        elif k_term == E_WRAP:
            s = 1 if y[1] > 0.0 else -1
            mode = COILED
            y[1] = 0.0
            info[I_N_WRAP] += 1
            if info[I_N_WRAP] == 1:
                info[I_T_WRAP] = t
            if info[I_N_COILBACK] == 0:
                info[I_T_COILBACK] = t
            info[I_N_COILBACK] += 1
        elif k_term == E_STOP:
            # inelastic stop at L_0; angular momentum kept: omega jumps to h / J_held
            outputs_jit(t, y, mode, s, sched_off, P, C, work, acc, row)
            h_before = row[O_ANG_MOM]
            y[1] = s * (P[P_H] - P[P_L0]) / P[P_RH]
            y[2] = 0.0
            prescribed = prescribes_rate_jit(C)
            if not prescribed:
                y[0] = h_before / held_inertia_jit(P, P[P_L0])
            mode = HELD
            info[I_N_STOP] += 1
            if release_value_jit(t, y, s, sched_off, P, C, work, acc) <= 0.0:
                mode = COILED
                info[I_N_RELEASE] += 1
        elif k_term == E_RELEASE:
            mode = COILED
            y[2] = 0.0
            info[I_N_RELEASE] += 1
        elif k_term == E_SCHED:
            sched_off = True
            info[I_T_SCHED_OFF] = t
        elif k_term == E_CRIT_W or k_term == E_CRIT_L:
            info[I_CRIT] = CRIT_HUB_SLOW if k_term == E_CRIT_W else CRIT_RETRACTED
            info[I_T_CRIT] = t
            break
        restart = True
        if t >= t_end * (1.0 - 1e-15):
            t = t_end
    if judged and info[I_CRIT] == CRIT_NONE and status == STATUS_OK:
        info[I_CRIT] = CRIT_SUCCESS if math.isfinite(t1) else CRIT_NOT_DEPLOYED
        info[I_T_CRIT] = t
    info[I_ENERGY_HUB] = y[3]
    info[I_ENERGY_M] = y[5]
    info[I_INT_M] = y[4]
    info[I_STATUS] = status
    info[I_T_REACHED] = t
    info[I_NSTEPS] = nsteps
    info[I_NREJECT] = nreject
    info[I_NFEV] = nfev
    # remaining grid point exactly at t_end after a terminal event at t_end
    if status == STATUS_OK:
        while k_out < n_grid and t_grid[k_out] <= t_end * (1.0 + 1e-14):
            outputs_jit(t_grid[k_out], y, mode, s, sched_off, P, C, work, acc, row)
            for j in range(NOUT):
                out[k_out, j] = row[j]
            k_out += 1
    return k_out


@njit(cache=True, nogil=True)
def initial_mode_jit(y0, mode0, s0, P, C):
    """HELD if the coiled equations with phi_dot = 0 wind the arm at t = 0, else ``mode0``."""
    work = np.zeros((9, NY))
    acc = np.zeros(5)
    if release_value_jit(0.0, y0, s0, False, P, C, work, acc) > 0.0:
        return HELD
    return mode0
