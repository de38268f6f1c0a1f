"""Modal-model least squares shared by the SDOF and MDOF fits (private).

Model of one output / input pair in receptance, for a time dependence ``exp(+j omega t)``::

    H(omega) = sum_r [ R_r / (j omega - lambda_r) + conj(R_r) / (j omega - conj(lambda_r)) ]
               + u - l / omega^2

with poles ``lambda_r = -zeta_r omega_r + j omega_r sqrt(1 - zeta_r^2)``, residues
``R_r = A_r / (2 j omega_d,r)`` (``A_r`` the modal constant [1/kg] of
``A_r / (omega_r^2 - omega^2 + 2 j zeta_r omega_r omega)``, real for a normal mode),
an upper residual ``u`` [m/N] (modes above the band, a residual compliance) and a lower
residual ``l`` [1/kg] (modes below the band, a residual inverse mass). ``u`` and ``l`` are
complex: their imaginary parts carry the damping of the out-of-band modes, without which the
fitted damping ratio of an in-band mode is biased (by 0.2 % for a pod mode with a second mode at
twice its frequency). ``A_r``, ``u`` and ``l`` enter linearly: their columns form the
*basis*. The measured form (mobility, accelerance) is
fitted directly: every column is multiplied by ``(j omega)^order``, so the residual is
minimised in the units the FRF was measured in, where the noise is closest to uniform.

The poles are refined by variable projection (Golub & Pereyra): for given poles the linear
parameters are the least-squares solution, and a Gauss-Newton solver moves the poles with the
Kaufman Jacobian of the projected residual. Covariances use the heteroscedasticity-consistent
sandwich ``(J^T J)^-1 J^T diag(r^2) J (J^T J)^-1`` (White), scaled by ``n / (n - p)``: it holds
when the noise level varies over the band (relative noise near a peak) and needs no noise
model.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from modalid.errors import FitError

N_RESIDUAL_COLUMNS = 4  # Re u, Im u (residual compliance); Re l, Im l (residual inverse mass)


def pole(omega_n: NDArray[np.float64], zeta: NDArray[np.float64]) -> NDArray[np.complex128]:
    """Pole ``-zeta omega_n + j omega_n sqrt(1 - zeta^2)`` [rad/s]."""
    return -zeta * omega_n + 1j * omega_n * np.sqrt(1.0 - zeta**2)


def from_pole(poles: NDArray[np.complex128]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Undamped angular frequency [rad/s] and damping ratio of poles (upper half plane)."""
    omega_n = np.abs(poles)
    return omega_n, -poles.real / omega_n


def remove_window(
    omega_n: NDArray[np.float64], zeta: NDArray[np.float64], decay_rate: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Undo the damping an exponential window ``exp(-decay_rate t)`` adds to each pole.

    The window multiplies each decaying term ``exp(lambda t)`` by ``exp(-sigma_w t)``: the
    fitted pole is ``lambda - sigma_w``, the damped frequency is unchanged. So the physical
    pole is ``lambda_fit + sigma_w``, that is ``zeta omega_n = zeta_fit omega_fit - sigma_w``
    (to first order ``zeta = zeta_fit - sigma_w / omega_n``). The modal constant
    ``A = 2 j omega_d R`` is unchanged.

    Returns
    -------
    omega_n, zeta : ndarray
        Physical values.
    jacobian : ndarray, shape (n, 2, 2)
        d(omega_n, zeta) / d(omega_fit, zeta_fit) per mode, to carry covariances over.
    """
    if decay_rate == 0.0:
        eye = np.broadcast_to(np.eye(2), (np.size(omega_n), 2, 2)).copy()
        return omega_n, zeta, eye
    sigma = zeta * omega_n - decay_rate
    omega_d2 = omega_n**2 * (1.0 - zeta**2)
    new_omega = np.sqrt(sigma**2 + omega_d2)
    new_zeta = sigma / new_omega
    # derivatives of sigma and omega_d^2 w.r.t. (omega_fit, zeta_fit)
    d_sigma = np.stack([zeta, omega_n], axis=-1)
    d_wd2 = np.stack([2 * omega_n * (1 - zeta**2), -2 * omega_n**2 * zeta], axis=-1)
    d_omega = (sigma[:, None] * d_sigma + 0.5 * d_wd2) / new_omega[:, None]
    d_zeta = (d_sigma - new_zeta[:, None] * d_omega) / new_omega[:, None]
    return new_omega, new_zeta, np.stack([d_omega, d_zeta], axis=1)


def form_factor(omega: NDArray[np.float64], order: int) -> NDArray[np.complex128]:
    """``(j omega)^order``, by real powers (complex ``**`` is slow)."""
    return np.asarray((1j**order) * omega**order, dtype=np.complex128)


def basis(
    omega: NDArray[np.float64],
    omega_n: NDArray[np.float64],
    zeta: NDArray[np.float64],
    order: int,
    *,
    residuals: bool,
) -> NDArray[np.complex128]:
    """Columns of the model, shape (n_freq, 2 n_modes [+ 2]).

    Per mode the columns multiply ``Re A`` and ``Im A``; then ``Re u, Im u, Re l, Im l``.
    With ``A = a + j b``, ``R = (b - j a) / (2 omega_d)`` and the pole pair over the common
    denominator ``d = omega_n^2 - omega^2 + 2 j zeta omega_n omega``, the mode's term is
    ``a / d + b (j omega + zeta omega_n) / (omega_d d)``: one complex reciprocal per mode
    and line.
    """
    inverse = _inverse_denominator(omega, omega_n, zeta)
    omega_d = omega_n * np.sqrt(1.0 - zeta**2)
    n_modes = omega_n.size
    out = np.empty((omega.size, 2 * n_modes + (N_RESIDUAL_COLUMNS if residuals else 0)),
                   dtype=complex)
    modes = out[:, : 2 * n_modes].reshape(omega.size, n_modes, 2)
    modes[:, :, 0] = inverse
    np.multiply(inverse, 1j * (omega[:, None] / omega_d) + zeta * omega_n / omega_d,
                out=modes[:, :, 1])
    if residuals:
        lower = -1.0 / omega**2
        out[:, 2 * n_modes :] = 0.0
        out[:, 2 * n_modes].real = 1.0
        out[:, 2 * n_modes + 1].imag = 1.0
        out[:, 2 * n_modes + 2].real = lower
        out[:, 2 * n_modes + 3].imag = lower
    out *= form_factor(omega, order)[:, None]
    return out


def _inverse_denominator(
    omega: NDArray[np.float64], omega_n: NDArray[np.float64], zeta: NDArray[np.float64]
) -> NDArray[np.complex128]:
    """``1 / (omega_n^2 - omega^2 + 2 j zeta omega_n omega)``, shape (n_freq, n_modes)."""
    real = omega_n**2 - omega[:, None] ** 2
    imag = (2.0 * zeta * omega_n) * omega[:, None]
    magnitude2 = real * real + imag * imag
    out = np.empty(real.shape, dtype=complex)
    out.real = real / magnitude2
    out.imag = -imag / magnitude2
    return out


def stacked_basis_derivatives(
    omega: NDArray[np.float64],
    omega_n: NDArray[np.float64],
    zeta: NDArray[np.float64],
    order: int,
) -> NDArray[np.float64]:
    """d(column) / d(omega_n, zeta), real-stacked like :func:`stack_real`: shape
    (2 n_freq, n_modes, 2 params, 2 columns).

    With ``v = 1 / d`` (:func:`basis`) and ``g = j omega + zeta omega_n``, the columns are
    ``v`` and ``g v / omega_d``; ``dv = -v^2 dd`` with ``dd/d omega_n = 2 omega_n +
    2 j zeta omega`` and ``dd/d zeta = 2 j omega_n omega``.
    """
    values = np.empty((omega.size, omega_n.size, 2, 2), dtype=complex)
    _basis_derivatives_into(omega, omega_n, zeta, order, values)
    return np.concatenate([values.real, values.imag], axis=0)


def _basis_derivatives_into(
    omega: NDArray[np.float64], omega_n: NDArray[np.float64], zeta: NDArray[np.float64],
    order: int, out: NDArray[np.complex128],
) -> None:
    inverse = _inverse_denominator(omega, omega_n, zeta)
    omega_d = omega_n * np.sqrt(1.0 - zeta**2)
    factor = form_factor(omega, order)[:, None]
    scaled = inverse * factor  # v (j omega)^order
    minus_v2 = -inverse * scaled  # -v^2 (j omega)^order
    g_over_wd = 1j * (omega[:, None] / omega_d) + zeta * omega_n / omega_d
    d_omega_n = minus_v2 * (2.0 * omega_n + 2j * zeta * omega[:, None])
    d_zeta = minus_v2 * (2j * omega_n * omega[:, None])
    out[:, :, 0, 0] = d_omega_n
    out[:, :, 1, 0] = d_zeta
    # d(g v / omega_d) = (dg v + g dv) / omega_d - (g v / omega_d) d(omega_d) / omega_d
    col_b = g_over_wd * scaled
    out[:, :, 0, 1] = (zeta / omega_d) * scaled + g_over_wd * d_omega_n - col_b / omega_n
    out[:, :, 1, 1] = ((omega_n / omega_d) * scaled + g_over_wd * d_zeta
                       + col_b * (zeta / (1.0 - zeta**2)))


def stack_real(values: NDArray[np.complex128]) -> NDArray[np.float64]:
    """``[Re; Im]`` along the first axis."""
    return np.concatenate([values.real, values.imag], axis=0)


@dataclass(frozen=True, slots=True)
class LinearSolution:
    """Least-squares linear parameters for fixed poles."""

    theta: NDArray[np.float64]  # (n_columns, n_pairs)
    residual: NDArray[np.float64]  # (2 n_freq, n_pairs), stacked real
    q: NDArray[np.float64]  # orthonormal basis of the scaled columns, (2 n_freq, n_columns)
    r_inv: NDArray[np.float64]  # (n_columns, n_columns): theta = r_inv q^T y


def solve_linear(columns: NDArray[np.complex128], y: NDArray[np.float64]) -> LinearSolution:
    """Linear least squares of the stacked-real ``y`` (2 n_freq, n_pairs) on ``columns``.

    ``A = Q R`` by CholeskyQR2 (Yamamoto et al. 2015): the Cholesky factor ``R1`` of the
    Gram matrix gives ``Q1 = A R1^-1``, and a second pass on ``Q1`` restores orthogonality to
    round-off. That holds while the condition number of the unit-norm columns is below about
    ``1e8``; above ``_CHOLQR_MAX_CONDITION``, or when the Gram matrix is not numerically
    positive definite, Householder QR (LAPACK) is used instead. On these tall, narrow
    matrices CholeskyQR2 is two Gram products and two in-place triangular solves.

    Householder QR alone would do (it costs well under a tenth of a fit), but it moves every
    fit in its last bits, and the platform study is not robust to that yet: its degenerate
    mode pairs turn within their eigenspace and the resonance tables change
    (``bench/README_identify.md``).
    """
    a = _stack_real_fortran(columns)
    factors = _cholesky_qr2(a)
    if factors is None:  # a is untouched
        scale = np.linalg.norm(a, axis=0)
        scale[scale == 0] = 1.0
        q, r = scipy.linalg.qr(a / scale, mode="economic", check_finite=False)
        r_inv = scipy.linalg.solve_triangular(r, np.eye(r.shape[0])) / scale[:, None]
    else:
        q, r_inv = factors
    coef = q.T @ y
    residual = q @ coef
    np.subtract(y, residual, out=residual)
    return LinearSolution(theta=r_inv @ coef, residual=residual, q=q, r_inv=r_inv)


_CHOLQR_MAX_CONDITION = 1e6  # CholeskyQR2 is orthogonal to round-off below ~1e8


def _cholesky_qr2(
    a: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """``Q`` (in the memory of ``a``, which it overwrites) and ``R^-1`` of ``a = Q R``.

    None, with ``a`` untouched, when the unit-norm columns of ``a`` are too ill-conditioned
    for CholeskyQR2.
    """
    gram = a.T @ a
    scale = np.sqrt(np.diag(gram))
    scale[scale == 0] = 1.0
    try:
        r1 = scipy.linalg.cholesky(gram / np.outer(scale, scale), check_finite=False)
    except np.linalg.LinAlgError:
        return None
    if np.linalg.cond(r1) > _CHOLQR_MAX_CONDITION:
        return None
    r1 *= scale[None, :]  # Gram = (R1 D)^T (R1 D): the factor of a itself
    q = _right_solve(a, r1)
    # below the condition limit Q1 is orthonormal to ~1e-4 at worst: Q1^T Q1 is definite
    r2 = scipy.linalg.cholesky(q.T @ q, check_finite=False)
    q = _right_solve(q, r2)
    r_inv = scipy.linalg.solve_triangular(r2 @ r1, np.eye(r1.shape[0]), check_finite=False)
    return q, r_inv


def _right_solve(a: NDArray[np.float64], r: NDArray[np.float64]) -> NDArray[np.float64]:
    """``a R^-1`` for upper-triangular ``R``, in place (``a`` Fortran-ordered).

    The right-side solve on column-major storage: measured 3x faster here than the
    left-side solve on the transposed, row-major array.
    """
    return np.asarray(scipy.linalg.blas.dtrsm(1.0, r, a, side=1, overwrite_b=1))


def _stack_real_fortran(values: NDArray[np.complex128]) -> NDArray[np.float64]:
    """:func:`stack_real` of a 2-D array, in column-major order."""
    n = values.shape[0]
    out = np.empty((2 * n, values.shape[1]), order="F")
    out[:n] = values.real
    out[n:] = values.imag
    return out


@dataclass(frozen=True, slots=True)
class ModalLSQ:
    """Result of a variable-projection fit of poles and linear parameters."""

    omega_n: NDArray[np.float64]  # (n_modes,) [rad/s]
    zeta: NDArray[np.float64]  # (n_modes,)
    theta: NDArray[np.float64]  # (n_columns, n_pairs) linear parameters
    residual: NDArray[np.float64]  # (2 n_freq, n_pairs)
    cov_nonlinear: NDArray[np.float64]  # (2 n_modes, 2 n_modes), order (omega_1, zeta_1, ...)
    cov_pairs: NDArray[np.float64]  # (n_pairs, n_modes, 8, 8), see :func:`fit_modal`
    n_iterations: int


@dataclass(frozen=True, slots=True)
class _Derivatives:
    """Pieces of the Kaufman Jacobian ``J[:, q, k] = -(I - Q Q^T) dB_k theta_q``.

    The model derivative for parameter ``k = (r, p)`` (mode ``r``, ``p`` = omega or zeta) and
    pair ``q`` is ``dB[:, r, p, :] @ theta[r, :, q]``: only the two columns of mode ``r``
    move. Normal matrix, gradient and sandwich are formed from ``dB`` (2 n_freq x 4 n_modes)
    and ``theta``, never from the (2 n_freq x n_pairs x 2 n_modes) Jacobian itself.
    """

    d_basis: NDArray[np.float64]  # (2f, r, p, c) stacked real
    q_d_basis: NDArray[np.float64]  # Q^T dB, (C, r, p, c)
    theta_modes: NDArray[np.float64]  # (r, c, pairs)
    q_d_model: NDArray[np.float64]  # Q^T dM, (C, pairs, r, p)


def _derivatives(
    omega: NDArray[np.float64], omega_n: NDArray[np.float64], zeta: NDArray[np.float64],
    order: int, sol: LinearSolution,
) -> _Derivatives:
    n_modes = omega_n.size
    d_basis = stacked_basis_derivatives(omega, omega_n, zeta, order)
    q_d_basis = (sol.q.T @ d_basis.reshape(d_basis.shape[0], -1)).reshape(-1, n_modes, 2, 2)
    theta_modes = sol.theta[: 2 * n_modes].reshape(n_modes, 2, -1)
    q_d_model = np.einsum("Crpc,rcq->Cqrp", q_d_basis, theta_modes)
    return _Derivatives(d_basis, q_d_basis, theta_modes, q_d_model)


def _normal_equations(
    der: _Derivatives, sol: LinearSolution
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``J^T J`` and ``J^T r`` (parameters ordered (r, p)), with ``J^T r = -dM^T r``."""
    n_modes = der.theta_modes.shape[0]
    flat = der.d_basis.reshape(der.d_basis.shape[0], -1)
    gram = (flat.T @ flat).reshape(n_modes, 2, 2, n_modes, 2, 2)  # (r p c, s e d)
    theta_pair = np.einsum("rcq,sdq->rcsd", der.theta_modes, der.theta_modes)
    normal = np.einsum("rpcsed,rcsd->rpse", gram, theta_pair).reshape(2 * n_modes, -1)
    projected = der.q_d_model.reshape(-1, 2 * n_modes)
    normal -= projected.T @ projected
    d_res = (flat.T @ sol.residual).reshape(n_modes, 2, 2, -1)  # (r, p, c, q)
    gradient = -np.einsum("rpcq,rcq->rp", d_res, der.theta_modes).ravel()
    return normal, gradient


def fit_modal(
    omega: NDArray[np.float64],
    values: NDArray[np.complex128],
    omega_n0: NDArray[np.float64],
    zeta0: NDArray[np.float64],
    order: int,
    *,
    residuals: bool,
    omega_bounds: tuple[float, float],
    band: tuple[float, float],
    zeta_max: float = 0.95,
    max_iterations: int = 100,
) -> ModalLSQ:
    """Refine poles and fit residues of all pairs by variable projection.

    Levenberg-Marquardt on the projected residual with the Kaufman Jacobian. It stops when
    the step is small against the poles' own uncertainty: ``step^T J^T J step < 1e-4 s^2``
    (``s^2`` the residual variance), i.e. below a hundredth of a standard deviation, or at
    round-off (relative step below 1e-11, exact data). The test is made on the step just
    accepted and, before any trial, on the Gauss-Newton step from the current poles: when
    that one is already negligible the poles stay, and their derivatives are reused for the
    covariances (one linear solve and one Jacobian fewer).

    Parameters
    ----------
    omega : ndarray, shape (n_freq,)
        Angular frequencies of the lines used [rad/s], > 0.
    values : ndarray of complex, shape (n_freq, n_pairs)
        Measured FRFs in their measured form.
    omega_n0, zeta0 : ndarray, shape (n_modes,)
        Starting poles.
    order : int
        Derivative order of the measured form (0 receptance ... 2 accelerance).
    residuals : bool
        Fit the complex upper and lower residual terms.
    omega_bounds : (float, float)
        Every omega_n must stay inside [rad/s].
    band : (float, float)
        Band [Hz], for messages.
    zeta_max : float
        Every zeta must stay below.
    max_iterations : int
        Most Levenberg-Marquardt iterations.

    Returns
    -------
    ModalLSQ
        ``cov_pairs[p, r]`` is the covariance of ``(omega_r, zeta_r, Re A_r, Im A_r, Re u,
        Im u, Re l, Im l)`` of mode ``r`` and pair ``p`` (zero rows for u, l when the
        residual terms are not fitted).

    Raises
    ------
    FitError
        When the iteration does not converge or a pole reaches a bound.
    """
    y = stack_real(values)
    n_modes = omega_n0.size
    n_params = 2 * n_modes
    scale = np.empty(n_params)
    scale[0::2], scale[1::2] = omega_n0, zeta0
    lower = np.empty(n_params)
    upper = np.empty(n_params)
    lower[0::2], upper[0::2] = omega_bounds
    lower[1::2], upper[1::2] = 0.0, zeta_max

    def solve(x: NDArray[np.float64]) -> LinearSolution:
        return solve_linear(basis(omega, x[0::2], x[1::2], order, residuals=residuals), y)

    def small(step: NDArray[np.floating[Any]], cost: float) -> bool:
        # below 1 % of a standard deviation, or at round-off (exact data)
        return bool(step @ normal @ step < 1e-4 * cost / dof or np.max(np.abs(step)) < 1e-11)

    x = scale.copy()
    sol = solve(x)
    cost = float(np.sum(sol.residual**2))
    dof = max(y.size - n_params - sol.theta.size, 1)
    damping = 1e-4
    converged = False
    iterations = 0
    here: tuple[_Derivatives, NDArray[np.float64]] | None = None  # at x, once converged
    while iterations < max_iterations and not converged:
        iterations += 1
        der = _derivatives(omega, x[0::2], x[1::2], order, sol)
        normal_si, gradient = _normal_equations(der, sol)
        normal = normal_si * np.outer(scale, scale)  # in units of the start values
        gradient = gradient * scale
        if small(np.linalg.lstsq(normal, -gradient, rcond=None)[0], cost):
            # already at the minimum: the Gauss-Newton step is below 1 % of a standard
            # deviation, so x stays and its derivatives serve the covariances
            converged, here = True, (der, normal_si)
            break
        accepted = False
        while damping <= 1e12:
            lhs = normal + damping * np.diag(np.diag(normal))
            try:
                step = np.linalg.solve(lhs, -gradient)
            except np.linalg.LinAlgError:
                step = np.linalg.lstsq(lhs, -gradient, rcond=None)[0]
            trial = x + step * scale
            if np.all(trial > lower) and np.all(trial < upper):
                trial_sol = solve(trial)
                trial_cost = float(np.sum(trial_sol.residual**2))
                if trial_cost <= cost:
                    accepted = True
                    break
            damping *= 10.0
        if not accepted:
            # no step lowers the cost, yet the Gauss-Newton step was not negligible (tested
            # above, at the same poles): not converged
            break
        converged = small(step, trial_cost)
        x, sol, cost = trial, trial_sol, trial_cost
        damping = max(damping / 10.0, 1e-12)
    margin = np.minimum(x - lower, upper - x) / np.maximum(np.abs(scale), 1e-12)
    if not converged or np.any(margin < 1e-6) or not np.all(np.isfinite(x)):
        poles = ", ".join(
            f"{w / (2 * np.pi):.6g} Hz / zeta {z:.3g}"
            for w, z in zip(x[0::2], x[1::2], strict=True)
        )
        raise FitError(
            f"modal fit in band [{band[0]:g}, {band[1]:g}] Hz did not converge "
            f"({iterations} iterations; poles at {poles})",
            band=band,
        )
    omega_n, zeta = x[0::2], x[1::2]
    cov_nl, cov_pairs = _covariances(omega, omega_n, zeta, order, sol, residuals, here)
    return ModalLSQ(
        omega_n=omega_n, zeta=zeta, theta=sol.theta, residual=sol.residual,
        cov_nonlinear=cov_nl, cov_pairs=cov_pairs, n_iterations=iterations,
    )


def _covariances(
    omega: NDArray[np.float64],
    omega_n: NDArray[np.float64],
    zeta: NDArray[np.float64],
    order: int,
    sol: LinearSolution,
    residuals: bool,
    known: tuple[_Derivatives, NDArray[np.float64]] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Covariances of the poles and, per pair and mode, of the full parameter set.

    ``known``: the derivatives and ``J^T J`` at these poles when already computed.

    Poles: the sandwich ``(J^T J)^-1 J^T diag(r^2) J (J^T J)^-1`` times ``n / (n - p)`` over
    every line and pair, with ``J`` the projected (Kaufman) Jacobian. Linear parameters of
    pair ``q``: ``theta_q = K y_q`` with ``K = (B^T B)^-1 B^T`` moves with the noise and with
    the poles, ``dtheta_q = K e_q + G_q dx`` (``G_q = -K dM_q``). For a single pair the noise
    term is the same sandwich; for several pairs it is ``s_q^2 (B^T B)^-1`` with the pair's
    residual variance ``s_q^2`` (then ``K e_q`` and ``dx`` are uncorrelated, the columns of
    ``J`` being orthogonal to ``B``), which avoids a pass over every line per pair.
    """
    n_rows, n_pairs = sol.residual.shape
    n_modes = omega_n.size
    n_cols = sol.theta.shape[0]
    n_params = 2 * n_modes
    if known is None:
        der = _derivatives(omega, omega_n, zeta, order, sol)
        normal, _ = _normal_equations(der, sol)
    else:
        der, normal = known
    n_obs = sol.residual.size
    dof_factor = n_obs / max(n_obs - n_params - n_cols * n_pairs, 1)
    # projected basis derivatives (I - Q Q^T) dB, (2f, r, p, c), formed in one fresh array
    p_d_basis = sol.q @ der.q_d_basis.reshape(n_cols, -1)
    np.subtract(der.d_basis.reshape(n_rows, -1), p_d_basis, out=p_d_basis)
    p_d_basis = p_d_basis.reshape(der.d_basis.shape)
    # meat = sum_{f,q} J[f,q,k] J[f,q,l] r[f,q]^2 with J[f,q,(r,p)] = Pd[f,r,p,:] theta[r,:,q]
    if n_pairs == 1:
        k_mat = sol.r_inv @ sol.q.T  # (C, 2f)
        weighted = k_mat * (sol.residual[:, 0] ** 2 * dof_factor)
        own = (weighted @ k_mat.T)[None]
        meat, k_e_j = _sandwich_meat(p_d_basis, der.theta_modes, sol.residual, weighted)
    else:
        meat, _ = _sandwich_meat(p_d_basis, der.theta_modes, sol.residual, None)
    bread = np.linalg.pinv(normal)
    cov_nl = bread @ meat @ bread * dof_factor
    gain = -np.matmul(sol.r_inv[None], der.q_d_model.reshape(n_cols, n_pairs, -1)
                      .transpose(1, 0, 2))  # d theta_q / dx, (pairs, C, k)
    if n_pairs == 1:
        cross = (k_e_j @ bread)[None]  # cov(K e, dx)
    else:
        variance = (np.einsum("fq,fq->q", sol.residual, sol.residual)
                    / max(n_rows - n_cols - n_params / n_pairs, 1))
        own = variance[:, None, None] * (sol.r_inv @ sol.r_inv.T)[None]
        cross = np.zeros((n_pairs, n_cols, n_params))
    c_tx = gain @ cov_nl + cross
    c_tt = (gain @ cov_nl @ gain.transpose(0, 2, 1) + gain @ cross.transpose(0, 2, 1)
            + cross @ gain.transpose(0, 2, 1) + own)
    size = 4 + N_RESIDUAL_COLUMNS
    cov_pairs = np.zeros((n_pairs, n_modes, size, size))
    for r in range(n_modes):
        lin = [2 * r, 2 * r + 1] + (
            list(range(n_cols - N_RESIDUAL_COLUMNS, n_cols)) if residuals else []
        )
        nl = [2 * r, 2 * r + 1]
        n_l = len(lin)
        block = c_tx[:, lin][:, :, nl]
        cov_pairs[:, r, :2, :2] = cov_nl[np.ix_(nl, nl)]
        cov_pairs[:, r, 2 : 2 + n_l, :2] = block
        cov_pairs[:, r, :2, 2 : 2 + n_l] = block.transpose(0, 2, 1)
        cov_pairs[:, r, 2 : 2 + n_l, 2 : 2 + n_l] = c_tt[:, lin][:, :, lin]
    return cov_nl, cov_pairs


_JACOBIAN_BLOCK = 1 << 16  # Jacobian entries formed at once by _sandwich_meat (512 kB)


def _sandwich_meat(
    p_d_basis: NDArray[np.float64],
    theta: NDArray[np.float64],
    residual: NDArray[np.float64],
    weighted: NDArray[np.float64] | None,
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """``J^T diag(r^2) J`` and, on request, ``W J``, forming ``J`` a block of lines at a time.

    ``J[(f, q), (r, p)] = sum_c Pd[f, r, p, c] theta[r, c, q]`` is the projected Jacobian
    (lines f, pairs q, parameters (mode r, omega / zeta p)). Each block of ``J^T`` is built
    by one small matrix product per mode, scaled by ``|r|`` and enters a symmetric BLAS
    product; blocks of ``_JACOBIAN_BLOCK`` entries stay in cache and bound the memory,
    whatever the number of lines and pairs.

    Parameters
    ----------
    p_d_basis : ndarray, shape (n_rows, n_modes, 2, 2)
        Projected basis derivatives ``(I - Q Q^T) dB`` (rows: stacked real lines).
    theta : ndarray, shape (n_modes, 2, n_pairs)
        Modal-constant parameters of each mode and pair.
    residual : ndarray, shape (n_rows, n_pairs)
        Residuals ``r``.
    weighted : ndarray, shape (n_c, n_rows), optional
        ``W`` of the product ``W J`` (one pair only).

    Returns
    -------
    meat : ndarray, shape (2 n_modes, 2 n_modes)
    w_j : ndarray, shape (n_c, 2 n_modes), or None
    """
    n_rows, n_modes = p_d_basis.shape[:2]
    n_pairs = theta.shape[2]
    n_params = 2 * n_modes
    meat = np.zeros((n_params, n_params))
    w_j = None if weighted is None else np.zeros((weighted.shape[0], n_params))
    step = max(_JACOBIAN_BLOCK // (n_pairs * n_params), 1)
    jac = np.empty((n_modes, 2, step, n_pairs))  # parameter-major: J^T, (r, p, f, q)
    for start in range(0, n_rows, step):
        rows = slice(start, min(start + step, n_rows))
        n = rows.stop - rows.start
        block = jac[:, :, :n]
        for r in range(n_modes):
            np.matmul(p_d_basis[rows, r].transpose(1, 0, 2), theta[r], out=block[r])
        jac_t = block.reshape(n_params, n * n_pairs)
        if w_j is not None and weighted is not None:
            w_j += weighted[:, rows] @ jac_t.T
        jac_t *= np.abs(residual[rows]).reshape(1, -1)
        meat += jac_t @ jac_t.T
    return meat, w_j


def noise_std(values: NDArray[np.complex128], *, window: int = 15) -> NDArray[np.float64]:
    """Local noise level ``sqrt(E|e|^2)`` of an FRF along its last axis, from second differences.

    For white noise the second difference ``e[k-1] - 2 e[k] + e[k+1]`` has ``E|.|^2 = 6
    sigma^2``, while a smooth FRF sampled finely (many lines per half-power bandwidth)
    contributes little. A running median over ``window`` lines (``|d|^2`` is exponential for
    complex Gaussian noise, median ``6 sigma^2 ln 2``) makes the estimate robust to peaks.
    """
    d2 = np.abs(values[..., :-2] - 2 * values[..., 1:-1] + values[..., 2:]) ** 2
    d2 = np.concatenate([d2[..., :1], d2, d2[..., -1:]], axis=-1)
    half = window // 2
    padded = np.pad(d2, [(0, 0)] * (d2.ndim - 1) + [(half, half)], mode="edge")
    windows = np.lib.stride_tricks.sliding_window_view(padded, window, axis=-1)
    return np.asarray(np.sqrt(np.median(windows, axis=-1) / (6.0 * np.log(2.0))), dtype=float)
