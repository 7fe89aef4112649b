"""Faults during jobs (issue 7, item 5): jobs are retried or failed with the reason,
nothing is corrupted, the service recovers by itself.

- **SIGKILL of a worker** mid-job is covered by ``tests/jobs/test_jobs_cluster.py``
  (``test_sigkill_worker_mid_job_is_retried_on_the_other``: the reaper retries the job on
  the other worker, the history names the lost one) and SIGINT by
  ``test_sigint_worker_mid_job_hands_it_back``; not repeated here.
- **Redis restart** (the queue) and **PostgreSQL restart** (the records) while jobs run, on
  the compose topology without containers: servers of their own (``restartable_redis``,
  ``restartable_postgres``), one API process, two ``spinweb worker`` processes.
- **The result store out of space**: the SQLite job database on a 2 MiB tmpfs (``mount -t
  tmpfs``; needs root and a kernel that allows it, else the test is skipped saying so).

Every wait is bounded.
"""

from __future__ import annotations

import contextlib
import shutil
import signal
import sqlite3
import subprocess
import time
from pathlib import Path

import httpx
import pytest
from jobs_helpers import Cluster, fe_params, sizing_params, stop, wait_for, worker_pid

pytestmark = pytest.mark.slow

RUNNING_FE = {"t_end": 500.0, "samples": 101}  # a few seconds on 2 cores
FINAL = ("succeeded", "failed", "cancelled")


def _ended_once(job: dict) -> None:
    """The job ended once: every attempt in its history ended, the last with its status."""
    attempts = [h for h in job["history"] if "attempt" in h]
    assert attempts and all("ended" in h for h in attempts), job["history"]
    assert job["attempts"] == len(attempts) <= job["max_attempts"]
    assert attempts[-1]["ended"] == job["status"], job["history"]


def _show(what: str, jobs: list[dict]) -> None:
    """Print the outcome (``pytest -s``; docs/reliability.md quotes it)."""
    for j in jobs:
        print(f"{what}: {j['kind']} {j['status']} attempts={j['attempts']} error={j['error']}")
        for h in j["history"]:
            print(f"    {h}")


def _pids(cluster: Cluster) -> list[int]:
    return sorted(p.pid for p in cluster.live_workers())


# -- Redis ----------------------------------------------------------------------------------


def test_redis_restart_during_jobs_loses_nothing_and_workers_reconnect(
    fault_cluster, restartable_redis
):
    api, redis = fault_cluster.api, restartable_redis
    workers = _pids(fault_cluster)
    running = [api.submit("fe", fe_params(**RUNNING_FE)) for _ in range(2)]
    queued = [api.submit("sizing", sizing_params(3, 2)) for _ in range(3)]
    for jid in running:
        api.wait(jid, 30, ("running",))
    redis.stop()  # SIGTERM: the append-only file keeps the waiting messages
    t_down = time.monotonic()
    # the API still takes jobs: the record is written, the enqueue fails, the sweep redoes it
    r = api.http.post("/api/v1/jobs", json={"kind": "sizing", "params": sizing_params(2, 2)})
    assert r.status_code == 202, r.text
    during = r.json()["id"]
    assert api.http.get("/api/v1/jobs", params={"limit": 1}).status_code == 200
    time.sleep(max(0.0, 4.0 - (time.monotonic() - t_down)))  # down longer than a poll/sweep
    redis.start()
    for jid in [*running, *queued, during]:
        job = api.wait(jid, 90)
        assert job["status"] == "succeeded", job
        _ended_once(job)
        assert api.http.get(f"/api/v1/jobs/{jid}/result").status_code == 200
    _show("redis restart", [api.job(j) for j in [*running, *queued, during]])
    for jid in running:  # they needed no queue while they ran: one attempt
        assert api.job(jid)["attempts"] == 1
    assert _pids(fault_cluster) == workers  # the workers rode it out, no restart
    after = api.submit("sizing", sizing_params(1, 1))  # and the service works as before
    assert api.wait(after, 30)["status"] == "succeeded"


def test_redis_restart_without_its_data_the_sweep_enqueues_the_lost_messages(
    fault_cluster, restartable_redis
):
    api, redis = fault_cluster.api, restartable_redis
    running = [api.submit("fe", fe_params(**RUNNING_FE)) for _ in range(2)]
    queued = [api.submit("sizing", sizing_params(3, 2)) for _ in range(4)]
    for jid in running:
        api.wait(jid, 30, ("running",))
    assert all(api.job(j)["status"] == "queued" for j in queued)
    redis.stop()
    redis.wipe()  # the waiting messages are gone (no persistence, a lost volume)
    redis.start()
    # the records are the truth: the sweep finds queued jobs without a message and
    # enqueues them again after SPINWEB_HEARTBEAT_TIMEOUT
    for jid in [*running, *queued]:
        job = api.wait(jid, 90)
        assert job["status"] == "succeeded" and job["attempts"] == 1, job
        _ended_once(job)


# -- PostgreSQL -----------------------------------------------------------------------------


def test_postgres_restart_during_jobs_retries_them_and_everyone_reconnects(
    fault_cluster, restartable_postgres
):
    api, pg = fault_cluster.api, restartable_postgres
    workers = _pids(fault_cluster)
    ids = [api.submit("fe", fe_params(**RUNNING_FE)) for _ in range(2)]
    ids += [api.submit("sizing", sizing_params(3, 2)) for _ in range(2)]
    for jid in ids[:2]:
        api.wait(jid, 30, ("running",))
    pg.stop("fast")  # connections are cut, like a database restart or failover
    t_down = time.monotonic()
    # the API answers 503 (not a 500, not a hang) while the database is away
    r = api.http.get(f"/api/v1/jobs/{ids[0]}")
    assert r.status_code == 503 and "not available" in r.json()["detail"], r.text
    r = api.http.post("/api/v1/jobs", json={"kind": "sizing", "params": sizing_params(1, 1)})
    assert r.status_code == 503, r.text
    time.sleep(max(0.0, 5.0 - (time.monotonic() - t_down)))  # > SPINWEB_HEARTBEAT_TIMEOUT (3 s)
    pg.start()
    # the API reconnects by itself (pool_pre_ping)
    wait_for(lambda: api.http.get("/api/v1/jobs").status_code == 200, 20, 0.2, "the API back")
    for jid in ids:
        job = api.wait(jid, 120)
        _ended_once(job)
        # a run that ended while the database was away waited for it and stored its result;
        # one whose heartbeats stopped for longer than the timeout was retried (fenced: the
        # old attempt's end is dropped); none lost, none stuck, none run twice to the end
        assert job["status"] == "succeeded", job
        assert api.http.get(f"/api/v1/jobs/{jid}/result").status_code == 200
    _show("postgres restart", [api.job(j) for j in ids])
    assert _pids(fault_cluster) == workers  # the workers rode it out, no restart
    after = api.submit("fe", fe_params(t_end=20.0, samples=21))
    job = api.wait(after, 60)
    assert job["status"] == "succeeded" and job["attempts"] == 1, job
    assert {worker_pid(api.job(j)) for j in ids} <= set(workers)


# -- out of space ---------------------------------------------------------------------------


@pytest.fixture
def small_disk(tmp_path: Path):
    """A 2 MiB tmpfs (skipped where mounting is not allowed)."""
    mnt = tmp_path / "small"
    mnt.mkdir()
    if shutil.which("mount") is None:
        pytest.skip("no mount(8) here")
    r = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=2m,mode=0777", "tmpfs", str(mnt)],
        capture_output=True,
        text=True,
    )
    if r.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here (root needed): {r.stderr.strip()}")
    try:
        yield mnt
    finally:
        for _ in range(20):
            if subprocess.run(["umount", str(mnt)], capture_output=True).returncode == 0:
                break
            time.sleep(0.25)
        else:
            subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


@pytest.fixture
def small_disk_cluster(tmp_path: Path, small_disk: Path, warm_kernels):
    """API + one worker, the job database (the result store) on the small tmpfs, the queue
    on the ordinary disk (a SQLite file each, the embedded default's layout)."""
    c = Cluster(
        tmp_path / "run", f"sqlite:///{small_disk / 'spinweb.db'}", f"sqlite:///{tmp_path}/q.db"
    )
    (tmp_path / "run").mkdir()
    try:
        c.start_api()
        c.ensure_workers(1)
        yield c
    finally:
        c.close()
        for p in c.workers:
            stop(p, signal.SIGKILL)
        stop(c.api_proc, signal.SIGKILL)


def test_result_store_out_of_space_fails_the_job_with_the_reason(small_disk_cluster, small_disk):
    c = small_disk_cluster
    api = c.api
    first = api.submit("fe", fe_params(t_end=20.0, samples=21))
    assert api.wait(first, 60)["status"] == "succeeded"
    # a result of several MB: more than the file system holds
    big = api.submit("fe", fe_params(t_end=100.0, samples=20001))
    job = api.wait(big, 120)
    assert job["status"] == "failed", job
    assert "the result could not be stored" in job["error"], job
    assert "full" in job["error"] or "No space" in job["error"], job  # SQLITE_FULL / ENOSPC
    assert not job["result_available"]
    r = api.http.get(f"/api/v1/jobs/{big}/result")
    assert r.status_code == 409 and "could not be stored" in r.json()["detail"]
    _ended_once(job)
    _show("out of space", [job])
    # the next small job succeeds, the earlier result is intact, the database is sound
    after = api.submit("fe", fe_params(t_end=20.0, samples=21))
    assert api.wait(after, 60)["status"] == "succeeded"
    for jid in (first, after):
        res = api.http.get(f"/api/v1/jobs/{jid}/result")
        assert res.status_code == 200 and len(res.json()["t"]) == 21
    assert all(p.poll() is None for p in c.workers)  # the worker did not die of it
    with contextlib.closing(sqlite3.connect(small_disk / "spinweb.db")) as db:
        assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        statuses = dict(db.execute("SELECT id, status FROM spinweb_jobs").fetchall())
    assert statuses == {first: "succeeded", big: "failed", after: "succeeded"}
    assert httpx.get(f"{api.base}/api/v1/health", timeout=5).status_code == 200


# -- the store's end of a run while the database is away (in process, injected errors) ------


def _failing_finish(store, errors: list[Exception]):
    real = store.finish
    calls = []

    def finish(*a, **kw):
        calls.append(time.monotonic())
        if errors:
            raise errors.pop(0)
        return real(*a, **kw)

    store.finish = finish
    return calls


def test_finished_run_waits_for_the_database_and_keeps_its_result(local):
    from sqlalchemy.exc import OperationalError

    loc = local.make(heartbeat_interval=0.5, heartbeat_timeout=30.0)
    jid = loc.submit("fe", fe_params(t_end=10.0, samples=21))
    refused = ConnectionRefusedError("connection refused")
    calls = _failing_finish(loc.store, [OperationalError("COMMIT", {}, refused) for _ in range(3)])
    assert loc.runner.run(jid) == "succeeded"
    assert len(calls) == 4 and calls[-1] - calls[0] < 10.0  # 0.5 + 1 + 2 s of waiting
    job = loc.job(jid)
    assert job["status"] == "succeeded" and job["attempts"] == 1 and job["result_available"]


def test_full_disk_is_not_waited_for_the_job_fails_naming_it(local):
    from sqlalchemy.exc import OperationalError

    jid = local.submit("fe", fe_params(t_end=10.0, samples=21))
    full = sqlite3.OperationalError("database or disk is full")
    calls = _failing_finish(local.store, [OperationalError("INSERT", {}, full)])
    t0 = time.monotonic()
    assert local.runner.run(jid) == "failed"
    assert time.monotonic() - t0 < 5.0 and len(calls) == 2  # the store, then the failure
    job = local.job(jid)
    assert job["error"] == (
        "the result could not be stored: OperationalError: database or disk is full"
    )
