"""Events of the analytical model: their functions g (an event fires when g falls from > 0
to <= 0 within a step) and their location by the Illinois method on the dense output."""

from __future__ import annotations

import math

from .._numba import njit
from ..control import C_LAW, C_UNTIL_FRACTION, LAW_SCHEDULED
from .dense import dense_jit
from .layout import (
    COILED,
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
    K_ENABLED,
    K_OMEGA_MIN,
    NEV,
    P_DEPLOYED_FRACTION,
    P_H,
    P_L0,
    P_RH,
)
from .model import arm_length_jit, release_value_jit

EVENT_XTOL = 1e-13  # relative time tolerance of event location (times t scale)
EVENT_MAXITER = 100  # Illinois iterations at most


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def events_jit(t, y, mode, s, sched_off, P, C, K, t1, g):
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
        g[E_RELEASE] = release_value_jit(t, y, s, sched_off, P, C)
    if int(C[C_LAW]) == LAW_SCHEDULED and not sched_off:
        g[E_SCHED] = C[C_UNTIL_FRACTION] * P[P_H] - L
    g[E_REVERSAL] = y[0]
    g[E_DEPLOYED] = P[P_DEPLOYED_FRACTION] * P[P_H] - L
    if K[K_ENABLED] > 0.5:
        g[E_CRIT_W] = abs(y[0]) - K[K_OMEGA_MIN]
        if math.isfinite(t1):
            g[E_CRIT_L] = L - P[P_DEPLOYED_FRACTION] * P[P_H]


@njit(cache=True, nogil=True, error_model="numpy")
def locate_jit(k, rc, t_old, h, t_hi, g_lo, g_hi, mode, s, sched_off, P, C, K, t1, g, yb):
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
        events_jit(m, yb, mode, s, sched_off, P, C, K, t1, g)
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
