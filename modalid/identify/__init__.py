"""Modal identification: single-mode fits in a band, MDOF fits over a band, pole selection.

FRF in, :class:`ModeEstimate` (one mode of one output / input pair) or :class:`ModalFit`
(every mode of a band, all pairs) out; :mod:`modalid.stiffness` turns a mode into pod
stiffness.
"""

from modalid.identify._gates import POOR_FIT_ERROR
from modalid.identify.mdof import (
    DEFAULT_ORDERS,
    MdofMethod,
    ModalFit,
    default_orders,
    estimate_poles,
    fit_lsfd,
    fit_mdof,
    mac,
)
from modalid.identify.repeats import with_repeat_uncertainty
from modalid.identify.sdof import (
    MIN_LINES,
    ModeEstimate,
    SdofMethod,
    fit_circle,
    fit_half_power,
    fit_mode,
    fit_peak,
    fit_sdof,
)
from modalid.identify.stabilization import (
    PoleCluster,
    RejectedPole,
    StabilizationChart,
    select_poles,
)

__all__ = [
    "DEFAULT_ORDERS",
    "MIN_LINES",
    "POOR_FIT_ERROR",
    "MdofMethod",
    "ModalFit",
    "ModeEstimate",
    "PoleCluster",
    "RejectedPole",
    "SdofMethod",
    "StabilizationChart",
    "default_orders",
    "estimate_poles",
    "fit_circle",
    "fit_half_power",
    "fit_lsfd",
    "fit_mdof",
    "fit_mode",
    "fit_peak",
    "fit_sdof",
    "mac",
    "select_poles",
    "with_repeat_uncertainty",
]
