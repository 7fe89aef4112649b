"""Pydantic request and response models (units in every field description).

The models own the types, ranges, defaults and unknown fields of every input; the use cases
that turn a validated request into a result are :mod:`spinweb.service`. The REST API, the
CLI and the worker share one error format (:mod:`spinweb.schemas.errors`).
"""

from .analytical import (
    FIG7_FREE,
    FIG9_SPIN_UP,
    FIG10_DROOP,
    SimulateRequest,
    SimulateResult,
    SimulateSummary,
    SimulationFlywheel,
    SimulationParams,
)
from .budgets import BUDGET_EXAMPLE, BudgetsRequest, BudgetsResult
from .common import MAX_SAMPLES, MAX_T_END
from .control import (
    LAWS,
    ControlSpec,
    DroopControl,
    NoControl,
    ScheduledControl,
    SpinUpControl,
)
from .errors import RequestInvalid, parse
from .fe import FEEnsembleRequest, FERequest
from .flywheel import FLYWHEEL_EXAMPLE, TI_6AL_4V, FlywheelRequest, FlywheelResult, MaterialSpec
from .sizing import (
    MISSION_EXAMPLE,
    SIZING_EXAMPLE,
    MissionRequest,
    MissionResult,
    SizingRequest,
    SizingResult,
)
from .system import BUDGET_SYSTEM, PAPER_FIGURE_SYSTEM, PAPER_SYSTEM, SystemSpec

__all__ = [
    "BUDGET_EXAMPLE",
    "BUDGET_SYSTEM",
    "FIG7_FREE",
    "FIG9_SPIN_UP",
    "FIG10_DROOP",
    "FLYWHEEL_EXAMPLE",
    "LAWS",
    "MAX_SAMPLES",
    "MAX_T_END",
    "MISSION_EXAMPLE",
    "PAPER_FIGURE_SYSTEM",
    "PAPER_SYSTEM",
    "SIZING_EXAMPLE",
    "TI_6AL_4V",
    "BudgetsRequest",
    "BudgetsResult",
    "ControlSpec",
    "DroopControl",
    "FEEnsembleRequest",
    "FERequest",
    "FlywheelRequest",
    "FlywheelResult",
    "MaterialSpec",
    "MissionRequest",
    "MissionResult",
    "NoControl",
    "RequestInvalid",
    "ScheduledControl",
    "SimulateRequest",
    "SimulateResult",
    "SimulateSummary",
    "SimulationFlywheel",
    "SimulationParams",
    "SizingRequest",
    "SizingResult",
    "SpinUpControl",
    "SystemSpec",
    "parse",
]
