"""The platform report: one self-contained HTML file plus CSV / JSON tables and UFF 58 FRFs.

:func:`write_platform_report` writes a :class:`~hexvib.study.PlatformStudy` into a folder:

``platform_report.html``
    Natural frequencies against pose and payload, mode-shape sketches, the Section 4 harmonic
    response, the milling vibration ranges, the safe-operation map, stability lobes and the
    comparison with the paper's Tables 3-6, each with what agrees and what cannot be
    reproduced (docs/hexvib_table3.md, docs/milling.md). Figures are embedded PNGs; nothing
    is loaded from anywhere. The date lives only in the provenance block.
``<table>.json`` / ``<table>.csv``
    Every table (:data:`TABLES`): JSON ``{"title", "units", "rows"}`` with the unit of every
    row key in ``units``; CSV with ``name [unit]`` headers under a ``#`` title line. Floats
    are rounded to 12 significant digits and written as Python / JSON ``repr`` (no
    exponent games, no locale), NaN and inf as ``null`` / empty, so identical studies give
    byte-identical files. Each row has a ``key``; the HTML cells showing a value carry
    ``data-key="<table>.<key>.<column>"`` and ``data-value`` equal to the JSON text.
``harmonic_frf.uff``
    UFF 58 receptance FRFs of the Section 4 pose (6 DOFs x 6 load components in ``{P}``),
    :func:`modalid.io.uff.write_uff_frf`.

Every file is written atomically (temporary file, then rename); the HTML is written last.
:func:`write_platform_data` writes the data files alone (same bytes). Each section of the
page links the data files that hold what it shows; in a run of the main job a ``nav`` bar
links the run's index and identification report, and :mod:`hexvib.report.index` writes the
index (results at a glance, links to every page and data file).
"""

from hexvib.report.tables import TABLES, UFF_NAME, platform_tables
from hexvib.report.write import REPORT_NAME, write_platform_data, write_platform_report

__all__ = ["REPORT_NAME", "TABLES", "UFF_NAME", "platform_tables", "write_platform_data",
           "write_platform_report"]
