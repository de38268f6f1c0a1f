"""The platform report's prose: the comparison paragraphs and settings text."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from hexvib.model import DOFS
from hexvib.report.figures import distinct_cuts
from hexvib.study import PlatformStudy
from modalid.units import PER_MICRO, PER_MM


def pct(value: float) -> str:
    """A ratio minus one as a signed percentage, ``0.012 -> "+1.2 %"``."""
    return f"{value * 100:+.1f} %"


def span(values: Sequence[float], fmt: str = ".3g") -> str:
    """``"low–high"`` of the finite values in ``fmt`` (one number when both print alike)."""
    finite = [v for v in values if math.isfinite(v)]
    if not finite:
        return "none"
    low, high = f"{min(finite):{fmt}}", f"{max(finite):{fmt}}"
    return low if low == high else f"{low}–{high}"


def largest_deviation(rows: Sequence[Any], quantities: Sequence[str]) -> float:
    """Largest ``ours / paper - 1`` (by magnitude) of the comparison rows of ``quantities``."""
    values = [r.deviation for r in rows if r.quantity in quantities and math.isfinite(r.ours)]
    return max(values, key=abs) if values else float("nan")


def rpm_range(study: PlatformStudy) -> str:
    """The study's spindle-speed range as text, ``"200–20000 rpm"``."""
    low, high, _ = study.settings.milling.rpm
    return f"{low:g}–{high:g} rpm"


def _mass_pairs(study: PlatformStudy) -> list[tuple[int, int]]:
    """(light, heavy) configuration numbers at equal height."""
    pairs = []
    for light in study.configurations:
        for heavy in study.configurations:
            if np.isclose(light.height, heavy.height) and heavy.mass > light.mass:
                pairs.append((light.number, heavy.number))
    return pairs


def table3_text(study: PlatformStudy) -> str:
    """The report paragraph comparing natural frequencies with the paper's Table 3."""
    rows = study.comparison_of(3)
    lateral = largest_deviation(rows, ("along x", "along y"))
    vertical = largest_deviation(rows, ("around z",))
    torsion = largest_deviation(rows, ("along z",))
    tilt = largest_deviation(rows, ("around x", "around y"))
    paper = {(r.case, r.quantity): r.paper for r in rows}
    pairs = _mass_pairs(study)

    def mass_ratio(quantity: str) -> str:
        keys = [((f"configuration {a}", quantity), (f"configuration {b}", quantity))
                for a, b in pairs]
        return span([paper[a] / paper[b] for a, b in keys if a in paper and b in paper],
                     ".2f")

    tilt_split = span([abs(paper[(c, "around y")] / paper[(c, "around x")] - 1) * 100
                        for c, q in paper if q == "around x"], ".1f")
    masses = sorted({c.mass for c in study.configurations}) or [float("nan")]
    return (
        "Rows are matched to modes by label (dominant kinetic energy), not by position in the "
        "sorted list. The lateral (x, y) and vertical (z) modes do not depend on the platform "
        "inertia, which the paper does not give: they are the independent check of geometry, "
        f"pod table and model, and deviate from the paper's analytical row by at most "
        f"{pct(lateral)} (lateral) and {pct(vertical)} (vertical). The torsion and tilt rows "
        "depend on the inertia; the default inertia (docs/hexvib_inertia.md) was fitted to "
        f"them with the paper's Table 1 pods, so their agreement ({pct(torsion)} torsion, "
        f"{pct(tilt)} tilt) checks consistency — one inertia per mass explains all three "
        "heights — not the inertia itself. The paper's x and y tilt rows differ from each "
        f"other by {tilt_split} %, more than a 3-fold symmetric platform allows.\n\n"
        "Cannot be reproduced as printed: the rows labelled \"along z\" and \"around z\" are "
        f"swapped. Going from {masses[0]:g} to {masses[-1]:g} kg at fixed height, the row "
        f"printed \"along z\" falls by {mass_ratio('along z')} (a rotation: the inertia "
        f"ratio) and the row printed \"around z\" by {mass_ratio('around z')} "
        f"(√({masses[-1]:g}/{masses[0]:g}) = {math.sqrt(masses[-1] / masses[0]):.2f}, a "
        "translation), so the former is the torsion about z and the latter the vertical mode; "
        "they are compared that way here (docs/hexvib_table3.md).")


def table4_text(study: PlatformStudy) -> str:
    """The report paragraph comparing the Section 4 response with the paper's Table 4."""
    assert study.harmonic is not None  # called only when the study has it
    harmonic = study.harmonic
    rows = {(r.quantity, r.statistic): r for r in study.comparison_of(4)}
    lateral_grid = [rows[("u_x", s)].ours for s in ("min", "max")]
    lateral_paper = [rows[("u_x", s)].paper for s in ("min", "max")]
    vertical_grid = [rows[("u_z", s)].ours for s in ("min", "max")]
    resolved = harmonic.peak[:, 0]
    amplification = float(np.max(resolved / np.where(harmonic.peak_grid[:, 0] > 0,
                                                     harmonic.peak_grid[:, 0], np.nan)))
    torsion = float(np.max(harmonic.peak[:, 5]))
    static = abs(float(harmonic.static[0]))
    torsion_text = ("a force at the platform centre excites no torsion here (our θz is zero "
                    "to round-off)" if torsion == 0 else
                    f"our torsion reaches only {torsion:.3g} rad")
    return (
        "Units: Table 4 is printed \"in mm\" but must be in metres (radians for rotations, as "
        f"Table 6 states). Read in mm its x range would be {lateral_paper[1] * PER_MM:.3g} µm at "
        f"most, less than the static deflection under the same load ({static * PER_MICRO:.3g} µm "
        "along x), which any amplitude spectrum exceeds near 0 Hz.\n\n"
        f"Agrees: read in metres, our largest lateral amplitudes on the paper's "
        f"{harmonic.case.f_step:g} Hz grid are {span(lateral_grid)} m against the paper's "
        f"{span(lateral_paper)} m ({pct(rows[('u_x', 'min')].deviation)} / "
        f"{pct(rows[('u_x', 'max')].deviation)}); vertical {span(vertical_grid)} m against "
        f"{span([rows[('u_z', s)].paper for s in ('min', 'max')])} m.\n\n"
        "Cannot be reproduced: (1) the paper's values are limited by its frequency grid. With "
        "the pods' light damping the half-power bandwidth of the lateral mode is a fraction "
        "of a Hz; resolving it (41 points across each mode) gives lateral peaks of "
        f"{span(list(resolved))} m, up to {amplification:.1f} times what a 1 Hz grid samples. "
        f"(2) The rotation columns: {torsion_text}, while the paper reports one, so its load "
        "point (the r of eq. 9) is not the centre; our tilts come from the lateral modes' "
        "pendulum motion and are larger than the paper's.")


def table5_text(study: PlatformStudy) -> str:
    """The report paragraph comparing resonance frequencies with the paper's Table 5."""
    assert study.milling is not None  # called only when the study has it
    rows = {(r.quantity, r.statistic): r for r in study.comparison_of(5)}
    lateral = [float(m.frequency_of("x")) for m in study.modes]
    cuts = study.milling.conditions
    even_only = all(abs(c.radial_depth - c.diameter) < 1e-12 and c.n_teeth % 2 == 1
                    for c in cuts)
    parity = (" At full immersion with three teeth, Fz and the torque Tc ripple at twice the "
              "tooth frequency (only even harmonics), so uz and θz resonate at 2f = f_n: their "
              "resonant tooth frequencies are half the mode frequencies." if even_only else "")
    return (
        "Ours: tooth-passing frequencies f with k f = f_r (k = 1, 2, ...) inside "
        f"{rpm_range(study)} whose modal peak in a DOF reaches "
        f"{study.milling.resonance_threshold * 100:g} % of that DOF's largest.\n\n"
        "Agrees: the x / y range is set by the lateral modes, "
        f"{span(lateral, '.1f')} Hz at k = 1 over the configurations (paper "
        f"{rows[('u_x', 'min')].paper:g}–{rows[('u_x', 'max')].paper:g} Hz); the lowest values "
        "come from the upmost, heaviest configuration and the highest from the bottommost, "
        "lightest; the ranges do not depend on the cut (force magnitude does not move "
        "resonances).\n\n"
        "Cannot be reproduced: the paper's z and rotation rows ("
        f"{rows[('u_z', 'min')].paper:g}–{rows[('u_z', 'max')].paper:g}, "
        f"{min(rows[(d, 'min')].paper for d in DOFS[3:]):g}–"
        f"{max(rows[(d, 'max')].paper for d in DOFS[3:]):g} Hz) are "
        "neither the natural frequencies of its own Table 3 nor anything a k f = f_n rule "
        "gives, so the way they were read off (peaks of ODE45 runs, Figs 11–12) is unknown. Our "
        "minima are resonances of higher harmonics (k f = f_r with k > 1 at low spindle "
        f"speeds), which the paper's ranges do not list.{parity}")


def table6_text(study: PlatformStudy) -> str:
    """The report paragraph comparing vibration ranges with the paper's Table 6."""
    assert study.milling is not None  # called only when the study has it
    milling = study.milling
    ops = milling.operations
    ranges = milling.vibration_ranges
    text = []
    if "roughing-up" in ops and "finishing-up" in ops:
        rough = milling.conditions[ops.index("roughing-up")]
        finish = milling.conditions[ops.index("finishing-up")]
        ratio = ranges[ops.index("roughing-up")] / ranges[ops.index("finishing-up")]
        finite = ratio[np.isfinite(ratio)]
        text.append(f"roughing / finishing = {span(list(finite), '.4g')} in every DOF (the "
                    f"chip-load ratio ({rough.axial_depth * PER_MM:g} × "
                    f"{rough.feed_per_tooth * PER_MM:g}) / ({finish.axial_depth * PER_MM:g} × "
                    f"{finish.feed_per_tooth * PER_MM:g}) = "
                    f"{rough.chip_load / finish.chip_load:.4g}; paper 4.4–10)")
    worst = milling.sweep.amplitude[:, :, 0].max(axis=(1, 2))
    high, low = int(np.argmax(worst)), int(np.argmin(worst))
    text.append(f"the largest lateral vibration at configuration "
                f"{study.configurations[high].number} ({study.configurations[high].label}), the "
                f"smallest at configuration {study.configurations[low].number} "
                f"({study.configurations[low].label})")
    same = ""
    if "roughing-up" in ops and "roughing-down" in ops:
        up, down = ranges[ops.index("roughing-up")], ranges[ops.index("roughing-down")]
        difference = float(np.nanmax(np.abs(up - down) / np.maximum(np.abs(up), 1e-300)))
        if difference < 1e-9:
            same = (" With a_e = D (the paper's presets) up and down milling are the same cut "
                    "in eqs 13-20, so ours are equal, while the paper lists different ranges; "
                    "its engagement or sign choice is not stated.")
    zeta = float(np.min(study.milling.sweep.zeta))
    offset = max(float(np.linalg.norm(d.tool_point)) for d in study.dynamics)
    return (
        "Agrees: " + "; ".join(text) + "; translations x, y dominate z by orders of "
        "magnitude.\n\n"
        "Cannot be reproduced: (1) every amplitude is proportional to the cutting coefficients "
        "K_t, K_r, K_a, which the paper does not report (ours: Ti6Al4V from Budak, Altintas & "
        "Armarego 1996, for an assumed tool, docs/milling.md). (2) Our steady-state peaks carry "
        f"the full resonant amplification 1/(2ζ) (ζ down to {zeta:.2g}); an ODE45 run stopped "
        "before the transient has built up, as the paper's seem to be, gives much less; off "
        "resonance ours are far below the paper's minima." + same + " (3) The load point: "
        "eq. 10's r × F_mac is applied at the tool point (default the moving mass's centre, up "
        f"to {offset * PER_MM:.0f} mm above the platform centre here), which couples x / y "
        "forces into tilts.")


def safe_text(study: PlatformStudy, safe_rows: Sequence[Mapping[str, Any]]) -> str:
    """The report paragraph on the safe-operation map (``safe_rows``: the safe_map rows)."""
    assert study.milling is not None  # called only when the study has it
    milling = study.milling
    limit = milling.safe_map.limit
    parts = []
    distinct = [milling.operations[o] for o in distinct_cuts(study)]
    for operation in distinct:
        rows = [r for r in safe_rows if r["operation"] == operation]
        share = [r["safe_fraction_forced"] for r in rows]
        above = [r["safe_above"] for r in rows if r["safe_above"] is not None]
        parts.append(f"{operation}: {span([s * 100 for s in share], '.0f')}"
                     f" % of the speed range safe" + (
                         f", and every speed above {max(above):.0f} rpm in every configuration"
                         if len(above) == len(rows) else ""))
    text = (f"For an amplitude limit of {limit * PER_MICRO:g} µm on every translation, forced "
            "vibration alone leaves " + "; ".join(parts) + ". Unsafe bands sit around the "
            "resonance speeds n = 60 f_r / (k Z); above the highest resonance "
            "(n > 60 f_max / Z) the response falls as 1/n², so high spindle speeds are the "
            "safe band everywhere, and the upper positions, whose modes are lowest, reach it "
            "first — the computed form of the paper's Section 7 advice.")
    if len(distinct) < len(milling.operations):
        text += (" Cuts whose vibration equals an earlier cut's (down milling = up milling at "
                 "a_e = D) are not repeated in the figure and tables.")
    critical = milling.critical_depth
    if critical is not None:
        depths = sorted({c.axial_depth for c in milling.conditions})
        text += ("\n\nChatter (beyond the paper): the absolute stable depth at the tool point "
                 f"is {span(list(critical.ravel() * PER_MM), '.3g')} mm against cuts of "
                 f"{', '.join(f'{d * PER_MM:g}' for d in depths)} mm, so with the pods' damping "
                 "alone the table would let the cuts chatter except in the lobe pockets. This "
                 "reflects the pod table's damping, not a measured machine (rigid tool assumed).")
    return text


def settings_text(study: PlatformStudy) -> dict[str, str]:
    """The study settings as short texts for the provenance block."""
    described = study.settings.describe()
    grid, case, cut = described["workspace"], described["harmonic"], described["milling"]
    configurations = "; ".join(f"{c['number']}: {c['label']} (Z {c['height_m'] * PER_MM:g} mm)"
                               for c in described["configurations"])

    def mm(values: Sequence[float]) -> str:
        return ", ".join(f"{v * PER_MM:g}" for v in values)

    return {
        "configurations": configurations,
        "height map": f"Z = {mm(grid['heights_m'])} mm x {grid['masses_kg']} kg",
        "payload map": f"{len(grid['payload_masses_kg'])} masses "
                       f"{min(grid['payload_masses_kg']):g}-{max(grid['payload_masses_kg']):g}"
                       f" kg at Z = {mm(grid['payload_heights_m'])} mm",
        "x-y map": f"{len(grid['xy_m'])} x {len(grid['xy_m'])} points over "
                   f"{min(grid['xy_m']) * PER_MM:g}..{max(grid['xy_m']) * PER_MM:g} mm at Z = "
                   f"{mm(grid['xy_heights_m'])} mm, {grid['xy_mass_kg']:g} kg",
        "harmonic case": f"F = {case['force_N']} N, M = {case['moment_Nm']} N m at "
                         f"{mm(case['point_m'])} mm in {{P}}; pose {mm(case['position_m'])} mm;"
                         f" {case['mass_kg']:g} kg; {case['f_min_Hz']:g}-{case['f_max_Hz']:g} Hz"
                         f" step {case['f_step_Hz']:g} Hz + {case['resonance_points']} points "
                         "per mode",
        "milling": f"{', '.join(cut['operations'])}; {cut['rpm_from_to_step'][0]:g}-"
                   f"{cut['rpm_from_to_step'][1]:g} rpm step {cut['rpm_from_to_step'][2]:g} "
                   "+ resonance speeds; limit "
                   f"{cut['amplitude_limit_m'] * PER_MICRO:g} µm; chatter {cut['chatter']}",
        "cutting coefficients": "no milling study" if study.milling is None else
                                study.milling.conditions[0].coefficients.source,
        "inertia": "; ".join(dict.fromkeys(described["inertia"])),
        "mass form": described["mass_form"],
        "fast": str(described["fast"]),
    }


