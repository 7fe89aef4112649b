"""Compile (or load) every numba kernel once: ``python -m spinweb.jobs.warm``.

The container image runs it at build time so that its ``NUMBA_CACHE_DIR`` holds the
compiled kernels (a worker's first job does not pay the compile time); the job tests run it
before they start their workers. It runs a tiny analytical simulation, a tiny FE run and a
one-cell sizing search; a few seconds from a warm cache, a minute or so from a cold one.
"""

from __future__ import annotations

import math
import os
import sys
import time


def warm() -> dict[str, float]:
    """Run the three tiny problems; seconds each."""
    from spinweb.core import fe
    from spinweb.core.analytical import simulate
    from spinweb.core.control import Control
    from spinweb.core.sizing import torque_power_search
    from spinweb.core.system import paper_system
    from spinweb.schemas.jobs import FE_JOB_EXAMPLE

    times: dict[str, float] = {}
    system = paper_system()
    t0 = time.perf_counter()
    simulate(system, Control("droop", torque_max=126, omega_max=math.pi / 10), 5.0, samples=11)
    times["analytical"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    torque_power_search(system, [math.pi / 10], [6.3], workers=1)
    times["sizing"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    small = FE_JOB_EXAMPLE["params"]  # the API's small FE example, cut to 0.5 s
    fe.run({**small, "simulation": {"t_end": 0.5, "samples": 6}, "snapshots": 2})
    times["fe"] = time.perf_counter() - t0
    return times


def main() -> int:
    times = warm()
    where = os.environ.get("NUMBA_CACHE_DIR", "(numba's default, beside the sources)")
    parts = ", ".join(f"{k} {v:.1f} s" for k, v in times.items())
    print(f"numba kernels ready in {where}: {parts}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
