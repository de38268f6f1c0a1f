"""modalid.plot_layout: the measured-margin layout keeps every text inside the figure and no axes
over another cell's labels, as the constrained layout it replaces did.

Known truth: the geometry of the drawn figure (window extents of every drawn text, axes
frames) checked with a 1 px slack (extents are rounded to whole pixels); the same check
finds the clipped labels and overlaps of an unlaid-out figure, so it can fail.
"""

from dataclasses import replace

import numpy as np
import pytest
from figure_geometry import layout_problems

from modalid import plot
from modalid.plot_layout import MarginLayout, new_figure
from modalid.podtable import PodTable
from modalid.records import Channel, Record
from modalid.report.render import figure_content, thin_log_ticks
from modalid.synth import ModalModel
from modalid.units import Quantity


@pytest.fixture
def measured(rng):
    model = ModalModel.from_stiffness([2546.0, 4100.0], [0.033, 0.02], [2.5e8, 6.0e8])
    freq = np.linspace(0.0, 6400.0, 801)
    frf = model.frf(freq, quantity="accelerance", output_names=("acc",),
                    input_names=("force",))
    coherence = np.clip(0.97 + 0.02 * rng.standard_normal((1, freq.size)), 0, 1)
    return replace(frf, coherence=coherence, estimator="H1"), model


def _long_labels_grid(fig):
    """A 2 x 3 grid of log axes with long tick labels, axis labels, titles and a suptitle."""
    axes = fig.subplots(2, 3, sharex=True)
    x = np.linspace(1.0, 2.0e4, 400)
    for k, ax in enumerate(axes.ravel()):
        ax.semilogy(x, 10.0 ** (k - 3) * (1.0 + x), label=f"cut {k}")
        ax.set_title(f"panel {k}")
        ax.set_ylabel("vibration amplitude [µrad]")
    for ax in axes[1]:
        ax.set_xlabel("spindle speed [rpm]")
    axes[0, 2].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.suptitle("a figure title")
    return fig


def test_modalid_figures_keep_every_text_inside_and_clear_of_other_axes(measured):
    frf, model = measured
    orders = np.array([4, 6, 8])
    freq = [np.array([2546.0, 3000.0]), np.array([2546.5, 4100.0]),
            np.array([2546.2, 4100.1])]
    flags = [np.array([False, True]), np.array([True, True]), np.array([True, True])]
    t = np.arange(2000) / 1000.0
    record = Record(samples=np.vstack([np.sin(20 * t), 9.81 * np.cos(30 * t)]), fs=1000.0,
                    channels=(Channel("force", Quantity.FORCE),
                              Channel("acc", Quantity.ACCELERATION)))
    overlay = model.frf(frf.freq, quantity="accelerance", output_names=("acc",),
                        input_names=("force",))
    figures = {
        "frf": plot.plot_frf(frf, overlay=overlay, markers=[2546.0], title="pod test"),
        "stabilization": plot.plot_stabilization(freq, orders, stable_freq=flags,
                                                 stable_damping=flags, stable_vector=flags,
                                                 frf=frf, selected=[2546.2]),
        "pod table": plot.plot_pod_table(PodTable.paper_table1()),
        "time record": plot.plot_time_record(record),
    }
    for name, fig in figures.items():
        assert isinstance(fig.get_layout_engine(), MarginLayout), name
        assert layout_problems(fig) == [], name


def test_margins_fit_a_grid_with_long_labels_colorbar_and_figure_legend():
    fig = _long_labels_grid(new_figure((11.0, 6.0)))
    mesh = fig.axes[4].pcolormesh(np.arange(4.0), np.arange(3.0), np.ones((2, 3)))
    fig.colorbar(mesh, ax=fig.axes[4]).set_label("a colour scale [unit]")
    fig.legend(*fig.axes[2].get_legend_handles_labels(), loc="outside lower center", ncols=3)
    assert layout_problems(fig) == []
    for dpi in (50.0, 150.0):  # margins are measured at the resolution drawn
        assert layout_problems(fig, dpi=dpi) == []


def test_the_geometry_check_finds_an_unlaid_out_figure():
    from matplotlib.figure import Figure

    fig = _long_labels_grid(Figure(figsize=(6.0, 4.0)))
    problems = layout_problems(fig)
    assert any("covers" in p for p in problems)  # neighbours' labels under the frames
    assert any("leaves the figure" in p for p in problems)  # the outside legend


def test_log_axes_lose_minor_ticks_only_beyond_three_decades():
    fig = new_figure((6.0, 4.0))
    wide, narrow = fig.subplots(1, 2)
    x = np.linspace(1.0, 10.0, 50)
    wide.semilogy(x, 10.0 ** x)  # nine decades
    narrow.semilogy(x, x * 10.0)  # one decade
    before = figure_content(fig)
    assert thin_log_ticks(fig) == 1
    assert figure_content(fig) == before
    fig.canvas.draw()
    ticks = np.union1d(wide.yaxis.get_majorticklocs(), wide.yaxis.get_minorticklocs())
    shown = ticks[(ticks >= 10.0) & (ticks <= 1e10)]
    np.testing.assert_allclose(shown, 10.0 ** np.arange(1, 11), rtol=1e-12)  # the decades
    assert narrow.yaxis.get_minorticklocs().size > 0
