"""Pose of the moving platform: position of the ``{P}`` origin and three angles.

The rotation of ``{P}`` relative to ``{W}`` is the paper's (Appendix 2)
``R = Rz(theta_z) @ Ry(theta_y) @ Rx(theta_x)``: a rotation about x, then about y, then about
z, all about the fixed ``{W}`` axes. It equals ``scipy.spatial.transform.Rotation.from_euler(
"ZYX", [theta_z, theta_y, theta_x])`` and ``from_euler("xyz", [theta_x, theta_y, theta_z])``.

A :class:`Pose` may hold one pose (``position`` of shape (3,)) or a batch of poses (shape
(..., 3)); every hexvib function that takes a pose accepts both.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hexvib.errors import HexvibInputError
from modalid.units import MM

__all__ = ["Pose", "rotation_matrix"]



def rotation_matrix(angles: ArrayLike) -> NDArray[np.float64]:
    """The paper's rotation ``R = Rz Ry Rx`` (Appendix 2), vectorised.

    Parameters
    ----------
    angles : array_like, shape (..., 3)
        ``(theta_x, theta_y, theta_z)`` [rad].

    Returns
    -------
    ndarray, shape (..., 3, 3)
        Rotation of ``{P}`` relative to ``{W}``: a vector ``v_P`` in ``{P}`` is ``R @ v_P``
        in ``{W}``.

    Examples
    --------
    >>> rotation_matrix([0.0, 0.0, np.pi / 2]).round(12) @ [1.0, 0.0, 0.0]
    array([0., 1., 0.])
    """
    theta = np.asarray(angles, dtype=np.float64)
    cx, cy, cz = np.cos(theta[..., 0]), np.cos(theta[..., 1]), np.cos(theta[..., 2])
    sx, sy, sz = np.sin(theta[..., 0]), np.sin(theta[..., 1]), np.sin(theta[..., 2])
    rows = [
        [cz * cy, -sz * cx + cz * sy * sx, sz * sx + cz * sy * cx],
        [sz * cy, cz * cx + sz * sy * sx, -cz * sx + sz * sy * cx],
        [-sy, cy * sx, cy * cx],
    ]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


@dataclass(frozen=True, slots=True)
class Pose:
    """Position and orientation of the moving platform (one pose or a batch).

    Parameters
    ----------
    position : array_like, shape (3,) or (..., 3)
        Position of the ``{P}`` origin (platform geometric centre) in ``{W}`` [m].
    angles : array_like, shape (3,) or (..., 3)
        ``(theta_x, theta_y, theta_z)`` of ``R = Rz Ry Rx`` [rad]; broadcast against
        ``position``.
    """

    position: NDArray[np.float64]
    angles: NDArray[np.float64]

    def __post_init__(self) -> None:
        position = np.array(self.position, dtype=np.float64)
        angles = np.array(self.angles, dtype=np.float64)
        if (position.ndim == 0 or position.shape[-1] != 3 or angles.ndim == 0
                or angles.shape[-1] != 3):
            raise HexvibInputError(
                f"position and angles must have a last axis of 3, got shapes {position.shape} "
                f"and {angles.shape}"
            )
        try:
            position, angles = np.broadcast_arrays(position, angles)
        except ValueError as err:
            raise HexvibInputError(
                f"position {position.shape} and angles {angles.shape} do not broadcast"
            ) from err
        position, angles = position.copy(), angles.copy()
        if not (np.all(np.isfinite(position)) and np.all(np.isfinite(angles))):
            raise HexvibInputError("a pose holds NaN / inf values")
        position.setflags(write=False)
        angles.setflags(write=False)
        object.__setattr__(self, "position", position)
        object.__setattr__(self, "angles", angles)

    @classmethod
    def from_mm_deg(
        cls,
        x: ArrayLike = 0.0,
        y: ArrayLike = 0.0,
        z: ArrayLike = 0.0,
        rx: ArrayLike = 0.0,
        ry: ArrayLike = 0.0,
        rz: ArrayLike = 0.0,
    ) -> Pose:
        """A pose from position in [mm] and angles in [deg], as the paper's Table 2.

        Arguments broadcast against each other, so arrays give a batch of poses.

        Examples
        --------
        >>> Pose.from_mm_deg(0, 0, 930).position
        array([0.  , 0.  , 0.93])
        """
        values = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in
                                       (x, y, z, rx, ry, rz)))
        position = np.stack(values[:3], axis=-1) * MM
        angles = np.deg2rad(np.stack(values[3:], axis=-1))
        return cls(position, angles)

    @classmethod
    def from_matrix(cls, position: ArrayLike, rotation: ArrayLike) -> Pose:
        """A pose from a position [m] and a rotation matrix (..., 3, 3).

        The angles are those of ``R = Rz Ry Rx`` with ``theta_y`` in [-pi/2, pi/2].
        """
        matrix = np.asarray(rotation, dtype=np.float64)
        if matrix.shape[-2:] != (3, 3):
            raise HexvibInputError(f"rotation must be (..., 3, 3), got {matrix.shape}")
        theta_y = -np.arcsin(np.clip(matrix[..., 2, 0], -1.0, 1.0))
        theta_x = np.arctan2(matrix[..., 2, 1], matrix[..., 2, 2])
        theta_z = np.arctan2(matrix[..., 1, 0], matrix[..., 0, 0])
        return cls(position, np.stack([theta_x, theta_y, theta_z], axis=-1))

    @property
    def shape(self) -> tuple[int, ...]:
        """Batch shape: ``()`` for a single pose."""
        return tuple(self.position.shape[:-1])

    @property
    def size(self) -> int:
        """Number of poses held."""
        return int(np.prod(self.shape, dtype=np.int64))

    @property
    def rotation(self) -> NDArray[np.float64]:
        """``R = Rz Ry Rx`` (..., 3, 3), see :func:`rotation_matrix`."""
        return rotation_matrix(self.angles)

    def reshape(self, *shape: int) -> Pose:
        """The same poses with another batch shape."""
        return Pose(self.position.reshape(*shape, 3), self.angles.reshape(*shape, 3))

    def __getitem__(self, index: Any) -> Pose:
        """Select poses of a batch by a numpy index on the batch axes."""
        if not self.shape:
            raise HexvibInputError("a single pose cannot be indexed")
        return Pose(self.position[index], self.angles[index])

    def to_mm_deg(self) -> NDArray[np.float64]:
        """``(x, y, z [mm], rx, ry, rz [deg])`` along the last axis, shape (..., 6)."""
        return np.concatenate([self.position / MM, np.rad2deg(self.angles)], axis=-1)

    def describe(self) -> str:
        """Short text of a single pose in mm and degrees, for messages."""
        values = self.to_mm_deg().reshape(-1, 6)[0]
        return (
            f"x={values[0]:g} y={values[1]:g} z={values[2]:g} mm, "
            f"rx={values[3]:g} ry={values[4]:g} rz={values[5]:g} deg"
        )
