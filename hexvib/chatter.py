"""Regenerative chatter stability lobes: zero-order frequency-domain solution.

Altintas & Budak (1995), "Analytical prediction of stability lobes in milling", CIRP Annals
44(1):357-362; Altintas, *Manufacturing Automation*, 2nd ed. (2012), sec. 3.4. With the
dynamic chip thickness ``h = dx sin(phi) + dy cos(phi)`` (``dx = x(t) - x(t - T)``: relative
tool-workpiece displacement now minus one tooth period ago), the time-averaged dynamic milling
force is ``F = (a K_t / 2) (Z / 2 pi) [alpha] (1 - exp(-j omega_c T)) [G(j omega_c)] F``. The
directional factors over the engagement window are

    alpha_xx = 1/2 [ cos 2phi - 2 K_r phi + K_r sin 2phi ]
    alpha_xy = 1/2 [ -sin 2phi - 2 phi + K_r cos 2phi ]
    alpha_yx = 1/2 [ -sin 2phi + 2 phi + K_r cos 2phi ]
    alpha_yy = 1/2 [ -cos 2phi - 2 K_r phi - K_r sin 2phi ]    from phi_st to phi_ex,

``K_r = k_r / k_t``. At the chatter frequency ``omega_c`` the eigenvalues ``mu`` of
``[alpha][G]`` give ``Lambda = -1 / mu`` and

    a_lim = -2 pi Lambda_R (1 + kappa^2) / (Z K_t),   kappa = Lambda_I / Lambda_R,
    epsilon = pi - 2 atan(kappa),   T = (epsilon + 2 k pi) / omega_c,   n = 60 / (Z T),

for lobes ``k = 0, 1, ...``; only eigenvalues with ``Lambda_R < 0`` give a positive depth.

These formulas use the Altintas projection (``F_y = +F_t sin - F_r cos``, see
:mod:`hexvib.milling`). For a rigid tool and a flexible workpiece (the hexapod table carrying the
part) the force on the workpiece is ``-F`` and the relative displacement tool-minus-workpiece is
``G_w F``: the same equations hold with ``G`` the workpiece (tool-point) receptance.

For a single mode in x only (``G_yy = G_xy = G_yx = 0``), ``mu = alpha_xx G`` and
``a_lim = 2 pi / (Z K_t alpha_xx Re G)``, positive only where ``alpha_xx Re G > 0``. With
``alpha_xx < 0`` (a full slot: ``alpha_xx = -pi K_r / 2``) chatter is above the natural
frequency, where ``Re G < 0``; ``min Re G = -1 / (4 k zeta (1 + zeta))`` at
``omega_n sqrt(1 + 2 zeta)`` gives the absolute stable depth
``a_crit = 8 pi k zeta (1 + zeta) / (Z K_t |alpha_xx|)`` — Tlusty's
``b_lim,crit = 2 k zeta (1 + zeta) / (K_s mu)`` with ``K_s mu = Z K_t |alpha_xx| / (4 pi)``
(Schmitz & Smith, *Machining Dynamics*, 2009, ch. 4). With ``alpha_xx > 0`` chatter is below
it, where ``Re G > 0``; ``max Re G = 1 / (4 k zeta (1 - zeta))`` at ``omega_n sqrt(1 - 2 zeta)``
gives ``a_crit = 8 pi k zeta (1 - zeta) / (Z K_t alpha_xx)``. The general formulas above cover
both signs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hexvib.errors import MillingInputError
from hexvib.milling import MillingCondition
from modalid.frf import FRF, FRFQuantity

__all__ = ["StabilityLobes", "directional_factors", "stability_lobes"]


def directional_factors(entry_angle: float, exit_angle: float,
                        radial_ratio: float) -> NDArray[np.float64]:
    """Average directional factors ``[[a_xx, a_xy], [a_yx, a_yy]]`` [1] (Altintas & Budak).

    Parameters
    ----------
    entry_angle, exit_angle : float
        Engagement window ``phi_st``, ``phi_ex`` [rad].
    radial_ratio : float
        ``K_r = k_r / k_t`` [1].

    Returns
    -------
    ndarray, shape (2, 2)
        The bracketed expressions of the module notes, evaluated from entry to exit.
    """
    kr = float(radial_ratio)

    def terms(phi: float) -> NDArray[np.float64]:
        s2, c2 = np.sin(2 * phi), np.cos(2 * phi)
        return 0.5 * np.array([
            [c2 - 2 * kr * phi + kr * s2, -s2 - 2 * phi + kr * c2],
            [-s2 + 2 * phi + kr * c2, -c2 - 2 * kr * phi - kr * s2],
        ])

    return terms(float(exit_angle)) - terms(float(entry_angle))


@dataclass(frozen=True, slots=True)
class StabilityLobes:
    """Chatter stability lobes: limiting axial depth against spindle speed.

    Parameters
    ----------
    chatter_freq : ndarray, shape (n_freq,)
        Candidate chatter frequencies [Hz] (the FRF lines used).
    depth_limit : ndarray, shape (2, n_freq)
        Limiting axial depth ``a_lim`` [m] for each of the two eigenvalues at each chatter
        frequency; NaN where that eigenvalue gives no positive depth.
    spindle_speed_rpm : ndarray, shape (2, n_lobes, n_freq)
        Spindle speed [rpm] of lobe ``k`` for each eigenvalue and chatter frequency.
    lobe : ndarray of int, shape (n_lobes,)
        Lobe numbers ``k = 0 .. K``.
    n_teeth : int
        ``Z`` used.
    """

    chatter_freq: NDArray[np.float64]
    depth_limit: NDArray[np.float64]
    spindle_speed_rpm: NDArray[np.float64]
    lobe: NDArray[np.int64]
    n_teeth: int

    def __post_init__(self) -> None:
        for name in ("chatter_freq", "depth_limit", "spindle_speed_rpm"):
            array = np.array(getattr(self, name), dtype=float)
            array.setflags(write=False)
            object.__setattr__(self, name, array)
        lobe = np.array(self.lobe, dtype=np.int64)
        lobe.setflags(write=False)
        object.__setattr__(self, "lobe", lobe)
        n_freq = self.chatter_freq.size
        if self.depth_limit.shape != (2, n_freq) or self.spindle_speed_rpm.shape != (
            2, lobe.size, n_freq
        ):
            raise ValueError("depth_limit / spindle_speed_rpm shapes do not match the axes")

    @property
    def critical_depth(self) -> float:
        """Absolute stable depth: the smallest ``a_lim`` over all speeds [m]."""
        return float(np.nanmin(self.depth_limit))

    def limit_at(self, spindle_speed_rpm: ArrayLike) -> NDArray[np.float64]:
        """Stability limit (lower envelope of all lobes) at given spindle speeds.

        Each lobe curve ``(n(omega_c), a_lim(omega_c))`` is split into runs monotone in ``n``
        and linearly interpolated; the limit is the minimum over all runs covering a speed.

        Parameters
        ----------
        spindle_speed_rpm : array_like
            Spindle speeds [rpm].

        Returns
        -------
        ndarray
            ``a_lim`` [m] at each speed; ``inf`` where no lobe covers it (no chatter found in
            the frequency band of the FRF).
        """
        speeds = np.asarray(spindle_speed_rpm, dtype=float)
        limit = np.full(speeds.shape, np.inf)
        for branch in range(2):
            depth = self.depth_limit[branch]
            for k in range(self.lobe.size):
                speed = self.spindle_speed_rpm[branch, k]
                for run in _monotone_runs(speed, depth):
                    n_run, a_run = speed[run], depth[run]
                    if n_run[0] > n_run[-1]:
                        n_run, a_run = n_run[::-1], a_run[::-1]
                    inside = (speeds >= n_run[0]) & (speeds <= n_run[-1])
                    if np.any(inside):
                        value = np.interp(speeds[inside], n_run, a_run)
                        limit[inside] = np.minimum(limit[inside], value)
        return limit


def _monotone_runs(speed: NDArray[np.float64], depth: NDArray[np.float64]) -> list[slice]:
    """Index slices of finite stretches of ``speed`` that are strictly monotone."""
    finite = np.isfinite(depth) & np.isfinite(speed)
    step = np.sign(np.diff(np.where(finite, speed, 0.0)))
    valid = finite[:-1] & finite[1:] & (step != 0)  # segment i joins points i and i + 1
    if not np.any(valid):
        return []
    same_before = np.concatenate([[False], valid[:-1] & (step[1:] == step[:-1])])
    same_after = np.concatenate([valid[1:] & (step[1:] == step[:-1]), [False]])
    starts = np.nonzero(valid & ~same_before)[0]
    stops = np.nonzero(valid & ~same_after)[0]
    return [slice(int(a), int(b) + 2) for a, b in zip(starts, stops, strict=True)]


def _tracked_eigenvalues(matrices: NDArray[np.complex128]) -> NDArray[np.complex128]:
    """Eigenvalues of (n, 2, 2) matrices as two branches continuous along the first axis.

    ``eigvals`` returns each pair in no particular order; a branch swap between neighbouring
    lines would break a lobe curve, so each pair is ordered to stay closest to the previous
    one (the larger magnitude first on the first line).
    """
    eig = np.linalg.eigvals(matrices)  # (n, 2)
    if np.abs(eig[0, 1]) > np.abs(eig[0, 0]):
        eig[0] = eig[0, ::-1]
    same = np.abs(eig[1:, 0] - eig[:-1, 0]) + np.abs(eig[1:, 1] - eig[:-1, 1])
    crossed = np.abs(eig[1:, 0] - eig[:-1, 1]) + np.abs(eig[1:, 1] - eig[:-1, 0])
    swap = np.concatenate([[0], np.cumsum(crossed < same) % 2]).astype(bool)
    swap[0] = False
    eig[swap] = eig[swap, ::-1]
    return eig.T


def _as_xy_receptance(
    frf: FRF | tuple[ArrayLike, ArrayLike],
) -> tuple[NDArray[np.float64], NDArray[np.complex128]]:
    if isinstance(frf, FRF):
        if frf.quantity is not FRFQuantity.RECEPTANCE:
            frf = frf.to(FRFQuantity.RECEPTANCE)
        freq, values = frf.freq, frf.values
    else:
        freq = np.asarray(frf[0], dtype=float)
        values = np.asarray(frf[1], dtype=np.complex128)
    if values.ndim != 3 or values.shape[:2] != (2, 2) or values.shape[2] != freq.size:
        raise MillingInputError(
            f"the tool-point FRF must be 2 x 2 (xx, xy / yx, yy) over {freq.size} lines, "
            f"got shape {values.shape}"
        )
    if freq.size < 2 or not np.all(np.isfinite(values)):
        raise MillingInputError("the tool-point FRF needs >= 2 finite frequency lines")
    return freq, values


def stability_lobes(
    frf: FRF | tuple[ArrayLike, ArrayLike],
    condition: MillingCondition,
    *,
    n_lobes: int = 20,
) -> StabilityLobes:
    """Zero-order (Altintas-Budak) stability lobes from a tool-point receptance.

    Parameters
    ----------
    frf : FRF or (freq, values)
        Receptance between the tool point's x and y (feed and normal directions of the cut),
        2 outputs x 2 inputs [m/N]: an :class:`~modalid.frf.FRF` (converted to receptance if
        needed) or a pair ``freq`` (n,) [Hz], ``values`` (2, 2, n). The relative
        tool-to-workpiece receptance; for a rigid tool, that of the workpiece.
    condition : MillingCondition
        Supplies ``Z``, ``k_t``, ``K_r = k_r / k_t`` and the engagement window (its axial
        depth and feed are not used).
    n_lobes : int
        Number of lobes ``k = 0 .. n_lobes - 1``.

    Returns
    -------
    StabilityLobes
    """
    if isinstance(n_lobes, bool) or int(n_lobes) != n_lobes or n_lobes < 1:
        raise MillingInputError(f"n_lobes must be an integer >= 1, got {n_lobes!r}")
    freq, values = _as_xy_receptance(frf)
    keep = freq > 0
    freq, values = freq[keep], values[:, :, keep]
    alpha = directional_factors(condition.entry_angle, condition.exit_angle,
                                condition.coefficients.radial_ratio)
    oriented = np.einsum("ij,jkn->nik", alpha, values)  # (n, 2, 2)
    mu = _tracked_eigenvalues(oriented)  # (2, n)
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = -1.0 / mu
        lam_r, lam_i = lam.real, lam.imag
        kappa = lam_i / lam_r
        depth = -2.0 * np.pi * lam_r * (1.0 + kappa**2) / (
            condition.n_teeth * condition.coefficients.k_t
        )
    valid = np.isfinite(depth) & (lam_r < 0) & (depth > 0)
    depth = np.where(valid, depth, np.nan)
    epsilon = np.pi - 2.0 * np.arctan(np.where(valid, kappa, 0.0))  # (2, n) in (0, 2 pi)
    omega_c = 2.0 * np.pi * freq
    lobe = np.arange(int(n_lobes))
    period = (epsilon[:, None, :] + 2.0 * np.pi * lobe[None, :, None]) / omega_c
    speed = 60.0 / (condition.n_teeth * period)
    speed = np.where(valid[:, None, :], speed, np.nan)
    return StabilityLobes(
        chatter_freq=freq, depth_limit=depth, spindle_speed_rpm=speed, lobe=lobe,
        n_teeth=condition.n_teeth,
    )
