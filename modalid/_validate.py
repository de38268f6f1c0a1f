"""Shared argument checks for the public boundaries of :mod:`modalid`."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray


def as_float_array(value: Any, name: str, *, ndim: int | None = None) -> NDArray[np.float64]:
    """A read-only copy of ``value`` as a finite float64 array.

    Raises
    ------
    ValueError
        If the array has the wrong dimension or holds NaN / inf.
    """
    array = np.array(value, dtype=np.float64)
    if ndim is not None and array.ndim != ndim:
        raise ValueError(f"{name} must be {ndim}-D, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} holds {int(np.sum(~np.isfinite(array)))} NaN / inf values")
    array.setflags(write=False)
    return array


def as_complex_array(value: Any, name: str, *, ndim: int | None = None) -> NDArray[np.complex128]:
    """A read-only copy of ``value`` as a finite complex128 array.

    Raises
    ------
    ValueError
        If the array has the wrong dimension or holds NaN / inf.
    """
    array = np.array(value, dtype=np.complex128)
    if ndim is not None and array.ndim != ndim:
        raise ValueError(f"{name} must be {ndim}-D, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} holds {int(np.sum(~np.isfinite(array)))} NaN / inf values")
    array.setflags(write=False)
    return array


def require_positive(value: float, name: str) -> float:
    """``value`` as float if it is finite and > 0, else ValueError naming it."""
    number = float(value)
    if not np.isfinite(number) or number <= 0.0:
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return number


def require_increasing(array: NDArray[np.float64], name: str) -> None:
    """Raise ValueError unless ``array`` is strictly increasing."""
    if array.size > 1 and not np.all(np.diff(array) > 0):
        bad = int(np.argmin(np.diff(array) > 0))
        raise ValueError(
            f"{name} must be strictly increasing; element {bad + 1} ({array[bad + 1]:g}) "
            f"follows {array[bad]:g}"
        )
