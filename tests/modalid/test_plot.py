"""modalid.plot: figures are built headless, carry units, and draw exactly the input data.

Known truth: the data handed to matplotlib are the FRF / table / record values themselves, so
plotted arrays are compared exactly (or to float rounding where a unit scale is applied).
"""

import io
import subprocess
import sys
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from modalid import plot
from modalid.errors import ChannelError
from modalid.frf import FRF
from modalid.identify.stabilization import StabilizationChart
from modalid.podtable import PodTable
from modalid.records import Channel, Record
from modalid.synth import ModalModel
from modalid.units import Quantity

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _png_bytes(fig) -> bytes:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=50)
    return buffer.getvalue()


@pytest.fixture
def model():
    # closed pod of the paper's Table 1 plus a second pod mode in band
    return ModalModel.from_stiffness([2546.0, 4100.0], [0.033, 0.02], [2.5e8, 6.0e8])


@pytest.fixture
def measured(model, rng):
    freq = np.linspace(0.0, 6400.0, 801)
    frf = model.frf(freq, quantity="accelerance", output_names=("acc",),
                    input_names=("force",))
    coherence = np.clip(0.97 + 0.02 * rng.standard_normal((1, freq.size)), 0, 1)
    return replace(frf, coherence=coherence, estimator="H1")


def test_plot_frf_panels_units_and_data(measured, model):
    fit = model.frf(measured.freq[1:], quantity="receptance", output_names=("acc",),
                    input_names=("force",))
    fig = plot.plot_frf(measured, overlay=fit, band=(2300.0, 2800.0), markers=[2546.0])
    ax_mag, ax_phase, ax_coh = fig.axes
    assert len(fig.axes) == 3
    assert "m/(N s²)" in ax_mag.get_ylabel()
    assert "[deg]" in ax_phase.get_ylabel()
    assert "coherence" in ax_coh.get_ylabel()
    assert ax_coh.get_xlabel() == "frequency [Hz]"
    assert ax_mag.get_yscale() == "log"
    h = measured.values[0, 0]
    data, overlay = ax_mag.get_lines()[:2]
    np.testing.assert_array_equal(data.get_xdata(), measured.freq)
    np.testing.assert_array_equal(data.get_ydata(), np.abs(h))
    np.testing.assert_array_equal(ax_phase.get_lines()[0].get_ydata(), np.degrees(np.angle(h)))
    np.testing.assert_array_equal(ax_coh.get_lines()[0].get_ydata(), measured.coherence[0])
    # the overlay was given as receptance and is drawn converted to accelerance:
    # |(j w)^2 X/F| equals the exact accelerance to float rounding (rtol 1e-12)
    assert overlay.get_label() == "fit"
    np.testing.assert_allclose(overlay.get_ydata(), np.abs(h[1:]), rtol=1e-12)
    assert _png_bytes(fig).startswith(PNG_MAGIC)


@pytest.mark.parametrize(
    ("form", "motion", "load", "unit"),
    [
        ("receptance", Quantity.DISPLACEMENT, Quantity.FORCE, "[m/N]"),
        ("mobility", Quantity.VELOCITY, Quantity.FORCE, "[m/(N s)]"),
        ("receptance", Quantity.ANGLE, Quantity.MOMENT, "[rad/(N m)]"),
        ("accelerance", Quantity.ANGULAR_ACCELERATION, Quantity.FORCE, "[rad/(N s²)]"),
    ],
)
def test_plot_frf_unit_follows_quantity(form, motion, load, unit):
    freq = np.linspace(10.0, 100.0, 10)
    frf = FRF(freq=freq, values=np.ones((1, 1, 10), complex), quantity=form,
              outputs=(Channel("out", motion),), inputs=(Channel("in", load),))
    fig = plot.plot_frf(frf)
    assert len(fig.axes) == 2  # no coherence panel without coherence
    assert fig.axes[0].get_ylabel().endswith(unit)


def test_plot_frf_selects_pair_and_names_missing_channel(model):
    freq = np.linspace(100.0, 6000.0, 50)
    two = ModalModel(f_n=model.f_n, zeta=model.zeta,
                     modal_constants=np.ones((2, 2, 1))).frf(freq, output_names=("a", "b"))
    fig = plot.plot_frf(two, output="b")
    np.testing.assert_array_equal(fig.axes[0].get_lines()[0].get_ydata(),
                                  np.abs(two.values[1, 0]))
    assert len(fig.axes[0].get_lines()) == 1
    assert len(plot.plot_frf(two).axes[0].get_lines()) == 2  # both pairs by default
    with pytest.raises(ChannelError, match="'c'"):
        plot.plot_frf(two, output="c")


def _poles():
    orders = np.array([4, 6, 8])
    freq = [np.array([2546.0, 3000.0]), np.array([2546.5, 4100.0, 5000.0]),
            np.array([2546.2, 4100.1, np.nan])]
    stable_f = [np.array([False, False]), np.array([True, False, False]),
                np.array([True, True, False])]
    stable_d = [np.array([False, False]), np.array([True, False, False]),
                np.array([True, False, False])]
    stable_v = [np.array([False, False]), np.array([False, False, False]),
                np.array([True, False, False])]
    return orders, freq, stable_f, stable_d, stable_v


def _points_by_label(fig) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    return {line.get_label(): (np.asarray(line.get_xdata()), np.asarray(line.get_ydata()))
            for line in fig.axes[0].get_lines() if not line.get_label().startswith("_")}


def test_plot_stabilization_categories_from_arrays(measured):
    orders, freq, stable_f, stable_d, stable_v = _poles()
    fig = plot.plot_stabilization(freq, orders, stable_freq=stable_f, stable_damping=stable_d,
                                  stable_vector=stable_v, frf=measured, selected=[2546.2])
    assert len(fig.axes) == 2  # chart plus the FRF on a right-hand axis
    assert fig.axes[0].get_ylabel() == "model order [1]"
    assert "m/(N s²)" in fig.axes[1].get_ylabel()
    points = _points_by_label(fig)
    # by hand from the flags above; the NaN pole is dropped
    np.testing.assert_array_equal(points["new / unstable"][0], [2546.0, 3000.0, 4100.0, 5000.0])
    np.testing.assert_array_equal(points["stable frequency"][0], [4100.1])
    np.testing.assert_array_equal(points["stable frequency + damping"][0], [2546.5])
    np.testing.assert_array_equal(points["stable frequency + damping + vector"], [[2546.2], [8]])
    assert _png_bytes(fig).startswith(PNG_MAGIC)


def test_plot_stabilization_accepts_chart_object_and_flat_arrays():
    orders, freq, stable_f, stable_d, stable_v = _poles()
    chart = SimpleNamespace(f_n=freq, order=orders, is_stable_frequency=stable_f,
                            is_stable_damping=stable_d, is_stable_vector=stable_v)
    reference = _points_by_label(plot.plot_stabilization(chart))
    flat_order = np.concatenate([np.full(len(f), n) for f, n in zip(freq, orders, strict=True)])
    flat = _points_by_label(plot.plot_stabilization(
        np.concatenate(freq), flat_order, stable_freq=np.concatenate(stable_f),
        stable_damping=np.concatenate(stable_d), stable_vector=np.concatenate(stable_v)))
    assert reference.keys() == flat.keys()
    for label, (x, y) in reference.items():
        np.testing.assert_array_equal(flat[label][0], x)
        np.testing.assert_array_equal(flat[label][1], y)
    with pytest.raises(TypeError, match="f_n"):
        plot.plot_stabilization(SimpleNamespace(order=orders))


def test_plot_stabilization_of_identification_chart():
    # poles of two physical modes that settle from order 6 on, plus one wandering pole
    def pole(f, zeta):
        w = 2 * np.pi * f
        return -zeta * w + 1j * w * np.sqrt(1 - zeta**2)

    orders = [4, 6, 8, 10]
    poles = [np.array([pole(2546.0 + 40.0 / n**2, 0.033), pole(4100.0, 0.02),
                       pole(1000.0 + 300.0 * n, 0.1)]) for n in orders]
    chart = StabilizationChart.from_poles(orders, poles, [None] * 4, band=(500.0, 6000.0),
                                          method="lscf")
    fig = plot.plot_stabilization(chart, selected=[2546.0, 4100.0])
    points = _points_by_label(fig)
    stable = chart.is_stable
    assert np.sum(stable) >= 4  # both modes stable at orders 6, 8, 10 (truth built in)
    np.testing.assert_array_equal(points["stable frequency + damping + vector"][0],
                                  chart.f_n[stable])
    np.testing.assert_array_equal(points["stable frequency + damping + vector"][1],
                                  chart.order[stable])
    n_drawn = sum(x.size for x, _ in points.values())
    assert n_drawn == chart.f_n.size  # every pole drawn exactly once
    assert fig.axes[0].get_xlim() == chart.band


def test_plot_pod_table_points_curve_and_error_bars():
    base = PodTable.paper_table1()
    table = replace(base, k_t_std=0.02 * base.k_t, c_t_std=None)
    fig = plot.plot_pod_table(table, n=50)
    ax_k, ax_c = fig.axes
    assert ax_c.get_xlabel() == "pod length L [mm]"
    assert "[N/m]" in ax_k.get_ylabel()
    assert "[N s/m]" in ax_c.get_ylabel()
    curve_k, points_k = ax_k.get_lines()[:2]
    lengths = np.linspace(*table.length_range, 50)
    # x is drawn in mm: 1e3 * L to float rounding
    np.testing.assert_allclose(curve_k.get_xdata(), lengths * 1e3, rtol=1e-15)
    np.testing.assert_array_equal(curve_k.get_ydata(), table.k_t_at(lengths))
    np.testing.assert_array_equal(points_k.get_ydata(), table.k_t)
    np.testing.assert_array_equal(ax_c.get_lines()[0].get_ydata(), table.c_t_at(lengths))
    # error bars only where a std is given: one bar collection on K_T, none on C_T
    bars_k = [c for c in ax_k.collections if len(c.get_segments()) == table.n_rows]
    assert len(bars_k) == 1
    segments = np.array(bars_k[0].get_segments())
    np.testing.assert_allclose(segments[:, 1, 1] - segments[:, 0, 1], 2 * table.k_t_std,
                               rtol=1e-12)
    assert not [c for c in ax_c.collections if hasattr(c, "get_segments")]
    assert [t.get_text() for t in ax_k.texts] == ["closed", "semi-open", "open"]
    assert _png_bytes(fig).startswith(PNG_MAGIC)


def _record(n: int, fs: float = 1000.0) -> Record:
    t = np.arange(n) / fs
    samples = np.vstack([np.sin(2 * np.pi * 5 * t), 9.81 * np.cos(2 * np.pi * 3 * t)])
    samples[1, n // 3] = 50.0  # a spike the envelope must keep
    return Record(samples=samples, fs=fs, channels=(Channel("force", Quantity.FORCE),
                                                     Channel("acc", Quantity.ACCELERATION)))


def test_plot_time_record_short_is_exact():
    record = _record(500)
    fig = plot.plot_time_record(record, t_max=0.2)
    assert len(fig.axes) == 2
    assert fig.axes[0].get_ylabel() == "force [N]"
    assert fig.axes[1].get_ylabel() == "acc [m/s^2]"
    assert fig.axes[1].get_xlabel() == "time [s]"
    line = fig.axes[0].get_lines()[0]
    np.testing.assert_array_equal(line.get_xdata(), np.arange(200) / 1000.0)
    np.testing.assert_array_equal(line.get_ydata(), record.signal("force")[:200])
    one = plot.plot_time_record(record, channels=["acc"])
    assert len(one.axes) == 1
    assert _png_bytes(fig).startswith(PNG_MAGIC)


def test_plot_time_record_envelope_keeps_extremes():
    record = _record(100_000)
    fig = plot.plot_time_record(record, max_points=2000)
    line = fig.axes[1].get_lines()[0]
    y = np.asarray(line.get_ydata())
    assert y.size == 2000  # 1000 bins, min and max each
    assert y.max() == 50.0  # the spike survives decimation exactly
    assert y.min() == record.signal("acc").min()


def test_plot_module_imports_no_matplotlib_until_called():
    code = ("import sys, modalid.plot\n"
            "print(any(m.startswith('matplotlib') for m in sys.modules))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=False)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "False"


# -- unexcited band -----------------------------------------------------------------------------
def test_plot_frf_greys_the_unexcited_band_and_scales_to_the_excited_lines(measured):
    """Above the excitation band the FRF is noise over noise: drawn grey, not setting the
    magnitude axis; the excited lines keep their colour and their exact values."""
    freq = np.linspace(0.0, 8000.0, 1001)
    values = np.ones((1, 1, freq.size), complex)
    values[0, 0, freq > 6400.0] = 1e4  # the full-scale noise the force did not excite
    values[0, 0, freq == 4000.0] = 50.0  # a resonance peak inside the band
    frf = replace(measured, freq=freq, values=values,
                  coherence=np.where(freq > 6400.0, 0.05, 0.99)[np.newaxis])
    fig = plot.plot_frf(frf, excited=(0.0, 6400.0))
    ax_mag, ax_phase, ax_coh = fig.axes
    data, grey = ax_mag.get_lines()[:2]
    inside = freq <= 6400.0
    np.testing.assert_array_equal(data.get_ydata()[inside], np.abs(values[0, 0, inside]))
    assert np.isnan(data.get_ydata()[~inside]).all()
    assert grey.get_color() == "0.6"
    np.testing.assert_array_equal(grey.get_ydata()[~inside], 1e4)
    assert np.isnan(grey.get_ydata()[freq < 6336.0]).all()  # joined by one line only
    # the axis spans the excited lines (peak 50, floor 1) with a factor 2 of margin each side
    assert ax_mag.get_ylim() == pytest.approx((0.5, 100.0))
    labels = [t.get_text() for t in ax_mag.get_legend().get_texts()]
    assert "not excited" in labels
    for axis in (ax_mag, ax_phase, ax_coh):
        (span,) = [p for p in axis.patches if p.get_facecolor()[:3] == pytest.approx(
            (0.85, 0.85, 0.85))]
        assert span.get_x() == pytest.approx(6400.0 + 4.0)  # first unexcited line - half a line
    assert np.isnan(ax_coh.get_lines()[0].get_ydata()[~inside]).all()


def test_plot_frf_without_excited_band_draws_every_line():
    freq = np.linspace(0.0, 100.0, 11)
    frf = FRF(freq=freq, values=np.ones((1, 1, 11), complex), quantity="receptance",
              outputs=(Channel("x", Quantity.DISPLACEMENT),),
              inputs=(Channel("f", Quantity.FORCE),))
    fig = plot.plot_frf(frf)
    assert len(fig.axes[0].get_lines()) == 1
    assert fig.axes[0].get_legend() is None


def test_excited_band_is_where_the_force_has_power():
    """A periodic random force over 0-6400 Hz at fs 16384: the lines above 6400 Hz hold
    round-off only (far below -30 dB), the DC line is removed by the generator."""
    from modalid.estimate import estimate_frf
    from modalid.report.figures import excited_band
    from modalid.synth import periodic_random_record

    pod = ModalModel.from_stiffness(f_n=[2546.0], zeta=[0.033], k=[2.5e8])
    record = periodic_random_record(pod, fs=16384, n_periods=2, period_samples=4096,
                                    band=(0, 6400), force_rms=0.2, rng=1)
    frf = estimate_frf(record, window="rect", nperseg=4096)
    low, high = excited_band(record, record.channel_names[0], frf)
    assert high == pytest.approx(6400.0)  # the band's last line (4 Hz spacing)
    assert low <= 8.0
    assert excited_band(replace(record), record.channel_names[0], frf.band(100.0, 6000.0)) \
        is None


# -- rendering ---------------------------------------------------------------------------------
def test_decimation_keeps_every_pixel_columns_extremes_and_gaps():
    """Per pixel column the first, lowest, highest and last point stay (original points):
    the drawn extremes, hence every resonance peak, are exact; NaN gaps stay gaps."""
    from matplotlib.figure import Figure

    from modalid.report.render import decimate_lines

    rng = np.random.default_rng(3)
    x = np.linspace(10.0, 20000.0, 40_000)
    y = np.abs(rng.standard_normal(x.size)) + 1e-3
    y[12_345] = 1e3  # a resonance peak one sample wide
    y[30_000:30_100] = np.nan
    fig = Figure(figsize=(4.0, 3.0), dpi=100)
    ax = fig.add_subplot()
    ax.loglog(x, y)
    ax.plot(x, y, "o")  # markers: every point shows, left alone
    removed = decimate_lines(fig)
    kept_x, kept_y = ax.lines[0].get_data()
    assert removed == x.size - kept_x.size > 30_000
    assert ax.lines[1].get_xdata().size == x.size
    assert np.isin(kept_x, x).all() and (np.diff(kept_x) > 0).all()  # original, in order
    assert np.nanmax(kept_y) == 1e3
    assert kept_x[0] == x[0] and kept_x[-1] == x[-1]
    assert 1 <= np.isnan(kept_y).sum() <= 2  # the gap
    columns = np.floor((np.log10(x) - np.log10(x[0])) / np.ptp(np.log10(x)) * 400)
    kept = np.isin(x, kept_x)
    for column in np.unique(columns):
        pick = (columns == column) & np.isfinite(y)
        if pick.any():
            assert np.max(y[pick & kept]) == np.max(y[pick])
            assert np.min(y[pick & kept]) == np.min(y[pick])


def test_mesh_decimation_keeps_each_pixel_columns_largest_value_and_edges():
    """A 3 x 24,000 quad mesh on 400 px: one quad per pixel column, spanning original edges,
    holding the largest value it covers (a one-quad resonance keeps its value), masked only
    where every quad it covers is masked."""
    from matplotlib.figure import Figure

    from modalid.report.render import decimate_meshes

    rng = np.random.default_rng(5)
    x = np.linspace(0.0, 20000.0, 24_001)  # quad edges
    y = np.array([0.70, 0.80, 0.85, 0.93])
    values = rng.uniform(1.0, 2.0, (3, x.size - 1))
    values[1, 7_777] = 500.0
    values = np.ma.masked_array(values, mask=np.zeros(values.shape, dtype=bool))
    values[2, 12_000:12_400] = np.ma.masked  # 400 quads: at least one whole column
    fig = Figure(figsize=(4.0, 3.0), dpi=100)
    ax = fig.add_subplot()
    mesh = ax.pcolormesh(x, y, values)
    small = ax.pcolormesh(x[:50], y, values[:, :49])  # few quads: left alone
    removed = decimate_meshes(fig)
    coordinates, merged = mesh.get_coordinates(), mesh.get_array()
    edges = coordinates[0, :, 0]
    assert removed == values.size - merged.size and merged.shape[1] <= 400
    assert np.isin(edges, x).all() and edges[0] == x[0] and edges[-1] == x[-1]
    np.testing.assert_array_equal(coordinates[:, 0, 1], y)
    assert merged.max() == 500.0
    for k in range(merged.shape[1]):
        covered = values[:, np.searchsorted(x, edges[k]):np.searchsorted(x, edges[k + 1])]
        np.testing.assert_array_equal(np.ma.getmaskarray(merged[:, k]),
                                      np.ma.getmaskarray(covered).all(axis=1))
        np.testing.assert_array_equal(merged[:, k].filled(0.0),
                                      covered.max(axis=1).filled(0.0))
    assert small.get_array().shape == (3, 49)


def test_rendered_figure_refuses_other_save_settings():
    from modalid.report.render import FigureRenderer

    table = PodTable.paper_table1()
    with FigureRenderer(workers=0, record=True) as renderer:
        pending = renderer.submit(plot.plot_pod_table, table, dpi=60)
        again = renderer.submit(plot.plot_pod_table, table, dpi=60)
        buffer = io.BytesIO()
        pending.savefig(buffer, format="png", dpi=60, metadata={"Software": None})
        with pytest.raises(ValueError, match="rendered as png at 60 dpi"):
            pending.savefig(io.BytesIO(), format="png", dpi=110)
        with pytest.raises(ValueError, match="bbox_inches"):
            pending.savefig(io.BytesIO(), bbox_inches="tight")
    assert again is pending  # one specification, rendered once
    assert buffer.getvalue().startswith(PNG_MAGIC)
    assert pending.content == _content(plot.plot_pod_table(table))


def _content(fig):
    from modalid.report.render import figure_content

    return figure_content(fig)


def test_figure_content_sees_data_labels_and_legends():
    from matplotlib.figure import Figure

    def figure(y, label="a", title="t"):
        fig = Figure()
        ax = fig.add_subplot()
        ax.plot([0.0, 1.0], y, label=label)
        ax.set_title(title)
        ax.legend()
        return fig

    reference = _content(figure([0.0, 1.0]))
    assert _content(figure([0.0, 1.0])) == reference
    assert _content(figure([0.0, 2.0])) != reference
    assert _content(figure([0.0, 1.0], label="b")) != reference
    assert _content(figure([0.0, 1.0], title="u")) != reference


def test_workers_never_rerun_a_script_without_a_main_guard(tmp_path):
    """A worker process starts without the caller's main module: a script that renders
    figures at top level, with no ``if __name__ == "__main__":``, runs its body once."""
    log = tmp_path / "runs.txt"
    script = tmp_path / "unguarded.py"
    script.write_text(
        "from modalid.plot import plot_pod_table\n"
        "from modalid.podtable import PodTable\n"
        "from modalid.report.render import FigureRenderer\n"
        f"with open({str(log)!r}, 'a') as f:\n"
        "    f.write('ran\\n')\n"
        "with FigureRenderer(workers=1) as renderer:\n"
        "    image = renderer.submit(plot_pod_table, PodTable.paper_table1(), dpi=30).image\n"
        "print(image[:8] == b'\\x89PNG\\r\\n\\x1a\\n')\n")
    result = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                            check=False, timeout=300)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "True"
    assert log.read_text() == "ran\n"


def test_bad_worker_setting_is_a_one_line_error(monkeypatch, capsys):
    from hexvib.cli import main
    from modalid.errors import SettingError
    from modalid.report.render import WORKERS_VARIABLE, FigureRenderer

    monkeypatch.setenv(WORKERS_VARIABLE, "two")
    with pytest.raises(SettingError, match="MODALID_FIGURE_WORKERS='two'"):
        FigureRenderer()
    assert main(["run", "--fast", "--output", "/nonexistent/never"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hexvib: error: MODALID_FIGURE_WORKERS='two'")
