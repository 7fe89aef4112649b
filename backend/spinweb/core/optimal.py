"""Optimal deployment control of the arms (docs/optimal.md).

The hub torque is a ``table`` law (:class:`~spinweb.core.control.Control`): piecewise-linear
in time through ``knots`` over the horizon ``[0, t_end]`` (graded, ``t_k = t_end (k/(K-1))**1.5``,
or uniform), or in the arm length L through knots uniformly spaced over ``[L_0, H]`` (a gain
schedule: a feedback law). The
decision variables are its torque values. With ``variables="droop"`` they are parameters of the
droop law (Eq. 7) instead: any of ``torque_max`` (M_max), ``omega_max`` and ``off_time``.

Objectives (``Problem.objective``):

==================  ===========================================================================
``energy_hub``      ``E_h = int |M omega_h| dt`` over ``[0, t_end]`` (the hub power of Eq. 36)
``energy_motor``    ``E_m = int |M (omega_h - omega_f)| dt``: the motor between the hub and a
                    counter-rotating flywheel that takes ``-M`` (Eq. 36's two powers)
``power_peak``      ``max |M omega_h|``, as an epigraph variable ``p`` with ``|M omega_h| <= p``
``time``            the deployment time ``T``: the knots sit at fixed fractions of the horizon
                    ``t_end = horizon * T`` and ``T`` is a decision variable (time scaling)
==================  ===========================================================================

Constraints (:class:`Limits`, ``None``: not imposed), each a group of smooth rows ``g >= 0``:
peaks are sampled on a grid of ``samples`` points over the horizon instead of taken as a max,
and a bound on ``|x|`` is the two rows ``bound - x >= 0`` and ``bound + x >= 0``:

======================  ========================================================================
``torque_limit``        ``torque_min <= M <= torque_max``: bounds of the knot torques (linear
                        interpolation stays within them); sampled rows for the droop law
``power_limit``         ``|M omega_h| <= power_max``
``omega_margin``        ``omega_h >= omega_margin`` throughout
``deployment_time``     ``L >= 0.95 H`` at ``t_deployed_max`` (at ``T`` for ``time``)
``retraction``          ``L >= 0.95 H`` from then to the end of the horizon (no coil-back)
``omega_final``         ``omega_final_min <= omega_h(t_end) <= omega_final_max``
``alpha_settling``      ``|alpha| <= alpha_max`` over the last ``settling_time`` of the horizon
``omega_settling``      ``|omega_h - omega_h(t_end)| <= omega_deviation_max`` over that window
======================  ========================================================================

Method: SLSQP (:func:`scipy.optimize.minimize`) on scaled variables. The objective and every
constraint row at a point come from one run of the compiled integrator, and the Jacobian of
all of them from forward differences, one run per variable. The optimum is replayed with
:func:`~spinweb.core.analytical.simulate` and every constraint is checked on the replay, the
peaks and the least hub rate at the integrator's step ends (not only on the grid); a replay
that misses a constraint by more than the feasibility tolerance ends as infeasible, with the
binding constraint named.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import Bounds, minimize

from .analytical import (
    DEFAULT_INITIAL_FRACTION,
    DEPLOYED_FRACTION,
    MAX_RATE,
    MAX_STEPS,
    MAX_T_END,
    NOT_JUDGED,
    AnalyticalResult,
    initial_state,
    pack_system,
    run_kernel,
    simulate,
    tolerance_scales,
)
from .analytical import kernels as K
from .control import C_OFF_TIME, C_OMEGA_MAX, C_TABLE, C_TORQUE_MAX, TABLE_VARIABLES, Control
from .errors import InvalidInput, finite, non_negative, positive
from .result import Result, Status, write_csv
from .sizing import PAPER_FLYWHEEL, T_MAX_FACTOR, judge_control
from .system import System

OBJECTIVES = ("energy_hub", "energy_motor", "power_peak", "time")
VARIABLES = ("table", "droop")
DROOP_PARAMETERS = ("torque_max", "omega_max", "off_time")
CONSTRAINTS = (
    "torque_limit",
    "power_limit",
    "omega_margin",
    "deployment_time",
    "retraction",
    "omega_final",
    "alpha_settling",
    "omega_settling",
)
METHOD = "SLSQP"
#: time knots at t_end (k / (K - 1)) ** power: "graded" is fine early, where the hub despins fast
KNOT_POWER = {"uniform": 1.0, "graded": 1.5}
MAX_KNOTS = 200  # decision variables of a table at most (finite differences: one run each)
SETTLING_SAMPLES = 41  # grid points over the settling window
REPLAY_SAMPLES = 2001  # output samples of the replayed optimum
FD_STEP = 1e-6  # forward-difference step of the scaled variables (relative)
FEASIBILITY_TOLERANCE = 1e-3  # a constraint's excess over its bound, relative to its scale
ACTIVE_TOLERANCE = 1e-4  # a constraint within this of its bound is active
FAILED_ROW = -1.0  # constraint rows of a run that failed: violated
DROOP_UPPER = 100.0  # a droop parameter's upper bound, times its start value
SAMPLED = (
    "power_limit",
    "omega_margin",
    "torque_limit",
    "retraction",
    "alpha_settling",
    "omega_settling",
)  # constraints on sampled rows, tightened when missed between them
TIGHTENING_PASSES = 3  # re-solves with tightened rows at most
TIGHTENING_LIMIT = 0.05  # larger misses are infeasibility, not sampling
TIGHTENING_TRIGGER = 1e-5  # a miss above this (relative to the scale) tightens the rows
TIGHTENING_FACTOR = 1.5  # the rows move by this times the miss

STATUS_OPTIMAL = 0
STATUS_ITERATION_LIMIT = 1
STATUS_INFEASIBLE = 2
STATUS_STOPPED = 3
STATUS_CANCELLED = 4
STATUS_TIME_LIMIT = 5

#: ``OptimalResult.code`` as (status, failure) of the result contract.
STATUS_OF_CODE: dict[int, tuple[Status, str | None]] = {
    STATUS_OPTIMAL: (Status.SUCCEEDED, None),
    STATUS_ITERATION_LIMIT: (Status.LIMIT_REACHED, "max_iterations"),
    STATUS_INFEASIBLE: (Status.FAILED, "infeasible"),
    STATUS_STOPPED: (Status.FAILED, "not_converged"),
    STATUS_CANCELLED: (Status.CANCELLED, None),
    STATUS_TIME_LIMIT: (Status.LIMIT_REACHED, "time_limit"),
}


#: The least value of each positive limit [its unit]: the constraints are scaled by these
#: limits, and a limit below them (far below any hub motor, deadline or settling window a
#: mission could state) would only overflow that scaling.
LIMIT_MINIMA = {
    "torque_max": 1e-3,  # [N m]
    "power_max": 1e-3,  # [W]
    "t_deployed_max": 1e-3,  # [s]
    "settling_time": 1e-3,  # [s]
    "alpha_max": 1e-9,  # [rad]
}


@dataclass(frozen=True)
class Limits:
    """The constraints of the optimal-control problem (SI); ``None``: not imposed.

    Parameters
    ----------
    torque_max : float
        Largest hub torque [N m] (``M <= torque_max``), > 0.
    torque_min : float, optional
        Smallest hub torque [N m], below ``torque_max``. Default: 0 for a table with the
        energy and power objectives (with ``omega_h > 0`` a braking torque only costs energy,
        and ``M >= 0`` makes ``|M omega_h| = M omega_h`` smooth); ``-torque_max`` for ``time``
        and for the droop law (which brakes above ``omega_max``).
    power_max : float, optional
        Largest hub power ``|M omega_h|`` [W], > 0.
    omega_margin : float, optional
        ``omega_h >= omega_margin`` [rad/s] throughout (the sizing criterion is
        ``omega_0 / 20``).
    t_deployed_max : float, optional
        ``L >= 0.95 H`` by this time [s]: required unless the objective is ``time``, where it
        bounds ``T``.
    hold_deployed : bool
        ``L >= 0.95 H`` from the deployment to the end of the horizon (no coil-back).
    omega_final_min, omega_final_max : float, optional
        Bounds on the final hub rate ``omega_h(t_end)`` [rad/s].
    settling_time : float, optional
        Length [s] of the settling window at the end of the horizon (for the next two).
    alpha_max : float, optional
        ``|alpha| <= alpha_max`` [rad] over the settling window, > 0.
    omega_deviation_max : float, optional
        ``|omega_h - omega_h(t_end)| <= omega_deviation_max`` [rad/s] over the window, >= 0.
    """

    torque_max: float
    torque_min: float | None = None
    power_max: float | None = None
    omega_margin: float | None = None
    t_deployed_max: float | None = None
    hold_deployed: bool = True
    omega_final_min: float | None = None
    omega_final_max: float | None = None
    settling_time: float | None = None
    alpha_max: float | None = None
    omega_deviation_max: float | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "torque_max", positive("limits.torque_max", self.torque_max))
        for name, least in LIMIT_MINIMA.items():
            value = getattr(self, name)
            if value is not None and math.isfinite(value) and 0.0 < value < least:
                raise InvalidInput(f"limits.{name}", f"must be at least {least:g}")
        if self.torque_min is not None:
            tmin = finite("limits.torque_min", self.torque_min)
            if tmin >= self.torque_max:
                raise InvalidInput("limits.torque_min", "must be smaller than torque_max")
            set_(self, "torque_min", tmin)
        for name in ("power_max", "t_deployed_max", "settling_time", "alpha_max"):
            if getattr(self, name) is not None:
                set_(self, name, positive(f"limits.{name}", getattr(self, name)))
        for name in ("omega_margin", "omega_final_min", "omega_final_max"):
            if getattr(self, name) is not None:
                set_(self, name, finite(f"limits.{name}", getattr(self, name)))
        if self.omega_deviation_max is not None:
            dev = non_negative("limits.omega_deviation_max", self.omega_deviation_max)
            set_(self, "omega_deviation_max", dev)
        if (
            self.omega_final_min is not None
            and self.omega_final_max is not None
            and self.omega_final_min > self.omega_final_max
        ):
            raise InvalidInput("limits.omega_final_max", "must not be below omega_final_min")
        if self.settling_time is None and (
            self.alpha_max is not None or self.omega_deviation_max is not None
        ):
            raise InvalidInput(
                "limits.settling_time", "is required with alpha_max or omega_deviation_max"
            )
        set_(self, "hold_deployed", bool(self.hold_deployed))

    def as_dict(self) -> dict[str, Any]:
        """Fields as a plain dict (JSON-ready)."""
        return dict(self.__dict__)


@dataclass(frozen=True)
class Problem:
    """An optimal-control problem of the arm deployment (SI).

    Parameters
    ----------
    system : System
        The hub-web system; its ``arm_model`` is the model optimised.
    limits : Limits
    omega_0 : float
        Initial hub rate [rad/s], > 0.
    objective : {"energy_hub", "energy_motor", "power_peak", "time"}
    variables : {"table", "droop"}
        Decision variables: the torques of a table law, or parameters of a droop law.
    knots : int
        Knots of the table, 2 to ``MAX_KNOTS``.
    table_variable : {"time", "arm_length"}
        The table's abscissa: t (knots over ``[0, t_end]``) or L (knots uniform over
        ``[L_0, H]``: a feedback law).
    knot_spacing : {"graded", "uniform"}
        Time knots at ``t_end (k / (K - 1))**1.5`` (graded: fine early, where the hub despins
        fast) or uniform.
    t_end : float, optional
        Horizon [s]; default ``horizon * limits.t_deployed_max``. Not with ``"time"``, whose
        horizon is ``horizon * T``.
    horizon : float
        The horizon over the deployment time, in [1, 100] (the sizing search judges a run on
        ``[0, 2 t_1]``).
    droop : Control, optional
        ``variables="droop"``: the droop law that starts the search; ``droop_parameters`` are
        optimised, its other parameters kept.
    droop_parameters : tuple of str
        A subset of ``torque_max``, ``omega_max``, ``off_time``.
    initial : Control or sequence of float, optional
        Start of a table: its knot torques [N m], or a law whose run gives them (the torque it
        applies at each knot's time, or when L first reaches each knot). Default: the droop law
        (Eq. 7) that stalls at the torque limit, ``M = torque_max (1 - omega_h / omega_0)``.
        Clipped to the torque bounds.
    t_initial : float, optional
        ``"time"``: the first guess of T [s]; default the deployment time of the ``initial``
        law (or of the default one); required with a list of knot torques.
    flywheel_inertia : float, optional
        ``J_f`` [kg m^2] of the counter-rotating flywheel, pre-spun for zero total angular
        momentum; default for ``energy_motor`` the paper's disc, 6.26 kg m^2.
    initial_length : float, optional
        ``L_0`` [m]; default ``0.01 H``.
    samples : int
        Points of the constraint grid over the horizon, 11 to 100001.
    rtol : float
        Relative tolerance of the integrator, 1e-13 to 1e-5.
    max_iterations : int
        SLSQP iterations at most.
    tolerance : float
        SLSQP's ``ftol`` on the objective scaled to 1 at the start.
    workers : int
        Threads for the finite-difference runs (the kernel releases the GIL), 1 to 64.
    output_samples : int
        Samples of the run the result shows (``analytical``), 2 to 100001; the verdict is
        taken on a replay of ``REPLAY_SAMPLES`` samples and the integrator's steps.
    """

    system: System
    limits: Limits
    omega_0: float
    objective: str = "energy_hub"
    variables: str = "table"
    knots: int = 20
    table_variable: str = "time"
    knot_spacing: str = "graded"
    t_end: float | None = None
    horizon: float = 2.0
    droop: Control | None = None
    droop_parameters: tuple[str, ...] = ("torque_max",)
    initial: Control | Sequence[float] | None = None
    t_initial: float | None = None
    flywheel_inertia: float | None = None
    initial_length: float | None = None
    samples: int = 201
    rtol: float = 1e-9
    max_iterations: int = 200
    tolerance: float = 1e-6
    workers: int = 1
    output_samples: int = REPLAY_SAMPLES

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        lim = self.limits
        if not isinstance(lim, Limits):
            raise InvalidInput("limits", "must be a Limits")
        if self.objective not in OBJECTIVES:
            raise InvalidInput("objective", f"must be one of {', '.join(OBJECTIVES)}")
        if self.variables not in VARIABLES:
            raise InvalidInput("variables", f"must be one of {', '.join(VARIABLES)}")
        if self.table_variable not in TABLE_VARIABLES:
            raise InvalidInput("table_variable", f"must be one of {', '.join(TABLE_VARIABLES)}")
        if self.knot_spacing not in KNOT_POWER:
            raise InvalidInput("knot_spacing", f"must be one of {', '.join(KNOT_POWER)}")
        w0 = positive("omega_0", self.omega_0)
        if w0 > MAX_RATE:
            raise InvalidInput("omega_0", f"must be at most {MAX_RATE:g} rad/s")
        set_(self, "omega_0", w0)
        set_(self, "knots", _integer("knots", self.knots, 2, MAX_KNOTS))
        set_(self, "samples", _integer("samples", self.samples, 11, 100_001))
        set_(self, "max_iterations", _integer("max_iterations", self.max_iterations, 1, 100_000))
        set_(self, "workers", _integer("workers", self.workers, 1, 64))
        set_(self, "output_samples", _integer("output_samples", self.output_samples, 2, 100_001))
        h = finite("horizon", self.horizon)
        if not 1.0 <= h <= 100.0:
            raise InvalidInput("horizon", "must be in [1, 100]")
        set_(self, "horizon", h)
        rtol = positive("rtol", self.rtol)
        if not 1e-13 <= rtol <= 1e-5:
            raise InvalidInput("rtol", "must be between 1e-13 and 1e-5")
        set_(self, "rtol", rtol)
        tol = positive("tolerance", self.tolerance)
        if not 1e-12 <= tol <= 1e-2:
            raise InvalidInput("tolerance", "must be between 1e-12 and 1e-2")
        set_(self, "tolerance", tol)
        if self.initial_length is not None:
            L0 = positive("initial_length", self.initial_length)
            if L0 >= self.system.H:
                raise InvalidInput("initial_length", "must be smaller than the arm length H")
            set_(self, "initial_length", L0)
        if self.objective == "time":
            if self.t_end is not None:
                raise InvalidInput("t_end", "is horizon * T for the 'time' objective")
            if self.t_initial is not None:
                t0 = positive("t_initial", self.t_initial)
                if lim.t_deployed_max is not None and t0 > lim.t_deployed_max:
                    raise InvalidInput("t_initial", "must not exceed limits.t_deployed_max")
                set_(self, "t_initial", t0)
            elif self.initial is not None and not isinstance(self.initial, Control):
                raise InvalidInput("t_initial", "is required with a list of initial torques")
        else:
            if lim.t_deployed_max is None:
                raise InvalidInput(
                    "limits.t_deployed_max", f"is required for the {self.objective!r} objective"
                )
            t_end = positive("t_end", h * lim.t_deployed_max if self.t_end is None else self.t_end)
            if t_end < lim.t_deployed_max:
                raise InvalidInput("t_end", "must not be before limits.t_deployed_max")
            if t_end > MAX_T_END:
                raise InvalidInput("t_end", f"must be at most {MAX_T_END:g} s")
            set_(self, "t_end", t_end)
            if lim.settling_time is not None and lim.settling_time > t_end:
                raise InvalidInput("limits.settling_time", "must not exceed the horizon t_end")
        if self.variables == "droop":
            if not isinstance(self.droop, Control) or self.droop.law != "droop":
                raise InvalidInput("droop", "a droop law is required with variables 'droop'")
            params = tuple(self.droop_parameters)
            if not params or any(q not in DROOP_PARAMETERS for q in params):
                raise InvalidInput(
                    "droop_parameters",
                    f"must be a non-empty subset of {', '.join(DROOP_PARAMETERS)}",
                )
            if len(set(params)) != len(params):
                raise InvalidInput("droop_parameters", "must not repeat a parameter")
            set_(self, "droop_parameters", params)
        elif self.initial is not None and not isinstance(self.initial, Control):
            vals = [finite(f"initial[{i}]", v) for i, v in enumerate(self.initial)]
            if len(vals) != self.knots:
                raise InvalidInput("initial", f"must have one torque per knot ({self.knots})")
            set_(self, "initial", tuple(vals))
        if self.flywheel_inertia is not None:
            set_(self, "flywheel_inertia", positive("flywheel_inertia", self.flywheel_inertia))
        elif self.objective == "energy_motor":
            set_(self, "flywheel_inertia", PAPER_FLYWHEEL.inertia)

    @property
    def torque_min(self) -> float:
        """The lower torque bound in use [N m] (see :class:`Limits`)."""
        if self.limits.torque_min is not None:
            return self.limits.torque_min
        if self.objective == "time" or self.variables == "droop":
            return -self.limits.torque_max
        return 0.0

    @property
    def stowed_length(self) -> float:
        """``L_0`` [m]."""
        if self.initial_length is not None:
            return self.initial_length
        return DEFAULT_INITIAL_FRACTION * self.system.H


@dataclass
class OptimalResult(Result):
    """Outcome of :func:`optimize`: the result contract of :mod:`spinweb.core.result`, with
    the fields of scipy's ``OptimizeResult``.

    Attributes
    ----------
    code : int
        0 optimal (SLSQP converged and the replay meets every constraint), 1 iteration limit
        (the last point is feasible), 2 infeasible (the replay misses a constraint:
        ``binding_constraint``), 3 the solver stopped otherwise (``solver_message``) at a point
        that meets every constraint, 4 cancelled, 5 stopped by the wall-time limit. The
        ``status`` of results before the result contract, kept.
    status, failure
        From ``code`` (:data:`STATUS_OF_CODE`): ``succeeded``; ``limit_reached`` with
        ``max_iterations`` or ``time_limit``; ``failed`` with ``infeasible`` or
        ``not_converged``; ``cancelled``. A cancelled or stopped optimisation holds its last
        iterate, replayed and judged like an optimum.
    message, success, method
        As scipy's; ``success`` is ``status == "succeeded"``.
    objective, fun
        The objective's name and its value at the optimum, SI (J, W or s), from the replay.
    x
        The decision variables at the optimum, SI (N m, rad/s, s, W).
    control, table
        The optimal law (a ``table`` law, or the droop law) and, for a table, its
        ``variable``, ``knots`` [s or m] and ``torque`` [N m]. In :meth:`to_dict` the law
        is in the form of a request's ``control`` (its fields only).
    iterations, model_runs
        SLSQP iterations; runs of the compiled integrator, every one of them (start,
        finite differences, line searches, replays and the sizing judgement).
    constraint_violation, violations, binding_constraint, constraints
        The largest excess (relative to each constraint's scale); the constraints the replay
        misses by more than ``FEASIBILITY_TOLERANCE`` (``constraint``, ``value``, ``bound``,
        ``excess``); the worst of them (``None`` when feasible); every imposed constraint's
        value and bound on the replay.
    history
        The objective (SI) at the start and after each iteration.
    replay
        Summary of the replayed analytical run (``analytical`` holds the run itself), with
        ``sizing_outcome``: the Fig. 14 success test of the sizing search on this law.
    limits, problem
        The limits imposed (SI) and the problem's other settings (objective, variables, knots,
        omega_0 [rad/s], t_end [s], ...).
    reference
        What the limits were taken from, when they were (the least droop law of the sizing
        search: :func:`spinweb.core.least_droop.least_droop`); ``None`` otherwise.
    analytical
        The replayed run (an :class:`~spinweb.core.analytical.AnalyticalResult`), ``run`` in
        :meth:`to_dict`.
    """

    code: int
    message: str
    method: str
    objective: str
    fun: float
    x: np.ndarray
    control: Control
    iterations: int
    model_runs: int
    constraint_violation: float
    violations: list[dict[str, Any]]
    binding_constraint: str | None
    constraints: list[dict[str, Any]]
    history: list[float]
    replay: dict[str, Any]
    solver_status: int
    solver_message: str
    arm_model: str
    wall_time: float
    # a default, and after the fields without one: the contract's Result.table() is a method
    table: dict[str, Any] | None = None  # type: ignore[assignment]
    limits: dict[str, Any] = field(default_factory=dict)
    problem: dict[str, Any] = field(default_factory=dict)
    reference: dict[str, Any] | None = None
    analytical: AnalyticalResult | None = field(default=None, repr=False)
    status: Status = field(init=False)
    failure: str | None = field(init=False)

    def __post_init__(self) -> None:
        self.status, self.failure = STATUS_OF_CODE[self.code]

    def payload(self) -> dict[str, Any]:
        """scipy's fields and the verdict; the law as a request's ``control``; the replayed
        run (``run``: its series, summary and warnings, as ``POST /analytical/simulate``
        answers)."""
        skip = ("analytical", "control", "x", "status", "failure", "message")
        d = {k: v for k, v in self.__dict__.items() if k not in skip}
        d["x"] = np.asarray(self.x, dtype=float)
        d["control"] = self.control.as_request()
        d["run"] = None if self.analytical is None else self.analytical.to_data()
        return d

    def table_columns(self) -> tuple[dict[str, Any], dict[str, str]]:
        """The optimal table (knot, torque), or the optimal droop law's parameters."""
        if self.table is not None:
            unit = "s" if self.table["variable"] == "time" else "m"
            name = "t" if self.table["variable"] == "time" else "arm_length"
            return {name: self.table["knots"], "torque": self.table["torque"]}, {
                name: unit,
                "torque": "N m",
            }
        c = self.control
        cols = {"torque_max": [c.torque_max], "omega_max": [c.omega_max]}
        cols["off_time"] = [c.off_time]
        return cols, {"torque_max": "N m", "omega_max": "rad/s", "off_time": "s"}

    def to_csv(self) -> str:
        """The optimal table as CSV (``t [s]`` or ``arm_length [m]``, ``torque [N m]``; the
        ``table`` field holds the table itself, so the contract's ``table()`` is
        :meth:`table_columns` here)."""
        columns, units = self.table_columns()
        return write_csv(columns, units)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dict without the replayed run's series (``run``)."""
        d = self.to_dict()
        d.pop("run", None)
        return d


def _integer(name: str, value: object, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InvalidInput(name, "must be an integer")
    if not math.isfinite(value) or int(value) != value:
        raise InvalidInput(name, "must be an integer")
    v = int(value)
    if not lo <= v <= hi:
        raise InvalidInput(name, f"must be between {lo} and {hi}")
    return v


class _Stopped(Exception):
    """A cancel or the wall-time limit, raised before a model run (``args[0]``: the code)."""


@dataclass
class _Point:
    """The objective (scaled) and the constraint rows (>= 0 holds) at one point."""

    f: float
    c: np.ndarray


class _Model:
    """Runs of the compiled integrator as functions of the scaled decision variables.

    ``x`` = the law's variables (knot torques / ``M_scale``, or droop parameters over their
    start values), then ``T / T_ref`` (``time``) or ``p / P_ref`` (``power_peak``).
    """

    def __init__(self, problem: Problem) -> None:
        p = problem
        lim = p.limits
        self.p = p
        self.H = p.system.H
        self.L0 = p.stowed_length
        self.omega_ref = max(p.omega_0, abs(lim.omega_margin or 0.0))
        self.M_scale = max(abs(lim.torque_max), abs(p.torque_min))
        self.P = pack_system(p.system, p.omega_0, self.L0, p.flywheel_inertia, None)
        self.y0, self.mode0, self.s0 = initial_state(p.system, p.omega_0, self.L0)
        self.runs = 0
        self.lock = threading.Lock()
        self.cache: dict[bytes, _Point] = {}
        self.jac_cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}
        self.groups: list[tuple[str, int]] = []
        self.fixed_grid: tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]] | None = None
        self.offset: dict[str, float] = {}  # tightening of a group's rows (its scaled excess)
        self.stop: Callable[[], str | None] | None = None  # polled before each run
        self.T_ref = 1.0
        self.P_ref = 1.0
        self.f_scale = 1.0
        n = p.knots
        self.knot_frac = np.linspace(0.0, 1.0, n) ** KNOT_POWER[p.knot_spacing]
        if p.variables == "table":
            knots = (
                self.knot_frac if p.table_variable == "time" else np.linspace(self.L0, self.H, n)
            )
            self.law = Control(
                "table",
                table_variable=p.table_variable,
                knots=list(knots),
                knot_torques=[lim.torque_max] * n,
            )
            self.n_law = n
            self.lo = [p.torque_min / self.M_scale] * n
            self.hi = [lim.torque_max / self.M_scale] * n
        else:
            assert p.droop is not None
            self.law = p.droop
            self.n_law = len(p.droop_parameters)
            self.lo = [0.0] * self.n_law
            self.hi = [DROOP_UPPER] * self.n_law
        self.C = self.law.pack()
        self.atol = tolerance_scales(p.system, self.law, p.omega_0, p.rtol)

    # --- the law at x ----------------------------------------------------------------------
    def t_deployed(self, x: np.ndarray) -> float:
        """The deployment deadline [s] at x (T for ``time``)."""
        if self.p.objective == "time":
            return float(x[self.n_law]) * self.T_ref
        assert self.p.limits.t_deployed_max is not None
        return self.p.limits.t_deployed_max

    def t_end(self, x: np.ndarray) -> float:
        """The horizon [s] at x."""
        if self.p.objective == "time":
            return self.p.horizon * self.t_deployed(x)
        assert self.p.t_end is not None
        return self.p.t_end

    def droop_scale(self, name: str) -> float:
        """A droop parameter's scale: its start value (the horizon for an unset off_time)."""
        d = self.p.droop
        assert d is not None
        if name == "torque_max":
            return d.torque_max or self.M_scale
        if name == "omega_max":
            return d.omega_max or self.p.omega_0
        if d.off_time:
            return d.off_time
        return self.p.t_end if self.p.t_end is not None else self.p.horizon * self.T_ref

    def droop_start(self) -> list[float]:
        """Scaled droop parameters of the start law (an unset off_time: the horizon's end)."""
        d = self.p.droop
        assert d is not None
        out = []
        for name in self.p.droop_parameters:
            v = getattr(d, name)
            out.append(1.0 if v in (None, 0.0) else v / self.droop_scale(name))
        return out

    def control(self, x: np.ndarray) -> Control:
        """The law at x, as a validated :class:`Control`."""
        p = self.p
        if p.variables == "table":
            knots = self.law.knots or ()
            if p.table_variable == "time":
                knots = tuple(self.knot_frac * self.t_end(x))
            return Control(
                "table",
                table_variable=p.table_variable,
                knots=list(knots),
                knot_torques=[float(v) * self.M_scale for v in x[: self.n_law]],
            )
        d = p.droop
        assert d is not None
        vals: dict[str, Any] = {
            "torque_max": d.torque_max,
            "omega_max": d.omega_max,
            "off_time": d.off_time,
        }
        for i, name in enumerate(p.droop_parameters):
            vals[name] = float(x[i]) * self.droop_scale(name)
        vals["omega_max"] = max(vals["omega_max"], 1e-9 * p.omega_0)
        return Control("droop", **vals)

    def pack(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(packed law, breakpoints) at x, written into a copy of the layout."""
        p = self.p
        C = self.C.copy()
        t_end = self.t_end(x)
        n = self.n_law
        if p.variables == "table":
            C[C_TABLE + n : C_TABLE + 2 * n] = x[:n] * self.M_scale
            if p.table_variable == "time":
                kn = self.knot_frac * t_end
                C[C_TABLE : C_TABLE + n] = kn
                return C, np.ascontiguousarray(kn[1:-1])
            return C, np.empty(0)
        for i, name in enumerate(p.droop_parameters):
            v = float(x[i]) * self.droop_scale(name)
            if name == "torque_max":
                C[C_TORQUE_MAX] = v
            elif name == "omega_max":
                C[C_OMEGA_MAX] = max(v, 1e-9 * p.omega_0)
            else:
                C[C_OFF_TIME] = v
        off = C[C_OFF_TIME]
        return C, (np.array([off]) if 0.0 < off < t_end else np.empty(0))

    # --- one run ---------------------------------------------------------------------------
    def grid(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """(sorted sample times, their order, index sets into the unsorted parts) at x.

        Parts: the main grid of ``samples`` points over the horizon, the deadline, a time
        table's knots (where its torque peaks) and the settling window's grid.
        """
        p = self.p
        if self.fixed_grid is not None:
            return self.fixed_grid
        t_end = self.t_end(x)
        t_d = self.t_deployed(x)
        main = np.linspace(0.0, t_end, p.samples)
        parts = [main, np.array([min(t_d, t_end)])]
        if p.variables == "table" and p.table_variable == "time":
            parts.append(self.knot_frac[1:-1] * t_end)
        n_peak = sum(a.size for a in parts)
        ts = p.limits.settling_time
        if ts is not None:
            parts.append(np.linspace(max(0.0, t_end - ts), t_end, SETTLING_SAMPLES))
        allt = np.concatenate(parts)
        order = np.argsort(allt, kind="stable")
        nm = main.size
        idx = {
            "peak": np.arange(n_peak),
            "after": np.nonzero(main > t_d)[0],
            "deployed": np.array([nm]),
            "end": np.array([nm - 1]),
            "settle": np.arange(n_peak, allt.size),
        }
        out = (allt[order], order, idx)
        if p.objective != "time":
            self.fixed_grid = out  # the horizon does not move: the same grid for every run
        return out

    def run(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """Objective (SI) and constraint rows at x, from one run."""
        p = self.p
        lim = p.limits
        t_grid, order, idx = self.grid(x)
        C, breaks = self.pack(x)
        out = np.full((t_grid.size, K.NOUT), np.nan)
        info = np.zeros(K.I_SIZE)
        n_out = run_kernel(
            self.y0,
            self.mode0,
            self.s0,
            self.P,
            C,
            NOT_JUDGED,
            float(t_grid[-1]),
            t_grid,
            breaks,
            p.rtol,
            self.atol,
            MAX_STEPS,
            out,
            info,
        )
        with self.lock:
            self.runs += 1
        ok = info[K.I_STATUS] == K.STATUS_OK and n_out == t_grid.size
        rows = np.empty_like(out)
        rows[order] = out
        L = rows[:, K.O_L]
        w = rows[:, K.O_OMEGA]
        M = rows[:, K.O_TORQUE]
        H = self.H
        fH = DEPLOYED_FRACTION * H
        wr = self.omega_ref
        parts: list[np.ndarray] = []
        groups: list[tuple[str, int]] = []

        def add(name: str, *vals: np.ndarray) -> None:
            v = np.concatenate([np.atleast_1d(np.asarray(a, dtype=float)) for a in vals])
            parts.append(v)
            groups.append((name, v.size))

        m = idx["peak"]
        Mw = M[m] * w[m]
        if lim.omega_margin is not None:
            add("omega_margin", (w[m] - lim.omega_margin) / wr)
        if lim.power_max is not None and p.objective != "power_peak":
            add(
                "power_limit",
                (lim.power_max - Mw) / lim.power_max,
                (lim.power_max + Mw) / lim.power_max,
            )
        if p.variables == "droop":
            add(
                "torque_limit",
                # from the second sample on: M(0) of a droop law from omega_max does not move
                # with M_max, and a row at its bound with no gradient stalls SLSQP
                (lim.torque_max - M[m[1:]]) / self.M_scale,
                (M[m[1:]] - p.torque_min) / self.M_scale,
            )
        add("deployment_time", (L[idx["deployed"]] - fH) / H)
        if lim.hold_deployed and idx["after"].size:
            add("retraction", (L[idx["after"]] - fH) / H)
        w_end = w[idx["end"][0]]
        if lim.omega_final_min is not None:
            add("omega_final", (w_end - lim.omega_final_min) / wr)
        if lim.omega_final_max is not None:
            add("omega_final", (lim.omega_final_max - w_end) / wr)
        st = idx["settle"]
        if lim.alpha_max is not None:
            a = rows[st, K.O_ALPHA]
            add(
                "alpha_settling",
                (lim.alpha_max - a) / lim.alpha_max,
                (lim.alpha_max + a) / lim.alpha_max,
            )
        if lim.omega_deviation_max is not None:
            dv = w[st] - w_end
            dm = lim.omega_deviation_max
            add("omega_settling", (dm - dv) / wr, (dm + dv) / wr)
        if p.objective == "power_peak":
            pk = float(x[-1])
            add("power_peak", pk - Mw / self.P_ref, pk + Mw / self.P_ref)
        for i, (name, _n) in enumerate(groups):
            if self.offset.get(name):
                parts[i] = parts[i] - self.offset[name]
        if p.objective == "energy_hub":
            f = float(info[K.I_ENERGY_HUB])
        elif p.objective == "energy_motor":
            f = float(info[K.I_ENERGY_M])
        elif p.objective == "power_peak":
            f = float(x[-1]) * self.P_ref
        else:
            f = self.t_deployed(x)
        c = np.concatenate(parts)
        if not ok or not np.isfinite(c).all() or not math.isfinite(f):
            c = np.where(np.isfinite(c), np.minimum(c, FAILED_ROW), FAILED_ROW)
            f = f if math.isfinite(f) else 0.0
        self.groups = groups
        return f, c

    def rows_of(self, c: np.ndarray, name: str) -> np.ndarray:
        """The rows of the group ``name`` in the constraint vector ``c``."""
        out = []
        off = 0
        for g, n in self.groups:
            if g == name:
                out.append(c[off : off + n])
            off += n
        return np.concatenate(out) if out else np.zeros(0)

    def reset(self) -> None:
        """Forget the cached points (after the rows changed)."""
        self.cache.clear()
        self.jac_cache.clear()

    # --- what SLSQP calls --------------------------------------------------------------------
    def point(self, x: np.ndarray) -> _Point:
        """The point at x, cached (SLSQP asks for f and c at the same x separately)."""
        x = np.asarray(x, dtype=float)
        key = x.tobytes()
        pt = self.cache.get(key)
        if pt is None:
            if self.stop is not None:
                reason = self.stop()
                if reason is not None:
                    raise _Stopped(reason)
            f, c = self.run(x)
            pt = _Point(f / self.f_scale, c)
            if len(self.cache) > 256:
                self.cache.clear()
            self.cache[key] = pt
        return pt

    def jacobian(
        self, x: np.ndarray, pool: ThreadPoolExecutor | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Forward differences of the objective and of every row, one run per variable."""
        x = np.asarray(x, dtype=float)
        key = x.tobytes()
        hit = self.jac_cache.get(key)
        if hit is not None:
            return hit
        base = self.point(x)
        hi = np.asarray(self.hi)
        xs = []
        steps = np.empty(x.size)
        for i in range(x.size):
            h = FD_STEP * max(1.0, abs(x[i]))
            xi = x.copy()
            xi[i] = x[i] + h if x[i] + h <= hi[i] else x[i] - h
            steps[i] = xi[i] - x[i]
            xs.append(xi)
        pts = list(pool.map(self.point, xs)) if pool is not None else [self.point(v) for v in xs]
        g = np.array([(q.f - base.f) / steps[i] for i, q in enumerate(pts)])
        A = np.column_stack([(q.c - base.c) / steps[i] for i, q in enumerate(pts)])
        if len(self.jac_cache) > 16:
            self.jac_cache.clear()
        self.jac_cache[key] = (g, A)
        return g, A


# --- start point -------------------------------------------------------------------------------
def _run_law(
    problem: Problem, law: Control, t_end: float, samples: int = REPLAY_SAMPLES
) -> AnalyticalResult:
    """A plain run of ``law`` from the problem's start, for the start point and the replay."""
    return simulate(
        problem.system,
        law,
        t_end=t_end,
        omega_0=problem.omega_0,
        initial_length=problem.initial_length,
        samples=samples,
        rtol=problem.rtol,
        flywheel_inertia=problem.flywheel_inertia,
    )


def _deployment_time(problem: Problem, law: Control) -> tuple[float, int]:
    """(t_deployed [s], runs) of ``law``, the horizon doubled until it deploys."""
    s = problem.system
    t_max = min(MAX_T_END, T_MAX_FACTOR * s.H / (s.hub_radius * problem.omega_0))
    t_end = min(t_max, 10.0 * s.H / (s.hub_radius * problem.omega_0))
    runs = 0
    while True:
        res = _run_law(problem, law, t_end)
        runs += 1
        td = res.summary["t_deployed"]
        if td is not None:
            return float(td), runs
        if t_end >= t_max:
            raise InvalidInput(
                "t_initial",
                f"is required: the start law does not deploy the arms within {t_max:g} s",
            )
        t_end = min(2.0 * t_end, t_max)


def _start(model: _Model) -> np.ndarray:
    """The scaled start point; fixes T_ref, P_ref and f_scale."""
    p = model.p
    lim = p.limits
    runs = 0
    init = p.initial
    if init is None or isinstance(init, Control):
        # default: the droop law (Eq. 7) stalling at the torque limit, omega_max = omega_0
        law = init or Control("droop", torque_max=lim.torque_max, omega_max=p.omega_0)
    else:
        law = None
    if p.objective == "time":
        if p.t_initial is not None:
            model.T_ref = p.t_initial
        else:
            assert law is not None
            model.T_ref, n = _deployment_time(p, law if p.variables == "table" else p.droop)  # type: ignore[arg-type]
            runs += n
            if lim.t_deployed_max is not None:
                model.T_ref = min(model.T_ref, lim.t_deployed_max)
    x: list[float]
    if p.variables == "droop":
        x = model.droop_start()
    elif law is None:
        x = [float(v) for v in init]  # type: ignore[union-attr]
        x = [v / model.M_scale for v in x]
    else:
        t_end = p.horizon * model.T_ref if p.objective == "time" else float(p.t_end or 0.0)
        res = _run_law(p, law, t_end)
        runs += 1
        x = [v / model.M_scale for v in _torques_at_knots(model, res)]
    if p.objective == "time":
        x.append(1.0)
        t_hi = lim.t_deployed_max
        model.lo.append(1e-3)
        model.hi.append(t_hi / model.T_ref if t_hi is not None else 100.0)
    if p.objective == "power_peak":
        x.append(1.0)
        model.lo.append(0.0)
        model.hi.append(math.inf)
    x0 = np.clip(np.array(x, dtype=float), model.lo, model.hi)
    if p.objective == "power_peak":
        # P_ref: the start's sampled peak power; p starts there (or at the limit)
        x0[-1] = 0.0
        model.P_ref = 1.0
        _, c0 = model.run(x0)  # the rows p -+ M omega_h: their least value is -peak
        peak = max(float(-np.min(model.rows_of(c0, "power_peak"))), 1e-12)
        model.P_ref = peak
        x0[-1] = 1.0
        if lim.power_max is not None:
            model.hi[-1] = lim.power_max / peak
            x0[-1] = min(1.0, model.hi[-1])
    f0, _ = model.run(x0)
    model.f_scale = abs(f0) if abs(f0) > 0.0 and math.isfinite(f0) else 1.0
    model.runs += runs
    return x0


def _torques_at_knots(model: _Model, res: AnalyticalResult) -> list[float]:
    """The torque a run applies at each knot: at its time, or when L first reaches it."""
    p = model.p
    t = res.series["t"]
    M = res.series["torque"]
    lo, hi = p.torque_min, p.limits.torque_max
    if p.table_variable == "time":
        kn = model.knot_frac * t[-1]
        vals = np.interp(kn, t, M)
    else:
        L = res.series["arm_length"]
        vals = np.empty(model.n_law)
        for i, Lk in enumerate(model.law.knots or ()):
            j = np.nonzero(L >= Lk)[0]
            vals[i] = M[j[0]] if j.size else M[-1]
    return [float(v) for v in np.clip(vals, lo, hi)]


# --- the replay's verdict ------------------------------------------------------------------
def _checks(problem: Problem, res: AnalyticalResult, t_d: float) -> list[dict[str, Any]]:
    """Every imposed constraint on the replay: value, bound and excess (> 0: violated)."""
    p = problem
    lim = p.limits
    sm = res.summary
    S = res.series
    t = S["t"]
    w = S["omega_hub"]
    M = S["torque"]
    H = p.system.H
    fH = DEPLOYED_FRACTION * H
    wr = max(p.omega_0, abs(lim.omega_margin or 0.0))
    M_scale = max(abs(lim.torque_max), abs(p.torque_min))
    out: list[dict[str, Any]] = []

    def add(name: str, value: float, bound: float, excess: float, side: str) -> None:
        out.append(
            {
                "constraint": name,
                "value": value,
                "bound": bound,
                "side": side,
                "excess": float(excess),
                "active": bool(excess > -ACTIVE_TOLERANCE),
            }
        )

    ctl = res.inputs["control"]
    m_hi = float(np.max(M))
    m_lo = float(np.min(M))
    if ctl.get("knot_torques"):
        m_hi = max(m_hi, max(ctl["knot_torques"]))
        m_lo = min(m_lo, min(ctl["knot_torques"]))
    add("torque_limit", m_hi, lim.torque_max, (m_hi - lim.torque_max) / M_scale, "max")
    add("torque_limit", m_lo, p.torque_min, (p.torque_min - m_lo) / M_scale, "min")
    if lim.power_max is not None:
        v = float(sm["power_hub_peak"])
        add("power_limit", v, lim.power_max, (v - lim.power_max) / lim.power_max, "max")
    if lim.omega_margin is not None:
        v = float(sm["omega_hub_min"])
        add("omega_margin", v, lim.omega_margin, (lim.omega_margin - v) / wr, "min")
    td = sm["t_deployed"]
    if td is not None:
        add("deployment_time", float(td), t_d, (float(td) - t_d) / t_d, "max")
    else:  # not deployed by the end of the replay: by how much L falls short
        v = float(np.max(S["arm_length"]))
        add("deployment_time", math.inf, t_d, (fH - v) / H, "max")
        out[-1]["arm_length_max"] = v
    if lim.hold_deployed and td is not None:
        after = t > td
        if after.any():
            v = float(np.min(S["arm_length"][after]))
            add("retraction", v, fH, (fH - v) / H, "min")
    w_end = float(w[-1])
    if lim.omega_final_min is not None:
        b = lim.omega_final_min
        add("omega_final", w_end, b, (b - w_end) / wr, "min")
    if lim.omega_final_max is not None:
        b = lim.omega_final_max
        add("omega_final", w_end, b, (w_end - b) / wr, "max")
    if lim.settling_time is not None:
        win = t >= t[-1] - lim.settling_time
        if lim.alpha_max is not None:
            v = float(np.max(np.abs(S["alpha"][win])))
            add("alpha_settling", v, lim.alpha_max, (v - lim.alpha_max) / lim.alpha_max, "max")
        if lim.omega_deviation_max is not None:
            v = float(np.max(np.abs(w[win] - w_end)))
            b = lim.omega_deviation_max
            add("omega_settling", v, b, (v - b) / wr, "max")
    return out


def _replay_summary(problem: Problem, res: AnalyticalResult) -> dict[str, Any]:
    """The replay's figures: deployment, extremes, energies, the end state's oscillation."""
    sm = res.summary
    S = res.series
    t = S["t"]
    lim = problem.limits
    if lim.settling_time is not None:
        win = t >= t[-1] - lim.settling_time
    elif sm["t_deployed"] is not None:
        win = t >= sm["t_deployed"]
    else:
        win = t >= t[-1]
    keys = (
        "t_deployed",
        "t_coil_off",
        "torque_peak",
        "power_hub_peak",
        "energy_hub",
        "omega_hub_min",
        "omega_hub_final",
        "arm_length_final",
        "alpha_final",
        "hub_reversed",
        "coiled_back",
        "slack",
        "power_flywheel_peak",
    )
    out = {k: sm.get(k) for k in keys}
    out["energy_motor"] = float(S["energy_motor"][-1])
    out["power_motor_peak"] = float(np.max(S["power_motor"]))
    out["alpha_amplitude"] = float(np.max(np.abs(S["alpha"][win])))
    out["omega_deviation"] = float(np.max(np.abs(S["omega_hub"][win] - S["omega_hub"][-1])))
    out["t_end"] = float(t[-1])
    out["warnings"] = list(res.warnings)
    return out


def _objective_value(problem: Problem, replay: dict[str, Any], t_d: float) -> float:
    """The objective on the replay (SI); for ``time`` the replay's deployment time, or T when
    L reaches 0.95 H exactly at the end of the replay."""
    obj = problem.objective
    if obj == "energy_hub":
        return float(replay["energy_hub"])
    if obj == "energy_motor":
        return float(replay["energy_motor"])
    if obj == "power_peak":
        return float(replay["power_hub_peak"])
    td = replay["t_deployed"]
    return float(td) if td is not None else t_d


# --- the optimiser ---------------------------------------------------------------------------
def optimize(
    problem: Problem,
    progress: Callable[[int, float], None] | None = None,
    cancel: Callable[[], bool] | None = None,
    time_limit: float | None = None,
) -> OptimalResult:
    """Solve the optimal-control problem (see the module's documentation).

    ``progress(iteration, objective)`` is called after each SLSQP iteration with the
    objective in SI units. ``cancel()`` is polled before every model run: a cancelled
    optimisation ends at once with ``status = "cancelled"`` and its last iterate (the start
    before the first iteration), replayed and judged. ``time_limit`` [s] of wall time, when
    given, ends it the same way with ``status = "limit_reached"``, ``failure =
    "time_limit"``.
    """
    wall0 = time.perf_counter()
    p = problem
    if time_limit is not None:
        time_limit = positive("time_limit", time_limit)

    def stop() -> str | None:
        if cancel is not None and cancel():
            return "cancelled"
        if time_limit is not None and time.perf_counter() - wall0 > time_limit:
            return "time_limit"
        return None

    model = _Model(p)
    x0 = _start(model)
    lo = np.asarray(model.lo, dtype=float)
    hi = np.asarray(model.hi, dtype=float)
    model.lo, model.hi = lo, hi  # type: ignore[assignment]
    history = [model.point(x0).f * model.f_scale]
    model.stop = stop
    last = [x0.copy()]  # the latest iterate
    pool = ThreadPoolExecutor(max_workers=p.workers) if p.workers > 1 else None

    def callback(xk: np.ndarray) -> None:
        f = model.point(xk).f * model.f_scale
        history.append(f)
        last[0] = np.asarray(xk, dtype=float).copy()
        if progress is not None:
            progress(len(history) - 1, f)

    iterations = 0
    stopped: str | None = None
    passes: list[tuple[tuple[bool, bool, bool, float], Any]] = []
    try:
        for attempt in range(TIGHTENING_PASSES + 1):
            n_before = len(history)
            try:
                res = minimize(
                    lambda x: model.point(x).f,
                    x0,
                    jac=lambda x: model.jacobian(x, pool)[0],
                    bounds=Bounds(lo, hi),
                    constraints=[
                        {
                            "type": "ineq",
                            "fun": lambda x: model.point(x).c,
                            "jac": lambda x: model.jacobian(x, pool)[1],
                        }
                    ],
                    method=METHOD,
                    options={"maxiter": p.max_iterations, "ftol": p.tolerance},
                    callback=callback,
                )
            except _Stopped as exc:
                stopped = str(exc.args[0])
                iterations += len(history) - n_before
                break
            iterations += int(res.nit)
            x = np.clip(np.asarray(res.x, dtype=float), lo, hi)
            law = model.control(x)
            t_d = model.t_deployed(x)
            ana = _run_law(p, law, model.t_end(x))
            model.runs += 1
            checks = _checks(p, ana, t_d)
            violations = [c for c in checks if c["excess"] > FEASIBILITY_TOLERANCE]
            missed = [c for c in checks if c["excess"] > TIGHTENING_TRIGGER]
            rank = (
                bool(violations),
                bool(missed),
                bool(res.status != 0),
                _objective_value(p, _replay_summary(p, ana), t_d),
            )
            passes.append((rank, (res, x, law, t_d, ana, checks, violations)))
            if not missed or attempt == TIGHTENING_PASSES:
                break
            # a sampled constraint missed between its samples: tighten its rows and go on
            if not all(
                v["constraint"] in SAMPLED and v["excess"] < TIGHTENING_LIMIT for v in missed
            ):
                break
            for v in missed:
                name = v["constraint"]
                if name == "power_limit" and p.objective == "power_peak":
                    hi[-1] *= 1.0 - TIGHTENING_FACTOR * v["excess"]
                else:
                    step = TIGHTENING_FACTOR * v["excess"]
                    model.offset[name] = model.offset.get(name, 0.0) + step
            model.reset()
            x0 = np.clip(x, lo, hi)
    finally:
        if pool is not None:
            pool.shutdown()
    model.stop = None  # the verdict's runs below are not stopped
    if stopped is not None and not passes:
        # stopped inside the first pass: its last iterate, replayed and judged
        x = np.clip(last[0], lo, hi)
        law = model.control(x)
        t_d = model.t_deployed(x)
        ana = _run_law(p, law, model.t_end(x))
        model.runs += 1
        checks = _checks(p, ana, t_d)
        violations = [c for c in checks if c["excess"] > FEASIBILITY_TOLERANCE]
        res = None
    else:
        # the best pass: feasible first, then clear of every bound, converged, least objective
        res, x, law, t_d, ana, checks, violations = min(passes, key=lambda q: q[0])[1]
    replay = _replay_summary(p, ana)
    outcome, _ = judge_control(
        p.system, law, p.omega_0, omega_reference=p.omega_0, initial_length=p.initial_length
    )
    replay["sizing_outcome"] = outcome
    model.runs += 1
    if p.output_samples != REPLAY_SAMPLES:
        # the run the result shows, on its own output grid (the verdict was on the replay)
        ana = _run_law(p, law, model.t_end(x), samples=p.output_samples)
        model.runs += 1
    worst = max(checks, key=lambda c: c["excess"]) if checks else None
    cv = max(0.0, worst["excess"]) if worst is not None else 0.0
    binding = max(violations, key=lambda c: c["excess"])["constraint"] if violations else None
    solver_status = -1 if res is None else int(res.status)
    solver_message = "stopped before SLSQP ended" if res is None else str(res.message)
    if stopped is not None:
        code = STATUS_CANCELLED if stopped == "cancelled" else STATUS_TIME_LIMIT
        where = f"after {iterations} iterations" if iterations else "before the first iteration"
        if code == STATUS_CANCELLED:
            message = f"Cancelled {where}; the best point so far"
        else:
            message = (
                f"Stopped by the wall-time limit of {time_limit:g} s {where}; the best point so far"
            )
        if violations:
            message += f" misses {', '.join(sorted({v['constraint'] for v in violations}))}."
        else:
            message += " meets every constraint."
    elif violations:
        code = STATUS_INFEASIBLE
        v = max(violations, key=lambda c: c["excess"])
        if "arm_length_max" in v:
            what = (
                f"the arms reach only {v['arm_length_max']:.6g} m of "
                f"{DEPLOYED_FRACTION:g} H = {DEPLOYED_FRACTION * p.system.H:.6g} m"
            )
        else:
            what = f"{v['value']:.6g} against the bound {v['bound']:.6g}"
        active = sorted({c["constraint"] for c in checks if c["active"]} - {binding})
        message = f"Infeasible: the binding constraint is {binding} ({what})"
        if active:
            message += f"; also at their bounds: {', '.join(active)}"
        message += f". SLSQP: {solver_message}"
    elif solver_status == 0:
        code = STATUS_OPTIMAL
        message = "Optimization terminated successfully; the replay meets every constraint."
    elif solver_status == 9:
        code = STATUS_ITERATION_LIMIT
        message = f"Iteration limit reached ({p.max_iterations}); the last point is feasible."
    else:
        code = STATUS_STOPPED
        message = f"SLSQP stopped: {solver_message}; the last point meets every constraint."
    table = None
    if law.law == "table":
        table = {
            "variable": law.table_variable,
            "knots": list(law.knots or ()),
            "torque": list(law.knot_torques or ()),
        }
    x_si = _x_si(model, x)
    return OptimalResult(
        code=code,
        message=message,
        method=METHOD,
        objective=p.objective,
        fun=_objective_value(p, replay, t_d),
        x=x_si,
        control=law,
        table=table,
        iterations=iterations,
        model_runs=model.runs,
        constraint_violation=cv,
        violations=violations,
        binding_constraint=binding,
        constraints=checks,
        history=history,
        replay=replay,
        solver_status=solver_status,
        solver_message=solver_message,
        arm_model=p.system.arm_model,
        wall_time=time.perf_counter() - wall0,
        limits=p.limits.as_dict() | {"torque_min": p.torque_min},
        problem=_problem_settings(p, model, x),
        analytical=ana,
    )


def _problem_settings(p: Problem, model: _Model, x: np.ndarray) -> dict[str, Any]:
    """The problem's settings (SI) for the result, the derived ones filled in."""
    return {
        "objective": p.objective,
        "variables": p.variables,
        "knots": p.knots if p.variables == "table" else None,
        "table_variable": p.table_variable if p.variables == "table" else None,
        "knot_spacing": p.knot_spacing if p.variables == "table" else None,
        "droop_parameters": list(p.droop_parameters) if p.variables == "droop" else None,
        "omega_0": p.omega_0,
        "initial_length": p.stowed_length,
        "t_end": model.t_end(x),
        "t_deployed": model.t_deployed(x),
        "horizon": p.horizon,
        "flywheel_inertia": p.flywheel_inertia,
        "samples": p.samples,
        "rtol": p.rtol,
        "max_iterations": p.max_iterations,
        "tolerance": p.tolerance,
    }


def _x_si(model: _Model, x: np.ndarray) -> np.ndarray:
    """The decision variables in SI units."""
    p = model.p
    out: list[float] = []
    if p.variables == "table":
        out.extend(float(v) * model.M_scale for v in x[: model.n_law])
    else:
        out.extend(float(x[i]) * model.droop_scale(q) for i, q in enumerate(p.droop_parameters))
    if p.objective == "time":
        out.append(model.t_deployed(x))
    if p.objective == "power_peak":
        out.append(float(x[-1]) * model.P_ref)
    return np.array(out)
