"""Helpers of the ``.npy`` readers (:mod:`modalid.io.npy`, :mod:`modalid.io.hits`,
:mod:`modalid.io.matlab`): sidecar channels and values, and the checked ``.npy`` header."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from tokenize import TokenError
from typing import Any

import numpy as np

from modalid.errors import InputFileError, UnitError
from modalid.io._common import resolve_voltage
from modalid.io._schema import canonical_direction
from modalid.records import Channel
from modalid.units import parse_unit


def sidecar_channel(
    index: int, spec: Mapping[str, Any], sensitivities: Mapping[str, str], path: Path
) -> tuple[Channel, float]:
    """Channel ``index`` of a sidecar already checked against its schema."""
    name = spec["name"]
    where = f"key 'channels[{index}]'"
    try:
        quantity, factor = parse_unit(spec["unit"])
    except UnitError as err:
        raise UnitError(err.unit, f"{path} ({where}): channel '{name}': {err}") from err
    sensitivity = sensitivities.get(name, spec.get("sensitivity"))
    quantity, factor, applied = resolve_voltage(name, quantity, factor, sensitivity, path)
    declared = spec.get("quantity")
    if declared is not None and declared.lower() != quantity.value:
        raise UnitError(spec["unit"], f"{path} ({where}): channel '{name}': unit "
                        f"'{spec['unit']}' gives {quantity.value}, 'quantity' says {declared}")
    label = spec.get("direction")
    channel = Channel(name, quantity, sensitivity=applied, node=spec.get("node"),
                      direction=None if label is None else canonical_direction(label))
    return channel, factor


def sidecar_value(
    side: Mapping[str, Any], key: str, parse: Callable[[str], float], path: Path
) -> float | None:
    """A positive finite number (or text with a unit) of the sidecar, parsed by ``parse``."""
    if key not in side:
        return None
    try:
        value = parse(str(side[key]))
    except UnitError as err:
        raise UnitError(err.unit, f"{path} (key '{key}'): {err}") from err
    except ValueError as err:
        raise InputFileError(path, f"bad value: {err}", f"key '{key}'") from err
    if not np.isfinite(value) or value <= 0:
        raise InputFileError(path, f"must be > 0 and finite, got {side[key]!r}", f"key '{key}'")
    return value


def npy_header(path: Path) -> tuple[tuple[int, ...], bool, np.dtype[Any]]:
    """Shape, Fortran order and dtype of an ``.npy`` file whose header is checked for sense.

    Raises InputFileError naming the file when the magic string or header is unreadable, the
    shape has a negative entry, or the data after the header is not exactly what the header
    announces (more bytes would be silently dropped by a memory map, fewer are truncation).
    """
    size = path.stat().st_size
    if size == 0:
        raise InputFileError(path, "empty file (not an .npy array)")
    try:
        with open(path, "rb") as handle:
            version = np.lib.format.read_magic(handle)
            reader = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                      else np.lib.format.read_array_header_2_0)
            shape, fortran, dtype = reader(handle)
            offset = handle.tell()
    except (ValueError, EOFError, OverflowError, SyntaxError, TypeError, TokenError) as err:
        raise InputFileError(path, f"not a readable .npy array: {type(err).__name__}: "
                             f"{err}") from err
    if any(n < 0 for n in shape):
        raise InputFileError(path, f"header shape {shape} has a negative length")
    if dtype.hasobject:
        raise InputFileError(path, f"samples must be real numbers, not {dtype}")
    expected = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
    if size - offset != expected:
        raise InputFileError(
            path, f"header shape {shape} of {dtype} needs {expected} data bytes, the file "
            f"holds {size - offset} (truncated, or samples the header does not announce)",
        )
    return shape, fortran, dtype
