"""Regenerate the numbers of the worked example in docs/dispersion.md.

    .venv/bin/python tests/core/make_dispersion_docs.py

Runs the paper's droop case with tolerances on m_h, J_h, M_max and omega_0 for both arm
models (Monte Carlo, Latin hypercube, and a Saltelli design for Sobol' indices) and prints
the tables quoted in the docs, with wall times (1 and 2 threads, same run).
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "backend"))

from spinweb.core.dispersion import Study, run_study  # noqa: E402
from spinweb.core.sizing import PAPER_FLYWHEEL, Criteria, search_cell  # noqa: E402
from spinweb.core.system import paper_system  # noqa: E402

PI_10 = math.pi / 10.0
NOMINAL = {"paper": 66.0, "lagrange": 450.0}  # about 8 % and 9 % above the least M_max


def study(arm_model: str, sampling: str, members: int) -> dict:
    m_h, J_h, M = 100.0, 0.5 * 100.0 * 6.3**2, NOMINAL[arm_model]
    return {
        "kind": "analytical",
        "base": {
            "system": {
                "hub_mass": m_h,
                "hub_radius": 6.3,
                "hub_inertia": J_h,
                "web_side": 100.0,
                "web_mass": 122.0,
                "corner_mass": 1.0,
                "arms": 4,
                "arm_model": arm_model,
            },
            "control": {"law": "droop", "torque_max": M, "omega_max": PI_10},
            "simulation": {"t_end": 300.0},
        },
        "dispersed": [
            {
                "path": "system.hub_mass",
                "distribution": "truncated_normal",
                "mean": m_h,
                "std": 0.03 * m_h,
                "lower": 0.5 * m_h,
            },
            {
                "path": "system.hub_inertia",
                "distribution": "truncated_normal",
                "mean": J_h,
                "std": 0.05 * J_h,
                "lower": 0.5 * J_h,
            },
            {
                "path": "control.torque_max",
                "distribution": "truncated_normal",
                "mean": M,
                "std": 0.05 * M,
                "lower": 0.0,
            },
            {
                "path": "simulation.omega_0",
                "distribution": "uniform",
                "lower": 0.98 * PI_10,
                "upper": 1.02 * PI_10,
            },
        ],
        "members": members,
        "seed": 1,
        "sampling": sampling,
    }


def fmt(v, digits=4):
    return "-" if v is None else f"{v:.{digits}g}"


def main() -> None:
    for arm_model in ("paper", "lagrange"):
        c = search_cell(paper_system(arm_model=arm_model), PI_10, Criteria(), PAPER_FLYWHEEL)
        print(
            f"\n## arm model {arm_model}: least M_max {c.torque_max:.4g} N m, "
            f"nominal {NOMINAL[arm_model]} N m"
        )
        for sampling, n in (("mc", 1000), ("lhs", 1000), ("saltelli", 256 * 6)):
            st = Study.from_dict(study(arm_model, sampling, n))
            t0 = time.perf_counter()
            r1 = run_study(st, workers=1)
            t1 = time.perf_counter() - t0
            t0 = time.perf_counter()
            r2 = run_study(st, workers=2)
            t2 = time.perf_counter() - t0
            assert r1.to_dict() == r2.to_dict()
            p = r1.probability
            print(f"\n### {sampling}, {n} members: {t1:.2f} s on 1 thread, {t2:.2f} s on 2")
            print(
                f"P = {p['estimate']:.4f}, Clopper-Pearson {fmt(p['interval'][0])} to "
                f"{fmt(p['interval'][1])}, Wilson {fmt(p['wilson'][0])} to "
                f"{fmt(p['wilson'][1])} ({p['successes']} of {p['members']})"
            )
            print("failures:", {k: v for k, v in r1.failures.items() if v})
            print("| figure | n | missing | p5 | p50 | p95 | successes: p5 | p50 | p95 |")
            for f, s in r1.statistics.items():
                q = r1.statistics_success[f]
                print(
                    f"| {f} | {s['n']} | {s['missing']} | {fmt(s['p5'])} | {fmt(s['p50'])} "
                    f"| {fmt(s['p95'])} | {fmt(q['p5'])} | {fmt(q['p50'])} "
                    f"| {fmt(q['p95'])} |"
                )
            sp = r1.sensitivity["spearman"]
            print("| output | " + " | ".join(st.paths) + " |")
            for out, rows in sp.items():
                cells = [f"{fmt(r['rho'], 2)} (p {fmt(r['p_value'], 2)})" for r in rows]
                print(f"| {out} | " + " | ".join(cells) + " |")
            print("most influential:", json.dumps(r1.sensitivity["most_influential"]))
            sob = r1.sensitivity["sobol"]
            if sob:
                for out, res in sob.items():
                    if res is None:
                        print(f"sobol {out}: none")
                        continue
                    s1 = ", ".join(fmt(v, 2) for v in res["first_order"])
                    stt = ", ".join(fmt(v, 2) for v in res["total_order"])
                    ci = ", ".join(
                        f"[{fmt(a, 2)}, {fmt(b, 2)}]" for a, b in res["total_order_interval"]
                    )
                    print(f"sobol {out}: S1 {s1}; ST {stt}; ST intervals {ci}")


if __name__ == "__main__":
    main()
