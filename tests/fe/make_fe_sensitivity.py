"""Sensitivity of the one-step deployment's end state (docs/fe.md, "Sensitivity").

    PYTHONPATH=backend .venv/bin/python tests/fe/make_fe_sensitivity.py [--workers 2]

Runs the paper's one-step case (examples/fe_one_step_droop.json, 300 s) for three levels of
``mass_damping`` and, for each, a set of small numerical perturbations (output sampling, and
so the time step; the CFL safety factor; the stiffness-proportional damping; the initial spin
rate changed in its ninth digit). Each run is
about 45 s of one core; results are cached in tests/artifacts/fe_sensitivity (delete it to
recompute). Writes docs/img/fe_sensitivity.png and prints the tables quoted in docs/fe.md.
Also measures, for each damping level, how the cables' tension flickers: the run's final
state is continued for three output intervals step by step, counting per cable the share of
steps it is taut; and relaxes the undamped example's final state (no torque, strong mass
damping) to see how taut the spinning web is near its equilibrium.
"""

from __future__ import annotations

import argparse
import json
import math
import pickle
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "backend"))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from fe_cases import with_changes  # noqa: E402

from spinweb.core.fe import kernels as K  # noqa: E402
from spinweb.core.fe import run  # noqa: E402
from spinweb.core.fe.solver import _State, plan  # noqa: E402

IMG = ROOT / "docs" / "img"
CACHE = ROOT / "tests" / "artifacts" / "fe_sensitivity"
BASE = json.loads((ROOT / "examples" / "fe_one_step_droop.json").read_text())
MASS_DAMPING = (0.0, 0.01, 0.02, 0.03, 0.05)  # [1/s]
PERTURBATIONS: dict[str, dict] = {
    "example": {},
    "samples 801": {"simulation.samples": 801},
    "samples 1201": {"simulation.samples": 1201},
    "cfl 0.7": {"cfl": 0.7},
    "cfl 0.75": {"cfl": 0.75},
    "ζ 0.02": {"damping": 0.02},
    "ζ 0.03": {"damping": 0.03},
    "ζ 0.07": {"damping": 0.07},
    "ζ 0.1": {"damping": 0.1},
    "ω_0 (1 + 1e-9)": {"simulation.omega_0": math.pi / 10 * (1.0 + 1e-9)},
}
KEEP = ("t", "taut_fraction", "attached_nodes", "alpha", "corner_radius", "omega_hub")
TAUT = 0.9


def params(c: float, over: dict) -> dict:
    return with_changes(BASE, {"snapshots": 0, "mass_damping": c, **over})


def one(c: float, name: str) -> dict:
    CACHE.mkdir(parents=True, exist_ok=True)
    f = CACHE / f"c{c:g}_{name.replace(' ', '_')}.pkl"
    if f.exists():
        return pickle.loads(f.read_bytes())
    p = params(c, PERTURBATIONS[name])
    r = run(p)
    out = {
        "status": r.status,
        "series": {k: r.series[k] for k in KEEP},
        "summary": {k: r.summary[k] for k in ("nodes_wound_back", "t_nodes_wound_back")},
        "final_state": r.final_state,
        "params": p,
    }
    f.write_bytes(pickle.dumps(out))
    print(f"  c = {c:g}, {name}: taut {r.series['taut_fraction'][-1]:.3f}", flush=True)
    return out


class Continuation:
    """A run's final state, continued with the kernel (``params``: the run's, or changed)."""

    def __init__(self, res: dict, params: dict) -> None:
        self.pl = plan(params)
        self.p = self.pl.params
        m = self.pl.model
        fs = res["final_state"]
        self.st = _State(m, fs["x"], fs["v"], fs["flag"])
        self.st.vprev[:] = self.st.v
        self.hub = np.zeros(K.H_SIZE)
        self.hub[K.H_OMEGA] = self.hub[K.H_OMEGA_PREV] = fs["omega"]
        self.hub[K.H_THETA] = fs["theta"]
        self.hub[K.H_J] = m.hub_inertia
        self.ctrl = self.p.control.pack()
        self.beta = 2.0 * self.p.damping / m.omega_max() if self.p.damping > 0 else 0.0
        self.t = 0.0

    def advance(self, steps: int) -> np.ndarray:
        """``steps`` steps; the diagnostics after them (``st.tension`` filled)."""
        st = self.st
        K.advance_jit(
            *st.kernel_arrays(),
            self.beta,
            st.force,
            self.hub,
            self.ctrl,
            self.pl.dt,
            steps,
            self.pl.model.hub_radius,
            self.p.hold_factor,
            self.p.mass_damping,
            self.p.friction_coefficient,
            self.t,
            st.fdprev,
            st.fric,
        )
        self.t += steps * self.pl.dt
        return st.diagnostics(self.hub, self.pl.dt)


def flicker(res: dict, intervals: int = 3) -> list[tuple[float, float, float, float]]:
    """Continue the final state step by step; per output interval: (share of cables taut for
    every step, share taut for at least half of the steps, least and largest instantaneous
    taut fraction)."""
    run_ = Continuation(res, res["params"])
    run_.t = run_.p.t_end
    n = run_.pl.substeps
    out = []
    for _ in range(intervals):
        count = np.zeros(run_.st.elem.shape[0])
        inst = []
        for k in range(n):
            d = run_.advance(1)
            count += run_.st.tension > 0.0
            if k % 50 == 0:
                inst.append(d[K.D_TAUT] / d[K.D_COUNTED])
        share = count / n
        always, most = float((share == 1.0).mean()), float((share >= 0.5).mean())
        out.append((always, most, min(inst), max(inst)))
    return out


def relax(res: dict, seconds: float = 100.0, c: float = 0.1) -> list[tuple[float, float]]:
    """The run's final state continued with no torque and strong mass damping ``c``: the
    taut fraction of the spinning web near its equilibrium, every 10 s."""
    p = dict(res["params"])
    p["control"] = {"law": "none"}
    p["mass_damping"] = c
    omega = float(res["final_state"]["omega"])
    p["simulation"] = {"t_end": seconds, "samples": int(seconds / 10) + 1, "omega_0": omega}
    run_ = Continuation(res, p)
    out = []
    for _ in range(run_.p.samples - 1):
        d = run_.advance(run_.pl.substeps)
        out.append((run_.t, float(d[K.D_TAUT] / d[K.D_COUNTED])))
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    jobs = [(c, n) for c in MASS_DAMPING for n in PERTURBATIONS]
    with ThreadPoolExecutor(a.workers) as ex:
        res = dict(zip(jobs, ex.map(lambda j: one(*j), jobs), strict=True))

    print("\n| perturbation | " + " | ".join(f"c = {c:g} 1/s" for c in MASS_DAMPING) + " |")
    print("| --- |" + " --- |" * len(MASS_DAMPING))
    for n in PERTURBATIONS:
        cells = []
        for c in MASS_DAMPING:
            r = res[(c, n)]
            s = r["series"]
            late = s["t"] >= 290.0
            cell = f"{s['taut_fraction'][-1]:.2f} ({s['taut_fraction'][late].mean():.2f})"
            wb = r["summary"]["nodes_wound_back"]
            if wb > 16:
                cell += f", {wb} wound back"
            cells.append(cell)
        print(f"| {n} | " + " | ".join(cells) + " |")
    cells = []
    for c in MASS_DAMPING:
        final = np.array([res[(c, n)]["series"]["taut_fraction"][-1] for n in PERTURBATIONS])
        ok = int((final >= TAUT).sum())
        cells.append(f"median {np.median(final):.2f}, {ok}/{final.size} >= {TAUT}")
    print("| all | " + " | ".join(cells) + " |")

    print("\nflicker after 300 s (always taut, taut >= half the steps, instantaneous range):")
    for c in MASS_DAMPING:
        for w in flicker(res[(c, "example")]):
            print(f"  c = {c:g}: {w[0]:.2f} {w[1]:.2f} {w[2]:.2f}-{w[3]:.2f}")

    print("\nthe example's state at 300 s relaxed (no torque, mass damping 0.1 1/s):")
    print("  " + ", ".join(f"{t:.0f} s: {f:.3f}" for t, f in relax(res[(0.0, "example")])))

    cols = 3
    rows = -(-(len(MASS_DAMPING) + 1) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5 * cols, 3.6 * rows), sharey=True)
    flat = list(np.ravel(axes))
    for ax, c in zip(flat, MASS_DAMPING, strict=False):
        for n in PERTURBATIONS:
            s = res[(c, n)]["series"]
            ax.plot(s["t"], s["taut_fraction"], lw=0.8 if n != "example" else 1.6, label=n)
        ax.axhline(TAUT, color="k", ls="--", lw=0.8)
        ax.set_title(f"mass_damping = {c:g} 1/s")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("taut_fraction")
        ax.set_xlim(150, 300)
        ax.grid(alpha=0.3)
    handles, labels = flat[0].get_legend_handles_labels()
    for ax in flat[len(MASS_DAMPING) :]:
        ax.axis("off")
    flat[-1].legend(handles, labels, loc="center", fontsize=9, title="perturbation")
    fig.suptitle("One-step droop 126 N m / π/10: taut fraction under small perturbations")
    fig.tight_layout()
    IMG.mkdir(parents=True, exist_ok=True)
    fig.savefig(IMG / "fe_sensitivity.png", dpi=110)
    print(f"\nwrote {IMG / 'fe_sensitivity.png'}")


if __name__ == "__main__":
    main()
