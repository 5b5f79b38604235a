"""The ``hoverfmu`` command line.

Exit codes: 0 success; 1 a run that diverged or failed, a failed verification,
or a sweep with a diverged or failed run (results are still written); 2 bad
input (one line on stderr, nothing written under --out): any InputError, which
:func:`main` alone turns into that line; 130 Ctrl-C.
"""

import argparse
import os
import sys
from math import isfinite
from pathlib import Path

from hoverfmu.cosim.hover.scenario import CONTROLLERS, OBJECTIVES, WIRINGS, Scenario, load_scenario
from hoverfmu.cosim.studies.errors import ClusterError
from hoverfmu.fmus.common.species import COEFFICIENT_SETS, SPECIES
from hoverfmu.fmus.errors import InputError
from hoverfmu.fmus.kinds import FmuKind


class UsageError(InputError):
    """Bad command-line input: options that do not go together, a value out of range."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, no usage dump
        raise UsageError(message)


def _number(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not isfinite(value):
        raise argparse.ArgumentTypeError(f"not a finite number: {text!r}")
    return value


def _integer(text):
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None


def _assignment(text):
    name, sep, value = text.partition("=")
    if not sep or not name or not value:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    return name.strip(), value.strip()


def _scenario_options(parser):
    parser.add_argument("scenario", nargs="?", metavar="FILE",
                        help="TOML scenario file (flags override it); for run also a TOML system file or an SSP file")
    parser.add_argument("--species", choices=SPECIES)
    parser.add_argument("--coefficients", choices=COEFFICIENT_SETS,
                        help="hawkmoth: 'default' = authors' code values, 'table' = paper Table II")
    parser.add_argument("--controller", choices=CONTROLLERS)
    parser.add_argument("--objective", choices=OBJECTIVES,
                        help="ES objective: z2, wdot2, lift = (L/(m g) - 1)^2 via the external input, or light: "
                             "ES maximises the intensity of a point light at --light-z (the LightSensor FMU)")
    parser.add_argument("--light-z", type=_number, dest="light_z", metavar="Z",
                        help="with --objective light: the light's altitude on the plant's z axis (positive "
                             "downward), m (default 0.2)")
    parser.add_argument("--pid-gains", choices=("hand", "ga"), dest="pid_gains")
    parser.add_argument("--w0", type=_number, help="initial vertical velocity, m/s")
    parser.add_argument("--t-end", type=_number, dest="t_end", help="end time, s")
    parser.add_argument("--step", type=_number, help="communication step, s")
    parser.add_argument("--delay", type=_number, help="transport delay on the feedback, s")
    parser.add_argument("--noise-var", type=_number, dest="noise_var",
                        help="variance of Gaussian noise on the feedback (m^2 on z)")
    parser.add_argument("--seed", type=_integer, help="noise seed")
    parser.add_argument("--record-every", type=_integer, dest="record_every",
                        help="keep every n-th communication point")
    parser.add_argument("--wiring", choices=WIRINGS)
    parser.add_argument("--param", type=_assignment, action="append", default=[], metavar="NAME=VALUE",
                        help="override an FMU parameter, e.g. plant.kd1=0.035 or K=5000")
    parser.add_argument("--controller-fmu", type=Path, dest="controller_fmu", metavar="FILE.fmu",
                        help="a controller FMU from outside in place of hoverfmu's (with --connect)")
    parser.add_argument("--connect", action="append", default=None, metavar="SOURCE=TARGET",
                        help="one connection of the controller FMU, e.g. plant.z=controller.altitude or "
                             "controller.u=plant.tau (repeatable)")
    parser.add_argument("--out", required=True, type=Path, help="output folder")


def _tolerance_option(parser):
    parser.add_argument("--tolerance", type=_number, metavar="TOL",
                        help="choose each communication step for this relative error (docs/master.md), recorded on "
                             "the grid of --step; default: the fixed step")


def _derivatives_option(parser):
    parser.add_argument("--tolerance-derivatives", action="store_true", default=None, dest="tolerance_derivatives",
                        help="with --tolerance: extrapolate the inputs with the FMUs' output derivatives, and pass "
                             "FMI 2.0 input derivatives to the FMUs that interpolate them (docs/master.md)")


def _native_option(parser):
    parser.add_argument("--native", action="store_true", default=None,
                        help="the native (C) FMUs instead of the pythonfmu ones")


def _fmi_option(parser):
    parser.add_argument("--fmi", type=int, choices=(2, 3), default=None,
                        help="FMI version of the FMUs: 2 (default) or 3, the native FMI 3.0 FMUs (implies --native)")


def _fmu_options(parser):
    """--fmu-dir, --native and --fmi: which FMUs."""
    parser.add_argument("--fmu-dir", type=Path, help="folder with the .fmu files (default: build cache)")
    _native_option(parser)
    _fmi_option(parser)


def _given_kind(args):
    """The kind of FMU that --native and --fmi ask for, None when neither is given."""
    if args.native is None and args.fmi is None:
        return None
    return FmuKind.of(bool(args.native), args.fmi or 2)


def _bounds(text):
    name, sep, span = text.partition("=")
    low, colon, high = span.partition(":")
    try:
        low, high = float(low), float(high)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected NAME=LOW:HIGH, got {text!r}") from None
    if not sep or not colon or not name.strip() or not (isfinite(low) and isfinite(high) and low < high):
        raise argparse.ArgumentTypeError(f"expected NAME=LOW:HIGH with finite LOW < HIGH, got {text!r}")
    return name.strip(), (low, high)


def _positive_integer(text):
    value = _integer(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _cluster_options(parser, out=True):
    """--workers or --scheduler, the FMU options and (``out``) --out."""
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_positive_integer,
                       help="worker processes of a local Dask cluster (default: one per core)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask cluster, e.g. tcp://host:8786")
    _fmu_options(parser)
    if out:
        parser.add_argument("--out", required=True, type=Path, help="output folder")


def _budget_options(parser, quick_note):
    """--popsize, --maxiter, --stall: the GA's budget (defaults: the authors', MATLAB ga's for 3 variables)."""
    from hoverfmu.cosim.studies.search import AUTHORS_BUDGET as authors

    parser.add_argument("--popsize", type=_positive_integer, default=None,
                        help=f"GA population (default {authors.popsize}, the authors'{quick_note})")
    parser.add_argument("--maxiter", type=_positive_integer, default=None,
                        help=f"at most this many generations after the initial population (default "
                             f"{authors.maxiter}{quick_note})")
    parser.add_argument("--stall", type=_positive_integer, default=None,
                        help=f"stop after this many generations without improvement (default "
                             f"{authors.stall}{quick_note})")


def _make_parser():
    parser = _Parser(prog="hoverfmu", description="Natural extremum-seeking hover as FMI co-simulation.")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    build = commands.add_parser("build", help="build the three FMUs (pythonfmu kind, or --native; FMI 2.0 or --fmi 3)")
    build.add_argument("--native", action="store_true", help="native C FMUs: Co-Simulation and Model Exchange, "
                       "binaries (FMI 2.0: linux64, win64; FMI 3.0: x86_64-linux, x86_64-windows, aarch64-linux; "
                       "each where its compiler is installed) and sources")
    build.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                       help="FMI version (default 2); 3 builds the native kind, since the pythonfmu kind is "
                       "FMI 2.0 only")
    build.add_argument("--blocks", action="store_true", help="also TransportDelay and GaussianNoise")
    build.add_argument("--out", required=True, type=Path)
    run = commands.add_parser("run", help="co-simulate a scenario with the FMUs")
    _scenario_options(run)
    _fmu_options(run)
    run.add_argument("--interface", choices=("cs", "me"), default=None,
                     help="run the plant's FMU as Co-Simulation (default) or as Model Exchange, integrated by the "
                     "master with CVODE (the native plant offers both)")
    _tolerance_option(run)
    _derivatives_option(run)
    run.add_argument("--plot", action="store_true", help="also write plot.png (matplotlib: about 0.5 s more)")
    reference = commands.add_parser("reference", help="solve a scenario with the monolithic reference solver")
    _scenario_options(reference)
    reference.add_argument("--plot", action="store_true", help="also write plot.png")
    commands.add_parser("species", help="print the species table with sources")
    reproduce = commands.add_parser("reproduce", help="regenerate the paper's tables and figures, ours beside theirs")
    reproduce.add_argument("--quick", action="store_true",
                           help="small optimiser budget and study grids (docs/reproduce.md gives the time)")
    _budget_options(reproduce, "; --quick: a smaller one")
    _cluster_options(reproduce)
    sweep = commands.add_parser("sweep", help="run a grid of scenarios on Dask, resumable")
    sweep.add_argument("sweep_file", metavar="SWEEP.toml", help="[base] scenario options and [grid] lists")
    sweep.add_argument("--keep-traces", action="store_true", help="also keep each run's trace.csv")
    sweep.add_argument("--csv", action="store_true", default=None,
                       help="also write results.csv for a store of more than 10^4 runs (smaller ones always have it)")
    _tolerance_option(sweep)
    _derivatives_option(sweep)
    _cluster_options(sweep)
    convert = commands.add_parser("convert-store",
                                  help="bring a sweep store of an older hoverfmu to the current format")
    convert.add_argument("store", metavar="DIR", type=Path, help="the --out folder of hoverfmu sweep")
    convert.add_argument("--csv", action="store_true", default=None, help="also write results.csv for a large store")
    tune = commands.add_parser("tune-pid", help="tune PID gains with CMA-ES (or the authors' GA) on Dask (resumable)")
    tune.add_argument("--species", choices=SPECIES, required=True)
    tune.add_argument("--w0", type=_number, default=0.2, help="initial vertical velocity, m/s (default 0.2)")
    _budget_options(tune, "; --algorithm cmaes: 10, 1000, 150, see docs/tuning.md")
    tune.add_argument("--algorithm", choices=("cmaes", "ga", "de"), default="cmaes",
                      help="cmaes: CMA-ES with restarts in log10 gains, at most 3000 evaluations (default); ga: "
                      "pymoo's genetic algorithm in the gains, the authors' procedure and budget; de: scipy's "
                      "differential evolution in log10 gains, the authors' budget")
    tune.add_argument("--space", choices=("linear", "log"), default=None,
                      help="search the gains (linear) or their log10 (default: linear for ga, log for the others)")
    tune.add_argument("--evaluations", type=_positive_integer, default=None,
                      help="stop after about this many evaluations (default: 3000 for cmaes, none for ga and de)")
    tune.add_argument("--seed", type=_integer, default=0, help="seed of the search (default 0)")
    tune.add_argument("--t-end", type=_number, dest="t_end", default=10.0,
                      help="length of each cost run, s (default 10, as the paper)")
    tune.add_argument("--step", type=_number, help="communication step, s (default: the PID scenario's)")
    _cluster_options(tune)
    generic = commands.add_parser("tune", help="find named parameters of a scenario (any controller FMU too) with "
                                                "the tuning's GA on Dask (resumable)")
    _scenario_options(generic)
    generic.add_argument("--tune", action="append", required=True, type=_bounds, metavar="NAME=LOW:HIGH",
                         help="a parameter and its bounds, e.g. controller.K=100:10000 (repeatable)")
    generic.add_argument("--z-target", type=_number, default=0.0, dest="z_target",
                         help="the cost is the sum of (z_target - z)^2 over the run's steps, m (default 0)")
    _budget_options(generic, "")
    generic.add_argument("--search-seed", type=_integer, default=0, dest="search_seed",
                         help="seed of the search (default 0; --seed is the noise's)")
    _cluster_options(generic, out=False)  # its scenario options have --out
    _verification_commands(commands)
    from hoverfmu.cosim.studies.plot import add_parser as add_plot_parser  # cheap: matplotlib loads on use

    add_plot_parser(commands)
    return parser


def _verification_commands(commands):
    """regenerate-traces, verify and export-ssp: stored reference traces and other masters."""
    regenerate = commands.add_parser("regenerate-traces", help="rebuild the stored reference traces (traces/)")
    regenerate.add_argument("--trace", action="append", metavar="NAME", help="only this trace (repeatable)")
    regenerate.add_argument("--out", type=Path, help="folder to write (default: the repository's traces/)")
    regenerate.add_argument("--workers", type=_integer, default=2, help="solver processes (default 2)")
    verify = commands.add_parser("verify", help="co-simulate stored scenarios and compare them with their traces")
    which = verify.add_mutually_exclusive_group()
    which.add_argument("--scenario", action="extend", nargs="+", metavar="NAME",
                       help="stored traces by name (one or more; repeatable)")
    which.add_argument("--all", action="store_true", help="every stored trace")
    which.add_argument("--fmu", type=Path, metavar="FILE.fmu",
                       help="any FMU: its DefaultExperiment against the reference results it carries (fmi-ls-ref), "
                            "or against --reference")
    verify.add_argument("--step", type=_number,
                        help="communication step, s (default: each trace's, 2e-3 ES and open loop, 2.5e-4 PID "
                             "and the diverging loop)")
    _tolerance_option(verify)
    _derivatives_option(verify)
    verify.add_argument("--convergence", action="store_true",
                        help="errors at steps h, h/2, h/4, h/8 and the observed order (default scenario: "
                             "hawkmoth_es_z2_w0_0.2)")
    verify.add_argument("--reference", type=Path, metavar="REF.csv",
                        help="with --fmu: reference results in the FMI cross-check layout (an _ref.opt beside it gives "
                             "the experiment)")
    verify.add_argument("--input", type=Path, metavar="IN.csv", help="with --reference: the input CSV")
    verify.add_argument("--rtol", type=_number, default=None, help="with --fmu: relative tolerance (default 1e-3)")
    verify.add_argument("--atol", type=_number, default=None,
                        help="with --fmu: absolute tolerance, times each signal's max|y_ref| (default 1e-4)")
    verify.add_argument("--controller-fmu", type=Path, dest="controller_fmu", metavar="FILE.fmu",
                        help="with --scenario/--all: this controller FMU in place of hoverfmu's (with --connect)")
    verify.add_argument("--connect", action="append", default=None, metavar="SOURCE=TARGET",
                        help="one connection of the controller FMU (repeatable)")
    verify.add_argument("--param", type=_assignment, action="append", default=[], metavar="controller.NAME=VALUE",
                        help="a parameter of the controller FMU (repeatable)")
    verify.add_argument("--traces", type=Path, help="folder of stored traces (default: the repository's traces/)")
    _fmu_options(verify)
    ssp = commands.add_parser("export-ssp", help="write a scenario as an SSP 1.0 archive (FMUs included)")
    _scenario_options(ssp)
    _fmu_options(ssp)


OWN_CONTROLLER_ONLY = ("controller", "objective", "pid_gains", "wiring", "light_z")


def _scenario(args):
    options = {name: getattr(args, name, None) for name in (
        "species", "coefficients", "controller", "objective", "pid_gains", "w0", "t_end", "step",
        "delay", "noise_var", "seed", "record_every", "wiring", "native", "fmi", "controller_fmu", "connect",
        "interface", "light_z", "tolerance", "tolerance_derivatives")}
    if options["controller_fmu"] is not None:
        options["controller_fmu"] = str(options["controller_fmu"])
        given = [name for name in OWN_CONTROLLER_ONLY if options[name] is not None]
        if given:
            raise UsageError(f"--{given[0].replace('_', '-')} chooses among hoverfmu's controllers; with "
                             "--controller-fmu the FMU is the controller and --connect its wiring")
    params = dict(args.param)
    if args.scenario:
        return load_scenario(args.scenario, params=params, **options)
    return Scenario(params=params, **{k: v for k, v in options.items() if v is not None})


def _title(scenario, solver):
    if scenario.controller_fmu is not None:
        return (f"{scenario.species}, controller {Path(scenario.controller_fmu).name}, w0 = {scenario.w0} m/s"
                f"{f', delay {scenario.delay} s' if scenario.delay else ''} ({solver})")
    return (f"{scenario.species}, {scenario.controller}"
            f"{' J=' + scenario.objective if scenario.controller == 'es' else ''}"
            f"{f' at z = {scenario.light_z} m' if scenario.light_z is not None else ''}, w0 = {scenario.w0} m/s"
            f"{f', delay {scenario.delay} s' if scenario.delay else ''}"
            f"{f', noise var {scenario.noise_var}' if scenario.noise_var else ''} ({solver})")


def _progress(total):
    """A progress bar's update function on a terminal, else None (tqdm and its locks: about 15 ms to import)."""
    if not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    bar = tqdm(total=total, unit="step", leave=False)

    def update(done):
        bar.update(done - bar.n)
        if done >= total:
            bar.close()
    return update


SCENARIO_ONLY = ("species", "coefficients", "controller", "objective", "pid_gains", "w0", "delay", "noise_var", "seed",
                 "wiring", "native", "fmi", "fmu_dir", "controller_fmu", "connect", "interface", "light_z")
"""Options of ``run`` that a system file does not take (it names its own FMUs, parameters and wiring)."""


def _run_system(args, solver):
    """``run SYSTEM.toml|SYSTEM.ssp``: any system of FMUs from a file (hoverfmu.cosim.master.system_files)."""
    from hoverfmu.cosim.hover.fmu_store import variable_orders
    from hoverfmu.cosim.hover.results import summary_of, write_system_run
    from hoverfmu.cosim.master.execution import simulate, step_count
    from hoverfmu.cosim.master.slave import FmuCallError
    from hoverfmu.cosim.master.step_control import StepControl
    from hoverfmu.cosim.master.system_files import load_system

    given = [name for name in SCENARIO_ONLY if getattr(args, name, None) not in (None, [], False)]
    if solver != "co-simulation" or given:
        what = "the reference solver" if solver != "co-simulation" else f"--{given[0].replace('_', '-')}"
        raise UsageError(f"{what} applies to scenarios; {args.scenario} is a system file, which names its own FMUs")
    try:
        with load_system(args.scenario, args.step, args.t_end, args.record_every, args.param,
                         args.tolerance, args.tolerance_derivatives) as loaded:
            progress = _progress(step_count(loaded.t_end, loaded.step))
            control = None if loaded.tolerance is None else StepControl(loaded.tolerance,
                                                                        derivatives=loaded.tolerance_derivatives,
                                                                        variable_orders=variable_orders)
            result = simulate(loaded.system, loaded.fmu_paths, loaded.step, loaded.t_end, loaded.record_every,
                              progress, control=control)
            summary = summary_of(result, loaded)
    except FmuCallError as error:  # an FMU rejected its set-up
        raise UsageError(_call_error(error)) from None
    write_system_run(args.out, result, summary, f"{Path(args.scenario).name} ({solver})", args.plot)
    ended = f" at t = {result.terminated_at_s:.9g} s" if result.status == "terminated" else ""
    print(f"{solver}: {summary['status']}{ended}, {len(result.columns) - 1} columns, {summary['steps']} steps of "
          f"{loaded.step:g} s (from {loaded.step_from}) in {summary['wall_time_s']:.2f} s -> {args.out}")
    return _exit_status(summary)


def _exit_status(summary):
    """0 for a run that ended ok, or terminated (an FMU asked to end it: its message on stderr); 1, with the
    run's message on stderr, for one that diverged or failed."""
    if summary["status"] == "terminated":
        print(f"hoverfmu: {summary['message']}", file=sys.stderr)
        return 0
    if summary["status"] != "ok":
        print(f"hoverfmu: {summary['message']}", file=sys.stderr)
        return 1
    return 0


def _call_error(error):
    """The one line of an FmuCallError at set-up; an instantiation that fails without a word says the likely why."""
    text = str(error)
    if "Instantiate" in error.function and error.reason == "no message logged":
        text += " (an FMU refuses to instantiate when the GUID or instantiationToken of its model description " \
                "is not its binary's)"
    return text


def _run(args, solver):
    from hoverfmu.cosim.master.system_files import is_system_file

    if args.scenario and is_system_file(args.scenario):
        return _run_system(args, solver)
    return _run_scenario(args, solver)


def _run_scenario(args, solver):
    from hoverfmu.cosim.hover.api import reference, run
    from hoverfmu.cosim.hover.results import write_run
    from hoverfmu.cosim.master.execution import step_count
    from hoverfmu.cosim.master.slave import FmuCallError

    scenario = _scenario(args)
    if solver != "co-simulation" and scenario.controller_fmu is not None:
        raise UsageError("the reference solver solves hoverfmu's own controllers' equations; a controller FMU from "
                         "outside has none it can solve (co-simulate it with run)")
    try:
        if solver == "co-simulation":
            result, summary = run(scenario, args.fmu_dir, _progress(step_count(scenario.t_end, scenario.step)))
        else:
            result, summary = reference(scenario)
    except FmuCallError as error:  # an FMU rejected its set-up: bad input
        raise UsageError(_call_error(error)) from None
    summary["scenario"] = scenario.to_dict()
    summary["solver"] = solver
    write_run(args.out, result, summary, _title(scenario, solver), scenario.setup.frequency, args.plot)
    print(f"{solver}: {summary['status']}, final z = {summary['final_z']:.6g} m, "
          f"{summary['steps']} steps in {summary['wall_time_s']:.2f} s -> {args.out}")
    return _exit_status(summary)


def _build(args):
    from hoverfmu.fmus.build import build_all_isolated
    from hoverfmu.fmus.compiler import CompileError
    from hoverfmu.fmus.description import source_date_epoch
    from hoverfmu.fmus.models import ALL_MODELS, MODELS

    if args.out.exists() and not args.out.is_dir():
        raise UsageError(f"--out {args.out} is a file, not a folder")
    source_date_epoch()  # the model descriptions' date (reproducible builds): a bad SOURCE_DATE_EPOCH exits 2
    names = tuple(ALL_MODELS if args.blocks else MODELS)
    try:  # a platform whose compiler does not work is left out with a note; exit 2 when none works
        paths = build_all_isolated(args.out, names, FmuKind.of(args.native, args.fmi))
    except CompileError as error:
        raise UsageError(str(error).splitlines()[0]) from None
    for name, path in paths.items():
        print(f"{name}: {path}")
    return 0


def _species(_args):
    from hoverfmu.fmus.common.species import COEFFICIENT_NAMES, species_parameters

    keys = COEFFICIENT_NAMES + ("f", "a_z2", "K_z2", "a_wdot2", "K_wdot2")
    print(f"{'species':<12}" + "".join(f"{k:>13}" for k in keys))
    sources = {}
    for name in SPECIES:
        p = species_parameters(name)
        print(f"{name:<12}" + "".join(f"{p[k]:>13.6g}" for k in keys))
        sources.update({f"{name}.{k}": p["sources"][k] for k in keys})
    print("\nsources:")
    for key in keys:
        values = sorted({sources[f"{n}.{key}"] for n in SPECIES})
        print(f"  {key:<8} " + "; ".join(values))
    print("  (hawkmoth 'table' coefficients: hoverfmu run --coefficients table)")
    return 0


def _cluster(args):
    """The cluster and FMU options of a study command."""
    from hoverfmu.cosim.studies.cluster import ClusterOptions

    return ClusterOptions(args.workers, args.scheduler, args.fmu_dir, _given_kind(args))


def _sweep(args):
    from hoverfmu.cosim.studies.cluster import ClusterLostError, run_sweep
    from hoverfmu.cosim.studies.sweep import summary_lines

    try:
        overrides = {name: getattr(args, name) for name in ("native", "fmi", "tolerance", "tolerance_derivatives")
                     if getattr(args, name) is not None}
        sweep, report = run_sweep(args.sweep_file, args.out, _cluster(args), args.keep_traces, args.csv,
                                  overrides=overrides)
    except ClusterLostError as error:  # lost mid-sweep: not bad input; the finished runs are kept
        print(f"hoverfmu: error: {error}", file=sys.stderr)
        return 1
    print("\n".join(summary_lines(report, sweep, args.out)))
    return 1 if report.failed else 0


def _convert_store(args):
    from hoverfmu.cosim.studies.store import convert_store

    runs = convert_store(args.store, args.csv)
    print(f"{args.store}: {runs} runs in results.parquet (store format 2)")
    return 0


def _budget(args, default):
    """The GA budget of --popsize, --maxiter and --stall over ``default`` (a search.Budget)."""
    from dataclasses import replace

    given = {name: getattr(args, name) for name in ("popsize", "maxiter", "stall") if getattr(args, name) is not None}
    return replace(default, **given) if given else default


def _checked_out(args):
    """--out as a folder that exists or can be made, checked before any work (nothing is created here)."""
    if args.out.exists() and not args.out.is_dir():
        raise UsageError(f"--out {args.out} is a file, not a folder")
    existing = next(folder for folder in (args.out, *args.out.absolute().parents) if folder.exists())
    if not existing.is_dir():
        raise UsageError(f"--out {args.out} cannot be made: {existing} is a file, not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise UsageError(f"--out {args.out} cannot be made: {existing} is not writable")


def _tune_pid(args):
    from dataclasses import replace

    from hoverfmu.cosim.studies.cluster import run_pid_tuning
    from hoverfmu.cosim.studies.search import AUTHORS_BUDGET, CMAES_BUDGET
    from hoverfmu.cosim.studies.tuning import summary_lines

    if args.seed < 0:
        raise UsageError(f"seed must be >= 0, got {args.seed}")
    _checked_out(args)
    budget = _budget(args, CMAES_BUDGET if args.algorithm == "cmaes" else AUTHORS_BUDGET)
    if args.evaluations is not None:
        budget = replace(budget, evaluations=args.evaluations)
    result = run_pid_tuning(args.out, _cluster(args), args.species, args.w0, budget, args.seed, args.t_end, args.step,
                            args.algorithm, args.space)
    print("\n".join(summary_lines(result, args.out)))
    if result.cost >= result.failure_cost:
        print("hoverfmu: no candidate completed its run; try other --w0, --t-end or a larger budget",
              file=sys.stderr)
        return 1
    return 0


def _tune(args):
    from hoverfmu.cosim.studies.cluster import run_parameter_tuning
    from hoverfmu.cosim.studies.parameter_tuning import summary_lines
    from hoverfmu.cosim.studies.search import AUTHORS_BUDGET

    if args.search_seed < 0:
        raise UsageError(f"--search-seed must be >= 0, got {args.search_seed}")
    _checked_out(args)
    bounds = dict(args.tune)
    if len(bounds) != len(args.tune):
        raise UsageError("each parameter is tuned once: one --tune NAME=LOW:HIGH per name")
    scenario = _scenario(args)  # ScenarioError: exit 2
    if args.fmi == 3:
        raise UsageError("tune runs FMI 2.0 FMUs of hoverfmu's (the FMUs shipped to the workers)")
    budget = _budget(args, AUTHORS_BUDGET)
    result = run_parameter_tuning(args.out, _cluster(args), scenario, bounds, budget, args.search_seed, args.z_target)
    print("\n".join(summary_lines(result, args.out)))
    return 0 if result.cost < result.failure_cost else 1


def _regenerate_traces(args):
    from hoverfmu.cosim.verification.traces import CATALOG, TRACES_DIR, in_checkout, regenerate

    names = args.trace or list(CATALOG)
    unknown = [name for name in names if name not in CATALOG]
    if unknown:
        raise UsageError(f"unknown trace {unknown[0]!r}; choose from {', '.join(CATALOG)}")
    if args.workers < 1:
        raise UsageError(f"--workers must be >= 1, got {args.workers}")
    if args.out is None and not in_checkout():
        raise UsageError(f"the stored traces are installed package data ({TRACES_DIR}): give --out DIR")
    regenerate(names, args.out or TRACES_DIR, args.workers)
    return 0


def _verify_fmu(args):
    """``verify --fmu FILE.fmu [--reference REF.csv [--input IN.csv]]``: any FMU against reference results."""
    from hoverfmu.cosim.master.slave import FmuCallError
    from hoverfmu.cosim.verification import fmu_reference

    given = [flag for flag, value in (("--convergence", args.convergence), ("--controller-fmu", args.controller_fmu),
                                      ("--connect", args.connect), ("--param", args.param),
                                      ("--native", args.native), ("--fmi", args.fmi), ("--fmu-dir", args.fmu_dir),
                                      ("--traces", args.traces)) if value]
    if given:
        raise UsageError(f"{given[0]} goes with the stored traces (--scenario, --all), not with --fmu")
    rtol = fmu_reference.RTOL if args.rtol is None else args.rtol
    atol = fmu_reference.ATOL if args.atol is None else args.atol
    try:
        experiment, deviations, source, ending = fmu_reference.verify_fmu(args.fmu, args.reference, args.input,
                                                                          args.step, None, rtol, atol)
    except FmuCallError as error:
        raise UsageError(_call_error(error)) from None
    print(fmu_reference.table(args.fmu, experiment, deviations, source, rtol, atol, ending))
    return 0 if all(d.passed for d in deviations) and not fmu_reference.ends_short(ending) else 1


def _verify(args):
    from hoverfmu.cosim.hover.fmu_store import fmu_paths
    from hoverfmu.cosim.verification import verify
    from hoverfmu.cosim.verification.traces import TRACES_DIR, stored_names

    if args.tolerance is not None and (args.fmu is not None or args.convergence):
        raise UsageError("--tolerance goes with --scenario or --all (the stored traces, each on its step's grid)")
    if args.tolerance_derivatives and args.tolerance is None:
        raise UsageError("--tolerance-derivatives goes with --tolerance (the adaptive step's input extrapolation)")
    if args.fmu is not None:
        return _verify_fmu(args)
    if args.reference is not None or args.input is not None or args.rtol is not None or args.atol is not None:
        raise UsageError("--reference, --input, --rtol and --atol go with --fmu FILE.fmu")
    folder = args.traces or TRACES_DIR
    step = args.step  # None: each trace at its scenario's step
    if step is not None and step <= 0:
        raise UsageError(f"step must be > 0 s, got {step!r}")
    if not (args.convergence or args.all or args.scenario):
        raise UsageError("give --scenario NAME ..., --all, --convergence or --fmu FILE.fmu")
    names = stored_names(folder) if args.all else args.scenario or [verify.CONVERGENCE_SCENARIO]
    if not names:
        raise UsageError(f"no stored traces in {folder}")
    if step is not None:
        verify.grid_ratio(step)
    for name in names:
        verify.load(name, folder)
    kind = _given_kind(args) or FmuKind.PYTHONFMU
    fmu_paths(args.fmu_dir, kind=kind)  # a missing --fmu-dir is bad input, before any run
    if args.convergence:
        for name in names:
            print(verify.convergence_table(name, verify.convergence(name, step, folder=folder,
                                                                     fmu_dir=args.fmu_dir, kind=kind)))
        return 0
    controller = None
    if args.controller_fmu is not None:
        if args.convergence:
            raise UsageError("--convergence runs hoverfmu's own controllers; verify a controller FMU with "
                             "--scenario or --all")
        controller = {"controller_fmu": str(args.controller_fmu), "connect": args.connect,
                      "params": {name if name.startswith("controller.") else f"controller.{name}": value
                                 for name, value in args.param}}
    elif args.connect or args.param:
        raise UsageError("--connect and --param go with --controller-fmu FILE.fmu")
    results = verify.verify(names, step, folder, args.fmu_dir, kind, controller, args.tolerance,
                            bool(args.tolerance_derivatives))
    label = kind.label
    if args.tolerance is not None:
        label += f", adaptive step, tolerance {args.tolerance:g}"
        if args.tolerance_derivatives:
            label += ", with the FMUs' derivatives"
    if controller is not None:
        label += f", controller {args.controller_fmu.name}"
    print(verify.table(results, step, label))
    return 0 if verify.all_passed(results) else 1


def _export_ssp(args):
    from hoverfmu.cosim.hover.fmu_store import fmu_paths
    from hoverfmu.cosim.hover.ssp import export_ssp, models_needed
    from hoverfmu.fmus.models import BLOCKS

    if args.out.suffix != ".ssp" or args.out.is_dir():
        raise UsageError(f"--out must name a .ssp file, got {str(args.out)!r}")
    scenario = _scenario(args)
    needed = models_needed(scenario)  # ScenarioError for a block without an FMU
    paths = fmu_paths(args.fmu_dir, kind=scenario.kind)
    blocks = tuple(m for m in needed if m in BLOCKS)
    if blocks:  # from --fmu-dir when it has them, else built into the cache on demand
        here = args.fmu_dir and all((args.fmu_dir / f"{m}.fmu").is_file() for m in blocks)
        paths.update(fmu_paths(args.fmu_dir if here else None, blocks, scenario.kind))
    export_ssp(scenario, args.out, paths)
    print(f"{args.out}: SSP 1.0 with {', '.join(needed)} ({scenario.kind.label} FMUs), "
          f"{scenario.t_end:g} s at step {scenario.step:g} s")
    return 0


def _reproduce(args):
    from hoverfmu.cosim.studies.cluster import reproduce_budget, run_reproduce

    _checked_out(args)
    budget = _budget(args, reproduce_budget(args.quick))
    results, expected = run_reproduce(args.out, _cluster(args), args.quick, budget)
    loads = results["load_average"]
    print(f"report: {args.out / 'report.md'} and report.html, results.json ({results['elapsed_s'] / 60:.1f} min, "
          f"expected {expected['total_s'] / 60:.1f} min; load average {loads[0]:.1f}-{loads[2]:.1f})")
    return 0


def _plot(args):
    from hoverfmu.cosim.studies.plot import command

    return command(args)


COMMANDS = {"build": _build, "convert-store": _convert_store, "tune": _tune, "plot": _plot, "species": _species,
            "sweep": _sweep, "tune-pid": _tune_pid, "reproduce": _reproduce,
            "run": lambda args: _run(args, "co-simulation"),
            "reference": lambda args: _run(args, "reference"),
            "regenerate-traces": _regenerate_traces, "verify": _verify, "export-ssp": _export_ssp}


def main(argv=None):
    try:
        args = _make_parser().parse_args(argv)
        return COMMANDS[args.command](args)
    except (InputError, ClusterError) as error:  # a cluster that cannot be reached: nothing ran, as for bad input
        print(f"hoverfmu: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hoverfmu: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
