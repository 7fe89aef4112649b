"""Hub control laws (docs/design.md §2), a union discriminated by ``law``.

Each law takes its own parameters only; an unknown ``law`` or a parameter of another law is
an error (422) that names the field. A ``table`` law's rules on its lists are checked here
and named at the element: ``control.knots[3]`` (strictly increasing), ``control.knot_torques``
(as many as the knots), ``control.knot_torques[1]`` (within ``torque_max``).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import ConfigDict, Field, ValidationError, model_validator
from pydantic_core import InitErrorDetails, PydanticCustomError

from spinweb.core.control import MAX_TABLE_KNOTS
from spinweb.core.limits import CONTROL_LIMITS

from .common import PI_10, Number, RequestModel

_L = CONTROL_LIMITS  # the range of each input, the core's (docs/reliability.md)

LAWS = ("none", "droop", "spin_up", "scheduled", "table")


class _ControlBase(RequestModel):
    def to_core(self):  # -> spinweb.core.control.Control
        """The core :class:`~spinweb.core.control.Control` (may raise ``InvalidInput``)."""
        from spinweb.core.control import Control

        return Control(**self.model_dump())


class NoControl(_ControlBase):
    """No torque: a free deployment (M = 0). ``simulation.omega_0`` is required."""

    law: Literal["none"] = Field(description="Control law [-]: 'none'.")

    model_config = ConfigDict(json_schema_extra={"examples": [{"law": "none"}]})


class DroopControl(_ControlBase):
    """Droop law, Eq. 7: M = M_max (1 - omega_h / omega_max), 0 after ``off_time``."""

    law: Literal["droop"] = Field(description="Control law [-]: 'droop'.")
    torque_max: Number = Field(
        **_L["torque_max"].bounds(),
        description=f"Stall torque M_max [N m], {_L['torque_max'].text()}.",
        examples=[126.0],
    )
    omega_max: Number = Field(
        gt=0,
        le=_L["omega_max"].le,
        description=f"No-load hub rate omega_max [rad/s], > 0 and <= {_L['omega_max'].le:g}.",
        examples=[PI_10],
    )
    off_time: Number | None = Field(
        None,
        **_L["off_time"].bounds(),
        description=f"Time after which the torque is 0 [s], {_L['off_time'].text()}; null: never.",
    )

    model_config = ConfigDict(
        json_schema_extra={"examples": [{"law": "droop", "torque_max": 126.0, "omega_max": PI_10}]}
    )


class SpinUpControl(_ControlBase):
    """Prescribed hub rate: linear from 0 to omega_max over ``ramp_time``, then held."""

    law: Literal["spin_up"] = Field(description="Control law [-]: 'spin_up'.")
    omega_max: Number = Field(
        **_L["omega_max"].bounds(),
        description=f"Final hub rate omega_max [rad/s], {_L['omega_max'].text()}.",
        examples=[PI_10],
    )
    ramp_time: Number = Field(
        **_L["ramp_time"].bounds(),
        description=f"Duration of the linear ramp [s], {_L['ramp_time'].text()}.",
        examples=[75.0],
    )

    model_config = ConfigDict(
        json_schema_extra={"examples": [{"law": "spin_up", "omega_max": PI_10, "ramp_time": 75.0}]}
    )


class ScheduledControl(_ControlBase):
    """Constant torque until L first reaches ``until_fraction`` H, then 0 (two-step)."""

    law: Literal["scheduled"] = Field(description="Control law [-]: 'scheduled'.")
    torque: Number = Field(
        **_L["torque"].bounds(),
        description=f"Constant hub torque [N m], {_L['torque'].text()}.",
        examples=[50.0],
    )
    until_fraction: Number = Field(
        **_L["until_fraction"].bounds(),
        description="Fraction of H at which the torque stops [-], in (0, 1].",
        examples=[0.5],
    )

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [{"law": "scheduled", "torque": 50.0, "until_fraction": 0.5}]
        }
    )


TABLE_EXAMPLE: dict[str, Any] = {
    "law": "table",
    "table_variable": "time",
    "knots": [0.0, 10.0, 30.0, 50.0],
    "knot_torques": [100.0, 300.0, 250.0, 0.0],
}


def _element_error(loc: tuple[str | int, ...], kind: str, msg: str, value: Any) -> ValidationError:
    """A validation error at an element of the model (pydantic puts the model's path in
    front of ``loc``)."""
    detail = InitErrorDetails(type=PydanticCustomError(kind, msg), loc=loc, input=value)
    return ValidationError.from_exception_data("TableControl", [detail])


class TableControl(_ControlBase):
    """Tabulated torque: piecewise-linear in time t (an open-loop history) or in the deployed
    arm length L (a gain schedule, still a feedback law) through the knots; before the first
    knot and after the last one the end value is held. The optimiser's answer
    (``POST /api/v1/control/optimize``) has this form in its ``control``."""

    law: Literal["table"] = Field(description="Control law [-]: 'table'.")
    table_variable: Literal["time", "arm_length"] = Field(
        "time",
        description="The abscissa of the knots [-]: 'time' (t [s]) or 'arm_length' (the "
        "deployed arm length L [m]; in the FE model the measured mean arm length).",
    )
    knots: list[Number] = Field(
        min_length=2,
        max_length=MAX_TABLE_KNOTS,
        description=f"Knots [s or m]: 2 to {MAX_TABLE_KNOTS} finite values, >= 0, strictly "
        "increasing.",
        examples=[[0.0, 10.0, 30.0, 50.0]],
    )
    knot_torques: list[Number] = Field(
        min_length=2,
        max_length=MAX_TABLE_KNOTS,
        description="Hub torque at each knot [N m], as many as the knots, finite; linear "
        "between knots, the end values held outside them.",
        examples=[[100.0, 300.0, 250.0, 0.0]],
    )
    torque_max: Number | None = Field(
        None,
        ge=0,
        description="The motor's torque limit [N m], >= 0: every |knot_torques[i]| must be "
        "within it; null: not checked.",
    )

    model_config = ConfigDict(json_schema_extra={"examples": [TABLE_EXAMPLE]})

    @model_validator(mode="after")
    def _table_rules(self) -> TableControl:
        k, m = self.knots, self.knot_torques
        if k[0] < 0.0:
            unit = "s" if self.table_variable == "time" else "m"
            raise _element_error(("knots", 0), "knot_range", f"must be 0 {unit} or greater", k[0])
        for i in range(1, len(k)):
            if not k[i] > k[i - 1]:
                raise _element_error(
                    ("knots", i), "knots_increasing", f"must be greater than knots[{i - 1}]", k[i]
                )
        if len(m) != len(k):
            raise _element_error(
                ("knot_torques",),
                "table_length",
                f"must have as many values as knots ({len(k)})",
                len(m),
            )
        if self.torque_max is not None:
            for i, v in enumerate(m):
                if abs(v) > self.torque_max:
                    raise _element_error(
                        ("knot_torques", i),
                        "torque_limit",
                        f"must be within +-torque_max = {self.torque_max:g} N m",
                        v,
                    )
        return self


ControlSpec = Annotated[
    NoControl | DroopControl | SpinUpControl | ScheduledControl | TableControl,
    Field(
        discriminator="law",
        description="Hub control law [-], one of 'none', 'droop', 'spin_up', 'scheduled', 'table'.",
    ),
]
