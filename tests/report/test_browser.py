"""The interactive report page in a real headless Chromium (Selenium with Debian's chromedriver):
sorting, filtering, zooming and panning a trace view, links opening collapsed run sections,
the layout at 1280 px, the print style and a clean console.

One browser for the module, on a hand-made page (pipeline/report/html.py's output for a
document with the report's own results table and trace views), so the module takes seconds.
"""
from __future__ import annotations

import os
import shutil

import pytest
from report.interactive_support import RUNS, SPEEDS, campaign_results_table, sample_document

from pipeline.report.document import anchor_for
from pipeline.report.html import render_html

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"

webdriver = pytest.importorskip("selenium.webdriver", reason="selenium not installed (pip install -e '.[test]')")
pytestmark = [
    pytest.mark.skipif(not os.path.exists(CHROMIUM), reason=f"{CHROMIUM} not installed (Debian package chromium)"),
    pytest.mark.skipif(not (os.path.exists(CHROMEDRIVER) or shutil.which("chromedriver")),
                       reason=f"{CHROMEDRIVER} not installed (Debian package chromium-driver)"),
]

from selenium.webdriver.chrome.service import Service  # noqa: E402
from selenium.webdriver.common.action_chains import ActionChains  # noqa: E402
from selenium.webdriver.common.actions.wheel_input import ScrollOrigin  # noqa: E402
from selenium.webdriver.common.by import By  # noqa: E402
from selenium.webdriver.support.ui import Select, WebDriverWait  # noqa: E402

#: Console entries of the whole module (each test adds its own; the last test asserts none is SEVERE).
CONSOLE: list[dict] = []


@pytest.fixture(scope="module")
def page_path(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("browser_page")
    path = tmp / "index.html"
    path.write_text(render_html(sample_document(trace_runs=2, wide=campaign_results_table(tmp))), "utf-8")
    return path


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--window-size=1280,900", "--force-device-scale-factor=1", "--disable-background-networking",
                "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-extensions",
                f"--user-data-dir={tmp_path_factory.mktemp('chromium_profile')}"):
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver_path = CHROMEDRIVER if os.path.exists(CHROMEDRIVER) else shutil.which("chromedriver")
    driver = webdriver.Chrome(service=Service(executable_path=driver_path), options=options)
    driver.set_page_load_timeout(30)
    yield driver
    driver.quit()


@pytest.fixture
def page(browser, page_path):
    """The page freshly loaded (no state from an earlier test); its console kept in CONSOLE."""
    browser.get(page_path.resolve().as_uri())
    browser.execute_script("window.scrollTo(0, 0)")
    yield browser
    CONSOLE.extend(browser.get_log("browser"))


def column_of(driver, table_css: str, header: str) -> int:
    names = driver.execute_script(
        "return Array.from(document.querySelector(arguments[0]).tHead.rows[0].cells, c => c.textContent.trim())",
        table_css)
    return names.index(header)


def column_texts(driver, table_css: str, column: int, visible_only: bool = False) -> list[str]:
    return driver.execute_script(
        "return Array.from(document.querySelector(arguments[0]).tBodies[0].rows)"
        ".filter(r => !arguments[2] || !r.hidden).map(r => r.cells[arguments[1]].textContent.trim())",
        table_css, column, visible_only)


RESULTS = "#results table"


def test_numeric_header_sorts_ascending_then_descending_missing_last(page):
    column = column_of(page, RESULTS, "v (m/s)")
    header = page.find_elements(By.CSS_SELECTOR, f"{RESULTS} thead th")[column]
    assert header.get_attribute("aria-sort") == "none"
    header.find_element(By.TAG_NAME, "button").click()
    ascending = column_texts(page, RESULTS, column)
    assert ascending == ["-0.5 ± 0.02", "1.25e-05", "2.499 ± 0.014", "10.2 ± 0.11", "—"]  # numbers, not text
    assert header.get_attribute("aria-sort") == "ascending"
    header.find_element(By.TAG_NAME, "button").click()
    assert column_texts(page, RESULTS, column) == ["10.2 ± 0.11", "2.499 ± 0.014", "1.25e-05", "-0.5 ± 0.02", "—"]
    assert header.get_attribute("aria-sort") == "descending"
    assert sorted(column_texts(page, RESULTS, column)) == sorted(SPEEDS.values())  # rows moved whole
    run_column = column_texts(page, RESULTS, 0)
    assert run_column == ["R02", "R01", "R05", "R03", "R04"]
    other = page.find_elements(By.CSS_SELECTOR, f"{RESULTS} thead th")[0]
    other.find_element(By.TAG_NAME, "button").click()  # another column: ascending, the first unsorted
    assert column_texts(page, RESULTS, 0) == RUNS
    assert header.get_attribute("aria-sort") == "none"


def test_filters_leave_matching_rows_and_update_the_count(page):
    bar = page.find_element(By.CSS_SELECTOR, "#results .filter-bar")
    assert bar.is_displayed()  # the script shows it
    count = bar.find_element(By.CSS_SELECTOR, "output.filter-count")
    assert count.text == "5 of 5 runs shown"
    Select(bar.find_element(By.CSS_SELECTOR, "select[data-column='1']")).select_by_value("check")
    assert column_texts(page, RESULTS, 0, visible_only=True) == ["R02", "R05"]
    assert count.text == "2 of 5 runs shown"
    Select(bar.find_element(By.CSS_SELECTOR, "select[data-column='1']")).select_by_value("")
    Select(bar.find_element(By.CSS_SELECTOR, "select[data-column='4']")).select_by_value("clock_unsynced")
    assert column_texts(page, RESULTS, 0, visible_only=True) == ["R01", "R03"]  # R01 holds it in a list
    assert count.text == "2 of 5 runs shown"
    search = bar.find_element(By.CSS_SELECTOR, "input[type='search']")
    search.send_keys("no_video")
    assert column_texts(page, RESULTS, 0, visible_only=True) == ["R01"]
    assert count.text == "1 of 5 runs shown"
    rows = page.find_elements(By.CSS_SELECTOR, f"{RESULTS} tbody tr")
    assert [r.is_displayed() for r in rows] == [True, False, False, False, False]
    bar.find_element(By.CSS_SELECTOR, "button.filter-clear").click()
    assert count.text == "5 of 5 runs shown"


def test_results_link_opens_the_collapsed_run_section(page):
    anchor = anchor_for("run", "R03")
    details = page.find_element(By.CSS_SELECTOR, f"#{anchor} > details.section")
    note = details.find_element(By.CSS_SELECTOR, "p.note")
    assert details.get_attribute("open") is None and not note.is_displayed()
    page.find_element(By.CSS_SELECTOR, f"{RESULTS} a[href='#{anchor}']").click()
    assert details.get_attribute("open") is not None and note.is_displayed()
    assert page.execute_script("return location.hash") == f"#{anchor}"
    top, height = page.execute_script("return [document.getElementById(arguments[0]).getBoundingClientRect().top,"
                                      " window.innerHeight]", anchor)
    assert -5 < top < height / 2  # scrolled to it (as far as the page's end allows)


def test_contents_link_and_a_loaded_anchor_open_their_run_section(page, page_path):
    anchor = anchor_for("run", "R04")
    toc = page.find_element(By.CSS_SELECTOR, "nav.toc")
    assert toc.value_of_css_property("position") == "fixed"  # the sidebar at 1280 px
    toc.find_element(By.CSS_SELECTOR, f"a[href='#{anchor}']").click()
    assert page.find_element(By.CSS_SELECTOR, f"#{anchor} > details.section").get_attribute("open") is not None
    other = anchor_for("run", "R02")
    page.get(page_path.resolve().as_uri() + f"#{other}")
    assert page.find_element(By.CSS_SELECTOR, f"#{other} > details.section").get_attribute("open") is not None


def open_view(driver, run: str):
    """Open run's section and its zoomable view; return (view id, canvas of the first panel)."""
    anchor = anchor_for("run", run)
    driver.find_element(By.CSS_SELECTOR, f"{RESULTS} a[href='#{anchor}']").click()
    details = driver.find_element(By.CSS_SELECTOR, f"#{anchor} details.zoom")
    assert details.is_displayed()
    details.find_element(By.TAG_NAME, "summary").click()
    # built on the <details>' toggle event, which follows the click as its own task
    canvas = WebDriverWait(driver, 5).until(lambda _: details.find_elements(By.CSS_SELECTOR, "canvas"))[0]
    driver.execute_script("arguments[0].scrollIntoView({block: 'center'})", canvas)
    return details.get_attribute("data-traces"), canvas


def x_range(driver, view: str, panel: int = 0) -> list[float]:
    return driver.execute_script("return flumeReport.view(arguments[0]).xRange(arguments[1])", view, panel)


def test_wheel_zooms_drag_pans_and_double_click_resets_a_trace_view(page):
    view, canvas = open_view(page, "R01")
    full = x_range(page, view)
    assert full == pytest.approx([-0.5, 1.49975])
    assert canvas.size["width"] > 600 and page.execute_script("return arguments[0].width", canvas) > 600
    # a real wheel turn over the canvas's centre zooms x about the cursor; the linked F' panel follows
    ActionChains(page).scroll_from_origin(ScrollOrigin.from_element(canvas), 0, -400).perform()
    zoomed = x_range(page, view)
    assert zoomed[1] - zoomed[0] < 0.7 * (full[1] - full[0])
    assert full[0] < zoomed[0] < zoomed[1] < full[1]
    assert x_range(page, view, 1) == zoomed
    y_full = page.execute_script("return flumeReport.view(arguments[0]).yRange(0)", view)
    # y follows the data in view: zoomed on the quiet part before the pulse, its range shrinks
    page.execute_script("flumeReport.view(arguments[0]).setX([-0.4, 0.0])", view)
    y_quiet = page.execute_script("return flumeReport.view(arguments[0]).yRange(0)", view)
    assert y_quiet[1] - y_quiet[0] < 0.5 * (y_full[1] - y_full[0])
    # dragging right by a fifth of the plot moves the range left by a fifth of its span, span kept
    before = x_range(page, view)
    plot_width = canvas.size["width"] - 66 - 14
    ActionChains(page).move_to_element(canvas).click_and_hold().move_by_offset(plot_width // 5, 0).release().perform()
    after = x_range(page, view)
    assert after[1] - after[0] == pytest.approx(before[1] - before[0], rel=1e-9)
    assert after[0] == pytest.approx(before[0] - (before[1] - before[0]) / 5, rel=0.05)
    ActionChains(page).double_click(canvas).perform()
    assert x_range(page, view) == pytest.approx(full)
    # the canvas drew something: pixels other than the background inside the plot
    inked = page.execute_script(
        "var c = arguments[0], d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data, n = 0;"
        "for (var i = 0; i < d.length; i += 4) { if (d[i + 3] > 0) n++; } return n;", canvas)
    assert inked > 1000


def test_box_zoom_mode_zooms_to_the_dragged_box(page):
    view, canvas = open_view(page, "R02")
    full = x_range(page, view)
    toolbar = page.find_element(By.CSS_SELECTOR, f"details.zoom[data-traces='{view}'] .trace-toolbar")
    box = next(b for b in toolbar.find_elements(By.TAG_NAME, "button") if b.text == "box zoom")
    box.click()
    assert box.get_attribute("aria-pressed") == "true"
    width = canvas.size["width"]
    actions = ActionChains(page).move_to_element_with_offset(canvas, -width // 8, -40).click_and_hold()
    actions.move_by_offset(width // 4, 80).release().perform()
    zoomed = x_range(page, view)
    assert 0.15 < (zoomed[1] - zoomed[0]) / (full[1] - full[0]) < 0.35
    y = page.execute_script("return flumeReport.view(arguments[0]).yRange(0)", view)
    y_full = page.execute_script("var p = flumeReport.view(arguments[0]).panels[0]; return p.fullY", view)
    assert y[1] - y[0] < y_full[1] - y_full[0]


def test_results_tables_fit_a_1280_px_window(page):
    assert page.execute_script("return window.innerWidth") <= 1280
    assert page.execute_script("return document.documentElement.scrollWidth <= window.innerWidth")
    for wrap in page.find_elements(By.CSS_SELECTOR, ".table-wrap.wide"):
        inner, outer = page.execute_script("return [arguments[0].scrollWidth, arguments[0].clientWidth]", wrap)
        assert inner <= outer, "the wide table scrolls sideways"
    headers = page.find_elements(By.CSS_SELECTOR, "#all-columns thead th")
    assert len(headers) == 18


def test_print_style_shows_every_section_and_hides_the_screen_tools(page):
    note = page.find_element(By.CSS_SELECTOR, f"#{anchor_for('run', 'R04')} p.note")
    assert not page.execute_script("return arguments[0].checkVisibility()", note)  # collapsed on screen
    page.execute_cdp_cmd("Emulation.setEmulatedMedia", {"media": "print"})
    try:
        assert not page.find_element(By.CSS_SELECTOR, "nav.toc").is_displayed()
        assert not page.find_element(By.CSS_SELECTOR, "#results .filter-bar").is_displayed()
        assert not page.find_element(By.CSS_SELECTOR, "details.zoom").is_displayed()
        # inside a closed <details> (Selenium's is_displayed calls those hidden whatever the CSS)
        for css in ("p.note", "figure img"):
            element = page.find_element(By.CSS_SELECTOR, f"#{anchor_for('run', 'R04')} {css}")
            assert page.execute_script("var r = arguments[0].getBoundingClientRect();"
                                       "return r.height > 0 && arguments[0].checkVisibility()", element), css
        assert page.find_element(By.CSS_SELECTOR, "figure").value_of_css_property("break-inside") == "avoid"
    finally:
        page.execute_cdp_cmd("Emulation.setEmulatedMedia", {"media": ""})


def test_console_has_no_errors(page):
    page.find_element(By.CSS_SELECTOR, f"{RESULTS} thead th button").click()
    entries = CONSOLE + page.get_log("browser")
    assert not [e for e in entries if e.get("level") == "SEVERE"], entries
