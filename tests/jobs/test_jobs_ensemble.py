"""The FE ensemble as a job (kind ``fe_ensemble``): fanned out over the queue's workers like
an FE dispersion study, one member per task in the task table, each member naming the worker
that ran it; the job's progress is members done over members, a cancel stops the members not
yet run, and the result is the in-process ``run_ensemble``'s, member for member.

On the in-process app of ``local`` (SQLite job database, SQLite queue, the runner driven
directly): about 5 s in all."""

from __future__ import annotations

import random
import time

import numpy as np
import pytest
from jobs_helpers import fe_params

from spinweb.core.fe import run_ensemble
from spinweb.core.fe.ensemble import member_rates
from spinweb.jobs.maintenance import reap
from spinweb.jobs.queue import pending_ids
from spinweb.schemas.jobs import parse_job
from spinweb.service.fe import fe_params as service_fe_params


def ensemble(members: int = 3) -> dict:
    """A 20 m web of 8 x 8 cells for 4 s, omega_0 perturbed by 1e-6 (a fraction of a second
    per member)."""
    return {"fe": fe_params(t_end=4, samples=41), "members": members, "perturbation": 1e-6}


def in_process(params: dict) -> tuple[dict, float]:
    """The same ensemble through ``run_ensemble`` in this process (two threads), and the
    request's omega_0 [rad/s]."""
    req = parse_job({"kind": "fe_ensemble", "params": params}).params
    p = service_fe_params(req.fe, ("fe",))
    return run_ensemble(p, req.members, req.perturbation, workers=2).to_data(), p.omega_0


def test_an_fe_ensemble_job_runs_one_member_per_task_as_run_ensemble_does(local):
    params = ensemble(3)
    jid = local.submit("fe_ensemble", params)
    assert local.runner.run(jid) is None  # handed over to its tasks
    tasks = local.store.tasks(jid)
    assert [(t.start, t.stop) for t in tasks] == [(0, 1), (1, 2), (2, 3)]
    assert {t.id for t in tasks} <= pending_ids(local.huey)  # a message per task
    order = list(tasks)
    random.Random(1).shuffle(order)
    seen = []
    for t in order:
        assert local.runner.run_task(t.id) == "succeeded"
        seen.append(local.job(jid)["progress"])
    assert seen == pytest.approx([1 / 3, 2 / 3, 1.0])
    assert local.runner.run(jid) == "succeeded"  # the aggregate, once
    assert local.runner.run(jid) is None
    job = local.job(jid)
    assert job["status"] == "succeeded" and job["attempts"] == 1
    res = local.client.get(f"/api/v1/jobs/{jid}/result").json()
    assert [m["member"] for m in res["members"]] == [0, 1, 2]
    assert [m["worker"] for m in res["members"]] == [local.runner.name] * 3
    assert {t.worker for t in local.store.tasks(jid)} == {local.runner.name}
    # the in-process ensemble: the same members (summaries, statuses, rates), the same
    # statistics and fractions, the same series; only the worker differs (None there)
    ref, omega_0 = in_process(params)
    assert [m["omega_0"] for m in res["members"]] == member_rates(omega_0, 3, 1e-6)
    assert [m["worker"] for m in ref["members"]] == [None] * 3
    strip = [{k: v for k, v in m.items() if k != "worker"} for m in res["members"]]
    assert strip == [{k: v for k, v in m.items() if k != "worker"} for m in ref["members"]]
    # the members differ from each other (the perturbation is seen), and not only in omega_0
    assert len({m["summary"]["omega_hub_min"] for m in res["members"]}) == 3
    for key in ("statistics", "fractions", "status", "message", "inputs"):
        assert res[key] == ref[key], key
    for key, rows in ref["series"].items():
        assert np.array_equal(np.array(res["series"][key], float), np.array(rows, float)), key
    csv = local.client.get(f"/api/v1/jobs/{jid}/result", params={"format": "csv"}).text
    lines = csv.splitlines()
    assert lines[0].startswith("member,omega_0 [rad/s],status") and lines[0].endswith(",worker")
    assert [line.rsplit(",", 1)[1] for line in lines[1:]] == [local.runner.name] * 3


def test_cancelling_an_fe_ensemble_job_stops_the_members_not_run(local):
    jid = local.submit("fe_ensemble", ensemble(3))
    assert local.runner.run(jid) is None
    first, *rest = local.store.tasks(jid)
    assert local.runner.run_task(first.id) == "succeeded"
    r = local.client.post(f"/api/v1/jobs/{jid}/cancel")
    assert r.status_code == 202
    assert [t.status for t in local.store.tasks(jid)[1:]] == ["cancelled"] * 2
    for t in rest:
        assert local.runner.run_task(t.id) is None  # never starts
    assert local.runner.run(jid) == "cancelled"  # the result of the member that ran
    res = local.client.get(f"/api/v1/jobs/{jid}/result").json()
    assert res["status"] == "cancelled"
    assert [m["status"] for m in res["members"]] == ["succeeded", "cancelled", "cancelled"]
    assert res["members"][0]["worker"] == local.runner.name
    assert res["statistics"]["omega_hub_min"]["n"] == 1


def test_a_lost_workers_member_is_run_again_and_counted_once(local):
    params = ensemble(2)
    jid = local.submit("fe_ensemble", params)
    assert local.runner.run(jid) is None
    a, b = local.store.tasks(jid)
    assert local.runner.run_task(a.id) == "succeeded"
    token, _, _ = local.store.claim_task(b.id, "ghost:1")  # taken by a worker that dies
    time.sleep(1.2)
    (r,) = reap(local.store, local.huey, 1.0)
    assert r.id == b.id and r.action == "retried"
    assert local.store.finish_task(b.id, token, "succeeded", result="[]") == (False, None)
    assert local.runner.run_task(b.id) == "succeeded"  # attempt 2, on a live worker
    assert [t.attempts for t in local.store.tasks(jid)] == [1, 2]
    assert local.runner.run(jid) == "succeeded"
    res = local.client.get(f"/api/v1/jobs/{jid}/result").json()
    assert [m["worker"] for m in res["members"]] == [local.runner.name] * 2
    ref, _ = in_process(params)
    assert res["statistics"] == ref["statistics"]  # each member exactly once
