"""UFF (universal file) dataset 58 records and FRFs, through pyuff behind our own adapter.

pyuff 2.5.8 parses the file; this package turns its set dictionaries into
:class:`~modalid.records.Record` / :class:`~modalid.frf.FRF` objects in SI units, names file
and set in every error, and writes our objects back so that pyuff and sdypy-EMA read them.
Set indices in messages and in ``Source.datasets`` are 0-based, as ``pyuff.UFF.read_sets``.

Reading
-------
* **Channels.** Each dataset 58 time response (function type 1, or type 0 over a time
  abscissa) is one channel; all of them in the file form one record and must share the
  sampling interval, start time and length.
* **Nothing skipped without a word.** Datasets 58, 151 and 164 are read; a set of any other
  dataset number (2411 geometry, or a garbled ``58`` line read as ``59``), a dataset-58
  function the reader does not take (an FRF in a record file, a time response in an FRF
  file) and a coherence set that does not fit the FRFs are listed in ``source.skipped`` as
  (set index, reason), and by ``modalid info``. ``strict=True`` (``modalid info --strict``)
  refuses such a file, naming the first skipped set. A dataset number <= 0 is a garbled
  file.
* **Channel name.** ID line 1, when every time set has a distinct one that is not ``NONE``;
  otherwise ``<node><direction>`` from record 6 (``"3+Z"``, ``"7"`` for a scalar DOF), with
  ``_set<i>`` appended where that is still not unique. ``Channel.node`` / ``direction`` come
  from record 6 either way.
* **Quantity and unit.** The ordinate units label (record 9 field 6) takes precedence, as the
  UFF specification says, and is converted with :func:`modalid.units.parse_unit`; without a
  label, the ordinate specific data type (8 displacement, 11 velocity, 12 acceleration,
  9 / 13 force; rotational for directions 4-6) gives the quantity and a dataset 164 in the
  file the unit factors (value / length_factor**l / force_factor**f, exponents of UFF
  Addendum A). A label that contradicts the data type is a UnitError.
* **Sensitivity.** Dataset 58 has no sensitivity field. A channel stored in volts is
  converted with ``sensitivities={"acc1": "100 mV/g"}`` (or a ``sensitivity=`` token, see
  below); a sensitivity given for a channel already in physical units is recorded in
  ``Channel.sensitivity`` but not applied.
* **Metadata tokens.** ``key=value`` tokens separated by ``;`` in ID lines 2-5 of a set, or in
  the description of a dataset 151, carry what UFF has no field for: ``pod_length=0.7602 m``
  (any length unit), ``fs=16384.0 Hz`` (the exact rate), ``sensitivity=0.0102 V/m/s^2``;
  for FRFs also ``response=`` / ``reference=`` (channel names), ``estimator=``,
  ``n_averages=``, ``window_decay_rate=`` [1/s], ``f0=`` / ``df=`` [Hz] (the exact frequency
  axis). Values found in several places must agree; ``fs``, ``df`` and ``pod_length`` must
  be > 0 and finite, ``n_averages`` an integer >= 1, ``window_decay_rate`` >= 0.
* **Checks.** A dataset 58 that pyuff returns without its values (record 7 data type code
  changed), a non-positive abscissa increment, a complex time response, values that
  overflow in SI units, an FRF of fewer than two lines and coherence outside [0, 1] are
  :class:`~modalid.errors.InputFileError` / :class:`~modalid.errors.ChannelError` naming the
  file and the set.
* **Sampling rate.** Record 7 stores ``dt`` with six significant digits (``E13.5``), so a
  16384 Hz record reads back as 16383.988 Hz. The rate is the ``fs=`` token when present (it
  must agree with ``dt``), else the nearest integer rate if it reproduces the stored ``dt`` at
  six digits, float32 or float64 precision, else ``1 / dt``
  (:func:`modalid.io._common.snap_rate`).
* **Vendor files.** When pyuff fails, or a set holds a different number of values than its
  header announces, the file is normalised in a temporary copy (CRLF -> LF in files without
  binary sets; a closing ``-1`` glued to the next set's opening split onto two lines;
  ``-1`` delimiters not written in the I6 column moved there) and read again; the input is
  never modified. A 58b whose closing ``-1`` is on its own line, or which has CRLF line
  ends, is read by pyuff 2.5.8 directly.

Writing
-------
:func:`write_uff_record` and :func:`write_uff_frf` write a dataset 164 (SI units) and one
dataset 58 per channel / per output-input pair (then one coherence set per output), ASCII
(``E20.11``: 12 significant digits, relative error <= 5e-12) or binary 58b (float64, exact).
The abscissa increment in record 7 keeps six digits; the ``fs`` / ``df`` tokens keep it
exactly. ID line 1 holds the channel name (records) or a description (FRFs), ID line 3 is
``NONE`` (no date), so identical input gives a byte-identical file. Files are appended set
by set to a new temporary file and renamed (pyuff's ``mode="overwrite"`` truncates the first
binary set's header). FRF sets come before coherence sets, with the ordinate specific data
type of the FRF form, so sdypy-EMA's ``Model.read_uff`` finds the FRFs and their form.
"""

from modalid.io.uff.frf import read_uff_frf
from modalid.io.uff.records import read_uff_record
from modalid.io.uff.write import write_uff_frf, write_uff_record

__all__ = ["read_uff_frf", "read_uff_record", "write_uff_frf", "write_uff_record"]
