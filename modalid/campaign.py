"""A pod test campaign: records -> FRFs -> fits -> stiffness for every test -> pod table.

Each test of a :class:`~modalid.manifest.Manifest` is run on its own: a test that fails
(a malformed entry of its own in the manifest, missing file or channel, dead channel, no peak
in its band, ...) is kept in the result with its error, and the others go on. The pod table is
built from the tests that succeeded.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from modalid.errors import ChannelError, ManifestError, ModalidError, PodTableError
from modalid.estimate import estimate_frf
from modalid.frf import FRF
from modalid.identify import ModalFit, ModeEstimate, fit_mdof, fit_mode
from modalid.io.read import read_record
from modalid.manifest import Manifest, TestSpec
from modalid.podtable import PodTable
from modalid.quality import RecordQuality, assess_quality, require_usable
from modalid.records import Record
from modalid.spectral import ForceExponentialWindow
from modalid.stiffness import PodStiffness, pod_stiffness

__all__ = ["CampaignResult", "TestResult", "pod_tables_by_pod", "run_campaign", "run_test"]

logger = logging.getLogger(__name__)

Progress = Callable[[str, int, int], None]
_LENGTH_RTOL = 1e-6  # manifest and record pod lengths must agree to this (file digits)


@dataclass(frozen=True, slots=True)
class TestResult:
    """What one test of a campaign gave, or why it failed.

    Parameters
    ----------
    spec : TestSpec
        The test as the manifest gave it.
    record : Record, optional
        The record read (None when reading failed).
    quality : RecordQuality, optional
        Data-quality flags of the record.
    frf : FRF, optional
        The estimated FRF of the response over the force.
    mode : ModeEstimate, optional
        The pod's mode in the test's band.
    fit : ModalFit, optional
        The MDOF fit the mode came from (``method = "lscf"`` or ``"plscf"``).
    stiffness : PodStiffness, optional
        K_Dyn, K_St (= K_T) and C (= C_T) of the pod.
    error : str, optional
        Why the test failed (None when it succeeded).
    survey : ModalFit, optional
        Every mode in the manifest's ``survey_band`` (pLSCF, automatic pole selection, with
        the stabilization chart); reported beside the pod mode, not used for K_T.
    survey_error : str, optional
        Why the survey fit failed (the test itself still counts).
    """

    __test__ = False  # not a pytest test class

    spec: TestSpec
    record: Record | None = None
    quality: RecordQuality | None = None
    frf: FRF | None = None
    mode: ModeEstimate | None = None
    fit: ModalFit | None = None
    stiffness: PodStiffness | None = None
    error: str | None = None
    survey: ModalFit | None = None
    survey_error: str | None = None

    @property
    def ok(self) -> bool:
        """Whether the test gave a pod stiffness."""
        return self.error is None and self.stiffness is not None

    @property
    def pod_length(self) -> float | None:
        """Pod length of the test [m] (manifest first, else the record's)."""
        if self.spec.pod_length is not None:
            return self.spec.pod_length
        return None if self.record is None else self.record.pod_length


@dataclass(frozen=True, slots=True)
class CampaignResult:
    """Every test of a campaign and the pod table built from those that succeeded.

    Parameters
    ----------
    manifest : Manifest
        The campaign.
    tests : tuple of TestResult
        One per manifest test, in manifest order.
    pod_table : PodTable, optional
        K_T(L), C_T(L) of the successful tests (None when no test succeeded).
    pod_table_error : str, optional
        Why no pod table could be built from the successful tests (conflicting duplicates).
    settings : Mapping
        Campaign-level settings (for provenance).
    """

    manifest: Manifest
    tests: tuple[TestResult, ...]
    pod_table: PodTable | None
    pod_table_error: str | None = None
    settings: Any = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "settings", MappingProxyType(dict(self.settings)))

    @property
    def failed(self) -> tuple[TestResult, ...]:
        """The tests that failed."""
        return tuple(test for test in self.tests if not test.ok)

    @property
    def ok(self) -> bool:
        """Whether every test succeeded and a pod table was built."""
        return not self.failed and self.pod_table is not None


def _estimate(record: Record, spec: TestSpec) -> FRF:
    settings = spec.settings
    window = settings.get("window", "hann")
    if "exp_decay" in settings:  # the manifest allows it with the force-exponential window only
        window = ForceExponentialWindow(decay_rate=settings["exp_decay"])
    return estimate_frf(
        record,
        inputs=[settings["force"]],
        outputs=[settings["response"]],
        estimator=settings.get("estimator", "H1"),
        window=window,
        df=settings.get("df"),
        nperseg=settings.get("nperseg"),
        overlap=settings.get("overlap"),
    )


def _dominant(fit: ModalFit) -> int:
    """Index of the mode with the highest receptance peak ``|A| / (2 zeta omega_n^2)``."""
    omega = 2.0 * np.pi * fit.f_n
    peak = np.abs(fit.modal_constants[:, 0, 0]) / (2.0 * fit.zeta * omega**2)
    return int(np.argmax(peak))


def _fit(frf: FRF, spec: TestSpec) -> tuple[ModeEstimate, ModalFit | None]:
    method = spec.settings.get("method", "sdof")
    if method in ("lscf", "plscf"):
        fit = fit_mdof(frf, spec.band, method=method)
        if fit.n_modes == 0:
            raise ManifestError(f"test '{spec.id}': no mode found in {spec.band} Hz")
        return fit.mode_estimate(_dominant(fit)), fit
    return fit_mode(frf, spec.band, method=method), None


def run_test(spec: TestSpec) -> TestResult:
    """Run one test; any :class:`~modalid.errors.ModalidError` is kept as its ``error``.

    A test whose manifest entry is malformed (``spec.error``) is not run: its result carries
    that reason.
    """
    if spec.error is not None:
        logger.warning("test %s failed: %s", spec.id, spec.error)
        return TestResult(spec, error=spec.error)
    record = quality = frf = mode = fit = None
    try:
        record = read_record(spec.record)
        for index, reason in record.source.skipped if record.source else ():
            logger.warning("test %s: %s: skipped set %d: %s", spec.id, spec.record, index,
                           reason)
        for role in ("force", "response"):
            name = spec.settings[role]
            if name not in record.channel_names:
                raise ChannelError(
                    name,
                    f"{role} channel named by test '{spec.id}' is not in the record "
                    f"(channels: {', '.join(record.channel_names)})",
                    spec.record,
                )
        quality = assess_quality(record)
        require_usable(record, [spec.settings["force"], spec.settings["response"]],
                       quality=quality)
        length = spec.pod_length
        if length is not None and record.pod_length is not None and not np.isclose(
            length, record.pod_length, rtol=_LENGTH_RTOL, atol=0.0
        ):
            raise ManifestError(
                f"test '{spec.id}': manifest pod length {length * 1e3:.3f} mm differs from "
                f"the record's {record.pod_length * 1e3:.3f} mm ({spec.record})"
            )
        length = length if length is not None else record.pod_length
        if length is None:
            raise ManifestError(
                f"test '{spec.id}': no pod length in the manifest or in {spec.record}"
            )
        frf = _estimate(record, spec)
        mode, fit = _fit(frf, spec)
        if mode.quality == "poor":
            logger.warning("test %s: fit error %.2g of the %s fit in %s Hz is above %g: "
                           "quality poor", spec.id, mode.fit_error, mode.method, spec.band,
                           mode.settings.get("max_fit_error", 0.2))
        stiffness = pod_stiffness(frf, mode, pod_length=length)
    except ModalidError as err:
        logger.warning("test %s failed: %s", spec.id, err)
        return TestResult(spec, record, quality, frf, mode, fit, error=str(err))
    survey, survey_error = _survey(frf, spec)
    return TestResult(spec, record, quality, frf, mode, fit, stiffness,
                      survey=survey, survey_error=survey_error)


def _survey(frf: FRF, spec: TestSpec) -> tuple[ModalFit | None, str | None]:
    """Every mode of the survey band, or why none could be fitted."""
    band = spec.settings.get("survey_band")
    if band is None:
        return None, None
    try:
        return fit_mdof(frf, (band[0], band[1]), method="plscf"), None
    except ModalidError as err:
        logger.warning("test %s: survey fit failed: %s", spec.id, err)
        return None, str(err)


_AGREE_SIGMA = 3.0  # repeated tests at one pod length must agree within this many sigma


def _row(test: TestResult) -> dict[str, Any]:
    s = test.stiffness
    assert s is not None
    return {
        "pod_length": test.pod_length,
        "k_t": s.k_static,
        "c_t": s.c_equiv,
        "f_n": s.f_n,
        "zeta": s.zeta,
        "f_n_std": s.f_n_std,
        "zeta_std": s.zeta_std,
        "k_t_std": s.k_static_std,
        "c_t_std": s.c_equiv_std,
        "label": test.spec.settings.get("label", test.spec.id),
    }


def _merge(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """One row from repeated tests at one pod length: inverse-variance means.

    Raises PodTableError when two repeats disagree by more than ``_AGREE_SIGMA`` combined
    standard deviations in K_T or C_T.
    """
    if len(rows) == 1:
        return rows[0]
    merged: dict[str, Any] = {"pod_length": rows[0]["pod_length"],
                              "label": "+".join(str(r["label"]) for r in rows)}
    for key in ("k_t", "c_t", "f_n", "zeta"):
        values = np.array([r[key] for r in rows])
        stds = np.array([r[f"{key}_std"] for r in rows])
        if key in ("k_t", "c_t"):
            spread = np.abs(values[:, None] - values[None, :])
            allowed = _AGREE_SIGMA * np.hypot(stds[:, None], stds[None, :])
            if np.any(spread > allowed):
                raise PodTableError(
                    f"tests {', '.join(str(r['label']) for r in rows)} at pod length "
                    f"{rows[0]['pod_length'] * 1e3:.2f} mm give conflicting {key}: "
                    f"{', '.join(f'{v:.4g}' for v in values)} (beyond {_AGREE_SIGMA:g} sigma)"
                )
        weights = 1.0 / np.maximum(stds, np.finfo(float).tiny) ** 2
        merged[key] = float(np.sum(weights * values) / np.sum(weights))
        merged[f"{key}_std"] = float(1.0 / np.sqrt(np.sum(weights)))
    return merged


def _pod_table(tests: tuple[TestResult, ...], manifest: Manifest) -> PodTable:
    groups: dict[float, list[dict[str, Any]]] = {}
    for test in tests:
        if test.ok:
            row = _row(test)
            groups.setdefault(round(float(row["pod_length"]), 9), []).append(row)
    files = {str(t.spec.record): t.record.source.sha256 for t in tests
             if t.ok and t.record is not None and t.record.source is not None}
    return PodTable.from_rows(
        [_merge(rows) for rows in groups.values()],
        provenance={"campaign": manifest.name, "manifest": str(manifest.path), "files": files},
    )


def pod_tables_by_pod(result: CampaignResult) -> dict[int, PodTable]:
    """One pod table per pod, from the successful tests that name their pod (``pod = 1..6``).

    Each table is built as the campaign's shared one (:func:`run_campaign`), from that pod's
    tests only. Tests that name no pod are in no table; whether six pods are covered is the
    caller's check (``hexvib.pods.PodTables.from_campaign``).

    Raises
    ------
    PodTableError
        Repeated tests of one pod at one length that conflict.
    """
    pods = sorted({int(t.spec.settings["pod"]) for t in result.tests if t.ok
                   and "pod" in t.spec.settings})
    return {pod: _pod_table(tuple(t for t in result.tests if t.spec.settings.get("pod") == pod),
                            result.manifest) for pod in pods}


def run_campaign(manifest: Manifest, *, progress: Progress | None = None) -> CampaignResult:
    """Run every test of ``manifest`` and build the pod table from those that succeed.

    Parameters
    ----------
    manifest : Manifest
        From :func:`modalid.manifest.read_manifest`.
    progress : callable, optional
        ``progress(test_id, done, total)`` after each test.

    Returns
    -------
    CampaignResult
        Never raises for a failing test: its error is in ``tests[i].error``. Repeated tests
        at one pod length are merged (inverse-variance means) when they agree within 3
        standard deviations; conflicting ones leave ``pod_table`` None and say why in
        ``pod_table_error``.
    """
    results = []
    for number, spec in enumerate(manifest.tests, start=1):
        results.append(run_test(spec))
        if progress is not None:
            progress(spec.id, number, len(manifest.tests))
    tests = tuple(results)
    table = None
    table_error = None
    if any(test.ok for test in tests):
        try:
            table = _pod_table(tests, manifest)
        except ModalidError as err:
            table_error = str(err)
    else:
        table_error = "no test of the campaign succeeded"
    return CampaignResult(manifest, tests, table, table_error)
