"""Errors raised by the numeric core."""

from __future__ import annotations

import math


class InvalidInput(ValueError):
    """An input violates a rule; ``field`` names the input, ``rule`` says what it must be."""

    def __init__(self, field: str, rule: str) -> None:
        super().__init__(f"{field}: {rule}")
        self.field = field
        self.rule = rule


def finite(name: str, value: object) -> float:
    """``value`` as a finite float, or :class:`InvalidInput` naming ``name``."""
    if isinstance(value, bool):
        raise InvalidInput(name, "must be a number, not a boolean")
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise InvalidInput(name, "must be a number") from exc
    except OverflowError as exc:  # an integer too large for a float
        raise InvalidInput(name, "must be a finite number") from exc
    if not math.isfinite(v):
        raise InvalidInput(name, "must be a finite number")
    return v


def positive(name: str, value: object) -> float:
    """``value`` as a finite float > 0, or :class:`InvalidInput`."""
    v = finite(name, value)
    if v <= 0.0:
        raise InvalidInput(name, "must be greater than 0")
    return v


def non_negative(name: str, value: object) -> float:
    """``value`` as a finite float >= 0, or :class:`InvalidInput`."""
    v = finite(name, value)
    if v < 0.0:
        raise InvalidInput(name, "must be 0 or greater")
    return v
