"""The PID tuning's searches against each other: the authors' GA in linear gains, the GA, differential evolution
and CMA-ES in log10 gains.

Every search is ``hoverfmu.cosim.studies.tuning.tune_pid`` (``--searches``, of
``ga`` (pymoo's GA in the gains: the authors' procedure), ``ga-log``, ``de-log``
(scipy's differential evolution), ``cmaes`` (CMA-ES with global and local restarts
in log10 gains: tune-pid's default)) on the same problem: the paper's bounds and
cost (10 s runs at the PID's default step, native FMUs).  The GA and DE run
the authors' budget by default (a population of 50, up to 300 generations
after the initial population, stopping after 50 generations without an
improvement of more than 1e-6 relative; --popsize, --maxiter, --stall set
another), with early stopping (which changes none of their decisions; see the
search module's docstring); CMA-ES its own (search.CMAES_BUDGET: at most 3000
evaluations; --cma-evaluations sets another), without.  Differential evolution is scipy's with its
defaults (best1bin, mutation dithered in (0.5, 1), recombination 0.7),
``updating="deferred"``, no polish, started from a Latin hypercube of exactly
the population's size.  All seeded.  Prints, per case and seed, each search's best cost,
generations, evaluations, wall time, CPU time of the evaluations on the
workers (which other work on the machine does not inflate) and the load
average, and the paper's gains' cost in the same loop.

Each tuning is written to ``--out``/<case>/<algorithm>-seed<N>/ (best_gains.json,
history.csv, evaluations.csv, convergence.png, checkpoint.pkl), so an
interrupted comparison run again resumes where it stopped, and a finished one
prints its table at once.  ``--landscape`` then evaluates, for every case, the
cost along the straight line in log space from each search's gains to the
paper's (``tuning.cost_along``) into ``--out``/<case>/landscape.csv and .png.

Usage: python benchmarks/compare_tuners.py [--cases cranefly:0.2,hawkmoth:-0.2,hawkmoth:-0.3] [--seeds 0]
       [--searches ga,ga-log,de-log,cmaes] [--workers 2] [--out out/compare-tuners] [--landscape]
       [--popsize 50 --maxiter 300 --stall 50] [--cma-evaluations 3000] [--smoke] [--fmu-dir native=DIR]
(--out gets a folder per budget; --smoke: hawkmoth at w0 = 0.2, seed 0, population 5, 1 generation, 1 worker,
the landscape at 3 points: that it runs, not what it finds; options given with --smoke still count)
"""

import argparse
import json
import os
import time
from datetime import datetime, timezone
from pathlib import Path

from common import add_fmu_dir_option

SEARCHES = {"ga": ("ga", "linear"), "ga-log": ("ga", "log"), "de-log": ("de", "log"), "cmaes": ("cmaes", "log"),
            "de": ("de", "linear")}
"""--searches: name -> (algorithm, space) of tune_pid."""
SMOKE = dict(cases="hawkmoth:0.2", seeds="0", searches="ga,cmaes", popsize=5, maxiter=1, stall=1, landscape=True,
             points=3, workers=1, cma_evaluations=10)
"""The settings of --smoke (5: the least population differential evolution takes)."""


def tune(client, fmu_hash, species, w0, seed, name, folder, budget):
    """One tuning of the search ``name`` (of :data:`SEARCHES`) with ``budget`` (a search.Budget), resumed from its
    checkpoint in ``folder`` if there is one."""
    from hoverfmu.cosim.studies import tuning
    from hoverfmu.fmus.kinds import FmuKind

    folder.mkdir(parents=True, exist_ok=True)
    load = os.getloadavg()[0]
    algorithm, space = SEARCHES[name]
    result = tuning.tune_pid(client, fmu_hash, species, w0, budget.popsize, budget.maxiter, budget.stall, seed,
                             kind=FmuKind.NATIVE, algorithm=algorithm, space=space, evaluations=budget.evaluations,
                             checkpoint=folder / "checkpoint.pkl")
    if result.resumed_at is None or not (folder / "best_gains.json").is_file():
        tuning.write_tuning(folder, result)
    stored = json.loads((folder / "best_gains.json").read_text())  # a finished one: its own times
    return result, stored, load


def landscape(client, fmu_hash, species, w0, found, folder, points=41):
    """Cost along the log-space line from each search's gains to the paper's: CSV and PNG in ``folder``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from hoverfmu.cosim.hover.results import save_figure, write_trace
    from hoverfmu.cosim.studies import search, tuning
    from hoverfmu.fmus.kinds import FmuKind

    paper = tuning.paper_gains(species, w0)
    case = tuning.PidCost(species, w0, 10.0, 2.5e-4, fmu_hash, FmuKind.NATIVE)
    figure, axis = plt.subplots(figsize=(7, 4))
    rows, lines = [], []
    for label, gains in found.items():
        profile = tuning.cost_along(client, case, gains, paper, points=points)
        top, start, end = tuning.barrier(profile)
        lines.append(f"  {label}: cost {start:.6g} at its gains, {end:.6g} at the paper's, highest between "
                     f"{top:.6g} ({100 * (top / max(start, end) - 1):+.1f} % above the dearer end)")
        rows += [(len(lines) - 1, p["t"], p["kp"], p["ki"], p["kd"], p["cost"], search.OUTCOMES.index(p["outcome"]))
                 for p in profile]
        axis.plot([p["t"] for p in profile], [p["cost"] for p in profile], ".-", lw=0.8, label=label)
    write_trace(folder / "landscape.csv", ["search", "t", "kp", "ki", "kd", "cost", "outcome"], np.array(rows))
    axis.axvline(1.0, color="k", ls=":", lw=0.8)
    axis.set_yscale("log")
    axis.set_xlabel("t: gains = found^(1 - t) x paper^t (t = 0 the search's gains, t = 1 the paper's)")
    axis.set_ylabel("tuning cost [m^2]")
    axis.set_title(f"{species}, w0 = {w0:g} m/s: the cost between each search's gains and the paper's", fontsize=9)
    axis.legend(fontsize=7)
    figure.tight_layout()
    save_figure(figure, folder / "landscape.png")
    return lines


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", default="cranefly:0.2,hawkmoth:-0.2,hawkmoth:-0.3")
    parser.add_argument("--seeds", default="0")
    parser.add_argument("--searches", default="ga,ga-log,de-log,cmaes", help=f"of {', '.join(SEARCHES)}")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("out/compare-tuners"))
    parser.add_argument("--landscape", action="store_true", help="also the cost between the gains found")
    parser.add_argument("--popsize", type=int, default=50, help="population of both searches (default 50)")
    parser.add_argument("--maxiter", type=int, default=300, help="generations at most (default 300)")
    parser.add_argument("--stall", type=int, default=50, help="generations without improvement (default 50)")
    parser.add_argument("--cma-evaluations", type=int, default=None,
                        help="evaluations of CMA-ES at most (default: search.CMAES_BUDGET's)")
    parser.add_argument("--points", type=int, default=41, help="points of the landscape's line (default 41)")
    parser.add_argument("--smoke", action="store_true", help="one small tuning per search: that it runs")
    add_fmu_dir_option(parser, ("native",))
    args = parser.parse_args()
    if args.smoke:  # its settings, under what the command line gives
        parser.set_defaults(**SMOKE)
        args = parser.parse_args()

    from hoverfmu.cosim.studies import search
    from hoverfmu.cosim.studies.dask_runner import open_client, read_fmus, ship_fmus

    cases = [(name, float(w0)) for name, w0 in (c.split(":") for c in args.cases.split(","))]
    seeds = [int(s) for s in args.seeds.split(",")]
    names = args.searches.split(",")
    unknown = [n for n in names if n not in SEARCHES]
    if unknown:
        parser.error(f"unknown search {', '.join(unknown)}: of {', '.join(SEARCHES)}")
    budget = search.Budget(args.popsize, args.maxiter, args.stall)
    cma = search.CMAES_BUDGET
    if args.smoke or args.cma_evaluations is not None:
        cma = search.Budget(args.popsize if args.smoke else cma.popsize, cma.maxiter, cma.stall,
                            args.cma_evaluations)
    budgets = {name: cma if SEARCHES[name][0] == "cmaes" else budget for name in names}
    args.out = args.out / f"p{budget.popsize}-g{budget.maxiter}-s{budget.stall}"
    print(f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC, load average {os.getloadavg()[0]:.2f}; "
          f"GA, DE: {budget.text()}; CMA-ES: {cma.text()}; {args.workers} workers, native FMUs; -> {args.out}")
    print("| case | seed | search | cost | vs paper's gains | generations (stop) | runs | wall [s] | CPU [s] | "
          "load at start |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    with open_client(args.workers) as client:
        fmu_hash = ship_fmus(client, read_fmus(dict(args.fmu_dir).get("native"), ("native",)))
        summary = []
        for species, w0 in cases:
            found = {}
            for seed in seeds:
                for algorithm in names:
                    folder = args.out / f"{species}_w0_{w0:g}" / f"{algorithm}-seed{seed}"
                    if algorithm == "cmaes":
                        folder = folder.with_name(f"cmaes-e{cma.evaluations}-seed{seed}")
                    result, stored, load = tune(client, fmu_hash, species, w0, seed, algorithm, folder,
                                                budgets[algorithm])
                    published = result.checks.get("paper", {}).get("cost")
                    stop = "stall" if "no improvement" in result.message else "limit"
                    failed = result.cost >= result.failure_cost  # no candidate's run completed
                    versus = "no run completed" if failed else f"{100 * (result.cost / published - 1):+.2f} %"
                    print(f"| {species} w0 = {w0:g} | {seed} | {algorithm} | {result.cost:.6g} | {versus} | "
                          f"{result.nit} ({stop}) | {result.nfev} | "
                          f"{stored['wall_time_s']:.0f} | {stored.get('cpu_s', float('nan')):.0f} | {load:.1f} |",
                          flush=True)
                    found[f"{algorithm} seed {seed}"] = result.gains
                    summary.append((species, w0, seed, algorithm, None if failed else result.cost, published))
            if args.landscape:
                folder = args.out / f"{species}_w0_{w0:g}"
                for line in landscape(client, fmu_hash, species, w0, found, folder, args.points):
                    print(f"{species} w0 = {w0:g}{line}", flush=True)
    for species, w0 in cases:
        for seed in seeds:
            costs = {a: c for s, w, sd, a, c, _ in summary if (s, w, sd) == (species, w0, seed)}
            published = next(p for s, w, sd, _, _, p in summary if (s, w, sd) == (species, w0, seed))
            ratios = ", ".join(f"{a} {'none completed' if c is None else f'{c / published:.5f}'}"
                               for a, c in costs.items())
            print(f"{species} w0 = {w0:g}, seed {seed}: cost / the paper's gains' cost: {ratios}")
    print(f"load average at the end {os.getloadavg()[0]:.2f}; {time.strftime('%H:%M')}")


if __name__ == "__main__":
    main()
