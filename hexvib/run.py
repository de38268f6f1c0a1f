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
succeeded (failures shown) and the job exits non-zero; so does one whose pod table does not
cover every pose of the study (:mod:`hexvib.study`, "Pod-table coverage": those poses are
listed and left out, or extrapolated with ``--extrapolate``), and one whose platform study
cannot run at all (no test succeeded, or a one-row table without ``--constant-pods``): the
identification report and its outputs are written in every case, with the reasons in
:attr:`MainJobResult.problems` and on the index page.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from modalid_datasets import dataset_path

from hexvib.damping import DampingModel, check_damping_model
from hexvib.errors import HexvibError
from hexvib.report import write_platform_report
from hexvib.report.figures import start_platform_figures
from hexvib.report.index import subreport_nav, write_index
from hexvib.study import PlatformStudy, StudySettings, run_platform_study
from modalid.campaign import CampaignResult, run_campaign
from modalid.errors import ModalidError
from modalid.io.atomic import atomic_directory, check_output_folder
from modalid.manifest import read_manifest
from modalid.podtable import PodTable
from modalid.report.figures import campaign_figures
from modalid.report.identification import write_campaign_outputs, write_identification_report
from modalid.units import PER_MM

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
        The platform study (None when it could not run: see ``problems``).
    seconds : float
        Wall time of the job [s].
    problems : tuple of str
        What failed or was left out, one line each (failed tests, why no platform study,
        poses outside the tested pod range, extrapolated poses), in command-line terms.
    """

    folder: Path
    campaign: CampaignResult
    study: PlatformStudy | None
    seconds: float
    problems: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        """Whether every test was identified and the platform study computed everything."""
        return self.campaign.ok and self.study is not None and self.study.complete


def run_main_job(
    manifest: str | Path | None = None,
    output: str | Path = "reports",
    *,
    settings: StudySettings | None = None,
    constant_pods: bool = False,
    log: Log | None = None,
    progress: StageProgress | None = None,
    damping: DampingModel | None = None,
) -> MainJobResult:
    """Run identification, pod table, platform study and reports; see the module docstring.

    Parameters
    ----------
    manifest : path, optional
        Campaign manifest (default: the bundled campaign).
    output : path
        Folder under which ``<campaign>/`` is written (default ``reports``).
    settings : StudySettings, optional
        Platform-study settings (default: the full study); ``extrapolate=True`` there is
        the command line's ``--extrapolate``.
    constant_pods : bool
        Use a one-row pod table's K_T and C_T at every pod length (``--constant-pods``).
    log : callable, optional
        ``log(line)`` for stage messages.
    progress : callable, optional
        ``progress(stage, done, total)`` within long stages.
    damping : {"viscous", "hysteretic"}, optional
        Platform damping model (``--damping``); default the manifest's ``[defaults]
        damping``, unless ``settings`` chooses ``"hysteretic"``.

    Returns
    -------
    MainJobResult
    """
    say = log or (lambda line: None)
    start = time.perf_counter()
    manifest_path = Path(manifest) if manifest is not None else bundled_manifest()
    campaign = read_manifest(manifest_path)
    folder = Path(output) / campaign.name
    inputs = [t.record for t in campaign.tests] + [campaign.path]
    check_output_folder(folder, inputs)
    say(f"[1/3] identification: campaign '{campaign.name}', {len(campaign.tests)} pod tests")

    def test_done(test_id: str, done: int, total: int) -> None:
        if progress is not None:
            progress("identification", done, total)

    result = run_campaign(campaign, progress=test_done)
    flags = [("error", f"test {t.spec.id}: {t.error}") for t in result.failed]
    for test in result.tests:
        if test.ok:
            s = test.stiffness
            say(f"      {test.spec.id:<10} L {test.pod_length * PER_MM:7.2f} mm  f_n "
                f"{s.f_n:8.2f} Hz  zeta {s.zeta:.4f}  K_T {s.k_static:.4g} N/m  "
                f"C_T {s.c_equiv:.4g} N s/m")
        else:
            say(f"      {test.spec.id:<10} FAILED: {test.error}")
    study = None
    with atomic_directory(folder, inputs=inputs) as temporary:
        (temporary / "identification").mkdir()
        written = write_campaign_outputs(result, temporary / "identification", report=False)
        campaign_figures(result)  # with a FigureRenderer: rendered during the platform study
        pods, why = _study_pods(result, constant_pods)
        if pods is not None:
            say("[2/3] platform study: Table 2 modes, workspace maps, Section 4 harmonic case, "
                "milling sweeps")
            try:
                # the figures of each stage start drawing while the later stages compute
                study = run_platform_study(pods, settings=_with_damping(
                    settings or StudySettings(), damping or campaign.damping),
                    progress=progress, ready=start_platform_figures)
            except (HexvibError, ModalidError) as err:
                why = f"platform study failed: {' '.join(str(err).split())}"
        write_identification_report(
            result, temporary / "identification" / "identification_report.html",
            nav=subreport_nav("identification", platform=study is not None),
            files={path.name for path in written})
        if study is not None:
            for note in study.coverage_notes():
                say(f"      {note}")
            flags.extend(("warning", note) for note in study.coverage_notes())
            say("[3/3] reports")
            (temporary / "platform").mkdir()
            write_platform_report(study, temporary / "platform",
                                  provenance={"pod table": "identification/pod_table.csv"},
                                  nav=subreport_nav("platform"))
        else:
            flags.append(("error", f"no platform study: {why}"))
            say(f"[2/3] no platform study: {why}" if pods is None else f"      {why}")
        seconds = time.perf_counter() - start
        write_index(result, study, temporary, flags=flags, seconds=seconds)
    return MainJobResult(folder, result, study, time.perf_counter() - start,
                         tuple(text for _, text in flags))


def _with_damping(settings: StudySettings, damping: str) -> StudySettings:
    """``settings`` with the damping model chosen (its own when it is not the default)."""
    if settings.damping != "viscous":
        return settings
    return replace(settings, damping=check_damping_model(damping, "--damping"))


def _study_pods(result: CampaignResult, constant_pods: bool) -> tuple[PodTable | None, str]:
    """The pod table the platform study runs on, or None and why it cannot run."""
    table = result.pod_table
    if table is None:
        return None, str(result.pod_table_error)
    if constant_pods:
        if table.n_rows != 1:
            return None, (f"--constant-pods needs a one-row pod table; the campaign's has "
                          f"{table.n_rows} rows ({table.range_text}): leave --constant-pods "
                          "out to interpolate it")
        return table.as_constant(), ""
    if table.n_rows == 1:
        return None, (f"the pod table has one row, at {table.range_text}, so K_T(L) and C_T(L) "
                      "are known at one pod length only: pass --constant-pods to use them at "
                      "every pod length")
    return table, ""
