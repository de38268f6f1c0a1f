"""The run's pages: the index's results at a glance, links between pages and to data files.

Known truths: the payload map holds every Table 2 (height, mass) pair, so a mode family's
range over the maps contains its range over the configurations; a spindle speed inside a
"safe in every configuration" band is safe in each configuration's own map, and the speeds
next to the band are not; the pod table on the index is the one in pod_table.json; every
link of the index resolves to a file of the run folder and every data file is linked.
"""

import json
import re

import numpy as np
import pytest

from hexvib.report import write_platform_data
from hexvib.report.index import (
    FAMILIES,
    IDENTIFICATION_PAGE,
    PLATFORM_PAGE,
    build_index,
    common_safe_bands,
    key_frequencies,
    subreport_nav,
)
from hexvib.run import bundled_manifest
from hexvib.study import (
    HarmonicCase,
    MillingSettings,
    StudySettings,
    WorkspaceGrid,
    run_platform_study,
)
from modalid.campaign import run_campaign
from modalid.io.results import write_campaign
from modalid.manifest import read_manifest

# a small study: the Table 2 configurations, three heights, a 50 rpm speed step, no chatter
SMALL = StudySettings(
    workspace=WorkspaceGrid(heights=(0.71, 0.82, 0.93), payload_masses=(40.6, 65.6, 90.6),
                            xy=(-0.13, 0.0, 0.13)),
    milling=MillingSettings(rpm=(200.0, 20000.0, 50.0), chatter=False),
    harmonic=HarmonicCase(f_step=5.0))
RTOL_SAME_POSE = 1e-9  # one pose solved in a map and alone: the same eigenproblem
DATE = re.compile(r"\d{4}-\d\d-\d\d \d\d:\d\d UTC")


@pytest.fixture(scope="module")
def campaign():
    return run_campaign(read_manifest(bundled_manifest()))


@pytest.fixture(scope="module")
def study(campaign):
    return run_platform_study(campaign.pod_table, settings=SMALL)


@pytest.fixture(scope="module")
def run_folder(campaign, study, tmp_path_factory):
    # the data files of a run and placeholder pages (the figures are not this test's business)
    folder = tmp_path_factory.mktemp("run")
    (folder / "identification").mkdir()
    write_campaign(campaign, folder / "identification")
    write_platform_data(study, folder / "platform")
    for page in (IDENTIFICATION_PAGE, PLATFORM_PAGE):
        (folder / page).write_text("<!DOCTYPE html>", encoding="utf-8")
    return folder


@pytest.fixture(scope="module")
def index(campaign, study, run_folder):
    return build_index(campaign, study, run_folder, flags=(), seconds=12.3).render()


def _family(modes, family):
    names = [str(label) for label in FAMILIES[family]]
    return np.concatenate([m.f_n[np.isin(m.labels, names)] for m in modes])


def test_key_frequencies_contain_the_configurations_in_the_maps(study):
    payload = study.payload_map
    for configuration in study.configurations:  # the premise of the containment
        assert np.any(np.isclose(payload.axis("z"), configuration.height))
        assert np.any(np.isclose(payload.axis("mass"), configuration.mass))
    rows = key_frequencies(study)
    assert [r["family"] for r in rows] == list(FAMILIES)
    for row in rows:
        values = _family(study.modes, row["family"])
        assert row["config_min"] == values.min()
        assert row["config_max"] == values.max()
        assert row["map_min"] <= row["config_min"] * (1 + RTOL_SAME_POSE)
        assert row["map_max"] >= row["config_max"] * (1 - RTOL_SAME_POSE)
        number = int(row["lowest_at"].split(":")[0])
        lowest = study.modes[[c.number for c in study.configurations].index(number)]
        assert _family([lowest], row["family"]).min() == row["config_min"]
    lateral = rows[0]
    # f_x = f_y at the symmetric Table 2 poses: the lateral family's minimum is the x mode's
    x_only = np.concatenate([m.f_n[m.labels == "x"] for m in study.modes])
    assert lateral["config_min"] == pytest.approx(x_only.min(), rel=1e-9)


def test_common_safe_bands_are_safe_everywhere_and_maximal(study):
    safe = study.milling.safe_map
    speeds = safe.sweep.spindle_speed_rpm
    share = safe.safe_fraction(include_chatter=False)
    rows = common_safe_bands(study)
    assert rows
    for row in rows:
        o = study.milling.operations.index(row["operation"])
        everywhere = safe.forced_safe[:, o].all(axis=0)
        assert row["share_min"] == share[:, o].min()
        assert row["share_max"] == share[:, o].max()
        covered = np.zeros(speeds.size, dtype=bool)
        for low, high in row["bands"]:
            inside = (speeds >= low) & (speeds <= high)
            assert everywhere[inside].all()  # safe in each configuration's own map
            first, last = np.nonzero(inside)[0][[0, -1]]
            assert first == 0 or not everywhere[first - 1]  # the band cannot grow
            assert last == speeds.size - 1 or not everywhere[last + 1]
            covered |= inside
        assert np.array_equal(covered, everywhere)  # no safe speed left out
        if row["safe_above"] is not None:
            assert everywhere[speeds >= row["safe_above"]].all()
            assert row["bands"][-1] == (row["safe_above"], speeds[-1])


def test_index_links_every_page_and_data_file_of_the_run(index, run_folder):
    links = re.findall(r'href="(?!#)([^"]+)"', index)
    for link in links:
        assert (run_folder / link).is_file(), link
    data = {p.relative_to(run_folder).as_posix() for p in run_folder.rglob("*")
            if p.suffix in (".csv", ".json", ".uff")}
    assert data <= set(links)  # every data file of the run is one click away
    assert {IDENTIFICATION_PAGE, PLATFORM_PAGE} <= set(links)
    for anchor in re.findall(r'href="#([^"]+)"', index):
        assert f'id="{anchor}"' in index


def test_index_pod_table_is_the_json_pod_table(index, run_folder):
    rows = json.loads((run_folder / "identification" / "pod_table.json").read_text())["rows"]
    cells = dict(re.findall(r'data-key="([^"]+)" data-value="([^"]+)"', index))
    stds = dict(re.findall(r'data-key="([^"]+)" data-value="[^"]+" data-std="([^"]+)"', index))
    for i, row in enumerate(rows):
        for key in ("pod_length", "f_n", "zeta", "k_t", "c_t"):
            assert float(cells[f"pod_table.{i}.{key}"]) == row[key]
        for key in ("f_n", "zeta", "k_t", "c_t"):
            assert float(stds[f"pod_table.{i}.{key}"]) == row[f"{key}_std"]
    assert "760.20" in index  # the closed pod in mm
    assert "K_T <span class=\"unit\">[MN/m]</span>" in index


def test_index_shows_key_frequencies_and_safe_bands(index, study):
    for row in key_frequencies(study):
        assert f"<td>{row['family']}</td>" in index
        for key in ("config_min", "config_max", "map_min", "map_max"):
            assert f">{row[key]:.1f}<" in index
    for row in common_safe_bands(study):
        low, high = (f"{v:,.0f}".replace(",", "\u202f") for v in row["bands"][-1])
        assert f"{low}\u2060\u2013\u2060{high}" in index  # one band, never broken apart
        assert f"<td>{row['operation']}</td>" in index


def test_index_is_dated_and_the_data_files_are_not(index, run_folder):
    assert len(DATE.findall(index)) == 1
    for path in run_folder.rglob("*"):
        if path.suffix in (".csv", ".json", ".uff"):
            assert not re.search(rb"\d{4}-\d\d-\d\d|\d\d:\d\d:\d\d", path.read_bytes()), path


def test_subreports_link_back_to_the_index():
    assert subreport_nav("identification") == [
        ("../index.html", "\u2190 run index"), ("../platform/platform_report.html",
                                                "platform report")]
    # no pod table, no platform study: no link to a page that is not written
    assert subreport_nav("identification", platform=False) == [
        ("../index.html", "\u2190 run index")]
    assert subreport_nav("platform") == [
        ("../index.html", "\u2190 run index"),
        ("../identification/identification_report.html", "identification report")]
    with pytest.raises(ValueError, match="'identification' or 'platform'"):
        subreport_nav("index")  # type: ignore[arg-type]
