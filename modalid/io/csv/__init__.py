"""CSV records and FRFs in a documented layout, read and written with pandas.

pandas is imported by the functions that read or write a CSV file, not with this package:
importing it takes 0.15 s, which every command on UFF files would otherwise pay.

Record layout
-------------
A header block of leading ``#`` lines, one column row, one data row per sample::

    # fs: 16384 Hz
    # pod_length: 0.7602 m
    # channel force: quantity=force; sensitivity=2.25 mV/N; node=1; direction=+Z
    # channel acc1: sensitivity=100 mV/g
    # test: closed pod, run 3
    time [s],force [N],acc1 [g],acc2 [mm/s^2]
    0.0,0.113,-0.0021,0.52
    6.103515625e-05,0.127,-0.0018,0.49

* ``# fs:`` sampling rate (``16384``, ``16384 Hz``, ``16.384 kHz``); ``# pod_length:`` pod
  extension length with a length unit (a bare number is metres); ``# channel <name>:``
  ``key=value`` pairs separated by ``;`` (``quantity``, ``unit``, ``sensitivity``, ``node``,
  ``direction``); any other ``# key: value`` goes to ``Record.metadata`` as text; other ``#``
  lines are comments.
* Columns: an optional ``time [s]`` (``time`` or ``t``; ``s`` or ``ms``) and one column per
  channel ``<name> [<unit>]``; the unit may instead (or as well, if equal) be given by
  ``unit=`` in the header. Units are converted to SI with :func:`modalid.units.parse_unit`.
* Rate: the ``fs`` header, the time column, or both (they must agree). The time column must
  increase and be uniform to 5 % of a sampling interval; a rate taken from it is rounded to
  the nearest integer [Hz] when within 10 ppm of it.
* Sensitivity ``<value> V/<unit>`` or ``mV/<unit>``: applied to a column in V / mV (which
  then becomes the physical quantity), recorded but not applied for a physical column.
* Sidecar: ``<name>.json`` or ``<name>.toml`` beside the CSV (``run.csv.json``) may hold
  ``fs``, ``pod_length``, ``channels`` (a table per channel name) and ``metadata``; a key
  given both there and in the header block is an error.
* Sidecar schema (``modalid.io._schema``): ``fs`` and ``pod_length`` a number > 0 or text
  with a unit; ``channels`` a table of tables with ``quantity`` (one of the
  :class:`~modalid.units.Quantity` values), ``unit``, ``sensitivity`` (text), ``node`` (an
  integer >= 0), ``direction`` (``+X`` ... ``-RZ``); ``metadata`` a table of text, numbers
  or booleans. A wrong type (``metadata = 5``, ``channels = true``), a value out of range
  (``"fs": 0``) or an unknown key (listed with the known ones) is an InputFileError naming
  the sidecar and the key (``key 'channels.acc.node'``).
* Text: UTF-8 (a byte-order mark is allowed), LF or CRLF line ends. A byte that is not
  UTF-8 or a control character in the header or column row is an error naming the line and
  column (no Latin-1 guess: a wrong guess would change channel names and units silently);
  save the file as UTF-8. The last line must end with a line end: a file cut inside its
  last line (whose last number would read shortened) is refused as truncated.
* Errors name the file and the channel / line: missing or duplicated channel, empty field,
  NaN / inf (count and first line), non-numeric value, ragged row, unequal column lengths,
  non-monotonic or non-uniform time, unknown unit, no rate, a header value out of range
  (``# fs: 0``, ``# pod_length: -1 m``, ``node=-3``, ``direction=up``), a value that
  overflows in SI units (``1e308`` in a ``[g]`` column).

Written records are SI, carry ``fs`` and a time column, and use shortest round-trip numbers,
so they read back bit for bit. :class:`CsvStream` reads a record far larger than memory in
blocks (a first pass counts the lines and hashes the file; each block is validated as it is
read).

FRF layout
----------
::

    # quantity: accelerance
    # estimator: H1
    # n_averages: 31
    # window_decay_rate: 0.0 1/s
    # pod_length: 0.7602 m
    # output acc1: quantity=acceleration; node=3; direction=+Z
    # input force: quantity=force; node=1; direction=+Z
    freq [Hz],acc1/force re [m/s^2/N],acc1/force im [m/s^2/N],coherence acc1 [1]

Per output / input pair ``<out>/<in> re`` + ``im`` or ``<out>/<in> mag`` + ``phase [deg]``
(or ``[rad]``) in output unit / input unit; optional ``coherence <out> [1]`` for every output.
The ``# output`` / ``# input`` lines may be left out when the column names give the channels.
An FRF has at least two lines, frequencies >= 0 and increasing, coherence in [0, 1];
``# quantity`` is one of receptance / mobility / accelerance (and must fit the units),
``# estimator`` one of H1, H2, Hv, model, file, ``# n_averages`` an integer >= 1,
``# window_decay_rate`` a number >= 0 [1/s]; each is checked naming its line.
The full description with examples is ``docs/csv_layout.md``.
"""

from modalid.io.csv.frf import read_csv_frf, write_csv_frf
from modalid.io.csv.records import read_csv_record, write_csv_record
from modalid.io.csv.stream import CsvStream

__all__ = ["CsvStream", "read_csv_frf", "read_csv_record", "write_csv_frf", "write_csv_record"]
