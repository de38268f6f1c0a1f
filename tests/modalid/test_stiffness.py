"""Pod stiffness (paper eqs. 1-3): closed-form identities, Table 1, noisy pod tests."""

import doctest
from dataclasses import replace

import numpy as np
import pytest

import modalid.stiffness
from modalid.errors import ChannelError, FitError
from modalid.frf import FRF
from modalid.identify import fit_mdof, fit_peak, fit_sdof
from modalid.podtable import PAPER_TABLE1
from modalid.records import Channel
from modalid.stiffness import (
    PodStiffness,
    dynamic_stiffness_at,
    equivalent_damping,
    pod_stiffness,
    static_stiffness,
)
from modalid.synth import ModalModel
from modalid.units import Quantity

TABLE1 = [(2546.0, 0.033, 2.50e8), (2466.0, 0.037, 1.46e8), (2368.0, 0.027, 1.05e8)]
FREQ = np.arange(0.0, 6400.0 + 1e-9, 6400.0 / 4096)  # df = 1.5625 Hz


def test_docstring_examples() -> None:
    result = doctest.testmod(modalid.stiffness, optionflags=doctest.ELLIPSIS)
    assert result.attempted >= 2
    assert result.failed == 0


# -- closed-form identities -----------------------------------------------------------------------


@pytest.mark.parametrize(("f_n", "zeta", "k"), TABLE1)
@pytest.mark.parametrize("form", ["receptance", "mobility", "accelerance"])
def test_sdof_static_stiffness_at_resonance_is_k(f_n: float, zeta: float, k: float,
                                                form: str) -> None:
    freq = np.array([0.5, 0.98, 1.0, 1.02, 1.5]) * f_n  # f_n itself is a line
    frf = ModalModel.from_stiffness([f_n], [zeta], [k]).frf(freq, quantity=form)
    k_dyn = dynamic_stiffness_at(frf, f_n)
    # |F/X| at omega_n of k - omega^2 m + j omega c is exactly c omega_n = 2 zeta k
    assert k_dyn == pytest.approx(2 * zeta * k, rel=1e-12)
    assert static_stiffness(k_dyn, zeta) == pytest.approx(k, rel=1e-12)


@pytest.mark.parametrize(("f_n", "zeta", "k"), TABLE1)
def test_static_stiffness_at_the_receptance_peak(f_n: float, zeta: float, k: float) -> None:
    f_peak = f_n * np.sqrt(1 - 2 * zeta**2)  # maximum of |X/F|
    frf = ModalModel.from_stiffness([f_n], [zeta], [k]).frf(np.array([f_n * 0.9, f_peak, f_n]))
    k_dyn = dynamic_stiffness_at(frf, f_peak)
    assert static_stiffness(k_dyn, zeta) == pytest.approx(k * np.sqrt(1 - zeta**2), rel=1e-12)


def test_equivalent_damping_of_a_mass_spring_damper() -> None:
    k, m, c = 2.5e8, 0.977, 1031.4  # [N/m], [kg], [N s/m]
    omega_n = np.sqrt(k / m)
    zeta = c / (2 * np.sqrt(k * m))
    assert equivalent_damping(k, zeta, omega_n) == pytest.approx(c, rel=1e-12)


# -- paper Table 1 --------------------------------------------------------------------------------


def test_table1_consistency_is_a_recorded_fact_of_the_paper() -> None:
    rows = zip(PAPER_TABLE1["f_n"], PAPER_TABLE1["zeta"], PAPER_TABLE1["k_t"],
               PAPER_TABLE1["c_t"], strict=True)
    ratios = [equivalent_damping(k, z, 2 * np.pi * f) / c for f, z, k, c in rows]
    # closed pod: 2 * 0.033 * 2.5e8 / (2 pi 2546) = 1031.4 N s/m, the paper's 1031
    assert ratios[0] == pytest.approx(1.0, abs=1e-3)
    # semi-open: 697.3 against 726 (-4.0 %); open: 381.1 against 366 (+4.1 %). The paper's
    # own rows agree only to about 4 %, which is a fact of the paper, not an error here.
    assert ratios[1] == pytest.approx(697.29 / 726.0, rel=1e-4)
    assert ratios[2] == pytest.approx(381.08 / 366.0, rel=1e-4)
    assert 0.03 < abs(ratios[1] - 1) < 0.05
    assert 0.03 < abs(ratios[2] - 1) < 0.05


# -- pod_stiffness -------------------------------------------------------------------------------


def test_pod_stiffness_exact_sdof() -> None:
    f_n, zeta, k = TABLE1[0]
    frf = ModalModel.from_stiffness([f_n], [zeta], [k]).frf(FREQ, quantity="accelerance")
    mode = fit_sdof(frf, (2200.0, 2900.0))
    for source in ("model", "measured"):
        pod = pod_stiffness(frf, mode, pod_length=0.7602, k_dyn_from=source)
        # exact data: every route gives k; "measured" interpolates between lines, whose
        # error at the flat top of the peak is (df / bandwidth)^2 / 8 ~ 1e-5
        tolerance = 1e-9 if source == "model" else 1e-4
        assert pod.k_static == pytest.approx(k, rel=tolerance)
        assert pod.c_equiv == pytest.approx(2 * zeta * k / (2 * np.pi * f_n), rel=tolerance)
        assert pod.k_dyn == pytest.approx(2 * zeta * k, rel=tolerance)
        assert pod.k_modal == pytest.approx(k, rel=1e-9)
        assert pod.pod_length == 0.7602


def add_noise(frf: FRF, seed: int) -> FRF:
    """1 % of |H| plus a floor at 1e-3 of the peak (as in test_sdof)."""
    rng = np.random.default_rng(seed)
    sigma = 0.01 * np.abs(frf.values) + 1e-3 * np.abs(frf.values).max()
    noise = sigma * (rng.standard_normal(frf.values.shape)
                     + 1j * rng.standard_normal(frf.values.shape)) / np.sqrt(2)
    return replace(frf, values=frf.values + noise)


@pytest.mark.parametrize(("f_n", "zeta", "k"), TABLE1)
@pytest.mark.parametrize("source", ["model", "measured"])
def test_pod_table1_rows_from_noisy_accelerance(f_n: float, zeta: float, k: float,
                                                source: str) -> None:
    """K_T within 3 % (the zeta error of the fit enters K_St = K_dyn / (2 zeta) 1:1), C_T within
    5 % (C_T = 2 zeta K_T / omega_n carries the zeta and K_T errors), standard deviations cover."""
    model = ModalModel.from_stiffness([f_n, 4900.0], [zeta, 0.025], [k, 4 * k])
    c_t = 2 * zeta * k / (2 * np.pi * f_n)
    z_scores = []
    for seed in range(5):
        frf = add_noise(model.frf(FREQ, quantity="accelerance"), seed)
        pod = pod_stiffness(frf, fit_sdof(frf, (0.9 * f_n, 1.1 * f_n)), k_dyn_from=source)
        # observed at most 0.5 % (model) and 1.9 % (measured) for K_T, 1.8 % for C_T
        assert pod.k_static == pytest.approx(k, rel=0.03)
        assert pod.c_equiv == pytest.approx(c_t, rel=0.05)
        assert pod.k_modal == pytest.approx(k, rel=0.03)
        z_scores += [(pod.k_static - k) / pod.k_static_std, (pod.c_equiv - c_t) / pod.c_equiv_std]
    assert np.all(np.abs(z_scores) < 4.0)


def test_pod_stiffness_std_is_propagated_with_correlation() -> None:
    f_n, zeta, k = TABLE1[0]
    model = ModalModel.from_stiffness([f_n], [zeta], [k])
    frf = add_noise(model.frf(FREQ, quantity="accelerance"), 9)
    pod = pod_stiffness(frf, fit_sdof(frf, (2200.0, 2900.0)))
    uncorrelated = pod.k_static * pod.zeta_std / pod.zeta
    # K_St ~ omega_n^2 / |A| and |A| / zeta is pinned by the peak height: the correlated
    # propagation gives a smaller spread than zeta's alone, but not zero
    assert 0 < pod.k_static_std < uncorrelated
    assert pod.c_equiv_std > 0
    assert pod.k_dyn_std > 0


def test_pod_stiffness_from_other_fits() -> None:
    f_n, zeta, k = TABLE1[2]
    frf = ModalModel.from_stiffness([f_n], [zeta], [k]).frf(FREQ, quantity="accelerance")
    # the peak fit is exact on one mode; an MDOF fit gives the same pod
    peak = pod_stiffness(frf, fit_peak(frf, (2000.0, 2750.0), n_bootstrap=0))
    mdof = pod_stiffness(frf, fit_mdof(frf, (1000.0, 4000.0), orders=range(2, 21, 2)).modes[0])
    assert peak.k_static == pytest.approx(k, rel=1e-8)
    assert mdof.k_static == pytest.approx(k, rel=1e-8)


def test_to_dict_keys_and_units() -> None:
    f_n, zeta, k = TABLE1[0]
    model = ModalModel.from_stiffness([f_n], [zeta], [k])
    frf = add_noise(model.frf(FREQ, quantity="accelerance"), 1)
    entry = pod_stiffness(frf, fit_sdof(frf, (2200.0, 2900.0)), pod_length=0.7602).to_dict()
    required = {"f_n", "zeta", "f_n_std", "zeta_std", "k_dyn", "k_static", "c_equiv"}
    assert required <= set(entry)
    assert required <= set(PodStiffness.UNITS)
    numeric = {key for key, value in entry.items() if isinstance(value, float)}
    assert numeric <= set(PodStiffness.UNITS)
    assert PodStiffness.UNITS["c_equiv"] == "N s/m"
    assert PodStiffness.UNITS["k_static"] == "N/m"


# -- bad input ------------------------------------------------------------------------------------


@pytest.mark.parametrize(("k_dyn", "zeta"), [(1e7, 0.0), (1e7, 1.0), (-1.0, 0.03), (1e7, np.nan)])
def test_static_stiffness_refuses_bad_values(k_dyn: float, zeta: float) -> None:
    with pytest.raises(ValueError, match=r"k_dyn|zeta"):
        static_stiffness(k_dyn, zeta)


def test_dynamic_stiffness_outside_the_axis() -> None:
    frf = ModalModel.from_stiffness([2546.0], [0.033], [2.5e8]).frf(FREQ, quantity="accelerance")
    with pytest.raises(FitError, match=r"frequency 7000 Hz is outside .*6400\] Hz"):
        dynamic_stiffness_at(frf, 7000.0)


def test_pod_stiffness_needs_force_and_linear_motion() -> None:
    frf = ModalModel.from_stiffness([2546.0], [0.033], [2.5e8]).frf(FREQ, quantity="accelerance")
    mode = fit_sdof(frf, (2200.0, 2900.0))
    angular = replace(frf, outputs=(Channel("out1", Quantity.ANGULAR_ACCELERATION),),
                      inputs=(Channel("force1", Quantity.MOMENT),))
    with pytest.raises(ChannelError, match=r"'force1'.*moment"):
        pod_stiffness(angular, mode)
    renamed = replace(frf, outputs=(Channel("acc_z", Quantity.ACCELERATION),))
    with pytest.raises(ChannelError, match="'out1'"):
        pod_stiffness(renamed, mode)
    with pytest.raises(ValueError, match="pod_length"):
        pod_stiffness(frf, mode, pod_length=-0.1)
    with pytest.raises(ValueError, match="k_dyn_from"):
        pod_stiffness(frf, mode, k_dyn_from="peak")  # type: ignore[arg-type]
