"""Inverse mission sizing: which (omega_max, r_h) meet a mission's limits, and which is best.

For every candidate of a grid the Fig. 14 search (:mod:`spinweb.core.sizing`) gives the least
droop torque ``M_max``, with the flywheel of the candidate: the thinnest disc of the given
material and radius that can hold the deployed system's angular momentum at the required final
web rate (Eqs. 8-9). The candidate is then checked against the mission's limits:

=====================  ===========================================================
limit                  violated when
=====================  ===========================================================
``deployment_time``    ``t_deployed`` outside ``[t_deployed_min, t_deployed_max]``
``torque_limit``       ``M_max`` above the motor's torque
``power_limit``        peak motor power ``|M (omega_h - omega_f)|`` above the limit
``flywheel_speed``     the flywheel spins past its allowable rate (Eq. 9) during the run
``no_solution``        no ``M_max`` deploys the arms at all
=====================  ===========================================================

The recommended design is the feasible candidate of least energy (``energy_hub`` by default,
or ``energy_motor``). An infeasible candidate names its binding limit: the one it exceeds by
the largest factor. The searches use the system's arm model (``"lagrange"`` by default),
which the result reports as ``arm_model``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from .budgets import inertia_final
from .errors import InvalidInput, positive
from .flywheel import Material, disc_mass, omega_allowable, thickness_min
from .result import Result, Status, records_csv
from .sizing import (
    CELL_UNITS,
    DEFAULT_TOLERANCE,
    Cell,
    Criteria,
    FlywheelSpec,
    cell_system,
    check_grid,
    torque_power_search,
)
from .system import System

RANK_BY = ("energy_hub", "energy_motor")


@dataclass(frozen=True)
class Mission:
    """A mission's requirements (SI).

    Parameters
    ----------
    t_deployed_max : float
        Latest acceptable deployment time t_1 [s].
    omega_web_final : float
        Final spin rate of the deployed web [rad/s] (sizes the flywheel, Eq. 8).
    material : Material
        Flywheel material.
    flywheel_radius : float
        Flywheel radius r_f [m].
    safety_factor : float
        Stress safety factor of the flywheel (Eq. 9).
    t_deployed_min : float
        Earliest acceptable deployment time [s] (default 0).
    torque_limit : float or None
        Largest hub torque the motor can give [N m]; None: no limit.
    power_limit : float or None
        Largest motor power [W]; None: no limit.
    rank_by : {"energy_hub", "energy_motor"}
        Energy that the recommended design minimises.
    """

    t_deployed_max: float
    omega_web_final: float
    material: Material
    flywheel_radius: float
    safety_factor: float = 1.0
    t_deployed_min: float = 0.0
    torque_limit: float | None = None
    power_limit: float | None = None
    rank_by: str = "energy_hub"

    def __post_init__(self) -> None:
        positive("t_deployed_max", self.t_deployed_max)
        if self.t_deployed_min < 0.0 or self.t_deployed_min >= self.t_deployed_max:
            raise InvalidInput("t_deployed_min", "must be in [0, t_deployed_max)")
        positive("omega_web_final", self.omega_web_final)
        positive("flywheel_radius", self.flywheel_radius)
        positive("safety_factor", self.safety_factor)
        if self.torque_limit is not None:
            positive("torque_limit", self.torque_limit)
        if self.power_limit is not None:
            positive("power_limit", self.power_limit)
        if self.rank_by not in RANK_BY:
            raise InvalidInput("rank_by", f"must be one of {', '.join(RANK_BY)}")


@dataclass
class Candidate:
    """One (omega_max, r_h) checked against the mission."""

    cell: Cell
    feasible: bool
    violations: list[dict[str, Any]]
    binding_limit: str | None
    flywheel_thickness_min: float
    flywheel_mass: float
    flywheel_inertia: float
    flywheel_omega_allowable: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: the cell's fields, the flywheel and the verdict."""
        d = self.cell.to_dict()
        d.update(
            feasible=self.feasible,
            violations=self.violations,
            binding_limit=self.binding_limit,
            flywheel_thickness_min=self.flywheel_thickness_min,
            flywheel_mass=self.flywheel_mass,
            flywheel_inertia=self.flywheel_inertia,
            flywheel_omega_allowable=self.flywheel_omega_allowable,
        )
        return d


CANDIDATE_UNITS = {
    **CELL_UNITS,
    "flywheel_thickness_min": "m",
    "flywheel_mass": "kg",
    "flywheel_omega_allowable": "rad/s",
}


@dataclass
class MissionResult(Result):
    """All candidates and the recommendation (the result contract of
    :mod:`spinweb.core.result`; a mission sizing always ends ``succeeded``: an infeasible
    mission is an answer, each candidate names its binding limit)."""

    candidates: list[Candidate]
    recommended: Candidate | None
    rank_by: str
    wall_time: float
    arm_model: str  # arm model of the searches, "lagrange" or "paper"
    warnings: list[str] = field(default_factory=list)
    status: Status = Status.SUCCEEDED
    message: str = ""
    failure: str | None = None

    def payload(self) -> dict[str, Any]:
        """Candidates, the recommended one, counts, ranking, arm model and warnings."""
        return {
            "candidates": [c.to_dict() for c in self.candidates],
            "recommended": self.recommended.to_dict() if self.recommended else None,
            "feasible_count": sum(c.feasible for c in self.candidates),
            "rank_by": self.rank_by,
            "arm_model": self.arm_model,
            "wall_time": self.wall_time,
            "warnings": list(self.warnings),
        }

    def to_csv(self) -> str:
        """One row per candidate (its scalar fields, with units)."""
        return records_csv([c.to_dict() for c in self.candidates], CANDIDATE_UNITS)


def check_candidate(cell: Cell, mission: Mission, system: System) -> Candidate:
    """The mission's verdict on one searched cell."""
    J_s1 = inertia_final(system)
    t_min = thickness_min(
        mission.material,
        mission.flywheel_radius,
        mission.safety_factor,
        J_s1,
        mission.omega_web_final,
    )
    w_allow = omega_allowable(mission.material, mission.flywheel_radius, mission.safety_factor)
    mass = disc_mass(mission.material, mission.flywheel_radius, t_min)
    violations: list[dict[str, Any]] = []

    def over(limit: str, value: float, bound: float, ratio: float) -> None:
        violations.append({"limit": limit, "value": value, "bound": bound, "ratio": ratio})

    if not cell.found or cell.torque_max is None:
        over("no_solution", float("inf"), 0.0, float("inf"))
    else:
        t1 = cell.t_deployed if cell.t_deployed is not None else float("inf")
        if t1 > mission.t_deployed_max:
            over("deployment_time", t1, mission.t_deployed_max, t1 / mission.t_deployed_max)
        elif t1 < mission.t_deployed_min:
            over("deployment_time", t1, mission.t_deployed_min, mission.t_deployed_min / t1)
        if mission.torque_limit is not None and cell.torque_max > mission.torque_limit:
            over(
                "torque_limit",
                cell.torque_max,
                mission.torque_limit,
                cell.torque_max / mission.torque_limit,
            )
        p = cell.power_motor_peak or 0.0
        if mission.power_limit is not None and p > mission.power_limit:
            over("power_limit", p, mission.power_limit, p / mission.power_limit)
        wf = cell.omega_flywheel_peak or 0.0
        if wf > w_allow * (1.0 + 1e-9):
            over("flywheel_speed", wf, w_allow, wf / w_allow)
    binding = max(violations, key=lambda v: v["ratio"])["limit"] if violations else None
    return Candidate(
        cell=cell,
        feasible=not violations,
        violations=violations,
        binding_limit=binding,
        flywheel_thickness_min=t_min,
        flywheel_mass=mass,
        flywheel_inertia=cell.flywheel_inertia,
        flywheel_omega_allowable=w_allow,
    )


def size_mission(
    system: System,
    mission: Mission,
    omega_max: Sequence[float],
    hub_radius: Sequence[float],
    criteria: Criteria | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> MissionResult:
    """Search the candidate grid and recommend the least-energy design that meets every limit."""
    check_grid("omega_max", omega_max)
    rs = check_grid("hub_radius", hub_radius)
    flywheel = FlywheelSpec(
        material=mission.material,
        radius=mission.flywheel_radius,
        safety_factor=mission.safety_factor,
        omega_web_final=mission.omega_web_final,
    )
    search = torque_power_search(
        system,
        omega_max,
        rs,
        criteria=criteria,
        flywheel=flywheel,
        tolerance=tolerance,
        workers=workers,
        progress=progress,
    )
    systems = {r: cell_system(system, r) for r in rs}
    candidates = [check_candidate(c, mission, systems[c.hub_radius]) for c in search.cells]
    feasible = [c for c in candidates if c.feasible]

    def energy(c: Candidate) -> float:
        v = getattr(c.cell, mission.rank_by)
        return float(v) if v is not None else float("inf")

    recommended = min(feasible, key=energy) if feasible else None
    warnings = list(search.warnings)
    if recommended is None:
        counts: dict[str, int] = {}
        for c in candidates:
            if c.binding_limit:
                counts[c.binding_limit] = counts.get(c.binding_limit, 0) + 1
        worst = ", ".join(f"{k} ({v} candidates)" for k, v in sorted(counts.items()))
        warnings.append(f"no candidate meets every limit; binding limits: {worst}")
    return MissionResult(
        candidates=candidates,
        recommended=recommended,
        rank_by=mission.rank_by,
        wall_time=search.wall_time,
        warnings=warnings,
        arm_model=search.arm_model,
        message=f"{len(feasible)} of {len(candidates)} candidates meet every limit",
    )
