"""Welch auto- and cross-spectral matrices of a record, accumulated segment by segment.

The record is read block by block (:meth:`RecordLike.blocks`); Welch segments may straddle
block boundaries. Only a bounded number of segments is held at any time, so the memory used
beyond the block being read does not depend on the length of the record. The engine (the
segments, threads and running sums) is :mod:`modalid._welch`.

Conventions are those of :func:`scipy.signal.csd` and :func:`scipy.signal.welch`:

* periodic windows, as :func:`scipy.signal.get_window` (``fftbins=True``) gives them: Hann
  ``0.5 - 0.5 cos(2 pi k / nperseg)`` (equal to scipy's to rounding), rectangular ones;
* each segment is detrended (``"constant"``: its mean removed) before it is windowed;
* ``scaling="density"``: one-sided spectral densities ``2 / (fs * sum(w**2))`` times the
  segment-averaged products (the 0 Hz and, for even ``nperseg``, the Nyquist line are not
  doubled), in [unit_a * unit_b / Hz];
* **conjugation**: a cross spectrum ``G_ab = E[conj(A) * B]``, as ``scipy.signal.csd(a, b)``.
  Hence ``gfx[i, o] = E[conj(F_i) X_o]`` and, for ``x = H f``, ``gfx = gff @ H.T``, so that
  ``H1 = gfx / gff`` (one input) is ``X / F`` with the ``exp(+j omega t)`` convention of
  :mod:`modalid.frf`.

Only the spectra needed for FRF estimation are accumulated: input-input ``gff``,
input-output ``gfx``, output auto ``gxx`` and, only on request, output-output ``gxx_full``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from modalid import _welch
from modalid._validate import as_complex_array, as_float_array
from modalid.errors import ChannelError, InputFileError
from modalid.records import Channel, RecordLike

__all__ = [
    "CrossSpectra",
    "ForceExponentialWindow",
    "WelchSettings",
    "average_spectra",
    "cross_spectra",
    "welch_settings",
]

WindowName = Literal["hann", "rect", "boxcar", "force-exponential"]
Detrend = Literal["constant", "none"]
Progress = Callable[[int, int], None]

_BLOCK_BYTES = 64 << 20  # default size of the blocks read from the record


@dataclass(frozen=True, slots=True)
class ForceExponentialWindow:
    """Window pair of an impact (hammer) test.

    The responses get an exponential window ``exp(-decay_rate * t)``, ``t`` from the segment
    start [s]. The inputs get a force (transient) window, 1 for ``force_duration`` and 0
    after it, times the same exponential.

    Parameters
    ----------
    decay_rate : float, optional
        ``sigma_w = 1 / tau`` [1/s]. Default: the rate at which the window falls to
        ``end_value`` at the last sample of the segment.
    end_value : float
        Value of the exponential at the last sample when ``decay_rate`` is not given,
        in (0, 1]. Default 0.01.
    force_duration : float, optional
        Length of the force window [s] from the segment start. Default: 5 % of the segment.

    Notes
    -----
    Multiplying both force and response by ``exp(-sigma_w t)`` makes the windowed FRF
    exactly the FRF of the system with every pole shifted by ``-sigma_w``: each mode gains a
    damping ratio ``sigma_w / omega_n`` (to first order), which modal fits subtract
    (``FRF.window_decay_rate``). Applying the exponential to the response only would bias
    the FRF by the force pulse length instead.
    """

    decay_rate: float | None = None
    end_value: float = 0.01
    force_duration: float | None = None

    def __post_init__(self) -> None:
        if self.decay_rate is not None and not (
            np.isfinite(self.decay_rate) and self.decay_rate >= 0
        ):
            raise ValueError(f"decay_rate must be >= 0 [1/s], got {self.decay_rate!r}")
        if not (np.isfinite(self.end_value) and 0 < self.end_value <= 1):
            raise ValueError(f"end_value must be in (0, 1], got {self.end_value!r}")
        if self.force_duration is not None and not (
            np.isfinite(self.force_duration) and self.force_duration > 0
        ):
            raise ValueError(f"force_duration must be > 0 [s], got {self.force_duration!r}")


@dataclass(frozen=True, slots=True)
class WelchSettings:
    """Resolved Welch settings of one estimate.

    Parameters
    ----------
    fs : float
        Sampling rate [Hz].
    nperseg : int
        Segment length [samples]; the line spacing is ``fs / nperseg`` [Hz].
    noverlap : int
        Samples shared by consecutive segments.
    window : {"hann", "rect", "force-exponential"}
        Window name (``"boxcar"`` is stored as ``"rect"``).
    detrend : {"constant", "none"}
        Per-segment detrending before windowing.
    n_segments : int
        Number of segments averaged.
    decay_rate : float
        Exponential-window decay rate ``sigma_w`` [1/s]; 0 for other windows.
    force_samples : int
        Length of the force window [samples] (``nperseg`` for other windows).
    """

    fs: float
    nperseg: int
    noverlap: int
    window: str
    detrend: Detrend
    n_segments: int
    decay_rate: float = 0.0
    force_samples: int = 0

    @property
    def step(self) -> int:
        """Hop between segment starts [samples]."""
        return self.nperseg - self.noverlap

    @property
    def df(self) -> float:
        """Line spacing ``fs / nperseg`` [Hz]."""
        return self.fs / self.nperseg

    @property
    def freq(self) -> NDArray[np.float64]:
        """One-sided frequency axis [Hz], ``nperseg // 2 + 1`` lines from 0 Hz."""
        return np.fft.rfftfreq(self.nperseg, d=1.0 / self.fs)

    def windows(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Window of the input channels and of the output channels, each (nperseg,).

        Read-only arrays, computed once per distinct setting.
        """
        return _welch.windows(self.window, self.nperseg, self.fs, self.decay_rate,
                              self.force_samples)

    def density_scale(self) -> NDArray[np.float64]:
        """Factor from segment-averaged ``conj(A) B`` to one-sided density, per line.

        ``2 / (fs * sum(w**2))`` with ``w`` the output window, not doubled at 0 Hz nor, for
        even ``nperseg``, at the Nyquist line (``scipy.signal.csd``, ``scaling="density"``).
        """
        _, window = self.windows()
        scale = np.full(self.nperseg // 2 + 1, 2.0 / (self.fs * float(np.sum(window**2))))
        scale[0] /= 2.0
        if self.nperseg % 2 == 0:
            scale[-1] /= 2.0
        return scale

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form for provenance (``Source.settings``)."""
        return {
            "fs": self.fs,
            "nperseg": self.nperseg,
            "noverlap": self.noverlap,
            "df": self.df,
            "window": self.window,
            "detrend": self.detrend,
            "n_segments": self.n_segments,
            "window_decay_rate": self.decay_rate,
            "force_window_samples": self.force_samples,
        }


def _default_nperseg(fs: float, n_samples: int) -> int:
    """Largest power of two not above ``fs`` (df >= 1 Hz) nor ``n_samples / 8``."""
    limit = max(2.0, min(fs, n_samples / 8.0))
    return int(2 ** np.floor(np.log2(limit)))


def welch_settings(
    fs: float,
    n_samples: int,
    *,
    window: WindowName | ForceExponentialWindow = "hann",
    nperseg: int | None = None,
    df: float | None = None,
    overlap: float | None = None,
    detrend: Detrend | None = None,
    n_averages: int | None = None,
    path: str | None = None,
) -> WelchSettings:
    """Resolve and check the Welch settings for a record of ``n_samples`` at ``fs``.

    Parameters
    ----------
    fs : float
        Sampling rate [Hz].
    n_samples : int
        Record length [samples].
    window : {"hann", "rect", "boxcar", "force-exponential"} or ForceExponentialWindow
        Segment window; ``"force-exponential"`` means ``ForceExponentialWindow()``.
    nperseg : int, optional
        Segment length [samples].
    df : float, optional
        Line spacing [Hz]; ``nperseg = round(fs / df)``. Not together with ``nperseg``.
        Default when neither is given: the largest power of two not above ``fs`` (so
        ``df >= 1 Hz``) nor a eighth of the record.
    overlap : float, optional
        Fraction of a segment shared with the next, in [0, 1); ``noverlap =
        floor(overlap * nperseg)``. Default 0.5 for Hann, 0 for the rectangular window
        (whole periods of a periodic excitation need no overlap) and for the
        force-exponential window (one impact per segment).
    detrend : {"constant", "none"}, optional
        Default ``"constant"`` (as scipy) except ``"none"`` for the force-exponential
        window, where removing a segment mean would spread an offset over the free decay.
    n_averages : int, optional
        Use at most this many segments (from the start of the record).
    path : str, optional
        File named in errors.

    Raises
    ------
    ValueError
        If both ``nperseg`` and ``df`` are given, or a value is out of range.
    InputFileError
        If the record is shorter than one segment.
    """
    if nperseg is not None and df is not None:
        raise ValueError("give nperseg or df, not both")
    fs = float(fs)
    if df is not None:
        if not (np.isfinite(df) and df > 0):
            raise ValueError(f"df must be a positive frequency [Hz], got {df!r}")
        nperseg = max(round(fs / df), 1)
    elif nperseg is None:
        nperseg = _default_nperseg(fs, n_samples)
    if int(nperseg) != nperseg or nperseg < 2:
        raise ValueError(f"nperseg must be an integer >= 2, got {nperseg!r}")
    nperseg = int(nperseg)
    where = path if path is not None else "<record>"
    if n_samples < nperseg:
        raise InputFileError(
            where,
            f"record of {n_samples} samples ({n_samples / fs:g} s) is shorter than one "
            f"segment of {nperseg} samples (df = {fs / nperseg:g} Hz)",
        )
    name, spec = _window_name(window)
    if overlap is None:
        overlap = 0.5 if name == "hann" else 0.0
    if not (np.isfinite(overlap) and 0.0 <= overlap < 1.0):
        raise ValueError(f"overlap must be in [0, 1), got {overlap!r}")
    noverlap = int(overlap * nperseg)
    if detrend is None:
        detrend = "none" if name == "force-exponential" else "constant"
    if detrend not in ("constant", "none"):
        raise ValueError(f"detrend must be 'constant' or 'none', got {detrend!r}")
    step = nperseg - noverlap
    n_segments = (n_samples - nperseg) // step + 1
    if n_averages is not None:
        if int(n_averages) != n_averages or n_averages < 1:
            raise ValueError(f"n_averages must be a positive integer, got {n_averages!r}")
        n_segments = min(n_segments, int(n_averages))
    decay_rate, force_samples = 0.0, nperseg
    if spec is not None:
        if spec.decay_rate is not None:
            decay_rate = float(spec.decay_rate)
        else:
            decay_rate = -np.log(spec.end_value) * fs / (nperseg - 1)
        duration = 0.05 * nperseg / fs if spec.force_duration is None else spec.force_duration
        force_samples = int(min(max(round(duration * fs), 1), nperseg))
    return WelchSettings(
        fs=fs,
        nperseg=nperseg,
        noverlap=noverlap,
        window=name,
        detrend=detrend,
        n_segments=n_segments,
        decay_rate=float(decay_rate),
        force_samples=force_samples,
    )


def _window_name(
    window: WindowName | ForceExponentialWindow,
) -> tuple[str, ForceExponentialWindow | None]:
    if isinstance(window, ForceExponentialWindow):
        return "force-exponential", window
    names = {"hann": "hann", "rect": "rect", "boxcar": "rect", "force-exponential": None}
    if window not in names:
        raise ValueError(
            f"unknown window {window!r} (use 'hann', 'rect', 'boxcar', 'force-exponential' "
            "or a ForceExponentialWindow)"
        )
    if window == "force-exponential":
        return "force-exponential", ForceExponentialWindow()
    return str(names[window]), None


@dataclass(frozen=True, slots=True)
class CrossSpectra:
    """Segment-averaged one-sided spectral densities of inputs and outputs.

    Parameters
    ----------
    freq : ndarray, shape (n_freq,)
        Frequency axis [Hz].
    gff : ndarray of complex, shape (n_in, n_in, n_freq)
        ``gff[i, j] = E[conj(F_i) F_j]``, Hermitian in (i, j) [N^2/Hz].
    gfx : ndarray of complex, shape (n_in, n_out, n_freq)
        ``gfx[i, o] = E[conj(F_i) X_o]`` [N * unit_o / Hz].
    gxx : ndarray, shape (n_out, n_freq)
        Output auto-spectra ``E[|X_o|^2]`` [unit_o^2 / Hz].
    inputs, outputs : tuple of Channel
        The channels, in the order of the axes above.
    settings : WelchSettings
        How the spectra were computed.
    gxx_full : ndarray of complex, shape (n_out, n_out, n_freq), optional
        Output cross-spectral matrix ``E[conj(X_o) X_p]``, only when requested.

    The arrays are read-only copies of the ones given (finite, of matching shapes).
    """

    freq: NDArray[np.float64]
    gff: NDArray[np.complex128]
    gfx: NDArray[np.complex128]
    gxx: NDArray[np.float64]
    inputs: tuple[Channel, ...]
    outputs: tuple[Channel, ...]
    settings: WelchSettings
    gxx_full: NDArray[np.complex128] | None = None

    def __post_init__(self) -> None:
        freq = as_float_array(self.freq, "freq", ndim=1)
        n_in, n_out = len(self.inputs), len(self.outputs)
        arrays = {
            "freq": freq,
            "gff": as_complex_array(self.gff, "gff", ndim=3),
            "gfx": as_complex_array(self.gfx, "gfx", ndim=3),
            "gxx": as_float_array(self.gxx, "gxx", ndim=2),
        }
        shapes = {"gff": (n_in, n_in), "gfx": (n_in, n_out), "gxx": (n_out,)}
        if self.gxx_full is not None:
            arrays["gxx_full"] = as_complex_array(self.gxx_full, "gxx_full", ndim=3)
            shapes["gxx_full"] = (n_out, n_out)
        for name, leading in shapes.items():
            if arrays[name].shape != (*leading, freq.size):
                raise ValueError(f"{name} has shape {arrays[name].shape}, expected "
                                 f"{(*leading, freq.size)} ({n_in} inputs, {n_out} outputs)")
        for name, array in arrays.items():
            object.__setattr__(self, name, array)
        object.__setattr__(self, "inputs", tuple(self.inputs))
        object.__setattr__(self, "outputs", tuple(self.outputs))

    @classmethod
    def _owning(cls, **values: Any) -> CrossSpectra:
        """An instance holding the given arrays themselves, set read-only, not copies.

        For :func:`cross_spectra` only, whose arrays are buffers of its own that nothing
        else references: the instance becomes their only owner. Every field is given.
        """
        spectra = object.__new__(cls)
        for field in fields(cls):
            value = values[field.name]
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
            object.__setattr__(spectra, field.name, value)
        return spectra

    @property
    def n_averages(self) -> int:
        """Number of segments averaged."""
        return self.settings.n_segments


def cross_spectra(
    record: RecordLike,
    inputs: Sequence[str],
    outputs: Sequence[str],
    *,
    window: WindowName | ForceExponentialWindow = "hann",
    nperseg: int | None = None,
    df: float | None = None,
    overlap: float | None = None,
    detrend: Detrend | None = None,
    n_averages: int | None = None,
    output_cross: bool = False,
    block_samples: int | None = None,
    workers: int | None = None,
    progress: Progress | None = None,
) -> CrossSpectra:
    """Welch spectral matrices of ``inputs`` and ``outputs``, read from ``record`` in blocks.

    Parameters
    ----------
    record : RecordLike
        Any object with ``channels``, ``fs`` [Hz], ``n_samples`` and ``blocks(n)``
        (:class:`modalid.records.Record`, a memmapped or generator-backed record).
    inputs, outputs : sequence of str
        Channel names of the inputs (loads) and outputs (responses); disjoint.
    window, nperseg, df, overlap, detrend, n_averages
        See :func:`welch_settings`.
    output_cross : bool
        Also accumulate the output-output matrix ``gxx_full`` (n_out^2 lines of memory;
        needed only by H2 with several inputs).
    block_samples : int, optional
        Samples per block read from the record. Default: about 64 MB per block, and at
        least one segment.
    workers : int, optional
        Threads computing FFTs and sums; default: the CPUs available to the process.
        When the segments are split over the threads, each keeps its own sums, added in a
        fixed order at the end, so a result depends on ``workers`` only through rounding.
    progress : callable, optional
        ``progress(done, total)`` in segments, called after each block that completes some.

    Returns
    -------
    CrossSpectra

    Raises
    ------
    ChannelError
        If a channel is missing, constant (dead) or holds NaN / inf samples, naming the
        record's file where known.
    InputFileError
        If the record is shorter than one segment.
    ValueError
        If the settings are inconsistent (see :func:`welch_settings`).
    """
    path = _path_of(record)
    names = [ch.name for ch in record.channels]
    in_rows = [_row(names, name, path) for name in inputs]
    out_rows = [_row(names, name, path) for name in outputs]
    if not in_rows or not out_rows:
        raise ValueError("need at least one input and one output channel")
    if set(in_rows) & set(out_rows) or len(set(in_rows)) < len(in_rows) or len(
        set(out_rows)
    ) < len(out_rows):
        raise ValueError("inputs and outputs must be distinct channels, each named once")
    settings = welch_settings(
        record.fs,
        record.n_samples,
        window=window,
        nperseg=nperseg,
        df=df,
        overlap=overlap,
        detrend=detrend,
        n_averages=n_averages,
        path=path,
    )
    used = sorted(set(in_rows) | set(out_rows))
    position = {row: i for i, row in enumerate(used)}
    n_workers = _welch.default_workers() if workers is None else int(workers)
    if n_workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers!r}")
    if block_samples is None:
        block_samples = max(settings.nperseg, _BLOCK_BYTES // (8 * len(names)))
    if block_samples < 1:
        raise ValueError(f"block_samples must be >= 1, got {block_samples!r}")
    plan = _welch.Plan.of(settings, [position[r] for r in in_rows],
                          [position[r] for r in out_rows], output_cross)
    sums, alive = _welch.stream(record, settings, plan, _welch.as_rows(used), len(used),
                                n_workers, int(block_samples), progress, path)
    for pos in np.flatnonzero(~alive):
        raise ChannelError(names[used[pos]], "is constant (dead channel): no signal to analyse",
                           path)
    gff, gfx, gxx, gxx_full = _welch.densities(sums, settings)
    channels = dict(zip(names, record.channels, strict=True))
    in_channels = tuple(channels[name] for name in inputs)
    out_channels = tuple(channels[name] for name in outputs)
    finite = [*np.isfinite(np.einsum("iif->if", gff)).all(axis=1),
              *np.isfinite(gxx).all(axis=1)]
    for channel, ok in zip(in_channels + out_channels, finite, strict=True):
        if not ok:
            raise ChannelError(channel.name, "holds NaN / inf samples", path)
    return CrossSpectra._owning(freq=settings.freq, gff=gff, gfx=gfx, gxx=gxx,
                                inputs=in_channels, outputs=out_channels, settings=settings,
                                gxx_full=gxx_full)


def _path_of(record: RecordLike) -> str | None:
    source = getattr(record, "source", None)
    return None if source is None else getattr(source, "path", None)


def _row(names: list[str], name: str, path: str | None) -> int:
    try:
        return names.index(name)
    except ValueError:
        raise ChannelError(
            name, f"no such channel (channels: {', '.join(names)})", path
        ) from None


def average_spectra(spectra: Sequence[CrossSpectra]) -> CrossSpectra:
    """Average the spectra of repeated runs of one test, weighted by their segment counts.

    Parameters
    ----------
    spectra : sequence of CrossSpectra
        From :func:`cross_spectra` on records with the same channels, sampling rate,
        segment length and window.

    Returns
    -------
    CrossSpectra
        ``sum(n_i G_i) / sum(n_i)`` for every matrix; ``settings.n_segments = sum(n_i)``.

    Raises
    ------
    ValueError
        If the spectra differ in channels, rate, segment length or window.
    """
    if not spectra:
        raise ValueError("no spectra to average")
    first = spectra[0]
    for other in spectra[1:]:
        same = (
            other.inputs == first.inputs
            and other.outputs == first.outputs
            and other.settings.fs == first.settings.fs
            and other.settings.nperseg == first.settings.nperseg
            and other.settings.window == first.settings.window
            and other.settings.decay_rate == first.settings.decay_rate
            and (other.gxx_full is None) == (first.gxx_full is None)
        )
        if not same:
            raise ValueError(
                "records to average must share channels, sampling rate, segment length and "
                f"window ({first.settings.to_dict()} vs {other.settings.to_dict()})"
            )
    weights = np.array([s.n_averages for s in spectra], dtype=float)
    weights /= weights.sum()

    def mean(name: str) -> Any:
        if getattr(first, name) is None:
            return None
        return sum(w * getattr(s, name) for w, s in zip(weights, spectra, strict=True))

    settings = replace(first.settings, n_segments=int(sum(s.n_averages for s in spectra)))
    return replace(first, gff=mean("gff"), gfx=mean("gfx"), gxx=mean("gxx"),
                   gxx_full=mean("gxx_full"), settings=settings)
