"""Result of a dispersion study: the aggregate statistics and every member.

It follows the one result contract (:mod:`spinweb.core.result`): ``status``, ``failure``,
``message``, ``success``, ``to_dict()`` / ``to_data()`` (the aggregate, JSON-ready; the
member list only with ``to_dict(members=True)``) and ``to_csv()`` (one row per member, the
one CSV writer: units in the header).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ..result import Result, Status, jsonable
from .members import FIGURES, Member


@dataclass
class DispersionResult(Result):
    """Outcome of :func:`~spinweb.core.dispersion.aggregate` (and of ``run_study``).

    Attributes
    ----------
    status : Status
        ``succeeded`` when every member's run completed and was judged; ``failed`` (with
        ``failure = "member_failed"``) when some member's run failed or its drawn request
        was refused (those members count as failures of the deployment, ``run_failed`` /
        ``invalid_input``; see ``message``); ``cancelled`` when the study was stopped (the
        figures are over the members that ran).
    message : str
        The success probability and its interval, or what went wrong.
    model : {"analytical", "fe"}
        The model the members ran.
    study : dict
        The validated study definition (JSON-ready), defaults filled in.
    members : list of Member
        Every member, by index (of a cancelled study: those that ran).
    probability : dict
        ``estimate``, ``successes``, ``members`` (those estimating), ``confidence``,
        ``interval`` (Clopper-Pearson), ``interval_method``, ``wilson``.
    failures : dict
        Members per failed criterion (the first one that failed; keys: ``CRITERIA``).
    statistics, statistics_success : dict
        Per figure: ``n``, ``missing``, ``mean``, ``std``, ``min``, ``p5``, ``p50``, ``p95``,
        ``max``; over all estimating members, and over those that succeeded.
    sensitivity : dict
        ``inputs``, ``spearman`` (per output: one ``{rho, p_value, n}`` per input),
        ``sobol`` (per output: indices and intervals, or ``None`` with ``sobol_note``),
        ``most_influential`` (per output) and ``most_influential_by``.
    methods : dict
        The name and assumptions of every method used.
    units : dict
        The unit of each dispersed input (by path) and figure.
    warnings : list of str
    failure : str or None
        ``"member_failed"`` for a failed study, else ``None``.
    """

    status: Status
    message: str
    model: str
    study: dict[str, Any]
    members: list[Member]
    probability: dict[str, Any]
    failures: dict[str, int]
    statistics: dict[str, dict[str, Any]]
    statistics_success: dict[str, dict[str, Any]]
    sensitivity: dict[str, Any]
    methods: dict[str, str]
    units: dict[str, str] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    failure: str | None = None

    def payload(self) -> dict[str, Any]:
        """The aggregate: everything but the member list."""
        return {
            "model": self.model,
            "members_run": len(self.members),
            "probability": self.probability,
            "failures": self.failures,
            "statistics": self.statistics,
            "statistics_success": self.statistics_success,
            "sensitivity": self.sensitivity,
            "methods": self.methods,
            "units": self.units,
            "warnings": list(self.warnings),
            "study": self.study,
            "workers": self.workers(),
        }

    def workers(self) -> dict[str, int]:
        """Members per worker that ran them (``"this process"`` for ``None``)."""
        out: dict[str, int] = {}
        for m in self.members:
            key = m.worker or "this process"
            out[key] = out.get(key, 0) + 1
        return out

    def to_dict(self, members: bool = False) -> dict[str, Any]:
        """JSON-ready dict of the aggregate; ``members=True`` adds the member list."""
        out: dict[str, Any] = jsonable(self.to_data())
        if members:
            out["members"] = [m.to_dict() for m in self.members]
        return out

    def table(self) -> tuple[dict[str, Any], dict[str, str]]:
        """One row per member: ``member``, the drawn inputs by path, ``success``, ``failed``,
        the figures, ``worker`` and ``message``."""
        paths = [d["path"] for d in self.study["dispersed"]]
        figures = list(FIGURES[self.model])
        ms = self.members
        cols: dict[str, Any] = {"member": [m.index for m in ms]}
        for p in paths:
            cols[p] = [float(m.inputs[p]) for m in ms]
        cols["success"] = [m.success for m in ms]
        cols["failed"] = [m.failed for m in ms]
        for f in figures:
            cols[f] = [m.figures.get(f) for m in ms]
        cols["worker"] = [m.worker for m in ms]
        cols["message"] = [m.message or None for m in ms]
        return cols, {k: v for k, v in self.units.items() if k in cols}
