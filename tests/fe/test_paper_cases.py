"""The paper's FE cases on the whole web (slow: 300 s of the 41 x 41 net each)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fe_cases import DROOP, paper_system

from spinweb.core.fe import run, run_from_file

pytestmark = pytest.mark.slow

EXAMPLES = __import__("pathlib").Path(__file__).resolve().parents[2] / "examples"
S = 100.0
PAPER_KEYS = ("hub_mass", "hub_radius", "web_side", "web_mass", "corner_mass", "arms")
_cache: dict[str, object] = {}


def _run(name):
    if name not in _cache:
        _cache[name] = run_from_file(EXAMPLES / name)
    return _cache[name]


def test_one_step_droop_corners_deploy():
    r = _run("fe_one_step_droop.json")
    assert r.status == "succeeded"
    s = r.series
    assert s["corner_radius"][-1] >= 0.95 * S / math.sqrt(2.0)
    assert r.summary["omega_hub_min"] is not None  # reported, compared with the paper in docs


def test_one_step_droop_cables_taut_at_300s():
    """Issue 12's criterion on the shortest request: the paper's one-step case with only
    system, control (droop 126 N m / pi/10), deployment, mesh_width and t_end = 300 s, every
    other field its default (damping 0.05, mass damping 0.02 1/s, Coulomb friction 0.3 at the
    hub) deploys: >= 90 % of the cables taut and the corners at >= 95 % of S/sqrt(2) at 300 s.
    The late state is chaotic, so it is checked on every member of an ensemble (omega_0
    perturbed in its ninth digit), not on one lucky run (docs/fe.md, "What keeps the web
    slack"). With the old defaults (undamped, sticking) the web stayed slack (58 % of
    S/sqrt(2), 0.6 % taut)."""
    from spinweb.core.fe import run_ensemble

    p = {
        "system": {k: paper_system()[k] for k in PAPER_KEYS},
        "control": dict(DROOP),
        "deployment": "one_step",
        "mesh_width": 2.5,
        "simulation": {"t_end": 300.0},
    }
    e = run_ensemble(p, members=4, workers=2)
    assert e.status == "succeeded", e.message
    for m in e.members:
        s = m["summary"]
        assert s["taut_fraction_final"] >= 0.90, s
        assert s["corner_radius_final"] >= 0.95 * S / math.sqrt(2.0), s
        assert s["momentum_balance_max"] < 1e-9, s
    assert e.fractions["deployed"] == 1.0


def test_uncontrolled_hub_reverses_and_web_does_not_deploy():
    r = _run("fe_uncontrolled.json")
    assert r.status == "succeeded"
    assert r.summary["hub_reversed"]
    assert not r.summary["deployed"]


def _range_after(r, key, t0, t1):
    s = r.series
    m = (s["t"] >= t0) & (s["t"] <= t1)
    return float(np.ptp(s[key][m]))


def test_two_step_oscillates_more_after_release_than_one_step():
    """After the release at 90 s the web springs back (the paper's step 2 "large initial
    oscillations", web not in tension): the corner radius swings far more than in one step."""
    two = _run("fe_two_step_release90.json")
    one = _run("fe_one_step_droop.json")
    assert two.status == "succeeded"
    r2 = _range_after(two, "corner_radius", 90.0, 150.0)
    r1 = _range_after(one, "corner_radius", 90.0, 150.0)
    assert r2 > 2.0 * r1
    # the held arms are taut until the release, then the web goes slack
    t = two.series["t"]
    assert two.series["taut_fraction"][(t > 60) & (t < 89)].min() > 0.9
    assert two.series["taut_fraction"][(t > 100) & (t < 120)].max() < 0.5


def test_two_step_1260_runs():
    r = _run("fe_two_step_1260.json")
    assert r.status == "succeeded"
    assert r.summary["torque_peak"] > 126.0


def test_mesh_refinement_converges():
    """One-step web, first 12 s (the arms phase), w = 5, 2.5, 1.25 m: the corner radius and the
    arm length converge (omega_h differs by ~6 % of omega_0 because the free tip element the
    fold starts with is one mesh width long; docs/fe.md)."""
    out = {}
    for w in (5.0, 2.5, 1.25):
        p = {
            "system": paper_system(),
            "control": dict(DROOP),
            "simulation": {"t_end": 12.0, "samples": 25},
            "mesh_width": w,
            "damping": 0.05,  # the documented study: damped, sticking contact
            "mass_damping": 0.0,
            "contact_friction": None,
            "snapshots": 0,
        }
        out[w] = run(p).series
    for key, scale in (("corner_radius", S / math.sqrt(2)), ("arm_length", 45.0)):
        d_coarse = np.abs(out[5.0][key] - out[1.25][key]).max() / scale
        d_mid = np.abs(out[2.5][key] - out[1.25][key]).max() / scale
        assert d_mid < d_coarse, (key, d_mid, d_coarse)
        assert d_mid < 0.05, (key, d_mid)


def test_one_step_sizing_numbers_are_robust_across_an_ensemble():
    """The numbers a mission is sized with (torque, power, energy, the hub's dip, the time
    the arms are out) barely move between members perturbed in omega_0's ninth digit, while
    the late tension state does not settle (docs/fe.md, "Ensembles"). 100 s, 4 members."""
    import json

    from spinweb.core.fe import run_ensemble

    p = json.loads((EXAMPLES / "fe_one_step_droop.json").read_text())
    p.update(mass_damping=0.02, snapshots=0)
    p["simulation"].update(t_end=100.0, samples=334)
    e = run_ensemble(p, members=4, workers=2)
    assert e.status == "succeeded", e.message
    st = e.statistics
    for key in ("t_deployed", "torque_peak", "power_hub_peak", "energy_hub"):
        assert st[key]["n"] == 4
        spread = (st[key]["max"] - st[key]["min"]) / abs(st[key]["median"])
        assert spread < 0.05, (key, st[key])
    assert st["omega_hub_min"]["max"] - st["omega_hub_min"]["min"] < 0.01
    assert e.fractions["hub_reversed"] == 1.0  # every member: the brief reversal of docs/fe.md
