"""Reading UFF files through pyuff, behind a guard that names the file and dataset."""

from __future__ import annotations

import logging
import math
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyuff

from modalid.errors import InputFileError
from modalid.io._common import CONTROL_CHARACTERS

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class UnitFactors:
    """Dataset 164 factors: a file value divided by these is SI."""

    length: float = 1.0
    force: float = 1.0


@dataclass(frozen=True)
class _UffContent:
    sets: tuple[dict[str, Any], ...]
    normalised: bool


def innermost_message(err: BaseException) -> str:
    """The message of the deepest cause / context of ``err`` (pyuff chains bare Exceptions)."""
    messages = []
    current: BaseException | None = err
    while current is not None and len(messages) < 10:
        messages.append(str(current))
        current = current.__cause__ or current.__context__
    return "; ".join(dict.fromkeys(m for m in reversed(messages) if m))


def _read_with_pyuff(file: Path, report: Path) -> tuple[dict[str, Any], ...]:
    """All sets of ``file`` (58, 151, 164 read; others as ``{"type": n}``).

    Errors name ``report`` (the input, when ``file`` is a normalised copy of it).
    """
    raw = file.read_bytes()
    if not raw.strip():
        raise InputFileError(report, "empty file")
    try:
        uff = pyuff.UFF(str(file))
        n_sets = int(uff.get_n_sets())
        types = [int(t) for t in uff.get_set_types()] if n_sets else []
    except Exception as err:  # pyuff raises bare Exception
        raise InputFileError(
            report, f"pyuff cannot index the file: {innermost_message(err)}") from err
    if n_sets == 0:
        raise InputFileError(report, "no UFF datasets found (no '    -1' delimited blocks)")
    if not raw.rstrip().endswith(b"-1"):
        raise InputFileError(
            report, "truncated: the file does not end with a closing '-1' delimiter",
            location=f"after set {n_sets - 1}",
        )
    if raw[raw.rfind(b"\n") + 1:].isspace():  # blanks with no line end: a delimiter cut short
        raise InputFileError(
            report, "truncated: the file ends in blanks without a line end after its last "
            "'-1' delimiter (cut inside the next set's opening delimiter)",
            location=f"after set {n_sets - 1}",
        )
    # pyuff pairs '-1' delimiters and silently drops an unpaired last one, with what follows
    blocks = getattr(uff, "_block_ind", None)
    if blocks is not None and len(blocks) and raw[int(blocks[-1][1]) + 7:].strip():
        raise InputFileError(
            report, "an unpaired '-1' delimiter: data after the last complete set would be "
            "lost (truncated or garbled file)", location=f"after set {n_sets - 1}",
        )
    sets: list[dict[str, Any]] = []
    for index, set_type in enumerate(types):
        if set_type <= 0:
            raise InputFileError(report, f"unreadable dataset number line ({set_type} is not a "
                                 "dataset number)", f"set {index}")
        if set_type not in READ_TYPES:
            sets.append({"type": set_type})
            continue
        lines = _MAX_LINES.get(set_type)
        if lines is not None and blocks is not None and index < len(blocks):
            start, end = (int(v) for v in blocks[index])
            spans = raw.count(b"\n", start, end)
            if spans > lines:
                raise InputFileError(
                    report, f"dataset {set_type} spans {spans} lines, "
                    f"its format at most {lines}: a '-1' delimiter after it is garbled, and "
                    "the set(s) it swallowed would be lost", f"set {index}")
        try:
            content = uff.read_sets(index)
        except Exception as err:  # pyuff raises bare Exception
            raise InputFileError(
                report, f"cannot read dataset {set_type}: {innermost_message(err)}", f"set {index}"
            ) from err
        if set_type == 58:
            _check_fields(content, report, index)
            n_values = len(content["data"])
            if n_values != int(content["num_pts"]):
                raise InputFileError(
                    report,
                    f"holds {n_values} values but its header announces {content['num_pts']} "
                    "(truncated or garbled)",
                    f"set {index}",
                )
        sets.append(content)
    return tuple(sets)


# fields of a dataset 58 this package uses; pyuff leaves some out of a set it half reads
_FIELDS_58 = ("data", "num_pts", "func_type", "abscissa_min", "abscissa_inc")
READ_TYPES = (58, 151, 164)  # datasets read; any other is reported as skipped
# line ends of a '-1' ... '-1' block of a fixed-size dataset (the delimiter, the number line
# and the records: 3 for a 164, 8 for a 151), with room for a writer's extra line or two; a
# block longer than this swallowed the sets after a garbled delimiter
_MAX_LINES = {164: 6, 151: 12}


def _check_fields(content: dict[str, Any], report: Path, index: int) -> None:
    """InputFileError naming the set when pyuff returned a dataset 58 without its values.

    A text field (ID lines, labels) holding a control character is refused too: it becomes
    a channel name or unit, and would break the one-line messages that quote it.
    """
    for key, value in content.items():
        control = CONTROL_CHARACTERS.search(value) if isinstance(value, str) else None
        if control:
            raise InputFileError(report, f"control character {control.group()!r} in {key}",
                                 f"set {index}")
    missing = [key for key in _FIELDS_58 if key not in content]
    if missing:
        raise InputFileError(
            report, f"dataset 58 without {', '.join(missing)} (record 7 data type code or "
            "header garbled)", f"set {index}",
        )
    for key in ("abscissa_min", "abscissa_inc"):
        value = content[key]
        if not isinstance(value, int | float) or not math.isfinite(value):
            raise InputFileError(report, f"{key} {value!r} is not a finite number",
                                 f"set {index}")


def _normalised_bytes(raw: bytes) -> bytes:
    """A copy of a UFF file with the vendor deviations pyuff trips over straightened out."""
    text = raw
    if not re.search(rb"(?m)^ *58b", text):
        text = text.replace(b"\r\n", b"\n")
    text = re.sub(rb"    -1(?=    -1\r?\n)", b"    -1\n", text)
    return re.sub(rb"(?m)^[ \t]*-1[ \t]*(\r?)$", rb"    -1\1", text)


def load_uff(path: Path) -> _UffContent:
    """Sets of ``path``; on failure, retried once on a normalised temporary copy."""
    try:
        return _UffContent(_read_with_pyuff(path, path), normalised=False)
    except InputFileError as first:
        raw = path.read_bytes()
        fixed = _normalised_bytes(raw)
        if fixed == raw:
            raise
        with tempfile.TemporaryDirectory() as folder:
            copy = Path(folder) / path.name
            copy.write_bytes(fixed)
            try:
                sets = _read_with_pyuff(copy, path)
            except InputFileError:
                raise first from None
        logger.info("%s: read from a normalised copy (%s)", path, first)
        return _UffContent(sets, normalised=True)


