"""Zero-order stability lobes (hexvib.chatter) against closed forms."""

import numpy as np
import pytest

from hexvib.chatter import directional_factors, stability_lobes
from hexvib.errors import MillingInputError
from hexvib.milling import CuttingCoefficients, MillingCondition
from modalid.synth import ModalModel

K, ZETA, F_N = 2.0e7, 0.03, 500.0  # one tool-point mode: stiffness [N/m], damping, [Hz]
COEFFS = CuttingCoefficients(k_t=1.5e9, k_r=0.45e9, k_a=0.5e9)  # K_r = 0.3


def slotting(n_teeth=3, direction="up", radial_depth=20e-3):
    return MillingCondition("custom", radial_depth, 1e-3, 1e-4, 20e-3, n_teeth, direction,
                            COEFFS)


def sdof_x_only(freq):
    model = ModalModel.from_stiffness([F_N], [ZETA], [K])
    values = np.zeros((2, 2, freq.size), complex)
    values[0, 0] = model.receptance(freq)[0, 0]
    return values


def test_directional_factors_of_slotting_closed_form():
    # phi 0..pi: alpha = pi [[-K_r, -1], [1, -K_r]] (Altintas 2012, sec. 3.4)
    alpha = directional_factors(0.0, np.pi, 0.3)
    np.testing.assert_allclose(alpha, np.pi * np.array([[-0.3, -1.0], [1.0, -0.3]]),
                               atol=1e-14)


def test_single_mode_minimum_depth_matches_tlusty_closed_form():
    # full slot: alpha_xx = -0.3 pi < 0, so chatter is where Re G < 0 (above resonance);
    # Re G min = -1 / (4 k zeta (1 + zeta)) at omega = omega_n sqrt(1 + 2 zeta), so
    # a_crit = 8 pi k zeta (1 + zeta) / (Z K_t |alpha_xx|) = 2 k zeta (1 + zeta) / (K_s mu)
    # with K_s mu = Z K_t |alpha_xx| / (4 pi) (Tlusty; Schmitz & Smith 2009, ch. 4).
    cut = slotting()
    freq = np.linspace(400.0, 700.0, 300_001)
    lobes = stability_lobes((freq, sdof_x_only(freq)), cut, n_lobes=5)
    alpha_xx = abs(directional_factors(0.0, np.pi, 0.3)[0, 0])
    expected = 8 * np.pi * K * ZETA * (1 + ZETA) / (3 * 1.5e9 * alpha_xx)
    # Re G is flat at its minimum: a 1 mHz grid gives a relative error ~1e-9
    assert lobes.critical_depth == pytest.approx(expected, rel=1e-6)
    best = np.nanargmin(lobes.depth_limit[0])
    assert lobes.chatter_freq[best] == pytest.approx(F_N * np.sqrt(1 + 2 * ZETA), abs=0.01)
    # below resonance (Re G > 0) there is no chatter
    assert np.all(np.isnan(lobes.depth_limit[0][freq < F_N * 0.999]))
    # the second eigenvalue of a rank-one oriented FRF is 0: no lobe from it
    assert np.all(np.isnan(lobes.depth_limit[1]))


def test_lobe_speeds_follow_phase_formula():
    cut = slotting()
    freq = np.array([510.0, 530.0, 560.0])
    g = sdof_x_only(freq)[0, 0]
    lobes = stability_lobes((freq, sdof_x_only(freq)), cut, n_lobes=3)
    # Tlusty: epsilon = 3 pi + 2 atan2(Im G, Re G) for the phase of G in (-pi, -pi/2)
    epsilon = 3 * np.pi + 2 * np.angle(g)
    for k in range(3):
        period = (epsilon + 2 * np.pi * k) / (2 * np.pi * freq)
        np.testing.assert_allclose(lobes.spindle_speed_rpm[0, k], 60 / (3 * period), rtol=1e-12)


@pytest.mark.parametrize("direction", ["up", "down"])
@pytest.mark.parametrize("radial_depth", [20e-3, 10e-3, 4e-3])
def test_limit_solves_the_characteristic_equation(direction, radial_depth):
    # two coupled modes in x and y with cross terms: at (n, a_lim) of every lobe,
    # det[I - (Z / 4 pi) a K_t (1 - exp(-j omega T)) alpha G] = 0 (Altintas & Budak 1995)
    cut = slotting(direction=direction, radial_depth=radial_depth)
    modes = ModalModel(f_n=[480.0, 620.0], zeta=[0.03, 0.04],
                       modal_constants=np.array([[[1.0, 0.3], [0.3, 0.4]],
                                                 [[0.2, -0.25], [-0.25, 0.9]]]) * 1e-1)
    freq = np.linspace(300.0, 900.0, 601)
    values = modes.receptance(freq)
    lobes = stability_lobes((freq, values), cut, n_lobes=4)
    alpha = directional_factors(cut.entry_angle, cut.exit_angle, 0.3)
    checked = 0
    for branch in range(2):
        for i in np.nonzero(np.isfinite(lobes.depth_limit[branch]))[0][::25]:
            omega = 2 * np.pi * freq[i]
            for k in range(4):
                period = 60 / (3 * lobes.spindle_speed_rpm[branch, k, i])
                gain = 3 / (4 * np.pi) * lobes.depth_limit[branch, i] * 1.5e9
                matrix = np.eye(2) - gain * (1 - np.exp(-1j * omega * period)) * (
                    alpha @ values[:, :, i])
                assert abs(np.linalg.det(matrix)) < 1e-9
                checked += 1
    assert checked > 10


def test_limit_at_is_lower_envelope():
    cut = slotting()
    freq = np.linspace(480.0, 800.0, 20_001)
    lobes = stability_lobes((freq, sdof_x_only(freq)), cut, n_lobes=30)
    speeds = np.linspace(2000.0, 20000.0, 400)
    limit = lobes.limit_at(speeds)
    assert np.all(limit >= lobes.critical_depth * (1 - 1e-9))
    # the envelope touches the critical depth near each lobe's bottom speed
    bottom = np.nanargmin(lobes.depth_limit[0])
    n_bottom = lobes.spindle_speed_rpm[0, 3, bottom]
    assert lobes.limit_at([n_bottom])[0] == pytest.approx(lobes.critical_depth, rel=1e-6)
    # at the top of the lobes the limit rises well above it (stable pockets)
    assert limit.max() > 3 * lobes.critical_depth


def test_frf_object_input_and_bad_shape():
    cut = slotting()
    freq = np.linspace(400.0, 700.0, 3001)
    frf = ModalModel(f_n=[F_N, F_N], zeta=[ZETA, ZETA],
                     modal_constants=np.array([[[1, 0], [0, 0]], [[0, 0], [0, 1]]]) *
                     (2 * np.pi * F_N) ** 2 / K).frf(freq, quantity="accelerance")
    lobes = stability_lobes(frf, cut)
    # symmetric x = y SDOF, slotting: mu = pi G (-K_r +/- j) -> one branch with positive depth
    assert np.isfinite(lobes.critical_depth)
    with pytest.raises(MillingInputError, match="2 x 2"):
        stability_lobes((freq, np.ones((1, 1, freq.size))), cut)
    with pytest.raises(MillingInputError, match="n_lobes"):
        stability_lobes(frf, cut, n_lobes=0)
