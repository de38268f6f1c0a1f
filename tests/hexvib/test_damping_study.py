"""The damping model through the platform study, the main job and its outputs."""

import dataclasses
import shutil

import numpy as np
import pytest
from modalid_datasets import dataset_path

from hexvib.configurations import PAPER_CONFIGURATIONS
from hexvib.report.tables import platform_tables
from hexvib.run import run_main_job
from hexvib.study import MillingSettings, StudySettings, WorkspaceGrid, run_platform_study
from modalid.podtable import PodTable

SMALL = StudySettings(
    configurations=PAPER_CONFIGURATIONS[5:6], fast=True,
    workspace=WorkspaceGrid(heights=(0.80, 0.84), masses=(40.6, 60.0),
                            payload_masses=(40.6, 60.0), payload_heights=(0.80, 0.84),
                            xy=(-0.01, 0.01), xy_heights=(0.80, 0.84)),
    milling=MillingSettings(operations=(("roughing", "up"),), chatter=False))


def test_viscous_study_reports_the_hysteretic_peaks(paper_study):
    comparison = paper_study.damping_comparison
    assert comparison.used == "viscous" and comparison.other == "hysteretic"
    sweep = paper_study.milling.sweep
    np.testing.assert_array_equal(comparison.peak_used, sweep.amplitude.max(axis=-1))
    # a resonant peak scales with 1 / zeta: config 6 (index 5), roughing, u_x at the x mode;
    # the remaining 10 % is the off-resonant share of the response
    ratio = comparison.peak_other[5, 0, 0] / comparison.peak_used[5, 0, 0]
    assert ratio == pytest.approx(comparison.zeta_used[5, 0] / comparison.zeta_other[5, 0],
                                  rel=0.1)
    assert np.all(comparison.peak_other[..., :2] < comparison.peak_used[..., :2])
    tables = platform_tables(paper_study)
    assert {row["damping"] for row in tables["modes"].rows} == {"viscous"}
    rows = tables["vibration_ranges"].rows
    assert [row["other_damping"] for row in rows] == ["hysteretic"] * len(rows)
    assert rows[0]["u_x_max_other"] == pytest.approx(comparison.peak_other[:, 0, 0].max(),
                                                     rel=1e-11)


def test_hysteretic_study(paper_study):
    study = run_platform_study(PodTable.paper_table1(),
                               settings=dataclasses.replace(SMALL, damping="hysteretic"))
    assert study.dynamics[0].model.damping_model == "hysteretic"
    # equal pod lengths at the centred pose: proportional, zeta = eta / 2 = zeta_pod(L)
    lengths = study.dynamics[0].model.pod_lengths
    zeta_pod = np.interp(lengths[0], PodTable.paper_table1().pod_length,
                         PodTable.paper_table1().zeta)
    np.testing.assert_allclose(study.modes[0].zeta, zeta_pod, rtol=1e-12)
    mapped = study.height_map.zeta.reshape(-1, 6)  # centred poses: proportional again
    np.testing.assert_allclose(mapped, mapped[:, :1] * np.ones(6), rtol=1e-12)
    comparison = study.damping_comparison
    assert comparison.used == "hysteretic" and comparison.other == "viscous"
    # the viscous side is the viscous study's own peak (configuration 6, roughing-up)
    np.testing.assert_allclose(comparison.peak_other[0, 0],
                               paper_study.damping_comparison.peak_used[5, 0], rtol=1e-9)
    assert platform_tables(study)["natural_frequencies"].rows[0]["damping"] == "hysteretic"
    assert study.settings.describe()["damping"] == "hysteretic"


def test_other_damping_not_computed_says_why():
    table = PodTable.paper_table1()
    no_zeta = PodTable(table.pod_length, table.k_t, table.c_t)
    study = run_platform_study(no_zeta, settings=SMALL)
    assert study.damping_comparison is None
    assert "hysteretic damping not computed" in study.damping_comparison_note
    assert "zeta column" in study.damping_comparison_note
    assert platform_tables(study)["vibration_ranges"].rows[0]["u_x_max_other"] is None


@pytest.mark.slow
def test_manifest_damping_reaches_the_outputs(tmp_path):
    source = dataset_path("pod_campaign")
    for path in source.iterdir():
        shutil.copy(path, tmp_path / path.name)
    manifest = tmp_path / "manifest.toml"
    text = manifest.read_text().replace("[defaults]\n", '[defaults]\ndamping = "hysteretic"\n')
    manifest.write_text(text)
    result = run_main_job(manifest, tmp_path / "out", settings=StudySettings(fast=True))
    assert result.study.settings.damping == "hysteretic"
    platform = result.folder / "platform"
    assert ",hysteretic" in (platform / "modes.csv").read_text()
    assert "hysteretic,viscous" in (platform / "vibration_ranges.csv").read_text()
