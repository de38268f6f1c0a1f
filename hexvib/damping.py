"""Damping model of the platform: viscous (the paper's) or hysteretic (structural).

``"viscous"`` (default, the paper's)
    Each pod is a dashpot ``C_T(L)``: ``C_V = J^-T C_T J^-1`` and the equation of motion
    ``M u'' + C_V u' + K_V u = F`` (:mod:`hexvib.model`). A pod test's damping ratio
    ``zeta`` read at the pod's mode (~2.4 kHz) gives ``C_T = 2 zeta K_T / omega_pod``: carried
    down to the platform's 75-220 Hz modes, the damping force falls with frequency and the
    platform modes get ``zeta`` of order ``zeta_pod f_platform / f_pod``.
``"hysteretic"``
    Each pod has a complex stiffness ``K_T (1 + j eta)`` with a frequency-independent loss
    factor ``eta``. From the pod test, ``eta = 2 zeta`` (the two models agree at the pod's
    resonance, where ``c omega = eta k``), interpolated linearly in pod length from the pod
    table's ``zeta`` column and held at the end values beyond the tested lengths; or one
    ``loss_factor`` for every pod. In the frequency domain
    ``(K_V + j D_V - omega^2 M_V) X = F`` with ``D_V = J^-T diag(eta_i K_T,i) J^-1``.
    ``C_V`` and ``c_t`` of such a model are zero. For equal loss factors ``D_V = eta K_V``
    (proportional structural damping) and every mode has the equivalent ``zeta = eta / 2``.

Modal damping of the hysteretic model. The complex eigenproblem
``(K_V + j D_V) v = mu M_V v`` gives ``mu_r = omega_r^2 (1 + j eta_r)``; the mode's
equivalent damping ratio is ``eta_r / 2 = Im mu_r / (2 Re mu_r)`` (``zeta_state_space`` of
:func:`hexvib.modal.modal_analysis`), and its modal approximation
``phi_r^T D_V phi_r / (2 omega_r^2)`` for mass-normalised undamped modes (``zeta``).

Receptance. ``H(omega) = sum_r v_r w_r^T / (mu_r - omega^2)`` with ``W = V^-1 M^-1``. The
identity ``1 / (mu - omega^2) = (1 / 2s) (-j / (j omega - j s) + j / (j omega + j s))``,
``s = sqrt(mu)``, holds at every real ``omega``, so the hysteretic receptance is written
exactly in the pole-residue form of :class:`hexvib.response.ComplexModes` with the 12 poles
``+-j s_r``: the harmonic response, the milling steady state and the chatter solution take
it unchanged. The upper poles ``j s_r`` carry the resonances: ``Im = Re s_r`` (the damped
frequency), ``-Re / |pole| = Im s_r / |s_r| = sin(atan(eta_r) / 2)``, which is ``eta_r / 2``
to ``eta_r^2 / 8`` relative. The lower poles have a positive real part: a hysteretic model
is not causal and has no time integration (:func:`hexvib.response.integrate_steady_state`
refuses it).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import NDArray

from hexvib.errors import HexvibInputError, LossFactorError
from hexvib.pods import PodTables, as_pod_tables
from modalid.podtable import PodTable

if TYPE_CHECKING:
    from hexvib.model import PlatformModel

__all__ = [
    "DAMPING_MODELS",
    "DampingModel",
    "check_damping_model",
    "check_loss_factor",
    "hysteretic_modal_damping",
    "hysteretic_poles",
    "pod_loss_factors",
]

DampingModel = Literal["viscous", "hysteretic"]
DAMPING_MODELS: tuple[str, ...] = ("viscous", "hysteretic")
"""Damping models (module docstring); ``"viscous"`` is the default."""


def check_damping_model(value: str, where: str = "damping") -> DampingModel:
    """``value`` if it is a damping model, else HexvibInputError naming ``where``."""
    if value not in DAMPING_MODELS:
        raise HexvibInputError(f"{where}: unknown damping model {value!r} (use "
                               f"{' or '.join(repr(m) for m in DAMPING_MODELS)})")
    return value  # type: ignore[return-value]


def check_loss_factor(value: float, where: str = "loss_factor") -> float:
    """A loss factor ``0 <= eta <= 1`` [1]; LossFactorError naming ``where`` and the value."""
    eta = float(value)
    if not (np.isfinite(eta) and 0.0 <= eta <= 1.0):
        raise LossFactorError(f"{where}: loss factor {value!r} is outside [0, 1]")
    return eta


def _table_name(table: PodTable) -> str:
    return str(table.provenance.get("path", "pod table"))


def _loss_of(table: PodTable, lengths: NDArray[np.float64]) -> NDArray[np.float64]:
    if table.zeta is None:
        raise HexvibInputError(f"{_table_name(table)}: the hysteretic damping model needs the "
                               "pod table's zeta column (loss factor = 2 zeta), or a loss "
                               "factor given (--loss-factor)")
    bad = (2.0 * table.zeta < 0) | (2.0 * table.zeta > 1)
    if np.any(bad):
        row = int(np.argmax(bad))
        raise LossFactorError(
            f"{_table_name(table)}: zeta {table.zeta[row]:g} at pod length "
            f"{table.pod_length[row] * 1e3:.2f} mm gives loss factor "
            f"{2 * table.zeta[row]:g}, outside [0, 1]")
    return 2.0 * np.interp(lengths, table.pod_length, table.zeta)


def pod_loss_factors(pods: PodTable | PodTables | Sequence[PodTable],
                     lengths: NDArray[np.float64],
                     loss_factor: float | None = None) -> NDArray[np.float64]:
    """Loss factor ``eta_i`` [1] of each pod at its length, (..., 6) for lengths (..., 6) [m].

    ``loss_factor`` (checked, ``[0, 1]``) for every pod, or ``2 zeta`` of each pod's table,
    linear in pod length and held at the end rows' values beyond them (module docstring).

    Raises
    ------
    LossFactorError
        ``loss_factor`` or a table's ``2 zeta`` outside ``[0, 1]`` (names the file and value).
    HexvibInputError
        No ``loss_factor`` and a table without a ``zeta`` column.
    """
    values = np.asarray(lengths, dtype=np.float64)
    if loss_factor is not None:
        return np.full(values.shape, check_loss_factor(loss_factor))
    tables = (as_pod_tables(pods) if isinstance(pods, PodTable | PodTables)
              else PodTables(tuple(pods)))
    return np.stack([_loss_of(table, values[..., i]) for i, table in enumerate(tables.tables)],
                    axis=-1)


def _eigen(model: PlatformModel) -> tuple[NDArray[np.complex128], NDArray[np.complex128],
                                           NDArray[np.float64]]:
    """``mu`` (6,), ``V`` (6, 6) of ``M^-1 (K + j D)`` in ascending ``Re mu``, and ``M^-1``."""
    m_inv = np.linalg.inv(model.mass)
    mu, vectors = np.linalg.eig(m_inv @ (model.stiffness + 1j * model.structural_damping))
    order = np.argsort(mu.real)
    return mu[order], vectors[:, order], m_inv


def hysteretic_poles(model: PlatformModel
                     ) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    """Poles (12,) and residues (12, 6, 6) giving the hysteretic receptance exactly.

    ``H(omega) = sum_r residues[r] / (j omega - poles[r])`` (module docstring), for a
    single-pose hysteretic model.
    """
    mu, vectors, m_inv = _eigen(model)
    weights = np.linalg.inv(vectors) @ m_inv
    modal = vectors[:, None, :].transpose(2, 0, 1) * weights[:, None, :]  # (6, dof, load)
    s = np.sqrt(mu)
    poles = np.concatenate([1j * s, -1j * s])
    residues = np.concatenate([modal * (-1j / (2.0 * s))[:, None, None],
                               modal * (1j / (2.0 * s))[:, None, None]])
    return poles, residues


def hysteretic_modal_damping(model: PlatformModel, mode_shapes: NDArray[np.float64],
                             f_n: NDArray[np.float64]
                             ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """Equivalent damping ratios of a hysteretic model's modes (module docstring).

    Parameters
    ----------
    model : PlatformModel
        Hysteretic model, one pose or a batch.
    mode_shapes : ndarray, shape (..., 6, 6)
        Its mass-normalised undamped modes (columns).
    f_n : ndarray, shape (..., 6)
        Their frequencies [Hz].

    Returns
    -------
    zeta : ndarray, shape (..., 6)
        ``phi_r^T D_V phi_r / (2 omega_r^2)`` [1].
    zeta_complex : ndarray, shape (6,) or None
        ``Im mu_r / (2 Re mu_r)`` of the complex eigenproblem, in ascending ``Re mu`` (the
        order of ``f_n``) [1]; None for a batch.
    """
    omega2 = (2.0 * np.pi * f_n) ** 2
    d_phi = model.structural_damping @ mode_shapes
    zeta = np.sum(mode_shapes * d_phi, axis=-2) / (2.0 * omega2)
    if model.shape != ():
        return zeta, None
    mu, _, _ = _eigen(model)
    return zeta, mu.imag / (2.0 * mu.real)
