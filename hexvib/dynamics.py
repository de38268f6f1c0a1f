"""The platform at one configuration as the milling computations need it.

:class:`PlatformDynamics` holds a :class:`~hexvib.model.PlatformModel`, its 12 complex modes
(:class:`hexvib.response.ComplexModes`, ``H(omega) = sum_r R_r / (j omega - lambda_r)``) and
the load matrix ``B`` of the tool point (:func:`hexvib.response.load_matrix`). Sign: the cutting
force acts on the tool; the platform carries the workpiece and feels the reaction ``-F_mac``,
``-M_mac`` (paper eq 10, ``-R F_mac``). DOFs as :data:`hexvib.model.DOFS` (``{W}`` axes);
loads in ``{P}`` at the tool point.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hexvib.configurations import TableConfiguration
from hexvib.errors import MillingInputError
from hexvib.model import PlatformModel
from hexvib.response import ComplexModes, load_matrix

__all__ = ["PlatformDynamics"]


@dataclass(frozen=True, slots=True, kw_only=True)
class PlatformDynamics:
    """What the milling sweeps need of the platform at one configuration, computed once.

    Parameters
    ----------
    model : PlatformModel
        The model at one pose.
    modes : ComplexModes
        Its 12 complex modes.
    tool_point : ndarray, shape (3,)
        Where the cutting force acts, in ``{P}`` [m].
    label : str
        Name of the configuration.
    height : float
        Height of the ``{P}`` origin [m].
    mass : float
        Moving mass [kg].
    """

    model: PlatformModel
    modes: ComplexModes
    tool_point: NDArray[np.float64]
    label: str = ""
    height: float = float("nan")
    mass: float = float("nan")
    load: NDArray[np.float64] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.model, PlatformModel) or not isinstance(self.modes, ComplexModes):
            raise MillingInputError("PlatformDynamics needs a PlatformModel and its ComplexModes")
        point = np.array(self.tool_point, dtype=float)
        if point.shape != (3,) or not np.all(np.isfinite(point)):
            raise MillingInputError(f"tool_point must be 3 finite numbers [m], got {point!r}")
        point.setflags(write=False)
        object.__setattr__(self, "tool_point", point)
        object.__setattr__(self, "height", float(self.height))
        object.__setattr__(self, "mass", float(self.mass))
        load = load_matrix(self.model.rotation, point)
        load.setflags(write=False)
        object.__setattr__(self, "load", load)

    @classmethod
    def from_model(cls, model: PlatformModel, *, tool_point: ArrayLike | None = None,
                   label: str = "") -> PlatformDynamics:
        """Dynamics of a single-pose model.

        Parameters
        ----------
        model : PlatformModel
        tool_point : array_like, shape (3,), optional
            Tool point in ``{P}`` [m]; default the moving mass's centre ``r_o`` (the lever
            arm ``r`` of the paper's eq 10).
        label : str
        """
        point = model.inertia.centre_of_mass if tool_point is None else tool_point
        return cls(model=model, modes=ComplexModes.from_model(model),
                   tool_point=np.asarray(point, dtype=float), label=label,
                   height=float(model.pose.position[2]), mass=float(model.inertia.mass))

    @classmethod
    def from_configuration(cls, configuration: TableConfiguration, *,
                           tool_point: ArrayLike | None = None, **model_options: object
                           ) -> PlatformDynamics:
        """Dynamics of a Table 2 configuration (``model_options`` go to its ``model``)."""
        return cls.from_model(configuration.model(**model_options),  # type: ignore[arg-type]
                              tool_point=tool_point, label=configuration.label)

    @property
    def f_d(self) -> NDArray[np.float64]:
        """Damped natural frequencies ``Im lambda / 2 pi`` of the 6 modes [Hz], ascending."""
        return self._upper_poles().imag / (2.0 * np.pi)

    @property
    def zeta(self) -> NDArray[np.float64]:
        """``-Re lambda / |lambda|`` of the 6 modes [1], in the order of the frequencies."""
        poles = self._upper_poles()
        return -poles.real / np.abs(poles)

    def _upper_poles(self) -> NDArray[np.complex128]:
        poles = self.modes.poles[self.modes.poles.imag > 0]
        return poles[np.argsort(poles.imag)]

    def modal_projection(self, platform_loads: NDArray[np.complex128]) -> NDArray[np.complex128]:
        """``R_r B (-W)`` for loads ``W`` (..., 6, n_k) in ``{P}`` on the tool: (12, ..., 6, n_k).

        The minus sign turns the force on the tool into the reaction on the platform.
        """
        generalised = -np.einsum("ij,...jk->...ik", self.load, platform_loads)
        return np.einsum("rij,...jk->r...ik", self.modes.residues, generalised)

