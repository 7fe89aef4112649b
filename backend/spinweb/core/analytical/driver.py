"""The integrator of the analytical model: from t = 0 to t_end through every phase change,
Dormand-Prince 5(4) steps (:mod:`.tableau`, :mod:`.stepper`), events located on the dense
output (:mod:`.events`, :mod:`.dense`), the uniform output grid sampled from it, and the
phase changes and criteria verdicts applied at terminal events.

``integrate_jit`` is one compiled loop on purpose: split into helper functions that take the
work arrays, it ran 12-15 % slower (each call of a compiled function counts the references
of its array arguments; docs/benchmarks.md).
"""

from __future__ import annotations

import math

import numpy as np

from .._numba import njit
from ..control_kernels import prescribes_rate_jit
from .dense import dense_jit
from .events import events_jit, locate_jit
from .layout import (
    COILED,
    CRIT_HUB_SLOW,
    CRIT_NONE,
    CRIT_NOT_DEPLOYED,
    CRIT_RETRACTED,
    CRIT_SUCCESS,
    E_COILBACK,
    E_COILOFF,
    E_CRIT_L,
    E_CRIT_W,
    E_DEPLOYED,
    E_RELEASE,
    E_REVERSAL,
    E_SCHED,
    E_STOP,
    E_WRAP,
    FREE,
    HELD,
    I_CRIT,
    I_ENERGY_HUB,
    I_ENERGY_M,
    I_INT_M,
    I_N_COILBACK,
    I_N_COILOFF,
    I_N_RELEASE,
    I_N_REVERSAL,
    I_N_STOP,
    I_N_WRAP,
    I_NFEV,
    I_NREJECT,
    I_NSTEPS,
    I_OMEGA_MIN,
    I_POWER_F_PEAK,
    I_POWER_M_PEAK,
    I_POWER_PEAK,
    I_SIZE,
    I_STATUS,
    I_T_COILBACK,
    I_T_COILOFF,
    I_T_CRIT,
    I_T_DEPLOYED,
    I_T_REACHED,
    I_T_REVERSAL,
    I_T_SCHED_OFF,
    I_T_TENSION_MIN,
    I_T_WRAP,
    I_TENSION_MIN,
    I_TORQUE_PEAK,
    K_ENABLED,
    K_HORIZON,
    N_TERMINAL,
    NEV,
    NOUT,
    NY,
    O_ANG_MOM,
    O_TENSION,
    P_H,
    P_JF,
    P_L0,
    P_RH,
    STATUS_MAX_STEPS,
    STATUS_NON_FINITE,
    STATUS_OK,
    STATUS_SINGULAR,
    STATUS_STEP_TOO_SMALL,
)
from .model import (
    flywheel_rate_jit,
    held_inertia_jit,
    outputs_jit,
    release_value_jit,
    rhs_jit,
)
from .stepper import err_norm_jit, initial_step_jit
from .tableau import (
    A21,
    A31,
    A32,
    A41,
    A42,
    A43,
    A51,
    A52,
    A53,
    A54,
    A61,
    A62,
    A63,
    A64,
    A65,
    A71,
    A73,
    A74,
    A75,
    A76,
    C2,
    C3,
    C4,
    C5,
    D1,
    D3,
    D4,
    D5,
    D6,
    D7,
    E1,
    E3,
    E4,
    E5,
    E6,
    E7,
    FAC_MAX,
    FAC_MIN,
    SAFETY,
)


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
    t_cross = np.empty(NEV)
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
        # where each event function crossed zero in the step (NaN: it did not); the
        # earliest terminal crossing cuts the step
        k_term = -1
        t_term = t_new
        for k in range(NEV):
            t_cross[k] = np.nan
            if g_old[k] > 0.0 and g_new[k] <= 0.0:
                t_cross[k] = locate_jit(
                    k, rc, t_old, h, t_new, g_old[k], g_new[k], mode, s, sched_off, P, C, K,
                    t1, work, acc, g_tmp, yb,
                )  # fmt: skip
                if k < N_TERMINAL and (k_term < 0 or t_cross[k] < t_term):
                    t_term = t_cross[k]
                    k_term = k
        t_end_step = t_term if k_term >= 0 else t_new
        # non-terminal events up to the end of the (possibly truncated) step
        for k in range(N_TERMINAL, NEV):
            tk = t_cross[k]
            if tk <= t_end_step:  # NaN: no crossing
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
