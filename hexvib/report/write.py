"""Build the platform report's HTML and write it with its data files (see :mod:`hexvib.report`)."""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from hexvib.report.figures import (
    FIGURE_DPI,
    distinct_cuts,
    most_affected_configuration,
    platform_figures,
    sketched_configurations,
)
from hexvib.report.tables import (
    MODE_LABELS,
    TABLES,
    UFF_NAME,
    Table,
    platform_tables,
)
from hexvib.report.text import (
    largest_deviation,
    pct,
    rpm_range,
    safe_text,
    settings_text,
    span,
    table3_text,
    table4_text,
    table5_text,
    table6_text,
)
from hexvib.study import PlatformStudy
from modalid.errors import OutputPathError
from modalid.io.atomic import atomic_write_text
from modalid.io.uff import write_uff_frf
from modalid.report.html import HtmlReport, report_date
from modalid.report.render import RenderedFigure
from modalid.units import PER_MICRO, PER_MM

REPORT_NAME = "platform_report.html"
_DPI = FIGURE_DPI
_FILE_TEXT = {
    "pods": "pod table used", "natural_frequencies": "f_n and zeta by mode label per "
    "configuration", "modes": "all modes per configuration (f_n, zeta, label, shape)",
    "frequency_map_height": "f_n over height x mass", "frequency_map_payload":
    "f_n over mass at fixed heights", "frequency_map_xy": "f_n over the x-y stroke",
    "harmonic_peaks": "Table 4 analogue per configuration", "harmonic_response":
    "Section 4 response amplitudes", "resonances": "resonance speeds k f = f_r",
    "resonance_ranges": "Table 5 analogue", "vibration_ranges": "Table 6 analogue",
    "safe_map": "safe share per configuration and cut", "safe_bands": "safe spindle-speed "
    "bands", "chatter": "chatter limits", "comparison": "paper Tables 3-6 against ours",
    UFF_NAME.removesuffix(".uff"): "Section 4 receptance FRFs (6 DOFs x 6 loads), UFF 58",
    "coverage": "pod-table coverage of every pose: tested, extrapolated or not computed",
}


def _data(report: HtmlReport, written: Sequence[str], *names: str) -> None:
    """Link the written data files of the tables (or files) ``names``, CSV before JSON."""
    report.data_files([file for name in names for file in (f"{name}.csv", f"{name}.json", name)
                       if file in written])


def _columns(table: Table, names: Sequence[str]) -> list[str]:
    return [n for n in names if n in table.units]


def _show(report: HtmlReport, table: Table, columns: Sequence[str], *,
          rows: Sequence[Mapping[str, Any]] | None = None,
          overrides: Mapping[str, Mapping[str, Any]] | None = None, caption: str,
          id: str | None = None) -> None:
    """Show ``columns`` of ``table`` as its column specifications say (``overrides``: a few
    :class:`~hexvib.report.tables.Column` fields replaced per column)."""
    chosen = list(table.rows if rows is None else rows)
    headers: dict[str, str] = {}
    units: dict[str, str] = {}
    formats: dict[str, Any] = {}
    scale: dict[str, float] = {}
    for name in columns:
        spec = replace(table.column[name], **(overrides or {}).get(name, {}))
        for target, value in ((headers, spec.header), (units, spec.display_unit),
                              (formats, spec.format), (scale, spec.scale)):
            if value is not None:
                target[name] = value
    report.table(chosen, columns=list(columns), headers=headers, units=units,
                 formats=formats, scale=scale, row_keys=[r["key"] for r in chosen],
                 key_prefix=table.name, caption=caption, id=id)


def _comparison_section(report: HtmlReport, table: Table, number: int, *, unit: str | None,
                        percent: bool, caption: str) -> None:
    rows = [r for r in table.rows if r["table"] == number]
    columns = ["case", "quantity", "statistic", "basis", "paper", "paper_fem", "ours",
               "deviation" if percent else "ratio"]
    if all(r["paper_fem"] is None for r in rows):
        columns.remove("paper_fem")
    if number == 3:
        columns.remove("statistic")
    if len({r["case"] for r in rows}) == 1:
        columns.remove("case")
    # the paper's tables differ in unit and precision: the values' display is per table
    number_format = {3: ".1f", 5: ".4g"}.get(number, ".3e")
    overrides: dict[str, dict[str, Any]] = {
        c: {"display_unit": unit, "format": number_format} for c in ("paper", "paper_fem", "ours")}
    overrides["quantity"] = {"header": "paper row" if number == 3 else "DOF"}
    _show(report, table, columns, rows=rows, overrides=overrides, caption=caption,
          id=f"table{number}-comparison")


def _summary_section(report: HtmlReport, study: PlatformStudy,
                     tables: Mapping[str, Table]) -> None:
    """The summary: what the report holds and its key results."""
    milling = study.milling
    harmonic = study.harmonic
    t3 = {(r.case, r.quantity): r for r in study.comparison_of(3)}
    section4 = None if harmonic is None else next(
        (c for c in study.configurations if np.allclose(c.pose.position, harmonic.case.position)
         and np.isclose(c.mass, harmonic.case.mass)), None)
    report.section("Summary", id="summary")
    report.paragraph(
        "The moving platform is a rigid body on six pods, each a spring-damper with K_T(L) and "
        "C_T(L) from the pod table at its own length (paper Sections 1, 3, 4). This report "
        "gives its natural frequencies and mode shapes over the workspace and payload, the "
        "harmonic response of the paper's Section 4, the vibration under the paper's milling "
        "cuts with a safe-operation map (Sections 5–7), chatter limits, and a comparison with "
        "the paper's Tables 3–6. Every table is also written as CSV and JSON beside this file.")
    flags = [("warning", note) for note in study.coverage_notes()]
    if study.modes:
        lowest = min(range(len(study.modes)), key=lambda i: float(study.modes[i].f_n[0]))
        low_cfg = study.configurations[lowest]
        flags.append(("info", f"Lowest natural frequency {float(study.modes[lowest].f_n[0]):.1f}"
                      f" Hz ({study.modes[lowest].labels[0]}) at configuration {low_cfg.number}, "
                      f"{low_cfg.label}."))
    if harmonic is not None and section4 is not None and (
            f"configuration {section4.number}", "along x") in t3:
        lateral = harmonic.resonance_of("u_x")
        row = t3[(f"configuration {section4.number}", "along x")]
        flags.append(("ok" if abs(lateral / row.paper - 1) < 0.02 else "warning",
                      f"Section 4 case: lateral resonance at {lateral:.2f} Hz (paper Table 3 "
                      f"{row.paper:g} Hz analytical, {row.paper_fem:g} Hz FEM)."))
    lateral_dev = largest_deviation(study.comparison_of(3), ("along x", "along y"))
    flags.append(("ok" if abs(lateral_dev) <= 0.02 else "warning",
                  f"Paper Table 3, lateral modes: largest deviation {pct(lateral_dev)} "
                  "(inertia-free check, 2 % expected with the paper's pods)."))
    safe_rows = tables["safe_map"].rows if milling is not None else ()
    if milling is not None and safe_rows:
        share = [r["safe_fraction_forced"] for r in safe_rows]
        flags.append(("info", f"Forced vibration within {milling.safe_map.limit * PER_MICRO:g} µm "
                      f"over {span([s * 100 for s in share], '.0f')} % of "
                      f"{rpm_range(study)}, depending on configuration and cut."))
    critical = None if milling is None else milling.critical_depth
    if milling is not None and critical is not None:
        shallowest = min(c.axial_depth for c in milling.conditions)
        if float(critical.max()) < shallowest:
            flags.append(("warning", "Chatter: the absolute stable depth at the tool point "
                          f"({span(list(critical.ravel() * PER_MM), '.3g')} mm) is below every "
                          f"cut's depth (from {shallowest * PER_MM:g} mm): stable only in the "
                          "lobe pockets."))
    report.flags(flags, caption="Key results")


def _modes_sections(report: HtmlReport, study: PlatformStudy, tables: Mapping[str, Table],
                    written: Sequence[str],
                    figures: Mapping[str, RenderedFigure]) -> None:
    """Pod table, natural frequencies, Table 3, frequency maps and mode shapes."""
    natural = tables["natural_frequencies"]
    comparison = tables["comparison"]
    report.section("Pod table", id="pods")
    _data(report, written, "pods")
    report.paragraph("Equivalent pod stiffness K_T and damping C_T at the tested pod lengths; "
                     f"between them the table interpolates ({study.pods.interpolation}).")
    _show(report, tables["pods"], _columns(tables["pods"], [
        "label", "pod_length", "f_n", "zeta", "k_t", "c_t"]), caption="Pod table")
    report.figure(figures["pods"], "K_T(L) and C_T(L) with the interpolation "
                  "used for every pod length", dpi=_DPI)

    report.section("Natural frequencies", id="modes")
    _data(report, written, "natural_frequencies", "modes")
    report.paragraph("Undamped natural frequencies of the six rigid-body modes at Table 2's "
                     "configurations, labelled by the DOF holding most of the mode's kinetic "
                     "energy (x, y, z translation; tilt about x, y; torsion about z), with the "
                     "modal damping ratio from the pods' C_T.")
    labels = [f"f_{label}" for label in MODE_LABELS]
    _show(report, natural, ["configuration", "description", *labels, "zeta_x", "zeta_z"],
          caption="Natural frequencies by mode")
    report.section("Comparison with paper Table 3", id="table3", level=3)
    _data(report, written, "comparison")
    report.paragraph(table3_text(study))
    _comparison_section(report, comparison, 3, unit="Hz", percent=True,
                        caption="Paper Table 3 (natural frequencies) against ours")
    report.section("All modes", id="all-modes", level=3)
    modes = tables["modes"]
    _show(report, modes, ["configuration", "mode", "label", "f_n", "zeta",
                          "zeta_state_space", "energy_share"],
          caption="Every mode; mode shapes in modes.csv / modes.json")

    report.section("Frequency maps over pose and payload", id="maps")
    _data(report, written, "frequency_map_height", "frequency_map_payload", "frequency_map_xy")
    report.paragraph("Natural frequencies over the height stroke (centre X = Y = 0) for the "
                     "two payloads, with the paper's Table 3 (analytical) as squares at its "
                     "three heights (its values in row order; which row is which mode: "
                     "Table 3 comparison above).")
    report.figure(figures["height"], "Natural frequency against platform height",
                  dpi=_DPI)
    report.figure(figures["payload"], "Natural frequency against moving mass at three "
                  "heights: translations fall as 1/√m, rotations with the payload's inertia",
                  dpi=_DPI)
    report.paragraph("Lowest natural frequency over the x-y stroke at three heights. Blank "
                     "cells are poses the hexapod cannot reach (a pod beyond its length "
                     "range): the full ±130 mm stroke exists only in the middle of the height "
                     "range.")
    report.figure(figures["xy"], "Lowest natural frequency over the x-y stroke",
                  dpi=_DPI)

    sketch = sketched_configurations(study)
    if sketch:
        report.section("Mode shapes", id="mode-shapes")
        _data(report, written, "modes")
        report.paragraph("The platform drawn on its six pods (grey: at rest; red: displaced along "
                         "the mode, scaled to be visible), for the stiffest and the softest "
                         "configuration.")
        for index in sketch:
            report.figure(figures[f"mode-{index}"], format=figures[f"mode-{index}"].format,
                          caption="Mode shapes of configuration "
                          f"{study.configurations[index].number} "
                          f"({study.configurations[index].label})", dpi=_DPI)


def _harmonic_section(report: HtmlReport, study: PlatformStudy, tables: Mapping[str, Table],
                      written: Sequence[str],
                      figures: Mapping[str, RenderedFigure]) -> None:
    """The Section 4 harmonic response and Table 4."""
    harmonic = study.harmonic
    assert harmonic is not None  # called only when the study has it
    comparison = tables["comparison"]
    lateral = harmonic.resonance_of("u_x")
    case = harmonic.case
    report.section("Harmonic response (paper Section 4)", id="harmonic")
    _data(report, written, "harmonic_peaks", "harmonic_response", UFF_NAME)
    report.paragraph(
        f"F = {list(case.force)} N and M = {list(case.moment)} N m at the {{P}} origin, pose "
        f"Z = {case.position[2] * PER_MM:g} mm, {case.mass:g} kg, "
        f"{case.f_min:g}–{case.f_max:g} Hz on a {case.f_step:g} Hz grid plus "
        f"{case.resonance_points} points across every mode's half-power band. The lateral "
        f"resonance is at {lateral:.2f} Hz. The FRFs "
        f"(6 DOFs × 6 load components) are in {UFF_NAME} (UFF 58).")
    report.figure(figures["harmonic"], "Amplitude of the platform DOFs, Section 4 case",
                  dpi=_DPI)
    peaks = tables["harmonic_peaks"]
    _show(report, peaks, ["configuration", "height", "mass", "grid_peak_u_x", "peak_u_x",
                          "peak_frequency_u_x", "grid_peak_u_z", "peak_u_z",
                          "peak_frequency_u_z"],
          caption="Largest amplitude under the Section 4 load at every configuration")
    report.section("Comparison with paper Table 4", id="table4", level=3)
    _data(report, written, "comparison")
    report.paragraph(table4_text(study))
    _comparison_section(report, comparison, 4, unit=None, percent=False,
                        caption="Paper Table 4 (read in m and rad) against ours, 1 Hz grid")


def _milling_sections(report: HtmlReport, study: PlatformStudy, tables: Mapping[str, Table],
                      written: Sequence[str],
                      figures: Mapping[str, RenderedFigure]) -> None:
    """Milling vibration, Tables 5 and 6, the safe-operation map and chatter."""
    milling = study.milling
    assert milling is not None  # called only when the study has it
    comparison = tables["comparison"]
    safe_rows = tables["safe_map"].rows
    sketch = sketched_configurations(study)
    report.section("Milling: vibration ranges", id="milling")
    _data(report, written, "vibration_ranges", "resonances", "resonance_ranges")
    cut = milling.conditions[0]
    report.paragraph(
        "Steady-state platform vibration under the paper's cuts (Ti6Al4V, "
        f"{cut.n_teeth}-flute {cut.diameter * PER_MM:g} mm end mill; roughing a = 4 mm, "
        "f_z = 0.15 mm; finishing a = 1 mm, f_z = 0.10 mm; a_e = 20 mm), summed over the "
        "harmonics of the "
        f"tooth-passing frequency, over {milling.sweep.spindle_speed_rpm.size} spindle speeds "
        f"in {rpm_range(study)} including every resonance speed. Amplitude is half the "
        "peak-to-peak range over a tooth period.")
    report.figure(figures["ranges"], "Translation amplitude against spindle speed: band "
                  "from the least to the most affected configuration, with the amplitude "
                  "limit", dpi=_DPI)
    worst = most_affected_configuration(study)
    report.figure(figures["sweep"], "All six DOFs against spindle speed for the "
                  f"most affected configuration ({study.configurations[worst].label})",
                  dpi=_DPI)
    report.section("Comparison with paper Table 5", id="table5", level=3)
    _data(report, written, "resonance_ranges", "comparison")
    report.paragraph(table5_text(study))
    _comparison_section(report, comparison, 5, unit="Hz", percent=False,
                        caption="Paper Table 5 (resonance frequencies) against ours")
    report.section("Comparison with paper Table 6", id="table6", level=3)
    _data(report, written, "vibration_ranges", "comparison")
    report.paragraph(table6_text(study))
    _comparison_section(report, comparison, 6, unit=None, percent=False,
                        caption="Paper Table 6 (vibration ranges, m and rad) against ours")

    report.section("Safe-operation map", id="safe-map")
    _data(report, written, "safe_map", "safe_bands")
    report.paragraph(safe_text(study, safe_rows))
    report.figure(figures["safe"], "Spindle speeds at which every translation amplitude "
                  "stays within the limit (forced vibration), per configuration", dpi=_DPI)
    safe_table = tables["safe_map"]
    distinct = {milling.operations[o] for o in distinct_cuts(study)}
    shown_rows = [r for r in safe_table.rows if r["operation"] in distinct]
    _show(report, safe_table, ["configuration", "operation", "safe_fraction_forced",
                               "safe_fraction", "n_bands_forced", "safe_above"],
          rows=shown_rows,
          caption="Share of the spindle-speed range that is safe (every cut and the bands: "
          "safe_map.csv, safe_bands.csv)")

    if milling.lobes is not None:
        report.section("Chatter stability", id="chatter")
        _data(report, written, "chatter")
        report.paragraph("Regenerative chatter at the tool point from the platform's "
                         "tool-point receptance (zero-order method of Altintas and Budak, "
                         "rigid tool), for the stiffest and the softest configuration; "
                         "dashed: the cuts' axial depths.")
        for index in sketch:
            report.figure(figures[f"lobes-{index}"], "Stability limit against spindle "
                          f"speed, configuration {study.configurations[index].number}",
                          dpi=_DPI)
        chatter = tables["chatter"]
        _show(report, chatter, ["configuration", "operation", "axial_depth", "critical_depth",
                                "stable_fraction"],
              rows=[r for r in chatter.rows if r["operation"] in distinct],
              caption="Chatter limits at the tool point")


def _build(study: PlatformStudy, tables: Mapping[str, Table],
           files: Sequence[tuple[str, str, str]], provenance: Mapping[str, Any],
           figures: Mapping[str, RenderedFigure], nav: Sequence[tuple[str, str]] = ()
           ) -> HtmlReport:
    milling = study.milling
    report = HtmlReport("Hexapod table: platform vibration report",
                        subtitle=f"{len(study.configurations)} configurations, "
                        f"{0 if milling is None else len(milling.operations)} cuts, pod table "
                        "with "
                        f"{study.pods.n_rows} tested lengths "
                        f"({study.pods.pod_length.min() * PER_MM:.1f}–"
                        f"{study.pods.pod_length.max() * PER_MM:.1f} mm)", nav=nav)
    written = [name for name, _, _ in files]
    _summary_section(report, study, tables)
    _modes_sections(report, study, tables, written, figures)
    if study.harmonic is not None:
        _harmonic_section(report, study, tables, written, figures)
    if study.milling is not None:
        _milling_sections(report, study, tables, written, figures)

    report.section("Machine-readable outputs", id="outputs")
    report.paragraph("Beside this file: every table as CSV (header 'name [unit]') and JSON "
                     "(with a 'units' object), and the Section 4 FRFs as UFF 58. The data "
                     "files carry no date, so re-running on the same pod table gives "
                     "byte-identical files; this page states its date in the provenance "
                     "below.")
    report.table([{"file": name, "content": text, "sha256": digest}
                  for name, text, digest in files], columns=["file", "content", "sha256"],
                 headers={"sha256": "SHA-256 (first 16 digits)"},
                 kinds={"file": "link", "sha256": "digest"},
                 caption="Data files", id="output-files")
    extra: dict[str, Any] = {"study settings": settings_text(study)}
    if study.pods.provenance:
        extra["pod table origin"] = dict(study.pods.provenance)
    report.provenance({**provenance, **extra})
    return report


def _sha256(text: str | bytes) -> str:
    data = text.encode("utf-8") if isinstance(text, str) else text
    return hashlib.sha256(data).hexdigest()


def _folder(out_dir: str | Path) -> Path:
    folder = Path(out_dir)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputPathError(f"{folder}: cannot create the output folder ({err})") from err
    return folder


def _write_data(study: PlatformStudy, folder: Path, tables: Mapping[str, Table],
                inputs: Sequence[str | Path]) -> dict[str, str]:
    digests = {}
    for name in TABLES:
        if name not in tables:
            continue
        table = tables[name]
        for suffix, text in (("json", table.to_json()), ("csv", table.to_csv())):
            atomic_write_text(folder / f"{name}.{suffix}", text, inputs=inputs)
            digests[f"{name}.{suffix}"] = _sha256(text)
    if study.harmonic is not None:
        uff = write_uff_frf(study.harmonic.frf, folder / UFF_NAME, inputs=inputs)
        digests[UFF_NAME] = _sha256(uff.read_bytes())
    return digests


def write_platform_data(study: PlatformStudy, out_dir: str | Path, *,
                        inputs: Sequence[str | Path] = ()) -> dict[str, str]:
    """Write the data files of the report (every table as CSV and JSON, and the UFF FRFs).

    Parameters
    ----------
    study : PlatformStudy
    out_dir : path
        Folder to write into (created if missing); each file is written atomically.
    inputs : sequence of path
        Files that must never be overwritten.

    Returns
    -------
    dict
        File name -> SHA-256 of its content, in the order written.

    Raises
    ------
    OutputPathError
        A file cannot be written or would overwrite one of ``inputs``.
    """
    folder = _folder(out_dir)
    return _write_data(study, folder, platform_tables(study), inputs)


def _input_files(provenance: Mapping[str, Any]) -> list[Path]:
    return [Path(str(f["path"] if isinstance(f, Mapping) else f[0]))
            for f in provenance.get("files", ())]


def write_platform_report(study: PlatformStudy, out_dir: str | Path, *,
                          provenance: Mapping[str, Any],
                          nav: Sequence[tuple[str, str]] = ()) -> Path:
    """Write the platform report and its data files into ``out_dir``.

    Parameters
    ----------
    study : PlatformStudy
        From :func:`hexvib.study.run_platform_study`.
    out_dir : path
        Folder to write into (created if missing); files of the same names are replaced,
        each atomically; the HTML is written last.
    provenance : mapping
        Shown in the report's provenance block (:meth:`HtmlReport.provenance`: ``date``,
        ``command``, ``files``, ``settings``, ``versions`` ...); the study settings are
        added, and the current date (:func:`~modalid.report.html.report_date`) unless a
        ``date`` is given. Nothing of it enters the data files. The ``files`` are never
        overwritten.
    nav : sequence of (path, text)
        Links to the other pages of a run, shown above the title
        (:class:`~modalid.report.html.HtmlReport`).

    Returns
    -------
    pathlib.Path
        The HTML report, ``out_dir / "platform_report.html"``.

    Raises
    ------
    OutputPathError
        A file cannot be written, or would overwrite an input listed in
        ``provenance["files"]``.
    """
    folder = _folder(out_dir)
    inputs = _input_files(provenance)
    figures = platform_figures(study, dpi=_DPI)  # rendered while the data files are written
    tables = platform_tables(study)
    digests = _write_data(study, folder, tables, inputs)
    files = [(name, _FILE_TEXT[name.rsplit(".", 1)[0]], digest)
             for name, digest in digests.items()]
    report = _build(study, tables, files, {"date": report_date(), **provenance}, figures,
                    nav)
    return report.write(folder / REPORT_NAME, inputs=inputs)
