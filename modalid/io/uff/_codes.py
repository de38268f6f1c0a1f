"""UFF 58 codes this package reads and writes: function types, ordinate types, units."""

from __future__ import annotations

from modalid.units import Quantity

FUNCTION_NAMES = {
    0: "general function", 1: "time response", 2: "auto spectrum", 3: "cross spectrum",
    4: "frequency response function", 5: "transmissibility", 6: "coherence",
    7: "auto correlation", 8: "cross correlation", 9: "power spectral density",
    12: "spectrum", 26: "multiple coherence",
}
TIME_FUNCTION, FRF_FUNCTION, COHERENCE_FUNCTION = 1, 4, 6
ABSCISSA_TIME, ABSCISSA_FREQUENCY = 17, 18
FORCE_TYPE = 13

# ordinate specific data type -> (translational, rotational) quantity
SPEC_QUANTITY = {
    8: (Quantity.DISPLACEMENT, Quantity.ANGLE),
    9: (Quantity.FORCE, Quantity.MOMENT),
    11: (Quantity.VELOCITY, Quantity.ANGULAR_VELOCITY),
    12: (Quantity.ACCELERATION, Quantity.ANGULAR_ACCELERATION),
    13: (Quantity.FORCE, Quantity.MOMENT),
}
# (length, force) unit exponents of those types, translational / rotational (Addendum A)
SPEC_EXPONENTS = {
    8: ((1, 0), (0, 0)), 9: ((0, 1), (1, 1)), 11: ((1, 0), (0, 0)), 12: ((1, 0), (0, 0)),
    13: ((0, 1), (1, 1)),
}
QUANTITY_SPEC = {
    Quantity.DISPLACEMENT: 8, Quantity.ANGLE: 8, Quantity.VELOCITY: 11,
    Quantity.ANGULAR_VELOCITY: 11, Quantity.ACCELERATION: 12,
    Quantity.ANGULAR_ACCELERATION: 12, Quantity.FORCE: 13, Quantity.MOMENT: 13,
    Quantity.VOLTAGE: 0,
}
ID_WIDTH = 80
SI_UNITS_164 = {"type": 164, "units_code": 1, "units_description": "SI", "temp_mode": 1,
                 "length": 1.0, "force": 1.0, "temp": 1.0, "temp_offset": 273.15}


