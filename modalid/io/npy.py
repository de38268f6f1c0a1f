"""Long records as ``.npy`` arrays with a JSON sidecar, memory-mapped and read in blocks.

Layout
------
``run.npy`` holds the samples, shape ``(n_channels, n_samples)`` (``"layout":
"channels_first"``) or ``(n_samples, n_channels)`` (``"samples_first"``), any real dtype.
``run.npy.json`` (or ``run.npy.toml``) beside it describes them::

    {
      "fs": 16384.0,
      "layout": "channels_first",
      "pod_length": "0.7602 m",
      "channels": [
        {"name": "force", "quantity": "force", "unit": "N", "node": 1, "direction": "+Z"},
        {"name": "acc1", "unit": "V", "sensitivity": "100 mV/g"}
      ],
      "metadata": {"test": "closed pod"}
    }

``fs`` is a number [Hz] or text with a unit (``"16.384 kHz"``); ``pod_length`` a number [m]
or text with a length unit; per channel ``name`` and ``unit`` are required, ``quantity``,
``sensitivity``, ``node`` and ``direction`` as in the CSV layout. ``layout`` may be left out
when only one axis of the array has the length of ``channels``. The sidecar is checked
against a declared schema (``modalid.io._schema.NPY_SIDECAR``): types, ranges (``fs`` and
``pod_length`` > 0), allowed values, required and unknown keys, each error naming the key
(``key 'channels[1].unit'``).

The ``.npy`` header is checked before the array is mapped: a garbled header, a negative
length in its shape, or data bytes that are not exactly what the shape and dtype announce
(a memory map would silently leave out samples beyond a too small shape) are an
:class:`~modalid.errors.InputFileError` naming the file.

The array is opened with ``numpy.load(mmap_mode="r")``: nothing is read until blocks are
asked for. :func:`read_npy_record` returns a :class:`~modalid.records.Record` whose samples
are that read-only memory map when the file is float64 in SI units (what
:func:`write_npy_record` writes); other dtypes or units are converted into memory.
:class:`NpyStream` converts and checks block by block instead, for any dtype and unit.
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from modalid.errors import ChannelError, InputFileError
from modalid.io._common import (
    check_finite,
    format_sensitivity,
    load_sidecar,
    parse_frequency,
    parse_value,
    require_file,
    sidecar_of,
    sidecar_path,
    source_files,
    to_si,
)
from modalid.io._npy_common import npy_header, sidecar_channel, sidecar_value
from modalid.io._schema import check_npy_sidecar
from modalid.io.atomic import atomic_write, atomic_write_text
from modalid.records import Channel, Record, RecordLike, Source
from modalid.units import Quantity

__all__ = ["NpyStream", "read_npy_record", "write_npy_record"]

Layout = Literal["channels_first", "samples_first"]
_BLOCK = 1 << 16


class NpyStream:
    """A ``.npy`` record with its sidecar, memory-mapped and read block by block.

    Satisfies :class:`modalid.records.RecordLike`. Each block is converted to float64 SI
    (unit factor, sensitivity) and checked for NaN / inf, naming channel and sample.

    Parameters
    ----------
    path : str or Path
        The ``.npy`` file; its sidecar is ``<name>.json`` or ``<name>.toml``
        (``run.npy.json``).
    sensitivities : mapping of str to str, optional
        Sensitivity per channel (``"100 mV/g"``) for channels stored in volts.

    Raises
    ------
    InputFileError
        Missing file or sidecar, malformed sidecar, array of the wrong shape.
    UnitError, ChannelError
        Unknown units, channels named in ``sensitivities`` that do not exist.
    """

    def __init__(self, path: str | Path, *, sensitivities: Mapping[str, str] | None = None):
        self._path = require_file(path)
        side_path = sidecar_of(self._path)
        if side_path is None:
            raise InputFileError(self._path, f"no sidecar {sidecar_path(self._path).name}"
                                 " describing fs and channels")
        side = load_sidecar(side_path)
        check_npy_sidecar(side, side_path)
        sensitivities = dict(sensitivities or {})
        specs = side["channels"]
        described = [sidecar_channel(i, spec, sensitivities, side_path)
                     for i, spec in enumerate(specs)]
        names = [ch.name for ch, _ in described]
        for name in names:
            if names.count(name) > 1:
                raise ChannelError(name, "named twice in 'channels'", side_path)
        for name in sensitivities:
            if name not in names:
                raise ChannelError(name, "sensitivity given for a channel not in the record",
                                   self._path)
        self._channels = tuple(ch for ch, _ in described)
        self._factors = np.array([f for _, f in described], dtype=np.float64)
        fs = sidecar_value(side, "fs", parse_frequency, side_path)
        assert fs is not None  # required by the schema
        self._fs = fs
        self._pod_length = sidecar_value(
            side, "pod_length",
            lambda text: parse_value(text, Quantity.DISPLACEMENT, default_unit="m"), side_path,
        )
        self._metadata = dict(side.get("metadata", {}))
        npy_header(self._path)
        try:
            array = np.load(self._path, mmap_mode="r", allow_pickle=False)
        except (OSError, ValueError) as err:
            raise InputFileError(self._path, f"not a readable .npy array: {err}") from err
        self._view = self._orient(array, side.get("layout"), side_path)
        if not np.issubdtype(self._view.dtype, np.number) or np.iscomplexobj(self._view):
            raise InputFileError(self._path, f"samples must be real numbers, not {array.dtype}")
        if self._view.shape[1] < 2:
            raise InputFileError(self._path, "a record needs at least two samples")
        self._source = Source.from_file(self._path)

    def _orient(self, array: NDArray[Any], layout: object, side_path: Path) -> NDArray[Any]:
        n_channels = len(self._channels)
        if array.ndim != 2:
            raise InputFileError(self._path, f"array must be 2-D, has shape {array.shape}")
        if layout is None:
            fits = [array.shape[0] == n_channels, array.shape[1] == n_channels]
            if fits == [True, True] or fits == [False, False]:
                raise InputFileError(side_path, f"give 'layout' (channels_first or "
                                     f"samples_first): array {array.shape}, "
                                     f"{n_channels} channels")
            layout = "channels_first" if fits[0] else "samples_first"
        if layout not in ("channels_first", "samples_first"):
            raise InputFileError(side_path, f"layout must be channels_first or samples_first, "
                                 f"not {layout!r}")
        view = array if layout == "channels_first" else array.T
        if view.shape[0] != n_channels:
            raise InputFileError(self._path, f"array {array.shape} ({layout}) does not hold "
                                 f"{n_channels} channels")
        return view

    @property
    def channels(self) -> tuple[Channel, ...]:
        """Channel descriptions, in row order."""
        return self._channels

    @property
    def channel_names(self) -> tuple[str, ...]:
        """Channel names, in row order."""
        return tuple(ch.name for ch in self._channels)

    @property
    def fs(self) -> float:
        """Sampling rate [Hz]."""
        return self._fs

    @property
    def n_samples(self) -> int:
        """Number of samples per channel."""
        return int(self._view.shape[1])

    @property
    def duration(self) -> float:
        """Record length ``n_samples / fs`` [s]."""
        return self.n_samples / self._fs

    @property
    def pod_length(self) -> float | None:
        """Pod extension length of the test [m], where the sidecar gives it."""
        return self._pod_length

    @property
    def source(self) -> Source:
        """The ``.npy`` file and its sha256."""
        return self._source

    @property
    def metadata(self) -> Mapping[str, Any]:
        """The sidecar's ``metadata`` table."""
        return dict(self._metadata)

    @property
    def is_si_float64(self) -> bool:
        """Whether the stored samples are already float64 SI (usable without conversion)."""
        return self._view.dtype == np.dtype(np.float64) and bool(np.all(self._factors == 1.0))

    def blocks(self, n: int) -> Iterator[NDArray[np.float64]]:
        """Consecutive blocks of ``n`` samples (last may be shorter), (n_channels, <= n) SI.

        Raises
        ------
        ChannelError
            At the first block holding NaN / inf, naming channel and sample index.
        """
        for start in range(0, self.n_samples, n):
            raw = np.asarray(self._view[:, start : start + n], dtype=np.float64)
            check_finite(raw, self.channel_names, self._path, first_sample=start)
            yield raw if self.is_si_float64 else to_si(
                raw, self._factors, self.channel_names, self._path, first_sample=start
            )

    def to_record(self, *, validate: bool = True) -> Record:
        """A Record: the memory map itself when float64 SI, else a converted copy in memory.

        Parameters
        ----------
        validate : bool
            Check every sample for NaN / inf (one pass over the file, in blocks).
        """
        if self.is_si_float64:
            if validate:
                for _ in self.blocks(_BLOCK):
                    pass
            samples = self._view
        else:
            samples = np.concatenate(list(self.blocks(_BLOCK)), axis=1)
        return Record(
            samples=samples,
            fs=self._fs,
            channels=self._channels,
            pod_length=self._pod_length,
            source=self._source,
            metadata=self._metadata,
        )


def read_npy_record(
    path: str | Path,
    *,
    sensitivities: Mapping[str, str] | None = None,
    validate: bool = True,
    strict: bool = False,
) -> Record:
    """Record from a ``.npy`` file and its sidecar, memory-mapped when float64 SI.

    Parameters
    ----------
    path : str or Path
        The ``.npy`` file.
    sensitivities : mapping of str to str, optional
        Sensitivity per channel stored in volts (``"100 mV/g"``).
    validate : bool
        Check every sample for NaN / inf (one pass over the file in blocks of 65536 samples;
        the memory map stays a memory map).
    strict : bool
        Accepted so that every reader takes it (see :func:`modalid.io.read_record`): a
        .npy record has no sets, so nothing is ever skipped and there is nothing to refuse.

    Returns
    -------
    Record
        Its ``samples`` are a read-only view of the memory-mapped file (no copy) when the file
        is float64 in SI units; otherwise a converted copy.
    """
    return NpyStream(path, sensitivities=sensitivities).to_record(validate=validate)


def write_npy_record(
    record: RecordLike,
    path: str | Path,
    *,
    block: int = _BLOCK,
    inputs: Sequence[str | Path] = (),
) -> Path:
    """Write a record (or any RecordLike, block by block) as float64 SI ``.npy`` + sidecar.

    Parameters
    ----------
    record : Record or RecordLike
        The record; a stream is copied ``block`` samples at a time, so a record far larger
        than memory can be written.
    path : str or Path
        The ``.npy`` file; the sidecar ``<name>.json`` is written next to it. Both are written
        atomically and never over ``inputs`` or the record's source files.
    block : int
        Samples per block copied.
    inputs : sequence of str or Path
        Further files that must not be overwritten.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    if path.suffix != ".npy":
        raise ValueError(f"{path}: a .npy record needs the suffix .npy")
    protected = (*inputs, *source_files(record))
    channels = tuple(record.channels)
    n_samples = int(record.n_samples)
    names = tuple(ch.name for ch in channels)

    def write(temporary: Path) -> None:
        target = np.lib.format.open_memmap(
            temporary, mode="w+", dtype=np.float64, shape=(len(channels), n_samples)
        )
        start = 0
        for samples in record.blocks(block):
            check_finite(np.asarray(samples), names, path, first_sample=start)
            target[:, start : start + samples.shape[1]] = samples
            start += samples.shape[1]
        target.flush()
        del target
        if start != n_samples:
            raise ValueError(f"{path}: record gave {start} samples, announced {n_samples}")

    side: dict[str, Any] = {"fs": float(record.fs), "layout": "channels_first"}
    pod_length = getattr(record, "pod_length", None)
    if pod_length is not None:
        side["pod_length"] = f"{pod_length!r} m"
    side["channels"] = [_channel_entry(ch) for ch in channels]
    metadata = getattr(record, "metadata", {})
    side["metadata"] = {k: v for k, v in dict(metadata).items()
                        if isinstance(v, str | int | float | bool)}
    atomic_write(path, write, inputs=protected)
    atomic_write_text(sidecar_path(path), json.dumps(side, indent=2) + "\n",
                      inputs=protected)
    return path


def _channel_entry(channel: Channel) -> dict[str, Any]:
    entry: dict[str, Any] = {"name": channel.name, "quantity": channel.quantity.value,
                             "unit": channel.unit}
    if channel.sensitivity != 1.0:
        entry["sensitivity"] = format_sensitivity(channel.quantity, channel.sensitivity)
    if channel.node is not None:
        entry["node"] = channel.node
    if channel.direction is not None:
        entry["direction"] = channel.direction
    return entry
