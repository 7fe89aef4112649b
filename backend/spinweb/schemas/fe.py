"""The FE request (the ``params`` of an ``fe`` job, ``spinweb fe``; docs/fe.md).

Every field is typed, with its unit, range and default: the ranges are the core's
(:data:`spinweb.core.fe.params.LIMITS`), the defaults the core's one source of them
(:func:`spinweb.core.fe.params.defaults`). The rules across fields that need the FE
model's own computations (``web_side / mesh_width`` an even integer, four arms for a web,
``release_time`` before ``t_end`` for ``two_step``) stay in
:meth:`spinweb.core.fe.FEParams.from_dict`, which names the field.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import ConfigDict, Field, model_validator

from spinweb.core.fe import ensemble as _ensemble
from spinweb.core.fe import params as _fe

from .common import Integer, Number, RequestModel
from .control import ControlSpec, NoControl
from .system import SystemSpec

_D = _fe.defaults()
_L = _fe.LIMITS


def _range(name: str) -> dict[str, float]:
    return _L[name].bounds()


class FESimulation(RequestModel):
    """Time span, initial rate and output grid of an FE run."""

    t_end: Number = Field(
        _D["simulation"]["t_end"],
        **_range("simulation.t_end"),
        description=f"Simulated time [s], in (0, {_fe.MAX_T_END:g}].",
        examples=[300.0],
    )
    omega_0: Number | None = Field(
        None,
        **_range("simulation.omega_0"),
        description="Initial rigid spin of hub and folded web [rad/s], >= 0; null: "
        "omega_max for 'droop', 0 for 'spin_up', required for the other laws.",
    )
    initial_length: Number | None = Field(
        None,
        description="Ignored by the FE model (its fold starts with one free element at each "
        "arm tip) [m]; accepted so that an analytical request can be reused.",
    )
    samples: Integer = Field(
        _D["simulation"]["samples"],
        **_range("simulation.samples"),
        description=f"Points of the uniform output grid over [0, t_end] [-], 2 to "
        f"{_fe.MAX_SAMPLES}.",
    )


class CableSpec(RequestModel):
    """Cable material of the web (the cross-section follows from ``system.web_mass``)."""

    youngs_modulus: Number = Field(
        _D["cable"]["youngs_modulus"],
        **_range("cable.youngs_modulus"),
        description="Young's modulus E [Pa], > 0 (Zylon: 180e9).",
    )
    density: Number = Field(
        _D["cable"]["density"],
        **_range("cable.density"),
        description="Density rho [kg/m^3], > 0 (Zylon: 1540).",
    )


# fields whose null means "the default" (the page sends null for an empty input): the
# sections and every field with a default other than null
# Fields whose explicit null means "the default"; ``contact_friction``'s null is a model of
# its own (the sticking contact), so it is not among them.
_NULL_IS_DEFAULT = (
    "control",
    *(k for k, v in _D.items() if v is not None and k != "contact_friction"),
)


class FERequest(RequestModel):
    """One run of the 3D explicit finite-element model (SI units; docs/fe.md)."""

    system: SystemSpec = Field(description="The hub-web system (the arm model is not read).")
    control: ControlSpec = Field(
        default_factory=lambda: NoControl(law="none"),
        description="Hub control law [-] (default: 'none').",
    )
    simulation: FESimulation = Field(
        default_factory=FESimulation, description="Time span, initial rate, output grid."
    )
    deployment: Literal["one_step", "two_step", "arms"] = Field(
        _D["deployment"],
        description="'one_step' (web released at once), 'two_step' (arms first, web at "
        "release_time) or 'arms' (the arms alone, no web) [-].",
    )
    release_time: Number | None = Field(
        None,
        **_range("release_time"),
        description="'two_step' only: time the held arms release the web [s], > 0 and "
        "before simulation.t_end; required there.",
    )
    release_control: ControlSpec | None = Field(
        None, description="'two_step' only: law after the release [-]; null: control."
    )
    mesh_width: Number = Field(
        _D["mesh_width"],
        **_range("mesh_width"),
        description="Grid spacing w of the web [m], > 0; web_side / w an even integer.",
        examples=[2.5],
    )
    cable: CableSpec = Field(default_factory=CableSpec, description="Cable material.")
    damping: Number = Field(
        _D["damping"],
        **_range("damping"),
        description="Stiffness-proportional damping, a fraction of critical at the mesh's top "
        "frequency [-], in [0, 1).",
    )
    mass_damping: Number | None = Field(
        None,
        **_range("mass_damping"),
        description=f"Rate c of the damping of the free nodes' motion relative to their rigid "
        f"rotation [1/s], 0 to {_fe.MAX_MASS_DAMPING:g}; absent or null: the deployment's "
        f"default, {_fe.DEFAULT_MASS_DAMPING:g} for the web ('one_step', 'two_step'), "
        f"{_fe.DEFAULT_MASS_DAMPING_ARMS:g} for 'arms' (GET /api/v1/fe/defaults).",
    )
    contact_friction: Number | None = Field(
        _D["contact_friction"],
        **_range("contact_friction"),
        description=f"Coulomb friction coefficient between the hub and a node it re-captures "
        f"[-], 0 to {_fe.MAX_CONTACT_FRICTION:g}; absent: the default, "
        f"{_D['contact_friction']!r}; null: the sticking contact.",
    )
    cfl: Number = Field(
        _D["cfl"],
        **_range("cfl"),
        description=f"Safety factor on the CFL-stable time step [-], in (0, {_fe.MAX_CFL:g}] "
        "(> 1 is unstable).",
    )
    snapshots: Integer = Field(
        _D["snapshots"],
        **_range("snapshots"),
        description=f"Stored node-position snapshots [-], 0 to {_fe.MAX_SNAPSHOTS}.",
    )
    arm_elements: Integer = Field(
        _D["arm_elements"],
        **_range("arm_elements"),
        description=f"'arms' only: truss elements per arm [-], 2 to {_fe.MAX_ARM_ELEMENTS}.",
    )
    hold_factor: Number = Field(
        _D["hold_factor"],
        **_range("hold_factor"),
        description="Strength of the coil hold, a multiple of a node's centripetal force "
        "[-], 0 to 1e6.",
    )
    coil_prestrain: Number = Field(
        _D["coil_prestrain"],
        **_range("coil_prestrain"),
        description="Strain of the wound cables in the fold [-], 0 to 0.01.",
    )
    initial_state: Literal["folded", "deployed"] = Field(
        _D["initial_state"],
        description="'folded' (a deployment) or 'deployed' (the flat web spinning rigidly: "
        "a verification state) [-].",
    )
    fold: Literal["accordion", "flat"] = Field(
        _D["fold"], description="Web fold across the arms: 'accordion' or 'flat' [-]."
    )

    @model_validator(mode="before")
    @classmethod
    def _nulls_are_defaults(cls, data: Any) -> Any:
        if isinstance(data, dict):
            return {k: v for k, v in data.items() if not (v is None and k in _NULL_IS_DEFAULT)}
        return data

    def to_params(self) -> dict[str, Any]:
        """The params dict of :meth:`spinweb.core.fe.FEParams.from_dict`: every field, the
        defaults filled in (an explicit ``contact_friction`` null stays: the sticking contact),
        except a ``mass_damping`` left out or null, which the core fills from
        :func:`spinweb.core.fe.params.defaults` for the request's deployment (its default
        depends on the deployment)."""
        d = self.model_dump()
        if d.get("mass_damping") is None:
            d.pop("mass_damping", None)
        return d


class FEEnsembleRequest(RequestModel):
    """The same FE request run several times with ``omega_0`` perturbed in its ninth digit:
    the spread of a chaotic deployment (docs/fe.md)."""

    fe: FERequest = Field(description="The FE params of every member.")
    members: Integer = Field(
        _ensemble.DEFAULT_MEMBERS,
        **_ensemble.LIMITS["members"].bounds(),
        description=f"Members [-], 1 to {_ensemble.MAX_MEMBERS}.",
    )
    perturbation: Number = Field(
        _ensemble.DEFAULT_PERTURBATION,
        **_ensemble.LIMITS["perturbation"].bounds(),
        description=f"Relative step of omega_0 between members [-], in (0, "
        f"{_ensemble.MAX_PERTURBATION:g}].",
    )

    model_config = ConfigDict(json_schema_extra={"examples": [{"members": 4}]})
