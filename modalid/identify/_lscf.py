"""Least-squares complex frequency-domain estimator (LSCF) and its poly-reference form (pLSCF).

Private numerics of :mod:`modalid.identify.mdof`; the functions trust their inputs.

Model (right matrix-fraction, z-domain, real coefficients; Peeters et al. 2004, "The PolyMAX
frequency-domain method")::

    H_o(omega) = N_o(z) D(z)^-1,   z = exp(j omega dt),   dt = 1 / (2 f_top)

with ``N_o(z) = sum_r z^r beta_{o,r}`` (1 x m) per output and the common matrix denominator
``D(z) = sum_r z^r alpha_r`` (m x m), ``alpha_n = I`` (the constraint that fixes the scale).
The equation error ``N_o(z) - H_o(omega) D(z)`` is minimised in least squares over real
coefficients. Eliminating the numerators gives the reduced normal equations

    M = sum_o (T_o - S_o^T R^-1 S_o),   M alpha = 0,

with Toeplitz-structured ``R``, ``S_o``, ``T_o`` built from sums ``sum_k z_k^d f_k`` over the
lines ``k`` of the band. LSCF (a scalar common denominator) is the case ``m = 1`` with every
output / input pair treated as an output.

Speed: every matrix of order ``n`` is the leading block of the matrix of the highest order
``N``. With the Cholesky factor ``R = L L^T`` of the highest order, ``W_o = L^-1 S_o`` has the
same property row by row (forward substitution), so ``sum_o S_o^T R^-1 S_o`` of order ``n`` is
the leading block of the running sum over the first ``n + 1`` rows of ``W_o``. One triangular
solve and one pass of rank-``n_out`` updates give the reduced normal matrices of all orders,
instead of one ``O(n_out n^3)`` product per order.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from modalid.errors import FitError


def poles_per_order(
    freq: NDArray[np.float64],
    values: NDArray[np.complex128],
    orders: tuple[int, ...],
) -> tuple[float, list[tuple[NDArray[np.complex128], NDArray[np.complex128] | None]]]:
    """Poles of the (p)LSCF model for each model order.

    Parameters
    ----------
    freq : ndarray, shape (n_freq,)
        Lines of the band [Hz], increasing, > 0.
    values : ndarray of complex, shape (n_out, m, n_freq)
        FRFs on those lines; ``m = 1`` gives LSCF, ``m > 1`` pLSCF with ``m`` references.
    orders : tuple of int
        Model orders (degree of the denominator polynomial), increasing, >= 1.

    Returns
    -------
    dt : float
        Sampling interval of the z-domain model [s].
    poles : list of (poles, participation)
        Per order, the continuous-time poles [rad/s] with positive imaginary part, and for
        ``m > 1`` their participation vectors, shape (n_poles, m), unit norm (else None).
    """
    dt = 1.0 / (2.0 * freq[-1])
    previous: NDArray[np.complex128] | None = None
    results: list[tuple[NDArray[np.complex128], NDArray[np.complex128] | None]] = []
    for coefficients in denominators(freq, values, orders):
        z_roots = _roots(coefficients, previous)
        previous = z_roots
        results.append(_poles_and_vectors(coefficients, z_roots, dt))
    return dt, results


def denominators(
    freq: NDArray[np.float64],
    values: NDArray[np.complex128],
    orders: tuple[int, ...],
) -> Iterator[NDArray[np.float64]]:
    """Denominator coefficients ``alpha_r`` (n + 1, m, m), ``alpha_n = I``, order by order.

    Parameters are those of :func:`poles_per_order`; one array is yielded per order.
    """
    n_out, m, _ = values.shape
    n_max = orders[-1]
    # each output weighted by the inverse of its RMS, so that no output dominates
    rms = np.sqrt(np.mean(np.abs(values) ** 2, axis=(1, 2)))
    rms[rms == 0] = 1.0  # an all-zero output adds nothing either way
    h = values / rms[:, None, None]
    cross = np.einsum("oik,ojk->ijk", h.conj(), h).reshape(m * m, -1)
    functions = np.concatenate(
        [np.ones((1, freq.size)), h.reshape(n_out * m, -1), cross], axis=0
    )
    sums = _power_sums(freq, functions, n_max).real  # (n_functions, 2 n_max + 1)

    size = n_max + 1
    lag_index = np.arange(size)[None, :] - np.arange(size)[:, None] + n_max  # (r, s) -> s - r
    r_mat = sums[0][lag_index]
    s_all = -sums[1 : 1 + n_out * m][:, lag_index]  # (n_out m, r, s)
    s_all = s_all.reshape(n_out, m, size, size).transpose(0, 2, 3, 1).reshape(n_out, size, -1)
    t_all = sums[1 + n_out * m :][:, lag_index]  # (m m, r, s)
    t_mat = t_all.reshape(m, m, size, size).transpose(2, 0, 3, 1).reshape(size * m, size * m)

    chol = _cholesky(r_mat, n_max, freq)
    w_all = scipy.linalg.solve_triangular(
        chol, s_all.transpose(1, 0, 2).reshape(size, -1), lower=True
    ).reshape(size, n_out, size * m)

    wanted = set(orders)
    gram = np.zeros((size * m, size * m))
    for row in range(size):
        gram += w_all[row].T @ w_all[row]
        if row not in wanted:
            continue
        k = (row + 1) * m
        yield _denominator(t_mat[:k, :k] - gram[:k, :k], row, m)


def _cholesky(r_mat: NDArray[np.float64], n_max: int, freq: NDArray[np.float64]
              ) -> NDArray[np.float64]:
    """Cholesky factor of the numerator Gram matrix ``R``, with a ridge when it is singular.

    On a band that covers only part of ``[0, f_top]`` the powers ``z^r`` are nearly
    dependent and ``R`` loses rank at high orders. A ridge ``delta * mean(diag R) * I``
    (``delta`` from 1e-13 up) regularises the numerator coefficients only, whose
    near-null directions barely change the fitted FRF; the denominator, and so the poles,
    are unaffected to first order.
    """
    try:
        return np.asarray(scipy.linalg.cholesky(r_mat, lower=True), dtype=float)
    except np.linalg.LinAlgError:
        pass
    level = float(np.mean(np.diag(r_mat)))
    for delta in (1e-13, 1e-11, 1e-9, 1e-7):
        try:
            factor = scipy.linalg.cholesky(r_mat + delta * level * np.eye(r_mat.shape[0]),
                                           lower=True)
            return np.asarray(factor, dtype=float)
        except np.linalg.LinAlgError:
            continue
    raise FitError(
        f"model order {n_max} is too high for the {freq.size} lines of the band "
        f"[{freq[0]:g}, {freq[-1]:g}] Hz (singular normal equations)",
        band=(float(freq[0]), float(freq[-1])),
    )


def _power_sums(
    freq: NDArray[np.float64], functions: NDArray[np.complex128], n_max: int
) -> NDArray[np.complex128]:
    """``sum_k z_k^d f_k`` for lags ``d = -n_max .. n_max``, ``z_k = exp(j pi f_k / f_top)``.

    On a uniform axis whose lines are whole multiples of the spacing, up to the top line, the
    sums are a DFT of length ``2 f_top / df`` (one FFT per function); otherwise they are formed
    directly.
    """
    df = freq[1] - freq[0]
    top = freq[-1] / df
    first = freq[0] / df
    uniform = (
        np.allclose(np.diff(freq), df, rtol=1e-9, atol=0.0)
        and abs(top - round(top)) < 1e-6
        and abs(first - round(first)) < 1e-6
        and 2 * round(top) > 2 * n_max
    )
    if not uniform:
        lags = np.arange(-n_max, n_max + 1)
        z_pow = np.exp(1j * np.pi * np.outer(freq / freq[-1], lags))
        return np.asarray(functions @ z_pow, dtype=complex)
    length = 2 * round(top)
    padded = np.zeros((functions.shape[0], length), dtype=complex)
    start = round(first)
    padded[:, start : start + freq.size] = functions
    # sum_k f_k exp(+2 pi j k d / length) = length * ifft(f)[d], scaled on the lags kept
    lags = np.arange(-n_max, n_max + 1) % length
    return np.asarray(np.fft.ifft(padded, axis=1)[:, lags] * length, dtype=complex)


def _denominator(reduced: NDArray[np.float64], n: int, m: int) -> NDArray[np.float64]:
    """Coefficients ``alpha_r`` (n + 1, m, m) of D(z), ``alpha_n = I``, from ``M alpha = 0``."""
    nm = n * m
    try:
        alpha = np.linalg.solve(reduced[:nm, :nm], -reduced[:nm, nm:])
    except np.linalg.LinAlgError:
        alpha = np.linalg.lstsq(reduced[:nm, :nm], -reduced[:nm, nm:], rcond=None)[0]
    return np.concatenate([alpha.reshape(n, m, m), np.eye(m)[None]], axis=0)


def _powers(u: NDArray[np.complex128], count: int) -> NDArray[np.complex128]:
    """``u[:, None] ** arange(count)`` by a running product."""
    powers = np.empty((u.size, count), dtype=complex)
    powers[:, 0] = 1.0
    powers[:, 1:] = u[:, None]
    np.cumprod(powers, axis=1, out=powers)
    return powers


class _LogDerivative:
    """``z -> d/dz log det D(z)`` for one order; outside the unit circle through the
    reversed polynomial.

    With ``u = 1/z`` and ``D~(u) = u^n D(1/u)`` (coefficients reversed),
    ``d/dz log det D = n m / z - u^2 tr(D~^-1 D~')``, which keeps every power ``|u|^k <= 1``.
    The coefficients of ``D``, ``D'``, ``D~`` and ``D~'`` are stacked once, so that each
    evaluation is one matrix product with the powers of ``u``.
    """

    def __init__(self, coefficients: NDArray[np.float64]) -> None:
        n_plus, m, _ = coefficients.shape
        flat = coefficients.reshape(n_plus, -1)
        reverse = flat[::-1]
        rank = np.arange(1, n_plus)[:, None]
        stack = np.zeros((n_plus, 4, m * m))
        stack[:, 0] = flat
        stack[:-1, 1] = rank * flat[1:]  # D': the last power does not enter
        stack[:, 2] = reverse
        stack[:-1, 3] = rank * reverse[1:]
        self.stack = stack.reshape(n_plus, -1)
        self.n, self.m = n_plus - 1, m

    def __call__(self, z: NDArray[np.complex128]) -> NDArray[np.complex128]:
        n, m = self.n, self.m
        outside = np.abs(z) > 1.0
        u = np.where(outside, 1.0 / z, z)
        terms = (_powers(u, n + 1) @ self.stack).reshape(-1, 2, 2, m, m)  # (D, D'), (D~, D~')
        value, slope = np.where(outside[:, None, None, None], terms[:, 1], terms[:, 0]).transpose(
            1, 0, 2, 3
        )
        if m == 1:
            trace = slope[:, 0, 0] / value[:, 0, 0]
        elif m == 2:
            adj = (value[:, 1, 1] * slope[:, 0, 0] - value[:, 0, 1] * slope[:, 1, 0]
                   - value[:, 1, 0] * slope[:, 0, 1] + value[:, 0, 0] * slope[:, 1, 1])
            trace = adj / (value[:, 0, 0] * value[:, 1, 1] - value[:, 0, 1] * value[:, 1, 0])
        else:
            trace = np.trace(np.linalg.solve(value, slope), axis1=1, axis2=2)
        return np.where(outside, n * m * u - u * u * trace, trace)


_ABERTH_MIN_ROOTS = 56  # below, LAPACK's companion eigenvalues are faster (measured)


def _roots(
    coefficients: NDArray[np.float64], previous: NDArray[np.complex128] | None,
    *, tol: float = 1e-6, max_iterations: int = 60,
) -> NDArray[np.complex128]:
    """Roots of ``det D(z)`` by Aberth-Ehrlich iteration, warm-started from the previous order.

    The roots of consecutive orders are close, so the simultaneous Newton iteration of
    Aberth converges in a few ``O(n^2)`` sweeps instead of an ``O(n^3)`` companion
    eigenvalue problem. Convergence is cubic, so a root stops once its correction is below
    ``tol`` (relative): the error left is of order ``tol^3``. When the iteration does not
    converge (a NaN, or ``max_iterations``), the roots come from the block companion matrix.
    Below ``_ABERTH_MIN_ROOTS`` roots the companion matrix is used directly: its
    ``O(n^3)`` LAPACK call is then cheaper than the Python-level sweeps.
    """
    n_plus, m, _ = coefficients.shape
    count = (n_plus - 1) * m
    if count < _ABERTH_MIN_ROOTS:
        return _companion_roots(coefficients)
    fresh = count if previous is None else count - previous.size
    k = np.arange(fresh)
    # distinct, not conjugate-symmetric starting points near the unit circle
    start = (0.9 + 0.05 * k / max(fresh, 1)) * np.exp(
        1j * (2 * np.pi * (k + 0.5) / max(fresh, 1) + 0.1234)
    )
    z = start if previous is None else np.concatenate([previous, start])
    active = np.ones(count, dtype=bool)
    log_derivative = _LogDerivative(coefficients)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for _ in range(max_iterations):
            index = np.nonzero(active)[0]
            if index.size == 0:
                return np.asarray(z, dtype=complex)
            current = z[index]
            newton = 1.0 / log_derivative(current)
            inverse = np.subtract.outer(current, z)
            inverse[np.arange(index.size), index] = np.inf
            np.reciprocal(inverse, out=inverse)
            correction = newton / (1.0 - newton * inverse.sum(axis=1))
            if not np.all(np.isfinite(correction)):
                break
            z[index] = current - correction
            active[index] = np.abs(correction) > tol * np.maximum(np.abs(current), 1e-3)
    return _companion_roots(coefficients)


def _companion_roots(coefficients: NDArray[np.float64]) -> NDArray[np.complex128]:
    n_plus, m, _ = coefficients.shape
    nm = (n_plus - 1) * m
    companion = np.zeros((nm, nm))
    companion[:-m, m:] = np.eye(nm - m)
    companion[-m:, :] = -coefficients[:-1].transpose(1, 0, 2).reshape(m, nm)
    return np.asarray(np.linalg.eigvals(companion), dtype=complex)


def _poles_and_vectors(
    coefficients: NDArray[np.float64], z_roots: NDArray[np.complex128], dt: float
) -> tuple[NDArray[np.complex128], NDArray[np.complex128] | None]:
    """Continuous-time poles ``ln(z) / dt`` with Im > 0 and, for m > 1, participation vectors.

    A pole's participation vector is the left null vector ``w`` of ``D(z_p)``
    (``w^T D(z_p) = 0``): near the pole ``D^-1 ~ l w^T / (z - z_p)``, so the FRF's residue
    is ``N(z_p) l w^T``, a mode shape times ``w^T`` over the inputs.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        poles = np.asarray(np.log(z_roots) / dt, dtype=complex)
    keep = np.isfinite(poles) & (poles.imag > 0)
    poles = poles[keep]
    n_plus, m, _ = coefficients.shape
    if m == 1:
        return poles, None
    powers = _powers(z_roots[keep], n_plus)
    d_val = (powers @ coefficients.reshape(n_plus, -1)).reshape(-1, m, m)
    u, _, _ = np.linalg.svd(d_val)
    participation = np.asarray(u[:, :, -1].conj(), dtype=complex)
    return poles, participation
