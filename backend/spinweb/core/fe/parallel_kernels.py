"""The FE step on several threads: :func:`advance_part_jit`, one thread's share of
:func:`spinweb.core.fe.kernels.advance_jit` (docs/fe.md, "Threads").

The nodes are split into ``T`` contiguous ranges, one per thread. Thread ``t`` owns its nodes
and copies its elements into arrays of its own at the start of a call
(:func:`gather_elements_jit`): first those with both nodes its own, in their order, then the
few it shares with another thread. Its own elements go through the serial kernel's cable loop
(:func:`~spinweb.core.fe.kernels.cable_forces_jit` on those arrays: no index list, no
ownership test); the shared ones follow in a short loop (:func:`shared_forces_jit`: each of
the two threads adds the force to its own node only; the damping's bookkeeping and state
belong to the owner of the element's first node). The lift-off, contact and friction of its
nodes with their share of the rigid body's sums, and, once the hub rate is known, the update
of its nodes are the serial kernel's own loops too (``contact_sums*_jit``,
``update_nodes*_jit``, in IEEE order or fast-math as the serial kernel picks them), run on
views of the thread's nodes numbered from 0 (numba compiles a loop from 0 without its
negative-index check).

Two barriers per step (:mod:`spinweb.core.fe.atomics`): after the sums (every thread then adds
the parts in the same order and solves the hub's rate itself, so every thread has the same
rate to the bit), and after the update, split: a thread arrives when its nodes are updated,
computes its own elements of the next step (they read its own nodes only) and waits only
before the shared ones, which read the neighbours' nodes. In a step where nodes join the rigid
body, each thread sums the merge's terms over its nodes (:func:`merge_sum_jit`; the serial
kernel computes the sum only in those steps) before the first barrier when they joined at the
last update (every thread knows that alike), or after it, behind a third barrier, when they
join in this step's contact pass. Each thread books the energy of its nodes and elements; the
driver adds the threads' parts. So the arithmetic of a step is the serial kernel's but for the
order of the sums over nodes and elements: the two agree to rounding, step by step, and on one
thread they are the same to the bit.

Undamped runs (``beta = 0``) keep the serial kernel (the slack/taut switch correction of the
undamped path couples the two nodes of a switching element within a step).
"""

from __future__ import annotations

import math

import numpy as np

from .._numba import njit
from ..control_kernels import prescribes_rate_jit
from .atomics import barrier_arrive_jit, barrier_jit, barrier_wait_jit
from .element_kernels import (
    FAST,
    damped_force_jit,
    elastic_force_jit,
    slack_dissipation_jit,
)
from .kernels import (
    H_ARM_LENGTH,
    H_CAPTURES,
    H_DISS_CAPTURE,
    H_DISS_DAMPING,
    H_DISS_FRICTION,
    H_DISS_MASS,
    H_FRICTION_PENDING,
    H_IMPULSE,
    H_IMPULSE_ABS,
    H_J,
    H_JOINING,
    H_MASS_PENDING,
    H_OMEGA,
    H_OMEGA0,
    H_OMEGA_PREV,
    H_RELEASES,
    H_SWITCHED,
    H_THETA,
    H_TORQUE,
    H_WORK,
    H_WORK_ABS,
    cable_forces_jit,
    contact_sums_damped_jit,
    contact_sums_jit,
    hub_rate_jit,
    merge_sum_jit,
    update_nodes_damped_jit,
    update_nodes_jit,
)

# rows of the threads' exchange array ``red`` (T, R_SIZE): one row per thread, 128 bytes apart
R_I_ATT = 0
R_L_ATT = 1
R_TAU = 2
R_I_FREE = 3
R_L_FREE = 4
R_MERGE = 5  # sum m d^2 / r^2 of the rigid body's members (merge_loss_jit's B)
R_JOIN_NOW = 6  # nodes stuck by friction in this step's contact pass
R_JOIN_NEXT = 7  # nodes captured in this step's update (they merge at the next step)
R_SIZE = 16
# per-thread results of a call (T, A_SIZE), added by the driver
A_DAMP = 0
A_MASS = 1
A_FRIC = 2
A_CAP = 3
A_MASS_PENDING = 4
A_FRIC_PENDING = 5
A_CAPTURES = 6
A_RELEASES = 7
A_SIZE = 8
# element sides: which of its nodes the thread owns
SIDE_A = 1
SIDE_B = 2


@njit(nogil=True, cache=True)
def gather_elements_jit(elem, l0, kel, ez, use_ez, fdprev, elist, n, pe, pl0, pkel, pez, pfd):
    """Copy the ``n`` elements ``elist`` (their nodes, rest lengths, stiffnesses, offsets and
    damping states) into a thread's own contiguous arrays, in that order."""
    for k in range(n):
        e = elist[k]
        pe[k, 0] = elem[e, 0]
        pe[k, 1] = elem[e, 1]
        pl0[k] = l0[e]
        pkel[k] = kel[e]
        if use_ez:
            pez[k] = ez[e]
        pfd[k] = fdprev[e]


@njit(nogil=True, cache=True, fastmath=FAST)
def shared_forces_jit(x, v, pe, pl0, pkel, pez, use_ez, beta, force, pfd, dt, side, k0, k1):
    """:func:`~spinweb.core.fe.kernels.cable_forces_jit`'s loop over the elements ``k0`` to
    ``k1`` of a thread's own arrays (:func:`gather_elements_jit`), those it shares with another
    thread: each adds the force only to the node ``side`` marks as the thread's; the damping's
    state and dissipation belong to the owner of node ``a``. Returns the dissipation sum of
    the thread's (the caller books ``dt / 2`` of it)."""
    damped = beta > 0.0
    diss = 0.0
    ends = pe.view(np.uint32)  # node indices as unsigned: no negative-index wraparound
    for k in range(k0, k1):
        sd = side[k]
        a = ends[k, 0]
        b = ends[k, 1]
        dx = x[b, 0] - x[a, 0]
        dy = x[b, 1] - x[a, 1]
        dz = x[b, 2] - x[a, 2]
        if use_ez:
            dz += pez[k]
        l2 = dx * dx + dy * dy + dz * dz
        L0 = pl0[k]
        own_a = (sd & SIDE_A) != 0
        if l2 > L0 * L0:
            f, il = elastic_force_jit(l2, L0, pkel[k])
            if damped:
                ux = v[b, 0] - v[a, 0]
                uy = v[b, 1] - v[a, 1]
                uz = v[b, 2] - v[a, 2]
                p = pfd[k] if own_a else 0.0
                f, fd, d_own = damped_force_jit(
                    f, il, dx, dy, dz, ux, uy, uz, beta * pkel[k], p, dt, diss
                )
                if own_a:
                    diss = d_own
                    pfd[k] = fd
            fx = f * dx
            fy = f * dy
            fz = f * dz
            if own_a:
                force[a, 0] += fx
                force[a, 1] += fy
                force[a, 2] += fz
            if (sd & SIDE_B) != 0:
                force[b, 0] -= fx
                force[b, 1] -= fy
                force[b, 2] -= fz
        elif damped and own_a:
            p = pfd[k]
            if p != 0.0:
                ux = v[b, 0] - v[a, 0]
                uy = v[b, 1] - v[a, 1]
                uz = v[b, 2] - v[a, 2]
                diss = slack_dissipation_jit(dx, dy, dz, ux, uy, uz, p, dt, diss)
                pfd[k] = 0.0
    return diss


@njit(nogil=True, cache=True)
def advance_part_jit(
    tid,
    nthreads,
    ctl,
    red,
    acc,
    node_range,
    n_inner,
    elist,
    side,
    n_elem,
    pe,
    pl0,
    pkel,
    pez,
    pfd,
    x,
    v,
    vprev,
    mass,
    inv_mass,
    flag,
    elem,
    l0,
    kel,
    ez,
    use_ez,
    beta,
    force,
    hub,
    ctrl,
    dt,
    nsteps,
    r_h,
    hold,
    cmass,
    mu,
    t0,
    fdprev,
    fric,
):
    """Thread ``tid`` of ``nthreads``'s share of ``nsteps`` steps of
    :func:`~spinweb.core.fe.kernels.advance_jit` (same arguments after ``pfd``).

    ``ctl`` (``atomics.B_SIZE``, int64 zeros) is the threads' barrier, ``red`` (T, R_SIZE)
    their exchange rows; ``node_range[tid]`` is the range of the thread's nodes,
    ``elist[tid, :n_elem[tid]]`` its elements, the first ``n_inner[tid]`` with both nodes its
    own, with ``side[tid, k]`` the ``SIDE_*`` bits of the nodes it owns. ``pe`` (T, W, 2),
    ``pl0``, ``pkel``, ``pez``, ``pfd`` (T, W) are the threads' own copies of their elements'
    arrays (scratch: filled here, the damping states written back to ``fdprev`` at the end).
    Thread 0 writes the hub's state at the end; each thread writes its energy terms and counts
    to ``acc[tid]`` (the ``A_*`` entries), which the caller adds to ``hub`` (thread 0 starts
    from the hub's own sums). Returns the number of steps done.
    """
    n_lo = node_range[tid, 0]
    n_hi = node_range[tid, 1]
    my_inner = n_inner[tid]
    my_ne = n_elem[tid]
    my_elem = elist[tid]
    my_side = side[tid]
    my_pe = pe[tid]
    my_l0 = pl0[tid]
    my_kel = pkel[tid]
    my_ez = pez[tid]
    my_fd = pfd[tid]
    gather_elements_jit(
        elem, l0, kel, ez, use_ez, fdprev, my_elem, my_ne, my_pe, my_l0, my_kel, my_ez, my_fd
    )
    # the thread's nodes as views numbered from 0: the loops over them index from 0, which
    # numba compiles without its negative-index check (1.4x faster than a range n_lo..n_hi)
    nn = n_hi - n_lo
    nx = x[n_lo:n_hi]
    nv = v[n_lo:n_hi]
    nvp = vprev[n_lo:n_hi]
    nm = mass[n_lo:n_hi]
    nim = inv_mass[n_lo:n_hi]
    nfl = flag[n_lo:n_hi]
    nf = force[n_lo:n_hi]
    nfr = fric[n_lo:n_hi]
    # the thread's own elements (both nodes its own): the serial kernel's cable loop on them
    in_pe = my_pe[:my_inner]
    in_l0 = my_l0[:my_inner]
    in_kel = my_kel[:my_inner]
    in_ez = my_ez[:my_inner]
    in_fd = my_fd[:my_inner]
    theta = hub[H_THETA]
    om = hub[H_OMEGA]
    J = hub[H_J]
    prescribed = prescribes_rate_jit(ctrl)
    omega_0 = hub[H_OMEGA0]
    arm_length = hub[H_ARM_LENGTH]
    work = hub[H_WORK]
    work_abs = hub[H_WORK_ABS]
    torque = hub[H_TORQUE]
    switched = hub[H_SWITCHED]
    impulse = hub[H_IMPULSE]
    impulse_abs = hub[H_IMPULSE_ABS]
    lead = tid == 0
    # the thread's energy terms and counts; thread 0 carries the sums so far
    captures = hub[H_CAPTURES] if lead else 0.0
    releases = hub[H_RELEASES] if lead else 0.0
    d_damp = hub[H_DISS_DAMPING] if lead else 0.0
    d_mass = hub[H_DISS_MASS] if lead else 0.0
    d_fric = hub[H_DISS_FRICTION] if lead else 0.0
    d_cap = hub[H_DISS_CAPTURE] if lead else 0.0
    pending = hub[H_MASS_PENDING] if lead else 0.0
    pending_f = hub[H_FRICTION_PENDING] if lead else 0.0
    damp_free = cmass > 0.0
    friction = mu < math.inf
    joining = hub[H_JOINING] != 0.0  # nodes joined the rigid body at the last update
    omp = hub[H_OMEGA_PREV]
    I_prev = 0.0
    rnd = 0
    arrived = False  # at the barrier after the last update, not yet waited there
    row = red[tid]
    done = 0
    for step in range(nsteps):
        t = t0 + step * dt
        # 1. cable forces on the thread's nodes: first its own elements (its own nodes only,
        # so they need not wait for the others' update: the serial kernel's loop on its
        # arrays), then those it shares
        d_damp += cable_forces_jit(
            x, v, in_pe, in_l0, in_kel, in_ez, use_ez, beta, force, in_fd, dt
        )
        if arrived:  # the others' nodes are updated
            rnd = barrier_wait_jit(ctl, nthreads, rnd)
            arrived = False
            for u in range(nthreads):
                if red[u, R_JOIN_NEXT] != 0.0:
                    joining = True
        if my_ne > my_inner:
            diss = shared_forces_jit(
                x,
                v,
                my_pe,
                my_l0,
                my_kel,
                my_ez,
                use_ez,
                beta,
                force,
                my_fd,
                dt,
                my_side,
                my_inner,
                my_ne,
            )
            d_damp += 0.5 * dt * diss
        # 2. lift-off and the thread's share of the rigid body's sums (the serial kernel's
        # loop on the views of the thread's nodes)
        merge_now = joining  # nodes joined at the last update: every thread knows it alike
        if damp_free:
            sums = contact_sums_damped_jit(
                nx, nv, nm, nfl, nf, nfr, dt, hold, om, omp, J, I_prev, mu, True, d_cap, d_fric
            )
        else:
            sums = contact_sums_jit(
                nx, nv, nm, nfl, nf, nfr, dt, hold, om, omp, J, I_prev, mu, False, d_cap, d_fric
            )
        I_att, L_att, tau, I_free, L_free, released, d_cap, d_fric, join_now = sums
        releases += released
        om2 = om * om
        # merge_loss_jit's sum over the thread's members, before the barrier when known now
        row[R_MERGE] = merge_sum_jit(nx, nv, nm, nfl, nn, om, dt) if merge_now else 0.0
        row[R_I_ATT] = I_att
        row[R_L_ATT] = L_att
        row[R_TAU] = tau
        row[R_I_FREE] = I_free
        row[R_L_FREE] = L_free
        row[R_JOIN_NOW] = 1.0 if join_now else 0.0
        rnd = barrier_jit(ctl, nthreads, rnd)
        I_att = 0.0
        L_att = 0.0
        tau = 0.0
        I_free = 0.0
        L_free = 0.0
        for u in range(nthreads):
            I_att += red[u, R_I_ATT]
            L_att += red[u, R_L_ATT]
            tau += red[u, R_TAU]
            I_free += red[u, R_I_FREE]
            L_free += red[u, R_L_FREE]
            if red[u, R_JOIN_NOW] != 0.0:
                joining = True
        if joining:  # (every thread alike) merge_loss_jit
            if not merge_now:  # joined in this step's contact pass: the sum now, then meet
                row[R_MERGE] = merge_sum_jit(nx, nv, nm, nfl, nn, om, dt)
                rnd = barrier_jit(ctl, nthreads, rnd)
            if lead:
                B = 0.0
                for u in range(nthreads):
                    B += red[u, R_MERGE]
                if B > 0.0:
                    om_chord = math.sin(om * dt) / dt
                    dL = L_att - I_att * om_chord
                    d_cap += 0.5 * (B - dL * dL / (J + I_att))
            joining = False
        # 3. hub rate at the next half step (every thread alike: the same rate to the bit)
        w, torque = hub_rate_jit(
            ctrl, t, dt, om, J, I_att, L_att, tau, prescribed, omega_0, arm_length, switched != 0.0
        )
        I_prev = I_att
        alpha_body = (torque + tau) / (J + I_att)
        wm = 0.5 * (om + w)
        work += torque * wm * dt
        work_abs += abs(torque * wm) * dt
        impulse += torque * dt
        impulse_abs += abs(torque) * dt
        if not math.isfinite(w):
            om = w
            break
        # 4. update of the thread's nodes (the serial kernel's loop on their views)
        dth = w * dt
        c = math.cos(dth)
        s = math.sin(dth)
        cd = cmass * dt
        om_free = L_free / I_free if I_free > 0.0 else 0.0
        if step == nsteps - 1:
            for i in range(nn):
                nvp[i, 0] = nv[i, 0]
                nvp[i, 1] = nv[i, 1]
                nvp[i, 2] = nv[i, 2]
        d_fric += pending_f
        if damp_free:
            upd = update_nodes_damped_jit(
                nx, nv, nm, nim, nfl, nf, nfr, dt, cd, om_free, r_h, friction, mu, c, s, w, om,
                om2, alpha_body, d_cap,
            )  # fmt: skip
        else:
            upd = update_nodes_jit(
                nx, nv, nm, nim, nfl, nf, nfr, dt, cd, om_free, r_h, friction, mu, c, s, w, om,
                om2, alpha_body, d_cap,
            )  # fmt: skip
        s_old, s_new, d_cap, caught, join_next, pending_f = upd
        captures += caught
        if damp_free:
            d_mass += 0.5 * cmass * dt * (s_old + pending)
            pending = s_new
        row[R_JOIN_NEXT] = 1.0 if join_next else 0.0
        # the others may start the next step's own elements before this thread is through
        barrier_arrive_jit(ctl, nthreads)
        arrived = True
        theta += dth
        omp = om
        om = w
        done += 1
    if arrived:
        rnd = barrier_wait_jit(ctl, nthreads, rnd)
        for u in range(nthreads):
            if red[u, R_JOIN_NEXT] != 0.0:
                joining = True
    # the damping states back to the caller's array, each by the thread that owns it
    for k in range(my_ne):
        if k < my_inner or (my_side[k] & SIDE_A) != 0:
            fdprev[my_elem[k]] = my_fd[k]
    a = acc[tid]
    a[A_DAMP] = d_damp
    a[A_MASS] = d_mass
    a[A_FRIC] = d_fric
    a[A_CAP] = d_cap
    a[A_MASS_PENDING] = pending
    a[A_FRIC_PENDING] = pending_f
    a[A_CAPTURES] = captures
    a[A_RELEASES] = releases
    if lead:
        hub[H_THETA] = theta
        hub[H_OMEGA] = om
        hub[H_OMEGA_PREV] = omp
        hub[H_WORK] = work
        hub[H_WORK_ABS] = work_abs
        hub[H_TORQUE] = torque
        hub[H_IMPULSE] = impulse
        hub[H_IMPULSE_ABS] = impulse_abs
        hub[H_JOINING] = 1.0 if joining else 0.0
    return done
