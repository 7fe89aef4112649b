"""``spinweb optimize``: the shortest request, the written files, bad input (exit 2) and an
infeasible problem (exit 1, the binding constraint named). About 10 s on the 2-core machine."""

from __future__ import annotations

import json
import math
from pathlib import Path

from spinweb.cli import main

PI_10 = math.pi / 10.0
SYSTEM = {"hub_mass": 100.0, "hub_radius": 6.3, "web_side": 100.0, "web_mass": 122.0,
          "corner_mass": 1.0}  # fmt: skip
EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "optimize_least_energy.json"


def _req(tmp_path, body):
    f = tmp_path / "req.json"
    f.write_text(json.dumps(body))
    return str(f)


def test_shortest_request_writes_the_result_the_table_and_the_control(tmp_path, capsys):
    """System and omega_0 only (examples/optimize_least_energy.json): the least hub energy
    under the least droop law's limits; the --control file is a control that ``spinweb
    simulate`` runs to the same deployment."""
    req = str(EXAMPLE)
    assert json.loads(EXAMPLE.read_text()) == {"system": SYSTEM, "omega_0": PI_10}
    out, csv, ctl = tmp_path / "out.json", tmp_path / "t.csv", tmp_path / "c.json"
    args = ["optimize", req, "-o", str(out), "--csv", str(csv), "--control", str(ctl)]
    assert main(args) == 0
    res = json.loads(out.read_text())
    assert res["status"] == "succeeded" and res["reference"]["source"] == "least_droop"
    assert res["replay"]["energy_hub"] < res["reference"]["summary"]["energy_hub"]
    err = capsys.readouterr().err
    line = next(x for x in err.splitlines() if x.startswith("optimize: "))
    assert line.startswith(f"optimize: succeeded, energy_hub = {res['fun']:.4g} J")
    assert f"{res['iterations']} iterations, {res['model_runs']} model runs" in line
    rows = csv.read_text().splitlines()
    assert rows[0] == "t [s],torque [N m]" and len(rows) == 21
    control = json.loads(ctl.read_text())
    assert control == res["control"]
    sim = {
        "system": SYSTEM,
        "control": control,
        "simulation": {"t_end": res["problem"]["t_end"], "omega_0": PI_10, "samples": 2001},
    }
    out2 = tmp_path / "sim.json"
    assert main(["simulate", _req(tmp_path, sim), "-o", str(out2)]) == 0
    summary = json.loads(out2.read_text())["summary"]
    assert math.isclose(summary["t_deployed"], res["replay"]["t_deployed"], rel_tol=1e-6)
    assert math.isclose(summary["energy_hub"], res["replay"]["energy_hub"], rel_tol=1e-6)


def test_bad_input_exits_2_naming_the_field(tmp_path, capsys):
    body = {"system": SYSTEM, "omega_0": PI_10, "limits": {"torque_max": 300.0}}
    assert main(["optimize", _req(tmp_path, body)]) == 2
    assert "limits.t_deployed_max: is required" in capsys.readouterr().err


def test_infeasible_problem_exits_1_naming_the_binding_constraint(tmp_path, capsys):
    """Deployed by 15 s with 60 N m (the least time with the hub margin is well above)."""
    body = {
        "system": {**SYSTEM, "arm_model": "paper"},
        "omega_0": PI_10,
        "limits": {"torque_max": 60.0, "t_deployed_max": 15.0},
        "table": {"knots": 10},
    }
    out = tmp_path / "out.json"
    assert main(["optimize", _req(tmp_path, body), "-o", str(out)]) == 1
    res = json.loads(out.read_text())  # the result is still written
    assert res["status"] == "failed" and res["failure"] == "infeasible"
    assert res["binding_constraint"] == "deployment_time"
    assert "binding constraint deployment_time" in capsys.readouterr().err
