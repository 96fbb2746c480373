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
            images = page.evaluate(
                "Array.from(document.images).map(i => [i.alt || i.src.slice(0, 40), i.complete,"
                " i.naturalWidth])")
            overflow = page.evaluate(
                "document.documentElement.scrollWidth - document.documentElement.clientWidth")
            viewport = page.evaluate(
                "document.querySelector('meta[name=viewport]')?.getAttribute('content') || ''")
        finally:
            browser.close()
    assert errors == [], f"console errors at {screen} width: {errors}"
    assert len(images) >= 8, f"expected the paper's figures, found {len(images)} images"
    broken = [alt for alt, done, w in images if not (done and w > 0)]
    assert broken == [], f"figures that did not load: {broken}"
    assert overflow <= 1, f"the page scrolls sideways by {overflow} px at {width} px"
    assert "width=device-width" in viewport
