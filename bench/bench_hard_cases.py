"""Hard cases for automatic identification, every case over several noise seeds.

Run ``python3 bench/bench_hard_cases.py [--seeds N]``. The cases and the pass rule (every
true mode found, none spurious, f_n within 0.05 %, zeta within 5 %) are those of
``tests/modalid/test_hard_cases.py`` (its ``CASES``); the test suite runs the fast ones on one
seed, this runs all of them on ``--seeds`` seeds and prints, per case, the seeds passed and
the wall time of ``fit_mdof`` (median). ``--noise-scale`` multiplies every case's noise, to
find where a case starts to fail.
"""

from __future__ import annotations

import argparse
import importlib.util
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from modalid.errors import ModalidError
from modalid.identify import fit_mdof

_CASES_FILE = Path(__file__).resolve().parent.parent / "tests" / "modalid" / "test_hard_cases.py"


def _cases_module():
    spec = importlib.util.spec_from_file_location("hard_cases", _CASES_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main() -> None:
    """Run every case on every seed and print the pass counts."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=10, help="noise seeds per case (10)")
    parser.add_argument("--noise-scale", type=float, default=1.0,
                        help="multiply every case's noise level (1)")
    args = parser.parse_args()
    cases = _cases_module()
    print(f"{'case':<24} {'noise':>8} {'passed':>8} {'time [s]':>9}  first failure")
    for case in cases.CASES:
        case = replace(case, noise=case.noise * args.noise_scale)
        passed, times, first = 0, [], ""
        for seed in range(args.seeds):
            frf = cases.noisy_frf(case, seed)
            start = time.perf_counter()
            try:
                fit = fit_mdof(frf, case.band, method=case.method)
                problems = cases.check(case, fit)
            except ModalidError as err:
                problems = [f"error: {err}"]
            times.append(time.perf_counter() - start)
            passed += not problems
            first = first or (f"seed {seed}: {'; '.join(problems)}" if problems else "")
        print(f"{case.name:<24} {case.noise:>8.1e} {passed:>4}/{args.seeds:<3} "
              f"{np.median(times):>9.2f}  {first[:90]}")


if __name__ == "__main__":
    main()
