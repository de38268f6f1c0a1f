"""Quality gates of every fit: resolvability, fit quality, adapted orders, bad input at the
command line. Known truth: exact modal FRFs from modalid.synth."""

import json
from dataclasses import replace

import numpy as np
import pytest

from modalid import cli
from modalid.errors import FitError
from modalid.identify import (
    POOR_FIT_ERROR,
    default_orders,
    fit_lsfd,
    fit_mdof,
    fit_mode,
    fit_peak,
    fit_sdof,
)
from modalid.io import write_frf
from modalid.stiffness import pod_stiffness
from modalid.synth import ModalModel

FREQ = np.arange(0.0, 1000.0 + 0.5, 1.0)  # 1 Hz lines
SINGLE_METHODS = ("sdof", "circle", "halfpower", "peak")


def _sdof(f_n, zeta, k=1e6):
    return ModalModel.from_stiffness(f_n=[f_n], zeta=[zeta], k=[k])


def _noisy(frf, relative, seed=0):
    rng = np.random.default_rng(seed)
    scale = relative * np.sqrt(np.mean(np.abs(frf.values) ** 2))
    noise = scale * (rng.standard_normal(frf.values.shape)
                     + 1j * rng.standard_normal(frf.values.shape)) / np.sqrt(2)
    return replace(frf, values=frf.values + noise)


# -- resolvability ----------------------------------------------------------------------------

# half-power bandwidth 2 zeta f_n = 0.06 Hz against 1 Hz lines; the peak on a line, a third
# of the way and midway between two (where two lines stand at half power: the case a
# bandwidth read off the lines gets wrong)
@pytest.mark.parametrize("f_n", [300.0, 300.3, 300.5])
@pytest.mark.parametrize("method", SINGLE_METHODS)
def test_unresolved_peak_is_refused_with_both_numbers(method, f_n):
    frf = _sdof(f_n, 1e-4).frf(FREQ, quantity="accelerance")
    with pytest.raises(FitError, match=r"line spacing 1 Hz"):
        fit_mode(frf, (250.0, 350.0), method=method)


@pytest.mark.parametrize("method", SINGLE_METHODS)
def test_unresolved_peak_gives_a_true_upper_bound_when_allowed(method):
    zeta = 1e-4
    frf = _sdof(300.3, zeta).frf(FREQ, quantity="accelerance")
    mode = fit_mode(frf, (250.0, 350.0), method=method, allow_unresolved=True)
    assert not mode.is_resolved
    assert mode.flags[0] == "unresolved"
    # a bound: above the truth, and no wider than a few lines (n + 1 lines at most 3)
    assert zeta < mode.zeta <= 3 * 1.0 / (2 * 300.0)
    assert np.isnan(mode.zeta_std)
    assert mode.f_n == pytest.approx(300.3, abs=1.0)  # known to a line
    entry = mode.to_dict()
    assert entry["zeta_is_upper_bound"] is True
    assert entry["zeta_std"] is None
    with pytest.raises(FitError, match="upper bound"):
        pod_stiffness(frf, mode)


@pytest.mark.parametrize("method", SINGLE_METHODS)
def test_resolved_peak_passes_every_gate(method):
    # bandwidth 12 Hz over 1 Hz lines: resolved, exact data, good fit
    frf = _sdof(300.0, 0.02).frf(FREQ, quantity="accelerance")
    mode = fit_mode(frf, (200.0, 400.0), method=method, n_bootstrap=0) if method != "sdof" \
        else fit_sdof(frf, (200.0, 400.0))
    assert mode.is_resolved and mode.quality == "good" and mode.flags == ()
    # the bandwidth is read to a fraction of a line: the non-parametric methods to 2 %
    assert mode.zeta == pytest.approx(0.02, rel=0.02)


def test_mdof_unresolved_mode_is_refused_or_bounded():
    model = ModalModel(np.array([300.3, 600.0]), np.array([1e-4, 0.02]),
                       np.ones((2, 1, 1)) * 1e3)
    frf = model.frf(FREQ, quantity="accelerance")
    with pytest.raises(FitError, match=r"below the line spacing 1 Hz"):
        fit_lsfd(frf, (100.0, 900.0), [300.3, 600.0], [1e-4, 0.02])
    fit = fit_lsfd(frf, (100.0, 900.0), [300.3, 600.0], [1e-4, 0.02], allow_unresolved=True)
    assert fit.mode_flags == (("unresolved",), ())
    assert fit.zeta[0] > 1e-4 and np.isnan(fit.zeta_std[0])
    assert fit.to_dict()["modes"][0]["zeta_is_upper_bound"] is True


# -- fit quality ----------------------------------------------------------------------------

def _two_modes():
    # two equal modes 10 % apart: a single-mode fit over both cannot describe the band
    model = ModalModel(np.array([300.0, 330.0]), np.array([0.01, 0.01]),
                       np.ones((2, 1, 1)) * 1e3)
    return model.frf(FREQ, quantity="accelerance")


@pytest.mark.parametrize("method", SINGLE_METHODS)
def test_two_modes_in_a_single_mode_band_are_poor(method):
    mode = fit_mode(_two_modes(), (250.0, 400.0), method=method)
    assert mode.fit_error > POOR_FIT_ERROR
    assert mode.quality == "poor" and "poor_fit" in mode.flags
    assert mode.to_dict()["quality"] == "poor"


def test_quality_threshold_is_a_setting():
    frf = _noisy(_sdof(300.0, 0.02).frf(FREQ, quantity="accelerance"), 0.05)
    mode = fit_sdof(frf, (200.0, 400.0))
    assert mode.quality == "good"
    strict = fit_sdof(frf, (200.0, 400.0), max_fit_error=mode.fit_error / 2)
    assert strict.quality == "poor"
    with pytest.raises(ValueError, match="max_fit_error"):
        fit_peak(frf, (200.0, 400.0), max_fit_error=0.0)


def test_mdof_missing_mode_is_poor():
    frf = _two_modes()
    fit = fit_lsfd(frf, (250.0, 400.0), [300.0], [0.01], refine=False)
    assert fit.synthesis_error > POOR_FIT_ERROR
    assert fit.quality == "poor"
    assert fit.to_dict()["quality"] == "poor"
    assert "poor_fit" in fit.mode_estimate(0).flags


# -- orders adapted to the band -------------------------------------------------------------

def test_default_orders_never_exceed_the_band():
    for n_lines in (8, 12, 20, 63, 121, 5000):
        orders = default_orders(n_lines)
        assert 2 * orders[-1] + 2 <= n_lines
        assert orders == tuple(sorted(set(orders)))


def test_short_band_fits_with_default_orders():
    # 63 lines: the fixed orders 2..60 would need 122
    frf = _noisy(_sdof(300.0, 0.02).frf(FREQ, quantity="accelerance"), 1e-3)
    fit = fit_mdof(frf, (270.0, 332.0), method="lscf")
    assert fit.n_modes == 1
    assert fit.f_n[0] == pytest.approx(300.0, rel=5e-4)
    with pytest.raises(FitError, match="at most order 30"):
        fit_mdof(frf, (270.0, 332.0), method="lscf", orders=range(2, 41, 2))


def test_roving_hammer_is_solved_on_the_output_side():
    # one accelerometer, three hammer points: poles from the transposed FRF
    f_n = np.array([110.0, 240.0, 385.0, 520.0, 700.0, 880.0])
    zeta = np.array([0.02, 0.015, 0.012, 0.018, 0.02, 0.01])
    shapes = np.sin(np.outer((np.arange(8) + 0.5) / 8, np.arange(1, 7)) * np.pi)
    constants = np.einsum("or,ir->roi", shapes[[1]], shapes[[0, 3, 6]])
    frf = _noisy(ModalModel(f_n, zeta, constants).frf(FREQ, quantity="accelerance"), 3e-3)
    fit = fit_mdof(frf, (20.0, 1000.0), method="plscf")
    assert fit.settings["references"] == "outputs"
    assert fit.n_modes == 6
    np.testing.assert_allclose(fit.f_n, f_n, rtol=5e-4)  # 0.05 %
    np.testing.assert_allclose(fit.zeta, zeta, rtol=0.05)


# -- command line -------------------------------------------------------------------------

def _run(capsys, argv):
    try:
        code = cli.main(argv)
    except SystemExit as stop:
        code = stop.code
    out, err = capsys.readouterr()
    return code, out, err


def _write(tmp_path, frf, name="frf.csv"):
    path = tmp_path / name
    write_frf(frf, path)
    return str(path)


def test_fit_text_shows_std_and_fit_error(tmp_path, capsys):
    frf = _noisy(_sdof(300.0, 0.02).frf(FREQ, quantity="accelerance"), 1e-3)
    path = _write(tmp_path, frf)
    code, out, err = _run(capsys, ["fit", path, "--band", "200", "400"])
    assert code == 0, err
    line = out.strip().splitlines()[-1]
    assert line.startswith("f_n ") and " \u00b1 " in line and "fit error" in line
    value, std = line.split("f_n ")[1].split(" Hz")[0].split(" \u00b1 ")
    assert float(value) == pytest.approx(300.0, rel=1e-5)
    decimals = len(std.split(".")[1]) if "." in std else 0
    assert len(std.replace(".", "").lstrip("0")) == 2  # two significant digits
    assert (len(value.split(".")[1]) if "." in value else 0) == decimals  # rounded to match


def test_fit_poor_quality_warns_and_strict_exits_1(tmp_path, capsys):
    path = _write(tmp_path, _two_modes())
    argv = ["fit", path, "--band", "250", "400", "--method", "sdof", "-o",
            str(tmp_path / "modes.json")]
    code, _, err = _run(capsys, argv)
    assert code == 0
    assert err.count("modalid: warning:") == 1 and "quality poor" in err
    assert json.loads((tmp_path / "modes.json").read_text())["modes"][0]["quality"] == "poor"
    code, _, err = _run(capsys, [*argv[:-2], "--strict"])
    assert code == 1 and "quality poor" in err


def test_fit_unresolved_refused_then_bounded(tmp_path, capsys):
    path = _write(tmp_path, _sdof(300.3, 1e-4).frf(FREQ, quantity="accelerance"))
    code, out, err = _run(capsys, ["fit", path, "--band", "250", "350", "--method",
                                   "halfpower"])
    assert code == 2 and out == "" and err.count("\n") == 1
    assert "line spacing 1 Hz" in err
    code, out, err = _run(capsys, ["fit", path, "--band", "250", "350", "--method",
                                   "halfpower", "--allow-unresolved"])
    assert code == 0 and "zeta < " in out and "upper bound" in out and "K_St" not in out
    code, _, _ = _run(capsys, ["fit", path, "--band", "250", "350", "--method", "halfpower",
                               "--allow-unresolved", "--strict"])
    assert code == 1


def test_fit_short_band_default_orders(tmp_path, capsys):
    frf = _noisy(_sdof(300.0, 0.02).frf(FREQ, quantity="accelerance"), 1e-3)
    path = _write(tmp_path, frf)
    code, out, err = _run(capsys, ["fit", path, "--band", "270", "332", "--method", "plscf"])
    assert code == 0, err
    assert "orders 2..30" in out and "1 mode(s)" in out


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        (["--band", "500", "2000"], "--band 500 2000: reaches outside the frequency axis"),
        (["--band", "300", "303"], "--band 300 303: holds 4 line(s)"),
        (["--band", "200", "400", "--method", "plscf", "--orders", "2", "150"],
         "--orders 2 150: order 150 needs more than the 201 lines"),
        (["--band", "200", "400", "--output-channel", "acc9"],
         "--output-channel acc9: "),
        (["--band", "200", "400", "--max-fit-error", "0"], "--max-fit-error: must be"),
    ],
)
def test_fit_bad_input_names_file_option_and_value(tmp_path, capsys, extra, match):
    frf = _sdof(300.0, 0.02).frf(FREQ, quantity="accelerance")
    path = _write(tmp_path, frf)
    code, out, err = _run(capsys, ["fit", path, *extra])
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("modalid: error:"), err
    assert match in lines[0]
    if "--max-fit-error" not in extra:
        assert path in lines[0]


def test_fit_several_outputs_names_the_option(tmp_path, capsys):
    model = ModalModel(np.array([300.0]), np.array([0.02]), np.ones((1, 2, 1)) * 1e3)
    path = _write(tmp_path, model.frf(FREQ, quantity="accelerance"))
    code, _, err = _run(capsys, ["fit", path, "--band", "200", "400"])
    assert code == 2 and "name one with --output-channel" in err and "output=" not in err


def test_fit_refuses_an_frf_of_one_line(tmp_path, capsys):
    frf = _sdof(300.0, 0.02).frf(np.array([300.0]), quantity="accelerance")
    path = _write(tmp_path, frf)
    code, _, err = _run(capsys, ["fit", path, "--band", "200", "400"])
    assert code == 2 and err.count("\n") == 1 and path in err


def test_fit_refuses_coherence_outside_0_1(tmp_path, capsys):
    frf = _sdof(300.0, 0.02).frf(FREQ, quantity="accelerance")
    coherence = np.full((1, FREQ.size), 0.99)
    coherence[0, 300] = 1.5
    path = _write(tmp_path, replace(frf, coherence=coherence, estimator="H1"))
    code, _, err = _run(capsys, ["fit", path, "--band", "200", "400"])
    assert code == 2 and err.count("\n") == 1
    assert "coherence" in err and "1.5" in err and path in err
