"""The 4th-order dense output of the Dormand-Prince pair at any time in a step (its
coefficients are computed by the driver from the stages, :mod:`.tableau`)."""

from __future__ import annotations

from .._numba import njit
from .layout import (
    NY,
)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def dense_jit(rc, t_old, h, t, out):
    """Evaluate the DOPRI5 dense output at t in [t_old, t_old + h]."""
    th = (t - t_old) / h
    th1 = 1.0 - th
    for i in range(NY):
        out[i] = rc[0, i] + th * (rc[1, i] + th1 * (rc[2, i] + th * (rc[3, i] + th1 * rc[4, i])))
