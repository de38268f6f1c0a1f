"""Chatter limits at the tool point and the safe-operation map (the paper's Section 7).

:func:`chatter_limits` wraps :func:`hexvib.chatter.stability_lobes` around the platform's
tool-point receptance; :func:`safe_operation_map` marks the spindle speeds of a
:class:`~hexvib.spindle.SpindleSweep` whose amplitudes stay within a limit and whose axial
depth stays below the chatter limit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hexvib._arrays import frozen_array
from hexvib._harmonics import condition_list, dynamics_list
from hexvib.chatter import StabilityLobes, stability_lobes
from hexvib.dynamics import PlatformDynamics
from hexvib.errors import MillingInputError
from hexvib.inertia import cross_matrix
from hexvib.milling import MillingCondition
from hexvib.spindle import SpindleSweep

__all__ = ["SafeOperationMap", "chatter_limits", "safe_operation_map", "speed_bands",
           "tool_point_receptance"]


def speed_bands(mask: ArrayLike, speeds: ArrayLike) -> list[tuple[float, float]]:
    """Runs of True in ``mask`` as ``[(first speed, last speed), ...]`` [rpm].

    Parameters
    ----------
    mask : array_like of bool, shape (n_speed,)
    speeds : array_like, shape (n_speed,)
        Spindle speeds [rpm], ascending.

    Examples
    --------
    >>> speed_bands([True, True, False, True], [100.0, 200.0, 300.0, 400.0])
    [(100.0, 200.0), (400.0, 400.0)]
    """
    flags = np.asarray(mask, dtype=bool)
    values = np.asarray(speeds, dtype=float)
    edges = np.diff(np.concatenate([[0], flags.astype(np.int8), [0]]))
    starts, stops = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0] - 1
    return [(float(values[a]), float(values[b])) for a, b in zip(starts, stops, strict=True)]


def tool_point_receptance(dynamics: PlatformDynamics, freq: ArrayLike
                          ) -> NDArray[np.complex128]:
    """Receptance (2, 2, n_freq) of the tool point in ``{P}`` x, y to a force there [m/N].

    The tool-point displacement is ``u + theta x (R a_p)`` (small rotations), taken back to
    ``{P}`` axes with ``R^T``; the force is applied at ``a_p`` with ``{P}`` components.
    """
    frequencies = np.asarray(freq, dtype=float)
    rotation = dynamics.model.rotation
    lever = rotation @ dynamics.tool_point
    motion = np.zeros((3, 6))
    motion[:, :3] = np.eye(3)
    motion[:, 3:] = -cross_matrix(lever)
    to_point = rotation.T @ motion  # (3, 6): DOFs -> tool-point translation in {P}
    h = dynamics.modes.receptance(frequencies)  # (6, 6, n) per generalised force
    full = np.einsum("ai,ijn,jb->abn", to_point, h, dynamics.load[:, :3])
    return full[:2, :2]


def _chatter_grid(dynamics: PlatformDynamics) -> NDArray[np.float64]:
    """Frequencies resolving every mode's peak (zeta ~ 1e-3 needs sub-Hz steps)."""
    f_r, zeta = dynamics.f_d, dynamics.zeta
    base = np.linspace(0.5 * f_r.min(), 2.0 * f_r.max(), 4000)
    dense = [f * (1.0 + z * np.linspace(-20.0, 20.0, 801)) for f, z in zip(f_r, zeta,
                                                                          strict=True)]
    return np.unique(np.concatenate([base, *dense]))


def chatter_limits(
    platform: PlatformDynamics | Sequence[PlatformDynamics],
    conditions: MillingCondition | Sequence[MillingCondition],
    spindle_speed_rpm: ArrayLike,
    *,
    n_lobes: int | None = None,
) -> tuple[NDArray[np.float64], tuple[tuple[StabilityLobes, ...], ...]]:
    """Chatter limit ``a_lim(n)`` of the table at the tool point for each configuration and cut.

    The tool is taken rigid; the relative tool-workpiece receptance is the platform's
    tool-point receptance in ``{P}`` x (feed) and y (normal) (:func:`tool_point_receptance`).
    Cuts with the same engagement, teeth and coefficients share their lobes (the axial depth
    does not enter them).

    Parameters
    ----------
    platform, conditions
        Configurations and cuts.
    spindle_speed_rpm : array_like
        Speeds [rpm] at which the limit is wanted.
    n_lobes : int, optional
        Lobes ``k = 0 .. n_lobes - 1``; default enough for the highest chatter frequency to
        reach the lowest speed, ``ceil(60 f_max / (Z n_min)) + 1``.

    Returns
    -------
    limits : ndarray, shape (n_config, n_op, n_speed)
        Limiting axial depth [m]; ``inf`` where no lobe reaches the speed.
    lobes : tuple of tuple of StabilityLobes
        ``lobes[config][op]``.
    """
    dynamics = dynamics_list(platform)
    cuts = condition_list(conditions)
    speeds = np.asarray(spindle_speed_rpm, dtype=float)
    if speeds.size == 0 or not np.all(np.isfinite(speeds)) or speeds.min() <= 0:
        raise MillingInputError("spindle speeds must be a non-empty set of speeds > 0 rpm")
    limits = np.empty((len(dynamics), len(cuts), speeds.size))
    all_lobes = []
    for i, dyn in enumerate(dynamics):
        freq = _chatter_grid(dyn)
        g = tool_point_receptance(dyn, freq)
        row: list[StabilityLobes] = []
        cache: dict[tuple[float, ...], tuple[StabilityLobes, NDArray[np.float64]]] = {}
        for j, cut in enumerate(cuts):
            key = (cut.entry_angle, cut.exit_angle, float(cut.n_teeth), cut.coefficients.k_t,
                   cut.coefficients.k_r)
            if key not in cache:
                count = n_lobes if n_lobes is not None else math.ceil(
                    60.0 * freq.max() / (cut.n_teeth * speeds.min())) + 1
                lobes = stability_lobes((freq, g), cut, n_lobes=count)
                cache[key] = (lobes, lobes.limit_at(speeds))
            lobes, limit = cache[key]
            limits[i, j] = limit
            row.append(lobes)
        all_lobes.append(tuple(row))
    return limits, tuple(all_lobes)


# -- safe-operation map ------------------------------------------------------------------
@dataclass(frozen=True, slots=True, kw_only=True)
class SafeOperationMap:
    """Which spindle speeds keep the table within an amplitude limit, per configuration and cut.

    Parameters
    ----------
    sweep : SpindleSweep
        The vibration data.
    limit : float
        Largest allowed translation amplitude of any of ``u_x, u_y, u_z`` [m].
    rotation_limit : float or None
        Largest allowed rotation amplitude [rad] (None: not checked).
    forced_safe : ndarray of bool, shape (n_config, n_op, n_speed)
        Amplitudes within the limits.
    chatter_limit : ndarray, shape (n_config, n_op, n_speed), optional
        Chatter-limited axial depth [m] (inf: no lobe); None when not computed.
    axial_depth : ndarray, shape (n_op,)
        Axial depth of each cut [m], compared with ``chatter_limit``.
    """

    sweep: SpindleSweep
    limit: float
    rotation_limit: float | None
    forced_safe: NDArray[np.bool_]
    chatter_limit: NDArray[np.float64] | None
    axial_depth: NDArray[np.float64]

    def __post_init__(self) -> None:
        if not isinstance(self.sweep, SpindleSweep):
            raise MillingInputError("SafeOperationMap needs a SpindleSweep")
        limit = float(self.limit)
        if not (np.isfinite(limit) and limit > 0):
            raise MillingInputError(f"amplitude limit must be > 0 m, got {self.limit!r}")
        object.__setattr__(self, "limit", limit)
        if self.rotation_limit is not None:
            rotation = float(self.rotation_limit)
            if not (np.isfinite(rotation) and rotation > 0):
                raise MillingInputError(
                    f"rotation limit must be > 0 rad, got {self.rotation_limit!r}")
            object.__setattr__(self, "rotation_limit", rotation)
        shape = self.sweep.peak_to_peak.shape[:2] + self.sweep.peak_to_peak.shape[3:]
        n_op = len(self.sweep.operations)
        object.__setattr__(self, "forced_safe", frozen_array(
            self.forced_safe, "forced_safe", dtype=np.bool_, shape=shape,
            error=MillingInputError))
        object.__setattr__(self, "axial_depth", frozen_array(
            self.axial_depth, "axial_depth", shape=(n_op,), error=MillingInputError))
        if self.chatter_limit is not None:
            if not np.all(self.axial_depth > 0):
                raise MillingInputError("axial_depth must be > 0 m to compare with chatter_limit")
            object.__setattr__(self, "chatter_limit", frozen_array(
                self.chatter_limit, "chatter_limit", shape=shape, allow_inf=True,
                error=MillingInputError))

    @property
    def chatter_safe(self) -> NDArray[np.bool_]:
        """Axial depth below the chatter limit (all True when chatter was not computed)."""
        if self.chatter_limit is None:
            return np.ones(self.forced_safe.shape, dtype=bool)
        return self.axial_depth[None, :, None] < self.chatter_limit

    @property
    def safe(self) -> NDArray[np.bool_]:
        """Forced-vibration safe and chatter free."""
        return self.forced_safe & self.chatter_safe

    def safe_fraction(self, *, include_chatter: bool = True) -> NDArray[np.float64]:
        """Share of the uniform speed grid that is safe, (n_config, n_op) [1].

        ``include_chatter=False`` counts the forced-vibration limit alone.
        """
        uniform = ~self.sweep.is_resonance_speed
        mask = self.safe if include_chatter else self.forced_safe
        return mask[..., uniform].mean(axis=-1)

    def bands(self, configuration: int, operation: int, *, include_chatter: bool = True
              ) -> list[tuple[float, float]]:
        """Safe spindle-speed bands ``[(from, to), ...]`` [rpm] of one configuration and cut.

        ``include_chatter=False`` gives the bands safe from forced vibration alone.
        """
        mask = self.safe if include_chatter else self.forced_safe
        return speed_bands(mask[configuration, operation], self.sweep.spindle_speed_rpm)


def safe_operation_map(
    sweep: SpindleSweep,
    *,
    limit: float,
    rotation_limit: float | None = None,
    chatter_limit: NDArray[np.float64] | None = None,
    axial_depth: ArrayLike | None = None,
) -> SafeOperationMap:
    """Safe spindle speeds for a user amplitude limit (the paper's Section 7, computed).

    Parameters
    ----------
    sweep : SpindleSweep
    limit : float
        Allowed translation amplitude [m], > 0.
    rotation_limit : float, optional
        Allowed rotation amplitude [rad], > 0.
    chatter_limit : ndarray, shape (n_config, n_op, n_speed), optional
        From :func:`chatter_limits` on ``sweep.spindle_speed_rpm``.
    axial_depth : array_like, shape (n_op,), optional
        Axial depth of each cut [m]; required with ``chatter_limit``.
    """
    if not (np.isfinite(limit) and limit > 0):
        raise MillingInputError(f"amplitude limit must be > 0 m, got {limit!r}")
    if rotation_limit is not None and not (np.isfinite(rotation_limit) and rotation_limit > 0):
        raise MillingInputError(f"rotation limit must be > 0 rad, got {rotation_limit!r}")
    amplitude = sweep.amplitude
    safe = np.all(amplitude[:, :, :3] <= limit, axis=2)
    if rotation_limit is not None:
        safe &= np.all(amplitude[:, :, 3:] <= rotation_limit, axis=2)
    depth = np.zeros(len(sweep.operations))
    if chatter_limit is not None:
        if axial_depth is None:
            raise MillingInputError("axial_depth is needed to compare with chatter_limit")
        depth = np.asarray(axial_depth, dtype=float)
        chatter_limit = np.asarray(chatter_limit, dtype=float)
        if chatter_limit.shape != safe.shape or depth.shape != (len(sweep.operations),):
            raise MillingInputError(
                f"chatter_limit must have shape {safe.shape} and axial_depth "
                f"({len(sweep.operations)},)")
    return SafeOperationMap(sweep=sweep, limit=float(limit), rotation_limit=rotation_limit,
                            forced_safe=safe, chatter_limit=chatter_limit, axial_depth=depth)
