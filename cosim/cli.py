"""The ``hoverfmu`` command line.

Exit codes: 0 success; 1 a run that diverged (its results are still written);
2 bad input (one line on stderr, nothing written under --out).
"""

import argparse
import sys
from math import isfinite
from pathlib import Path

from cosim.scenario import CONTROLLERS, OBJECTIVES, WIRINGS, Scenario, ScenarioError, load_scenario
from fmus.common.species import COEFFICIENT_SETS, SPECIES


class UsageError(Exception):
    """Bad command-line input (exit 2)."""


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
    parser.add_argument("scenario", nargs="?", help="TOML scenario file (flags override it)")
    parser.add_argument("--species", choices=SPECIES)
    parser.add_argument("--coefficients", choices=COEFFICIENT_SETS,
                        help="hawkmoth: 'default' = authors' code values, 'table' = paper Table II")
    parser.add_argument("--controller", choices=CONTROLLERS)
    parser.add_argument("--objective", choices=OBJECTIVES,
                        help="ES objective: z2, wdot2, or lift = (L/(m g) - 1)^2 via the external input")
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
    parser.add_argument("--out", required=True, type=Path, help="output folder")


def _make_parser():
    parser = _Parser(prog="hoverfmu", description="Natural extremum-seeking hover as FMI co-simulation.")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    build = commands.add_parser("build", help="build the three FMUs")
    build.add_argument("--out", required=True, type=Path)
    run = commands.add_parser("run", help="co-simulate a scenario with the FMUs")
    _scenario_options(run)
    run.add_argument("--fmu-dir", type=Path, help="folder with the .fmu files (default: build cache)")
    reference = commands.add_parser("reference", help="solve a scenario with the monolithic reference solver")
    _scenario_options(reference)
    commands.add_parser("species", help="print the species table with sources")
    return parser


def _scenario(args):
    options = {name: getattr(args, name) for name in (
        "species", "coefficients", "controller", "objective", "pid_gains", "w0", "t_end", "step",
        "delay", "noise_var", "seed", "record_every", "wiring")}
    params = dict(args.param)
    if args.scenario:
        return load_scenario(args.scenario, params=params, **options)
    return Scenario(params=params, **{k: v for k, v in options.items() if v is not None})


def _title(scenario, solver):
    return (f"{scenario.species}, {scenario.controller}"
            f"{' J=' + scenario.objective if scenario.controller == 'es' else ''}, w0 = {scenario.w0} m/s"
            f"{f', delay {scenario.delay} s' if scenario.delay else ''}"
            f"{f', noise var {scenario.noise_var}' if scenario.noise_var else ''} ({solver})")


def _progress(total):
    from tqdm import tqdm

    bar = tqdm(total=total, unit="step", disable=not sys.stderr.isatty(), leave=False)

    def update(done):
        bar.update(done - bar.n)
        if done >= total:
            bar.close()
    return update


def _run(args, solver):
    from cosim.api import reference, run
    from cosim.execution import step_count
    from cosim.results import write_run
    from cosim.slave import FmuCallError

    scenario = _scenario(args)
    try:
        if solver == "co-simulation":
            result, summary = run(scenario, args.fmu_dir, _progress(step_count(scenario.t_end, scenario.step)))
        else:
            result, summary = reference(scenario)
    except FmuCallError as error:  # an FMU rejected its set-up: bad input
        raise UsageError(str(error)) from None
    except FileNotFoundError as error:
        raise UsageError(str(error)) from None
    summary["scenario"] = scenario.to_dict()
    summary["solver"] = solver
    write_run(args.out, result, summary, _title(scenario, solver))
    print(f"{solver}: {summary['status']}, final z = {summary['final_z']:.6g} m, "
          f"{summary['steps']} steps in {summary['wall_time_s']:.2f} s -> {args.out}")
    if summary["status"] != "ok":
        print(f"hoverfmu: {summary['message']}", file=sys.stderr)
        return 1
    return 0


def _build(args):
    from fmus.build import build_all_isolated

    for name, path in build_all_isolated(args.out).items():
        print(f"{name}: {path}")
    return 0


def _species(_args):
    from fmus.common.species import COEFFICIENT_NAMES, species_parameters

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


COMMANDS = {"build": _build, "species": _species,
            "run": lambda args: _run(args, "co-simulation"),
            "reference": lambda args: _run(args, "reference")}


def main(argv=None):
    try:
        args = _make_parser().parse_args(argv)
        return COMMANDS[args.command](args)
    except (UsageError, ScenarioError) as error:
        print(f"hoverfmu: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hoverfmu: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
