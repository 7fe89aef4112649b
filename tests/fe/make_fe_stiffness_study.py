"""What a reduced axial stiffness (``stiffness_scale``) does to a deployment (docs/fe.md,
"Reduced stiffness").

    PYTHONPATH=backend .venv/bin/python tests/fe/make_fe_stiffness_study.py

For E A scaled by 1, 1/10, 1/100 and 1/1000:

* the paper's one-step case as the shortest request (droop 126 N m / pi/10, w = 2.5 m, 300 s,
  every other field its default) as an ensemble of 4 members (omega_0 perturbed in its ninth
  digit: the deployment is chaotic, so a reduction is judged against the ensemble's own
  spread);
* the arms-only model (defaults, 80 elements per arm) against the momentum-conserving
  analytical model: the point-mass limit (web mass 0.04 kg, uncontrolled, 0-40 s), where the
  analytical model is exact, and the paper's system with droop 126 N m (0-25 s), each one run.

Results are cached in tests/artifacts/fe_stiffness_study (delete it to recompute; the
one-step ensembles take about 3 min at full stiffness on 2 cores, the rest well under a
minute). Prints the tables quoted in docs/fe.md, and writes docs/img/fe_stiffness_study.png
when matplotlib is installed.
"""

from __future__ import annotations

import math
import pickle
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "backend"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from fe_cases import DROOP, PI_10, paper_system  # noqa: E402

from spinweb.core import analytical  # noqa: E402
from spinweb.core.control import Control  # noqa: E402
from spinweb.core.fe import run, run_ensemble  # noqa: E402
from spinweb.core.system import System  # noqa: E402

IMG = ROOT / "docs" / "img"
CACHE = ROOT / "tests" / "artifacts" / "fe_stiffness_study"
SCALES = (1.0, 0.1, 0.01, 0.001)
MEMBERS = 4
WEB = {
    "system": paper_system(),
    "control": DROOP,
    "deployment": "one_step",
    "snapshots": 0,
}
ARMS = {
    "point mass, uncontrolled (0-40 s)": (0.04, {"law": "none"}, 40.0),
    "m_w 122 kg, droop (0-25 s)": (122.0, dict(DROOP), 25.0),
}
FIGURES = ("t_deployed", "omega_hub_min", "corner_radius_final", "taut_fraction_final")
EXTRA = ("torque_peak", "energy_hub", "strain_max", "time_step", "kernel_time", "wall_time")


def _cached(name: str, compute):
    CACHE.mkdir(parents=True, exist_ok=True)
    f = CACHE / f"{name}.pkl"
    if f.exists():
        return pickle.loads(f.read_bytes())
    out = compute()
    f.write_bytes(pickle.dumps(out))
    return out


def web_ensemble(scale: float) -> dict:
    """The members' summaries and series of the one-step case at ``scale``."""

    def compute() -> dict:
        e = run_ensemble({**WEB, "stiffness_scale": scale}, members=MEMBERS, workers=2)
        if e.status != "succeeded":
            raise RuntimeError(f"scale {scale:g}: {e.message}")
        return {
            "summaries": [m["summary"] for m in e.members],
            "series": {k: np.asarray(v) for k, v in e.series.items()},
        }

    return _cached(f"web_{scale:g}", compute)


def arms_case(case: str, scale: float) -> dict:
    """One arms-only run at ``scale`` and its largest gaps to the ``lagrange`` model."""
    wm, ctrl, window = ARMS[case]

    def compute() -> dict:
        p = {
            "system": paper_system(web_mass=wm),
            "control": ctrl,
            "deployment": "arms",
            "simulation": {"t_end": window, "samples": round(window * 10) + 1},
            "snapshots": 0,
            "stiffness_scale": scale,
        }
        if ctrl["law"] == "none":
            p["simulation"]["omega_0"] = PI_10
        r = run(p)
        s = r.series
        a = analytical.simulate(
            System(**{**paper_system(web_mass=wm), "arm_model": "lagrange"}),
            Control(**ctrl),
            window,
            omega_0=PI_10,
            initial_length=r.summary["initial_free_length"],
            samples=s["t"].size,
        ).series
        return {
            "status": str(r.status),
            "summary": r.summary,
            "dL": float(np.abs(s["arm_length"] - a["arm_length"]).max()) / 50.0,
            "dw": float(np.abs(s["omega_hub"] - a["omega_hub"]).max()) / PI_10,
            "t": s["t"],
            "L": s["arm_length"],
            "w": s["omega_hub"],
            "L_an": a["arm_length"],
            "w_an": a["omega_hub"],
        }

    return _cached(f"arms_{case.split(',')[0].replace(' ', '_')}_{scale:g}", compute)


def _values(web: dict, key: str) -> np.ndarray:
    return np.array([np.nan if m.get(key) is None else m[key] for m in web["summaries"]], float)


def web_member0(scale: float) -> dict:
    """The summary of the ensemble's member 0 (the request itself) run alone: the numbers an
    ensemble's member summary leaves out (strain_max, the time step, the kernel time)."""

    def compute() -> dict:
        r = run({**WEB, "stiffness_scale": scale})
        return dict(r.summary)

    return _cached(f"web_member0_{scale:g}", compute)


def verdict(ref: np.ndarray, val: np.ndarray) -> str:
    """Whether ``val``'s members fall in the reference ensemble's range widened by 1 % of its
    mean magnitude (the 1 % criterion, or the ensemble's own spread if that is larger)."""
    tol = 0.01 * float(np.nanmean(np.abs(ref)))
    lo, hi = float(np.nanmin(ref)) - tol, float(np.nanmax(ref)) + tol
    ok = bool(np.all((val >= lo) & (val <= hi)))
    shift = float(np.nanmean(val) - np.nanmean(ref))
    return f"{'yes' if ok else 'NO'} ({shift:+.3g})"


def main() -> None:
    webs = {}
    for scale in SCALES:
        webs[scale] = web_ensemble(scale)
        print(f"  one step, scale {scale:g}: done", flush=True)
    arms = {(c, s): arms_case(c, s) for c in ARMS for s in SCALES}
    print("  arms: done\n")

    ref = webs[1.0]
    print(
        "| E A × | t_deployed [s] | ω_h,min [rad/s] | corner radius at 300 s [m] | "
        "taut at 300 s | strain_max (member 0) | dt [s] | kernel [s] (member 0) |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for scale in SCALES:
        w = webs[scale]
        cells = []
        for key, fmt in zip(FIGURES, (".1f", ".4f", ".2f", ".3f"), strict=True):
            v = _values(w, key)
            cells.append(f"{np.nanmin(v):{fmt}}-{np.nanmax(v):{fmt}}")
        m0 = web_member0(scale)
        print(
            f"| {scale:g} | " + " | ".join(cells) + f" | {m0['strain_max']:.2g} | "
            f"{m0['time_step']:.3g} | {m0['kernel_time']:.1f} |"
        )
    print()
    print("within the full-stiffness ensemble's range ± 1 % (mean shift):")
    print("| E A × | " + " | ".join(FIGURES) + " |")
    print("| --- |" + " --- |" * len(FIGURES))
    for scale in SCALES[1:]:
        cells = [verdict(_values(ref, k), _values(webs[scale], k)) for k in FIGURES]
        print(f"| {scale:g} | " + " | ".join(cells) + " |")
    print()
    print("| arms case | E A × | max ΔL/H | max Δω_h/ω_0 | strain_max | dt [s] | kernel [s] |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for (case, scale), a in arms.items():
        s = a["summary"]
        print(
            f"| {case} | {scale:g} | {a['dL']:.2%} | {a['dw']:.2%} | {s['strain_max']:.2g} | "
            f"{s['time_step']:.3g} | {s['kernel_time']:.2f} |"
        )
    _figure(webs, arms)


def _figure(webs: dict, arms: dict) -> None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("\nmatplotlib is not installed: no figure")
        return
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    for j, scale in enumerate(SCALES):
        s = webs[scale]["series"]
        col = f"C{j}"
        for row in range(s["taut_fraction"].shape[0]):
            lab = f"E A × {scale:g}" if row == 0 else None
            axes[0].plot(s["t"], s["taut_fraction"][row], color=col, lw=0.7, label=lab)
            axes[1].plot(s["t"], s["corner_radius"][row], color=col, lw=0.7)
    case = next(iter(ARMS))
    for j, scale in enumerate(SCALES):
        a = arms[(case, scale)]
        axes[2].plot(a["t"], a["L"] / 50.0, color=f"C{j}", lw=0.8)
    a = arms[(case, 1.0)]
    axes[2].plot(a["t"], a["L_an"] / 50.0, "k--", lw=0.8, label="analytical (lagrange)")
    axes[0].set_ylabel("taut fraction [-]")
    axes[1].set_ylabel("corner radius [m]")
    axes[2].set_ylabel("L / H [-]")
    axes[2].set_title(case, fontsize=10)
    for ax in axes:
        ax.set_xlabel("t [s]")
    axes[0].legend(fontsize=8)
    axes[2].legend(fontsize=8)
    fig.suptitle(f"Reduced stiffness: one-step ensembles of {MEMBERS} and the arms")
    fig.tight_layout()
    IMG.mkdir(parents=True, exist_ok=True)
    fig.savefig(IMG / "fe_stiffness_study.png", dpi=90)
    print(f"wrote {IMG / 'fe_stiffness_study.png'}")


if __name__ == "__main__":
    assert math.isclose(SCALES[0], 1.0)
    main()
