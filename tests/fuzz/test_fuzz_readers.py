"""Property tests: a mutated input file reads correctly or fails with a typed error naming it.

Every reader (UFF ASCII and binary 58b, CSV with a header block or a sidecar, ``.npy`` with
its sidecar, UFF and CSV FRFs, pod tables, hexvib geometry files) gets small seed files and
random byte-level mutations of them: flips, insertions, deletions, truncation, non-UTF-8
bytes, CRLF line ends, duplicated lines. The promise checked is the README's: bad input gives
a :class:`~modalid.errors.ModalidError` / :class:`~hexvib.errors.HexvibError` whose message
names the file, never another exception; and a read that succeeds holds only finite numbers
and valid metadata. The longer campaign is ``bench/fuzz_campaign.py`` (docs/fuzzing.md).
"""

from __future__ import annotations

import json
import math
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from hexvib.errors import HexvibError
from hexvib.geometry import HexapodGeometry
from modalid import ModalModel
from modalid.errors import ModalidError, ModalidWarning
from modalid.estimate import estimate_frf
from modalid.frf import FRF
from modalid.io import (
    read_frf,
    read_podtable_csv,
    read_record,
    write_csv_frf,
    write_npy_record,
    write_podtable_csv,
    write_uff_frf,
    write_uff_record,
)
from modalid.podtable import PodTable
from modalid.records import Channel, Record
from modalid.synth import periodic_random_record

# seeded, no shrinking (each example writes and reads files): a failure reports the first
# falsifying example as drawn, the same one on every run
# on a failure hypothesis imports libcst, which warns on import; that is not the finding
pytestmark = pytest.mark.filterwarnings(
    "ignore:mypy_extensions.TypedDict is deprecated:DeprecationWarning")
FUZZ = settings(max_examples=30, deadline=None, derandomize=True, database=None,
                phases=(Phase.explicit, Phase.generate),
                suppress_health_check=[HealthCheck.too_slow])
DIRECTIONS = {None, "+X", "-X", "+Y", "-Y", "+Z", "-Z", "+RX", "-RX", "+RY", "-RY", "+RZ", "-RZ"}
GEOMETRY = Path(__file__).resolve().parents[2] / "hexvib" / "data" / "paper_geometry.toml"

Seed = tuple[Callable[[Path], Any], str, dict[str, bytes]]


class Seeds(dict):
    """The seed cases by name; a short repr keeps hypothesis' falsifying-example report short."""

    def __repr__(self) -> str:
        return f"<{len(self)} seed cases>"


def _record() -> Record:
    """256 samples of a closed pod under periodic random force, with sensor metadata."""
    pod = ModalModel.from_stiffness(f_n=[2546.0], zeta=[0.033], k=[2.5e8])
    rec = periodic_random_record(pod, fs=16384, n_periods=2, period_samples=128,
                                 band=(0, 6400), force_rms=0.2, rng=3)
    force, acc = rec.channels
    channels = (Channel(force.name, force.quantity, force.unit, 2.25e-3, 1, "+Z"),
                Channel(acc.name, acc.quantity, acc.unit, 0.0102, 2, "+Z"))
    return Record(np.array(rec.samples), rec.fs, channels, pod_length=0.7602)


def _csv_text(record: Record, header: bool) -> str:
    lines = ["# fs: 16384 Hz", "# pod_length: 760.2 mm",
             "# channel force: quantity=force; sensitivity=2.25 mV/N; node=1; direction=+Z",
             "# channel acc: sensitivity=100 mV/g; node=2; direction=+Z",
             "# test: closed pod"] if header else []
    lines.append("time [s],force [N],acc [g]")
    for i in range(record.n_samples):
        lines.append(f"{i / record.fs!r},{float(record.samples[0, i])!r},"
                     f"{float(record.samples[1, i]) / 9.80665!r}")
    return "\n".join(lines) + "\n"


def _frf(record: Record) -> FRF:
    return estimate_frf(record, window="rect", nperseg=128)


@pytest.fixture(scope="module")
def seeds(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Seed]:
    """Small seed files of every reader: ``name -> (reader, main file, {file: bytes})``."""
    folder = tmp_path_factory.mktemp("fuzz_seeds")
    record = _record()
    frf = _frf(record)

    def files(*names: str) -> dict[str, bytes]:
        return {name: (folder / name).read_bytes() for name in names}

    write_uff_record(record, folder / "rec.uff")
    write_uff_record(record, folder / "rec_58b.uff", binary=True)
    (folder / "rec.csv").write_text(_csv_text(record, header=True))
    (folder / "side.csv").write_text(_csv_text(record, header=False))
    (folder / "side.csv.json").write_text(json.dumps({
        "fs": "16384 Hz", "pod_length": "0.7602 m",
        "channels": {"acc": {"sensitivity": "100 mV/g", "node": 2, "direction": "+Z"}},
        "metadata": {"test": "closed pod"}}, indent=2))
    write_npy_record(record, folder / "rec.npy")
    write_uff_frf(frf, folder / "frf.uff")
    write_csv_frf(frf, folder / "frf.csv")
    write_podtable_csv(PodTable.paper_table1(), folder / "pods.csv")
    (folder / "geometry.toml").write_bytes(GEOMETRY.read_bytes())
    return Seeds({
        "uff_ascii": (read_record, "rec.uff", files("rec.uff")),
        "uff_58b": (read_record, "rec_58b.uff", files("rec_58b.uff")),
        "csv_header": (read_record, "rec.csv", files("rec.csv")),
        "csv_sidecar": (read_record, "side.csv", files("side.csv", "side.csv.json")),
        "npy": (read_record, "rec.npy", files("rec.npy", "rec.npy.json")),
        "frf_uff": (read_frf, "frf.uff", files("frf.uff")),
        "frf_csv": (read_frf, "frf.csv", files("frf.csv")),
        "podtable": (read_podtable_csv, "pods.csv", files("pods.csv")),
        "geometry": (HexapodGeometry.from_file, "geometry.toml", files("geometry.toml")),
    })


class Mutated(bytes):
    """Mutated file content whose repr is the mutation (hypothesis prints it on a failure)."""

    description = ""

    def __repr__(self) -> str:
        return self.description


def _mutated(description: str, content: bytes) -> Mutated:
    result = Mutated(content)
    result.description = description
    return result


@st.composite
def mutations(draw: st.DrawFn, data: bytes) -> Mutated:
    """One byte-level mutation of ``data``, described by its repr."""
    kind = draw(st.sampled_from(("flip", "insert", "delete", "truncate", "non_utf8", "crlf",
                                 "duplicate_line", "empty")))
    pos = draw(st.integers(0, max(0, len(data) - 1)))
    if kind == "flip":
        mask = draw(st.integers(1, 255))
        flipped = data[:pos] + bytes([data[pos] ^ mask]) + data[pos + 1:]
        return _mutated(f"byte {pos} ^= {mask:#x}", flipped)
    if kind in ("insert", "non_utf8"):
        tokens = (b"-", b",", b"\n", b"nan", b"1e308", b"\x00", b"#", b"=", b'"', b"[",
                  b"-1e200", b"inf", b";") if kind == "insert" else (
                  b"\xe9", b"\xff", b"\x80", b"\xc3(", b"\xed\xa0\x80")
        token = draw(st.sampled_from(tokens) | st.binary(min_size=1, max_size=6)
                     if kind == "insert" else st.sampled_from(tokens))
        return _mutated(f"insert {token!r} at {pos}", data[:pos] + token + data[pos:])
    if kind == "delete":
        size = draw(st.integers(1, 24))
        return _mutated(f"delete {size} bytes at {pos}", data[:pos] + data[pos + size:])
    if kind == "truncate":
        return _mutated(f"truncate at byte {pos}", data[:pos])
    if kind == "crlf":
        return _mutated("CRLF line ends", data.replace(b"\n", b"\r\n"))
    if kind == "empty":
        return _mutated("empty file", b"")
    lines = data.splitlines(keepends=True)
    line = draw(st.integers(0, max(0, len(lines) - 1)))
    return _mutated(f"duplicate line {line}", b"".join(lines[:line + 1] + lines[line:]))


def _check_read(obj: Any) -> None:
    """A successful read holds finite numbers and valid metadata."""
    if isinstance(obj, Record):
        assert np.all(np.isfinite(obj.samples)), "non-finite samples accepted"
        assert math.isfinite(obj.fs) and obj.fs > 0, f"fs {obj.fs!r} accepted"
        assert obj.n_samples >= 2, f"record of {obj.n_samples} samples accepted"
        assert all(ch.direction in DIRECTIONS for ch in obj.channels)
    elif isinstance(obj, FRF):
        assert np.all(np.isfinite(obj.values)), "non-finite FRF accepted"
        assert obj.freq.size >= 2, f"FRF of {obj.freq.size} lines accepted"
        if obj.coherence is not None:
            assert np.all((obj.coherence >= 0) & (obj.coherence <= 1 + 1e-9)), \
                "coherence outside [0, 1] accepted"
    elif isinstance(obj, PodTable):
        for values in (obj.pod_length, obj.k_t, obj.c_t):
            assert np.all(np.isfinite(values)), "non-finite pod table accepted"
        assert np.all(obj.k_t > 0) and np.all(obj.pod_length > 0)
    elif isinstance(obj, HexapodGeometry):
        assert np.all(np.isfinite(obj.base_joints)) and np.all(np.isfinite(obj.platform_joints))
        for low, high in (obj.pod_length_range, obj.stroke_x, obj.stroke_y, obj.stroke_z,
                          obj.payload_mass_range):
            assert math.isfinite(low) and math.isfinite(high) and low < high


def _read_case(seed: Seed, target: str, content: bytes | None) -> None:
    """Write the seed's files with ``target`` replaced by ``content`` (None: a folder), read."""
    reader, main, files = seed
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for name, data in files.items():
            if name == target and content is None:
                (folder / name).mkdir()
            else:
                (folder / name).write_bytes(content if name == target else data)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ModalidWarning)
            try:
                obj = reader(folder / main)
            except (ModalidError, HexvibError) as err:
                message = str(err)
            else:
                _check_read(obj)
                return
    assert any(name in message for name in files), f"typed error does not name the file: {message}"


SEED_NAMES = ("uff_ascii", "uff_58b", "csv_header", "csv_sidecar", "npy", "frf_uff", "frf_csv",
              "podtable", "geometry")


@pytest.mark.parametrize("name", SEED_NAMES)
def test_seed_reads_cleanly(seeds, name):
    """The unmutated seeds read, so a failure below comes from the mutation."""
    _, main, files = seeds[name]
    _read_case(seeds[name], main, files[main])


@pytest.mark.parametrize("name", SEED_NAMES)
@FUZZ
@given(data=st.data())
def test_mutated_file_reads_or_raises_typed_error_naming_it(seeds, name, data):
    files = seeds[name][2]
    target = data.draw(st.sampled_from(sorted(files)), label="file")
    content = data.draw(mutations(files[target]), label="mutation")
    _read_case(seeds[name], target, content)


@pytest.mark.parametrize("name", SEED_NAMES)
def test_folder_in_place_of_a_file_is_a_typed_error(seeds, name):
    for target in seeds[name][2]:
        _read_case(seeds[name], target, None)


WRONG_JSON = (5, True, "x", [1, 2], {"a": 1}, -1, 0, 1e308, -1e200, "", [], None, "bogus",
              "-1 m", "0 Hz")


def _paths(node: Any, path: tuple = ()) -> list[tuple]:
    found = [path] if path else []
    if isinstance(node, dict):
        for key, value in node.items():
            if key != "metadata":
                found += _paths(value, (*path, key))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            found += _paths(value, (*path, index))
    return found


@pytest.mark.parametrize("name", ["csv_sidecar", "npy"])
@FUZZ
@given(data=st.data())
def test_sidecar_with_a_wrong_value_reads_or_raises_typed_error(seeds, name, data):
    _, main, files = seeds[name]
    sidecar = main + ".json"
    doc = json.loads(files[sidecar])
    path = data.draw(st.sampled_from(_paths(doc)), label="key")
    value = data.draw(st.sampled_from(WRONG_JSON), label="value")
    parent = doc
    for step in path[:-1]:
        parent = parent[step]
    parent[path[-1]] = value
    _read_case(seeds[name], sidecar, json.dumps(doc).encode())


@pytest.mark.slow
@pytest.mark.parametrize("name", SEED_NAMES)
@settings(FUZZ, max_examples=400)
@given(data=st.data())
def test_many_mutations_read_or_raise_typed_error(seeds, name, data):
    files = seeds[name][2]
    target = data.draw(st.sampled_from(sorted(files)), label="file")
    content = data.draw(mutations(files[target]), label="mutation")
    _read_case(seeds[name], target, content)
