"""Per-pod tables: each of the six pods with its own ``K_T,i(L_i)`` and ``C_T,i(L_i)``.

The platform model (:meth:`hexvib.model.PlatformModel.at_pose`, :func:`hexvib.modal.modal_sweep`)
takes either one :class:`~modalid.podtable.PodTable` shared by every pod (the default, the
paper's assumption) or a :class:`PodTables`: six tables, pod ``i`` (1-6, the order of
:attr:`hexvib.geometry.HexapodGeometry.base_joints`) evaluated at its own length ``L_i``.
``PodTables`` answers the questions the model asks of a table (``k_t_at``, ``c_t_at``,
``outside``, ``length_range``) on (..., 6) arrays of pod lengths, column ``i`` from table
``i``; six equal tables therefore give bit for bit the numbers of the shared one.

Where per-pod tables come from (documented choice: six tables, kept apart):

* a campaign manifest whose tests name their pod (``pod = 1..6`` in ``[[test]]``,
  :mod:`modalid.manifest`): :meth:`PodTables.from_campaign`;
* a per-pod CSV, the pod table CSV with one more column ``pod``
  (:func:`modalid.io.podtable.read_pod_tables_csv`): :meth:`PodTables.read_csv`, the command
  line's ``--pod-tables FILE``.

Both refuse fewer than six pods with :class:`~hexvib.errors.PodTablesError` naming the file and
the pods missing: a pod without a table is never given another pod's values silently.

The common tested range (:attr:`PodTables.length_range`) is the intersection of the six
ranges: a pose is inside when every pod is inside its own table's range.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hexvib.errors import PodTablesError
from modalid.errors import ExtrapolationError
from modalid.io.podtable import read_pod_tables_csv
from modalid.podtable import Interpolation, PodTable

if TYPE_CHECKING:  # the campaign (identification) is imported where it is used
    from modalid.campaign import CampaignResult

__all__ = ["N_PODS", "PodTables", "as_pod_tables"]

N_PODS = 6
"""Number of pods of the hexapod."""


def _missing(pods: Sequence[int]) -> list[int]:
    return [pod for pod in range(1, N_PODS + 1) if pod not in pods]


@dataclass(frozen=True, slots=True)
class PodTables:
    """Six pod tables, one per pod (module docstring).

    Parameters
    ----------
    tables : sequence of PodTable, length 6
        Table of pod 1, ..., pod 6.
    source : str
        Where they came from (a file), for messages.
    """

    tables: tuple[PodTable, ...]
    source: str = ""

    def __post_init__(self) -> None:
        tables = tuple(self.tables)
        where = f"{self.source}: " if self.source else ""
        if len(tables) != N_PODS:
            raise PodTablesError(f"{where}per-pod tables need {N_PODS} pods, got {len(tables)}")
        for number, table in enumerate(tables, start=1):
            if not isinstance(table, PodTable):
                raise PodTablesError(f"{where}pod {number}: not a PodTable, got "
                                     f"{type(table).__name__}")
        object.__setattr__(self, "tables", tables)

    @classmethod
    def shared(cls, table: PodTable) -> PodTables:
        """Six copies of one table: the model gives the numbers of ``table`` itself."""
        return cls((table,) * N_PODS, source=str(table.provenance.get("path", "")))

    @classmethod
    def from_mapping(cls, tables: Mapping[int, PodTable], *, source: str = "") -> PodTables:
        """From pod number (1-6) -> table; PodTablesError naming ``source`` and missing pods."""
        unknown = sorted(pod for pod in tables if pod not in range(1, N_PODS + 1))
        missing = _missing(list(tables))
        where = f"{source}: " if source else ""
        if unknown:
            raise PodTablesError(f"{where}pod number(s) {unknown} outside 1-{N_PODS}")
        if missing:
            raise PodTablesError(
                f"{where}per-pod tables asked, but {len(tables)} of {N_PODS} pods have a table "
                f"(pods {sorted(tables)} given; missing pod(s) "
                f"{', '.join(str(p) for p in missing)})")
        return cls(tuple(tables[pod] for pod in range(1, N_PODS + 1)), source=source)

    @classmethod
    def read_csv(cls, path: str | Path, *,
                 interpolation: Interpolation = "compliance") -> PodTables:
        """Per-pod tables from a CSV with a ``pod`` column (module docstring).

        Raises
        ------
        PodTablesError
            Fewer than six pods, or a pod number above 6 (names the file).
        PodTableError, InputFileError
            The file is not a usable pod table (names the file and line).
        """
        return cls.from_mapping(read_pod_tables_csv(path, interpolation=interpolation),
                                source=str(path))

    @classmethod
    def from_campaign(cls, result: CampaignResult) -> PodTables:
        """Per-pod tables of a campaign whose tests name their pod.

        Raises
        ------
        PodTablesError
            Fewer than six pods have a successful test, or a successful test names no pod
            (names the manifest and the test).
        """
        from modalid.campaign import pod_tables_by_pod

        source = str(result.manifest.path)
        unnamed = [t.spec.id for t in result.tests if t.ok and "pod" not in t.spec.settings]
        if unnamed:
            raise PodTablesError(f"{source}: per-pod tables asked, but test(s) "
                                 f"{', '.join(unnamed)} name no pod (give pod = 1..6)")
        return cls.from_mapping(pod_tables_by_pod(result), source=source)

    # -- what the platform model asks of a table ------------------------------------------
    @property
    def length_range(self) -> tuple[float, float]:
        """Range [m] inside every pod's tested range (module docstring)."""
        return (max(t.length_range[0] for t in self.tables),
                min(t.length_range[1] for t in self.tables))

    @property
    def is_constant(self) -> bool:
        """Whether every table is constant (one row held at every length)."""
        return all(t.is_constant for t in self.tables)

    def _columns(self, name: str, lengths: ArrayLike, **options: Any) -> NDArray[np.float64]:
        values = np.asarray(lengths, dtype=np.float64)
        if values.shape[-1:] != (N_PODS,):
            raise PodTablesError(f"pod lengths must have {N_PODS} columns, got shape "
                                 f"{values.shape}")
        columns = []
        for number, table in enumerate(self.tables, start=1):
            try:
                columns.append(getattr(table, name)(values[..., number - 1], **options))
            except ExtrapolationError as err:
                raise ExtrapolationError(err.value, err.valid_range, f"pod {number} length",
                                         unit="mm", scale=1e3,
                                         hint=str(err).split("; ", 1)[-1]) from err
        return np.stack(np.broadcast_arrays(*columns), axis=-1).astype(np.float64)

    def k_t_at(self, lengths: ArrayLike, *, extrapolate: bool = False) -> NDArray[np.float64]:
        """``K_T,i(L_i)`` [N/m] (..., 6) for pod lengths (..., 6) [m]; raises as PodTable."""
        return self._columns("k_t_at", lengths, extrapolate=extrapolate)

    def c_t_at(self, lengths: ArrayLike, *, extrapolate: bool = False) -> NDArray[np.float64]:
        """``C_T,i(L_i)`` [N s/m] (..., 6) for pod lengths (..., 6) [m]; raises as PodTable."""
        return self._columns("c_t_at", lengths, extrapolate=extrapolate)

    def outside(self, lengths: ArrayLike) -> NDArray[np.bool_]:
        """Mask (..., 6) of the pod lengths [m] outside their own pod's tested range."""
        return self._columns("outside", lengths).astype(bool)


def as_pod_tables(pods: PodTable | PodTables) -> PodTables:
    """``pods`` as six tables (a shared table six times)."""
    return pods if isinstance(pods, PodTables) else PodTables.shared(pods)
