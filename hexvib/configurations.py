"""The paper's machining set-up: Table 2 configurations and the four cuts of Section 6.

A :class:`TableConfiguration` is a pose and a moving mass (one row of Table 2); its
:meth:`~TableConfiguration.model` builds the platform model there. Poses in ``{W}`` [m, rad].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hexvib.errors import MillingInputError
from hexvib.geometry import HexapodGeometry
from hexvib.inertia import PlatformInertia
from hexvib.milling import MillingCondition, paper_condition
from hexvib.model import PlatformModel
from hexvib.pose import Pose
from modalid.podtable import PodTable

__all__ = ["PAPER_CONFIGURATIONS", "PAPER_OPERATIONS", "TableConfiguration", "paper_operations"]

PAPER_OPERATIONS = (("roughing", "up"), ("roughing", "down"), ("finishing", "up"),
                    ("finishing", "down"))
"""The paper's four cutting cases (Section 6), as (operation, direction)."""


def paper_operations() -> tuple[MillingCondition, ...]:
    """The paper's four cuts: roughing / finishing x up / down, Ti6Al4V presets."""
    return tuple(paper_condition(op, direction) for op, direction in PAPER_OPERATIONS)


@dataclass(frozen=True, slots=True, kw_only=True)
class TableConfiguration:
    """A pose and a moving mass (a row of the paper's Table 2).

    Parameters
    ----------
    number : int
        Configuration number (Table 2: 1-6; 0 for a pose that is not a Table 2 row).
    label : str
        Description, e.g. ``"bottommost, 40.6 kg"``.
    pose : Pose
        Platform pose (one pose).
    mass : float
        Moving mass, platform plus payload [kg].
    """

    number: int
    label: str
    pose: Pose
    mass: float

    def __post_init__(self) -> None:
        if isinstance(self.number, bool) or int(self.number) != self.number or self.number < 0:
            raise MillingInputError(f"configuration number must be an integer >= 0, "
                                    f"got {self.number!r}")
        if not isinstance(self.pose, Pose):
            raise MillingInputError(f"configuration {self.label!r}: pose must be a Pose")
        mass = float(self.mass)
        if not (np.isfinite(mass) and mass > 0):
            raise MillingInputError(f"configuration {self.label!r}: moving mass must be > 0 kg, "
                                    f"got {self.mass!r}")
        object.__setattr__(self, "number", int(self.number))
        object.__setattr__(self, "label", str(self.label))
        object.__setattr__(self, "mass", mass)

    @property
    def height(self) -> float:
        """Height ``Z`` of the ``{P}`` origin above ``{W}`` [m]."""
        return float(self.pose.position[2])

    def model(self, geometry: HexapodGeometry | None = None, pods: PodTable | None = None,
              inertia: PlatformInertia | None = None) -> PlatformModel:
        """The platform model here (defaults: paper geometry, Table 1 pods, default inertia).

        Raises
        ------
        WorkspaceError
            The pose is outside the workspace (names pod and length).
        """
        return PlatformModel.at_pose(
            geometry or HexapodGeometry.paper(),
            self.pose,
            pods or PodTable.paper_table1(),
            inertia or PlatformInertia.paper_default(self.mass),
        )


def _paper_configurations() -> tuple[TableConfiguration, ...]:
    rows = []
    for number, (where, z_mm) in enumerate(
        [("bottommost", 710.0), ("middle", 820.0), ("upmost", 930.0)]
    ):
        for offset, mass in enumerate((40.6, 90.6)):
            rows.append(TableConfiguration(number=2 * number + offset + 1,
                                           label=f"{where}, {mass:g} kg",
                                           pose=Pose.from_mm_deg(0, 0, z_mm), mass=mass))
    return tuple(rows)


PAPER_CONFIGURATIONS = _paper_configurations()
"""Table 2: centre at (0, 0, 710 / 820 / 930) mm, mass 40.6 / 90.6 kg, numbered 1-6."""

