"""The FE panel's defaults, cost estimate, time left and numerical error (issues 12 and 18):
the form shows and sends the server's defaults (GET /api/v1/fe/defaults), the estimate is
there before submitting, the time left does not count the start-up as work, and a run of the
form's defaults shows its energy balance."""

from __future__ import annotations

import json
import re

from .checks import HTTP_4XX, http, wait_points

# form field -> path in the defaults (and in the job's params)
DEFAULT_FIELDS = {
    "f-simulation-t_end": "simulation.t_end",
    "f-simulation-samples": "simulation.samples",
    "f-mesh_width": "mesh_width",
    "f-cable-youngs_modulus": "cable.youngs_modulus",
    "f-cable-density": "cable.density",
    "f-damping": "damping",
    "f-mass_damping": "mass_damping",
    "f-contact_friction": "contact_friction",
    "f-snapshots": "snapshots",
}


def at(d: dict, path: str):  # type: ignore[no-untyped-def]
    for k in path.split("."):
        d = d[k]
    return d


def shown(text: str) -> float | None:
    return None if text == "" else float(text)


def fe_defaults(base: str, deployment: str = "one_step") -> dict:
    status, body = http("GET", f"{base}/api/v1/fe/defaults?deployment={deployment}")
    assert status == 200, body
    return json.loads(body)


def test_fe_form_runs_the_server_defaults_and_shows_the_energy_balance(page):
    d = fe_defaults(page.base)
    page.goto(page.base + "/?tab=fe")
    page.wait_for_selector("#f-submit:not([disabled])")
    for field, path in DEFAULT_FIELDS.items():
        assert shown(page.input_value(f"#{field}")) == at(d, path), field
    arms = fe_defaults(page.base, "arms")
    page.select_option("#f-deployment", "arms")
    page.wait_for_function(
        f"document.getElementById('f-arm_elements').value === '{arms['arm_elements']}'"
    )
    page.select_option("#f-deployment", "one_step")
    # the form's defaults, 20 s instead of 300 s (the same run, cut short: seconds of work)
    page.fill("#f-simulation-t_end", "20")
    page.wait_for_function("document.getElementById('f-estimate').textContent.includes('nodes')")
    page.click("#f-submit")
    page.wait_for_function("/fe\\.job=\\w+/.test(location.search)")
    job = re.search(r"fe\.job=(\w+)", page.url).group(1)  # type: ignore[union-attr]
    _, body = http("GET", f"{page.base}/api/v1/jobs/{job}")
    sent = json.loads(body)["params"]
    for path in DEFAULT_FIELDS.values():
        if path != "simulation.t_end":
            assert at(sent, path) == at(d, path), path  # sent explicitly, equal to the default
    assert "contact_friction" in sent  # sent explicitly (a null would be the sticking contact)
    assert sent["simulation"]["t_end"] == 20
    page.wait_for_selector("#f-result-title", timeout=150_000)
    page.wait_for_function(
        "document.getElementById('f-result-title').textContent.startsWith('Result of job')",
        timeout=150_000,
    )
    _, body = http("GET", f"{page.base}/api/v1/jobs/{job}/result")
    result = json.loads(body)
    assert "energy_balance" in result and result["summary"]["energy_balance_max"] < 0.05
    n = len(result["t"])
    wait_points(page, "#f-plot-balance", n)
    plotted = page.evaluate(
        """() => { const t = document.querySelector('#f-plot-balance').data
            .find(t => t.yaxis === 'y'); return Math.max(...t.y.map(v => Math.abs(v))); }"""
    )
    top = result["summary"]["energy_balance_max"]
    assert abs(plotted - top) <= 1e-9 + 1e-6 * abs(top)
    cell = page.locator("#f-plot-balance").locator("xpath=..")
    assert "energy" in cell.inner_text()
    summary = page.inner_text("#panel-fe .summary")
    assert "energy balance" in summary
    page.console.check()


def test_fe_estimate_is_on_the_form_before_submitting(page):
    page.goto(page.base + "/?tab=fe&f.mesh_width=5&f.simulation.t_end=120")
    page.wait_for_function("document.getElementById('f-estimate').textContent.includes('nodes')")
    text = page.inner_text("#f-estimate")
    d = fe_defaults(page.base)
    params = {
        "system": {"hub_mass": 100, "hub_radius": 6.3, "web_side": 100, "web_mass": 122,
                   "corner_mass": 1, "arms": 4, "arm_model": "lagrange"},
        "control": {"law": "droop", "torque_max": 126, "omega_max": 0.3141592653589793},
        "simulation": {"t_end": 120, "samples": d["simulation"]["samples"]},
        "mesh_width": 5,
    }  # fmt: skip
    status, body = http(
        "POST", f"{page.base}/api/v1/jobs/estimate", {"kind": "fe", "params": params}
    )
    assert status == 200, body
    est = json.loads(body)["estimate"]
    assert est["nodes"] == 441
    assert f"{est['nodes']} nodes" in text and f"{est['elements']} elements" in text
    assert f"{est['steps']} steps" in text and "about" in text
    page.fill("#f-mesh_width", "3")  # S / w must be even: the estimate says why it cannot run
    page.wait_for_function(
        "document.getElementById('f-estimate').textContent.includes('mesh_width')"
    )
    assert "even integer" in page.inner_text("#f-estimate")
    assert "bad" in (page.get_attribute("#f-estimate", "class") or "")
    page.fill("#f-mesh_width", "10")
    page.wait_for_function(
        "document.getElementById('f-estimate').textContent.includes('121 nodes')"
    )
    page.console.check(allow=HTTP_4XX)


def test_time_left_does_not_count_the_start_up(page):
    """The page's estimator on a timeline: 10 s of start-up at 0 %, then 1 % a second."""
    page.goto(page.base + "/")
    left = page.evaluate(
        """async () => {
          const { TimeLeft } = await import('/static/js/util.js');
          const tl = new TimeLeft();
          for (let t = 0; t <= 10; t += 1) tl.observe(0, t);    // compiling, building
          const out = [];
          for (let t = 12; t <= 40; t += 2) {                  // p = 0.01 (t - 10)
            const p = 0.01 * (t - 10);
            tl.observe(p, t);
            out.push([t, p, tl.left(p, t)]);
          }
          return out;
        }"""
    )
    first = left[0]
    assert first[2] is None or first[2] != first[2]  # NaN: no rate from one report
    for t, p, est in left[1:]:
        truth = (1 - p) / 0.01  # seconds left at 1 % a second
        assert abs(est - truth) < 1e-6 * truth, (t, est, truth)  # counting from t = 0: 2x
    page.console.check()
