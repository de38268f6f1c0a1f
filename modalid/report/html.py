"""A small, dependency-free builder of one self-contained HTML report.

The report is a single file a lab engineer opens from disk and prints: inline CSS, figures
embedded as ``data:`` URIs (PNG or SVG), no scripts, fonts or styles fetched from anywhere.
Every piece of text is escaped with :func:`html.escape`.

Tables carry machine-checkable values: a numeric cell with a row key gets
``data-key="<prefix>.<row>.<column>"`` and ``data-value="<repr of the SI value>"``, so a test
can match what the reader sees against the JSON written beside the report (``repr`` of a
float is the same text :mod:`json` writes). The display may be scaled (m -> mm) and rounded;
``data-value`` is always the unscaled, unrounded value. A value shown with its standard
deviation is rounded to match it (:func:`format_uncertainty`).

Layout: every table sits in a container that scrolls horizontally when the table is wider
than the page, so a narrow window never cuts a column; long file paths and digests wrap.
Links (:meth:`HtmlReport.links`, :meth:`HtmlReport.data_files`, the ``nav`` bar) are
relative paths, so a report folder can be moved or archived whole.

Examples
--------
>>> report = HtmlReport("Pod tests")
>>> _ = report.section("Pod table", id="pod-table")
>>> _ = report.table([{"label": "closed", "f_n": 2546.12}], units={"f_n": "Hz"},
...                  row_keys="label", formats={"f_n": ".1f"})
>>> 'data-key="closed.f_n" data-value="2546.12">2546.1<' in report.render()
True
"""

from __future__ import annotations

import base64
import datetime as dt
import html
import io
import math
import numbers
import os
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from modalid.errors import OutputPathError
from modalid.io.atomic import atomic_write_text

__all__ = ["FlagLevel", "HtmlReport", "format_uncertainty", "report_date"]

FlagLevel = Literal["ok", "info", "warning", "error"]
_FLAG_LEVELS: tuple[str, ...] = ("ok", "info", "warning", "error")
_FLAG_TEXT = {"ok": "OK", "info": "Note", "warning": "Warning", "error": "Failed"}
_ID = re.compile(r"^[A-Za-z][A-Za-z0-9_\-.:]*$")
_EXPONENT = re.compile(r"^([-+]?[0-9.]+)e([-+]?)0*([0-9]+)$")
_MISSING = "\u2014"  # em dash, shown for None / NaN
_SCHEME_OR_ROOT = re.compile(r"^([a-zA-Z][a-zA-Z0-9+.-]*:|/|\\)")
_LONG_PATH = re.compile(r"(?:[A-Za-z]:)?(?:[\\/][^\s\\/]+){3,}")  # 3 or more path parts
_PATH_SHOWN = 2  # path components shown of a long path; the full path is the title

Format = str | Callable[[Any], str]
TextKind = Literal["link", "code", "digest"]
_DIGEST_SHOWN = 16  # hex digits of a digest shown in a "digest" cell; the title holds all

_CSS = """
:root { --ink: #1b1f24; --muted: #5b6470; --rule: #d0d5db; --head: #f0f2f5;
        --ok: #1d6b34; --info: #1f4f8a; --warning: #8a5a00; --error: #a3162a; }
* { box-sizing: border-box; }
html { font-size: 15px; }
body { margin: 0 auto; max-width: 1100px; padding: 1.5rem 2rem 3rem; color: var(--ink);
       background: #fff; line-height: 1.45;
       font-family: system-ui, -apple-system, "Segoe UI", Roboto, "Helvetica Neue", Arial,
                    "Noto Sans", "Liberation Sans", sans-serif; }
h1 { font-size: 1.8rem; margin: 0 0 .3rem; }
h2 { font-size: 1.35rem; margin: 2.2rem 0 .6rem; padding-bottom: .2rem;
     border-bottom: 2px solid var(--rule); }
h3 { font-size: 1.1rem; margin: 1.6rem 0 .5rem; }
h4 { font-size: 1rem; margin: 1.2rem 0 .4rem; }
p { margin: .4rem 0 .8rem; }
.subtitle { color: var(--muted); margin: 0 0 1rem; }
nav.toc { border: 1px solid var(--rule); background: #fafbfc; padding: .6rem 1.2rem;
          margin: 1rem 0 1.5rem; }
nav.toc h2 { font-size: 1rem; margin: .2rem 0 .4rem; border: 0; }
nav.toc ol { margin: 0; padding-left: 1.4rem; }
nav.toc li { margin: .1rem 0; }
a { color: var(--info); }
nav.pages { font-size: .92rem; margin: 0 0 .8rem; color: var(--muted); }
nav.pages a { margin-right: 1rem; }
.table-wrap { max-width: 100%; overflow-x: auto; margin: .4rem 0 1.2rem; }
table { border-collapse: collapse; margin: 0; font-size: .93rem; }
p.caption { font-weight: 600; margin: .8rem 0 .3rem; }
p.caption + .table-wrap { margin-top: 0; }
th, td { border: 1px solid var(--rule); padding: .25rem .6rem; vertical-align: top; }
th { background: var(--head); text-align: left; font-weight: 600; }
th .unit { font-weight: 400; color: var(--muted); white-space: nowrap; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
td.missing { color: var(--muted); text-align: center; }
td.mono { overflow-wrap: anywhere; }
td.code { white-space: nowrap; word-break: normal; }
p.files { font-size: .92rem; }
p.files a { margin-right: .6rem; white-space: nowrap; }
table.kv th { width: 16rem; }
figure { margin: .6rem 0 1.6rem; }
figure img { display: block; max-width: 100%; height: auto; border: 1px solid #eef0f2; }
figcaption { color: var(--muted); font-size: .92rem; margin-top: .3rem; }
.label { font-weight: 600; color: var(--ink); }
ul.flags { list-style: none; padding: 0; margin: .4rem 0 1rem; }
ul.flags li { border-left: 6px solid; padding: .35rem .7rem; margin: .25rem 0;
              background: #f7f8fa; }
ul.flags li .level { font-weight: 700; margin-right: .5rem; text-transform: uppercase;
                     font-size: .85rem; letter-spacing: .03em; }
ul.flags li.ok { border-color: var(--ok); } ul.flags li.ok .level { color: var(--ok); }
ul.flags li.info { border-color: var(--info); } ul.flags li.info .level { color: var(--info); }
ul.flags li.warning { border-color: var(--warning); background: #fff8e6; }
ul.flags li.warning .level { color: var(--warning); }
ul.flags li.error { border-color: var(--error); background: #fdecee; }
ul.flags li.error .level { color: var(--error); }
code, .mono { font-family: ui-monospace, "SFMono-Regular", Menlo, Consolas,
              "Liberation Mono", monospace; font-size: .88rem; word-break: break-all; }
dl.prov { display: grid; grid-template-columns: fit-content(22rem) minmax(0, 1fr);
          gap: .15rem 1rem; }
dl.prov dt { font-weight: 600; overflow-wrap: anywhere; }
dl.prov dd { margin: 0; overflow-wrap: anywhere; }
footer { margin-top: 3rem; color: var(--muted); font-size: .85rem;
         border-top: 1px solid var(--rule); padding-top: .5rem; }
@media print {
  html { font-size: 11pt; }
  body { max-width: none; padding: 0; }
  a { color: inherit; text-decoration: none; }
  h2, h3, h4, p.caption { break-after: avoid; page-break-after: avoid; }
  figure, tr, ul.flags li { break-inside: avoid; page-break-inside: avoid; }
  thead { display: table-header-group; }
  .table-wrap { overflow: visible; }
  nav.toc { break-after: page; page-break-after: always; }
}
"""


def _escape(text: object) -> str:
    return html.escape(str(text), quote=True)


def _slug(text: str) -> str:
    slug = re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")
    return slug if slug and slug[0].isalpha() else f"s-{slug}" if slug else "section"


def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _data_value(value: Any) -> str:
    """The exact text a JSON file holds for ``value`` (``repr`` of float, ``str`` of int)."""
    if isinstance(value, numbers.Integral):
        return str(int(value))
    number = float(value)
    if math.isnan(number):
        return "NaN"
    if math.isinf(number):
        return "Infinity" if number > 0 else "-Infinity"
    return repr(number)


def _number_html(text: str) -> str:
    """Escaped number text, with ``1.5e+08`` shown as ``1.5×10<sup>8</sup>``."""
    match = _EXPONENT.match(text.strip())
    if match is None:
        return _escape(text.replace("-", "\u2212"))
    mantissa, sign, exponent = match.groups()
    if exponent == "0":  # 0.000e+00, 1.5e+00: no x10^0
        return _escape(mantissa.replace("-", "\u2212"))
    minus = "\u2212" if sign == "-" else ""
    return (
        f"{_escape(mantissa.replace('-', chr(0x2212)))}\u00d710<sup>{minus}{_escape(exponent)}"
        "</sup>"
    )


def _format_value(value: Any, fmt: Format | None) -> str:
    if callable(fmt):
        return str(fmt(value))
    if fmt is None:
        if isinstance(value, numbers.Integral):
            return str(int(value))
        return _default_format(float(value))
    return format(value, fmt)


def _default_format(number: float) -> str:
    """At least 5 significant digits and no exponent in [1e-3, 1e6); 4 digits with one outside.

    For example 2546.12 -> '2546.1', 16384.0 -> '16384', 0.033 -> '0.033', 2.5e8 -> '2.5e+08'.
    """
    size = abs(number)
    if number == 0 or not math.isfinite(number):
        return format(number, "g")
    if 1e-3 <= size < 1e6:
        digits = max(5, math.floor(math.log10(size)) + 1)
        return format(number, f".{digits}g")
    return format(number, ".4g")


def report_date() -> str:
    """The current time as a report's provenance shows it, ``"2026-12-17 11:08 UTC"``.

    Every HTML page states when it was made; data files (CSV, JSON, UFF) never do, so a
    re-run on the same inputs writes them byte for byte again.
    """
    return dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")


def _fixed(number: float, decimals: int) -> str:
    """``number`` rounded to ``decimals`` places (negative: to tens, hundreds ...), no -0."""
    text = f"{number:.{decimals}f}" if decimals >= 0 else f"{round(number, decimals):.0f}"
    return text.removeprefix("-") if set(text) <= set("-0.") else text


def _uncertainty_parts(value: float, std: float, digits: int) -> tuple[str, str, int | None]:
    """(value text, std text, power of ten or None) of :func:`format_uncertainty`."""
    if not (math.isfinite(value) and math.isfinite(std)) or std < 0:
        raise ValueError(f"cannot format {value!r} ± {std!r}: need finite numbers, std >= 0")
    if digits < 1:
        raise ValueError(f"digits must be >= 1, got {digits!r}")
    size = max(abs(value), std)
    power = None if size == 0 or 1e-3 <= size < 1e6 else math.floor(math.log10(size))
    if power is not None:
        value, std = value / 10.0**power, std / 10.0**power
    if std == 0:
        return _default_format(value), "0", power
    leading = math.floor(math.log10(std))
    decimals = digits - 1 - leading
    if abs(round(std, decimals)) >= 10.0 ** (leading + 1):  # 0.0996 -> 0.10, not 0.100
        decimals -= 1
    return _fixed(value, decimals), _fixed(std, decimals), power


def format_uncertainty(value: float, std: float, *, digits: int = 2) -> str:
    """A value and its standard deviation as text, both rounded at the std's precision.

    Parameters
    ----------
    value : float
        The value, in the unit it is shown in.
    std : float
        Its standard deviation [same unit], ``>= 0``.
    digits : int
        Significant digits of the std (default 2: a std estimated from a few hundred
        spectral lines is itself uncertain to some 10 %, so a third digit means nothing).

    Returns
    -------
    str
        ``"value ± std"`` with the std to ``digits`` significant digits and the value to the
        same decimal place. Where the table default writes the value with an exponent
        (largest of ``|value|`` and std outside [1e-3, 1e6)), both share one power of ten:
        ``"(2.497 ± 0.012)e8"``; the HTML shows it as ``(2.497 ± 0.012)×10⁸``.

    Raises
    ------
    ValueError
        If a number is not finite, the std is negative or ``digits < 1``.

    Examples
    --------
    >>> format_uncertainty(2546.1, 0.036077)
    '2546.100 ± 0.036'
    >>> format_uncertainty(2.497e8, 1.23e6)
    '(2.497 ± 0.012)e8'
    >>> format_uncertainty(0.033, 0.0996)
    '0.03 ± 0.10'
    """
    shown, spread, power = _uncertainty_parts(float(value), float(std), digits)
    text = f"{shown} \u00b1 {spread}"
    return text if power is None else f"({text})e{power}"


def _uncertainty_html(value: float, std: float) -> str:
    shown, spread, power = _uncertainty_parts(float(value), float(std), 2)
    text = _escape(f"{shown} \u00b1 {spread}".replace("-", "\u2212"))
    if power is None:
        return text
    minus = "\u2212" if power < 0 else ""
    return f"({text})\u00d710<sup>{minus}{abs(power)}</sup>"


def _relative_link(path: str, *, upward: bool) -> str:
    """``path`` checked to be a relative link (inside the folder unless ``upward``)."""
    if _SCHEME_OR_ROOT.match(path) or (not upward and ".." in path.split("/")):
        where = "relative path" if upward else "relative path inside the report"
        raise ValueError(f"link {path!r} must be a {where}")
    return path


def _shortened(text: str) -> str:
    """Escaped ``text`` with each long file path cut to its last parts, the full text as title.

    ``files./work/data/campaign/pod_closed.uff`` shows as ``files.…/campaign/pod_closed.uff``.
    """
    short = _LONG_PATH.sub(
        lambda m: "\u2026/" + "/".join(re.split(r"[\\/]", m.group(0))[-_PATH_SHOWN:]), text)
    if short == text:
        return _escape(text)
    return f'<span title="{_escape(text)}">{_escape(short)}</span>'


@dataclass(frozen=True, slots=True)
class _Heading:
    title: str
    id: str
    level: int


class HtmlReport:
    """Builder of one self-contained HTML report.

    Parameters
    ----------
    title : str
        Report title, shown as the page heading and the browser tab title.
    subtitle : str, optional
        A line under the title (campaign name, test bench ...).
    nav : sequence of (path, text), optional
        Links to the other pages of a set of reports (``"../index.html"``), shown above the
        title. Paths are relative (they may go up a folder); URLs and absolute paths are
        refused.

    Notes
    -----
    Content is appended in order: :meth:`section` starts a heading (level 2, or 3 / 4 for
    subsections) that the table of contents lists; the other methods add blocks below the
    current heading. Every method returns the report, so calls may be chained.
    """

    def __init__(self, title: str, *, subtitle: str | None = None,
                 nav: Sequence[tuple[str, str]] = ()) -> None:
        self.title = str(title)
        self.subtitle = subtitle
        self._nav = tuple((_relative_link(str(path), upward=True), str(text))
                          for path, text in nav)
        self._blocks: list[str | _Heading] = []
        self._ids: list[str] = []
        self._n_figures = 0
        self._n_tables = 0

    # -- structure ----------------------------------------------------------------------
    def _unique_id(self, wanted: str | None, title: str) -> str:
        if wanted is not None:
            if not _ID.match(wanted):
                raise ValueError(
                    f"id {wanted!r} is not usable in HTML (start with a letter; letters, "
                    "digits, '-', '_', '.', ':' only)"
                )
            if wanted in self._ids:
                raise ValueError(f"id {wanted!r} is used twice in the report")
            self._ids.append(wanted)
            return wanted
        base = _slug(title)
        candidate, n = base, 2
        while candidate in self._ids:
            candidate, n = f"{base}-{n}", n + 1
        self._ids.append(candidate)
        return candidate

    @property
    def ids(self) -> tuple[str, ...]:
        """The ids of every section, figure and table added so far, in order of addition."""
        return tuple(self._ids)

    @property
    def section_ids(self) -> tuple[str, ...]:
        """The ids of the sections (all levels), in order."""
        return tuple(b.id for b in self._blocks if isinstance(b, _Heading))

    def section(self, title: str, *, id: str | None = None, level: int = 2) -> HtmlReport:
        """Start a section.

        Parameters
        ----------
        title : str
            Heading text.
        id : str, optional
            HTML id (anchor) of the section; derived from ``title`` when omitted. Ids are
            unique in a report: a repeated explicit id raises ValueError.
        level : {2, 3, 4}
            Heading level: 2 for a top-level section, 3 / 4 for subsections (for example one
            per test). Levels 2 and 3 appear in the table of contents.
        """
        if level not in (2, 3, 4):
            raise ValueError(f"section level must be 2, 3 or 4, got {level!r}")
        self._blocks.append(_Heading(str(title), self._unique_id(id, str(title)), level))
        return self

    def paragraph(self, text: str) -> HtmlReport:
        """Add a paragraph of plain text (escaped; blank lines separate paragraphs)."""
        for part in re.split(r"\n\s*\n", str(text).strip()):
            if part:
                self._blocks.append(f"<p>{_escape(part)}</p>")
        return self

    def links(self, items: Iterable[tuple[str, str]]) -> HtmlReport:
        """Add a list of links to other files of the same report folder.

        Parameters
        ----------
        items : iterable of (path, text)
            ``path`` relative to the report (``"platform/platform_report.html"``); absolute
            paths and URLs are refused, so a report never points off the folder.
        """
        entries = []
        for path, text in items:
            href = _relative_link(path, upward=False)
            entries.append(f'<li><a href="{_escape(href)}">{_escape(text)}</a></li>')
        if entries:
            self._blocks.append('<ul class="links">' + "".join(entries) + "</ul>")
        return self

    def data_files(self, paths: Iterable[str], *, label: str = "Data files") -> HtmlReport:
        """Add one line of links to the data files that hold what the section shows.

        Parameters
        ----------
        paths : iterable of str
            File paths relative to the report (``"pod_table.csv"``), shown by file name; as
            for :meth:`links`, nothing outside the report's folder.
        label : str
            Text before the links.
        """
        anchors = [f'<a href="{_escape(_relative_link(p, upward=False))}">'
                   f"{_escape(p.rsplit('/', 1)[-1])}</a>" for p in paths]
        if anchors:
            self._blocks.append(f'<p class="files"><span class="label">{_escape(label)}:'
                                f"</span> {' '.join(anchors)}</p>")
        return self

    def flags(
        self, items: Iterable[tuple[str, str]], *, caption: str | None = None
    ) -> HtmlReport:
        """Add data-quality flags or failures, shown prominently.

        Parameters
        ----------
        items : iterable of (level, text)
            ``level`` is one of ``"ok"``, ``"info"``, ``"warning"``, ``"error"``; the level is
            written out as a word as well as a colour, so a black-and-white print keeps it.
        caption : str, optional
            A bold line above the list.
        """
        entries = []
        for level, text in items:
            if level not in _FLAG_LEVELS:
                raise ValueError(f"flag level {level!r} is not one of {', '.join(_FLAG_LEVELS)}")
            entries.append(
                f'<li class="{level}" data-level="{level}"><span class="level">'
                f"{_FLAG_TEXT[level]}</span>{_escape(text)}</li>"
            )
        if not entries:
            return self
        head = f'<p class="label">{_escape(caption)}</p>' if caption else ""
        self._blocks.append(head + '<ul class="flags">' + "".join(entries) + "</ul>")
        return self

    # -- tables -------------------------------------------------------------------------
    def table(
        self,
        data: Any,
        columns: Sequence[str] | None = None,
        *,
        headers: Mapping[str, str] | None = None,
        units: Mapping[str, str] | None = None,
        formats: Mapping[str, Format] | None = None,
        scale: Mapping[str, float] | None = None,
        uncertainty: Mapping[str, str] | None = None,
        row_keys: str | Sequence[str] | None = None,
        key_prefix: str = "",
        kinds: Mapping[str, TextKind] | None = None,
        caption: str | None = None,
        id: str | None = None,
    ) -> HtmlReport:
        """Add a table.

        Parameters
        ----------
        data : sequence of mappings, or pandas.DataFrame
            One mapping (column name -> value) per row. Values may be numbers, strings,
            booleans or None / NaN (shown as a dash).
        columns : sequence of str, optional
            Columns to show, in order; default: the DataFrame's columns or the first row's keys.
        headers : mapping, optional
            Column name -> header text (default: the column name).
        units : mapping, optional
            Column name -> unit shown in the header as ``name [unit]``, for the displayed
            (scaled) values.
        formats : mapping, optional
            Column name -> format spec (``".1f"``, ``".3e"``) or a callable value -> str.
            Default for floats: 5 significant digits, plain in [1e-3, 1e6), else 4 with an
            exponent (shown as ×10ⁿ).
        scale : mapping, optional
            Column name -> factor applied for display only (``1e3`` shows metres as mm).
        uncertainty : mapping, optional
            Column name -> name of a column holding its standard deviation (same unit); the
            cell shows ``value ± std`` rounded by :func:`format_uncertainty` (the std to two
            significant digits, the value to the same place; the column's ``formats`` entry
            applies to cells without a std) and carries ``data-std``; the std column itself
            is not shown unless listed in ``columns``.
        row_keys : str or sequence of str, optional
            The key of each row for the ``data-key`` attributes: the name of a column (for
            example ``"label"``) or one key per row. Without row keys, numeric cells carry
            ``data-value`` only.
        key_prefix : str
            Prepended to every data-key, as ``"<prefix>.<row>.<column>"``.
        kinds : mapping, optional
            Column name -> how its text cells are shown: ``"link"``, the text is a relative
            path inside the report's folder and links to it (as :meth:`links`); ``"code"``,
            monospace on one line (identifiers; a table too wide for the page scrolls in its
            container); ``"digest"``, a hash shown by its first 16 hex digits, monospace, the
            full text in the cell's title (tooltip).
        caption : str, optional
            Table caption, numbered ("Table 2. ...").
        id : str, optional
            HTML id of the table.
        """
        rows, default_columns = _rows_of(data)
        shown = list(columns) if columns is not None else default_columns
        uncertainty = dict(uncertainty or {})
        if columns is None:
            hidden = set(uncertainty.values())
            shown = [c for c in shown if c not in hidden]
        keys = _row_keys(rows, row_keys)
        headers, units = dict(headers or {}), dict(units or {})
        formats, scale, kinds = dict(formats or {}), dict(scale or {}), dict(kinds or {})
        bad = sorted(k for k, v in kinds.items() if v not in ("link", "code", "digest"))
        if bad:
            raise ValueError("table kinds must be 'link', 'code' or 'digest', not for columns "
                             f"{bad}")
        for name, mapping in (("units", units), ("formats", formats), ("scale", scale),
                              ("uncertainty", uncertainty), ("headers", headers),
                              ("kinds", kinds)):
            unknown = sorted(set(mapping) - set(shown))
            if unknown:
                raise ValueError(f"table {name} name columns that are not shown: {unknown}")
        self._n_tables += 1
        table_id = self._unique_id(id, f"table-{self._n_tables}")
        parts = [_table_open(table_id, "", self._n_tables, caption)]
        parts.append("<thead><tr>")
        for name in shown:
            unit = units.get(name)
            unit_html = f' <span class="unit">[{_escape(unit)}]</span>' if unit else ""
            parts.append(f'<th scope="col">{_escape(headers.get(name, name))}{unit_html}</th>')
        parts.append("</tr></thead><tbody>")
        for row, key in zip(rows, keys, strict=True):
            parts.append("<tr>")
            for name in shown:
                std = row.get(uncertainty[name]) if name in uncertainty else None
                parts.append(
                    _cell(row.get(name), key=None if key is None else _join_key(
                        key_prefix, key, name), fmt=formats.get(name),
                        factor=scale.get(name), std=std, kind=kinds.get(name))
                )
            parts.append("</tr>")
        parts.append("</tbody></table></div>")
        self._blocks.append("".join(parts))
        return self

    def key_values(
        self,
        items: Mapping[str, Any] | Sequence[tuple[str, Any]],
        *,
        units: Mapping[str, str] | None = None,
        formats: Mapping[str, Format] | None = None,
        scale: Mapping[str, float] | None = None,
        keys: Mapping[str, str] | None = None,
        caption: str | None = None,
        id: str | None = None,
    ) -> HtmlReport:
        """Add a two-column table of named values (a record summary, fit settings ...).

        Parameters
        ----------
        items : mapping or sequence of (name, value)
            Names are shown as row headers.
        units : mapping, optional
            Name -> unit, shown after the name.
        formats : mapping, optional
            Name -> format spec or callable.
        scale : mapping, optional
            Name -> factor applied for display only, as for :meth:`table`.
        keys : mapping, optional
            Name -> data-key of the value cell, for values a test matches against JSON.
        caption, id : str, optional
            As for :meth:`table`.
        """
        pairs = list(items.items()) if isinstance(items, Mapping) else list(items)
        units, formats, keys = dict(units or {}), dict(formats or {}), dict(keys or {})
        scale = dict(scale or {})
        self._n_tables += 1
        table_id = self._unique_id(id, f"table-{self._n_tables}")
        parts = [_table_open(table_id, "kv", self._n_tables, caption)]
        parts.append("<tbody>")
        for name, value in pairs:
            unit = units.get(name)
            unit_html = f' <span class="unit">[{_escape(unit)}]</span>' if unit else ""
            parts.append(f'<tr><th scope="row">{_escape(name)}{unit_html}</th>')
            parts.append(_cell(value, key=keys.get(name), fmt=formats.get(name),
                               factor=scale.get(name)))
            parts.append("</tr>")
        parts.append("</tbody></table></div>")
        self._blocks.append("".join(parts))
        return self

    # -- figures ------------------------------------------------------------------------
    def figure(
        self,
        fig: Any,
        caption: str,
        *,
        id: str | None = None,
        format: Literal["png", "svg"] = "png",
        dpi: float = 110.0,
    ) -> HtmlReport:
        """Add a figure, embedded as a base64 ``data:`` URI.

        Parameters
        ----------
        fig : matplotlib.figure.Figure
            Anything with a matplotlib-style ``savefig(file, format=..., dpi=...)``.
        caption : str
            Caption, numbered ("Figure 3. ..."), also used as the image's alt text.
        id : str, optional
            HTML id of the figure.
        format : {"png", "svg"}
            Embedded image format. PNG is smaller for dense FRF plots; SVG prints sharply.
        dpi : float
            Resolution of a PNG [dots per inch].
        """
        if format not in ("png", "svg"):
            raise ValueError(f"figure format must be 'png' or 'svg', got {format!r}")
        buffer = io.BytesIO()
        metadata = {"Software": None} if format == "png" else {"Date": None, "Creator": None}
        fig.savefig(buffer, format=format, dpi=dpi, metadata=metadata)
        payload = base64.b64encode(buffer.getvalue()).decode("ascii")
        mime = "image/png" if format == "png" else "image/svg+xml"
        self._n_figures += 1
        figure_id = self._unique_id(id, f"figure-{self._n_figures}")
        text = f"Figure {self._n_figures}. {caption}"
        self._blocks.append(
            f'<figure id="{_escape(figure_id)}"><img alt="{_escape(caption)}" '
            f'src="data:{mime};base64,{payload}"><figcaption>{_escape(text)}</figcaption>'
            "</figure>"
        )
        return self

    # -- provenance ---------------------------------------------------------------------
    def provenance(
        self, info: Mapping[str, Any], *, title: str = "Provenance", id: str = "provenance"
    ) -> HtmlReport:
        """Add the provenance section: input files, settings, package versions, date.

        Parameters
        ----------
        info : mapping
            Recognised keys: ``"files"`` (sequence of mappings with ``path`` and ``sha256``,
            or of ``(path, sha256)`` pairs), ``"settings"`` and ``"versions"`` (mappings),
            ``"date"`` and ``"command"`` (str). Any other key is shown as a value or a
            nested list. Each file's digest cell carries ``data-key="sha256:<path>"`` and
            ``data-value="<digest>"``.
        title, id : str
            Section heading and id.
        """
        self.section(title, id=id)
        info = dict(info)
        plain = [(k, info.pop(k)) for k in ("date", "command") if k in info]
        files = info.pop("files", None)
        settings = info.pop("settings", None)
        versions = info.pop("versions", None)
        extra = [(k, v) for k, v in info.items() if not isinstance(v, Mapping)]
        nested = [(k, v) for k, v in info.items() if isinstance(v, Mapping)]
        if plain or extra:
            self._blocks.append(_definition_list(plain + extra))
        if files is not None:
            rows = [
                {"path": f.get("path"), "sha256": f.get("sha256")}
                if isinstance(f, Mapping)
                else {"path": f[0], "sha256": f[1]}
                for f in files
            ]
            parts = ['<p class="caption">Input files</p><div class="table-wrap"><table '
                     'class="files"><thead><tr><th scope="col">file</th><th scope="col">'
                     "SHA-256</th></tr></thead><tbody>"]
            for row in rows:
                digest = _escape(row["sha256"]) if row["sha256"] is not None else ""
                parts.append(
                    f'<tr><td class="mono">{_shortened(str(row["path"]))}</td>'
                    f'<td class="mono" data-key="sha256:{_escape(row["path"])}" '
                    f'data-value="{digest}">{digest or _MISSING}</td></tr>'
                )
            parts.append("</tbody></table></div>")
            self._blocks.append("".join(parts))
        for name, mapping in (("Settings", settings), ("Package versions", versions), *nested):
            if mapping:
                self._blocks.append(
                    f'<p class="label">{_escape(name)}</p>' + _definition_list(
                        list(_flatten(mapping))
                    )
                )
        return self

    # -- output -------------------------------------------------------------------------
    def _toc(self) -> str:
        tree: list[tuple[_Heading, list[_Heading]]] = []
        for block in self._blocks:
            if not isinstance(block, _Heading) or block.level > 3:
                continue
            if block.level == 2 or not tree:
                tree.append((block, []))
            else:
                tree[-1][1].append(block)
        if not tree:
            return ""

        def link(heading: _Heading) -> str:
            return f'<a href="#{_escape(heading.id)}">{_escape(heading.title)}</a>'

        parts = ['<nav class="toc" aria-label="Contents"><h2>Contents</h2><ol>']
        for heading, children in tree:
            parts.append(f"<li>{link(heading)}")
            if children:
                parts.append("<ol>" + "".join(f"<li>{link(c)}</li>" for c in children) + "</ol>")
            parts.append("</li>")
        parts.append("</ol></nav>")
        return "".join(parts)

    def render(self) -> str:
        """The complete HTML document as a string."""
        body: list[str] = []
        open_sections = 0
        for block in self._blocks:
            if isinstance(block, _Heading):
                if block.level == 2:
                    body.append("</section>" * open_sections)
                    open_sections = 1
                    body.append(
                        f'<section id="{_escape(block.id)}"><h2>{_escape(block.title)}</h2>'
                    )
                else:
                    body.append(
                        f'<h{block.level} id="{_escape(block.id)}">{_escape(block.title)}'
                        f"</h{block.level}>"
                    )
            else:
                body.append(block)
        body.append("</section>" * open_sections)
        subtitle = f'<p class="subtitle">{_escape(self.subtitle)}</p>' if self.subtitle else ""
        nav = ('<nav class="pages" aria-label="Pages">' + "".join(
            f'<a href="{_escape(path)}">{_escape(text)}</a>' for path, text in self._nav)
            + "</nav>") if self._nav else ""
        return (
            "<!DOCTYPE html>\n"
            '<html lang="en">\n<head>\n<meta charset="utf-8">\n'
            '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
            f"<title>{_escape(self.title)}</title>\n"
            f"<style>{_CSS}</style>\n</head>\n<body>\n"
            f'<header>{nav}<h1 id="top">{_escape(self.title)}</h1>{subtitle}</header>\n'
            f"{self._toc()}\n<main>\n" + "\n".join(body) + "\n</main>\n"
            "<footer>Self-contained report: figures are embedded, nothing is loaded from the "
            "network.</footer>\n</body>\n</html>\n"
        )

    def write(
        self, path: str | os.PathLike[str], *, inputs: Iterable[str | os.PathLike[str]] = ()
    ) -> Path:
        """Write the report to ``path`` atomically (temporary file, then rename).

        Parameters
        ----------
        path : path
            The HTML file to write; an earlier file there is replaced only once the new one
            is complete.
        inputs : iterable of path
            Input files of the computation, which the report must never overwrite.

        Returns
        -------
        pathlib.Path
            The written file.

        Raises
        ------
        OutputPathError
            If the folder does not exist, ``path`` is an input, or the file cannot be written.
        """
        try:
            return Path(atomic_write_text(path, self.render(), inputs=inputs))
        except OutputPathError:
            raise
        except OSError as err:
            raise OutputPathError(f"{path}: cannot be written ({err.strerror or err})") from err


# -- private helpers ----------------------------------------------------------------------
def _table_open(table_id: str, css_class: str, number: int, caption: str | None) -> str:
    """Caption (a paragraph, so it wraps at the page width however wide the table), the
    horizontally scrolling container and the opening table tag, labelled by the caption."""
    attrs = f' class="{css_class}"' if css_class else ""
    if not caption:
        return f'<div class="table-wrap"><table{attrs} id="{_escape(table_id)}">'
    label = _escape(f"{table_id}-caption")
    return (f'<p class="caption" id="{label}">Table {number}. {_escape(caption)}</p>'
            f'<div class="table-wrap"><table{attrs} id="{_escape(table_id)}" '
            f'aria-labelledby="{label}">')


def _rows_of(data: Any) -> tuple[list[Mapping[str, Any]], list[str]]:
    if hasattr(data, "to_dict") and hasattr(data, "columns"):
        columns = [str(c) for c in data.columns]
        records = data.to_dict(orient="records")
        return [{str(k): v for k, v in r.items()} for r in records], columns
    items = list(data)
    if not all(isinstance(r, Mapping) for r in items):
        raise TypeError("table rows must be mappings (column name -> value)")
    rows = [{str(k): v for k, v in r.items()} for r in items]
    columns = list(rows[0]) if rows else []
    for row in rows[1:]:
        columns.extend(k for k in row if k not in columns)
    return rows, columns


def _row_keys(
    rows: list[Mapping[str, Any]], row_keys: str | Sequence[str] | None
) -> list[str | None]:
    if row_keys is None:
        return [None] * len(rows)
    if isinstance(row_keys, str):
        keys = [str(row.get(row_keys)) for row in rows]
    else:
        keys = [str(k) for k in row_keys]
        if len(keys) != len(rows):
            raise ValueError(f"{len(keys)} row keys for {len(rows)} rows")
    if len(set(keys)) != len(keys):
        raise ValueError(f"row keys are not unique: {keys}")
    return list(keys)


def _join_key(*parts: str) -> str:
    return ".".join(p for p in parts if p)


def _is_missing(value: Any) -> bool:
    return value is None or (_is_number(value) and math.isnan(float(value)))


def _cell(
    value: Any,
    *,
    key: str | None,
    fmt: Format | None,
    factor: float | None = None,
    std: Any = None,
    kind: TextKind | None = None,
) -> str:
    if _is_missing(value):
        text = "null" if value is None else "NaN"  # what json writes for None / nan
        attrs = f' data-key="{_escape(key)}" data-value="{text}"' if key else ""
        return f'<td class="missing"{attrs}>{_MISSING}</td>'
    if isinstance(value, bool | np.bool_):
        return f"<td>{'yes' if value else 'no'}</td>"
    if not _is_number(value):
        if kind == "link":
            href = _escape(_relative_link(str(value), upward=False))
            return f'<td><a href="{href}">{_escape(value)}</a></td>'
        if kind == "digest" and len(str(value)) > _DIGEST_SHOWN:
            return (f'<td class="mono code" title="{_escape(value)}">'
                    f"{_escape(str(value)[:_DIGEST_SHOWN])}\u2026</td>")
        return f'<td class="mono code">{_escape(value)}</td>' if kind in ("code", "digest") else (
            f"<td>{_escape(value)}</td>")
    shown = value * factor if factor is not None else value
    text = _number_html(_format_value(shown, fmt))
    attrs = f' data-value="{_data_value(value)}"'
    if key:
        attrs = f' data-key="{_escape(key)}"' + attrs
    if std is not None and not _is_missing(std):
        std_shown = std * factor if factor is not None else std
        if math.isfinite(float(shown)):
            text = _uncertainty_html(shown, abs(float(std_shown)))
        attrs += f' data-std="{_data_value(std)}"'
    return f'<td class="num"{attrs}>{text}</td>'


def _flatten(mapping: Mapping[str, Any], prefix: str = "") -> Iterable[tuple[str, Any]]:
    for key, value in mapping.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            yield from _flatten(value, prefix=f"{name}.")
        else:
            yield name, value


def _definition_list(items: Sequence[tuple[str, Any]]) -> str:
    parts = ['<dl class="prov">']
    for name, value in items:
        if isinstance(value, list | tuple):
            value = ", ".join(str(v) for v in value)
        parts.append(f"<dt>{_shortened(str(name))}</dt><dd>{_shortened(str(value))}</dd>")
    parts.append("</dl>")
    return "".join(parts)
