"""hexvib command-line arguments: every bad value one line on stderr and exit 2, sizes that
cannot fit refused before they are allocated, one mass rule for every command, help that
shows defaults and units, and --version."""

import argparse
import csv
import errno
import json
import os
import subprocess
import sys

import pytest
from modalid_datasets import dataset_path

from hexvib import __version__, cli
from modalid import _cliargs

POSE = ["--pose", "0", "0", "930", "0", "0", "0", "--mass", "40.6"]
HARMONIC = ["harmonic", *POSE, "--force", "1", "0", "0", "--fmin", "10", "--fmax", "100"]
MILLING = ["milling", "--operation", "roughing", "--direction", "up"]


def _run(capsys, argv):
    try:
        code = cli.main(argv)
    except SystemExit as stop:  # argparse errors and --help / --version
        code = stop.code
    out, err = capsys.readouterr()
    return code, out, err


def _one_error_line(err, match):
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("hexvib: error:"), err
    assert match in lines[0], err
    assert "Traceback" not in err


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["modes", *POSE, "--inertia", "0", "0", "0"],
         "--inertia: must be a finite number > 0 [kg m^2], got '0'"),
        (["modes", *POSE, "--inertia", "1", "1", "nan"], "got 'nan'"),
        (["modes", *POSE, "--inertia", "1", "1", "5"], "triangle inequality"),
        (["modes", *POSE[:-1], "-3"], "--mass: must be a finite number > 0 [kg]"),
        (["modes", *POSE[:-1], "inf"], "got 'inf'"),
        (["modes", *POSE[:-1], "1e6"], "--mass 1e+06 kg is outside the geometry's payload "
                                        "range 40.6-90.6 kg"),
        (["modes", "--pose", "0", "0", "nan", "0", "0", "0", "--mass", "40.6"],
         "--pose: must be a finite number, got 'nan'"),
        ([*HARMONIC[:-2], "--fmax", "inf"], "--fmax: must be a finite number > 0 [Hz]"),
        ([*HARMONIC[:-4], "--fmin", "-1", "--fmax", "100"], "--fmin: must be a finite number "
                                                            ">= 0 [Hz], got '-1'"),
        ([*HARMONIC[:-4], "--fmin", "100", "--fmax", "50"], "need 0 <= --fmin < --fmax"),
        ([*HARMONIC, "--n", "1"], "--n: must be an integer >= 2, got '1'"),
        ([*HARMONIC, "--n", "2000000000"], "2e+09 frequency lines (--n) need about"),
        (["harmonic", *POSE, "--force", "nan", "0", "0", "--fmin", "10", "--fmax", "100"],
         "--force: must be a finite number [N], got 'nan'"),
        ([*HARMONIC, "--moment", "0", "inf", "0"], "--moment: must be a finite number [N m]"),
        ([*HARMONIC, "--point", "1e300", "0", "0"],
         "--point: must be a finite number >= -10000 and <= 10000 [mm], got '1e300'"),
        (["sweep", "--x", "0", "10", "2.5"], "a range needs a whole number of points"),
        (["sweep", "--x", "0", "10", "nan"], "--x: must be a finite number, got 'nan'"),
        (["sweep", "--x", "0", "1", "1e5", "--y", "0", "1", "1e5"],
         "2e+10 grid points (--x ... --rz, --mass, --pods) need about"),
        (["sweep", "--mass", "40.6", "1e6"], "--mass 1e+06 kg is outside"),
        (["sweep", "--mass", "0"], "--mass: must be a finite number > 0 [kg]"),
        ([*MILLING, "--config", "6", "--rpm", "200", "20000", "1e-9"],
         "1.98e+13 spindle speeds (--rpm 200 20000 1e-09) need about"),
        ([*MILLING, "--config", "6", "--rpm", "200", "20000", "0"],
         "--rpm: must be a finite number > 0 [rpm], got '0'"),
        ([*MILLING, "--config", "6", "--rpm", "2000", "200", "10"], "empty, need FROM <= TO"),
        ([*MILLING, "--config", "7"], "--config must be 1..6 (Table 2), got 7"),
        ([*MILLING, "--config", "1.5"], "--config: must be an integer, got '1.5'"),
        ([*MILLING, "--config", "6", "--mass", "50"], "--mass goes with --pose"),
        ([*MILLING, "--pose", "0", "0", "930", "0", "0", "0", "--mass", "1e6"],
         "--mass 1e+06 kg is outside the geometry's payload range 40.6-90.6 kg"),
        ([*MILLING, "--pose", "0", "0", "930", "0", "0", "0"], "--pose needs --mass"),
        ([*MILLING, "--config", "6", "--tool-point", "0", "0", "1e300"], "--tool-point: must be"),
        (["map", "--limit", "0"], "--limit: must be a finite number > 0 [m], got '0'"),
        (["map", "--rotation-limit", "nan"], "--rotation-limit: must be a finite number > 0"),
        (["map", "--config", "0", "3", "9"], "--config must be 1..6 (Table 2), got 0 9"),
        (["map", "--operations", "roughing-sideways"], "--operations: invalid choice"),
        (["map", "--masses", "50"], "--masses needs --heights"),
        (["map", "--heights", "930", "--masses", "500"], "--mass 500 kg is outside"),
        (["map", "--heights", "inf"], "--heights: must be a finite number"),
        (["map", "--config", "9", "--heights", "930"], "--config picks Table 2 configurations, "
                                                      "--heights defines others instead"),
        (["map", "--config", "6", "--heights", "930", "--masses", "40.6"], "give one or the "
                                                                           "other"),
    ],
)
def test_bad_arguments_are_one_line_and_exit_2(tmp_path, monkeypatch, capsys, argv, match):
    monkeypatch.chdir(tmp_path)
    code, out, err = _run(capsys, argv)
    assert code == 2
    assert out == ""
    _one_error_line(err, match)


def test_memory_limit_names_size_and_limit(capsys, monkeypatch):
    monkeypatch.setattr(_cliargs, "memory_limit", lambda: 1_000_000)  # 1 MB
    code, _, err = _run(capsys, [*HARMONIC, "--n", "1000"])
    assert code == 2
    _one_error_line(err, "1000 frequency lines (--n) need about 4.1 MB of memory; the limit is "
                         "1 MB")
    assert "at most 244" in err


def test_memory_limit_respects_the_address_space_limit(capsys, monkeypatch):
    import resource

    cap = 1 << 30  # ulimit -v of 1 GiB: a 7.45 GiB axis must be refused, not a MemoryError
    monkeypatch.setattr(resource, "getrlimit", lambda which: (cap, resource.RLIM_INFINITY))
    assert _cliargs.memory_limit() <= cap // 2
    code, _, err = _run(capsys, ["sweep", "--z", "710", "930", "1e9", "--mass", "40.6"])
    assert code == 2
    _one_error_line(err, "1e+09 points of one sweep axis need about 8 GB of memory; the limit "
                         "is 537 MB")


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda text: "colour = 'red'\n" + text, "unknown top-level key(s) colour (known: name, "
                                                "[base], [platform], [limits])"),
        (lambda text: text.replace("stroke_z_mm", "# stroke_z_mm"), "missing key 'stroke_z_mm'"),
        (lambda text: text.replace("payload_mass_kg", "payload_mass"),
         "missing key 'payload_mass_kg'"),
        (lambda text: text.replace("payload_mass_kg = [40.6", "payload_mass_kg = [0"),
         "payload_mass_kg: the moving mass (platform plus payload) must be > 0 kg, got 0"),
    ],
)
def test_geometry_file_unknown_or_missing_key_is_one_line(tmp_path, capsys, edit, match):
    from hexvib.geometry import PAPER_GEOMETRY_FILE

    path = tmp_path / "g.toml"
    path.write_text(edit(PAPER_GEOMETRY_FILE.read_text()))
    code, _, err = _run(capsys, ["modes", *POSE, "--geometry", str(path)])
    assert code == 2
    _one_error_line(err, match)
    assert str(path) in err


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["run", "MANIFEST", "--output", "afile"], "run: argument --output"),
        (["map", "--output", "afile"], "map: argument --output"),
        (["run", "MANIFEST", "--output", "afile/sub"], "lies under afile"),
    ],
)
def test_a_file_where_a_folder_is_wanted(tmp_path, monkeypatch, capsys, argv, option):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("keep")
    code, _, err = _run(capsys, argv)
    assert code == 2
    _one_error_line(err, option)
    assert (tmp_path / "afile").read_text() == "keep"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_os_errors_are_one_line(tmp_path, capsys, monkeypatch):
    target = tmp_path / "h.csv"

    def full_disk(path, text, *, inputs=()):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    monkeypatch.setattr(cli, "atomic_write_text", full_disk)
    code, _, err = _run(capsys, [*HARMONIC, "--n", "11", "--output", str(target)])
    assert code == 2
    _one_error_line(err, f"{target}: No space left on device")


def test_a_folder_as_pod_table_is_one_line(tmp_path, capsys):
    code, _, err = _run(capsys, ["modes", *POSE, "--pods", str(tmp_path)])
    assert code == 2
    _one_error_line(err, str(tmp_path))


def test_version(capsys):
    code, out, _ = _run(capsys, ["--version"])
    assert code == 0
    assert out.strip() == f"hexvib {__version__}"


def _options(parser):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                yield from _options(sub)
        elif action.option_strings and action.dest not in ("help", "version"):
            yield parser.prog, action


def test_every_option_described_and_every_number_checked():
    seen = 0
    for command, action in _options(cli.build_parser()):
        seen += 1
        assert action.help, f"{command} {action.option_strings} has no help"
        assert action.type not in (int, float) or action.choices is not None, (
            f"{command} {action.option_strings}: a plain {action.type.__name__} accepts "
            "NaN / out-of-range values")
    assert seen > 50  # every subcommand's options were visited


@pytest.mark.parametrize(
    ("argv", "shown"),
    [
        (["milling", "-h"], ["1 = Z 710 mm, 40.6 kg (bottommost)",
                             "6 = Z 930 mm, 90.6 kg (upmost)", "(default: 200 20000 1)",
                             "[rpm]", "roughing = axial depth a 4 mm"]),
        (["map", "-h"], ["(default: 1e-05)", "[m]", "3 = Z 820 mm, 40.6 kg (middle)"]),
        (["harmonic", "-h"], ["(default: 2001)", "(default: 0 0 0)", "[N m]", "[mm]"]),
        (["sweep", "-h"], ["pod_table [index]", "[deg]"]),
        (["modes", "-h"], ["('paper', default)", "[kg m^2]", "(default)"]),
        (["run", "-h"], ["(default: reports)"]),
        (["-h"], ["Exit codes: 0 success, 1", "mm and degrees"]),
    ],
)
def test_help_teaches(capsys, argv, shown):
    code, out, _ = _run(capsys, argv)
    assert code == 0
    flat = " ".join(out.split())
    for text in shown:
        assert text in flat, text


def test_sweep_csv_names_the_pod_table_column(tmp_path, capsys):
    pods = tmp_path / "pods.csv"
    pods.write_text("pod_length [m],k_t [N/mm],c_t [N s/m]\n0.7,4e5,800\n1.0,4e5,800\n")
    target = tmp_path / "s.csv"
    code, _, err = _run(capsys, ["sweep", "--z", "820", "820", "1", "--mass", "40.6",
                                 "--pods", str(dataset_path("paper_table1.csv")),
                                 str(pods), "--output", str(target)])
    assert code == 0, err
    text = target.read_text()
    assert "pod_table = index of the --pods table" in text.splitlines()[0]
    rows = list(csv.DictReader(line for line in text.splitlines() if not line.startswith("#")))
    assert [row["pod_table [index]"] for row in rows] == ["0", "1"]
    # the constant 4e8 N/m table is stiffer than Table 1 (2.5e8 N/m at most): higher f_1
    assert float(rows[1]["f_1 [Hz]"]) > float(rows[0]["f_1 [Hz]"])


def test_no_traceback_from_a_real_process():
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    child = subprocess.run([sys.executable, "-m", "hexvib.cli", *HARMONIC, "--n",
                            "2000000000"], env=env, capture_output=True, text=True, check=False)
    assert child.returncode == 2
    assert child.stderr.count("\n") == 1 and "Traceback" not in child.stderr


def test_sweep_with_default_axes_computes_the_mid_stroke_pose(capsys):
    # the default height is mid-stroke (820 mm for the paper's geometry), in mm like --z
    assert cli.main(["sweep", "--mass", "40.6", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["n_points"] == 1 and summary["n_valid"] == 1
