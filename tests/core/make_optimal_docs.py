"""Print the numbers quoted in docs/optimal.md.

    .venv/bin/python tests/core/make_optimal_docs.py

For each arm model ("paper", "lagrange"), on the paper's system at pi/10 rad/s and
r_h = 6.3 m: the paper's 126 N m droop run, the sizing search's least droop law and the
optimal tables under the least droop law's limits, over [0, 2 t_1]; the refinement of the
table; the least time with a torque bound. A few minutes on the 2-core machine.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from spinweb.core.analytical import simulate
from spinweb.core.control import Control
from spinweb.core.optimal import Limits, Problem, optimize
from spinweb.core.sizing import PAPER_FLYWHEEL, Criteria, search_cell
from spinweb.core.system import paper_system

PI_10 = math.pi / 10.0
MARGIN = PI_10 / 20.0
J_F = PAPER_FLYWHEEL.inertia


def figures(run) -> dict:
    s = run.summary
    return {
        "t_deployed": s["t_deployed"],
        "torque_peak": s["torque_peak"],
        "power_hub_peak": s["power_hub_peak"],
        "energy_hub": s["energy_hub"],
        "energy_motor": float(run.series["energy_motor"][-1]),
        "omega_hub_min": s["omega_hub_min"],
    }


def droop_run(system, M: float, horizon: float):
    law = Control("droop", torque_max=M, omega_max=PI_10)
    return simulate(system, law, horizon, samples=4001, flywheel_inertia=J_F)


def row(name: str, f: dict, runs: str = "") -> str:
    td = "not deployed" if f["t_deployed"] is None else f"{f['t_deployed']:.2f}"
    return (
        f"| {name} | {td} | {f['torque_peak']:.1f} | {f['power_hub_peak']:.2f} | "
        f"{f['energy_hub']:.1f} | {f['energy_motor'] / 1e6:.2f} | {f['omega_hub_min']:+.4f} "
        f"| {runs} |"
    )


def main() -> None:
    for arm_model in ("paper", "lagrange"):
        system = paper_system(arm_model=arm_model)
        cell = search_cell(system, PI_10, Criteria(), PAPER_FLYWHEEL)
        t1 = cell.t_deployed
        horizon = 2.0 * t1

        least = droop_run(system, cell.torque_max, horizon)
        lim = Limits(
            torque_max=least.summary["torque_peak"],
            power_max=least.summary["power_hub_peak"],
            omega_margin=MARGIN,
            t_deployed_max=t1,
        )
        base = Problem(system=system, limits=lim, omega_0=PI_10, flywheel_inertia=J_F)
        print(f'## "{arm_model}": least droop M_max = {cell.torque_max:.2f} N m, t_1 = {t1:.2f} s')
        print(
            f"limits: |M| <= {lim.torque_max:.2f} N m, |M omega_h| <= {lim.power_max:.3f} W, "
            f"omega_h >= {MARGIN:.5f} rad/s, L >= 0.95 H by {t1:.2f} s and after; "
            f"horizon {horizon:.2f} s"
        )
        print()
        print("| law | t_deployed [s] | peak M [N m] | peak P_h [W] | E_h [J] | E_m [MJ] "
              "| min omega_h [rad/s] | iterations / model runs |")  # fmt: skip
        print("| --- | --- | --- | --- | --- | --- | --- | --- |")
        print(row("droop 126 N m (the paper's run)", figures(droop_run(system, 126.0, horizon))))
        print(row(f"least droop, {cell.torque_max:.2f} N m (sizing)", figures(least)))
        cases = [
            ("optimal E_h, time table, 20 knots", base),
            ("optimal E_h, time table, 40 knots", replace(base, knots=40)),
            ("optimal E_h, L table, 20 knots", replace(base, table_variable="arm_length")),
            ("optimal peak P_h, time table, 20 knots", replace(base, objective="power_peak")),
            ("optimal E_m, time table, 20 knots", replace(base, objective="energy_motor")),
        ]
        for name, problem in cases:
            res = optimize(problem)
            tag = "" if res.success else f" ({res.binding_constraint or 'stopped'})"
            print(row(name + tag, figures(res.analytical), f"{res.iterations} / {res.model_runs}"))
            if name.endswith("20 knots") and "time table" in name and "E_h" in name:
                print(
                    "|   its table | "
                    + ", ".join(
                        f"{k:.1f} s: {m:.0f}"
                        for k, m in zip(res.table["knots"], res.table["torque"], strict=True)
                    )
                    + " | | | | | | |"
                )
        print()
        print("refinement (least E_h, graded time knots):")
        prev = None
        for knots in (10, 20, 40, 80):
            res = optimize(replace(base, knots=knots, workers=2))
            change = "" if prev is None else f", {100 * (res.fun - prev) / prev:+.2f} %"
            print(
                f"  K = {knots}: E_h = {res.fun:.2f} J{change} ({res.iterations} iterations, "
                f"{res.model_runs} runs, {res.message[:40]})"
            )
            prev = res.fun
        print()
        bound = 60.0
        tp = Problem(
            system=system,
            limits=Limits(torque_max=bound, hold_deployed=False),
            omega_0=PI_10,
            objective="time",
            knots=20,
            knot_spacing="uniform",
            horizon=1.0,
        )
        res = optimize(tp)
        M = np.array(res.table["torque"])
        held = {}
        for m in (bound, -bound):
            law = Control("table", knots=[0.0, 1.0], knot_torques=[m, m])
            held[m] = simulate(system, law, 300.0, PI_10, samples=301).summary["t_deployed"]
        print(
            f"least time, |M| <= {bound:g} N m: T = {res.fun:.2f} s ({res.iterations} iterations, "
            f"{res.model_runs} runs); +{bound:g} held: {held[bound]:.2f} s, -{bound:g} held: "
            f"{held[-bound]:.2f} s"
        )
        print("  knots:", ", ".join(f"{k:.2f}" for k in res.table["knots"]))
        print("  torque:", ", ".join(f"{m:.1f}" for m in M))
        print()


if __name__ == "__main__":
    main()
