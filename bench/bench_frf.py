"""Benchmark: modalid H1 estimation against scipy, sdypy-FRF and a bare-rfft floor.

Run ``python3 bench/bench_frf.py`` (a few minutes; ``--help`` for options, ``--full`` for
every method at 600 s). The records are synthetic (``modalid.synth.random_record``: one
force, 1 / 16 / 64 accelerometers of a five-mode structure, 16384 Hz), 10 s long and tiled
(the generator's records are periodic over their length) to 60 s and 600 s. Every method
sees the same samples and the same Welch settings: Hann, nperseg 16384 (df = 1 Hz), 50 %
overlap, H1 and coherence of every output to the force.

- ``modalid``: ``modalid.estimate.estimate_frf`` (threads: all CPUs of the process);
- ``scipy``: a plain loop, ``welch(force)`` once, then ``csd(force, x)`` and ``welch(x)``
  per output (single-threaded, as scipy.signal is);
- ``sdypy``: sdypy-FRF / pyFRF ``FRF(...).get_FRF(frf_form="accelerance")`` and
  ``get_coherence()`` when installed (``pip install sdypy-FRF``; optional, skipped when
  absent or when its estimated memory, about 8x the input, exceeds ``--mem-budget``);
- ``floor``: one windowed ``rfft`` pass over the same overlapped segments of all channels
  and nothing else, two ways: ``scipy.fft.rfft(..., workers=-1)`` on batches of segments,
  and threads running ``numpy.fft.rfft(..., out=...)`` into preallocated buffers; the
  faster is the floor.

Each case (outputs, seconds) runs in a fresh subprocess that builds the input once and runs
the methods interleaved, ``--repeat`` rounds (the order rotating), keeping each method's best
wall time and its CPU time in that run; a busy shared machine thus hits all methods alike.
The peak memory beyond the input is tracemalloc's peak during the first run (numpy reports
its buffers to tracemalloc). 10 s and 60 s records are held in memory; 600 s records stream
from a generator-backed RecordLike holding one 10 s period (the input buffer is one block),
for ``modalid`` and the floors only (one run each) unless ``--full`` (then scipy and sdypy
read a memmapped .npy in ``--tmp``, about 5 GB for 64 outputs).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

FS = 16384.0
NPERSEG = 16384
BASE_SECONDS = 10
METHODS = ("modalid", "scipy", "sdypy", "floor")


def _parse() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--channels", type=int, nargs="+", default=[1, 16, 64],
                        help="numbers of response channels (default 1 16 64)")
    parser.add_argument("--durations", type=int, nargs="+", default=[10, 60, 600],
                        help="record lengths [s] (default 10 60 600)")
    parser.add_argument("--full", action="store_true",
                        help="also run scipy and sdypy at 600 s (memmapped input)")
    parser.add_argument("--repeat", type=int, default=3,
                        help="timing repeats, best of (default 3; 1 for 600 s)")
    parser.add_argument("--mem-budget", type=float, default=5.0,
                        help="skip a case whose estimated memory exceeds this [GB]")
    parser.add_argument("--tmp", default="/tmp/modalid_bench_frf",
                        help="folder for the cached base records and memmaps")
    parser.add_argument("--json", help="also write the results to this JSON file")
    parser.add_argument("--worker", nargs=3, metavar=("METHODS", "CHANNELS", "SECONDS"),
                        help=argparse.SUPPRESS)
    return parser.parse_args()


# -- input records ---------------------------------------------------------------------------

def _model(n_out: int):
    from modalid.synth import ModalModel

    rng = np.random.default_rng(2026)
    f_n = np.array([410.0, 980.0, 1540.0, 2630.0, 3470.0])
    constants = rng.uniform(-0.5, 0.5, size=(5, n_out, 1))
    return ModalModel(f_n=f_n, zeta=np.full(5, 0.02), modal_constants=constants)


def _base_path(folder: Path, n_out: int) -> Path:
    return folder / f"base_{n_out}.npy"


def _make_base(folder: Path, n_out: int) -> None:
    """Write the 10 s base record (force + n_out accelerations) once."""
    from modalid.synth import Noise, random_record

    path = _base_path(folder, n_out)
    if path.exists():
        return
    record = random_record(_model(n_out), fs=FS, duration=BASE_SECONDS, band=(0.0, 6400.0),
                           response_noise=Noise(snr_db=40.0), rng=1)
    np.save(path.with_suffix(".tmp.npy"), record.samples)
    os.replace(path.with_suffix(".tmp.npy"), path)


def _channels(n_out: int):
    from modalid.records import Channel
    from modalid.units import Quantity

    return (
        Channel("force", Quantity.FORCE),
        *(Channel(f"acc{o + 1}", Quantity.ACCELERATION) for o in range(n_out)),
    )


class TiledRecord:
    """A RecordLike repeating a base record, made block by block (nothing stored)."""

    def __init__(self, base: np.ndarray, n_samples: int, channels) -> None:
        self._base = base
        self.channels = channels
        self.fs = FS
        self.n_samples = n_samples

    def blocks(self, n: int) -> Iterator[np.ndarray]:
        period = self._base.shape[1]
        buffer = np.empty((self._base.shape[0], n))
        for start in range(0, self.n_samples, n):
            size = min(n, self.n_samples - start)
            filled = 0
            while filled < size:
                offset = (start + filled) % period
                take = min(size - filled, period - offset)
                buffer[:, filled : filled + take] = self._base[:, offset : offset + take]
                filled += take
            yield buffer[:, :size]


def _tile_into(out: np.ndarray, base: np.ndarray) -> None:
    period = base.shape[1]
    for start in range(0, out.shape[1], period):
        take = min(period, out.shape[1] - start)
        out[:, start : start + take] = base[:, :take]


def _input(folder: Path, n_out: int, seconds: int, method: str, full: bool):
    """The record for one case: in memory (<= 60 s), memmapped or streamed (600 s)."""
    from modalid.records import Record

    base = np.load(_base_path(folder, n_out), mmap_mode="r")
    n = int(seconds * FS)
    if seconds <= 60:
        samples = np.empty((n_out + 1, n))
        _tile_into(samples, base)
        samples.setflags(write=False)  # so that Record keeps it instead of copying it
        return Record(samples, FS, _channels(n_out))
    if method in ("scipy", "sdypy") and full:
        path = folder / f"long_{n_out}_{seconds}.npy"
        if not path.exists():
            mm = np.lib.format.open_memmap(path.with_suffix(".tmp.npy"), mode="w+",
                                           shape=(n_out + 1, n))
            _tile_into(mm, base)
            mm.flush()
            del mm
            os.replace(path.with_suffix(".tmp.npy"), path)
        return Record(np.load(path, mmap_mode="r"), FS, _channels(n_out))
    return TiledRecord(np.array(base), n, _channels(n_out))


# -- methods -----------------------------------------------------------------------------------

def run_modalid(record) -> np.ndarray:
    from modalid.estimate import estimate_frf

    frf = estimate_frf(record, inputs=["force"], nperseg=NPERSEG, overlap=0.5)
    return frf.values[:, 0]


def run_scipy(record) -> np.ndarray:
    import scipy.signal

    x = record.samples
    kwargs = {"fs": FS, "window": "hann", "nperseg": NPERSEG, "noverlap": NPERSEG // 2}
    _, gff = scipy.signal.welch(x[0], **kwargs)
    h1 = np.empty((x.shape[0] - 1, NPERSEG // 2 + 1), dtype=complex)
    coherence = np.empty(h1.shape)
    for o in range(1, x.shape[0]):
        _, gfx = scipy.signal.csd(x[0], x[o], **kwargs)
        _, gxx = scipy.signal.welch(x[o], **kwargs)
        h1[o - 1] = gfx / gff
        coherence[o - 1] = np.abs(gfx) ** 2 / (gff * gxx)
    return h1


def run_sdypy(record) -> np.ndarray:
    import warnings

    import pyFRF

    x = np.asarray(record.samples)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        frf = pyFRF.FRF(int(FS), exc=x[0], resp=x[1:][np.newaxis], window="hann",
                        nperseg=NPERSEG, noverlap=NPERSEG // 2, fft_len=NPERSEG,
                        frf_estimator="H1")
        h1 = frf.get_FRF(frf_form="accelerance")
        frf.get_coherence()
    return h1[:, 0]


def _segments(record, step: int) -> Iterator[np.ndarray]:
    """(n_ch, k, nperseg) views of consecutive segments, carrying across blocks."""
    n = NPERSEG
    if hasattr(record, "samples"):  # in memory: one strided view, no copy
        yield np.lib.stride_tricks.sliding_window_view(record.samples, n, axis=-1)[:, ::step]
        return
    carry = np.empty((len(record.channels), 0))
    for block in record.blocks(max(n, (64 << 20) // (8 * len(record.channels)))):
        c = carry.shape[1]
        starts = np.arange(0, c + block.shape[1] - n + 1, step)
        straddling, inside = starts[starts < c], starts[starts >= c]
        if straddling.size:  # segments starting in the carry: a small joined piece
            joined = np.concatenate([carry, block[:, :n]], axis=1)
            yield np.stack([joined[:, s : s + n] for s in straddling], axis=1)
        if inside.size:
            view = np.lib.stride_tricks.sliding_window_view(block[:, inside[0] - c :], n, axis=-1)
            yield view[:, ::step][:, : inside.size]
        following = int(starts[-1]) + step if starts.size else 0
        carry = (np.array(block[:, following - c :]) if following >= c
                 else np.concatenate([carry[:, following:], block], axis=1))


def run_floor_scipy(record) -> None:
    """The plain floor: ``scipy.fft.rfft(segments * window, workers=-1)`` on batches."""
    import scipy.fft

    window = np.hanning(NPERSEG + 1)[:-1]  # periodic Hann, as scipy.signal.get_window
    batch = max(1, (8 << 20) // (8 * len(record.channels) * NPERSEG))
    for view in _segments(record, NPERSEG // 2):
        for a in range(0, view.shape[1], batch):
            scipy.fft.rfft(view[:, a : a + batch] * window, axis=-1, workers=-1)


def run_floor_threads(record) -> None:
    """The tuned floor: threads windowing tiles of ~2**18 samples into preallocated buffers
    and transforming them with ``numpy.fft.rfft(..., out=...)``, as modalid does."""
    window = np.hanning(NPERSEG + 1)[:-1]
    n_ch = len(record.channels)
    workers = len(os.sched_getaffinity(0))
    rows = min(n_ch, max(1, (1 << 18) // NPERSEG))
    segs = max(1, (1 << 18) // (NPERSEG * rows))
    buffers = [(np.empty((rows, segs, NPERSEG)),
                np.empty((rows, segs, NPERSEG // 2 + 1), dtype=complex))
               for _ in range(workers)]

    def work(w: int, view: np.ndarray, tiles: list[tuple[int, int]]) -> None:
        samples, spectra = buffers[w]
        for r, a in tiles:
            tile = view[r : r + rows, a : a + segs]
            buf = samples[: tile.shape[0], : tile.shape[1]]
            np.multiply(tile, window, out=buf)
            np.fft.rfft(buf, axis=-1, out=spectra[: tile.shape[0], : tile.shape[1]])

    with ThreadPoolExecutor(workers) as pool:
        for view in _segments(record, NPERSEG // 2):
            tiles = [(r, a) for a in range(0, view.shape[1], segs) for r in range(0, n_ch, rows)]
            share = np.linspace(0, len(tiles), workers + 1).round().astype(int)
            futures = [pool.submit(work, w, view, tiles[share[w] : share[w + 1]])
                       for w in range(workers)]
            for future in futures:
                future.result()


# -- worker and driver -------------------------------------------------------------------------

RUNNERS = {"modalid": run_modalid, "scipy": run_scipy, "sdypy": run_sdypy,
           "floor-scipy": run_floor_scipy, "floor-threads": run_floor_threads}


def worker(methods: list[str], n_out: int, seconds: int, args: argparse.Namespace) -> list:
    """Run the methods on one case, interleaved, so a busy machine hits them alike."""
    import tracemalloc

    import scipy.fft  # imported before any timing, as modalid.estimate imports scipy.signal
    import scipy.signal

    import modalid.estimate

    if "sdypy" in methods:
        __import__("pyFRF")
    del scipy, modalid
    folder = Path(args.tmp)
    record = _input(folder, n_out, seconds, "scipy" if "scipy" in methods else "", args.full)
    repeat = 1 if seconds > 60 else args.repeat
    rows = {m: {"method": m, "channels": n_out, "seconds": seconds, "time": np.inf,
                "cpu": np.inf, "input_mb": (n_out + 1) * seconds * FS * 8 / 1e6}
            for m in methods}
    for r in range(repeat):
        for method in methods[r % len(methods):] + methods[: r % len(methods)]:
            if r == 0:  # numpy reports its buffers to tracemalloc: the peak beyond the input
                tracemalloc.start()
            t0, c0 = time.perf_counter(), time.process_time()
            result = RUNNERS[method](record)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            if r == 0:
                rows[method]["peak_extra_mb"] = tracemalloc.get_traced_memory()[1] / 1e6
                tracemalloc.stop()
                if result is not None:  # compare on the excited band, 50 Hz to 6.4 kHz
                    np.save(folder / f"h1_{method}_{n_out}_{seconds}.npy", result[:, 50:6400])
            if wall < rows[method]["time"]:
                rows[method]["time"], rows[method]["cpu"] = wall, cpu
            del result
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024.0
    for row in rows.values():
        row["process_peak_mb"] = peak / 1e6
    return list(rows.values())


def _available(name: str) -> bool:
    try:
        __import__(name)
    except ImportError:
        return False
    return True


def main() -> None:
    args = _parse()
    if args.worker:
        methods, n_out, seconds = args.worker
        print(json.dumps(worker(methods.split(","), int(n_out), int(seconds), args)))
        return
    folder = Path(args.tmp)
    folder.mkdir(parents=True, exist_ok=True)
    for n_out in args.channels:
        _make_base(folder, n_out)
    has_sdypy = _available("pyFRF")
    results = []
    print(f"{'outputs':>7} {'s':>4} {'method':>13} {'time [s]':>9} {'cpu [s]':>8} "
          f"{'peak+ [MB]':>11} {'input [MB]':>10}  note")
    for n_out in args.channels:
        for seconds in args.durations:
            input_gb = (n_out + 1) * seconds * FS * 8 / 1e9
            methods = []
            for method in METHODS:
                note = ""
                if method == "sdypy" and not has_sdypy:
                    note = "not installed"
                elif method in ("scipy", "sdypy") and seconds > 60 and not args.full:
                    note = "skipped (600 s: --full)"
                elif method == "sdypy" and 8 * input_gb > args.mem_budget:
                    note = f"skipped (needs ~{8 * input_gb:.1f} GB)"
                if note:
                    print(f"{n_out:>7} {seconds:>4} {method:>13} {'-':>9} {'-':>8} {'-':>11} "
                          f"{input_gb * 1e3:>10.0f}  {note}")
                else:
                    methods.extend(["floor-scipy", "floor-threads"] if method == "floor"
                                   else [method])
            command = [sys.executable, __file__, "--worker", ",".join(methods), str(n_out),
                       str(seconds), "--repeat", str(args.repeat), "--tmp", args.tmp]
            if args.full:
                command.append("--full")
            done = subprocess.run(command, capture_output=True, text=True, check=False)
            if done.returncode != 0:
                print(f"{n_out:>7} {seconds:>4} failed: {done.stderr.strip().splitlines()[-1:]}")
                continue
            for row in json.loads(done.stdout.strip().splitlines()[-1]):
                results.append(row)
                print(f"{n_out:>7} {seconds:>4} {row['method']:>13} {row['time']:>9.3f} "
                      f"{row['cpu']:>8.3f} {row['peak_extra_mb']:>11.0f} "
                      f"{row['input_mb']:>10.0f}", flush=True)
    agreed = _summary(results, folder)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))
    if not agreed:
        sys.exit("modalid's H1 differs from the scipy loop's by more than 1e-9 (relative)")


def _summary(results: list[dict], folder: Path) -> bool:
    """Print the ratios and agreement; False if modalid and scipy disagree beyond 1e-9."""
    agreed = True
    print("\nratios (time of the other / time of modalid; floor: modalid / the faster floor)")
    print(f"{'outputs':>7} {'s':>4} {'vs scipy':>9} {'vs sdypy':>9} {'/ floor':>8} "
          f"{'max |dH1|/|H1|: scipy':>22} {'sdypy':>8}")
    by_case: dict[tuple[int, int], dict[str, dict]] = {}
    for row in results:
        by_case.setdefault((row["channels"], row["seconds"]), {})[row["method"]] = row
    for (n_out, seconds), rows in sorted(by_case.items()):
        if "modalid" not in rows:
            continue
        ours = rows["modalid"]["time"]

        def ratio(name: str, rows=rows, ours=ours) -> str:
            return f"{rows[name]['time'] / ours:.2f}" if name in rows else "-"

        floors = [rows[f]["time"] for f in ("floor-scipy", "floor-threads") if f in rows]
        floor = f"{ours / min(floors):.2f}" if floors else "-"
        agree = []
        for other in ("scipy", "sdypy"):
            if other not in rows:
                agree.append("-")
                continue
            a = np.load(folder / f"h1_modalid_{n_out}_{seconds}.npy")
            b = np.load(folder / f"h1_{other}_{n_out}_{seconds}.npy")
            difference = float(np.max(np.abs(a - b) / np.abs(b)))
            agree.append(f"{difference:.1e}")
            agreed &= other != "scipy" or difference < 1e-9
        print(f"{n_out:>7} {seconds:>4} {ratio('scipy'):>9} {ratio('sdypy'):>9} {floor:>8} "
              f"{agree[0]:>22} {agree[1]:>8}")
    return agreed


if __name__ == "__main__":
    main()
