"""UFF 58 FRFs and coherence to an :class:`~modalid.frf.FRF` (see :mod:`modalid.io.uff`)."""

from __future__ import annotations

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
from modalid.io.uff._codes import COHERENCE_FUNCTION, FORCE_TYPE, FRF_FUNCTION
from modalid.io.uff._fields import (
    describe_set,
    direction_of,
    dof_name,
    function_kind,
    function_type,
    id_tokens,
    label_text,
    pod_length_of,
    positive_token,
    refuse_skipped,
    unit_factors,
    unit_of,
    unread_sets,
)
from modalid.io.uff._load import UnitFactors, load_uff
from modalid.records import Channel, Source
from modalid.units import Quantity, parse_frf_unit, parse_unit


def _frf_unit(
    content: Mapping[str, Any], units: UnitFactors, where: str
) -> tuple[Quantity, Quantity, float]:
    """(output quantity, input quantity, factor to SI) of an FRF set."""
    numerator = label_text(content.get("ordinate_axis_units_lab"))
    denominator = label_text(content.get("orddenom_axis_units_lab"))
    rsp_rot = abs(int(content.get("rsp_dir", 0) or 0)) >= 4
    ref_rot = abs(int(content.get("ref_dir", 0) or 0)) >= 4
    num_spec = int(content.get("ordinate_spec_data_type", 0) or 0)
    den_spec = int(content.get("orddenom_spec_data_type", 0) or 0) or FORCE_TYPE
    if numerator is not None and denominator is None:
        try:
            parse_unit(numerator)
        except UnitError:  # the whole FRF unit in one label: "(1/N)*(m/s²)", "g/N", ...
            try:
                out_q, in_q, factor = parse_frf_unit(numerator)
            except UnitError as err:
                raise UnitError(numerator, f"{where}: {err}") from err
            return out_q, in_q, factor
    out_q, out_f = unit_of(numerator, num_spec, rsp_rot, units, where)
    in_q, in_f = unit_of(denominator, den_spec, ref_rot, units, where)
    if not out_q.is_motion or not in_q.is_load:
        raise UnitError(
            numerator or "",
            f"{where}: an FRF must be motion over force or moment, not "
            f"{out_q.value} / {in_q.value}",
        )
    return out_q, in_q, out_f / in_f


UFF_DIGITS = 6  # significant digits of a UFF 58 abscissa increment (format E13.5)


def snap_increment(step: float, digits: int = UFF_DIGITS) -> float:
    """The line spacing a UFF-stored increment stands for [Hz].

    A UFF 58 header keeps ``digits`` significant digits of the increment, so the true value
    lies within half a unit of the last digit: pyuff writes 1/51.2 Hz = 0.01953125 Hz as
    0.0195312, and 51200 lines then end at 999.997 Hz instead of 1000 Hz. The rule:

    * a value written with fewer digits (``2``, ``1.5``, ``0.25``) is exact: kept;
    * else, within the rounding interval, the spacing whose frame length ``T = 1/df`` has
      the fewest significant digits, at most 4 (``T = 51.2 s`` here; ``1.024 s``);
    * else the binary fraction ``k / 2**m`` of smallest ``m`` in the interval, if the
      interval is less than 1 % of ``2**-m`` wide (so a chance hit is unlikely):
      1.01562 -> 65/64, 3.05176e-05 -> 2**-15;
    * else the stored value.

    The change is at most half a unit of the last stored digit (5e-6 relative).

    Parameters
    ----------
    step : float
        The stored increment [Hz], > 0.
    digits : int
        Significant digits it was stored with.

    Returns
    -------
    float
        The snapped spacing [Hz], or ``step``.

    Examples
    --------
    >>> snap_increment(0.0195312) == 1 / 51.2
    True
    >>> snap_increment(1.5)
    1.5
    """
    if len(f"{step:.{digits - 1}e}".split("e")[0].replace(".", "").rstrip("0")) < digits:
        return float(step)
    half = 0.5 * 10.0 ** (np.floor(np.log10(step)) - digits + 1)
    low, high = step - half, step + half
    for significant in range(1, 5):
        length = float(f"{1.0 / step:.{significant - 1}e}")
        if low * (1 - 1e-12) <= 1.0 / length <= high * (1 + 1e-12):
            return 1.0 / length
    for m in range(-30, 61):
        k = np.ceil(low * 2.0**m)
        if k <= high * 2.0**m:
            return float(k / 2.0**m) if (high - low) * 2.0**m < 0.01 else float(step)
    return float(step)


def _frequency_axis(content: Mapping[str, Any], where: str, path: Path) -> NDArray[np.float64]:
    """Frequency axis [Hz] of an FRF set: >= 0, strictly increasing, exact from the tokens."""
    if int(content.get("abscissa_spacing", 1)) != 1:
        axis = np.asarray(content["x"], dtype=np.float64)
        if not np.all(np.isfinite(axis)) or axis[0] < 0 or np.any(np.diff(axis) <= 0):
            raise InputFileError(path, "uneven frequency axis is not finite, >= 0 and "
                                 "strictly increasing", where)
        return axis
    start, step = float(content["abscissa_min"]), float(content["abscissa_inc"])
    if not np.isfinite(start) or start < 0 or not np.isfinite(step) or step <= 0:
        raise InputFileError(path, f"frequency axis start {start:g} Hz, step {step:g} Hz: "
                             "needs start >= 0 and step > 0", where)
    tokens = id_tokens(content)
    exact_step = positive_token(tokens, "df", parse_frequency, path, where)
    if exact_step is not None:
        if not rate_matches_interval(1.0 / exact_step, step):
            raise InputFileError(path, f"df token {exact_step:g} Hz contradicts {step:g} Hz",
                                 where)
        step = exact_step
    else:
        step = snap_increment(step)
    if "f0" in tokens:
        try:
            exact_start = parse_frequency(tokens["f0"])
        except (ValueError, UnitError) as err:
            raise InputFileError(path, f"bad f0 token: {err}", where) from err
        if not np.isfinite(exact_start) or abs(exact_start - start) > 1e-5 * max(abs(start),
                                                                                 step):
            raise InputFileError(path, f"f0 token {tokens['f0']} contradicts {start:g} Hz",
                                 where)
        start = exact_start
    return start + step * np.arange(len(content["data"]))


def read_uff_frf(path: str | Path, *, strict: bool = False) -> FRF:
    """FRFs (dataset 58, function type 4) and coherence (type 6) of a UFF file.

    Parameters
    ----------
    path : str or Path
        The ``.uff`` / ``.unv`` file.
    strict : bool
        Refuse a file holding sets that are not read (datasets other than 58 / 151 / 164,
        dataset-58 functions other than FRF and coherence, coherence that does not fit the
        FRFs) instead of listing them in ``FRF.source.skipped``.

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
        of different forms, a missing or repeated output / input pair, fewer than two
        frequency lines, coherence outside [0, 1]; with ``strict=True``, a skipped set.
    UnitError
        Unknown or contradictory units.
    """
    path = require_file(path)
    sets = load_uff(path).sets
    units = unit_factors(sets, path)
    sets58 = [(i, s) for i, s in enumerate(sets) if s["type"] == 58]
    if not sets58:
        found = ", ".join(str(s["type"]) for s in sets)
        raise InputFileError(path, f"holds no dataset 58 (datasets found: {found})")
    frf_sets = [(i, s) for i, s in sets58 if function_type(s) == FRF_FUNCTION]
    if not frf_sets:
        raise InputFileError(
            path, f"holds no frequency response function (type 4); {describe_set(*sets58[0])}",
            location=f"set {sets58[0][0]}",
        )
    skipped = unread_sets(sets) + [
        (index, f"dataset 58 {function_kind(content)}: not an FRF or coherence")
        for index, content in sets58
        if function_type(content) not in (FRF_FUNCTION, COHERENCE_FUNCTION)
    ]

    pairs: dict[tuple[str, str], tuple[int, NDArray[np.complex128]]] = {}
    outputs: dict[str, Channel] = {}
    inputs: dict[str, Channel] = {}
    forms: dict[int, FRFQuantity] = {}
    freq: NDArray[np.float64] | None = None
    tokens_seen: dict[str, str] = {}
    for index, content in frf_sets:
        where = f"set {index}"
        out_q, in_q, factor = _frf_unit(content, units, f"{path} ({where})")
        tokens = id_tokens(content)
        out_name = tokens.get("response") or dof_name(content.get("rsp_node"),
                                                       content.get("rsp_dir"))
        in_name = tokens.get("reference") or dof_name(content.get("ref_node"),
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
            direction=direction_of(content.get("rsp_dir")),
        ))
        inputs.setdefault(in_name, Channel(
            in_name, in_q, node=int(content.get("ref_node", 0) or 0) or None,
            direction=direction_of(content.get("ref_dir")),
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
    if freq.size < 2:
        raise InputFileError(path, f"an FRF needs at least two frequency lines, has {freq.size}",
                             f"set {frf_sets[0][0]}")
    coherence, coherence_sets, unused = _read_coherence(sets58, outputs, inputs, freq, path)
    skipped = sorted(skipped + unused)
    if strict:
        refuse_skipped(skipped, path)
    estimator, n_averages, decay = _frf_tokens(tokens_seen, path)
    used = set(coherence_sets) | {index for index, _ in pairs.values()}
    pod_length = pod_length_of([(i, s) for i, s in sets58 if i in used], sets, path)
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
            path, datasets=tuple(sorted([p[0] for p in pairs.values()] + coherence_sets)),
            skipped=tuple(skipped),
        ),
        pod_length=pod_length,
    )


def _frf_tokens(tokens: Mapping[str, str], path: Path) -> tuple[Any, int | None, float]:
    """Estimator, number of averages (>= 1) and window decay rate (>= 0) [1/s] tokens."""
    estimator = tokens.get("estimator", "file")
    if estimator not in ("H1", "H2", "Hv", "model", "file"):
        raise InputFileError(path, f"unknown estimator token '{estimator}' (known: H1, H2, "
                             "Hv, model, file)")
    n_averages = None
    if "n_averages" in tokens:
        text = tokens["n_averages"]
        if not text.strip().isdigit() or int(text) < 1:
            raise InputFileError(path, f"n_averages token '{text}' is not an integer >= 1")
        n_averages = int(text)
    decay = 0.0
    if "window_decay_rate" in tokens:
        text = tokens["window_decay_rate"]
        try:
            decay = split_number_unit(text)[0]
        except ValueError as err:
            raise InputFileError(path, f"bad window_decay_rate token: {err}") from err
        if not np.isfinite(decay) or decay < 0:
            raise InputFileError(path, f"window_decay_rate token '{text}' must be >= 0 1/s")
    return estimator, n_averages, decay


def _read_coherence(
    sets58: Sequence[tuple[int, Mapping[str, Any]]],
    outputs: Mapping[str, Channel],
    inputs: Mapping[str, Channel],
    freq: NDArray[np.float64],
    path: Path,
) -> tuple[NDArray[np.float64] | None, list[int], list[tuple[int, str]]]:
    """Coherence (n_outputs, n_freq) or None, the sets used, and (set, reason) of the unused."""
    rows: dict[str, tuple[int, NDArray[np.float64]]] = {}
    unused: list[tuple[int, str]] = []
    for index, content in sets58:
        if function_type(content) != COHERENCE_FUNCTION:
            continue
        where = f"set {index}"
        tokens = id_tokens(content)
        name = tokens.get("response") or dof_name(content.get("rsp_node"),
                                                   content.get("rsp_dir"))
        multiple = tokens.get("coherence") == "multiple"
        if name not in outputs or (len(inputs) > 1 and not multiple):
            unused.append((index, f"coherence of '{name}' does not fit the FRF outputs "
                           f"({', '.join(outputs)}) / inputs ({', '.join(inputs)})"))
            continue
        if name in rows:
            raise InputFileError(path, f"repeats the coherence of '{name}'", where)
        data = np.real(np.asarray(content["data"]))
        if data.shape != freq.shape or not np.all(np.isfinite(data)):
            raise InputFileError(path, f"coherence of '{name}' does not fit the FRF axis "
                                 "or holds NaN / inf", where)
        outside = (data < 0.0) | (data > 1.0)
        if outside.any():
            line = int(np.argmax(outside))
            raise InputFileError(path, f"coherence of '{name}' has {int(outside.sum())} values "
                                 f"outside [0, 1], first {data[line]:g} at {freq[line]:g} Hz",
                                 where)
        rows[name] = (index, data)
    if not rows:
        return None, [], unused
    if set(rows) != set(outputs):
        missing = ", ".join(n for n in outputs if n not in rows)
        unused += [(index, f"coherence of '{name}' not used: no coherence for {missing}")
                   for name, (index, _) in rows.items()]
        return None, [], unused
    return np.vstack([rows[name][1] for name in outputs]), [i for i, _ in rows.values()], unused
