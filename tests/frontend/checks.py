"""Helpers and checks shared by the browser tests (points plotted, HTTP, axes, FE results)."""

from __future__ import annotations

import json
import math
import re
import urllib.error
import urllib.request

# values plotted in all traces of a Plotly div (y, x of horizontal bars, z; 0 when not plotted)
POINTS = """sel => {
  const d = document.querySelector(sel);
  if (!d || !d.data) return 0;
  let n = 0;
  const num = a => (Array.isArray(a) ? a.filter(v => v !== null && Number.isFinite(v)).length : 0);
  for (const t of d.data) {
    n += (t.type === 'bar' && t.orientation === 'h' ? num(t.x) : num(t.y)) + num(t.z);
  }
  return n;
}"""
# Chrome logs a failed request (HTTP 4xx) as a console error: expected where we provoke one
HTTP_4XX = ("the server responded with a status of 4",)


def points(pg, sel: str) -> int:  # type: ignore[no-untyped-def]
    return int(pg.evaluate(POINTS, sel))


def wait_points(pg, sel: str, least: int = 2, timeout: float = 60_000) -> int:  # type: ignore[no-untyped-def]
    pg.wait_for_function(f"() => ({POINTS})({json.dumps(sel)}) >= {least}", timeout=timeout)
    return points(pg, sel)


def wait_text(pg, sel: str, text: str) -> None:  # type: ignore[no-untyped-def]
    js = f"document.querySelector({json.dumps(sel)}).textContent.includes({json.dumps(text)})"
    pg.wait_for_function(js)


def http(method: str, url: str, body: dict | None = None) -> tuple[int, str]:
    data = None if body is None else json.dumps(body).encode()
    headers = {"Content-Type": "application/json"}
    req = urllib.request.Request(url, data=data, method=method, headers=headers)
    try:
        with urllib.request.urlopen(req, timeout=30) as r:
            return r.status, r.read().decode()
    except urllib.error.HTTPError as e:
        return e.code, e.read().decode()


# the rendered tick labels of a Plotly axis (Plotly writes the minus as U+2212)
TICKS = """([sel, ax]) => [
  ...document.querySelectorAll(`${sel} .${ax}axislayer-above .${ax}tick text`),
].map(t => t.textContent.replace('\u2212', '-'))"""


def tick_labels(pg, sel: str, ax: str) -> list[str]:  # type: ignore[no-untyped-def]
    return list(pg.evaluate(TICKS, [sel, ax]))


def check_flywheel_axes(pg) -> None:  # type: ignore[no-untyped-def]
    """The flywheel chart: 1-2-5 values in full, unlabelled minor ticks, t_min written out."""
    pg.wait_for_timeout(300)
    xs = tick_labels(pg, "#b-plot-flywheel", "x")
    ys = tick_labels(pg, "#b-plot-flywheel", "y")
    # thickness 10-105 mm and rate 300-3000 rad/s: never a bare minor digit ("2 3 ... 9")
    assert xs == ["20", "50", "100"], xs
    assert ys == ["500", "1000", "2000"], ys
    layout = pg.evaluate("document.querySelector('#b-plot-flywheel').layout")
    assert 30 in layout["xaxis"]["minor"]["tickvals"]  # minor ticks stay, unlabelled
    (note,) = layout["annotations"]  # the t_min marker: a dotted line, its value at it
    assert note["text"] == "t<sub>min</sub> = 30.24 mm"
    assert math.isclose(10 ** note["x"], 30.24, rel_tol=1e-3)
    assert math.isclose(layout["shapes"][0]["x0"], 30.24, rel_tol=1e-3)
    assert layout["legend"]["y"] < 0  # below the chart, off its frame


def check_sizing_axes(pg) -> None:  # type: ignore[no-untyped-def]
    """Fig. 14: omega_max labelled at 1, 2, 5 in full, y at decades; one legend above."""
    pg.wait_for_timeout(300)
    for key in ("t_deployed", "torque_max", "power_hub_peak", "power_flywheel_peak"):
        xs = tick_labels(pg, f"#s-plot-{key}", "x")
        assert xs == ["0.01", "0.02", "0.05", "0.1", "0.2", "0.5", "1"], (key, xs)
        ys = [as_number(t) for t in tick_labels(pg, f"#s-plot-{key}", "y")]
        for v in ys:  # each a power of ten times 1, 2 or 5
            m = v / 10 ** math.floor(math.log10(v) + 1e-9)
            assert min(abs(m - k) for k in (1, 2, 5)) < 1e-6, (key, ys)
        assert len(ys) >= 3, (key, ys)
        assert pg.evaluate(f"document.querySelector('#s-plot-{key}').layout.showlegend") is False
    legend = pg.locator("#s-legend li")
    assert legend.count() == 5 and "rh = 6.3 m" in legend.nth(4).inner_text()
    box = pg.locator("#s-legend").bounding_box()
    plot = pg.locator("#s-plot-t_deployed").bounding_box()
    assert box and plot and box["y"] + box["height"] <= plot["y"]  # above the charts


def as_number(label: str) -> float:
    """A tick label as a number: '0.05', '2000', '10⁻⁴'."""
    sup = str.maketrans("⁻⁰¹²³⁴⁵⁶⁷⁸⁹", "-0123456789")
    if re.fullmatch("10[⁻⁰¹²³⁴⁵⁶⁷⁸⁹]+", label):
        return 10.0 ** int(label[2:].translate(sup))
    return float(label)


def check_fe_result(page, job: str) -> None:  # type: ignore[no-untyped-def]
    """A finished 5 m mesh, 120 s job on screen (too short for the web to tension): the
    verdicts with their meaning, the H_fe note, the job list's case and created time, and
    the 3D view by cable state."""
    result = json.loads(http("GET", f"{page.base}/api/v1/jobs/{job}/result")[1])
    s = result["summary"]
    title = page.inner_text("#f-result-title")
    assert "one step · w 5 m · 120 s · droop 126 N m" in title, title
    # the job list: the case and when it was made
    row = page.locator("#f-jobs tr.current")
    assert "one step · w 5 m · 120 s" in row.inner_text()
    assert re.search(r"\d{1,2}:\d{2}:\d{2}", row.inner_text())
    # verdicts: what they mean, what the paper reported, what changes them
    box = page.locator("#f-explain")
    if s["deployed"] is False:
        nd = box.locator("details[data-verdict='not deployed']")
        text = nd.inner_text()
        assert "≥ 95 % of S/√2" in text and "The paper" in text
        assert "Settings that change it" in text
        assert "t_end = 120 s" in text  # too short: the paper's web tensioned near 200 s
    if s["hub_reversed"]:
        hr = box.locator("details[data-verdict='hub reversal']")
        hr.locator("summary").click() if not hr.evaluate("d => d.open") else None
        assert "What changes it" in hr.inner_text()
    note = page.inner_text("#f-arm-note")
    hfe = s["arm_length_full"]
    assert hfe == s["arm_material"] < s["corner_radius_deployed"]
    assert f"H_fe = {hfe:g} m" in note and f"0.95 H_fe = {0.95 * hfe:g} m" in note, note
    assert "H = 50 m" in note
    # the 3D view: cables by state, counts in the legend, no tick label at a box corner
    legend = page.locator("#f-web-legend li[data-state]")
    assert legend.count() == 3
    counts = {li.get_attribute("data-state"): int(li.get_attribute("data-count") or -1)
              for li in legend.all()}  # fmt: skip
    elements = len(result["snapshots"]["elements"])
    assert sum(counts.values()) == elements and counts["hub"] > 0
    traces = page.evaluate(
        "document.querySelector('#f-plot-3d').data.map(t => [t.name, t.line.color])"
    )
    assert [t[0] for t in traces[:3]] == ["taut", "slack", "on the hub"]
    assert len({t[1] for t in traces[:3]}) == 3
    scene = page.evaluate("document.querySelector('#f-plot-3d').layout.scene")
    for ax in ("xaxis", "yaxis", "zaxis"):
        top = scene[ax]["range"][1]
        assert all(abs(v) < 0.9 * top for v in scene[ax]["tickvals"]), (ax, scene[ax])
    # the page's taut share at the last snapshot against the solver's, both at t_end
    free = counts["taut"] + counts["slack"]
    assert abs(counts["taut"] / free - result["taut_fraction"][-1]) < 0.1, (counts, s)
    assert points(page, "#f-plot") >= 7 * 241
