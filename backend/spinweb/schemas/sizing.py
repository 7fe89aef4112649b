"""Requests and results of the Fig. 14 search and of mission sizing (docs/sizing.md).

``POST /api/v1/sizing/torque-power`` and ``spinweb sizing``; ``POST /api/v1/sizing/mission``
and ``spinweb mission``.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import ConfigDict, Field, model_validator

from .common import Number, RequestModel, ResultModel
from .flywheel import TI_6AL_4V, MaterialSpec
from .system import PAPER_FIGURE_SYSTEM, PAPER_SYSTEM, SystemSpec

try:
    from spinweb.core.analytical import MAX_RATE
except ImportError:  # pragma: no cover
    MAX_RATE = 1.0e3

MAX_AXIS = 200  # values per grid axis at most (a job may hold 200 x 200 cells)

GridRate = Annotated[float, Field(strict=True, gt=0, le=MAX_RATE)]
GridRadius = Annotated[float, Field(strict=True, gt=0)]

SIZING_EXAMPLE = {
    "system": PAPER_FIGURE_SYSTEM,
    "omega_max": [0.05, 0.1, 0.2, 0.4, 0.8],
    "hub_radius": [1.0, 2.0, 4.0, 6.3, 8.0],
    "criteria": {"deployed_fraction": 0.95, "omega_fraction": 0.05, "horizon": 2.0},
    "flywheel": {"inertia": 6.26},
    "tolerance": 1e-3,
}
"""A Fig. 14 grid on the paper's system with its 6.26 kg m^2 flywheel and its printed arm
equations (arm_model "paper", as the figure was computed)."""

MISSION_EXAMPLE = {
    "system": PAPER_SYSTEM,
    "omega_max": [0.02, 0.05, 0.1, 0.2, 0.4],
    "hub_radius": [2.0, 4.0, 6.3],
    "requirements": {
        "t_deployed_max": 600.0,
        "t_deployed_min": 0.0,
        "torque_limit": 10.0,
        "power_limit": 2.0e4,
        "omega_web_final": 0.25 * 2.0 * math.pi / 60.0,
        "rank_by": "energy_hub",
    },
    "flywheel": {"material": TI_6AL_4V, "radius": 0.4, "safety_factor": 1.3},
    "tolerance": 1e-3,
}
"""A deployment within 10 min, 10 N m and 20 kW, a Ti-6Al-4V flywheel of r_f = 0.4 m, on the
paper's system with the default arm model ("lagrange"): a design question, not a figure."""


class CriteriaSpec(RequestModel):
    """Success test of an arm deployment (docs/sizing.md)."""

    deployed_fraction: Number = Field(
        0.95,
        gt=0,
        lt=1,
        description="t_1 is the first time L >= deployed_fraction * H; after it L must stay "
        "above [-], in (0, 1).",
    )
    omega_fraction: Number = Field(
        0.05,
        ge=0,
        lt=1,
        description="|omega_h| must stay above omega_fraction * omega_max on [0, horizon t_1] "
        "[-], in [0, 1).",
    )
    horizon: Number = Field(
        2.0, ge=1, le=100, description="The run is judged on [0, horizon * t_1] [-], 1 to 100."
    )


class SizingFlywheel(RequestModel):
    """The flywheel: a given inertia, or the least disc per cell (Eqs. 8-9)."""

    inertia: Number | None = Field(
        None,
        gt=0,
        description="Flywheel inertia J_f [kg m^2], > 0; null: the least disc of `material` "
        "and `radius` holding J_s1 omega_web_final (Eq. 8 at the rate of Eq. 9).",
    )
    material: MaterialSpec | None = Field(None, description="Disc material (when sized).")
    radius: Number | None = Field(None, gt=0, description="Disc radius r_f [m], > 0.")
    safety_factor: Number = Field(1.0, ge=1, description="Stress safety factor [-], >= 1.")
    omega_web_final: Number | None = Field(
        None, gt=0, description="Final web rate that sizes the disc [rad/s], > 0."
    )

    @model_validator(mode="after")
    def _one_way(self) -> SizingFlywheel:
        if self.inertia is None and (
            self.material is None or self.radius is None or self.omega_web_final is None
        ):
            raise ValueError(
                "give either inertia, or material, radius and omega_web_final to size the disc"
            )
        return self


def _grid_field(name: str, unit: str, upper: float | None) -> object:
    bound = f" and <= {upper:g}" if upper is not None else ""
    return Field(
        min_length=1,
        max_length=MAX_AXIS,
        description=f"Grid values of {name} [{unit}], each > 0{bound}; 1 to {MAX_AXIS} values.",
    )


class _GridRequest(RequestModel):
    system: SystemSpec = Field(description="The other data; each cell replaces hub_radius.")
    omega_max: list[GridRate] = _grid_field("omega_max (= omega_0)", "rad/s", MAX_RATE)  # type: ignore[assignment]
    hub_radius: list[GridRadius] = _grid_field("the hub radius r_h", "m", None)  # type: ignore[assignment]
    criteria: CriteriaSpec = Field(
        default_factory=CriteriaSpec, description="Success criteria (docs/sizing.md)."
    )
    tolerance: Number = Field(
        1e-3, ge=1e-6, le=0.5, description="Relative bisection tolerance on M_max [-]."
    )
    rtol: Number = Field(
        1e-9, ge=1e-12, le=1e-5, description="Relative tolerance of each integration [-]."
    )

    @property
    def cells(self) -> int:
        """Number of grid cells."""
        return len(self.omega_max) * len(self.hub_radius)


class SizingRequest(_GridRequest):
    """A Fig. 14 search over omega_max x hub_radius."""

    flywheel: SizingFlywheel = Field(
        default_factory=lambda: SizingFlywheel(inertia=6.26),
        description="Flywheel of the power figures; default the paper's J_f = 6.26 kg m^2.",
    )

    model_config = ConfigDict(json_schema_extra={"examples": [SIZING_EXAMPLE]})


class SizingCell(ResultModel):
    """One cell of the search (SI)."""

    omega_max: float = Field(description="omega_max = omega_0 [rad/s].")
    hub_radius: float = Field(description="Hub radius r_h [m].")
    found: bool = Field(description="A successful M_max was found [-].")
    torque_max: float | None = Field(description="Least successful M_max (Eq. 7) [N m].")
    t_deployed: float | None = Field(description="t_1, first time L >= 0.95 H [s].")
    power_hub_peak: float | None = Field(description="Peak |M omega_h| (Eq. 36) [W].")
    power_flywheel_peak: float | None = Field(description="Peak |M omega_f| (Eq. 36) [W].")
    power_motor_peak: float | None = Field(description="Peak |M (omega_h - omega_f)| [W].")
    energy_hub: float | None = Field(description="int P_h dt over [0, 2 t_1] [J].")
    energy_motor: float | None = Field(description="int |M (omega_h - omega_f)| dt [J].")
    omega_hub_min: float | None = Field(description="Least omega_h of the run [rad/s].")
    bracket_low: float | None = Field(description="Largest failing M_max tried [N m].")
    bracket_low_outcome: str = Field(description="Its outcome (hub_slow, retracted, ...) [-].")
    bracket_high_outcome: str = Field(description="Outcome at torque_max ('success') [-].")
    monotone: bool = Field(description="Every monotonicity probe agreed [-].")
    runs: int = Field(description="Simulations run for this cell [-].")
    flywheel_inertia: float | None = Field(
        description="J_f used [kg m^2]; null when not finite (no disc can be sized)."
    )
    omega_flywheel_initial: float | None = Field(
        description="omega_f0 (zero total momentum) [rad/s]; null when not finite."
    )
    omega_flywheel_peak: float | None = Field(description="Largest |omega_f| [rad/s].")
    message: str = Field(description="Why a cell is not found or not monotone [-].")


class SizingResult(ResultModel):
    """All cells, row-major over (omega_max, hub_radius)."""

    cells: list[SizingCell] = Field(description="One entry per (omega_max, hub_radius).")
    tolerance: float = Field(description="Bisection tolerance [-].")
    arm_model: str = Field(description="Arm model of the search, 'lagrange' or 'paper' [-].")
    wall_time: float = Field(description="Wall time of the search [s].")
    warnings: list[str] = Field(description="Cells not found or not monotone [-].")


class Requirements(RequestModel):
    """What the mission demands (SI)."""

    t_deployed_max: Number = Field(gt=0, description="Latest acceptable t_1 [s], > 0.")
    t_deployed_min: Number = Field(0.0, ge=0, description="Earliest acceptable t_1 [s], >= 0.")
    torque_limit: Number | None = Field(
        None, gt=0, description="Largest hub torque of the motor [N m]; null: no limit."
    )
    power_limit: Number | None = Field(
        None,
        gt=0,
        description="Largest motor power |M (omega_h - omega_f)| [W]; null: no limit.",
    )
    omega_web_final: Number = Field(
        gt=0, description="Final web spin rate omega_s1 [rad/s] (sizes the flywheel, Eq. 8)."
    )
    rank_by: Literal["energy_hub", "energy_motor"] = Field(
        "energy_hub", description="Energy that the recommended design minimises [-]."
    )


class MissionFlywheel(RequestModel):
    """The flywheel's material and size; each candidate gets its least thickness."""

    material: MaterialSpec = Field(description="Disc material.")
    radius: Number = Field(gt=0, description="Disc radius r_f [m], > 0.")
    safety_factor: Number = Field(1.0, ge=1, description="Stress safety factor [-], >= 1.")


class MissionRequest(_GridRequest):
    """Inverse sizing: the feasible (omega_max, r_h) and the least-energy design."""

    requirements: Requirements = Field(description="Time window, limits, final rate.")
    flywheel: MissionFlywheel = Field(description="Flywheel material and radius.")

    model_config = ConfigDict(json_schema_extra={"examples": [MISSION_EXAMPLE]})


class Violation(ResultModel):
    """One limit a candidate breaks."""

    limit: str = Field(description="deployment_time, torque_limit, power_limit, ... [-].")
    value: float | None = Field(description="The candidate's value [unit of the limit].")
    bound: float = Field(description="The limit [unit of the limit].")
    ratio: float | None = Field(description="How far over: value/bound, >1 [-].")


class Candidate(SizingCell):
    """A searched cell with the mission's verdict."""

    feasible: bool = Field(description="Meets every limit [-].")
    violations: list[Violation] = Field(description="Limits broken [-].")
    binding_limit: str | None = Field(description="The limit exceeded by most [-].")
    flywheel_thickness_min: float | None = Field(
        description="Least disc thickness (Eqs. 8-9) [m]; null when not finite (none holds)."
    )
    flywheel_mass: float | None = Field(description="Mass of that disc [kg]; null when not finite.")
    flywheel_omega_allowable: float | None = Field(
        description="Allowable disc rate (Eq. 9) [rad/s]; null when not finite."
    )


class MissionResult(ResultModel):
    """Every candidate and the recommendation."""

    candidates: list[Candidate] = Field(description="One per (omega_max, hub_radius).")
    recommended: Candidate | None = Field(description="Least-energy feasible design.")
    feasible_count: int = Field(description="Candidates meeting every limit [-].")
    rank_by: str = Field(description="Energy minimised [-].")
    arm_model: str = Field(description="Arm model of the searches, 'lagrange' or 'paper' [-].")
    wall_time: float = Field(description="Wall time [s].")
    warnings: list[str] = Field(description="Notes (no feasible design, ...) [-].")
