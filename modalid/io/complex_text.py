"""FRFs as text files of one complex value per line (Python literals).

Layout
------
``h.txt``::

    (1.2e-05+0j)
    (1.21e-05-3.1e-08j)
    ...

one value per line, as Python writes them (``(a+bj)``, ``a+bj``, ``a-bj``, ``3j``, ``2.5``);
blank lines at the end are ignored, ``#`` lines at the start are comments. The file holds no
frequency axis and no unit: they come from the ``f0`` / ``df`` / ``unit`` arguments
(``--f0``, ``--df``, ``--unit`` on the command line) or from a sidecar ``h.txt.json`` (or
``.toml``)::

    {"f0": 0.0, "df": 0.5, "unit": "(m/s^2)/N",
     "output": {"name": "acc3", "node": 3, "direction": "+Z"},
     "input": {"name": "hammer", "node": 1, "direction": "+Z"}}

``f0`` and ``df`` in Hz (a number, or text with a unit such as ``"0.5 Hz"``), ``unit`` any
label of :func:`modalid.units.parse_frf_unit`. Arguments override the sidecar. A sidecar
with keys of another program is refused with a message listing these keys.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from modalid.errors import InputFileError, UnitError
from modalid.frf import FRF, FRFQuantity
from modalid.io._common import load_sidecar, parse_frequency, require_file, sidecar_of
from modalid.io._schema import Key, canonical_direction, check_table, direction, node, positive
from modalid.records import Channel, Source
from modalid.units import parse_frf_unit

__all__ = ["COMPLEX_SIDECAR", "looks_like_complex_text", "read_complex_text",
           "write_complex_text"]

_DOF = {"name": Key(("text",)), "node": Key(("integer",), check=node),
        "direction": Key(("text",), check=direction)}
COMPLEX_SIDECAR = {
    "f0": Key(("number", "text")),
    "df": Key(("number", "text"), check=positive),
    "unit": Key(("text",)),
    "output": Key(("table",)),
    "input": Key(("table",)),
}
_LITERAL = re.compile(r"^\(?\s*[-+]?[\d.eE+-]*j?\s*\)?$")


def _value(text: str) -> complex | None:
    """A Python complex literal (``(a+bj)``, ``a-bj``, ``3j``, ``2.5``) or None."""
    stripped = text.strip()
    if not stripped or not _LITERAL.match(stripped.replace(" ", "")):
        return None
    try:
        return complex(stripped.replace(" ", ""))
    except ValueError:
        return None


def looks_like_complex_text(path: str | Path) -> bool:
    """Whether the first line that is not blank or a ``#`` comment is a complex literal."""
    try:
        with open(path, "rb") as handle:
            for raw in handle:
                text = raw.decode("utf-8", errors="replace").strip()
                if text and not text.startswith("#"):
                    return _value(text) is not None and "j" in text.lower()
    except OSError:
        return False
    return False


def read_complex_text(path: str | Path, *, f0: float | None = None, df: float | None = None,
                      unit: str | None = None, strict: bool = False) -> FRF:
    """FRF (one output, one input) from a text file of complex values (see the module).

    Parameters
    ----------
    path : str or Path
        The text file.
    f0, df : float, optional
        First frequency and line spacing [Hz]; override the sidecar.
    unit : str, optional
        FRF unit label; overrides the sidecar.
    strict : bool
        Accepted for the reader interface (there are no sets to skip).

    Raises
    ------
    InputFileError
        A line that is not a complex literal (named), no values, no ``df``, a bad sidecar.
    UnitError
        No unit, or one that cannot be parsed.
    """
    path = require_file(path)
    side: dict[str, Any] = {}
    side_path = sidecar_of(path)
    if side_path is not None:
        side = load_sidecar(side_path)
        check_table(side, COMPLEX_SIDECAR, side_path)
        for role in ("output", "input"):
            if role in side:
                check_table(side[role], _DOF, side_path, f"{role}.")
    values = []
    with open(path, "rb") as handle:
        lines = handle.read().decode("utf-8", errors="replace").splitlines()
    body = False
    for number, line in enumerate(lines, start=1):
        text = line.strip()
        if not body and (not text or text.startswith("#")):
            continue
        body = True
        if not text:
            if any(rest.strip() for rest in lines[number:]):
                raise InputFileError(path, "blank line between values", f"line {number}")
            break
        value = _value(text)
        if value is None or not np.isfinite(value):
            raise InputFileError(path, f"'{text[:40]}' is not a finite complex number "
                                 "(a Python literal such as (1.5-2e-3j))", f"line {number}")
        values.append(value)
    if not values:
        raise InputFileError(path, "no values")
    start = _frequency(f0, side.get("f0", 0.0), "f0", side_path or path)
    step = df if df is not None else (None if "df" not in side else _frequency(
        None, side["df"], "df", side_path or path))
    if step is None or not (np.isfinite(step) and step > 0):
        raise InputFileError(path, "no frequency axis: give --df (and --f0) or a sidecar "
                             f"{path.name}.json with 'df' [Hz]")
    if not (np.isfinite(start) and start >= 0):
        raise InputFileError(path, f"f0 must be >= 0 Hz, got {start!r}")
    label = unit or side.get("unit")
    if not label:
        raise UnitError("", f"{path}: no unit: give --unit or 'unit' in the sidecar")
    try:
        out_q, in_q, factor = parse_frf_unit(label)
    except UnitError as err:
        raise UnitError(label, f"{path}: {err}") from err
    output = _channel(side.get("output", {}), "response", out_q)
    load = _channel(side.get("input", {}), "reference", in_q)
    base = Source.from_file(path)
    return FRF(freq=start + step * np.arange(len(values)),
               values=np.asarray(values)[np.newaxis, np.newaxis, :] * factor,
               quantity=FRFQuantity.from_order(out_q.derivative_order or 0), outputs=(output,),
               inputs=(load,), estimator="file",
               source=Source(path=base.path, sha256=base.sha256,
                             settings={"reader": "complex_text", "f0": start, "df": step,
                                       "unit": label}))


def _frequency(given: float | None, value: Any, key: str, where: Path) -> float:
    if given is not None:
        return float(given)
    if isinstance(value, str):
        try:
            return parse_frequency(value)
        except (ValueError, UnitError) as err:
            raise InputFileError(where, f"bad frequency: {err}", f"key '{key}'") from err
    return float(value)


def _channel(spec: dict[str, Any], name: str, quantity: Any) -> Channel:
    return Channel(spec.get("name", name), quantity, node=spec.get("node"),
                   direction=canonical_direction(spec["direction"]) if "direction" in spec
                   else None)


def write_complex_text(frf: FRF, path: str | Path, *,
                       inputs: tuple[str | Path, ...] = ()) -> Path:
    """Write a one-output, one-input FRF as complex literals plus its ``.json`` sidecar.

    Returns the text file's path; the sidecar holds ``f0``, ``df``, the SI unit and the DOFs.
    """
    import json

    from modalid.io.atomic import atomic_write_text

    if frf.n_outputs != 1 or frf.n_inputs != 1:
        raise ValueError("a complex text file holds one output and one input")
    path = Path(path)
    text = "\n".join(repr(complex(v)) for v in frf.values[0, 0]) + "\n"
    out, load = frf.outputs[0], frf.inputs[0]
    side = {"f0": float(frf.freq[0]), "df": frf.df, "unit": f"({out.unit})/({load.unit})",
            "output": {k: v for k, v in (("name", out.name), ("node", out.node),
                                         ("direction", out.direction)) if v is not None},
            "input": {k: v for k, v in (("name", load.name), ("node", load.node),
                                        ("direction", load.direction)) if v is not None}}
    atomic_write_text(path.with_name(path.name + ".json"), json.dumps(side, indent=2) + "\n",
                      inputs=inputs)
    return atomic_write_text(path, text, inputs=inputs)
