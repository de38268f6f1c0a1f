"""Benchmark: modalid MDOF identification against sdypy-EMA (LSCF + LSFD) on the same FRFs.

Run ``python3 bench/bench_identify.py`` (``--help`` for options). The test system is the one
of ``tests/modalid/test_mdof.py``: six modes (two of them 3 % apart), six accelerometers, two
shakers, accelerance 0-4 kHz at 1 Hz, complex Gaussian noise at 40 dB below each FRF's RMS.
For every seed and model-order range both tools see the same FRFs:

- sdypy-EMA: ``Model(pol_order_high=P).get_poles()`` (LSCF, orders 2, 4, ..., 2P), then
  ``select_closest_poles(true frequencies)`` (it is *given* the answer) and
  ``get_constants("lsfd")``;
- modalid: ``fit_mdof(method="lscf", orders=range(2, 2P + 1, 2))`` (the same orders, the same
  common-denominator estimator) with no frequencies given, with and without the final
  variable-projection refinement; and pLSCF with orders 1..P (the same number of poles).

It prints the per-mode RMS errors of f_n and zeta over the seeds and the wall time (best of
``--repeat`` runs per FRF, median over the seeds).
sdypy-EMA is optional (``pip install sdypy-EMA``); without it only modalid runs. BLAS runs on
one thread by default (``--threads``), which makes timings repeatable on a shared machine and
treats both tools alike.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import sys
import time
import warnings
from functools import partial


def _parse() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--orders", type=int, nargs="+", default=[40, 100],
                        help="sdypy pol_order_high values P (orders 2..2P); default 40 100")
    parser.add_argument("--seeds", type=int, default=5, help="noise realisations (default 5)")
    parser.add_argument("--repeat", type=int, default=3, help="timing repeats (best of)")
    parser.add_argument("--threads", default="1", help="BLAS threads (default 1)")
    return parser.parse_args()


ARGS = _parse()
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = ARGS.threads

import numpy as np  # noqa: E402
from six_modes import BAND, F_N, SNR_DB, ZETA, noisy_frf, system  # noqa: E402

from modalid.identify import fit_mdof  # noqa: E402


def timed(function, repeat: int):
    times, result = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return result, float(np.min(times))


def run_modalid(frf, orders, method, refine):
    fit = fit_mdof(frf, BAND, method=method, orders=orders, refine=refine)
    f, z = np.full(F_N.size, np.nan), np.full(F_N.size, np.nan)
    for k, f0 in enumerate(F_N):  # match each true mode to the nearest identified one
        j = int(np.argmin(np.abs(fit.f_n - f0)))
        if abs(fit.f_n[j] - f0) < 0.01 * f0:
            f[k], z[k] = fit.f_n[j], fit.zeta[j]
    return f, z


def run_sdypy(frf, pol_order_high):
    from sdypy import EMA

    values = frf.values.reshape(-1, frf.freq.size)
    with warnings.catch_warnings(), contextlib.redirect_stderr(io.StringIO()):
        warnings.simplefilter("ignore")
        model = EMA.Model(frf=values, freq=frf.freq, lower=BAND[0], upper=BAND[1],
                          pol_order_high=pol_order_high, frf_form="accelerance")
        model.get_poles(show_progress=False)
        model.select_closest_poles(list(F_N))
        model.get_constants(method="lsfd")
    return np.asarray(model.nat_freq, dtype=float), np.asarray(model.nat_xi, dtype=float)


def main() -> None:
    try:
        import sdypy.EMA  # noqa: F401

        have_sdypy = True
    except ImportError:
        have_sdypy = False
        print("sdypy-EMA not installed: modalid only (pip install sdypy-EMA to compare)")
    model = system()
    frfs = [noisy_frf(model, seed) for seed in range(ARGS.seeds)]
    print(f"system: {F_N.size} modes, 6 outputs x 2 inputs, accelerance 0-4000 Hz at 1 Hz, "
          f"{SNR_DB:.0f} dB noise, band {BAND[0]:g}-{BAND[1]:g} Hz, {ARGS.seeds} seeds, "
          f"BLAS threads {ARGS.threads}")
    for p in ARGS.orders:
        lscf_orders = tuple(range(2, 2 * p + 1, 2))
        plscf_orders = tuple(range(1, p + 1))
        runs = {
            "modalid lscf": partial(run_modalid, orders=lscf_orders, method="lscf",
                                    refine=False),
            "modalid lscf+refine": partial(run_modalid, orders=lscf_orders, method="lscf",
                                           refine=True),
            "modalid plscf+refine": partial(run_modalid, orders=plscf_orders, method="plscf",
                                            refine=True),
        }
        if have_sdypy:
            runs["sdypy-EMA lscf+lsfd"] = partial(run_sdypy, pol_order_high=p)
        print(f"\n== model orders 2..{2 * p} (sdypy pol_order_high={p}; pLSCF orders "
              f"1..{p} x 2 inputs) ==")
        results = {}
        for name, run in runs.items():
            errors_f, errors_z, times = [], [], []
            for frf in frfs:
                (f, z), seconds = timed(lambda run=run, frf=frf: run(frf), ARGS.repeat)
                errors_f.append((f - F_N) / F_N)
                errors_z.append((z - ZETA) / ZETA)
                times.append(seconds)
            rms_f = np.sqrt(np.nanmean(np.square(errors_f), axis=0)) * 100
            rms_z = np.sqrt(np.nanmean(np.square(errors_z), axis=0)) * 100
            missed = int(np.sum(np.isnan(errors_f)))
            results[name] = (rms_f, rms_z, float(np.median(times)), missed)
        header = "tool".ljust(22) + "".join(f"{f:>9.1f}" for f in F_N) + "   wall [s]  missed"
        for label, index in (("RMS f_n error [%]", 0), ("RMS zeta error [%]", 1)):
            print(f"{label} per mode (Hz):")
            print("  " + header)
            for name, row in results.items():
                cells = "".join(f"{v:9.4f}" if index == 0 else f"{v:9.3f}" for v in row[index])
                print(f"  {name.ljust(22)}{cells}   {row[2]:8.3f}  {row[3]:6d}")
        if have_sdypy:
            reference = results["sdypy-EMA lscf+lsfd"]
            for name, row in results.items():
                if name.startswith("sdypy"):
                    continue
                better = bool(np.all(row[0] <= reference[0]) and np.all(row[1] <= reference[1]))
                print(f"  {name}: {reference[2] / row[2]:.1f}x less wall time than sdypy-EMA; "
                      f"f_n and zeta errors <= sdypy-EMA on every mode: {better}")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
