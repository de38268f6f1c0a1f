"""Uncertainty of the pod table carried to the platform: natural frequencies, peaks, band edges.

Parameters. The uncertain inputs are the identified rows of the pod table(s): each row's
``K_T`` and ``C_T`` with their standard deviations ``k_t_std``, ``c_t_std`` (from the
identification, :mod:`modalid.stiffness`), taken independent of each other. A shared table
(one :class:`~modalid.podtable.PodTable` for every pod) has one set of rows, so the six
pods' errors are correlated through it (pods at one length move together); per-pod tables
(:class:`hexvib.pods.PodTables`) have a set per pod, independent across pods. A row without a
standard deviation is exact.

Natural frequencies, by linearisation (closed form). For mass-normalised undamped modes
``phi_r`` (``phi^T M phi = I``) a stiffness change ``dK_V`` moves ``lambda_r = omega_r^2`` by
``d lambda_r = phi_r^T dK_V phi_r``. With ``K_V = J^-T diag(K_T) J^-1`` this is
``d lambda_r = sum_i (J^-1 phi_r)_i^2 dK_T,i``, and ``dK_T,i`` follows from the rows through
the table's interpolation law at ``L_i`` (``"compliance"``: ``K = 1 / ((1-t)/K_a + t/K_b)``,
``dK/dK_a = (1-t) K^2 / K_a^2``; ``"linear"``: ``1-t``, ``t``; ``"constant"``: 1). Then
``d f_r = f_r d lambda_r / (2 lambda_r)`` and ``var f_r = sum_p (d f_r / d p)^2 std_p^2``.
``C_T`` does not enter undamped frequencies.

Any other output (peak amplitudes, safe-speed band edges), by the same linearisation with
derivatives from central differences of the output (:func:`propagate`): a step of one
standard deviation of each parameter up and down, ``2 n_parameters`` evaluations; ``K_T`` and
``C_T`` both enter (a resonant peak scales with ``1 / C_T``).

Monte Carlo check (:func:`monte_carlo`): the rows are drawn ``N(value, std)`` with a seeded
generator, the output evaluated per draw, and the sample standard deviation compared with the
linearised one; for the pod tables' ~1 % standard deviations the two agree to the sampling
error ``1 / sqrt(2 n)``. Costs per pose are in ``bench/README_uncertainty.md``; how a
workspace x samples x spindle-speed sweep splits across processes is in
``docs/hexvib_uncertainty.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hexvib.geometry import HexapodGeometry
from hexvib.inertia import PlatformInertia
from hexvib.modal import modal_analysis
from hexvib.model import PlatformModel
from hexvib.pods import PodTables, as_pod_tables
from hexvib.pose import Pose
from modalid.podtable import PodTable

__all__ = [
    "FrequencyUncertainty",
    "TableParameter",
    "frequency_uncertainty",
    "monte_carlo",
    "natural_frequencies_of",
    "propagate",
    "table_parameters",
    "with_parameters",
]


@dataclass(frozen=True, slots=True)
class TableParameter:
    """One uncertain input: ``K_T`` or ``C_T`` of one row of one table.

    Parameters
    ----------
    table : int
        Index among the distinct tables (0 for a shared table; pod - 1 for per-pod tables).
    row : int
        Row of that table.
    quantity : {"k_t", "c_t"}
        Which value.
    value, std : float
        The value [N/m or N s/m] and its standard deviation.
    """

    table: int
    row: int
    quantity: str
    value: float
    std: float

    @property
    def name(self) -> str:
        """For example ``"table 1 row 2 k_t"`` (1-based)."""
        return f"table {self.table + 1} row {self.row + 1} {self.quantity}"


def _distinct(pods: PodTable | PodTables) -> tuple[tuple[PodTable, ...], tuple[int, ...]]:
    """The distinct tables and, per pod, the index of its table."""
    tables = as_pod_tables(pods).tables
    distinct: list[PodTable] = []
    index = []
    for table in tables:
        found = next((i for i, t in enumerate(distinct) if t is table), None)
        if found is None:
            distinct.append(table)
            found = len(distinct) - 1
        index.append(found)
    return tuple(distinct), tuple(index)


def table_parameters(pods: PodTable | PodTables, *, damping: bool = True
                     ) -> tuple[TableParameter, ...]:
    """Every uncertain row value (module docstring): std > 0 only; ``damping``: C_T too."""
    distinct, _ = _distinct(pods)
    out = []
    for t, table in enumerate(distinct):
        for quantity in ("k_t", "c_t") if damping else ("k_t",):
            std = getattr(table, f"{quantity}_std")
            if std is None:
                continue
            values = getattr(table, quantity)
            out.extend(TableParameter(t, r, quantity, float(values[r]), float(std[r]))
                       for r in range(table.n_rows) if std[r] > 0)
    return tuple(out)


def with_parameters(pods: PodTable | PodTables, parameters: tuple[TableParameter, ...],
                    values: NDArray[np.float64]) -> PodTable | PodTables:
    """The same table(s) with ``parameters`` set to ``values`` (same kind as ``pods``)."""
    distinct, index = _distinct(pods)
    columns = [{"k_t": t.k_t.copy(), "c_t": t.c_t.copy()} for t in distinct]
    for parameter, value in zip(parameters, values, strict=True):
        columns[parameter.table][parameter.quantity][parameter.row] = value
    changed = tuple(PodTable(pod_length=t.pod_length, k_t=c["k_t"], c_t=c["c_t"], f_n=t.f_n,
                             zeta=t.zeta, f_n_std=t.f_n_std, zeta_std=t.zeta_std,
                             k_t_std=t.k_t_std, c_t_std=t.c_t_std, labels=t.labels,
                             interpolation=t.interpolation, provenance=t.provenance)
                    for t, c in zip(distinct, columns, strict=True))
    if isinstance(pods, PodTable):
        return changed[0]
    return PodTables(tuple(changed[i] for i in index), source=pods.source)


def _stiffness_gradient(table: PodTable, length: float) -> NDArray[np.float64]:
    """``dK_T(L) / dK_row`` (n_rows,) under the table's interpolation law."""
    gradient = np.zeros(table.n_rows)
    if table.n_rows == 1:
        gradient[0] = 1.0
        return gradient
    x = table.pod_length
    a = int(np.clip(np.searchsorted(x, length, side="right") - 1, 0, table.n_rows - 2))
    t = (length - x[a]) / (x[a + 1] - x[a])
    if table.interpolation == "compliance":
        k = 1.0 / ((1 - t) / table.k_t[a] + t / table.k_t[a + 1])
        gradient[a] = (1 - t) * k**2 / table.k_t[a] ** 2
        gradient[a + 1] = t * k**2 / table.k_t[a + 1] ** 2
    else:
        gradient[a], gradient[a + 1] = 1 - t, t
    return gradient


@dataclass(frozen=True, slots=True)
class FrequencyUncertainty:
    """Natural frequencies at one pose with their linearised standard deviations.

    Parameters
    ----------
    f_n : ndarray, shape (6,)
        Undamped natural frequencies [Hz].
    f_n_std : ndarray, shape (6,)
        Their standard deviations [Hz].
    sensitivity : ndarray, shape (6, n_parameters)
        ``d f_r / d p`` [Hz per N/m].
    parameters : tuple of TableParameter
        The ``K_T`` rows ``p`` (C_T does not enter).
    labels : tuple of str
        Mode labels.
    """

    f_n: NDArray[np.float64]
    f_n_std: NDArray[np.float64]
    sensitivity: NDArray[np.float64]
    parameters: tuple[TableParameter, ...]
    labels: tuple[str, ...]

    def __post_init__(self) -> None:
        for name in ("f_n", "f_n_std", "sensitivity"):
            array = np.array(getattr(self, name), dtype=np.float64)
            array.setflags(write=False)
            object.__setattr__(self, name, array)


def frequency_uncertainty(model: PlatformModel, pods: PodTable | PodTables
                          ) -> FrequencyUncertainty:
    """Linearised standard deviations of the natural frequencies at one pose.

    Parameters
    ----------
    model : PlatformModel
        The model at one pose, assembled from ``pods``.
    pods : PodTable or PodTables
        The table(s) with ``k_t_std`` (rows without it are exact).

    Returns
    -------
    FrequencyUncertainty
        Closed form of the module docstring.
    """
    modes = modal_analysis(model, state_space=False)
    parameters = table_parameters(pods, damping=False)
    distinct, index = _distinct(pods)
    pod_motion = model.inv_jacobian @ modes.mode_shapes  # (pod, mode)
    lam = (2 * np.pi * modes.f_n) ** 2
    d_lambda_d_kt = pod_motion**2  # (pod, mode): d lambda_r / d K_T,i
    sensitivity = np.zeros((6, len(parameters)))
    for p, parameter in enumerate(parameters):
        for pod in range(6):
            if index[pod] != parameter.table:
                continue
            gradient = _stiffness_gradient(distinct[parameter.table],
                                           float(model.pod_lengths[pod]))[parameter.row]
            sensitivity[:, p] += d_lambda_d_kt[pod] * gradient
    sensitivity *= (modes.f_n / (2 * lam))[:, None]
    stds = np.array([p.std for p in parameters])
    f_std = np.sqrt(np.sum((sensitivity * stds) ** 2, axis=1)) if parameters else np.zeros(6)
    return FrequencyUncertainty(modes.f_n, f_std, sensitivity, parameters,
                                tuple(str(label) for label in modes.labels))


def propagate(function: Callable[[PodTable | PodTables], NDArray[np.float64]],
              pods: PodTable | PodTables, *, damping: bool = True, step: float = 1.0
              ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Value and linearised standard deviation of ``function(pods)`` (central differences).

    Parameters
    ----------
    function : callable
        ``pods -> array`` (any shape), for example peak amplitudes of a milling sweep.
    pods : PodTable or PodTables
        The identified table(s) with standard deviations.
    damping : bool
        Include the ``C_T`` rows.
    step : float
        Difference step in standard deviations (1: the secant over +-1 sigma, which also
        averages the curvature a near-degenerate pair of modes gives; small: the derivative).

    Returns
    -------
    value, std : ndarray
        ``function(pods)`` and its standard deviation, same shape.
    """
    parameters = table_parameters(pods, damping=damping)
    value = np.asarray(function(pods), dtype=np.float64)
    nominal = np.array([p.value for p in parameters])
    variance = np.zeros_like(value)
    for p, parameter in enumerate(parameters):
        delta = np.zeros_like(nominal)
        delta[p] = step * parameter.std
        up = np.asarray(function(with_parameters(pods, parameters, nominal + delta)))
        down = np.asarray(function(with_parameters(pods, parameters, nominal - delta)))
        variance += ((up - down) / (2.0 * step)) ** 2  # (df/dp std_p)^2
    return value, np.sqrt(variance)


def monte_carlo(function: Callable[[PodTable | PodTables], NDArray[np.float64]],
                pods: PodTable | PodTables, *, n_samples: int,
                rng: np.random.Generator | int, damping: bool = True) -> NDArray[np.float64]:
    """``function`` over ``n_samples`` seeded draws of the table rows: (n_samples, ...).

    Rows are drawn ``N(value, std)`` independently (module docstring); a draw that would make
    a value ``<= 0`` (``K_T``) or ``< 0`` (``C_T``) is drawn again.
    """
    generator = np.random.default_rng(rng)
    parameters = table_parameters(pods, damping=damping)
    nominal = np.array([p.value for p in parameters])
    stds = np.array([p.std for p in parameters])
    floor = np.array([0.0 if p.quantity == "c_t" else np.nextafter(0.0, 1.0)
                      for p in parameters])
    out = []
    for _ in range(n_samples):
        draw = nominal + stds * generator.standard_normal(nominal.size)
        while np.any(draw < floor):
            draw = nominal + stds * generator.standard_normal(nominal.size)
        out.append(np.asarray(function(with_parameters(pods, parameters, draw))))
    return np.array(out)


def natural_frequencies_of(geometry: HexapodGeometry, pose: Pose, inertia: PlatformInertia,
                           **options: Any) -> Callable[[PodTable | PodTables],
                                                       NDArray[np.float64]]:
    """``pods -> f_n`` (6,) [Hz] at one pose: a ``function`` for :func:`propagate`."""
    def evaluate(pods: PodTable | PodTables) -> NDArray[np.float64]:
        model = PlatformModel.at_pose(geometry, pose, pods, inertia, **options)
        return modal_analysis(model, state_space=False).f_n

    return evaluate
