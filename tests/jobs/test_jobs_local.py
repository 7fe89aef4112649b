"""The job API, the runner, the reaper and the sweep in one process, on SQLite files.

Real components throughout (FastAPI app, SQLAlchemy on a SQLite file, a SqliteHuey queue,
the FE and sizing cores); the runner is driven directly instead of through a consumer.
"""

from __future__ import annotations

import threading
import time

import pytest
from jobs_helpers import fe_params, sizing_params, wait_for

from spinweb.jobs.queue import pending_ids


def locs(r) -> list[list]:
    return [e["loc"] for e in r.json()["detail"]]


# -- submission: validation and limits ------------------------------------------------------


def test_submit_answers_202_with_location_and_queued(local):
    r = local.client.post("/api/v1/jobs", json={"kind": "fe", "params": fe_params()})
    assert r.status_code == 202
    body = r.json()
    assert set(body) == {"id", "status"} and body["status"] == "queued"
    assert r.headers["location"] == f"/api/v1/jobs/{body['id']}"
    job = local.job(body["id"])
    assert job["kind"] == "fe" and job["status"] == "queued" and job["progress"] == 0
    assert job["estimate"]["nodes"] == 81 and job["estimate"]["node_steps"] > 0
    assert job["created_at"].endswith("Z") and job["started_at"] is None
    assert body["id"] in pending_ids(local.huey)  # the message is in the queue


@pytest.mark.parametrize(
    ("body", "loc", "words"),
    [
        ({"kind": "fe", "params": fe_params(mesh_width=3.0)}, ["params", "mesh_width"], "even"),
        (
            {"kind": "fe", "params": {**fe_params(), "cable": {"density": -1}}},
            ["params", "cable", "density"],
            "",
        ),
        (
            {"kind": "fe", "params": {**fe_params(), "simulation": {"t_end": 0}}},
            ["params", "simulation", "t_end"],
            "",
        ),
        ({"kind": "fe", "params": {"control": {"law": "none"}}}, ["params", "system"], "required"),
        (
            {"kind": "sizing", "params": {**sizing_params(), "hub_radius": [2.0, 60.0]}},
            ["params", "hub_radius", 1],
            "arm length",
        ),
        (
            {"kind": "sizing", "params": {**sizing_params(), "omega_max": []}},
            ["params", "omega_max"],
            "",
        ),
        (
            {"kind": "sizing", "params": {**sizing_params(), "tolerance": 2}},
            ["params", "tolerance"],
            "",
        ),
        (
            {"kind": "fe_ensemble", "params": {"fe": fe_params(), "members": 0}},
            ["params", "members"],
            "greater than or equal to 1",
        ),
        (
            {"kind": "fe_ensemble", "params": {"fe": fe_params(), "perturbation": 0.5}},
            ["params", "perturbation"],
            "less than or equal to 0.001",
        ),
        (
            {"kind": "fe_ensemble", "params": {"fe": fe_params(mesh_width=3.0)}},
            ["params", "fe", "mesh_width"],
            "even",
        ),
        ({"kind": "fe_ensemble", "params": {"members": 2}}, ["params", "fe"], "Field required"),
        (
            {"kind": "fe_ensemble", "params": {"fe": fe_params(), "seed": 1}},
            ["params", "seed"],
            "Extra",
        ),
        ({"kind": "dft", "params": {}}, ["kind"], ""),
        ({"kind": "fe"}, ["params"], ""),
        ({"kind": "fe", "params": fe_params(), "priority": 1}, ["priority"], ""),
    ],
)
def test_bad_params_answer_422_naming_the_field(local, body, loc, words):
    r = local.client.post("/api/v1/jobs", json=body)
    assert r.status_code == 422, r.text
    assert ["body", *loc] in locs(r), r.json()
    assert words in " ".join(e["msg"] for e in r.json()["detail"])
    assert local.store.count() == 0  # nothing was queued


def test_fe_problem_size_limit_shows_the_estimate(local):
    loc = local.make(max_fe_node_steps=1e6)
    r = loc.client.post("/api/v1/jobs", json={"kind": "fe", "params": fe_params(t_end=20)})
    assert r.status_code == 422
    (err,) = r.json()["detail"]
    assert err["loc"] == ["body", "params"] and err["type"] == "too_large"
    assert "SPINWEB_MAX_FE_NODE_STEPS" in err["msg"] and "81 nodes" in err["msg"]
    est = err["ctx"]["estimate"]
    assert est["nodes"] == 81 and est["node_steps"] == 81 * est["steps"] > 1e6
    assert f"{est['node_steps']:.3g}" in err["msg"]


def test_queue_limit_refuses_with_429_naming_the_setting(local):
    loc = local.make(max_queued_jobs=2)
    for _ in range(2):
        loc.submit("fe", fe_params())
    r = loc.client.post("/api/v1/jobs", json={"kind": "fe", "params": fe_params()})
    assert r.status_code == 429  # the client may retry the same body: not a 422
    assert int(r.headers["retry-after"]) > 0
    assert "SPINWEB_MAX_QUEUED_JOBS = 2" in r.json()["detail"]
    assert loc.store.count() == 2


def test_list_filters_and_pages(local):
    ids = [local.submit("fe", fe_params()) for _ in range(3)]
    sz = local.submit("sizing", sizing_params(1, 1))
    local.client.post(f"/api/v1/jobs/{ids[0]}/cancel")
    r = local.client.get("/api/v1/jobs", params={"limit": 2})
    assert r.status_code == 200
    page = r.json()
    assert page["count"] == 4 and len(page["data"]) == 2
    assert [j["id"] for j in page["data"]] == [sz, ids[2]]  # newest first
    page2 = local.client.get("/api/v1/jobs", params={"limit": 2, "offset": 2}).json()
    assert [j["id"] for j in page2["data"]] == [ids[1], ids[0]]
    fe_only = local.client.get("/api/v1/jobs", params={"kind": "fe"}).json()
    assert fe_only["count"] == 3
    queued_fe = local.client.get("/api/v1/jobs", params={"kind": "fe", "status": "queued"})
    assert queued_fe.json()["count"] == 2
    two = local.client.get("/api/v1/jobs?status=queued&status=cancelled").json()
    assert two["count"] == 4
    assert local.client.get("/api/v1/jobs", params={"status": "lost"}).status_code == 422
    assert local.client.get("/api/v1/jobs", params={"limit": 0}).status_code == 422


def test_unknown_job_is_404_and_unfinished_result_409(local):
    for path in ("", "/result", "/events"):
        assert local.client.get(f"/api/v1/jobs/nope{path}").status_code == 404
    assert local.client.post("/api/v1/jobs/nope/cancel").status_code == 404
    jid = local.submit("fe", fe_params())
    r = local.client.get(f"/api/v1/jobs/{jid}/result")
    assert r.status_code == 409 and "queued" in r.json()["detail"]


def test_fe_ensemble_size_limit_counts_every_member(local):
    loc = local.make(max_fe_node_steps=1e6)
    one = loc.client.post("/api/v1/jobs", json={"kind": "fe", "params": fe_params(t_end=2)})
    assert one.status_code == 202  # one member fits
    body = {"kind": "fe_ensemble", "params": {"fe": fe_params(t_end=2), "members": 16}}
    r = loc.client.post("/api/v1/jobs", json=body)
    assert r.status_code == 422
    (err,) = r.json()["detail"]
    assert err["loc"] == ["body", "params", "fe"] and err["type"] == "too_large"
    assert "16 members" in err["msg"] and err["ctx"]["estimate"]["members"] == 16


# -- running: the runner, in process ---------------------------------------------------------


def test_runner_runs_an_fe_ensemble_to_results(local):
    jid = local.submit("fe_ensemble", {"fe": fe_params(t_end=4, samples=21), "members": 3})
    job = local.job(jid)
    assert job["kind"] == "fe_ensemble" and job["estimate"]["members"] == 3
    assert local.runner.run(jid) is None  # fanned out: one task per member
    for t in local.store.tasks(jid):
        assert local.runner.run_task(t.id) == "succeeded"
    assert local.runner.run(jid) == "succeeded"  # the aggregate
    detail = local.client.get(f"/api/v1/jobs/{jid}").json()
    assert detail["params"]["perturbation"] == 1e-9  # the default, stored with the job
    res = local.client.get(f"/api/v1/jobs/{jid}/result").json()
    assert res["status"] == "succeeded" and len(res["members"]) == 3
    assert [m["member"] for m in res["members"]] == [0, 1, 2]
    assert len(res["series"]["taut_fraction"]) == 3 and len(res["series"]["t"]) == 21
    csv = local.client.get(f"/api/v1/jobs/{jid}/result", params={"format": "csv"}).text
    assert (
        csv.splitlines()[0].startswith("member,omega_0 [rad/s],status")
        and len(csv.splitlines()) == 4
    )
    listed = local.client.get("/api/v1/jobs", params={"kind": "fe_ensemble"}).json()
    assert [j["id"] for j in listed["data"]] == [jid]


def test_runner_runs_fe_and_sizing_to_results(local):
    fe_id = local.submit("fe", fe_params(t_end=10, samples=21))
    sz_id = local.submit("sizing", sizing_params(2, 2))
    assert local.runner.run(fe_id) == "succeeded"
    assert local.runner.run(sz_id) == "succeeded"
    fe_job = local.job(fe_id)
    assert fe_job["progress"] == 1.0 and fe_job["attempts"] == 1 and fe_job["result_available"]
    assert fe_job["finished_at"] >= fe_job["started_at"] >= fe_job["created_at"]
    res = local.client.get(f"/api/v1/jobs/{fe_id}/result").json()
    assert res["status"] == "succeeded" and len(res["t"]) == 21 and "summary" in res
    csv = local.client.get(f"/api/v1/jobs/{fe_id}/result", params={"format": "csv"})
    assert csv.headers["content-type"].startswith("text/csv")
    lines = csv.text.strip().splitlines()
    assert lines[0].startswith("t [s],arm_length [m],") and len(lines) == 22
    cells = local.client.get(f"/api/v1/jobs/{sz_id}/result").json()["cells"]
    assert len(cells) == 4 and all(c["found"] for c in cells)
    rows = local.client.get(f"/api/v1/jobs/{sz_id}/result?format=csv").text.splitlines()
    assert (
        rows[0].startswith("omega_max [rad/s],hub_radius [m],found,torque_max [N m]")
        and len(rows) == 5
    )
    # a duplicate message for a finished job runs nothing
    assert local.runner.run(fe_id) is None
    assert local.job(fe_id)["attempts"] == 1


def test_one_request_gives_one_run_through_rest_cli_and_python(local, tmp_path, capsys):
    """One source of FE defaults: the shortest request (system, control, a short t_end)
    through the REST job, ``spinweb fe`` and ``fe.run()`` is validated into the same params,
    every optional field from ``params.defaults`` (the recommended model: damped, Coulomb
    friction), and gives the same run, bit for bit."""
    import json

    from spinweb.cli import main
    from spinweb.core import fe
    from spinweb.core.fe.params import defaults

    req = {
        "system": fe_params()["system"],
        "control": {"law": "droop", "torque_max": 5.0, "omega_max": 2.0},
        "simulation": {"t_end": 3.0, "samples": 31},
    }
    expected = fe.FEParams.from_dict(req).as_dict()
    D = defaults("one_step")
    for key in ("damping", "mass_damping", "contact_friction", "cfl", "mesh_width", "fold"):
        assert expected[key] == D[key], key
    assert (expected["damping"], expected["contact_friction"]) == (0.05, 0.3)

    py = fe.run(req).to_dict()

    f, out = tmp_path / "req.json", tmp_path / "out.json"
    f.write_text(json.dumps(req))
    assert main(["fe", str(f), "-o", str(out)]) == 0
    cli = json.loads(out.read_text())

    jid = local.submit("fe", req)
    # stored validated (the request's defaults filled in), it gives the same core params
    assert fe.FEParams.from_dict(local.job(jid)["params"]).as_dict() == expected
    assert local.runner.run(jid) == "succeeded"
    rest = local.client.get(f"/api/v1/jobs/{jid}/result").json()

    for res in (py, cli, rest):
        assert res["status"] == "succeeded"
        assert res["inputs"] == json.loads(json.dumps(expected))
        for key in ("omega_hub", "arm_length", "energy_balance", "momentum_balance"):
            assert res[key] == py[key], key
        assert res["summary"]["energy_dissipated_final"] == py["summary"]["energy_dissipated_final"]
        assert res["warnings"] == py["warnings"]
    err = capsys.readouterr().err
    assert all(f"warning: {w}" in err for w in py["warnings"])  # the CLI prints them


def test_cancelled_queued_job_never_starts(local):
    jid = local.submit("fe", fe_params())
    r = local.client.post(f"/api/v1/jobs/{jid}/cancel")
    assert r.status_code == 202 and r.json() == {"id": jid, "status": "cancelled"}
    assert local.client.post(f"/api/v1/jobs/{jid}/cancel").status_code == 202  # idempotent
    assert local.runner.run(jid) is None  # its message arrives: dropped
    job = local.job(jid)
    assert job["status"] == "cancelled" and job["attempts"] == 0 and job["started_at"] is None
    r = local.client.get(f"/api/v1/jobs/{jid}/result")
    assert r.status_code == 409 and "without a result" in r.json()["detail"]


def _run_in_thread(local, job_id):
    out = {}
    t = threading.Thread(target=lambda: out.setdefault("status", local.runner.run(job_id)))
    t.start()
    wait_for(lambda: local.job(job_id)["status"] == "running", 30, what="running")
    return t, out


def test_running_job_cancels_within_seconds(local):
    jid = local.submit("fe", fe_params(t_end=3000, samples=301))  # ~30 s if not cancelled
    t, out = _run_in_thread(local, jid)
    wait_for(lambda: local.job(jid)["progress"] > 0, 20, what="progress")
    t0 = time.monotonic()
    assert local.client.post(f"/api/v1/jobs/{jid}/cancel").json()["status"] == "running"
    t.join(10)
    assert not t.is_alive() and out["status"] == "cancelled"
    assert time.monotonic() - t0 < 3.0
    job = local.job(jid)
    assert job["status"] == "cancelled" and job["cancel_requested"]
    assert "cancelled while running" in job["message"]
    part = local.client.get(f"/api/v1/jobs/{jid}/result").json()  # the series so far
    assert part["status"] == "cancelled" and 1 < len(part["t"]) < 301
    assert local.client.post(f"/api/v1/jobs/{jid}/cancel").status_code == 202


def test_wall_time_limit_fails_the_job_naming_the_limit(local):
    loc = local.make(job_time_limit=1.0)
    jid = loc.submit("fe", fe_params(t_end=3000, samples=301))
    t0 = time.monotonic()
    assert loc.runner.run(jid) == "failed"
    assert time.monotonic() - t0 < 5.0
    job = loc.job(jid)
    assert "wall-time limit of 1 s" in job["error"] and "SPINWEB_JOB_TIME_LIMIT" in job["error"]


def test_result_that_cannot_be_stored_fails_with_the_reason(local):
    loc = local.make(max_result_bytes=1000)
    jid = loc.submit("fe", fe_params(t_end=5, samples=11))
    assert loc.runner.run(jid) == "failed"
    job = loc.job(jid)
    assert "the result could not be stored" in job["error"]
    assert "SPINWEB_MAX_RESULT_BYTES = 1000" in job["error"]
    assert not job["result_available"]
    assert loc.client.get(f"/api/v1/jobs/{jid}/result").status_code == 409


def test_worker_shutdown_gives_the_running_job_back(local):
    jid = local.submit("fe", fe_params(t_end=3000, samples=301))
    local.huey.storage.flush_queue()  # its message was taken
    t, out = _run_in_thread(local, jid)
    local.runner.shutdown(wait=10)
    t.join(10)
    assert out["status"] is None
    job = local.job(jid)
    assert job["status"] == "queued" and job["attempts"] == 0
    assert "shut down" in job["message"] and "released" in job["history"][-1]["ended"]
    assert jid in pending_ids(local.huey)  # and its message is back for another worker


# -- nothing lost: reaper and sweep ---------------------------------------------------------


def test_reaper_retries_then_fails_a_job_without_heartbeat(local):
    from spinweb.jobs.maintenance import reap

    jid = local.submit("fe", fe_params())
    local.huey.storage.flush_queue()
    token, _ = local.store.claim(jid, "ghost-1:1")  # a worker that then dies: no heartbeat
    assert reap(local.store, local.huey, 1.0) == []  # not silent long enough yet
    time.sleep(1.2)
    (r,) = reap(local.store, local.huey, 1.0)
    assert r.action == "retried" and "ghost-1:1 was lost" in r.reason
    job = local.job(jid)
    assert job["status"] == "queued" and "attempt 1 of 2" in job["message"]
    assert jid in pending_ids(local.huey)  # enqueued again
    # the lost attempt cannot come back: its token is void
    assert local.store.heartbeat(jid, token, 0.5, "late") == (False, False)
    assert not local.store.finish(jid, token, "succeeded", result_json="{}")
    # the second (last) attempt dies too: failed, with the reason
    local.huey.storage.flush_queue()
    local.store.claim(jid, "ghost-2:2")
    time.sleep(1.2)
    (r,) = reap(local.store, local.huey, 1.0)
    assert r.action == "failed"
    job = local.job(jid)
    assert job["status"] == "failed" and job["attempts"] == 2
    assert "worker ghost-2:2 was lost: no heartbeat" in job["error"]
    assert "SPINWEB_JOB_MAX_ATTEMPTS = 2" in job["error"]
    assert [h["worker"] for h in job["history"]] == ["ghost-1:1", "ghost-2:2"]
    assert reap(local.store, local.huey, 1.0) == []  # ends once


def test_sweep_enqueues_a_queued_job_whose_message_is_gone(local):
    from spinweb.jobs.maintenance import sweep

    jid = local.submit("fe", fe_params())
    assert sweep(local.store, local.huey, 0.0) == []  # its message is there
    local.huey.storage.flush_queue()  # e.g. a broker restarted without persistence
    assert sweep(local.store, local.huey, 60.0) == []  # not yet: too recent
    assert sweep(local.store, local.huey, 0.0) == [jid]
    assert jid in pending_ids(local.huey)
    assert local.runner.run(jid) == "succeeded"


# -- the API's edges ----------------------------------------------------------------------


def test_api_key_protects_the_job_routes(local):
    loc = local.make(api_key="s3cret")
    assert loc.client.get("/api/v1/jobs").status_code == 401
    body = {"kind": "fe", "params": fe_params()}
    assert loc.client.post("/api/v1/jobs", json=body).status_code == 401
    r = loc.client.post("/api/v1/jobs", json=body, headers={"X-API-Key": "s3cret"})
    assert r.status_code == 202


def test_database_down_is_503_not_500(local):
    loc = local.make(database_url="postgresql://nobody@127.0.0.1:1/none")
    r = loc.client.get("/api/v1/jobs")
    assert r.status_code == 503 and "job database" in r.json()["detail"]
    r = loc.client.post("/api/v1/jobs", json={"kind": "fe", "params": fe_params()})
    assert r.status_code == 503


def test_openapi_documents_the_job_routes(local):
    spec = local.client.get("/openapi.json").json()
    paths = spec["paths"]
    for path in ("/api/v1/jobs", "/api/v1/jobs/{job_id}", "/api/v1/jobs/{job_id}/result",
                 "/api/v1/jobs/{job_id}/cancel", "/api/v1/jobs/{job_id}/events"):  # fmt: skip
        assert path in paths, path
    assert "202" in paths["/api/v1/jobs"]["post"]["responses"]


def test_fe_result_as_vtk_zip_reads_back_with_meshio(local, tmp_path):
    """``GET /jobs/{id}/result?format=vtk``: a zip of the ParaView series; meshio reads back
    the stored result's node positions and connectivity at the .pvd's times. Kinds without
    snapshots are 422 at the query's format; an unfinished job 409."""
    import io
    import xml.etree.ElementTree as ET
    import zipfile

    import meshio
    import numpy as np

    fe_id = local.submit("fe", fe_params(t_end=10, samples=21))
    r = local.client.get(f"/api/v1/jobs/{fe_id}/result", params={"format": "vtk"})
    assert r.status_code == 409 and "queued" in r.json()["detail"]
    assert local.runner.run(fe_id) == "succeeded"
    r = local.client.get(f"/api/v1/jobs/{fe_id}/result", params={"format": "vtk"})
    assert r.status_code == 200 and r.headers["content-type"] == "application/zip"
    assert f'filename="job-{fe_id}-vtk.zip"' in r.headers["content-disposition"]
    name = f"job-{fe_id}"
    with zipfile.ZipFile(io.BytesIO(r.content)) as z:
        assert sorted(z.namelist()) == [f"{name}/{name}.pvd"] + [
            f"{name}/{name}_{k:04d}.vtu" for k in range(3)
        ]
        z.extractall(tmp_path)
    snaps = local.client.get(f"/api/v1/jobs/{fe_id}/result").json()["snapshots"]
    sets = ET.parse(tmp_path / name / f"{name}.pvd").getroot().find("Collection")
    assert [float(d.get("timestep")) for d in sets] == snaps["times"] == [0.0, 5.0, 10.0]
    for k, d in enumerate(sets):
        mesh = meshio.read(tmp_path / name / d.get("file"))
        np.testing.assert_array_equal(mesh.points, np.asarray(snaps["positions"][k]))
        np.testing.assert_array_equal(mesh.cells[0].data, np.asarray(snaps["elements"]))
        np.testing.assert_array_equal(mesh.cell_data["tension"][0], snaps["tension"][k])
    sz_id = local.submit("sizing", sizing_params(1, 1))
    assert local.runner.run(sz_id) == "succeeded"
    r = local.client.get(f"/api/v1/jobs/{sz_id}/result", params={"format": "vtk"})
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["query", "format"]
    assert "only fe jobs" in r.json()["detail"][0]["msg"]
