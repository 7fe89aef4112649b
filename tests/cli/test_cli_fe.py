"""``spinweb fe``: a small FE run from a request file, its estimate and bad input."""

from __future__ import annotations

import json
from pathlib import Path

from spinweb.cli import main

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "fe_one_step_droop.json"


def small_request(tmp_path):
    d = json.loads(EXAMPLE.read_text())
    d.update(mesh_width=10.0, simulation={"t_end": 3.0, "samples": 31}, snapshots=4)
    f = tmp_path / "fe.json"
    f.write_text(json.dumps(d))
    return f


def test_fe_run_writes_json_and_csv(tmp_path, capsys):
    f = small_request(tmp_path)
    out, csv = tmp_path / "out.json", tmp_path / "out.csv"
    assert main(["fe", str(f), "-o", str(out), "--csv", str(csv)]) == 0
    d = json.loads(out.read_text())
    assert d["status"] == "succeeded" and len(d["t"]) == 31
    for key in ("arm_length", "omega_hub", "angular_momentum", "taut_fraction", "snapshots"):
        assert key in d
    assert csv.read_text().splitlines()[0].startswith("t [s],arm_length [m]")
    assert "100%" in capsys.readouterr().err  # the progress bar


def test_fe_prints_the_numerical_error_warning(tmp_path, capsys):
    """Straight arms spinning up with a damping too light to act chatter between slack and
    taut: ``spinweb fe`` prints the result's warning, with its cause and remedy, on stderr
    (the run itself succeeds: exit 0; undamped, damping 0, the switch correction keeps the
    energy)."""
    import math

    d = {
        "system": json.loads(EXAMPLE.read_text())["system"],
        "control": {"law": "none"},
        "simulation": {"t_end": 5.0, "samples": 51, "omega_0": math.pi / 10},
        "deployment": "arms",
        "initial_state": "deployed",
        "arm_elements": 40,
        "damping": 1e-6,
    }
    f, out = tmp_path / "bare.json", tmp_path / "out.json"
    f.write_text(json.dumps(d))
    assert main(["fe", str(f), "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert "warning: numerical error: the energy balance" in err
    assert "chatter" in err and "set damping >= 0.05" in err and "cfl <= 0.4" in err
    assert json.loads(out.read_text())["summary"]["energy_balance_max"] > 0.01


def test_fe_estimate(tmp_path):
    f = small_request(tmp_path)
    out = tmp_path / "est.json"
    assert main(["fe", str(f), "--estimate", "-o", str(out)]) == 0
    est = json.loads(out.read_text())
    assert est["nodes"] > 0 and est["steps"] > 0


def test_fe_bad_input(tmp_path, capsys):
    d = json.loads(EXAMPLE.read_text())
    d["mesh_width"] = -1.0
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(d))
    assert main(["fe", str(f)]) == 2
    assert "mesh_width" in capsys.readouterr().err


def test_fe_ensemble_writes_members_and_csv(tmp_path, capsys):
    f = small_request(tmp_path)
    out, csv = tmp_path / "ens.json", tmp_path / "ens.csv"
    argv = ["fe", str(f), "--ensemble", "3", "--workers", "2", "-o", str(out), "--csv", str(csv)]
    assert main(argv) == 0
    d = json.loads(out.read_text())
    assert d["status"] == "succeeded" and len(d["members"]) == 3
    assert d["statistics"]["taut_fraction_final"]["n"] == 3
    assert len(d["series"]["taut_fraction"]) == 3 and len(d["series"]["t"]) == 31
    assert len(csv.read_text().splitlines()) == 4  # header + one row per member
    err = capsys.readouterr().err
    assert "member 2: succeeded" in err and "deployed in" in err


def test_fe_ensemble_bad_size(tmp_path, capsys):
    f = small_request(tmp_path)
    assert main(["fe", str(f), "--ensemble", "0"]) == 2
    assert "members" in capsys.readouterr().err


def read_vtk_series(folder, pvd_name):
    """(times, meshes) of a ParaView collection and its .vtu files, read with meshio."""
    import xml.etree.ElementTree as ET

    import meshio

    sets = ET.parse(folder / pvd_name).getroot().find("Collection")
    times = [float(d.get("timestep")) for d in sets]
    return times, [meshio.read(folder / d.get("file")) for d in sets]


def test_fe_vtk_writes_a_paraview_series_that_reads_back(tmp_path, capsys):
    """``--vtk DIR``: one .vtu per snapshot and a .pvd; meshio reads back the result's node
    positions and connectivity at the .pvd's times, with the node and cable fields."""
    import numpy as np

    f = small_request(tmp_path)
    out, folder = tmp_path / "out.json", tmp_path / "vtk"
    assert main(["fe", str(f), "-o", str(out), "--vtk", str(folder)]) == 0
    assert str(folder / "fe.pvd") in capsys.readouterr().err  # the summary line names it
    snaps = json.loads(out.read_text())["snapshots"]
    times, meshes = read_vtk_series(folder, "fe.pvd")
    assert times == snaps["times"] and len(times) == 4
    assert sorted(p.name for p in folder.iterdir()) == ["fe.pvd"] + [
        f"fe_{k:04d}.vtu" for k in range(4)
    ]
    for k, mesh in enumerate(meshes):
        np.testing.assert_array_equal(mesh.points, np.asarray(snaps["positions"][k]))
        assert [b.type for b in mesh.cells] == ["line"]
        np.testing.assert_array_equal(mesh.cells[0].data, np.asarray(snaps["elements"]))
        assert {"displacement", "contact_state", "attached"} <= set(mesh.point_data)
        assert {"tension", "strain", "taut", "internal"} <= set(mesh.cell_data)
        np.testing.assert_array_equal(mesh.point_data["contact_state"], snaps["flags"][k])
        np.testing.assert_array_equal(mesh.cell_data["tension"][0], snaps["tension"][k])


def test_fe_vtk_needs_snapshots_and_a_single_run(tmp_path, capsys):
    f = small_request(tmp_path)
    d = json.loads(f.read_text())
    d["snapshots"] = 0
    f.write_text(json.dumps(d))
    assert main(["fe", str(f), "--vtk", str(tmp_path / "v")]) == 2
    assert "snapshots: must be at least 1 for --vtk" in capsys.readouterr().err
    assert main(["fe", str(f), "--vtk", str(tmp_path / "v"), "--ensemble", "2"]) == 2
    assert "--vtk" in capsys.readouterr().err
    assert not (tmp_path / "v").exists()
