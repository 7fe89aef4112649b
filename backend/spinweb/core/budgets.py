"""Angular momentum and energy budgets of a free deployment (Eqs. 1-6).

If the whole system spins at one rate, ``L_s = J_s omega_s`` (Eq. 1) and
``K_s = J_s omega_s^2 / 2`` (Eq. 2). With no torque ``L_s`` is conserved between the stowed
inertia ``J_s0`` (Eq. 3) and the deployed inertia ``J_s1`` (Eq. 4), so the final rate of a
free deployment is ``omega_s1 = omega_s0 J_s0 / J_s1``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .limits import BUDGET_RATE
from .result import Result, Status, fields_table
from .system import System


def inertia_initial(system: System) -> float:
    """``J_s0 = J_h + (m_w + n m_c) r_h^2`` [kg m^2] (Eq. 3; the paper's case has n = 4)."""
    return system.inertia_stowed()


def inertia_final(system: System) -> float:
    """``J_s1 = J_h + m_w S^2/6 + n m_c S^2/2`` [kg m^2] (Eq. 4; corners at S/sqrt 2)."""
    return system.inertia_deployed()


def angular_momentum(inertia: float, omega: float) -> float:
    """``L_s = J_s omega_s`` [kg m^2/s] (Eq. 1)."""
    return inertia * omega


def kinetic_energy(inertia: float, omega: float) -> float:
    """``K_s = J_s omega_s^2 / 2`` [J] (Eq. 2)."""
    return 0.5 * inertia * omega * omega


UNITS = {
    "inertia_initial": "kg m^2",
    "inertia_final": "kg m^2",
    "omega_ratio": "1",
    "omega_initial": "rad/s",
    "omega_final": "rad/s",
    "angular_momentum": "kg m^2/s",
    "kinetic_energy_initial": "J",
    "kinetic_energy_final": "J",
    "energy_to_remove": "J",
}
"""Unit of each field of :class:`Budget`."""


@dataclass(frozen=True)
class Budget(Result):
    """Result (closed form, so always ``succeeded``; the contract of
    :mod:`spinweb.core.result`) of :func:`free_deployment` (SI)."""

    inertia_initial: float  # J_s0 [kg m^2]
    inertia_final: float  # J_s1 [kg m^2]
    omega_ratio: float  # omega_s1 / omega_s0 = J_s0 / J_s1 [-]
    omega_initial: float  # omega_s0 [rad/s]
    omega_final: float  # omega_s1 [rad/s]
    angular_momentum: float  # L_s, conserved [kg m^2/s]
    kinetic_energy_initial: float  # K_s0 [J]
    kinetic_energy_final: float  # K_s1 [J]
    energy_to_remove: float  # K_s0 - K_s1 [J]

    status = Status.SUCCEEDED
    message = "The budgets of a free deployment are computed in closed form."
    failure = None

    def payload(self) -> dict[str, Any]:
        """The fields (SI, :data:`UNITS`)."""
        return dict(self.__dict__)

    def table(self) -> tuple[dict[str, Any], dict[str, str]]:
        """One row: every field with its unit."""
        return fields_table(self.__dict__, UNITS)


def free_deployment(system: System, omega_0: float) -> Budget:
    """Budgets of a deployment with no torque from ``omega_0`` [rad/s] (Eqs. 1-4)."""
    omega_0 = BUDGET_RATE.check("omega_0", omega_0)
    J0 = inertia_initial(system)
    J1 = inertia_final(system)
    ratio = J0 / J1
    omega_1 = omega_0 * ratio
    K0 = kinetic_energy(J0, omega_0)
    K1 = kinetic_energy(J1, omega_1)
    return Budget(
        inertia_initial=J0,
        inertia_final=J1,
        omega_ratio=ratio,
        omega_initial=omega_0,
        omega_final=omega_1,
        angular_momentum=angular_momentum(J0, omega_0),
        kinetic_energy_initial=K0,
        kinetic_energy_final=K1,
        energy_to_remove=K0 - K1,
    )


def coriolis_ratio(omega: ArrayLike, L: ArrayLike, L_dot: ArrayLike) -> NDArray[np.float64]:
    """``omega L / (2 dL/dt)`` (Eq. 5), centrifugal over Coriolis force; must be >> 1.

    NaN where the arm does not move (``dL/dt = 0``).
    """
    w = np.asarray(omega, dtype=float)
    length = np.asarray(L, dtype=float)
    v = np.asarray(L_dot, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.abs(w * length / (2.0 * v))
    return np.where(v == 0.0, np.nan, out)


def inertial_ratio(omega: ArrayLike, omega_c_dot: ArrayLike) -> NDArray[np.float64]:
    """``omega^2 / (d omega_c/dt)`` (Eq. 6), centrifugal over inertial force; must be >> 1.

    Reported as an absolute value; NaN where ``d omega_c/dt = 0``.
    """
    w = np.asarray(omega, dtype=float)
    d = np.asarray(omega_c_dot, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.abs(w * w / d)
    return np.where(d == 0.0, np.nan, out)
