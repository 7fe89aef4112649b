"""The default arm model is "lagrange"; the presets of the paper's figures name "paper".

The paper's printed arm equations lose angular momentum with web mass (docs/analytical.md) and
the FE model follows the momentum-conserving "lagrange" model (docs/fe.md), so a system that
names no model gets "lagrange". These tests check the default where a system is built, that
the default answer of the paper's droop case is physically consistent and says what it means,
and that what reproduces the paper's figures names "paper".
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from spinweb.core.analytical import simulate
from spinweb.core.control import Control
from spinweb.core.sizing import PAPER_FLYWHEEL, Criteria, judge_run, search_cell
from spinweb.core.system import DEFAULT_ARM_MODEL, System, paper_system
from spinweb.schemas import (
    FIG7_FREE,
    FIG9_SPIN_UP,
    FIG10_DROOP,
    MISSION_EXAMPLE,
    PAPER_FIGURE_SYSTEM,
    PAPER_SYSTEM,
    SIZING_EXAMPLE,
    SystemSpec,
)

W0 = math.pi / 10.0
REQUIRED = {"hub_mass": 100.0, "hub_radius": 6.3, "web_side": 100.0, "web_mass": 122.0,
            "corner_mass": 1.0}  # fmt: skip
DROOP = Control("droop", torque_max=126.0, omega_max=W0)
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_default_is_lagrange_everywhere_a_system_is_built():
    assert DEFAULT_ARM_MODEL == "lagrange"
    assert System(**REQUIRED).arm_model == "lagrange"
    assert paper_system().arm_model == "lagrange"  # the paper's data, the default model
    spec = SystemSpec.model_validate(REQUIRED)
    assert spec.arm_model == "lagrange" and spec.to_core().arm_model == "lagrange"
    assert SystemSpec.model_json_schema()["properties"]["arm_model"]["default"] == "lagrange"


def test_paper_figure_presets_name_paper():
    """What reproduces a figure of the paper names its printed equations; the rest does not."""
    assert PAPER_FIGURE_SYSTEM == {**PAPER_SYSTEM, "arm_model": "paper"}
    for preset in (FIG7_FREE, FIG9_SPIN_UP, FIG10_DROOP, SIZING_EXAMPLE):
        assert preset["system"]["arm_model"] == "paper"
    assert PAPER_SYSTEM["arm_model"] == "lagrange"
    assert MISSION_EXAMPLE["system"]["arm_model"] == "lagrange"  # a design question
    figures = sorted(EXAMPLES.glob("fig*.json"))
    assert len(figures) == 4
    for path in figures:
        assert json.loads(path.read_text())["system"]["arm_model"] == "paper", path.name
    mission = json.loads((EXAMPLES / "mission_10min.json").read_text())
    assert mission["system"]["arm_model"] == "lagrange"


@pytest.fixture(scope="module")
def default_droop():
    """The paper's droop case (126 N m, pi/10) with nothing but the required fields."""
    return simulate(System(**REQUIRED), DROOP, t_end=300.0, flywheel_inertia=6.26)


def test_default_result_says_lagrange_and_is_the_lagrange_run(default_droop):
    res = default_droop
    assert res.summary["arm_model"] == "lagrange"
    assert res.inputs["system"]["arm_model"] == "lagrange"
    assert res.to_dict()["summary"]["arm_model"] == "lagrange"
    explicit = simulate(
        paper_system(arm_model="lagrange"), DROOP, t_end=300.0, flywheel_inertia=6.26
    )
    np.testing.assert_array_equal(res.series["omega_hub"], explicit.series["omega_hub"])
    paper = simulate(paper_system(arm_model="paper"), DROOP, t_end=300.0)
    assert paper.summary["arm_model"] == "paper"
    assert np.max(np.abs(res.series["omega_hub"] - paper.series["omega_hub"])) > 0.1


def momentum_balance_error(res):
    """max |h - h(0) - int M dt| / max |h|; int M dt = J_f (omega_f0 - omega_f) (the flywheel
    only records the reaction, it does not act on the hub)."""
    s = res.series
    h, int_M = s["angular_momentum"], 6.26 * (s["omega_flywheel"][0] - s["omega_flywheel"])
    return float(np.max(np.abs(h - h[0] - int_M)) / np.max(np.abs(h)))


def test_default_droop_balances_angular_momentum(default_droop):
    """With the web's mass on the arms the default answer keeps h - h(0) = int M dt; the
    paper's printed equations miss the same balance by a large fraction."""
    assert momentum_balance_error(default_droop) < 1e-7
    paper = simulate(paper_system(arm_model="paper"), DROOP, 300.0, flywheel_inertia=6.26)
    assert momentum_balance_error(paper) > 0.05  # 10 % of max |h| over the 300 s


def test_default_droop_reverses_the_hub_and_says_so(default_droop):
    """Under "lagrange" 126 N m does not hold the hub: it turns backwards, Eq. 7 then asks
    for more than the stall torque, and the warning says so and names the remedy."""
    s = default_droop.summary
    assert default_droop.success
    assert s["hub_reversed"] and s["omega_hub_min"] < -0.05
    assert 10.0 < s["t_hub_reversal"] < 20.0
    assert s["torque_peak"] > 126.0
    assert not s["slack"] and not s["coiled_back"]
    (warning,) = [w for w in default_droop.warnings if w.startswith("hub reversal")]
    assert "stall torque" in warning and "M_max = 126 N m" in warning
    assert "sizing" in warning
    # the paper's model, as its Fig. 10: no reversal, the torque stays below M_max
    paper = simulate(paper_system(arm_model="paper"), DROOP, t_end=300.0)
    assert not paper.summary["hub_reversed"] and paper.summary["torque_peak"] < 126.0
    assert not any(w.startswith("hub reversal") for w in paper.warnings)


def test_uncontrolled_reversal_warning_has_no_torque_clause():
    res = simulate(paper_system(), Control("none"), t_end=60.0, omega_0=W0, samples=101)
    (warning,) = [w for w in res.warnings if w.startswith("hub reversal")]
    assert "stall torque" not in warning and "rad/s" in warning


def test_paper_torque_is_not_enough_under_lagrange():
    """The least Fig. 14 torque at the paper's case (pi/10 rad/s, r_h = 6.3 m) by model:
    126 N m is enough for the printed equations, not for the momentum-conserving ones."""
    paper, lagrange = paper_system(arm_model="paper"), paper_system()
    assert judge_run(paper, W0, 126.0) == "success"
    assert judge_run(lagrange, W0, 126.0) == "hub_slow"
    least = {
        s.arm_model: search_cell(s, W0, Criteria(), PAPER_FLYWHEEL, tolerance=1e-3)
        for s in (paper, lagrange)
    }
    assert least["paper"].torque_max == pytest.approx(60.9, rel=2e-3)  # docs/sizing.md
    assert least["lagrange"].torque_max == pytest.approx(411.5, rel=2e-3)
    assert least["paper"].torque_max < 126.0 < least["lagrange"].torque_max
