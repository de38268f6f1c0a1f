"""Benchmark of hexvib.uncertainty: the cost per pose of frequency standard deviations and of
Monte Carlo samples, and of one milling spindle-speed sweep (the unit of a workspace x samples x
spindle-speed sweep, ``docs/hexvib_uncertainty.md``).

Run: ``python3 bench/bench_uncertainty.py`` (about a minute on 2 cores). Prints the timings;
the numbers recorded in ``bench/README_uncertainty.md`` come from this script.
"""

from __future__ import annotations

import platform
import time

import numpy as np

from hexvib.dynamics import PlatformDynamics
from hexvib.geometry import HexapodGeometry
from hexvib.inertia import PlatformInertia
from hexvib.milling import paper_condition
from hexvib.modal import modal_analysis, modal_sweep
from hexvib.model import PlatformModel
from hexvib.pods import PodTables
from hexvib.pose import Pose
from hexvib.spindle import sweep_spindle_speed
from hexvib.uncertainty import frequency_uncertainty, monte_carlo, natural_frequencies_of
from modalid.podtable import PodTable


def _best(function, repeat: int = 3) -> float:
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return best


def _table() -> PodTable:
    paper = PodTable.paper_table1()
    return PodTable(paper.pod_length, paper.k_t, paper.c_t, zeta=paper.zeta,
                    k_t_std=0.01 * paper.k_t, c_t_std=0.03 * paper.c_t)


def main() -> None:
    geometry, inertia = HexapodGeometry.paper(), PlatformInertia.paper_default(65.0)
    rng = np.random.default_rng(3)
    n = 200
    poses = [Pose.from_mm_deg(*rng.uniform(-40, 40, 2), rng.uniform(790, 860),
                              *rng.uniform(-2, 2, 3)) for _ in range(n)]
    shared = _table()
    per_pod = PodTables(tuple(_table() for _ in range(6)))
    print(f"python {platform.python_version()}, numpy {np.__version__}; {n} random poses")

    def modes_only() -> None:
        for pose in poses:
            modal_analysis(PlatformModel.at_pose(geometry, pose, shared, inertia),
                           state_space=False)

    def with_std(pods: PodTable | PodTables) -> None:
        for pose in poses:
            frequency_uncertainty(PlatformModel.at_pose(geometry, pose, pods, inertia), pods)

    base = _best(modes_only) / n
    print(f"at_pose + modal_analysis per pose:            {base * 1e6:8.0f} us")
    for name, pods in (("shared table (3 K rows)", shared), ("per-pod tables (18 K rows)",
                                                              per_pod)):
        cost = _best(lambda p=pods: with_std(p)) / n
        print(f"at_pose + frequency_uncertainty, {name}: {cost * 1e6:8.0f} us "
              f"({cost / base:.1f}x)")
    batch = Pose(np.array([p.position for p in poses] * 50),
                 np.array([p.angles for p in poses] * 50))
    sweep = _best(lambda: modal_sweep(geometry, batch, shared, inertia)) / batch.shape[0]
    print(f"modal_sweep per pose (batched):               {sweep * 1e6:8.1f} us")
    samples = 100
    mc = _best(lambda: monte_carlo(natural_frequencies_of(geometry, poses[0], inertia),
                                   per_pod, n_samples=samples, rng=1, damping=False),
               repeat=1) / samples
    print(f"Monte Carlo, one sample at one pose (per-pod): {mc * 1e6:8.0f} us")
    dynamics = PlatformDynamics.from_model(PlatformModel.at_pose(geometry, poses[0], shared,
                                                                 inertia))
    cut = paper_condition("roughing", "up")
    milling = _best(lambda: sweep_spindle_speed(dynamics, cut, (200.0, 20000.0, 1.0)),
                    repeat=2)
    print(f"milling sweep, one pose, one cut, 200-20000 rpm by 1 rpm: {milling:.3f} s")


if __name__ == "__main__":
    main()
