"""Pod table beyond its tested lengths: the extrapolation law, constant one-row tables, and
tables with repeated or unsorted rows."""

import numpy as np
import pytest

from modalid.errors import ExtrapolationError, PodTableError, PodTableOrderWarning
from modalid.io.podtable import read_podtable_csv
from modalid.podtable import PodTable

# two tests at 812 and 900 mm, K_T falling with length as a screw's compliance grows
L0, L1 = 0.812, 0.900
K0, K1 = 2.0e8, 1.2e8
C0, C1 = 900.0, 500.0
TWO = PodTable(pod_length=[L0, L1], k_t=[K0, K1], c_t=[C0, C1])


def _series_line(length):
    """1 / K_T on the straight line through the two tests (the series-compliance law)."""
    return 1.0 / (1.0 / K0 + (length - L0) * (1.0 / K1 - 1.0 / K0) / (L1 - L0))


def test_inside_the_range_the_two_test_table_is_the_series_model():
    lengths = np.linspace(L0, L1, 7)
    np.testing.assert_allclose(TWO.k_t_at(lengths), _series_line(lengths), rtol=1e-13)
    assert not TWO.outside(lengths).any()


@pytest.mark.parametrize("length", [0.7602, 0.7607493, 0.9684, 0.9689])
def test_extrapolation_continues_the_end_segments_law(length):
    # closed form: 1/K_T and C_T stay on the line through the end rows
    assert TWO.k_t_at(length, extrapolate=True) == pytest.approx(_series_line(length),
                                                                 rel=1e-13)
    c_line = C0 + (length - L0) * (C1 - C0) / (L1 - L0)
    assert TWO.c_t_at(length, extrapolate=True) == pytest.approx(c_line, rel=1e-13)
    assert TWO.outside(length)


def test_extrapolated_linear_law_and_damping_floor():
    linear = PodTable(pod_length=[L0, L1], k_t=[K0, K1], c_t=[C0, 100.0],
                      interpolation="linear")
    length = 0.95
    k_line = K0 + (length - L0) * (K1 - K0) / (L1 - L0)
    assert linear.k_t_at(length, extrapolate=True) == pytest.approx(k_line, rel=1e-13)
    assert linear.c_t_at(1.2, extrapolate=True) == 0.0  # the damping line would be negative


def test_outside_without_extrapolate_names_the_length_in_mm_and_the_option():
    with pytest.raises(ExtrapolationError, match=r"760\.2 mm .*\[812, 900\] mm.*--extrapolate"):
        TWO.k_t_at([0.85, 0.7602])
    with pytest.raises(ExtrapolationError, match="--extrapolate"):
        TWO.c_t_at(0.95)


def test_extrapolated_stiffness_below_zero_is_refused():
    # 1/K_T reaches 0 at L0 - (L1 - L0) / (K0 / K1 - 1) = 0.680 m; beyond it K_T would be < 0
    with pytest.raises(ExtrapolationError, match="stiffness <= 0"):
        TWO.k_t_at(0.60, extrapolate=True)


def test_one_row_table_needs_constant_pods():
    one = PodTable(pod_length=[0.812], k_t=[2e8], c_t=[900.0])
    assert one.k_t_at(0.812) == 2e8  # its own length is tested
    for extrapolate in (False, True):
        with pytest.raises(ExtrapolationError, match="one row.*--constant-pods"):
            one.k_t_at(0.9, extrapolate=extrapolate)
    constant = one.as_constant()
    lengths = np.linspace(0.7602, 0.9689, 9)
    np.testing.assert_array_equal(constant.k_t_at(lengths), np.full(9, 2e8))
    np.testing.assert_array_equal(constant.c_t_at(lengths), np.full(9, 900.0))
    assert constant.outside(lengths).sum() == 9  # assumed there, not tested
    with pytest.raises(PodTableError, match="constant pod table .* needs one row"):
        TWO.as_constant()


def test_repeated_rows_merge_by_inverse_variance_within_three_sigma():
    rows = [
        {"pod_length": 0.9, "k_t": 1.00e8, "c_t": 400.0, "k_t_std": 1e6, "c_t_std": 10.0,
         "label": "a"},
        {"pod_length": 0.8, "k_t": 2.00e8, "c_t": 900.0, "k_t_std": 2e6, "c_t_std": 20.0,
         "label": "c"},
        {"pod_length": 0.9, "k_t": 1.02e8, "c_t": 410.0, "k_t_std": 2e6, "c_t_std": 20.0,
         "label": "b"},
    ]
    table = PodTable.from_rows(rows)
    assert table.pod_length.tolist() == [0.8, 0.9]  # sorted
    # weights 1 / std^2: (4 * 1.00e8 + 1 * 1.02e8) / 5, std 1 / sqrt(1/1e12 + 1/4e12)
    assert table.k_t[1] == pytest.approx(1.004e8, rel=1e-12)
    assert table.k_t_std[1] == pytest.approx(1e6 / np.sqrt(1.25), rel=1e-12)
    assert table.c_t[1] == pytest.approx(402.0, rel=1e-12)
    assert table.labels == ("c", "a+b")
    rows[2] = {**rows[2], "k_t": 1.1e8}  # 10e6 apart, 3 sigma = 6.7e6
    with pytest.raises(PodTableError, match=r"'a', 'b' at pod length 900\.00 mm .* k_t"):
        PodTable.from_rows(rows)


def test_csv_with_unsorted_and_repeated_rows(tmp_path):
    path = tmp_path / "pods.csv"
    path.write_text("label,pod_length [mm],k_t [N/m],c_t [N s/m]\n"
                    "open,900,1.2e8,500\nclosed,812,2.0e8,900\nclosed again,812,2.0e8,900\n")
    with pytest.warns(PodTableOrderWarning, match=r"line 3: pod length 812 mm is below 900 mm"):
        table = read_podtable_csv(path)
    assert table.pod_length.tolist() == [0.812, 0.9]
    assert table.labels == ("closed+closed again", "open")
    path.write_text("label,pod_length [mm],k_t [N/m],c_t [N s/m]\n"
                    "open,900,1.2e8,500\nclosed,812,2.0e8,900\nretest,812,2.1e8,900\n")
    with pytest.raises(PodTableError, match=r"pods\.csv: rows 'closed', 'retest' at pod "
                                            r"length 812\.00 mm give conflicting k_t"), \
            pytest.warns(PodTableOrderWarning):
        read_podtable_csv(path)


def test_the_constructor_refuses_unsorted_lengths_naming_them():
    with pytest.raises(PodTableError, match=r"900\.00, 812\.00 mm; use PodTable\.from_rows"):
        PodTable(pod_length=[0.9, 0.812], k_t=[1e8, 2e8], c_t=[1.0, 1.0])
