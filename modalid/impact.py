"""Impact (hammer) tests: hit detection, one frame per hit, per-hit checks, averaged spectra.

An impact record is a transient, not a stationary signal: it is never cut into Welch
segments. Each hit gets one frame, and the frames of every hit of every record of a test
are averaged into one set of spectra (:func:`impact_spectra`), from which
:func:`modalid.estimate.estimate_impact_frf` makes the FRF.

The rules, as an impact analyser applies them (every number is a field of
:class:`ImpactSettings`):

Hits
    The force channel's rest value is a straight line fitted to the record (an offset and a
    linear drift of the sensor); the hammer's sign is the sign of the largest deviation from
    it. A hit triggers where the force rises through
    ``trigger`` times the record's largest deviation (or ``trigger_level`` [N] above the
    rest value when given), re-armed once the force falls below half that level. A crossing
    within ``double_hit_window`` [s] of the hit before it (within the frame, when the frame
    length is given) belongs to that hit: it is a double hit, never a new hit.
Frames
    A frame starts ``pretrigger`` [s] before the trigger (at the record start at the
    latest). Its length is ``frame_samples`` when given, else the shortest span from a hit's
    frame start to the next hit's frame start or to the record end, over every hit of every
    record (all frames share one length, hence one line spacing ``df = fs / frame``, stated
    in the output). A hit whose given frame runs past the record end is rejected
    ("truncated").
Baseline
    With ``remove_baseline`` (the default) the mean of the pre-trigger samples that end
    before the pulse begins (at least ``MIN_BASELINE`` of them; else the mean of the last
    eighth of the frame, where the force is back at rest) is removed from the force and, over
    the same samples, from each response: an offset or a drifting baseline of the force
    sensor must not enter the force spectrum.
Force window
    1 from the frame start to the pulse end plus one pulse length, 0 after (the pulse is
    where the force stays above ``PULSE_LEVEL`` of its peak). What is left after the pulse
    is sensor noise and the offset, not force.
Exponential window
    ``exp(-sigma_w t)`` on force and responses, ``t`` from the frame start. ``decay_rate``:
    ``None`` (the default) applies none when every hit's responses have decayed within the
    frame and, when a response has not, the rate that brings the window to ``END_VALUE``
    at the frame end (said in :attr:`ImpactSpectra.notes`); ``0`` never applies one; a
    number is that rate [1/s]. The rate is recorded in the FRF
    (``FRF.window_decay_rate``) and removed by every fit.
Checks (each hit accepted or rejected with its reasons)
    * double hit: after the pulse peak, the force rises again by more than
      ``double_hit_level`` of the hit's peak above its lowest value since (a rebound, however
      close to the first pulse);
    * overload: a force or response sample at or beyond the range the user gives
      (``force_range``, ``response_range``), or, without a range, a flat top of at least
      ``FLAT_TOP`` equal samples at the channel's extreme value in the record (an ADC at
      its limit);
    * pulse too wide for the band: the force spectrum falls more than ``pulse_drop_db``
      below its largest value at a line inside ``band``; without a band nothing is rejected
      and the frequency where it falls that far is reported per hit;
    * not decayed: a response's RMS over the last sixteenth of the (windowed) frame above
      ``decay_level`` of its peak: leakage;
    * truncated: the frame runs past the record end.

    Rejected hits are left out of the average unless ``keep_rejected``; either way every hit
    is listed with its reasons (:attr:`ImpactSpectra.hits`), in the command-line output and
    the FRF's provenance. Nothing is dropped silently.

Coherence needs two or more averages; with one hit it is undefined and the FRF carries none.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modalid.errors import ChannelError, ImpactError
from modalid.records import Channel, Record
from modalid.spectral import CrossSpectra, WelchSettings

__all__ = ["Hit", "ImpactSettings", "ImpactSpectra", "find_hits", "impact_spectra",
           "is_impulsive"]

PULSE_LEVEL = 0.02  # the pulse is where the force stays above this fraction of its peak
END_VALUE = 0.01  # exponential window at the frame end when one is added (decay_rate None)
FLAT_TOP = 3  # equal samples at a channel's extreme value that mark an ADC overload
MIN_BASELINE = 8  # pre-trigger samples needed to take the baseline from the pre-trigger
MERGED_SHOULDER = 0.15  # a fall that speeds up again by this much (of its fastest) is two pulses
IMPULSIVE_FRACTION = 0.02  # a force above 10 % of its peak for less of the record is a hammer


@dataclass(frozen=True, slots=True)
class ImpactSettings:
    """How hits are found, framed, windowed and checked (see the module docstring).

    Parameters
    ----------
    trigger : float
        Trigger level as a fraction of the record's largest force deviation, in (0, 1).
    trigger_level : float, optional
        Absolute trigger level above the rest value [N]; replaces ``trigger``.
    pretrigger : float
        Frame start before the trigger [s].
    frame_samples : int, optional
        Frame length [samples]; default: the shortest span between hits or to the end.
    double_hit_window : float
        Crossings this close to the previous trigger [s] belong to that hit, when the frame
        length is not given.
    double_hit_level : float
        A rise of the force by more than this fraction of the hit's peak, after the peak, is
        a double hit.
    force_range, response_range : float, optional
        Measurement ranges [N, SI unit of the responses]: a sample at or beyond is an
        overload. Default: overload = a flat top at the channel's extreme value.
    band : (float, float), optional
        Analysis band [Hz] for the pulse-width check.
    pulse_drop_db : float
        Largest drop of the force spectrum inside ``band`` [dB].
    decay_level : float
        Largest response RMS at the frame end, relative to its peak [1].
    decay_rate : float, optional
        Exponential window rate [1/s]: None = only when a response has not decayed, 0 =
        never.
    remove_baseline : bool
        Remove the pre-trigger mean of force and responses.
    keep_rejected : bool
        Average rejected hits too (they stay listed with their reasons).
    """

    trigger: float = 0.1
    trigger_level: float | None = None
    pretrigger: float = 0.01
    frame_samples: int | None = None
    double_hit_window: float = 0.2
    double_hit_level: float = 0.1
    force_range: float | None = None
    response_range: float | None = None
    band: tuple[float, float] | None = None
    pulse_drop_db: float = 20.0
    decay_level: float = 0.02
    decay_rate: float | None = None
    remove_baseline: bool = True
    keep_rejected: bool = False

    def __post_init__(self) -> None:
        _check(0 < self.trigger < 1, "trigger", self.trigger, "in (0, 1)")
        for name in ("trigger_level", "force_range", "response_range"):
            value = getattr(self, name)
            _check(value is None or (np.isfinite(value) and value > 0), name, value, "> 0")
        _check(np.isfinite(self.pretrigger) and self.pretrigger >= 0, "pretrigger",
               self.pretrigger, ">= 0 s")
        _check(self.frame_samples is None or (int(self.frame_samples) == self.frame_samples
                                              and self.frame_samples >= 2),
               "frame_samples", self.frame_samples, "an integer >= 2")
        _check(np.isfinite(self.double_hit_window) and self.double_hit_window > 0,
               "double_hit_window", self.double_hit_window, "> 0 s")
        _check(0 < self.double_hit_level < 1, "double_hit_level", self.double_hit_level,
               "in (0, 1)")
        _check(np.isfinite(self.pulse_drop_db) and self.pulse_drop_db > 0, "pulse_drop_db",
               self.pulse_drop_db, "> 0 dB")
        _check(0 < self.decay_level < 1, "decay_level", self.decay_level, "in (0, 1)")
        _check(self.decay_rate is None or (np.isfinite(self.decay_rate)
                                           and self.decay_rate >= 0),
               "decay_rate", self.decay_rate, ">= 0 1/s")
        if self.band is not None:
            low, high = (float(v) for v in self.band)
            _check(np.isfinite(low) and np.isfinite(high) and 0 <= low < high, "band",
                   self.band, "(low, high) with 0 <= low < high [Hz]")
            object.__setattr__(self, "band", (low, high))

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form for provenance (SI units)."""
        return {name: (list(value) if isinstance(value, tuple) else value)
                for name, value in ((f, getattr(self, f)) for f in self.__slots__)}


def _check(ok: bool, name: str, value: Any, rule: str) -> None:
    if not ok:
        raise ValueError(f"impact setting {name} must be {rule}, got {value!r}")


@dataclass(frozen=True, slots=True)
class Hit:
    """One hammer hit, its frame and the outcome of its checks.

    Parameters
    ----------
    record : int
        Index of the record (0-based) in the test.
    path : str, optional
        The record's file.
    number : int
        Hit number within its record, from 1.
    trigger : int
        Trigger sample in the record.
    start : int
        Frame start sample in the record.
    peak : float
        Peak force, baseline removed [N].
    baseline : float
        Force baseline removed [N] (0 when not removed).
    force_band : float
        Frequency below which the force spectrum stays within ``pulse_drop_db`` of its
        largest value [Hz].
    residual : float
        Largest response RMS over the frame end, relative to its peak [1].
    reasons : tuple of str
        Why the hit is rejected; empty for an accepted hit.
    used : bool
        Whether the hit entered the average (accepted, or kept with ``keep_rejected``).
    """

    record: int
    path: str | None
    number: int
    trigger: int
    start: int
    peak: float
    baseline: float
    force_band: float
    residual: float
    reasons: tuple[str, ...] = ()
    used: bool = True

    @property
    def accepted(self) -> bool:
        """Whether the hit passed every check."""
        return not self.reasons

    @property
    def label(self) -> str:
        """``file hit N`` (or ``record R hit N``)."""
        where = self.path if self.path is not None else f"record {self.record + 1}"
        return f"{where} hit {self.number}"

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form for provenance (SI units)."""
        return {"record": self.record, "path": self.path, "hit": self.number,
                "trigger_sample": self.trigger, "frame_start": self.start, "peak": self.peak,
                "baseline": self.baseline, "force_band": self.force_band,
                "residual": self.residual, "accepted": self.accepted, "used": self.used,
                "reasons": list(self.reasons)}


@dataclass(frozen=True, slots=True)
class ImpactSpectra:
    """Spectra averaged over the hits of an impact test, and what happened to every hit.

    Parameters
    ----------
    spectra : CrossSpectra
        Frame-averaged densities (``settings.n_segments`` = hits used).
    hits : tuple of Hit
        Every hit found, accepted or rejected.
    settings : ImpactSettings
        The settings applied.
    decay_rate : float
        Exponential window rate applied [1/s].
    notes : tuple of str
        What was decided on the user's behalf (frame length, exponential window added, ...).
    """

    spectra: CrossSpectra
    hits: tuple[Hit, ...]
    settings: ImpactSettings
    decay_rate: float
    notes: tuple[str, ...] = field(default=())

    @property
    def n_used(self) -> int:
        """Hits averaged."""
        return sum(hit.used for hit in self.hits)

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form for provenance."""
        return {"settings": self.settings.to_dict(), "decay_rate": self.decay_rate,
                "frame_samples": self.spectra.settings.nperseg, "df": self.spectra.settings.df,
                "hits_used": self.n_used, "hits": [hit.to_dict() for hit in self.hits],
                "notes": list(self.notes)}


def is_impulsive(force: NDArray[np.float64]) -> bool:
    """Whether a force signal is a hammer's: above 10 % of its peak deviation from its
    median for less than ``IMPULSIVE_FRACTION`` of the samples (a random, periodic or swept
    force is there most of the time)."""
    deviation = np.abs(np.asarray(force, dtype=float) - np.median(force))
    peak = float(deviation.max())
    return peak > 0 and float(np.mean(deviation > 0.1 * peak)) < IMPULSIVE_FRACTION


def _deviation(force: NDArray[np.float64]) -> NDArray[np.float64]:
    """The force less its rest value: a straight line fitted to the record (a constant
    offset and a linear drift of the sensor; the pulses, a few per cent of the samples, move
    it little)."""
    t = np.linspace(-1.0, 1.0, force.size)
    slope, offset = np.polyfit(t, force, 1)
    return np.asarray(force - (offset + slope * t))


def _path(record: Record) -> str | None:
    """The record's file, with the row for a hit of a hits array (``hits.npy [3]``)."""
    if record.source is None or record.source.path is None:
        return None
    rows = record.source.datasets
    return f"{record.source.path} [{rows[0] + 1}]" if len(rows) == 1 else record.source.path


def find_hits(record: Record, force: str, settings: ImpactSettings) -> list[int]:
    """Trigger samples of the hits of ``force`` in ``record`` (double hits grouped).

    Raises
    ------
    ImpactError
        If no sample rises through the trigger level.
    """
    deviation = _deviation(record.signal(force))
    sign = 1.0 if deviation.max() >= -deviation.min() else -1.0
    a = sign * deviation
    level = settings.trigger_level if settings.trigger_level is not None else (
        settings.trigger * float(a.max()))
    path = _path(record) or "<record>"
    if not level > 0 or a.max() < level:
        raise ImpactError(
            f"{path}: channel '{force}': no hit above the trigger level {level:g} N (largest "
            f"force {a.max():g} N above its rest value)")
    above = a >= level
    below = a < 0.5 * level
    group = (settings.frame_samples if settings.frame_samples is not None
             else settings.double_hit_window * record.fs)
    triggers: list[int] = []
    armed = not above[0]
    for k in np.flatnonzero(above | below):
        if above[k] and armed:
            if not triggers or k - triggers[-1] >= group:
                triggers.append(int(k))
            armed = False
        elif below[k]:
            armed = True
    if not triggers:
        raise ImpactError(f"{path}: channel '{force}': the force is above the trigger level "
                          "from the first sample on: no hit starts in the record")
    return triggers


def impact_spectra(records: Sequence[Record], force: str, responses: Sequence[str],
                   settings: ImpactSettings | None = None) -> ImpactSpectra:
    """Find, frame, check and average the hits of one impact test.

    Parameters
    ----------
    records : sequence of Record
        Records of one test (same channels and sampling rate); each may hold several hits.
    force : str
        The hammer's force channel.
    responses : sequence of str
        Response channels.
    settings : ImpactSettings, optional
        Default ``ImpactSettings()``.

    Returns
    -------
    ImpactSpectra

    Raises
    ------
    ImpactError
        If the records differ in sampling rate, records of one hit each differ in length
        (and no frame length is given), no hit is found, the frames would be shorter than 2
        samples, or every hit is rejected (and ``keep_rejected`` is off).
    ChannelError
        If a channel is missing or holds NaN / inf samples.
    """
    settings = settings or ImpactSettings()
    if not records:
        raise ValueError("no records")
    fs = records[0].fs
    for record in records[1:]:
        if record.fs != fs:
            raise ImpactError(f"{_path(record)}: sampling rate {record.fs:g} Hz differs from "
                              f"{fs:g} Hz of {_path(records[0])}: the hits of one test share "
                              "one rate")
    pre = round(settings.pretrigger * fs)
    found = []
    for r, record in enumerate(records):
        for name in (force, *responses):
            if not np.all(np.isfinite(record.signal(name))):
                raise ChannelError(name, "holds NaN / inf samples", _path(record))
        triggers = find_hits(record, force, settings)
        starts = [max(0, t - pre) for t in triggers]
        spans = [b - a for a, b in zip(starts, [*starts[1:], record.n_samples], strict=True)]
        found.append((r, record, triggers, starts, spans))
    notes: list[str] = []
    single = [(record, triggers) for _, record, triggers, _, _ in found if len(triggers) == 1]
    if settings.frame_samples is None and len(single) == len(found) > 1 and len(
            {record.n_samples for record, _ in single}) > 1:
        shown = ", ".join(f"{_path(record) or f'record {r + 1}'} {record.n_samples}"
                          for r, (record, _) in enumerate(single))
        raise ImpactError(f"hits of different lengths ({shown} samples): give the frame "
                          "length (--nperseg / --df) to frame them alike")
    if settings.frame_samples is not None:
        frame = int(settings.frame_samples)
    else:
        frame = min(min(spans) for *_, spans in found)
        notes.append(f"frame {frame} samples ({frame / fs:g} s, df {fs / frame:.4g} Hz): the "
                     "shortest span between hits or to the record end")
    if frame < 2:
        raise ImpactError(f"{_path(records[0])}: a frame of {frame} samples is too short: "
                          "hits follow each other too closely")
    frames = [_Frame.cut(r, record, force, responses, t, s, frame, i, settings)
              for r, record, triggers, starts, _ in found
              for i, (t, s) in enumerate(zip(triggers, starts, strict=True))]
    decay_rate = settings.decay_rate
    if decay_rate is None:
        late = [fr for fr in frames if fr.residual(0.0) > settings.decay_level]
        decay_rate = 0.0
        if late:
            decay_rate = -np.log(END_VALUE) * fs / (frame - 1)
            worst = max(late, key=lambda fr: fr.residual(0.0))
            notes.append(
                f"exponential window added, sigma_w = {decay_rate:.4g} 1/s (1 % at the frame "
                f"end; removed by every fit): {len(late)} hit(s) had not decayed, "
                f"{worst.label} at {100 * worst.residual(0.0):.3g} % of its peak")
    hits = [fr.check(settings, decay_rate) for fr in frames]
    used = [settings.keep_rejected or hit.accepted for hit in hits]
    hits = [replace(hit, used=u) for hit, u in zip(hits, used, strict=True)]
    if not any(used):
        first = hits[0]
        raise ImpactError(
            f"every hit was rejected ({len(hits)}); {first.label}: {'; '.join(first.reasons)}"
            " (--keep-rejected averages them anyway)")
    spectra = _average([fr for fr, u in zip(frames, used, strict=True) if u], records[0],
                       force, responses, fs, frame, decay_rate)
    return ImpactSpectra(spectra=spectra, hits=tuple(hits), settings=settings,
                         decay_rate=float(decay_rate), notes=tuple(notes))


@dataclass(slots=True)
class _Frame:
    """One hit's frame: force and responses, baseline removed, before windowing."""

    record_index: int
    path: str | None
    number: int
    trigger: int
    start: int
    force: NDArray[np.float64]  # (frame,)
    responses: NDArray[np.float64]  # (n_out, frame)
    raw_force: NDArray[np.float64]
    raw_responses: NDArray[np.float64]
    baseline: float
    peak: float
    pulse_end: int  # [samples from the frame start]
    force_end: int  # end of the force window [samples from the frame start]
    truncated: int  # samples missing at the record end (0: a whole frame)
    fs: float
    names: tuple[str, ...]  # force, then responses
    sign: float  # +1 for a hammer pushing the force positive, -1 for the other way
    k_peak: int  # pulse peak [samples from the frame start]
    deviation: NDArray[np.float64]  # force less its fitted rest line (frame,)
    extremes: list[tuple[float, ...]]  # extreme values of each channel in its record

    @property
    def label(self) -> str:
        where = self.path if self.path is not None else f"record {self.record_index + 1}"
        return f"{where} hit {self.number}"

    @classmethod
    def cut(cls, r: int, record: Record, force: str, responses: Sequence[str], trigger: int,
            start: int, frame: int, i: int, settings: ImpactSettings) -> _Frame:
        stop = min(start + frame, record.n_samples)
        f_raw = np.zeros(frame)
        x_raw = np.zeros((len(responses), frame))
        f_raw[: stop - start] = record.signal(force)[start:stop]
        for o, name in enumerate(responses):
            x_raw[o, : stop - start] = record.signal(name)[start:stop]
        whole = _deviation(record.signal(force))
        sign = 1.0 if whole.max() >= -whole.min() else -1.0
        k_trig = trigger - start
        deviation = np.zeros(frame)
        deviation[: stop - start] = whole[start:stop]
        rising = sign * deviation[k_trig:stop - start]
        fallen = np.flatnonzero(rising < 0.5 * rising[0])  # the first pulse ends there
        k_peak = k_trig + int(np.argmax(rising[: fallen[0] if fallen.size else None]))
        level = PULSE_LEVEL * sign * deviation[k_peak]
        before = np.flatnonzero(sign * deviation[:k_peak] < level)
        pulse_start = int(before[-1]) + 1 if before.size else 0
        quiet = pulse_start - (k_peak - pulse_start)  # pre-trigger samples before the foot
        if settings.remove_baseline:
            if quiet >= MIN_BASELINE:
                rows = slice(0, quiet)
            else:
                rows = slice(stop - start - max((stop - start) // 8, 1), stop - start)
            baseline = float(np.mean(f_raw[rows]))
            x_base = np.mean(x_raw[:, rows], axis=1, keepdims=True)
        else:
            baseline, x_base = 0.0, np.zeros((len(responses), 1))
        f = f_raw - baseline
        f[stop - start:] = 0.0
        x = x_raw - x_base
        x[:, stop - start:] = 0.0
        after = np.flatnonzero(sign * deviation[k_peak:] < level)
        pulse_end = k_peak + (int(after[0]) if after.size else frame - k_peak)
        force_end = min(frame, pulse_end + (pulse_end - pulse_start))
        names = (force, *responses)
        extremes = [_extremes(record.signal(n)) for n in names]
        return cls(r, _path(record), i + 1, trigger, start, f, x, f_raw, x_raw, baseline,
                   float(sign * f[k_peak]), pulse_end, force_end, start + frame - stop, record.fs,
                   names, sign, k_peak, deviation, extremes)

    def shoulder(self) -> float:
        """How much the force's fall speeds up again after slowing, relative to its fastest
        fall [1]: 0 for a single pulse of any usual shape (Gaussian, half sine,
        ``t exp(-t / tau)``: the falling slope rises to one maximum and dies away), > 0 when a
        rebound merged with the pulse holds the force up on its way down. The rise counts
        only beyond 5 standard deviations of the slope's jitter at rest (the frame's last
        eighth: sensor noise)."""
        fall = -np.diff(self.sign * self.deviation[self.k_peak:self.pulse_end])
        if fall.size < 3:
            return 0.0
        top = int(np.argmax(fall))
        after = fall[top:]
        rise = float(np.max(after - np.minimum.accumulate(after)))
        # sensor noise makes the slope jitter: only a rise well above it counts
        n = self.deviation.size - self.truncated
        quiet = self.deviation[max(n - n // 8, self.force_end):n]  # the force back at rest
        jitter = 5.0 * float(np.std(np.diff(quiet))) if quiet.size >= MIN_BASELINE else 0.0
        return max(rise - jitter, 0.0) / float(fall[top])

    def windows(self, decay_rate: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Windowed force and responses."""
        exponential = np.exp(-decay_rate * np.arange(self.force.size) / self.fs)
        f = self.force * exponential
        f[self.force_end:] = 0.0
        return f, self.responses * exponential

    def residual(self, decay_rate: float) -> float:
        """Largest response RMS over the last sixteenth of the frame, relative to its peak."""
        _, x = self.windows(decay_rate)
        n = x.shape[1] - self.truncated
        tail = x[:, n - max(n // 16, 1):n]
        peak = np.max(np.abs(x[:, :n]), axis=1)
        ratio = np.sqrt(np.mean(tail**2, axis=1)) / np.where(peak > 0, peak, 1.0)
        return float(ratio.max())

    def check(self, settings: ImpactSettings, decay_rate: float) -> Hit:
        reasons = []
        frame = self.force.size
        if self.truncated:
            reasons.append(f"truncated: the frame of {frame} samples runs {self.truncated} "
                           "samples past the record end")
        # a second pulse: after the peak, the force rises again above its lowest value since
        tail = self.sign * self.deviation[self.k_peak:]
        rebound = tail - np.minimum.accumulate(tail)
        k = int(np.argmax(rebound))
        if rebound[k] > settings.double_hit_level * self.peak:
            reasons.append(
                f"double hit: a second pulse of {rebound[k]:.4g} N "
                f"({100 * rebound[k] / self.peak:.3g} % of the first) "
                f"{1e3 * k / self.fs:.3g} ms after the peak")
        shoulder = self.shoulder()
        if not any(r.startswith("double hit") for r in reasons) and shoulder > MERGED_SHOULDER:
            reasons.append(
                f"double hit: the force's fall slows and speeds up again by {100 * shoulder:.3g}"
                " % of its fastest fall (a rebound merged with the pulse)")
        reasons += self._overloads(settings)
        f_w, _ = self.windows(decay_rate)
        power = np.abs(np.fft.rfft(f_w)) ** 2
        freq = np.fft.rfftfreq(frame, 1.0 / self.fs)
        drop = 10.0 ** (-settings.pulse_drop_db / 10.0)
        inside = np.ones(freq.size, bool) if settings.band is None else (
            (freq >= settings.band[0]) & (freq <= settings.band[1]))
        top = power[freq <= (settings.band[1] if settings.band else freq[-1])].max()
        low = np.flatnonzero(power < drop * top)
        force_band = float(freq[low[0]]) if low.size else float(freq[-1])
        if settings.band is not None and np.any(inside & (power < drop * top)):
            reasons.append(
                f"pulse too wide for the band: the force spectrum is {settings.pulse_drop_db:g}"
                f" dB down at {force_band:.4g} Hz, inside the band up to "
                f"{settings.band[1]:g} Hz (a harder tip, or a band up to {force_band:.4g} Hz)")
        residual = self.residual(decay_rate)
        if residual > settings.decay_level:
            reasons.append(
                f"response not decayed in the frame: {100 * residual:.3g} % of its peak at the "
                "frame end (leakage: a longer frame or an exponential window)")
        return Hit(record=self.record_index, path=self.path, number=self.number,
                   trigger=self.trigger, start=self.start, peak=abs(self.peak),
                   baseline=self.baseline, force_band=force_band, residual=residual,
                   reasons=tuple(reasons))

    def _overloads(self, settings: ImpactSettings) -> list[str]:
        reasons = []
        n = self.force.size - self.truncated
        rows = [(f"force '{self.names[0]}'", self.raw_force[:n], settings.force_range, "N")]
        rows += [(f"response '{name}'", self.raw_responses[o, :n], settings.response_range, "")
                 for o, name in enumerate(self.names[1:])]
        for o, (what, signal, limit, unit) in enumerate(rows):
            if limit is not None:
                if np.max(np.abs(signal)) >= limit:
                    reasons.append(f"{what} overload: {np.max(np.abs(signal)):.4g} {unit} at "
                                   f"or beyond the range {limit:g} {unit}".replace("  ", " "))
                continue
            for value in self.extremes[o]:
                run = _longest_run(signal == value)
                if run >= FLAT_TOP:
                    reasons.append(f"{what} overload: a flat top of {run} samples at "
                                   f"{value:.4g} {unit}, the channel's extreme "
                                   "(ADC at its limit)".replace("  ", " "))
                    break
        return reasons


def _extremes(signal: NDArray[np.float64]) -> tuple[float, ...]:
    """The channel's maximum and minimum, each only when it lies at least half the largest
    deviation from the median (a hammer's rest value is its minimum, not a limit)."""
    rest = float(np.median(signal))
    top, bottom = float(np.max(signal)), float(np.min(signal))
    largest = max(top - rest, rest - bottom)
    return tuple(v for v in (top, bottom) if abs(v - rest) >= 0.5 * largest > 0)


def _longest_run(mask: NDArray[np.bool_]) -> int:
    if not mask.any():
        return 0
    edges = np.diff(np.concatenate(([0], mask.view(np.int8), [0])))
    return int((np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)).max())


def _average(frames: Sequence[_Frame], record: Record, force: str, responses: Sequence[str],
             fs: float, frame: int, decay_rate: float) -> CrossSpectra:
    n_out = len(responses)
    n_freq = frame // 2 + 1
    gff = np.zeros((1, 1, n_freq), dtype=np.complex128)
    gfx = np.zeros((1, n_out, n_freq), dtype=np.complex128)
    gxx = np.zeros((n_out, n_freq))
    for fr in frames:
        f_w, x_w = fr.windows(decay_rate)
        spectrum_f = np.fft.rfft(f_w)
        spectrum_x = np.fft.rfft(x_w, axis=1)
        gff[0, 0] += np.abs(spectrum_f) ** 2
        gfx[0] += np.conj(spectrum_f)[np.newaxis, :] * spectrum_x
        gxx += np.abs(spectrum_x) ** 2
    exponential = np.exp(-decay_rate * np.arange(frame) / fs)
    scale = np.full(n_freq, 2.0 / (fs * float(np.sum(exponential**2)) * len(frames)))
    scale[0] /= 2.0
    if frame % 2 == 0:
        scale[-1] /= 2.0
    settings = WelchSettings(fs=fs, nperseg=frame, noverlap=0, window="impact",
                             detrend="none", n_segments=len(frames), decay_rate=decay_rate,
                             force_samples=0)
    channels: dict[str, Channel] = {ch.name: ch for ch in record.channels}
    return CrossSpectra(freq=np.fft.rfftfreq(frame, 1.0 / fs), gff=gff * scale, gfx=gfx * scale,
                        gxx=gxx * scale, inputs=(channels[force],),
                        outputs=tuple(channels[name] for name in responses), settings=settings)
