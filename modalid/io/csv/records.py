"""Read and write CSV records in the documented layout (see :mod:`modalid.io.csv`)."""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from modalid.errors import ChannelError, InputFileError
from modalid.io._common import (
    check_finite,
    format_sensitivity,
    format_tokens,
    require_file,
    require_line_end,
    source_files,
    to_si,
)
from modalid.io.atomic import atomic_write
from modalid.io.csv._layout import ENTRY, RESERVED, check_writable_name, read_layout
from modalid.io.csv._parse import (
    check_missing,
    check_time,
    read_block,
    record_rate,
    trim_blank_tail,
)
from modalid.records import Record, Source

logger = logging.getLogger(__name__)


def read_csv_record(
    path: str | Path,
    *,
    channels: Sequence[str] | None = None,
    sensitivities: Mapping[str, str] | None = None,
    strict: bool = False,
) -> Record:
    """Record from a CSV file in the layout of this module (see ``docs/csv_layout.md``).

    Parameters
    ----------
    path : str or Path
        The CSV file (with an optional sidecar ``<name>.json`` / ``<name>.toml``).
    channels : sequence of str, optional
        Channels to keep, in this order (default: all, in column order).
    sensitivities : mapping of str to str, optional
        Sensitivity per channel (``"100 mV/g"``), overriding the header.
    strict : bool
        Accepted so that every reader takes it (see :func:`modalid.io.read_record`): a
        CSV record has no sets, so nothing is ever skipped and there is nothing to refuse.

    Returns
    -------
    Record
        Samples (n_channels, n_samples) in SI units, rate [Hz], pod length [m], metadata
        (text) and source (path, sha256).

    Raises
    ------
    InputFileError, ChannelError, UnitError
        For each bad input listed in the module docstring, naming file, channel and line.
    """
    path = require_file(path)
    layout = read_layout(path, sensitivities)
    require_line_end(path)
    values = trim_blank_tail(read_block(path, layout.column_names, layout.first_line - 1))
    check_missing(values, layout.column_names, path, layout.first_line, at_end=True)
    if values.shape[0] < 2:
        raise InputFileError(path, f"needs at least two data rows, has {values.shape[0]}")
    check_finite(values.T, layout.column_names, path, first_line=layout.first_line)
    time = None
    if layout.time_column is not None:
        time = values[:, layout.time_column] * layout.time_factor
    fs = record_rate(layout, time, values.shape[0])
    if time is not None:
        check_time(time, fs, float(time[0]), 0, None, path, layout.first_line)
    samples = to_si(values[:, list(layout.channel_columns)].T, layout.factors,
                    layout.channel_names(), path, first_line=layout.first_line)
    record = Record(
        samples=samples,
        fs=fs,
        channels=layout.channels,
        pod_length=layout.pod_length,
        source=Source.from_file(path),
        metadata=layout.metadata,
    )
    if channels is not None:
        for name in channels:
            if name not in record.channel_names:
                raise ChannelError(name, f"no such channel (channels: "
                                   f"{', '.join(record.channel_names)})", path)
        record = record.select(list(channels))
    return record


def _metadata_lines(metadata: Mapping[str, Any]) -> list[str]:
    lines = []
    for key, value in metadata.items():
        simple = isinstance(value, str | int | float | bool) and "\n" not in str(value)
        if simple and ENTRY.match(f"{key}: x") and str(key).lower() not in RESERVED:
            lines.append(f"# {key}: {value}")
        else:
            logger.info("metadata '%s' is not written to CSV (not a one-line scalar)", key)
    return lines


def write_csv_record(
    record: Record,
    path: str | Path,
    *,
    time_column: bool = True,
    inputs: Sequence[str | Path] = (),
) -> Path:
    """Write a record as CSV in the layout of this module, SI units, losslessly.

    Parameters
    ----------
    record : Record
        The record.
    path : str or Path
        Output file, written atomically; never one of ``inputs`` or the record's source.
    time_column : bool
        Write a ``time [s]`` column besides the ``fs`` header.
    inputs : sequence of str or Path
        Further files that must not be overwritten.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    lines = [f"# fs: {record.fs!r} Hz"]
    if record.pod_length is not None:
        lines.append(f"# pod_length: {record.pod_length!r} m")
    for channel in record.channels:
        check_writable_name(channel.name, path)
        tokens = {"quantity": channel.quantity.value}
        if channel.sensitivity != 1.0:
            tokens["sensitivity"] = format_sensitivity(channel.quantity, channel.sensitivity)
        if channel.node is not None:
            tokens["node"] = str(channel.node)
        if channel.direction is not None:
            tokens["direction"] = channel.direction
        lines.append(f"# channel {channel.name}: {format_tokens(tokens)}")
    lines += _metadata_lines(record.metadata)
    samples = np.asarray(record.samples, dtype=np.float64)
    check_finite(samples, record.channel_names, path)
    columns = [f"{ch.name} [{ch.unit}]" for ch in record.channels]
    data = samples.T
    if time_column:
        columns.insert(0, "time [s]")
        data = np.column_stack([record.time, data])
    import pandas as pd  # here, not at import: see the package docstring

    frame = pd.DataFrame(data, columns=columns)

    def write(temporary: Path) -> None:
        with open(temporary, "w", encoding="utf-8", newline="") as handle:
            handle.write("\n".join(lines) + "\n")
            frame.to_csv(handle, index=False, lineterminator="\n")

    atomic_write(path, write, inputs=(*inputs, *source_files(record)))
    return path


