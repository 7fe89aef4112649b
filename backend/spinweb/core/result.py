"""One result contract for every computation of the core (docs/design.md, "Results").

In the spirit of scipy's ``OdeResult``: every result (analytical run, FE run, FE ensemble,
sizing search, mission sizing, budgets, flywheel) has

* ``status`` -- one :class:`Status`: ``succeeded``, ``failed``, ``cancelled`` or
  ``limit_reached`` (a configured limit stopped it, e.g. the integrator's step budget);
* ``failure`` -- for a run that did not succeed, what stopped it, as data (one of
  :data:`FAILURES`), never to be read from the words of ``message``;
* ``message`` -- a sentence for people; ``success`` -- ``status == "succeeded"``;
* ``to_dict()`` -- JSON-ready Python (lists, finite floats, ``None`` for NaN and
  infinities: :func:`jsonable`, the one cleaner of non-finite numbers);
* ``to_data()`` -- the same mapping with the numpy arrays left as arrays, for an encoder that
  writes them directly (the REST API's);
* ``to_csv()`` -- the result's table (:func:`write_csv`, the one CSV writer: a header row
  whose names carry their units, ``t [s]``; empty fields for null and non-finite values).

A cancelled computation is a result with ``status = "cancelled"`` and what it had computed,
not an exception.
"""

from __future__ import annotations

import io
import math
from collections.abc import Iterable, Mapping, Sequence
from enum import StrEnum
from typing import Any, Literal

import numpy as np


class Status(StrEnum):
    """How a computation ended."""

    SUCCEEDED = "succeeded"
    FAILED = "failed"
    CANCELLED = "cancelled"
    LIMIT_REACHED = "limit_reached"


Failure = Literal[
    "instability",  # FE: non-finite or exploding node motion (an unstable time step)
    "non_finite",  # analytical: the solution or the step size became NaN or infinite
    "step_too_small",  # analytical: the step size fell below the time resolution
    "singular",  # analytical: the phase's equations of motion became singular
    "max_steps",  # analytical: the step budget (SPINWEB_MAX_STEPS) was spent
    "member_failed",  # FE ensemble: a member failed (its own failure is in members)
]
FAILURES: tuple[str, ...] = Failure.__args__  # type: ignore[attr-defined]


def jsonable(value: Any) -> Any:
    """``value`` as JSON-ready Python: numpy arrays and scalars as lists and Python numbers,
    non-finite floats as ``None``, mappings and sequences cleaned item by item, enums as
    their values. The one cleaner of non-finite numbers of the project."""
    if isinstance(value, StrEnum):
        return value.value
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "f":
            obj = value.astype(object)
            obj[~np.isfinite(value)] = None
            return obj.tolist()
        return value.tolist()
    if isinstance(value, Mapping):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    return value


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool | np.bool_):
        return str(bool(v))
    if isinstance(v, float | np.floating):
        return repr(float(v)) if math.isfinite(v) else ""
    if isinstance(v, int | np.integer):
        return str(int(v))
    text = str(v)
    if any(c in text for c in ',"\n'):
        return '"' + text.replace('"', '""') + '"'
    return text


def write_csv(columns: Mapping[str, Iterable[Any]], units: Mapping[str, str] | None = None) -> str:
    """Columns (equal lengths) as CSV: one header row of ``name [unit]`` (just ``name`` where
    the column has no unit), then one row per entry; null and non-finite values are empty
    fields, floats are written with the digits that round-trip (``repr``)."""
    units = units or {}
    names = list(columns)
    buf = io.StringIO()
    header = (f"{n} [{units[n]}]" if units.get(n) else n for n in names)
    buf.write(",".join(_cell(h) for h in header) + "\n")
    cols = [
        list(np.asarray(c).tolist()) if isinstance(c, np.ndarray) else list(c)
        for c in columns.values()
    ]
    for row in zip(*cols, strict=True):
        buf.write(",".join(_cell(v) for v in row) + "\n")
    return buf.getvalue()


def records_csv(
    records: Sequence[Mapping[str, Any]], units: Mapping[str, str] | None = None
) -> str:
    """A list of flat records (sizing cells, ensemble members) as CSV, one row each: the
    scalar fields of the first record, in its order (lists and objects left out)."""
    if not records:
        return ""
    keys = [k for k, v in records[0].items() if not isinstance(v, list | dict)]
    return write_csv({k: [r.get(k) for r in records] for k in keys}, units)


class Result:
    """The contract every result of the core follows (module doc).

    A subclass sets ``status``, ``message`` and ``failure`` (fields or class attributes),
    :meth:`payload` (its own fields, numpy arrays allowed) and :meth:`table` (what its CSV
    holds, with the units).
    """

    status: Status
    message: str
    failure: str | None

    @property
    def success(self) -> bool:
        """True when the computation succeeded."""
        return self.status == Status.SUCCEEDED

    def payload(self) -> dict[str, Any]:
        """The result's own fields (after status, success, failure and message)."""
        raise NotImplementedError

    def table(self) -> tuple[dict[str, Any], dict[str, str]]:
        """(columns, units) of :meth:`to_csv`."""
        raise NotImplementedError

    def to_data(self) -> dict[str, Any]:
        """Status, success, failure, message and the payload, arrays left as numpy arrays
        (for an encoder that writes them; non-finite values still to be written as null)."""
        return {
            "status": Status(self.status).value,
            "success": self.success,
            "failure": self.failure,
            "message": self.message,
            **self.payload(),
        }

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (:func:`jsonable` of :meth:`to_data`)."""
        out: dict[str, Any] = jsonable(self.to_data())
        return out

    def to_csv(self) -> str:
        """The result's table as CSV (:func:`write_csv`)."""
        columns, units = self.table()
        return write_csv(columns, units)


def fields_table(values: Mapping[str, Any], units: Mapping[str, str]) -> tuple[dict, dict]:
    """A one-row table of scalar fields (budgets, flywheel)."""
    return {k: [v] for k, v in values.items()}, dict(units)
