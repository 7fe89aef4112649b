"""The integrator of the analytical model: from t = 0 to t_end through every phase change,
Dormand-Prince 5(4) steps (:mod:`.tableau`, :mod:`.stepper`), events located on the dense
output (:mod:`.events`, :mod:`.dense`), the uniform output grid sampled from it, and the
phase changes and criteria verdicts applied at terminal events.

``integrate_jit`` is the loop; its parts (the restart, the step, the events, the sampling, the
phase changes, the end) are helpers compiled with ``inline="always"``: numba inlines them
into the loop before it prunes reference counts, so the split costs nothing at run time (as
plain calls, each counting the references of its array arguments, an earlier split ran
12-15 % slower). The physics of a step (:func:`.model.deriv_jit`, inlined too) takes scalars
and returns a tuple, and the parameters travel as a tuple (:func:`.model.params_jit`): a
step then allocates nothing and counts no references (docs/benchmarks.md).
"""

from __future__ import annotations

import math

import numpy as np

from .._numba import njit
from ..control import C_LAW, C_UNTIL_FRACTION, LAW_SCHEDULED
from ..control_kernels import prescribes_rate_jit
from .dense import dense_jit
from .events import EVENT_XTOL, events_jit, locate_jit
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
    K_SIZE,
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
    arm_length_jit,
    deriv_jit,
    flywheel_rate_jit,
    held_inertia_jit,
    outputs_jit,
    params_jit,
    release_value_jit,
    rhs_jit,
)
from .stepper import initial_step_jit
from .tableau import (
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
    STAGE_A,
    STAGE_C,
)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def reset_info_jit(info):
    """Counters to 0, first times to NaN, running minima to +inf."""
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


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def schedule_over_jit(mode, s, q, sched_off, P, C):
    """True while the ``scheduled`` law is still on although L is at or past its fraction
    of H: at a restart (after a phase change at that length, e.g. the coil-off at L = H with
    ``until_fraction = 1``) the switching event's g is already <= 0 and cannot fall to it."""
    if sched_off or int(C[C_LAW]) != LAW_SCHEDULED:
        return False
    return C[C_UNTIL_FRACTION] * P[P_H] - arm_length_jit(P, mode, s, q) <= 0.0


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def restart_jit(t, y, mode, s, sched_off, P, C, K, t1, atol, rtol, h_max, k1, g_old, info):
    """Start (again) at t after a phase change, a law change or a breakpoint: release a held
    arm that now unwinds, switch off a finished schedule, evaluate k1, the starting step and
    the event functions. Returns (mode, sched_off, h, status)."""
    # a held arm whose coiled equations now unwind it (e.g. at the end of a spin-up
    # ramp, where the winding acceleration vanishes) is released at once
    if schedule_over_jit(mode, s, y[1], sched_off, P, C):
        sched_off = True
        info[I_T_SCHED_OFF] = t
    if mode == HELD and release_value_jit(t, y, s, sched_off, P, C) <= 0.0:
        mode = COILED
        y[2] = 0.0
        info[I_N_RELEASE] += 1
    ok, _N, _M, _w = rhs_jit(t, y, mode, s, sched_off, P, C, k1)
    if not ok:
        return mode, sched_off, 0.0, STATUS_SINGULAR
    h = initial_step_jit(t, y, k1, mode, s, sched_off, P, C, atol, rtol, h_max)
    if not (h > 0.0 and math.isfinite(h)):
        return mode, sched_off, h, STATUS_NON_FINITE
    events_jit(t, y, mode, s, sched_off, P, C, K, t1, g_old)
    return mode, sched_off, h, STATUS_OK


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def dp_step_jit(t, h, y, mode, s, sched_off, P, C, ks, ytmp, ynew):
    """One Dormand-Prince 5(4) step from (t, y) with ks[0] = f(t, y): the stages ks[1..6]
    (ks[6] = f at the new state, FSAL) and the 5th-order ynew. Returns the tension, torque
    and hub rate at the step end (N7, M7, w7). One call site of the inlined right-hand side
    for all six stages keeps the compiled loop small."""
    N7 = M7 = w7 = 0.0
    for j in range(1, 7):
        for i in range(NY):
            acc = 0.0
            for m in range(j):
                acc += STAGE_A[j, m] * ks[m, i]
            ytmp[i] = y[i] + h * acc
        _ok, d0, d1, d2, d3, d4, d5, N7, M7, w7 = deriv_jit(
            t + STAGE_C[j] * h, ytmp[0], ytmp[1], ytmp[2], ytmp[4], mode, s, sched_off, P, C
        )
        ks[j, 0] = d0
        ks[j, 1] = d1
        ks[j, 2] = d2
        ks[j, 3] = d3
        ks[j, 4] = d4
        ks[j, 5] = d5
    for i in range(NY):
        ynew[i] = ytmp[i]
    return N7, M7, w7


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def step_error_jit(h, y, ynew, ks, atol, rtol):
    """The scaled RMS error of the step (Hairer's norm); inf if the step is not finite."""
    acc = 0.0
    finite = True
    for i in range(NY):
        e = h * (
            E1 * ks[0, i] + E3 * ks[2, i] + E4 * ks[3, i] + E5 * ks[4, i] + E6 * ks[5, i]
            + E7 * ks[6, i]
        )  # fmt: skip
        sc = atol[i] + rtol * max(abs(y[i]), abs(ynew[i]))
        if not (math.isfinite(ynew[i]) and math.isfinite(ks[6, i])):
            finite = False
        acc += (e / sc) * (e / sc)
    if not finite:
        return np.inf
    return math.sqrt(acc / NY)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def dense_coeffs_jit(h, y, ynew, ks, rc):
    """The dense-output coefficients rc of an accepted step (:func:`.dense.dense_jit`)."""
    for i in range(NY):
        rc[0, i] = y[i]
        dy = ynew[i] - y[i]
        rc[1, i] = dy
        bspl = h * ks[0, i] - dy
        rc[2, i] = bspl
        rc[3, i] = dy - h * ks[6, i] - bspl
        rc[4, i] = h * (
            D1 * ks[0, i] + D3 * ks[2, i] + D4 * ks[3, i] + D5 * ks[4, i] + D6 * ks[5, i]
            + D7 * ks[6, i]
        )  # fmt: skip


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def crossings_jit(rc, t_old, h, g_old, g_new, mode, s, sched_off, P, C, K, t1, g_tmp, yb, tx):
    """Where each event function fell to <= 0 in the step (tx[k]; NaN: it did not), and the
    earliest terminal one (k_term, t_term); k_term = -1 and t_term = t_old + h if none."""
    t_new = t_old + h
    k_term = -1
    t_term = t_new
    for k in range(NEV):
        tx[k] = np.nan
        if g_old[k] > 0.0 and g_new[k] <= 0.0:
            tx[k] = locate_jit(
                k, rc, t_old, h, t_new, g_old[k], g_new[k], mode, s, sched_off, P, C, K, t1,
                g_tmp, yb,
            )  # fmt: skip
            if k < N_TERMINAL and (k_term < 0 or tx[k] < t_term):
                t_term = tx[k]
                k_term = k
    if k_term == E_SCHED:
        # a phase change at the same time (to the location's tolerance) goes first; the
        # schedule switches off with it (integrate_jit)
        tol = EVENT_XTOL * max(1.0, abs(t_new))
        for k in range(N_TERMINAL):
            if k != E_SCHED and tx[k] <= t_term + 2.0 * tol:
                t_term = tx[k]
                k_term = k
                break
    return k_term, t_term


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def passing_events_jit(tx, t_stop, judged, K, t1, t_end, info):
    """Record the non-terminal events (hub reversal, deployed, coil-back) up to t_stop;
    the first ``deployed`` sets t1 and, for a judged run, the horizon. Returns (t1, t_end)."""
    for k in range(N_TERMINAL, NEV):
        tk = tx[k]
        if tk <= t_stop:  # NaN: no crossing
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
    return t1, t_end


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def sample_jit(t_grid, k_out, t_stop, cut, rc, t_old, h, ynew, mode, s, sched_off, P, C, yb,
               row, out, info):  # fmt: skip
    """Output rows on the grid up to t_stop from the step's dense output (the step's own
    end state at its end unless the step was cut by an event); returns the new k_out."""
    n_grid = t_grid.shape[0]
    while k_out < n_grid and t_grid[k_out] <= t_stop:
        tk = t_grid[k_out]
        if tk >= t_stop and not cut:
            for i in range(NY):
                yb[i] = ynew[i]
        else:
            dense_jit(rc, t_old, h, tk, yb)
        outputs_jit(tk, yb, mode, s, sched_off, P, C, row)
        for j in range(NOUT):
            out[k_out, j] = row[j]
        if row[O_TENSION] < info[I_TENSION_MIN]:
            info[I_TENSION_MIN] = row[O_TENSION]
            info[I_T_TENSION_MIN] = tk
        k_out += 1
    return k_out


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def step_end_extremes_jit(t_new, ynew, N7, M7, w7, P, info):
    """Extremes between the samples, from the step end's (FSAL) evaluation."""
    if N7 < info[I_TENSION_MIN]:
        info[I_TENSION_MIN] = N7
        info[I_T_TENSION_MIN] = t_new
    info[I_OMEGA_MIN] = min(info[I_OMEGA_MIN], w7)
    info[I_TORQUE_PEAK] = max(info[I_TORQUE_PEAK], abs(M7))
    info[I_POWER_PEAK] = max(info[I_POWER_PEAK], abs(M7 * w7))
    wf7 = flywheel_rate_jit(P, ynew[4])
    if P[P_JF] > 0.0:
        info[I_POWER_F_PEAK] = max(info[I_POWER_F_PEAK], abs(M7 * wf7))
    info[I_POWER_M_PEAK] = max(info[I_POWER_M_PEAK], abs(M7 * (w7 - wf7)))


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def phase_change_jit(k_term, t, y, mode, s, sched_off, P, C, row, info):
    """Apply the terminal event k_term at t to the state y: the new (mode, s, sched_off,
    stopped), stopped True for a criteria verdict."""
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
        outputs_jit(t, y, mode, s, sched_off, P, C, row)
        h_before = row[O_ANG_MOM]
        y[1] = s * (P[P_H] - P[P_L0]) / P[P_RH]
        y[2] = 0.0
        if not prescribes_rate_jit(C):
            y[0] = h_before / held_inertia_jit(P, P[P_L0])
        mode = HELD
        info[I_N_STOP] += 1
        if release_value_jit(t, y, s, sched_off, P, C) <= 0.0:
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
        return mode, s, sched_off, True
    return mode, s, sched_off, False


@njit(cache=True, nogil=True, error_model="numpy")
def integrate_jit(
    y0, mode0, s0, P, C, K, t_final, t_grid, breaks, rtol, atol, max_steps, out, info
):
    """Integrate from t = 0 to t_final through every phase change; fill ``out`` on ``t_grid``.

    With ``K[K_ENABLED]`` the run is judged as docs/design.md §3 says and stops at the verdict:
    failure when |omega_h| falls to ``K[K_OMEGA_MIN]`` or L falls back below the deployed
    fraction after t_1; success at ``K[K_HORIZON] * t_1``; ``info[I_CRIT]`` holds it.
    Returns the number of output rows written (all of them on success).
    """
    p = params_jit(P)  # tuples: the inlined physics then counts no references
    kc = (K[0], K[1], K[2])  # K_SIZE == 3 (checked below)
    t_end = t_final
    t1 = np.nan
    judged = kc[K_ENABLED] > 0.5
    reset_info_jit(info)
    y = y0.copy()
    ynew = np.empty(NY)
    ytmp = np.empty(NY)
    yb = np.empty(NY)
    ks = np.empty((7, NY))  # the stages; ks[0] = f(t, y), ks[6] = f(t + h, ynew)
    rc = np.empty((5, NY))
    g_old = np.empty(NEV)
    g_new = np.empty(NEV)
    g_tmp = np.empty(NEV)
    tx = np.empty(NEV)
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
    if schedule_over_jit(mode, s, y[1], sched_off, p, C):  # a schedule over from the start
        sched_off = True
        info[I_T_SCHED_OFF] = 0.0
    if n_grid > 0 and t_grid[0] <= 0.0:  # sample the start
        outputs_jit(0.0, y, mode, s, sched_off, p, C, row)
        for j in range(NOUT):
            out[0, j] = row[j]
        k_out = 1
    restart = True
    h = 0.0
    while t < t_end:
        if restart:
            mode, sched_off, h, status = restart_jit(
                t, y, mode, s, sched_off, p, C, kc, t1, atol, rtol, h_max, ks[0], g_old, info
            )
            nfev += 1 if status == STATUS_SINGULAR else 2
            if status != STATUS_OK:
                break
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
        N7, M7, w7 = dp_step_jit(t, h, y, mode, s, sched_off, p, C, ks, ytmp, ynew)
        nfev += 6
        err = step_error_jit(h, y, ynew, ks, atol, rtol)
        if not err <= 1.0:  # rejected (NaN-safe)
            nreject += 1
            finite = math.isfinite(err)
            h *= max(FAC_MIN, SAFETY * err ** (-0.2)) if finite else FAC_MIN
            if not h > 1e-14 * max(1.0, abs(t)):  # NaN-safe
                status = STATUS_NON_FINITE if not finite else STATUS_STEP_TOO_SMALL
                break
            continue
        nsteps += 1
        dense_coeffs_jit(h, y, ynew, ks, rc)
        t_old = t
        t_new = t + h
        events_jit(t_new, ynew, mode, s, sched_off, p, C, kc, t1, g_new)
        k_term, t_term = crossings_jit(
            rc, t_old, h, g_old, g_new, mode, s, sched_off, p, C, kc, t1, g_tmp, yb, tx
        )
        t_end_step = t_term if k_term >= 0 else t_new
        t1, t_end = passing_events_jit(tx, t_end_step, judged, kc, t1, t_end, info)
        k_out = sample_jit(
            t_grid, k_out, t_end_step, k_term >= 0, rc, t_old, h, ynew, mode, s, sched_off,
            p, C, yb, row, out, info,
        )  # fmt: skip
        if k_term < 0:  # the step stands: on from its end
            step_end_extremes_jit(t_new, ynew, N7, M7, w7, p, info)
            t = t_new
            for i in range(NY):
                y[i] = ynew[i]
                ks[0, i] = ks[6, i]
            for k in range(NEV):
                g_old[k] = g_new[k]
            fac = min(FAC_MAX, max(FAC_MIN, SAFETY * max(err, 1e-10) ** (-0.2)))
            if hit_stop:
                t = t_stop  # exact
                if i_break < n_break and breaks[i_break] <= t:
                    i_break += 1
                    restart = True
            h = min(h * fac, h_max)
            continue
        # terminal event: change phase or law at t_term
        dense_jit(rc, t_old, h, t_term, yb)
        for i in range(NY):
            y[i] = yb[i]
        t = t_term
        info[I_OMEGA_MIN] = min(info[I_OMEGA_MIN], y[0])
        mode, s, sched_off, stopped = phase_change_jit(
            k_term, t, y, mode, s, sched_off, p, C, row, info
        )
        if stopped:
            break
        if not sched_off and tx[E_SCHED] <= t:  # the schedule ended with this change
            sched_off = True
            info[I_T_SCHED_OFF] = tx[E_SCHED]
        restart = True
        if t >= t_end * (1.0 - 1e-15):
            t = t_end
    if judged and info[I_CRIT] == CRIT_NONE and status == STATUS_OK:
        info[I_CRIT] = CRIT_SUCCESS if math.isfinite(t1) else CRIT_NOT_DEPLOYED
        info[I_T_CRIT] = t
    info[I_STATUS] = status
    info[I_NSTEPS] = nsteps
    info[I_NREJECT] = nreject
    info[I_NFEV] = nfev
    return finish_jit(t, y, mode, s, sched_off, p, C, t_end, t_grid, k_out, row, out, info)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def finish_jit(t, y, mode, s, sched_off, P, C, t_end, t_grid, k_out, row, out, info):
    """The end state into ``info``, and the grid point exactly at t_end after a terminal
    event at t_end; returns the number of rows written."""
    info[I_ENERGY_HUB] = y[3]
    info[I_ENERGY_M] = y[5]
    info[I_INT_M] = y[4]
    info[I_T_REACHED] = t
    if info[I_STATUS] == STATUS_OK:
        while k_out < t_grid.shape[0] and t_grid[k_out] <= t_end * (1.0 + 1e-14):
            outputs_jit(t_grid[k_out], y, mode, s, sched_off, P, C, row)
            for j in range(NOUT):
                out[k_out, j] = row[j]
            k_out += 1
    return k_out


if K_SIZE != 3:  # pragma: no cover - integrate_jit names every slot of the criteria
    raise ImportError("integrate_jit must list every K_* slot of the criteria array")


@njit(cache=True, nogil=True, error_model="numpy")
def initial_mode_jit(y0, mode0, s0, P, C):
    """HELD if the coiled equations with phi_dot = 0 wind the arm at t = 0, else ``mode0``."""
    p = params_jit(P)
    sched_off = schedule_over_jit(mode0, s0, y0[1], False, p, C)
    if release_value_jit(0.0, y0, s0, sched_off, p, C) > 0.0:
        return HELD
    return mode0
