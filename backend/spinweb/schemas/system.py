"""The physical hub-web system (paper Table 1; docs/analytical.md)."""

from __future__ import annotations

from typing import Literal

from pydantic import ConfigDict, Field

from .common import Integer, Number, RequestModel

PAPER_SYSTEM = {
    "hub_mass": 100.0,
    "hub_radius": 6.3,
    "hub_inertia": None,
    "web_side": 100.0,
    "web_mass": 122.0,
    "corner_mass": 1.0,
    "arms": 4,
    "arm_length": None,
    "coiled_mass_on_hub": False,
    "arm_model": "lagrange",
}
"""The system the paper simulates (S = 100 m, r_h = 6.3 m, m_h = 100 kg, m_w = 122 kg), with
the default, momentum-conserving arm model: the paper's data as a user starts from it."""

PAPER_FIGURE_SYSTEM = {**PAPER_SYSTEM, "arm_model": "paper"}
"""The same system with the paper's printed arm equations: what its Figs. 7-14 were computed
with, so the presets that reproduce a figure use it."""

BUDGET_SYSTEM = {**PAPER_SYSTEM, "hub_radius": 1.0}
"""The paper's budget example (S = 100 m, r_h = 1 m), also used for its flywheel example (the
budgets and the flywheel do not depend on the arm model)."""


class SystemSpec(RequestModel):
    """Hub, folded web and corner masses (SI units). Rule across fields: r_h < H."""

    hub_mass: Number = Field(gt=0, description="Hub mass m_h [kg], > 0.", examples=[100.0])
    hub_radius: Number = Field(
        gt=0,
        description="Hub radius r_h [m], > 0 and smaller than the arm length H.",
        examples=[6.3],
    )
    hub_inertia: Number | None = Field(
        None,
        gt=0,
        description="Hub moment of inertia J_h [kg m^2], > 0; null: a uniform disc, m_h r_h^2 / 2.",
        examples=[None],
    )
    web_side: Number = Field(
        gt=0, description="Side S of the square web [m], > 0.", examples=[100.0]
    )
    web_mass: Number = Field(
        ge=0,
        description="Web mass m_w [kg], >= 0 (0 is the point-mass limit, the classic yo-yo).",
        examples=[122.0],
    )
    corner_mass: Number = Field(
        gt=0, description="Mass m_c at each arm tip (web corner) [kg], > 0.", examples=[1.0]
    )
    arms: Integer = Field(4, ge=2, description="Number of arms n [-], >= 2.", examples=[4])
    arm_length: Number | None = Field(
        None,
        gt=0,
        description="Deployed arm length H [m], > r_h; null: S / 2.",
        examples=[None],
    )
    coiled_mass_on_hub: bool = Field(
        False,
        description=(
            "'paper' arm model only: count the still-coiled web mass m_w (1 - L^2/H^2) at r_h "
            "in the hub inertia [-] (true/false); the 'lagrange' model always counts it."
        ),
    )
    arm_model: Literal["paper", "lagrange"] = Field(
        "lagrange",
        description=(
            "Arm equations of motion [-]: 'lagrange' (default: the paper's kinematics with "
            "Lagrange's equations; conserves angular momentum and energy, and the FE model "
            "follows it) or 'paper' (Eqs. 18-28 as printed: reproduces the paper's figures, "
            "loses angular momentum with web mass). Read by the analytical model and the "
            "sizing searches; the budgets, the flywheel and the FE model ignore it."
        ),
    )

    model_config = ConfigDict(json_schema_extra={"examples": [PAPER_SYSTEM]})

    def to_core(self):  # -> spinweb.core.system.System
        """The core :class:`~spinweb.core.system.System` (may raise ``InvalidInput``)."""
        from spinweb.core.system import System

        return System(**self.model_dump())
