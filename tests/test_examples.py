"""Every request file in examples/ runs, through the CLI, with the paper's answer.

The files of the paper's figures (fig*.json) name its printed arm equations, "paper", and
their answers say so; the mission example is a design question and names the default,
"lagrange"."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from spinweb.cli import main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

RPM = 2 * math.pi / 60
ANALYTICAL = sorted(p.name for p in EXAMPLES.glob("fig*.json") if "sizing" not in p.name)


def run(tmp_path, command, name):
    out = tmp_path / "out.json"
    rc = main([command, str(EXAMPLES / name), "-o", str(out)])
    return rc, json.loads(out.read_text())


def test_budget_example(tmp_path):
    rc, d = run(tmp_path, "budgets", "budget_free_deployment.json")
    assert rc == 0
    assert d["omega_ratio"] == pytest.approx(7.89e-4, rel=5e-3)
    assert d["omega_final"] == pytest.approx(9.9e-3, rel=5e-3)


def test_flywheel_example(tmp_path):
    rc, d = run(tmp_path, "flywheel", "flywheel_ti6al4v.json")
    assert rc == 0
    assert d["mass"] == pytest.approx(78.3, abs=0.05)
    assert d["omega_allowable"] / RPM == pytest.approx(10320, rel=1e-3)
    assert d["omega_required"] / RPM == pytest.approx(8917, rel=1e-3)
    assert d["feasible"]


def test_analytical_examples_present():
    assert ANALYTICAL == ["fig10_droop.json", "fig7_uncontrolled.json", "fig9_spin_up.json"]


@pytest.mark.parametrize("name", ANALYTICAL)
def test_analytical_example(tmp_path, name):
    rc, d = run(tmp_path, "simulate", name)
    assert rc == 0 and d["status"] == "succeeded"
    s = d["summary"]
    assert s["arm_model"] == "paper"
    if name == "fig7_uncontrolled.json":
        assert s["hub_reversed"] and s["coiled_back"]
    elif name == "fig10_droop.json":
        assert s["t_deployed"] is not None and s["omega_hub_min"] > 0
    else:
        assert d["phase"][0] == 0 and max(d["arm_length"]) >= 0.95 * 50


def test_sizing_example(tmp_path):
    rc, d = run(tmp_path, "sizing", "fig14_sizing.json")
    assert rc == 0 and len(d["cells"]) == 25 and all(c["found"] for c in d["cells"])
    assert d["arm_model"] == "paper"
    (case,) = [c for c in d["cells"] if (c["omega_max"], c["hub_radius"]) == (0.2, 6.3)]
    assert case["torque_max"] == pytest.approx(24.68, rel=2e-3)  # docs/sizing.md


def test_mission_example(tmp_path):
    rc, d = run(tmp_path, "mission", "mission_10min.json")
    assert rc == 0 and d["recommended"] is not None and d["arm_model"] == "lagrange"
    req = json.loads((EXAMPLES / "mission_10min.json").read_text())
    assert d["recommended"]["torque_max"] <= req["requirements"]["torque_limit"]
