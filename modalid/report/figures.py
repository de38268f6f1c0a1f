"""The identification report's figures: what each shows, submitted to the active renderer.

:func:`campaign_figures` submits every figure of a campaign's report at once to the active
:class:`modalid.report.render.FigureRenderer`, so that they render side by side while the
report's tables are assembled; the report then embeds them in order.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from modalid.campaign import CampaignResult, TestResult
from modalid.frf import FRF
from modalid.plot import plot_frf, plot_pod_table, plot_stabilization, plot_time_record
from modalid.records import Record
from modalid.report.render import RenderedFigure, active_renderer

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["FIGURE_DPI", "UNEXCITED_DB", "campaign_figures", "excited_band"]

FIGURE_DPI = 100.0
"""Resolution of the report's figures [dots per inch]."""
UNEXCITED_DB = -30.0
"""Force auto-spectrum level [dB re its peak] below which an FRF line counts as not excited."""
TIME_SHOWN = 0.05
"""Length of the record drawn per test [s]."""


def excited_band(record: Record, force: str, frf: FRF) -> tuple[float, float] | None:
    """Frequency range [Hz] over which the force excites the structure, on the FRF's lines.

    The force's auto-spectrum is averaged over segments of ``fs / df`` samples (the FRF's
    line spacing, rectangular window); the band runs from the first to the last line whose
    level is at least :data:`UNEXCITED_DB` re the peak. Outside it the FRF is the ratio of
    two noise floors.

    Parameters
    ----------
    record : Record
        The test record.
    force : str
        Name of the force channel.
    frf : FRF
        The FRF estimated from ``record``.

    Returns
    -------
    (float, float) or None
        ``(f_low, f_high)`` [Hz], or None when every line of the FRF is excited.
    """
    n = round(record.fs / frf.df)
    signal = record.signal(force)
    n_segments = signal.size // n
    if n < 2 or n_segments < 1:
        return None
    segments = signal[: n_segments * n].reshape(n_segments, n)
    power = np.mean(np.abs(np.fft.rfft(segments, axis=1)) ** 2, axis=0)
    lines = np.fft.rfftfreq(n, 1.0 / record.fs)
    level = np.interp(frf.freq, lines, power)
    excited = np.flatnonzero(level >= power.max() * 10.0 ** (UNEXCITED_DB / 10.0))
    if excited.size == 0 or (excited[0] == 0 and excited[-1] == frf.freq.size - 1):
        return None
    return float(frf.freq[excited[0]]), float(frf.freq[excited[-1]])


def _frf_figure(test: TestResult) -> Figure:
    """FRF magnitude, phase and coherence with the fit overlaid and the unexcited lines greyed."""
    assert test.frf is not None
    frf, mode, spec = test.frf, test.mode, test.spec
    overlay = None if mode is None else mode.synthesize(frf.band(*mode.band).freq)
    excited = (None if test.record is None
               else excited_band(test.record, spec.settings["force"], frf))
    return plot_frf(frf, overlay=overlay, band=spec.band,
                    markers=None if mode is None else [mode.f_n], excited=excited)


def campaign_figures(result: CampaignResult, *, dpi: float = FIGURE_DPI
                     ) -> dict[str, RenderedFigure]:
    """Submit every figure of the identification report to the active renderer.

    Parameters
    ----------
    result : CampaignResult
    dpi : float
        Resolution [dots per inch].

    Returns
    -------
    dict
        ``"pods"`` (when there is a pod table) and, per test ``<id>`` with the data for it,
        ``"time-<id>"``, ``"frf-<id>"``, ``"chart-<id>"`` (MDOF fit) and ``"survey-<id>"``:
        :class:`~modalid.report.render.RenderedFigure` objects for ``HtmlReport.figure``,
        PNG except the time records (SVG: a few hundred points draw smaller as vectors).
    """
    renderer = active_renderer()
    figures: dict[str, RenderedFigure] = {}
    if result.pod_table is not None:
        figures["pods"] = renderer.submit(plot_pod_table, result.pod_table, dpi=dpi)
    for test in result.tests:
        key = test.spec.id
        if test.record is not None:
            figures[f"time-{key}"] = renderer.submit(plot_time_record, test.record,
                                                     t_max=TIME_SHOWN, dpi=dpi,
                                                     format="svg")  # half the PNG's size
        if test.frf is not None:
            figures[f"frf-{key}"] = renderer.submit(_frf_figure, test, dpi=dpi)
        if test.fit is not None and test.fit.chart is not None:
            figures[f"chart-{key}"] = renderer.submit(
                plot_stabilization, test.fit.chart, frf=test.frf, selected=test.fit.f_n,
                rejected=[pole.f_n for pole in test.fit.rejected], dpi=dpi)
        if test.survey is not None and test.survey.chart is not None:
            figures[f"survey-{key}"] = renderer.submit(
                plot_stabilization, test.survey.chart, frf=test.frf,
                selected=test.survey.f_n,
                rejected=[pole.f_n for pole in test.survey.rejected], dpi=dpi)
    return figures
