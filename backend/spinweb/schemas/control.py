"""Hub control laws (docs/design.md §2), a union discriminated by ``law``.

Each law takes its own parameters only; an unknown ``law`` or a parameter of another law is
an error (422) that names the field.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import ConfigDict, Field

from .common import PI_10, Number, RequestModel

LAWS = ("none", "droop", "spin_up", "scheduled")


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
        ge=0, description="Stall torque M_max [N m], >= 0.", examples=[126.0]
    )
    omega_max: Number = Field(
        gt=0, description="No-load hub rate omega_max [rad/s], > 0.", examples=[PI_10]
    )
    off_time: Number | None = Field(
        None, ge=0, description="Time after which the torque is 0 [s], >= 0; null: never."
    )

    model_config = ConfigDict(
        json_schema_extra={"examples": [{"law": "droop", "torque_max": 126.0, "omega_max": PI_10}]}
    )


class SpinUpControl(_ControlBase):
    """Prescribed hub rate: linear from 0 to omega_max over ``ramp_time``, then held."""

    law: Literal["spin_up"] = Field(description="Control law [-]: 'spin_up'.")
    omega_max: Number = Field(
        ge=0, description="Final hub rate omega_max [rad/s], >= 0.", examples=[PI_10]
    )
    ramp_time: Number = Field(
        gt=0, description="Duration of the linear ramp [s], > 0.", examples=[75.0]
    )

    model_config = ConfigDict(
        json_schema_extra={"examples": [{"law": "spin_up", "omega_max": PI_10, "ramp_time": 75.0}]}
    )


class ScheduledControl(_ControlBase):
    """Constant torque until L first reaches ``until_fraction`` H, then 0 (two-step)."""

    law: Literal["scheduled"] = Field(description="Control law [-]: 'scheduled'.")
    torque: Number = Field(description="Constant hub torque [N m].", examples=[50.0])
    until_fraction: Number = Field(
        gt=0,
        le=1,
        description="Fraction of H at which the torque stops [-], in (0, 1].",
        examples=[0.5],
    )

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [{"law": "scheduled", "torque": 50.0, "until_fraction": 0.5}]
        }
    )


ControlSpec = Annotated[
    NoControl | DroopControl | SpinUpControl | ScheduledControl,
    Field(
        discriminator="law",
        description="Hub control law [-], one of 'none', 'droop', 'spin_up', 'scheduled'.",
    ),
]
