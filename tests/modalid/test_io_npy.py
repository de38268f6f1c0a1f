"""Long records: memory-mapped .npy and streamed CSV, read block by block."""

import json

import numpy as np
import pytest

from modalid.errors import ChannelError, InputFileError, UnitError
from modalid.io.csv import CsvStream, read_csv_record, write_csv_record
from modalid.io.npy import NpyStream, read_npy_record, write_npy_record
from modalid.records import Channel, Record
from modalid.units import STANDARD_GRAVITY, Quantity

FS = 16384.0


def _record(rng, n=20_000, n_ch=3):
    t = np.arange(n) / FS
    samples = rng.normal(size=(n_ch, n)) + np.sin(2 * np.pi * 120.0 * t)
    channels = (Channel("force", Quantity.FORCE, node=1, direction="+Z"),
                *(Channel(f"acc{k}", Quantity.ACCELERATION) for k in range(1, n_ch)))
    return Record(samples, FS, channels, pod_length=0.8)


def _memmap_base(array):
    while array is not None:
        if isinstance(array, np.memmap):
            return array
        array = array.base
    return None


def test_npy_round_trip_is_a_memory_map(tmp_path, rng):
    record = _record(rng)
    path = write_npy_record(record, tmp_path / "long.npy")
    back = read_npy_record(path)
    assert _memmap_base(back.samples) is not None  # nothing copied into memory
    assert not back.samples.flags.writeable
    np.testing.assert_array_equal(back.samples, record.samples)
    assert back.channels == record.channels
    assert back.fs == FS
    assert back.pod_length == 0.8
    assert json.loads((tmp_path / "long.npy.json").read_text())["layout"] == "channels_first"


@pytest.mark.parametrize("n", [1, 1000, 4096, 20_000, 50_000])
def test_blocks_equal_full_read(tmp_path, rng, n):
    record = _record(rng)
    back = read_npy_record(write_npy_record(record, tmp_path / "long.npy"))
    blocks = list(back.blocks(n))
    assert all(b.shape[1] == n for b in blocks[:-1])
    assert blocks[-1].shape[1] <= n
    np.testing.assert_array_equal(np.concatenate(blocks, axis=1), record.samples)


def test_samples_first_float32_in_volts(tmp_path, rng):
    raw = rng.normal(size=(5000, 2)).astype(np.float32)  # (n_samples, n_channels)
    np.save(tmp_path / "daq.npy", raw)
    (tmp_path / "daq.npy.json").write_text(json.dumps({
        "fs": "16.384 kHz",
        "channels": [{"name": "force", "unit": "N"},
                     {"name": "acc", "unit": "V", "sensitivity": "100 mV/g"}],
    }))
    stream = NpyStream(tmp_path / "daq.npy")
    assert stream.n_samples == 5000
    assert stream.fs == FS
    assert not stream.is_si_float64
    full = np.concatenate(list(stream.blocks(777)), axis=1)
    # float32 -> float64 is exact; 1 V at 100 mV/g is 10 g: one product, one quotient
    np.testing.assert_array_equal(full[0], raw[:, 0].astype(np.float64))
    np.testing.assert_allclose(full[1], raw[:, 1].astype(np.float64) * 10.0 * STANDARD_GRAVITY,
                               rtol=1e-15)
    record = read_npy_record(tmp_path / "daq.npy")
    np.testing.assert_array_equal(record.samples, full)
    assert record.channel("acc").quantity == Quantity.ACCELERATION


def test_npy_nan_named_by_block(tmp_path, rng):
    samples = rng.normal(size=(2, 10_000))
    samples[1, 7321] = np.inf
    record = Record(samples, FS, (Channel("f", "force"), Channel("a", "acceleration")))
    np.save(tmp_path / "bad.npy", samples)
    (tmp_path / "bad.npy.json").write_text(json.dumps({
        "fs": FS, "channels": [{"name": "f", "unit": "N"}, {"name": "a", "unit": "m/s^2"}]}))
    with pytest.raises(ChannelError, match=r"bad.npy: channel 'a': 1 NaN / inf.*sample 7321"):
        read_npy_record(tmp_path / "bad.npy")
    assert read_npy_record(tmp_path / "bad.npy", validate=False).n_samples == 10_000
    with pytest.raises(ChannelError, match=r"channel 'a'"):
        write_npy_record(record, tmp_path / "out.npy")


def test_npy_bad_sidecars(tmp_path, rng):
    np.save(tmp_path / "x.npy", rng.normal(size=(3, 3)))
    with pytest.raises(InputFileError, match=r"x.npy: no sidecar x.npy.json"):
        read_npy_record(tmp_path / "x.npy")
    (tmp_path / "x.npy.json").write_text(json.dumps({
        "fs": 100, "channels": [{"name": c, "unit": "N"} for c in "abc"]}))
    with pytest.raises(InputFileError, match=r"x.npy.json: give 'layout'"):
        read_npy_record(tmp_path / "x.npy")
    (tmp_path / "x.npy.json").write_text(json.dumps({
        "fs": 100, "layout": "channels_first",
        "channels": [{"name": "a", "unit": "furlong"}, {"name": "b", "unit": "N"},
                     {"name": "c", "unit": "N"}]}))
    with pytest.raises(UnitError, match=r"x.npy.json \(key 'channels\[0\]'\): channel 'a'"):
        read_npy_record(tmp_path / "x.npy")
    (tmp_path / "x.npy.json").write_text("{not json")
    with pytest.raises(InputFileError, match=r"x.npy.json: cannot read sidecar"):
        read_npy_record(tmp_path / "x.npy")


# ------------------------------------------------------------------------------------------
# CSV far larger than memory: CsvStream
# ------------------------------------------------------------------------------------------
def test_csv_stream_equals_full_read(tmp_path, rng):
    record = _record(rng, n=12_345)
    path = write_csv_record(record, tmp_path / "long.csv")
    stream = CsvStream(path, chunk_rows=1000)  # many pandas chunks, blocks across them
    assert (stream.n_samples, stream.fs, stream.channels) == (12_345, FS, record.channels)
    assert stream.source.sha256 == read_csv_record(path).source.sha256
    for n in (1, 999, 4096, 20_000):
        blocks = list(stream.blocks(n))
        assert all(b.shape == (3, n) for b in blocks[:-1])
        np.testing.assert_array_equal(np.concatenate(blocks, axis=1), record.samples)
    np.testing.assert_array_equal(stream.to_record().samples, record.samples)


def test_csv_stream_rate_from_time_span(tmp_path, rng):
    record = _record(rng, n=3000)
    path = write_csv_record(record, tmp_path / "t.csv")
    text = path.read_text().replace("# fs: 16384.0 Hz\n", "") + "\n\n"  # trailing blank lines
    path.write_text(text)
    stream = CsvStream(path, chunk_rows=512)
    # (n - 1) / (t_last - t_0) from the first and the last row
    assert stream.fs == FS
    assert stream.n_samples == 3000


def test_csv_stream_names_bad_line(tmp_path, rng):
    record = _record(rng, n=5000)
    path = write_csv_record(record, tmp_path / "s.csv")
    lines = path.read_text().splitlines()
    first_data = next(i for i, line in enumerate(lines) if line.startswith("time"))
    row = 4321
    cells = lines[first_data + 1 + row].split(",")
    cells[2] = "nan"
    lines[first_data + 1 + row] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    stream = CsvStream(path, chunk_rows=1000)  # opening is cheap and does not see it
    line = first_data + 2 + row  # 1-based file line
    with pytest.raises(ChannelError, match=rf"s.csv: channel 'acc1': 1 NaN.*line {line}"):
        for _ in stream.blocks(256):
            pass
    cells[2] = "1.0e400"  # overflows to inf in the fast parser
    lines[first_data + 1 + row] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ChannelError, match=rf"channel 'acc1': 1 NaN / inf.*line {line}"):
        list(CsvStream(path, chunk_rows=1000).blocks(4096))


def test_csv_stream_time_gap(tmp_path, rng):
    record = _record(rng, n=4000)
    path = write_csv_record(record, tmp_path / "gap.csv")
    lines = path.read_text().splitlines()
    del lines[3000]
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputFileError, match=r"gap.csv \(line 3001\): time is not uniform"):
        list(CsvStream(path, chunk_rows=700).blocks(1024))


def test_write_npy_from_csv_stream(tmp_path, rng):
    record = _record(rng, n=7000)
    stream = CsvStream(write_csv_record(record, tmp_path / "big.csv"), chunk_rows=1500)
    back = read_npy_record(write_npy_record(stream, tmp_path / "big.npy", block=1000))
    np.testing.assert_array_equal(back.samples, record.samples)
    assert back.pod_length == 0.8
    assert back.channels == record.channels
