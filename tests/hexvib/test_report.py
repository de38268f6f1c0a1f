"""The platform report (hexvib.report): sections, embedded figures, tables = JSON, determinism.

Known truths: the report is built here from a study whose numbers the JSON files hold, so
every value shown (``data-key`` / ``data-value``) must equal its JSON value; identical studies
give identical data files; the date passed in the provenance appears only in the HTML.
"""

import base64
import csv
import hashlib
import html
import json
import re

import headless_browser as browser
import numpy as np
import pytest

from hexvib.report import (
    REPORT_NAME,
    TABLES,
    UFF_NAME,
    write_platform_data,
    write_platform_report,
)
from hexvib.study import StudySettings, run_platform_study
from modalid.errors import OutputPathError
from modalid.io.uff import read_uff_frf
from modalid.podtable import PodTable
from modalid.report.render import FigureRenderer

DATE = "2031-07-04T09:30:00"
PROVENANCE = {"date": DATE, "command": "pytest", "versions": {"hexvib": "test"}}
SECTIONS = ("summary", "pods", "modes", "table3", "all-modes", "maps", "mode-shapes",
            "harmonic", "table4", "milling", "table5", "table6", "safe-map", "chatter",
            "outputs", "provenance", "table3-comparison", "table4-comparison",
            "table5-comparison", "table6-comparison")
N_FIGURES = 12  # pod table, 3 maps, 2 mode-shape sketches, harmonic, 2 milling, safe, 2 lobes
BROWSER = browser.find_browser()
TIMEOUT = 90.0  # a cold browser on a loaded 2-core machine, a 2.5 MB page


def _study():
    return run_platform_study(PodTable.paper_table1(), settings=StudySettings(fast=True))


@pytest.fixture(scope="module")
def study(paper_study):
    return paper_study  # computed once per session (conftest.py)


@pytest.fixture(scope="module")
def serial_report(study, tmp_path_factory):
    """The report written through the reference (in-process) renderer, figures recorded."""
    folder = tmp_path_factory.mktemp("platform") / "out"  # created by the writer
    with FigureRenderer(workers=0, record=True) as renderer:
        path = write_platform_report(study, folder, provenance=PROVENANCE)
    return path, renderer


@pytest.fixture(scope="module")
def report_path(serial_report):
    return serial_report[0]


@pytest.fixture(scope="module")
def page(report_path):
    return report_path.read_text(encoding="utf-8")


def _json(folder, name):
    return json.loads((folder / f"{name}.json").read_text(encoding="utf-8"))


def test_every_section_is_present(page):
    ids = set(re.findall(r'id="([^"]+)"', page))
    missing = [s for s in SECTIONS if s not in ids]
    assert not missing
    for anchor in re.findall(r'href="#([^"]+)"', page):
        assert anchor in ids  # the table of contents points at real sections


def test_figures_are_embedded_and_nothing_is_referenced(page, report_path):
    sources = re.findall(r'<img [^>]*src="([^"]+)"', page)
    assert len(sources) == N_FIGURES
    for source in sources:
        mime, payload = source.split(",", 1)
        data = base64.b64decode(payload, validate=True)
        if mime == "data:image/svg+xml;base64":  # the mode-shape sketches
            assert data.startswith(b"<?xml") and b"<svg" in data[:1000]
        else:
            assert mime == "data:image/png;base64"
            assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert sum(s.startswith("data:image/svg+xml") for s in sources) == 2
    # no external reference of any kind: only data: URIs, in-page anchors and links to the
    # data files written beside the report
    for attribute in re.findall(r'(?:src|srcset|poster)="([^"]*)"', page):
        assert attribute.startswith("data:"), attribute
    for link in re.findall(r'href="([^"]*)"', page):
        assert link.startswith("#") or (report_path.parent / link).is_file(), link
    for forbidden in ("<script", "<link", "@import"):
        assert forbidden not in page
    assert not re.search(r"url\((?!\s*['\"]?data:)", page)


def test_shown_values_equal_the_json_values(page, report_path):
    cells = re.findall(r'data-key="([^"]+)" data-value="([^"]*)"', page)
    tables = {name: {row["key"]: row for row in _json(report_path.parent, name)["rows"]}
              for name in TABLES}
    checked = 0
    for key, value in cells:
        if key.startswith("sha256:"):
            continue
        name, rest = html.unescape(key).split(".", 1)
        row_key, column = rest.rsplit(".", 1)
        assert name in tables, key
        assert json.dumps(tables[name][row_key][column]) == value, key
        checked += 1
    assert checked > 300  # modes, comparisons, peaks, safe map, chatter ...
    # every numeric cell is keyed: nothing shown that a reader could not find in the JSON
    numeric = re.findall(r'<td class="num"([^>]*)>', page)
    assert numeric
    assert all("data-key=" in attrs for attrs in numeric)


def test_every_json_names_the_unit_of_every_key(report_path):
    for name in TABLES:
        data = _json(report_path.parent, name)
        units = data["units"]
        assert set(data) == {"title", "units", "rows"}
        assert all(isinstance(u, str) and u for u in units.values())
        assert data["rows"], name
        for row in data["rows"]:
            assert list(row) == list(units), name


def test_csv_holds_the_json_values(report_path):
    for name in TABLES:
        rows = _json(report_path.parent, name)["rows"]
        text = (report_path.parent / f"{name}.csv").read_text(encoding="utf-8")
        lines = text.splitlines()
        assert lines[0].startswith("# ")
        table = list(csv.reader(lines[1:]))
        header, body = table[0], table[1:]
        assert [h.split(" [")[0] for h in header] == list(rows[0])
        assert len(body) == len(rows)
        for written, row in zip(body, rows, strict=True):
            for cell, value in zip(written, row.values(), strict=True):
                if value is None:
                    assert cell == ""
                elif isinstance(value, float):
                    assert float(cell) == value  # repr round-trips exactly
                elif isinstance(value, bool):
                    assert cell == str(value).lower()
                else:
                    assert cell == str(value)


def test_rerun_gives_byte_identical_data_files(report_path, tmp_path):
    # a fresh study, written again: every JSON, CSV and the UFF file is byte-identical
    digests = write_platform_data(_study(), tmp_path)
    first = report_path.parent
    assert sorted(digests) == sorted(p.name for p in first.iterdir() if p.name != REPORT_NAME)
    for name, digest in digests.items():
        assert hashlib.sha256((first / name).read_bytes()).hexdigest() == digest, name
        assert (tmp_path / name).read_bytes() == (first / name).read_bytes(), name


def test_date_is_only_in_the_html(page, report_path):
    assert DATE in page
    for path in report_path.parent.iterdir():
        if path.name != REPORT_NAME:
            data = path.read_bytes()
            assert DATE.encode() not in data, path.name
            # nor any other calendar date or clock time
            assert not re.search(rb"\d{4}-\d\d-\d\d|\d\d:\d\d:\d\d", data), path.name


def test_outputs_are_complete_and_no_temporary_file_is_left(report_path):
    expected = {f"{n}.{s}" for n in TABLES for s in ("json", "csv")} | {UFF_NAME, REPORT_NAME}
    assert {p.name for p in report_path.parent.iterdir()} == expected


def test_uff_frfs_read_back(study, report_path):
    frf = read_uff_frf(report_path.parent / UFF_NAME)
    source = study.harmonic.frf
    # the frequency grid is rounded to UFF's 6 digits, so it reads back exactly
    assert np.array_equal(frf.freq, source.freq)
    assert frf.output_names == source.output_names
    assert frf.input_names == source.input_names
    # ASCII UFF holds 12 significant digits: 1e-10 of each FRF's largest value
    scale = np.abs(source.values).max(axis=-1, keepdims=True)
    assert np.max(np.abs(frf.values - source.values) / np.where(scale > 0, scale, 1.0)) < 1e-10


def test_an_input_file_is_never_overwritten(study, tmp_path):
    precious = tmp_path / "modes.json"
    precious.write_text("measured", encoding="utf-8")
    with pytest.raises(OutputPathError, match=r"modes\.json"):
        write_platform_report(study, tmp_path, provenance={"files": [(str(precious), "0")]})
    assert precious.read_text(encoding="utf-8") == "measured"
    assert not any(p.name.endswith(".tmp") for p in tmp_path.iterdir())


@pytest.mark.skipif(BROWSER is None, reason="no chromium browser on this machine: install it "
                    "(apt-get install -y chromium) or set MODALID_BROWSER")
def test_report_renders_in_a_real_browser(report_path, tmp_path):
    seen = browser.check_page(report_path, browser=BROWSER, timeout=TIMEOUT,
                              window_size=(900, 1600))
    assert seen.ok, (seen.broken_images, seen.broken_anchors, seen.resources, seen.console)
    assert seen.overflowing == ()  # at 900 px wide tables scroll in place, nothing is cut
    assert seen.title == "Hexapod table: platform vibration report"
    assert seen.n_images == N_FIGURES
    assert all(s in seen.ids for s in SECTIONS)
    assert seen.page_size[1] > 10000  # a long report, laid out (CSS px)
    shot = browser.screenshot(report_path, tmp_path / "report.png", window_size=(1280, 1600),
                              browser=BROWSER, timeout=TIMEOUT)
    assert browser.png_size(shot) == (1280, 1600)
    # a blank window compresses to a few kB; text, tables and a figure need far more
    assert shot.stat().st_size > 40_000


def test_parallel_rendering_writes_the_same_files_and_figures(study, serial_report, tmp_path):
    """Worker processes render the same figures as the reference path: same files, same data
    bytes, the same content of every figure (data, axes, labels, legends), the same page
    around the images."""
    serial_path, serial = serial_report
    with FigureRenderer(workers=2, record=True) as parallel:
        path = write_platform_report(study, tmp_path / "out", provenance=PROVENANCE)
    first, second = serial_path.parent, path.parent
    assert sorted(p.name for p in first.iterdir()) == sorted(p.name for p in second.iterdir())
    for name in (p.name for p in first.iterdir() if p.name != REPORT_NAME):
        assert (first / name).read_bytes() == (second / name).read_bytes(), name
    assert [f.name for f in parallel] == [f.name for f in serial]
    assert len(serial.figures) == N_FIGURES
    assert all(f.content is not None for f in serial)
    assert [f.content for f in parallel] == [f.content for f in serial]
    images = re.compile(r'src="data:image/[a-z+]+;base64,[^"]+"')
    assert images.sub("", path.read_text()) == images.sub("", serial_path.read_text())
