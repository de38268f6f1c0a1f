"""The pod test-campaign manifest: which records, at which pod length, with which settings.

A manifest is a TOML file::

    [campaign]
    name = "pod-campaign"            # names the report folder
    description = "one pod, three extensions"

    [defaults]                       # apply to every [[test]] unless it overrides them
    force = "force"                  # force channel name
    response = "acc"                 # response channel name
    band = [2000.0, 3100.0]          # band of the pod's axial mode [Hz]
    estimator = "H1"                 # H1 | H2 | Hv
    window = "rect"                  # hann | rect | force-exponential
    df = 2.0                         # frequency resolution [Hz] (or nperseg = 8192)
    overlap = 0.0                    # segment overlap fraction
    method = "sdof"                  # sdof | circle | halfpower | peak | lscf
    survey_band = [500.0, 6400.0]    # optional: every mode in this band by pLSCF, with its
                                     # stabilization chart (reported, not used for K_T)
    damping = "viscous"              # optional: platform damping model, viscous | hysteretic

    [[test]]
    id = "closed"
    record = "pod_closed.uff"        # relative to the manifest's folder
    pod_length_mm = 760.2            # or pod_length = 0.7602 (metres)
    pod = 1                          # optional: which of the six pods (per-pod tables)

Paths are resolved against the manifest's folder.

Schema (every key is checked for type and range; an unknown table or key is refused with the
list of known ones):

* top level: ``[campaign]`` (table), ``[defaults]`` (table), ``[[test]]`` (array of tables,
  at least one), nothing else.
* ``[campaign]``: ``name`` (text usable as a folder name: no ``/``, ``\\``, not ``.`` or
  ``..``; default the manifest's file name without suffix), ``description`` (text).
* settings, in ``[defaults]`` or in a test (the test's value wins): ``force``, ``response``
  (channel names, non-empty text); ``band``, ``survey_band`` (``[f_min, f_max]`` [Hz],
  finite, ``0 <= f_min < f_max``); ``estimator`` (``H1`` | ``H2`` | ``Hv``); ``window``
  (``hann`` | ``rect`` | ``force-exponential``); ``df`` (finite > 0 [Hz]) or ``nperseg``
  (integer >= 2), not both in one table (a test that gives one replaces the defaults' other);
  ``overlap`` (finite, ``0 <= overlap < 1``); ``method`` (``sdof`` | ``circle`` |
  ``halfpower`` | ``peak`` | ``lscf`` | ``plscf``); ``exp_decay`` (decay rate of the
  ``force-exponential`` window [1/s], finite >= 0, only with that window).
* ``[defaults]`` only: ``damping`` (``viscous`` | ``hysteretic``), the platform damping model
  the pod tests are read with (:attr:`Manifest.damping`; ``hexvib.damping``), default
  ``viscous``.
* a test: ``id`` (letters, digits, ``_ - .``; names the test's output files; default
  ``test<n>``), ``record`` (file name, text), ``pod_length_mm`` [mm] or ``pod_length`` [m]
  (finite > 0, not both), ``label`` (text), ``pod`` (integer 1-6: the pod tested, for
  per-pod tables; kept in the test's settings), and any setting. ``force``, ``response`` and
  ``band`` must be given, in the test or in ``[defaults]``.

Which errors stop what:

* **Whole manifest** (:func:`read_manifest` raises :class:`~modalid.errors.ManifestError`
  naming the file and the key, and nothing runs): the file cannot be read or is not TOML; its
  last line has no line end (as for CSV files: the file may be cut short, and a cut inside a
  number or before a ``[[test]]`` would read as another valid manifest); an
  unknown top-level table or key; a malformed ``[campaign]`` or ``[defaults]`` (they concern
  every test); ``test`` missing, empty, or an entry that is not a table; an ``id`` malformed
  or used twice (ids name the output files).
* **One test** (the test is kept with :attr:`TestSpec.error` set, the campaign reports it
  failed with that reason and runs the others, and the command exits 1): a malformed or
  unknown key of that test, a missing ``record``, ``force``, ``response`` or ``band``, a bad
  pod length; and, when the campaign runs, a record file that does not exist or cannot be read.
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from modalid.errors import ManifestError

__all__ = ["Manifest", "TestSpec", "read_manifest"]


class _InvalidValueError(ValueError):
    """A value that does not fit its key (message without file or key)."""


def _text(value: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        raise _InvalidValueError(f"must be non-empty text, got {value!r}")
    return value


def _choice(*options: str) -> Callable[[Any], str]:
    def parse(value: Any) -> str:
        if value not in options:
            raise _InvalidValueError(f"must be one of {', '.join(options)}, got {value!r}")
        return str(value)

    return parse


def _number(value: Any, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _InvalidValueError(f"must be a number [{unit}], got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise _InvalidValueError(f"must be finite [{unit}], got {value!r}")
    return number


def _positive(unit: str) -> Callable[[Any], float]:
    def parse(value: Any) -> float:
        number = _number(value, unit)
        if number <= 0:
            raise _InvalidValueError(f"must be > 0 [{unit}], got {value!r}")
        return number

    return parse


def _non_negative(value: Any) -> float:
    number = _number(value, "1/s")
    if number < 0:
        raise _InvalidValueError(f"must be >= 0 [1/s], got {value!r}")
    return number


def _fraction(value: Any) -> float:
    number = _number(value, "1")
    if not 0.0 <= number < 1.0:
        raise _InvalidValueError(f"must be a fraction in [0, 1), got {value!r}")
    return number


def _segment(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 2:
        raise _InvalidValueError(f"must be an integer >= 2 [samples], got {value!r}")
    return value


def _band(value: Any) -> list[float]:
    if (not isinstance(value, list) or len(value) != 2
            or any(isinstance(v, bool) or not isinstance(v, int | float) for v in value)):
        raise _InvalidValueError(f"must be [f_min, f_max] in Hz, got {value!r}")
    low, high = (float(v) for v in value)
    if not (math.isfinite(low) and math.isfinite(high) and 0.0 <= low < high):
        raise _InvalidValueError(
            f"must be [f_min, f_max] in Hz with 0 <= f_min < f_max, got {value!r}")
    return [low, high]


_SETTINGS: dict[str, Callable[[Any], Any]] = {
    "force": _text,
    "response": _text,
    "band": _band,
    "estimator": _choice("H1", "H2", "Hv"),
    "window": _choice("hann", "rect", "force-exponential"),
    "df": _positive("Hz"),
    "nperseg": _segment,
    "overlap": _fraction,
    "method": _choice("sdof", "circle", "halfpower", "peak", "lscf", "plscf"),
    "exp_decay": _non_negative,
    "survey_band": _band,
}
_TEST_KEYS = ("id", "record", "pod_length", "pod_length_mm", "label", "pod", *_SETTINGS)
_PLATFORM_DEFAULTS: dict[str, Callable[[Any], Any]] = {
    "damping": _choice("viscous", "hysteretic"),
}
_CAMPAIGN_KEYS = ("name", "description")
_TOP_KEYS = ("campaign", "defaults", "test")
_REQUIRED = ("force", "response", "band")
_ID = re.compile(r"[A-Za-z0-9_.\-]+")


def _known(keys: tuple[str, ...] | Mapping[str, Any]) -> str:
    return ", ".join(keys)


@dataclass(frozen=True, slots=True)
class TestSpec:
    """One pod test of a campaign.

    Parameters
    ----------
    id : str
        Unique test name.
    record : Path
        The record file (absolute path).
    pod_length : float or None
        Pod extension length of the test [m].
    settings : Mapping
        Channel names, band [Hz], estimator, window, resolution and fit method (for a test
        with an ``error``, the settings that were valid).
    error : str, optional
        Why the manifest's entry for this test is not usable (names the manifest, the test
        and the key); the campaign reports the test failed with it. None for a usable test.
    """

    __test__ = False  # not a pytest test class

    id: str
    record: Path
    pod_length: float | None
    settings: Mapping[str, Any] = field(default_factory=dict)
    error: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "settings", MappingProxyType(dict(self.settings)))

    @property
    def band(self) -> tuple[float, float]:
        """Band of the pod mode [Hz]."""
        low, high = self.settings["band"]
        return float(low), float(high)


@dataclass(frozen=True, slots=True)
class Manifest:
    """A parsed campaign manifest (``damping``: the ``[defaults]`` platform damping model)."""

    path: Path
    name: str
    description: str
    tests: tuple[TestSpec, ...]
    damping: str = "viscous"


def _table(data: Mapping[str, Any], key: str, path: Path) -> dict[str, Any]:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise ManifestError(f"{path}: [{key}] must be a table, got {value!r}")
    return value


def _settings(raw: Mapping[str, Any], where: str) -> dict[str, Any]:
    """Checked settings of one table; ManifestError naming ``where`` and the key."""
    parsed = {}
    for key, value in raw.items():
        if key in _SETTINGS:
            try:
                parsed[key] = _SETTINGS[key](value)
            except _InvalidValueError as err:
                raise ManifestError(f"{where}: {key} {err}") from None
    if "df" in parsed and "nperseg" in parsed:
        raise ManifestError(f"{where}: give df [Hz] or nperseg [samples], not both")
    return parsed


def _pod_length(raw: Mapping[str, Any], where: str) -> float | None:
    if "pod_length" in raw and "pod_length_mm" in raw:
        raise ManifestError(f"{where}: give pod_length [m] or pod_length_mm, not both")
    for key, unit, scale in (("pod_length", "m", 1.0), ("pod_length_mm", "mm", 1e-3)):
        if key in raw:
            try:
                return _positive(unit)(raw[key]) * scale
            except _InvalidValueError as err:
                raise ManifestError(f"{where}: {key} {err}") from None
    return None


def _test(raw: dict[str, Any], test_id: str, defaults: Mapping[str, Any], folder: Path,
          where: str) -> TestSpec:
    """One test; a problem of its own entry is kept as its ``error``, not raised."""
    record = (folder / "(no usable record)").resolve()
    length = None
    settings = {key: value for key, value in defaults.items()
                if not ({"df", "nperseg"} & set(raw) and key in ("df", "nperseg"))}
    try:
        unknown = [key for key in raw if key not in _TEST_KEYS]
        if unknown:
            raise ManifestError(f"{where}: unknown key(s) {', '.join(unknown)} (known: "
                                f"{_known(_TEST_KEYS)})")
        if "record" in raw:
            try:
                record = (folder / _text(raw["record"])).resolve()
            except _InvalidValueError as err:
                raise ManifestError(f"{where}: record {err}") from None
        else:
            raise ManifestError(f"{where}: no 'record' given")
        length = _pod_length(raw, where)
        settings.update(_settings(raw, where))
        if "label" in raw:
            try:
                settings["label"] = _text(raw["label"])
            except _InvalidValueError as err:
                raise ManifestError(f"{where}: label {err}") from None
        if "pod" in raw:
            pod = raw["pod"]
            if isinstance(pod, bool) or not isinstance(pod, int) or not 1 <= pod <= 6:
                raise ManifestError(f"{where}: pod must be an integer 1-6, got {pod!r}")
            settings["pod"] = pod
        missing = [key for key in _REQUIRED if key not in settings]
        if missing:
            raise ManifestError(f"{where}: {', '.join(repr(k) for k in missing)} not given "
                                "(in the test or [defaults])")
        if "exp_decay" in settings and settings.get("window") != "force-exponential":
            raise ManifestError(f"{where}: exp_decay applies to window = 'force-exponential' "
                                f"only, the window is {settings.get('window', 'hann')!r}")
    except ManifestError as err:
        return TestSpec(id=test_id, record=record, pod_length=length, settings=settings,
                        error=str(err))
    return TestSpec(id=test_id, record=record, pod_length=length, settings=settings)


def read_manifest(path: str | Path) -> Manifest:
    """Parse and check a campaign manifest (TOML, see the module docstring).

    Returns
    -------
    Manifest
        Every ``[[test]]`` in order; a test whose own entry is malformed carries the reason
        in :attr:`TestSpec.error` (the campaign reports it failed and runs the others).

    Raises
    ------
    ManifestError
        If the whole manifest is unusable: unreadable, not TOML, an unknown top-level table
        or key, a malformed ``[campaign]`` or ``[defaults]``, no tests, an entry that is not
        a table, a malformed or repeated id. The message names the manifest and the key
        (and the test's number and id).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
        data = tomllib.loads(text)
    except FileNotFoundError as err:
        raise ManifestError(f"{path}: manifest not found") from err
    except IsADirectoryError as err:
        raise ManifestError(f"{path}: is a folder, not a manifest file") from err
    except OSError as err:
        raise ManifestError(f"{path}: cannot read the manifest ({err.strerror or err})") from err
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise ManifestError(f"{path}: not a valid TOML manifest ({err})") from err
    if text.strip() and not text.endswith(("\n", "\r")):
        raise ManifestError(f"{path}: the last line has no line end, so the file may be cut "
                            "short (a cut inside a number or before a [[test]] reads as a "
                            "valid, different manifest); end the file with a line end")
    unknown = [key for key in data if key not in _TOP_KEYS]
    if unknown:
        raise ManifestError(f"{path}: unknown top-level table(s) or key(s) "
                            f"{', '.join(unknown)} (known: [campaign], [defaults], [[test]])")
    campaign = _table(data, "campaign", path)
    unknown = [key for key in campaign if key not in _CAMPAIGN_KEYS]
    if unknown:
        raise ManifestError(f"{path}: unknown key(s) {', '.join(unknown)} in [campaign] "
                            f"(known: {_known(_CAMPAIGN_KEYS)})")
    name = campaign.get("name", path.stem)
    if (not isinstance(name, str) or not name.strip() or name in (".", "..")
            or any(c in name for c in "/\\\0")):
        raise ManifestError(f"{path}: [campaign] name must be text usable as a folder name "
                            f"(no '/', not '.' or '..'), got {name!r}")
    description = campaign.get("description", "")
    if not isinstance(description, str):
        raise ManifestError(f"{path}: [campaign] description must be text, got {description!r}")
    raw_defaults = _table(data, "defaults", path)
    unknown = [key for key in raw_defaults if key not in _SETTINGS
               and key not in _PLATFORM_DEFAULTS]
    if unknown:
        raise ManifestError(f"{path}: unknown key(s) {', '.join(unknown)} in [defaults] "
                            f"(known: {_known((*_SETTINGS, *_PLATFORM_DEFAULTS))})")
    defaults = _settings(raw_defaults, f"{path}: [defaults]")
    damping = "viscous"
    if "damping" in raw_defaults:
        try:
            damping = _PLATFORM_DEFAULTS["damping"](raw_defaults["damping"])
        except _InvalidValueError as err:
            raise ManifestError(f"{path}: [defaults] damping {err}") from None
    tests_raw = data.get("test", [])
    if not isinstance(tests_raw, list) or not tests_raw:
        raise ManifestError(f"{path}: no [[test]] entries")
    folder = path.parent
    tests: list[TestSpec] = []
    seen: dict[str, int] = {}
    for number, raw in enumerate(tests_raw, start=1):
        if not isinstance(raw, dict):
            raise ManifestError(f"{path}: test {number} must be a [[test]] table, got {raw!r}")
        test_id = raw.get("id", f"test{number}")
        if not isinstance(test_id, str) or not _ID.fullmatch(test_id):
            raise ManifestError(f"{path}: test {number}: id must be letters, digits, '_', '-' "
                                f"or '.', got {test_id!r}")
        if test_id in seen:
            raise ManifestError(f"{path}: test {number} '{test_id}': id used twice (also test "
                                f"{seen[test_id]})")
        seen[test_id] = number
        where = f"{path}: test {number} '{test_id}'"
        tests.append(_test(raw, test_id, defaults, folder, where))
    return Manifest(
        path=path.resolve(),
        name=name,
        description=description,
        tests=tuple(tests),
        damping=damping,
    )
