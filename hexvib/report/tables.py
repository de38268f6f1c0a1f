"""The platform report's tables: rows with units, as JSON and CSV (see :mod:`hexvib.report`)."""

from __future__ import annotations

import json
import math
import numbers
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hexvib.modal import STATUS_CODES, ModeLabel
from hexvib.model import DOF_UNITS, DOFS
from hexvib.safemap import SafeOperationMap
from hexvib.study import PlatformStudy
from modalid.units import PER_MM

UFF_NAME = "harmonic_frf.uff"
TABLES = ("pods", "natural_frequencies", "modes", "frequency_map_height",
          "frequency_map_payload", "frequency_map_xy", "harmonic_peaks", "harmonic_response",
          "resonances", "resonance_ranges", "vibration_ranges", "safe_map", "safe_bands",
          "chatter", "comparison", "coverage")
"""Names of the CSV / JSON tables written beside the report (the harmonic ones only when the
study has its harmonic case, the milling ones only when it has a milling study)."""

_SIGNIFICANT = 12
_ROUND_OFF = 1e-12  # mode-shape components below this share of the largest are round-off
MODE_LABELS = tuple(label.value for label in ModeLabel)
_SHAPE_UNITS = ("kg^-1/2",) * 3 + ("rad kg^-1/2 m^-1",) * 3


def _value(value: Any) -> Any:
    """A JSON-ready value: floats rounded to 12 significant digits, NaN / inf -> None."""
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, numbers.Integral):
        return int(value)
    number = float(value)
    if not math.isfinite(number):
        return None
    return 0.0 if number == 0 else float(f"{number:.{_SIGNIFICANT}g}")


@dataclass(frozen=True, slots=True)
class Column:
    """One column of a table: its data (name, SI unit) and how the HTML report shows it.

    Parameters
    ----------
    name : str
        Key in the JSON rows and the CSV header ``name [unit]``.
    unit : str
        Unit of the stored value (``"text"`` for strings, ``"index"`` for counts and numbers).
    header : str, optional
        Header in the HTML table (default: ``name``).
    display_unit : str, optional
        Unit of the displayed value in the HTML header (default: none shown).
    scale : float, optional
        Display factor from ``unit`` to ``display_unit`` (``PER_MM`` shows metres as mm).
    format : str or callable, optional
        Format spec (``".1f"``) or value -> text for the HTML cell.
    """

    name: str
    unit: str
    header: str | None = None
    display_unit: str | None = None
    scale: float | None = None
    format: str | Callable[[Any], str] | None = None


def _show_as(header: str | None = None, unit: str | None = None, scale: float | None = None,
             format: str | Callable[[Any], str] | None = None) -> dict[str, Any]:
    """The display part of a :class:`Column`, for :func:`_table`'s ``display``."""
    return {"header": header, "display_unit": unit, "scale": scale, "format": format}


@dataclass(frozen=True, slots=True)
class Table:
    """A table written as JSON and CSV: ordered columns with units, one dict per row."""

    name: str
    title: str
    columns: tuple[Column, ...]
    rows: tuple[Mapping[str, Any], ...]
    column: Mapping[str, Column] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "column", {c.name: c for c in self.columns})

    @property
    def units(self) -> dict[str, str]:
        """Column name -> SI unit, in column order."""
        return {c.name: c.unit for c in self.columns}

    def to_json(self) -> str:
        return json.dumps({"title": self.title, "units": dict(self.units),
                           "rows": [dict(row) for row in self.rows]},
                          indent=1, allow_nan=False, ensure_ascii=False) + "\n"

    def to_csv(self) -> str:
        header = [name if unit == "text" else f"{name} [{unit}]"
                  for name, unit in self.units.items()]
        lines = [f"# {self.title}", ",".join(_csv_field(h) for h in header)]
        for row in self.rows:
            lines.append(",".join(_csv_field(_csv_text(row[name])) for name in self.units))
        return "\n".join(lines) + "\n"


def _csv_text(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _csv_field(text: str) -> str:
    if any(c in text for c in ',"\n'):
        return '"' + text.replace('"', '""') + '"'
    return text


def _table(name: str, title: str, units: Mapping[str, str],
           rows: Sequence[Mapping[str, Any]],
           display: Mapping[str, Mapping[str, Any]] | None = None) -> Table:
    """A table of ``rows`` with the columns of ``units`` (name -> SI unit), in that order.

    ``display`` maps a column name to its HTML display (:func:`_show_as`).
    """
    shown = dict(display or {})
    unknown = set(shown) - set(units)
    if unknown:
        raise ValueError(f"table {name}: display of unknown columns {sorted(unknown)}")
    specs = tuple(Column(column, unit, **shown.get(column, {})) for column, unit in units.items())
    columns = list(units)
    clean = []
    for row in rows:
        missing = set(columns) - set(row)
        extra = set(row) - set(columns)
        if missing or extra:
            raise ValueError(f"table {name}: row {row.get('key')} has missing {sorted(missing)} "
                             f"or extra {sorted(extra)} columns")
        clean.append({column: _value(row[column]) for column in columns})
    keys = [row["key"] for row in clean]
    if len(set(keys)) != len(keys):
        raise ValueError(f"table {name}: row keys are not unique")
    return Table(name, title, specs, tuple(clean))


def _config_key(number: int) -> str:
    return f"c{number}"


def _by_label(labels: NDArray[np.str_], values: NDArray[np.float64]) -> dict[str, float]:
    """Value of the lowest mode carrying each label (NaN if none), for one pose.

    Modes are in ascending frequency, so the first hit is the lowest.
    """
    out = {}
    for label in MODE_LABELS:
        hit = np.nonzero(labels == label)[0]
        out[label] = float(values[hit[0]]) if hit.size else float("nan")
    return out


def _pods_table(study: PlatformStudy) -> Table:
    pods = study.pods
    labels = pods.labels or tuple(f"pod test {i + 1}" for i in range(pods.n_rows))
    rows = []
    for i in range(pods.n_rows):
        rows.append({
            "key": f"p{i + 1}", "label": labels[i], "pod_length": pods.pod_length[i],
            "k_t": pods.k_t[i], "c_t": pods.c_t[i],
            "f_n": None if pods.f_n is None else pods.f_n[i],
            "zeta": None if pods.zeta is None else pods.zeta[i]})
    return _table("pods", "Pod table used by the platform study: K_T and C_T at each tested "
                  "pod length", {"key": "text", "label": "text", "pod_length": "m",
                                 "k_t": "N/m", "c_t": "N s/m", "f_n": "Hz", "zeta": "1"}, rows,
                  {"label": _show_as("pod test"),
                   "pod_length": _show_as("pod length", "mm", PER_MM, ".2f"),
                   "f_n": _show_as("f_n", "Hz", format=".1f"),
                   "zeta": _show_as("ζ", format=".4f"),
                   "k_t": _show_as("K_T", "MN/m", 1e-6, ".1f"),
                   "c_t": _show_as("C_T", "N s/m", format=".4g")})


def _frequency_units(prefix: Mapping[str, str]) -> dict[str, str]:
    units = dict(prefix)
    units.update({f"f_{label}": "Hz" for label in MODE_LABELS})
    units.update({f"zeta_{label}": "1" for label in MODE_LABELS})
    return units


def _natural_table(study: PlatformStudy) -> Table:
    rows = []
    for index, (configuration, modes) in enumerate(zip(study.configurations, study.modes,
                                                       strict=True)):
        freq = _by_label(modes.labels, modes.f_n)
        zeta = _by_label(modes.labels, modes.zeta)
        row: dict[str, Any] = {"key": _config_key(configuration.number),
                               "configuration": configuration.number,
                               "description": configuration.label,
                               "height": configuration.height, "mass": configuration.mass}
        row.update({f"f_{label}": freq[label] for label in MODE_LABELS})
        row.update({f"zeta_{label}": zeta[label] for label in MODE_LABELS})
        row["damping"] = study.settings.damping
        spread = _by_label(modes.labels, study.f_n_std[index])
        row.update({f"f_{label}_std": spread[label] for label in MODE_LABELS})
        rows.append(row)
    units = _frequency_units({"key": "text", "configuration": "index", "description": "text",
                              "height": "m", "mass": "kg"})
    units["damping"] = "text"
    units.update({f"f_{label}_std": "Hz" for label in MODE_LABELS})
    display = {f"f_{label}": _show_as(label, "Hz", format=".1f") for label in MODE_LABELS}
    display |= {f"zeta_{label}": _show_as(f"ζ {label}", "%", 100.0, ".3f")
                for label in MODE_LABELS}
    return _table("natural_frequencies", "Natural frequencies and modal damping per "
                  "configuration, by mode label (lowest mode with the label)", units, rows,
                  display)


def _modes_table(study: PlatformStudy) -> Table:
    rows = []
    for c, (configuration, modes) in enumerate(zip(study.configurations, study.modes,
                                                   strict=True)):
        zeta_ss = modes.zeta_state_space
        for r in range(6):
            row: dict[str, Any] = {
                "key": f"c{configuration.number}-m{r + 1}",
                "configuration": configuration.number, "height": configuration.height,
                "mass": configuration.mass, "mode": r + 1, "label": str(modes.labels[r]),
                "f_n": modes.f_n[r], "zeta": modes.zeta[r],
                "zeta_state_space": None if zeta_ss is None else zeta_ss[r],
                "energy_share": float(np.max(modes.energy[r]))}
            shape = np.asarray(modes.mode_shapes[:, r])
            shape = np.where(np.abs(shape) < _ROUND_OFF * np.abs(shape).max(), 0.0, shape)
            row.update({f"shape_{dof}": shape[d] for d, dof in enumerate(DOFS)})
            row["damping"] = study.settings.damping
            row["f_n_std"] = study.f_n_std[c][r]
            rows.append(row)
    units = {"key": "text", "configuration": "index", "height": "m", "mass": "kg",
             "mode": "index", "label": "text", "f_n": "Hz", "zeta": "1",
             "zeta_state_space": "1", "energy_share": "1"}
    units.update({f"shape_{dof}": unit for dof, unit in zip(DOFS, _SHAPE_UNITS, strict=True)})
    units["damping"] = "text"
    units["f_n_std"] = "Hz"
    return _table("modes", "Modes per configuration: undamped natural frequency, modal "
                  "damping ratio, label by dominant kinetic energy, mass-normalised shape",
                  units, rows, {
                      "f_n": _show_as(unit="Hz", format=".2f"),
                      "zeta": _show_as("ζ (modal)", "%", 100.0, ".3f"),
                      "zeta_state_space": _show_as("ζ (state space)", "%", 100.0, ".3f"),
                      "energy_share": _show_as("energy share", "%", 100.0, ".1f")})


def _map_rows(fmap: Any, axes: Sequence[str], prefix: str) -> list[dict[str, Any]]:
    if tuple(fmap.axis_names) != tuple(axes):
        raise ValueError(f"map axes {fmap.axis_names} are not {tuple(axes)}")
    values = [fmap.axis(name) for name in axes]
    rows = []
    for index in np.ndindex(*(v.size for v in values)):
        freq = _by_label(fmap.labels[index], fmap.f_n[index])
        zeta = _by_label(fmap.labels[index], fmap.zeta[index])
        key = "-".join(f"{prefix[k]}{i + 1:02d}" for k, i in enumerate(index))
        row: dict[str, Any] = {"key": key}
        row.update({name: float(values[k][i]) for k, (name, i) in
                    enumerate(zip(axes, index, strict=True))})
        row["status"] = int(fmap.status[index])
        row["status_text"] = STATUS_CODES[int(fmap.status[index])]
        row["extrapolated"] = bool(fmap.extrapolated[index])
        row.update({f"f_{label}": freq[label] for label in MODE_LABELS})
        row.update({f"zeta_{label}": zeta[label] for label in MODE_LABELS})
        rows.append(row)
    return rows


_AXIS_UNITS = {"mass": "kg", "z": "m", "x": "m", "y": "m"}


def _map_table(name: str, title: str, fmap: Any, axes: Sequence[str], prefix: str) -> Table:
    units = {"key": "text", **{a: _AXIS_UNITS[a] for a in axes}, "status": "index",
             "status_text": "text", "extrapolated": "text"}
    return _table(name, title, _frequency_units(units), _map_rows(fmap, axes, prefix))


def _harmonic_peaks_table(study: PlatformStudy) -> Table:
    assert study.harmonic is not None  # called only when the study has it
    harmonic = study.harmonic
    rows = []
    for c, configuration in enumerate(study.configurations):
        row: dict[str, Any] = {"key": _config_key(configuration.number),
                               "configuration": configuration.number,
                               "height": configuration.height, "mass": configuration.mass}
        for d, dof in enumerate(DOFS):
            row[f"grid_peak_{dof}"] = harmonic.peak_grid[c, d]
            row[f"peak_{dof}"] = harmonic.peak[c, d]
            row[f"peak_frequency_{dof}"] = harmonic.peak_frequency[c, d]
        rows.append(row)
    units = {"key": "text", "configuration": "index", "height": "m", "mass": "kg"}
    display = {"height": _show_as(unit="mm", scale=PER_MM, format=".0f"),
               "mass": _show_as(unit="kg", format=".1f")}
    for dof, unit in zip(DOFS, DOF_UNITS, strict=True):
        units.update({f"grid_peak_{dof}": unit, f"peak_{dof}": unit,
                      f"peak_frequency_{dof}": "Hz"})
        shown, scale = ("mm", PER_MM) if unit == "m" else (unit, None)
        display |= {f"grid_peak_{dof}": _show_as(f"{dof}, 1 Hz grid", shown, scale, ".4g"),
                    f"peak_{dof}": _show_as(f"{dof}, resolved", shown, scale, ".4g"),
                    f"peak_frequency_{dof}": _show_as("at", "Hz", format=".2f")}
    case = harmonic.case
    return _table("harmonic_peaks", f"Largest amplitude per DOF under F = {list(case.force)} N, "
                  f"M = {list(case.moment)} N m at the {{P}} origin, {case.f_min:g}-"
                  f"{case.f_max:g} Hz: on the {case.f_step:g} Hz grid (grid_peak) and with the "
                  "resonances resolved (peak, at peak_frequency)", units, rows, display)


def _harmonic_response_table(study: PlatformStudy) -> Table:
    assert study.harmonic is not None  # called only when the study has it
    harmonic = study.harmonic
    amplitude = harmonic.amplitude
    rows = []
    for k, f in enumerate(harmonic.frf.freq):
        row: dict[str, Any] = {"key": f"f{k + 1:05d}", "freq": f}
        row.update({f"amplitude_{dof}": amplitude[d, k] for d, dof in enumerate(DOFS)})
        rows.append(row)
    units = {"key": "text", "freq": "Hz"}
    units.update({f"amplitude_{dof}": unit for dof, unit in zip(DOFS, DOF_UNITS, strict=True)})
    case = harmonic.case
    return _table("harmonic_response", "Section 4 case: DOF amplitudes |X| for F = "
                  f"{list(case.force)} N at {[v * PER_MM for v in case.position]} mm, "
                  f"{case.mass:g} kg (FRFs: {UFF_NAME})", units, rows)


def _resonance_table(study: PlatformStudy) -> Table:
    assert study.milling is not None  # called only when the study has it
    milling = study.milling
    table = milling.resonances
    excited = table.excited(threshold=milling.resonance_threshold)
    rows = []
    for o, operation in enumerate(table.operations):
        for i in np.nonzero(excited[:, o].any(axis=1))[0]:
            configuration = study.configurations[int(table.configuration[i])]
            row: dict[str, Any] = {
                "key": f"{operation}-r{i + 1:04d}", "configuration": configuration.number,
                "operation": operation, "mode": int(table.mode[i]) + 1,
                "natural_frequency": table.f_d[i],
                "damping_ratio": table.zeta[i], "harmonic": int(table.harmonic[i]),
                "tooth_frequency": table.tooth_frequency[i],
                "spindle_speed": table.spindle_speed_rpm[i],
                "excited_dofs": " ".join(DOFS[d] for d in np.nonzero(excited[i, o])[0])}
            row.update({f"peak_{dof}": table.peak[i, o, d] for d, dof in enumerate(DOFS)})
            rows.append(row)
    units = {"key": "text", "configuration": "index", "operation": "text", "mode": "index",
             "natural_frequency": "Hz", "damping_ratio": "1", "harmonic": "index",
             "tooth_frequency": "Hz", "spindle_speed": "rpm", "excited_dofs": "text"}
    units.update({f"peak_{dof}": unit for dof, unit in zip(DOFS, DOF_UNITS, strict=True)})
    return _table("resonances", "Resonances k f = f_r in the spindle-speed range that excite "
                  f"a DOF (modal peak >= {milling.resonance_threshold:g} of the DOF's largest)",
                  units, rows)


def _ranges_table(study: PlatformStudy, name: str, title: str, values: NDArray[np.float64],
                  unit_of: Sequence[str], extra: Any = None) -> Table:
    """One row per cut, ``<dof>_min`` / ``<dof>_max`` columns (and ``extra(o, d)`` ones)."""
    assert study.milling is not None  # called only when the study has it
    rows = []
    units: dict[str, str] = {"key": "text", "operation": "text"}
    for o, operation in enumerate(study.milling.operations):
        row: dict[str, Any] = {"key": operation, "operation": operation}
        for d, (dof, unit) in enumerate(zip(DOFS, unit_of, strict=True)):
            row[f"{dof}_min"], row[f"{dof}_max"] = values[o, d, 0], values[o, d, 1]
            units[f"{dof}_min"] = units[f"{dof}_max"] = unit
            if extra is not None:
                more = extra(o, d)
                row.update({f"{dof}_{k}": v for k, v in more.items()})
                units.update({f"{dof}_{k}": u for k, u in _EXTRA_UNITS.items()})
        rows.append(row)
    return _table(name, title, units, rows)


_EXTRA_UNITS = {"min_configuration": "index", "max_configuration": "index",
                "max_spindle_speed": "rpm"}


def _vibration_extra(study: PlatformStudy) -> Any:
    assert study.milling is not None  # called only when the study has it
    sweep = study.milling.sweep
    worst = sweep.amplitude.max(axis=-1)  # (n_config, n_op, 6)
    at = sweep.spindle_speed_rpm[np.argmax(sweep.amplitude, axis=-1)]

    def extra(o: int, d: int) -> dict[str, Any]:
        low, high = int(np.argmin(worst[:, o, d])), int(np.argmax(worst[:, o, d]))
        return {"min_configuration": study.configurations[low].number,
                "max_configuration": study.configurations[high].number,
                "max_spindle_speed": at[high, o, d]}
    return extra


def _safe_tables(study: PlatformStudy) -> tuple[Table, Table]:
    assert study.milling is not None  # called only when the study has it
    safe = study.milling.safe_map
    sweep = safe.sweep
    speeds = sweep.spindle_speed_rpm
    forced = safe.safe_fraction(include_chatter=False)
    total = safe.safe_fraction()
    summary = []
    for c, configuration in enumerate(study.configurations):
        for o, operation in enumerate(sweep.operations):
            found = safe.bands(c, o, include_chatter=False)
            top = found[-1][0] if found and found[-1][1] == speeds[-1] else None
            summary.append({
                "key": f"c{configuration.number}-{operation}",
                "configuration": configuration.number, "operation": operation,
                "height": configuration.height, "mass": configuration.mass,
                "safe_fraction_forced": forced[c, o], "safe_fraction": total[c, o],
                "n_bands_forced": len(found), "safe_above": top})
    limit = _limit_text(safe)
    summary_table = _table(
        "safe_map", f"Safe-operation map ({limit}): share of the uniform spindle-speed grid "
        "that is safe from forced vibration alone and with the chatter limit, number of safe "
        "bands and the speed above which the cut stays safe", {
            "key": "text", "configuration": "index", "operation": "text", "height": "m",
            "mass": "kg", "safe_fraction_forced": "1", "safe_fraction": "1",
            "n_bands_forced": "1", "safe_above": "rpm"}, summary, {
            "safe_fraction_forced": _show_as("safe, forced vibration", "%", 100.0, ".1f"),
            "safe_fraction": _show_as("safe, with chatter", "%", 100.0, ".1f"),
            "n_bands_forced": _show_as("safe bands"),
            "safe_above": _show_as("safe above", "rpm", format=".0f")})
    numbers = [configuration.number for configuration in study.configurations]
    return summary_table, safe_bands_table(safe, numbers, include_chatter=False)


def _limit_text(safe: SafeOperationMap) -> str:
    limit = f"translation amplitude <= {safe.limit:g} m"
    if safe.rotation_limit is not None:
        limit += f", rotation <= {safe.rotation_limit:g} rad"
    return limit


def safe_bands_table(safe: SafeOperationMap, numbers: Sequence[int], *,
                     include_chatter: bool) -> Table:
    """The ``safe_bands`` table: one row per safe spindle-speed band of a configuration and cut.

    Parameters
    ----------
    safe : SafeOperationMap
    numbers : sequence of int
        Number of each configuration of ``safe.sweep`` (distinct; Table 2's 1-6 there).
    include_chatter : bool
        Bands safe from forced vibration and chatter (when the map has chatter limits), or
        from forced vibration alone.

    Returns
    -------
    Table
        Columns ``key``, ``configuration`` [index], ``operation``, ``from``, ``to`` [rpm].
    """
    chatter = include_chatter and safe.chatter_limit is not None
    rows = []
    for c, number in enumerate(numbers):
        for o, operation in enumerate(safe.sweep.operations):
            for b, (low, high) in enumerate(safe.bands(c, o, include_chatter=chatter)):
                rows.append({"key": f"c{number}-{operation}-b{b + 1:03d}",
                             "configuration": number, "operation": operation,
                             "from": low, "to": high})
    criterion = "forced vibration and chatter" if chatter else "forced vibration"
    limit = _limit_text(safe) + (", axial depth below the chatter limit" if chatter else "")
    return _table("safe_bands", f"Spindle-speed bands safe from {criterion} ({limit})",
                  {"key": "text", "configuration": "index", "operation": "text",
                   "from": "rpm", "to": "rpm"}, rows)


def _chatter_table(study: PlatformStudy) -> Table:
    assert study.milling is not None  # called only when the study has it
    milling = study.milling
    rows = []
    critical = milling.critical_depth
    if critical is not None and milling.chatter_limit is not None:
        uniform = ~milling.sweep.is_resonance_speed
        for c, configuration in enumerate(study.configurations):
            for o, (operation, cut) in enumerate(zip(milling.operations, milling.conditions,
                                                     strict=True)):
                stable = cut.axial_depth < milling.chatter_limit[c, o, uniform]
                rows.append({"key": f"c{configuration.number}-{operation}",
                             "configuration": configuration.number, "operation": operation,
                             "axial_depth": cut.axial_depth,
                             "critical_depth": critical[c, o],
                             "stable_fraction": float(np.mean(stable))})
    return _table("chatter", "Chatter at the tool point: absolute stable axial depth and the "
                  "share of the uniform spindle-speed grid where the cut's depth is stable", {
                      "key": "text", "configuration": "index", "operation": "text",
                      "axial_depth": "m", "critical_depth": "m", "stable_fraction": "1"}, rows, {
                      "axial_depth": _show_as("cut depth", "mm", PER_MM, ".3g"),
                      "critical_depth": _show_as("absolute stable depth", "mm", PER_MM, ".3g"),
                      "stable_fraction": _show_as("stable share", "%", 100.0, ".1f")})


def _comparison_key(row: Any) -> str:
    case = row.case.replace("configuration ", "c").replace("Table 2 configurations, all cuts",
                                                           "all").replace(
        "Table 2 configurations", "all")
    return f"t{row.table}-{case}-{row.quantity.replace(' ', '_')}-{row.statistic}"


def _signed_percent(value: float) -> str:
    return f"{value * 100:+.1f} %"


def _comparison_table(study: PlatformStudy) -> Table:
    rows = [{"key": _comparison_key(r), "table": r.table, "case": r.case,
             "quantity": r.quantity, "statistic": r.statistic, "basis": r.basis,
             "unit": r.unit, "paper": r.paper, "paper_fem": r.paper_fem, "ours": r.ours,
             "deviation": r.deviation, "ratio": r.ratio} for r in study.comparison]
    return _table("comparison", "Paper Tables 3-6 (analytical, and FEM where given) against "
                  "this study; deviation = ours / paper - 1; values in the row's unit",
                  {"key": "text", "table": "index", "case": "text", "quantity": "text",
                   "statistic": "text", "basis": "text", "unit": "text",
                   "paper": "unit of the row", "paper_fem": "unit of the row",
                   "ours": "unit of the row", "deviation": "1", "ratio": "1"}, rows, {
                   "paper": _show_as("paper"), "paper_fem": _show_as("paper FEM"),
                   "ours": _show_as("ours"), "basis": _show_as("ours is"),
                   "deviation": _show_as("deviation", format=_signed_percent),
                   "ratio": _show_as("ours / paper", format=".3g")})


def _coverage_table(study: PlatformStudy) -> Table:
    rows = [{"key": f"s{i + 1}", "pose": c.name, "height": c.height,
             "pod_length_min": float(c.pod_lengths.min()),
             "pod_length_max": float(c.pod_lengths.max()), "status": c.status,
             "computed": c.computed} for i, c in enumerate(study.coverage)]
    low, high = study.pods.length_range
    return _table("coverage", "Pod-table coverage of every pose of the study: tested range "
                  f"{low:.6g}-{high:.6g} m; 'outside the tested pod range' is not computed, "
                  "'extrapolated' uses the pod table's law continued beyond its end rows",
                  {"key": "text", "pose": "text", "height": "m", "pod_length_min": "m",
                   "pod_length_max": "m", "status": "text", "computed": "text"}, rows)


def _with_other_damping(table: Table, study: PlatformStudy) -> Table:
    """``vibration_ranges`` with the damping model and, when computed, the other model's
    min / max peaks over configurations (``<dof>_min_other`` / ``<dof>_max_other``) at the end.
    """
    comparison = study.damping_comparison
    units = {**table.units, "damping": "text", "other_damping": "text"}
    rows = []
    for o, row in enumerate(table.rows):
        more: dict[str, Any] = {"damping": study.settings.damping,
                                "other_damping": None if comparison is None
                                else comparison.other}
        for d, dof in enumerate(DOFS):
            units[f"{dof}_min_other"] = units[f"{dof}_max_other"] = DOF_UNITS[d]
            peaks = None if comparison is None else comparison.peak_other[:, o, d]
            more[f"{dof}_min_other"] = None if peaks is None else peaks.min()
            more[f"{dof}_max_other"] = None if peaks is None else peaks.max()
        rows.append({**row, **more})
    display = {c.name: _show_as(c.header, c.display_unit, c.scale, c.format)
               for c in table.columns}
    return _table(table.name, table.title, units, rows, display)


def platform_tables(study: PlatformStudy) -> dict[str, Table]:
    """The tables of :data:`TABLES`, built from the study (rounded, keyed rows)."""
    tables = [
        _pods_table(study), _natural_table(study), _modes_table(study),
        _map_table("frequency_map_height", "Natural frequencies by mode label over platform "
                   "height and moving mass (centre X = Y = 0, no rotation)",
                   study.height_map, ("mass", "z"), "mz"),
        _map_table("frequency_map_payload", "Natural frequencies by mode label over moving "
                   "mass at fixed heights", study.payload_map, ("mass", "z"), "mz"),
        _map_table("frequency_map_xy", "Natural frequencies by mode label over the x-y "
                   f"stroke at {study.settings.workspace.xy_mass:g} kg (NaN: pose outside "
                   "the workspace, see status)", study.xy_map, ("x", "y", "z"), "xyz"),
    ]
    if study.harmonic is not None:
        tables += [_harmonic_peaks_table(study), _harmonic_response_table(study)]
    if study.milling is not None:
        safe, bands = _safe_tables(study)
        tables += [
            _resonance_table(study),
            _ranges_table(study, "resonance_ranges", "Table 5 analogue: tooth-passing "
                          "frequencies at which each DOF resonates (k f = f_r), min / max over "
                          "configurations", study.milling.frequency_ranges, ("Hz",) * 6),
            _with_other_damping(_ranges_table(
                study, "vibration_ranges", "Table 6 analogue: largest amplitude over "
                "spindle speed, min / max over configurations",
                study.milling.vibration_ranges, DOF_UNITS, _vibration_extra(study)), study),
            safe, bands, _chatter_table(study)]
    tables += [_comparison_table(study), _coverage_table(study)]
    return {table.name: table for table in tables}
