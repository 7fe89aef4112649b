"""Benchmark: the Fig. 14 search on an 8 x 8 grid, and one cell against a scipy bisection.

Usage: ``python tests/benchmarks/bench_sizing.py [--quick]``. The grid is omega_max from
0.05 to 1 rad/s (geometric) by r_h from 1 to 8 m on the paper's other data, tolerance 1e-3.
The scipy comparison bisects one cell (pi/10 rad/s, 6.3 m) with the same bracketing and
criteria, each run integrated by ``solve_ivp`` RK45 on the independent equations of
tests/reference and judged from a dense output grid.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from _common import machine  # noqa: E402


def scipy_judge(system, omega_max, torque_max, t_max, n_eval=20001):
    """The verdict of the success criteria (docs/sizing.md) from a fine-sampled solve_ivp run."""
    from reference.scipy_model import simulate_reference

    ctl = {"law": "droop", "torque_max": torque_max, "omega_max": omega_max}
    H = system.H
    t = np.linspace(0.0, t_max, n_eval)
    r = simulate_reference(
        system, ctl, t_end=t_max, omega_0=omega_max, t_eval=t, rtol=1e-9, atol=1e-12, method="RK45"
    )
    L, w = r["arm_length"], r["omega_hub"]
    slow = np.abs(w) <= omega_max / 20
    dep = L >= 0.95 * H
    if not dep.any():
        return False
    t1 = t[np.argmax(dep)]
    judged = t <= 2 * t1
    if slow[judged].any():
        return False
    after = (t > t1) & judged
    return bool(np.all(L[after] > 0.95 * H))


def scipy_bisection(system, omega_max, tol=1e-3):
    """Least successful M_max by the same bracketing/bisection as core.sizing, in Python."""
    J0 = system.inertia_stowed()
    M = 0.1 * J0 * omega_max**2
    t_max = 4.0 * system.H / (system.hub_radius * omega_max)  # generous for this cell
    runs = 0
    lo, hi = 0.0, None
    while hi is None:
        runs += 1
        if scipy_judge(system, omega_max, M, t_max):
            hi = M
        else:
            lo, M = M, 2 * M
    while lo == 0.0:
        runs += 1
        M = hi / 2
        if scipy_judge(system, omega_max, M, t_max):
            hi = M
        else:
            lo = M
    while hi - lo > tol * hi:
        runs += 1
        mid = 0.5 * (lo + hi)
        if scipy_judge(system, omega_max, mid, t_max):
            hi = mid
        else:
            lo = mid
    return hi, runs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="a 3 x 3 grid, no scipy bisection")
    args = ap.parse_args()

    from spinweb.core.sizing import PAPER_FLYWHEEL, Criteria, search_cell, torque_power_search
    from spinweb.core.system import paper_system

    n = 3 if args.quick else 8
    ws = np.geomspace(0.05, 1.0, n)
    rs = np.linspace(1.0, 8.0, n)
    system = paper_system(arm_model="paper")  # Fig. 14 as the paper computed it
    search_cell(system, 0.3, Criteria(), PAPER_FLYWHEEL)  # compile / load the cache
    t0 = time.perf_counter()
    res = torque_power_search(system, ws, rs, tolerance=1e-3)
    t_grid = time.perf_counter() - t0
    t0 = time.perf_counter()
    torque_power_search(system, ws, rs, tolerance=1e-3, workers=1)
    t_grid1 = time.perf_counter() - t0
    runs = sum(c.runs for c in res.cells)
    cell_sys = paper_system(hub_radius=6.3, arm_model="paper")
    t0 = time.perf_counter()
    cell = search_cell(cell_sys, math.pi / 10, Criteria(), PAPER_FLYWHEEL)
    t_cell = time.perf_counter() - t0

    print(f"machine: {machine()}")
    print()
    print("| what | wall time |")
    print("| --- | --- |")
    print(f"| {n} x {n} grid, tolerance 1e-3, all cores ({runs} judged runs) | {t_grid:.2f} s |")
    print(f"| {n} x {n} grid, one thread | {t_grid1:.2f} s |")
    print(f"| one cell (pi/10 rad/s, 6.3 m), compiled, {cell.runs} runs | {t_cell * 1e3:.1f} ms |")
    if not args.quick:
        t0 = time.perf_counter()
        M_sp, runs_sp = scipy_bisection(cell_sys, math.pi / 10)
        t_sp = time.perf_counter() - t0
        print(f"| the same cell, scipy `solve_ivp` bisection, {runs_sp} runs | {t_sp:.1f} s |")
        print(f"| ratio (one cell) | {t_sp / t_cell:.0f}x |")
        print()
        print(
            f"M_max: compiled {cell.torque_max:.4f} N m, scipy {M_sp:.4f} N m "
            f"(agree to {abs(M_sp / cell.torque_max - 1):.1e})"
        )
    print(
        f"cells not monotone: {sum(not c.monotone for c in res.cells)}, "
        f"not found: {sum(not c.found for c in res.cells)}"
    )


if __name__ == "__main__":
    main()
