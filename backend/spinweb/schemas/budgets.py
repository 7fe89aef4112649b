"""Request and result of ``POST /api/v1/budgets`` and ``spinweb budgets`` (Eqs. 1-4)."""

from __future__ import annotations

from pydantic import ConfigDict, Field

from spinweb.core.limits import BUDGET_RATE

from .common import Number, RequestModel, ResultModel
from .system import BUDGET_SYSTEM, SystemSpec

BUDGET_EXAMPLE = {"system": BUDGET_SYSTEM, "omega_0": 12.6}
"""The paper's free-deployment budget: S = 100 m, r_h = 1 m, omega_0 = 12.6 rad/s (2 rps)."""


class BudgetsRequest(RequestModel):
    """Angular momentum and energy budgets of a free (torque-free) deployment."""

    system: SystemSpec = Field(description="The hub-web system (SI units).")
    omega_0: Number = Field(
        **BUDGET_RATE.bounds(),
        description=f"Spin rate of the stowed system omega_s0 [rad/s], {BUDGET_RATE.text()}.",
        examples=[12.6],
    )

    model_config = ConfigDict(json_schema_extra={"examples": [BUDGET_EXAMPLE]})


class BudgetsResult(ResultModel):
    """Budgets of a free deployment (SI)."""

    inertia_initial: float = Field(description="Stowed inertia J_s0 (Eq. 3) [kg m^2].")
    inertia_final: float = Field(description="Deployed inertia J_s1 (Eq. 4) [kg m^2].")
    omega_ratio: float = Field(description="omega_s1 / omega_s0 = J_s0 / J_s1 [-].")
    omega_initial: float = Field(description="Initial rate omega_s0 [rad/s].")
    omega_final: float = Field(description="Final rate omega_s1 of a free deployment [rad/s].")
    angular_momentum: float = Field(description="Conserved angular momentum L_s [kg m^2/s].")
    kinetic_energy_initial: float = Field(description="Kinetic energy K_s0 (Eq. 2) [J].")
    kinetic_energy_final: float = Field(description="Kinetic energy K_s1 (Eq. 2) [J].")
    energy_to_remove: float = Field(description="K_s0 - K_s1, to be removed [J].")
