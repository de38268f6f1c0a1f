"""Uncertainty that covers what repeats show: the noise covariance combined with a jackknife
over groups of averages or hits.

The covariance of a single fit (the sandwich of :mod:`modalid.identify._modal`, or the
bootstrap of the non-parametric methods) treats the residual of every line as independent
noise. Real FRFs break that: the lines of a windowed segment are correlated (an exponential
or Hann window spreads each line's noise over its neighbours), hit-to-hit changes of the
force spectrum, of the hit point and of the structure itself (temperature, mounting) move
the modes between repeats, and none of that is in the residual of the averaged FRF. On impact
records the f_n spread between hits is several times the sandwich std.

:func:`with_repeat_uncertainty` takes the FRFs of ``G`` independent groups of the same test
(each hit of an impact test, or each block of averages of a long record) and refits the mode
on each leave-one-group-out average, with the method, band and settings of the original fit.
The jackknife covariance of the parameter vector,

    C_jack = (G - 1) / G * sum_i (theta_(i) - theta_mean) (theta_(i) - theta_mean)^T,

estimates the covariance of the fit of all ``G`` groups (Efron & Stein; it needs no model of
where the scatter comes from). The reported covariance is the smallest simple upper bound of
both: ``C = C_noise + P+(C_jack - C_noise)`` with ``P+`` the positive part (negative
eigenvalues set to 0), so that ``C >= C_noise`` and ``C >= C_jack``: a jackknife over few
groups, itself uncertain by ``sqrt(2 / (G - 1))``, never lowers a std below the noise one.
``std_kind`` says which dominates f_n and zeta: ``"noise"`` or ``"repeats"``.

With few groups the jackknife std is a rough number (``G = 3``: a factor ~2 either way); at
least 3 groups are required, and 8 or more make ``z``-scores close to unit spread.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from modalid.errors import FitError
from modalid.frf import FRF
from modalid.identify.sdof import ModeEstimate, fit_mode

__all__ = ["MIN_GROUPS", "with_repeat_uncertainty"]

MIN_GROUPS = 3  # a jackknife over fewer groups does not estimate a spread

_OPTIONS = {
    "sdof": ("residuals", "max_fit_error"),
    "circle": ("n_bootstrap", "seed", "max_fit_error"),
    "halfpower": ("n_bootstrap", "seed", "max_fit_error"),
    "peak": ("n_bootstrap", "seed", "max_fit_error"),
}


def with_repeat_uncertainty(mode: ModeEstimate, groups: Sequence[FRF]) -> ModeEstimate:
    """``mode`` with its covariance widened to cover the scatter between groups.

    Parameters
    ----------
    mode : ModeEstimate
        A single-mode fit (``"sdof"``, ``"circle"``, ``"halfpower"`` or ``"peak"``) of the
        FRF of all groups together.
    groups : sequence of FRF
        The FRFs of the independent groups (hits, blocks of averages) of the same test: same
        frequency axis, channels and form as the fitted FRF, at least :data:`MIN_GROUPS`.

    Returns
    -------
    ModeEstimate
        Same values; covariance, ``f_n_std`` and ``zeta_std`` combined (module docstring);
        ``std_kind`` ``"noise"`` or ``"repeats"``; the settings record ``n_groups`` and the
        noise and repeat stds of ``f_n`` and ``zeta``.

    Raises
    ------
    ValueError
        Fewer than :data:`MIN_GROUPS` groups, groups on different axes or channels, or a
        method that cannot be refitted here.
    FitError
        When the refit of a leave-one-group-out average fails (the group named).
    """
    if mode.method not in _OPTIONS:
        raise ValueError(f"repeat uncertainty needs a single-mode fit, not {mode.method!r}")
    if not mode.is_resolved:
        raise ValueError("the mode is not resolved (zeta is a bound): no std to widen")
    if len(groups) < MIN_GROUPS:
        raise ValueError(f"a jackknife needs at least {MIN_GROUPS} groups, got {len(groups)}")
    first = groups[0]
    for index, group in enumerate(groups):
        if (group.freq.shape != first.freq.shape or not np.allclose(group.freq, first.freq)
                or group.output_names != first.output_names
                or group.input_names != first.input_names or group.quantity != first.quantity):
            raise ValueError(f"group {index + 1} of {len(groups)} differs from group 1 in its "
                             "frequency axis, channels or form")
    options: dict[str, Any] = {key: mode.settings[key] for key in _OPTIONS[mode.method]
                               if key in mode.settings}
    values = np.stack([g.values for g in groups])
    total = values.sum(axis=0)
    thetas = []
    for index in range(len(groups)):
        others = replace(first, values=(total - values[index]) / (len(groups) - 1),
                         coherence=None)
        try:
            refit = fit_mode(others, mode.band, method=mode.method,  # type: ignore[arg-type]
                             output=mode.output.name, input=mode.input.name, **options)
        except FitError as err:
            raise FitError(f"jackknife without group {index + 1} of {len(groups)}: {err}",
                           band=mode.band) from err
        thetas.append(refit.parameter_vector())
    jack = _jackknife_covariance(np.array(thetas))
    combined = _upper_bound(mode.covariance, jack)
    std = np.sqrt(np.clip(np.diag(combined), 0.0, None))
    noise_std = np.sqrt(np.clip(np.diag(mode.covariance)[:2], 0.0, None))
    repeat_std = np.sqrt(np.clip(np.diag(jack)[:2], 0.0, None))
    kind = "repeats" if np.any(repeat_std > noise_std) else "noise"
    settings = {
        **mode.settings, "n_groups": len(groups),
        "f_n_std_noise": float(noise_std[0]), "zeta_std_noise": float(noise_std[1]),
        "f_n_std_repeats": float(repeat_std[0]), "zeta_std_repeats": float(repeat_std[1]),
    }
    return replace(mode, covariance=combined, f_n_std=float(std[0]), zeta_std=float(std[1]),
                   std_kind=kind, settings=settings)


def _jackknife_covariance(thetas: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(G - 1) / G * sum (theta_i - mean)(theta_i - mean)^T`` of leave-one-out estimates."""
    n = thetas.shape[0]
    centred = thetas - thetas.mean(axis=0)
    return np.asarray((n - 1) / n * centred.T @ centred, dtype=float)


def _upper_bound(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """``a + P+(b - a)``: positive semi-definite, ``>= a`` and ``>= b`` (Loewner order)."""
    # parameters of very different units: decompose the difference in scaled coordinates
    scale = np.sqrt(np.abs(np.diag(a)) + np.abs(np.diag(b)))
    scale[scale == 0] = 1.0
    difference = (b - a) / np.outer(scale, scale)
    eigenvalues, vectors = np.linalg.eigh(0.5 * (difference + difference.T))
    positive = (vectors * np.clip(eigenvalues, 0.0, None)) @ vectors.T
    return np.asarray(a + positive * np.outer(scale, scale), dtype=float)
