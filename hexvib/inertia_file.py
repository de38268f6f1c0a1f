"""Inertia files: the moving mass's rigid-body properties, one body per mass, as JSON.

Written by ``hexvib update`` (:mod:`hexvib.update`) and read by every command that takes
``--inertia-file FILE``. Format (units are required and checked)::

    {
      "bodies": [
        {"mass": 40.6,
         "inertia": [[0.67, 0, 0], [0, 0.67, 0], [0, 0, 0.96]],
         "centre_of_mass": [0, 0, 0],
         "description": "fitted to modes.json"}
      ],
      "units": {"mass": "kg", "inertia": "kg m^2", "centre_of_mass": "m"}
    }

``inertia`` is the tensor about the body's mass centre with components in ``{P}`` (or its
three principal values), ``centre_of_mass`` the mass centre in ``{P}``, as
:class:`~hexvib.inertia.PlatformInertia`. Several bodies (one per moving mass) may be given; a
command uses the body whose mass equals its ``--mass``. Any other keys (``fit``: the update's
record) are kept for the reader and ignored.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hexvib.errors import HexvibInputError
from hexvib.inertia import PlatformInertia
from modalid.errors import InputFileError
from modalid.io.atomic import atomic_write_text

__all__ = ["INERTIA_FILE_UNITS", "body_for_mass", "inertia_file_dict", "read_inertia_file",
           "write_inertia_file"]

INERTIA_FILE_UNITS = {"mass": "kg", "inertia": "kg m^2", "centre_of_mass": "m"}
"""Units of an inertia file's body keys (required in its ``units`` object)."""

_MASS_RTOL = 1e-9


def inertia_file_dict(bodies: Sequence[PlatformInertia], *,
                      extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """JSON-ready inertia file content for ``bodies`` (plus ``extra`` top-level keys)."""
    payload: dict[str, Any] = {
        "bodies": [
            {"mass": body.mass, "inertia": body.inertia.tolist(),
             "centre_of_mass": body.centre_of_mass.tolist(), "description": body.description}
            for body in bodies
        ],
        "units": dict(INERTIA_FILE_UNITS),
    }
    if extra:
        payload.update(extra)
    return payload


def write_inertia_file(path: str | Path, bodies: Sequence[PlatformInertia], *,
                       extra: Mapping[str, Any] | None = None,
                       inputs: Sequence[str | Path] = ()) -> Path:
    """Write an inertia file atomically (never over one of ``inputs``)."""
    text = json.dumps(inertia_file_dict(bodies, extra=extra), indent=2, allow_nan=False) + "\n"
    return atomic_write_text(path, text, inputs=tuple(inputs))


def read_inertia_file(path: str | Path) -> tuple[PlatformInertia, ...]:
    """The bodies of an inertia file (module docstring).

    Raises
    ------
    InputFileError
        The file is missing, not JSON, lacks a key or its units, or holds an unusable body
        (names the file, the body and the key).
    """
    file = Path(path)
    try:
        data = json.loads(file.read_bytes())
    except OSError as err:
        raise InputFileError(file, f"cannot read inertia file: {err.strerror}") from err
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise InputFileError(file, f"not a valid inertia file (JSON): {err}") from err
    if not isinstance(data, Mapping) or not isinstance(data.get("bodies"), list):
        raise InputFileError(file, "an inertia file needs a 'bodies' list")
    units = data.get("units")
    if not isinstance(units, Mapping):
        raise InputFileError(file, "missing 'units' (mass in kg, inertia in kg m^2, "
                                   "centre_of_mass in m)")
    for key, unit in INERTIA_FILE_UNITS.items():
        if units.get(key) != unit:
            raise InputFileError(file, f"units[{key!r}] must be {unit!r}, got "
                                       f"{units.get(key)!r}")
    if not data["bodies"]:
        raise InputFileError(file, "'bodies' is empty")
    bodies = []
    for number, entry in enumerate(data["bodies"], start=1):
        try:
            if not isinstance(entry, Mapping):
                raise HexvibInputError("must be an object")
            bodies.append(PlatformInertia(
                float(entry["mass"]), np.asarray(entry["inertia"], dtype=np.float64),
                np.asarray(entry.get("centre_of_mass", (0.0, 0.0, 0.0)), dtype=np.float64),
                str(entry.get("description", f"{file.name} body {number}"))))
        except KeyError as err:
            raise InputFileError(file, f"body {number}: missing key {err.args[0]!r}") from err
        except (HexvibInputError, TypeError, ValueError) as err:
            raise InputFileError(file, f"body {number}: {err}") from err
    masses = [body.mass for body in bodies]
    for i, mass in enumerate(masses):
        if any(abs(mass - other) <= _MASS_RTOL * mass for other in masses[:i]):
            raise InputFileError(file, f"two bodies have the mass {mass:g} kg")
    return tuple(bodies)


def body_for_mass(bodies: Sequence[PlatformInertia], mass: float,
                  path: str | Path) -> PlatformInertia:
    """The body of an inertia file whose mass is ``mass`` [kg].

    Raises
    ------
    InputFileError
        No body has that mass (names the file, the mass and the masses it holds).
    """
    for body in bodies:
        if abs(body.mass - float(mass)) <= _MASS_RTOL * body.mass:
            return body
    held = ", ".join(f"{body.mass:g}" for body in bodies)
    raise InputFileError(Path(path), f"no body of mass {float(mass):g} kg (the file holds "
                                     f"{held} kg)")
