"""The fields a dispersion study may disperse, their own limits, and access by field path.

A field path names a number of the base request with dots: ``"system.hub_mass"``,
``"control.torque_max"``, ``"simulation.omega_0"``, for an FE request also ``"mass_damping"``
or ``"cable.youngs_modulus"``. Only real-valued fields are dispersible; integers (``arms``,
``samples``), choices (``arm_model``, ``law``) and ``mesh_width`` (``S / w`` must be an even
integer) are not.

The limits here are the core's own rules (those of :class:`~spinweb.core.system.System`,
:class:`~spinweb.core.control.Control`, the analytical run and
:class:`~spinweb.core.fe.FEParams`). A caller that validates requests by other models (the
REST layer's) passes its limits as data, ``{path: FieldLimits}`` or
``{path: (lower, lower_inclusive, upper, upper_inclusive)}``; the study applies the tighter
of both (:func:`field_limits`).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..analytical import MAX_RATE
from ..analytical import MAX_T_END as ANALYTICAL_MAX_T_END
from ..errors import InvalidInput
from ..fe.params import (
    MAX_CFL,
    MAX_CONTACT_FRICTION,
    MAX_MASS_DAMPING,
)
from ..fe.params import MAX_T_END as FE_MAX_T_END

KINDS = ("analytical", "fe")
INF = math.inf


@dataclass(frozen=True)
class FieldLimits:
    """The range a field admits: ``lower`` and ``upper`` [the field's unit], each inclusive
    or not; ``-inf``/``inf`` where unbounded."""

    lower: float = -INF
    lower_inclusive: bool = True
    upper: float = INF
    upper_inclusive: bool = True

    @classmethod
    def coerce(cls, value: FieldLimits | tuple[float, bool, float, bool]) -> FieldLimits:
        """``value`` itself, or a ``(lower, lower_inclusive, upper, upper_inclusive)`` tuple
        (``None`` bounds as unbounded)."""
        if isinstance(value, FieldLimits):
            return value
        lo, lo_inc, hi, hi_inc = value
        return cls(
            -INF if lo is None else float(lo),
            bool(lo_inc),
            INF if hi is None else float(hi),
            bool(hi_inc),
        )

    def admits(self, x: float) -> bool:
        """True when ``x`` lies within the limits."""
        if x < self.lower or (x == self.lower and not self.lower_inclusive):
            return False
        return not (x > self.upper or (x == self.upper and not self.upper_inclusive))

    def tighter(self, other: FieldLimits) -> FieldLimits:
        """The intersection of both ranges."""
        if other.lower > self.lower:
            lo, lo_inc = other.lower, other.lower_inclusive
        elif other.lower < self.lower:
            lo, lo_inc = self.lower, self.lower_inclusive
        else:
            lo, lo_inc = self.lower, self.lower_inclusive and other.lower_inclusive
        if other.upper < self.upper:
            hi, hi_inc = other.upper, other.upper_inclusive
        elif other.upper > self.upper:
            hi, hi_inc = self.upper, self.upper_inclusive
        else:
            hi, hi_inc = self.upper, self.upper_inclusive and other.upper_inclusive
        return FieldLimits(lo, lo_inc, hi, hi_inc)

    def lower_rule(self) -> str:
        """``"> 0"``, ``">= 0"`` or ``""`` when unbounded below."""
        if self.lower == -INF:
            return ""
        return f"{'>=' if self.lower_inclusive else '>'} {self.lower:g}"

    def upper_rule(self) -> str:
        """``"<= 1"``, ``"< 1"`` or ``""`` when unbounded above."""
        if self.upper == INF:
            return ""
        return f"{'<=' if self.upper_inclusive else '<'} {self.upper:g}"

    def describe(self) -> str:
        """The rule in words, e.g. ``"> 0 and <= 1"``; ``"any number"`` when unbounded."""
        parts = [p for p in (self.lower_rule(), self.upper_rule()) if p]
        return " and ".join(parts) if parts else "any number"


ANY = FieldLimits()
POSITIVE = FieldLimits(0.0, False)
NON_NEGATIVE = FieldLimits(0.0, True)


@dataclass(frozen=True)
class FieldSpec:
    """A dispersible field: its limits, unit, and whether the base may leave it null."""

    limits: FieldLimits
    unit: str
    nullable: bool = False


_SYSTEM = {
    "system.hub_mass": FieldSpec(POSITIVE, "kg"),
    "system.hub_radius": FieldSpec(POSITIVE, "m"),
    "system.hub_inertia": FieldSpec(POSITIVE, "kg m^2", nullable=True),
    "system.web_side": FieldSpec(POSITIVE, "m"),
    "system.web_mass": FieldSpec(NON_NEGATIVE, "kg"),
    "system.corner_mass": FieldSpec(POSITIVE, "kg"),
    "system.arm_length": FieldSpec(POSITIVE, "m", nullable=True),
}


def _control(max_rate: float) -> dict[str, dict[str, FieldSpec]]:
    rate_pos = FieldLimits(0.0, False, max_rate, True)
    rate_nonneg = FieldLimits(0.0, True, max_rate, True)
    return {
        "none": {},
        "droop": {
            "torque_max": FieldSpec(NON_NEGATIVE, "N m"),
            "omega_max": FieldSpec(rate_pos, "rad/s"),
            "off_time": FieldSpec(NON_NEGATIVE, "s", nullable=True),
        },
        "spin_up": {
            "omega_max": FieldSpec(rate_nonneg, "rad/s"),
            "ramp_time": FieldSpec(POSITIVE, "s"),
        },
        "scheduled": {
            "torque": FieldSpec(ANY, "N m"),
            "until_fraction": FieldSpec(FieldLimits(0.0, False, 1.0, True), "1"),
        },
    }


_ANALYTICAL = {
    **_SYSTEM,
    "simulation.t_end": FieldSpec(FieldLimits(0.0, False, ANALYTICAL_MAX_T_END, True), "s"),
    "simulation.omega_0": FieldSpec(FieldLimits(0.0, True, MAX_RATE, True), "rad/s", True),
    "simulation.initial_length": FieldSpec(POSITIVE, "m", nullable=True),
    "simulation.rtol": FieldSpec(FieldLimits(1e-13, True, 1e-3, True), "1"),
    "flywheel.inertia": FieldSpec(POSITIVE, "kg m^2"),
    "flywheel.omega_0": FieldSpec(ANY, "rad/s", nullable=True),
    "flywheel.omega_allowable": FieldSpec(POSITIVE, "rad/s", nullable=True),
    "flywheel.radius": FieldSpec(POSITIVE, "m", nullable=True),
    "flywheel.safety_factor": FieldSpec(FieldLimits(1.0, True, INF, True), "1"),
    "flywheel.power_limit": FieldSpec(POSITIVE, "W", nullable=True),
}

_FE = {
    **{k: v for k, v in _SYSTEM.items() if k not in ("system.web_mass", "system.arm_length")},
    "system.web_mass": FieldSpec(POSITIVE, "kg"),  # the FE cables need a mass
    "simulation.t_end": FieldSpec(FieldLimits(0.0, False, FE_MAX_T_END, True), "s"),
    "simulation.omega_0": FieldSpec(NON_NEGATIVE, "rad/s", nullable=True),
    "cable.youngs_modulus": FieldSpec(POSITIVE, "Pa"),
    "cable.density": FieldSpec(POSITIVE, "kg/m^3"),
    "damping": FieldSpec(FieldLimits(0.0, True, 1.0, False), "1"),
    "mass_damping": FieldSpec(FieldLimits(0.0, True, MAX_MASS_DAMPING, True), "1/s"),
    "contact_friction": FieldSpec(
        FieldLimits(0.0, True, MAX_CONTACT_FRICTION, True), "1", nullable=True
    ),
    "cfl": FieldSpec(FieldLimits(0.0, False, MAX_CFL, True), "1"),
    "hold_factor": FieldSpec(FieldLimits(0.0, True, 1e6, True), "1"),
    "coil_prestrain": FieldSpec(FieldLimits(0.0, True, 0.01, True), "1"),
}
_FE_ARMS_ONLY = {"system.arm_length": FieldSpec(POSITIVE, "m", nullable=True)}
_FE_TWO_STEP_ONLY = {"release_time": FieldSpec(POSITIVE, "s")}


def _law(base: Mapping[str, Any]) -> str:
    ctl = base.get("control")
    law = ctl.get("law") if isinstance(ctl, Mapping) else None
    return law if isinstance(law, str) else "none"


def catalogue(kind: str, base: Mapping[str, Any]) -> dict[str, FieldSpec]:
    """Every dispersible field of a base request of ``kind`` (its law and deployment)."""
    if kind == "analytical":
        fields = dict(_ANALYTICAL)
        control = _control(MAX_RATE)
    elif kind == "fe":
        fields = dict(_FE)
        deployment = base.get("deployment") or "one_step"
        if deployment == "arms":
            fields.update(_FE_ARMS_ONLY)
        if deployment == "two_step":
            fields.update(_FE_TWO_STEP_ONLY)
        control = _control(INF)
    else:
        raise InvalidInput("kind", f"must be one of {', '.join(KINDS)}")
    for name, spec in control.get(_law(base), {}).items():
        fields[f"control.{name}"] = spec
    return fields


def get_path(request: Mapping[str, Any], path: str) -> Any:
    """The value at ``path`` (``None`` where it or a parent is absent)."""
    node: Any = request
    for part in path.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return None
        node = node[part]
    return node


def with_values(request: Mapping[str, Any], values: Mapping[str, float]) -> dict[str, Any]:
    """A deep copy of ``request`` with each ``path: value`` set (absent parents created)."""
    out: dict[str, Any] = copy.deepcopy(dict(request))
    for path, value in values.items():
        parts = path.split(".")
        node = out
        for part in parts[:-1]:
            child = node.get(part)
            if not isinstance(child, dict):
                child = {} if child is None else dict(child)
                node[part] = child
            node = child
        node[parts[-1]] = float(value)
    return out


def field_limits(
    kind: str,
    base: Mapping[str, Any],
    path: object,
    where: str,
    extra: Mapping[str, FieldLimits | tuple[float, bool, float, bool]] | None = None,
) -> FieldSpec:
    """The spec of ``path`` for this base request, or :class:`InvalidInput` at ``where``.

    ``extra`` limits (e.g. derived from the REST models) are intersected with the core's.
    """
    if not isinstance(path, str) or not path:
        raise InvalidInput(where, "must be a field path such as 'system.hub_mass'")
    fields = catalogue(kind, base)
    spec = fields.get(path)
    if spec is None:
        names = ", ".join(sorted(fields))
        raise InvalidInput(
            where,
            f"{path!r} is not a dispersible number of this {kind} request "
            f"(law {_law(base)!r}); the dispersible fields are: {names}",
        )
    value = get_path(base, path)  # None: left to its default, which the draw replaces
    if value is not None and (isinstance(value, bool) or not isinstance(value, int | float)):
        raise InvalidInput(where, f"{path} is not a number in the base request")
    limits = spec.limits
    if extra and path in extra:
        limits = limits.tighter(FieldLimits.coerce(extra[path]))
    return FieldSpec(limits, spec.unit, spec.nullable)
