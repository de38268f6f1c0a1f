"""Private helpers shared by the readers and writers of :mod:`modalid.io`.

Text conventions used by more than one format live here: ``key=value`` tokens, quantities
written with a unit (``"0.7602 m"``, ``"16384 Hz"``), sensor sensitivities (``"100 mV/g"``),
UFF direction codes, the snapping of a stored sampling interval to an integer rate, and the
finiteness check that names the channel and the first bad line.
"""

from __future__ import annotations

import json
import re
import tomllib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modalid.errors import ChannelError, InputFileError, UnitError
from modalid.records import Source
from modalid.units import Quantity, parse_unit, si_unit

_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)\s*=\s*([^;]*)")
_NUMBER_UNIT = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*$")
_FREQUENCY_UNITS = {"": 1.0, "hz": 1.0, "khz": 1e3}
# characters that break a line in messages or make no sense in a text table (tab is a blank)
CONTROL_CHARACTERS = re.compile(r"[\x00-\x08\x0b-\x1f\x7f\x85\u2028\u2029]")

# UFF direction codes (dataset 58 record 6) <-> Channel.direction labels
DIRECTIONS = {1: "+X", -1: "-X", 2: "+Y", -2: "-Y", 3: "+Z", -3: "-Z",
              4: "+RX", -4: "-RX", 5: "+RY", -5: "-RY", 6: "+RZ", -6: "-RZ"}
DIRECTION_CODES = {label: code for code, label in DIRECTIONS.items()}


def parse_tokens(text: str) -> dict[str, str]:
    """``key=value`` pairs separated by ``;`` in ``text`` (keys lower-cased)."""
    return {key.lower(): value.strip() for key, value in _TOKEN.findall(text)}


def format_tokens(tokens: Mapping[str, str]) -> str:
    """Inverse of :func:`parse_tokens`."""
    return "; ".join(f"{key}={value}" for key, value in tokens.items())


def split_number_unit(text: str) -> tuple[float, str]:
    """``"0.7602 m"`` -> ``(0.7602, "m")``; ValueError when there is no leading number."""
    match = _NUMBER_UNIT.match(str(text))
    if match is None:
        raise ValueError(f"'{text}' is not a number with an optional unit")
    return float(match.group(1)), match.group(2)


def parse_value(text: str, quantity: Quantity, *, default_unit: str | None = None) -> float:
    """SI value of a number written with a unit of ``quantity`` (``"760.2 mm"`` -> 0.7602).

    Raises
    ------
    ValueError
        If ``text`` holds no number.
    UnitError
        If the unit is unknown or measures another quantity; a bare number needs
        ``default_unit``.
    """
    value, unit = split_number_unit(text)
    if not unit:
        if default_unit is None:
            raise UnitError("", f"'{text}' has no unit (expected one of {quantity.value})")
        unit = default_unit
    _, factor = parse_unit(unit, expected=quantity)
    return value * factor


def parse_frequency(text: str) -> float:
    """Frequency in Hz from ``"16384"``, ``"16384 Hz"`` or ``"16.384 kHz"``."""
    value, unit = split_number_unit(text)
    key = unit.replace(" ", "").lower()
    if key not in _FREQUENCY_UNITS:
        raise UnitError(unit, f"unknown frequency unit '{unit}' in '{text}' (use Hz or kHz)")
    return value * _FREQUENCY_UNITS[key]


def parse_sensitivity(text: str) -> tuple[Quantity, float]:
    """Measured quantity and sensitivity [V per SI unit] of ``"100 mV/g"``.

    The text is a number, a voltage unit (V, mV), ``/`` and the unit of the measured
    quantity, which may be in parentheses: ``"2.25 mV/N"``, ``"0.0102 V/(m/s^2)"``.
    """
    value, unit = split_number_unit(text)
    numerator, sep, denominator = unit.partition("/")
    if not sep:
        raise UnitError(unit, f"sensitivity '{text}' must read like '100 mV/g'")
    voltage, volt_factor = parse_unit(numerator)
    if voltage is not Quantity.VOLTAGE:
        raise UnitError(numerator, f"sensitivity '{text}' must be in V or mV per unit")
    denominator = denominator.strip()
    if denominator.startswith("(") and denominator.endswith(")"):
        denominator = denominator[1:-1]
    quantity, factor = parse_unit(denominator)
    volts_per_si = value * volt_factor / factor
    # usable: finite, not zero, and its inverse (volts to SI) finite too
    if not np.isfinite(volts_per_si) or volts_per_si == 0.0 or not np.isfinite(1.0 / volts_per_si):
        raise UnitError(unit, f"sensitivity '{text}' is not usable (zero, too small or not "
                        "finite)")
    return quantity, volts_per_si


def format_sensitivity(quantity: Quantity, sensitivity: float) -> str:
    """``"0.0101972 V/m/s^2"``: the text :func:`parse_sensitivity` reads back exactly."""
    return f"{float(sensitivity)!r} V/{si_unit(quantity)}"


def resolve_voltage(
    name: str,
    quantity: Quantity,
    factor: float,
    sensitivity: str | None,
    path: object,
) -> tuple[Quantity, float, float]:
    """Quantity, factor from stored values to SI and applied sensitivity of one channel.

    A sensitivity is applied only to a channel stored in volts: the stored values times the
    voltage factor, divided by the sensitivity [V per SI unit], are the SI values. For a
    channel already in physical units a sensitivity is recorded, not applied.
    """
    if sensitivity is None:
        return quantity, factor, 1.0
    try:
        measured, volts_per_si = parse_sensitivity(sensitivity)
    except (UnitError, ValueError) as err:
        raise ChannelError(name, f"bad sensitivity: {err}", path) from err
    if quantity is Quantity.VOLTAGE:
        return measured, factor / volts_per_si, volts_per_si
    if measured is not quantity:
        raise ChannelError(
            name,
            f"sensitivity '{sensitivity}' is per {measured.value} but the channel holds "
            f"{quantity.value}",
            path,
        )
    return quantity, factor, volts_per_si


def snap_rate(dt: float) -> float:
    """Sampling rate [Hz] from a stored sampling interval ``dt`` [s].

    A UFF 58 header stores ``dt`` in ``E13.5`` (six significant digits) and some writers
    compute it in single precision, so ``1/dt`` of a 16384 Hz record reads back as
    16383.988 Hz. The rate is taken as the nearest integer ``n`` when ``1/n`` reproduces the
    stored ``dt`` at the precision it may have been stored with (six significant digits,
    float32, or float64 to 4 ulp); otherwise ``1/dt`` is returned unchanged.
    """
    rate = 1.0 / dt
    candidate = round(rate)
    if candidate < 1:
        return rate
    exact = 1.0 / candidate
    if (
        float(f"{exact:.5e}") == float(f"{dt:.5e}")
        or np.float32(exact) == np.float32(dt)
        or abs(exact - dt) <= 4 * np.spacing(dt)
    ):
        return float(candidate)
    return rate


def rate_matches_interval(fs: float, dt: float) -> bool:
    """Whether rate ``fs`` [Hz] agrees with a stored ``dt`` [s] to six significant digits."""
    return abs(1.0 / fs - dt) <= 5e-6 * abs(dt) + 4 * np.spacing(dt)


def check_finite(
    block: NDArray[np.float64],
    names: Iterable[str],
    path: object,
    *,
    first_line: int | None = None,
    first_sample: int = 0,
) -> None:
    """Raise ChannelError naming the first channel of ``block`` that holds NaN / inf.

    ``block`` is (n_channels, n); the error names how many bad values the channel has in
    the block and the file line (``first_line`` is the line of column 0) or sample index.
    """
    bad = ~np.isfinite(block)
    if not bad.any():
        return
    for name, row in zip(names, bad, strict=True):
        if row.any():
            index = int(np.argmax(row))
            where = (
                f"line {first_line + index}"
                if first_line is not None
                else f"sample {first_sample + index}"
            )
            raise ChannelError(name, f"{int(row.sum())} NaN / inf values, first at {where}", path)


def to_si(
    block: NDArray[np.float64],
    factors: NDArray[np.float64],
    names: Iterable[str],
    path: object,
    *,
    first_line: int | None = None,
    first_sample: int = 0,
) -> NDArray[np.float64]:
    """``block`` (n_channels, n) of finite stored values times ``factors`` (n_channels,), SI.

    Raises
    ------
    ChannelError
        Naming the channel and the line (``first_line`` is the file line of column 0) or sample
        of the first value that overflows to inf in SI units (``1e308`` in a ``[g]`` column).
    """
    with np.errstate(over="ignore"):
        si = block * factors[:, np.newaxis]
    bad = ~np.isfinite(si)
    if bad.any():
        for name, row, raw, factor in zip(names, bad, block, factors, strict=True):
            if row.any():
                index = int(np.argmax(row))
                where = (f"line {first_line + index}" if first_line is not None
                         else f"sample {first_sample + index}")
                raise ChannelError(name, f"{raw[index]:g} at {where} overflows to inf in SI "
                                   f"units (factor {factor:g})", path)
    return si


def sidecar_path(path: Path, suffix: str = ".json") -> Path:
    """The sidecar of ``path``: its full name with ``suffix`` appended (``run.csv.json``)."""
    return path.with_name(path.name + suffix)


def sidecar_of(path: Path) -> Path | None:
    """The ``<name>.json`` or ``<name>.toml`` file beside ``path``, if there is one."""
    found = [p for p in (sidecar_path(path), sidecar_path(path, ".toml")) if p.is_file()]
    if len(found) > 1:
        raise InputFileError(path, f"both {found[0].name} and {found[1].name} exist; keep one")
    return found[0] if found else None


def load_sidecar(path: Path) -> dict[str, Any]:
    """Parsed JSON / TOML sidecar file; InputFileError naming it when it is malformed."""
    try:
        if path.suffix == ".toml":
            with open(path, "rb") as handle:
                content = tomllib.load(handle)
        else:
            with open(path, encoding="utf-8") as handle:
                content = json.load(handle)
    except (OSError, ValueError) as err:
        raise InputFileError(path, f"cannot read sidecar: {err}") from err
    if not isinstance(content, dict):
        raise InputFileError(path, "sidecar must hold a table / object at the top level")
    return content


def source_files(*objects: object) -> tuple[str, ...]:
    """Input files recorded in the ``source`` of records / FRFs (never to be overwritten)."""
    paths: list[str] = []
    for obj in objects:
        source = getattr(obj, "source", None)
        if isinstance(source, Source):
            paths.extend(path for path, _ in source.files())
    return tuple(paths)


def require_line_end(path: Path, tail: bytes | None = None) -> None:
    """InputFileError unless the text file ``path`` ends its last line with a line end.

    A text table cut in the middle of a line (an interrupted copy, a full disk) still parses,
    with a shortened last number: ``0.0127`` cut to ``0.01``. A complete file written by a
    program ends every line, the last one too; so a file whose last non-blank byte is not a
    line end is refused as truncated. ``tail`` is the end of the file when the caller has
    read it already.
    """
    if tail is None:
        with open(path, "rb") as handle:
            handle.seek(max(path.stat().st_size - 4096, 0))
            tail = handle.read()
    stripped = tail.rstrip(b" \t")
    if stripped and not stripped.endswith((b"\n", b"\r")):
        last = stripped.rsplit(b"\n", 1)[-1][-40:].decode("utf-8", errors="replace")
        raise InputFileError(path, f"the last line ('...{last}') has no line end: the file "
                             "looks truncated (a complete file ends with a newline)")


def require_file(path: str | Path) -> Path:
    """``path`` as a Path if it is an existing file, else InputFileError."""
    path = Path(path)
    if not path.exists():
        raise InputFileError(path, "no such file")
    if not path.is_file():
        raise InputFileError(path, "not a file")
    return path
