"""The paper's qualitative results on its system, with the "paper" arm model (Figs. 7, 9, 10).

The figures were computed with the paper's printed arm equations, so every run here names
``arm_model="paper"``; the default ("lagrange") is tested in test_default_arm_model.py.
"""

from __future__ import annotations

import math

import numpy as np

from spinweb.core.analytical import simulate
from spinweb.core.control import Control
from spinweb.core.system import paper_system

W0 = math.pi / 10.0


def paper_figures_system():
    """The system of the paper's figures: its data and its printed arm equations."""
    return paper_system(arm_model="paper")


def test_fig7_uncontrolled_reverses_and_coils_back():
    res = simulate(paper_figures_system(), Control("none"), t_end=300.0, omega_0=W0)
    assert res.success
    s = res.summary
    assert s["hub_reversed"] and s["omega_hub_min"] < 0
    assert s["coiled_back"]
    # the paper: coil-off period 0-30 s, then the hub direction changes
    assert 5.0 < s["t_hub_reversal"] < 30.0
    assert any("hub reversal" in w for w in res.warnings)
    assert any("coil-back" in w for w in res.warnings)


def test_fig10_droop_deploys_without_reversal():
    ctl = Control("droop", torque_max=126.0, omega_max=W0)
    res = simulate(paper_figures_system(), ctl, t_end=300.0)
    s = res.series
    assert res.success
    assert res.summary["t_deployed"] is not None
    assert np.max(s["arm_length"]) >= 0.95 * 50.0
    after = s["t"] >= res.summary["t_deployed"]
    assert np.all(s["arm_length"][after] > 0.95 * 50.0)
    assert np.all(s["omega_hub"] > 0.0) and res.summary["omega_hub_min"] > 0.0
    assert not res.summary["hub_reversed"]
    assert not res.summary["coiled_back"]
    # alpha tends to 0: the arms end up radial
    assert abs(s["alpha"][-1]) < 0.05
    # torque of Eq. 7 stays below M_max while omega_h > 0
    assert res.summary["torque_peak"] < 126.0


def test_fig9_spin_up_holds_then_deploys_then_oscillates():
    ctl = Control("spin_up", omega_max=W0, ramp_time=75.0)
    res = simulate(paper_figures_system(), ctl, t_end=300.0, samples=3001)
    s = res.series
    assert res.success
    t, phase, L, alpha = s["t"], s["phase"], s["arm_length"], s["alpha"]
    # held at first (phase 0), then released
    assert phase[0] == 0 and np.any(phase[t < 20] == 0)
    t_release = t[np.argmax(phase > 0)]
    assert 0.0 < t_release < 20.0
    # then the arms deploy
    assert np.max(L) >= 0.95 * 50.0
    # the prescribed rate is followed exactly
    w_expected = np.minimum(t / 75.0, 1.0) * W0
    assert np.max(np.abs(s["omega_hub"] - w_expected)) < 1e-9
    # after the ramp alpha keeps oscillating with a large amplitude
    late = t > 150.0
    assert np.ptp(alpha[late]) > 1.0
    signs = np.sign(alpha[late])
    assert np.count_nonzero(np.diff(signs) != 0) >= 4
