"""Model updating (hexvib.update, hexvib update): inertia fitted back from modes of a known one."""

import csv
import json
import re
from pathlib import Path

import numpy as np
import pytest

from hexvib import cli
from hexvib.errors import HexvibInputError, ModeMatchError, UpdateConvergenceError
from hexvib.geometry import HexapodGeometry
from hexvib.inertia import PAPER_PLATFORM_INERTIA, PlatformInertia
from hexvib.inertia_file import read_inertia_file, write_inertia_file
from hexvib.modal import modal_analysis
from hexvib.model import DOFS, PlatformModel
from hexvib.pose import Pose
from hexvib.update import (
    MAC_MIN,
    MeasuredMode,
    MeasuredModes,
    MeasuredTest,
    read_measured_modes,
    update_inertia,
)
from modalid.errors import InputFileError
from modalid.podtable import PodTable

GEOMETRY = HexapodGeometry.paper()
PODS = PodTable.paper_table1()
TRUTH = PlatformInertia(40.6, np.diag([0.8, 0.8, 1.1]))  # not the default (0.67, 0.96)
RTOL_FIT = 0.005  # the known-truth tolerance for fitting back a known inertia
TABLE3 = Path(__file__).parents[1] / "reference" / "paper_table3.csv"
# docs/hexvib_table3.md: which physical mode each printed row of Table 3 is
TABLE3_LABELS = {"along x": "x", "along y": "y", "along z": "torsion_z", "around x": "tilt_x",
                 "around y": "tilt_y", "around z": "z"}


def true_modes(pose, body=TRUTH, mass_form="paper"):
    return modal_analysis(PlatformModel.at_pose(GEOMETRY, pose, PODS, body, mass_form=mass_form))


def measured_from(poses, *, how, body=TRUTH, mass_form="paper", noise=None, rng=None):
    tests = []
    for k, pose in enumerate(poses):
        modes = true_modes(pose, body, mass_form)
        entries = []
        for r in range(6):
            f_n, std = float(modes.f_n[r]), None
            if noise is not None:
                std = noise * f_n
                f_n += std * rng.standard_normal()
            entries.append(MeasuredMode(
                f_n, std, str(modes.labels[r]) if how == "label" else None,
                modes.mode_shapes[:, r] if how == "mac" else None))
        tests.append(MeasuredTest(f"pose {k + 1}", tuple(entries), pose, body.mass))
    return MeasuredModes(tuple(tests), "synthetic.json")


HEIGHTS = [Pose.from_mm_deg(0, 0, z) for z in (710, 820, 930)]


@pytest.mark.parametrize("how", ["label", "mac", "order"])
def test_known_inertia_is_fitted_back(how):
    result = update_inertia(measured_from(HEIGHTS, how=how), GEOMETRY, PODS)
    assert result.names == ("tilt_inertia@40.6kg", "torsion_inertia@40.6kg")
    np.testing.assert_allclose(result.initial, [0.67, 0.96])  # the default's, not the truth
    # noise-free modes of the same model: back to rounding, far inside the 0.5 % asked for
    np.testing.assert_allclose(result.values, [0.8, 1.1], rtol=1e-8)
    assert np.all(np.abs(result.values / [0.8, 1.1] - 1) < RTOL_FIT)
    assert result.matching == {f"pose {k}": how for k in (1, 2, 3)}
    assert max(abs(r.relative) for r in result.residuals) < 1e-9
    body = result.bodies[0]
    np.testing.assert_allclose(body.about_origin(), TRUTH.about_origin(), rtol=1e-8)


def test_noisy_frequencies_with_std_give_consistent_deviations(rng):
    # 0.2 % frequency noise, f_n_std given: the fit lands within 0.5 % and within 4 std of
    # the truth, and the weighted residuals have unit scale (chi^2 / dof ~ 1)
    poses = [Pose.from_mm_deg(x, 0, z) for z in (760, 820, 880) for x in (0, 40)]
    fits = [update_inertia(measured_from(poses, how="label", noise=0.002, rng=rng), GEOMETRY,
                           PODS) for _ in range(4)]
    for result in fits:
        assert result.weighting == "f_n_std"
        assert np.all(np.abs(result.values / [0.8, 1.1] - 1) < RTOL_FIT)
        assert np.all(np.abs(result.values - [0.8, 1.1]) < 4 * result.std)
        assert 0.5 < result.residual_scale < 1.6
    # the std is the spread of repeated fits, to the precision four repeats allow
    spread = np.std([r.values for r in fits], axis=0, ddof=1)
    assert np.all(spread < 3 * fits[0].std)


def test_mass_centre_height_with_rigid_body_mass_matrix():
    body = PlatformInertia(90.6, np.diag([0.9, 0.9, 1.2]), (0.0, 0.0, 0.05))
    poses = [Pose.from_mm_deg(20, 0, z, 3, 0, 10) for z in (780, 820, 880)]
    measured = measured_from(poses, how="mac", body=body, mass_form="rigid_body")
    result = update_inertia(measured, GEOMETRY, PODS, mass_form="rigid_body",
                            fit_centre_height=True)
    origin = body.about_origin()
    np.testing.assert_allclose(result.values, [origin[0, 0], origin[2, 2], 0.05], rtol=1e-6)
    np.testing.assert_allclose(result.bodies[0].inertia, body.inertia, atol=1e-6)
    np.testing.assert_allclose(result.bodies[0].centre_of_mass, [0, 0, 0.05], atol=1e-7)
    assert all(r.mac > 0.999 for r in result.residuals)
    with pytest.raises(HexvibInputError, match="no effect on the modes with mass_form='paper'"):
        update_inertia(measured, GEOMETRY, PODS, fit_centre_height=True)


def table3_measured(column):
    rows = list(csv.DictReader(line for line in TABLE3.read_text().splitlines()
                               if not line.startswith("#")))
    tests = []
    for number in range(1, 7):
        mine = [row for row in rows if int(row["configuration"]) == number]
        tests.append(MeasuredTest(
            f"configuration {number}",
            tuple(MeasuredMode(float(row[column]), None, TABLE3_LABELS[row["row"]])
                  for row in mine),
            Pose.from_mm_deg(0, 0, float(mine[0]["z [mm]"])), float(mine[0]["mass [kg]"])))
    return MeasuredModes(tuple(tests), str(TABLE3))


def test_table3_analytical_row_gives_back_the_default_inertia():
    # the default bare-platform inertia (0.67, 0.67, 0.96) kg m^2 was fitted by hand to these
    # rows and rounded to two digits: the fitter must find it to that rounding (1 %)
    result = update_inertia(table3_measured("analytical [Hz]"), GEOMETRY, PODS)
    assert result.names[:2] == ("tilt_inertia@40.6kg", "torsion_inertia@40.6kg")
    np.testing.assert_allclose(result.values[:2], PAPER_PLATFORM_INERTIA[1:], rtol=0.01)
    # documented in docs/hexvib_updating.md (regression net: 4 significant digits)
    np.testing.assert_allclose(result.values, [0.6751, 0.9648, 1.601, 1.2376], rtol=5e-4)
    np.testing.assert_allclose(result.std, [0.0084, 0.0167, 0.0200, 0.0214], rtol=0.02)
    # all 36 entries within the tolerances of docs/hexvib_table3.md (tilt rows 4 %)
    assert max(abs(r.relative) for r in result.residuals) < 0.04


def test_table3_fem_row_gives_the_documented_inertia():
    result = update_inertia(table3_measured("fem [Hz]"), GEOMETRY, PODS)
    np.testing.assert_allclose(result.values, [0.8154, 0.9229, 1.7044, 1.3594], rtol=5e-4)
    np.testing.assert_allclose(result.std, [0.0355, 0.0554, 0.0738, 0.0816], rtol=0.02)
    # the FEM's torsion row is met to 1.4 %; its lateral and vertical rows, which no inertia
    # changes, differ by up to 10 %: the residual scale (5 %) says so, and widens the std
    torsion = [r for r in result.residuals if r.label == "torsion_z"]
    assert max(abs(r.relative) for r in torsion) < 0.014
    assert result.residual_scale == pytest.approx(0.052, abs=0.001)


def test_measured_modes_that_cannot_be_matched_are_named():
    base = measured_from(HEIGHTS[:1], how="label")
    modes = list(base.tests[0].modes)
    modes[1] = MeasuredMode(modes[1].f_n, None, "torsion_z")  # two torsion modes measured
    bad = MeasuredModes((MeasuredTest("pose 1", tuple(modes), HEIGHTS[0], 40.6),), "m.json")
    with pytest.raises(ModeMatchError, match=r"m\.json: test 'pose 1': measured mode \d "
                                             r"\([\d.]+ Hz, torsion_z\) matches no model mode"):
        update_inertia(bad, GEOMETRY, PODS)
    # a shape that is no model mode: MAC below MAC_MIN with every mode
    shaped = measured_from(HEIGHTS[:1], how="mac")
    modes = list(shaped.tests[0].modes)
    modes[2] = MeasuredMode(modes[2].f_n, None, None, np.ones(6))
    bad = MeasuredModes((MeasuredTest("pose 1", tuple(modes), HEIGHTS[0], 40.6),), "m.json")
    with pytest.raises(ModeMatchError,
                       match=rf"measured mode 3 .* MAC 0\.\d\d .* below {MAC_MIN}"):
        update_inertia(bad, GEOMETRY, PODS)
    seven = MeasuredModes((MeasuredTest("pose 1", (*base.tests[0].modes, modes[0]),
                                        HEIGHTS[0], 40.6),), "m.json")
    with pytest.raises(ModeMatchError, match="7 measured modes; the platform model has 6"):
        update_inertia(seven, GEOMETRY, PODS)
    mixed = list(base.tests[0].modes)
    mixed[4] = MeasuredMode(mixed[4].f_n)
    bad = MeasuredModes((MeasuredTest("pose 1", tuple(mixed), HEIGHTS[0], 40.6),), "m.json")
    with pytest.raises(ModeMatchError, match=r"mode\(s\) \[5\] have neither a shape nor a label"):
        update_inertia(bad, GEOMETRY, PODS)


def test_non_convergence_reports_the_last_iterate():
    with pytest.raises(UpdateConvergenceError,
                       match=r"did not converge in 1 evaluations.*last iterate: "
                             r"tilt_inertia@40.6kg = 0.67") as info:
        update_inertia(measured_from(HEIGHTS, how="label"), GEOMETRY, PODS, max_evaluations=1)
    assert info.value.last == {"tilt_inertia@40.6kg": pytest.approx(0.67),
                               "torsion_inertia@40.6kg": pytest.approx(0.96)}


def test_undetermined_and_inconsistent_inputs_are_refused():
    lateral = measured_from(HEIGHTS, how="label")
    only = MeasuredModes(tuple(MeasuredTest(t.name, tuple(m for m in t.modes
                                                           if m.label in ("x", "y", "z")),
                                            t.pose, t.mass) for t in lateral.tests), "m.json")
    # the torsion mode is decoupled at centred level poses: nothing measured depends on J_zz
    with pytest.raises(HexvibInputError, match="torsion_inertia@40.6kg not determined"):
        update_inertia(only, GEOMETRY, PODS)
    partial = list(measured_from(HEIGHTS[:1], how="label", noise=0.001,
                                 rng=np.random.default_rng(1)).tests[0].modes)
    partial[3] = MeasuredMode(partial[3].f_n, None, partial[3].label)
    bad = MeasuredModes((MeasuredTest("pose 1", tuple(partial), HEIGHTS[0], 40.6),), "m.json")
    with pytest.raises(HexvibInputError, match="test 'pose 1' mode 4 has no f_n_std"):
        update_inertia(bad, GEOMETRY, PODS)
    posed = MeasuredModes((MeasuredTest("t", lateral.tests[0].modes),), "m.json")
    with pytest.raises(HexvibInputError, match="test 't' gives no pose"):
        update_inertia(posed, GEOMETRY, PODS)


# -- files and the command line ------------------------------------------------------------
def _run(capsys, *argv):
    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_modes_json_round_trip_through_update_and_inertia_file(capsys, tmp_path):
    modes_json = tmp_path / "modes.json"
    code, out, _ = _run(capsys, "modes", "--pose", 0, 0, 820, 0, 0, 0, "--mass", 40.6,
                        "--inertia", 0.8, 0.8, 1.1, "--json")
    assert code == 0
    modes_json.write_text(out)
    fitted = tmp_path / "inertia.json"
    code, out, err = _run(capsys, "update", "--measured", modes_json, "--output", fitted,
                          "--json")
    assert code == 0, err
    report = json.loads(out)
    assert report["parameters"]["tilt_inertia@40.6kg"]["value"] == pytest.approx(0.8, rel=1e-8)
    assert report["matching"] == {"modes.json": "mac"}
    assert report["units"]["f_model"] == "Hz"
    (body,) = read_inertia_file(fitted)
    np.testing.assert_allclose(body.about_origin(), np.diag([0.8, 0.8, 1.1]), rtol=1e-8)
    # the other commands take the file; its modes are the measured ones
    code, out, _ = _run(capsys, "modes", "--pose", 0, 0, 820, 0, 0, 0, "--mass", 40.6,
                        "--inertia-file", fitted, "--json")
    assert code == 0
    expected = true_modes(Pose.from_mm_deg(0, 0, 820)).f_n
    np.testing.assert_allclose(json.loads(out)["natural_frequencies"], expected, rtol=1e-9)
    code, out, _ = _run(capsys, "sweep", "--z", 800, 840, 2, "--mass", 40.6, "--inertia-file",
                        fitted, "--json")
    assert code == 0
    # text output, and the update never writes over its input
    code, out, _ = _run(capsys, "update", "--measured", modes_json)
    assert code == 0
    assert "tilt_inertia@40.6kg" in out and "+-" in out
    code, _, err = _run(capsys, "update", "--measured", modes_json, "--output", modes_json)
    assert code == 2
    assert err.startswith("hexvib: error:") and err.count("\n") == 1


def test_modalid_fit_json_is_accepted(tmp_path):
    modes = true_modes(Pose.from_mm_deg(0, 0, 930))
    outputs = ["u_x", "u_y", "u_z", "theta_x", "theta_y", "theta_z", "acc_base"]
    payload = {
        "method": "plscf", "band": [50.0, 1000.0], "outputs": outputs, "inputs": ["force"],
        "modes": [{"f_n": float(modes.f_n[r]), "zeta": 0.002, "f_n_std": 0.01 * r + 0.05,
                   "zeta_std": None,
                   "shape_real": [*modes.mode_shapes[:, r].tolist(), 0.3],
                   "shape_imag": [0.0] * 7} for r in range(6)],
        "units": {"f_n": "Hz", "zeta": "1", "shape_real": "1"},
    }
    path = tmp_path / "fit.json"
    path.write_text(json.dumps(payload))
    measured = read_measured_modes(path)
    assert measured.notes == ("shapes of outputs acc_base not used: their names are no platform "
                              f"DOF ({', '.join(DOFS)})",)
    result = update_inertia(measured, GEOMETRY, PODS, pose=Pose.from_mm_deg(0, 0, 930),
                            mass=40.6)
    assert result.weighting == "f_n_std"
    assert result.matching == {"fit.json": "mac"}
    np.testing.assert_allclose(result.values, [0.8, 1.1], rtol=1e-8)
    assert result.notes[0].startswith("shapes of outputs acc_base")


@pytest.mark.parametrize(
    ("content", "match"),
    [
        ("{not json", "not a valid measured-modes file"),
        ('{"modes": []}', "'modes' must be a non-empty list"),
        ('{"modes": [{"zeta": 0.01}]}', r"mode 1 lacks 'f_n' \[Hz\]"),
        ('{"modes": [{"f_n": -3}]}', "mode 1: f_n must be > 0 Hz, got -3"),
        ('{"modes": [{"f_n": 100, "label": "sway"}]}', "mode 1: label 'sway' is not one of"),
        ('{"modes": [{"f_n": 100, "f_n_std": 0}]}', "f_n_std must be > 0 Hz"),
        ('{"modes": [{"f_n": 0.1}], "units": {"f_n": "kHz"}}', "units\\['f_n'\\] must be 'Hz'"),
        ('{"tests": [{"name": "c3", "pose": [0, 0, 820], "modes": [{"f_n": 1}]}]}',
         "test 'c3': pose must be"),
        ('{"modes": [{"f_n": 100, "shape": {"u_w": 1}}]}', "shape key 'u_w' is not a DOF"),
        ('{"modes": [{"f_n": 100, "shape": {"u_x": 0}}]}', "the shape is zero"),
    ],
)
def test_bad_measured_files_name_file_and_value(tmp_path, content, match):
    path = tmp_path / "bad.json"
    path.write_text(content)
    with pytest.raises(InputFileError, match=match) as info:
        read_measured_modes(path)
    assert str(path) in str(info.value)


def test_cli_errors_are_one_line(capsys, tmp_path):
    measured = tmp_path / "m.json"
    measured.write_text(json.dumps({"modes": [{"f_n": 150.0, "label": "x"},
                                              {"f_n": 230.0, "label": "torsion_z"},
                                              {"f_n": 640.0, "label": "tilt_x"}]}))
    code, out, err = _run(capsys, "update", "--measured", measured)
    assert (code, out) == (2, "")
    assert err == (f"hexvib: error: {measured}: test 'm.json' gives no pose; give it in the "
                   "file or as --pose / --mass\n")
    args = ["update", "--measured", measured, "--pose", 0, 0, 820, 0, 0, 0, "--mass", 40.6]
    code, out, err = _run(capsys, *args, "--max-evaluations", 1)
    assert (code, out) == (1, "")
    assert err.startswith(f"hexvib: error: {measured}: the update did not converge")
    assert "last iterate: tilt_inertia@40.6kg = 0.67" in err and err.count("\n") == 1
    code, out, err = _run(capsys, *args)
    assert code == 0
    bad_label = tmp_path / "two.json"
    bad_label.write_text(json.dumps({"modes": [{"f_n": 150.0, "label": "x"},
                                               {"f_n": 160.0, "label": "x"},
                                               {"f_n": 170.0, "label": "x"}]}))
    code, out, err = _run(capsys, "update", "--measured", bad_label, *args[3:])
    assert (code, out) == (2, "")
    assert re.search(r"measured mode \d \(1[5-7]0 Hz, x\) matches no model mode", err)
    assert err.count("\n") == 1
    code, _, err = _run(capsys, "modes", "--pose", 0, 0, 820, 0, 0, 0, "--mass", 40.6,
                        "--inertia-file", tmp_path / "none.json")
    assert code == 2 and "cannot read inertia file" in err


def test_inertia_file_round_trip_and_errors(tmp_path):
    bodies = (PlatformInertia.paper_default(40.6), PlatformInertia.paper_default(90.6))
    path = write_inertia_file(tmp_path / "i.json", bodies)
    again = read_inertia_file(path)
    for a, b in zip(again, bodies, strict=True):
        np.testing.assert_allclose(a.inertia, b.inertia, rtol=1e-15)
        np.testing.assert_allclose(a.centre_of_mass, b.centre_of_mass, rtol=1e-15)
        assert a.mass == b.mass
    data = json.loads(path.read_text())
    for change, match in [
        (lambda d: d.pop("units"), "missing 'units'"),
        (lambda d: d["units"].update(mass="g"), r"units\['mass'\] must be 'kg', got 'g'"),
        (lambda d: d["bodies"][1].pop("inertia"), "body 2: missing key 'inertia'"),
        (lambda d: d["bodies"][0].update(mass=-1), "body 1: mass must be a positive"),
        (lambda d: d["bodies"][1].update(mass=40.6), "two bodies have the mass 40.6 kg"),
    ]:
        broken = json.loads(json.dumps(data))
        change(broken)
        (tmp_path / "b.json").write_text(json.dumps(broken))
        with pytest.raises(InputFileError, match=match):
            read_inertia_file(tmp_path / "b.json")


def test_table3_as_a_native_file_through_the_command_line(capsys, tmp_path):
    measured = table3_measured("analytical [Hz]")
    payload = {"tests": [
        {"name": test.name, "pose": test.pose.to_mm_deg().round(9).tolist(), "mass": test.mass,
         "modes": [{"f_n": m.f_n, "label": m.label} for m in test.modes]}
        for test in measured.tests], "units": {"f_n": "Hz", "pose": "mm, deg", "mass": "kg"}}
    path = tmp_path / "table3_analytical.json"
    path.write_text(json.dumps(payload))
    out_file = tmp_path / "inertia_table3.json"
    code, out, err = _run(capsys, "update", "--measured", path, "--output", out_file, "--json")
    assert code == 0, err
    fitted = json.loads(out)["parameters"]
    np.testing.assert_allclose([fitted[n]["value"] for n in ("tilt_inertia@40.6kg",
                                                             "torsion_inertia@90.6kg")],
                               [0.6751, 1.2376], rtol=5e-4)
    assert [b.mass for b in read_inertia_file(out_file)] == [40.6, 90.6]
    code, out, _ = _run(capsys, "sweep", "--mass", 40.6, 90.6, "--inertia-file", out_file,
                        "--json")
    assert code == 0
