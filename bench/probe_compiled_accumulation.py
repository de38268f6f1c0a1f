"""Probe: how much of the FRF estimate's extra work would a compiled, fused kernel remove?

Beyond the bare windowed FFT pass, an H1 + coherence estimate accumulates ``conj(F) X`` and
``|X|^2`` for every output, line and segment. modalid does it with numpy, in the tiles of
``modalid._welch`` (8 segments x 2 outputs x 16384-point segments): per segment a SIMD
complex multiply and add for the cross sums, one einsum over the tile for the squares. This
probe times that against one fused loop compiled by numba that reads each spectrum once, on
the same tiles, each freshly written by ``numpy.fft.rfft`` as in the estimate, and checks that
both sum alike. It reports nanoseconds per line and segment and what the difference would be
for the benchmark's 16 x 10 s and 64 x 10 s cases (``bench_frf.py``). What numba costs a fresh
process is measured by ``probe_compiled_roots.py``. numba is not a dependency of modalid:
``pip install numba`` to run this; without it the probe says so and exits 2.

Run ``python3 bench/probe_compiled_accumulation.py [--repeat N]``.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

try:
    import numba
except ImportError:  # the probe is about numba: nothing to compare without it
    numba = None

SEGMENTS, OUTPUTS, NPERSEG = 8, 2, 16384  # modalid's tile at 16384-point segments
N_FREQ = NPERSEG // 2 + 1
CASES = {"16 x 10 s": (16, 19), "64 x 10 s": (64, 19)}  # (outputs, segments), 16384 Hz


def _fused(conj_in, spectra, gfx, gxx):
    """``gfx += sum_s conj_in[s] spectra[s]``, ``gxx += sum_s |spectra[s]|^2``, one pass."""
    n_seg, n_out, n_freq = spectra.shape
    for o in range(n_out):
        for s in range(n_seg):
            for f in range(n_freq):
                x = spectra[s, o, f]
                gfx[o, f] += conj_in[s, f] * x
                gxx[o, f] += x.real * x.real + x.imag * x.imag


_fused_compiled = None if numba is None else numba.njit(nogil=True, cache=True)(_fused)


def numpy_accumulate(conj_in, spectra, gfx, gxx_parts, product, power):
    """modalid's numpy accumulation of one tile (``modalid._welch.accumulate``)."""
    for s in range(spectra.shape[0]):
        np.multiply(conj_in[s], spectra[s], out=product)
        np.add(gfx, product, out=gfx)
    parts = spectra.view(np.float64)
    np.add(gxx_parts, np.einsum("sok,sok->ok", parts, parts, out=power), out=gxx_parts)


def time_per_line(accumulate, repeat: int, rng) -> float:
    """Best time [ns] per line and segment over ``repeat`` tiles, each freshly transformed."""
    samples = rng.standard_normal((SEGMENTS, OUTPUTS, NPERSEG))
    spectra = np.empty((SEGMENTS, OUTPUTS, N_FREQ), dtype=complex)
    conj_in = np.conj(np.fft.rfft(rng.standard_normal((SEGMENTS, NPERSEG)), axis=-1))
    best = np.inf
    for _ in range(repeat):
        np.fft.rfft(samples, axis=-1, out=spectra)  # as in the estimate: the tile just written
        start = time.perf_counter()
        accumulate(conj_in, spectra)
        best = min(best, time.perf_counter() - start)
    return best * 1e9 / (SEGMENTS * OUTPUTS * N_FREQ)


def time_fft_per_line(repeat: int, rng) -> float:
    """Best time [ns] per line and segment of the tile's rfft itself, for scale."""
    samples = rng.standard_normal((SEGMENTS, OUTPUTS, NPERSEG))
    spectra = np.empty((SEGMENTS, OUTPUTS, N_FREQ), dtype=complex)
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        np.fft.rfft(samples, axis=-1, out=spectra)
        best = min(best, time.perf_counter() - start)
    return best * 1e9 / (SEGMENTS * OUTPUTS * N_FREQ)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=200, help="tiles timed (best of)")
    args = parser.parse_args()
    if numba is None:
        print("numba is not installed: pip install numba to run this probe", file=sys.stderr)
        sys.exit(2)
    rng = np.random.default_rng(0)
    gfx = np.zeros((OUTPUTS, N_FREQ), dtype=complex)
    gxx_parts = np.zeros((OUTPUTS, 2 * N_FREQ))
    product = np.empty((OUTPUTS, N_FREQ), dtype=complex)
    power = np.empty((OUTPUTS, 2 * N_FREQ))
    gfx_c = np.zeros((OUTPUTS, N_FREQ), dtype=complex)
    gxx_c = np.zeros((OUTPUTS, N_FREQ))

    spectra = np.fft.rfft(rng.standard_normal((SEGMENTS, OUTPUTS, NPERSEG)), axis=-1)
    conj_in = np.conj(np.fft.rfft(rng.standard_normal((SEGMENTS, NPERSEG)), axis=-1))
    numpy_accumulate(conj_in, spectra, gfx, gxx_parts, product, power)
    _fused_compiled(conj_in, spectra, gfx_c, gxx_c)  # compiles (or loads from the cache)
    gxx = gxx_parts[:, 0::2] + gxx_parts[:, 1::2]
    agree = max(float(np.max(np.abs(gfx_c - gfx) / np.max(np.abs(gfx)))),
                float(np.max(np.abs(gxx_c - gxx) / np.max(gxx))))

    t_numpy = time_per_line(
        lambda c, x: numpy_accumulate(c, x, gfx, gxx_parts, product, power), args.repeat, rng)
    t_fused = time_per_line(lambda c, x: _fused_compiled(c, x, gfx_c, gxx_c), args.repeat, rng)
    t_fft = time_fft_per_line(args.repeat, rng)
    print(f"tile {SEGMENTS} segments x {OUTPUTS} outputs x {N_FREQ} lines; numba "
          f"{numba.__version__}; ns per line and segment, best of {args.repeat}:")
    print(f"  numpy accumulation (modalid):  {t_numpy:5.2f}")
    print(f"  numba fused loop:              {t_fused:5.2f}  ({t_numpy / t_fused:.1f}x less)")
    print(f"  for scale, one rfft of a tile: {t_fft:5.2f}")
    print(f"  largest relative difference of the sums: {agree:.1e}")
    for name, (n_out, n_seg) in CASES.items():
        saved = (t_numpy - t_fused) * 1e-9 * n_out * n_seg * N_FREQ
        print(f"  {name}: {saved * 1e3:.1f} ms less work over all workers")


if __name__ == "__main__":
    main()
