"""Jobs of kind ``optimize``: the size check, a run to its result with its iterations as
progress, a cancel while it runs (the last iterate is the result). Real app, SQLite store and
queue, the runner driven directly (as in test_jobs_local.py). About 15 s on the 2-core machine.
"""

from __future__ import annotations

import math
import threading

from jobs_helpers import wait_for

PI_10 = math.pi / 10.0
SYSTEM = {"hub_mass": 100.0, "hub_radius": 6.3, "web_side": 100.0, "web_mass": 122.0,
          "corner_mass": 1.0}  # fmt: skip


def test_optimize_job_reports_iterations_and_answers_the_synchronous_result(local):
    """The shortest request as a job: the estimate in the job, the iterations as progress,
    the same optimum as POST /control/optimize, and its table as CSV."""
    body = {"system": SYSTEM, "omega_0": PI_10}
    jid = local.submit("optimize", body)
    job = local.job(jid)
    assert job["kind"] == "optimize" and job["estimate"]["variables"] == 20
    assert local.runner.run(jid) == "succeeded"
    job = local.job(jid)
    assert job["progress"] == 1.0 and job["result_available"]
    res = local.client.get(f"/api/v1/jobs/{jid}/result").json()
    sync = local.client.post("/api/v1/control/optimize", json=body).json()
    assert res["status"] == sync["status"] == "succeeded"
    assert res["fun"] == sync["fun"] and res["x"] == sync["x"]
    assert res["iterations"] == sync["iterations"] and len(res["history"]) > 1
    csv = local.client.get(f"/api/v1/jobs/{jid}/result", params={"format": "csv"}).text
    assert csv.splitlines()[0] == "t [s],torque [N m]" and len(csv.splitlines()) == 21


def test_optimize_job_size_limit_is_not_the_synchronous_one(local):
    """A problem above SPINWEB_MAX_OPTIMIZE_VARIABLES is refused synchronously and accepted
    as a job; bad params are 422 under params."""
    loc = local.make(max_optimize_variables=10)
    big = {"system": SYSTEM, "omega_0": PI_10, "table": {"knots": 30}}
    assert loc.client.post("/api/v1/control/optimize", json=big).status_code == 422
    jid = loc.submit("optimize", big)
    assert loc.job(jid)["estimate"]["knots"] == 30
    r = loc.client.post(
        "/api/v1/jobs",
        json={"kind": "optimize", "params": {**big, "limits": {"torque_max": 1.0}}},
    )
    assert r.status_code == 422
    assert ["body", "params", "limits", "t_deployed_max"] in [e["loc"] for e in r.json()["detail"]]


def test_running_optimize_job_cancels_with_its_last_iterate(local):
    """80 knots (thousands of model runs): cancelled once it reports an iteration, it stops
    (the cancel is polled before every model run) with a cancelled OptimalResult holding the
    iterate so far."""
    jid = local.submit("optimize", {"system": SYSTEM, "omega_0": PI_10, "table": {"knots": 80}})
    out: dict[str, str | None] = {}
    t = threading.Thread(target=lambda: out.setdefault("status", local.runner.run(jid)))
    t.start()
    wait_for(lambda: local.job(jid)["progress"] > 0, 120, what="an iteration")
    job = local.job(jid)
    assert job["status"] == "running" and job["message"].startswith("iteration ")
    assert "(of at most 200): energy_hub = " in job["message"]
    assert local.client.post(f"/api/v1/jobs/{jid}/cancel").json()["status"] == "running"
    t.join(30)
    assert not t.is_alive() and out["status"] == "cancelled"
    res = local.client.get(f"/api/v1/jobs/{jid}/result").json()
    assert res["status"] == "cancelled" and res["code"] == 4
    assert len(res["x"]) == 80 and res["iterations"] >= 1
