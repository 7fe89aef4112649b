"""Hub control laws (docs/analytical.md, "Control laws").

* ``none`` -- no parameters: M = 0, a free deployment.
* ``droop`` -- ``torque_max``, ``omega_max``, optional ``off_time``:
  ``M = M_max (1 - omega_h/omega_max)`` (Eq. 7), and 0 after ``off_time``.
* ``spin_up`` -- ``omega_max``, ``ramp_time``: omega_h is prescribed, linear from
  ``omega_0`` (default 0) to ``omega_max`` over ``ramp_time``, then held; the torque is what
  that takes.
* ``scheduled`` -- ``torque``, ``until_fraction``: constant torque until L first reaches
  ``until_fraction * H``, then 0 (Hedgepeth's two-step schedule).
* ``table`` -- ``table_variable``, ``knots``, ``knot_torques``, optional ``torque_max``: the
  torque piecewise-linear in time t [s] (``"time"``, an open-loop history) or in the deployed
  arm length L [m] (``"arm_length"``, a gain schedule: still a feedback law) through the knots;
  before the first knot and after the last one the end value is held.

The laws are packed into a float array for the compiled kernels (:meth:`Control.pack`); the
torque and the prescribed rate are computed in one place for every solver,
:mod:`spinweb.core.control_kernels`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .errors import InvalidInput, finite, positive

LAWS = ("none", "droop", "spin_up", "scheduled", "table")
TABLE_VARIABLES = ("time", "arm_length")
MAX_TABLE_KNOTS = 10_000  # most knots of a table law

LAW_NONE = 0
LAW_DROOP = 1
LAW_SPIN_UP = 2
LAW_SCHEDULED = 3
LAW_TABLE = 4

TABLE_TIME = 0  # C[C_TABLE_VARIABLE]: the table's abscissa is t [s]
TABLE_ARM_LENGTH = 1  # ... or the deployed arm length L [m]

# indices into the packed control array
C_LAW = 0
C_TORQUE_MAX = 1
C_OMEGA_MAX = 2
C_OFF_TIME = 3
C_RAMP_TIME = 4
C_TORQUE = 5
C_UNTIL_FRACTION = 6
C_TABLE_VARIABLE = 7  # table law: TABLE_TIME or TABLE_ARM_LENGTH
C_TABLE_COUNT = 8  # table law: number of knots K
C_SIZE = 9  # the header; a table law's 2 K values follow it (C_TABLE)
C_TABLE = C_SIZE  # C[C_TABLE : C_TABLE + K] the knots, C[C_TABLE + K : C_TABLE + 2 K] the torques


@dataclass(frozen=True)
class Control:
    """A control law and its parameters (SI: N m, rad/s, s).

    Parameters
    ----------
    law : {"none", "droop", "spin_up", "scheduled", "table"}
    torque_max : float, optional
        ``M_max`` [N m] of the droop law (Eq. 7), >= 0. For ``table``, optional: the motor's
        torque limit, and every ``|knot_torques[i]|`` must be within it.
    omega_max : float, optional
        ``omega_max`` [rad/s] of ``droop`` (> 0) and ``spin_up`` (>= 0).
    off_time : float, optional
        ``droop`` only: time [s] after which the torque is 0; ``None`` never.
    ramp_time : float, optional
        ``spin_up`` only: duration [s] of the linear ramp, > 0.
    torque : float, optional
        ``scheduled`` only: the constant torque [N m].
    until_fraction : float, optional
        ``scheduled`` only: the torque stops when ``L`` first reaches this fraction of H,
        in (0, 1].
    table_variable : {"time", "arm_length"}, optional
        ``table`` only: the abscissa of the table, t [s] or the deployed arm length L [m]
        (default ``"time"``).
    knots : sequence of float, optional
        ``table`` only: 2 to ``MAX_TABLE_KNOTS`` finite abscissae, strictly increasing, >= 0
        [s or m].
    knot_torques : sequence of float, optional
        ``table`` only: the torque [N m] at each knot (as many as ``knots``, finite). Between
        knots the torque is linear; before the first knot and after the last one the end value
        is held (a time table that ends at 0 switches the motor off).
    """

    law: str = "none"
    torque_max: float | None = None
    omega_max: float | None = None
    off_time: float | None = None
    ramp_time: float | None = None
    torque: float | None = None
    until_fraction: float | None = None
    table_variable: str | None = None
    knots: Sequence[float] | None = None
    knot_torques: Sequence[float] | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        if self.law not in LAWS:
            raise InvalidInput("law", f"must be one of {', '.join(LAWS)}")

        def need(name: str) -> float:
            value = getattr(self, name)
            if value is None:
                raise InvalidInput(name, f"is required for the {self.law!r} law")
            return finite(name, value)

        if self.law == "droop":
            tm = need("torque_max")
            if tm < 0.0:
                raise InvalidInput("torque_max", "must be 0 or greater")
            set_(self, "torque_max", tm)
            set_(self, "omega_max", positive("omega_max", need("omega_max")))
            if self.off_time is not None:
                off = finite("off_time", self.off_time)
                if off < 0.0:
                    raise InvalidInput("off_time", "must be 0 or greater")
                set_(self, "off_time", off)
        elif self.law == "spin_up":
            om = need("omega_max")
            if om < 0.0:
                raise InvalidInput("omega_max", "must be 0 or greater")
            set_(self, "omega_max", om)
            set_(self, "ramp_time", positive("ramp_time", need("ramp_time")))
        elif self.law == "scheduled":
            set_(self, "torque", need("torque"))
            frac = need("until_fraction")
            if not 0.0 < frac <= 1.0:
                raise InvalidInput("until_fraction", "must be in (0, 1]")
            set_(self, "until_fraction", frac)
        elif self.law == "table":
            self._check_table()

    def _check_table(self) -> None:
        set_ = object.__setattr__
        var = "time" if self.table_variable is None else self.table_variable
        if var not in TABLE_VARIABLES:
            raise InvalidInput("table_variable", f"must be one of {', '.join(TABLE_VARIABLES)}")
        set_(self, "table_variable", var)
        knots = _values("knots", self.knots, self.law)
        torques = _values("knot_torques", self.knot_torques, self.law)
        if not 2 <= len(knots) <= MAX_TABLE_KNOTS:
            raise InvalidInput("knots", f"must have between 2 and {MAX_TABLE_KNOTS} values")
        if len(torques) != len(knots):
            raise InvalidInput("knot_torques", f"must have as many values as knots ({len(knots)})")
        if knots[0] < 0.0:
            unit = "s" if var == "time" else "m"
            raise InvalidInput("knots[0]", f"must be 0 {unit} or greater")
        for i in range(1, len(knots)):
            if not knots[i] > knots[i - 1]:
                raise InvalidInput(f"knots[{i}]", f"must be greater than knots[{i - 1}]")
        if self.torque_max is not None:
            tm = finite("torque_max", self.torque_max)
            if tm < 0.0:
                raise InvalidInput("torque_max", "must be 0 or greater")
            set_(self, "torque_max", tm)
            for i, m in enumerate(torques):
                if abs(m) > tm:
                    raise InvalidInput(
                        f"knot_torques[{i}]", f"must be within +-torque_max = {tm:g} N m"
                    )
        set_(self, "knots", knots)
        set_(self, "knot_torques", torques)

    @property
    def code(self) -> int:
        """Integer code of the law for the compiled kernels."""
        return LAWS.index(self.law)

    @property
    def prescribes_rate(self) -> bool:
        """True when the hub rate is prescribed and the torque is an output."""
        return self.law == "spin_up"

    def default_omega_0(self) -> float | None:
        """``omega_0`` when the request leaves it out: omega_max (droop), 0 (spin_up)."""
        if self.law == "droop":
            return self.omega_max
        if self.law == "spin_up":
            return 0.0
        return None

    def breakpoints(self) -> list[float]:
        """Times at which the law is discontinuous (the integrator stops there)."""
        if self.law == "droop" and self.off_time is not None:
            return [float(self.off_time)]
        if self.law == "spin_up":
            return [float(self.ramp_time)]  # type: ignore[arg-type]
        if self.law == "table" and self.table_variable == "time":
            # the torque has a kink at each knot: no 5th-order step may straddle one
            assert self.knots is not None
            return [float(k) for k in self.knots if k > 0.0]
        return []

    @property
    def uses_arm_length(self) -> bool:
        """True when the torque depends on the deployed arm length L (``scheduled``, and
        ``table`` on ``arm_length``): a solver that measures L must refresh it."""
        return self.law == "scheduled" or (
            self.law == "table" and self.table_variable == "arm_length"
        )

    def pack(self) -> np.ndarray:
        """The law as a float64 array for the compiled integrator."""
        n_table = len(self.knots) if self.law == "table" and self.knots is not None else 0
        c = np.zeros(C_SIZE + 2 * n_table)
        c[C_LAW] = self.code
        c[C_TORQUE_MAX] = self.torque_max or 0.0
        c[C_OMEGA_MAX] = self.omega_max or 0.0
        c[C_OFF_TIME] = math.inf if self.off_time is None else self.off_time
        c[C_RAMP_TIME] = self.ramp_time or 1.0
        c[C_TORQUE] = self.torque or 0.0
        c[C_UNTIL_FRACTION] = self.until_fraction or 1.0
        if n_table:
            assert self.knot_torques is not None and self.knots is not None
            c[C_TABLE_VARIABLE] = TABLE_ARM_LENGTH if self.table_variable == "arm_length" else 0
            c[C_TABLE_COUNT] = n_table
            c[C_TABLE : C_TABLE + n_table] = self.knots
            c[C_TABLE + n_table : C_TABLE + 2 * n_table] = self.knot_torques
        return c

    def torque_at(
        self, t: float, omega_h: float, switched_off: bool = False, arm_length: float = 0.0
    ) -> float:
        """Torque [N m] of a torque law at time ``t`` and hub rate ``omega_h``.

        ``switched_off`` is the state of the ``scheduled`` law (L has reached its fraction);
        ``arm_length`` [m] is L, for laws scheduled on it. Evaluated by the compiled
        :func:`~spinweb.core.control_kernels.torque_jit`, the definition every solver uses.
        Not defined for ``spin_up`` (the torque there is an output of the dynamics).
        """
        if self.prescribes_rate:
            raise ValueError("spin_up prescribes the hub rate; its torque is an output")
        from .control_kernels import torque_jit

        return float(torque_jit(self.pack(), t, omega_h, arm_length, switched_off))

    def rate_at(self, t: float, omega_0: float = 0.0) -> tuple[float, float]:
        """``spin_up`` only: prescribed (omega_h [rad/s], d omega_h/dt [rad/s^2]) at ``t``.

        The ramp runs linearly from ``omega_0`` (the hub rate at t = 0; 0 by default: from
        rest) to ``omega_max`` (:func:`~spinweb.core.control_kernels.prescribed_rate_jit`).
        """
        from .control_kernels import prescribed_rate_jit

        w, wdot = prescribed_rate_jit(self.pack(), t, omega_0)
        return float(w), float(wdot)

    def as_dict(self) -> dict[str, object]:
        """Inputs as a plain dict (JSON-ready); the table's fields only for ``table``."""
        d: dict[str, object] = {
            "law": self.law,
            "torque_max": self.torque_max,
            "omega_max": self.omega_max,
            "off_time": self.off_time,
            "ramp_time": self.ramp_time,
            "torque": self.torque,
            "until_fraction": self.until_fraction,
        }
        if self.law == "table":
            d["table_variable"] = self.table_variable
            d["knots"] = list(self.knots or ())
            d["knot_torques"] = list(self.knot_torques or ())
        return d


def _values(name: str, values: object, law: str) -> tuple[float, ...]:
    """A sequence of finite floats, each element named ``name[i]`` when it is not."""
    if values is None:
        raise InvalidInput(name, f"is required for the {law!r} law")
    if isinstance(values, str | bytes | Mapping) or not isinstance(values, Iterable):
        raise InvalidInput(name, "must be a list of numbers")
    return tuple(finite(f"{name}[{i}]", v) for i, v in enumerate(values))
