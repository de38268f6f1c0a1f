"""The platform report's figures: small picklable specifications and the functions drawing them.

:func:`platform_figures` extracts from a :class:`~hexvib.study.PlatformStudy` what each figure
shows (a frequency map, one configuration's sweep, per-cut amplitude ranges ...) and submits
it to the active :class:`modalid.report.render.FigureRenderer`, which draws the figures in
worker processes while the report's data files are written. The drawing functions below are
module-level so that a worker finds them by name; they take only those extracted pieces.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from hexvib.chatter import StabilityLobes
from hexvib.configurations import TableConfiguration
from hexvib.geometry import HexapodGeometry
from hexvib.modal import ModalResult
from hexvib.model import DOFS
from hexvib.plot_milling import one_configuration
from hexvib.safemap import speed_bands
from hexvib.spindle import SpindleSweep
from hexvib.study import HarmonicStudy, PlatformStudy
from hexvib.sweep import FrequencyMap
from modalid.plot import plot_pod_table
from modalid.report.render import RenderedFigure, active_renderer
from modalid.units import PER_MICRO, PER_MM

if TYPE_CHECKING:
    from matplotlib.figure import Figure

FIGURE_DPI = 100.0
"""Resolution of the report's figures [dots per inch]."""


def _figure(size: tuple[float, float]) -> Figure:
    from modalid.plot_layout import new_figure

    return new_figure(size)


def _paper_table3(study: PlatformStudy, mass: float) -> tuple[NDArray[np.float64],
                                                                NDArray[np.float64]]:
    """Table 3 (analytical) at the configurations with ``mass``: heights [m], (n, 6) [Hz]."""
    rows = [r for r in study.comparison_of(3)]
    heights, values = [], []
    for configuration in study.configurations:
        if not np.isclose(configuration.mass, mass):
            continue
        case = f"configuration {configuration.number}"
        found = [r.paper for r in rows if r.case == case]
        if found:
            heights.append(configuration.height)
            values.append(found)
    if not heights:
        return np.zeros(0), np.zeros((0, 6))
    return np.array(heights), np.array(values)


def _height_figure(fmap: FrequencyMap,
                   references: Sequence[tuple[NDArray[np.float64], NDArray[np.float64]]]
                   ) -> Figure:
    """One panel per moving mass; ``references[m]`` = paper Table 3 (heights [m], f [Hz])."""
    from hexvib.plot import plot_frequency_map

    masses, heights = fmap.axis("mass"), fmap.axis("z")
    fig = _figure((11.0, 4.6))
    axes = fig.subplots(1, masses.size, sharey=True, squeeze=False)[0]
    for m, (ax, mass) in enumerate(zip(axes, masses, strict=True)):
        ref_h, ref_f = references[m]
        plot_frequency_map(heights, fmap.f_n[m], mode_labels=fmap.labels[m], ax=ax,
                           reference=(ref_h, ref_f) if ref_h.size else None,
                           reference_label="paper Table 3 (analytical)",
                           marked=fmap.extrapolated[m], title=f"moving mass {mass:g} kg")
        if m < masses.size - 1 and ax.get_legend() is not None:
            ax.get_legend().remove()
    return fig


def _payload_figure(fmap: FrequencyMap) -> Figure:
    from hexvib.plot import plot_frequency_map

    heights, masses = fmap.axis("z"), fmap.axis("mass")
    fig = _figure((11.0, 4.2))
    axes = fig.subplots(1, heights.size, sharey=True, squeeze=False)[0]
    for h, (ax, height) in enumerate(zip(axes, heights, strict=True)):
        plot_frequency_map(masses, fmap.f_n[:, h], mode_labels=fmap.labels[:, h], ax=ax,
                           x_label="moving mass", x_unit="kg", x_scale=1.0,
                           marked=fmap.extrapolated[:, h], title=f"Z = {height * PER_MM:g} mm")
        if h < heights.size - 1 and ax.get_legend() is not None:
            ax.get_legend().remove()
    return fig


def _xy_figure(fmap: FrequencyMap) -> Figure:
    from hexvib.plot import plot_workspace_map

    x, y, z = fmap.axis("x"), fmap.axis("y"), fmap.axis("z")
    fig = _figure((12.0, 4.0))
    axes = fig.subplots(1, z.size, squeeze=False)[0]
    lowest = np.asarray(fmap.f_n)[..., 0]  # (x, y, z)
    for k, ax in enumerate(axes):
        plot_workspace_map(x, y, lowest[:, :, k].T, ax=ax, value_label="lowest f_n",
                           marked=fmap.extrapolated[:, :, k].T, title=f"Z = {z[k] * PER_MM:g} mm")
    return fig


def _mode_figure(geometry: HexapodGeometry, configuration: TableConfiguration,
                 modes: ModalResult) -> Figure:
    from hexvib.plot import plot_platform_modes

    return plot_platform_modes(geometry, configuration.pose, modes,
                               title=f"Configuration {configuration.number}: "
                               f"{configuration.label}")


def _harmonic_figure(harmonic: HarmonicStudy) -> Figure:
    from hexvib.plot import plot_harmonic_response

    case = harmonic.case
    return plot_harmonic_response(
        harmonic.frf, load=case.load, markers=harmonic.f_d,
        title=f"F = {list(case.force)} N at Z = {case.position[2] * PER_MM:g} mm, "
        f"{case.mass:g} kg (dotted: natural frequencies)")


def _ranges_figure(speeds: NDArray[np.float64], low: NDArray[np.float64],
                   high: NDArray[np.float64], titles: Sequence[str], limit: float) -> Figure:
    """One panel per cut: ``low`` / ``high`` (n_cut, 3, n_speed) [m] over the configurations."""
    from hexvib.plot import plot_vibration_ranges

    fig = _figure((11.0, 4.4 * len(titles)))
    axes = fig.subplots(len(titles), 1, squeeze=False)[:, 0]
    for k, (ax, title) in enumerate(zip(axes, titles, strict=True)):
        plot_vibration_ranges(speeds, low[k], high[k], names=DOFS[:3], limit=limit, log=True,
                              ax=ax, title=title)
    return fig


def distinct_cuts(study: PlatformStudy) -> list[int]:
    """Cuts whose vibration differs from every earlier cut's (up = down milling at a_e = D)."""
    assert study.milling is not None  # called only when the study has it
    amplitude = study.milling.sweep.amplitude
    kept: list[int] = []
    for o in range(amplitude.shape[1]):
        if not any(np.allclose(amplitude[:, o], amplitude[:, k], rtol=1e-12, atol=0.0)
                   for k in kept):
            kept.append(o)
    return kept


def _sweep_figure(sweep: SpindleSweep) -> Figure:
    from hexvib.plot_milling import plot_spindle_sweep

    return plot_spindle_sweep(sweep, 0)


def _safe_figure(speeds: NDArray[np.float64], forced_safe: NDArray[np.bool_],
                 config_labels: Sequence[str], titles: Sequence[str], limit: float) -> Figure:
    """Safe (green) and unsafe (red) spindle-speed bands per configuration, one panel per cut;
    ``forced_safe`` is (n_config, n_cut, n_speed)."""
    from matplotlib.patches import Patch

    n_config = len(config_labels)
    fig = _figure((11.0, 1.0 + (0.4 * n_config + 0.8) * len(titles)))
    axes = fig.subplots(len(titles), 1, sharex=True, squeeze=False)[:, 0]
    colours = {True: "tab:green", False: "tab:red"}
    for k, (ax, title) in enumerate(zip(axes, titles, strict=True)):
        for c in range(n_config):
            mask = forced_safe[c, k]
            for state in (True, False):
                bands = speed_bands(mask if state else ~mask, speeds)
                ax.broken_barh([(low, high - low) for low, high in bands], (c - 0.35, 0.7),
                               facecolors=colours[state], edgecolors=colours[state],
                               linewidth=0.6)
        ax.set_yticks(range(n_config), labels=list(config_labels))
        ax.set_ylim(n_config - 0.5, -0.5)
        ax.set_xlim(speeds[0], speeds[-1])
        ax.grid(True, axis="x", alpha=0.35)
        ax.set_title(title, fontsize="medium")
    axes[-1].set_xlabel("spindle speed [rpm]")
    text = f"{limit * PER_MICRO:g} µm"
    fig.legend(handles=[Patch(color=colours[True], label=f"every translation <= {text}"),
                        Patch(color=colours[False], label=f"above {text}")],
               fontsize="small", loc="outside upper right", ncols=2)
    return fig


def _lobes_figure(lobes: StabilityLobes, speeds: NDArray[np.float64],
                  depths: dict[str, float], title: str) -> Figure:
    from hexvib.plot_milling import plot_stability_lobes

    fig = plot_stability_lobes(lobes, speeds, axial_depths=depths)
    fig.axes[0].set_title(title)
    return fig


def sketched_configurations(study: PlatformStudy) -> list[int]:
    """Indices of the configurations drawn as mode shapes and lobes: stiffest and softest
    (none when the study computed no configuration)."""
    return _sketched(len(study.configurations))


def _sketched(n_configurations: int) -> list[int]:
    return sorted({0, n_configurations - 1}) if n_configurations else []


def start_platform_figures(stage: str, parts: Mapping[str, Any], *,
                           dpi: float = FIGURE_DPI) -> None:
    """Submit the figures of a study stage as soon as it is computed (the study's ``ready``).

    Each is submitted with the very arguments :func:`platform_figures` gives it later, so the
    active renderer (:class:`~modalid.report.render.FigureRenderer`), which keeps a figure
    under the digest of its specification, hands the finished one back then: the workers draw
    the pod table, the maps, the mode shapes and the harmonic case while the milling study
    runs. Outside a renderer block nothing is drawn here.
    """
    renderer = active_renderer()
    if stage == "modes":
        figures = [(plot_pod_table, (parts["pods"],), "png")]
        figures += [(_mode_figure, (parts["geometry"], parts["configurations"][index],
                                    parts["modes"][index]), "svg")
                    for index in _sketched(len(parts["configurations"]))]
    elif stage == "maps":
        figures = [(_payload_figure, (parts["payload_map"],), "png"),
                   (_xy_figure, (parts["xy_map"],), "png")]
    elif stage == "harmonic":
        figures = [(_harmonic_figure, (parts["harmonic"],), "png")]
    else:
        return
    for function, args, image in figures:
        renderer.submit(function, *args, dpi=dpi, format=image)


def most_affected_configuration(study: PlatformStudy) -> int:
    """Index of the configuration with the largest u_x amplitude of any cut (the study must
    hold its milling part)."""
    if study.milling is None:
        raise ValueError("the study has no milling part")
    return int(np.argmax(study.milling.sweep.amplitude[:, :, 0].max(axis=(1, 2))))


def platform_figures(study: PlatformStudy, *, dpi: float = FIGURE_DPI
                     ) -> dict[str, RenderedFigure]:
    """Submit every figure of the platform report to the active renderer.

    Parameters
    ----------
    study : PlatformStudy
    dpi : float
        Resolution [dots per inch].

    Returns
    -------
    dict
        ``"pods"``, ``"height"``, ``"payload"``, ``"xy"``, ``"mode-<i>"`` and ``"lobes-<i>"``
        for the :func:`sketched_configurations`, ``"harmonic"``, ``"ranges"``, ``"sweep"``
        (the :func:`most_affected_configuration`) and ``"safe"``: each a
        :class:`~modalid.report.render.RenderedFigure` to pass to ``HtmlReport.figure``
        (PNG, the mode-shape sketches SVG).
    """
    renderer = active_renderer()
    references = [_paper_table3(study, float(mass)) for mass in study.height_map.axis("mass")]
    figures = {
        "pods": renderer.submit(plot_pod_table, study.pods, dpi=dpi),
        "height": renderer.submit(_height_figure, study.height_map, references, dpi=dpi),
        "payload": renderer.submit(_payload_figure, study.payload_map, dpi=dpi),
        "xy": renderer.submit(_xy_figure, study.xy_map, dpi=dpi),
    }
    if study.harmonic is not None:
        figures["harmonic"] = renderer.submit(_harmonic_figure, study.harmonic, dpi=dpi)
    for index in sketched_configurations(study):
        figures[f"mode-{index}"] = renderer.submit(
            _mode_figure, study.geometry, study.configurations[index], study.modes[index],
            dpi=dpi, format="svg")  # line sketches: 40 % of the PNG's size
    milling = study.milling
    if milling is None:  # a partly covered study: no milling section
        return figures
    sweep = milling.sweep
    shown = distinct_cuts(study)
    titles = [sweep.operations[o] for o in shown]
    n_config = len(study.configurations)
    amplitude = sweep.amplitude[:, shown, :3]  # (n_config, n_cut, 3, n_speed)
    figures["ranges"] = renderer.submit(
        _ranges_figure, sweep.spindle_speed_rpm, amplitude.min(axis=0), amplitude.max(axis=0),
        [f"{t}: range over the {n_config} configurations" for t in titles],
        milling.safe_map.limit, dpi=dpi)
    figures["sweep"] = renderer.submit(
        _sweep_figure, one_configuration(sweep, most_affected_configuration(study), shown),
        dpi=dpi)
    figures["safe"] = renderer.submit(
        _safe_figure, sweep.spindle_speed_rpm, milling.safe_map.forced_safe[:, shown],
        [f"{cfg.number}: {cfg.label}" for cfg in study.configurations], titles,
        milling.safe_map.limit, dpi=dpi)
    if milling.lobes is not None:
        depths: dict[str, float] = {}
        for cut in milling.conditions:
            depths.setdefault(cut.operation.value, cut.axial_depth)
        for index in sketched_configurations(study):
            configuration = study.configurations[index]
            figures[f"lobes-{index}"] = renderer.submit(
                _lobes_figure, milling.lobes[index][0], sweep.spindle_speed_rpm, depths,
                f"Configuration {configuration.number}: {configuration.label}", dpi=dpi)
    return figures
