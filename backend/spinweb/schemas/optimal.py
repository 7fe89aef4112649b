"""Request and result of ``POST /api/v1/control/optimize``, ``spinweb optimize`` and jobs of
kind ``optimize`` (docs/optimal.md).

The shortest request is the system and ``omega_0``: without a torque limit the limits are
those of the sizing search's least droop law for this cell (``limits_from: "least_droop"``,
the figures an optimum is to beat), so it answers the least hub energy law that deploys as
fast as that law within its peak torque and power. Give ``limits.torque_max`` (and a deadline)
for the hardware's own limits; everything else has the default of the core
(:class:`spinweb.core.optimal.Problem`).
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import ConfigDict, Field, ValidationError, model_validator
from pydantic_core import InitErrorDetails, PydanticCustomError

from spinweb.core.analytical import MAX_RATE
from spinweb.core.optimal import LIMIT_MINIMA, MAX_KNOTS

from .common import MAX_SAMPLES, MAX_T_END, PI_10, Integer, Number, RequestModel, ResultModel
from .control import LAWS, ControlSpec, DroopControl
from .errors import error, union_tags
from .system import PAPER_SYSTEM, SystemSpec

OPTIMIZE_EXAMPLE: dict[str, Any] = {
    "system": PAPER_SYSTEM,
    "omega_0": PI_10,
    "limits_from": "least_droop",
}
"""The paper's system from pi/10 rad/s, held to the limits of its least droop law (the
sizing search's): the least hub energy with 20 graded time knots."""

OPTIMIZE_LIMITS_EXAMPLE: dict[str, Any] = {
    "system": PAPER_SYSTEM,
    "omega_0": PI_10,
    "objective": "energy_hub",
    "limits": {"torque_max": 390.0, "power_max": 32.0, "t_deployed_max": 30.0},
}
"""The same with the limits given: 390 N m, 32 W, deployed by 30 s."""


class OptimizeLimits(RequestModel):
    """The constraints (SI). null: not imposed (``omega_margin`` absent: omega_0 / 20)."""

    torque_max: Number | None = Field(
        None,
        ge=LIMIT_MINIMA["torque_max"],
        description="Largest hub torque M_max [N m], > 0; absent (and no limits_from): the "
        "limits are the least droop law's (limits_from 'least_droop').",
        examples=[390.0],
    )
    torque_min: Number | None = Field(
        None,
        description="Smallest hub torque [N m], below torque_max; null: 0 for a table with an "
        "energy or power objective, -torque_max for 'time' and the droop law.",
    )
    power_max: Number | None = Field(
        None,
        ge=LIMIT_MINIMA["power_max"],
        description=f"Largest hub power |M omega_h| [W], >= {LIMIT_MINIMA['power_max']:g}; "
        "null: none.",
    )
    omega_margin: Number | None = Field(
        None,
        description="omega_h >= omega_margin throughout [rad/s]; absent: omega_0 / 20 (the "
        "sizing criterion); null: not imposed.",
    )
    t_deployed_max: Number | None = Field(
        None,
        ge=LIMIT_MINIMA["t_deployed_max"],
        description="L >= 0.95 H by this time [s], > 0; required with torque_max unless the "
        "objective is 'time' (there it bounds T) or limits_from is set.",
        examples=[30.0],
    )
    hold_deployed: bool = Field(
        True, description="L >= 0.95 H from the deadline to the end (no coil-back) [-]."
    )
    omega_final_min: Number | None = Field(
        None, description="Least final hub rate omega_h(t_end) [rad/s]; null: none."
    )
    omega_final_max: Number | None = Field(
        None, description="Largest final hub rate omega_h(t_end) [rad/s]; null: none."
    )
    settling_time: Number | None = Field(
        None,
        ge=LIMIT_MINIMA["settling_time"],
        description="The settling window, the last settling_time of the horizon [s], > 0; "
        "required with alpha_max or omega_deviation_max.",
    )
    alpha_max: Number | None = Field(
        None,
        ge=LIMIT_MINIMA["alpha_max"],
        description="|alpha| <= alpha_max over the settling window [rad], >= "
        f"{LIMIT_MINIMA['alpha_max']:g}.",
    )
    omega_deviation_max: Number | None = Field(
        None,
        ge=0,
        description="|omega_h - omega_h(t_end)| <= omega_deviation_max over the settling "
        "window [rad/s], >= 0.",
    )


class OptimizeTable(RequestModel):
    """The tabulated law whose knot torques are the decision variables."""

    variable: Literal["time", "arm_length"] = Field(
        "time",
        description="'time': M(t), knots over the horizon (an open-loop history); "
        "'arm_length': M(L), knots uniform over [L_0, H] (a gain schedule, a feedback law) [-].",
    )
    knots: Integer = Field(
        20,
        ge=2,
        le=MAX_KNOTS,
        description=f"Knots K [-], 2 to {MAX_KNOTS}: one decision variable (and one model run "
        "per gradient) each.",
    )
    spacing: Literal["graded", "uniform"] = Field(
        "graded",
        description="Time knots at t_end (k / (K - 1))^1.5 ('graded': fine early, where the hub "
        "despins fast) or uniform [-].",
    )


class OptimizeFlywheel(RequestModel):
    """The counter-rotating flywheel of ``energy_motor`` (pre-spun to zero total momentum)."""

    inertia: Number = Field(gt=0, description="Flywheel inertia J_f [kg m^2], > 0.")


class OptimizeSolver(RequestModel):
    """SLSQP and the model runs."""

    samples: Integer = Field(
        201, ge=11, le=100_001, description="Points of the constraint grid [-], 11 to 100001."
    )
    rtol: Number = Field(
        1e-9, ge=1e-13, le=1e-5, description="Integrator tolerance of every run [-]."
    )
    max_iterations: Integer = Field(
        200, ge=1, le=100_000, description="SLSQP iterations at most [-]."
    )
    tolerance: Number = Field(
        1e-6,
        ge=1e-12,
        le=1e-2,
        description="SLSQP's ftol on the objective scaled to 1 at the start [-].",
    )
    workers: Integer = Field(
        1,
        ge=1,
        le=64,
        description="Threads of the finite-difference runs [-] (at most the server's cores, "
        "or a job's threads).",
    )


class OptimizeRequest(RequestModel):
    """An optimal-control problem of the arm deployment (docs/optimal.md)."""

    system: SystemSpec = Field(description="The hub-web system; its arm_model is optimised.")
    omega_0: Number = Field(
        gt=0, le=MAX_RATE, description=f"Initial hub rate [rad/s], in (0, {MAX_RATE:g}]."
    )
    objective: Literal["energy_hub", "energy_motor", "power_peak", "time"] = Field(
        "energy_hub",
        description="Minimised [-]: 'energy_hub' (int |M omega_h| dt), 'energy_motor' (with the "
        "flywheel, Eq. 36), 'power_peak' (max |M omega_h|) or 'time' (the deployment time).",
    )
    limits: OptimizeLimits = Field(
        default_factory=OptimizeLimits, description="The constraints (required: torque_max)."
    )
    limits_from: Literal["least_droop"] | None = Field(
        None,
        description="'least_droop': the limits not given are those of the sizing search's "
        "least droop law for (omega_0, system.hub_radius): its peak torque and hub power, "
        "its deployment time t_1 as the deadline, the hub margin omega_0/20, no coil-back; "
        "the result's 'reference' holds that law. null (default): 'least_droop' when "
        "limits.torque_max is not given, else only the limits given [-].",
    )
    variables: Literal["table", "droop"] = Field(
        "table",
        description="Decision variables [-]: the table's knot torques, or parameters of the "
        "droop law 'droop' (droop_parameters).",
    )
    table: OptimizeTable = Field(default_factory=OptimizeTable, description="The table.")
    droop: DroopControl | None = Field(
        None,
        description="variables 'droop': the droop law that starts the search; its "
        "droop_parameters are optimised.",
    )
    droop_parameters: list[Literal["torque_max", "omega_max", "off_time"]] = Field(
        default_factory=lambda: ["torque_max"],
        min_length=1,
        max_length=3,
        description="variables 'droop': which of its parameters are optimised [-].",
    )
    initial: ControlSpec | None = Field(
        None,
        description="Start of a table: a law, read at each knot's time (or when L first "
        "reaches it); null (and no initial_torques): the droop law stalling at torque_max, "
        "M = torque_max (1 - omega_h / omega_0).",
    )
    initial_torques: list[Number] | None = Field(
        None,
        min_length=2,
        description="Start of a table: the knot torques themselves [N m], one per knot; not "
        "with initial.",
    )
    t_initial: Number | None = Field(
        None, gt=0, description="'time': the first guess of T [s]; null: the start's own."
    )
    horizon: Number = Field(
        2.0,
        ge=1,
        le=100,
        description="The horizon over the deadline (over T for 'time') [-], 1 to 100.",
    )
    t_end: Number | None = Field(
        None,
        gt=0,
        le=MAX_T_END,
        description="The horizon [s]; null: horizon x t_deployed_max. Not with 'time'.",
    )
    initial_length: Number | None = Field(
        None, gt=0, description="Stowed arm length L_0 [m], in (0, H); null: 0.01 H."
    )
    flywheel: OptimizeFlywheel | None = Field(
        None,
        description="The flywheel of 'energy_motor' (and of the energies reported); null: the "
        "paper's 6.26 kg m^2 disc for 'energy_motor', none otherwise.",
    )
    solver: OptimizeSolver = Field(default_factory=OptimizeSolver, description="SLSQP.")
    output_samples: Integer = Field(
        1001,
        ge=2,
        le=MAX_SAMPLES,
        description=f"Samples of the replayed run in the result ('run') [-], 2 to "
        f"{MAX_SAMPLES}; the verdict is taken on a replay of 2001 samples.",
    )

    model_config = ConfigDict(json_schema_extra={"examples": [OPTIMIZE_EXAMPLE]})

    @model_validator(mode="before")
    @classmethod
    def _default_margin(cls, data: Any) -> Any:
        """``limits.omega_margin`` absent: omega_0 / 20 (an explicit null: not imposed)."""
        if isinstance(data, dict):
            lim = data.get("limits")
            w0 = data.get("omega_0")
            ok = isinstance(w0, int | float) and not isinstance(w0, bool)
            if lim is None and "limits" not in data:
                lim = {}
            if isinstance(lim, dict) and "omega_margin" not in lim and ok:
                data = {**data, "limits": {**lim, "omega_margin": float(w0) / 20.0}}
        return data

    @model_validator(mode="after")
    def _one_start(self) -> OptimizeRequest:
        if self.initial is not None and self.initial_torques is not None:
            detail = InitErrorDetails(
                type=PydanticCustomError("one_start", "must not be given with initial"),
                loc=("initial_torques",),
                input=self.initial_torques,
            )
            raise ValidationError.from_exception_data("OptimizeRequest", [detail])
        return self

    @property
    def variable_count(self) -> int:
        """Decision variables of the problem: knots (or droop parameters), plus T for
        'time' and the peak for 'power_peak'."""
        n = self.table.knots if self.variables == "table" else len(self.droop_parameters)
        return n + (1 if self.objective in ("time", "power_peak") else 0)

    @property
    def limits_source(self) -> Literal["least_droop"] | None:
        """Where the limits not given come from: ``limits_from``, or ``"least_droop"`` when
        neither it nor ``limits.torque_max`` is given (the shortest request)."""
        if self.limits_from is not None:
            return self.limits_from
        return "least_droop" if self.limits.torque_max is None else None

    def missing(self) -> list[dict[str, Any]]:
        """The limits a request with its own torque limit must give (422 errors)."""
        if self.limits_source is not None or self.objective == "time":
            return []
        out = []
        if self.limits.t_deployed_max is None:
            out.append(
                error(
                    ("limits", "t_deployed_max"),
                    f"is required for the {self.objective!r} objective with a torque_max "
                    "(the deadline), or set limits_from: 'least_droop'",
                    "missing",
                )
            )
        return out


union_tags("initial", LAWS)  # initial.knots[2], not initial.table.knots[2]


class OptimizeResult(ResultModel):
    """The optimum, its verdict and its replayed run (docs/optimal.md)."""

    status: str = Field(
        description="'succeeded' (optimal, every constraint met on the replay), "
        "'limit_reached' (iteration or wall-time limit), 'failed' (infeasible or not "
        "converged) or 'cancelled' [-]."
    )
    failure: str | None = Field(
        description="'infeasible', 'not_converged', 'max_iterations', 'time_limit'; null on "
        "success [-]."
    )
    success: bool = Field(description="status == 'succeeded' [-].")
    message: str = Field(
        description="How it ended; an infeasible problem names the binding constraint [-]."
    )
    code: int = Field(
        description="0 optimal, 1 iteration limit, 2 infeasible, 3 stopped, 4 cancelled, "
        "5 time limit [-]."
    )
    method: str = Field(description="'SLSQP' [-].")
    objective: str = Field(description="The objective minimised [-].")
    fun: float | None = Field(description="The objective at the optimum [J, W or s].")
    x: list[float | None] = Field(description="Decision variables at the optimum (SI).")
    control: dict[str, Any] = Field(
        description="The optimal law in the form of a request's control (paste it into an "
        "analytical or FE request) [-]."
    )
    table: dict[str, Any] | None = Field(
        description="The optimal table: variable, knots [s or m], torque [N m]; null for "
        "the droop law."
    )
    iterations: int = Field(description="SLSQP iterations [-].")
    model_runs: int = Field(description="Runs of the compiled integrator, every one [-].")
    constraint_violation: float | None = Field(
        description="Largest excess over a bound, relative to its scale [-]."
    )
    violations: list[dict[str, Any]] = Field(description="Constraints missed [-].")
    binding_constraint: str | None = Field(description="The worst violated constraint [-].")
    constraints: list[dict[str, Any]] = Field(
        description="Every imposed constraint on the replay: value, bound, excess, active."
    )
    history: list[float | None] = Field(
        description="The objective at the start and after each iteration [J, W or s]."
    )
    replay: dict[str, Any] = Field(description="Figures of the replayed optimum (SI).")
    limits: dict[str, Any] = Field(description="The limits imposed (SI).")
    problem: dict[str, Any] = Field(description="The problem's settings (SI).")
    reference: dict[str, Any] | None = Field(
        None, description="With limits_from: the least droop law and its figures (SI)."
    )
    run: dict[str, Any] | None = Field(
        description="The replayed run on output_samples points: the series, summary and "
        "warnings of POST /analytical/simulate."
    )
    arm_model: str = Field(description="Arm model optimised [-].")
    wall_time: float = Field(description="Wall time [s].")
