"""The platform report's figures (matplotlib, headless Figure objects)."""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from hexvib.model import DOFS
from hexvib.report.tables import _MICRO, _MM, _bands
from hexvib.study import PlatformStudy

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def _figure(size: tuple[float, float]) -> Figure:
    from matplotlib.figure import Figure

    return Figure(figsize=size, layout="constrained")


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


def _height_figure(study: PlatformStudy) -> Figure:
    from hexvib.plot import plot_frequency_map

    fmap = study.height_map
    masses, heights = fmap.axis("mass"), fmap.axis("z")
    fig = _figure((11.0, 4.6))
    axes = fig.subplots(1, masses.size, sharey=True, squeeze=False)[0]
    for m, (ax, mass) in enumerate(zip(axes, masses, strict=True)):
        ref_h, ref_f = _paper_table3(study, float(mass))
        plot_frequency_map(heights, fmap.f_n[m], mode_labels=fmap.labels[m], ax=ax,
                           reference=(ref_h, ref_f) if ref_h.size else None,
                           reference_label="paper Table 3 (analytical)",
                           marked=fmap.extrapolated[m], title=f"moving mass {mass:g} kg")
        if m < masses.size - 1 and ax.get_legend() is not None:
            ax.get_legend().remove()
    return fig


def _payload_figure(study: PlatformStudy) -> Figure:
    from hexvib.plot import plot_frequency_map

    fmap = study.payload_map
    heights, masses = fmap.axis("z"), fmap.axis("mass")
    fig = _figure((11.0, 4.2))
    axes = fig.subplots(1, heights.size, sharey=True, squeeze=False)[0]
    for h, (ax, height) in enumerate(zip(axes, heights, strict=True)):
        plot_frequency_map(masses, fmap.f_n[:, h], mode_labels=fmap.labels[:, h], ax=ax,
                           x_label="moving mass", x_unit="kg", x_scale=1.0,
                           marked=fmap.extrapolated[:, h], title=f"Z = {height * _MM:g} mm")
        if h < heights.size - 1 and ax.get_legend() is not None:
            ax.get_legend().remove()
    return fig


def _xy_figure(study: PlatformStudy) -> Figure:
    from hexvib.plot import plot_workspace_map

    fmap = study.xy_map
    x, y, z = fmap.axis("x"), fmap.axis("y"), fmap.axis("z")
    fig = _figure((12.0, 4.0))
    axes = fig.subplots(1, z.size, squeeze=False)[0]
    lowest = np.asarray(fmap.f_n)[..., 0]  # (x, y, z)
    for k, ax in enumerate(axes):
        plot_workspace_map(x, y, lowest[:, :, k].T, ax=ax, value_label="lowest f_n",
                           marked=fmap.extrapolated[:, :, k].T, title=f"Z = {z[k] * _MM:g} mm")
    return fig


def _mode_figure(study: PlatformStudy, index: int) -> Figure:
    from hexvib.plot import plot_platform_modes

    configuration = study.configurations[index]
    return plot_platform_modes(study.geometry, configuration.pose, study.modes[index],
                               title=f"Configuration {configuration.number}: "
                               f"{configuration.label}")


def _harmonic_figure(study: PlatformStudy) -> Figure:
    assert study.harmonic is not None  # called only when the study has it
    from hexvib.plot import plot_harmonic_response

    harmonic = study.harmonic
    case = harmonic.case
    return plot_harmonic_response(
        harmonic.frf, load=case.load, markers=harmonic.natural_frequencies,
        title=f"F = {list(case.force)} N at Z = {case.position[2] * _MM:g} mm, "
        f"{case.mass:g} kg (dotted: natural frequencies)")


def _ranges_figure(study: PlatformStudy) -> Figure:
    assert study.milling is not None  # called only when the study has it
    from hexvib.plot import plot_vibration_ranges

    milling = study.milling
    sweep = milling.sweep
    shown = _distinct_cuts(study)
    fig = _figure((11.0, 4.4 * len(shown)))
    axes = fig.subplots(len(shown), 1, squeeze=False)[:, 0]
    for ax, o in zip(axes, shown, strict=True):
        amplitude = sweep.amplitude[:, o, :3]  # (n_config, 3, n_speed)
        plot_vibration_ranges(sweep.spindle_speed_rpm, amplitude.min(axis=0),
                              amplitude.max(axis=0), names=DOFS[:3],
                              limit=milling.safe_map.limit, log=True, ax=ax,
                              title=f"{sweep.operations[o]}: range over the "
                              f"{len(study.configurations)} configurations")
    return fig


def _distinct_cuts(study: PlatformStudy) -> list[int]:
    """Cuts whose vibration differs from every earlier cut's (up = down milling at a_e = D)."""
    assert study.milling is not None  # called only when the study has it
    amplitude = study.milling.sweep.amplitude
    kept: list[int] = []
    for o in range(amplitude.shape[1]):
        if not any(np.allclose(amplitude[:, o], amplitude[:, k], rtol=1e-12, atol=0.0)
                   for k in kept):
            kept.append(o)
    return kept


def _sweep_figure(study: PlatformStudy, index: int) -> Figure:
    assert study.milling is not None  # called only when the study has it
    from hexvib.plot_milling import plot_spindle_sweep

    sweep = study.milling.sweep
    kept = _distinct_cuts(study)
    shown = replace(sweep, operations=tuple(sweep.operations[o] for o in kept),
                    peak_to_peak=sweep.peak_to_peak[:, kept], mean=sweep.mean[:, kept],
                    n_teeth=tuple(sweep.n_teeth[o] for o in kept),
                    force_harmonics=tuple(sweep.force_harmonics[o] for o in kept))
    return plot_spindle_sweep(shown, index)


def _safe_figure(study: PlatformStudy) -> Figure:
    """Safe (green) and unsafe (red) spindle-speed bands per configuration, one panel per cut."""
    assert study.milling is not None  # called only when the study has it
    from matplotlib.patches import Patch

    safe = study.milling.safe_map
    sweep = safe.sweep
    speeds = sweep.spindle_speed_rpm
    shown = _distinct_cuts(study)
    n_config = len(study.configurations)
    fig = _figure((11.0, 1.0 + (0.4 * n_config + 0.8) * len(shown)))
    axes = fig.subplots(len(shown), 1, sharex=True, squeeze=False)[:, 0]
    colours = {True: "tab:green", False: "tab:red"}
    for ax, o in zip(axes, shown, strict=True):
        for c in range(n_config):
            mask = safe.forced_safe[c, o]
            for state in (True, False):
                bands = _bands(mask if state else ~mask, speeds)
                ax.broken_barh([(low, high - low) for low, high in bands], (c - 0.35, 0.7),
                               facecolors=colours[state], edgecolors=colours[state],
                               linewidth=0.6)
        ax.set_yticks(range(n_config), labels=[f"{cfg.number}: {cfg.label}"
                                               for cfg in study.configurations])
        ax.set_ylim(n_config - 0.5, -0.5)
        ax.set_xlim(speeds[0], speeds[-1])
        ax.grid(True, axis="x", alpha=0.35)
        ax.set_title(f"{sweep.operations[o]}", fontsize="medium")
    axes[-1].set_xlabel("spindle speed [rpm]")
    limit = f"{safe.limit * _MICRO:g} µm"
    fig.legend(handles=[Patch(color=colours[True], label=f"every translation <= {limit}"),
                        Patch(color=colours[False], label=f"above {limit}")],
               fontsize="small", loc="outside upper right", ncols=2)
    return fig


def _lobes_figure(study: PlatformStudy, index: int) -> Figure:
    assert study.milling is not None  # called only when the study has it
    from hexvib.plot_milling import plot_stability_lobes

    milling = study.milling
    assert milling.lobes is not None
    depths: dict[str, float] = {}
    for cut in milling.conditions:
        depths.setdefault(cut.operation.value, cut.axial_depth)
    fig = plot_stability_lobes(milling.lobes[index][0], milling.sweep.spindle_speed_rpm,
                               axial_depths=depths)
    fig.axes[0].set_title(f"Configuration {study.configurations[index].number}: "
                          f"{study.configurations[index].label}")
    return fig


