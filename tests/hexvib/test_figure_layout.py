"""The platform report's and ``hexvib map``'s figures: laid out without clipping or overlap,
and the map's identical cuts drawn once.

Known truth: the geometry of each drawn figure (:mod:`figure_geometry`, 1 px slack); up and
down milling of a full-width cut (a_e = D) load the tool alike, so their amplitudes are equal
to the bit and one figure serves both names.
"""

from pathlib import Path

import numpy as np
import pytest
from figure_geometry import layout_problems

from hexvib.plot_milling import map_figures, one_configuration, plot_spindle_sweep
from hexvib.report.figures import platform_figures
from modalid.plot_layout import MarginLayout
from modalid.report.render import FigureRenderer, figure_content

_FAST_CHECKED = ("xy", "mode-0", "ranges", "sweep")
"""Figures checked in the default run: colorbars, 3-D axes, a figure legend, log panels."""


def _built(pending):
    """The Figure a pending figure's specification builds (as the renderer would)."""
    spec = pending._spec
    return spec.function(*spec.args, **dict(spec.kwargs))


@pytest.fixture(scope="module")
def report_figures(paper_study):
    with FigureRenderer(workers=0):
        return platform_figures(paper_study)


def _check(pending) -> None:
    fig = _built(pending)
    assert isinstance(fig.get_layout_engine(), MarginLayout)
    assert layout_problems(fig) == [], pending.name


@pytest.mark.parametrize("key", _FAST_CHECKED)
def test_report_figures_keep_texts_inside_and_clear_of_other_axes(report_figures, key):
    _check(report_figures[key])


@pytest.mark.slow
def test_every_report_figure_is_laid_out(report_figures):
    for key, pending in report_figures.items():
        if key not in _FAST_CHECKED:
            _check(pending)


def test_spindle_sweep_grid_is_laid_out(paper_study):
    fig = plot_spindle_sweep(one_configuration(paper_study.milling.sweep, 0))
    assert layout_problems(fig) == []


def test_map_draws_identical_cuts_once_under_each_name(paper_study):
    milling = paper_study.milling
    sweep = milling.sweep
    with FigureRenderer(workers=0, record=True):
        figures = dict(map_figures(sweep, None, milling.safe_map, milling.conditions,
                                   Path("out")))
    maps = {path.name: pending for path, pending in figures.items()
            if path.name.startswith("map_")}
    assert maps  # the fast study has two heights per moving mass
    for mass in np.unique(sweep.masses):
        rows = np.isclose(sweep.masses, mass)
        if rows.sum() < 2:
            continue
        for o, op in enumerate(sweep.operations):
            same = [p for p, other in enumerate(sweep.operations)
                    if np.array_equal(sweep.amplitude[rows, p, :3],
                                      sweep.amplitude[rows, o, :3])]
            for p in same:  # one rendering, the same bytes under each cut's name
                assert maps[f"map_{sweep.operations[p]}_{mass:g}kg.png"] is \
                    maps[f"map_{op}_{mass:g}kg.png"]
            title = _built(maps[f"map_{op}_{mass:g}kg.png"]).axes[0].get_title()
            assert title.startswith(", ".join(sweep.operations[p] for p in same) + ", ")
    # up and down milling of the paper's full-width cuts are such a pair
    up, down = sweep.operations.index("roughing-up"), sweep.operations.index("roughing-down")
    np.testing.assert_array_equal(sweep.amplitude[:, up], sweep.amplitude[:, down])
    distinct = {id(p) for p in maps.values()}
    assert len(distinct) < len(maps)
    assert len({figure_content(_built(p)) for p in maps.values()}) == len(distinct)
