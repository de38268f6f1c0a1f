"""The platform study (hexvib.study) against physics and the paper.

Known truths: the paper's Table 3 lateral and vertical modes (inertia-free, docs/hexvib_table3.md);
a lightly damped mode's resonant peak is the static deflection times 1 / (2 zeta); a mode is
excited when k f = f_n; every milling force scales with the chip load a f_z; up and down
milling are the same cut at full immersion; the joint layout is mirror symmetric about the
x axis; a force at the centre of a symmetric pose excites no torsion.
"""

import csv
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from hexvib.configurations import PAPER_CONFIGURATIONS
from hexvib.geometry import HexapodGeometry
from hexvib.modal import modal_analysis
from hexvib.model import DOFS, PlatformModel
from hexvib.pose import Pose
from hexvib.response import load_matrix
from hexvib.study import (
    PAPER_TABLES,
    TABLE3_ROWS,
    StudySettings,
)
from modalid.podtable import PodTable

REFERENCE = Path(__file__).parents[1] / "reference" / "paper_table3.csv"
STAGES = ("modes", "workspace maps", "harmonic response", "milling sweep", "chatter limits",
          "comparison")


@pytest.fixture
def calls(paper_study_run):
    return paper_study_run[1]


@pytest.fixture
def study(paper_study):
    return paper_study  # computed once per session (conftest.py)


def test_progress_reports_every_stage_to_completion(study, calls):
    for stage in STAGES:
        seen = [(done, total) for name, done, total in calls if name == stage]
        assert seen, f"stage {stage!r} never reported"
        assert seen[-1][0] == seen[-1][1]  # finished: done == total
        assert all(0 <= d <= t for d, t in seen)


def test_fast_flag_changes_only_the_spindle_speed_step():
    full, fast = StudySettings(), StudySettings(fast=True).effective()
    assert fast.milling.rpm == (200.0, 20000.0, 25.0)
    assert dataclasses.replace(fast, milling=full.milling, fast=False) == full


def test_paper_values_copy_matches_the_table3_reference():
    # the study's copy of Table 3 (hexvib/data) equals tests/reference/paper_table3.csv
    with open(REFERENCE, encoding="utf-8") as handle:
        rows = list(csv.DictReader(line for line in handle if not line.startswith("#")))
    copied = {(v.case, v.quantity): (v.analytical, v.fem) for v in PAPER_TABLES
              if v.table == 3}
    assert len(copied) == len(rows) == 36
    for row in rows:
        key = (f"configuration {row['configuration']}", row["row"])
        assert copied[key] == (float(row["analytical [Hz]"]), float(row["fem [Hz]"]))
    counts = {t: sum(v.table == t for v in PAPER_TABLES) for t in (3, 4, 5, 6)}
    assert counts == {3: 36, 4: 12, 5: 12, 6: 48}


def test_comparison_covers_every_paper_value(study):
    assert len(study.comparison) == len(PAPER_TABLES)
    for row in study.comparison:
        assert np.isfinite(row.ours)
        assert row.deviation == pytest.approx(row.ours / row.paper - 1.0, rel=1e-12)


def test_table3_lateral_and_vertical_modes_within_2_percent(study):
    # lateral (x, y) and vertical (z) modes do not depend on the unknown inertia: 2 % is the
    # issue's tolerance (docs/hexvib_table3.md: all 24 entries within 1.7 %)
    rows = [r for r in study.comparison_of(3)
            if r.quantity in ("along x", "along y", "around z")]
    assert len(rows) == 18
    for row in rows:
        assert abs(row.deviation) <= 0.02, (row.case, row.quantity, row.ours, row.paper)


def test_table3_rows_are_matched_by_mode_label(study):
    # the value compared is the frequency of the mode carrying the row's label, whatever its
    # place in the sorted list (exact: same numbers)
    for row in study.comparison_of(3):
        index = int(row.case.split()[-1]) - 1
        modes = study.modes[index]
        label = TABLE3_ROWS[row.quantity]
        assert row.ours == float(modes.f_n[list(modes.labels).index(label)])


def test_section4_lateral_resonance_at_112_5_hz(study):
    harmonic = study.harmonic
    lateral = harmonic.resonance_of("u_x")
    # Table 3 puts it at 111 Hz (analytical) and 112 Hz (FEM); Fig. 8 at 112 Hz: 2 %
    assert lateral == pytest.approx(112.0, rel=0.02)
    # and on the resolved grid it is the x mode of configuration 5 (upmost, 40.6 kg) itself:
    # the grid holds the damped frequency rounded to 6 digits, the peak of |H| lies within
    # zeta^2 ~ 2e-6 of it, hence 1e-5
    modes = study.modes[4]
    assert lateral == pytest.approx(float(modes.frequency_of("x")), rel=1e-5)
    assert lateral == pytest.approx(112.5, abs=0.05)  # docs/hexvib_table3.md: 112.49 Hz


def test_resolved_peak_is_static_deflection_over_two_zeta(study):
    # a lightly damped mode that dominates u_x: peak = static / (2 zeta); the lateral mode
    # holds 98.7 % of the kinetic energy and the other modes add well under 1 % at its peak
    # (0.05 % here), hence 1 %
    harmonic = study.harmonic
    configuration = PAPER_CONFIGURATIONS[4]
    model = study.dynamics[4].model
    static = np.linalg.solve(model.stiffness, load_matrix(model.rotation) @ harmonic.case.load)
    zeta = float(study.modes[4].zeta[list(study.modes[4].labels).index("x")])
    assert configuration.height == pytest.approx(harmonic.case.position[2])
    assert harmonic.peak[4, 0] == pytest.approx(abs(static[0]) / (2 * zeta), rel=0.01)
    # the uniform grid misses the peak: its largest value is lower (and is a subset)
    assert np.all(harmonic.peak_grid <= harmonic.peak * (1 + 1e-12))
    assert harmonic.peak_grid[4, 0] < 0.5 * harmonic.peak[4, 0]


def test_table4_grid_peaks_agree_with_the_section4_frf(study):
    # two code paths: the per-configuration complex-mode response on the uniform grid and
    # the Section 4 FRF (harmonic_response) times the load at the same frequencies (1e-9)
    harmonic = study.harmonic
    uniform = np.isin(harmonic.frf.freq, harmonic.case.uniform_grid)
    assert uniform.sum() == harmonic.case.uniform_grid.size
    from_frf = harmonic.amplitude[:, uniform].max(axis=1)
    assert from_frf[:5] == pytest.approx(harmonic.peak_grid[4, :5], rel=1e-9)


def test_no_torsion_from_a_force_at_the_centre(study):
    # symmetric poses, force at the {P} origin, no moment: theta_z is not excited
    assert np.all(study.harmonic.peak[:, DOFS.index("theta_z")] == 0.0)
    assert np.all(np.isnan(study.harmonic.peak_frequency[:, DOFS.index("theta_z")]))


def test_resonance_speeds_satisfy_k_f_equal_f_n(study):
    table = study.milling.resonances
    assert table.mode.size > 100
    z = study.milling.conditions[0].n_teeth
    for row in range(table.mode.size):
        modes = study.modes[int(table.configuration[row])]
        f_n = float(modes.f_n[int(table.mode[row])])
        tooth = table.spindle_speed_rpm[row] * z / 60.0
        # damped (table) against undamped (modal analysis) frequency: sqrt(1 - zeta^2) with
        # zeta <= 1.2e-2, hence 1e-4
        assert table.harmonic[row] * tooth == pytest.approx(f_n, rel=1e-4)


def test_sweep_peaks_at_the_lateral_resonance_speed(study):
    # configuration 6, lateral mode, harmonic 1: u_x at the resonance speed is sqrt(2) times
    # its value at the half-power speeds n (1 +/- zeta) (single mode, zeta << 1); 2 % allows
    # for the other modes and harmonics
    milling = study.milling
    table, sweep = milling.resonances, milling.sweep
    pick = np.nonzero((table.configuration == 5) & (table.mode == 0) & (table.harmonic == 1))[0]
    assert pick.size == 1
    speed, zeta = table.spindle_speed_rpm[pick[0]], table.zeta[pick[0]]
    speeds = sweep.spindle_speed_rpm
    centre = int(np.argmin(np.abs(speeds - speed)))
    assert speeds[centre] == pytest.approx(speed, rel=1e-12)
    amplitude = sweep.amplitude[5, 0, 0]
    for neighbour in (speed * (1 - zeta), speed * (1 + zeta)):
        index = int(np.argmin(np.abs(speeds - neighbour)))
        assert amplitude[centre] / amplitude[index] == pytest.approx(np.sqrt(2.0), rel=0.02)


def test_roughing_over_finishing_is_the_chip_load_ratio(study):
    # every force is proportional to a f_z: (4 x 0.15) / (1 x 0.10) = 6 exactly (1e-9)
    ops = study.milling.operations
    ranges = study.milling.vibration_ranges
    for direction in ("up", "down"):
        ratio = ranges[ops.index(f"roughing-{direction}")] / ranges[
            ops.index(f"finishing-{direction}")]
        assert ratio == pytest.approx(np.full(ratio.shape, 6.0), rel=1e-9)


def test_up_and_down_milling_agree_at_full_immersion(study):
    # a_e = D: both engage 0 .. pi, the same cut (docs/milling.md), to round-off
    ops = study.milling.operations
    ranges = study.milling.vibration_ranges
    assert ranges[ops.index("roughing-up")] == pytest.approx(ranges[ops.index("roughing-down")],
                                                             rel=1e-9)


def test_safe_map_marks_amplitudes_above_the_limit(study):
    safe = study.milling.safe_map
    worst = safe.sweep.amplitude[:, :, :3].max(axis=2)
    assert np.array_equal(safe.forced_safe, worst <= study.settings.milling.amplitude_limit)
    # the highest speeds lie above every resonance (n > 60 f_max / Z): all safe
    assert np.all(safe.forced_safe[..., -1])


def test_xy_map_is_mirror_symmetric_about_the_x_axis(study):
    # the joint pairs are centred on 0 / 120 / 240 deg (base) and 60 / 180 / 300 deg
    # (platform): mirror symmetric in y, so f(x, y) = f(x, -y); 1e-9 is round-off
    fmap = study.xy_map
    assert fmap.axis_names == ("x", "y", "z")
    f_n = np.asarray(fmap.f_n)
    assert np.array_equal(np.isnan(f_n), np.isnan(f_n[:, ::-1]))
    assert np.nanmax(np.abs(f_n - f_n[:, ::-1]) / f_n) < 1e-9
    # the x-y stroke is reachable only in part of the height range
    assert np.any(~fmap.valid)
    assert np.any(fmap.valid)


def test_height_map_matches_the_modes_at_table2(study):
    # same model on two code paths (batched sweep, single-pose modal analysis): 1e-9
    fmap = study.height_map
    geometry = HexapodGeometry.paper()
    for mass_index, mass in enumerate(fmap.axis("mass")):
        for z_index in (0, fmap.axis("z").size - 1):
            height = float(fmap.axis("z")[z_index])
            model = PlatformModel.at_pose(
                geometry, Pose.from_mm_deg(0, 0, height * 1e3), PodTable.paper_table1(),
                study.settings.inertia(float(mass)))
            expected = modal_analysis(model, state_space=False).f_n
            assert fmap.f_n[mass_index, z_index] == pytest.approx(expected, rel=1e-9)
