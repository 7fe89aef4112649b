"""Numerical failure: an unstable or diverging run ends as a failed job with a clear message
and the series computed so far (issue 7, item 3).

FE: ``cfl`` above 1 exceeds the explicit integrator's stable time step (``FEParams``
allows up to 4 only to exercise this); the core's instability check stops the run with
status ``failed`` and keeps the samples so far. The job is failed with that reason, and
``GET /jobs/{id}/result`` (JSON and CSV) serves the partial series, whose ``status`` is
``failed`` (``X-Job-Status: failed``). Analytical: a run that hits the step cap
(``SPINWEB_MAX_STEPS``) answers 200 with ``status`` < 0, the message and the samples so far.
"""

from __future__ import annotations

import math

import pytest
from jobs_helpers import fe_params

T_END, SAMPLES = 20.0, 101


@pytest.mark.parametrize(
    ("cfl", "reason"),
    [
        (4.0, "the hub rate became non-finite"),  # diverges to inf/nan inside a chunk
        (2.0, "the energy"),  # blows up: energy > 1.5 x (initial + torque work)
    ],
)
def test_unstable_fe_job_fails_with_the_reason_and_the_series_so_far(local, cfl, reason):
    jid = local.submit("fe", fe_params(t_end=T_END, samples=SAMPLES, cfl=cfl))
    assert local.runner.run(jid) == "failed"
    job = local.job(jid)
    assert job["status"] == "failed" and job["attempts"] == 1  # not retried: deterministic
    assert job["message"] == "failed: numerical instability"
    assert job["error"].startswith("instability at t = ") and reason in job["error"]
    assert "Series kept up to t = " in job["error"]
    assert job["result_available"] and 0.0 <= job["progress"] < 1.0

    r = local.client.get(f"/api/v1/jobs/{jid}/result")
    assert r.status_code == 200 and r.headers["x-job-status"] == "failed"
    res = r.json()
    assert res["status"] == "failed" and res["success"] is False
    assert res["message"] == job["error"]
    n = len(res["t"])
    assert 1 <= n < SAMPLES and res["t"][-1] < T_END
    assert len(res["omega_hub"]) == n and len(res["arm_length"]) == n
    # the samples kept are the ones before the blow-up: finite (JSON has no NaN anyway)
    assert all(v is not None and math.isfinite(v) for v in res["omega_hub"])

    csv = local.client.get(f"/api/v1/jobs/{jid}/result", params={"format": "csv"})
    assert csv.status_code == 200 and csv.headers["x-job-status"] == "failed"
    lines = csv.text.strip().splitlines()
    assert lines[0].startswith("t [s],arm_length [m],") and len(lines) == 1 + n


def test_failed_job_is_listed_as_failed_and_cannot_be_cancelled(local):
    jid = local.submit("fe", fe_params(t_end=T_END, samples=SAMPLES, cfl=4.0))
    assert local.runner.run(jid) == "failed"
    listed = local.client.get("/api/v1/jobs", params={"status": "failed"}).json()
    assert [j["id"] for j in listed["data"]] == [jid]
    assert local.client.post(f"/api/v1/jobs/{jid}/cancel").status_code == 409
    # a duplicate message for it runs nothing
    assert local.runner.run(jid) is None and local.job(jid)["attempts"] == 1


def test_stable_fe_job_next_to_it_succeeds(local):
    bad = local.submit("fe", fe_params(t_end=T_END, samples=SAMPLES, cfl=4.0))
    good = local.submit("fe", fe_params(t_end=T_END, samples=SAMPLES))
    assert local.runner.run(bad) == "failed"
    assert local.runner.run(good) == "succeeded"
    res = local.client.get(f"/api/v1/jobs/{good}/result").json()
    assert res["status"] == "succeeded" and len(res["t"]) == SAMPLES


def test_analytical_run_at_the_step_cap_answers_status_below_zero_and_the_samples_so_far(
    local,
):
    loc = local.make(max_steps=200)
    body = {
        "system": {"hub_mass": 100, "hub_radius": 6.3, "web_side": 100, "web_mass": 122,
                   "corner_mass": 1},
        "control": {"law": "droop", "torque_max": 126, "omega_max": math.pi / 10},
        "simulation": {"t_end": 300, "samples": 301},
    }  # fmt: skip
    r = loc.client.post("/api/v1/analytical/simulate", json=body)
    assert r.status_code == 200, r.text
    res = r.json()
    assert res["code"] < 0
    assert "more than the allowed number of integrator steps" in res["message"]
    n = len(res["t"])
    assert 1 <= n < 301 and res["t"][-1] < 300
    assert len(res["omega_hub"]) == n
    # the same request without the cap reaches t_end
    full = local.client.post("/api/v1/analytical/simulate", json=body).json()
    assert full["status"] == "succeeded" and len(full["t"]) == 301
