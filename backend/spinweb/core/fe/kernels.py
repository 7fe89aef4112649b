"""Compiled kernels of the explicit FE solver (numba, ``nogil``, cached).

One step of :func:`advance_jit` (central difference, positions at integer steps ``x^n``,
velocities at half steps ``v^{n-1/2}``):

1. **Cables.** Corotational truss with the no-compression law (Eq. 30):
   ``N = max(k (l - l0) + beta k dl/dt, 0)`` for ``l > l0`` else 0, ``k = E A / l0``,
   along the current chord (central forces, so angular momentum is conserved exactly).
   Undamped (``beta = 0``), an element between free nodes that switched between slack and
   taut gets a chord impulse that cancels the scheme's energy error of the switch
   (:func:`switch_impulses_jit`; docs/fe.md, "Chatter").
2. **Lift-off.** A node in contact stays on the hub while the cables do not pull it off:
   it is released when the outward radial cable force exceeds ``(hold - 1) m omega^2 r``
   (``hold = 1``: the hub holds a wound node against its own centrifugal force and lets it go
   as soon as the cables pull it outward; docs/fe.md, "Hold of the coil").
   With friction (``mu`` finite), a node re-captured after the start is in Coulomb contact:
   it lifts off when the normal force ``N = -f_r - m w_n^2 r`` turns negative, slides
   (flag 3) under the friction ``mu N`` against its slip, the reaction going into the hub's
   torque, and sticks (flag 4, part of the rigid body) when that friction stops the slip.
3. **Hub.** Hub and attached (tied or in contact) nodes rotate as one rigid body. With
   ``I = sum m r^2`` of the attached nodes, the step solves
   ``J_h w + I sin(w dt) / dt = J_h w_prev + sum m (x^n x v^{n-1/2})_z + dt (M + tau)``
   for the new rate ``w`` (a few Newton iterations), ``tau`` the cables' torque on the
   attached nodes. This is the discrete angular momentum balance of the constrained
   leapfrog, so ``L = J_h w + sum m (x x v)_z`` changes exactly by ``M dt`` per step, contact
   events included. The torque law (:mod:`spinweb.core.control_kernels`, shared with the
   analytical model) is taken at the mid-step rate ``(w_prev + w) / 2``; ``spin_up``
   prescribes the rate, ramping from the rate at t = 0 as in the analytical model.
4. **Update.** Free nodes: ``v += dt F / m - c dt (v - Omega e_z x x)``, ``x += dt v``, with
   the mass damping ``c`` (``cmass``, 1/s, usually 0) acting on the motion relative to the
   free nodes' own rigid rotation ``Omega = L_free / I_free`` (no moment about z).
   Attached nodes: rotated by ``w dt`` (so they stay on the hub surface), ``v`` = chord
   velocity. A free node that ends inside the hub sticks (coil-back): it is put on the
   surface and keeps its angular momentum about the axis, the hub absorbs the rest at the
   next step (perfectly inelastic); with friction it slides from there. A sliding node is
   turned about the axis by its tangential impulse (``x x v`` exact), moves freely in z.
   Steps 2 and 4 are each one source (:func:`_contact_sums`, :func:`_update_nodes`) compiled
   twice: in IEEE order for the runs without mass damping (bit for bit what they gave when
   these loops were written out here) and with fast-math for the runs with it (fused
   multiply-adds: they round differently; docs/benchmarks.md, "FE").
5. **Bookkeeping.** The energy each mechanism dissipates (cable damping, mass damping,
   friction, captures and merges with the rigid body) and the torque's impulse ``sum M dt``
   are accumulated in ``hub`` as scalar sums inside the loops above, paired with the
   velocities as the scheme's energy is, so that ``K + U + D - E0 - W`` is the scheme's own
   error (docs/fe.md, "Numerical error").
"""

from __future__ import annotations

import math

import numpy as np

from .._numba import njit
from ..control_kernels import prescribed_rate_jit, prescribes_rate_jit, torque_terms_jit
from .element_kernels import (
    FAST,
    damped_force_jit,
    elastic_force_jit,
    slack_dissipation_jit,
)

# hub state array
H_THETA = 0  # hub angle at x^n [rad]
H_OMEGA = 1  # hub rate at the last half step [rad/s]
H_OMEGA_PREV = 2  # hub rate one half step earlier [rad/s]
H_J = 3  # J_h [kg m^2]
H_WORK = 4  # work of the torque, sum M w dt [J]
H_WORK_ABS = 5  # sum |M w| dt [J]
H_TORQUE = 6  # torque of the last step [N m]
H_SWITCHED = 7  # 1 once the scheduled law has switched off
H_CAPTURES = 8  # count of nodes that stuck to the hub
H_RELEASES = 9  # count of nodes that lifted off
H_OMEGA0 = 10  # hub rate at t = 0 [rad/s] (the spin_up ramp starts there)
H_ARM_LENGTH = 11  # mean arm length L last measured by the solver [m] (laws scheduled on L)
# energy dissipated by the model's mechanisms, accumulated step by step [J] (docs/fe.md,
# "Numerical error"), and the torque's impulse for the angular-momentum balance
H_DISS_DAMPING = 12  # stiffness-proportional damping of the cables
H_DISS_MASS = 13  # mass damping of the free nodes' relative motion
H_DISS_FRICTION = 14  # Coulomb friction heat of sliding nodes
H_DISS_CAPTURE = 15  # perfectly inelastic captures onto the hub and merges with its body
H_MASS_PENDING = 16  # the mass damping's last-step term, booked at the next step [J]
H_IMPULSE = 17  # sum M dt [N m s]
H_IMPULSE_ABS = 18  # sum |M| dt [N m s]
H_FRICTION_PENDING = 19  # the friction's last-step term, booked at the next step [J]
H_JOINING = 20  # 1 when nodes were captured at the last update (they merge at the next step)
H_SIZE = 21

LIFT_OFF_NOISE = 1e-8  # [N] least outward pull that lifts a node off (rounding of cables at rest)
# relative rate difference below which an attached node counts as already on the rigid body
# (its merge energy, ~ I w^2 1e-20, is left out, and the division with it)
MERGE_TOL = 1e-10

# diagnostics output
D_KINETIC = 0
D_STRAIN = 1
D_ANGMOM = 2
D_TAUT = 3  # elements in tension (internal hub elements left out)
D_COUNTED = 4  # elements counted for the taut fraction
D_HUB_TENSION = 5  # sum of tensions of elements from an attached to a free node
D_OMEGA = 6  # hub rate at x^n (extrapolated from the half steps)
D_SIZE = 7


@njit(nogil=True, cache=True, fastmath=FAST)
def cable_forces_jit(x, v, elem, l0, kel, ez, use_ez, beta, force, fdprev, dt):
    """Add the truss forces (Eq. 30, with stiffness-proportional damping ``beta``) to ``force``;
    return the energy the damping dissipates in this step [J].

    ``f = k (1 - l0 / l)`` per unit chord vector for ``l > l0``; equal and opposite on the two
    nodes, along the chord. With ``use_ez`` the chord's z gets the element's offset ``ez``
    (held groups, :meth:`Model.grouped`).

    The dissipation is booked so that it balances the scheme's own energy (the one
    :func:`diagnostics_jit` reports): with the damping part ``fd`` of the force per unit chord
    (``f`` minus the elastic part, so the no-compression clamp is counted), the step at ``x^n``
    dissipates ``dt/2 (fd^n d^n + fd^{n-1} d^{n-1}) . (v_b - v_a)^{n-1/2}`` with the chord one
    step back ``d^{n-1} = d^n - dt (v_b - v_a)``. ``fdprev`` (E,) holds each element's ``fd``
    of the last step (0 when slack or undamped) and is updated here.

    The node indices are read as unsigned (``elem`` holds indices ``>= 0``): numba then
    leaves out the test for a negative index (wraparound) at each of the loop's 18 accesses
    to ``x``, ``v`` and ``force`` by node (about as much time as the energy booking takes,
    docs/benchmarks.md, "FE"); the arithmetic is unchanged.
    """
    E = elem.shape[0]
    damped = beta > 0.0
    diss = 0.0
    ends = elem.view(np.uint32)  # node indices as unsigned: no negative-index wraparound
    for e in range(E):
        a = ends[e, 0]
        b = ends[e, 1]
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
            if p != 0.0:  # went slack: last step's damping force still pairs with v^{n-1/2}
                ux = v[b, 0] - v[a, 0]
                uy = v[b, 1] - v[a, 1]
                uz = v[b, 2] - v[a, 2]
                diss = slack_dissipation_jit(dx, dy, dz, ux, uy, uz, p, dt, diss)
                fdprev[e] = 0.0
    return 0.5 * dt * diss


@njit(nogil=True, cache=True)
def merge_sum_jit(x, v, mass, flag, n, om, dt):
    """The sum ``B = sum m d^2 / r^2`` [kg m^2/s^2] of :func:`merge_loss_jit` over the first
    ``n`` nodes (the threaded kernel adds each thread's): ``d = (x x v)_z - r^2 sin(om dt)/dt``
    of each member of the rigid body that is not moving with it (tied nodes, flag 2, and
    free and sliding ones are left out)."""
    om_chord = math.sin(om * dt) / dt
    tol = MERGE_TOL * abs(om_chord)  # rate difference of a member that is only rounding
    B = 0.0
    for i in range(n):
        fl = flag[i]
        if fl == 0 or fl == 2 or fl == 3:
            continue
        r2 = x[i, 0] * x[i, 0] + x[i, 1] * x[i, 1]
        d = x[i, 0] * v[i, 1] - x[i, 1] * v[i, 0] - r2 * om_chord
        if abs(d) > tol * r2:
            B += mass[i] * d * d / r2
    return B


@njit(nogil=True, cache=True)
def merge_loss_jit(x, v, mass, flag, J, I_att, L_att, om, dt):
    """Energy [J] lost when nodes join the rigid body (hub and attached nodes) this step: the
    kinetic energy of the members' and the hub's rates about their common rate,
    ``sum I_k (w_k - w_c)^2 / 2``, from sums about the body's own rate. A member that moved with
    the body through the last update has the rate of its chord velocity, ``sin(om dt) / dt``,
    and adds nothing (tied nodes are left out); the sums ``I_att``, ``L_att`` include the
    joining nodes. Called only in steps where nodes join (exact for several at once)."""
    B = merge_sum_jit(x, v, mass, flag, x.shape[0], om, dt)
    if B <= 0.0:
        return 0.0
    om_chord = math.sin(om * dt) / dt
    dL = L_att - I_att * om_chord
    return 0.5 * (B - dL * dL / (J + I_att))


@njit(inline="always", nogil=True, cache=True)
def coil_back_jit(x, v, mass, flag, i, r_h, friction):
    """Coil-back of the free node ``i`` that ended inside the hub (radius ``r_h`` [m]): put on
    the surface, keeping its angular momentum about z; with ``friction`` it slides there
    (flag 3, its axial velocity kept), else it sticks (flag 1, axial velocity 0) and merges
    with the rigid body at the next step. Returns the kinetic energy lost now [J]: the radial
    velocity, the tangential speed ``lz/r -> lz/r_h`` and (sticking) the axial velocity."""
    rh2 = r_h * r_h
    r2 = x[i, 0] * x[i, 0] + x[i, 1] * x[i, 1]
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
        return 0.5 * mi * loss
    lost = 0.5 * mi * (loss + v[i, 2] * v[i, 2])
    v[i, 2] = 0.0
    flag[i] = 1
    return lost


@njit(inline="always", nogil=True, cache=True)
def _contact_sums(
    x, v, mass, flag, force, fric, dt, hold, om, omp, J, I_prev, mu, damp_free, d_cap, d_fric
):  # fmt: skip
    """Step 2 of :func:`advance_jit` (compiled into the two functions below): the lift-off of
    nodes in contact, the Coulomb friction of re-captured ones (their friction force added to
    ``force``, kept in ``fric`` for the booking), and the rigid body's sums. Returns
    ``(I_att, L_att, tau, I_free, L_free, released, d_cap, d_fric, joined)``: the attached
    nodes' ``sum m r^2`` [kg m^2], ``sum m (x x v)_z`` [kg m^2/s] and the cables' torque on
    them [N m]; the same two sums of the free nodes (``damp_free`` only, for the mass
    damping's rigid rotation); the count of nodes that lifted off; ``d_cap`` and ``d_fric``
    plus this step's capture loss and friction heat [J]; whether nodes join the rigid body."""
    I_att = 0.0
    L_att = 0.0
    tau = 0.0
    I_free = 0.0
    L_free = 0.0
    released = 0.0
    joined = False
    om2 = om * om
    for i in range(x.shape[0]):
        fl = flag[i]
        xi = x[i, 0]
        yi = x[i, 1]
        if fl == 1:
            r = math.sqrt(xi * xi + yi * yi)
            fr = (force[i, 0] * xi + force[i, 1] * yi) / r
            if fr > (hold - 1.0) * mass[i] * om2 * r + LIFT_OFF_NOISE:
                flag[i] = 0
                released += 1.0
                fl = 0
        elif fl >= 3:
            # friction contact of a re-captured node: unilateral normal force, Coulomb slip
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
                released += 1.0
                fl = 0
            elif fl == 3:
                normal = max(normal, 0.0)
                ft = (xi * force[i, 1] - yi * force[i, 0]) / r
                # trial slip at the next half step, the hub's rate extrapolated
                st = r * wn + dt * ft / mi - r * (2.0 * om - omp)
                sz = v[i, 2] + dt * force[i, 2] / mi
                sn = math.sqrt(st * st + sz * sz)
                # slip the friction can take out in a step, the hub's recoil included
                if sn <= mu * normal * dt * (1.0 / mi + r * r / (J + I_prev)):
                    flag[i] = 4  # friction holds it: it sticks, the hub takes its momentum
                    fl = 4
                    # the slip left is taken out inelastically: its axial velocity now,
                    # its rate about the body's in the merge below
                    d_cap += 0.5 * mi * v[i, 2] * v[i, 2]
                    joined = True
                else:
                    gn = mu * normal
                    gt = -gn * st / sn
                    force[i, 0] -= gt * yi / r
                    force[i, 1] += gt * xi / r
                    force[i, 2] -= gn * sz / sn
                    tau -= r * gt  # the reaction on the hub
                    # heat, paired as the scheme's energy is: this step's and the last
                    # step's friction force (booked there) with the slip at n - 1/2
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
        I_att += mass[i] * (xi * xi + yi * yi)
        L_att += mass[i] * (xi * v[i, 1] - yi * v[i, 0])
        tau += xi * force[i, 1] - yi * force[i, 0]
    return I_att, L_att, tau, I_free, L_free, released, d_cap, d_fric, joined


@njit(nogil=True, cache=True)
def contact_sums_jit(
    x, v, mass, flag, force, fric, dt, hold, om, omp, J, I_prev, mu, damp_free, d_cap, d_fric
):  # fmt: skip
    """:func:`_contact_sums` in IEEE order: the runs without mass damping, bit for bit."""
    return _contact_sums(
        x, v, mass, flag, force, fric, dt, hold, om, omp, J, I_prev, mu, damp_free, d_cap, d_fric
    )


@njit(nogil=True, cache=True, fastmath=FAST)
def contact_sums_damped_jit(
    x, v, mass, flag, force, fric, dt, hold, om, omp, J, I_prev, mu, damp_free, d_cap, d_fric
):  # fmt: skip
    """:func:`_contact_sums` with fast-math: the runs with mass damping
    (:func:`update_nodes_damped_jit`)."""
    return _contact_sums(
        x, v, mass, flag, force, fric, dt, hold, om, omp, J, I_prev, mu, damp_free, d_cap, d_fric
    )


@njit(inline="always", nogil=True, cache=True)
def _update_nodes(
    x, v, mass, inv_mass, flag, force, fric, dt, cd, om_free, r_h, friction, mu, c, s, w, om,
    om2, alpha_body, d_cap
):  # fmt: skip
    """Step 4 of :func:`advance_jit`, the nodes' update (compiled into the two functions
    below). Free nodes: ``v += dt F / m - cd (v - om_free e_z x x)`` (``cd = c dt``, the mass
    damping, 0 without), ``x += dt v``, coil-back (:func:`coil_back_jit`). Sliding nodes turned
    about the axis by their tangential impulse. Attached nodes rotated by the hub's ``w dt``
    (``c``, ``s``: its cosine and sine), a gripped one (flag 4) set to slide when it needs more
    than ``mu N``. The force is zeroed. Returns ``(s_old, s_new, d_cap, caught, joined,
    pending_f)``: the sums ``sum m r . v`` over the free nodes of the relative velocity
    ``r = v^{n-1/2} - om_free e_z x x^n`` with the velocity before and after (the mass
    damping's dissipation), ``d_cap`` plus the energy lost in captures [J], their count,
    whether nodes join the rigid body at the next step, and the friction heat booked at the
    next step [J]."""
    rh2 = r_h * r_h
    s_old = 0.0
    s_new = 0.0
    caught = 0.0
    joined = False
    pending_f = 0.0
    damp_free = cd > 0.0
    for i in range(x.shape[0]):
        if flag[i] == 0:
            im = dt * inv_mass[i]
            xi = x[i, 0]  # the node in locals: loaded and stored once
            yi = x[i, 1]
            vx = v[i, 0]
            vy = v[i, 1]
            vz = v[i, 2]
            if damp_free:
                rx = vx + om_free * yi
                ry = vy - om_free * xi
                rz = vz
                mi = mass[i]
                s_old += mi * (rx * vx + ry * vy + rz * vz)
                vx += force[i, 0] * im - cd * rx
                vy += force[i, 1] * im - cd * ry
                vz += force[i, 2] * im - cd * rz
                s_new += mi * (rx * vx + ry * vy + rz * vz)
            else:
                vx += force[i, 0] * im
                vy += force[i, 1] * im
                vz += force[i, 2] * im
            v[i, 0] = vx
            v[i, 1] = vy
            v[i, 2] = vz
            xi += dt * vx
            yi += dt * vy
            x[i, 0] = xi
            x[i, 1] = yi
            x[i, 2] += dt * vz
            if xi * xi + yi * yi < rh2:
                d_cap += coil_back_jit(x, v, mass, flag, i, r_h, friction)
                caught += 1.0
                joined = joined or not friction
        elif flag[i] == 3:
            # sliding on the surface: the tangential impulse turns it about the axis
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
            if fric[i, 0] != 0.0 or fric[i, 1] != 0.0:  # this step's friction force ...
                rs = math.sqrt(r2)
                pending_f -= (
                    0.5 * dt * (fric[i, 0] * (lz / rs - rs * w) + fric[i, 1] * v[i, 2])
                )  # ... with the slip it leaves, booked at the next step
                fric[i, 0] = 0.0
                fric[i, 1] = 0.0
            # slip reversed within the step (the friction, with the hub's recoil, took it
            # out): the node sticks; the body takes its momentum at the next step
            if (lz0 / r2 - om) * (lz / r2 - w) * r2 + vz0 * v[i, 2] < 0.0:
                flag[i] = 4
                d_cap += 0.5 * mass[i] * v[i, 2] * v[i, 2]  # (merges at the next step)
                joined = True
        else:
            if flag[i] == 4:
                # sticking by friction: slips at the next step if it needs more than mu N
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
    return s_old, s_new, d_cap, caught, joined, pending_f


@njit(nogil=True, cache=True)
def update_nodes_jit(
    x, v, mass, inv_mass, flag, force, fric, dt, cd, om_free, r_h, friction, mu, c, s, w, om,
    om2, alpha_body, d_cap
):  # fmt: skip
    """:func:`_update_nodes` in IEEE order: the runs without mass damping, bit for bit."""
    return _update_nodes(
        x, v, mass, inv_mass, flag, force, fric, dt, cd, om_free, r_h, friction, mu, c, s, w,
        om, om2, alpha_body, d_cap,
    )  # fmt: skip


@njit(nogil=True, cache=True, fastmath=FAST)
def update_nodes_damped_jit(
    x, v, mass, inv_mass, flag, force, fric, dt, cd, om_free, r_h, friction, mu, c, s, w, om,
    om2, alpha_body, d_cap
):  # fmt: skip
    """:func:`_update_nodes` with fast-math (fused multiply-adds, sums reassociated): the runs
    with mass damping, which round differently from the same arithmetic done in order."""
    return _update_nodes(
        x, v, mass, inv_mass, flag, force, fric, dt, cd, om_free, r_h, friction, mu, c, s, w,
        om, om2, alpha_body, d_cap,
    )  # fmt: skip


SWITCH_BAND = 1e-12  # relative band of l^2 about l0^2 in which a switch is not yet counted


@njit(nogil=True, cache=True, fastmath=FAST)
def switch_forces_jit(x, elem, l0, kel, ez, use_ez, force, cross, active):
    """:func:`cable_forces_jit` without damping, listing the slack/taut switches for
    :func:`switch_impulses_jit` (undamped runs).

    Row 0 of ``cross`` (4, E) holds 1 for an element taut at the last call, 0 slack, plus 2
    while a correction is pending. The elements that switched since the last call (row 0 gets
    + 4) or have a correction pending are written to ``active``; returns their number. A
    switch to within ``SWITCH_BAND`` of ``l0^2`` (rounding: the fold's cables lie at their rest
    length) waits until the element is clearly on the new side; its error is that small.
    """
    E = elem.shape[0]
    n_active = 0
    ends = elem.view(np.uint32)  # as in cable_forces_jit
    for e in range(E):
        a = ends[e, 0]
        b = ends[e, 1]
        dx = x[b, 0] - x[a, 0]
        dy = x[b, 1] - x[a, 1]
        dz = x[b, 2] - x[a, 2]
        if use_ez:
            dz += ez[e]
        l2 = dx * dx + dy * dy + dz * dz
        L0 = l0[e]
        taut = l2 > L0 * L0
        bit = 1.0 if taut else 0.0
        code = cross[0, e]
        if code != bit:  # switched (0 <-> 1) or a correction pending (2, 3)
            pending = code >= 2.0
            if pending or abs(l2 - L0 * L0) > SWITCH_BAND * L0 * L0:
                active[n_active] = e
                n_active += 1
                was = 1.0 if code == 1.0 or code == 3.0 else 0.0
                cross[0, e] = bit + (2.0 if pending else 0.0) + (4.0 if was != bit else 0.0)
        if taut:
            f, _il = elastic_force_jit(l2, L0, kel[e])
            fx = f * dx
            fy = f * dy
            fz = f * dz
            force[a, 0] += fx
            force[a, 1] += fy
            force[a, 2] += fz
            force[b, 0] -= fx
            force[b, 1] -= fy
            force[b, 2] -= fz
    return n_active


@njit(nogil=True, cache=True)
def switch_state_jit(x, v, elem, l0, ez, use_ez, dt, cross):
    """Start :func:`switch_forces_jit`'s state ``cross`` (4, E): each element's slack/taut
    state one step back, at ``x - dt v`` (where the free leapfrog and the hub's rotation put
    the nodes), nothing pending."""
    for e in range(elem.shape[0]):
        a = elem[e, 0]
        b = elem[e, 1]
        dx = x[b, 0] - x[a, 0] - dt * (v[b, 0] - v[a, 0])
        dy = x[b, 1] - x[a, 1] - dt * (v[b, 1] - v[a, 1])
        dz = x[b, 2] - x[a, 2] - dt * (v[b, 2] - v[a, 2])
        if use_ez:
            dz += ez[e]
        cross[0, e] = 1.0 if dx * dx + dy * dy + dz * dz > l0[e] * l0[e] else 0.0
        cross[1, e] = 0.0
        cross[2, e] = 0.0
        cross[3, e] = 0.0


SWITCH_FEEDBACK = 0.3  # a switch's correction is fed back while its error exceeds this share


@njit(nogil=True, cache=True)
def switch_impulses_jit(
    x, v, flag, inv_mass, elem, l0, kel, ez, use_ez, cross, active, n_active, force, dt, impulse
):
    """Energy-consistent slack/taut switches (docs/fe.md, "Chatter"): add to ``force`` the
    chord impulses that cancel the central-difference energy error of the switches.

    The scheme conserves ``H = K(v^{n-1/2}, v^{n+1/2}) + U(x^n)`` exactly for linear springs:
    per element and step ``H`` changes by the trapezoid error
    ``T = dU - dd . (F^{n-1} + F^n) / 2`` of the element's force over its chord change ``dd``,
    zero for a quadratic ``U``. Across the kink of the no-compression law it is ``-k a b / 2``
    for a step from ``l - l0 = -a`` to ``+b`` and ``+k a b / 2`` back: each switch is an impact
    the scheme gets wrong, with a net gain (chatter). For an element between two free nodes
    that switched in the last step, a force ``N`` along the chord (equal and opposite: momentum
    and angular momentum stay exact) is added whose own trapezoid terms over this step and the
    next, ``-N q / 2 + c N^2 / 2``, cancel ``T`` (``q``: the chord's change over both steps,
    the next one predicted from the cable forces; ``c = dt^2 (1/m_a + 1/m_b)``). At the next
    step the realized error (``T`` with the forces applied, less what was predicted) is
    cancelled the same way, and so on while it exceeds ``SWITCH_FEEDBACK`` of the switch's
    own error. Where ``N`` cannot take the energy out (more than the pair's relative motion
    along the chord holds) it stops that motion and carries the rest. Elements with a node on
    the hub are left as they are. The corrections of one step are computed from the cable
    forces alone, then applied (independent of the element order).

    ``cross[:, e]``: state code (:func:`switch_forces_jit`), the force ``N`` of the last step
    [N], the energy still to cancel [J], the switch's own error [J]; ``impulse`` (E,) scratch.
    """
    for k in range(n_active):
        e = active[k]
        a = elem[e, 0]
        b = elem[e, 1]
        code = cross[0, e]
        switched = code >= 4.0
        if switched:
            code -= 4.0
        taut = 1.0 if code == 1.0 or code == 3.0 else 0.0
        N_prev = cross[1, e]
        due = cross[2, e]
        first = cross[3, e]
        cross[0, e] = taut
        cross[1, e] = 0.0
        cross[2, e] = 0.0
        cross[3, e] = 0.0
        impulse[k] = 0.0
        if flag[a] != 0 or flag[b] != 0:
            continue
        dx = x[b, 0] - x[a, 0]
        dy = x[b, 1] - x[a, 1]
        dz = x[b, 2] - x[a, 2]
        if use_ez:
            dz += ez[e]
        wx = v[b, 0] - v[a, 0]
        wy = v[b, 1] - v[a, 1]
        wz = v[b, 2] - v[a, 2]
        px = dx - dt * wx  # the chord one step back (free nodes moved by dt v)
        py = dy - dt * wy
        pz = dz - dt * wz
        L0 = l0[e]
        ln = math.sqrt(dx * dx + dy * dy + dz * dz)
        lp = math.sqrt(px * px + py * py + pz * pz)
        if ln < 1e-3 * L0 or lp < 1e-3 * L0:
            continue
        k_e = kel[e]
        sn = max(ln - L0, 0.0)
        sp = max(lp - L0, 0.0)
        fp = (k_e * sp + N_prev) / lp  # force per chord length applied one step back
        fn = k_e * sn / ln  # elastic force per chord length now
        T = 0.5 * k_e * (sn * sn - sp * sp) - 0.5 * dt * (
            wx * (fp * px + fn * dx) + wy * (fp * py + fn * dy) + wz * (fp * pz + fn * dz)
        )
        D = T - due  # energy error not yet cancelled [J]
        if switched:
            first = abs(D)
        elif abs(D) <= SWITCH_FEEDBACK * first:
            continue
        if D == 0.0:
            continue
        im_a = inv_mass[a]
        im_b = inv_mass[b]
        # relative velocity at n + 1/2 under the cable forces
        ux = wx + dt * (force[b, 0] * im_b - force[a, 0] * im_a)
        uy = wy + dt * (force[b, 1] * im_b - force[a, 1] * im_a)
        uz = wz + dt * (force[b, 2] * im_b - force[a, 2] * im_a)
        il = 1.0 / ln
        qm = dt * (wx * dx + wy * dy + wz * dz) * il
        qp = dt * (ux * dx + uy * dy + uz * dz) * il
        q = qm + qp
        c2 = dt * dt * (im_a + im_b)
        disc = q * q - 8.0 * c2 * D
        if disc < 0.0:
            N = q / (2.0 * c2)  # the most it can take out: the pair's chord motion stopped
        else:
            N = (q - math.copysign(math.sqrt(disc), q)) / (2.0 * c2)
        left = -D + 0.5 * N * q - 0.5 * c2 * N * N  # not cancelled (0 unless disc < 0)
        cross[0, e] = taut + 2.0
        cross[1, e] = N
        cross[2, e] = -0.5 * N * qp + 0.5 * c2 * N * N + left
        cross[3, e] = first
        impulse[k] = N * il
    for k in range(n_active):
        f = impulse[k]
        if f == 0.0:
            continue
        e = active[k]
        a = elem[e, 0]
        b = elem[e, 1]
        dx = x[b, 0] - x[a, 0]
        dy = x[b, 1] - x[a, 1]
        dz = x[b, 2] - x[a, 2]
        if use_ez:
            dz += ez[e]
        force[a, 0] += f * dx
        force[a, 1] += f * dy
        force[a, 2] += f * dz
        force[b, 0] -= f * dx
        force[b, 1] -= f * dy
        force[b, 2] -= f * dz


@njit(inline="always", nogil=True, cache=True)
def hub_rate_jit(ctrl, t, dt, om, J, I_att, L_att, tau, prescribed, omega_0, arm_length, switched):
    """Step 3 of :func:`advance_jit` (and of the threaded kernel, every thread alike): the hub's
    rate ``w`` [rad/s] at the next half step and the torque [N m] of the step. The rigid body
    (hub inertia ``J``, attached nodes' ``I_att`` [kg m^2] and ``L_att`` [kg m^2/s], the cables'
    torque ``tau`` on them [N m]) turns by ``w dt`` with its angular momentum changed by
    ``dt (tau + M)``. A prescribed rate (``prescribed``) gives ``w`` and the torque it takes;
    else the law ``M = a + b omega`` (control_kernels) at the mid-step rate ``(om + w) / 2``,
    ``M = M0 - cM w``, is solved with the body's chord rate ``sin(w dt) / dt`` by Newton's
    method. ``switched``: the law's switch-off has happened. Returns ``(w, torque)``."""
    rhs = J * om + L_att + dt * tau
    if prescribed:
        w = prescribed_rate_jit(ctrl, t + 0.5 * dt, omega_0)[0]
        return w, (J * w + I_att * math.sin(w * dt) / dt - rhs) / dt
    m_a, m_b = torque_terms_jit(ctrl, t, arm_length, switched)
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
    return w, M0 - cM * w


@njit(nogil=True, cache=True)
def advance_jit(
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
    """Advance ``nsteps`` central-difference steps from time ``t0`` (in place).

    ``x`` (P, 3) positions at ``t0``; ``v`` velocities at ``t0 - dt/2``; ``vprev`` receives
    the velocities one step before the last; ``force`` (P, 3) must be zero on entry and is
    zero on exit. ``mu`` is the Coulomb friction coefficient of re-captured nodes (``inf``:
    they stick, the paper's kinematic contact; the flags 3 and 4 need a finite ``mu``).
    ``fdprev`` (E,) is the cables' damping state of :func:`cable_forces_jit` (zeros at the
    start), ``fric`` (P, 2) scratch for the friction force on sliding nodes (zeros). The
    energy each mechanism dissipates and the torque's impulse are added to the ``H_DISS_*``
    and ``H_IMPULSE*`` entries of ``hub`` (docs/fe.md, "Numerical error").
    Returns the number of steps done (fewer when the hub rate turns non-finite).
    """
    P = x.shape[0]
    # undamped: the energy-consistent slack/taut switch (switch_impulses_jit); its state lives
    # for this call (losing the pending corrections between calls changes nothing measurable)
    switch = beta == 0.0
    Es = elem.shape[0] if switch else 0
    cross = np.empty((4, Es))
    active = np.empty(Es, dtype=np.int32)
    chord_f = np.empty(Es)  # switch_impulses_jit scratch
    if switch:
        switch_state_jit(x, v, elem, l0, ez, use_ez, dt, cross)
    theta = hub[H_THETA]
    om = hub[H_OMEGA]
    J = hub[H_J]
    prescribed = prescribes_rate_jit(ctrl)
    omega_0 = hub[H_OMEGA0]
    arm_length = hub[H_ARM_LENGTH]
    work = hub[H_WORK]
    work_abs = hub[H_WORK_ABS]
    captures = hub[H_CAPTURES]
    releases = hub[H_RELEASES]
    torque = hub[H_TORQUE]
    switched = hub[H_SWITCHED]
    d_damp = hub[H_DISS_DAMPING]
    d_mass = hub[H_DISS_MASS]
    d_fric = hub[H_DISS_FRICTION]
    d_cap = hub[H_DISS_CAPTURE]
    pending = hub[H_MASS_PENDING]
    pending_f = hub[H_FRICTION_PENDING]
    impulse = hub[H_IMPULSE]
    impulse_abs = hub[H_IMPULSE_ABS]
    damp_free = cmass > 0.0
    friction = mu < math.inf
    joining = hub[H_JOINING] != 0.0  # nodes joined the rigid body at the last update
    omp = hub[H_OMEGA_PREV]
    I_prev = 0.0  # the rigid body's node inertia at the last step (for the hub's recoil)
    done = 0
    for step in range(nsteps):
        t = t0 + step * dt
        # 1. cable forces
        if switch:
            n_active = switch_forces_jit(x, elem, l0, kel, ez, use_ez, force, cross, active)
            if n_active > 0:
                switch_impulses_jit(
                    x,
                    v,
                    flag,
                    inv_mass,
                    elem,
                    l0,
                    kel,
                    ez,
                    use_ez,
                    cross,
                    active,
                    n_active,
                    force,
                    dt,
                    chord_f,
                )
        else:
            d_damp += cable_forces_jit(x, v, elem, l0, kel, ez, use_ez, beta, force, fdprev, dt)
        # 2. lift-off and the rigid body's sums
        if damp_free:
            sums = contact_sums_damped_jit(
                x, v, mass, flag, force, fric, dt, hold, om, omp, J, I_prev, mu, True, d_cap,
                d_fric,
            )  # fmt: skip
        else:
            sums = contact_sums_jit(
                x, v, mass, flag, force, fric, dt, hold, om, omp, J, I_prev, mu, False, d_cap,
                d_fric,
            )  # fmt: skip
        I_att, L_att, tau, I_free, L_free, released, d_cap, d_fric, joined = sums
        releases += released
        joining = joining or joined
        om2 = om * om
        if joining:
            d_cap += merge_loss_jit(x, v, mass, flag, J, I_att, L_att, om, dt)
            joining = False
        # 3. hub rate at the next half step
        w, torque = hub_rate_jit(
            ctrl, t, dt, om, J, I_att, L_att, tau, prescribed, omega_0, arm_length, switched != 0.0
        )
        I_prev = I_att
        alpha_body = (torque + tau) / (J + I_att)  # the body's acceleration by the forces
        wm = 0.5 * (om + w)
        work += torque * wm * dt
        work_abs += abs(torque * wm) * dt
        impulse += torque * dt
        impulse_abs += abs(torque) * dt
        if not math.isfinite(w):
            om = w
            break
        # 4. update
        dth = w * dt
        c = math.cos(dth)
        s = math.sin(dth)
        # mass damping of the free nodes' motion relative to their own rigid rotation
        # (rate om_free = L_free / I_free): no torque about z, so L is kept exactly
        cd = cmass * dt
        om_free = L_free / I_free if I_free > 0.0 else 0.0
        if step == nsteps - 1:
            for i in range(P):
                vprev[i, 0] = v[i, 0]
                vprev[i, 1] = v[i, 1]
                vprev[i, 2] = v[i, 2]
        d_fric += pending_f
        if damp_free:
            u = update_nodes_damped_jit(
                x, v, mass, inv_mass, flag, force, fric, dt, cd, om_free, r_h, friction, mu,
                c, s, w, om, om2, alpha_body, d_cap,
            )  # fmt: skip
        else:
            u = update_nodes_jit(
                x, v, mass, inv_mass, flag, force, fric, dt, cd, om_free, r_h, friction, mu,
                c, s, w, om, om2, alpha_body, d_cap,
            )  # fmt: skip
        s_old, s_new, d_cap, caught, joined, pending_f = u
        captures += caught
        joining = joining or joined
        if damp_free:
            # the step's dissipation pairs this step's force with v^{n-1/2} and the last
            # step's force with it too (the scheme's energy, as for the cables)
            d_mass += 0.5 * cmass * dt * (s_old + pending)
            pending = s_new
        theta += dth
        hub[H_OMEGA_PREV] = om
        omp = om
        om = w
        done += 1
    hub[H_THETA] = theta
    hub[H_OMEGA] = om
    hub[H_WORK] = work
    hub[H_WORK_ABS] = work_abs
    hub[H_TORQUE] = torque
    hub[H_CAPTURES] = captures
    hub[H_RELEASES] = releases
    hub[H_DISS_DAMPING] = d_damp
    hub[H_DISS_MASS] = d_mass
    hub[H_DISS_FRICTION] = d_fric
    hub[H_DISS_CAPTURE] = d_cap
    hub[H_MASS_PENDING] = pending
    hub[H_FRICTION_PENDING] = pending_f
    hub[H_IMPULSE] = impulse
    hub[H_IMPULSE_ABS] = impulse_abs
    hub[H_JOINING] = 1.0 if joining else 0.0
    return done


@njit(nogil=True, cache=True)
def diagnostics_jit(x, v, vprev, mass, flag, elem, l0, kel, ez, use_ez, internal, hub, dt, tension):
    """Energies, angular momentum and tension statistics of the current state.

    The energies are the central-difference scheme's own (the "shadow" energy it conserves
    for a linear system, without the O(dt^2) oscillation of other forms), taken one step
    back at ``x^{n-1} = x^n - dt v^{n-1/2}``: kinetic ``sum m v^{n-3/2} . v^{n-1/2} / 2``
    (and ``J w^{n-3/2} w^{n-1/2} / 2`` for the hub), strain at ``x^{n-1}``. The angular
    momentum ``J w^{n-1/2} + sum m (x^n x v^{n-1/2})_z`` is what the integrator conserves
    exactly. ``tension`` (E,) receives the element forces at ``x^n`` [N]; the hub rate at
    ``x^n`` is extrapolated from the two last half steps.
    """
    P = x.shape[0]
    E = elem.shape[0]
    out = np.zeros(D_SIZE)
    om = hub[H_OMEGA]
    omp = hub[H_OMEGA_PREV]
    J = hub[H_J]
    ke = 0.5 * J * om * omp
    lz = J * om
    for i in range(P):
        ke += (
            0.5 * mass[i] * (v[i, 0] * vprev[i, 0] + v[i, 1] * vprev[i, 1] + v[i, 2] * vprev[i, 2])
        )
        lz += mass[i] * (x[i, 0] * v[i, 1] - x[i, 1] * v[i, 0])
    se = 0.0
    taut = 0.0
    counted = 0.0
    hub_t = 0.0
    for e in range(E):
        a = elem[e, 0]
        b = elem[e, 1]
        dx = x[b, 0] - x[a, 0]
        dy = x[b, 1] - x[a, 1]
        dz = x[b, 2] - x[a, 2]
        if use_ez:
            dz += ez[e]
        ln = math.sqrt(dx * dx + dy * dy + dz * dz)
        N = 0.0
        if ln > l0[e]:
            N = kel[e] * (ln - l0[e])
        tension[e] = N
        qx = dx - dt * (v[b, 0] - v[a, 0])
        qy = dy - dt * (v[b, 1] - v[a, 1])
        qz = dz - dt * (v[b, 2] - v[a, 2])
        lm = math.sqrt(qx * qx + qy * qy + qz * qz)
        if lm > l0[e]:
            se += 0.5 * kel[e] * (lm - l0[e]) ** 2
        if not internal[e]:
            counted += 1.0
            if ln > l0[e] * (1.0 + 1e-12):
                taut += 1.0
        fa = flag[a] != 0
        fb = flag[b] != 0
        if fa != fb:
            hub_t += N
    out[D_KINETIC] = ke
    out[D_STRAIN] = se
    out[D_ANGMOM] = lz
    out[D_TAUT] = taut
    out[D_COUNTED] = counted
    out[D_HUB_TENSION] = hub_t
    out[D_OMEGA] = 1.5 * om - 0.5 * omp
    return out
