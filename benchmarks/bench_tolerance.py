"""A tolerance instead of a step: the adaptive communication step against the fixed one.

1. The insect loop (hawkmoth ES, J = z^2, w0 = 0.2 m/s) with the ``tau`` wiring, whose held tau makes the
   fixed step first order: the fixed 1e-4 s run (the compiled loop) and adaptive runs (extrapolation estimate,
   order 1, the compiled adaptive loop; and the doubling estimate, Python, at one tolerance) over --t-end, then
   at tolerances 1e-3 to 1e-6 over --sweep-t-end, each against the reference solver (max|z - z_ref| /
   max|z_ref| on a 10 ms grid): communication steps, rejected steps, smallest and largest step, error, wall
   time, and each adaptive run's steps, error and wall time as ratios of the fixed run's.  Targets: an adaptive
   run with an error no larger than the fixed run's, at most a third of its communication steps and less wall
   time; error / tolerance within [0.1, 10] for every tolerance.
2. Two coupled Oscillators (tests/third_party's C FMU, compiled now; FMI 2.0), each driven by the other's x,
   against the exact solution of the linear system (a matrix exponential): the fixed step and the adaptive
   runs the same way and with the same targets.  First with RK4 substeps of at most 1 ms inside the FMU, an
   accuracy that does not depend on the communication step (as an exporter's fixed internal step or solver
   tolerance), with the extrapolation estimate over 20 s; then as an FMU first order in its communication step
   (8 semi-implicit Euler substeps), with the extrapolation estimate (20 s, which sees the inputs only: the
   error does not follow the tolerance) and the doubling estimate (--doubling-t-end: it repeats steps from the
   FMU's saved state, so it sees the FMU's own integration error; its steps grow as 1 / tolerance).

3. The insect loop (tau wiring) at one tolerance (--derivatives-tolerance, default 1e-3; orders 1 and 2) without
   and with the FMUs' derivatives (StepControl.derivatives: the plant's z, w and the controller's tau from
   fmi2GetRealOutputDerivatives, set as fmi2SetRealInputDerivatives where the target interpolates): steps, error
   against the reference solver and wall time (the best of --repeat runs, the compiled adaptive loop), each as
   the ratio with / without, in the same run.

With --smoke: 0.2 s of each (the doubling Oscillators 0.25 s), one tolerance: that it runs, not what it finds.

Usage: python benchmarks/bench_tolerance.py [--kind native|pythonfmu] [--t-end 10] [--sweep-t-end 2]
       [--doubling-t-end 2] [--derivatives-tolerance 1e-3] [--repeat 5] [--smoke] [--fmu-dir KIND=DIR]
"""

import argparse
import sys
import tempfile
import time
from functools import lru_cache
from pathlib import Path

import numpy as np
from common import add_fmu_dir_option, load_average, machine

from hoverfmu.cosim.hover.api import reference, run
from hoverfmu.cosim.hover.scenario import Scenario
from hoverfmu.cosim.master.execution import simulate
from hoverfmu.cosim.master.step_control import StepControl
from hoverfmu.fmus.kinds import FmuKind

REPO = Path(__file__).resolve().parents[1]
GRID = 0.01  # s: the common grid of the comparison (as benchmarks/accuracy.py)
FIXED_STEP = 1e-4
HEADLINE_TOLERANCES = (3e-3, 1e-3)
"""The insect loop's runs over --t-end against the fixed 1e-4 s run."""
TOLERANCES = (1e-3, 1e-4, 1e-5, 1e-6)
"""The error-per-tolerance runs, over --sweep-t-end (1e-6 takes about 14 s of loop per simulated second)."""


def relative_error(z, z_ref):
    return float(np.max(np.abs(z - z_ref)) / np.max(np.abs(z_ref)))


@lru_cache
def tau_reference(native, t_end):
    """z of the tau-wired loop over ``t_end`` s by the reference solver, on the comparison's grid (solved once per
    length: the headline and the derivatives' runs share it)."""
    ref, _ = reference(Scenario(wiring="tau", t_end=t_end, native=native, step=GRID / 10, record_every=10))
    return ref.column("z")


def insect_rows(kind, fmu_dir, t_end, tolerances, doubling_tolerance):
    """[(label, steps, rejected, smallest, largest, error, wall s)] of the tau-wired loop."""
    base = Scenario(wiring="tau", t_end=t_end, native=kind.native)
    z_ref = tau_reference(kind.native, t_end)
    rows = []
    # untimed: a process's first run compiles the master loop into the build cache (when its source changed)
    run(base.with_options(t_end=GRID, step=FIXED_STEP), fmu_dir)
    fixed, summary = run(base.with_options(step=FIXED_STEP, record_every=int(round(GRID / FIXED_STEP))), fmu_dir)
    rows.append((f"fixed {FIXED_STEP:g} s", summary["steps"], 0, FIXED_STEP, FIXED_STEP,
                 relative_error(fixed.column("z"), z_ref), fixed.wall_time_s, None))
    runs = [(tol, "extrapolation") for tol in tolerances] + ([(doubling_tolerance, "doubling")]
                                                             if doubling_tolerance else [])
    for tol, estimate in runs:
        scenario = base.with_options(step=GRID, record_every=1, tolerance=tol)
        control = StepControl(tol, estimate, held=("controller",))  # as hover.api.run: ours extrapolate z
        from hoverfmu.cosim.hover.fmu_store import fmu_paths

        paths = fmu_paths(fmu_dir, scenario.setup.models, scenario.kind)
        result = simulate(scenario.setup.system, paths, GRID, t_end, 1, control=control)
        stats = result.step_control
        rows.append((f"{estimate} tol {tol:g}", stats["communication_steps"], stats["rejected_steps"],
                     stats["smallest_step_s"], stats["largest_step_s"], relative_error(result.column("z"), z_ref),
                     result.wall_time_s, tol))
    return rows


def derivative_rows(kind, fmu_dir, t_end, tol, repeat):
    """[(label, steps, rejected, smallest, largest, error, wall s, tolerance)] of the tau-wired loop at ``tol``,
    orders 1 and 2, each without and with the derivatives (the wall time: the best of ``repeat`` runs)."""
    from hoverfmu.cosim.hover.fmu_store import fmu_paths, variable_orders

    z_ref = tau_reference(kind.native, t_end)
    scenario = Scenario(wiring="tau", t_end=t_end, native=kind.native, step=GRID, record_every=1, tolerance=tol)
    paths = fmu_paths(fmu_dir, scenario.setup.models, scenario.kind)
    rows = []
    for order in (1, 2):
        for derivatives in (False, True):
            control = StepControl(tol, order=order, held=("controller",), derivatives=derivatives,
                                  variable_orders=variable_orders)
            results = [simulate(scenario.setup.system, paths, GRID, t_end, 1, control=control)
                       for _ in range(repeat)]
            result, stats = results[0], results[0].step_control
            rows.append((f"order {order}{', derivatives' if derivatives else ''}", stats["communication_steps"],
                         stats["rejected_steps"], stats["smallest_step_s"], stats["largest_step_s"],
                         relative_error(result.column("z"), z_ref), min(r.wall_time_s for r in results), tol))
    return rows


def derivative_ratios(rows):
    """Each run with derivatives against the one without (the row before it), as ratios of the same run."""
    for without, with_ in zip(rows[::2], rows[1::2]):
        print(f"  {with_[0]} / {without[0]}: steps {with_[1] / without[1]:.3f}, error {with_[5] / without[5]:.2f}, "
              f"wall {with_[6] / without[6]:.2f}")


def oscillator_rows(fmu, t_end, tolerances, estimate="extrapolation", substep=0.0):
    """[(label, steps, rejected, smallest, largest, error, wall s, tolerance)] of the two Oscillators (their
    ``substep``: tests/third_party/oscillators.py): the fixed grid / 64 step, then the adaptive runs with ``estimate``
    (recorded on the grid of 1/64 s)."""
    import third_party.oscillators as oscillators

    paths = {"Oscillator": fmu}
    grid = 1 / 64
    exact = oscillators.exact(np.arange(int(round(t_end / grid)) + 1) * grid)

    def error(result):
        return oscillators.relative_error(result, exact)

    rows = []
    fixed_step = grid / 64
    fixed = simulate(oscillators.system(substep), paths, fixed_step, t_end, 64)
    rows.append((f"fixed {fixed_step:g} s", fixed.steps, 0, fixed_step, fixed_step, error(fixed), fixed.wall_time_s,
                 None))
    for tol in tolerances:
        result = simulate(oscillators.system(substep), paths, grid, t_end, 1, control=StepControl(tol, estimate))
        stats = result.step_control
        rows.append((f"{estimate} tol {tol:g}", stats["communication_steps"], stats["rejected_steps"],
                     stats["smallest_step_s"], stats["largest_step_s"], error(result), result.wall_time_s, tol))
    return rows


def print_rows(title, rows):
    print(f"\n{title}")
    print(f"{'run':<26}{'steps':>9}{'rejected':>9}{'smallest':>10}{'largest':>10}{'error':>10}{'err/tol':>9}"
          f"{'wall s':>8}")
    for label, steps, rejected, smallest, largest, error, wall, tol in rows:
        ratio = f"{error / tol:9.2f}" if tol else f"{'':>9}"
        print(f"{label:<26}{steps:>9}{rejected:>9}{smallest:>10.2e}{largest:>10.2e}{error:>10.2e}{ratio}{wall:>8.2f}")


def targets(rows, estimate="extrapolation"):
    """Each adaptive run (``estimate``) against the fixed one (rows[0]) as ratios of the same run, whether one
    meets all three targets (error no larger, at most a third of the steps, less wall time), and whether the
    error is within 10x of the tolerance at every tolerance."""
    fixed = rows[0]
    adaptive = [r for r in rows[1:] if r[0].startswith(estimate)]
    winners = []
    for label, steps, _, _, _, error, wall, _ in adaptive:
        held = (error <= fixed[5], 3 * steps <= fixed[1], wall < fixed[6])
        print(f"  {label} / {fixed[0]}: steps {steps / fixed[1]:.3f} ({'<=' if held[1] else '>'} 1/3), "
              f"error {error / fixed[5]:.2f} ({'<=' if held[0] else '>'} 1), "
              f"wall {wall / fixed[6]:.2f} ({'<' if held[2] else '>='} 1)")
        if all(held):
            winners.append(label)
    follows = all(0.1 <= r[5] / r[7] <= 10 for r in adaptive)
    print(f"targets ({estimate}): error <= fixed, steps <= fixed/3 and wall < fixed in one run: {bool(winners)} "
          f"({', '.join(winners) or 'none'}); error within 10x of the tolerance at every tolerance: {follows}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kind", choices=("native", "pythonfmu"), default="native")
    parser.add_argument("--t-end", type=float, default=10.0, help="s of the insect loop's headline (default 10)")
    parser.add_argument("--sweep-t-end", type=float, default=2.0,
                        help="s of the insect loop at each tolerance 1e-3 to 1e-6 (default 2)")
    parser.add_argument("--doubling-t-end", type=float, default=2.0,
                        help="s of the Oscillators with the doubling estimate, a multiple of 1/64 (default 2; a "
                             "first-order FMU: steps grow as 1 / tolerance, 1e-6 takes minutes in the Python loop)")
    parser.add_argument("--derivatives-tolerance", type=float, default=1e-3,
                        help="the tolerance of the runs without and with derivatives (default 1e-3)")
    parser.add_argument("--repeat", type=int, default=5,
                        help="runs of each without / with derivatives, the best wall time kept (default 5)")
    parser.add_argument("--smoke", action="store_true", help="0.2 s of each at one tolerance: that it runs")
    add_fmu_dir_option(parser, ("native", "pythonfmu"))
    args = parser.parse_args()
    kind = FmuKind.NATIVE if args.kind == "native" else FmuKind.PYTHONFMU
    fmu_dir = dict(args.fmu_dir).get(args.kind)
    t_end, sweep_t_end = (0.2, 0.2) if args.smoke else (args.t_end, args.sweep_t_end)
    headline, tolerances = ((1e-3,), (1e-3,)) if args.smoke else (HEADLINE_TOLERANCES, TOLERANCES)
    print(f"machine: {machine()}; load {load_average()}; {kind.label} FMUs")
    started = time.perf_counter()
    title = "insect loop, tau wiring, hawkmoth ES {:g} s, max|z - z_ref| / max|z_ref| (reference solver)"
    rows = insect_rows(kind, fmu_dir, t_end, headline, 1e-3)
    print_rows(title.format(t_end), rows)
    targets(rows)
    targets(rows, "doubling")
    rows = insect_rows(kind, fmu_dir, sweep_t_end, tolerances, None)
    print_rows(title.format(sweep_t_end), rows)
    targets(rows)
    rows = derivative_rows(kind, fmu_dir, t_end, args.derivatives_tolerance, 1 if args.smoke else args.repeat)
    print_rows(f"insect loop, tau wiring, {t_end:g} s, tolerance {args.derivatives_tolerance:g}: without and with "
               f"the FMUs' derivatives (wall: best of {1 if args.smoke else args.repeat})", rows)
    derivative_ratios(rows)
    sys.path.insert(0, str(REPO / "tests"))
    import third_party
    from third_party.oscillators import RK4_SUBSTEP

    why = third_party.missing_compiler()
    if why:
        print(f"\ntwo coupled Oscillators skipped: {why}")
    else:
        title = ("two coupled Oscillators (tests/third_party, C, FMI 2.0, {}), {:g} s, max relative error of x "
                 "against the exact solution, {} estimate")
        solvers = {RK4_SUBSTEP: f"RK4 substeps of at most {RK4_SUBSTEP:g} s", 0.0: "8 Euler substeps per step"}
        with tempfile.TemporaryDirectory() as scratch:
            fmu = third_party.build_c_fmu("Oscillator", Path(scratch))
            for substep, estimate, span in ((RK4_SUBSTEP, "extrapolation", 2.0 if args.smoke else 20.0),
                                            (0.0, "extrapolation", 2.0 if args.smoke else 20.0),
                                            (0.0, "doubling", 0.25 if args.smoke else args.doubling_t_end)):
                rows = oscillator_rows(fmu, span, (3e-3, *tolerances) if estimate == "extrapolation" else tolerances,
                                       estimate, substep)
                print_rows(title.format(solvers[substep], span, estimate), rows)
                targets(rows, estimate)
    print(f"\n{time.perf_counter() - started:.1f} s in all")


if __name__ == "__main__":
    main()
