"""Welch spectral matrices of modalid.spectral against scipy.signal and exact identities."""

import itertools
import tracemalloc
from collections.abc import Iterator

import numpy as np
import pytest
import scipy.signal

from modalid._welch import reference_cross_spectra
from modalid.errors import ChannelError, InputFileError
from modalid.records import Channel, Record, Source
from modalid.spectral import (
    ForceExponentialWindow,
    cross_spectra,
    welch_settings,
)
from modalid.units import Quantity

FS = 1024.0
# float64 Welch sums of a few hundred segments: scipy and we round differently at 1e-15
# of the largest value; 1e-12 is far below any physical effect and far above rounding.
RTOL_SCIPY = 1e-12


def _record(samples: np.ndarray, n_in: int = 1, path: str | None = None) -> Record:
    channels = tuple(Channel(f"f{i}", Quantity.FORCE) for i in range(n_in)) + tuple(
        Channel(f"a{o}", Quantity.ACCELERATION) for o in range(samples.shape[0] - n_in)
    )
    source = None if path is None else Source(path=path)
    return Record(samples, FS, channels, source=source)


def _close(actual: np.ndarray, expected: np.ndarray, rtol: float = RTOL_SCIPY) -> bool:
    return bool(np.max(np.abs(actual - expected)) <= rtol * np.max(np.abs(expected)))


class StreamedRecord:
    """A RecordLike whose blocks come from a generator with sizes of its own choosing."""

    def __init__(self, samples: np.ndarray, sizes: list[int]) -> None:
        self._samples = samples
        self._sizes = sizes
        self.channels = _record(samples).channels
        self.fs = FS
        self.n_samples = samples.shape[1]

    def blocks(self, n: int) -> Iterator[np.ndarray]:
        start, k = 0, 0
        buffer = np.empty((self._samples.shape[0], max(self._sizes)))
        while start < self.n_samples:
            size = self._sizes[k % len(self._sizes)]
            block = buffer[:, : min(size, self.n_samples - start)]
            block[:] = self._samples[:, start : start + block.shape[1]]  # buffer reused
            yield block
            start += block.shape[1]
            k += 1


@pytest.fixture
def signals(rng) -> np.ndarray:
    """A force and three responses with offsets (so detrending matters), 40 s at 1 kHz."""
    n = 40960
    force = rng.standard_normal(n)
    responses = np.vstack([
        np.convolve(force, rng.standard_normal(16), mode="same") + rng.standard_normal(n)
        for _ in range(3)
    ])
    return np.vstack([force, responses]) + np.array([[0.5], [2.0], [-3.0], [10.0]])


@pytest.mark.parametrize(
    ("window", "nperseg", "overlap", "detrend"),
    [
        ("hann", 256, 0.5, "constant"),
        ("hann", 255, 0.5, "constant"),  # odd length: no Nyquist line
        ("hann", 512, 0.75, "constant"),
        ("hann", 256, 0.3, "none"),  # hop does not divide the segment
        ("rect", 256, 0.0, "constant"),
        ("boxcar", 300, 0.5, "none"),
    ],
)
def test_matches_scipy_csd_and_welch(signals, window, nperseg, overlap, detrend):
    record = _record(signals)
    spectra = cross_spectra(record, ["f0"], ["a0", "a1", "a2"], window=window,
                            nperseg=nperseg, overlap=overlap, detrend=detrend)
    kwargs = {"fs": FS, "window": "boxcar" if window == "rect" else window,
              "nperseg": nperseg, "noverlap": int(overlap * nperseg),
              "detrend": False if detrend == "none" else detrend}
    freq, pff = scipy.signal.welch(signals[0], **kwargs)
    _, pfx = scipy.signal.csd(signals[0], signals[1:], **kwargs)
    _, pxx = scipy.signal.welch(signals[1:], **kwargs)
    assert np.allclose(spectra.freq, freq, rtol=0, atol=1e-12)
    assert _close(spectra.gff[0, 0], pff)
    assert _close(spectra.gfx[0], pfx)  # csd(f, x) = E[conj(F) X]: the convention of H1
    assert _close(spectra.gxx, pxx)
    step = nperseg - int(overlap * nperseg)
    assert spectra.n_averages == (signals.shape[1] - nperseg) // step + 1


def test_conjugation_of_a_pure_delay(rng):
    # x(t) = f(t - tau) has X = F exp(-j omega tau): gfx = E[conj(F) X] has phase -omega tau
    delay = 3
    force = rng.standard_normal(32768 + delay)
    samples = np.vstack([force[delay:], force[:-delay]])
    spectra = cross_spectra(_record(samples), ["f0"], ["a0"], nperseg=1024)
    lines = slice(1, 100)
    expected = -2 * np.pi * spectra.freq[lines] * delay / FS
    assert np.allclose(np.angle(spectra.gfx[0, 0, lines]), expected, atol=0.05)


def test_multiple_inputs_and_output_cross_matrix(rng):
    samples = rng.standard_normal((5, 20000))
    record = _record(samples, n_in=2)
    spectra = cross_spectra(record, ["f0", "f1"], ["a0", "a1", "a2"], nperseg=256,
                            output_cross=True)
    _, g01 = scipy.signal.csd(samples[0], samples[1], fs=FS, nperseg=256)
    _, g12 = scipy.signal.csd(samples[3], samples[4], fs=FS, nperseg=256)
    _, g1x = scipy.signal.csd(samples[1], samples[2:], fs=FS, nperseg=256)
    assert _close(spectra.gff[0, 1], g01)
    assert _close(spectra.gff[1, 0], np.conj(g01))  # Hermitian
    assert _close(spectra.gfx[1], g1x)
    assert _close(spectra.gxx_full[1, 2], g12)
    assert _close(np.einsum("ooF->oF", spectra.gxx_full).real, spectra.gxx)


@pytest.mark.parametrize("block_samples", [None, 1000, 777, 255, 7])
@pytest.mark.parametrize("workers", [1, 2])
def test_blockwise_equals_one_shot(signals, block_samples, workers):
    record = _record(signals)
    names = (["f0"], ["a0", "a1", "a2"])
    one_shot = cross_spectra(record, *names, nperseg=256, block_samples=signals.shape[1],
                             workers=1)
    blockwise = cross_spectra(record, *names, nperseg=256, block_samples=block_samples,
                              workers=workers)
    # same segments, summed in another grouping: rounding only (1e-16), bound 1e-12
    for name in ("gff", "gfx", "gxx"):
        assert _close(getattr(blockwise, name), getattr(one_shot, name), rtol=1e-12), name


def test_generator_backed_record_with_reused_buffer(signals):
    streamed = StreamedRecord(signals, sizes=[1000, 3, 4096, 517])
    expected = cross_spectra(_record(signals), ["f0"], ["a0", "a1", "a2"], nperseg=512)
    actual = cross_spectra(streamed, ["f0"], ["a0", "a1", "a2"], nperseg=512, workers=2)
    assert _close(actual.gfx, expected.gfx, rtol=1e-12)
    assert _close(actual.gxx, expected.gxx, rtol=1e-12)


class SyntheticStream:
    """A long RecordLike that makes its blocks on the fly (nothing stored)."""

    def __init__(self, n_channels: int, n_samples: int) -> None:
        self.channels = _record(np.zeros((n_channels, 2))).channels
        self.fs = FS
        self.n_samples = n_samples

    def blocks(self, n: int) -> Iterator[np.ndarray]:
        rng = np.random.default_rng(0)
        for start in range(0, self.n_samples, n):
            yield rng.standard_normal((len(self.channels), min(n, self.n_samples - start)))


def test_memory_is_bounded_and_independent_of_record_length():
    peaks = []
    for n_samples in (1 << 18, 1 << 21):
        stream = SyntheticStream(9, n_samples)
        tracemalloc.start()
        cross_spectra(stream, ["f0"], [f"a{o}" for o in range(8)], nperseg=1024,
                      block_samples=8192)
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
    # 8x longer record (150 MB streamed): same working set; 10 % covers allocator noise
    assert peaks[1] < 1.1 * peaks[0]
    # blocks of 0.6 MB, per-worker scratch of ~2.5 MB and sums of 0.3 MB: well below 10 MB,
    # while the streamed record holds 150 MB
    assert peaks[1] < 10e6


def test_force_exponential_window_and_decay_rate():
    settings = welch_settings(FS, 4096, window="force-exponential", nperseg=1024)
    w_in, w_out = settings.windows()
    assert w_out[0] == 1.0
    assert w_out[-1] == pytest.approx(0.01, rel=1e-12)  # default end value
    assert settings.decay_rate == pytest.approx(-np.log(0.01) * FS / 1023, rel=1e-12)
    assert np.all(w_in[51:] == 0.0)  # force window: 5 % of the segment
    assert np.allclose(w_in[:51], w_out[:51])  # times the exponential
    assert settings.noverlap == 0
    assert settings.detrend == "none"
    custom = welch_settings(
        FS, 4096, window=ForceExponentialWindow(decay_rate=8.0, force_duration=0.01),
        nperseg=1024,
    )
    assert custom.decay_rate == 8.0
    assert custom.force_samples == 10


def test_settings_from_df_and_defaults():
    settings = welch_settings(16384.0, 16384 * 10, df=2.0)
    assert settings.nperseg == 8192
    assert settings.df == 2.0
    assert settings.noverlap == 4096
    assert settings.window == "hann"
    assert welch_settings(16384.0, 16384 * 10).nperseg == 16384  # df = 1 Hz default
    assert welch_settings(16384.0, 16384).nperseg == 2048  # >= 8 segments
    assert welch_settings(FS, 4096, window="rect", nperseg=512).noverlap == 0
    assert welch_settings(FS, 100000, nperseg=256, n_averages=10).n_segments == 10


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"nperseg": 256, "df": 4.0}, ValueError, "not both"),
        ({"nperseg": 8192}, InputFileError, "shorter than one segment"),
        ({"window": "hamming"}, ValueError, "unknown window"),
        ({"overlap": 1.0}, ValueError, "overlap"),
        ({"n_averages": 0}, ValueError, "n_averages"),
    ],
)
def test_bad_settings(kwargs, error, match):
    with pytest.raises(error, match=match):
        welch_settings(FS, 4096, path="rec.uff", **kwargs)


def test_short_record_error_names_the_file(rng):
    record = _record(rng.standard_normal((2, 500)), path="short.uff")
    with pytest.raises(InputFileError, match=r"short\.uff"):
        cross_spectra(record, ["f0"], ["a0"], nperseg=1024)


def test_dead_and_non_finite_channels(rng):
    samples = rng.standard_normal((3, 4096))
    samples[1] = 0.25
    with pytest.raises(ChannelError, match=r"'a0'.*dead"):
        cross_spectra(_record(samples, path="x.csv"), ["f0"], ["a0", "a1"], nperseg=256)
    samples = rng.standard_normal((3, 4096))
    samples[2, 1000] = np.nan
    with pytest.raises(ChannelError, match=r"x\.csv: channel 'a1'.*NaN"):
        cross_spectra(_record(samples, path="x.csv"), ["f0"], ["a0", "a1"], nperseg=256)
    with pytest.raises(ChannelError, match=r"'nope'"):
        cross_spectra(_record(samples), ["nope"], ["a0"], nperseg=256)


@pytest.mark.parametrize("block_samples", [5000, 100])
def test_progress_reports_segments(signals, block_samples):
    """Progress after each block that completes segments (blocks of 100 samples complete
    one only every 128 samples): always more done, ending at the total."""
    calls = []
    spectra = cross_spectra(_record(signals), ["f0"], ["a0"], nperseg=256,
                            block_samples=block_samples,
                            progress=lambda done, total: calls.append((done, total)))
    assert calls[-1] == (spectra.n_averages, spectra.n_averages)
    assert all(b[0] > a[0] for a, b in itertools.pairwise(calls))
    assert len(calls) > 1


def test_average_spectra_weights_by_segment_count(signals):
    from modalid.spectral import average_spectra

    long = cross_spectra(_record(signals[:, :20480]), ["f0"], ["a0"], nperseg=256)
    short = cross_spectra(_record(signals[:, 20480:25600]), ["f0"], ["a0"], nperseg=256)
    mean = average_spectra([long, short])
    n1, n2 = long.n_averages, short.n_averages
    assert mean.n_averages == n1 + n2
    expected = (n1 * long.gfx + n2 * short.gfx) / (n1 + n2)
    assert _close(mean.gfx, expected, rtol=1e-14)  # a weighted mean: rounding only
    other = cross_spectra(_record(signals[:, :20480]), ["f0"], ["a0"], nperseg=512)
    with pytest.raises(ValueError, match="share"):
        average_spectra([long, other])


@pytest.mark.parametrize("workers", [2, 3])
def test_split_by_outputs_does_not_depend_on_workers(signals, workers):
    """One input, at least one output per worker: the outputs are split over the workers,
    each output summed over the same segments in the same order, so the result is the
    one-worker result to the bit."""
    record = _record(signals)
    names = (["f0"], ["a0", "a1", "a2"])
    expected = cross_spectra(record, *names, nperseg=256, workers=1)
    actual = cross_spectra(record, *names, nperseg=256, workers=workers)
    for name in ("gff", "gfx", "gxx"):
        np.testing.assert_array_equal(getattr(actual, name), getattr(expected, name))


@pytest.mark.parametrize(
    ("kwargs", "inputs", "outputs"),
    [
        ({"nperseg": 256}, ["f0"], ["a0", "a1", "a2"]),
        ({"nperseg": 255, "overlap": 0.3}, ["f0"], ["a2", "a0"]),  # odd, hop not dividing
        ({"nperseg": 300, "window": "rect", "detrend": "none"}, ["f0"], ["a1"]),
        ({"nperseg": 256, "window": "force-exponential"}, ["f0"], ["a0", "a1", "a2"]),
        ({"nperseg": 128, "n_averages": 50}, ["f0"], ["a0", "a1"]),
        ({"nperseg": 256, "output_cross": True}, ["a1", "f0"], ["a2", "a0"]),  # 2 inputs
    ],
)
@pytest.mark.parametrize(("block_samples", "workers"), [(None, 1), (None, 2), (777, 2), (7, 3)])
def test_engine_equals_the_one_shot_reference(signals, kwargs, inputs, outputs, block_samples,
                                              workers):
    """The blockwise, tiled, threaded engine against the plain one-shot Welch estimate
    (every segment at once): the same sums in another grouping, so rounding only (1e-16 of
    the largest value; bound 1e-12), on every line and every matrix."""
    samples = signals.copy()
    samples[1] = signals[0] + 0.1 * signals[1]  # a1 correlated with f0: a non-trivial gff
    record = _record(samples)
    spectra = cross_spectra(record, inputs, outputs, block_samples=block_samples,
                            workers=workers, **kwargs)
    names = [ch.name for ch in record.channels]
    want = reference_cross_spectra(samples, spectra.settings,
                                   [names.index(n) for n in inputs],
                                   [names.index(n) for n in outputs])
    for name in ("gff", "gfx", "gxx"):
        assert _close(getattr(spectra, name), want[name], rtol=1e-12), name
    if kwargs.get("output_cross"):
        assert _close(spectra.gxx_full, want["gxx_full"], rtol=1e-12)


@pytest.mark.parametrize("n", [2, 3, 8, 1001, 16384])
def test_windows_equal_scipys_periodic_windows(n):
    """Hann and rectangular windows equal scipy.signal.get_window(..., fftbins=True) to
    rounding (computed here so that an estimate does not import scipy.signal)."""
    for name, scipy_name in (("hann", "hann"), ("rect", "boxcar")):
        w_in, w_out = welch_settings(1000.0, 10 * n, window=name, nperseg=n).windows()
        want = scipy.signal.get_window(scipy_name, n)
        np.testing.assert_allclose(w_in, want, rtol=0, atol=1e-15)
        np.testing.assert_allclose(w_out, want, rtol=0, atol=1e-15)


def _owned_read_only(array: np.ndarray, *foreign: np.ndarray) -> bool:
    """Read-only, no writeable array behind it, and sharing no memory with ``foreign``."""
    base = array
    while isinstance(base, np.ndarray):
        if base.flags.writeable:
            return False
        base = base.base
    return not any(np.shares_memory(array, other) for other in foreign)


def test_spectra_own_read_only_arrays(signals):
    """Every array of every CrossSpectra (estimated, built by hand, averaged) is read-only
    and its own: not a view of the record's samples nor of the arrays it was built from,
    which stay writeable and unchanged."""
    from modalid.spectral import CrossSpectra, average_spectra

    record = _record(signals)
    spectra = cross_spectra(record, ["f0"], ["a0", "a1"], nperseg=256, output_cross=True)
    arrays = ("freq", "gff", "gfx", "gxx", "gxx_full")
    for name in arrays:
        assert _owned_read_only(getattr(spectra, name), record.samples, signals), name
    given = {name: np.array(getattr(spectra, name)) for name in arrays}
    built = CrossSpectra(inputs=spectra.inputs, outputs=spectra.outputs,
                         settings=spectra.settings, **given)
    mean = average_spectra([spectra, built])
    for name in arrays:
        assert given[name].flags.writeable
        np.testing.assert_array_equal(getattr(built, name), given[name])
        assert _owned_read_only(getattr(built, name), given[name]), name
        assert _owned_read_only(getattr(mean, name), given[name], getattr(spectra, name)), name


def test_spectra_built_by_hand_are_checked(signals):
    from modalid.spectral import CrossSpectra

    spectra = cross_spectra(_record(signals), ["f0"], ["a0", "a1"], nperseg=256)
    fields = {"freq": spectra.freq, "gff": spectra.gff, "gfx": spectra.gfx,
              "gxx": spectra.gxx, "inputs": spectra.inputs, "outputs": spectra.outputs,
              "settings": spectra.settings}
    with pytest.raises(ValueError, match=r"gfx has shape \(1, 1, 129\), expected \(1, 2, 129\)"):
        CrossSpectra(**{**fields, "gfx": spectra.gfx[:, :1]})
    gxx = np.array(spectra.gxx)
    gxx[1, 3] = np.nan
    with pytest.raises(ValueError, match="gxx holds 1 NaN"):
        CrossSpectra(**{**fields, "gxx": gxx})
