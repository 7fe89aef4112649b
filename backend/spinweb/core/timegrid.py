"""The uniform output grid of every time series (analytical and FE)."""

from __future__ import annotations

import numpy as np


def output_grid(t_end: float, samples: int) -> np.ndarray:
    """``t_k = t_end k / (samples - 1)`` [s], k = 0 .. samples - 1: each value is the double
    nearest to the decimal one (``np.linspace`` adds ``k`` steps and writes
    0.8999999999999999 for 0.9 s)."""
    return t_end * np.arange(samples, dtype=float) / (samples - 1)
