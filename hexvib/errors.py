"""Exception classes of :mod:`hexvib`; the command line maps any to one line and exit 2."""

from __future__ import annotations

import numpy as np

__all__ = [
    "HexvibError",
    "HexvibInputError",
    "LossFactorError",
    "MillingInputError",
    "ModeMatchError",
    "NearSingularPoseError",
    "PodTablesError",
    "SingularPoseError",
    "UpdateConvergenceError",
    "WorkspaceError",
]


class HexvibError(Exception):
    """Base class of every error raised by :mod:`hexvib`."""


class WorkspaceError(HexvibError, ValueError):
    """A pose puts a pod outside its allowed length range (or the pose is malformed).

    Parameters
    ----------
    message : str
        What is wrong, naming the pod and its length.
    pod : int, optional
        Pod number (1-6).
    length : float, optional
        That pod's length [m].
    """

    def __init__(self, message: str, *, pod: int | None = None, length: float | None = None):
        self.pod = pod
        self.length = length
        super().__init__(message)


class SingularPoseError(HexvibError, np.linalg.LinAlgError):
    """The inverse Jacobian is singular (or nearly so) at a pose."""

    def __init__(self, message: str, *, condition_number: float | None = None):
        self.condition_number = condition_number
        super().__init__(message)


class MillingInputError(HexvibError, ValueError):
    """A cutting condition or spindle-speed range is not usable (names the value)."""


class HexvibInputError(HexvibError, ValueError):
    """A model input (geometry, inertia, pose array, load) is not usable (names the value)."""


class NearSingularPoseError(SingularPoseError):
    """A pose is near singular: a pod-length error moves the platform more than the
    documented margin allows (:data:`hexvib.kinematics.NEAR_SINGULAR_GAIN`).

    Parameters
    ----------
    message : str
        What is wrong, naming the pose and the gain.
    condition_number : float, optional
        ``cond(J^-1)`` there.
    gain : float, optional
        Error gain there [1].
    """

    def __init__(self, message: str, *, condition_number: float | None = None,
                 gain: float | None = None):
        self.gain = gain
        super().__init__(message, condition_number=condition_number)


class ModeMatchError(HexvibError, ValueError):
    """A measured mode cannot be matched to a model mode (names the file, test and mode)."""


class UpdateConvergenceError(HexvibError, RuntimeError):
    """A model update stopped before converging; ``.last`` holds the last iterate.

    Parameters
    ----------
    message : str
        What happened, with the last iterate.
    last : dict, optional
        Parameter name -> value at the last iterate [SI].
    """

    def __init__(self, message: str, *, last: dict[str, float] | None = None):
        self.last = dict(last or {})
        super().__init__(message)


class PodTablesError(HexvibError, ValueError):
    """Per-pod tables are asked for but not six pods' worth are given (names the file)."""


class LossFactorError(HexvibError, ValueError):
    """A hysteretic loss factor outside ``[0, 1]`` (names the file or option and the value)."""
