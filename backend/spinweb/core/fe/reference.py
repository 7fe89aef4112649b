"""The solver's step in plain numpy (vectorised), for cross-checks and the benchmark.

:func:`advance_numpy` does what :func:`spinweb.core.fe.kernels.advance_jit` does, with the
same arguments and the same arithmetic up to rounding, one array operation at a time.
"""

from __future__ import annotations

import math

import numpy as np

from ..control_kernels import prescribed_rate_jit, prescribes_rate_jit, torque_terms_jit
from . import kernels as K


def advance_numpy(
    x: np.ndarray,
    v: np.ndarray,
    vprev: np.ndarray,
    mass: np.ndarray,
    inv_mass: np.ndarray,
    flag: np.ndarray,
    elem: np.ndarray,
    l0: np.ndarray,
    kel: np.ndarray,
    ez: np.ndarray,
    use_ez: bool,
    beta: float,
    force: np.ndarray,
    hub: np.ndarray,
    ctrl: np.ndarray,
    dt: float,
    nsteps: int,
    r_h: float,
    hold: float,
    cmass: float,
    mu: float,
    t0: float,
    fdprev: np.ndarray,
) -> int:
    """Numpy twin of :func:`~spinweb.core.fe.kernels.advance_jit` (in place), with the
    sticking contact only (``mu`` must be ``inf``), including its energy and impulse
    accounting (``H_DISS_*``, ``H_IMPULSE*``)."""
    if mu < math.inf:
        raise ValueError("the numpy reference models the sticking contact only (mu = inf)")
    a, b = elem[:, 0], elem[:, 1]
    switch = beta == 0.0  # undamped: the energy-consistent slack/taut switch, as the kernel
    if switch:
        p = x[b] - x[a] - dt * (v[b] - v[a])
        if use_ez:
            p[:, 2] += ez
        cross = np.zeros((4, elem.shape[0]))
        cross[0] = np.einsum("ij,ij->i", p, p) > l0 * l0
    om = float(hub[K.H_OMEGA])
    J = float(hub[K.H_J])
    rh2 = r_h * r_h
    for step in range(nsteps):
        t = t0 + step * dt
        d = x[b] - x[a]
        if use_ez:
            d[:, 2] += ez
        l2 = np.einsum("ij,ij->i", d, d)
        ln = np.sqrt(l2)
        taut = l2 > l0 * l0
        f = np.zeros_like(ln)
        f[taut] = np.maximum(kel[taut] * (1.0 - l0[taut] / ln[taut]), 0.0)
        if beta > 0.0:
            dv = v[b] - v[a]
            rate = np.einsum("ij,ij->i", d, dv)
            with np.errstate(divide="ignore", invalid="ignore"):
                extra = beta * kel * rate / (ln * ln)
            elastic = f.copy()
            f[taut] = np.maximum(f[taut] + extra[taut], 0.0)
            # dissipation paired with the scheme's energy (kernels.cable_forces_jit)
            fd = np.where(taut, f - elastic, 0.0)
            back = rate - dt * np.einsum("ij,ij->i", dv, dv)  # d^{n-1} . dv
            hub[K.H_DISS_DAMPING] += 0.5 * dt * float(np.sum(fd * rate + fdprev * back))
            fdprev[:] = fd
        fv = f[:, None] * d
        force[:] = 0.0
        np.add.at(force, a, fv)
        np.subtract.at(force, b, fv)
        if switch:
            _switch_impulses(x, v, flag, inv_mass, a, b, l0, kel, ez, use_ez, cross, l2, force, dt)
        # lift-off
        on = flag == 1
        r = np.sqrt(x[:, 0] ** 2 + x[:, 1] ** 2)
        with np.errstate(divide="ignore", invalid="ignore"):
            fr = (force[:, 0] * x[:, 0] + force[:, 1] * x[:, 1]) / r
        lift = on & (fr > (hold - 1.0) * mass * om * om * r + K.LIFT_OFF_NOISE)
        flag[lift] = 0
        hub[K.H_RELEASES] += float(lift.sum())
        att = flag != 0
        xa, ya = x[att, 0], x[att, 1]
        I_att = float(np.sum(mass[att] * (xa * xa + ya * ya)))
        L_att = float(np.sum(mass[att] * (xa * v[att, 1] - ya * v[att, 0])))
        tau = float(np.sum(xa * force[att, 1] - ya * force[att, 0]))
        if hub[K.H_JOINING] != 0.0:
            # merge of the nodes captured at the last update with the rigid body
            # (kernels.merge_loss_jit): their rates about the body's, members already on it
            # (chord velocity) and tied nodes adding nothing
            om_chord = math.sin(om * dt) / dt
            r2a = xa * xa + ya * ya
            lza = xa * v[att, 1] - ya * v[att, 0]
            dl_all = lza - r2a * om_chord
            join = (flag[att] != 2) & (np.abs(dl_all) > K.MERGE_TOL * abs(om_chord) * r2a)
            dli = dl_all[join]
            merge_B = float(np.sum(mass[att][join] * dli * dli / r2a[join]))
            if merge_B > 0.0:
                dL = L_att - I_att * om_chord
                hub[K.H_DISS_CAPTURE] += 0.5 * (merge_B - dL * dL / (J + I_att))
            hub[K.H_JOINING] = 0.0
        rhs = J * om + L_att + dt * tau
        if prescribes_rate_jit(ctrl):
            w = float(prescribed_rate_jit(ctrl, t + 0.5 * dt, hub[K.H_OMEGA0])[0])
            torque = (J * w + I_att * math.sin(w * dt) / dt - rhs) / dt
        else:
            m_a, m_b = torque_terms_jit(ctrl, t, hub[K.H_ARM_LENGTH], hub[K.H_SWITCHED] != 0.0)
            cM = -0.5 * m_b
            M0 = m_a + 0.5 * m_b * om
            target = rhs + dt * M0
            w = om
            for _ in range(8):
                g = J * w + I_att * math.sin(w * dt) / dt + dt * cM * w - target
                dw = g / (J + I_att * math.cos(w * dt) + dt * cM)
                w -= dw
                if abs(dw) <= 1e-15 * (abs(w) + 1e-300):
                    break
            torque = M0 - cM * w
        wm = 0.5 * (om + w)
        hub[K.H_WORK] += torque * wm * dt
        hub[K.H_WORK_ABS] += abs(torque * wm) * dt
        hub[K.H_IMPULSE] += torque * dt
        hub[K.H_IMPULSE_ABS] += abs(torque) * dt
        hub[K.H_TORQUE] = torque
        if step == nsteps - 1:
            vprev[:] = v
        # update: free nodes, with the mass damping relative to their rigid rotation
        fr_ = ~att
        xf, yf = x[fr_, 0], x[fr_, 1]
        I_free = float(np.sum(mass[fr_] * (xf * xf + yf * yf)))
        L_free = float(np.sum(mass[fr_] * (xf * v[fr_, 1] - yf * v[fr_, 0])))
        om_free = L_free / I_free if I_free > 0.0 else 0.0
        rel = v[fr_].copy()
        rel[:, 0] += om_free * yf
        rel[:, 1] -= om_free * xf
        mrel = mass[fr_, None] * rel
        s_old = float(np.sum(mrel * v[fr_]))
        v[fr_] += dt * force[fr_] * inv_mass[fr_, None] - cmass * dt * rel
        if cmass > 0.0:
            s_new = float(np.sum(mrel * v[fr_]))
            hub[K.H_DISS_MASS] += 0.5 * cmass * dt * (s_old + hub[K.H_MASS_PENDING])
            hub[K.H_MASS_PENDING] = s_new
        x[fr_] += dt * v[fr_]
        r2 = x[:, 0] ** 2 + x[:, 1] ** 2
        cap = fr_ & (r2 < rh2)
        if cap.any():
            lz = x[cap, 0] * v[cap, 1] - x[cap, 1] * v[cap, 0]
            # lost now: radial and axial velocity, tangential lz/r -> lz/r_h (the merge with
            # the body at the next step)
            loss = np.sum(v[cap] ** 2, axis=1) - lz * lz / rh2
            hub[K.H_DISS_CAPTURE] += 0.5 * float(np.sum(mass[cap] * loss))
            hub[K.H_JOINING] = 1.0
            wn = lz / rh2
            sc = r_h / np.sqrt(r2[cap])
            x[cap, 0] *= sc
            x[cap, 1] *= sc
            v[cap, 0] = -wn * x[cap, 1]
            v[cap, 1] = wn * x[cap, 0]
            v[cap, 2] = 0.0
            flag[cap] = 1
            hub[K.H_CAPTURES] += float(cap.sum())
        # attached nodes: rigid rotation
        dth = w * dt
        c, s = math.cos(dth), math.sin(dth)
        xo, yo = x[att, 0].copy(), x[att, 1].copy()
        xn, yn = c * xo - s * yo, s * xo + c * yo
        v[att, 0] = (xn - xo) / dt
        v[att, 1] = (yn - yo) / dt
        v[att, 2] = 0.0
        x[att, 0] = xn
        x[att, 1] = yn
        hub[K.H_THETA] += dth
        hub[K.H_OMEGA_PREV] = om
        om = w
    hub[K.H_OMEGA] = om
    force[:] = 0.0
    return nsteps


def _switch_impulses(
    x: np.ndarray,
    v: np.ndarray,
    flag: np.ndarray,
    inv_mass: np.ndarray,
    ea: np.ndarray,
    eb: np.ndarray,
    l0: np.ndarray,
    kel: np.ndarray,
    ez: np.ndarray,
    use_ez: bool,
    cross: np.ndarray,
    l2: np.ndarray,
    force: np.ndarray,
    dt: float,
) -> None:
    """The energy-consistent slack/taut switch of
    :func:`~spinweb.core.fe.kernels.switch_impulses_jit`, vectorised: the chord impulses that
    cancel the switches' trapezoid error, fed back while it exceeds ``SWITCH_FEEDBACK`` of it.
    ``force`` holds the cable forces on entry; ``cross`` is updated as the kernel does."""
    bit = (l2 > l0 * l0).astype(float)
    code = cross[0]
    band = np.abs(l2 - l0 * l0) > K.SWITCH_BAND * l0 * l0
    idx = np.flatnonzero((code != bit) & ((code >= 2.0) | band))
    if idx.size == 0:
        return
    c = code[idx]
    taut = bit[idx]
    was = ((c == 1.0) | (c == 3.0)).astype(float)
    switched = was != taut
    n_prev, due, first = cross[1, idx].copy(), cross[2, idx].copy(), cross[3, idx].copy()
    cross[0, idx] = taut
    cross[1:, idx] = 0.0
    a, b = ea[idx], eb[idx]
    d = x[b] - x[a]
    if use_ez:
        d[:, 2] += ez[idx]
    w = v[b] - v[a]
    p = d - dt * w
    L0 = l0[idx]
    ln = np.sqrt(np.einsum("ij,ij->i", d, d))
    lp = np.sqrt(np.einsum("ij,ij->i", p, p))
    ok = (flag[a] == 0) & (flag[b] == 0) & (ln >= 1e-3 * L0) & (lp >= 1e-3 * L0)
    k_e = kel[idx]
    with np.errstate(divide="ignore", invalid="ignore"):
        sn = np.maximum(ln - L0, 0.0)
        sp = np.maximum(lp - L0, 0.0)
        fp = (k_e * sp + n_prev) / lp
        fn = k_e * sn / ln
        work = np.einsum("ij,ij->i", w, fp[:, None] * p + fn[:, None] * d)
        D = 0.5 * k_e * (sn * sn - sp * sp) - 0.5 * dt * work - due
        first = np.where(switched, np.abs(D), first)
        ok &= (switched | (np.abs(D) > K.SWITCH_FEEDBACK * first)) & (D != 0.0)
        u = w + dt * (force[b] * inv_mass[b, None] - force[a] * inv_mass[a, None])
        qm = dt * np.einsum("ij,ij->i", w, d) / ln
        qp = dt * np.einsum("ij,ij->i", u, d) / ln
        q = qm + qp
        c2 = dt * dt * (inv_mass[a] + inv_mass[b])
        disc = q * q - 8.0 * c2 * D
        N = np.where(
            disc < 0.0,
            q / (2.0 * c2),
            (q - np.copysign(np.sqrt(np.maximum(disc, 0.0)), q)) / (2.0 * c2),
        )
        left = -D + 0.5 * N * q - 0.5 * c2 * N * N
    ok &= np.isfinite(N)
    j = idx[ok]
    cross[0, j] = taut[ok] + 2.0
    cross[1, j] = N[ok]
    cross[2, j] = (-0.5 * N * qp + 0.5 * c2 * N * N + left)[ok]
    cross[3, j] = first[ok]
    fv = (N / ln)[ok, None] * d[ok]
    np.add.at(force, a[ok], fv)
    np.subtract.at(force, b[ok], fv)
