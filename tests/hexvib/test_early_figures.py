"""The main job starts drawing a study stage's figures as soon as the stage is computed; the
report later asks for the very same figures and gets the drawn ones back (none twice)."""

from hexvib.configurations import PAPER_CONFIGURATIONS
from hexvib.report.figures import platform_figures, start_platform_figures
from hexvib.study import (
    HarmonicCase,
    MillingSettings,
    StudySettings,
    WorkspaceGrid,
    run_platform_study,
)
from modalid.podtable import PodTable
from modalid.report.render import FigureRenderer

SMALL = StudySettings(
    configurations=PAPER_CONFIGURATIONS[::2],
    workspace=WorkspaceGrid(heights=(0.71, 0.82, 0.93), masses=(40.6, 90.6),
                            payload_masses=(40.6, 90.6), payload_heights=(0.82, 0.93),
                            xy=(-0.05, 0.0, 0.05), xy_heights=(0.82,)),
    harmonic=HarmonicCase(f_step=5.0),
    milling=MillingSettings(operations=(("roughing", "up"),), rpm=(200.0, 20000.0, 500.0),
                            chatter=False),
)


def test_figures_submitted_early_are_the_ones_the_report_draws():
    stages = []

    def ready(stage, parts):
        stages.append(stage)
        start_platform_figures(stage, parts)

    with FigureRenderer(workers=0) as renderer:
        study = run_platform_study(PodTable.paper_table1(), settings=SMALL, ready=ready)
        early = len(renderer.figures)
        figures = platform_figures(study)
    assert stages == ["modes", "maps", "harmonic"]
    assert early == 6  # pod table, two mode-shape sketches, payload and x-y maps, harmonic
    # every early figure is among the report's, under the same specification
    assert len(renderer._done) == len({id(f) for f in figures.values()})
    assert {id(f) for f in renderer.figures[:early]} <= {id(f) for f in figures.values()}
