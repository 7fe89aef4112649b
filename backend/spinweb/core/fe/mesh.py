"""The FE model: nodes, truss elements, masses, hub attachment, and the square net.

A :class:`Model` is what the solver integrates: 3-DOF nodes with lumped masses, two-node
truss elements (rest length, axial stiffness ``EA / l0``), a contact state per node and the
rigid hub (inertia ``J_h``, radius ``r_h``, rotating about ``z``). It also carries what the
result series need: the corner nodes and, per arm, the node chains along which
``arm_length`` and ``alpha`` are measured.

:func:`square_net` builds the web's topology: a square of side ``S`` on a grid of mesh width
``w`` with one truss per grid segment. The cross-section is chosen so the cables weigh
``web_mass``; node masses are lumped (half of each adjacent element), the corner point
masses are added at the four corners. No separate edge tethers: the web's edges are cables
like the others (the paper's 122 kg includes edge tethers; here their mass is spread over
the whole net, which keeps the cross-section uniform).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

FREE = 0  # node moves freely
CONTACT = 1  # node on the hub surface, moving with it (kinematic contact), may lift off
TIED = 2  # node tied to the hub for good (central part of the web, arm roots)
SLIP = 3  # re-captured node sliding on the hub (friction contact, contact_friction set)
GRIP = 4  # re-captured node held on the hub by friction (may slip again)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass
class Model:
    """A truss model attached to a rigid spinning hub (SI units).

    Attributes
    ----------
    x : (P, 3) float array
        Initial node positions [m] (hub axis = z axis, hub angle 0).
    mass : (P,) float array
        Lumped node masses [kg] (cable halves plus corner masses).
    flag : (P,) int8 array
        Initial contact state: :data:`FREE`, :data:`CONTACT` or :data:`TIED`.
    elements : (E, 2) int32 array
        Node pairs of the truss elements.
    rest_length : (E,) float array
        Unstressed lengths [m].
    ea : (E,) float array
        Axial stiffness ``E A`` [N].
    hub_inertia : float
        ``J_h`` [kg m^2] of the rigid hub alone (tied nodes add their own ``m r^2``).
    hub_radius : float
        ``r_h`` [m], the contact cylinder.
    corners : (n,) int array
        Corner (arm tip) nodes.
    chains : list of int arrays
        Node chains from an arm's root to its corner (measurement only).
    chain_arm : (len(chains),) int array
        Arm of each chain.
    chain_root_angle : (len(chains),) float array
        Hub-frame angle [rad] of the chain's arm root on the hub surface.
    arm_material : float
        Material length of an arm from root to corner [m] (``H`` of the FE arms).
    n_arms : int
    group : (P,) int array
        Nodes with the same group move as one while the web is held folded
        (``two_step``); ``None`` when the model has no hold.
    rest_positions : (P, 3) float array or None
        The deployed reference geometry: the flat web, or the straight radial arms (for
        pictures and the snapshots' displacements).
    internal : (E,) bool array
        Elements with both ends tied (inside the rigid hub; left out of the dynamics and of
        ``taut_fraction``).
    element_dz : (E,) float array or None
        Reduced (held) models only: constant z offset added to an element's chord (the
        members of a group keep their z offsets from the group's point).
    """

    x: FloatArray
    mass: FloatArray
    flag: NDArray[np.int8]
    elements: NDArray[np.int32]
    rest_length: FloatArray
    ea: FloatArray
    hub_inertia: float
    hub_radius: float
    corners: IntArray
    chains: list[IntArray]
    chain_arm: IntArray
    chain_root_angle: FloatArray
    arm_material: float
    n_arms: int
    group: IntArray | None = None
    rest_positions: FloatArray | None = None
    internal: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))
    element_dz: FloatArray | None = None
    info: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.internal.shape[0] != self.elements.shape[0]:
            f = self.flag
            e = self.elements
            self.internal = (f[e[:, 0]] == TIED) & (f[e[:, 1]] == TIED)

    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return int(self.x.shape[0])

    @property
    def n_elements(self) -> int:
        """Number of truss elements."""
        return int(self.elements.shape[0])

    def stiffness(self) -> FloatArray:
        """``k = E A / l0`` per element [N/m]."""
        return self.ea / self.rest_length

    def elastic_tension(self, x: FloatArray) -> FloatArray:
        """Each element's elastic tension ``EA max(l / l0 - 1, 0)`` [N] at node positions
        ``x`` (P, 3) [m], as the kernel's diagnostics compute it; 0 for the internal
        elements (inside the rigid hub, no force)."""
        d = x[self.elements[:, 1]] - x[self.elements[:, 0]]
        length = np.sqrt(np.einsum("ij,ij->i", d, d))
        tension = self.stiffness() * np.maximum(length - self.rest_length, 0.0)
        tension[self.internal] = 0.0
        return tension

    def omega_max(self) -> float:
        """Upper bound of the mesh's top angular frequency [rad/s].

        Gershgorin bound of the lumped-mass truss: for any displacement u,
        ``u^T K u = sum_e k_e (n_e . (u_b - u_a))^2 <= sum_i |u_i|^2 sum_{e at i} 2 k_e``,
        so ``omega^2 <= max_i (sum_{e at i} 2 k_e) / m_i``. Tied nodes belong to the rigid hub
        and are left out. Exact for a uniform straight chain (``2 c / l``); a flat grid's true
        top frequency is ``sqrt(2) c / l``, so the bound is safe there by ``sqrt(2)``.
        """
        k = self.stiffness()
        s = np.zeros(self.n_nodes)
        np.add.at(s, self.elements[:, 0], 2.0 * k)
        np.add.at(s, self.elements[:, 1], 2.0 * k)
        free = self.flag != TIED
        if not free.any():
            return 0.0
        return float(math.sqrt(np.max(s[free] / self.mass[free])))

    def stable_time_step(self, damping: float = 0.0) -> float:
        """Critical central-difference step [s] for the top frequency, with damping ratio ζ.

        ``dt_crit = (2 / omega_max) (sqrt(1 + ζ²) - ζ)`` (Belytschko et al.).
        """
        w = self.omega_max()
        if w <= 0.0:
            return math.inf
        return 2.0 / w * (math.sqrt(1.0 + damping * damping) - damping)

    def grouped(self) -> tuple[Model, IntArray]:
        """The model with each group merged into one node (the web held folded).

        Returns the reduced model and the map node -> reduced node. The members of a group
        share their x, y and keep their z offsets (their initial z); elements inside a
        group keep their length and are dropped; masses add up; a group with a tied node is
        tied.
        """
        if self.group is None:
            return self, np.arange(self.n_nodes)
        _, first, inv = np.unique(self.group, return_index=True, return_inverse=True)
        G = first.shape[0]
        mass = np.zeros(G)
        np.add.at(mass, inv, self.mass)
        flag = np.zeros(G, dtype=np.int8)
        np.maximum.at(flag, inv, self.flag)
        x = self.x[first].copy()
        x[:, 2] = 0.0
        offset = self.x[:, 2].copy()  # members differ from their group's point in z only
        if np.abs(self.x[:, :2] - x[inv, :2]).max(initial=0.0) > 1e-9 * max(1.0, self.hub_radius):
            raise ValueError("the nodes of a group must share their x, y position")
        e = inv[self.elements]
        keep = e[:, 0] != e[:, 1]
        ez = offset[self.elements[:, 1]] - offset[self.elements[:, 0]]
        corners = inv[self.corners]
        chains = [inv[c] for c in self.chains]
        reduced = replace(
            self,
            x=x,
            mass=mass,
            flag=flag,
            elements=e[keep].astype(np.int32),
            rest_length=self.rest_length[keep].copy(),
            ea=self.ea[keep].copy(),
            corners=corners,
            chains=chains,
            group=None,
            rest_positions=None,
            internal=np.zeros(0, dtype=bool),
            element_dz=ez[keep].copy(),
            info=dict(self.info),
        )
        return reduced, inv.astype(np.int64)


@dataclass(frozen=True)
class Net:
    """Topology of the square net: ``(n + 1)^2`` nodes on the grid ``(I, J) w``.

    ``I, J`` run from ``-n/2`` to ``n/2``; node ``(I, J)`` has index ``(J + n/2)(n + 1) + I + n/2``.
    """

    side: float
    width: float
    n: int  # cells along a side (even)
    I: IntArray
    J: IntArray  # grid row of each node
    elements: NDArray[np.int32]

    @property
    def half(self) -> int:
        """``n / 2``: the corners are at ``(±half, ±half)``."""
        return self.n // 2

    def index(self, i: int, j: int) -> int:
        """Node index of grid point ``(i, j)`` (centred coordinates)."""
        h = self.half
        return (j + h) * (self.n + 1) + (i + h)

    def flat_positions(self) -> FloatArray:
        """The deployed flat square [m]."""
        x = np.zeros((self.I.shape[0], 3))
        x[:, 0] = self.I * self.width
        x[:, 1] = self.J * self.width
        return x


def square_net(side: float, width: float) -> Net:
    """The square net of side ``side`` with mesh width ``width`` (``side / width`` even)."""
    n = round(side / width)
    h = n // 2
    jj, ii = np.meshgrid(np.arange(-h, h + 1), np.arange(-h, h + 1), indexing="ij")
    I = ii.ravel().astype(np.int64)
    J = jj.ravel().astype(np.int64)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)  # [row j, column i]
    horiz = np.stack([idx[:, :-1].ravel(), idx[:, 1:].ravel()], axis=1)
    vert = np.stack([idx[:-1, :].ravel(), idx[1:, :].ravel()], axis=1)
    elements = np.concatenate([horiz, vert]).astype(np.int32)
    return Net(side=side, width=width, n=n, I=I, J=J, elements=elements)


def lumped_masses(
    n_nodes: int, elements: NDArray[np.int32], element_mass: FloatArray
) -> FloatArray:
    """Half of each element's mass on each of its nodes [kg]."""
    m = np.zeros(n_nodes)
    np.add.at(m, elements[:, 0], 0.5 * element_mass)
    np.add.at(m, elements[:, 1], 0.5 * element_mass)
    return m
