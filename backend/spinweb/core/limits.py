"""The range of a scalar input, defined once for both ways in (docs/design.md, "Inputs").

A :class:`Limit` is read by the request models (``Field(**limit.bounds())``: pydantic checks
it and OpenAPI shows it) and by the core's own entry points for direct Python callers
(``limit.check(name, value)``, raising :class:`~spinweb.core.errors.InvalidInput`): one
definition, so the two cannot drift apart.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import InvalidInput, finite


@dataclass(frozen=True)
class Limit:
    """Bounds of one number: ``gt``/``ge`` below, ``lt``/``le`` above; ``integer`` for a
    whole number; ``unit`` for the messages. ``None``: no bound on that side."""

    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    integer: bool = False
    unit: str = ""

    def bounds(self) -> dict[str, float]:
        """The bounds as ``Field`` keywords (``gt``, ``ge``, ``lt``, ``le``)."""
        names = ("gt", "ge", "lt", "le")
        return {
            k: v
            for k, v in zip(names, (self.gt, self.ge, self.lt, self.le), strict=True)
            if v is not None
        }

    def check(self, name: str, value: object) -> float:
        """``value`` as a float inside the bounds, or :class:`InvalidInput` naming ``name``
        with the rule (e.g. "must be greater than 0")."""
        if isinstance(value, str | bytes):  # float("8") would take it
            raise InvalidInput(name, "must be a number")
        v = finite(name, value)
        u = f" {self.unit}" if self.unit else ""
        if self.integer and v != math.floor(v):
            raise InvalidInput(name, "must be an integer")
        if self.gt is not None and not v > self.gt:
            raise InvalidInput(name, f"must be greater than {self.gt:g}{u}")
        if self.ge is not None and not v >= self.ge:
            raise InvalidInput(name, f"must be {self.ge:g} or greater{u}")
        if self.lt is not None and not v < self.lt:
            raise InvalidInput(name, f"must be less than {self.lt:g}{u}")
        if self.le is not None and not v <= self.le:
            raise InvalidInput(name, f"must be at most {self.le:g}{u}")
        return v

    def check_int(self, name: str, value: object) -> int:
        """:meth:`check` for an integer (a boolean is not one)."""
        if isinstance(value, bool):
            raise InvalidInput(name, "must be an integer")
        return int(Limit(self.gt, self.ge, self.lt, self.le, True, self.unit).check(name, value))
