"""hexvib.plot: figures are headless, carry units and draw exactly the input data.

Known truth: plotted arrays are the inputs (scaled to display units by known factors), and the
mode-shape sketch moves the joints by the rigid-body motion u + theta x r.
"""

import io

import numpy as np
import pytest

from hexvib import plot
from modalid.frf import FRF
from modalid.records import Channel
from modalid.units import Quantity

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _png_bytes(fig) -> bytes:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=50)
    return buffer.getvalue()


def _paper_like_joints():
    """Joint pairs as in the paper's Appendix 1: base r 400 mm / 14 deg, platform r 175 mm /
    30 deg, platform 800 mm above the base; pod i joins base row i to platform row i."""
    base_angles = np.radians(np.array([-7, 7, 113, 127, 233, 247]))
    top_angles = np.radians(np.array([-45, 45, 75, 165, 195, 285]))
    base = np.column_stack([0.4 * np.cos(base_angles), 0.4 * np.sin(base_angles), np.zeros(6)])
    origin = np.array([0.0, 0.0, 0.8])
    top = np.column_stack([0.175 * np.cos(top_angles), 0.175 * np.sin(top_angles),
                           np.zeros(6)]) + origin
    return base, top, origin


def test_mode_shape_points_is_rigid_body_motion():
    _, top, origin = _paper_like_joints()
    u = np.array([1e-3, -2e-3, 3e-3])
    moved = plot.mode_shape_points(top, np.r_[u, 0, 0, 0], origin=origin)
    np.testing.assert_allclose(moved - top, np.broadcast_to(u, (6, 3)), rtol=0, atol=1e-15)
    # a rotation about z moves each joint perpendicular to its radius, by theta * radius
    theta = 1e-3
    moved = plot.mode_shape_points(top, [0, 0, 0, 0, 0, theta], origin=origin)
    step = moved - top
    radius = top - origin
    np.testing.assert_allclose(np.einsum("ij,ij->i", step, radius), 0.0, atol=1e-18)
    np.testing.assert_allclose(np.linalg.norm(step, axis=1), theta * 0.175, rtol=1e-12)
    with pytest.raises(ValueError, match=r"\(6, 3\)"):
        plot.mode_shape_points(top[:5], np.zeros(6))


def test_plot_mode_shape_3d_draws_pods_to_displaced_joints():
    base, top, origin = _paper_like_joints()
    shape = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    fig = plot.plot_mode_shape(base, top, shape, scale=0.02, origin=origin, title="mode 1")
    assert len(fig.axes) == 1
    ax = fig.axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_zlabel()) == ("X [mm]", "Y [mm]", "Z [mm]")
    # base ring, then per shape (undeformed, displaced): platform ring + six pods
    lines = ax.get_lines()
    assert len(lines) == 1 + 2 * 7
    displaced_pods = lines[9:15]
    for i, line in enumerate(displaced_pods):
        x, y, z = line.get_data_3d()
        # pod i ends at the joint moved 20 mm along x, drawn in mm (float rounding)
        np.testing.assert_allclose([x[1], y[1], z[1]], (top[i] + [0.02, 0, 0]) * 1e3,
                                   rtol=1e-12)
        np.testing.assert_allclose([x[0], y[0], z[0]], base[i] * 1e3, rtol=1e-12)
    assert "shape scaled by 0.02 for display" in fig.texts[0].get_text()
    assert _png_bytes(fig).startswith(PNG_MAGIC)


def test_plot_mode_shape_auto_scale_and_2d_views():
    base, top, origin = _paper_like_joints()
    fig = plot.plot_mode_shape(base, top, [0, 0, 1e-6, 0, 0, 0], origin=origin, view="2d")
    side, plan = fig.axes
    assert (side.get_xlabel(), side.get_ylabel()) == ("X [mm]", "Z [mm]")
    assert (plan.get_xlabel(), plan.get_ylabel()) == ("X [mm]", "Y [mm]")
    # auto scale: largest joint motion drawn as 25 % of the platform radius (175 mm)
    ring_undeformed, ring_moved = side.get_lines()[1], side.get_lines()[8]
    lift = np.asarray(ring_moved.get_ydata()) - np.asarray(ring_undeformed.get_ydata())
    np.testing.assert_allclose(lift, 0.25 * 175.0, rtol=1e-9)
    with pytest.raises(ValueError, match="view"):
        plot.plot_mode_shape(base, top, np.zeros(6), view="4d")


def test_plot_frequency_map_follows_labels_through_crossing():
    z = np.array([0.70, 0.75, 0.80])
    # the "x" and "tilt y" modes swap order between the 2nd and 3rd heights
    f_n = np.array([[150.0, 200.0], [170.0, 190.0], [195.0, 180.0]])
    labels = np.array([["x", "tilt y"], ["x", "tilt y"], ["tilt y", "x"]])
    reference = (np.array([0.70, 0.80]), np.array([[152.0, np.nan], [np.nan, 182.0]]))
    fig = plot.plot_frequency_map(z, f_n, mode_labels=labels, reference=reference)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "platform height Z [mm]"
    assert ax.get_ylabel() == "natural frequency [Hz]"
    lines = {line.get_label(): line for line in ax.get_lines()}
    np.testing.assert_allclose(lines["x"].get_xdata(), [700.0, 750.0, 800.0], rtol=1e-15)
    np.testing.assert_array_equal(lines["x"].get_ydata(), [150.0, 170.0, 180.0])
    np.testing.assert_array_equal(lines["tilt y"].get_ydata(), [200.0, 190.0, 195.0])
    np.testing.assert_array_equal(lines["paper"].get_ydata(), [152.0, 182.0])  # NaN skipped
    payload = plot.plot_frequency_map([40.6, 90.6], [[200.0], [150.0]], x_label="payload",
                                      x_unit="kg", x_scale=1.0)
    assert payload.axes[0].get_xlabel() == "payload [kg]"
    np.testing.assert_array_equal(payload.axes[0].get_lines()[0].get_xdata(), [40.6, 90.6])
    assert _png_bytes(fig).startswith(PNG_MAGIC)


def test_plot_workspace_map_values_and_blanks():
    x = np.linspace(-0.13, 0.13, 5)
    y = np.linspace(-0.13, 0.13, 4)
    values = 180.0 + 1e3 * (x[None, :] ** 2 + y[:, None] ** 2)
    values[0, 0] = np.nan  # an unreachable pose stays blank
    fig = plot.plot_workspace_map(x, y, values, value_label="f_1")
    ax, colorbar = fig.axes
    mesh = ax.collections[0]
    data = mesh.get_array()
    assert data.shape == values.shape
    assert bool(data.mask[0, 0])
    np.testing.assert_array_equal(data.compressed(), values[np.isfinite(values)])
    assert colorbar.get_ylabel() == "f_1 [Hz]"
    assert ax.get_xlabel() == "X [mm]"
    with pytest.raises(ValueError, match="shape"):
        plot.plot_workspace_map(x, y, values.T)
    assert _png_bytes(fig).startswith(PNG_MAGIC)


def _diagonal_platform_frf(freq):
    """Six uncoupled DOFs, receptance 1/(k - w^2 m + j w c) on the diagonal."""
    omega = 2 * np.pi * freq
    k = np.array([1e7, 1.2e7, 5e7, 2e5, 2.2e5, 1e5])  # N/m and N m/rad
    m = np.array([60.0, 60.0, 60.0, 1.0, 1.0, 1.5])
    c = 2 * 0.03 * np.sqrt(k * m)
    values = np.zeros((6, 6, freq.size), complex)
    for i in range(6):
        values[i, i] = 1.0 / (k[i] - omega**2 * m[i] + 1j * omega * c[i])
    outputs = tuple(Channel(name, Quantity.DISPLACEMENT if name.startswith("u") else
                            Quantity.ANGLE) for name in plot.DOF_NAMES)
    inputs = tuple(Channel(name, Quantity.FORCE if name.startswith("F") else Quantity.MOMENT)
                   for name in ("F_x", "F_y", "F_z", "M_x", "M_y", "M_z"))
    return FRF(freq=freq, values=values, quantity="receptance", outputs=outputs,
               inputs=inputs, estimator="model")


def test_plot_harmonic_response_amplitudes_in_micro_units():
    freq = np.linspace(10.0, 1000.0, 300)
    frf = _diagonal_platform_frf(freq)
    load = np.array([500.0, 500.0, 500.0, 10.0, 0.0, 5.0])
    fig = plot.plot_harmonic_response(frf, load, markers=[65.0])
    ax_t, ax_r = fig.axes
    assert ax_t.get_ylabel() == "translation amplitude [µm]"
    assert ax_r.get_ylabel() == "rotation amplitude [µrad]"
    assert ax_r.get_xlabel() == "frequency [Hz]"
    translations = [ln for ln in ax_t.get_lines() if not ln.get_label().startswith("_")]
    assert [ln.get_label() for ln in translations] == ["$u_x$", "$u_y$", "$u_z$"]
    for i, line in enumerate(translations):
        # |X_i| = |H_ii| |F_i|, in µm (scale 1e6: float rounding only)
        np.testing.assert_allclose(line.get_ydata(), np.abs(frf.values[i, i]) * 500.0 * 1e6,
                                   rtol=1e-12)
    theta_x = ax_r.get_lines()[0]
    np.testing.assert_allclose(theta_x.get_ydata(), np.abs(frf.values[3, 3]) * 10.0 * 1e6,
                               rtol=1e-12)
    assert _png_bytes(fig).startswith(PNG_MAGIC)


def test_plot_harmonic_response_single_input_and_errors():
    freq = np.linspace(10.0, 1000.0, 50)
    frf = _diagonal_platform_frf(freq)
    single = frf.select(input="F_x")
    fig = plot.plot_harmonic_response(single)
    assert fig.axes[0].get_ylabel() == "translation amplitude [m/N]"
    assert fig.axes[1].get_ylabel() == "rotation amplitude [rad/N]"
    np.testing.assert_array_equal(fig.axes[0].get_lines()[0].get_ydata(),
                                  np.abs(frf.values[0, 0]))
    # F_x does not rotate the uncoupled platform: that panel is drawn linear, all zeros
    assert fig.axes[0].get_yscale() == "log"
    assert fig.axes[1].get_yscale() == "linear"
    np.testing.assert_array_equal(fig.axes[1].get_lines()[0].get_ydata(), 0.0)
    with pytest.raises(ValueError, match="6 inputs"):
        plot.plot_harmonic_response(frf)
    with pytest.raises(ValueError, match="3 components"):
        plot.plot_harmonic_response(frf, [1.0, 2.0, 3.0])


def test_plot_safe_operation_map_marks_unsafe_region():
    rpm = np.linspace(1000.0, 12000.0, 40)
    height = np.linspace(0.70, 0.92, 6)
    amplitude = 1e-6 * (1 + 8 * np.exp(-(((rpm[None, :] - 6000) / 700) ** 2))) * (
        1 + 0 * height[:, None])
    fig = plot.plot_safe_operation_map(rpm, height, amplitude, limit=5e-6)
    ax, colorbar = fig.axes[:2]
    assert ax.get_xlabel() == "spindle speed [rpm]"
    assert ax.get_ylabel() == "platform height Z [mm]"
    assert colorbar.get_ylabel() == "vibration amplitude [µm]"
    mesh = ax.collections[0]
    np.testing.assert_allclose(mesh.get_array(), amplitude * 1e6, rtol=1e-12)
    assert ax.get_legend().get_texts()[0].get_text() == "unsafe: > 5 µm"
    calm = plot.plot_safe_operation_map(rpm, height, 0.5 * np.ones_like(amplitude) * 1e-6,
                                        limit=5e-6)
    assert calm.axes[0].get_legend() is None  # nothing above the limit: no unsafe region
    assert _png_bytes(fig).startswith(PNG_MAGIC)


def test_plot_mode_shapes_grid_titles_and_scales():
    base, top, origin = _paper_like_joints()
    shapes = np.eye(6)[:, :4]
    fig = plot.plot_mode_shapes(base, top, shapes, f_n=[112.5, 112.5, 181.6, 579.5],
                                labels=["x", "y", "torsion_z", "tilt_x"], origin=origin)
    assert len(fig.axes) == 4
    titles = [ax.get_title() for ax in fig.axes]
    assert titles[0].startswith("mode 1: x, 112.5 Hz\n(shape scaled by ")
    assert titles[3].startswith("mode 4: tilt_x, 579.5 Hz")
    with pytest.raises(ValueError, match=r"\(6, n_modes\)"):
        plot.plot_mode_shapes(base, top, np.ones((3, 2)))


def test_plot_platform_modes_places_joints_at_the_pose():
    from types import SimpleNamespace

    base, top, origin = _paper_like_joints()
    angle = np.radians(10.0)
    rotation = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0],
                         [0, 0, 1]])
    geometry = SimpleNamespace(base_joints=base, platform_joints=top - origin)
    pose = SimpleNamespace(position=origin, rotation=rotation)
    modes = SimpleNamespace(mode_shapes=np.zeros((6, 1)), f_n=np.array([100.0]),
                            labels=np.array(["x"]))
    fig = plot.plot_platform_modes(geometry, pose, modes)
    ax = fig.axes[0]
    # undeformed pods (lines 2..7) end at p_W = position + R p_P, in mm
    for i, line in enumerate(ax.get_lines()[2:8]):
        x, y, z = line.get_data_3d()
        np.testing.assert_allclose([x[1], y[1], z[1]],
                                   (origin + rotation @ (top[i] - origin)) * 1e3, rtol=1e-12)
    with pytest.raises(ValueError, match="one pose"):
        plot.plot_platform_modes(geometry, SimpleNamespace(position=np.zeros((2, 3)),
                                                           rotation=rotation), modes)


class _Map:
    """Duck type of hexvib.sweep.FrequencyMap (already squeezed)."""

    def __init__(self, names, axes, f_n, labels):
        self.axis_names, self.axes, self.f_n, self.labels = names, axes, f_n, labels

    def squeeze(self):
        return self


def test_plot_sweep_one_and_two_axes():
    z = np.array([0.71, 0.82, 0.93])
    f_n = np.array([[220.0, 220.0, 355.0], [150.0, 150.0, 240.0], [112.0, 112.0, 180.0]])
    labels = np.broadcast_to(np.array(["x", "y", "torsion_z"]), f_n.shape)
    fig = plot.plot_sweep(_Map(("z",), (z,), f_n, labels))
    ax = fig.axes[0]
    assert ax.get_xlabel() == "platform height Z [mm]"
    lines = {line.get_label(): line for line in ax.get_lines()}
    np.testing.assert_array_equal(lines["torsion_z"].get_ydata(), f_n[:, 2])
    x = np.array([-0.1, 0.0, 0.1])
    y = np.array([-0.05, 0.05])
    grid = np.arange(6.0).reshape(3, 2)[..., None] + np.zeros(6)  # (nx, ny, 6)
    fig2 = plot.plot_sweep(_Map(("x", "y"), (x, y), 100 + grid, grid.astype(str)))
    mesh = fig2.axes[0].collections[0]
    # rows of the colour map follow y, columns x: the transpose of the (x, y) grid
    np.testing.assert_array_equal(mesh.get_array(), (100 + grid[..., 0]).T)
    with pytest.raises(ValueError, match="one unit"):
        plot.plot_sweep(_Map(("x", "mass"), (x, y), 100 + grid, grid.astype(str)))


def test_adapters_accept_the_real_hexvib_objects():
    geometry_mod = pytest.importorskip("hexvib.geometry")
    from hexvib.inertia import PlatformInertia
    from hexvib.modal import modal_analysis
    from hexvib.model import PlatformModel
    from hexvib.pose import Pose
    from hexvib.response import harmonic_response
    from hexvib.sweep import sweep_workspace
    from modalid.podtable import PodTable

    geometry = geometry_mod.HexapodGeometry.paper()
    pods = PodTable.paper_table1()
    pose = Pose(position=[0.0, 0.0, 0.8], angles=[0.0, 0.0, 0.0])
    model = PlatformModel.at_pose(geometry, pose, pods, PlatformInertia.paper_default())
    modes = modal_analysis(model)
    fig = plot.plot_platform_modes(geometry, pose, modes)
    assert len(fig.axes) == 6
    freq = np.linspace(10.0, 1000.0, 100)
    response = plot.plot_harmonic_response(harmonic_response(model, freq),
                                           [500, 500, 500, 0, 0, 0])
    assert len(response.axes) == 2
    heights = np.linspace(*geometry.stroke_z, 3)
    sweep = plot.plot_sweep(sweep_workspace(geometry, pods, z=heights, masses=[40.6]))
    assert sweep.axes[0].get_xlabel() == "platform height Z [mm]"
    for figure in (fig, response, sweep):
        assert _png_bytes(figure).startswith(PNG_MAGIC)


def test_plot_vibration_ranges_bands_and_limit():
    rpm = np.linspace(1000.0, 12000.0, 12)
    low = np.vstack([np.full(12, 1e-6), np.full(12, 2e-6)])
    high = np.vstack([np.linspace(3e-6, 4e-6, 12), np.full(12, 5e-6)])
    fig = plot.plot_vibration_ranges(rpm, low, high, names=["u_x", "u_y"], limit=6e-6)
    ax = fig.axes[0]
    assert ax.get_ylabel() == "vibration amplitude [µm]"
    assert ax.get_xlabel() == "spindle speed [rpm]"
    lines = ax.get_lines()
    # per series: upper end, lower end (µm: 1e6, float rounding); then the limit line
    np.testing.assert_allclose(lines[0].get_ydata(), high[0] * 1e6, rtol=1e-12)
    np.testing.assert_allclose(lines[3].get_ydata(), low[1] * 1e6, rtol=1e-12)
    np.testing.assert_allclose(lines[4].get_ydata(), [6.0, 6.0], rtol=1e-12)
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["$u_x$", "$u_y$",
                                                                  "limit 6 µm"]
    with pytest.raises(ValueError, match="n_series"):
        plot.plot_vibration_ranges(rpm, low, high[:, :5])
    assert _png_bytes(fig).startswith(PNG_MAGIC)


class _Lobes:
    """Duck type of hexvib.chatter.StabilityLobes with a flat limit of 2 mm."""

    spindle_speed_rpm = np.array([[[3000.0, 4000.0, 5000.0], [1500.0, 2000.0, 2500.0]]])
    depth_limit = np.array([[4e-3, 2e-3, 4e-3]])
    critical_depth = 2e-3

    def limit_at(self, speeds):
        return np.full(np.shape(speeds), 2e-3)


def test_plot_stability_lobes_draws_lobes_envelope_and_points():
    from hexvib.plot_milling import plot_stability_lobes

    speeds = np.linspace(1000.0, 6000.0, 11)
    fig = plot_stability_lobes(_Lobes(), speeds, show_lobes=True, operating=([3500.0], [1e-3]),
                               axial_depths={"roughing-up": 4e-3})
    ax = fig.axes[0]
    assert ax.get_xlabel() == "spindle speed [rpm]"
    assert ax.get_ylabel() == "axial depth [mm]"
    assert ax.get_yscale() == "log"
    assert ax.get_xlim() == pytest.approx((1000.0, 6000.0))
    lines = ax.get_lines()
    np.testing.assert_array_equal(lines[1].get_xdata(), [1500.0, 2000.0, 2500.0])
    np.testing.assert_allclose(lines[1].get_ydata(), [4.0, 2.0, 4.0], rtol=1e-12)  # mm
    envelope = next(ln for ln in lines if ln.get_label() == "stability limit")
    np.testing.assert_allclose(envelope.get_ydata(), 2.0, rtol=1e-12)
    point = next(ln for ln in lines if ln.get_label() == "operating point")
    np.testing.assert_allclose(point.get_ydata(), [1.0], rtol=1e-12)
    cut = next(ln for ln in lines if ln.get_label() == "roughing-up: a = 4 mm")
    np.testing.assert_allclose(cut.get_ydata(), [4.0, 4.0], rtol=1e-12)
    assert _png_bytes(fig).startswith(PNG_MAGIC)


def test_plot_stability_lobes_of_real_chatter_result():
    chatter = pytest.importorskip("hexvib.chatter")
    from hexvib.milling import paper_condition

    freq = np.linspace(1.0, 1500.0, 1500)
    omega = 2 * np.pi * freq
    k, m = 2e7, 40.0
    values = np.zeros((2, 2, freq.size), complex)
    values[0, 0] = 1 / (k - omega**2 * m + 1j * omega * 2 * 0.03 * np.sqrt(k * m))
    values[1, 1] = values[0, 0] / 1.2
    frf = FRF(freq=freq, values=values, quantity="receptance",
              outputs=(Channel("x", Quantity.DISPLACEMENT), Channel("y", Quantity.DISPLACEMENT)),
              inputs=(Channel("Fx", Quantity.FORCE), Channel("Fy", Quantity.FORCE)),
              estimator="model")
    lobes = chatter.stability_lobes(frf, paper_condition("roughing", "up"), n_lobes=5)
    speeds = np.linspace(1000.0, 20000.0, 200)
    from hexvib.plot_milling import plot_stability_lobes

    fig = plot_stability_lobes(lobes, speeds)
    envelope = next(ln for ln in fig.axes[0].get_lines() if ln.get_label() == "stability limit")
    limit = lobes.limit_at(speeds)
    np.testing.assert_allclose(envelope.get_ydata(), np.where(np.isfinite(limit), limit, np.nan)
                               * 1e3, rtol=1e-12)
    assert _png_bytes(fig).startswith(PNG_MAGIC)


def test_mode_shape_legend_covers_no_panel_and_explains_the_scale():
    base, top, origin = _paper_like_joints()
    fig = plot.plot_mode_shapes(base, top, np.eye(6), f_n=np.arange(1.0, 7.0) * 100.0,
                                labels=["x", "y", "z", "tilt_x", "tilt_y", "torsion_z"],
                                origin=origin)
    assert all(ax.get_legend() is None for ax in fig.axes)
    (legend,) = fig.legends
    assert "scaled for display" in legend.get_title().get_text()
    assert [t.get_text() for t in legend.get_texts()] == [
        "base", "platform, undeformed", "platform, mode shape"]
    for ax in fig.axes:
        assert "shape scaled by " in ax.get_title() and " for display" in ax.get_title()
    fig.draw_without_rendering()
    box = legend.get_window_extent()
    for ax in fig.axes:
        assert not box.overlaps(ax.get_window_extent())  # below every panel


def _real_lobes():
    from hexvib.chatter import stability_lobes
    from hexvib.milling import paper_condition

    freq = np.linspace(1.0, 1500.0, 1500)
    omega = 2 * np.pi * freq
    k, m = 2e7, 40.0
    values = np.zeros((2, 2, freq.size), complex)
    values[0, 0] = 1 / (k - omega**2 * m + 1j * omega * 2 * 0.03 * np.sqrt(k * m))
    values[1, 1] = values[0, 0] / 1.2
    frf = FRF(freq=freq, values=values, quantity="receptance",
              outputs=(Channel("x", Quantity.DISPLACEMENT), Channel("y", Quantity.DISPLACEMENT)),
              inputs=(Channel("Fx", Quantity.FORCE), Channel("Fy", Quantity.FORCE)),
              estimator="model")
    return stability_lobes(frf, paper_condition("roughing", "up"), n_lobes=5)


def test_chatter_plot_draws_roughing_and_finishing_in_distinct_styles():
    from hexvib.plot_milling import plot_stability_lobes

    fig = plot_stability_lobes(_real_lobes(), np.linspace(1000.0, 20000.0, 200),
                               axial_depths={"roughing": 4e-3, "finishing": 1e-3})
    ax = fig.axes[0]
    cuts = {ln.get_label().split(":")[0]: ln for ln in ax.get_lines()
            if ln.get_label().startswith(("roughing", "finishing"))}
    rough, finish = cuts["roughing"], cuts["finishing"]
    np.testing.assert_allclose(rough.get_ydata(), 4.0)  # mm
    np.testing.assert_allclose(finish.get_ydata(), 1.0)
    assert rough.get_color() != finish.get_color()
    assert rough.get_linestyle() != finish.get_linestyle()
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "roughing: a = 4 mm" in legend and "finishing: a = 1 mm" in legend
