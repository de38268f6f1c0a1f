"""Per-pod tables: six equal tables are the shared one; one softer pod breaks the symmetry."""

import numpy as np
import pytest
from modalid_datasets import dataset_path

from hexvib import cli
from hexvib.errors import PodTablesError
from hexvib.geometry import HexapodGeometry
from hexvib.inertia import PlatformInertia
from hexvib.modal import modal_analysis, modal_sweep
from hexvib.model import PlatformModel
from hexvib.pods import PodTables
from hexvib.pose import Pose
from modalid.campaign import run_campaign
from modalid.errors import ExtrapolationError, PodTableError
from modalid.io.podtable import read_podtable_csv
from modalid.manifest import read_manifest
from modalid.podtable import PodTable

GEOMETRY = HexapodGeometry.paper()
TABLE = PodTable.paper_table1()
INERTIA = PlatformInertia.paper_default(40.6)
CENTRED = Pose.from_mm_deg(0, 0, 930, 0, 0, 0)
SOFT = 0.8  # K_T factor of the softer pod
# a rank-one change of K_V leaves one of a double eigenvalue in place (interlacing); only
# rounding of the two eigensolves separates them
RTOL_INTERLACED = 1e-9


def _with_soft(pod, factor=SOFT):
    tables = [TABLE] * 6
    tables[pod - 1] = TABLE.scaled(k_factor=factor)
    return PodTables(tuple(tables))


def _horizontal_angle(modes, mode=0):
    """Direction of a mode's (u_x, u_y) motion [deg], modulo 180 (a mode's sign is free)."""
    ux, uy = modes.mode_shapes[0, mode], modes.mode_shapes[1, mode]
    return np.degrees(np.arctan2(uy, ux)) % 180.0


def test_six_equal_tables_are_the_shared_table_bit_for_bit():
    poses = Pose.from_mm_deg(np.array([0.0, 20.0, -15.0]), np.array([0.0, 10.0, 5.0]),
                             np.array([930.0, 880.0, 820.0]), np.array([0.0, 2.0, -1.0]),
                             0, np.array([0.0, 5.0, 10.0]))
    shared = PlatformModel.at_pose(GEOMETRY, poses, TABLE, INERTIA)
    six = PlatformModel.at_pose(GEOMETRY, poses, PodTables.shared(TABLE), INERTIA)
    for name in ("stiffness", "damping", "k_t", "c_t"):
        assert np.array_equal(getattr(shared, name), getattr(six, name)), name
    a, b = modal_analysis(shared), modal_analysis(six)
    assert np.array_equal(a.f_n, b.f_n)
    assert np.array_equal(a.zeta_state_space, b.zeta_state_space)
    assert np.array_equal(modal_sweep(GEOMETRY, poses, TABLE, INERTIA).f_n,
                          modal_sweep(GEOMETRY, poses, PodTables.shared(TABLE), INERTIA).f_n)


@pytest.mark.parametrize("pod", range(1, 7))
def test_one_softer_pod_splits_the_xy_pair(pod):
    symmetric = modal_analysis(PlatformModel.at_pose(GEOMETRY, CENTRED, TABLE, INERTIA))
    assert symmetric.f_n[0] == pytest.approx(symmetric.f_n[1], rel=1e-12)  # f_x = f_y
    modes = modal_analysis(PlatformModel.at_pose(GEOMETRY, CENTRED, _with_soft(pod), INERTIA))
    # a softer pod lowers one mode of the pair, the other keeps the symmetric frequency
    assert modes.f_n[0] < symmetric.f_n[0] * (1 - 1e-3)
    assert modes.f_n[1] == pytest.approx(symmetric.f_n[1], rel=RTOL_INTERLACED)
    # every frequency can only drop when a stiffness drops (Rayleigh quotient)
    assert np.all(modes.f_n <= symmetric.f_n * (1 + 1e-12))


@pytest.mark.parametrize("pod", range(1, 7))
def test_the_split_direction_follows_the_120_degree_symmetry(pod):
    """Pod i+2 is pod i turned by 120 deg about z, and pods 1 and 2 mirror about the x axis."""
    def angle(number):
        modes = modal_analysis(PlatformModel.at_pose(GEOMETRY, CENTRED,
                                                     _with_soft(number), INERTIA))
        return _horizontal_angle(modes)

    turned = (angle(pod) + 120.0) % 180.0
    assert angle((pod + 1) % 6 + 1) == pytest.approx(turned, abs=1e-6)
    frequencies = [modal_analysis(PlatformModel.at_pose(GEOMETRY, CENTRED, _with_soft(n),
                                                        INERTIA)).f_n for n in (pod, 7 - pod)]
    np.testing.assert_allclose(frequencies[0], frequencies[1], rtol=1e-9)  # mirror pods
    if pod in (1, 2):
        assert angle(3 - pod) == pytest.approx((180.0 - angle(pod)) % 180.0, abs=1e-6)


def test_fewer_than_six_pods_is_refused_naming_the_file(tmp_path):
    path = tmp_path / "pods.csv"
    rows = "".join(f"{pod},760.2,2.5e8,1031\n{pod},968.9,1.05e8,366\n" for pod in range(1, 6))
    path.write_text("pod,pod_length [mm],k_t [N/m],c_t [N s/m]\n" + rows)
    with pytest.raises(PodTablesError, match=r"pods\.csv.*5 of 6 pods.*missing pod\(s\) 6"):
        PodTables.read_csv(path)
    with pytest.raises(PodTableError, match="has a pod column"):
        read_podtable_csv(path)
    with pytest.raises(PodTablesError, match="need 6 pods, got 2"):
        PodTables((TABLE, TABLE))


def test_per_pod_csv_reads_back_each_pod(tmp_path):
    path = tmp_path / "pods.csv"
    rows = "".join(f"{pod},760.2,2.5e8,1031\n"
                   f"{pod},968.9,{1.05e8 * (1 + pod / 10):.6g},366\n" for pod in range(1, 7))
    path.write_text("pod,pod_length [mm],k_t [N/m],c_t [N s/m]\n" + rows)
    tables = PodTables.read_csv(path)  # lengths restart at each pod: no order warning
    assert [t.k_t[1] for t in tables.tables] == pytest.approx(
        [1.05e8 * (1 + pod / 10) for pod in range(1, 7)])
    lengths = np.array([0.7602, 0.9689, 0.9689, 0.7602, 0.9689, 0.9689])
    assert tables.k_t_at(lengths)[1] == pytest.approx(1.05e8 * 1.2)
    with pytest.raises(ExtrapolationError, match="pod 2 length 1000"):
        tables.k_t_at(np.where(np.arange(6) == 1, 1.0, 0.8))


def test_campaign_with_pods_named_gives_six_tables(tmp_path):
    folder = dataset_path("pod_campaign")
    head = ('[defaults]\nforce = "force"\nresponse = "acc"\nwindow = "rect"\nnperseg = 8192\n'
            'method = "sdof"\n')
    tests = "".join(f'[[test]]\nid = "p{pod}"\npod = {pod}\nrecord = "{folder}/pod_closed.uff"\n'
                    'pod_length_mm = 760.2\nband = [2150.0, 2950.0]\n' for pod in range(1, 7))
    path = tmp_path / "m.toml"
    path.write_text(head + tests)
    result = run_campaign(read_manifest(path))
    tables = PodTables.from_campaign(result)
    for table in tables.tables:  # the same record for every pod: the campaign's own table
        # (which merges the six repeats: an inverse-variance mean of equal values)
        np.testing.assert_allclose(table.k_t, result.pod_table.k_t, rtol=1e-12)
        assert table.pod_length.tolist() == pytest.approx([0.7602], rel=1e-12)
    path.write_text(head + tests.replace("pod = 6\n", ""))
    with pytest.raises(PodTablesError, match=r"m\.toml.*p6 name no pod"):
        PodTables.from_campaign(run_campaign(read_manifest(path)))


@pytest.mark.parametrize("value", ["7", "0", '"one"', "1.5"])
def test_manifest_pod_key_is_checked(tmp_path, value):
    path = tmp_path / "m.toml"
    path.write_text(f'[defaults]\nforce = "f"\nresponse = "a"\nband = [1.0, 2.0]\n[[test]]\n'
                    f'record = "r.uff"\npod = {value}\n')
    test = read_manifest(path).tests[0]
    assert test.error is not None
    assert "pod must be an integer 1-6" in test.error
    assert str(path) in test.error


def test_cli_pod_tables(capsys, tmp_path):
    path = tmp_path / "pods.csv"
    source = read_podtable_csv(dataset_path("paper_table1.csv"))
    rows = "".join(f"{pod},{length * 1e3:.6g},{k:.6g},{c:.6g}\n" for pod in range(1, 7)
                   for length, k, c in zip(source.pod_length, source.k_t, source.c_t,
                                           strict=True))
    path.write_text("pod,pod_length [mm],k_t [N/m],c_t [N s/m]\n" + rows)
    argv = ["modes", "--pose", "0", "0", "930", "0", "0", "0", "--mass", "40.6", "--json"]
    assert cli.main(argv) == 0
    shared = capsys.readouterr().out
    assert cli.main([*argv, "--pod-tables", str(path)]) == 0
    per_pod = capsys.readouterr().out
    assert '"pod_tables"' in per_pod
    assert shared.split('"natural_frequencies"')[1][:200] == \
        per_pod.split('"natural_frequencies"')[1][:200]
    path.write_text("pod,pod_length [mm],k_t [N/m],c_t [N s/m]\n1,760.2,2.5e8,1031\n")
    assert cli.main([*argv, "--pod-tables", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("hexvib: error: ") and "pods.csv" in err and "missing pod" in err
