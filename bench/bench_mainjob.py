"""Benchmark of the main job: where the time of ``hexvib run`` and ``hexvib map`` goes.

Run: ``python3 bench/bench_mainjob.py`` (about 3 minutes on 2 cores; ``--repeat N`` rounds,
best kept; ``--fast`` for the 25 rpm spindle-speed grid). In one run, for the bundled
campaign and the default map:

``hexvib run``
    identification (``run_campaign``), platform study (``run_platform_study``), the 21
    report figures rendered in this process one by one (the reference path) and in worker
    processes (:class:`modalid.report.render.FigureRenderer`, pool start included), the
    reports' HTML and data files with the figures already rendered, and the whole command
    as a subprocess (``hexvib run --output <tmp>``).
``hexvib map``
    the computation (sweep, resonance table, chatter, safe map: ``hexvib map --json``
    in this process, nothing written), its 20 figure files (16 distinct figures: cuts with
    identical amplitudes share one) serial and in workers, and the
    whole command as a subprocess (``hexvib map --output <tmp>``).

The target ratio is whole command / computation alone (identification + platform study for
``run``, the map computation for ``map``): at most 1.5. Wall times [s]; the machine is shared,
so rounds are interleaved and the best of each stage is kept; the CPU time of each stage
that runs in this process is printed beside it, a measure of the work that a loaded machine
distorts less. Numbers recorded in
``bench/README.md``.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import platform
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hexvib import plot_milling
from hexvib._cli_milling import _dynamics, _operation_condition
from hexvib.cli import build_parser
from hexvib.cli import main as hexvib_main
from hexvib.configurations import PAPER_CONFIGURATIONS, PAPER_OPERATIONS
from hexvib.report import write_platform_data, write_platform_report
from hexvib.report.figures import platform_figures
from hexvib.run import bundled_manifest
from hexvib.safemap import chatter_limits, safe_operation_map
from hexvib.spindle import sweep_spindle_speed
from hexvib.study import StudySettings, run_platform_study
from modalid.campaign import run_campaign
from modalid.io.results import write_campaign
from modalid.manifest import read_manifest
from modalid.report.figures import campaign_figures
from modalid.report.identification import write_identification_report
from modalid.report.render import FigureRenderer

CPU: dict[str, float] = {}
"""CPU time [s] of the last run of each stage that runs in this process, user + system (the
figure workers fork from a fork server this process does not wait for, so their time and the
commands' cannot be counted the same way)."""


def _cpu() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    return own.ru_utime + own.ru_stime


def _timed(function: Callable[[], Any], stage: str | None = None) -> tuple[float, Any]:
    cpu = _cpu()
    start = time.perf_counter()
    value = function()
    wall = time.perf_counter() - start
    if stage is not None:
        CPU[stage] = _cpu() - cpu
    return wall, value


def _render_all(figures: dict[str, Any]) -> None:
    for figure in figures.values():
        figure.image  # noqa: B018  (waits for the image)


def _command(argv: list[str], stage: str) -> float:
    env = dict(os.environ, MPLBACKEND="Agg")
    wall, _ = _timed(lambda: subprocess.run(argv, check=False, env=env,
                                            stdout=subprocess.DEVNULL,
                                            stderr=subprocess.DEVNULL))
    return wall


def run_round(settings: StudySettings, scratch: Path) -> dict[str, float]:
    """One round of ``hexvib run``'s stages; wall times [s]."""
    times: dict[str, float] = {}
    campaign = read_manifest(bundled_manifest())
    times["identification"], result = _timed(lambda: run_campaign(campaign), "identification")
    times["platform study"], study = _timed(
        lambda: run_platform_study(result.pod_table, settings=settings), "platform study")

    def serial() -> None:
        with FigureRenderer(workers=0):
            _render_all({**campaign_figures(result), **platform_figures(study)})

    def parallel() -> None:
        with FigureRenderer(preload=("hexvib.report.figures", "modalid.report.figures")):
            _render_all({**campaign_figures(result), **platform_figures(study)})

    times["figures, serial"], _ = _timed(serial, "figures, serial")
    times["figures, workers"], _ = _timed(parallel)
    folder = scratch / "stages"
    shutil.rmtree(folder, ignore_errors=True)
    (folder / "identification").mkdir(parents=True)
    times["data files"], _ = _timed(lambda: (write_campaign(result, folder / "identification"),
                                             write_platform_data(study, folder / "platform")),
                                    "data files")
    with FigureRenderer():
        _render_all({**campaign_figures(result), **platform_figures(study)})  # cached below
        times["HTML + data files, figures rendered"], _ = _timed(lambda: (
            write_identification_report(result, folder / "identification" / "report.html"),
            write_platform_report(study, folder / "platform", provenance={})),
            "HTML + data files, figures rendered")
    argv = [shutil.which("hexvib") or "hexvib", "run", "--output", str(scratch / "run")]
    if settings.fast:
        argv.append("--fast")
    times["hexvib run (command)"] = _command(argv, "hexvib run (command)")
    return times


def map_round(scratch: Path) -> dict[str, float]:
    """One round of ``hexvib map``'s stages; wall times [s]."""
    times: dict[str, float] = {}

    def compute() -> None:
        with contextlib.redirect_stdout(io.StringIO()):
            hexvib_main(["map", "--json"])

    times["computation (map --json, in process)"], _ = _timed(
        compute, "computation (map --json, in process)")
    args = build_parser().parse_args(["map"])
    operations = [_operation_condition(op, direction) for op, direction in PAPER_OPERATIONS]
    dynamics, _, _ = _dynamics(args, list(PAPER_CONFIGURATIONS))
    sweep = sweep_spindle_speed(dynamics, operations, tuple(args.rpm))
    chatter, lobes = chatter_limits(dynamics, operations, sweep.spindle_speed_rpm)
    safe_map = safe_operation_map(sweep, limit=args.limit, chatter_limit=chatter,
                                  axial_depth=[c.axial_depth for c in operations])

    def figures(workers: int | None) -> None:
        with FigureRenderer(workers=workers, preload=("hexvib.plot_milling",)):
            for _, figure in plot_milling.map_figures(sweep, lobes, safe_map, operations,
                                                      scratch):
                figure.image  # noqa: B018

    times["map figures, serial"], _ = _timed(lambda: figures(0), "map figures, serial")
    times["map figures, workers"], _ = _timed(lambda: figures(None))
    hexvib = shutil.which("hexvib") or "hexvib"
    times["hexvib map --json (command, no files)"] = _command(
        [hexvib, "map", "--json"], "hexvib map --json (command, no files)")
    times["hexvib map --output (command)"] = _command(
        [hexvib, "map", "--output", str(scratch / "map")], "hexvib map --output (command)")
    return times


def _best(rounds: list[dict[str, float]]) -> dict[str, float]:
    return {key: min(r[key] for r in rounds) for key in rounds[0]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=2, help="rounds (best kept; default 2)")
    parser.add_argument("--fast", action="store_true", help="25 rpm spindle-speed grid")
    args = parser.parse_args()
    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"load average {os.getloadavg()[0]:.2f} at start")
    settings = StudySettings(fast=args.fast)
    runs, maps = [], []
    with tempfile.TemporaryDirectory() as scratch:
        for _ in range(args.repeat):
            runs.append(run_round(settings, Path(scratch)))
            maps.append(map_round(Path(scratch)))
    print(f"load average {os.getloadavg()[0]:.2f} at the end")
    run, map_ = _best(runs), _best(maps)
    print("\nhexvib run" + (" --fast" if args.fast else "") + ", best wall time of each stage "
          "[s], CPU time of the last round [s]:")
    for key, value in run.items():
        print(f"  {key:<40} {value:7.2f}" + (f"  cpu {CPU[key]:7.2f}" if key in CPU else ""))
    computation = run["identification"] + run["platform study"]
    print(f"  whole command / computation alone: {run['hexvib run (command)']:.2f} / "
          f"{computation:.2f} = {run['hexvib run (command)'] / computation:.2f} (target 1.5)")
    cpu = CPU["identification"] + CPU["platform study"]
    print(f"  CPU time, figures serial / computation: {CPU['figures, serial']:.2f} / "
          f"{cpu:.2f} = {CPU['figures, serial'] / cpu:.2f}")
    print("\nhexvib map, best wall time of each stage [s], CPU time of the last round [s]:")
    for key, value in map_.items():
        print(f"  {key:<40} {value:7.2f}" + (f"  cpu {CPU[key]:7.2f}" if key in CPU else ""))
    computation = map_["computation (map --json, in process)"]
    whole = map_["hexvib map --output (command)"]
    print(f"  whole command / computation alone: {whole:.2f} / {computation:.2f} = "
          f"{whole / computation:.2f} (target 1.5)")
    cpu = CPU["computation (map --json, in process)"]
    print(f"  CPU time, figures serial / computation: {CPU['map figures, serial']:.2f} / "
          f"{cpu:.2f} = {CPU['map figures, serial'] / cpu:.2f}")


if __name__ == "__main__":
    sys.exit(main())
