"""Reading the numbers of a CSV file with pandas, and naming the line and column that are wrong."""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modalid.errors import ChannelError, InputFileError
from modalid.io.csv._layout import Layout, decode_line

_NAN_TEXT = {"nan", "-nan", "+nan", "na", "n/a", "null"}
TIME_TOLERANCE = 0.05  # allowed deviation of a time stamp from the grid [sampling intervals]
RATE_SNAP = 1e-5  # relative distance of a rate from an integer within which it is rounded


def read_kwargs(n_columns: int, skip: int) -> dict[str, Any]:
    return {
        "header": None, "names": list(range(n_columns)), "skiprows": skip,
        "dtype": np.float64, "keep_default_na": False, "na_values": [""],
        "skip_blank_lines": False, "encoding": "utf-8-sig", "engine": "c",
    }


def ragged_error(err: Exception, path: Path) -> InputFileError:
    match = re.search(r"line (\d+)", str(err))
    location = f"line {match.group(1)}" if match else None
    return InputFileError(path, f"a row has more fields than the column row "
                          f"(unequal row lengths): {err}", location)


def locate_bytes(path: Path, skip: int, err: UnicodeDecodeError) -> InputFileError:
    """The error for the first line after ``skip`` lines that is not UTF-8."""
    with open(path, "rb") as handle:
        for number, raw in enumerate(handle, start=1):
            if number > skip:
                try:
                    decode_line(raw, path, number)
                except InputFileError as located:
                    return located
    return InputFileError(path, f"not UTF-8 text: {err}")


def locate_text(
    path: Path, column_names: Sequence[str], skip: int, n_rows: int | None, err: Exception
) -> Exception:
    """The error for the first non-numeric cell in ``n_rows`` rows after ``skip`` lines."""
    import pandas as pd  # here, not at import: see the package docstring

    table = pd.read_csv(
        path, header=None, names=list(range(len(column_names))), skiprows=skip, nrows=n_rows,
        dtype=str, keep_default_na=False, skip_blank_lines=False, encoding="utf-8-sig",
    )
    for column in table.columns:
        text = table[column].str.strip()
        numbers = pd.to_numeric(text, errors="coerce")
        nan_text = text.str.lower().isin(_NAN_TEXT)
        garbage = numbers.isna() & (text != "") & ~nan_text
        name = column_names[column]
        if garbage.any():
            row = int(np.argmax(garbage.to_numpy()))
            return InputFileError(path, f"column '{name}': {text.iloc[row]!r} is not a number",
                                  f"line {skip + 1 + row}")
        if nan_text.any():
            rows = np.flatnonzero(nan_text.to_numpy())
            return ChannelError(name, f"{rows.size} NaN / inf values, first at line "
                                f"{skip + 1 + int(rows[0])}", path)
    return InputFileError(path, f"cannot read the table: {err}")


def read_block(
    path: Path, column_names: Sequence[str], skip: int, n_rows: int | None = None
) -> NDArray[np.float64]:
    """(n_rows, n_columns) numbers of the table rows after ``skip`` lines."""
    import pandas as pd  # here, not at import: see the package docstring

    try:
        frame = pd.read_csv(path, nrows=n_rows, **read_kwargs(len(column_names), skip))
    except pd.errors.EmptyDataError as err:
        raise InputFileError(path, "no data rows") from err
    except UnicodeDecodeError as err:
        raise locate_bytes(path, skip, err) from err
    except pd.errors.ParserError as err:
        raise ragged_error(err, path) from err
    except ValueError as err:
        raise locate_text(path, column_names, skip, n_rows, err) from err
    return frame.to_numpy(dtype=np.float64)


def trim_blank_tail(values: NDArray[np.float64]) -> NDArray[np.float64]:
    """Drop trailing rows in which every field is empty (blank lines at the end of file)."""
    empty = np.isnan(values).all(axis=1)
    if not empty.any() or not empty[-1]:
        return values
    last = len(empty) - int(np.argmin(empty[::-1]))
    return values[:last] if not empty.all() else values[:0]


def check_missing(
    values: NDArray[np.float64],
    column_names: Sequence[str],
    path: Path,
    first_line: int,
    *,
    at_end: bool,
) -> None:
    """ChannelError / InputFileError for empty fields (NaN from the reader) in ``values``."""
    missing = np.isnan(values)
    if not missing.any():
        return
    n_rows = values.shape[0]
    for column, name in enumerate(column_names):
        rows = np.flatnonzero(missing[:, column])
        if rows.size == 0:
            continue
        is_tail = rows[-1] == n_rows - 1 and rows.size == n_rows - rows[0]
        others_go_on = not missing[rows[0]:, [c for c in range(len(column_names))
                                             if c != column]].all()
        if at_end and is_tail and others_go_on:
            raise InputFileError(
                path,
                f"unequal column lengths: column '{name}' ends at line "
                f"{first_line + rows[0] - 1}, other columns go on to line "
                f"{first_line + n_rows - 1}",
                f"line {first_line + rows[0]}",
            )
        raise ChannelError(name, f"{rows.size} missing (empty) values, first at line "
                           f"{first_line + int(rows[0])}", path)


def check_time(
    time: NDArray[np.float64],
    fs: float,
    start: float,
    first_sample: int,
    previous: float | None,
    path: Path,
    first_line: int,
) -> None:
    """InputFileError at the first non-increasing or off-grid time stamp."""
    steps = np.diff(time if previous is None else np.concatenate(([previous], time)))
    if np.any(steps <= 0):
        bad = int(np.argmax(steps <= 0))
        row = bad if previous is not None else bad + 1
        before = previous if (previous is not None and bad == 0) else time[row - 1]
        raise InputFileError(
            path, f"time is not increasing: {time[row]:.9g} s follows {before:.9g} s",
            f"line {first_line + row}",
        )
    expected = start + (first_sample + np.arange(time.size)) / fs
    off = np.abs(time - expected) > TIME_TOLERANCE / fs
    if off.any():
        row = int(np.argmax(off))
        raise InputFileError(
            path,
            f"time is not uniform: {time[row]:.9g} s where {expected[row]:.9g} s is expected "
            f"at {fs:.9g} Hz (tolerance {TIME_TOLERANCE:g} sampling intervals)",
            f"line {first_line + row}",
        )


def rate_from_time(start: float, end: float, n_samples: int, path: Path) -> float:
    if n_samples < 2 or end <= start:
        raise InputFileError(path, "the time column does not span an interval")
    rate = (n_samples - 1) / (end - start)
    nearest = round(rate)
    return float(nearest) if nearest >= 1 and abs(rate - nearest) <= RATE_SNAP * nearest else rate


def record_rate(layout: Layout, time: NDArray[np.float64] | None, n_samples: int) -> float:
    if layout.fs is not None:
        return layout.fs
    if time is None:
        raise InputFileError(layout.path, "no sampling rate: give '# fs: <rate> Hz' or a "
                             "'time [s]' column")
    return rate_from_time(float(time[0]), float(time[-1]), n_samples, layout.path)


