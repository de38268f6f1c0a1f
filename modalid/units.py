"""Physical quantities, SI units and the conversion of file unit strings at ingest.

Everything inside :mod:`modalid` is SI (m, s, kg, N, rad; Hz for frequency axes). Unit strings
found in files (``"g"``, ``"mm/s^2"``, ``"mV/N"`` ...) are converted once, here.

Named conversions for input and display, used by both packages: a value given in a unit times
the constant of that unit is SI (``z_mm * MM`` [m], ``angle_deg * DEG`` [rad]); an SI value
times ``PER_<unit>`` is in that unit for display (``length * PER_MM`` [mm],
``amplitude * PER_MICRO`` [µm]). Each pair is two exact decimal constants rather than one
constant and its reciprocal, so ``x * PER_MM`` and ``x / MM`` are not mixed for one job.
"""

from __future__ import annotations

import math
import re
from enum import StrEnum

from modalid.errors import UnitError

__all__ = [
    "DEG",
    "MICRO",
    "MM",
    "PER_DEG",
    "PER_MICRO",
    "PER_MM",
    "Quantity",
    "parse_unit",
    "si_unit",
]

STANDARD_GRAVITY = 9.80665  # [m/s^2]

MM = 1e-3
"""One millimetre [m]."""
PER_MM = 1e3
"""Millimetres per metre (display of lengths in mm)."""
MICRO = 1e-6
"""One micrometre [m] (or microradian [rad])."""
PER_MICRO = 1e6
"""Micrometres per metre (display of small amplitudes in µm, µrad)."""
DEG = math.pi / 180.0
"""One degree [rad]."""
PER_DEG = 180.0 / math.pi
"""Degrees per radian."""


class Quantity(StrEnum):
    """The physical quantity a channel measures."""

    FORCE = "force"
    ACCELERATION = "acceleration"
    VELOCITY = "velocity"
    DISPLACEMENT = "displacement"
    MOMENT = "moment"
    ANGLE = "angle"
    ANGULAR_VELOCITY = "angular_velocity"
    ANGULAR_ACCELERATION = "angular_acceleration"
    VOLTAGE = "voltage"

    @property
    def derivative_order(self) -> int | None:
        """Time-derivative order of a motion quantity (0 displacement ... 2 acceleration)."""
        return _ORDER.get(self)

    @property
    def is_motion(self) -> bool:
        """Whether this quantity is a (linear or angular) motion."""
        return self in _ORDER

    @property
    def is_load(self) -> bool:
        """Whether this quantity is a force or moment (an FRF input)."""
        return self in (Quantity.FORCE, Quantity.MOMENT)


_ORDER = {
    Quantity.DISPLACEMENT: 0,
    Quantity.VELOCITY: 1,
    Quantity.ACCELERATION: 2,
    Quantity.ANGLE: 0,
    Quantity.ANGULAR_VELOCITY: 1,
    Quantity.ANGULAR_ACCELERATION: 2,
}

_SI = {
    Quantity.FORCE: "N",
    Quantity.ACCELERATION: "m/s^2",
    Quantity.VELOCITY: "m/s",
    Quantity.DISPLACEMENT: "m",
    Quantity.MOMENT: "N m",
    Quantity.ANGLE: "rad",
    Quantity.ANGULAR_VELOCITY: "rad/s",
    Quantity.ANGULAR_ACCELERATION: "rad/s^2",
    Quantity.VOLTAGE: "V",
}

# unit string (normalised: lower case, no blanks, '**' -> '^') -> (quantity, factor to SI)
_UNITS: dict[str, tuple[Quantity, float]] = {
    "n": (Quantity.FORCE, 1.0),
    "kn": (Quantity.FORCE, 1e3),
    "mn": (Quantity.FORCE, 1e-3),
    "lbf": (Quantity.FORCE, 4.4482216152605),
    "m/s^2": (Quantity.ACCELERATION, 1.0),
    "m/s2": (Quantity.ACCELERATION, 1.0),
    "ms^-2": (Quantity.ACCELERATION, 1.0),
    "mm/s^2": (Quantity.ACCELERATION, 1e-3),
    "mm/s2": (Quantity.ACCELERATION, 1e-3),
    "g": (Quantity.ACCELERATION, STANDARD_GRAVITY),
    "m/s": (Quantity.VELOCITY, 1.0),
    "mm/s": (Quantity.VELOCITY, 1e-3),
    "m": (Quantity.DISPLACEMENT, 1.0),
    "mm": (Quantity.DISPLACEMENT, 1e-3),
    "um": (Quantity.DISPLACEMENT, 1e-6),
    "µm": (Quantity.DISPLACEMENT, 1e-6),
    "nm": (Quantity.DISPLACEMENT, 1e-9),
    "nm_torque": (Quantity.MOMENT, 1.0),
    "rad": (Quantity.ANGLE, 1.0),
    "mrad": (Quantity.ANGLE, 1e-3),
    "urad": (Quantity.ANGLE, 1e-6),
    "µrad": (Quantity.ANGLE, 1e-6),
    "deg": (Quantity.ANGLE, 0.017453292519943295),
    "rad/s": (Quantity.ANGULAR_VELOCITY, 1.0),
    "rad/s^2": (Quantity.ANGULAR_ACCELERATION, 1.0),
    "v": (Quantity.VOLTAGE, 1.0),
    "mv": (Quantity.VOLTAGE, 1e-3),
}


def _normalise(unit: str) -> str:
    text = unit.strip().replace("**", "^").replace("²", "^2")
    # torque: "N m", "Nm", "N*m", "N.m" (case matters: "nm" is the nanometre)
    if re.fullmatch(r"N\s*[*.]?\s*m", text):
        return "nm_torque"
    return re.sub(r"\s+", "", text).lower()


def si_unit(quantity: Quantity) -> str:
    """SI unit string of a quantity, for example ``"m/s^2"`` for acceleration."""
    return _SI[Quantity(quantity)]


def parse_unit(unit: str, *, expected: Quantity | None = None) -> tuple[Quantity, float]:
    """Quantity and factor to SI of a unit string.

    Parameters
    ----------
    unit : str
        Unit as written in a file, for example ``"g"``, ``"mm/s^2"``, ``"kN"``.
        ``"nm"`` is nanometre; a torque is written ``"N m"``, ``"N*m"`` or ``"N.m"``.
    expected : Quantity, optional
        The quantity the unit must measure.

    Returns
    -------
    quantity : Quantity
        The quantity the unit measures.
    factor : float
        Multiply a value in ``unit`` by this to get SI.

    Raises
    ------
    UnitError
        If the unit is unknown or measures another quantity than ``expected``.

    Examples
    --------
    >>> parse_unit("g")
    (<Quantity.ACCELERATION: 'acceleration'>, 9.80665)
    """
    key = _normalise(unit)
    if key not in _UNITS:
        known = ", ".join(sorted({u for u in _UNITS if u != "nm_torque"} | {"N m"}))
        raise UnitError(unit, f"unknown unit '{unit}' (known: {known})")
    quantity, factor = _UNITS[key]
    if expected is not None and quantity != Quantity(expected):
        raise UnitError(
            unit,
            f"unit '{unit}' measures {quantity.value}, expected {Quantity(expected).value}",
            expected=Quantity(expected).value,
        )
    return quantity, factor
