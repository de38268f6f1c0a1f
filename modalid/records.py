"""Channels, provenance and multichannel time records.

A :class:`Record` holds samples in SI units with their sampling rate, the channel descriptions
(name, quantity, unit, sensor sensitivity) and the test metadata (pod extension length). Sensor
sensitivities are applied once, at ingest; ``Channel.sensitivity`` records what was applied.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from modalid._validate import require_positive
from modalid.errors import ChannelError
from modalid.units import Quantity, si_unit

__all__ = ["Channel", "Record", "RecordLike", "Source", "sha256_of"]


def sha256_of(path: str | Path, *, chunk: int = 1 << 20) -> str:
    """Hex SHA-256 digest of a file, read in chunks of ``chunk`` bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        while block := handle.read(chunk):
            digest.update(block)
    return digest.hexdigest()


@dataclass(frozen=True, slots=True)
class Channel:
    """One measured or modelled signal.

    Parameters
    ----------
    name : str
        Unique channel name within a record, for example ``"force"`` or ``"acc_z"``.
    quantity : Quantity
        What the channel measures.
    unit : str
        Unit of the stored values; always the SI unit of ``quantity``.
    sensitivity : float, optional
        Sensor sensitivity applied at ingest, in raw file units per SI unit (for example
        V per m/s^2); ``1.0`` when the file already held physical values.
    node : int, optional
        Measurement point number (UFF node).
    direction : str, optional
        Measurement direction, for example ``"+Z"``.
    """

    name: str
    quantity: Quantity
    unit: str = ""
    sensitivity: float = 1.0
    node: int | None = None
    direction: str | None = None

    def __post_init__(self) -> None:
        if not self.name or not str(self.name).strip():
            raise ChannelError(str(self.name), "a channel needs a non-empty name")
        quantity = Quantity(self.quantity)
        object.__setattr__(self, "quantity", quantity)
        if not self.unit:
            object.__setattr__(self, "unit", si_unit(quantity))
        elif self.unit != si_unit(quantity):
            raise ChannelError(
                self.name,
                f"unit '{self.unit}' is not the SI unit '{si_unit(quantity)}' of "
                f"{quantity.value}; convert at ingest (modalid.units.parse_unit)",
            )
        if not np.isfinite(self.sensitivity) or self.sensitivity == 0:
            raise ChannelError(self.name, f"sensitivity {self.sensitivity!r} is not usable")


@dataclass(frozen=True, slots=True)
class Source:
    """Where data came from and how it was made.

    Parameters
    ----------
    path : str, optional
        The input file.
    sha256 : str, optional
        Hex SHA-256 of the input file.
    datasets : tuple of int
        Indices of the datasets (for example UFF sets) read from the file.
    settings : Mapping
        Settings of the step that produced the data (estimator, window, ...).
    parents : tuple of Source
        Sources this one was derived from.
    skipped : tuple of (int, str)
        Datasets of the file that were not read, as (set index, reason): a UFF set of another
        dataset or function type. Nothing is left out of a record or FRF without a word here.
    """

    path: str | None = None
    sha256: str | None = None
    datasets: tuple[int, ...] = ()
    settings: Mapping[str, Any] = field(default_factory=dict)
    parents: tuple[Source, ...] = ()
    skipped: tuple[tuple[int, str], ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "settings", MappingProxyType(dict(self.settings)))
        skipped = tuple((int(index), str(reason)) for index, reason in self.skipped)
        object.__setattr__(self, "skipped", skipped)

    @classmethod
    def from_file(
        cls,
        path: str | Path,
        datasets: tuple[int, ...] = (),
        skipped: tuple[tuple[int, str], ...] = (),
    ) -> Source:
        """Source of a file on disk, with its SHA-256 and the datasets read / skipped."""
        return cls(path=str(path), sha256=sha256_of(path), datasets=tuple(datasets),
                   skipped=tuple(skipped))

    def with_settings(self, **settings: Any) -> Source:
        """A new Source derived from this one, carrying ``settings``."""
        return Source(settings=settings, parents=(self,))

    def files(self) -> list[tuple[str, str | None]]:
        """All (path, sha256) pairs in this source and its parents, without repeats."""
        seen: dict[str, str | None] = {}
        stack: list[Source] = [self]
        while stack:
            item = stack.pop()
            if item.path is not None:
                seen.setdefault(item.path, item.sha256)
            stack.extend(item.parents)
        return list(seen.items())

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form for JSON provenance."""
        return {
            "path": self.path,
            "sha256": self.sha256,
            "datasets": list(self.datasets),
            "skipped": [{"set": index, "reason": reason} for index, reason in self.skipped],
            "settings": dict(self.settings),
            "parents": [parent.to_dict() for parent in self.parents],
        }


class RecordLike(Protocol):
    """What the spectral estimators need: channels, rate, length and blocks of samples."""

    @property
    def channels(self) -> tuple[Channel, ...]: ...

    @property
    def fs(self) -> float: ...

    @property
    def n_samples(self) -> int: ...

    def blocks(self, n: int) -> Iterator[NDArray[np.float64]]:
        """Consecutive sample blocks of shape (n_channels, <= n) in SI units."""
        ...


@dataclass(frozen=True, slots=True)
class Record:
    """A multichannel time record in SI units.

    Parameters
    ----------
    samples : ndarray, shape (n_channels, n_samples)
        Samples in the SI unit of each channel. Any array-like (including a read-only
        ``numpy.memmap`` for long records) is accepted and not copied if already float64.
    fs : float
        Sampling rate [Hz].
    channels : tuple of Channel
        One per row of ``samples``; names are unique.
    pod_length : float, optional
        Pod extension length of the test [m], where known.
    source : Source, optional
        Where the record came from.
    metadata : Mapping, optional
        Further test metadata (test id, operator, ...).
    """

    samples: NDArray[np.float64]
    fs: float
    channels: tuple[Channel, ...]
    pod_length: float | None = None
    source: Source | None = None
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        samples = np.asarray(self.samples, dtype=np.float64)
        if samples.ndim == 1:
            samples = samples[np.newaxis, :]
        if samples.ndim != 2:
            raise ValueError(f"samples must be (n_channels, n_samples), got {samples.shape}")
        channels = tuple(self.channels)
        if len(channels) != samples.shape[0]:
            raise ValueError(
                f"{len(channels)} channels described but samples has {samples.shape[0]} rows"
            )
        names = [ch.name for ch in channels]
        for name in names:
            if names.count(name) > 1:
                raise ChannelError(name, "duplicated channel name", self._path())
        if samples.shape[1] < 2:
            raise ValueError("a record needs at least two samples")
        object.__setattr__(self, "fs", require_positive(self.fs, "fs"))
        if self.pod_length is not None:
            object.__setattr__(self, "pod_length", require_positive(self.pod_length, "pod_length"))
        if not isinstance(samples, np.memmap) and samples.flags.writeable:
            samples = samples.copy() if samples is self.samples else samples
            samples.setflags(write=False)
        object.__setattr__(self, "samples", samples)
        object.__setattr__(self, "channels", channels)
        object.__setattr__(self, "metadata", MappingProxyType(dict(self.metadata)))

    def _path(self) -> str | None:
        return None if self.source is None else self.source.path

    @property
    def n_channels(self) -> int:
        """Number of channels."""
        return len(self.channels)

    @property
    def n_samples(self) -> int:
        """Number of samples per channel."""
        return int(self.samples.shape[1])

    @property
    def duration(self) -> float:
        """Record length ``n_samples / fs`` [s]."""
        return self.n_samples / self.fs

    @property
    def time(self) -> NDArray[np.float64]:
        """Sample times [s], starting at 0."""
        return np.arange(self.n_samples) / self.fs

    @property
    def channel_names(self) -> tuple[str, ...]:
        """Channel names in row order."""
        return tuple(ch.name for ch in self.channels)

    def index(self, name: str) -> int:
        """Row of the channel called ``name``; ChannelError if there is none."""
        for i, channel in enumerate(self.channels):
            if channel.name == name:
                return i
        raise ChannelError(
            name, f"no such channel (channels: {', '.join(self.channel_names)})", self._path()
        )

    def channel(self, name: str) -> Channel:
        """The channel called ``name``."""
        return self.channels[self.index(name)]

    def signal(self, name: str) -> NDArray[np.float64]:
        """Samples of the channel called ``name`` [SI]."""
        return np.asarray(self.samples[self.index(name)])

    def select(self, names: tuple[str, ...] | list[str]) -> Record:
        """A record holding only the named channels, in the given order."""
        rows = [self.index(name) for name in names]
        return Record(
            samples=np.asarray(self.samples[rows]),
            fs=self.fs,
            channels=tuple(self.channels[r] for r in rows),
            pod_length=self.pod_length,
            source=self.source,
            metadata=self.metadata,
        )

    def channels_of(self, *quantities: Quantity) -> tuple[str, ...]:
        """Names of the channels measuring any of ``quantities``."""
        wanted = {Quantity(q) for q in quantities}
        return tuple(ch.name for ch in self.channels if ch.quantity in wanted)

    def blocks(self, n: int) -> Iterator[NDArray[np.float64]]:
        """Consecutive blocks of ``n`` samples (the last may be shorter), shape (n_ch, <= n)."""
        for start in range(0, self.n_samples, n):
            yield np.asarray(self.samples[:, start : start + n], dtype=np.float64)
