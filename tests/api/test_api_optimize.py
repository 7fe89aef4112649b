"""POST /api/v1/control/optimize: the shortest request, its answer against the least droop
law and the cached table of the FE replay, the 422s, the size limit and the CSV table.

About 25 s on the 2-core machine (one 20-knot optimisation, two small droop-parameter ones).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from api_helpers import locs, make_client

from spinweb.api import create_app
from spinweb.core.sizing import judge_run
from spinweb.core.system import System
from spinweb.settings import Settings

URL = "/api/v1/control/optimize"
PI_10 = math.pi / 10.0
# the system's required fields only: the paper's cell (the default arm model, lagrange)
SYSTEM = {"hub_mass": 100.0, "hub_radius": 6.3, "web_side": 100.0, "web_mass": 122.0,
          "corner_mass": 1.0}  # fmt: skip
CACHED = Path(__file__).resolve().parents[1] / "core" / "optimal_fe_table.json"
TOL = 1e-3  # the optimiser's feasibility tolerance, relative to each constraint's scale


@pytest.fixture(scope="module")
def shortest(client):
    r = client.post(URL, json={"system": SYSTEM, "omega_0": PI_10})
    assert r.status_code == 200, r.text
    return r.json()


def test_shortest_request_beats_the_least_droop_law_within_its_limits(shortest):
    """Without limits the problem is the least hub energy under the least droop law's own
    figures (the sizing search's cell); the answer meets them on its replay and needs less
    hub energy and no more torque than that law."""
    r = shortest
    assert r["status"] == "succeeded" and r["code"] == 0 and r["failure"] is None, r["message"]
    assert r["objective"] == "energy_hub" and r["arm_model"] == "lagrange"
    ref = r["reference"]
    assert ref["source"] == "least_droop" and ref["control"]["law"] == "droop"
    lim = r["limits"]
    s = ref["summary"]
    assert lim["torque_max"] == pytest.approx(s["torque_peak"])
    assert lim["power_max"] == pytest.approx(s["power_hub_peak"])
    assert lim["t_deployed_max"] == pytest.approx(s["t_deployed"])
    assert lim["omega_margin"] == pytest.approx(PI_10 / 20)
    rep = r["replay"]
    assert rep["t_deployed"] <= lim["t_deployed_max"] * (1 + TOL)
    assert rep["torque_peak"] <= lim["torque_max"] * (1 + TOL)
    assert rep["power_hub_peak"] <= lim["power_max"] * (1 + TOL)
    assert rep["omega_hub_min"] >= lim["omega_margin"] - TOL * PI_10
    assert rep["sizing_outcome"] == "success"  # the sizing search's own test passes
    assert r["fun"] == pytest.approx(rep["energy_hub"])
    assert r["fun"] < 0.5 * s["energy_hub"]  # 268 J against 1143 J
    assert r["history"][0] > r["history"][-1] == pytest.approx(r["fun"], rel=1e-6)
    assert r["model_runs"] > r["iterations"] > 0
    assert len(r["run"]["t"]) == 1001


def test_the_optimal_law_pasted_into_an_analytical_request_gives_the_same_run(client, shortest):
    """``control`` is a request's control: the analytical endpoint runs it to the replay's
    figures (the table law through the request model, the packing and the kernel)."""
    r = shortest
    c = r["control"]
    assert c["law"] == "table" and c["table_variable"] == "time" and len(c["knots"]) == 20
    body = {
        "system": SYSTEM,
        "control": c,
        "simulation": {"t_end": r["problem"]["t_end"], "omega_0": PI_10, "samples": 2001},
    }
    a = client.post("/api/v1/analytical/simulate", json=body)
    assert a.status_code == 200, a.text
    s = a.json()["summary"]
    assert s["energy_hub"] == pytest.approx(r["replay"]["energy_hub"], rel=1e-6)
    assert s["t_deployed"] == pytest.approx(r["replay"]["t_deployed"], rel=1e-6)
    assert s["omega_hub_min"] == pytest.approx(r["replay"]["omega_hub_min"], rel=1e-4)


def test_cached_table_of_the_fe_replay_is_still_the_optimum(shortest):
    """tests/core/optimal_fe_table.json (the table docs/optimal.md runs in the FE model) is the
    optimum of this request: if the optimiser's answer moves, run
    ``python tests/core/make_optimal_fe.py --refresh`` and update the docs' FE figures."""
    cached = json.loads(CACHED.read_text())
    assert cached["request"]["limits_from"] == "least_droop"
    assert cached["request"]["system"]["arm_model"] == shortest["arm_model"]
    assert shortest["fun"] == pytest.approx(cached["fun"], rel=1e-4)
    scale = shortest["limits"]["torque_max"]
    got, want = shortest["control"], cached["control"]
    assert got["knots"] == pytest.approx(want["knots"], rel=1e-9)
    pairs = zip(got["knot_torques"], want["knot_torques"], strict=True)
    assert max(abs(a - b) for a, b in pairs) < TOL * scale


SMALL = {  # two droop parameters: a few dozen model runs
    "system": {**SYSTEM, "arm_model": "paper"},
    "omega_0": PI_10,
    "variables": "droop",
    "droop": {"law": "droop", "torque_max": 80.0, "omega_max": PI_10},
    "limits": {"torque_max": 200.0, "t_deployed_max": 80.0},
}


def test_own_limits_and_the_table_as_csv(client):
    r = client.post(URL, json=SMALL)
    assert r.status_code == 200, r.text
    d = r.json()
    assert d["status"] == "succeeded", d["message"]
    assert d["reference"] is None and d["table"] is None and d["control"]["law"] == "droop"
    # the deadline is slack (70.7 s of 80 s): the hub margin binds, and the least-energy
    # M_max is the sizing search's least one (60.9 N m), checked with the sizing test itself
    active = {c["constraint"] for c in d["constraints"] if c["active"]}
    assert "omega_margin" in active and "deployment_time" not in active
    m = d["control"]["torque_max"]
    system = System(**SMALL["system"])
    assert judge_run(system, PI_10, m * (1 + 2e-3)) == "success"
    assert judge_run(system, PI_10, m * (1 - 1e-2)) != "success"
    csv = client.post(URL, params={"format": "csv"}, json=SMALL)
    assert csv.status_code == 200 and csv.headers["content-type"].startswith("text/csv")
    assert len(csv.text.strip().splitlines()) >= 2


@pytest.mark.parametrize(
    "change, loc, words",
    [
        ({"limits": {"torque_max": 300.0}}, ["body", "limits", "t_deployed_max"], "required"),
        ({"limits": {"torque_max": -1.0}}, ["body", "limits", "torque_max"], "greater than"),
        ({"table": {"knots": 1}}, ["body", "table", "knots"], "greater than or equal"),
        ({"omega_0": 0.0}, ["body", "omega_0"], "greater than"),
        ({"objective": "fuel"}, ["body", "objective"], "energy_hub"),
        (
            {"limits_from": "least_droop", "initial": {"law": "table", "knots": [0, 2, 1],
                                                       "knot_torques": [1, 2, 3]}},
            ["body", "initial", "knots", 2],
            "greater than",
        ),
        ({"initial_torques": [1.0, 2.0]}, ["body", "initial_torques"], "one torque per knot"),
        (
            {"initial_torques": [1.0, 2.0], "initial": {"law": "none"}},
            ["body", "initial_torques"],
            "not be given with initial",
        ),
    ],
)  # fmt: skip
def test_bad_input_is_422_at_the_field(client, change, loc, words):
    r = client.post(URL, json={"system": SYSTEM, "omega_0": PI_10, **change})
    assert r.status_code == 422, r.text
    assert loc in locs(r), r.json()
    msg = next(e["msg"] for e in r.json()["detail"] if e["loc"] == loc)
    assert words in msg, msg


def test_more_variables_than_the_setting_is_422_that_names_the_job_kind():
    app = create_app(Settings(api_key=None, max_optimize_variables=10))
    with make_client(app) as c:
        r = c.post(URL, json={"system": SYSTEM, "omega_0": PI_10, "table": {"knots": 11}})
    assert r.status_code == 422
    (e,) = r.json()["detail"]
    assert e["loc"] == ["body", "table", "knots"] and e["type"] == "too_many_variables"
    assert "'optimize'" in e["msg"] and "SPINWEB_MAX_OPTIMIZE_VARIABLES" in e["msg"]
