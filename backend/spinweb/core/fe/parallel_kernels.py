"""The FE step on several threads: :func:`advance_part_jit`, one thread's share of
:func:`spinweb.core.fe.kernels.advance_jit` (docs/fe.md, "Threads").

The nodes are split into ``T`` contiguous ranges, one per thread. Thread ``t`` owns its nodes:
it computes the forces of every element with a node in its part (an element across two parts
is computed by both threads, each adding the force to its own node only; the damping's
bookkeeping and state ``fdprev`` belong to the owner of the element's first node), then the
lift-off and contact of its nodes and their share of the rigid body's sums, and, after the hub
rate is known, the update of its nodes. Two spin barriers per step
(:func:`spinweb.core.fe.atomics.barrier_jit`) separate the phases: after the sums (every
thread then adds the parts in the same order and solves the hub's rate itself, so every thread
has the same rate to the bit), and after the update (the next step's forces read the
neighbours' positions). Each thread books the energy of its nodes and elements; the driver
adds the threads' parts. So the arithmetic of a step is the serial kernel's but for the order
of the sums over nodes and elements: the two agree to rounding, step by step.

Undamped runs (``beta = 0``) keep the serial kernel (the slack/taut switch correction of the
undamped path couples the two nodes of a switching element within a step).
"""

from __future__ import annotations

import math

from .._numba import njit
from ..control_kernels import prescribed_rate_jit, prescribes_rate_jit, torque_terms_jit
from .atomics import barrier_jit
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
    LIFT_OFF_NOISE,
    MERGE_TOL,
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


@njit(nogil=True, cache=True, fastmath=FAST)
def part_forces_jit(
    x, v, elem, l0, kel, ez, use_ez, beta, force, fdprev, dt, elist, side, n_inner, n
):
    """:func:`~spinweb.core.fe.kernels.cable_forces_jit` over the ``n`` elements ``elist``:
    the first ``n_inner`` with both nodes the thread's (the serial loop), the others adding
    the force only to the node ``side`` marks as the thread's, the damping's energy and
    ``fdprev`` only where the thread owns the first node. Returns that energy [J]."""
    damped = beta > 0.0
    diss = 0.0
    for k in range(n_inner):
        e = elist[k]
        a = elem[e, 0]
        b = elem[e, 1]
        dx = x[b, 0] - x[a, 0]
        dy = x[b, 1] - x[a, 1]
        dz = x[b, 2] - x[a, 2]
        if use_ez:
            dz += ez[e]
        l2 = dx * dx + dy * dy + dz * dz
        L0 = l0[e]
        if l2 > L0 * L0:
            f, il = elastic_force_jit(l2, L0, kel[e])
            if damped:
                ux = v[b, 0] - v[a, 0]
                uy = v[b, 1] - v[a, 1]
                uz = v[b, 2] - v[a, 2]
                f, fd, diss = damped_force_jit(
                    f, il, dx, dy, dz, ux, uy, uz, beta * kel[e], fdprev[e], dt, diss
                )
                fdprev[e] = fd
            fx = f * dx
            fy = f * dy
            fz = f * dz
            force[a, 0] += fx
            force[a, 1] += fy
            force[a, 2] += fz
            force[b, 0] -= fx
            force[b, 1] -= fy
            force[b, 2] -= fz
        elif damped:
            p = fdprev[e]
            if p != 0.0:
                ux = v[b, 0] - v[a, 0]
                uy = v[b, 1] - v[a, 1]
                uz = v[b, 2] - v[a, 2]
                diss = slack_dissipation_jit(dx, dy, dz, ux, uy, uz, p, dt, diss)
                fdprev[e] = 0.0
    for k in range(n_inner, n):
        e = elist[k]
        sd = side[k]
        a = elem[e, 0]
        b = elem[e, 1]
        dx = x[b, 0] - x[a, 0]
        dy = x[b, 1] - x[a, 1]
        dz = x[b, 2] - x[a, 2]
        if use_ez:
            dz += ez[e]
        l2 = dx * dx + dy * dy + dz * dz
        L0 = l0[e]
        own_a = (sd & SIDE_A) != 0
        if l2 > L0 * L0:
            f, il = elastic_force_jit(l2, L0, kel[e])
            if damped:
                ux = v[b, 0] - v[a, 0]
                uy = v[b, 1] - v[a, 1]
                uz = v[b, 2] - v[a, 2]
                p = fdprev[e] if own_a else 0.0
                f, fd, d_own = damped_force_jit(
                    f, il, dx, dy, dz, ux, uy, uz, beta * kel[e], p, dt, diss
                )
                if own_a:  # the damping's state and energy belong to node a's owner
                    diss = d_own
                    fdprev[e] = fd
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
            p = fdprev[e]
            if p != 0.0:  # went slack: last step's damping force still pairs with v^{n-1/2}
                ux = v[b, 0] - v[a, 0]
                uy = v[b, 1] - v[a, 1]
                uz = v[b, 2] - v[a, 2]
                diss = slack_dissipation_jit(dx, dy, dz, ux, uy, uz, p, dt, diss)
                fdprev[e] = 0.0
    return 0.5 * dt * diss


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
    :func:`~spinweb.core.fe.kernels.advance_jit` (same arguments after ``n_elem``).

    ``ctl`` (``atomics.B_SIZE``, int64 zeros) is the threads' barrier, ``red`` (T, R_SIZE)
    their exchange rows; ``node_range[tid]`` is the range of the thread's nodes,
    ``elist[tid, :n_elem[tid]]`` its elements, the first ``n_inner[tid]`` with both nodes its
    own, with ``side[tid, k]`` the ``SIDE_*`` bits of the nodes it owns. Thread 0 writes the
    hub's state at the end; each thread writes its energy terms and counts to ``acc[tid]``
    (the ``A_*`` entries), which the caller adds to ``hub`` (thread 0 starts from the hub's
    own sums). Returns the number of steps done.
    """
    n_lo = node_range[tid, 0]
    n_hi = node_range[tid, 1]
    my_inner = n_inner[tid]
    my_elem = elist[tid]
    my_side = side[tid]
    my_ne = n_elem[tid]
    theta = hub[H_THETA]
    om = hub[H_OMEGA]
    J = hub[H_J]
    prescribed = prescribes_rate_jit(ctrl)
    omega_0 = hub[H_OMEGA0]
    arm_length = hub[H_ARM_LENGTH]
    rh2 = r_h * r_h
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
    done = 0
    for step in range(nsteps):
        t = t0 + step * dt
        # 1. cable forces on the thread's nodes
        d_damp += part_forces_jit(
            x,
            v,
            elem,
            l0,
            kel,
            ez,
            use_ez,
            beta,
            force,
            fdprev,
            dt,
            my_elem,
            my_side,
            my_inner,
            my_ne,
        )
        # 2. lift-off and the thread's share of the rigid body's sums
        I_att = 0.0
        L_att = 0.0
        tau = 0.0
        I_free = 0.0
        L_free = 0.0
        B = 0.0
        join_now = False
        om2 = om * om
        om_chord = math.sin(om * dt) / dt
        tol = MERGE_TOL * abs(om_chord)
        for i in range(n_lo, n_hi):
            fl = flag[i]
            xi = x[i, 0]
            yi = x[i, 1]
            if fl == 1:
                r = math.sqrt(xi * xi + yi * yi)
                fr = (force[i, 0] * xi + force[i, 1] * yi) / r
                if fr > (hold - 1.0) * mass[i] * om2 * r + LIFT_OFF_NOISE:
                    flag[i] = 0
                    releases += 1.0
                    fl = 0
            elif fl >= 3:
                r = math.sqrt(xi * xi + yi * yi)
                mi = mass[i]
                fr = (force[i, 0] * xi + force[i, 1] * yi) / r
                if fl == 3:
                    wn = (xi * v[i, 1] - yi * v[i, 0]) / (r * r)
                else:
                    wn = om
                normal = -fr - mi * wn * wn * r
                if normal < -LIFT_OFF_NOISE:
                    flag[i] = 0
                    releases += 1.0
                    fl = 0
                elif fl == 3:
                    normal = max(normal, 0.0)
                    ft = (xi * force[i, 1] - yi * force[i, 0]) / r
                    st = r * wn + dt * ft / mi - r * (2.0 * om - omp)
                    sz = v[i, 2] + dt * force[i, 2] / mi
                    sn = math.sqrt(st * st + sz * sz)
                    if sn <= mu * normal * dt * (1.0 / mi + r * r / (J + I_prev)):
                        flag[i] = 4
                        fl = 4
                        d_cap += 0.5 * mi * v[i, 2] * v[i, 2]
                        join_now = True
                    else:
                        gn = mu * normal
                        gt = -gn * st / sn
                        force[i, 0] -= gt * yi / r
                        force[i, 1] += gt * xi / r
                        force[i, 2] -= gn * sz / sn
                        tau -= r * gt
                        gz = -gn * sz / sn
                        d_fric -= 0.5 * dt * (gt * r * (wn - om) + gz * v[i, 2])
                        fric[i, 0] = gt
                        fric[i, 1] = gz
                        continue
            if fl == 0:
                if damp_free:
                    I_free += mass[i] * (xi * xi + yi * yi)
                    L_free += mass[i] * (xi * v[i, 1] - yi * v[i, 0])
                continue
            r2i = xi * xi + yi * yi
            lzi = xi * v[i, 1] - yi * v[i, 0]
            I_att += mass[i] * r2i
            L_att += mass[i] * lzi
            tau += xi * force[i, 1] - yi * force[i, 0]
            if fl != 2:  # merge_loss_jit's sum over the members (tied nodes left out)
                d = lzi - r2i * om_chord
                if abs(d) > tol * r2i:
                    B += mass[i] * d * d / r2i
        row = red[tid]
        row[R_I_ATT] = I_att
        row[R_L_ATT] = L_att
        row[R_TAU] = tau
        row[R_I_FREE] = I_free
        row[R_L_FREE] = L_free
        row[R_MERGE] = B
        row[R_JOIN_NOW] = 1.0 if join_now else 0.0
        rnd = barrier_jit(ctl, nthreads, rnd)
        I_att = 0.0
        L_att = 0.0
        tau = 0.0
        I_free = 0.0
        L_free = 0.0
        B = 0.0
        for u in range(nthreads):
            I_att += red[u, R_I_ATT]
            L_att += red[u, R_L_ATT]
            tau += red[u, R_TAU]
            I_free += red[u, R_I_FREE]
            L_free += red[u, R_L_FREE]
            B += red[u, R_MERGE]
            if red[u, R_JOIN_NOW] != 0.0:
                joining = True
        if joining:
            if lead and B > 0.0:  # merge_loss_jit
                dL = L_att - I_att * om_chord
                d_cap += 0.5 * (B - dL * dL / (J + I_att))
            joining = False
        # 3. hub rate at the next half step (every thread alike: the same rate to the bit)
        rhs = J * om + L_att + dt * tau
        if prescribed:
            w = prescribed_rate_jit(ctrl, t + 0.5 * dt, omega_0)[0]
            torque = (J * w + I_att * math.sin(w * dt) / dt - rhs) / dt
        else:
            m_a, m_b = torque_terms_jit(ctrl, t, arm_length, switched != 0.0)
            cM = -0.5 * m_b
            M0 = m_a + 0.5 * m_b * om
            target = rhs + dt * M0
            w = om
            for _it in range(8):
                g = J * w + I_att * math.sin(w * dt) / dt + dt * cM * w - target
                gp = J + I_att * math.cos(w * dt) + dt * cM
                dw = g / gp
                w -= dw
                if abs(dw) <= 1e-15 * (abs(w) + 1e-300):
                    break
            torque = M0 - cM * w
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
        # 4. update of the thread's nodes
        dth = w * dt
        c = math.cos(dth)
        s = math.sin(dth)
        cd = cmass * dt
        om_free = L_free / I_free if I_free > 0.0 else 0.0
        last = step == nsteps - 1
        d_fric += pending_f
        pending_f = 0.0
        s_old = 0.0
        s_new = 0.0
        join_next = False
        for i in range(n_lo, n_hi):
            if last:
                vprev[i, 0] = v[i, 0]
                vprev[i, 1] = v[i, 1]
                vprev[i, 2] = v[i, 2]
            if flag[i] == 0:
                im = dt * inv_mass[i]
                if damp_free:
                    rx = v[i, 0] + om_free * x[i, 1]
                    ry = v[i, 1] - om_free * x[i, 0]
                    rz = v[i, 2]
                    mi = mass[i]
                    s_old += mi * (rx * v[i, 0] + ry * v[i, 1] + rz * v[i, 2])
                    v[i, 0] += force[i, 0] * im - cd * rx
                    v[i, 1] += force[i, 1] * im - cd * ry
                    v[i, 2] += force[i, 2] * im - cd * rz
                    s_new += mi * (rx * v[i, 0] + ry * v[i, 1] + rz * v[i, 2])
                else:
                    v[i, 0] += force[i, 0] * im
                    v[i, 1] += force[i, 1] * im
                    v[i, 2] += force[i, 2] * im
                x[i, 0] += dt * v[i, 0]
                x[i, 1] += dt * v[i, 1]
                x[i, 2] += dt * v[i, 2]
                r2 = x[i, 0] * x[i, 0] + x[i, 1] * x[i, 1]
                if r2 < rh2:
                    lz = x[i, 0] * v[i, 1] - x[i, 1] * v[i, 0]
                    r = math.sqrt(r2)
                    mi = mass[i]
                    loss = v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1] - lz * lz / rh2
                    if r > 0.0:
                        sc = r_h / r
                        x[i, 0] *= sc
                        x[i, 1] *= sc
                    else:
                        x[i, 0] = r_h
                    wn = lz / rh2
                    v[i, 0] = -wn * x[i, 1]
                    v[i, 1] = wn * x[i, 0]
                    if friction:
                        flag[i] = 3
                        d_cap += 0.5 * mi * loss
                    else:
                        d_cap += 0.5 * mi * (loss + v[i, 2] * v[i, 2])
                        join_next = True
                        v[i, 2] = 0.0
                        flag[i] = 1
                    captures += 1.0
            elif flag[i] == 3:
                xo = x[i, 0]
                yo = x[i, 1]
                r2 = xo * xo + yo * yo
                lz0 = xo * v[i, 1] - yo * v[i, 0]
                vz0 = v[i, 2]
                lz = lz0 + dt * inv_mass[i] * (xo * force[i, 1] - yo * force[i, 0])
                sa = min(max(lz * dt / r2, -1.0), 1.0)
                ca = math.sqrt(1.0 - sa * sa)
                xn = ca * xo - sa * yo
                yn = sa * xo + ca * yo
                v[i, 0] = (xn - xo) / dt
                v[i, 1] = (yn - yo) / dt
                v[i, 2] += dt * inv_mass[i] * force[i, 2]
                x[i, 0] = xn
                x[i, 1] = yn
                x[i, 2] += dt * v[i, 2]
                if fric[i, 0] != 0.0 or fric[i, 1] != 0.0:
                    rs = math.sqrt(r2)
                    pending_f -= 0.5 * dt * (fric[i, 0] * (lz / rs - rs * w) + fric[i, 1] * v[i, 2])
                    fric[i, 0] = 0.0
                    fric[i, 1] = 0.0
                if (lz0 / r2 - om) * (lz / r2 - w) * r2 + vz0 * v[i, 2] < 0.0:
                    flag[i] = 4
                    d_cap += 0.5 * mass[i] * v[i, 2] * v[i, 2]
                    join_next = True
            else:
                if flag[i] == 4:
                    xo = x[i, 0]
                    yo = x[i, 1]
                    r = math.sqrt(xo * xo + yo * yo)
                    mi = mass[i]
                    fr = (force[i, 0] * xo + force[i, 1] * yo) / r
                    ft = (xo * force[i, 1] - yo * force[i, 0]) / r
                    need_t = mi * r * alpha_body - ft
                    need_z = -force[i, 2]
                    normal = max(-fr - mi * om2 * r, 0.0)
                    if need_t * need_t + need_z * need_z > (mu * normal) ** 2:
                        flag[i] = 3
                xo = x[i, 0]
                yo = x[i, 1]
                xn = c * xo - s * yo
                yn = s * xo + c * yo
                v[i, 0] = (xn - xo) / dt
                v[i, 1] = (yn - yo) / dt
                v[i, 2] = 0.0
                x[i, 0] = xn
                x[i, 1] = yn
            force[i, 0] = 0.0
            force[i, 1] = 0.0
            force[i, 2] = 0.0
        if damp_free:
            d_mass += 0.5 * cmass * dt * (s_old + pending)
            pending = s_new
        red[tid, R_JOIN_NEXT] = 1.0 if join_next else 0.0
        rnd = barrier_jit(ctl, nthreads, rnd)
        for u in range(nthreads):
            if red[u, R_JOIN_NEXT] != 0.0:
                joining = True
        theta += dth
        omp = om
        om = w
        done += 1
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
