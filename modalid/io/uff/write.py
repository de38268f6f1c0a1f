"""Records and FRFs to UFF 58 (ASCII or binary 58b), atomically (see :mod:`modalid.io.uff`)."""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyuff
from numpy.typing import NDArray

from modalid.errors import ChannelError, OutputPathError
from modalid.frf import FRF
from modalid.io._common import (
    DIRECTION_CODES,
    format_sensitivity,
    format_tokens,
    source_files,
)
from modalid.io.atomic import atomic_write
from modalid.io.uff._codes import (
    ABSCISSA_FREQUENCY,
    ABSCISSA_TIME,
    COHERENCE_FUNCTION,
    FRF_FUNCTION,
    ID_WIDTH,
    QUANTITY_SPEC,
    SI_UNITS_164,
    TIME_FUNCTION,
)
from modalid.io.uff._load import innermost_message
from modalid.records import Channel, Record
from modalid.units import si_unit


def _id_line(text: str, what: str) -> str:
    text = text or "NONE"
    if len(text) > ID_WIDTH or "\n" in text or "\r" in text:
        raise ChannelError(what, f"does not fit a UFF ID line (80 characters): '{text}'")
    return text


def _direction_code(channel: Channel) -> int:
    if channel.direction is None:
        return 0
    label = channel.direction.upper()
    if label in DIRECTION_CODES:
        return DIRECTION_CODES[label]
    if "+" + label in DIRECTION_CODES:
        return DIRECTION_CODES["+" + label]
    raise ChannelError(channel.name, f"direction '{channel.direction}' has no UFF code "
                       "(use +X, -Y, +RZ, ...)")


def _ordinate_fields(channel: Channel, prefix: str) -> dict[str, Any]:
    return {
        f"{prefix}_spec_data_type": QUANTITY_SPEC.get(channel.quantity, 0),
        f"{prefix}_axis_lab": channel.quantity.value[:20],
        f"{prefix}_axis_units_lab": si_unit(channel.quantity),
    }


def _set58(
    *,
    binary: bool,
    func_type: int,
    func_id: int,
    ids: Sequence[str],
    response: tuple[int, int],
    reference: tuple[int, int],
    data: NDArray[Any],
    x: NDArray[np.float64],
    even: bool,
    abscissa: tuple[int, str, str],
    ordinate: Mapping[str, Any],
    denominator: Mapping[str, Any] | None,
) -> dict[str, Any]:
    spec, label, unit = abscissa
    content: dict[str, Any] = {
        "type": 58, "binary": int(binary), "func_type": func_type, "func_id": func_id,
        "ver_num": 0, "load_case_id": 0,
        "id1": ids[0], "id2": ids[1], "id3": ids[2], "id4": ids[3], "id5": ids[4],
        "rsp_ent_name": "NONE", "rsp_node": response[0], "rsp_dir": response[1],
        "ref_ent_name": "NONE", "ref_node": reference[0], "ref_dir": reference[1],
        "abscissa_spacing": int(even), "data": data, "x": x,
        "abscissa_spec_data_type": spec, "abscissa_axis_lab": label,
        "abscissa_axis_units_lab": unit,
        "ordinate_spec_data_type": 0, "ordinate_axis_lab": "NONE",
        "ordinate_axis_units_lab": "NONE",
        "orddenom_spec_data_type": 0, "orddenom_axis_lab": "NONE",
        "orddenom_axis_units_lab": "NONE",
        "z_axis_spec_data_type": 0, "z_axis_axis_lab": "NONE", "z_axis_axis_units_lab": "NONE",
    }
    content.update(ordinate)
    if denominator is not None:
        content.update(denominator)
    return content


def _write_sets(target: Path, sets: Sequence[dict[str, Any]], path: Path) -> None:
    """Append ``sets`` to the new empty file ``target`` one by one (never mode="overwrite")."""
    writer = pyuff.UFF(str(target))
    for index, content in enumerate(sets):
        try:
            # pyuff 2.5.8 leaves the text handle it reopens after a binary block to the
            # garbage collector (flushed and closed when _write58 returns): silence only that
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ResourceWarning)
                writer.write_sets(content, mode="add")
        except Exception as err:  # pyuff raises bare Exception
            raise OutputPathError(
                f"{path}: pyuff cannot write set {index}: {innermost_message(err)}"
            ) from err


def write_uff_record(
    record: Record,
    path: str | Path,
    *,
    binary: bool = False,
    inputs: Sequence[str | Path] = (),
) -> Path:
    """Write a time record as UFF dataset 58 time responses (one set per channel).

    Parameters
    ----------
    record : Record
        The record; samples are written in SI units with their unit labels.
    path : str or Path
        Output file, written atomically; never one of ``inputs`` or the record's source.
    binary : bool
        Binary 58b (float64, exact) instead of ASCII (12 significant digits).
    inputs : sequence of str or Path
        Further files that must not be overwritten.

    Returns
    -------
    Path
        ``path``.

    Notes
    -----
    ID line 1 is the channel name; ID line 2 ``fs=<rate> Hz``; ID line 4
    ``pod_length=<L> m`` (or ``NONE``); ID line 5 ``sensitivity=<s> V/<unit>`` when the
    channel's sensitivity is not 1. A channel without node / direction gets node 0 / scalar
    (0), read back as None. The output is byte-identical for identical input.
    """
    path = Path(path)
    fs_token = _id_line(format_tokens({"fs": f"{record.fs!r} Hz"}), "fs")
    pod_token = "NONE" if record.pod_length is None else format_tokens(
        {"pod_length": f"{record.pod_length!r} m"}
    )
    sets: list[dict[str, Any]] = [dict(SI_UNITS_164)]
    dt = 1.0 / record.fs
    time = np.arange(record.n_samples) * dt
    for row, channel in enumerate(record.channels):
        data = np.array(record.samples[row], dtype=np.float64)
        bad = ~np.isfinite(data)
        if bad.any():
            raise ChannelError(channel.name, f"{int(bad.sum())} NaN / inf samples cannot be "
                               "written (pyuff would write them as 0)",
                               None if record.source is None else record.source.path)
        sensitivity = "NONE" if channel.sensitivity == 1.0 else format_tokens(
            {"sensitivity": format_sensitivity(channel.quantity, channel.sensitivity)}
        )
        sets.append(_set58(
            binary=binary, func_type=TIME_FUNCTION, func_id=row + 1,
            ids=[_id_line(channel.name, channel.name), fs_token, "NONE", pod_token,
                 _id_line(sensitivity, channel.name)],
            response=(channel.node or 0, _direction_code(channel)),
            reference=(0, 0),
            data=data, x=time, even=True,
            abscissa=(ABSCISSA_TIME, "Time", "s"),
            ordinate=_ordinate_fields(channel, "ordinate"),
            denominator=None,
        ))
    atomic_write(path, lambda tmp: _write_sets(tmp, sets, path),
                 inputs=(*inputs, *source_files(record)))
    return path


def write_uff_frf(
    frf: FRF,
    path: str | Path,
    *,
    binary: bool = False,
    inputs: Sequence[str | Path] = (),
) -> Path:
    """Write FRFs and coherence as UFF dataset 58 (function types 4 and 6).

    Parameters
    ----------
    frf : FRF
        The FRFs, in SI units.
    path : str or Path
        Output file, written atomically; never one of ``inputs`` or the FRF's source files.
    binary : bool
        Binary 58b (float64, exact) instead of ASCII (12 significant digits).
    inputs : sequence of str or Path
        Further files that must not be overwritten.

    Returns
    -------
    Path
        ``path``.

    Notes
    -----
    One set per output / input pair (outputs outer), then one coherence set per output.
    Record 6 holds the output node / direction as response and the input's as reference
    (nodes default to 1.. for outputs and 101.. for inputs); ID line 2 holds
    ``response=<output>; reference=<input>``, ID line 3 ``pod_length=<L> m`` when the FRF
    has one (else ``NONE``), ID line 4 ``estimator=..; n_averages=..``,
    ID line 5 ``f0=.. Hz; df=.. Hz; window_decay_rate=.. 1/s``. The ordinate is the output's
    SI unit (specific type 8 / 11 / 12) over the input's (type 13), as sdypy-EMA expects.
    """
    path = Path(path)
    freq = frf.freq
    if freq.size < 2:
        raise ValueError(f"{path}: a UFF FRF needs at least two frequency lines")
    even = freq.size > 1 and bool(np.allclose(np.diff(freq), frf.df, rtol=1e-9, atol=0.0))
    axis_tokens = {"f0": f"{float(freq[0])!r} Hz", "df": f"{frf.df!r} Hz"} if even else {}
    id5 = _id_line(format_tokens(
        {**axis_tokens, "window_decay_rate": f"{frf.window_decay_rate!r} 1/s"}
    ), "window")
    info = {"estimator": str(frf.estimator)}
    if frf.n_averages is not None:
        info["n_averages"] = str(frf.n_averages)
    id4 = _id_line(format_tokens(info), "estimator")
    id3 = "NONE" if frf.pod_length is None else format_tokens(
        {"pod_length": f"{frf.pod_length!r} m"})
    for channel in (*frf.outputs, *frf.inputs):
        if any(c in channel.name for c in ";="):
            raise ChannelError(channel.name, "cannot be written in a UFF ID-line token "
                               "(no ';' or '=')", path)
    dofs_out = [(ch.node or o + 1, _direction_code(ch)) for o, ch in enumerate(frf.outputs)]
    dofs_in = [(ch.node or 101 + i, _direction_code(ch)) for i, ch in enumerate(frf.inputs)]
    abscissa = (ABSCISSA_FREQUENCY, "Frequency", "Hz")
    sets: list[dict[str, Any]] = [dict(SI_UNITS_164)]
    for o, out in enumerate(frf.outputs):
        for i, inp in enumerate(frf.inputs):
            description = f"{frf.estimator} {frf.quantity.value} {out.name}/{inp.name}"
            sets.append(_set58(
                binary=binary, func_type=FRF_FUNCTION, func_id=len(sets),
                ids=[description[:ID_WIDTH],
                     _id_line(format_tokens({"response": out.name, "reference": inp.name}),
                              out.name),
                     id3, id4, id5],
                response=dofs_out[o], reference=dofs_in[i],
                data=np.array(frf.values[o, i], dtype=np.complex128), x=np.array(freq),
                even=even, abscissa=abscissa,
                ordinate=_ordinate_fields(out, "ordinate"),
                denominator=_ordinate_fields(inp, "orddenom"),
            ))
    if frf.coherence is not None:
        for o, out in enumerate(frf.outputs):
            tokens = {"response": out.name}
            if frf.n_inputs == 1:
                tokens["reference"] = frf.inputs[0].name
            else:
                tokens["coherence"] = "multiple"
            sets.append(_set58(
                binary=binary, func_type=COHERENCE_FUNCTION, func_id=len(sets),
                ids=[f"coherence {out.name}"[:ID_WIDTH],
                     _id_line(format_tokens(tokens), out.name), id3, id4, id5],
                response=dofs_out[o],
                reference=dofs_in[0] if frf.n_inputs == 1 else (0, 0),
                data=np.array(frf.coherence[o], dtype=np.float64), x=np.array(freq),
                even=even, abscissa=abscissa,
                ordinate={"ordinate_axis_lab": "Coherence"}, denominator=None,
            ))
    atomic_write(path, lambda tmp: _write_sets(tmp, sets, path),
                 inputs=(*inputs, *source_files(frf)))
    return path
