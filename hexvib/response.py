"""Harmonic response of the platform to forces and moments given in ``{P}`` (paper eqs 10-12).

Load: a force ``F_p`` applied at a point ``a_p`` of the platform and a moment ``M_p``, both
with components in ``{P}``. About the ``{P}`` origin, in ``{W}`` axes, they are the
generalised force of eq. (10)::

    F_V = [R F_p ; R (M_p + a_p x F_p)] = B [F_p ; M_p],   B = [[R, 0], [R [a_p]x, R]]

Sign (documented choice): ``F_p``, ``M_p`` act *on the platform*, so ``F_V = +B w``. The paper
writes ``-R F_mac``: its ``F_mac`` is the machining force on the tool, whose reaction loads the
workpiece and platform. The sign flips every phase by 180 deg and changes no amplitude. The
paper's ``r`` in ``r x F_mac`` is the load point; it is written here as ``a_p`` in ``{P}`` and
rotated with the rest, which is what ``R (M + r x F)`` means when ``r`` is taken in ``{P}``.

Complex amplitudes follow :mod:`modalid.frf`: ``x(t) = Re(X exp(j omega t))`` for
``f(t) = Re(F exp(j omega t))`` and ``X = (K_V - omega^2 M_V + j omega C_V)^-1 F_V``. A load
``F sin(omega t)`` (eq. 12) is ``Re(-j F exp(j omega t))``; its response is
``Im(X exp(j omega t))`` with the same ``X = H F``.

Fast evaluation: :class:`ComplexModes` diagonalises the first-order (12-state) system once
per pose, ``H(omega) = sum_r v_r w_r^T / (j omega - lambda_r)``; a response to a fixed load
then costs one (6, 12) x (12, n_freq) product, evaluated in frequency chunks of bounded
memory. :func:`harmonic_response` can also solve directly, frequency by frequency (batched).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hexvib.damping import hysteretic_poles
from hexvib.errors import HexvibInputError
from hexvib.inertia import cross_matrix
from hexvib.model import DOFS, PlatformModel
from modalid.frf import FRF, FRFQuantity
from modalid.records import Channel, Source
from modalid.units import Quantity

__all__ = [
    "DOF_CHANNELS",
    "LOAD_CHANNELS",
    "ComplexModes",
    "SteadyState",
    "harmonic_response",
    "integrate_steady_state",
    "load_matrix",
    "response_to_load",
]

DOF_CHANNELS: tuple[Channel, ...] = tuple(
    Channel(name, Quantity.DISPLACEMENT if name.startswith("u_") else Quantity.ANGLE,
            direction=("+" if name.startswith("u_") else "+R") + name[-1].upper())
    for name in DOFS
)
"""FRF outputs: the platform DOFs (displacement [m] for ``u_*``, angle [rad] for ``theta_*``)."""

LOAD_CHANNELS: tuple[Channel, ...] = tuple(
    Channel(name, Quantity.FORCE if name.startswith("F") else Quantity.MOMENT,
            direction=("+" if name.startswith("F") else "+R") + name[-1].upper())
    for name in ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
)
"""FRF inputs: force [N] at the load point and moment [N m], components in ``{P}``."""

_CHUNK = 1 << 15


def _vector3(value: ArrayLike, name: str) -> NDArray[np.float64]:
    array = np.asarray(value, dtype=np.float64)
    if array.shape != (3,) or not np.all(np.isfinite(array)):
        raise HexvibInputError(f"{name} must be 3 finite numbers, got {value!r}")
    return array


def _frequencies(freq: ArrayLike) -> NDArray[np.float64]:
    values = np.atleast_1d(np.asarray(freq, dtype=np.float64))
    if values.ndim != 1 or not np.all(np.isfinite(values)) or np.any(values < 0):
        raise HexvibInputError("freq must be a 1-D array of finite frequencies >= 0 Hz")
    return values


def _single(model: PlatformModel) -> None:
    if model.shape != ():
        raise HexvibInputError(
            f"a harmonic response needs a model at one pose, got a batch of shape {model.shape}"
        )


def load_matrix(rotation: ArrayLike, point_p: ArrayLike = (0.0, 0.0, 0.0)) -> NDArray[np.float64]:
    """``B`` (6, 6) with ``F_V = B [F_p; M_p]`` (module docstring).

    Parameters
    ----------
    rotation : array_like, shape (3, 3)
        ``R`` of the pose.
    point_p : array_like, shape (3,)
        Load point ``a_p`` in ``{P}`` [m].
    """
    r = np.asarray(rotation, dtype=np.float64)
    b = np.zeros((6, 6))
    b[:3, :3] = r
    b[3:, 3:] = r
    b[3:, :3] = r @ cross_matrix(_vector3(point_p, "point_p"))
    return b


@dataclass(frozen=True, slots=True)
class ComplexModes:
    """Complex modes of the damped first-order system at one pose.

    Parameters
    ----------
    poles : ndarray of complex, shape (12,)
        Eigenvalues ``lambda_r`` of ``[[0, I], [-M^-1 K, -M^-1 C]]`` [rad/s].
    residues : ndarray of complex, shape (12, 6, 6)
        ``v_r w_r^T``: DOF response per generalised force ``F_V`` (``{W}`` axes, about the
        ``{P}`` origin) of each pole.
    """

    poles: NDArray[np.complex128]
    residues: NDArray[np.complex128]

    @classmethod
    def from_model(cls, model: PlatformModel) -> ComplexModes:
        """Diagonalise the state matrix of a single-pose model (``numpy.linalg.eig``).

        A hysteretic model's poles and residues come from its complex eigenproblem
        (:func:`hexvib.damping.hysteretic_poles`).
        """
        _single(model)
        if model.loss_factor is not None:
            return cls(*hysteretic_poles(model))
        m_inv = np.linalg.inv(model.mass)
        state = np.zeros((12, 12))
        state[:6, 6:] = np.eye(6)
        state[6:, :6] = -m_inv @ model.stiffness
        state[6:, 6:] = -m_inv @ model.damping
        poles, right = np.linalg.eig(state)
        left = np.linalg.inv(right)
        residues = right[:6, :, None].transpose(1, 0, 2) * (left[:, 6:] @ m_inv)[:, None, :]
        return cls(poles, residues)

    def receptance(self, freq: ArrayLike) -> NDArray[np.complex128]:
        """``H(omega)`` (6, 6, n_freq): DOF response per generalised force ``F_V``."""
        omega = 2.0 * np.pi * _frequencies(freq)
        inverse = 1.0 / (1j * omega[None, :] - self.poles[:, None])
        return np.einsum("rij,rk->ijk", self.residues, inverse)

    def response(self, freq: ArrayLike, load_v: ArrayLike) -> NDArray[np.complex128]:
        """``H(omega) F_V`` (6, n_freq) for one generalised force ``F_V`` (6,) (complex ok).

        Evaluated in chunks of 32768 frequencies, so memory stays bounded for any length.
        """
        omega = 2.0 * np.pi * _frequencies(freq)
        load = np.asarray(load_v, dtype=np.complex128)
        if load.shape != (6,):
            raise HexvibInputError(f"load_v must have 6 components, got shape {load.shape}")
        projected = (self.residues @ load).T  # (6 dof, 12 poles)
        out = np.empty((6, omega.size), dtype=np.complex128)
        for start in range(0, omega.size, _CHUNK):
            stop = start + _CHUNK
            out[:, start:stop] = projected @ (
                1.0 / (1j * omega[None, start:stop] - self.poles[:, None]))
        return out


def _direct(model: PlatformModel, freq: NDArray[np.float64], rhs: NDArray[np.complex128]
            ) -> NDArray[np.complex128]:
    """``(K - omega^2 M + j omega C)^-1 rhs`` for rhs (6, k), result (6, k, n_freq)."""
    omega = 2.0 * np.pi * freq
    out = np.empty((6, rhs.shape[1], freq.size), dtype=np.complex128)
    for start in range(0, freq.size, 4096):
        w = omega[start:start + 4096, None, None]
        dynamic = model.stiffness - w**2 * model.mass + 1j * w * model.damping
        if model.loss_factor is not None:
            dynamic = dynamic + 1j * model.structural_damping
        out[:, :, start:start + 4096] = np.moveaxis(
            np.linalg.solve(dynamic, np.broadcast_to(rhs, (w.shape[0], *rhs.shape))), 0, -1)
    return out


def harmonic_response(
    model: PlatformModel,
    freq: ArrayLike,
    *,
    point_p: ArrayLike = (0.0, 0.0, 0.0),
    method: Literal["modal", "direct"] = "modal",
) -> FRF:
    """Receptance of the platform DOFs to load components in ``{P}``, as an FRF.

    Parameters
    ----------
    model : PlatformModel
        The model at one pose.
    freq : array_like, shape (n_freq,)
        Frequencies [Hz], strictly increasing, >= 0.
    point_p : array_like, shape (3,)
        Point of the platform where the force acts, in ``{P}`` [m]; the moments act about the
        whole body and need no point.
    method : {"modal", "direct"}
        ``"modal"`` sums the 12 complex modes (:class:`ComplexModes`); ``"direct"`` solves
        ``(K - omega^2 M + j omega C) X = F_V`` at each frequency. They agree to ~1e-12.

    Returns
    -------
    FRF
        ``values[o, i, k]``: DOF ``o`` (:data:`DOF_CHANNELS`, [m] or [rad]) per load component
        ``i`` (:data:`LOAD_CHANNELS`, [N] or [N m]) at ``freq[k]``; receptance, estimator
        ``"model"``; ``source.settings`` records the pose, load point and method.

    Examples
    --------
    >>> from hexvib.geometry import HexapodGeometry
    >>> from hexvib.inertia import PlatformInertia
    >>> from hexvib.pose import Pose
    >>> from modalid.podtable import PodTable
    >>> model = PlatformModel.at_pose(HexapodGeometry.paper(), Pose.from_mm_deg(0, 0, 930),
    ...                               PodTable.paper_table1(), PlatformInertia.paper_default())
    >>> frf = harmonic_response(model, [0.0, 100.0])
    >>> frf.values.shape, frf.output_names[0], frf.input_names[0]
    ((6, 6, 2), 'u_x', 'Fx')
    """
    _single(model)
    frequencies = _frequencies(freq)
    b = load_matrix(model.rotation, point_p).astype(np.complex128)
    if method == "modal":
        h = ComplexModes.from_model(model).receptance(frequencies)
        values = np.einsum("ijk,jl->ilk", h, b)
    elif method == "direct":
        values = _direct(model, frequencies, b)
    else:
        raise HexvibInputError(f"unknown method {method!r} (use 'modal' or 'direct')")
    settings = {
        "model": "hexvib platform, eq. (10)",
        "pose_mm_deg": model.pose.to_mm_deg().tolist(),
        "point_p": np.asarray(point_p, dtype=np.float64).tolist(),
        "mass_kg": model.inertia.mass,
        "mass_form": model.mass_form,
        "method": method,
        "damping": model.damping_model,
        "load_frame": "{P}",
        "output_frame": "{W}",
    }
    return FRF(
        freq=frequencies,
        values=values,
        quantity=FRFQuantity.RECEPTANCE,
        outputs=DOF_CHANNELS,
        inputs=LOAD_CHANNELS,
        estimator="model",
        source=Source(settings=settings),
    )


def response_to_load(
    frf_or_model: FRF | PlatformModel,
    freq: ArrayLike,
    force_p: ArrayLike,
    moment_p: ArrayLike = (0.0, 0.0, 0.0),
    point_p: ArrayLike = (0.0, 0.0, 0.0),
) -> NDArray[np.complex128]:
    """Complex DOF amplitudes (6, n_freq) for a force at ``point_p`` and a moment, in ``{P}``.

    Parameters
    ----------
    frf_or_model : FRF or PlatformModel
        An FRF from :func:`harmonic_response` (its ``freq`` must equal ``freq``), or a model
        at one pose (fast modal evaluation, any number of frequencies).
    freq : array_like, shape (n_freq,)
        Frequencies [Hz], >= 0.
    force_p : array_like, shape (3,)
        Force amplitude in ``{P}`` [N], complex allowed (phase).
    moment_p : array_like, shape (3,)
        Moment amplitude in ``{P}`` [N m].
    point_p : array_like, shape (3,)
        Force application point in ``{P}`` [m].

    Returns
    -------
    ndarray of complex, shape (6, n_freq)
        Amplitudes of :data:`~hexvib.model.DOFS` [m, rad].
    """
    frequencies = _frequencies(freq)
    force = np.asarray(force_p, dtype=np.complex128)
    moment = np.asarray(moment_p, dtype=np.complex128)
    if force.shape != (3,) or moment.shape != (3,):
        raise HexvibInputError("force_p and moment_p must have 3 components each")
    if not (np.all(np.isfinite(force)) and np.all(np.isfinite(moment))):
        raise HexvibInputError(f"force_p {force.tolist()} N and moment_p {moment.tolist()} N m "
                               "must be finite")
    point = _vector3(point_p, "point_p")
    if isinstance(frf_or_model, PlatformModel):
        _single(frf_or_model)
        load_v = load_matrix(frf_or_model.rotation, point) @ np.concatenate([force, moment])
        return ComplexModes.from_model(frf_or_model).response(frequencies, load_v)
    frf = frf_or_model
    if tuple(frf.input_names) != tuple(ch.name for ch in LOAD_CHANNELS) or tuple(
            frf.output_names) != DOFS:
        raise HexvibInputError("the FRF is not a platform receptance from harmonic_response")
    if frf.freq.shape != frequencies.shape or not np.allclose(frf.freq, frequencies,
                                                              rtol=1e-12, atol=0):
        raise HexvibInputError("freq differs from the FRF's frequency axis")
    frf_point = np.asarray(
        frf.source.settings.get("point_p", (0.0, 0.0, 0.0)) if frf.source else (0.0, 0.0, 0.0),
        dtype=np.float64,
    )
    # a force at point_p equals the same force at the FRF's point plus a moment
    wrench = np.concatenate([force, moment + np.cross(point - frf_point, force)])
    return np.einsum("ijk,j->ik", frf.values, wrench)


@dataclass(frozen=True, slots=True)
class SteadyState:
    """Steady state of a time integration under ``F_V sin(omega t)``.

    Parameters
    ----------
    amplitude : ndarray of complex, shape (6,)
        ``X`` with ``x(t) = Im(X exp(j omega t))`` in the last fitted periods [m, rad].
    t_end : float
        Integrated time [s].
    n_evaluations : int
        Right-hand-side evaluations.
    """

    amplitude: NDArray[np.complex128]
    t_end: float
    n_evaluations: int


def integrate_steady_state(
    model: PlatformModel,
    freq: float,
    force_p: ArrayLike,
    moment_p: ArrayLike = (0.0, 0.0, 0.0),
    point_p: ArrayLike = (0.0, 0.0, 0.0),
    *,
    settle: float = 1e-6,
    n_fit_periods: int = 4,
    method: str = "RK45",
    rtol: float = 1e-9,
    atol_scale: float = 1e-9,
    t_max: float = 120.0,
) -> SteadyState:
    """The paper's method: integrate eq. (12) from rest until the transient has died out.

    ``M x'' + C x' + K x = F_V sin(omega t)`` is integrated with ``scipy.integrate.solve_ivp``
    (``RK45`` = MATLAB's ode45, the paper's solver). The free transient decays at least as
    ``exp(-sigma t)`` with ``sigma = min_r(-Re lambda_r)``, so the run lasts
    ``ln(1 / settle) / sigma`` plus ``n_fit_periods`` periods, over which ``a cos + b sin`` is
    fitted by least squares to give ``X = b + j a``.

    Parameters
    ----------
    model : PlatformModel
        The model at one pose.
    freq : float
        Load frequency [Hz], > 0.
    force_p, moment_p, point_p : array_like, shape (3,)
        Load amplitude in ``{P}`` [N, N m] and force point [m], as :func:`response_to_load`.
    settle : float
        Remaining relative transient at the start of the fit window.
    n_fit_periods : int
        Periods used for the amplitude fit.
    method, rtol : str, float
        ``solve_ivp`` method and relative tolerance.
    atol_scale : float
        Absolute tolerance relative to the static response ``|K^-1 F_V|``.
    t_max : float
        Longest allowed integration [s]; a longer one raises :class:`HexvibInputError`.
    """
    from scipy.integrate import solve_ivp  # only this solve needs it (0.3 s to import)

    _single(model)
    if model.loss_factor is not None:
        raise HexvibInputError("a hysteretic model has no time integration (it is not causal): "
                               "use harmonic_response")
    if not (np.isfinite(freq) and freq > 0):
        raise HexvibInputError(f"freq must be > 0 Hz, got {freq!r}")
    load_v = load_matrix(model.rotation, point_p) @ np.concatenate(
        [_vector3(force_p, "force_p"), _vector3(moment_p, "moment_p")])
    poles = ComplexModes.from_model(model).poles
    sigma = float(np.min(-poles.real))
    omega = 2.0 * np.pi * float(freq)
    period = 2.0 * np.pi / omega
    t_fit = n_fit_periods * period
    t_end = np.log(1.0 / settle) / sigma + t_fit
    if t_end > t_max:
        raise HexvibInputError(
            f"reaching steady state needs {t_end:.3g} s of integration (> t_max = {t_max:g} s): "
            f"the slowest mode decays at {sigma:.3g} 1/s"
        )
    m_inv = np.linalg.inv(model.mass)
    a_k, a_c, f_m = m_inv @ model.stiffness, m_inv @ model.damping, m_inv @ load_v

    def rhs(t: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
        x, v = y[:6], y[6:]
        return np.concatenate([v, f_m * np.sin(omega * t) - a_k @ x - a_c @ v])

    static = np.abs(np.linalg.solve(model.stiffness, load_v))
    scale = max(float(static.max()), 1e-300)
    atol = np.concatenate([np.maximum(static, scale * 1e-3),
                           np.maximum(static, scale * 1e-3) * max(omega, 1.0)]) * atol_scale
    t_eval = np.linspace(t_end - t_fit, t_end, 64 * n_fit_periods + 1)
    solution = solve_ivp(rhs, (0.0, t_end), np.zeros(12), method=method, t_eval=t_eval,
                         rtol=rtol, atol=atol)
    if not solution.success:
        raise HexvibInputError(f"time integration failed: {solution.message}")
    basis = np.column_stack([np.cos(omega * solution.t), np.sin(omega * solution.t)])
    coefficients, *_ = np.linalg.lstsq(basis, solution.y[:6].T, rcond=None)
    amplitude = coefficients[1] + 1j * coefficients[0]
    return SteadyState(amplitude, float(t_end), int(solution.nfev))
