"""``modalid frf`` on impact records and on faulty random records: what it prints and refuses."""

import re

import numpy as np
import pytest

from modalid.cli import main
from modalid.io.npy import write_npy_record
from modalid.io.read import read_frf
from modalid.records import Record
from modalid.synth import ModalModel, Noise, impact_record, random_record

MODEL = ModalModel.from_stiffness([200.0, 520.0], [0.02, 0.015], [1e6, 3e6])


def _write(tmp_path, name, record):
    return str(write_npy_record(record, tmp_path / name))


def _hits(tmp_path, n=4, **faults):
    record = impact_record(MODEL, fs=4096.0, n_impacts=n, rng=1, segment_samples=4096,
                           pretrigger=0.02, **faults)
    return _write(tmp_path, f"hits{n}.npy", record)


def _run(capsys, argv):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_impact_detected_hits_listed_faults_rejected(tmp_path, capsys):
    path = _hits(tmp_path, 6, double_hits=[(2, 0.004, 0.3)])
    code, out, err = _run(capsys, ["frf", path, "-o", str(tmp_path / "h.uff")])
    assert code == 0
    lines = out.splitlines()
    assert lines[0].startswith("impact test: the force channel 'force' is impulsive")
    assert "df 1.015 Hz" in out and "no exponential window" in out
    assert sum("accepted" in line for line in lines) == 5
    assert "hit 3: REJECTED" in out and "double hit" in out
    assert "5 hits, coherence >= 0.9 over" in lines[-1]
    assert "1 of 6 hits rejected" in err
    frf = read_frf(tmp_path / "h.uff")
    assert frf.n_averages == 5


def test_one_hit_says_coherence_is_undefined(tmp_path, capsys):
    code, out, _ = _run(capsys, ["frf", _hits(tmp_path, 1), "-o", str(tmp_path / "o.csv")])
    assert code == 0
    assert "coherence undefined (one average)" in out and "coherence >=" not in out


def test_force_exponential_window_means_an_impact_test(tmp_path, capsys):
    path = _hits(tmp_path, 3)
    code, out, _ = _run(capsys, ["frf", path, "-o", str(tmp_path / "x.uff"), "--window",
                                 "force-exponential", "--nperseg", "512"])
    assert code == 0
    assert out.startswith("impact test (--window force-exponential)")
    assert "exponential window added" in out and "3 hits" in out


def test_declared_random_warns_and_says_what_was_done(tmp_path, capsys):
    code, out, err = _run(capsys, ["frf", _hits(tmp_path), "-o", str(tmp_path / "w.uff"),
                                   "--no-impact"])
    assert code == 0 and "averages" in out
    assert "impulsive (a hammer?), but --no-impact: Welch segments were averaged" in err


@pytest.mark.parametrize(
    ("extra", "match"),
    [(["--impact", "--window", "hann"], "--window hann with --impact"),
     (["--band", "0", "800"], "every hit was rejected.*pulse too wide"),
     (["--trigger-level", "900"], "no hit above the trigger level 900 N"),
     (["--overlap", "0.5", "--impact"], "--overlap applies to Welch segments"),
     (["--band", "300", "100"], "need FMIN < FMAX")],
)
def test_impact_errors_are_one_line(tmp_path, capsys, extra, match):
    code, _, err = _run(capsys, ["frf", _hits(tmp_path), "-o", str(tmp_path / "e.uff"),
                                 *extra])
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and err.startswith("modalid: error:")
    assert re.search(match, err), err


def test_no_force_channel_is_one_line(tmp_path, capsys):
    record = random_record(MODEL, fs=2048.0, duration=2.0, rng=1)
    only = Record(samples=record.samples[1:], fs=record.fs, channels=record.channels[1:])
    code, _, err = _run(capsys, ["frf", _write(tmp_path, "noforce.npy", only), "-o",
                                 str(tmp_path / "x.uff")])
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "no force or moment channel (channels: acc1)" in err and "--force" in err


def test_clipped_random_response_warns(tmp_path, capsys):
    record = random_record(MODEL, fs=2048.0, duration=4.0, rng=1,
                           response_noise=Noise(snr_db=40))
    samples = np.array(record.samples)
    limit = 0.5 * np.max(np.abs(samples[1]))
    samples[1] = np.clip(samples[1], -limit, limit)
    clipped = Record(samples=samples, fs=record.fs, channels=record.channels)
    code, _, err = _run(capsys, ["frf", _write(tmp_path, "clip.npy", clipped), "-o",
                                 str(tmp_path / "c.uff")])
    assert code == 0
    assert "clip.npy: channel 'acc1' looks clipped" in err


def test_offset_left_by_keep_baseline_warns(tmp_path, capsys):
    path = _hits(tmp_path, 3, force_offset=20.0)
    code, _, err = _run(capsys, ["frf", path, "-o", str(tmp_path / "k.uff"),
                                 "--keep-baseline"])
    assert code == 0
    assert "channel 'force' has an offset" in err and "--keep-baseline" in err


def test_a_hammer_force_at_rest_is_not_clipping(tmp_path, capsys):
    code, _, err = _run(capsys, ["frf", _hits(tmp_path, 3), "-o", str(tmp_path / "r.uff")])
    assert code == 0 and "clipped" not in err
