"""Command-line options and model inputs shared by every ``hexvib`` subcommand.

:func:`add_model_arguments` adds the geometry / pods / mass / inertia options and
:func:`model_inputs` reads what they name; :func:`check_mass` is the one payload-range rule.
Imported by :mod:`hexvib.cli`, :mod:`hexvib._cli_milling` and :mod:`hexvib._cli_update`.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from modalid_datasets import dataset_path

from hexvib.errors import HexvibInputError
from hexvib.geometry import HexapodGeometry
from hexvib.inertia import PlatformInertia
from hexvib.pods import PodTables
from modalid._cliargs import real
from modalid.io.podtable import read_podtable_csv
from modalid.podtable import PodTable

__all__ = [
    "MASS_KG",
    "MAX_POINT_MM",
    "ModelInputs",
    "add_model_arguments",
    "add_pod_range_arguments",
    "check_mass",
    "model_inputs",
    "pods_of",
    "point_mm",
]

MAX_POINT_MM = 1e4  # a load / tool point 10 m from {P} is a unit slip (mm), not the table

MASS_KG = real(low=0.0, low_open=True, unit="kg")
"""Type of every moving-mass option [kg]: finite and > 0 (the payload range is checked next)."""

point_mm = real(low=-MAX_POINT_MM, high=MAX_POINT_MM, unit="mm")
"""Type of a coordinate of a load or tool point in ``{P}`` [mm], within 10 m of the origin."""


def add_model_arguments(parser: argparse.ArgumentParser, *, single_pose: bool = True) -> None:
    """Options shared by the subcommands: geometry, pods, mass, inertia, mass form (and pose)."""
    if single_pose:
        parser.add_argument("--pose", nargs=6, type=real(), required=True,
                            metavar=("X", "Y", "Z", "RX", "RY", "RZ"),
                            help="platform centre position [mm] and angles of R = Rz Ry Rx "
                                 "[deg], as the paper's Table 2 (e.g. 0 0 930 0 0 0)")
        parser.add_argument("--mass", type=MASS_KG, required=True, metavar="KG",
                            help="moving mass, platform plus payload [kg], within the "
                                 "geometry's payload range (paper: 40.6-90.6 kg)")
        parser.add_argument("--pod-tables", type=Path, metavar="FILE",
                            help="per-pod table CSV: the pod table CSV with a 'pod' column "
                                 "(1-6), one table per pod (hexvib.pods); not with --pods")
        parser.add_argument("--allow-near-singular", action="store_true",
                            help="accept a pose whose pod-length error gain exceeds the "
                                 "singularity margin (docs/hexvib_singularity.md); default: "
                                 "such a pose is refused")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--inertia", nargs=3, type=real(low=0.0, low_open=True, unit="kg m^2"),
                       metavar=("IXX", "IYY", "IZZ"),
                       help="principal inertia of platform plus payload about the {P} origin "
                            "[kg m^2], each > 0, mass centre at the origin (default: see "
                            "--payload-shape)")
    group.add_argument("--inertia-file", type=Path, metavar="FILE",
                       help="inertia file (JSON, one body per mass, as `hexvib update` writes; "
                            "docs/hexvib_updating.md)")
    group.add_argument("--payload-shape", choices=("cube", "scaled"), default="cube",
                       help="default inertia: 'cube' = bare platform plus a steel cube on its "
                            "top face (default); 'scaled' = bare platform scaled to the mass")
    parser.add_argument("--pods", type=Path, nargs="+" if not single_pose else None,
                        metavar="FILE",
                        help="pod table CSV (default: the bundled paper Table 1)")
    parser.add_argument("--geometry", type=Path, metavar="FILE",
                        help="geometry TOML / JSON (default: the paper's Appendix 1)")
    add_pod_range_arguments(parser)
    parser.add_argument("--mass-form", choices=("rigid_body", "paper"), default="paper",
                        help="M_V block-diagonal as eq. (10) ('paper', default) or with the "
                             "translation-rotation coupling of an offset mass centre "
                             "('rigid_body')")
    parser.add_argument("--json", action="store_true",
                        help="print JSON (with a units object) instead of text")


def add_pod_range_arguments(parser: argparse.ArgumentParser) -> None:
    """``--extrapolate`` and ``--constant-pods``: what to do beyond the tested pod lengths."""
    parser.add_argument("--extrapolate", action="store_true",
                        help="compute poses whose pod lengths are outside the pod table's "
                             "tested range by continuing its law beyond the end rows (1/K_T "
                             "and C_T linear in L), marked as extrapolated; default: such "
                             "poses are reported and not computed")
    parser.add_argument("--constant-pods", action="store_true",
                        help="use a one-row pod table's K_T and C_T at every pod length")


@dataclass(frozen=True)
class ModelInputs:
    """Geometry, pod tables, inertia factory and the input files they came from."""

    geometry: HexapodGeometry
    pods: tuple[PodTable, ...]
    inertia_of: Callable[[float], PlatformInertia]
    inertia_text: str
    files: tuple[Path, ...]
    pod_tables: PodTables | None = None
    pod_tables_path: Path | None = None


def pods_of(args: argparse.Namespace, inputs: ModelInputs) -> PodTable | PodTables:
    """The per-pod tables of ``--pod-tables`` if given, else the first ``--pods`` table."""
    return inputs.pod_tables if inputs.pod_tables is not None else inputs.pods[0]


def model_inputs(args: argparse.Namespace) -> ModelInputs:
    """Read the geometry and pod tables named by :func:`add_model_arguments` options."""
    files: list[Path] = []
    if args.geometry is not None:
        geometry = HexapodGeometry.from_file(args.geometry)
        files.append(args.geometry)
    else:
        geometry = HexapodGeometry.paper()
    pod_files = args.pods if isinstance(args.pods, list) else (
        [args.pods] if args.pods is not None else [])
    if pod_files:
        pods = tuple(read_podtable_csv(path) for path in pod_files)
        files.extend(pod_files)
        if getattr(args, "constant_pods", False):
            for path, table in zip(pod_files, pods, strict=True):
                if table.n_rows != 1:
                    raise HexvibInputError(
                        f"{path}: --constant-pods needs a one-row pod table; this one has "
                        f"{table.n_rows} rows ({table.range_text})")
            pods = tuple(table.as_constant() for table in pods)
    else:
        pods = (read_podtable_csv(dataset_path("paper_table1.csv")),)
    if args.inertia is not None:
        principal = np.asarray(args.inertia, dtype=np.float64)

        def inertia_of(mass: float) -> PlatformInertia:
            return PlatformInertia(mass, np.diag(principal), description=(
                f"given principal inertia {principal.tolist()} kg m^2 about the {{P}} origin"))

        text = f"--inertia {principal.tolist()} kg m^2"
    elif args.inertia_file is not None:
        from hexvib.inertia_file import body_for_mass, read_inertia_file

        bodies, inertia_path = read_inertia_file(args.inertia_file), args.inertia_file
        files.append(inertia_path)

        def inertia_of(mass: float) -> PlatformInertia:
            return body_for_mass(bodies, mass, inertia_path)

        text = f"--inertia-file {inertia_path}"
    elif args.payload_shape == "scaled":
        def inertia_of(mass: float) -> PlatformInertia:
            return PlatformInertia.paper_default().scaled_to(mass)

        text = "bare platform scaled to the mass"
    else:
        inertia_of = PlatformInertia.paper_default
        text = "bare platform + steel payload cube (PlatformInertia.paper_default)"
    return ModelInputs(geometry, pods, inertia_of, text, tuple(files))


def check_mass(mass: float, geometry: HexapodGeometry, option: str = "--mass") -> None:
    """The one rule for every moving mass of the command line: inside the payload range.

    Raises
    ------
    HexvibInputError
        If ``mass`` [kg] is outside ``geometry.payload_mass_range`` (names the option).
    """
    low, high = geometry.payload_mass_range
    if not (low - 1e-9 <= mass <= high + 1e-9):
        raise HexvibInputError(
            f"{option} {mass:g} kg is outside the geometry's payload range {low:g}-{high:g} kg"
        )
