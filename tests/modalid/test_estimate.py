"""FRF estimation (H1, H2, Hv, coherence) against synthetic records of known FRF."""

import numpy as np
import pytest

from modalid.errors import ChannelError, InputFileError
from modalid.estimate import _hv, _hv_siso, estimate_frf, frf_from_spectra
from modalid.frf import FRFQuantity
from modalid.records import Channel, Record, Source
from modalid.spectral import cross_spectra
from modalid.synth import (
    ModalModel,
    Noise,
    impact_record,
    periodic_random_record,
    random_record,
)
from modalid.units import Quantity

FS = 8192.0
PERIOD = 1024  # df = 8 Hz
BAND = (0.0, 3000.0)
MODEL = ModalModel(f_n=[800.0, 2000.0], zeta=[0.02, 0.03],
                   modal_constants=np.array([[[0.4]], [[0.3]]]))
# Periodic random with a rectangular window over whole periods is exact per line: only
# rounding remains (1e-15 of the signal, 1e-12 near the antiresonance where |H| is small).
RTOL_EXACT = 1e-10


def _band_lines(frf, band=BAND):
    return (frf.freq > band[0]) & (frf.freq <= band[1])


def _exact(frf, model=MODEL):
    return model.frf(frf.freq, quantity=frf.quantity).values


def _rel_error(frf, lines, model=MODEL):
    exact = _exact(frf, model)[..., lines]
    return np.max(np.abs(frf.values[..., lines] - exact) / np.abs(exact))


@pytest.mark.parametrize("estimator", ["H1", "H2", "Hv"])
def test_noise_free_periodic_random_is_exact(estimator, rng):
    record = periodic_random_record(MODEL, fs=FS, n_periods=6, period_samples=PERIOD,
                                    band=BAND, rng=rng)
    frf = estimate_frf(record, estimator=estimator, window="rect", nperseg=PERIOD)
    lines = _band_lines(frf)
    assert _rel_error(frf, lines) < RTOL_EXACT
    assert frf.coherence[0, lines].min() > 1 - 1e-9  # coherence of exact data is 1
    assert frf.quantity is FRFQuantity.ACCELERANCE  # accelerometer -> accelerance, as is
    assert frf.estimator == estimator
    assert frf.n_averages == 6
    assert np.all(np.isfinite(frf.values))
    assert frf.values[0, 0, 0] == 0  # 0 Hz carries no excitation: H = 0, not NaN
    assert frf.coherence[0, 0] == 0
    assert frf.source.settings["window"] == "rect"
    assert frf.source.parents[0] is record.source


def test_noise_free_random_with_hann(rng):
    record = random_record(MODEL, fs=FS, duration=30.0, band=BAND, rng=rng)
    frf = estimate_frf(record, df=2.0)
    lines = (frf.freq > 100.0) & (frf.freq < 2800.0)
    # At the resonance Hann leakage costs a bias ~ (df / half-power bandwidth)^2 = 0.4 %
    # and, as leakage is not coherent with the force, a random error ~ sqrt((1 - coh) /
    # (2 n_avg)) = 0.5 %: 3 % bounds both; elsewhere the error is ~1e-3
    assert _rel_error(frf, lines) < 0.03
    exact = _exact(frf)[0, 0, lines]
    assert np.median(np.abs(frf.values[0, 0, lines] / exact - 1)) < 2e-3
    assert frf.coherence[0, lines].min() > 0.99
    assert frf.n_averages == (30 * 8192 - 4096) // 2048 + 1


def test_receptance_phase_runs_from_0_to_minus_180(rng):
    # SDOF receptance 1/(k - w^2 m + j w c): X lags F; checks the conjugation of gfx
    model = ModalModel.from_stiffness([800.0], [0.02], [1e6])
    record = periodic_random_record(model, fs=FS, n_periods=4, period_samples=PERIOD,
                                    band=BAND, response="displacement", rng=rng)
    frf = estimate_frf(record, window="rect", nperseg=PERIOD)
    assert frf.quantity is FRFQuantity.RECEPTANCE
    phase = np.degrees(np.angle(frf.values[0, 0]))

    def at(f):
        return phase[np.argmin(np.abs(frf.freq - f))]

    assert -2.0 < at(16.0) < 0.0  # 1.5e-2 * 2 zeta -> about -0.05 deg
    assert at(800.0) == pytest.approx(-90.0, abs=1e-6)  # f_n sits on a line
    assert -180.0 < at(2800.0) < -170.0
    assert np.all(np.diff(phase[_band_lines(frf)]) < 0)  # monotone lag for one mode


def _bias_record(rng, force_noise=None, response_noise=None):
    return periodic_random_record(
        MODEL, fs=FS, n_periods=400, period_samples=PERIOD, band=BAND, force_rms=1.0,
        force_noise=force_noise, response_noise=response_noise, rng=rng,
    )


def _line_powers(frf):
    """Exact force and response densities per excited line of a flat multisine."""
    n_lines = int(np.count_nonzero(_band_lines(frf)))
    amplitude = PERIOD / np.sqrt(2.0 * n_lines)  # |F_k| of a unit-RMS multisine
    s_f = 2.0 * amplitude**2 / (FS * PERIOD)  # density with the rectangular window
    s_x = np.abs(_exact(frf)[0, 0]) ** 2 * s_f
    return s_f, s_x


def test_response_noise_biases_h2_up_not_h1(rng):
    noise = Noise(rms=0.5)
    record = _bias_record(rng, response_noise=noise)
    spectra = cross_spectra(record, ["force"], ["acc1"], window="rect", nperseg=PERIOD)
    h1, h2, hv = (frf_from_spectra(spectra, estimator=e) for e in ("H1", "H2", "Hv"))
    lines = _band_lines(h1)
    exact = _exact(h1)[0, 0, lines]
    _, s_x = _line_powers(h1)
    n_x = 2.0 * noise.rms**2 / FS  # white noise density
    theory = 1.0 + n_x / s_x[lines]  # E|H2| / |H| to first order in N / S
    moderate = (theory > 1.05) & (theory < 2.0)  # first order holds, the bias is visible
    assert np.count_nonzero(moderate) > 100
    theory, exact, lines = theory[moderate], exact[moderate], np.flatnonzero(lines)[moderate]
    ratio1 = np.abs(h1.values[0, 0, lines]) / np.abs(exact)
    ratio2 = np.abs(h2.values[0, 0, lines]) / np.abs(exact)
    # 400 averages: per line scatter ~ sqrt(N/S / 400) <~ 7 %; over 100+ lines the mean of a
    # ratio is good to ~0.7 %, so 2 % bounds a real bias (5 to 100 %) without flaking
    assert np.mean(ratio1) == pytest.approx(1.0, abs=0.02)  # H1 unbiased
    assert np.mean(ratio2 / theory) == pytest.approx(1.0, abs=0.02)  # H2 biased as theory
    coherence_theory = 1.0 / theory  # S / (S + N)
    assert np.mean(h1.coherence[0, lines] / coherence_theory) == pytest.approx(1.0, abs=0.02)
    # Hv lies between H1 and H2 on every line (|H1| / |H2| is the coherence)
    mag = [np.abs(f.values[0, 0, lines]) for f in (h1, hv, h2)]
    assert np.all(mag[0] <= mag[1] * (1 + 1e-12))
    assert np.all(mag[1] <= mag[2] * (1 + 1e-12))


def test_force_noise_biases_h1_down_not_h2(rng):
    noise = Noise(rms=0.7)
    record = _bias_record(rng, force_noise=noise)
    spectra = cross_spectra(record, ["force"], ["acc1"], window="rect", nperseg=PERIOD)
    h1, h2, hv = (frf_from_spectra(spectra, estimator=e) for e in ("H1", "H2", "Hv"))
    lines = _band_lines(h1)
    exact = _exact(h1)[0, 0, lines]
    s_f, _ = _line_powers(h1)
    n_f = 2.0 * noise.rms**2 / FS
    expected_h1 = 1.0 / (1.0 + n_f / s_f)  # the same on every line for a flat force
    assert expected_h1 < 0.8  # a bias well above the 2 % tolerance below
    ratio1 = np.abs(h1.values[0, 0, lines]) / np.abs(exact)
    ratio2 = np.abs(h2.values[0, 0, lines]) / np.abs(exact)
    # Gff fluctuates by ~sqrt(1/400) per line; means over ~370 lines are good to 0.5 %
    assert np.mean(ratio1) == pytest.approx(expected_h1, rel=0.02)
    assert np.mean(ratio2) == pytest.approx(1.0, abs=0.02)  # H2 unbiased by input noise
    ratio_v = np.abs(hv.values[0, 0, lines]) / np.abs(exact)
    assert np.all((ratio_v >= ratio1 * (1 - 1e-12)) & (ratio_v <= ratio2 * (1 + 1e-12)))


def test_mimo_recovers_both_columns(rng):
    model = ModalModel(
        f_n=[800.0, 2000.0], zeta=[0.02, 0.03],
        modal_constants=np.array([[[0.4, 0.2], [0.2, 0.1], [0.3, -0.1]],
                                  [[0.3, -0.2], [-0.2, 0.5], [0.1, 0.1]]]),
    )
    record = periodic_random_record(model, fs=FS, n_periods=16, period_samples=PERIOD,
                                    band=BAND, rng=rng)
    lines = None
    for estimator in ("H1", "H2", "Hv"):
        frf = estimate_frf(record, estimator=estimator, window="rect", nperseg=PERIOD)
        lines = _band_lines(frf)
        assert frf.values.shape == (3, 2, PERIOD // 2 + 1)
        assert frf.input_names == ("force1", "force2")
        # 2x2 input matrix of 16 random-phase periods: condition ~10-100, so 100x the SISO
        # rounding bound
        assert _rel_error(frf, lines, model) < 100 * RTOL_EXACT, estimator
        assert frf.coherence[:, lines].min() > 1 - 1e-8  # multiple coherence
    noisy = periodic_random_record(model, fs=FS, n_periods=64, period_samples=PERIOD,
                                   band=BAND, response_noise=Noise(snr_db=20.0), rng=rng)
    frf = estimate_frf(noisy, window="rect", nperseg=PERIOD)
    coherence = frf.coherence[:, lines]
    assert 0.5 < np.median(coherence) < 1.0  # noise lowers the multiple coherence


def test_mimo_random_uncorrelated_inputs(rng):
    model = ModalModel(f_n=[800.0, 2000.0], zeta=[0.02, 0.03],
                       modal_constants=np.array([[[0.4, 0.2]], [[0.3, -0.2]]]))
    record = random_record(model, fs=FS, duration=40.0, band=BAND, rng=rng)
    frf = estimate_frf(record, df=2.0)
    lines = (frf.freq > 100.0) & (frf.freq < 2800.0)
    exact = _exact(frf, model)[..., lines]
    error = np.abs(frf.values[..., lines] - exact) / np.abs(exact)
    # leakage bias (0.4 %) plus the cross-talk of two random inputs, ~1/sqrt(159 averages)
    # times |H_other / H| on each line: a few percent at the weaker column's antiresonance
    assert np.median(error) < 0.01
    assert np.max(error) < 0.2


def test_hv_eigenvector_matches_closed_form(rng):
    record = _bias_record(rng, force_noise=Noise(rms=0.3), response_noise=Noise(rms=0.3))
    spectra = cross_spectra(record, ["force"], ["acc1"], window="rect", nperseg=PERIOD)
    excited = _band_lines(frf_from_spectra(spectra))
    closed = _hv_siso(spectra.gff, spectra.gfx, spectra.gxx, excited)
    eigen = _hv(spectra.gff, spectra.gfx, spectra.gxx, excited)
    # two algebraically equal forms: rounding of a 2x2 eigh, relative 1e-10 is generous
    assert np.max(np.abs(closed - eigen)) < 1e-10 * np.max(np.abs(closed))


def test_blockwise_estimate_equals_one_shot(rng):
    record = random_record(MODEL, fs=FS, duration=8.0, band=BAND, rng=rng,
                           response_noise=Noise(snr_db=30.0))
    one_shot = estimate_frf(record, nperseg=2048, block_samples=record.n_samples, workers=1)
    for block_samples in (5000, 2047, 999):
        blockwise = estimate_frf(record, nperseg=2048, block_samples=block_samples)
        # the same segments summed in another grouping: only rounding differs
        assert np.max(np.abs(blockwise.values - one_shot.values)) < 1e-12 * np.max(
            np.abs(one_shot.values)
        )
        assert np.max(np.abs(blockwise.coherence - one_shot.coherence)) < 1e-12


def test_exponential_window_added_damping_is_reported_and_removable(rng):
    f_n, zeta = 800.0, 0.005
    model = ModalModel.from_stiffness([f_n], [zeta], [5e6])
    record = impact_record(model, fs=16384.0, n_impacts=4, segment_samples=16384,
                           response="displacement", rng=rng)
    frf = estimate_frf(record, window="force-exponential", nperseg=16384)
    sigma = frf.window_decay_rate
    assert sigma == pytest.approx(-np.log(0.01) * 16384.0 / 16383, rel=1e-12)
    # the windowed FRF is exactly the model's at omega - j sigma (poles shifted by -sigma)
    omega = 2 * np.pi * frf.freq - 1j * sigma
    wn = 2 * np.pi * f_n
    shifted = model.modal_constants[0, 0, 0] / (wn**2 - omega**2 + 2j * zeta * wn * omega)
    lines = (frf.freq > 100.0) & (frf.freq < 2000.0)
    assert np.max(np.abs(frf.values[0, 0, lines] / shifted[lines] - 1)) < 1e-8
    # half-power damping of the windowed peak, minus sigma / omega_n, gives zeta back
    magnitude = np.abs(frf.values[0, 0])
    peak = int(np.argmax(magnitude * lines))
    half = magnitude[peak] / np.sqrt(2)
    below = np.flatnonzero(magnitude[:peak] < half)[-1]
    above = peak + np.flatnonzero(magnitude[peak:] < half)[0]
    f_low = np.interp(half, magnitude[below : below + 2], frf.freq[below : below + 2])
    f_high = np.interp(half, magnitude[above - 1 : above + 1][::-1],
                       frf.freq[above - 1 : above + 1][::-1])
    zeta_windowed = (f_high - f_low) / (2 * frf.freq[peak])
    # half-power on 1 Hz lines across a 9.5 Hz bandwidth, linear interpolation: 1 % bound
    assert zeta_windowed - sigma / wn == pytest.approx(zeta, rel=0.01)
    assert zeta_windowed > 1.15 * zeta  # the window's damping is not negligible here


def test_mobility_from_velocity_and_selected_channels(rng):
    record = periodic_random_record(MODEL, fs=FS, n_periods=2, period_samples=PERIOD,
                                    band=BAND, response="velocity", rng=rng)
    frf = estimate_frf(record, inputs="force", outputs=["vel1"], window="rect",
                       nperseg=PERIOD)
    assert frf.quantity is FRFQuantity.MOBILITY
    assert _rel_error(frf, _band_lines(frf)) < RTOL_EXACT


def _tiny_record(rng, channels, path="test_rec.uff"):
    samples = rng.standard_normal((len(channels), 4096))
    return Record(samples, FS, channels, source=Source(path=path))


def test_no_force_channel_names_the_file(rng):
    record = _tiny_record(rng, (Channel("acc1", Quantity.ACCELERATION),
                                Channel("acc2", Quantity.ACCELERATION)))
    with pytest.raises(ChannelError, match=r"test_rec\.uff.*no force"):
        estimate_frf(record)


def test_dead_force_channel(rng):
    record = _tiny_record(rng, (Channel("force", Quantity.FORCE),
                                Channel("acc1", Quantity.ACCELERATION)))
    samples = np.array(record.samples)
    samples[0] = 1.5
    dead = Record(samples, FS, record.channels, source=record.source)
    with pytest.raises(ChannelError, match=r"test_rec\.uff: channel 'force'.*dead"):
        estimate_frf(dead, nperseg=512)


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"nperseg": 512, "df": 16.0}, ValueError, "not both"),
        ({"nperseg": 8192}, InputFileError, r"test_rec\.uff.*shorter than one segment"),
        ({"estimator": "H3"}, ValueError, "estimator"),
        ({"inputs": ["acc1"]}, ChannelError, "'acc1'.*force or moment"),
        ({"outputs": ["force"]}, ChannelError, "'force'.*motion"),
        ({"outputs": ["acc1", "disp1"]}, ChannelError, "'disp1'.*mix"),
        ({"outputs": ["nope"]}, ChannelError, "'nope'.*no such channel"),
    ],
)
def test_bad_requests(kwargs, error, match, rng):
    record = _tiny_record(rng, (Channel("force", Quantity.FORCE),
                                Channel("acc1", Quantity.ACCELERATION),
                                Channel("disp1", Quantity.DISPLACEMENT)))
    kwargs = {"nperseg": 512, "outputs": ["acc1"], **kwargs}
    with pytest.raises(error, match=match):
        estimate_frf(record, **kwargs)


def test_h2_with_more_inputs_than_outputs_is_refused(rng):
    record = _tiny_record(rng, (Channel("f1", Quantity.FORCE), Channel("f2", Quantity.FORCE),
                                Channel("acc1", Quantity.ACCELERATION)))
    with pytest.raises(ValueError, match="at least as many outputs"):
        estimate_frf(record, estimator="H2", nperseg=512)


def test_progress_callback(rng):
    record = random_record(MODEL, fs=FS, duration=4.0, rng=rng)
    calls = []
    frf = estimate_frf(record, nperseg=1024, block_samples=4096,
                       progress=lambda done, total: calls.append((done, total)))
    assert calls[-1] == (frf.n_averages, frf.n_averages)
    assert len(calls) >= 4


def _owned_read_only(array: np.ndarray, *foreign: np.ndarray) -> bool:
    """Read-only, no writeable array behind it, and sharing no memory with ``foreign``."""
    base = array
    while isinstance(base, np.ndarray):
        if base.flags.writeable:
            return False
        base = base.base
    return not any(np.shares_memory(array, other) for other in foreign)


def test_estimate_equals_spectra_then_frf_and_every_array_is_frozen(rng):
    """estimate_frf is cross_spectra then frf_from_spectra, to the bit; the public path
    leaves the spectra it is given untouched, and every array of the spectra and of the FRF
    is read-only, owned (no writeable array behind it) and not a view of the record's
    samples or of the spectra's arrays."""
    record = random_record(MODEL, fs=FS, duration=4.0, band=BAND,
                           response_noise=Noise(snr_db=30.0), rng=rng)
    frf = estimate_frf(record, nperseg=1024)
    spectra = cross_spectra(record, ["force"], ["acc1"], nperseg=1024)
    gfx, gxx = spectra.gfx.copy(), spectra.gxx.copy()
    two_step = frf_from_spectra(spectra)
    np.testing.assert_array_equal(spectra.gfx, gfx)
    np.testing.assert_array_equal(spectra.gxx, gxx)
    np.testing.assert_array_equal(frf.values, two_step.values)
    np.testing.assert_array_equal(frf.coherence, two_step.coherence)
    samples = record.samples
    for array in (spectra.freq, spectra.gff, spectra.gfx, spectra.gxx):
        assert _owned_read_only(array, samples)
    for result in (frf, two_step):
        for array in (result.freq, result.values, result.coherence):
            assert _owned_read_only(array, samples, spectra.freq, spectra.gff, spectra.gfx,
                                    spectra.gxx)


@pytest.mark.parametrize("estimator", ["H1", "H2", "Hv"])
def test_every_estimator_with_several_inputs_returns_frozen_arrays(estimator, rng):
    model = ModalModel(f_n=[800.0, 2000.0], zeta=[0.02, 0.03],
                       modal_constants=np.array([[[0.4, 0.2], [0.2, 0.1], [0.3, -0.1]],
                                                 [[0.3, -0.2], [-0.2, 0.5], [0.1, 0.1]]]))
    record = random_record(model, fs=FS, duration=4.0, rng=rng)
    frf = estimate_frf(record, estimator=estimator, nperseg=1024)
    for array in (frf.freq, frf.values, frf.coherence):
        assert _owned_read_only(array, record.samples)


def test_one_input_coherence_equals_the_formula():
    """|Gfx|^2 / (Gff Gxx) with an unexcited line and an output without power both 0."""
    import modalid.estimate as estimate

    rng = np.random.default_rng(5)
    n_out, n_freq = 5, 64
    gff = (rng.random(n_freq) + 0.5).astype(complex)[None, None, :]
    gff[0, 0, 7] = 0.0  # unexcited line
    gfx = rng.standard_normal((1, n_out, n_freq)) + 1j * rng.standard_normal((1, n_out, n_freq))
    gxx = np.abs(gfx[0]) ** 2 / gff[0, 0].real.clip(0.5) * (1.0 + rng.random((n_out, n_freq)))
    gxx[3] = 0.0  # an output without power
    with np.errstate(divide="ignore", invalid="ignore"):
        want = np.abs(gfx[0]) ** 2 / (gff[0, 0].real * gxx)
    want[:, 7] = 0.0
    want[3] = 0.0
    excited = estimate._excited_lines(gff)
    h1 = estimate._h1(gff, gfx, excited)
    got = estimate._coherence(gff, gfx, gxx, h1, excited)
    np.testing.assert_allclose(got, want, rtol=1e-13, atol=0)
