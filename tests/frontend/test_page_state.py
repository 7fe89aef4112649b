"""State the page must not misstate (issue 18, items 1-5) and its arm-model defaults (issue 12):
an error goes when its value is corrected, results of earlier inputs are marked after a
rejected run, no second identical run, run labels name what changed, exports wait for a
result, and the forms default to the lagrange arm model while the paper presets name "paper".
"""

from __future__ import annotations

import json

from .checks import HTTP_4XX, wait_points
from .conftest import shoot

RUN = 7 * 1001  # points of one analytical run in the stacked graphs


def error_state(pg, field: str) -> tuple[str, str | None, bool]:  # type: ignore[no-untyped-def]
    """(message, aria-invalid, row marked invalid) of a field."""
    return (
        pg.inner_text(f"#{field}-err"),
        pg.get_attribute(f"#{field}", "aria-invalid"),
        pg.evaluate(
            f"document.getElementById('{field}').closest('.field').classList.contains('invalid')"
        ),
    )


def test_errors_go_when_corrected_and_rejected_runs_mark_results_out_of_date(page):
    page.goto(page.base + "/?tab=budgets")
    wait_points(page, "#b-plot-flywheel", 10)
    page.fill("#b-system-hub_radius", "-2")
    page.click("#b-run")
    page.wait_for_function("document.getElementById('b-system-hub_radius-err').textContent !== ''")
    msg, invalid, marked = error_state(page, "b-system-hub_radius")
    assert "greater than 0" in msg and invalid == "true" and marked
    bnote = page.locator("#panel-budgets .stale-note")  # the results shown are of r_h = 1
    assert bnote.is_visible() and "earlier inputs" in bnote.inner_text()
    page.fill("#b-system-hub_radius", "1.0")  # corrected: no run needed to clear it
    assert error_state(page, "b-system-hub_radius") == ("", None, False)
    assert not bnote.is_visible()  # back to the inputs shown: up to date again
    # two bad fields on the analytical panel: correcting one leaves the other's message
    page.click("#tab-analytical")
    wait_points(page, "#a-plot", RUN)
    note = page.locator("#panel-analytical .stale-note")
    assert not note.is_visible()
    page.fill("#a-system-hub_mass", "-5")
    page.fill("#a-simulation-t_end", "0")
    page.click("#a-run")
    page.wait_for_function("document.getElementById('a-simulation-t_end-err').textContent !== ''")
    assert error_state(page, "a-system-hub_mass")[1] == "true"
    assert "Out of date" in note.inner_text()
    assert "stale" in (page.get_attribute("#panel-analytical .panel-results", "class") or "")
    shoot(page, "stale_results")
    page.fill("#a-system-hub_mass", "100")
    assert error_state(page, "a-system-hub_mass") == ("", None, False)
    assert error_state(page, "a-simulation-t_end")[1] == "true"  # not corrected yet
    assert note.is_visible()  # t_end still differs from run #1
    page.fill("#a-simulation-t_end", "200")
    assert error_state(page, "a-simulation-t_end") == ("", None, False)
    page.click("#a-run")  # a new valid run clears the mark
    wait_points(page, "#a-plot", 2 * RUN)
    assert not note.is_visible()
    page.console.check(allow=HTTP_4XX)


def test_run_with_the_inputs_shown_adds_no_identical_run(page):
    requests: list[str] = []
    page.on("request", lambda r: requests.append(r.url) if r.method == "POST" else None)
    page.goto(page.base + "/?tab=analytical")
    wait_points(page, "#a-plot", RUN)  # the default run, once
    page.click("#a-run")
    status = page.locator("#panel-analytical .status")
    status.filter(has_text="shown already").wait_for()
    assert page.locator(".runs li").count() == 1
    assert sum("/analytical/simulate" in u for u in requests) == 1
    page.click("#tab-budgets")
    wait_points(page, "#b-plot-flywheel", 10)
    page.click("#b-run")
    page.locator("#panel-budgets .status").filter(has_text="up to date").wait_for()
    assert sum("/api/v1/budgets" in u for u in requests) == 1
    page.console.check()


def test_overlay_labels_name_what_changed(page):
    page.goto(page.base + "/?tab=analytical")
    wait_points(page, "#a-plot", RUN)
    first = page.locator(".runs li .run-name").nth(0).inner_text()
    page.select_option("#a-system-arm_model", "paper")
    page.check("#a-flywheel-enabled")
    page.click("#a-run")
    wait_points(page, "#a-plot", RUN + 9 * 1001)  # the flywheel adds omega_f and P_f
    second = page.locator(".runs li .run-name").nth(1).inner_text()
    assert "arm model paper" in second and "flywheel J_f 6.26" in second, second
    assert "arm model" not in first and "flywheel" not in first, first
    page.fill("#a-system-hub_radius", "4")
    page.click("#a-run")
    wait_points(page, "#a-plot", RUN + 2 * 9 * 1001)
    third = page.locator(".runs li .run-name").nth(2).inner_text()
    assert "r_h 4 m" in third and "arm model paper" in third, third
    page.console.check()


def test_export_buttons_wait_for_a_result(page):
    page.goto(page.base + "/?tab=sizing")
    page.wait_for_selector("#panel-sizing:not([hidden])")
    for b in ("#s-export-sizing-json", "#s-export-sizing-csv", "#s-export-mission-json"):
        assert page.is_disabled(b), b
        assert "Nothing to export yet" in (page.get_attribute(b, "title") or "")
    page.click("#tab-fe")
    assert page.is_disabled("#f-export-json") and page.is_disabled("#f-export-csv")
    page.click("#tab-analytical")
    wait_points(page, "#a-plot", RUN)
    assert page.is_enabled("#a-export-csv")
    page.click("#a-clear")
    assert page.is_disabled("#a-export-csv") and page.is_disabled("#a-export-json")
    page.console.check()


def test_arm_model_defaults_to_lagrange_and_paper_presets_name_paper(page, server):
    sent: list[dict] = []

    def on_request(r) -> None:  # type: ignore[no-untyped-def]
        if r.method == "POST" and "/analytical/simulate" in r.url:
            sent.append(json.loads(r.post_data or "{}"))

    page.on("request", on_request)
    page.goto(page.base + "/?tab=analytical")
    wait_points(page, "#a-plot", RUN)
    assert page.input_value("#a-system-arm_model") == "lagrange"
    assert sent[0]["system"]["arm_model"] == "lagrange"
    assert page.input_value("#a-preset") == ""  # the default is not a paper figure
    for preset in ("fig10", "fig7", "fig9", "fig13"):
        page.select_option("#a-preset", preset)
        assert page.input_value("#a-system-arm_model") == "paper", preset
    page.click("#a-run")
    wait_points(page, "#a-plot", 2 * RUN)
    assert sent[-1]["system"]["arm_model"] == "paper"
    assert "Fig. 13" in page.locator(".runs li .run-name").nth(1).inner_text()
    for tab, field in (("sizing", "#s-system-arm_model"), ("fe", "#f-system-arm_model")):
        page.click(f"#tab-{tab}")
        assert page.input_value(field) == "lagrange", tab
    page.click("#tab-sizing")
    page.select_option("#s-preset", "fig14")
    assert page.input_value("#s-system-arm_model") == "paper"
    page.console.check()
