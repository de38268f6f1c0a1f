"""The pod length travels from the record through FRF files to modes.json."""

import json
from dataclasses import replace

import pytest

from modalid.cli import main
from modalid.estimate import estimate_frf
from modalid.io.csv import read_csv_frf, write_csv_frf
from modalid.io.uff import read_uff_frf, write_uff_frf, write_uff_record
from modalid.synth import ModalModel, periodic_random_record

LENGTH = 0.8125  # [m]; binary fraction, so any decimal round trip is visible


@pytest.fixture(scope="module")
def record():
    pod = ModalModel.from_stiffness(f_n=[2500.0], zeta=[0.03], k=[2.0e8])
    return periodic_random_record(pod, fs=16384.0, n_periods=2, period_samples=8192,
                                  band=(0.0, 6400.0), force_rms=0.2, pod_length=LENGTH,
                                  input_names=("force",), output_names=("acc",), rng=3)


def test_estimated_frf_keeps_the_records_pod_length(record):
    frf = estimate_frf(record, window="rect", nperseg=8192)
    assert frf.pod_length == LENGTH
    assert frf.band(2000.0, 3000.0).pod_length == LENGTH  # derived FRFs keep it
    assert frf.to("receptance").pod_length == LENGTH
    assert estimate_frf(replace(record, pod_length=None), window="rect",
                        nperseg=8192).pod_length is None
    with pytest.raises(ValueError, match="pod_length must be > 0"):
        replace(frf, pod_length=-1.0)


@pytest.mark.parametrize("binary", [False, True])
def test_uff_frf_round_trip(record, tmp_path, binary):
    frf = estimate_frf(record, window="rect", nperseg=8192)
    back = read_uff_frf(write_uff_frf(frf, tmp_path / "frf.uff", binary=binary))
    assert back.pod_length == LENGTH
    unknown = read_uff_frf(write_uff_frf(replace(frf, pod_length=None), tmp_path / "none.uff",
                                         binary=binary))
    assert unknown.pod_length is None


def test_csv_frf_round_trip(record, tmp_path):
    frf = estimate_frf(record, window="rect", nperseg=8192)
    path = write_csv_frf(frf, tmp_path / "frf.csv")
    assert "# pod_length: 0.8125 m\n" in path.read_text()
    assert read_csv_frf(path).pod_length == LENGTH
    text = path.read_text().replace("# pod_length: 0.8125 m", "# pod_length: 812.5 mm")
    (tmp_path / "mm.csv").write_text(text)
    assert read_csv_frf(tmp_path / "mm.csv").pod_length == pytest.approx(LENGTH, rel=1e-15)
    (tmp_path / "bad.csv").write_text(text.replace("812.5 mm", "812.5 Hz"))
    with pytest.raises(ValueError, match=r"bad\.csv \(line \d+\): pod_length: unknown unit .Hz."):
        read_csv_frf(tmp_path / "bad.csv")


def _modes(path):
    return json.loads(path.read_text())["modes"][0]


def test_frf_then_fit_writes_the_pod_length(record, tmp_path, capsys):
    rec = write_uff_record(record, tmp_path / "pod.uff", binary=True)
    for suffix in (".uff", ".csv"):
        frf_path = tmp_path / f"frf{suffix}"
        assert main(["frf", str(rec), "-o", str(frf_path), "--window", "rect",
                     "--nperseg", "8192"]) == 0
        out = tmp_path / f"modes{suffix}.json"
        assert main(["fit", str(frf_path), "--band", "2200", "2800", "-o", str(out)]) == 0
        assert _modes(out)["pod_length"] == LENGTH
        assert "pod length 812.50 mm (from frf" in capsys.readouterr().out
    # --pod-length [mm] overrides the file's; K_St does not depend on it (a label)
    out = tmp_path / "override.json"
    assert main(["fit", str(tmp_path / "frf.uff"), "--band", "2200", "2800",
                 "--pod-length", "900", "-o", str(out)]) == 0
    assert _modes(out)["pod_length"] == pytest.approx(0.9, rel=1e-15)
    assert _modes(out)["k_static"] == _modes(tmp_path / "modes.uff.json")["k_static"]
    assert "(from --pod-length)" in capsys.readouterr().out
    with pytest.raises(SystemExit) as stop:  # an argument error, as argparse exits
        main(["fit", str(tmp_path / "frf.uff"), "--band", "2200", "2800", "--pod-length", "-5"])
    assert stop.value.code == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "--pod-length: must be a finite number > 0 [mm], got '-5'" in line


def test_averaging_runs_at_different_pod_lengths_is_refused(record, tmp_path, capsys):
    a = write_uff_record(record, tmp_path / "a.uff", binary=True)
    b = write_uff_record(replace(record, pod_length=0.9), tmp_path / "b.uff", binary=True)
    assert main(["frf", str(a), str(b), "-o", str(tmp_path / "x.uff"), "--window", "rect",
                 "--nperseg", "8192"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "a.uff 812.50 mm, b.uff 900.00 mm" in line
    assert not (tmp_path / "x.uff").exists()
    assert main(["frf", str(a), str(a), "-o", str(tmp_path / "y.uff"), "--window", "rect",
                 "--nperseg", "8192"]) == 0
    assert read_uff_frf(tmp_path / "y.uff").pod_length == LENGTH

