"""Result of an FE run: series on the uniform grid, summary, warnings and snapshots."""

from __future__ import annotations

import io
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._json import json_list, json_scalar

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

STATUSES = ("succeeded", "failed", "cancelled")


@dataclass
class Snapshots:
    """Node positions at chosen times: ``times`` (k,) [s], ``positions`` (k, P, 3) float32 [m]."""

    times: np.ndarray
    positions: np.ndarray

    def __len__(self) -> int:
        return int(self.times.shape[0])


@dataclass
class FEResult:
    """Outcome of :func:`spinweb.core.fe.run`.

    Attributes
    ----------
    status : {"succeeded", "failed", "cancelled"}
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
    """

    status: str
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

    @property
    def success(self) -> bool:
        """True when the run reached ``t_end``."""
        return self.status == "succeeded"

    def to_dict(self, snapshots: bool = True) -> dict[str, Any]:
        """JSON-ready dict: series as lists (NaN as None), snapshots as nested lists."""
        out: dict[str, Any] = {
            "status": self.status,
            "success": self.success,
            "message": self.message,
        }
        out.update({name: json_list(v) for name, v in self.series.items()})
        out["summary"] = {k: json_scalar(v) for k, v in self.summary.items()}
        out["warnings"] = list(self.warnings)
        out["units"] = {k: u for k, u in SERIES_UNITS.items() if k in self.series}
        if snapshots:
            pos = np.round(self.snapshots.positions.astype(np.float64), 4)
            out["snapshots"] = {
                "times": json_list(self.snapshots.times),
                "positions": pos.tolist(),
                "elements": self.elements.astype(int).tolist(),
            }
        out["inputs"] = json_scalar(self.inputs)
        return out

    def to_csv(self) -> str:
        """The series as CSV: a header row, then one row per sample (empty = not finite)."""
        names = list(self.series)
        buf = io.StringIO()
        buf.write(",".join(names) + "\n")
        if names:
            data = np.column_stack([np.asarray(self.series[n], dtype=float) for n in names])
            for row in data:
                buf.write(",".join(repr(float(v)) if math.isfinite(v) else "" for v in row))
                buf.write("\n")
        return buf.getvalue()
