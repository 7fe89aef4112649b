"""Folded (and deployed) geometries: the web folded into arms coiled on the hub, and the
arms-only chains.

The fold (docs/fe.md, "Fold")
-----------------------------
Grid node ``(I, J)`` (coordinates ``(I w, J w)`` in the flat square), Chebyshev index
``c = max(|I|, |J|)``.

* **Central part, tied to the hub.** The nodes with ``c <= k`` are tied. Their boundary ring
  (``8 k`` nodes, perimeter ``8 k w``) is laid evenly round the hub circle, which needs
  ``2 r_h sin(pi / (8 k)) <= w`` (no ring cable stretched); ``k`` is the least integer that
  allows it. For the paper's ``w = 2.5 m`` and ``r_h = 6.3 m``: ``k = 2``, a 16-node ring of
  perimeter ``16 w = 40 m`` round a hub of circumference 39.6 m (the paper's hub is the
  16-gon of side ``w``, inradius ``w / (2 tan(pi/16)) = 6.28 m``). Inner tied nodes sit
  inside the hub (they are part of the rigid body).
* **Arms.** Quadrant nodes with ``min(|I|, |J|) >= k`` form the arm towards that quadrant's
  corner, at arm coordinate (level) ``l = min(|I|, |J|) - k``: a level is an L-shaped grid line
  of ``2 (n/2 - k - l) + 1`` nodes, so the arm's mass per length falls linearly to the corner
  — the paper's Eq. 17 — and the corner sits at level ``n/2 - k``, an arm of material length
  ``H_fe = S/2 - k w``. The nodes of a level share one point of the coil in x, y: level ``l``
  at hub angle ``theta_arm - l Δ`` on the hub surface, trailing (``s = -1``), with the chord
  ``2 r_h sin(Δ/2) = w (1 + coil_prestrain)`` between levels; along the hub axis they zigzag
  (``fold="accordion"``: z in {w, 0, -w, 0} by the Chebyshev index, fold lines ``2 w`` apart,
  every cable at rest length) or coincide (``fold="flat"``). The corner starts free, one
  element off the coil along the trailing tangent, at rest length.
* **Strips.** The grid strips along the axes between two arms (``min(|I|, |J|) < k < c``)
  lie on the hub surface at the tied boundary node they continue.

Every cable is at most at its rest length (slack carries no force, so the fold need not be
isometric; with ``coil_prestrain > 0`` the wound cables carry that strain), no node is
inside the hub except the tied ones, and the rest geometry is the flat square.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InvalidInput
from .mesh import CONTACT, FREE, TIED, Model, lumped_masses, square_net
from .params import FEParams

ARM_ANGLE_0 = math.pi / 4.0  # hub angle of the first arm root (towards the (+, +) corner)


def tie_ring_index(hub_radius: float, width: float) -> int:
    """Least ``k >= 1`` whose ring of ``8 k`` nodes fits round the hub without stretching.

    The condition is ``2 r_h sin(pi / (8 k)) <= w``, i.e. ``r_h <= w / (2 sin(pi/(8k)))``,
    about ``4 k w / pi``.
    """
    k = 1
    while 2.0 * hub_radius * math.sin(math.pi / (8.0 * k)) > width * (1.0 + 1e-12):
        k += 1
    return k


def _square_angle(i: int, j: int, c: int) -> float:
    """Angle of grid point ``(i, j)`` on the square ring ``c`` mapped evenly onto a circle."""
    if c == 0:
        return 0.0
    if i == c and j >= 0:
        s = j
    elif j == c:
        s = c + (c - i)
    elif i == -c:
        s = 3 * c + (c - j)
    elif j == -c:
        s = 5 * c + (i + c)
    else:  # i == c, j < 0
        s = 7 * c + (j + c)
    return math.pi * s / (4.0 * c)


def _rigid_spin(x: np.ndarray, omega: float) -> np.ndarray:
    v = np.zeros_like(x)
    v[:, 0] = -omega * x[:, 1]
    v[:, 1] = omega * x[:, 0]
    return v


def initial_velocity(model: Model, omega_0: float) -> np.ndarray:
    """Velocities of rigid rotation at ``omega_0`` about the hub axis [m/s]."""
    return _rigid_spin(model.x, omega_0)


def build_model(p: FEParams) -> Model:
    """The model of a run: the folded (or deployed) web, or the arms-only chains."""
    if p.deployment == "arms":
        return arms_model(p)
    return web_model(p)


def web_model(p: FEParams) -> Model:
    """The whole web (``one_step`` / ``two_step``), folded or flat."""
    sysm = p.system
    S, w, r_h = sysm.web_side, p.mesh_width, sysm.hub_radius
    if w * (1.0 + p.coil_prestrain) >= 2.0 * r_h:
        raise InvalidInput("mesh_width", "must be smaller than the hub diameter")
    net = square_net(S, w)
    h = net.half
    k = tie_ring_index(r_h, w)
    levels = h - k  # corner level
    if levels < 1:
        raise InvalidInput(
            "mesh_width",
            f"too coarse for the hub: the tied central part (half side {k * w:g} m) leaves no arm",
        )
    E_count = net.elements.shape[0]
    area = sysm.web_mass / (p.density * E_count * w)
    element_mass = np.full(E_count, p.density * area * w)
    mass = lumped_masses(net.I.shape[0], net.elements, element_mass)
    P = mass.shape[0]
    corners = np.array([net.index(sx * h, sy * h) for sx, sy in _QUADRANTS], dtype=np.int64)
    mass[corners] += sysm.corner_mass

    delta = 2.0 * math.asin(w * (1.0 + p.coil_prestrain) / (2.0 * r_h))
    x = np.zeros((P, 3))
    flag = np.zeros(P, dtype=np.int8)
    group = np.arange(P, dtype=np.int64)
    flat = net.flat_positions()

    def zig(c: int) -> float:
        # accordion across the arm: fold lines 2 w apart, z in {w, 0, -w, 0}
        return w * (1.0, 0.0, -1.0, 0.0)[c % 4] if p.fold == "accordion" else 0.0

    def tied_pos(i: int, j: int) -> tuple[float, float]:
        c = max(abs(i), abs(j))
        a = _square_angle(i, j, c)
        r = r_h * c / k
        return r * math.cos(a), r * math.sin(a)

    for node in range(P):
        i, j = int(net.I[node]), int(net.J[node])
        c = max(abs(i), abs(j))
        m = min(abs(i), abs(j))
        if c <= k:
            flag[node] = TIED
            x[node, 0], x[node, 1] = tied_pos(i, j)
            continue
        x[node, 2] = zig(c)
        if m >= k:  # arm
            arm = _QUADRANTS.index((1 if i > 0 else -1, 1 if j > 0 else -1))
            theta = ARM_ANGLE_0 + arm * math.pi / 2.0
            level = m - k
            if level == 0:
                ti, tj = int(math.copysign(k, i)), int(math.copysign(k, j))
                tie = net.index(ti, tj)
                x[node, 0], x[node, 1] = tied_pos(ti, tj)
                group[node] = tie
                flag[node] = CONTACT
            elif level < levels:
                psi = theta - level * delta
                x[node, 0], x[node, 1] = r_h * math.cos(psi), r_h * math.sin(psi)
                group[node] = P + arm * (levels + 1) + level
                flag[node] = CONTACT
            else:  # the corner: free, one element off the coil along the trailing tangent
                psi = theta - (level - 1) * delta
                er = np.array([math.cos(psi), math.sin(psi)])
                et = np.array([-math.sin(psi), math.cos(psi)])
                x[node, :2] = r_h * er - w * et
                group[node] = P + arm * (levels + 1) + level
                flag[node] = FREE
            continue
        # strip between two arms: on the hub at the tied boundary node it continues
        if abs(i) > k:
            ti, tj = int(math.copysign(k, i)), j
        else:
            ti, tj = i, int(math.copysign(k, j))
        x[node, 0], x[node, 1] = tied_pos(ti, tj)
        group[node] = net.index(ti, tj)
        flag[node] = CONTACT

    chains: list[np.ndarray] = []
    chain_arm: list[int] = []
    chain_angle: list[float] = []
    for arm, (sx, sy) in enumerate(_QUADRANTS):
        theta = ARM_ANGLE_0 + arm * math.pi / 2.0
        edge_x = [net.index(sx * h, sy * (k + lv)) for lv in range(levels + 1)]
        edge_y = [net.index(sx * (k + lv), sy * h) for lv in range(levels + 1)]
        for ch in (edge_x, edge_y):
            chains.append(np.array(ch, dtype=np.int64))
            chain_arm.append(arm)
            chain_angle.append(theta)

    ea = np.full(E_count, p.stiffness_scale * p.youngs_modulus * area)
    rest = np.full(E_count, w)
    info = {
        "tie_ring": float(k),
        "cross_section": area,
        "initial_free_length": w,
        "coil_angle_step": delta,
        "levels": float(levels),
    }
    if p.initial_state == "deployed":
        x = flat.copy()
        r = np.hypot(x[:, 0], x[:, 1])
        cheb = np.maximum(np.abs(net.I), np.abs(net.J))
        flag = np.where((cheb <= k) | (r <= r_h * (1.0 + 1e-9)), TIED, FREE).astype(np.int8)
        group = np.arange(P, dtype=np.int64)
        info["initial_free_length"] = levels * w
    model = Model(
        x=x,
        mass=mass,
        flag=flag,
        elements=net.elements,
        rest_length=rest,
        ea=ea,
        hub_inertia=sysm.J_h,
        hub_radius=r_h,
        corners=corners,
        chains=chains,
        chain_arm=np.array(chain_arm, dtype=np.int64),
        chain_root_angle=np.array(chain_angle),
        arm_material=levels * w,
        n_arms=4,
        group=group if p.deployment == "two_step" else None,
        rest_positions=flat,
        info=info,
    )
    return model


_QUADRANTS = [(1, 1), (-1, 1), (-1, -1), (1, -1)]


def arms_model(p: FEParams) -> Model:
    """Only the arm chains: ``arm_elements`` trusses per arm, mass per length of Eq. 17.

    Element ``j`` (from the root) carries ``gamma_j h`` with
    ``gamma_j = 2 m_w (H - (j + 1/2) h) / (n H^2)`` and a cross-section ``gamma_j / rho``, so
    the wave speed is the cable's everywhere; the corner mass sits at the tip. The root node is
    tied to the hub; folded, the chain is coiled trailing on the hub with the tip element free
    along the tangent at rest length (the analytical model's ``L_0 = h``).
    """
    sysm = p.system
    n, H, r_h = sysm.arms, sysm.H, sysm.hub_radius
    ne = p.arm_elements
    hl = H / ne
    if hl * (1.0 + p.coil_prestrain) >= 2.0 * r_h:
        raise InvalidInput("arm_elements", "elements must be shorter than the hub diameter")
    j = np.arange(ne)
    gamma = 2.0 * sysm.web_mass / (n * H * H) * (H - (j + 0.5) * hl)
    per_arm = ne + 1
    P = n * per_arm
    x = np.zeros((P, 3))
    flag = np.zeros(P, dtype=np.int8)
    elements = np.zeros((n * ne, 2), dtype=np.int32)
    element_mass = np.tile(gamma * hl, n)
    ea = np.tile(p.stiffness_scale * p.youngs_modulus * gamma / p.density, n)
    rest = np.full(n * ne, hl)
    delta = 2.0 * math.asin(hl * (1.0 + p.coil_prestrain) / (2.0 * r_h))
    chains = []
    angles = []
    corners = []
    for a in range(n):
        base = a * per_arm
        theta = ARM_ANGLE_0 + 2.0 * math.pi * a / n
        elements[a * ne : (a + 1) * ne, 0] = base + j
        elements[a * ne : (a + 1) * ne, 1] = base + j + 1
        chains.append(np.arange(base, base + per_arm, dtype=np.int64))
        angles.append(theta)
        corners.append(base + ne)
        er0 = np.array([math.cos(theta), math.sin(theta)])
        if p.initial_state == "deployed":
            for q in range(per_arm):
                x[base + q, :2] = (r_h + q * hl) * er0
                flag[base + q] = TIED if q == 0 else FREE
            continue
        for q in range(ne):
            psi = theta - q * delta
            x[base + q, 0], x[base + q, 1] = r_h * math.cos(psi), r_h * math.sin(psi)
            flag[base + q] = TIED if q == 0 else CONTACT
        psi = theta - (ne - 1) * delta
        er = np.array([math.cos(psi), math.sin(psi)])
        et = np.array([-math.sin(psi), math.cos(psi)])
        x[base + ne, :2] = r_h * er - hl * et
        flag[base + ne] = FREE
    mass = lumped_masses(P, elements, element_mass)
    straight = np.zeros((P, 3))  # the deployed arms: straight and radial
    for a in range(n):
        theta = ARM_ANGLE_0 + 2.0 * math.pi * a / n
        radius = r_h + np.arange(per_arm) * hl  # [m] of each node of the arm
        straight[a * per_arm : (a + 1) * per_arm, 0] = radius * math.cos(theta)
        straight[a * per_arm : (a + 1) * per_arm, 1] = radius * math.sin(theta)
    corners_a = np.array(corners, dtype=np.int64)
    mass[corners_a] += sysm.corner_mass
    return Model(
        x=x,
        mass=mass,
        flag=flag,
        elements=elements,
        rest_length=rest,
        ea=ea,
        hub_inertia=sysm.J_h,
        hub_radius=r_h,
        corners=corners_a,
        chains=chains,
        chain_arm=np.arange(n, dtype=np.int64),
        chain_root_angle=np.array(angles),
        arm_material=H,
        n_arms=n,
        rest_positions=straight,
        info={
            "initial_free_length": H if p.initial_state == "deployed" else hl,
            "coil_angle_step": delta,
        },
    )
