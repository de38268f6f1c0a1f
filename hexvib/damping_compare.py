"""What the other damping model gives in the milling study: peak amplitudes both ways.

The platform study (:func:`hexvib.study.run_platform_study`) computes its milling sweep with
the chosen damping model (:mod:`hexvib.damping`). All resonant amplitudes scale with
``1 / zeta``, and the two readings of one pod test differ by an order of magnitude in platform
``zeta`` (viscous ~0.1 %, hysteretic ~3 %), so the study also sweeps the same configurations
and cuts with the other model and keeps, per configuration, cut and DOF, the largest amplitude
over spindle speed and its speed, both ways (:class:`DampingComparison`). No chatter limits
are computed for the other model.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hexvib.dynamics import PlatformDynamics
from hexvib.milling import MillingCondition
from hexvib.spindle import SpindleSweep, sweep_spindle_speed

__all__ = ["DampingComparison", "compare_damping"]


@dataclass(frozen=True, slots=True)
class DampingComparison:
    """Peak milling amplitudes under the damping model used and under the other one.

    Parameters
    ----------
    used, other : str
        The damping models (``"viscous"`` / ``"hysteretic"``).
    configurations, operations : tuple of str
        Labels of the axes below.
    peak_used, peak_other : ndarray, shape (n_config, n_op, 6)
        Largest amplitude over spindle speed per DOF [m, rad].
    speed_used, speed_other : ndarray, shape (n_config, n_op, 6)
        Spindle speed of that amplitude [rpm].
    zeta_used, zeta_other : ndarray, shape (n_config, 6)
        Damping ratios of the platform modes [1] (``-Re lambda / |lambda|``).
    """

    used: str
    other: str
    configurations: tuple[str, ...]
    operations: tuple[str, ...]
    peak_used: NDArray[np.float64]
    peak_other: NDArray[np.float64]
    speed_used: NDArray[np.float64]
    speed_other: NDArray[np.float64]
    zeta_used: NDArray[np.float64]
    zeta_other: NDArray[np.float64]

    def __post_init__(self) -> None:
        for name in ("peak_used", "peak_other", "speed_used", "speed_other", "zeta_used",
                     "zeta_other"):
            array = np.array(getattr(self, name), dtype=np.float64)
            array.setflags(write=False)
            object.__setattr__(self, name, array)

    @property
    def ratio(self) -> NDArray[np.float64]:
        """``peak_other / peak_used`` (n_config, n_op, 6) [1]; NaN where nothing moves."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.peak_used > 0, self.peak_other / self.peak_used, np.nan)


def _peaks(sweep: SpindleSweep) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    amplitude = sweep.amplitude  # (n_config, n_op, 6, n_speed)
    worst = np.argmax(amplitude, axis=-1)
    return (np.take_along_axis(amplitude, worst[..., None], axis=-1)[..., 0],
            sweep.spindle_speed_rpm[worst])


def compare_damping(used: SpindleSweep, used_model: str,
                    other: Sequence[PlatformDynamics],
                    conditions: Sequence[MillingCondition],
                    rpm: tuple[float, float, float]) -> DampingComparison:
    """Sweep ``other`` (the configurations under the other model) and compare with ``used``.

    Parameters
    ----------
    used : SpindleSweep
        The study's sweep (damping model ``used_model``).
    used_model : str
        Its damping model.
    other : sequence of PlatformDynamics
        The same configurations assembled with the other damping model.
    conditions : sequence of MillingCondition
        The cuts of ``used``.
    rpm : (float, float, float)
        The spindle-speed grid of ``used`` [rpm].
    """
    sweep = sweep_spindle_speed(tuple(other), tuple(conditions), rpm)
    peak_used, speed_used = _peaks(used)
    peak_other, speed_other = _peaks(sweep)
    return DampingComparison(
        used=used_model, other="viscous" if used_model == "hysteretic" else "hysteretic",
        configurations=tuple(used.configurations), operations=tuple(used.operations),
        peak_used=peak_used, peak_other=peak_other, speed_used=speed_used,
        speed_other=speed_other, zeta_used=used.zeta,
        zeta_other=sweep.zeta)
