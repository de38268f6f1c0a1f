"""The impact-test part of ``modalid frf``: its options, the choice of workflow, the hits.

``modalid frf`` treats a record as an impact test when ``--impact`` is given, when the window
is ``force-exponential`` (an impact window), or when the force channel is impulsive
(:func:`modalid.impact.is_impulsive`); it says which on the first line of its output. An
impact test is never cut into Welch segments: each hit is one frame (:mod:`modalid.impact`).
``--no-impact`` declares the excitation random or periodic: Welch segmenting is applied as
asked, and an impulsive force is then a warning that says what was done.

Before estimating, every channel used is checked (:func:`modalid.quality.require_usable`):
a clipped channel is a warning, as is an offset that the processing does not remove.
"""

from __future__ import annotations

import argparse
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from modalid._cliargs import real
from modalid.errors import CommandLineError, ImpactWarning, OffsetWarning

__all__ = ["add_impact_options", "check_channels", "estimate_impact", "wants_impact"]


def add_impact_options(frf: Any) -> None:
    """The impact-test options of ``modalid frf``."""
    group = frf.add_argument_group(
        "impact tests", "one frame per hit, never Welch segments; --df / --nperseg set the "
        "frame length")
    mode = group.add_mutually_exclusive_group()
    mode.add_argument("--impact", action="store_true",
                      help="process as an impact (hammer) test (default: when the window is "
                           "force-exponential or the force channel is impulsive)")
    mode.add_argument("--no-impact", action="store_true",
                      help="the excitation is random or periodic: Welch segmenting even when "
                           "the force looks impulsive (with a warning)")
    group.add_argument("--trigger", type=real(low=0.0, high=1.0, low_open=True, high_open=True),
                       default=0.1, metavar="FRACTION",
                       help="trigger level, a fraction of the largest force in the record [1]")
    group.add_argument("--trigger-level", type=real(low=0.0, low_open=True, unit="N"),
                       metavar="N", help="absolute trigger level above the rest value [N], "
                                         "instead of --trigger")
    group.add_argument("--pretrigger", type=real(low=0.0, unit="s"), default=0.01,
                       metavar="S", help="frame start before the trigger [s]; the baseline "
                                         "is taken there")
    group.add_argument("--double-hit-level", type=real(low=0.0, high=1.0, low_open=True,
                                                       high_open=True),
                       default=0.1, metavar="FRACTION",
                       help="a rise of the force after the peak by this fraction of the peak "
                            "is a double hit [1]")
    group.add_argument("--double-hit-window", type=real(low=0.0, low_open=True, unit="s"),
                       default=0.2, metavar="S",
                       help="trigger crossings this close to a hit belong to it [s] (when the "
                            "frame length is not given)")
    group.add_argument("--force-range", type=real(low=0.0, low_open=True, unit="N"),
                       metavar="N", help="force measurement range [N]: a sample at or beyond "
                                         "is an overload (default: a flat top at the "
                                         "channel's extreme is one)")
    group.add_argument("--response-range", type=real(low=0.0, low_open=True, unit="SI"),
                       metavar="VALUE",
                       help="response measurement range [SI unit of the response, e.g. "
                            "m/s^2] (default: a flat top at the channel's extreme is an "
                            "overload)")
    group.add_argument("--band", nargs=2, type=real(low=0.0, unit="Hz"), metavar=("FMIN", "FMAX"),
                       help="analysis band [Hz]: a hit whose force spectrum falls more than "
                            "--pulse-drop inside it is rejected (default: no band, the "
                            "usable band is reported)")
    group.add_argument("--pulse-drop", type=real(low=0.0, low_open=True, unit="dB"),
                       default=20.0, metavar="DB",
                       help="largest drop of the force spectrum inside --band [dB]")
    group.add_argument("--decay-level", type=real(low=0.0, high=1.0, low_open=True,
                                                  high_open=True),
                       default=0.02, metavar="FRACTION",
                       help="largest response RMS at the frame end, relative to its peak [1]")
    group.add_argument("--decay-rate", type=real(low=0.0, unit="1/s"), metavar="RATE",
                       help="exponential window rate sigma_w [1/s], removed by every fit "
                            "(default: none when every response decays in the frame, else "
                            "1 %% at the frame end; --window rect: never)")
    group.add_argument("--keep-rejected", action="store_true",
                       help="average rejected hits too (they stay listed with their reasons)")
    group.add_argument("--keep-baseline", action="store_true",
                       help="do not remove the pre-trigger baseline from force and responses")
    frf.add_argument("--reciprocity", action="store_true",
                     help="write the FRF matrix transposed (H_ij = H_ji): a roving-hammer "
                          "test's 1 output x N hammer points becomes N outputs x 1 input, so "
                          "that a fit gives mode shapes over the hammer points")


def check_channels(paths: Sequence[Path], records: Sequence[Any], names: Sequence[str],
                   *, impact: bool, keep_baseline: bool) -> None:
    """Refuse dead / NaN channels; warn on clipped ones and on an offset left in place.

    Welch segments are detrended (mean removed) and an impact frame has its pre-trigger
    baseline removed, so an offset is left only with ``--keep-baseline``.
    """
    from modalid.quality import assess_quality, require_usable

    for path, record in zip(paths, records, strict=True):
        quality = assess_quality(record)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            require_usable(record, names, quality=quality)
        for item in caught:
            warnings.warn(f"{path}: {item.message}", item.category, stacklevel=2)
        if impact and keep_baseline:
            for name in names:
                stats = quality.channel(name)
                if "dc_offset" in stats.flags:
                    warnings.warn(
                        f"{path}: channel '{name}' has an offset of {stats.mean:.4g} "
                        f"{stats.unit} that --keep-baseline leaves in the frames",
                        OffsetWarning, stacklevel=2)


def wants_impact(args: argparse.Namespace, paths: Sequence[Path], records: Sequence[Any],
                 force: str | None) -> tuple[bool, str]:
    """Whether to process the records as an impact test, and the sentence that says why."""
    from modalid.impact import is_impulsive

    impulsive = [p for p, r in zip(paths, records, strict=True)
                 if force is not None and is_impulsive(r.signal(force))]
    if args.no_impact:
        if impulsive:
            warnings.warn(
                f"{impulsive[0]}: the force channel '{force}' is impulsive (a hammer?), but "
                "--no-impact: Welch segments were averaged as asked, most of them without a "
                "hit; drop --no-impact to process it as an impact test", ImpactWarning,
                stacklevel=2)
        return False, ""
    if args.window == "hann" and args.impact:
        raise CommandLineError("--window hann with --impact: an impact frame gets a force "
                               "window and, if needed, an exponential one; use --window rect "
                               "(no exponential) or force-exponential")
    if args.impact:
        return True, "impact test (--impact)"
    if args.window == "force-exponential":
        return True, "impact test (--window force-exponential)"
    if impulsive and args.window is None:
        return True, (f"impact test: the force channel '{force}' is impulsive (--no-impact "
                      "for Welch segmenting)")
    if impulsive:
        warnings.warn(
            f"{impulsive[0]}: the force channel '{force}' is impulsive, but --window "
            f"{args.window} asks for Welch segments: they were averaged as asked; drop "
            "--window to process it as an impact test", ImpactWarning, stacklevel=2)
    return False, ""


def estimate_impact(args: argparse.Namespace, paths: Sequence[Path], records: Sequence[Any],
                    force: str | None, outputs: Sequence[str]) -> tuple[Any, list[str]]:
    """The impact FRF of the records and the lines to print: the notes, then one per hit."""
    from modalid.estimate import estimate_impact_frf
    from modalid.impact import ImpactSettings

    for option in ("overlap", "averages"):
        if getattr(args, option) is not None:
            raise CommandLineError(f"--{option} applies to Welch segments; an impact test has "
                                   "one frame per hit and averages every accepted hit")
    fs = records[0].fs
    frame = args.nperseg if args.nperseg is not None else (
        None if args.df is None else max(round(fs / args.df), 2))
    band = None if args.band is None else (args.band[0], args.band[1])
    if band is not None and not band[0] < band[1]:
        raise CommandLineError(f"--band {band[0]:g} {band[1]:g}: need FMIN < FMAX [Hz]")
    decay = args.decay_rate
    if decay is None and args.window == "rect":
        decay = 0.0
    settings = ImpactSettings(
        trigger=args.trigger, trigger_level=args.trigger_level, pretrigger=args.pretrigger,
        frame_samples=frame, double_hit_window=args.double_hit_window,
        double_hit_level=args.double_hit_level, force_range=args.force_range,
        response_range=args.response_range, band=band, pulse_drop_db=args.pulse_drop,
        decay_level=args.decay_level, decay_rate=decay,
        remove_baseline=not args.keep_baseline, keep_rejected=args.keep_rejected)
    points = _hammer_points(records, force)
    lines: list[str] = []
    if len(points) > 1:
        from modalid.estimate import estimate_roving_frf

        frf, impacts = estimate_roving_frf(list(records), force=force, outputs=list(outputs),
                                           estimator=args.estimator, settings=settings)
        lines.append(f"  roving hammer: {len(points)} hammer points "
                     f"({', '.join(frf.input_names)}), one FRF column each")
    else:
        frf, impact = estimate_impact_frf(list(records), force=force, outputs=list(outputs),
                                          estimator=args.estimator, settings=settings)
        impacts = [impact]
    for impact in impacts:
        lines += _hit_lines(impact, settings, decay)
    hits = [hit for impact in impacts for hit in impact.hits]
    rejected = [hit for hit in hits if not hit.accepted]
    if rejected:
        kept = " and averaged anyway (--keep-rejected)" if settings.keep_rejected else ""
        warnings.warn(f"{len(rejected)} of {len(hits)} hits rejected{kept}: "
                      f"{rejected[0].label}: {rejected[0].reasons[0]}", ImpactWarning,
                      stacklevel=2)
    return frf, lines


def _hammer_points(records: Sequence[Any], force: str | None) -> list[tuple[Any, Any]]:
    """The distinct (node, direction) of the hammer channel over the records."""
    points: list[tuple[Any, Any]] = []
    for record in records:
        names = [force] if force is not None else [
            ch.name for ch in record.channels if ch.quantity.is_load][:1]
        for name in names:
            channel = record.channel(name)
            point = (channel.node, channel.direction)
            if channel.node is not None and point not in points:
                points.append(point)
    return points


def _hit_lines(impact: Any, settings: Any, decay: float | None) -> list[str]:
    lines = [f"  {note}" for note in impact.notes]
    if impact.decay_rate == 0:
        lines.append("  no exponential window (every response decayed in its frame)"
                     if decay is None else "  no exponential window")
    for hit in impact.hits:
        state = "accepted" if hit.accepted else ("REJECTED, kept (--keep-rejected)" if hit.used
                                                 else "REJECTED")
        why = f": {'; '.join(hit.reasons)}" if hit.reasons else ""
        lines.append(f"  {hit.label}: {state}, peak {hit.peak:.4g} N, force within "
                     f"{settings.pulse_drop_db:g} dB up to {hit.force_band:.4g} Hz{why}")
    return lines
