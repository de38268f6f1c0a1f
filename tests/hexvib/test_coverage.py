"""A campaign of any coverage: the platform study, the command line and the main job with pod
tables that do not span the stroke (two tests at 812 and 900 mm, one test, none)."""

import csv
import json
from dataclasses import replace

import numpy as np
import pytest

from hexvib.cli import main
from hexvib.configurations import PAPER_CONFIGURATIONS
from hexvib.geometry import HexapodGeometry
from hexvib.kinematics import pod_kinematics
from hexvib.modal import modal_analysis
from hexvib.model import PlatformModel
from hexvib.pose import Pose
from hexvib.study import (
    HarmonicCase,
    MillingSettings,
    StudySettings,
    WorkspaceGrid,
    run_platform_study,
)
from modalid.io.uff import write_uff_record
from modalid.podtable import PodTable
from modalid.synth import ModalModel, periodic_random_record

L0, L1 = 0.812, 0.900
K0, K1 = 2.0e8, 1.2e8
C0, C1 = 900.0, 500.0
TWO = PodTable(pod_length=[L0, L1], k_t=[K0, K1], c_t=[C0, C1])
ONE = PodTable(pod_length=[L0], k_t=[K0], c_t=[C0])

# configurations 1, 3, 5: Z = 710 (pods 760.75 mm), 820 (863.81 mm), 930 mm (968.39 mm)
SMALL = StudySettings(
    configurations=PAPER_CONFIGURATIONS[::2],
    workspace=WorkspaceGrid(heights=(0.71, 0.82, 0.93), masses=(40.6,),
                            payload_masses=(40.6, 90.6), payload_heights=(0.82, 0.93),
                            xy=(-0.05, 0.0, 0.05), xy_heights=(0.82,)),
    harmonic=HarmonicCase(f_step=5.0),
    milling=MillingSettings(operations=(("roughing", "up"),), rpm=(200.0, 20000.0, 500.0),
                            chatter=False),
)


def _series_line(length):
    """K_T on the two tests' series-compliance line, 1/K_T linear in L (closed form)."""
    return 1.0 / (1.0 / K0 + (length - L0) * (1.0 / K1 - 1.0 / K0) / (L1 - L0))


def _pod_length(configuration):
    lengths = pod_kinematics(HexapodGeometry.paper(), configuration.pose).pod_lengths
    assert np.ptp(lengths) < 1e-12  # centred poses: all six pods equally long
    return float(lengths[0])


@pytest.fixture(scope="module")
def partial():
    return run_platform_study(TWO, settings=SMALL)


@pytest.fixture(scope="module")
def extrapolated():
    return run_platform_study(TWO, settings=replace(SMALL, extrapolate=True))


def test_study_computes_the_covered_poses_and_lists_the_others(partial):
    assert [c.number for c in partial.configurations] == [3]
    assert [c.status for c in partial.coverage] == [
        "outside the tested pod range", "tested", "outside the tested pod range",
        "outside the tested pod range"]  # configurations 1, 3, 5, then the harmonic case
    assert partial.harmonic is None
    assert partial.milling is not None and partial.milling.sweep.amplitude.shape[0] == 1
    assert not partial.complete and not partial.extrapolated
    notes = "\n".join(partial.coverage_notes())
    assert "configuration 1 (bottommost, 40.6 kg): Z 710 mm, pod lengths 760.75 mm" in notes
    assert "tested range 812.00-900.00 mm" in notes and "--extrapolate" in notes
    # inside the range, the model's K_T is exactly the interpolated one
    (dynamics,) = partial.dynamics
    np.testing.assert_allclose(dynamics.model.k_t, _series_line(_pod_length(
        PAPER_CONFIGURATIONS[2])), rtol=1e-13)
    ours = {r.case: r.ours for r in partial.comparison_of(3)}
    assert np.isnan(ours["configuration 1"]) and np.isfinite(ours["configuration 3"])
    assert all(np.isnan(r.ours) for r in partial.comparison_of(4))  # no harmonic case


def test_maps_mark_the_poses_outside_the_tested_range(partial, extrapolated):
    heights = partial.height_map.axis("z")
    lengths = [_pod_length(replace(PAPER_CONFIGURATIONS[0], pose=Pose.from_mm_deg(0, 0, z * 1e3)))
               for z in heights]
    outside = TWO.outside(lengths)
    assert outside.tolist() == [True, False, True]
    np.testing.assert_array_equal(partial.height_map.outside_pods, outside)
    assert np.all(np.isnan(partial.height_map.f_n[outside]))
    assert not partial.height_map.extrapolated.any()
    np.testing.assert_array_equal(extrapolated.height_map.extrapolated, outside)
    assert np.all(extrapolated.height_map.status == 0)


def test_extrapolated_study_uses_the_series_compliance_line(extrapolated):
    assert [c.number for c in extrapolated.configurations] == [1, 3, 5]
    assert [c.status for c in extrapolated.coverage] == [
        "extrapolated", "tested", "extrapolated", "extrapolated"]
    assert extrapolated.complete and extrapolated.extrapolated
    assert extrapolated.harmonic is not None
    for configuration, dynamics in zip(extrapolated.configurations, extrapolated.dynamics,
                                       strict=True):
        length = _pod_length(configuration)
        np.testing.assert_allclose(dynamics.model.k_t, _series_line(length), rtol=1e-13)
        c_line = C0 + (length - L0) * (C1 - C0) / (L1 - L0)
        np.testing.assert_allclose(dynamics.model.c_t, c_line, rtol=1e-13)


def test_extrapolated_map_equals_a_constant_table_at_that_length(extrapolated):
    # at a centred pose all pods share one length, so a constant table holding K_T(L), C_T(L)
    # of the extrapolated line there is the same model: same frequencies to round-off
    z = 0.93
    length = _pod_length(replace(PAPER_CONFIGURATIONS[0], pose=Pose.from_mm_deg(0, 0, 930)))
    c_line = C0 + (length - L0) * (C1 - C0) / (L1 - L0)
    constant = PodTable(pod_length=[length], k_t=[_series_line(length)], c_t=[c_line],
                        interpolation="constant")
    model = PlatformModel.at_pose(HexapodGeometry.paper(), Pose.from_mm_deg(0, 0, 930),
                                  constant, SMALL.inertia(40.6))
    index = int(np.argmin(np.abs(extrapolated.height_map.axis("z") - z)))
    np.testing.assert_allclose(extrapolated.height_map.f_n[index],
                               modal_analysis(model).f_n, rtol=1e-9)


def test_constant_table_gives_pose_independent_pods():
    study = run_platform_study(ONE.as_constant(), settings=SMALL)
    assert [c.number for c in study.configurations] == [1, 3, 5]
    assert {c.status for c in study.coverage} == {"extrapolated"}
    for dynamics in study.dynamics:
        np.testing.assert_array_equal(dynamics.model.k_t, np.full(6, K0))
        np.testing.assert_array_equal(dynamics.model.c_t, np.full(6, C0))
    assert study.complete


def test_one_row_table_without_constant_pods_computes_nothing_and_says_why():
    study = run_platform_study(ONE, settings=SMALL)
    assert study.configurations == () and study.milling is None and study.harmonic is None
    assert not np.any(study.height_map.valid)
    assert "--constant-pods" in study.coverage_notes()[0]


def test_pose_outside_the_workspace_is_listed_not_raised():
    beyond = replace(PAPER_CONFIGURATIONS[0], number=7, label="below the stroke",
                     pose=Pose.from_mm_deg(0, 0, 650))
    study = run_platform_study(PodTable.paper_table1(), settings=replace(
        SMALL, configurations=(beyond, PAPER_CONFIGURATIONS[2])))
    assert [c.status for c in study.coverage[:2]] == ["outside the workspace", "tested"]
    assert [c.number for c in study.configurations] == [3]
    assert not study.complete


# -- command line ------------------------------------------------------------------------------
def _pod_csv(path, rows):
    lines = ["label,pod_length [mm],k_t [N/m],c_t [N s/m]"]
    lines += [f"{label},{length},{k},{c}" for label, length, k, c in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_cli_modes_with_a_one_row_table(tmp_path, capsys):
    pods = _pod_csv(tmp_path / "one_row.csv", [("mid", 812, K0, C0)])
    argv = ["modes", "--pose", "0", "0", "930", "0", "0", "0", "--mass", "40.6",
            "--pods", str(pods), "--json"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "968.39 mm" in err[0] and "--constant-pods" in err[0]
    assert main([*argv, "--constant-pods"]) == 0
    result = json.loads(capsys.readouterr().out)
    model = PlatformModel.at_pose(HexapodGeometry.paper(), Pose.from_mm_deg(0, 0, 930),
                                  ONE.as_constant(), SMALL.inertia(40.6))
    np.testing.assert_allclose(result["natural_frequencies"], modal_analysis(model).f_n,
                               rtol=1e-12)


def test_cli_modes_outside_a_two_row_table(tmp_path, capsys):
    pods = _pod_csv(tmp_path / "two.csv", [("a", 812, K0, C0), ("b", 900, K1, C1)])
    argv = ["modes", "--pose", "0", "0", "710", "0", "0", "0", "--mass", "40.6",
            "--pods", str(pods)]
    assert main(argv) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("hexvib: error: pod length 760.749 mm") and "--extrapolate" in line
    assert main([*argv, "--extrapolate"]) == 0
    assert main([*argv, "--constant-pods"]) == 2
    assert "--constant-pods needs a one-row pod table" in capsys.readouterr().err


def test_cli_sweep_says_why_and_exits_1(tmp_path, capsys):
    one = _pod_csv(tmp_path / "one_row.csv", [("mid", 812, K0, C0)])
    two = _pod_csv(tmp_path / "two.csv", [("a", 812, K0, C0), ("b", 900, K1, C1)])
    base = ["sweep", "--z", "710", "930", "3", "--mass", "40.6"]
    assert main([*base, "--pods", str(one)]) == 1
    captured = capsys.readouterr()
    assert "3 grid points, 0 computed" in captured.out
    assert "--constant-pods" in captured.err and "no grid point could be computed" in captured.err
    assert main([*base, "--pods", str(two)]) == 1
    assert "2 grid points have pod lengths outside the tested range 812.00-900.00 mm" in (
        capsys.readouterr().err)
    out = tmp_path / "sweep.csv"
    assert main([*base, "--pods", str(two), "--extrapolate", "--output", str(out)]) == 0
    rows = list(csv.DictReader(line for line in out.read_text().splitlines()
                               if not line.startswith("#")))
    assert [int(r["extrapolated"]) for r in rows] == [1, 0, 1]
    assert [int(r["status"]) for r in rows] == [0, 0, 0]
    assert main([*base, "--pods", str(one), "--constant-pods"]) == 0


# -- the main job --------------------------------------------------------------------------
def _campaign(folder, tests, name="coverage"):
    """A manifest and UFF records of pods at the given lengths [mm] (None: a missing file)."""
    lines = [f'[campaign]\nname = "{name}"\n', '[defaults]\nforce = "force"\nresponse = "acc"\n'
             'window = "rect"\nnperseg = 8192\noverlap = 0.0\nmethod = "sdof"\n']
    for number, (length_mm, k_t) in enumerate(tests):
        record_name = f"pod_{number}.uff"
        if k_t is not None:
            pod = ModalModel.from_stiffness(f_n=[2500.0], zeta=[0.03], k=[k_t])
            record = periodic_random_record(
                pod, fs=16384.0, n_periods=2, period_samples=8192, band=(0.0, 6400.0),
                force_rms=0.2, pod_length=length_mm * 1e-3, input_names=("force",),
                output_names=("acc",), rng=number + 1)
            write_uff_record(record, folder / record_name, binary=True)
        lines.append(f'[[test]]\nid = "t{number}"\nrecord = "{record_name}"\n'
                     f"pod_length_mm = {length_mm}\nband = [2200.0, 2800.0]\n")
    manifest = folder / "manifest.toml"
    manifest.write_text("\n".join(lines))
    return manifest


def test_main_job_whose_tests_all_fail_writes_the_identification_report(tmp_path, capsys):
    manifest = _campaign(tmp_path, [(812.0, None), (900.0, None)])
    assert main(["run", str(manifest), "--output", str(tmp_path / "out"), "--fast"]) == 1
    folder = tmp_path / "out" / "coverage"
    assert (folder / "identification" / "identification_report.html").is_file()
    assert (folder / "identification" / "campaign.json").is_file()
    assert not (folder / "platform").exists()
    index = (folder / "index.html").read_text()
    assert "no test of the campaign succeeded" in index and "pod_0.uff" in index
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("hexvib: error: the run is incomplete")


def test_main_job_with_one_good_test_asks_for_constant_pods(tmp_path, capsys):
    manifest = _campaign(tmp_path, [(812.0, K0), (900.0, None)])
    assert main(["run", str(manifest), "--output", str(tmp_path / "out"), "--fast"]) == 1
    folder = tmp_path / "out" / "coverage"
    assert (folder / "identification" / "pod_table.csv").is_file()
    index = (folder / "index.html").read_text()
    assert "--constant-pods" in index and "pod_1.uff" in index
    assert "pass --constant-pods" in capsys.readouterr().out


@pytest.mark.slow
def test_main_job_with_tests_at_812_and_900_mm(tmp_path, capsys):
    manifest = _campaign(tmp_path, [(812.0, K0), (900.0, K1)])
    out = tmp_path / "out"
    assert main(["run", str(manifest), "--output", str(out), "--fast"]) == 1
    platform = out / "coverage" / "platform"
    assert (platform / "platform_report.html").is_file()
    assert not (platform / "harmonic_frf.uff").exists()  # the Section 4 pose is not covered
    coverage = json.loads((platform / "coverage.json").read_text())["rows"]
    assert [r["status"] for r in coverage] == [
        "outside the tested pod range"] * 2 + ["tested"] * 2 + [
        "outside the tested pod range"] * 3
    assert "--extrapolate" in capsys.readouterr().out
    assert main(["run", str(manifest), "--output", str(out), "--fast", "--extrapolate"]) == 0
    coverage = json.loads((platform / "coverage.json").read_text())["rows"]
    assert {r["status"] for r in coverage} == {"tested", "extrapolated"}
    assert (platform / "harmonic_frf.uff").is_file()
    rows = json.loads((platform / "frequency_map_height.json").read_text())["rows"]
    assert any(r["extrapolated"] for r in rows) and not all(r["extrapolated"] for r in rows)


@pytest.mark.slow
def test_main_job_with_constant_pods_and_a_failed_test(tmp_path):
    manifest = _campaign(tmp_path, [(812.0, K0), (900.0, None)])
    out = tmp_path / "out"
    assert main(["run", str(manifest), "--output", str(out), "--fast", "--constant-pods"]) == 1
    assert (out / "coverage" / "platform" / "platform_report.html").is_file()
    assert (out / "coverage" / "identification" / "identification_report.html").is_file()


def test_cli_map_reports_each_pose_left_out_and_computes_the_rest(tmp_path, capsys):
    base = ["map", "--rpm", "200", "20000", "500", "--no-chatter",
            "--operations", "roughing-up", "--json"]
    assert main([*base, "--masses", "40.6", "--heights", "700", "820", "950"]) == 1
    captured = capsys.readouterr()
    report = json.loads(captured.out)
    assert [c["label"] for c in report["configurations"]] == ["Z 820 mm, 40.6 kg"]
    assert len(report["not_computed"]) == 2
    err = captured.err.strip().splitlines()
    assert len(err) == 2 and err[0].startswith("hexvib: Z 700 mm, 40.6 kg: not computed: pod")
    # nothing left to compute: the error
    assert main([*base, "--masses", "40.6", "--heights", "700"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("hexvib: error: pod 1 length 751.48 mm")
    two = _pod_csv(tmp_path / "two.csv", [("a", 812, K0, C0), ("b", 900, K1, C1)])
    assert main([*base, "--config", "1", "3", "--pods", str(two)]) == 1
    report = json.loads(capsys.readouterr().out)
    assert [c["label"] for c in report["configurations"]] == ["middle, 40.6 kg"]
    assert "--extrapolate" in report["not_computed"][0]
    assert main([*base, "--config", "1", "3", "--pods", str(two), "--extrapolate"]) == 0


@pytest.mark.slow
def test_main_job_constant_pods_with_two_rows_keeps_the_identification(tmp_path, capsys):
    manifest = _campaign(tmp_path, [(812.0, K0), (900.0, K1)])
    out = tmp_path / "out"
    assert main(["run", str(manifest), "--output", str(out), "--fast", "--constant-pods"]) == 1
    folder = out / "coverage"
    assert (folder / "identification" / "pod_table.csv").is_file()
    assert not (folder / "platform").exists()
    assert "--constant-pods needs a one-row pod table" in (
        folder / "index.html").read_text()
    assert "the run is incomplete" in capsys.readouterr().err
