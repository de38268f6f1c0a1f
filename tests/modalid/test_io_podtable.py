"""Pod table CSV: the bundled Table 1, unit conversion, round trips and bad rows."""

import numpy as np
import pytest
from modalid_datasets import dataset_path

from modalid.errors import InputFileError, OutputPathError, PodTableError, PodTableOrderWarning
from modalid.io.podtable import read_podtable_csv, write_podtable_csv
from modalid.podtable import PodTable

HEADER = "label,pod_length [mm],f_n [Hz],zeta [1],k_t [N/m],c_t [N s/m]\n"


def _write(tmp_path, text, name="pods.csv"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_bundled_table1_equals_the_paper_table():
    table = read_podtable_csv(dataset_path("paper_table1.csv"))
    paper = PodTable.paper_table1()
    for name in ("pod_length", "k_t", "c_t", "f_n", "zeta"):
        np.testing.assert_array_equal(getattr(table, name), getattr(paper, name))  # exact
    assert table.labels == ("closed", "semi-open", "open")
    assert table.provenance["sha256"]
    assert table.provenance["comments"]


def test_units_are_converted_to_si(tmp_path):
    path = _write(tmp_path, "# other units\n\n"
                  "pod_length [m],f_n [kHz],zeta [%],k_t [N/um],c_t [N s/mm],k_t_std [kN/mm]\n"
                  "0.80,2.5,3.3,250,1.031,5\n"
                  "0.90,2.4,2.7,105,0.366,4\n")
    table = read_podtable_csv(path)
    np.testing.assert_array_equal(table.pod_length, [0.80, 0.90])
    np.testing.assert_allclose(table.f_n, [2500.0, 2400.0], rtol=1e-15)
    np.testing.assert_allclose(table.zeta, [0.033, 0.027], rtol=1e-15)
    np.testing.assert_allclose(table.k_t, [2.5e8, 1.05e8], rtol=1e-15)
    np.testing.assert_allclose(table.c_t, [1031.0, 366.0], rtol=1e-15)
    np.testing.assert_allclose(table.k_t_std, [5e6, 4e6], rtol=1e-15)
    assert table.provenance["comments"] == ["other units"]


def test_rows_round_trip_exactly(tmp_path):
    table = PodTable(pod_length=[0.7602, 0.81234567891, 0.9689], k_t=[2.5e8, 1.7e8, 1.05e8],
                     c_t=[1031.0, 800.5, 366.0], f_n=[2546.0, 2500.0, 2368.0],
                     zeta=[0.033, 0.034, 0.027], f_n_std=[5.0, 4.0, 3.0],
                     zeta_std=[1e-3, 2e-3, 1e-3], k_t_std=[1e7, 8e6, 5e6],
                     c_t_std=[20.0, 15.0, 10.0], labels=("a", "b", "c"))
    path = write_podtable_csv(table, tmp_path / "out.csv")
    again = read_podtable_csv(path)
    for name in ("pod_length", "k_t", "c_t", "f_n", "zeta", "f_n_std", "zeta_std", "k_t_std",
                 "c_t_std"):
        np.testing.assert_array_equal(getattr(again, name), getattr(table, name))  # bit exact
    assert again.labels == table.labels


def test_writer_never_overwrites_its_source(tmp_path):
    source = _write(tmp_path, HEADER + "closed,760.2,2546,0.033,2.50e8,1031\n")
    table = read_podtable_csv(source)
    with pytest.raises(OutputPathError, match="refusing to overwrite"):
        write_podtable_csv(table, source)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("pod_length [mm],k_t [N/m]\n760,1e8\n", "missing column"),
        ("pod_length [mm],k_t [N/m],c_t [N s/m],colour\n760,1e8,1,red\n", "unknown column"),
        ("pod_length [mm],k_t [N/m],c_t\n760,1e8,1\n", "needs a unit"),
        ("pod_length [mm],k_t [N],c_t [N s/m]\n760,1e8,1\n", "does not fit column k_t"),
        ("pod_length [kg],k_t [N/m],c_t [N s/m]\n760,1e8,1\n", "line 1"),
        (HEADER + "closed,760.2,2546,0.033,2.50e8\n", "line 2: 5 fields"),
        (HEADER + "closed,760.2,2546,0.033,abc,1031\n", "'abc' in column k_t"),
        (HEADER + "closed,760.2,2546,0.033,,1031\n", "empty value in column k_t"),
        (HEADER + "closed,760.2,2546,0.033,-2e8,1031\n", "line 2: k_t must be > 0"),
        (HEADER + "closed,760.2,2546,0.033,nan,1031\n", "k_t is nan"),
        # repeated rows without standard deviations must agree (a row written twice)
        (HEADER + "a,760.2,2546,0.033,2.5e8,1031\nb,760.2,2546,0.033,2.4e8,1031\n",
         "rows 'a', 'b' at pod length 760.20 mm give conflicting k_t"),
        (HEADER + "closed,-760.2,2546,0.033,2.50e8,1031\n", "line 2: pod_length must be > 0"),
        (HEADER + "closed,nan,2546,0.033,2.50e8,1031\n", "line 2: pod_length is nan"),
        (HEADER + "closed,760.2,0,0.033,2.50e8,1031\n", "line 2: f_n must be > 0"),
        (HEADER + "closed,760.2,2546,-0.033,2.50e8,1031\n", "line 2: zeta must be >= 0"),
        (HEADER + "closed,760.2,2546,0.033,2.50e8,1e99999999999999999999\n",
         "line 2: '1e99999999999999999999' in column c_t is not a number"),
        (HEADER + "closed,760.2,2546,0.033,2.50e8,1e400\n", "line 2: c_t is 1e400"),
        (HEADER + "closed,760.2,2546,0.033,2.50e8,sNaN\n", "line 2: 'sNaN' in column c_t"),
        ("label,pod_length [mm],k_t [N/m],c_t [N s/m],k_t_std [N/m]\n"
         "closed,760.2,2.50e8,1031,-1\n", "line 2: k_t_std must be >= 0"),
        (HEADER, "no data rows"),
        ("# only a comment\n", "no header"),
    ],
)
def test_bad_tables_raise_pod_table_error(tmp_path, text, match):
    path = _write(tmp_path, text)
    with pytest.raises(PodTableError, match=match) as info:
        read_podtable_csv(path)
    assert str(path) in str(info.value)


@pytest.mark.parametrize("data", [HEADER.encode() + b"caf\xe9,760.2,2546,0.033,2.50e8,1031\n",
                                  b"# \xff\n" + HEADER.encode()])
def test_non_utf8_bytes_name_the_line(tmp_path, data):
    path = tmp_path / "pods.csv"
    path.write_bytes(data)
    line = 2 if data.startswith(b"label") else 1
    with pytest.raises(InputFileError, match=rf"pods.csv \(line {line}\): byte 0x.. at column"):
        read_podtable_csv(path)


def test_control_character_and_cut_last_line(tmp_path):
    path = _write(tmp_path, HEADER + "closed,760.2,2546,0.033,2.50e8,10\x0b31\n")
    with pytest.raises(InputFileError, match=r"pods.csv \(line 2\): control character '\\x0b'"):
        read_podtable_csv(path)
    # cut inside the last number: 1031 read as 10 if it were accepted
    path = _write(tmp_path, HEADER + "closed,760.2,2546,0.033,2.50e8,10")
    with pytest.raises(InputFileError, match=r"pods.csv: the last line .* has no line end"):
        read_podtable_csv(path)


def test_crlf_and_bom_are_read(tmp_path):
    text = ("\ufeff# Table 1\r\n" + HEADER.replace("\n", "\r\n")
            + "closed,760.2,2546,0.033,2.50e8,1031\r\n")
    path = tmp_path / "pods.csv"
    path.write_bytes(text.encode("utf-8"))
    table = read_podtable_csv(path)
    assert table.labels == ("closed",)
    assert table.k_t.tolist() == [2.5e8]


def test_a_folder_is_not_a_table(tmp_path):
    with pytest.raises(InputFileError, match="not a file"):
        read_podtable_csv(tmp_path)


def test_missing_file(tmp_path):
    with pytest.raises(InputFileError, match="no such file"):
        read_podtable_csv(tmp_path / "none.csv")


def test_rows_out_of_order_are_sorted_with_a_warning_naming_both_lines(tmp_path):
    # a unit slip (86.455 for 864.55 mm) must not silently reorder the table
    path = _write(tmp_path, HEADER + "a,760.2,2546,0.033,2.5e8,1031\n"
                  "b,86.455,2466,0.037,1.46e8,726\n")
    with pytest.warns(PodTableOrderWarning, match=r"line 3: pod length 86.455 mm is below "
                      r"760.2 mm of line 2: rows sorted"):
        table = read_podtable_csv(path)
    assert table.labels == ("b", "a")
    assert table.pod_length.tolist() == [0.086455, 0.7602]


def test_a_row_written_twice_is_merged_into_one(tmp_path):
    path = _write(tmp_path, HEADER + "a,760.2,2546,0.033,2.5e8,1031\n"
                  "b,760.2,2546,0.033,2.5e8,1031\nc,968.9,2368,0.027,1.05e8,381\n")
    table = read_podtable_csv(path)
    assert table.n_rows == 2
    assert table.k_t.tolist() == [2.5e8, 1.05e8]
