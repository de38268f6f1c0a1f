"""Impact campaigns with faults mixed in: hits accepted / rejected against truth, FRF error.

Each campaign is one synthetic impact record (``modalid.synth.impact_record``: two modes,
200 Hz / zeta 0.02 and 520 Hz / zeta 0.015, fs 4096 Hz, one hit per second, 8 hits, 20 ms
pre-trigger, response noise 60 dB below the peak), with faults drawn per hit from its seed:

* double hit (probability 0.2): a rebound of 15-50 % of the peak 2-20 ms after it;
* overload (probability 0.15): the hit 1.2-2x harder, through a force ADC range of 150 N
  (the hits are 90-110 N);
* every campaign: a force offset of 0-5 N and a drift of -2..2 N/s.

A faulty hit is a double hit or a hit whose force signal, offset and drift included (what the
ADC sees), exceeds the range. For each campaign the hits
are classified by :func:`modalid.estimate.estimate_impact_frf` (default settings, and with
``force_range`` given), and the FRF error is the largest ``|H - H_exact|`` over 0 < f <= 466 Hz
(the pulse's -20 dB band) relative to max ``|H_exact|``, with and without baseline removal.

Run: ``python3 bench/impact_campaign.py [--campaigns N]``; prints a Markdown table.
"""

from __future__ import annotations

import argparse

import numpy as np

from modalid.errors import ImpactError
from modalid.estimate import estimate_impact_frf
from modalid.impact import ImpactSettings
from modalid.synth import ModalModel, Noise, impact_record

MODEL = ModalModel.from_stiffness([200.0, 520.0], [0.02, 0.015], [1e6, 3e6])
FS, SEGMENT, HITS, RANGE = 4096.0, 4096, 8, 150.0


def campaign(seed: int) -> tuple[object, set[int], float]:
    """The record, the faulty hit numbers (from 1) and the response noise rms."""
    rng = np.random.default_rng(seed)
    doubles, scale, faulty = [], {}, set()
    for j in range(HITS):
        if rng.random() < 0.2:
            doubles.append((j, float(rng.uniform(0.002, 0.02)), float(rng.uniform(0.15, 0.5))))
            faulty.add(j + 1)
        elif rng.random() < 0.15:
            scale[j] = float(rng.uniform(1.2, 2.0))
    offset, drift = float(rng.uniform(0, 5)), float(rng.uniform(-2, 2))
    unclipped = impact_record(MODEL, fs=FS, n_impacts=HITS, rng=seed, segment_samples=SEGMENT,
                              pretrigger=0.02, double_hits=doubles, hit_scale=scale,
                              force_offset=offset, force_drift=drift)
    noise = 1e-3 * float(np.max(np.abs(unclipped.signal("acc1"))))
    record = impact_record(MODEL, fs=FS, n_impacts=HITS, rng=seed, segment_samples=SEGMENT,
                           pretrigger=0.02, double_hits=doubles, hit_scale=scale,
                           force_offset=offset, force_drift=drift, force_range=RANGE,
                           response_noise=Noise(rms=noise))
    force = unclipped.signal("force")
    for j in range(HITS):  # an overload: the signal the ADC sees (offset included) beyond it
        if np.max(force[j * SEGMENT:(j + 1) * SEGMENT]) > RANGE:
            faulty.add(j + 1)
    return record, faulty, noise


def error(frf: object) -> float:
    freq = frf.freq
    exact = MODEL.receptance(freq) * (2j * np.pi * freq) ** 2
    band = (freq > 0) & (freq <= 466.0)
    return float(np.abs(frf.values - exact)[..., band].max() / np.abs(exact).max())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--campaigns", type=int, default=40)
    args = parser.parse_args()
    rows = {"default": [0, 0, 0, 0], "force range given": [0, 0, 0, 0]}
    errors = {True: [], False: []}
    failed = 0
    for seed in range(args.campaigns):
        record, faulty, _ = campaign(seed)
        for label, settings in (("default", ImpactSettings()),
                                ("force range given", ImpactSettings(force_range=RANGE))):
            try:
                frf, impact = estimate_impact_frf(record, settings=settings)
            except ImpactError:
                failed += 1
                continue
            rejected = {h.number for h in impact.hits if not h.accepted}
            row = rows[label]
            row[0] += len(faulty)
            row[1] += len(faulty - rejected)  # missed faults
            row[2] += HITS - len(faulty)
            row[3] += len(rejected - faulty)  # false rejections
            if label == "force range given":
                errors[True].append(error(frf))
                kept, _ = estimate_impact_frf(record, settings=ImpactSettings(
                    force_range=RANGE, remove_baseline=False))
                errors[False].append(error(kept))
    print(f"{args.campaigns} campaigns of {HITS} hits ({failed} runs with every hit "
          "rejected)\n")
    print("| settings | faulty hits | missed faults | clean hits | false rejections |")
    print("|---|---:|---:|---:|---:|")
    for label, (n_faulty, missed, n_clean, false) in rows.items():
        print(f"| {label} | {n_faulty} | {missed} | {n_clean} | {false} |")
    print("\n| baseline | FRF error, median | FRF error, worst |")
    print("|---|---:|---:|")
    for removed in (True, False):
        values = np.array(errors[removed])
        print(f"| {'removed (default)' if removed else 'kept (--keep-baseline)'} | "
              f"{np.median(values):.2e} | {values.max():.2e} |")


if __name__ == "__main__":
    main()
