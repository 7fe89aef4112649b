"""POST /api/v1/sizing/torque-power and /sizing/mission."""

from __future__ import annotations

import copy
import json
import math

import pytest
from api_helpers import locs, make_client

from spinweb.api import create_app
from spinweb.core.sizing import judge_run
from spinweb.core.system import System
from spinweb.schemas import MISSION_EXAMPLE, SIZING_EXAMPLE
from spinweb.settings import Settings

URL = "/api/v1/sizing/torque-power"
MISSION = "/api/v1/sizing/mission"


def small(**changes):
    body = copy.deepcopy(SIZING_EXAMPLE)
    body.update(omega_max=[0.1, 0.2], hub_radius=[4.0, 6.3])
    body.update(changes)
    return body


def test_torque_power_grid(client):
    body = small()
    r = client.post(URL, json=body)
    assert r.status_code == 200, r.text
    assert r.json()["arm_model"] == body["system"]["arm_model"] == "paper"  # Fig. 14's model
    cells = r.json()["cells"]
    assert [(c["omega_max"], c["hub_radius"]) for c in cells] == [
        (0.1, 4.0),
        (0.1, 6.3),
        (0.2, 4.0),
        (0.2, 6.3),
    ]
    for c in cells:
        assert c["found"] and c["monotone"]
        # the returned torque is a success, checked with the core directly on the same system
        system = System(**{**body["system"], "hub_radius": c["hub_radius"]})
        assert judge_run(system, c["omega_max"], c["torque_max"]) == "success"
        assert judge_run(system, c["omega_max"], 0.99 * c["torque_max"]) != "success"
        for key in ("t_deployed", "power_hub_peak", "power_flywheel_peak", "energy_hub"):
            assert c[key] > 0


def test_flywheel_sized_per_cell(client):
    fw = {
        "material": {"density": 4450, "poisson_ratio": 0.33, "ultimate_strength": 9e8},
        "radius": 0.4,
        "safety_factor": 1.3,
        "omega_web_final": 0.02,
    }
    r = client.post(URL, json=small(flywheel=fw, omega_max=[0.1], hub_radius=[2.0, 6.3]))
    assert r.status_code == 200, r.text
    J = [c["flywheel_inertia"] for c in r.json()["cells"]]
    assert J[0] < J[1]  # J_s1 grows with the hub radius (J_h = m_h r_h^2 / 2)


@pytest.mark.parametrize(
    ("changes", "loc"),
    [
        ({"omega_max": []}, ["body", "omega_max"]),
        ({"hub_radius": []}, ["body", "hub_radius"]),
        ({"omega_max": [0.1, 0.0]}, ["body", "omega_max", 1]),
        ({"omega_max": [-0.1]}, ["body", "omega_max", 0]),
        ({"hub_radius": [1.0, -2.0]}, ["body", "hub_radius", 1]),
        ({"hub_radius": [1.0, 60.0]}, ["body", "hub_radius", 1]),
        ({"omega_max": [1e9]}, ["body", "omega_max", 0]),
        ({"omega_max": ["fast"]}, ["body", "omega_max", 0]),
        ({"tolerance": 0.0}, ["body", "tolerance"]),
        ({"criteria": {"deployed_fraction": 1.2}}, ["body", "criteria", "deployed_fraction"]),
        ({"flywheel": {}}, ["body", "flywheel"]),
        ({"grid": [1]}, ["body", "grid"]),
    ],
)
def test_bad_grids(client, changes, loc):
    r = client.post(URL, json=small(**changes))
    assert r.status_code == 422, r.text
    assert loc in locs(r)


@pytest.mark.parametrize("text", ["[NaN]", "[Infinity]", "[1e999]"])
def test_non_finite_grid_values(client, text):
    system = json.dumps(SIZING_EXAMPLE["system"])
    raw = f'{{"system": {system}, "omega_max": {text}, "hub_radius": [1.0]}}'
    r = client.post(URL, content=raw, headers={"content-type": "application/json"})
    assert r.status_code == 422
    assert any(loc[:2] == ["body", "omega_max"] for loc in locs(r))


def test_cell_limit_names_the_limit():
    app = create_app(Settings(api_key=None, max_sizing_cells=3))
    with make_client(app) as c:
        r = c.post(URL, json=small())  # 4 cells
        assert r.status_code == 422
        (err,) = r.json()["detail"]
        assert err["type"] == "too_many_cells" and err["ctx"]["limit"] == 3
        assert "3" in err["msg"] and "job" in err["msg"]
        r = c.post(URL, json=small(omega_max=[0.1]))  # 2 cells
        assert r.status_code == 200


def test_mission_example(client):
    r = client.post(MISSION, json=MISSION_EXAMPLE)
    assert r.status_code == 200, r.text
    d = r.json()
    rec = d["recommended"]
    assert rec["feasible"] and d["feasible_count"] >= 1
    feas = [c for c in d["candidates"] if c["feasible"]]
    assert rec["energy_hub"] == min(c["energy_hub"] for c in feas)
    for c in d["candidates"]:
        if not c["feasible"]:
            assert c["binding_limit"] in {v["limit"] for v in c["violations"]}
        assert c["flywheel_thickness_min"] > 0 and c["flywheel_mass"] > 0


def test_mission_infeasible(client):
    body = copy.deepcopy(MISSION_EXAMPLE)
    body["requirements"]["torque_limit"] = 1e-6
    body["omega_max"] = [0.1]
    r = client.post(MISSION, json=body)
    assert r.status_code == 200
    d = r.json()
    assert d["recommended"] is None and d["feasible_count"] == 0
    assert {c["binding_limit"] for c in d["candidates"]} == {"torque_limit"}


@pytest.mark.parametrize(
    ("path", "value", "loc"),
    [
        (("requirements", "t_deployed_max"), 0.0, ["body", "requirements", "t_deployed_max"]),
        (("requirements", "rank_by"), "mass", ["body", "requirements", "rank_by"]),
        (("requirements", "t_deployed_min"), 1e6, ["body", "requirements", "t_deployed_min"]),
        (("flywheel", "radius"), -1.0, ["body", "flywheel", "radius"]),
    ],
)
def test_mission_bad_input(client, path, value, loc):
    body = copy.deepcopy(MISSION_EXAMPLE)
    body[path[0]][path[1]] = value
    body["omega_max"] = [0.1]
    r = client.post(MISSION, json=body)
    assert r.status_code == 422, r.text
    assert loc in locs(r)


def test_schema_documents_units(client):
    spec = client.get("/openapi.json").json()["components"]["schemas"]
    for name in ("SizingRequest", "CriteriaSpec", "Requirements", "SizingCell"):
        for field, prop in spec[name]["properties"].items():
            nested = "$ref" in prop or any("$ref" in a for a in prop.get("anyOf", []))
            if prop.get("type") == "array" and "$ref" in prop.get("items", {}):
                nested = True
            if not nested:  # objects document their own fields
                assert "[" in prop.get("description", ""), (name, field)
    assert math.isclose(spec["SizingRequest"]["examples"][0]["tolerance"], 1e-3)


REQUIRED_SYSTEM = {"hub_mass": 100, "hub_radius": 6.3, "web_side": 100, "web_mass": 122,
                   "corner_mass": 1}  # fmt: skip


def test_minimal_sizing_request_is_lagrange(client):
    """Only the required fields: the default arm model, named in the answer; at the paper's
    case (pi/10 rad/s, 6.3 m) it needs more than the paper's 126 N m."""
    body = {"system": REQUIRED_SYSTEM, "omega_max": [math.pi / 10], "hub_radius": [6.3]}
    r = client.post(URL, json=body)
    assert r.status_code == 200, r.text
    d = r.json()
    assert d["arm_model"] == "lagrange" and d["warnings"] == []
    (c,) = d["cells"]
    assert c["found"] and c["monotone"] and c["torque_max"] > 126.0
    assert judge_run(System(**REQUIRED_SYSTEM), c["omega_max"], c["torque_max"]) == "success"
    paper = client.post(URL, json={**body, "system": {**REQUIRED_SYSTEM, "arm_model": "paper"}})
    assert paper.json()["arm_model"] == "paper"
    assert paper.json()["cells"][0]["torque_max"] < 126.0 < c["torque_max"]


def test_minimal_mission_request_is_lagrange(client):
    body = {
        "system": REQUIRED_SYSTEM,
        "omega_max": [0.02, 0.05],
        "hub_radius": [6.3],
        "requirements": {"t_deployed_max": 600.0, "omega_web_final": 0.25 * 2 * math.pi / 60},
        "flywheel": {"material": MISSION_EXAMPLE["flywheel"]["material"], "radius": 0.4},
    }
    r = client.post(MISSION, json=body)
    assert r.status_code == 200, r.text
    d = r.json()
    assert d["arm_model"] == "lagrange"
    assert d["recommended"] is not None and d["recommended"]["feasible"]
    named = client.post(MISSION, json={**body, "system": {**REQUIRED_SYSTEM, "arm_model": "paper"}})
    assert named.json()["arm_model"] == "paper"
