"""Roving hammer: one accelerometer, N hammer points; reciprocity gives the transposed matrix.

Known truth: a beam-like model with mode shapes phi_r at 4 points; the accelerometer sits at
point 1 and the hammer visits points 1..4, so column j of the measured FRF is the exact
H_1j = sum_r phi_r(1) phi_r(j) / (...). Each hammer point is a record of its own.
"""

import numpy as np
import pytest

from modalid.cli import main
from modalid.errors import ChannelError
from modalid.estimate import estimate_roving_frf
from modalid.frf import FRF, FRFQuantity, combine_inputs
from modalid.io.npy import write_npy_record
from modalid.io.read import read_frf
from modalid.records import Channel, Record
from modalid.synth import ModalModel, impact_record
from modalid.units import Quantity

SHAPES = np.array([[1.0, 0.8, 0.3, -0.2], [1.0, -0.4, -0.9, 0.6]])  # (modes, points)
F_N, ZETA = np.array([200.0, 520.0]), np.array([0.02, 0.015])


def _point_record(point):
    constants = (SHAPES[:, 0] * SHAPES[:, point])[:, None, None] * 40.0  # [1/kg]
    model = ModalModel(f_n=F_N, zeta=ZETA, modal_constants=constants)
    record = impact_record(model, fs=4096.0, n_impacts=2, rng=point + 1, segment_samples=4096,
                           pretrigger=0.02)
    channels = (Channel("force", Quantity.FORCE, node=point + 1, direction="+Z"),
                Channel("acc", Quantity.ACCELERATION, node=1, direction="+Z"))
    return Record(samples=record.samples, fs=record.fs, channels=channels), model


def _exact(freq):
    omega = 2 * np.pi * freq
    wn = 2 * np.pi * F_N[:, None]
    modal = 40.0 / (wn**2 - omega**2 + 2j * ZETA[:, None] * wn * omega)  # (modes, freq)
    h = np.einsum("r,rj,rk->jk", SHAPES[:, 0], SHAPES, modal) * (1j * omega) ** 2
    return h  # (points, freq): H_1j


def test_roving_columns_equal_the_exact_frf_and_reciprocity_transposes():
    records = [_point_record(j)[0] for j in range(4)]
    frf, impacts = estimate_roving_frf(records)
    assert frf.values.shape == (1, 4, frf.freq.size)
    assert frf.input_names == ("1+Z", "2+Z", "3+Z", "4+Z")
    assert [len(i.hits) for i in impacts] == [2, 2, 2, 2]
    band = (frf.freq > 0) & (frf.freq <= 466.0)  # the pulse's -20 dB band (test_impact)
    exact = _exact(frf.freq)
    scale = np.abs(exact).max()
    assert np.abs(frf.values[0] - exact)[:, band].max() < 1e-5 * scale
    transposed = frf.reciprocal()
    assert transposed.values.shape == (4, 1, frf.freq.size)
    np.testing.assert_array_equal(transposed.values[:, 0], frf.values[0])
    assert transposed.output_dofs == ((1, "+Z"), (2, "+Z"), (3, "+Z"), (4, "+Z"))
    assert transposed.input_dofs == ((1, "+Z"),)
    assert transposed.outputs[0].quantity is Quantity.ACCELERATION
    assert transposed.inputs[0].quantity is Quantity.FORCE
    assert transposed.source.settings["reciprocity"] is True
    np.testing.assert_array_equal(transposed.reciprocal().values, frf.values)


def test_reciprocal_of_a_matrix_is_its_transpose(rng):
    freq = np.linspace(1.0, 10.0, 5)
    values = rng.standard_normal((2, 3, 5)) + 1j * rng.standard_normal((2, 3, 5))
    frf = FRF(freq=freq, values=values, quantity=FRFQuantity.RECEPTANCE,
              outputs=tuple(Channel(f"x{i}", Quantity.DISPLACEMENT, node=i + 1, direction="+X")
                            for i in range(2)),
              inputs=tuple(Channel(f"f{j}", Quantity.FORCE, node=j + 10, direction="-Y")
                           for j in range(3)))
    back = frf.reciprocal()
    np.testing.assert_array_equal(back.values, np.transpose(values, (1, 0, 2)))
    assert back.output_names == ("10-Y", "11-Y", "12-Y") and back.input_names == ("1+X", "2+X")
    assert back.outputs[0].quantity is Quantity.DISPLACEMENT


def test_two_inputs_at_one_dof_cannot_be_transposed():
    freq = np.linspace(1.0, 10.0, 3)
    frf = FRF(freq=freq, values=np.ones((1, 2, 3)), quantity=FRFQuantity.RECEPTANCE,
              outputs=(Channel("x", Quantity.DISPLACEMENT),),
              inputs=(Channel("a", Quantity.FORCE, node=2, direction="+Z"),
                      Channel("b", Quantity.FORCE, node=2, direction="+Z")))
    with pytest.raises(ChannelError, match="two outputs at the DOF '2\\+Z'"):
        frf.reciprocal()
    with pytest.raises(ChannelError, match="two inputs"):
        combine_inputs([frf.select(input="a"), frf.select(input="a")])


def test_a_hammer_point_without_node_is_refused():
    record, _ = _point_record(0)
    bare = Record(samples=record.samples, fs=record.fs,
                  channels=(Channel("force", Quantity.FORCE), record.channels[1]))
    with pytest.raises(ChannelError, match="has no node"):
        estimate_roving_frf([bare])


def test_cli_roving_hammer_with_reciprocity(tmp_path, capsys):
    paths = [str(write_npy_record(_point_record(j)[0], tmp_path / f"p{j + 1}.npy"))
             for j in range(4)]
    out = tmp_path / "shapes.uff"
    assert main(["frf", *paths, "-o", str(out), "--reciprocity"]) == 0
    text = capsys.readouterr().out
    assert "roving hammer: 4 hammer points (1+Z, 2+Z, 3+Z, 4+Z)" in text
    assert "reciprocity: 4 output(s) (1+Z, 2+Z, 3+Z, 4+Z) x 1 input(s) (1+Z)" in text
    frf = read_frf(out)
    assert frf.values.shape[:2] == (4, 1)
    assert [(ch.node, ch.direction) for ch in frf.outputs] == [(j, "+Z") for j in (1, 2, 3, 4)]
    band = (frf.freq > 0) & (frf.freq <= 466.0)
    exact = _exact(frf.freq)
    assert np.abs(frf.values[:, 0] - exact)[:, band].max() < 1e-5 * np.abs(exact).max()
