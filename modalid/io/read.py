"""Read a record or an FRF from a file, choosing the reader by the file suffix.

=====================================  =================================================
suffix                                 reader
=====================================  =================================================
``.uff``, ``.unv``, ``.58``, ``.bunv``  :func:`modalid.io.uff.read_uff_record` / ``_frf``
``.csv``                               :func:`modalid.io.csv.read_csv_record` / ``_frf``
``.npy``                               :func:`modalid.io.npy.read_npy_record` (records)
=====================================  =================================================
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from pathlib import Path
from typing import Any

from modalid.errors import InputFileError, ModalidError
from modalid.frf import FRF
from modalid.io._common import require_file
from modalid.io.csv import read_csv_frf, read_csv_record
from modalid.io.npy import read_npy_record
from modalid.io.uff import read_uff_frf, read_uff_record
from modalid.io.uff.codes import _COHERENCE, _FRF
from modalid.io.uff.fields import _function, _is_time
from modalid.io.uff.load import _load
from modalid.records import Record

__all__ = ["FRF_SUFFIXES", "RECORD_SUFFIXES", "holds_frf", "read_frf", "read_record"]

_UFF = (".uff", ".unv", ".58", ".bunv")
RECORD_SUFFIXES: dict[str, Callable[..., Record]] = {
    **dict.fromkeys(_UFF, read_uff_record),
    ".csv": read_csv_record,
    ".npy": read_npy_record,
}
FRF_SUFFIXES: dict[str, Callable[..., FRF]] = {
    **dict.fromkeys(_UFF, read_uff_frf),
    ".csv": read_csv_frf,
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


def read_frf(path: str | Path, *, strict: bool = False) -> FRF:
    """Read FRFs, choosing the reader by suffix (``.uff`` family or ``.csv``).

    ``strict=True`` refuses a file with sets that are not read (UFF: other datasets or
    function types, coherence that does not fit), instead of listing them in
    ``FRF.source.skipped``.
    """
    path = Path(path)
    reader = _reader(path, FRF_SUFFIXES, "an FRF")
    return _guarded(reader, path, "an FRF", strict=strict)  # type: ignore[no-any-return]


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
    if suffix == ".csv":
        with open(path, "rb") as handle:
            for raw in handle:
                text = raw.decode("utf-8", errors="replace").strip()
                if text and not text.startswith("#"):
                    first = text.split(",", 1)[0].split("[", 1)[0].strip().lower()
                    return first in ("freq", "frequency", "f")
        return False
    if suffix in _UFF:
        try:
            sets = _load(path).sets
        except InputFileError:
            return False
        functions = {_function(s) for s in sets if s["type"] == 58}
        return bool(functions & {_FRF, _COHERENCE}) and not any(
            _is_time(s) for s in sets if s["type"] == 58)
    return False
