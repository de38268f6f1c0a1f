"""Reading and writing records, FRFs and pod tables (UFF 58 via pyuff, CSV, .npy)."""

from modalid.io.atomic import atomic_write, atomic_write_bytes, atomic_write_text
from modalid.io.csv import (
    CsvStream,
    read_csv_frf,
    read_csv_record,
    write_csv_frf,
    write_csv_record,
)
from modalid.io.npy import NpyStream, read_npy_record, write_npy_record
from modalid.io.podtable import read_podtable_csv, write_podtable_csv
from modalid.io.read import read_frf, read_record
from modalid.io.uff import read_uff_frf, read_uff_record, write_uff_frf, write_uff_record
from modalid.io.write import write_frf

__all__ = [
    "CsvStream",
    "NpyStream",
    "atomic_write",
    "atomic_write_bytes",
    "atomic_write_text",
    "read_csv_frf",
    "read_csv_record",
    "read_frf",
    "read_npy_record",
    "read_podtable_csv",
    "read_record",
    "read_uff_frf",
    "read_uff_record",
    "write_csv_frf",
    "write_csv_record",
    "write_frf",
    "write_npy_record",
    "write_podtable_csv",
    "write_uff_frf",
    "write_uff_record",
]
