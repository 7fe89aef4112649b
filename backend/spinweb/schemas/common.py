"""Shared pieces of the request and response models: base configs, number types, limits."""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

from spinweb.core.analytical import MAX_SAMPLES, MAX_T_END
from spinweb.core.result import Status

# MAX_SAMPLES, MAX_T_END: the hard limits of a simulation request (the settings can only
# tighten them), owned by the numeric core.
ResultStatus = Literal[tuple(s.value for s in Status)]  # type: ignore[valid-type]
"""The ``status`` of every result (:class:`spinweb.core.result.Status`)."""

__all__ = [
    "MAX_SAMPLES",
    "MAX_T_END",
    "PI_10",
    "Integer",
    "Number",
    "RequestModel",
    "ResultModel",
    "ResultStatus",
]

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
