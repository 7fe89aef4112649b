"""The control laws in compiled form: the one definition of the hub torque.

Every solver takes its torque from here: the analytical integrator
(:mod:`spinweb.core.analytical.model`, and through it the sizing search), the FE kernel
(:mod:`spinweb.core.fe.kernels`) and :meth:`spinweb.core.control.Control.torque_at`.

A torque law is affine in the hub rate at a given time, ``M = a + b omega_h``, so that a solver
that needs the torque implicitly (the FE step takes the droop law at the mid-step rate) can
solve for it. :func:`torque_terms_jit` returns ``(a, b)``; :func:`torque_jit` the torque itself.
The ``spin_up`` law prescribes the hub rate instead (:func:`prescribed_rate_jit`); its torque
is an output of the dynamics.

The packed array ``C`` is :meth:`spinweb.core.control.Control.pack`; its layout (``C_*``) is
defined in :mod:`spinweb.core.control`.
"""

from __future__ import annotations

from ._numba import njit
from .control import (
    C_LAW,
    C_OFF_TIME,
    C_OMEGA_MAX,
    C_RAMP_TIME,
    C_TABLE,
    C_TABLE_COUNT,
    C_TABLE_VARIABLE,
    C_TORQUE,
    C_TORQUE_MAX,
    LAW_DROOP,
    LAW_SCHEDULED,
    LAW_SPIN_UP,
    LAW_TABLE,
    TABLE_TIME,
)


@njit(cache=True, nogil=True, inline="always")
def torque_terms_jit(C, t, L, switched):
    """``(a, b)`` of the torque law at time ``t`` [s]: ``M = a + b omega_h`` [N m].

    ``L`` is the deployed arm length [m] (for laws scheduled on it); ``switched`` is true once
    the ``scheduled`` law has switched off (L reached its fraction of H).

    * ``none`` and ``spin_up``: ``(0, 0)`` (spin_up's torque is what the prescribed rate takes);
    * ``droop`` (Eq. 7): ``(M_max, -M_max / omega_max)`` before ``off_time``, ``(0, 0)`` after;
    * ``scheduled``: ``(torque, 0)`` until switched, ``(0, 0)`` after;
    * ``table``: ``(M(x), 0)``, the table interpolated at ``x = t`` or ``x = L``
      (:func:`table_torque_jit`).
    """
    law = int(C[C_LAW])
    if law == LAW_DROOP:
        if t >= C[C_OFF_TIME]:
            return 0.0, 0.0
        tm = C[C_TORQUE_MAX]
        return tm, -tm / C[C_OMEGA_MAX]
    if law == LAW_SCHEDULED:
        if switched:
            return 0.0, 0.0
        return C[C_TORQUE], 0.0
    if law == LAW_TABLE:
        x = t if int(C[C_TABLE_VARIABLE]) == TABLE_TIME else L
        return table_torque_jit(C, x), 0.0
    return 0.0, 0.0


@njit(cache=True, nogil=True)
def table_torque_jit(C, x):
    """The table law's torque [N m] at abscissa ``x`` (t [s] or L [m]): linear between the
    knots ``C[C_TABLE : C_TABLE + K]``, the end value held before the first and after the
    last knot."""
    n = int(C[C_TABLE_COUNT])
    k0 = C_TABLE
    m0 = C_TABLE + n
    if x <= C[k0]:
        return C[m0]
    if x >= C[k0 + n - 1]:
        return C[m0 + n - 1]
    lo = 0
    hi = n - 1
    while hi - lo > 1:  # C[k0 + lo] < x < C[k0 + hi]
        mid = (lo + hi) // 2
        if C[k0 + mid] <= x:
            lo = mid
        else:
            hi = mid
    x0 = C[k0 + lo]
    w = (x - x0) / (C[k0 + hi] - x0)
    return C[m0 + lo] + w * (C[m0 + hi] - C[m0 + lo])


@njit(cache=True, nogil=True, inline="always")
def torque_jit(C, t, omega, L, switched):
    """Hub torque [N m] of a torque law at time ``t``, hub rate ``omega`` [rad/s] and arm
    length ``L`` [m] (0 for ``spin_up``, whose torque is an output)."""
    a, b = torque_terms_jit(C, t, L, switched)
    return a + b * omega


@njit(cache=True, nogil=True, inline="always")
def prescribed_rate_jit(C, t, omega_0):
    """``spin_up``: the prescribed ``(omega_h, d omega_h / dt)`` at time ``t``: linear from
    ``omega_0`` (the hub rate at t = 0) to ``omega_max`` over ``ramp_time``, then held."""
    ramp = C[C_RAMP_TIME]
    if t < ramp:
        rate = (C[C_OMEGA_MAX] - omega_0) / ramp
        return omega_0 + rate * t, rate
    return C[C_OMEGA_MAX], 0.0


@njit(cache=True, nogil=True, inline="always")
def prescribes_rate_jit(C):
    """True when the law prescribes the hub rate (``spin_up``) rather than the torque."""
    return int(C[C_LAW]) == LAW_SPIN_UP
