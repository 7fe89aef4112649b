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

    def admits(self, value: float) -> bool:
        """True when the number ``value`` lies within the bounds."""
        return not (
            (self.gt is not None and not value > self.gt)
            or (self.ge is not None and not value >= self.ge)
            or (self.lt is not None and not value < self.lt)
            or (self.le is not None and not value <= self.le)
        )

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

    def text(self) -> str:
        """The range in words for descriptions, e.g. ``"> 0 and <= 1e+06 kg"``."""
        parts = []
        for op, v in ((">", self.gt), (">=", self.ge), ("<", self.lt), ("<=", self.le)):
            if v is not None:
                parts.append(f"{op} {v:g}")
        u = f" {self.unit}" if self.unit else ""
        return (" and ".join(parts) or "any number") + u


# --- the physical inputs' ranges (docs/reliability.md, "The range of each physical input") --
# What a real design can reach, with a margin: the paper's 100 m web (S = 100 m, m_w = 122 kg,
# m_h = 100 kg, r_h = 6.3 m, M_max = 126 N m) sits orders of magnitude inside every bound; the
# bounds keep every derived quantity (J ~ m S^2, energies ~ J w^2, the step counts) far from
# overflow, so an input out of range is refused (422 naming it) instead of giving nulls.
MAX_WEB_SIDE = 1.0e4  # [m] 10 km: 100 x the paper's web, 10 x the largest webs proposed (~1 km)
MAX_MASS = 1.0e6  # [kg] 1000 t: a hub or a web of 2.5 x the ISS (10 km at 10 g/m^2 is 1e6 kg)
MAX_CORNER_MASS = 1.0e5  # [kg] 100 t at a corner (the paper: 1 kg)
MAX_HUB_RADIUS = 1.0e3  # [m] the hub of a 10 km web at the paper's r_h / S (6.3 %): 630 m
MAX_INERTIA = 1.0e13  # [kg m^2] 20 x the largest hub disc (1e6 kg at 1 km: 5e11 kg m^2)
MAX_ARMS = 64  # the FE web folds into 4 arms; star webs of 6-8 arms exist; 64 is a wide margin
MAX_RATE = 1.0e3  # [rad/s] 9549 rpm; the paper's largest is 12.6 rad/s
MAX_TORQUE = 1.0e7  # [N m] 10 MN m: ~20 x what spinning a 10 km, 1e5 kg web up in hours takes
MAX_TIME = 1.0e6  # [s] a control time (off, ramp): the longest simulation, 11.6 days
MAX_YOUNGS_MODULUS = 1.0e12  # [Pa] 1 TPa: carbon nanotubes, graphene (Zylon: 180 GPa)
MAX_DENSITY = 1.0e5  # [kg/m^3] 4 x osmium, the densest element
MAX_POWER = 1.0e9  # [W] 1 GW of motor power (the ISS has 120 kW)
MAX_FLYWHEEL_RATE = 1.0e5  # [rad/s] ~1 million rpm (the fastest rotors reach ~1e4 rad/s)

#: The system's inputs (core :class:`~spinweb.core.system.System`, the request's ``system``).
SYSTEM_LIMITS: dict[str, Limit] = {
    "hub_mass": Limit(gt=0.0, le=MAX_MASS, unit="kg"),
    "hub_radius": Limit(gt=0.0, le=MAX_HUB_RADIUS, unit="m"),
    "hub_inertia": Limit(gt=0.0, le=MAX_INERTIA, unit="kg m^2"),
    "web_side": Limit(gt=0.0, le=MAX_WEB_SIDE, unit="m"),
    "web_mass": Limit(ge=0.0, le=MAX_MASS, unit="kg"),
    "corner_mass": Limit(gt=0.0, le=MAX_CORNER_MASS, unit="kg"),
    "arms": Limit(ge=2, le=MAX_ARMS, integer=True),
    "arm_length": Limit(gt=0.0, le=MAX_WEB_SIDE, unit="m"),
}

#: The control laws' inputs (core :class:`~spinweb.core.control.Control`, the request's
#: ``control``); ``omega_max`` is > 0 for droop and >= 0 for spin_up.
CONTROL_LIMITS: dict[str, Limit] = {
    "torque_max": Limit(ge=0.0, le=MAX_TORQUE, unit="N m"),
    "omega_max": Limit(ge=0.0, le=MAX_RATE, unit="rad/s"),
    "off_time": Limit(ge=0.0, le=MAX_TIME, unit="s"),
    "ramp_time": Limit(gt=0.0, le=MAX_TIME, unit="s"),
    "torque": Limit(ge=-MAX_TORQUE, le=MAX_TORQUE, unit="N m"),
    "until_fraction": Limit(gt=0.0, le=1.0),
}

MAX_STRENGTH = 1.0e12  # [Pa] a disc's ultimate strength: 10 x a carbon nanotube's (Ti: 0.9 GPa)
MAX_SAFETY_FACTOR = 100.0  # [-] (aerospace: 1.25-4)
MAX_DISC_SIZE = MAX_HUB_RADIUS  # [m] a flywheel disc's radius and thickness: it sits in the hub
MAX_DEPLOYMENT_TIME = 1.0e6  # [s] a mission's window: the analytical run's longest t_end

#: The flywheel disc (core :mod:`~spinweb.core.flywheel`, :class:`~spinweb.core.sizing.
#: FlywheelSpec`, :class:`~spinweb.core.mission.Mission`; the requests' ``flywheel``).
FLYWHEEL_LIMITS: dict[str, Limit] = {
    "material.density": Limit(gt=0.0, le=MAX_DENSITY, unit="kg/m^3"),
    "material.poisson_ratio": Limit(gt=-1.0, lt=0.5),
    "material.ultimate_strength": Limit(gt=0.0, le=MAX_STRENGTH, unit="Pa"),
    "radius": Limit(gt=0.0, le=MAX_DISC_SIZE, unit="m"),
    "thickness": Limit(gt=0.0, le=MAX_DISC_SIZE, unit="m"),
    "safety_factor": Limit(ge=1.0, le=MAX_SAFETY_FACTOR),
    "omega_web_final": Limit(gt=0.0, le=MAX_RATE, unit="rad/s"),
    "inertia": Limit(gt=0.0, le=MAX_INERTIA, unit="kg m^2"),
}

#: A mission's requirements (core :class:`~spinweb.core.mission.Mission`, the request's
#: ``requirements``); the free budgets' rate (``POST /budgets``' ``omega_0``).
MISSION_LIMITS: dict[str, Limit] = {
    "t_deployed_max": Limit(gt=0.0, le=MAX_DEPLOYMENT_TIME, unit="s"),
    "t_deployed_min": Limit(ge=0.0, le=MAX_DEPLOYMENT_TIME, unit="s"),
    "torque_limit": Limit(gt=0.0, le=MAX_TORQUE, unit="N m"),
    "power_limit": Limit(gt=0.0, le=MAX_POWER, unit="W"),
    "omega_web_final": Limit(gt=0.0, le=MAX_RATE, unit="rad/s"),
}
BUDGET_RATE = Limit(ge=0.0, le=MAX_RATE, unit="rad/s")
