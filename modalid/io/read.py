"""Read a record or an FRF from a file, choosing the reader by the file suffix.

=====================================  =================================================
suffix                                 reader
=====================================  =================================================
``.uff``, ``.unv``, ``.58``, ``.bunv``  :func:`modalid.io.uff.read_uff_record` / ``_frf``
``.csv``                               :func:`modalid.io.csv.read_csv_record` / ``_frf``;
                                       an FRF export renamed ``.csv`` (its first line
                                       neither ``#`` nor ``name [unit]`` columns):
                                       :func:`modalid.io.ascii_frf.read_ascii_frf`
``.npy``                               :func:`modalid.io.npy.read_npy_record` (records);
                                       a 3-D array: hits (:func:`read_records`)
``.mat``                               :mod:`modalid.io.matlab` (records, hits, FRFs)
``.txt``, ``.asc``, ``.dat``           FRFs: one complex value per line
                                       (:mod:`modalid.io.complex_text`) or a delimited
                                       export (:mod:`modalid.io.ascii_frf`), by content
=====================================  =================================================

:func:`read_records` returns the records of a file as a list: one per hit for a hits array
(:mod:`modalid.io.hits`), else the one record.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from pathlib import Path
from typing import Any

from modalid.errors import InputFileError, ModalidError
from modalid.frf import FRF
from modalid.io._common import require_file
from modalid.io.ascii_frf import read_ascii_frf
from modalid.io.complex_text import looks_like_complex_text, read_complex_text
from modalid.io.csv import read_csv_frf, read_csv_record
from modalid.io.hits import holds_hits, read_hits
from modalid.io.matlab import read_mat_frf, read_mat_record
from modalid.io.npy import read_npy_record
from modalid.io.uff import read_uff_frf, read_uff_record
from modalid.io.uff._codes import COHERENCE_FUNCTION, FRF_FUNCTION
from modalid.io.uff._fields import function_type, is_time
from modalid.io.uff._load import load_uff
from modalid.records import Record

__all__ = ["FRF_SUFFIXES", "RECORD_SUFFIXES", "holds_frf", "read_frf", "read_record",
           "read_records"]

_UFF = (".uff", ".unv", ".58", ".bunv")
_TEXT = (".txt", ".asc", ".dat")


def _ours(path: Path) -> bool:
    """Whether a .csv file is in our layout: its first line a ``#`` header or a column row
    ``name [unit],...`` (an analyser's export starts with its own header lines)."""
    with open(path, "rb") as handle:
        for raw in handle:
            text = raw.decode("utf-8", errors="replace").strip()
            if text:
                return text.startswith("#") or "[" in text.split(",", 1)[0]
    return True


def _csv_frf(path: Path, *, strict: bool = False, unit: str | None = None) -> FRF:
    if _ours(path):
        if unit is not None:
            raise InputFileError(path, "--unit applies to files without units (exports, "
                                 "complex text, MATLAB); this CSV names its units")
        return read_csv_frf(path, strict=strict)
    return read_ascii_frf(path, unit=unit, strict=strict)


def _text_frf(path: Path, *, strict: bool = False, unit: str | None = None,
              f0: float | None = None, df: float | None = None) -> FRF:
    if looks_like_complex_text(path):
        return read_complex_text(path, f0=f0, df=df, unit=unit, strict=strict)
    if f0 is not None or df is not None:
        raise InputFileError(path, "--f0 / --df apply to complex text files; this export "
                             "has its own frequency column")
    return read_ascii_frf(path, unit=unit, strict=strict)


RECORD_SUFFIXES: dict[str, Callable[..., Record]] = {
    **dict.fromkeys(_UFF, read_uff_record),
    ".csv": read_csv_record,
    ".npy": read_npy_record,
    ".mat": read_mat_record,
}
FRF_SUFFIXES: dict[str, Callable[..., FRF]] = {
    **dict.fromkeys(_UFF, read_uff_frf),
    ".csv": _csv_frf,
    ".mat": read_mat_frf,
    **dict.fromkeys(_TEXT, _text_frf),
}


def _reader(path: Path, table: dict[str, Callable[..., Any]], what: str) -> Callable[..., Any]:
    require_file(path)
    suffix = path.suffix.lower()
    if suffix not in table:
        raise InputFileError(
            path, f"unknown suffix '{path.suffix}' for {what} (known: {', '.join(table)})"
        )
    return table[suffix]


# what a reader may raise on a file its checks did not foresee; UnicodeDecodeError is a
# ValueError, an unreadable file an OSError
_UNFORESEEN = (ValueError, TypeError, KeyError, IndexError, OverflowError, EOFError,
               ZeroDivisionError, AttributeError, OSError)


def _guarded(reader: Callable[..., Any], path: Path, what: str, **kwargs: Any) -> Any:
    """``reader(path, **kwargs)``, any error other than a ModalidError turned into one.

    The readers check their input and raise typed errors naming the file and the line / set /
    key; this is the backstop for what those checks did not foresee, so that no bare
    ``ValueError`` or ``KeyError`` leaves a reader. Wrong keyword arguments are a
    programming error and raise TypeError before the file is read.
    """
    inspect.signature(reader).bind(path, **kwargs)
    try:
        return reader(path, **kwargs)
    except ModalidError:
        raise
    except _UNFORESEEN as err:
        raise InputFileError(
            path, f"cannot read {what}: {type(err).__name__}: {err}"
        ) from err


def read_record(path: str | Path, *, strict: bool = False, **kwargs: Any) -> Record:
    """Read a time record, choosing the reader by suffix.

    Parameters
    ----------
    path : str or Path
        A ``.uff`` / ``.unv`` / ``.58`` / ``.bunv``, ``.csv`` or ``.npy`` file.
    strict : bool
        Refuse a file with sets that are not read (UFF: other datasets or function types),
        instead of listing them in ``Record.source.skipped``.
    **kwargs
        Passed to the reader (``channels=``, ``sensitivities=`` for UFF and CSV;
        ``sensitivities=``, ``validate=`` for ``.npy``).

    Returns
    -------
    Record
        The record, SI units.

    Raises
    ------
    InputFileError
        If the file is missing or its suffix is unknown, or the reader's errors; an
        unforeseen error of a reader is re-raised as InputFileError naming the file.
    """
    path = Path(path)
    reader = _reader(path, RECORD_SUFFIXES, "a record")
    return _guarded(reader, path, "a record", strict=strict, **kwargs)  # type: ignore[no-any-return]


def read_records(path: str | Path, **kwargs: Any) -> list[Record]:
    """The records of a file: one per hit for a hits array, else ``[read_record(path)]``."""
    path = Path(path)
    require_file(path)
    if holds_hits(path):
        if kwargs.get("strict") is False:
            kwargs.pop("strict")
        return _guarded(read_hits, path, "hits", **kwargs)  # type: ignore[no-any-return]
    return [read_record(path, **kwargs)]


def read_frf(path: str | Path, *, strict: bool = False, **kwargs: Any) -> FRF:
    """Read FRFs, choosing the reader by suffix (see the module docstring).

    ``strict=True`` refuses a file with sets that are not read (UFF: other datasets or
    function types, coherence that does not fit), instead of listing them in
    ``FRF.source.skipped``. ``kwargs`` go to the reader: ``unit=`` (exports, complex text,
    MATLAB), ``f0=`` / ``df=`` [Hz] (complex text), ``variables=`` (MATLAB); a reader that
    does not take one raises :class:`~modalid.errors.InputFileError` saying so.
    """
    path = Path(path)
    reader = _reader(path, FRF_SUFFIXES, "an FRF")
    accepted = inspect.signature(reader).parameters
    for key, value in kwargs.items():
        if value is not None and key not in accepted:
            raise InputFileError(path, f"{key}= does not apply to this file: its reader "
                                 "takes the value from the file")
    given = {k: v for k, v in kwargs.items() if v is not None}
    return _guarded(reader, path, "an FRF", strict=strict, **given)  # type: ignore[no-any-return]


def holds_frf(path: str | Path) -> bool:
    """Whether a file looks like FRFs rather than a record, without reading it whole.

    For a file that neither :func:`read_record` nor :func:`read_frf` accepts, this says
    whose error to show: a CSV whose column row starts with ``freq`` / ``frequency`` / ``f``,
    or a UFF whose dataset-58 sets hold FRFs / coherence and no time response.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if not path.is_file():
        return False
    if suffix in _TEXT:
        return True
    if suffix == ".mat":
        from modalid.io.matlab import mat_contents

        try:
            return any(v["kind"] == "complex" for v in mat_contents(path))
        except InputFileError:
            return False
    if suffix == ".csv":
        if not _ours(path):
            return True
        with open(path, "rb") as handle:
            for raw in handle:
                text = raw.decode("utf-8", errors="replace").strip()
                if text and not text.startswith("#"):
                    first = text.split(",", 1)[0].split("[", 1)[0].strip().lower()
                    return first in ("freq", "frequency", "f")
        return False
    if suffix in _UFF:
        try:
            sets = load_uff(path).sets
        except InputFileError:
            return False
        functions = {function_type(s) for s in sets if s["type"] == 58}
        return bool(functions & {FRF_FUNCTION, COHERENCE_FUNCTION}) and not any(
            is_time(s) for s in sets if s["type"] == 58)
    return False
