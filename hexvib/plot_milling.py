"""Figures of milling forces, spindle-speed sweeps, stability lobes and safe maps.

Each function builds a ``matplotlib.figure.Figure`` (no pyplot state, matplotlib imported
inside the functions) and returns it; the data come from :mod:`hexvib.milling`,
:mod:`hexvib.spindle`, :mod:`hexvib.safemap` and :mod:`hexvib.chatter`.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hexvib.chatter import StabilityLobes
from hexvib.milling import MillingCondition, cutting_forces, force_harmonics
from hexvib.safemap import SafeOperationMap
from hexvib.spindle import SpindleSweep
from modalid.report.render import RenderedFigure, active_renderer
from modalid.units import PER_MICRO, PER_MM

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["MAP_DPI", "map_figures", "one_configuration", "plot_cutting_forces",
           "plot_machining_map", "plot_spindle_sweep", "plot_stability_lobes",
           "start_sweep_figures"]

_CUT_STYLES = {"roughing": ("tab:red", "--"), "finishing": ("tab:blue", "-.")}
"""Colour and line style of each operation's lines (a cut's name starts with it)."""
_OTHER_STYLES = (("tab:purple", ":"), ("tab:brown", (0, (5, 2, 1, 2))))
MAP_DPI = 110.0
"""Resolution of the figures ``hexvib map`` writes [dots per inch]."""


def _figure(size: tuple[float, float]) -> Figure:
    from modalid.plot_layout import new_figure

    return new_figure(size)


def plot_cutting_forces(condition: MillingCondition, *, n_harmonics: int = 10) -> Figure:
    """Cutting forces and torque over one revolution, with a truncated Fourier series.

    Parameters
    ----------
    condition : MillingCondition
    n_harmonics : int
        Harmonics of the dashed series overlay.
    """
    theta = np.linspace(0.0, 2.0 * np.pi, 1441)
    loads = cutting_forces(condition, theta)
    series = force_harmonics(condition, n_harmonics).synthesize(theta)
    fig = _figure((8.0, 5.0))
    top, bottom = fig.subplots(2, 1, sharex=True)
    degrees = np.rad2deg(theta)
    for i, name in enumerate(("$F_x$", "$F_y$", "$F_z$")):
        (line,) = top.plot(degrees, loads[i], label=name)
        top.plot(degrees, series[i], "--", color=line.get_color(), linewidth=0.8)
    bottom.plot(degrees, loads[3], label="$T_c$")
    bottom.plot(degrees, series[3], "--", linewidth=0.8, label=f"{n_harmonics} harmonics")
    top.set_ylabel("force [N]")
    bottom.set_ylabel("torque [N m]")
    bottom.set_xlabel("cutter angle of tooth 1 [deg]")
    top.legend(loc="upper right")
    bottom.legend(loc="upper right")
    top.set_title(f"{condition.operation.value}, {condition.direction.value} milling: "
                  f"a = {condition.axial_depth * PER_MM:g} mm, f_z = "
                  f"{condition.feed_per_tooth * PER_MM:g} mm, Z = {condition.n_teeth}")
    return fig


def _cut_style(label: str, index: int) -> tuple[str, str]:
    """Colour (by operation, :data:`_CUT_STYLES`) and line style (solid up, dotted down
    milling) of a cut ``"<operation>-<direction>"``."""
    operation, _, direction = label.partition("-")
    colour = _CUT_STYLES.get(operation, _OTHER_STYLES[index % len(_OTHER_STYLES)])[0]
    return colour, ":" if direction == "down" else "-"


def plot_spindle_sweep(sweep: SpindleSweep, configuration: int = 0) -> Figure:
    """Vibration amplitude of each DOF against spindle speed, one curve per cut.

    Translations in µm, rotations in µrad, logarithmic amplitude axes; roughing and
    finishing in their own colours, down milling dotted.
    """
    fig = _figure((11.0, 6.0))
    axes = fig.subplots(2, 3, sharex=True)
    speeds = sweep.spindle_speed_rpm
    for d, (ax, name) in enumerate(zip(axes.ravel(), sweep.dofs, strict=True)):
        values = sweep.amplitude[configuration, :, d] * PER_MICRO
        excited = np.any(values > 0)
        for o, label in enumerate(sweep.operations):
            colour, style = _cut_style(label, o)
            ax.plot(speeds, np.where(values[o] > 0, values[o], np.nan), linewidth=0.7,
                    color=colour, linestyle=style, label=label)
        if excited:
            ax.set_yscale("log")
        else:
            ax.text(0.5, 0.5, "not excited", transform=ax.transAxes, ha="center")
        unit = "µm" if name.startswith("u_") else "µrad"
        ax.set_title(name)
        ax.set_ylabel(f"amplitude [{unit}]")
    for ax in axes[1]:
        ax.set_xlabel("spindle speed [rpm]")
    axes[0, 0].legend(fontsize="small")
    fig.suptitle(sweep.configurations[configuration])
    return fig


def plot_stability_lobes(lobes: StabilityLobes, spindle_speed_rpm: ArrayLike, *,
                         axial_depths: dict[str, float] | None = None,
                         show_lobes: bool = False,
                         operating: tuple[ArrayLike, ArrayLike] | None = None) -> Figure:
    """Chatter stability limit (lower envelope of the lobes) against spindle speed.

    Depths in mm on a logarithmic axis, speeds in rpm.

    Parameters
    ----------
    lobes : StabilityLobes
        From :func:`hexvib.chatter.stability_lobes`.
    spindle_speed_rpm : array_like
        Speeds to draw [rpm]; they set the x range.
    axial_depths : dict, optional
        Cuts to mark as horizontal lines, name -> axial depth [m]; roughing and finishing
        each have their own colour and line style (:data:`_CUT_STYLES`), in the legend.
    show_lobes : bool
        Also draw every lobe ``k`` of every eigenvalue (thin grey lines).
    operating : (array_like, array_like), optional
        Operating points as (spindle speeds [rpm], axial depths [m]), drawn as stars.
    """
    speeds = np.asarray(spindle_speed_rpm, dtype=float)
    limit = lobes.limit_at(speeds)
    fig = _figure((8.0, 4.5))
    ax = fig.add_subplot()
    if show_lobes:
        lobe_speed = np.asarray(lobes.spindle_speed_rpm, dtype=float)
        for e in range(lobe_speed.shape[0]):
            for k in range(lobe_speed.shape[1]):
                ax.plot(lobe_speed[e, k], lobes.depth_limit[e] * PER_MM, color="0.55", lw=0.7,
                        label="lobes" if e == 0 and k == 0 else None)
        ax.set_xlim(speeds[0], speeds[-1])
    ax.semilogy(speeds, np.where(np.isfinite(limit), limit, np.nan) * PER_MM, color="k",
                linewidth=0.8, label="stability limit")
    ax.axhline(lobes.critical_depth * PER_MM, color="grey", linestyle=":",
               label=f"absolute limit {lobes.critical_depth * PER_MM:.3g} mm")
    for k, (name, depth) in enumerate((axial_depths or {}).items()):
        colour, style = _CUT_STYLES.get(name, _OTHER_STYLES[k % len(_OTHER_STYLES)])
        ax.axhline(depth * PER_MM, color=colour, linestyle=style, linewidth=1.4,
                   label=f"{name}: a = {depth * PER_MM:g} mm")
    if operating is not None:
        ax.plot(np.asarray(operating[0], dtype=float),
                np.asarray(operating[1], dtype=float) * PER_MM, "k*", ms=10, ls="none",
                label="operating point")
    ax.set_xlabel("spindle speed [rpm]")
    ax.set_ylabel("axial depth [mm]")
    ax.legend(fontsize="small")
    return fig


def plot_machining_map(safe_map: SafeOperationMap, operation: int, mass: float) -> Figure:
    """Largest translation amplitude over spindle speed and platform height for one mass.

    Uses :func:`hexvib.plot.plot_safe_operation_map`; configurations of the sweep with the
    given moving mass [kg] form the height axis; the amplitude limit is contoured.
    """
    return _machining_map(*_machining_map_data(safe_map, operation, mass))


def _machining_map_data(safe_map: SafeOperationMap, operation: int, mass: float
                        ) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                   NDArray[np.float64], float, str]:
    """What :func:`plot_machining_map` draws: speeds [rpm], heights [m], amplitude (n_height,
    n_speed) [m], limit [m], title."""
    sweep = safe_map.sweep
    rows = np.nonzero(np.isclose(sweep.masses, mass))[0]
    if rows.size == 0:
        raise ValueError(f"no configuration with mass {mass:g} kg in the sweep")
    rows = rows[np.argsort(sweep.heights[rows])]
    amplitude = sweep.amplitude[rows, operation, :3].max(axis=1)
    return (sweep.spindle_speed_rpm, sweep.heights[rows], amplitude, safe_map.limit,
            f"{sweep.operations[operation]}, {mass:g} kg: max(|u_x|, |u_y|, |u_z|)")


def _machining_map(speeds: NDArray[np.float64], heights: NDArray[np.float64],
                   amplitude: NDArray[np.float64], limit: float, title: str) -> Figure:
    from hexvib.plot import plot_safe_operation_map

    return plot_safe_operation_map(speeds, heights, amplitude, limit, log=True, title=title)


def one_configuration(sweep: SpindleSweep, configuration: int,
                      cuts: Sequence[int] | None = None) -> SpindleSweep:
    """The sweep of one configuration (and of the given cuts, default all), for a figure."""
    kept = list(range(len(sweep.operations)) if cuts is None else cuts)
    return replace(sweep, configurations=(sweep.configurations[configuration],),
                   heights=sweep.heights[[configuration]], masses=sweep.masses[[configuration]],
                   operations=tuple(sweep.operations[o] for o in kept),
                   peak_to_peak=sweep.peak_to_peak[[configuration]][:, kept],
                   mean=sweep.mean[[configuration]][:, kept],
                   n_teeth=tuple(sweep.n_teeth[o] for o in kept),
                   force_harmonics=tuple(sweep.force_harmonics[o] for o in kept),
                   f_d=sweep.f_d[[configuration]], zeta=sweep.zeta[[configuration]])


def _lobes_figure(lobes: StabilityLobes, speeds: NDArray[np.float64],
                  depths: dict[str, float]) -> Figure:
    return plot_stability_lobes(lobes, speeds, axial_depths=depths)


def start_sweep_figures(sweep: SpindleSweep) -> None:
    """Submit the ``sweep_<c>.png`` figures of :func:`map_figures` to the active renderer now,
    so that they render while the rest of the map is computed (:func:`map_figures` then finds
    them by their specification)."""
    renderer = active_renderer()
    for c in range(len(sweep.configurations)):
        renderer.submit(plot_spindle_sweep, one_configuration(sweep, c), dpi=MAP_DPI)


def map_figures(sweep: SpindleSweep, lobes: Sequence[Sequence[StabilityLobes]] | None,
                safe_map: SafeOperationMap, conditions: Sequence[MillingCondition],
                folder: Path) -> Iterator[tuple[Path, RenderedFigure]]:
    """The figures of ``hexvib map``, all submitted to the active renderer before the first
    is yielded: ``sweep_<c>.png`` and ``lobes_<c>.png`` per configuration, and
    ``map_<cut>_<mass>kg.png`` per cut and moving mass with two or more heights (cuts with
    identical amplitudes, such as up and down milling of a full-width cut, share one figure
    titled with all their names, rendered once and written under each name).

    Yields
    ------
    (Path, RenderedFigure)
        Where each figure goes in ``folder``, and the figure being rendered.
    """
    renderer = active_renderer()
    depths = {f"{c.operation.value}": c.axial_depth for c in conditions}
    figures: list[tuple[Path, RenderedFigure]] = []
    for c in range(len(sweep.configurations)):
        figures.append((folder / f"sweep_{c + 1}.png", renderer.submit(
            plot_spindle_sweep, one_configuration(sweep, c), dpi=MAP_DPI)))
        if lobes is not None:
            figures.append((folder / f"lobes_{c + 1}.png", renderer.submit(
                _lobes_figure, lobes[c][0], sweep.spindle_speed_rpm, depths, dpi=MAP_DPI)))
    for mass in np.unique(sweep.masses):
        if np.sum(np.isclose(sweep.masses, mass)) < 2:
            continue
        data = [_machining_map_data(safe_map, o, float(mass))
                for o in range(len(sweep.operations))]
        for o, op in enumerate(sweep.operations):
            # cuts with the same amplitudes (up and down milling of a full-width cut) share
            # one figure titled with all their names: rendered once, written under each name
            same = [sweep.operations[p] for p in range(len(data))
                    if np.array_equal(data[p][2], data[o][2])]
            speeds, heights, amplitude, limit, title = data[o]
            figures.append((folder / f"map_{op}_{mass:g}kg.png", renderer.submit(
                _machining_map, speeds, heights, amplitude, limit,
                ", ".join(same) + title[len(op):], dpi=MAP_DPI)))
    yield from figures
