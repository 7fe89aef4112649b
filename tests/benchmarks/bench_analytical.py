"""Benchmark: one paper deployment (Fig. 10, 300 s) with the compiled model vs scipy.

Usage: ``python tests/benchmarks/bench_analytical.py [--quick]``. Prints a Markdown table
for docs/benchmarks.md. The scipy run integrates the same equations (the independent
implementation in tests/reference) with ``solve_ivp`` RK45 at the same rtol.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # tests/ for reference.scipy_model
sys.path.insert(0, str(HERE))

from _common import best_of, machine  # noqa: E402

FIRST_CALL = """
import time, math
t0 = time.perf_counter()
from spinweb.core.analytical import simulate
from spinweb.core.control import Control
from spinweb.core.system import paper_system
t1 = time.perf_counter()
ctl = Control("droop", torque_max=126.0, omega_max=math.pi / 10)
simulate(paper_system(arm_model="paper"), ctl, t_end=300.0)
t2 = time.perf_counter()
print(f"{t1 - t0:.3f} {t2 - t1:.3f}")
"""


def first_call(cache_dir: str) -> tuple[float, float]:
    """(import, first simulate) wall times in a fresh process with this numba cache dir."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run(
        [sys.executable, "-c", FIRST_CALL], capture_output=True, text=True, env=env, check=True
    )
    a, b = out.stdout.split()
    return float(a), float(b)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer repeats, shorter scipy run")
    args = ap.parse_args()

    from reference.scipy_model import simulate_reference
    from spinweb.core.analytical import simulate
    from spinweb.core.control import Control
    from spinweb.core.system import paper_system

    W = math.pi / 10
    t_end = 60.0 if args.quick else 300.0
    system = paper_system(arm_model="paper")  # Fig. 10 as the paper computed it
    ctl = Control("droop", torque_max=126.0, omega_max=W)
    rtol = 1e-9

    with tempfile.TemporaryDirectory() as cold:
        imp_cold, first_cold = first_call(cold)  # compiles and writes the cache
        imp_warm, first_warm = first_call(cold)  # loads the cache
    simulate(system, ctl, t_end=t_end, rtol=rtol)  # warm up this process
    repeat = 3 if args.quick else 20
    t_numba = best_of(lambda: simulate(system, ctl, t_end=t_end, rtol=rtol), repeat)
    res = simulate(system, ctl, t_end=t_end, rtol=rtol)
    t0 = time.perf_counter()
    simulate_reference(system, ctl, t_end=t_end, omega_0=W, rtol=rtol, atol=1e-12, method="RK45")
    t_scipy = time.perf_counter() - t0

    print(f"machine: {machine()}")
    print(
        f"case: Fig. 10 droop 126 N m, pi/10 rad/s, paper arm model, t_end = {t_end:g} s, "
        f"rtol = {rtol:g}, {res.summary['steps']} accepted steps"
    )
    print()
    print("| what | wall time |")
    print("| --- | --- |")
    print(f"| spinweb (compiled DOPRI5), best of {repeat} | {t_numba * 1e3:.2f} ms |")
    print(f"| scipy `solve_ivp` RK45, same equations and rtol | {t_scipy * 1e3:.0f} ms |")
    print(f"| ratio | {t_scipy / t_numba:.0f}x |")
    print(
        f"| first call, empty numba cache (compile) | {first_cold:.2f} s "
        f"(+ {imp_cold:.2f} s import) |"
    )
    print(f"| first call, warm numba cache | {first_warm:.3f} s (+ {imp_warm:.2f} s import) |")


if __name__ == "__main__":
    main()
