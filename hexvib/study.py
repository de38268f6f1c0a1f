"""The platform study of the main job: modes, maps, Section 4 response, milling and the paper.

:func:`run_platform_study` takes a pod table (identified by ``modalid`` or the paper's Table 1)
and computes everything the platform report shows, with no plotting and no file output:

1. **Modes** at Table 2's configurations (:func:`hexvib.modal.modal_analysis`: ``f_n``,
   ``zeta``, labels by kinetic energy, mode shapes).
2. **Frequency maps** (:func:`hexvib.sweep.sweep_workspace`): natural frequencies over the
   height stroke for the two payloads, over the payload mass at three heights, and over the
   x-y stroke at three heights (poses outside the workspace stay NaN with a status code).
3. **Section 4 harmonic case**: ``F = [500, 500, 500]`` N at the ``{P}`` origin, zero moment,
   upmost pose, 40.6 kg, 10-1000 Hz. The receptance (an :class:`modalid.frf.FRF`) is evaluated
   on the paper's 1 Hz grid **plus** 41 points across every mode's half-power band (the pods
   give ``zeta ~ 1e-3``: bandwidths of a fraction of a Hz, which a 1 Hz grid steps over), each
   frequency rounded to 6 significant digits so that UFF 58's uneven abscissa (written with 6
   digits) keeps every line distinct. The same load on all Table 2 configurations gives the
   Table 4 analogue, both on the paper's 1 Hz grid (how the paper's values behave) and with
   the resolved peaks. A DOF the load does not excite (its amplitude below 1e-10 of the
   largest, round-off) is given amplitude 0 and no peak frequency.
4. **Milling** (:mod:`hexvib.spindle`, :mod:`hexvib.resonances`, :mod:`hexvib.safemap`): the
   four cuts over 200-20000 rpm (plus every resonance speed), the resonance table (Table 5
   analogue), vibration ranges (Table 6 analogue), chatter limits at the tool point and the
   safe-operation map for an amplitude limit.
5. **Comparison** with the paper's Tables 3-6 (:data:`PAPER_TABLES`, copied from the paper
   into ``hexvib/data/paper_tables.csv`` with a source column): paper value, ours, deviation.

Row matching (docs/hexvib_table3.md). Table 3's rows are matched to modes by label, not by
position: "along x / y" -> ``x`` / ``y``, "around x / y" -> ``tilt_x`` / ``tilt_y``, and the two
rows the paper swaps: "along z" -> ``torsion_z`` and "around z" -> ``z`` (mass scaling shows
the row printed "along z" is a rotation and the one printed "around z" a translation). Tables
4-6 are per platform DOF (:data:`hexvib.model.DOFS`); Table 4 is read in metres and radians, not
the printed mm (docs/hexvib_table3.md).

Pod-table coverage. A campaign need not test the whole stroke. Every pose of the study is
checked against the pod table's tested range first (:class:`PoseCoverage`): a configuration
or the harmonic case with a pod outside it is **not computed** and listed in
:attr:`PlatformStudy.coverage` as "outside the tested pod range", as the frequency maps mark
such poses with status 2; the milling study runs on the configurations that are computed
(none left: no milling study). With ``extrapolate=True`` (``--extrapolate``) they are computed
by the pod table's law continued beyond its end rows (:mod:`modalid.podtable`) and marked
"extrapolated" (and in each map's ``extrapolated`` mask). A constant one-row table
(``--constant-pods``) holds at every length: its poses are computed and marked extrapolated.
A pose outside the geometry's workspace is listed as such and not computed either.
:attr:`PlatformStudy.complete` tells whether everything asked for was computed.

``fast=True`` (tests) steps the spindle speed by 25 rpm instead of 1 rpm; the resonance speeds
and their half-power points are still added, so no peak is missed; everything else is the
same.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from importlib import resources
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hexvib.chatter import StabilityLobes
from hexvib.configurations import PAPER_CONFIGURATIONS, PAPER_OPERATIONS, TableConfiguration
from hexvib.damping import DampingModel
from hexvib.damping_compare import DampingComparison, compare_damping
from hexvib.dynamics import PlatformDynamics
from hexvib.errors import HexvibError
from hexvib.geometry import HexapodGeometry
from hexvib.inertia import MassForm, PlatformInertia
from hexvib.kinematics import pod_kinematics
from hexvib.milling import MillingCondition, paper_condition
from hexvib.modal import ModalResult, modal_analysis
from hexvib.model import DOFS, PlatformModel
from hexvib.pose import Pose
from hexvib.resonances import ResonanceTable, resonance_table
from hexvib.response import harmonic_response, load_matrix
from hexvib.safemap import SafeOperationMap, chatter_limits, safe_operation_map
from hexvib.spindle import SpindleSweep, sweep_spindle_speed
from hexvib.sweep import FrequencyMap, sweep_workspace
from hexvib.uncertainty import frequency_uncertainty
from modalid.frf import FRF
from modalid.podtable import PodTable
from modalid.units import PER_MM

__all__ = [
    "COVERAGE_STATUS",
    "DEFAULT_AMPLITUDE_LIMIT",
    "PAPER_TABLES",
    "TABLE3_ROWS",
    "ComparisonRow",
    "HarmonicCase",
    "HarmonicStudy",
    "MillingSettings",
    "MillingStudy",
    "PaperValue",
    "PlatformStudy",
    "PoseCoverage",
    "Progress",
    "Ready",
    "StudySettings",
    "WorkspaceGrid",
    "run_platform_study",
]

DEFAULT_AMPLITUDE_LIMIT = 10e-6
"""Default allowed translation amplitude of the safe map [m] (as ``hexvib map --limit``)."""

TABLE3_ROWS: Mapping[str, str] = MappingProxyType({
    "along x": "x", "along y": "y", "along z": "torsion_z",
    "around x": "tilt_x", "around y": "tilt_y", "around z": "z",
})
"""Paper Table 3 row label -> hexvib mode label (module notes)."""

_FAST_RPM_STEP = 25.0
_ROUND_OFF = 1e-10  # amplitudes below this share of the largest are an unexcited DOF's noise

Progress = Callable[[str, int, int], None]
"""``progress(stage, done, total)``, called as long stages advance."""

Ready = Callable[[str, Mapping[str, Any]], None]
"""``ready(stage, parts)``, called with a stage's results as soon as they exist."""


def _floats(values: Sequence[float] | NDArray[np.float64]) -> tuple[float, ...]:
    return tuple(float(v) for v in values)


# -- the paper's values -------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class PaperValue:
    """One value of the paper's Tables 3-6.

    Parameters
    ----------
    table : int
        Table number (3-6).
    case : str
        ``"configuration <n>"`` (Table 3), a cut such as ``"roughing-up"`` (Table 6) or the
        set of configurations the range covers (Tables 4, 5).
    quantity : str
        Row label as printed (Table 3) or platform DOF (Tables 4-6).
    statistic : str
        ``"value"`` (Table 3) or ``"min"`` / ``"max"`` of a range.
    analytical : float
        The paper's analytical value in ``unit``.
    fem : float or None
        The paper's FEM value in ``unit`` (Tables 3, 4).
    unit : str
        SI unit of the values.
    source : str
        Where it comes from.
    """

    table: int
    case: str
    quantity: str
    statistic: str
    analytical: float
    fem: float | None
    unit: str
    source: str


def _load_paper_tables() -> tuple[PaperValue, ...]:
    text = resources.files("hexvib").joinpath("data/paper_tables.csv").read_text("utf-8")
    lines = [line for line in io.StringIO(text) if not line.startswith("#")]
    return tuple(
        PaperValue(int(row["table"]), row["case"], row["quantity"], row["statistic"],
                   float(row["analytical"]), float(row["fem"]) if row["fem"] else None,
                   row["unit"], row["source"])
        for row in csv.DictReader(lines)
    )


PAPER_TABLES: tuple[PaperValue, ...] = _load_paper_tables()
"""The paper's Tables 3-6 (``hexvib/data/paper_tables.csv``)."""


# -- pod-table coverage ---------------------------------------------------------------------
COVERAGE_STATUS = ("tested", "extrapolated", "outside the tested pod range",
                   "outside the workspace")
"""Values of :attr:`PoseCoverage.status`; the first two are computed."""


@dataclass(frozen=True, slots=True)
class PoseCoverage:
    """How the pod table covers one pose of the study.

    Parameters
    ----------
    name : str
        ``"configuration <n> (<label>)"`` or ``"Section 4 harmonic case"``.
    height : float
        Height ``Z`` of the ``{P}`` origin [m].
    pod_lengths : ndarray, shape (6,)
        Pod lengths at the pose [m].
    status : str
        One of :data:`COVERAGE_STATUS`: all pods within the tested range; some extrapolated;
        some outside it (not computed); a pod outside the geometry's length range (not
        computed).
    """

    name: str
    height: float
    pod_lengths: NDArray[np.float64]
    status: str

    def __post_init__(self) -> None:
        if self.status not in COVERAGE_STATUS:
            raise ValueError(f"unknown coverage status {self.status!r}")
        object.__setattr__(self, "pod_lengths", _frozen(np.array(self.pod_lengths, dtype=float)))

    @property
    def computed(self) -> bool:
        """Whether the study computed this pose (tested or extrapolated)."""
        return self.status in COVERAGE_STATUS[:2]

    def describe(self, pods: PodTable) -> str:
        """One line for reports and logs: what, where, which pod lengths, and what to do."""
        low, high = float(self.pod_lengths.min()) * PER_MM, float(self.pod_lengths.max()) * PER_MM
        lengths = f"{low:.2f}" if f"{low:.2f}" == f"{high:.2f}" else f"{low:.2f}-{high:.2f}"
        text = (f"{self.name}: Z {self.height * PER_MM:.0f} mm, pod lengths {lengths} mm, "
                f"tested range {pods.range_text}: {self.status}")
        if self.status == "outside the tested pod range":
            text += (", not computed (pass --constant-pods to use the one-row table at every "
                     "length)" if pods.n_rows == 1 else
                     ", not computed (pass --extrapolate to extrapolate by the pod table's law)")
        elif self.status == "outside the workspace":
            text += ", not computed"
        elif self.status == "extrapolated":
            text += (" (constant K_T, C_T)" if pods.is_constant else
                     f" ({'1/K_T' if pods.interpolation == 'compliance' else 'K_T'} and C_T "
                     "continued linearly beyond the end rows)")
        return text


def _coverage(name: str, geometry: HexapodGeometry, pose: Pose, pods: PodTable,
              allow: bool) -> PoseCoverage:
    lengths = np.asarray(pod_kinematics(geometry, pose).pod_lengths, dtype=float)
    low, high = geometry.pod_length_range
    if np.any((lengths < low) | (lengths > high)):
        status = "outside the workspace"
    elif np.any(pods.outside(lengths)):
        status = "extrapolated" if allow else "outside the tested pod range"
    else:
        status = "tested"
    return PoseCoverage(name, float(pose.position[2]), lengths, status)


# -- settings ------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class WorkspaceGrid:
    """Poses and payloads of the frequency maps (all SI).

    Parameters
    ----------
    heights : tuple of float
        Heights ``Z`` of the ``{P}`` origin for the height map [m] (default 12 over the
        710-930 mm stroke).
    masses : tuple of float
        Moving masses of the height map [kg] (default the two payloads of Table 2).
    payload_masses : tuple of float
        Moving masses of the payload map [kg] (default 11 from 40.6 to 90.6 kg).
    payload_heights : tuple of float
        Heights of the payload map [m] (default Table 2's 710 / 820 / 930 mm).
    xy : tuple of float
        ``X`` and ``Y`` values of the x-y map [m] (default 27 over the +-130 mm stroke).
    xy_heights : tuple of float
        Heights of the x-y map [m] (default 750 / 820 / 890 mm: at 710 and 930 mm only the
        centre is reachable, the pods being at their length limits).
    xy_mass : float
        Moving mass of the x-y map [kg].
    """

    heights: tuple[float, ...] = _floats(np.linspace(0.710, 0.930, 12))
    masses: tuple[float, ...] = (40.6, 90.6)
    payload_masses: tuple[float, ...] = _floats(np.linspace(40.6, 90.6, 11))
    payload_heights: tuple[float, ...] = (0.710, 0.820, 0.930)
    xy: tuple[float, ...] = _floats(np.linspace(-0.130, 0.130, 27))
    xy_heights: tuple[float, ...] = (0.750, 0.820, 0.890)
    xy_mass: float = 40.6


@dataclass(frozen=True, slots=True)
class HarmonicCase:
    """The harmonic load case (paper Section 4 by default).

    Parameters
    ----------
    position : tuple of float
        ``{P}`` origin in ``{W}`` [m] (upmost pose: Z = 930 mm).
    angles : tuple of float
        ``R = Rz Ry Rx`` angles [rad].
    mass : float
        Moving mass [kg] (no payload: 40.6 kg).
    force : tuple of float
        Force amplitude in ``{P}`` [N].
    moment : tuple of float
        Moment amplitude in ``{P}`` [N m].
    point : tuple of float
        Force point in ``{P}`` [m] (the ``{P}`` origin).
    f_min, f_max, f_step : float
        The uniform frequency grid [Hz] (the paper's 10-1000 Hz; 1 Hz).
    resonance_points : int
        Points added across each mode (odd: one lands on the damped natural frequency).
    resonance_span : float
        Half-width of those points, in ``zeta_r f_r`` (half-power half-widths).
    """

    position: tuple[float, float, float] = (0.0, 0.0, 0.930)
    angles: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mass: float = 40.6
    force: tuple[float, float, float] = (500.0, 500.0, 500.0)
    moment: tuple[float, float, float] = (0.0, 0.0, 0.0)
    point: tuple[float, float, float] = (0.0, 0.0, 0.0)
    f_min: float = 10.0
    f_max: float = 1000.0
    f_step: float = 1.0
    resonance_points: int = 41
    resonance_span: float = 8.0

    @property
    def load(self) -> NDArray[np.float64]:
        """``[F; M]`` (6,) in ``{P}`` [N, N m]."""
        return np.array([*self.force, *self.moment], dtype=float)

    @property
    def uniform_grid(self) -> NDArray[np.float64]:
        """The uniform frequency grid [Hz]."""
        count = math.floor((self.f_max - self.f_min) / self.f_step + 1e-9) + 1
        return self.f_min + self.f_step * np.arange(count, dtype=np.float64)


@dataclass(frozen=True, slots=True)
class MillingSettings:
    """The milling study (paper Sections 5-7).

    Parameters
    ----------
    operations : tuple of (str, str)
        ``(operation, direction)`` of each cut (default the paper's four).
    rpm : (float, float, float)
        Spindle speeds ``(from, to, step)`` [rpm]; resonance speeds are added.
    amplitude_limit : float
        Allowed translation amplitude of the safe map [m].
    rotation_limit : float or None
        Allowed rotation amplitude [rad] (None: not checked).
    chatter : bool
        Compute the chatter limits at the tool point.
    tool_point : tuple of float or None
        Tool point in ``{P}`` [m] (None: the moving mass's centre).
    resonance_threshold : float
        A resonance "excites" a DOF when its modal peak is at least this share of the DOF's
        largest modal peak (Table 5 analogue) [1].
    """

    operations: tuple[tuple[str, str], ...] = PAPER_OPERATIONS
    rpm: tuple[float, float, float] = (200.0, 20000.0, 1.0)
    amplitude_limit: float = DEFAULT_AMPLITUDE_LIMIT
    rotation_limit: float | None = None
    chatter: bool = True
    tool_point: tuple[float, float, float] | None = None
    resonance_threshold: float = 0.05

    def conditions(self) -> tuple[MillingCondition, ...]:
        """The cuts (paper presets, :func:`hexvib.milling.paper_condition`)."""
        return tuple(paper_condition(op, direction) for op, direction in self.operations)


@dataclass(frozen=True, slots=True)
class StudySettings:
    """Everything :func:`run_platform_study` computes, and how.

    Parameters
    ----------
    configurations : tuple of TableConfiguration
        Poses and masses of the modal and milling studies (default Table 2).
    workspace : WorkspaceGrid
        Frequency-map grids.
    harmonic : HarmonicCase
        The harmonic load case.
    milling : MillingSettings
        The milling study.
    inertia : callable
        ``mass [kg] -> PlatformInertia`` (default
        :meth:`~hexvib.inertia.PlatformInertia.paper_default`).
    mass_form : {"paper", "rigid_body"}
        Form of ``M_V`` (:mod:`hexvib.inertia`; ``"paper"`` reproduces Table 3).
    extrapolate : bool
        Let the pod table extend beyond its tested lengths.
    fast : bool
        Coarser spindle-speed step (module notes), for tests.
    damping : {"viscous", "hysteretic"}
        Damping model (:mod:`hexvib.damping`); the milling study also gives the peak
        amplitudes under the other one (:mod:`hexvib.damping_compare`).
    loss_factor : float, optional
        Hysteretic loss factor of every pod [1] (default ``2 zeta`` of the pod table).
    """

    configurations: tuple[TableConfiguration, ...] = PAPER_CONFIGURATIONS
    workspace: WorkspaceGrid = WorkspaceGrid()
    harmonic: HarmonicCase = HarmonicCase()
    milling: MillingSettings = MillingSettings()
    inertia: Callable[[float], PlatformInertia] = PlatformInertia.paper_default
    mass_form: MassForm = "paper"
    extrapolate: bool = False
    fast: bool = False
    damping: DampingModel = "viscous"
    loss_factor: float | None = None

    def effective(self) -> StudySettings:
        """The settings actually used: ``fast`` applied (spindle-speed step 25 rpm)."""
        if not self.fast:
            return self
        start, stop, step = self.milling.rpm
        milling = replace(self.milling, rpm=(start, stop, max(step, _FAST_RPM_STEP)))
        return replace(self, milling=milling)

    def describe(self) -> dict[str, Any]:
        """Plain description (SI values, units in the key names) for provenance and JSON."""
        settings = self.effective()
        grid, case, cut = settings.workspace, settings.harmonic, settings.milling
        return {
            "configurations": [
                {"number": c.number, "label": c.label, "height_m": c.height, "mass_kg": c.mass}
                for c in settings.configurations],
            "workspace": {
                "heights_m": list(grid.heights), "masses_kg": list(grid.masses),
                "payload_masses_kg": list(grid.payload_masses),
                "payload_heights_m": list(grid.payload_heights), "xy_m": list(grid.xy),
                "xy_heights_m": list(grid.xy_heights), "xy_mass_kg": grid.xy_mass},
            "harmonic": {
                "position_m": list(case.position), "angles_rad": list(case.angles),
                "mass_kg": case.mass, "force_N": list(case.force),
                "moment_Nm": list(case.moment), "point_m": list(case.point),
                "f_min_Hz": case.f_min, "f_max_Hz": case.f_max, "f_step_Hz": case.f_step,
                "resonance_points": case.resonance_points,
                "resonance_span_zeta_f": case.resonance_span},
            "milling": {
                "operations": [f"{op}-{d}" for op, d in cut.operations],
                "rpm_from_to_step": list(cut.rpm), "amplitude_limit_m": cut.amplitude_limit,
                "rotation_limit_rad": cut.rotation_limit, "chatter": cut.chatter,
                "tool_point_m": None if cut.tool_point is None else list(cut.tool_point),
                "resonance_threshold": cut.resonance_threshold},
            "inertia": [settings.inertia(c.mass).description for c in settings.configurations],
            "mass_form": settings.mass_form,
            "extrapolate": settings.extrapolate,
            "fast": self.fast,
            "damping": settings.damping,
            "loss_factor": settings.loss_factor,
        }


# -- results -------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class HarmonicStudy:
    """The harmonic load case and its Table 4 analogue.

    Parameters
    ----------
    case : HarmonicCase
    frf : FRF
        Receptance of the 6 DOFs to the 6 load components in ``{P}`` at the case's pose
        (:func:`hexvib.response.harmonic_response`), on the resolved grid.
    response : ndarray of complex, shape (6, n_freq)
        DOF amplitudes for the case's load on ``frf.freq`` [m, rad].
    f_d : ndarray, shape (6,)
        Damped natural frequencies at the case's pose [Hz].
    static : ndarray, shape (6,)
        Static deflection ``K_V^-1 F_V`` under the case's load at its pose [m, rad].
    configurations : tuple of str
        Labels of the configurations of the peak arrays.
    peak_grid : ndarray, shape (n_config, 6)
        Largest amplitude per DOF on the uniform grid (the paper's way) [m, rad].
    peak : ndarray, shape (n_config, 6)
        Largest amplitude per DOF with the resonances resolved [m, rad].
    peak_frequency : ndarray, shape (n_config, 6)
        Frequency of ``peak`` [Hz]; NaN for a DOF the load does not excite.
    """

    case: HarmonicCase
    frf: FRF
    response: NDArray[np.complex128]
    f_d: NDArray[np.float64]
    static: NDArray[np.float64]
    configurations: tuple[str, ...]
    peak_grid: NDArray[np.float64]
    peak: NDArray[np.float64]
    peak_frequency: NDArray[np.float64]

    @property
    def amplitude(self) -> NDArray[np.float64]:
        """``|response|`` (6, n_freq) [m, rad]."""
        return np.abs(self.response)

    def resonance_of(self, dof: str) -> float:
        """Frequency of the largest response of ``dof`` at the case's pose [Hz]."""
        return float(self.frf.freq[int(np.argmax(self.amplitude[DOFS.index(dof)]))])


@dataclass(frozen=True, slots=True)
class MillingStudy:
    """The milling study over the configurations.

    Parameters
    ----------
    conditions : tuple of MillingCondition
        The cuts (axis ``op``).
    sweep : SpindleSweep
        Vibration over spindle speed (n_config, n_op, 6, n_speed).
    resonances : ResonanceTable
        ``k f = f_r`` rows (Table 5 analogue source).
    frequency_ranges : ndarray, shape (n_op, 6, 2)
        Tooth frequencies at which each DOF resonates, min / max [Hz].
    vibration_ranges : ndarray, shape (n_op, 6, 2)
        Table 6 analogue: min / max over configurations of the largest amplitude [m, rad].
    chatter_limit : ndarray, shape (n_config, n_op, n_speed), or None
        Limiting axial depth at the tool point [m] (inf: no lobe).
    lobes : tuple of tuple of StabilityLobes, or None
        ``lobes[config][op]``.
    safe_map : SafeOperationMap
        Safe spindle speeds for the amplitude limit (and the chatter limit when computed).
    resonance_threshold : float
        Share used for "excites" [1].
    """

    conditions: tuple[MillingCondition, ...]
    sweep: SpindleSweep
    resonances: ResonanceTable
    frequency_ranges: NDArray[np.float64]
    vibration_ranges: NDArray[np.float64]
    chatter_limit: NDArray[np.float64] | None
    lobes: tuple[tuple[StabilityLobes, ...], ...] | None
    safe_map: SafeOperationMap
    resonance_threshold: float

    @property
    def operations(self) -> tuple[str, ...]:
        """Cut labels ``"<operation>-<direction>"``."""
        return self.sweep.operations

    @property
    def critical_depth(self) -> NDArray[np.float64] | None:
        """Absolute stable depth per configuration and cut, (n_config, n_op) [m]."""
        if self.lobes is None:
            return None
        return np.array([[lobe.critical_depth for lobe in row] for row in self.lobes])


@dataclass(frozen=True, slots=True)
class ComparisonRow:
    """Our value next to one of the paper's.

    Parameters
    ----------
    table : int
        Paper table (3-6).
    case, quantity, statistic : str
        As :class:`PaperValue`.
    paper : float
        The paper's analytical value [unit].
    paper_fem : float or None
        The paper's FEM value [unit].
    ours : float
        Our value [unit] (NaN when nothing of ours corresponds).
    unit : str
        SI unit.
    basis : str
        What our value is (for example ``"mode torsion_z"``).
    """

    table: int
    case: str
    quantity: str
    statistic: str
    paper: float
    paper_fem: float | None
    ours: float
    unit: str
    basis: str

    @property
    def deviation(self) -> float:
        """``ours / paper - 1`` [1]."""
        return self.ours / self.paper - 1.0

    @property
    def ratio(self) -> float:
        """``ours / paper`` [1]."""
        return self.ours / self.paper


@dataclass(frozen=True, slots=True)
class PlatformStudy:
    """Everything of the platform study (:func:`run_platform_study`).

    Parameters
    ----------
    settings : StudySettings
        The effective settings (``fast`` applied).
    geometry : HexapodGeometry
    pods : PodTable
        The pod table the study used.
    configurations : tuple of TableConfiguration
        The configurations computed (those of the settings whose pods the table covers, or
        all with ``extrapolate``); the others are in ``coverage``.
    dynamics : tuple of PlatformDynamics
        Model, complex modes and tool point per configuration.
    modes : tuple of ModalResult
        Modes per configuration (one pose each; ``f_n`` [Hz], ``zeta`` [1], ``labels``).
    height_map : FrequencyMap
        Squeezed map over ``mass`` x ``z``.
    payload_map : FrequencyMap
        Squeezed map over ``mass`` x ``z`` (payload grid).
    xy_map : FrequencyMap
        Squeezed map over ``x`` x ``y`` x ``z`` at one mass.
    harmonic : HarmonicStudy or None
        None when the harmonic case's pose is not computed (``coverage``).
    milling : MillingStudy or None
        None when no configuration is computed.
    comparison : tuple of ComparisonRow
        Paper Tables 3-6 against ours (``ours`` NaN where not computed).
    coverage : tuple of PoseCoverage
        Every configuration of the settings, then the harmonic case, with its pod-table
        coverage (module notes).
    damping_comparison : DampingComparison or None
        Milling peak amplitudes under the damping model used and the other one; None when
        there is no milling study or the other model cannot be assembled
        (``damping_comparison_note`` says why).
    damping_comparison_note : str
        Why ``damping_comparison`` is None (empty otherwise).
    f_n_std : tuple of ndarray
        Per configuration, the standard deviations (6,) of ``modes[i].f_n`` [Hz] from the pod
        table's ``k_t_std`` (:mod:`hexvib.uncertainty`; zeros without it).
    """

    settings: StudySettings
    geometry: HexapodGeometry
    pods: PodTable
    configurations: tuple[TableConfiguration, ...]
    dynamics: tuple[PlatformDynamics, ...]
    modes: tuple[ModalResult, ...]
    height_map: FrequencyMap
    payload_map: FrequencyMap
    xy_map: FrequencyMap
    harmonic: HarmonicStudy | None
    milling: MillingStudy | None
    comparison: tuple[ComparisonRow, ...]
    coverage: tuple[PoseCoverage, ...] = ()
    damping_comparison: DampingComparison | None = None
    damping_comparison_note: str = ""
    f_n_std: tuple[NDArray[np.float64], ...] = ()

    @property
    def maps(self) -> tuple[FrequencyMap, ...]:
        """The height, payload and x-y frequency maps."""
        return (self.height_map, self.payload_map, self.xy_map)

    @property
    def not_computed(self) -> tuple[PoseCoverage, ...]:
        """The poses of ``coverage`` the study left out."""
        return tuple(c for c in self.coverage if not c.computed)

    @property
    def extrapolated(self) -> bool:
        """Whether any computed pose or map point used extrapolated pod values."""
        return any(c.status == "extrapolated" for c in self.coverage) or any(
            bool(np.any(m.extrapolated)) for m in self.maps)

    @property
    def complete(self) -> bool:
        """Whether everything asked for was computed (no pose or map point left out for the
        pod table's range; map points outside the geometry's workspace do not count)."""
        return not self.not_computed and not any(bool(np.any(m.outside_pods))
                                                 for m in self.maps)

    def coverage_notes(self) -> tuple[str, ...]:
        """One line per pose left out or extrapolated, and per map with points left out."""
        notes = [c.describe(self.pods) for c in self.coverage if c.status != "tested"]
        names = ("height map", "payload map", "x-y map")
        hint = ("--constant-pods" if self.pods.n_rows == 1 and not self.pods.is_constant
                else "--extrapolate")
        for name, fmap in zip(names, self.maps, strict=True):
            outside = int(np.sum(fmap.outside_pods))
            if outside:
                notes.append(f"{name}: {outside} of {fmap.status.size} points outside the "
                             f"tested pod range {self.pods.range_text}, not computed (pass "
                             f"{hint})")
            extrapolated = int(np.sum(fmap.extrapolated))
            if extrapolated:
                notes.append(f"{name}: {extrapolated} of {fmap.status.size} points "
                             f"extrapolated beyond the tested pod range {self.pods.range_text}")
        return tuple(notes)

    def comparison_of(self, table: int) -> tuple[ComparisonRow, ...]:
        """The comparison rows of one paper table."""
        return tuple(row for row in self.comparison if row.table == table)


# -- computation -----------------------------------------------------------------------------
def _report(progress: Progress | None, stage: str, done: int, total: int) -> None:
    if progress is not None:
        progress(stage, done, total)


def _frozen(array: NDArray[Any]) -> NDArray[Any]:
    array = np.asarray(array)
    array.setflags(write=False)
    return array


def _resolved_grid(uniform: NDArray[np.float64], f_r: NDArray[np.float64],
                   zeta: NDArray[np.float64], case: HarmonicCase) -> NDArray[np.float64]:
    """Uniform grid plus points across each mode, rounded to 6 significant digits."""
    offsets = np.linspace(-case.resonance_span, case.resonance_span, case.resonance_points)
    dense = (f_r[:, None] * (1.0 + zeta[:, None] * offsets[None, :])).ravel()
    dense = dense[(dense >= uniform[0]) & (dense <= uniform[-1])]
    grid = np.concatenate([uniform, dense])
    return np.unique(np.array([float(f"{f:.5e}") for f in grid]))


def _harmonic(settings: StudySettings, geometry: HexapodGeometry, pods: PodTable,
              dynamics: tuple[PlatformDynamics, ...]) -> HarmonicStudy:
    case = settings.harmonic
    model = PlatformModel.at_pose(
        geometry, Pose(np.array(case.position), np.array(case.angles)), pods,
        settings.inertia(case.mass), mass_form=settings.mass_form,
        extrapolate=settings.extrapolate, damping=settings.damping,
        loss_factor=settings.loss_factor)
    pose = PlatformDynamics.from_model(model)
    f_r = pose.f_d
    uniform = case.uniform_grid
    grid = _resolved_grid(uniform, f_r, pose.zeta, case)
    frf = harmonic_response(model, grid, point_p=case.point)
    response = np.einsum("oik,i->ok", frf.values, case.load)
    response[np.abs(response) < _ROUND_OFF * np.abs(response).max()] = 0.0

    peak_grid, peak, peak_freq = [], [], []
    for dyn in dynamics:
        load_v = load_matrix(dyn.model.rotation, case.point) @ case.load
        on_grid = np.abs(dyn.modes.response(uniform, load_v))
        fine = _resolved_grid(uniform, dyn.f_d, dyn.zeta, case)
        resolved = np.abs(dyn.modes.response(fine, load_v))
        unexcited = resolved.max(axis=1) < _ROUND_OFF * resolved.max()
        peak_grid.append(np.where(unexcited, 0.0, on_grid.max(axis=1)))
        peak.append(np.where(unexcited, 0.0, resolved.max(axis=1)))
        peak_freq.append(np.where(unexcited, np.nan, fine[np.argmax(resolved, axis=1)]))
    static = np.linalg.solve(model.stiffness, load_matrix(model.rotation, case.point)
                             @ case.load)
    return HarmonicStudy(
        case=case, frf=frf, response=_frozen(response), f_d=_frozen(f_r),
        static=_frozen(static), configurations=tuple(d.label for d in dynamics),
        peak_grid=_frozen(np.array(peak_grid)), peak=_frozen(np.array(peak)),
        peak_frequency=_frozen(np.array(peak_freq)))


def _milling(settings: StudySettings, dynamics: tuple[PlatformDynamics, ...],
             progress: Progress | None) -> MillingStudy:
    cut = settings.milling
    conditions = cut.conditions()
    sweep = sweep_spindle_speed(
        dynamics, conditions, tuple(cut.rpm),
        progress=None if progress is None else (
            lambda done, total: progress("milling sweep", done, total)))
    table = resonance_table(dynamics, conditions, (cut.rpm[0], cut.rpm[1]))
    chatter = lobes = None
    if cut.chatter:
        _report(progress, "chatter limits", 0, 1)
        chatter, lobes = chatter_limits(dynamics, conditions, sweep.spindle_speed_rpm)
        _report(progress, "chatter limits", 1, 1)
    safe = safe_operation_map(sweep, limit=cut.amplitude_limit,
                              rotation_limit=cut.rotation_limit, chatter_limit=chatter,
                              axial_depth=[c.axial_depth for c in conditions])
    return MillingStudy(
        conditions=conditions, sweep=sweep, resonances=table,
        frequency_ranges=_frozen(table.frequency_ranges(threshold=cut.resonance_threshold)),
        vibration_ranges=_frozen(sweep.vibration_ranges()),
        chatter_limit=None if chatter is None else _frozen(chatter), lobes=lobes,
        safe_map=safe, resonance_threshold=cut.resonance_threshold)


def _comparison(configurations: tuple[TableConfiguration, ...], modes: tuple[ModalResult, ...],
                harmonic: HarmonicStudy | None,
                milling: MillingStudy | None) -> tuple[ComparisonRow, ...]:
    number = {c.number: i for i, c in enumerate(configurations)}
    rows = []
    ops = () if milling is None else milling.operations
    ranges5 = None if milling is None else milling.frequency_ranges
    for value in PAPER_TABLES:
        basis = ""
        ours = float("nan")
        if value.table == 3:
            index = number.get(int(value.case.split()[-1]))
            label = TABLE3_ROWS[value.quantity]
            basis = f"mode {label}"
            if index is not None:
                ours = float(modes[index].frequency_of(label))
        elif value.table == 4:
            d = DOFS.index(value.quantity)
            basis = f"largest |{value.quantity}| on the harmonic case's grid"
            if harmonic is not None:
                column = harmonic.peak_grid[:, d]
                ours = float(column.min() if value.statistic == "min" else column.max())
                basis = f"largest |{value.quantity}| on the {harmonic.case.f_step:g} Hz grid"
        elif value.table == 5:
            d = DOFS.index(value.quantity)
            if ranges5 is None:
                pass
            elif value.statistic == "min":
                ours = float(np.nanmin(ranges5[:, d, 0])) if np.any(
                    np.isfinite(ranges5[:, d, 0])) else float("nan")
            else:
                ours = float(np.nanmax(ranges5[:, d, 1])) if np.any(
                    np.isfinite(ranges5[:, d, 1])) else float("nan")
            basis = f"tooth frequency f with k f = f_r exciting {value.quantity}"
        elif value.table == 6:
            d = DOFS.index(value.quantity)
            basis = f"largest {value.quantity} amplitude over spindle speed"
            if milling is not None and value.case in ops:
                o = ops.index(value.case)
                ours = float(milling.vibration_ranges[o, d, 0 if value.statistic == "min"
                                                      else 1])
        rows.append(ComparisonRow(value.table, value.case, value.quantity, value.statistic,
                                  value.analytical, value.fem, ours, value.unit, basis))
    return tuple(rows)


def run_platform_study(
    pods: PodTable,
    *,
    geometry: HexapodGeometry | None = None,
    settings: StudySettings = StudySettings(),
    progress: Progress | None = None,
    ready: Ready | None = None,
) -> PlatformStudy:
    """Modes, frequency maps, harmonic case, milling study and paper comparison.

    Parameters
    ----------
    pods : PodTable
        ``K_T(L)``, ``C_T(L)`` of the pods (identified, or :meth:`PodTable.paper_table1`).
    geometry : HexapodGeometry, optional
        Default :meth:`HexapodGeometry.paper`.
    settings : StudySettings
        What to compute (module notes).
    progress : callable, optional
        ``progress(stage, done, total)`` with stages ``"modes"``, ``"workspace maps"``,
        ``"harmonic response"``, ``"milling sweep"`` (per configuration), ``"chatter
        limits"``, ``"comparison"``.
    ready : callable, optional
        ``ready(stage, parts)`` as soon as a stage's results exist, before the later stages
        run: ``"modes"`` (``geometry``, ``pods``, ``configurations``, ``modes``), ``"maps"``
        (``height_map``, ``payload_map``, ``xy_map``), ``"harmonic"`` (``harmonic``, when
        computed). The same objects end up in the returned study; the main job starts
        drawing their figures while the milling study runs.

    Returns
    -------
    PlatformStudy

    Raises
    ------
    SingularPoseError
        A configuration is singular. Poses outside the workspace or the pod table's tested
        range are not errors: they are left out and listed in ``coverage`` (module notes).
    """
    geometry = geometry or HexapodGeometry.paper()
    effective = settings.effective()
    allow = effective.extrapolate or pods.is_constant
    requested = tuple(effective.configurations)
    coverage = [_coverage(f"configuration {c.number} ({c.label})", geometry, c.pose, pods, allow)
                for c in requested]
    configurations = tuple(c for c, cov in zip(requested, coverage, strict=True) if cov.computed)
    case = effective.harmonic
    coverage.append(_coverage("Section 4 harmonic case", geometry,
                              Pose(np.array(case.position), np.array(case.angles)), pods, allow))
    n_config = len(configurations)

    dynamics_list, modes_list, spread = [], [], []
    point = None if effective.milling.tool_point is None else np.asarray(
        effective.milling.tool_point, dtype=float)
    for index, configuration in enumerate(configurations):
        model = PlatformModel.at_pose(
            geometry, configuration.pose, pods, effective.inertia(configuration.mass),
            mass_form=effective.mass_form, extrapolate=allow, damping=effective.damping,
            loss_factor=effective.loss_factor)
        modes_list.append(modal_analysis(model))
        spread.append(frequency_uncertainty(model, pods).f_n_std)
        dynamics_list.append(PlatformDynamics.from_model(model, tool_point=point,
                                                         label=configuration.label))
        _report(progress, "modes", index + 1, n_config)
    dynamics, modes = tuple(dynamics_list), tuple(modes_list)
    if ready is not None:
        ready("modes", {"geometry": geometry, "pods": pods, "configurations": configurations,
                        "modes": modes})

    grid = effective.workspace
    options = {"inertia": effective.inertia, "mass_form": effective.mass_form,
               "extrapolate": effective.extrapolate, "damping": effective.damping,
               "loss_factor": effective.loss_factor}
    _report(progress, "workspace maps", 0, 3)
    height_map = sweep_workspace(geometry, pods, z=grid.heights, masses=grid.masses,
                                 **options).squeeze()  # type: ignore[arg-type]
    _report(progress, "workspace maps", 1, 3)
    payload_map = sweep_workspace(geometry, pods, z=grid.payload_heights,
                                  masses=grid.payload_masses,
                                  **options).squeeze()  # type: ignore[arg-type]
    _report(progress, "workspace maps", 2, 3)
    xy_map = sweep_workspace(geometry, pods, x=grid.xy, y=grid.xy, z=grid.xy_heights,
                             masses=[grid.xy_mass], **options).squeeze()  # type: ignore[arg-type]
    _report(progress, "workspace maps", 3, 3)
    if ready is not None:
        ready("maps", {"height_map": height_map, "payload_map": payload_map, "xy_map": xy_map})

    harmonic = None
    if coverage[-1].computed:
        _report(progress, "harmonic response", 0, 1)
        harmonic = _harmonic(replace(effective, extrapolate=allow), geometry, pods, dynamics)
        _report(progress, "harmonic response", 1, 1)
        if ready is not None:
            ready("harmonic", {"harmonic": harmonic})

    milling = _milling(effective, dynamics, progress) if dynamics else None
    damping_comparison, note = None, "no milling study"
    if milling is not None:
        damping_comparison, note = _other_damping(effective, geometry, pods, configurations,
                                                  point, milling)

    comparison = _comparison(configurations, modes, harmonic, milling)
    _report(progress, "comparison", 1, 1)
    return PlatformStudy(
        settings=effective, geometry=geometry, pods=pods, configurations=configurations,
        dynamics=dynamics, modes=modes, height_map=height_map, payload_map=payload_map,
        xy_map=xy_map, harmonic=harmonic, milling=milling, comparison=comparison,
        coverage=tuple(coverage), damping_comparison=damping_comparison,
        damping_comparison_note=note, f_n_std=tuple(spread))


def _other_damping(settings: StudySettings, geometry: HexapodGeometry, pods: PodTable,
                   configurations: tuple[TableConfiguration, ...],
                   point: NDArray[np.float64] | None, milling: MillingStudy
                   ) -> tuple[DampingComparison | None, str]:
    """The milling peaks under the other damping model (:mod:`hexvib.damping_compare`)."""
    other = "viscous" if settings.damping == "hysteretic" else "hysteretic"
    try:
        dynamics = [PlatformDynamics.from_model(PlatformModel.at_pose(
            geometry, c.pose, pods, settings.inertia(c.mass), mass_form=settings.mass_form,
            extrapolate=settings.extrapolate or pods.is_constant, damping=other),
            tool_point=point, label=c.label) for c in configurations]
    except HexvibError as err:
        return None, f"{other} damping not computed: {err}"
    return compare_damping(milling.sweep, settings.damping, dynamics, milling.conditions,
                           tuple(settings.milling.rpm)), ""
