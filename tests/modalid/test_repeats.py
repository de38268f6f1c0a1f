"""Honest uncertainty: the std of a fit covers the scatter between hits (jackknife over groups).

Known truth: impact records of the paper's closed pod (modalid.synth.impact_record, one hit per
segment, 10 % hit-to-hit force spread, 40 dB response noise), whose FRF is estimated with the
force-exponential window. The window correlates neighbouring lines, so the fit's own
(sandwich) covariance understates the spread 2-3x; the jackknife over hits does not.
"""

from dataclasses import replace

import numpy as np
import pytest

from modalid import cli
from modalid.estimate import estimate_frf
from modalid.identify import fit_lsfd, fit_sdof, with_repeat_uncertainty
from modalid.io import write_frf
from modalid.stiffness import pod_stiffness
from modalid.synth import ModalModel, Noise, impact_record

POD = ModalModel.from_stiffness(f_n=[2546.0], zeta=[0.033], k=[2.5e8])
SEGMENT = 8192
BAND = (2150.0, 2950.0)
K_EXACT = 1 / abs(POD.receptance(np.array([2546.0]))[0, 0, 0]) / (2 * 0.033)


def _hits(seed, n_hits):
    record = impact_record(POD, fs=16384, n_impacts=n_hits, rng=seed, segment_samples=SEGMENT,
                           response_noise=Noise(snr_db=40))
    frf = estimate_frf(record, window="force-exponential", nperseg=SEGMENT)
    groups = [estimate_frf(replace(record, samples=record.samples[:, j * SEGMENT:
                                                                   (j + 1) * SEGMENT]),
                           window="force-exponential", nperseg=SEGMENT)
              for j in range(n_hits)]
    return frf, groups


def test_three_hit_std_matches_the_hit_to_hit_spread():
    frf, groups = _hits(seed=7, n_hits=3)
    noise_only = fit_sdof(frf, BAND)
    mode = with_repeat_uncertainty(noise_only, groups)
    assert mode.std_kind == "repeats"
    assert mode.f_n == noise_only.f_n and mode.zeta == noise_only.zeta  # values unchanged
    assert mode.f_n_std >= noise_only.f_n_std and mode.zeta_std >= noise_only.zeta_std
    assert mode.settings["n_groups"] == 3
    # the fit of all hits averages them: its std should be the per-hit spread / sqrt(3)
    per_hit = np.array([[m.f_n, m.zeta] for m in (fit_sdof(g, BAND) for g in groups)])
    spread = per_hit.std(axis=0, ddof=1) / np.sqrt(3)
    ratio = np.array([mode.f_n_std, mode.zeta_std]) / spread
    assert np.all((ratio > 0.5) & (ratio < 2.0)), ratio  # within 2x, as required
    entry = mode.to_dict()
    assert entry["std_kind"] == "repeats"
    assert entry["f_n_std_noise"] == pytest.approx(noise_only.f_n_std)
    # K_T's std follows the widened covariance
    assert pod_stiffness(frf, mode).k_static_std > pod_stiffness(frf, noise_only).k_static_std


@pytest.mark.slow
def test_z_scores_over_50_seeds_have_unit_spread():
    z_noise, z = [], []
    for seed in range(50):
        frf, groups = _hits(seed, n_hits=10)
        plain = fit_sdof(frf, BAND)
        mode = with_repeat_uncertainty(plain, groups)
        for target, fit in ((z_noise, plain), (z, mode)):
            k = pod_stiffness(frf, fit)
            target.append([(fit.f_n - 2546.0) / fit.f_n_std, (fit.zeta - 0.033) / fit.zeta_std,
                           (k.k_static - K_EXACT) / k.k_static_std])
    spread = np.std(z, axis=0)
    # 50 z-scores estimate their spread to ~10 % (1 sigma); 10 groups add ~5 %
    assert np.all((spread > 0.8) & (spread < 1.25)), spread
    assert np.all(np.std(z_noise, axis=0) > 1.5)  # the noise-only std understates


def test_repeat_uncertainty_refuses_what_it_cannot_do():
    frf, groups = _hits(seed=1, n_hits=3)
    mode = fit_sdof(frf, BAND)
    with pytest.raises(ValueError, match="at least 3 groups"):
        with_repeat_uncertainty(mode, groups[:2])
    shorter = replace(groups[1], freq=groups[1].freq[:-1], values=groups[1].values[..., :-1],
                      coherence=None)
    with pytest.raises(ValueError, match="group 2 of 3"):
        with_repeat_uncertainty(mode, [groups[0], shorter, groups[2]])
    mdof = fit_lsfd(frf, BAND, [mode.f_n], [mode.zeta]).mode_estimate(0)
    with pytest.raises(ValueError, match="single-mode fit"):
        with_repeat_uncertainty(mdof, groups)


def test_fit_groups_on_the_command_line(tmp_path, capsys):
    frf, groups = _hits(seed=3, n_hits=3)
    main = tmp_path / "all.uff"
    write_frf(frf, main)
    files = []
    for j, group in enumerate(groups):
        files.append(str(tmp_path / f"hit{j + 1}.uff"))
        write_frf(group, tmp_path / f"hit{j + 1}.uff")
    assert cli.main(["fit", str(main), "--band", "2150", "2950", "--groups", *files]) == 0
    out = capsys.readouterr().out
    assert "(std from the scatter between groups)" in out
    assert cli.main(["fit", str(main), "--band", "2150", "2950", "--groups", *files[:2]]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--groups: 2 file(s)" in err
