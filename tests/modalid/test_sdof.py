"""Single-mode fits (modalid.identify.sdof) against exact and noisy synthetic FRFs."""

from dataclasses import replace

import numpy as np
import pytest

from modalid.errors import ChannelError, FitError
from modalid.frf import FRF, FRFQuantity
from modalid.identify import (
    ModeEstimate,
    _modal,
    fit_circle,
    fit_half_power,
    fit_mode,
    fit_peak,
    fit_sdof,
)
from modalid.records import Channel
from modalid.synth import ModalModel
from modalid.units import Quantity

# Paper Table 1: (f_n [Hz], zeta, K_T [N/m]) of the closed, semi-open and open pod
TABLE1 = [(2546.0, 0.033, 2.50e8), (2466.0, 0.037, 1.46e8), (2368.0, 0.027, 1.05e8)]
FREQ = np.arange(0.0, 6400.0 + 1e-9, 6400.0 / 4096)  # 0-6.4 kHz, df = 1.5625 Hz
SECOND_MODE = (4900.0, 0.025, 4.0)  # second pod mode: f_n [Hz], zeta, stiffness / K_T
METHODS = {"peak": fit_peak, "halfpower": fit_half_power, "circle": fit_circle}


def pod_model(f_n: float, zeta: float, k: float) -> ModalModel:
    """Driving-point model of a pod: its axial mode plus a second mode in the 0-6.4 kHz band."""
    f2, z2, ratio = SECOND_MODE
    return ModalModel.from_stiffness([f_n, f2], [zeta, z2], [k, ratio * k])


def add_noise(frf: FRF, rng: np.random.Generator, *, relative: float = 0.01,
              floor: float = 1e-3) -> FRF:
    """Complex Gaussian noise: 1 % of |H| per line (an H1 estimate at high coherence) plus a
    floor at 1e-3 of the peak (sensor noise), i.e. 40 dB at the peak and worse off it."""
    values = frf.values
    sigma = relative * np.abs(values) + floor * np.abs(values).max()
    noise = sigma * (rng.standard_normal(values.shape)
                     + 1j * rng.standard_normal(values.shape)) / np.sqrt(2)
    return replace(frf, values=values + noise)


# -- exact data: every method is exact for one viscous mode ---------------------------------


@pytest.mark.parametrize("form", ["receptance", "mobility", "accelerance"])
def test_every_method_exact_on_one_mode(form: str) -> None:
    f_n, zeta, k = TABLE1[0]
    frf = ModalModel.from_stiffness([f_n], [zeta], [k]).frf(FREQ, quantity=form)
    band = (0.85 * f_n, 1.15 * f_n)
    exact = {"sdof": fit_sdof(frf, band), "peak": fit_peak(frf, band, n_bootstrap=0),
             "circle": fit_circle(frf, band, n_bootstrap=0)}
    for name, mode in exact.items():
        # these fits are exact for a viscous SDOF; 1e-8 leaves room for round-off
        assert mode.f_n == pytest.approx(f_n, rel=1e-8), name
        assert mode.zeta == pytest.approx(zeta, rel=1e-8), name
        assert mode.modal_constant.real == pytest.approx((2 * np.pi * f_n) ** 2 / k, rel=1e-7)
        assert abs(mode.modal_constant.imag) < 1e-7 * abs(mode.modal_constant), name
    half = fit_half_power(frf, band, n_bootstrap=0)
    # the half-power points are interpolated linearly between lines 1.5625 Hz apart across a
    # 168 Hz bandwidth: relative error (df / bandwidth)^2 / 8 ~ 1e-5, so 1e-4
    assert half.f_n == pytest.approx(f_n, rel=1e-4)
    assert half.zeta == pytest.approx(zeta, rel=1e-4)
    assert exact["sdof"].fit_error < 1e-10  # the model is the data


def test_sdof_exact_with_second_mode_needs_complex_residuals() -> None:
    f_n, zeta, k = TABLE1[0]
    frf = pod_model(f_n, zeta, k).frf(FREQ, quantity="accelerance")
    mode = fit_sdof(frf, (0.9 * f_n, 1.1 * f_n))
    # the second mode, 1.9 f_n away, is not exactly a constant + 1/omega^2 in the band: a bias
    # of ~1e-5 in f_n and ~1e-4 in zeta remains on exact data (well below the noise)
    assert mode.f_n == pytest.approx(f_n, rel=5e-5)
    assert mode.zeta == pytest.approx(zeta, rel=5e-4)
    assert mode.upper_residual.real > 0  # a mode above the band: positive residual compliance
    without = fit_sdof(frf, (0.9 * f_n, 1.1 * f_n), residuals=False)
    assert abs(without.zeta / zeta - 1) > abs(mode.zeta / zeta - 1)


# -- accuracy on pod-like modes of Table 1 with noise --------------------------------------
# K_St = K_dyn / (2 zeta) inherits the zeta error 1:1 and C_T = 2 zeta K_T / omega_n the f_n
# error 1:1: zeta within 3 % keeps K_T within the 3 % the pod table needs, f_n within 0.1 %
# leaves C_T's 5 % budget to zeta and K_T.


@pytest.mark.parametrize(("f_n", "zeta", "k"), TABLE1)
def test_pod_mode_accuracy_and_coverage(f_n: float, zeta: float, k: float) -> None:
    model = pod_model(f_n, zeta, k)
    z_scores = []
    for seed in range(6):
        frf = add_noise(model.frf(FREQ, quantity="accelerance"), np.random.default_rng(seed))
        mode = fit_sdof(frf, (0.9 * f_n, 1.1 * f_n))
        # f_n within 0.1 %, zeta within 3 % (see above; observed: 0.03 % and 0.5 % at most)
        assert abs(mode.f_n / f_n - 1) < 1e-3
        assert abs(mode.zeta / zeta - 1) < 0.03
        z_scores.append([(mode.f_n - f_n) / mode.f_n_std, (mode.zeta - zeta) / mode.zeta_std])
    z = np.array(z_scores)
    # the standard deviations cover the errors: no error beyond 4 sigma (p ~ 6e-5 each) and
    # the spread of the z-scores is neither far below 1 (inflated sigma) nor far above
    assert np.all(np.abs(z) < 4.0)
    assert 0.3 < np.sqrt(np.mean(z**2)) < 1.8


def test_sdof_sigma_matches_monte_carlo_spread() -> None:
    f_n, zeta, k = TABLE1[1]
    model = pod_model(f_n, zeta, k)
    fits = [fit_sdof(add_noise(model.frf(FREQ, quantity="accelerance"),
                               np.random.default_rng(100 + s)), (0.9 * f_n, 1.1 * f_n))
            for s in range(40)]
    spread = np.std([m.zeta for m in fits], ddof=1)
    reported = np.median([m.zeta_std for m in fits])
    # 40 samples estimate a standard deviation to ~11 % (1 sigma); allow a factor 1.5
    assert 1 / 1.5 < reported / spread < 1.5


@pytest.mark.parametrize("name", ["peak", "halfpower", "circle"])
def test_bootstrap_sigma_covers_one_noisy_mode(name: str) -> None:
    f_n, zeta, k = TABLE1[2]
    model = ModalModel.from_stiffness([f_n], [zeta], [k])
    z_scores = []
    for seed in range(8):
        frf = add_noise(model.frf(FREQ, quantity="accelerance"), np.random.default_rng(seed))
        mode = METHODS[name](frf, (0.85 * f_n, 1.15 * f_n), n_bootstrap=40, seed=seed)
        assert mode.f_n_std > 0
        assert mode.zeta_std > 0
        z_scores.append([(mode.f_n - f_n) / mode.f_n_std, (mode.zeta - zeta) / mode.zeta_std])
    # one mode only, so no method bias: the bootstrap spread must cover the errors (4 sigma)
    assert np.all(np.abs(np.array(z_scores)) < 4.0)


@pytest.mark.parametrize(("name", "f_tol", "zeta_tol"),
                         [("peak", 3e-3, 0.05), ("halfpower", 3e-3, 0.07), ("circle", 5e-4, 0.03)])
def test_simple_methods_on_noisy_pod(name: str, f_tol: float, zeta_tol: float) -> None:
    # these methods ignore the second mode and the noise floor: their bias (observed up to
    # 0.2 % in f_n and 4.6 % in zeta for the half-power method) sets the tolerances
    for f_n, zeta, k in TABLE1:
        frf = add_noise(pod_model(f_n, zeta, k).frf(FREQ, quantity="accelerance"),
                        np.random.default_rng(1))
        mode = METHODS[name](frf, (0.8 * f_n, 1.2 * f_n), n_bootstrap=0)
        assert mode.f_n == pytest.approx(f_n, rel=f_tol)
        assert mode.zeta == pytest.approx(zeta, rel=zeta_tol)
        assert mode.method == name


# -- exponential window ---------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["sdof", "peak", "circle"])
def test_window_damping_is_removed(name: str) -> None:
    f_n, zeta, k = TABLE1[0]
    sigma_w = 40.0  # [1/s]: adds sigma_w / omega_n = 0.0025 to zeta
    true_pole = -zeta * 2 * np.pi * f_n + 1j * 2 * np.pi * f_n * np.sqrt(1 - zeta**2)
    seen = true_pole - sigma_w  # the window moves the pole left, damped frequency unchanged
    f_seen, zeta_seen = abs(seen) / (2 * np.pi), -seen.real / abs(seen)
    # same residue, so the same modal constant A = 2 j omega_d R
    a = (2 * np.pi * f_n) ** 2 / k
    frf = ModalModel(np.array([f_seen]), np.array([zeta_seen]), np.array([a])).frf(
        FREQ, quantity="accelerance")
    frf = replace(frf, window_decay_rate=sigma_w)
    fit = fit_mode(frf, (0.85 * f_n, 1.15 * f_n), method=name,
                   **({} if name == "sdof" else {"n_bootstrap": 0}))
    # exact methods on exact data: the physical pole comes back to round-off
    assert fit.f_n == pytest.approx(f_n, rel=1e-8)
    assert fit.zeta == pytest.approx(zeta, rel=1e-7)
    # the first-order rule zeta = zeta_fit - sigma_w / omega_n holds to O(zeta sigma_w/omega)
    assert fit.zeta == pytest.approx(zeta_seen - sigma_w / (2 * np.pi * f_seen), rel=1e-2)
    assert fit.window_decay_rate == sigma_w
    # the windowed synthesis reproduces the windowed FRF it was fitted to
    part = frf.band(0.9 * f_n, 1.1 * f_n)
    overlay = fit.synthesize(part.freq, windowed=True)
    assert np.allclose(overlay.values, part.values, rtol=1e-6, atol=0)


def test_window_stronger_than_damping_is_refused() -> None:
    f_n, zeta, k = TABLE1[0]
    frf = ModalModel.from_stiffness([f_n], [zeta], [k]).frf(FREQ, quantity="accelerance")
    too_strong = replace(frf, window_decay_rate=2 * zeta * 2 * np.pi * f_n)
    with pytest.raises(FitError, match="exponential window"):
        fit_sdof(too_strong, (2200.0, 2900.0))


# -- synthesis and serialisation ------------------------------------------------------------------


def test_synthesize_overlays_the_fitted_band() -> None:
    f_n, zeta, k = TABLE1[1]
    frf = add_noise(pod_model(f_n, zeta, k).frf(FREQ, quantity="accelerance"),
                    np.random.default_rng(4))
    mode = fit_sdof(frf, (2200.0, 2750.0))
    part = frf.band(2200.0, 2750.0)
    model = mode.synthesize(part.freq)
    assert model.quantity is FRFQuantity.ACCELERANCE
    assert model.output_names == ("out1",)
    assert model.input_names == ("force1",)
    # the synthesis error of the overlay is the reported fit error
    error = np.linalg.norm(part.values - model.values) / np.linalg.norm(part.values)
    assert error == pytest.approx(mode.fit_error, rel=1e-9)
    assert mode.fit_error < 0.02  # ~1 % noise
    # conversion between forms is (j omega)^n, as for any FRF
    receptance = mode.synthesize(part.freq, quantity="receptance")
    assert np.allclose(receptance.to("accelerance").values, model.values, rtol=1e-12)


def test_to_dict_has_the_json_keys_with_units() -> None:
    f_n, zeta, k = TABLE1[0]
    mode = fit_sdof(pod_model(f_n, zeta, k).frf(FREQ, quantity="accelerance"),
                    (2300.0, 2800.0))
    entry = mode.to_dict()
    for key in ("f_n", "zeta", "f_n_std", "zeta_std"):
        assert isinstance(entry[key], float)
        assert key in ModeEstimate.UNITS
    assert ModeEstimate.UNITS["f_n"] == "Hz"
    numeric = {key for key, value in entry.items() if isinstance(value, float)}
    assert numeric <= set(ModeEstimate.UNITS)  # every number has a unit
    assert entry["method"] == "sdof"
    assert entry["band"] == [2300.0, 2800.0]


# -- bad input ------------------------------------------------------------------------------------


@pytest.fixture
def pod_frf() -> FRF:
    f_n, zeta, k = TABLE1[0]
    return pod_model(f_n, zeta, k).frf(FREQ, quantity="accelerance")


@pytest.mark.parametrize("method", ["sdof", "peak", "halfpower", "circle"])
def test_band_outside_the_frf(pod_frf: FRF, method: str) -> None:
    with pytest.raises(FitError, match=r"\[6000, 7000\] Hz reaches outside .*\[0, 6400\]") as err:
        fit_mode(pod_frf, (6000.0, 7000.0), method=method)
    assert err.value.band == (6000.0, 7000.0)


@pytest.mark.parametrize("band", [(2600.0, 2500.0), (float("nan"), 2600.0), (-5.0, 100.0)])
def test_band_not_an_interval(pod_frf: FRF, band: tuple[float, float]) -> None:
    with pytest.raises(FitError, match="band"):
        fit_sdof(pod_frf, band)


def test_band_with_too_few_lines(pod_frf: FRF) -> None:
    with pytest.raises(FitError, match=r"holds 6 lines .*1.5625 Hz.*at least 8"):
        fit_sdof(pod_frf, (2540.0, 2549.0))


@pytest.mark.parametrize("method", ["sdof", "peak", "halfpower", "circle"])
def test_no_peak_in_band(pod_frf: FRF, method: str) -> None:
    # 200-1500 Hz: the accelerance only rises towards the pod mode, so |H| peaks at the edge
    with pytest.raises(FitError, match=r"no peak inside band \[200, 1500\] Hz.*band edge"):
        fit_mode(pod_frf, (200.0, 1500.0), method=method)


def test_peak_at_band_edge(pod_frf: FRF) -> None:
    with pytest.raises(FitError, match="no peak inside band"):
        fit_sdof(pod_frf, (2560.0, 3000.0))  # starts above the resonance


def test_half_power_point_outside_band(pod_frf: FRF) -> None:
    with pytest.raises(FitError, match="half-power point below the peak"):
        fit_half_power(pod_frf, (2520.0, 2700.0), n_bootstrap=0)


def test_unresolved_spike_is_refused() -> None:
    freq = np.arange(0.0, 2000.0, 1.0)
    rng = np.random.default_rng(3)
    noise = 1e-6 * (rng.standard_normal(freq.size) + 1j * rng.standard_normal(freq.size))
    frf = FRF(freq=freq, values=noise, quantity="receptance",
              outputs=(Channel("x", Quantity.DISPLACEMENT),),
              inputs=(Channel("f", Quantity.FORCE),))
    with pytest.raises(FitError, match="below the line spacing"):
        fit_sdof(frf, (700.0, 1300.0))


def test_fit_that_does_not_converge_is_reported() -> None:
    f_n, zeta, k = TABLE1[0]
    frf = ModalModel.from_stiffness([f_n], [zeta], [k]).frf(FREQ, quantity="accelerance")
    part = frf.band(2200.0, 2900.0)
    # one Gauss-Newton step from a start 3x off in damping cannot converge
    with pytest.raises(FitError, match=r"\[2200, 2900\] Hz did not converge"):
        _modal.fit_modal(part.omega, part.values[0, 0][:, None], np.array([2 * np.pi * 2500.0]),
                         np.array([3 * zeta]), 2, residuals=True,
                         omega_bounds=(part.omega[0], part.omega[-1]), band=(2200.0, 2900.0),
                         max_iterations=1)


def test_frf_with_nan_is_refused_at_construction() -> None:
    values = np.ones(FREQ.size, dtype=complex)
    values[10] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        FRF(freq=FREQ, values=values, quantity="accelerance",
            outputs=(Channel("a", Quantity.ACCELERATION),), inputs=(Channel("f", Quantity.FORCE),))


def test_output_that_is_not_a_motion(pod_frf: FRF) -> None:
    voltage = replace(pod_frf, outputs=(Channel("amp", Quantity.VOLTAGE),))
    with pytest.raises(ChannelError, match=r"'amp'.*voltage"):
        fit_sdof(voltage, (2300.0, 2800.0))


def test_ambiguous_and_unknown_pairs() -> None:
    model = ModalModel(np.array([2546.0]), np.array([0.033]), np.ones((1, 2, 1)))
    frf = model.frf(FREQ, quantity="accelerance")
    with pytest.raises(ChannelError, match="2 outputs"):
        fit_sdof(frf, (2300.0, 2800.0))
    with pytest.raises(ChannelError, match="'acc9'"):
        fit_sdof(frf, (2300.0, 2800.0), output="acc9")
    assert fit_sdof(frf, (2300.0, 2800.0), output="out2").output.name == "out2"


def test_unknown_method(pod_frf: FRF) -> None:
    with pytest.raises(ValueError, match="unknown method 'lsce'"):
        fit_mode(pod_frf, (2300.0, 2800.0), method="lsce")  # type: ignore[arg-type]
