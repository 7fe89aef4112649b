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


# The arms-only cases of issue 12 as a new user sends them: system, control, deployment and,
# without a torque, the initial rate; every other field is the default (80 elements per arm,
# damping 0.05, friction 0.3, no mass damping on the arms) but t_end: 60 s here (past the
# times the undamped defaults blew up, 3-52 s; the 300-s runs are in docs/fe.md).
PAPER_ARMS = {
    "uncontrolled": ({"web_mass": 122.0}, {"law": "none"}),
    "droop": ({"web_mass": 122.0}, dict(DROOP)),
    "point_mass": ({"web_mass": 0.04}, {"law": "none"}),
}


def default_arms_request(case: str) -> dict:
    over, ctrl = PAPER_ARMS[case]
    p = {"system": paper_system(**over), "control": ctrl, "deployment": "arms"}
    p["simulation"] = {"t_end": 60.0}
    if ctrl["law"] == "none":
        p["simulation"]["omega_0"] = PI_10
    return p


@pytest.fixture(scope="module")
def default_arms():
    """The three default requests, run once, two at a time (the kernels release the GIL)."""
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(2) as pool:
        runs = {c: pool.submit(run, default_arms_request(c)) for c in PAPER_ARMS}
        return {c: f.result() for c, f in runs.items()}


def _gaps(r, case, t_max):
    """Largest |FE - analytical| over 0 - t_max of L / H and omega_h / omega_0, against both
    arm models, started from the FE's own initial free length."""
    over, ctrl = PAPER_ARMS[case]
    s = r.series
    n = int(np.count_nonzero(s["t"] <= t_max + 1e-9))
    out = {}
    for model in ("paper", "lagrange"):
        A = _analytical(
            paper_system(**over), ctrl, float(s["t"][n - 1]), n,
            r.summary["initial_free_length"], model,
        ).series  # fmt: skip
        out[model] = (
            float(np.abs(s["arm_length"][:n] - A["arm_length"]).max()) / 50.0,
            float(np.abs(s["omega_hub"][:n] - A["omega_hub"]).max()) / PI_10,
        )
    return out


@pytest.mark.slow
@pytest.mark.parametrize("case", list(PAPER_ARMS))
def test_default_arms_requests_succeed(default_arms, case):
    """With the defaults every arms case runs to t_end (undamped, before the switch
    correction, they failed with an instability at 27.5 s, 52 s and 3-5 s), keeps L to
    rounding and its energy balance
    within the warning threshold (1 %)."""
    r = default_arms[case]
    assert r.status == "succeeded", r.message
    assert r.summary["momentum_balance_max"] < 1e-9
    assert r.summary["energy_balance_max"] < 0.01
    assert not any(w.startswith("numerical error") for w in r.warnings)


@pytest.mark.slow
def test_point_mass_limit_matches_analytical(default_arms):
    """Web mass 0.04 kg, uncontrolled from pi/10 on the paper's hub: where the analytical
    model is exact, the default FE arms follow it within L 2 % of H and omega_h 1 % of
    omega_0 over 0-40 s (the coil-off, the hub's reversal and the wind-back), and the hub
    reverses at the same time."""
    r = default_arms["point_mass"]
    for model, (dL, dw) in _gaps(r, "point_mass", 40.0).items():
        assert dL <= 0.02 and dw <= 0.01, (model, dL, dw)
    over, ctrl = PAPER_ARMS["point_mass"]
    a = _analytical(
        paper_system(**over), ctrl, 40.0, 401, r.summary["initial_free_length"], "lagrange"
    )
    assert r.summary["t_hub_reversal"] == pytest.approx(a.summary["t_hub_reversal"], abs=0.5)


@pytest.mark.slow
@pytest.mark.parametrize("case", ["uncontrolled", "droop"])
def test_paper_system_arms_closer_to_lagrange(default_arms, case):
    """Web mass 122 kg: the default FE arms follow the momentum-conserving "lagrange" model;
    the paper's printed equations lose angular momentum and drift away (0-25 s; numbers in
    docs/fe.md, at least as close as the damped sticking runs documented before)."""
    gaps = _gaps(default_arms[case], case, 25.0)
    assert gaps["lagrange"][1] < gaps["paper"][1]
    bound = {"uncontrolled": (0.13, 0.046), "droop": (0.069, 0.038)}[case]
    assert gaps["lagrange"][0] <= bound[0] and gaps["lagrange"][1] <= bound[1], gaps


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
