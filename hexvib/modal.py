"""Natural frequencies, mode shapes, damping ratios and mode labels of the platform.

Undamped modes solve ``K_V phi = omega^2 M_V phi``; they are computed by whitening the mass,
``K~ = W^T K_V W`` with ``W^T M_V W = I``, and a symmetric eigensolver batched over poses
(``numpy.linalg.eigh`` on (..., 6, 6) arrays, no Python loop per pose). Mode shapes are
mass-normalised, ``phi^T M_V phi = 1``, columns of ``mode_shapes`` in :data:`~hexvib.model.DOFS`
order.

Damping ratios (documented choice):

``zeta``
    Modal approximation ``zeta_r = phi_r^T C_V phi_r / (2 omega_r)``: exact when ``C_V`` is
    diagonal in the undamped modes, as at poses where all pods have the same length and the
    pod table's ``C_T / K_T`` makes ``C_V`` proportional to ``K_V``; always computed.
A hysteretic model (:mod:`hexvib.damping`) reports ``zeta = phi^T D_V phi / (2 omega^2)``
and ``zeta_state_space = Im mu / (2 Re mu)`` of its complex eigenproblem (one pose).

``zeta_state_space``
    ``-Re(lambda) / |lambda|`` of the complex eigenvalues of the damped first-order system
    (12 states); exact for any damping. Computed by :func:`modal_analysis` (optional), not by
    :func:`modal_sweep`. Eigenvalues are paired with undamped modes in order of ``|lambda|``,
    which is the order of ``omega`` for the light damping of the pods (zeta ~ 1e-3).

Labels: each mode is named after the DOF holding the largest share of its kinetic energy,
``e_rj = phi_rj (M_V phi_r)_j`` (the shares sum to 1): ``u_x`` -> ``"x"``, ``u_y`` -> ``"y"``,
``u_z`` -> ``"z"`` (translations), ``theta_x`` -> ``"tilt_x"``, ``theta_y`` -> ``"tilt_y"``,
``theta_z`` -> ``"torsion_z"``. Within a degenerate pair (``omega^2`` equal to a relative
``1e-9``, as the x/y pairs of a symmetric pose) the eigensolver's basis is arbitrary; it is
rotated so that the first mode of the pair carries all of the pair's motion in the
lowest-index DOF that dominates the pair and the second none of it, which aligns the pair with
the ``{W}`` axes. Each mode's largest-energy component is made positive.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from hexvib.damping import (
    DampingModel,
    check_damping_model,
    hysteretic_modal_damping,
    pod_loss_factors,
)
from hexvib.geometry import HexapodGeometry
from hexvib.inertia import MassForm, PlatformInertia
from hexvib.kinematics import NEAR_SINGULAR_GAIN, SINGULAR_CONDITION, length_scale
from hexvib.model import DOFS, PlatformModel
from hexvib.pods import PodTables
from hexvib.pose import Pose
from modalid.podtable import PodTable

__all__ = [
    "DEGENERATE_RTOL",
    "MODE_LABELS",
    "STATUS_CODES",
    "ModalResult",
    "ModeLabel",
    "modal_analysis",
    "modal_sweep",
]

DEGENERATE_RTOL = 1e-9
"""Relative gap of ``omega^2`` below which two modes count as a degenerate pair."""


class ModeLabel(StrEnum):
    """Dominant motion of a mode (module docstring)."""

    X = "x"
    Y = "y"
    Z = "z"
    TILT_X = "tilt_x"
    TILT_Y = "tilt_y"
    TORSION_Z = "torsion_z"


MODE_LABELS: tuple[ModeLabel, ...] = tuple(ModeLabel)
"""Label of the DOF with the same index in :data:`~hexvib.model.DOFS`."""

_LABEL_ARRAY = np.array([label.value for label in MODE_LABELS])

STATUS_CODES = {
    0: "ok",
    1: "pod length outside the geometry's allowed range",
    2: "pod length outside the pod table's tested range",
    3: "singular pose",
    4: "near-singular pose (error gain above kinematics.NEAR_SINGULAR_GAIN)",
    5: "joint angle beyond the geometry's limit",
}
"""Meaning of :attr:`ModalResult.status`."""


@dataclass(frozen=True, slots=True)
class ModalResult:
    """Modes of the platform at one pose or a batch of poses (batch shape ``...``).

    Parameters
    ----------
    f_n : ndarray, shape (..., 6)
        Undamped natural frequencies [Hz], ascending; NaN where ``valid`` is False.
    mode_shapes : ndarray, shape (..., 6, 6)
        Mass-normalised mode shapes, ``mode_shapes[..., :, r]`` is mode ``r`` over
        :data:`~hexvib.model.DOFS` [m / sqrt(kg m^2) units per DOF].
    zeta : ndarray, shape (..., 6)
        Modal-approximation damping ratios [1] (module docstring).
    energy : ndarray, shape (..., 6, 6)
        Kinetic-energy share ``energy[..., r, j]`` of DOF ``j`` in mode ``r`` [1].
    labels : ndarray of str, shape (..., 6)
        :class:`ModeLabel` values, by dominant kinetic energy.
    zeta_state_space : ndarray, shape (..., 6), optional
        Damping ratios from the complex eigenvalues [1].
    status : ndarray of int8, shape (...)
        0 where the modes are valid, else a code of :data:`STATUS_CODES`.
    """

    f_n: NDArray[np.float64]
    mode_shapes: NDArray[np.float64]
    zeta: NDArray[np.float64]
    energy: NDArray[np.float64]
    labels: NDArray[np.str_]
    zeta_state_space: NDArray[np.float64] | None = None
    status: NDArray[np.int8] | None = None

    def __post_init__(self) -> None:
        batch = np.shape(self.f_n)[:-1]
        if self.status is None:
            object.__setattr__(self, "status", np.zeros(batch, dtype=np.int8))
        for name in ("f_n", "mode_shapes", "zeta", "energy", "labels", "zeta_state_space",
                     "status"):
            value = getattr(self, name)
            if value is not None:
                array = np.asarray(value).view()
                array.setflags(write=False)
                object.__setattr__(self, name, array)

    @property
    def dofs(self) -> tuple[str, ...]:
        """DOF names of the mode-shape rows."""
        return DOFS

    @property
    def shape(self) -> tuple[int, ...]:
        """Batch shape."""
        return tuple(self.f_n.shape[:-1])

    @property
    def valid(self) -> NDArray[np.bool_]:
        """Mask of the poses with valid modes, shape ``...``."""
        assert self.status is not None
        return np.asarray(self.status == 0)

    @property
    def omega(self) -> NDArray[np.float64]:
        """Undamped natural angular frequencies ``2 pi f_n`` [rad/s]."""
        return 2.0 * np.pi * self.f_n

    def frequency_of(self, label: ModeLabel | str) -> NDArray[np.float64]:
        """Frequency [Hz] of the lowest mode with ``label`` at each pose (NaN if none).

        Returns an array of the batch shape (a 0-d array for one pose).
        """
        wanted = ModeLabel(label).value
        hit = self.labels == wanted
        first = np.argmax(hit, axis=-1)
        values = np.take_along_axis(self.f_n, first[..., None], axis=-1)[..., 0]
        return np.where(np.any(hit, axis=-1), values, np.nan)


# -- the shared eigen-pipeline ----------------------------------------------------------
def _align_degenerate(
    omega2: NDArray[np.float64],
    phi: NDArray[np.float64],
    m_phi: NDArray[np.float64],
    pod_motion: NDArray[np.float64],
) -> None:
    """Rotate degenerate pairs in place (module docstring).

    ``phi``, ``m_phi = M phi`` and ``pod_motion = J^-1 phi`` are (..., 6, 6) with modes along
    the last axis; the same rotation is applied to all three.
    """
    for k in range(5):
        close = (omega2[..., k + 1] - omega2[..., k]) <= DEGENERATE_RTOL * np.abs(
            omega2[..., k + 1]
        )
        if not np.any(close):
            continue
        a, b = phi[..., :, k], phi[..., :, k + 1]
        ma, mb = m_phi[..., :, k], m_phi[..., :, k + 1]
        energy = a * ma + b * mb
        top = np.max(energy, axis=-1, keepdims=True)
        j_star = np.argmax(energy >= top * (1 - 1e-6), axis=-1)[..., None]
        ca = np.take_along_axis(a, j_star, axis=-1)
        cb = np.take_along_axis(b, j_star, axis=-1)
        norm = np.hypot(ca, cb)
        safe = norm > 0
        c = np.where(safe, ca / np.where(safe, norm, 1.0), 1.0)
        s = np.where(safe, cb / np.where(safe, norm, 1.0), 0.0)
        mask = close[..., None]
        for array in (phi, m_phi, pod_motion):
            first, second = array[..., :, k].copy(), array[..., :, k + 1].copy()
            array[..., :, k] = np.where(mask, c * first + s * second, first)
            array[..., :, k + 1] = np.where(mask, -s * first + c * second, second)


def _finish(
    omega2: NDArray[np.float64],
    phi: NDArray[np.float64],
    m_phi: NDArray[np.float64],
    pod_motion: NDArray[np.float64],
    c_t: NDArray[np.float64],
    status: NDArray[np.int8],
    structural: bool = False,
) -> ModalResult:
    """Align pairs, normalise signs, label, damp; NaN where ``status != 0``.

    ``pod_motion = J^-1 phi`` (..., pod, mode) gives ``phi^T C_V phi = sum_i c_i
    pod_motion_i^2`` without forming ``C_V``; with ``structural``, ``c_t`` holds
    ``eta_i K_T,i`` and ``zeta = phi^T D_V phi / (2 omega^2)`` (:mod:`hexvib.damping`).
    """
    _align_degenerate(omega2, phi, m_phi, pod_motion)
    energy = np.ascontiguousarray(np.swapaxes(phi * m_phi, -1, -2))  # (..., mode, dof)
    dominant = np.argmax(energy, axis=-1)  # (..., mode)
    sign = np.sign(np.take_along_axis(np.swapaxes(phi, -1, -2), dominant[..., None],
                                      axis=-1)[..., 0])
    sign = np.where(sign == 0, 1.0, sign)
    phi = phi * sign[..., None, :]
    omega = np.sqrt(np.maximum(omega2, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta = np.sum(pod_motion**2 * c_t[..., :, None], axis=-2) / (
            2.0 * (omega**2 if structural else omega))
    bad = status != 0
    if np.any(bad):
        omega = np.where(bad[..., None], np.nan, omega)
        zeta = np.where(bad[..., None], np.nan, zeta)
        phi = np.where(bad[..., None, None], np.nan, phi)
        energy = np.where(bad[..., None, None], np.nan, energy)
    labels = np.where(bad[..., None], "", _LABEL_ARRAY[dominant])
    return ModalResult(
        f_n=omega / (2.0 * np.pi),
        mode_shapes=phi,
        zeta=zeta,
        energy=energy,
        labels=labels,
        status=status,
    )


def _state_space_zeta(model: PlatformModel) -> NDArray[np.float64]:
    """``-Re(lambda)/|lambda|`` of the 6 complex eigenvalues with Im > 0, by ``|lambda|``."""
    m_inv = np.linalg.inv(model.mass)
    batch = model.shape
    a = np.zeros((*batch, 12, 12))
    a[..., :6, 6:] = np.eye(6)
    a[..., 6:, :6] = -m_inv @ model.stiffness
    a[..., 6:, 6:] = -m_inv @ model.damping
    poles = np.linalg.eigvals(a)
    upper = np.where(poles.imag > 0, poles, np.nan + 0j)
    order = np.argsort(np.where(np.isnan(upper.real), np.inf, np.abs(upper)), axis=-1)[..., :6]
    chosen = np.take_along_axis(upper, order, axis=-1)
    return np.asarray(-chosen.real / np.abs(chosen))


def modal_analysis(model: PlatformModel, *, state_space: bool = True) -> ModalResult:
    """Modes of an assembled :class:`~hexvib.model.PlatformModel` (one pose or a batch).

    Parameters
    ----------
    model : PlatformModel
        ``M_V``, ``C_V``, ``K_V`` at the pose(s).
    state_space : bool
        Also compute ``zeta_state_space`` from the complex eigenvalues.

    Returns
    -------
    ModalResult

    Examples
    --------
    >>> from hexvib.geometry import HexapodGeometry
    >>> from hexvib.inertia import PlatformInertia
    >>> model = PlatformModel.at_pose(HexapodGeometry.paper(), Pose.from_mm_deg(0, 0, 930),
    ...                               PodTable.paper_table1(), PlatformInertia.paper_default())
    >>> modes = modal_analysis(model)
    >>> modes.labels.tolist()[:2], round(float(modes.f_n[0]), 1)
    (['x', 'y'], 112.5)
    """
    chol = np.linalg.cholesky(model.mass)
    chol_inv = np.linalg.inv(chol)
    k_tilde = chol_inv @ model.stiffness @ np.swapaxes(chol_inv, -1, -2)
    omega2, psi = np.linalg.eigh(0.5 * (k_tilde + np.swapaxes(k_tilde, -1, -2)))
    phi = np.swapaxes(chol_inv, -1, -2) @ psi
    m_phi = chol @ psi
    status = np.where(omega2[..., 0] > 0, 0, 3).astype(np.int8)
    pod_motion = model.inv_jacobian @ phi
    result = _finish(omega2, phi, m_phi, pod_motion, model.c_t, status)
    zeta, zeta_complex = result.zeta, None
    if model.loss_factor is not None:
        zeta, zeta_complex = hysteretic_modal_damping(model, result.mode_shapes, result.f_n)
    if not state_space:
        return result if model.loss_factor is None else ModalResult(
            f_n=result.f_n, mode_shapes=result.mode_shapes, zeta=zeta, energy=result.energy,
            labels=result.labels, status=result.status)
    zeta_ss = _state_space_zeta(model) if model.loss_factor is None else zeta_complex
    return ModalResult(
        f_n=result.f_n,
        mode_shapes=result.mode_shapes,
        zeta=zeta,
        energy=result.energy,
        labels=result.labels,
        zeta_state_space=zeta_ss,
        status=result.status,
    )


def _inverse_sqrt(matrix: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Symmetric ``M^-1/2`` and ``M^1/2`` of a positive definite matrix."""
    values, vectors = np.linalg.eigh(matrix)
    return (vectors / np.sqrt(values)) @ vectors.T, (vectors * np.sqrt(values)) @ vectors.T


def modal_sweep(
    geometry: HexapodGeometry,
    pose: Pose,
    pods: PodTable | PodTables,
    inertia: PlatformInertia,
    *,
    mass_form: MassForm = "paper",
    extrapolate: bool = False,
    max_condition: float = SINGULAR_CONDITION,
    max_gain: float | None = NEAR_SINGULAR_GAIN,
    damping: DampingModel = "viscous",
    loss_factor: float | None = None,
) -> ModalResult:
    """Undamped modes and modal damping at many poses at once, masking unusable poses.

    Vectorised over the pose batch: no Python loop per pose. The mass is whitened once per
    inertia: with ``T = diag(R, R)``, ``M_V(R) = T M_P T^T`` for the constant ``M_P`` of
    :meth:`~hexvib.inertia.PlatformInertia.mass_matrix_platform`, so ``W = T M_P^-1/2``
    whitens every pose and ``K~ = (J^-1 T M_P^-1/2)^T K_T (J^-1 T M_P^-1/2)``; the rows of
    ``J^-1 T`` are ``[(R^T n_i)^T, (p_i x R^T n_i)^T]``.

    Parameters
    ----------
    geometry, pose, pods, inertia, mass_form, extrapolate
        As :meth:`~hexvib.model.PlatformModel.at_pose`; ``pose`` is usually a batch.
    max_condition : float
        A pose is marked singular (status 3) when ``omega_min^2 / omega_max^2`` of ``K~`` is
        below ``1 / max_condition^2`` (the sweep does not form ``cond(J^-1)``, which would
        cost as much as the eigensolver).
    max_gain : float or None
        A pose is marked near singular (status 4) when its
        :func:`~hexvib.kinematics.error_gain` exceeds ``max_gain`` (None: not checked).
    damping, loss_factor
        Damping model, as :meth:`~hexvib.model.PlatformModel.at_pose`; ``zeta`` is its
        modal approximation (module docstring).

    Returns
    -------
    ModalResult
        ``zeta_state_space`` is None. Poses whose pods leave ``geometry.pod_length_range``
        (status 1), whose joints pass the geometry's joint-angle limits (status 5), whose pods
        leave the pod table's range (status 2, unless ``extrapolate``), that are singular
        (status 3) or near singular (status 4) hold NaN, and empty labels: they are never
        dropped.
    """
    platform = geometry.platform_joints
    rotated = bool(np.any(pose.angles != 0.0))
    rotation = pose.rotation
    if rotated:
        vectors = (pose.position[..., None, :] + np.swapaxes(rotation @ platform.T, -1, -2)
                   - geometry.base_joints)
    else:
        vectors = pose.position[..., None, :] + (platform - geometry.base_joints)
    lengths = np.sqrt(np.sum(vectors * vectors, axis=-1))
    # rows of J^-1 T: [(R^T n_i)^T, (p_i x R^T n_i)^T]; (l_i^T R) = (R^T l_i)^T
    directions_p = (vectors @ rotation if rotated else vectors) / lengths[..., None]
    j_p = np.concatenate([directions_p, np.cross(platform, directions_p)], axis=-1)

    low, high = geometry.pod_length_range
    status = np.zeros(pose.shape, dtype=np.int8)
    status[np.any((lengths < low) | (lengths > high), axis=-1)] = 1
    if geometry.universal_joint_limit is not None:
        beyond = np.any(vectors[..., 2] < lengths * np.cos(geometry.universal_joint_limit),
                        axis=-1)
        status[(status == 0) & beyond] = 5
    if geometry.spherical_joint_limit is not None:
        beyond = np.any(directions_p[..., 2] < np.cos(geometry.spherical_joint_limit), axis=-1)
        status[(status == 0) & beyond] = 5
    table_low, table_high = pods.length_range
    if not extrapolate:
        outside = np.any((lengths < table_low - 1e-12) | (lengths > table_high + 1e-12), axis=-1)
        status[(status == 0) & outside] = 2
        clipped = np.clip(lengths, table_low, table_high)
    else:
        clipped = lengths
    k_t = np.asarray(pods.k_t_at(clipped, extrapolate=extrapolate))
    c_t = np.asarray(pods.c_t_at(clipped, extrapolate=extrapolate))

    m_inv_sqrt, m_sqrt = _inverse_sqrt(inertia.mass_matrix_platform(form=mass_form))
    g = j_p @ m_inv_sqrt
    k_tilde = np.swapaxes(g * k_t[..., None], -1, -2) @ g
    omega2, psi = np.linalg.eigh(k_tilde)
    singular = omega2[..., 0] <= omega2[..., -1] / max_condition**2
    status[(status == 0) & singular] = 3
    if max_gain is not None and np.any(status == 0):
        # error gain 1 / sigma_min(J~^-1), at the poses still valid; J^-1 T has the singular
        # values of J^-1, and the rotation scaling commutes with T = diag(R, R)
        valid = status == 0
        scaled = j_p[valid] * np.array([1.0, 1.0, 1.0, *([1.0 / length_scale(geometry)] * 3)])
        smallest = np.linalg.eigvalsh(np.swapaxes(scaled, -1, -2) @ scaled)[..., 0]
        status[valid] = np.where(smallest < 1.0 / max_gain**2, 4, 0)

    phi = m_inv_sqrt @ psi  # mode shapes in {P} axes
    m_phi = m_sqrt @ psi
    if rotated:
        phi = np.concatenate([rotation @ phi[..., :3, :], rotation @ phi[..., 3:, :]], axis=-2)
        m_phi = np.concatenate([rotation @ m_phi[..., :3, :], rotation @ m_phi[..., 3:, :]],
                               axis=-2)
    pod_motion = g @ psi  # J^-1 phi = (J^-1 T)(M_P^-1/2 psi)
    if check_damping_model(damping) == "hysteretic":
        structural = pod_loss_factors(pods, clipped, loss_factor) * k_t
        return _finish(omega2, phi, m_phi, pod_motion, structural, status, structural=True)
    return _finish(omega2, phi, m_phi, pod_motion, c_t, status)
