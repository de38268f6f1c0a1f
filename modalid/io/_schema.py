"""Declared schemas of the sidecar files (``run.csv.json``, ``run.npy.toml``, ...).

A sidecar is a JSON object or TOML table. Each kind of sidecar declares its keys here, each
key with the types it accepts, whether it is required, and a check of its value (range,
allowed values). :func:`check_table` validates a parsed sidecar against its schema and raises
:class:`~modalid.errors.InputFileError` naming the file and the key path
(``key 'channels.acc.node'``): a wrong type, a value out of range, a missing required key, or
an unknown key (with the list of known ones). ``bool`` is never accepted where a number is
expected (``channels = true`` is refused, not read as 1).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from modalid.errors import InputFileError
from modalid.io._common import CONTROL_CHARACTERS, DIRECTION_CODES
from modalid.units import Quantity

Check = Callable[[Any], str | None]  # returns what is wrong with a value, or None


@dataclass(frozen=True)
class Key:
    """One key of a sidecar table.

    Parameters
    ----------
    kinds : tuple of str
        Accepted kinds: ``"text"``, ``"number"`` (int or float, never bool), ``"integer"``,
        ``"table"`` (a JSON object / TOML table), ``"list"``, ``"scalar"`` (text, number or
        bool).
    required : bool
        Whether the key must be present.
    check : callable, optional
        Further check of the value; returns a message or None.
    """

    kinds: tuple[str, ...]
    required: bool = False
    check: Check | None = None


def _kind_ok(value: Any, kind: str) -> bool:
    if kind == "text":
        return isinstance(value, str)
    if kind == "number":
        return isinstance(value, int | float) and not isinstance(value, bool)
    if kind == "integer":
        return isinstance(value, int) and not isinstance(value, bool)
    if kind == "table":
        return isinstance(value, Mapping)
    if kind == "list":
        return isinstance(value, list)
    if kind == "scalar":
        return isinstance(value, str | int | float | bool)
    raise AssertionError(kind)


def _type_name(value: Any) -> str:
    return {bool: "a boolean", int: "an integer", float: "a number", str: "text",
            list: "a list", dict: "a table"}.get(type(value), type(value).__name__)


def check_table(
    table: Mapping[str, Any], schema: Mapping[str, Key], path: Path, prefix: str = ""
) -> None:
    """Validate ``table`` against ``schema``; InputFileError naming ``path`` and the key.

    Parameters
    ----------
    table : Mapping
        The parsed sidecar (or one of its sub-tables).
    schema : Mapping of str to Key
        The keys it may hold.
    path : Path
        The sidecar file, for messages.
    prefix : str
        Key path of ``table`` inside the sidecar (``"channels.acc."``), for messages.
    """
    unknown = [key for key in table if key not in schema]
    if unknown:
        raise InputFileError(path, f"unknown key(s) {', '.join(repr(k) for k in unknown)} "
                             f"(known: {', '.join(schema)})", f"key '{prefix}{unknown[0]}'")
    for key, spec in schema.items():
        where = f"key '{prefix}{key}'"
        if key not in table:
            if spec.required:
                raise InputFileError(path, "missing (required)", where)
            continue
        value = table[key]
        if not any(_kind_ok(value, kind) for kind in spec.kinds):
            raise InputFileError(path, f"must be {' or '.join(spec.kinds)}, not "
                                 f"{_type_name(value)} ({value!r})", where)
        control = CONTROL_CHARACTERS.search(value) if isinstance(value, str) else None
        if control:
            raise InputFileError(path, f"control character {control.group()!r} in {value!r}",
                                 where)
        problem = spec.check(value) if spec.check is not None else None
        if problem:
            raise InputFileError(path, problem, where)


def positive(value: Any) -> str | None:
    """A number must be finite and > 0 (text is checked where it is parsed)."""
    if isinstance(value, str):
        return None if value.strip() else "is empty"
    return None if math.isfinite(value) and value > 0 else f"must be > 0 and finite, got {value!r}"


def one_of(*allowed: str) -> Check:
    """The value must be one of ``allowed`` (case-insensitive)."""

    def check(value: Any) -> str | None:
        if str(value).strip().lower() in allowed:
            return None
        return f"'{value}' is not one of {', '.join(allowed)}"

    return check


def non_empty(value: Any) -> str | None:
    """Text or a list must not be empty."""
    return None if (value.strip() if isinstance(value, str) else value) else "is empty"


def direction(value: Any) -> str | None:
    """A measurement direction label: ``+X`` ... ``-RZ`` (the sign may be left out)."""
    if canonical_direction(value) is not None:
        return None
    return f"direction '{value}' is not one of {', '.join(DIRECTION_CODES)}"


def canonical_direction(value: Any) -> str | None:
    """The label ``+X`` ... ``-RZ`` that ``value`` stands for (``z`` -> ``+Z``); None if none."""
    label = str(value).strip().upper()
    for candidate in (label, "+" + label):
        if candidate in DIRECTION_CODES:
            return candidate
    return None


def node(value: Any) -> str | None:
    """A node number is an integer >= 0."""
    return None if value >= 0 else f"node must be >= 0, got {value}"


QUANTITIES = tuple(q.value for q in Quantity)

# one channel of a CSV sidecar ([channels.<name>]) and of an .npy sidecar ([[channels]])
CSV_CHANNEL = {
    "quantity": Key(("text",), check=one_of(*QUANTITIES)),
    "unit": Key(("text",), check=non_empty),
    "sensitivity": Key(("text",), check=non_empty),
    "node": Key(("integer",), check=node),
    "direction": Key(("text",), check=direction),
}
NPY_CHANNEL = {
    "name": Key(("text",), required=True, check=non_empty),
    "unit": Key(("text",), required=True, check=non_empty),
    **{key: spec for key, spec in CSV_CHANNEL.items() if key != "unit"},
}
CSV_SIDECAR = {
    "fs": Key(("number", "text"), check=positive),
    "pod_length": Key(("number", "text"), check=positive),
    "channels": Key(("table",)),
    "metadata": Key(("table",)),
}
NPY_SIDECAR = {
    "fs": Key(("number", "text"), required=True, check=positive),
    "layout": Key(("text",), check=one_of("channels_first", "samples_first")),
    "pod_length": Key(("number", "text"), check=positive),
    "channels": Key(("list",), required=True, check=non_empty),
    "metadata": Key(("table",)),
}


def check_metadata(metadata: Mapping[str, Any], path: Path) -> None:
    """Metadata values must be scalars (text, number, boolean): a one-line entry each."""
    for key, value in metadata.items():
        if not _kind_ok(value, "scalar"):
            raise InputFileError(path, f"must be text, a number or a boolean, not "
                                 f"{_type_name(value)}", f"key 'metadata.{key}'")


def check_csv_sidecar(side: Mapping[str, Any], path: Path) -> None:
    """Validate a CSV record sidecar: top level, every ``channels.<name>`` and metadata."""
    check_table(side, CSV_SIDECAR, path)
    for name, spec in side.get("channels", {}).items():
        if not isinstance(spec, Mapping):
            raise InputFileError(path, f"must be a table, not {_type_name(spec)}",
                                 f"key 'channels.{name}'")
        check_table(spec, CSV_CHANNEL, path, f"channels.{name}.")
    check_metadata(side.get("metadata", {}), path)


def check_npy_sidecar(side: Mapping[str, Any], path: Path) -> None:
    """Validate an ``.npy`` sidecar: top level, every ``channels[i]`` and metadata."""
    check_table(side, NPY_SIDECAR, path)
    for index, spec in enumerate(side["channels"]):
        if not isinstance(spec, Mapping):
            raise InputFileError(path, f"must be a table, not {_type_name(spec)}",
                                 f"key 'channels[{index}]'")
        check_table(spec, NPY_CHANNEL, path, f"channels[{index}].")
    check_metadata(side.get("metadata", {}), path)
