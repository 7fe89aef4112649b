"""The fields a dispersion study may disperse, their own limits, and access by field path.

A field path names a number of the base request with dots: ``"system.hub_mass"``,
``"control.torque_max"``, ``"simulation.omega_0"``, for an FE request also ``"mass_damping"``
or ``"cable.youngs_modulus"``. Only real-valued fields are dispersible; integers (``arms``,
``samples``), choices (``arm_model``, ``law``) and ``mesh_width`` (``S / w`` must be an even
integer) are not.

The limits are the core's one table of each input (:data:`spinweb.core.system.LIMITS`,
:data:`spinweb.core.control.LIMITS`, :data:`spinweb.core.analytical.LIMITS`,
:data:`spinweb.core.fe.params.LIMITS`), which the request models read too, so a study's
limits are the REST models' limits. A caller with tighter limits of its own (the service's
settings, e.g. ``SPINWEB_MAX_T_END``) passes them as data, ``{path: FieldLimits}`` or
``{path: (lower, lower_inclusive, upper, upper_inclusive)}``; the study applies the tighter
of both (:func:`field_limits`).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..analytical import LIMITS as ANALYTICAL
from ..control import LIMITS as CONTROL
from ..errors import InvalidInput
from ..fe.params import LIMITS as FE
from ..limits import Limit
from ..system import LIMITS as SYSTEM

MODELS = ("analytical", "fe")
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
    def of(cls, limit: Limit) -> FieldLimits:
        """The range of a :class:`~spinweb.core.limits.Limit` (the core's one table)."""
        lo, lo_inc = -INF, True
        if limit.gt is not None:
            lo, lo_inc = float(limit.gt), False
        elif limit.ge is not None:
            lo = float(limit.ge)
        hi, hi_inc = INF, True
        if limit.lt is not None:
            hi, hi_inc = float(limit.lt), False
        elif limit.le is not None:
            hi = float(limit.le)
        return cls(lo, lo_inc, hi, hi_inc)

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


@dataclass(frozen=True)
class FieldSpec:
    """A dispersible field: its limits, unit, and whether the base may leave it null."""

    limits: FieldLimits
    unit: str
    nullable: bool = False


def _spec(limit: Limit, unit: str, nullable: bool = False, also: Limit | None = None) -> FieldSpec:
    lim = FieldLimits.of(limit)
    if also is not None:
        lim = lim.tighter(FieldLimits.of(also))
    return FieldSpec(lim, unit, nullable)


# the limits are the core's one table of each input (core.system, core.control,
# core.analytical, core.fe.params: the request models read the same); units and nullability
_SYSTEM_UNITS = {
    "hub_mass": ("kg", False),
    "hub_radius": ("m", False),
    "hub_inertia": ("kg m^2", True),
    "web_side": ("m", False),
    "web_mass": ("kg", False),
    "corner_mass": ("kg", False),
    "arm_length": ("m", True),
}
_SYSTEM = {
    f"system.{k}": _spec(SYSTEM[k], unit, nullable) for k, (unit, nullable) in _SYSTEM_UNITS.items()
}
_CONTROL_UNITS = {
    "torque_max": "N m",
    "omega_max": "rad/s",
    "off_time": "s",
    "ramp_time": "s",
    "torque": "N m",
    "until_fraction": "1",
}
_NULLABLE_CONTROL = {"off_time"}


def _control(rate_cap: Limit | None) -> dict[str, dict[str, FieldSpec]]:
    """The dispersible numbers of each law; ``rate_cap`` tightens the rates (analytical)."""
    return {
        law: {
            name: _spec(
                limit,
                _CONTROL_UNITS[name],
                name in _NULLABLE_CONTROL,
                rate_cap if name == "omega_max" else None,
            )
            for name, limit in fields.items()
        }
        for law, fields in CONTROL.items()
    }


def _table(table: dict[str, Limit], units: dict[str, tuple[str, bool]]) -> dict[str, FieldSpec]:
    return {path: _spec(table[path], unit, nullable) for path, (unit, nullable) in units.items()}


# the analytical run's own numbers that enter a judged member (the flywheel's allowable
# rate and power limit only raise warnings of a full run: not dispersible)
_ANALYTICAL = {
    **_SYSTEM,
    **_table(
        ANALYTICAL,
        {
            "simulation.t_end": ("s", False),
            "simulation.omega_0": ("rad/s", True),
            "simulation.initial_length": ("m", True),
            "simulation.rtol": ("1", False),
            "flywheel.inertia": ("kg m^2", False),
        },
    ),
    "flywheel.omega_0": FieldSpec(ANY, "rad/s", nullable=True),
}

_FE = {
    **{k: v for k, v in _SYSTEM.items() if k != "system.arm_length"},
    # the FE cables need a mass (FEParams: web_mass > 0)
    "system.web_mass": _spec(Limit(gt=0.0), "kg"),
    **_table(
        FE,
        {
            "simulation.t_end": ("s", False),
            "simulation.omega_0": ("rad/s", True),
            "cable.youngs_modulus": ("Pa", False),
            "cable.density": ("kg/m^3", False),
            "damping": ("1", False),
            "mass_damping": ("1/s", False),
            "contact_friction": ("1", True),
            "cfl": ("1", False),
            "hold_factor": ("1", False),
            "coil_prestrain": ("1", False),
        },
    ),
}
_FE_ARMS_ONLY = {"system.arm_length": _SYSTEM["system.arm_length"]}
_FE_TWO_STEP_ONLY = {"release_time": _spec(FE["release_time"], "s")}


def _law(base: Mapping[str, Any]) -> str:
    ctl = base.get("control")
    law = ctl.get("law") if isinstance(ctl, Mapping) else None
    return law if isinstance(law, str) else "none"


def catalogue(model: str, base: Mapping[str, Any]) -> dict[str, FieldSpec]:
    """Every dispersible field of a base request of ``model`` (its law and deployment)."""
    if model == "analytical":
        fields = dict(_ANALYTICAL)
        control = _control(ANALYTICAL["control.omega_max"])
    elif model == "fe":
        fields = dict(_FE)
        deployment = base.get("deployment") or "one_step"
        if deployment == "arms":
            fields.update(_FE_ARMS_ONLY)
        if deployment == "two_step":
            fields.update(_FE_TWO_STEP_ONLY)
        control = _control(None)
    else:
        raise InvalidInput("model", f"must be one of {', '.join(MODELS)}")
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
    model: str,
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
    fields = catalogue(model, base)
    spec = fields.get(path)
    if spec is None:
        names = ", ".join(sorted(fields))
        raise InvalidInput(
            where,
            f"{path!r} is not a dispersible number of this {model} request "
            f"(law {_law(base)!r}); the dispersible fields are: {names}",
        )
    value = get_path(base, path)  # None: left to its default, which the draw replaces
    if value is not None and (isinstance(value, bool) or not isinstance(value, int | float)):
        raise InvalidInput(where, f"{path} is not a number in the base request")
    limits = spec.limits
    if extra and path in extra:
        limits = limits.tighter(FieldLimits.coerce(extra[path]))
    return FieldSpec(limits, spec.unit, spec.nullable)
