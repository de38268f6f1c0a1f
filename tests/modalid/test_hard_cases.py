"""Hard cases for automatic identification (no frequencies given), with known truth.

Each case is an exact modal FRF (``modalid.synth.ModalModel``) plus complex Gaussian noise of
a stated level relative to each FRF's RMS. Pass: every true mode found, none spurious,
``f_n`` within 0.05 % and ``zeta`` within 5 % (relative). The tolerances hold at these noise
levels because a mode's ``f_n`` scatters by about ``zeta f_n / sqrt(lines in its band)``
times the relative noise at its peak, well below 0.05 %; ``zeta`` scatters about ``1/zeta``
times more. The fast cases run in the default suite; ``bench/bench_hard_cases.py`` runs all
of them (this module's :data:`CASES`) over several seeds.
"""

from dataclasses import dataclass, replace

import numpy as np
import pytest

from modalid.frf import FRF
from modalid.identify import fit_mdof
from modalid.synth import ModalModel

F_TOL = 5e-4  # 0.05 %
ZETA_TOL = 0.05  # 5 %


@dataclass(frozen=True)
class Case:
    name: str
    model: ModalModel
    freq: np.ndarray
    band: tuple[float, float]
    noise: float  # complex noise RMS relative to each FRF's RMS
    method: str = "plscf"
    fast: bool = True


def _beam(n_points, positions=None):
    x = (np.arange(n_points) + 0.5) / n_points if positions is None else np.asarray(positions)
    return lambda modes: np.sin(np.outer(x, np.arange(1, modes + 1)) * np.pi)


def _model(f_n, zeta, outputs, inputs, scale=None):
    f_n, zeta = np.asarray(f_n, float), np.asarray(zeta, float)
    shapes = _beam(12)(f_n.size)
    constants = np.einsum("or,ir->roi", shapes[outputs], shapes[inputs]) * 1e3
    if scale is not None:
        constants = constants * np.asarray(scale, float)[:, None, None]
    return ModalModel(f_n, zeta, constants)


LINES = np.arange(0.0, 2000.5, 1.0)

CASES = (
    # weak, 4 %-damped mode at the low end beside lightly damped modes 30 dB stronger
    Case("wide dynamic range",
         _model([120.0, 480.0, 910.0, 1330.0, 1720.0], [0.04, 0.008, 0.01, 0.008, 0.012],
                [0, 2, 4, 7, 9], [1], scale=[0.03, 1, 1, 1, 1]),
         LINES, (50.0, 2000.0), 3e-4),
    # two modes 3 % apart, two shakers that see them differently
    Case("close pair 3 %",
         _model([600.0, 618.0, 1100.0], [0.008, 0.01, 0.01], [0, 3, 5, 8], [1, 6]),
         LINES, (300.0, 1500.0), 1e-3),
    # roving hammer: one accelerometer, three hammer points
    Case("roving hammer 1 x 3",
         _model([110.0, 240.0, 385.0, 520.0, 700.0, 880.0],
                [0.02, 0.015, 0.012, 0.018, 0.02, 0.01], [1], [0, 4, 8]),
         np.arange(0.0, 1000.5, 1.0), (20.0, 1000.0), 3e-3),
    # 20 dB SNR
    Case("low SNR 20 dB",
         _model([250.0, 640.0, 1180.0], [0.02, 0.015, 0.02], [0, 3, 5, 9], [2]),
         LINES, (100.0, 1500.0), 0.1, fast=False),
    # heavy damping, 5-10 %
    Case("high damping 5-10 %",
         _model([300.0, 700.0, 1300.0], [0.05, 0.08, 0.10], [0, 3, 5, 9], [2]),
         LINES, (100.0, 2000.0), 1e-3),
    # a mode two half-power bandwidths inside the band edge
    Case("mode near a band edge",
         _model([420.0, 800.0, 1230.0], [0.01, 0.012, 0.01], [0, 3, 5, 9], [2]),
         LINES, (400.0, 1250.0), 1e-3),
    # a mode whose peak adds 0.5 % to the FRF there (the background of its neighbours)
    Case("weak mode 0.5 %",
         _model([500.0, 560.0, 640.0], [0.02, 0.01, 0.02], [0, 3, 5, 9], [2],
                scale=[1, 0.0012, 1]),
         LINES, (300.0, 900.0), 1e-5, fast=False),
)


def noisy_frf(case: Case, seed: int) -> FRF:
    frf = case.model.frf(case.freq, quantity="accelerance")
    rng = np.random.default_rng(seed)
    rms = np.sqrt(np.mean(np.abs(frf.values) ** 2, axis=-1, keepdims=True))
    noise = (rng.standard_normal(frf.values.shape)
             + 1j * rng.standard_normal(frf.values.shape)) / np.sqrt(2)
    return replace(frf, values=frf.values + case.noise * rms * noise)


def check(case: Case, fit) -> list[str]:
    """Failures of a fit against the case's truth (empty when it passes)."""
    truth_f, truth_z = case.model.f_n, case.model.zeta
    problems = []
    matched = set()
    for f, z in zip(truth_f, truth_z, strict=True):
        k = int(np.argmin(np.abs(fit.f_n - f)))
        error = abs(fit.f_n[k] - f)
        if error > 0.01 * f:
            problems.append(f"mode at {f:g} Hz not found (nearest {fit.f_n[k]:.6g} Hz)")
            continue
        if error > F_TOL * f:
            problems.append(f"mode at {f:g} Hz: f_n {fit.f_n[k]:.6g} Hz, off by "
                            f"{100 * error / f:.3f} % ({error / fit.f_n_std[k]:.1f} std)")
        matched.add(k)
        if abs(fit.zeta[k] - z) > ZETA_TOL * z:
            problems.append(f"mode at {f:g} Hz: zeta {fit.zeta[k]:.5g}, truth {z:g}")
    spurious = [f"{fit.f_n[k]:.6g} Hz" for k in range(fit.n_modes) if k not in matched]
    if spurious:
        problems.append(f"spurious: {', '.join(spurious)}")
    return problems


@pytest.mark.parametrize("case", [c for c in CASES if c.fast], ids=lambda c: c.name)
def test_hard_case_fast(case):
    fit = fit_mdof(noisy_frf(case, seed=0), case.band, method=case.method)
    assert check(case, fit) == []
    assert fit.quality == "good"


@pytest.mark.slow
@pytest.mark.parametrize("case", [c for c in CASES if not c.fast], ids=lambda c: c.name)
def test_hard_case_slow(case):
    fit = fit_mdof(noisy_frf(case, seed=0), case.band, method=case.method)
    assert check(case, fit) == []
