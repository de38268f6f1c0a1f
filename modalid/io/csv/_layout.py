"""CSV header block and record layout: channel names, units, sensitivities and rate."""

from __future__ import annotations

import csv as _csv
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from modalid.errors import ChannelError, InputFileError, UnitError
from modalid.io._common import (
    CONTROL_CHARACTERS,
    load_sidecar,
    parse_frequency,
    parse_tokens,
    parse_value,
    resolve_voltage,
    sidecar_of,
)
from modalid.io._schema import canonical_direction, check_csv_sidecar, direction
from modalid.records import Channel
from modalid.units import Quantity, parse_unit

_SPECIAL = re.compile(r"^(channel|output|input)\s+(.+?)\s*:\s*(.*)$", re.IGNORECASE)
ENTRY = re.compile(r"^([A-Za-z_][\w .-]*?)\s*:\s*(.*)$")
_COLUMN = re.compile(r"^\s*(.*?)\s*(?:\[([^\]]*)\])?\s*$")
TIME_NAMES = ("time", "t")
_TIME_UNITS = {None: 1.0, "": 1.0, "s": 1.0, "ms": 1e-3}
_PAIR = re.compile(r"[A-Za-z_]\w*\s*=.*")
_CHANNEL_KEYS = {"quantity", "unit", "sensitivity", "node", "direction"}
_RECORD_KEYS = ("fs", "pod_length")
FRF_KEYS = ("quantity", "estimator", "n_averages", "window_decay_rate")
RESERVED = {*_RECORD_KEYS, *FRF_KEYS}


@dataclass
class Header:
    path: Path
    entries: dict[str, str] = field(default_factory=dict)  # lower-case known keys + metadata
    metadata: dict[str, str] = field(default_factory=dict)
    specs: dict[str, dict[str, dict[str, str]]] = field(
        default_factory=lambda: {"channel": {}, "output": {}, "input": {}}
    )
    column_line: int = 0  # 1-based line of the column row
    columns: list[str] = field(default_factory=list)
    lines: dict[str, str | int] = field(default_factory=dict)  # where each entry was given

    def where(self, key: str) -> str | None:
        """``"line 3"`` for a header entry, ``"key 'fs' of run.csv.json"`` for a sidecar one."""
        found = self.lines.get(key)
        if found is None:
            return None
        return f"line {found}" if isinstance(found, int) else found

    @property
    def first_line(self) -> int:
        """1-based file line of the first data row."""
        return self.column_line + 1


def decode_line(raw: bytes, path: Path, number: int) -> str:
    """Line ``number`` of ``path`` as text; InputFileError naming line and column if not UTF-8.

    Control characters (other than tab and the line end) are refused too: they have no
    place in a header, a column name or a number, and would break the one-line messages.
    """
    try:
        line = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise InputFileError(
            path, f"byte 0x{raw[err.start]:02x} at column {err.start + 1} is not UTF-8 text "
            "(save the file as UTF-8)", f"line {number}",
        ) from err
    control = CONTROL_CHARACTERS.search(line.rstrip("\r\n"))
    if control:
        raise InputFileError(path, f"control character {control.group()!r} at column "
                             f"{control.start() + 1}", f"line {number}")
    return line


def read_header(path: Path) -> Header:
    header = Header(path)
    blank = True
    with open(path, "rb") as handle:
        for number, raw in enumerate(handle, start=1):
            line = decode_line(raw.removeprefix(b"\xef\xbb\xbf") if number == 1 else raw,
                               path, number)
            text = line.strip()
            if not text:
                continue
            blank = False
            if not text.startswith("#"):
                header.column_line = number
                header.columns = next(_csv.reader([line.rstrip("\r\n")]))
                return header
            body = text[1:].strip()
            special = _SPECIAL.match(body)
            if special:
                kind, name, spec = special.group(1).lower(), special.group(2), special.group(3)
                if name in header.specs[kind]:
                    raise ChannelError(name, f"{kind} declared twice (line {number})", path)
                _check_pairs(spec, kind, name, path, number)
                header.specs[kind][name] = parse_tokens(spec)
                header.lines[f"{kind} {name}"] = number
                continue
            entry = ENTRY.match(body)
            if entry:
                key, value = entry.group(1).strip(), entry.group(2).strip()
                target = header.entries if key.lower() in RESERVED else header.metadata
                key = key.lower() if key.lower() in RESERVED else key
                if key in target:
                    raise InputFileError(path, f"header key '{key}' given twice", f"line {number}")
                target[key] = value
                header.lines[key] = number
    if blank:
        raise InputFileError(path, "empty file (no header block, no column row)")
    raise InputFileError(path, "no column row after the header block")


def _check_pairs(spec: str, kind: str, name: str, path: Path, number: int) -> None:
    """InputFileError naming the line when a channel line's value is not all ``key=value``.

    ``# channel acc: 100 mV/g`` or ``# channel acc: nan`` would otherwise declare nothing and
    the sensitivity, node or direction meant there would be lost without a word. An empty
    value (``# input force:``) declares the channel without properties.
    """
    bad = next((piece.strip() for piece in spec.split(";")
                if piece.strip() and not _PAIR.fullmatch(piece.strip())), None)
    if bad is not None:
        raise InputFileError(path, f"{kind} '{name}': '{bad}' is not a key=value pair "
                             "(write key=value; key=value ...)", f"line {number}")


def refuse_keys(header: Header, keys: tuple[str, ...], other: str, this: str) -> None:
    """InputFileError naming the line of a header key of the other file kind (not ignored)."""
    for key in keys:
        if key in header.entries:
            raise InputFileError(header.path, f"header key '{key}' belongs in {other}, not in "
                                 f"{this}", header.where(key))


def _merge_sidecar(header: Header) -> None:
    side_path = sidecar_of(header.path)
    if side_path is None:
        return
    side = load_sidecar(side_path)
    check_csv_sidecar(side, side_path)

    def conflict(what: str) -> InputFileError:
        return InputFileError(side_path, f"{what} is given both here and in {header.path.name}")

    for key in ("fs", "pod_length"):
        if key in side:
            if key in header.entries:
                raise conflict(key)
            header.entries[key] = str(side[key])
            header.lines[key] = f"key '{key}' of {side_path}"
    for key, value in side.get("metadata", {}).items():
        if key in header.metadata:
            raise conflict(f"metadata '{key}'")
        header.metadata[key] = str(value)
    for name, spec in side.get("channels", {}).items():
        target = header.specs["channel"].setdefault(name, {})
        header.lines.setdefault(f"channel {name}", f"key 'channels.{name}' of {side_path}")
        for key, value in spec.items():
            if key.lower() in target:
                raise conflict(f"{key} of channel '{name}'")
            target[key.lower()] = str(value)


def split_column(raw: str) -> tuple[str, str | None]:
    match = _COLUMN.match(raw)
    assert match is not None  # the pattern matches any string
    return match.group(1), match.group(2)


@dataclass(frozen=True)
class Layout:
    path: Path
    first_line: int
    n_columns: int
    column_names: tuple[str, ...]  # name of every table column (channel name or "time")
    channels: tuple[Channel, ...]
    channel_columns: tuple[int, ...]
    factors: NDArray[np.float64]  # stored value * factor = SI, per channel
    time_column: int | None
    time_factor: float
    fs: float | None
    pod_length: float | None
    metadata: Mapping[str, str]

    def channel_names(self) -> tuple[str, ...]:
        """Names of the channel columns, in column order."""
        return tuple(channel.name for channel in self.channels)


def _parse_channel(
    name: str,
    column_unit: str | None,
    spec: Mapping[str, str],
    sensitivity: str | None,
    path: Path,
    where: str | None = None,
) -> tuple[Channel, float]:
    unknown = set(spec) - _CHANNEL_KEYS
    if unknown:
        raise InputFileError(path, f"channel '{name}': unknown keys {sorted(unknown)} "
                             f"(known: {sorted(_CHANNEL_KEYS)})", where)
    spec_unit = spec.get("unit") or None
    unit = column_unit or spec_unit
    if not unit:
        raise UnitError("", f"{path}: channel '{name}' has no unit (write '{name} [unit]' or "
                        "unit= in the header)")
    try:
        quantity, factor = parse_unit(unit)
        if column_unit and spec_unit and parse_unit(spec_unit) != (quantity, factor):
            raise UnitError(spec_unit, f"the column says '{column_unit}', the header "
                            f"'{spec_unit}'")
    except UnitError as err:
        raise UnitError(err.unit, f"{path}: channel '{name}': {err}") from err
    quantity, factor, applied = resolve_voltage(
        name, quantity, factor, sensitivity or spec.get("sensitivity"), path
    )
    declared = spec.get("quantity")
    if declared:
        try:
            wanted = Quantity(declared.strip().lower())
        except ValueError as err:
            known = ", ".join(q.value for q in Quantity)
            raise UnitError(declared, f"{path}: channel '{name}': unknown quantity "
                            f"'{declared}' (known: {known})") from err
        if wanted is not quantity:
            if quantity is Quantity.VOLTAGE:
                raise ChannelError(name, f"holds volts; give sensitivity=<value> mV/<unit> "
                                   f"to convert it to {wanted.value}", path)
            raise UnitError(unit, f"{path}: channel '{name}': unit '{unit}' measures "
                            f"{quantity.value}, the header says {wanted.value}")
    node, label = channel_place(name, spec, path, where)
    channel = Channel(name, quantity, sensitivity=applied, node=node, direction=label)
    return channel, factor


def channel_place(
    name: str, spec: Mapping[str, str], path: Path, where: str | None
) -> tuple[int | None, str | None]:
    """Node (an integer >= 0) and direction (``+X`` ... ``-RZ``) of ``node=`` / ``direction=``."""
    text = spec.get("node") or ""
    try:
        node = int(text) if text else None
    except ValueError as err:
        raise InputFileError(path, f"channel '{name}': node '{text}' is not an integer",
                             where) from err
    if node is not None and node < 0:
        raise InputFileError(path, f"channel '{name}': node must be >= 0, got {node}", where)
    label = spec.get("direction") or None
    problem = None if label is None else direction(label)
    if problem:
        raise InputFileError(path, f"channel '{name}': {problem}", where)
    return node, None if label is None else canonical_direction(label)


def read_layout(path: Path, sensitivities: Mapping[str, str] | None) -> Layout:
    header = read_header(path)
    refuse_keys(header, FRF_KEYS, "a CSV FRF", "a record")
    _merge_sidecar(header)
    names: list[str] = []
    time_column: int | None = None
    time_unit: str | None = None
    seen: dict[str, int] = {}
    for index, raw in enumerate(header.columns):
        name, unit = split_column(raw)
        if not name:
            raise InputFileError(path, f"column {index + 1} has no name",
                                 f"line {header.column_line}")
        if name.lower() in TIME_NAMES:
            if time_column is not None:
                raise InputFileError(path, "two time columns", f"line {header.column_line}")
            time_column, time_unit = index, unit
        elif name in seen:
            raise ChannelError(name, f"duplicated column (columns {seen[name] + 1} and "
                               f"{index + 1}, line {header.column_line})", path)
        else:
            seen[name] = index
        names.append(name)
    specs = header.specs["channel"]
    for name in specs:
        if name not in seen:
            raise ChannelError(name, "declared in the header but the file has no such column "
                               f"(columns: {', '.join(seen)})", path)
    sensitivities = dict(sensitivities or {})
    for name in sensitivities:
        if name not in seen:
            raise ChannelError(name, f"sensitivity given for a channel not in the file "
                               f"(channels: {', '.join(seen)})", path)
    if not seen:
        raise InputFileError(path, "no channel columns", f"line {header.column_line}")
    channels, factors = [], []
    for name, index in seen.items():
        channel, factor = _parse_channel(
            name, split_column(header.columns[index])[1], specs.get(name, {}),
            sensitivities.get(name), path, header.where(f"channel {name}"),
        )
        channels.append(channel)
        factors.append(factor)
    key = None if time_unit is None else time_unit.strip().lower()
    if key not in _TIME_UNITS:
        raise UnitError(str(time_unit), f"{path}: unknown time unit '{time_unit}' (use s or ms)")
    fs = header_number(header, "fs", parse_frequency)
    pod_length = header_number(
        header, "pod_length",
        lambda text: parse_value(text, Quantity.DISPLACEMENT, default_unit="m"),
    )
    return Layout(
        path=path,
        first_line=header.first_line,
        n_columns=len(names),
        column_names=tuple(names),
        channels=tuple(channels),
        channel_columns=tuple(seen.values()),
        factors=np.asarray(factors, dtype=np.float64),
        time_column=time_column,
        time_factor=_TIME_UNITS[key],
        fs=fs,
        pod_length=pod_length,
        metadata=dict(header.metadata),
    )




def header_number(
    header: Header, key: str, parse: Callable[[str], float]
) -> float | None:
    """Value of header entry ``key`` parsed by ``parse``, finite and > 0; None when absent.

    Raises InputFileError / UnitError naming the file and the line (or sidecar key).
    """
    if key not in header.entries:
        return None
    text = header.entries[key]
    where = header.where(key)
    try:
        value = parse(text)
    except UnitError as err:
        raise UnitError(err.unit, f"{header.path} ({where}): {key}: {err}") from err
    except ValueError as err:
        raise InputFileError(header.path, f"bad {key}: {err}", where) from err
    if not np.isfinite(value) or value <= 0:
        raise InputFileError(header.path, f"{key} must be > 0 and finite, got '{text}'", where)
    return value


def check_writable_name(name: str, path: Path) -> None:
    """Refuse a channel name that a CSV column row cannot carry (``ChannelError``)."""
    if any(c in name for c in ":[]\r\n") or name.strip().lower() in TIME_NAMES:
        raise ChannelError(name, "cannot be written as a CSV column name (no ':', '[', ']', "
                           "line breaks, and not 'time' / 't')", path)
