"""Frequency response functions: the container shared by measured and modelled data.

Convention: ``values[o, i, k]`` is output ``o`` over input ``i`` at ``freq[k]``, for a time
dependence ``exp(+j omega t)``: a response ``x(t) = Re(X exp(j omega t))`` to a load
``f(t) = Re(F exp(j omega t))`` gives ``H = X / F``. For a mass-spring-damper this is
``H = 1 / (k - omega^2 m + j omega c)``, whose phase runs from 0 to -180 degrees.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from enum import StrEnum
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from modalid._validate import as_complex_array, as_float_array, require_increasing
from modalid.errors import ChannelError
from modalid.records import Channel, Source
from modalid.units import Quantity

__all__ = ["FRF", "Estimator", "FRFQuantity", "combine_inputs"]

Estimator = Literal["H1", "H2", "Hv", "model", "file"]


class FRFQuantity(StrEnum):
    """Form of an FRF: which derivative of the motion is over the load."""

    RECEPTANCE = "receptance"  # displacement / force [m/N]
    MOBILITY = "mobility"  # velocity / force [m/(N s)]
    ACCELERANCE = "accelerance"  # acceleration / force [m/(N s^2)]

    @property
    def order(self) -> int:
        """Time-derivative order of the motion (0, 1, 2)."""
        return {"receptance": 0, "mobility": 1, "accelerance": 2}[self.value]

    @classmethod
    def from_order(cls, order: int) -> FRFQuantity:
        """The form whose motion has time-derivative ``order``."""
        return [cls.RECEPTANCE, cls.MOBILITY, cls.ACCELERANCE][order]


_LINEAR = (Quantity.DISPLACEMENT, Quantity.VELOCITY, Quantity.ACCELERATION)
_ANGULAR = (Quantity.ANGLE, Quantity.ANGULAR_VELOCITY, Quantity.ANGULAR_ACCELERATION)


def _motion_of_order(quantity: Quantity, order: int) -> Quantity:
    family = _ANGULAR if quantity in _ANGULAR else _LINEAR
    return family[order]


@dataclass(frozen=True, slots=True)
class FRF:
    """Frequency response functions of several outputs to several inputs.

    Parameters
    ----------
    freq : ndarray, shape (n_freq,)
        Frequency axis [Hz], strictly increasing, >= 0.
    values : ndarray of complex, shape (n_outputs, n_inputs, n_freq)
        FRF values in SI units (output unit per input unit); frequency is the last axis.
    quantity : FRFQuantity
        Receptance, mobility or accelerance.
    outputs, inputs : tuple of Channel
        One per output row / input column.
    coherence : ndarray, shape (n_outputs, n_freq), optional
        Ordinary coherence (one input) or multiple coherence (several inputs), in [0, 1].
    estimator : {"H1", "H2", "Hv", "model", "file"}
        How the values were obtained.
    n_averages : int, optional
        Number of Welch segments averaged.
    window_decay_rate : float
        Decay rate ``sigma_w = 1 / tau`` [1/s] of an exponential response window applied
        before estimation (0 when none). It adds ``sigma_w / omega_n`` to the damping ratio
        of a mode at ``omega_n``; fits remove it.
    source : Source, optional
        Provenance: input records and estimation settings.
    pod_length : float, optional
        Pod length of the test the FRF was measured at [m], > 0 (from the record, kept by
        the UFF and CSV FRF files).
    """

    freq: NDArray[np.float64]
    values: NDArray[np.complex128]
    quantity: FRFQuantity
    outputs: tuple[Channel, ...]
    inputs: tuple[Channel, ...]
    coherence: NDArray[np.float64] | None = None
    estimator: Estimator = "H1"
    n_averages: int | None = None
    window_decay_rate: float = 0.0
    source: Source | None = None
    pod_length: float | None = None

    def __post_init__(self) -> None:
        freq = as_float_array(self.freq, "freq", ndim=1)
        require_increasing(freq, "freq")
        if freq.size and freq[0] < 0:
            raise ValueError(f"freq must be >= 0 Hz, starts at {freq[0]:g}")
        values = np.asarray(self.values)
        if values.ndim == 1:
            values = values[np.newaxis, np.newaxis, :]
        values = as_complex_array(values, "FRF values", ndim=3)
        outputs, inputs = tuple(self.outputs), tuple(self.inputs)
        if values.shape != (len(outputs), len(inputs), freq.size):
            raise ValueError(
                f"values shape {values.shape} does not match "
                f"({len(outputs)} outputs, {len(inputs)} inputs, {freq.size} frequencies)"
            )
        for channel in inputs:
            if not channel.quantity.is_load:
                raise ChannelError(channel.name, f"an FRF input must be a force or moment, "
                                   f"not {channel.quantity.value}")
        quantity = FRFQuantity(self.quantity)
        for channel in outputs:
            if channel.quantity.derivative_order not in (None, quantity.order):
                raise ChannelError(
                    channel.name,
                    f"output measures {channel.quantity.value}, which does not fit a "
                    f"{quantity.value} FRF",
                )
        object.__setattr__(self, "freq", freq)
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "quantity", quantity)
        object.__setattr__(self, "outputs", outputs)
        object.__setattr__(self, "inputs", inputs)
        if self.coherence is not None:
            coherence = as_float_array(self.coherence, "coherence")
            if coherence.ndim == 1:
                coherence = coherence[np.newaxis, :]
                coherence.setflags(write=False)
            if coherence.shape != (len(outputs), freq.size):
                raise ValueError(
                    f"coherence shape {coherence.shape} != ({len(outputs)}, {freq.size})"
                )
            object.__setattr__(self, "coherence", coherence)
        if not np.isfinite(self.window_decay_rate) or self.window_decay_rate < 0:
            raise ValueError(f"window_decay_rate must be >= 0, got {self.window_decay_rate}")
        if self.pod_length is not None and not (np.isfinite(self.pod_length)
                                                and self.pod_length > 0):
            raise ValueError(f"pod_length must be > 0 m, got {self.pod_length}")

    # -- axes ---------------------------------------------------------------------------
    @property
    def omega(self) -> NDArray[np.float64]:
        """Angular frequency ``2 pi freq`` [rad/s]."""
        return 2.0 * np.pi * self.freq

    @property
    def df(self) -> float:
        """Frequency resolution [Hz] (spacing of the first two lines)."""
        return float(self.freq[1] - self.freq[0]) if self.freq.size > 1 else 0.0

    @property
    def n_outputs(self) -> int:
        """Number of outputs."""
        return len(self.outputs)

    @property
    def n_inputs(self) -> int:
        """Number of inputs."""
        return len(self.inputs)

    @property
    def output_names(self) -> tuple[str, ...]:
        """Output channel names."""
        return tuple(ch.name for ch in self.outputs)

    @property
    def input_names(self) -> tuple[str, ...]:
        """Input channel names."""
        return tuple(ch.name for ch in self.inputs)

    # -- selection ----------------------------------------------------------------------
    def _find(self, channels: tuple[Channel, ...], name: str, role: str) -> int:
        for i, channel in enumerate(channels):
            if channel.name == name:
                return i
        names = ", ".join(ch.name for ch in channels)
        raise ChannelError(name, f"no such {role} (available: {names})")

    def select(self, output: str | None = None, input: str | None = None) -> FRF:
        """The FRF restricted to one output and / or one input, by channel name."""
        rows = (
            range(self.n_outputs)
            if output is None
            else [self._find(self.outputs, output, "output")]
        )
        cols = range(self.n_inputs) if input is None else [self._find(self.inputs, input, "input")]
        rows, cols = list(rows), list(cols)
        coherence = None if self.coherence is None else self.coherence[rows]
        return replace(
            self,
            values=self.values[np.ix_(rows, cols, range(self.freq.size))],
            outputs=tuple(self.outputs[r] for r in rows),
            inputs=tuple(self.inputs[c] for c in cols),
            coherence=coherence,
        )

    def band(self, f_min: float, f_max: float) -> FRF:
        """The FRF on the lines with ``f_min <= freq <= f_max`` [Hz]."""
        keep = (self.freq >= f_min) & (self.freq <= f_max)
        coherence = None if self.coherence is None else self.coherence[:, keep]
        return replace(
            self, freq=self.freq[keep], values=self.values[:, :, keep], coherence=coherence
        )

    # -- forms --------------------------------------------------------------------------
    def to(self, quantity: FRFQuantity | str) -> FRF:
        """The same FRF in another form, multiplying by ``(j omega)**n``.

        Going to a lower derivative (accelerance -> receptance) divides by ``(j omega)**n``,
        which is undefined at 0 Hz: that line is left out of the result.
        """
        target = FRFQuantity(quantity)
        power = target.order - self.quantity.order
        if power == 0:
            return self
        freq, values, coherence = self.freq, self.values, self.coherence
        if power < 0 and freq[0] == 0.0:
            freq, values = freq[1:], values[:, :, 1:]
            coherence = None if coherence is None else coherence[:, 1:]
        factor = (1j * 2.0 * np.pi * freq) ** power
        outputs = tuple(
            replace(ch, quantity=_motion_of_order(ch.quantity, target.order), unit="")
            if ch.quantity.is_motion
            else ch
            for ch in self.outputs
        )
        return replace(
            self,
            freq=freq,
            values=values * factor,
            quantity=target,
            outputs=outputs,
            coherence=coherence,
        )

    # -- degrees of freedom -----------------------------------------------------------------
    @property
    def output_dofs(self) -> tuple[tuple[int | None, str | None], ...]:
        """(node, direction) of each output (response DOF); None where not known."""
        return tuple((ch.node, ch.direction) for ch in self.outputs)

    @property
    def input_dofs(self) -> tuple[tuple[int | None, str | None], ...]:
        """(node, direction) of each input (reference DOF); None where not known."""
        return tuple((ch.node, ch.direction) for ch in self.inputs)

    def reciprocal(self) -> FRF:
        """The FRF matrix transposed by Maxwell-Betti reciprocity, ``H_ij = H_ji``.

        A roving-hammer test (one accelerometer, N hammer points) is one output by N
        inputs; for a linear, reciprocal structure it equals the test with N accelerometers
        at the hammer points and the hammer at the accelerometer, N outputs by one input,
        whose fit gives mode shapes over the hammer points. Outputs and inputs swap their
        DOFs (node, direction); each new output measures the motion of the FRF's form and
        is named by its DOF (``"3+Z"``) where known, each new input is a force (a moment
        for an angular motion).

        Returns
        -------
        FRF
            ``values[i, o, k]`` of this FRF at ``[o, i, k]``; coherence kept for one output
            and one input only (it belongs to an output of a given set of inputs, which the
            transpose does not keep), n_averages, window decay rate and source kept, with
            ``reciprocity: true`` in the source settings.

        Raises
        ------
        ChannelError
            If an output is not a linear / angular motion matching its input's kind (a
            force input needs a linear motion output, a moment input an angular one).
        """
        motion = {0: (Quantity.DISPLACEMENT, Quantity.ANGLE),
                  1: (Quantity.VELOCITY, Quantity.ANGULAR_VELOCITY),
                  2: (Quantity.ACCELERATION, Quantity.ANGULAR_ACCELERATION)}[self.quantity.order]
        outputs = []
        for load in self.inputs:
            angular = load.quantity is Quantity.MOMENT
            outputs.append(Channel(_dof_label(load), motion[int(angular)], node=load.node,
                                   direction=load.direction))
        inputs = []
        for out in self.outputs:
            angular = out.quantity in _ANGULAR
            inputs.append(Channel(_dof_label(out), Quantity.MOMENT if angular else
                                  Quantity.FORCE, node=out.node, direction=out.direction))
        for new, old in zip(inputs, self.outputs, strict=True):
            if (new.quantity is Quantity.MOMENT) != (old.quantity in _ANGULAR) or \
                    not old.quantity.is_motion:
                raise ChannelError(old.name, "reciprocity needs motion outputs")
        _unique(outputs, "output")
        _unique(inputs, "input")
        source = None if self.source is None else Source(
            settings={**self.source.settings, "reciprocity": True}, parents=(self.source,))
        coherence = self.coherence if self.n_outputs == self.n_inputs == 1 else None
        return replace(self, values=np.swapaxes(self.values, 0, 1), outputs=tuple(outputs),
                       inputs=tuple(inputs), coherence=coherence, source=source)

    def dynamic_stiffness(self) -> NDArray[np.complex128]:
        """Dynamic stiffness ``F / X`` (inverse receptance) per output / input pair [N/m].

        Returns
        -------
        ndarray of complex, shape (n_outputs, n_inputs, n_freq')
            Element-wise ``1 / H_receptance``; the 0 Hz line is left out when the FRF is not a
            receptance (see :meth:`to`). The frequency axis is ``self.to("receptance").freq``.
        """
        receptance = self.to(FRFQuantity.RECEPTANCE)
        with np.errstate(divide="ignore"):
            return 1.0 / receptance.values


def _dof_label(channel: Channel) -> str:
    """``"3+Z"`` for a channel at node 3, direction +Z; its name when the DOF is unknown."""
    if channel.node is None:
        return channel.name
    return f"{channel.node}{channel.direction or ''}"


def _unique(channels: list[Channel], role: str) -> None:
    names = [ch.name for ch in channels]
    for name in names:
        if names.count(name) > 1:
            raise ChannelError(name, f"two {role}s at the DOF '{name}': reciprocity needs "
                               "distinct DOFs")


def combine_inputs(frfs: list[FRF]) -> FRF:
    """One FRF matrix from FRFs of the same outputs to different inputs (a roving hammer).

    Parameters
    ----------
    frfs : list of FRF
        Same frequency axis, quantity and outputs (by name and DOF); each with its own
        inputs, at distinct DOFs.

    Returns
    -------
    FRF
        Outputs x (all inputs, in order); coherence kept only when every part has one
        input (each column's ordinary coherence then lies in ``source.settings``), else
        None; ``n_averages`` the smallest of the parts; the parts as source parents.

    Raises
    ------
    ValueError
        If the parts differ in axis, form, outputs or window decay rate.
    ChannelError
        If two inputs share a name.
    """
    if not frfs:
        raise ValueError("no FRFs to combine")
    first = frfs[0]
    for other in frfs[1:]:
        if (other.freq.shape != first.freq.shape or not np.array_equal(other.freq, first.freq)
                or other.quantity is not first.quantity or other.outputs != first.outputs
                or other.window_decay_rate != first.window_decay_rate):
            raise ValueError("FRFs to combine must share the frequency axis, form, outputs and "
                             "window decay rate")
    inputs = [ch for frf in frfs for ch in frf.inputs]
    _unique(inputs, "input")
    averages = [frf.n_averages for frf in frfs if frf.n_averages is not None]
    parents = tuple(frf.source for frf in frfs if frf.source is not None)
    return replace(first, values=np.concatenate([frf.values for frf in frfs], axis=1),
                   inputs=tuple(inputs), coherence=None,
                   n_averages=min(averages) if averages else None,
                   source=Source(settings={"combined": len(frfs)}, parents=parents))
