"""The embedded default (docs/design.md §7): ``spinweb serve`` with nothing but a data folder —
no database server, no broker; a SQLite job database and a SQLite queue in
``SPINWEB_DATA_DIR``, local ``spinweb worker`` processes that are restarted when they die,
and queued jobs that survive a restart of everything."""

from __future__ import annotations

import os
import signal
import subprocess
import time

import pytest
from jobs_helpers import (
    FAST,
    SPINWEB,
    Api,
    alive,
    children,
    clean_env,
    fe_params,
    free_port,
    sizing_params,
    stop,
    wait_for,
    wait_http,
    worker_pid,
)


class Serve:
    def __init__(self, tmp, workers: int) -> None:
        self.port = free_port()
        env = clean_env(SPINWEB_DATA_DIR=str(tmp / "data"), SPINWEB_WORKERS=str(workers), **FAST)
        assert not any(k in env for k in ("SPINWEB_DATABASE_URL", "SPINWEB_QUEUE_URL"))
        self.log = tmp / f"serve-{self.port}.log"
        self.proc = subprocess.Popen(
            [str(SPINWEB), "serve", "--host", "127.0.0.1", "--port", str(self.port),
             "--log-level", "warning"],
            env=env, cwd=tmp, stdout=open(self.log, "ab"), stderr=subprocess.STDOUT,
        )  # fmt: skip
        self.api = Api(f"http://127.0.0.1:{self.port}")
        wait_http(f"{self.api.base}/api/v1/health", 60, self.proc)
        if workers:
            wait_for(lambda: len(self.workers()) == workers, 30, what="the local workers")

    def workers(self) -> list[int]:
        return children(self.proc.pid)

    def close(self) -> int | None:
        self.api.close()
        stop(self.proc, signal.SIGINT, 30)
        return self.proc.returncode


@pytest.fixture
def serve(tmp_path, warm_kernels):
    made = []

    def start(workers: int) -> Serve:
        s = Serve(tmp_path, workers)
        made.append(s)
        return s

    yield start
    for s in made:
        s.close()


def test_embedded_default_runs_jobs_with_no_server(serve, tmp_path):
    s = serve(2)
    fe_id = s.api.submit("fe", fe_params(t_end=300.0, samples=61))
    sz_id = s.api.submit("sizing", sizing_params(4, 3))
    ens = {"fe": fe_params(t_end=20.0, samples=21), "members": 3}
    ens_id = s.api.submit("fe_ensemble", ens)  # one task per member, on the local workers
    for jid in (fe_id, sz_id, ens_id):
        job = s.api.wait(jid, 90)
        assert job["status"] == "succeeded", (job, s.log.read_text()[-3000:])
        assert worker_pid(job) in s.workers()
        assert s.api.http.get(f"/api/v1/jobs/{jid}/result").status_code == 200
        assert s.api.http.get(f"/api/v1/jobs/{jid}/result?format=csv").status_code == 200
    members = s.api.http.get(f"/api/v1/jobs/{ens_id}/result").json()["members"]
    assert [m["status"] for m in members] == ["succeeded"] * 3
    assert {worker_pid(m) for m in members} <= set(s.workers())  # each names its worker
    data = tmp_path / "data"
    assert (data / "spinweb.db").is_file() and (data / "queue.db").is_file()

    # a local worker that dies is restarted
    victim = s.workers()[0]
    os.kill(victim, signal.SIGKILL)
    wait_for(lambda: len(s.workers()) == 2 and victim not in s.workers(), 20, 0.2, "a new worker")
    jid = s.api.submit("fe", fe_params(t_end=50.0, samples=11))
    assert s.api.wait(jid, 60)["status"] == "succeeded"

    # SIGINT stops the API and its workers, cleanly
    workers = s.workers()
    assert s.close() == 0
    for pid in workers:
        wait_for(lambda pid=pid: not alive(pid), 10, what="workers to exit")


def test_queued_jobs_survive_a_restart_of_everything(serve, tmp_path):
    s = serve(0)  # the API alone: jobs stay queued
    ids = [s.api.submit("fe", fe_params(t_end=50.0, samples=11)) for _ in range(2)]
    ids.append(s.api.submit("sizing", sizing_params(2, 2)))
    time.sleep(0.5)
    assert {s.api.job(j)["status"] for j in ids} == {"queued"}
    assert s.close() == 0

    s2 = serve(1)  # everything again, now with a worker
    for jid in ids:
        job = s2.api.wait(jid, 60)
        assert job["status"] == "succeeded" and job["attempts"] == 1
    listed = s2.api.http.get("/api/v1/jobs").json()
    assert listed["count"] == 3

    # `spinweb serve` killed outright: its workers notice and stop by themselves
    (worker,) = s2.workers()
    s2.proc.kill()
    s2.proc.wait(10)
    wait_for(lambda: not alive(worker), 20, 0.2, "the orphaned worker to stop")
