"""Impact hits saved as one array (hits, channels, samples): ``.npy`` and MATLAB ``.mat``.

An NI or other acquisition system often saves an impact test as one array, a row per hit.
Each row is read as a record of one hit (:mod:`modalid.impact` frames and checks it like any
other hit). ``hits.npy`` holds the array, ``hits.npy.json`` describes it as the ``.npy``
sidecar does (:mod:`modalid.io.npy`), with ``"layout": "hits_channels_samples"`` (which may
be left out: a 3-D array is read as hits)::

    {"fs": 4096, "layout": "hits_channels_samples",
     "channels": [{"name": "force", "unit": "N"}, {"name": "acc3", "unit": "g"}]}

For a ``.mat`` file, the sidecar's ``"hits"`` key names the array
(:func:`modalid.io.matlab.read_mat_hits`). Hits of one file share one length by
construction; hits in several files are framed to one length by the impact workflow.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from modalid.errors import InputFileError
from modalid.io._common import load_sidecar, parse_frequency, require_file, sidecar_of
from modalid.io._npy_common import npy_header, sidecar_channel, sidecar_value
from modalid.io._schema import NPY_CHANNEL, NPY_SIDECAR, Key, check_metadata, check_table, one_of
from modalid.io.matlab import holds_hits as _mat_holds_hits
from modalid.io.matlab import read_mat_hits
from modalid.records import Record, Source

__all__ = ["HITS_SIDECAR", "holds_hits", "read_hits", "write_npy_hits"]

HITS_SIDECAR = {**NPY_SIDECAR, "layout": Key(("text",), check=one_of("hits_channels_samples"))}


def holds_hits(path: str | Path) -> bool:
    """Whether a file holds hits: a 3-D ``.npy`` array, or a ``.mat`` whose sidecar names one."""
    path = Path(path)
    suffix = path.suffix.lower()
    if not path.is_file():
        return False
    if suffix == ".npy":
        try:
            return len(npy_header(path)[0]) == 3
        except InputFileError:
            return False
    if suffix == ".mat":
        try:
            return _mat_holds_hits(path)
        except InputFileError:
            return False
    return False


def read_hits(path: str | Path) -> list[Record]:
    """One record per hit of a hits file (see the module docstring).

    Raises
    ------
    InputFileError
        Not 3-D, channel axis not matching the sidecar, no sidecar, bad sidecar (names the
        key), NaN / inf samples (names the hit and channel).
    """
    path = require_file(path)
    if path.suffix.lower() == ".mat":
        return read_mat_hits(path)
    shape, _, _ = npy_header(path)
    side_path = sidecar_of(path)
    if side_path is None:
        raise InputFileError(path, f"no sidecar {path.name}.json describing fs and the "
                             "channels")
    side = load_sidecar(side_path)
    check_table(side, HITS_SIDECAR, side_path)
    for index, spec in enumerate(side["channels"]):
        if not isinstance(spec, dict):
            raise InputFileError(side_path, "must be a table", f"key 'channels[{index}]'")
        check_table(spec, NPY_CHANNEL, side_path, f"channels[{index}].")
    check_metadata(side.get("metadata", {}), side_path)
    if len(shape) != 3 or shape[1] != len(side["channels"]):
        raise InputFileError(path, f"array {shape} is not (hits, channels, samples) with "
                             f"{len(side['channels'])} channels (the sidecar's)")
    fs = sidecar_value(side, "fs", parse_frequency, side_path)
    made = [sidecar_channel(i, spec, {}, side_path) for i, spec in enumerate(side["channels"])]
    channels = tuple(channel for channel, _ in made)
    factors = np.array([factor for _, factor in made])[:, np.newaxis]
    array = np.load(path, mmap_mode="r")
    source = Source.from_file(path)
    records = []
    for h in range(shape[0]):
        samples = np.asarray(array[h], dtype=float) * factors
        bad = ~np.isfinite(samples)
        if bad.any():
            row, col = np.argwhere(bad)[0]
            raise InputFileError(path, f"channel '{channels[row].name}': NaN / inf at sample "
                                 f"{col}", f"hit {h + 1}")
        records.append(Record(samples=samples, fs=fs, channels=channels,
                              source=Source(path=source.path, sha256=source.sha256,
                                            datasets=(h,)),
                              metadata=side.get("metadata", {})))
    return records


def write_npy_hits(records: list[Record], path: str | Path) -> Path:
    """Write records of one hit each, of one length, as a (hits, channels, samples) ``.npy``
    with its sidecar (SI units)."""
    import json

    from modalid.io.atomic import atomic_write, atomic_write_text

    path = Path(path)
    first = records[0]
    if any(r.n_samples != first.n_samples or r.channels != first.channels for r in records):
        raise ValueError("hits must share channels and length")
    array = np.stack([np.asarray(r.samples) for r in records])

    def write(temporary: Path) -> None:
        with open(temporary, "wb") as handle:
            np.save(handle, array)

    side = {"fs": first.fs, "layout": "hits_channels_samples",
            "channels": [{k: v for k, v in (("name", c.name), ("unit", c.unit),
                                            ("node", c.node), ("direction", c.direction))
                          if v is not None} for c in first.channels]}
    atomic_write_text(path.with_name(path.name + ".json"), json.dumps(side, indent=2) + "\n")
    return atomic_write(path, write)
