"""Exception and warning classes of :mod:`modalid`.

Every error subclasses a builtin so that callers may catch ``ValueError`` or ``RuntimeError``;
the command line maps any :class:`ModalidError` to one line on stderr and exit code 2.
This module imports nothing from the package.
"""

from __future__ import annotations

__all__ = [
    "ChannelError",
    "ClippedChannelWarning",
    "CommandLineError",
    "ExtrapolationError",
    "FitError",
    "ImpactError",
    "ImpactWarning",
    "InputFileError",
    "LowCoherenceWarning",
    "ManifestError",
    "ModalidError",
    "ModalidWarning",
    "OffsetWarning",
    "OutputPathError",
    "PodTableError",
    "PodTableOrderWarning",
    "SettingError",
    "UnitError",
]


class ModalidError(Exception):
    """Base class of every error raised by :mod:`modalid`."""


class InputFileError(ModalidError, ValueError):
    """A file cannot be read: missing, truncated, garbled or of the wrong content.

    Parameters
    ----------
    path : str
        The file.
    message : str
        What is wrong.
    location : str, optional
        Where in the file, for example ``"set 3"`` or ``"line 41"``.
    """

    def __init__(self, path: object, message: str, location: str | None = None) -> None:
        self.path = str(path)
        self.location = location
        where = f"{self.path} ({location})" if location else self.path
        super().__init__(f"{where}: {message}")


class ChannelError(ModalidError, ValueError):
    """A channel is missing, duplicated, dead, clipped or holds NaN / inf samples."""

    def __init__(self, channel: str, message: str, path: object | None = None) -> None:
        self.channel = channel
        self.path = None if path is None else str(path)
        prefix = f"{self.path}: " if path is not None else ""
        super().__init__(f"{prefix}channel '{channel}': {message}")


class UnitError(ModalidError, ValueError):
    """A unit string is unknown or does not fit the expected quantity."""

    def __init__(self, unit: str, message: str, expected: str | None = None) -> None:
        self.unit = unit
        self.expected = expected
        super().__init__(message)


class FitError(ModalidError, RuntimeError):
    """A modal fit cannot be made: band outside the data, no peak, no convergence."""

    def __init__(self, message: str, band: tuple[float, float] | None = None) -> None:
        self.band = band
        super().__init__(message)


class ExtrapolationError(ModalidError, ValueError):
    """A value lies outside the range a table was measured over.

    Parameters
    ----------
    value : float
        The value [SI].
    valid_range : (float, float)
        The measured range [SI].
    what : str
        What the value is, for example ``"pod length"``.
    unit, scale : str, float
        Unit and factor from SI of the message (for example ``"mm"``, ``1e3``).
    hint : str
        How to go on, ending the message.
    """

    def __init__(self, value: float, valid_range: tuple[float, float], what: str, *,
                 unit: str = "", scale: float = 1.0,
                 hint: str = "pass extrapolate=True to allow it") -> None:
        self.value = value
        self.valid_range = valid_range
        suffix = f" {unit}" if unit else ""
        super().__init__(
            f"{what} {value * scale:g}{suffix} is outside the tested range "
            f"[{valid_range[0] * scale:g}, {valid_range[1] * scale:g}]{suffix}; {hint}"
        )


class PodTableError(ModalidError, ValueError):
    """A pod table is inconsistent: duplicate lengths with conflicting values, bad values."""


class ManifestError(ModalidError, ValueError):
    """A test-campaign manifest names missing files, channels or malformed entries."""


class OutputPathError(ModalidError, ValueError):
    """An output would overwrite an input file or cannot be written."""


class ModalidWarning(UserWarning):
    """Base class of the warnings issued by :mod:`modalid`."""


class PodTableOrderWarning(ModalidWarning):
    """A pod table's rows were not in increasing pod length and were sorted."""


class LowCoherenceWarning(ModalidWarning):
    """The coherence in a band used for identification is low."""


class ClippedChannelWarning(ModalidWarning):
    """A channel shows flat tops at its extreme values (clipping) and is used anyway."""


class CommandLineError(ModalidError, ValueError):
    """A command-line argument is not usable (names the option and the value)."""


class SettingError(ModalidError, ValueError):
    """An environment setting has a value the package cannot use (the variable is named)."""


class ImpactError(ModalidError, ValueError):
    """An impact test cannot be processed: no hit above the trigger, every hit rejected,
    records of different sampling rates (names the file and the hit where known)."""


class ImpactWarning(ModalidWarning):
    """An impact-test fact the user must know: hits rejected or kept, an impulsive force
    processed as asked, an exponential window added."""


class OffsetWarning(ModalidWarning):
    """A channel carries an offset that the chosen window and detrending do not remove."""
