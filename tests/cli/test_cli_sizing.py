"""``spinweb sizing`` and ``spinweb mission``."""

from __future__ import annotations

import copy
import json

from spinweb.cli import main
from spinweb.schemas import MISSION_EXAMPLE, SIZING_EXAMPLE


def test_sizing_writes_json_csv_and_progress(tmp_path, capsys):
    req = copy.deepcopy(SIZING_EXAMPLE)
    req.update(omega_max=[0.1, 0.2], hub_radius=[4.0, 6.3, 8.0])
    f = tmp_path / "req.json"
    f.write_text(json.dumps(req))
    out, csv = tmp_path / "out.json", tmp_path / "out.csv"
    assert main(["sizing", str(f), "-o", str(out), "--csv", str(csv)]) == 0
    cells = json.loads(out.read_text())["cells"]
    assert len(cells) == 6 and all(c["found"] for c in cells)
    rows = csv.read_text().splitlines()
    assert (
        rows[0].startswith("omega_max [rad/s],hub_radius [m],found,torque_max [N m]")
        and len(rows) == 7
    )
    err = capsys.readouterr().err
    assert "6/6 cells" in err and "100%" in err


def test_sizing_has_no_cell_limit(tmp_path):
    """The CLI runs any size (the REST limit is for synchronous requests)."""
    req = copy.deepcopy(SIZING_EXAMPLE)
    req.update(omega_max=[0.1 + 0.01 * i for i in range(20)], hub_radius=[4.0] * 14)
    f = tmp_path / "req.json"
    f.write_text(json.dumps(req))
    out = tmp_path / "out.json"
    assert main(["sizing", str(f), "-o", str(out)]) == 0
    assert len(json.loads(out.read_text())["cells"]) == 280


def test_sizing_bad_input(tmp_path, capsys):
    req = copy.deepcopy(SIZING_EXAMPLE)
    req["omega_max"] = [0.1, -1.0]
    f = tmp_path / "req.json"
    f.write_text(json.dumps(req))
    assert main(["sizing", str(f)]) == 2
    assert "omega_max.1:" in capsys.readouterr().err


def test_mission(tmp_path):
    f = tmp_path / "req.json"
    f.write_text(json.dumps(MISSION_EXAMPLE))
    out = tmp_path / "out.json"
    assert main(["mission", str(f), "-o", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["recommended"]["feasible"]


def test_sizing_minimal_request_is_lagrange(tmp_path):
    system = {"hub_mass": 100, "hub_radius": 6.3, "web_side": 100, "web_mass": 122,
              "corner_mass": 1}  # fmt: skip
    f = tmp_path / "req.json"
    f.write_text(json.dumps({"system": system, "omega_max": [0.1], "hub_radius": [4.0]}))
    out = tmp_path / "out.json"
    assert main(["sizing", str(f), "-o", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["arm_model"] == "lagrange" and d["cells"][0]["found"]
