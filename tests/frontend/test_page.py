"""The page in headless chromium: loads cleanly, every panel's default run plots data, an FE job
runs to done with a moving progress bar, a bad field shows the server's message at the field,
and a shared URL restores the inputs. Screenshots go to tests/artifacts/frontend_*.png."""

from __future__ import annotations

import json
import re
import time
import urllib.error
import urllib.request

import pytest

from .checks import (
    HTTP_4XX,
    check_fe_result,
    check_flywheel_axes,
    check_sizing_axes,
    http,
    points,
    wait_points,
    wait_text,
)
from .conftest import NARROW, shoot


def test_page_loads_without_console_errors(page):
    page.goto(page.base + "/")
    page.wait_for_selector("#tab-analytical[aria-selected=true]")
    wait_points(page, "#a-plot", 7 * 1001)  # the default run (Fig. 10) plots itself
    for tab in ("budgets", "sizing", "fe", "analytical"):
        page.click(f"#tab-{tab}")
        page.wait_for_selector(f"#panel-{tab}:not([hidden])")
    wait_points(page, "#b-plot-flywheel")
    page.wait_for_timeout(500)
    assert page.title().startswith("spinweb")
    assert page.inner_text("#health").startswith("API ok")
    page.console.check()


def test_static_serving(server):
    status, body = http("GET", server + "/")
    assert status == 200 and "<title>spinweb" in body
    status, js = http("GET", server + "/vendor/plotly.min.js")
    assert status == 200 and len(js) > 1_000_000
    for bad in (
        "/static/../pyproject.toml",
        "/static/%2e%2e/pyproject.toml",
        "/static/..%2fpyproject.toml",
    ):
        assert http("GET", server + bad)[0] == 404, bad
    with urllib.request.urlopen(server + "/") as r:
        assert "default-src 'self'" in r.headers["Content-Security-Policy"]
        assert r.headers["X-Content-Type-Options"] == "nosniff"
    assert http("GET", server + "/docs")[0] == 200
    assert http("GET", server + "/api/v1/health")[0] == 200


def test_keyboard_tabs(page):
    page.goto(page.base + "/")
    page.focus("#tab-analytical")
    page.keyboard.press("ArrowRight")
    page.wait_for_selector("#tab-budgets[aria-selected=true]")
    assert page.evaluate("document.activeElement.id") == "tab-budgets"
    page.keyboard.press("End")
    page.wait_for_selector("#panel-fe:not([hidden])")
    assert "tab=fe" in page.url


def test_analytical_default_run_and_overlay(page):
    page.goto(page.base + "/?tab=analytical")
    n = wait_points(page, "#a-plot", 7 * 1001)
    assert n == 7 * 1001  # L_a, alpha, omega_h, omega_c, M_h, N, P_h of one run
    assert page.input_value("#a-preset") == ""  # the default (lagrange arms) is no paper figure
    page.select_option("#a-preset", "fig7")  # uncontrolled: overlay a second run
    assert page.input_value("#a-control-law") == "none"
    page.click("#a-run")
    wait_points(page, "#a-plot", 2 * 7 * 1001)
    assert page.locator(".runs li").count() == 2
    rows = page.locator("#panel-analytical table.data tbody tr")
    assert rows.count() == 2
    assert "hub reversed" in rows.nth(1).inner_text()  # Fig. 7: the hub reverses
    with page.expect_download() as dl:
        page.click("#a-export-csv")
    assert dl.value.suggested_filename.endswith(".csv")
    with open(dl.value.path()) as f:
        assert f.readline().startswith("t,arm_length,alpha")
    page.console.check()
    shoot(page, "analytical")


def test_budgets_default_run(page):
    page.goto(page.base + "/?tab=budgets")
    wait_points(page, "#b-plot-budget", 6)
    wait_points(page, "#b-plot-flywheel", 10)
    verdict = page.locator("#b-verdict")
    assert "feasible" in (verdict.get_attribute("class") or "")
    assert "Flywheel feasible" in verdict.inner_text()
    text = page.inner_text("#panel-budgets .panel-results")
    assert "[kg m²]" in text and "[rad/s]" in text and "[J]" in text
    check_flywheel_axes(page)
    page.console.check()
    shoot(page, "budgets")


def test_sizing_default_runs(page):
    page.goto(page.base + "/?tab=sizing")
    page.click("#s-run")
    for key in ("t_deployed", "torque_max", "power_hub_peak", "power_flywheel_peak"):
        wait_points(page, f"#s-plot-{key}", 20, timeout=120_000)
        plot = f"document.querySelector('#s-plot-{key}')"
        assert page.evaluate(f"{plot}.layout.xaxis.type") == "log"
        assert page.evaluate(f"{plot}.layout.yaxis.type") == "log"
        assert page.evaluate(f"{plot}.data.length") == 5  # one trace per r_h
    check_sizing_axes(page)
    page.click("#s-mission")
    page.wait_for_selector("#s-recommended", timeout=120_000)
    assert "Recommended design" in page.inner_text("#s-recommended")
    wait_points(page, "#s-plot-mission", 5)
    assert "binding limit" in page.inner_text("#s-mission-result")
    page.console.check()
    shoot(page, "sizing")


def test_fe_job_runs_to_done(page):
    status, _ = http("POST", page.base + "/api/v1/jobs", {})
    if status in (404, 405):
        pytest.fail(f"POST /api/v1/jobs answers {status}")
    # a tiny mesh through the URL: 5 m mesh (441 nodes), 120 s, a few seconds of work
    q = "tab=fe&f.mesh_width=5&f.simulation.t_end=120&f.simulation.samples=241&f.snapshots=12"
    page.goto(f"{page.base}/?{q}&f.contact_friction=0.3")
    assert page.input_value("#f-mesh_width") == "5"
    assert page.input_value("#f-contact_friction") == "0.3"
    page.click("#f-submit")
    seen: list[float] = []
    texts: set[str] = set()
    deadline = time.monotonic() + 150
    while time.monotonic() < deadline:
        v = float(page.get_attribute("#f-progress", "aria-valuenow") or 0)
        if not seen or v != seen[-1]:
            seen.append(v)
            texts.add(page.inner_text("#f-progress-text"))
        if page.evaluate("() => !!document.querySelector('#f-plot-3d').data"):
            break
        page.wait_for_timeout(100)
    else:
        pytest.fail(f"the FE job did not finish; progress {seen}; {page.inner_text('.status')}")
    assert seen[-1] == 100.0
    assert any(0.0 < v < 100.0 for v in seen), f"the bar did not move through the run: {seen}"
    assert "done" in page.inner_text("#f-progress-text")
    assert any(" left" in t for t in texts), texts  # the estimated time left was shown
    wait_points(page, "#f-plot", 7 * 241)  # FE and the analytical model, same input
    names = page.evaluate("[...new Set(document.querySelector('#f-plot').data.map(t => t.name))]")
    assert names == ["FE", "analytical"]
    wait_points(page, "#f-plot-diag", 5 * 241)
    assert page.get_attribute("#f-slider", "max") == "11"
    page.locator("#f-play").scroll_into_view_if_needed()
    page.evaluate("document.getElementById('f-play').scrollIntoView({block: 'center'})")
    t0 = page.inner_text("#f-time")
    page.focus("#f-play")
    page.keyboard.press("Enter")  # play with the keyboard
    page.wait_for_function(f"document.getElementById('f-time').textContent !== {json.dumps(t0)}")
    page.keyboard.press("Enter")  # pause
    assert "Play" in page.inner_text("#f-play")
    page.fill("#f-slider", "11")
    page.dispatch_event("#f-slider", "input")
    assert "(12/12)" in page.inner_text("#f-time")
    assert "succeeded" in page.inner_text("#f-jobs")
    job = re.search(r"fe\.job=(\w+)", page.url)
    assert job
    _, body = http("GET", f"{page.base}/api/v1/jobs/{job.group(1)}")
    assert json.loads(body)["params"]["contact_friction"] == 0.3  # the optional field was sent
    check_fe_result(page, job.group(1))
    page.console.check()
    shoot(page, "fe")


def test_fe_cancel(page):
    status, _ = http("POST", page.base + "/api/v1/jobs", {})
    if status in (404, 405):
        pytest.fail(f"POST /api/v1/jobs answers {status}")
    page.goto(f"{page.base}/?tab=fe&f.mesh_width=5&f.simulation.t_end=3000&f.snapshots=0")
    page.click("#f-submit")
    state = "document.querySelector('#f-progress').dataset.status"
    page.wait_for_function(f"{state} === 'running'", timeout=60_000)
    bar = "Number(document.querySelector('#f-progress').getAttribute('aria-valuenow'))"
    page.wait_for_function(f"{bar} > 0", timeout=60_000)
    page.click("#f-cancel")
    page.wait_for_function(f"{state} === 'cancelled'", timeout=60_000)
    assert "cancelled" in page.inner_text("#f-progress-text")
    # the series computed until the cancel are shown, marked partial
    page.wait_for_function(
        "document.getElementById('f-result-title').textContent.startsWith('Partial result')",
        timeout=60_000,
    )
    assert points(page, "#f-plot") > 7  # FE samples up to the cancel (and the analytical run)
    assert "Cancelled" in page.inner_text("#f-explain")
    row = page.locator("#f-jobs tr.current")
    assert "Show partial" in row.inner_text() and "cancelled" in row.inner_text()


def test_invalid_field_shows_message(page):
    page.goto(page.base + "/?tab=analytical")
    wait_points(page, "#a-plot", 7 * 1001)
    page.fill("#a-system-hub_radius", "-1")
    page.click("#a-run")
    err = page.locator("#a-system-hub_radius-err")
    err.wait_for(state="visible")
    assert "greater than 0" in err.inner_text()
    assert page.get_attribute("#a-system-hub_radius", "aria-invalid") == "true"
    page.fill("#a-system-hub_radius", "60")  # a rule across fields: r_h < H
    page.click("#a-run")
    wait_text(page, "#a-system-hub_radius-err", "arm length")
    page.fill("#a-system-hub_radius", "6.3")
    page.fill("#a-control-torque_max", "lots")
    page.click("#a-run")
    wait_text(page, "#a-control-torque_max-err", "number")
    assert page.inner_text("#a-system-hub_radius-err") == ""
    # a bad grid value is named by its position
    page.click("#tab-sizing")
    page.fill("#s-omega_max", "0.1, -2")
    page.click("#s-run")
    wait_text(page, "#s-omega_max-err", "value 2")
    page.console.check(allow=HTTP_4XX)
    shoot(page, "invalid_field")


def test_shared_url_restores_inputs(page, browser):
    page.goto(page.base + "/?tab=analytical")
    page.select_option("#a-control-law", "spin_up")
    page.fill("#a-control-ramp_time", "50")
    page.fill("#a-system-hub_radius", "4")
    page.click("#tab-budgets")
    page.fill("#b-radius", "0.5")
    page.wait_for_function("location.search.includes('b.radius=0.5')")
    url = page.url
    assert "a.control.law=spin_up" in url and "a.control.ramp_time=50" in url
    other = browser.new_page(viewport=NARROW)
    try:
        other.goto(url)
        other.wait_for_selector("#panel-budgets:not([hidden])")
        assert other.input_value("#b-radius") == "0.5"
        other.click("#tab-analytical")
        assert other.input_value("#a-control-law") == "spin_up"
        assert other.input_value("#a-control-ramp_time") == "50"
        assert other.input_value("#a-system-hub_radius") == "4"
        assert other.is_visible("#a-control-ramp_time")
        assert not other.is_visible("#a-control-torque_max")  # fields follow the law
        wait_points(other, "#a-plot", 7 * 1001)  # and the restored inputs run
        other.reload()
        other.wait_for_selector("#panel-analytical:not([hidden])")
        assert other.input_value("#a-control-ramp_time") == "50"
    finally:
        other.close()
