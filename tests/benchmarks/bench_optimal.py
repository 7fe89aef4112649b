"""Benchmark: one optimisation of the paper's case with 20 knots, per arm model.

Usage: ``python tests/benchmarks/bench_optimal.py [--quick]``. The case: the paper's system at
pi/10 rad/s and r_h = 6.3 m; least hub energy over [0, 2 t_1] with a 20-knot time table,
under the least droop law's own figures as limits (the sizing search's M_max: its deployment
time t_1, peak torque, peak hub power, and the hub margin omega_max / 20). Timed three ways
in the same run:

* ``optimize`` as shipped: each SLSQP point is one run of the compiled integrator that gives
  the objective and every constraint row, and the Jacobian of all of them takes one run per
  variable (forward differences);
* the same with the finite-difference runs on two threads (``workers=2``);
* the obvious alternative: SLSQP with scipy's own finite differences on the same model
  functions, the objective and the constraints evaluated (and differenced) separately, so each
  needs its own runs.

``--quick``: the "lagrange" model with 10 knots, for ``tests/benchmarks/test_quick.py``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from _common import machine  # noqa: E402

PI_10 = math.pi / 10.0


def paper_case(arm_model: str, knots: int):
    """The optimisation problem of the paper's cell, and the least droop run it beats."""
    from spinweb.core.analytical import simulate
    from spinweb.core.control import Control
    from spinweb.core.optimal import Limits, Problem
    from spinweb.core.sizing import PAPER_FLYWHEEL, Criteria, search_cell
    from spinweb.core.system import paper_system

    system = paper_system(arm_model=arm_model)
    cell = search_cell(system, PI_10, Criteria(), PAPER_FLYWHEEL)
    law = Control("droop", torque_max=cell.torque_max, omega_max=PI_10)
    run = simulate(system, law, 2.0 * cell.t_deployed, samples=4001)
    limits = Limits(
        torque_max=run.summary["torque_peak"],
        power_max=run.summary["power_hub_peak"],
        omega_margin=PI_10 / 20.0,
        t_deployed_max=cell.t_deployed,
    )
    return Problem(system=system, limits=limits, omega_0=PI_10, knots=knots), run


def scipy_differences(problem) -> tuple[float, int, int, float]:
    """SLSQP with scipy's own '2-point' differences on the same model functions, the objective
    and the constraints each run on their own: (wall [s], runs, iterations, objective)."""
    from scipy.optimize import Bounds, minimize

    from spinweb.core.optimal import _Model, _start  # the same model, without the sharing

    t0 = time.perf_counter()
    model = _Model(problem)
    x0 = _start(model)
    res = minimize(
        lambda x: model.run(x)[0] / model.f_scale,
        x0,
        bounds=Bounds(np.asarray(model.lo), np.asarray(model.hi)),
        constraints=[{"type": "ineq", "fun": lambda x: model.run(x)[1]}],
        method="SLSQP",
        options={"maxiter": problem.max_iterations, "ftol": problem.tolerance},
    )
    wall = time.perf_counter() - t0
    return wall, model.runs, int(res.nit), float(model.run(res.x)[0])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="lagrange only, 10 knots")
    args = ap.parse_args()

    from dataclasses import replace

    from spinweb.core.optimal import optimize

    knots = 10 if args.quick else 20
    models = ["lagrange"] if args.quick else ["lagrange", "paper"]
    rows = []
    notes = []
    for arm_model in models:
        problem, droop = paper_case(arm_model, knots)
        optimize(replace(problem, max_iterations=1))  # load the kernels from numba's cache
        t0, c0 = time.perf_counter(), time.process_time()
        res = optimize(problem)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        t0 = time.perf_counter()
        res2 = optimize(replace(problem, workers=2))
        wall2 = time.perf_counter() - t0
        head = f'"{arm_model}", {knots} knots'
        rows.append(
            f"| {head}: `optimize` ({res.iterations} iterations, {res.model_runs} model runs) "
            f"| {wall:.2f} s (CPU {cpu:.2f} s: {1e3 * cpu / res.model_runs:.1f} ms a run) |"
        )
        rows.append(f"| {head}: the same, differences on 2 threads | {wall2:.2f} s |")
        w_sp, runs_sp, nit_sp, f_sp = scipy_differences(problem)
        rows.append(
            f"| {head}: SLSQP with scipy's differences ({nit_sp} iterations, {runs_sp} model "
            f"runs) | {w_sp:.2f} s |"
        )
        rows.append(f"| {head}: model runs, scipy's / shared | {runs_sp / res.model_runs:.1f}x |")
        notes.append(
            f'"{arm_model}": {res.message} E_h = {res.fun:.2f} J ({res2.fun:.2f} J on 2 threads, '
            f"{f_sp:.2f} J with scipy's differences) against {droop.summary['energy_hub']:.2f} J "
            f"for the least droop law"
        )
    print(f"machine: {machine()}")
    print()
    print("| what | wall time |")
    print("| --- | --- |")
    for r in rows:
        print(r)
    print()
    for n in notes:
        print(n)


if __name__ == "__main__":
    main()
