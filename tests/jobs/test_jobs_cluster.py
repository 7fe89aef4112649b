"""The compose topology without containers: PostgreSQL, Redis, one API process (uvicorn)
and two ``spinweb worker`` processes, all on loopback; jobs go through the REST API."""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import httpx
from jobs_helpers import fe_params, sizing_params, wait_for, worker_pid

RUNNING_FE = {"t_end": 700.0, "samples": 141}  # ~6 s on the reference machine
LONG_FE = {"t_end": 20000.0, "samples": 201}  # minutes: only ever cancelled


def _watch(api, job_id, timeout):
    """Poll the job until it ends; (final job, [(status, progress), ...])."""
    seen = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        job = api.job(job_id)
        seen.append((job["status"], job["progress"]))
        if job["status"] in ("succeeded", "failed", "cancelled"):
            return job, seen
        time.sleep(0.1)
    raise AssertionError(f"job {job_id} did not end in {timeout} s: {seen[-3:]}")


def _rising(seen):
    running = [p for s, p in seen if s == "running"]
    distinct = sorted(set(running))
    return running == sorted(running) and len([p for p in distinct if 0 < p < 1]) >= 2


def test_fe_job_queued_running_succeeded_with_json_and_csv(cluster):
    api = cluster.api
    r = api.http.post("/api/v1/jobs", json={"kind": "fe", "params": fe_params(**RUNNING_FE)})
    assert r.status_code == 202 and r.json()["status"] == "queued"
    jid = r.json()["id"]
    assert r.headers["location"] == f"/api/v1/jobs/{jid}"
    wait_for(lambda: api.job(jid)["status"] == "running", 20, 0.05, "running")
    assert api.http.get(f"/api/v1/jobs/{jid}/result").status_code == 409
    job, seen = _watch(api, jid, 90)
    assert job["status"] == "succeeded", job
    assert _rising(seen), seen
    assert job["progress"] == 1.0 and job["attempts"] == 1 and job["error"] is None
    res = api.http.get(f"/api/v1/jobs/{jid}/result")
    assert res.status_code == 200 and res.headers["content-type"] == "application/json"
    data = res.json()
    assert len(data["t"]) == RUNNING_FE["samples"] and data["t"][-1] == RUNNING_FE["t_end"]
    for key in ("arm_length", "omega_hub", "tension", "angular_momentum", "summary"):
        assert key in data
    csv = api.http.get(f"/api/v1/jobs/{jid}/result", params={"format": "csv"})
    assert csv.status_code == 200 and csv.headers["content-type"].startswith("text/csv")
    lines = csv.text.strip().splitlines()
    assert lines[0].split(",")[:3] == ["t [s]", "arm_length [m]", "alpha [rad]"]
    assert len(lines) == 1 + RUNNING_FE["samples"]


def test_sizing_job_queued_running_succeeded_with_json_and_csv(cluster):
    api = cluster.api
    params = sizing_params(40, 20)  # 800 cells, ~4 s on one thread (5 ms a cell)
    jid = api.submit("sizing", params)
    job, seen = _watch(api, jid, 120)
    assert job["status"] == "succeeded", job
    assert _rising(seen), seen
    assert job["estimate"] == {"cells": 800}
    cells = api.http.get(f"/api/v1/jobs/{jid}/result").json()["cells"]
    assert len(cells) == 800
    assert [(c["omega_max"], c["hub_radius"]) for c in cells[:2]] == [
        (params["omega_max"][0], params["hub_radius"][0]),
        (params["omega_max"][0], params["hub_radius"][1]),
    ]
    rows = api.http.get(f"/api/v1/jobs/{jid}/result?format=csv").text.strip().splitlines()
    assert len(rows) == 801 and rows[0].startswith(
        "omega_max [rad/s],hub_radius [m],found,torque_max [N m]"
    )


def test_events_stream_status_and_progress(cluster):
    api = cluster.api
    jid = api.submit("fe", fe_params(t_end=300.0, samples=61))
    events = []
    with api.http.stream("GET", f"/api/v1/jobs/{jid}/events", timeout=60) as r:
        assert r.status_code == 200
        assert r.headers["content-type"].startswith("text/event-stream")
        event = {}
        for line in r.iter_lines():
            if not line:
                if event:
                    events.append(event)
                event = {}
                continue
            if line.startswith(":"):
                continue  # ping
            key, _, value = line.partition(":")
            event[key] = value.strip()
    names = [e.get("event") for e in events]
    assert names[-1] == "end" and set(names[:-1]) == {"status"}
    statuses = [json.loads(e["data"])["status"] for e in events[:-1]]
    assert statuses[-1] == "succeeded" and "running" in statuses
    progress = [json.loads(e["data"])["progress"] for e in events[:-1]]
    assert progress == sorted(progress) and progress[-1] == 1.0
    assert json.loads(events[-1]["data"]) == {"id": jid, "status": "succeeded", "error": None}


def test_cancel_a_queued_and_a_running_job(cluster):
    api = cluster.api
    busy = [api.submit("fe", fe_params(**LONG_FE)) for _ in range(2)]  # both workers busy
    for jid in busy:
        api.wait(jid, 30, ("running",))
    queued = api.submit("fe", fe_params(**RUNNING_FE))
    time.sleep(1.0)
    assert api.job(queued)["status"] == "queued"
    r = api.http.post(f"/api/v1/jobs/{queued}/cancel")
    assert r.status_code == 202 and r.json()["status"] == "cancelled"

    wait_for(lambda: api.job(busy[0])["progress"] > 0, 20, what="progress")
    t0 = time.monotonic()
    r = api.http.post(f"/api/v1/jobs/{busy[0]}/cancel")
    assert r.status_code == 202
    job = api.wait(busy[0], 10)
    took = time.monotonic() - t0
    assert job["status"] == "cancelled" and took < 5.0, (job, took)
    api.http.post(f"/api/v1/jobs/{busy[1]}/cancel")
    assert api.wait(busy[1], 10)["status"] == "cancelled"
    # the workers are free now and receive the cancelled job's message: it never starts
    time.sleep(2.0)
    job = api.job(queued)
    assert job["status"] == "cancelled" and job["attempts"] == 0 and job["started_at"] is None
    assert job["worker"] is None
    assert api.http.get(f"/api/v1/jobs/{queued}/result").status_code == 409


def test_sigkill_worker_mid_job_is_retried_on_the_other(cluster):
    api = cluster.api
    jid = api.submit("fe", fe_params(**RUNNING_FE))
    wait_for(lambda: api.job(jid)["progress"] > 0.05, 30, 0.05, "progress")
    first = api.job(jid)
    victim = worker_pid(first)
    assert victim in [p.pid for p in cluster.live_workers()]
    t0 = time.monotonic()
    os.kill(victim, signal.SIGKILL)
    cluster.worker(victim).wait(10)
    # heartbeat timeout 3 s + reaper pass 1 s + the run (~6 s): bounded by 60 s
    job = api.wait(jid, 60)
    took = time.monotonic() - t0
    assert job["status"] == "succeeded", job
    assert job["attempts"] == 2 and worker_pid(job) != victim
    h = job["history"]
    assert h[0]["worker"].endswith(f":{victim}") and "was lost: no heartbeat" in h[0]["ended"]
    assert h[1]["ended"] == "succeeded"
    assert took < 60
    assert api.http.get(f"/api/v1/jobs/{jid}/result").status_code == 200


def test_sigint_worker_mid_job_hands_it_back(cluster):
    api = cluster.api
    jid = api.submit("fe", fe_params(**RUNNING_FE))
    wait_for(lambda: api.job(jid)["progress"] > 0.05, 30, 0.05, "progress")
    victim = worker_pid(api.job(jid))
    proc = cluster.worker(victim)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)  # the container stop signal
    assert proc.wait(15) == 0
    assert time.monotonic() - t0 < 10  # graceful and quick: the job went back to the queue
    job = api.wait(jid, 60)
    assert job["status"] == "succeeded" and worker_pid(job) != victim
    assert job["attempts"] == 1  # a hand-back is not a failed attempt
    assert "released" in job["history"][0]["ended"]


def test_api_restart_while_jobs_run_loses_nothing(cluster):
    api = cluster.api
    ids = [api.submit("fe", fe_params(t_end=400.0, samples=81)) for _ in range(3)]
    ids += [api.submit("sizing", sizing_params(6, 4)) for _ in range(2)]
    api.wait(ids[0], 30, ("running", "succeeded"))
    cluster.kill_api()  # SIGKILL: the API keeps no state of its own
    time.sleep(1.0)
    cluster.start_api()
    for jid in ids:  # every record is there
        assert api.job(jid)["id"] == jid
    listed = {j["id"] for j in api.http.get("/api/v1/jobs", params={"limit": 500}).json()["data"]}
    assert set(ids) <= listed
    for jid in ids:
        assert api.wait(jid, 90)["status"] == "succeeded"
    # and a second restart after they ended: the results are still served
    cluster.kill_api()
    cluster.start_api()
    for jid in ids:
        job = api.job(jid)
        assert job["status"] == "succeeded" and job["attempts"] == 1
        assert api.http.get(f"/api/v1/jobs/{jid}/result").status_code == 200
        assert api.http.get(f"/api/v1/jobs/{jid}/result?format=csv").status_code == 200


def test_twenty_clients_at_once_each_job_ends_exactly_once_on_both_workers(cluster):
    base = cluster.api.base
    barrier = threading.Barrier(20)

    def client(i: int) -> str:
        params = fe_params(t_end=60.0 + i, samples=31) if i % 2 else sizing_params(3, 3)
        kind = "sizing" if i % 2 == 0 else "fe"
        with httpx.Client(base_url=base, timeout=30) as c:
            barrier.wait(10)
            r = c.post("/api/v1/jobs", json={"kind": kind, "params": params})
        assert r.status_code == 202, r.text
        return str(r.json()["id"])

    with ThreadPoolExecutor(20) as pool:
        ids = list(pool.map(client, range(20)))
    assert len(set(ids)) == 20
    jobs = [cluster.api.wait(jid, 120) for jid in ids]
    assert all(j["status"] == "succeeded" for j in jobs), [j["error"] for j in jobs]
    assert all(j["attempts"] == 1 and len(j["history"]) == 1 for j in jobs)
    assert all(j["history"][0]["ended"] == "succeeded" for j in jobs)
    workers = {j["worker"] for j in jobs}
    assert len(workers) == 2, workers  # spread over both workers
    for j in jobs:
        assert cluster.api.http.get(f"/api/v1/jobs/{j['id']}/result").status_code == 200
