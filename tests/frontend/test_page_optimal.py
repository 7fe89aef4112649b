"""The Optimal control panel (issue 15): its default run (the least hub energy under the least
droop law's limits) as a job with progress, the optimum and the droop law overlaid with the
server's own figures, the table exported as a request's control and sent to the FE form
(whose job then carries it), and a cancel. Screenshots: tests/artifacts/frontend_optimal_*.png.
About 30 s on the 2-core machine."""

from __future__ import annotations

import json
import math
import re

from .checks import http, wait_points
from .conftest import shoot

STATE = "document.querySelector('#o-progress').dataset.status"


def test_optimal_panel_runs_overlays_exports_and_feeds_the_fe_form(page, tmp_path):
    page.goto(page.base + "/?tab=optimal")
    page.wait_for_selector("#panel-optimal:not([hidden])")
    page.click("#o-run")
    page.wait_for_selector("#o-verdict-card", timeout=120_000)
    assert page.get_attribute("#o-progress", "data-status") == "succeeded"
    assert page.get_attribute("#o-progress", "aria-valuenow") == "100.0"
    assert "Optimal: hub energy E_h" in page.inner_text("#o-verdict-card")
    # the job the page ran, and the same request answered synchronously
    job_id = page.get_attribute("#o-progress", "data-job")
    assert job_id, "the progress bar names its job"
    _, body = http("GET", f"{page.base}/api/v1/jobs/{job_id}")
    params = json.loads(body)["params"]
    assert params["limits_from"] == "least_droop" and params["system"]["arm_model"] == "lagrange"
    _, text = http("GET", f"{page.base}/api/v1/jobs/{job_id}/result")
    res = json.loads(text)
    assert res["status"] == "succeeded"
    # the overlay: both runs, six stacked rows of 1001 samples each
    names = page.evaluate("[...new Set(document.querySelector('#o-plot').data.map(t => t.name))]")
    assert len(names) == 2 and names[0].startswith("optimal (M(t), 20 knots)")
    assert names[1].startswith("least droop, M_max 411.5 N m"), names
    wait_points(page, "#o-plot", 2 * 6 * 1001)
    wait_points(page, "#o-history", len(res["history"]))
    # the comparison shows the server's figures: the optimum's replay and the droop run
    cmp = page.inner_text("#o-compare")
    for v in (res["replay"]["energy_hub"], res["reference"]["summary"]["energy_hub"]):
        assert f"{v:.4g}" in cmp or f"{v:.1f}" in cmp, (v, cmp)
    note = page.inner_text("#o-compare-note")
    ratio = res["reference"]["summary"]["energy_hub"] / res["replay"]["energy_hub"]
    assert re.search(rf"needs {ratio:.3g} times less hub energy", note), note
    assert page.locator("#o-table tbody tr").count() == 20
    # the constraints table: every imposed constraint, none missed
    assert page.locator("#o-constraints tbody tr.bad").count() == 0
    assert page.locator("#o-constraints tbody tr").count() == len(res["constraints"])
    page.console.check()
    shoot(page, "optimal")

    # the table as a request's control (JSON), equal to the result's
    with page.expect_download() as dl:
        page.click("#o-export-control")
    path = tmp_path / "control.json"
    dl.value.save_as(path)
    assert json.loads(path.read_text()) == res["control"]

    # sent to the FE form: the FE tab with the law and its table, and a job that carries it
    page.click("#o-to-fe")
    page.wait_for_selector("#panel-fe:not([hidden])")
    assert page.input_value("#f-control-law") == "table"
    assert page.input_value("#f-control-table_variable") == "time"
    knots = [float(v) for v in page.input_value("#f-control-knots").split(",")]
    torques = [float(v) for v in page.input_value("#f-control-knot_torques").split(",")]
    c = res["control"]
    assert len(knots) == len(torques) == 20
    assert all(math.isclose(a, b, rel_tol=1e-5) for a, b in zip(knots, c["knots"], strict=True))
    peak = max(c["knot_torques"])
    assert all(abs(a - b) <= 1e-5 * peak for a, b in zip(torques, c["knot_torques"], strict=True))
    page.fill("#f-mesh_width", "10")  # a coarse web and 1 s: the job only has to start
    page.fill("#f-simulation-t_end", "1")
    page.wait_for_selector("#f-submit:not([disabled])")
    page.click("#f-submit")
    page.wait_for_function("/fe\\.job=\\w+/.test(location.search)", timeout=60_000)
    fe_job = re.search(r"fe\.job=(\w+)", page.url)
    assert fe_job
    _, body = http("GET", f"{page.base}/api/v1/jobs/{fe_job.group(1)}")
    sent = json.loads(body)["params"]
    assert sent["control"]["law"] == "table" and len(sent["control"]["knots"]) == 20
    assert sent["simulation"]["omega_0"] == res["problem"]["omega_0"]
    page.console.check()


def test_optimal_panel_cancel(page):
    page.goto(page.base + "/?tab=optimal&o.table.knots=80")
    assert page.input_value("#o-table-knots") == "80"
    page.click("#o-run")
    bar = "Number(document.querySelector('#o-progress').getAttribute('aria-valuenow'))"
    page.wait_for_function(f"{STATE} === 'running' && {bar} > 0", timeout=120_000)
    assert "iteration" in page.inner_text("#o-progress-text")
    page.click("#o-cancel")
    page.wait_for_function(f"{STATE} === 'cancelled'", timeout=60_000)
    page.wait_for_function(
        "document.querySelector('.status') && "
        "/Cancelled/.test(document.querySelector('#panel-optimal .status').textContent)",
        timeout=60_000,
    )
    assert page.is_enabled("#o-run") and not page.is_enabled("#o-cancel")
    page.console.check()
