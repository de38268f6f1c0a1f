"""Quality gates shared by every fit (private): resolvability and fit quality.

A fit that cannot be trusted says so: an unresolved peak is refused (or, on request, its
damping ratio reported as an upper bound), and a model that does not describe the band is
marked ``quality = "poor"``. The single-mode fits (:mod:`modalid.identify.sdof`) and the
multi-mode fits (:mod:`modalid.identify.mdof`) apply the same rules.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

QUALITIES = ("good", "poor")

POOR_FIT_ERROR = 0.2
"""Fit (synthesis) error ``||H - H_fit|| / ||H||`` above which a fit is ``"poor"`` [1].

Noise alone gives about ``10^(-SNR/20)``: 0.1 at 20 dB, 0.01 at 40 dB. A fit above 0.2 leaves
more of the FRF unexplained than noise of 14 dB SNR would: a mode missed, two modes in a
single-mode band, or no resonance at all (the failures measured in issue reports were 0.7 to
0.998)."""

MIN_HALF_POWER_LINES = 3
"""Lines at or above half the peak power that a non-parametric fit needs to read a bandwidth.

An infinitely sharp peak puts at most two lines above half of its largest line (midway
between them); three lines mean a half-power band of at least about two line spacings."""


def half_power_lines(power: NDArray[np.float64]) -> tuple[int, int]:
    """(index of the largest line, number of contiguous lines at or above half its power)."""
    k = int(np.argmax(power))
    threshold = 0.5 * power[k]
    lo = k
    while lo > 0 and power[lo - 1] >= threshold:
        lo -= 1
    hi = k
    while hi < power.size - 1 and power[hi + 1] >= threshold:
        hi += 1
    return k, hi - lo + 1


def zeta_upper_bound(f_n: float, df: float, n_lines: int) -> float:
    """Upper bound on ``zeta`` [1] of a peak with ``n_lines`` lines in its half-power band.

    Those lines are contiguous and ``df`` [Hz] apart, so the half-power band (of width
    ``2 zeta f_n``) is shorter than ``(n_lines + 1) df``.
    """
    return min((n_lines + 1) * df / (2.0 * f_n), 0.999)


def quality(fit_error: float, max_fit_error: float) -> str:
    """``"poor"`` when ``fit_error`` exceeds ``max_fit_error`` (or is not finite), else
    ``"good"``."""
    return "good" if np.isfinite(fit_error) and fit_error <= max_fit_error else "poor"


def check_max_fit_error(max_fit_error: float) -> float:
    """``max_fit_error`` as a float, checked to be a finite number > 0."""
    value = float(max_fit_error)
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"max_fit_error must be a finite number > 0, got {max_fit_error!r}")
    return value
