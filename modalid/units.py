"""Physical quantities, SI units and the conversion of file unit strings at ingest.

Everything inside :mod:`modalid` is SI (m, s, kg, N, rad; Hz for frequency axes). Unit strings
found in files (``"g"``, ``"mm/s^2"``, ``"mV/N"`` ...) are converted once, here.

Beyond the table of plain units, a label is read as an expression: atoms (``m``, ``mm``,
``µm``, ``in``, ``s``, ``ms``, ``N``, ``kN``, ``lbf``, ``g`` = standard gravity, ``rad``,
``deg``, ``V``, ``mV``, ``1``), powers (``^2``, ``**2``, ``s2``, ``²``, ``³``, ``⁻²``),
products and quotients (``*`` and ``/`` left to right: ``m/s/N`` is ``(m/s)/N``; ``·``,
``.`` and a blank bind tighter: ``rad/N m`` is ``rad/(N m)``), with parentheses.
:func:`parse_frf_unit` reads an FRF's label, output over input, in any of the forms vendors
write: ``(m/s²)/N``, ``m/s^2/N``, ``(1/N)*(m/s²)``,
``g/N``, ``m/N``, and ``(m/s²)(N)`` (two groups side by side: output, then input, as
SignalCalc-style exports label them). A label that cannot be read is a
:class:`~modalid.errors.UnitError` that names it.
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
    "parse_frf_unit",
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
    if key in _UNITS:
        quantity, factor = _UNITS[key]
    else:
        factor, dims = _expression(unit)
        quantity = _QUANTITY_OF.get(_key(dims))  # type: ignore[assignment]
        if quantity is None:
            known = ", ".join(sorted({u for u in _UNITS if u != "nm_torque"} | {"N m"}))
            raise UnitError(unit, f"unknown unit '{unit}': it measures {_describe(dims)}, "
                            f"no quantity of a modal test (known: {known}, and their "
                            "products, quotients and powers)")
    if expected is not None and quantity != Quantity(expected):
        raise UnitError(
            unit,
            f"unit '{unit}' measures {quantity.value}, expected {Quantity(expected).value}",
            expected=Quantity(expected).value,
        )
    return quantity, factor


# -- unit expressions -------------------------------------------------------------------
Dims = dict[str, int]

# atom -> (factor to SI, dimensions over the base symbols m, s, N, rad, V)
_ATOMS: dict[str, tuple[float, Dims]] = {
    "1": (1.0, {}),
    "m": (1.0, {"m": 1}), "mm": (1e-3, {"m": 1}), "cm": (1e-2, {"m": 1}),
    "um": (1e-6, {"m": 1}), "µm": (1e-6, {"m": 1}), "μm": (1e-6, {"m": 1}),
    "nm": (1e-9, {"m": 1}), "in": (0.0254, {"m": 1}), "ft": (0.3048, {"m": 1}),
    "s": (1.0, {"s": 1}), "ms": (1e-3, {"s": 1}), "sec": (1.0, {"s": 1}),
    "N": (1.0, {"N": 1}), "kN": (1e3, {"N": 1}), "mN": (1e-3, {"N": 1}),
    "lbf": (4.4482216152605, {"N": 1}), "Nm": (1.0, {"N": 1, "m": 1}),
    "g": (STANDARD_GRAVITY, {"m": 1, "s": -2}), "G": (STANDARD_GRAVITY, {"m": 1, "s": -2}),
    "rad": (1.0, {"rad": 1}), "mrad": (1e-3, {"rad": 1}), "urad": (1e-6, {"rad": 1}),
    "µrad": (1e-6, {"rad": 1}), "deg": (0.017453292519943295, {"rad": 1}),
    "V": (1.0, {"V": 1}), "mV": (1e-3, {"V": 1}),
}
_QUANTITY_OF: dict[tuple[tuple[str, int], ...], Quantity] = {
    (("m", 1),): Quantity.DISPLACEMENT,
    (("m", 1), ("s", -1)): Quantity.VELOCITY,
    (("m", 1), ("s", -2)): Quantity.ACCELERATION,
    (("N", 1),): Quantity.FORCE,
    (("N", 1), ("m", 1)): Quantity.MOMENT,
    (("rad", 1),): Quantity.ANGLE,
    (("rad", 1), ("s", -1)): Quantity.ANGULAR_VELOCITY,
    (("rad", 1), ("s", -2)): Quantity.ANGULAR_ACCELERATION,
    (("V", 1),): Quantity.VOLTAGE,
}
_SUPERSCRIPTS = str.maketrans("⁰¹²³⁴⁵⁶⁷⁸⁹⁻", "0123456789-")
_TOKEN = re.compile(r"\s*(\(|\)|/|\*\*|\*|·|⋅|\^|-?\d+|[⁰¹²³⁴⁵⁶⁷⁸⁹⁻]+|[A-Za-zµμ]+|\.|\s)")


def _key(dims: Dims) -> tuple[tuple[str, int], ...]:
    order = ("N", "rad", "m", "s", "V")
    return tuple((d, dims[d]) for d in sorted(dims, key=order.index) if dims[d])


def _describe(dims: Dims) -> str:
    return " ".join(f"{d}^{e}" if e != 1 else d for d, e in _key(dims)) or "a pure number"


def _combine(a: Dims, b: Dims, sign: int) -> Dims:
    out = dict(a)
    for d, e in b.items():
        out[d] = out.get(d, 0) + sign * e
    return {d: e for d, e in out.items() if e}


def _tokens(label: str) -> list[str]:
    text = label.strip()
    tokens, pos = [], 0
    while pos < len(text):
        match = _TOKEN.match(text, pos)
        if match is None:
            raise UnitError(label, f"unknown unit '{label}': cannot read "
                            f"'{text[pos:]}'")
        pos = match.end()
        if match.group(1).strip():
            tokens.append(match.group(1))
        elif tokens and tokens[-1] != " ":
            tokens.append(" ")
    return [t for i, t in enumerate(tokens)
            if t != " " or (0 < i < len(tokens) - 1 and tokens[i - 1] not in "(/*·⋅^"
                            and tokens[i + 1] not in ")/*·⋅^")]


class _Parser:
    """Recursive descent over the tokens of a unit label."""

    def __init__(self, label: str) -> None:
        self.label = label
        self.tokens = _tokens(label)
        self.pos = 0

    def fail(self, what: str) -> UnitError:
        return UnitError(self.label, f"unknown unit '{self.label}': {what}")

    def peek(self) -> str | None:
        return self.tokens[self.pos] if self.pos < len(self.tokens) else None

    def take(self) -> str:
        token = self.peek()
        if token is None:
            raise self.fail("it ends too early")
        self.pos += 1
        return token

    def expression(self) -> tuple[float, Dims]:
        """Products and quotients by ``*`` and ``/``, left to right."""
        factor, dims = self.product()
        while self.peek() in ("/", "*"):
            sign = -1 if self.take() == "/" else 1
            f, d = self.product()
            factor = factor / f if sign < 0 else factor * f
            dims = _combine(dims, d, sign)
        return factor, dims

    def product(self) -> tuple[float, Dims]:
        """Products written ``·``, ``.`` or with a blank, which bind tighter than ``/``."""
        factor, dims = self.power()
        while self.peek() not in (None, ")", "/", "*"):
            if self.peek() in ("·", "⋅", ".", " "):
                self.take()
            f, d = self.power()
            factor, dims = factor * f, _combine(dims, d, 1)
        return factor, dims

    def power(self) -> tuple[float, Dims]:
        token = self.take()
        if token == "(":
            factor, dims = self.expression()
            if self.take() != ")":
                raise self.fail("a parenthesis is not closed")
        elif re.fullmatch(r"[A-Za-zµμ]+", token) or token == "1":
            factor, dims = self.atom(token)
        else:
            raise self.fail(f"'{token}' where a unit is expected")
        exponent = 1
        nxt = self.peek()
        if nxt in ("^", "**"):
            self.take()
            exponent = self.integer(self.take())
        elif nxt is not None and (re.fullmatch(r"-?\d+", nxt) or nxt[0] in "⁰¹²³⁴⁵⁶⁷⁸⁹⁻"):
            exponent = self.integer(self.take())
        return factor**exponent, {d: e * exponent for d, e in dims.items()}

    def integer(self, token: str) -> int:
        text = token.translate(_SUPERSCRIPTS)
        if not re.fullmatch(r"-?\d+", text):
            raise self.fail(f"'{token}' is not an integer power")
        return int(text)

    def atom(self, token: str) -> tuple[float, Dims]:
        if token in _ATOMS:
            return _ATOMS[token]
        # a digit glued to a letter was split off by the tokenizer; 'm2' etc. arrive whole
        match = re.fullmatch(r"([A-Za-zµμ]+?)(\d)", token)
        if match and match.group(1) in _ATOMS:
            factor, dims = _ATOMS[match.group(1)]
            n = int(match.group(2))
            return factor**n, {d: e * n for d, e in dims.items()}
        raise self.fail(f"'{token}' is not a unit (known atoms: "
                        f"{', '.join(sorted(_ATOMS))})")


def _expression(label: str) -> tuple[float, Dims]:
    """Factor to SI and dimensions of a unit label; UnitError naming it when unreadable."""
    if not label or not label.strip():
        raise UnitError(label, "empty unit label")
    parser = _Parser(label.replace("**", "^"))
    factor, dims = parser.expression()
    if parser.peek() is not None:
        raise parser.fail(f"unexpected '{parser.peek()}'")
    return factor, dims


def parse_frf_unit(label: str) -> tuple[Quantity, Quantity, float]:
    """Output quantity, input quantity and factor to SI of an FRF's unit label.

    Parameters
    ----------
    label : str
        For example ``"(m/s²)/N"``, ``"m/s^2/N"``, ``"(1/N)*(m/s²)"``, ``"g/N"``,
        ``"m/N"``, ``"(m/s²)(N)"`` (two groups side by side: output, then input).

    Returns
    -------
    output, input : Quantity
        A motion and a force or moment.
    factor : float
        Multiply a value in ``label`` by this to get SI (output SI unit per input SI unit).

    Raises
    ------
    UnitError
        If the label cannot be read or is not motion over force / moment (names it).

    Examples
    --------
    >>> parse_frf_unit("g/N")
    (<Quantity.ACCELERATION: 'acceleration'>, <Quantity.FORCE: 'force'>, 9.80665)
    """
    side_by_side = re.fullmatch(r"\s*\(([^()]*)\)\s*\(([^()]*)\)\s*", label or "")
    if side_by_side:
        out_q, out_f = parse_unit(side_by_side.group(1))
        in_q, in_f = parse_unit(side_by_side.group(2))
        if out_q.is_motion and in_q.is_load:
            return out_q, in_q, out_f / in_f
        raise UnitError(label, f"FRF unit '{label}': {out_q.value} ({side_by_side.group(1)}) "
                        f"over {in_q.value} ({side_by_side.group(2)}) is not motion over "
                        "force or moment")
    factor, dims = _expression(label)
    for load, load_dims in ((Quantity.FORCE, {"N": 1}), (Quantity.MOMENT, {"N": 1, "m": 1})):
        motion = _QUANTITY_OF.get(_key(_combine(dims, load_dims, 1)))
        if motion is not None and motion.is_motion:
            return motion, load, factor
    raise UnitError(label, f"FRF unit '{label}' measures {_describe(dims)}, not a motion over "
                    "a force or moment (for example (m/s^2)/N, g/N, m/N)")
