"""Pod stiffness and damping from a fitted mode: the paper's eqs. (1)-(3).

At resonance the dynamic stiffness of a pod is ``K_Dyn = |F / X|`` (eq. 2), read from the
receptance (an accelerance or mobility is converted by ``(j omega)^-n``). Its static stiffness
is ``K_St = K_Dyn / (2 zeta)`` (eqs. 1 and 3) and its equivalent viscous damping
``C = 2 zeta K / omega_n``. For a mass-spring-damper ``|F/X|`` at ``omega_n`` is exactly
``2 zeta k``, so ``K_St = k``; at the peak of ``|X/F|`` (``omega_n sqrt(1 - 2 zeta^2)``) it is
``2 zeta k sqrt(1 - zeta^2)``, so ``K_St = k sqrt(1 - zeta^2)``.

Where ``K_Dyn`` is read (:func:`pod_stiffness`, ``k_dyn_from``):

``"model"`` (default)
    ``1 / |H(omega_n)|`` of the fitted model of the mode (its resonant term and the residual
    terms of the out-of-band modes), i.e. the measured receptance at ``omega_n`` with the noise
    and the line spacing taken out. Its uncertainty follows from the fit's covariance.
``"measured"``
    :func:`dynamic_stiffness_at`: the measured receptance at ``f_n``, interpolated linearly
    (real and imaginary parts) between the two nearest lines; what the paper did. Its
    uncertainty adds the FRF's own noise at that line (from second differences).

As a cross-check, the modal stiffness ``omega_n^2 / |A|`` comes from the fitted modal
constant. It equals ``K_St`` when the residual terms vanish at ``omega_n``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, ClassVar, Literal

import numpy as np
from numpy.typing import NDArray

from modalid._validate import require_positive
from modalid.errors import ChannelError, FitError
from modalid.frf import FRF, FRFQuantity
from modalid.identify import _modal
from modalid.identify._common import json_float, select_pair
from modalid.identify.sdof import ModeEstimate
from modalid.units import Quantity

__all__ = [
    "KDynSource",
    "PodStiffness",
    "dynamic_stiffness_at",
    "equivalent_damping",
    "pod_stiffness",
    "static_stiffness",
]

KDynSource = Literal["model", "measured"]

_UNITS: Mapping[str, str] = MappingProxyType(
    {
        "pod_length": "m",
        "f_n": "Hz",
        "zeta": "1",
        "f_n_std": "Hz",
        "zeta_std": "1",
        "k_dyn": "N/m",
        "k_dyn_std": "N/m",
        "k_static": "N/m",
        "k_static_std": "N/m",
        "c_equiv": "N s/m",
        "c_equiv_std": "N s/m",
        "k_modal": "N/m",
        "k_modal_std": "N/m",
        "band": "Hz",
    }
)


def static_stiffness(k_dyn: float, zeta: float) -> float:
    """Static stiffness of a pod from its dynamic stiffness at resonance.

    Parameters
    ----------
    k_dyn : float
        Dynamic stiffness |F/X| at the natural frequency [N/m], eq. (2) of the paper.
    zeta : float
        Damping ratio of the same mode [1], ``0 < zeta < 1``.

    Returns
    -------
    float
        ``K_St = k_dyn / (2 * zeta)`` [N/m], eq. (3).

    Notes
    -----
    For an SDOF receptance |F/X| at omega_n is exactly 2*zeta*k, so this returns k; taken at
    the peak of |X/F| it returns k*sqrt(1 - zeta**2).

    Examples
    --------
    >>> static_stiffness(k_dyn=2 * 0.033 * 2.5e8, zeta=0.033)
    250000000.0
    """
    k_dyn = require_positive(k_dyn, "k_dyn")
    zeta = _damping_ratio(zeta)
    return k_dyn / (2.0 * zeta)


def equivalent_damping(k: float, zeta: float, omega_n: float) -> float:
    """Equivalent viscous damping ``C = 2 zeta k / omega_n`` [N s/m].

    Parameters
    ----------
    k : float
        Stiffness [N/m] (the static stiffness ``K_St`` of a pod).
    zeta : float
        Damping ratio [1], ``0 < zeta < 1``.
    omega_n : float
        Natural angular frequency [rad/s].

    Returns
    -------
    float
        ``2 zeta k / omega_n`` [N s/m]; for a mass-spring-damper this is its ``c``.

    Examples
    --------
    >>> round(equivalent_damping(2.5e8, 0.033, 2 * 3.141592653589793 * 2546.0), 1)
    1031.4
    """
    k = require_positive(k, "k")
    zeta = _damping_ratio(zeta)
    omega_n = require_positive(omega_n, "omega_n")
    return 2.0 * zeta * k / omega_n


def _damping_ratio(zeta: float) -> float:
    value = float(zeta)
    if not (np.isfinite(value) and 0.0 < value < 1.0):
        raise ValueError(f"zeta must be in (0, 1), got {zeta!r}")
    return value


def _linear_pair(frf: FRF, output: str | None, input: str | None) -> FRF:
    pair = select_pair(frf, output, input)
    if pair.inputs[0].quantity is not Quantity.FORCE:
        raise ChannelError(
            pair.inputs[0].name,
            f"input measures {pair.inputs[0].quantity.value}; pod stiffness [N/m] needs a "
            "force input",
        )
    if pair.outputs[0].quantity in (Quantity.ANGLE, Quantity.ANGULAR_VELOCITY,
                                    Quantity.ANGULAR_ACCELERATION):
        raise ChannelError(
            pair.outputs[0].name,
            f"output measures {pair.outputs[0].quantity.value}; pod stiffness [N/m] needs a "
            "linear motion",
        )
    return pair


def dynamic_stiffness_at(
    frf: FRF, f: float, *, output: str | None = None, input: str | None = None
) -> float:
    """Dynamic stiffness ``|F / X|`` [N/m] of the measured FRF at frequency ``f`` [Hz].

    The FRF is converted to a receptance and its real and imaginary parts are interpolated
    linearly between the two lines around ``f`` (at a few lines per half-power bandwidth the
    interpolation error is far below the noise).

    Parameters
    ----------
    frf : FRF
        Receptance, mobility or accelerance of a linear motion over a force.
    f : float
        Frequency [Hz] inside the FRF's axis (and > 0).
    output, input : str, optional
        Channel names of the pair; may be left out when the FRF has only one.

    Returns
    -------
    float
        ``1 / |X/F|`` at ``f`` [N/m].

    Raises
    ------
    FitError
        If ``f`` lies outside the FRF's frequency axis.
    ChannelError
        Unknown or ambiguous pair, a non-force input or a non-linear-motion output.
    """
    pair = _linear_pair(frf, output, input)
    receptance = pair.to(FRFQuantity.RECEPTANCE)
    lo, hi = float(receptance.freq[0]), float(receptance.freq[-1])
    if not (np.isfinite(f) and lo <= f <= hi and f > 0):
        raise FitError(
            f"frequency {f:g} Hz is outside the FRF's axis [{lo:g}, {hi:g}] Hz "
            "(0 Hz excluded)",
            band=(lo, hi),
        )
    values = receptance.values[0, 0]
    x = complex(np.interp(f, receptance.freq, values.real)
                + 1j * np.interp(f, receptance.freq, values.imag))
    return 1.0 / abs(x)


@dataclass(frozen=True, slots=True)
class PodStiffness:
    """Stiffness and damping of a pod from one mode of one test.

    Parameters
    ----------
    pod_length : float or None
        Pod length of the test [m].
    f_n, zeta, f_n_std, zeta_std : float
        The mode [Hz], [1] and their standard deviations.
    k_dyn, k_dyn_std : float
        Dynamic stiffness ``|F/X|`` at ``omega_n`` [N/m], eq. (2).
    k_static, k_static_std : float
        ``K_St = K_Dyn / (2 zeta)`` [N/m], eq. (3): the pod's ``K_T``.
    c_equiv, c_equiv_std : float
        ``C = 2 zeta K_St / omega_n`` [N s/m]: the pod's ``C_T``.
    k_modal, k_modal_std : float
        ``omega_n^2 / |A|`` from the modal constant [N/m], a cross-check of ``k_static``.
    k_dyn_from : {"model", "measured"}
        Where ``K_Dyn`` was read (module docstring).
    mode : ModeEstimate
        The mode used.

    Notes
    -----
    Standard deviations are first-order propagations of the mode's covariance (and, for
    ``k_dyn_from="measured"``, of the FRF's noise at ``f_n``), correlations included: ``K_St``
    and ``zeta`` are strongly correlated through the peak height, so ``k_static_std`` is
    not ``k_static * zeta_std / zeta``.
    """

    pod_length: float | None
    f_n: float
    zeta: float
    f_n_std: float
    zeta_std: float
    k_dyn: float
    k_dyn_std: float
    k_static: float
    k_static_std: float
    c_equiv: float
    c_equiv_std: float
    k_modal: float
    k_modal_std: float
    k_dyn_from: KDynSource
    mode: ModeEstimate

    UNITS: ClassVar[Mapping[str, str]] = _UNITS

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready entry (keys ``f_n``, ``zeta``, ``f_n_std``, ``zeta_std``, ``k_dyn``,
        ``k_static``, ``c_equiv`` ...); units in :attr:`UNITS`."""
        return {
            "pod_length": self.pod_length,
            "f_n": self.f_n,
            "zeta": self.zeta,
            "f_n_std": json_float(self.f_n_std),
            "zeta_std": json_float(self.zeta_std),
            "k_dyn": self.k_dyn,
            "k_dyn_std": json_float(self.k_dyn_std),
            "k_static": self.k_static,
            "k_static_std": json_float(self.k_static_std),
            "c_equiv": self.c_equiv,
            "c_equiv_std": json_float(self.c_equiv_std),
            "k_modal": self.k_modal,
            "k_modal_std": json_float(self.k_modal_std),
            "k_dyn_from": self.k_dyn_from,
            "method": self.mode.method,
            "band": list(self.mode.band),
            "output": self.mode.output.name,
            "input": self.mode.input.name,
        }


def _model_receptance_at_resonance(theta: NDArray[np.float64]) -> complex:
    """Receptance of the mode's model at its own ``omega_n``; ``theta`` as PARAMETERS."""
    f_n, zeta, a_re, a_im, u_re, u_im, l_re, l_im = theta
    omega_n = 2.0 * np.pi * f_n
    a = complex(a_re, a_im)
    # A / (2 j zeta omega_n^2) is the exact resonant term of the residue pair at omega_n
    lam = complex(_modal.pole(np.array(omega_n), np.array(zeta)))
    omega_d = omega_n * np.sqrt(1.0 - zeta**2)
    residue = a / (2j * omega_d)
    jw = 1j * omega_n
    mode = residue / (jw - lam) + residue.conjugate() / (jw - lam.conjugate())
    return complex(mode + complex(u_re, u_im) - complex(l_re, l_im) / omega_n**2)


def _propagate(function: Callable[[NDArray[np.float64]], float], theta: NDArray[np.float64],
               covariance: NDArray[np.float64]) -> float:
    """First-order standard deviation of ``function(theta)`` (central differences)."""
    gradient = np.zeros(theta.size)
    for k in range(theta.size):
        if covariance[k, k] <= 0:
            continue
        step = 1e-4 * np.sqrt(covariance[k, k])
        up, down = theta.copy(), theta.copy()
        up[k] += step
        down[k] -= step
        gradient[k] = (function(up) - function(down)) / (2 * step)
    return float(np.sqrt(max(float(gradient @ covariance @ gradient), 0.0)))


def pod_stiffness(
    frf: FRF,
    mode: ModeEstimate,
    *,
    pod_length: float | None = None,
    k_dyn_from: KDynSource = "model",
) -> PodStiffness:
    """Pod stiffness ``K_T`` and damping ``C_T`` from a fitted mode (eqs. 1-3).

    Parameters
    ----------
    frf : FRF
        The FRF the mode was fitted on (its pair ``mode.output`` / ``mode.input`` is used);
        a linear motion over a force.
    mode : ModeEstimate
        The pod's mode, from any fit of :mod:`modalid.identify`.
    pod_length : float, optional
        Pod length of the test [m], > 0.
    k_dyn_from : {"model", "measured"}
        Where ``K_Dyn = |F/X|`` is read at ``omega_n`` (module docstring).

    Returns
    -------
    PodStiffness

    Raises
    ------
    ChannelError
        If the FRF lacks the mode's pair, its input is not a force or its output not a linear
        motion.
    FitError
        If ``f_n`` lies outside the FRF (``k_dyn_from="measured"``), or the mode is not
        resolved (its ``zeta`` only an upper bound).
    ValueError
        For an unknown ``k_dyn_from`` or a non-positive ``pod_length``.
    """
    if k_dyn_from not in ("model", "measured"):
        raise ValueError(f"k_dyn_from must be 'model' or 'measured', got {k_dyn_from!r}")
    if not mode.is_resolved:
        raise FitError(
            f"the mode at {mode.f_n:g} Hz is not resolved by the lines (zeta < {mode.zeta:.3g} "
            "is only an upper bound): K_St = K_Dyn / (2 zeta) and C_T cannot be computed",
            band=mode.band,
        )
    length = None if pod_length is None else require_positive(pod_length, "pod_length")
    pair = _linear_pair(frf, mode.output.name, mode.input.name)
    theta = mode.parameter_vector()
    covariance = mode.covariance
    two_pi = 2.0 * np.pi

    if k_dyn_from == "model":
        def k_dyn_of(t: NDArray[np.float64]) -> float:
            return 1.0 / abs(_model_receptance_at_resonance(t))

        k_dyn = k_dyn_of(theta)
        k_dyn_std = _propagate(k_dyn_of, theta, covariance)
        noise_rel2 = 0.0
    else:
        receptance = pair.to(FRFQuantity.RECEPTANCE)

        def k_dyn_of(t: NDArray[np.float64]) -> float:
            return dynamic_stiffness_at(pair, float(t[0]))

        k_dyn = k_dyn_of(theta)
        line = int(np.argmin(np.abs(receptance.freq - mode.f_n)))
        sigma = _modal.noise_std(receptance.values[0, 0])[line]
        # magnitude noise of a complex Gaussian: half the power, relative to |X/F|
        noise_rel2 = 0.5 * (sigma * k_dyn) ** 2
        k_dyn_std = float(np.hypot(_propagate(k_dyn_of, theta, covariance),
                                   k_dyn * np.sqrt(noise_rel2)))

    def k_static_of(t: NDArray[np.float64]) -> float:
        return float(k_dyn_of(t) / (2.0 * t[1]))

    def c_equiv_of(t: NDArray[np.float64]) -> float:
        return float(k_dyn_of(t) / (two_pi * t[0]))

    def k_modal_of(t: NDArray[np.float64]) -> float:
        return float((two_pi * t[0]) ** 2 / abs(complex(t[2], t[3])))

    k_static = static_stiffness(k_dyn, mode.zeta)
    c_equiv = equivalent_damping(k_static, mode.zeta, mode.omega_n)
    # the FRF noise at the line enters K_Dyn, K_St and C alike (relative)
    k_static_std = float(np.hypot(_propagate(k_static_of, theta, covariance),
                                  k_static * np.sqrt(noise_rel2)))
    c_equiv_std = float(np.hypot(_propagate(c_equiv_of, theta, covariance),
                                 c_equiv * np.sqrt(noise_rel2)))
    return PodStiffness(
        pod_length=length,
        f_n=mode.f_n,
        zeta=mode.zeta,
        f_n_std=mode.f_n_std,
        zeta_std=mode.zeta_std,
        k_dyn=k_dyn,
        k_dyn_std=k_dyn_std,
        k_static=k_static,
        k_static_std=k_static_std,
        c_equiv=c_equiv,
        c_equiv_std=c_equiv_std,
        k_modal=mode.modal_stiffness,
        k_modal_std=_propagate(k_modal_of, theta, covariance),
        k_dyn_from=k_dyn_from,
        mode=mode,
    )
