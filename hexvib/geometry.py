"""Hexapod geometry: joint coordinates, pod-length limits, stroke and payload range.

Frames (paper Section 1): ``{W}`` is attached to the geometric centre of the base (stationary
platform), ``{P}`` to the geometric centre of the moving platform; ``z`` points up.

The paper's Appendix 1 gives radii, pair angles and limits but not the joint layout. The
bundled default (:meth:`HexapodGeometry.paper`, file ``hexvib/data/paper_geometry.toml``) is
the usual 6-6 Stewart arrangement, chosen and justified in ``docs/hexvib_geometry.md``:

* universal (base) joints in three pairs centred at 0, 120, 240 deg, 14 deg apart in a pair,
  radius 400 mm, in the plane ``z = 0`` of ``{W}``;
* spherical (platform) joints in three pairs centred at 60, 180, 300 deg (rotated by 60 deg
  against the base pairs), 30 deg apart in a pair, radius 175 mm, 4 mm below the ``{P}``
  origin (``z = -4 mm`` in ``{P}``), so that Table 2's centre heights Z = 710 ... 930 mm (the
  ``{P}`` origin above ``{W}``) lie inside the pod-length range 760.2 ... 968.9 mm;
* pod ``i`` joins base joint ``i`` to the platform joint nearest to it in angle. Pod 1 starts
  at the base joint at -7 deg; the numbering runs counter-clockwise.

Geometry file (TOML or JSON; units are in the key names)::

    name = "paper Appendix 1"
    [base]                       # universal joints in {W}
    radius_mm = 400.0
    pair_separation_deg = 14.0
    pair_centres_deg = [0.0, 120.0, 240.0]
    z_mm = 0.0
    [platform]                   # spherical joints in {P}
    radius_mm = 175.0
    pair_separation_deg = 30.0
    pair_centres_deg = [60.0, 180.0, 300.0]
    z_mm = -4.0
    [limits]
    pod_length_mm = [760.2, 968.9]
    stroke_x_mm = [-130.0, 130.0]
    stroke_y_mm = [-130.0, 130.0]
    stroke_z_mm = [710.0, 930.0]
    payload_mass_kg = [40.6, 90.6]
    universal_joint_angle_deg = 45.0   # optional: largest angle of pod to base normal
    spherical_joint_angle_deg = 45.0   # optional: largest angle of pod to platform normal

Instead of the pair keys, ``[base]`` and ``[platform]`` may give ``joints_mm``: six
``[x, y, z]`` rows, row ``i`` belonging to pod ``i + 1``.
"""

from __future__ import annotations

import json
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hexvib.errors import HexvibInputError
from modalid.errors import InputFileError
from modalid.units import MM

__all__ = ["PAPER_GEOMETRY_FILE", "HexapodGeometry", "pair_joints"]

PAPER_GEOMETRY_FILE = Path(__file__).parent / "data" / "paper_geometry.toml"



def pair_joints(
    radius: float, pair_separation: float, pair_centres: Sequence[float], z: float = 0.0
) -> NDArray[np.float64]:
    """Joint coordinates of three (or more) joint pairs on a circle.

    Parameters
    ----------
    radius : float
        Radius of the joint circle [m].
    pair_separation : float
        Angle between the two joints of a pair [rad].
    pair_centres : sequence of float
        Angle of each pair's bisector [rad], from the frame's x axis.
    z : float
        Height of the joint plane in the frame [m].

    Returns
    -------
    ndarray, shape (2 * n_pairs, 3)
        Joints ordered pair by pair, the joint at ``centre - separation / 2`` first [m].
    """
    angles = np.ravel([[c - pair_separation / 2, c + pair_separation / 2] for c in pair_centres])
    return np.column_stack(
        [radius * np.cos(angles), radius * np.sin(angles), np.full(angles.size, float(z))]
    )


def _nearest_pairing(base: NDArray[np.float64], platform: NDArray[np.float64]) -> list[int]:
    """Index of the platform joint nearest in angle to each base joint (one-to-one)."""
    base_angle = np.arctan2(base[:, 1], base[:, 0])
    platform_angle = np.arctan2(platform[:, 1], platform[:, 0])
    difference = np.angle(np.exp(1j * (platform_angle[None, :] - base_angle[:, None])))
    nearest = np.argmin(np.abs(np.round(difference, 12)), axis=1)
    if len(set(nearest.tolist())) != nearest.size:
        raise HexvibInputError(
            "the nearest-angle pairing of base and platform joints is not one-to-one "
            f"(platform joint per pod: {(nearest + 1).tolist()}); give joints_mm explicitly"
        )
    return nearest.tolist()


def _limits(value: ArrayLike, name: str, unit: str) -> tuple[float, float]:
    array = np.asarray(value, dtype=np.float64)
    if array.shape != (2,) or not np.all(np.isfinite(array)) or not array[0] < array[1]:
        raise HexvibInputError(f"{name} must be (min, max) with min < max [{unit}], got {value!r}")
    return float(array[0]), float(array[1])


@dataclass(frozen=True, slots=True)
class HexapodGeometry:
    """Joint coordinates and limits of a 6-6 hexapod.

    Parameters
    ----------
    base_joints : array_like, shape (6, 3)
        Universal-joint centres in ``{W}`` [m]; row ``i`` belongs to pod ``i + 1``.
    platform_joints : array_like, shape (6, 3)
        Spherical-joint centres in ``{P}`` [m]; row ``i`` belongs to pod ``i + 1``.
    pod_length_range : tuple of float
        Shortest and longest allowed pod length (joint centre to joint centre) [m].
    stroke_x, stroke_y, stroke_z : tuple of float
        Travel of the ``{P}`` origin along the ``{W}`` axes (min, max) [m]; ``stroke_z`` is
        given as heights of the ``{P}`` origin above ``{W}`` (Table 2's Z).
    payload_mass_range : tuple of float
        Smallest and largest moving mass, platform plus payload [kg].
    name : str
        Free-text name, recorded in results.
    universal_joint_limit, spherical_joint_limit : float, optional
        Largest angle of a pod to the base normal ``z_W`` (universal joints) and to the
        platform normal ``R z_P`` (spherical joints) [rad], in ``(0, pi]``; poses beyond are
        outside the workspace (:func:`hexvib.kinematics.joint_angles`). None: no limit.
    """

    base_joints: NDArray[np.float64]
    platform_joints: NDArray[np.float64]
    pod_length_range: tuple[float, float]
    stroke_x: tuple[float, float] = (-np.inf, np.inf)
    stroke_y: tuple[float, float] = (-np.inf, np.inf)
    stroke_z: tuple[float, float] = (0.0, np.inf)
    payload_mass_range: tuple[float, float] = (0.0, np.inf)
    name: str = ""
    universal_joint_limit: float | None = None
    spherical_joint_limit: float | None = None

    def __post_init__(self) -> None:
        for field_name in ("universal_joint_limit", "spherical_joint_limit"):
            limit = getattr(self, field_name)
            if limit is None:
                continue
            value = float(limit)
            if not 0.0 < value <= np.pi:
                raise HexvibInputError(f"{field_name} must be in (0, pi] rad, got {limit!r}")
            object.__setattr__(self, field_name, value)
        for field_name in ("base_joints", "platform_joints"):
            joints = np.array(getattr(self, field_name), dtype=np.float64)
            if joints.shape != (6, 3) or not np.all(np.isfinite(joints)):
                raise HexvibInputError(
                    f"{field_name} must be a finite (6, 3) array [m], got shape {joints.shape}"
                )
            joints.setflags(write=False)
            object.__setattr__(self, field_name, joints)
        low, high = _limits(self.pod_length_range, "pod_length_range", "m")
        if low <= 0:
            raise HexvibInputError(f"pod_length_range must be > 0 m, got {low:g}")
        object.__setattr__(self, "pod_length_range", (low, high))
        for field_name in ("stroke_x", "stroke_y", "stroke_z"):
            bounds = np.asarray(getattr(self, field_name), dtype=np.float64)
            if bounds.shape != (2,) or np.isnan(bounds).any() or not bounds[0] < bounds[1]:
                raise HexvibInputError(f"{field_name} must be (min, max) [m], got {bounds!r}")
            object.__setattr__(self, field_name, (float(bounds[0]), float(bounds[1])))
        masses = np.asarray(self.payload_mass_range, dtype=np.float64)
        if (masses.shape != (2,) or np.isnan(masses).any() or masses[0] < 0
                or masses[0] > masses[1]):
            raise HexvibInputError(
                f"payload_mass_range must be (min, max) with 0 <= min <= max [kg], got {masses!r}"
            )
        object.__setattr__(self, "payload_mass_range", (float(masses[0]), float(masses[1])))

    # -- constructors -------------------------------------------------------------------
    @classmethod
    def from_pairs(
        cls,
        *,
        base_radius: float,
        base_pair_separation: float,
        base_pair_centres: Sequence[float],
        platform_radius: float,
        platform_pair_separation: float,
        platform_pair_centres: Sequence[float],
        pod_length_range: tuple[float, float],
        base_z: float = 0.0,
        platform_z: float = 0.0,
        **limits: Any,
    ) -> HexapodGeometry:
        """Geometry of joints in pairs; pod ``i`` joins base joint ``i`` to the nearest
        platform joint in angle.

        Radii and heights are in [m], angles in [rad]; ``limits`` are the remaining fields
        (``stroke_x``, ``stroke_y``, ``stroke_z``, ``payload_mass_range``, ``name``).
        """
        base = pair_joints(base_radius, base_pair_separation, base_pair_centres, base_z)
        platform = pair_joints(
            platform_radius, platform_pair_separation, platform_pair_centres, platform_z
        )
        if base.shape != (6, 3) or platform.shape != (6, 3):
            raise HexvibInputError("a 6-6 hexapod needs three joint pairs on each platform")
        platform = platform[_nearest_pairing(base, platform)]
        return cls(base, platform, pod_length_range, **limits)

    @classmethod
    def paper(cls) -> HexapodGeometry:
        """The paper's Appendix 1 hexapod with this project's joint layout (module docstring).

        Examples
        --------
        >>> geometry = HexapodGeometry.paper()
        >>> [round(v * 1e3, 1) for v in geometry.pod_length_range]
        [760.2, 968.9]
        """
        return cls.from_pairs(
            base_radius=0.400,
            base_pair_separation=np.deg2rad(14.0),
            base_pair_centres=np.deg2rad([0.0, 120.0, 240.0]),
            base_z=0.0,
            platform_radius=0.175,
            platform_pair_separation=np.deg2rad(30.0),
            platform_pair_centres=np.deg2rad([60.0, 180.0, 300.0]),
            platform_z=-0.004,
            pod_length_range=(0.7602, 0.9689),
            stroke_x=(-0.130, 0.130),
            stroke_y=(-0.130, 0.130),
            stroke_z=(0.710, 0.930),
            payload_mass_range=(40.6, 90.6),
            name="paper Appendix 1",
        )

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], *, path: str = "<mapping>") -> HexapodGeometry:
        """Geometry from the parsed content of a geometry file (module docstring)."""
        try:
            unknown = sorted(set(data) - {"name", "base", "platform", "limits"})
            if unknown:
                raise HexvibInputError(f"unknown top-level key(s) {', '.join(unknown)} "
                                       "(known: name, [base], [platform], [limits])")
            base = _joints_from(data["base"], "base")
            platform = _joints_from(data["platform"], "platform")
            limits = data["limits"]
            pod_length = _limits(limits["pod_length_mm"], "pod_length_mm", "mm")
            fields: dict[str, Any] = {"name": str(data.get("name", ""))}
            for key, field_name in (
                ("stroke_x_mm", "stroke_x"),
                ("stroke_y_mm", "stroke_y"),
                ("stroke_z_mm", "stroke_z"),
            ):  # required in a file: a missing line would leave that axis unlimited
                low, high = _limits(limits[key], key, "mm")
                fields[field_name] = (low * MM, high * MM)
            fields["payload_mass_range"] = _limits(
                limits["payload_mass_kg"], "payload_mass_kg", "kg"
            )
            if fields["payload_mass_range"][0] <= 0:  # the moving mass includes the platform
                raise HexvibInputError("payload_mass_kg: the moving mass (platform plus "
                                       "payload) must be > 0 kg, got "
                                       f"{fields['payload_mass_range'][0]:g}")
            for key, field_name in (("universal_joint_angle_deg", "universal_joint_limit"),
                                    ("spherical_joint_angle_deg", "spherical_joint_limit")):
                if key in limits:
                    angle = float(limits[key])
                    if not 0.0 < angle <= 180.0:
                        raise HexvibInputError(f"{key} must be in (0, 180] deg, got {angle!r}")
                    fields[field_name] = float(np.deg2rad(angle))
            unknown = set(limits) - {"pod_length_mm", "stroke_x_mm", "stroke_y_mm",
                                     "stroke_z_mm", "payload_mass_kg",
                                     "universal_joint_angle_deg", "spherical_joint_angle_deg"}
            if unknown:
                raise HexvibInputError(f"unknown key(s) in [limits]: {', '.join(sorted(unknown))}")
            if isinstance(base, tuple) != isinstance(platform, tuple):
                raise HexvibInputError(
                    "give either pair keys for both [base] and [platform], or joints_mm for both"
                )
            if isinstance(base, tuple) and isinstance(platform, tuple):
                return cls.from_pairs(
                    base_radius=base[0], base_pair_separation=base[1],
                    base_pair_centres=base[2], base_z=base[3],
                    platform_radius=platform[0], platform_pair_separation=platform[1],
                    platform_pair_centres=platform[2], platform_z=platform[3],
                    pod_length_range=(pod_length[0] * MM, pod_length[1] * MM), **fields,
                )
            return cls(base, platform, (pod_length[0] * MM, pod_length[1] * MM), **fields)
        except KeyError as err:
            raise InputFileError(path, f"missing key {err.args[0]!r}") from err
        except (HexvibInputError, TypeError, ValueError) as err:
            raise InputFileError(path, str(err)) from err

    @classmethod
    def from_file(cls, path: str | Path) -> HexapodGeometry:
        """Read a geometry file: TOML (``.toml``) or JSON (``.json``), format in the module
        docstring.

        Raises
        ------
        InputFileError
            If the file is missing, not parseable, or holds unusable values (names the key).
        """
        file = Path(path)
        try:
            text = file.read_bytes()
        except OSError as err:
            raise InputFileError(file, f"cannot read geometry file: {err.strerror}") from err
        try:
            if file.suffix.lower() == ".json":
                data = json.loads(text)
            else:
                data = tomllib.loads(text.decode("utf-8"))
        except (tomllib.TOMLDecodeError, json.JSONDecodeError, UnicodeDecodeError) as err:
            raise InputFileError(file, f"not a valid geometry file: {err}") from err
        if not isinstance(data, Mapping):
            raise InputFileError(file, "a geometry file must hold a table / object at top level")
        return cls.from_mapping(data, path=str(file))

    # -- derived ------------------------------------------------------------------------
    @property
    def stroke(self) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
        """``(stroke_x, stroke_y, stroke_z)`` [m]."""
        return self.stroke_x, self.stroke_y, self.stroke_z

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form in file units (mm, kg), with explicit joints, for JSON output."""
        return {
            "name": self.name,
            "base": {"joints_mm": (self.base_joints / MM).round(9).tolist()},
            "platform": {"joints_mm": (self.platform_joints / MM).round(9).tolist()},
            "limits": {
                "pod_length_mm": [v / MM for v in self.pod_length_range],
                "stroke_x_mm": [v / MM for v in self.stroke_x],
                "stroke_y_mm": [v / MM for v in self.stroke_y],
                "stroke_z_mm": [v / MM for v in self.stroke_z],
                "payload_mass_kg": list(self.payload_mass_range),
                **{key: float(np.rad2deg(limit)) for key, limit in (
                    ("universal_joint_angle_deg", self.universal_joint_limit),
                    ("spherical_joint_angle_deg", self.spherical_joint_limit))
                   if limit is not None},
            },
        }


def _joints_from(
    section: Mapping[str, Any], name: str
) -> NDArray[np.float64] | tuple[float, float, NDArray[np.float64], float]:
    """Explicit (6, 3) joints [m], or (radius [m], separation [rad], centres [rad], z [m])."""
    if not isinstance(section, Mapping):
        raise HexvibInputError(f"[{name}] must be a table")
    if "joints_mm" in section:
        extra = set(section) - {"joints_mm"}
        if extra:
            raise HexvibInputError(f"[{name}] mixes joints_mm with {', '.join(sorted(extra))}")
        joints = np.asarray(section["joints_mm"], dtype=np.float64)
        if joints.shape != (6, 3):
            raise HexvibInputError(f"[{name}] joints_mm must be 6 rows of [x, y, z], "
                                   f"got shape {joints.shape}")
        return joints * MM
    known = {"radius_mm", "pair_separation_deg", "pair_centres_deg", "z_mm"}
    unknown = set(section) - known
    if unknown:
        raise HexvibInputError(f"unknown key(s) in [{name}]: {', '.join(sorted(unknown))}")
    radius = float(section["radius_mm"]) * MM
    if not np.isfinite(radius) or radius <= 0:
        raise HexvibInputError(f"[{name}] radius_mm must be > 0, got {section['radius_mm']!r}")
    centres = np.deg2rad(np.asarray(section["pair_centres_deg"], dtype=np.float64))
    if centres.shape != (3,):
        raise HexvibInputError(f"[{name}] pair_centres_deg must hold 3 angles")
    return (
        radius,
        float(np.deg2rad(float(section["pair_separation_deg"]))),
        centres,
        float(section.get("z_mm", 0.0)) * MM,
    )
