"""Regenerate the figures and numbers of docs/fe.md (needs matplotlib).

    PYTHONPATH=backend .venv/bin/python tests/fe/make_fe_docs.py [--skip-web]

Writes docs/img/fe_*.png and prints the numbers quoted in docs/fe.md.
"""

from __future__ import annotations

import argparse
import json
import pickle
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "backend"))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402

from spinweb.core.analytical import simulate  # noqa: E402
from spinweb.core.control import Control  # noqa: E402
from spinweb.core.fe import FEParams, build_model, run, run_from_file  # noqa: E402
from spinweb.core.system import System  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fe_cases import DROOP, PI_10, paper_system  # noqa: E402

IMG = ROOT / "docs" / "img"
CACHE = ROOT / "tests" / "artifacts" / "fe_docs"
SYS = paper_system()


def cached(name, fn):
    CACHE.mkdir(parents=True, exist_ok=True)
    f = CACHE / f"{name}.pkl"
    if f.exists():
        return pickle.loads(f.read_bytes())
    r = fn()
    f.write_bytes(pickle.dumps(r))
    return r


def fig_fold():
    p = FEParams.from_dict({"system": SYS, "control": DROOP})
    m = build_model(p)
    fig = plt.figure(figsize=(15, 5))
    ax = fig.add_subplot(1, 3, 1, projection="3d")
    segs = m.x[m.elements]
    for s in segs[~m.internal][::1]:
        ax.plot(s[:, 0], s[:, 1], s[:, 2], lw=0.3, color="C0")
    th = np.linspace(0, 2 * np.pi, 100)
    for z in (-2.5, 0, 2.5):
        ax.plot(6.3 * np.cos(th), 6.3 * np.sin(th), z, color="k", lw=0.5)
    ax.scatter(*m.x[m.corners].T, color="r", s=15)
    ax.set_title("folded: 4 arms coiled on the hub (accordion along z)")
    ax.set_box_aspect((1, 1, 0.6))
    ax2 = fig.add_subplot(1, 3, 2)
    ax2.add_collection(LineCollection(m.x[m.elements][:, :, :2], lw=0.3))
    ax2.add_patch(plt.Circle((0, 0), 6.3, fill=False, color="k"))
    ax2.plot(*m.x[m.corners, :2].T, "ro", ms=3)
    ax2.set_aspect("equal")
    ax2.autoscale()
    ax2.set_title("folded, top view (corners red)")
    ax3 = fig.add_subplot(1, 3, 3)
    flat = m.rest_positions
    ax3.add_collection(LineCollection(flat[m.elements][:, :, :2], lw=0.3))
    ax3.add_patch(plt.Circle((0, 0), 6.3, fill=False, color="k"))
    tied = m.flag == 2
    ax3.plot(flat[tied, 0], flat[tied, 1], "k.", ms=3)
    ax3.set_aspect("equal")
    ax3.autoscale()
    ax3.set_title("deployed (rest) state: flat square, w = 2.5 m; tied part black")
    fig.tight_layout()
    fig.savefig(IMG / "fe_fold.png", dpi=110)
    plt.close(fig)


def arms_run(web_mass, ctrl, t_end, **over):
    """The arms study of docs/fe.md as it was made: damping 0.05, the sticking contact and 40
    elements per arm, named explicitly (the defaults are now friction 0.3 and 80 elements;
    default_requests() measures those)."""
    p = {
        "system": dict(SYS, web_mass=web_mass),
        "control": ctrl,
        "simulation": {"t_end": t_end, "samples": int(t_end * 10) + 1, "omega_0": PI_10},
        "deployment": "arms",
        "damping": 0.05,
        "mass_damping": 0.0,
        "contact_friction": None,
        "arm_elements": 40,
        "snapshots": 0,
    }
    p.update(over)
    return run(p)


def default_requests(numbers):
    """Issue 12's cases as the shortest requests (every optional field its default): the three
    arms-only cases over the default 300 s against both analytical arm models, and the
    paper's one-step case as a 4-member ensemble (docs/fe.md, "Defaults")."""
    from spinweb.core.fe import run_ensemble

    out = {}
    for case, wm, ctrl in (
        ("arms, uncontrolled", 122.0, {"law": "none"}),
        ("arms, droop 126 N m / pi/10", 122.0, DROOP),
        ("arms, point mass 0.04 kg, uncontrolled", 0.04, {"law": "none"}),
    ):
        p = {"system": dict(SYS, web_mass=wm), "control": ctrl, "deployment": "arms"}
        if ctrl["law"] == "none":
            p["simulation"] = {"omega_0": PI_10}
        r = run(p)
        s = r.series
        row = {k: r.summary[k] for k in ("energy_balance_max", "t_energy_balance_max",
                                          "momentum_balance_max", "omega_hub_min",
                                          "t_hub_reversal", "wall_time")}  # fmt: skip
        row["status"] = r.status
        for window in (25.0, 40.0):
            n = int(np.count_nonzero(s["t"] <= window + 1e-9))
            for model in ("paper", "lagrange"):
                A = analytical(wm, ctrl, float(s["t"][n - 1]), n,
                               r.summary["initial_free_length"], model).series  # fmt: skip
                row[f"{model} max dL/H, dw/w0 (0-{window:g} s)"] = (
                    float(np.abs(s["arm_length"][:n] - A["arm_length"]).max() / 50.0),
                    float(np.abs(s["omega_hub"][:n] - A["omega_hub"]).max() / PI_10),
                )
        out[case] = row
    web = {"system": SYS, "control": DROOP, "deployment": "one_step", "mesh_width": 2.5,
           "simulation": {"t_end": 300.0}}  # fmt: skip
    e = run_ensemble(web, members=4, workers=2)
    out["one step (4 members)"] = [
        {k: m["summary"][k] for k in ("taut_fraction_final", "corner_radius_final",
                                      "energy_balance_max", "t_energy_balance_max",
                                      "momentum_balance_max", "omega_hub_min", "t_deployed",
                                      "torque_peak", "energy_hub", "nodes_wound_back")}
        for m in e.members
    ]  # fmt: skip
    numbers["default requests"] = out


def analytical(web_mass, ctrl, t_end, samples, L0, model):
    return simulate(
        System(**dict(SYS, web_mass=web_mass, arm_model=model)),
        Control(**ctrl),
        t_end,
        omega_0=PI_10,
        initial_length=L0,
        samples=samples,
    )


def fig_arms(numbers):
    cases = [
        (
            "point mass (m_w = 0.01 kg), uncontrolled",
            0.01,
            {"law": "none"},
            40.0,
            {"arm_elements": 80},
        ),
        ("m_w = 122 kg, uncontrolled", 122.0, {"law": "none"}, 40.0, {}),
        ("m_w = 122 kg, droop 126 N m, pi/10", 122.0, DROOP, 100.0, {}),
    ]
    fig, axs = plt.subplots(4, 3, figsize=(15, 12), sharex="col")
    for j, (title, wm, ctrl, T, over) in enumerate(cases):
        r = arms_run(wm, ctrl, T, **over)
        s = r.series
        an = {
            m: analytical(wm, ctrl, T, s["t"].size, r.summary["initial_free_length"], m).series
            for m in ("paper", "lagrange")
        }
        key = f"arms {title}"
        numbers[key] = {}
        for m, A in an.items():
            t_c = min(25.0, T)
            win = s["t"] <= t_c
            numbers[key][m] = {
                "max |dL|/H (0-25 s)": float(
                    np.abs(s["arm_length"] - A["arm_length"])[win].max() / 50
                ),
                "max |d omega_h|/omega_0 (0-25 s)": float(
                    np.abs(s["omega_hub"] - A["omega_hub"])[win].max() / PI_10
                ),
                "max |d omega_h|/omega_0 (all)": float(
                    np.abs(s["omega_hub"] - A["omega_hub"]).max() / PI_10
                ),
            }
        numbers[key]["fe_t_hub_reversal"] = r.summary["t_hub_reversal"]
        numbers[key]["fe_omega_hub_min"] = r.summary["omega_hub_min"]
        for i, (name, lab) in enumerate(
            [
                ("arm_length", "L [m]"),
                ("alpha", "alpha [rad]"),
                ("omega_hub", "omega_h [rad/s]"),
                ("omega_corner", "omega_c [rad/s]"),
            ]
        ):
            ax = axs[i, j]
            ax.plot(s["t"], s[name], "k", lw=1.5, label="FE (arms)")
            ax.plot(
                an["lagrange"]["t"], an["lagrange"][name], "C0--", label='analytical "lagrange"'
            )
            ax.plot(an["paper"]["t"], an["paper"][name], "C3:", label='analytical "paper"')
            ax.set_ylabel(lab)
            ax.grid(alpha=0.3)
        axs[0, j].set_title(title)
        axs[-1, j].set_xlabel("t [s]")
    axs[0, 0].legend()
    fig.tight_layout()
    fig.savefig(IMG / "fe_arms_vs_analytical.png", dpi=100)
    plt.close(fig)


def independence(numbers):
    """Hold factor, coil pre-strain, damping and CFL factor: arms-only, paper system, droop."""
    base = arms_run(122.0, DROOP, 60.0)
    out = {}
    for label, over in [
        ("hold_factor 2", {"hold_factor": 2.0}),
        ("hold_factor 4", {"hold_factor": 4.0}),
        ("coil_prestrain 1e-6", {"coil_prestrain": 1e-6}),
        ("coil_prestrain 1e-5", {"coil_prestrain": 1e-5}),
        ("damping 0.01", {"damping": 0.01}),
        ("damping 0.2", {"damping": 0.2}),
        ("cfl 0.5", {"cfl": 0.5}),
        ("80 elements", {"arm_elements": 80}),
    ]:
        r = arms_run(122.0, DROOP, 60.0, **over)
        out[label] = {
            "max |dL|/H": float(
                np.abs(r.series["arm_length"] - base.series["arm_length"]).max() / 50
            ),
            "max |d omega_h|/omega_0": float(
                np.abs(r.series["omega_hub"] - base.series["omega_hub"]).max() / PI_10
            ),
            "max |d alpha| [rad]": float(np.abs(r.series["alpha"] - base.series["alpha"]).max()),
        }
    numbers["independence (arms, droop, 0-60 s, against the defaults, damping 0.05)"] = out


def web_cases(numbers):
    names = [
        "fe_one_step_droop.json",
        "fe_uncontrolled.json",
        "fe_two_step_release90.json",
        "fe_two_step_1260.json",
    ]
    res = {n: cached(n, lambda n=n: run_from_file(ROOT / "examples" / n)) for n in names}
    fig, axs = plt.subplots(4, 2, figsize=(14, 13), sharex=True)
    panels = [
        ("arm_length", "L [m]"),
        ("alpha", "alpha [rad]"),
        ("omega_hub", "omega_h [rad/s]"),
        ("omega_corner", "omega_c [rad/s]"),
        ("torque", "M [N m]"),
        ("corner_radius", "corner radius [m]"),
        ("taut_fraction", "taut fraction"),
        ("tension", "tension at the hub per arm [N]"),
    ]
    labels = {
        "fe_one_step_droop.json": "one step, droop 126 / pi/10",
        "fe_uncontrolled.json": "uncontrolled",
        "fe_two_step_release90.json": "two step, release 90 s",
        "fe_two_step_1260.json": "two step, 2*: 1260 N m / 0.125",
    }
    for ax, (k, lab) in zip(axs.flat, panels, strict=True):
        for n, r in res.items():
            ax.plot(r.series["t"], r.series[k], lw=1, label=labels[n])
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    axs[0, 0].legend(fontsize=8)
    axs[-1, 0].set_xlabel("t [s]")
    axs[-1, 1].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(IMG / "fe_web_cases.png", dpi=100)
    plt.close(fig)
    for n, r in res.items():
        s = r.series
        m = s["t"] >= 90
        numbers[labels[n]] = {
            k: r.summary[k]
            for k in (
                "status",
                "omega_hub_min",
                "t_omega_hub_min",
                "t_hub_reversal",
                "t_deployed",
                "torque_peak",
                "power_hub_peak",
                "energy_hub",
                "corner_radius_final",
                "taut_fraction_final",
                "deployed",
                "wall_time",
            )
            if k in r.summary
        }
        numbers[labels[n]]["status"] = r.status
        numbers[labels[n]]["std omega_h after 90 s"] = float(np.std(s["omega_hub"][m]))
        numbers[labels[n]]["ptp alpha after 90 s"] = float(np.ptp(s["alpha"][m]))
        numbers[labels[n]]["taut max 200-300 s"] = float(s["taut_fraction"][s["t"] >= 200].max())
    r = res["fe_one_step_droop.json"]
    X = r.snapshots.positions
    idx = np.searchsorted(r.snapshots.times, [0, 20, 40, 60, 100, 150, 200, 300])
    fig, axs = plt.subplots(2, 4, figsize=(16, 8))
    for ax, i in zip(axs.flat, idx, strict=True):
        i = min(i, len(X) - 1)
        ax.add_collection(LineCollection(X[i][r.elements][:, :, :2], lw=0.3))
        ax.add_patch(plt.Circle((0, 0), 6.3, fill=False, color="k"))
        ax.set_aspect("equal")
        ax.autoscale()
        ax.set_title(f"t = {r.snapshots.times[i]:.0f} s")
    fig.suptitle("one-step deployment, droop 126 N m / pi/10 (top view)")
    fig.tight_layout()
    fig.savefig(IMG / "fe_one_step_snapshots.png", dpi=90)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--skip-web", action="store_true")
    a = ap.parse_args()
    IMG.mkdir(parents=True, exist_ok=True)
    numbers: dict = {}
    fig_fold()
    fig_arms(numbers)
    independence(numbers)
    if not a.skip_web:
        web_cases(numbers)
        default_requests(numbers)
    print(json.dumps(numbers, indent=1, default=str))


if __name__ == "__main__":
    main()
