"""Sampling of the steady-state milling response: the range error bound of docs/milling.md."""

import numpy as np
import pytest

from hexvib.configurations import PAPER_CONFIGURATIONS
from hexvib.dynamics import PlatformDynamics
from hexvib.milling import paper_condition
from hexvib.spindle import (
    SAMPLING_RTOL,
    _ranges,
    _samples_needed,
    steady_state_response,
    sweep_spindle_speed,
)

N_REFERENCE = 400  # harmonics of the reference series
DENSE = 1 << 17  # samples a period for the reference: pi^2 k^2 / (2 N^2) < 5e-5 at k = 400
RTOL_DOCS = 0.02  # docs/milling.md: range within 2 % of the 400-harmonic reference


def dense_range(harmonics, n_samples=DENSE):
    """Peak-to-peak of Re sum_k X_k exp(j k w t) (harmonics (6, K+1)) on a fine grid."""
    spectrum = np.zeros((harmonics.shape[0], n_samples // 2 + 1), dtype=complex)
    spectrum[:, :harmonics.shape[1]] = harmonics
    spectrum[:, 1:harmonics.shape[1]] *= 0.5
    spectrum[:, 0] = spectrum[:, 0].real
    return np.ptp(np.fft.irfft(spectrum, n=n_samples, axis=-1) * n_samples, axis=-1)


@pytest.fixture(scope="module")
def dynamics():
    return {c.number: PlatformDynamics.from_configuration(c) for c in PAPER_CONFIGURATIONS}


# config 1 at 1505 rpm and config 3 at 777 rpm: u_z rings at the 12th / 18th harmonic while
# its strongest harmonic is the 2nd; config 6 at 1505 rpm (the 9.6 mm roughing case), config 2
# at 300 rpm (K = 50 harmonics) and config 4 at a k = 2 resonance of its z mode
CASES = [(1, 1505.0), (3, 777.0), (6, 1505.0), (2, 300.0), (4, None)]


@pytest.mark.parametrize(("number", "speed"), CASES)
@pytest.mark.parametrize(("operation", "direction"), [("roughing", "up"), ("finishing", "down")])
def test_range_within_docs_bound_of_400_harmonic_reference(dynamics, number, speed,
                                                           operation, direction):
    platform = dynamics[number]
    cut = paper_condition(operation, direction)
    if speed is None:
        f_z = platform.f_d[2]
        speed = 60 * f_z / (2 * cut.n_teeth)
    response = steady_state_response(platform, cut, speed)
    reference = steady_state_response(platform, cut, speed, n_harmonics=N_REFERENCE)
    exact = dense_range(reference.harmonics)
    np.testing.assert_allclose(response.peak_to_peak, exact, rtol=RTOL_DOCS)
    # sampling alone: the samples lie on the series, so the range is never over-read, and
    # the bound of _samples_needed keeps the under-read below SAMPLING_RTOL of it
    own = dense_range(response.harmonics)
    assert np.all(response.peak_to_peak <= own * (1 + 1e-12))
    assert np.all(response.peak_to_peak >= own * (1 - SAMPLING_RTOL))


def test_cases_are_hard_for_64_samples_from_the_dominant_harmonic(dynamics):
    # the former rule (>= 64 samples, 16 per cycle of the dominant harmonic: 64 and 128 here)
    # under-read u_z by 4.0 % and 2.4 %, beyond the documented 2 %: the cases above can fail
    cut = paper_condition("roughing", "up")
    for number, speed, n_samples, under in ((1, 1505.0, 64, 0.035), (3, 777.0, 128, 0.02)):
        response = steady_state_response(dynamics[number], cut, speed)
        coarse = dense_range(response.harmonics, n_samples=n_samples)
        assert coarse[2] < (1 - under) * dense_range(response.harmonics)[2]


@pytest.mark.parametrize("order", [1, 2, 5, 12, 29, 64])
def test_bound_holds_for_a_single_harmonic_peaking_between_samples(order):
    # x = cos(k w t + phase) sampled N times a period hits the phases 2 pi g j / N + phase,
    # g = gcd(k, N); a peak at t = T / (2 N) is missed by pi g / N in phase, so the range is
    # under-read by 1 - cos(pi g / N); the worst phase for any k is 1 - cos(pi k / N)
    harmonics = np.zeros((order + 1, 1, 6), dtype=complex)
    harmonics[order, 0, :] = 1.0
    n_samples = int(_samples_needed(harmonics)[0])
    # peak of cos(k w t + phase) at t = T / (2 N): half-way between the first two samples
    harmonics[order, 0, :] = np.exp(-1j * np.pi * order / n_samples)
    assert int(_samples_needed(harmonics)[0]) == n_samples
    sampled = _ranges(harmonics)[0]
    under_read = 1 - np.cos(np.pi * np.gcd(order, n_samples) / n_samples)
    np.testing.assert_allclose(sampled, 2 * (1 - under_read), rtol=1e-9)
    assert 1 - np.cos(np.pi * order / n_samples) <= SAMPLING_RTOL


def test_sweep_uses_the_same_bound(dynamics):
    cut = paper_condition("roughing", "up")
    speeds = np.array([777.0, 1505.0])
    sweep = sweep_spindle_speed([dynamics[1], dynamics[3]], cut, speeds, add_resonances=False)
    for c, number in enumerate((1, 3)):
        for s, speed in enumerate(speeds):
            single = steady_state_response(dynamics[number], cut, speed)
            # both are within the bound of the exact range (the sweep may keep more harmonics)
            np.testing.assert_allclose(sweep.peak_to_peak[c, 0, :, s], single.peak_to_peak,
                                       rtol=SAMPLING_RTOL)


def test_bound_holds_for_a_square_wave():
    # the square wave has the largest |X_k| / range (4 / pi / 2 = 2 / pi), the ratio the bound
    # of _samples_needed assumes; its truncated series, at any phase, keeps the under-read
    # below SAMPLING_RTOL
    orders = np.arange(32)
    for phase in (0.0, 0.3, 1.1):
        series = np.where(orders % 2 == 1, 4 / (np.pi * np.maximum(orders, 1)), 0.0)
        harmonics = (series * np.exp(1j * phase * orders)).astype(complex)
        sampled = _ranges(np.repeat(harmonics[:, None, None], 6, axis=2))[0]
        exact = dense_range(np.repeat(harmonics[None], 6, axis=0))
        assert np.all(sampled >= exact * (1 - SAMPLING_RTOL))
        assert np.all(sampled <= exact * (1 + 1e-12))
