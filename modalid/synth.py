"""Known-truth generators: a modal model, its exact FRF and synthetic test records.

The model is a proportionally damped modal sum in receptance form,

    H_oi(omega) = sum_r A_r,oi / (omega_r^2 - omega^2 + 2 j zeta_r omega_r omega)

with real modal constants ``A_r,oi`` [1/kg] (``A = omega_r^2 / k_r`` for a mode of modal
stiffness ``k_r`` at the driving point). Its FRF is exact, so estimators and fits are tested
against it.

The record generators (:func:`periodic_random_record`, :func:`random_record`,
:func:`impact_record`) turn a model into multichannel time records (forces first, then
responses) whose exact FRF is known, with optional measurement noise (:class:`Noise`). They
take a ``numpy.random.Generator`` (or a seed), never the global state, and are deterministic
for a seed; the model and the seed travel in ``record.source.settings``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from modalid._validate import as_float_array, require_positive
from modalid.frf import FRF, FRFQuantity
from modalid.records import Channel, Record, Source
from modalid.units import Quantity

__all__ = [
    "ModalModel",
    "Noise",
    "impact_record",
    "periodic_random_record",
    "random_record",
    "truth_model",
]


@dataclass(frozen=True, slots=True)
class ModalModel:
    """A proportionally damped modal model with known natural frequencies and damping.

    Parameters
    ----------
    f_n : ndarray, shape (n_modes,)
        Undamped natural frequencies [Hz].
    zeta : ndarray, shape (n_modes,)
        Viscous damping ratios [1], each in (0, 1).
    modal_constants : ndarray, shape (n_modes, n_outputs, n_inputs)
        Real modal constants of the receptance [1/kg]; a 1-D array of length n_modes means
        one output and one input.
    """

    f_n: NDArray[np.float64]
    zeta: NDArray[np.float64]
    modal_constants: NDArray[np.float64]

    def __post_init__(self) -> None:
        f_n = as_float_array(np.atleast_1d(self.f_n), "f_n", ndim=1)
        zeta = as_float_array(np.atleast_1d(self.zeta), "zeta", ndim=1)
        constants = np.asarray(self.modal_constants, dtype=np.float64)
        if constants.ndim == 1:
            constants = constants[:, np.newaxis, np.newaxis]
        constants = as_float_array(constants, "modal_constants", ndim=3)
        if not (f_n.shape == zeta.shape and constants.shape[0] == f_n.size):
            raise ValueError("f_n, zeta and modal_constants must describe the same modes")
        if np.any(f_n <= 0) or np.any((zeta <= 0) | (zeta >= 1)):
            raise ValueError("need f_n > 0 and 0 < zeta < 1 for every mode")
        object.__setattr__(self, "f_n", f_n)
        object.__setattr__(self, "zeta", zeta)
        object.__setattr__(self, "modal_constants", constants)

    @classmethod
    def from_stiffness(
        cls, f_n: NDArray[np.float64] | list[float], zeta: NDArray[np.float64] | list[float],
        k: NDArray[np.float64] | list[float],
    ) -> ModalModel:
        """Driving-point model of modes given by their modal stiffness ``k`` [N/m]."""
        f_n, zeta, k = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (f_n, zeta, k))
        return cls(f_n=f_n, zeta=zeta, modal_constants=(2 * np.pi * f_n) ** 2 / k)

    @property
    def n_modes(self) -> int:
        """Number of modes."""
        return int(self.f_n.size)

    @property
    def n_outputs(self) -> int:
        """Number of outputs."""
        return int(self.modal_constants.shape[1])

    @property
    def n_inputs(self) -> int:
        """Number of inputs."""
        return int(self.modal_constants.shape[2])

    @property
    def omega_n(self) -> NDArray[np.float64]:
        """Undamped natural angular frequencies [rad/s]."""
        return 2.0 * np.pi * self.f_n

    @property
    def modal_stiffness(self) -> NDArray[np.float64]:
        """``omega_r^2 / A_r`` [N/m] per mode, output and input."""
        with np.errstate(divide="ignore"):
            return self.omega_n[:, None, None] ** 2 / self.modal_constants

    @property
    def poles(self) -> NDArray[np.complex128]:
        """Continuous-time poles ``-zeta omega_n + j omega_n sqrt(1 - zeta^2)`` [rad/s]."""
        return -self.zeta * self.omega_n + 1j * self.omega_n * np.sqrt(1.0 - self.zeta**2)

    def receptance(self, freq: NDArray[np.float64]) -> NDArray[np.complex128]:
        """Exact receptance [m/N], shape (n_outputs, n_inputs, n_freq), at ``freq`` [Hz]."""
        omega = 2.0 * np.pi * np.asarray(freq, dtype=float)
        wn = self.omega_n[:, None]
        denominator = wn**2 - omega[None, :] ** 2 + 2j * self.zeta[:, None] * wn * omega[None, :]
        return np.einsum("roi,rk->oik", self.modal_constants, 1.0 / denominator)

    def frf(
        self,
        freq: NDArray[np.float64],
        *,
        quantity: FRFQuantity | str = FRFQuantity.RECEPTANCE,
        output_names: tuple[str, ...] | None = None,
        input_names: tuple[str, ...] | None = None,
    ) -> FRF:
        """The exact FRF as an :class:`~modalid.frf.FRF` object at ``freq`` [Hz]."""
        form = FRFQuantity(quantity)
        freq = np.asarray(freq, dtype=float)
        values = self.receptance(freq) * (2j * np.pi * freq) ** form.order
        motion = [Quantity.DISPLACEMENT, Quantity.VELOCITY, Quantity.ACCELERATION][form.order]
        outputs = output_names or tuple(f"out{i + 1}" for i in range(self.n_outputs))
        inputs = input_names or tuple(f"force{i + 1}" for i in range(self.n_inputs))
        return FRF(
            freq=freq,
            values=values,
            quantity=form,
            outputs=tuple(Channel(name, motion) for name in outputs),
            inputs=tuple(Channel(name, Quantity.FORCE) for name in inputs),
            estimator="model",
            source=Source(settings={"model": "modalid.synth.ModalModel"}),
        )


# -- synthetic test records ----------------------------------------------------------------

ResponseQuantity = Literal["acceleration", "velocity", "displacement"]
RngLike = np.random.Generator | int

_ORDER = {"displacement": 0, "velocity": 1, "acceleration": 2}
_PREFIX = {"displacement": "disp", "velocity": "vel", "acceleration": "acc"}
_FINE_DECAY = np.log(1e16)  # free decays are followed until exp(-zeta omega t) < 1e-16
_PULSE_CENTER = 9.0  # impact pulse peak this many widths after the segment start (1e-18)


@dataclass(frozen=True, slots=True)
class Noise:
    """White Gaussian measurement noise added to every channel of a group.

    Give exactly one of ``snr_db`` and ``rms``.

    Parameters
    ----------
    snr_db : float, optional
        Signal-to-noise power ratio [dB] per channel: noise RMS = signal RMS * 10**(-snr/20),
        the signal RMS taken over the whole noise-free record.
    rms : float, optional
        Absolute noise RMS in the channel's SI unit (N, m/s^2, ...).

    Notes
    -----
    The noise is white over 0 .. fs/2: its one-sided density is ``2 rms**2 / fs`` per Hz.
    """

    snr_db: float | None = None
    rms: float | None = None

    def __post_init__(self) -> None:
        if (self.snr_db is None) == (self.rms is None):
            raise ValueError("give exactly one of snr_db and rms")
        if self.snr_db is not None and not np.isfinite(self.snr_db):
            raise ValueError(f"snr_db must be finite, got {self.snr_db!r}")
        if self.rms is not None and not (np.isfinite(self.rms) and self.rms >= 0):
            raise ValueError(f"rms must be >= 0, got {self.rms!r}")

    def rms_for(self, signal_rms: NDArray[np.float64]) -> NDArray[np.float64]:
        """Noise RMS per channel for channels of RMS ``signal_rms``."""
        if self.rms is not None:
            return np.full_like(signal_rms, self.rms)
        return signal_rms * 10.0 ** (-float(self.snr_db) / 20.0)  # type: ignore[arg-type]

    def to_dict(self) -> dict[str, float | None]:
        """Plain-dict form for provenance."""
        return {"snr_db": self.snr_db, "rms": self.rms}


def truth_model(record: Record) -> ModalModel:
    """The modal model a synthetic record was generated from (``source.settings["model"]``).

    Raises
    ------
    ValueError
        If the record was not made by this module.
    """
    settings = {} if record.source is None else record.source.settings
    if "model" not in settings:
        raise ValueError("the record carries no generating model (not made by modalid.synth)")
    model = settings["model"]
    return ModalModel(
        f_n=np.asarray(model["f_n"]),
        zeta=np.asarray(model["zeta"]),
        modal_constants=np.asarray(model["modal_constants"]),
    )


def periodic_random_record(
    model: ModalModel,
    *,
    fs: float,
    n_periods: int,
    rng: RngLike,
    period_samples: int | None = None,
    df: float | None = None,
    band: tuple[float, float] | None = None,
    force_rms: float = 1.0,
    response: ResponseQuantity = "acceleration",
    periods_per_realisation: int = 1,
    force_noise: Noise | None = None,
    response_noise: Noise | None = None,
    pod_length: float | None = None,
    input_names: tuple[str, ...] | None = None,
    output_names: tuple[str, ...] | None = None,
) -> Record:
    """A periodic-random (multisine) test record with its exact steady-state response.

    Each input is a sum of cosines on every line ``k fs / P`` in ``band`` with equal
    amplitudes and independent uniform random phases, scaled to ``force_rms``; the response
    on each line is the exact FRF times the force (steady state, no transient). A new
    realisation (new phases) starts every ``periods_per_realisation`` periods. A rectangular
    window over whole periods of one realisation therefore gives the exact FRF on every
    excited line.

    Parameters
    ----------
    model : ModalModel
        The structure; its inputs are forces [N].
    fs : float
        Sampling rate [Hz].
    n_periods : int
        Number of periods in the record.
    rng : numpy.random.Generator or int
        Random source (or a seed for ``numpy.random.default_rng``). Draw order: phases of
        each realisation, then force noise, then response noise; so a record with noise
        has the same force as one without.
    period_samples : int, optional
        Period ``P`` [samples]; or give ``df`` [Hz] and ``P = round(fs / df)``.
    band : (float, float), optional
        Excited band [Hz]; default every line above 0 Hz and below fs/2. For the paper's
        test, ``(0, 6400)``.
    force_rms : float
        RMS of each force [N].
    response : {"acceleration", "velocity", "displacement"}
        Quantity of the output channels.
    periods_per_realisation : int
        Periods sharing one set of phases (1: a new multisine every period).
    force_noise, response_noise : Noise, optional
        Measurement noise added to the force and / or response channels.
    pod_length : float, optional
        Pod extension length [m] stored with the record.
    input_names, output_names : tuple of str, optional
        Channel names; default ``force`` (or ``force1``, ...) and ``acc1``, ``vel1``, ...

    Returns
    -------
    Record
        Channels: inputs then outputs. ``source.settings`` holds the model, the generator
        settings and the seed or generator state (``truth_model`` rebuilds the model).
    """
    generator, seed_info = _generator(rng)
    period = _period(fs, period_samples, df)
    n_periods = _positive_int(n_periods, "n_periods")
    per = _positive_int(periods_per_realisation, "periods_per_realisation")
    require_positive(force_rms, "force_rms")
    freq = np.fft.rfftfreq(period, d=1.0 / fs)
    lines = _band_lines(freq, fs, band, period)
    amplitude = force_rms * period / np.sqrt(2.0 * lines.size)
    h = _motion_frf(model, freq[lines], response)  # (n_out, n_in, n_lines)
    n_real = -(-n_periods // per)
    force = np.empty((model.n_inputs, n_real * per * period))
    motion = np.empty((model.n_outputs, n_real * per * period))
    spectrum = np.zeros((model.n_inputs, freq.size), dtype=np.complex128)
    for r in range(n_real):
        phases = generator.uniform(0.0, 2.0 * np.pi, size=(model.n_inputs, lines.size))
        spectrum[:, lines] = amplitude * np.exp(1j * phases)
        one_force = np.fft.irfft(spectrum, n=period)
        response_spectrum = np.zeros((model.n_outputs, freq.size), dtype=np.complex128)
        response_spectrum[:, lines] = np.einsum("oik,ik->ok", h, spectrum[:, lines])
        one_motion = np.fft.irfft(response_spectrum, n=period)
        span = slice(r * per * period, (r + 1) * per * period)
        force[:, span] = np.tile(one_force, per)
        motion[:, span] = np.tile(one_motion, per)
    n = n_periods * period
    settings = {
        "generator": "periodic_random_record",
        "fs": float(fs),
        "n_periods": n_periods,
        "period_samples": period,
        "df": fs / period,
        "band": _band_setting(freq, lines),
        "force_rms": float(force_rms),
        "periods_per_realisation": per,
    }
    return _record(
        model, force[:, :n], motion[:, :n], fs, response, generator, seed_info, settings,
        force_noise, response_noise, pod_length, input_names, output_names,
    )


def random_record(
    model: ModalModel,
    *,
    fs: float,
    rng: RngLike,
    n_samples: int | None = None,
    duration: float | None = None,
    band: tuple[float, float] | None = None,
    force_rms: float = 1.0,
    response: ResponseQuantity = "acceleration",
    force_noise: Noise | None = None,
    response_noise: Noise | None = None,
    pod_length: float | None = None,
    input_names: tuple[str, ...] | None = None,
    output_names: tuple[str, ...] | None = None,
) -> Record:
    """A band-limited Gaussian random test record with its exact response.

    White Gaussian noise is transformed over the whole record, lines outside ``band`` are
    removed and each force is scaled to ``force_rms``; the response is the exact FRF times
    the force on every line of the record's FFT. The record is thus one period of a
    periodic signal (circular response, no start-up transient): exact on the record's own
    lines, while Welch segments shorter than the record see ordinary random data (with the
    usual window leakage bias, of order ``(df / (2 zeta f_n))**2`` at a resonance).

    Parameters
    ----------
    model : ModalModel
        The structure.
    fs : float
        Sampling rate [Hz].
    rng : numpy.random.Generator or int
        Random source or seed. Draw order: force noise sequence, then force measurement
        noise, then response measurement noise.
    n_samples : int, optional
        Record length [samples]; or ``duration`` [s].
    band : (float, float), optional
        Excited band [Hz]; default 0 .. fs/2 (0 Hz and Nyquist excluded).
    force_rms, response, force_noise, response_noise, pod_length, input_names, output_names
        As in :func:`periodic_random_record`.

    Returns
    -------
    Record
    """
    generator, seed_info = _generator(rng)
    if (n_samples is None) == (duration is None):
        raise ValueError("give exactly one of n_samples and duration")
    n = _positive_int(n_samples if n_samples is not None else round(duration * fs), "n_samples")
    require_positive(force_rms, "force_rms")
    freq = np.fft.rfftfreq(n, d=1.0 / fs)
    lines = _band_lines(freq, fs, band, n)
    white = generator.standard_normal((model.n_inputs, n))
    spectrum = np.zeros((model.n_inputs, freq.size), dtype=np.complex128)
    spectrum[:, lines] = np.fft.rfft(white, axis=-1)[:, lines]
    del white
    rms = np.sqrt(2.0 * np.sum(np.abs(spectrum[:, lines]) ** 2, axis=1)) / n
    spectrum *= (force_rms / rms)[:, np.newaxis]
    force = np.fft.irfft(spectrum, n=n, axis=-1)
    h = _motion_frf(model, freq[lines], response)
    motion = np.empty((model.n_outputs, n))
    out_spectrum = np.zeros(freq.size, dtype=np.complex128)
    for o in range(model.n_outputs):
        out_spectrum[lines] = np.einsum("ik,ik->k", h[o], spectrum[:, lines])
        motion[o] = np.fft.irfft(out_spectrum, n=n)
    settings = {
        "generator": "random_record",
        "fs": float(fs),
        "n_samples": n,
        "band": _band_setting(freq, lines),
        "force_rms": float(force_rms),
    }
    return _record(
        model, force, motion, fs, response, generator, seed_info, settings, force_noise,
        response_noise, pod_length, input_names, output_names,
    )


def impact_record(
    model: ModalModel,
    *,
    fs: float,
    n_impacts: int,
    rng: RngLike,
    segment_samples: int | None = None,
    df: float | None = None,
    pulse_width: float | None = None,
    peak_force: float = 100.0,
    amplitude_spread: float = 0.1,
    response: ResponseQuantity = "acceleration",
    force_noise: Noise | None = None,
    response_noise: Noise | None = None,
    pod_length: float | None = None,
    input_names: tuple[str, ...] | None = None,
    output_names: tuple[str, ...] | None = None,
    pretrigger: float = 0.0,
    double_hits: Sequence[tuple[int, float, float]] = (),
    hit_scale: Mapping[int, float] | None = None,
    force_offset: float = 0.0,
    force_drift: float = 0.0,
    force_range: float | None = None,
    response_range: float | None = None,
) -> Record:
    """An impact (hammer) test record: force pulses and the free decays they start.

    Impact ``j`` hits input ``j % n_inputs`` (a roving hammer when the model has several
    inputs) at the start of segment ``j`` (``j * segment_samples``) with a Gaussian pulse
    ``peak * exp(-(t - t0)**2 / (2 width**2))``, ``t0 = 9 width`` after the segment start and
    ``peak = peak_force * (1 + u)``, ``u`` uniform in ``[-amplitude_spread,
    amplitude_spread]``. The responses are exact samples of the continuous-time modal
    response to that pulse (closed form per mode with the Faddeeva function), followed until
    they decay below 1e-16; a decay not finished within a segment runs into the next one, as
    in a real test.

    The pulse is band-limited to 1e-13 at fs/2 (``width >= 2.5 / fs``), so the sampled force
    and responses do not alias: the DFT of a record holding complete decays gives
    ``X_k = H(f_k) F_k`` to rounding, and an exponential window ``exp(-sigma t)`` on both
    gives the FRF at ``omega - j sigma``, whose poles are shifted by ``-sigma``. Estimate the
    FRF with ``window="force-exponential"`` and ``nperseg = segment_samples``.

    Parameters
    ----------
    model : ModalModel
        The structure.
    fs : float
        Sampling rate [Hz].
    n_impacts : int
        Number of impacts (one per segment).
    rng : numpy.random.Generator or int
        Random source or seed. Draw order: impact amplitudes, force noise, response noise.
    segment_samples : int, optional
        Samples between impacts; or give ``df`` [Hz] and ``round(fs / df)``.
    pulse_width : float, optional
        Standard deviation of the Gaussian pulse [s]; default ``3 / fs`` (0.18 ms at
        16384 Hz: a medium hammer tip, -20 dB at about 2 kHz).
    peak_force : float
        Mean peak force [N].
    amplitude_spread : float
        Relative spread of the peaks, in [0, 1).
    response, force_noise, response_noise, pod_length, input_names, output_names
        As in :func:`periodic_random_record`.
    pretrigger : float
        Quiet time before each pulse starts within its segment [s] (the pulse peak is
        ``pretrigger + 9 width`` after the segment start).
    double_hits : sequence of (int, float, float)
        Faults: ``(impact, delay, ratio)`` adds a second pulse ``delay`` [s] after the peak
        of impact ``impact``, of ``ratio`` times its peak, with the decay it starts (a hammer
        rebound).
    hit_scale : mapping of int to float, optional
        Faults: impact ``j``'s peak multiplied by ``hit_scale[j]`` (a hit too hard for the
        range below).
    force_offset, force_drift : float
        Faults of the force sensor, not of the structure: ``force_offset + force_drift * t``
        [N, N/s] added to the force channel only (an amplifier offset, a drifting baseline).
    force_range, response_range : float, optional
        ADC ranges [N, SI unit of the response]: samples (noise included) are clipped to
        ``[-range, range]`` (an overload).

    Returns
    -------
    Record
        ``source.settings`` holds the generator's settings, including ``impact_starts``
        (the segment start of every impact [samples]) and the faults.

    Raises
    ------
    ValueError
        If ``pulse_width < 2.5 / fs`` (the pulse would alias), a segment is shorter than
        the pre-trigger and pulse, or a fault names an impact that does not exist.
    """
    generator, seed_info = _generator(rng)
    segment = _period(fs, segment_samples, df)
    n_impacts = _positive_int(n_impacts, "n_impacts")
    width = 3.0 / fs if pulse_width is None else require_positive(pulse_width, "pulse_width")
    if width * fs < 2.5:
        raise ValueError(
            f"pulse_width {width:g} s is below 2.5 / fs = {2.5 / fs:g} s: the pulse would alias"
        )
    require_positive(peak_force, "peak_force")
    if not 0.0 <= amplitude_spread < 1.0:
        raise ValueError(f"amplitude_spread must be in [0, 1), got {amplitude_spread!r}")
    if not (np.isfinite(pretrigger) and pretrigger >= 0):
        raise ValueError(f"pretrigger must be >= 0 [s], got {pretrigger!r}")
    center = _PULSE_CENTER * width
    delay = round(pretrigger * fs)  # [samples] before each pulse
    pulse_samples = int(np.ceil(2.0 * center * fs)) + 1
    if delay + pulse_samples > segment:
        raise ValueError(
            f"a segment of {segment} samples is shorter than the pre-trigger and pulse")
    n = n_impacts * segment
    t = np.arange(pulse_samples) / fs
    pulse = np.exp(-0.5 * ((t - center) / width) ** 2)
    decay = _FINE_DECAY / np.min(model.zeta * model.omega_n)
    span = min(n, int(np.ceil((2.0 * center + decay) * fs)) + 1)
    shapes = _gaussian_response(model, np.arange(span) / fs, width, center, _ORDER[response])
    peaks = peak_force * (1.0 + generator.uniform(-amplitude_spread, amplitude_spread, n_impacts))
    for j, scale in (hit_scale or {}).items():
        peaks[_impact_index(j, n_impacts)] *= require_positive(scale, "hit_scale")
    # every pulse as (impact, first sample, peak [N])
    pulses = [(j, j * segment + delay, peaks[j]) for j in range(n_impacts)]
    for j, after, ratio in double_hits:
        j = _impact_index(j, n_impacts)
        pulses.append((j, j * segment + delay + round(require_positive(after, "double-hit "
                       "delay") * fs), peaks[j] * require_positive(ratio, "double-hit ratio")))
    force = np.zeros((model.n_inputs, n))
    motion = np.zeros((model.n_outputs, n))
    units = [model.modal_constants[:, :, i].T @ shapes for i in range(model.n_inputs)]
    for j, start, peak in pulses:
        i = j % model.n_inputs  # (n_out, span) response to a unit peak force at input i
        stop = min(start + pulse.size, n)
        force[i, start:stop] += peak * pulse[: stop - start]
        end = min(start + span, n)
        motion[:, start:end] += peak * units[i][:, : end - start]
    settings = {
        "generator": "impact_record",
        "fs": float(fs),
        "n_impacts": n_impacts,
        "segment_samples": segment,
        "df": fs / segment,
        "pulse_width": float(width),
        "pulse_center": float(center),
        "peak_force": float(peak_force),
        "amplitude_spread": float(amplitude_spread),
        "pretrigger": delay / fs,
        "impact_starts": [j * segment for j in range(n_impacts)],
        "double_hits": [[int(j), float(after), float(ratio)] for j, after, ratio in double_hits],
        "hit_scale": {str(j): float(v) for j, v in (hit_scale or {}).items()},
        "force_offset": float(force_offset),
        "force_drift": float(force_drift),
        "force_range": None if force_range is None else float(force_range),
        "response_range": None if response_range is None else float(response_range),
    }
    record = _record(
        model, force, motion, fs, response, generator, seed_info, settings, force_noise,
        response_noise, pod_length, input_names, output_names,
    )
    if not (force_offset or force_drift or force_range or response_range):
        return record
    samples = np.array(record.samples)
    n_in = model.n_inputs
    samples[:n_in] += force_offset + force_drift * np.arange(n) / fs
    for rows, limit in ((slice(0, n_in), force_range), (slice(n_in, None), response_range)):
        if limit is not None:
            samples[rows] = np.clip(samples[rows], -require_positive(limit, "range"), limit)
    return Record(samples=samples, fs=record.fs, channels=record.channels,
                  pod_length=record.pod_length, source=record.source)


def _impact_index(j: int, n_impacts: int) -> int:
    if int(j) != j or not 0 <= int(j) < n_impacts:
        raise ValueError(f"impact {j!r} does not exist (0 .. {n_impacts - 1})")
    return int(j)


def _gaussian_response(
    model: ModalModel, t: NDArray[np.float64], width: float, center: float, order: int
) -> NDArray[np.float64]:
    """Modal responses to a Gaussian pulse, shape (n_modes, n_t).

    The response of each mode (unit modal constant) to
    ``g(t) = exp(-(t - center)**2 / (2 width**2))``, differentiated ``order`` times, at times
    ``t`` [s]. With the pole ``p = -zeta omega_n + j omega_d`` the modal coordinate
    ``y = int exp(p (t - u)) g(u) du`` is ``width sqrt(pi/2) exp(-T**2 / (2 width**2))
    w(i z)``, ``T = t - center``, ``z = -(T + p width**2) / (width sqrt(2))`` and ``w`` the
    Faddeeva function; once the pulse is over it is the free decay
    ``width sqrt(2 pi) exp(p T + p**2 width**2 / 2)``. Displacement ``Im(y) / omega_d``,
    velocity ``Im(p y) / omega_d``, acceleration ``Im(p**2 y + p g) / omega_d``.
    """
    p = model.poles[:, np.newaxis]
    big_t = np.broadcast_to(t[np.newaxis, :] - center, (p.shape[0], t.size))
    p_full = np.broadcast_to(p, big_t.shape)
    y = np.empty(big_t.shape, dtype=np.complex128)
    near = big_t <= _PULSE_CENTER * width
    tn, pn = big_t[near], p_full[near]
    from scipy.special import wofz  # here: importing scipy.special costs every command 0.16 s

    z = -(tn + pn * width**2) / (width * np.sqrt(2.0))
    y[near] = width * np.sqrt(np.pi / 2.0) * np.exp(-(tn**2) / (2.0 * width**2)) * wofz(1j * z)
    tf, pf = big_t[~near], p_full[~near]
    y[~near] = width * np.sqrt(2.0 * np.pi) * np.exp(pf * tf + pf**2 * width**2 / 2.0)
    g = np.exp(-(big_t**2) / (2.0 * width**2))
    shape = [y, p * y, p**2 * y + p * g][order]
    return np.asarray(np.imag(shape) / p.imag)


def _generator(rng: RngLike) -> tuple[np.random.Generator, dict[str, Any]]:
    """The generator and what identifies its stream: the seed or the entry state."""
    if isinstance(rng, np.random.Generator):
        return rng, {"seed": None, "rng_state": rng.bit_generator.state}
    if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool):
        return np.random.default_rng(int(rng)), {"seed": int(rng), "rng_state": None}
    raise TypeError(f"rng must be a numpy.random.Generator or an int seed, got {type(rng)!r}")


def _positive_int(value: Any, name: str) -> int:
    if int(value) != value or int(value) < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def _period(fs: float, samples: int | None, df: float | None) -> int:
    require_positive(fs, "fs")
    if (samples is None) == (df is None):
        raise ValueError("give exactly one of the length in samples and df")
    if df is not None:
        require_positive(df, "df")
        samples = round(fs / df)
    return _positive_int(samples, "period / segment samples")


def _band_lines(
    freq: NDArray[np.float64], fs: float, band: tuple[float, float] | None, n: int
) -> NDArray[np.intp]:
    """Indices of the lines in ``band``, above 0 Hz and below the Nyquist line."""
    low, high = (0.0, fs / 2.0) if band is None else (float(band[0]), float(band[1]))
    if not (0.0 <= low < high):
        raise ValueError(f"band must be (low, high) with 0 <= low < high [Hz], got {band!r}")
    if high > fs / 2.0:
        raise ValueError(
            f"band upper edge {high:g} Hz is above the Nyquist frequency {fs / 2:g} Hz"
        )
    keep = (freq >= low) & (freq <= high) & (freq > 0.0)
    if n % 2 == 0:
        keep[-1] = False
    lines = np.flatnonzero(keep)
    if lines.size == 0:
        raise ValueError(f"no FFT line of spacing {fs / n:g} Hz falls in the band {band!r}")
    return lines


def _band_setting(freq: NDArray[np.float64], lines: NDArray[np.intp]) -> list[float]:
    return [float(freq[lines[0]]), float(freq[lines[-1]])]


def _motion_frf(
    model: ModalModel, freq: NDArray[np.float64], response: str
) -> NDArray[np.complex128]:
    """Exact FRF of the response quantity (n_out, n_in, n_freq) at ``freq`` [Hz]."""
    if response not in _ORDER:
        raise ValueError(f"response must be one of {sorted(_ORDER)}, got {response!r}")
    return model.receptance(freq) * (2j * np.pi * freq) ** _ORDER[response]


def _record(
    model: ModalModel,
    force: NDArray[np.float64],
    motion: NDArray[np.float64],
    fs: float,
    response: str,
    generator: np.random.Generator,
    seed_info: dict[str, Any],
    settings: dict[str, Any],
    force_noise: Noise | None,
    response_noise: Noise | None,
    pod_length: float | None,
    input_names: tuple[str, ...] | None,
    output_names: tuple[str, ...] | None,
) -> Record:
    """Add the measurement noise (force first) and wrap the signals as a Record."""
    for signals, noise in ((force, force_noise), (motion, response_noise)):
        if noise is not None:
            sigma = noise.rms_for(np.sqrt(np.mean(signals**2, axis=1)))
            signals += sigma[:, np.newaxis] * generator.standard_normal(signals.shape)
    if input_names is None:
        input_names = (
            ("force",)
            if model.n_inputs == 1
            else tuple(f"force{i + 1}" for i in range(model.n_inputs))
        )
    if output_names is None:
        output_names = tuple(f"{_PREFIX[response]}{o + 1}" for o in range(model.n_outputs))
    if len(input_names) != model.n_inputs or len(output_names) != model.n_outputs:
        raise ValueError(
            f"need {model.n_inputs} input and {model.n_outputs} output names, got "
            f"{len(input_names)} and {len(output_names)}"
        )
    channels = tuple(Channel(name, Quantity.FORCE) for name in input_names) + tuple(
        Channel(name, Quantity(response)) for name in output_names
    )
    settings = {
        **settings,
        "response": response,
        "model": {
            "f_n": model.f_n.tolist(),
            "zeta": model.zeta.tolist(),
            "modal_constants": model.modal_constants.tolist(),
        },
        "force_noise": None if force_noise is None else force_noise.to_dict(),
        "response_noise": None if response_noise is None else response_noise.to_dict(),
        **seed_info,
    }
    return Record(
        samples=np.concatenate([force, motion], axis=0),
        fs=fs,
        channels=channels,
        pod_length=pod_length,
        source=Source(settings=settings),
    )
