"""The Dispersion panel (issue 14): it builds the study from its form, runs it as a
``dispersion`` job on the server's worker, shows the probability with its interval, the
histograms of the figures with the limits drawn, the tornado chart, exports the members as
CSV, and a cancel ends it with the result of the members that ran."""

from __future__ import annotations

import json
import re

from .checks import HTTP_4XX, http
from .conftest import shoot

# values in the histogram traces of a Plotly div
HIST = """sel => {
  const d = document.querySelector(sel);
  if (!d || !d.data) return -1;
  return d.data.filter(t => t.type === 'histogram').reduce((n, t) => n + t.x.length, 0);
}"""


def job_of(page) -> str:  # type: ignore[no-untyped-def]
    page.wait_for_function("/d\\.job=\\w+/.test(location.search)")
    return re.search(r"d\.job=(\w+)", page.url).group(1)  # type: ignore[union-attr]


def result_of(page, job: str) -> dict:  # type: ignore[no-untyped-def]
    status, body = http("GET", f"{page.base}/api/v1/jobs/{job}/result")
    assert status == 200, body
    return json.loads(body)


def test_the_panel_runs_the_papers_droop_study_and_shows_what_it_found(page):
    """The form's defaults are the paper's droop study (docs/dispersion.md) with 300
    members and a torque limit; what the page shows is the server's result."""
    page.goto(page.base + "/?tab=dispersion")
    page.fill("#d-members", "300")
    page.fill("#d-criteria-torque_limit", "64")
    page.click("#d-submit")
    job = job_of(page)
    _, body = http("GET", f"{page.base}/api/v1/jobs/{job}")
    sent = json.loads(body)["params"]
    assert sent["members"] == 300 and sent["model"] == "analytical"
    assert sent["base"]["system"]["hub_inertia"] == 1984.5
    assert sent["base"]["control"]["torque_max"] == 66
    assert [d["path"] for d in sent["dispersed"]] == [
        "system.hub_mass",
        "system.hub_inertia",
        "control.torque_max",
        "simulation.omega_0",
    ]
    assert abs(sent["dispersed"][3]["upper"] - 1.02 * 0.3141592653589793) < 1e-15
    page.wait_for_function(
        "document.getElementById('d-result-title').textContent.startsWith('Result of study')",
        timeout=120_000,
    )
    res = result_of(page, job)
    p = res["probability"]
    text = page.inner_text("#d-probability")
    assert f"{p['successes']} of 300 members succeeded" in text
    assert f"{p['estimate']:.3g}" in text
    assert res["failures"]["torque_limit"] > 0  # the limit bites: some members pass 64 N m
    assert "torque_limit" in page.inner_text("#d-failures")
    # every member with the figure is in its histogram; the limit is drawn on its chart
    for key, stats in res["statistics"].items():
        assert page.evaluate(HIST, f"#d-hist-{key}") == stats["n"], key
    shapes = page.evaluate("document.querySelector('#d-hist-torque_peak').layout.shapes")
    assert any(s["x0"] == 64 and s["line"]["color"] == "#d62728" for s in shapes)
    assert {round(s["x0"], 9) for s in shapes} >= {
        round(res["statistics"]["torque_peak"][q], 9) for q in ("p5", "p50", "p95")
    }
    # the tornado: one bar per input, the correlations of the result, largest on top
    bars = page.evaluate("document.querySelector('#d-plot-tornado').data[0]")
    sens = res["sensitivity"]
    rho = {i: r["rho"] for i, r in zip(sens["inputs"], sens["spearman"]["success"], strict=True)}
    assert dict(zip(bars["y"], bars["x"], strict=True)) == rho
    assert bars["y"][-1] == res["sensitivity"]["most_influential"]["success"]
    page.select_option("#d-tornado-output", "t_deployed")
    page.wait_for_function(
        "document.getElementById('d-sensitivity-note').textContent.includes('t_deployed')"
    )
    # the members as CSV: the server's, one row per member
    with page.expect_download() as dl:
        page.click("#d-export-csv")
    with open(dl.value.path()) as f:
        rows = f.read().splitlines()
    assert len(rows) == 301 and rows[0].startswith("member,system.hub_mass [kg]")
    shoot(page, "dispersion")
    # a reload shows the same study again (its id is in the URL)
    page.reload()
    page.wait_for_function(
        "document.getElementById('d-probability').textContent.includes('members succeeded')"
    )
    assert page.input_value("#d-members") == "300"
    page.console.check()


def test_a_bad_input_is_shown_at_its_row_and_a_cancel_gives_the_members_that_ran(page):
    page.goto(page.base + "/?tab=dispersion")
    page.fill("[name=d-row-0-b]", "-3")  # the hub mass's std
    page.click("#d-submit")
    page.wait_for_selector("#d-rows-error:not([hidden])")
    assert "input 1" in page.inner_text("#d-rows-error")
    assert "greater than 0" in page.inner_text("#d-rows-error")
    assert "invalid" in (page.get_attribute("#d-rows [data-row='0']", "class") or "")
    page.fill("[name=d-row-0-b]", "3")
    # a study of 40 tasks on one worker: cancelled while its members run
    page.fill("#d-members", "20000")
    page.click("#d-submit")
    job = job_of(page)
    page.wait_for_function(
        "Number(document.getElementById('d-progress').getAttribute('aria-valuenow')) > 0",
        timeout=120_000,
    )
    page.click("#d-cancel")
    page.wait_for_function(
        "document.getElementById('d-probability').textContent.includes('Cancelled after')",
        timeout=60_000,
    )
    res = result_of(page, job)
    assert res["status"] == "cancelled" and 0 < res["members_run"] < 20000
    assert f"of {res['members_run']} members succeeded" in page.inner_text("#d-probability")
    page.console.check(allow=HTTP_4XX)
