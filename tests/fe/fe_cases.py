"""Shared helpers of the FE tests."""

from __future__ import annotations

import math
from typing import Any

from spinweb.core.system import paper_system as core_paper_system

PI_10 = math.pi / 10.0


def paper_system(**over: Any) -> dict[str, Any]:
    """The paper's system (:func:`spinweb.core.system.paper_system`) as a request dict, with
    ``over`` applied unvalidated (so a test can send a bad value to the FE checks)."""
    return {**core_paper_system().as_dict(), **over}


DROOP = {"law": "droop", "torque_max": 126.0, "omega_max": PI_10}
