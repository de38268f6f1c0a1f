"""Session fixtures: the platform study of the paper's pod table and the main job on the
bundled campaign are computed once per test session and shared by the test modules."""

import pytest

from hexvib.run import run_main_job
from hexvib.study import StudySettings, run_platform_study
from modalid.podtable import PodTable

FAST = StudySettings(fast=True)


@pytest.fixture(scope="session")
def paper_study_run():
    """The fast platform study on Table 1, with every progress call it made."""
    calls = []
    study = run_platform_study(PodTable.paper_table1(), settings=FAST,
                               progress=lambda stage, done, total: calls.append(
                                   (stage, done, total)))
    return study, tuple(calls)


@pytest.fixture(scope="session")
def paper_study(paper_study_run):
    return paper_study_run[0]


@pytest.fixture(scope="session")
def main_job(tmp_path_factory):
    """``hexvib run --fast`` on the bundled campaign: (MainJobResult, output folder)."""
    out = tmp_path_factory.mktemp("reports")
    return run_main_job(output=out, settings=FAST), out
