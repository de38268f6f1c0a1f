"""UFF 58 FRFs and coherence to an :class:`~modalid.frf.FRF` (see :mod:`modalid.io.uff`)."""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modalid.errors import InputFileError, UnitError
from modalid.frf import FRF, FRFQuantity
from modalid.io._common import (
    parse_frequency,
    rate_matches_interval,
    require_file,
    split_number_unit,
)
from modalid.io.uff.codes import _COHERENCE, _FORCE_TYPE, _FRF
from modalid.io.uff.fields import (
    _describe,
    _direction,
    _dof_name,
    _function,
    _label,
    _pod_length,
    _tokens,
    _unit_factors,
    _unit_of,
)
from modalid.io.uff.load import _load, _UnitFactors
from modalid.records import Channel, Source
from modalid.units import Quantity, parse_unit

logger = logging.getLogger(__name__)


def _frf_unit(
    content: Mapping[str, Any], units: _UnitFactors, where: str
) -> tuple[Quantity, Quantity, float]:
    """(output quantity, input quantity, factor to SI) of an FRF set."""
    numerator = _label(content.get("ordinate_axis_units_lab"))
    denominator = _label(content.get("orddenom_axis_units_lab"))
    rsp_rot = abs(int(content.get("rsp_dir", 0) or 0)) >= 4
    ref_rot = abs(int(content.get("ref_dir", 0) or 0)) >= 4
    num_spec = int(content.get("ordinate_spec_data_type", 0) or 0)
    den_spec = int(content.get("orddenom_spec_data_type", 0) or 0) or _FORCE_TYPE
    if numerator is not None and denominator is None:
        try:
            parse_unit(numerator)
        except UnitError as err:
            head, sep, tail = numerator.rpartition("/")
            if not sep:
                raise UnitError(numerator, f"{where}: {err}") from err
            numerator, denominator = head.strip("() "), tail.strip("() ")
    out_q, out_f = _unit_of(numerator, num_spec, rsp_rot, units, where)
    in_q, in_f = _unit_of(denominator, den_spec, ref_rot, units, where)
    if not out_q.is_motion or not in_q.is_load:
        raise UnitError(
            numerator or "",
            f"{where}: an FRF must be motion over force or moment, not "
            f"{out_q.value} / {in_q.value}",
        )
    return out_q, in_q, out_f / in_f


def _frequency_axis(content: Mapping[str, Any], where: str, path: Path) -> NDArray[np.float64]:
    n_freq = len(content["data"])
    if int(content.get("abscissa_spacing", 1)) != 1:
        return np.asarray(content["x"], dtype=np.float64)
    start, step = float(content["abscissa_min"]), float(content["abscissa_inc"])
    tokens = _tokens(content)
    try:
        if "df" in tokens:
            exact = parse_frequency(tokens["df"])
            if not rate_matches_interval(1.0 / exact, step):
                raise InputFileError(path, f"df token {exact:g} Hz contradicts {step:g} Hz",
                                     where)
            step = exact
        if "f0" in tokens:
            exact = parse_frequency(tokens["f0"])
            if abs(exact - start) > 1e-5 * max(abs(start), step):
                raise InputFileError(path, f"f0 token {exact:g} Hz contradicts {start:g} Hz",
                                     where)
            start = exact
    except (ValueError, UnitError) as err:
        raise InputFileError(path, f"bad frequency token: {err}", where) from err
    return start + step * np.arange(n_freq)


def read_uff_frf(path: str | Path) -> FRF:
    """FRFs (dataset 58, function type 4) and coherence (type 6) of a UFF file.

    Parameters
    ----------
    path : str or Path
        The ``.uff`` / ``.unv`` file.

    Returns
    -------
    FRF
        Values (n_outputs, n_inputs, n_freq) in SI units; the form (receptance / mobility /
        accelerance) from the units of the sets; outputs / inputs named by the ``response=``
        / ``reference=`` tokens, else ``<node><direction>`` of record 6; coherence when
        every output has one coherence set (ordinary, with one input, or marked
        ``coherence=multiple``); the pod length [m] from a ``pod_length=`` token of the
        sets used (or of a dataset 151), which must agree.

    Raises
    ------
    InputFileError
        Missing, truncated or garbled file, no FRF sets, sets on different frequency axes,
        of different forms, a missing or repeated output / input pair.
    UnitError
        Unknown or contradictory units.
    """
    path = require_file(path)
    sets = _load(path).sets
    units = _unit_factors(sets, path)
    sets58 = [(i, s) for i, s in enumerate(sets) if s["type"] == 58]
    if not sets58:
        found = ", ".join(str(s["type"]) for s in sets)
        raise InputFileError(path, f"holds no dataset 58 (datasets found: {found})")
    frf_sets = [(i, s) for i, s in sets58 if _function(s) == _FRF]
    if not frf_sets:
        raise InputFileError(
            path, f"holds no frequency response function (type 4); {_describe(*sets58[0])}",
            location=f"set {sets58[0][0]}",
        )
    for index, content in sets58:
        if _function(content) not in (_FRF, _COHERENCE):
            logger.info("%s: skipped %s", path, _describe(index, content))

    pairs: dict[tuple[str, str], tuple[int, NDArray[np.complex128]]] = {}
    outputs: dict[str, Channel] = {}
    inputs: dict[str, Channel] = {}
    forms: dict[int, FRFQuantity] = {}
    freq: NDArray[np.float64] | None = None
    tokens_seen: dict[str, str] = {}
    for index, content in frf_sets:
        where = f"set {index}"
        out_q, in_q, factor = _frf_unit(content, units, f"{path} ({where})")
        tokens = _tokens(content)
        out_name = tokens.get("response") or _dof_name(content.get("rsp_node"),
                                                       content.get("rsp_dir"))
        in_name = tokens.get("reference") or _dof_name(content.get("ref_node"),
                                                       content.get("ref_dir"))
        axis = _frequency_axis(content, where, path)
        if freq is None:
            freq = axis
        elif axis.shape != freq.shape or not np.allclose(axis, freq, rtol=1e-9, atol=1e-12):
            raise InputFileError(path, "frequency axis differs from the first FRF set", where)
        if (out_name, in_name) in pairs:
            raise InputFileError(
                path, f"repeats the FRF {out_name}/{in_name} of set "
                f"{pairs[(out_name, in_name)][0]}", where,
            )
        values = np.asarray(content["data"], dtype=np.complex128) * factor
        if not np.all(np.isfinite(values)):
            raise InputFileError(path, f"FRF {out_name}/{in_name} holds NaN / inf", where)
        pairs[(out_name, in_name)] = (index, values)
        forms[index] = FRFQuantity.from_order(int(out_q.derivative_order or 0))
        outputs.setdefault(out_name, Channel(
            out_name, out_q, node=int(content.get("rsp_node", 0) or 0) or None,
            direction=_direction(content.get("rsp_dir")),
        ))
        inputs.setdefault(in_name, Channel(
            in_name, in_q, node=int(content.get("ref_node", 0) or 0) or None,
            direction=_direction(content.get("ref_dir")),
        ))
        for key in ("estimator", "n_averages", "window_decay_rate"):
            if key in tokens:
                tokens_seen.setdefault(key, tokens[key])
    if len(set(forms.values())) > 1:
        raise InputFileError(path, f"FRF sets of different forms: {sorted(set(forms.values()))}")
    assert freq is not None
    values = np.empty((len(outputs), len(inputs), freq.size), dtype=np.complex128)
    for o, out_name in enumerate(outputs):
        for i, in_name in enumerate(inputs):
            if (out_name, in_name) not in pairs:
                raise InputFileError(path, f"has no FRF for output '{out_name}' / input "
                                     f"'{in_name}'")
            values[o, i] = pairs[(out_name, in_name)][1]
    coherence, coherence_sets = _read_coherence(sets58, outputs, inputs, freq, path)
    estimator, n_averages, decay = _frf_tokens(tokens_seen, path)
    used = set(coherence_sets) | {index for index, _ in pairs.values()}
    pod_length = _pod_length([(i, s) for i, s in sets58 if i in used], sets, path)
    return FRF(
        freq=freq,
        values=values,
        quantity=next(iter(forms.values())),
        outputs=tuple(outputs.values()),
        inputs=tuple(inputs.values()),
        coherence=coherence,
        estimator=estimator,
        n_averages=n_averages,
        window_decay_rate=decay,
        source=Source.from_file(
            path, datasets=tuple(sorted([p[0] for p in pairs.values()] + coherence_sets))
        ),
        pod_length=pod_length,
    )


def _frf_tokens(tokens: Mapping[str, str], path: Path) -> tuple[Any, int | None, float]:
    estimator = tokens.get("estimator", "file")
    if estimator not in ("H1", "H2", "Hv", "model", "file"):
        raise InputFileError(path, f"unknown estimator token '{estimator}'")
    try:
        n_averages = int(tokens["n_averages"]) if "n_averages" in tokens else None
        decay = split_number_unit(tokens["window_decay_rate"])[0] if (
            "window_decay_rate" in tokens) else 0.0
    except ValueError as err:
        raise InputFileError(path, f"bad FRF token: {err}") from err
    return estimator, n_averages, decay


def _read_coherence(
    sets58: Sequence[tuple[int, Mapping[str, Any]]],
    outputs: Mapping[str, Channel],
    inputs: Mapping[str, Channel],
    freq: NDArray[np.float64],
    path: Path,
) -> tuple[NDArray[np.float64] | None, list[int]]:
    rows: dict[str, tuple[int, NDArray[np.float64]]] = {}
    for index, content in sets58:
        if _function(content) != _COHERENCE:
            continue
        where = f"set {index}"
        tokens = _tokens(content)
        name = tokens.get("response") or _dof_name(content.get("rsp_node"),
                                                   content.get("rsp_dir"))
        multiple = tokens.get("coherence") == "multiple"
        if name not in outputs or (len(inputs) > 1 and not multiple):
            logger.warning("%s: %s: coherence of '%s' does not fit the FRF outputs / inputs; "
                           "not used", path, where, name)
            continue
        if name in rows:
            raise InputFileError(path, f"repeats the coherence of '{name}'", where)
        data = np.real(np.asarray(content["data"]))
        if data.shape != freq.shape or not np.all(np.isfinite(data)):
            raise InputFileError(path, f"coherence of '{name}' does not fit the FRF axis "
                                 "or holds NaN / inf", where)
        rows[name] = (index, data)
    if not rows:
        return None, []
    if set(rows) != set(outputs):
        missing = ", ".join(n for n in outputs if n not in rows)
        logger.warning("%s: no coherence for %s; coherence not used", path, missing)
        return None, []
    return np.vstack([rows[name][1] for name in outputs]), [i for i, _ in rows.values()]


