"""Shared pieces of the request and response models: base configs, number types, limits."""

from __future__ import annotations

import math
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

try:  # the numeric core owns the limits; these fallbacks equal its values
    from spinweb.core.analytical import MAX_SAMPLES, MAX_T_END
except ImportError:  # pragma: no cover - only while core.analytical is not there
    MAX_SAMPLES = 100_001
    MAX_T_END = 1.0e6

#: Hard limits of a simulation request (the settings can only tighten them).
MAX_SAMPLES = int(MAX_SAMPLES)
MAX_T_END = float(MAX_T_END)

#: Paper's example rate, pi/10 rad/s (3 rpm).
PI_10 = math.pi / 10.0

# A JSON number: strict (no strings, no booleans), finite (allow_inf_nan=False on the models).
Number = Annotated[float, Field(strict=True)]
Integer = Annotated[int, Field(strict=True)]


class RequestModel(BaseModel):
    """Base of every request body: unknown fields and non-finite numbers are errors (422)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class ResultModel(BaseModel):
    """Base of every response body; the core may add fields, they are passed through."""

    model_config = ConfigDict(extra="allow")
