"""A CSV record far larger than memory, read block by block."""

from __future__ import annotations

import csv as _csv
import hashlib
from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from modalid.errors import InputFileError
from modalid.io._common import check_finite, require_file, require_line_end, to_si
from modalid.io.csv._layout import read_layout
from modalid.io.csv._parse import (
    check_missing,
    check_time,
    locate_bytes,
    locate_text,
    ragged_error,
    rate_from_time,
    read_block,
    read_kwargs,
    record_rate,
)
from modalid.records import Channel, Record, Source

_CHUNK_ROWS = 1 << 16


def _scan(path: Path, chunk: int = 1 << 20) -> tuple[int, str, str]:
    """(number of lines up to the last non-blank one, sha256, that last line).

    Raises InputFileError when the last line has no line end (a truncated file).
    """
    digest = hashlib.sha256()
    newlines = 0
    tail = b""
    with open(path, "rb") as handle:
        while block := handle.read(chunk):
            digest.update(block)
            newlines += block.count(b"\n")
            tail = (tail + block)[-chunk:]
    require_line_end(path, tail)
    stripped = tail.rstrip(b"\r\n\t ")
    removed = tail[len(stripped):].count(b"\n")
    last = stripped.rsplit(b"\n", 1)[-1].decode("utf-8", errors="replace")
    return newlines - removed + 1, digest.hexdigest(), last


class CsvStream:
    """A CSV record read block by block: for files far larger than memory.

    Satisfies :class:`modalid.records.RecordLike`. Opening it makes one cheap pass over the
    file (counting lines, hashing it, reading the last line for the time span); nothing else
    is loaded until :meth:`blocks` is iterated. Every block is checked as it is read, so a
    NaN at line 40 000 000 raises a ChannelError naming the channel and that line.

    Parameters
    ----------
    path : str or Path
        A CSV file in the layout of :mod:`modalid.io.csv`.
    sensitivities : mapping of str to str, optional
        Sensitivity per channel (``"100 mV/g"``), overriding the header.
    chunk_rows : int
        Rows pandas parses at a time (memory ~ ``chunk_rows * n_columns * 8`` bytes, times a
        small constant).
    """

    def __init__(
        self,
        path: str | Path,
        *,
        sensitivities: Mapping[str, str] | None = None,
        chunk_rows: int = _CHUNK_ROWS,
    ) -> None:
        self._path = require_file(path)
        self._layout = read_layout(self._path, sensitivities)
        self._chunk_rows = int(chunk_rows)
        n_lines, sha256, last = _scan(self._path)
        self._n_samples = n_lines - (self._layout.first_line - 1)
        if self._n_samples < 2:
            raise InputFileError(self._path, f"needs at least two data rows, has "
                                 f"{max(self._n_samples, 0)}")
        self._source = Source(path=str(self._path), sha256=sha256)
        self._start = 0.0
        if self._layout.time_column is None:
            self._fs = record_rate(self._layout, None, self._n_samples)
            return
        column = self._layout.time_column
        first = read_block(self._path, self._layout.column_names,
                            self._layout.first_line - 1, 1)
        check_missing(first, self._layout.column_names, self._path,
                       self._layout.first_line, at_end=False)
        try:
            end = float(next(_csv.reader([last]))[column]) * self._layout.time_factor
        except (ValueError, IndexError) as err:
            raise InputFileError(self._path, f"last row has no readable time: {last!r}",
                                 f"line {n_lines}") from err
        self._start = float(first[0, column]) * self._layout.time_factor
        self._fs = (
            self._layout.fs if self._layout.fs is not None
            else rate_from_time(self._start, end, self._n_samples, self._path)
        )

    @property
    def channels(self) -> tuple[Channel, ...]:
        """Channel descriptions, in column order."""
        return self._layout.channels

    @property
    def channel_names(self) -> tuple[str, ...]:
        """Channel names, in column order."""
        return tuple(ch.name for ch in self.channels)

    @property
    def fs(self) -> float:
        """Sampling rate [Hz]."""
        return self._fs

    @property
    def n_samples(self) -> int:
        """Number of samples per channel (data rows)."""
        return self._n_samples

    @property
    def duration(self) -> float:
        """Record length ``n_samples / fs`` [s]."""
        return self._n_samples / self._fs

    @property
    def pod_length(self) -> float | None:
        """Pod extension length of the test [m], where the header gives it."""
        return self._layout.pod_length

    @property
    def source(self) -> Source:
        """The file and its sha256."""
        return self._source

    @property
    def metadata(self) -> Mapping[str, str]:
        """Further header entries, as text."""
        return dict(self._layout.metadata)

    def _chunks(self) -> Iterator[tuple[int, NDArray[np.float64]]]:
        import pandas as pd  # here, not at import: see the package docstring

        layout, path = self._layout, self._path
        row = 0
        with pd.read_csv(path, chunksize=self._chunk_rows,
                         **read_kwargs(layout.n_columns, layout.first_line - 1)) as reader:
            while row < self._n_samples:
                try:
                    frame = next(reader)
                except StopIteration:
                    break
                except UnicodeDecodeError as err:
                    raise locate_bytes(path, layout.first_line - 1 + row, err) from err
                except pd.errors.ParserError as err:
                    raise ragged_error(err, path) from err
                except ValueError as err:
                    raise locate_text(path, layout.column_names, layout.first_line - 1 + row,
                                       self._chunk_rows, err) from err
                values = frame.to_numpy(dtype=np.float64)[: self._n_samples - row]
                yield row, values
                row += values.shape[0]
        if row != self._n_samples:
            raise InputFileError(path, f"changed while being read: {row} rows instead of "
                                 f"{self._n_samples}")

    def blocks(self, n: int) -> Iterator[NDArray[np.float64]]:
        """Consecutive blocks of ``n`` samples (the last may be shorter), (n_channels, <= n) SI.

        Raises
        ------
        ChannelError, InputFileError
            At the first bad value, naming channel and line.
        """
        layout = self._layout
        pending: list[NDArray[np.float64]] = []
        n_pending = 0
        previous: float | None = None
        columns = list(layout.channel_columns)
        for row, values in self._chunks():
            first_line = layout.first_line + row
            at_end = row + values.shape[0] == self._n_samples
            check_missing(values, layout.column_names, self._path, first_line, at_end=at_end)
            check_finite(values.T, layout.column_names, self._path, first_line=first_line)
            if layout.time_column is not None:
                time = values[:, layout.time_column] * layout.time_factor
                check_time(time, self._fs, self._start, row, previous, self._path, first_line)
                previous = float(time[-1])
            pending.append(to_si(values[:, columns].T, layout.factors,
                                 layout.channel_names(), self._path, first_line=first_line))
            n_pending += values.shape[0]
            while n_pending >= n:
                joined = np.concatenate(pending, axis=1) if len(pending) > 1 else pending[0]
                yield joined[:, :n]
                pending, n_pending = [joined[:, n:]], n_pending - n
        if n_pending:
            yield np.concatenate(pending, axis=1)

    def to_record(self) -> Record:
        """The whole record in memory (validated block by block)."""
        return Record(
            samples=np.concatenate(list(self.blocks(self._chunk_rows)), axis=1),
            fs=self._fs,
            channels=self.channels,
            pod_length=self.pod_length,
            source=self._source,
            metadata=self.metadata,
        )


