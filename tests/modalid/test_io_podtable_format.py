"""Pod table CSV writer: values without float noise, 12 significant digits in the column unit.

Known truth: 760.2 mm converted to metres in binary floating point is 0.7602000000000001 m;
the written mm value must be the 760.2 the engineer measured, not ``760.2000000000001``.
Twelve significant digits keep every digit a measurement holds (at most 5e-12 relative) and drop
the binary noise of a unit conversion (the 16th-17th digit).
"""

import numpy as np
import pytest

from modalid.io.podtable import read_podtable_csv, write_podtable_csv
from modalid.podtable import PodTable

RTOL_WRITTEN = 5e-12  # half a unit in the 12th significant digit of 1.00000000000


def _campaign_like() -> PodTable:
    # the values of the bundled campaign's identification (pod lengths from mm * 1e-3)
    return PodTable(pod_length=[760.2 * 1e-3, 864.55 * 1e-3, 968.9 * 1e-3],
                    k_t=[249683966.89802247, 145992846.5376317, 104985807.90340279],
                    c_t=[1030.0665932212898, 696.7898634494567, 380.98415559273906],
                    f_n=[2546.1073687766743, 2466.065714629402, 2368.0303565495487],
                    zeta=[0.032999034505559084, 0.03697641187523615, 0.026996872662244535],
                    f_n_std=[0.03607656616699235, 0.03404757319872595, 0.021857355675245972],
                    zeta_std=[1.4179458453589423e-05, 1.367088929896782e-05,
                              8.52466690381522e-06],
                    k_t_std=[82159.26130235143, 42231.10059682662, 24893.974839066275],
                    c_t_std=[0.24909341472708085, 0.1381496543667106, 0.07199392578780549],
                    labels=("completely closed", "semi-open", "completely open"))


def test_mm_values_are_written_without_float_noise(tmp_path):
    assert 760.2 * 1e-3 == 0.7602000000000001  # the noise the writer must not pass on
    lines = write_podtable_csv(_campaign_like(), tmp_path / "p.csv").read_text().splitlines()
    rows = [line.split(",") for line in lines if not line.startswith("#")][1:]
    assert [r[1] for r in rows] == ["760.2", "864.55", "968.9"]
    assert rows[0] == ["completely closed", "760.2", "2546.10736878", "0.0329990345056",
                       "249683966.898", "1030.06659322", "0.036076566167",
                       "0.0000141794584536", "82159.2613024", "0.249093414727"]


def test_written_values_read_back_within_twelve_digits_and_rewrite_byte_for_byte(tmp_path):
    table = _campaign_like()
    first = write_podtable_csv(table, tmp_path / "first.csv")
    again = read_podtable_csv(first)
    for name in ("pod_length", "k_t", "c_t", "f_n", "zeta", "f_n_std", "zeta_std", "k_t_std",
                 "c_t_std"):
        np.testing.assert_allclose(getattr(again, name), getattr(table, name),
                                   rtol=RTOL_WRITTEN, atol=0, err_msg=name)
    assert again.pod_length[0] == 0.7602  # the measured length, exactly
    second = write_podtable_csv(again, tmp_path / "second.csv")
    body = [line for line in first.read_text().splitlines() if not line.startswith("#")]
    assert [line for line in second.read_text().splitlines()
            if not line.startswith("#")] == body


@pytest.mark.parametrize(("c_t", "text"), [(2.5e8, "250000000"),
                                           (1.23456789012e-3, "0.00123456789012"),
                                           (1.0000000000004, "1"), (0.0, "0")])
def test_no_exponent_and_no_trailing_zeros(tmp_path, c_t, text):
    table = PodTable(pod_length=[0.8], k_t=[1e8], c_t=[c_t])
    lines = write_podtable_csv(table, tmp_path / "p.csv").read_text().splitlines()
    assert lines[-1].split(",")[-1] == text  # the c_t column
