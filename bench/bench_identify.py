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

``--sizes`` runs the real-size cases instead, each once per seed, in one process: (i) one SISO
accelerance of 50 000 lines (six modes, 0-1000 Hz at 0.02 Hz, fitted over 65-1000 Hz), (ii) a
1 x 3 roving-hammer set of 1000 lines (six modes), (iii) 12 outputs x 2 inputs, 8000 lines
(eight modes). modalid runs its *default* fit (``fit_mdof(frf, band)``: pLSCF, orders
adapted to the band up to 60, automatic selection, refinement), and the same without the
refinement (``refine=False``); sdypy-EMA runs LSCF at the same orders 2..60
(``pol_order_high=30``), is given the true frequencies and fits LSFD. It prints the wall
times (after one untimed run of each tool, so imports and first calls are not counted), their
ratio and the RMS errors of f_n and zeta over the modes and seeds.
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
from dataclasses import replace
from functools import partial


def _parse() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--orders", type=int, nargs="+", default=[40, 100],
                        help="sdypy pol_order_high values P (orders 2..2P); default 40 100")
    parser.add_argument("--seeds", type=int, default=5, help="noise realisations (default 5)")
    parser.add_argument("--repeat", type=int, default=3, help="timing repeats (best of)")
    parser.add_argument("--threads", default="1", help="BLAS threads (default 1)")
    parser.add_argument("--sizes", action="store_true",
                        help="the real-size cases (i)-(iii) of the module docstring instead")
    return parser.parse_args()


ARGS = _parse()
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = ARGS.threads

import numpy as np  # noqa: E402
from six_modes import BAND, F_N, SNR_DB, ZETA, noisy_frf, system  # noqa: E402

from modalid.identify import fit_mdof  # noqa: E402
from modalid.synth import ModalModel  # noqa: E402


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


def run_sdypy(frf, pol_order_high, band=BAND, f_n=F_N):
    from sdypy import EMA

    values = frf.values.reshape(-1, frf.freq.size)
    with warnings.catch_warnings(), contextlib.redirect_stderr(io.StringIO()):
        warnings.simplefilter("ignore")
        model = EMA.Model(frf=values, freq=frf.freq, lower=band[0], upper=band[1],
                          pol_order_high=pol_order_high, frf_form="accelerance")
        model.get_poles(show_progress=False)
        model.select_closest_poles(list(f_n))
        model.get_constants(method="lsfd")
    return np.asarray(model.nat_freq, dtype=float), np.asarray(model.nat_xi, dtype=float)


def _beam_model(f_n, zeta, outputs, inputs, n_points=14):
    f_n, zeta = np.asarray(f_n, float), np.asarray(zeta, float)
    x = (np.arange(n_points) + 0.5) / n_points
    shapes = np.sin(np.outer(x, np.arange(1, f_n.size + 1)) * np.pi)
    return ModalModel(f_n, zeta, np.einsum("or,ir->roi", shapes[outputs], shapes[inputs]))


def _noisy(model, freq, seed):
    frf = model.frf(freq, quantity="accelerance")
    rng = np.random.default_rng(seed)
    rms = np.sqrt(np.mean(np.abs(frf.values) ** 2, axis=-1, keepdims=True))
    sigma = rms * 10 ** (-SNR_DB / 20)
    noise = sigma * (rng.standard_normal(frf.values.shape)
                     + 1j * rng.standard_normal(frf.values.shape)) / np.sqrt(2)
    return replace(frf, values=frf.values + noise)


SIZES = (
    ("(i) SISO, 50k lines",
     _beam_model([120.0, 260.0, 410.0, 590.0, 760.0, 930.0],
                 [0.01, 0.008, 0.012, 0.01, 0.015, 0.01], [2], [5]),
     np.linspace(0.0, 1000.0, 50_001), (65.0, 1000.0)),
    ("(ii) 1 x 3 roving, 1k lines",
     _beam_model([110.0, 240.0, 385.0, 520.0, 700.0, 880.0],
                 [0.02, 0.015, 0.012, 0.018, 0.02, 0.01], [1], [0, 4, 8]),
     np.arange(0.0, 1000.5, 1.0), (20.0, 1000.0)),
    ("(iii) 12 x 2, 8k lines",
     _beam_model([180.0, 420.0, 700.0, 1050.0, 1500.0, 2050.0, 2700.0, 3400.0],
                 [0.015, 0.012, 0.01, 0.014, 0.012, 0.016, 0.02, 0.015],
                 list(range(1, 13)), [0, 7]),
     np.arange(0.0, 4000.0, 0.5), (100.0, 3900.0)),
)


def _matched(found_f, found_z, truth):
    f, z = np.full(truth.size, np.nan), np.full(truth.size, np.nan)
    for k, f0 in enumerate(truth):
        j = int(np.argmin(np.abs(found_f - f0)))
        if abs(found_f[j] - f0) < 0.01 * f0:
            f[k], z[k] = found_f[j], found_z[j]
    return f, z


def main_sizes(have_sdypy: bool) -> None:
    """The real-size cases: default modalid fit against sdypy-EMA at equal orders."""
    print(f"real sizes, {SNR_DB:.0f} dB noise, {ARGS.seeds} seed(s), BLAS threads "
          f"{ARGS.threads}; modalid default fit_mdof, sdypy-EMA LSCF orders 2..60 + LSFD")
    print(f"{'case':<28} {'tool':<10} {'wall [s]':>9} {'RMS f_n [%]':>12} "
          f"{'RMS zeta [%]':>13} {'missed':>7} {'spurious':>9}")
    warm = _noisy(SIZES[1][1], SIZES[1][2], 0)  # imports and first-call costs, untimed
    fit_mdof(warm, SIZES[1][3])
    if have_sdypy:
        run_sdypy(warm, 30, band=SIZES[1][3], f_n=SIZES[1][1].f_n)
    for name, model, freq, band in SIZES:
        rows = {}
        for seed in range(ARGS.seeds):
            frf = _noisy(model, freq, seed)
            start = time.perf_counter()
            fit = fit_mdof(frf, band)
            seconds = time.perf_counter() - start
            f, z = _matched(fit.f_n, fit.zeta, model.f_n)
            rows.setdefault("modalid", []).append(
                (seconds, f, z, fit.n_modes - int(np.sum(~np.isnan(f)))))
            start = time.perf_counter()
            plain = fit_mdof(frf, band, refine=False)
            seconds = time.perf_counter() - start
            f, z = _matched(plain.f_n, plain.zeta, model.f_n)
            rows.setdefault("no refine", []).append(
                (seconds, f, z, plain.n_modes - int(np.sum(~np.isnan(f)))))
            if have_sdypy:
                start = time.perf_counter()
                sf, sz = run_sdypy(frf, 30, band=band, f_n=model.f_n)
                seconds = time.perf_counter() - start
                f, z = _matched(sf, sz, model.f_n)
                rows.setdefault("sdypy-EMA", []).append((seconds, f, z, 0))
        summary = {}
        for tool, runs in rows.items():
            wall = float(np.median([r[0] for r in runs]))
            err_f = np.array([(r[1] - model.f_n) / model.f_n for r in runs])
            err_z = np.array([(r[2] - model.zeta) / model.zeta for r in runs])
            rms_f = float(np.sqrt(np.nanmean(err_f**2)) * 100)
            rms_z = float(np.sqrt(np.nanmean(err_z**2)) * 100)
            missed = int(np.sum(np.isnan(err_f)))
            spurious = sum(r[3] for r in runs)
            summary[tool] = (wall, rms_f, rms_z)
            print(f"{name:<28} {tool:<10} {wall:>9.3f} {rms_f:>12.5f} {rms_z:>13.4f} "
                  f"{missed:>7d} {spurious:>9d}")
        if "sdypy-EMA" in summary:
            mine, ref = summary["modalid"], summary["sdypy-EMA"]
            print(f"{'':<28} ratio: sdypy-EMA / modalid wall time {ref[0] / mine[0]:.2f}x; "
                  f"accuracy equal or better: {mine[1] <= ref[1] and mine[2] <= ref[2]}")
            plain = summary["no refine"]
            print(f"{'':<28} without refinement: {ref[0] / plain[0]:.2f}x; accuracy equal or "
                  f"better: {plain[1] <= ref[1] and plain[2] <= ref[2]}")
    sys.stdout.flush()


def main() -> None:
    try:
        import sdypy.EMA  # noqa: F401

        have_sdypy = True
    except ImportError:
        have_sdypy = False
        print("sdypy-EMA not installed: modalid only (pip install sdypy-EMA to compare)")
    if ARGS.sizes:
        main_sizes(have_sdypy)
        return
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
