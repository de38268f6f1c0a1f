"""Figures of the platform model: frequency maps, mode shapes, harmonic and milling responses.

Same rules as :mod:`modalid.plot`: matplotlib is imported inside the functions, figures are
built as :class:`matplotlib.figure.Figure` (no pyplot state) and returned. The functions take
plain arrays and :class:`modalid.frf.FRF` objects, so they do not depend on how the model was
computed.

Display units: lengths in mm, frequency in Hz, platform translations in µm and rotations in
µrad (inputs are SI).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from modalid.frf import FRF, FRFQuantity
from modalid.plot import frf_unit
from modalid.units import PER_DEG, PER_MICRO, PER_MM, Quantity

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "DOF_NAMES",
    "LOG_DECADES",
    "mode_shape_points",
    "plot_frequency_map",
    "plot_harmonic_response",
    "plot_mode_shape",
    "plot_mode_shapes",
    "plot_platform_modes",
    "plot_safe_operation_map",
    "plot_sweep",
    "plot_vibration_ranges",
    "plot_workspace_map",
]

DOF_NAMES = ("u_x", "u_y", "u_z", "theta_x", "theta_y", "theta_z")
_DOF_TEXT = {"u_x": "$u_x$", "u_y": "$u_y$", "u_z": "$u_z$", "theta_x": r"$\theta_x$",
             "theta_y": r"$\theta_y$", "theta_z": r"$\theta_z$"}
_ANGULAR = (Quantity.ANGLE, Quantity.ANGULAR_VELOCITY, Quantity.ANGULAR_ACCELERATION)
_STYLES = ("-", "--", ":")  # equal curves (x and y modes of a symmetric pose) stay visible
LOG_DECADES = 6
"""Decades shown below the peak on the logarithmic amplitude axes of harmonic responses."""


def _new_figure(figsize: tuple[float, float]) -> Figure:
    from modalid.plot_layout import new_figure

    return new_figure(figsize)


# -- natural frequency maps ------------------------------------------------------------------
def plot_frequency_map(
    x: ArrayLike,
    f_n: ArrayLike,
    *,
    mode_labels: ArrayLike | None = None,
    x_label: str = "platform height Z",
    x_unit: str = "mm",
    x_scale: float = PER_MM,
    reference: tuple[ArrayLike, ArrayLike] | None = None,
    reference_label: str = "paper",
    marked: ArrayLike | None = None,
    marked_label: str = "pod values extrapolated",
    ax: Axes | None = None,
    title: str | None = None,
) -> Figure:
    """Natural frequencies against one pose or payload parameter, one line per mode.

    Parameters
    ----------
    x : array_like, shape (n,)
        The swept parameter in SI (height [m], payload mass [kg] ...).
    f_n : array_like, shape (n, n_modes)
        Natural frequencies [Hz] at each ``x``.
    mode_labels : array_like of str, shape (n_modes,) or (n, n_modes), optional
        Label of each mode (for example ``"x"``, ``"tilt y"``). With one label per point,
        lines join the points of equal label, so a mode is followed through crossings.
    x_label, x_unit : str
        Axis name and display unit of ``x``.
    x_scale : float
        Display factor of ``x`` (``1e3`` shows metres as mm; ``1.0`` for kg).
    reference : (array_like, array_like), optional
        Points to compare with, as ``(x_ref, f_ref)`` with ``f_ref`` of shape
        (n_ref, n_modes) or (n_ref,), drawn as open markers; NaN entries are skipped.
    reference_label : str
        Legend text of the reference points.
    marked : array_like of bool, shape (n,), optional
        Points to shade with an orange band (for example those whose pod values are
        extrapolated), with legend text ``marked_label``.
    ax : Axes, optional
        Axes to draw into.
    title : str, optional
        Axes title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    xs = np.asarray(x, dtype=float).ravel() * x_scale
    freqs = np.asarray(f_n, dtype=float)
    if freqs.ndim == 1:
        freqs = freqs[:, np.newaxis]
    if freqs.shape[0] != xs.size:
        raise ValueError(f"f_n has {freqs.shape[0]} rows for {xs.size} values of x")
    if mode_labels is None:
        labels = np.broadcast_to(np.array([f"mode {k + 1}" for k in range(freqs.shape[1])]),
                                 freqs.shape)
    else:
        labels = np.broadcast_to(np.asarray(mode_labels, dtype=str), freqs.shape)
    if ax is None:
        fig = _new_figure((8.0, 5.0))
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    order = np.argsort(xs, kind="stable")
    for k, label in enumerate(label for label in dict.fromkeys(labels.ravel()) if label):
        pick = labels[order] == label
        rows, cols = np.nonzero(pick)
        ax.plot(xs[order][rows], freqs[order][rows, cols], marker="os^Dv<>"[k % 7], ms=4,
                lw=1.2, ls=_STYLES[k % len(_STYLES)], label=label)
    if reference is not None:
        x_ref = np.asarray(reference[0], dtype=float).ravel() * x_scale
        f_ref = np.asarray(reference[1], dtype=float)
        f_ref = f_ref[:, np.newaxis] if f_ref.ndim == 1 else f_ref
        x_all = np.broadcast_to(x_ref[:, np.newaxis], f_ref.shape)
        keep = np.isfinite(f_ref)
        ax.plot(x_all[keep], f_ref[keep], "s", mfc="none", mec="k", ms=7, ls="none",
                label=reference_label)
    if marked is not None and np.any(marked):
        flags = np.asarray(marked, dtype=bool).ravel()[order]
        ordered = xs[order]
        half = 0.5 * np.min(np.diff(ordered)) if ordered.size > 1 else 0.5
        for k, index in enumerate(np.flatnonzero(flags)):
            ax.axvspan(ordered[index] - half, ordered[index] + half, color="tab:orange",
                       alpha=0.2, lw=0, label=marked_label if k == 0 else None)
    ax.set_xlabel(f"{x_label} [{x_unit}]")
    ax.set_ylabel("natural frequency [Hz]")
    ax.grid(True, alpha=0.35)
    if not np.any(np.isfinite(freqs)):
        ax.text(0.5, 0.5, "not computed", transform=ax.transAxes, ha="center", va="center")
    if ax.get_legend_handles_labels()[1]:
        ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    if title:
        ax.set_title(title)
    return fig


def plot_workspace_map(
    x: ArrayLike,
    y: ArrayLike,
    values: ArrayLike,
    *,
    x_label: str = "X",
    y_label: str = "Y",
    xy_unit: str = "mm",
    xy_scale: float = PER_MM,
    value_label: str = "lowest natural frequency",
    value_unit: str = "Hz",
    levels: int | ArrayLike = 8,
    marked: ArrayLike | None = None,
    marked_label: str = "pod values extrapolated",
    ax: Axes | None = None,
    title: str | None = None,
) -> Figure:
    """A quantity over a 2-D grid of poses (for example f_1 over the X-Y workspace).

    Parameters
    ----------
    x : array_like, shape (nx,)
        Grid coordinates along the horizontal axis, SI [m] (scaled by ``xy_scale``).
    y : array_like, shape (ny,)
        Grid coordinates along the vertical axis, SI [m].
    values : array_like, shape (ny, nx)
        The mapped quantity in ``value_unit``; NaN where a pose is unreachable (left blank).
    x_label, y_label, xy_unit : str
        Axis names and display unit of the coordinates.
    xy_scale : float
        Display factor of the coordinates.
    value_label, value_unit : str
        Colour-bar title.
    levels : int or array_like
        Contour lines drawn over the colour map (count or values).
    marked : array_like of bool, shape (ny, nx), optional
        Cells to shade orange (for example poses whose pod values are extrapolated), with
        legend text ``marked_label``.
    ax : Axes, optional
        Axes to draw into.
    title : str, optional
        Axes title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    xs = np.asarray(x, dtype=float) * xy_scale
    ys = np.asarray(y, dtype=float) * xy_scale
    grid = np.ma.masked_invalid(np.asarray(values, dtype=float))
    if grid.shape != (ys.size, xs.size):
        raise ValueError(f"values has shape {grid.shape}, expected ({ys.size}, {xs.size})")
    if ax is None:
        fig = _new_figure((7.0, 5.6))
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    mesh = ax.pcolormesh(xs, ys, grid, shading="nearest", cmap="viridis")
    if grid.count() > 3 and np.ptp(grid.compressed()) > 0 and min(grid.shape) > 1:
        lines = ax.contour(xs, ys, grid, levels=levels, colors="w", linewidths=0.7)
        ax.clabel(lines, fontsize="x-small", fmt="%.4g")
    colorbar = fig.colorbar(mesh, ax=ax)
    colorbar.set_label(f"{value_label} [{value_unit}]")
    if marked is not None and np.any(marked):
        from matplotlib.colors import ListedColormap
        from matplotlib.patches import Patch

        flags = np.ma.masked_where(~np.asarray(marked, dtype=bool), np.ones(grid.shape))
        ax.pcolormesh(xs, ys, flags, shading="nearest", cmap=ListedColormap(["tab:orange"]),
                      alpha=0.45)
        ax.legend(handles=[Patch(color="tab:orange", alpha=0.45, label=marked_label)],
                  fontsize="x-small", loc="lower right")
    ax.set_xlabel(f"{x_label} [{xy_unit}]")
    ax.set_ylabel(f"{y_label} [{xy_unit}]")
    ax.set_aspect("equal", adjustable="box")
    if title:
        ax.set_title(title)
    return fig


# -- mode shapes -----------------------------------------------------------------------------
def mode_shape_points(
    platform_joints: ArrayLike,
    displacement: ArrayLike,
    *,
    origin: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Platform joint positions moved by a small rigid-body displacement.

    Parameters
    ----------
    platform_joints : array_like, shape (6, 3)
        Platform joint centres in ``{W}`` [m] at the pose.
    displacement : array_like, shape (6,)
        ``(u_x, u_y, u_z, theta_x, theta_y, theta_z)`` of the ``{P}`` origin [m, rad],
        already scaled for display.
    origin : array_like, shape (3,), optional
        Position of the ``{P}`` origin in ``{W}`` [m]; default: the joints' centroid (the
        platform's geometric centre for a symmetric joint layout).

    Returns
    -------
    ndarray, shape (6, 3)
        ``p_i + u + theta x (p_i - origin)`` [m] (small-rotation rigid-body motion).
    """
    joints = np.asarray(platform_joints, dtype=float)
    motion = np.asarray(displacement, dtype=float)
    if joints.shape != (6, 3) or motion.shape != (6,):
        raise ValueError(
            f"need platform joints (6, 3) and displacement (6,), got {joints.shape} and "
            f"{motion.shape}"
        )
    centre = joints.mean(axis=0) if origin is None else np.asarray(origin, dtype=float)
    return joints + motion[:3] + np.cross(motion[3:], joints - centre)


def _ring(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """The points in angular order about their centroid, closed (first point repeated)."""
    centre = points.mean(axis=0)
    angle = np.arctan2(points[:, 1] - centre[1], points[:, 0] - centre[0])
    ordered = points[np.argsort(angle)]
    return np.vstack([ordered, ordered[:1]])


def plot_mode_shape(
    base_joints: ArrayLike,
    platform_joints: ArrayLike,
    displacement: ArrayLike,
    scale: float | None = None,
    *,
    origin: ArrayLike | None = None,
    view: Literal["3d", "2d"] = "3d",
    ax: Any = None,
    legend: bool = True,
    title: str | None = None,
) -> Figure:
    """The platform on its six pods, undeformed and displaced along a mode shape.

    Parameters
    ----------
    base_joints : array_like, shape (6, 3)
        Base (universal) joint centres in ``{W}`` [m]; row ``i`` belongs to pod ``i``.
    platform_joints : array_like, shape (6, 3)
        Platform (spherical) joint centres in ``{W}`` at the pose [m]; row ``i`` belongs to
        pod ``i``.
    displacement : array_like, shape (6,)
        Mode shape ``(u_x, u_y, u_z, theta_x, theta_y, theta_z)`` of the ``{P}`` origin, in
        any consistent normalisation [m, rad].
    scale : float, optional
        Display factor of ``displacement``; default: the largest joint displacement is drawn
        as 25 % of the platform radius.
    origin : array_like, shape (3,), optional
        ``{P}`` origin in ``{W}`` [m] (default: centroid of the platform joints).
    view : {"3d", "2d"}
        One 3-D view, or two 2-D views (side X-Z and top X-Y).
    ax : Axes or pair of Axes, optional
        Where to draw: a 3-D axes for ``"3d"``, two axes for ``"2d"``; the title then goes
        on the (first) axes instead of the figure.
    legend : bool
        Draw the legend.
    title : str, optional
        Title (for example the mode's frequency and label); the display scale is appended
        ("shape scaled by 0.275 for display": the drawn joint displacements are the mode
        shape times that factor, in m).

    Returns
    -------
    matplotlib.figure.Figure
        Undeformed platform and pods in grey, displaced ones in colour; lengths in mm.
    """
    base = np.asarray(base_joints, dtype=float)
    joints = np.asarray(platform_joints, dtype=float)
    motion = np.asarray(displacement, dtype=float)
    if base.shape != (6, 3):
        raise ValueError(f"base joints must be (6, 3), got {base.shape}")
    centre = joints.mean(axis=0) if origin is None else np.asarray(origin, dtype=float)
    if scale is None:
        unit_move = mode_shape_points(joints, motion, origin=centre) - joints
        largest = float(np.max(np.linalg.norm(unit_move, axis=1)))
        radius = float(np.max(np.linalg.norm(joints[:, :2] - centre[:2], axis=1)))
        scale = 0.25 * radius / largest if largest > 0 else 1.0
    moved = mode_shape_points(joints, motion * scale, origin=centre)
    shapes = [(joints, "0.6", "--", "undeformed"), (moved, "tab:red", "-", "mode shape")]
    if view == "3d":
        projections = [(0, 1, 2)]
        if ax is None:
            fig = _new_figure((7.0, 6.0))
            axes = [fig.add_subplot(projection="3d")]
        else:
            axes = [ax]
    elif view == "2d":
        projections = [(0, 2), (0, 1)]
        if ax is None:
            fig = _new_figure((10.0, 4.6))
            axes = list(fig.subplots(1, 2))
        else:
            axes = list(ax)
    else:
        raise ValueError(f"view must be '3d' or '2d', got {view!r}")
    fig = axes[0].figure
    names = "XYZ"
    for axis, dims in zip(axes, projections, strict=True):
        ring = _ring(base) * PER_MM
        axis.plot(*(ring[:, d] for d in dims), color="k", lw=1.5, label="base")
        for points, colour, style, label in shapes:
            ring = _ring(points) * PER_MM
            axis.plot(*(ring[:, d] for d in dims), color=colour, ls=style, lw=2.0,
                      label=f"platform, {label}")
            for i in range(6):
                pod = np.vstack([base[i], points[i]]) * PER_MM
                axis.plot(*(pod[:, d] for d in dims), color=colour, ls=style, lw=1.0)
        axis.set_xlabel(f"{names[dims[0]]} [mm]")
        axis.set_ylabel(f"{names[dims[1]]} [mm]")
        if len(dims) == 3:
            axis.set_zlabel(f"{names[dims[2]]} [mm]")
            span = np.ptp(np.vstack([base, joints, moved]) * PER_MM, axis=0)
            axis.set_box_aspect(np.maximum(span, 0.2 * span.max()))
        else:
            axis.set_aspect("equal", adjustable="datalim")
            axis.grid(True, alpha=0.3)
    if legend:
        axes[0].legend(fontsize="small", loc="upper left")
    text = f"shape scaled by {scale:.3g} for display"
    heading = f"{title}\n({text})" if title else text
    if ax is None:
        fig.suptitle(heading)
    else:
        axes[0].set_title(heading, fontsize="medium")
    return fig


def plot_mode_shapes(
    base_joints: ArrayLike,
    platform_joints: ArrayLike,
    mode_shapes: ArrayLike,
    *,
    f_n: ArrayLike | None = None,
    labels: ArrayLike | None = None,
    origin: ArrayLike | None = None,
    ncols: int = 3,
    title: str | None = None,
) -> Figure:
    """A grid of 3-D sketches, one per mode, each scaled to be visible.

    Parameters
    ----------
    base_joints, platform_joints : array_like, shape (6, 3)
        As for :func:`plot_mode_shape` [m].
    mode_shapes : array_like, shape (6, n_modes)
        Column ``r`` is mode ``r`` over ``(u_x, u_y, u_z, theta_x, theta_y, theta_z)``.
    f_n : array_like, shape (n_modes,), optional
        Natural frequencies [Hz], shown in the panel titles.
    labels : array_like of str, shape (n_modes,), optional
        Mode labels (dominant motion), shown in the panel titles.
    origin : array_like, shape (3,), optional
        ``{P}`` origin in ``{W}`` [m].
    ncols : int
        Panels per row.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        One legend below the panels (covering none of them), titled with what the panels'
        scale factors mean.
    """
    shapes = np.asarray(mode_shapes, dtype=float)
    if shapes.ndim != 2 or shapes.shape[0] != 6:
        raise ValueError(f"mode_shapes must be (6, n_modes), got {shapes.shape}")
    n_modes = shapes.shape[1]
    ncols = max(1, min(int(ncols), n_modes))
    nrows = -(-n_modes // ncols)
    fig = _new_figure((4.2 * ncols, 4.0 * nrows + 0.6))
    for r in range(n_modes):
        ax = fig.add_subplot(nrows, ncols, r + 1, projection="3d")
        details = []
        if labels is not None:
            details.append(str(np.asarray(labels)[r]))
        if f_n is not None:
            details.append(f"{float(np.asarray(f_n)[r]):.1f} Hz")
        heading = f"mode {r + 1}" + (": " + ", ".join(details) if details else "")
        plot_mode_shape(base_joints, platform_joints, shapes[:, r], origin=origin, ax=ax,
                        legend=False, title=heading)
    fig.legend(*fig.axes[0].get_legend_handles_labels(), loc="outside lower center",
               ncols=3, fontsize="small",
               title="each mode shape scaled for display (factor in its panel): its largest "
                     "joint displacement drawn as 25 % of the platform radius",
               title_fontsize="small")
    if title:
        fig.suptitle(title)
    return fig


def plot_platform_modes(geometry: Any, pose: Any, modes: Any, *, title: str | None = None
                        ) -> Figure:
    """Mode-shape sketches of :func:`hexvib.modal.modal_analysis` at one pose.

    Parameters
    ----------
    geometry : HexapodGeometry
        Supplies ``base_joints`` (6, 3) in ``{W}`` and ``platform_joints`` (6, 3) in ``{P}``.
    pose : Pose
        One pose: ``position`` (3,) [m] and ``rotation`` (3, 3).
    modes : ModalResult
        Modes at that pose: ``mode_shapes`` (6, 6), ``f_n`` (6,), ``labels`` (6,).
    title : str, optional
        Figure title.
    """
    position = np.asarray(pose.position, dtype=float)
    if position.shape != (3,):
        raise ValueError(f"plot_platform_modes needs one pose, got a batch {position.shape}")
    joints = position + np.asarray(geometry.platform_joints) @ np.asarray(pose.rotation).T
    return plot_mode_shapes(geometry.base_joints, joints, modes.mode_shapes, f_n=modes.f_n,
                            labels=modes.labels, origin=position, title=title)


# -- harmonic response ---------------------------------------------------------------------
def plot_harmonic_response(
    frf: FRF,
    load: ArrayLike | None = None,
    *,
    markers: ArrayLike | None = None,
    log: bool = True,
    title: str | None = None,
) -> Figure:
    """Amplitudes of the six platform DOFs against frequency.

    Parameters
    ----------
    frf : FRF
        Platform FRF: outputs are the DOFs (displacements and angles), inputs the load
        components (forces [N] and moments [N m]); any form, converted to receptance.
    load : array_like, shape (n_inputs,), optional
        Load amplitudes (may be complex) combining the inputs: the response is
        ``X = sum_i H[:, i] load[i]``, drawn as |X| in µm and µrad. Without ``load`` an FRF
        with one input is drawn as |H| in its SI unit.
    markers : array_like, optional
        Frequencies [Hz] marked by vertical lines (for example natural frequencies).
    log : bool
        Logarithmic amplitude axes, spanning at most :data:`LOG_DECADES` below each panel's
        peak (DOFs at round-off level do not stretch the axis).
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels: translations and rotations (one panel if only one kind is present).
    """
    receptance = frf.to(FRFQuantity.RECEPTANCE)
    if load is None:
        if receptance.n_inputs != 1:
            raise ValueError(
                f"the FRF has {receptance.n_inputs} inputs "
                f"({', '.join(receptance.input_names)}): give the load to combine them"
            )
        response = receptance.values[:, 0, :]
        factor = 1.0
    else:
        amplitudes = np.asarray(load, dtype=complex).ravel()
        if amplitudes.size != receptance.n_inputs:
            raise ValueError(f"load has {amplitudes.size} components for "
                             f"{receptance.n_inputs} FRF inputs")
        response = np.einsum("oik,i->ok", receptance.values, amplitudes)
        factor = PER_MICRO
    angular = np.array([ch.quantity in _ANGULAR for ch in receptance.outputs])
    groups = [(~angular, "translation", "µm"), (angular, "rotation", "µrad")]
    groups = [g for g in groups if np.any(g[0])]
    fig = _new_figure((8.0, 2.0 + 2.4 * len(groups)))
    axes = np.atleast_1d(fig.subplots(len(groups), 1, sharex=True, squeeze=False)[:, 0])
    for axis, (pick, kind, micro_unit) in zip(axes, groups, strict=True):
        amplitudes = np.abs(response[pick]) * factor
        # a panel whose DOFs do not respond at all (a symmetric load) stays linear
        draw = axis.semilogy if log and np.any(amplitudes > 0) else axis.plot
        for k, (o, amplitude) in enumerate(zip(np.flatnonzero(pick), amplitudes, strict=True)):
            name = receptance.output_names[o]
            draw(receptance.freq, amplitude, lw=1.2, ls=_STYLES[k % len(_STYLES)],
                 label=_DOF_TEXT.get(name, name))
        if draw == axis.semilogy:
            # DOFs a symmetric load leaves at round-off level would stretch the axis over
            # many decades: show LOG_DECADES below the panel's peak
            peak = float(np.max(amplitudes))
            axis.set_ylim(bottom=max(float(np.min(amplitudes[amplitudes > 0])),
                                     peak * 10.0 ** -LOG_DECADES), top=peak * 2.0)
        if load is None:
            unit = frf_unit(receptance.quantity, receptance.outputs[int(np.flatnonzero(pick)[0])],
                            receptance.inputs[0])
        else:
            unit = micro_unit
        axis.set_ylabel(f"{kind} amplitude [{unit}]")
        axis.grid(True, which="major", alpha=0.35)
        axis.legend(fontsize="small", loc="best", ncols=3)
        if markers is not None:
            for f in np.atleast_1d(np.asarray(markers, dtype=float)):
                axis.axvline(f, color="0.4", lw=0.8, ls=":")
    axes[-1].set_xlabel("frequency [Hz]")
    axes[-1].set_xlim(receptance.freq[0], receptance.freq[-1])
    if title:
        fig.suptitle(title)
    return fig


# -- milling -----------------------------------------------------------------------------------
def plot_safe_operation_map(
    spindle_speed_rpm: ArrayLike,
    height: ArrayLike,
    amplitude: ArrayLike,
    limit: float,
    *,
    log: bool = False,
    ax: Axes | None = None,
    title: str | None = None,
) -> Figure:
    """Vibration amplitude over spindle speed and platform height, with the safe region marked.

    Shown in rpm, mm and µm.

    Parameters
    ----------
    spindle_speed_rpm : array_like, shape (nx,)
        Spindle speeds [rpm].
    height : array_like, shape (ny,)
        Platform heights Z [m].
    amplitude : array_like, shape (ny, nx)
        Vibration amplitude [m] (NaN where not computed).
    limit : float
        Largest acceptable amplitude [m]; points above it are hatched as unsafe and the limit
        is drawn as a bold contour.
    log : bool
        Logarithmic colour scale (for amplitudes spanning decades).
    ax : Axes, optional
        Axes to draw into.
    title : str, optional
        Axes title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.colors import LogNorm
    from matplotlib.patches import Patch

    xs = np.asarray(spindle_speed_rpm, dtype=float)
    ys = np.asarray(height, dtype=float) * PER_MM
    values = np.asarray(amplitude, dtype=float)
    if values.shape != (ys.size, xs.size):
        raise ValueError(f"amplitude has shape {values.shape}, expected ({ys.size}, {xs.size})")
    shown = np.ma.masked_invalid(values * PER_MICRO)
    if ax is None:
        fig = _new_figure((8.0, 5.0))
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    positive = shown.compressed()[shown.compressed() > 0]
    use_log = log and positive.size > 0 and np.ptp(positive) > 0
    norm = LogNorm(positive.min(), positive.max()) if use_log else None
    mesh = ax.pcolormesh(xs, ys, shown, shading="nearest", cmap="magma_r", norm=norm)
    colorbar = fig.colorbar(mesh, ax=ax)
    colorbar.set_label("vibration amplitude [µm]")
    unsafe = np.where(np.isfinite(values), (values > limit).astype(float), np.nan)
    handles = []
    if min(values.shape) > 1 and np.nanmax(unsafe) > 0:
        ax.contourf(xs, ys, unsafe, levels=[0.5, 1.5], colors="none", hatches=["////"])
        if np.nanmin(unsafe) < 1:
            ax.contour(xs, ys, np.ma.masked_invalid(values), levels=[limit], colors="tab:blue",
                       linewidths=2.0)
        handles.append(Patch(facecolor="none", hatch="////", edgecolor="k",
                             label=f"unsafe: > {limit * PER_MICRO:.3g} µm"))
    ax.set_xlabel("spindle speed [rpm]")
    ax.set_ylabel("platform height Z [mm]")
    if handles:
        ax.legend(handles=handles, fontsize="small", loc="upper right")
    if title:
        ax.set_title(title)
    return fig


def plot_vibration_ranges(
    spindle_speed_rpm: ArrayLike,
    low: ArrayLike,
    high: ArrayLike,
    *,
    names: ArrayLike | None = None,
    limit: float | None = None,
    log: bool = False,
    ax: Axes | None = None,
    title: str | None = None,
) -> Figure:
    """Ranges (lowest to highest over the workspace, say) of vibration amplitudes, in µm.

    Parameters
    ----------
    spindle_speed_rpm : array_like, shape (n,)
        Spindle speeds [rpm].
    low, high : array_like, shape (n_series, n) or (n,)
        Lower and upper ends of each series' range [m].
    names : array_like of str, shape (n_series,), optional
        Legend text per series (for example ``"u_x"``).
    limit : float, optional
        Largest acceptable amplitude [m], drawn as a horizontal line.
    log : bool
        Logarithmic amplitude axis.
    ax : Axes, optional
        Axes to draw into.
    title : str, optional
        Axes title.

    Returns
    -------
    matplotlib.figure.Figure
        One shaded band per series between its ends, the ends drawn as lines.
    """
    xs = np.asarray(spindle_speed_rpm, dtype=float).ravel()
    lows = np.atleast_2d(np.asarray(low, dtype=float)) * PER_MICRO
    highs = np.atleast_2d(np.asarray(high, dtype=float)) * PER_MICRO
    if lows.shape != highs.shape or lows.shape[1] != xs.size:
        raise ValueError(f"low {lows.shape} and high {highs.shape} must both be "
                         f"(n_series, {xs.size})")
    labels = ([f"series {k + 1}" for k in range(lows.shape[0])] if names is None
              else [str(n) for n in np.asarray(names).ravel()])
    if ax is None:
        fig = _new_figure((8.0, 4.6))
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    for k, (lo, hi, label) in enumerate(zip(lows, highs, labels, strict=True)):
        (line,) = ax.plot(xs, hi, lw=1.2, ls=_STYLES[k % len(_STYLES)],
                          label=_DOF_TEXT.get(label, label))
        ax.plot(xs, lo, lw=0.8, ls=_STYLES[k % len(_STYLES)], color=line.get_color())
        ax.fill_between(xs, lo, hi, color=line.get_color(), alpha=0.18, lw=0)
    if limit is not None:
        ax.axhline(limit * PER_MICRO, color="tab:red", lw=1.5, ls="-.",
                   label=f"limit {limit * PER_MICRO:.3g} µm")
    if log:
        ax.set_yscale("log")
    ax.set_xlabel("spindle speed [rpm]")
    ax.set_ylabel("vibration amplitude [µm]")
    ax.grid(True, alpha=0.35)
    ax.legend(fontsize="small", loc="best")
    if title:
        ax.set_title(title)
    return fig



# -- adapters ----------------------------------------------------------------------------------
_AXIS_DISPLAY = {"x": ("X", "mm", PER_MM), "y": ("Y", "mm", PER_MM),
                 "z": ("platform height Z", "mm", PER_MM), "mass": ("moving mass", "kg", 1.0),
                 "rx": ("angle about x", "deg", PER_DEG), "ry": ("angle about y", "deg", PER_DEG),
                 "rz": ("angle about z", "deg", PER_DEG), "pods": ("pod table", "index", 1.0)}


def plot_sweep(
    frequency_map: Any,
    *,
    mode: int = 0,
    reference: tuple[ArrayLike, ArrayLike] | None = None,
    title: str | None = None,
) -> Figure:
    """Figure of a :class:`hexvib.sweep.FrequencyMap` with one or two varying axes.

    Parameters
    ----------
    frequency_map : FrequencyMap
        Supplies ``squeeze()``, ``axis_names``, ``axes`` (SI), ``f_n`` (*grid, 6) [Hz] and
        ``labels`` (*grid, 6).
    mode : int
        For a 2-D map, which mode (in ascending order, 0 = lowest) is mapped.
    reference : (array_like, array_like), optional
        Comparison points for a 1-D map (:func:`plot_frequency_map`), in SI.
    title : str, optional
        Title.

    Returns
    -------
    matplotlib.figure.Figure
        One line per mode label against the axis (1-D), or a colour map of one mode's
        frequency (2-D, first axis horizontal).
    """
    fmap = frequency_map.squeeze()
    names = tuple(fmap.axis_names)
    if len(names) == 1:
        label, unit, factor = _AXIS_DISPLAY.get(names[0], (names[0], "", 1.0))
        return plot_frequency_map(fmap.axes[0], fmap.f_n, mode_labels=fmap.labels,
                                  x_label=label, x_unit=unit, x_scale=factor,
                                  reference=reference, title=title)
    if len(names) == 2:
        (x_label, x_unit, x_factor), (y_label, y_unit, y_factor) = (
            _AXIS_DISPLAY.get(n, (n, "", 1.0)) for n in names)
        if (x_unit, x_factor) != (y_unit, y_factor):
            raise ValueError(f"a 2-D map needs axes in one unit, got {names[0]} [{x_unit}] "
                             f"and {names[1]} [{y_unit}]")
        values = np.asarray(fmap.f_n)[..., mode].T  # rows follow the second axis
        return plot_workspace_map(fmap.axes[0], fmap.axes[1], values, x_label=x_label,
                                  y_label=y_label, xy_unit=x_unit, xy_scale=x_factor,
                                  value_label=f"natural frequency of mode {mode + 1}",
                                  title=title)
    raise ValueError(f"plot_sweep draws 1-D or 2-D maps; this one varies {', '.join(names)}")
