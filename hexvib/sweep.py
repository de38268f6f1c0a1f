"""Frequency maps over the workspace: many poses, payload masses and pod tables at once.

:func:`sweep_workspace` evaluates :func:`~hexvib.modal.modal_sweep` on the full grid of
positions and angles (vectorised over poses, in chunks of bounded memory); the only Python
loops run over pod tables, masses and chunks. Poses outside the workspace stay in the map as
NaN with a status code (:data:`~hexvib.modal.STATUS_CODES`); nothing is dropped.

Pod-table coverage: a pose with a pod outside its table's tested range has status 2 ("outside
the tested pod range", NaN) unless ``extrapolate=True``; then it is computed by the table's
law continued (:mod:`modalid.podtable`) and marked in :attr:`FrequencyMap.extrapolated`. A
constant table (``--constant-pods``) holds at every length by assumption: its poses are
computed and marked extrapolated wherever a pod is off the tested length.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hexvib.damping import DampingModel
from hexvib.errors import HexvibInputError
from hexvib.geometry import HexapodGeometry
from hexvib.inertia import MassForm, PlatformInertia
from hexvib.modal import ModeLabel, modal_sweep
from hexvib.pose import Pose
from modalid.podtable import PodTable

__all__ = ["AXIS_NAMES", "AXIS_UNITS", "FrequencyMap", "sweep_workspace"]

AXIS_NAMES = ("pods", "mass", "x", "y", "z", "rx", "ry", "rz")
"""Axes of a :class:`FrequencyMap`, in order."""

AXIS_UNITS = {"pods": "index", "mass": "kg", "x": "m", "y": "m", "z": "m",
              "rx": "rad", "ry": "rad", "rz": "rad"}
"""SI unit of each axis (``pods`` indexes :attr:`FrequencyMap.pod_tables`)."""

_CHUNK = 8192


@dataclass(frozen=True, slots=True)
class FrequencyMap:
    """Natural frequencies over a grid of pod tables, masses and poses.

    Parameters
    ----------
    axis_names : tuple of str
        Names of the grid axes, a subsequence of :data:`AXIS_NAMES` (all of them unless
        :meth:`squeeze` dropped the single-valued ones).
    axes : tuple of ndarray
        Values of each axis [SI units, :data:`AXIS_UNITS`].
    f_n : ndarray, shape (*grid, 6)
        Undamped natural frequencies [Hz], ascending per grid point; NaN where invalid.
    zeta : ndarray, shape (*grid, 6)
        Modal-approximation damping ratios [1] (:mod:`hexvib.modal`).
    labels : ndarray of str, shape (*grid, 6)
        Mode labels (:class:`~hexvib.modal.ModeLabel` values); ``""`` where invalid.
    status : ndarray of int8, shape (*grid)
        0 valid, else a code of :data:`~hexvib.modal.STATUS_CODES`.
    pod_tables : tuple of PodTable
        The tables the ``pods`` axis indexes.
    fixed : Mapping
        Axes dropped by :meth:`squeeze`, with their single value.
    settings : Mapping
        Geometry name, mass form and inertia descriptions used.
    extrapolated : ndarray of bool, shape (*grid), optional
        True where a valid point has a pod outside its table's tested range, its K_T / C_T
        extrapolated (module notes); default (or empty) all False.
    """

    axis_names: tuple[str, ...]
    axes: tuple[NDArray[np.float64], ...]
    f_n: NDArray[np.float64]
    zeta: NDArray[np.float64]
    labels: NDArray[np.str_]
    status: NDArray[np.int8]
    pod_tables: tuple[PodTable, ...]
    fixed: Mapping[str, float] = field(default_factory=dict)
    settings: Mapping[str, Any] = field(default_factory=dict)
    extrapolated: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))

    def __post_init__(self) -> None:
        grid = tuple(np.size(axis) for axis in self.axes)
        if np.size(self.extrapolated) == 0:
            object.__setattr__(self, "extrapolated", np.zeros(grid, dtype=bool))
        if len(self.axis_names) != len(self.axes):
            raise ValueError("one axis name per axis is needed")
        for name, tail in (("f_n", (6,)), ("zeta", (6,)), ("labels", (6,)), ("status", ()),
                           ("extrapolated", ())):
            array = np.array(getattr(self, name))
            if array.shape != (*grid, *tail):
                raise ValueError(f"{name} has shape {array.shape}, expected {(*grid, *tail)}")
            array.setflags(write=False)
            object.__setattr__(self, name, array)
        axes = []
        for axis in self.axes:
            array = np.array(axis, dtype=np.float64).ravel()
            array.setflags(write=False)
            axes.append(array)
        object.__setattr__(self, "axes", tuple(axes))
        object.__setattr__(self, "fixed", MappingProxyType(dict(self.fixed)))
        object.__setattr__(self, "settings", MappingProxyType(dict(self.settings)))

    @property
    def shape(self) -> tuple[int, ...]:
        """Grid shape."""
        return tuple(axis.size for axis in self.axes)

    @property
    def valid(self) -> NDArray[np.bool_]:
        """Mask of valid grid points (inside the workspace, not singular)."""
        return np.asarray(self.status == 0)

    @property
    def outside_pods(self) -> NDArray[np.bool_]:
        """Mask of the points not computed for a pod outside its table's tested range."""
        return np.asarray(self.status == 2)

    def axis(self, name: str) -> NDArray[np.float64]:
        """Values of the axis called ``name``."""
        if name not in self.axis_names:
            raise HexvibInputError(f"no axis {name!r} (axes: {', '.join(self.axis_names)})")
        return self.axes[self.axis_names.index(name)]

    def frequency_of(self, label: ModeLabel | str) -> NDArray[np.float64]:
        """Frequency [Hz] of the lowest mode labelled ``label`` per grid point (NaN if none)."""
        wanted = ModeLabel(label).value
        hit = self.labels == wanted
        first = np.argmax(hit, axis=-1)
        values = np.take_along_axis(self.f_n, first[..., None], axis=-1)[..., 0]
        return np.where(np.any(hit, axis=-1), values, np.nan)

    def squeeze(self) -> FrequencyMap:
        """The same map without its single-valued axes (recorded in :attr:`fixed`)."""
        keep = [i for i, axis in enumerate(self.axes) if axis.size > 1]
        drop = [i for i in range(len(self.axes)) if i not in keep]
        grid = self.shape
        new_shape = tuple(grid[i] for i in keep)
        fixed = dict(self.fixed)
        fixed.update({self.axis_names[i]: float(self.axes[i][0]) for i in drop})
        return replace(
            self,
            axis_names=tuple(self.axis_names[i] for i in keep),
            axes=tuple(self.axes[i] for i in keep),
            f_n=self.f_n.reshape(*new_shape, 6),
            zeta=self.zeta.reshape(*new_shape, 6),
            labels=self.labels.reshape(*new_shape, 6),
            status=self.status.reshape(new_shape),
            extrapolated=np.asarray(self.extrapolated).reshape(new_shape),
            fixed=fixed,
        )


def _axis(values: ArrayLike, name: str) -> NDArray[np.float64]:
    array = np.atleast_1d(np.asarray(values, dtype=np.float64)).ravel()
    if array.size == 0 or not np.all(np.isfinite(array)):
        raise HexvibInputError(f"axis {name} needs at least one finite value")
    return array


def sweep_workspace(
    geometry: HexapodGeometry,
    pods: PodTable | Sequence[PodTable],
    *,
    x: ArrayLike = 0.0,
    y: ArrayLike = 0.0,
    z: ArrayLike | None = None,
    rx: ArrayLike = 0.0,
    ry: ArrayLike = 0.0,
    rz: ArrayLike = 0.0,
    masses: ArrayLike | None = None,
    inertia: PlatformInertia | Callable[[float], PlatformInertia] = PlatformInertia.paper_default,
    mass_form: MassForm = "paper",
    extrapolate: bool = False,
    progress: Callable[[int, int], None] | None = None,
    damping: DampingModel = "viscous",
    loss_factor: float | None = None,
) -> FrequencyMap:
    """Modal frequencies on a grid of pod tables x masses x (x, y, z, rx, ry, rz).

    Parameters
    ----------
    geometry : HexapodGeometry
        Joints and limits.
    pods : PodTable or sequence of PodTable
        One table, or several to compare (the ``pods`` axis).
    x, y, z : array_like
        Positions of the ``{P}`` origin in ``{W}`` [m]; ``z`` defaults to
        ``geometry.stroke_z`` ends and midpoint.
    rx, ry, rz : array_like
        Angles of ``R = Rz Ry Rx`` [rad].
    masses : array_like, optional
        Moving masses [kg]; default ``geometry.payload_mass_range`` ends.
    inertia : PlatformInertia or callable
        A callable ``mass -> PlatformInertia`` (default
        :meth:`~hexvib.inertia.PlatformInertia.paper_default`), or one fixed inertia (then
        ``masses`` must be omitted or equal its mass).
    mass_form : {"rigid_body", "paper"}
        Form of ``M_V`` (:mod:`hexvib.inertia`).
    extrapolate : bool
        Let the pod tables extend beyond their tested lengths (``--extrapolate``); the points
        that do are marked in :attr:`FrequencyMap.extrapolated`. Without it they have status
        2 (module notes).
    progress : callable, optional
        Called as ``progress(done, total)`` after each block of poses.
    damping, loss_factor
        Damping model (:mod:`hexvib.damping`), as :func:`~hexvib.modal.modal_sweep`.

    Returns
    -------
    FrequencyMap
        With all of :data:`AXIS_NAMES` as axes (use :meth:`FrequencyMap.squeeze`).
    """
    tables = (pods,) if isinstance(pods, PodTable) else tuple(pods)
    if not tables:
        raise HexvibInputError("at least one pod table is needed")
    if isinstance(inertia, PlatformInertia):
        fixed_inertia = inertia
        mass_axis = _axis(inertia.mass if masses is None else masses, "mass")
        if not np.allclose(mass_axis, inertia.mass, rtol=1e-12):
            raise HexvibInputError(
                "a fixed PlatformInertia has one mass; pass a callable mass -> inertia to sweep "
                "masses"
            )

        def inertia_of(mass: float) -> PlatformInertia:
            return fixed_inertia
    else:
        mass_axis = _axis(geometry.payload_mass_range if masses is None else masses, "mass")
        inertia_of = inertia
    if z is None:
        low, high = geometry.stroke_z
        z = [low, 0.5 * (low + high), high] if np.isfinite(high) else [low]
    pose_axes = [_axis(v, n) for v, n in ((x, "x"), (y, "y"), (z, "z"), (rx, "rx"),
                                          (ry, "ry"), (rz, "rz"))]
    grids = np.meshgrid(*pose_axes, indexing="ij")
    pose_shape = grids[0].shape
    positions = np.stack([g.ravel() for g in grids[:3]], axis=-1)
    angles = np.stack([g.ravel() for g in grids[3:]], axis=-1)
    n_poses = positions.shape[0]

    shape = (len(tables), mass_axis.size, *pose_shape)
    f_n = np.full((*shape, 6), np.nan)
    zeta = np.full((*shape, 6), np.nan)
    labels = np.full((*shape, 6), "", dtype="<U9")
    status = np.zeros(shape, dtype=np.int8)
    extrapolated = np.zeros(shape, dtype=bool)
    total = len(tables) * mass_axis.size * n_poses
    done = 0
    inertias = [inertia_of(float(m)) for m in mass_axis]
    lengths = _pod_lengths(geometry, positions, angles)
    for t_index, table in enumerate(tables):
        allow = extrapolate or table.is_constant
        outside = np.any(table.outside(lengths), axis=-1)
        for m_index, body in enumerate(inertias):
            flat_f = f_n[t_index, m_index].reshape(n_poses, 6)
            flat_z = zeta[t_index, m_index].reshape(n_poses, 6)
            flat_l = labels[t_index, m_index].reshape(n_poses, 6)
            flat_s = status[t_index, m_index].reshape(n_poses)
            for start in range(0, n_poses, _CHUNK):
                stop = min(start + _CHUNK, n_poses)
                modes = modal_sweep(
                    geometry, Pose(positions[start:stop], angles[start:stop]), table, body,
                    mass_form=mass_form, extrapolate=allow, damping=damping,
                    loss_factor=loss_factor)
                flat_f[start:stop] = modes.f_n
                flat_z[start:stop] = modes.zeta
                flat_l[start:stop] = modes.labels
                flat_s[start:stop] = modes.status
                done += stop - start
                if progress is not None:
                    progress(done, total)
            extrapolated[t_index, m_index] = (outside & (flat_s == 0)).reshape(pose_shape)
    axes = (np.arange(len(tables), dtype=np.float64), mass_axis, *pose_axes)
    return FrequencyMap(
        axis_names=AXIS_NAMES,
        axes=axes,
        f_n=f_n,
        zeta=zeta,
        labels=labels,
        status=status,
        pod_tables=tables,
        settings={
            "geometry": geometry.name,
            "mass_form": mass_form,
            "inertia": [body.description for body in inertias],
            "extrapolate": extrapolate,
        },
        extrapolated=extrapolated,
    )


def _pod_lengths(geometry: HexapodGeometry, positions: NDArray[np.float64],
                 angles: NDArray[np.float64]) -> NDArray[np.float64]:
    """Pod lengths (n_poses, 6) [m] of poses given as positions and angles (n_poses, 3)."""
    rotation = Pose(positions, angles).rotation
    joints = positions[:, None, :] + np.swapaxes(rotation @ geometry.platform_joints.T, -1, -2)
    return np.asarray(np.linalg.norm(joints - geometry.base_joints, axis=-1))
