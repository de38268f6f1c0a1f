"""Delimited ASCII FRF exports of analysers (SignalCalc-style and plain tab / comma tables).

Layout
------
Header lines, then a table of numbers. The header ends at the first line whose fields are
all numbers; the line before it, when it has as many fields, names the columns. A
SignalCalc-style export::

    DataPhysics SignalCalc
    Title: beam, point 3
    Units: (m/s²)/(N)
    Ref Chan:Resp Chan  1-Z:3-Z
    Frequency (Hz)  Real  Imag  Coherence
    0.000000  1.2e-05  0.0  0.0
    ...

A plain tab-separated export: ``freq [Hz]<TAB>re<TAB>im`` and the numbers.

Rules (a lab engineer's reading of such files):

* **Encoding**: UTF-8, else Latin-1 (every byte is a Latin-1 character); which one is
  recorded in ``FRF.source.settings["encoding"]``.
* **Delimiter**: tab, ``;``, ``,`` or blanks, from the first row of numbers; every row must
  use it and have as many fields (else an error naming the line: an export cut short or
  with mixed delimiters).
* **Columns**, by name (case and units in brackets or parentheses ignored): frequency
  (``freq``, ``frequency``, ``f``, ``hz``); real and imaginary parts (``re`` / ``real``,
  ``im`` / ``imag``); or magnitude (``mag``, ``magnitude``, ``amplitude``, ``abs``) or level
  in dB (a column named ``db`` or with unit ``dB``, 20 log10 of the magnitude) with phase
  (``phase``, ``phi``, ``angle``; unit ``deg`` / ``rad`` in its name, else degrees when
  some |phase| exceeds 2 pi and an error when none does); optional ``coherence`` /
  ``coh``. Without names, three columns are freq, re, im.
* **Units**: a ``Units:`` header line, else a unit in the value columns' names, else the
  ``unit=`` argument (``--unit``), which overrides both. Any label of
  :func:`modalid.units.parse_frf_unit`. No unit at all is an error. The frequency column is
  in Hz unless its name says kHz.
* **DOFs**: ``Ref Chan:Resp Chan  1-Z:3-Z``, or ``Reference: 1+Z`` and ``Response: 3:-Y``
  lines: node, then direction; a ``-`` or ``:`` right after the node is a separator (``1-Z``
  is node 1, +Z), a sign after it is the direction's (``1--Z`` and ``1:-Z`` are -Z, ``1+Z``
  is +Z). They become the input's and output's node and direction.
* Other ``key: value`` header lines are kept in ``source.settings["header"]``.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from modalid.errors import InputFileError, UnitError
from modalid.frf import FRF, FRFQuantity
from modalid.io._common import require_file
from modalid.records import Channel, Source
from modalid.units import parse_frf_unit

__all__ = ["looks_like_export", "read_ascii_frf"]

_NUMBER = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")
_DELIMITERS = ("\t", ";", ",")
_KINDS = {
    "freq": ("freq", "frequency", "f", "hz", "frequenz"),
    "re": ("re", "real", "realpart"),
    "im": ("im", "imag", "imaginary", "imagpart"),
    "mag": ("mag", "magnitude", "amplitude", "abs", "amp"),
    "db": ("db", "level", "magdb"),
    "phase": ("phase", "phi", "angle", "pha"),
    "coherence": ("coherence", "coh", "coh2"),
}


def _decode(raw: bytes) -> tuple[str, str]:
    try:
        return raw.decode("utf-8-sig"), "utf-8"
    except UnicodeDecodeError:
        return raw.decode("latin-1"), "latin-1"


def _split(line: str, delimiter: str | None) -> list[str]:
    if delimiter is None:
        return line.split()
    return [field.strip() for field in line.split(delimiter)]


def _delimiter(line: str) -> str | None:
    for delimiter in _DELIMITERS:
        if delimiter in line:
            return delimiter
    return None


def _is_numbers(fields: list[str]) -> bool:
    return bool(fields) and all(_NUMBER.match(field) for field in fields)


def _data_start(lines: list[str]) -> int | None:
    for index, line in enumerate(lines):
        if line.strip() and _is_numbers(_split(line.strip(), _delimiter(line.strip()))):
            return index
    return None


def looks_like_export(path: str | Path) -> bool:
    """Whether a file is a header block followed by a table of numbers with 2+ columns."""
    try:
        text, _ = _decode(Path(path).read_bytes()[: 1 << 16])
    except OSError:
        return False
    lines = text.splitlines()
    start = _data_start(lines)
    if start is None:
        return False
    first = lines[start].strip()
    return len(_split(first, _delimiter(first))) >= 2


def _column_kind(name: str) -> tuple[str | None, str]:
    """(kind, unit text) of a column name such as ``Real (m/s²/N)`` or ``Phase [deg]``."""
    unit = ""
    match = re.search(r"[\[(](.*)[\])]\s*$", name)
    if match:
        unit = match.group(1).strip()
        name = name[: match.start()]
    key = re.sub(r"[^a-z0-9]", "", name.lower())
    for kind, words in _KINDS.items():
        if key in words:
            return ("db", "") if kind == "mag" and unit.lower() == "db" else (kind, unit)
    if unit.lower() == "db":
        return "db", ""
    return None, unit


def _dof(text: str) -> tuple[int | None, str | None]:
    """(node, direction) of ``1-Z``, ``1--Z``, ``3+Y``, ``12:X`` (a dash is a separator)."""
    match = re.fullmatch(r"\s*(\d+)\s*(?:[-:]\s*)?([+-]?)\s*([XYZxyz]|R[XYZxyz])\s*", text)
    if not match:
        return None, None
    sign = match.group(2) or "+"
    return int(match.group(1)), f"{sign}{match.group(3).upper()}"


def read_ascii_frf(path: str | Path, *, unit: str | None = None, strict: bool = False) -> FRF:
    """FRF (one output, one input) from a delimited ASCII export (see the module docstring).

    Parameters
    ----------
    path : str or Path
        The export.
    unit : str, optional
        FRF unit label (``"g/N"``, ``"(m/s^2)/N"``, ...), overriding the file's.
    strict : bool
        Accepted for the reader interface; an export has no sets to skip.

    Returns
    -------
    FRF
        SI units, estimator ``"file"``, coherence when the file has a column of it.

    Raises
    ------
    InputFileError
        No table of numbers, rows cut short or with another delimiter, values that are not
        numbers, no frequency or value columns, a frequency axis not increasing.
    UnitError
        No unit, or a unit that cannot be parsed (names the label).
    """
    path = require_file(path)
    text, encoding = _decode(path.read_bytes())
    lines = text.splitlines()
    start = _data_start(lines)
    if start is None:
        raise InputFileError(path, "no table of numbers (an FRF export is header lines, then "
                             "rows of numbers)")
    first = lines[start].strip()
    delimiter = _delimiter(first)
    width = len(_split(first, delimiter))
    rows = []
    for index in range(start, len(lines)):
        line = lines[index].strip()
        if not line:
            if any(rest.strip() for rest in lines[index + 1:]):
                raise InputFileError(path, "blank line inside the table", f"line {index + 1}")
            break
        other = _delimiter(line)
        if other != delimiter:
            shown = {None: "blanks", "\t": "tab"}.get(other, repr(other))
            used = {None: "blanks", "\t": "tab"}.get(delimiter, repr(delimiter))
            raise InputFileError(path, f"mixed delimiters: this row uses {shown}, the table "
                                 f"{used} (from line {start + 1})", f"line {index + 1}")
        fields = _split(line, delimiter)
        if len(fields) != width:
            raise InputFileError(path, f"{len(fields)} fields where the table has {width} "
                                 "(an export cut short?)", f"line {index + 1}")
        if not _is_numbers(fields):
            bad = next(f for f in fields if not _NUMBER.match(f))
            raise InputFileError(path, f"'{bad}' is not a number", f"line {index + 1}")
        rows.append([float(f) for f in fields])
    table = np.asarray(rows)
    header = lines[:start]
    names: list[str] = []
    if header:
        last = header[-1].strip()
        for candidate in (_split(last, delimiter), re.split(r"\s{2,}|\t", last)):
            if len(candidate) == width and not _is_numbers(candidate):
                names = candidate
                header = header[:-1]
                break
    entries = _entries(header)
    columns = _columns(names, width, path, start)
    label = unit or entries.get("units") or entries.get("unit") or _value_unit(columns)
    if not label:
        raise UnitError("", f"{path}: no unit: give it in the header ('Units: (m/s^2)/N'), in "
                        "the value columns' names, or with --unit")
    try:
        out_q, in_q, factor = parse_frf_unit(label)
    except UnitError as err:
        raise UnitError(label, f"{path}: {err}") from err
    freq_kind = columns["freq"]
    freq = table[:, freq_kind[0]] * (1e3 if freq_kind[1].lower() == "khz" else 1.0)
    if not np.all(np.isfinite(freq)) or freq[0] < 0 or np.any(np.diff(freq) <= 0):
        bad = int(np.flatnonzero(np.diff(freq) <= 0)[0]) + 1 if freq.size > 1 else 0
        raise InputFileError(path, "the frequency column must be >= 0 Hz and strictly "
                             "increasing", f"line {start + bad + 1}")
    values = _values(table, columns, path, start) * factor
    coherence = None
    if "coherence" in columns:
        coherence = table[:, columns["coherence"][0]]
        if np.any((coherence < 0) | (coherence > 1 + 1e-9)):
            raise InputFileError(path, "coherence outside [0, 1]")
        coherence = np.clip(coherence, 0.0, 1.0)[np.newaxis, :]
    ref, resp = _dofs(entries)
    output = Channel(entries.get("response name", "response"), out_q, node=resp[0],
                     direction=resp[1])
    load = Channel(entries.get("reference name", "reference"), in_q, node=ref[0],
                   direction=ref[1])
    settings: dict[str, Any] = {"reader": "ascii_frf", "encoding": encoding,
                                "unit": label, "unit_from": "--unit" if unit else "file",
                                "header": entries}
    base = Source.from_file(path)
    return FRF(freq=freq, values=values[np.newaxis, np.newaxis, :],
               quantity=FRFQuantity.from_order(out_q.derivative_order or 0),
               outputs=(output,), inputs=(load,), coherence=coherence, estimator="file",
               source=Source(path=base.path, sha256=base.sha256, settings=settings))


def _entries(header: list[str]) -> dict[str, str]:
    entries: dict[str, str] = {}
    for line in header:
        key, sep, value = line.partition(":")
        if sep and key.strip():
            name = " ".join(key.strip().lower().split())
            if name.startswith("ref chan"):  # "Ref Chan:Resp Chan  1-Z:3-Z"
                name = "ref chan:resp chan"
                value = re.sub(r"^\s*resp\w*\s*chan\w*\s*", "", value, flags=re.IGNORECASE)
            entries[name] = value.strip()
    return entries


def _dofs(entries: dict[str, str]) -> tuple[tuple[int | None, str | None], ...]:
    pair = entries.get("ref chan:resp chan")
    if pair:
        tokens = pair.split()
        text = tokens[-1] if tokens else ""
        ref, _, resp = text.partition(":")
        return _dof(ref), _dof(resp)
    return (_dof(entries.get("reference", "")), _dof(entries.get("response", "")))


def _columns(names: list[str], width: int, path: Path, start: int
             ) -> dict[str, tuple[int, str]]:
    if not names:
        if width == 3:
            return {"freq": (0, ""), "re": (1, ""), "im": (2, "")}
        raise InputFileError(path, f"{width} columns without names: name them (freq, re, im "
                             "or freq, mag, phase)", f"line {start}")
    columns: dict[str, tuple[int, str]] = {}
    for index, name in enumerate(names):
        kind, unit = _column_kind(name)
        if kind is None:
            raise InputFileError(path, f"column '{name}' is not one of frequency, real, "
                                 "imaginary, magnitude, dB, phase, coherence", f"line {start}")
        if kind in columns:
            raise InputFileError(path, f"two {kind} columns ('{names[columns[kind][0]]}', "
                                 f"'{name}'): one FRF per file", f"line {start}")
        columns[kind] = (index, unit)
    if "freq" not in columns:
        raise InputFileError(path, "no frequency column", f"line {start}")
    if not ({"re", "im"} <= set(columns) or ("phase" in columns
                                             and ({"mag"} & set(columns) or "db" in columns))):
        raise InputFileError(path, "need real and imaginary, or magnitude (or dB) and phase "
                             f"columns; found {', '.join(names)}", f"line {start}")
    return columns


def _value_unit(columns: dict[str, tuple[int, str]]) -> str:
    for kind in ("re", "mag", "im"):
        if kind in columns and columns[kind][1]:
            return columns[kind][1]
    return ""


def _values(table: np.ndarray, columns: dict[str, tuple[int, str]], path: Path,
            start: int) -> np.ndarray:
    if "re" in columns and "im" in columns:
        return table[:, columns["re"][0]] + 1j * table[:, columns["im"][0]]
    phase_index, phase_unit = columns["phase"]
    phase = table[:, phase_index]
    unit = phase_unit.lower()
    if unit in ("deg", "°", "degree", "degrees"):
        scale = np.pi / 180.0
    elif unit in ("rad", "radian", "radians"):
        scale = 1.0
    elif np.max(np.abs(phase)) > 2 * np.pi:
        scale = np.pi / 180.0  # beyond 2 pi: degrees
    else:
        raise InputFileError(path, "the phase column does not say deg or rad and its values "
                             "fit either: name it 'phase [deg]' or 'phase [rad]'",
                             f"line {start}")
    if "mag" in columns:
        magnitude = table[:, columns["mag"][0]]
    else:
        magnitude = 10.0 ** (table[:, columns["db"][0]] / 20.0)
    if np.any(magnitude < 0):
        raise InputFileError(path, "negative magnitude")
    return magnitude * np.exp(1j * phase * scale)


def write_ascii_frf(frf: FRF, path: str | Path, *, style: str = "signalcalc",
                    inputs: tuple[str | Path, ...] = ()) -> Path:
    """Write a one-output, one-input FRF as an export this module reads back.

    Parameters
    ----------
    frf : FRF
        One output, one input; SI units.
    path : str or Path
        The file (written atomically, never over one of ``inputs``).
    style : {"signalcalc", "tab"}
        ``"signalcalc"``: a title, ``Units:`` and ``Ref Chan:Resp Chan`` lines, blank-separated
        columns ``Frequency (Hz)  Real  Imag [Coherence]``, Latin-1 (as the analyser writes
        ``m/s²``); ``"tab"``: one column-name row ``freq [Hz]<TAB>re [unit]<TAB>im [unit]``,
        UTF-8.
    inputs : tuple of path
        Files the output must not overwrite.

    Returns
    -------
    Path
    """
    from modalid.io.atomic import atomic_write_text

    if frf.n_outputs != 1 or frf.n_inputs != 1:
        raise ValueError("an ASCII export holds one output and one input")
    if style not in ("signalcalc", "tab"):
        raise ValueError(f"style must be 'signalcalc' or 'tab', got {style!r}")
    out, load = frf.outputs[0], frf.inputs[0]
    unit = f"({out.unit.replace('^2', '²')})/({load.unit})"
    values = frf.values[0, 0]
    coherence = None if frf.coherence is None else frf.coherence[0]
    if style == "signalcalc":
        def dof(channel: Channel) -> str:  # "1-Z" is +Z, "1--Z" is -Z
            return f"{channel.node or 0}-{(channel.direction or '+Z').lstrip('+')}"
        lines = ["DataPhysics SignalCalc-style export (modalid)", f"Title: {out.name}/{load.name}",
                 f"Units: {unit}", f"Ref Chan:Resp Chan  {dof(load)}:{dof(out)}",
                 "Frequency (Hz)  Real  Imag" + ("  Coherence" if coherence is not None else "")]
        delimiter, encoding = "  ", "latin-1"
    else:
        plain = f"{out.unit}/{load.unit}"
        lines = [f"freq [Hz]\tre [{plain}]\tim [{plain}]" + ("\tcoherence" if coherence
                                                           is not None else "")]
        delimiter, encoding = "\t", "utf-8"
    for k, f in enumerate(frf.freq):
        fields = [repr(float(f)), repr(float(values[k].real)), repr(float(values[k].imag))]
        if coherence is not None:
            fields.append(repr(float(coherence[k])))
        lines.append(delimiter.join(fields))
    return atomic_write_text(Path(path), "\n".join(lines) + "\n", inputs=inputs,
                             encoding=encoding)
