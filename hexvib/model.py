"""Mass, damping and stiffness matrices of the platform at a pose (paper eqs 4-11).

``M_V u'' + C_V u' + K_V u = F_V`` (eq. 11) for the DOFs
``u = (u_x, u_y, u_z, theta_x, theta_y, theta_z)``: translation [m] and small rotation vector
[rad] of the ``{P}`` origin (platform geometric centre), components in ``{W}``. The pods are
axial spring-dampers: ``K_V = J^-T K_T J^-1`` and ``C_V = J^-T C_T J^-1`` with ``K_T``, ``C_T``
diagonal, each pod's entries taken from a :class:`~modalid.podtable.PodTable` at that pod's
own length (one table shared by the six pods, or six: :class:`hexvib.pods.PodTables`).
``M_V`` comes from :class:`~hexvib.inertia.PlatformInertia` (``form`` there). Damping is
viscous (``C_V``, the paper's) or hysteretic (``D_V``, a loss factor per pod):
:mod:`hexvib.damping`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hexvib.damping import DampingModel, check_damping_model, pod_loss_factors
from hexvib.geometry import HexapodGeometry
from hexvib.inertia import MassForm, PlatformInertia
from hexvib.kinematics import NEAR_SINGULAR_GAIN, SINGULAR_CONDITION, inverse_kinematics
from hexvib.pods import PodTables
from hexvib.pose import Pose
from modalid.podtable import PodTable

__all__ = ["DOFS", "DOF_UNITS", "PlatformModel", "congruence"]

DOFS = ("u_x", "u_y", "u_z", "theta_x", "theta_y", "theta_z")
"""Order of the platform DOFs in every 6-vector and 6x6 matrix of :mod:`hexvib`."""

DOF_UNITS = ("m", "m", "m", "rad", "rad", "rad")
"""SI unit of each DOF in :data:`DOFS`."""


def congruence(inv_jacobian: NDArray[np.float64], diagonal: NDArray[np.float64]) -> Any:
    """``J^-T diag(d) J^-1`` (..., 6, 6) for ``J^-1`` (..., 6, 6) and ``d`` (..., 6)."""
    matrix = np.einsum("...ij,...i,...ik->...jk", inv_jacobian, diagonal, inv_jacobian)
    return 0.5 * (matrix + np.swapaxes(matrix, -1, -2))


@dataclass(frozen=True, slots=True)
class PlatformModel:
    """The platform's linear vibration model at one pose or a batch of poses.

    Parameters
    ----------
    pose : Pose
        Pose(s); the arrays below carry its batch shape ``...`` in front.
    mass : ndarray, shape (..., 6, 6)
        ``M_V`` [kg, kg m, kg m^2].
    damping : ndarray, shape (..., 6, 6)
        ``C_V = J^-T C_T J^-1`` [N s/m, N s, N m s].
    stiffness : ndarray, shape (..., 6, 6)
        ``K_V = J^-T K_T J^-1`` [N/m, N, N m].
    inv_jacobian : ndarray, shape (..., 6, 6)
        ``J^-1``, rows ``[n_i^T, (q_i x n_i)^T]`` (:mod:`hexvib.kinematics`).
    pod_lengths : ndarray, shape (..., 6)
        Pod lengths [m].
    k_t, c_t : ndarray, shape (..., 6)
        Each pod's equivalent stiffness [N/m] and damping [N s/m] at its length.
    inertia : PlatformInertia
        Mass properties used for ``M_V``.
    mass_form : {"rigid_body", "paper"}
        Form of ``M_V`` (:mod:`hexvib.inertia`).
    loss_factor : ndarray, shape (..., 6), optional
        Each pod's hysteretic loss factor ``eta_i`` [1]: the model is hysteretic
        (:mod:`hexvib.damping`; ``damping`` and ``c_t`` are then zero). None: viscous.
    """

    pose: Pose
    mass: NDArray[np.float64]
    damping: NDArray[np.float64]
    stiffness: NDArray[np.float64]
    inv_jacobian: NDArray[np.float64]
    pod_lengths: NDArray[np.float64]
    k_t: NDArray[np.float64]
    c_t: NDArray[np.float64]
    inertia: PlatformInertia
    mass_form: MassForm = "paper"
    loss_factor: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        batch = self.pose.shape
        for name, tail in (("mass", (6, 6)), ("damping", (6, 6)), ("stiffness", (6, 6)),
                           ("inv_jacobian", (6, 6)), ("pod_lengths", (6,)), ("k_t", (6,)),
                           ("c_t", (6,)), ("loss_factor", (6,))):
            if getattr(self, name) is None:
                continue
            array = np.array(getattr(self, name), dtype=np.float64)
            if array.shape != (*batch, *tail):
                raise ValueError(f"{name} has shape {array.shape}, expected {(*batch, *tail)}")
            array.setflags(write=False)
            object.__setattr__(self, name, array)

    @classmethod
    def at_pose(
        cls,
        geometry: HexapodGeometry,
        pose: Pose,
        pods: PodTable | PodTables,
        inertia: PlatformInertia,
        *,
        mass_form: MassForm = "paper",
        extrapolate: bool = False,
        max_condition: float = SINGULAR_CONDITION,
        allow_near_singular: bool = False,
        damping: DampingModel = "viscous",
        loss_factor: float | None = None,
    ) -> PlatformModel:
        """Assemble ``M_V``, ``C_V``, ``K_V`` at one pose or a batch of poses.

        Parameters
        ----------
        geometry : HexapodGeometry
            Joints and pod-length range.
        pose : Pose
            One pose or a batch.
        pods : PodTable or PodTables
            ``K_T(L)``, ``C_T(L)``, shared by the six pods or one table per pod
            (:mod:`hexvib.pods`); evaluated at each pod's own length.
        inertia : PlatformInertia
            Moving mass and inertia.
        mass_form : {"rigid_body", "paper"}
            ``"paper"`` drops the translation-rotation coupling of an offset mass centre, as
            the paper's eq. (10) (:mod:`hexvib.inertia`).
        extrapolate : bool
            Let the pod table extend its end segments beyond its tested lengths.
        max_condition : float
            Largest allowed condition number of ``J^-1``.
        allow_near_singular : bool
            Accept a pose whose error gain exceeds
            :data:`~hexvib.kinematics.NEAR_SINGULAR_GAIN` (``docs/hexvib_singularity.md``).
        damping : {"viscous", "hysteretic"}
            Damping model (:mod:`hexvib.damping`); ``"viscous"`` is the paper's.
        loss_factor : float, optional
            Hysteretic loss factor of every pod [1], ``0 <= eta <= 1``; default ``2 zeta``
            of the pod table at each pod's length.

        Raises
        ------
        WorkspaceError
            A pod is outside ``geometry.pod_length_range`` or a joint beyond its angle limit
            (names pod, length or angle, pose).
        SingularPoseError
            ``cond(J^-1) > max_condition``.
        NearSingularPoseError
            The pose is near singular and not ``allow_near_singular``.
        ExtrapolationError
            A pod length is outside the pod table's tested range and not ``extrapolate``.
        LossFactorError
            A loss factor outside ``[0, 1]`` (names the table file and value).

        Examples
        --------
        >>> from hexvib.geometry import HexapodGeometry
        >>> model = PlatformModel.at_pose(HexapodGeometry.paper(), Pose.from_mm_deg(0, 0, 820),
        ...                               PodTable.paper_table1(),
        ...                               PlatformInertia.paper_default(40.6))
        >>> model.stiffness.shape
        (6, 6)
        """
        kinematics = inverse_kinematics(
            geometry, pose, max_condition=max_condition,
            max_gain=None if allow_near_singular else NEAR_SINGULAR_GAIN)
        lengths = kinematics.pod_lengths
        k_t = np.asarray(pods.k_t_at(lengths, extrapolate=extrapolate), dtype=np.float64)
        c_t = np.asarray(pods.c_t_at(lengths, extrapolate=extrapolate), dtype=np.float64)
        j_inv = kinematics.inv_jacobian
        eta = None
        if check_damping_model(damping) == "hysteretic":
            eta = pod_loss_factors(pods, lengths, loss_factor)
            c_t = np.zeros_like(c_t)
        return cls(
            pose=pose,
            mass=inertia.mass_matrix(pose.rotation, form=mass_form),
            damping=congruence(j_inv, c_t),
            stiffness=congruence(j_inv, k_t),
            inv_jacobian=j_inv,
            pod_lengths=lengths,
            k_t=k_t,
            c_t=c_t,
            inertia=inertia,
            mass_form=mass_form,
            loss_factor=eta,
        )

    @property
    def damping_model(self) -> DampingModel:
        """``"hysteretic"`` when the model has loss factors, else ``"viscous"``."""
        return "viscous" if self.loss_factor is None else "hysteretic"

    @property
    def structural_damping(self) -> NDArray[np.float64]:
        """``D_V = J^-T diag(eta_i K_T,i) J^-1`` (..., 6, 6) [N/m, N, N m]; zero if viscous."""
        if self.loss_factor is None:
            return np.zeros_like(self.stiffness)
        return np.asarray(congruence(self.inv_jacobian, self.loss_factor * self.k_t))

    @property
    def dofs(self) -> tuple[str, ...]:
        """DOF names in matrix order, :data:`DOFS`."""
        return DOFS

    @property
    def shape(self) -> tuple[int, ...]:
        """Batch shape of the poses (``()`` for one pose)."""
        return self.pose.shape

    @property
    def rotation(self) -> NDArray[np.float64]:
        """Rotation ``R`` of ``{P}`` relative to ``{W}`` (..., 3, 3)."""
        return self.pose.rotation

    def __getitem__(self, index: Any) -> PlatformModel:
        """The model at a subset of a batch of poses (numpy index on the batch axes)."""
        return PlatformModel(
            pose=self.pose[index],
            mass=self.mass[index],
            damping=self.damping[index],
            stiffness=self.stiffness[index],
            inv_jacobian=self.inv_jacobian[index],
            pod_lengths=self.pod_lengths[index],
            k_t=self.k_t[index],
            c_t=self.c_t[index],
            inertia=self.inertia,
            mass_form=self.mass_form,
            loss_factor=None if self.loss_factor is None else self.loss_factor[index],
        )
