"""Resonance speeds of the platform modes (Table 5 analogue): ``k f = f_r``.

A harmonic ``k`` of the tooth-passing frequency ``f = n Z / 60`` meets mode ``r`` at the
spindle speed ``n = 60 f_r / (k Z)`` (``f_r`` the damped frequency ``Im lambda_r / 2 pi``). The
resonant amplitude of the mode there is ``2 |R_r B W_k| / |Re lambda_r|``
(:mod:`hexvib.spindle` for ``R_r``, ``B``, ``W_k``).

Degenerate modes. A symmetric pose has pairs of modes with one frequency (u_x / u_y); any
basis of their eigenspace is as valid as another, and the eigensolver's choice turns with the
last bits of the matrices, so the residue of one mode of such a pair is not defined, only their
sum. The peak of a mode is therefore taken on its whole eigenspace: the residues of every mode
whose damped frequency agrees with its own within :data:`DEGENERATE_RTOL` are summed,
``2 |sum_s R_s B W_k| / |Re lambda_r|``. At a degenerate frequency the modes respond together
(their poles coincide), so this is the resonant amplitude there, and it does not depend on the
basis.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hexvib._arrays import frozen_array
from hexvib._harmonics import condition_list, dynamics_list, force_orders, operation_label
from hexvib.dynamics import PlatformDynamics
from hexvib.errors import MillingInputError
from hexvib.milling import MillingCondition, force_harmonics

__all__ = ["DEGENERATE_RTOL", "ResonanceTable", "resonance_table"]

DEGENERATE_RTOL = 1e-6
"""Relative frequency difference below which two modes share one eigenspace [1].

Round-off splits a pair that is degenerate by symmetry by ~1e-13 relative; the narrowest
half-power band of a platform mode, ``2 zeta f`` with the pods' ``zeta ~ 1e-3``, is ~2e-3
relative. 1e-6 lies far from both: it merges the symmetric pairs and never two modes that a
harmonic excites apart (a split of 1e-6 is 1/2000 of the band, where the two respond as one).
"""


@dataclass(frozen=True, slots=True, kw_only=True)
class ResonanceTable:
    """Where harmonics of the tooth-passing frequency meet platform modes: ``k f = f_r``.

    One row per (configuration, mode, harmonic) whose resonance speed lies in the swept range.

    Parameters
    ----------
    configuration : ndarray of int, shape (n_rows,)
        Index into ``configurations``.
    configurations : tuple of str
        Configuration labels.
    operations : tuple of str
        Cut labels (axis 1 of ``peak``).
    mode : ndarray of int, shape (n_rows,)
        Mode index, ascending frequency (0-5).
    f_d : ndarray, shape (n_rows,)
        Damped natural frequency ``f_r = Im lambda_r / 2 pi`` of the mode [Hz].
    zeta : ndarray, shape (n_rows,)
        Its damping ratio ``zeta_r = -Re lambda_r / |lambda_r|`` [1].
    harmonic : ndarray of int, shape (n_rows,)
        ``k``.
    tooth_frequency : ndarray, shape (n_rows,)
        ``f = f_r / k`` [Hz].
    spindle_speed_rpm : ndarray, shape (n_rows,)
        ``n = 60 f_r / (k Z)`` [rpm].
    peak : ndarray, shape (n_rows, n_op, 6)
        Resonant amplitude of the mode in each DOF, ``2 |sum_s R_s B W_k| / |Re lambda_r|``
        over the modes ``s`` of its eigenspace (itself unless degenerate, module notes)
        [m, rad] (the pole pair's peak), per cut.
    """

    configuration: NDArray[np.int64]
    configurations: tuple[str, ...]
    operations: tuple[str, ...]
    mode: NDArray[np.int64]
    f_d: NDArray[np.float64]
    zeta: NDArray[np.float64]
    harmonic: NDArray[np.int64]
    tooth_frequency: NDArray[np.float64]
    spindle_speed_rpm: NDArray[np.float64]
    peak: NDArray[np.float64]

    def __post_init__(self) -> None:
        object.__setattr__(self, "configurations", tuple(self.configurations))
        object.__setattr__(self, "operations", tuple(self.operations))
        rows = np.shape(self.mode)[0] if np.ndim(self.mode) == 1 else -1
        if rows < 0:
            raise MillingInputError(f"mode must be 1-D, got shape {np.shape(self.mode)}")
        for name in ("configuration", "mode", "harmonic"):
            object.__setattr__(self, name, frozen_array(
                getattr(self, name), name, dtype=np.int64, shape=(rows,),
                error=MillingInputError))
        for name in ("f_d", "zeta", "tooth_frequency",
                     "spindle_speed_rpm"):
            object.__setattr__(self, name, frozen_array(
                getattr(self, name), name, shape=(rows,), error=MillingInputError))
        object.__setattr__(self, "peak", frozen_array(
            self.peak, "peak", shape=(rows, len(self.operations), 6), error=MillingInputError))
        if rows and not (self.configuration.min() >= 0
                         and self.configuration.max() < len(self.configurations)):
            raise MillingInputError(f"configuration indices must lie in "
                                    f"0..{len(self.configurations) - 1}")

    def excited(self, *, threshold: float = 0.05) -> NDArray[np.bool_]:
        """Rows whose peak in a DOF is >= ``threshold`` x the largest peak of that DOF.

        Compared within the same configuration and cut. Returns shape (n_rows, n_op, 6).
        """
        out = np.zeros(self.peak.shape, dtype=bool)
        for c in np.unique(self.configuration):
            rows = self.configuration == c
            top = self.peak[rows].max(axis=0, keepdims=True)
            out[rows] = self.peak[rows] >= threshold * np.where(top > 0, top, np.inf)
        return out

    def frequency_ranges(self, *, threshold: float = 0.05) -> NDArray[np.float64]:
        """Table 5 analogue: range of tooth frequencies exciting each DOF, per cut.

        Returns
        -------
        ndarray, shape (n_op, 6, 2)
            ``[min, max]`` of :attr:`tooth_frequency` over the excited rows of all
            configurations [Hz]; NaN when none.
        """
        excited = self.excited(threshold=threshold)
        freq = np.broadcast_to(self.tooth_frequency[:, None, None], excited.shape)
        low = np.where(excited, freq, np.inf).min(axis=0)
        high = np.where(excited, freq, -np.inf).max(axis=0)
        return np.stack([np.where(np.isfinite(low), low, np.nan),
                         np.where(np.isfinite(high), high, np.nan)], axis=-1)


def resonance_table(
    platform: PlatformDynamics | Sequence[PlatformDynamics],
    conditions: MillingCondition | Sequence[MillingCondition],
    speed_range: tuple[float, float] = (200.0, 20000.0),
    *,
    n_harmonics: int | None = None,
    rms_tolerance: float = 0.01,
) -> ResonanceTable:
    """Resonance speeds ``n = 60 f_r / (k Z)`` of every mode and harmonic in a speed range.

    Parameters
    ----------
    platform : PlatformDynamics or sequence of them
    conditions : MillingCondition or sequence of them
        All must have the same number of teeth (the speeds depend on ``Z``).
    speed_range : (float, float)
        Spindle speed range [rpm].
    n_harmonics : int, optional
        Highest harmonic; default covers every mode at the lowest speed (module notes).
    rms_tolerance : float
        Force accuracy for the default.
    """
    dynamics = dynamics_list(platform)
    cuts = condition_list(conditions)
    teeth = {c.n_teeth for c in cuts}
    if len(teeth) != 1:
        raise MillingInputError(f"the cuts have different numbers of teeth {sorted(teeth)}")
    z = teeth.pop()
    low, high = (float(v) for v in speed_range)
    if not (np.isfinite(low) and np.isfinite(high)) or low <= 0 or high < low:
        raise MillingInputError(f"spindle speed range {speed_range!r} rpm is empty")
    orders = force_orders(cuts, rms_tolerance, n_harmonics)
    columns: dict[str, list[NDArray[np.float64]]] = {name: [] for name in (
        "configuration", "mode", "f_d", "zeta", "harmonic", "peak")}
    for index, dyn in enumerate(dynamics):
        f_r = dyn.f_d
        k_top = max(orders) if n_harmonics is not None else max(
            max(orders), math.ceil(f_r.max() / (low * z / 60.0)))
        loads = np.stack([force_harmonics(c, k_top).platform_load() for c in cuts])
        projections = dyn.modal_projection(loads)  # (12, n_op, 6, K+1)
        upper = np.nonzero(dyn.modes.poles.imag > 0)[0]
        upper = upper[np.argsort(dyn.modes.poles.imag[upper])]
        for mode, pole_index in enumerate(upper):
            pole = dyn.modes.poles[pole_index]
            space = upper[np.abs(f_r - f_r[mode]) <= DEGENERATE_RTOL * f_r[mode]]
            projection = projections[space].sum(axis=0)  # its eigenspace (module notes)
            k = np.arange(1, k_top + 1)
            speed = 60.0 * f_r[mode] / (k * z)
            inside = (speed >= low) & (speed <= high)
            if not np.any(inside):
                continue
            peak = 2.0 * np.abs(projection[..., k[inside]]) / abs(pole.real)
            columns["configuration"].append(np.full(inside.sum(), index))
            columns["mode"].append(np.full(inside.sum(), mode))
            columns["f_d"].append(np.full(inside.sum(), f_r[mode]))
            columns["zeta"].append(np.full(inside.sum(), dyn.zeta[mode]))
            columns["harmonic"].append(k[inside])
            columns["peak"].append(np.moveaxis(peak, -1, 0))  # (rows, n_op, 6)
    if not columns["mode"]:
        empty = np.zeros(0)
        return ResonanceTable(
            configuration=empty, configurations=tuple(d.label for d in dynamics),
            operations=tuple(operation_label(c) for c in cuts), mode=empty,
            f_d=empty, zeta=empty, harmonic=empty,
            tooth_frequency=empty, spindle_speed_rpm=empty, peak=np.zeros((0, len(cuts), 6)))
    data = {name: np.concatenate(values) for name, values in columns.items()}
    return ResonanceTable(
        configuration=data["configuration"].astype(np.int64),
        configurations=tuple(d.label for d in dynamics),
        operations=tuple(operation_label(c) for c in cuts),
        mode=data["mode"].astype(np.int64),
        f_d=data["f_d"],
        zeta=data["zeta"],
        harmonic=data["harmonic"].astype(np.int64),
        tooth_frequency=data["f_d"] / data["harmonic"],
        spindle_speed_rpm=60.0 * data["f_d"] / (data["harmonic"] * z),
        peak=data["peak"],
    )

