"""Core data objects: units, channels, records, FRF forms and the pod table."""

import numpy as np
import pytest

from modalid import (
    FRF,
    Channel,
    ChannelError,
    ExtrapolationError,
    FRFQuantity,
    ModalModel,
    PodTable,
    PodTableError,
    Quantity,
    Record,
    UnitError,
)
from modalid.units import STANDARD_GRAVITY, parse_unit


def test_parse_unit_converts_to_si():
    assert parse_unit("g") == (Quantity.ACCELERATION, STANDARD_GRAVITY)
    assert parse_unit("mm/s^2") == (Quantity.ACCELERATION, 1e-3)
    assert parse_unit("kN") == (Quantity.FORCE, 1e3)
    assert parse_unit("nm") == (Quantity.DISPLACEMENT, 1e-9)  # nanometre, not newton metre
    assert parse_unit("N m")[0] is Quantity.MOMENT


def test_parse_unit_rejects_unknown_and_wrong_quantity():
    with pytest.raises(UnitError, match="furlong"):
        parse_unit("furlong")
    with pytest.raises(UnitError, match="expected force"):
        parse_unit("g", expected=Quantity.FORCE)


def test_channel_requires_si_unit():
    assert Channel("acc", Quantity.ACCELERATION).unit == "m/s^2"
    with pytest.raises(ChannelError, match="acc"):
        Channel("acc", Quantity.ACCELERATION, unit="g")


def test_record_is_read_only_and_names_are_unique():
    samples = np.zeros((2, 10))
    samples[0] = np.arange(10)
    channels = (Channel("f", "force"), Channel("a", "acceleration"))
    record = Record(samples, fs=100.0, channels=channels)
    samples[0, 0] = 99.0  # the record holds its own copy
    assert record.signal("f")[0] == 0.0
    assert record.duration == pytest.approx(0.1)
    with pytest.raises(ValueError, match="read-only"):
        record.samples[0, 0] = 1.0
    with pytest.raises(ChannelError, match="'f'"):
        Record(samples, fs=100.0, channels=(Channel("f", "force"), Channel("f", "force")))
    with pytest.raises(ChannelError, match="nope"):
        record.index("nope")
    blocks = list(record.blocks(4))
    assert [b.shape[1] for b in blocks] == [4, 4, 2]
    np.testing.assert_array_equal(np.concatenate(blocks, axis=1), record.samples)


def _sdof(freq, quantity=FRFQuantity.RECEPTANCE):
    return ModalModel.from_stiffness([100.0], [0.02], [1e6]).frf(freq, quantity=quantity)


def test_frf_sdof_phase_convention():
    # exp(+j w t): receptance phase 0 below, -90 deg at, -180 deg above resonance.
    frf = _sdof(np.array([1.0, 100.0, 10_000.0]))
    phase = np.degrees(np.angle(frf.values[0, 0]))
    np.testing.assert_allclose(phase, [0.0, -90.0, -180.0], atol=0.5)
    k_dyn = np.abs(frf.dynamic_stiffness()[0, 0, 1])
    assert k_dyn == pytest.approx(2 * 0.02 * 1e6, rel=1e-12)  # |F/X| at w_n = 2 zeta k


def test_frf_copies_whatever_it_is_given():
    """An FRF owns read-only copies of its values: not even a read-only array given to it
    can change them, since its owner may set it writeable again (nor a read-only view of a
    writeable array, nor a plain one)."""
    freq = np.array([1.0, 2.0, 3.0])
    channels = {"outputs": (Channel("x", Quantity.DISPLACEMENT),),
                "inputs": (Channel("f", Quantity.FORCE),)}
    owner = np.ones((1, 1, 3), dtype=complex)
    owner.setflags(write=False)
    frf = FRF(freq, owner, FRFQuantity.RECEPTANCE, **channels)
    owner.setflags(write=True)
    owner[0, 0, 0] = 5.0
    assert frf.values[0, 0, 0] == 1.0
    assert not frf.values.flags.writeable and not frf.freq.flags.writeable
    writable = np.ones((1, 3), dtype=complex)
    view = writable.reshape(1, 1, 3)
    view.setflags(write=False)  # read-only view, writable base
    frf = FRF(freq, view, FRFQuantity.RECEPTANCE, **channels)
    writable[0, 0] = 5.0
    assert frf.values[0, 0, 0] == 1.0
    plain = np.ones((1, 1, 3), dtype=complex)
    frf = FRF(freq, plain, FRFQuantity.RECEPTANCE, **channels)
    plain[0, 0, 0] = 5.0
    assert frf.values[0, 0, 0] == 1.0


def test_frf_form_conversion_round_trip_and_dc_line():
    freq = np.linspace(0.0, 500.0, 501)
    receptance = _sdof(freq)
    accelerance = receptance.to("accelerance")
    assert accelerance.outputs[0].quantity is Quantity.ACCELERATION
    np.testing.assert_allclose(
        accelerance.values[0, 0], -((2 * np.pi * freq) ** 2) * receptance.values[0, 0]
    )
    back = accelerance.to(FRFQuantity.RECEPTANCE)
    # dividing by (j w)^2 is undefined at 0 Hz: that line is left out, the rest round-trips
    assert back.freq[0] == 1.0
    np.testing.assert_allclose(back.values, receptance.values[:, :, 1:], rtol=1e-12)
    mobility = receptance.to("mobility")
    np.testing.assert_allclose(mobility.values[0, 0], 2j * np.pi * freq * receptance.values[0, 0])


def test_frf_select_band_and_validation():
    model = ModalModel(f_n=[50.0, 80.0], zeta=[0.01, 0.02], modal_constants=np.ones((2, 2, 1)))
    frf = model.frf(np.linspace(1, 100, 100), output_names=("a", "b"))
    assert frf.select(output="b").values.shape == (1, 1, 100)
    assert frf.band(10, 20).freq.tolist() == list(np.arange(10.0, 21.0))
    with pytest.raises(ChannelError, match="zz"):
        frf.select(output="zz")
    with pytest.raises(ValueError, match="NaN"):
        FRF(np.arange(3.0), np.array([1, np.nan, 1]), "receptance",
            (Channel("x", "displacement"),), (Channel("f", "force"),))
    with pytest.raises(ChannelError, match="does not fit"):
        FRF(np.arange(3.0), np.ones(3), "accelerance",
            (Channel("x", "displacement"),), (Channel("f", "force"),))


def test_podtable_paper_table1_and_interpolation():
    table = PodTable.paper_table1()
    np.testing.assert_allclose(table.k_t_at(table.pod_length), [2.5e8, 1.46e8, 1.05e8])
    # series compliance: 1/K linear in L between tested lengths
    mid = 0.5 * (0.7602 + 0.86455)
    assert 1 / table.k_t_at(mid) == pytest.approx(0.5 * (1 / 2.5e8 + 1 / 1.46e8), rel=1e-12)
    linear = PodTable.paper_table1(interpolation="linear")
    assert linear.k_t_at(mid) == pytest.approx(0.5 * (2.5e8 + 1.46e8), rel=1e-12)
    assert table.c_t_at(mid) == pytest.approx(0.5 * (1031 + 726), rel=1e-12)
    with pytest.raises(ExtrapolationError, match="970 mm .*--extrapolate"):
        table.k_t_at(0.97)
    assert table.k_t_at(0.97, extrapolate=True) < 1.05e8
    vector = table.k_t_at(np.full((2, 3), 0.8))
    assert vector.shape == (2, 3)


def test_podtable_rows_merge_and_conflict():
    rows = [
        {"pod_length": 0.9, "k_t": 1e8, "c_t": 400.0},
        {"pod_length": 0.8, "k_t": 2e8, "c_t": 900.0},
        {"pod_length": 0.9, "k_t": 1e8, "c_t": 400.0},
    ]
    table = PodTable.from_rows(rows)
    assert table.pod_length.tolist() == [0.8, 0.9]
    rows.append({"pod_length": 0.9, "k_t": 1.2e8, "c_t": 400.0})
    with pytest.raises(PodTableError, match="900.00 mm give conflicting k_t"):
        PodTable.from_rows(rows)
    with pytest.raises(PodTableError, match="k_t must be > 0"):
        PodTable(pod_length=[0.8], k_t=[-1.0], c_t=[0.0])
