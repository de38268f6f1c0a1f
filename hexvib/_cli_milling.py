"""Command line ``hexvib milling`` and ``hexvib map`` (registered by :mod:`hexvib.cli`).

``add_milling_parsers(subparsers)`` adds both subcommands. Poses in mm and degrees, masses in kg,
spindle speeds in rpm, the amplitude limit in m (SI); tables are CSV with units in the header
or JSON with a ``units`` object. Output goes to stdout through ``sys.stdout.write``; errors are
:class:`~hexvib.errors.HexvibError` subclasses, which ``hexvib.cli.main`` turns into one line
and exit code 2.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from hexvib._cli_damping import add_damping_arguments, damping_options, other_damping
from hexvib._cliopts import MASS_KG, add_model_arguments, check_mass, model_inputs, point_mm
from hexvib.configurations import PAPER_CONFIGURATIONS, PAPER_OPERATIONS, TableConfiguration
from hexvib.dynamics import PlatformDynamics
from hexvib.errors import HexvibError, MillingInputError
from hexvib.milling import TI6AL4V_BUDAK_1996, MillingCondition, paper_condition
from hexvib.model import DOF_UNITS, DOFS
from hexvib.pose import Pose
from hexvib.resonances import ResonanceTable, resonance_table
from hexvib.safemap import chatter_limits, safe_operation_map
from hexvib.spindle import SpindleSweep, sweep_spindle_speed
from modalid._cliargs import integer, output_folder, real, require_memory
from modalid.io.atomic import atomic_output, atomic_write_text
from modalid.units import MM

__all__ = ["add_milling_parsers"]

_DEFAULT_LIMIT = 10e-6
_BYTES_PER_SPEED = 4096  # per spindle speed, configuration and cut: harmonics, amplitudes,
#                          chatter limit and CSV row, an upper estimate
_CONFIGURATIONS_HELP = "\n".join(
    f"{c.number} = Z {c.height / MM:g} mm, {c.mass:g} kg ({c.label.split(',')[0]})"
    for c in PAPER_CONFIGURATIONS)


def _write(text: str) -> None:
    sys.stdout.write(text + "\n")


# -- inputs ------------------------------------------------------------------------------
def _add_common(parser: argparse.ArgumentParser) -> None:

    parser.add_argument("--rpm", nargs=3, type=real(low=0.0, low_open=True, unit="rpm"),
                        default=(200.0, 20000.0, 1.0), metavar=("FROM", "TO", "STEP"),
                        help="spindle speeds [rpm], FROM to TO by STEP, each > 0; resonance "
                             "speeds and their half-power points are added")
    parser.add_argument("--tool-point", nargs=3, type=point_mm, metavar=("X", "Y", "Z"),
                        help="tool point in {P} [mm] (default: the moving mass's centre)")
    parser.add_argument("--no-chatter", action="store_true",
                        help="skip the chatter stability lobes")
    add_model_arguments(parser, single_pose=False)
    add_damping_arguments(parser)


def _operation_condition(operation: str, direction: str) -> MillingCondition:
    return paper_condition(operation, direction)


def _configurations(args: argparse.Namespace) -> list[TableConfiguration]:
    if getattr(args, "pose", None) is not None:
        if args.mass is None:
            raise MillingInputError("--pose needs --mass KG")
        mass = float(args.mass)
        return [TableConfiguration(number=0, label=f"pose {list(args.pose)} mm/deg, {mass:g} kg",
                                   pose=Pose.from_mm_deg(*args.pose), mass=mass)]
    if args.mass is not None:
        raise MillingInputError("--mass goes with --pose; --config takes Table 2's mass")
    _check_configurations([args.config])
    return [PAPER_CONFIGURATIONS[args.config - 1]]


def _check_configurations(numbers: list[int]) -> None:
    bad = [n for n in numbers if n not in range(1, 7)]
    if bad:
        raise MillingInputError(f"--config must be 1..6 (Table 2), got "
                                f"{' '.join(map(str, bad))}")


def _check_speeds(rpm: tuple[float, float, float], n_cases: int) -> None:
    """Refuse a spindle-speed grid that cannot fit in memory (before it is made)."""
    start, stop, step = rpm
    if stop < start:
        raise MillingInputError(f"--rpm {start:g} {stop:g} {step:g}: the range is empty, need "
                                "FROM <= TO")
    require_memory((stop - start) / step + 1, _BYTES_PER_SPEED * n_cases,
                   f"spindle speeds (--rpm {start:g} {stop:g} {step:g})", MillingInputError)


def _dynamics(args: argparse.Namespace, configurations: list[TableConfiguration],
              skipped: list[str] | None = None
              ) -> tuple[list[PlatformDynamics], Any, list[TableConfiguration]]:
    """Dynamics per configuration, the model inputs and the configurations computed; with a
    ``skipped`` list, a configuration outside the workspace or the pod table's tested range is
    listed there (one line) instead of raising, as long as another one is computed."""
    from hexvib.errors import WorkspaceError
    from hexvib.model import PlatformModel
    from modalid.errors import ExtrapolationError

    inputs = model_inputs(args)
    for configuration in configurations:
        table2 = any(configuration is row for row in PAPER_CONFIGURATIONS)
        option = f"configuration {configuration.number}" if table2 else "--mass"
        check_mass(configuration.mass, inputs.geometry, option)
    point = None if args.tool_point is None else np.asarray(args.tool_point) * MM
    dynamics = []
    kept = []
    first_error: WorkspaceError | ExtrapolationError | None = None
    for configuration in configurations:
        try:
            model = PlatformModel.at_pose(inputs.geometry, configuration.pose, inputs.pods[0],
                                          inputs.inertia_of(configuration.mass),
                                          mass_form=args.mass_form,
                                          extrapolate=args.extrapolate,
                                          **damping_options(args))
        except (WorkspaceError, ExtrapolationError) as err:
            if skipped is None:
                raise
            first_error = first_error or err
            skipped.append(f"{configuration.label}: not computed: {' '.join(str(err).split())}")
            continue
        dynamics.append(PlatformDynamics.from_model(model, tool_point=point,
                                                    label=configuration.label))
        kept.append(configuration)
    if not dynamics and first_error is not None:
        raise first_error
    return dynamics, inputs, kept


# -- tables ------------------------------------------------------------------------------
def _other_damping_peaks(args: argparse.Namespace, condition: MillingCondition
                         ) -> dict[str, Any]:
    """Largest amplitude per DOF under the other damping model (hexvib.damping)."""
    other = other_damping(args)
    try:
        dynamics, _, _ = _dynamics(other, _configurations(args))
    except HexvibError as err:
        return {"damping": other.damping, "not_computed": str(err)}
    sweep = sweep_spindle_speed(dynamics, condition, tuple(args.rpm))
    worst = np.argmax(sweep.amplitude[0, 0], axis=-1)
    return {"damping": other.damping,
            "damping_ratios": sweep.zeta[0].tolist(),
            "max_amplitude": {name: {"amplitude": float(sweep.amplitude[0, 0, d, worst[d]]),
                                     "spindle_speed": float(sweep.spindle_speed_rpm[worst[d]])}
                              for d, name in enumerate(DOFS)}}


def _sweep_csv(sweep: SpindleSweep, config: int, op: int,
               chatter: np.ndarray | None) -> str:
    buffer = io.StringIO()
    buffer.write(f"# hexvib milling: {sweep.configurations[config]}, {sweep.operations[op]}; "
                 "amplitude = half the peak-to-peak range over a tooth period\n")
    writer = csv.writer(buffer, lineterminator="\n")
    header = ["spindle_speed [rpm]", "tooth_frequency [Hz]", "resonance_speed"]
    header += [f"amplitude_{n} [{u}]" for n, u in zip(DOFS, DOF_UNITS, strict=True)]
    header += [f"mean_{n} [{u}]" for n, u in zip(DOFS, DOF_UNITS, strict=True)]
    if chatter is not None:
        header.append("chatter_limit [m]")
    writer.writerow(header)
    tooth = sweep.tooth_frequency(op)
    for i, speed in enumerate(sweep.spindle_speed_rpm):
        row = [f"{speed:.6f}", f"{tooth[i]:.6f}", int(sweep.is_resonance_speed[i])]
        row += [f"{v:.6e}" for v in sweep.amplitude[config, op, :, i]]
        row += [f"{v:.6e}" for v in sweep.mean[config, op, :, i]]
        if chatter is not None:
            row.append(f"{chatter[config, op, i]:.6e}")
        writer.writerow(row)
    return buffer.getvalue()


def _resonance_rows(table: ResonanceTable, op: int, threshold: float) -> list[dict[str, Any]]:
    excited = table.excited(threshold=threshold)[:, op]
    rows = []
    for i in np.nonzero(excited.any(axis=1))[0]:
        rows.append({
            "configuration": table.configurations[table.configuration[i]],
            "mode": int(table.mode[i]) + 1,
            "natural_frequency": float(table.f_d[i]),
            "damping_ratio": float(table.zeta[i]),
            "harmonic": int(table.harmonic[i]),
            "tooth_frequency": float(table.tooth_frequency[i]),
            "spindle_speed": float(table.spindle_speed_rpm[i]),
            "excited_dofs": [DOFS[d] for d in np.nonzero(excited[i])[0]],
        })
    return rows


_UNITS = {"spindle_speed": "rpm", "tooth_frequency": "Hz", "natural_frequency": "Hz",
          "damping_ratio": "1", "amplitude": {n: u for n, u in zip(DOFS, DOF_UNITS, strict=True)},
          "vibration_range": {n: u for n, u in zip(DOFS, DOF_UNITS, strict=True)},
          "chatter_critical_depth": "m", "axial_depth": "m", "limit": "m",
          "rotation_limit": "rad", "height": "m", "mass": "kg"}


# -- hexvib milling ------------------------------------------------------------------------
def _run_milling(args: argparse.Namespace) -> int:
    condition = _operation_condition(args.operation, args.direction)
    _check_speeds(args.rpm, 1)
    dynamics, inputs, _ = _dynamics(args, _configurations(args))
    sweep = sweep_spindle_speed(dynamics, condition, tuple(args.rpm))
    table = resonance_table(dynamics, condition, (args.rpm[0], args.rpm[1]))
    chatter = None
    critical = None
    if not args.no_chatter:
        chatter, lobes = chatter_limits(dynamics, condition, sweep.spindle_speed_rpm)
        critical = lobes[0][0].critical_depth
    worst = np.argmax(sweep.amplitude[0, 0], axis=-1)
    other = _other_damping_peaks(args, condition)
    report: dict[str, Any] = {
        "configuration": sweep.configurations[0],
        "height": float(sweep.heights[0]),
        "mass": float(sweep.masses[0]),
        "operation": sweep.operations[0],
        "cutting_coefficients": {"k_t": condition.coefficients.k_t,
                                 "k_r": condition.coefficients.k_r,
                                 "k_a": condition.coefficients.k_a,
                                 "source": condition.coefficients.source},
        "natural_frequencies": sweep.f_d[0].tolist(),
        "damping_ratios": sweep.zeta[0].tolist(),
        "force_harmonics": sweep.force_harmonics[0],
        "n_speeds": int(sweep.spindle_speed_rpm.size),
        "max_amplitude": {name: {"amplitude": float(sweep.amplitude[0, 0, d, worst[d]]),
                                 "spindle_speed": float(sweep.spindle_speed_rpm[worst[d]])}
                          for d, name in enumerate(DOFS)},
        "resonances": _resonance_rows(table, 0, 0.05),
        "chatter_critical_depth": critical,
        "axial_depth": condition.axial_depth,
        "damping": args.damping,
        "other_damping": other,
        "units": {**_UNITS, "natural_frequencies": "Hz", "damping_ratios": "1",
                  "cutting_coefficients": "N/m^2"},
    }
    if args.output is not None:
        if args.json:
            full = dict(report)
            full["spindle_speed_rpm"] = sweep.spindle_speed_rpm.tolist()
            full["amplitude"] = {n: sweep.amplitude[0, 0, d].tolist()
                                 for d, n in enumerate(DOFS)}
            if chatter is not None:
                full["chatter_limit"] = chatter[0, 0].tolist()
                full["units"] = {**full["units"], "chatter_limit": "m"}
            atomic_write_text(args.output, json.dumps(full, indent=1), inputs=inputs.files)
        else:
            atomic_write_text(args.output, _sweep_csv(sweep, 0, 0, chatter),
                              inputs=inputs.files)
        report["output"] = str(args.output)
    if args.json:
        _write(json.dumps(report, indent=2))
        return 0
    _write(f"{report['configuration']}; {report['operation']} "
           f"(a = {condition.axial_depth / MM:g} mm, f_z = "
           f"{condition.feed_per_tooth / MM:g} mm, Z = {condition.n_teeth}); "
           f"{report['n_speeds']} speeds {args.rpm[0]:g}-{args.rpm[1]:g} rpm")
    _write("natural frequencies [Hz]: " + " ".join(f"{f:.1f}" for f in
                                                    report["natural_frequencies"]))
    for d, name in enumerate(DOFS):
        peak = report["max_amplitude"][name]
        _write(f"{name:>8}: max amplitude {peak['amplitude']:.4g} {DOF_UNITS[d]} at "
               f"{peak['spindle_speed']:.1f} rpm")
    _write(f"{args.damping} damping; {other['damping']} damping would give: " + (
        "; ".join(f"{name} {peak['amplitude']:.4g} {DOF_UNITS[d]} at "
                  f"{peak['spindle_speed']:.1f} rpm"
                  for d, (name, peak) in enumerate(other["max_amplitude"].items()))
        if "max_amplitude" in other else other["not_computed"]))
    _write(f"{len(report['resonances'])} resonances k f = f_n (excited DOFs >= 5 % of the "
           "DOF's largest modal peak)")
    if critical is not None:
        _write(f"chatter: absolute stable depth {critical / MM:.4g} mm at the tool point "
               f"(cut a = {condition.axial_depth / MM:g} mm)")
    if args.output is not None:
        _write(f"wrote {args.output}")
    return 0


# -- hexvib map ----------------------------------------------------------------------------
def _ranges_csv(header: str, operations: tuple[str, ...], ranges: np.ndarray,
                unit_of: tuple[str, ...]) -> str:
    buffer = io.StringIO()
    buffer.write(f"# {header}\n")
    writer = csv.writer(buffer, lineterminator="\n")
    columns = ["operation"]
    for name, unit in zip(DOFS, unit_of, strict=True):
        columns += [f"{name}_min [{unit}]", f"{name}_max [{unit}]"]
    writer.writerow(columns)
    for o, op in enumerate(operations):
        writer.writerow([op, *(f"{v:.6g}" for v in ranges[o].ravel())])
    return buffer.getvalue()


def _save(fig: Any, path: Path) -> None:
    with atomic_output(path) as temporary:
        fig.savefig(temporary, format="png")


def _run_map_rendering(args: argparse.Namespace) -> int:
    from modalid.report.render import FigureRenderer

    # with --output, the figures render in worker processes, started while the map computes
    with FigureRenderer(workers=None if args.output is not None else 0,
                        preload=("hexvib.plot_milling",)):
        return _run_map(args)


def _run_map(args: argparse.Namespace) -> int:
    from hexvib import plot_milling

    operations = [_operation_condition(op, direction) for op, direction in PAPER_OPERATIONS]
    if args.operations:
        wanted = set(args.operations)
        operations = [c for c in operations
                      if f"{c.operation.value}-{c.direction.value}" in wanted]
    if args.heights is not None:
        if args.config:  # it would be ignored: the heights define the configurations
            raise MillingInputError("--config picks Table 2 configurations, --heights "
                                    "defines others instead: give one or the other")
        masses = args.masses or [40.6, 90.6]
        # numbered 1.. in grid order: the configuration column of safe_bands.csv
        configurations = [TableConfiguration(number=n, label=f"Z {z:g} mm, {m:g} kg",
                                             pose=Pose.from_mm_deg(0, 0, z), mass=m)
                          for n, (z, m) in enumerate(
                              ((z, m) for z in args.heights for m in masses), start=1)]
    elif args.masses:
        raise MillingInputError("--masses needs --heights (Table 2 fixes the masses)")
    else:
        _check_configurations(args.config or [])
        configurations = [PAPER_CONFIGURATIONS[n - 1] for n in (args.config or range(1, 7))]
    _check_speeds(args.rpm, len(configurations) * len(operations))
    skipped: list[str] = []
    dynamics, inputs, kept = _dynamics(args, configurations, skipped)
    sweep = sweep_spindle_speed(dynamics, operations, tuple(args.rpm))
    if args.output is not None:
        plot_milling.start_sweep_figures(sweep)  # rendered while the chatter limits compute
    table = resonance_table(dynamics, operations, (args.rpm[0], args.rpm[1]))
    chatter = None
    lobes = None
    if not args.no_chatter:
        chatter, lobes = chatter_limits(dynamics, operations, sweep.spindle_speed_rpm)
    safe_map = safe_operation_map(sweep, limit=args.limit, rotation_limit=args.rotation_limit,
                                  chatter_limit=chatter,
                                  axial_depth=[c.axial_depth for c in operations])
    table5 = table.frequency_ranges()
    table6 = sweep.vibration_ranges()
    fraction = safe_map.safe_fraction()
    forced_fraction = safe_map.safe_fraction(include_chatter=False)
    report: dict[str, Any] = {
        "configurations": [{"number": c.number, "label": d.label, "height": d.height,
                            "mass": d.mass,
                            "natural_frequencies": d.f_d.tolist()}
                           for c, d in zip(kept, dynamics, strict=True)],
        "operations": list(sweep.operations),
        "cutting_coefficients_source": TI6AL4V_BUDAK_1996.source,
        "limit": args.limit,
        "rotation_limit": args.rotation_limit,
        "table5_tooth_frequency_ranges": {
            op: {n: table5[o, d].tolist() for d, n in enumerate(DOFS)}
            for o, op in enumerate(sweep.operations)},
        "table6_vibration_ranges": {
            op: {n: table6[o, d].tolist() for d, n in enumerate(DOFS)}
            for o, op in enumerate(sweep.operations)},
        "safe_fraction": {d.label: dict(zip(sweep.operations, fraction[c].tolist(),
                                            strict=True))
                          for c, d in enumerate(dynamics)},
        "forced_safe_fraction": {d.label: dict(zip(sweep.operations,
                                                   forced_fraction[c].tolist(), strict=True))
                                 for c, d in enumerate(dynamics)},
        "chatter_critical_depth": None if lobes is None else {
            d.label: lobes[c][0].critical_depth for c, d in enumerate(dynamics)},
        "not_computed": skipped,
        "units": {**_UNITS, "table5_tooth_frequency_ranges": "Hz",
                  "table6_vibration_ranges": "m (u_*), rad (theta_*)", "safe_fraction": "1",
                  "forced_safe_fraction": "1"},
    }
    if args.output is not None:
        folder = args.output
        folder.mkdir(parents=True, exist_ok=True)
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(["configuration", "operation", "mode", "natural_frequency [Hz]",
                         "damping_ratio [1]", "harmonic", "tooth_frequency [Hz]",
                         "spindle_speed [rpm]", "excited_dofs"])
        for o, op in enumerate(sweep.operations):
            for row in _resonance_rows(table, o, 0.05):
                writer.writerow([row["configuration"], op, row["mode"],
                                 f"{row['natural_frequency']:.4f}",
                                 f"{row['damping_ratio']:.6f}", row["harmonic"],
                                 f"{row['tooth_frequency']:.4f}",
                                 f"{row['spindle_speed']:.3f}", " ".join(row["excited_dofs"])])
        atomic_write_text(folder / "resonances.csv", buffer.getvalue(), inputs=inputs.files)
        atomic_write_text(folder / "table5_tooth_frequency_ranges.csv", _ranges_csv(
            "tooth-passing frequencies [Hz] at which each DOF resonates (k f = f_n)",
            sweep.operations, table5, ("Hz",) * 6), inputs=inputs.files)
        atomic_write_text(folder / "table6_vibration_ranges.csv", _ranges_csv(
            "min / max over configurations of the largest amplitude over spindle speed",
            sweep.operations, table6, DOF_UNITS), inputs=inputs.files)
        from hexvib.report.tables import safe_bands_table  # the report's table, when written

        bands = safe_bands_table(safe_map, [c.number for c in kept], include_chatter=True)
        atomic_write_text(folder / "safe_bands.csv", bands.to_csv(), inputs=inputs.files)
        atomic_write_text(folder / "map.json", json.dumps(report, indent=1),
                          inputs=inputs.files)
        for path, figure in plot_milling.map_figures(sweep, lobes, safe_map, operations,
                                                     folder):
            _save(figure, path)
        report["output"] = str(folder)
    if args.json:
        _write(json.dumps(report, indent=2))
        return _skipped_exit(skipped)
    _write(f"{len(dynamics)} configurations x {len(operations)} cuts x "
           f"{sweep.spindle_speed_rpm.size} speeds; limit {args.limit:g} m")
    _write("Table 6 analogue, largest amplitude over speed, min..max over configurations:")
    for o, op in enumerate(sweep.operations):
        _write(f"  {op:>15}: " + "  ".join(
            f"{n} {table6[o, d, 0]:.2e}..{table6[o, d, 1]:.2e}" for d, n in enumerate(DOFS)))
    _write("safe share of the speed range, forced vibration only / with chatter:")
    for c, d in enumerate(dynamics):
        _write(f"  {d.label:>24}: " + "  ".join(
            f"{op} {forced_fraction[c, o]:.3f}/{fraction[c, o]:.3f}"
            for o, op in enumerate(sweep.operations)))
    if args.output is not None:
        _write(f"wrote tables and figures to {args.output}")
    return _skipped_exit(skipped)


def _skipped_exit(skipped: list[str]) -> int:
    """Exit code of a map that left configurations out (1, each named on stderr) or not (0)."""
    for line in skipped:
        sys.stderr.write(f"hexvib: {line}\n")
    return 1 if skipped else 0


def add_milling_parsers(subparsers: Any) -> None:
    """Add ``milling`` and ``map`` to a ``hexvib`` subparsers object."""

    milling = subparsers.add_parser(
        "milling", help="platform vibration under the paper's milling forces",
        description="Steady-state vibration of the table under roughing or finishing forces "
                    "(Ti6Al4V, 3-flute 20 mm end mill) over spindle speed, with the resonance "
                    "speeds and the chatter limit at the tool point.")
    milling.add_argument("--operation", choices=("roughing", "finishing"), required=True,
                         help="the paper's cuts (Table 5, Ti6Al4V):\n"
                              "roughing = axial depth a 4 mm, full slot (a_e 20 mm), f_z "
                              "0.15 mm per tooth\n"
                              "finishing = axial depth a 1 mm, full slot, f_z 0.10 mm per tooth")
    milling.add_argument("--direction", choices=("up", "down"), required=True,
                         help="up (conventional) or down (climb) milling")
    where = milling.add_mutually_exclusive_group(required=True)
    where.add_argument("--pose", nargs=6, type=real(),
                       metavar=("X", "Y", "Z", "RX", "RY", "RZ"),
                       help="platform centre [mm] and angles [deg] (needs --mass)")
    where.add_argument("--config", type=integer(), metavar="1..6",
                       help="a Table 2 configuration, centre at X = Y = 0, no rotation:\n"
                            + _CONFIGURATIONS_HELP)
    milling.add_argument("--mass", type=MASS_KG, metavar="KG",
                         help="moving mass with --pose, platform plus payload [kg], within the "
                              "geometry's payload range")
    milling.add_argument("--output", type=Path, metavar="FILE",
                         help="write the per-speed table (CSV, or JSON with --json; default: "
                              "print the summary only)")
    _add_common(milling)
    milling.set_defaults(func=_run_milling)

    maps = subparsers.add_parser(
        "map", help="safe spindle speeds and heights for the four cuts",
        description="Sweeps over spindle speed for Table 2's configurations (or a height x "
                    "mass grid) and the four cuts; writes Table 5 / 6 analogues, the safe "
                    "spindle-speed bands for an amplitude limit and figures.")
    maps.add_argument("--config", type=integer(), nargs="+", metavar="N",
                      help="Table 2 configurations (default: all six):\n" + _CONFIGURATIONS_HELP)
    maps.add_argument("--heights", type=real(), nargs="+", metavar="MM",
                      help="platform heights Z [mm] instead of Table 2 (X = Y = 0, no rotation)")
    maps.add_argument("--masses", type=MASS_KG, nargs="+", metavar="KG",
                      help="moving masses [kg] with --heights, within the geometry's payload "
                           "range (default: 40.6 90.6)")
    maps.add_argument("--operations", nargs="+", metavar="OP",
                      choices=[f"{op}-{d}" for op, d in PAPER_OPERATIONS],
                      help="subset of roughing-up roughing-down finishing-up finishing-down "
                           "(default: all four)")
    maps.add_argument("--limit", type=real(low=0.0, low_open=True, unit="m"),
                      default=_DEFAULT_LIMIT, metavar="M",
                      help="allowed translation amplitude [m] of a safe speed")
    maps.add_argument("--rotation-limit", type=real(low=0.0, low_open=True, unit="rad"),
                      metavar="RAD",
                      help="allowed rotation amplitude [rad] (default: rotations not checked)")
    maps.add_argument("--output", type=output_folder, metavar="DIR",
                      help="folder for tables (CSV, JSON) and figures (PNG); created if needed, "
                           "files of the same names replaced (default: print the summary only)")
    _add_common(maps)
    maps.set_defaults(func=_run_map_rendering)
