"""Read-only array copies with shape and finiteness checks, for the frozen result objects."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import DTypeLike, NDArray

from hexvib.errors import HexvibError, HexvibInputError


def frozen_array(value: Any, name: str, *, dtype: DTypeLike = np.float64,
                 shape: tuple[int | None, ...] | None = None, finite: bool = True,
                 allow_inf: bool = False, error: type[HexvibError] = HexvibInputError
                 ) -> NDArray[Any]:
    """A read-only copy of ``value`` as an array of ``dtype``, checked.

    Parameters
    ----------
    value : array_like
    name : str
        Field name for the error message.
    dtype : dtype
    shape : tuple of int or None, optional
        Expected shape; ``None`` entries match any length.
    finite : bool
        Refuse NaN and inf (inexact dtypes only).
    allow_inf : bool
        With ``finite``, accept +/- inf but still refuse NaN.
    error : type
        Exception class raised (a :class:`~hexvib.errors.HexvibError` that is a ValueError).

    Raises
    ------
    HexvibError
        ``error``, naming ``name`` and the shape or the count of bad values.
    """
    array = np.array(value, dtype=dtype)
    if shape is not None and (array.ndim != len(shape) or any(
            want is not None and got != want for got, want in zip(array.shape, shape,
                                                                  strict=True))):
        expected = tuple("n" if s is None else s for s in shape)
        raise error(f"{name} must have shape {expected}, got {array.shape}")
    if finite and np.issubdtype(array.dtype, np.inexact):
        bad = np.isnan(array) if allow_inf else ~np.isfinite(array)
        if np.any(bad):
            kind = "NaN" if allow_inf else "NaN / inf"
            raise error(f"{name} holds {int(np.sum(bad))} {kind} values")
    array.setflags(write=False)
    return array
