"""The report's plan and its cost, before it runs: the GA's budget (section 6), what section 11's studies
cover (:class:`BeyondPlan`: :data:`FULL_PLAN`, the quick plans of :data:`QUICK_LEVELS`, :func:`report_plan`),
the measured cost of a run of each kind (:func:`measure_costs`), the runs of a report (:func:`planned_work`)
and the time they are expected to take (:func:`expected_duration`).  The plan is a function of the command
(quick or full) and the kind of FMU section 11 runs, never of a measured speed: the same command gives the
same results whatever the machine's load; the measured costs make only the estimate of the duration.  It
writes no section; section 11 reports the plan and 11.6 the expected times beside the measured ones.
"""

import time
from dataclasses import dataclass

from hoverfmu.cosim.hover import paper
from hoverfmu.cosim.hover.scenario import Scenario
from hoverfmu.cosim.studies.search import AUTHORS_BUDGET
from hoverfmu.fmus.common.species import SPECIES, species_parameters
from hoverfmu.fmus.kinds import FmuKind

from .ga_pid import PROFILE_POINTS
from .trajectories import amplitude_step
from .wdot2 import WDOT2_READINGS

QUICK_BUDGET = dict(popsize=8, maxiter=4, stall=4, step=5e-4)
"""The GA budget of a quick report: a few generations of a small population at a 5e-4 s step."""
FULL_BUDGET = dict(popsize=AUTHORS_BUDGET.popsize, maxiter=AUTHORS_BUDGET.maxiter, stall=AUTHORS_BUDGET.stall,
                   step=None)
"""The authors' GA budget (:data:`hoverfmu.cosim.studies.search.AUTHORS_BUDGET`, MATLAB ga's defaults for three
variables) at the PID's default step (step None)."""


def budget_text(budget):
    """The sentence of the report on the GA's ``budget`` (a dict of :data:`FULL_BUDGET`'s keys)."""
    step = "the PID's default step 2.5e-4 s" if budget["step"] is None else f"a {budget['step']:g} s step"
    given = (budget["popsize"], budget["maxiter"], budget["stall"])
    authors = " (the authors' MATLAB ga defaults)" if given == (
        AUTHORS_BUDGET.popsize, AUTHORS_BUDGET.maxiter, AUTHORS_BUDGET.stall) else ""
    return (f"pymoo's genetic algorithm, population {budget['popsize']}, up to {budget['maxiter']} generations, "
            f"stopping after {budget['stall']} without improvement{authors}, 10 s runs at {step}")


@dataclass(frozen=True)
class BeyondPlan:
    """What the "Beyond the paper" studies cover (:data:`FULL_PLAN`, :data:`QUICK_LEVELS`, :func:`report_plan`)."""

    horizon_species: tuple
    """Table III's point over the long horizon."""
    amplitudes: tuple
    """Hawkmoth dither amplitudes (rad/s) of the long-horizon scan."""
    amplitude_t_end: float
    region_species: tuple
    a_factors: tuple
    K_values: tuple
    delay_species: tuple
    """The delay margin and its windows."""
    delay_max: float
    window_delays: tuple
    noise_species: tuple
    noise_variances: tuple
    filter_species: tuple
    omega_h_factors: tuple
    omega_l_factors: tuple

    def as_dict(self):
        return {k: list(v) if isinstance(v, tuple) else v for k, v in self.__dict__.items()}


def _powers(base, exponents):
    """``base`` to each of ``exponents``, as floats."""
    return tuple(float(base ** e) for e in exponents)


def a_factors(n):
    """``n`` (odd) factors of Table III's a, evenly spaced in log from 0.25 to 4, 1 in the middle."""
    step = (n - 1) / 4
    return _powers(2.0, [k / step for k in range(-(n - 1) // 2, (n - 1) // 2 + 1)])


def K_values(n):
    """``n`` (odd) gains K evenly spaced in log from 1e2 to 1e6, 1e4 in the middle."""
    step = (n - 1) / 4
    return _powers(10.0, [k / step for k in range((n - 1) // 2, 3 * (n - 1) // 2 + 1)])


def _delays(last, spacing):
    """s: 0, ``spacing``, ... up to ``last``, rounded to 1 ms."""
    return tuple(round(spacing * k, 3) for k in range(round(last / spacing) + 1))


ALL_AMPLITUDES = (160.0, 170.0, 175.0, 180.0, 185.0)
FULL_PLAN = BeyondPlan(
    horizon_species=SPECIES, amplitudes=ALL_AMPLITUDES, amplitude_t_end=200.0,
    region_species=SPECIES, a_factors=a_factors(13), K_values=K_values(13),
    delay_species=SPECIES, delay_max=0.25, window_delays=_delays(0.2, 0.005),
    noise_species=SPECIES, noise_variances=_powers(10.0, [k / 2 for k in range(-24, -5)]),  # 1e-12 .. 1e-3
    filter_species=SPECIES, omega_h_factors=(0.0, 0.01, 0.03, 0.1, 0.3, 1.0),
    omega_l_factors=(0.0, 0.03, 0.1, 0.3, 1.0, 3.0))

QUICK_LADDERS = {
    # study: its resolutions, least first (each a set of BeyondPlan fields); QUICK_LEVELS picks one of each
    "long horizon": [dict(horizon_species=("hawkmoth",), amplitudes=(160.0, 180.0)),
                     dict(horizon_species=SPECIES, amplitudes=(160.0, 180.0)),
                     dict(horizon_species=SPECIES, amplitudes=ALL_AMPLITUDES)],
    "stability region": [*(dict(region_species=("hawkmoth",), a_factors=a_factors(n), K_values=K_values(n))
                           for n in (3, 5, 7, 9, 13)),
                         dict(region_species=("hawkmoth", "cranefly", "hummingbird"), a_factors=a_factors(13),
                              K_values=K_values(13)),
                         dict(region_species=SPECIES, a_factors=a_factors(13), K_values=K_values(13))],
    "delay margin": [dict(delay_species=("hawkmoth",), delay_max=0.025, window_delays=_delays(0.05, 0.01)),
                     dict(delay_species=SPECIES, delay_max=0.025, window_delays=_delays(0.05, 0.01)),
                     dict(delay_species=SPECIES, delay_max=0.05, window_delays=_delays(0.1, 0.01)),
                     dict(delay_species=SPECIES, delay_max=0.1, window_delays=_delays(0.2, 0.005)),
                     dict(delay_species=SPECIES, delay_max=0.25, window_delays=_delays(0.2, 0.005))],
    "noise tolerance": [dict(noise_species=("hawkmoth",), noise_variances=_powers(10.0, range(-12, -3, 2))),
                        dict(noise_species=("hawkmoth", "bumblebee"), noise_variances=_powers(10.0, range(-12, -2))),
                        dict(noise_species=SPECIES, noise_variances=_powers(10.0, range(-12, -2))),
                        dict(noise_species=SPECIES, noise_variances=FULL_PLAN.noise_variances)],
    "filters": [dict(filter_species=("hawkmoth",), omega_h_factors=(0.0, 0.1), omega_l_factors=(0.0, 0.3)),
                dict(filter_species=("hawkmoth",), omega_h_factors=(0.0, 0.1, 1.0), omega_l_factors=(0.0, 0.3, 3.0)),
                dict(filter_species=SPECIES, omega_h_factors=(0.0, 0.1, 1.0), omega_l_factors=(0.0, 0.3, 3.0)),
                dict(filter_species=SPECIES, omega_h_factors=FULL_PLAN.omega_h_factors,
                     omega_l_factors=FULL_PLAN.omega_l_factors)],
}
QUICK_AMPLITUDE_T_END = 100.0
QUICK_LEVELS = {
    True: {"long horizon": 1, "stability region": 1, "delay margin": 0, "noise tolerance": 0, "filters": 0},
    False: {study: 0 for study in QUICK_LADDERS},
}
"""{whether section 11 runs native FMUs: {study: index into its QUICK_LADDERS entry}}: the quick report's
resolution of each study, fixed for the kind of FMU.  With native FMUs (the default command's section 11, and
``--native``'s and ``--fmi 3``'s): long horizon for all six species and two hawkmoth amplitudes, a 5 x 5
hawkmoth stability region, the hawkmoth's delay margin to 25 ms, the hawkmoth's noise tolerance on 5 variances,
a 2 x 2 hawkmoth filter grid (docs/reproduce.md gives the time of the whole quick report with them).  With the
pythonfmu FMUs (where no C compiler builds the native ones), about 30 times slower per step, every study at its
coarsest."""


def quick_levels_plan(levels):
    """The BeyondPlan of the quick report at ``levels`` ({study: index into its QUICK_LADDERS entry})."""
    fields_ = {"amplitude_t_end": QUICK_AMPLITUDE_T_END}
    for study, ladder in QUICK_LADDERS.items():
        fields_.update(ladder[levels[study]])
    return BeyondPlan(**fields_)


def quick_levels(study_kind):
    """The quick report's {study: level} for section 11 run with the FMUs of ``study_kind`` (an FmuKind or its
    name): :data:`QUICK_LEVELS` of a native kind or of the pythonfmu one."""
    return dict(QUICK_LEVELS[FmuKind.named(study_kind).native])


def report_plan(quick, study_kind):
    """Section 11's BeyondPlan of a report: the quick one of ``study_kind`` (:func:`quick_levels`) or
    :data:`FULL_PLAN`; nothing else decides it."""
    return quick_levels_plan(quick_levels(study_kind)) if quick else FULL_PLAN


QUICK_PLAN = report_plan(True, FmuKind.NATIVE)
"""The quick plan of section 11 with native FMUs (:data:`QUICK_LEVELS`)."""


def study_kind(kind, quick):
    """The FMU kind of section 11 and of the GA: the report's ``kind``, except for a quick report with the
    pythonfmu kind where the native FMUs can be built here: then native, which runs the same numbers faster."""
    if kind.native or not quick:
        return kind
    from hoverfmu.fmus.compiler import missing_reason

    return FmuKind.NATIVE if missing_reason("linux64") is None else kind


LOOPS = {"es": dict(controller="es"), "es_block": dict(controller="es", delay=0.01), "pid": dict(controller="pid"),
         "ga": dict(controller="pid")}
"""The kinds of run whose cost :func:`measure_costs` measures: ES on the compiled loop, ES with a function block
(the Python loop: delays, noise, the lift sensor), PID, and the GA's evaluation of a PID candidate (FMUs kept
loaded, z alone recorded: ``search.evaluate_batch``)."""
COST_LENGTHS = {"es": (0.1, 4.0), "es_block": (0.1, 2.0), "pid": (0.05, 1.0), "ga": (0.05, 1.0)}
"""s: the two run lengths each cost is measured from (50 / 2000, 50 / 1000, 200 / 4000, 200 / 4000 steps: a few
seconds of the workers' time with the pythonfmu FMUs, before the report starts)."""
FIXED_IDLE_S = 40.0
"""s: what the plan's run counts do not cover (figures, the reference solves of section 8, the eigenvalues of
sections 9 and 11.5, opening the grids' stores), measured on quick and full reports on an idle 2-core machine
(docs/reproduce.md); :func:`fixed_seconds` scales it by this process's speed at the start."""
PROBE_IDLE_S = 0.25
"""s: :func:`_probe` on an idle core of the machine FIXED_IDLE_S was measured on."""
TUNING_WORK_SHARE = 0.17
"""Of the tuning's upper bound (every generation, every candidate run to its end), the share of simulated time
the ten tunings at the authors' budget took, measured on the full report of 2026-12-17 (0.10-0.31 by case:
early stopping and the stall rule; docs/tuning.md)."""
def _probe():
    """s: a fixed piece of pure Python work (the client's speed: figures, sympy and the report are such work)."""
    started = time.perf_counter()
    total = 0
    for i in range(5_000_000):
        total += i & 7
    return time.perf_counter() - started


def fixed_seconds():
    """s: the report's fixed part at this process's speed now (FIXED_IDLE_S x the slowdown of :func:`_probe`,
    the median of three)."""
    return FIXED_IDLE_S * max(1.0, sorted(_probe() for _ in range(3))[1] / PROBE_IDLE_S)


def _cost_task(options, fmu_hash):
    """s: the median of three runs' co-simulation time (loading, loop, freeing), after one to warm the worker."""
    from hoverfmu.cosim.studies.sweep import run_task

    run_task({**options, "t_end": options["step"]}, fmu_hash, False)
    return sorted(run_task(options, fmu_hash, False)["summary"]["wall_time_s"] for _ in range(3))[1]


def _tuning_cost_task(case, fmu_hash):
    """s: the median of three evaluations of the paper's hawkmoth gains by the GA's evaluator, after one."""
    from hoverfmu.cosim.studies.search import evaluate_batch

    gains = [paper.GA_PID_GAINS["hawkmoth"]]
    evaluate_batch(case, gains)
    return sorted(evaluate_batch(case, gains)[0][4] for _ in range(3))[1]


def measure_costs(client, fmu_hash, kinds):
    """{(kind, loop): (seconds per step, seconds per run)} on the workers, for each kind of FMU in ``kinds``
    (FmuKinds) and each loop of :data:`LOOPS`: from runs of two lengths
    (the per-run part is loading and the summary), all submitted at once, so measured with every worker busy."""
    from hoverfmu.cosim.studies.sweep import canonical
    from hoverfmu.cosim.studies.tuning import PidCost

    futures = {}
    for kind in sorted(set(kinds)):
        for loop, options in LOOPS.items():
            if loop == "ga":
                step = Scenario(controller="pid").step
                futures[(kind, loop)] = [client.submit(_tuning_cost_task, PidCost("hawkmoth", 0.2, t, step, fmu_hash,
                                                                                  kind), fmu_hash, pure=False)
                                         for t in COST_LENGTHS[loop]]
            else:
                futures[(kind, loop)] = [
                    client.submit(_cost_task, canonical(Scenario(native=kind.native, fmi=kind.fmi, t_end=t, **options)),
                                  fmu_hash, pure=False) for t in COST_LENGTHS[loop]]
    costs = {}
    for (kind, loop), (short, long) in futures.items():
        step = Scenario(**LOOPS[loop]).step
        steps = [round(t / step) for t in COST_LENGTHS[loop]]
        per_step = max((long.result() - short.result()) / (steps[1] - steps[0]), 0.0)
        costs[(kind, loop)] = (per_step, max(short.result() - steps[0] * per_step, 0.0))
    return costs


def planned_work(quick, plan, budget, kind, study_kind):
    """The runs of a report as [(section, kind, loop, runs, steps per run, parallel)], upper bounds where a
    study stops early (a run that diverges ends early; the delay margin stops at its first failure); the GA's
    entry (section "6 GA") counts every candidate of every generation run to its end.  ``kind``: the report's
    kind of FMU, ``study_kind`` that of the GA and section 11 (FmuKinds).  Section 11's entries are labelled by
    study ("11 stable_region", ...; "11 figures": the runs behind its long-horizon figure)."""
    from hoverfmu.cosim.studies import beyond

    def steps(t_end, step):
        return round(t_end / step)
    es_t = 5.0 if quick else 10.0
    work = [("2", kind, "es", 1, sum(steps(es_t, amplitude_step(species_parameters(n)["f"])) for n in SPECIES),
             True),
            ("2", kind, "es", len(SPECIES) * 2, steps(0.3, 2.5e-4), True),  # J = wdot^2: diverges within 0.3 s
            ("3", kind, "es", 2, steps(10.0, 2e-3), True),
            ("5", study_kind, "es", 20, steps(10.0, 2e-3), True),
            ("5", study_kind, "pid", 5, steps(20.0, 2.5e-4), True),
            ("7", kind, "es_block", 4, steps(10.0, 2e-3), True), ("7", kind, "es_block", 1, steps(10.0, 1e-4), True),
            ("7", kind, "es_block", 5 * (2 if quick else 4), steps(10.0, 2e-3), True),
            ("10", kind, "es_block", len(WDOT2_READINGS), steps(10.0, 2e-3), True)]
    pid_step = budget["step"] or 2.5e-4
    cases = len(SPECIES) + len(paper.W0_CASES) - 1
    work += [("6 GA", study_kind, "ga", cases * budget["popsize"] * (budget["maxiter"] + 1), steps(10.0, pid_step),
              True),
             ("6", study_kind, "pid", cases * 2, steps(20.0, 2.5e-4) + steps(10.0, pid_step), True),
             ("6", study_kind, "ga", cases * PROFILE_POINTS, steps(10.0, pid_step), True)]  # the cost profiles
    long_runs = steps(beyond.LONG_T_END, beyond.LONG_STEP)
    region = len(plan.region_species) * len(plan.a_factors) * len(plan.K_values)
    filters = len(plan.filter_species) * len(plan.omega_h_factors) * len(plan.omega_l_factors)
    delays = len(plan.delay_species) * (round(plan.delay_max / 1e-3) + 1)
    noise = len(plan.noise_species) * (len(plan.noise_variances) + 3) * 10
    fine_long = steps(beyond.LONG_T_END, beyond.FINE_STEP)
    for label, loop, runs, each in (
            ("long_horizon", "es", len(plan.horizon_species), fine_long),
            ("amplitude_scan", "es", len(plan.amplitudes), steps(plan.amplitude_t_end, beyond.FINE_STEP)),
            ("stable_region", "es", region, long_runs),
            ("stable_region", "es", -(-region // 5), steps(beyond.LONG_T_END, beyond.CHECK_STEP)),
            ("delay_margin", "es_block", delays, steps(beyond.SHORT_T_END, beyond.DELAY_STEP)),
            ("delay_margin", "es_block", 2 * len(plan.delay_species), steps(beyond.SHORT_T_END, beyond.FINE_STEP)),
            ("delay_windows", "es_block", len(plan.delay_species) * len(plan.window_delays),
             steps(beyond.SHORT_T_END, beyond.DELAY_STEP)),
            ("noise_tolerance", "es_block", noise, steps(beyond.SHORT_T_END, beyond.NOISE_STEP)),
            *((key, "es", runs, each) for key in ("wdot2_washout", "z2_filters")
              for runs, each in ((filters, long_runs),
                                 (-(-filters // 3), steps(beyond.LONG_T_END, beyond.CHECK_STEP)))),
    ):
        work.append((f"11 {label}", study_kind, loop, runs, each, True))
    return work


def expected_duration(costs, work, workers, fixed_s=FIXED_IDLE_S):
    """What ``work`` (:func:`planned_work`) is expected to take with ``costs`` (:func:`measure_costs`) on
    ``workers`` workers: {"total_s", "fixed_s", "tuning_s" (the GA at :data:`TUNING_WORK_SHARE` of its bound),
    "tuning_bound_s", "sections": {section label: s}}; ``fixed_s`` the part the run counts do not cover."""
    sections, tuning_bound = {}, 0.0
    for section, kind, loop, runs, steps, parallel in work:
        per_step, per_run = costs[(kind, loop)]
        seconds = runs * (per_run + steps * per_step) / (workers if parallel else 1)
        if section == "6 GA":
            tuning_bound += seconds
            seconds *= TUNING_WORK_SHARE
        sections[section] = sections.get(section, 0.0) + seconds
    return {"total_s": fixed_s + sum(sections.values()), "fixed_s": fixed_s, "tuning_s": sections.get("6 GA", 0.0),
            "tuning_bound_s": tuning_bound, "sections": sections}
