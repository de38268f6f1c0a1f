"""Read and write FRFs (and coherence) as CSV (see :mod:`modalid.io.csv`)."""

from __future__ import annotations

import io
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from modalid.errors import ChannelError, InputFileError, UnitError
from modalid.frf import FRF, FRFQuantity
from modalid.io._common import (
    check_finite,
    format_tokens,
    parse_frequency,
    parse_value,
    require_file,
    require_line_end,
    source_files,
    split_number_unit,
)
from modalid.io.atomic import atomic_write
from modalid.io.csv._layout import (
    FRF_KEYS,
    Header,
    channel_place,
    check_writable_name,
    header_number,
    read_header,
    refuse_keys,
    split_column,
)
from modalid.io.csv._parse import check_missing, read_block, trim_blank_tail
from modalid.records import Channel, Source
from modalid.units import Quantity, parse_frf_unit

_PAIR = re.compile(r"^(.+)/(.+?) (re|im|mag|phase)$")
_PHASE_UNITS = {"deg": np.pi / 180.0, "rad": 1.0}
_ESTIMATORS = ("H1", "H2", "Hv", "model", "file")


def _frf_unit(text: str | None, column: str, path: Path) -> tuple[Quantity, Quantity, float]:
    if not text:
        raise UnitError("", f"{path}: column '{column}' has no unit [output unit/input unit]")
    try:
        return parse_frf_unit(text)
    except UnitError as err:
        raise UnitError(err.unit, f"{path}: column '{column}': {err}") from err


def _frf_channels(
    header: Header, names: Sequence[str], path: Path
) -> tuple[list[str], list[str]]:
    outputs = list(header.specs["output"])
    inputs = list(header.specs["input"])
    if outputs and inputs:
        return outputs, inputs
    for name in names:
        match = _PAIR.match(name)
        if match:
            if match.group(1) not in outputs:
                outputs.append(match.group(1))
            if match.group(2) not in inputs:
                inputs.append(match.group(2))
    if not outputs or not inputs:
        raise InputFileError(path, "no FRF columns ('<output>/<input> re' ...) found",
                             f"line {header.column_line}")
    return outputs, inputs


def read_csv_frf(path: str | Path, *, strict: bool = False) -> FRF:
    """FRF from a CSV file in the FRF layout of this module.

    Parameters
    ----------
    path : str or Path
        The CSV file.
    strict : bool
        Accepted so that every reader takes it (see :func:`modalid.io.read_record`): a
        CSV FRF has no sets, so nothing is ever skipped and there is nothing to refuse.

    Returns
    -------
    FRF
        Values in SI units, form from the ``quantity`` header or the units, coherence where
        every output has a ``coherence <out>`` column.

    Raises
    ------
    InputFileError, ChannelError, UnitError
        Missing / unknown / unused columns, missing or NaN values, fewer than two lines, a
        frequency axis that does not increase, coherence outside [0, 1], a value that
        overflows in SI units, bad header values, unknown or inconsistent units.
    """
    path = require_file(path)
    header = read_header(path)
    refuse_keys(header, ("fs",), "a CSV record", "an FRF")
    _refuse_unknown_keys(header, path)
    raw = [split_column(c) for c in header.columns]
    names = [n for n, _ in raw]
    units = {n: u for n, u in raw}
    for name in names:
        if names.count(name) > 1:
            raise ChannelError(name, f"duplicated column (line {header.column_line})", path)
    freq_name = next((n for n in names if n.lower() in ("freq", "frequency", "f")), None)
    if freq_name is None:
        raise InputFileError(path, "no 'freq [Hz]' column", f"line {header.column_line}")
    try:
        freq_factor = parse_frequency(f"1 {units[freq_name] or 'Hz'}")
    except UnitError as err:
        raise UnitError(err.unit, f"{path} (line {header.column_line}): column "
                        f"'{freq_name}': {err}") from err
    output_names, input_names = _frf_channels(header, names, path)
    used = {freq_name}
    plan: dict[tuple[int, int], tuple[str, str, str, float]] = {}
    out_quantities: dict[str, Quantity] = {}
    in_quantities: dict[str, Quantity] = {}
    for o, out in enumerate(output_names):
        for i, inp in enumerate(input_names):
            stem = f"{out}/{inp}"
            if f"{stem} re" in units and f"{stem} im" in units:
                form, first, second = "reim", f"{stem} re", f"{stem} im"
            elif f"{stem} mag" in units and f"{stem} phase" in units:
                form, first, second = "magphase", f"{stem} mag", f"{stem} phase"
            else:
                raise ChannelError(stem, f"no '{stem} re' / 'im' (or 'mag' / 'phase') columns",
                                   path)
            out_q, in_q, factor = _frf_unit(units[first], first, path)
            if form == "reim" and units[second] != units[first]:
                raise UnitError(str(units[second]), f"{path}: '{second}' and '{first}' have "
                                "different units")
            if form == "magphase":
                phase_unit = (units[second] or "").strip().lower()
                if phase_unit not in _PHASE_UNITS:
                    raise UnitError(phase_unit, f"{path}: column '{second}' needs [deg] or [rad]")
            if out_quantities.setdefault(out, out_q) is not out_q or \
                    in_quantities.setdefault(inp, in_q) is not in_q:
                raise UnitError(str(units[first]), f"{path}: column '{first}': units differ "
                                "from the other columns of the same channel")
            plan[(o, i)] = (form, first, second, factor)
            used.update((first, second))
    coherence_names = [f"coherence {out}" for out in output_names]
    present = [c for c in coherence_names if c in units]
    if present and len(present) != len(coherence_names):
        missing = ", ".join(c for c in coherence_names if c not in units)
        raise ChannelError(missing, "coherence columns must be given for every output", path)
    used.update(present)
    unused = [n for n in names if n not in used]
    if unused:
        raise InputFileError(path, f"columns {unused} are not part of the FRF layout",
                             f"line {header.column_line}")

    require_line_end(path)
    values = trim_blank_tail(read_block(path, names, header.first_line - 1))
    check_missing(values, names, path, header.first_line, at_end=True)
    if values.shape[0] < 2:
        raise InputFileError(path, f"an FRF needs at least two frequency lines, has "
                             f"{values.shape[0]}")
    check_finite(values.T, names, path, first_line=header.first_line)
    column = {name: values[:, k] for k, name in enumerate(names)}
    freq = column[freq_name] * freq_factor
    if freq[0] < 0:
        raise InputFileError(path, f"frequency {freq[0]:g} Hz is negative",
                             f"line {header.first_line}")
    steps = np.diff(freq)
    if np.any(steps <= 0):
        row = int(np.argmax(steps <= 0)) + 1
        raise InputFileError(path, f"frequency does not increase: {freq[row]:g} Hz follows "
                             f"{freq[row - 1]:g} Hz", f"line {header.first_line + row}")
    frf_values = np.empty((len(output_names), len(input_names), freq.size), np.complex128)
    with np.errstate(over="ignore", invalid="ignore"):
        for (o, i), (form, first, second, factor) in plan.items():
            if form == "reim":
                frf_values[o, i] = (column[first] + 1j * column[second]) * factor
            else:
                negative = column[first] < 0
                if negative.any():
                    row = int(np.argmax(negative))
                    raise ChannelError(first, f"magnitude {column[first][row]:g} < 0 at line "
                                       f"{header.first_line + row}", path)
                phase = column[second] * _PHASE_UNITS[(units[second] or "").strip().lower()]
                frf_values[o, i] = column[first] * np.exp(1j * phase) * factor
            bad = ~np.isfinite(frf_values[o, i])
            if bad.any():
                row = int(np.argmax(bad))
                raise ChannelError(f"{output_names[o]}/{input_names[i]}",
                                   f"value at line {header.first_line + row} overflows to "
                                   f"inf in SI units (factor {factor:g})", path)
    for name in present:
        outside = (column[name] < 0.0) | (column[name] > 1.0)
        if outside.any():
            row = int(np.argmax(outside))
            raise ChannelError(name, f"{int(outside.sum())} values outside [0, 1], first "
                               f"{column[name][row]:g} at line {header.first_line + row}", path)
    orders = {q.derivative_order for q in out_quantities.values()}
    if len(orders) != 1:
        raise UnitError("", f"{path}: outputs of different derivative order in one FRF")
    quantity = FRFQuantity.from_order(int(orders.pop() or 0))
    estimator, n_averages, decay = _frf_header(header, quantity, path)
    outputs = tuple(
        _spec_channel(name, out_quantities[name], header, "output", path)
        for name in output_names
    )
    inputs = tuple(
        _spec_channel(name, in_quantities[name], header, "input", path)
        for name in input_names
    )
    pod_length = header_number(
        header, "pod_length",
        lambda text: parse_value(text, Quantity.DISPLACEMENT, default_unit="m"),
    )
    return FRF(
        freq=freq,
        values=frf_values,
        quantity=quantity,
        outputs=outputs,
        inputs=inputs,
        coherence=np.vstack([column[c] for c in coherence_names]) if present else None,
        estimator=estimator,  # type: ignore[arg-type]
        n_averages=n_averages,
        window_decay_rate=decay,
        source=Source.from_file(path),
        pod_length=pod_length,
    )


_FRF_HEADER_KEYS = (*FRF_KEYS, "pod_length", "output <name>", "input <name>")
_FRF_CHANNEL_KEYS = ("quantity", "node", "direction")
_KEY_LIKE = re.compile(r"[A-Za-z_]\w*")


def _refuse_unknown_keys(header: Header, path: Path) -> None:
    """InputFileError naming the line of a header key an FRF does not have.

    The FRF header is a closed set: a misspelt ``# n_average:`` or ``# window_decay_rat:``
    would otherwise be dropped, and with it the number of averages or the window's added
    damping that every fit removes. A line whose text before the colon is not one word and
    whose value holds no ``key=value`` pair (``# exported from X: run 3``) is a comment.
    """
    for key, value in header.metadata.items():
        # a key of one word, or a line of key=value pairs ('# otput acc1: node=2'), is meant
        # as header; '# exported from X: run 3' stays a comment
        if _KEY_LIKE.fullmatch(key) or "=" in str(value):
            raise InputFileError(path, f"unknown header key '{key}' (known: "
                                 f"{', '.join(_FRF_HEADER_KEYS)})", header.where(key))
    for name in header.specs["channel"]:
        raise InputFileError(path, f"'# channel {name}:' belongs in a record; an FRF "
                             "declares '# output <name>:' / '# input <name>:'",
                             header.where(f"channel {name}"))
    for kind in ("output", "input"):
        for name, spec in header.specs[kind].items():
            unknown = sorted(set(spec) - set(_FRF_CHANNEL_KEYS))
            if unknown:
                raise InputFileError(path, f"{kind} '{name}': unknown keys {unknown} (known: "
                                     f"{', '.join(_FRF_CHANNEL_KEYS)})",
                                     header.where(f"{kind} {name}"))


def _frf_header(
    header: Header, quantity: FRFQuantity, path: Path
) -> tuple[str, int | None, float]:
    """Estimator, number of averages and window decay rate [1/s] of the header block.

    Each is checked against its allowed values / range, naming the line.
    """
    entries = header.entries
    if "quantity" in entries:
        declared = entries["quantity"].strip().lower()
        if declared not in tuple(q.value for q in FRFQuantity):
            raise InputFileError(path, f"unknown quantity '{entries['quantity']}' (known: "
                                 f"{', '.join(q.value for q in FRFQuantity)})",
                                 header.where("quantity"))
        if FRFQuantity(declared) != quantity:
            raise UnitError(entries["quantity"], f"{path} ({header.where('quantity')}): "
                            f"header quantity '{entries['quantity']}' does not fit the units "
                            f"({quantity.value})")
    estimator = entries.get("estimator", "file")
    if estimator not in _ESTIMATORS:
        raise InputFileError(path, f"unknown estimator '{estimator}' (known: "
                             f"{', '.join(_ESTIMATORS)})", header.where("estimator"))
    n_averages = None
    if "n_averages" in entries:
        text = entries["n_averages"]
        if not re.fullmatch(r"\s*\+?\d+\s*", text) or int(text) < 1:
            raise InputFileError(path, f"n_averages must be an integer >= 1, got '{text}'",
                                 header.where("n_averages"))
        n_averages = int(text)
    decay = 0.0
    if "window_decay_rate" in entries:
        text = entries["window_decay_rate"]
        try:
            decay, unit = split_number_unit(text)
        except ValueError as err:
            raise InputFileError(path, f"bad window_decay_rate: {err}",
                                 header.where("window_decay_rate")) from err
        if unit.replace(" ", "") not in ("", "1/s", "s^-1") or not np.isfinite(decay) \
                or decay < 0:
            raise InputFileError(path, f"window_decay_rate must be a number >= 0 in 1/s, got "
                                 f"'{text}'", header.where("window_decay_rate"))
    return estimator, n_averages, decay


def _spec_channel(
    name: str, quantity: Quantity, header: Header, kind: str, path: Path
) -> Channel:
    spec = header.specs[kind].get(name, {})
    where = header.where(f"{kind} {name}")
    declared = spec.get("quantity")
    if declared and declared.strip().lower() != quantity.value:
        raise UnitError(declared, f"{path} ({where}): '{name}' is declared {declared} but its "
                        f"units measure {quantity.value}")
    node, direction = channel_place(name, spec, path, where)
    return Channel(name, quantity, node=node, direction=direction)


def write_csv_frf(
    frf: FRF,
    path: str | Path,
    *,
    form: Literal["reim", "magphase"] = "reim",
    inputs: Sequence[str | Path] = (),
) -> Path:
    """Write an FRF (and its coherence) as CSV in the FRF layout of this module.

    Parameters
    ----------
    frf : FRF
        The FRF, SI units.
    path : str or Path
        Output file, written atomically; never one of ``inputs`` or the FRF's sources.
    form : {"reim", "magphase"}
        Real and imaginary parts (lossless), or magnitude and phase [deg] (relative error
        ~1e-15 from the trigonometry).
    inputs : sequence of str or Path
        Further files that must not be overwritten.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    if form not in ("reim", "magphase"):
        raise ValueError(f"form must be 'reim' or 'magphase', got {form!r}")
    lines = [
        f"# quantity: {frf.quantity.value}",
        f"# estimator: {frf.estimator}",
    ]
    if frf.n_averages is not None:
        lines.append(f"# n_averages: {frf.n_averages}")
    lines.append(f"# window_decay_rate: {frf.window_decay_rate!r} 1/s")
    if frf.pod_length is not None:
        lines.append(f"# pod_length: {frf.pod_length!r} m")
    for kind, channels in (("output", frf.outputs), ("input", frf.inputs)):
        for channel in channels:
            check_writable_name(channel.name, path)
            if "/" in channel.name:
                raise ChannelError(channel.name, "cannot be written in a CSV FRF column "
                                   "name (no '/')", path)
            tokens = {"quantity": channel.quantity.value}
            if channel.node is not None:
                tokens["node"] = str(channel.node)
            if channel.direction is not None:
                tokens["direction"] = channel.direction
            lines.append(f"# {kind} {channel.name}: {format_tokens(tokens)}")
    data: dict[str, NDArray[np.float64]] = {"freq [Hz]": frf.freq}
    for o, out in enumerate(frf.outputs):
        for i, inp in enumerate(frf.inputs):
            stem, unit = f"{out.name}/{inp.name}", f"{out.unit}/{inp.unit}"
            value = frf.values[o, i]
            if form == "reim":
                data[f"{stem} re [{unit}]"] = value.real
                data[f"{stem} im [{unit}]"] = value.imag
            else:
                data[f"{stem} mag [{unit}]"] = np.abs(value)
                data[f"{stem} phase [deg]"] = np.degrees(np.angle(value))
    if frf.coherence is not None:
        for o, out in enumerate(frf.outputs):
            data[f"coherence {out.name} [1]"] = frf.coherence[o]
    buffer = io.StringIO()
    buffer.write("\n".join(lines) + "\n")
    import pandas as pd  # here, not at import: see the package docstring

    pd.DataFrame(data).to_csv(buffer, index=False, lineterminator="\n")
    text = buffer.getvalue()

    def write(temporary: Path) -> None:
        with open(temporary, "w", encoding="utf-8", newline="") as handle:
            handle.write(text)

    atomic_write(path, write, inputs=(*inputs, *source_files(frf)))
    return path
