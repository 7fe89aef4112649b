"""Request and result of ``POST /api/v1/flywheel`` and ``spinweb flywheel`` (Eqs. 8, 9, 36)."""

from __future__ import annotations

import math

from pydantic import ConfigDict, Field

from spinweb.core.limits import FLYWHEEL_LIMITS

from .common import Number, RequestModel, ResultModel
from .system import BUDGET_SYSTEM, SystemSpec

TI_6AL_4V = {"density": 4450.0, "poisson_ratio": 0.33, "ultimate_strength": 900e6}
"""Ti-6Al-4V, the paper's flywheel material."""

_F = FLYWHEEL_LIMITS  # the range of each input, the core's (docs/reliability.md)

FLYWHEEL_EXAMPLE = {
    "system": BUDGET_SYSTEM,
    "material": TI_6AL_4V,
    "safety_factor": 1.3,
    "radius": 0.4,
    "thickness": 0.035,
    "omega_web_final": 0.25 * 2.0 * math.pi / 60.0,
}
"""The paper's flywheel: Ti-6Al-4V, SF 1.3, r_f = 0.4 m, 35 mm, web at 0.25 rpm."""


class MaterialSpec(RequestModel):
    """Isotropic flywheel material."""

    density: Number = Field(
        **_F["material.density"].bounds(),
        description=f"Density rho [kg/m^3], {_F['material.density'].text()}.",
        examples=[4450.0],
    )
    poisson_ratio: Number = Field(
        **_F["material.poisson_ratio"].bounds(),
        description="Poisson's ratio nu [-], in (-1, 0.5).",
        examples=[0.33],
    )
    ultimate_strength: Number = Field(
        **_F["material.ultimate_strength"].bounds(),
        description=f"Ultimate strength sigma [Pa], {_F['material.ultimate_strength'].text()}.",
        examples=[900e6],
    )

    model_config = ConfigDict(json_schema_extra={"examples": [TI_6AL_4V]})

    def to_core(self):  # -> spinweb.core.flywheel.Material
        """The core :class:`~spinweb.core.flywheel.Material` (may raise ``InvalidInput``)."""
        from spinweb.core.flywheel import Material

        return Material(**self.model_dump())


class FlywheelRequest(RequestModel):
    """Size a solid counter-rotating disc for zero total angular momentum."""

    system: SystemSpec = Field(description="The hub-web system; its J_s1 (Eq. 4) is used.")
    material: MaterialSpec = Field(description="Disc material.")
    safety_factor: Number = Field(
        1.0,
        **_F["safety_factor"].bounds(),
        description=f"Stress safety factor SF [-], {_F['safety_factor'].text()}.",
        examples=[1.3],
    )
    radius: Number = Field(
        **_F["radius"].bounds(),
        description=f"Disc radius r_f [m], {_F['radius'].text()}.",
        examples=[0.4],
    )
    thickness: Number | None = Field(
        None,
        **_F["thickness"].bounds(),
        description=f"Disc thickness t [m], {_F['thickness'].text()}; null: the least "
        "thickness t_min.",
        examples=[0.035],
    )
    omega_web_final: Number = Field(
        **_F["omega_web_final"].bounds(),
        description="Final spin rate of the deployed web omega_s1 [rad/s], "
        f"{_F['omega_web_final'].text()}.",
        examples=[FLYWHEEL_EXAMPLE["omega_web_final"]],
    )

    model_config = ConfigDict(json_schema_extra={"examples": [FLYWHEEL_EXAMPLE]})


class FlywheelResult(ResultModel):
    """Disc design (SI)."""

    omega_allowable: float = Field(description="Allowable disc spin (Eq. 9, with SF) [rad/s].")
    thickness_min: float = Field(description="Least thickness [m].")
    thickness: float = Field(description="Thickness evaluated [m].")
    mass: float = Field(description="Disc mass rho pi r_f^2 t [kg].")
    inertia: float = Field(description="Disc inertia J_f = rho pi r_f^4 t / 2 [kg m^2].")
    omega_required: float = Field(description="Required disc spin J_s1 omega_s1 / J_f [rad/s].")
    kinetic_energy_flywheel: float = Field(description="Disc kinetic energy at omega_required [J].")
    kinetic_energy_web: float = Field(description="Web kinetic energy J_s1 omega_s1^2 / 2 [J].")
    inertia_web: float = Field(description="Deployed system inertia J_s1 (Eq. 4) [kg m^2].")
    feasible: bool = Field(description="omega_required <= omega_allowable [-].")
    margin: float = Field(description="omega_allowable / omega_required [-].")
