"""Multi-mode identification over a band: (p)LSCF poles, automatic selection, LSFD, MAC.

The path, with no frequencies given (:func:`fit_mdof`):

1. :func:`estimate_poles`: LSCF (one common scalar denominator for every output / input pair)
   or poly-reference LSCF (a matrix denominator over the inputs, with participation vectors)
   at every model order of a range -> :class:`~modalid.identify.stabilization.StabilizationChart`.
2. :func:`~modalid.identify.stabilization.select_poles`: clusters of poles stable in
   frequency, damping and vector across orders -> the physical poles.
3. :func:`fit_lsfd`: least-squares frequency-domain fit of the modal constants of every pair,
   with complex upper and lower residual terms, for those poles; with ``refine=True`` (the
   default) the poles are then refined by variable projection on all pairs together (the
   nonlinear least-squares fit of the full modal model, started from the selected poles).

Standard deviations of ``f_n`` and ``zeta``: with refinement, the sandwich covariance of the
refined poles (see :mod:`modalid.identify.sdof`; it accounts for every pair and line); without,
the robust spread (1.4826 MAD) of the pole across the stable orders of its cluster, which
measures the estimator's consistency, not the noise; for poles given by the caller and not
refined, NaN (unknown).

Model and conventions are those of :class:`~modalid.identify.sdof.ModeEstimate`: receptance
modal constants ``A`` [1/kg], fitted in the FRF's own form, exponential-window damping removed
from the reported poles (the chart keeps the poles as fitted).

Gates (as the single-mode fits, :mod:`modalid.identify.sdof`): a mode whose fitted half-power
bandwidth ``2 zeta f_n`` is below the line spacing is refused, or with
``allow_unresolved=True`` kept with ``zeta`` an upper bound (``df / f_n``: the lines did not
separate its half-power points, so its band is shorter than two spacings) and the flag
``"unresolved"``; a synthesis error above ``max_fit_error`` makes ``quality = "poor"``.

Automatic selection (:func:`fit_mdof`), beyond the clusters of
:func:`~modalid.identify.stabilization.select_poles`:

* Reference side. pLSCF fits a matrix denominator over its references; with more inputs
  than outputs (a roving hammer, 1 x N) the denominator has more unknowns than the data
  constrain and modes are missed or split. The poles are then estimated on the transposed
  FRF (outputs as references): the poles of ``H^T`` are those of ``H``, reciprocity or not,
  and the modal constants are fitted on ``H`` itself.
* Orders. Without ``orders``, :func:`default_orders` lowers the highest order to what the
  band's lines allow, so the default never fails on a short band.
* Doublets. Two selected poles closer than the line spacing, or than the half-power
  half-width ``zeta f_n`` of the lighter-damped one, are one peak the estimator split, unless
  their participation vectors differ (MAC below :data:`DOUBLET_MAC`): the one stable over
  fewer orders is merged into the other. A close pair 3 % apart with 1 % damping is two.
* Weak modes (wide dynamic range). A column stable over at least half of ``min_fraction``
  but not selected is checked by a single-mode fit around it (``_confirmed_locally``: why a
  sub-band check and not a weighting is argued there); a confirmed one is a mode.
* Rejected columns. Every other such column is listed in :attr:`ModalFit.rejected` with the
  reason.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any, ClassVar, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from modalid.errors import ChannelError, FitError
from modalid.frf import FRF, FRFQuantity
from modalid.identify import _gates, _lscf, _modal
from modalid.identify._common import band_lines, check_form, json_float, model_frf
from modalid.identify.sdof import ModeEstimate
from modalid.identify.stabilization import (
    F_TOL,
    MAC_MIN,
    ZETA_TOL,
    PoleCluster,
    RejectedPole,
    StabilizationChart,
    select_poles,
)
from modalid.records import Channel

logger = logging.getLogger(__name__)

__all__ = [
    "DEFAULT_ORDERS",
    "MdofMethod",
    "ModalFit",
    "default_orders",
    "estimate_poles",
    "fit_lsfd",
    "fit_mdof",
    "mac",
]

MdofMethod = Literal["lscf", "plscf"]

DEFAULT_ORDERS: tuple[int, ...] = tuple(range(2, 61, 2))
DOUBLET_MAC = 0.9  # participation vectors less alike than this: two modes, never merged

_UNITS: Mapping[str, str] = MappingProxyType(
    {
        "f_n": "Hz",
        "zeta": "1",
        "f_n_std": "Hz",
        "zeta_std": "1",
        "shape_real": "1",  # unit-norm mode shapes
        "shape_imag": "1",
        "modal_constant_real": "1/kg",
        "modal_constant_imag": "1/kg",
        "band": "Hz",
        "synthesis_error": "1",
        "window_decay_rate": "1/s",
        "max_fit_error": "1",
        "flags": "text",  # labels, no unit
        "zeta_is_upper_bound": "bool",
    }
)


@dataclass(frozen=True, slots=True)
class ModalFit:
    """Modes identified on a multi-output, multi-input FRF over one band.

    Parameters
    ----------
    f_n, zeta : ndarray, shape (n_modes,)
        Natural frequencies [Hz] and damping ratios [1], window damping removed, increasing
        in frequency.
    f_n_std, zeta_std : ndarray, shape (n_modes,)
        Their standard deviations (module docstring; NaN when unknown).
    modal_constants : ndarray of complex, shape (n_modes, n_outputs, n_inputs)
        Receptance modal constants [1/kg].
    upper_residual : ndarray of complex, shape (n_outputs, n_inputs)
        Residual compliance [m/N] (modes above the band).
    lower_residual : ndarray of complex, shape (n_outputs, n_inputs)
        Residual inverse mass [1/kg] (modes below the band).
    covariance : ndarray, shape (n_outputs, n_inputs, n_modes, 8, 8)
        Per pair and mode, covariance of :attr:`ModeEstimate.PARAMETERS` (``f_n`` in Hz).
    band : (float, float)
        Band [Hz].
    method : str
        ``"lscf"``, ``"plscf"`` or ``"lsfd"`` (poles given).
    outputs, inputs : tuple of Channel
        Channels of the FRF.
    quantity : FRFQuantity
        Form of the FRF fitted.
    fit_errors : ndarray, shape (n_outputs, n_inputs)
        ``||H - H_fit|| / ||H||`` per pair over the band [1].
    synthesis_error : float
        The same over all pairs together [1].
    window_decay_rate : float
        Exponential-window decay rate removed [1/s].
    chart : StabilizationChart, optional
        The chart the poles were selected from.
    clusters : tuple of PoleCluster
        The selected clusters, one per mode (empty when the poles were given).
    settings : Mapping
        Settings used (orders, tolerances, refinement, ``max_fit_error``).
    quality : {"good", "poor"}
        ``"poor"`` when ``synthesis_error`` exceeds ``settings["max_fit_error"]``.
    mode_flags : tuple of tuple of str
        Per mode, ``"unresolved"`` when its ``zeta`` is an upper bound (module docstring).
    rejected : tuple of RejectedPole
        Stable columns of the chart not taken as modes, with the reason.
    """

    f_n: NDArray[np.float64]
    zeta: NDArray[np.float64]
    f_n_std: NDArray[np.float64]
    zeta_std: NDArray[np.float64]
    modal_constants: NDArray[np.complex128]
    upper_residual: NDArray[np.complex128]
    lower_residual: NDArray[np.complex128]
    covariance: NDArray[np.float64]
    band: tuple[float, float]
    method: str
    outputs: tuple[Channel, ...]
    inputs: tuple[Channel, ...]
    quantity: FRFQuantity
    fit_errors: NDArray[np.float64]
    synthesis_error: float
    window_decay_rate: float = 0.0
    chart: StabilizationChart | None = None
    clusters: tuple[PoleCluster, ...] = ()
    settings: Mapping[str, Any] = field(default_factory=dict)
    quality: str = "good"
    mode_flags: tuple[tuple[str, ...], ...] = ()
    rejected: tuple[RejectedPole, ...] = ()

    UNITS: ClassVar[Mapping[str, str]] = _UNITS

    def __post_init__(self) -> None:
        for name in ("f_n", "zeta", "f_n_std", "zeta_std", "modal_constants", "upper_residual",
                     "lower_residual", "covariance", "fit_errors"):
            array = np.array(getattr(self, name))
            array.setflags(write=False)
            object.__setattr__(self, name, array)
        n = self.f_n.size
        shape = (len(self.outputs), len(self.inputs))
        if self.modal_constants.shape != (n, *shape):
            raise ValueError(f"modal_constants must have shape {(n, *shape)}")
        object.__setattr__(self, "settings", MappingProxyType(dict(self.settings)))
        if self.quality not in _gates.QUALITIES:
            raise ValueError(f"quality must be one of {_gates.QUALITIES}, got {self.quality!r}")
        flags = tuple(tuple(f) for f in self.mode_flags) or ((),) * n
        if len(flags) != n:
            raise ValueError(f"mode_flags must have one entry per mode ({n})")
        object.__setattr__(self, "mode_flags", flags)
        object.__setattr__(self, "rejected", tuple(self.rejected))

    @property
    def n_modes(self) -> int:
        """Number of modes."""
        return int(self.f_n.size)

    @property
    def poles(self) -> NDArray[np.complex128]:
        """Physical poles [rad/s], shape (n_modes,)."""
        return _modal.pole(2 * np.pi * self.f_n, self.zeta)

    @property
    def shapes(self) -> NDArray[np.complex128]:
        """Mode shapes, shape (n_outputs, n_modes): the dominant left singular vector of each
        mode's modal-constant matrix (outputs x inputs), unit norm, largest entry real > 0."""
        return self._factors()[0]

    @property
    def participation(self) -> NDArray[np.complex128]:
        """Modal participation, shape (n_inputs, n_modes), with ``A_r ~ phi_r L_r^T``."""
        return self._factors()[1]

    def _factors(self) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
        u, s, vh = np.linalg.svd(self.modal_constants)
        phi = u[:, :, 0]
        big = np.argmax(np.abs(phi), axis=1)
        phase = np.exp(-1j * np.angle(phi[np.arange(self.n_modes), big]))
        phi = phi * phase[:, None]
        part = (s[:, 0, None] * vh[:, 0, :]) / phase[:, None]
        return phi.T, part.T

    def receptance(self, freq: ArrayLike, *, windowed: bool = False) -> NDArray[np.complex128]:
        """Model receptance [m/N], shape (n_outputs, n_inputs, n_freq), at ``freq`` [Hz] > 0."""
        freq = np.asarray(freq, dtype=float)
        omega = 2 * np.pi * freq
        decay = self.window_decay_rate if windowed else 0.0
        poles = self.poles - decay
        omega_n, zeta = _modal.from_pole(poles)
        columns = _modal.basis(omega, omega_n, zeta, 0, residuals=True)
        theta = _theta_from(self.modal_constants, self.upper_residual, self.lower_residual)
        values = columns @ theta.reshape(theta.shape[0], -1)
        return values.T.reshape(len(self.outputs), len(self.inputs), -1)

    def synthesize(
        self,
        freq: ArrayLike,
        *,
        quantity: FRFQuantity | str | None = None,
        windowed: bool = False,
    ) -> FRF:
        """The fitted model as an :class:`~modalid.frf.FRF` at ``freq`` [Hz] > 0.

        Parameters
        ----------
        freq : array_like
            Frequency axis [Hz], increasing, > 0.
        quantity : FRFQuantity or str, optional
            Form of the result; the fitted form by default.
        windowed : bool
            Include the exponential-window damping (to overlay on the fitted FRF).
        """
        form = self.quantity if quantity is None else FRFQuantity(quantity)
        freq = np.asarray(freq, dtype=float)
        if np.any(freq <= 0):
            raise ValueError("synthesize needs frequencies > 0 Hz (lower residual)")
        values = self.receptance(freq, windowed=windowed) * (2j * np.pi * freq) ** form.order
        return model_frf(freq, values, form, self.outputs, self.inputs,
                         self.window_decay_rate if windowed else 0.0, self.method)

    def synthesis_error_of(self, frf: FRF) -> float:
        """``||H - H_fit|| / ||H||`` of this model against ``frf`` over this fit's band."""
        part = band_lines(frf, self.band)
        model = self.synthesize(part.freq, quantity=part.quantity, windowed=True).values
        return float(np.linalg.norm(part.values - model) / np.linalg.norm(part.values))

    def mode_estimate(
        self, index: int, *, output: str | None = None, input: str | None = None
    ) -> ModeEstimate:
        """Mode ``index`` seen in one output / input pair (the first ones by default)."""
        o = 0 if output is None else _channel_index(self.outputs, output)
        i = 0 if input is None else _channel_index(self.inputs, input)
        cov = self.covariance[o, i, index]
        return ModeEstimate(
            f_n=float(self.f_n[index]),
            zeta=float(self.zeta[index]),
            modal_constant=complex(self.modal_constants[index, o, i]),
            band=self.band,
            method=self.method,
            fit_error=float(self.fit_errors[o, i]),
            f_n_std=float(self.f_n_std[index]),
            zeta_std=float(self.zeta_std[index]),
            output=self.outputs[o],
            input=self.inputs[i],
            quantity=self.quantity,
            upper_residual=complex(self.upper_residual[o, i]),
            lower_residual=complex(self.lower_residual[o, i]),
            covariance=cov,
            window_decay_rate=self.window_decay_rate,
            n_lines=int(self.settings.get("n_lines", 0)),
            settings=dict(self.settings),
            quality=self.quality,
            flags=self.mode_flags[index] + (("poor_fit",) if self.quality == "poor" else ()),
        )

    @property
    def modes(self) -> tuple[ModeEstimate, ...]:
        """Every mode as seen in the first output / input pair."""
        return tuple(self.mode_estimate(r) for r in range(self.n_modes))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary: ``modes`` entries with ``f_n``, ``zeta``, ``f_n_std``,
        ``zeta_std`` and the mode shape, and ``units``."""
        shapes = self.shapes
        modes = []
        for r in range(self.n_modes):
            modes.append(
                {
                    "f_n": float(self.f_n[r]),
                    "zeta": float(self.zeta[r]),
                    "f_n_std": json_float(self.f_n_std[r]),
                    "zeta_std": json_float(self.zeta_std[r]),
                    "shape_real": shapes[:, r].real.tolist(),
                    "shape_imag": shapes[:, r].imag.tolist(),
                    "modal_constant_real": self.modal_constants[r].real.tolist(),
                    "modal_constant_imag": self.modal_constants[r].imag.tolist(),
                    "flags": list(self.mode_flags[r]),
                    "zeta_is_upper_bound": "unresolved" in self.mode_flags[r],
                }
            )
        return {
            "method": self.method,
            "band": list(self.band),
            "outputs": [ch.name for ch in self.outputs],
            "inputs": [ch.name for ch in self.inputs],
            "quantity": self.quantity.value,
            "synthesis_error": self.synthesis_error,
            "quality": self.quality,
            "max_fit_error": self.settings.get("max_fit_error", _gates.POOR_FIT_ERROR),
            "window_decay_rate": self.window_decay_rate,
            "settings": {k: v for k, v in self.settings.items()},
            "modes": modes,
            "rejected": [pole.to_dict() for pole in self.rejected],
            "units": dict(self.UNITS),
        }


def _channel_index(channels: tuple[Channel, ...], name: str) -> int:
    for k, channel in enumerate(channels):
        if channel.name == name:
            return k
    raise ChannelError(name, f"no such channel (available: {', '.join(c.name for c in channels)})")


def _theta_from(
    constants: NDArray[np.complex128], upper: NDArray[np.complex128],
    lower: NDArray[np.complex128],
) -> NDArray[np.float64]:
    """Linear parameters (n_columns, n_out, n_in) in the column order of ``_modal.basis``."""
    modes = np.stack([constants.real, constants.imag], axis=1).reshape(-1, *constants.shape[1:])
    extra = np.stack([upper.real, upper.imag, lower.real, lower.imag])
    return np.concatenate([modes, extra], axis=0)


def mac(phi_a: ArrayLike, phi_b: ArrayLike) -> NDArray[np.float64]:
    """Modal assurance criterion between two sets of mode shapes.

    Parameters
    ----------
    phi_a : array_like, shape (n_dof, n_a) or (n_dof,)
        Mode shapes, one per column (complex or real).
    phi_b : array_like, shape (n_dof, n_b) or (n_dof,)
        Mode shapes on the same degrees of freedom.

    Returns
    -------
    ndarray, shape (n_a, n_b)
        ``|phi_a^H phi_b|^2 / ((phi_a^H phi_a)(phi_b^H phi_b))``, in [0, 1].

    Raises
    ------
    ValueError
        If the sets differ in their number of degrees of freedom or a shape is all zero.

    Examples
    --------
    >>> mac([1.0, 2.0], [2.0, 4.0])
    array([[1.]])
    """
    a = np.asarray(phi_a)
    b = np.asarray(phi_b)
    a = a[:, None] if a.ndim == 1 else a
    b = b[:, None] if b.ndim == 1 else b
    if a.ndim != 2 or b.ndim != 2 or a.shape[0] != b.shape[0]:
        raise ValueError(f"mode shapes of shapes {a.shape} and {b.shape} do not match")
    norm_a = np.sum(np.abs(a) ** 2, axis=0)
    norm_b = np.sum(np.abs(b) ** 2, axis=0)
    if np.any(norm_a == 0) or np.any(norm_b == 0):
        raise ValueError("a mode shape is all zero")
    return np.asarray(np.abs(a.conj().T @ b) ** 2 / np.outer(norm_a, norm_b), dtype=float)


def max_order(n_lines: int) -> int:
    """Highest model order a band of ``n_lines`` lines supports: ``2 n + 2 <= n_lines``."""
    return (n_lines - 2) // 2


def default_orders(n_lines: int, *, highest: int = DEFAULT_ORDERS[-1]) -> tuple[int, ...]:
    """Model orders of a chart over a band of ``n_lines`` lines: never more than it supports.

    Parameters
    ----------
    n_lines : int
        Lines of the band (>= 4).
    highest : int
        Highest order wanted (default: that of :data:`DEFAULT_ORDERS`).

    Returns
    -------
    tuple of int
        Even orders from 2 up to ``min(highest, max_order(n_lines))``; every order from 1
        when that is below 8 (too few even orders for a chart).

    Examples
    --------
    >>> default_orders(1000)[-1], default_orders(63)[-1], default_orders(12)
    (60, 30, (1, 2, 3, 4, 5))
    """
    top = max(min(int(highest), max_order(n_lines)), 1)
    return tuple(range(2, top + 1, 2)) if top >= 8 else tuple(range(1, top + 1))


def _checked_orders(
    orders: Sequence[int], n_lines: int, band: tuple[float, float]
) -> tuple[int, ...]:
    values = sorted({int(n) for n in orders})
    if not values or values[0] < 1:
        raise ValueError(f"model orders must be >= 1, got {list(orders)!r}")
    if values[-1] > max_order(n_lines):
        raise FitError(
            f"model order {values[-1]} needs more than the {n_lines} lines of band "
            f"[{band[0]:g}, {band[1]:g}] Hz: at most order {max_order(n_lines)} (leave the "
            "orders out to have them adapted to the band)",
            band=band,
        )
    return tuple(values)


def estimate_poles(
    frf: FRF,
    band: Sequence[float],
    *,
    orders: Sequence[int] | None = None,
    method: MdofMethod = "plscf",
    f_tol: float = F_TOL,
    zeta_tol: float = ZETA_TOL,
    mac_min: float = MAC_MIN,
) -> StabilizationChart:
    """(p)LSCF poles for every model order in ``orders`` -> stabilization chart.

    Parameters
    ----------
    frf : FRF
        Any form, any number of outputs and inputs (all pairs are used).
    band : (float, float)
        ``(f_min, f_max)`` [Hz] inside the FRF's axis.
    orders : sequence of int, optional
        Model orders (denominator degree; pLSCF gives ``order * n_references`` poles);
        default :func:`default_orders` of the band's lines.
    method : {"plscf", "lscf"}
        Poly-reference (matrix denominator, participation vectors) or common scalar
        denominator. With one reference they coincide, except that pLSCF has no vectors
        then. pLSCF takes the inputs as references, or the outputs when there are more
        inputs than outputs (module docstring); its vectors are then over the outputs.
    f_tol, zeta_tol, mac_min : float
        Stability tolerances (see :mod:`modalid.identify.stabilization`).

    Returns
    -------
    StabilizationChart
        Poles as fitted (window damping included) in the band.

    Raises
    ------
    FitError
        Band outside the FRF, too few lines for the highest order.
    """
    if method not in ("lscf", "plscf"):
        raise ValueError(f"unknown method {method!r}; choose 'lscf' or 'plscf'")
    check_form(frf)
    part = band_lines(frf, band)
    key = (float(band[0]), float(band[1]))
    checked = _checked_orders(default_orders(part.freq.size) if orders is None else orders,
                              part.freq.size, key)
    values = part.values
    if method == "lscf":
        values = values.reshape(-1, 1, part.freq.size)
    elif part.n_inputs > part.n_outputs:
        values = values.transpose(1, 0, 2)
    _, results = _lscf.poles_per_order(part.freq, values, checked)
    poles = [p for p, _ in results]
    vectors = [v for _, v in results]
    return StabilizationChart.from_poles(
        checked, poles, vectors, band=key, method=method, f_tol=f_tol, zeta_tol=zeta_tol,
        mac_min=mac_min,
    )


def fit_lsfd(
    frf: FRF,
    band: Sequence[float],
    f_n: ArrayLike,
    zeta: ArrayLike,
    *,
    residuals: bool = True,
    refine: bool = False,
    f_n_std: ArrayLike | None = None,
    zeta_std: ArrayLike | None = None,
    method: str = "lsfd",
    chart: StabilizationChart | None = None,
    clusters: tuple[PoleCluster, ...] = (),
    settings: Mapping[str, Any] | None = None,
    allow_unresolved: bool = False,
    max_fit_error: float = _gates.POOR_FIT_ERROR,
    rejected: tuple[RejectedPole, ...] = (),
) -> ModalFit:
    """Modal constants and residuals of every pair for given poles (LSFD), optionally refined.

    Parameters
    ----------
    frf : FRF
        Any form, any number of outputs and inputs.
    band : (float, float)
        ``(f_min, f_max)`` [Hz] inside the FRF's axis.
    f_n, zeta : array_like, shape (n_modes,)
        Poles *as they appear in the FRF* (window damping included), [Hz] and [1].
    residuals : bool
        Fit complex upper and lower residual terms per pair.
    refine : bool
        Refine the poles by variable projection on all pairs (their covariance then gives
        ``f_n_std``, ``zeta_std``).
    f_n_std, zeta_std : array_like, optional
        Standard deviations of given poles (used when not refining; NaN otherwise).
    method, chart, clusters, settings, rejected
        Recorded in the result.
    allow_unresolved : bool
        Keep a mode whose fitted half-power bandwidth is below the line spacing, with
        ``zeta`` an upper bound (flag ``"unresolved"``), instead of refusing the fit.
    max_fit_error : float
        Synthesis error [1] above which the result has ``quality = "poor"``.

    Returns
    -------
    ModalFit

    Raises
    ------
    FitError
        Band outside the FRF or too few lines, a refinement that does not converge, a mode
        not resolved by the lines unless ``allow_unresolved``.
    """
    max_fit_error = _gates.check_max_fit_error(max_fit_error)
    check_form(frf)
    part = band_lines(frf, band)
    key = (float(band[0]), float(band[1]))
    f_n = np.atleast_1d(np.asarray(f_n, dtype=float))
    zeta = np.atleast_1d(np.asarray(zeta, dtype=float))
    if f_n.size == 0:
        raise FitError(f"no poles to fit in band [{key[0]:g}, {key[1]:g}] Hz", band=key)
    order = np.argsort(f_n)
    f_n, zeta = f_n[order], zeta[order]
    n_out, n_in, n_freq = part.values.shape
    omega = part.omega
    values = part.values.reshape(n_out * n_in, n_freq).T
    omega_n, zeta_fit = 2 * np.pi * f_n, zeta
    n_modes = f_n.size
    if refine:
        lsq = _modal.fit_modal(
            omega, values, omega_n, zeta_fit, part.quantity.order, residuals=residuals,
            omega_bounds=(float(omega[0]), float(omega[-1])), band=key,
        )
        _check_refinement(omega_n, zeta_fit, lsq, part.df, key)
        omega_n, zeta_fit, theta = lsq.omega_n, lsq.zeta, lsq.theta
        cov_pairs, residual = lsq.cov_pairs, lsq.residual
        order = np.argsort(omega_n)
        if np.any(order != np.arange(n_modes)):
            omega_n, zeta_fit = omega_n[order], zeta_fit[order]
            theta = _reorder_theta(theta, order, residuals)
            cov_pairs = cov_pairs[:, order]
        cov_nl = np.stack([cov_pairs[0, r, :2, :2] for r in range(n_modes)])
    else:
        sol = _modal.solve_linear(
            _modal.basis(omega, omega_n, zeta_fit, part.quantity.order, residuals=residuals),
            _modal.stack_real(values),
        )
        theta, residual = sol.theta, sol.residual
        cov_pairs = _linear_covariances(sol, n_modes, residuals)
        std_f, std_z = (
            np.full(n_modes, np.nan) if std is None
            else np.broadcast_to(np.asarray(std, dtype=float), (n_modes,))[order]
            for std in (f_n_std, zeta_std)
        )
        cov_nl = np.zeros((n_modes, 2, 2))
        cov_nl[:, 0, 0] = (2 * np.pi * std_f) ** 2
        cov_nl[:, 1, 1] = std_z**2
        cov_pairs[:, :, :2, :2] = cov_nl[None]
    bandwidth = 2.0 * zeta_fit * omega_n / (2 * np.pi)
    unresolved = bandwidth < part.df
    if np.any(unresolved) and not allow_unresolved:
        bad = int(np.argmax(unresolved))
        raise FitError(
            f"mode at {omega_n[bad] / (2 * np.pi):g} Hz in band [{key[0]:g}, {key[1]:g}] Hz "
            f"has a half-power bandwidth of {bandwidth[bad]:.3g} Hz, below the line spacing "
            f"{part.df:g} Hz: not resolved (finer line spacing, or allow_unresolved to "
            "report its zeta as an upper bound)",
            band=key,
        )
    decay = part.window_decay_rate
    if np.any(unresolved):
        # the lines did not separate the half-power points: the band is under two spacings
        zeta_fit = np.where(unresolved, np.minimum(part.df / (omega_n / (2 * np.pi)), 0.999)
                            + decay / omega_n, zeta_fit)
    if np.any(zeta_fit * omega_n <= decay):
        bad = int(np.argmax(zeta_fit * omega_n <= decay))
        raise FitError(
            f"mode at {omega_n[bad] / (2 * np.pi):g} Hz decays no faster than the exponential "
            f"window ({decay:g} 1/s): the window damping cannot be removed",
            band=key,
        )
    omega_phys, zeta_phys, jac = _modal.remove_window(omega_n, zeta_fit, decay)
    transform = np.broadcast_to(np.eye(8), (n_modes, 8, 8)).copy()
    transform[:, :2, :2] = jac
    transform[:, 0, :] /= 2 * np.pi
    cov_pairs = np.einsum("rab,prbc,rdc->prad", transform, cov_pairs, transform)
    cov_nl_phys = np.einsum("rab,rbc,rdc->rad", transform[:, :2, :2], cov_nl,
                            transform[:, :2, :2])
    misfit = (residual[:n_freq] + 1j * residual[n_freq:]).T.reshape(n_out, n_in, n_freq)
    fit_errors = np.linalg.norm(misfit, axis=-1) / np.linalg.norm(part.values, axis=-1)
    synthesis_error = float(np.linalg.norm(misfit) / np.linalg.norm(part.values))
    constants = (theta[0 : 2 * n_modes : 2] + 1j * theta[1 : 2 * n_modes : 2]).reshape(
        n_modes, n_out, n_in
    )
    if residuals:
        extra = theta[2 * n_modes :].reshape(4, n_out, n_in)
        upper, lower = extra[0] + 1j * extra[1], extra[2] + 1j * extra[3]
    else:
        upper = lower = np.zeros((n_out, n_in), dtype=complex)
    record = {"residuals": residuals, "refine": refine, "n_lines": int(part.freq.size),
              "max_fit_error": max_fit_error}
    record.update(settings or {})
    zeta_std = np.where(unresolved, np.nan, np.sqrt(cov_nl_phys[:, 1, 1]))
    return ModalFit(
        f_n=omega_phys / (2 * np.pi),
        zeta=zeta_phys,
        f_n_std=np.sqrt(cov_nl_phys[:, 0, 0]),
        zeta_std=zeta_std,
        modal_constants=constants,
        upper_residual=upper,
        lower_residual=lower,
        covariance=cov_pairs.reshape(n_out, n_in, n_modes, 8, 8),
        band=key,
        method=method,
        outputs=part.outputs,
        inputs=part.inputs,
        quantity=part.quantity,
        fit_errors=fit_errors,
        synthesis_error=synthesis_error,
        window_decay_rate=decay,
        chart=chart,
        clusters=clusters,
        settings=record,
        quality=_gates.quality(synthesis_error, max_fit_error),
        mode_flags=tuple(("unresolved",) if u else () for u in unresolved),
        rejected=rejected,
    )


def _check_refinement(omega_n: NDArray[np.float64], zeta: NDArray[np.float64],
                      lsq: _modal.ModalLSQ, df: float, band: tuple[float, float]) -> None:
    """Refuse a refinement that carried a pole away from where it started.

    A refined pole stays within its own half-power bandwidth (or two lines) of the start and
    within a factor 3 in damping; one that travels further was pulled by a mode the model
    lacks (a heavily damped one left out of the selection, say), and its result describes
    neither.
    """
    f0, f1 = omega_n / (2 * np.pi), np.sort(lsq.omega_n) / (2 * np.pi)
    z1 = lsq.zeta[np.argsort(lsq.omega_n)]
    reach = np.maximum(2 * zeta * f0, 2 * df)
    moved = (np.abs(f1 - f0) > reach) | (z1 > 3 * zeta) | (z1 < zeta / 3)
    if np.any(moved):
        k = int(np.argmax(moved))
        raise FitError(
            f"refinement in band [{band[0]:g}, {band[1]:g}] Hz carried the pole at "
            f"{f0[k]:.6g} Hz (zeta {zeta[k]:.3g}) to {f1[k]:.6g} Hz (zeta {z1[k]:.3g}): pulled "
            "by a mode the model lacks",
            band=band,
        )


def _reorder_theta(theta: NDArray[np.float64], order: NDArray[np.int64],
                   residuals: bool) -> NDArray[np.float64]:
    n_modes = order.size
    modes = theta[: 2 * n_modes].reshape(n_modes, 2, -1)[order].reshape(2 * n_modes, -1)
    return np.concatenate([modes, theta[2 * n_modes :]], axis=0) if residuals else modes


def _linear_covariances(sol: _modal.LinearSolution, n_modes: int,
                        residuals: bool) -> NDArray[np.float64]:
    """Covariance ``s_p^2 (B^T B)^-1`` of each pair's linear parameters for fixed poles."""
    n_rows, n_pairs = sol.residual.shape
    n_cols = sol.theta.shape[0]
    variance = np.sum(sol.residual**2, axis=0) / max(n_rows - n_cols, 1)
    unscaled = sol.r_inv @ sol.r_inv.T
    tail = list(range(n_cols - 4, n_cols)) if residuals else []
    blocks = np.stack([unscaled[np.ix_(index, index)] for index in
                       ([2 * r, 2 * r + 1, *tail] for r in range(n_modes))])  # (r, k, k)
    size = blocks.shape[1]
    out = np.zeros((n_pairs, n_modes, 8, 8))
    out[:, :, 2 : 2 + size, 2 : 2 + size] = variance[:, None, None, None] * blocks[None]
    return out


def fit_mdof(
    frf: FRF,
    band: Sequence[float],
    *,
    method: MdofMethod = "plscf",
    orders: Sequence[int] | None = None,
    refine: bool = True,
    residuals: bool = True,
    f_tol: float = F_TOL,
    zeta_tol: float = ZETA_TOL,
    mac_min: float = MAC_MIN,
    min_fraction: float = 0.4,
    zeta_max: float = 0.2,
    allow_unresolved: bool = False,
    max_fit_error: float = _gates.POOR_FIT_ERROR,
) -> ModalFit:
    """Every mode in ``band`` with no frequencies given: chart, automatic selection, LSFD.

    Parameters
    ----------
    frf : FRF
        Any form; several outputs (and inputs) make the selection and the fit robust.
    band : (float, float)
        ``(f_min, f_max)`` [Hz] inside the FRF's axis.
    method : {"plscf", "lscf"}
        Pole estimator (:func:`estimate_poles`).
    orders : sequence of int, optional
        Model orders of the chart (default :func:`default_orders` of the band's lines).
    refine : bool
        Refine the selected poles by variable projection (module docstring).
    residuals : bool
        Fit complex upper and lower residual terms.
    f_tol, zeta_tol, mac_min : float
        Stability tolerances of the chart.
    min_fraction, zeta_max : float
        Selection settings (:func:`~modalid.identify.stabilization.select_poles`).
    allow_unresolved : bool
        Keep selected poles whose half-power bandwidth is below the line spacing, with
        ``zeta`` an upper bound (else they are listed in ``rejected``).
    max_fit_error : float
        Synthesis error [1] above which the result has ``quality = "poor"``.

    Returns
    -------
    ModalFit
        With the stable columns not taken as modes in ``rejected`` (module docstring).

    Raises
    ------
    FitError
        Band outside the FRF or too few lines, no stable pole in the band, a refinement that
        does not converge.
    """
    chart = estimate_poles(frf, band, orders=orders, method=method, f_tol=f_tol,
                           zeta_tol=zeta_tol, mac_min=mac_min)
    selected = select_poles(chart, min_fraction=min_fraction, zeta_max=zeta_max)
    df = band_lines(frf, band).df
    columns = _unselected_columns(chart, selected, min_fraction, zeta_max)
    confirmed = [_confirmed_locally(frf, chart, column) if column.zeta <= zeta_max else None
                 for column in columns]
    rejected = [column for column, local in zip(columns, confirmed, strict=True)
                if local is None]
    clusters, merged = _merge_doublets(
        [*selected, *(c for c in confirmed if c is not None)], df)
    rejected += merged
    if not allow_unresolved:
        narrow = [c for c in clusters if 2 * c.zeta * c.f_n < df]
        rejected += [RejectedPole(
            c.f_n, c.zeta, c.fraction,
            f"half-power bandwidth {2 * c.zeta * c.f_n:.3g} Hz below the line spacing "
            f"{df:g} Hz: not resolved") for c in narrow]
        clusters = [c for c in clusters if c not in narrow]
    if not clusters:
        raise FitError(
            f"no pole is stable over {min_fraction:.0%} of the model orders "
            f"{chart.orders[0]}..{chart.orders[-1]} in band [{chart.band[0]:g}, "
            f"{chart.band[1]:g}] Hz"
            + (f" (stable columns not taken: {_listed(rejected)})" if rejected else ""),
            band=chart.band,
        )
    n_out, n_in = frf.n_outputs, frf.n_inputs
    settings = {
        "orders": [int(n) for n in chart.orders],
        "f_tol": f_tol, "zeta_tol": zeta_tol, "mac_min": mac_min,
        "min_fraction": min_fraction, "zeta_max": zeta_max,
        "references": ("outputs" if method == "plscf" and n_in > n_out
                       else "inputs" if method == "plscf" else "none"),
    }
    arguments = {
        "residuals": residuals,
        "f_n_std": [c.f_n_spread for c in clusters],
        "zeta_std": [c.zeta_spread for c in clusters],
        "method": method, "chart": chart, "clusters": tuple(clusters),
        "allow_unresolved": allow_unresolved, "max_fit_error": max_fit_error,
        "rejected": tuple(sorted(rejected, key=lambda p: p.f_n)),
    }
    poles = ([c.f_n for c in clusters], [c.zeta for c in clusters])
    try:
        return fit_lsfd(frf, band, *poles, refine=refine, settings=settings, **arguments)
    except FitError as err:
        if not refine:
            raise
        # the selected poles stand; the refinement's failure is recorded, not hidden
        settings["refine_failed"] = str(err)
        logger.warning("%s; the unrefined poles are reported", err)
        return fit_lsfd(frf, band, *poles, refine=False, settings=settings, **arguments)


def _listed(rejected: Sequence[RejectedPole]) -> str:
    return "; ".join(f"{p.f_n:.6g} Hz: {p.reason}" for p in rejected)


def _merge_doublets(
    clusters: Sequence[PoleCluster], df: float
) -> tuple[list[PoleCluster], list[RejectedPole]]:
    """Merge neighbours closer than ``max(df, zeta f_n)`` unless their vectors differ."""
    kept: list[PoleCluster] = []
    rejected: list[RejectedPole] = []
    for cluster in sorted(clusters, key=lambda c: c.f_n):
        if kept:
            last = kept[-1]
            gap = cluster.f_n - last.f_n
            reach = max(df, min(last.zeta * last.f_n, cluster.zeta * cluster.f_n))
            similar = (last.participation is None or cluster.participation is None
                       or float(mac(last.participation, cluster.participation)[0, 0])
                       >= DOUBLET_MAC)
            if gap < reach and similar:
                weak, strong = ((cluster, last) if cluster.fraction <= last.fraction
                                else (last, cluster))
                kept[-1] = strong
                rejected.append(RejectedPole(
                    weak.f_n, weak.zeta, weak.fraction,
                    f"merged into the pole at {strong.f_n:.6g} Hz, {gap:.3g} Hz away: closer "
                    f"than max(line spacing, zeta f_n) = {reach:.3g} Hz with alike "
                    "participation"))
                continue
        kept.append(cluster)
    return kept, rejected


LOCAL_HALF_WIDTHS = 4.0  # local check of a weak column: f_n (1 -+ 4 zeta), in half-widths


def _confirmed_locally(frf: FRF, chart: StabilizationChart,
                       column: RejectedPole) -> PoleCluster | None:
    """The pole of a weak stable column, when a single-mode fit around it confirms it.

    Over a wide band the (p)LSCF equations are dominated by the strongest modes: a weak,
    well-damped mode beside modes tens of dB stronger shows as a column in the chart but
    stabilizes over too few orders to be selected. Around it, over ``f_n (1 -+ 4 zeta)`` (at
    least 10 lines each side), it is the strongest feature: the rational-fraction fit of
    :func:`~modalid.identify.sdof.fit_sdof` (with residual terms for everything else) on the
    output / input pair with the largest response there must converge to a resolved mode of
    good quality within 1 % in frequency and 25 % in damping of the column. Then the column
    joins the selection and the final LSFD fit, over the whole band, refines it with the
    others; otherwise it stays in ``rejected``.

    This sub-band check was chosen over a frequency-dependent weighting of the FRF matrix:
    weighting changes the estimate of every mode of every fit, while this touches only the
    columns the full-band chart itself shows stable, so no other result moves; and a noise
    column, which has no resonance shape, fails the fit-quality gate.
    """
    from modalid.identify.sdof import fit_sdof

    half = max(LOCAL_HALF_WIDTHS * column.zeta * column.f_n, 10 * frf.df)
    band = (max(chart.band[0], column.f_n - half), min(chart.band[1], column.f_n + half))
    try:
        part = band_lines(frf, band)
        peak = np.abs(part.values).max(axis=-1)
        o, i = np.unravel_index(int(np.argmax(peak)), peak.shape)
        mode = fit_sdof(frf, band, output=part.outputs[o].name, input=part.inputs[i].name)
    except (FitError, ChannelError):
        return None
    # the column is as fitted (window damping included): compare like with like
    omega_fit, zeta_fit = _modal.from_pole(np.array([mode.pole - part.window_decay_rate]))
    f_fit = float(omega_fit[0] / (2 * np.pi))
    if (mode.quality != "good" or abs(f_fit - column.f_n) > 0.01 * column.f_n
            or abs(float(zeta_fit[0]) - column.zeta) > 0.25 * column.zeta):
        return None
    pole = complex(_modal.pole(omega_fit, zeta_fit)[0])
    return PoleCluster(f_n=f_fit, zeta=float(zeta_fit[0]), pole=pole, participation=None,
                       members=np.zeros(0, dtype=np.int64), f_n_spread=float("nan"),
                       zeta_spread=float("nan"), fraction=column.fraction)


def _unselected_columns(
    chart: StabilizationChart, selected: Sequence[PoleCluster], min_fraction: float,
    zeta_max: float,
) -> list[RejectedPole]:
    """Columns of the chart that are not selected modes.

    Stable columns (in frequency, damping and vector) over a quarter of ``min_fraction`` of
    the orders; and columns stable in frequency and vector over ``min_fraction`` of the
    orders whose damping scatters more than the chart's tolerance (a mode where the noise is
    high, below the band of good coherence).
    """
    columns = list(select_poles(chart, min_fraction=min_fraction / 4, zeta_max=1.0))
    loose = replace(chart, is_stable_damping=chart.is_stable_frequency)
    scattered = [c for c in select_poles(loose, min_fraction=min_fraction, zeta_max=1.0,
                                         cluster_zeta_tol=0.5)
                 if not any(abs(c.f_n - other.f_n) <= 0.005 * other.f_n for other in columns)]
    out = []
    for column in [*columns, *scattered]:
        if any(abs(column.f_n - c.f_n) <= 0.005 * c.f_n for c in selected):
            continue
        if column.zeta > zeta_max:
            reason = f"zeta {column.zeta:.3g} above zeta_max {zeta_max:g}"
        elif column in scattered:
            reason = (f"stable in frequency over {column.fraction:.0%} of the orders, its "
                      f"damping scattering beyond zeta_tol; not confirmed by a single-mode fit")
        else:
            reason = (f"stable in {column.fraction:.0%} of the orders, below min_fraction "
                      f"{min_fraction:.0%}")
        out.append(RejectedPole(column.f_n, column.zeta, column.fraction, reason))
    return out
