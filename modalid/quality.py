"""Data-quality flags of a time record: clipping, DC offset, NaN / inf, dead channels.

:func:`assess_quality` makes one pass over a :class:`~modalid.records.Record` or any
:class:`~modalid.records.RecordLike` (a stream read in blocks) and returns per-channel
statistics and flags; nothing is dropped or changed. :func:`require_usable` is what an
estimator calls before it uses channels: a dead channel or one with NaN / inf raises
:class:`~modalid.errors.ChannelError`, a clipped one issues
:class:`~modalid.errors.ClippedChannelWarning` (it is flagged, never used silently).

Flags
-----
``"nonfinite"``
    The channel holds NaN or inf samples (statistics are over the finite ones).
``"dead"``
    All finite samples are equal (a constant channel: disconnected sensor, broken cable).
``"clipped"``
    Flat tops at the channel's extreme value: a run of at least ``clip_run`` consecutive
    samples equal to the maximum (or minimum), or at least ``clip_fraction`` of the samples
    (and ``clip_run`` of them) equal to it. A clean random or swept signal reaches its
    extreme once; an ADC or amplifier at its range limit sits there. An extreme within
    ``REST_SIDE`` of the signal's span from its mean is its rest value, not a limit: a
    hammer's force sits at its minimum between hits.
``"dc_offset"``
    ``|mean| > dc_ratio * std``: a bias large against the dynamic signal (offset drift,
    no AC coupling, a sensor not zeroed).
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modalid.errors import ChannelError, ClippedChannelWarning
from modalid.records import RecordLike

__all__ = ["ChannelQuality", "RecordQuality", "assess_quality", "require_usable"]

CLIP_RUN = 5  # consecutive samples at the extreme value that make a flat top
CLIP_FRACTION = 0.01  # fraction of samples at the extreme value that flags clipping
DC_RATIO = 0.2  # |mean| / std above which a DC offset is flagged
REST_SIDE = 0.25  # an extreme this close to the mean, in units of max - min, is a rest value
BLOCK = 1 << 16  # samples per block of the pass over a stream


@dataclass(frozen=True, slots=True)
class ChannelQuality:
    """Statistics and flags of one channel (values in the channel's SI unit).

    Parameters
    ----------
    name, unit : str
        Channel name and unit.
    n_samples : int
        Samples in the channel.
    n_nonfinite : int
        NaN / inf samples.
    mean, std, rms : float
        Mean, standard deviation (AC RMS) and RMS of the finite samples.
    peak : float
        Largest magnitude of the finite samples.
    minimum, maximum : float
        Extreme values of the finite samples.
    n_at_max, n_at_min : int
        Samples equal to ``maximum`` / ``minimum``.
    longest_run_at_extreme : int
        Longest run of consecutive samples at ``maximum`` or ``minimum``, counting only an
        extreme that is a limit, not the rest value (see ``"clipped"``).
    flags : tuple of str
        Any of ``"nonfinite"``, ``"dead"``, ``"clipped"``, ``"dc_offset"``.
    """

    name: str
    unit: str
    n_samples: int
    n_nonfinite: int
    mean: float
    std: float
    rms: float
    peak: float
    minimum: float
    maximum: float
    n_at_max: int
    n_at_min: int
    longest_run_at_extreme: int
    flags: tuple[str, ...] = ()

    @property
    def crest_factor(self) -> float:
        """``peak / rms`` [1] (inf for an all-zero channel)."""
        return self.peak / self.rms if self.rms > 0 else float("inf")

    @property
    def is_usable(self) -> bool:
        """Whether the channel is neither dead nor holding NaN / inf."""
        return not {"dead", "nonfinite"} & set(self.flags)

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form for JSON output."""
        out = asdict(self)
        out["flags"] = list(self.flags)
        out["crest_factor"] = self.crest_factor
        return out


@dataclass(frozen=True, slots=True)
class RecordQuality:
    """Quality of a whole record: one :class:`ChannelQuality` per channel.

    Parameters
    ----------
    channels : tuple of ChannelQuality
        In record order.
    fs : float
        Sampling rate [Hz].
    n_samples : int
        Samples per channel.
    settings : Mapping
        Thresholds used (``clip_run``, ``clip_fraction``, ``dc_ratio``).
    """

    channels: tuple[ChannelQuality, ...]
    fs: float
    n_samples: int
    settings: Mapping[str, float] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        """Record length [s]."""
        return self.n_samples / self.fs

    @property
    def flags(self) -> dict[str, tuple[str, ...]]:
        """Flags per channel name, only for channels that have any."""
        return {ch.name: ch.flags for ch in self.channels if ch.flags}

    def channel(self, name: str) -> ChannelQuality:
        """The quality of the channel called ``name``."""
        for item in self.channels:
            if item.name == name:
                return item
        names = ", ".join(ch.name for ch in self.channels)
        raise ChannelError(name, f"no such channel (channels: {names})")

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form for JSON output."""
        return {
            "fs": self.fs,
            "n_samples": self.n_samples,
            "duration": self.duration,
            "settings": dict(self.settings),
            "channels": [ch.to_dict() for ch in self.channels],
        }


class _Extreme:
    """Running extreme value of a channel, with the count and longest run of samples at it."""

    def __init__(self, sign: float) -> None:
        self.sign = sign  # +1 tracks the maximum, -1 the minimum
        self.value = -np.inf
        self.count = 0
        self.longest = 0
        self.trailing = 0  # run at the extreme still open at the end of the last block

    def update(self, row: NDArray[np.float64]) -> None:
        signed = self.sign * row
        finite = np.isfinite(signed)
        if not finite.any():
            self.trailing = 0
            return
        top = float(np.max(signed[finite]))
        if top > self.value:
            self.value, self.count, self.longest, self.trailing = top, 0, 0, 0
        at = signed == self.value
        if top < self.value or not at.any():
            self.trailing = 0
            return
        self.count += int(at.sum())
        edges = np.diff(np.concatenate(([0], at.view(np.int8), [0])))
        starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
        lengths = ends - starts
        if starts[0] == 0:
            lengths[0] += self.trailing
        self.longest = max(self.longest, int(lengths.max()))
        self.trailing = int(lengths[-1]) if ends[-1] == row.size else 0


class _Accumulator:
    """One channel's streaming statistics (Chan et al. pairwise mean / variance update).

    The running mean and sum of squared deviations are kept in units of ``scale``, a power of
    two at least half the largest magnitude seen so far, so that samples near the largest
    float (1e308) give finite statistics instead of overflowing: every stored value is then
    below 2 in magnitude (the squared deviations below 16 per sample), and the power-of-two
    rescaling is exact.
    """

    def __init__(self) -> None:
        self.n = 0
        self.n_bad = 0
        self.scale = 1.0
        self.mean = 0.0  # [scale]
        self.m2 = 0.0  # [scale**2]
        self.high = _Extreme(+1.0)
        self.low = _Extreme(-1.0)

    def update(self, row: NDArray[np.float64]) -> None:
        finite = row[np.isfinite(row)]
        self.n_bad += row.size - finite.size
        if finite.size:
            largest = float(np.max(np.abs(finite)))
            if largest > self.scale:
                scale = float(np.ldexp(1.0, int(np.frexp(largest)[1]) - 1))
                ratio = self.scale / scale
                self.mean *= ratio
                self.m2 *= ratio * ratio
                self.scale = scale
            scaled = finite / self.scale
            count = finite.size
            mean = float(np.mean(scaled))
            m2 = float(np.sum((scaled - mean) ** 2))
            total = self.n + count
            delta = mean - self.mean
            self.mean += delta * count / total
            self.m2 += m2 + delta**2 * self.n * count / total
            self.n = total
        self.high.update(row)
        self.low.update(row)

    def moments(self) -> tuple[float, float, float]:
        """Mean, standard deviation and RMS of the finite samples (finite whenever they are)."""
        mean = self.mean * self.scale
        std = float(np.sqrt(self.m2 / self.n)) * self.scale
        return mean, std, float(np.hypot(mean, std))


def assess_quality(
    record: RecordLike,
    *,
    clip_run: int = CLIP_RUN,
    clip_fraction: float = CLIP_FRACTION,
    dc_ratio: float = DC_RATIO,
    block: int = BLOCK,
) -> RecordQuality:
    """Statistics and quality flags of every channel, in one pass over ``record``.

    Parameters
    ----------
    record : Record or RecordLike
        The record; it is read with ``record.blocks(block)``, so a stream is never loaded
        whole (memory ~ ``block * n_channels * 8`` bytes).
    clip_run : int
        Consecutive samples at the extreme value that flag clipping.
    clip_fraction : float
        Fraction of samples at the extreme value that flags clipping.
    dc_ratio : float
        ``|mean| / std`` above which a DC offset is flagged.
    block : int
        Samples per block.

    Returns
    -------
    RecordQuality
        Per-channel statistics and flags (see the module docstring).

    Notes
    -----
    Blocks that raise on NaN / inf (as :class:`~modalid.io.csv.CsvStream` does) stop the
    pass with their ChannelError; an in-memory record is assessed and flagged instead.
    """
    accumulators = [_Accumulator() for _ in record.channels]
    for samples in record.blocks(block):
        for accumulator, row in zip(accumulators, np.asarray(samples), strict=True):
            accumulator.update(row)
    qualities = tuple(
        _channel_quality(ch.name, ch.unit, acc, clip_run, clip_fraction, dc_ratio)
        for ch, acc in zip(record.channels, accumulators, strict=True)
    )
    return RecordQuality(
        channels=qualities,
        fs=float(record.fs),
        n_samples=int(record.n_samples),
        settings={"clip_run": clip_run, "clip_fraction": clip_fraction, "dc_ratio": dc_ratio},
    )


def _channel_quality(
    name: str,
    unit: str,
    acc: _Accumulator,
    clip_run: int,
    clip_fraction: float,
    dc_ratio: float,
) -> ChannelQuality:
    n_total = acc.n + acc.n_bad
    has_data = acc.n > 0
    mean, std, rms = acc.moments() if has_data else (float("nan"), 0.0, float("nan"))
    maximum = acc.high.value if has_data else float("nan")
    minimum = -acc.low.value if has_data else float("nan")
    flags: list[str] = []
    longest = 0
    if acc.n_bad:
        flags.append("nonfinite")
    dead = not has_data or maximum == minimum
    if dead:
        flags.append("dead")
    else:
        span = maximum - minimum
        sides = [side for side, extreme in ((acc.high, maximum), (acc.low, minimum))
                 if abs(extreme - mean) >= REST_SIDE * span]
        longest = max((side.longest for side in sides), default=0)
        many = max((side.count for side in sides), default=0)
        if longest >= clip_run or (many >= clip_run and many >= clip_fraction * acc.n):
            flags.append("clipped")
        if abs(mean) > dc_ratio * std:
            flags.append("dc_offset")
    return ChannelQuality(
        name=name,
        unit=unit,
        n_samples=n_total,
        n_nonfinite=acc.n_bad,
        mean=mean,
        std=std,
        rms=rms,
        peak=max(abs(maximum), abs(minimum)) if has_data else float("nan"),
        minimum=minimum,
        maximum=maximum,
        n_at_max=acc.high.count if not dead else acc.n,
        n_at_min=acc.low.count if not dead else acc.n,
        longest_run_at_extreme=longest if not dead else acc.n,
        flags=tuple(flags),
    )


def require_usable(
    record: RecordLike,
    names: Iterable[str] | None = None,
    *,
    quality: RecordQuality | None = None,
) -> RecordQuality:
    """Check that the named channels may be used for estimation.

    Parameters
    ----------
    record : Record or RecordLike
        The record.
    names : iterable of str, optional
        Channels about to be used (default: all).
    quality : RecordQuality, optional
        A quality already assessed for ``record`` (else :func:`assess_quality` is run).

    Returns
    -------
    RecordQuality
        The quality of the record.

    Raises
    ------
    ChannelError
        If a named channel is missing, dead (constant) or holds NaN / inf.

    Warns
    -----
    ClippedChannelWarning
        For each named channel flagged ``"clipped"`` (it is used, but not silently).
    """
    quality = quality if quality is not None else assess_quality(record)
    path = getattr(getattr(record, "source", None), "path", None)
    wanted = [ch.name for ch in quality.channels] if names is None else list(names)
    for name in wanted:
        try:
            item = quality.channel(name)
        except ChannelError as err:
            raise ChannelError(name, str(err).split(": ", 1)[-1], path) from err
        if "dead" in item.flags:
            raise ChannelError(name, f"dead channel: constant at {item.maximum:g} {item.unit}",
                               path)
        if "nonfinite" in item.flags:
            raise ChannelError(name, f"{item.n_nonfinite} NaN / inf samples", path)
        if "clipped" in item.flags:
            warnings.warn(
                f"channel '{name}' looks clipped: a run of {item.longest_run_at_extreme} "
                "samples at its extreme value",
                ClippedChannelWarning,
                stacklevel=2,
            )
    return quality
