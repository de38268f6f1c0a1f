"""Mass and inertia of the moving platform plus payload, and the mass matrix M_V.

:class:`PlatformInertia` holds the moving mass ``m_p`` [kg], its inertia tensor ``^P I_c``
about its own mass centre with components in ``{P}`` [kg m^2], and the mass-centre position
``r_o`` in ``{P}`` [m]. The paper gives none of these beyond ``m_p``; build them from shapes
(:meth:`~PlatformInertia.disc`, :meth:`~PlatformInertia.cube`,
:meth:`~PlatformInertia.combine`) or take the documented default
:meth:`~PlatformInertia.paper_default` (``docs/hexvib_inertia.md``).

Mass matrix (the DOFs are the motion of the ``{P}`` origin, the platform's geometric centre:
translation ``u`` and small rotation ``theta``, both in ``{W}``):

* the rotational block is ``I_p = R (^P I_c + m_p (|r_o|^2 I3 - r_o r_o^T)) R^T``, the
  inertia about the ``{P}`` origin in ``{W}`` axes: Appendix 2's parallel-axis theorem. (The
  paper writes the parallel-axis term with ``r = R r_o`` inside ``R (...) R^T``; that is the
  same only at ``R = I``. Here the term is formed with ``r_o`` in ``{P}`` and then rotated,
  which equals ``R ^P I_c R^T + m_p (|r|^2 I3 - r r^T)`` with ``r = R r_o``.)
* ``form="paper"`` (default, as the paper's eq. (10) and the issue ask): ``M_V = diag(m_p I3,
  I_p)``, which leaves out the coupling of translation and rotation through an offset mass
  centre; it reproduces the paper's Table 3;
* ``form="rigid_body"``: the exact linearised rigid-body mass matrix about the
  ``{P}`` origin, ``[[m_p I3, -m_p [r]x], [m_p [r]x, I_p]]`` with ``[r]x`` the cross-product
  matrix of ``r = R r_o``. Both forms agree when ``r_o = 0``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hexvib.errors import HexvibInputError
from modalid.units import PER_MM

__all__ = [
    "PAPER_PAYLOAD_SURFACE_Z",
    "PAPER_PLATFORM_INERTIA",
    "PAPER_PLATFORM_MASS",
    "STEEL_DENSITY",
    "MassForm",
    "PlatformInertia",
    "block_rotation",
    "cross_matrix",
]

MassForm = Literal["rigid_body", "paper"]

STEEL_DENSITY = 7850.0
"""Density of the default steel payload cube [kg/m^3]."""

PAPER_PLATFORM_MASS = 40.6
"""Moving mass without payload, Appendix 1 minimum [kg]."""

PAPER_PLATFORM_INERTIA = (0.67, 0.67, 0.96)
"""Default principal inertia of the bare platform about its centre, ``(I_xx, I_yy, I_zz)``
[kg m^2]: inferred from Table 3's torsion and tilt rows at 40.6 kg (``docs/hexvib_inertia.md``).
"""

PAPER_PAYLOAD_SURFACE_Z = 0.020
"""Height of the platform's top face above the ``{P}`` origin, on which the default payload
cube rests [m]: inferred from Table 3's tilt rows at 90.6 kg (``docs/hexvib_inertia.md``)."""


def cross_matrix(vector: ArrayLike) -> NDArray[np.float64]:
    """Cross-product matrix ``[v]x`` (..., 3, 3) with ``[v]x @ w = v x w``."""
    v = np.asarray(vector, dtype=np.float64)
    zero = np.zeros(v.shape[:-1])
    return np.stack(
        [
            np.stack([zero, -v[..., 2], v[..., 1]], axis=-1),
            np.stack([v[..., 2], zero, -v[..., 0]], axis=-1),
            np.stack([-v[..., 1], v[..., 0], zero], axis=-1),
        ],
        axis=-2,
    )


def _parallel_axis(mass: float, offset: NDArray[np.float64]) -> NDArray[np.float64]:
    """``m (|r|^2 I3 - r r^T)``: inertia of a point mass ``m`` at ``r`` about the origin."""
    return mass * (float(offset @ offset) * np.eye(3) - np.outer(offset, offset))


@dataclass(frozen=True, slots=True)
class PlatformInertia:
    """Rigid-body mass properties of the moving platform plus payload.

    Parameters
    ----------
    mass : float
        Moving mass ``m_p`` [kg], > 0.
    inertia : array_like, shape (3, 3)
        Inertia tensor ``^P I_c`` about the mass centre, components in ``{P}`` [kg m^2];
        symmetric positive semi-definite.
    centre_of_mass : array_like, shape (3,)
        Mass-centre position ``r_o`` in ``{P}`` [m].
    description : str
        What the numbers represent, recorded in results.
    """

    mass: float
    inertia: NDArray[np.float64]
    centre_of_mass: NDArray[np.float64] = (0.0, 0.0, 0.0)  # type: ignore[assignment]
    description: str = ""

    def __post_init__(self) -> None:
        mass = float(self.mass)
        if not np.isfinite(mass) or mass <= 0:
            raise HexvibInputError(
                f"mass must be a positive finite number [kg], got {self.mass!r}")
        inertia = np.array(self.inertia, dtype=np.float64)
        if inertia.shape == (3,):
            inertia = np.diag(inertia)
        if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
            raise HexvibInputError(f"inertia must be a finite (3, 3) tensor, got {inertia.shape}")
        if not np.allclose(inertia, inertia.T, rtol=1e-9, atol=1e-12 * np.abs(inertia).max()):
            raise HexvibInputError("inertia tensor is not symmetric")
        inertia = 0.5 * (inertia + inertia.T)
        principal = np.linalg.eigvalsh(inertia)
        scale = max(float(principal[-1]), 1e-300)
        if principal[0] < -1e-12 * scale:
            raise HexvibInputError(
                f"inertia tensor is not positive semi-definite (principal values "
                f"{principal.round(6).tolist()} kg m^2)"
            )
        if np.any(principal[[0, 1, 2]] > principal[[1, 2, 0]] + principal[[2, 0, 1]]
                  + 1e-9 * scale):
            raise HexvibInputError(
                f"principal inertias {principal.round(6).tolist()} kg m^2 violate the triangle "
                "inequality, so no body has them"
            )
        centre = np.array(self.centre_of_mass, dtype=np.float64)
        if centre.shape != (3,) or not np.all(np.isfinite(centre)):
            raise HexvibInputError(f"centre_of_mass must be a finite (3,) vector [m], got "
                                   f"{centre.shape}")
        inertia.setflags(write=False)
        centre.setflags(write=False)
        object.__setattr__(self, "mass", mass)
        object.__setattr__(self, "inertia", inertia)
        object.__setattr__(self, "centre_of_mass", centre)

    # -- shapes ---------------------------------------------------------------------------
    @classmethod
    def disc(
        cls, mass: float, radius: float, thickness: float, *, centre: ArrayLike = (0.0, 0.0, 0.0)
    ) -> PlatformInertia:
        """A uniform solid cylinder (disc) with its axis along the ``{P}`` z axis.

        ``I_zz = m R^2 / 2``, ``I_xx = I_yy = m (3 R^2 + t^2) / 12`` [kg m^2].

        Examples
        --------
        >>> PlatformInertia.disc(40.6, 0.175, 0.054).inertia.diagonal().round(4)
        array([0.3207, 0.3207, 0.6217])
        """
        r, t = float(radius), float(thickness)
        if not (r > 0 and t > 0):
            raise HexvibInputError(f"disc radius and thickness must be > 0 m, got {r}, {t}")
        lateral = mass * (3 * r**2 + t**2) / 12
        return cls(mass, np.diag([lateral, lateral, mass * r**2 / 2]), centre,
                   f"disc m={mass:g} kg R={r:g} m t={t:g} m")

    @classmethod
    def cube(
        cls,
        mass: float,
        *,
        density: float = STEEL_DENSITY,
        centre: ArrayLike | None = None,
        on_surface_z: float | None = None,
    ) -> PlatformInertia:
        """A uniform cube of ``mass`` [kg] and ``density`` [kg/m^3] (side ``(m / rho)^(1/3)``).

        Place it with ``centre`` (its centroid in ``{P}`` [m]) or resting on a horizontal face
        at height ``on_surface_z`` [m] (centroid at ``(0, 0, on_surface_z + side / 2)``).
        ``I = m s^2 / 6`` about every centroidal axis.
        """
        if not (np.isfinite(mass) and mass > 0 and np.isfinite(density) and density > 0):
            raise HexvibInputError(f"cube mass and density must be > 0, got {mass}, {density}")
        side = (mass / density) ** (1.0 / 3.0)
        if (centre is None) == (on_surface_z is None):
            raise HexvibInputError("give exactly one of centre or on_surface_z for a cube")
        position = (np.array([0.0, 0.0, float(on_surface_z) + side / 2])  # type: ignore[arg-type]
                    if centre is None else np.asarray(centre, dtype=np.float64))
        return cls(mass, np.eye(3) * mass * side**2 / 6, position,
                   f"cube m={mass:g} kg side={side:.4g} m")

    @classmethod
    def combine(cls, *parts: PlatformInertia, description: str = "") -> PlatformInertia:
        """Rigid union of several bodies: total mass, common mass centre, inertia about it."""
        if not parts:
            raise HexvibInputError("combine needs at least one body")
        mass = sum(part.mass for part in parts)
        centre = sum(part.mass * part.centre_of_mass for part in parts) / mass
        inertia = sum(
            part.inertia + _parallel_axis(part.mass, part.centre_of_mass - centre)
            for part in parts
        )
        text = description or " + ".join(part.description or f"{part.mass:g} kg" for part in parts)
        return cls(mass, inertia, centre, text)

    @classmethod
    def paper_default(cls, mass_kg: float = PAPER_PLATFORM_MASS) -> PlatformInertia:
        """The documented default: bare platform plus a steel payload cube on its top face.

        The bare platform is ``PAPER_PLATFORM_MASS`` = 40.6 kg with principal inertia
        ``PAPER_PLATFORM_INERTIA`` = (0.67, 0.67, 0.96) kg m^2 about the ``{P}`` origin; the
        payload ``mass_kg - 40.6`` kg is a steel cube (7850 kg/m^3) resting on the face at
        ``z = PAPER_PAYLOAD_SURFACE_Z`` = 20 mm in ``{P}``. Values and their derivation from
        Table 3: ``docs/hexvib_inertia.md``.

        Parameters
        ----------
        mass_kg : float
            Moving mass, platform plus payload [kg], >= 40.6.
        """
        mass = float(mass_kg)
        if not np.isfinite(mass) or mass < PAPER_PLATFORM_MASS - 1e-9:
            raise HexvibInputError(
                f"moving mass {mass_kg!r} kg is below the bare platform's "
                f"{PAPER_PLATFORM_MASS} kg (Appendix 1 minimum)"
            )
        platform = cls(PAPER_PLATFORM_MASS, np.diag(PAPER_PLATFORM_INERTIA), np.zeros(3),
                       "platform 40.6 kg, I=(0.67, 0.67, 0.96) kg m^2 (Table 3 fit)")
        payload = mass - PAPER_PLATFORM_MASS
        if payload <= 1e-9:
            return platform
        cube = cls.cube(payload, on_surface_z=PAPER_PAYLOAD_SURFACE_Z)
        return cls.combine(platform, cube,
                           description=f"{platform.description} + steel {cube.description} "
                           f"on z={PAPER_PAYLOAD_SURFACE_Z * PER_MM:g} mm")

    def scaled_to(self, mass_kg: float) -> PlatformInertia:
        """The same body with every mass element scaled to total ``mass_kg`` [kg]."""
        factor = float(mass_kg) / self.mass
        return PlatformInertia(self.mass * factor, self.inertia * factor, self.centre_of_mass,
                               f"{self.description} scaled to {float(mass_kg):g} kg")

    # -- derived ------------------------------------------------------------------------
    def about_origin(self) -> NDArray[np.float64]:
        """Inertia about the ``{P}`` origin, components in ``{P}`` [kg m^2] (parallel axis)."""
        return self.inertia + _parallel_axis(self.mass, self.centre_of_mass)

    def in_world(self, rotation: ArrayLike) -> NDArray[np.float64]:
        """``I_p`` (..., 3, 3): inertia about the ``{P}`` origin in ``{W}`` axes (Appendix 2)."""
        r = np.asarray(rotation, dtype=np.float64)
        return r @ self.about_origin() @ np.swapaxes(r, -1, -2)

    def mass_matrix_platform(self, *, form: MassForm = "paper") -> NDArray[np.float64]:
        """``M_V`` (6, 6) at ``R = I``, i.e. with components in ``{P}`` axes (module docstring)."""
        if form not in ("rigid_body", "paper"):
            raise HexvibInputError(f"unknown mass form {form!r} (use 'rigid_body' or 'paper')")
        matrix = np.zeros((6, 6))
        matrix[:3, :3] = self.mass * np.eye(3)
        matrix[3:, 3:] = self.about_origin()
        if form == "rigid_body":
            coupling = self.mass * cross_matrix(self.centre_of_mass)
            matrix[:3, 3:] = -coupling
            matrix[3:, :3] = coupling
        return matrix

    def mass_matrix(
        self, rotation: ArrayLike | None = None, *, form: MassForm = "paper"
    ) -> NDArray[np.float64]:
        """``M_V`` (..., 6, 6) in ``{W}`` at rotation(s) ``R`` (identity when None).

        ``M_V(R) = T M_V(I) T^T`` with ``T = diag(R, R)``, which rotates both the translational
        and the rotational components into ``{W}``.
        """
        base = self.mass_matrix_platform(form=form)
        if rotation is None:
            return base
        r = np.asarray(rotation, dtype=np.float64)
        t = block_rotation(r)
        matrix = t @ base @ np.swapaxes(t, -1, -2)
        return 0.5 * (matrix + np.swapaxes(matrix, -1, -2))


def block_rotation(rotation: NDArray[np.float64]) -> NDArray[np.float64]:
    """``T = diag(R, R)`` (..., 6, 6) for rotation(s) ``R`` (..., 3, 3)."""
    t = np.zeros((*rotation.shape[:-2], 6, 6))
    t[..., :3, :3] = rotation
    t[..., 3:, 3:] = rotation
    return t
