"""GET /api/v1/fe/defaults (one source of the FE defaults, issue 12) and POST
/api/v1/jobs/estimate (the cost of a job before it is queued, issue 18 item 14)."""

from __future__ import annotations

import copy

import pytest
from api_helpers import make_client

from spinweb.api import create_app
from spinweb.core import fe
from spinweb.core.fe.params import FEParams, defaults
from spinweb.schemas.jobs import FE_JOB_EXAMPLE, SIZING_JOB_EXAMPLE
from spinweb.settings import Settings

PAPER = {
    "system": {"hub_mass": 100, "hub_radius": 6.3, "web_side": 100, "web_mass": 122,
               "corner_mass": 1, "arms": 4},
    "control": {"law": "droop", "torque_max": 126, "omega_max": 0.3141592653589793},
}  # fmt: skip


@pytest.mark.parametrize("deployment", ["one_step", "two_step", "arms"])
def test_defaults_are_the_cores_and_give_the_same_run(client, deployment):
    r = client.get(f"/api/v1/fe/defaults?deployment={deployment}")
    assert r.status_code == 200
    d = r.json()
    assert d == {**defaults(deployment), "deployment": deployment}
    short = {**copy.deepcopy(PAPER), "deployment": deployment}
    if deployment == "two_step":
        short["release_time"] = 90.0
    # every default sent explicitly (as the page does) is the same run as none sent
    full = {**d, **copy.deepcopy(short), "simulation": dict(d["simulation"])}
    assert FEParams.from_dict(full) == FEParams.from_dict(short)
    assert "contact_friction" in d  # null (sticking) or a number, never left out


def test_defaults_of_an_unknown_deployment_are_422(client):
    r = client.get("/api/v1/fe/defaults?deployment=three_step")
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["query", "deployment"]


def test_estimate_is_the_cores_and_queues_nothing():
    app = create_app(Settings(api_key=None))
    with make_client(app) as c:
        r = c.post("/api/v1/jobs/estimate", json=FE_JOB_EXAMPLE)
        assert r.status_code == 200, r.text
        body = r.json()
        assert body["kind"] == "fe" and body["max_fe_node_steps"] == Settings().max_fe_node_steps
        est = fe.estimate(FE_JOB_EXAMPLE["params"])
        assert body["estimate"] == pytest.approx(est)
        assert est["nodes"] == 81 and est["node_steps"] == 81 * est["steps"]
        r = c.post("/api/v1/jobs/estimate", json=SIZING_JOB_EXAMPLE)
        assert r.status_code == 200
        p = SIZING_JOB_EXAMPLE["params"]
        assert r.json()["estimate"] == {"cells": len(p["omega_max"]) * len(p["hub_radius"])}
    assert getattr(app.state, "jobs", None) is None  # no job database or queue was touched


def test_estimate_refuses_what_post_jobs_refuses():
    small = create_app(Settings(api_key=None, max_fe_node_steps=1e6))
    with make_client(small) as c:
        bad = {"kind": "fe", "params": {**FE_JOB_EXAMPLE["params"], "mesh_width": 3.0}}
        r = c.post("/api/v1/jobs/estimate", json=bad)
        assert r.status_code == 422
        assert r.json()["detail"][0]["loc"] == ["body", "params", "mesh_width"]
        assert "even integer" in r.json()["detail"][0]["msg"]
        r = c.post("/api/v1/jobs/estimate", json=FE_JOB_EXAMPLE)  # 9.2e6 node-steps > 1e6
        assert r.status_code == 422
        (e,) = r.json()["detail"]
        assert e["type"] == "too_large" and "SPINWEB_MAX_FE_NODE_STEPS" in e["msg"]
        assert e["ctx"]["estimate"]["nodes"] == 81
        r = c.post("/api/v1/jobs/estimate", json={"kind": "dft", "params": {}})
        assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "kind"]


def test_openapi_documents_the_new_routes(client):
    paths = client.get("/openapi.json").json()["paths"]
    assert "get" in paths["/api/v1/fe/defaults"]
    assert "post" in paths["/api/v1/jobs/estimate"]
