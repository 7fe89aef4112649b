"""The result of an analytical run (the contract of :mod:`spinweb.core.result`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..result import Result, Status
from . import layout as K

#: Output series of a result, in column order, with their units.
SERIES = {
    "t": (K.O_T, "s"),
    "arm_length": (K.O_L, "m"),
    "alpha": (K.O_ALPHA, "rad"),
    "omega_hub": (K.O_OMEGA, "rad/s"),
    "omega_corner": (K.O_OMEGA_C, "rad/s"),
    "torque": (K.O_TORQUE, "N m"),
    "tension": (K.O_TENSION, "N"),
    "power_hub": (K.O_POWER, "W"),
    "energy_hub": (K.O_ENERGY, "J"),
    "angular_momentum": (K.O_ANG_MOM, "kg m^2/s"),
    "kinetic_energy": (K.O_KIN, "J"),
    "coriolis_ratio": (K.O_CORIOLIS, "1"),
    "inertial_ratio": (K.O_INERTIAL, "1"),
    "phase": (K.O_PHASE, "0 held, 1 coiled, 2 free"),
    "arm_speed": (K.O_L_DOT, "m/s"),
    "omega_flywheel": (K.O_OMEGA_F, "rad/s"),
    "power_flywheel": (K.O_POWER_F, "W"),
    "power_motor": (K.O_POWER_M, "W"),
    "energy_motor": (K.O_ENERGY_M, "J"),
}

STATUS_MESSAGES = {
    K.STATUS_OK: "The integration reached t_end.",
    K.STATUS_MAX_STEPS: "Stopped: more than the allowed number of integrator steps.",
    K.STATUS_STEP_TOO_SMALL: "Stopped: the step size fell below the time resolution.",
    K.STATUS_NON_FINITE: "Stopped: the solution became non-finite.",
    K.STATUS_SINGULAR: "Stopped: the equations of motion became singular.",
}

#: The integrator's status code (the ``code`` of a result) as (status, failure).
STATUS_OF_CODE: dict[int, tuple[Status, str | None]] = {
    K.STATUS_OK: (Status.SUCCEEDED, None),
    K.STATUS_MAX_STEPS: (Status.LIMIT_REACHED, "max_steps"),
    K.STATUS_STEP_TOO_SMALL: (Status.FAILED, "step_too_small"),
    K.STATUS_NON_FINITE: (Status.FAILED, "non_finite"),
    K.STATUS_SINGULAR: (Status.FAILED, "singular"),
}


@dataclass
class AnalyticalResult(Result):
    """Outcome of :func:`simulate` (the result contract of :mod:`spinweb.core.result`).

    Attributes
    ----------
    status : Status
        ``succeeded`` (reached ``t_end``), ``failed`` or ``limit_reached`` (the step budget).
    failure : str or None
        ``non_finite``, ``step_too_small``, ``singular`` or ``max_steps`` when not succeeded.
    code : int
        The integrator's status code: 0 reached ``t_end``, negative stopped early (the
        ``status`` of results before the contract; kept for old clients).
    message : str
        Human-readable account of ``status``.
    series : dict of str to ndarray
        The time series on the uniform grid (keys of :data:`SERIES`); after an early stop
        they hold only the samples computed.
    summary : dict
        The arm model (``arm_model``), deployment time, extremes, energies and flags.
    warnings : list of str
        Broken model assumptions and failure modes (slack arm, hub reversal, coil-back,
        Eq. 5 ratio below 1).
    """

    code: int
    message: str
    series: dict[str, np.ndarray]
    summary: dict[str, Any]
    warnings: list[str] = field(default_factory=list)
    inputs: dict[str, Any] = field(default_factory=dict)
    status: Status = field(init=False)
    failure: str | None = field(init=False)

    def __post_init__(self) -> None:
        self.status, self.failure = STATUS_OF_CODE.get(self.code, (Status.FAILED, "non_finite"))

    def payload(self) -> dict[str, Any]:
        """The series (arrays), summary, warnings, the old status ``code`` and the units."""
        return {
            **self.series,
            "summary": self.summary,
            "warnings": list(self.warnings),
            "code": self.code,
            "units": {name: unit for name, (_, unit) in SERIES.items() if name in self.series},
        }

    def table(self) -> tuple[dict[str, Any], dict[str, str]]:
        """The series, one row per sample, with their units."""
        return dict(self.series), {name: unit for name, (_, unit) in SERIES.items()}
