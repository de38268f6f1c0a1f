"""Pod tables as CSV: ``K_T(L)``, ``C_T(L)`` with their modal origin, units in the header.

Format (the bundled ``datasets/paper_table1.csv`` is an example)::

    # comment lines start with '#'; blank lines are ignored
    label,pod_length [mm],f_n [Hz],zeta [1],k_t [N/m],c_t [N s/m]
    closed,760.2,2546,0.033,2.50e8,1031

* Each column header is a name and a unit in brackets. Required: ``pod_length``, ``k_t``,
  ``c_t``; optional: ``label`` (no unit), ``f_n``, ``zeta`` and the standard deviations
  ``f_n_std``, ``zeta_std``, ``k_t_std``, ``c_t_std`` (same units as their value column).
* Units: lengths any of :func:`modalid.units.parse_unit` (``mm``, ``m``, ``um``); frequency
  ``Hz`` / ``kHz``; damping ratio ``1`` or ``%``; stiffness ``N/m``, ``N/mm``, ``N/um``,
  ``kN/mm``, ``MN/m``; damping ``N s/m``, ``N s/mm``, ``kN s/m``. Values are converted to SI
  once, here.
* A row with the wrong number of fields, an empty or non-numeric value, NaN / inf, a length,
  stiffness or frequency <= 0, a damping, damping ratio or standard deviation < 0, or a
  damping ratio >= 1 (a pod mode is underdamped; ``3.7`` in a ``[1]`` column is a % slip),
  or a row whose ``zeta`` is 0 and ``c_t`` is not, or the other way round
  (``c_t = 2 zeta k_t / omega_n``), raises :class:`~modalid.errors.PodTableError` naming the
  file and line. The file is UTF-8 text;
  other bytes raise :class:`~modalid.errors.InputFileError` naming the line.
* Rows may come in any order: a row whose pod length is below the one of the row before is
  sorted into place with a :class:`~modalid.errors.PodTableOrderWarning` naming both lines
  (a unit slip in one row would reorder the table, so it is never done silently). Rows
  repeated at one length are merged or refused by :meth:`~modalid.podtable.PodTable.from_rows`
  (inverse-variance means when they agree; an error naming the length otherwise).
* Per-pod tables (:func:`read_pod_tables_csv`): one more column ``pod`` (no unit, an integer
  >= 1) says which pod a row belongs to; each pod's rows form its own table, under the rules
  above. :func:`read_podtable_csv` refuses a file with a ``pod`` column.
"""

from __future__ import annotations

import csv
import io
import re
import warnings
from decimal import Decimal, DecimalException
from pathlib import Path
from typing import Any

import numpy as np

from modalid.errors import InputFileError, PodTableError, PodTableOrderWarning, UnitError
from modalid.io._common import CONTROL_CHARACTERS, require_file, require_line_end
from modalid.io.atomic import atomic_write_text
from modalid.podtable import Interpolation, PodTable
from modalid.records import sha256_of
from modalid.units import Quantity, parse_unit

__all__ = ["read_pod_tables_csv", "read_podtable_csv", "write_podtable_csv"]

_HEADER = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(?:\[(.*)\])?\s*$")

_FREQUENCY = {"hz": 1.0, "khz": 1e3}
_RATIO = {"1": 1.0, "": 1.0, "-": 1.0, "%": 1e-2}
_STIFFNESS = {"n/m": 1.0, "n/mm": 1e3, "n/um": 1e6, "n/µm": 1e6, "kn/mm": 1e6, "mn/m": 1e6}
_DAMPING = {"ns/m": 1.0, "n*s/m": 1.0, "n.s/m": 1.0, "ns/mm": 1e3, "kns/m": 1e3}

_VALUE_COLUMNS = ("pod_length", "f_n", "zeta", "k_t", "c_t")
_STD_COLUMNS = ("f_n_std", "zeta_std", "k_t_std", "c_t_std")
_REQUIRED = ("pod_length", "k_t", "c_t")
_WRITTEN_BY = "pod table written by modalid.io.podtable"
_WRITTEN_DIGITS = 12  # significant digits written: all a measurement holds, no float noise

# column written, header unit, factor from SI to the written unit
_WRITE = (
    ("pod_length", "mm", 1e3),
    ("f_n", "Hz", 1.0),
    ("zeta", "1", 1.0),
    ("k_t", "N/m", 1.0),
    ("c_t", "N s/m", 1.0),
    ("f_n_std", "Hz", 1.0),
    ("zeta_std", "1", 1.0),
    ("k_t_std", "N/m", 1.0),
    ("c_t_std", "N s/m", 1.0),
)


def _factor(column: str, unit: str) -> float:
    """Factor from ``unit`` to SI for the quantity of ``column``; UnitError if it does not fit."""
    base = column.removesuffix("_std")
    key = re.sub(r"\s+", "", unit).lower()
    if base == "pod_length":
        return parse_unit(unit, expected=Quantity.DISPLACEMENT)[1]
    table = {"f_n": _FREQUENCY, "zeta": _RATIO, "k_t": _STIFFNESS, "c_t": _DAMPING}[base]
    if key not in table:
        known = ", ".join(k for k in table if k)
        raise UnitError(unit, f"unit '{unit}' does not fit column {column} (use {known})")
    return table[key]


def _to_si(text: str, factor: float) -> float:
    """SI value of a number written in a unit with ``factor`` to SI, rounded once.

    The product is formed in decimal, so ``760.2`` mm gives exactly the float nearest to
    0.7602 m and a written table reads back bit for bit.
    """
    return float(Decimal(text) * Decimal(repr(factor)))


def _from_si(value: float, factor: float) -> str:
    """Decimal text of ``value * factor`` to :data:`_WRITTEN_DIGITS` significant digits.

    The product is formed in decimal and rounded once (half to even), then written without
    exponent and trailing zeros: ``0.7602000000000001`` m in a mm column is ``760.2``, not
    ``760.2000000000001``. A value with at most 12 significant digits in the column's unit
    is written exactly, so :func:`_to_si` reads it back bit for bit.
    """
    exact = Decimal(repr(float(value))) * Decimal(repr(factor))
    if exact.is_zero():
        return "0"
    step = Decimal(1).scaleb(exact.adjusted() - _WRITTEN_DIGITS + 1)
    return format(exact.quantize(step).normalize(), "f")


def _parse_header(fields: list[str], path: Path, line: int) -> list[tuple[str, float]]:
    columns: list[tuple[str, float]] = []
    for field in fields:
        match = _HEADER.match(field)
        if match is None:
            raise PodTableError(f"{path}, line {line}: cannot read column header {field!r} "
                                "(write it as 'name [unit]')")
        name, unit = match.group(1).lower(), match.group(2)
        if name in ("label", "pod"):
            if unit:
                raise PodTableError(f"{path}, line {line}: column {name} takes no unit")
            columns.append((name, 1.0))
            continue
        if name not in _VALUE_COLUMNS + _STD_COLUMNS:
            raise PodTableError(
                f"{path}, line {line}: unknown column '{name}' (known: label, pod, "
                f"{', '.join(_VALUE_COLUMNS + _STD_COLUMNS)})"
            )
        if unit is None:
            example = {c: u for c, u, _ in _WRITE}[name]
            raise PodTableError(f"{path}, line {line}: column {name} needs a unit in brackets, "
                                f"for example '{name} [{example}]'")
        try:
            columns.append((name, _factor(name, unit)))
        except UnitError as err:
            raise PodTableError(f"{path}, line {line}: {err}") from err
    names = [name for name, _ in columns]
    for name in names:
        if names.count(name) > 1:
            raise PodTableError(f"{path}, line {line}: column {name} appears twice")
    missing = [name for name in _REQUIRED if name not in names]
    if missing:
        raise PodTableError(f"{path}, line {line}: missing column(s) {', '.join(missing)}")
    return columns


def read_podtable_csv(
    path: str | Path, *, interpolation: Interpolation = "compliance"
) -> PodTable:
    """Read a pod table CSV (format in the module docstring) into SI units.

    Parameters
    ----------
    path : str or Path
        The CSV file.
    interpolation : {"compliance", "linear"}
        Interpolation of the returned :class:`~modalid.podtable.PodTable`.

    Returns
    -------
    PodTable
        Rows sorted by pod length; ``provenance`` holds the path, its SHA-256 and the comment
        lines.

    Raises
    ------
    InputFileError
        The file is missing or not UTF-8 text.
    PodTableError
        A header or row is unusable; the message names the file and line.

    Examples
    --------
    >>> from modalid_datasets import dataset_path
    >>> table = read_podtable_csv(dataset_path("paper_table1.csv"))
    >>> table.pod_length.tolist(), table.labels
    ([0.7602, 0.86455, 0.9689], ('closed', 'semi-open', 'open'))
    """
    file, rows, comments = _read_rows(path)
    if "pod" in rows[0]:
        raise PodTableError(f"{file}: has a pod column, so it holds per-pod tables: read it as "
                            "per-pod tables (read_pod_tables_csv, --pod-tables)")
    provenance = {"path": str(file), "sha256": sha256_of(file), "comments": comments}
    try:
        return PodTable.from_rows(rows, interpolation=interpolation, provenance=provenance)
    except PodTableError as err:
        raise PodTableError(f"{file}: {err}") from err


def read_pod_tables_csv(
    path: str | Path, *, interpolation: Interpolation = "compliance"
) -> dict[int, PodTable]:
    """Read a per-pod table CSV (a ``pod`` column, module docstring): pod number -> table.

    Raises
    ------
    InputFileError, PodTableError
        As :func:`read_podtable_csv`; also a file without a ``pod`` column.
    """
    file, rows, comments = _read_rows(path)
    if "pod" not in rows[0]:
        raise PodTableError(f"{file}: no pod column, so one table for every pod: read it with "
                            "read_podtable_csv (--pods)")
    provenance = {"path": str(file), "sha256": sha256_of(file), "comments": comments}
    tables = {}
    for pod in sorted({row["pod"] for row in rows}):
        try:
            tables[pod] = PodTable.from_rows(
                [{k: v for k, v in row.items() if k != "pod"}
                 for row in rows if row["pod"] == pod],
                interpolation=interpolation, provenance={**provenance, "pod": pod})
        except PodTableError as err:
            raise PodTableError(f"{file}: pod {pod}: {err}") from err
    return tables


def _read_rows(path: str | Path) -> tuple[Path, list[dict[str, Any]], list[str]]:
    """The file, its data rows in SI units and its comment lines."""
    file = require_file(path)
    comments: list[str] = []
    columns: list[tuple[str, float]] | None = None
    rows: list[dict[str, Any]] = []
    last: dict[int | None, tuple[dict[str, Any], int]] = {}  # pod -> its last row and line
    for number, fields in _numbered_rows(file):
        if fields[0].lstrip().startswith("#"):
            comments.append(",".join(fields).lstrip()[1:].strip())
            continue
        if columns is None:
            columns = _parse_header(fields, file, number)
            continue
        if len(fields) != len(columns):
            raise PodTableError(
                f"{file}, line {number}: {len(fields)} fields, the header has {len(columns)}"
            )
        row = _parse_row(columns, fields, file, number)
        if row.get("pod") in last:
            before, line = last[row.get("pod")]
            if row["pod_length"] < before["pod_length"]:
                warnings.warn(
                    f"{file}, line {number}: pod length {row['pod_length'] * 1e3:g} mm is "
                    f"below {before['pod_length'] * 1e3:g} mm of line {line}: rows sorted by "
                    "pod length (check the row for a unit slip)", PodTableOrderWarning,
                    stacklevel=3)
        last[row.get("pod")] = (row, number)
        rows.append(row)
    if columns is None:
        raise PodTableError(f"{file}: no header line")
    if not rows:
        raise PodTableError(f"{file}: no data rows")
    return file, rows, comments


# value columns that must be > 0, and those that must be >= 0
_POSITIVE = ("pod_length", "k_t", "f_n")
_NON_NEGATIVE = ("c_t", "zeta", *_STD_COLUMNS)


def _parse_row(
    columns: list[tuple[str, float]], fields: list[str], file: Path, number: int
) -> dict[str, Any]:
    """One data row in SI units; PodTableError naming the line for a bad value."""
    row: dict[str, Any] = {}
    for (name, factor), raw in zip(columns, fields, strict=True):
        value = raw.strip()
        if name == "label":
            row["label"] = value
            continue
        if name == "pod":
            if not value.isdigit() or int(value) < 1:
                raise PodTableError(f"{file}, line {number}: pod must be an integer >= 1, "
                                    f"got {value!r}")
            row["pod"] = int(value)
            continue
        if not value:
            raise PodTableError(f"{file}, line {number}: empty value in column {name}")
        try:
            row[name] = _to_si(value, factor)
        except (DecimalException, ValueError) as err:
            raise PodTableError(
                f"{file}, line {number}: {value!r} in column {name} is not a number"
            ) from err
        if not np.isfinite(row[name]):
            raise PodTableError(f"{file}, line {number}: {name} is {value}")
        if name in _POSITIVE and row[name] <= 0:
            raise PodTableError(f"{file}, line {number}: {name} must be > 0, got {value}")
        if name in _NON_NEGATIVE and row[name] < 0:
            raise PodTableError(f"{file}, line {number}: {name} must be >= 0, got {value}")
        if name == "zeta" and row[name] >= 1:  # a pod mode is underdamped; 3.7 is a % slip
            raise PodTableError(f"{file}, line {number}: zeta must be a damping ratio < 1, "
                                f"got {value} (a percentage needs the column unit [%])")
    if "zeta" in row and (row["zeta"] == 0) != (row["c_t"] == 0):
        # c_t = 2 zeta k_t / omega_n: an undamped mode has no damping, and only it
        raise PodTableError(f"{file}, line {number}: zeta {row['zeta']:g} and c_t "
                            f"{row['c_t']:g} N s/m contradict each other (c_t = 2 zeta k_t / "
                            "omega_n: one is 0 only when the other is)")
    return row


def _numbered_rows(file: Path) -> list[tuple[int, list[str]]]:
    """(line number, fields) of the non-blank lines of a CSV file (UTF-8, optional BOM)."""
    out = []
    data = file.read_bytes()
    require_line_end(file, data[-4096:])
    for number, raw in enumerate(data.splitlines(), start=1):
        try:
            line = (raw.removeprefix(b"\xef\xbb\xbf") if number == 1 else raw).decode("utf-8")
        except UnicodeDecodeError as err:
            raise InputFileError(file, f"byte 0x{raw[err.start]:02x} at column {err.start + 1} "
                                 "is not UTF-8 text (save the file as UTF-8)",
                                 f"line {number}") from err
        if not line.strip():
            continue
        control = CONTROL_CHARACTERS.search(line)
        if control:
            raise InputFileError(file, f"control character {control.group()!r} at column "
                                 f"{control.start() + 1}", f"line {number}")
        out.append((number, next(csv.reader([line]))))
    return out


def write_podtable_csv(
    table: PodTable, path: str | Path, *, inputs: tuple[str | Path, ...] = ()
) -> Path:
    """Write ``table`` as CSV (mm, Hz, N/m, N s/m) that :func:`read_podtable_csv` reads back.

    Values are written in the column's unit, rounded to 12 significant digits and without
    exponent (as the platform report's tables): binary noise of a unit
    conversion (``760.2000000000001`` mm) is not written, every measured digit is. A value
    with at most 12 significant digits in its column's unit reads back bit for bit, and a
    table read from this file is written again byte for byte. The table's source file, if
    any, and ``inputs`` are never overwritten.
    """
    present = [(name, unit, factor) for name, unit, factor in _WRITE
               if getattr(table, name) is not None]
    buffer = io.StringIO()
    source = table.provenance.get("path") if table.provenance else None
    buffer.write(f"# {_WRITTEN_BY}\n")
    for comment in table.provenance.get("comments", ()) if table.provenance else ():
        if comment != _WRITTEN_BY:
            buffer.write(f"# {comment}\n")
    writer = csv.writer(buffer, lineterminator="\n")
    header = (["label"] if table.labels else []) + [f"{name} [{unit}]"
                                                    for name, unit, _ in present]
    writer.writerow(header)
    for i in range(table.n_rows):
        row = [table.labels[i]] if table.labels else []
        row += [_from_si(getattr(table, name)[i], factor) for name, _, factor in present]
        writer.writerow(row)
    protected = tuple(inputs) + ((source,) if source else ())
    return atomic_write_text(path, buffer.getvalue(), inputs=protected)
