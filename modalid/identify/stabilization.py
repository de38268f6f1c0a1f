"""Stabilization chart as data, and automatic selection of the physical poles.

A parametric estimator (LSCF, pLSCF) run over increasing model orders returns, at each order,
physical poles that stay put and mathematical poles that wander. The chart records every pole in
the band with three flags, each against the nearest pole (in frequency) of the previous order:

- stable in frequency: ``|f - f_prev| / f < f_tol`` (default 1 %);
- stable in damping: ``|zeta - zeta_prev| / zeta < zeta_tol`` (default 5 %);
- stable in vector: ``MAC(l, l_prev) >= mac_min`` (default 0.98) of the participation vectors
  of a poly-reference estimator; with one reference (LSCF) there is no vector and the flag
  follows the frequency flag.

:func:`select_poles` then finds the physical poles with no frequencies given: among the poles
stable in all three senses with ``0 < zeta <= zeta_max`` (negative damping and heavy damping
are unphysical; only poles with positive imaginary part are kept, so conjugates never count
twice), it grows clusters of poles within ``cluster_f_tol`` in frequency and
``cluster_zeta_tol`` in damping of a seed, one pole per order, and keeps a cluster when it spans
at least ``min_fraction`` of the orders. The representative is the member closest to the
cluster's median frequency and damping; the spread of the members is reported.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["PoleCluster", "RejectedPole", "StabilizationChart", "select_poles"]

# default stability tolerances (module docstring), shared with the MDOF fit's keywords
F_TOL = 0.01
ZETA_TOL = 0.05
MAC_MIN = 0.98


def _readonly(array: NDArray) -> NDArray:  # type: ignore[type-arg]
    array = np.array(array)
    array.setflags(write=False)
    return array


@dataclass(frozen=True, slots=True)
class StabilizationChart:
    """Poles of a model over model orders, with stability flags; one row per pole.

    Parameters
    ----------
    orders : ndarray of int, shape (n_orders,)
        Model orders computed, increasing.
    order : ndarray of int, shape (n_poles,)
        Model order of each pole.
    pole : ndarray of complex, shape (n_poles,)
        Continuous-time poles [rad/s], positive imaginary part, window damping included.
    f_n : ndarray, shape (n_poles,)
        Undamped natural frequency ``|pole| / 2 pi`` [Hz].
    zeta : ndarray, shape (n_poles,)
        Damping ratio ``-Re(pole) / |pole|`` [1] (negative for an unstable pole).
    participation : ndarray of complex, shape (n_poles, n_references), optional
        Unit participation vectors (poly-reference estimators only).
    is_stable_frequency, is_stable_damping, is_stable_vector : ndarray of bool, (n_poles,)
        Flags against the previous order (module docstring); False at the first order.
    mac_previous : ndarray, shape (n_poles,)
        MAC with the nearest pole of the previous order (NaN without vectors).
    band : (float, float)
        Band of the estimate [Hz].
    method : str
        ``"lscf"`` or ``"plscf"``.
    f_tol, zeta_tol, mac_min : float
        Tolerances of the flags.
    """

    orders: NDArray[np.int64]
    order: NDArray[np.int64]
    pole: NDArray[np.complex128]
    f_n: NDArray[np.float64]
    zeta: NDArray[np.float64]
    participation: NDArray[np.complex128] | None
    is_stable_frequency: NDArray[np.bool_]
    is_stable_damping: NDArray[np.bool_]
    is_stable_vector: NDArray[np.bool_]
    mac_previous: NDArray[np.float64]
    band: tuple[float, float]
    method: str
    f_tol: float = F_TOL
    zeta_tol: float = ZETA_TOL
    mac_min: float = MAC_MIN

    def __post_init__(self) -> None:
        for name in ("orders", "order", "pole", "f_n", "zeta", "is_stable_frequency",
                     "is_stable_damping", "is_stable_vector", "mac_previous"):
            object.__setattr__(self, name, _readonly(getattr(self, name)))
        if self.participation is not None:
            object.__setattr__(self, "participation", _readonly(self.participation))
        n = self.pole.size
        for name in ("order", "f_n", "zeta", "is_stable_frequency", "is_stable_damping",
                     "is_stable_vector", "mac_previous"):
            if getattr(self, name).shape != (n,):
                raise ValueError(f"{name} must have shape ({n},)")

    @classmethod
    def from_poles(
        cls,
        orders: Sequence[int],
        poles: Sequence[NDArray[np.complex128]],
        participation: Sequence[NDArray[np.complex128] | None],
        *,
        band: tuple[float, float],
        method: str,
        f_tol: float = F_TOL,
        zeta_tol: float = ZETA_TOL,
        mac_min: float = MAC_MIN,
    ) -> StabilizationChart:
        """Chart of the poles per order (positive imaginary part), keeping those in ``band``.

        Parameters
        ----------
        orders : sequence of int
            Model orders, increasing.
        poles : sequence of ndarray of complex
            Poles [rad/s] at each order.
        participation : sequence of (ndarray, shape (n_poles, n_references)) or None
            Participation vectors at each order (None without).
        band : (float, float)
            Band [Hz]; poles outside it are left out.
        method : str
            Estimator name.
        f_tol, zeta_tol, mac_min : float
            Flag tolerances (module docstring).
        """
        rows_order, rows_pole, rows_part = [], [], []
        with_vectors = all(p is not None for p in participation)
        for n, p, vec in zip(orders, poles, participation, strict=True):
            f = np.abs(p) / (2 * np.pi)
            keep = (p.imag > 0) & (f >= band[0]) & (f <= band[1])
            order_idx = np.argsort(f[keep])
            rows_order.append(np.full(int(np.sum(keep)), n))
            rows_pole.append(p[keep][order_idx])
            if with_vectors:
                rows_part.append(np.asarray(vec)[keep][order_idx])
        order = np.concatenate(rows_order).astype(np.int64)
        pole = np.concatenate(rows_pole).astype(complex)
        vectors = np.concatenate(rows_part) if with_vectors and rows_part else None
        f_n = np.abs(pole) / (2 * np.pi)
        zeta = -pole.real / np.abs(pole)
        stable_f = np.zeros(pole.size, dtype=bool)
        stable_z = np.zeros(pole.size, dtype=bool)
        mac_prev = np.full(pole.size, np.nan)
        orders_arr = np.asarray(list(orders), dtype=np.int64)
        for previous, current in itertools.pairwise(orders_arr):
            now = np.nonzero(order == current)[0]
            before = np.nonzero(order == previous)[0]
            if now.size == 0 or before.size == 0:
                continue
            nearest = before[np.argmin(np.abs(f_n[now, None] - f_n[None, before]), axis=1)]
            stable_f[now] = np.abs(f_n[now] - f_n[nearest]) < f_tol * f_n[now]
            stable_z[now] = np.abs(zeta[now] - zeta[nearest]) < zeta_tol * np.abs(zeta[now])
            if vectors is not None:
                overlap = np.abs(np.sum(vectors[now].conj() * vectors[nearest], axis=1)) ** 2
                norms = (np.sum(np.abs(vectors[now]) ** 2, axis=1)
                         * np.sum(np.abs(vectors[nearest]) ** 2, axis=1))
                mac_prev[now] = overlap / norms
        stable_v = stable_f.copy() if vectors is None else mac_prev >= mac_min
        return cls(
            orders=orders_arr, order=order, pole=pole, f_n=f_n, zeta=zeta,
            participation=vectors, is_stable_frequency=stable_f, is_stable_damping=stable_z,
            is_stable_vector=stable_v, mac_previous=mac_prev,
            band=(float(band[0]), float(band[1])), method=method, f_tol=f_tol,
            zeta_tol=zeta_tol, mac_min=mac_min,
        )

    @property
    def n_orders(self) -> int:
        """Number of model orders."""
        return int(self.orders.size)

    @property
    def is_stable(self) -> NDArray[np.bool_]:
        """Stable in frequency, damping and vector."""
        return self.is_stable_frequency & self.is_stable_damping & self.is_stable_vector

    def at_order(self, order: int) -> NDArray[np.int64]:
        """Row indices of the poles of one model order."""
        return np.nonzero(self.order == order)[0]


@dataclass(frozen=True, slots=True)
class PoleCluster:
    """A physical pole found in a stabilization chart.

    Parameters
    ----------
    f_n : float
        Natural frequency of the representative pole [Hz].
    zeta : float
        Its damping ratio [1].
    pole : complex
        The representative pole [rad/s].
    participation : ndarray of complex, shape (n_references,), optional
        Its participation vector.
    members : ndarray of int
        Chart rows of the cluster (one per order).
    f_n_spread, zeta_spread : float
        Robust standard deviation (1.4826 MAD) of the members' ``f_n`` [Hz] and ``zeta``.
    fraction : float
        Share of the chart's orders in which the cluster has a member.
    """

    f_n: float
    zeta: float
    pole: complex
    participation: NDArray[np.complex128] | None
    members: NDArray[np.int64]
    f_n_spread: float
    zeta_spread: float
    fraction: float


@dataclass(frozen=True, slots=True)
class RejectedPole:
    """A stable column of a chart that was not taken as a mode, and why.

    Parameters
    ----------
    f_n : float
        Natural frequency of the column's representative pole [Hz] (as fitted).
    zeta : float
        Its damping ratio [1].
    fraction : float
        Share of the chart's orders in which the column has a member.
    reason : str
        Why it was not selected (too few orders, too heavily damped, merged into a
        neighbour, not resolved by the lines).
    """

    f_n: float
    zeta: float
    fraction: float
    reason: str

    def to_dict(self) -> dict[str, float | str]:
        """JSON-ready entry (``f_n`` in Hz)."""
        return {"f_n": self.f_n, "zeta": self.zeta, "fraction": self.fraction,
                "reason": self.reason}


def select_poles(
    chart: StabilizationChart,
    *,
    min_fraction: float = 0.4,
    zeta_max: float = 0.2,
    cluster_f_tol: float = 0.005,
    cluster_zeta_tol: float = 0.25,
) -> tuple[PoleCluster, ...]:
    """The physical poles of a chart, found automatically (module docstring).

    Parameters
    ----------
    chart : StabilizationChart
        Poles over model orders.
    min_fraction : float
        A cluster must have members in at least this share of the chart's orders.
    zeta_max : float
        Poles with a larger damping ratio are not physical (nor those with ``zeta <= 0``).
    cluster_f_tol, cluster_zeta_tol : float
        Relative reach of a cluster in frequency and damping around its seed.

    Returns
    -------
    tuple of PoleCluster
        Sorted by frequency; empty when no pole is stable enough.
    """
    candidates = np.nonzero(chart.is_stable & (chart.zeta > 0) & (chart.zeta <= zeta_max))[0]
    candidates = candidates[np.argsort(chart.f_n[candidates], kind="stable")]
    f, z = chart.f_n[candidates], chart.zeta[candidates]
    order_index = np.searchsorted(chart.orders, chart.order[candidates])
    # neighbour pairs (i, j): sorted by frequency, so each i reaches a contiguous window
    lo = np.searchsorted(f, f * (1 - cluster_f_tol), side="left")
    hi = np.searchsorted(f, f * (1 + cluster_f_tol), side="right")
    seeds = np.repeat(np.arange(f.size), hi - lo)
    others = np.arange(seeds.size) - np.repeat(np.cumsum(hi - lo) - (hi - lo), hi - lo)
    others = others + np.repeat(lo, hi - lo)
    close = (np.abs(f[others] - f[seeds]) <= cluster_f_tol * f[seeds]) & (
        np.abs(z[others] - z[seeds]) <= cluster_zeta_tol * z[seeds]
    )
    seeds, others = seeds[close], others[close]
    alive = np.ones(f.size, dtype=bool)
    needed = min_fraction * chart.n_orders
    clusters: list[PoleCluster] = []
    while True:
        live = alive[seeds] & alive[others]
        s_live, o_live = seeds[live], others[live]
        if s_live.size == 0:
            break
        # distinct orders reached from each seed
        hits = np.zeros((f.size, chart.n_orders), dtype=bool)
        hits[s_live, order_index[o_live]] = True
        counts = hits.sum(axis=1)
        seed = int(np.argmax(counts))
        if counts[seed] < needed:
            break
        reach = o_live[s_live == seed]
        # one member per order: the one nearest the seed in frequency
        by_order = np.lexsort((np.abs(f[reach] - f[seed]), order_index[reach]))
        reach = reach[by_order]
        first = np.r_[True, np.diff(order_index[reach]) != 0]
        idx = reach[first]
        f_med, z_med = np.median(f[idx]), np.median(z[idx])
        distance = ((f[idx] - f_med) / (cluster_f_tol * f_med)) ** 2 + (
            (z[idx] - z_med) / (cluster_zeta_tol * z_med)
        ) ** 2
        row = candidates[idx[int(np.argmin(distance))]]
        clusters.append(
            PoleCluster(
                f_n=float(chart.f_n[row]),
                zeta=float(chart.zeta[row]),
                pole=complex(chart.pole[row]),
                participation=None if chart.participation is None else chart.participation[row],
                members=np.sort(candidates[idx]),
                f_n_spread=float(1.4826 * np.median(np.abs(f[idx] - f_med))),
                zeta_spread=float(1.4826 * np.median(np.abs(z[idx] - z_med))),
                fraction=float(idx.size / chart.n_orders),
            )
        )
        # retire the members and every candidate of the same mode
        alive[idx] = False
        alive &= ~((np.abs(f - f_med) <= cluster_f_tol * f_med)
                   & (np.abs(z - z_med) <= cluster_zeta_tol * z_med))
    return tuple(sorted(clusters, key=lambda c: c.f_n))
