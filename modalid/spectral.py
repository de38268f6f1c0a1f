"""Welch auto- and cross-spectral matrices of a record, accumulated segment by segment.

The record is read block by block (:meth:`RecordLike.blocks`); Welch segments may straddle
block boundaries, so the samples of a segment not yet complete are carried over to the next
block. Only a bounded number of segments is held at any time, so the memory used beyond the
block being read does not depend on the length of the record.

Conventions are those of :func:`scipy.signal.csd` and :func:`scipy.signal.welch`:

* periodic windows, as :func:`scipy.signal.get_window` (``fftbins=True``) gives them: Hann
  ``0.5 - 0.5 cos(2 pi k / nperseg)`` (equal to scipy's to rounding, computed here so that
  estimating needs no import of :mod:`scipy.signal`, 0.8 s), rectangular ones;
* each segment is detrended (``"constant"``: its mean removed) before it is windowed;
* ``scaling="density"``: one-sided spectral densities ``2 / (fs * sum(w**2))`` times the
  segment-averaged products (the 0 Hz and, for even ``nperseg``, the Nyquist line are not
  doubled), in [unit_a * unit_b / Hz];
* **conjugation**: a cross spectrum ``G_ab = E[conj(A) * B]``, as ``scipy.signal.csd(a, b)``.
  Hence ``gfx[i, o] = E[conj(F_i) X_o]`` and, for ``x = H f``, ``gfx = gff @ H.T``, so that
  ``H1 = gfx / gff`` (one input) is ``X / F`` with the ``exp(+j omega t)`` convention of
  :mod:`modalid.frf`.

The FFTs of all channels of a segment are computed together and only the spectra needed for
FRF estimation are accumulated: input-input ``gff``, input-output ``gfx``, output auto
``gxx`` and, only on request, output-output ``gxx_full``.
"""

from __future__ import annotations

import functools
import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from itertools import pairwise
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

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

_CHUNK_SAMPLES = 1 << 18  # samples a worker windows and transforms at once (2 MB in and out)
_BLOCK_BYTES = 64 << 20  # default size of the blocks read from the record
_PREFIX = 1024  # samples checked first for a dead (constant) channel
_OWN_SUMS_COST = 0.67  # allocating, zeroing and adding a worker's sums, per segment's FFTs
_SIGNIFICANT = 1e-13  # |rfft(window)| below this fraction of its peak is rounding noise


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
        return _windows(self.window, self.nperseg, self.fs, self.decay_rate,
                        self.force_samples)

    def window_spectra(self) -> tuple[tuple[NDArray[np.complex128], int], ...]:
        """``(rfft(w), lines)`` of the input and of the output window, computed once per
        distinct setting: ``lines`` counts the leading lines where ``rfft(w)`` is not
        rounding noise (2 for Hann, 1 for rect)."""
        return _window_spectra(self.window, self.nperseg, self.fs, self.decay_rate,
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


@functools.lru_cache(maxsize=16)
def _windows(
    name: str, n: int, fs: float, decay_rate: float, force_samples: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Input and output windows of :meth:`WelchSettings.windows`, read-only."""
    if name == "force-exponential":
        exponential = np.exp(-decay_rate * np.arange(n) / fs)
        force = exponential.copy()
        force[force_samples:] = 0.0
    elif name == "hann":
        force = exponential = 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(n) / n)
    else:  # "rect"
        force = exponential = np.ones(n)
    force.setflags(write=False)
    exponential.setflags(write=False)
    return force, exponential


@functools.lru_cache(maxsize=16)
def _window_spectra(
    name: str, n: int, fs: float, decay_rate: float, force_samples: int
) -> tuple[tuple[NDArray[np.complex128], int], ...]:
    """:meth:`WelchSettings.window_spectra`, read-only."""
    out = []
    for window in _windows(name, n, fs, decay_rate, force_samples):
        spectrum = np.fft.rfft(window)
        spectrum.setflags(write=False)
        magnitude = np.abs(spectrum)
        lines = int(np.flatnonzero(magnitude > _SIGNIFICANT * magnitude.max())[-1]) + 1
        out.append((spectrum, lines))
    return tuple(out)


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
    """

    freq: NDArray[np.float64]
    gff: NDArray[np.complex128]
    gfx: NDArray[np.complex128]
    gxx: NDArray[np.float64]
    inputs: tuple[Channel, ...]
    outputs: tuple[Channel, ...]
    settings: WelchSettings
    gxx_full: NDArray[np.complex128] | None = None

    @property
    def n_averages(self) -> int:
        """Number of segments averaged."""
        return self.settings.n_segments


def _default_workers() -> int:
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # not on Linux
        return max(os.cpu_count() or 1, 1)


def _as_slice(positions: Sequence[int]) -> slice | NDArray[np.intp]:
    """A slice when ``positions`` is a contiguous ascending run, else an index array."""
    first = positions[0]
    if list(positions) == list(range(first, first + len(positions))):
        return slice(first, first + len(positions))
    return np.asarray(positions, dtype=np.intp)


def _written_zeros(shape: tuple[int, ...], dtype: type) -> NDArray[Any]:
    """Zeros written out now, unlike ``np.zeros``.

    ``np.zeros`` gets untouched pages from ``calloc``; a read-modify-write (``acc += x``)
    first maps the shared zero page, then copies on write, and with worker threads on
    other CPUs each such copy flushes their TLBs (an inter-processor interrupt, costly on a
    virtual machine: measured at a third of the run time for 16 outputs x 10 s). Writing
    the zeros at allocation takes one ordinary page fault per page instead.
    """
    return np.full(shape, 0, dtype=dtype)


class _Accumulator:
    """Running sums over segments; tasks touching one accumulator write disjoint rows."""

    def __init__(self, n_in: int, n_out: int, n_freq: int, output_cross: bool) -> None:
        self.gff = _written_zeros((n_in, n_in, n_freq), np.complex128)
        self.gff_parts = _written_zeros((n_in, 2 * n_freq), np.float64)  # one input: |F|^2
        self.gfx = _written_zeros((n_in, n_out, n_freq), np.complex128)
        # squares of the interleaved real and imaginary parts; pairs are added at the end
        self.gxx_parts = _written_zeros((n_out, 2 * n_freq), np.float64)
        self.gxx_full = (
            _written_zeros((n_out, n_out, n_freq), np.complex128) if output_cross else None
        )

    def add(self, other: _Accumulator) -> None:
        self.gff += other.gff
        self.gff_parts += other.gff_parts
        self.gfx += other.gfx
        self.gxx_parts += other.gxx_parts
        if self.gxx_full is not None and other.gxx_full is not None:
            self.gxx_full += other.gxx_full


Rows = slice | NDArray[np.intp]


@dataclass(frozen=True, slots=True)
class _BlockSegments:
    """The segments completed by one block: straddling ones first, then a regular run.

    A straddling segment is a list of (piece, offset) with pieces from the carry and the
    block; the regular run holds ``count - len(straddling)`` segments of ``block`` starting
    at ``run_start`` every ``step`` samples, as the read-only view ``run`` (n_run, n_rows,
    nperseg).
    """

    block: NDArray[np.float64]
    straddling: list[list[tuple[NDArray[np.float64], int]]]
    run_start: int
    count: int
    run: NDArray[np.float64]

    def sums(self, rows: Rows, j0: int, j1: int, step: int, hops: int) -> NDArray[np.float64]:
        """Sums of segments ``j0:j1`` over their samples, (j1 - j0, n_rows).

        When the hop divides the segment (``hops = nperseg / step``), each sample is added
        once: sums over hops, then ``hops`` consecutive hop sums per segment.
        """
        block = self.block[rows]
        out = np.zeros((j1 - j0, block.shape[0]))
        n_strad = len(self.straddling)
        for j in range(j0, min(j1, n_strad)):
            for piece, _ in self.straddling[j]:
                out[j - j0] += np.add.reduce(piece[rows], axis=1)
        r0 = max(j0, n_strad)
        if r0 >= j1:
            return out
        n_seg, start = j1 - r0, self.run_start + (r0 - n_strad) * step
        if hops == 0:
            np.einsum("srn->sr", self.run[r0 - n_strad : j1 - n_strad, rows], out=out[r0 - j0 :])
            return out
        samples = block[:, start:]
        hop_view = np.lib.stride_tricks.as_strided(
            samples,
            shape=(samples.shape[0], n_seg + hops - 1, step),
            strides=(samples.strides[0], step * samples.strides[1], samples.strides[1]),
            writeable=False,
        )
        hop_sums = np.einsum("rhn->rh", hop_view)  # einsum: twice as fast as add.reduce
        run_sums = out[r0 - j0 :]
        for i in range(hops):
            run_sums += hop_sums[:, i : i + n_seg].T
        return out


class _Segmenter:
    """Cuts consecutive Welch segments out of a stream of blocks (n_rows, n_block)."""

    def __init__(self, settings: WelchSettings, n_rows: int) -> None:
        self.n = settings.nperseg
        self.step = settings.step
        self.carry = np.empty((n_rows, 0))
        self.position = 0  # absolute index of the first sample of the next block
        self.next_start = 0  # absolute index of the next segment's first sample

    def segments(self, block: NDArray[np.float64], limit: int) -> _BlockSegments:
        """At most ``limit`` segments that end in ``block``; keeps the rest as carry."""
        n, step, n_block = self.n, self.step, block.shape[1]
        carried = self.carry.shape[1]
        end = self.position + n_block
        straddling: list[list[tuple[NDArray[np.float64], int]]] = []
        while len(straddling) < limit and self.next_start < self.position:
            if self.next_start + n > end:
                break
            rel = self.next_start - self.position
            straddling.append([(self.carry[:, carried + rel :], 0), (block[:, : n + rel], -rel)])
            self.next_start += step
        run_start = self.next_start - self.position
        n_run = 0
        if run_start >= 0 and run_start + n <= n_block:
            n_run = min((n_block - n - run_start) // step + 1, limit - len(straddling))
        self.next_start += n_run * step
        keep = self.next_start - self.position
        if keep >= n_block:
            self.carry = np.empty((block.shape[0], 0))
        elif keep >= 0:
            # a read-only block (a Record's samples, a read-only memmap) stays valid: keep a
            # view; a writeable one may be a buffer the reader refills, so copy its tail
            tail = block[:, keep:]
            self.carry = tail if not block.flags.writeable else np.array(tail)
        else:
            self.carry = np.concatenate([self.carry[:, carried + keep :], block], axis=1)
        self.position = end
        start = max(run_start, 0)
        run = np.lib.stride_tricks.as_strided(
            block[:, start:],
            shape=(n_run, block.shape[0], n),
            strides=(step * block.strides[1], block.strides[0], block.strides[1]),
            writeable=False,
        )
        return _BlockSegments(block, straddling, start, len(straddling) + n_run, run)


class _Plan:
    """Windows, buffer sizes and kernels turning segments into running sums."""

    def __init__(
        self,
        settings: WelchSettings,
        n_rows: int,
        in_pos: list[int],
        out_pos: list[int],
        output_cross: bool,
        block_samples: int,
    ) -> None:
        n = settings.nperseg
        self.n, self.step, self.n_freq = n, settings.step, n // 2 + 1
        self.in_rows: list[Rows] = [slice(p, p + 1) for p in in_pos]
        self.n_in, self.n_out = len(in_pos), len(out_pos)
        self.out_rows = _as_slice(out_pos)
        self.output_cross = output_cross
        w_in, w_out = settings.windows()
        self.w_in, self.w_out = w_in, w_out
        self.detrend = settings.detrend == "constant"
        # rfft((x - m) w) = rfft(x w) - m rfft(w): the means are removed in the frequency
        # domain, on the lines where rfft(w) is not rounding noise
        (self.w_in_f, self.k_in), (self.w_out_f, self.k_out) = settings.window_spectra()
        most_per_block = (block_samples + n) // settings.step + 1
        self.sub_batch = int(np.clip(_CHUNK_SAMPLES // (2 * n), 1, most_per_block))
        self.hops = n // self.step if n % self.step == 0 else 0  # hops per segment
        self.chunk_width = (
            self.n_out
            if output_cross  # the output-output matrix needs all outputs at once
            else int(np.clip(_CHUNK_SAMPLES // (self.sub_batch * n), 1, self.n_out))
        )

    def new_accumulator(self) -> _Accumulator:
        return _Accumulator(self.n_in, self.n_out, self.n_freq, self.output_cross)

    def output_chunks(self, start: int, stop: int) -> list[tuple[Rows, slice]]:
        """Row chunks of outputs ``start:stop``: (rows in the block, columns of the sums)."""
        size = self.chunk_width
        chunks: list[tuple[Rows, slice]] = []
        for first in range(start, stop, size):
            last = min(first + size, stop)
            if isinstance(self.out_rows, slice):
                rows: Rows = slice(self.out_rows.start + first, self.out_rows.start + last)
            else:
                rows = self.out_rows[first:last]
            chunks.append((rows, slice(first, last)))
        return chunks

    def new_scratch(self) -> _Scratch:
        return _Scratch(self)

    def _windowed(
        self,
        segs: _BlockSegments,
        rows: Rows,
        j0: int,
        j1: int,
        window: NDArray[np.float64],
        scratch: _Scratch,
        out: NDArray[np.complex128],
    ) -> None:
        """rfft of the windowed segments ``j0:j1`` of ``rows`` into ``out``."""
        buf = scratch.samples[: j1 - j0, : out.shape[1]]
        n_strad = len(segs.straddling)
        for j in range(j0, min(j1, n_strad)):
            for piece, offset in segs.straddling[j]:
                part = piece[rows]
                stop = offset + part.shape[1]
                np.multiply(part, window[offset:stop], out=buf[j - j0, :, offset:stop])
        r0 = max(j0, n_strad)
        if r0 < j1:
            np.multiply(segs.run[r0 - n_strad : j1 - n_strad, rows], window,
                        out=buf[r0 - j0 :])
        np.fft.rfft(buf, axis=-1, out=out)

    def _demean(
        self,
        spectra: NDArray[np.complex128],
        sums: NDArray[np.float64],
        window_spectrum: NDArray[np.complex128],
        lines: int,
    ) -> None:
        """``rfft((x - m) w) = rfft(x w) - m rfft(w)`` on the lines where rfft(w) is not 0."""
        spectra[:, :, :lines] -= (sums / self.n)[:, :, np.newaxis] * window_spectrum[:lines]

    def process(
        self,
        segs: _BlockSegments,
        j0: int,
        j1: int,
        outputs: tuple[int, int],
        acc: _Accumulator,
        with_inputs: bool,
        scratch: _Scratch,
    ) -> None:
        """Add the spectra of segments ``j0:j1`` of ``segs`` for outputs ``lo:hi``."""
        chunks = self.output_chunks(*outputs)
        for p in range(j0, j1, self.sub_batch):
            q = min(p + self.sub_batch, j1)
            spec_in = scratch.spec_in[: q - p]
            for i, rows in enumerate(self.in_rows):
                self._windowed(segs, rows, p, q, self.w_in, scratch, spec_in[:, i : i + 1])
                if self.detrend:
                    sums = segs.sums(rows, p, q, self.step, self.hops)
                    self._demean(spec_in[:, i : i + 1], sums, self.w_in_f, self.k_in)
            if with_inputs and self.n_in == 1:  # |F|^2 in real arithmetic: 2x faster
                parts_in = spec_in.view(np.float64)
                acc.gff_parts += np.einsum("sik,sik->ik", parts_in, parts_in,
                                           out=scratch.gff_parts)
            elif with_inputs:
                acc.gff += np.einsum("sif,sjf->ijf", np.conj(spec_in), spec_in,
                                     out=scratch.gff)
            conj_in = np.conjugate(spec_in, out=spec_in)
            for rows, cols in chunks:
                width = cols.stop - cols.start
                spec = scratch.spec[: q - p, :width]
                if self.detrend:  # sums first: the samples are then in cache for the window
                    sums = segs.sums(rows, p, q, self.step, self.hops)
                self._windowed(segs, rows, p, q, self.w_out, scratch, spec)
                if self.detrend:
                    self._demean(spec, sums, self.w_out_f, self.k_out)
                # conj(F) X segment by segment: numpy's complex multiply and add are SIMD
                # loops, about 1.7x faster than einsum's complex sum of products
                product = scratch.gfx[0, :width]
                for i in range(self.n_in):
                    gfx = acc.gfx[i, cols]
                    for s in range(q - p):
                        np.multiply(conj_in[s, i], spec[s], out=product)
                        np.add(gfx, product, out=gfx)
                parts = spec.view(np.float64)
                gxx = acc.gxx_parts[cols]
                power = np.einsum("sok,sok->ok", parts, parts, out=scratch.gxx[:width])
                np.add(gxx, power, out=gxx)
                if acc.gxx_full is not None:
                    acc.gxx_full += np.einsum("sof,spf->opf", np.conj(spec), spec)


class _Scratch:
    """Work buffers of one worker, allocated once (no page faults in the inner loop)."""

    def __init__(self, plan: _Plan) -> None:
        s, n, n_freq = plan.sub_batch, plan.n, plan.n_freq
        width = max(plan.chunk_width, 1)
        self.samples = np.empty((s, width, n))
        self.spec = np.empty((s, width, n_freq), dtype=np.complex128)
        self.spec_in = np.empty((s, plan.n_in, n_freq), dtype=np.complex128)
        self.gff = np.empty((plan.n_in, plan.n_in, n_freq), dtype=np.complex128)
        self.gff_parts = np.empty((plan.n_in, 2 * n_freq))
        self.gfx = np.empty((plan.n_in, width, n_freq), dtype=np.complex128)
        self.gxx = np.empty((width, 2 * n_freq))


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
        Each thread keeps its own sums, added in a fixed order at the end, so a result
        depends on ``workers`` only through rounding.
    progress : callable, optional
        ``progress(done, total)`` in segments, called after each batch of segments.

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
    row_select = _as_slice(used)
    in_pos = [position[r] for r in in_rows]
    out_pos = [position[r] for r in out_rows]
    n_workers = _default_workers() if workers is None else int(workers)
    if n_workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers!r}")
    if block_samples is None:
        block_samples = max(settings.nperseg, _BLOCK_BYTES // (8 * len(names)))
    if block_samples < 1:
        raise ValueError(f"block_samples must be >= 1, got {block_samples!r}")
    plan = _Plan(settings, len(used), in_pos, out_pos, output_cross, int(block_samples))
    total, alive = _run(
        record, settings, plan, row_select, len(used), n_workers, int(block_samples), progress
    )
    channels = {name: ch for name, ch in zip(names, record.channels, strict=True)}
    for pos in np.flatnonzero(~alive):
        name = names[used[pos]]
        raise ChannelError(name, "is constant (dead channel): no signal to analyse", path)
    return _finish(
        total,
        settings,
        tuple(channels[name] for name in inputs),
        tuple(channels[name] for name in outputs),
        path,
    )


def _run(
    record: RecordLike,
    settings: WelchSettings,
    plan: _Plan,
    row_select: Rows,
    n_rows: int,
    n_workers: int,
    block_samples: int,
    progress: Progress | None,
) -> tuple[_Accumulator, NDArray[np.bool_]]:
    """Stream the record through the plan block by block.

    Each block's work is split over the workers either by segments (one accumulator per
    worker) or by output rows (disjoint rows of one accumulator; every worker transforms
    the inputs), whichever wastes less: uneven segment counts or repeated input FFTs. All
    work on a block ends before the next block is requested, so a ``blocks`` generator may
    reuse its buffer.

    Returns the summed accumulator and which rows varied (are not dead).
    """
    total = settings.n_segments
    work = _Workspace(plan, n_workers)
    segmenter = _Segmenter(settings, n_rows)
    first: NDArray[np.float64] | None = None
    alive = np.zeros(n_rows, dtype=bool)
    done = 0
    # the calling thread runs one task of each block itself: one thread fewer to start
    executor = ThreadPoolExecutor(max_workers=n_workers - 1) if n_workers > 1 else None
    try:
        for raw in record.blocks(block_samples):
            block = np.asarray(raw, dtype=np.float64)[row_select]
            if first is None:
                first = block[:, :1].copy()
            if not alive.all():  # a short prefix settles most channels at once
                alive |= np.any(block[:, :_PREFIX] != first, axis=1)
                for row in np.flatnonzero(~alive):
                    alive[row] = bool(np.any(block[row] != first[row]))
            segs = segmenter.segments(block, total - done)
            if segs.count:
                tasks = _tasks(plan, segs.count, n_workers)
                if executor is None or len(tasks) == 1:
                    for task in tasks:
                        work.run(segs, *task)
                else:
                    futures = [executor.submit(work.run, segs, *task) for task in tasks[1:]]
                    work.run(segs, *tasks[0])
                    for future in futures:
                        future.result()
                done += segs.count
                if progress is not None:
                    progress(done, total)
            if done == total:
                break
    finally:
        if executor is not None:
            executor.shutdown(wait=True, cancel_futures=True)
    if done < total:
        raise InputFileError(
            _path_of(record) or "<record>",
            f"its blocks held fewer samples than n_samples = {record.n_samples}",
        )
    first_acc, *others = [acc for acc in work.accumulators if acc is not None]
    for other in others:
        first_acc.add(other)
    return first_acc, alive


class _Workspace:
    """Accumulators (one per slot) and scratch buffers (one per worker) of a run.

    Each is allocated by the first task that uses it, in that task's worker thread, so
    that the first-touch page faults of the buffers are taken in parallel, and a slot no
    task uses costs nothing. A block's tasks use distinct workers, so a scratch buffer is
    never shared; they share an accumulator slot when the block is split by outputs
    (disjoint rows of it), so its allocation is guarded by the slot's lock.
    """

    def __init__(self, plan: _Plan, n_workers: int) -> None:
        self.plan = plan
        self.accumulators: list[_Accumulator | None] = [None] * n_workers
        self.scratch: list[_Scratch | None] = [None] * n_workers
        self._locks = [threading.Lock() for _ in range(n_workers)]

    def run(
        self,
        segs: _BlockSegments,
        j0: int,
        j1: int,
        outputs: tuple[int, int],
        slot: int,
        with_inputs: bool,
        worker: int,
    ) -> None:
        """One task of :func:`_tasks`: segments ``j0:j1`` of outputs ``lo:hi``."""
        with self._locks[slot]:
            acc = self.accumulators[slot]
            if acc is None:
                acc = self.accumulators[slot] = self.plan.new_accumulator()
        scratch = self.scratch[worker]
        if scratch is None:
            scratch = self.scratch[worker] = self.plan.new_scratch()
        self.plan.process(segs, j0, j1, outputs, acc, with_inputs, scratch)


def _tasks(
    plan: _Plan, n_segments: int, n_workers: int
) -> list[tuple[int, int, tuple[int, int], int, bool, int]]:
    """Work items of a block: segments, outputs lo:hi, accumulator, add gff?, scratch."""
    # extra work of each split, as a fraction of the block's work: splitting by segments
    # leaves workers idle when the count does not divide evenly and gives every worker its
    # own sums (first-touch page faults, then a final add: about 2/3 of the FFT time of one
    # line, per line of sums); splitting by outputs repeats the input FFTs in every worker
    uneven = -(-n_segments // n_workers) * n_workers / n_segments - 1.0
    own_sums = _OWN_SUMS_COST * (n_workers - 1) / n_segments
    repeated = plan.n_in * (n_workers - 1) / (plan.n_in + plan.n_out)
    by_rows = (
        plan.n_out >= n_workers and not plan.output_cross and repeated < uneven + own_sums
    )
    if by_rows:
        bounds = np.linspace(0, plan.n_out, n_workers + 1).round().astype(int)
        return [
            (0, n_segments, (int(a), int(b)), 0, w == 0, w)
            for w, (a, b) in enumerate(pairwise(bounds))
        ]
    bounds = np.linspace(0, n_segments, min(n_workers, n_segments) + 1).round().astype(int)
    return [
        (int(a), int(b), (0, plan.n_out), w, True, w)
        for w, (a, b) in enumerate(pairwise(bounds))
    ]


def _finish(
    total: _Accumulator,
    settings: WelchSettings,
    inputs: tuple[Channel, ...],
    outputs: tuple[Channel, ...],
    path: str | None,
) -> CrossSpectra:
    """Scale the sums to one-sided densities and check them for NaN / inf."""
    scale = settings.density_scale() / settings.n_segments
    total.gff[np.arange(total.gff.shape[0]), np.arange(total.gff.shape[0])] += (
        total.gff_parts[:, 0::2] + total.gff_parts[:, 1::2]
    )
    gff = np.multiply(total.gff, scale, out=total.gff)  # the sums are ours: scale in place
    gfx = np.multiply(total.gfx, scale, out=total.gfx)
    gxx = np.add(total.gxx_parts[:, 0::2], total.gxx_parts[:, 1::2])
    gxx *= scale
    gxx_full = (
        None if total.gxx_full is None
        else np.multiply(total.gxx_full, scale, out=total.gxx_full)
    )
    finite_in = np.isfinite(np.einsum("iif->if", gff)).all(axis=1)
    finite_out = np.isfinite(gxx).all(axis=1)
    for channel, finite in zip(inputs + outputs, [*finite_in, *finite_out], strict=True):
        if not finite:
            raise ChannelError(channel.name, "holds NaN / inf samples", path)
    for array in (gff, gfx, gxx, gxx_full):
        if array is not None:
            array.setflags(write=False)
    return CrossSpectra(
        freq=settings.freq,
        gff=gff,
        gfx=gfx,
        gxx=gxx,
        inputs=inputs,
        outputs=outputs,
        settings=settings,
        gxx_full=gxx_full,
    )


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
