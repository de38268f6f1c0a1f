"""FRF estimation from time records: H1, H2 and Hv with ordinary / multiple coherence.

The spectra come from :func:`modalid.spectral.cross_spectra` (Welch, scipy conventions,
``G_ab = E[conj(A) B]``); the FRF follows the ``exp(+j omega t)`` convention of
:mod:`modalid.frf`, so a mass-spring-damper receptance runs from 0 to -180 degrees.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from modalid.errors import ChannelError
from modalid.frf import FRF, FRFQuantity, combine_inputs
from modalid.impact import ImpactSettings, ImpactSpectra, impact_spectra
from modalid.records import Channel, Record, RecordLike, Source
from modalid.spectral import (
    CrossSpectra,
    Detrend,
    ForceExponentialWindow,
    Progress,
    WindowName,
    cross_spectra,
)

__all__ = ["estimate_frf", "estimate_impact_frf", "estimate_roving_frf", "frf_from_spectra"]

FRFEstimator = Literal["H1", "H2", "Hv"]

# A line whose input power is below this fraction of that input's largest line carries no
# excitation (only rounding noise, e.g. 0 Hz after mean removal, or lines outside the band
# of a multisine): its FRF is set to 0 and its coherence to 0 instead of 0/0. 1e-20 in power
# is 200 dB, far below the dynamic range of any acquisition system.
UNEXCITED = 1e-20


def estimate_frf(
    record: RecordLike,
    *,
    inputs: Sequence[str] | str | None = None,
    outputs: Sequence[str] | str | None = None,
    estimator: FRFEstimator = "H1",
    window: WindowName | ForceExponentialWindow = "hann",
    nperseg: int | None = None,
    df: float | None = None,
    overlap: float | None = None,
    n_averages: int | None = None,
    detrend: Detrend | None = None,
    block_samples: int | None = None,
    workers: int | None = None,
    progress: Progress | None = None,
) -> FRF:
    """Estimate FRFs and coherence of a record by Welch averaging.

    Parameters
    ----------
    record : RecordLike
        The time record (:class:`modalid.records.Record`, or any object with ``channels``,
        ``fs``, ``n_samples`` and ``blocks(n)``); read block by block.
    inputs : str or sequence of str, optional
        Input (load) channels. Default: every force / moment channel.
    outputs : str or sequence of str, optional
        Output (response) channels. Default: every motion channel. All must measure the same
        derivative of motion, which sets the FRF form: acceleration -> accelerance, velocity
        -> mobility, displacement -> receptance. No conversion is made; use ``FRF.to``.
    estimator : {"H1", "H2", "Hv"}
        ``H1 = Gfx / Gff`` (default; unbiased by output noise), ``H2 = Gxx / Gxf``
        (unbiased by input noise) or ``Hv`` (total least squares, between the two).
    window : {"hann", "rect", "boxcar", "force-exponential"} or ForceExponentialWindow
        Default Hann, the usual choice for random excitation: its low side lobes limit
        leakage from the continuous spectrum. Use ``"rect"`` for periodic random excitation
        with segments of whole periods (``nperseg`` = the period): there is no leakage and
        the rectangular window loses no data. Use ``"force-exponential"`` for impact tests;
        the added damping is reported in ``FRF.window_decay_rate``.
    nperseg : int, optional
        Segment length [samples].
    df : float, optional
        Line spacing [Hz], instead of ``nperseg``.
    overlap : float, optional
        Segment overlap fraction; default 0.5 for Hann, 0 otherwise (see
        :func:`modalid.spectral.welch_settings`).
    n_averages : int, optional
        Average at most this many segments.
    detrend : {"constant", "none"}, optional
        Per-segment mean removal; default "constant" except with the force-exponential
        window.
    block_samples, workers
        Reading block size and worker threads (see :func:`modalid.spectral.cross_spectra`).
    progress : callable, optional
        ``progress(done, total)`` in segments, after each batch.

    Returns
    -------
    FRF
        Values (n_outputs, n_inputs, n_freq) from 0 Hz to fs/2, ordinary (one input) or
        multiple (several inputs) coherence, ``n_averages`` and the settings in ``source``.

    Raises
    ------
    ChannelError
        If the record has no force channel, a named channel is missing or of the wrong kind,
        the outputs mix quantities, or a channel is constant (dead) or holds NaN / inf.
    InputFileError
        If the record is shorter than one segment.
    ValueError
        If ``nperseg`` and ``df`` are both given, or another setting is out of range.

    Notes
    -----
    Lines where an input carries no power (below ``UNEXCITED`` times its largest line, such as
    0 Hz after mean removal) get ``H = 0`` and coherence 0, never NaN.

    Examples
    --------
    >>> import numpy as np
    >>> from modalid.synth import ModalModel, periodic_random_record
    >>> model = ModalModel.from_stiffness([200.0], [0.02], [1e6])
    >>> record = periodic_random_record(model, fs=2048.0, n_periods=4, period_samples=2048,
    ...                                 rng=np.random.default_rng(1))
    >>> frf = estimate_frf(record, window="rect", nperseg=2048)
    >>> frf.quantity.value, frf.values.shape
    ('accelerance', (1, 1, 1025))
    """
    path = _path_of(record)
    in_names = _names(inputs) if inputs is not None else _default_inputs(record, path)
    out_names = _names(outputs) if outputs is not None else _default_outputs(record, path)
    quantity = _frf_quantity(record, in_names, out_names, path)
    if estimator not in ("H1", "H2", "Hv"):
        raise ValueError(f"estimator must be 'H1', 'H2' or 'Hv', got {estimator!r}")
    if estimator == "H2" and len(in_names) > 1 and len(out_names) < len(in_names):
        raise ValueError(
            f"H2 with {len(in_names)} inputs needs at least as many outputs, got "
            f"{len(out_names)}"
        )
    spectra = cross_spectra(
        record,
        in_names,
        out_names,
        window=window,
        nperseg=nperseg,
        df=df,
        overlap=overlap,
        detrend=detrend,
        n_averages=n_averages,
        output_cross=estimator == "H2" and len(in_names) > 1,
        block_samples=block_samples,
        workers=workers,
        progress=progress,
    )
    return frf_from_spectra(spectra, estimator=estimator, quantity=quantity,
                            parent=getattr(record, "source", None),
                            pod_length=getattr(record, "pod_length", None))


def frf_from_spectra(
    spectra: CrossSpectra,
    *,
    estimator: FRFEstimator = "H1",
    quantity: FRFQuantity | str | None = None,
    parent: Source | None = None,
    pod_length: float | None = None,
) -> FRF:
    """FRF and coherence from averaged spectra, so several estimators share one pass.

    Parameters
    ----------
    spectra : CrossSpectra
        From :func:`modalid.spectral.cross_spectra`; H2 with several inputs needs
        ``gxx_full``.
    estimator : {"H1", "H2", "Hv"}
        See :func:`estimate_frf`.
    quantity : FRFQuantity, optional
        FRF form; default from the outputs' quantity.
    parent : Source, optional
        Provenance of the record, kept as the parent of the FRF's source.
    pod_length : float, optional
        Pod length of the test [m], carried onto the FRF (the record's).

    Returns
    -------
    FRF
        Without coherence when one segment was averaged: it is then 1 at every excited line
        whatever the noise, so it is undefined, not perfect.
    """
    gff, gfx, gxx = spectra.gff, spectra.gfx, spectra.gxx
    n_in = gff.shape[0]
    excited = _excited_lines(gff)
    h1 = _h1(gff, gfx, excited)
    coherence = _coherence(gff, gfx, gxx, h1, excited)
    if estimator == "H1":
        values = h1
    elif estimator == "H2":
        values = _h2(spectra, excited, coherence)
    elif estimator == "Hv":
        values = _hv(gff, gfx, gxx, excited) if n_in > 1 else _hv_siso(gff, gfx, gxx, excited)
    else:
        raise ValueError(f"estimator must be 'H1', 'H2' or 'Hv', got {estimator!r}")
    if quantity is None:
        order = spectra.outputs[0].quantity.derivative_order
        quantity = FRFQuantity.from_order(0 if order is None else order)
    settings = spectra.settings
    source_settings = {
        "estimator": estimator,
        "inputs": [ch.name for ch in spectra.inputs],
        "outputs": [ch.name for ch in spectra.outputs],
        **settings.to_dict(),
    }
    return FRF(
        freq=spectra.freq,
        values=values,
        quantity=FRFQuantity(quantity),
        outputs=spectra.outputs,
        inputs=spectra.inputs,
        coherence=coherence if spectra.n_averages > 1 else None,  # 1 with one average
        estimator=estimator,
        n_averages=spectra.n_averages,
        window_decay_rate=settings.decay_rate,
        source=Source(settings=source_settings, parents=() if parent is None else (parent,)),
        pod_length=pod_length,
    )


def _excited_lines(gff: NDArray[np.complex128]) -> NDArray[np.bool_]:
    """Lines where every input carries power above ``UNEXCITED`` of its largest line."""
    power = np.real(np.einsum("iif->if", gff))
    peak = power.max(axis=1, keepdims=True)
    return np.all(power > UNEXCITED * peak, axis=0) & np.all(peak > 0, axis=0)


def _h1(
    gff: NDArray[np.complex128],
    gfx: NDArray[np.complex128],
    excited: NDArray[np.bool_],
) -> NDArray[np.complex128]:
    """H1 (n_out, n_in, n_freq): ``gff H^T = gfx`` per line (``H = gfx / gff`` for one input)."""
    n_in, n_out, n_freq = gfx.shape
    if n_in == 1:  # 1/Gff is 0 on an unexcited line: H = 0 there
        values = np.empty((n_out, 1, n_freq), dtype=np.complex128)
        np.multiply(gfx[0], _inverse_input_power(gff, excited), out=values[:, 0])
        return values
    values = np.zeros((n_out, n_in, n_freq), dtype=np.complex128)
    lines = np.flatnonzero(excited)
    a = np.moveaxis(gff[:, :, lines], -1, 0)  # (k, n_in, n_in)
    b = np.moveaxis(gfx[:, :, lines], -1, 0)  # (k, n_in, n_out)
    try:
        h_t = np.linalg.solve(a, b)
    except np.linalg.LinAlgError:  # an exactly singular line: least squares there
        h_t = np.linalg.pinv(a, rcond=1e-12, hermitian=True) @ b
    values[:, :, lines] = np.moveaxis(h_t, 0, -1).transpose(1, 0, 2)
    return values


def _inverse_input_power(gff: NDArray[np.complex128], excited: NDArray[np.bool_]
                         ) -> NDArray[np.float64]:
    """``1 / Gff`` of one input, 0 on unexcited lines (so that H and coherence are 0 there).

    The one-input H1 and coherence multiply by it: numpy would divide a complex array by a
    real one as a complex division.
    """
    inverse = np.zeros(gff.shape[-1])
    np.divide(1.0, gff[0, 0].real, out=inverse, where=excited)
    return inverse


def _coherence(
    gff: NDArray[np.complex128],
    gfx: NDArray[np.complex128],
    gxx: NDArray[np.float64],
    h1: NDArray[np.complex128],
    excited: NDArray[np.bool_],
) -> NDArray[np.float64]:
    """Ordinary / multiple coherence in [0, 1], 0 where the input or output has no power.

    ``g^H gff^-1 g / gxx = Re(sum_i conj(gfx_io) H1_oi) / gxx_o`` with ``g = gfx[:, o]``;
    ``|g|^2 / (gff gxx)`` for one input.
    """
    positive = gxx > 0
    coherence = np.zeros(gxx.shape)
    if gff.shape[0] == 1:
        g = gfx[0]
        explained = g.real * g.real + g.imag * g.imag
        explained *= _inverse_input_power(gff, excited)
    else:
        explained = np.real(np.einsum("iof,oif->of", np.conj(gfx), h1))
    np.divide(explained, gxx, out=coherence, where=positive)
    return np.clip(coherence, 0.0, 1.0, out=coherence)


def _h2(
    spectra: CrossSpectra, excited: NDArray[np.bool_], coherence: NDArray[np.float64]
) -> NDArray[np.complex128]:
    """H2: ``gxx / conj(gfx)`` for one input; least squares ``Gxf H^T = Gxx`` for several."""
    gfx, gxx = spectra.gfx, spectra.gxx
    n_in, n_out, n_freq = gfx.shape
    values = np.zeros((n_out, n_in, n_freq), dtype=np.complex128)
    if n_in == 1:
        # undefined where the output is uncorrelated with the input (coherence 0)
        good = excited[np.newaxis, :] & (coherence > UNEXCITED)
        values[:, 0][good] = gxx[good] / np.conj(gfx[0][good])
        return values
    if spectra.gxx_full is None:
        raise ValueError("H2 with several inputs needs the output cross-spectra (gxx_full)")
    lines = np.flatnonzero(excited)
    gxf = np.conj(np.moveaxis(gfx[:, :, lines], -1, 0)).transpose(0, 2, 1)  # (k, out, in)
    full = np.moveaxis(spectra.gxx_full[:, :, lines], -1, 0)  # (k, out, out)
    h_t = np.linalg.pinv(gxf, rcond=1e-12) @ full  # (k, in, out)
    values[:, :, lines] = np.moveaxis(h_t, 0, -1).transpose(1, 0, 2)
    return values


def _hv_siso(
    gff: NDArray[np.complex128],
    gfx: NDArray[np.complex128],
    gxx: NDArray[np.float64],
    excited: NDArray[np.bool_],
) -> NDArray[np.complex128]:
    """Hv for one input, closed form of the smallest eigenvector of [[Gff, Gfx], [Gxf, Gxx]].

    ``Hv = 2 Gfx / (Gff - Gxx + r) = (Gxx - Gff + r) / (2 conj(Gfx))`` with
    ``r = sqrt((Gxx - Gff)^2 + 4 |Gfx|^2)``; the form without cancellation is used per line.
    Force and response noise are weighted equally, in SI units (as pyFRF and most
    analysers do).
    """
    n_in, n_out, n_freq = gfx.shape
    values = np.zeros((n_out, n_in, n_freq), dtype=np.complex128)
    g = gfx[0]
    d = gxx - gff[0, 0].real[np.newaxis, :]
    r = np.sqrt(d**2 + 4.0 * np.abs(g) ** 2)
    good = excited[np.newaxis, :] & (np.abs(g) > 0)
    upper = good & (d >= 0)
    lower = good & (d < 0)
    values[:, 0][upper] = (d[upper] + r[upper]) / (2.0 * np.conj(g[upper]))
    values[:, 0][lower] = 2.0 * g[lower] / (r[lower] - d[lower])
    return values


def _hv(
    gff: NDArray[np.complex128],
    gfx: NDArray[np.complex128],
    gxx: NDArray[np.float64],
    excited: NDArray[np.bool_],
) -> NDArray[np.complex128]:
    """Hv for several inputs: per output and line, the eigenvector ``a`` of the smallest
    eigenvalue of ``[[Gff, g], [g^H, Gxx_o]]`` (``g = gfx[:, o]``) gives ``H_o = -a[:n] /
    a[n]``, the total-least-squares fit of ``x_o = H_o f``."""
    n_in, n_out, n_freq = gfx.shape
    values = np.zeros((n_out, n_in, n_freq), dtype=np.complex128)
    lines = np.flatnonzero(excited)
    k = lines.size
    matrix = np.zeros((n_out, k, n_in + 1, n_in + 1), dtype=np.complex128)
    matrix[:, :, :n_in, :n_in] = np.moveaxis(gff[:, :, lines], -1, 0)[np.newaxis]
    g = np.moveaxis(gfx[:, :, lines], 0, -1)  # (n_out, k, n_in)
    matrix[:, :, :n_in, n_in] = g
    matrix[:, :, n_in, :n_in] = np.conj(g)
    matrix[:, :, n_in, n_in] = gxx[:, lines]
    _, vectors = np.linalg.eigh(matrix)
    smallest = vectors[..., 0]  # (n_out, k, n_in + 1), eigenvalues ascending
    last = smallest[..., n_in]
    ok = np.abs(last) > 0
    h = np.zeros((n_out, k, n_in), dtype=np.complex128)
    h[ok] = -smallest[..., :n_in][ok] / last[ok][:, np.newaxis]
    values[:, :, lines] = h.transpose(0, 2, 1)
    return values


def _names(channels: Sequence[str] | str) -> list[str]:
    return [channels] if isinstance(channels, str) else list(channels)


def _path_of(record: RecordLike) -> str | None:
    source = getattr(record, "source", None)
    return None if source is None else getattr(source, "path", None)


def _all_names(record: RecordLike) -> str:
    return ", ".join(ch.name for ch in record.channels)


def _default_inputs(record: RecordLike, path: str | None) -> list[str]:
    names = [ch.name for ch in record.channels if ch.quantity.is_load]
    if not names:
        raise ChannelError(
            "force",
            f"the record has no force or moment channel (channels: {_all_names(record)}); "
            "an FRF needs a measured input",
            path if path is not None else "<record>",
        )
    return names


def _default_outputs(record: RecordLike, path: str | None) -> list[str]:
    names = [ch.name for ch in record.channels if ch.quantity.is_motion]
    if not names:
        raise ChannelError(
            "response",
            f"the record has no motion channel (channels: {_all_names(record)})",
            path if path is not None else "<record>",
        )
    return names


def _frf_quantity(
    record: RecordLike, inputs: list[str], outputs: list[str], path: str | None
) -> FRFQuantity:
    """The FRF form set by the outputs; checks inputs are loads and outputs are motions."""
    by_name: dict[str, Channel] = {ch.name: ch for ch in record.channels}
    for name in inputs + outputs:
        if name not in by_name:
            raise ChannelError(name, f"no such channel (channels: {_all_names(record)})", path)
    for name in inputs:
        if not by_name[name].quantity.is_load:
            raise ChannelError(
                name,
                f"measures {by_name[name].quantity.value}; an FRF input must be a force or "
                "moment",
                path,
            )
    orders = {}
    for name in outputs:
        order = by_name[name].quantity.derivative_order
        if order is None:
            raise ChannelError(
                name,
                f"measures {by_name[name].quantity.value}; an FRF output must be a motion",
                path,
            )
        orders.setdefault(order, name)
    if len(orders) > 1:
        kinds = ", ".join(f"{by_name[n].quantity.value} ({n})" for n in orders.values())
        raise ChannelError(
            list(orders.values())[1],
            f"outputs mix {kinds}; estimate each kind separately (one FRF form each)",
            path,
        )
    return FRFQuantity.from_order(next(iter(orders)))


def estimate_impact_frf(
    records: Sequence[Record] | Record,
    *,
    force: str | None = None,
    outputs: Sequence[str] | str | None = None,
    estimator: FRFEstimator = "H1",
    settings: ImpactSettings | None = None,
) -> tuple[FRF, ImpactSpectra]:
    """FRF of an impact (hammer) test: one frame per hit, averaged over every hit.

    Parameters
    ----------
    records : Record or sequence of Record
        The records of one test; each may hold several hits (:mod:`modalid.impact`).
    force : str, optional
        The hammer's channel. Default: the only force channel.
    outputs : str or sequence of str, optional
        Response channels; default every motion channel.
    estimator : {"H1", "H2", "Hv"}
        See :func:`estimate_frf`.
    settings : ImpactSettings, optional
        Trigger, frame, windows and checks; default ``ImpactSettings()``.

    Returns
    -------
    frf : FRF
        ``n_averages`` = hits used; ``window_decay_rate`` = the exponential window's rate;
        no coherence with one hit (it is undefined); every hit and its checks in
        ``source.settings["impact"]``.
    impact : ImpactSpectra
        The hits, accepted or rejected with their reasons, and the notes.

    Raises
    ------
    ChannelError
        If there is no force channel or several and none is named, or a channel is
        missing or of the wrong kind.
    ImpactError
        See :func:`modalid.impact.impact_spectra`.
    """
    records = [records] if isinstance(records, Record) else list(records)
    first = records[0]
    path = _path_of(first)
    if force is None:
        loads = _default_inputs(first, path)
        if len(loads) > 1:
            raise ChannelError(loads[1], f"an impact test has one hammer channel; the record "
                               f"has {len(loads)} load channels ({', '.join(loads)}): name "
                               "the hammer's", path)
        force = loads[0]
    out_names = _names(outputs) if outputs is not None else _default_outputs(first, path)
    quantity = FRFQuantity(_frf_quantity(first, [force], out_names, path))
    impact = impact_spectra(records, force, out_names, settings)
    frf = frf_from_spectra(impact.spectra, estimator=estimator, quantity=quantity,
                           parent=first.source, pod_length=first.pod_length)
    parents = tuple(r.source for r in records if r.source is not None)
    source = Source(settings={**frf.source.settings, "impact": impact.to_dict()},
                    parents=parents) if frf.source is not None else None
    return replace(frf, source=source), impact


def estimate_roving_frf(
    records: Sequence[Record],
    *,
    force: str | None = None,
    outputs: Sequence[str] | str | None = None,
    estimator: FRFEstimator = "H1",
    settings: ImpactSettings | None = None,
) -> tuple[FRF, list[ImpactSpectra]]:
    """FRF matrix of a roving-hammer test: one column per hammer DOF.

    The records are grouped by the (node, direction) of their force channel, in the order
    the DOFs first appear; each group's hits give one column (:func:`estimate_impact_frf`),
    and the columns are joined (:func:`modalid.frf.combine_inputs`) into outputs x hammer
    points, each input named by its DOF (``"3+Z"``). ``FRF.reciprocal()`` then turns it
    into hammer points x one input, whose fit gives mode shapes over the hammer points.

    Returns
    -------
    frf : FRF
        Without coherence (each column has its own; they are in the parts' provenance).
    impacts : list of ImpactSpectra
        One per hammer DOF, in column order.

    Raises
    ------
    ChannelError
        If a record's force channel has no node (the hammer point is unknown).
    """
    groups: dict[tuple[int, str | None], list[Record]] = {}
    for record in records:
        name = force
        if name is None:
            loads = _default_inputs(record, _path_of(record))
            name = loads[0]
        channel = record.channel(name)
        if channel.node is None:
            raise ChannelError(name, "has no node: a roving-hammer test needs the hammer "
                               "point of every record (node and direction)", _path_of(record))
        groups.setdefault((channel.node, channel.direction), []).append(record)
    columns, impacts = [], []
    for group in groups.values():
        frf, impact = estimate_impact_frf(group, force=force, outputs=outputs,
                                          estimator=estimator, settings=settings)
        load = frf.inputs[0]
        label = f"{load.node}{load.direction or ''}"
        columns.append(replace(frf, inputs=(replace(load, name=label),)))
        impacts.append(impact)
    return combine_inputs(columns), impacts
