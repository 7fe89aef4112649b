"""Request and result of ``POST /api/v1/analytical/simulate`` and ``spinweb simulate``."""

from __future__ import annotations

from pydantic import ConfigDict, Field, model_validator

from spinweb.core.analytical import DEFAULT_RTOL, LIMITS, MAX_RATE

from .common import (
    MAX_SAMPLES,
    MAX_T_END,
    PI_10,
    Integer,
    Number,
    RequestModel,
    ResultModel,
    ResultStatus,
)
from .control import ControlSpec
from .flywheel import MaterialSpec
from .system import PAPER_FIGURE_SYSTEM, SystemSpec


class SimulationParams(RequestModel):
    """Time span, initial state and output grid of one analytical run."""

    t_end: Number = Field(
        **LIMITS["simulation.t_end"].bounds(),
        description=f"Simulated time [s], in (0, {MAX_T_END:g}].",
        examples=[300.0],
    )
    omega_0: Number | None = Field(
        None,
        **LIMITS["simulation.omega_0"].bounds(),
        description=(
            f"Initial hub rate omega_h(0) [rad/s], 0 to {MAX_RATE:g}; null: omega_max for "
            "'droop', 0 for 'spin_up', required for 'none' and 'scheduled'."
        ),
        examples=[None],
    )
    initial_length: Number | None = Field(
        None,
        **LIMITS["simulation.initial_length"].bounds(),
        description="Deployed arm length at t = 0, L_0 [m], in (0, H); null: 0.01 H.",
        examples=[None],
    )
    samples: Integer = Field(
        1001,
        **LIMITS["simulation.samples"].bounds(),
        description=f"Points of the uniform output grid over [0, t_end] [-], 2 to {MAX_SAMPLES}.",
        examples=[1001],
    )
    rtol: Number = Field(
        DEFAULT_RTOL,
        **LIMITS["simulation.rtol"].bounds(),
        description="Relative tolerance of the adaptive integrator [-], 1e-13 to 1e-3.",
    )


class SimulationFlywheel(RequestModel):
    """A counter-rotating flywheel driven by the hub motor (+M on the hub, -M on the disc)."""

    inertia: Number = Field(
        **LIMITS["flywheel.inertia"].bounds(),
        description="Flywheel moment of inertia J_f [kg m^2], > 0.",
        examples=[6.26],
    )
    omega_0: Number | None = Field(
        None,
        description=(
            "Initial flywheel rate omega_f0 [rad/s]; null: zero total angular momentum, "
            "J_f omega_f0 = -J_s0 omega_0 (Eq. 3)."
        ),
    )
    omega_allowable: Number | None = Field(
        None,
        **LIMITS["flywheel.omega_allowable"].bounds(),
        description=(
            "The disc's allowable rate omega_f,max [rad/s], > 0 (its burst rate over the "
            "safety factor): a warning when |omega_f| exceeds it. Or give material and radius "
            "instead; null with neither: not checked."
        ),
    )
    material: MaterialSpec | None = Field(
        None,
        description="Disc material: with radius and safety_factor, omega_f,max from Eq. 9.",
    )
    radius: Number | None = Field(
        None, gt=0, description="Disc radius r_f [m], > 0 (with material)."
    )
    safety_factor: Number = Field(
        1.0, ge=1, description="Stress safety factor SF of Eq. 9 [-], >= 1 (with material)."
    )
    power_limit: Number | None = Field(
        None,
        **LIMITS["flywheel.power_limit"].bounds(),
        description=(
            "The motor's power limit [W], > 0: a warning when the motor power "
            "|M (omega_h - omega_f)| exceeds it; null: not checked."
        ),
    )

    @model_validator(mode="after")
    def _one_rate_limit(self) -> SimulationFlywheel:
        if (self.material is None) != (self.radius is None):
            raise ValueError("give material and radius together (Eq. 9 needs both)")
        if self.material is not None and self.omega_allowable is not None:
            raise ValueError("give either omega_allowable or material and radius, not both")
        return self

    def allowable_rate(self) -> float | None:
        """omega_f,max [rad/s]: given, or Eq. 9 of material and radius; None if neither."""
        if self.omega_allowable is not None:
            return float(self.omega_allowable)
        if self.material is None or self.radius is None:
            return None
        from spinweb.core.flywheel import omega_allowable

        return omega_allowable(self.material.to_core(), self.radius, self.safety_factor)


# The paper's figures, with its printed arm equations (arm_model "paper") so that they are
# reproduced; a request that names no arm model gets "lagrange" (docs/analytical.md).
FIG10_DROOP = {
    "system": PAPER_FIGURE_SYSTEM,
    "control": {"law": "droop", "torque_max": 126.0, "omega_max": PI_10},
    "simulation": {"t_end": 300.0, "omega_0": None, "initial_length": None, "samples": 1001},
}
"""Paper Fig. 10: droop control with M_max = 126 N m and omega_max = pi/10 rad/s."""

FIG7_FREE = {
    "system": PAPER_FIGURE_SYSTEM,
    "control": {"law": "none"},
    "simulation": {"t_end": 300.0, "omega_0": PI_10, "samples": 1001},
}
"""Paper Fig. 7: no control, from omega_0 = pi/10 rad/s (the hub reverses, the arms coil back)."""

FIG9_SPIN_UP = {
    "system": PAPER_FIGURE_SYSTEM,
    "control": {"law": "spin_up", "omega_max": PI_10, "ramp_time": 75.0},
    "simulation": {"t_end": 300.0, "samples": 1001},
}
"""Paper Fig. 9: hub spun up from rest to pi/10 rad/s over 75 s."""


class SimulateRequest(RequestModel):
    """One run of the analytical 3-DOF model (Eqs. 10-29)."""

    system: SystemSpec = Field(description="The hub-web system (SI units).")
    control: ControlSpec
    simulation: SimulationParams = Field(description="Time span, initial state, output grid.")
    flywheel: SimulationFlywheel | None = Field(
        None,
        description=(
            "Optional counter-rotating flywheel: adds omega_flywheel [rad/s] and "
            "power_flywheel [W] to the result (Eq. 36)."
        ),
    )

    model_config = ConfigDict(json_schema_extra={"examples": [FIG10_DROOP]})


Series = list[float | None]


class SimulateSummary(ResultModel):
    """Scalars of a run; more may be present. null where a value does not exist."""

    arm_model: str | None = Field(
        None, description="Arm model of the run, 'lagrange' or 'paper' [-]."
    )
    t_deployed: float | None = Field(
        None, description="First time with L >= 0.95 H [s]; null if never."
    )
    omega_hub_min: float | None = Field(None, description="Least hub rate [rad/s].")
    torque_peak: float | None = Field(None, description="Largest |hub torque| [N m].")
    power_hub_peak: float | None = Field(None, description="Largest hub power |M omega_h| [W].")
    power_flywheel_peak: float | None = Field(
        None, description="Largest flywheel power |M omega_f| [W]; null without a flywheel."
    )
    energy_hub: float | None = Field(None, description="Hub energy, integral of P_h dt [J].")
    hub_reversed: bool | None = Field(None, description="The hub rate changed sign [-].")
    coiled_back: bool | None = Field(None, description="An arm wrapped back onto the hub [-].")
    slack: bool | None = Field(None, description="The tension went negative (slack arm) [-].")
    t_hub_reversal: float | None = Field(
        None, description="First time the hub rate changed sign [s]; null if never."
    )


class SimulateResult(ResultModel):
    """Time series on the uniform grid of ``samples`` points over [0, t_end].

    Non-finite values (e.g. a ratio where its denominator is 0) are null.
    """

    t: Series = Field(description="Time [s].")
    arm_length: Series = Field(description="Deployed arm length L [m].")
    alpha: Series = Field(description="Arm angle alpha = phi + varphi (Eq. 29) [rad].")
    omega_hub: Series = Field(description="Hub angular velocity omega_h [rad/s].")
    omega_corner: Series = Field(description="Corner angular velocity about the hub axis [rad/s].")
    torque: Series = Field(description="Hub torque M [N m].")
    tension: Series = Field(description="Arm root tension N [N] (negative: slack arm).")
    power_hub: Series = Field(description="Hub power |M omega_h| [W] (Eq. 36).")
    energy_hub: Series | None = Field(None, description="Integral of the hub power [J].")
    angular_momentum: Series | None = Field(
        None, description="Angular momentum of hub and web [kg m^2/s]."
    )
    kinetic_energy: Series | None = Field(None, description="Kinetic energy of hub and web [J].")
    coriolis_ratio: Series | None = Field(
        None, description="omega L / (2 dL/dt), Eq. 5 [-]; null where dL/dt = 0."
    )
    inertial_ratio: Series | None = Field(
        None, description="omega^2 / (d omega_c/dt), Eq. 6 [-]; null where undefined."
    )
    phase: Series | None = Field(
        None, description="Phase of the arms per sample [-]: 0 held, 1 coiled, 2 free."
    )
    arm_speed: Series | None = Field(None, description="Deployment speed dL/dt [m/s].")
    omega_flywheel: Series | None = Field(
        None, description="Flywheel angular velocity [rad/s] (with a flywheel only)."
    )
    power_flywheel: Series | None = Field(
        None, description="Flywheel power |M omega_f| [W] (with a flywheel only)."
    )
    summary: SimulateSummary = Field(description="Scalars of the run.")
    warnings: list[str] = Field(
        default_factory=list,
        description="Model warnings [-]: slack arm, hub reversal, coil-back, Eq. 5 ratio < 1.",
    )
    status: ResultStatus = Field(
        description="How the run ended [-]: 'succeeded' (reached t_end), 'failed' or "
        "'limit_reached' (the step budget SPINWEB_MAX_STEPS)."
    )
    failure: str | None = Field(
        None,
        description="What stopped a run that did not succeed [-]: 'non_finite', "
        "'step_too_small', 'singular' or 'max_steps'; null on success.",
    )
    code: int = Field(
        description="The integrator's status code [-]: 0 reached t_end, < 0 stopped early "
        "(-1 max_steps, -2 step_too_small, -3 non_finite, -4 singular); the 'status' of "
        "results before 0.2, kept for old clients."
    )
    success: bool = Field(description="True when the run reached t_end [-].")
    message: str = Field("", description="Integrator message [-].")
    units: dict[str, str] | None = Field(None, description="Unit of each series [-].")
