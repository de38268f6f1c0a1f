"""The pod table: equivalent stiffness K_T(L) and damping C_T(L) over pod extension.

Interpolation (documented choice, see README "Assumptions"):

``"compliance"`` (default)
    Series-compliance model: a pod is a fixed compliance (joints, nut, bearings) in series with
    a screw / tube whose compliance grows with its free length, so ``1 / K_T`` is taken linear
    in ``L`` between neighbouring tested lengths. With two tests this is exactly the series
    model ``1/K = a + b L``.
``"linear"``
    ``K_T`` piecewise linear in ``L``.
``"constant"``
    One tested length only: its ``K_T`` and ``C_T`` hold at every pod length (the command
    line's ``--constant-pods``, :meth:`PodTable.as_constant`). A one-row table under the two
    laws above has no slope and is usable at its own length only.

``C_T`` is piecewise linear in ``L`` under the first two choices: the identified equivalent
damping follows from a modal damping ratio and has no series law of its own.

Extrapolation. A length outside the tested range raises
:class:`~modalid.errors.ExtrapolationError` unless ``extrapolate=True`` (``--extrapolate``).
Extrapolating continues the law of the nearest end segment: below the shortest tested length
``L_0`` and above the longest ``L_{n-1}``, ``1 / K_T`` (``"compliance"``) or ``K_T``
(``"linear"``) and ``C_T`` stay on the straight line through the two end rows, for example
``1 / K_T(L) = 1 / K_0 + (L - L_0) (1 / K_1 - 1 / K_0) / (L_1 - L_0)`` below ``L_0``. A
stiffness that line would make ``<= 0`` raises; a damping it would make negative is 0.
:meth:`PodTable.outside` tells which lengths are extrapolated.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from modalid.errors import ExtrapolationError, PodTableError

__all__ = ["PAPER_TABLE1", "Interpolation", "PodTable"]

Interpolation = Literal["compliance", "linear", "constant"]

# Paper Table 1 with the pod lengths this project assigns to its situations [m]:
# closed = minimum pod length, open = maximum, semi-open = mid-stroke (the paper gives none).
PAPER_TABLE1: Mapping[str, tuple[float, ...]] = MappingProxyType(
    {
        "pod_length": (0.7602, 0.86455, 0.9689),
        "f_n": (2546.0, 2466.0, 2368.0),
        "zeta": (0.033, 0.037, 0.027),
        "k_t": (2.50e8, 1.46e8, 1.05e8),
        "c_t": (1031.0, 726.0, 366.0),
    }
)


def _optional(values: ArrayLike | None, n: int, name: str) -> NDArray[np.float64] | None:
    if values is None:
        return None
    array = np.array(values, dtype=np.float64)
    if array.shape != (n,):
        raise PodTableError(f"{name} has shape {array.shape}, expected ({n},)")
    array.setflags(write=False)
    return array


_OPTIONAL_KEYS = ("f_n", "zeta", "f_n_std", "zeta_std", "k_t_std", "c_t_std")
_LENGTH_TOL = 1e-12  # [m]: a length this close to a tested end is inside
_AGREE_SIGMA = 3.0  # repeated rows at one length must agree within this many combined sigma


def _merge_rows(group: Sequence[Mapping[str, Any]], rtol: float) -> Mapping[str, Any]:
    """One row from the rows of ``group`` (one pod length); see :meth:`PodTable.from_rows`."""
    if len(group) == 1:
        return group[0]
    length = float(group[0]["pod_length"])
    names = ", ".join(f"'{r.get('label')}'" if r.get("label") else f"row {i + 1}"
                      for i, r in enumerate(group))
    where = f"rows {names} at pod length {length * 1e3:.2f} mm"
    label = "+".join(dict.fromkeys(str(r["label"]) for r in group if r.get("label")))
    if all(r.get(f"{key}_std") is not None for r in group for key in ("k_t", "c_t")):
        merged: dict[str, Any] = {"pod_length": length, "label": label}
        for key in ("k_t", "c_t", "f_n", "zeta"):
            if any(r.get(key) is None for r in group):
                continue
            values = np.array([float(r[key]) for r in group])
            if any(r.get(f"{key}_std") is None for r in group):
                merged[key] = float(values.mean())
                continue
            stds = np.array([float(r[f"{key}_std"]) for r in group])
            if key in ("k_t", "c_t"):
                spread = np.abs(values[:, None] - values[None, :])
                if np.any(spread > _AGREE_SIGMA * np.hypot(stds[:, None], stds[None, :])):
                    raise PodTableError(
                        f"{where} give conflicting {key}: "
                        f"{', '.join(f'{v:.6g}' for v in values)} (beyond {_AGREE_SIGMA:g} "
                        "standard deviations)")
            weights = 1.0 / np.maximum(stds, np.finfo(float).tiny) ** 2
            merged[key] = float(np.sum(weights * values) / np.sum(weights))
            merged[f"{key}_std"] = float(1.0 / np.sqrt(np.sum(weights)))
        return merged
    first = group[0]
    for row in group[1:]:
        for key in ("k_t", "c_t", *_OPTIONAL_KEYS):
            a, b = first.get(key), row.get(key)
            if a is not None and b is not None and not np.isclose(
                float(a), float(b), rtol=rtol, atol=0
            ):
                raise PodTableError(
                    f"{where} give conflicting {key}: {float(a):.6g} and {float(b):.6g} "
                    "(give k_t_std and c_t_std to merge repeated tests by inverse-variance "
                    "means)")
    return {**first, "label": label}


@dataclass(frozen=True, slots=True)
class PodTable:
    """Equivalent pod stiffness and damping measured at several pod lengths.

    Parameters
    ----------
    pod_length : array_like, shape (n,)
        Pod lengths [m], strictly increasing, all > 0.
    k_t : array_like, shape (n,)
        Equivalent axial stiffness K_T [N/m], > 0.
    c_t : array_like, shape (n,)
        Equivalent axial damping C_T [N s/m], >= 0.
    f_n, zeta : array_like, shape (n,), optional
        Natural frequency [Hz] and damping ratio [1] of the pod mode each row came from.
    f_n_std, zeta_std, k_t_std, c_t_std : array_like, shape (n,), optional
        Standard deviations of the above, in the same units.
    labels : sequence of str, optional
        A label per row, for example ``"closed"``.
    interpolation : {"compliance", "linear", "constant"}
        How K_T is interpolated between rows (module docstring); ``"constant"`` needs one row.
    provenance : Mapping, optional
        Where the table came from (files and sha256, settings, versions).
    """

    pod_length: NDArray[np.float64]
    k_t: NDArray[np.float64]
    c_t: NDArray[np.float64]
    f_n: NDArray[np.float64] | None = None
    zeta: NDArray[np.float64] | None = None
    f_n_std: NDArray[np.float64] | None = None
    zeta_std: NDArray[np.float64] | None = None
    k_t_std: NDArray[np.float64] | None = None
    c_t_std: NDArray[np.float64] | None = None
    labels: tuple[str, ...] = ()
    interpolation: Interpolation = "compliance"
    provenance: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        length = np.array(self.pod_length, dtype=np.float64).ravel()
        n = length.size
        if n == 0:
            raise PodTableError("a pod table needs at least one row")
        if not np.all(np.isfinite(length)) or np.any(length <= 0):
            raise PodTableError(f"pod lengths must be finite and > 0 m, got {length.tolist()}")
        if n > 1 and not np.all(np.diff(length) > 0):
            raise PodTableError(
                "pod lengths must be strictly increasing and unique, got "
                f"{', '.join(f'{v * 1e3:.2f}' for v in length)} mm; use PodTable.from_rows "
                "to sort and merge rows"
            )
        length.setflags(write=False)
        object.__setattr__(self, "pod_length", length)
        for name in ("k_t", "c_t", "f_n", "zeta", "f_n_std", "zeta_std", "k_t_std", "c_t_std"):
            value = getattr(self, name)
            required = name in ("k_t", "c_t")
            if value is None and required:
                raise PodTableError(f"{name} is required")
            array = _optional(value, n, name)
            if array is not None and not np.all(np.isfinite(array)):
                raise PodTableError(f"{name} holds NaN / inf: {array.tolist()}")
            object.__setattr__(self, name, array)
        if np.any(self.k_t <= 0):
            raise PodTableError(f"k_t must be > 0 N/m, got {self.k_t.tolist()}")
        if np.any(self.c_t < 0):
            raise PodTableError(f"c_t must be >= 0 N s/m, got {self.c_t.tolist()}")
        labels = tuple(str(label) for label in self.labels)
        if labels and len(labels) != n:
            raise PodTableError(f"{len(labels)} labels for {n} rows")
        object.__setattr__(self, "labels", labels)
        if self.interpolation not in ("compliance", "linear", "constant"):
            raise PodTableError(
                f"unknown interpolation '{self.interpolation}' (use 'compliance', 'linear' or "
                "'constant')"
            )
        if self.interpolation == "constant" and n != 1:
            raise PodTableError(
                f"a constant pod table (--constant-pods) needs one row; this one has {n} "
                f"({length[0] * 1e3:.2f}-{length[-1] * 1e3:.2f} mm): its K_T(L) is interpolated"
            )
        object.__setattr__(self, "provenance", MappingProxyType(dict(self.provenance)))

    @classmethod
    def from_rows(
        cls,
        rows: Sequence[Mapping[str, Any]],
        *,
        interpolation: Interpolation = "compliance",
        provenance: Mapping[str, Any] | None = None,
        rtol: float = 1e-9,
    ) -> PodTable:
        """Build a table from rows with keys ``pod_length``, ``k_t``, ``c_t`` and optional ones.

        Rows are sorted by pod length (a table may list its rows in any order). Rows at the
        same length (within 1 nm) are merged:

        * when every one of them has ``k_t_std`` and ``c_t_std``: inverse-variance means of
          ``k_t``, ``c_t`` (and of ``f_n``, ``zeta`` where those have standard deviations),
          provided each pair of rows agrees within 3 combined standard deviations in ``k_t``
          and ``c_t``; the merged row's label joins theirs with ``+``;
        * otherwise their values must agree within ``rtol`` (a row written twice).

        Raises
        ------
        PodTableError
            No rows, or rows at one length that conflict (the message names the length in
            mm, the labels and the values).
        """
        if not rows:
            raise PodTableError("no rows given")
        order = sorted(range(len(rows)), key=lambda i: float(rows[i]["pod_length"]))
        groups: list[list[Mapping[str, Any]]] = []
        for i in order:
            row = rows[i]
            if groups and abs(float(row["pod_length"])
                              - float(groups[-1][0]["pod_length"])) <= 1e-9:
                groups[-1].append(row)
            else:
                groups.append([row])
        merged = [_merge_rows(group, rtol) for group in groups]
        columns: dict[str, Any] = {
            "pod_length": [float(r["pod_length"]) for r in merged],
            "k_t": [float(r["k_t"]) for r in merged],
            "c_t": [float(r["c_t"]) for r in merged],
        }
        for key in _OPTIONAL_KEYS:
            if all(r.get(key) is not None for r in merged):
                columns[key] = [float(r[key]) for r in merged]
        labels = tuple(str(r.get("label", "")) for r in merged)
        return cls(
            **columns,
            labels=labels if any(labels) else (),
            interpolation=interpolation,
            provenance=provenance or {},
        )

    @classmethod
    def paper_table1(cls, *, interpolation: Interpolation = "compliance") -> PodTable:
        """The paper's Table 1 at closed 760.2 mm, semi-open 864.55 mm (mid-stroke), open 968.9 mm.

        Examples
        --------
        K_T is interpolated in compliance ``1 / K_T`` (the default), so at a tested length it
        is the row's value to rounding, ``1 / (1 / K_T)``, and half-way between the closed
        and semi-open rows it is the harmonic mean of 250 and 146 MN/m:

        >>> table = PodTable.paper_table1()
        >>> round(table.k_t_at(0.7602) / 1e6, 9)  # MN/m
        250.0
        >>> round(table.k_t_at((0.7602 + 0.86455) / 2) / 1e6, 6)
        184.343434
        """
        return cls(
            **{key: np.array(value) for key, value in PAPER_TABLE1.items()},
            labels=("closed", "semi-open", "open"),
            interpolation=interpolation,
            provenance={
                "source": "paper Table 1 (pod modal tests); closed = 760.2 mm, "
                "open = 968.9 mm, semi-open assigned to mid-stroke 864.55 mm"
            },
        )

    @property
    def n_rows(self) -> int:
        """Number of tested pod lengths."""
        return int(self.pod_length.size)

    @property
    def length_range(self) -> tuple[float, float]:
        """Shortest and longest tested pod length [m]."""
        return float(self.pod_length[0]), float(self.pod_length[-1])

    @property
    def is_constant(self) -> bool:
        """Whether the table's one row holds at every pod length (``"constant"``)."""
        return self.interpolation == "constant"

    @property
    def range_text(self) -> str:
        """The tested range for messages, for example ``"812.00-900.00 mm"``."""
        low, high = self.length_range
        if self.n_rows == 1:
            return f"{low * 1e3:.2f} mm"
        return f"{low * 1e3:.2f}-{high * 1e3:.2f} mm"

    def as_constant(self) -> PodTable:
        """This one-row table with ``"constant"`` interpolation (its K_T, C_T at every length).

        Raises
        ------
        PodTableError
            The table has more than one row.
        """
        return PodTable(
            pod_length=self.pod_length, k_t=self.k_t, c_t=self.c_t, f_n=self.f_n,
            zeta=self.zeta, f_n_std=self.f_n_std, zeta_std=self.zeta_std,
            k_t_std=self.k_t_std, c_t_std=self.c_t_std, labels=self.labels,
            interpolation="constant", provenance=self.provenance)

    def outside(self, length: ArrayLike) -> NDArray[np.bool_]:
        """Mask of the lengths [m] outside the tested range (extrapolated when evaluated).

        A constant table's lengths other than its tested one are outside too: its values
        hold there by assumption, not by test.
        """
        lengths = np.asarray(length, dtype=np.float64)
        low, high = self.length_range
        return np.asarray((lengths < low - _LENGTH_TOL) | (lengths > high + _LENGTH_TOL))

    def _check(self, length: NDArray[np.float64], extrapolate: bool) -> None:
        if self.is_constant:
            return
        outside = self.outside(length)
        if not np.any(outside):
            return
        value = float(length[outside].flat[0])
        if self.n_rows == 1:
            raise ExtrapolationError(
                value, self.length_range, "pod length", unit="mm", scale=1e3,
                hint="the pod table has one row, so no law to extrapolate by: pass "
                     "--constant-pods (PodTable.as_constant()) to use its K_T and C_T at every "
                     "pod length")
        if not extrapolate:
            raise ExtrapolationError(
                value, self.length_range, "pod length", unit="mm", scale=1e3,
                hint="pass --extrapolate (extrapolate=True) to continue the pod table's law "
                     "beyond its end rows")

    def _interp(self, length: NDArray[np.float64], values: NDArray[np.float64]) -> NDArray[Any]:
        if self.n_rows == 1:
            return np.full(length.shape, values[0])
        x = self.pod_length
        index = np.clip(np.searchsorted(x, length, side="right") - 1, 0, self.n_rows - 2)
        t = (length - x[index]) / (x[index + 1] - x[index])
        return values[index] + t * (values[index + 1] - values[index])

    def k_t_at(self, length: ArrayLike, *, extrapolate: bool = False) -> Any:
        """Equivalent stiffness K_T [N/m] at pod length(s) ``length`` [m].

        Returns a float for a scalar length, else an array of the same shape. Outside the
        tested range (``extrapolate=True``) the end segment's law is continued (module notes).

        Raises
        ------
        ExtrapolationError
            A length is outside the tested range and not ``extrapolate``; the table has one
            row and is not constant; or the extrapolated stiffness would be ``<= 0``.
        """
        lengths = np.asarray(length, dtype=np.float64)
        self._check(lengths, extrapolate)
        if self.interpolation == "compliance":
            with np.errstate(divide="ignore"):
                k = 1.0 / self._interp(lengths, 1.0 / self.k_t)
        else:
            k = self._interp(lengths, self.k_t)
        bad = ~(np.isfinite(k) & (k > 0))
        if np.any(bad):
            raise ExtrapolationError(
                float(lengths[bad].flat[0]), self.length_range, "pod length", unit="mm",
                scale=1e3, hint="the pod table's law extrapolated there gives a stiffness <= 0; "
                                "test the pod closer to this length")
        return float(k) if np.ndim(k) == 0 else k

    def c_t_at(self, length: ArrayLike, *, extrapolate: bool = False) -> Any:
        """Equivalent damping C_T [N s/m] at pod length(s) ``length`` [m], piecewise linear.

        Continued linearly outside the tested range with ``extrapolate=True``, and never below
        0 (module notes); raises as :meth:`k_t_at`.
        """
        lengths = np.asarray(length, dtype=np.float64)
        self._check(lengths, extrapolate)
        c = np.maximum(self._interp(lengths, self.c_t), 0.0)
        return float(c) if np.ndim(c) == 0 else c

    def scaled(self, *, k_factor: float = 1.0, c_factor: float = 1.0) -> PodTable:
        """A copy with every K_T multiplied by ``k_factor`` and every C_T by ``c_factor``."""
        return PodTable(
            pod_length=self.pod_length,
            k_t=self.k_t * k_factor,
            c_t=self.c_t * c_factor,
            f_n=self.f_n,
            zeta=self.zeta,
            labels=self.labels,
            interpolation=self.interpolation,
            provenance={**self.provenance, "scaled": {"k": k_factor, "c": c_factor}},
        )
