"""Benchmark: a full machining map, 6 heights x 2 payloads x 4 cuts x 20,000 spindle speeds.

Run ``python3 bench/bench_milling.py``. Prints the wall time of each stage, the peak resident
memory and the ratio to a naive baseline (a direct 6 x 6 solve per (speed, harmonic), timed on
a subset of speeds and extrapolated). Results are in bench/README_milling.md.
"""

from __future__ import annotations

import resource
import time

import numpy as np

from hexvib.configurations import TableConfiguration, paper_operations
from hexvib.dynamics import PlatformDynamics
from hexvib.milling import force_harmonics, harmonics_for_accuracy
from hexvib.pose import Pose
from hexvib.response import load_matrix
from hexvib.safemap import chatter_limits, safe_operation_map
from hexvib.spindle import sweep_spindle_speed


def naive_seconds_per_speed(dynamics: PlatformDynamics, n_speeds: int = 200) -> float:
    """Direct solve of (K - w^2 M + j w C) X = F_V for every harmonic, then the time history."""
    cut = paper_operations()[0]
    n_harm = harmonics_for_accuracy(cut)
    load = force_harmonics(cut, n_harm).platform_load()
    rhs = -load_matrix(dynamics.model.rotation, dynamics.tool_point) @ load
    model = dynamics.model
    speeds = np.linspace(200.0, 20000.0, n_speeds)
    start = time.perf_counter()
    for speed in speeds:
        omega = 2 * np.pi * speed * cut.n_teeth / 60.0 * np.arange(n_harm + 1)
        x = np.empty((6, n_harm + 1), dtype=complex)
        for k, w in enumerate(omega):
            x[:, k] = np.linalg.solve(model.stiffness - w**2 * model.mass
                                      + 1j * w * model.damping, rhs[:, k])
        t = np.linspace(0.0, 1.0, 256, endpoint=False)
        history = (x @ np.exp(2j * np.pi * np.outer(np.arange(n_harm + 1), t))).real
        np.ptp(history, axis=1)
    return (time.perf_counter() - start) / n_speeds


def main() -> None:
    heights = np.linspace(710.0, 930.0, 6)
    masses = (40.6, 90.6)
    configurations = [TableConfiguration(number=i, label=f"Z {z:g} mm, {m:g} kg",
                                         pose=Pose.from_mm_deg(0, 0, z), mass=m)
                      for i, (z, m) in enumerate((z, m) for z in heights for m in masses)]
    cuts = paper_operations()
    speeds = np.linspace(200.0, 20000.0, 20000)

    t0 = time.perf_counter()
    dynamics = [PlatformDynamics.from_configuration(c) for c in configurations]
    t1 = time.perf_counter()
    sweep = sweep_spindle_speed(dynamics, cuts, speeds)
    t2 = time.perf_counter()
    limits, _ = chatter_limits(dynamics, cuts, sweep.spindle_speed_rpm)
    t3 = time.perf_counter()
    safe = safe_operation_map(sweep, limit=10e-6, chatter_limit=limits,
                              axial_depth=[c.axial_depth for c in cuts])
    safe.safe_fraction()
    t4 = time.perf_counter()
    peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0

    n_points = len(dynamics) * len(cuts) * sweep.spindle_speed_rpm.size
    naive = naive_seconds_per_speed(dynamics[-1]) * len(dynamics) * len(cuts) * speeds.size
    total = t4 - t0
    print(f"map: {len(dynamics)} configurations x {len(cuts)} cuts x "
          f"{sweep.spindle_speed_rpm.size} speeds ({speeds.size} uniform + resonance speeds) "
          f"= {n_points} steady states, K_force = {sweep.force_harmonics}")
    print(f"  platform modes      {t1 - t0:7.3f} s")
    print(f"  spindle sweep       {t2 - t1:7.3f} s")
    print(f"  chatter limits      {t3 - t2:7.3f} s")
    print(f"  safe map            {t4 - t3:7.3f} s")
    print(f"  total               {total:7.3f} s   peak RSS {peak_mib:.0f} MiB")
    print(f"naive direct solve (extrapolated from 200 speeds): {naive:.0f} s; "
          f"ratio naive / this = {naive / total:.0f}")


if __name__ == "__main__":
    main()
