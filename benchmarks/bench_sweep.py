"""A 16-run `hoverfmu sweep` with the pythonfmu and the native FMUs, on 1 and on 2 Dask workers, in one run.

The sweep: hawkmoth and hoverfly x w0 in (0.2, 0.3, -0.2, -0.3) m/s x delay
0 and 0.047 s, ES J = z^2, 10 s each (every run completes, so the tasks are
of similar length).  For each worker count a LocalCluster is started (timed
apart: worker processes, imports and the FMUs of both kinds shipped), then
--repeat rounds run the sweep once per kind, into fresh folders: both kinds
see the same cluster and the same load.  The sweep time is from submitting
the first task to storing the last row (results.csv included); figures are
medians over the rounds.

    parallel efficiency = T(1 worker) / (2 x T(2 workers))

The target is >= 0.8 on a 2-core machine.
Usage: python benchmarks/bench_sweep.py [--repeat N]
"""

import argparse
import os
import platform
import statistics
import tempfile
import time
from datetime import datetime
from pathlib import Path

SWEEP = """
[base]
t_end = 10.0
[grid]
species = ["hawkmoth", "hoverfly"]
w0 = [0.2, 0.3, -0.2, -0.3]
delay = [0.0, 0.047]
"""
KINDS = ("pythonfmu", "native")


def measure(sweeps, workers, files, repeat, scratch):
    """(cluster start-up s, {kind: [sweep s per round]}, {kind: mean task s}) on a LocalCluster."""
    from hoverfmu.cosim.studies.dask_runner import open_client, ship_fmus
    from hoverfmu.cosim.studies.sweep import execute_sweep

    started = time.perf_counter()
    with open_client(workers) as client:
        fmu_hash = ship_fmus(client, files)
        startup = time.perf_counter() - started
        times, task_times = {kind: [] for kind in sweeps}, {kind: [] for kind in sweeps}
        for i in range(repeat):
            for kind, sweep in sweeps.items():
                report = execute_sweep(sweep, Path(scratch) / f"{kind}-w{workers}-{i}", client, fmu_hash)
                assert report.counts == {"ok": len(sweep.runs)}, report.counts
                times[kind].append(report.wall_time_s)
                task_times[kind] += [r["task_time_s"] for r in report.records]
    return startup, times, {kind: statistics.mean(t) for kind, t in task_times.items()}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    from hoverfmu.cosim.studies.dask_runner import read_fmus
    from hoverfmu.cosim.studies.sweep import load_sweep
    from hoverfmu.fmus.build import build_all_isolated

    started = datetime.now().astimezone()
    cpu = next((line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo") if line.startswith("model name")),
               "unknown CPU") if os.path.exists("/proc/cpuinfo") else platform.processor()
    print(f"hoverfmu sweep benchmark, {started:%Y-%m-%d %H:%M %Z}; {cpu}, {os.cpu_count()} logical cores; "
          f"load average at start {'/'.join(f'{x:.2f}' for x in os.getloadavg())}")
    with tempfile.TemporaryDirectory() as scratch:
        files = {}
        for kind in KINDS:
            folder = Path(scratch) / "fmus" / kind
            build_all_isolated(folder, kind=kind)
            files.update(read_fmus(folder, kinds=(kind,)))
        (Path(scratch) / "sweep.toml").write_text(SWEEP)
        sweeps = {kind: load_sweep(Path(scratch) / "sweep.toml", {"native": kind == "native"}) for kind in KINDS}
        results = {n: measure(sweeps, n, files, args.repeat, scratch) for n in (1, 2)}

    runs = len(sweeps["native"].runs)
    print(f"{runs}-run sweep (hawkmoth/hoverfly x 4 w0 x 2 delays, ES J=z^2, 10 s each), median of {args.repeat}")
    print(f"{'kind':<11}{'workers':>8}{'cluster start [s]':>19}{'sweep [s]':>11}{'mean task [s]':>15}{'runs/s':>9}")
    medians = {}
    for n, (startup, times, task_s) in results.items():
        for kind in KINDS:
            medians[kind, n] = statistics.median(times[kind])
            print(f"{kind:<11}{n:>8}{startup:>19.2f}{medians[kind, n]:>11.2f}{task_s[kind]:>15.3f}"
                  f"{runs / medians[kind, n]:>9.2f}")
    for kind in KINDS:
        print(f"{kind}: parallel efficiency T1 / (2 T2) = {medians[kind, 1] / (2 * medians[kind, 2]):.2f} "
              "(target >= 0.8)")
    for n in (1, 2):
        ratio = statistics.median(p / q for p, q in zip(results[n][1]["pythonfmu"], results[n][1]["native"]))
        print(f"{n} worker{'s' if n > 1 else ''}: the native sweep is {ratio:.1f}x as fast as the pythonfmu one")
    print("(cluster start: the worker processes, their imports and the FMUs of both kinds shipped)")
    print(f"load average at the end: {'/'.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
