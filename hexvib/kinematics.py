"""Inverse kinematics and the inverse Jacobian of the hexapod (paper eqs 6-9, Appendix 2).

For pod ``i`` with base joint ``b_i`` (in ``{W}``) and platform joint ``p_i`` (in ``{P}``), at a
pose with position ``x`` and rotation ``R``:

* joint vector ``q_i = R p_i``: from the ``{P}`` origin (the platform's geometric centre) to
  the spherical joint, in ``{W}`` axes;
* pod vector ``l_i = x + q_i - b_i`` (base joint to platform joint), length ``L_i = |l_i|``,
  unit direction ``n_i = l_i / L_i``;
* inverse Jacobian ``J^-1`` with rows ``[n_i^T, (q_i x n_i)^T]``: a small motion of the
  ``{P}`` origin ``du`` and a small rotation vector ``dtheta`` (both in ``{W}``) lengthen pod
  ``i`` by ``dL_i = n_i . du + (q_i x n_i) . dtheta``. Because ``q_i`` is measured from the
  ``{P}`` origin, the moments of eq. (9) are about the geometric centre, as in the paper.

Singularity margin (``docs/hexvib_singularity.md``): with the rotations scaled by the platform
joint radius ``rho`` (:func:`length_scale`), ``J~^-1 = J^-1 diag(1, 1, 1, 1/rho, 1/rho, 1/rho)``
is dimensionless, and a pod-length error ``dL`` moves the platform by ``dx~ = J~ dL``, with
``|dx~|^2 = |du|^2 + rho^2 |dtheta|^2`` (centre and joint circle). The worst case over error
directions is the **error gain** ``G = |J~|_2 = 1 / sigma_min(J~^-1)``
(:func:`error_gain`): a pose with ``G > NEAR_SINGULAR_GAIN`` is near singular.

Joint angles (optional limits of :class:`~hexvib.geometry.HexapodGeometry`): the universal
joint's angle is that between the pod direction ``n_i`` and the base normal ``z_W``, the
spherical joint's between ``n_i`` and the platform normal ``R z_P``.

All functions are vectorised over any batch of poses (leading axes).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hexvib.errors import NearSingularPoseError, SingularPoseError, WorkspaceError
from hexvib.geometry import HexapodGeometry
from hexvib.pose import Pose
from modalid.units import MM

__all__ = [
    "NEAR_SINGULAR_GAIN",
    "SINGULAR_CONDITION",
    "PodKinematics",
    "check_near_singular",
    "check_singularity",
    "check_workspace",
    "error_gain",
    "inverse_jacobian",
    "inverse_kinematics",
    "joint_angles",
    "length_scale",
    "pod_kinematics",
]

SINGULAR_CONDITION = 1e8
"""Condition number of ``J^-1`` (2-norm) above which a pose counts as singular."""

NEAR_SINGULAR_GAIN = 10.0
"""Error gain ``G = 1 / sigma_min(J~^-1)`` above which a pose is near singular: a pod-length
error of 1 % of the mean pod length moves the platform (``|dx~|``, module docstring) by more
than 10 % of it, to first order; derivation and the equivalent condition numbers in
``docs/hexvib_singularity.md``."""



@dataclass(frozen=True, slots=True)
class PodKinematics:
    """Pod geometry at one pose or a batch of poses (batch shape ``...``).

    Parameters
    ----------
    pod_vectors : ndarray, shape (..., 6, 3)
        ``l_i``, base joint to platform joint, in ``{W}`` [m].
    pod_lengths : ndarray, shape (..., 6)
        ``L_i`` [m].
    pod_directions : ndarray, shape (..., 6, 3)
        Unit vectors ``n_i`` along the pods, pointing to the platform [1].
    joint_points : ndarray, shape (..., 6, 3)
        ``q_i = R p_i``, from the ``{P}`` origin to the platform joints, in ``{W}`` [m].
    inv_jacobian : ndarray, shape (..., 6, 6)
        Rows ``[n_i^T, (q_i x n_i)^T]``; columns act on ``(u_x, u_y, u_z)`` [m] and
        ``(theta_x, theta_y, theta_z)`` [rad].
    """

    pod_vectors: NDArray[np.float64]
    pod_lengths: NDArray[np.float64]
    pod_directions: NDArray[np.float64]
    joint_points: NDArray[np.float64]
    inv_jacobian: NDArray[np.float64]

    def condition_number(self) -> NDArray[np.float64]:
        """2-norm condition number of ``J^-1``, shape ``...`` (inf where singular)."""
        return np.asarray(np.linalg.cond(self.inv_jacobian))


def _kinematics(
    base: NDArray[np.float64],
    platform: NDArray[np.float64],
    position: NDArray[np.float64],
    rotation: NDArray[np.float64],
) -> PodKinematics:
    joint_points = np.einsum("...jk,ik->...ij", rotation, platform)
    vectors = position[..., None, :] + joint_points - base
    lengths = np.sqrt(np.einsum("...ij,...ij->...i", vectors, vectors))
    directions = vectors / lengths[..., None]
    moment_arms = np.cross(joint_points, directions)
    inv_jacobian = np.concatenate([directions, moment_arms], axis=-1)
    return PodKinematics(vectors, lengths, directions, joint_points, inv_jacobian)


def pod_kinematics(geometry: HexapodGeometry, pose: Pose) -> PodKinematics:
    """Pod vectors, lengths, directions, joint points and ``J^-1``, without any checks.

    Parameters
    ----------
    geometry : HexapodGeometry
        Joint coordinates.
    pose : Pose
        One pose or a batch (shape ``...``).

    Returns
    -------
    PodKinematics
        Arrays with the pose batch shape in front.
    """
    return _kinematics(
        geometry.base_joints, geometry.platform_joints, pose.position, pose.rotation
    )


def _describe(pose: Pose, index: tuple[int, ...]) -> str:
    single = pose if not index else pose[index]
    where = f" (pose {index})" if index else ""
    return f"{single.describe()}{where}"


def check_workspace(
    geometry: HexapodGeometry, pose: Pose, kinematics: PodKinematics
) -> None:
    """Raise :class:`WorkspaceError` for the first pod outside the allowed length range, or
    the first joint beyond the geometry's optional joint-angle limits."""
    low, high = geometry.pod_length_range
    lengths = kinematics.pod_lengths
    outside = (lengths < low) | (lengths > high)
    if not np.any(outside):
        _check_joint_angles(geometry, pose, kinematics)
        return
    flat = int(np.flatnonzero(outside.reshape(-1))[0])
    index = np.unravel_index(flat, lengths.shape)
    pose_index, pod = tuple(int(i) for i in index[:-1]), int(index[-1]) + 1
    length = float(lengths[index])
    raise WorkspaceError(
        f"pod {pod} length {length / MM:.2f} mm is outside the allowed range "
        f"{low / MM:.1f}-{high / MM:.1f} mm at {_describe(pose, pose_index)}",
        pod=pod,
        length=length,
    )


def length_scale(geometry: HexapodGeometry) -> float:
    """``rho``: the largest distance of a platform joint from the ``{P}`` origin [m].

    Rotations times ``rho`` are the motion of the platform's joint circle, so ``rho`` makes
    ``J^-1`` dimensionless (module docstring).
    """
    return float(np.linalg.norm(geometry.platform_joints, axis=1).max())


def error_gain(geometry: HexapodGeometry, kinematics: PodKinematics) -> NDArray[np.float64]:
    """Worst-case platform motion per pod-length error, ``G = 1 / sigma_min(J~^-1)`` [1].

    ``|dx~| <= G |dL|`` for any pod-length error ``dL`` [m], with equality along the least
    singular direction; ``dx~ = (du, rho dtheta)`` (module docstring). Shape ``...`` of the
    pose batch; inf at an exactly singular pose.
    """
    scale = np.array([1.0, 1.0, 1.0, *([1.0 / length_scale(geometry)] * 3)])
    gram = np.einsum("...ij,...ik->...jk", kinematics.inv_jacobian * scale,
                     kinematics.inv_jacobian * scale)
    smallest = np.linalg.eigvalsh(gram)[..., 0]
    with np.errstate(divide="ignore"):
        return np.asarray(1.0 / np.sqrt(np.maximum(smallest, 0.0)))


def joint_angles(
    pose: Pose, kinematics: PodKinematics
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Angles of the universal (base) and spherical (platform) joints, each (..., 6) [rad].

    Universal: between ``n_i`` and ``z_W``; spherical: between ``n_i`` and ``R z_P``.
    """
    directions = kinematics.pod_directions
    universal = np.arccos(np.clip(directions[..., 2], -1.0, 1.0))
    normal = pose.rotation[..., :, 2]  # R z_P, (..., 3)
    cosine = np.einsum("...ij,...j->...i", directions, normal)
    return universal, np.arccos(np.clip(cosine, -1.0, 1.0))


def _check_joint_angles(geometry: HexapodGeometry, pose: Pose, kinematics: PodKinematics
                        ) -> None:
    limits = (geometry.universal_joint_limit, geometry.spherical_joint_limit)
    if limits == (None, None):
        return
    for name, angles, limit in zip(("universal", "spherical"), joint_angles(pose, kinematics),
                                   limits, strict=True):
        if limit is None or not np.any(angles > limit):
            continue
        flat = int(np.flatnonzero((angles > limit).reshape(-1))[0])
        index = np.unravel_index(flat, angles.shape)
        pose_index, pod = tuple(int(i) for i in index[:-1]), int(index[-1]) + 1
        raise WorkspaceError(
            f"pod {pod} {name} joint angle {np.rad2deg(angles[index]):.2f} deg is beyond the "
            f"geometry's limit {np.rad2deg(limit):.2f} deg at {_describe(pose, pose_index)}",
            pod=pod,
        )


def check_near_singular(
    geometry: HexapodGeometry,
    pose: Pose,
    kinematics: PodKinematics,
    *,
    max_gain: float = NEAR_SINGULAR_GAIN,
) -> None:
    """Raise :class:`NearSingularPoseError` where ``error_gain > max_gain``."""
    gain = error_gain(geometry, kinematics)
    bad = ~(gain <= max_gain)
    if not np.any(bad):
        return
    flat = int(np.flatnonzero(np.reshape(bad, -1))[0])
    index = tuple(int(i) for i in np.unravel_index(flat, np.shape(gain)))
    value = float(np.reshape(gain, -1)[flat])
    condition = float(np.reshape(kinematics.condition_number(), -1)[flat])
    raise NearSingularPoseError(
        f"near-singular pose: a pod-length error moves the platform {value:.3g} times as much "
        f"(error gain > {max_gain:g}; cond(J^-1) = {condition:.3g}) at "
        f"{_describe(pose, index)}; allow it with allow_near_singular / --allow-near-singular",
        condition_number=condition,
        gain=value,
    )


def check_singularity(
    pose: Pose, kinematics: PodKinematics, *, max_condition: float = SINGULAR_CONDITION
) -> None:
    """Raise :class:`SingularPoseError` where ``cond(J^-1) > max_condition``."""
    condition = kinematics.condition_number()
    bad = ~(condition <= max_condition)
    if not np.any(bad):
        return
    flat = int(np.flatnonzero(np.reshape(bad, -1))[0])
    index = tuple(int(i) for i in np.unravel_index(flat, np.shape(condition)))
    value = float(np.reshape(condition, -1)[flat])
    raise SingularPoseError(
        f"singular pose: cond(J^-1) = {value:.3g} > {max_condition:.3g} at "
        f"{_describe(pose, index)}",
        condition_number=value,
    )


def inverse_kinematics(
    geometry: HexapodGeometry,
    pose: Pose,
    *,
    check: bool = True,
    max_condition: float = SINGULAR_CONDITION,
    max_gain: float | None = NEAR_SINGULAR_GAIN,
) -> PodKinematics:
    """Inverse kinematics at one or many poses, checking the workspace and singularity.

    Parameters
    ----------
    geometry : HexapodGeometry
        Joint coordinates and pod-length range.
    pose : Pose
        One pose or a batch.
    check : bool
        Raise on a pod outside ``geometry.pod_length_range`` or a singular pose.
    max_condition : float
        Largest allowed 2-norm condition number of ``J^-1``.
    max_gain : float or None
        Largest allowed :func:`error_gain`; None lets near-singular poses pass.

    Returns
    -------
    PodKinematics

    Raises
    ------
    WorkspaceError
        A pod length is outside the allowed range, or a joint beyond the geometry's
        joint-angle limit; the message names the pod (1-6), its length in mm or the joint
        angle in deg, the limit and the pose; ``.pod`` and ``.length`` [m] carry the values.
    SingularPoseError
        ``cond(J^-1) > max_condition``; ``.condition_number`` carries the value.
    NearSingularPoseError
        ``error_gain > max_gain`` (a :class:`SingularPoseError`); ``.gain`` carries it.

    Examples
    --------
    >>> from hexvib.geometry import HexapodGeometry
    >>> kin = inverse_kinematics(HexapodGeometry.paper(), Pose.from_mm_deg(0, 0, 930))
    >>> (kin.pod_lengths * 1e3).round(1)
    array([968.4, 968.4, 968.4, 968.4, 968.4, 968.4])
    """
    kinematics = pod_kinematics(geometry, pose)
    if check:
        check_workspace(geometry, pose, kinematics)
        check_singularity(pose, kinematics, max_condition=max_condition)
        if max_gain is not None:
            check_near_singular(geometry, pose, kinematics, max_gain=max_gain)
    return kinematics


def inverse_jacobian(geometry: HexapodGeometry, pose: Pose) -> NDArray[np.float64]:
    """``J^-1`` (..., 6, 6) with rows ``[n_i^T, (q_i x n_i)^T]``, without range checks."""
    return pod_kinematics(geometry, pose).inv_jacobian
