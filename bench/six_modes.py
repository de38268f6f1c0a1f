"""The six-mode test system shared by the identification benchmarks (as in the tests).

Six beam-like modes (410 to 3470 Hz; 1540 and 1586.2 Hz are 3 % apart) at six
accelerometers, two shakers at outputs 1 and 4, accelerance 0-4 kHz at 1 Hz, complex Gaussian
noise ``SNR_DB`` below each FRF's RMS.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from modalid.frf import FRF
from modalid.synth import ModalModel

F_N = np.array([410.0, 980.0, 1540.0, 1586.2, 2630.0, 3470.0])  # [Hz]; 1586.2 = 1.03 * 1540
ZETA = np.array([0.020, 0.015, 0.012, 0.018, 0.025, 0.020])
BAND = (100.0, 4000.0)  # [Hz]
SNR_DB = 40.0


def system() -> ModalModel:
    """Six beam-like modes at six outputs, two inputs at outputs 1 and 4."""
    positions = (np.arange(6) + 0.5) / 6
    shapes = np.sin(np.outer(positions, np.arange(1, 7)) * np.pi)  # (dof, mode)
    constants = np.einsum("or,ir->roi", shapes, shapes[[0, 3]])
    return ModalModel(F_N, ZETA, constants)


def noisy_frf(model: ModalModel, seed: int) -> FRF:
    """The model's accelerance on 0-4000 Hz at 1 Hz, with noise ``SNR_DB`` below its RMS."""
    freq = np.arange(0.0, 4000.0 + 0.5, 1.0)
    frf = model.frf(freq, quantity="accelerance")
    rng = np.random.default_rng(seed)
    rms = np.sqrt(np.mean(np.abs(frf.values) ** 2, axis=-1, keepdims=True))
    sigma = rms * 10 ** (-SNR_DB / 20)
    noise = sigma * (rng.standard_normal(frf.values.shape)
                     + 1j * rng.standard_normal(frf.values.shape)) / np.sqrt(2)
    return replace(frf, values=frf.values + noise)
