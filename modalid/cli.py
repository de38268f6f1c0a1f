"""The ``modalid`` command line: ``info``, ``frf``, ``fit``, ``identify``.

The only module of :mod:`modalid` that prints. Any :class:`~modalid.errors.ModalidError` (and
an unreadable file) becomes one line on stderr and exit code 2; warnings are shown as one
line each.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from modalid import __version__
from modalid._cliargs import CliParser, integer, one_line_warnings, output_folder, real
from modalid.errors import CommandLineError, InputFileError, ModalidError
from modalid.units import Quantity

__all__ = ["main"]

EXIT_ERROR = 2
EXIT_PARTIAL = 1


def _fmt(value: float, digits: int = 4) -> str:
    return f"{value:.{digits}g}"


def _coherent_band(frf: Any, level: float = 0.9) -> tuple[float, float] | None:
    """Widest frequency range [Hz] over which every output's coherence stays >= ``level``."""
    if frf.coherence is None:
        return None
    good = np.all(frf.coherence >= level, axis=0).astype(np.int8)
    if not good.any():
        return None
    edges = np.flatnonzero(np.diff(np.concatenate(([0], good, [0]))))
    starts, stops = edges[::2], edges[1::2]
    widest = int(np.argmax(stops - starts))
    return float(frf.freq[starts[widest]]), float(frf.freq[stops[widest] - 1])


# -- info -----------------------------------------------------------------------------------
def _skipped(source: Any) -> list[dict[str, Any]]:
    """The sets a reader skipped, as JSON-ready entries."""
    skipped = source.skipped if source is not None else ()
    return [{"set": index, "reason": reason} for index, reason in skipped]


def _json_number(value: Any) -> Any:
    """A float as itself when finite, else None (JSON has no NaN / inf)."""
    return value if not isinstance(value, float) or np.isfinite(value) else None


def _info_record(path: Path, *, strict: bool = False) -> dict[str, Any]:
    from modalid.io.read import holds_frf, read_frf, read_record
    from modalid.quality import assess_quality

    try:
        record = read_record(path, strict=strict)
    except ModalidError as record_error:
        try:
            frf = read_frf(path, strict=strict)
        except ModalidError as frf_error:
            raise (frf_error if holds_frf(path) else record_error) from None
        return {
            "file": str(path),
            "kind": "frf",
            "quantity": frf.quantity.value,
            "estimator": frf.estimator,
            "n_lines": int(frf.freq.size),
            "f_min": float(frf.freq[0]),
            "f_max": float(frf.freq[-1]),
            "df": frf.df,
            "outputs": list(frf.output_names),
            "inputs": list(frf.input_names),
            "coherent_band": _coherent_band(frf),
            "sha256": frf.source.sha256 if frf.source else None,
            "skipped": _skipped(frf.source),
            "units": {"f_min": "Hz", "f_max": "Hz", "df": "Hz", "coherent_band": "Hz"},
        }
    quality = assess_quality(record)
    channels = []
    for channel, stats in zip(record.channels, quality.channels, strict=True):
        entry = {key: _json_number(value) for key, value in stats.to_dict().items()}
        entry.update(
            quantity=channel.quantity.value,
            sensitivity=channel.sensitivity,
            node=channel.node,
            direction=channel.direction,
        )
        channels.append(entry)
    return {
        "file": str(path),
        "kind": "record",
        "fs": record.fs,
        "n_samples": record.n_samples,
        "duration": record.duration,
        "pod_length": record.pod_length,
        "sha256": record.source.sha256 if record.source else None,
        "channels": channels,
        "flags": sorted({flag for stats in quality.channels for flag in stats.flags}),
        "skipped": _skipped(record.source),
        "units": {"fs": "Hz", "duration": "s", "pod_length": "m"},
    }


def _print_skipped(info: dict[str, Any]) -> None:
    for entry in info["skipped"]:
        print(f"  skipped set {entry['set']}: {entry['reason']}")


def _print_info(info: dict[str, Any]) -> None:
    digest = (info.get("sha256") or "")[:12]
    print(f"{info['file']}  [{info['kind']}, sha256 {digest}...]")
    if info["kind"] == "frf":
        print(
            f"  {info['quantity']} FRF ({info['estimator']}), {info['n_lines']} lines "
            f"{_fmt(info['f_min'])}-{_fmt(info['f_max'])} Hz, df {_fmt(info['df'])} Hz"
        )
        print(f"  outputs: {', '.join(info['outputs'])}; inputs: {', '.join(info['inputs'])}")
        band = info["coherent_band"]
        if band is not None:
            print(f"  coherence >= 0.9 over {_fmt(band[0])}-{_fmt(band[1])} Hz")
        _print_skipped(info)
        return
    length = info["pod_length"]
    pod = f", pod length {length * 1e3:.2f} mm" if length else ", pod length unknown"
    print(
        f"  fs {_fmt(info['fs'], 8)} Hz, {info['n_samples']} samples, "
        f"{info['duration']:.4g} s{pod}"
    )
    header = f"  {'channel':<12} {'quantity':<13} {'unit':<7} {'rms':>10} {'peak':>10} "
    print(header + f"{'mean':>10}  flags")
    for ch in info["channels"]:
        flags = ", ".join(ch["flags"]) or "ok"
        rms, peak, mean = (float("nan") if ch[key] is None else ch[key]
                           for key in ("rms", "peak", "mean"))
        print(
            f"  {ch['name']:<12} {ch['quantity']:<13} {ch['unit']:<7} {rms:>10.4g} "
            f"{peak:>10.4g} {mean:>10.3g}  {flags}"
        )
    _print_skipped(info)


def _cmd_info(args: argparse.Namespace) -> int:
    infos = [_info_record(Path(path), strict=args.strict) for path in args.files]
    if args.json:
        print(json.dumps(infos if len(infos) > 1 else infos[0], indent=2, allow_nan=False,
                         default=str))
    else:
        for info in infos:
            _print_info(info)
    flagged = any(info.get("flags") for info in infos)
    return EXIT_PARTIAL if (flagged and args.strict) else 0


# -- parser ---------------------------------------------------------------------------------
Command = Callable[[argparse.Namespace], int]


def _parser() -> argparse.ArgumentParser:
    parser = CliParser(
        prog="modalid",
        description="Experimental modal analysis: records -> FRFs -> modal parameters -> "
        "pod stiffness table.\nFrequencies in Hz, pod lengths in mm on the command line, SI "
        "in the files. Exit codes: 0 success, 1 a campaign ran only in part, 2 bad input "
        "(one line on stderr).",
    )
    parser.add_argument("--version", action="version", version=f"modalid {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    info = sub.add_parser("info", help="channels, units, fs, duration and data-quality flags")
    info.add_argument("files", nargs="+", metavar="FILE", help="UFF, CSV or .npy records / FRFs")
    info.add_argument("--json", action="store_true", help="machine-readable output")
    info.add_argument("--strict", action="store_true",
                      help="refuse a file with skipped sets (a UFF set of another dataset or "
                      "function type; exit 2) and exit 1 when any channel is flagged "
                      "(clipping, DC offset, ...)")
    info.set_defaults(func=_cmd_info)

    for register in _REGISTRY:
        register(sub)
    return parser


_REGISTRY: list[Callable[[Any], None]] = []


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``modalid`` command line; returns the exit code."""
    parser = _parser()
    args = parser.parse_args(argv)
    with one_line_warnings("modalid"):
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    try:
        return int(args.func(args))
    except ModalidError as err:
        print(f"modalid: error: {err}", file=sys.stderr)
        return EXIT_ERROR
    except OSError as err:
        print(f"modalid: error: {_os_error(err)}", file=sys.stderr)
        return EXIT_ERROR


def _os_error(err: OSError) -> str:
    """``file: reason`` of an operating-system error (permission, folder, disk full)."""
    name = f"{err.filename}: " if err.filename else ""
    return " ".join(f"{name}{err.strerror or err}".split())


# -- frf ------------------------------------------------------------------------------------
_FRF_WRITERS = {".uff": "uff", ".unv": "uff", ".58": "uff", ".csv": "csv"}


def write_frf(frf: Any, path: Path, *, inputs: Sequence[Path] = ()) -> Path:
    """Write FRFs by the suffix of ``path`` (UFF 58 family or CSV)."""
    from modalid.errors import OutputPathError
    from modalid.io.csv import write_csv_frf
    from modalid.io.uff import write_uff_frf

    kind = _FRF_WRITERS.get(path.suffix.lower())
    if kind is None:
        raise OutputPathError(
            f"{path}: unknown FRF output suffix (use {', '.join(sorted(_FRF_WRITERS))})"
        )
    writer = write_uff_frf if kind == "uff" else write_csv_frf
    return writer(frf, path, inputs=tuple(inputs))


def _progress_bar(label: str) -> Callable[[int, int], None]:
    def report(done: int, total: int) -> None:
        if not sys.stderr.isatty():
            return
        width = 30
        filled = int(width * done / max(total, 1))
        sys.stderr.write(f"\r{label} [{'#' * filled}{'.' * (width - filled)}] {done}/{total}")
        if done >= total:
            sys.stderr.write("\n")
        sys.stderr.flush()

    return report


def _cmd_frf(args: argparse.Namespace) -> int:
    from modalid.estimate import estimate_frf, frf_from_spectra
    from modalid.io.read import read_record
    from modalid.spectral import average_spectra, cross_spectra

    paths = [Path(p) for p in args.records]
    records = [read_record(p) for p in paths]
    for path, record in zip(paths, records, strict=True):
        for index, reason in record.source.skipped if record.source else ():
            print(f"modalid: warning: {path}: skipped set {index}: {reason}", file=sys.stderr)
    first = records[0]
    for path, record in zip(paths, records, strict=True):
        if args.df is not None and round(record.fs / args.df) < 2:
            raise CommandLineError(
                f"--df {args.df:g} Hz: {path} has fs {record.fs:g} Hz, so a segment of at "
                f"least 2 samples needs df <= {record.fs / 1.5:g} Hz")
    inputs = args.force or list(first.channels_of(Quantity.FORCE, Quantity.MOMENT))
    outputs = args.response or [ch.name for ch in first.channels if ch.quantity.is_motion]
    options = {"window": args.window, "nperseg": args.nperseg, "df": args.df,
               "overlap": args.overlap, "n_averages": args.averages}
    if len(records) == 1:
        frf = estimate_frf(first, inputs=inputs, outputs=outputs, estimator=args.estimator,
                           progress=_progress_bar("frf"), **options)
    else:  # repeated runs of one test: average their spectra, segment-weighted
        spectra = [
            cross_spectra(record, inputs, outputs,
                          output_cross=args.estimator == "H2" and len(inputs) > 1,
                          progress=_progress_bar(path.name), **options)
            for path, record in zip(paths, records, strict=True)
        ]
        frf = replace(frf_from_spectra(average_spectra(spectra), estimator=args.estimator),
                      pod_length=_common_pod_length(paths, records))
    written = write_frf(frf, Path(args.output), inputs=paths)
    band = _coherent_band(frf)
    low = "below 0.9 everywhere" if band is None else f"{band[0]:g}-{band[1]:g} Hz"
    print(
        f"{written}: {frf.estimator} {frf.quantity.value} FRF, {frf.n_outputs} output(s) x "
        f"{frf.n_inputs} input(s), {frf.freq.size} lines, df {frf.df:.4g} Hz, "
        f"{frf.n_averages} averages, coherence >= 0.9 over {low}"
    )
    return 0


def _common_pod_length(paths: list[Path], records: list[Any]) -> float | None:
    """The pod length of runs averaged into one FRF; they must agree (or all have none)."""
    lengths = {path: record.pod_length for path, record in zip(paths, records, strict=True)}
    known = {path: length for path, length in lengths.items() if length is not None}
    if not known:
        return None
    first = next(iter(known.values()))
    if len(known) != len(lengths) or any(
            abs(length - first) > 1e-9 for length in known.values()):
        listed = ", ".join(f"{path.name} {'none' if length is None else f'{length * 1e3:.2f} mm'}"
                           for path, length in lengths.items())
        raise InputFileError(paths[0], "the records averaged into one FRF must be runs of one "
                             f"test, at one pod length; their pod lengths: {listed}")
    return first


def _register_frf(sub: Any) -> None:
    frf = sub.add_parser("frf", help="estimate FRFs and coherence (Welch averaging)")
    frf.add_argument("records", nargs="+", metavar="RECORD",
                     help="one or more records of the same test; several are averaged")
    frf.add_argument("--output", "-o", required=True, metavar="FILE",
                     help="FRF file to write: .uff / .unv / .58 (UFF 58) or .csv; never an "
                          "input")
    frf.add_argument("--force", action="append", metavar="CHANNEL",
                     help="input channel (repeat for MIMO; default: every force / moment "
                          "channel)")
    frf.add_argument("--response", action="append", metavar="CHANNEL",
                     help="output channel (repeat; default: every motion channel)")
    frf.add_argument("--estimator", choices=("H1", "H2", "Hv"), default="H1",
                     help="FRF estimator:\n"
                          "H1 = Gfx / Gff, unbiased by noise on the response (the usual case)\n"
                          "H2 = Gxx / Gxf, unbiased by noise on the force (force drop-outs at "
                          "resonance)\n"
                          "Hv = total least squares, between H1 and H2 when both are noisy")
    resolution = frf.add_mutually_exclusive_group()
    resolution.add_argument("--df", type=real(low=0.0, low_open=True, unit="Hz"), metavar="HZ",
                            help="frequency resolution [Hz] (default: the largest power-of-two "
                                 "segment not above fs nor 1/8 of the record, so lines <= 1 Hz "
                                 "apart)")
    resolution.add_argument("--nperseg", type=integer(low=2), metavar="N",
                            help="segment length [samples], instead of --df (df = fs / N)")
    frf.add_argument("--window", choices=("hann", "rect", "force-exponential"), default="hann",
                     help="segment window:\n"
                          "hann = random excitation, 50 %% overlap\n"
                          "rect = periodic random with segments of whole periods (no leakage, "
                          "no overlap)\n"
                          "force-exponential = impact tests (no overlap); the decay is "
                          "recorded and removed by every fit")
    frf.add_argument("--overlap", type=real(low=0.0, high=1.0, high_open=True), default=None,
                     metavar="FRACTION",
                     help="segment overlap, a fraction in [0, 1) (default: 0.5 for hann, "
                          "else 0)")
    frf.add_argument("--averages", type=integer(low=1), default=None, metavar="N",
                     help="average at most N segments [1] (default: every segment of the "
                          "record)")
    frf.set_defaults(func=_cmd_frf)


# -- fit ------------------------------------------------------------------------------------
_METHODS = {
    "sdof": "least-squares rational fraction of one mode plus residual terms, in the FRF's own "
            "form, with standard deviations (the default; the most accurate single-mode fit)",
    "circle": "Kennedy-Pancu circle fit of the mobility's Nyquist plot",
    "halfpower": "half-power bandwidth of the mobility peak (quick, needs lines across the "
                 "peak)",
    "peak": "peak amplitude: a quadratic through 1/|H|^2 at the top of the receptance peak",
    "lscf": "least-squares complex frequency poles over model orders, stable poles kept, "
            "every mode of the band, no frequencies given",
    "plscf": "poly-reference LSCF: as lscf with participation vectors, for several inputs",
}
_MAX_ORDER = 400  # LSCF model orders: far above any band's modes; larger is a typing slip


def _cmd_fit(args: argparse.Namespace) -> int:
    from modalid.identify import fit_mdof, fit_mode
    from modalid.io.read import read_frf
    from modalid.io.results import modes_to_dict, write_json
    from modalid.stiffness import pod_stiffness

    path = Path(args.frf)
    band = (args.band[0], args.band[1])
    if not band[0] < band[1]:
        raise CommandLineError(f"--band {band[0]:g} {band[1]:g}: need FMIN < FMAX [Hz]")
    if args.orders[0] > args.orders[1]:
        raise CommandLineError(
            f"--orders {args.orders[0]} {args.orders[1]}: need MIN <= MAX")
    frf = read_frf(path)
    if args.pod_length is not None:
        frf = replace(frf, pod_length=args.pod_length * 1e-3)
    if args.method in ("lscf", "plscf"):
        orders = tuple(range(args.orders[0], args.orders[1] + 1, 2 if args.orders[0] % 2 == 0
                             else 1))
        fit = fit_mdof(frf, band, method=args.method, orders=orders)
        modes = list(fit.modes if args.output_channel is None and args.input_channel is None
                     else (fit.mode_estimate(r, output=args.output_channel,
                                             input=args.input_channel)
                           for r in range(fit.n_modes)))
        payload = fit.to_dict()
        payload["modes"] = [
            {**entry, **mode.to_dict()} for entry, mode in zip(payload["modes"], modes,
                                                                strict=True)
        ]
    else:
        mode = fit_mode(frf, band, method=args.method, output=args.output_channel,
                        input=args.input_channel)
        modes = [mode]
        stiffness = None
        if mode.output.quantity.is_motion and mode.output.quantity.value in (
            "displacement", "velocity", "acceleration"
        ):
            stiffness = [pod_stiffness(frf, mode, pod_length=frf.pod_length)]
        payload = modes_to_dict(modes, stiffness)
    payload["source"] = {"file": str(path), "sha256": frf.source.sha256 if frf.source else None,
                         "band": list(band), "method": args.method}
    if frf.pod_length is not None:
        origin = "--pod-length" if args.pod_length is not None else path.name
        print(f"pod length {frf.pod_length * 1e3:.2f} mm (from {origin})")
    for mode_dict in payload["modes"]:
        line = f"f_n {mode_dict['f_n']:.6g} Hz  zeta {mode_dict['zeta']:.5g}"
        if mode_dict.get("k_static") is not None:
            line += (f"  K_Dyn {mode_dict['k_dyn']:.4g} N/m  K_St {mode_dict['k_static']:.4g} "
                     f"N/m  C {mode_dict['c_equiv']:.4g} N s/m")
        print(line)
    if args.output:
        print(f"wrote {write_json(Path(args.output), payload, inputs=(path,))}")
    return 0


def _register_fit(sub: Any) -> None:
    fit = sub.add_parser("fit", help="identify modes in a band of an FRF file")
    fit.add_argument("frf", metavar="FRF_FILE", help="UFF 58 or CSV FRF file")
    fit.add_argument("--band", nargs=2, type=real(low=0.0, unit="Hz"), required=True,
                     metavar=("FMIN", "FMAX"),
                     help="frequency band [Hz], 0 <= FMIN < FMAX: one mode for the single-mode "
                          "methods, any number for lscf / plscf")
    fit.add_argument("--method", default="sdof", choices=_METHODS,
                     help="fit method:\n" + "\n".join(f"{name} = {text}"
                                                      for name, text in _METHODS.items()))
    fit.add_argument("--orders", nargs=2, type=integer(low=1, high=_MAX_ORDER), default=(2, 40),
                     metavar=("MIN", "MAX"),
                     help="model orders [1] of the lscf / plscf stabilization chart, "
                          f"1 <= MIN <= MAX <= {_MAX_ORDER}; even MIN steps by 2, odd MIN by 1")
    fit.add_argument("--pod-length", type=real(low=0.0, low_open=True, unit="mm"), metavar="MM",
                     help="pod length of the test [mm]: labels K_St / C in the output (they "
                          "do not depend on it); default: the FRF file's pod length, if any")
    fit.add_argument("--output-channel", metavar="NAME",
                     help="FRF output to fit (default: the only one; required when the FRF "
                          "has several)")
    fit.add_argument("--input-channel", metavar="NAME",
                     help="FRF input to fit (default: the only one)")
    fit.add_argument("--output", "-o", metavar="modes.json",
                     help="write the modes as JSON, with units (default: print only)")
    fit.set_defaults(func=_cmd_fit)


# -- identify -------------------------------------------------------------------------------
def identify_campaign(manifest_path: Path, output: Path, *, report: bool = True,
                      log: Callable[[str], None] = print) -> tuple[Any, Path]:
    """Run a campaign and write its outputs (and report) into ``output``, swapped in whole."""
    from modalid.campaign import run_campaign
    from modalid.io.atomic import atomic_directory, check_output_folder
    from modalid.manifest import read_manifest
    from modalid.report.identification import write_campaign_outputs

    manifest = read_manifest(manifest_path)
    inputs = [t.record for t in manifest.tests] + [manifest.path]
    check_output_folder(output, inputs)
    log(f"identify: campaign '{manifest.name}', {len(manifest.tests)} tests")

    def progress(test_id: str, done: int, total: int) -> None:
        log(f"  [{done}/{total}] {test_id}")

    result = run_campaign(manifest, progress=progress)
    with atomic_directory(output, inputs=inputs) as folder:
        write_campaign_outputs(result, folder, report=report)
    return result, output


def _print_campaign(result: Any, output: Path) -> None:
    print(f"{'test':<12} {'L [mm]':>8} {'f_n [Hz]':>10} {'zeta':>8} {'K_T [N/m]':>11} "
          f"{'C_T [N s/m]':>11}  status")
    for test in result.tests:
        length = "" if test.pod_length is None else f"{test.pod_length * 1e3:.2f}"
        if test.ok:
            s = test.stiffness
            print(f"{test.spec.id:<12} {length:>8} {s.f_n:>10.2f} {s.zeta:>8.5f} "
                  f"{s.k_static:>11.4g} {s.c_equiv:>11.4g}  ok")
        else:
            print(f"{test.spec.id:<12} {length:>8} {'':>10} {'':>8} {'':>11} {'':>11}  "
                  f"FAILED: {test.error}")
    print(f"outputs in {output}")


def _cmd_identify(args: argparse.Namespace) -> int:
    result, output = identify_campaign(Path(args.manifest), Path(args.output),
                                       report=not args.no_report)
    _print_campaign(result, output)
    if not result.ok:
        problems = [f"{len(result.failed)} test(s) failed"] if result.failed else []
        if result.pod_table_error:
            problems.append(f"no pod table: {result.pod_table_error}")
        print(f"modalid: error: {'; '.join(problems)}; see {output}", file=sys.stderr)
        return EXIT_PARTIAL
    return 0


def _register_identify(sub: Any) -> None:
    identify = sub.add_parser(
        "identify", help="run a pod test campaign: FRFs, fits, stiffness, pod table, report")
    identify.add_argument("manifest", metavar="MANIFEST", help="campaign manifest (TOML)")
    identify.add_argument("--output", "-o", required=True, metavar="DIR", type=output_folder,
                          help="output folder, built aside and swapped in whole when the run "
                               "completes (an existing file there is refused)")
    identify.add_argument("--no-report", action="store_true", help="skip the HTML report")
    identify.set_defaults(func=_cmd_identify)


_REGISTRY.extend([_register_frf, _register_fit, _register_identify])

if __name__ == "__main__":
    sys.exit(main())
