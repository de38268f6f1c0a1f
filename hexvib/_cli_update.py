"""``hexvib update``: fit the platform inertia to measured modes, write an inertia file.

Exit codes: 0 fitted; 1 the fit did not converge (the last iterate is printed, no file is
written); 2 bad input (one line, from :func:`hexvib.cli.main`). Output goes to stdout through
``sys.stdout.write``, errors to stderr.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from hexvib._cliopts import MASS_KG, add_model_arguments, model_inputs
from hexvib.errors import HexvibInputError, UpdateConvergenceError
from modalid._cliargs import integer, real

__all__ = ["register_update"]

_UNITS = {"tilt_inertia": "kg m^2", "torsion_inertia": "kg m^2", "centre_height": "m"}


def _echo(text: str) -> None:
    sys.stdout.write(text + "\n")


def _run_update(args: argparse.Namespace) -> int:
    from hexvib.inertia_file import write_inertia_file
    from hexvib.pose import Pose
    from hexvib.update import read_measured_modes, update_inertia

    measured = read_measured_modes(args.measured)
    inputs = model_inputs(args)
    if len(inputs.pods) != 1:
        raise HexvibInputError(f"update takes one pod table, got {len(inputs.pods)}")
    if args.output is not None and args.output.suffix.lower() != ".json":
        raise HexvibInputError(f"{args.output}: --output must end in .json (an inertia file)")
    try:
        result = update_inertia(
            measured, inputs.geometry, inputs.pods[0], initial=inputs.inertia_of,
            pose=None if args.pose is None else Pose.from_mm_deg(*args.pose), mass=args.mass,
            mass_form=args.mass_form, fit_centre_height=args.fit_centre_height,
            max_evaluations=args.max_evaluations, allow_near_singular=args.allow_near_singular)
    except UpdateConvergenceError as err:
        sys.stderr.write(f"hexvib: error: {' '.join(str(err).split())}\n")
        return 1
    payload = result.to_dict()
    if args.output is not None:
        write_inertia_file(args.output, result.bodies, extra={"fit": payload},
                           inputs=(args.measured, *inputs.files))
        payload["output"] = str(args.output)
    if args.json:
        _echo(json.dumps(payload, indent=2, allow_nan=False))
        return 0
    _echo(f"{args.measured}: {len(result.residuals)} measured modes in "
          f"{len(result.matching)} test(s); {len(result.names)} parameters; weighting "
          f"{result.weighting}; {result.n_evaluations} evaluations")
    for name, value, std in zip(result.names, result.values, result.std, strict=True):
        unit = _UNITS[name.split("@")[0]]
        spread = f"+- {std:.3g}" if np.isfinite(std) else "(std unknown)"
        _echo(f"  {name:<28} {value:.6g} {spread} {unit}")
    _echo(f"{'test':>16} {'mode':>4} {'label':>10} {'f_meas [Hz]':>12} {'f_model [Hz]':>13} "
          f"{'rel':>8} {'MAC':>5}")
    for r in result.residuals:
        mac = "" if r.mac is None else f"{r.mac:.3f}"
        _echo(f"{r.test[-16:]:>16} {r.mode:>4} {r.model_label:>10} {r.f_measured:>12.2f} "
              f"{r.f_model:>13.2f} {100 * r.relative:>+7.2f}% {mac:>5}")
    for note in result.notes:
        _echo(f"note: {note}")
    if args.output is not None:
        _echo(f"wrote {args.output}")
    return 0


def register_update(subparsers: Any) -> None:
    """Add ``hexvib update`` to the ``hexvib`` subcommands."""

    parser = subparsers.add_parser(
        "update", help="fit the platform inertia to measured modes (model updating)",
        description="Least-squares fit of the platform's tilt and torsion inertia (and, with "
                    "--fit-centre-height, its mass-centre height) to measured platform "
                    "natural frequencies, with standard deviations and residuals; writes an "
                    "inertia file the other commands take (--inertia-file). File schema and "
                    "method: docs/hexvib_updating.md.")
    parser.add_argument("--measured", type=Path, required=True, metavar="FILE",
                        help="measured modes JSON (native, `hexvib modes --json` or "
                             "`modalid fit` output)")
    parser.add_argument("--pose", nargs=6, type=real(),
                        metavar=("X", "Y", "Z", "RX", "RY", "RZ"),
                        help="pose [mm, deg] of tests that give none (default: each test's own)")
    parser.add_argument("--mass", type=MASS_KG, metavar="KG",
                        help="moving mass [kg] of tests that give none (default: each test's "
                             "own)")
    parser.add_argument("--fit-centre-height", action="store_true",
                        help="also fit the mass-centre height (needs --mass-form rigid_body)")
    parser.add_argument("--max-evaluations", type=integer(low=1), default=200, metavar="N",
                        help="most model evaluations before the fit gives up (exit 1; "
                             "default: 200)")
    parser.add_argument("--allow-near-singular", action="store_true",
                        help="accept near-singular test poses (docs/hexvib_singularity.md)")
    parser.add_argument("--output", type=Path, metavar="FILE.json",
                        help="write the fitted inertia file (default: print only)")
    add_model_arguments(parser, single_pose=False)
    parser.set_defaults(func=_run_update)
