"""The FE snapshots for ParaView (docs/fe.md, "Snapshots for ParaView"): what the snapshots
store is the kernel's own state, and the VTK files carry it.

About 10 s on 2 cores (two short runs of an 81-node web).
"""

from __future__ import annotations

import copy
import math
import xml.etree.ElementTree as ET

import meshio
import numpy as np
import orjson
import pytest

from spinweb.core import fe
from spinweb.core.errors import InvalidInput
from spinweb.core.fe.vtk import ELEMENT_FIELDS, NODE_FIELDS, frames, write_vtk
from spinweb.schemas.jobs import FE_JOB_EXAMPLE


def _params(**over):
    p = copy.deepcopy(FE_JOB_EXAMPLE["params"])
    p.update({"snapshots": 6, **over})
    return p


def _data(result):
    """The result as JSON data, as stored and as the CLI writes it."""
    return orjson.loads(orjson.dumps(result.to_data(), option=orjson.OPT_SERIALIZE_NUMPY))


@pytest.fixture(scope="module")
def run():
    return fe.run(_params())


def test_snapshot_tension_and_contact_state_are_the_kernels(run):
    """At every snapshot, the stored tensions of the cables from an attached node to a free
    one add up to the series ``tension`` (the kernel's sum) times the arms, and the taut
    share is ``taut_fraction``; the last snapshot's tensions are EA max(l/l0 - 1, 0) of the
    final double-precision state, computed here independently."""
    s = run.snapshots
    e = run.elements
    t = run.series["t"]
    model = fe.build_model(fe.FEParams.from_dict(_params()))
    inside = model.internal
    assert len(s) == 6 and s.tension.shape == (6, e.shape[0]) and s.flags.shape == (6, 81)
    for k in range(len(s)):
        i = int(np.argmin(np.abs(t - s.times[k])))
        att = s.flags[k] != fe.FREE
        cross = att[e[:, 0]] != att[e[:, 1]]
        hub = float(np.sum(s.tension[k][cross], dtype=np.float64)) / 4.0
        assert hub == pytest.approx(run.series["tension"][i], rel=1e-6, abs=1e-9)
        taut = (s.tension[k] > 1e-12 * s.axial_stiffness) & ~inside
        assert taut.sum() / (~inside).sum() == pytest.approx(run.series["taut_fraction"][i])
    assert run.series["tension"][-1] > 1.0  # the arms pull on the hub by then
    x = run.final_state["x"]
    d = x[e[:, 1]] - x[e[:, 0]]
    strain = np.linalg.norm(d, axis=1) / model.rest_length - 1.0
    expected = np.where(inside, 0.0, model.ea * np.maximum(strain, 0.0))
    np.testing.assert_allclose(s.tension[-1], expected, rtol=1e-6, atol=1e-6)
    np.testing.assert_array_equal(s.rest_length, model.rest_length)
    np.testing.assert_array_equal(s.axial_stiffness, model.ea)


def test_frames_carry_every_field_with_its_rule(run):
    data = _data(run)
    snaps = data["snapshots"]
    out = frames(data)
    assert [f["time"] for f in out] == snaps["times"]
    last = out[-1]
    assert set(last["point_data"]) == set(NODE_FIELDS)
    assert set(last["cell_data"]) == set(ELEMENT_FIELDS)
    c = last["cell_data"]
    np.testing.assert_allclose(
        c["tension"], c["axial_stiffness"] * np.maximum(c["strain"], 0.0), rtol=1e-6, atol=1e-9
    )
    np.testing.assert_array_equal(c["taut"], (c["strain"] > 1e-12).astype(np.int8))
    assert (c["strain"][c["tension"] == 0.0] <= 0.0).all()
    # points minus displacement: the rest state turned by the hub angle at that time
    theta = data["hub_angle"][-1]
    rest = np.asarray(snaps["rest_positions"])
    back = last["points"] - last["point_data"]["displacement"]
    turned = rest @ np.array(
        [[math.cos(theta), math.sin(theta), 0], [-math.sin(theta), math.cos(theta), 0], [0, 0, 1]]
    )
    np.testing.assert_allclose(back, turned, atol=1e-9)
    np.testing.assert_array_equal(
        last["point_data"]["attached"], (np.asarray(snaps["flags"][-1]) != 0).astype(np.int8)
    )


def test_a_web_turning_with_the_hub_has_no_displacement():
    """The flat web started spinning rigidly with the hub: its displacement from the rest
    state turned with the hub is 0 at t = 0 and stays far below the path its corners run."""
    r = fe.run(
        _params(
            initial_state="deployed",
            control={"law": "none"},
            simulation={"t_end": 4.0, "samples": 41, "omega_0": 0.5},
            snapshots=3,
        )
    )
    out = frames(_data(r))
    corner = r.summary["corner_radius_final"]
    assert np.abs(out[0]["point_data"]["displacement"]).max() < 1e-4  # the 0.1 mm rounding
    path = corner * abs(r.series["hub_angle"][-1])  # ~ 14 m of arc
    moved = np.linalg.norm(out[-1]["point_data"]["displacement"], axis=1).max()
    assert path > 10.0 and moved < 0.01 * path


def test_files_read_back_with_meshio(run, tmp_path):
    data = _data(run)
    pvd = write_vtk(data, tmp_path, "web")
    sets = ET.parse(pvd).getroot().find("Collection")
    files = [(float(d.get("timestep")), d.get("file")) for d in sets]
    assert [t for t, _ in files] == data["snapshots"]["times"]
    for k, (_, name) in enumerate(files):
        mesh = meshio.read(tmp_path / name)
        np.testing.assert_array_equal(mesh.points, np.asarray(data["snapshots"]["positions"][k]))
        assert [b.type for b in mesh.cells] == ["line"]
        np.testing.assert_array_equal(mesh.cells[0].data, data["snapshots"]["elements"])
        np.testing.assert_array_equal(mesh.cell_data["tension"][0], data["snapshots"]["tension"][k])


def test_a_result_without_the_new_fields_still_gives_positions_and_cells(run, tmp_path):
    """A result stored before the snapshots held tensions and contact states."""
    data = _data(run)
    old = {"snapshots": {k: data["snapshots"][k] for k in ("times", "positions", "elements")}}
    out = frames(old)
    assert len(out) == 6 and not out[0]["point_data"] and not out[0]["cell_data"]
    mesh = meshio.read(tmp_path / write_vtk(old, tmp_path, "old").name.replace(".pvd", "_0005.vtu"))
    np.testing.assert_array_equal(mesh.points, np.asarray(data["snapshots"]["positions"][5]))


def test_no_snapshots_is_an_error_naming_them():
    with pytest.raises(InvalidInput) as e:
        frames({"snapshots": {"times": [], "positions": [], "elements": []}})
    assert "snapshots" in str(e.value)
