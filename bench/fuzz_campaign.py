"""Mutation campaign: every reader, manifest, sidecar and pod table, and the command line.

Builds seed files of every input kind, mutates them (truncation, byte flips, insertions,
deletions, header and number edits, wrong types, huge / NaN values, non-UTF-8 bytes, CRLF,
empty files, folders in place of files, duplicated lines), reads each mutated input in a
worker process with a timeout, and classifies the outcome. Then runs a sample of command lines
(``modalid info / frf / fit / identify``, ``hexvib modes / harmonic / sweep / milling / map /
run``) with mutated files and bad arguments in subprocesses. The classes are defined in
``docs/fuzzing.md``.

Every input is a pure function of ``(--seed, index)``: ``--replay N`` rebuilds input ``N`` in
the output folder, and each distinct failure signature gets a reproducer folder there.

The exit status is 1 when any untyped exception, hang, crash, silently wrong read, traceback,
refusable input run with exit 0, multi-line error or unprefixed warning was found, so the
script can serve as a gate::

    python3 bench/fuzz_campaign.py --seed 1 --n 25000 --cli 400 --jobs 2 --out /tmp/fuzz
"""

from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")
os.environ.setdefault("MPLBACKEND", "Agg")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import multiprocessing as mp  # noqa: E402
import random  # noqa: E402
import re  # noqa: E402
import resource  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import traceback  # noqa: E402
import warnings  # noqa: E402
from collections import Counter, defaultdict  # noqa: E402
from collections.abc import Callable  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from multiprocessing.connection import wait  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from hexvib.errors import HexvibError  # noqa: E402
from hexvib.geometry import HexapodGeometry  # noqa: E402
from modalid.errors import ModalidError, ModalidWarning  # noqa: E402
from modalid.frf import FRF  # noqa: E402
from modalid.io import (  # noqa: E402
    read_frf,
    read_podtable_csv,
    read_record,
    write_csv_frf,
    write_csv_record,
    write_npy_record,
    write_podtable_csv,
    write_uff_frf,
    write_uff_record,
)
from modalid.manifest import Manifest, read_manifest  # noqa: E402
from modalid.podtable import PodTable  # noqa: E402
from modalid.records import Channel, Record  # noqa: E402

DATASETS = REPO / "datasets"
BUNDLED = DATASETS / "pod_campaign"

# -- outcome classes --------------------------------------------------------------------
VALID = "valid read"
NAMED = "typed error naming the file"
UNNAMED = "typed error, file not named"
UNTYPED = "untyped exception"
HANG = "hang"
CRASH = "worker crash"
SILENT = "silently wrong"
LINE_CUT = "line-boundary cut (allowed)"
SKIP_REPORTED = "set skipped and reported"
TEST_REFUSED = "one manifest test refused"
READER_CLASSES = (VALID, SKIP_REPORTED, TEST_REFUSED, NAMED, UNNAMED, UNTYPED, HANG, CRASH,
                  SILENT, LINE_CUT)
READER_GATE = (UNTYPED, HANG, CRASH, SILENT)

CLI_OK = "exit 0"
CLI_ERROR = "one-line error, exit 2"
CLI_PARTIAL = "partial run, exit 1"
CLI_TRACEBACK = "traceback"
CLI_REFUSE = "exit 0 on input that must be refused"
CLI_MULTILINE = "exit 2 but not one line"
CLI_STRAY = "exit 0 with unprefixed stderr"
CLI_OTHER = "other exit code"
CLI_HANG = "hang"
CLI_CLASSES = (CLI_OK, CLI_ERROR, CLI_PARTIAL, CLI_TRACEBACK, CLI_REFUSE, CLI_MULTILINE,
               CLI_STRAY, CLI_OTHER, CLI_HANG)
CLI_GATE = (CLI_TRACEBACK, CLI_REFUSE, CLI_MULTILINE, CLI_STRAY, CLI_OTHER, CLI_HANG)

PROJECT_ERRORS = (ModalidError, HexvibError)


# -- seeds ------------------------------------------------------------------------------
@dataclass(frozen=True)
class SeedFile:
    """One file of a seed case and how it may be edited."""

    name: str
    fmt: str                         # csv | uff | uffb | npy | toml | json
    header_end: int | None = None    # CSV: byte offset of the first data line
    row_format: bool = False         # one data row per line (CSV records, FRFs, pod tables)
    closed_schema: bool = False      # unknown keys / columns must be refused
    closed_header: bool = False      # CSV header keys form a closed set (FRF CSV)


@dataclass(frozen=True)
class Seed:
    """A seed case: the files of one input and the reader that reads it."""

    name: str
    reader: str                      # record | frf | manifest | podtable | geometry
    files: tuple[SeedFile, ...]
    weight: float = 1.0
    links: tuple[str, ...] = ()      # files the reader may open besides (records of a manifest)

    @property
    def main(self) -> SeedFile:
        return self.files[0]


def _small_record(n: int) -> Record:
    """First ``n`` samples of the bundled closed-pod record, with node / direction metadata."""
    full = read_record(BUNDLED / "pod_closed.uff")
    force, acc = full.channels
    channels = (
        Channel(force.name, force.quantity, force.unit, 2.25e-3, 1, "+Z"),
        Channel(acc.name, acc.quantity, acc.unit, 0.0101972, 2, "+Z"),
    )
    return Record(np.array(full.samples[:, :n]), full.fs, channels,
                  pod_length=full.pod_length, metadata={"test": "closed pod, run 3"})


def _fmt_number(value: float) -> str:
    return repr(float(value))


def _csv_header_text(record: Record) -> str:
    """A CSV record as the layout document shows it: header block, [N], [g], [mV] columns."""
    g = 9.80665
    force, acc = record.samples
    lines = [
        "# fs: 16384 Hz",
        "# pod_length: 760.2 mm",
        "# channel force: quantity=force; sensitivity=2.25 mV/N; node=1; direction=+Z",
        "# channel acc: sensitivity=100 mV/g; node=2; direction=+Z",
        "# channel acc_v: quantity=acceleration; sensitivity=100 mV/g; node=3; direction=-X",
        "# test: closed pod, run 3",
        "time [s],force [N],acc [g],acc_v [mV]",
    ]
    for i in range(record.n_samples):
        lines.append(",".join((
            _fmt_number(i / record.fs), _fmt_number(force[i]), _fmt_number(acc[i] / g),
            _fmt_number(100.0 * acc[i] / g))))
    return "\n".join(lines) + "\n"


def _csv_plain_text(record: Record) -> str:
    """Columns only (no header block): time, force [N], acc [g]."""
    g = 9.80665
    force, acc = record.samples
    lines = ["time [s],force [N],acc [g]"]
    for i in range(record.n_samples):
        lines.append(",".join((_fmt_number(i / record.fs), _fmt_number(force[i]),
                               _fmt_number(acc[i] / g))))
    return "\n".join(lines) + "\n"


_SIDECAR = {
    "fs": "16384 Hz",
    "pod_length": "0.7602 m",
    "channels": {
        "force": {"quantity": "force", "sensitivity": "2.25 mV/N", "node": 1,
                  "direction": "+Z"},
        "acc": {"sensitivity": "100 mV/g", "node": 2, "direction": "+Z"},
    },
    "metadata": {"test": "closed pod, run 3"},
}

_SIDECAR_TOML = """fs = "16384 Hz"
pod_length = "0.7602 m"

[channels.force]
quantity = "force"
sensitivity = "2.25 mV/N"
node = 1
direction = "+Z"

[channels.acc]
sensitivity = "100 mV/g"
node = 2
direction = "+Z"

[metadata]
test = "closed pod, run 3"
"""

_MANIFEST_B = """# a second manifest: df, pod_length in metres, force-exponential window, lscf
[campaign]
name = "fuzz_b"
description = "other keys of the schema"

[defaults]
force = "force"
response = "acc"
estimator = "H2"
window = "hann"
df = 16.0
overlap = 0.5
method = "circle"

[[test]]
id = "closed"
record = "pod_closed.uff"
pod_length = 0.7602
band = [2150.0, 2950.0]

[[test]]
id = "open"
label = "completely open"
record = "pod_open.uff"
pod_length_mm = 968.9
band = [2000.0, 2750.0]
window = "force-exponential"
exp_decay = 20.0
method = "lscf"
"""


def _data_offset(data: bytes) -> int:
    """Byte offset of the first line after the CSV column row (the header block's end)."""
    offset = 0
    for line in data.splitlines(keepends=True):
        offset += len(line)
        if not line.startswith(b"#"):
            return offset
    return offset


def build_seeds(folder: Path) -> list[Seed]:
    """Write the seed files into ``folder`` and return the seed cases (deterministic)."""
    folder.mkdir(parents=True, exist_ok=True)
    small = _small_record(256)
    seeds: list[Seed] = []

    def put(name: str, content: bytes | str) -> Path:
        path = folder / name
        path.write_bytes(content.encode() if isinstance(content, str) else content)
        return path

    def csv_file(name: str, closed: bool = False, closed_header: bool = False) -> SeedFile:
        data = (folder / name).read_bytes()
        return SeedFile(name, "csv", header_end=_data_offset(data), row_format=True,
                        closed_schema=closed, closed_header=closed_header)

    # UFF records: the bundled binary 58b, an ASCII copy of it, short binary and ASCII ones
    shutil.copyfile(BUNDLED / "pod_closed.uff", folder / "bundled_58b.uff")
    seeds.append(Seed("uff_bundled_58b", "record", (SeedFile("bundled_58b.uff", "uffb"),), 0.5))
    write_uff_record(read_record(BUNDLED / "pod_closed.uff"), folder / "bundled_ascii.uff")
    seeds.append(Seed("uff_bundled_ascii", "record", (SeedFile("bundled_ascii.uff", "uff"),),
                      0.25))
    write_uff_record(small, folder / "small_58b.uff", binary=True)
    seeds.append(Seed("uff_small_58b", "record", (SeedFile("small_58b.uff", "uffb"),)))
    write_uff_record(small, folder / "small_ascii.uff")
    seeds.append(Seed("uff_small_ascii", "record", (SeedFile("small_ascii.uff", "uff"),), 1.5))

    # CSV records: header block (three units, sensitivities), the project's writer, sidecars
    put("rec_header.csv", _csv_header_text(small))
    seeds.append(Seed("csv_header", "record", (csv_file("rec_header.csv"),), 1.5))
    write_csv_record(small, folder / "rec_written.csv", time_column=False)
    seeds.append(Seed("csv_written", "record", (csv_file("rec_written.csv"),)))
    put("rec_json.csv", _csv_plain_text(small))
    put("rec_json.csv.json", json.dumps(_SIDECAR, indent=2) + "\n")
    seeds.append(Seed("csv_sidecar_json", "record", (
        csv_file("rec_json.csv"), SeedFile("rec_json.csv.json", "json", closed_schema=True))))
    put("rec_toml.csv", _csv_plain_text(small))
    put("rec_toml.csv.toml", _SIDECAR_TOML)
    seeds.append(Seed("csv_sidecar_toml", "record", (
        csv_file("rec_toml.csv"), SeedFile("rec_toml.csv.toml", "toml", closed_schema=True))))

    # .npy records: the project's writer (float64 SI) and a float32 samples-first in g / mV
    write_npy_record(small, folder / "rec_written.npy")
    seeds.append(Seed("npy_written", "record", (
        SeedFile("rec_written.npy", "npy"),
        SeedFile("rec_written.npy.json", "json", closed_schema=True))))
    g = 9.80665
    raw = np.stack([small.samples[0], 100.0 * small.samples[1] / g], axis=1).astype(np.float32)
    np.save(folder / "rec_f32.npy", raw)
    put("rec_f32.npy.json", json.dumps({
        "fs": "16.384 kHz", "layout": "samples_first", "pod_length": "760.2 mm",
        "channels": [{"name": "force", "quantity": "force", "unit": "N", "node": 1,
                      "direction": "+Z"},
                     {"name": "acc", "unit": "mV", "sensitivity": "100 mV/g"}],
        "metadata": {"test": "float32"}}, indent=2) + "\n")
    seeds.append(Seed("npy_f32_sidecar", "record", (
        SeedFile("rec_f32.npy", "npy"),
        SeedFile("rec_f32.npy.json", "json", closed_schema=True))))

    # FRFs: `modalid frf` output (UFF), its band as CSV re/im and mag/phase, binary UFF FRF
    frf_path = folder / "frf_cli.uff"
    subprocess.run([sys.executable, "-m", "modalid.cli", "frf", str(BUNDLED / "pod_closed.uff"),
                    "-o", str(frf_path), "--window", "rect", "--nperseg", "1024"],
                   check=True, capture_output=True, env=_child_env())
    seeds.append(Seed("frf_uff_cli", "frf", (SeedFile("frf_cli.uff", "uff"),)))
    frf = read_frf(frf_path)
    band = frf.band(1500.0, 3500.0)
    write_csv_frf(band, folder / "frf_reim.csv")
    seeds.append(Seed("frf_csv_reim", "frf", (csv_file("frf_reim.csv", closed_header=True),)))
    write_csv_frf(band, folder / "frf_magphase.csv", form="magphase")
    seeds.append(Seed("frf_csv_magphase", "frf",
                      (csv_file("frf_magphase.csv", closed_header=True),), 0.5))
    write_uff_frf(band, folder / "frf_58b.uff", binary=True)
    seeds.append(Seed("frf_uff_58b", "frf", (SeedFile("frf_58b.uff", "uffb"),), 0.5))
    # an analyser's ASCII export (SignalCalc style, Latin-1): header of 5 lines, then rows
    from modalid.io.ascii_frf import write_ascii_frf

    export = write_ascii_frf(band, folder / "frf_export.txt").read_bytes()
    seeds.append(Seed("frf_ascii_export", "frf", (SeedFile(
        "frf_export.txt", "csv", header_end=sum(len(line) for line in
                                                export.splitlines(keepends=True)[:5]),
        row_format=True),), 0.5))

    # manifests (TOML): the bundled one and one with the other keys; records linked beside
    for name in ("pod_closed.uff", "pod_semi_open.uff", "pod_open.uff"):
        (folder / name).unlink(missing_ok=True)
        (folder / name).symlink_to(BUNDLED / name)
    links = ("pod_closed.uff", "pod_semi_open.uff", "pod_open.uff")
    shutil.copyfile(BUNDLED / "manifest.toml", folder / "manifest.toml")
    seeds.append(Seed("manifest_bundled", "manifest",
                      (SeedFile("manifest.toml", "toml", closed_schema=True),), 1.5, links))
    put("manifest_b.toml", _MANIFEST_B)
    seeds.append(Seed("manifest_other_keys", "manifest",
                      (SeedFile("manifest_b.toml", "toml", closed_schema=True),), 1.0, links))

    # pod tables: the paper's Table 1 and a written one with *_std columns
    shutil.copyfile(DATASETS / "paper_table1.csv", folder / "paper_table1.csv")
    seeds.append(Seed("podtable_paper", "podtable", (csv_file("paper_table1.csv", True),)))
    table = PodTable.paper_table1()
    std = table.k_t * 0.02
    write_podtable_csv(PodTable(
        table.pod_length, table.k_t, table.c_t, f_n=table.f_n, zeta=table.zeta,
        f_n_std=table.f_n * 0.001, zeta_std=table.zeta * 0.05, k_t_std=std,
        c_t_std=table.c_t * 0.05, labels=table.labels), folder / "podtable_std.csv")
    seeds.append(Seed("podtable_std", "podtable", (csv_file("podtable_std.csv", True),)))

    # hexvib geometry files: the bundled TOML and its JSON form
    shutil.copyfile(REPO / "hexvib" / "data" / "paper_geometry.toml", folder / "geometry.toml")
    seeds.append(Seed("geometry_toml", "geometry",
                      (SeedFile("geometry.toml", "toml", closed_schema=True),)))
    put("geometry.json", json.dumps(HexapodGeometry.paper().to_dict(), indent=2) + "\n")
    seeds.append(Seed("geometry_json", "geometry",
                      (SeedFile("geometry.json", "json", closed_schema=True),), 0.5))
    return seeds


def _child_env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [str(REPO), *([env["PYTHONPATH"]] if env.get("PYTHONPATH") else [])])
    env["MPLBACKEND"] = "Agg"
    return env


# -- mutations --------------------------------------------------------------------------
@dataclass
class Mutation:
    """What was done to which file; ``lo`` / ``hi`` bound the touched bytes of the original."""

    kind: str
    target: str
    detail: str = ""
    lo: int = 0
    hi: int = 0
    data: bytes | None = None        # new content (None: a folder replaces the file)
    info: dict[str, Any] = field(default_factory=dict)


_NUMBER = re.compile(rb"(?<![A-Za-z_])[-+]?(?:\d+\.?\d*|\.\d+)(?:[eEdD][-+]?\d+)?")
_INSERTS = (b"-", b"e", b",", b"\n", b";", b"=", b"#", b"[", b"]", b'"', b"'", b" ", b"\t",
            b"\x00", b"nan", b"inf", b"1e308", b"-1e200", b",,", b"\r", b"\xef\xbb\xbf",
            b"# fs: 1 Hz\n", b"0.0,1.0\n", b"{", b"}", b"\\", b"58", b"-1\n")
_NON_UTF8 = (b"\xe9", b"\xff", b"\xfe\xff", b"\x80", b"\xc3", b"\xed\xa0\x80", b"\xf5\x80")
_NUMBER_EDITS = (
    ("zero", lambda v: b"0"), ("negative", lambda v: b"-" + v.lstrip(b"+-")),
    ("minus_one", lambda v: b"-1"), ("scale_up", lambda v: v + b"0"),
    ("huge", lambda v: b"1e308"), ("huge_negative", lambda v: b"-1e200"),
    ("tiny", lambda v: b"1e-300"), ("nan", lambda v: b"nan"), ("inf", lambda v: b"inf"),
    ("negative_inf", lambda v: b"-inf"), ("empty", lambda v: b""), ("garbage", lambda v: b"abc"),
    ("plus_one", lambda v: _plus_one(v)), ("dataset_59", lambda v: b"59"),
    ("dataset_15", lambda v: b"15"), ("dataset_2411", lambda v: b"2411"),
    ("big_int", lambda v: b"2000000000"), ("float_for_int", lambda v: v + b".5"),
)
_WRONG_VALUES_TOML = ("5", "true", '"x"', "[1, 2]", "{ a = 1 }", "-1", "0", "1e308", "-1e200",
                      "nan", "inf", '""', "[]", "1.0", "1.5", '"furlong"', '"H7"', "[0.0]",
                      "[3000.0, 2000.0]", "-0.1", '"abc"')
_WRONG_VALUES_JSON: tuple[Any, ...] = (5, True, "x", [1, 2], {"a": 1}, -1, 0, 1e308, -1e200,
                                       float("nan"), float("inf"), "", [], None, "abc",
                                       "-1 m", "0 Hz", "bogus", 1.5)


def _plus_one(value: bytes) -> bytes:
    try:
        return str(int(value) + 1).encode()
    except ValueError:
        return value + b"1"


def _lines(data: bytes) -> list[tuple[int, int]]:
    """``(start, end)`` of every line (end after its newline)."""
    spans, start = [], 0
    for line in data.splitlines(keepends=True):
        spans.append((start, start + len(line)))
        start += len(line)
    return spans


def _text_spans(data: bytes, fmt: str) -> list[tuple[int, int]]:
    """Lines that are text (for binary 58b: the header lines, not the binary blocks)."""
    if fmt == "npy":
        if len(data) < 10:
            return [(0, len(data))]
        size = int.from_bytes(data[8:10], "little")
        return [(10, min(len(data), 10 + size))]
    if fmt != "uffb":
        return _lines(data)
    spans: list[tuple[int, int]] = []
    for match in re.finditer(rb"(?m)^ {0,6}58b[^\n]*\n", data):
        start = match.start()
        pos = start
        for _ in range(12):
            end = data.find(b"\n", pos)
            if end < 0:
                break
            spans.append((pos, end + 1))
            pos = end + 1
    for match in re.finditer(rb"(?m)^ {4}-1\n", data):
        spans.append((match.start(), match.end()))
    return sorted(set(spans)) or [(0, len(data))]


def _pick_span(rng: random.Random, data: bytes, sf: SeedFile) -> tuple[int, int]:
    spans = _text_spans(data, sf.fmt)
    if sf.header_end is not None and rng.random() < 0.6:
        head = [s for s in spans if s[1] <= sf.header_end]
        if head:
            return rng.choice(head)
    return rng.choice(spans)


def _byte_position(rng: random.Random, data: bytes, sf: SeedFile) -> int:
    if not data:
        return 0
    if rng.random() < 0.5:
        lo, hi = _pick_span(rng, data, sf)
        return rng.randrange(lo, max(lo + 1, hi))
    return rng.randrange(len(data))


def _replace(data: bytes, lo: int, hi: int, new: bytes) -> bytes:
    return data[:lo] + new + data[hi:]


def _mutate_bytes(kind: str, rng: random.Random, data: bytes, sf: SeedFile) -> Mutation:
    """One mutation of ``kind`` of a file's bytes."""
    m = Mutation(kind, sf.name)
    if kind == "truncate_byte":
        cut = rng.randrange(0, max(1, len(data)))
        boundary = (cut == 0 or data[cut - 1:cut] == b"\n"
                    or data[cut:cut + 1] in (b"\n", b"\r"))
        if boundary:
            m.kind = "truncate_line"
        m.lo, m.hi, m.detail, m.data = cut, len(data), f"cut at byte {cut} of {len(data)}", \
            data[:cut]
        m.info["cut"] = cut
    elif kind == "truncate_line":
        ends = [end for _, end in _lines(data)][:-1] or [0]
        cut = rng.choice(ends)
        m.lo, m.hi, m.data = cut, len(data), data[:cut]
        m.detail = f"cut after line {data.count(10, 0, cut)} (byte {cut} of {len(data)})"
        m.info["cut"] = cut
    elif kind == "flip":
        new = bytearray(data)
        spots = sorted(_byte_position(rng, data, sf) for _ in range(rng.randint(1, 4)))
        for pos in spots:
            if pos < len(new):
                new[pos] ^= rng.randint(1, 255)
        m.lo, m.hi, m.data = spots[0], spots[-1] + 1, bytes(new)
        m.detail = f"flipped bytes at {spots}"
    elif kind == "insert":
        pos = _byte_position(rng, data, sf)
        token = rng.choice(_INSERTS) if rng.random() < 0.7 else bytes(
            rng.randrange(256) for _ in range(rng.randint(1, 8)))
        m.lo, m.hi, m.data = pos, pos, _replace(data, pos, pos, token)
        m.detail = f"inserted {token!r} at byte {pos}"
    elif kind == "delete":
        pos = _byte_position(rng, data, sf)
        size = rng.randint(1, 32)
        m.lo, m.hi, m.data = pos, min(len(data), pos + size), _replace(data, pos, pos + size, b"")
        m.detail = f"deleted bytes {pos}..{pos + size}"
    elif kind in ("line_delete", "line_duplicate"):
        lo, hi = _pick_span(rng, data, sf)
        line = data[lo:hi]
        m.info["data_line"] = sf.header_end is not None and lo >= sf.header_end
        if kind == "line_delete":
            m.data = _replace(data, lo, hi, b"")
        else:
            m.data = _replace(data, hi, hi, line if line.endswith(b"\n") else b"\n" + line)
        m.lo, m.hi = lo, hi
        m.detail = f"{kind.replace('_', ' ')} at byte {lo}: {line[:60]!r}"
    elif kind == "number_edit":
        spots = []
        for _ in range(8):
            lo, hi = _pick_span(rng, data, sf)
            spots = [(lo + a.start(), lo + a.end()) for a in _NUMBER.finditer(data[lo:hi])]
            if spots:
                break
        if not spots:
            return _mutate_bytes("flip", rng, data, sf)
        a, b = rng.choice(spots)
        label, edit = rng.choice(_NUMBER_EDITS)
        new = edit(data[a:b])
        m.kind = f"number_{label}"
        m.lo, m.hi, m.data = a, b, _replace(data, a, b, new)
        m.detail = f"number {data[a:b]!r} at byte {a} -> {new!r}"
    elif kind == "key_rename":
        return _rename_key(rng, data, sf, m)
    elif kind == "non_utf8":
        token = rng.choice(_NON_UTF8)
        if sf.header_end and rng.random() < 0.5:
            pos = data.find(b"\n")
            token = b"# note: caf" + token + b"\n"
            pos = 0 if pos < 0 else pos + 1
        else:
            pos = _byte_position(rng, data, sf)
        m.lo, m.hi, m.data = pos, pos, _replace(data, pos, pos, token)
        m.detail = f"inserted {token!r} at byte {pos}"
    elif kind == "crlf":
        if sf.fmt == "uffb":
            new = bytearray()
            last = 0
            for lo, hi in _text_spans(data, sf.fmt):
                new += data[last:lo] + data[lo:hi].replace(b"\n", b"\r\n")
                last = hi
            m.data = bytes(new + data[last:])
        else:
            m.data = data.replace(b"\r\n", b"\n").replace(b"\n", b"\r\n")
        m.lo, m.hi, m.detail = 0, len(data), "line ends -> CRLF"
    elif kind == "empty":
        m.lo, m.hi, m.data, m.detail = 0, len(data), b"", "emptied"
    elif kind == "folder":
        m.lo, m.hi, m.data, m.detail = 0, len(data), None, "a folder in place of the file"
    elif kind == "wrong_type":
        return _wrong_type(rng, data, sf, m)
    else:
        raise ValueError(kind)
    return m


_TOML_KEY = re.compile(rb"(?m)^(\s*)([A-Za-z_][\w.-]*)(\s*=\s*)([^\n#]*?)(\s*(?:#[^\n]*)?)$")
_TOML_TABLE = re.compile(rb"(?m)^(\s*\[\[?)([^\]\n]+)(\]\]?)")
_CHANNEL_LINES = (b"channel", b"output", b"input")
_CSV_KEY = re.compile(rb"(?m)^(#\s*)([A-Za-z_][\w ]*?)(\s*:)")


def _free_form(data: bytes, pos: int) -> bool:
    """Whether ``pos`` of a TOML text lies in its free-form ``[metadata]`` table."""
    tables = [t for t in _TOML_TABLE.finditer(data) if t.start() <= pos]
    return bool(tables) and tables[-1].group(2).strip().startswith(b"metadata")


def _rename_key(rng: random.Random, data: bytes, sf: SeedFile, m: Mutation) -> Mutation:
    renames = (lambda k: k + b"x", lambda k: k[:-1],
               lambda k: k[:1] + k[2:] if len(k) > 2 else k + b"_")
    rename = rng.choice(renames)
    if sf.fmt == "json":
        return _wrong_type(rng, data, sf, m, rename=rename)
    if sf.fmt == "toml":
        spots = [(t.start(2), t.end(2), True) for t in _TOML_TABLE.finditer(data)]
        spots += [(k.start(2), k.end(2), False) for k in _TOML_KEY.finditer(data)]
        spots = [s for s in spots if s[2] or not _free_form(data, s[0])]
        spots = [s for s in spots if not data[s[0]:s[1]].strip().startswith(b"metadata")]
    elif sf.fmt == "csv" and sf.closed_schema:
        header = data[:sf.header_end or 0].splitlines(keepends=True)[-1:] or [b""]
        start = (sf.header_end or 0) - len(header[0])
        spots = [(start + c.start(1), start + c.end(1), False)
                 for c in re.finditer(rb"([A-Za-z_][\w -]*?) *(?:\[|,|\n|$)", header[0])]
    elif sf.fmt == "csv":
        spots = [(k.start(2), k.end(2), False) for k in _CSV_KEY.finditer(data[:sf.header_end])]
    else:
        spots = []
    if not spots:
        return _mutate_bytes("flip", rng, data, sf)
    a, b, _ = rng.choice(spots)
    old = data[a:b]
    new = rename(old)
    m.lo, m.hi, m.data = a, b, _replace(data, a, b, new)
    m.detail = f"key {old!r} renamed {new!r}"
    m.info["renamed"] = old.decode("utf-8", "replace")
    return m


def _json_paths(node: Any, path: tuple = ()) -> list[tuple]:
    found = [path] if path else []
    if isinstance(node, dict):
        for key, value in node.items():
            found += _json_paths(value, (*path, key))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            found += _json_paths(value, (*path, index))
    return found


def _wrong_type(rng: random.Random, data: bytes, sf: SeedFile, m: Mutation,
                rename: Callable[[bytes], bytes] | None = None) -> Mutation:
    """A value replaced by one of another type or out of range (or a key renamed, JSON)."""
    if sf.fmt == "json":
        try:
            doc = json.loads(data)
        except ValueError:
            return _mutate_bytes("flip", rng, data, sf)
        paths = [p for p in _json_paths(doc) if "metadata" not in p]
        if rename is not None:
            paths = [p for p in paths if isinstance(p[-1], str)]
        if not paths:
            return _mutate_bytes("flip", rng, data, sf)
        path = rng.choice(paths)
        parent = doc
        for step in path[:-1]:
            parent = parent[step]
        if rename is not None:
            new_key = rename(path[-1].encode()).decode()
            parent[new_key] = parent.pop(path[-1])
            m.detail = f"key {'/'.join(map(str, path))} renamed {new_key!r}"
            m.info["renamed"] = path[-1]
        else:
            value = rng.choice(_WRONG_VALUES_JSON)
            parent[path[-1]] = value
            m.detail = f"{'/'.join(map(str, path))} = {json.dumps(value)}"
        m.data = (json.dumps(doc, indent=2) + "\n").encode()
        m.lo, m.hi = 0, len(data)
        return m
    if sf.fmt == "toml":
        keys = list(_TOML_KEY.finditer(data))
        if not keys:
            return _mutate_bytes("flip", rng, data, sf)
        key = rng.choice(keys)
        value = rng.choice(_WRONG_VALUES_TOML).encode()
        m.lo, m.hi = key.start(4), key.end(4)
        m.data = _replace(data, m.lo, m.hi, value)
        m.detail = f"{key.group(2).decode()} = {value.decode()} (was {key.group(4).decode()})"
        return m
    if sf.fmt == "csv" and sf.header_end:
        keys = list(_CSV_KEY.finditer(data[:sf.header_end]))
        if keys:
            key = rng.choice(keys)
            end = data.find(b"\n", key.end())
            value = rng.choice((b" -1 m", b" bogus", b" 0 Hz", b" 1e308", b" nan", b"",
                                b" 5; 6", b" quantity=bogus", b" 1e-300 Hz", b" -16384 Hz"))
            m.lo, m.hi = key.end(), end
            m.data = _replace(data, key.end(), end, value)
            m.detail = f"header {key.group(2).decode()}:{value.decode()}"
            m.info["channel_line"] = (key.group(2).split(b" ")[0] in _CHANNEL_LINES
                                      and b"=" not in value and bool(value.strip()))
            return m
    return _mutate_bytes("number_edit", rng, data, sf)


_KINDS = (("truncate_byte", 6), ("truncate_line", 3), ("flip", 10), ("insert", 8),
          ("delete", 6), ("line_delete", 4), ("line_duplicate", 3), ("number_edit", 16),
          ("key_rename", 6), ("wrong_type", 8), ("non_utf8", 5), ("crlf", 2), ("empty", 1),
          ("folder", 1))


def make_case(seed_value: int, index: int, seeds: list[Seed], seed_data: dict[str, bytes]
              ) -> tuple[Seed, Mutation]:
    """The seed and mutation of input ``index`` (a pure function of its arguments)."""
    rng = random.Random(f"fuzz:{seed_value}:{index}")
    seed = rng.choices(seeds, weights=[s.weight for s in seeds])[0]
    sf = seed.main if len(seed.files) == 1 or rng.random() < 0.6 else rng.choice(seed.files[1:])
    kind = rng.choices([k for k, _ in _KINDS], weights=[w for _, w in _KINDS])[0]
    if kind in ("key_rename", "wrong_type") and sf.fmt in ("uff", "uffb", "npy"):
        kind = "number_edit"
    data = seed_data[sf.name]
    mutation = _mutate_bytes(kind, rng, data, sf)
    if mutation.data is not None and mutation.data == data:
        mutation.info["unchanged"] = True
    return seed, mutation


def write_case(folder: Path, seed: Seed, mutation: Mutation, seed_folder: Path) -> Path:
    """Lay out the case in ``folder`` (emptied first); returns the path the reader opens."""
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    for sf in seed.files:
        target = folder / sf.name
        if sf.name == mutation.target:
            if mutation.data is None:
                target.mkdir()
            else:
                target.write_bytes(mutation.data)
        else:
            shutil.copyfile(seed_folder / sf.name, target)
    for link in seed.links:
        (folder / link).symlink_to((seed_folder / link).resolve())
    return folder / seed.main.name


# -- reading and fingerprints ------------------------------------------------------------
READERS: dict[str, Callable[[Path], Any]] = {
    "record": read_record,
    "frf": read_frf,
    "manifest": read_manifest,
    "podtable": read_podtable_csv,
    "geometry": HexapodGeometry.from_file,
}


def _finite(*arrays: Any) -> bool:
    return all(bool(np.all(np.isfinite(np.asarray(a, dtype=np.complex128)))) for a in arrays
               if a is not None)


def _channel_key(ch: Channel) -> tuple:
    return (ch.name, ch.quantity.value, ch.unit, ch.sensitivity, ch.node, ch.direction)


def fingerprint(obj: Any) -> dict[str, Any]:
    """What a read must preserve: structure (counts), metadata and validity facts."""
    if isinstance(obj, Record):
        return {"kind": "record", "n_struct": len(obj.channels), "n_rows": obj.n_samples,
                "meta": (tuple(_channel_key(c) for c in obj.channels), obj.fs, obj.pod_length),
                "problems": _record_problems(obj), "skipped": _n_skipped(obj)}
    if isinstance(obj, FRF):
        return {"kind": "frf",
                "n_struct": (len(obj.outputs), len(obj.inputs), obj.coherence is not None),
                "n_rows": int(obj.freq.size),
                "meta": (tuple(_channel_key(c) for c in obj.outputs),
                         tuple(_channel_key(c) for c in obj.inputs), obj.quantity.value,
                         obj.estimator),
                "problems": _frf_problems(obj), "skipped": _n_skipped(obj)}
    if isinstance(obj, Manifest):
        return {"kind": "manifest", "n_struct": len(obj.tests), "n_rows": len(obj.tests),
                "meta": (obj.name, tuple((t.id, t.record.name, t.pod_length,
                                          tuple(sorted(map(str, t.settings.items()))))
                                         for t in obj.tests)),
                "problems": _manifest_problems(obj),
                "test_errors": tuple(t.error for t in obj.tests if t.error is not None)}
    if isinstance(obj, PodTable):
        columns = (obj.f_n, obj.zeta, obj.f_n_std, obj.zeta_std, obj.k_t_std, obj.c_t_std)
        return {"kind": "podtable", "n_struct": tuple(c is not None for c in columns),
                "n_rows": len(obj.pod_length), "meta": tuple(obj.labels or ()),
                "problems": _podtable_problems(obj)}
    if isinstance(obj, HexapodGeometry):
        return {"kind": "geometry", "n_struct": 6, "n_rows": 6, "meta": obj.name,
                "problems": _geometry_problems(obj)}
    return {"kind": type(obj).__name__, "n_struct": 0, "n_rows": 0, "meta": None,
            "problems": [f"reader returned a {type(obj).__name__}"]}


def _n_skipped(obj: Record | FRF) -> int:
    """Number of sets the reader skipped and listed in the provenance (UFF files)."""
    return len(obj.source.skipped) if obj.source is not None else 0


_DIRECTIONS = {None, "+X", "-X", "+Y", "-Y", "+Z", "-Z", "+RX", "-RX", "+RY", "-RY", "+RZ",
               "-RZ"}


def _channel_problems(channels: tuple[Channel, ...]) -> list[str]:
    problems = []
    for ch in channels:
        if ch.direction not in _DIRECTIONS:
            problems.append(f"channel {ch.name}: direction {ch.direction!r} accepted")
        if ch.name in ("None", "True", "False") or ch.name[:1] in "[{":
            problems.append(f"channel name {ch.name!r} (not text in the file) accepted")
        if ch.node is not None and not isinstance(ch.node, int):
            problems.append(f"channel {ch.name}: node {ch.node!r} accepted")
    return problems


def _record_problems(r: Record) -> list[str]:
    problems = _channel_problems(r.channels)
    if not _finite(r.samples):
        problems.append("non-finite samples accepted")
    if not (math.isfinite(r.fs) and r.fs > 0):
        problems.append(f"fs {r.fs!r} accepted")
    if r.pod_length is not None and not (math.isfinite(r.pod_length) and r.pod_length > 0):
        problems.append(f"pod_length {r.pod_length!r} accepted")
    if r.n_samples < 2:
        problems.append(f"record of {r.n_samples} samples accepted")
    for ch in r.channels:
        if not (math.isfinite(ch.sensitivity) and ch.sensitivity != 0):
            problems.append(f"channel {ch.name}: sensitivity {ch.sensitivity!r} accepted")
    return problems


def _frf_problems(f: FRF) -> list[str]:
    problems = _channel_problems(f.outputs + f.inputs)
    if not _finite(f.values, f.freq):
        problems.append("non-finite FRF values or frequencies accepted")
    if f.freq.size < 2:
        problems.append(f"FRF of {f.freq.size} lines accepted")
    elif np.any(np.diff(f.freq) <= 0) or f.freq[0] < 0:
        problems.append("frequency axis not increasing from >= 0 accepted")
    if f.coherence is not None:
        coh = np.asarray(f.coherence)
        if not _finite(coh) or coh.min() < 0 or coh.max() > 1 + 1e-9:
            problems.append(f"coherence outside [0, 1] accepted ({coh.min():g}..{coh.max():g})")
    if f.n_averages is not None and f.n_averages < 1:
        problems.append(f"n_averages {f.n_averages} accepted")
    return problems


_ALLOWED = {"estimator": {"H1", "H2", "Hv"}, "window": {"hann", "rect", "force-exponential"},
            "method": {"sdof", "circle", "halfpower", "peak", "lscf", "plscf"}}


def _band_ok(value: Any) -> bool:
    return (isinstance(value, list | tuple) and len(value) == 2
            and all(isinstance(v, float | int) and math.isfinite(v) for v in value)
            and 0 <= value[0] < value[1])


def _manifest_problems(m: Manifest) -> list[str]:
    problems = []
    if not isinstance(m.name, str) or not isinstance(m.description, str):
        problems.append("campaign name / description not text accepted")
    for t in m.tests:
        s = t.settings
        where = f"test {t.id}"
        if t.pod_length is not None and not (
                isinstance(t.pod_length, float) and math.isfinite(t.pod_length)
                and t.pod_length > 0):
            problems.append(f"{where}: pod_length {t.pod_length!r} accepted")
        for key, allowed in _ALLOWED.items():
            if key in s and s[key] not in allowed:
                problems.append(f"{where}: {key} {s[key]!r} accepted")
        for key in ("force", "response"):
            if key in s and (not isinstance(s[key], str) or not s[key]):
                problems.append(f"{where}: {key} {s[key]!r} accepted")
        if "overlap" in s and not (isinstance(s["overlap"], float) and 0 <= s["overlap"] < 1):
            problems.append(f"{where}: overlap {s['overlap']!r} accepted")
        if "nperseg" in s and not (isinstance(s["nperseg"], int) and s["nperseg"] >= 2):
            problems.append(f"{where}: nperseg {s['nperseg']!r} accepted")
        if "df" in s and not (isinstance(s["df"], float) and math.isfinite(s["df"])
                              and s["df"] > 0):
            problems.append(f"{where}: df {s['df']!r} accepted")
        # exp_decay 0 is the force window without an exponential (manifest schema: >= 0)
        if "exp_decay" in s and not (isinstance(s["exp_decay"], float)
                                     and math.isfinite(s["exp_decay"]) and s["exp_decay"] >= 0):
            problems.append(f"{where}: exp_decay {s['exp_decay']!r} accepted")
        for key in ("band", "survey_band"):
            if key in s and not _band_ok(s[key]):
                problems.append(f"{where}: {key} {s[key]!r} accepted")
    return problems


def _podtable_problems(p: PodTable) -> list[str]:
    problems = []
    arrays = {"pod_length": p.pod_length, "k_t": p.k_t, "c_t": p.c_t, "f_n": p.f_n,
              "zeta": p.zeta, "f_n_std": p.f_n_std, "zeta_std": p.zeta_std,
              "k_t_std": p.k_t_std, "c_t_std": p.c_t_std}
    for name, values in arrays.items():
        if values is None:
            continue
        values = np.asarray(values, dtype=np.float64)
        if not _finite(values):
            problems.append(f"non-finite {name} accepted")
        elif name in ("pod_length", "k_t", "f_n") and np.any(values <= 0):
            problems.append(f"{name} <= 0 accepted")
        elif name == "zeta" and np.any((values < 0) | (values >= 1)
                                       | ((values == 0) != (np.asarray(p.c_t) == 0))):
            problems.append("zeta outside (0, 1) accepted (0 only for an undamped row, c_t 0)")
        elif name != "zeta" and np.any(values < 0):
            problems.append(f"negative {name} accepted")
    if len(p.pod_length) < 1:
        problems.append("empty pod table accepted")
    return problems


def _geometry_problems(g: HexapodGeometry) -> list[str]:
    problems = []
    if not _finite(g.base_joints, g.platform_joints):
        problems.append("non-finite joints accepted")
    for name in ("pod_length_range", "stroke_x", "stroke_y", "stroke_z", "payload_mass_range"):
        low, high = getattr(g, name)
        if not (math.isfinite(low) and math.isfinite(high) and low < high):
            problems.append(f"{name} ({low!r}, {high!r}) accepted")
    if not g.pod_length_range[0] > 0 or not g.payload_mass_range[0] > 0:
        problems.append("non-positive pod length / mass limit accepted")
    return problems


def _partial_row_complete(data: bytes, cut: int) -> bool:
    """Whether a cut inside a row left a row with every field (the cut fell in the last one)."""
    start = data.rfind(b"\n", 0, cut) + 1
    end = data.find(b"\n", cut)
    full = data[start:end if end >= 0 else len(data)]
    return data[start:cut].count(b",") == full.count(b",") and cut > start


def judge(seed_fp: dict[str, Any], fp: dict[str, Any], seed: Seed, mutation: Mutation,
          original: bytes) -> tuple[str, str]:
    """Class and reason of a successful read (see docs/fuzzing.md, "silently wrong")."""
    if fp["problems"]:
        return SILENT, fp["problems"][0]
    if fp["kind"] != seed_fp["kind"]:
        return SILENT, f"read as {fp['kind']} instead of {seed_fp['kind']}"
    new_errors = [e for e in fp.get("test_errors", ()) if e not in seed_fp["test_errors"]]
    if new_errors:  # by design: a bad [[test]] entry fails that test only (manifest.py)
        if not any(sf.name in e for sf in seed.files for e in new_errors):
            return SILENT, f"a test refused without naming the manifest: {new_errors[0]}"
        return TEST_REFUSED, new_errors[0]
    sf = next(s for s in seed.files if s.name == mutation.target)
    struct_lost = _lost(seed_fp["n_struct"], fp["n_struct"])
    if struct_lost and fp.get("skipped", 0) > seed_fp.get("skipped", 0):
        lost = _n_lost(seed_fp["n_struct"], fp["n_struct"])
        if lost <= fp["skipped"] - seed_fp["skipped"]:  # by design: listed in source.skipped
            return SKIP_REPORTED, f"{_struct_text(fp)} read, {lost} set(s) skipped and listed"
    rows_lost = fp["n_rows"] < seed_fp["n_rows"]
    if mutation.kind == "truncate_line" and (struct_lost or rows_lost or fp != seed_fp):
        return LINE_CUT, "cut at a line boundary"
    if (mutation.kind == "truncate_byte" and sf.row_format and not struct_lost
            and _partial_row_complete(original, mutation.info["cut"])):
        return LINE_CUT, "cut inside the last field of a row (a shorter valid row)"
    if struct_lost:
        return SILENT, (f"{_struct_text(seed_fp)} in the seed, {_struct_text(fp)} read: "
                        f"dropped without an error")
    if rows_lost:
        lost = seed_fp["n_rows"] - fp["n_rows"]
        joined = original.count(b"\n") - (mutation.data or b"").count(b"\n")
        if sf.row_format and lost <= joined:
            return VALID, f"{joined} line end(s) removed, {lost} row(s) fewer"
        return SILENT, f"{seed_fp['n_rows']} rows / samples in the seed, {fp['n_rows']} read"
    if (sf.row_format and sf.header_end is not None and mutation.lo >= sf.header_end
            and sf is seed.main and seed_fp["kind"] == "record"
            and fp["meta"] != seed_fp["meta"]):
        return SILENT, "an edit of the data rows changed the channels / fs / pod length"
    if mutation.info.get("renamed") and (sf.closed_schema or sf.closed_header):
        return SILENT, f"renamed key {mutation.info['renamed']!r} accepted (unknown key)"
    if mutation.info.get("channel_line"):
        return SILENT, "a channel line without key=value pairs accepted (its metadata dropped)"
    return VALID, ""


def _n_lost(seed_struct: Any, struct: Any) -> int:
    """How many channels / outputs / inputs / coherence sets the read lost."""
    if isinstance(seed_struct, tuple):
        return sum(max(0, int(a) - int(b)) for a, b in zip(seed_struct, struct, strict=True))
    return max(0, seed_struct - struct)


def _lost(seed_struct: Any, struct: Any) -> bool:
    if isinstance(seed_struct, tuple):
        return any((a > b) if isinstance(a, int) and not isinstance(a, bool) else (a and not b)
                   for a, b in zip(seed_struct, struct, strict=True))
    return struct < seed_struct


def _struct_text(fp: dict[str, Any]) -> str:
    s = fp["n_struct"]
    if fp["kind"] == "frf":
        return f"{s[0]} outputs x {s[1]} inputs{' + coherence' if s[2] else ''}"
    if fp["kind"] == "podtable":
        names = ("f_n", "zeta", "f_n_std", "zeta_std", "k_t_std", "c_t_std")
        return "columns " + ", ".join(n for n, present in zip(names, s, strict=True) if present)
    unit = {"record": "channels", "manifest": "tests"}.get(fp["kind"], "")
    return f"{s} {unit}"


def _signature(err: BaseException) -> tuple[str, str]:
    """``(exception type, innermost project frame)`` and the innermost frame overall."""
    frames = traceback.extract_tb(err.__traceback__)
    project = [f for f in frames
               if ("/modalid/" in f.filename or "/hexvib/" in f.filename)
               and not f.filename.endswith("fuzz_campaign.py")]
    where = "?"
    if project:
        f = project[-1]
        where = f"{_short(f.filename)}:{f.lineno} {f.name}"
    deepest = f"{_short(frames[-1].filename)}:{frames[-1].lineno}" if frames else "?"
    return f"{type(err).__name__} at {where}", deepest


def _short(filename: str) -> str:
    for root in ("/modalid/", "/hexvib/", "/site-packages/"):
        if root in filename:
            head = "" if root == "/site-packages/" else root.strip("/") + "/"
            return head + filename.split(root, 1)[1]
    return filename


def _names_file(message: str, seed: Seed, folder: Path) -> bool:
    return any(sf.name in message for sf in seed.files) or str(folder) in message


class Worker:
    """State of one worker process: the seeds, their bytes and fingerprints."""

    def __init__(self, seed_value: int, seeds: list[Seed], seed_folder: Path, scratch: Path):
        self.seed_value = seed_value
        self.seeds = seeds
        self.seed_folder = seed_folder
        self.scratch = scratch
        self.data = {sf.name: (seed_folder / sf.name).read_bytes()
                     for s in seeds for sf in s.files}
        self.fps: dict[str, dict[str, Any]] = {}

    def seed_fp(self, seed: Seed) -> dict[str, Any]:
        if seed.name not in self.fps:
            self.fps[seed.name] = fingerprint(
                READERS[seed.reader](self.seed_folder / seed.main.name))
        return self.fps[seed.name]

    def run(self, index: int) -> dict[str, Any]:
        seed, mutation = make_case(self.seed_value, index, self.seeds, self.data)
        return self.classify(index, seed, mutation)

    def classify(self, index: int, seed: Seed, mutation: Mutation) -> dict[str, Any]:
        """Read one mutated case and classify the outcome."""
        seed_fp = self.seed_fp(seed)
        path = write_case(self.scratch, seed, mutation, self.seed_folder)
        result = {"index": index, "seed": seed.name, "mutation": mutation.kind,
                  "target": mutation.target, "detail": mutation.detail, "message": "",
                  "signature": "", "deepest": "", "reason": "", "warnings": []}
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                obj = READERS[seed.reader](path)
            except PROJECT_ERRORS as err:
                message = str(err)
                result["message"] = message[:400]
                result["cls"] = NAMED if _names_file(message, seed, self.scratch) else UNNAMED
                result["signature"], result["deepest"] = _signature(err)
            except Exception as err:
                result["message"] = f"{type(err).__name__}: {err}"[:400]
                result["cls"] = UNTYPED
                result["signature"], result["deepest"] = _signature(err)
            else:
                fp = fingerprint(obj)
                result["cls"], result["reason"] = judge(
                    seed_fp, fp, seed, mutation, self.data[mutation.target])
                del obj
        result["warnings"] = sorted({w.category.__name__ for w in caught
                                     if not issubclass(w.category, ModalidWarning)})
        return result


def _worker_main(conn: Any, seed_value: int, seeds: list[Seed], seed_folder: Path,
                 scratch: Path, memory: int) -> None:
    if memory:
        resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
    worker = Worker(seed_value, seeds, seed_folder, scratch)
    while True:
        index = conn.recv()
        if index is None:
            return
        try:
            conn.send(worker.run(index))
        except MemoryError:
            conn.send({"index": index, "cls": UNTYPED, "message": "MemoryError",
                       "signature": "MemoryError at ?", "deepest": "?"})


def run_readers(args: argparse.Namespace, seeds: list[Seed], seed_folder: Path
                ) -> list[dict[str, Any]]:
    """Read ``args.n`` mutated inputs in ``args.jobs`` worker processes, with a timeout."""
    ctx = mp.get_context("fork")
    scratch_root = args.out / "scratch"
    results: list[dict[str, Any]] = []
    pending = list(range(args.n))[::-1]
    workers: dict[Any, tuple[Any, Any, int | None, float]] = {}
    serial = 0

    def start() -> None:
        nonlocal serial
        serial += 1
        parent, child = ctx.Pipe()
        proc = ctx.Process(target=_worker_main, daemon=True, args=(
            child, args.seed, seeds, seed_folder, scratch_root / f"w{serial}",
            args.memory_mb << 20))
        proc.start()
        child.close()
        workers[parent] = (proc, parent, None, 0.0)

    def give(conn: Any) -> None:
        proc = workers[conn][0]
        if pending:
            index = pending.pop()
            conn.send(index)
            workers[conn] = (proc, conn, index, time.monotonic() + args.timeout)
        else:
            conn.send(None)
            workers.pop(conn)
            proc.join(5)

    for _ in range(args.jobs):
        start()
    for conn in list(workers):
        give(conn)
    t0 = time.monotonic()
    while workers:
        deadline = min(w[3] for w in workers.values())
        ready = wait(list(workers), timeout=max(0.0, deadline - time.monotonic()))
        for conn in ready:
            proc, _, index, _ = workers[conn]
            try:
                result = conn.recv()
            except (EOFError, OSError):
                results.append({"index": index, "cls": CRASH, "signature": "worker died",
                                "message": f"exit code {proc.exitcode}"})
                workers.pop(conn)
                start()
                give(list(workers)[-1])
                continue
            results.append(result)
            give(conn)
        now = time.monotonic()
        for conn, (proc, _, index, due) in list(workers.items()):
            if index is not None and now > due and conn not in ready:
                proc.kill()
                proc.join()
                workers.pop(conn)
                results.append({"index": index, "cls": HANG, "signature": "hang",
                                "message": f"no answer within {args.timeout:g} s"})
                start()
                give(list(workers)[-1])
        if len(results) % 2500 < args.jobs and args.progress:
            print(f"  {len(results)}/{args.n} inputs, {time.monotonic() - t0:.0f} s",
                  file=sys.stderr)
    shutil.rmtree(scratch_root, ignore_errors=True)
    return sorted(results, key=lambda r: r["index"])


# -- command line -------------------------------------------------------------------------
@dataclass
class CliCase:
    """One command-line run: arguments (``{case}`` = its folder) and what exit 0 means."""

    argv: list[str]
    refuse: bool                         # exit 0 would be wrong
    note: str
    files: dict[str, Any] = field(default_factory=dict)   # name -> bytes | Path | None
    links: tuple[str, ...] = ()
    timeout: float = 60.0


def _file_case(rng: random.Random, seeds: list[Seed], data: dict[str, bytes], reader: str,
               seed_value: int, counter: list[int]) -> tuple[Seed, Mutation]:
    pool = [s for s in seeds if s.reader == reader]
    while True:
        counter[0] += 1
        seed, mutation = make_case(seed_value, 10_000_000 + counter[0], pool, data)
        if mutation.data is not None or rng.random() < 0.3:
            return seed, mutation


def _case_files(seed: Seed, mutation: Mutation, seed_folder: Path) -> dict[str, Any]:
    files: dict[str, Any] = {}
    for sf in seed.files:
        files[sf.name] = (mutation.data if sf.name == mutation.target
                          else (seed_folder / sf.name).read_bytes())
    return files


def build_cli_cases(n: int, seed_value: int, seeds: list[Seed], seed_folder: Path,
                    ) -> list[CliCase]:
    """``n`` command lines: bad arguments and mutated files for every subcommand."""
    rng = random.Random(f"cli:{seed_value}")
    data = {sf.name: (seed_folder / sf.name).read_bytes() for s in seeds for sf in s.files}
    counter = [0]
    rec = str(seed_folder / "bundled_58b.uff")
    frf = str(seed_folder / "frf_cli.uff")
    manifest = str(seed_folder / "manifest.toml")
    pose = ["--pose", "0", "0", "930", "0", "0", "0"]
    bad = ("0", "-1", "nan", "inf", "-inf", "1e300", "-1e200", "1e-300")
    fixed: list[CliCase] = []

    def add(argv: list[str], refuse: bool, note: str, **kw: Any) -> None:
        fixed.append(CliCase(argv, refuse, note, **kw))

    # valid baselines: exit 0 expected
    add(["modalid", "info", rec], False, "baseline info")
    add(["modalid", "frf", rec, "-o", "{case}/out.uff", "--window", "rect", "--nperseg",
         "1024"], False, "baseline frf")
    add(["modalid", "fit", frf, "--band", "2150", "2950"], False, "baseline fit")
    add(["hexvib", "modes", *pose, "--mass", "40.6"], False, "baseline modes")
    add(["hexvib", "harmonic", *pose, "--mass", "40.6", "--force", "500", "500", "500",
         "--fmin", "10", "--fmax", "1000", "--n", "201"], False, "baseline harmonic")
    add(["hexvib", "sweep", "--z", "710", "930", "3", "--mass", "40.6"], False,
        "baseline sweep")
    add(["hexvib", "milling", "--operation", "roughing", "--direction", "up", "--config", "6",
         "--rpm", "1000", "5000", "100"], False, "baseline milling")
    # modalid frf: resolution, overlap, averages, channels, outputs
    for value in ("0", "1", "-256", "nan", "10000000000"):
        add(["modalid", "frf", rec, "-o", "{case}/out.uff", "--nperseg", value], True,
            f"frf --nperseg {value}")
    for value in ("0", "-2", "nan", "inf", "1e-300"):
        add(["modalid", "frf", rec, "-o", "{case}/out.uff", "--df", value], True,
            f"frf --df {value}")
    for value in ("1.0", "1.5", "-0.1", "nan", "inf"):
        add(["modalid", "frf", rec, "-o", "{case}/out.uff", "--overlap", value], True,
            f"frf --overlap {value}")
    for value in ("0", "-3", "1000000000"):
        add(["modalid", "frf", rec, "-o", "{case}/out.uff", "--averages", value],
            value != "1000000000", f"frf --averages {value}")
    add(["modalid", "frf", rec, "-o", "{case}/out.uff", "--force", "nosuch"], True,
        "frf --force unknown channel")
    add(["modalid", "frf", rec, "-o", "{case}/out.uff", "--response", "force"], True,
        "frf --response = the force channel")
    add(["modalid", "frf", rec, "-o", rec], True, "frf -o the input")
    add(["modalid", "frf", rec, "-o", "{case}"], True, "frf -o a folder")
    add(["modalid", "frf", rec, "-o", "{case}/missing/out.uff"], True, "frf -o in no folder")
    add(["modalid", "frf", rec, "-o", "{case}/out.txt"], True, "frf -o unknown suffix")
    add(["modalid", "frf", "{case}/nosuch.uff", "-o", "{case}/out.uff"], True,
        "frf missing record")
    add(["modalid", "frf", "{case}", "-o", "{case}/out.uff"], True, "frf folder as record")
    # modalid fit: bands, orders, methods
    for band in (("2950", "2150"), ("0", "0"), ("nan", "3000"), ("2000", "inf"),
                 ("-100", "100"), ("1e6", "2e6"), ("2500", "2500")):
        add(["modalid", "fit", frf, "--band", *band], True, f"fit --band {' '.join(band)}")
    for orders in (("0", "0"), ("40", "2"), ("-4", "10"), ("2", "2")):
        add(["modalid", "fit", frf, "--band", "500", "6400", "--method", "lscf", "--orders",
             *orders], orders != ("2", "2"), f"fit --orders {' '.join(orders)}")
    add(["modalid", "fit", frf, "--band", "2150", "2950", "--method", "bogus"], True,
        "fit --method bogus")
    add(["modalid", "fit", frf, "--band", "2150", "2950", "--output-channel", "nosuch"], True,
        "fit --output-channel unknown")
    add(["modalid", "fit", frf, "--band", "2150", "2950", "-o", frf], True, "fit -o the input")
    add(["modalid", "fit", rec, "--band", "2150", "2950"], True, "fit a record, not an FRF")
    # modalid info / identify: paths
    add(["modalid", "info", "{case}/nosuch.uff"], True, "info missing file")
    add(["modalid", "info", "{case}"], True, "info folder")
    add(["modalid", "identify", manifest, "-o", "{case}/existing", "--no-report"], True,
        "identify -o an existing file", files={"existing": b"keep me\n"})
    add(["modalid", "identify", manifest, "-o", manifest, "--no-report"], True,
        "identify -o the manifest")
    add(["modalid", "identify", "{case}", "-o", "{case}/out", "--no-report"], True,
        "identify a folder as manifest")
    add(["modalid", "identify", "{case}/nosuch.toml", "-o", "{case}/out"], True,
        "identify missing manifest")
    # hexvib modes / harmonic / sweep
    absurd = ("nan", "inf", "-inf")             # refused wherever a number is read
    for value in bad:
        add(["hexvib", "modes", "--pose", "0", "0", value, "0", "0", "0", "--mass", "40.6"],
            True, f"modes pose z {value}")
        add(["hexvib", "modes", *pose, "--mass", value], True, f"modes --mass {value}")
        add(["hexvib", "modes", *pose, "--mass", "40.6", "--inertia", value, "0.7", "1.0"],
            value not in ("1e300", "1e-300"), f"modes --inertia {value}")
        add(["hexvib", "harmonic", *pose, "--mass", "40.6", "--force", value, "0", "0",
             "--fmin", "10", "--fmax", "1000", "--n", "101"], value in absurd,
            f"harmonic --force {value}")
        add(["hexvib", "harmonic", *pose, "--mass", "40.6", "--force", "1", "0", "0",
             "--point", value, "0", "0", "--fmin", "10", "--fmax", "1000", "--n", "101"],
            value in (*absurd, "1e300", "-1e200"), f"harmonic --point {value} (mm)")
        add(["hexvib", "harmonic", *pose, "--mass", "40.6", "--force", "1", "0", "0",
             "--fmin", "10", "--fmax", value, "--n", "101"], value != "1e300",
            f"harmonic --fmax {value}")
        add(["hexvib", "sweep", "--z", "710", "930", "3", "--mass", value], True,
            f"sweep --mass {value}")
        add(["hexvib", "milling", "--operation", "roughing", "--direction", "up", "--config",
             "6", "--mass", value], True, f"milling --mass {value}")
    add(["hexvib", "modes", *pose, "--mass", "40.6", "--inertia", "0", "0", "0"], True,
        "modes --inertia 0 0 0")
    add(["hexvib", "modes", *pose, "--mass", "1e6"], True, "modes --mass 1e6")
    add(["hexvib", "modes", "--pose", "0", "0", "2000", "0", "0", "0", "--mass", "40.6"], True,
        "modes pose out of the workspace")
    for n_lines in ("0", "1", "-5", "2000000000"):
        add(["hexvib", "harmonic", *pose, "--mass", "40.6", "--force", "1", "0", "0",
             "--fmin", "10", "--fmax", "1000", "--n", n_lines], True, f"harmonic --n {n_lines}")
    add(["hexvib", "harmonic", *pose, "--mass", "40.6", "--force", "1", "0", "0", "--fmin",
         "1000", "--fmax", "10"], True, "harmonic reversed range")
    add(["hexvib", "harmonic", *pose, "--mass", "40.6", "--force", "0", "0", "0", "--fmin",
         "10", "--fmax", "1000", "--n", "11"], False, "harmonic zero force (zero response)")
    add(["hexvib", "harmonic", *pose, "--mass", "40.6", "--force", "1", "0", "0", "--fmin",
         "10", "--fmax", "1000", "--output", "{case}"], True, "harmonic --output a folder")
    for z in (("930", "710", "3"), ("710", "930", "0"), ("710", "930", "-1"),
              ("710", "930", "1e9"), ("710", "930", "nan"), ("500", "600", "3")):
        add(["hexvib", "sweep", "--z", *z, "--mass", "40.6"], z[2] != "3",
            f"sweep --z {' '.join(z)}")
    add(["hexvib", "sweep", "--z", "710", "930", "3", "--mass", "40.6", "--output", "{case}"],
        True, "sweep --output a folder")
    # hexvib milling / map
    for rpm in (("200", "20000", "1e-9"), ("20000", "200", "1"), ("0", "0", "1"),
                ("nan", "1000", "10"), ("-100", "100", "1"), ("100", "inf", "1")):
        add(["hexvib", "milling", "--operation", "roughing", "--direction", "up", "--config",
             "6", "--rpm", *rpm], True, f"milling --rpm {' '.join(rpm)}")
    for config in ("0", "7", "-1"):
        add(["hexvib", "milling", "--operation", "finishing", "--direction", "down",
             "--config", config], True, f"milling --config {config}")
    add(["hexvib", "milling", "--operation", "roughing", "--direction", "up", "--config", "6",
         "--tool-point", "nan", "0", "0"], True, "milling --tool-point nan")
    add(["hexvib", "milling", "--operation", "roughing", "--direction", "up", *pose,
         "--mass", "40.6", "--rpm", "1000", "2000", "100", "--output", "{case}"], True,
        "milling --output a folder")
    small_map = ["--masses", "40.6", "--heights", "930", "--rpm", "1000", "20000", "100"]
    add(["hexvib", "map", *small_map, "--output", "{case}/map"], False, "baseline map")
    for limit in ("0", "-1", "nan", "inf"):
        add(["hexvib", "map", *small_map, "--limit", limit, "--output", "{case}/map"], True,
            f"map --limit {limit}")
    for option, value in (("--config", "9"), ("--heights", "nan"), ("--heights", "5000"),
                          ("--masses", "-1"), ("--operations", "bogus"),
                          ("--rotation-limit", "-1")):
        argv = ["hexvib", "map", *small_map, "--output", "{case}/map"]
        if option in argv:
            argv[argv.index(option) + 1] = value
        else:
            argv += [option, value]
        add(argv, True, f"map {option} {value}")
    add(["hexvib", "map", "--config", "9", "--rpm", "1000", "20000", "100", "--output",
         "{case}/map"], True, "map --config 9 (Table 2 has 1..6)")
    add(["hexvib", "map", *small_map, "--output", "{case}/existing"], True,
        "map --output an existing file", files={"existing": b"keep me\n"})
    add(["hexvib", "run", "{case}/nosuch.toml", "--fast", "--output", "{case}/r"], True,
        "run missing manifest")
    add(["hexvib", "run", manifest, "--fast", "--output", "{case}/existing"], True,
        "run --output an existing file", files={"existing": b"keep me\n"})

    # mutated files through the commands that read them; exit 0 must be refused unless the
    # reader itself reads the file validly
    cases = list(fixed)
    judge_worker = Worker(seed_value, seeds, seed_folder, seed_folder.parent / "cli_judge")
    kinds = (("info", 0.30), ("frf", 0.12), ("fit", 0.14), ("identify", 0.12),
             ("pods", 0.12), ("geometry", 0.10), ("run", 0.02), ("sweep_pods", 0.08))
    while len(cases) < n:
        kind = rng.choices([k for k, _ in kinds], weights=[w for _, w in kinds])[0]
        reader = {"info": rng.choice(("record", "frf")), "frf": "record", "fit": "frf",
                  "identify": "manifest", "run": "manifest", "pods": "podtable",
                  "sweep_pods": "podtable", "geometry": "geometry"}[kind]
        seed, mutation = _file_case(rng, seeds, data, reader, seed_value, counter)
        judged = judge_worker.classify(counter[0], seed, mutation)["cls"]
        files = _case_files(seed, mutation, seed_folder)
        main = "{case}/" + seed.main.name
        note = f"{kind}: {seed.name} {mutation.kind} {mutation.detail}"[:200]
        folder_target = mutation.data is None
        if folder_target:
            files[mutation.target] = None
        argv = {
            "info": ["modalid", "info", main],
            "frf": ["modalid", "frf", main, "-o", "{case}/out.uff"],
            "fit": ["modalid", "fit", main, "--band", "2150", "2950"],
            "identify": ["modalid", "identify", main, "-o", "{case}/out", "--no-report"],
            "run": ["hexvib", "run", main, "--fast", "--output", "{case}/out"],
            "pods": ["hexvib", "modes", *pose, "--mass", "40.6", "--pods", main],
            "sweep_pods": ["hexvib", "sweep", "--z", "710", "930", "3", "--mass", "40.6",
                           "--pods", main],
            "geometry": ["hexvib", "modes", *pose, "--mass", "40.6", "--geometry", main],
        }[kind]
        note += f" [reader: {judged}]"
        cases.append(CliCase(argv, folder_target or judged not in (VALID, LINE_CUT,
                                                                   SKIP_REPORTED), note,
                             files=files, links=seed.links,
                             timeout=300.0 if kind == "run" else 60.0))
    return cases


_NAN_OUT = re.compile(r"(?<![A-Za-z_])[-+]?(?:nan|inf|infinity)(?![A-Za-z_])", re.IGNORECASE)


def classify_cli(prog: str, code: int | None, stdout: str, stderr: str, refuse: bool
                 ) -> tuple[str, str]:
    """Class of one command-line run and a short reason."""
    lines = [line for line in stderr.splitlines() if line.strip()]
    if code is None:
        return CLI_HANG, "no exit within the timeout"
    if "Traceback (most recent call last)" in stderr:
        return CLI_TRACEBACK, lines[-1][:300] if lines else ""
    if code == 0:
        if refuse:
            return CLI_REFUSE, "exit 0 on refusable input"
        bad_out = _NAN_OUT.search(stdout)
        if bad_out:
            return CLI_REFUSE, f"printed {bad_out.group(0)!r}"
        stray = [line for line in lines if not line.startswith(f"{prog}: warning:")]
        if stray:
            return CLI_STRAY, stray[0][:300]
        return CLI_OK, ""
    if code == 2:
        usage = lines and lines[0].startswith("usage:") and ": error:" in lines[-1]
        if usage or (len(lines) == 1 and lines[0].startswith(f"{prog}: error:")):
            return CLI_ERROR, lines[-1][:300]
        return CLI_MULTILINE, " | ".join(lines)[:300]
    if code == 1:
        return CLI_PARTIAL, lines[-1][:300] if lines else ""
    return CLI_OTHER, f"exit {code}: {lines[-1][:300] if lines else ''}"


def _limit_memory() -> None:
    """Cap a command-line run's address space, so a huge allocation fails in the process."""
    resource.setrlimit(resource.RLIMIT_AS, (_CLI_MEMORY, _CLI_MEMORY))


_CLI_MEMORY = 4 << 30


def _run_cli_case(job: tuple[int, CliCase, Path]) -> dict[str, Any]:
    number, case, root = job
    folder = root / f"c{number:04d}"
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    for name, content in case.files.items():
        if content is None:
            (folder / name).mkdir()
        else:
            (folder / name).write_bytes(content)
    for link in case.links:
        (folder / link).symlink_to(BUNDLED / link)
    argv = [a.replace("{case}", str(folder)) for a in case.argv]
    module = {"modalid": "modalid.cli", "hexvib": "hexvib.cli"}[argv[0]]
    started = time.monotonic()
    try:
        done = subprocess.run([sys.executable, "-m", module, *argv[1:]], capture_output=True,
                              text=True, errors="replace", timeout=case.timeout,
                              env=_child_env(), cwd=folder, preexec_fn=_limit_memory)
        code, out, err = done.returncode, done.stdout, done.stderr
    except subprocess.TimeoutExpired as exc:
        code = None
        out = exc.stdout.decode(errors="replace") if isinstance(exc.stdout, bytes) else ""
        err = exc.stderr.decode(errors="replace") if isinstance(exc.stderr, bytes) else ""
    cls, reason = classify_cli(argv[0], code, out, err, case.refuse)
    if cls in (CLI_OK, CLI_ERROR):
        shutil.rmtree(folder, ignore_errors=True)
    return {"number": number, "argv": argv, "note": case.note, "cls": cls, "reason": reason,
            "code": code, "seconds": time.monotonic() - started,
            "signature": _cli_signature(cls, err), "folder": str(folder)}


def _cli_signature(cls: str, stderr: str) -> str:
    if cls != CLI_TRACEBACK:
        return ""
    frames = re.findall(r'File "([^"]+)", line (\d+), in (\S+)', stderr)
    project = [f for f in frames if "/modalid/" in f[0] or "/hexvib/" in f[0]]
    last = stderr.strip().splitlines()[-1] if stderr.strip() else "?"
    kind = last.split(":", 1)[0]
    where = f"{_short(project[-1][0])}:{project[-1][1]} {project[-1][2]}" if project else "?"
    return f"{kind} at {where}"


def run_cli(args: argparse.Namespace, seeds: list[Seed], seed_folder: Path
            ) -> list[dict[str, Any]]:
    """Run the command-line sample in ``args.jobs`` parallel subprocesses."""
    from concurrent.futures import ThreadPoolExecutor

    cases = build_cli_cases(args.cli, args.seed, seeds, seed_folder)
    root = args.out / "cli"
    if root.exists():
        shutil.rmtree(root)
    root.mkdir(parents=True)
    results = []
    t0 = time.monotonic()
    with ThreadPoolExecutor(args.jobs) as pool:
        jobs = [(i, case, root) for i, case in enumerate(cases)]
        for result in pool.map(_run_cli_case, jobs):
            results.append(result)
            if args.progress and len(results) % 50 == 0:
                print(f"  {len(results)}/{len(cases)} command lines, "
                      f"{time.monotonic() - t0:.0f} s", file=sys.stderr)
    return results


# -- report -------------------------------------------------------------------------------
def _table(title: str, counts: Counter, order: tuple[str, ...], total: int) -> list[str]:
    lines = [f"| {title} | count | share |", "|---|---:|---:|"]
    for cls in order:
        if counts.get(cls):
            lines.append(f"| {cls} | {counts[cls]:,} | {100.0 * counts[cls] / total:.2f} % |")
    lines.append(f"| total | {total:,} | |")
    return lines


def report(args: argparse.Namespace, seeds: list[Seed], seed_folder: Path,
           reads: list[dict[str, Any]], clis: list[dict[str, Any]]) -> int:
    """Print the tables, write reproducers and summary.json; returns the exit status."""
    out: list[str] = []
    if reads:
        counts = Counter(r["cls"] for r in reads)
        out += ["", f"## Readers: {len(reads):,} mutated inputs (seed {args.seed})", ""]
        out += _table("outcome", counts, READER_CLASSES, len(reads))
        by_reader: dict[str, Counter] = defaultdict(Counter)
        seed_reader = {s.name: s.reader for s in seeds}
        for r in reads:
            by_reader[seed_reader.get(r.get("seed", ""), "?")][r["cls"]] += 1
        out += ["", "| reader | " + " | ".join(READER_CLASSES) + " |",
                "|---|" + "---:|" * len(READER_CLASSES)]
        for reader, c in sorted(by_reader.items()):
            out.append(f"| {reader} | " + " | ".join(str(c.get(k, 0)) for k in READER_CLASSES)
                       + " |")
        out += _groups(args, seeds, seed_folder, reads)
        foreign = Counter(w for r in reads for w in r.get("warnings", ()))
        if foreign:
            out += ["", "Warnings of other categories than ModalidWarning during reads: "
                    + ", ".join(f"{k} x{v}" for k, v in foreign.most_common())]
    if clis:
        counts = Counter(r["cls"] for r in clis)
        out += ["", f"## Command line: {len(clis)} runs", ""]
        out += _table("outcome", counts, CLI_CLASSES, len(clis))
        for cls in (*CLI_GATE, CLI_PARTIAL):
            group = [r for r in clis if r["cls"] == cls]
            if not group:
                continue
            out += ["", f"### {cls} ({len(group)})", ""]
            sigs: dict[str, list[dict[str, Any]]] = defaultdict(list)
            for r in group:
                sigs[r["signature"] or r["note"].split(":")[0]].append(r)
            for sig, members in sorted(sigs.items(), key=lambda kv: -len(kv[1])):
                first = members[0]
                out.append(f"- {sig} x{len(members)}: `{' '.join(_shown(first['argv']))}` "
                           f"({first['note'][:90]}) -> {first['reason'][:160]}")
                for other in members[1:4]:
                    out.append(f"    - also `{' '.join(_shown(other['argv']))[:160]}` -> "
                               f"{other['reason'][:120]}")
    text = "\n".join(out)
    print(text)
    (args.out / "report.md").write_text(text + "\n")
    summary = {"seed": args.seed, "n": len(reads), "cli": len(clis),
               "readers": Counter(r["cls"] for r in reads),
               "command_line": Counter(r["cls"] for r in clis)}
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    (args.out / "reads.jsonl").write_text("".join(json.dumps(r) + "\n" for r in reads))
    (args.out / "cli.jsonl").write_text("".join(json.dumps(r) + "\n" for r in clis))
    failed = any(r["cls"] in READER_GATE for r in reads) or any(
        r["cls"] in CLI_GATE for r in clis)
    return 1 if failed else 0


def _shown(argv: list[str]) -> list[str]:
    return [a.replace(str(REPO) + "/", "") for a in argv]


def _groups(args: argparse.Namespace, seeds: list[Seed], seed_folder: Path,
            reads: list[dict[str, Any]]) -> list[str]:
    """Untyped exceptions by signature, silently wrong reads by reason, examples of the rest."""
    data = {sf.name: (seed_folder / sf.name).read_bytes() for s in seeds for sf in s.files}
    repro = args.out / "reproducers"
    if repro.exists():
        shutil.rmtree(repro)
    out: list[str] = []
    for cls, key in ((UNTYPED, "signature"), (HANG, "signature"), (CRASH, "signature"),
                     (SILENT, "reason"), (UNNAMED, "signature"), (LINE_CUT, "reason"),
                     (SKIP_REPORTED, "mutation"), (TEST_REFUSED, "mutation"),
                     (NAMED, "signature"), (VALID, "mutation")):
        group = [r for r in reads if r["cls"] == cls]
        if not group:
            continue
        sigs: dict[str, list[dict[str, Any]]] = defaultdict(list)
        for r in group:
            sig = r.get(key) or "?"
            if cls == SILENT:
                sig = re.sub(r"^(test|channel) \S+:", r"\1 X:", sig)
                if not sig.startswith("renamed key"):
                    sig = re.sub(r"'[^']*'|\"[^\"]*\"", "'S'", sig)
                sig = re.sub(r"-?\b\d[\d.e+-]*|\b(nan|inf)\b", "N", sig)
            sigs[sig].append(r)
        limit = 12 if cls in (NAMED, VALID, LINE_CUT, SKIP_REPORTED, TEST_REFUSED) else 1000
        out += ["", f"### {cls}: {len(group):,} in {len(sigs)} groups", ""]
        for number, (sig, members) in enumerate(
                sorted(sigs.items(), key=lambda kv: -len(kv[1]))[:limit]):
            first = members[0]
            where = ""
            if cls in (*READER_GATE, UNNAMED):
                folder = repro / f"{_slug(cls)}_{number:02d}"
                seed = next(s for s in seeds if s.name == first["seed"]) if first.get(
                    "seed") else None
                if seed is not None:
                    seed_, mutation = make_case(args.seed, first["index"], seeds, data)
                    write_case(folder, seed_, mutation, seed_folder)
                    (folder / "REPRODUCE.txt").write_text(
                        f"reader: {seed.reader}\nfile: {seed.main.name}\nseed case: {seed.name}"
                        f"\nmutation of {mutation.target}: {mutation.kind}: {mutation.detail}"
                        f"\noutcome: {cls}: {first.get('message') or first.get('reason')}\n"
                        f"replay: python3 bench/fuzz_campaign.py --seed {args.seed} "
                        f"--replay {first['index']}\n")
                    where = f" [{folder.relative_to(args.out)}]"
            seeds_hit = Counter(m.get("seed") for m in members)
            hits = ", ".join(f"{k} {v}" for k, v in seeds_hit.most_common(4))
            out.append(f"- **{sig}** x{len(members)} ({hits}){where}")
            for example in members[:2 if cls in (*READER_GATE, UNNAMED) else 1]:
                out.append(f"    - #{example['index']} {example.get('seed')} / "
                           f"{example.get('target')}: {example.get('mutation')} "
                           f"{example.get('detail', '')[:100]} -> "
                           f"{(example.get('message') or example.get('reason') or '')[:200]}")
    return out


def _slug(text: str) -> str:
    return re.sub(r"[^a-z]+", "_", text.lower()).strip("_")


def replay(args: argparse.Namespace, seeds: list[Seed], seed_folder: Path) -> int:
    """Rebuild input ``args.replay`` in ``OUT/replay`` and read it here, with the traceback."""
    data = {sf.name: (seed_folder / sf.name).read_bytes() for s in seeds for sf in s.files}
    seed, mutation = make_case(args.seed, args.replay, seeds, data)
    path = write_case(args.out / "replay", seed, mutation, seed_folder)
    print(f"{seed.name} ({seed.reader}) {mutation.target}: {mutation.kind} {mutation.detail}")
    print(f"reading {path}")
    result = Worker(args.seed, seeds, seed_folder, args.out / "replay_scratch").run(args.replay)
    print(json.dumps(result, indent=2))
    READERS[seed.reader](path)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seed", type=int, default=1, help="campaign seed (default 1)")
    parser.add_argument("--n", type=int, default=25_000, help="mutated reader inputs")
    parser.add_argument("--cli", type=int, default=400, help="command-line runs")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes")
    parser.add_argument("--timeout", type=float, default=20.0,
                        help="seconds per reader input before it counts as a hang")
    parser.add_argument("--memory-mb", type=int, default=3072,
                        help="address-space limit of a reader worker [MiB] (0: none)")
    parser.add_argument("--out", type=Path, default=Path("/tmp/fuzz"), help="output folder")
    parser.add_argument("--replay", type=int, metavar="INDEX",
                        help="rebuild and read one input, showing its traceback")
    parser.add_argument("--quiet", dest="progress", action="store_false",
                        help="no progress lines on stderr")
    parser.add_argument("--from-results", action="store_true",
                        help="report again from OUT/reads.jsonl and OUT/cli.jsonl, no runs")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    seed_folder = args.out / "seeds"
    seeds = build_seeds(seed_folder)
    for seed in seeds:
        fp = fingerprint(READERS[seed.reader](seed_folder / seed.main.name))
        if fp["problems"]:
            raise SystemExit(f"seed {seed.name} reads with problems: {fp['problems']}")
    if args.replay is not None:
        return replay(args, seeds, seed_folder)
    if args.from_results:
        reads, clis = ([json.loads(line) for line in (args.out / name).read_text().splitlines()]
                       for name in ("reads.jsonl", "cli.jsonl"))
        return report(args, seeds, seed_folder, reads, clis)
    t0 = time.monotonic()
    reads = run_readers(args, seeds, seed_folder) if args.n else []
    t_reads = time.monotonic() - t0
    clis = run_cli(args, seeds, seed_folder) if args.cli else []
    t_cli = time.monotonic() - t0 - t_reads
    status = report(args, seeds, seed_folder, reads, clis)
    print(f"\nreaders {t_reads:.0f} s, command line {t_cli:.0f} s, {args.jobs} jobs; "
          f"outputs in {args.out}; exit {status}")
    return status


if __name__ == "__main__":
    sys.exit(main())
