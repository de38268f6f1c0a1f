"""Write an FRF to a file, choosing the writer by the file suffix (the counterpart of
:func:`modalid.io.read.read_frf`).

======================================  =================================================
suffix                                  writer
======================================  =================================================
``.uff``, ``.unv``, ``.58``             :func:`modalid.io.uff.write_uff_frf` (UFF 58)
``.csv``                                :func:`modalid.io.csv.write_csv_frf`
======================================  =================================================
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from modalid.errors import OutputPathError
from modalid.frf import FRF
from modalid.io.csv import write_csv_frf
from modalid.io.uff import write_uff_frf

__all__ = ["FRF_WRITE_SUFFIXES", "write_frf"]

_FRF_WRITERS = {".uff": "uff", ".unv": "uff", ".58": "uff", ".csv": "csv"}
FRF_WRITE_SUFFIXES = tuple(sorted(_FRF_WRITERS))


def write_frf(frf: FRF, path: str | Path, *, inputs: Sequence[str | Path] = ()) -> Path:
    """Write ``frf`` to ``path`` in the format its suffix names (UFF 58 family or CSV).

    Parameters
    ----------
    frf : FRF
        The FRFs to write (every output / input pair).
    path : str or Path
        Output file, written atomically; never one of ``inputs`` or the FRF's source files.
    inputs : sequence of str or Path, optional
        Further files that must not be overwritten.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    OutputPathError
        If the suffix is none of :data:`FRF_WRITE_SUFFIXES`, or the writer refuses ``path``.
    """
    path = Path(path)
    kind = _FRF_WRITERS.get(path.suffix.lower())
    if kind is None:
        raise OutputPathError(
            f"{path}: unknown FRF output suffix (use {', '.join(FRF_WRITE_SUFFIXES)})"
        )
    writer = write_uff_frf if kind == "uff" else write_csv_frf
    return writer(frf, path, inputs=tuple(inputs))
