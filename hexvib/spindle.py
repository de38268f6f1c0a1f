"""Platform vibration under milling forces: steady state and spindle-speed sweeps.

Steady state (paper Sections 5-6). The milling load is periodic at the tooth-passing frequency
``f = n Z / 60`` (eq 21); with its Fourier series ``w(t) = Re sum_k W_k exp(j k 2 pi f t)``
(:mod:`hexvib.milling`), the platform's steady response is the sum of the harmonic responses,

    X_k = H(k f) B W_k,     x(t) = Re sum_k X_k exp(j k 2 pi f t),

with ``H`` the platform receptance (:class:`hexvib.response.ComplexModes`: 12 complex modes,
``H(omega) = sum_r R_r / (j omega - lambda_r)``) and ``B`` the load matrix of the tool point
(:func:`hexvib.response.load_matrix`). Sign: the cutting force acts on the tool; the platform
carries the workpiece and feels the reaction ``-F_mac``, ``-M_mac`` (paper eq 10,
``-R F_mac``). The time history over one tooth period is rebuilt by an inverse FFT and gives,
per DOF, the peak-to-peak range and the amplitude (half of it) around the static mean.

Harmonics. At spindle speed ``n`` the series keeps ``k = 0 .. K(n)`` with
``K(n) = max(K_force, ceil(f_cover / f(n)))``: ``K_force`` reproduces the force waveform to
``rms_tolerance`` (default 1 %, :func:`hexvib.milling.harmonics_for_accuracy`) and
``f_cover = 1.25 x`` the highest natural frequency, so every harmonic that can meet a platform
mode is kept (the pods give zeta ~ 1e-3, i.e. resonant amplification ~ 500, so a 0.01 % force
harmonic at a mode still matters).

Speed grid. The platform modes have half-power bandwidths ``2 zeta f_r`` well below 1 Hz; in
spindle speed that is ``60 * 2 zeta f_r / (k Z)``, a few rpm. The grid is the user's uniform
grid plus, for every mode ``r`` and harmonic ``k``, the resonance speed ``n = 60 f_r / (k Z)``
(``f_r`` the damped frequency ``Im lambda_r / 2 pi``) and its half-power neighbours
``n (1 +/- zeta_r)``, so no peak is missed whatever the step.

Evaluation. The receptance is never formed as a (6, 6, n_freq) array: per configuration, the
modal load projections ``R_r B W_k`` are computed once for all operations, and the
response at every (speed, harmonic) pair is one small matrix product per harmonic, chunked
in memory (timings: bench/README_milling.md).

Frames: DOFs as :data:`hexvib.model.DOFS` (``{W}`` axes); loads in ``{P}`` at the tool point.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hexvib._arrays import frozen_array
from hexvib._harmonics import (
    COVER,
    condition_list,
    dynamics_list,
    force_orders,
    operation_label,
    orders_at,
)
from hexvib.dynamics import PlatformDynamics
from hexvib.errors import MillingInputError
from hexvib.milling import MillingCondition, force_harmonics
from hexvib.model import DOFS, PlatformModel

__all__ = [
    "SAMPLING_RTOL",
    "MachiningResponse",
    "SpindleSweep",
    "spindle_speed_grid",
    "steady_state_response",
    "sweep_spindle_speed",
]

_BUDGET = 1 << 24  # floats per time-history chunk (128 MiB)
_NEGLIGIBLE = 1e-6  # share of the largest DOF response of its kind below which a DOF is exempt

SAMPLING_RTOL = 0.01
"""Largest relative under-read of a DOF's peak-to-peak range by the sampled period (a bound,
:func:`_samples_needed`); the harmonic truncation adds its own, smaller error."""



def _harmonic_responses(
    dynamics: PlatformDynamics,
    projections: NDArray[np.complex128],
    tooth_freq: NDArray[np.float64],
    n_orders: int,
) -> NDArray[np.complex128]:
    """``X[k, n, op, dof]`` for k < n_orders; projections (12, n_op, 6, >= n_orders)."""
    poles = dynamics.modes.poles
    n_op = projections.shape[1]
    omega = 2.0 * np.pi * tooth_freq
    out = np.empty((n_orders, tooth_freq.size, n_op, 6), dtype=np.complex128)
    for k in range(n_orders):
        inverse = 1.0 / (1j * k * omega[:, None] - poles[None, :])  # (n, 12)
        # einsum, not BLAS: a (n, 12) x (12, 6 n_op) product is too small for threaded BLAS
        out[k] = np.einsum("nr,rc->nc", inverse, projections[:, :, :, k].reshape(12, n_op * 6),
                           optimize=False).reshape(tooth_freq.size, n_op, 6)
    out[0] = out[0].real
    return out


def _time_histories(harmonics: NDArray[np.complex128], n_samples: int) -> NDArray[np.float64]:
    """Samples (..., n_samples) over one period of ``Re sum_k X_k exp(j k 2 pi t / T)``.

    ``harmonics`` has the harmonic on axis 0; the samples come out on the last axis.
    """
    n_orders = harmonics.shape[0]
    spectrum = np.zeros((*harmonics.shape[1:], n_samples // 2 + 1), dtype=np.complex128)
    spectrum[..., :n_orders] = np.moveaxis(harmonics, 0, -1)
    spectrum[..., 0] = spectrum[..., 0].real
    spectrum[..., 1:n_orders] *= 0.5
    return np.fft.irfft(spectrum, n=n_samples, axis=-1) * n_samples


def _samples_needed(harmonics: NDArray[np.complex128]) -> NDArray[np.int64]:
    """Samples per period for each speed (axis 1) that bound the sampled range's error.

    Sampling ``N`` points a period reads each extremum of ``x(t) = Re sum_k X_k exp(j k w t)``
    within half a sample of it, so the peak-to-peak range is under-read by at most
    ``max|x''| (T / 2N)^2 <= pi^2 S / N^2`` with ``S = sum_k k^2 |X_k|``. No Fourier
    coefficient exceeds ``2 / pi`` of the range (``|X_k| <= (2 / pi) ptp``, a square wave's
    ratio), so ``N >= sqrt(2 pi S / (eps max_k |X_k|))`` keeps the under-read below
    ``eps = SAMPLING_RTOL`` of the range, from the highest significant harmonic of every DOF
    of every cut. A DOF whose largest ``|X_k|`` is below
    ``_NEGLIGIBLE`` of the largest of its kind (translation, rotation) there is exempt. The
    result is a power of two, > 2 per highest harmonic and >= 64.
    """
    n_orders = harmonics.shape[0]
    if n_orders <= 1:
        return np.full(harmonics.shape[1], 8, dtype=np.int64)
    magnitude = np.abs(harmonics[1:]).reshape(n_orders - 1, harmonics.shape[1], -1, 6)
    order2 = np.arange(1, n_orders, dtype=np.float64) ** 2
    curvature = np.tensordot(order2, magnitude, axes=(0, 0))  # S, (n, rest, 6)
    largest = magnitude.max(axis=0)  # max_k |X_k|
    kind = np.concatenate([np.repeat(largest[..., :3].max(axis=-1, keepdims=True), 3, -1),
                           np.repeat(largest[..., 3:].max(axis=-1, keepdims=True), 3, -1)], -1)
    counted = largest > _NEGLIGIBLE * kind
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(counted, curvature / np.where(counted, largest, 1.0), 0.0)
    bound = np.sqrt(2 * np.pi * ratio.reshape(harmonics.shape[1], -1).max(axis=-1)
                    / SAMPLING_RTOL)
    need = np.maximum(np.maximum(64, np.ceil(bound)), 2 * n_orders + 2)
    return (1 << np.ceil(np.log2(need)).astype(np.int64)).astype(np.int64)


def _ranges(harmonics: NDArray[np.complex128]) -> NDArray[np.float64]:
    """Peak-to-peak (n, ...) of the series with harmonics on axis 0, grouped by sampling and
    chunked to ``_BUDGET`` samples."""
    needed = _samples_needed(harmonics)
    out = np.empty(harmonics.shape[1:])
    per_row = max(1, int(np.prod(harmonics.shape[2:])))
    for n_samples in np.unique(needed):
        rows = np.nonzero(needed == n_samples)[0]
        step = max(1, _BUDGET // (per_row * int(n_samples)))
        for start in range(0, rows.size, step):
            chunk = rows[start:start + step]
            history = _time_histories(harmonics[:, chunk], int(n_samples))
            out[chunk] = np.ptp(history, axis=-1)
    return out


# -- one spindle speed ------------------------------------------------------------------
@dataclass(frozen=True, slots=True, kw_only=True)
class MachiningResponse:
    """Steady-state platform vibration at one spindle speed.

    Parameters
    ----------
    spindle_speed_rpm : float
        Spindle speed [rpm].
    tooth_frequency : float
        ``n Z / 60`` [Hz].
    time : ndarray, shape (n_samples,)
        Time over one tooth period [s].
    displacement : ndarray, shape (6, n_samples)
        DOF histories (:data:`~hexvib.model.DOFS`) [m, rad].
    harmonics : ndarray of complex, shape (6, n_harmonics + 1)
        DOF amplitudes ``X_k`` [m, rad]; column 0 is the static mean.
    """

    spindle_speed_rpm: float
    tooth_frequency: float
    time: NDArray[np.float64]
    displacement: NDArray[np.float64]
    harmonics: NDArray[np.complex128]

    def __post_init__(self) -> None:
        for name in ("spindle_speed_rpm", "tooth_frequency"):
            value = float(getattr(self, name))
            if not (np.isfinite(value) and value > 0):
                raise MillingInputError(f"{name} must be > 0, got {getattr(self, name)!r}")
            object.__setattr__(self, name, value)
        time = frozen_array(self.time, "time", shape=(None,), error=MillingInputError)
        object.__setattr__(self, "time", time)
        object.__setattr__(self, "displacement", frozen_array(
            self.displacement, "displacement", shape=(6, time.size), error=MillingInputError))
        object.__setattr__(self, "harmonics", frozen_array(
            self.harmonics, "harmonics", dtype=np.complex128, shape=(6, None),
            error=MillingInputError))

    @property
    def dofs(self) -> tuple[str, ...]:
        """DOF names."""
        return DOFS

    @property
    def mean(self) -> NDArray[np.float64]:
        """Static part of each DOF [m, rad]."""
        return self.harmonics[:, 0].real.copy()

    @property
    def peak_to_peak(self) -> NDArray[np.float64]:
        """Vibration range max - min over a tooth period, per DOF [m, rad]."""
        return np.ptp(self.displacement, axis=1)

    @property
    def amplitude(self) -> NDArray[np.float64]:
        """Half the peak-to-peak range, per DOF [m, rad]."""
        return 0.5 * self.peak_to_peak


def steady_state_response(
    platform: PlatformDynamics | PlatformModel,
    condition: MillingCondition,
    spindle_speed_rpm: float,
    *,
    n_harmonics: int | None = None,
    rms_tolerance: float = 0.01,
) -> MachiningResponse:
    """Steady-state vibration of the platform for one cut at one spindle speed.

    Parameters
    ----------
    platform : PlatformDynamics or PlatformModel
        The platform at one configuration (a model gets the default tool point).
    condition : MillingCondition
    spindle_speed_rpm : float
        Spindle speed [rpm], > 0.
    n_harmonics : int, optional
        Highest harmonic to keep; default ``K(n)`` of the module notes.
    rms_tolerance : float
        Force-waveform accuracy used for the default harmonic count.

    Returns
    -------
    MachiningResponse
    """
    dynamics = platform if isinstance(platform, PlatformDynamics) else (
        PlatformDynamics.from_model(platform))
    speed = float(spindle_speed_rpm)
    if not np.isfinite(speed) or speed <= 0:
        raise MillingInputError(f"spindle speed must be > 0 rpm, got {spindle_speed_rpm!r}")
    tooth = float(condition.tooth_frequency(speed))
    if n_harmonics is None:
        order = force_orders((condition,), rms_tolerance, None)[0]
        cover = COVER * float(dynamics.f_d.max())
        order = int(orders_at(np.array([tooth]), order, cover)[0])
    else:
        order = force_orders((condition,), rms_tolerance, n_harmonics)[0]
    load = force_harmonics(condition, order).platform_load()[None]  # (1, 6, K+1)
    projections = dynamics.modal_projection(load)
    harmonics = _harmonic_responses(dynamics, projections, np.array([tooth]), order + 1)
    n_samples = int(_samples_needed(harmonics)[0])
    history = _time_histories(harmonics[:, 0, 0], n_samples)
    harmonics = harmonics[:, 0, 0].T
    time = np.arange(n_samples) / (n_samples * tooth)
    return MachiningResponse(spindle_speed_rpm=speed, tooth_frequency=tooth, time=time,
                             displacement=history, harmonics=harmonics)


# -- sweeps -----------------------------------------------------------------------------
def spindle_speed_grid(start: float, stop: float, step: float, *,
                       extra: ArrayLike | None = None) -> NDArray[np.float64]:
    """Uniform spindle speeds ``start, start + step, ... <= stop`` [rpm], plus ``extra`` ones.

    Raises
    ------
    MillingInputError
        For an empty or non-positive range, or a step <= 0.
    """
    values = [float(v) for v in (start, stop, step)]
    if not all(np.isfinite(values)) or values[0] <= 0 or values[2] <= 0:
        raise MillingInputError(
            f"spindle speed range needs start > 0 and step > 0 rpm, got {start!r} {stop!r} "
            f"{step!r}")
    if values[1] < values[0]:
        raise MillingInputError(f"spindle speed range {start!r} .. {stop!r} rpm is empty")
    count = math.floor((values[1] - values[0]) / values[2] + 1e-9) + 1
    grid = values[0] + values[2] * np.arange(count)
    if extra is not None:
        added = np.asarray(extra, dtype=float).ravel()
        added = added[(added >= values[0]) & (added <= values[1])]
        grid = np.union1d(grid, added)
    return grid


def _resonance_speeds(dynamics: tuple[PlatformDynamics, ...],
                      conditions: tuple[MillingCondition, ...], orders: list[int],
                      low: float, high: float) -> NDArray[np.float64]:
    speeds = []
    for dyn in dynamics:
        f_r, zeta = dyn.f_d, dyn.zeta
        for condition, order in zip(conditions, orders, strict=True):
            z = condition.n_teeth
            k_max = max(order, math.ceil(COVER * f_r.max() / (low * z / 60.0)))
            k = np.arange(1, k_max + 1)
            base = 60.0 * f_r[:, None] / (k[None, :] * z)
            for factor in (1.0 - zeta, np.ones_like(zeta), 1.0 + zeta):
                speeds.append((base * factor[:, None]).ravel())
    values = np.concatenate(speeds)
    return np.unique(values[(values >= low) & (values <= high)])


@dataclass(frozen=True, slots=True, kw_only=True)
class SpindleSweep:
    """Vibration ranges of the platform over spindle speed, configurations and cuts.

    Parameters
    ----------
    configurations : tuple of str
        Configuration labels (axis 0).
    heights, masses : ndarray, shape (n_config,)
        Height of the ``{P}`` origin [m] and moving mass [kg] of each configuration.
    operations : tuple of str
        ``"<operation>-<direction>"`` of each cut (axis 1).
    spindle_speed_rpm : ndarray, shape (n_speed,)
        Spindle speeds [rpm] (axis 3), ascending: the uniform grid plus resonance speeds.
    peak_to_peak : ndarray, shape (n_config, n_op, 6, n_speed)
        Vibration range per DOF [m, rad].
    mean : ndarray, shape (n_config, n_op, 6, n_speed)
        Static deflection per DOF [m, rad].
    is_resonance_speed : ndarray of bool, shape (n_speed,)
        Speeds added at a resonance or its half-power points.
    n_teeth : tuple of int
        ``Z`` of each cut.
    force_harmonics : tuple of int
        ``K_force`` of each cut (more are kept at low speed, module notes).
    f_d : ndarray, shape (n_config, 6)
        Damped natural frequencies ``Im lambda / 2 pi`` of each configuration [Hz].
    zeta : ndarray, shape (n_config, 6)
        Their damping ratios ``-Re lambda / |lambda|`` [1].
    """

    configurations: tuple[str, ...]
    heights: NDArray[np.float64]
    masses: NDArray[np.float64]
    operations: tuple[str, ...]
    spindle_speed_rpm: NDArray[np.float64]
    peak_to_peak: NDArray[np.float64]
    mean: NDArray[np.float64]
    is_resonance_speed: NDArray[np.bool_]
    n_teeth: tuple[int, ...]
    force_harmonics: tuple[int, ...]
    f_d: NDArray[np.float64]
    zeta: NDArray[np.float64]

    def __post_init__(self) -> None:
        object.__setattr__(self, "configurations", tuple(self.configurations))
        object.__setattr__(self, "operations", tuple(self.operations))
        object.__setattr__(self, "n_teeth", tuple(self.n_teeth))
        object.__setattr__(self, "force_harmonics", tuple(self.force_harmonics))
        n_config, n_op = len(self.configurations), len(self.operations)
        speeds = frozen_array(self.spindle_speed_rpm, "spindle_speed_rpm", shape=(None,),
                              error=MillingInputError)
        cube = (n_config, n_op, 6, speeds.size)
        checks: dict[str, dict[str, object]] = {
            "spindle_speed_rpm": {"shape": (None,)},
            # height and mass are NaN for a configuration that does not state them
            "heights": {"shape": (n_config,), "finite": False},
            "masses": {"shape": (n_config,), "finite": False},
            "peak_to_peak": {"shape": cube},
            "mean": {"shape": cube},
            "is_resonance_speed": {"shape": (speeds.size,), "dtype": np.bool_},
            "f_d": {"shape": (n_config, 6)},
            "zeta": {"shape": (n_config, 6)},
        }
        for name, options in checks.items():
            object.__setattr__(self, name, frozen_array(
                getattr(self, name), name, error=MillingInputError, **options))  # type: ignore[arg-type]
        if len(self.n_teeth) != n_op or len(self.force_harmonics) != n_op:
            raise MillingInputError(f"n_teeth and force_harmonics need one entry per cut ({n_op})")

    @property
    def dofs(self) -> tuple[str, ...]:
        """DOF names (axis 2)."""
        return DOFS

    @property
    def units(self) -> dict[str, str]:
        """Unit of every axis and array."""
        return {"spindle_speed_rpm": "rpm", "heights": "m", "masses": "kg",
                "peak_to_peak": "m (u_*), rad (theta_*)", "amplitude": "m (u_*), rad (theta_*)",
                "f_d": "Hz", "zeta": "1"}

    @property
    def amplitude(self) -> NDArray[np.float64]:
        """Half the peak-to-peak range [m, rad], shape of :attr:`peak_to_peak`."""
        return 0.5 * self.peak_to_peak

    def tooth_frequency(self, operation: int = 0) -> NDArray[np.float64]:
        """Tooth-passing frequency [Hz] along the speed axis for one cut."""
        return self.spindle_speed_rpm * self.n_teeth[operation] / 60.0

    def vibration_ranges(self) -> NDArray[np.float64]:
        """Table 6 analogue: range over configurations of the largest amplitude over speed.

        Returns
        -------
        ndarray, shape (n_op, 6, 2)
            ``[min, max]`` over configurations of ``max over speed`` of the amplitude, per cut
            and DOF [m, rad].
        """
        worst = self.amplitude.max(axis=-1)  # (n_config, n_op, 6)
        return np.stack([worst.min(axis=0), worst.max(axis=0)], axis=-1)


def _load_groups(
    cuts: tuple[MillingCondition, ...], orders: list[int], grid: NDArray[np.float64],
    cover: float | None,
) -> list[tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.complex128],
                list[tuple[int, int, float]]]]:
    """Cuts grouped by number of teeth, with loads shared by cuts that differ only in ``a f_z``.

    Every force is proportional to the chip load ``a f_z`` (eqs 13-15), so cuts whose loads per
    unit chip load agree (same cutter, immersion, direction and coefficients) share one response
    computation, scaled afterwards. Returns, per ``Z``: tooth frequencies over ``grid``,
    ``K(n)``, the distinct unit loads (n_shapes, 6, K+1) and ``(cut, shape, scale)`` triples.
    """
    groups = []
    for z in sorted({c.n_teeth for c in cuts}):
        ops = [i for i, c in enumerate(cuts) if c.n_teeth == z]
        tooth = grid * z / 60.0
        k_of_n = np.maximum.reduce([orders_at(tooth, orders[i], cover) for i in ops])
        k_top = int(k_of_n.max())
        shapes: list[NDArray[np.complex128]] = []
        members = []
        for i in ops:
            unit = force_harmonics(cuts[i], k_top).platform_load() / cuts[i].chip_load
            for s, shape in enumerate(shapes):
                if np.allclose(unit, shape, rtol=1e-12, atol=1e-12 * np.abs(shape).max()):
                    members.append((i, s, cuts[i].chip_load))
                    break
            else:
                shapes.append(unit)
                members.append((i, len(shapes) - 1, cuts[i].chip_load))
        groups.append((tooth, k_of_n, np.stack(shapes), members))
    return groups


def sweep_spindle_speed(
    platform: PlatformDynamics | Sequence[PlatformDynamics],
    conditions: MillingCondition | Sequence[MillingCondition],
    spindle_speed_rpm: ArrayLike | tuple[float, float, float] = (200.0, 20000.0, 1.0),
    *,
    add_resonances: bool = True,
    n_harmonics: int | None = None,
    rms_tolerance: float = 0.01,
    progress: Callable[[int, int], None] | None = None,
) -> SpindleSweep:
    """Vibration ranges over spindle speed for every configuration and cut.

    Parameters
    ----------
    platform : PlatformDynamics or sequence of them
        The configurations (Table 2 rows or a workspace grid).
    conditions : MillingCondition or sequence of them
        The cuts (e.g. :func:`paper_operations`).
    spindle_speed_rpm : (start, stop, step) or array_like
        A uniform grid [rpm] (:func:`spindle_speed_grid`) or explicit speeds.
    add_resonances : bool
        Add the resonance speeds and their half-power points (module notes).
    n_harmonics : int, optional
        Fixed highest harmonic instead of ``K(n)``.
    rms_tolerance : float
        Force accuracy for ``K_force``.
    progress : callable, optional
        Called as ``progress(done, total)`` after each configuration.

    Returns
    -------
    SpindleSweep
    """
    dynamics = dynamics_list(platform)
    cuts = condition_list(conditions)
    orders = force_orders(cuts, rms_tolerance, n_harmonics)
    if isinstance(spindle_speed_rpm, tuple) and len(spindle_speed_rpm) == 3:
        grid = spindle_speed_grid(*spindle_speed_rpm)
    else:
        grid = np.unique(np.asarray(spindle_speed_rpm, dtype=float).ravel())
        if grid.size == 0 or not np.all(np.isfinite(grid)) or grid[0] <= 0:
            raise MillingInputError("spindle speeds must be a non-empty set of speeds > 0 rpm")
    uniform = grid
    if add_resonances:
        extra = _resonance_speeds(dynamics, cuts, orders, float(grid[0]), float(grid[-1]))
        grid = np.union1d(grid, extra)
    is_resonance = ~np.isin(grid, uniform)
    cover = None if n_harmonics is not None else COVER * max(
        float(d.f_d.max()) for d in dynamics)

    n_config, n_op = len(dynamics), len(cuts)
    ptp = np.empty((n_config, n_op, 6, grid.size))
    mean = np.empty_like(ptp)
    groups = _load_groups(cuts, orders, grid, cover)
    for index, dyn in enumerate(dynamics):
        for tooth, k_of_n, shapes, members in groups:
            projections = dyn.modal_projection(shapes)  # (12, n_shapes, 6, K+1)
            start = 0
            while start < grid.size:
                n_orders = int(k_of_n[start]) + 1  # speeds ascend: the first needs the most
                width = max(1, _BUDGET // (shapes.shape[0] * 6 * 16 * n_orders))
                stop = min(grid.size, start + width)
                harmonics = _harmonic_responses(dyn, projections, tooth[start:stop], n_orders)
                ranges = np.moveaxis(_ranges(harmonics), 0, -1)  # (n_shapes, 6, n)
                static = np.moveaxis(harmonics[0].real, 0, -1)
                for op, shape, scale in members:
                    ptp[index, op, :, start:stop] = scale * ranges[shape]
                    mean[index, op, :, start:stop] = scale * static[shape]
                start = stop
        if progress is not None:
            progress(index + 1, n_config)
    return SpindleSweep(
        configurations=tuple(d.label or f"configuration {i + 1}" for i, d in enumerate(dynamics)),
        heights=np.array([d.height for d in dynamics]),
        masses=np.array([d.mass for d in dynamics]),
        operations=tuple(operation_label(c) for c in cuts),
        spindle_speed_rpm=grid,
        peak_to_peak=ptp,
        mean=mean,
        is_resonance_speed=is_resonance,
        n_teeth=tuple(c.n_teeth for c in cuts),
        force_harmonics=tuple(orders),
        f_d=np.array([d.f_d for d in dynamics]),
        zeta=np.array([d.zeta for d in dynamics]),
    )

