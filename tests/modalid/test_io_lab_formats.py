"""Readers of lab files: ASCII exports, complex text, MATLAB, hits arrays; round trips and
every bad input named."""

import json

import numpy as np
import pytest
import scipy.io

from modalid.cli import main
from modalid.errors import InputFileError, UnitError
from modalid.frf import FRF, FRFQuantity
from modalid.io.ascii_frf import read_ascii_frf, write_ascii_frf
from modalid.io.complex_text import read_complex_text, write_complex_text
from modalid.io.hits import read_hits, write_npy_hits
from modalid.io.matlab import mat_contents, read_mat_frf, read_mat_hits, read_mat_record
from modalid.io.read import read_frf, read_records
from modalid.records import Channel, Record
from modalid.synth import ModalModel, impact_record
from modalid.units import STANDARD_GRAVITY, Quantity

MODEL = ModalModel.from_stiffness([200.0, 520.0], [0.02, 0.015], [1e6, 3e6])


@pytest.fixture
def frf():
    freq = np.arange(0.0, 800.0, 0.5)
    values = MODEL.receptance(freq) * (2j * np.pi * freq) ** 2
    coherence = np.linspace(0.5, 1.0, freq.size)[np.newaxis]
    return FRF(freq=freq, values=values, quantity=FRFQuantity.ACCELERANCE,
               outputs=(Channel("acc3", Quantity.ACCELERATION, node=3, direction="-Y"),),
               inputs=(Channel("hammer", Quantity.FORCE, node=1, direction="+Z"),),
               coherence=coherence)


@pytest.mark.parametrize("style", ["signalcalc", "tab"])
def test_ascii_export_round_trip(tmp_path, frf, style):
    path = write_ascii_frf(frf, tmp_path / f"{style}.txt", style=style)
    back = read_ascii_frf(path)
    np.testing.assert_array_equal(back.freq, frf.freq)
    np.testing.assert_array_equal(back.values, frf.values)  # repr keeps every digit
    np.testing.assert_array_equal(back.coherence, frf.coherence)
    assert back.quantity is FRFQuantity.ACCELERANCE
    encoding = {"signalcalc": "latin-1", "tab": "utf-8"}[style]
    assert back.source.settings["encoding"] == encoding
    if style == "signalcalc":  # the Ref Chan:Resp Chan line carries the DOFs
        assert (back.inputs[0].node, back.inputs[0].direction) == (1, "+Z")
        assert (back.outputs[0].node, back.outputs[0].direction) == (3, "-Y")


def test_a_latin1_export_renamed_csv_is_read(tmp_path, frf):
    text = write_ascii_frf(frf, tmp_path / "a.txt").read_bytes()
    assert "m/s²".encode("latin-1") in text
    renamed = tmp_path / "export.csv"
    renamed.write_bytes(text)
    assert read_frf(renamed).values.shape == (1, 1, frf.freq.size)


def _export(tmp_path, body, name="e.txt", header="Units: g/N\nfreq\tmag [dB]\tphase [deg]\n"):
    path = tmp_path / name
    path.write_text(header + body, encoding="utf-8")
    return path


def test_db_and_phase_columns_and_unit_override(tmp_path):
    path = _export(tmp_path, "10\t20\t90\n20\t0\t-180\n")
    frf = read_ascii_frf(path)
    np.testing.assert_allclose(frf.values[0, 0], [10j * STANDARD_GRAVITY,
                                                  -1 * STANDARD_GRAVITY], atol=1e-12)
    assert read_ascii_frf(path, unit="m/s^2/N").values[0, 0, 1] == pytest.approx(-1.0)


@pytest.mark.parametrize(("body", "header", "match"), [
    ("1\t2\t3\n2\t3\n", None, "line 4.*2 fields where the table has 3 .*cut short"),
    ("1\t2\t3\n2,3,4\n", None, "line 4.*mixed delimiters: this row uses ','"),
    ("1\t2\t3\n2\tx\t4\n", None, "no table|not a number"),
    ("1\t2\t3\n1\t3\t4\n", None, "line 4.*strictly increasing"),
    ("", None, "no table of numbers"),
    ("1\t2\t0.5\n", "Units: g/N\nfreq\tmag\tphase\n", "phase column does not say deg or rad"),
    ("1\t2\t3\n", "freq\tre\tim\n", "no unit"),
    ("1\t2\t3\n", "Units: furlong/N\nfreq\tre\tim\n", "furlong"),
    ("1\t2\t3\n", "Units: g/N\nfreq\tre\tfoo\n", "column 'foo'"),
])
def test_bad_exports_are_named(tmp_path, body, header, match):
    path = _export(tmp_path, body, header=header or "Units: g/N\nfreq\tre\tim\n")
    with pytest.raises((InputFileError, UnitError), match=match):
        read_ascii_frf(path)


def test_complex_text_round_trip_and_axis_from_arguments(tmp_path, frf):
    one = FRF(freq=frf.freq, values=frf.values, quantity=frf.quantity, outputs=frf.outputs,
              inputs=frf.inputs)
    path = write_complex_text(one, tmp_path / "h.txt")
    back = read_frf(path)
    np.testing.assert_array_equal(back.values, one.values)
    np.testing.assert_array_equal(back.freq, one.freq)
    assert back.outputs[0].node == 3 and back.inputs[0].direction == "+Z"
    bare = tmp_path / "bare.txt"
    bare.write_text("(1+2j)\n3-4j\n5j\n")
    made = read_complex_text(bare, f0=10.0, df=2.0, unit="m/N")
    np.testing.assert_array_equal(made.freq, [10.0, 12.0, 14.0])
    np.testing.assert_array_equal(made.values[0, 0], [1 + 2j, 3 - 4j, 5j])


@pytest.mark.parametrize(("text", "side", "kwargs", "match"), [
    ("(1+2j)\nnan+1j\n", None, {"df": 1.0, "unit": "m/N"}, "line 2"),
    ("(1+2j)\n", None, {"unit": "m/N"}, "no frequency axis: give --df"),
    ("(1+2j)\n", None, {"df": 1.0}, "no unit"),
    ("(1+2j)\n", {"sampling": 3}, {}, "unknown key.*'sampling'.*known: f0, df, unit"),
    ("(1+2j)\n", {"df": -1}, {}, "key 'df'"),
])
def test_bad_complex_text(tmp_path, text, side, kwargs, match):
    path = tmp_path / "c.txt"
    path.write_text(text)
    if side is not None:
        (tmp_path / "c.txt.json").write_text(json.dumps(side))
    with pytest.raises((InputFileError, UnitError), match=match):
        read_complex_text(path, **kwargs)


def test_mat_frf_auto_sidecar_and_variables(tmp_path, frf):
    path = tmp_path / "a.mat"
    scipy.io.savemat(path, {"H": frf.values[0, 0] / STANDARD_GRAVITY, "f": frf.freq})
    np.testing.assert_allclose(read_mat_frf(path, unit="g/N").values, frf.values, rtol=1e-15)
    other = tmp_path / "b.mat"
    scipy.io.savemat(other, {"Hxy": frf.values[0, 0], "axis": frf.freq, "junk": np.ones(2)})
    with pytest.raises(InputFileError, match="which variable is the FRF.*Hxy 1x1600"):
        read_mat_frf(other, unit="m/s^2/N")
    assert read_mat_frf(other, variables=("Hxy", "axis"), unit="m/s^2/N").freq[-1] == 799.5
    (tmp_path / "b.mat.json").write_text(json.dumps(
        {"frf": "Hxy", "freq": "axis", "unit": "(m/s²)/N", "output": {"node": 3}}))
    assert read_frf(other).outputs[0].node == 3
    assert {v["name"]: v["kind"] for v in mat_contents(other)} == {
        "Hxy": "complex", "axis": "real", "junk": "real"}


def _impact(n=3):
    return impact_record(MODEL, fs=4096.0, n_impacts=n, rng=1, segment_samples=4096,
                         pretrigger=0.02)


def test_mat_record_and_hits(tmp_path):
    record = _impact()
    path = tmp_path / "r.mat"
    scipy.io.savemat(path, {"F": record.signal("force"), "A": record.signal("acc1") / 9.80665})
    (tmp_path / "r.mat.json").write_text(json.dumps({"fs": 4096, "channels": [
        {"variable": "F", "name": "force", "unit": "N"},
        {"variable": "A", "name": "acc1", "unit": "g", "node": 3, "direction": "z"}]}))
    back = read_mat_record(path)
    np.testing.assert_allclose(back.samples, record.samples, rtol=1e-14, atol=1e-300)
    assert back.channel("acc1").direction == "+Z"
    hits = np.stack([np.asarray(record.samples[:, k * 4096:(k + 1) * 4096]) for k in range(3)])
    path = tmp_path / "h.mat"
    scipy.io.savemat(path, {"X": hits})
    (tmp_path / "h.mat.json").write_text(json.dumps({"fs": 4096, "hits": "X", "channels": [
        {"name": "force", "unit": "N"}, {"name": "acc1", "unit": "m/s^2"}]}))
    records = read_records(path)
    assert len(records) == 3 and records[2].source.datasets == (2,)
    np.testing.assert_array_equal(records[1].samples, hits[1])
    assert len(read_mat_hits(path)) == 3


@pytest.mark.parametrize(("content", "side", "match"), [
    ({"F": np.ones(4), "A": np.ones(5)},
     {"fs": 10, "channels": [{"variable": "F", "name": "f", "unit": "N"},
                             {"variable": "A", "name": "a", "unit": "g"}]}, "different lengths"),
    ({"F": np.ones(4)}, {"fs": 10, "channels": [{"variable": "G", "name": "f", "unit": "N"}]},
     "no variable 'G' \\(the file holds: F 1x4\\)"),
    ({"F": np.ones(4)}, {"fs": 10, "chanels": []}, "unknown key.*'chanels'.*known: fs, channels"),
    ({"F": np.ones(4)}, None, "no channels chosen"),
    ({"F": np.array([1.0, np.nan])},
     {"fs": 10, "channels": [{"variable": "F", "name": "f", "unit": "N"}]}, "NaN / inf"),
])
def test_bad_mat_records(tmp_path, content, side, match):
    path = tmp_path / "x.mat"
    scipy.io.savemat(path, content)
    if side is not None:
        (tmp_path / "x.mat.json").write_text(json.dumps(side))
    with pytest.raises(InputFileError, match=match):
        read_mat_record(path)


def test_mat_v73_is_refused_with_the_way_out(tmp_path):
    path = tmp_path / "v73.mat"
    path.write_bytes(b"MATLAB 7.3 MAT-file, Platform: GLNXA64" + b"\0" * 200)
    with pytest.raises(InputFileError, match="v7.3 \\(HDF5\\).*-v7"):
        mat_contents(path)


def test_npy_hits_round_trip_and_bad_shape(tmp_path):
    record = _impact(2)
    rows = [Record(samples=np.asarray(record.samples[:, k * 4096:(k + 1) * 4096]),
                   fs=record.fs, channels=record.channels) for k in range(2)]
    path = write_npy_hits(rows, tmp_path / "h.npy")
    back = read_hits(path)
    assert [r.source.datasets for r in back] == [(0,), (1,)]
    np.testing.assert_array_equal(back[1].samples, rows[1].samples)
    side = json.loads((tmp_path / "h.npy.json").read_text())
    side["channels"] = side["channels"][:1]
    (tmp_path / "h.npy.json").write_text(json.dumps(side))
    with pytest.raises(InputFileError, match="not \\(hits, channels, samples\\) with 1"):
        read_hits(path)


def test_info_lists_mat_variables_and_flags_duplicate_dofs(tmp_path, capsys, frf):
    path = tmp_path / "w.mat"
    scipy.io.savemat(path, {"a": np.ones(3)})
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "variable a: 1x3 real" in out and "sidecar" in out
    twice = FRF(freq=frf.freq, values=np.concatenate([frf.values, frf.values]),
                quantity=frf.quantity, outputs=(frf.outputs[0], Channel(
                    "acc3b", Quantity.ACCELERATION, node=3, direction="-Y")),
                inputs=frf.inputs)
    from modalid.io.uff import write_uff_frf

    uff = write_uff_frf(twice, tmp_path / "twice.uff")
    assert main(["info", "--strict", str(uff)]) == 1
    assert "DUPLICATE DOF output 3-Y: acc3, acc3b" in capsys.readouterr().out


@pytest.mark.parametrize("name", ["signalcalc_export.txt", "tab_export.txt"])
def test_the_documented_example_exports_read(name):
    from pathlib import Path

    path = Path(__file__).parents[2] / "docs" / "examples" / name
    frf = read_frf(path)
    assert frf.freq[-1] == 1000.0 and frf.df == 50.0
    exact = MODEL.receptance(frf.freq) * (2j * np.pi * frf.freq) ** 2
    np.testing.assert_allclose(frf.values, exact, atol=1e-9)  # written to 9 decimals
