"""The main job on the bundled campaign (fast variant): outputs, report contents, re-runs,
and a campaign that fails halfway.

The job itself runs once per session (``main_job`` in conftest.py). Re-running it whole and
the failing campaign through the command line are slow tests; the default run checks the
same properties on cheaper runs: a fresh identification written again, the platform data
written again (a fresh study: test_report.py), and the failing campaign with a small study.
"""

import json
import re
import shutil

import numpy as np
import pytest

from hexvib.cli import main
from hexvib.configurations import PAPER_CONFIGURATIONS
from hexvib.report import write_platform_data
from hexvib.run import bundled_manifest, run_main_job
from hexvib.study import MillingSettings, StudySettings, WorkspaceGrid
from modalid.campaign import run_campaign
from modalid.io.atomic import MARKER
from modalid.io.results import write_campaign
from modalid.manifest import read_manifest

FAST = StudySettings(fast=True)
DATA_SUFFIXES = (".json", ".csv")


# a study of the same stages on fewer points: two configurations, coarse grids, no chatter
SMALL = StudySettings(
    configurations=(PAPER_CONFIGURATIONS[0], PAPER_CONFIGURATIONS[-1]),
    workspace=WorkspaceGrid(heights=(0.710, 0.820, 0.930), payload_masses=(40.6, 90.6),
                            xy=(-0.13, 0.0, 0.13)),
    milling=MillingSettings(rpm=(200.0, 20000.0, 500.0), chatter=False))


@pytest.fixture
def job(main_job):
    return main_job


def _data_files(folder, suffixes=DATA_SUFFIXES):
    return {p.relative_to(folder).as_posix(): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.suffix in suffixes}


def test_main_job_writes_both_reports_and_the_data(job):
    result, out = job
    assert result.ok
    folder = out / "pod_campaign"
    assert result.folder == folder
    for name in ("index.html", "identification/identification_report.html",
                 "identification/pod_table.csv", "identification/campaign.json",
                 "platform/platform_report.html", "platform/modes.json",
                 "platform/harmonic_frf.uff"):
        assert (folder / name).is_file(), name
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporary left
    index = (folder / "index.html").read_text()
    for link in re.findall(r'href="(?!#)([^"]+)"', index):
        assert (folder / link).is_file(), link  # every link of the index resolves
    assert 'href="platform/platform_report.html"' in index


def test_identification_report_values_match_the_json(job):
    _, out = job
    folder = out / "pod_campaign" / "identification"
    html = (folder / "identification_report.html").read_text()
    campaign = json.loads((folder / "campaign.json").read_text())
    for section in ("summary", "pod-table", "test-closed", "test-semi_open", "test-open",
                    "provenance"):
        assert f'id="{section}"' in html
    assert not re.search(r'src="(?!data:)', html)  # every figure embedded as data
    for link in re.findall(r'href="(?!#)([^"]+)"', html):
        assert (folder / link).resolve().is_file(), link  # data files, the run index
    assert html.count('src="data:image/png;base64,') >= 7
    cells = dict(re.findall(r'data-key="([^"]+)" data-value="([^"]+)"', html))
    for test in campaign["tests"]:
        (mode,) = test["modes"]
        for key in ("f_n", "zeta", "k_static", "c_equiv"):
            assert float(cells[f"tests.{test['id']}.{key}"]) == mode[key]
    for i, row in enumerate(campaign["pod_table"]["rows"]):
        assert float(cells[f"pod_table.{i}.k_t"]) == row["k_t"]


def test_platform_study_uses_the_identified_pod_table(job):
    result, out = job
    table = result.campaign.pod_table
    np.testing.assert_allclose(table.k_t, [2.5e8, 1.46e8, 1.05e8], rtol=0.03)
    modes = json.loads((out / "pod_campaign" / "platform" / "modes.json").read_text())
    assert "units" in modes


@pytest.mark.slow
def test_rerun_gives_byte_identical_data(job, tmp_path):
    _, out = job
    again = run_main_job(output=tmp_path, settings=FAST)
    assert again.ok
    assert _data_files(tmp_path / "pod_campaign") == _data_files(out / "pod_campaign")


def test_fresh_identification_and_platform_data_equal_the_jobs_bytes(job, tmp_path):
    """The job's data files are what the writers give for a fresh identification of the same
    records and for the job's study (a fresh study gives the same bytes: test_report.py)."""
    result, out = job
    fresh = run_campaign(read_manifest(bundled_manifest()))
    (tmp_path / "identification").mkdir()
    write_campaign(fresh, tmp_path / "identification")
    write_platform_data(result.study, tmp_path / "platform")
    written = _data_files(tmp_path, suffixes=(*DATA_SUFFIXES, ".uff"))
    job_files = _data_files(out / "pod_campaign", suffixes=(*DATA_SUFFIXES, ".uff"))
    assert set(written) == set(job_files)
    assert written == job_files


def _failing_campaign(tmp_path):
    campaign = tmp_path / "campaign"
    shutil.copytree(bundled_manifest().parent, campaign)
    manifest = campaign / "manifest.toml"
    manifest.write_text(manifest.read_text().replace("pod_semi_open.uff", "lost.uff"))
    out = tmp_path / "reports"
    (out / "pod_campaign").mkdir(parents=True)
    (out / "pod_campaign" / MARKER).write_text("an earlier output")
    (out / "pod_campaign" / "old.txt").write_text("earlier report")
    return manifest, out


def _check_failing_campaign_reports(folder):
    assert not (folder / "old.txt").exists()  # replaced whole, not mixed with the old one
    report = (folder / "identification" / "identification_report.html").read_text()
    assert "lost.uff" in report
    tests = json.loads((folder / "identification" / "campaign.json").read_text())["tests"]
    assert [t["status"] for t in tests] == ["ok", "failed", "ok"]
    assert (folder / "platform" / "platform_report.html").is_file()  # two tests suffice


def test_campaign_failing_halfway_still_reports(tmp_path):
    manifest, out = _failing_campaign(tmp_path)
    result = run_main_job(manifest, out, settings=SMALL)
    assert not result.ok
    assert result.study is not None
    _check_failing_campaign_reports(out / "pod_campaign")


def test_command_exits_nonzero_when_every_test_fails(tmp_path, capsys):
    manifest, out = _failing_campaign(tmp_path)
    text = manifest.read_text()
    for name in ("pod_closed.uff", "pod_open.uff"):
        text = text.replace(name, "lost.uff")
    manifest.write_text(text)
    assert main(["run", str(manifest), "--output", str(out), "--fast"]) == 1
    tests = json.loads((out / "pod_campaign" / "identification" / "campaign.json")
                       .read_text())["tests"]
    assert [t["status"] for t in tests] == ["failed"] * 3
    assert "incomplete" in capsys.readouterr().err


@pytest.mark.slow
def test_campaign_failing_halfway_still_reports_and_exits_nonzero(tmp_path, capsys):
    manifest, out = _failing_campaign(tmp_path)
    assert main(["run", str(manifest), "--output", str(out), "--fast"]) == 1
    _check_failing_campaign_reports(out / "pod_campaign")
    assert "incomplete" in capsys.readouterr().err


@pytest.mark.slow
def test_full_main_job_from_the_command_line(tmp_path, capsys):
    """The README's main job as a user runs it (full spindle-speed grid, ~15 s)."""
    assert main(["run", "--output", str(tmp_path)]) == 0
    assert "report:" in capsys.readouterr().out
    rows = json.loads((tmp_path / "pod_campaign" / "platform" / "comparison.json")
                      .read_text())["rows"]
    lateral = [r for r in rows if r["table"] == 3 and r["quantity"] in ("along x", "along y")]
    assert len(lateral) == 12
    # the lateral modes depend on the mass and the pods only, not on the unknown inertia, so
    # they agree with Table 3 within 2 % (the paper's own rounding of K_T and m), here from the
    # pod table identified from the bundled campaign (K_T within 0.2 % of Table 1)
    assert max(abs(r["deviation"]) for r in lateral) < 0.02
