"""Arms-only FE against the analytical model (docs/design.md §2, §4)."""

from __future__ import annotations

import numpy as np
import pytest
from fe_cases import DROOP, PI_10, paper_system

from spinweb.core import analytical
from spinweb.core.control import Control
from spinweb.core.fe import run
from spinweb.core.system import System


def _analytical(sysd, ctrl, t_end, samples, L0, model):
    return analytical.simulate(
        System(**{**sysd, "arm_model": model}),
        Control(**ctrl),
        t_end,
        omega_0=PI_10,
        initial_length=L0,
        samples=samples,
    )


def test_point_mass_limit_matches_analytical():
    """Web mass near zero, uncontrolled from pi/10 on the paper's hub, 0-40 s."""
    sysd = paper_system(web_mass=0.01)
    ctrl = {"law": "none"}
    p = {
        "system": sysd,
        "control": ctrl,
        "simulation": {"t_end": 40.0, "samples": 801, "omega_0": PI_10},
        "deployment": "arms",
        "arm_elements": 80,
        "damping": 0.05,  # light tip nodes chatter without it (docs/fe.md)
        "snapshots": 0,
    }
    r = run(p)
    assert r.status == "succeeded"
    s = r.series
    H = 50.0
    for model in ("paper", "lagrange"):
        a = _analytical(sysd, ctrl, 40.0, 801, r.summary["initial_free_length"], model)
        A = a.series
        assert np.abs(s["arm_length"] - A["arm_length"]).max() <= 0.02 * H
        assert np.abs(s["omega_hub"] - A["omega_hub"]).max() <= 0.01 * PI_10
        assert r.summary["t_hub_reversal"] == pytest.approx(a.summary["t_hub_reversal"], abs=0.5)


@pytest.mark.parametrize("law", ["none", "droop"])
def test_paper_system_arms_closer_to_lagrange(law):
    """Web mass 122 kg: the FE arms follow the momentum-conserving "lagrange" model; the
    paper's printed equations lose angular momentum and drift away (numbers in docs/fe.md)."""
    sysd = paper_system()
    ctrl = {"law": "none"} if law == "none" else dict(DROOP)
    t_end = 25.0
    p = {
        "system": sysd,
        "control": ctrl,
        "simulation": {"t_end": t_end, "samples": 251, "omega_0": PI_10},
        "deployment": "arms",
        "damping": 0.05,
        "snapshots": 0,
    }
    r = run(p)
    s = r.series
    err = {}
    for model in ("paper", "lagrange"):
        A = _analytical(sysd, ctrl, t_end, 251, r.summary["initial_free_length"], model).series
        err[model] = float(np.abs(s["omega_hub"] - A["omega_hub"]).max())
    assert err["lagrange"] < err["paper"]
    assert err["lagrange"] < 0.1 * PI_10


def test_alpha_is_continuous_per_arm():
    """alpha is each arm's angle kept on a continuous branch, then averaged: an arm swinging
    past +-pi must not make the mean jump by 2 pi / n (it did when the mean of wrapped angles
    was unwrapped afterwards)."""
    import json
    from pathlib import Path

    d = json.loads(
        (Path(__file__).resolve().parents[2] / "examples" / "fe_one_step_droop.json").read_text()
    )
    d.update(mesh_width=5.0, snapshots=0, simulation={"t_end": 300.0, "samples": 1001})
    s = run(d).series
    assert np.max(np.abs(np.diff(s["alpha"]))) < 1.0
    assert s["alpha"][0] < -7.0  # starts coiled: about -(H/r_h + pi/2)
    assert abs(s["alpha"][-1]) < 1.0  # ends near radial
