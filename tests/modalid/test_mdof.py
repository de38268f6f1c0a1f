"""MDOF identification (LSCF / pLSCF, stabilization, LSFD, MAC) against synthetic truth."""

from dataclasses import replace

import numpy as np
import pytest

from modalid.errors import ChannelError, FitError
from modalid.frf import FRF, FRFQuantity
from modalid.identify import (
    ModalFit,
    StabilizationChart,
    estimate_poles,
    fit_lsfd,
    fit_mdof,
    mac,
    select_poles,
)
from modalid.synth import ModalModel

# six modes, two of them 3 % apart (1540 and 1586.2 Hz)
F_N = np.array([410.0, 980.0, 1540.0, 1586.2, 2630.0, 3470.0])
ZETA = np.array([0.020, 0.015, 0.012, 0.018, 0.025, 0.020])
POSITIONS = (np.arange(6) + 0.5) / 6
SHAPES = np.sin(np.outer(POSITIONS, np.arange(1, 7)) * np.pi)  # (dof, mode): beam modes
INPUTS = [0, 3]  # two shakers at outputs 1 and 4, on no node of any mode
FREQ = np.arange(0.0, 4000.0 + 0.5, 1.0)
BAND = (100.0, 4000.0)


@pytest.fixture(scope="module")
def model() -> ModalModel:
    """Six accelerometers, two force inputs: A_r = phi_r(out) phi_r(in) [1/kg]."""
    constants = np.einsum("or,ir->roi", SHAPES, SHAPES[INPUTS])
    return ModalModel(F_N, ZETA, constants)


@pytest.fixture(scope="module")
def exact(model: ModalModel) -> FRF:
    return model.frf(FREQ, quantity="accelerance")


def with_noise(frf: FRF, seed: int, snr_db: float = 40.0) -> FRF:
    """Complex Gaussian noise at ``snr_db`` below each FRF's RMS over the axis."""
    rng = np.random.default_rng(seed)
    rms = np.sqrt(np.mean(np.abs(frf.values) ** 2, axis=-1, keepdims=True))
    sigma = rms * 10 ** (-snr_db / 20)
    noise = sigma * (rng.standard_normal(frf.values.shape)
                     + 1j * rng.standard_normal(frf.values.shape)) / np.sqrt(2)
    return replace(frf, values=frf.values + noise)


# -- accuracy on six separated noisy modes --------------------------------------------------------
# A band fit stands in for the one-mode fits, so it must meet their budget (f_n 0.1 %, zeta 3 %,
# set by K_St = K_dyn / (2 zeta), test_sdof.py); the bounds here, 0.02 % and 1 %, are about ten
# times the errors observed on these six separated modes, so a regression shows well inside it.


@pytest.mark.parametrize("method", ["plscf", "lscf"])
def test_finds_every_mode_with_no_frequencies_given(exact: FRF, method: str) -> None:
    z_scores = []
    for seed in range(3):
        fit = fit_mdof(with_noise(exact, seed), BAND, method=method)
        assert fit.n_modes == 6
        # within 0.02 % in f_n and 1 % in zeta (see above; observed: 0.002 % and 0.09 %)
        assert np.all(np.abs(fit.f_n / F_N - 1) < 2e-4)
        assert np.all(np.abs(fit.zeta / ZETA - 1) < 0.01)
        z_scores.append((fit.f_n - F_N) / fit.f_n_std)
        z_scores.append((fit.zeta - ZETA) / fit.zeta_std)
    # the refined poles' sandwich standard deviations cover the errors (36 z-scores)
    z = np.array(z_scores)
    assert np.all(np.abs(z) < 4.0)
    assert 0.4 < np.sqrt(np.mean(z**2)) < 1.8


def test_mode_shapes_match_by_mac(exact: FRF) -> None:
    fit = fit_mdof(with_noise(exact, 5), BAND)
    matrix = mac(fit.shapes, SHAPES)
    # sine shapes on six points are orthogonal: identified shapes must pick out their own
    assert np.all(np.diag(matrix) > 0.999)
    assert np.all(matrix[~np.eye(6, dtype=bool)] < 0.05)
    # participation: mode r is driven by phi_r at the two inputs (up to one scale factor)
    expected = SHAPES[INPUTS]  # (inputs, modes)
    assert np.all(np.diag(mac(fit.participation, expected)) > 0.999)


def test_noise_free_fit_is_exact(model: ModalModel, exact: FRF) -> None:
    fit = fit_mdof(exact, BAND)
    assert fit.n_modes == 6
    # variable projection on exact data converges to round-off
    assert np.allclose(fit.f_n, F_N, rtol=1e-9, atol=0)
    assert np.allclose(fit.zeta, ZETA, rtol=1e-7, atol=0)
    assert np.allclose(fit.modal_constants, model.modal_constants, rtol=0, atol=1e-7)
    assert fit.synthesis_error < 1e-8
    assert np.all(np.abs(fit.upper_residual) < 1e-12)
    assert np.all(np.abs(fit.lower_residual) < 1e-3)


def test_lsfd_for_given_poles(model: ModalModel, exact: FRF) -> None:
    fit = fit_lsfd(exact, BAND, F_N, ZETA)
    # the exact poles make LSFD a linear problem with an exact solution
    assert np.allclose(fit.modal_constants.real, model.modal_constants, rtol=0, atol=1e-8)
    assert np.all(np.isnan(fit.f_n_std))  # no uncertainty given for the poles
    assert fit.to_dict()["modes"][0]["f_n_std"] is None  # JSON has no NaN


def test_residuals_stand_in_for_modes_outside_the_band(exact: FRF) -> None:
    # 700-2800 Hz leaves 410 Hz below and 3470 Hz above the band
    inside = (F_N > 700) & (F_N < 2800)
    fit = fit_lsfd(exact, (700.0, 2800.0), F_N[inside], ZETA[inside], refine=True)
    without = fit_lsfd(exact, (700.0, 2800.0), F_N[inside], ZETA[inside], residuals=False)
    # the 3470 Hz mode is only 24 % above the band, so a constant and a 1/omega^2 term
    # capture most but not all of it (observed: 1.6 % against 11.9 % without)
    assert fit.synthesis_error < 0.25 * without.synthesis_error
    # the residual terms are a low-order stand-in: poles move by less than 1e-4
    assert np.allclose(fit.f_n, F_N[inside], rtol=1e-4)
    assert np.allclose(fit.zeta, ZETA[inside], rtol=1e-2)
    # modes above give a positive residual compliance at the driving point (out1 / in1)
    assert fit.upper_residual[0, 0].real > 0
    assert fit.lower_residual[0, 0].real > 0


def test_window_damping_removed_from_every_pole(model: ModalModel) -> None:
    sigma_w = 15.0  # [1/s]
    omega = 2 * np.pi * F_N
    seen = -ZETA * omega + 1j * omega * np.sqrt(1 - ZETA**2) - sigma_w
    windowed = ModalModel(np.abs(seen) / (2 * np.pi), -seen.real / np.abs(seen),
                          model.modal_constants)
    frf = replace(windowed.frf(FREQ, quantity="accelerance"), window_decay_rate=sigma_w)
    fit = fit_mdof(frf, BAND)
    assert np.allclose(fit.f_n, F_N, rtol=1e-9)
    assert np.allclose(fit.zeta, ZETA, rtol=1e-7)
    # the chart keeps the poles as fitted: the window's damping is still in them
    assert np.allclose(sorted(c.zeta for c in fit.clusters), np.sort(-seen.real / np.abs(seen)),
                       rtol=0.05)


# -- stabilization chart and selection ------------------------------------------------------------


def test_chart_flags_physical_poles_stable(exact: FRF) -> None:
    chart = estimate_poles(exact, BAND, orders=range(2, 41, 2), method="plscf")
    assert isinstance(chart, StabilizationChart)
    assert chart.n_orders == 20
    assert chart.participation is not None
    assert chart.participation.shape == (chart.pole.size, 2)
    for f0 in F_N:
        rows = np.nonzero((np.abs(chart.f_n - f0) < 1e-3 * f0) & (chart.order >= 20))[0]
        # once the order suffices (here 20 x 2 inputs), each true pole is there and stable
        assert np.unique(chart.order[rows]).size == np.sum(chart.orders >= 20)
        assert np.all(chart.is_stable[rows])
    assert np.all(chart.f_n >= BAND[0])
    assert np.all(chart.f_n <= BAND[1])
    assert np.all(chart.pole.imag > 0)  # conjugates never counted twice
    first = chart.at_order(2)
    assert not np.any(chart.is_stable_frequency[first])  # nothing to compare with


def _synthetic_chart(rows: dict[int, list[tuple[float, float]]]) -> StabilizationChart:
    orders = sorted(rows)
    poles = [np.array([-z * 2 * np.pi * f + 2j * np.pi * f * np.sqrt(1 - z * z)
                       for f, z in rows[n]], dtype=complex) for n in orders]
    return StabilizationChart.from_poles(orders, poles, [None] * len(orders),
                                         band=(10.0, 2000.0), method="lscf")


def test_selection_keeps_stable_physical_clusters_only() -> None:
    rng = np.random.default_rng(1)
    rows = {}
    for n in range(4, 44, 2):
        wobble = 1 + 1e-4 * rng.standard_normal(4)
        rows[n] = [
            (500.0 * wobble[0], 0.02 * wobble[1]),  # physical
            (900.0 * wobble[2], -0.01 * wobble[3]),  # stable but negative damping
            (1200.0, 0.35),  # stable but too heavily damped
            (float(rng.uniform(20, 1900)), float(rng.uniform(0.001, 0.1))),  # wandering
        ]
    rows[6].append((1500.0, 0.01))  # a pole of one order only
    clusters = select_poles(_synthetic_chart(rows))
    assert len(clusters) == 1
    (cluster,) = clusters
    assert cluster.f_n == pytest.approx(500.0, rel=5e-4)
    assert cluster.zeta == pytest.approx(0.02, rel=5e-4)
    # stable from the second order on: 19 of 20 orders
    assert cluster.fraction == pytest.approx(19 / 20)
    assert 0 < cluster.f_n_spread < 500.0 * 3e-4


def test_selection_separates_close_modes() -> None:
    rows = {n: [(1540.0, 0.012), (1586.2, 0.018)] for n in range(4, 24, 2)}
    clusters = select_poles(_synthetic_chart(rows))
    assert [round(c.f_n, 1) for c in clusters] == [1540.0, 1586.2]


# -- MAC ------------------------------------------------------------------------------------------


def test_mac_properties() -> None:
    rng = np.random.default_rng(2)
    phi = rng.standard_normal((8, 3)) + 1j * rng.standard_normal((8, 3))
    assert np.allclose(np.diag(mac(phi, phi)), 1.0)
    # invariant to a complex scale of either set
    assert np.allclose(mac(phi * (2 - 3j), phi), mac(phi, phi))
    assert np.allclose(mac(np.eye(4), np.eye(4)), np.eye(4))
    assert mac(phi, phi).shape == (3, 3)
    assert mac(phi[:, 0], phi).shape == (1, 3)
    with pytest.raises(ValueError, match="do not match"):
        mac(phi, phi[:5])
    with pytest.raises(ValueError, match="all zero"):
        mac(np.zeros(8), phi)


# -- results --------------------------------------------------------------------------------------


def test_modal_fit_synthesis_and_pairs(exact: FRF) -> None:
    noisy = with_noise(exact, 3)
    fit = fit_mdof(noisy, BAND)
    assert isinstance(fit, ModalFit)
    synthesis = fit.synthesize(FREQ[100:])
    assert synthesis.values.shape == (6, 2, FREQ.size - 100)
    assert synthesis.quantity is FRFQuantity.ACCELERANCE
    assert synthesis.output_names == exact.output_names
    # 40 dB below the RMS: the synthesis error is ~1 % (the noise)
    assert 0.005 < fit.synthesis_error < 0.02
    assert fit.synthesis_error_of(noisy) == pytest.approx(fit.synthesis_error, rel=1e-9)
    mode = fit.mode_estimate(3, output="out4", input="force2")
    assert mode.f_n == fit.f_n[3]
    assert mode.output.name == "out4"
    assert mode.modal_constant == fit.modal_constants[3, 3, 1]
    assert mode.method == "plscf"
    assert len(fit.modes) == 6
    with pytest.raises(ChannelError, match="'out9'"):
        fit.mode_estimate(0, output="out9")
    entry = fit.to_dict()
    assert set(entry["modes"][0]) >= {"f_n", "zeta", "f_n_std", "zeta_std"}
    assert set(entry["modes"][0]) <= set(entry["units"])  # every key of a mode has a unit
    assert len(entry["modes"]) == 6
    assert entry["method"] == "plscf"


# -- bad input ------------------------------------------------------------------------------------


def test_band_outside_the_frf(exact: FRF) -> None:
    with pytest.raises(FitError, match=r"\[100, 5000\] Hz reaches outside"):
        fit_mdof(exact, (100.0, 5000.0))


def test_order_too_high_for_the_lines(exact: FRF) -> None:
    with pytest.raises(FitError, match="model order 80 needs more than the 51 lines"):
        estimate_poles(exact, (1000.0, 1050.0), orders=range(2, 81, 2))


def test_no_stable_pole_in_pure_noise(exact: FRF) -> None:
    rng = np.random.default_rng(0)
    noise = rng.standard_normal(exact.values.shape) + 1j * rng.standard_normal(exact.values.shape)
    with pytest.raises(FitError, match=r"no pole is stable over 40% of the model orders"):
        fit_mdof(replace(exact, values=noise), BAND, orders=range(2, 31, 2))


def test_unknown_method(exact: FRF) -> None:
    with pytest.raises(ValueError, match="unknown method"):
        estimate_poles(exact, BAND, method="ssi")  # type: ignore[arg-type]


def test_narrow_band_around_one_pod_mode() -> None:
    # 2000-3100 Hz covers a sixth of [0, f_top]: the numerator Gram matrix is singular at
    # order 60 and is regularised; the pod mode comes out as well as from a local SDOF fit
    pod = ModalModel.from_stiffness([2546.0, 4900.0], [0.033, 0.025], [2.5e8, 1.0e9])
    frf = with_noise(pod.frf(np.arange(0.0, 6400.0, 1.5625), quantity="accelerance"), 2)
    fit = fit_mdof(frf, (2000.0, 3100.0))
    assert fit.n_modes == 1
    assert fit.f_n[0] == pytest.approx(2546.0, rel=2e-4)
    assert fit.zeta[0] == pytest.approx(0.033, rel=0.01)


def test_axis_off_the_fft_grid(model: ModalModel) -> None:
    # lines at 0.25 + k Hz are not multiples of the spacing: the Toeplitz sums are formed
    # directly instead of by FFT, and the exact poles come back all the same
    frf = model.frf(FREQ[:-1] + 0.25, quantity="mobility")
    fit = fit_mdof(frf, (100.0, 3990.0), orders=range(2, 31, 2))
    assert np.allclose(fit.f_n, F_N, rtol=1e-9)
    assert np.allclose(fit.zeta, ZETA, rtol=1e-7)


@pytest.mark.parametrize("n_pairs", [1, 5])
def test_sandwich_meat_by_blocks_equals_the_explicit_jacobian(
    n_pairs: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """J^T diag(r^2) J and W J, with J formed block by block, equal the products of the
    whole Jacobian J[(f, q), (r, p)] = sum_c Pd[f, r, p, c] theta[r, c, q] (exact algebra:
    to rounding), also when the blocks do not divide the lines evenly."""
    from modalid.identify import _modal

    rng = np.random.default_rng(7)
    n_rows, n_modes = 101, 3
    p_d_basis = rng.standard_normal((n_rows, n_modes, 2, 2))
    theta = rng.standard_normal((n_modes, 2, n_pairs))
    r2 = rng.random((n_rows, n_pairs))
    weighted = rng.standard_normal((4, n_rows))
    jac = np.einsum("frpc,rcq->fqrp", p_d_basis, theta).reshape(n_rows * n_pairs, -1)
    want_meat = jac.T @ (r2.reshape(-1, 1) * jac)
    monkeypatch.setattr(_modal, "_JACOBIAN_BLOCK", 7 * n_pairs * 2 * n_modes)  # 15 blocks
    meat, w_j = _modal._sandwich_meat(
        p_d_basis, theta, np.sqrt(r2), weighted if n_pairs == 1 else None
    )
    np.testing.assert_allclose(meat, want_meat, rtol=1e-12, atol=1e-12 * np.abs(want_meat).max())
    if n_pairs == 1:
        np.testing.assert_allclose(w_j, weighted @ jac, rtol=1e-12, atol=1e-12)
    else:
        assert w_j is None


def _two_circles(k: int, a: float, j: int, b: float) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients (ascending, exact in floating point) and roots of
    ``(z^k - a^k)(z^j - b^j)``: k roots on the circle of radius a, j on radius b."""
    coefficients = np.zeros(k + j + 1)
    coefficients[k + j] = 1.0
    coefficients[j] -= a**k
    coefficients[k] -= b**j
    coefficients[0] += a**k * b**j
    roots = np.concatenate([a * np.exp(2j * np.pi * np.arange(k) / k),
                            b * np.exp(2j * np.pi * np.arange(j) / j)])
    return coefficients[:, None, None], roots


@pytest.mark.parametrize(("k", "j"), [(4, 6), (30, 34)])
def test_polynomial_roots_known_truth(k: int, j: int) -> None:
    """Roots of (z^k - 0.9^k)(z^j - 1.2^j), inside and outside the unit circle, cold and
    warm-started from a lower order's roots, by the companion matrix (few roots) or by
    Aberth-Ehrlich iteration (many): equal to the truth to 1e-10."""
    from modalid.identify import _lscf

    coefficients, truth = _two_circles(k, 0.9, j, 1.2)
    lower, _ = _two_circles(k, 0.9, j - 2, 1.2)
    warm_start = _lscf._roots(lower, None)
    for roots in (_lscf._roots(coefficients, None), _lscf._roots(coefficients, warm_start)):
        distance = np.abs(roots[:, None] - truth[None, :])
        assert roots.size == truth.size
        assert np.max(np.min(distance, axis=1)) < 1e-10
        assert np.max(np.min(distance, axis=0)) < 1e-10


@pytest.mark.parametrize("order", [0, 1, 2])
def test_basis_derivatives_match_central_differences(order: int) -> None:
    """d(column)/d(omega_n, zeta) of the modal basis (Re A and Im A columns of each mode),
    real-stacked, equals the central difference of :func:`basis` (truncation error ~h^2:
    1e-7 relative)."""
    from modalid.identify import _modal

    omega = 2 * np.pi * np.linspace(200.0, 3000.0, 301)
    omega_n = 2 * np.pi * np.array([700.0, 1500.0, 1545.0])
    zeta = np.array([0.02, 0.01, 0.05])
    analytic = _modal.stacked_basis_derivatives(omega, omega_n, zeta, order)  # (2f, r, p, c)
    assert analytic.shape == (2 * omega.size, 3, 2, 2)
    for r in range(omega_n.size):
        for p, (values, h) in enumerate(((omega_n, 1e-6 * omega_n[r]), (zeta, 1e-6 * zeta[r]))):
            plus, minus = values.copy(), values.copy()
            plus[r] += h
            minus[r] -= h
            args = [(plus, zeta), (minus, zeta)] if p == 0 else [(omega_n, plus), (omega_n, minus)]
            hi = _modal.basis(omega, *args[0], order, residuals=False)[:, 2 * r : 2 * r + 2]
            lo = _modal.basis(omega, *args[1], order, residuals=False)[:, 2 * r : 2 * r + 2]
            numeric = _modal.stack_real((hi - lo) / (2 * h))
            scale = np.max(np.abs(numeric))
            np.testing.assert_allclose(analytic[:, r, p, :], numeric, rtol=0, atol=1e-7 * scale)


@pytest.mark.parametrize("gap", [50.0, 1e-6])
def test_linear_solution_is_an_orthogonal_factorisation(gap: float) -> None:
    """solve_linear on modal columns with a known answer: y = A theta exactly. Two modes
    50 Hz apart (well conditioned: CholeskyQR2) recover theta to 1e-10; two modes 1e-6 Hz
    apart (condition ~1e10: Householder fallback) still fit y to round-off. In both, Q is
    orthonormal and A R^-1 = Q to round-off (the backward error of A, column by column, carried
    through R^-1)."""
    from modalid.identify import _modal

    omega = 2 * np.pi * np.linspace(100.0, 3000.0, 2901)
    omega_n = 2 * np.pi * np.array([600.0, 1500.0, 1500.0 + gap])
    columns = _modal.basis(omega, omega_n, np.array([0.02, 0.01, 0.01]), 2, residuals=True)
    a = _modal.stack_real(columns)
    # every column contributes alike to y (their norms span eight orders of magnitude)
    theta = np.random.default_rng(3).standard_normal((a.shape[1], 4))
    theta /= np.linalg.norm(a, axis=0)[:, None]
    y = a @ theta
    well_conditioned = gap > 1.0
    assert (_modal._cholesky_qr2(_modal._stack_real_fortran(columns)) is not None) == (
        well_conditioned
    )
    sol = _modal.solve_linear(columns, y)
    np.testing.assert_allclose(sol.q.T @ sol.q, np.eye(a.shape[1]), rtol=0, atol=1e-13)
    round_off = np.linalg.norm(a, axis=0) @ np.abs(sol.r_inv) * np.finfo(float).eps
    assert np.all(np.abs(a @ sol.r_inv - sol.q) <= 100 * round_off[None, :])
    assert np.max(np.abs(sol.residual)) < 1e-12 * np.max(np.abs(y))
    if well_conditioned:
        np.testing.assert_allclose(sol.theta, theta, rtol=1e-10, atol=0)
