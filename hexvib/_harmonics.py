"""Bookkeeping shared by the spindle-speed, resonance and safe-map modules.

``K(n) = max(K_force, ceil(f_cover / f(n)))`` harmonics are kept at tooth frequency ``f(n)``
(:mod:`hexvib.spindle` module notes); ``COVER`` is ``f_cover`` over the highest natural
frequency.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from hexvib.dynamics import PlatformDynamics
from hexvib.errors import MillingInputError
from hexvib.milling import MillingCondition, harmonics_for_accuracy

COVER = 1.25
"""Harmonics reach ``COVER`` x the highest natural frequency of the platform."""


def operation_label(condition: MillingCondition) -> str:
    """``"<operation>-<direction>"`` of a cut, e.g. ``"roughing-up"``."""
    return f"{condition.operation.value}-{condition.direction.value}"


def dynamics_list(platform: PlatformDynamics | Sequence[PlatformDynamics]
                  ) -> tuple[PlatformDynamics, ...]:
    """One configuration or several as a non-empty tuple."""
    items = (platform,) if isinstance(platform, PlatformDynamics) else tuple(platform)
    if not items:
        raise MillingInputError("no platform configuration given")
    return items


def condition_list(conditions: MillingCondition | Sequence[MillingCondition]
                   ) -> tuple[MillingCondition, ...]:
    """One cut or several as a non-empty tuple."""
    items = (conditions,) if isinstance(conditions, MillingCondition) else tuple(conditions)
    if not items:
        raise MillingInputError("no milling condition given")
    return items


def force_orders(conditions: tuple[MillingCondition, ...], rms_tolerance: float,
                 n_harmonics: int | None) -> list[int]:
    """``K_force`` of each cut: ``n_harmonics`` if given, else the ``rms_tolerance`` count."""
    if n_harmonics is not None:
        if isinstance(n_harmonics, bool) or int(n_harmonics) != n_harmonics or n_harmonics < 0:
            raise MillingInputError(f"n_harmonics must be an integer >= 0, got {n_harmonics!r}")
        return [int(n_harmonics)] * len(conditions)
    return [max(1, harmonics_for_accuracy(c, rms_tolerance=rms_tolerance)) for c in conditions]


def orders_at(tooth_freq: NDArray[np.float64], force_order: int, cover: float | None
              ) -> NDArray[np.int64]:
    """``K(n)`` for each tooth frequency [Hz]; ``cover`` [Hz] None keeps ``force_order``."""
    base = np.full(tooth_freq.shape, force_order, dtype=np.int64)
    if cover is None:
        return base
    return np.maximum(base, np.ceil(cover / tooth_freq).astype(np.int64))
