"""Axes and layout (issue 18, items 6-7): log axes labelled with values in full, the t_min
marker named, legends off the charts' frames (the checks here, run in test_page's default
runs of those panels), drop-downs wide enough for their options, and the analytical summary
readable on a 400 px screen."""

from __future__ import annotations

from .checks import wait_points
from .conftest import NARROW, WIDE

# widest option text of every visible select against the room it has (font of the select)
SELECTS = """() => {
  const ctx = document.createElement('canvas').getContext('2d');
  const out = [];
  for (const s of document.querySelectorAll('select')) {
    if (!s.offsetParent) continue;
    const cs = getComputedStyle(s);
    ctx.font = `${cs.fontWeight} ${cs.fontSize} ${cs.fontFamily}`;
    const widest = Math.max(...[...s.options].map(o => ctx.measureText(o.text).width));
    const room = s.clientWidth - parseFloat(cs.paddingLeft) - parseFloat(cs.paddingRight) - 18;
    out.push([s.id, Math.round(widest), Math.round(room)]);
  }
  return out;
}"""


def test_drop_downs_show_their_whole_text(page):
    cut = []
    seen = 0
    for size in (WIDE, NARROW):
        page.set_viewport_size(size)
        # with the flywheel on, its drop-down shows too
        page.goto(f"{page.base}/?tab=analytical&a.flywheel.enabled=true")
        for tab in ("analytical", "budgets", "sizing", "fe"):
            page.click(f"#tab-{tab}")
            page.wait_for_selector(f"#panel-{tab}:not([hidden])")
            if tab == "fe":
                page.wait_for_selector("#f-submit:not([disabled])")
            for sid, widest, room in page.evaluate(SELECTS):
                seen += 1
                if widest > room:
                    cut.append(f"{tab} {size['width']} px: #{sid} needs {widest} px, has {room}")
    assert seen >= 2 * 10 and not cut, cut


def test_summary_table_fits_a_phone(page):
    page.set_viewport_size(NARROW)
    page.goto(page.base + "/?tab=analytical")
    wait_points(page, "#a-plot", 7 * 1001)
    cells = page.locator("#panel-analytical .summary table.data td")
    assert cells.count() >= 8
    overflow = page.evaluate(
        """() => [...document.querySelectorAll('#panel-analytical .summary table.data td')]
        .filter(td => td.getBoundingClientRect().right > window.innerWidth + 0.5)
        .map(td => td.dataset.label)"""
    )
    assert overflow == [], overflow
    flags = page.locator("#panel-analytical .summary td[data-label='flags']")
    assert flags.is_visible() and "hub reversed" in flags.inner_text()
    page.console.check()
