"""Singularity margin (error gain of J^-1), joint-angle limits, and their marks and errors."""

import json

import numpy as np
import pytest
from scipy.optimize import brentq, least_squares
from scipy.spatial.transform import Rotation

from hexvib import cli
from hexvib.configurations import PAPER_CONFIGURATIONS
from hexvib.errors import NearSingularPoseError, SingularPoseError, WorkspaceError
from hexvib.geometry import HexapodGeometry
from hexvib.inertia import PlatformInertia
from hexvib.kinematics import (
    NEAR_SINGULAR_GAIN,
    error_gain,
    inverse_kinematics,
    joint_angles,
    length_scale,
    pod_kinematics,
)
from hexvib.modal import STATUS_CODES, modal_sweep
from hexvib.model import PlatformModel
from hexvib.pose import Pose
from hexvib.sweep import sweep_workspace
from modalid.errors import InputFileError
from modalid.podtable import PodTable

GEOMETRY = HexapodGeometry.paper()
PODS = PodTable.paper_table1()
INERTIA = PlatformInertia.paper_default(40.6)
RHO = length_scale(GEOMETRY)


def gain_at(rz_deg, z_mm=800.0):
    return float(error_gain(GEOMETRY, pod_kinematics(GEOMETRY,
                                                     Pose.from_mm_deg(0, 0, z_mm, 0, 0, rz_deg))))


def forward_kinematics(lengths, start):
    """Pose (position [m], rotation) with these pod lengths, by least squares on the inverse
    kinematics alone (no Jacobian of the code under test)."""

    def residual(v):
        pose = Pose(v[:3], v[3:])
        return pod_kinematics(GEOMETRY, pose).pod_lengths - lengths

    x0 = np.concatenate([start.position, start.angles])
    fit = least_squares(residual, x0, xtol=1e-15, ftol=1e-15, gtol=1e-15, diff_step=1e-7)
    assert np.max(np.abs(fit.fun)) < 1e-12
    return Pose(fit.x[:3], fit.x[3:])


def platform_motion(before, after):
    """|dx~| = sqrt(|du|^2 + rho^2 |dtheta|^2), dtheta the rotation vector in {W}."""
    du = after.position - before.position
    dtheta = Rotation.from_matrix(after.rotation @ before.rotation.T).as_rotvec()
    return float(np.sqrt(du @ du + RHO**2 * dtheta @ dtheta))


def test_paper_home_poses_are_not_near_singular():
    for configuration in PAPER_CONFIGURATIONS:
        kin = inverse_kinematics(GEOMETRY, configuration.pose)
        # a pod-length error moves the centred platform about twice as much (1.8 ... 2.3)
        assert 1.0 < float(error_gain(GEOMETRY, kin)) < 0.3 * NEAR_SINGULAR_GAIN
        configuration.model()  # accepted
    # nor the corners of the x-y stroke at the three heights
    corners = Pose.from_mm_deg([[-130], [130]], [[-130, 130]], [[[710]], [[820]], [[930]]])
    gains = error_gain(GEOMETRY, pod_kinematics(GEOMETRY, corners))
    assert np.all(gains < 0.5 * NEAR_SINGULAR_GAIN)


@pytest.mark.parametrize("rz", [89.5, 90.5, 89.99, 90.01])
def test_fichter_singularity_neighbourhood_is_near_singular(rz):
    # theta_z = 90 deg at Z = 800 mm is inside the pod-length range, and so are its neighbours
    pose = Pose.from_mm_deg(0, 0, 800, 0, 0, rz)
    inverse_kinematics(GEOMETRY, pose, max_gain=None)  # inside the pod-length workspace
    with pytest.raises(NearSingularPoseError, match=rf"near-singular.*rz={rz:g} deg") as info:
        PlatformModel.at_pose(GEOMETRY, pose, PODS, INERTIA)
    assert info.value.gain > NEAR_SINGULAR_GAIN
    assert isinstance(info.value, SingularPoseError)
    # allowed on request: the soft torsion mode that the margin keeps out of the results
    model = PlatformModel.at_pose(GEOMETRY, pose, PODS, INERTIA, allow_near_singular=True)
    assert model.stiffness.shape == (6, 6)


def test_sweeps_mark_near_singular_poses():
    rz = np.array([0.0, 89.5, 89.99, 90.0, 90.01, 90.5])
    swept = modal_sweep(GEOMETRY, Pose.from_mm_deg(0, 0, 800, 0, 0, rz), PODS, INERTIA)
    assert swept.status.tolist() == [0, 4, 4, 3, 4, 4]
    assert np.all(np.isnan(swept.f_n[1:]))
    assert "near-singular" in STATUS_CODES[4]
    # without the margin the sweep reports the 0.03 Hz and 1.7 Hz modes as valid
    bare = modal_sweep(GEOMETRY, Pose.from_mm_deg(0, 0, 800, 0, 0, rz), PODS, INERTIA,
                       max_gain=None)
    assert bare.status.tolist() == [0, 0, 0, 3, 0, 0]
    assert bare.f_n[2, 0] < 0.1
    # the workspace map over Z = 780-815 mm, theta_z = 90 +- 0.5 deg: nothing passes as valid
    fmap = sweep_workspace(GEOMETRY, PODS, z=np.linspace(0.780, 0.815, 4),
                           rz=np.deg2rad([89.5, 90.0, 90.5]), masses=[40.6])
    assert not np.any(fmap.valid)
    assert set(np.unique(fmap.status).tolist()) == {3, 4}


def test_gain_agrees_between_sweep_and_single_pose_at_the_threshold():
    edge = brentq(lambda rz: gain_at(rz) - NEAR_SINGULAR_GAIN, 75.0, 85.0, xtol=1e-12)
    below, above = Pose.from_mm_deg(0, 0, 800, 0, 0, [edge - 1e-3, edge + 1e-3])
    swept = modal_sweep(GEOMETRY, Pose.from_mm_deg(0, 0, 800, 0, 0, [edge - 1e-3, edge + 1e-3]),
                        PODS, INERTIA)
    assert swept.status.tolist() == [0, 4]
    PlatformModel.at_pose(GEOMETRY, below, PODS, INERTIA)
    with pytest.raises(NearSingularPoseError):
        PlatformModel.at_pose(GEOMETRY, above, PODS, INERTIA)


def test_at_the_threshold_a_1_percent_pod_error_moves_the_platform_10_percent():
    # docs/hexvib_singularity.md: at G = NEAR_SINGULAR_GAIN the worst 1 % pod-length error
    # (|dL| = 1 % of the mean pod length) moves the platform by G x 1 % = 10 % of it, to
    # first order. Checked by solving the forward kinematics for a small multiple eps of that
    # error (first order: the ratio is exact to O(eps)), with no use of J^-1.
    edge = brentq(lambda rz: gain_at(rz) - NEAR_SINGULAR_GAIN, 75.0, 85.0, xtol=1e-12)
    pose = Pose.from_mm_deg(0, 0, 800, 0, 0, edge)
    kin = pod_kinematics(GEOMETRY, pose)
    scaled = kin.inv_jacobian * np.array([1, 1, 1, 1 / RHO, 1 / RHO, 1 / RHO])
    left, _, _ = np.linalg.svd(scaled)
    mean_length = float(np.mean(kin.pod_lengths))
    eps = 1e-4
    error = 0.01 * mean_length * left[:, -1]  # the worst direction, |dL| = 1 % of mean L
    moved = forward_kinematics(kin.pod_lengths + eps * error, pose)
    assert platform_motion(pose, moved) / eps == pytest.approx(
        NEAR_SINGULAR_GAIN * 0.01 * mean_length, rel=1e-3)
    # any other direction moves it less
    rng = np.random.default_rng(7)
    for _ in range(5):
        direction = rng.normal(size=6)
        direction *= 0.01 * mean_length / np.linalg.norm(direction)
        moved = forward_kinematics(kin.pod_lengths + eps * direction, pose)
        assert platform_motion(pose, moved) / eps < NEAR_SINGULAR_GAIN * 0.01 * mean_length
    # and at the home pose the worst case is about 2 %, a fifth of the margin
    home = Pose.from_mm_deg(0, 0, 800)
    kin = pod_kinematics(GEOMETRY, home)
    left, sigma, _ = np.linalg.svd(kin.inv_jacobian * np.array([1, 1, 1, 1 / RHO, 1 / RHO,
                                                                 1 / RHO]))
    moved = forward_kinematics(kin.pod_lengths + eps * 0.01 * mean_length * left[:, -1], home)
    assert platform_motion(home, moved) / eps == pytest.approx(
        0.01 * mean_length / sigma[-1], rel=1e-3)
    assert 1 / sigma[-1] < 0.3 * NEAR_SINGULAR_GAIN


def limited(universal=None, spherical=None):
    g = GEOMETRY
    return HexapodGeometry(g.base_joints, g.platform_joints, g.pod_length_range,
                           g.stroke_x, g.stroke_y, g.stroke_z, g.payload_mass_range, g.name,
                           universal_joint_limit=universal, spherical_joint_limit=spherical)


def test_joint_angles_of_the_centred_pose():
    kin = pod_kinematics(GEOMETRY, Pose.from_mm_deg(0, 0, 820))
    universal, spherical = joint_angles(Pose.from_mm_deg(0, 0, 820), kin)
    # level platform: pod to base normal and pod to platform normal are the same angle,
    # cos = (z + 4 mm offset) / L
    expected = np.arccos((0.820 - 0.004) / kin.pod_lengths)
    np.testing.assert_allclose(universal, expected, rtol=1e-12)
    np.testing.assert_allclose(spherical, expected, rtol=1e-12)


def test_joint_angle_limits_put_poses_outside_the_workspace():
    geometry = limited(universal=np.deg2rad(30.0))
    inverse_kinematics(geometry, Pose.from_mm_deg(0, 0, 800, 0, 0, 60))  # 29.9 deg
    with pytest.raises(WorkspaceError, match=r"pod \d universal joint angle 31\.89 deg is "
                                             r"beyond the geometry's limit 30\.00 deg"):
        inverse_kinematics(geometry, Pose.from_mm_deg(0, 0, 800, 0, 0, 75))
    # a tilt opens the spherical joints more than the universal ones on one side
    tilted = Pose.from_mm_deg(0, 0, 820, 15, 0, 0)
    universal, spherical = joint_angles(tilted, pod_kinematics(GEOMETRY, tilted))
    limit = 0.5 * (universal.max() + spherical.max())
    assert spherical.max() > limit > universal.max()
    with pytest.raises(WorkspaceError, match="spherical joint angle"):
        inverse_kinematics(limited(spherical=limit), tilted)
    inverse_kinematics(limited(universal=limit), tilted)
    swept = modal_sweep(limited(universal=np.deg2rad(30.0)),
                        Pose.from_mm_deg(0, 0, 800, 0, 0, [0.0, 75.0]), PODS, INERTIA)
    assert swept.status.tolist() == [0, 5]
    swept = modal_sweep(limited(spherical=limit), Pose(np.array([[0, 0, 0.82]] * 2),
                                                       np.array([[0.0, 0, 0], tilted.angles])),
                        PODS, INERTIA)
    assert swept.status.tolist() == [0, 5]


def test_joint_angle_limits_in_geometry_files(tmp_path):
    data = GEOMETRY.to_dict()
    data["limits"]["universal_joint_angle_deg"] = 30.0
    data["limits"]["spherical_joint_angle_deg"] = 40.0
    path = tmp_path / "g.json"
    path.write_text(json.dumps(data))
    geometry = HexapodGeometry.from_file(path)
    assert geometry.universal_joint_limit == pytest.approx(np.deg2rad(30.0))
    assert geometry.spherical_joint_limit == pytest.approx(np.deg2rad(40.0))
    assert geometry.to_dict()["limits"]["spherical_joint_angle_deg"] == pytest.approx(40.0)
    assert "universal_joint_angle_deg" not in GEOMETRY.to_dict()["limits"]
    data["limits"]["spherical_joint_angle_deg"] = 200.0
    path.write_text(json.dumps(data))
    with pytest.raises(InputFileError, match=r"spherical_joint_angle_deg must be in "
                                             r"\(0, 180\] deg, got 200") as info:
        HexapodGeometry.from_file(path)
    assert str(path) in str(info.value)


def test_cli_refuses_near_singular_poses_unless_allowed(capsys):
    pose = ["0", "0", "800", "0", "0", "90.5"]
    for command in (["modes"], ["harmonic", "--force", "1", "0", "0", "--fmin", "0.5",
                                "--fmax", "5", "--n", "10"]):
        code = cli.main([*command, "--pose", *pose, "--mass", "40.6"])
        out, err = capsys.readouterr()
        assert code == 2
        assert out == ""
        assert err.count("\n") == 1
        assert err.startswith("hexvib: error: near-singular pose")
        assert "rz=90.5" in err
        code = cli.main([*command, "--pose", *pose, "--mass", "40.6", "--allow-near-singular",
                         "--json"])
        out, err = capsys.readouterr()
        assert code == 0
        assert err == ""
    assert json.loads(out)["pose"]["rz"] == pytest.approx(90.5)


def test_cli_sweep_counts_near_singular_poses(capsys):
    code = cli.main(["sweep", "--z", "780", "815", "3", "--rz", "89.5", "90.5", "3",
                     "--mass", "40.6", "--json"])
    out, _ = capsys.readouterr()
    assert code == 1  # nothing could be computed: said, and not exit 0
    assert "no grid point could be computed" in json.loads(out)["problems"][0]
    status = json.loads(out)["status"]
    assert status[STATUS_CODES[4]] == 6
    assert status[STATUS_CODES[3]] == 3
    assert status["ok"] == 0
