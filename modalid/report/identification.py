"""The identification report of a pod test campaign: one self-contained HTML file.

Per test: record summary and data-quality flags, the record, FRF magnitude / phase with
coherence and the fit overlaid, the stabilization chart of MDOF fits, the mode with its
uncertainties and K_Dyn, K_St, C. For the campaign: the pod table with K_T(L), C_T(L) and the
interpolation curve, failures, and provenance. Values in tables carry ``data-key`` attributes
equal to their JSON path in ``campaign.json`` (``tests.<id>.<key>``, ``pod_table.<label>.<key>``).
Each section links the data files written beside the report that hold what it shows
(``campaign.json``, ``pod_table.csv`` / ``.json``, ``frf_<id>.uff``, ``modes_<id>.json``).
The page states its date in the provenance block; the data files carry none.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Collection, Sequence
from pathlib import Path
from typing import Any

from modalid.campaign import CampaignResult, TestResult, run_campaign
from modalid.io.results import MODE_UNITS, campaign_to_dict, package_versions
from modalid.report.figures import FIGURE_DPI, campaign_figures
from modalid.report.html import HtmlReport, report_date
from modalid.report.render import RenderedFigure

__all__ = ["build_identification_report", "identify_campaign", "write_campaign_outputs",
           "write_identification_report"]

_MODE_COLUMNS = ("f_n", "zeta", "k_dyn", "k_static", "c_equiv", "k_modal", "fit_error")
_MODE_HEADERS = {"f_n": "f_n", "zeta": "ζ", "k_dyn": "K_Dyn (eq. 2)",
                 "k_static": "K_St = K_T (eq. 3)", "c_equiv": "C_T = 2ζK/ω_n",
                 "k_modal": "ω_n²/|A| (check)", "fit_error": "fit error"}


# display units: stiffnesses of 1e7-1e9 N/m read best in MN/m (249.684 ± 0.082 MN/m)
_SHOWN_UNITS = {"N/m": ("MN/m", 1e-6)}


def _shown(units: dict[str, str]) -> tuple[dict[str, str], dict[str, float]]:
    """(units, scale) of the displayed columns: SI units replaced per :data:`_SHOWN_UNITS`."""
    shown = {c: _SHOWN_UNITS.get(u, (u, 1.0)) for c, u in units.items()}
    return ({c: u for c, (u, _) in shown.items()},
            {c: f for c, (_, f) in shown.items() if f != 1.0})


def _flags(test: TestResult) -> list[tuple[str, str]]:
    flags: list[tuple[str, str]] = []
    if test.error is not None:
        flags.append(("error", f"test failed: {test.error}"))
    if test.quality is not None:
        for channel in test.quality.channels:
            for flag in channel.flags:
                flags.append(("warning", f"channel '{channel.name}': {flag}"))
    if test.frf is not None and test.frf.coherence is not None and test.mode is not None:
        band = (test.frf.freq >= test.mode.band[0]) & (test.frf.freq <= test.mode.band[1])
        low = float(test.frf.coherence[0, band].min()) if band.any() else 1.0
        level = "warning" if low < 0.9 else "ok"
        flags.append((level, f"minimum coherence in the fit band {low:.3f}"))
    if test.mode is not None and test.mode.quality == "poor":
        flags.append(("warning", f"fit error {test.mode.fit_error:.2g} of the {test.mode.method} "
                      f"fit is above {test.mode.settings.get('max_fit_error', 0.2):g}: "
                      "quality poor (the model does not describe the band)"))
    if test.survey is not None and test.survey.quality == "poor":
        flags.append(("warning", f"survey synthesis error {test.survey.synthesis_error:.2g}: "
                      "quality poor (a mode missed?)"))
    if not flags:
        flags.append(("ok", "no data-quality flags"))
    return flags


def _present(files: Collection[str], *names: str) -> list[str]:
    return [name for name in names if name in files]


def _test_section(report: HtmlReport, test: TestResult, entry: dict[str, Any],
                  files: Collection[str], figures: dict[str, RenderedFigure]) -> None:
    spec = test.spec
    report.section(f"Test {spec.id}: {spec.settings.get('label', spec.id)}",
                   id=f"test-{spec.id}")
    report.flags(_flags(test), caption="Data quality and status")
    report.data_files(_present(files, f"frf_{spec.id}.uff", f"modes_{spec.id}.json"))
    summary: dict[str, Any] = {"record file": entry["record"], "sha256": entry["sha256"],
                               "pod length": entry["pod_length"]}
    if test.record is not None:
        summary.update({"sampling rate": test.record.fs, "duration": test.record.duration,
                        "channels": ", ".join(f"{c.name} ({c.quantity.value}, {c.unit})"
                                              for c in test.record.channels)})
    if test.frf is not None:
        summary.update({"estimator": test.frf.estimator, "averages": test.frf.n_averages,
                        "line spacing": test.frf.df, "window": spec.settings.get("window")})
    report.key_values(
        summary,
        units={"pod length": "mm", "sampling rate": "Hz", "duration": "s", "line spacing": "Hz"},
        scale={"pod length": 1e3},
        keys={"pod length": f"tests.{spec.id}.pod_length"},
        caption=f"Record and FRF settings of test {spec.id}",
    )
    if test.record is not None:
        report.figure(figures[f"time-{spec.id}"], dpi=FIGURE_DPI,
                      format=figures[f"time-{spec.id}"].format,
                      caption=f"Test {spec.id}: first 50 ms of the record")
    if test.frf is not None:
        report.figure(
            figures[f"frf-{spec.id}"], dpi=FIGURE_DPI,
            caption=f"Test {spec.id}: FRF magnitude, phase and coherence, fit in "
                    f"{spec.band[0]:g}-{spec.band[1]:g} Hz overlaid",
        )
    if test.fit is not None and test.fit.chart is not None:
        report.figure(figures[f"chart-{spec.id}"], dpi=FIGURE_DPI,
                      caption=f"Test {spec.id}: stabilization chart")
    if test.mode is not None and "modes" in entry:
        units, scale = _shown({c: MODE_UNITS.get(c, "1") for c in _MODE_COLUMNS
                               if c in entry["modes"][0]})
        report.table(
            entry["modes"],
            columns=[c for c in _MODE_COLUMNS if c in entry["modes"][0]],
            headers=_MODE_HEADERS,
            units=units, scale=scale,
            uncertainty={c: f"{c}_std" for c in _MODE_COLUMNS
                         if f"{c}_std" in entry["modes"][0]},
            row_keys=[f"tests.{spec.id}"],
            caption=f"Test {spec.id}: mode of the pod ({test.mode.method} fit) with standard "
                    "deviations, dynamic and static stiffness, equivalent damping",
        )
    if test.survey is not None and test.survey.chart is not None and "survey" in entry:
        band = test.survey.band
        report.section(f"Modes of test {spec.id} in {band[0]:g}-{band[1]:g} Hz", level=3,
                       id=f"survey-{spec.id}")
        report.paragraph(
            "Every mode of the survey band by poly-reference LSCF with automatic selection of "
            "the stable poles (no frequencies given), for context: further pod modes and how "
            "far they are from the axial mode. K_T comes from the fit above."
        )
        rejected = test.survey.rejected
        report.figure(figures[f"survey-{spec.id}"], dpi=FIGURE_DPI,
                      caption=f"Test {spec.id}: stabilization chart over {band[0]:g}-"
                              f"{band[1]:g} Hz (selected poles marked, stable columns not "
                              "selected dotted)")
        if rejected:
            report.flags([("info", f"stable column at {pole.f_n:.6g} Hz not selected: "
                           f"{pole.reason}") for pole in rejected])
        report.table(
            entry["survey"]["modes"],
            columns=["f_n", "zeta"],
            headers={"zeta": "ζ"},
            units={"f_n": "Hz", "zeta": "1"},
            uncertainty={"f_n": "f_n_std", "zeta": "zeta_std"},
            row_keys=[f"tests.{spec.id}.survey.{i}"
                      for i in range(len(entry["survey"]["modes"]))],
            caption=f"Test {spec.id}: modes found in the survey band",
        )
    if test.survey_error is not None:
        report.flags([("warning", f"survey fit failed: {test.survey_error}")])


def build_identification_report(result: CampaignResult, *, command: str | None = None,
                                nav: Sequence[tuple[str, str]] = (),
                                files: Collection[str] = ()) -> HtmlReport:
    """Assemble the report of a campaign (no I/O).

    Parameters
    ----------
    result : CampaignResult
    command : str, optional
        The command line shown in the provenance (default: this process's).
    nav : sequence of (path, text)
        Links to the other pages of a run (:class:`~modalid.report.html.HtmlReport`).
    files : collection of str
        Names of the data files written beside the report; the sections showing their
        content link them.
    """
    figures = campaign_figures(result, dpi=FIGURE_DPI)  # rendered while the tables are built
    payload = campaign_to_dict(result)
    report = HtmlReport(f"Pod identification: {result.manifest.name}",
                        subtitle=result.manifest.description or None, nav=nav)
    report.section("Summary", id="summary")
    report.data_files(_present(files, "campaign.json"))
    n_ok = sum(test.ok for test in result.tests)
    report.paragraph(
        f"{n_ok} of {len(result.tests)} tests identified. Each test: Welch FRF of the "
        "response over the force, a fit of the pod's axial mode in its band, K_Dyn = |F/X| at "
        "ω_n from the receptance (eq. 2), K_St = K_Dyn / 2ζ (eq. 3) taken as the pod's K_T, "
        "and C_T = 2 ζ K_T / ω_n."
    )
    failures = [("error", f"test {t.spec.id}: {t.error}") for t in result.failed]
    if result.pod_table_error:
        failures.append(("error", f"pod table: {result.pod_table_error}"))
    report.flags(failures or [("ok", "every test succeeded")], caption="Campaign status")
    report.section("Pod table K_T(L), C_T(L)", id="pod-table")
    report.data_files(_present(files, "pod_table.csv", "pod_table.json"))
    if result.pod_table is not None:
        rows = payload["pod_table"]["rows"]
        report.table(
            rows,
            columns=["label", "pod_length", "f_n", "zeta", "k_t", "c_t"],
            headers={"pod_length": "pod length L", "zeta": "ζ", "k_t": "K_T", "c_t": "C_T"},
            units={"pod_length": "mm", "f_n": "Hz", "zeta": "1", "k_t": "MN/m",
                   "c_t": "N s/m"},
            scale={"pod_length": 1e3, "k_t": 1e-6},
            uncertainty={"f_n": "f_n_std", "zeta": "zeta_std", "k_t": "k_t_std",
                         "c_t": "c_t_std"},
            row_keys=[f"pod_table.{i}" for i in range(len(rows))],
            caption="Pod table (± one standard deviation); the platform model reads K_T and "
                    f"C_T at each pod's length ({result.pod_table.interpolation} interpolation)",
        )
        report.figure(figures["pods"], dpi=FIGURE_DPI,
                      caption="K_T(L) and C_T(L): tests and interpolation curve")
    else:
        report.paragraph(f"No pod table: {result.pod_table_error}")
    for test, entry in zip(result.tests, payload["tests"], strict=True):
        _test_section(report, test, entry, files, figures)
    files = [(entry["record"], entry["sha256"]) for entry in payload["tests"]]
    report.provenance({
        "date": report_date(),
        "command": command or " ".join(Path(sys.argv[0]).name.split() + sys.argv[1:]),
        "files": files,
        "settings": {t.spec.id: dict(t.spec.settings) for t in result.tests},
        "versions": package_versions(),
    })
    return report


def write_identification_report(result: CampaignResult, path: str | Path, *,
                                nav: Sequence[tuple[str, str]] = (),
                                files: Collection[str] = ()) -> Path:
    """Write the campaign's identification report as one self-contained HTML file.

    ``nav`` and ``files`` as for :func:`build_identification_report`.
    """
    inputs = (*tuple(t.spec.record for t in result.tests), result.manifest.path)
    return build_identification_report(result, nav=nav, files=files).write(path, inputs=inputs)


def write_campaign_outputs(result: CampaignResult, folder: str | Path, *,
                           report: bool = True, nav: Sequence[tuple[str, str]] = ()
                           ) -> list[Path]:
    """Write the campaign's JSON / CSV / UFF outputs and (optionally) its HTML report into an
    existing ``folder``; returns the files written.

    The report links every data file written here; ``nav`` links other pages of a run.
    """
    from modalid.io.results import write_campaign

    folder = Path(folder)
    written = write_campaign(result, folder)
    if report:
        written.append(write_identification_report(
            result, folder / "identification_report.html", nav=nav,
            files={path.name for path in written}))
    return written


def identify_campaign(manifest_path: str | Path, output: str | Path, *, report: bool = True,
                      log: Callable[[str], None] | None = None) -> tuple[CampaignResult, Path]:
    """Run the campaign of a manifest and write its outputs into ``output``, swapped in whole.

    Parameters
    ----------
    manifest_path : str or Path
        Campaign manifest (TOML, :func:`modalid.manifest.read_manifest`).
    output : str or Path
        Output folder: built aside and swapped in whole when the run completes
        (:func:`modalid.io.atomic.atomic_directory`); never one of the campaign's inputs.
    report : bool
        Also write the HTML identification report (:func:`write_campaign_outputs`).
    log : callable, optional
        Called with one line of progress per test (and one for the campaign); None: silent.

    Returns
    -------
    (CampaignResult, Path)
        The campaign result (failed tests included) and the output folder.

    Raises
    ------
    ModalidError
        If the manifest cannot be read or ``output`` would overwrite an input.
    """
    from modalid.io.atomic import atomic_directory, check_output_folder
    from modalid.manifest import read_manifest

    say = log if log is not None else (lambda line: None)
    output = Path(output)
    manifest = read_manifest(manifest_path)
    inputs = [t.record for t in manifest.tests] + [manifest.path]
    check_output_folder(output, inputs)
    say(f"identify: campaign '{manifest.name}', {len(manifest.tests)} tests")

    def progress(test_id: str, done: int, total: int) -> None:
        say(f"  [{done}/{total}] {test_id}")

    result = run_campaign(manifest, progress=progress)
    with atomic_directory(output, inputs=inputs) as folder:
        write_campaign_outputs(result, folder, report=report)
    return result, output
