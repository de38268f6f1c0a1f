"""modalid command-line arguments: every bad value one line on stderr and exit 2; help that
shows defaults and units; every numeric option a checked type."""

import argparse
import errno
import os
import subprocess
import sys
from pathlib import Path

import pytest
from modalid_datasets import dataset_path

from modalid import cli

CLOSED = str(dataset_path("pod_campaign") / "pod_closed.uff")
MANIFEST = str(dataset_path("pod_campaign") / "manifest.toml")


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
    assert lines[0].startswith("modalid: error:"), err
    assert match in lines[0], err
    assert "Traceback" not in err


FRF = ["frf", CLOSED, "-o", "never.uff"]


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        (["--nperseg", "0"], "--nperseg: must be an integer >= 2, got '0'"),
        (["--nperseg", "1"], "--nperseg: must be an integer >= 2"),
        (["--nperseg", "-256"], "got '-256'"),
        (["--nperseg", "8192.5"], "--nperseg: must be an integer, got '8192.5'"),
        (["--df", "0"], "--df: must be a finite number > 0 [Hz], got '0'"),
        (["--df", "-2"], "--df: must be a finite number > 0 [Hz]"),
        (["--df", "nan"], "got 'nan'"),
        (["--df", "inf"], "got 'inf'"),
        (["--df", "two"], "--df: must be a number, got 'two'"),
        (["--df", "1e9"], "--df 1e+09 Hz"),
        (["--overlap", "1.0"], "--overlap: must be a finite number >= 0 and < 1, got '1.0'"),
        (["--overlap", "1.5"], "got '1.5'"),
        (["--overlap", "-0.1"], "got '-0.1'"),
        (["--overlap", "nan"], "got 'nan'"),
        (["--averages", "0"], "--averages: must be an integer >= 1, got '0'"),
        (["--averages", "-3"], "got '-3'"),
        (["--estimator", "H7"], "--estimator: invalid choice: 'H7'"),
        (["--df", "2", "--nperseg", "8192"], "not allowed with argument"),
    ],
)
def test_frf_bad_arguments(tmp_path, monkeypatch, capsys, extra, match):
    monkeypatch.chdir(tmp_path)
    code, _, err = _run(capsys, FRF + extra)
    assert code == 2
    _one_error_line(err, match)
    assert not (tmp_path / "never.uff").exists()


@pytest.fixture(scope="module")
def frf_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("frf") / "closed.uff"
    assert cli.main(["frf", CLOSED, "-o", str(path), "--window", "rect",
                     "--nperseg", "8192"]) == 0
    return str(path)


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        (["--band", "500", "6400", "--method", "lscf", "--orders", "0", "0"],
         "--orders: must be an integer >= 1 and <= 400, got '0'"),
        (["--band", "500", "6400", "--method", "lscf", "--orders", "40", "2"],
         "--orders 40 2: need MIN <= MAX"),
        (["--band", "500", "6400", "--method", "lscf", "--orders", "-4", "10"], "got '-4'"),
        (["--band", "500", "6400", "--orders", "2", "100000"], "got '100000'"),
        (["--band", "2950", "2150"], "--band 2950 2150: need FMIN < FMAX"),
        (["--band", "2150", "2150"], "need FMIN < FMAX"),
        (["--band", "nan", "2950"], "--band: must be a finite number >= 0 [Hz], got 'nan'"),
        (["--band", "-5", "2950"], "got '-5'"),
        (["--band", "2150", "inf"], "got 'inf'"),
        (["--band", "2150", "2950", "--method", "fft"], "--method: invalid choice: 'fft'"),
    ],
)
def test_fit_bad_arguments(frf_file, capsys, extra, match):
    code, out, err = _run(capsys, ["fit", frf_file, *extra])
    assert code == 2
    assert out == ""
    _one_error_line(err, match)


@pytest.mark.parametrize("where", ["file", "under_file"])
def test_identify_refuses_a_file_where_a_folder_is_wanted(tmp_path, capsys, where):
    existing = tmp_path / "out"
    existing.write_text("my notes")
    target = existing if where == "file" else existing / "sub"
    code, _, err = _run(capsys, ["identify", MANIFEST, "-o", str(target)])
    assert code == 2
    _one_error_line(err, "a file, not a folder; refusing to replace it")
    assert existing.read_text() == "my notes"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # nothing moved aside


def test_identify_bad_test_entry_runs_the_others_and_exits_1(tmp_path, capsys):
    text = Path(MANIFEST).read_text(encoding="utf-8")
    text = text.replace('record = "pod_open.uff"', f'record = "{dataset_path("pod_campaign")}'
                        '/pod_open.uff"\noverlap = 1.5')
    for name in ("pod_closed.uff", "pod_semi_open.uff"):
        text = text.replace(f'"{name}"', f'"{dataset_path("pod_campaign") / name}"')
    manifest = tmp_path / "m.toml"
    manifest.write_text(text)
    code, out, err = _run(capsys, ["identify", str(manifest), "-o", str(tmp_path / "out"),
                                   "--no-report"])
    assert code == 1
    assert "FAILED" in out and "overlap must be a fraction in [0, 1)" in out
    assert (tmp_path / "out" / "pod_table.csv").exists()
    assert all(line.startswith("modalid: ") for line in err.strip().splitlines())


def test_manifest_errors_are_one_line(tmp_path, capsys):
    manifest = tmp_path / "m.toml"
    manifest.write_text("[[tests]]\nrecord = 'a.uff'\n")
    code, _, err = _run(capsys, ["identify", str(manifest), "-o", str(tmp_path / "out")])
    assert code == 2
    _one_error_line(err, "unknown top-level table(s) or key(s) tests")
    code, _, err = _run(capsys, ["identify", str(tmp_path), "-o", str(tmp_path / "out")])
    assert code == 2
    _one_error_line(err, "is a folder, not a manifest file")


@pytest.mark.parametrize(
    ("code", "reason"),
    [(errno.ENOSPC, "No space left on device"), (errno.EACCES, "Permission denied"),
     (errno.EISDIR, "Is a directory")],
)
def test_os_errors_are_one_line(tmp_path, capsys, monkeypatch, code, reason):
    target = tmp_path / "x.uff"

    def write_frf(frf, path, *, inputs=()):  # the disk fails while the FRF is written
        raise OSError(code, os.strerror(code), str(path))

    monkeypatch.setattr("modalid.io.write.write_frf", write_frf)
    exit_code, _, err = _run(capsys, ["frf", CLOSED, "-o", str(target), "--window", "rect",
                                      "--nperseg", "8192"])
    assert exit_code == 2
    _one_error_line(err, f"{target}: {reason}")


def test_warnings_carry_the_prefix(tmp_path, capsys, monkeypatch):
    import modalid.campaign as campaign

    def failing(spec):
        campaign.logger.warning("test %s failed: %s", spec.id, "because")
        import warnings
        warnings.warn("a warning\nover two lines", UserWarning, stacklevel=1)
        return campaign.TestResult(spec, error="because")

    monkeypatch.setattr(campaign, "run_test", failing)
    code, _, err = _run(capsys, ["identify", MANIFEST, "-o", str(tmp_path / "out"),
                                 "--no-report"])
    assert code == 1
    lines = err.strip().splitlines()
    assert "modalid: warning: test closed failed: because" in lines
    assert "modalid: warning: a warning over two lines" in lines
    assert all(line.startswith(("modalid: warning:", "modalid: error:")) for line in lines)


def _options(parser):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                for item in _options(sub):
                    yield (name, *item[1:])
        elif action.option_strings and action.dest not in ("help", "version"):
            yield (parser.prog, action)


def test_every_option_described_and_every_number_checked():
    for command, action in _options(cli._parser()):
        assert action.help, f"{command} {action.option_strings} has no help"
        assert action.type not in (int, float) or action.choices is not None, (
            f"{command} {action.option_strings}: a plain {action.type.__name__} accepts "
            "NaN / out-of-range values")


@pytest.mark.parametrize(
    ("argv", "shown"),
    [
        (["frf", "-h"], ["(default: H1)", "(default: hann)", "H2 = Gxx / Gxf", "[Hz]",
                         "force-exponential = impact"]),
        (["fit", "-h"], ["(default: 2 40)", "circle = Kennedy-Pancu", "halfpower =",
                         "peak =", "lscf =", "plscf =", "sdof =", "[Hz]"]),
        (["identify", "-h"], ["--no-report"]),
    ],
)
def test_help_teaches(capsys, argv, shown):
    code, out, _ = _run(capsys, argv)
    assert code == 0
    flat = " ".join(out.split())
    for text in shown:
        assert text in flat, text


def test_no_traceback_from_a_real_process(tmp_path):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    child = subprocess.run([sys.executable, "-m", "modalid.cli", "frf", CLOSED, "-o",
                            str(tmp_path / "x.uff"), "--df", "nan"], env=env,
                           capture_output=True, text=True, check=False)
    assert child.returncode == 2
    assert child.stderr.count("\n") == 1 and "Traceback" not in child.stderr
