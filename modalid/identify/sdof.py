"""Single-mode fits in a frequency band: peak, half-power, circle and rational-fraction fits.

Every fit works on one output / input pair of an :class:`~modalid.frf.FRF` (selected by
channel name, or the only one) in a band ``[f_min, f_max]`` [Hz] that holds one resonance,
and returns a :class:`ModeEstimate`. The mode is described by the receptance term

    A / (omega_n^2 - omega^2 + 2 j zeta omega_n omega)

(``exp(+j omega t)``; ``A`` [1/kg] is real for a normal mode, ``A = omega_n^2 / k`` for a
driving-point mode of modal stiffness ``k``). The methods:

``"peak"``
    Peak amplitude. ``1 / |H|^2`` of an SDOF receptance is exactly a quadratic in
    ``omega^2``; it is fitted over the top of the peak (the lines above the half-power level).
    Its vertex and curvature give ``omega_n`` and ``zeta`` between the lines. ``A`` is then
    the least-squares value of ``H (omega_n^2 - omega^2 + 2 j zeta omega_n omega)`` over those
    lines (also for ``"halfpower"``).
``"halfpower"``
    Half-power bandwidth on the mobility, where it is exact for viscous damping: the
    crossings ``omega_1 < omega_2`` of ``|Y|max^2 / 2`` (interpolated between lines) give
    ``omega_n = sqrt(omega_1 omega_2)`` and ``zeta = (omega_2 - omega_1) / (2 omega_n)``.
``"circle"``
    Kennedy-Pancu circle fit on the mobility, whose Nyquist plot is a circle for viscous
    damping (the receptance is one for hysteretic damping): a circle is fitted to the lines
    above a quarter of the peak power, and the angle swept around its centre,
    ``phi = phi_0 - 2 atan((omega^2 - omega_n^2) / (2 zeta omega_n omega))``, to give
    ``omega_n`` and ``zeta``; the diameter gives ``|A| = 4 zeta omega_n R``.
``"sdof"``
    Least-squares rational-fraction fit of the mode plus two residual terms for the modes
    outside the band, ``u - l / omega^2`` in receptance (``u`` [m/N] a residual compliance
    from the modes above, ``l`` [1/kg] a residual inverse mass from the modes below), fitted in
    the form the FRF was measured in (an accelerance is not converted: the model is
    multiplied by ``(j omega)^2``), so the noise is weighted as it was measured. ``A``,
    ``u`` and ``l`` are complex (the imaginary parts of ``u`` and ``l`` carry the damping of the
    out-of-band modes; without them the damping ratio is biased by a few tenths of a percent
    when another mode lies at twice the frequency). The pole is refined by variable
    projection (Gauss-Newton) from the peak estimate.

Uncertainty: the ``"sdof"`` fit reports the heteroscedasticity-consistent (sandwich)
covariance of its least-squares estimate, which holds whatever the noise level along the
band. The other methods re-run themselves on ``n_bootstrap`` copies of the FRF with added
complex Gaussian noise of the level found in the FRF itself (from second differences, line
by line); the spread of those estimates is the sampling spread of the method. Neither covers
the bias of a method (the half-power and circle fits ignore the other modes).

Gates (every method; :mod:`modalid.identify._gates`):

* Resolvability. A peak whose half-power bandwidth ``2 zeta f_n`` is not resolved by the
  lines is refused (a noise spike, or too coarse a resolution), with both numbers. The
  ``"sdof"`` fit models the skirt of the peak and needs a fitted bandwidth of at least one line
  spacing; the other methods read the bandwidth off the lines themselves and need at least
  :data:`~modalid.identify._gates.MIN_HALF_POWER_LINES` lines at or above half the peak power
  (with two, an infinitely sharp peak midway between lines looks like a resolved one, and the
  half-power crossings measure the line spacing, not the resonance). With
  ``allow_unresolved=True`` such a mode is returned with ``zeta`` an *upper bound*
  (``flags`` holds ``"unresolved"``, ``zeta_std`` is NaN): ``n`` lines at or above half the
  largest line's power hold the half-power band, so ``2 zeta f_n < (n + 1) df``.
* Fit quality. ``fit_error`` above ``max_fit_error`` (default
  :data:`~modalid.identify._gates.POOR_FIT_ERROR`) sets ``quality = "poor"``: the model does
  not describe the band (two modes in it, no mode at all, a band edge through the peak).

Exponential window: an FRF with ``window_decay_rate = sigma_w`` [1/s] shows every pole moved
by ``-sigma_w``; the fits return the physical mode, ``zeta omega_n = zeta_fit omega_fit -
sigma_w`` at an unchanged damped frequency (to first order ``zeta = zeta_fit - sigma_w /
omega_n``).

The 0 Hz line is never used.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any, ClassVar, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from modalid.errors import FitError
from modalid.frf import FRF, FRFQuantity
from modalid.identify import _gates, _modal
from modalid.identify._common import (
    MIN_LINES,
    band_lines,
    json_float,
    model_frf,
    select_pair,
)
from modalid.records import Channel

__all__ = [
    "MIN_LINES",
    "ModeEstimate",
    "SdofMethod",
    "fit_circle",
    "fit_half_power",
    "fit_mode",
    "fit_peak",
    "fit_sdof",
]

SdofMethod = Literal["sdof", "circle", "halfpower", "peak"]

_UNITS: Mapping[str, str] = MappingProxyType(
    {
        "f_n": "Hz",
        "zeta": "1",
        "f_n_std": "Hz",
        "zeta_std": "1",
        "modal_constant_real": "1/kg",
        "modal_constant_imag": "1/kg",
        "upper_residual_real": "m/N",
        "upper_residual_imag": "m/N",
        "lower_residual_real": "1/kg",
        "lower_residual_imag": "1/kg",
        "band": "Hz",
        "fit_error": "1",
        "window_decay_rate": "1/s",
        "max_fit_error": "1",
        "flags": "text",  # labels, no unit
        "zeta_is_upper_bound": "bool",
        "std_kind": "text",
        "f_n_std_noise": "Hz",
        "zeta_std_noise": "1",
        "f_n_std_repeats": "Hz",
        "zeta_std_repeats": "1",
    }
)


@dataclass(frozen=True, slots=True)
class ModeEstimate:
    """One identified mode of one output / input pair.

    Parameters
    ----------
    f_n : float
        Undamped natural frequency [Hz].
    zeta : float
        Viscous damping ratio [1], exponential-window damping removed.
    modal_constant : complex
        Receptance modal constant ``A`` [1/kg] of ``A / (omega_n^2 - omega^2 + 2 j zeta
        omega_n omega)``; real for a normal mode.
    band : (float, float)
        Band the mode was fitted in [Hz].
    method : str
        ``"peak"``, ``"halfpower"``, ``"circle"``, ``"sdof"``, ``"lscf"`` or ``"plscf"``.
    fit_error : float
        ``||H - H_fit|| / ||H||`` over the band's lines, in the measured form [1].
    f_n_std, zeta_std : float
        Standard deviations of ``f_n`` [Hz] and ``zeta`` [1].
    output, input : Channel
        The FRF's output and input channels.
    quantity : FRFQuantity
        Form of the FRF the mode was fitted on (and the default form of :meth:`synthesize`).
    upper_residual : complex
        Residual compliance ``u`` [m/N] of the modes above the band (0 when not fitted).
    lower_residual : complex
        Residual inverse mass ``l`` [1/kg] of the modes below the band (0 when not fitted).
    covariance : ndarray, shape (8, 8)
        Covariance of :attr:`PARAMETERS` (``f_n`` in Hz); rows of parameters a method does
        not estimate are zero.
    window_decay_rate : float
        Exponential-window decay rate ``sigma_w`` [1/s] that was removed.
    n_lines : int
        Number of frequency lines used.
    settings : Mapping
        Method settings (for provenance).
    quality : {"good", "poor"}
        ``"poor"`` when ``fit_error`` exceeds the threshold the fit was made with
        (``settings["max_fit_error"]``, module docstring).
    flags : tuple of str
        ``"unresolved"``: ``zeta`` is an upper bound (module docstring); ``"poor_fit"``.
    std_kind : {"noise", "repeats"}
        What the standard deviations measure: the noise of this FRF (the fit's own
        covariance), or the scatter between groups of averages / hits where that is larger
        (:func:`~modalid.identify.repeats.with_repeat_uncertainty`).
    """

    f_n: float
    zeta: float
    modal_constant: complex
    band: tuple[float, float]
    method: str
    fit_error: float
    f_n_std: float
    zeta_std: float
    output: Channel
    input: Channel
    quantity: FRFQuantity
    upper_residual: complex = 0j
    lower_residual: complex = 0j
    covariance: NDArray[np.float64] = field(default_factory=lambda: np.zeros((8, 8)))
    window_decay_rate: float = 0.0
    n_lines: int = 0
    settings: Mapping[str, Any] = field(default_factory=dict)
    quality: str = "good"
    flags: tuple[str, ...] = ()
    std_kind: str = "noise"

    PARAMETERS: ClassVar[tuple[str, ...]] = (
        "f_n",
        "zeta",
        "modal_constant.real",
        "modal_constant.imag",
        "upper_residual.real",
        "upper_residual.imag",
        "lower_residual.real",
        "lower_residual.imag",
    )
    UNITS: ClassVar[Mapping[str, str]] = _UNITS

    def __post_init__(self) -> None:
        if not (np.isfinite(self.f_n) and self.f_n > 0):
            raise ValueError(f"f_n must be > 0 Hz, got {self.f_n!r}")
        if not (np.isfinite(self.zeta) and 0 < self.zeta < 1):
            raise ValueError(f"zeta must be in (0, 1), got {self.zeta!r}")
        covariance = np.array(self.covariance, dtype=float)
        if covariance.shape != (8, 8):
            raise ValueError(f"covariance must be 8 x 8, got shape {covariance.shape}")
        covariance.setflags(write=False)
        object.__setattr__(self, "covariance", covariance)
        object.__setattr__(self, "band", (float(self.band[0]), float(self.band[1])))
        object.__setattr__(self, "modal_constant", complex(self.modal_constant))
        object.__setattr__(self, "upper_residual", complex(self.upper_residual))
        object.__setattr__(self, "lower_residual", complex(self.lower_residual))
        object.__setattr__(self, "quantity", FRFQuantity(self.quantity))
        object.__setattr__(self, "settings", MappingProxyType(dict(self.settings)))
        if self.quality not in _gates.QUALITIES:
            raise ValueError(f"quality must be one of {_gates.QUALITIES}, got {self.quality!r}")
        object.__setattr__(self, "flags", tuple(self.flags))
        if self.std_kind not in ("noise", "repeats"):
            raise ValueError(f"std_kind must be 'noise' or 'repeats', got {self.std_kind!r}")

    @property
    def is_resolved(self) -> bool:
        """False when ``zeta`` is only an upper bound (peak not resolved by the lines)."""
        return "unresolved" not in self.flags

    @property
    def omega_n(self) -> float:
        """Undamped natural angular frequency [rad/s]."""
        return 2.0 * np.pi * self.f_n

    @property
    def pole(self) -> complex:
        """Pole ``-zeta omega_n + j omega_n sqrt(1 - zeta^2)`` [rad/s]."""
        return complex(_modal.pole(np.array(self.omega_n), np.array(self.zeta)))

    @property
    def modal_stiffness(self) -> float:
        """``omega_n^2 / |A|`` [N/m]: the modal stiffness at a driving point."""
        return self.omega_n**2 / abs(self.modal_constant)

    def parameter_vector(self) -> NDArray[np.float64]:
        """The values of :attr:`PARAMETERS`, in the units of :attr:`covariance`."""
        a, up, low = self.modal_constant, self.upper_residual, self.lower_residual
        return np.array(
            [self.f_n, self.zeta, a.real, a.imag, up.real, up.imag, low.real, low.imag]
        )

    def receptance(
        self, freq: ArrayLike, *, windowed: bool = False
    ) -> NDArray[np.complex128]:
        """The fitted model (mode and residual terms) as a receptance [m/N] at ``freq`` [Hz].

        Parameters
        ----------
        freq : array_like
            Frequencies [Hz], > 0 when a lower residual is present.
        windowed : bool
            Include the exponential-window damping, to overlay the model on the FRF it was
            fitted to.
        """
        freq = np.asarray(freq, dtype=float)
        omega = 2.0 * np.pi * freq
        return _receptance(
            omega, self.omega_n, self.zeta, self.modal_constant, self.upper_residual,
            self.lower_residual, self.window_decay_rate if windowed else 0.0,
        )

    def synthesize(
        self,
        freq: ArrayLike,
        *,
        quantity: FRFQuantity | str | None = None,
        windowed: bool = False,
    ) -> FRF:
        """The fitted model as an :class:`~modalid.frf.FRF`, for overlays.

        Parameters
        ----------
        freq : array_like
            Frequency axis [Hz], increasing; > 0 when a lower residual is present and the
            form is a receptance or mobility.
        quantity : FRFQuantity or str, optional
            Form of the result; the form the mode was fitted on by default.
        windowed : bool
            Include the exponential-window damping (see :meth:`receptance`).
        """
        form = self.quantity if quantity is None else FRFQuantity(quantity)
        freq = np.asarray(freq, dtype=float)
        if self.lower_residual and form.order < 2 and np.any(freq <= 0):
            raise ValueError("a lower residual is infinite at 0 Hz in this form; use freq > 0")
        with np.errstate(divide="ignore", invalid="ignore"):
            values = self.receptance(freq, windowed=windowed) * (2j * np.pi * freq) ** form.order
        if self.lower_residual and form.order == 2:
            values = np.where(freq == 0, self.lower_residual, values)
        values = np.where(np.isfinite(values), values, 0.0)
        return model_frf(freq, values[None, None, :], form, (self.output,), (self.input,),
                         self.window_decay_rate if windowed else 0.0, self.method)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready entry; units in :attr:`UNITS`; an unknown deviation (NaN) is None."""
        return {
            "f_n": self.f_n,
            "zeta": self.zeta,
            "f_n_std": json_float(self.f_n_std),
            "zeta_std": json_float(self.zeta_std),
            "modal_constant_real": self.modal_constant.real,
            "modal_constant_imag": self.modal_constant.imag,
            "upper_residual_real": self.upper_residual.real,
            "upper_residual_imag": self.upper_residual.imag,
            "lower_residual_real": self.lower_residual.real,
            "lower_residual_imag": self.lower_residual.imag,
            "band": list(self.band),
            "method": self.method,
            "fit_error": self.fit_error,
            "output": self.output.name,
            "input": self.input.name,
            "quantity": self.quantity.value,
            "window_decay_rate": self.window_decay_rate,
            "n_lines": self.n_lines,
            "quality": self.quality,
            "flags": list(self.flags),
            "zeta_is_upper_bound": not self.is_resolved,
            "max_fit_error": self.settings.get("max_fit_error", _gates.POOR_FIT_ERROR),
            "std_kind": self.std_kind,
            **{key: json_float(self.settings[key]) for key in _REPEAT_KEYS
               if key in self.settings},
        }


_REPEAT_KEYS = ("f_n_std_noise", "zeta_std_noise", "f_n_std_repeats", "zeta_std_repeats")


def _receptance(
    omega: NDArray[np.float64], omega_n: float, zeta: float, a: complex, upper: complex,
    lower: complex, decay_rate: float,
) -> NDArray[np.complex128]:
    lam = complex(_modal.pole(np.array(omega_n), np.array(zeta))) - decay_rate
    omega_d = omega_n * np.sqrt(1.0 - zeta**2)
    residue = a / (2j * omega_d)
    jw = 1j * omega
    with np.errstate(divide="ignore", invalid="ignore"):
        mode = residue / (jw - lam) + residue.conjugate() / (jw - lam.conjugate())
        extra = upper - lower / omega**2 if lower else upper
    return np.asarray(mode + extra, dtype=complex)


def _check_peak(freq: NDArray[np.float64], power: NDArray[np.float64],
                band: tuple[float, float]) -> int:
    k = int(np.argmax(power))
    if k == 0 or k == power.size - 1:
        raise FitError(
            f"no peak inside band [{band[0]:g}, {band[1]:g}] Hz: |H| is largest at the band "
            f"edge, {freq[k]:g} Hz (monotonic in the band, or the resonance lies outside)",
            band=band,
        )
    return k


def _top_of_peak(power: NDArray[np.float64], k: int, level: float) -> slice:
    """The contiguous run of lines around ``k`` with ``power >= level * power[k]``."""
    threshold = level * power[k]
    lo = k
    while lo > 0 and power[lo - 1] >= threshold:
        lo -= 1
    hi = k
    while hi < power.size - 1 and power[hi + 1] >= threshold:
        hi += 1
    return slice(lo, hi + 1)


# -- method cores: (omega, values in the method's form) -> (omega_n, zeta, A) ------------------

_Core = Callable[[NDArray[np.float64], NDArray[np.complex128], tuple[float, float]],
                 tuple[float, float, complex]]


def _modal_constant(omega: NDArray[np.float64], receptance: NDArray[np.complex128],
                    omega_n: float, zeta: float, lines: slice) -> complex:
    """Least-squares ``A`` of ``H = A / (omega_n^2 - omega^2 + 2 j zeta omega_n omega)`` over
    ``lines`` (exact for one mode, no interpolation between lines)."""
    w = omega[lines]
    shape = 1.0 / (omega_n**2 - w**2 + 2j * zeta * omega_n * w)
    return complex(np.vdot(shape, receptance[lines]) / np.vdot(shape, shape).real)


def _peak_core(
    omega: NDArray[np.float64], receptance: NDArray[np.complex128], band: tuple[float, float]
) -> tuple[float, float, complex]:
    power = np.abs(receptance) ** 2
    k = _check_peak(omega / (2 * np.pi), power, band)
    top = _top_of_peak(power, k, 0.5)
    s = omega[top] ** 2
    s_c = omega[k] ** 2
    t = s / s_c - 1.0
    q = power[k] / power[top]
    if t.size < 3:
        raise FitError(
            f"the peak in band [{band[0]:g}, {band[1]:g}] Hz spans {t.size} lines above its "
            "half-power level; at least 3 are needed (finer line spacing)",
            band=band,
        )
    a, b, c = np.polyfit(t, q, 2)
    vertex = -b / (2 * a)
    floor = c - b**2 / (4 * a)
    if a <= 0 or floor <= 0:
        raise FitError(
            f"the peak in band [{band[0]:g}, {band[1]:g}] Hz is not resonance-shaped "
            "(1/|H|^2 is not convex there)",
            band=band,
        )
    ratio = floor / (a * (1.0 + vertex) ** 2)
    zeta2 = 0.5 * (1.0 - 1.0 / np.sqrt(1.0 + ratio))
    omega_n = float(np.sqrt(s_c * (1.0 + vertex) / (1.0 - 2.0 * zeta2)))
    zeta = float(np.sqrt(zeta2))
    return omega_n, zeta, _modal_constant(omega, receptance, omega_n, zeta, top)


def _half_power_core(
    omega: NDArray[np.float64], mobility: NDArray[np.complex128], band: tuple[float, float]
) -> tuple[float, float, complex]:
    power = np.abs(mobility) ** 2
    k = _check_peak(omega / (2 * np.pi), power, band)
    # peak level between the lines: vertex of the parabola through the three top lines
    y0, y1, y2 = power[k - 1], power[k], power[k + 1]
    curvature = y0 - 2 * y1 + y2
    peak = y1 - 0.25 * (y2 - y0) ** 2 / curvature if curvature < 0 else y1
    half = 0.5 * peak
    below = np.nonzero(power[:k] < half)[0]
    above = np.nonzero(power[k:] < half)[0]
    if below.size == 0 or above.size == 0:
        side = "below" if below.size == 0 else "above"
        raise FitError(
            f"the half-power point {side} the peak at {omega[k] / (2 * np.pi):g} Hz lies "
            f"outside band [{band[0]:g}, {band[1]:g}] Hz; widen the band",
            band=band,
        )
    i = below[-1]
    omega_1 = omega[i] + (half - power[i]) * (omega[i + 1] - omega[i]) / (power[i + 1] - power[i])
    j = k + above[0]
    omega_2 = omega[j - 1] + (power[j - 1] - half) * (omega[j] - omega[j - 1]) / (
        power[j - 1] - power[j]
    )
    omega_n = float(np.sqrt(omega_1 * omega_2))
    zeta = float((omega_2 - omega_1) / (2.0 * omega_n))
    lines = slice(i + 1, j)  # the lines between the half-power points
    return omega_n, zeta, _modal_constant(omega, mobility / (1j * omega), omega_n, zeta, lines)


def _circle_core(
    omega: NDArray[np.float64], mobility: NDArray[np.complex128], band: tuple[float, float]
) -> tuple[float, float, complex]:
    power = np.abs(mobility) ** 2
    k = _check_peak(omega / (2 * np.pi), power, band)
    top = _top_of_peak(power, k, 0.25)  # angles within about +-120 degrees of resonance
    points, w = mobility[top], omega[top]
    if points.size < 5:
        raise FitError(
            f"the peak in band [{band[0]:g}, {band[1]:g}] Hz spans {points.size} lines above "
            "a quarter of its power; a circle fit needs at least 5",
            band=band,
        )
    from scipy.optimize import least_squares  # here: importing it costs every command 0.15 s

    x, y = points.real, points.imag
    # algebraic (Kasa) circle, then geometric refinement
    design = np.column_stack([x, y, np.ones_like(x)])
    d, e, f = np.linalg.lstsq(design, -(x**2 + y**2), rcond=None)[0]
    centre0 = np.array([-d / 2, -e / 2])
    radius0 = np.sqrt(max(centre0 @ centre0 - f, 0.0))
    if radius0 == 0:
        raise FitError(f"no circle fits the mobility in band [{band[0]:g}, {band[1]:g}] Hz",
                       band=band)

    def geometric(p: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(np.hypot(x - p[0], y - p[1]) - p[2], dtype=float)

    circle = least_squares(
        geometric, np.array([*centre0, radius0]), x_scale=radius0
    ).x
    centre = circle[0] + 1j * circle[1]
    radius = abs(circle[2])
    angles = np.unwrap(np.angle(points - centre))
    omega0, zeta0, _ = _half_power_core(omega, mobility, band)

    def angle_residual(p: NDArray[np.float64]) -> NDArray[np.float64]:
        wn, z = p[1] * omega0, p[2] * zeta0
        model = p[0] - 2.0 * np.arctan((w**2 - wn**2) / (2.0 * z * wn * w))
        return np.asarray(angles - model, dtype=float)

    phi0 = float(angles[k - top.start])
    fit = least_squares(
        angle_residual, np.array([phi0, 1.0, 1.0]),
        bounds=([-np.inf, 0.5, 1e-3], [np.inf, 2.0, 1e3]),
    )
    if fit.status <= 0:
        raise FitError(f"circle fit in band [{band[0]:g}, {band[1]:g}] Hz did not converge",
                       band=band)
    omega_n = float(fit.x[1] * omega0)
    zeta = float(fit.x[2] * zeta0)
    a_const = 4.0 * zeta * omega_n * radius * np.exp(1j * fit.x[0])
    return omega_n, zeta, complex(a_const)


# -- shared driver -------------------------------------------------------------------------


def _prepare(
    frf: FRF, band: Sequence[float], output: str | None, input: str | None
) -> tuple[FRF, tuple[float, float]]:
    pair = select_pair(frf, output, input)
    part = band_lines(pair, band)
    return part, (float(band[0]), float(band[1]))


def _fit_error(part: FRF, mode: ModeEstimate) -> float:
    model = mode.receptance(part.freq, windowed=True) * (1j * part.omega) ** part.quantity.order
    measured = part.values[0, 0]
    return float(np.linalg.norm(measured - model) / np.linalg.norm(measured))


def _finish(
    part: FRF,
    band: tuple[float, float],
    method: str,
    omega_fit: float,
    zeta_fit: float,
    a_const: complex,
    covariance_omega: NDArray[np.float64],
    *,
    upper: complex = 0j,
    lower: complex = 0j,
    settings: Mapping[str, Any] | None = None,
    allow_unresolved: bool = False,
    max_fit_error: float = _gates.POOR_FIT_ERROR,
) -> ModeEstimate:
    """Gate resolution, remove the window damping, carry the covariance to (f_n [Hz], ...),
    grade the fit."""
    settings = {**(settings or {}), "max_fit_error": max_fit_error}
    bandwidth = 2.0 * zeta_fit * omega_fit / (2.0 * np.pi)
    if bandwidth < part.df:
        if not allow_unresolved:
            raise FitError(
                f"{method} fit in band [{band[0]:g}, {band[1]:g}] Hz found a peak at "
                f"{omega_fit / (2 * np.pi):g} Hz whose half-power bandwidth {bandwidth:.3g} Hz "
                f"is below the line spacing {part.df:g} Hz: not a resolved resonance (noise?); "
                "allow_unresolved reports zeta as an upper bound",
                band=band,
            )
        return _unresolved(part, band, method, omega_fit / (2 * np.pi), settings)
    decay = part.window_decay_rate
    if zeta_fit * omega_fit <= decay:
        raise FitError(
            f"mode at {omega_fit / (2 * np.pi):g} Hz in band [{band[0]:g}, {band[1]:g}] Hz "
            f"decays at {zeta_fit * omega_fit:g} 1/s, not faster than the exponential window "
            f"({decay:g} 1/s): the window damping cannot be removed",
            band=band,
        )
    omega_n, zeta, jac = _modal.remove_window(np.array([omega_fit]), np.array([zeta_fit]), decay)
    transform = np.eye(8)
    transform[:2, :2] = jac[0]
    transform[0] /= 2.0 * np.pi
    covariance = transform @ covariance_omega @ transform.T
    std = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    mode = ModeEstimate(
        f_n=float(omega_n[0] / (2 * np.pi)),
        zeta=float(zeta[0]),
        modal_constant=a_const,
        band=band,
        method=method,
        fit_error=0.0,
        f_n_std=float(std[0]),
        zeta_std=float(std[1]),
        output=part.outputs[0],
        input=part.inputs[0],
        quantity=part.quantity,
        upper_residual=upper,
        lower_residual=lower,
        covariance=covariance,
        window_decay_rate=decay,
        n_lines=int(part.freq.size),
        settings=settings,
    )
    return _graded(part, mode, max_fit_error)


def _graded(part: FRF, mode: ModeEstimate, max_fit_error: float) -> ModeEstimate:
    """``mode`` with its fit error, quality and flags."""
    error = _fit_error(part, mode)
    grade = _gates.quality(error, max_fit_error)
    flags = mode.flags + (("poor_fit",) if grade == "poor" else ())
    return replace(mode, fit_error=error, quality=grade, flags=flags)


def _mobility_power(part: FRF) -> NDArray[np.float64]:
    order = part.quantity.order - FRFQuantity.MOBILITY.order
    return np.asarray(np.abs(part.values[0, 0] / (1j * part.omega) ** order) ** 2, dtype=float)


def _unresolved(
    part: FRF, band: tuple[float, float], method: str, f_peak: float,
    settings: Mapping[str, Any],
) -> ModeEstimate:
    """A mode whose peak the lines do not resolve: ``zeta`` an upper bound (module docstring).

    ``f_n`` is ``f_peak`` [Hz] with the spread of a frequency known to one line,
    ``df / sqrt(12)``; the modal constant is the least-squares value at the bound.
    """
    power = _mobility_power(part)
    k, n_half = _gates.half_power_lines(power)
    decay = part.window_decay_rate
    omega_n = 2.0 * np.pi * f_peak
    bound = _gates.zeta_upper_bound(f_peak, part.df, n_half) - decay / omega_n
    if bound <= 0:
        raise FitError(
            f"the unresolved peak at {f_peak:g} Hz in band [{band[0]:g}, {band[1]:g}] Hz "
            f"decays no faster than the exponential window ({decay:g} 1/s): not even a bound "
            "on its damping can be given",
            band=band,
        )
    receptance = part.values[0, 0] / (1j * part.omega) ** part.quantity.order
    lines = slice(max(k - 1, 0), k + 2)
    a_const = _modal_constant(part.omega, receptance, omega_n, bound + decay / omega_n, lines)
    covariance = np.zeros((8, 8))
    covariance[0, 0] = part.df**2 / 12.0
    covariance[1, 1] = np.nan
    mode = ModeEstimate(
        f_n=f_peak, zeta=bound, modal_constant=a_const, band=band, method=method,
        fit_error=0.0, f_n_std=part.df / np.sqrt(12.0), zeta_std=float("nan"),
        output=part.outputs[0], input=part.inputs[0], quantity=part.quantity,
        covariance=covariance, window_decay_rate=decay, n_lines=int(part.freq.size),
        settings={**settings, "half_power_lines": n_half}, flags=("unresolved",),
    )
    return _graded(part, mode, float(settings["max_fit_error"]))


def _fit_by_core(
    frf: FRF,
    band: Sequence[float],
    output: str | None,
    input: str | None,
    core: _Core,
    form: FRFQuantity,
    method: str,
    n_bootstrap: int,
    seed: int,
    allow_unresolved: bool,
    max_fit_error: float,
) -> ModeEstimate:
    max_fit_error = _gates.check_max_fit_error(max_fit_error)
    part, key = _prepare(frf, band, output, input)
    measured = part.values[0, 0]
    omega = part.omega
    to_form = (1j * omega) ** (form.order - part.quantity.order)
    settings = {"n_bootstrap": n_bootstrap, "seed": seed, "form": form.value,
                "max_fit_error": max_fit_error}
    power = np.abs(measured * to_form) ** 2
    k, n_half = _gates.half_power_lines(power)
    if n_half < _gates.MIN_HALF_POWER_LINES and 0 < k < power.size - 1:
        if not allow_unresolved:
            raise FitError(
                f"{method} fit in band [{key[0]:g}, {key[1]:g}] Hz: the peak at "
                f"{part.freq[k]:g} Hz has {n_half} line(s) at or above half its power, so its "
                f"half-power bandwidth is below {(n_half + 1) * part.df:g} Hz, against the "
                f"line spacing {part.df:g} Hz; {method} needs "
                f"{_gates.MIN_HALF_POWER_LINES} lines to read a bandwidth (finer line "
                "spacing, or method sdof); allow_unresolved reports zeta as an upper bound",
                band=key,
            )
        return _unresolved(part, key, method, float(part.freq[k]), settings)
    omega_n, zeta, a_const = core(omega, measured * to_form, key)
    covariance = np.zeros((8, 8))
    if n_bootstrap > 0:
        rng = np.random.default_rng(seed)
        sigma = _modal.noise_std(measured)
        samples = []
        for _ in range(n_bootstrap):
            noise = sigma * (rng.standard_normal(sigma.size)
                             + 1j * rng.standard_normal(sigma.size)) / np.sqrt(2.0)
            try:
                w, z, a = core(omega, (measured + noise) * to_form, key)
            except FitError:
                continue
            samples.append([w, z, a.real, a.imag])
        if len(samples) < max(n_bootstrap // 2, 2):
            raise FitError(
                f"{method} fit in band [{key[0]:g}, {key[1]:g}] Hz fails on "
                f"{n_bootstrap - len(samples)} of {n_bootstrap} noisy copies of the FRF: "
                "the estimate is not stable at this noise level",
                band=key,
            )
        covariance[:4, :4] = np.cov(np.array(samples).T)
    return _finish(part, key, method, omega_n, zeta, a_const, covariance, settings=settings,
                   allow_unresolved=allow_unresolved, max_fit_error=max_fit_error)


# -- public fits ---------------------------------------------------------------------------


def fit_peak(
    frf: FRF,
    band: Sequence[float],
    *,
    output: str | None = None,
    input: str | None = None,
    n_bootstrap: int = 100,
    seed: int = 0,
    allow_unresolved: bool = False,
    max_fit_error: float = _gates.POOR_FIT_ERROR,
) -> ModeEstimate:
    """Peak-amplitude fit: a quadratic in ``omega^2`` to ``1 / |H|^2`` at the top of the peak.

    Parameters
    ----------
    frf : FRF
        Receptance, mobility or accelerance (converted to receptance).
    band : (float, float)
        ``(f_min, f_max)`` [Hz] holding one resonance, inside the FRF's axis.
    output, input : str, optional
        Channel names of the pair; may be left out when the FRF has only one.
    n_bootstrap : int
        Noisy copies used for the standard deviations (0: none, the covariance is zero).
    seed : int
        Seed of the noise of those copies (the result is deterministic).
    allow_unresolved : bool
        Return a peak the lines do not resolve with ``zeta`` an upper bound (flag
        ``"unresolved"``) instead of refusing it (module docstring).
    max_fit_error : float
        Fit error [1] above which the result has ``quality = "poor"``.

    Returns
    -------
    ModeEstimate
        ``method="peak"``; no residual terms.

    Raises
    ------
    FitError
        Band outside the FRF or with too few lines, no peak inside the band, a peak not
        resonance-shaped, or not resolved (fewer than 3 lines above half power) unless
        ``allow_unresolved``.
    ChannelError
        Unknown or ambiguous pair, or an output that is not a motion.
    """
    return _fit_by_core(frf, band, output, input, _peak_core, FRFQuantity.RECEPTANCE, "peak",
                        n_bootstrap, seed, allow_unresolved, max_fit_error)


def fit_half_power(
    frf: FRF,
    band: Sequence[float],
    *,
    output: str | None = None,
    input: str | None = None,
    n_bootstrap: int = 100,
    seed: int = 0,
    allow_unresolved: bool = False,
    max_fit_error: float = _gates.POOR_FIT_ERROR,
) -> ModeEstimate:
    """Half-power bandwidth fit on the mobility (exact for a viscous SDOF).

    Parameters and errors are those of :func:`fit_peak`; the band must hold both half-power
    points (else :class:`~modalid.errors.FitError`) and the peak at least 3 lines above half
    power. ``method="halfpower"``.
    """
    return _fit_by_core(frf, band, output, input, _half_power_core, FRFQuantity.MOBILITY,
                        "halfpower", n_bootstrap, seed, allow_unresolved, max_fit_error)


def fit_circle(
    frf: FRF,
    band: Sequence[float],
    *,
    output: str | None = None,
    input: str | None = None,
    n_bootstrap: int = 100,
    seed: int = 0,
    allow_unresolved: bool = False,
    max_fit_error: float = _gates.POOR_FIT_ERROR,
) -> ModeEstimate:
    """Kennedy-Pancu circle fit on the mobility (viscous damping).

    Parameters and errors are those of :func:`fit_peak`; the band must hold both half-power
    points, which start the angle fit. ``method="circle"``.
    """
    return _fit_by_core(frf, band, output, input, _circle_core, FRFQuantity.MOBILITY,
                        "circle", n_bootstrap, seed, allow_unresolved, max_fit_error)


def fit_sdof(
    frf: FRF,
    band: Sequence[float],
    *,
    output: str | None = None,
    input: str | None = None,
    residuals: bool = True,
    allow_unresolved: bool = False,
    max_fit_error: float = _gates.POOR_FIT_ERROR,
) -> ModeEstimate:
    """Least-squares SDOF rational-fraction fit with residual terms (module docstring).

    Parameters
    ----------
    frf : FRF
        Receptance, mobility or accelerance; fitted in its own form.
    band : (float, float)
        ``(f_min, f_max)`` [Hz] holding one resonance, inside the FRF's axis.
    output, input : str, optional
        Channel names of the pair; may be left out when the FRF has only one.
    residuals : bool
        Fit the complex upper and lower residual terms (``u``, ``l``).
    allow_unresolved : bool
        Return a fitted half-power bandwidth below the line spacing as a mode with ``zeta``
        an upper bound (flag ``"unresolved"``) instead of refusing it.
    max_fit_error : float
        Fit error [1] above which the result has ``quality = "poor"``.

    Returns
    -------
    ModeEstimate
        ``method="sdof"``, complex modal constant and residuals, sandwich covariance of
        :attr:`ModeEstimate.PARAMETERS`.

    Raises
    ------
    FitError
        Band outside the FRF or with too few lines, no peak inside the band, a fit that
        does not converge to a damped mode inside the band, or a fitted half-power
        bandwidth below the line spacing unless ``allow_unresolved``.
    ChannelError
        Unknown or ambiguous pair, or an output that is not a motion.
    """
    max_fit_error = _gates.check_max_fit_error(max_fit_error)
    part, key = _prepare(frf, band, output, input)
    measured = part.values[0, 0]
    omega = part.omega
    receptance = measured / (1j * omega) ** part.quantity.order
    try:
        omega0, zeta0, _ = _peak_core(omega, receptance, key)
    except FitError:
        mobility = receptance * 1j * omega
        omega0, zeta0, _ = _half_power_core(omega, mobility, key)
    lsq = _modal.fit_modal(
        omega, measured[:, None], np.array([omega0]), np.array([zeta0]),
        part.quantity.order, residuals=residuals,
        omega_bounds=(float(omega[0]), float(omega[-1])), band=key,
    )
    theta = lsq.theta[:, 0]
    a_const = complex(theta[0], theta[1])
    upper, lower = (complex(*theta[2:4]), complex(*theta[4:6])) if residuals else (0j, 0j)
    return _finish(
        part, key, "sdof", float(lsq.omega_n[0]), float(lsq.zeta[0]), a_const,
        lsq.cov_pairs[0, 0], upper=upper, lower=lower,
        settings={"residuals": residuals, "n_iterations": lsq.n_iterations},
        allow_unresolved=allow_unresolved, max_fit_error=max_fit_error,
    )


_FITS: Mapping[str, Callable[..., ModeEstimate]] = MappingProxyType(
    {"sdof": fit_sdof, "circle": fit_circle, "halfpower": fit_half_power, "peak": fit_peak}
)


def fit_mode(
    frf: FRF,
    band: Sequence[float],
    *,
    method: SdofMethod = "sdof",
    output: str | None = None,
    input: str | None = None,
    **options: Any,
) -> ModeEstimate:
    """Fit one mode in ``band`` [Hz] by ``method`` (``"sdof"``, ``"circle"``, ``"halfpower"``,
    ``"peak"``); ``options`` go to :func:`fit_sdof`, :func:`fit_circle`,
    :func:`fit_half_power` or :func:`fit_peak`.

    Raises
    ------
    ValueError
        For an unknown method.
    """
    if method not in _FITS:
        raise ValueError(f"unknown method {method!r}; choose one of {', '.join(_FITS)}")
    return _FITS[method](frf, band, output=output, input=input, **options)
