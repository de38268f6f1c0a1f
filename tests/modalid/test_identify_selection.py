"""Automatic pole selection: doublets merged or kept, weak modes confirmed, stable columns not
taken listed with the reason (JSON, chart)."""

import logging
from dataclasses import replace

import numpy as np
import pytest
from modalid_datasets import dataset_path

from modalid.errors import FitError
from modalid.estimate import estimate_frf
from modalid.identify import PoleCluster, fit_lsfd, fit_mdof
from modalid.identify.mdof import _merge_doublets
from modalid.io.read import read_record
from modalid.plot import plot_stabilization
from modalid.synth import ModalModel


def _cluster(f_n, zeta, fraction, participation=None):
    pole = -zeta * 2 * np.pi * f_n + 1j * 2 * np.pi * f_n * np.sqrt(1 - zeta**2)
    vector = None if participation is None else np.asarray(participation, dtype=complex)
    return PoleCluster(f_n, zeta, pole, vector, np.zeros(0, dtype=np.int64), 0.0, 0.0,
                       fraction)


def test_sub_resolution_doublet_is_merged_into_the_more_stable_pole():
    # 0.1 Hz apart on 1 Hz lines: one peak the estimator split
    kept, rejected = _merge_doublets([_cluster(500.0, 0.001, 0.9), _cluster(500.1, 0.001, 0.5)],
                                     df=1.0)
    assert [c.f_n for c in kept] == [500.0]
    assert rejected[0].f_n == 500.1 and "merged into the pole at 500 Hz" in rejected[0].reason


def test_close_pair_3_percent_apart_stays_two():
    # 15 Hz apart, half-power half-widths 5 Hz: two peaks
    kept, rejected = _merge_doublets([_cluster(500.0, 0.01, 0.9), _cluster(515.0, 0.01, 0.9)],
                                     df=1.0)
    assert len(kept) == 2 and rejected == []


def test_participation_vectors_keep_a_true_doublet():
    # 0.5 Hz apart but seen by different references (MAC 0): two modes
    pair = [_cluster(500.0, 0.002, 0.9, [1, 0]), _cluster(500.5, 0.002, 0.8, [0, 1])]
    assert len(_merge_doublets(pair, df=1.0)[0]) == 2
    alike = [_cluster(500.0, 0.002, 0.9, [1, 0.1]), _cluster(500.5, 0.002, 0.8, [1, 0.12])]
    assert len(_merge_doublets(alike, df=1.0)[0]) == 1


@pytest.fixture(scope="module")
def closed_frf():
    record = read_record(dataset_path("pod_campaign") / "pod_closed.uff")
    return estimate_frf(record, inputs="force", outputs="acc", window="rect", nperseg=8192)


def test_weak_mode_of_the_bundled_record_is_found(closed_frf):
    # truth (modalid_datasets.generate): 1180 Hz zeta 0.020 with a modal stiffness 12x the
    # pod's, the pod at 2546 Hz zeta 0.033, 5300 Hz zeta 0.018; the 1180 Hz mode, below the
    # band of coherence 0.9, stabilizes over only 23 % of the survey's orders
    fit = fit_mdof(closed_frf, (500.0, 6400.0), method="plscf")
    np.testing.assert_allclose(fit.f_n, [1180.0, 2546.0, 5300.0], rtol=1e-3)
    np.testing.assert_allclose(fit.zeta, [0.020, 0.033, 0.018], rtol=0.05)
    assert fit.quality == "good"


def _with_heavy_mode():
    # a lightly damped mode and one at zeta 0.3, above the default zeta_max 0.2
    model = ModalModel(np.array([300.0, 600.0]), np.array([0.01, 0.3]),
                       np.array([1e3, 3e4])[:, None, None] * np.ones((2, 2, 1)))
    frf = model.frf(np.arange(0.0, 1000.5, 1.0), quantity="accelerance")
    rng = np.random.default_rng(0)
    return replace(frf, values=frf.values * (1 + 1e-4 * rng.standard_normal(frf.values.shape)))


def test_rejected_columns_are_listed_and_marked(caplog):
    with caplog.at_level(logging.WARNING, logger="modalid"):
        fit = fit_mdof(_with_heavy_mode(), (100.0, 1000.0), method="lscf")
    # the heavy mode is left out, with the reason, and the fit says it misses something
    np.testing.assert_allclose(fit.f_n, [300.0], rtol=1e-5)
    assert len(fit.rejected) == 1 and fit.rejected[0].f_n == pytest.approx(600.0, rel=1e-3)
    assert "above zeta_max 0.2" in fit.rejected[0].reason
    assert fit.quality == "poor"
    # the refinement, pulled towards the missing mode, was refused and said so
    assert "pulled by a mode the model lacks" in fit.settings["refine_failed"]
    assert "unrefined poles are reported" in caplog.text
    entry = fit.to_dict()
    assert entry["rejected"][0]["reason"] == fit.rejected[0].reason
    figure = plot_stabilization(fit.chart, selected=fit.f_n,
                                rejected=[p.f_n for p in fit.rejected])
    labels = figure.axes[0].get_legend_handles_labels()[1]
    assert "stable, not selected" in labels


def test_refinement_that_runs_away_is_refused():
    with pytest.raises(FitError, match="carried the pole at 300 Hz"):
        fit_lsfd(_with_heavy_mode(), (100.0, 1000.0), [300.0], [0.01], refine=True)


def test_noisy_mode_below_the_coherent_band_is_found_in_a_narrow_band(closed_frf):
    # 900-1500 Hz holds only the weak 1180 Hz mode, where the coherence is below 0.9: its
    # damping scatters over the orders (no column stable in damping), its frequency does not;
    # a single-mode fit confirms it. Noise there is ~5 % of the FRF: f_n to 0.2 %, zeta to 5 %
    fit = fit_mdof(closed_frf, (900.0, 1500.0), method="plscf", orders=range(2, 41, 2))
    np.testing.assert_allclose(fit.f_n, [1180.0], rtol=2e-3)
    np.testing.assert_allclose(fit.zeta, [0.020], rtol=0.05)
