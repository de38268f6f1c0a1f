"""The front page of a main-job run: status, key results, links to every page and data file.

``index.html`` at the top of a run folder (:func:`hexvib.run.run_main_job`) shows

* the status of every stage (failed tests, a missing platform study);
* the pod table the platform model uses (L, f_n, ζ, K_T, C_T with standard deviations,
  the values of ``identification/pod_table.json``);
* the platform's key frequencies: per mode family, the range of its natural frequency over
  Table 2's configurations and over every pose and payload of the frequency maps;
* per cut, the spindle-speed bands that are safe from forced vibration in every
  configuration;
* links to the identification and platform reports and to every data file of the run.

The sub-reports link back here (:func:`subreport_nav`). Like every HTML page it states its
date; the data files carry none.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np

from hexvib.modal import ModeLabel
from hexvib.report.figures import distinct_cuts
from hexvib.report.write import REPORT_NAME
from hexvib.safemap import speed_bands
from hexvib.study import PlatformStudy
from modalid.campaign import CampaignResult
from modalid.io.results import package_versions, pod_table_to_dict
from modalid.report.html import HtmlReport, report_date
from modalid.units import PER_MICRO, PER_MM

__all__ = ["FAMILIES", "IDENTIFICATION_PAGE", "INDEX_NAME", "PLATFORM_PAGE", "common_safe_bands",
           "key_frequencies", "subreport_nav", "write_index"]

INDEX_NAME = "index.html"
IDENTIFICATION_PAGE = "identification/identification_report.html"
PLATFORM_PAGE = f"platform/{REPORT_NAME}"
_DATA_SUFFIXES = (".csv", ".json", ".uff")

# mode families: the labels (dominant kinetic energy, hexvib.modal) that share a behaviour
FAMILIES: Mapping[str, tuple[ModeLabel, ...]] = {
    "lateral (x, y)": (ModeLabel.X, ModeLabel.Y),
    "torsion about z": (ModeLabel.TORSION_Z,),
    "tilt about x, y": (ModeLabel.TILT_X, ModeLabel.TILT_Y),
    "vertical (z)": (ModeLabel.Z,),
}


def subreport_nav(page: Literal["identification", "platform"], *, platform: bool = True
                  ) -> list[tuple[str, str]]:
    """Links from a sub-report of a run to the index and the page beside it.

    Parameters
    ----------
    page : {"identification", "platform"}
        The sub-report the links are for (each lives in its own folder of the run).
    platform : bool
        Whether the run writes a platform report (no pod table, no platform study): the
        identification report links it only then.

    Returns
    -------
    list of (path, text)
        For :class:`~modalid.report.html.HtmlReport`'s ``nav``.
    """
    if page not in ("identification", "platform"):
        raise ValueError(f"page must be 'identification' or 'platform', got {page!r}")
    links = [(f"../{INDEX_NAME}", "\u2190 run index")]
    if page == "platform":
        links.append((f"../{IDENTIFICATION_PAGE}", "identification report"))
    elif platform:
        links.append((f"../{PLATFORM_PAGE}", "platform report"))
    return links


def _family_values(f_n: np.ndarray, labels: np.ndarray, family: tuple[ModeLabel, ...]
                   ) -> np.ndarray:
    return f_n[np.isin(labels, [str(label) for label in family])]


def key_frequencies(study: PlatformStudy) -> list[dict[str, Any]]:
    """Per mode family, the natural-frequency range over the configurations and the maps.

    Parameters
    ----------
    study : PlatformStudy

    Returns
    -------
    list of dict
        One row per family of :data:`FAMILIES`: ``family``, ``config_min`` / ``config_max``
        over Table 2's configurations, ``lowest_at`` (the configuration of the minimum) and
        ``map_min`` / ``map_max`` over every pose and mass of the height, payload and x-y
        maps that the model could compute (status ok) [Hz]; None where no mode of the family
        was found.
    """
    maps = (study.height_map, study.payload_map, study.xy_map)
    rows = []
    for name, family in FAMILIES.items():
        lowest = [(float(values.min()), c) for c, values in enumerate(
            _family_values(m.f_n, m.labels, family) for m in study.modes) if values.size]
        highest = [float(_family_values(m.f_n, m.labels, family).max(initial=-np.inf))
                   for m in study.modes]
        mapped = np.concatenate([_family_values(m.f_n[m.status == 0], m.labels[m.status == 0],
                                                family) for m in maps])
        low = min(lowest, default=None)
        at = None if low is None else study.configurations[low[1]]
        rows.append({"family": name, "config_min": None if low is None else low[0],
                     "config_max": max(highest) if low is not None else None,
                     "lowest_at": None if at is None else f"{at.number}: {at.label}",
                     "map_min": float(mapped.min()) if mapped.size else None,
                     "map_max": float(mapped.max()) if mapped.size else None})
    return rows


def common_safe_bands(study: PlatformStudy) -> list[dict[str, Any]]:
    """Per distinct cut, the spindle speeds safe from forced vibration in every configuration.

    Parameters
    ----------
    study : PlatformStudy

    Returns
    -------
    list of dict
        One row per cut whose vibration differs from an earlier cut's (down milling equals
        up milling at a_e = D): ``operation``, ``share_min`` / ``share_max`` (safe share of
        the uniform speed grid over the configurations [1]), ``bands`` (list of (from, to)
        [rpm] safe in every configuration) and ``safe_above`` (the speed [rpm] above which
        every configuration is safe, None if the top speed is unsafe somewhere).
    """
    safe = study.milling.safe_map
    speeds = safe.sweep.spindle_speed_rpm
    share = safe.safe_fraction(include_chatter=False)
    rows = []
    for o in distinct_cuts(study):
        bands = speed_bands(safe.forced_safe[:, o].all(axis=0), speeds)
        top = bands[-1][0] if bands and bands[-1][1] == speeds[-1] else None
        rows.append({"operation": study.milling.operations[o],
                     "share_min": float(share[:, o].min()),
                     "share_max": float(share[:, o].max()), "bands": bands,
                     "safe_above": top})
    return rows


def _rpm(value: float) -> str:
    return f"{value:,.0f}".replace(",", "\u202f")  # narrow no-break space: 20 000


def _bands_text(bands: Sequence[tuple[float, float]]) -> str:
    if not bands:
        return "none"
    return ", ".join(f"{_rpm(a)}\u2060\u2013\u2060{_rpm(b)}" for a, b in bands)  # no break


def _data_files(folder: Path, sub: str) -> list[str]:
    return sorted(f"{sub}/{p.name}" for p in (folder / sub).iterdir()
                  if p.is_file() and p.suffix in _DATA_SUFFIXES) if (folder / sub).is_dir() else []


def _results(report: HtmlReport, result: CampaignResult, study: PlatformStudy | None,
             folder: Path) -> None:
    report.section("Results at a glance", id="results")
    report.section("Pod table", id="pod-table", level=3)
    report.data_files([f for f in ("identification/pod_table.csv",
                                   "identification/pod_table.json")
                       if (folder / f).is_file()])
    if result.pod_table is None:
        report.paragraph(f"No pod table: {result.pod_table_error}")
    else:
        rows = pod_table_to_dict(result.pod_table)["rows"]
        shown = [c for c in ("label", "pod_length", "f_n", "zeta", "k_t", "c_t") if c in rows[0]]
        std = {c: f"{c}_std" for c in ("f_n", "zeta", "k_t", "c_t") if f"{c}_std" in rows[0]}
        report.table(
            rows, columns=shown,
            headers={"label": "pod test", "pod_length": "L", "zeta": "ζ", "k_t": "K_T",
                     "c_t": "C_T"},
            units={"pod_length": "mm", "f_n": "Hz", "zeta": "1", "k_t": "MN/m",
                   "c_t": "N s/m"},
            scale={"pod_length": PER_MM, "k_t": 1e-6}, formats={"pod_length": ".2f"},
            uncertainty=std,
            row_keys=[f"pod_table.{i}" for i in range(len(rows))],
            caption="Pod table (± one standard deviation) from the pod tests; the platform "
                    f"model reads K_T and C_T at each pod's length "
                    f"({result.pod_table.interpolation} interpolation)")
    if study is None:
        return
    report.section("Natural frequencies of the platform", id="key-frequencies", level=3)
    report.data_files([f"platform/{name}.csv" for name in (
        "natural_frequencies", "frequency_map_height", "frequency_map_payload",
        "frequency_map_xy") if (folder / f"platform/{name}.csv").is_file()])
    masses = sorted({float(m) for m in np.concatenate([
        study.height_map.axis("mass"), study.payload_map.axis("mass")])})
    report.table(
        key_frequencies(study), columns=["family", "config_min", "lowest_at", "config_max",
                                         "map_min", "map_max"],
        headers={"family": "mode family", "config_min": "Table 2, lowest",
                 "lowest_at": "at configuration", "config_max": "Table 2, highest",
                 "map_min": "workspace, lowest", "map_max": "workspace, highest"},
        units={c: "Hz" for c in ("config_min", "config_max", "map_min", "map_max")},
        formats={c: ".1f" for c in ("config_min", "config_max", "map_min", "map_max")},
        caption=f"Natural frequency of each mode family over Table 2's "
                f"{len(study.configurations)} configurations and over every reachable pose "
                f"and payload of the frequency maps ({masses[0]:g}–{masses[-1]:g} kg)")
    if study.milling is None:
        return
    report.section("Safe spindle speeds", id="safe-speeds", level=3)
    report.data_files([f"platform/{name}.csv" for name in ("safe_map", "safe_bands")
                       if (folder / f"platform/{name}.csv").is_file()])
    report.table(
        [{"operation": r["operation"], "share_min": r["share_min"],
          "share_max": r["share_max"], "bands": _bands_text(r["bands"]),
          "safe_above": r["safe_above"]} for r in common_safe_bands(study)],
        columns=["operation", "share_min", "share_max", "safe_above", "bands"],
        headers={"operation": "cut", "share_min": "safe share, least",
                 "share_max": "safe share, most", "safe_above": "every configuration "
                 "safe above", "bands": "speeds safe in every configuration"},
        units={"share_min": "%", "share_max": "%", "safe_above": "rpm", "bands": "rpm"},
        scale={"share_min": 100.0, "share_max": 100.0},
        formats={"share_min": ".1f", "share_max": ".1f", "safe_above": _rpm},
        caption="Spindle speeds at which every translation amplitude stays within "
                f"{study.milling.safe_map.limit * PER_MICRO:g} µm (forced vibration) in every "
                "configuration; per configuration and with the chatter limit: platform report")


def build_index(result: CampaignResult, study: PlatformStudy | None, folder: str | Path, *,
                flags: Sequence[tuple[str, str]], seconds: float) -> HtmlReport:
    """Assemble the index page of the run in ``folder`` (reads only the folder's file list).

    Parameters
    ----------
    result : CampaignResult
        The identification of the pod tests.
    study : PlatformStudy or None
        The platform study (None when it did not run).
    folder : path
        The run folder holding ``identification/`` and ``platform/``; the index links the
        data files found there.
    flags : sequence of (kind, text)
        The run's status lines (``"error"`` / ``"warning"``: failed tests, a platform study
        that could not run, poses left out or extrapolated); none means every stage succeeded.
    seconds : float
        Wall time of the run so far [s], shown in the provenance.
    """
    folder = Path(folder)
    report = HtmlReport(f"Hexapod table vibration study: {result.manifest.name}",
                        subtitle=result.manifest.description or None)
    report.section("Reports", id="reports")
    links = [(IDENTIFICATION_PAGE, "Identification: pod tests, FRFs, fits, K_T(L) and C_T(L)")]
    if study is not None:
        links.append((PLATFORM_PAGE, "Platform: natural frequencies, mode shapes, harmonic "
                      "response, milling vibration, safe-operation map, comparison with the "
                      "paper"))
    report.links(links)
    report.flags(list(flags) or [("ok", "every stage succeeded")], caption="Status")
    _results(report, result, study, folder)
    report.section("Data files", id="data-files")
    report.paragraph("Every table as CSV (header 'name [unit]') and JSON (with a 'units' "
                     "object), the measured and modelled FRFs as UFF 58. They carry no date: "
                     "re-running on the same records gives byte-identical files.")
    for sub, text in (("identification", "Identification"), ("platform", "Platform")):
        report.data_files(_data_files(folder, sub), label=text)
    report.provenance({
        "date": report_date(),
        "files": [(str(t.spec.record), t.record.source.sha256 if t.record and t.record.source
                   else None) for t in result.tests],
        "settings": {"wall time [s]": round(seconds, 1)},
        "versions": package_versions(),
    })
    return report


def write_index(result: CampaignResult, study: PlatformStudy | None, folder: str | Path, *,
                flags: Sequence[tuple[str, str]], seconds: float) -> Path:
    """Write ``folder / "index.html"`` (:func:`build_index`) atomically; returns its path."""
    return build_index(result, study, folder, flags=flags,
                       seconds=seconds).write(Path(folder) / INDEX_NAME)
