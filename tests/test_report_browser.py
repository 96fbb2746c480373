"""Every report opens cleanly in a real browser at desktop and phone widths, and its numbers
read as numbers.

The pages: the reproduction (the shared ``reproduce --quick`` of conftest), the shoe (a
two-step walk on the stone), the design study (its report written from a small synthetic
sweep table, no twin runs: the page, not the study, is under test) and the calibration
(the default twin's own quick sealed compression). Each is opened at 1280 and 390 px:
the page never scrolls sideways (and does not hide it with ``overflow-x: hidden``), every
table fits its box or scrolls inside it, every image loads and fits its column, the
console stays clean, and no element shows JSON or a wall of raw text (over 2,000
characters). The number test reads the same pages without a browser.

Chromium comes from the distribution's packages (``.ci/run`` installs it) and is driven by
Playwright pointed at that executable, headless and with ``--no-sandbox`` since CI runs as
root. Outside CI the browser tests are skipped when no Chromium is installed.
"""

from __future__ import annotations

import html as _html
import os
import re
import shutil
import warnings
from pathlib import Path

import pytest

from pneuhaptic.report.numbers import too_precise

WIDTHS = {"desktop": (1280, 900), "phone": (390, 844)}
PAGES = ("reproduce", "shoe", "design", "calibrate")
RAW_TEXT_MAX = 2000
"""Most characters of text an element may hold directly (a dump is longer) [-]."""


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


@pytest.fixture(scope="module")
def shoe_page(tmp_path_factory) -> Path:
    from pneuhaptic.errors import PneuhapticWarning
    from pneuhaptic.report.shoe import write_shoe_report
    from pneuhaptic.shoe.walk import walk

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        result = walk("stone@heel_lateral", n_steps=2)
    return write_shoe_report(result, tmp_path_factory.mktemp("shoe"))


@pytest.fixture(scope="module")
def design_page(tmp_path_factory) -> Path:
    import numpy as np

    from pneuhaptic.report.design import write_design_report
    from pneuhaptic.sim.params import TwinParams
    from pneuhaptic.studies.analysis import summary
    from pneuhaptic.studies.levers import lever_values
    from pneuhaptic.studies.store import rows_frame

    start = lever_values(TwinParams())
    rng = np.random.default_rng(3)
    rows = []
    for i, (f, s, x) in enumerate((f, s, x) for f in (40, 60, 80, 120) for s in (10, 15, 20)
                                  for x in (0, -5)):
        # a made-up but physically ordered table: bandwidth rises with PWM and supply,
        # air with supply, tracking error falls with bandwidth
        bw = 4.0 + 0.05 * f + 0.2 * s - 0.1 * x + rng.normal(0, 0.3)
        rows.append({**start, "design_id": f"d{i}", "status": "ok", "pwm_hz": f,
                     "supply_psig": s, "exhaust_psig": x,
                     "n_changes": int(f != 40) + int(s != 10) + int(x != 0),
                     "bandwidth_hz": bw, "bandwidth_source": "eq8", "sweep_max_hz": 20.0,
                     "air_ml_per_compression": 60.0 + 6.0 * s - 2.0 * x + rng.normal(0, 2),
                     "track_mean_N": 14.0 - 0.6 * bw + rng.normal(0, 0.3), "track_std_N": 3.0,
                     "switching_hz": 1.2 * f, "peak_pressure_psi": 0.6 * s, "safe_frac": 0.0})
    rows[0].update(pwm_hz=start["pwm_hz"], supply_psig=start["supply_psig"],
                   exhaust_psig=start["exhaust_psig"], n_changes=0)
    table = rows_frame(rows)
    return write_design_report(table, summary(table), tmp_path_factory.mktemp("design"))


@pytest.fixture(scope="module")
def calibrate_page(tmp_path_factory) -> Path:
    from pneuhaptic.procedures import catalog as pr
    from pneuhaptic.report.calibrate import write_report
    from pneuhaptic.workflows.calibrate import calibrate

    cal = calibrate({"volume": pr.volume_test(quick=True).frame})
    return write_report(cal, tmp_path_factory.mktemp("calibrate"))


SLOW = {"shoe", "calibrate"}
"""Pages whose inputs cost more than the default suite's budget (a walk, a calibration:
about 30 s each warm) and run with ``-m slow``; the reproduction's page is the shared quick
run the other report tests read as well."""
PAGE_PARAMS = [pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n for n in PAGES]


def _page(request, name: str) -> Path:
    return request.getfixturevalue("quick_report" if name == "reproduce" else f"{name}_page")


def visible_text(page: str) -> str:
    """The page's text as a reader sees it (tags, styles and embedded images dropped)."""
    page = re.sub(r"<style.*?</style>|<script.*?</script>", " ", page, flags=re.S)
    return _html.unescape(re.sub(r"<[^>]+>", " ", page))


NEG_ZERO = re.compile(r"(?<![\w.])-0(?:\.0*)?(?![\d.]|e)")


def number_faults(text: str) -> dict[str, list[str]]:
    """``-0``, ``+ -`` and numbers over six significant digits found in ``text``."""
    return {k: v for k, v in {"-0": NEG_ZERO.findall(text), "+ -": re.findall(r"\+\s+-\d", text),
                              "digits": too_precise(text)}.items() if v}


def test_the_number_check_finds_what_it_should():
    # the check itself: each fault it must see, and plain numbers it must leave alone
    assert number_faults("to_mm: 5.8500000000000005") == {"digits": ["5.8500000000000005"]}
    assert set(number_faults("at -0 psi, F = 21 z + -2.38 z2")) == {"-0", "+ -"}
    assert number_faults("-0.5 mm, 10.0 psi, 2026-12-22, 0.1 to 0.25, 12345.6 N") == {}


@pytest.mark.parametrize("name", PAGE_PARAMS)
def test_numbers_on_every_page(request, name):
    text = visible_text(_page(request, name).read_text())
    assert number_faults(text) == {}, f"{name}: {number_faults(text)}"


def test_numbers_in_the_console_tables(reproduced):
    import json

    from pneuhaptic.report.tables import format_controllers, format_metrics, format_summary

    doc = json.loads((reproduced[0] / "results.json").read_text())
    for text in (format_summary(doc), format_metrics(doc["table1"]),
                 format_controllers(doc.get("controllers") or {})):
        assert number_faults(text) == {}, number_faults(text)


_PAGE_JS = """(() => {
    const vw = document.documentElement.clientWidth;
    const hidden = ['html', 'body'].map(t => getComputedStyle(document.querySelector(t)).overflowX)
        .filter(v => v === 'hidden' || v === 'clip');
    const tables = Array.from(document.querySelectorAll('table')).map(t => {
        let box = t.parentElement;
        while (box && box !== document.body && !['auto', 'scroll'].includes(getComputedStyle(box).overflowX))
            box = box.parentElement;
        const scrolls = box && box !== document.body;
        const r = (scrolls ? box : t).getBoundingClientRect();
        return {fits: t.getBoundingClientRect().width <= t.parentElement.clientWidth + 0.5,
                scrolls: !!scrolls, inside: r.left >= -0.5 && r.right <= vw + 0.5,
                width: Math.round(t.getBoundingClientRect().width), text: t.innerText.slice(0, 40)};
    });
    const images = Array.from(document.images).map(i => ({
        alt: i.alt, ok: i.complete && i.naturalWidth > 0,
        fits: i.getBoundingClientRect().width <= i.parentElement.getBoundingClientRect().width + 0.5
              && i.getBoundingClientRect().right <= vw + 0.5}));
    const json = [], raw = [];
    for (const el of document.body.querySelectorAll('*')) {
        const own = Array.from(el.childNodes).filter(n => n.nodeType === 3)
            .map(n => n.textContent).join('');
        if (own.length > RAW_MAX) raw.push(el.tagName + ': ' + own.slice(0, 60));
        const t = el.textContent.trim();
        if (t.length > 1 && '[{'.includes(t[0])) {
            try {
                const v = JSON.parse(t);
                if (v !== null && typeof v === 'object') json.push(t.slice(0, 60));
            } catch (e) {}
        }
    }
    const captions = Array.from(document.querySelectorAll('figure')).map(f => ({
        alt: (f.querySelector('img') || {}).alt || '',
        caption: (f.querySelector('figcaption') || {}).textContent || ''}));
    return {overflow: document.documentElement.scrollWidth - document.documentElement.clientWidth,
            hidden, tables, images, json, raw, captions};
})()""".replace("RAW_MAX", str(RAW_TEXT_MAX))


@pytest.mark.parametrize("screen", WIDTHS)
@pytest.mark.parametrize("name", PAGE_PARAMS)
def test_every_page_in_a_browser(request, name, screen):
    """Layout, images, console, no dumps: each page at each width (what it measured is
    printed, for the record)."""
    from playwright.sync_api import sync_playwright

    exe = _chromium()
    path = _page(request, name)
    width, height = WIDTHS[screen]
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=exe, args=["--no-sandbox", "--headless=new"])
        try:
            page = browser.new_page(viewport={"width": width, "height": height})
            errors: list[str] = []
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda x: errors.append(str(x)))
            page.goto(path.as_uri())
            page.wait_for_load_state("load")
            page.evaluate("document.querySelectorAll('details').forEach(d => d.open = true)")
            m = {**page.evaluate(_PAGE_JS), "errors": errors}
        finally:
            browser.close()
    print(f"{screen} {name}: sideways {m['overflow']} px, {len(m['tables'])} tables "
          f"({sum(t['fits'] for t in m['tables'])} fit their column, the others scroll inside "
          f"their box; widest {max([t['width'] for t in m['tables']] or [0])} px), "
          f"{len(m['images'])} images")
    assert m["errors"] == [], f"{name}: console errors at {width} px: {m['errors']}"
    assert m["overflow"] <= 1, f"{name} scrolls sideways by {m['overflow']} px at {width} px"
    assert m["hidden"] == [], f"{name}: overflow-x hidden on html/body hides an overflow"
    bad = [t for t in m["tables"] if not ((t["fits"] or t["scrolls"]) and t["inside"])]
    assert bad == [], f"{name}: tables neither fitting nor scrolling in their box: {bad}"
    assert m["images"], f"{name}: no figure"
    broken = [i["alt"] for i in m["images"] if not i["ok"]]
    assert broken == [], f"{name}: images that did not load: {broken}"
    wide = [i["alt"] for i in m["images"] if not i["fits"]]
    assert wide == [], f"{name}: images wider than their column at {width} px: {wide}"
    assert m["json"] == [], f"{name}: elements showing JSON: {m['json']}"
    assert m["raw"] == [], f"{name}: raw text over {RAW_TEXT_MAX} characters: {m['raw']}"
    if name == "reproduce":
        fig8 = [c for c in m["captions"] if c["alt"] == "Fig. 8"]
        assert fig8 and "phase [degrees]" in fig8[0]["caption"], "Fig. 8 must show its phase in degrees"


_FIGURES_JS = """Array.from(document.images).map(i => {
    const box = i.closest('figure');
    return {alt: i.alt, complete: i.complete, natural: i.naturalWidth,
            width: i.getBoundingClientRect().width, box: box ? box.clientWidth : -1,
            src: i.currentSrc === i.src ? 'src' : 'srcset'};
})"""
_LAYOUT_JS = """(() => {
    const t1 = document.querySelector('table.t1');
    const wrap = t1 && t1.parentElement;
    return {viewport: document.querySelector('meta[name=viewport]')?.getAttribute('content') || '',
            t1_box: wrap ? wrap.clientWidth : -1, t1_scroll: wrap ? wrap.scrollWidth : -1,
            t1_scrolls: wrap ? getComputedStyle(wrap).overflowX : '',
            by_controller: (() => {
                const t = document.querySelectorAll('table.t1')[1], w = t && t.parentElement;
                return w ? w.scrollWidth - w.clientWidth : -1; })(),
            legend: (document.querySelector('p.legend') || {}).textContent || '',
            provenance: (document.getElementById('provenance') || {}).textContent || '',
            top: (document.querySelector('p.prov') || {}).textContent || '',
            fig12_title: document.body.textContent.includes('Fig. 12: sliding-mode control of C1-C4')};
})()"""


@pytest.mark.parametrize("screen", WIDTHS)
def test_report_in_a_browser(quick_report, screen):
    """The reproduction report's own layout: the paper's figures, Fig. 12's phone layout,
    Table 1 scrolling on a phone with its legend, Table 1 by controller fitting a desktop."""
    from playwright.sync_api import sync_playwright

    exe = _chromium()
    width, height = WIDTHS[screen]
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=exe, args=["--no-sandbox", "--headless=new"])
        try:
            page = browser.new_page(viewport={"width": width, "height": height})
            page.goto(quick_report.as_uri())
            page.wait_for_load_state("load")
            images = page.evaluate(_FIGURES_JS)
            layout = page.evaluate(_LAYOUT_JS)
        finally:
            browser.close()
    alts = [i["alt"] for i in images]
    assert all(f"Fig. {k}" in alts for k in ("5", "6", "7", "8", "11", "12", "13", "14")), alts
    assert {"Table 1 as bars", "Identified models against the paper"} <= set(alts), alts
    assert any(a.startswith("Time response: C1") for a in alts), "no time response for C1"
    fig12 = next(i for i in images if i["alt"] == "Fig. 12")
    assert fig12["src"] == ("srcset" if width <= 640 else "src"), "Fig. 12 layout for this width"
    assert "width=device-width" in layout["viewport"]
    assert layout["t1_box"] <= width and layout["t1_scrolls"] == "auto"
    if width < 600:
        assert layout["t1_scroll"] > layout["t1_box"], "Table 1 should scroll inside its box on a phone"
    else:  # the complaint: the cascade column cut behind a scrollbar at 1280 px
        assert layout["by_controller"] == 0, "Table 1 by controller must fit a desktop column"
    assert "within a factor of two" in layout["legend"] and "red" in layout["legend"]
    assert all(k in layout["provenance"] for k in ("version", "git commit", "date (UTC)", "command line"))
    assert "pneuhaptic" in layout["top"] and layout["fig12_title"]
