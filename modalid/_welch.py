"""Welch engine behind :func:`modalid.spectral.cross_spectra` (private).

The record arrives block by block. :class:`Segmenter` cuts the Welch segments out of the
blocks as *runs*: a 2-D array (n_rows, n_samples) whose segment ``j`` starts at sample
``j * step``, seen as the strided view (n_segments, n_rows, nperseg) without a copy. A
segment that straddles two blocks is copied, with the other straddling ones, into a short
joint array, the first run of the block. :func:`accumulate` windows and transforms the
segments of a run and adds their products to running sums (:class:`Sums`); :func:`stream`
hands the runs to worker threads and :func:`densities` scales the sums to one-sided
densities. The conventions are those stated in :mod:`modalid.spectral`.

:func:`reference_cross_spectra` is the same estimate in plain numpy (every segment at once,
one rfft, one average, memory proportional to the record); the tests hold the engine to it
and to :func:`scipy.signal.csd`.

Three choices here go beyond the plain computation:

* threads: numpy's FFT and ufuncs release the GIL, so the segments (or the outputs) of a
  block are split over threads (the FFT pass scales about 1.6-1.8x on two cores);
* tiles: a thread windows and transforms at most ``TILE_SAMPLES`` samples at once, into
  buffers reused from tile to tile, so that its working memory (about 4 MB) does not grow
  with the block size and stays in the CPU cache;
* the mean of a segment is removed from its spectrum, ``rfft((x - m) w) = rfft(x w) - m
  rfft(w)``, on the few lines where ``rfft(w)`` is not rounding noise, instead of from its
  samples: exact, one pass over the samples fewer, and every other line is the transform
  of the samples as they are.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from itertools import pairwise
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from modalid.errors import InputFileError

if TYPE_CHECKING:
    from modalid.records import RecordLike
    from modalid.spectral import WelchSettings

Rows = slice | NDArray[np.intp]

TILE_SAMPLES = 1 << 18  # samples a thread windows and transforms at once (2 MB in and out)
PREFIX = 1024  # samples checked first for a dead (constant) channel
SIGNIFICANT = 1e-13  # |rfft(window)| below this fraction of its peak is rounding noise


@functools.lru_cache(maxsize=16)
def windows(
    name: str, n: int, fs: float, decay_rate: float, force_samples: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Read-only input and output windows (n,) of :meth:`WelchSettings.windows`.

    The periodic Hann window is written out (it equals ``scipy.signal.get_window("hann",
    n)`` to 1e-15) so that an estimate does not import :mod:`scipy.signal`, whose import
    takes longer than ``modalid frf`` spends on a bundled record.
    """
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


def default_workers() -> int:
    """The CPUs available to the process."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # not on Linux
        return max(os.cpu_count() or 1, 1)


def as_rows(positions: Sequence[int]) -> Rows:
    """A slice when ``positions`` is a contiguous ascending run (a view), else an index
    array (a copy)."""
    first = positions[0]
    if list(positions) == list(range(first, first + len(positions))):
        return slice(first, first + len(positions))
    return np.asarray(positions, dtype=np.intp)


def segment_view(samples: NDArray[np.float64], count: int, n: int, step: int
                 ) -> NDArray[np.float64]:
    """Read-only view (count, n_rows, n) of the segments of a run, every ``step`` samples."""
    return np.lib.stride_tricks.as_strided(
        samples,
        shape=(count, samples.shape[0], n),
        strides=(step * samples.strides[1], samples.strides[0], samples.strides[1]),
        writeable=False,
    )


class Segmenter:
    """Cuts consecutive Welch segments out of a stream of blocks (n_rows, n_block)."""

    def __init__(self, n: int, step: int, n_rows: int) -> None:
        self.n, self.step = n, step
        self.carry = np.empty((n_rows, 0))  # samples next_start:position, when it is earlier
        self.position = 0  # absolute index of the first sample of the next block
        self.next_start = 0  # absolute index of the next segment's first sample

    def runs(self, block: NDArray[np.float64], limit: int
             ) -> list[tuple[NDArray[np.float64], int]]:
        """The runs ``(samples, count)`` of at most ``limit`` segments ending in ``block``.

        The samples of segments not yet complete are kept for the next block: a view of a
        read-only block (a Record's samples stay valid), a copy of a writeable one (a reader
        may refill its buffer).
        """
        n, step = self.n, self.step
        start, end = self.next_start, self.position + block.shape[1]
        runs = []
        carried = self.carry.shape[1]
        if carried:  # segments starting in the carry and ending in this block
            count = min(-(-carried // step), limit, max((end - start - n) // step + 1, 0))
            if count:
                head = block[:, : (count - 1) * step + n - carried]
                runs.append((np.concatenate([self.carry, head], axis=1), count))
        else:
            count = 0
        rel = start + count * step - self.position  # next segment in the block, if >= 0
        if rel >= 0 and rel + n <= block.shape[1] and count < limit:
            in_block = min((block.shape[1] - n - rel) // step + 1, limit - count)
            runs.append((block[:, rel:], in_block))
            count += in_block
        self.next_start = start + count * step
        keep = self.next_start - self.position
        if keep < 0:
            self.carry = np.concatenate([self.carry[:, carried + keep :], block], axis=1)
        else:
            tail = block[:, keep:]
            self.carry = tail if not block.flags.writeable else np.array(tail)
        self.position = end
        return runs


class Sums:
    """Running sums over segments of one worker (or of disjoint outputs of several).

    One input's ``|F|^2`` and every output's ``|X|^2`` are sums of the squares of the
    interleaved real and imaginary parts (``parts``), in real arithmetic; each pair is
    added when the sums are scaled.
    """

    def __init__(self, n_in: int, n_out: int, n_freq: int, output_cross: bool) -> None:
        self.gff = np.zeros((n_in, n_in, n_freq), dtype=np.complex128)
        self.gff_parts = np.zeros((n_in, 2 * n_freq))  # one input only
        self.gfx = np.zeros((n_in, n_out, n_freq), dtype=np.complex128)
        self.gxx_parts = np.zeros((n_out, 2 * n_freq))
        self.gxx_full = (
            np.zeros((n_out, n_out, n_freq), dtype=np.complex128) if output_cross else None
        )

    def add(self, other: Sums) -> None:
        self.gff += other.gff
        self.gff_parts += other.gff_parts
        self.gfx += other.gfx
        self.gxx_parts += other.gxx_parts
        if self.gxx_full is not None and other.gxx_full is not None:
            self.gxx_full += other.gxx_full


@dataclass(frozen=True, slots=True)
class Plan:
    """What :func:`accumulate` needs: rows, windows and their spectra, tile sizes."""

    n: int
    step: int
    in_rows: Rows
    out_rows: Rows
    n_in: int
    n_out: int
    output_cross: bool
    detrend: bool
    w_in: NDArray[np.float64]
    w_out: NDArray[np.float64]
    w_in_f: NDArray[np.complex128]  # rfft of the window, on its significant lines
    w_out_f: NDArray[np.complex128]
    batch: int  # segments per tile
    width: int  # outputs per tile

    @classmethod
    def of(cls, settings: WelchSettings, in_pos: list[int], out_pos: list[int],
           output_cross: bool) -> Plan:
        n = settings.nperseg
        w_in, w_out = settings.windows()
        batch = max(TILE_SAMPLES // (2 * n), 1)
        width = (
            len(out_pos)
            if output_cross  # the output-output matrix needs all outputs at once
            else int(np.clip(TILE_SAMPLES // (batch * n), 1, len(out_pos)))
        )
        return cls(
            n=n, step=settings.step, in_rows=as_rows(in_pos), out_rows=as_rows(out_pos),
            n_in=len(in_pos), n_out=len(out_pos), output_cross=output_cross,
            detrend=settings.detrend == "constant", w_in=w_in, w_out=w_out,
            w_in_f=_significant_lines(w_in), w_out_f=_significant_lines(w_out),
            batch=batch, width=width,
        )

    @property
    def n_freq(self) -> int:
        return self.n // 2 + 1

    def new_sums(self) -> Sums:
        return Sums(self.n_in, self.n_out, self.n_freq, self.output_cross)

    def spectra(self, segments: NDArray[np.float64], window: NDArray[np.float64],
                window_f: NDArray[np.complex128], buffer: NDArray[np.float64],
                out: NDArray[np.complex128]) -> NDArray[np.complex128]:
        """``rfft`` of the windowed segments (s, r, n) into ``out`` (the leading (s, r) of
        it; ``buffer`` holds the windowed samples), their means removed if detrended."""
        count, rows = segments.shape[:2]
        windowed = np.multiply(segments, window, out=buffer[:count, :rows])
        spectra = np.fft.rfft(windowed, axis=-1, out=out[:count, :rows])
        if self.detrend:
            means = np.sum(segments, axis=-1) / self.n
            spectra[:, :, : window_f.size] -= means[:, :, np.newaxis] * window_f
        return spectra


def _significant_lines(window: NDArray[np.float64]) -> NDArray[np.complex128]:
    """``rfft(window)`` up to its last line above rounding noise (2 lines for Hann, 1 for
    rect, most of them for the force-exponential windows)."""
    spectrum = np.fft.rfft(window)
    magnitude = np.abs(spectrum)
    return spectrum[: np.flatnonzero(magnitude > SIGNIFICANT * magnitude.max())[-1] + 1]


def accumulate(plan: Plan, segments: NDArray[np.float64], first: int, stop: int,
               outputs: tuple[int, int], sums: Sums, with_inputs: bool) -> None:
    """Add the spectral products of segments ``first:stop`` (of the view (n_seg, n_rows,
    n)) for outputs ``lo:hi`` to ``sums``; the input products too if ``with_inputs``.

    The tiles are transformed in buffers allocated once per call (fresh memory would cost
    as much as the transforms: page faults).
    """
    lo, hi = outputs
    batch_size, width = min(plan.batch, stop - first), min(plan.width, hi - lo)
    buffer = np.empty((batch_size, max(width, plan.n_in), plan.n))
    spec_buffer = np.empty((batch_size, width, plan.n_freq), dtype=np.complex128)
    in_buffer = np.empty((batch_size, plan.n_in, plan.n_freq), dtype=np.complex128)
    product = np.empty((width, plan.n_freq), dtype=np.complex128)
    for p in range(first, stop, plan.batch):
        batch = segments[p : min(p + plan.batch, stop)]
        spec_in = plan.spectra(batch[:, plan.in_rows], plan.w_in, plan.w_in_f, buffer,
                               in_buffer)
        if with_inputs and plan.n_in == 1:
            parts = spec_in.view(np.float64)
            sums.gff_parts += np.einsum("sik,sik->ik", parts, parts)
        elif with_inputs:
            sums.gff += np.einsum("sif,sjf->ijf", np.conj(spec_in), spec_in)
        conj_in = np.conjugate(spec_in, out=spec_in)
        for a in range(lo, hi, plan.width):
            b = min(a + plan.width, hi)
            if isinstance(plan.out_rows, slice):
                rows: Rows = slice(plan.out_rows.start + a, plan.out_rows.start + b)
            else:
                rows = plan.out_rows[a:b]
            spec = plan.spectra(batch[:, rows], plan.w_out, plan.w_out_f, buffer, spec_buffer)
            # conj(F) X segment by segment: numpy's complex multiply and add
            for i in range(plan.n_in):
                gfx = sums.gfx[i, a:b]
                for s in range(spec.shape[0]):
                    np.multiply(conj_in[s, i], spec[s], out=product[: b - a])
                    np.add(gfx, product[: b - a], out=gfx)
            parts = spec.view(np.float64)
            sums.gxx_parts[a:b] += np.einsum("sok,sok->ok", parts, parts)
            if sums.gxx_full is not None:
                sums.gxx_full += np.einsum("sof,spf->opf", np.conj(spec), spec)


Task = tuple[int, int, tuple[int, int], int, bool]  # segments, outputs, sums slot, inputs?


def tasks(plan: Plan, count: int, n_workers: int) -> list[Task]:
    """The split of a run over the workers.

    By outputs when every worker gets at least as many outputs as there are inputs (each
    worker then repeats the input transforms, but all add into one set of sums, and the
    result does not depend on the number of workers); else by segments, each worker into
    its own sums, added in a fixed order at the end.
    """
    if not plan.output_cross and plan.n_out >= plan.n_in * n_workers:
        bounds = np.linspace(0, plan.n_out, n_workers + 1).round().astype(int)
        return [(0, count, (int(a), int(b)), 0, w == 0)
                for w, (a, b) in enumerate(pairwise(bounds))]
    bounds = np.linspace(0, count, min(n_workers, count) + 1).round().astype(int)
    return [(int(a), int(b), (0, plan.n_out), w, True)
            for w, (a, b) in enumerate(pairwise(bounds))]


def stream(
    record: RecordLike,
    settings: WelchSettings,
    plan: Plan,
    row_select: Rows,
    n_rows: int,
    n_workers: int,
    block_samples: int,
    progress: Callable[[int, int], None] | None,
    path: str | None,
) -> tuple[Sums, NDArray[np.bool_]]:
    """Stream the record through ``plan`` block by block.

    All work on a block ends before the next block is requested, so a ``blocks``
    generator may reuse its buffer. Returns the summed sums and which of the ``n_rows``
    selected rows varied (are not dead).
    """
    total, done = settings.n_segments, 0
    segmenter = Segmenter(plan.n, plan.step, n_rows)
    liveness = _Liveness(n_rows)
    slots: dict[int, Sums] = {}  # one per worker that sums segments of its own
    executor = ThreadPoolExecutor(max_workers=n_workers) if n_workers > 1 else None
    try:
        for raw in record.blocks(block_samples):
            block = np.asarray(raw, dtype=np.float64)[row_select]
            liveness.update(block)
            before = done
            for samples, count in segmenter.runs(block, total - done):
                _accumulate_run(plan, segment_view(samples, count, plan.n, plan.step), slots,
                                n_workers, executor)
                done += count
            if progress is not None and done > before:
                progress(done, total)
            if done == total:
                break
    finally:
        if executor is not None:
            executor.shutdown(wait=True, cancel_futures=True)
    if done < total:
        raise InputFileError(
            path or "<record>",
            f"its blocks held fewer samples than n_samples = {record.n_samples}",
        )
    summed, *others = [slots[slot] for slot in sorted(slots)]
    for other in others:
        summed.add(other)
    return summed, liveness.alive


def _accumulate_run(plan: Plan, segments: NDArray[np.float64], slots: dict[int, Sums],
                    n_workers: int, executor: ThreadPoolExecutor | None) -> None:
    """Accumulate the segments of one run, its tasks (:func:`tasks`) on the executor."""
    work = tasks(plan, segments.shape[0], n_workers)
    for task in work:
        if task[3] not in slots:
            slots[task[3]] = plan.new_sums()

    def run(task: Task) -> None:
        j0, j1, outputs, slot, with_inputs = task
        accumulate(plan, segments, j0, j1, outputs, slots[slot], with_inputs)

    if executor is None or len(work) == 1:
        for task in work:
            run(task)
    else:
        list(executor.map(run, work))


class _Liveness:
    """Which rows have varied so far: a row that never does is a dead channel."""

    def __init__(self, n_rows: int) -> None:
        self.first: NDArray[np.float64] | None = None
        self.alive = np.zeros(n_rows, dtype=bool)

    def update(self, block: NDArray[np.float64]) -> None:
        if self.first is None:
            self.first = block[:, :1].copy()
        if not self.alive.all():  # a short prefix settles most channels at once
            self.alive |= np.any(block[:, :PREFIX] != self.first, axis=1)
            for row in np.flatnonzero(~self.alive):
                self.alive[row] = bool(np.any(block[row] != self.first[row]))


def densities(
    sums: Sums, settings: WelchSettings
) -> tuple[NDArray[np.complex128], NDArray[np.complex128], NDArray[np.float64],
           NDArray[np.complex128] | None]:
    """``gff, gfx, gxx, gxx_full``: the sums scaled to one-sided densities, in place."""
    scale = settings.density_scale() / settings.n_segments
    diagonal = np.arange(sums.gff.shape[0])
    sums.gff[diagonal, diagonal] += sums.gff_parts[:, 0::2] + sums.gff_parts[:, 1::2]
    gff = np.multiply(sums.gff, scale, out=sums.gff)
    gfx = np.multiply(sums.gfx, scale, out=sums.gfx)
    gxx = np.add(sums.gxx_parts[:, 0::2], sums.gxx_parts[:, 1::2])
    gxx *= scale
    gxx_full = (
        None if sums.gxx_full is None
        else np.multiply(sums.gxx_full, scale, out=sums.gxx_full)
    )
    return gff, gfx, gxx, gxx_full


def reference_cross_spectra(
    samples: NDArray[np.float64],
    settings: WelchSettings,
    inputs: Sequence[int],
    outputs: Sequence[int],
) -> dict[str, NDArray[Any]]:
    """The Welch estimate of :func:`modalid.spectral.cross_spectra`, one shot, plainly.

    Parameters
    ----------
    samples : ndarray, shape (n_channels, n_samples)
        The whole record.
    settings : WelchSettings
        The resolved settings.
    inputs, outputs : sequence of int
        Rows of the inputs and of the outputs.

    Returns
    -------
    dict
        ``gff``, ``gfx``, ``gxx`` and ``gxx_full`` as in :class:`CrossSpectra`.
    """
    n, step, count = settings.nperseg, settings.step, settings.n_segments
    starts = step * np.arange(count)
    segments = samples[:, starts[:, np.newaxis] + np.arange(n)]  # (channel, segment, n)
    if settings.detrend == "constant":
        segments = segments - segments.mean(axis=-1, keepdims=True)
    w_in, w_out = settings.windows()
    f = np.fft.rfft(segments[list(inputs)] * w_in, axis=-1)  # (i, s, line)
    x = np.fft.rfft(segments[list(outputs)] * w_out, axis=-1)  # (o, s, line)
    scale = settings.density_scale() / count
    return {
        "gff": np.einsum("isf,jsf->ijf", np.conj(f), f) * scale,
        "gfx": np.einsum("isf,osf->iof", np.conj(f), x) * scale,
        "gxx": np.sum(np.abs(x) ** 2, axis=1) * scale,
        "gxx_full": np.einsum("osf,psf->opf", np.conj(x), x) * scale,
    }
