"""Dispersion jobs on the queue (docs/deploy.md, "Fan-out"): the members run as child tasks
on any worker, the job's progress is members done over members, a cancel stops every member,
a lost worker's chunk is run again, and the aggregate is made once from every member exactly
once: the same result as the study in one process.

In process (the runner, the store and a SQLite queue driven step by step) and on the compose
topology without containers (PostgreSQL, Redis, two ``spinweb worker`` processes)."""

from __future__ import annotations

import copy
import json
import os
import random
import signal
import threading
import time

import pytest
from jobs_helpers import wait_for, worker_pid

from spinweb import service
from spinweb.jobs.db import JobStore
from spinweb.jobs.maintenance import reap, sweep
from spinweb.jobs.queue import pending_ids
from spinweb.schemas.dispersion import PAPER_DROOP_STUDY
from spinweb.schemas.jobs import parse_job

AGGREGATE_KEYS = (
    "status",
    "message",
    "probability",
    "failures",
    "statistics",
    "statistics_success",
    "sensitivity",
    "methods",
    "units",
    "study",
)


def study(members: int = 64, **over) -> dict:
    """The paper's droop case at 66 N m under tolerances (docs/dispersion.md): 2-3 ms per
    member; some members fail (the hub slows down), most deploy."""
    st = copy.deepcopy(PAPER_DROOP_STUDY)
    st.update(members=members, **over)
    return st


def one_process(params: dict) -> dict:
    """The study in this process: the reference every queued run must equal."""
    req = parse_job({"kind": "dispersion", "params": params}).params
    return service.dispersion(req).to_dict()


def same_aggregate(a: dict, b: dict) -> None:
    for key in AGGREGATE_KEYS:
        assert a[key] == b[key], key


def csv_members(text: str) -> list[dict]:
    import csv
    import io

    return list(csv.DictReader(io.StringIO(text)))


# -- in process -----------------------------------------------------------------------------


def test_a_study_fans_out_into_tasks_and_aggregates_once_like_one_process(local):
    loc = local.make(dispersion_chunk=16)
    params = study(64)
    jid = loc.submit("dispersion", params)
    assert loc.job(jid)["estimate"] == {"model": "analytical", "members": 64}
    # the first attempt hands the job over to 4 tasks and returns at once
    assert loc.runner.run(jid) is None
    job = loc.job(jid)
    assert job["status"] == "running" and job["progress"] == 0.0 and job["attempts"] == 0
    assert "fanned out: 64 members in 4 tasks" in job["history"][0]["ended"]
    tasks = loc.store.tasks(jid)
    assert [(t.start, t.stop) for t in tasks] == [(0, 16), (16, 32), (32, 48), (48, 64)]
    assert {t.id for t in tasks} <= pending_ids(loc.huey)  # a message per task
    assert reap(loc.store, loc.huey, 0.0) == []  # a job waiting for its tasks is not reaped
    # the tasks, in any order: the progress is members done over members
    order = list(tasks)
    random.Random(3).shuffle(order)
    seen = []
    for t in order:
        assert loc.runner.run_task(t.id) == "succeeded"
        assert loc.runner.run_task(t.id) is None  # a duplicate message runs nothing
        seen.append(loc.job(jid)["progress"])
    assert seen == [0.25, 0.5, 0.75, 1.0]
    job = loc.job(jid)
    assert job["status"] == "queued" and "queued for the aggregate" in job["message"]
    assert jid in pending_ids(loc.huey)
    # the aggregate: an ordinary attempt, once
    assert loc.runner.run(jid) == "succeeded"
    assert loc.runner.run(jid) is None
    job = loc.job(jid)
    assert job["attempts"] == 1 and job["progress"] == 1.0
    res = loc.client.get(f"/api/v1/jobs/{jid}/result").json()
    same_aggregate(res, one_process(params))
    assert res["members_run"] == 64 and res["workers"] == {loc.runner.name: 64}
    assert "members" not in res  # the members are the CSV
    rows = csv_members(loc.client.get(f"/api/v1/jobs/{jid}/result?format=csv").text)
    assert [int(r["member"]) for r in rows] == list(range(64))
    assert {r["worker"] for r in rows} == {loc.runner.name}  # each member names its worker
    assert {r["failed"] for r in rows} <= {"", "hub_slow"}
    assert sum(r["success"] == "True" for r in rows) == res["probability"]["successes"]


def test_an_fe_study_runs_one_member_per_task(local):
    params = {
        "model": "fe",
        "base": copy.deepcopy(FE_SMALL),
        "dispersed": [{"path": "damping", "distribution": "uniform", "lower": 0.04, "upper": 0.06}],
        "members": 3,
        "criteria": {"omega_fraction": None, "coil_back": False, "taut_fraction": None},
    }
    jid = local.submit("dispersion", params)
    est = local.job(jid)["estimate"]
    assert est["model"] == "fe" and est["members"] == 3 and est["nodes"] == 81
    assert local.runner.run(jid) is None
    tasks = local.store.tasks(jid)
    assert [(t.start, t.stop) for t in tasks] == [(0, 1), (1, 2), (2, 3)]
    for t in tasks:
        assert local.runner.run_task(t.id) == "succeeded"
    assert local.runner.run(jid) == "succeeded"
    res = local.client.get(f"/api/v1/jobs/{jid}/result").json()
    same_aggregate(res, one_process(params))


FE_SMALL = {
    "system": {"hub_mass": 100.0, "hub_radius": 2.0, "web_side": 20.0, "web_mass": 2.0,
               "corner_mass": 0.1, "arms": 4},
    "control": {"law": "droop", "torque_max": 5.0, "omega_max": 2.0},
    "simulation": {"t_end": 3.0, "samples": 31},
    "mesh_width": 2.5,
    "snapshots": 0,
}  # fmt: skip
"""A 20 m web of 8 x 8 cells for 3 s: a fraction of a second per member."""


def test_cancel_stops_every_member(local):
    loc = local.make(dispersion_chunk=2000)
    jid = loc.submit("dispersion", study(8000))  # 4 tasks of 2000 members, ~5 s each
    assert loc.runner.run(jid) is None
    first, *queued = loc.store.tasks(jid)
    out = {}
    t = threading.Thread(target=lambda: out.setdefault("status", loc.runner.run_task(first.id)))
    t.start()
    wait_for(lambda: loc.store.tasks(jid)[0].status == "running", 30, what="a running task")
    r = loc.client.post(f"/api/v1/jobs/{jid}/cancel")
    assert r.status_code == 202 and r.json()["status"] == "running"  # one task still runs
    # the queued tasks are cancelled at once: they never start
    assert [x.status for x in loc.store.tasks(jid)[1:]] == ["cancelled"] * 3
    for x in queued:
        assert loc.runner.run_task(x.id) is None
    # the running one stops at its next heartbeat, between two members, storing those it
    # finished, and the job is queued for the result of the members that ran
    t.join(30)
    assert not t.is_alive() and out["status"] == "cancelled"
    job = loc.job(jid)
    assert job["status"] == "queued" and job["progress"] == 0.0
    assert "queued for the result of the members that ran" in job["message"]
    assert jid in pending_ids(loc.huey)
    assert loc.store.tasks(jid)[0].status == "cancelled"
    ran = list(loc.store.task_results(jid, cancelled=True))
    assert 0 < len(ran) < 2000 and [m["index"] for m in ran] == list(range(len(ran)))
    # the result is a result: status cancelled, the aggregate of exactly those members
    assert loc.runner.run(jid) == "cancelled"
    assert loc.runner.run(jid) is None  # a late message for the job: nothing runs
    job = loc.job(jid)
    assert job["status"] == "cancelled" and job["result_available"]
    res = loc.client.get(f"/api/v1/jobs/{jid}/result").json()
    assert res["status"] == "cancelled" and res["members_run"] == len(ran)
    assert res["probability"]["members"] == len(ran)
    assert res["message"].startswith(f"Cancelled after {len(ran)} of 8000 members")
    req = parse_job({"kind": "dispersion", "params": study(8000)}).params
    ref = service.dispersion_study(req)
    from spinweb.core.dispersion import aggregate, evaluate_members

    same_aggregate(res, aggregate(ref, evaluate_members(ref, range(len(ran))), True).to_dict())
    rows = csv_members(loc.client.get(f"/api/v1/jobs/{jid}/result?format=csv").text)
    assert [int(r["member"]) for r in rows] == list(range(len(ran)))


def test_a_lost_workers_task_is_run_again_and_counted_once(local):
    loc = local.make(dispersion_chunk=16)
    params = study(48)
    jid = loc.submit("dispersion", params)
    assert loc.runner.run(jid) is None
    a, b, c = loc.store.tasks(jid)
    assert loc.runner.run_task(a.id) == "succeeded"
    # a worker takes task b and dies without a heartbeat
    token, _, _ = loc.store.claim_task(b.id, "ghost:1")
    assert reap(loc.store, loc.huey, 60.0) == []  # not silent long enough yet
    time.sleep(1.2)
    (r,) = reap(loc.store, loc.huey, 1.0)
    assert r.id == b.id and r.action == "retried" and "ghost:1 was lost" in r.reason
    assert b.id in pending_ids(loc.huey)
    # the lost attempt can neither beat nor store its members
    assert loc.store.heartbeat_task(b.id, token) == (False, False)
    assert loc.store.finish_task(b.id, token, "succeeded", result="[]") == (False, None)
    assert loc.runner.run_task(b.id) == "succeeded"  # attempt 2
    assert [t.attempts for t in loc.store.tasks(jid)] == [1, 2, 0]
    # a task queued without its message (lost by the broker): the sweep enqueues it again
    loc.huey.storage.flush_queue()
    assert sweep(loc.store, loc.huey, 0.0) == [c.id]
    assert loc.runner.run_task(c.id) == "succeeded"
    assert loc.runner.run(jid) == "succeeded"
    res = loc.client.get(f"/api/v1/jobs/{jid}/result").json()
    same_aggregate(res, one_process(params))  # every member exactly once
    assert res["members_run"] == 48


def test_a_task_that_fails_fails_the_job_naming_the_task_and_the_limit(local):
    loc = local.make(dispersion_chunk=4000, job_time_limit=0.5)
    jid = loc.submit("dispersion", study(8000))
    assert loc.runner.run(jid) is None
    first, second = loc.store.tasks(jid)
    assert loc.runner.run_task(first.id) == "failed"
    job = loc.job(jid)
    assert job["status"] == "failed" and job["message"] == "failed: a task of its members failed"
    assert job["error"].startswith("task 0 (members 0 to 3999) failed: the task ran longer")
    assert "SPINWEB_JOB_TIME_LIMIT" in job["error"]
    assert loc.store.tasks(jid)[1].status == "cancelled"  # the others never start
    assert loc.runner.run_task(second.id) is None
    assert loc.client.get(f"/api/v1/jobs/{jid}/result").status_code == 409


def test_too_many_members_for_the_setting_is_422_naming_it(local):
    loc = local.make(max_dispersion_members=500)
    r = loc.client.post("/api/v1/jobs", json={"kind": "dispersion", "params": study(501)})
    assert r.status_code == 422
    (err,) = r.json()["detail"]
    assert err["loc"] == ["body", "params", "members"]
    assert "SPINWEB_MAX_DISPERSION_MEMBERS = 500" in err["msg"] and err["ctx"]["le"] == 500
    assert loc.client.post("/api/v1/jobs/estimate", json={"kind": "dispersion",
                           "params": study(500)}).status_code == 200  # fmt: skip


def test_openapi_shows_the_typed_dispersion_body(local):
    spec = local.client.get("/openapi.json").json()
    schemas = spec["components"]["schemas"]
    job = schemas["DispersionJob"]["properties"]["params"]
    refs = {x["$ref"].rsplit("/", 1)[1] for x in job["oneOf"]}
    assert refs == {"AnalyticalStudy", "FEStudy"}
    assert schemas["AnalyticalStudy"]["properties"]["base"]["$ref"].endswith("/SimulateRequest")
    assert schemas["FEStudy"]["properties"]["base"]["$ref"].endswith("/FERequest")
    items = schemas["AnalyticalStudy"]["properties"]["dispersed"]["items"]
    assert items["discriminator"]["propertyName"] == "distribution"
    assert schemas["NormalInput"]["properties"]["std"]["exclusiveMinimum"] == 0
    assert schemas["NormalInput"]["additionalProperties"] is False


# -- on PostgreSQL and Redis, with worker processes -------------------------------------------


def _tasks(cluster, jid):
    store = JobStore(cluster.env["SPINWEB_DATABASE_URL"])
    try:
        return store.tasks(jid)
    finally:
        store.dispose()


@pytest.mark.slow
def test_one_or_two_workers_and_a_sigkill_give_the_one_process_aggregate(cluster):
    """On two workers the members spread over both; a worker SIGKILLed while it runs a chunk
    loses no member and double-counts none (its chunk runs again on the other); on one
    worker the result is the same again."""
    api = cluster.api
    params = study(8000)  # 16 tasks of 500 members, ~2-3 s each
    ref = one_process(params)
    jid = api.submit("dispersion", params)
    running = []

    def both_ran_one_and_one_runs() -> bool:
        tasks = _tasks(cluster, jid)
        done = {t.worker for t in tasks if t.status == "succeeded"}
        running[:] = [t for t in tasks if t.status == "running" and t.worker in done]
        return len(done) == 2 and bool(running) and api.job(jid)["progress"] < 0.7

    wait_for(both_ran_one_and_one_runs, 120, 0.1, "a chunk done on each worker, one running")
    victim = worker_pid({"worker": running[0].worker})
    os.kill(victim, signal.SIGKILL)
    cluster.worker(victim).wait(10)
    job = api.wait(jid, 180)
    assert job["status"] == "succeeded", job
    res = api.http.get(f"/api/v1/jobs/{jid}/result").json()
    same_aggregate(res, ref)
    assert res["members_run"] == 8000 and sum(res["workers"].values()) == 8000
    assert len(res["workers"]) == 2  # both workers ran members
    tasks = _tasks(cluster, jid)
    lost = next(t for t in tasks if t.id == running[0].id)
    assert lost.attempts == 2 and worker_pid({"worker": lost.worker}) != victim
    rows = csv_members(api.http.get(f"/api/v1/jobs/{jid}/result?format=csv").text)
    assert sorted(int(r["member"]) for r in rows) == list(range(8000))
    assert str(victim) not in {r["worker"].rsplit(":", 1)[1] for r in rows[lost.start : lost.stop]}

    # one worker: the other stops gracefully first
    cluster.ensure_workers(2)
    keep, stop = cluster.live_workers()[:2]
    stop.send_signal(signal.SIGINT)
    stop.wait(15)
    jid1 = api.submit("dispersion", study(1500))
    assert api.wait(jid1, 120)["status"] == "succeeded"
    res1 = api.http.get(f"/api/v1/jobs/{jid1}/result").json()
    same_aggregate(res1, one_process(study(1500)))
    (only,) = res1["workers"]
    assert only.endswith(f":{keep.pid}")


@pytest.mark.slow
def test_cancel_on_the_cluster_stops_every_member(cluster):
    api = cluster.api
    jid = api.submit("dispersion", study(40000))  # 80 tasks, ~1-2 min if not cancelled
    wait_for(lambda: api.job(jid)["progress"] > 0, 120, 0.05, "members done")
    r = api.http.post(f"/api/v1/jobs/{jid}/cancel")
    assert r.status_code == 202
    job = api.wait(jid, 30)
    assert job["status"] == "cancelled", job
    tasks = _tasks(cluster, jid)
    assert {t.status for t in tasks} <= {"succeeded", "cancelled"}
    assert sum(t.status == "cancelled" for t in tasks) > len(tasks) // 2
    done = sum(t.members for t in tasks if t.status == "succeeded")
    res = api.http.get(f"/api/v1/jobs/{jid}/result").json()
    # the result of the members that ran: the finished tasks' and the stopped ones' part
    assert res["status"] == "cancelled" and done <= res["members_run"] < 40000
    rows = csv_members(api.http.get(f"/api/v1/jobs/{jid}/result?format=csv").text)
    assert len({int(r["member"]) for r in rows}) == len(rows) == res["members_run"]
    time.sleep(1.0)  # nothing runs any more
    assert {t.status for t in _tasks(cluster, jid)} == {t.status for t in tasks}


def test_a_cancel_before_any_member_ran_gives_a_cancelled_result_of_none(local):
    loc = local.make(dispersion_chunk=16)
    jid = loc.submit("dispersion", study(48))
    assert loc.runner.run(jid) is None  # fanned out: 3 tasks queued, none running
    r = loc.client.post(f"/api/v1/jobs/{jid}/cancel")
    # no task runs: the job is queued at once for the result of the members that ran
    assert r.status_code == 202 and r.json()["status"] == "queued"
    assert {t.status for t in loc.store.tasks(jid)} == {"cancelled"}
    assert jid in pending_ids(loc.huey)
    assert loc.runner.run(jid) == "cancelled"
    res = loc.client.get(f"/api/v1/jobs/{jid}/result").json()
    assert res["status"] == "cancelled" and res["members_run"] == 0
    assert res["probability"]["members"] == 0 and res["probability"]["estimate"] is None


def test_the_shortest_request_through_rest_is_the_clis_study(local):
    """The shortest body (the shortest simulate body and one dispersed input) as a job:
    1000 members in 2 tasks of 500, the same aggregate as ``spinweb dispersion``'s."""
    r = local.client.post("/api/v1/jobs", json={"kind": "dispersion", "params": SHORTEST})
    assert r.status_code == 202, r.text
    jid = r.json()["id"]
    assert local.runner.run(jid) is None
    tasks = local.store.tasks(jid)
    assert [(t.start, t.stop) for t in tasks] == [(0, 500), (500, 1000)]
    for t in tasks:
        assert local.runner.run_task(t.id) == "succeeded"
    assert local.runner.run(jid) == "succeeded"
    res = local.client.get(f"/api/v1/jobs/{jid}/result").json()
    same_aggregate(res, one_process(SHORTEST))
    p = res["probability"]
    assert p["members"] == 1000 and p["interval"][0] < 88.5 / 380 < p["interval"][1]


SHORTEST = {
    "base": {
        "system": {"hub_mass": 100, "hub_radius": 6.3, "web_side": 100, "web_mass": 122,
                   "corner_mass": 1},
        "control": {"law": "droop", "torque_max": 126, "omega_max": 0.3141592653589793},
        "simulation": {"t_end": 300},
    },
    "dispersed": [
        {"path": "control.torque_max", "distribution": "uniform", "lower": 120, "upper": 500}
    ],
}  # fmt: skip
"""The shortest study (tests/cli/test_cli_dispersion.py): the hub keeps spinning above about
411.5 N m (the sizing search's torque for this system), 23 % of the uniform draws."""


@pytest.mark.parametrize(
    ("change", "loc", "text"),
    [
        # a field path the base request has not
        ({"dispersed": [{"path": "control.no_such", "distribution": "uniform", "lower": 1,
                         "upper": 2}]}, ["dispersed", 0, "path"], "control.no_such"),
        # an unbounded normal on a field that must be >= 0
        ({"dispersed": [{"path": "control.torque_max", "distribution": "normal", "std": 6}]},
         ["dispersed", 0, "distribution"], "unbounded below"),
        # a uniform reaching below the field's limit (the hub mass must be > 0)
        ({"dispersed": [{"path": "system.hub_mass", "distribution": "uniform", "lower": -1,
                         "upper": 2}]}, ["dispersed", 0, "lower"], "hub_mass"),
        # a non-finite parameter (JSON has no infinity: a number too large for a double)
        ({"dispersed": [{"path": "control.torque_max", "distribution": "truncated_normal",
                         "std": "1e999", "lower": 0}]}, ["dispersed", 0, "std"], "finite"),
        ({"members": 0}, ["members"], "greater than or equal to 1"),
        ({"members": 100_001}, ["members"], "less than or equal to 100000"),
        ({"sampling": "grid"}, ["sampling"], "'mc'"),
    ],
)  # fmt: skip
def test_bad_studies_are_422_naming_the_field(local, change, loc, text):
    params = {**SHORTEST, **change}
    body = json.dumps({"kind": "dispersion", "params": params}).replace('"1e999"', "1e999")
    r = local.client.post(
        "/api/v1/jobs", content=body, headers={"content-type": "application/json"}
    )
    assert r.status_code == 422, r.text
    errs = r.json()["detail"]
    assert any(e["loc"][2:] == loc and text in e["msg"] for e in errs), errs
    assert local.store.count() == 0  # nothing queued


@pytest.mark.slow
def test_two_embedded_workers_give_the_one_process_aggregate(tmp_path, warm_kernels):
    """The embedded default (``spinweb serve``: a SQLite job database and queue, 2 local
    worker processes): the same members and aggregate as in one process."""
    from test_jobs_embedded import Serve

    srv = Serve(tmp_path, 2)
    try:
        params = study(3000)  # 6 tasks of 500 members
        jid = srv.api.submit("dispersion", params)
        job = srv.api.wait(jid, 180)
        assert job["status"] == "succeeded", job
        res = srv.api.http.get(f"/api/v1/jobs/{jid}/result").json()
        same_aggregate(res, one_process(params))
        assert res["members_run"] == 3000 and sum(res["workers"].values()) == 3000
    finally:
        srv.close()
