"""Model updating: the platform's unknown inertia fitted to measured platform modes.

The pods (``K_T(L)``), the geometry and the moving mass are known; the inertia is not (the
paper gives none, ``docs/hexvib_inertia.md``). :func:`update_inertia` fits it to natural
frequencies measured in a modal test of the table, at one or several poses and masses, by
least squares (``scipy.optimize.least_squares``). Full description, file schema and the
result for the paper's Table 3: ``docs/hexvib_updating.md``.

Parameters, per moving mass ``m`` in the measurements (an axisymmetric platform, as the
3-fold symmetric 6-6 table):

``tilt_inertia``
    ``J_t = J_xx = J_yy``, the inertia about the ``{P}`` origin's x and y axes [kg m^2];
``torsion_inertia``
    ``J_zz`` about the ``{P}`` z axis [kg m^2];
``centre_height`` (optional, ``fit_centre_height=True``)
    height ``h`` of the mass centre on the ``{P}`` z axis [m]; it enters the modes only
    through the translation-rotation coupling of ``mass_form="rigid_body"`` (with the paper's
    eq. (10) it has no effect and cannot be fitted).

The fitted body has ``J`` about the origin, so its tensor about the mass centre is
``diag(J_t - m h^2, J_t - m h^2, J_zz)``. The model has no joint stiffness, so none is fitted.

Matching measured to model modes, per test (the same rule at every iterate):

* every measured mode has a shape: the assignment maximising the sum of MACs over the DOFs
  measured (``scipy.optimize.linear_sum_assignment``); each MAC must reach :data:`MAC_MIN` at
  the solution;
* else every mode has a label (a :class:`~hexvib.modal.ModeLabel` family): the assignment
  maximising the kinetic-energy share of each family's DOF, by frequency order within a
  family; at the solution each model mode must carry its family's label;
* else (no shapes, no labels): by frequency order, the lowest measured mode to the lowest
  model mode.

Residuals: ``(f_model - f_measured) / f_n_std`` when every mode gives ``f_n_std`` (then the
covariance is ``(J^T J)^-1``), else relative, ``f_model / f_measured - 1``, with the
covariance ``s^2 (J^T J)^-1`` and ``s^2`` the residual variance (``n - p`` degrees of freedom).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hexvib.errors import HexvibInputError, ModeMatchError, UpdateConvergenceError
from hexvib.geometry import HexapodGeometry
from hexvib.inertia import MassForm, PlatformInertia, block_rotation, cross_matrix
from hexvib.modal import MODE_LABELS, ModalResult, ModeLabel, modal_analysis
from hexvib.model import DOFS, PlatformModel
from hexvib.pose import Pose
from modalid.errors import InputFileError
from modalid.podtable import PodTable

__all__ = [
    "MAC_MIN",
    "MeasuredMode",
    "MeasuredModes",
    "MeasuredTest",
    "ModeResidual",
    "UpdateResult",
    "read_measured_modes",
    "update_inertia",
]

MAC_MIN = 0.8
"""Smallest MAC of a measured and its matched model mode accepted at the solution."""

_UNDETERMINED = 1e-4  # relative sensitivity below which a parameter counts as not measured


# -- measured modes ----------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class MeasuredMode:
    """One measured platform mode.

    Parameters
    ----------
    f_n : float
        Natural frequency [Hz], > 0.
    f_n_std : float or None
        Its standard deviation [Hz], > 0.
    label : str or None
        Mode family, a :class:`~hexvib.modal.ModeLabel` value.
    shape : ndarray, shape (6,), or None
        Mode shape over :data:`~hexvib.model.DOFS` (u_* [m], theta_* [rad], any scale),
        NaN for DOFs not measured.
    """

    f_n: float
    f_n_std: float | None = None
    label: str | None = None
    shape: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        if self.shape is not None:
            shape = np.array(self.shape, dtype=np.float64)
            shape.setflags(write=False)
            object.__setattr__(self, "shape", shape)


@dataclass(frozen=True, slots=True)
class MeasuredTest:
    """The modes measured at one pose and moving mass.

    Parameters
    ----------
    name : str
        Name used in messages and results.
    modes : tuple of MeasuredMode
        The measured modes.
    pose : Pose or None
        Pose of the test (None: given to :func:`update_inertia`).
    mass : float or None
        Moving mass [kg] (None: given to :func:`update_inertia`).
    """

    name: str
    modes: tuple[MeasuredMode, ...]
    pose: Pose | None = None
    mass: float | None = None


@dataclass(frozen=True, slots=True)
class MeasuredModes:
    """Measured platform modes from one file.

    Parameters
    ----------
    tests : tuple of MeasuredTest
        One entry per pose / mass.
    path : str
        The file they came from (named in errors).
    notes : tuple of str
        What of the file was not used, and why (e.g. shapes of outputs that are no DOF).
    """

    tests: tuple[MeasuredTest, ...]
    path: str = "<measured modes>"
    notes: tuple[str, ...] = ()


def _number(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise HexvibInputError(f"{what} must be a number, got {value!r}")
    number = float(value)
    if not np.isfinite(number):
        raise HexvibInputError(f"{what} must be finite, got {value!r}")
    return number


def _pose_from(value: Any, what: str) -> Pose:
    if isinstance(value, Mapping):
        try:
            values = [value[key] for key in ("x", "y", "z", "rx", "ry", "rz")]
        except KeyError as err:
            raise HexvibInputError(f"{what} lacks {err.args[0]!r} (x, y, z [mm], rx, ry, rz "
                                   "[deg])") from err
    elif isinstance(value, list) and len(value) == 6:
        values = value
    else:
        raise HexvibInputError(f"{what} must be {{x, y, z, rx, ry, rz}} or 6 numbers "
                               f"(mm, deg), got {value!r}")
    return Pose.from_mm_deg(*(_number(v, what) for v in values))


def _shape_from(entry: Mapping[str, Any], outputs: Sequence[str] | None, what: str,
                unused: set[str]) -> NDArray[np.float64] | None:
    shape = np.full(6, np.nan)
    if "shape" in entry:
        given = entry["shape"]
        if isinstance(given, Mapping):
            for name, value in given.items():
                if name not in DOFS:
                    raise HexvibInputError(f"{what}: shape key {name!r} is not a DOF "
                                           f"({', '.join(DOFS)})")
                shape[DOFS.index(name)] = _number(value, f"{what}: shape[{name!r}]")
        elif isinstance(given, list) and len(given) == 6:
            shape[:] = [_number(v, f"{what}: shape") for v in given]
        else:
            raise HexvibInputError(f"{what}: shape must be {{DOF: value}} or 6 numbers")
    elif "shape_real" in entry and outputs is not None:
        real = entry["shape_real"]
        if not isinstance(real, list) or len(real) != len(outputs):
            raise HexvibInputError(f"{what}: shape_real must hold one value per output "
                                   f"({len(outputs)})")
        for name, value in zip(outputs, real, strict=True):
            if name in DOFS:
                shape[DOFS.index(name)] = _number(value, f"{what}: shape_real")
            else:
                unused.add(name)
    else:
        return None
    if not np.any(np.isfinite(shape)):
        return None
    if not np.any(shape[np.isfinite(shape)] != 0):
        raise HexvibInputError(f"{what}: the shape is zero")
    return shape


def _modes_from(entries: Any, outputs: Sequence[str] | None, what: str,
                unused: set[str]) -> tuple[MeasuredMode, ...]:
    if not isinstance(entries, list) or not entries:
        raise HexvibInputError(f"{what}: 'modes' must be a non-empty list")
    labels = {label.value for label in MODE_LABELS}
    modes = []
    for number, entry in enumerate(entries, start=1):
        where = f"{what}mode {number}"
        if not isinstance(entry, Mapping):
            raise HexvibInputError(f"{where} must be an object")
        if "f_n" not in entry:
            raise HexvibInputError(f"{where} lacks 'f_n' [Hz]")
        f_n = _number(entry["f_n"], f"{where}: f_n")
        if f_n <= 0:
            raise HexvibInputError(f"{where}: f_n must be > 0 Hz, got {f_n:g}")
        std = entry.get("f_n_std")
        if std is not None:
            std = _number(std, f"{where}: f_n_std")
            if std <= 0:
                raise HexvibInputError(f"{where}: f_n_std must be > 0 Hz, got {std:g}")
        label = entry.get("label")
        if label is not None and label not in labels:
            raise HexvibInputError(f"{where}: label {label!r} is not one of "
                                   f"{', '.join(sorted(labels))}")
        modes.append(MeasuredMode(f_n, std, label, _shape_from(entry, outputs, where, unused)))
    return tuple(modes)


def read_measured_modes(path: str | Path) -> MeasuredModes:
    """Read measured platform modes (schema in ``docs/hexvib_updating.md``).

    Accepts the native form (``tests``: a list of ``{name, pose, mass, modes}``), one test at
    top level (``pose``, ``mass``, ``modes``: what ``hexvib modes --json`` writes) and the fit
    JSON of ``modalid fit`` (``modes`` with ``f_n``, ``f_n_std`` and, for an MDOF fit,
    ``shape_real`` per output; outputs named after a DOF, ``u_x`` ... ``theta_z``, give the
    shape). A ``units`` object, when present, must give ``f_n`` in Hz.

    Raises
    ------
    InputFileError
        Missing, not JSON, or an unusable value (names the file, the test, the mode, the key).
    """
    file = Path(path)
    try:
        data = json.loads(file.read_bytes())
    except OSError as err:
        raise InputFileError(file, f"cannot read measured modes: {err.strerror}") from err
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise InputFileError(file, f"not a valid measured-modes file (JSON): {err}") from err
    if not isinstance(data, Mapping):
        raise InputFileError(file, "a measured-modes file holds an object at top level")
    units = data.get("units", {})
    if isinstance(units, Mapping) and units.get("f_n", "Hz") != "Hz":
        raise InputFileError(file, f"units['f_n'] must be 'Hz', got {units['f_n']!r}")
    outputs = data.get("outputs")
    if outputs is not None and not (isinstance(outputs, list)
                                    and all(isinstance(o, str) for o in outputs)):
        raise InputFileError(file, "'outputs' must be a list of channel names")
    unused: set[str] = set()
    try:
        if "tests" in data:
            if not isinstance(data["tests"], list) or not data["tests"]:
                raise HexvibInputError("'tests' must be a non-empty list")
            tests = []
            for number, entry in enumerate(data["tests"], start=1):
                if not isinstance(entry, Mapping):
                    raise HexvibInputError(f"test {number} must be an object")
                name = str(entry.get("name", f"test {number}"))
                what = f"test {name!r}: "
                pose = _pose_from(entry["pose"], f"{what}pose") if "pose" in entry else None
                mass = _number(entry["mass"], f"{what}mass") if "mass" in entry else None
                tests.append(MeasuredTest(name, _modes_from(entry.get("modes"), outputs, what,
                                                            unused), pose, mass))
        else:
            pose = _pose_from(data["pose"], "pose") if "pose" in data else None
            mass = _number(data["mass"], "mass") if "mass" in data else None
            tests = [MeasuredTest(file.name, _modes_from(data.get("modes"), outputs, "",
                                                         unused), pose, mass)]
    except HexvibInputError as err:
        raise InputFileError(file, str(err)) from err
    notes = ()
    if unused:
        notes = (f"shapes of outputs {', '.join(sorted(unused))} not used: their names are no "
                 f"platform DOF ({', '.join(DOFS)})",)
    return MeasuredModes(tuple(tests), str(file), notes)


# -- the fit ----------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class ModeResidual:
    """A measured mode against its matched model mode at the solution.

    Parameters
    ----------
    test : str
        Test name.
    mode : int
        Measured mode number in the test (1-based, file order).
    f_measured, f_model : float
        Frequencies [Hz].
    f_n_std : float or None
        Measured standard deviation [Hz].
    label : str or None
        Measured family.
    model_mode : int
        Matched model mode (1-6, ascending frequency).
    model_label : str
        Its label.
    mac : float or None
        MAC of the shapes (None without a measured shape).
    """

    test: str
    mode: int
    f_measured: float
    f_model: float
    f_n_std: float | None
    label: str | None
    model_mode: int
    model_label: str
    mac: float | None

    @property
    def relative(self) -> float:
        """``f_model / f_measured - 1`` [1]."""
        return self.f_model / self.f_measured - 1.0


@dataclass(frozen=True, slots=True)
class UpdateResult:
    """Fitted inertia with its standard deviations and the residuals.

    Parameters
    ----------
    names : tuple of str
        Parameter names, ``"<parameter>@<mass>kg"`` (module docstring).
    values, std, initial : ndarray, shape (n_params,)
        Fitted values, their standard deviations and the starting values [kg m^2, m].
    bodies : tuple of PlatformInertia
        The fitted body per mass, ascending mass.
    residuals : tuple of ModeResidual
        Every measured mode at the solution.
    weighting : str
        ``"f_n_std"`` (given standard deviations) or ``"relative"``.
    residual_scale : float
        ``sqrt(sum r^2 / (n - p))`` of the weighted residuals (NaN when ``n == p``).
    n_evaluations : int
        Residual evaluations used.
    matching : Mapping
        Matching rule per test (``"mac"``, ``"label"``, ``"order"``).
    notes : tuple of str
        Remarks (unused file content, free parameters).
    """

    names: tuple[str, ...]
    values: NDArray[np.float64]
    std: NDArray[np.float64]
    initial: NDArray[np.float64]
    bodies: tuple[PlatformInertia, ...]
    residuals: tuple[ModeResidual, ...]
    weighting: str
    residual_scale: float
    n_evaluations: int
    matching: Mapping[str, str] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for name in ("values", "std", "initial"):
            array = np.array(getattr(self, name), dtype=np.float64)
            array.setflags(write=False)
            object.__setattr__(self, name, array)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary with ``units``."""
        return {
            "parameters": {
                name: {"value": float(v), "std": float(s) if np.isfinite(s) else None,
                       "initial": float(i)}
                for name, v, s, i in zip(self.names, self.values, self.std, self.initial,
                                         strict=True)
            },
            "residuals": [
                {"test": r.test, "mode": r.mode, "f_measured": r.f_measured,
                 "f_model": r.f_model, "f_n_std": r.f_n_std, "label": r.label,
                 "model_mode": r.model_mode, "model_label": r.model_label, "mac": r.mac,
                 "relative": r.relative}
                for r in self.residuals
            ],
            "weighting": self.weighting,
            "residual_scale": (float(self.residual_scale) if np.isfinite(self.residual_scale)
                               else None),
            "n_evaluations": self.n_evaluations,
            "matching": dict(self.matching),
            "notes": list(self.notes),
            "units": {"tilt_inertia": "kg m^2 (about the {P} origin)",
                      "torsion_inertia": "kg m^2 (about the {P} origin)",
                      "centre_height": "m (mass centre on the {P} z axis)",
                      "f_measured": "Hz", "f_model": "Hz", "f_n_std": "Hz", "relative": "1",
                      "mac": "1", "residual_scale": "1 (weighted residuals)"},
        }


@dataclass(frozen=True, slots=True)
class _Case:
    """One test, ready to evaluate: its stiffness model and where its parameters sit."""

    test: MeasuredTest
    model: PlatformModel
    group: int
    matching: str


def _mass_matrix(mass: float, params: NDArray[np.float64], rotation: NDArray[np.float64],
                 form: MassForm) -> NDArray[np.float64]:
    """``M_V`` of a body with ``J`` about the origin = diag(J_t, J_t, J_zz), centre (0, 0, h)."""
    j_t, j_zz = params[0], params[1]
    height = params[2] if params.size > 2 else 0.0
    matrix = np.zeros((6, 6))
    matrix[:3, :3] = mass * np.eye(3)
    matrix[3:, 3:] = np.diag([j_t, j_t, j_zz])
    if form == "rigid_body":
        coupling = mass * cross_matrix(np.array([0.0, 0.0, height]))
        matrix[:3, 3:] = -coupling
        matrix[3:, :3] = coupling
    t = block_rotation(rotation)
    return t @ matrix @ t.T


def _mac(measured: NDArray[np.float64], model: NDArray[np.float64]) -> NDArray[np.float64]:
    """MAC (n_measured, 6) over the DOFs each measured shape has."""
    out = np.empty((measured.shape[0], model.shape[1]))
    for i, shape in enumerate(measured):
        known = np.isfinite(shape)
        a, b = shape[known], model[known]
        out[i] = (a @ b) ** 2 / ((a @ a) * np.sum(b * b, axis=0))
    return out


def _assign(case: _Case, modes: ModalResult) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Model mode per measured mode, and the MACs (NaN without shapes); module docstring."""
    from scipy.optimize import linear_sum_assignment  # imported by the one command using it

    measured = case.test.modes
    n = len(measured)
    f_meas = np.array([m.f_n for m in measured])
    if case.matching == "mac":
        shapes = np.array([m.shape for m in measured])
        mac = _mac(shapes, modes.mode_shapes)
        rows, cols = linear_sum_assignment(-mac)
        chosen = np.empty(n, dtype=np.int64)
        chosen[rows] = cols
        return chosen, mac[np.arange(n), chosen]
    if case.matching == "label":
        dof = np.array([MODE_LABELS.index(ModeLabel(m.label)) for m in measured])
        share = modes.energy[:, dof].T  # (measured, model)
        rows, cols = linear_sum_assignment(-share)
        chosen = np.empty(n, dtype=np.int64)
        chosen[rows] = cols
        for family in np.unique(dof):  # frequency order within a family
            members = np.flatnonzero(dof == family)
            chosen[members[np.argsort(f_meas[members])]] = np.sort(chosen[members])
        return chosen, np.full(n, np.nan)
    order = np.argsort(f_meas, kind="stable")
    chosen = np.empty(n, dtype=np.int64)
    chosen[order] = np.arange(n)
    return chosen, np.full(n, np.nan)


def _matching_rule(test: MeasuredTest, path: str) -> str:
    modes = test.modes
    if len(modes) > 6:
        raise ModeMatchError(f"{path}: test {test.name!r} has {len(modes)} measured modes; the "
                             "platform model has 6")
    if all(m.shape is not None for m in modes):
        return "mac"
    if all(m.label is not None for m in modes):
        return "label"
    if any(m.shape is not None or m.label is not None for m in modes):
        missing = [i + 1 for i, m in enumerate(modes) if m.shape is None and m.label is None]
        raise ModeMatchError(
            f"{path}: test {test.name!r}: mode(s) {missing} have neither a shape nor a label "
            "while others do; give every mode a shape, or every mode a label, or none")
    return "order"


def _check_matches(case: _Case, modes: ModalResult, chosen: NDArray[np.int64],
                   mac: NDArray[np.float64], path: str) -> None:
    for i, mode in enumerate(case.test.modes):
        r = int(chosen[i])
        what = (f"{path}: test {case.test.name!r}: measured mode {i + 1} ({mode.f_n:g} Hz"
                + (f", {mode.label}" if mode.label else "") + ")")
        if case.matching == "mac" and not mac[i] >= MAC_MIN:
            best = int(np.argmax(_mac(mode.shape[None], modes.mode_shapes)[0]))  # type: ignore[index]
            raise ModeMatchError(
                f"{what} matches no model mode: MAC {mac[i]:.2f} with model mode {r + 1} "
                f"({modes.labels[r]}, {modes.f_n[r]:.1f} Hz) is below {MAC_MIN:g} (best "
                f"alone: mode {best + 1}, {modes.labels[best]})")
        if case.matching == "label" and modes.labels[r] != mode.label:
            raise ModeMatchError(
                f"{what} matches no model mode: its best candidate by {mode.label} motion, model "
                f"mode {r + 1} ({modes.f_n[r]:.1f} Hz), is dominated by {modes.labels[r]} "
                f"(model labels: {', '.join(modes.labels.tolist())})")


def _initial_values(body: PlatformInertia, with_height: bool) -> list[float]:
    origin = body.about_origin()
    values = [0.5 * (origin[0, 0] + origin[1, 1]), float(origin[2, 2])]
    if with_height:
        values.append(float(body.centre_of_mass[2]))
    return values


def _body(mass: float, params: NDArray[np.float64], description: str, path: str
          ) -> PlatformInertia:
    height = float(params[2]) if params.size > 2 else 0.0
    lateral = float(params[0]) - mass * height**2
    try:
        return PlatformInertia(mass, np.diag([lateral, lateral, float(params[1])]),
                               (0.0, 0.0, height), description)
    except HexvibInputError as err:
        raise HexvibInputError(f"{path}: the fitted inertia at {mass:g} kg is no rigid body "
                               f"(measure more modes, e.g. tilt and torsion): {err}") from err


def update_inertia(
    measured: MeasuredModes,
    geometry: HexapodGeometry,
    pods: PodTable,
    *,
    initial: Callable[[float], PlatformInertia] = PlatformInertia.paper_default,
    pose: Pose | None = None,
    mass: float | None = None,
    mass_form: MassForm = "paper",
    fit_centre_height: bool = False,
    max_evaluations: int = 200,
    extrapolate: bool = False,
    allow_near_singular: bool = False,
) -> UpdateResult:
    """Fit the platform inertia (module docstring) to measured modes.

    Parameters
    ----------
    measured : MeasuredModes
        The measured modes (:func:`read_measured_modes`).
    geometry : HexapodGeometry
        Joints and limits.
    pods : PodTable
        ``K_T(L)`` (the damping does not enter).
    initial : callable
        ``mass -> PlatformInertia``: the starting values (about-origin inertia, centre).
    pose, mass : Pose, float, optional
        Pose and moving mass [kg] of tests that do not give their own.
    mass_form : {"paper", "rigid_body"}
        Form of ``M_V`` (:mod:`hexvib.inertia`).
    fit_centre_height : bool
        Also fit the mass-centre height (needs ``mass_form="rigid_body"``).
    max_evaluations : int
        Most residual evaluations before giving up.
    extrapolate, allow_near_singular : bool
        As :meth:`~hexvib.model.PlatformModel.at_pose`.

    Returns
    -------
    UpdateResult

    Raises
    ------
    ModeMatchError
        A measured mode cannot be matched to a model mode (names the file, test, mode).
    UpdateConvergenceError
        The fit stopped before converging; ``.last`` holds the last iterate.
    HexvibInputError
        A test lacks a pose or mass, a parameter is not determined by the measurements, or
        the fitted inertia is no rigid body.
    """
    from scipy.optimize import least_squares  # imported by the one command using it

    path = measured.path
    if fit_centre_height and mass_form != "rigid_body":
        raise HexvibInputError(
            "the mass-centre height has no effect on the modes with mass_form='paper' (eq. 10 "
            "has no translation-rotation coupling); fit it with mass_form='rigid_body'")
    if isinstance(max_evaluations, bool) or int(max_evaluations) != max_evaluations \
            or max_evaluations < 1:
        raise HexvibInputError(f"max_evaluations must be an integer >= 1, got "
                               f"{max_evaluations!r}")
    n_group = 3 if fit_centre_height else 2
    masses: list[float] = []
    cases = []
    for test in measured.tests:
        test_pose = test.pose if test.pose is not None else pose
        test_mass = test.mass if test.mass is not None else mass
        if test_pose is None or test_mass is None:
            raise HexvibInputError(f"{path}: test {test.name!r} gives no "
                                   f"{'pose' if test_pose is None else 'mass'}; give it in the "
                                   "file or as --pose / --mass")
        group = next((g for g, m in enumerate(masses) if abs(m - test_mass) <= 1e-9 * m), None)
        if group is None:
            masses.append(float(test_mass))
            group = len(masses) - 1
        start = initial(float(test_mass))
        model = PlatformModel.at_pose(geometry, test_pose, pods, start, mass_form=mass_form,
                                      extrapolate=extrapolate,
                                      allow_near_singular=allow_near_singular)
        cases.append(_Case(test, model, group, _matching_rule(test, path)))
    order = np.argsort(masses)
    rank = {int(g): k for k, g in enumerate(order)}
    cases = [replace(c, group=rank[c.group]) for c in cases]
    masses = [masses[int(g)] for g in order]
    x0 = np.concatenate([_initial_values(initial(m), fit_centre_height) for m in masses])
    names = tuple(f"{p}@{m:g}kg" for m in masses
                  for p in ("tilt_inertia", "torsion_inertia", "centre_height")[:n_group])

    f_meas = np.concatenate([[mode.f_n for mode in c.test.modes] for c in cases])
    stds = [mode.f_n_std for c in cases for mode in c.test.modes]
    if all(s is not None for s in stds):
        weighting = "f_n_std"
        scale = np.asarray(stds, dtype=np.float64)
    elif any(s is not None for s in stds):
        missing = next(f"test {c.test.name!r} mode {i + 1}" for c in cases
                       for i, mode in enumerate(c.test.modes) if mode.f_n_std is None)
        raise HexvibInputError(f"{path}: {missing} has no f_n_std while others do; give it "
                               "for every mode or for none")
    else:
        weighting = "relative"
        scale = f_meas

    def model_modes(params: NDArray[np.float64]) -> list[ModalResult]:
        out = []
        for case in cases:
            group = params[case.group * n_group:(case.group + 1) * n_group]
            m_v = _mass_matrix(masses[case.group], group, case.model.rotation, mass_form)
            out.append(modal_analysis(replace(case.model, mass=m_v), state_space=False))
        return out

    def model_frequencies(params: NDArray[np.float64]) -> tuple[NDArray[np.float64], list]:
        values, matches = [], []
        for case, modes in zip(cases, model_modes(params), strict=True):
            chosen, mac = _assign(case, modes)
            values.append(modes.f_n[chosen])
            matches.append((modes, chosen, mac))
        return np.concatenate(values), matches

    def residual(params: NDArray[np.float64]) -> NDArray[np.float64]:
        values, _ = model_frequencies(params)
        if not np.all(np.isfinite(values)):
            return np.full(f_meas.size, 1e6)
        return (values - f_meas) / scale

    lower = np.tile([1e-9, 1e-9, -np.inf][:n_group], len(masses))
    fit = least_squares(residual, x0, bounds=(lower, np.inf), x_scale=np.maximum(np.abs(x0),
                        1e-3), max_nfev=int(max_evaluations), xtol=1e-12, ftol=1e-12,
                        gtol=1e-12)
    last = dict(zip(names, fit.x.tolist(), strict=True))
    if fit.status <= 0:
        described = ", ".join(f"{name} = {value:.6g}" for name, value in last.items())
        raise UpdateConvergenceError(
            f"{path}: the update did not converge in {fit.nfev} evaluations "
            f"({fit.message.rstrip('.')}); last iterate: {described}", last=last)

    _, matches = model_frequencies(fit.x)
    for case, (modes, chosen, mac) in zip(cases, matches, strict=True):
        _check_matches(case, modes, chosen, mac, path)
    jac = np.asarray(fit.jac)
    norms = np.linalg.norm(jac, axis=0) * np.maximum(np.abs(fit.x), 1e-3)
    free = [names[k] for k in np.flatnonzero(norms <= _UNDETERMINED * norms.max())]
    if free:
        raise HexvibInputError(f"{path}: {', '.join(free)} not determined by the measured "
                               "modes (no measured mode depends on it)")
    dof = f_meas.size - fit.x.size
    chi2 = float(np.sum(fit.fun**2))
    residual_scale = float(np.sqrt(chi2 / dof)) if dof > 0 else float("nan")
    try:
        covariance = np.linalg.inv(jac.T @ jac)
    except np.linalg.LinAlgError:
        covariance = np.full((fit.x.size, fit.x.size), np.inf)
    if weighting == "relative":
        covariance = covariance * (residual_scale**2 if dof > 0 else np.nan)
    std = np.sqrt(np.abs(np.diag(covariance)))
    notes = list(measured.notes)
    if weighting == "relative" and dof <= 0:
        notes.append("as many parameters as measured frequencies: no residual variance, so no "
                     "standard deviations (give f_n_std)")

    residuals = []
    for case, (modes, chosen, mac) in zip(cases, matches, strict=True):
        for i, mode in enumerate(case.test.modes):
            r = int(chosen[i])
            residuals.append(ModeResidual(
                case.test.name, i + 1, mode.f_n, float(modes.f_n[r]), mode.f_n_std, mode.label,
                r + 1, str(modes.labels[r]), None if np.isnan(mac[i]) else float(mac[i])))
    bodies = tuple(
        _body(m, fit.x[g * n_group:(g + 1) * n_group],
              f"fitted to {Path(path).name} ({mass_form} M_V): J_t = {fit.x[g * n_group]:.4g}, "
              f"J_zz = {fit.x[g * n_group + 1]:.4g} kg m^2 about the {{P}} origin", path)
        for g, m in enumerate(masses))
    return UpdateResult(
        names=names, values=fit.x, std=std, initial=x0, bodies=bodies,
        residuals=tuple(residuals), weighting=weighting, residual_scale=residual_scale,
        n_evaluations=int(fit.nfev), matching={c.test.name: c.matching for c in cases},
        notes=tuple(notes))
