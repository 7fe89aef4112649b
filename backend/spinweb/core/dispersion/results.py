"""Result of a dispersion study: every member and the aggregate statistics."""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from typing import Any

from ..result import jsonable as json_scalar
from .members import Member


@dataclass
class DispersionResult:
    """Outcome of :func:`~spinweb.core.dispersion.aggregate` (and of ``run_study``).

    Attributes
    ----------
    status : {"succeeded", "failed"}
        ``"succeeded"`` when every member's run completed and was judged; ``"failed"`` when
        some member's run failed or its drawn request was refused (those members count as
        failures of the deployment, ``run_failed`` / ``invalid_input``; see ``message``).
    message : str
        The success probability and its interval, or what went wrong.
    kind : {"analytical", "fe"}
    study : dict
        The validated study definition (JSON-ready), defaults filled in.
    members : list of Member
        Every member, by index.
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
    warnings : list of str
    """

    status: str
    message: str
    kind: str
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

    @property
    def success(self) -> bool:
        """True when every member was run and judged (not: every member succeeded)."""
        return self.status == "succeeded"

    def to_dict(self, members: bool = True) -> dict[str, Any]:
        """JSON-ready dict; ``members=False`` leaves the member list out."""
        out: dict[str, Any] = {
            "status": self.status,
            "success": self.success,
            "message": self.message,
            "kind": self.kind,
            "probability": self.probability,
            "failures": self.failures,
            "statistics": self.statistics,
            "statistics_success": self.statistics_success,
            "sensitivity": self.sensitivity,
            "methods": self.methods,
            "units": self.units,
            "warnings": list(self.warnings),
            "study": self.study,
        }
        out = json_scalar(out)
        if members:
            out["members"] = [m.to_dict() for m in self.members]
        return out

    def to_csv(self) -> str:
        """One row per member: index, the drawn inputs (by path), success, failed, the
        figures, worker and message (empty = none)."""
        paths = [d["path"] for d in self.study["dispersed"]]
        figures = list(self.units_figures())
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["member", *paths, "success", "failed", *figures, "worker", "message"])
        for m in self.members:
            row: list[Any] = [m.index]
            row += [repr(float(m.inputs[p])) for p in paths]
            row += ["true" if m.success else "false", m.failed or ""]
            for f in figures:
                v = m.figures.get(f)
                row.append("" if v is None else repr(float(v)))
            row += [m.worker or "", m.message]
            w.writerow(row)
        return buf.getvalue()

    def units_figures(self) -> dict[str, str]:
        """The figures of this study's kind with their units."""
        from .members import FIGURES

        return dict(FIGURES[self.kind])
