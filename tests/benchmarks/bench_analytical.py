"""Benchmark: one paper deployment (Fig. 10, 300 s, 1001 samples) with the compiled model vs
scipy, and where its time goes.

Usage: ``python tests/benchmarks/bench_analytical.py [--quick] [--also SRC]``. Prints a
Markdown table for docs/benchmarks.md. The scipy run integrates the same equations (the
independent implementation in tests/reference) with ``solve_ivp`` RK45 at the same rtol.

The whole ``simulate()`` call a user makes is timed (inputs checked, the kernel, the result
built), and its parts: the compiled integrator alone with the 1001-sample grid and with one
sample (the difference is the sampling), and the Python around it. ``--also SRC`` times the
same ``simulate()`` of another source tree's package (``SRC/backend``, e.g. a checkout of an
earlier commit) in a child process, in turns with this one, so that both see the same load.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # tests/ for reference.scipy_model
sys.path.insert(0, str(HERE))

from _common import best_of, machine  # noqa: E402

CASE = """
import math
from spinweb.core.analytical import simulate
from spinweb.core.control import Control
from spinweb.core.system import paper_system
system = paper_system(arm_model="paper")
ctl = Control("droop", torque_max=126.0, omega_max=math.pi / 10)
"""

FIRST_CALL = (
    """
import time
t0 = time.perf_counter()
"""
    + CASE
    + """
t1 = time.perf_counter()
simulate(system, ctl, t_end=300.0)
t2 = time.perf_counter()
print(f"{t1 - t0:.3f} {t2 - t1:.3f}")
"""
)

# a child that answers each line "N T_END" with the least wall time of N simulate() calls
TIMER = (
    CASE
    + """
import sys, time
simulate(system, ctl, t_end=300.0)
print("ready", flush=True)
for line in sys.stdin:
    n, t_end = line.split()
    best = float("inf")
    for _ in range(int(n)):
        t0 = time.perf_counter()
        simulate(system, ctl, t_end=float(t_end), samples=1001, rtol=1e-9)
        best = min(best, time.perf_counter() - t0)
    print(best, flush=True)
"""
)


def first_call(cache_dir: str, src: str | None = None) -> tuple[float, float]:
    """(import, first simulate) wall times in a fresh process with this numba cache dir."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    if src is not None:
        env["PYTHONPATH"] = str(Path(src) / "backend")
    out = subprocess.run(
        [sys.executable, "-c", FIRST_CALL], capture_output=True, text=True, env=env, check=True
    )
    a, b = out.stdout.split()
    return float(a), float(b)


class OtherTree:
    """A child process timing ``simulate()`` of another source tree's package."""

    def __init__(self, src: str) -> None:
        env = dict(os.environ, PYTHONPATH=str(Path(src) / "backend"))
        self.proc = subprocess.Popen(
            [sys.executable, "-c", TIMER],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env=env,
        )
        assert self.proc.stdout is not None
        if self.proc.stdout.readline().strip() != "ready":
            raise RuntimeError(f"the timer of {src} did not start")

    def best(self, n: int, t_end: float) -> float:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(f"{n} {t_end}\n")
        self.proc.stdin.flush()
        return float(self.proc.stdout.readline())

    def close(self) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.close()
        self.proc.wait(timeout=60)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer repeats, shorter scipy run")
    ap.add_argument("--also", metavar="SRC", help="time this source tree's simulate() too")
    args = ap.parse_args()

    import numpy as np

    from reference.scipy_model import simulate_reference
    from spinweb.core.analytical import kernels as K
    from spinweb.core.analytical import simulate
    from spinweb.core.analytical.simulate import (
        NOT_JUDGED,
        build_result,
        initial_state,
        pack_system,
        run_kernel,
        tolerance_scales,
    )
    from spinweb.core.control import Control
    from spinweb.core.system import paper_system
    from spinweb.core.timegrid import output_grid

    W = math.pi / 10
    t_end = 60.0 if args.quick else 300.0
    samples = 1001
    system = paper_system(arm_model="paper")  # Fig. 10 as the paper computed it
    ctl = Control("droop", torque_max=126.0, omega_max=W)
    rtol = 1e-9

    with tempfile.TemporaryDirectory() as cold:
        imp_cold, first_cold = first_call(cold)  # compiles and writes the cache
        imp_warm, first_warm = first_call(cold)  # loads the cache
    also_cold = None
    if args.also and not args.quick:
        with tempfile.TemporaryDirectory() as cold:
            also_cold = first_call(cold, args.also)

    def run() -> object:
        return simulate(system, ctl, t_end=t_end, samples=samples, rtol=rtol)

    res = run()  # warm up this process
    # the kernel alone, on the grid and with one sample (the parts of simulate())
    L0 = 0.01 * system.H
    P = pack_system(system, W, L0)
    C = ctl.pack()
    y0, mode0, s0 = initial_state(system, W, L0)
    atol = tolerance_scales(system, ctl, W, rtol)
    breaks = np.empty(0)
    grid = output_grid(t_end, samples)
    out = np.full((samples, K.NOUT), np.nan)
    one = np.zeros(1)
    out1 = np.full((1, K.NOUT), np.nan)
    info = np.zeros(K.I_SIZE)

    def kernel(g: np.ndarray = grid, o: np.ndarray = out) -> int:
        return run_kernel(
            y0, mode0, s0, P, C, NOT_JUDGED, t_end, g, breaks, rtol, atol, 10**7, o, info
        )

    n = kernel()

    def build() -> object:
        return build_result(system, ctl, W, L0, t_end, out[:n], info, None)

    rounds = 2 if args.quick else 8
    per_round = 5 if args.quick else 25
    other = OtherTree(args.also) if args.also else None
    t_sim = t_kern = t_kern1 = t_build = t_other = math.inf
    try:
        for _ in range(rounds):  # in turns, so that every figure sees the same load
            t_sim = min(t_sim, best_of(run, per_round))
            t_kern = min(t_kern, best_of(kernel, per_round))
            t_kern1 = min(t_kern1, best_of(lambda: kernel(one, out1), per_round))
            t_build = min(t_build, best_of(build, per_round))
            if other is not None:
                t_other = min(t_other, other.best(per_round, t_end))
    finally:
        if other is not None:
            other.close()
    scipy_runs = 1 if args.quick else 3

    def reference() -> object:
        return simulate_reference(
            system, ctl, t_end=t_end, omega_0=W, rtol=rtol, atol=1e-12, method="RK45"
        )

    t_scipy = best_of(reference, scipy_runs)
    steps = res.summary["steps"]  # type: ignore[attr-defined]
    load = os.getloadavg()

    print(f"machine: {machine()}")
    print(f"load average (1, 5, 15 min) at the end: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    print(
        f"case: Fig. 10 droop 126 N m, pi/10 rad/s, paper arm model, t_end = {t_end:g} s, "
        f"rtol = {rtol:g}, {samples} samples, {steps} accepted steps, "
        f"{res.summary['function_evaluations']} evaluations"  # type: ignore[attr-defined]
    )
    print()
    print("| what | wall time |")
    print("| --- | --- |")
    print(f"| `simulate()`, the whole call, best of {rounds * per_round} | {t_sim * 1e3:.3f} ms |")
    print(
        f"| of it: the compiled integrator, {samples} samples | {t_kern * 1e3:.3f} ms "
        f"({t_kern / steps * 1e9:.0f} ns per step) |"
    )
    print(f"| of it: the compiled integrator, 1 sample | {t_kern1 * 1e3:.3f} ms |")
    print(
        f"| of it: sampling {samples - 1} rows (the difference) | "
        f"{(t_kern - t_kern1) * 1e3:.3f} ms |"
    )
    print(f"| of it: the result built (`build_result`) | {t_build * 1e3:.3f} ms |")
    print(
        f"| of it: the rest in Python (inputs, packing, the call) | "
        f"{(t_sim - t_kern - t_build) * 1e3:.3f} ms |"
    )
    print(
        f"| scipy `solve_ivp` RK45, same equations and rtol, best of {scipy_runs} | "
        f"{t_scipy * 1e3:.0f} ms |"
    )
    print(f"| ratio scipy / `simulate()` | {t_scipy / t_sim:.0f}x |")
    if other is not None:
        print(f"| `simulate()` of {args.also}, in turns with this tree | {t_other * 1e3:.3f} ms |")
        print(f"| ratio scipy / `simulate()` of {args.also} | {t_scipy / t_other:.0f}x |")
    print(
        f"| first call, empty numba cache (compile) | {first_cold:.2f} s "
        f"(+ {imp_cold:.2f} s import) |"
    )
    if also_cold is not None:
        print(
            f"| first call of {args.also}, empty numba cache | {also_cold[1]:.2f} s "
            f"(+ {also_cold[0]:.2f} s import) |"
        )
    print(f"| first call, warm numba cache | {first_warm:.3f} s (+ {imp_warm:.2f} s import) |")


if __name__ == "__main__":
    main()
