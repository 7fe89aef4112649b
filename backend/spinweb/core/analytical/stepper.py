"""The error norm of a Dormand-Prince step and the starting step size."""

from __future__ import annotations

import math

import numpy as np

from .._numba import njit
from .layout import (
    NY,
)
from .model import rhs_jit


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def err_norm_jit(v, sc):
    acc = 0.0
    for i in range(NY):
        e = v[i] / sc[i]
        acc += e * e
    return math.sqrt(acc / NY)


@njit(cache=True, nogil=True, error_model="numpy")
def initial_step_jit(t, y, f0, mode, s, sched_off, P, C, atol, rtol, h_max):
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
    rhs_jit(t + h0, y1, mode, s, sched_off, P, C, f1)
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
