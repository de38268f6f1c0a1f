"""Unit labels as vendors write them, and UFF increments snapped to what their digits mean."""

import numpy as np
import pytest

from modalid.errors import UnitError
from modalid.io.uff.frf import snap_increment
from modalid.units import STANDARD_GRAVITY, Quantity, parse_frf_unit, parse_unit

A, F, D, V, M = (Quantity.ACCELERATION, Quantity.FORCE, Quantity.DISPLACEMENT,
                 Quantity.VELOCITY, Quantity.MOMENT)


@pytest.mark.parametrize(("label", "quantity", "factor"), [
    ("m/s²", A, 1.0), ("m/s2", A, 1.0), ("m·s⁻²", A, 1.0), ("m s^-2", A, 1.0),
    ("mm/s**2", A, 1e-3), ("µm", D, 1e-6), ("in/s", V, 0.0254), ("N·m", M, 1.0),
    ("kN", F, 1e3), ("m/s³*s", A, 1.0),
])
def test_channel_units(label, quantity, factor):
    assert parse_unit(label) == (quantity, pytest.approx(factor))


@pytest.mark.parametrize(("label", "output", "load", "factor"), [
    ("(1/N)*(m/s²)", A, F, 1.0), ("(1/N)*(m/s2)", A, F, 1.0), ("(m/s²)/N", A, F, 1.0),
    ("m/s^2/N", A, F, 1.0), ("g/N", A, F, STANDARD_GRAVITY), ("m/N", D, F, 1.0),
    ("(m/s²)(N)", A, F, 1.0), ("mm/N", D, F, 1e-3), ("m/(N s^2)", A, F, 1.0),
    ("g/lbf", A, F, STANDARD_GRAVITY / 4.4482216152605), ("rad/N m", Quantity.ANGLE, M, 1.0),
])
def test_frf_units(label, output, load, factor):
    assert parse_frf_unit(label) == (output, load, pytest.approx(factor))


@pytest.mark.parametrize(("label", "match"), [
    ("furlong/N", "'furlong' is not a unit"), ("(m/s²", "ends too early"),
    ("m/s^x", "'x' is not an integer power"), ("N/m", "not a motion over"),
    ("(N)(m)", "not motion over force"), ("", "empty unit label"),
])
def test_unreadable_frf_units_name_the_label(label, match):
    with pytest.raises(UnitError, match=match):
        parse_frf_unit(label)


def test_a_unit_of_no_modal_quantity_is_named():
    with pytest.raises(UnitError, match="unknown unit 'm/N': it measures N\\^-1 m"):
        parse_unit("m/N")


@pytest.mark.parametrize(("stored", "meant"), [
    (0.0195312, 1 / 51.2), (0.976562, 1 / 1.024), (1.01562, 65 / 64),
    (3.05176e-05, 2.0**-15), (1.5, 1.5), (2.0, 2.0), (7.77777, 7.77777),
])
def test_snap_increment(stored, meant):
    snapped = snap_increment(stored)
    assert snapped == meant
    assert abs(snapped - stored) <= 0.5e-5 * stored  # within the stored digits


def test_pyuff_frf_reaches_its_nominal_end(tmp_path):
    pyuff = pytest.importorskip("pyuff")
    from modalid.io.uff import read_uff_frf

    n = 51201
    data = np.ones(n, dtype=complex)
    dataset = pyuff.prepare_58(
        func_type=4, rsp_node=1, rsp_dir=3, ref_node=1, ref_dir=3, data=data,
        x=np.arange(n) / 51.2, abscissa_min=0.0, abscissa_inc=1 / 51.2, abscissa_spacing=1,
        ordinate_spec_data_type=12, orddenom_spec_data_type=13,
        ordinate_axis_units_lab="(1/N)*(m/s2)", id1="vendor FRF")
    path = tmp_path / "vendor.uff"
    pyuff.UFF(str(path)).write_sets([dataset], mode="overwrite")
    frf = read_uff_frf(path)
    assert frf.freq[-1] == pytest.approx(1000.0, abs=1e-9)
    assert frf.quantity.value == "accelerance"
