"""Command line: ``hexvib modes | harmonic | sweep`` (the only hexvib module that prints).

Poses are given in mm and degrees (as the paper's Table 2), loads in N and N m in ``{P}``.
Any :class:`~hexvib.errors.HexvibError` or :class:`~modalid.errors.ModalidError` ends the run
with one line on stderr and exit code 2.

Adding a subcommand: write ``register(subparsers)`` that calls ``subparsers.add_parser(...)``
and ``set_defaults(func=run)`` with ``run(args) -> int``, and append ``(name, register)`` to
:data:`COMMANDS`. :func:`hexvib._cliopts.add_model_arguments` and
:func:`hexvib._cliopts.model_inputs` give the shared geometry / pods / mass / inertia options.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import sys
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from hexvib import __version__
from hexvib._cli_damping import add_damping_arguments, damping_options
from hexvib._cli_milling import add_milling_parsers
from hexvib._cli_update import register_update
from hexvib._cliopts import (
    MASS_KG,
    MAX_POINT_MM,
    ModelInputs,
    add_model_arguments,
    add_pod_range_arguments,
    check_mass,
    model_inputs,
    pods_of,
    point_mm,
)
from hexvib.errors import HexvibError, HexvibInputError
from hexvib.modal import STATUS_CODES, ModeLabel, modal_analysis
from hexvib.model import DOFS, PlatformModel
from hexvib.pods import PodTables
from hexvib.pose import Pose
from hexvib.response import harmonic_response, response_to_load
from hexvib.sweep import sweep_workspace
from hexvib.uncertainty import frequency_uncertainty
from modalid._cliargs import (
    CliParser,
    integer,
    one_line_warnings,
    output_folder,
    real,
    require_memory,
)
from modalid.errors import ModalidError
from modalid.io.atomic import atomic_write_text
from modalid.units import DEG, MM, PER_DEG, PER_MM

__all__ = ["COMMANDS", "build_parser", "main"]

_BYTES_PER_LINE = 4096  # harmonic: 6x6 complex FRF, amplitudes and CSV text per line, upper
_BYTES_PER_POSE = 4096  # sweep: 6x6 matrices, eigen-solution and CSV row per grid point, upper

_UNITS_MODES = {
    "natural_frequencies": "Hz",
    "f_n": "Hz",
    "f_n_std": "Hz (standard deviation from the pod table's k_t_std, hexvib.uncertainty; "
               "absent without it)",
    "zeta": "1 (modal approximation phi^T C phi / (2 omega))",
    "zeta_state_space": "1 (from the complex eigenvalues)",
    "shape": "mass-normalised (phi^T M_V phi = 1); u_*: m per sqrt(kg), theta_*: rad per "
             "sqrt(kg m^2) of modal mass",
    "energy": "1 (share of the mode's kinetic energy per DOF)",
    "pose": "mm, deg",
    "pod_lengths": "mm",
    "mass": "kg",
    "inertia_about_origin": "kg m^2 (about the {P} origin, {P} axes)",
}


def _single_model(args: argparse.Namespace) -> tuple[PlatformModel, ModelInputs]:
    inputs = model_inputs(args)
    check_mass(args.mass, inputs.geometry)
    pose = Pose.from_mm_deg(*args.pose)
    if args.pod_tables is not None:
        if args.pods is not None:
            raise HexvibInputError("give --pods (one table for every pod) or --pod-tables "
                                   "(one per pod), not both")
        inputs = replace(inputs, files=(*inputs.files, args.pod_tables),
                         pod_tables=PodTables.read_csv(args.pod_tables),
                         pod_tables_path=args.pod_tables)
    pods = pods_of(args, inputs)
    model = PlatformModel.at_pose(inputs.geometry, pose, pods,
                                  inputs.inertia_of(args.mass), mass_form=args.mass_form,
                                  extrapolate=args.extrapolate,
                                  allow_near_singular=args.allow_near_singular,
                                  **damping_options(args))
    return model, inputs


def _model_summary(model: PlatformModel, inputs: ModelInputs) -> dict[str, Any]:
    pose = model.pose.to_mm_deg()
    return {
        "pose": dict(zip(("x", "y", "z", "rx", "ry", "rz"), pose.round(9).tolist(),
                         strict=True)),
        "mass": model.inertia.mass,
        "inertia": model.inertia.description,
        "inertia_about_origin": model.inertia.about_origin().round(9).tolist(),
        "mass_form": model.mass_form,
        "geometry": inputs.geometry.name,
        "pods": dict(inputs.pods[0].provenance).get("path", "paper Table 1"),
        **({"pod_tables": str(inputs.pod_tables_path)} if inputs.pod_tables else {}),
        "damping": model.damping_model,
        "pod_lengths": (model.pod_lengths / MM).round(6).tolist(),
    }


# -- modes --------------------------------------------------------------------------------
def _run_modes(args: argparse.Namespace) -> int:
    model, inputs = _single_model(args)
    modes = modal_analysis(model)
    if args.json:
        report = _model_summary(model, inputs)
        assert modes.zeta_state_space is not None
        report["natural_frequencies"] = modes.f_n.tolist()
        spread = frequency_uncertainty(model, pods_of(args, inputs))
        report["modes"] = [
            {
                "f_n": float(modes.f_n[r]),
                **({"f_n_std": float(spread.f_n_std[r])} if spread.parameters else {}),
                "zeta": float(modes.zeta[r]),
                "zeta_state_space": float(modes.zeta_state_space[r]),
                "label": str(modes.labels[r]),
                "shape": dict(zip(DOFS, modes.mode_shapes[:, r].tolist(), strict=True)),
                "energy": dict(zip(DOFS, modes.energy[r].round(12).tolist(), strict=True)),
            }
            for r in range(6)
        ]
        report["units"] = _UNITS_MODES
        print(json.dumps(report, indent=2))
        return 0
    print(f"pose {model.pose.describe()}; mass {model.inertia.mass:g} kg ({inputs.inertia_text}); "
          f"M_V form {model.mass_form}; {model.damping_model} damping")
    print("pod lengths [mm]: " + " ".join(f"{v / MM:.2f}" for v in model.pod_lengths))
    print(f"{'mode':>4} {'f_n [Hz]':>10} {'zeta':>9} {'label':>10}  dominant energy share")
    for r in range(6):
        share = float(np.max(modes.energy[r]))
        print(f"{r + 1:>4} {modes.f_n[r]:>10.2f} {modes.zeta[r]:>9.5f} {modes.labels[r]:>10}  "
              f"{share:.3f}")
    return 0


def _register_modes(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "modes", help="natural frequencies, damping and mode shapes at one pose",
        description="Undamped natural frequencies [Hz], damping ratios and mass-normalised "
                    "mode shapes of the platform at one pose.")
    add_model_arguments(parser)
    add_damping_arguments(parser)
    parser.set_defaults(func=_run_modes)


# -- harmonic -----------------------------------------------------------------------------
def _run_harmonic(args: argparse.Namespace) -> int:
    if not (0 <= args.fmin < args.fmax):
        raise HexvibInputError(f"need 0 <= --fmin < --fmax, got {args.fmin:g}, {args.fmax:g}")
    require_memory(args.n, _BYTES_PER_LINE, "frequency lines (--n)", HexvibInputError)
    model, inputs = _single_model(args)
    freq = np.linspace(args.fmin, args.fmax, args.n)
    point = np.asarray(args.point, dtype=np.float64) * MM
    amplitudes = response_to_load(model, freq, args.force, args.moment, point)
    if not np.all(np.isfinite(amplitudes)):
        raise HexvibInputError(
            f"the response to --force {' '.join(map(str, args.force))} N, --moment "
            f"{' '.join(map(str, args.moment))} N m overflows; give loads of a machine")
    magnitude = np.abs(amplitudes)
    peaks = np.argmax(magnitude, axis=1)
    if args.output is not None:
        suffix = args.output.suffix.lower()
        if suffix == ".uff":
            from modalid.io.uff import write_uff_frf

            frf = harmonic_response(model, freq, point_p=point)
            write_uff_frf(frf, args.output, inputs=inputs.files)
        elif suffix == ".csv":
            atomic_write_text(args.output, _harmonic_csv(freq, amplitudes, args),
                              inputs=inputs.files)
        else:
            raise HexvibInputError(f"{args.output}: --output must end in .csv or .uff")
    units = {name: ("m" if name.startswith("u_") else "rad") for name in DOFS}
    if args.json:
        report = _model_summary(model, inputs)
        report["load"] = {"force": list(args.force), "moment": list(args.moment),
                          "point": list(args.point)}
        report["peaks"] = {
            name: {"freq": float(freq[peaks[j]]), "amplitude": float(magnitude[j, peaks[j]])}
            for j, name in enumerate(DOFS)
        }
        report["units"] = {"freq": "Hz", "amplitude": units, "force": "N", "moment": "N m",
                           "point": "mm in {P}", "pose": "mm, deg", "mass": "kg",
                           "pod_lengths": "mm"}
        if args.output is not None:
            report["output"] = str(args.output)
        print(json.dumps(report, indent=2))
        return 0
    print(f"pose {model.pose.describe()}; mass {model.inertia.mass:g} kg; "
          f"{args.n} lines {args.fmin:g}-{args.fmax:g} Hz; {model.damping_model} damping")
    for j, name in enumerate(DOFS):
        print(f"{name:>8}: peak {magnitude[j, peaks[j]]:.4g} {units[name]} at "
              f"{freq[peaks[j]]:.2f} Hz")
    if args.output is not None:
        print(f"wrote {args.output}")
    return 0


def _harmonic_csv(freq: np.ndarray, amplitudes: np.ndarray, args: argparse.Namespace) -> str:
    buffer = io.StringIO()
    buffer.write(f"# hexvib harmonic: pose {list(args.pose)} (mm, deg), mass {args.mass} kg, "
                 f"force {list(args.force)} N at {list(args.point)} mm in {{P}}, moment "
                 f"{list(args.moment)} N m; {args.damping} damping; "
                 "x(t) = Re(X exp(j omega t))\n")
    writer = csv.writer(buffer, lineterminator="\n")
    header = ["freq [Hz]"]
    for name in DOFS:
        unit = "m" if name.startswith("u_") else "rad"
        header += [f"{name}_re [{unit}]", f"{name}_im [{unit}]", f"{name}_abs [{unit}]"]
    writer.writerow(header)
    for k, f in enumerate(freq):
        row = [repr(float(f))]
        for j in range(6):
            value = complex(amplitudes[j, k])
            row += [repr(value.real), repr(value.imag), repr(abs(value))]
        writer.writerow(row)
    return buffer.getvalue()


def _register_harmonic(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "harmonic", help="harmonic response to a force / moment given in {P}",
        description="Complex amplitudes of the platform DOFs under a harmonic force at a "
                    "point of the platform and a moment, both in {P}.")
    add_model_arguments(parser)
    add_damping_arguments(parser)
    parser.add_argument("--force", nargs=3, type=real(unit="N"), required=True,
                        metavar=("FX", "FY", "FZ"), help="force amplitude in {P} [N]")
    parser.add_argument("--moment", nargs=3, type=real(unit="N m"), default=[0.0, 0.0, 0.0],
                        metavar=("MX", "MY", "MZ"), help="moment amplitude in {P} [N m]")
    parser.add_argument("--point", nargs=3, type=point_mm, default=[0.0, 0.0, 0.0],
                        metavar=("PX", "PY", "PZ"),
                        help="force application point in {P} [mm], each within "
                             f"+-{MAX_POINT_MM:g} mm (default: the {{P}} origin)")
    parser.add_argument("--fmin", type=real(low=0.0, unit="Hz"), required=True, metavar="HZ",
                        help="first frequency [Hz], >= 0")
    parser.add_argument("--fmax", type=real(low=0.0, low_open=True, unit="Hz"), required=True,
                        metavar="HZ", help="last frequency [Hz], > FMIN")
    parser.add_argument("--n", type=integer(low=2), default=2001, metavar="LINES",
                        help="number of frequency lines [1], evenly spaced from --fmin to "
                             "--fmax; refused when they cannot fit in memory")
    parser.add_argument("--output", type=Path, metavar="FILE",
                        help=".csv: the response amplitudes; .uff: the 6x6 receptance FRF "
                             "(default: print the peaks only)")
    parser.set_defaults(func=_run_harmonic)


# -- sweep --------------------------------------------------------------------------------
def _range(values: Sequence[float] | None, default: float, scale: float) -> np.ndarray:
    """Sweep axis [SI]: ``values`` (low, high, count) or the one point ``default``, both in
    command-line units and multiplied by ``scale``."""
    if values is None:
        return np.array([default]) * scale
    low, high, count = values
    if count < 1 or count != int(count):
        raise HexvibInputError(f"a range needs a whole number of points >= 1, got {count:g}")
    require_memory(count, 8, "points of one sweep axis", HexvibInputError)
    return np.linspace(low, high, int(count)) * scale


def _run_sweep(args: argparse.Namespace) -> int:
    inputs = model_inputs(args)
    geometry = inputs.geometry
    masses = np.asarray(args.mass if args.mass else geometry.payload_mass_range, dtype=float)
    for mass in masses:
        check_mass(float(mass), geometry)
    z_default = 0.5 * sum(geometry.stroke_z)
    x, y = _range(args.x, 0.0, MM), _range(args.y, 0.0, MM)
    z = _range(args.z, z_default / MM, MM)
    rx, ry, rz = (_range(values, 0.0, DEG) for values in (args.rx, args.ry, args.rz))
    n_points = float(np.prod([axis.size for axis in (x, y, z, rx, ry, rz)], dtype=float))
    require_memory(n_points * masses.size * len(inputs.pods), _BYTES_PER_POSE,
                   "grid points (--x ... --rz, --mass, --pods)", HexvibInputError)
    result = sweep_workspace(geometry, inputs.pods, x=x, y=y, z=z, rx=rx, ry=ry, rz=rz,
                             masses=masses, inertia=inputs.inertia_of, mass_form=args.mass_form,
                             extrapolate=args.extrapolate)
    summary = _sweep_summary(result)
    problems = _sweep_problems(result)
    if args.output is not None:
        if args.output.suffix.lower() != ".csv":
            raise HexvibInputError(f"{args.output}: sweep --output must end in .csv")
        atomic_write_text(args.output, _sweep_csv(result), inputs=inputs.files)
    if args.json:
        summary["units"] = {"f_n": "Hz", "mass": "kg", "x": "mm", "y": "mm", "z": "mm",
                            "rx": "deg", "ry": "deg", "rz": "deg"}
        if args.output is not None:
            summary["output"] = str(args.output)
        summary["problems"] = problems
        print(json.dumps(summary, indent=2))
        return 1 if problems else 0
    print(f"{summary['n_points']} grid points, {summary['n_valid']} computed")
    if summary["n_extrapolated"]:
        print(f"  {summary['n_extrapolated']:>8} computed with pod values extrapolated beyond "
              "the tested range (--extrapolate)")
    for code, count in summary["status"].items():
        print(f"  {count:>8} {code}")
    for label, band in summary["frequency_range"].items():
        if band is not None:
            print(f"  {label:>10}: {band[0]:8.2f} .. {band[1]:8.2f} Hz")
    if args.output is not None:
        print(f"wrote {args.output}")
    for line in problems:
        print(f"hexvib: {line}", file=sys.stderr)
    return 1 if problems else 0


def _sweep_problems(result: Any) -> list[str]:
    """Why a sweep ran only in part: pods outside a table's tested range, or nothing computed."""
    problems = []
    for index, table in enumerate(result.pod_tables):
        outside = int(np.sum(result.status[index] == 2))
        if outside:
            hint = ("pass --constant-pods to use the one-row table at every length"
                    if table.n_rows == 1 else "pass --extrapolate to extrapolate by the pod "
                    "table's law")
            problems.append(f"{outside} grid points have pod lengths outside the tested range "
                            f"{table.range_text} of pod table {index}: not computed ({hint})")
    if not np.any(result.valid):
        problems.append("no grid point could be computed (see the status counts)")
    return problems


def _sweep_summary(result: Any) -> dict[str, Any]:
    ranges: dict[str, list[float] | None] = {}
    for label in ModeLabel:
        values = result.frequency_of(label)
        finite = values[np.isfinite(values)]
        ranges[label.value] = [float(finite.min()), float(finite.max())] if finite.size else None
    status = {STATUS_CODES[code]: int(np.sum(result.status == code)) for code in STATUS_CODES}
    return {"n_points": int(result.status.size), "n_valid": int(np.sum(result.valid)),
            "n_extrapolated": int(np.sum(result.extrapolated)),
            "status": status, "frequency_range": ranges, "settings": dict(result.settings)}


def _sweep_csv(result: Any) -> str:
    buffer = io.StringIO()
    buffer.write(f"# hexvib sweep; pod_table = index of the --pods table (0 = first); status "
                 f"codes: {STATUS_CODES}\n")
    writer = csv.writer(buffer, lineterminator="\n")
    header = ["pod_table [index]", "mass [kg]", "x [mm]", "y [mm]", "z [mm]", "rx [deg]",
              "ry [deg]", "rz [deg]", "status", "extrapolated"]
    header += [f"f_{r + 1} [Hz]" for r in range(6)] + [f"label_{r + 1}" for r in range(6)]
    header += [f"zeta_{r + 1} [1]" for r in range(6)]
    writer.writerow(header)
    scales = [1.0, 1.0, PER_MM, PER_MM, PER_MM, PER_DEG, PER_DEG, PER_DEG]
    for index in np.ndindex(result.status.shape):
        coordinates = [float(axis[i]) * s for axis, i, s in
                       zip(result.axes, index, scales, strict=True)]
        row = [int(coordinates[0]), *(f"{v:.10g}" for v in coordinates[1:])]
        row.append(int(result.status[index]))
        row.append(int(result.extrapolated[index]))
        row += [f"{v:.6f}" for v in result.f_n[index]]
        row += list(result.labels[index])
        row += [f"{v:.6g}" for v in result.zeta[index]]
        writer.writerow(row)
    return buffer.getvalue()


def _register_sweep(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "sweep", help="natural frequencies over a workspace grid",
        description="Natural frequencies over a grid of positions [mm], angles [deg], masses "
                    "[kg] and pod tables; poses outside the workspace are reported, not "
                    "dropped.")
    for axis, unit in (("x", "mm"), ("y", "mm"), ("z", "mm"), ("rx", "deg"), ("ry", "deg"),
                       ("rz", "deg")):
        parser.add_argument(f"--{axis}", nargs=3, type=real(), metavar=("MIN", "MAX", "N"),
                            help=f"{axis} range [{unit}] with N points, N a whole number >= 1 "
                                 f"(default: {'mid-stroke' if axis == 'z' else '0'} only)")
    parser.add_argument("--mass", type=MASS_KG, nargs="+", metavar="KG",
                        help="moving masses [kg], within the geometry's payload range (default: "
                             "both ends of that range)")
    add_model_arguments(parser, single_pose=False)
    parser.add_argument("--output", type=Path, metavar="FILE.csv",
                        help="write every grid point as a CSV row: pod_table [index] = which "
                             "--pods table (0 = the first), then mass, pose, status code, "
                             "f_1..f_6 [Hz], labels and zeta_1..zeta_6 (default: summary only)")
    parser.set_defaults(func=_run_sweep)



def _progress_bar() -> Callable[[str, int, int], None]:
    """A stderr progress bar per stage (only on a terminal)."""

    def report(stage: str, done: int, total: int) -> None:
        if not sys.stderr.isatty() or total <= 0:
            return
        width = 30
        filled = int(width * done / total)
        sys.stderr.write(f"\r      {stage:<24} [{'#' * filled}{'.' * (width - filled)}] "
                         f"{done}/{total}")
        if done >= total:
            sys.stderr.write("\n")
        sys.stderr.flush()

    return report


def _run_main(args: argparse.Namespace) -> int:
    from hexvib.run import run_main_job
    from hexvib.study import StudySettings
    from modalid.report.render import FigureRenderer

    # the reports' figures render in worker processes
    with FigureRenderer(preload=("hexvib.report.figures", "modalid.report.figures")):
        result = run_main_job(args.manifest, args.output,
                              settings=StudySettings(fast=args.fast,
                                                     extrapolate=args.extrapolate),
                              constant_pods=args.constant_pods, log=print,
                              progress=_progress_bar(), damping=args.damping)
    print(f"done in {result.seconds:.1f} s: {len(result.campaign.tests)} pod tests "
          f"({len(result.campaign.failed)} failed); report: {result.folder / 'index.html'}")
    if not result.ok:
        print(f"hexvib: error: the run is incomplete ({len(result.problems)} problems, listed "
              f"above and in {result.folder / 'index.html'})", file=sys.stderr)
        return 1
    return 0


def _register_run(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "run", help="main job: identify the pod tests, then the full platform study and reports")
    parser.add_argument("manifest", nargs="?", type=Path, metavar="MANIFEST",
                        help="campaign manifest (default: the bundled pod campaign)")
    parser.add_argument("--output", type=output_folder, default=Path("reports"), metavar="DIR",
                        help="reports go to DIR/<campaign>/, built aside and swapped in whole "
                             "(default: reports)")
    parser.add_argument("--fast", action="store_true",
                        help="coarser spindle-speed grid (25 rpm; resonance speeds are still "
                             "added) for a quick look")
    add_pod_range_arguments(parser)
    parser.add_argument("--damping", choices=("viscous", "hysteretic"),
                        help="platform damping model (hexvib.damping); default the manifest's "
                             "[defaults] damping, else 'viscous' (the paper's)")
    parser.set_defaults(func=_run_main)

COMMANDS: list[tuple[str, Callable[[Any], None]]] = [
    ("run", _register_run),
    ("modes", _register_modes),
    ("harmonic", _register_harmonic),
    ("sweep", _register_sweep),
    ("milling", add_milling_parsers),  # registers `milling` and `map`
    ("update", register_update),
]
"""Subcommand registrars, in help order; append ``(name, register)`` to add one."""


def build_parser() -> argparse.ArgumentParser:
    """The ``hexvib`` argument parser with every subcommand of :data:`COMMANDS`."""
    parser = CliParser(
        prog="hexvib",
        description="Vibration of a hexapod machine-tool table on six pods.\nPoses in mm and "
                    "degrees, masses in kg, loads in N and N m, frequencies in Hz, spindle "
                    "speeds in rpm; SI in the files. Exit codes: 0 success, 1 a campaign ran "
                    "only in part, 2 bad input (one line on stderr).")
    parser.add_argument("--version", action="version", version=f"hexvib {__version__}")
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for _, register in COMMANDS:
        register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (2 on a hexvib / modalid error)."""
    args = build_parser().parse_args(argv)
    with one_line_warnings("hexvib"):
        try:
            return int(args.func(args))
        except (HexvibError, ModalidError) as err:
            message = " ".join(str(err).split())
        except OSError as err:
            name = f"{err.filename}: " if err.filename else ""
            message = " ".join(f"{name}{err.strerror or err}".split())
    print(f"hexvib: error: {message}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
