"""What keeps the one-step web slack at 300 s, and what tightens it (docs/fe.md, "What keeps
the web slack").

    PYTHONPATH=backend .venv/bin/python tests/fe/make_fe_contact_study.py

Runs the paper's one-step case (examples/fe_one_step_droop.json) as ensembles of 4 members
(omega_0 perturbed in its ninth digit) for a set of variants: the torque switched off at
200 s as in the paper's Fig. 13, a torque large enough that the hub does not reverse, longer
runs, and the hub contact with Coulomb friction (``contact_friction``) over a grid of mu and
``mass_damping``. Each ensemble takes about 95 s on 2 cores (450-s runs about 145 s); results
are cached in tests/artifacts/fe_contact_study (delete it to recompute). Prints the table
quoted in docs/fe.md and writes docs/img/fe_contact_study.png.
"""

from __future__ import annotations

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
from fe_cases import with_changes  # noqa: E402

from spinweb.core.fe import run_ensemble  # noqa: E402

IMG = ROOT / "docs" / "img"
CACHE = ROOT / "tests" / "artifacts" / "fe_contact_study"
BASE = json.loads((ROOT / "examples" / "fe_one_step_droop.json").read_text())
MEMBERS = 4
TAUT = 0.9
LONG = {"simulation.t_end": 450.0, "simulation.samples": 1501}  # same output step, so same dt
# tag -> (label, changes to the example as "section.key" or "key")
VARIANTS: dict[str, tuple[str, dict]] = {
    "stick_c0_450": ("sticking, c = 0", LONG),
    "stick_c0.02_450": ("sticking, c = 0.02", {**LONG, "mass_damping": 0.02}),
    "stick_c0.03_450": ("sticking, c = 0.03", {**LONG, "mass_damping": 0.03}),
    "stick_c0_off200": ("sticking, c = 0, torque off at 200 s", {"control.off_time": 200.0}),
    "stick_c0.02_off200": (
        "sticking, c = 0.02, torque off at 200 s",
        {"control.off_time": 200.0, "mass_damping": 0.02},
    ),
    "stick_c0_M350": ("sticking, c = 0, M_max = 350 N m", {"control.torque_max": 350.0}),
    "mu0_c0.02": ("μ = 0, c = 0.02", {"contact_friction": 0.0, "mass_damping": 0.02}),
    "mu0.3_c0": ("μ = 0.3, c = 0", {"contact_friction": 0.3}),
}
for _mu in (0.1, 0.3, 1.0):
    for _c in (0.01, 0.02, 0.03, 0.05):
        VARIANTS[f"mu{_mu:g}_c{_c:g}"] = (
            f"μ = {_mu:g}, c = {_c:g}",
            {"contact_friction": _mu, "mass_damping": _c},
        )


def params(over: dict) -> dict:
    return with_changes(BASE, {"snapshots": 0, **over})


def ensemble(tag: str) -> dict[str, np.ndarray]:
    """The members' series (rows) of one variant, from the cache or computed."""
    CACHE.mkdir(parents=True, exist_ok=True)
    f = CACHE / f"{tag}.pkl"
    if f.exists():
        return pickle.loads(f.read_bytes())
    e = run_ensemble(params(VARIANTS[tag][1]), members=MEMBERS, workers=2)
    if e.status != "succeeded":
        raise RuntimeError(f"{tag}: {e.message}")
    out = {k: np.asarray(v) for k, v in e.series.items()}
    f.write_bytes(pickle.dumps(out))
    return out


def at(s: dict[str, np.ndarray], key: str, t: float) -> np.ndarray:
    """Each member's ``key`` at the sample nearest ``t``."""
    k = int(np.argmin(np.abs(s["t"] - t)))
    return s[key][:, k]


def main() -> None:
    results = {}
    for tag, (label, _) in VARIANTS.items():
        results[tag] = ensemble(tag)
        print(f"  {label}: done", flush=True)
    print()
    print("| variant (4 members) | taut at 300 s | >= 0.9 | nodes on the hub | ω_h,min [rad/s] |")
    print("| --- | --- | --- | --- | --- |")
    for tag, (label, _) in VARIANTS.items():
        s = results[tag]
        taut = at(s, "taut_fraction", 300.0)
        nodes = at(s, "attached_nodes", 300.0)
        w_min = s["omega_hub"][:, s["t"] <= 300.0].min(axis=1)
        print(
            f"| {label} | {taut.min():.2f}-{taut.max():.2f} | {int((taut >= TAUT).sum())}/"
            f"{taut.size} | {int(nodes.min())}-{int(nodes.max())} | "
            f"{w_min.min():.3f} to {w_min.max():.3f} |"
        )
    print()
    for tag in ("stick_c0_450", "stick_c0.02_450", "stick_c0.03_450"):
        s = results[tag]
        taut = at(s, "taut_fraction", 450.0)
        nodes = at(s, "attached_nodes", 450.0)
        print(
            f"{VARIANTS[tag][0]}, at 450 s: taut {np.round(taut, 2).tolist()}, "
            f"nodes on the hub {nodes.astype(int).tolist()}"
        )

    panels = ("stick_c0.02_450", "stick_c0.02_off200", "mu0.3_c0", "mu0.3_c0.02")
    fig, axes = plt.subplots(2, len(panels), figsize=(15, 6), sharex=True, sharey="row")
    for j, tag in enumerate(panels):
        s = results[tag]
        m = s["t"] <= 300.0
        for row in range(MEMBERS):
            axes[0, j].plot(s["t"][m], s["taut_fraction"][row][m], lw=0.8)
            axes[1, j].plot(s["t"][m], s["attached_nodes"][row][m], lw=0.8)
        axes[0, j].axhline(TAUT, color="k", lw=0.6, ls="--")
        axes[0, j].set_title(VARIANTS[tag][0], fontsize=10)
        axes[1, j].set_xlabel("t [s]")
    axes[0, 0].set_ylabel("taut fraction [-]")
    axes[1, 0].set_ylabel("nodes on the hub [-]")
    axes[1, 0].set_yscale("log")
    fig.suptitle("One-step droop 126 N m / π/10, 4 members each (ω_0 perturbed by 1e-9)")
    fig.tight_layout()
    IMG.mkdir(parents=True, exist_ok=True)
    fig.savefig(IMG / "fe_contact_study.png", dpi=90)
    print(f"wrote {IMG / 'fe_contact_study.png'}")


if __name__ == "__main__":
    main()
