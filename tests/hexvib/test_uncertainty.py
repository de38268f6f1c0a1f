"""Pod-table uncertainty carried to the platform: closed form, central differences, Monte Carlo."""

import json

import numpy as np
import pytest

from hexvib import cli
from hexvib.dynamics import PlatformDynamics
from hexvib.geometry import HexapodGeometry
from hexvib.inertia import PlatformInertia
from hexvib.milling import paper_condition
from hexvib.model import PlatformModel
from hexvib.pods import PodTables
from hexvib.pose import Pose
from hexvib.report.tables import platform_tables
from hexvib.spindle import steady_state_response
from hexvib.uncertainty import (
    frequency_uncertainty,
    monte_carlo,
    natural_frequencies_of,
    propagate,
    table_parameters,
)
from modalid.io.podtable import read_podtable_csv
from modalid.podtable import PodTable

GEOMETRY = HexapodGeometry.paper()
INERTIA = PlatformInertia.paper_default(40.6)
POSE = Pose.from_mm_deg(20, -10, 850, 2, -1, 5)  # pods at six different lengths
PAPER = PodTable.paper_table1()
K_REL, C_REL = 0.02, 0.05  # relative standard deviations of the rows
# a central difference of 1e-3 sigma differs from the derivative by O(step^2): round-off of the
# eigensolve (1e-16 / 1e-3 relative to a 2 % change) dominates
RTOL_LINEAR = 1e-6
N_SAMPLES = 300
# the sample standard deviation of n draws scatters by 1/sqrt(2 n); 4 of those
RTOL_MONTE_CARLO = 4 / np.sqrt(2 * N_SAMPLES)


def _table():
    return PodTable(PAPER.pod_length, PAPER.k_t, PAPER.c_t, zeta=PAPER.zeta,
                    k_t_std=K_REL * PAPER.k_t, c_t_std=C_REL * PAPER.c_t, labels=PAPER.labels)


def _per_pod():
    return PodTables(tuple(_table() for _ in range(6)))  # six tables, independent rows


@pytest.mark.parametrize("pods", [_table(), _per_pod()], ids=["shared", "per-pod"])
def test_closed_form_matches_central_differences(pods):
    model = PlatformModel.at_pose(GEOMETRY, POSE, pods, INERTIA)
    closed = frequency_uncertainty(model, pods)
    value, std = propagate(natural_frequencies_of(GEOMETRY, POSE, INERTIA), pods,
                           damping=False, step=1e-3)
    np.testing.assert_allclose(closed.f_n, value, rtol=1e-12)
    np.testing.assert_allclose(closed.f_n_std, std, rtol=RTOL_LINEAR)
    assert closed.sensitivity.shape == (6, len(table_parameters(pods, damping=False)))


def test_scaling_every_stiffness_gives_half_the_relative_std():
    """f ~ sqrt(K): a common relative error s of every K_T gives s/2 on every frequency."""
    table = PodTable(PAPER.pod_length[:1], PAPER.k_t[:1], PAPER.c_t[:1],
                     k_t_std=K_REL * PAPER.k_t[:1]).as_constant()
    model = PlatformModel.at_pose(GEOMETRY, POSE, table, INERTIA)
    result = frequency_uncertainty(model, table)
    np.testing.assert_allclose(result.f_n_std / result.f_n, K_REL / 2, rtol=1e-9)


def test_shared_table_correlates_the_pods():
    """Shared rows move the six pods together: larger spread than six independent tables."""
    shared, per_pod = _table(), _per_pod()
    a = frequency_uncertainty(PlatformModel.at_pose(GEOMETRY, POSE, shared, INERTIA), shared)
    b = frequency_uncertainty(PlatformModel.at_pose(GEOMETRY, POSE, per_pod, INERTIA), per_pod)
    assert np.all(a.f_n_std > b.f_n_std)
    np.testing.assert_array_equal(a.f_n, b.f_n)


def test_monte_carlo_agrees_with_the_linearisation():
    pods = _per_pod()
    function = natural_frequencies_of(GEOMETRY, POSE, INERTIA)
    samples = monte_carlo(function, pods, n_samples=N_SAMPLES, rng=7, damping=False)
    linear = frequency_uncertainty(PlatformModel.at_pose(GEOMETRY, POSE, pods, INERTIA), pods)
    np.testing.assert_allclose(samples.std(axis=0, ddof=1), linear.f_n_std,
                               rtol=RTOL_MONTE_CARLO)
    again = monte_carlo(function, pods, n_samples=5, rng=7, damping=False)
    np.testing.assert_array_equal(again, samples[:5])  # seeded: the same draws


def test_peak_amplitude_std_follows_the_damping():
    """A resonant milling peak scales with 1 / C_T: its relative std is C_REL, K adds little."""
    pose = Pose.from_mm_deg(0, 0, 930, 0, 0, 0)
    condition = paper_condition("roughing", "up")
    table = _table()

    def peak(pods):  # u_x at the speed whose tooth frequency meets the lowest mode
        dynamics = PlatformDynamics.from_model(PlatformModel.at_pose(GEOMETRY, pose, pods,
                                                                     INERTIA))
        resonance = 60 * dynamics.f_d[0] / 3
        return steady_state_response(dynamics, condition, resonance).amplitude[:1]

    value, std = propagate(peak, table)
    assert std[0] / value[0] == pytest.approx(C_REL, rel=0.1)


def test_rows_without_std_are_exact():
    model = PlatformModel.at_pose(GEOMETRY, POSE, PAPER, INERTIA)
    result = frequency_uncertainty(model, PAPER)
    assert result.parameters == ()
    np.testing.assert_array_equal(result.f_n_std, 0.0)


def test_study_reports_the_frequency_std(paper_study, main_job):
    # Table 1 has no standard deviations: exact, 0 Hz
    rows = platform_tables(paper_study)["modes"].rows
    assert [row["f_n_std"] for row in rows] == [0.0] * len(rows)
    result, _ = main_job  # the identified table carries k_t_std
    study = result.study
    for index, configuration in enumerate(study.configurations):
        model = study.dynamics[index].model
        expected = frequency_uncertainty(model, study.pods).f_n_std
        np.testing.assert_allclose(study.f_n_std[index], expected, rtol=1e-12)
        assert np.all(expected > 0), configuration.label
    text = (result.folder / "platform" / "natural_frequencies.csv").read_text()
    assert "f_x_std [Hz]" in text


def test_cli_modes_gives_f_n_std_when_the_table_has_k_t_std(tmp_path, capsys):
    path = tmp_path / "pods.csv"
    path.write_text("pod_length [mm],k_t [N/m],c_t [N s/m],k_t_std [N/m],c_t_std [N s/m]\n"
                    "760.2,2.5e8,1031,5e6,50\n968.9,1.05e8,366,2.1e6,20\n")
    argv = ["modes", "--pose", "20", "-10", "850", "2", "-1", "5", "--mass", "40.6", "--json"]
    assert cli.main(argv) == 0
    assert "f_n_std" not in json.loads(capsys.readouterr().out)["modes"][0]
    assert cli.main([*argv, "--pods", str(path)]) == 0
    report = json.loads(capsys.readouterr().out)
    model = PlatformModel.at_pose(GEOMETRY, POSE, read_podtable_csv(path), INERTIA)
    expected = frequency_uncertainty(model, read_podtable_csv(path)).f_n_std
    assert [m["f_n_std"] for m in report["modes"]] == pytest.approx(expected, rel=1e-12)
