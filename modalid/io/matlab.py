"""MATLAB ``.mat`` files of analysers: time channels, hit arrays and complex FRFs.

Read with :func:`scipy.io.loadmat`, which covers MAT-file versions 4 to 7.2 (what MATLAB
writes by default). Version 7.3 files are HDF5 containers; they are refused with a message
saying how to save them (``save(..., '-v7')``), since reading them would add h5py as a
dependency for one file format.

What to read is said by a sidecar ``run.mat.json`` (or ``.toml``), or by the ``variables=``
argument (``--variables`` on the command line). The sidecar::

    {"fs": 4096,
     "channels": [{"variable": "F", "name": "force", "unit": "N", "node": 1,
                   "direction": "+Z"},
                  {"variable": "A", "name": "acc3", "unit": "g"}]}

reads the vectors ``F`` and ``A`` as the channels of a record (``variable`` defaults to the
channel's name; the other keys are those of the ``.npy`` sidecar). With ``"hits": "X"``, the
array ``X`` shaped (hits, channels, samples) is read as one record per hit, ``channels``
describing its channel axis in order (an impact test's hits as an NI system saves them). An
FRF::

    {"frf": "H", "freq": "f", "unit": "g/N",
     "output": {"name": "acc3", "node": 3, "direction": "+Z"},
     "input": {"name": "hammer", "node": 1, "direction": "+Z"}}

reads the complex vector ``H`` over the frequency vector ``f`` [Hz] (or ``"f0"`` and
``"df"`` instead of ``"freq"``). Without a sidecar, ``variables=("H", "f")`` names the FRF
and its frequency vector (the unit then from ``unit=``); and a file holding exactly one
complex vector and one real vector of the same length, named ``f``, ``freq``,
``frequency`` or ``Hz``, is read as that FRF. :func:`mat_contents` lists what a file holds
(``modalid info`` shows it).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modalid.errors import InputFileError, UnitError
from modalid.frf import FRF, FRFQuantity
from modalid.io._common import (
    load_sidecar,
    parse_frequency,
    require_file,
    sidecar_of,
)
from modalid.io._npy_common import sidecar_channel
from modalid.io._schema import (
    NPY_CHANNEL,
    Key,
    canonical_direction,
    check_metadata,
    check_table,
    direction,
    node,
    non_empty,
    positive,
)
from modalid.records import Channel, Record, Source
from modalid.units import parse_frf_unit

__all__ = ["MAT_SIDECAR", "mat_contents", "read_mat_frf", "read_mat_hits", "read_mat_record"]

_DOF = {"name": Key(("text",), check=non_empty), "node": Key(("integer",), check=node),
        "direction": Key(("text",), check=direction)}
MAT_SIDECAR = {
    "fs": Key(("number", "text"), check=positive),
    "channels": Key(("list",), check=non_empty),
    "hits": Key(("text",), check=non_empty),
    "frf": Key(("text",), check=non_empty),
    "freq": Key(("text",), check=non_empty),
    "f0": Key(("number", "text")),
    "df": Key(("number", "text"), check=positive),
    "unit": Key(("text",), check=non_empty),
    "output": Key(("table",)),
    "input": Key(("table",)),
    "pod_length": Key(("number", "text"), check=positive),
    "metadata": Key(("table",)),
}
_MAT_CHANNEL = {**NPY_CHANNEL, "variable": Key(("text",), check=non_empty)}
_FREQ_NAMES = ("f", "freq", "frequency", "hz", "frequencies")


def _load(path: Path) -> dict[str, NDArray[Any]]:
    """The numeric variables of a .mat file (MATLAB's own ``__header__`` keys left out)."""
    from scipy.io import loadmat

    with open(path, "rb") as handle:
        head = handle.read(128)
    if b"MATLAB 7.3" in head or head[:8] == b"\x89HDF\r\n\x1a\n":
        raise InputFileError(path, "MATLAB v7.3 (HDF5) file: save it with save(..., '-v7') "
                             "(scipy reads versions up to 7.2)")
    try:
        content = loadmat(path, squeeze_me=False, mat_dtype=False)
    except NotImplementedError as err:  # v7.3 without the header text
        raise InputFileError(path, f"MATLAB v7.3 (HDF5) file: save it with save(..., '-v7') "
                             f"({err})") from err
    except (ValueError, TypeError, OSError, EOFError) as err:
        raise InputFileError(path, f"not a readable MATLAB file: {type(err).__name__}: "
                             f"{err}") from err
    return {k: v for k, v in content.items() if not k.startswith("__")}


def mat_contents(path: str | Path) -> list[dict[str, Any]]:
    """Every variable of a .mat file: name, shape, kind (real / complex / other)."""
    path = require_file(path)
    rows = []
    for name, value in _load(path).items():
        array = np.asarray(value)
        kind = ("complex" if np.iscomplexobj(array) else "real") if array.dtype.kind in "biufc" \
            else array.dtype.name
        rows.append({"name": name, "shape": list(array.shape), "kind": kind})
    return rows


def _listing(variables: dict[str, Any]) -> str:
    return ", ".join(f"{name} {'x'.join(map(str, np.shape(v)))}"
                     for name, v in variables.items()) or "none"


def _numeric(variables: dict[str, Any], name: str, path: Path, *, complex_ok: bool = False
             ) -> NDArray[Any]:
    if name not in variables:
        raise InputFileError(path, f"no variable '{name}' (the file holds: "
                             f"{_listing(variables)})")
    array = np.asarray(variables[name])
    if array.dtype.kind not in ("biufc" if complex_ok else "biuf"):
        raise InputFileError(path, f"variable '{name}' holds {array.dtype} values, not "
                             f"{'numbers' if complex_ok else 'real numbers'}")
    if not np.all(np.isfinite(array)):
        bad = int(np.flatnonzero(~np.isfinite(array.ravel()))[0])
        raise InputFileError(path, f"variable '{name}' holds NaN / inf (element {bad})")
    return array


def _vector(variables: dict[str, Any], name: str, path: Path, *, complex_ok: bool = False
            ) -> NDArray[Any]:
    array = _numeric(variables, name, path, complex_ok=complex_ok)
    if array.ndim > 2 or (array.ndim == 2 and min(array.shape) != 1):
        raise InputFileError(path, f"variable '{name}' is {'x'.join(map(str, array.shape))}, "
                             "not a vector")
    return array.ravel()


def _side(path: Path) -> tuple[dict[str, Any], Path | None]:
    side_path = sidecar_of(path)
    if side_path is None:
        return {}, None
    side = load_sidecar(side_path)
    check_table(side, MAT_SIDECAR, side_path)
    for index, spec in enumerate(side.get("channels", [])):
        if not isinstance(spec, dict):
            raise InputFileError(side_path, "must be a table", f"key 'channels[{index}]'")
        check_table(spec, _MAT_CHANNEL, side_path, f"channels[{index}].")
    for role in ("output", "input"):
        if role in side:
            check_table(side[role], _DOF, side_path, f"{role}.")
    check_metadata(side.get("metadata", {}), side_path)
    return side, side_path


def _rate(side: dict[str, Any], variables: dict[str, Any], where: Path) -> float:
    value: Any = side.get("fs")
    if value is None:
        for name in ("fs", "Fs", "FS", "sample_rate", "SampleRate"):
            if name in variables and np.size(variables[name]) == 1:
                value = float(np.asarray(variables[name]).ravel()[0])
                break
    if value is None:
        raise InputFileError(where, "no sampling rate: 'fs' in the sidecar or a scalar "
                             "variable fs")
    fs = parse_frequency(value) if isinstance(value, str) else float(value)
    if not (np.isfinite(fs) and fs > 0):
        raise InputFileError(where, f"sampling rate must be > 0 Hz, got {value!r}")
    return fs


def _record_channels(side: dict[str, Any], side_path: Path | None, path: Path,
                     variables: Sequence[str] | None) -> list[dict[str, Any]]:
    specs = list(side.get("channels", []))
    if not specs and variables:
        specs = []
        for item in variables:
            name, _, unit = item.partition(":")
            if not unit:
                raise InputFileError(path, f"--variables {item}: a time channel needs its "
                                     "unit (NAME:UNIT, e.g. force:N acc:g) or a sidecar")
            specs.append({"name": name, "unit": unit})
    if not specs:
        raise InputFileError(path, "no channels chosen: give a sidecar "
                             f"{path.name}.json with 'channels', or --variables NAME:UNIT ...")
    return specs


def read_mat_record(path: str | Path, *, variables: Sequence[str] | None = None,
                    strict: bool = False) -> Record:
    """A time record from vectors of a .mat file (see the module docstring).

    Raises
    ------
    InputFileError
        No usable variable, vectors of different lengths, no sampling rate, a v7.3 file,
        a bad sidecar (names the key), a ``hits`` array (read it with
        :func:`read_mat_hits`).
    """
    path = require_file(path)
    side, side_path = _side(path)
    if "hits" in side:
        raise InputFileError(side_path or path, "holds hits (key 'hits'): read with "
                             "read_mat_hits (modalid frf does)")
    content = _load(path)
    specs = _record_channels(side, side_path, path, variables)
    fs = _rate(side, content, side_path or path)
    rows, channels = [], []
    for index, spec in enumerate(specs):
        channel, factor = sidecar_channel(index, spec, {}, side_path or path)
        vector = _vector(content, spec.get("variable", spec["name"]), path)
        rows.append(vector.astype(float) * factor)
        channels.append(channel)
    lengths = {len(r) for r in rows}
    if len(lengths) > 1:
        shown = ", ".join(f"{c.name} {len(r)}" for c, r in zip(channels, rows, strict=True))
        raise InputFileError(path, f"channels of different lengths ({shown} samples)")
    return Record(samples=np.vstack(rows), fs=fs, channels=tuple(channels),
                  source=Source.from_file(path), metadata=side.get("metadata", {}))


def read_mat_hits(path: str | Path, *, strict: bool = False) -> list[Record]:
    """One record per hit from an array (hits, channels, samples) named by ``hits``."""
    path = require_file(path)
    side, side_path = _side(path)
    if "hits" not in side:
        raise InputFileError(path, "no 'hits' key in the sidecar")
    content = _load(path)
    array = _numeric(content, side["hits"], path)
    specs = list(side.get("channels", []))
    if array.ndim != 3 or array.shape[1] != len(specs):
        raise InputFileError(path, f"variable '{side['hits']}' is "
                             f"{'x'.join(map(str, array.shape))}; hits are (hits, channels, "
                             f"samples) with {len(specs)} channels (the sidecar's)")
    fs = _rate(side, content, side_path or path)
    made = [sidecar_channel(i, spec, {}, side_path or path) for i, spec in enumerate(specs)]
    factors = np.array([factor for _, factor in made])[:, np.newaxis]
    channels = tuple(channel for channel, _ in made)
    source = Source.from_file(path)
    return [Record(samples=array[h].astype(float) * factors, fs=fs, channels=channels,
                   source=Source(path=f"{path}[hit {h + 1}]", sha256=source.sha256,
                                 datasets=(h,)))
            for h in range(array.shape[0])]


def holds_hits(path: str | Path) -> bool:
    """Whether the .mat file's sidecar names a hits array."""
    side_path = sidecar_of(Path(path))
    return side_path is not None and "hits" in load_sidecar(side_path)


def read_mat_frf(path: str | Path, *, variables: Sequence[str] | None = None,
                 unit: str | None = None, strict: bool = False) -> FRF:
    """One FRF (one output, one input) from a complex vector of a .mat file."""
    path = require_file(path)
    side, _ = _side(path)
    content = _load(path)
    name, freq_name = side.get("frf"), side.get("freq")
    if variables:
        name = variables[0]
        freq_name = variables[1] if len(variables) > 1 else freq_name
    if name is None:
        complex_vectors = [k for k, v in content.items()
                           if np.iscomplexobj(v) and np.size(v) == max(np.shape(v), default=0)]
        freq_vectors = [k for k in content if k.lower() in _FREQ_NAMES]
        if len(complex_vectors) != 1 or len(freq_vectors) != 1:
            raise InputFileError(path, "which variable is the FRF? Give a sidecar with 'frf' "
                                 "and 'freq', or --variables FRF FREQ (the file holds: "
                                 f"{_listing(content)})")
        name, freq_name = complex_vectors[0], freq_vectors[0]
    values = _vector(content, name, path, complex_ok=True).astype(complex)
    if freq_name is not None:
        freq = _vector(content, freq_name, path).astype(float)
    elif "df" in side:
        f0 = side.get("f0", 0.0)
        start = parse_frequency(f0) if isinstance(f0, str) else float(f0)
        step = parse_frequency(side["df"]) if isinstance(side["df"], str) else float(side["df"])
        freq = start + step * np.arange(values.size)
    else:
        raise InputFileError(path, f"no frequency axis for '{name}': 'freq' (a variable) or "
                             "'df' in the sidecar, or --variables FRF FREQ")
    if freq.size != values.size:
        raise InputFileError(path, f"'{name}' has {values.size} values, its frequency axis "
                             f"{freq.size}")
    label = unit or side.get("unit")
    if not label:
        raise UnitError("", f"{path}: no unit for '{name}': give --unit or 'unit' in the "
                        "sidecar")
    try:
        out_q, in_q, factor = parse_frf_unit(label)
    except UnitError as err:
        raise UnitError(label, f"{path}: {err}") from err
    out_spec, in_spec = side.get("output", {}), side.get("input", {})
    output = Channel(out_spec.get("name", "response"), out_q, node=out_spec.get("node"),
                     direction=canonical_direction(out_spec["direction"])
                     if "direction" in out_spec else None)
    load = Channel(in_spec.get("name", "reference"), in_q, node=in_spec.get("node"),
                   direction=canonical_direction(in_spec["direction"])
                   if "direction" in in_spec else None)
    if freq[0] < 0 or np.any(np.diff(freq) <= 0):
        raise InputFileError(path, f"frequency vector '{freq_name}' must be >= 0 Hz and "
                             "strictly increasing")
    base = Source.from_file(path)
    return FRF(freq=freq, values=values[np.newaxis, np.newaxis, :] * factor,
               quantity=FRFQuantity.from_order(out_q.derivative_order or 0), outputs=(output,),
               inputs=(load,), estimator="file",
               source=Source(path=base.path, sha256=base.sha256,
                             settings={"reader": "matlab", "variable": name, "unit": label}))
