"""PID tuning at the authors' budget: the cost of gains (kp, ki, kd), the scenario, the paper's gains, the check
runs and the written results; the search itself is :mod:`hoverfmu.cosim.studies.search`'s.

The paper's authors tuned (kp, ki, kd) with MATLAB's ``ga`` at its defaults
for three variables (docs/conventions.md): a population of 50, up to
300 generations, stopping after 50 generations without improvement
(:data:`AUTHORS_BUDGET`), bounds :data:`hoverfmu.cosim.hover.paper.GA_BOUNDS`,
cost = the sum over a 10 s run of (0.1 - z)^2, a failed simulation scoring
infinity.  Here the same budget, stopping rule, bounds and cost drive pymoo's
single-objective ``GA`` (or scipy's differential evolution), each generation
evaluated in batches on Dask, with the search module's failure grading, early
stopping and checkpoints:

* **samples**: every communication step of the co-simulation, both ends
  included (t_end / step + 1 samples; the step is the scenario's default for
  the PID unless given).  The authors' Simulink sampling is not published,
  so our cost differs from theirs by a scale factor (about the ratio of the
  sample counts); the argmin, not the scale, is what matters.
* **failed runs** cost :func:`failure_cost`, graded by how long the run
  lasted: over the paper's linearly sampled bounds most initial candidates
  diverge (a PID whose U turns negative lifts the body ever harder, lift
  growing with U^2), and the grading tells the search which failures are
  nearer to stable.
* **algorithm**: ``tune-pid``'s default is CMA-ES with global (IPOP) and
  local restarts in log10 gains (:class:`~hoverfmu.cosim.studies.search.CmaSearch`,
  :data:`~hoverfmu.cosim.studies.search.CMAES_BUDGET`: at most 3000
  evaluations); ``algorithm="ga"`` (this function's default, which
  ``reproduce`` runs) is the authors' procedure: the GA in the gains
  themselves at their budget; ``"de"``: differential evolution in log10 gains
  (docs/tuning.md; ``benchmarks/compare_tuners.py``).
"""

import math
import time
from dataclasses import dataclass, field

import numpy as np

from hoverfmu.cosim.hover import paper
from hoverfmu.cosim.hover.scenario import Scenario
from hoverfmu.cosim.studies.search import (
    AUTHORS_BUDGET,
    OUTCOMES,
    SEARCHES,
    SPACES,
    STALL_TOLERANCE,
    BatchEvaluator,
    Budget,
    CandidateRun,
    DifferentialSearch,
    evaluate_batch,
    failure_cost,
    new_search,
    run_search,
    search_name,
)
from hoverfmu.fmus.errors import InputError
from hoverfmu.fmus.kinds import FmuKind

GAIN_NAMES = ("kp", "ki", "kd")
CHECK_T_END = 20.0
"""Length of the runs that report overshoot and settling time of the gains, s
(the paper's tab:ES_optimal_PID_disturbance runs)."""


def pid_scenario(species, w0, t_end, step, gains, kind=FmuKind.PYTHONFMU):
    """The PID scenario with gains (kp, ki, kd); ``step`` None: the scenario's default for the PID; ``kind`` the
    FmuKind."""
    return Scenario(species=species, controller="pid", w0=w0, t_end=t_end, **({} if step is None else {"step": step}),
                    params={f"controller.{name}": float(value) for name, value in zip(GAIN_NAMES, gains)},
                    native=kind.native, fmi=kind.fmi)


@dataclass(frozen=True)
class PidCost:
    """The tuning cost of gains (kp, ki, kd) for one case, evaluated on a Dask worker holding the FMUs
    ``fmu_hash`` (of ``kind``): sum over every communication step of
    (z_desired - z)^2, in m^2 (z_desired is the PID's set point, 0.1 m); :func:`failure_cost` for a failed
    run.  ``cost(gains)`` evaluates one candidate fully; :func:`evaluate_batch` many, with early stopping."""

    species: str
    w0: float
    t_end: float
    step: float
    fmu_hash: str
    kind: FmuKind = FmuKind.PYTHONFMU

    def __call__(self, gains):
        return evaluate_batch(self, [gains])[0][0]

    def worker_fmus(self):
        """On a worker: the paths of the shipped FMUs of this case's kind."""
        from hoverfmu.cosim.hover.fmu_store import fmu_paths
        from hoverfmu.cosim.studies.dask_runner import worker_fmu_dir

        return fmu_paths(worker_fmu_dir(self.fmu_hash, self.kind), kind=self.kind)

    def candidate_run(self, gains, fmu_paths):
        """The PID scenario's run with ``gains`` (a ValueError for gains the FMU's variable table refuses)."""
        setup = pid_scenario(self.species, self.w0, self.t_end, self.step, gains, self.kind).setup
        return CandidateRun(setup.system, fmu_paths, setup.controller["z_desired"])


@dataclass
class TuningResult:
    """Best gains, the search's record and the check runs.

    ``evaluations``: (generation, kp, ki, kd, cost, outcome index into
    :data:`OUTCOMES`, share of its run simulated) of every evaluation,
    generation 0 being the initial population; ``history``: per generation (generation, evaluations so far,
    best cost so far, its kp, ki, kd, completed share, stopped share);
    ``checks``: 'found' and, when published, 'paper' -> gains, tuning cost and
    the summary of a CHECK_T_END run.
    """

    settings: dict
    gains: tuple
    cost: float
    nfev: int
    nit: int
    message: str
    failure_cost: float
    evaluations: list = field(default_factory=list)
    history: list = field(default_factory=list)
    checks: dict = field(default_factory=dict)
    wall_time_s: float = 0.0
    resumed_at: int | None = None
    cpu_s: float = 0.0
    """CPU seconds of the search's evaluations on the workers (the generations run now and before a resume)."""


def default_space(algorithm):
    """Where ``algorithm`` searches unless told: the GA in the gains themselves (the authors' procedure, MATLAB's
    ga over linear bounds), differential evolution and CMA-ES in log10 gains (the bounds span four decades)."""
    return "linear" if algorithm == "ga" else "log"


def paper_gains(species, w0):
    """The paper's GA-optimal gains for (species, w0), or None where none are published."""
    if species == "hawkmoth" and w0 in paper.HAWKMOTH_GA_PID_GAINS:
        return paper.HAWKMOTH_GA_PID_GAINS[w0]
    return paper.GA_PID_GAINS.get(species) if w0 == 0.2 else None


def tune_pid(client, fmu_hash, species, w0=0.2, popsize=AUTHORS_BUDGET.popsize, maxiter=AUTHORS_BUDGET.maxiter,
             stall=AUTHORS_BUDGET.stall, seed=0, t_end=10.0, step=None, check_t_end=CHECK_T_END, progress=False,
             kind=FmuKind.PYTHONFMU, checkpoint=None, early_stop=True, on_generation=None, algorithm="ga", space=None,
             evaluations=None):
    """Tune (kp, ki, kd) for ``species`` at initial velocity ``w0`` (m/s); return a :class:`TuningResult`.

    A GA of ``popsize`` candidates (:mod:`hoverfmu.cosim.studies.search`): the
    initial population and then up to ``maxiter`` generations of ``popsize``
    offspring, stopped after ``stall`` generations without improvement; runs of
    ``t_end`` s at the communication step ``step`` (s; None: the scenario's
    default for the PID).  Defaults: the authors' budget (:data:`AUTHORS_BUDGET`).

    ``checkpoint``, ``early_stop``, ``on_generation(state)`` and ``progress``: as
    :func:`hoverfmu.cosim.studies.search.run_search`'s (an interrupted tuning run
    again with the same settings resumes and finishes with the result of an
    uninterrupted one, bit for bit).  ``algorithm``: "ga"
    (:class:`~hoverfmu.cosim.studies.search.GeneticSearch`) or "de"
    (:class:`~hoverfmu.cosim.studies.search.DifferentialSearch`, with the same
    population, budget, stall rule and early stopping).  ``kind``: the FmuKind
    (shipped under ``fmu_hash``); the native FMI 3.0 FMUs give the same costs
    as the native FMI 2.0 ones.
    """
    started = time.perf_counter()
    budget = Budget(popsize, maxiter, stall, evaluations)
    space = default_space(algorithm) if space is None else space
    if algorithm not in SEARCHES or space not in SPACES:
        raise InputError(f"unknown search {algorithm!r} in {space!r} values: one of {', '.join(SEARCHES)} in "
                         f"{' or '.join(SPACES)} values")
    if algorithm == "de" and popsize < DifferentialSearch.MIN_POPSIZE:
        raise InputError(f"differential evolution needs a population of at least {DifferentialSearch.MIN_POPSIZE}, "
                         f"got {popsize}")
    kind = FmuKind.named(kind)
    scenario = pid_scenario(species, w0, t_end, step, paper.GA_BOUNDS[0], kind)  # validates, before any work
    step = scenario.step
    case = PidCost(species, float(w0), float(t_end), float(step), fmu_hash, kind)
    settings = dict(species=species, w0=float(w0), **budget.settings(), seed=seed,
                    t_end=float(t_end), step=float(step), bounds=paper.GA_BOUNDS, native=kind.native, fmu_hash=fmu_hash,
                    algorithm=search_name(algorithm, space), stall_tolerance=STALL_TOLERANCE,
                    **({} if kind.fmi == 2 else {"fmi": kind.fmi}))  # FMI 2.0's settings as they were: resumable
    found = run_search(BatchEvaluator(client, case), settings,
                       lambda: new_search(algorithm, space, popsize, seed, paper.GA_BOUNDS), budget, checkpoint,
                       early_stop, progress, on_generation)
    result = TuningResult({**settings, "early_stop": early_stop}, found.values, found.cost, len(found.evaluations),
                          found.generations, found.message, failure_cost(t_end, step), found.evaluations,
                          found.history, resumed_at=found.resumed_at, cpu_s=found.cpu_s)
    result.checks = _checks(client, case, result.gains, paper_gains(species, w0), check_t_end)
    result.wall_time_s = time.perf_counter() - started
    return result


def _checks(client, case, found, published, t_end):
    """Tuning cost and a t_end-s run of the found gains and of the paper's (on the cluster)."""
    from hoverfmu.cosim.studies.sweep import canonical, run_task

    cases = {"found": found, **({"paper": published} if published is not None else {})}
    futures = {name: (client.submit(evaluate_batch, case, [tuple(gains)], pure=False),
                      client.submit(run_task, canonical(pid_scenario(case.species, case.w0, t_end, case.step, gains,
                                                                     case.kind)),
                                    case.fmu_hash, False, pure=False))
               for name, gains in cases.items()}
    checks = {}
    for name, (cost_future, run_future) in futures.items():
        summary = run_future.result()["summary"]
        checks[name] = {"gains": dict(zip(GAIN_NAMES, map(float, cases[name]))), "cost": cost_future.result()[0][0],
                        "t_end": t_end, "summary": summary}
    return checks


def cost_along(client, case, start, end, points=25, reach=0.25):
    """The tuning cost of ``case`` (a :class:`PidCost`) along the straight line in log space from gains
    ``start`` to gains ``end``: gains start^(1 - t) * end^t for ``points`` values of t evenly spaced in
    [-reach, 1 + reach] and t = 0 (``start``) and 1 (``end``), evaluated on the cluster in batches.

    Gains that differ by factors are compared along a geometric path, on which each gain keeps its sign and
    moves by the same factor per step.  Returns [{"t", "kp", "ki", "kd", "cost", "outcome"}], t increasing;
    a failed run's cost is :func:`failure_cost`.  The cost landscape between two results of a search: a
    rise between them says that no straight descending path joins them (two basins, or a curved valley).
    """
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    ts = np.union1d(np.linspace(-reach, 1.0 + reach, points), [0.0, 1.0])  # both ends exactly among them
    candidates = [tuple(map(float, start ** (1.0 - t) * end ** t)) for t in ts]
    rows = BatchEvaluator(client, case)(candidates, [math.inf] * len(candidates))
    return [{"t": float(t), **dict(zip(GAIN_NAMES, gains)), "cost": float(row[0]), "outcome": row[1]}
            for t, gains, row in zip(ts, candidates, rows)]


def barrier(profile):
    """(highest cost strictly between t = 0 and t = 1, the cost at t = 0, at t = 1) of a :func:`cost_along`
    profile: a highest cost above both ends is a barrier between two basins."""
    inside = [p["cost"] for p in profile if 0.0 < p["t"] < 1.0]
    ends = [min(profile, key=lambda p: abs(p["t"] - t))["cost"] for t in (0.0, 1.0)]
    return (max(inside) if inside else None), ends[0], ends[1]


# --- output ------------------------------------------------------------------------

def write_tuning(out, result):
    """best_gains.json, history.csv, evaluations.csv and convergence.png into ``out`` (each atomically)."""
    from pathlib import Path

    from hoverfmu.cosim.hover.results import write_json, write_trace

    out = Path(out)
    write_trace(out / "evaluations.csv", ["generation", *GAIN_NAMES, "cost", "outcome", "simulated_share"],
                np.array(result.evaluations))
    write_trace(out / "history.csv", ["generation", "evaluations", "best_cost", *GAIN_NAMES, "completed_share",
                                      "stopped_share"], np.array(result.history))
    write_json(out / "best_gains.json", {
        **dict(zip(GAIN_NAMES, result.gains)), "cost": result.cost,
        "cost_definition": "sum over every communication step (both ends) of (z_desired - z)^2, m^2; "
                           f"a run failing at t: F x (2 - t / t_end), F = {result.failure_cost:.6g}",
        "outcome_codes": dict(enumerate(OUTCOMES)),
        "settings": result.settings, "evaluations": result.nfev, "generations": result.nit,
        "message": result.message, "checks": result.checks, "wall_time_s": result.wall_time_s,
        "cpu_s": result.cpu_s,
        "resumed_at_generation": result.resumed_at})
    write_convergence_plot(out / "convergence.png", result)


def summary_lines(result, out):
    """What ``hoverfmu tune-pid`` prints of ``result``: the gains found, then each check run."""
    settings = result.settings
    resumed = "" if result.resumed_at is None else f", resumed after generation {result.resumed_at}"
    lines = [f"{settings['species']}, w0 = {settings['w0']} m/s: kp = {result.gains[0]:.4e}, "
             f"ki = {result.gains[1]:.4e}, kd = {result.gains[2]:.4e}, cost {result.cost:.6g} m^2 ({result.nfev} runs, "
             f"{result.nit} generations, {result.message}; {result.wall_time_s:.0f} s{resumed}) -> {out}"]
    for name, check in result.checks.items():
        s = check["summary"]
        metrics = (f"overshoot {format_metric(s['overshoot_pct'])} %, "
                   f"settling {format_metric(s['settling_time_s'])} s" if s["status"] == "ok" else s["message"])
        lines.append(f"  {name:<5} gains ({', '.join(f'{v:.4g}' for v in check['gains'].values())}): "
                     f"cost {check['cost']:.6g}; {check['t_end']:g} s run {s['status']}: {metrics}")
    return lines


def format_metric(value):
    """A summary's metric with two decimals, or n/a where the run has none."""
    return "n/a" if value is None else f"{value:.2f}"


def write_convergence_plot(path, result):
    """Costs of every completed evaluation and the best so far, per generation; and the best gains."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hoverfmu.cosim.hover.results import save_figure

    evaluations, history = np.array(result.evaluations), np.array(result.history)
    completed = evaluations[:, 5] == OUTCOMES.index("completed")
    figure, (costs, gains) = plt.subplots(2, 1, sharex=True, figsize=(8, 7))
    costs.scatter(evaluations[completed, 0], evaluations[completed, 4], s=6, color="0.6",
                  label="completed evaluations")
    costs.plot(history[:, 0], history[:, 2], color="C0", lw=1.5, label="best so far")
    costs.set_yscale("log")
    costs.set_ylabel("cost sum (0.1 - z)^2 [m^2]")
    costs.legend()
    costs.set_title(f"{result.settings['species']}, w0 = {result.settings['w0']} m/s: "
                    f"{result.settings['algorithm']}, seed {result.settings['seed']}")
    for column, name in enumerate(GAIN_NAMES, start=3):
        gains.plot(history[:, 0], history[:, column], label=name)
    gains.set_yscale("log")
    gains.set_ylabel("best gains")
    gains.set_xlabel("generation (0 = initial population)")
    gains.legend()
    for axis in (costs, gains):
        axis.grid(alpha=0.3)
    figure.tight_layout()
    save_figure(figure, path)
