"""Parallel efficiency of `hoverfmu sweep`: the same 16-run sweep on 1 and on 2 Dask workers, in one run.

The sweep: hawkmoth and hoverfly x w0 in (0.2, 0.3, -0.2, -0.3) m/s x delay
0 and 0.047 s, ES J = z^2, 10 s each (every run completes, so the tasks are
of similar length).  For each worker count a LocalCluster is started (timed
apart), the FMUs shipped, and the sweep run --repeat times into fresh
folders; the sweep time is the median, from submitting the first task to
storing the last row (results.csv included).

    parallel efficiency = T(1 worker) / (2 x T(2 workers))

The target is >= 0.8 on a 2-core machine.  Both measurements come from the
same run because the machine is shared.
Usage: python benchmarks/bench_sweep.py [--repeat N]
"""

import argparse
import statistics
import tempfile
import time
from pathlib import Path

SWEEP = """
[base]
t_end = 10.0
[grid]
species = ["hawkmoth", "hoverfly"]
w0 = [0.2, 0.3, -0.2, -0.3]
delay = [0.0, 0.047]
"""


def measure(sweep, workers, fmu_dir, repeat, scratch):
    """(cluster start-up s, median sweep s, mean task s) on a LocalCluster of ``workers``."""
    from hoverfmu.cosim.studies.dask_runner import open_client, read_fmus, ship_fmus
    from hoverfmu.cosim.studies.sweep import execute_sweep

    started = time.perf_counter()
    with open_client(workers) as client:
        fmu_hash = ship_fmus(client, read_fmus(fmu_dir))
        startup = time.perf_counter() - started
        times, task_times = [], []
        for i in range(repeat):
            report = execute_sweep(sweep, Path(scratch) / f"w{workers}-{i}", client, fmu_hash)
            assert report.counts == {"ok": len(sweep.runs)}, report.counts
            times.append(report.wall_time_s)
            task_times += [r["task_time_s"] for r in report.records]
    return startup, statistics.median(times), statistics.mean(task_times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    from hoverfmu.cosim.studies.sweep import load_sweep
    from hoverfmu.fmus.build import build_all_isolated

    with tempfile.TemporaryDirectory() as scratch:
        fmu_dir = Path(scratch) / "fmus"
        build_all_isolated(fmu_dir)
        (Path(scratch) / "sweep.toml").write_text(SWEEP)
        sweep = load_sweep(Path(scratch) / "sweep.toml")
        results = {n: measure(sweep, n, fmu_dir, args.repeat, scratch) for n in (1, 2)}

    print(f"{len(sweep.runs)}-run sweep (hawkmoth/hoverfly x 4 w0 x 2 delays, ES J=z^2, 10 s each), "
          f"median of {args.repeat}")
    print(f"{'workers':>8}{'cluster start [s]':>19}{'sweep [s]':>11}{'mean task [s]':>15}{'runs/s':>9}")
    for n, (startup, sweep_s, task_s) in results.items():
        print(f"{n:>8}{startup:>19.2f}{sweep_s:>11.2f}{task_s:>15.3f}{len(sweep.runs) / sweep_s:>9.2f}")
    (_, t1, _), (_, t2, _) = results[1], results[2]
    with_startup = (results[1][0] + t1) / (2 * (results[2][0] + t2))
    print(f"parallel efficiency T1 / (2 T2) = {t1 / (2 * t2):.2f} (target >= 0.8); "
          f"{with_startup:.2f} counting cluster start-up")


if __name__ == "__main__":
    main()
