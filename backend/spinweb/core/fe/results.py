"""Result of an FE run: series on the uniform grid, summary, warnings and snapshots."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..result import Result, Status

#: Output series, in column order, with their units.
SERIES_UNITS: dict[str, str] = {
    "t": "s",
    "arm_length": "m",
    "alpha": "rad",
    "omega_hub": "rad/s",
    "omega_corner": "rad/s",
    "torque": "N m",
    "tension": "N",
    "power_hub": "W",
    "energy_hub": "J",
    "angular_momentum": "kg m^2/s",
    "kinetic_energy": "J",
    "strain_energy": "J",
    "energy_dissipated": "J",
    "energy_balance": "1",
    "momentum_balance": "1",
    "taut_fraction": "1",
    "corner_radius": "m",
    "hub_angle": "rad",
    "attached_nodes": "1",
}

STATUSES = (Status.SUCCEEDED.value, Status.FAILED.value, Status.CANCELLED.value)


@dataclass
class Snapshots:
    """Node positions at chosen times: ``times`` (k,) [s], ``positions`` (k, P, 3) float32 [m]."""

    times: np.ndarray
    positions: np.ndarray

    def __len__(self) -> int:
        return int(self.times.shape[0])


@dataclass
class FEResult(Result):
    """Outcome of :func:`spinweb.core.fe.run` (the contract of :mod:`spinweb.core.result`).

    Attributes
    ----------
    status : Status
        ``succeeded``, ``failed`` (``failure = "instability"``) or ``cancelled``.
    message : str
    series : dict of str to ndarray
        Time series on the uniform grid (:data:`SERIES_UNITS`); after a failure or a
        cancellation they hold the samples computed so far.
    summary : dict
        ``t_deployed``, ``omega_hub_min``, ``torque_peak``, ``power_hub_peak``,
        ``energy_hub``, flags, run statistics, and the numerical error:
        ``energy_balance_max``, ``momentum_balance_max`` (largest |value| of the series
        ``energy_balance``, ``momentum_balance``) with their scales (docs/fe.md).
    warnings : list of str
    snapshots : Snapshots
    elements : (E, 2) int array
        Connectivity of the snapshot nodes.
    inputs : dict
        The validated params (JSON-ready).
    final_state : dict
        Last state (``x``, ``v`` at ``x^n``, ``flag``, hub ``omega``, ``theta``), float64, for
        restarts and checks; not part of :meth:`to_dict`.
    failure : str or None
        What stopped a failed run (``"instability"``).
    """

    status: Status
    message: str
    series: dict[str, np.ndarray]
    summary: dict[str, Any]
    warnings: list[str] = field(default_factory=list)
    snapshots: Snapshots = field(
        default_factory=lambda: Snapshots(np.zeros(0), np.zeros((0, 0, 3), dtype=np.float32))
    )
    elements: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int32))
    inputs: dict[str, Any] = field(default_factory=dict)
    final_state: dict[str, Any] = field(default_factory=dict)
    failure: str | None = None

    def payload(self) -> dict[str, Any]:
        """Series (arrays), summary, warnings, units, snapshots (positions rounded to 0.1 mm)
        and the inputs."""
        out: dict[str, Any] = dict(self.series)
        out["summary"] = self.summary
        out["warnings"] = list(self.warnings)
        out["units"] = {k: u for k, u in SERIES_UNITS.items() if k in self.series}
        out["snapshots"] = {
            "times": self.snapshots.times,
            "positions": np.round(self.snapshots.positions.astype(np.float64), 4),
            "elements": self.elements.astype(np.int64),
        }
        out["inputs"] = self.inputs
        return out

    def table(self) -> tuple[dict[str, Any], dict[str, str]]:
        """The series, one row per sample, with their units."""
        return dict(self.series), SERIES_UNITS
