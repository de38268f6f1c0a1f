"""UFF 58 header fields to quantities, units, channel names and tokens."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from modalid.errors import InputFileError, UnitError
from modalid.io._common import (
    DIRECTIONS,
    parse_tokens,
    parse_value,
)
from modalid.io.uff._codes import (
    ABSCISSA_TIME,
    FUNCTION_NAMES,
    SPEC_EXPONENTS,
    SPEC_QUANTITY,
    TIME_FUNCTION,
)
from modalid.io.uff._load import READ_TYPES, UnitFactors
from modalid.units import Quantity, parse_unit


def unread_sets(sets: Sequence[Mapping[str, Any]]) -> list[tuple[int, str]]:
    """(index, reason) of every set of a dataset type this package does not read."""
    return [
        (index, f"dataset {content['type']}: not read (modalid reads datasets "
                f"{', '.join(str(t) for t in READ_TYPES)})")
        for index, content in enumerate(sets) if content["type"] not in READ_TYPES
    ]


def refuse_skipped(skipped: Sequence[tuple[int, str]], path: Path) -> None:
    """The error of ``strict=True``: InputFileError naming the first skipped set."""
    if skipped:
        index, reason = skipped[0]
        more = f" (and {len(skipped) - 1} more)" if len(skipped) > 1 else ""
        raise InputFileError(path, f"{reason}; skipped sets are refused with strict=True{more}",
                             f"set {index}")


def positive_token(
    tokens: Mapping[str, str], key: str, parse: Callable[[str], float], path: Path, where: str
) -> float | None:
    """Token ``key`` parsed by ``parse``: finite and > 0; None when absent."""
    if key not in tokens:
        return None
    try:
        value = parse(tokens[key])
    except (ValueError, UnitError) as err:
        raise InputFileError(path, f"bad {key} token: {err}", where) from err
    if not np.isfinite(value) or value <= 0:
        raise InputFileError(path, f"{key} token '{tokens[key]}' must be > 0 and finite", where)
    return value


def label_text(value: object) -> str | None:
    text = str(value or "").strip()
    return None if not text or text.upper() == "NONE" else text


def id_tokens(content: Mapping[str, Any]) -> dict[str, str]:
    tokens: dict[str, str] = {}
    for key in ("id2", "id3", "id4", "id5"):
        tokens.update(parse_tokens(str(content.get(key, ""))))
    return tokens


def unit_factors(sets: Sequence[Mapping[str, Any]], path: Path) -> UnitFactors:
    try:
        found = {
            (float(s["length"]), float(s["force"])) for s in sets if s["type"] == 164
        }
    except (KeyError, TypeError, ValueError) as err:
        raise InputFileError(path, f"dataset 164 without usable length / force factors: "
                             f"{err!r}") from err
    if len(found) > 1:
        raise InputFileError(path, f"datasets 164 disagree on the unit factors: {sorted(found)}")
    if not found:
        return UnitFactors()
    length, force = found.pop()
    if not (np.isfinite(length) and np.isfinite(force)) or length <= 0 or force <= 0:
        raise InputFileError(path, f"dataset 164 has unusable factors {length}, {force}")
    return UnitFactors(length, force)


def direction_of(code: object) -> str | None:
    return DIRECTIONS.get(int(code or 0))


def dof_name(node: object, code: object) -> str:
    return f"{int(node or 0)}{direction_of(code) or ''}"


def _spec_quantity(spec: int, rotational: bool) -> Quantity | None:
    pair = SPEC_QUANTITY.get(spec)
    return None if pair is None else pair[int(rotational)]


def unit_of(
    label: str | None,
    spec: int,
    rotational: bool,
    units: UnitFactors,
    where: str,
) -> tuple[Quantity, float]:
    """Quantity and factor to SI of one axis, from its units label or its specific type."""
    expected = _spec_quantity(spec, rotational)
    if label is not None:
        try:
            quantity, factor = parse_unit(label)
        except UnitError as err:
            raise UnitError(label, f"{where}: {err}") from err
        allowed = (*SPEC_QUANTITY.get(spec, ()), Quantity.VOLTAGE)  # scalar DOFs: either
        if expected is not None and quantity not in allowed:
            raise UnitError(
                label,
                f"{where}: unit '{label}' measures {quantity.value} but the specific data "
                f"type {spec} says {expected.value}",
                expected=expected.value,
            )
        return quantity, factor
    if expected is None:
        raise UnitError(
            "", f"{where}: no units label and specific data type {spec} is not a motion or force"
        )
    length_exp, force_exp = SPEC_EXPONENTS[spec][int(rotational)]
    return expected, 1.0 / (units.length**length_exp * units.force**force_exp)


def agreeing_value(values: Mapping[str, float], what: str, path: Path) -> float | None:
    """The one value all places agree on (rtol 1e-9), None when there is none."""
    if not values:
        return None
    items = list(values.items())
    first = items[0][1]
    for where, value in items[1:]:
        if not np.isclose(value, first, rtol=1e-9, atol=0.0):
            raise InputFileError(
                path, f"{what} disagrees: {first:g} in {items[0][0]}, {value:g} in {where}"
            )
    return first


def pod_length_of(
    sets: Sequence[tuple[int, Mapping[str, Any]]], all_sets: Sequence[Mapping[str, Any]],
    path: Path,
) -> float | None:
    found: dict[str, float] = {}
    places = [(f"set {i}", id_tokens(s)) for i, s in sets]
    places += [
        (f"set {i}", parse_tokens(str(s.get("description", ""))))
        for i, s in enumerate(all_sets) if s["type"] == 151
    ]
    for where, tokens in places:
        value = positive_token(
            tokens, "pod_length", lambda text: parse_value(text, Quantity.DISPLACEMENT), path,
            where,
        )
        if value is not None:
            found[where] = value
    return agreeing_value(found, "pod_length", path)


def function_type(content: Mapping[str, Any]) -> int:
    return int(content.get("func_type", 0))


def is_time(content: Mapping[str, Any]) -> bool:
    func = function_type(content)
    return func == TIME_FUNCTION or (
        func == 0 and int(content.get("abscissa_spec_data_type", 0)) == ABSCISSA_TIME
    )


def describe_set(index: int, content: Mapping[str, Any]) -> str:
    return f"set {index}: {function_kind(content)}"


def function_kind(content: Mapping[str, Any]) -> str:
    func = function_type(content)
    return f"{FUNCTION_NAMES.get(func, 'function')} (function type {func})"


def even_axis(content: Mapping[str, Any], where: str, path: Path) -> tuple[float, float]:
    """(start, increment > 0) of an evenly spaced abscissa; uneven but uniform axes accepted."""
    if int(content.get("abscissa_spacing", 1)) == 1:
        start, step = float(content["abscissa_min"]), float(content["abscissa_inc"])
        if step <= 0:
            raise InputFileError(path, f"abscissa increment {step:g} is not positive", where)
        return start, step
    x = np.asarray(content["x"], dtype=np.float64)
    if x.size < 2:
        raise InputFileError(path, "needs at least two abscissa values", where)
    if not np.all(np.isfinite(x)):
        raise InputFileError(path, "abscissa holds NaN / inf", where)
    step = (x[-1] - x[0]) / (x.size - 1)
    residual = np.max(np.abs(x - (x[0] + step * np.arange(x.size))))
    if step <= 0 or residual > max(0.05 * step, 5e-6 * np.max(np.abs(x))):
        raise InputFileError(path, "abscissa is not evenly spaced", where)
    return float(x[0]), float(step)


def channel_names(
    candidates: Sequence[str | None], fallbacks: Sequence[str], indices: Sequence[int]
) -> list[str]:
    """Candidates when all are set and distinct, else fallbacks made unique by set index."""
    if all(candidates) and len(set(candidates)) == len(candidates):
        return [str(c) for c in candidates]
    names = list(fallbacks)
    return [
        name if names.count(name) == 1 else f"{name}_set{index}"
        for name, index in zip(names, indices, strict=True)
    ]


