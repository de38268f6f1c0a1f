"""Every bad input file gets a typed error naming the file and the line / key / channel / set.

One regression test per failure signature a mutation campaign found in the readers (issue
"every bad input a clear error"): non-UTF-8 bytes, sidecars of the wrong type or range,
garbled .npy headers, edited UFF dataset / function / data-type codes, FRFs of fewer than two
lines, coherence outside [0, 1], values that overflow in SI units, statistics near the largest
float, and the command line printing one line and exit 2 for each.
"""

import json
import re

import numpy as np
import pytest
from modalid_datasets import dataset_path

from modalid.cli import main
from modalid.errors import (
    ChannelError,
    InputFileError,
    ModalidError,
    PodTableError,
    UnitError,
)
from modalid.frf import FRF
from modalid.io import (
    CsvStream,
    NpyStream,
    read_csv_frf,
    read_csv_record,
    read_frf,
    read_npy_record,
    read_podtable_csv,
    read_record,
    read_uff_frf,
    read_uff_record,
    write_csv_frf,
    write_csv_record,
    write_npy_record,
    write_uff_frf,
    write_uff_record,
)
from modalid.io import read as read_module
from modalid.quality import assess_quality
from modalid.records import Channel, Record
from modalid.units import Quantity

FS = 1024.0


def _record(rng, n=64):
    channels = (Channel("force", Quantity.FORCE, node=1, direction="+Z"),
                Channel("acc1", Quantity.ACCELERATION, node=2, direction="-Y"))
    return Record(rng.normal(size=(2, n)), FS, channels, pod_length=0.7602)


def _frf(rng, n_freq=16, coherence=True):
    outputs = (Channel("acc1", Quantity.ACCELERATION, node=2, direction="+Z"),)
    inputs = (Channel("force", Quantity.FORCE, node=1, direction="+Z"),)
    values = rng.normal(size=(1, 1, n_freq)) + 1j * rng.normal(size=(1, 1, n_freq))
    coh = rng.uniform(0.1, 0.9, (1, n_freq)) if coherence else None
    return FRF(np.arange(n_freq) * 2.0, values, "accelerance", outputs, inputs,
               coherence=coh, n_averages=7)


def _lab_csv(path, rows=40, extra_header=(), unit="g"):
    lines = ["# fs: 1024 Hz", "# pod_length: 760.2 mm", *extra_header,
             f"time [s],force [N],acc [{unit}]"]
    lines += [f"{k / 1024!r},{np.sin(k):.6g},{np.cos(k):.6g}" for k in range(rows)]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _one_line_error(capsys, argv):
    """Run the CLI on bad input: exit 2 and exactly one stderr line; that line."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("modalid: error: ")
    return err[0]


# ------------------------------------------------------------------------------------------
# CSV records: encoding, line ends, empty files, folders, truncation
# ------------------------------------------------------------------------------------------
def test_non_utf8_byte_in_the_header_names_line_and_column(tmp_path):
    path = _lab_csv(tmp_path / "r.csv")
    path.write_bytes(path.read_bytes().replace(b"# fs: 1024 Hz",
                                               b"# test: caf\xe9\n# fs: 1024 Hz"))
    with pytest.raises(InputFileError, match=r"r.csv \(line 1\): byte 0xe9 at column 12 is not "
                       "UTF-8"):
        read_csv_record(path)


@pytest.mark.parametrize("reader", [read_csv_record, lambda p: CsvStream(p, chunk_rows=100)
                                    .to_record()])
def test_non_utf8_byte_deep_in_the_data_names_the_line(tmp_path, reader):
    # far beyond the first read buffer of the header scan, so pandas meets the byte
    path = _lab_csv(tmp_path / "r.csv", rows=3000)
    lines = path.read_bytes().split(b"\n")
    lines[2503] = lines[2503][:5] + b"\xff" + lines[2503][5:]  # file line 2504
    path.write_bytes(b"\n".join(lines))
    with pytest.raises(InputFileError, match=r"r.csv \(line 2504\): byte 0xff at column 6"):
        reader(path)


def test_crlf_record_reads_as_lf(tmp_path, rng):
    path = write_csv_record(_record(rng), tmp_path / "lf.csv")
    crlf = tmp_path / "crlf.csv"
    crlf.write_bytes(path.read_bytes().replace(b"\n", b"\r\n"))
    np.testing.assert_array_equal(read_csv_record(crlf).samples, read_csv_record(path).samples)
    np.testing.assert_array_equal(CsvStream(crlf).to_record().samples,
                                  read_csv_record(path).samples)


@pytest.mark.parametrize("content", [b"", b"\n\n  \n"])
def test_empty_csv_is_refused(tmp_path, content):
    path = tmp_path / "e.csv"
    path.write_bytes(content)
    with pytest.raises(InputFileError, match=r"e.csv: empty file"):
        read_csv_record(path)


@pytest.mark.parametrize("name", ["rec.csv", "rec.npy", "rec.uff"])
def test_a_folder_where_a_file_is_expected(tmp_path, name):
    (tmp_path / name).mkdir()
    with pytest.raises(InputFileError, match=rf"{name}: not a file"):
        read_record(tmp_path / name)


def test_a_line_cut_in_the_middle_is_refused_as_truncated(tmp_path, rng):
    path = write_csv_record(_record(rng), tmp_path / "r.csv")
    data = path.read_bytes().rstrip(b"\n")
    path.write_bytes(data[:-3])  # the last number loses its last digits
    for reader in (read_csv_record, CsvStream):
        with pytest.raises(InputFileError, match=r"r.csv: the last line .* has no line end"):
            reader(path)


def test_a_value_that_overflows_in_si_names_channel_and_line(tmp_path):
    path = _lab_csv(tmp_path / "r.csv")
    lines = path.read_text().splitlines()
    lines[9] = lines[9].rsplit(",", 1)[0] + ",1e308"  # file line 10, 1e308 g = inf m/s^2
    path.write_text("\n".join(lines) + "\n")
    for reader in (read_csv_record, lambda p: CsvStream(p, chunk_rows=4).to_record()):
        with pytest.raises(ChannelError, match=r"channel 'acc': 1e\+308 at line 10 overflows"):
            reader(path)


@pytest.mark.parametrize(
    ("header", "match"),
    [
        ("# pod_length: -1 m", r"\(line 2\): pod_length must be > 0 and finite, got '-1 m'"),
        ("# pod_length: 0", r"\(line 2\): pod_length must be > 0"),
        ("# pod_length: abc", r"\(line 2\): bad pod_length"),
        ("# fs: 0 Hz", r"\(line 1\): fs must be > 0"),
        ("# fs: -16384", r"\(line 1\): fs must be > 0"),
        ("# fs: nan Hz", r"\(line 1\): bad fs"),
        ("# channel acc: node=-3", r"\(line 3\): channel 'acc': node must be >= 0"),
        ("# channel acc: node=x", r"\(line 3\): channel 'acc': node 'x' is not an integer"),
        ("# channel acc: direction=up", r"\(line 3\): channel 'acc': direction 'up' is not"),
    ],
)
def test_bad_header_values_name_the_line(tmp_path, header, match):
    path = tmp_path / "r.csv"
    lines = ["# fs: 1024 Hz", "# pod_length: 760.2 mm", "# test: x",
             "time [s],force [N],acc [g]"] + [f"{k / 1024!r},1.0,{k % 3}" for k in range(8)]
    key = header.split(":")[0]
    index = next((i for i, line in enumerate(lines) if line.startswith(key)), 2)
    lines[index] = header
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputFileError, match=match):
        read_csv_record(path)


# ------------------------------------------------------------------------------------------
# CSV sidecars: a declared schema
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("side", "match"),
    [
        ({"fs": 1024, "metadata": 5}, r"key 'metadata'\): must be table, not an integer"),
        ({"fs": 1024, "channels": True}, r"key 'channels'\): must be table, not a boolean"),
        ({"fs": 0}, r"key 'fs'\): must be > 0 and finite, got 0"),
        ({"fs": True}, r"key 'fs'\): must be number or text, not a boolean"),
        ({"fs": "-2 kHz"}, r"key 'fs' of .*fs must be > 0"),
        ({"fs": 1024, "pod_length": -1}, r"key 'pod_length'\): must be > 0"),
        ({"fs": 1024, "pod_length": "-1 m"}, r"pod_length must be > 0 and finite, got '-1 m'"),
        ({"fs": 1024, "rate": 3}, r"unknown key\(s\) 'rate' \(known: fs, pod_length, channels, "
         r"metadata\)"),
        ({"fs": 1024, "channels": {"acc": 3}}, r"key 'channels.acc'\): must be a table"),
        ({"fs": 1024, "channels": {"acc": {"node": True}}},
         r"key 'channels.acc.node'\): must be integer, not a boolean"),
        ({"fs": 1024, "channels": {"acc": {"node": "1"}}}, r"key 'channels.acc.node'\)"),
        ({"fs": 1024, "channels": {"acc": {"quantity": "bogus"}}},
         r"key 'channels.acc.quantity'\): 'bogus' is not one of force, acceleration"),
        ({"fs": 1024, "channels": {"acc": {"gain": 2}}},
         r"key 'channels.acc.gain'\): unknown key\(s\) 'gain' \(known: quantity, unit"),
        ({"fs": 1024, "metadata": {"run": [1, 2]}}, r"key 'metadata.run'\): must be text"),
    ],
)
def test_csv_sidecar_schema(tmp_path, side, match):
    path = tmp_path / "s.csv"
    path.write_text("force [N],acc [m/s^2]\n" + "".join(f"{k},{k % 3}\n" for k in range(8)))
    (tmp_path / "s.csv.json").write_text(json.dumps(side))
    with pytest.raises(InputFileError, match=match) as info:
        read_csv_record(path)
    assert "s.csv" in str(info.value)


def test_csv_sidecar_toml_types(tmp_path):
    path = tmp_path / "s.csv"
    path.write_text("force [N],acc [m/s^2]\n" + "".join(f"{k},{k % 3}\n" for k in range(8)))
    (tmp_path / "s.csv.toml").write_text("fs = 1024\nmetadata = 5\n")
    with pytest.raises(InputFileError, match=r"s.csv.toml \(key 'metadata'\)"):
        read_csv_record(path)
    (tmp_path / "s.csv.toml").write_text('fs = 1024\n[channels.acc]\nnode = 4\n'
                                         'direction = "-Z"\n[metadata]\nrun = 3\n')
    record = read_csv_record(path)
    assert (record.channel("acc").node, record.channel("acc").direction) == (4, "-Z")
    assert record.metadata["run"] == "3"


# ------------------------------------------------------------------------------------------
# CSV FRFs
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("n_lines", [0, 1])
def test_csv_frf_needs_two_lines(tmp_path, rng, n_lines):
    path = write_csv_frf(_frf(rng), tmp_path / "h.csv")
    lines = path.read_text().splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith("freq"))
    path.write_text("\n".join(lines[: first + 1 + n_lines]) + "\n")
    with pytest.raises(InputFileError, match=r"h.csv: .*at least two"):
        read_csv_frf(path)


@pytest.mark.parametrize("value", ["1.5", "-2"])
def test_csv_frf_coherence_outside_0_1_names_channel_and_line(tmp_path, rng, value):
    path = write_csv_frf(_frf(rng), tmp_path / "h.csv")
    lines = path.read_text().splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith("freq"))
    lines[first + 4] = lines[first + 4].rsplit(",", 1)[0] + "," + value
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ChannelError, match=rf"channel 'coherence acc1': 1 values outside "
                       rf"\[0, 1\], first {value} at line {first + 5}"):
        read_csv_frf(path)


def test_csv_frf_value_overflowing_in_si_is_refused(tmp_path):
    path = tmp_path / "h.csv"
    path.write_text("freq [Hz],a/f re [g/N],a/f im [g/N]\n0,1,0\n2,1e308,0\n")
    with pytest.raises(ChannelError, match=r"channel 'a/f': value at line 3 overflows"):
        read_csv_frf(path)


@pytest.mark.parametrize(
    ("header", "match"),
    [
        ("# quantity: bogus", r"\(line 1\): unknown quantity 'bogus' \(known: receptance"),
        ("# estimator: H7", r"\(line 2\): unknown estimator 'H7' \(known: H1"),
        ("# n_averages: -3", r"\(line 3\): n_averages must be an integer >= 1"),
        ("# n_averages: 2.5", r"\(line 3\): n_averages must be an integer >= 1"),
        ("# window_decay_rate: -1 1/s", r"\(line 4\): window_decay_rate must be a number >= 0"),
        ("# window_decay_rate: 3 Hz", r"\(line 4\): window_decay_rate must be a number >= 0"),
        ("# output acc1: node=q", r"\(line 5\): channel 'acc1': node 'q' is not an integer"),
    ],
)
def test_csv_frf_header_values_name_the_line(tmp_path, rng, header, match):
    path = write_csv_frf(_frf(rng), tmp_path / "h.csv")
    lines = path.read_text().splitlines()
    key = header.split(":")[0]
    index = next(i for i, line in enumerate(lines) if line.startswith(key))
    lines[index] = header
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputFileError, match=match):
        read_csv_frf(path)


def test_csv_frf_negative_frequency_and_unknown_frequency_unit(tmp_path):
    path = tmp_path / "h.csv"
    path.write_text("freq [Hz],a/f re [m/s^2/N],a/f im [m/s^2/N]\n-2,1,0\n2,1,0\n")
    with pytest.raises(InputFileError, match=r"h.csv \(line 2\): frequency -2 Hz is negative"):
        read_csv_frf(path)
    path.write_text("freq [rpm],a/f re [m/s^2/N],a/f im [m/s^2/N]\n0,1,0\n2,1,0\n")
    with pytest.raises(UnitError, match=r"h.csv \(line 1\): column 'freq'"):
        read_csv_frf(path)


def test_csv_frf_non_utf8(tmp_path, rng):
    path = write_csv_frf(_frf(rng), tmp_path / "h.csv")
    path.write_bytes(b"# \xe9\n" + path.read_bytes())
    with pytest.raises(InputFileError, match=r"h.csv \(line 1\): byte 0xe9"):
        read_frf(path)


# ------------------------------------------------------------------------------------------
# .npy records: headers and sidecars
# ------------------------------------------------------------------------------------------
def _npy(tmp_path, rng, side=None):
    path = write_npy_record(_record(rng), tmp_path / "r.npy")
    if side is not None:
        (tmp_path / "r.npy.json").write_text(json.dumps(side))
    return path


def test_npy_empty_file(tmp_path, rng):
    path = _npy(tmp_path, rng)
    path.write_bytes(b"")
    with pytest.raises(InputFileError, match=r"r.npy: empty file"):
        read_npy_record(path)


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda d: d[:8] + b"\xff\x7f" + d[10:], r"r.npy: not a readable .npy array"),
        (lambda d: d[:8] + b"\x10\x00" + d[10:], r"r.npy: not a readable .npy array"),
        (lambda d: d[:6] + b"\x09" + d[7:], r"r.npy: not a readable .npy array"),
        (lambda d: d.replace(b"(2, 64)", b"(-2, 64)"), r"r.npy: .*shape|r.npy: not a readable"),
        (lambda d: d.replace(b"(2, 64)", b"(2, 60)"), r"r.npy: header shape \(2, 60\) .*needs "
         r"960 data bytes, the file holds 1024"),
        (lambda d: d.replace(b"(2, 64)", b"(2, 70)"), r"needs 1120 data bytes, the file holds "
         r"1024"),
        (lambda d: d + b"\x00" * 8, r"needs 1024 data bytes, the file holds 1032"),
        (lambda d: d[:-8], r"needs 1024 data bytes, the file holds 1016"),
        (lambda d: d[:40], r"r.npy: not a readable .npy array"),
        (lambda d: d.replace(b"'<f8'", b"'|O'"), r"r.npy: "),
    ],
)
def test_npy_garbled_headers(tmp_path, rng, edit, match):
    path = _npy(tmp_path, rng)
    path.write_bytes(edit(path.read_bytes()))
    for reader in (read_npy_record, NpyStream):
        with pytest.raises(InputFileError, match=match):
            reader(path)


def test_npy_shape_smaller_than_data_never_drops_samples(tmp_path, rng):
    path = _npy(tmp_path, rng)
    data = path.read_bytes()
    assert b"(2, 64)" in data
    path.write_bytes(data.replace(b"(2, 64)", b"(2, 32)"))  # same header length
    with pytest.raises(InputFileError, match="the file holds 1024"):
        read_npy_record(path)


_CHANNELS = [{"name": "force", "unit": "N"}, {"name": "acc1", "unit": "m/s^2"}]


@pytest.mark.parametrize(
    ("side", "match"),
    [
        ({"fs": 0, "channels": _CHANNELS}, r"key 'fs'\): must be > 0 and finite, got 0"),
        ({"fs": "0 Hz", "channels": _CHANNELS}, r"key 'fs'\): must be > 0 and finite"),
        ({"fs": 1024, "channels": True}, r"key 'channels'\): must be list, not a boolean"),
        ({"fs": 1024, "channels": []}, r"key 'channels'\): is empty"),
        ({"fs": 1024, "channels": _CHANNELS, "metadata": 5}, r"key 'metadata'\): must be table"),
        ({"fs": 1024, "channels": _CHANNELS, "pod_length": "-1 m"},
         r"key 'pod_length'\): must be > 0 and finite"),
        ({"fs": 1024, "channels": _CHANNELS, "layout": "diagonal"},
         r"key 'layout'\): 'diagonal' is not one of channels_first, samples_first"),
        ({"channels": _CHANNELS}, r"key 'fs'\): missing \(required\)"),
        ({"fs": 1024, "channels": _CHANNELS, "rate": 2},
         r"unknown key\(s\) 'rate' \(known: fs, layout, pod_length, channels, metadata\)"),
        ({"fs": 1024, "channels": [{"name": "force"}, _CHANNELS[1]]},
         r"key 'channels\[0\].unit'\): missing"),
        ({"fs": 1024, "channels": [{"name": "force", "unit": "N", "node": [1]}, _CHANNELS[1]]},
         r"key 'channels\[0\].node'\): must be integer, not a list"),
        ({"fs": 1024, "channels": [5, _CHANNELS[1]]}, r"key 'channels\[0\]'\): must be a table"),
        ({"fs": 1024, "channels": [_CHANNELS[0], _CHANNELS[0]]}, r"channel 'force': named twice"),
        ({"fs": 1024, "channels": _CHANNELS, "metadata": {"a": {"b": 1}}},
         r"key 'metadata.a'\): must be text"),
        ({"fs": 1024, "channels": [{"name": "f\x0b", "unit": "N"}, _CHANNELS[1]]},
         r"key 'channels\[0\].name'\): control character '\\x0b'"),
    ],
)
def test_npy_sidecar_schema(tmp_path, rng, side, match):
    path = _npy(tmp_path, rng, side)
    with pytest.raises(ModalidError, match=match) as info:
        read_npy_record(path)
    assert "r.npy" in str(info.value)


def test_npy_value_overflowing_in_si_names_channel_and_sample(tmp_path):
    samples = np.ones((2, 16))
    samples[1, 11] = 1e308
    np.save(tmp_path / "g.npy", samples)
    (tmp_path / "g.npy.json").write_text(json.dumps(
        {"fs": 100, "layout": "channels_first",
         "channels": [{"name": "f", "unit": "N"}, {"name": "a", "unit": "g"}]}))
    with pytest.raises(ChannelError, match=r"channel 'a': 1e\+308 at sample 11 overflows"):
        read_npy_record(tmp_path / "g.npy")


# ------------------------------------------------------------------------------------------
# CSV headers: channel lines of key=value pairs, the FRF header a closed set
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("value", ["nan", "100 mV/g", "sensitivity=100 mV/g; +Z"])
def test_csv_channel_line_without_key_value_pairs_names_the_line(tmp_path, value):
    path = _lab_csv(tmp_path / "r.csv", extra_header=[f"# channel acc: {value}"])
    with pytest.raises(InputFileError, match=r"r.csv \(line 3\): channel 'acc': '[^']+' is "
                       r"not a key=value pair"):
        read_csv_record(path)


def test_csv_channel_line_with_no_properties_declares_the_channel(tmp_path):
    path = _lab_csv(tmp_path / "r.csv", extra_header=["# channel acc:"])
    assert read_csv_record(path).channel("acc").sensitivity == 1.0


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (("# n_averages: 7", "# n_average: 7"), r"\(line 3\): unknown header key 'n_average' "
         r"\(known: quantity, estimator, n_averages, window_decay_rate, pod_length, "
         r"output <name>, input <name>\)"),
        (("# window_decay_rate:", "# window_decay_rat:"),
         r"\(line 4\): unknown header key 'window_decay_rat'"),
        (("# output acc1:", "# otput acc1:"), r"\(line 5\): unknown header key 'otput acc1'"),
        (("# input force:", "# channel force:"), r"\(line 6\): '# channel force:' belongs in a "
         r"record"),
        (("node=2", "nodes=2"), r"\(line 5\): output 'acc1': unknown keys \['nodes'\] "
         r"\(known: quantity, node, direction\)"),
    ],
)
def test_csv_frf_unknown_header_key_names_the_line(tmp_path, rng, edit, match):
    path = write_csv_frf(_frf(rng), tmp_path / "h.csv")
    text = path.read_text()
    assert edit[0] in text
    path.write_text(text.replace(edit[0], edit[1], 1))
    with pytest.raises(InputFileError, match=r"h.csv " + match):
        read_csv_frf(path)


@pytest.mark.parametrize(("unit", "value"), [("1", "3.7"), ("1", "1"), ("%", "120")])
def test_pod_table_damping_ratio_of_one_or_more_names_the_line(tmp_path, unit, value):
    path = tmp_path / "pods.csv"
    path.write_text(f"label,pod_length [mm],f_n [Hz],zeta [{unit}],k_t [N/m],c_t [N s/m]\n"
                    "closed,760.2,2546,0.033,2.50e8,1031\n"
                    f"open,968.9,2368,{value},1.05e8,366\n")
    with pytest.raises(PodTableError, match=rf"pods.csv, line 3: zeta must be a damping ratio "
                       rf"< 1, got {value} \(a percentage needs the column unit \[%\]\)"):
        read_podtable_csv(path)
    path.write_text(path.read_text().replace(f",{value},", ",3.7,").replace(f"[{unit}]", "[%]"))
    assert read_podtable_csv(path).zeta[1] == pytest.approx(0.037, rel=1e-12)


@pytest.mark.parametrize(("zeta", "c_t"), [("0", "726"), ("0.037", "0")])
def test_pod_table_zeta_and_c_t_zero_only_together(tmp_path, zeta, c_t):
    path = tmp_path / "pods.csv"
    text = ("label,pod_length [mm],f_n [Hz],zeta [1],k_t [N/m],c_t [N s/m]\n"
            "closed,760.2,2546,0.033,2.50e8,1031\n"
            "semi-open,864.55,2466,{},1.46e8,{}\n")
    path.write_text(text.format(zeta, c_t))
    with pytest.raises(PodTableError, match=r"pods.csv, line 3: zeta .* and c_t .* contradict"):
        read_podtable_csv(path)
    path.write_text(text.format("0", "0"))  # an undamped row: both 0
    assert read_podtable_csv(path).c_t[1] == 0.0

# ------------------------------------------------------------------------------------------
# UFF: nothing skipped without a word
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("binary", [False, True])
@pytest.mark.parametrize("number", [b"    59", b"    15", b"  2411"])
def test_uff_edited_dataset_number_is_reported_or_refused(tmp_path, rng, binary, number):
    path = write_uff_record(_record(rng), tmp_path / "r.uff", binary=binary)
    data = path.read_bytes()
    at = data.index(b"\n    58") + 1  # the first dataset 58 (set 1, after the 164): 'force'
    path.write_bytes(data[:at] + number + data[at + 6:])
    record = read_uff_record(path)
    assert record.channel_names == ("acc1",)
    assert record.source.skipped == ((1, f"dataset {int(number)}: not read (modalid reads "
                                          "datasets 58, 151, 164)"),)
    assert record.source.to_dict()["skipped"] == [
        {"set": 1, "reason": record.source.skipped[0][1]}]
    with pytest.raises(InputFileError, match=rf"r.uff \(set 1\): dataset {int(number)}: not read"):
        read_uff_record(path, strict=True)
    with pytest.raises(InputFileError, match=r"set 1"):
        read_record(path, strict=True)
    with pytest.raises(ChannelError, match=r"'force': no such channel \(channels: acc1; "
                       r"skipped: set 1: dataset"):
        read_uff_record(path, channels=["force"])


@pytest.mark.parametrize("binary", [False, True])
def test_uff_garbled_delimiters_after_a_164_do_not_swallow_a_channel(tmp_path, rng, binary):
    path = write_uff_record(_record(rng), tmp_path / "r.uff", binary=binary)
    data = path.read_bytes()
    at = data.index(b"    -1\n    -1\n    58")  # the 164's closing and set 1's opening -1
    path.write_bytes(data[:at] + b"    \xef1\n   V-1\n" + data[at + 14:])
    with pytest.raises(InputFileError, match=r"r.uff \(set 0\): dataset 164 spans \d+ lines, "
                       r"its format at most 6: a '-1' delimiter after it is garbled"):
        read_uff_record(path)


@pytest.mark.parametrize("binary", [False, True])
def test_uff_cut_inside_the_next_sets_delimiter_is_truncated(tmp_path, rng, binary):
    path = write_uff_record(_record(rng), tmp_path / "r.uff", binary=binary)
    data = path.read_bytes()
    at = data.rindex(b"    -1\n    -1\n    58") + 7  # set 1 closed; cut in set 2's "    -1"
    path.write_bytes(data[:at + 3])
    with pytest.raises(InputFileError, match=r"r.uff \(after set 1\): truncated: the file ends "
                       r"in blanks without a line end"):
        read_uff_record(path)
    path.write_bytes(data[:at])  # cut exactly at the line end: no format can tell
    assert read_uff_record(path).channel_names == ("force",)


@pytest.mark.parametrize("binary", [False, True])
def test_uff_negative_dataset_number_is_garbled(tmp_path, rng, binary):
    path = write_uff_record(_record(rng), tmp_path / "r.uff", binary=binary)
    data = path.read_bytes()
    at = data.index(b"\n    58") + 1
    path.write_bytes(data[:at] + b"   -58" + data[at + 6:])
    with pytest.raises(InputFileError, match=r"r.uff \(set 1\): unreadable dataset number line "
                       r"\(-58"):
        read_uff_record(path)


def _mixed_uff(tmp_path, rng):
    """A record file that also holds an FRF and its coherence (sets 3, 4 after the 164 s)."""
    record = write_uff_record(_record(rng), tmp_path / "r.uff")
    frf = write_uff_frf(_frf(rng), tmp_path / "h.uff")
    path = tmp_path / "mixed.uff"
    path.write_bytes(record.read_bytes() + frf.read_bytes())
    return path


def test_uff_record_lists_other_function_types_as_skipped(tmp_path, rng):
    path = _mixed_uff(tmp_path, rng)
    record = read_uff_record(path)
    assert record.channel_names == ("force", "acc1")
    assert record.source.skipped == (
        (4, "dataset 58 frequency response function (function type 4): not a time response"),
        (5, "dataset 58 coherence (function type 6): not a time response"),
    )
    with pytest.raises(InputFileError, match=r"mixed.uff \(set 4\): dataset 58 frequency "
                       r"response function .*strict=True \(and 1 more\)"):
        read_uff_record(path, strict=True)
    frf = read_uff_frf(path)
    assert [index for index, _ in frf.source.skipped] == [1, 2]
    with pytest.raises(InputFileError, match=r"\(set 1\): dataset 58 time response"):
        read_uff_frf(path, strict=True)


def test_uff_coherence_that_does_not_fit_is_skipped_not_dropped(tmp_path, rng):
    path = write_uff_frf(_frf(rng), tmp_path / "h.uff")
    data = path.read_bytes()
    at = data.index(b"coherence acc1")  # ID line 1 of the coherence set; ID line 2 follows
    path.write_bytes(data[:at] + data[at:].replace(b"response=acc1", b"response=acc9", 1))
    frf = read_uff_frf(path)
    assert frf.coherence is None
    assert frf.source.skipped == ((2, "coherence of 'acc9' does not fit the FRF outputs (acc1) "
                                      "/ inputs (force)"),)
    with pytest.raises(InputFileError, match=r"h.uff \(set 2\): coherence of 'acc9'"):
        read_frf(path, strict=True)


def test_uff_record7_data_type_code_changed(tmp_path, rng):
    path = write_uff_record(_record(rng), tmp_path / "r.uff", binary=True)
    data = path.read_bytes()
    path.write_bytes(data.replace(b"\n         4        64", b"\n         1        64", 1))
    with pytest.raises(InputFileError, match=r"r.uff \(set 1\): dataset 58 without data"):
        read_uff_record(path)
    path.write_bytes(data.replace(b"\n         4        64", b"\n         5        64", 1))
    with pytest.raises(InputFileError, match=r"r.uff \(set 1\): a time response must be real"):
        read_uff_record(path)


@pytest.mark.parametrize(("token", "match"), [
    (b"fs=0 Hz     ", r"\(set 1\): fs token '0 Hz' must be > 0 and finite"),
    (b"fs=-1 Hz    ", r"\(set 1\): fs token '-1 Hz' must be > 0"),
    (b"fs=1e400 Hz ", r"\(set 1\): fs token '1e400 Hz' must be > 0 and finite"),
])
def test_uff_fs_token_zero_or_negative(tmp_path, rng, token, match):
    path = write_uff_record(_record(rng), tmp_path / "r.uff")
    path.write_bytes(path.read_bytes().replace(b"fs=1024.0 Hz", token))
    with pytest.raises(InputFileError, match=match):
        read_uff_record(path)


def test_uff_pod_length_token_must_be_positive(tmp_path, rng):
    path = write_uff_record(_record(rng), tmp_path / "r.uff")
    path.write_bytes(path.read_bytes().replace(b"pod_length=0.7602 m", b"pod_length=-1 m    "))
    with pytest.raises(InputFileError, match=r"\(set 1\): pod_length token '-1 m' must be > 0"):
        read_uff_record(path)


def _constant_frf(n_freq=2):
    return FRF(np.arange(n_freq) * 2.0, np.ones((1, 1, n_freq)) * (1 + 1j), "accelerance",
               (Channel("acc1", Quantity.ACCELERATION),), (Channel("force", Quantity.FORCE),),
               coherence=np.full((1, n_freq), 0.5))


def test_uff_frf_needs_two_lines(tmp_path):
    path = write_uff_frf(_constant_frf(), tmp_path / "h.uff")
    data = path.read_bytes()
    one = b"   1.00000000000e+00   1.00000000000e+00"  # re, im of one line
    data = data.replace(b"         6         2         1", b"         6         1         1")
    data = data.replace(one + one, one, 1)
    data = data.replace(b"         4         2         1", b"         4         1         1")
    data = data.replace(b"   5.00000000000e-01   5.00000000000e-01", b"   5.00000000000e-01")
    path.write_bytes(data)
    with pytest.raises(InputFileError, match=r"h.uff \(set 1\): an FRF needs at least two"):
        read_uff_frf(path)


@pytest.mark.parametrize("value", [b"1.50000000000e+00", b"-2.0000000000e+00"])
def test_uff_coherence_outside_0_1(tmp_path, value):
    path = write_uff_frf(_constant_frf(4), tmp_path / "c.uff")
    data = path.read_bytes()
    at = data.index(b"   5.00000000000e-01")
    path.write_bytes(data[:at] + data[at:].replace(b"5.00000000000e-01", value, 1))
    with pytest.raises(InputFileError, match=r"c.uff \(set 2\): coherence of 'acc1' has 1 "
                       r"values outside \[0, 1\], first -?[12].?5? at 0 Hz"):
        read_uff_frf(path)


def test_uff_value_overflowing_in_si(tmp_path, rng):
    record = Record(np.array([[1.0, 2.0, 1e308, 0.5]]), FS,
                    (Channel("acc", Quantity.ACCELERATION),))
    path = write_uff_record(record, tmp_path / "r.uff")
    path.write_bytes(path.read_bytes().replace(b"m/s^2  ", b"g      ", 1))
    with pytest.raises(ChannelError, match=r"channel 'acc': 1e\+308 at sample 2 overflows"):
        read_uff_record(path)


# ------------------------------------------------------------------------------------------
# the last-resort wrapper of read_record / read_frf
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("error", [KeyError("data"), ZeroDivisionError("float division"),
                                   IndexError("list index out of range")])
def test_unforeseen_reader_errors_become_input_file_errors(tmp_path, rng, monkeypatch, error):
    path = write_csv_record(_record(rng), tmp_path / "r.csv")

    def broken(path, **kwargs):
        raise error

    monkeypatch.setitem(read_module.RECORD_SUFFIXES, ".csv", broken)
    with pytest.raises(InputFileError, match=rf"r.csv: cannot read a record: "
                       rf"{type(error).__name__}") as info:
        read_record(path)
    assert info.value.__cause__ is error


def test_wrong_keyword_is_a_programming_error_not_a_file_error(tmp_path, rng):
    path = write_csv_record(_record(rng), tmp_path / "r.csv")
    with pytest.raises(TypeError, match="chanels"):
        read_record(path, chanels=["force"])


# ------------------------------------------------------------------------------------------
# quality statistics near the largest float; modalid info
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("block", [3, 1 << 16])
def test_quality_statistics_do_not_overflow_near_the_largest_float(block):
    # +-1e308 alternating: mean 0, standard deviation and RMS 1e308 exactly in real numbers;
    # a naive sum of squares overflows to inf (and the mean of +-1.7e308 pairs to nan)
    samples = np.array([[1e308, -1e308] * 50, [1.7e308, 1.7e308, -1.7e308, 0.0] * 25])
    record = Record(samples, FS, (Channel("a", "force"), Channel("b", "force")))
    first, second = assess_quality(record, block=block).channels
    assert first.mean == pytest.approx(0.0, abs=1e294)  # 1e-14 of the scale: rounding
    assert first.std == pytest.approx(1e308, rel=1e-12)
    assert first.rms == pytest.approx(1e308, rel=1e-12)
    assert second.mean == pytest.approx(1.7e308 / 4, rel=1e-12)
    assert second.rms == pytest.approx(1.7e308 * np.sqrt(0.75), rel=1e-12)
    assert np.isfinite(second.std)


def test_info_near_the_largest_float_prints_finite_numbers(tmp_path, capsys):
    path = tmp_path / "big.csv"
    path.write_text("# fs: 100\na [N]\n" + "".join(f"{v}\n" for v in [1e308, -1e308] * 20))
    assert main(["info", str(path)]) == 0
    row = capsys.readouterr().out.splitlines()[-1].split()
    assert row[:6] == ["a", "force", "N", "1e+308", "1e+308", "0"]  # name, ..., rms, peak, mean
    assert main(["info", "--json", str(path)]) == 0
    channel = json.loads(capsys.readouterr().out)["channels"][0]
    assert channel["rms"] == pytest.approx(1e308, rel=1e-12)


def test_info_json_of_a_dead_channel_is_valid_json(tmp_path, capsys):
    path = tmp_path / "dead.csv"
    path.write_text("# fs: 100\na [N],b [N]\n" + "".join(f"0,{k}\n" for k in range(10)))
    assert main(["info", "--json", str(path)]) == 0
    channel = json.loads(capsys.readouterr().out)["channels"][0]
    assert channel["flags"] == ["dead"]
    assert channel["crest_factor"] is None  # peak / rms = 0 / 0: no number


def test_info_reports_skipped_sets_and_strict_refuses_them(tmp_path, rng, capsys):
    path = _mixed_uff(tmp_path, rng)
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "skipped set 4: dataset 58 frequency response function (function type 4)" in out
    assert "skipped set 5: dataset 58 coherence" in out
    assert main(["info", "--json", str(path)]) == 0
    info = json.loads(capsys.readouterr().out)
    assert [entry["set"] for entry in info["skipped"]] == [4, 5]
    line = _one_line_error(capsys, ["info", "--strict", str(path)])
    assert "mixed.uff (set 4): dataset 58 frequency response function" in line
    frf = write_uff_frf(_frf(rng), tmp_path / "clean.uff")
    assert main(["info", "--json", "--strict", str(frf)]) == 0
    assert json.loads(capsys.readouterr().out)["skipped"] == []



def test_frf_warns_of_skipped_sets_one_line_each(tmp_path, rng, capsys):
    path = _mixed_uff(tmp_path, rng)
    assert main(["frf", str(path), "-o", str(tmp_path / "h.csv"), "--nperseg", "16"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        f"modalid: warning: {path}: skipped set 4: dataset 58 frequency response function "
        "(function type 4): not a time response",
        f"modalid: warning: {path}: skipped set 5: dataset 58 coherence (function type 6): "
        "not a time response",
    ]


def test_identify_warns_of_skipped_sets_of_a_test_record(tmp_path, rng, capsys):
    campaign = dataset_path("pod_campaign")
    record = tmp_path / "pod_closed.uff"
    frf = write_uff_frf(_frf(rng), tmp_path / "h.uff")
    record.write_bytes((campaign / "pod_closed.uff").read_bytes() + frf.read_bytes())
    manifest = tmp_path / "manifest.toml"
    manifest.write_text(
        '[campaign]\nname = "one"\n\n[defaults]\nforce = "force"\nresponse = "acc"\n'
        'window = "rect"\nnperseg = 8192\noverlap = 0.0\n\n[[test]]\nid = "closed"\n'
        'record = "pod_closed.uff"\npod_length_mm = 760.20\nband = [2150.0, 2950.0]\n')
    assert main(["identify", str(manifest), "-o", str(tmp_path / "out"), "--no-report"]) == 0
    warned = [line for line in capsys.readouterr().err.splitlines()
              if line.startswith("modalid: warning:")]
    assert [line.split(": skipped set ")[1][:2] for line in warned] == ["4:", "5:"]
    assert warned[0].startswith(f"modalid: warning: test closed: {record}: skipped set 4: "
                                "dataset 58 frequency response function (function type 4)")


@pytest.mark.parametrize(
    ("name", "content", "match"),
    [
        ("a.csv", b"# test: caf\xe9\nx [N]\n1\n2\n", r"a.csv \(line 1\): byte 0xe9"),
        ("b.csv", b"", r"b.csv: empty file"),
        ("c.npy", b"", r"c.npy: no sidecar|c.npy: empty file"),
        ("d.csv", b"freq [Hz],a/f re [m/s^2/N],a/f im [m/s^2/N]\n0,1,0\n", r"d.csv"),
        ("e.csv", b"# fs: 0\nx [N]\n1\n2\n", r"e.csv \(line 1\): fs must be > 0"),
    ],
)
def test_info_bad_files_one_line_exit_2(tmp_path, capsys, name, content, match):
    path = tmp_path / name
    path.write_bytes(content)
    assert re.search(match, _one_line_error(capsys, ["info", str(path)]))


def test_info_folder_one_line_exit_2(tmp_path, capsys):
    (tmp_path / "x.uff").mkdir()
    assert "x.uff: not a file" in _one_line_error(capsys, ["info", str(tmp_path / "x.uff")])


@pytest.mark.parametrize(("at", "match"), [
    (b"time [s]", r"r.csv \(line 3\): control character '\\x0b' at column 5"),
    (b"# pod_length", r"r.csv \(line 2\): control character '\\x0b' at column 5"),
])
def test_control_characters_in_the_header_name_the_line(tmp_path, at, match):
    path = _lab_csv(tmp_path / "r.csv")
    data = path.read_bytes()
    where = data.index(at) + 4
    path.write_bytes(data[:where] + b"\x0b" + data[where:])
    with pytest.raises(InputFileError, match=match):
        read_csv_record(path)


@pytest.mark.parametrize("byte", [b"\x0b", b"\x1d", b"\x0c"])
def test_control_character_in_a_number_gives_one_line(tmp_path, capsys, byte):
    path = _lab_csv(tmp_path / "r.csv")
    lines = path.read_bytes().split(b"\n")
    lines[7] = lines[7][:-2] + byte + lines[7][-2:]
    path.write_bytes(b"\n".join(lines))
    line = _one_line_error(capsys, ["info", str(path)])
    assert re.search(r"r.csv \(line 8\): column 'acc': '.*\\x..*' is not a number", line)


def test_info_reads_a_csv_frf_and_names_its_own_error(tmp_path, rng, capsys):
    path = write_csv_frf(_frf(rng), tmp_path / "h.csv")
    assert main(["info", "--json", str(path)]) == 0
    info = json.loads(capsys.readouterr().out)
    assert (info["kind"], info["n_lines"], info["outputs"]) == ("frf", 16, ["acc1"])
    lines = path.read_text().splitlines()
    lines[-1] = lines[-1].rsplit(",", 1)[0] + ",1.5"
    path.write_text("\n".join(lines) + "\n")
    line = _one_line_error(capsys, ["info", str(path)])
    assert f"h.csv: channel 'coherence acc1': 1 values outside [0, 1], first 1.5 at line " \
           f"{len(lines)}" in line


def test_info_names_the_frf_error_of_a_bad_uff_frf(tmp_path, capsys):
    path = write_uff_frf(_constant_frf(4), tmp_path / "c.uff")
    data = path.read_bytes()
    at = data.index(b"   5.00000000000e-01")
    path.write_bytes(data[:at] + data[at:].replace(b"5.00000000000e-01", b"1.50000000000e+00", 1))
    assert "c.uff (set 2): coherence of 'acc1' has 1 values outside [0, 1]" in _one_line_error(
        capsys, ["info", str(path)])


def test_uff_record_of_one_sample(tmp_path):
    record = Record(np.array([[1.0, 2.0]]), 100.0, (Channel("a", Quantity.FORCE),))
    path = write_uff_record(record, tmp_path / "r.uff")
    data = path.read_bytes().replace(b"         4         2         1",
                                     b"         4         1         1")
    path.write_bytes(data.replace(b"   1.00000000000e+00   2.00000000000e+00",
                                  b"   1.00000000000e+00"))
    with pytest.raises(InputFileError, match=r"r.uff \(set 1\): a record needs at least two"):
        read_record(path)


def test_csv_frf_negative_magnitude(tmp_path, rng):
    path = write_csv_frf(_frf(rng), tmp_path / "m.csv", form="magphase")
    lines = path.read_text().splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith("freq"))
    fields = lines[first + 3].split(",")
    fields[1] = "-" + fields[1]
    lines[first + 3] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ChannelError, match=rf"channel 'acc1/force mag': magnitude -.* < 0 at "
                       rf"line {first + 4}"):
        read_csv_frf(path)


def test_header_keys_of_the_other_kind_are_refused_not_ignored(tmp_path, rng):
    path = _lab_csv(tmp_path / "r.csv", extra_header=("# quantity: bogus",))
    with pytest.raises(InputFileError, match=r"r.csv \(line 3\): header key 'quantity' belongs "
                       "in a CSV FRF, not in a record"):
        read_csv_record(path)
    path = write_csv_frf(_frf(rng), tmp_path / "h.csv")
    path.write_text("# fs: 1024 Hz\n" + path.read_text())
    with pytest.raises(InputFileError, match=r"h.csv \(line 1\): header key 'fs' belongs in a "
                       "CSV record, not in an FRF"):
        read_csv_frf(path)


@pytest.mark.parametrize("sensitivity", ["2e-320 mV/g", "0 mV/g", "1e400 mV/g", "nan V/N"])
def test_unusable_sensitivity_names_the_channel(tmp_path, sensitivity):
    header = (f"# channel acc: sensitivity={sensitivity}",)
    path = _lab_csv(tmp_path / "r.csv", extra_header=header, unit="mV")
    with pytest.raises(ChannelError, match=r"r.csv: channel 'acc': bad sensitivity"):
        read_csv_record(path)


@pytest.mark.parametrize("binary", [False, True])
def test_uff_control_character_in_an_id_line(tmp_path, rng, binary):
    path = write_uff_record(_record(rng), tmp_path / "r.uff", binary=binary)
    data = path.read_bytes()
    at = data.index(b"\nacc1") + 4  # ID line 1 of set 2 holds the channel name
    path.write_bytes(data[:at] + b"\x07" + data[at + 1:])
    with pytest.raises(InputFileError, match=r"r.uff \(set 2\): control character .\\x07. in "
                       "id1"):
        read_uff_record(path)


def test_frf_csv_comment_with_a_colon_is_not_a_header_key(tmp_path):
    from modalid import ModalModel
    from modalid.io.csv import read_csv_frf, write_csv_frf

    model = ModalModel.from_stiffness(f_n=[100.0], zeta=[0.02], k=[1e6])
    path = tmp_path / "frf.csv"
    write_csv_frf(model.frf(np.linspace(50.0, 150.0, 11)), path)
    text = path.read_text()
    path.write_text("# exported from analyser 3: run 7\n" + text)
    assert read_csv_frf(path).freq.size == 11
