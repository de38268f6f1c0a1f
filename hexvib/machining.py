"""Platform vibration under milling forces: steady state, spindle-speed sweeps, safe maps.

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

Speed. The receptance is never formed as a (6, 6, n_freq) array: per configuration, the
modal load projections ``R_r B W_k`` are computed once for all operations, and the
response at every (speed, harmonic) pair is one small matrix product per harmonic, chunked
in memory. A full map (6 configurations x 2 payloads x 4 operations x 20,000 speeds) takes a
few seconds (bench/bench_milling.py).

Frames: DOFs as :data:`hexvib.model.DOFS` (``{W}`` axes); loads in ``{P}`` at the tool point.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hexvib.chatter import StabilityLobes, stability_lobes
from hexvib.errors import MillingInputError
from hexvib.geometry import HexapodGeometry
from hexvib.inertia import PlatformInertia, cross_matrix
from hexvib.milling import (
    MillingCondition,
    force_harmonics,
    harmonics_for_accuracy,
    paper_condition,
)
from hexvib.model import DOFS, PlatformModel
from hexvib.pose import Pose
from hexvib.response import ComplexModes, load_matrix
from modalid.podtable import PodTable

__all__ = [
    "DOF_UNITS",
    "PAPER_CONFIGURATIONS",
    "PAPER_OPERATIONS",
    "SAMPLING_RTOL",
    "MachiningResponse",
    "PlatformDynamics",
    "ResonanceTable",
    "SafeOperationMap",
    "SpindleSweep",
    "TableConfiguration",
    "chatter_limits",
    "paper_operations",
    "resonance_table",
    "safe_operation_map",
    "spindle_speed_grid",
    "steady_state_response",
    "sweep_spindle_speed",
    "tool_point_receptance",
]

DOF_UNITS = ("m", "m", "m", "rad", "rad", "rad")
"""Unit of each DOF in :data:`hexvib.model.DOFS`."""

PAPER_OPERATIONS = (("roughing", "up"), ("roughing", "down"), ("finishing", "up"),
                    ("finishing", "down"))
"""The paper's four cutting cases (Section 6), as (operation, direction)."""

_COVER = 1.25
_BUDGET = 1 << 24  # floats per time-history chunk (128 MiB)
_NEGLIGIBLE = 1e-6  # share of the largest DOF response of its kind below which a DOF is exempt

SAMPLING_RTOL = 0.01
"""Largest relative under-read of a DOF's peak-to-peak range by the sampled period (a bound,
:func:`_samples_needed`); the harmonic truncation adds its own, smaller error."""


def _label(condition: MillingCondition) -> str:
    return f"{condition.operation.value}-{condition.direction.value}"


def paper_operations() -> tuple[MillingCondition, ...]:
    """The paper's four cuts: roughing / finishing x up / down, Ti6Al4V presets."""
    return tuple(paper_condition(op, direction) for op, direction in PAPER_OPERATIONS)


# -- configurations ---------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class TableConfiguration:
    """A pose and a moving mass (a row of the paper's Table 2).

    Parameters
    ----------
    number : int
        Configuration number (Table 2: 1-6).
    label : str
        Description, e.g. ``"bottommost, 40.6 kg"``.
    pose : Pose
        Platform pose (one pose).
    mass : float
        Moving mass, platform plus payload [kg].
    """

    number: int
    label: str
    pose: Pose
    mass: float

    @property
    def height(self) -> float:
        """Height ``Z`` of the ``{P}`` origin above ``{W}`` [m]."""
        return float(self.pose.position[2])

    def model(self, geometry: HexapodGeometry | None = None, pods: PodTable | None = None,
              inertia: PlatformInertia | None = None) -> PlatformModel:
        """The platform model here (defaults: paper geometry, Table 1 pods, default inertia).

        Raises
        ------
        WorkspaceError
            The pose is outside the workspace (names pod and length).
        """
        return PlatformModel.at_pose(
            geometry or HexapodGeometry.paper(),
            self.pose,
            pods or PodTable.paper_table1(),
            inertia or PlatformInertia.paper_default(self.mass),
        )


def _paper_configurations() -> tuple[TableConfiguration, ...]:
    rows = []
    for number, (where, z_mm) in enumerate(
        [("bottommost", 710.0), ("middle", 820.0), ("upmost", 930.0)]
    ):
        for offset, mass in enumerate((40.6, 90.6)):
            rows.append(TableConfiguration(2 * number + offset + 1, f"{where}, {mass:g} kg",
                                           Pose.from_mm_deg(0, 0, z_mm), mass))
    return tuple(rows)


PAPER_CONFIGURATIONS = _paper_configurations()
"""Table 2: centre at (0, 0, 710 / 820 / 930) mm, mass 40.6 / 90.6 kg, numbered 1-6."""


@dataclass(frozen=True, slots=True)
class PlatformDynamics:
    """What the milling sweeps need of the platform at one configuration, computed once.

    Parameters
    ----------
    model : PlatformModel
        The model at one pose.
    modes : ComplexModes
        Its 12 complex modes.
    tool_point : ndarray, shape (3,)
        Where the cutting force acts, in ``{P}`` [m].
    label : str
        Name of the configuration.
    height : float
        Height of the ``{P}`` origin [m].
    mass : float
        Moving mass [kg].
    """

    model: PlatformModel
    modes: ComplexModes
    tool_point: NDArray[np.float64]
    label: str = ""
    height: float = float("nan")
    mass: float = float("nan")
    load: NDArray[np.float64] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        point = np.array(self.tool_point, dtype=float)
        if point.shape != (3,) or not np.all(np.isfinite(point)):
            raise MillingInputError(f"tool_point must be 3 finite numbers [m], got {point!r}")
        point.setflags(write=False)
        object.__setattr__(self, "tool_point", point)
        load = load_matrix(self.model.rotation, point)
        load.setflags(write=False)
        object.__setattr__(self, "load", load)

    @classmethod
    def from_model(cls, model: PlatformModel, *, tool_point: ArrayLike | None = None,
                   label: str = "") -> PlatformDynamics:
        """Dynamics of a single-pose model.

        Parameters
        ----------
        model : PlatformModel
        tool_point : array_like, shape (3,), optional
            Tool point in ``{P}`` [m]; default the moving mass's centre ``r_o`` (the lever
            arm ``r`` of the paper's eq 10).
        label : str
        """
        point = model.inertia.centre_of_mass if tool_point is None else tool_point
        return cls(model, ComplexModes.from_model(model), np.asarray(point, dtype=float),
                   label=label, height=float(model.pose.position[2]),
                   mass=float(model.inertia.mass))

    @classmethod
    def from_configuration(cls, configuration: TableConfiguration, *,
                           tool_point: ArrayLike | None = None, **model_options: object
                           ) -> PlatformDynamics:
        """Dynamics of a Table 2 configuration (``model_options`` go to its ``model``)."""
        return cls.from_model(configuration.model(**model_options),  # type: ignore[arg-type]
                              tool_point=tool_point, label=configuration.label)

    @property
    def natural_frequencies(self) -> NDArray[np.float64]:
        """Damped natural frequencies ``Im lambda / 2 pi`` of the 6 modes [Hz], ascending."""
        return self._upper_poles().imag / (2.0 * np.pi)

    @property
    def damping_ratios(self) -> NDArray[np.float64]:
        """``-Re lambda / |lambda|`` of the 6 modes [1], in the order of the frequencies."""
        poles = self._upper_poles()
        return -poles.real / np.abs(poles)

    def _upper_poles(self) -> NDArray[np.complex128]:
        poles = self.modes.poles[self.modes.poles.imag > 0]
        return poles[np.argsort(poles.imag)]

    def modal_projection(self, platform_loads: NDArray[np.complex128]) -> NDArray[np.complex128]:
        """``R_r B (-W)`` for loads ``W`` (..., 6, n_k) in ``{P}`` on the tool: (12, ..., 6, n_k).

        The minus sign turns the force on the tool into the reaction on the platform.
        """
        generalised = -np.einsum("ij,...jk->...ik", self.load, platform_loads)
        return np.einsum("rij,...jk->r...ik", self.modes.residues, generalised)


def _dynamics_list(platform: PlatformDynamics | Sequence[PlatformDynamics]
                   ) -> tuple[PlatformDynamics, ...]:
    items = (platform,) if isinstance(platform, PlatformDynamics) else tuple(platform)
    if not items:
        raise MillingInputError("no platform configuration given")
    return items


def _conditions(conditions: MillingCondition | Sequence[MillingCondition]
                ) -> tuple[MillingCondition, ...]:
    items = (conditions,) if isinstance(conditions, MillingCondition) else tuple(conditions)
    if not items:
        raise MillingInputError("no milling condition given")
    return items


# -- harmonic bookkeeping ----------------------------------------------------------------
def _force_orders(conditions: tuple[MillingCondition, ...], rms_tolerance: float,
                  n_harmonics: int | None) -> list[int]:
    if n_harmonics is not None:
        if isinstance(n_harmonics, bool) or int(n_harmonics) != n_harmonics or n_harmonics < 0:
            raise MillingInputError(f"n_harmonics must be an integer >= 0, got {n_harmonics!r}")
        return [int(n_harmonics)] * len(conditions)
    return [max(1, harmonics_for_accuracy(c, rms_tolerance=rms_tolerance)) for c in conditions]


def _orders_at(tooth_freq: NDArray[np.float64], force_order: int, cover: float | None
               ) -> NDArray[np.int64]:
    """``K(n)`` for each tooth frequency (module notes)."""
    base = np.full(tooth_freq.shape, force_order, dtype=np.int64)
    if cover is None:
        return base
    return np.maximum(base, np.ceil(cover / tooth_freq).astype(np.int64))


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
@dataclass(frozen=True, slots=True)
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
        order = _force_orders((condition,), rms_tolerance, None)[0]
        cover = _COVER * float(dynamics.natural_frequencies.max())
        order = int(_orders_at(np.array([tooth]), order, cover)[0])
    else:
        order = _force_orders((condition,), rms_tolerance, n_harmonics)[0]
    load = force_harmonics(condition, order).platform_load()[None]  # (1, 6, K+1)
    projections = dynamics.modal_projection(load)
    harmonics = _harmonic_responses(dynamics, projections, np.array([tooth]), order + 1)
    n_samples = int(_samples_needed(harmonics)[0])
    history = _time_histories(harmonics[:, 0, 0], n_samples)
    harmonics = harmonics[:, 0, 0].T
    time = np.arange(n_samples) / (n_samples * tooth)
    return MachiningResponse(speed, tooth, time, history, harmonics)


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
        f_r, zeta = dyn.natural_frequencies, dyn.damping_ratios
        for condition, order in zip(conditions, orders, strict=True):
            z = condition.n_teeth
            k_max = max(order, math.ceil(_COVER * f_r.max() / (low * z / 60.0)))
            k = np.arange(1, k_max + 1)
            base = 60.0 * f_r[:, None] / (k[None, :] * z)
            for factor in (1.0 - zeta, np.ones_like(zeta), 1.0 + zeta):
                speeds.append((base * factor[:, None]).ravel())
    values = np.concatenate(speeds)
    return np.unique(values[(values >= low) & (values <= high)])


@dataclass(frozen=True, slots=True)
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
    natural_frequencies : ndarray, shape (n_config, 6)
        Damped natural frequencies of each configuration [Hz].
    damping_ratios : ndarray, shape (n_config, 6)
        Their damping ratios [1].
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
    natural_frequencies: NDArray[np.float64]
    damping_ratios: NDArray[np.float64]

    def __post_init__(self) -> None:
        for name in ("heights", "masses", "spindle_speed_rpm", "peak_to_peak", "mean",
                     "is_resonance_speed", "natural_frequencies", "damping_ratios"):
            array = np.array(getattr(self, name))
            array.setflags(write=False)
            object.__setattr__(self, name, array)
        expected = (len(self.configurations), len(self.operations), 6,
                    self.spindle_speed_rpm.size)
        if self.peak_to_peak.shape != expected or self.mean.shape != expected:
            raise ValueError(f"sweep arrays must have shape {expected}")

    @property
    def dofs(self) -> tuple[str, ...]:
        """DOF names (axis 2)."""
        return DOFS

    @property
    def units(self) -> dict[str, str]:
        """Unit of every axis and array."""
        return {"spindle_speed_rpm": "rpm", "heights": "m", "masses": "kg",
                "peak_to_peak": "m (u_*), rad (theta_*)", "amplitude": "m (u_*), rad (theta_*)",
                "natural_frequencies": "Hz", "damping_ratios": "1"}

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
        k_of_n = np.maximum.reduce([_orders_at(tooth, orders[i], cover) for i in ops])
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
    dynamics = _dynamics_list(platform)
    cuts = _conditions(conditions)
    orders = _force_orders(cuts, rms_tolerance, n_harmonics)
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
    cover = None if n_harmonics is not None else _COVER * max(
        float(d.natural_frequencies.max()) for d in dynamics)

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
        operations=tuple(_label(c) for c in cuts),
        spindle_speed_rpm=grid,
        peak_to_peak=ptp,
        mean=mean,
        is_resonance_speed=is_resonance,
        n_teeth=tuple(c.n_teeth for c in cuts),
        force_harmonics=tuple(orders),
        natural_frequencies=np.array([d.natural_frequencies for d in dynamics]),
        damping_ratios=np.array([d.damping_ratios for d in dynamics]),
    )


# -- resonances (Table 5 analogue) -------------------------------------------------------
@dataclass(frozen=True, slots=True)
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
    natural_frequency : ndarray, shape (n_rows,)
        Damped natural frequency ``f_r`` [Hz].
    damping_ratio : ndarray, shape (n_rows,)
        ``zeta_r`` [1].
    harmonic : ndarray of int, shape (n_rows,)
        ``k``.
    tooth_frequency : ndarray, shape (n_rows,)
        ``f = f_r / k`` [Hz].
    spindle_speed_rpm : ndarray, shape (n_rows,)
        ``n = 60 f_r / (k Z)`` [rpm].
    peak : ndarray, shape (n_rows, n_op, 6)
        Resonant amplitude of the mode alone in each DOF, ``2 |R_r B W_k| / |Re lambda_r|``
        [m, rad] (the pole pair's peak), per cut.
    """

    configuration: NDArray[np.int64]
    configurations: tuple[str, ...]
    operations: tuple[str, ...]
    mode: NDArray[np.int64]
    natural_frequency: NDArray[np.float64]
    damping_ratio: NDArray[np.float64]
    harmonic: NDArray[np.int64]
    tooth_frequency: NDArray[np.float64]
    spindle_speed_rpm: NDArray[np.float64]
    peak: NDArray[np.float64]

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
    dynamics = _dynamics_list(platform)
    cuts = _conditions(conditions)
    teeth = {c.n_teeth for c in cuts}
    if len(teeth) != 1:
        raise MillingInputError(f"the cuts have different numbers of teeth {sorted(teeth)}")
    z = teeth.pop()
    low, high = (float(v) for v in speed_range)
    if not (np.isfinite(low) and np.isfinite(high)) or low <= 0 or high < low:
        raise MillingInputError(f"spindle speed range {speed_range!r} rpm is empty")
    orders = _force_orders(cuts, rms_tolerance, n_harmonics)
    columns: dict[str, list[NDArray[np.float64]]] = {name: [] for name in (
        "configuration", "mode", "natural_frequency", "damping_ratio", "harmonic", "peak")}
    for index, dyn in enumerate(dynamics):
        f_r = dyn.natural_frequencies
        k_top = max(orders) if n_harmonics is not None else max(
            max(orders), math.ceil(f_r.max() / (low * z / 60.0)))
        loads = np.stack([force_harmonics(c, k_top).platform_load() for c in cuts])
        projections = dyn.modal_projection(loads)  # (12, n_op, 6, K+1)
        upper = np.nonzero(dyn.modes.poles.imag > 0)[0]
        upper = upper[np.argsort(dyn.modes.poles.imag[upper])]
        for mode, pole_index in enumerate(upper):
            pole = dyn.modes.poles[pole_index]
            k = np.arange(1, k_top + 1)
            speed = 60.0 * f_r[mode] / (k * z)
            inside = (speed >= low) & (speed <= high)
            if not np.any(inside):
                continue
            peak = 2.0 * np.abs(projections[pole_index][..., k[inside]]) / abs(pole.real)
            columns["configuration"].append(np.full(inside.sum(), index))
            columns["mode"].append(np.full(inside.sum(), mode))
            columns["natural_frequency"].append(np.full(inside.sum(), f_r[mode]))
            columns["damping_ratio"].append(np.full(inside.sum(), dyn.damping_ratios[mode]))
            columns["harmonic"].append(k[inside])
            columns["peak"].append(np.moveaxis(peak, -1, 0))  # (rows, n_op, 6)
    if not columns["mode"]:
        empty = np.zeros(0)
        return ResonanceTable(empty.astype(int), tuple(d.label for d in dynamics),
                              tuple(_label(c) for c in cuts), empty.astype(int), empty, empty,
                              empty.astype(int), empty, empty, np.zeros((0, len(cuts), 6)))
    data = {name: np.concatenate(values) for name, values in columns.items()}
    return ResonanceTable(
        configuration=data["configuration"].astype(np.int64),
        configurations=tuple(d.label for d in dynamics),
        operations=tuple(_label(c) for c in cuts),
        mode=data["mode"].astype(np.int64),
        natural_frequency=data["natural_frequency"],
        damping_ratio=data["damping_ratio"],
        harmonic=data["harmonic"].astype(np.int64),
        tooth_frequency=data["natural_frequency"] / data["harmonic"],
        spindle_speed_rpm=60.0 * data["natural_frequency"] / (data["harmonic"] * z),
        peak=data["peak"],
    )


# -- chatter at the tool point ---------------------------------------------------------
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
    f_r, zeta = dynamics.natural_frequencies, dynamics.damping_ratios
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
    dynamics = _dynamics_list(platform)
    cuts = _conditions(conditions)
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
@dataclass(frozen=True, slots=True)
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

    def bands(self, configuration: int, operation: int) -> list[tuple[float, float]]:
        """Safe spindle-speed bands ``[(from, to), ...]`` [rpm] of one configuration and cut."""
        mask = self.safe[configuration, operation]
        speeds = self.sweep.spindle_speed_rpm
        edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
        starts, stops = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0] - 1
        return [(float(speeds[a]), float(speeds[b])) for a, b in zip(starts, stops, strict=True)]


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
    return SafeOperationMap(sweep, float(limit), rotation_limit, safe, chatter_limit, depth)
