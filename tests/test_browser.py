"""A real headless browser opens a report from disk, loads nothing, and draws it.

Skips where no Chromium / Chrome is installed; CI installs Debian's ``chromium``.
Known truth: the report is built here, so its title, section ids and number of images are
known; a negative control page proves the load check reports fetched and broken resources.
"""

import dataclasses
import html

import headless_browser as browser
import numpy as np
import pytest

from modalid import plot
from modalid.podtable import PodTable
from modalid.report.html import HtmlReport
from modalid.synth import ModalModel

BROWSER = browser.find_browser()
pytestmark = pytest.mark.skipif(
    BROWSER is None,
    reason="no chromium browser on this machine: install it (apt-get install -y chromium) "
    "or set MODALID_BROWSER",
)
TITLE = "Pod identification: campaign <demo> & co"
SECTIONS = ("summary", "pod-table", "test-closed", "test-closed-frf", "provenance")
TIMEOUT = 60.0  # generous: a cold browser start on a loaded 2-core machine takes a few s


@pytest.fixture(scope="module")
def report_path(tmp_path_factory):
    model = ModalModel.from_stiffness([2546.0, 4100.0], [0.033, 0.02], [2.5e8, 6.0e8])
    freq = np.linspace(0.0, 6400.0, 801)
    frf = dataclasses.replace(model.frf(freq, quantity="accelerance"),
                              coherence=np.full((1, freq.size), 0.97))
    table = PodTable.paper_table1()
    report = HtmlReport(TITLE, subtitle="synthetic campaign")
    report.section("Summary", id="summary").paragraph("Three tests, one failed.")
    report.flags([("ok", "2 tests identified"), ("error", "test 'x': channel 'acc' NaN")])
    report.section("Pod table", id="pod-table").table(
        [{"label": lab, "pod_length": length, "k_t": k, "c_t": c}
         for lab, length, k, c in zip(table.labels, table.pod_length, table.k_t, table.c_t,
                                      strict=True)],
        units={"pod_length": "mm", "k_t": "N/m", "c_t": "N s/m"}, scale={"pod_length": 1e3},
        row_keys="label", caption="Pod table")
    report.figure(plot.plot_pod_table(table), "K_T(L) and C_T(L)")
    report.section("Test closed", id="test-closed")
    report.section("FRF", id="test-closed-frf", level=3)
    report.figure(plot.plot_frf(frf, overlay=model.frf(freq[1:])), "FRF with fit")
    report.provenance({"date": "2026-12-13", "files": [("closed.uff", "0" * 64)]})
    return report.write(tmp_path_factory.mktemp("report") / "report.html")


def test_report_loads_without_errors(report_path):
    seen = browser.check_page(report_path, browser=BROWSER, timeout=TIMEOUT)
    assert seen.title == TITLE
    for section in SECTIONS:
        assert section in seen.ids
    assert seen.n_images == 2
    assert seen.broken_images == ()  # both embedded PNGs decoded
    assert seen.broken_anchors == ()  # every table-of-contents link has its target
    assert seen.resources == ()  # nothing fetched: the file is self-contained
    assert seen.console == ()
    assert seen.ok


def test_dump_dom_holds_title_and_sections(report_path):
    dom = browser.dump_dom(report_path, browser=BROWSER, timeout=TIMEOUT)
    assert f"<title>{html.escape(TITLE, quote=False)}</title>" in dom
    for section in SECTIONS:
        assert f'id="{section}"' in dom


def test_screenshot_is_a_png_of_sensible_size_and_not_blank(report_path, tmp_path):
    from matplotlib.image import imread

    png = browser.screenshot(report_path, tmp_path / "shot.png", window_size=(1280, 2000),
                             browser=BROWSER, timeout=TIMEOUT)
    assert browser.png_size(png) == (1280, 2000)
    # a blank 1280x2000 page compresses to a few kB; text, tables and plots give far more
    assert png.stat().st_size > 50_000
    pixels = imread(png)[..., :3]
    grey = pixels.mean(axis=2)
    assert grey.std() > 0.05  # white page with dark text and coloured plots
    assert np.mean(grey < 0.5) > 0.005  # at least 0.5 % dark pixels (text, lines)


def test_load_check_reports_fetched_and_broken_resources(tmp_path):
    # negative control: the check must notice what a self-contained report must not do
    (tmp_path / "local.png").write_bytes(_tiny_png())
    page = tmp_path / "bad.html"
    page.write_text(
        '<!DOCTYPE html><html><head><title>bad</title>'
        '<link rel="stylesheet" href="http://example.invalid/x.css"></head><body>'
        '<a href="#nowhere">x</a><img src="local.png"><img src="missing.png">'
        '<div style="background: url(http://example.invalid/a.png)">a</div>'
        "<div style=\"background: url('data:image/png;base64,AAAA')\">b</div>"
        "</body></html>", encoding="utf-8")
    seen = browser.check_page(page, browser=BROWSER, timeout=TIMEOUT)
    assert seen.n_images == 2
    assert seen.broken_images == (1,)  # missing.png
    assert seen.broken_anchors == ("nowhere",)
    assert "img src=local.png" in seen.resources
    assert "link href=http://example.invalid/x.css" in seen.resources
    assert "css url(http://example.invalid/a.png)" in seen.resources
    assert not any("data:" in ref for ref in seen.resources)  # data URIs are not fetches
    assert not seen.ok


def _tiny_png() -> bytes:
    import io

    from matplotlib.figure import Figure

    buffer = io.BytesIO()
    Figure(figsize=(0.5, 0.5)).savefig(buffer, format="png", dpi=20)
    return buffer.getvalue()


def test_missing_file_is_a_browser_error(tmp_path):
    with pytest.raises(browser.BrowserError, match="no such file"):
        browser.dump_dom(tmp_path / "absent.html", browser=BROWSER)


WIDE_COLUMNS = [f"column_{i:02d}_with_a_long_name" for i in range(16)]
LONG_PATH = "/work/laboratory/campaigns/2026/hexapod_table/pods/records/pod_closed_long_name.uff"


def _wide_page(folder):
    """A page with what used to stick out at 900 px: a 16-column table, long paths."""
    report = HtmlReport("Layout at 900 px", nav=[("../index.html", "run index")])
    report.section("Wide", id="wide-section").table(
        [{c: 1234.5678 * (i + 1) for c in WIDE_COLUMNS} for i in range(3)],
        units={c: "N s/m" for c in WIDE_COLUMNS}, caption="A table wider than the window "
        "whose caption is a long sentence that must wrap at the page width", id="wide")
    report.table([{"file": "modes.csv", "sha256": "ab" * 32}],
                 kinds={"file": "link", "sha256": "digest"}, id="digests")
    report.provenance({"files": [(LONG_PATH, "cd" * 32)],
                       "pod table origin": {"files": {LONG_PATH: "cd" * 32}}})
    return report.write(folder / "wide.html")


@pytest.mark.parametrize("width", [900, 1400])
def test_nothing_sticks_out_of_the_window_except_inside_scroll_containers(tmp_path, width):
    page = _wide_page(tmp_path)
    seen = browser.check_page(page, browser=BROWSER, timeout=TIMEOUT,
                              window_size=(width, 1600))
    assert seen.viewport_width == width
    assert seen.overflowing == ()
    assert seen.page_size[0] == width  # the page itself never scrolls sideways
    assert seen.resources == ()  # the nav and file links are navigation, not loads
    assert seen.ok


def test_layout_check_finds_a_table_that_is_not_in_a_scroll_container(tmp_path):
    # negative control: the same page with the containers' scrolling switched off
    page = _wide_page(tmp_path)
    text = page.read_text(encoding="utf-8")
    assert ".table-wrap { max-width: 100%; overflow-x: auto;" in text
    page.write_text(text.replace("overflow-x: auto;", "overflow-x: visible;"), encoding="utf-8")
    seen = browser.check_page(page, browser=BROWSER, timeout=TIMEOUT, window_size=(900, 1600))
    assert "table#wide" in seen.overflowing
    assert seen.page_size[0] > 900
