"""Compiled search of one Fig. 14 cell (see :mod:`spinweb.core.sizing`)."""

from __future__ import annotations

import numpy as np

from ._numba import njit
from .analytical import kernels as K
from .control import C_TORQUE_MAX

MAX_RUNS = 200  # simulations per cell at most
PROBE_FACTORS = np.array([1.0 + 1e-9, 1.5, 2.0, 4.0])  # x M_max: must all succeed (monotone)
LOW_PROBE_FACTORS = np.array([0.5, 0.25])  # x the failing bracket: must all fail

# ---- result array of one cell ------------------------------------------------------------
R_FOUND = 0  # 1 found, 0 no success up to the cap
R_TORQUE = 1  # least successful M_max [N m]
R_T1 = 2  # t_deployed [s]
R_P_HUB = 3  # peak |M omega_h| [W]
R_P_FLY = 4  # peak |M omega_f| [W]
R_P_MOTOR = 5  # peak |M (omega_h - omega_f)| [W]
R_E_HUB = 6  # int P_h dt on [0, 2 t_1] [J]
R_E_MOTOR = 7  # int |M (omega_h - omega_f)| dt [J]
R_LOW = 8  # largest failing M_max tried (the bracketing neighbour) [N m]
R_LOW_OUTCOME = 9  # its outcome code
R_RUNS = 10  # simulations run
R_MONOTONE = 11  # 1 if every probe agreed with a monotone success(M)
R_OMEGA_MIN = 12  # least omega_h of the returned run [rad/s]
R_T_END = 13  # end of the judged run (horizon * t_1) [s]
R_OMEGA_F_MAX = 14  # largest |omega_f| of the returned run [rad/s] (end or start)
R_SIZE = 15


@njit(cache=True, nogil=True)
def judged_run_jit(M_max, y0, P, C, Kc, t_max, rtol, atol, max_steps, info):
    """One droop run with ``M_max``, judged by the criteria; returns the outcome code."""
    C[C_TORQUE_MAX] = M_max
    grid = np.empty(0)
    breaks = np.empty(0)
    out = np.empty((0, K.NOUT))
    mode = K.initial_mode_jit(y0, K.COILED, -1, P, C)
    K.integrate_jit(y0, mode, -1, P, C, Kc, t_max, grid, breaks, rtol, atol, max_steps, out, info)
    if info[K.I_STATUS] != K.STATUS_OK:
        return -4
    return int(info[K.I_CRIT])


@njit(cache=True, nogil=True)
def _keep_jit(M, info, P, res):
    res[R_TORQUE] = M
    res[R_T1] = info[K.I_T_DEPLOYED]
    res[R_P_HUB] = info[K.I_POWER_PEAK]
    res[R_P_FLY] = info[K.I_POWER_F_PEAK]
    res[R_P_MOTOR] = info[K.I_POWER_M_PEAK]
    res[R_E_HUB] = info[K.I_ENERGY_HUB]
    res[R_E_MOTOR] = info[K.I_ENERGY_M]
    res[R_OMEGA_MIN] = info[K.I_OMEGA_MIN]
    res[R_T_END] = info[K.I_T_REACHED]
    if P[K.P_JF] > 0.0:
        w_end = P[K.P_WF0] - info[K.I_INT_M] / P[K.P_JF]
        res[R_OMEGA_F_MAX] = max(abs(P[K.P_WF0]), abs(w_end))


@njit(cache=True, nogil=True)
def search_cell_jit(y0, P, C, Kc, t_max, rtol, atol, max_steps, tol, M_guess, M_cap, res):
    """Least successful M_max of one cell by bracketing and bisection (fills ``res``)."""
    info = np.zeros(K.I_SIZE)
    for i in range(R_SIZE):
        res[i] = np.nan
    res[R_FOUND] = 0.0
    res[R_MONOTONE] = 1.0
    runs = 0
    # no torque at all?
    code = judged_run_jit(0.0, y0, P, C, Kc, t_max, rtol, atol, max_steps, info)
    runs += 1
    if code == K.CRIT_SUCCESS:
        res[R_FOUND] = 1.0
        _keep_jit(0.0, info, P, res)
        res[R_LOW] = np.nan
        res[R_LOW_OUTCOME] = K.CRIT_NONE
        res[R_RUNS] = runs
        return
    lo = 0.0
    lo_code = code
    hi = -1.0
    M = M_guess
    # bracket
    while runs < MAX_RUNS:
        code = judged_run_jit(M, y0, P, C, Kc, t_max, rtol, atol, max_steps, info)
        runs += 1
        if code == K.CRIT_SUCCESS:
            hi = M
            _keep_jit(M, info, P, res)
            if lo > 0.0 or M < 1e-12 * M_guess:
                break
            M *= 0.5
        else:
            lo = M
            lo_code = code
            if hi > 0.0:
                break
            if M > M_cap:
                break
            M *= 2.0
    if hi < 0.0:
        res[R_LOW] = lo
        res[R_LOW_OUTCOME] = lo_code
        res[R_RUNS] = runs
        return
    # bisect: lo fails, hi succeeds
    while hi - lo > tol * hi and runs < MAX_RUNS:
        mid = 0.5 * (lo + hi)
        code = judged_run_jit(mid, y0, P, C, Kc, t_max, rtol, atol, max_steps, info)
        runs += 1
        if code == K.CRIT_SUCCESS:
            hi = mid
            _keep_jit(mid, info, P, res)
        else:
            lo = mid
            lo_code = code
    res[R_FOUND] = 1.0
    res[R_LOW] = lo
    res[R_LOW_OUTCOME] = lo_code
    # monotonicity probes: above hi all succeed, below lo all fail
    for j in range(PROBE_FACTORS.shape[0]):
        code = judged_run_jit(
            hi * PROBE_FACTORS[j], y0, P, C, Kc, t_max, rtol, atol, max_steps, info
        )
        runs += 1
        if code != K.CRIT_SUCCESS:
            res[R_MONOTONE] = 0.0
    if lo > 0.0:
        for j in range(LOW_PROBE_FACTORS.shape[0]):
            code = judged_run_jit(
                lo * LOW_PROBE_FACTORS[j], y0, P, C, Kc, t_max, rtol, atol, max_steps, info
            )
            runs += 1
            if code == K.CRIT_SUCCESS:
                res[R_MONOTONE] = 0.0
    res[R_RUNS] = runs
