"""JSON / CSV / UFF outputs of modal fits and pod-test campaigns, with units and provenance.

Every JSON file holds a ``units`` object naming the unit of each key (SI, frequencies in Hz).
Data files hold no timestamps: re-running the same campaign gives byte-identical files (the
date lives only in the HTML report's provenance block).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import replace
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

from modalid.identify import ModalFit, ModeEstimate
from modalid.io.atomic import atomic_write_text
from modalid.io.podtable import write_podtable_csv
from modalid.io.uff import write_uff_frf
from modalid.podtable import PodTable
from modalid.stiffness import PodStiffness

if TYPE_CHECKING:  # annotations only: campaign (above io) reads records through modalid.io
    from modalid.campaign import CampaignResult, TestResult

__all__ = [
    "MODE_UNITS",
    "campaign_to_dict",
    "dumps",
    "modes_to_dict",
    "package_versions",
    "pod_table_to_dict",
    "write_campaign",
    "write_json",
]

MODE_UNITS: Mapping[str, str] = {
    **ModeEstimate.UNITS,
    **PodStiffness.UNITS,
    **ModalFit.UNITS,
}
POD_TABLE_UNITS = {"pod_length": "m", "f_n": "Hz", "zeta": "1", "k_t": "N/m", "c_t": "N s/m",
                   "f_n_std": "Hz", "zeta_std": "1", "k_t_std": "N/m", "c_t_std": "N s/m"}
_PACKAGES = ("modalid-hexvib", "numpy", "scipy", "pandas", "pyuff", "matplotlib")


def _clean(value: Any) -> Any:
    """JSON-safe copy: NaN / inf -> None, tuples -> lists, numpy scalars -> Python."""
    if isinstance(value, Mapping):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, str | bytes):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, complex):
        return {"real": _clean(value.real), "imag": _clean(value.imag)}
    return value


def dumps(payload: Mapping[str, Any]) -> str:
    """Deterministic JSON text (sorted keys, shortest float repr, no NaN)."""
    return json.dumps(_clean(payload), indent=2, sort_keys=True, allow_nan=False) + "\n"


def write_json(path: str | Path, payload: Mapping[str, Any], *, inputs: tuple = ()) -> Path:
    """Write ``payload`` as deterministic JSON, atomically, never over an input."""
    return atomic_write_text(path, dumps(payload), inputs=inputs)


def package_versions() -> dict[str, str]:
    """Installed versions of this package and its runtime dependencies."""
    versions = {}
    for name in _PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def modes_to_dict(
    modes: list[ModeEstimate] | tuple[ModeEstimate, ...],
    stiffness: list[PodStiffness | None] | None = None,
    *,
    source: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """JSON-ready ``{"modes": [...], "units": {...}}`` of fitted modes.

    Each entry has ``f_n``, ``zeta``, ``f_n_std``, ``zeta_std`` and, where a stiffness is
    given, ``k_dyn``, ``k_static``, ``c_equiv`` (with standard deviations).
    """
    entries = []
    for index, mode in enumerate(modes):
        entry = mode.to_dict()
        if stiffness is not None and stiffness[index] is not None:
            entry.update(stiffness[index].to_dict())  # type: ignore[union-attr]
        entries.append(entry)
    payload: dict[str, Any] = {"modes": entries, "units": dict(MODE_UNITS)}
    if source is not None:
        payload["source"] = dict(source)
    return payload


def pod_table_to_dict(table: PodTable) -> dict[str, Any]:
    """JSON-ready pod table: ``rows`` (one per pod length), ``interpolation``, ``units``."""
    rows = []
    for i in range(table.n_rows):
        row: dict[str, Any] = {"label": table.labels[i] if table.labels else None}
        for key in POD_TABLE_UNITS:
            values = getattr(table, key)
            if values is not None:
                row[key] = float(values[i])
        rows.append(row)
    return {
        "rows": rows,
        "interpolation": table.interpolation,
        "provenance": dict(table.provenance),
        "units": dict(POD_TABLE_UNITS),
    }


def _relative(path: Path, folder: Path) -> str:
    try:
        return path.relative_to(folder).as_posix()
    except ValueError:
        return str(path)


def _test_to_dict(test: TestResult, folder: Path) -> dict[str, Any]:
    record = test.record
    entry: dict[str, Any] = {
        "id": test.spec.id,
        "label": test.spec.settings.get("label", test.spec.id),
        "record": _relative(test.spec.record, folder),
        "sha256": None if record is None or record.source is None else record.source.sha256,
        "pod_length": test.pod_length,
        "status": "ok" if test.ok else "failed",
        "error": test.error,
        "settings": {k: v for k, v in test.spec.settings.items() if k != "label"},
    }
    if test.quality is not None:
        entry["quality"] = test.quality.to_dict()
    if test.mode is not None:
        entry.update(modes_to_dict([test.mode], [test.stiffness]))
        entry.pop("units")
    if test.survey is not None:
        survey = test.survey.to_dict()
        entry["survey"] = {key: survey[key] for key in ("method", "band", "synthesis_error",
                                                        "quality", "rejected")}
        entry["survey"]["modes"] = [
            {key: mode[key] for key in ("f_n", "zeta", "f_n_std", "zeta_std")}
            for mode in survey["modes"]
        ]
    if test.survey_error is not None:
        entry["survey_error"] = test.survey_error
    if test.frf is not None:
        entry["frf"] = {"n_averages": test.frf.n_averages, "df": test.frf.df,
                        "estimator": test.frf.estimator, "quantity": test.frf.quantity.value}
    return entry


def campaign_to_dict(result: CampaignResult) -> dict[str, Any]:
    """JSON-ready campaign: every test (ok or failed, with its error) and the pod table."""
    folder = result.manifest.path.parent
    tests = [_test_to_dict(test, folder) for test in result.tests]
    payload: dict[str, Any] = {
        "campaign": result.manifest.name,
        "description": result.manifest.description,
        "manifest": result.manifest.path.name,
        "status": "ok" if result.ok else "partial" if result.pod_table is not None else "failed",
        "tests": tests,
        "pod_table": None,
        "pod_table_error": result.pod_table_error,
        "versions": package_versions(),
        "units": {**MODE_UNITS, **POD_TABLE_UNITS},
    }
    if result.pod_table is not None:
        table = pod_table_to_dict(result.pod_table)
        table["provenance"] = {
            "campaign": result.manifest.name,
            "files": {entry["record"]: entry["sha256"] for entry in tests
                      if entry["status"] == "ok"},
        }
        payload["pod_table"] = table
    return payload


def write_campaign(result: CampaignResult, folder: str | Path) -> list[Path]:
    """Write ``campaign.json``, ``pod_table.csv`` / ``.json`` and per test ``frf_<id>.uff`` /
    ``modes_<id>.json`` into ``folder`` (which must exist); returns the files written."""
    folder = Path(folder)
    inputs = (*(t.spec.record for t in result.tests), result.manifest.path)
    payload = campaign_to_dict(result)
    written = [write_json(folder / "campaign.json", payload, inputs=inputs)]
    if result.pod_table is not None:
        table = replace(result.pod_table,
                        provenance={"comments": (f"campaign {result.manifest.name}",)})
        written.append(write_podtable_csv(table, folder / "pod_table.csv", inputs=inputs))
        written.append(write_json(folder / "pod_table.json", payload["pod_table"], inputs=inputs))
    for test, entry in zip(result.tests, payload["tests"], strict=True):
        if test.frf is not None:
            written.append(write_uff_frf(test.frf, folder / f"frf_{test.spec.id}.uff",
                                         inputs=inputs))
        if test.mode is not None:
            modes = {"modes": entry["modes"], "units": dict(MODE_UNITS),
                     "test": test.spec.id, "status": entry["status"]}
            written.append(write_json(folder / f"modes_{test.spec.id}.json", modes,
                                      inputs=inputs))
    return written
