"""Shared helpers of the FE tests."""

from __future__ import annotations

import math
from typing import Any

PI_10 = math.pi / 10.0


def paper_system(**over: Any) -> dict[str, Any]:
    """The paper's system as a request dict (S = 100 m, r_h = 6.3 m, m_w = 122 kg)."""
    d: dict[str, Any] = {
        "hub_mass": 100.0,
        "hub_radius": 6.3,
        "web_side": 100.0,
        "web_mass": 122.0,
        "corner_mass": 1.0,
        "arms": 4,
    }
    d.update(over)
    return d


DROOP = {"law": "droop", "torque_max": 126.0, "omega_max": PI_10}
