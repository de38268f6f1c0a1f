"""Figures of FRFs, stabilization charts, pod tables and time records.

Every function imports matplotlib inside, builds a :class:`matplotlib.figure.Figure` directly
(no pyplot state, nothing shown), so figures render headless in reports and tests, and returns
the figure. No computation happens here beyond what display needs (magnitudes, phases, unit
scaling, min / max envelopes of long records).

Display units: frequency in Hz, phase in degrees, pod length in mm; FRF magnitudes in the SI
unit of the FRF's form (m/N, m/(N s), m/(N s²), or rad/... for angular outputs, .../(N m) for
moment inputs).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from modalid.errors import ChannelError
from modalid.frf import FRF, FRFQuantity
from modalid.records import Channel
from modalid.units import Quantity

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from modalid.podtable import PodTable
    from modalid.records import Record

__all__ = [
    "frf_unit",
    "plot_frf",
    "plot_pod_table",
    "plot_stabilization",
    "plot_time_record",
]

_ANGULAR = (Quantity.ANGLE, Quantity.ANGULAR_VELOCITY, Quantity.ANGULAR_ACCELERATION)
_TIME_SUFFIX = {0: "", 1: " s", 2: " s²"}
_STABILITY_STYLE = (
    # (label, marker, size, colour, filled)
    ("new / unstable", ".", 4, "0.65", True),
    ("stable frequency", "o", 4.5, "tab:blue", False),
    ("stable frequency + damping", "D", 4, "tab:orange", False),
    ("stable frequency + damping + vector", "o", 4.5, "tab:green", True),
)


_UNEXCITED = {"lw": 0.6, "color": "0.6"}  # FRF lines outside the excited band


def _runs(freq: NDArray[np.float64], mask: NDArray[np.bool_]) -> list[tuple[float, float]]:
    """(first, last) frequency [Hz] of each run of True in ``mask``, widened by half a line."""
    half = 0.5 * float(freq[1] - freq[0]) if freq.size > 1 else 0.0
    edges = np.flatnonzero(np.diff(np.r_[0, mask.astype(np.int8), 0]))
    return [(float(freq[a]) - half, float(freq[b - 1]) + half)
            for a, b in zip(edges[::2], edges[1::2], strict=True)]


def _new_figure(figsize: tuple[float, float]) -> Figure:
    from modalid.plot_layout import new_figure

    return new_figure(figsize)


def frf_unit(quantity: FRFQuantity | str, output: Channel, input: Channel) -> str:
    """SI unit of one FRF element, for axis labels.

    Parameters
    ----------
    quantity : FRFQuantity
        Form of the FRF.
    output, input : Channel
        The output (motion) and input (force or moment) channels.

    Returns
    -------
    str
        For example ``"m/N"``, ``"m/(N s)"``, ``"m/(N s²)"``, ``"rad/(N m)"``.

    Examples
    --------
    >>> from modalid.records import Channel
    >>> frf_unit("accelerance", Channel("a", "acceleration"), Channel("f", "force"))
    'm/(N s²)'
    """
    order = FRFQuantity(quantity).order
    motion = "rad" if output.quantity in _ANGULAR else "m"
    load = "N m" if input.quantity == Quantity.MOMENT else "N"
    denominator = load + _TIME_SUFFIX[order]
    return f"{motion}/{denominator}" if denominator == "N" else f"{motion}/({denominator})"


def _index(names: tuple[str, ...], name: str, role: str) -> int:
    if name not in names:
        raise ChannelError(name, f"no such {role} (available: {', '.join(names)})")
    return names.index(name)


def _pairs(frf: FRF, output: str | None, input: str | None) -> list[tuple[int, int]]:
    rows = range(frf.n_outputs) if output is None else [_index(frf.output_names, output,
                                                                 "output")]
    cols = range(frf.n_inputs) if input is None else [_index(frf.input_names, input, "input")]
    return [(o, i) for o in rows for i in cols]


def _overlay_pair(overlay: FRF, frf: FRF, o: int, i: int) -> tuple[int, int] | None:
    out_name, in_name = frf.output_names[o], frf.input_names[i]
    if out_name in overlay.output_names and in_name in overlay.input_names:
        return overlay.output_names.index(out_name), overlay.input_names.index(in_name)
    if overlay.n_outputs == 1 and overlay.n_inputs == 1:
        return 0, 0
    return None


def plot_frf(
    frf: FRF,
    *,
    ax: Sequence[Axes] | None = None,
    output: str | None = None,
    input: str | None = None,
    overlay: FRF | None = None,
    overlay_label: str = "fit",
    coherence: bool = True,
    band: tuple[float, float] | None = None,
    markers: ArrayLike | None = None,
    excited: tuple[float, float] | None = None,
    title: str | None = None,
) -> Figure:
    """Magnitude (log), phase and coherence of an FRF against frequency.

    Parameters
    ----------
    frf : FRF
        The FRF; every selected output / input pair is drawn as one line.
    ax : sequence of Axes, optional
        Axes to draw into: magnitude, phase and (when drawn) coherence, in that order.
        By default a new figure with those panels stacked is made.
    output, input : str, optional
        Channel names selecting one output and / or one input (default: all pairs).
    overlay : FRF, optional
        A second FRF drawn dashed over the first, for example a fit's synthesis. It is
        converted to ``frf``'s form; its pairs are matched by channel name (or it is a
        single pair).
    overlay_label : str
        Legend text of the overlay.
    coherence : bool
        Draw the coherence panel (when ``frf.coherence`` is present).
    band : (float, float), optional
        A frequency band [Hz] shaded on every panel, for example the band of a fit.
    markers : array_like, optional
        Frequencies [Hz] marked by vertical lines, for example identified natural frequencies.
    excited : (float, float), optional
        The band [Hz] the force excites (for example from
        :func:`modalid.report.figures.excited_band`). Outside it the FRF is a ratio of noise
        floors: those lines are drawn thin and light grey on a grey background labelled
        "not excited", and the magnitude axis is scaled to the excited lines only.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    pairs = _pairs(frf, output, input)
    if excited is None:
        inside = np.ones(frf.freq.size, dtype=bool)
    else:
        inside = (frf.freq >= excited[0]) & (frf.freq <= excited[1])
    outside = ~inside
    # grey parts overlap the excited part by one line, so the curve stays joined
    grey = outside | np.r_[outside[1:], False] | np.r_[False, outside[:-1]]
    with_coherence = coherence and frf.coherence is not None
    n_panels = 3 if with_coherence else 2
    if ax is None:
        fig = _new_figure((8.0, 6.4 if with_coherence else 5.2))
        heights = [3, 2, 1.3][:n_panels]
        axes = list(fig.subplots(n_panels, 1, sharex=True, height_ratios=heights))
    else:
        axes = list(ax)
        if len(axes) != n_panels:
            raise ValueError(f"plot_frf needs {n_panels} axes here, got {len(axes)}")
        fig = axes[0].figure
    ax_mag, ax_phase = axes[0], axes[1]
    if overlay is not None and overlay.quantity != frf.quantity:
        overlay = overlay.to(frf.quantity)
    units = set()
    for o, i in pairs:
        label = f"{frf.output_names[o]} / {frf.input_names[i]}"
        units.add(frf_unit(frf.quantity, frf.outputs[o], frf.inputs[i]))
        h = frf.values[o, i]
        magnitude, phase = np.abs(h), np.degrees(np.angle(h))
        (line,) = ax_mag.semilogy(frf.freq, np.where(inside, magnitude, np.nan), lw=1.0,
                                  label=label)
        ax_phase.plot(frf.freq, np.where(inside, phase, np.nan), lw=1.0,
                      color=line.get_color())
        if outside.any():
            ax_mag.semilogy(frf.freq, np.where(grey, magnitude, np.nan), **_UNEXCITED)
            ax_phase.plot(frf.freq, np.where(grey, phase, np.nan), **_UNEXCITED)
        if overlay is not None and (match := _overlay_pair(overlay, frf, o, i)) is not None:
            g = overlay.values[match[0], match[1]]
            ax_mag.semilogy(overlay.freq, np.abs(g), "--", lw=1.4, color="k", alpha=0.8,
                            label=f"{overlay_label}: {label}" if len(pairs) > 1 else overlay_label)
            ax_phase.plot(overlay.freq, np.degrees(np.angle(g)), "--", lw=1.4, color="k",
                          alpha=0.8)
        if with_coherence:
            axes[2].plot(frf.freq, np.where(inside, frf.coherence[o], np.nan), lw=1.0,
                         color=line.get_color())
            if outside.any():
                axes[2].plot(frf.freq, np.where(grey, frf.coherence[o], np.nan),
                             **_UNEXCITED)
    unit = units.pop() if len(units) == 1 else "SI"
    ax_mag.set_ylabel(f"|H| {frf.quantity.value} [{unit}]")
    ax_phase.set_ylabel("phase [deg]")
    ax_phase.set_ylim(-185, 185)
    ax_phase.set_yticks([-180, -90, 0, 90, 180])
    if with_coherence:
        axes[2].set_ylabel("coherence [1]")
        axes[2].set_ylim(0, 1.05)
    for axis in axes:
        axis.grid(True, which="major", alpha=0.35)
        if band is not None:
            axis.axvspan(band[0], band[1], color="tab:orange", alpha=0.10, lw=0)
        if markers is not None:
            for f in np.atleast_1d(np.asarray(markers, dtype=float)):
                axis.axvline(f, color="tab:red", lw=0.8, ls=":")
    if outside.any():
        for axis in axes:
            for k, (low, high) in enumerate(_runs(frf.freq, outside)):
                axis.axvspan(low, high, color="0.85", alpha=0.6, lw=0,
                             label="not excited" if axis is ax_mag and k == 0 else None)
        shown = np.abs(frf.values[[o for o, _ in pairs], [i for _, i in pairs]][:, inside])
        shown = shown[shown > 0]
        if shown.size:
            ax_mag.set_ylim(float(shown.min()) / 2.0, float(shown.max()) * 2.0)
    axes[-1].set_xlabel("frequency [Hz]")
    ax_mag.set_xlim(frf.freq[0], frf.freq[-1])
    if len(pairs) > 1 or overlay is not None or outside.any():
        ax_mag.legend(fontsize="small", loc="best")
    if title:
        fig.suptitle(title)
    return fig


# -- stabilization chart ---------------------------------------------------------------------
def _per_order(values: Any, n_orders: int, dtype: type) -> list[NDArray[Any]]:
    """One 1-D array per model order, from a flat per-pole array, a padded 2-D array or a
    ragged sequence."""
    if isinstance(values, list | tuple) and values and np.ndim(values[0]) == 0:
        values = np.asarray(values, dtype=dtype)  # a flat list: one entry per pole
    if isinstance(values, np.ndarray) and values.dtype != object:
        array = values.astype(dtype)
        if array.ndim == 1 and array.size == n_orders:
            return [array[k : k + 1] for k in range(n_orders)]
        if array.ndim == 2 and array.shape[0] == n_orders:
            return list(array)
        raise ValueError(f"pole array of shape {array.shape} for {n_orders} model orders")
    rows = [np.atleast_1d(np.asarray(row, dtype=dtype)) for row in values]
    if len(rows) != n_orders:
        raise ValueError(f"{len(rows)} pole sets for {n_orders} model orders")
    return rows


def _flatten_poles(
    freq: Any, order: Any, flags: Sequence[Any | None]
) -> tuple[NDArray[np.float64], NDArray[np.float64], list[NDArray[np.bool_] | None]]:
    """Poles as flat arrays (freq, order, flags...), NaN frequencies dropped."""
    orders = np.atleast_1d(np.asarray(order, dtype=float))
    rows = _per_order(freq, orders.size, float)
    flat_freq = np.concatenate(rows) if rows else np.empty(0)
    flat_order = np.concatenate([np.full(r.size, n) for r, n in zip(rows, orders, strict=True)])
    flat_flags: list[NDArray[np.bool_] | None] = []
    for flag in flags:
        if flag is None:
            flat_flags.append(None)
            continue
        flag_rows = _per_order(flag, orders.size, bool)
        joined = np.concatenate(flag_rows) if flag_rows else np.empty(0, dtype=bool)
        if joined.shape != flat_freq.shape:
            raise ValueError(f"{joined.size} stability flags for {flat_freq.size} poles")
        flat_flags.append(joined)
    finite = np.isfinite(flat_freq)
    return (flat_freq[finite], flat_order[finite],
            [None if f is None else f[finite] for f in flat_flags])


def _chart_fields(chart: Any) -> tuple[Any, Any, Any, Any, Any]:
    """(freq, order, stable_freq, stable_damping, stable_vector) of a chart-like object."""

    def first(*names: str) -> Any:
        for name in names:
            if hasattr(chart, name):
                return getattr(chart, name)
        return None

    freq = first("f_n", "freq")
    order = first("order")
    if freq is None or order is None:
        raise TypeError(
            f"{type(chart).__name__} has no pole frequencies / model orders "
            "(expected attributes f_n or freq, and order)"
        )
    return (freq, order, first("is_stable_frequency", "stable_freq"),
            first("is_stable_damping", "stable_damping"),
            first("is_stable_vector", "stable_vector"))


def plot_stabilization(
    chart: Any,
    order: ArrayLike | None = None,
    *,
    stable_freq: Any = None,
    stable_damping: Any = None,
    stable_vector: Any = None,
    frf: FRF | None = None,
    selected: ArrayLike | None = None,
    band: tuple[float, float] | None = None,
    ax: Axes | None = None,
    title: str | None = None,
    rejected: ArrayLike | None = None,
) -> Figure:
    """Stabilization chart: poles by model order over frequency, stability by symbol.

    Parameters
    ----------
    chart : StabilizationChart or array_like
        Either a :class:`modalid.identify.stabilization.StabilizationChart` (or any object
        with per-pole attributes ``f_n``, ``order`` and optional ``is_stable_frequency``,
        ``is_stable_damping``, ``is_stable_vector``, ``band``), or the pole frequencies [Hz]
        themselves: a flat
        array with one model order per pole in ``order``, or a sequence holding one array
        of pole frequencies per model order in ``order``. NaN frequencies are skipped.
    order : array_like, optional
        Model orders (per pole, or per entry of ``chart``), when ``chart`` is an array.
    stable_freq, stable_damping, stable_vector : array_like of bool, optional
        Per-pole stability flags, shaped like ``chart``. A pole is drawn as frequency stable,
        frequency + damping stable, or stable in frequency, damping and vector; otherwise
        as new / unstable.
    frf : FRF, optional
        Drawn in the background (sum of |H| over all pairs, log scale on a right axis).
    selected : array_like, optional
        Frequencies [Hz] of the selected physical poles, marked by vertical lines.
    band : (float, float), optional
        Frequency range [Hz] of the chart (default: the chart's ``band`` where it has one).
    ax : Axes, optional
        Axes to draw into.
    title : str, optional
        Axes title.
    rejected : array_like, optional
        Frequencies [Hz] of stable columns that were not selected (``ModalFit.rejected``),
        marked by grey dotted lines; their reasons are listed beside the chart.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if order is None:
        freq, order, f_flags, d_flags, v_flags = _chart_fields(chart)
        band = getattr(chart, "band", None) if band is None else band
        stable_freq = f_flags if stable_freq is None else stable_freq
        stable_damping = d_flags if stable_damping is None else stable_damping
        stable_vector = v_flags if stable_vector is None else stable_vector
    else:
        freq = chart
    pole_freq, pole_order, flags = _flatten_poles(
        freq, order, [stable_freq, stable_damping, stable_vector])
    level = np.zeros(pole_freq.size, dtype=int)
    running = np.ones(pole_freq.size, dtype=bool)
    for flag in flags:
        if flag is None:
            break
        running &= flag
        level += running
    if ax is None:
        fig = _new_figure((8.0, 5.0))
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    if frf is not None:
        back = ax.twinx()
        magnitude = np.abs(frf.values).sum(axis=(0, 1))
        back.semilogy(frf.freq, magnitude, color="0.55", lw=0.9, zorder=0)
        unit = frf_unit(frf.quantity, frf.outputs[0], frf.inputs[0])
        back.set_ylabel(f"Σ|H| {frf.quantity.value} [{unit}]", color="0.4")
        ax.set_zorder(back.get_zorder() + 1)
        ax.patch.set_visible(False)
    for value, (label, marker, size, colour, filled) in enumerate(_STABILITY_STYLE):
        pick = level == value
        if not np.any(pick):
            continue
        ax.plot(pole_freq[pick], pole_order[pick], ls="none", marker=marker, ms=size,
                color=colour, mfc=colour if filled else "none", label=label)
    if selected is not None:
        for f in np.atleast_1d(np.asarray(selected, dtype=float)):
            ax.axvline(f, color="tab:red", lw=0.9, ls="--")
    if rejected is not None:
        for k, f in enumerate(np.atleast_1d(np.asarray(rejected, dtype=float))):
            ax.axvline(f, color="0.35", lw=0.9, ls=":",
                       label="stable, not selected" if k == 0 else None)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("model order [1]")
    if band is not None:
        ax.set_xlim(*band)
    ax.grid(True, alpha=0.3)
    if pole_freq.size:
        fig.legend(*ax.get_legend_handles_labels(), loc="outside lower center", ncols=4,
                   fontsize="small", frameon=False)
    if title:
        ax.set_title(title)
    return fig


# -- pod table ---------------------------------------------------------------------------------
def plot_pod_table(
    table: PodTable, *, n: int = 200, title: str | None = None
) -> Figure:
    """K_T(L) and C_T(L): measured rows with error bars and the interpolation curve.

    Parameters
    ----------
    table : PodTable
        The pod table; rows with ``k_t_std`` / ``c_t_std`` get ±1 standard deviation bars.
    n : int
        Number of points of the interpolation curve over the tested range.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels (K_T [N/m], C_T [N s/m]) over pod length [mm].
    """
    fig = _new_figure((8.0, 5.6))
    ax_k, ax_c = fig.subplots(2, 1, sharex=True)
    low, high = table.length_range
    lengths = np.linspace(low, high, max(int(n), 2))
    k_law = "series compliance" if table.interpolation == "compliance" else "piecewise linear"
    curves = ((ax_k, table.k_t, table.k_t_std, table.k_t_at(lengths), "$K_T$ [N/m]", k_law),
              (ax_c, table.c_t, table.c_t_std, table.c_t_at(lengths), "$C_T$ [N s/m]",
               "piecewise linear"))
    for axis, measured, std, curve, label, law in curves:
        if table.n_rows > 1:
            axis.plot(lengths * 1e3, curve, "-", color="tab:blue", lw=1.3,
                      label=f"interpolation ({law})")
        axis.errorbar(table.pod_length * 1e3, measured, yerr=std, fmt="o", color="k",
                      ms=5, capsize=4, label="measured ± 1 std" if std is not None else
                      "measured")
        for x, y, text in zip(table.pod_length * 1e3, measured, table.labels, strict=False):
            axis.annotate(text, (x, y), xytext=(6, 6), textcoords="offset points",
                          fontsize="small")
        axis.set_ylabel(label)
        axis.ticklabel_format(axis="y", style="sci", scilimits=(-3, 4), useMathText=True)
        axis.grid(True, alpha=0.35)
        axis.margins(x=0.06, y=0.15)
        axis.legend(fontsize="small", loc="best")
    ax_c.set_xlabel("pod length L [mm]")
    if title:
        fig.suptitle(title)
    return fig


# -- time records ------------------------------------------------------------------------------
def _envelope(
    t: NDArray[np.float64], y: NDArray[np.float64], max_points: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Min / max envelope of ``y`` in ``max_points // 2`` bins, as a zig-zag line."""
    n_bins = max(max_points // 2, 1)
    edges = np.linspace(0, y.size, n_bins + 1).astype(int)
    starts = edges[:-1]
    low = np.minimum.reduceat(y, starts)
    high = np.maximum.reduceat(y, starts)
    times = np.repeat(t[starts], 2)
    values = np.column_stack([low, high]).ravel()
    return times, values


def plot_time_record(
    record: Record,
    channels: Sequence[str] | None = None,
    *,
    t_max: float | None = None,
    max_points: int = 8000,
    title: str | None = None,
) -> Figure:
    """Time histories of a record's channels, one panel per channel.

    Parameters
    ----------
    record : Record
        The record (samples in SI units).
    channels : sequence of str, optional
        Channel names to draw (default: all).
    t_max : float, optional
        Draw only the first ``t_max`` seconds [s] (default: the whole record).
    max_points : int
        Above this many samples per channel, the min / max envelope over
        ``max_points // 2`` bins is drawn instead, which keeps every peak visible.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    names = list(channels) if channels is not None else list(record.channel_names)
    n_samples = record.n_samples if t_max is None else min(
        record.n_samples, max(int(np.ceil(t_max * record.fs)), 2))
    t = np.arange(n_samples) / record.fs
    fig = _new_figure((8.0, 1.2 + 1.6 * len(names)))
    axes = np.atleast_1d(fig.subplots(len(names), 1, sharex=True, squeeze=False)[:, 0])
    for axis, name in zip(axes, names, strict=True):
        channel = record.channel(name)
        y = record.signal(name)[:n_samples]
        if n_samples > max_points:
            x_plot, y_plot = _envelope(t, y, max_points)
        else:
            x_plot, y_plot = t, y
        axis.plot(x_plot, y_plot, lw=0.6)
        axis.set_ylabel(f"{name} [{channel.unit}]")
        axis.grid(True, alpha=0.35)
    axes[-1].set_xlabel("time [s]")
    axes[-1].set_xlim(0.0, t[-1])
    if title:
        fig.suptitle(title)
    return fig
