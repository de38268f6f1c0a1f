"""Impact tests against known truth: synthetic hammer records whose exact FRF is known.

The model has two modes (200 Hz, zeta 0.02 and 520 Hz, zeta 0.015) sampled at 4096 Hz with
one hit per second: the slowest decay, exp(-zeta omega_n t) = exp(-25.1 t), is 2e-11 of its
start at the end of a frame, so a frame holds the whole response and the DFT of one frame
gives ``X_k = H(f_k) F_k`` to the generator's accuracy (1e-11 of max |H|, measured on a raw
frame). The Gaussian pulse (width 3 / fs) is 20 dB down at 466 Hz: that is the band the
FRF is compared in (above it the force spectrum sinks towards rounding).
"""

import numpy as np
import pytest

from modalid.errors import ImpactError
from modalid.estimate import estimate_impact_frf
from modalid.identify import fit_mode
from modalid.impact import ImpactSettings, find_hits, impact_spectra, is_impulsive
from modalid.synth import ModalModel, Noise, impact_record, random_record

FS = 4096.0
SEGMENT = 4096
MODEL = ModalModel.from_stiffness([200.0, 520.0], [0.02, 0.015], [1e6, 3e6])
FORCE_BAND = 466.0  # [Hz] the pulse's -20 dB frequency: 2.146 / (2 pi 3 / fs)


def _record(n=6, seed=1, **faults):
    return impact_record(MODEL, fs=FS, n_impacts=n, rng=seed, segment_samples=SEGMENT,
                         pretrigger=0.02, **faults)


def _exact(freq, sigma=0.0):
    """Exact accelerance at ``omega - j sigma`` (sigma: the exponential window's rate)."""
    omega = 2 * np.pi * np.asarray(freq) - 1j * sigma
    wn = MODEL.omega_n[:, None]
    receptance = np.einsum("roi,rk->oik", MODEL.modal_constants,
                           1 / (wn**2 - omega**2 + 2j * MODEL.zeta[:, None] * wn * omega))
    return receptance * (1j * omega) ** 2


def _error(frf, sigma=0.0):
    """Largest |H - H_exact| over 0 < f <= FORCE_BAND, relative to max |H_exact|."""
    exact = _exact(frf.freq, sigma)
    band = (frf.freq > 0) & (frf.freq <= FORCE_BAND)
    return float(np.abs(frf.values - exact)[..., band].max() / np.abs(exact).max())


def test_h1_over_clean_hits_equals_the_exact_frf():
    # tolerance 1e-5 of max |H|: the pre-trigger baseline holds the pulse's foot 5.6 widths
    # ahead of its peak (<= 1.5e-7 of the peak), which over a force window of ~17 widths
    # moves F by <= 1e-6 of its low-frequency value, 1e-5 at the -20 dB edge of the band
    frf, impact = estimate_impact_frf(_record())
    assert impact.n_used == 6 and frf.n_averages == 6
    assert all(hit.accepted for hit in impact.hits)
    assert impact.decay_rate == 0.0 and frf.window_decay_rate == 0.0
    assert _error(frf) < 1e-5
    assert frf.source.settings["impact"]["hits_used"] == 6


def test_exponential_window_gives_the_frf_at_the_shifted_frequency():
    # exp(-sigma t) on force and response: the windowed FRF is H(omega - j sigma) exactly
    frf, impact = estimate_impact_frf(_record(3), settings=ImpactSettings(decay_rate=10.0))
    assert frf.window_decay_rate == 10.0 == impact.decay_rate
    assert _error(frf, sigma=10.0) < 1e-5
    assert _error(frf) > 1e-2  # and not the unshifted one: the window's damping is real


def test_noisy_hits_stay_within_the_statistical_bound():
    # white response noise of rms s: H1 - H = sum conj(F) N / sum |F|^2 per line, a complex
    # Gaussian of variance n s^2 / sum |F_k|^2 (n samples per frame); |error| > 5 std has
    # probability exp(-25) per line
    clean = _record(8)
    sigma_n = 1e-3 * float(np.max(np.abs(clean.signal("acc1"))))
    noisy = _record(8, response_noise=Noise(rms=sigma_n))
    frf, impact = estimate_impact_frf(noisy)
    assert impact.n_used == 8 and impact.decay_rate == 0.0
    n = impact.spectra.settings.nperseg
    power = np.zeros(n // 2 + 1)
    for hit in impact.hits:
        frame = clean.signal("force")[hit.start:hit.start + n]
        power += np.abs(np.fft.rfft(frame)) ** 2
    std = np.sqrt(n * sigma_n**2 / power)
    band = (frf.freq > 0) & (frf.freq <= FORCE_BAND)
    error = np.abs(frf.values[0, 0] - _exact(frf.freq)[0, 0])
    assert np.all(error[band] < 5 * std[band])
    assert np.median(error[band] / std[band]) > 0.1  # the bound is not vacuous


def test_each_fault_is_rejected_and_no_clean_hit_is():
    record = _record(8, double_hits=[(2, 0.004, 0.3)], hit_scale={5: 2.0}, force_range=150.0)
    frf, impact = estimate_impact_frf(record)
    reasons = {hit.number: hit.reasons for hit in impact.hits}
    assert len(impact.hits) == 8  # the rebound is part of hit 3, not a hit of its own
    assert "double hit" in reasons[3][0]
    assert "force 'force' overload" in reasons[6][0]
    assert all(not reasons[k] for k in (1, 2, 4, 5, 7, 8))
    assert impact.n_used == 6 and frf.n_averages == 6
    assert _error(frf) < 1e-5  # the faults are out of the average


def test_response_overload_against_a_given_range():
    record = _record(4, hit_scale={1: 3.0})
    peak = float(np.max(np.abs(record.signal("acc1")[SEGMENT:2 * SEGMENT])))
    settings = ImpactSettings(response_range=0.9 * peak)
    impact = impact_spectra([record], "force", ["acc1"], settings)
    assert ["response 'acc1' overload" in " ".join(h.reasons) for h in impact.hits] == [
        False, True, False, False]


def test_keep_rejected_averages_them_and_keeps_the_reasons():
    record = _record(4, double_hits=[(1, 0.004, 0.3)])
    frf, impact = estimate_impact_frf(record, settings=ImpactSettings(keep_rejected=True))
    assert frf.n_averages == 4 and impact.hits[1].used and not impact.hits[1].accepted
    assert impact.hits[1].reasons


def test_response_not_decayed_gets_an_exponential_window_or_is_rejected():
    short = ImpactSettings(frame_samples=512)  # 0.125 s: exp(-25.1 * 0.125) = 4 %
    frf, impact = estimate_impact_frf(_record(3), settings=short)
    sigma = -np.log(0.01) * FS / 511
    assert impact.decay_rate == pytest.approx(sigma)
    assert "exponential window added" in impact.notes[0]
    assert all(hit.accepted for hit in impact.hits)
    assert frf.window_decay_rate == pytest.approx(sigma)
    never = ImpactSettings(frame_samples=512, decay_rate=0.0)
    with pytest.raises(ImpactError, match="response not decayed"):
        estimate_impact_frf(_record(3), settings=never)


def test_pulse_too_wide_for_the_band():
    inside = ImpactSettings(band=(0.0, 400.0))
    assert all(h.accepted for h in impact_spectra([_record(2)], "force", ["acc1"], inside).hits)
    with pytest.raises(ImpactError, match="every hit was rejected.*pulse too wide.*467"):
        impact_spectra([_record(2)], "force", ["acc1"], ImpactSettings(band=(0.0, 800.0)))


def test_a_frame_past_the_record_end_is_truncated():
    impact = impact_spectra([_record(3)], "force", ["acc1"],
                            ImpactSettings(frame_samples=SEGMENT))
    assert [bool(h.reasons) for h in impact.hits] == [False, False, True]
    assert "truncated" in impact.hits[2].reasons[0]


def test_baseline_removal_restores_the_frf_and_zeta():
    clean = fit_mode(estimate_impact_frf(_record(4, seed=2))[0], (150, 260), method="sdof")
    drifting = _record(4, seed=2, force_offset=3.0, force_drift=2.0)
    removed, _ = estimate_impact_frf(drifting)
    kept, _ = estimate_impact_frf(drifting, settings=ImpactSettings(remove_baseline=False))
    # the removed baseline is the pre-trigger mean: the drift within one force window
    # (2 N/s over 6 ms) is what is left, 1e-4 of the 100 N peak
    assert _error(removed) < 1e-3
    assert _error(kept) > 1e-2  # the offset and drift inside the force window bias F
    zeta = fit_mode(removed, (150, 260), method="sdof").zeta
    assert zeta == pytest.approx(clean.zeta, rel=1e-3)


def test_one_hit_has_no_coherence():
    frf, _ = estimate_impact_frf(_record(1))
    assert frf.n_averages == 1 and frf.coherence is None
    frf, _ = estimate_impact_frf(_record(2))
    assert frf.coherence is not None


def test_several_records_are_averaged():
    frf, impact = estimate_impact_frf([_record(2, seed=1), _record(3, seed=2)])
    assert frf.n_averages == 5 and {h.record for h in impact.hits} == {0, 1}
    assert _error(frf) < 1e-5


def test_impulsive_detection():
    assert is_impulsive(_record(2).signal("force"))
    random = random_record(MODEL, fs=FS, duration=2.0, rng=1)
    assert not is_impulsive(random.signal("force"))


def test_no_hit_above_the_trigger():
    with pytest.raises(ImpactError, match="no hit above the trigger level 500 N"):
        find_hits(_record(2), "force", ImpactSettings(trigger_level=500.0))


def test_records_of_different_rates_are_refused():
    other = impact_record(MODEL, fs=2 * FS, n_impacts=1, rng=1, segment_samples=2 * SEGMENT)
    with pytest.raises(ImpactError, match="sampling rate 8192 Hz differs"):
        impact_spectra([_record(1), other], "force", ["acc1"])


@pytest.mark.parametrize(("field", "value"), [("trigger", 1.5), ("pretrigger", -1.0),
                                              ("frame_samples", 1), ("band", (5.0, 1.0)),
                                              ("decay_rate", float("nan"))])
def test_settings_out_of_range(field, value):
    with pytest.raises(ValueError, match=field):
        ImpactSettings(**{field: value})


def test_hits_of_different_lengths_need_a_frame_length():
    short = impact_record(MODEL, fs=FS, n_impacts=1, rng=2, segment_samples=2048,
                          pretrigger=0.02)
    with pytest.raises(ImpactError, match="hits of different lengths.*4096.*2048"):
        impact_spectra([_record(1), short], "force", ["acc1"])
    framed = impact_spectra([_record(1), short], "force", ["acc1"],
                            ImpactSettings(frame_samples=1900))
    assert framed.n_used == 2


def _shaped(pulse):
    """A record of two hits of the given pulse shape (samples) with a decaying response."""
    from modalid.records import Channel, Record
    from modalid.units import Quantity

    n, start = 4096, 82
    force = np.zeros(2 * n)
    response = np.zeros(2 * n)
    t = np.arange(n - start) / FS
    for k in range(2):
        force[k * n + start:k * n + start + pulse.size] = 100.0 * pulse
        response[k * n + start:(k + 1) * n] = np.exp(-25.0 * t) * np.sin(2 * np.pi * 200 * t)
    return Record(samples=np.vstack([force, response]), fs=FS,
                  channels=(Channel("force", Quantity.FORCE),
                            Channel("acc1", Quantity.ACCELERATION)))


@pytest.mark.parametrize(("name", "pulse"), [
    ("half sine", np.sin(np.pi * np.arange(1, 12) / 12)),
    ("t exp(-t / tau)", (lambda t: t / 3 * np.exp(1 - t / 3))(np.arange(40.0))),
    ("gaussian", np.exp(-0.5 * ((np.arange(40.0) - 20) / 3) ** 2)),
])
def test_single_pulses_of_any_usual_shape_are_not_double_hits(name, pulse):
    impact = impact_spectra([_shaped(pulse)], "force", ["acc1"])
    assert all(h.accepted for h in impact.hits), impact.hits[0].reasons


def test_a_rebound_merged_with_the_pulse_is_a_double_hit():
    # a 25 % rebound 2.7 widths after the peak: no dip between, the force never rises again
    k = np.arange(60.0)
    merged = np.exp(-0.5 * ((k - 20) / 3) ** 2) + 0.25 * np.exp(-0.5 * ((k - 28) / 3) ** 2)
    assert np.all(np.diff(merged[20:]) < 0)  # falling all the way: no second rise to see
    impact = impact_spectra([_shaped(merged / merged.max())], "force", ["acc1"],
                            ImpactSettings(keep_rejected=True))
    assert all("double hit: the force's fall slows" in h.reasons[0] for h in impact.hits)


@pytest.mark.parametrize("width", [3, 6, 10])
def test_force_noise_of_one_percent_makes_no_double_hit(width):
    # 1 N rms on 100 N pulses: the slope jitters by 1.4 N per sample, which the merged-rebound
    # rule discounts (5 standard deviations of the jitter at rest)
    record = _record(8, seed=5, pulse_width=width / FS, force_noise=Noise(rms=1.0))
    impact = impact_spectra([record], "force", ["acc1"], ImpactSettings(keep_rejected=True))
    assert all(h.accepted for h in impact.hits), impact.hits[0].reasons
