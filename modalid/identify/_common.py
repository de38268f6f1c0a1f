"""Helpers the identification modules share (:mod:`~modalid.identify.sdof`,
:mod:`~modalid.identify.mdof`, :mod:`modalid.stiffness`): choosing and checking the FRF a fit
reads, the model FRF a fit returns, and JSON numbers."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from modalid.errors import ChannelError, FitError
from modalid.frf import FRF, FRFQuantity
from modalid.records import Channel, Source
from modalid.units import Quantity

MIN_LINES = 8  # fewest frequency lines a band must hold for any fit


def json_float(value: float) -> float | None:
    """``value`` as a float, or None when it is NaN or infinite (JSON has no NaN)."""
    return float(value) if np.isfinite(value) else None


def model_frf(
    freq: NDArray[np.float64], values: NDArray[np.complex128], form: FRFQuantity,
    outputs: tuple[Channel, ...], inputs: tuple[Channel, ...], decay_rate: float, method: str,
) -> FRF:
    """A fitted model as an FRF on ``freq`` [Hz], outputs as motions of ``form``."""
    motions = [_motion_channel(ch, form) for ch in outputs]
    return FRF(
        freq=freq, values=values, quantity=form, outputs=tuple(motions), inputs=inputs,
        estimator="model", window_decay_rate=decay_rate,
        source=Source(settings={"model": f"modalid.identify ({method})"}),
    )


def _motion_channel(channel: Channel, form: FRFQuantity) -> Channel:
    angular = channel.quantity in (Quantity.ANGLE, Quantity.ANGULAR_VELOCITY,
                                   Quantity.ANGULAR_ACCELERATION)
    family = (
        (Quantity.ANGLE, Quantity.ANGULAR_VELOCITY, Quantity.ANGULAR_ACCELERATION)
        if angular
        else (Quantity.DISPLACEMENT, Quantity.VELOCITY, Quantity.ACCELERATION)
    )
    return replace(channel, quantity=family[form.order], unit="")


# -- selection and checks -------------------------------------------------------------------


def select_pair(frf: FRF, output: str | None, input: str | None) -> FRF:
    """The FRF of one output / input pair, by name or as the only one, checked for form.

    Raises
    ------
    ChannelError
        If a name is unknown, a choice is ambiguous, the output is not a motion or the input
        is not a force or moment.
    """
    if output is None and frf.n_outputs > 1:
        raise ChannelError(
            ",".join(frf.output_names),
            f"the FRF has {frf.n_outputs} outputs; name one with output=",
        )
    if input is None and frf.n_inputs > 1:
        raise ChannelError(
            ",".join(frf.input_names), f"the FRF has {frf.n_inputs} inputs; name one with input="
        )
    pair = frf.select(output, input)
    check_form(pair)
    return pair


def check_form(frf: FRF) -> None:
    """Raise ChannelError unless every output is a motion and every input a load."""
    for channel in frf.outputs:
        if not channel.quantity.is_motion:
            raise ChannelError(
                channel.name,
                f"output measures {channel.quantity.value}; a modal fit needs an FRF of "
                "motion (displacement, velocity or acceleration) over force",
            )
    for channel in frf.inputs:
        if not channel.quantity.is_load:
            raise ChannelError(channel.name, "input is not a force or moment")


def band_lines(frf: FRF, band: Sequence[float], *, min_lines: int = MIN_LINES) -> FRF:
    """The FRF on the lines of ``band`` [Hz] (0 Hz excluded), checked against its axis.

    Raises
    ------
    FitError
        If the band is not an increasing pair of finite numbers, reaches outside the FRF's
        frequency axis, or holds fewer than ``min_lines`` lines.
    """
    if len(band) != 2:
        raise FitError(f"a band is (f_min, f_max) in Hz, got {band!r}")
    f_min, f_max = float(band[0]), float(band[1])
    key = (f_min, f_max)
    if not (np.isfinite(f_min) and np.isfinite(f_max) and 0 <= f_min < f_max):
        raise FitError(f"band [{f_min:g}, {f_max:g}] Hz is not 0 <= f_min < f_max", band=key)
    lo, hi = float(frf.freq[0]), float(frf.freq[-1])
    tolerance = 1e-9 * max(hi, 1.0)
    if f_min < lo - tolerance or f_max > hi + tolerance:
        raise FitError(
            f"band [{f_min:g}, {f_max:g}] Hz reaches outside the FRF's frequency axis "
            f"[{lo:g}, {hi:g}] Hz",
            band=key,
        )
    part = frf.band(max(f_min, np.nextafter(0.0, 1.0)), f_max)
    if part.freq.size < min_lines:
        raise FitError(
            f"band [{f_min:g}, {f_max:g}] Hz holds {part.freq.size} lines (line spacing "
            f"{frf.df:g} Hz); at least {min_lines} are needed",
            band=key,
        )
    return part
