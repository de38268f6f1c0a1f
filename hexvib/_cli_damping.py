"""Command-line options of the damping model: ``--damping`` and ``--loss-factor``."""

from __future__ import annotations

import argparse
from typing import Any

from hexvib.damping import DAMPING_MODELS
from hexvib.errors import HexvibInputError
from modalid._cliargs import real

__all__ = ["add_damping_arguments", "damping_options", "other_damping"]


def add_damping_arguments(parser: argparse.ArgumentParser) -> None:
    """``--damping {viscous,hysteretic}`` and ``--loss-factor ETA``."""
    parser.add_argument("--damping", choices=DAMPING_MODELS, default="viscous",
                        help="platform damping model: 'viscous' pods C_T(L) (the paper's, "
                             "default) or 'hysteretic' complex pod stiffness K_T (1 + j eta) "
                             "(hexvib.damping)")
    parser.add_argument("--loss-factor", type=real(low=0.0, high=1.0, unit="1"),
                        metavar="ETA",
                        help="hysteretic loss factor of every pod [1], 0 <= ETA <= 1 "
                             "(default: 2 zeta of the pod table at each pod's length); only "
                             "with --damping hysteretic")


def damping_options(args: argparse.Namespace) -> dict[str, Any]:
    """Keyword arguments of :meth:`hexvib.model.PlatformModel.at_pose` for the options."""
    if args.loss_factor is not None and args.damping != "hysteretic":
        raise HexvibInputError("--loss-factor goes with --damping hysteretic")
    return {"damping": args.damping, "loss_factor": args.loss_factor}


def other_damping(args: argparse.Namespace) -> argparse.Namespace:
    """The same options with the other damping model (its default loss factor)."""
    other = "viscous" if args.damping == "hysteretic" else "hysteretic"
    return argparse.Namespace(**{**vars(args), "damping": other, "loss_factor": None})
