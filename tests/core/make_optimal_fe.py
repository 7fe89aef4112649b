"""The optimal table replayed in the FE model: the numbers of docs/optimal.md, "In the FE model".

    .venv/bin/python tests/core/make_optimal_fe.py [--members 4] [--t-end 300] [--refresh]

1. The optimum of the shortest request of ``POST /api/v1/control/optimize`` on the paper's
   system: pi/10 rad/s, r_h = 6.3 m, the default arm model (``"lagrange"``, the model the FE
   follows), the least hub energy with 20 graded time knots under the limits of the sizing
   search's least droop law (``limits_from: "least_droop"``). It is cached in
   ``tests/core/optimal_fe_table.json`` (``--refresh`` solves it again;
   ``tests/api/test_api_optimize.py`` checks that the cache is still the optimum).
2. Three laws in the FE model, one step, 300 s, with the FE defaults (the recommended
   physical model, docs/fe.md: w = 2.5 m, damping 0.05, mass damping 0.02 1/s, hub friction
   0.3; none of them is set here), each as an ensemble of ``--members`` runs with omega_0
   perturbed in its ninth digit (the one-step end state is chaotic, docs/fe.md): the optimal
   time table, the least droop law, the paper's 126 N m droop law; with ``--l-table`` also the
   optimal gain schedule M(L) (``L_REQUEST``: the same problem with 20 L knots and no power
   limit, cached under ``l_table``). The per-member figures are cached in
   ``tests/artifacts/optimal_fe_runs.json`` (keyed by the FE params), so a second call prints
   without running.
3. The analytical figures of the same laws over the optimisation's horizon and over 300 s.

A law with 2 members took 8-10 minutes on the shared 2-core machine (load 10-17); the L
table's optimum, when not cached, about 1-2 minutes.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import time
from pathlib import Path
from typing import Any

from spinweb.core import fe
from spinweb.core.analytical import simulate
from spinweb.core.control import Control
from spinweb.core.system import paper_system
from spinweb.schemas.optimal import OptimizeRequest
from spinweb.schemas.system import PAPER_SYSTEM
from spinweb.service.optimal import optimize

ROOT = Path(__file__).resolve().parents[2]
TABLE = Path(__file__).with_name("optimal_fe_table.json")
RUNS = ROOT / "tests" / "artifacts" / "optimal_fe_runs.json"
PI_10 = math.pi / 10.0
R_DEPLOYED = PAPER_SYSTEM["web_side"] / math.sqrt(2.0)  # [m] the corners of the flat web, S/√2
REQUEST: dict[str, Any] = {"system": PAPER_SYSTEM, "omega_0": PI_10, "limits_from": "least_droop"}
# the feedback form: 20 knots in L, the same limits but the power limit (under it the L table,
# which holds its last torque once deployed, is infeasible: docs/optimal.md, "Limits")
L_REQUEST: dict[str, Any] = {
    **REQUEST,
    "table": {"variable": "arm_length"},
    "limits": {"power_max": 1e6},
}
KEYS = (
    "t_deployed",
    "omega_hub_min",
    "torque_peak",
    "power_hub_peak",
    "energy_hub",
    "corner_radius_final",
    "taut_fraction_final",
    "deployed",
    "nodes_wound_back",
    "hub_reversed",
    "arm_material",
)


def solve(request: dict[str, Any]) -> dict[str, Any]:
    """The optimum of ``request`` (service path), as cached."""
    res = optimize(OptimizeRequest.model_validate(request))
    assert res.success, res.message
    return {
        "request": request,
        "control": res.control.as_request(),
        "fun": res.fun,
        "limits": {k: v for k, v in res.limits.items() if v is not None},
        "reference": res.reference,
        "t_end": res.problem["t_end"],
        "replay": {k: res.replay.get(k) for k in ("t_deployed", "torque_peak", "power_hub_peak",
                                                  "energy_hub", "omega_hub_min")},
        "iterations": res.iterations,
        "model_runs": res.model_runs,
    }  # fmt: skip


def table(refresh: bool) -> dict[str, Any]:
    """The cached optima: the time table at the top level, the L table under ``l_table``."""
    data = json.loads(TABLE.read_text()) if TABLE.exists() and not refresh else {}
    if "control" not in data:
        data.update(solve(REQUEST))
    if "l_table" not in data:
        data["l_table"] = solve(L_REQUEST)  # about a minute: ~1400 model runs
    TABLE.write_text(json.dumps(data, indent=1) + "\n")
    return data


def fe_params(control: dict[str, Any], t_end: float) -> dict[str, Any]:
    return {
        "system": PAPER_SYSTEM,
        "control": control,
        "simulation": {"t_end": t_end, "omega_0": PI_10, "samples": 601},
        "deployment": "one_step",
        "snapshots": 0,
    }


def ensemble(name: str, control: dict[str, Any], members: int, t_end: float) -> dict[str, Any]:
    params = fe.FEParams.from_dict(fe_params(control, t_end))
    key = hashlib.sha256(
        json.dumps([params.as_dict(), members], sort_keys=True, default=str).encode()
    ).hexdigest()[:16]
    cache = json.loads(RUNS.read_text()) if RUNS.exists() else {}
    if key in cache:
        return cache[key]
    t0 = time.perf_counter()
    res = fe.run_ensemble(params, members=members, workers=2)
    out = {
        "name": name,
        "status": str(res.status),
        "wall": time.perf_counter() - t0,
        "settings": {k: params.as_dict().get(k) for k in ("damping", "mass_damping",
                                                          "contact_friction", "mesh_width")},
        "members": [{k: m["summary"].get(k) for k in KEYS} for m in res.members],
    }  # fmt: skip
    RUNS.parent.mkdir(parents=True, exist_ok=True)
    cache = json.loads(RUNS.read_text()) if RUNS.exists() else {}
    cache[key] = out
    RUNS.write_text(json.dumps(cache, indent=1) + "\n")
    return out


def span(values: list[Any], fmt: str) -> str:
    vals = [v for v in values if v is not None]
    if not vals:
        return "—"
    lo, hi = min(vals), max(vals)
    return format(lo, fmt) if format(lo, fmt) == format(hi, fmt) else f"{lo:{fmt}} to {hi:{fmt}}"


def analytical_row(name: str, control: dict[str, Any], t_end: float) -> str:
    run = simulate(paper_system(), Control(**control), t_end, PI_10, samples=4001)
    s = run.summary
    td = "never" if s["t_deployed"] is None else f"{s['t_deployed']:.2f}"
    return (
        f"| {name} | {td} | {s['torque_peak']:.1f} | {s['power_hub_peak']:.2f} | "
        f"{s['energy_hub']:.1f} | {s['omega_hub_min']:+.4f} | {s['omega_hub_final']:.4f} |"
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--members", type=int, default=4)
    ap.add_argument("--t-end", type=float, default=300.0)
    ap.add_argument("--refresh", action="store_true", help="solve the optimum again")
    ap.add_argument("--l-table", action="store_true", help="also the optimal L table")
    ap.add_argument("--only", type=int, default=None, help="run only law number N (0-3)")
    args = ap.parse_args()
    opt = table(args.refresh)
    ref = opt["reference"]
    laws = [
        ("optimal time table (20 knots)", opt["control"]),
        (f"least droop {ref['control']['torque_max']:.2f} N m", ref["control"]),
        ("droop 126 N m (the paper's)", {"law": "droop", "torque_max": 126.0, "omega_max": PI_10}),
    ]
    if args.l_table:
        lt = opt["l_table"]
        laws.append(
            (f"optimal L table (20 knots, no power limit), E_h {lt['fun']:.0f} J", lt["control"])
        )
    print(f"optimum: E_h = {opt['fun']:.1f} J, {opt['iterations']} iterations, "
          f"{opt['model_runs']} runs; limits {opt['limits']}")  # fmt: skip
    print()
    print("analytical (lagrange), over the optimisation's horizon "
          f"[0, {opt['t_end']:.2f}] s and over [0, {args.t_end:g}] s:")  # fmt: skip
    print("| law | t_1 [s] | peak M [N m] | peak P_h [W] | E_h [J] | min ω_h | ω_h(t_end) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name, ctl in laws:
        print(analytical_row(name, ctl, opt["t_end"]))
    for name, ctl in laws:
        print(analytical_row(f"{name}, {args.t_end:g} s", ctl, args.t_end))
    print()
    print(f"FE, one step, the FE defaults, {args.t_end:g} s, {args.members} members "
          "(omega_0 (1 + k 1e-9)):")  # fmt: skip
    rows = []
    for i, (name, ctl) in enumerate(laws):
        if args.only is not None and i != args.only:
            continue
        e = ensemble(name, ctl, args.members, args.t_end)
        ms = e["members"]
        frac = [m["corner_radius_final"] / R_DEPLOYED for m in ms]
        deployed = sum(1 for m in ms if m["deployed"])
        rows.append(
            f"| {name} | {span([m['t_deployed'] for m in ms], '.1f')} | "
            f"{span([m['omega_hub_min'] for m in ms], '+.4f')} | "
            f"{span([m['torque_peak'] for m in ms], '.0f')} | "
            f"{span([m['power_hub_peak'] for m in ms], '.1f')} | "
            f"{span([m['energy_hub'] / 1e3 for m in ms], '.2f')} | "
            f"{span([100 * f for f in frac], '.1f')} | "
            f"{span([m['taut_fraction_final'] for m in ms], '.2f')} | "
            f"{deployed}/{len(ms)} | {span([m['nodes_wound_back'] for m in ms], 'd')} | "
            f"{e['wall']:.0f} s |"
        )
        print(f"  {name}: settings {e['settings']}", flush=True)
    print("| law | t_1 [s] | min ω_h [rad/s] | peak M [N m] | peak P_h [W] | E_h [kJ] | "
          "corners [% of S/√2] | taut | deployed | wound back | wall |")  # fmt: skip
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print(r)


if __name__ == "__main__":
    main()
