"""modalid.report.html: one self-contained, escaped HTML file whose tables match the JSON.

Known truth: the report is built here from known rows and figures, so every section id,
figure and value is known; the HTML is checked with the standard-library parser (balanced
tags), regular expressions for external references, and data-value attributes against
``json`` round-trips of the same rows (exact: both are ``repr`` of the float).
"""

import base64
import json
import math
import os
import re
from html.parser import HTMLParser

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

from modalid.errors import OutputPathError
from modalid.report.html import HtmlReport, format_uncertainty, report_date

EXTERNAL = re.compile(r"""(src\s*=\s*["']?\s*https?:|href\s*=\s*["']?\s*https?:|url\(\s*["']?"""
                      r"""\s*https?:|<script[^>]*\bsrc\s*=|@import|<link\b)""", re.IGNORECASE)
VOID = {"meta", "img", "br", "hr", "input", "link", "col", "source", "wbr"}

ROWS = [
    {"label": "closed", "pod_length": 0.7602, "f_n": 2546.123456, "f_n_std": 0.31,
     "zeta": 0.0331, "k_t": 2.5012e8, "note": "ok"},
    {"label": "semi-open", "pod_length": 0.86455, "f_n": 2466.0, "f_n_std": float("nan"),
     "zeta": 0.037, "k_t": 1.46e8, "note": None},
    {"label": "open", "pod_length": 0.9689, "f_n": 2368.5, "f_n_std": 0.2, "zeta": 0.027,
     "k_t": 1.05e8, "note": "a < b & c"},
]


class _TagChecker(HTMLParser):
    """Collects tags, attributes and text; fails on unbalanced non-void tags."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.stack: list[str] = []
        self.errors: list[str] = []
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.text: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))
        if tag not in VOID:
            self.stack.append(tag)

    def handle_endtag(self, tag):
        if not self.stack or self.stack[-1] != tag:
            self.errors.append(f"</{tag}> closes {self.stack[-1:] or 'nothing'}")
        else:
            self.stack.pop()

    def handle_data(self, data):
        self.text.append(data)


def _parse(text: str) -> _TagChecker:
    checker = _TagChecker()
    checker.feed(text)
    checker.close()
    return checker


def _figure(seed: int) -> Figure:
    fig = Figure(figsize=(4, 3))
    ax = fig.add_subplot()
    ax.plot(np.random.default_rng(seed).standard_normal(50))
    ax.set_xlabel("frequency [Hz]")
    return fig


def _report() -> HtmlReport:
    report = HtmlReport("Pod campaign <A&B>", subtitle="synthetic")
    report.section("Summary", id="summary").paragraph("First.\n\nSecond <b>para</b>.")
    report.flags([("ok", "3 tests identified"), ("error", "test 'x': channel 'acc3' NaN")])
    report.section("Pod table", id="pod-table").table(
        ROWS, ["label", "pod_length", "f_n", "zeta", "k_t", "note"],
        units={"pod_length": "mm", "f_n": "Hz", "zeta": "1", "k_t": "N/m"},
        scale={"pod_length": 1e3}, formats={"pod_length": ".1f", "f_n": ".1f"},
        uncertainty={"f_n": "f_n_std"}, row_keys="label", key_prefix="pods",
        caption="Identified pods", id="pod-table-values")
    report.figure(_figure(1), "K_T(L)", id="fig-pods")
    report.section("Test closed", id="test-closed")
    report.section("FRF", id="test-closed-frf", level=3).figure(_figure(2), "FRF & fit")
    report.figure(_figure(3), "as SVG", format="svg")
    report.provenance({"date": "2026-12-13", "files": [("data/closed.uff", "ab" * 32)],
                       "settings": {"welch": {"nperseg": 8192}}, "versions": {"numpy": "2"}})
    return report


def test_report_structure_sections_toc_and_balanced_tags():
    text = _report().render()
    assert text.startswith("<!DOCTYPE html>")
    checker = _parse(text)
    assert checker.errors == []
    assert checker.stack == []  # every opened tag was closed
    ids = [attrs["id"] for _, attrs in checker.tags if "id" in attrs]
    assert len(ids) == len(set(ids))
    for section in ("summary", "pod-table", "test-closed", "test-closed-frf", "provenance"):
        assert section in ids
        assert f'href="#{section}"' in text  # listed in the table of contents
    assert [tag for tag, _ in checker.tags if tag == "figure"] == ["figure"] * 3
    assert 'id="fig-pods"' in text
    assert "Figure 2. FRF &amp; fit" in text
    assert "<style>" in text
    assert "@media print" in text
    assert re.search(r'<meta charset="utf-8">', text)


def test_report_has_no_external_reference_and_figures_are_data():
    text = _report().render()
    assert EXTERNAL.search(text) is None
    assert "<script" not in text
    images = re.findall(r'<img [^>]*src="([^"]+)"', text)
    assert len(images) == 3
    png_a, png_b, svg = images
    for uri in (png_a, png_b):
        assert uri.startswith("data:image/png;base64,")
        assert base64.b64decode(uri.split(",", 1)[1]).startswith(b"\x89PNG\r\n\x1a\n")
    assert svg.startswith("data:image/svg+xml;base64,")
    assert b"<svg" in base64.b64decode(svg.split(",", 1)[1])


def test_external_reference_regex_catches_what_it_must():
    # the guard above is only worth something if it fires on the forbidden forms
    for bad in ('<img src="https://x.org/a.png">', '<a href="http://x.org">',
                "<style>p{background:url(https://x/y.png)}</style>",
                '<script src="a.js"></script>', '<link rel="stylesheet" href="a.css">'):
        assert EXTERNAL.search(bad), bad


def test_text_is_escaped():
    report = HtmlReport('<script>alert("x")</script>')
    report.section("A & B <i>", id="ab").paragraph("1 < 2 & 3 > 2 \"quoted\"")
    report.flags([("warning", "<img src=x onerror=alert(1)>")])
    report.table([{"name": "<td>", "value": 1.5}], caption="<caption>")
    report.figure(_figure(4), 'caption with "quotes" & <tags>')
    text = report.render()
    assert "<script>" not in text
    assert "<i>" not in text
    assert "<img src=x" not in text
    assert "&lt;script&gt;alert(&quot;x&quot;)&lt;/script&gt;" in text
    assert "1 &lt; 2 &amp; 3 &gt; 2 &quot;quoted&quot;" in text
    assert 'alt="caption with &quot;quotes&quot; &amp; &lt;tags&gt;"' in text
    assert _parse(text).errors == []


def _cells(text: str) -> dict[str, tuple[str, str, str | None]]:
    """data-key -> (data-value, shown text, data-std)."""
    found = {}
    for match in re.finditer(r"<td([^>]*)>(.*?)</td>", text):
        attrs = dict(re.findall(r'([\w-]+)="([^"]*)"', match.group(1)))
        if "data-key" in attrs:
            found[attrs["data-key"]] = (attrs["data-value"], match.group(2),
                                        attrs.get("data-std"))
    return found


def test_table_cells_carry_exact_values_matching_json():
    text = _report().render()
    cells = _cells(text)
    # the JSON a results writer would put beside the report
    data = {"pods": {row["label"]: row for row in json.loads(json.dumps(ROWS))}}
    numeric = ("pod_length", "f_n", "zeta", "k_t")
    # every numeric cell, the one missing note (None -> JSON null) and the file digest
    assert len(cells) == len(ROWS) * len(numeric) + 1 + 1
    assert cells["pods.semi-open.note"][0] == "null"
    digests = {k: v for k, v in cells.items() if k.startswith("sha256:")}
    assert digests == {"sha256:data/closed.uff": ("ab" * 32, "ab" * 32, None)}
    for key, (value, _, _) in cells.items():
        if key in digests or key.endswith(".note"):
            continue
        prefix, label, column = key.split(".")
        expected = data[prefix][label][column]
        assert value == json.dumps(expected)  # exact: both are repr() of the same float
        assert float(value) == expected
    # display: metres shown as mm, one decimal; f_n with its std (two significant digits,
    # the value rounded at the same place, whatever the column format); exponent as x10^n
    assert cells["pods.closed.pod_length"][1] == "760.2"
    assert cells["pods.closed.f_n"][1] == "2546.12 \u00b1 0.31"
    assert cells["pods.closed.f_n"][2] == "0.31"
    assert cells["pods.semi-open.f_n"][2] is None  # NaN std is not shown
    assert cells["pods.closed.k_t"][1] == "2.501\u00d710<sup>8</sup>"
    # headers carry units; the std column is folded into f_n, not shown on its own
    assert '<th scope="col">f_n <span class="unit">[Hz]</span></th>' in text
    assert ">f_n_std<" not in text
    assert "a &lt; b &amp; c" in text  # strings are escaped, missing values are a dash
    assert cells["pods.semi-open.note"][1] == "\u2014"


def test_table_from_dataframe_equals_table_from_rows():
    columns = ["label", "f_n", "zeta"]
    from_rows = HtmlReport("t").table(ROWS, columns, row_keys="label").render()
    frame = pd.DataFrame(ROWS)[columns]
    from_frame = HtmlReport("t").table(frame, row_keys="label").render()
    assert _cells(from_rows) == _cells(from_frame)
    assert len(_cells(from_frame)) == 6


def test_table_options_are_checked():
    report = HtmlReport("t")
    with pytest.raises(ValueError, match="not shown"):
        report.table(ROWS, ["label", "f_n"], units={"zeta": "1"})
    with pytest.raises(ValueError, match="not unique"):
        report.table(ROWS, ["f_n"], row_keys=["a", "a", "b"])
    with pytest.raises(ValueError, match="3 rows"):
        report.table(ROWS, ["f_n"], row_keys=["a", "b"])
    with pytest.raises(TypeError, match="mappings"):
        report.table([[1, 2]])
    unkeyed = HtmlReport("t").table([{"f_n": 2546.5, "n": 3}]).render()
    assert 'data-value="2546.5"' in unkeyed
    assert 'data-value="3"' in unkeyed
    assert "data-key" not in unkeyed


def test_nan_and_infinite_values_are_marked():
    text = HtmlReport("t").table([{"k": "a", "x": math.nan, "y": math.inf}],
                                 row_keys="k").render()
    cells = _cells(text)
    assert cells["a.x"][0] == "NaN"
    assert cells["a.x"][1] == "\u2014"
    assert cells["a.y"][0] == "Infinity"


def test_ids_are_unique_and_valid():
    report = HtmlReport("t").section("Results").section("Results")
    assert report.section_ids == ("results", "results-2")
    with pytest.raises(ValueError, match="twice"):
        report.section("Other", id="results")
    with pytest.raises(ValueError, match="not usable"):
        report.section("Bad", id="1 bad id")
    with pytest.raises(ValueError, match="level"):
        report.section("Deep", level=5)


def test_flags_show_level_as_word_and_reject_unknown_levels():
    text = HtmlReport("t").flags([("error", "fit did not converge"), ("info", "n")]).render()
    assert '<li class="error" data-level="error"><span class="level">Failed</span>fit did not ' \
           "converge</li>" in text
    with pytest.raises(ValueError, match="fatal"):
        HtmlReport("t").flags([("fatal", "x")])


def test_provenance_lists_files_settings_and_versions():
    text = _report().render()
    assert f'data-key="sha256:data/closed.uff" data-value="{"ab" * 32}">{"ab" * 32}<' in text
    assert "<dt>welch.nperseg</dt><dd>8192</dd>" in text
    assert "<dt>numpy</dt><dd>2</dd>" in text
    assert "<dt>date</dt><dd>2026-12-13</dd>" in text


def test_write_is_atomic_and_leaves_no_temporary_files(tmp_path):
    target = tmp_path / "report.html"
    target.write_text("old report", encoding="utf-8")
    report = _report()
    assert report.write(target) == target
    assert target.read_text(encoding="utf-8") == report.render()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.html"]


def test_failed_write_keeps_the_old_file_and_cleans_up(tmp_path, monkeypatch):
    target = tmp_path / "report.html"
    target.write_text("old report", encoding="utf-8")

    def refuse(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", refuse)
    with pytest.raises(OutputPathError, match="No space left"):
        _report().write(target)
    assert target.read_text(encoding="utf-8") == "old report"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.html"]


def test_write_into_missing_folder_names_it(tmp_path):
    with pytest.raises(OutputPathError, match="does not exist"):
        HtmlReport("t").write(tmp_path / "nowhere" / "report.html")


def test_links_are_relative_inside_the_report():
    from modalid.report.html import HtmlReport

    report = HtmlReport("index").links([("platform/report.html", "Platform & more")])
    assert '<a href="platform/report.html">Platform &amp; more</a>' in report.render()
    for bad in ("https://example.org/x", "/etc/passwd", "../outside.html", "file:///x"):
        with pytest.raises(ValueError, match="relative path"):
            HtmlReport("index").links([(bad, "x")])


@pytest.mark.parametrize(
    ("value", "std", "text"),
    [
        (2546.1, 0.036077, "2546.100 \u00b1 0.036"),  # the example
        (2546.1073687766743, 0.03607656616699235, "2546.107 \u00b1 0.036"),
        (2.497e8, 1.23e6, "(2.497 \u00b1 0.012)e8"),  # outside [1e-3, 1e6): one power of ten
        (249683966.89802247, 82159.26130235143, "(2.49684 \u00b1 0.00082)e8"),
        (0.032999034505559084, 1.4179458453589423e-05, "0.032999 \u00b1 0.000014"),
        (1.4e-5, 2.345e-7, "(1.400 \u00b1 0.023)e-5"),
        (0.033, 0.0996, "0.03 \u00b1 0.10"),  # std rounds up to 0.10: two digits, not 0.100
        (51234.0, 1234.0, "51200 \u00b1 1200"),  # std >= 10: the value rounds to hundreds
        (-0.5, 0.0123, "-0.500 \u00b1 0.012"),
        (-0.0004, 0.01, "0.000 \u00b1 0.010"),  # no "-0.000"
        (2546.1, 0.0, "2546.1 \u00b1 0"),  # exact value: the table default format
    ],
)
def test_uncertainty_rounds_the_value_at_the_std_s_two_digits(value, std, text):
    assert format_uncertainty(value, std) == text


def test_uncertainty_digits_and_bad_input():
    assert format_uncertainty(2546.1, 0.036077, digits=1) == "2546.10 \u00b1 0.04"
    for value, std in ((math.nan, 1.0), (1.0, math.inf), (1.0, -0.1)):
        with pytest.raises(ValueError, match="cannot format"):
            format_uncertainty(value, std)
    with pytest.raises(ValueError, match="digits"):
        format_uncertainty(1.0, 0.1, digits=0)


def test_uncertainty_cells_use_one_rounding_whatever_the_column_format():
    rows = [{"k": "a", "k_t": 2.497e8, "k_t_std": 1.23e6, "x": -0.5, "x_std": 0.0123}]
    text = HtmlReport("t").table(rows, ["k", "k_t", "x"], formats={"k_t": ".4g", "x": ".1f"},
                                 uncertainty={"k_t": "k_t_std", "x": "x_std"},
                                 row_keys="k").render()
    cells = _cells(text)
    assert cells["a.k_t"][1] == "(2.497 \u00b1 0.012)\u00d710<sup>8</sup>"
    assert cells["a.x"][1] == "\u2212" + "0.500 \u00b1 0.012"  # typographic minus
    assert cells["a.k_t"][2] == "1230000.0"  # the exact std stays in data-std


def test_every_table_scrolls_in_its_own_container_and_its_caption_wraps_outside():
    text = _report().render()
    tables = re.findall(r"(.{0,200})<table\b([^>]*)>", text)
    assert len(tables) == 2  # the pod table and the provenance's input files
    for before, _ in tables:
        assert before.endswith('<div class="table-wrap">')
    assert ".table-wrap { max-width: 100%; overflow-x: auto;" in text
    # the caption is a paragraph before the container, so a wide table never hides it
    assert ('<p class="caption" id="pod-table-values-caption">Table 1. Identified pods</p>'
            '<div class="table-wrap"><table id="pod-table-values" '
            'aria-labelledby="pod-table-values-caption">') in text
    assert "<caption" not in text


def test_nav_links_may_go_up_but_never_off_disk_paths():
    report = HtmlReport("platform", nav=[("../index.html", "run index")])
    assert ('<header><nav class="pages" aria-label="Pages"><a href="../index.html">run index'
            "</a></nav><h1") in report.render()
    for bad in ("https://example.org/x", "/etc/passwd", "file:///x", "C:index.html"):
        with pytest.raises(ValueError, match="relative path"):
            HtmlReport("t", nav=[(bad, "x")])
    assert "<nav class=\"pages\"" not in HtmlReport("t").render()


def test_data_files_are_relative_links_by_file_name():
    text = HtmlReport("t").data_files(["pod_table.csv", "platform/modes.json"]).render()
    assert ('<p class="files"><span class="label">Data files:</span> '
            '<a href="pod_table.csv">pod_table.csv</a> '
            '<a href="platform/modes.json">modes.json</a></p>') in text
    assert '<p class="files">' not in HtmlReport("t").data_files([]).render()
    for bad in ("../x.csv", "/tmp/x.csv", "http://x.org/a.csv"):
        with pytest.raises(ValueError, match="relative path inside"):
            HtmlReport("t").data_files([bad])


def test_table_kinds_link_and_code_cells():
    rows = [{"file": "modes.csv", "sha256": "ab" * 32, "id": "c1-m2"}]
    text = HtmlReport("t").table(rows, kinds={"file": "link", "sha256": "digest",
                                              "id": "code"}).render()
    assert '<td><a href="modes.csv">modes.csv</a></td>' in text
    assert f'<td class="mono code" title="{"ab" * 32}">{"ab" * 8}\u2026</td>' in text
    assert '<td class="mono code">c1-m2</td>' in text
    assert "td.code { white-space: nowrap;" in text  # on one line
    with pytest.raises(ValueError, match="'link', 'code' or 'digest'"):
        HtmlReport("t").table(rows, kinds={"file": "bold"})
    with pytest.raises(ValueError, match="relative path inside"):
        HtmlReport("t").table([{"file": "/etc/passwd"}], kinds={"file": "link"})


def test_long_paths_in_provenance_are_shortened_with_the_full_path_as_title():
    path = "/work/main/datasets/pod_campaign/pod_closed.uff"
    text = HtmlReport("t").provenance({
        "files": [(path, "ab" * 32), ("data/closed.uff", "cd" * 32)],
        "pod table origin": {"files": {path: "ab" * 32}, "campaign": "c"}}).render()
    short = "\u2026/pod_campaign/pod_closed.uff"
    assert f'<td class="mono"><span title="{path}">{short}</span></td>' in text
    assert f'<dt><span title="files.{path}">files.{short}</span></dt>' in text
    assert f'data-key="sha256:{path}"' in text  # the key keeps the full path
    assert '<td class="mono">data/closed.uff</td>' in text  # short paths stay as they are
    assert "<dt>campaign</dt><dd>c</dd>" in text
    # the grid's name column is bounded and both columns wrap, so no key pushes the page wide
    assert "grid-template-columns: fit-content(22rem) minmax(0, 1fr)" in text


def test_report_date_is_minutes_in_utc():
    assert re.fullmatch(r"\d{4}-\d\d-\d\d \d\d:\d\d UTC", report_date())


def test_exponent_zero_is_not_shown():
    text = HtmlReport("t").table([{"k": "a", "x": 0.0, "y": 1.5, "z": -2.5e-7}], row_keys="k",
                                 formats={"x": ".3e", "y": ".2e", "z": ".2e"}).render()
    cells = _cells(text)
    assert cells["a.x"][1] == "0.000"  # not 0.000x10^0
    assert cells["a.y"][1] == "1.50"
    assert cells["a.z"][1] == "\u22122.50\u00d710<sup>\u22127</sup>"


def test_key_values_scale_the_display_not_the_data_value():
    text = HtmlReport("t").key_values({"pod length": 0.7602}, units={"pod length": "mm"},
                                      scale={"pod length": 1e3},
                                      keys={"pod length": "tests.closed.pod_length"}).render()
    assert _cells(text)["tests.closed.pod_length"] == ("0.7602", "760.2", None)
