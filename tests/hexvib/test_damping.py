"""Damping model: hysteretic closed forms, agreement with viscous where c omega = eta k."""

import json

import numpy as np
import pytest

from hexvib import cli
from hexvib.dynamics import PlatformDynamics
from hexvib.errors import HexvibInputError, LossFactorError
from hexvib.geometry import HexapodGeometry
from hexvib.inertia import PlatformInertia
from hexvib.milling import paper_condition
from hexvib.modal import modal_analysis
from hexvib.model import PlatformModel
from hexvib.pods import PodTables
from hexvib.pose import Pose
from hexvib.response import ComplexModes, harmonic_response, integrate_steady_state
from hexvib.spindle import steady_state_response
from modalid.manifest import read_manifest
from modalid.podtable import PodTable

GEOMETRY = HexapodGeometry.paper()
TABLE = PodTable.paper_table1()
INERTIA = PlatformInertia.paper_default(40.6)
CENTRED = Pose.from_mm_deg(0, 0, 930, 0, 0, 0)
ETA = 0.05
# the pole-residue form and the direct solve differ by the rounding of a 6x6 eigensolve
RTOL_SOLVE = 1e-9


def _model(pose=CENTRED, pods=TABLE, **options):
    return PlatformModel.at_pose(GEOMETRY, pose, pods, INERTIA, **options)


def test_heave_receptance_at_resonance_is_one_over_eta_k():
    """Centred pose: u_z is decoupled, an SDOF with k = K_V[z, z]: |H(omega_z)| = 1/(eta k)."""
    model = _model(damping="hysteretic", loss_factor=ETA)
    k_zz = model.stiffness[2, 2]
    assert np.allclose(model.stiffness[2, [0, 1, 3, 4, 5]], 0, atol=1e-6 * k_zz)
    f_z = np.sqrt(k_zz / model.mass[2, 2]) / (2 * np.pi)
    for method in ("modal", "direct"):
        h = harmonic_response(model, [f_z], method=method).values[2, 2, 0]
        assert abs(h) == pytest.approx(1.0 / (ETA * k_zz), rel=RTOL_SOLVE)
        assert np.angle(h) == pytest.approx(-np.pi / 2, abs=1e-9)  # in quadrature


def test_viscous_and_hysteretic_agree_where_c_omega_is_eta_k():
    """Equal pod lengths: C_V = (c/k) K_V and D_V = eta K_V, equal dynamic stiffness there."""
    viscous = _model()
    hysteretic = _model(damping="hysteretic", loss_factor=ETA)
    k, c = viscous.k_t[0], viscous.c_t[0]
    assert np.ptp(viscous.k_t) == 0 and np.ptp(viscous.c_t) == 0
    f_star = ETA * k / c / (2 * np.pi)
    both = [harmonic_response(m, [f_star, 2 * f_star]).values for m in (viscous, hysteretic)]
    np.testing.assert_allclose(both[1][..., 0], both[0][..., 0], rtol=1e-8,
                               atol=1e-8 * np.abs(both[0][..., 0]).max())
    # at 2 f* the viscous damping force is twice the hysteretic one (above every mode, where
    # Im H = -d / ((k - w^2 m)^2 + d^2) with d << |k - w^2 m|)
    assert both[0][0, 0, 1].imag / both[1][0, 0, 1].imag == pytest.approx(2.0, rel=1e-3)


def test_proportional_structural_damping_gives_zeta_eta_over_two():
    modes = modal_analysis(_model(damping="hysteretic", loss_factor=ETA))
    np.testing.assert_allclose(modes.zeta, ETA / 2, rtol=1e-12)
    np.testing.assert_allclose(modes.zeta_state_space, ETA / 2, rtol=1e-9)
    # the upper poles +j sqrt(mu): -Re/|pole| = sin(atan(eta)/2), eta/2 to eta^2/8
    ratios = PlatformDynamics.from_model(_model(damping="hysteretic",
                                                loss_factor=ETA)).zeta
    np.testing.assert_allclose(ratios, np.sin(np.arctan(ETA) / 2), rtol=1e-9)


def test_default_loss_factor_is_twice_the_pod_zeta_and_general_case_matches_direct():
    pose = Pose.from_mm_deg(30, -20, 850, 3, -2, 10)  # unequal pod lengths: not proportional
    model = _model(pose, damping="hysteretic")
    expected = 2 * np.interp(model.pod_lengths, TABLE.pod_length, TABLE.zeta)
    np.testing.assert_allclose(model.loss_factor, expected, rtol=1e-15)
    assert np.all(model.damping == 0) and np.all(model.c_t == 0)
    freq = np.linspace(20.0, 900.0, 301)
    modal = harmonic_response(model, freq).values
    direct = harmonic_response(model, freq, method="direct").values
    np.testing.assert_allclose(modal, direct, rtol=0, atol=RTOL_SOLVE * np.abs(direct).max())
    modes = modal_analysis(model)
    np.testing.assert_allclose(modes.zeta, modes.zeta_state_space, rtol=1e-3)  # light coupling
    assert np.all((modes.zeta > expected.min() / 2 * 0.99) & (modes.zeta < expected.max() / 2
                                                                * 1.01))


def test_steady_state_milling_uses_the_complex_stiffness():
    """The milling solve's harmonics are H(k f) B W_k with H from (K + jD - w^2 M)^-1."""
    model = _model(damping="hysteretic")
    dynamics = PlatformDynamics.from_model(model)
    condition = paper_condition("roughing", "up")
    state = steady_state_response(dynamics, condition, 1505.0)
    viscous = steady_state_response(PlatformDynamics.from_model(_model()), condition, 1505.0)
    assert np.all(np.isfinite(state.amplitude))
    assert not np.allclose(state.amplitude, viscous.amplitude, rtol=1e-3)
    freq = np.array([10.0, 112.0, 400.0])
    np.testing.assert_allclose(ComplexModes.from_model(model).receptance(freq),
                               np.moveaxis(np.linalg.solve(
                                   model.stiffness + 1j * model.structural_damping
                                   - (2 * np.pi * freq[:, None, None]) ** 2 * model.mass,
                                   np.broadcast_to(np.eye(6), (3, 6, 6))), 0, -1),
                               rtol=RTOL_SOLVE, atol=1e-20)


def test_per_pod_loss_factors_follow_each_pod_table():
    tables = [TABLE] * 6
    tables[2] = PodTable(TABLE.pod_length, TABLE.k_t, TABLE.c_t, zeta=TABLE.zeta * 2)
    model = _model(pods=PodTables(tuple(tables)), damping="hysteretic")
    assert model.loss_factor[2] == pytest.approx(2 * model.loss_factor[0])


@pytest.mark.parametrize("eta", [-0.1, 1.5, float("nan")])
def test_loss_factor_outside_zero_one_is_refused(eta):
    with pytest.raises(LossFactorError, match="outside"):
        _model(damping="hysteretic", loss_factor=eta)


def test_pod_table_zeta_above_half_is_refused_naming_the_file(tmp_path, capsys):
    path = tmp_path / "wet.csv"
    path.write_text("pod_length [mm],zeta [1],k_t [N/m],c_t [N s/m]\n760.2,0.6,2.5e8,1031\n"
                    "968.9,0.03,1.05e8,366\n")
    argv = ["modes", "--pose", "0", "0", "930", "0", "0", "0", "--mass", "40.6", "--pods",
            str(path), "--damping", "hysteretic"]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "wet.csv" in err and "zeta 0.6" in err and "loss factor 1.2" in err
    no_zeta = PodTable(TABLE.pod_length, TABLE.k_t, TABLE.c_t)
    with pytest.raises(HexvibInputError, match="zeta column"):
        _model(pods=no_zeta, damping="hysteretic")


def test_time_integration_refuses_hysteretic():
    with pytest.raises(HexvibInputError, match="not causal"):
        integrate_steady_state(_model(damping="hysteretic"), 100.0, [1.0, 0.0, 0.0])


def test_unknown_damping_model_is_refused():
    with pytest.raises(HexvibInputError, match="coulomb"):
        _model(damping="coulomb")


def test_manifest_damping_key(tmp_path):
    path = tmp_path / "m.toml"
    body = '[[test]]\nrecord = "r.uff"\nforce = "f"\nresponse = "a"\nband = [1.0, 2.0]\n'
    path.write_text('[defaults]\ndamping = "hysteretic"\n' + body)
    assert read_manifest(path).damping == "hysteretic"
    path.write_text(body)
    assert read_manifest(path).damping == "viscous"
    path.write_text('[defaults]\ndamping = "dry"\n' + body)
    with pytest.raises(Exception, match=r"m\.toml: \[defaults\] damping must be one of"):
        read_manifest(path)


def test_cli_reports_the_damping_model_and_the_other(capsys):
    argv = ["modes", "--pose", "0", "0", "930", "0", "0", "0", "--mass", "40.6", "--json"]
    assert cli.main([*argv, "--damping", "hysteretic", "--loss-factor", "0.05"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["damping"] == "hysteretic"
    assert [m["zeta"] for m in report["modes"]] == pytest.approx([0.025] * 6, rel=1e-12)
    milling = ["milling", "--operation", "roughing", "--direction", "up", "--config", "6",
               "--no-chatter", "--rpm", "1400", "1600", "5", "--json"]
    assert cli.main(milling) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["damping"] == "viscous"
    assert report["other_damping"]["damping"] == "hysteretic"
    viscous_peak = report["max_amplitude"]["u_x"]["amplitude"]
    hysteretic_peak = report["other_damping"]["max_amplitude"]["u_x"]["amplitude"]
    # platform zeta 0.08 % viscous against ~2.7 % hysteretic: the resonant peak scales 1/zeta
    ratio = report["other_damping"]["damping_ratios"][0] / report["damping_ratios"][0]
    assert viscous_peak / hysteretic_peak == pytest.approx(ratio, rel=0.1)
