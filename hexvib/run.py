"""The main job: from raw pod-test records to a platform vibration report in one command.

``hexvib run [MANIFEST] [--output DIR]``: identify every pod test of the campaign (modalid),
build the pod table, run the platform study (Table 2 modal analysis, workspace maps, the
Section 4 harmonic case, the milling study with its safe-operation map) on that table and
write everything under ``reports/<campaign>/``:

``index.html``                     summary page linking the two reports
``identification/``                identification report, campaign / pod-table JSON + CSV, FRFs
``platform/``                      platform report, its tables as CSV / JSON, modelled FRFs

The folder is built in a temporary sibling and swapped in whole, so an earlier report is
never left half-written. A campaign with failing tests still yields a report of what
succeeded (failures shown) and the job exits non-zero.
"""

from __future__ import annotations

import datetime as dt
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from modalid_datasets import dataset_path

from hexvib.report import write_platform_report
from hexvib.study import PlatformStudy, StudySettings, run_platform_study
from modalid.campaign import CampaignResult, run_campaign
from modalid.io.atomic import atomic_directory
from modalid.io.results import package_versions
from modalid.manifest import read_manifest
from modalid.report.figures import campaign_figures
from modalid.report.html import HtmlReport
from modalid.report.identification import write_campaign_outputs, write_identification_report

__all__ = ["MainJobResult", "bundled_manifest", "run_main_job"]

Log = Callable[[str], None]
StageProgress = Callable[[str, int, int], None]


def bundled_manifest() -> Path:
    """The bundled pod test campaign's manifest."""
    return dataset_path("pod_campaign") / "manifest.toml"


@dataclass(frozen=True, slots=True)
class MainJobResult:
    """What the main job produced.

    Parameters
    ----------
    folder : Path
        The report folder, ``<output>/<campaign>``.
    campaign : CampaignResult
        The identification of every pod test.
    study : PlatformStudy or None
        The platform study (None when no pod table could be built).
    seconds : float
        Wall time of the job [s].
    """

    folder: Path
    campaign: CampaignResult
    study: PlatformStudy | None
    seconds: float

    @property
    def ok(self) -> bool:
        """Whether every test was identified and the platform study ran."""
        return self.campaign.ok and self.study is not None


def _index(result: CampaignResult, study: PlatformStudy | None, seconds: float) -> HtmlReport:
    report = HtmlReport(f"Hexapod table vibration study: {result.manifest.name}",
                        subtitle=result.manifest.description or None)
    report.section("Reports", id="reports")
    links = [("identification/identification_report.html",
              "Identification: pod tests, FRFs, fits, K_T(L) and C_T(L)")]
    if study is not None:
        links.append(("platform/platform_report.html",
                      "Platform: natural frequencies, mode shapes, harmonic response, milling "
                      "vibration, safe-operation map, comparison with the paper"))
    report.links(links)
    report.paragraph("Beside each report: its tables as CSV and JSON (with units) and the FRFs "
                     "as UFF 58.")
    flags = [("error", f"test {t.spec.id}: {t.error}") for t in result.failed]
    if study is None:
        flags.append(("error", f"no platform study: {result.pod_table_error}"))
    report.flags(flags or [("ok", "every stage succeeded")], caption="Status")
    report.section("Pod table used by the platform model", id="pod-table")
    if result.pod_table is not None:
        table = result.pod_table
        rows = [{"label": table.labels[i] if table.labels else str(i),
                 "pod_length": float(table.pod_length[i]), "k_t": float(table.k_t[i]),
                 "c_t": float(table.c_t[i])} for i in range(table.n_rows)]
        report.table(rows, units={"pod_length": "mm", "k_t": "N/m", "c_t": "N s/m"},
                     scale={"pod_length": 1e3}, caption="K_T and C_T per tested pod length")
    report.provenance({
        "date": dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "files": [(str(t.spec.record), t.record.source.sha256 if t.record and t.record.source
                   else None) for t in result.tests],
        "settings": {"wall time [s]": round(seconds, 1)},
        "versions": package_versions(),
    })
    return report


def run_main_job(
    manifest: str | Path | None = None,
    output: str | Path = "reports",
    *,
    settings: StudySettings | None = None,
    log: Log | None = None,
    progress: StageProgress | None = None,
) -> MainJobResult:
    """Run identification, pod table, platform study and reports; see the module docstring.

    Parameters
    ----------
    manifest : path, optional
        Campaign manifest (default: the bundled campaign).
    output : path
        Folder under which ``<campaign>/`` is written (default ``reports``).
    settings : StudySettings, optional
        Platform-study settings (default: the full study).
    log : callable, optional
        ``log(line)`` for stage messages.
    progress : callable, optional
        ``progress(stage, done, total)`` within long stages.

    Returns
    -------
    MainJobResult
    """
    say = log or (lambda line: None)
    start = time.perf_counter()
    manifest_path = Path(manifest) if manifest is not None else bundled_manifest()
    campaign = read_manifest(manifest_path)
    say(f"[1/3] identification: campaign '{campaign.name}', {len(campaign.tests)} pod tests")

    def test_done(test_id: str, done: int, total: int) -> None:
        if progress is not None:
            progress("identification", done, total)

    result = run_campaign(campaign, progress=test_done)
    for test in result.tests:
        if test.ok:
            s = test.stiffness
            say(f"      {test.spec.id:<10} L {test.pod_length * 1e3:7.2f} mm  f_n "
                f"{s.f_n:8.2f} Hz  zeta {s.zeta:.4f}  K_T {s.k_static:.4g} N/m  "
                f"C_T {s.c_equiv:.4g} N s/m")
        else:
            say(f"      {test.spec.id:<10} FAILED: {test.error}")
    study = None
    folder = Path(output) / campaign.name
    inputs = [t.record for t in campaign.tests] + [campaign.path]
    with atomic_directory(folder, inputs=inputs) as temporary:
        (temporary / "identification").mkdir()
        write_campaign_outputs(result, temporary / "identification", report=False)
        campaign_figures(result)  # with a FigureRenderer: rendered during the platform study
        if result.pod_table is not None:
            say("[2/3] platform study: Table 2 modes, workspace maps, Section 4 harmonic case, "
                "milling sweeps")
            study = run_platform_study(result.pod_table, settings=settings or StudySettings(),
                                       progress=progress)
            say("[3/3] reports")
            (temporary / "platform").mkdir()
            write_platform_report(study, temporary / "platform",
                                  provenance={"pod table": "identification/pod_table.csv"})
        else:
            say(f"[2/3] platform study skipped: {result.pod_table_error}")
        write_identification_report(
            result, temporary / "identification" / "identification_report.html")
        seconds = time.perf_counter() - start
        _index(result, study, seconds).write(temporary / "index.html")
    return MainJobResult(folder, result, study, time.perf_counter() - start)
