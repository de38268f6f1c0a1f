"""UFF 58 time series to a :class:`~modalid.records.Record` (see :mod:`modalid.io.uff`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modalid.errors import ChannelError, InputFileError
from modalid.io._common import (
    parse_frequency,
    rate_matches_interval,
    require_file,
    resolve_voltage,
    snap_rate,
    to_si,
)
from modalid.io.uff._codes import FRF_FUNCTION
from modalid.io.uff._fields import (
    agreeing_value,
    channel_names,
    describe_set,
    direction_of,
    dof_name,
    even_axis,
    function_kind,
    function_type,
    id_tokens,
    is_time,
    label_text,
    pod_length_of,
    positive_token,
    refuse_skipped,
    unit_factors,
    unit_of,
    unread_sets,
)
from modalid.io.uff._load import UnitFactors, load_uff
from modalid.records import Channel, Record, Source


def read_uff_record(
    path: str | Path,
    *,
    channels: Sequence[str] | None = None,
    sensitivities: Mapping[str, str] | None = None,
    strict: bool = False,
) -> Record:
    """Time record from the dataset 58 time responses of a UFF file (ASCII or binary 58b).

    Parameters
    ----------
    path : str or Path
        The ``.uff`` / ``.unv`` file.
    channels : sequence of str, optional
        Names of the channels to keep, in this order (default: all, in file order).
    sensitivities : mapping of str to str, optional
        Sensor sensitivity per channel name for channels stored in volts, as
        ``"<value> <V|mV>/<unit>"`` (``"100 mV/g"``, ``"2.25 mV/N"``); applied at ingest.
    strict : bool
        Refuse a file holding sets that are not read (datasets other than 58 / 151 / 164,
        dataset-58 functions other than time responses) instead of listing them in
        ``Record.source.skipped``.

    Returns
    -------
    Record
        Samples (n_channels, n_samples) in SI units, the sampling rate [Hz], the pod length
        [m] where a ``pod_length`` token gives it, and the source (path, sha256, set indices
        read, and (set index, reason) of every set skipped).

    Raises
    ------
    InputFileError
        Missing, empty, truncated or garbled file; no dataset 58; no time response in it;
        time sets of different sampling interval, start or length; with ``strict=True``, a
        skipped set.
    ChannelError
        NaN / inf samples; a requested or sensitivity channel that does not exist.
    UnitError
        Unknown or contradictory units.
    """
    path = require_file(path)
    content = load_uff(path)
    sets = content.sets
    units = unit_factors(sets, path)
    sets58 = [(i, s) for i, s in enumerate(sets) if s["type"] == 58]
    if not sets58:
        found = ", ".join(str(s["type"]) for s in sets)
        raise InputFileError(path, f"holds no dataset 58 (datasets found: {found})")
    series = [(i, s) for i, s in sets58 if is_time(s)]
    skipped = sorted(unread_sets(sets) + [
        (i, f"dataset 58 {function_kind(s)}: not a time response")
        for i, s in sets58 if not is_time(s)
    ])
    if not series:
        raise InputFileError(
            path,
            f"holds no time response (function type 1); {describe_set(*sets58[0])}"
            + ("; read FRFs with read_uff_frf"
               if function_type(sets58[0][1]) == FRF_FUNCTION else ""),
            location=f"set {sets58[0][0]}",
        )
    if strict:
        refuse_skipped(skipped, path)

    indices = [i for i, _ in series]
    names = channel_names(
        [label_text(s.get("id1")) for _, s in series],
        [dof_name(s.get("rsp_node"), s.get("rsp_dir")) for _, s in series],
        indices,
    )
    fs = _record_rate(series, path)
    wanted = list(names) if channels is None else list(channels)
    for name in wanted:
        if name not in names:
            also = "; skipped: " + "; ".join(f"set {i}: {why}" for i, why in skipped) \
                if skipped else ""
            raise ChannelError(name, f"no such channel (channels: {', '.join(names)}{also})",
                               path)
    sensitivities = dict(sensitivities or {})
    for name in sensitivities:
        if name not in names:
            raise ChannelError(name, f"sensitivity given for a channel not in the file "
                               f"(channels: {', '.join(names)})", path)

    rows: list[NDArray[np.float64]] = []
    described: list[Channel] = []
    for name in wanted:
        index, set_content = series[names.index(name)]
        channel, row = _time_channel(name, index, set_content, units, sensitivities, path)
        described.append(channel)
        rows.append(row)
    metadata: dict[str, Any] = {}
    if content.normalised:
        metadata["normalised_copy"] = True
    return Record(
        samples=np.vstack(rows),
        fs=fs,
        channels=tuple(described),
        pod_length=pod_length_of(series, sets, path),
        source=Source.from_file(path, datasets=tuple(indices), skipped=tuple(skipped)),
        metadata=metadata,
    )


def _record_rate(series: Sequence[tuple[int, Mapping[str, Any]]], path: Path) -> float:
    """Common sampling rate of the time sets [Hz]; InputFileError when they differ."""
    first_index, first = series[0]
    start, dt = even_axis(first, f"set {first_index}", path)
    length = len(first["data"])
    if length < 2:
        raise InputFileError(path, f"a record needs at least two samples, the set holds "
                             f"{length}", f"set {first_index}")
    tokens: dict[str, float] = {}
    for index, content in series:
        where = f"set {index}"
        other_start, other_dt = even_axis(content, where, path)
        if not np.isclose(other_dt, dt, rtol=1e-9, atol=0.0) or len(content["data"]) != length:
            raise InputFileError(
                path,
                f"has dt={other_dt:g} s and {len(content['data'])} samples but set "
                f"{first_index} has dt={dt:g} s and {length}; one record needs one rate "
                "and one length",
                where,
            )
        if abs(other_start - start) > 0.01 * dt:
            raise InputFileError(
                path, f"starts at {other_start:g} s, set {first_index} at {start:g} s", where
            )
        token = positive_token(id_tokens(content), "fs", parse_frequency, path, where)
        if token is not None:
            tokens[where] = token
    fs = agreeing_value(tokens, "fs", path)
    if fs is None:
        return snap_rate(dt)
    if not rate_matches_interval(fs, dt):
        raise InputFileError(
            path, f"fs token {fs:g} Hz contradicts the abscissa increment {dt:g} s",
            f"set {first_index}",
        )
    return fs


def _time_channel(
    name: str,
    index: int,
    content: Mapping[str, Any],
    units: UnitFactors,
    sensitivities: Mapping[str, str],
    path: Path,
) -> tuple[Channel, NDArray[np.float64]]:
    where = f"{path} (set {index})"
    if np.iscomplexobj(content["data"]):
        raise InputFileError(path, "a time response must be real (record 7 data type "
                             "is complex)", f"set {index}")
    data = np.asarray(content["data"], dtype=np.float64)
    bad = ~np.isfinite(data)
    if bad.any():
        raise ChannelError(
            name,
            f"set {index}: {int(bad.sum())} NaN / inf samples, first at sample "
            f"{int(np.argmax(bad))}",
            path,
        )
    code = int(content.get("rsp_dir", 0) or 0)
    quantity, factor = unit_of(
        label_text(content.get("ordinate_axis_units_lab")),
        int(content.get("ordinate_spec_data_type", 0) or 0),
        abs(code) >= 4,
        units,
        where,
    )
    sensitivity = sensitivities.get(name, id_tokens(content).get("sensitivity"))
    quantity, factor, applied = resolve_voltage(name, quantity, factor, sensitivity, path)
    channel = Channel(
        name=name,
        quantity=quantity,
        sensitivity=applied,
        node=int(content.get("rsp_node", 0) or 0) or None,
        direction=direction_of(code),
    )
    return channel, to_si(data[np.newaxis, :], np.array([factor]), [name], path)[0]


