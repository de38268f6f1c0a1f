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


def _duplicate_dofs(channels: Sequence[Any], role: str) -> list[str]:
    """``"1+Z: acc1, acc1b"`` for every (node, direction) measured by several channels."""
    seen: dict[tuple[int, str], list[str]] = {}
    for channel in channels:
        if channel.node is not None and channel.direction is not None:
            seen.setdefault((channel.node, channel.direction), []).append(channel.name)
    return [f"{role} {node}{direction}: {', '.join(names)}"
            for (node, direction), names in seen.items() if len(names) > 1]


def _info_record(path: Path, *, strict: bool = False, **frf_options: Any) -> dict[str, Any]:
    from modalid.io.hits import holds_hits
    from modalid.io.read import holds_frf, read_frf, read_record, read_records

    if path.suffix.lower() == ".mat":
        return _info_mat(path, strict=strict, **frf_options)
    if holds_hits(path):
        hits = read_records(path)
        info = _record_info(path, hits[0])
        info.update(kind="hits", n_hits=len(hits))
        return info
    try:
        record = read_record(path, strict=strict)
    except ModalidError as record_error:
        try:
            frf = read_frf(path, strict=strict, **frf_options)
        except ModalidError as frf_error:
            raise (frf_error if holds_frf(path) else record_error) from None
        return _frf_info(path, frf)
    return _record_info(path, record)


def _info_mat(path: Path, *, strict: bool, **frf_options: Any) -> dict[str, Any]:
    """What a .mat file holds, and the record / FRF / hits it gives where it gives one."""
    from modalid.io.hits import holds_hits
    from modalid.io.matlab import mat_contents
    from modalid.io.read import read_frf, read_record, read_records

    variables = mat_contents(path)
    info: dict[str, Any] = {"file": str(path), "kind": "mat", "variables": variables,
                            "sha256": None, "skipped": []}
    attempts: list[str] = []
    for kind, read in (("hits", lambda: read_records(path) if holds_hits(path) else None),
                       ("record", lambda: read_record(path, strict=strict)),
                       ("frf", lambda: read_frf(path, strict=strict, **frf_options))):
        try:
            found = read()
        except ModalidError as err:
            attempts.append(f"not a {kind}: {str(err).split(': ', 1)[-1]}")
            continue
        if found is None:
            continue
        made = (_frf_info(path, found) if kind == "frf" else
                _record_info(path, found[0] if kind == "hits" else found))
        if kind == "hits":
            made.update(kind="hits", n_hits=len(found))
        made["variables"] = variables
        return made
    info["note"] = "; ".join(attempts)
    return info


def _frf_info(path: Path, frf: Any) -> dict[str, Any]:
    duplicates = (_duplicate_dofs(frf.outputs, "output") + _duplicate_dofs(frf.inputs, "input"))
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
        "dofs": {"outputs": [_dof(ch) for ch in frf.outputs],
                 "inputs": [_dof(ch) for ch in frf.inputs]},
        "n_averages": frf.n_averages,
        "coherent_band": (_coherent_band(frf) if frf.n_averages is None
                          or frf.n_averages > 1 else None),
        "duplicate_dofs": duplicates,
        "flags": ["duplicate_dof"] if duplicates else [],
        "sha256": frf.source.sha256 if frf.source else None,
        "skipped": _skipped(frf.source),
        "units": {"f_min": "Hz", "f_max": "Hz", "df": "Hz", "coherent_band": "Hz"},
    }


def _dof(channel: Any) -> str | None:
    return None if channel.node is None else f"{channel.node}{channel.direction or ''}"


def _record_info(path: Path, record: Any) -> dict[str, Any]:
    from modalid.quality import assess_quality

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
        "duplicate_dofs": _duplicate_dofs(record.channels, "channel"),
        "flags": sorted({flag for stats in quality.channels for flag in stats.flags}
                        | ({"duplicate_dof"} if _duplicate_dofs(record.channels, "channel")
                           else set())),
        "skipped": _skipped(record.source),
        "units": {"fs": "Hz", "duration": "s", "pod_length": "m"},
    }


def _print_skipped(info: dict[str, Any]) -> None:
    for entry in info["skipped"]:
        print(f"  skipped set {entry['set']}: {entry['reason']}")


def _print_info(info: dict[str, Any]) -> None:
    digest = (info.get("sha256") or "")[:12]
    print(f"{info['file']}  [{info['kind']}, sha256 {digest}...]")
    for variable in info.get("variables", []):
        shape = "x".join(map(str, variable["shape"]))
        print(f"  variable {variable['name']}: {shape} {variable['kind']}")
    if info["kind"] == "mat":
        print(f"  {info['note']}")
        print("  choose what to read with a sidecar (see docs/bring_your_own_data.md) or "
              "--variables")
        return
    for entry in info.get("duplicate_dofs", []):
        print(f"  DUPLICATE DOF {entry}")
    if info["kind"] == "hits":
        print(f"  {info['n_hits']} hits, each a record as below")
    if info["kind"] == "frf":
        print(
            f"  {info['quantity']} FRF ({info['estimator']}), {info['n_lines']} lines "
            f"{_fmt(info['f_min'])}-{_fmt(info['f_max'])} Hz, df {_fmt(info['df'])} Hz"
        )
        def named(names: list[str], dofs: list[str | None]) -> str:
            return ", ".join(f"{n} ({d})" if d else n for n, d in zip(names, dofs, strict=True))

        print(f"  outputs: {named(info['outputs'], info['dofs']['outputs'])}; inputs: "
              f"{named(info['inputs'], info['dofs']['inputs'])}")
        band = info["coherent_band"]
        if info["n_averages"] is not None and info["n_averages"] < 2:
            print("  coherence undefined (one average)")
        elif band is not None:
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
    options = {"unit": args.unit, "f0": args.f0, "df": args.df,
               "variables": args.variables}
    infos = [_info_record(Path(path), strict=args.strict, **options) for path in args.files]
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
    info.add_argument("files", nargs="+", metavar="FILE",
                      help="records / FRFs: UFF, CSV, .npy, .mat, ASCII exports, complex text")
    info.add_argument("--json", action="store_true", help="machine-readable output")
    info.add_argument("--strict", action="store_true",
                      help="refuse a file with skipped sets (a UFF set of another dataset or "
                      "function type; exit 2) and exit 1 when any channel is flagged "
                      "(clipping, DC offset, ...)")
    info.add_argument("--unit", metavar="LABEL",
                      help="FRF unit of files without one (exports, complex text, MATLAB), "
                           "e.g. g/N or (m/s^2)/N; overrides the file's")
    info.add_argument("--f0", type=real(low=0.0, unit="Hz"), metavar="HZ",
                      help="first frequency of a complex text file [Hz] (default: its "
                           "sidecar's, else 0)")
    info.add_argument("--df", type=real(low=0.0, low_open=True, unit="Hz"), metavar="HZ",
                      help="line spacing of a complex text file [Hz] (default: its "
                           "sidecar's)")
    info.add_argument("--variables", nargs="+", metavar="NAME",
                      help="MATLAB FRF: the complex variable and its frequency vector "
                           "(default: the sidecar's, or the only pair)")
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
    from modalid._cli_impact import check_channels, estimate_impact, wants_impact
    from modalid.estimate import estimate_frf, frf_from_spectra
    from modalid.io.read import read_records
    from modalid.io.write import write_frf
    from modalid.spectral import average_spectra, cross_spectra

    paths, records = [], []
    for name in args.records:
        extra = {"variables": args.variables} if args.variables else {}
        if extra and Path(name).suffix.lower() != ".mat":
            raise CommandLineError(f"--variables applies to .mat files, not {name}")
        for record in read_records(Path(name), **extra):
            paths.append(Path(name))
            records.append(record)
    warned = set()
    for path, record in zip(paths, records, strict=True):
        if path not in warned:  # several hits of one file share its source
            warned.add(path)
            for index, reason in record.source.skipped if record.source else ():
                print(f"modalid: warning: {path}: skipped set {index}: {reason}",
                      file=sys.stderr)
    first = records[0]
    for path, record in zip(paths, records, strict=True):
        if args.df is not None and round(record.fs / args.df) < 2:
            raise CommandLineError(
                f"--df {args.df:g} Hz: {path} has fs {record.fs:g} Hz, so a segment of at "
                f"least 2 samples needs df <= {record.fs / 1.5:g} Hz")
    inputs = args.force or list(first.channels_of(Quantity.FORCE, Quantity.MOMENT))
    outputs = args.response or [ch.name for ch in first.channels if ch.quantity.is_motion]
    if not inputs:
        raise CommandLineError(
            f"{paths[0]}: no force or moment channel (channels: "
            f"{', '.join(first.channel_names)}); an FRF needs a measured input: name it with "
            "--force, or give the channel's quantity in the file's header / sidecar")
    impact, why = wants_impact(args, paths, records, inputs[0] if len(inputs) == 1 else None)
    check_channels(paths, records, [*inputs, *outputs], impact=impact,
                   keep_baseline=args.keep_baseline)
    if impact:
        print(why)
        frf, lines = estimate_impact(args, paths, records,
                                     inputs[0] if len(inputs) == 1 else None, outputs)
        print("\n".join(lines))
    else:
        frf = _welch_frf(args, paths, records, inputs, outputs, estimate_frf,
                         frf_from_spectra, average_spectra, cross_spectra)
    if args.reciprocity:
        frf = frf.reciprocal()
        print(f"  reciprocity: {frf.n_outputs} output(s) ({', '.join(frf.output_names)}) x "
              f"{frf.n_inputs} input(s) ({', '.join(frf.input_names)})")
    written = write_frf(frf, Path(args.output), inputs=paths)
    print(f"{written}: {frf.estimator} {frf.quantity.value} FRF, {frf.n_outputs} output(s) x "
          f"{frf.n_inputs} input(s), {frf.freq.size} lines, df {frf.df:.4g} Hz, "
          f"{frf.n_averages} {'hits' if impact else 'averages'}, {_coherence_summary(frf)}")
    return 0


def _coherence_summary(frf: Any) -> str:
    """Where the coherence is >= 0.9; with one average it is undefined, and says so."""
    if frf.n_averages is not None and frf.n_averages < 2:
        return "coherence undefined (one average)"
    band = _coherent_band(frf)
    if band is None:
        return "coherence below 0.9 everywhere"
    return f"coherence >= 0.9 over {band[0]:g}-{band[1]:g} Hz"


def _welch_frf(args: argparse.Namespace, paths: list[Path], records: list[Any],
               inputs: list[str], outputs: list[str], *steps: Any) -> Any:
    """Welch FRF of one record or of repeated runs (their spectra averaged)."""
    estimate_frf, frf_from_spectra, average_spectra, cross_spectra = steps
    options = {"window": args.window or "hann", "nperseg": args.nperseg, "df": args.df,
               "overlap": args.overlap, "n_averages": args.averages}
    if len(records) == 1:
        return estimate_frf(records[0], inputs=inputs, outputs=outputs,
                            estimator=args.estimator, progress=_progress_bar("frf"), **options)
    # repeated runs of one test: average their spectra, segment-weighted
    spectra = [
        cross_spectra(record, inputs, outputs,
                      output_cross=args.estimator == "H2" and len(inputs) > 1,
                      progress=_progress_bar(path.name), **options)
        for path, record in zip(paths, records, strict=True)
    ]
    return replace(frf_from_spectra(average_spectra(spectra), estimator=args.estimator),
                   pod_length=_common_pod_length(paths, records))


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
    from modalid._cli_impact import add_impact_options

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
    frf.add_argument("--window", choices=("hann", "rect", "force-exponential"), default=None,
                     help="segment window (default: hann). An impact test gets a force window "
                          "and, when a response has not decayed, an exponential one:\n"
                          "hann = random excitation, 50 %% overlap\n"
                          "rect = periodic random with segments of whole periods (no leakage, "
                          "no overlap)\n"
                          "force-exponential = impact test: one frame per hit, force window, "
                          "exponential window when a response has not decayed (or "
                          "--decay-rate); its decay is recorded and removed by every fit")
    frf.add_argument("--overlap", type=real(low=0.0, high=1.0, high_open=True), default=None,
                     metavar="FRACTION",
                     help="segment overlap, a fraction in [0, 1) (default: 0.5 for hann, "
                          "else 0)")
    frf.add_argument("--averages", type=integer(low=1), default=None, metavar="N",
                     help="average at most N segments [1] (default: every segment of the "
                          "record)")
    frf.add_argument("--variables", nargs="+", metavar="NAME:UNIT",
                     help="MATLAB .mat records: the vectors to read as channels, each with "
                          "its unit (force:N acc:g; default: the file's sidecar)")
    add_impact_options(frf)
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
    from modalid.identify import POOR_FIT_ERROR, default_orders, fit_mdof, fit_mode
    from modalid.io.read import read_frf
    from modalid.io.results import modes_to_dict, write_json

    path = Path(args.frf)
    band = (args.band[0], args.band[1])
    if not band[0] < band[1]:
        raise CommandLineError(f"--band {band[0]:g} {band[1]:g}: need FMIN < FMAX [Hz]")
    if args.orders is not None and args.orders[0] > args.orders[1]:
        raise CommandLineError(
            f"--orders {args.orders[0]} {args.orders[1]}: need MIN <= MAX")
    if args.groups and args.method in ("lscf", "plscf"):
        raise CommandLineError(f"--groups: repeat uncertainty is given for the single-mode "
                               f"methods, not --method {args.method}")
    frf = read_frf(path)
    if args.pod_length is not None:
        frf = replace(frf, pod_length=args.pod_length * 1e-3)
    n_lines = _check_fit_input(path, frf, band, args)
    max_fit_error = POOR_FIT_ERROR if args.max_fit_error is None else args.max_fit_error
    gates = {"allow_unresolved": args.allow_unresolved, "max_fit_error": max_fit_error}
    fit = None
    if args.method in ("lscf", "plscf"):
        if args.orders is None:
            orders = default_orders(n_lines, highest=_DEFAULT_ORDERS[1])
        else:
            low, high = args.orders
            orders = tuple(range(low, high + 1, 2 if low % 2 == 0 else 1))
            if 2 * high + 2 > n_lines:
                raise CommandLineError(
                    f"--orders {low} {high}: order {high} needs more than the {n_lines} lines "
                    f"of --band {band[0]:g} {band[1]:g} in {path}; at most {(n_lines - 2) // 2} "
                    "(leave --orders out to have them adapted to the band)")
        fit = fit_mdof(frf, band, method=args.method, orders=orders, **gates)
        modes = [fit.mode_estimate(r, output=args.output_channel, input=args.input_channel)
                 for r in range(fit.n_modes)]
        payload = fit.to_dict()
        payload["modes"] = [
            {**entry, **mode.to_dict()} for entry, mode in zip(payload["modes"], modes,
                                                                strict=True)
        ]
        payload["n_lines"] = n_lines
    else:
        mode = fit_mode(frf, band, method=args.method, output=args.output_channel,
                        input=args.input_channel, **gates)
        if args.groups:
            mode = _with_groups(mode, [Path(g) for g in args.groups], path)
        modes = [mode]
        stiffness = None
        if mode.is_resolved and mode.output.quantity.value in (
            "displacement", "velocity", "acceleration"
        ):
            from modalid.stiffness import pod_stiffness

            stiffness = [pod_stiffness(frf, mode, pod_length=frf.pod_length)]
        payload = modes_to_dict(modes, stiffness)
        payload["quality"] = mode.quality
        payload["max_fit_error"] = max_fit_error
    payload["source"] = {"file": str(path), "sha256": frf.source.sha256 if frf.source else None,
                         "band": list(band), "method": args.method}
    if frf.pod_length is not None:
        origin = "--pod-length" if args.pod_length is not None else path.name
        print(f"pod length {frf.pod_length * 1e3:.2f} mm (from {origin})")
    if fit is not None:
        print(f"{args.method}: {fit.n_modes} mode(s) in {band[0]:g}-{band[1]:g} Hz, orders "
              f"{fit.chart.orders[0]}..{fit.chart.orders[-1]}, synthesis error "
              f"{fit.synthesis_error:.2g} ({fit.quality})")
    for mode_dict in payload["modes"]:
        print(_mode_line(mode_dict))
    if fit is not None:
        for pole in fit.rejected:
            print(f"  not selected: {pole.f_n:.6g} Hz, zeta {pole.zeta:.3g}: {pole.reason}")
    flagged = _fit_warnings(path, payload, modes, fit, max_fit_error)
    if args.output:
        print(f"wrote {write_json(Path(args.output), payload, inputs=(path,))}")
    return EXIT_PARTIAL if (flagged and args.strict) else 0


def _check_fit_input(path: Path, frf: Any, band: tuple[float, float],
                     args: argparse.Namespace) -> int:
    """Refuse what no fit can use, naming the file, the option and the value; the number of
    lines in the band."""
    from modalid.identify import MIN_LINES

    if frf.freq.size < 2:
        raise InputFileError(path, f"the FRF has {frf.freq.size} frequency line(s); a fit "
                             f"needs at least {MIN_LINES} in its band")
    if frf.coherence is not None:
        bad = ~((frf.coherence >= 0) & (frf.coherence <= 1))
        if bad.any():
            o, k = (int(i[0]) for i in np.nonzero(bad))
            raise InputFileError(
                path, f"coherence of output '{frf.outputs[o].name}' is "
                f"{frf.coherence[o, k]:g} at {frf.freq[k]:g} Hz; coherence lies in [0, 1]")
    for option, names, given in (("--output-channel", frf.output_names, args.output_channel),
                                 ("--input-channel", frf.input_names, args.input_channel)):
        if given is not None and given not in names:
            raise CommandLineError(f"{option} {given}: {path} has no such channel "
                                   f"(available: {', '.join(names)})")
        if given is None and len(names) > 1 and args.method not in ("lscf", "plscf"):
            raise CommandLineError(f"{path} has {len(names)} {option.split('-')[2]}s "
                                   f"({', '.join(names)}); name one with {option}")
    lo, hi = float(frf.freq[0]), float(frf.freq[-1])
    if band[0] < lo - 1e-9 * max(hi, 1.0) or band[1] > hi * (1 + 1e-9):
        raise CommandLineError(f"--band {band[0]:g} {band[1]:g}: reaches outside the frequency "
                               f"axis of {path}, {lo:g}-{hi:g} Hz")
    inside = (frf.freq >= band[0]) & (frf.freq <= band[1]) & (frf.freq > 0)
    n_lines = int(np.count_nonzero(inside))
    if n_lines < MIN_LINES:
        raise CommandLineError(f"--band {band[0]:g} {band[1]:g}: holds {n_lines} line(s) of "
                               f"{path} (line spacing {frf.df:g} Hz); a fit needs at least "
                               f"{MIN_LINES}: widen the band")
    return n_lines


def _with_groups(mode: Any, paths: list[Path], path: Path) -> Any:
    """``mode`` with its std widened to the scatter between the FRFs of ``paths``."""
    from modalid.identify.repeats import MIN_GROUPS, with_repeat_uncertainty
    from modalid.io.read import read_frf

    if len(paths) < MIN_GROUPS:
        raise CommandLineError(f"--groups: {len(paths)} file(s); the scatter between groups "
                               f"needs at least {MIN_GROUPS}")
    groups = [read_frf(p) for p in paths]
    first = groups[0]
    for group_path, group in zip(paths, groups, strict=True):
        if (group.freq.shape != first.freq.shape or not np.allclose(group.freq, first.freq)
                or (group.output_names, group.input_names)
                != (first.output_names, first.input_names)):
            raise InputFileError(group_path, "--groups files must share one frequency axis "
                                 f"and the channels of {paths[0]}")
    try:
        return with_repeat_uncertainty(mode, groups)
    except ValueError as err:
        raise InputFileError(path, f"--groups: {err}") from err


def _value_text(value: float, std: float | None, unit: str, digits: int) -> str:
    """``value ± std unit`` rounded at the std's precision, or the value alone when the std
    is unknown."""
    from modalid.report.html import format_uncertainty

    if std is None or not np.isfinite(std):
        return f"{value:.{digits}g}{unit} (std unknown)"
    return f"{format_uncertainty(value, std)}{unit}"


def _mode_line(mode: dict[str, Any]) -> str:
    f_n = _value_text(mode["f_n"], mode["f_n_std"], " Hz", 7)
    if mode.get("zeta_is_upper_bound"):
        zeta = f"< {mode['zeta']:.3g} (upper bound: not resolved by the lines)"
    else:
        zeta = _value_text(mode["zeta"], mode["zeta_std"], "", 4)
    line = f"f_n {f_n}  zeta {zeta}  fit error {mode['fit_error']:.2g}"
    if mode.get("std_kind") == "repeats":
        line += "  (std from the scatter between groups)"
    if mode.get("k_static") is not None:
        line += (f"  K_Dyn {_value_text(mode['k_dyn'], mode.get('k_dyn_std'), ' N/m', 4)}"
                 f"  K_St {_value_text(mode['k_static'], mode.get('k_static_std'), ' N/m', 4)}"
                 f"  C {_value_text(mode['c_equiv'], mode.get('c_equiv_std'), ' N s/m', 4)}")
    return line


def _fit_warnings(path: Path, payload: dict[str, Any], modes: list[Any], fit: Any,
                  max_fit_error: float) -> bool:
    """Print one warning line per flagged result; True when any result is flagged."""
    flagged = False
    if fit is not None and fit.quality == "poor":
        print(f"modalid: warning: {path}: synthesis error {fit.synthesis_error:.2g} is above "
              f"--max-fit-error {max_fit_error:g}: quality poor, the model does not describe "
              "the band (a mode missed?)", file=sys.stderr)
        flagged = True
    if fit is not None and fit.settings.get("refine_failed"):
        flagged = True  # the refusal was logged as a warning line; the poles are unrefined
    for mode in modes:
        if fit is None and mode.quality == "poor":
            print(f"modalid: warning: {path}: {mode.method} fit at {mode.f_n:.6g} Hz has fit "
                  f"error {mode.fit_error:.2g}, above --max-fit-error {max_fit_error:g}: "
                  "quality poor (two modes in the band, or none?)", file=sys.stderr)
            flagged = True
        if not mode.is_resolved:
            print(f"modalid: warning: {path}: the peak at {mode.f_n:.6g} Hz is not resolved by "
                  f"the lines: zeta < {mode.zeta:.3g} is an upper bound, no stiffness given",
                  file=sys.stderr)
            flagged = True
    payload["flagged"] = flagged
    return flagged


_DEFAULT_ORDERS = (2, 40)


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
    fit.add_argument("--orders", nargs=2, type=integer(low=1, high=_MAX_ORDER), default=None,
                     metavar=("MIN", "MAX"),
                     help="model orders [1] of the lscf / plscf stabilization chart, "
                          f"1 <= MIN <= MAX <= {_MAX_ORDER}; even MIN steps by 2, odd MIN by 1 "
                          f"(default: {_DEFAULT_ORDERS[0]} {_DEFAULT_ORDERS[1]}), the highest "
                          "lowered to what the band's lines allow")
    fit.add_argument("--allow-unresolved", action="store_true",
                     help="report a peak narrower than the lines resolve with zeta as an upper "
                          "bound (flagged) instead of refusing it")
    fit.add_argument("--max-fit-error", type=real(low=0.0, low_open=True), default=None,
                     metavar="RATIO",
                     help="fit error ||H - H_fit|| / ||H|| [1] above which a fit is marked "
                          "quality poor, with a warning (default: 0.2)")
    fit.add_argument("--groups", nargs="+", metavar="FRF_FILE",
                     help="FRFs of the test's independent groups (each hit of an impact test, "
                          "or blocks of averages): the std then covers the scatter between "
                          "them (jackknife, at least 3; single-mode methods)")
    fit.add_argument("--strict", action="store_true",
                     help="exit 1 when a fit is flagged (quality poor, zeta only a bound, or a "
                          "refinement refused)")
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
    from modalid.report.identification import identify_campaign

    result, output = identify_campaign(Path(args.manifest), Path(args.output),
                                       report=not args.no_report, log=print)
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
