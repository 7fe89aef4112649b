"""A solid counter-rotating flywheel disc (Eqs. 8, 9, 36).

The motor puts ``+M`` on the hub and ``-M`` on the flywheel. If the total angular momentum is
zero, the flywheel must end at ``|omega_f1| = J_s1 omega_s1 / J_f`` (Eq. 8). A solid disc with
a small central hole bursts above ``omega_f,max = sqrt(4 sigma / ((3 + nu) rho)) / r_f``
(Eq. 9); spinweb applies the stress safety factor to ``sigma``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .errors import InvalidInput, finite, positive
from .result import Result, Status, fields_table


@dataclass(frozen=True)
class Material:
    """Flywheel material.

    ``density`` [kg/m^3], ``poisson_ratio`` [-], ``ultimate_strength`` [Pa].
    """

    density: float
    poisson_ratio: float
    ultimate_strength: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "density", positive("material.density", self.density))
        nu = finite("material.poisson_ratio", self.poisson_ratio)
        if not -1.0 < nu < 0.5:
            raise InvalidInput("material.poisson_ratio", "must be in (-1, 0.5)")
        object.__setattr__(self, "poisson_ratio", nu)
        object.__setattr__(
            self,
            "ultimate_strength",
            positive("material.ultimate_strength", self.ultimate_strength),
        )


TI_6AL_4V = Material(density=4450.0, poisson_ratio=0.33, ultimate_strength=900e6)


def omega_allowable(material: Material, radius: float, safety_factor: float = 1.0) -> float:
    """Largest disc spin [rad/s] at stress ``sigma / SF`` (Eq. 9)."""
    r_f = positive("radius", radius)
    sf = positive("safety_factor", safety_factor)
    sigma = material.ultimate_strength / sf
    return math.sqrt(4.0 * sigma / ((3.0 + material.poisson_ratio) * material.density)) / r_f


def disc_inertia(material: Material, radius: float, thickness: float) -> float:
    """``J_f = rho pi r_f^4 t / 2`` [kg m^2]."""
    return material.density * math.pi * radius**4 * thickness / 2.0


def disc_mass(material: Material, radius: float, thickness: float) -> float:
    """``m_f = rho pi r_f^2 t`` [kg]."""
    return material.density * math.pi * radius**2 * thickness


def omega_required(inertia_web: float, omega_web: float, inertia_flywheel: float) -> float:
    """``|omega_f1| = J_s1 omega_s1 / J_f`` [rad/s] for zero total angular momentum (Eq. 8)."""
    return abs(inertia_web * omega_web) / inertia_flywheel


def thickness_min(
    material: Material,
    radius: float,
    safety_factor: float,
    inertia_web: float,
    omega_web: float,
) -> float:
    """Least thickness [m]: the one whose Eq. 8 rate equals the allowable rate (Eq. 9)."""
    w_max = omega_allowable(material, radius, safety_factor)
    J_f = abs(inertia_web * omega_web) / w_max
    return 2.0 * J_f / (material.density * math.pi * radius**4)


def power(torque: float, omega: float) -> float:
    """``P = |M| |omega|`` [W] (Eq. 36)."""
    return abs(torque) * abs(omega)


UNITS = {
    "omega_allowable": "rad/s",
    "thickness_min": "m",
    "thickness": "m",
    "mass": "kg",
    "inertia": "kg m^2",
    "omega_required": "rad/s",
    "kinetic_energy_flywheel": "J",
    "kinetic_energy_web": "J",
    "inertia_web": "kg m^2",
    "feasible": "",
    "margin": "1",
}
"""Unit of each field of :class:`FlywheelDesign`."""


@dataclass(frozen=True)
class FlywheelDesign(Result):
    """Result (closed form, so always ``succeeded``; the contract of
    :mod:`spinweb.core.result`) of :func:`size` (SI)."""

    omega_allowable: float  # [rad/s], Eq. 9 with the safety factor
    thickness_min: float  # [m]
    thickness: float  # [m], the one evaluated
    mass: float  # [kg]
    inertia: float  # [kg m^2]
    omega_required: float  # [rad/s], Eq. 8
    kinetic_energy_flywheel: float  # [J] at omega_required
    kinetic_energy_web: float  # [J], J_s1 omega_s1^2 / 2
    inertia_web: float  # J_s1 [kg m^2]
    feasible: bool  # omega_required <= omega_allowable
    margin: float  # omega_allowable / omega_required [-]

    status = Status.SUCCEEDED
    message = "The flywheel design is computed in closed form."
    failure = None

    def payload(self) -> dict[str, Any]:
        """The fields (SI, :data:`UNITS`)."""
        return dict(self.__dict__)

    def table(self) -> tuple[dict[str, Any], dict[str, str]]:
        """One row: every field with its unit."""
        return fields_table(self.__dict__, UNITS)


def size(
    material: Material,
    radius: float,
    safety_factor: float,
    inertia_web: float,
    omega_web: float,
    thickness: float | None = None,
) -> FlywheelDesign:
    """Size a disc for a deployed web of inertia ``J_s1`` spinning at ``omega_web``.

    ``thickness=None`` evaluates the least thickness.
    """
    r_f = positive("radius", radius)
    sf = positive("safety_factor", safety_factor)
    J_s1 = positive("inertia_web", inertia_web)
    w_web = positive("omega_web_final", omega_web)
    w_max = omega_allowable(material, r_f, sf)
    t_min = thickness_min(material, r_f, sf, J_s1, w_web)
    t = t_min if thickness is None else positive("thickness", thickness)
    J_f = disc_inertia(material, r_f, t)
    w_req = omega_required(J_s1, w_web, J_f)
    return FlywheelDesign(
        omega_allowable=w_max,
        thickness_min=t_min,
        thickness=t,
        mass=disc_mass(material, r_f, t),
        inertia=J_f,
        omega_required=w_req,
        kinetic_energy_flywheel=0.5 * J_f * w_req * w_req,
        kinetic_energy_web=0.5 * J_s1 * w_web * w_web,
        inertia_web=J_s1,
        feasible=w_req <= w_max * (1.0 + 1e-12),
        margin=w_max / w_req,
    )
