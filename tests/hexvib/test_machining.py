"""Platform vibration under milling forces (spindle, resonances, safemap) vs closed forms."""

import numpy as np
import pytest

from hexvib.configurations import PAPER_CONFIGURATIONS, TableConfiguration, paper_operations
from hexvib.dynamics import PlatformDynamics
from hexvib.errors import MillingInputError, WorkspaceError
from hexvib.inertia import PlatformInertia
from hexvib.milling import force_harmonics, paper_condition
from hexvib.model import PlatformModel
from hexvib.pose import Pose
from hexvib.resonances import ResonanceTable, resonance_table
from hexvib.response import ComplexModes
from hexvib.safemap import (
    SafeOperationMap,
    chatter_limits,
    safe_operation_map,
    tool_point_receptance,
)
from hexvib.spindle import (
    MachiningResponse,
    spindle_speed_grid,
    steady_state_response,
    sweep_spindle_speed,
)

MASS = np.array([50.0, 50.0, 50.0, 2.0, 2.0, 2.0])  # kg, kg m^2
F_N = np.array([100.0, 130.0, 170.0, 310.0, 370.0, 430.0])  # Hz, one per DOF
ZETA = np.array([0.01, 0.012, 0.008, 0.02, 0.02, 0.015])


@pytest.fixture(scope="module")
def decoupled():
    """A platform whose six DOFs are independent oscillators (diagonal M, C, K)."""
    omega = 2 * np.pi * F_N
    stiffness = MASS * omega**2
    damping = 2 * ZETA * MASS * omega
    model = PlatformModel(
        pose=Pose.from_mm_deg(0, 0, 820), mass=np.diag(MASS), damping=np.diag(damping),
        stiffness=np.diag(stiffness), inv_jacobian=np.eye(6), pod_lengths=np.full(6, 0.86),
        k_t=np.ones(6), c_t=np.ones(6), inertia=PlatformInertia(50.0, np.eye(3) * 2.0))
    return PlatformDynamics.from_model(model, label="decoupled")


def exact_harmonics(condition, speed, n_harm):
    """X_k = -W_k / (k_i - w^2 m_i + j w c_i) per DOF: force on the tool, reaction on table."""
    omega = 2 * np.pi * F_N
    load = force_harmonics(condition, n_harm).platform_load()
    w = 2 * np.pi * condition.tooth_frequency(speed) * np.arange(n_harm + 1)
    receptance = 1 / (MASS[:, None] * (omega[:, None] ** 2 - w**2)
                      + 2j * (ZETA * MASS * omega)[:, None] * w)
    return -receptance * load


def test_steady_state_matches_closed_form(decoupled):
    cut = paper_condition("roughing", "up")
    response = steady_state_response(decoupled, cut, 2100.0, n_harmonics=20)
    expected = exact_harmonics(cut, 2100.0, 20)
    # complex modes vs closed form: rounding only
    np.testing.assert_allclose(response.harmonics, expected, rtol=1e-9,
                               atol=1e-9 * np.abs(expected).max())
    phase = np.exp(2j * np.pi * np.outer(np.arange(21), response.time) * response.tooth_frequency)
    np.testing.assert_allclose(response.displacement, (expected @ phase).real, rtol=1e-9,
                               atol=1e-12 * np.abs(expected).max())
    np.testing.assert_allclose(response.mean, expected[:, 0].real, rtol=1e-9, atol=1e-18)
    # u_x static part: mean F_x = -Z a f_z k_r / 4 on the tool, reaction +: divided by k_x
    k_x = MASS[0] * (2 * np.pi * F_N[0]) ** 2
    mean_fx = -3 * 4e-3 * 0.15e-3 * cut.coefficients.k_r / 4
    assert response.mean[0] == pytest.approx(-mean_fx / k_x, rel=1e-9)


def test_peak_to_peak_against_dense_evaluation(decoupled):
    cut = paper_condition("finishing", "down")
    for speed in (700.0, 60 * F_N[0] / 3, 60 * F_N[2] / 6):  # off, at k = 1, at k = 2
        response = steady_state_response(decoupled, cut, speed)
        n_harm = response.harmonics.shape[1] - 1
        t = np.linspace(0, 1 / response.tooth_frequency, 20_001)
        dense = (response.harmonics @ np.exp(2j * np.pi * np.outer(np.arange(n_harm + 1), t)
                                             * response.tooth_frequency)).real
        # the sampling bound of _samples_needed: range under-read by <= SAMPLING_RTOL = 1 %
        np.testing.assert_allclose(response.peak_to_peak, np.ptp(dense, axis=1), rtol=0.02,
                                   atol=1e-3 * np.ptp(dense, axis=1).max())
        np.testing.assert_allclose(response.amplitude, response.peak_to_peak / 2)


def test_sweep_finds_resonances_and_harmonic_parity(decoupled):
    # slotting with Z = 3: F_x, F_y hold odd harmonics only, F_z and T_c even ones only, so
    # u_x resonates at n = 60 f_x / (k Z) for odd k and u_z for even k (module notes)
    cut = paper_condition("roughing", "up")
    sweep = sweep_spindle_speed(decoupled, cut, (200.0, 4500.0, 50.0))
    speeds, amplitude = sweep.spindle_speed_rpm, sweep.amplitude[0, 0]
    for dof, f_n, zeta, parity in ((0, F_N[0], ZETA[0], 1), (2, F_N[2], ZETA[2], 0)):
        for k in range(1, 7):
            n_res = 60 * f_n * np.sqrt(1 - zeta**2) / (3 * k)  # damped frequency Im(lambda)
            if not 200 <= n_res <= 4500:
                continue
            at = np.argmin(np.abs(speeds - n_res))
            assert speeds[at] == pytest.approx(n_res, rel=1e-12)  # the exact speed is on the grid
            sides = [steady_state_response(decoupled, cut, n_res * (1 + s * zeta)).amplitude[dof]
                     for s in (-6, 6)]
            ratio = amplitude[dof, at] / max(sides)
            if k % 2 == parity:
                # a resonance of harmonic k: the peak stands above the response 6 half-power
                # bandwidths away (by 1.7 ... 6 here, the higher harmonics being weaker)
                assert ratio > 1.5
            else:
                # that harmonic is absent: no peak (the slope of the other terms gives ~0.9)
                assert ratio < 1.0
    # the coarse 50 rpm grid alone would miss the peak: it is found through the added speeds
    k1 = 60 * F_N[0] * np.sqrt(1 - ZETA[0] ** 2) / 3  # 1999.9 rpm, between grid points
    peak = steady_state_response(decoupled, cut, k1).amplitude[0]
    assert amplitude[0].max() == pytest.approx(peak, rel=0.02)
    assert sweep.is_resonance_speed[np.argmin(np.abs(speeds - k1))]


def test_sweep_agrees_with_single_speed_and_scales_with_chip_load(decoupled):
    rough, finish = paper_condition("roughing", "up"), paper_condition("finishing", "down")
    sweep = sweep_spindle_speed(decoupled, [rough, finish], [900.0, 2600.0, 2700.0],
                                add_resonances=False)
    for i, speed in enumerate(sweep.spindle_speed_rpm):
        single = steady_state_response(decoupled, rough, speed)
        np.testing.assert_allclose(sweep.peak_to_peak[0, 0, :, i], single.peak_to_peak,
                                   rtol=1e-9, atol=1e-15)
    # every force is proportional to a f_z: roughing / finishing = (4 x 0.15) / (1 x 0.10) = 6
    np.testing.assert_allclose(sweep.peak_to_peak[0, 0], 6 * sweep.peak_to_peak[0, 1],
                               rtol=1e-9, atol=1e-18)
    np.testing.assert_allclose(sweep.mean[0, 0], 6 * sweep.mean[0, 1], rtol=1e-9, atol=1e-18)


def test_resonance_table_lists_k_f_equal_f_n(decoupled):
    cuts = [paper_condition("roughing", "up")]
    table = resonance_table(decoupled, cuts, (200.0, 20000.0), n_harmonics=6)
    np.testing.assert_allclose(table.tooth_frequency * table.harmonic, table.f_d,
                               rtol=1e-12)
    np.testing.assert_allclose(table.spindle_speed_rpm, 60 * table.tooth_frequency / 3,
                               rtol=1e-12)
    np.testing.assert_allclose(np.sort(np.unique(table.f_d)),
                               F_N * np.sqrt(1 - ZETA**2), rtol=1e-9)
    excited = table.excited(threshold=0.05)[:, 0]
    # decoupled DOFs: u_x is excited by mode 0 only, at odd harmonics only
    rows = excited[:, 0]
    assert set(table.mode[rows]) == {0}
    assert set(table.harmonic[rows] % 2) == {1}
    rows_z = excited[:, 2]
    assert set(table.mode[rows_z]) == {2}
    assert set(table.harmonic[rows_z] % 2) == {0}
    assert not excited[:, 3].any()  # no moments about x, y
    assert not excited[:, 4].any()
    ranges = table.frequency_ranges()[0]
    assert ranges[0, 1] == pytest.approx(F_N[0] * np.sqrt(1 - ZETA[0] ** 2), rel=1e-9)


def test_tool_point_receptance_of_decoupled_platform(decoupled):
    freq = np.array([50.0, 100.0, 150.0])
    g = tool_point_receptance(decoupled, freq)
    omega = 2 * np.pi * freq
    w_n = 2 * np.pi * F_N[:2]
    expected = 1 / (MASS[:2, None] * (w_n[:, None] ** 2 - omega**2)
                    + 2j * (ZETA[:2] * MASS[:2] * w_n)[:, None] * omega)
    np.testing.assert_allclose(np.diagonal(g).T, expected, rtol=1e-9)
    np.testing.assert_allclose(g[0, 1], 0, atol=1e-12 * np.abs(expected).max())


def test_safe_map_masks_and_bands(decoupled):
    cuts = [paper_condition("roughing", "up"), paper_condition("finishing", "up")]
    sweep = sweep_spindle_speed(decoupled, cuts, (200.0, 6000.0, 20.0))
    limit = float(np.median(sweep.amplitude[0, 0, 0]))
    safe_map = safe_operation_map(sweep, limit=limit)
    expected = np.all(sweep.amplitude[:, :, :3] <= limit, axis=2)
    np.testing.assert_array_equal(safe_map.forced_safe, expected)
    for low, high in safe_map.bands(0, 0):
        inside = (sweep.spindle_speed_rpm >= low) & (sweep.spindle_speed_rpm <= high)
        assert expected[0, 0, inside].all()
    assert safe_map.safe_fraction()[0, 1] >= safe_map.safe_fraction()[0, 0]  # 6x smaller forces
    lim, _ = chatter_limits(decoupled, cuts, sweep.spindle_speed_rpm)
    with_chatter = safe_operation_map(sweep, limit=limit, chatter_limit=lim,
                                      axial_depth=[4e-3, 1e-3])
    np.testing.assert_array_equal(with_chatter.safe,
                                  expected & (np.array([4e-3, 1e-3])[None, :, None] < lim))


def test_results_are_frozen_validated_and_keyword_only(decoupled):
    cuts = [paper_condition("roughing", "up"), paper_condition("finishing", "up")]
    sweep = sweep_spindle_speed(decoupled, cuts, (200.0, 2000.0, 50.0))
    safe_map = safe_operation_map(sweep, limit=1e-5)
    table = resonance_table(decoupled, cuts, (200.0, 2000.0))
    response = steady_state_response(decoupled, cuts[0], 2100.0, n_harmonics=5)
    arrays = [safe_map.forced_safe, safe_map.axial_depth, table.peak, table.mode,
              table.tooth_frequency, response.time, response.displacement, response.harmonics,
              sweep.peak_to_peak, sweep.spindle_speed_rpm]
    for array in arrays[:-2]:
        assert not array.flags.writeable
    for array in arrays[-2:]:
        with pytest.raises(ValueError, match="read-only"):
            array[...] = 0
    fields = {"sweep": sweep, "limit": 1e-5, "rotation_limit": None,
              "forced_safe": safe_map.forced_safe, "chatter_limit": None,
              "axial_depth": np.zeros(2)}
    with pytest.raises(TypeError):
        SafeOperationMap(*fields.values())
    with pytest.raises(MillingInputError, match="forced_safe must have shape"):
        SafeOperationMap(**{**fields, "forced_safe": safe_map.forced_safe[:, :1]})
    with pytest.raises(MillingInputError, match="amplitude limit"):
        SafeOperationMap(**{**fields, "limit": 0.0})
    bad = np.full(safe_map.forced_safe.shape, np.inf)  # inf (no lobe) is allowed, NaN is not
    bad[0, 0, 0] = np.nan
    with pytest.raises(MillingInputError, match="chatter_limit holds 1 NaN"):
        SafeOperationMap(**{**fields, "chatter_limit": bad, "axial_depth": [4e-3, 1e-3]})
    rows = {name: getattr(table, name) for name in table.__dataclass_fields__}
    with pytest.raises(MillingInputError, match="peak must have shape"):
        ResonanceTable(**{**rows, "peak": table.peak[:, :1]})
    with pytest.raises(MillingInputError, match="tooth_frequency holds 1 NaN"):
        ResonanceTable(**{**rows, "tooth_frequency": np.r_[np.nan, table.tooth_frequency[1:]]})
    with pytest.raises(MillingInputError, match="configuration indices"):
        ResonanceTable(**{**rows, "configuration": table.configuration + 1})
    with pytest.raises(MillingInputError, match="displacement must have shape"):
        MachiningResponse(spindle_speed_rpm=2100.0, tooth_frequency=105.0,
                          time=response.time, displacement=response.displacement[:, 1:],
                          harmonics=response.harmonics)
    with pytest.raises(MillingInputError, match="moving mass"):
        TableConfiguration(number=1, label="no mass", pose=Pose.from_mm_deg(0, 0, 820), mass=0.0)


def test_paper_configurations_follow_section_7_trends():
    # Section 7: the lowest vibrations occur at the bottommost position in finishing, the
    # largest at the upmost position with the maximum payload in roughing; the lowest
    # resonance frequencies at the upmost position with the maximum payload.
    dynamics = [PlatformDynamics.from_configuration(c) for c in PAPER_CONFIGURATIONS]
    assert [c.number for c in PAPER_CONFIGURATIONS] == [1, 2, 3, 4, 5, 6]
    first = [d.f_d[0] for d in dynamics]
    assert np.argmin(first) == 5
    assert np.argmax(first) == 0
    sweep = sweep_spindle_speed(dynamics, paper_operations(), (200.0, 20000.0, 200.0))
    worst = sweep.amplitude.max(axis=-1)  # (config, op, dof)
    translation = worst[:, :, :2].max(axis=-1)
    assert np.unravel_index(np.argmin(translation), translation.shape)[1] in (2, 3)  # finishing
    assert translation[0, 2] < translation[5, 0]
    ranges = sweep.vibration_ranges()
    assert ranges.shape == (4, 6, 2)
    assert np.all(ranges[..., 0] <= ranges[..., 1])


def test_bad_inputs():
    with pytest.raises(MillingInputError, match="empty"):
        spindle_speed_grid(5000.0, 200.0, 10.0)
    with pytest.raises(MillingInputError, match="step"):
        spindle_speed_grid(200.0, 5000.0, 0.0)
    with pytest.raises(MillingInputError, match="start"):
        spindle_speed_grid(-10.0, 5000.0, 10.0)
    with pytest.raises(WorkspaceError):
        TableConfiguration(number=0, label="too high", pose=Pose.from_mm_deg(0, 0, 1200),
                           mass=40.6).model()
    dyn = PlatformDynamics.from_configuration(PAPER_CONFIGURATIONS[0])
    with pytest.raises(MillingInputError, match="spindle speed"):
        steady_state_response(dyn, paper_condition("roughing", "up"), 0.0)
    sweep = sweep_spindle_speed(dyn, paper_condition("roughing", "up"), [1000.0, 2000.0],
                                add_resonances=False)
    with pytest.raises(MillingInputError, match="limit"):
        safe_operation_map(sweep, limit=-1.0)
    with pytest.raises(MillingInputError, match="tool_point"):
        PlatformDynamics.from_model(dyn.model, tool_point=[0.0, 0.0])


def _cli(argv):
    import argparse

    from hexvib._cli_milling import add_milling_parsers

    parser = argparse.ArgumentParser(prog="hexvib")
    add_milling_parsers(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


def test_cli_map_writes_tables_with_units(tmp_path, capsys):
    import json

    assert _cli(["map", "--config", "1", "6", "--rpm", "1000", "4000", "100", "--no-chatter",
                 "--output", str(tmp_path)]) == 0
    report = json.loads((tmp_path / "map.json").read_text())
    assert report["units"]["limit"] == "m"
    assert report["units"]["spindle_speed"] == "rpm"
    assert set(report["operations"]) == {"roughing-up", "roughing-down", "finishing-up",
                                         "finishing-down"}
    for name in ("resonances.csv", "table5_tooth_frequency_ranges.csv",
                 "table6_vibration_ranges.csv", "safe_bands.csv", "sweep_1.png"):
        assert (tmp_path / name).stat().st_size > 0
    assert "[m]" in (tmp_path / "table6_vibration_ranges.csv").read_text().splitlines()[1]
    assert "safe share" in capsys.readouterr().out
    # safe_bands.csv has the report's columns; configuration is the Table 2 number
    bands = (tmp_path / "safe_bands.csv").read_text().splitlines()
    assert bands[1] == "key,configuration [index],operation,from [rpm],to [rpm]"
    assert {line.split(",")[1] for line in bands[2:]} == {"1", "6"}
    assert [c["number"] for c in report["configurations"]] == [1, 6]


def test_cli_map_safe_bands_are_the_safe_map_bands(tmp_path):
    """The CSV lists exactly SafeOperationMap.bands (chatter included) of each grid point."""
    import json

    out = tmp_path / "grid"
    args = ["map", "--heights", "760", "880", "--masses", "60", "--operations", "roughing-up",
            "--rpm", "1000", "6000", "50", "--output", str(out)]
    assert _cli(args) == 0
    rows = [line.split(",") for line in (out / "safe_bands.csv").read_text().splitlines()[2:]]
    assert len({row[0] for row in rows}) == len(rows)  # keys unique over the grid
    numbers = [c["number"] for c in json.loads((out / "map.json").read_text())["configurations"]]
    assert numbers == [1, 2]
    dynamics = [PlatformDynamics.from_configuration(TableConfiguration(
        number=n, label="", pose=Pose.from_mm_deg(0, 0, z), mass=60.0))
        for n, z in zip(numbers, (760.0, 880.0), strict=True)]
    cut = [paper_condition("roughing", "up")]
    sweep = sweep_spindle_speed(dynamics, cut, (1000.0, 6000.0, 50.0))
    limits, _ = chatter_limits(dynamics, cut, sweep.spindle_speed_rpm)
    safe = safe_operation_map(sweep, limit=1e-5, chatter_limit=limits, axial_depth=[4e-3])
    expected = [(str(n), "roughing-up") for c, n in enumerate(numbers) for _ in safe.bands(c, 0)]
    assert [(r[1], r[2]) for r in rows] == expected
    speeds = [speed for c in range(2) for band in safe.bands(c, 0) for speed in band]
    written = [float(v) for r in rows for v in r[3:]]
    assert written == pytest.approx(speeds, rel=1e-11)  # the tables keep 12 significant digits


def test_cli_milling_json_and_errors(tmp_path, capsys):
    import json

    out = tmp_path / "sweep.csv"
    assert _cli(["milling", "--operation", "finishing", "--direction", "down", "--config", "3",
                 "--rpm", "2000", "3000", "50", "--json", "--output", str(tmp_path / "s.json")
                 ]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["units"]["amplitude"]["u_x"] == "m"
    assert report["chatter_critical_depth"] > 0
    assert _cli(["milling", "--operation", "roughing", "--direction", "up", "--config", "1",
                 "--rpm", "2000", "2100", "50", "--no-chatter", "--output", str(out)]) == 0
    assert out.read_text().splitlines()[1].startswith("spindle_speed [rpm]")
    with pytest.raises(MillingInputError, match="empty"):
        _cli(["milling", "--operation", "roughing", "--direction", "up", "--config", "1",
              "--rpm", "3000", "2000", "10"])
    with pytest.raises(MillingInputError, match=r"1\.\.6"):
        _cli(["milling", "--operation", "roughing", "--direction", "up", "--config", "7"])
    with pytest.raises(WorkspaceError):
        _cli(["milling", "--operation", "roughing", "--direction", "up", "--pose", "0", "0",
              "1200", "0", "0", "0", "--mass", "40.6"])


def test_figures_are_pyplot_free(decoupled):
    from matplotlib.figure import Figure

    from hexvib.plot_milling import (
        plot_cutting_forces,
        plot_machining_map,
        plot_spindle_sweep,
        plot_stability_lobes,
    )

    cut = paper_condition("roughing", "up")
    assert isinstance(plot_cutting_forces(cut), Figure)
    sweep = sweep_spindle_speed([decoupled, decoupled], cut, (500.0, 3000.0, 100.0))
    assert isinstance(plot_spindle_sweep(sweep), Figure)
    _, lobes = chatter_limits(decoupled, cut, [1000.0, 2000.0])
    assert isinstance(plot_stability_lobes(lobes[0][0], np.linspace(500, 3000, 50),
                                           axial_depths={"roughing": 4e-3}), Figure)
    other = PlatformDynamics.from_model(decoupled.model, label="copy")
    object.__setattr__(other, "height", 0.9)
    sweep2 = sweep_spindle_speed([decoupled, other], cut, (500.0, 3000.0, 100.0))
    safe = safe_operation_map(sweep2, limit=1e-5)
    assert isinstance(plot_machining_map(safe, 0, 50.0), Figure)


def _modes_in_basis(model, angle):
    """Complex modes of ``model`` with the basis of its degenerate pair turned by ``angle``.

    Returns the modes and the (upper) pole indices of the pair.
    """
    m_inv = np.linalg.inv(model.mass)
    state = np.block([[np.zeros((6, 6)), np.eye(6)],
                      [-m_inv @ model.stiffness, -m_inv @ model.damping]])
    poles, right = np.linalg.eig(state)
    left = np.linalg.inv(right)
    upper = np.nonzero(poles.imag > 0)[0]
    upper = upper[np.argsort(poles.imag[upper])]
    gaps = np.diff(poles.imag[upper]) / poles.imag[upper][1:]
    first = int(np.argmin(gaps))
    assert gaps[first] < 1e-9  # a pair degenerate by symmetry (u_x / u_y), split by round-off
    pair = upper[[first, first + 1]]
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    for indices in (pair, [int(np.argmin(np.abs(poles - np.conj(poles[p])))) for p in pair]):
        right[:, indices] = right[:, indices] @ rotation
        left[indices, :] = rotation.T @ left[indices, :]
    residues = right[:6, :, None].transpose(1, 0, 2) * (left[:, 6:] @ m_inv)[:, None, :]
    return ComplexModes(poles, residues), pair


def test_resonance_table_does_not_depend_on_the_basis_of_a_degenerate_pair():
    """A centred pose has u_x / u_y at one frequency: any basis of the pair gives one table."""
    configuration = PAPER_CONFIGURATIONS[0]
    reference = PlatformDynamics.from_configuration(configuration)
    cuts = paper_operations()
    tables = []
    modes = []
    for angle in (0.0, 0.7, 2.1):
        turned, pair = _modes_in_basis(reference.model, angle)
        modes.append(turned)
        dyn = PlatformDynamics(model=reference.model, modes=turned,
                               tool_point=reference.tool_point, label=reference.label,
                               height=reference.height, mass=reference.mass)
        tables.append(resonance_table(dyn, cuts))
    # the turned bases are bases of the same system: equal receptance (round-off) ...
    freq = np.linspace(50.0, 400.0, 71)
    np.testing.assert_allclose(modes[1].receptance(freq), modes[0].receptance(freq),
                               rtol=1e-9, atol=1e-9 * np.abs(modes[0].receptance(freq)).max())
    # ... with other residues for each mode of the pair, so a per-mode criterion would differ
    one = modes[0].residues[pair[0]]
    assert np.abs(modes[1].residues[pair[0]] - one).max() > 0.1 * np.abs(one).max()
    for table in tables[1:]:
        np.testing.assert_array_equal(table.mode, tables[0].mode)
        # eigenspace sums of the same residues: equal to round-off
        np.testing.assert_allclose(table.peak, tables[0].peak, rtol=1e-9,
                                   atol=1e-9 * tables[0].peak.max())
        np.testing.assert_array_equal(table.excited(), tables[0].excited())
        np.testing.assert_array_equal(table.frequency_ranges(), tables[0].frequency_ranges())
    # the pair's two rows carry one eigenspace peak: u_x and u_y alike
    rows = np.nonzero(np.isin(tables[0].mode, [0, 1]) & (tables[0].harmonic == 1))[0]
    assert rows.size == 2
    np.testing.assert_allclose(tables[0].peak[rows[0]], tables[0].peak[rows[1]], rtol=1e-6)
