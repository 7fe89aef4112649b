"""The per-element physics of the FE step, shared by the serial kernel
(:func:`spinweb.core.fe.kernels.advance_jit`) and the threaded one
(:func:`spinweb.core.fe.parallel_kernels.advance_part_jit`).

Each function here is compiled into its caller (numba ``inline="always"``): it takes one
element's scalars and returns scalars, allocating nothing, so the callers' loops compile to
what they were when the code was written out in each of them. The functions take no arrays:
an array passed to an inlined function costs an atomic reference count per call in numba
0.68 (8x slower cable loop). The callers own the loops, the loads and stores, the sums and
the ownership rules (which thread adds which force, books which energy). The numpy
twin (:mod:`spinweb.core.fe.reference`) stays a separate implementation of the same physics.
"""

from __future__ import annotations

import math

from .._numba import njit

# fast-math without 'nnan'/'ninf': non-finite values must survive to the instability check
FAST = {"nsz", "arcp", "contract", "afn", "reassoc"}


@njit(inline="always", nogil=True, cache=True, fastmath=FAST)
def elastic_force_jit(l2, L0, k):
    """The elastic force per unit chord of a taut element (``l2 > L0^2``), Eq. 30:
    ``k (1 - l0 / l)`` [N/m] clamped at 0, and ``1 / l`` [1/m]: ``(f, il)``."""
    il = 1.0 / math.sqrt(l2)
    return max(k * (1.0 - L0 * il), 0.0), il


@njit(inline="always", nogil=True, cache=True, fastmath=FAST)
def damped_force_jit(f, il, dx, dy, dz, ux, uy, uz, bk, p, dt, diss):
    """Add the stiffness-proportional damping ``bk = beta k`` [N s/m] to a taut element's
    elastic force ``f`` per unit chord (:func:`elastic_force_jit`), the chord ``d`` [m]
    changing at ``u = v_b - v_a`` [m/s]: ``(f, fd, diss)``.

    ``f`` is clamped at 0 (no compression); ``fd`` is its damping part (``f`` minus the
    elastic part, so the clamp is counted), the element's new damping state; ``diss`` is the
    sum given plus the step's dissipation term ``fd du + p (du - dt |u|^2)``, ``du = d . u``,
    ``p`` the last step's ``fd`` (the caller books ``dt / 2`` of the sum,
    :func:`spinweb.core.fe.kernels.cable_forces_jit`). The sum is added to here, not by the
    caller: so the compiled arithmetic, fused multiply-adds included, is the one the kernels
    had with the loop written out (main's results to the bit).
    """
    du = dx * ux + dy * uy + dz * uz
    fe = f
    f = max(f + bk * du * il * il, 0.0)
    fd = f - fe
    diss += fd * du + p * (du - dt * (ux * ux + uy * uy + uz * uz))
    return f, fd, diss


@njit(inline="always", nogil=True, cache=True, fastmath=FAST)
def slack_dissipation_jit(dx, dy, dz, ux, uy, uz, p, dt, diss):
    """``diss`` plus the dissipation term of an element that went slack with the damping
    force ``p`` of the last step, which still pairs with ``v^{n-1/2}``:
    ``p (du - dt |u|^2)`` (:func:`damped_force_jit`)."""
    du = dx * ux + dy * uy + dz * uz
    return diss + p * (du - dt * (ux * ux + uy * uy + uz * uz))
