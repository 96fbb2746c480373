"""The report opens cleanly in a real browser at desktop and phone widths.

Chromium comes from the distribution's packages (``.ci/run`` installs it) and is driven by
Playwright pointed at that executable, headless and with ``--no-sandbox`` since CI runs as
root. Outside CI the test is skipped when no Chromium is installed.
"""

from __future__ import annotations

import os
import shutil

import pytest

WIDTHS = {"desktop": (1280, 900), "phone": (390, 844)}


def _chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        exe = None
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("CI must run the browser test: install chromium and playwright")
        pytest.skip("no chromium/playwright on this machine")
    return exe


_FIGURES_JS = """Array.from(document.images).map(i => {
    const box = i.closest('figure');
    return {alt: i.alt, complete: i.complete, natural: i.naturalWidth,
            width: i.getBoundingClientRect().width, box: box ? box.clientWidth : -1,
            src: i.currentSrc === i.src ? 'src' : 'srcset'};
})"""
_LAYOUT_JS = """(() => {
    const t1 = document.querySelector('table.t1');
    const wrap = t1 && t1.parentElement;
    return {overflow: document.documentElement.scrollWidth - document.documentElement.clientWidth,
            viewport: document.querySelector('meta[name=viewport]')?.getAttribute('content') || '',
            t1_box: wrap ? wrap.clientWidth : -1, t1_scroll: wrap ? wrap.scrollWidth : -1,
            t1_scrolls: wrap ? getComputedStyle(wrap).overflowX : '',
            legend: (document.querySelector('p.legend') || {}).textContent || '',
            provenance: (document.getElementById('provenance') || {}).textContent || '',
            top: (document.querySelector('p.prov') || {}).textContent || '',
            fig12_title: document.body.textContent.includes('Fig. 12: sliding-mode control of C1-C4')};
})()"""


@pytest.mark.parametrize("screen", WIDTHS)
def test_report_in_a_browser(quick_report, screen):
    from playwright.sync_api import sync_playwright

    exe = _chromium()
    width, height = WIDTHS[screen]
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=exe, args=["--no-sandbox", "--headless=new"])
        try:
            page = browser.new_page(viewport={"width": width, "height": height})
            errors: list[str] = []
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(quick_report.as_uri())
            page.wait_for_load_state("load")
            page.evaluate("document.querySelectorAll('details').forEach(d => d.open = true)")
            images = page.evaluate(_FIGURES_JS)
            layout = page.evaluate(_LAYOUT_JS)
        finally:
            browser.close()
    assert errors == [], f"console errors at {screen} width: {errors}"
    assert len(images) >= 8, f"expected the paper's figures, found {len(images)} images"
    alts = [i["alt"] for i in images]
    assert all(f"Fig. {k}" in alts for k in ("5", "6", "7", "8", "11", "12", "13", "14")), alts
    assert any(a.startswith("Time response: C1") for a in alts), "no time response for C1"
    broken = [i["alt"] for i in images if not (i["complete"] and i["natural"] > 0)]
    assert broken == [], f"figures that did not load: {broken}"
    too_wide = [(i["alt"], i["width"], i["box"]) for i in images if i["width"] > i["box"] + 0.5]
    assert too_wide == [], f"figures wider than their box at {width} px: {too_wide}"
    fig12 = next(i for i in images if i["alt"] == "Fig. 12")
    assert fig12["src"] == ("srcset" if width <= 640 else "src"), "Fig. 12 layout for this width"
    assert layout["overflow"] <= 1, f"the page scrolls sideways by {layout['overflow']} px at {width} px"
    assert "width=device-width" in layout["viewport"]
    assert layout["t1_box"] <= width and layout["t1_scrolls"] == "auto"
    if width < 600:
        assert layout["t1_scroll"] > layout["t1_box"], "Table 1 should scroll inside its box on a phone"
    assert "within a factor of two" in layout["legend"] and "red" in layout["legend"]
    assert all(k in layout["provenance"] for k in ("version", "git commit", "date (UTC)", "command line"))
    assert "pneuhaptic" in layout["top"] and layout["fig12_title"]
