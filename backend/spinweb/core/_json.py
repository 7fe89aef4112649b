"""JSON-ready values from numpy results: finite floats, ``None`` for NaN and infinities."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def json_scalar(v: Any) -> Any:
    """``v`` with numpy scalars as Python ones, non-finite floats as ``None``, and dicts,
    lists and tuples cleaned item by item."""
    if isinstance(v, bool | np.bool_):
        return bool(v)
    if isinstance(v, int | np.integer):
        return int(v)
    if isinstance(v, float | np.floating):
        return float(v) if math.isfinite(float(v)) else None
    if isinstance(v, dict):
        return {k: json_scalar(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [json_scalar(x) for x in v]
    return v


def json_list(a: Any) -> list[float | None]:
    """A 1-D array as a list of floats, non-finite values as ``None``."""
    arr = np.asarray(a, dtype=float)
    ok = np.isfinite(arr)
    return [float(x) if g else None for x, g in zip(arr.tolist(), ok.tolist(), strict=True)]
