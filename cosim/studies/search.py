"""The search behind ``tune-pid`` and ``tune``: a GA, DE or CMA-ES (:class:`CmaSearch`, with restarts) over a box of
values or of their log10 (:class:`InLogValues`), each generation evaluated in batches on Dask, with a budget, a stall
rule, early stopping of hopeless candidates (GA and DE) and a checkpoint after every generation.

What is searched is a *case* (:class:`hoverfmu.cosim.studies.tuning.PidCost`,
:class:`hoverfmu.cosim.studies.parameter_tuning.ParameterCost`): the values of a
candidate give a co-simulation (:class:`CandidateRun`) whose cost is the sum over
every communication step, both ends included, of (z_target - z)^2, m^2.

* **failed runs** (diverged, or an FMU error) cost :func:`failure_cost` instead
  of inf: a finite number larger than the cost of any run that completes (every
  |z| within :data:`hoverfmu.cosim.hover.scenario.Z_BOUND`), graded by how long
  the run lasted (a run failing after completing the communication steps up to t
  costs F x (2 - t / t_end), F the base penalty; counted in whole steps, so the
  same for FMI 2.0 and 3.0 FMUs).  Any completed run still beats any failed one,
  so the argmin is that of the plain cost; the grading tells the search which
  failures are nearer to stable.
* **search**: pymoo's ``GA`` with its defaults (:class:`GeneticSearch`: uniform
  sampling of the bounds; binary tournament; SBX crossover; polynomial mutation;
  duplicates eliminated; (mu + lambda) survival of the ``popsize`` best of
  parents and offspring), ``popsize`` offspring per generation; or scipy's
  differential evolution (:class:`DifferentialSearch`).  Generation 0 is the
  initial population; then up to ``maxiter`` generations, stopping earlier once
  the best cost has not improved by more than a relative :data:`STALL_TOLERANCE`
  (MATLAB's FunctionTolerance) for ``stall`` generations in a row
  (:class:`Budget`).  Seeded; the costs are deterministic, so a seed gives
  identical values on any number of workers and batches, and after any
  interruption (:func:`run_search`'s checkpoint).
* **stopped early**: a candidate whose partial cost (the sum so far, checked
  every 1000 steps) already exceeds the cost above which it cannot survive (the
  GA: the *worst* member of the current population; DE: the member it would
  replace) is stopped and recorded as ``stopped`` with that partial sum, a lower
  bound of its cost.  This changes nothing in the search: survival keeps the
  ``popsize`` best of parents and offspring, sorted stably with the parents
  first, so an offspring whose cost is at least the worst parent's never
  survives, and whatever cost it would have reached, it would have been dropped
  the same way.  The population, the best values and every decision are those
  of the run without stopping (tested); only the logged costs of stopped
  candidates are lower bounds.  The initial population is never stopped.

The evaluation itself (:func:`evaluate_batch`, on a worker): the FMUs stay loaded
in the worker between candidates (a new instance per candidate from the same
library: the same numbers as loading them anew, tested), only z is recorded (the
cost reads nothing else), and the compiled master loop runs it.
"""

import math
import os
import pickle
import sys
import threading
import time
from collections import namedtuple
from dataclasses import dataclass, replace

import numpy as np

from hoverfmu.cosim.hover.scenario import Z_BOUND
from hoverfmu.fmus.errors import InputError

STALL_TOLERANCE = 1e-6
"""Relative decrease of the best cost that counts as an improvement (MATLAB ga's FunctionTolerance)."""
TASK_SECONDS = 1.0
"""About how much work one Dask task carries: a generation is split into batches of this many seconds."""
OUTCOMES = ("completed", "failed", "stopped")
"""Of an evaluation: ran to t_end; diverged or refused (failure cost); stopped early (partial cost)."""


@dataclass(frozen=True)
class Budget:
    """A search budget: population size, at most ``maxiter`` generations after the initial population, and
    the stall rule's number of generations without improvement."""

    popsize: int
    maxiter: int
    stall: int
    evaluations: int | None = None
    """At most about this many evaluations (the generation that reaches it is the last); None: no such limit."""

    def __post_init__(self):
        for name in ("popsize", "maxiter", "stall", "evaluations"):
            value = getattr(self, name)
            if name == "evaluations" and value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise InputError(f"{name} must be an integer >= 1, got {value!r}")
        if self.popsize < 2:
            raise InputError(f"popsize must be >= 2 (a GA mates pairs), got {self.popsize}")

    def text(self):
        limit = "" if self.evaluations is None else f", up to {self.evaluations} evaluations"
        return f"population {self.popsize}, up to {self.maxiter} generations{limit}, stall {self.stall}"

    def settings(self):
        """The budget's entries of a search's settings (no ``evaluations`` when unlimited: the settings, hence
        the checkpoints, of a budget without it stay as they were)."""
        limit = {} if self.evaluations is None else {"evaluations": self.evaluations}
        return dict(popsize=self.popsize, maxiter=self.maxiter, stall=self.stall, **limit)


AUTHORS_BUDGET = Budget(50, 300, 50)
"""MATLAB ga's defaults for three variables, as the paper's authors tuned the PID: the budget of the GA and DE."""
CMAES_BUDGET = Budget(10, 1000, 150, evaluations=3000)
"""The default of ``tune-pid`` (CMA-ES in log gains): a first population of 10, doubled at each global run, at
most 3000 evaluations, stopping after 150 generations without improvement of the best (docs/tuning.md)."""


def failure_cost(t_end, step, failed_at=None):
    """Cost of a run of ``t_end`` s at the communication step ``step`` (s) that failed at ``failed_at`` s (None:
    the base penalty F), m^2.

    F is more than 10 x the largest cost a completed run can have (every
    sample at |z| = Z_BOUND); a failure at t costs F x (2 - t / t_end), so
    any failure costs at least F and an earlier one more.
    """
    samples = round(t_end / step) + 1
    base = 10.0 * samples * (Z_BOUND + 1.0) ** 2
    return base if failed_at is None else base * (2.0 - min(max(failed_at / t_end, 0.0), 1.0))


# --- one evaluation, on a worker ---------------------------------------------------------------

CandidateRun = namedtuple("CandidateRun", "system fmu_paths z_target")
"""A candidate's cost run: its SystemDescription, the loaded FMUs' paths, and z_target (m) of the cost."""


class _Stopped(Exception):
    """Raised from the loop's progress point: the partial cost passed the candidate's threshold."""


_loaded = threading.local()  # per worker thread: its SlavePool (the FMUs loaded once)


def _pool():
    """The worker thread's pool of loaded FMUs (made on first use; unloaded when the worker exits)."""
    from hoverfmu.cosim.master.execution import SlavePool

    pool = getattr(_loaded, "pool", None)
    if pool is None:
        import atexit

        pool = _loaded.pool = SlavePool()
        atexit.register(pool.close)  # the extracted copies go with the worker
    return pool


def run_cost(system, paths, t_end, step, z_target, threshold):
    """(cost, outcome, failed_at, share of the run simulated) of a candidate's ``system`` on the loaded FMUs
    ``paths``: the sum of (z_target - z)^2 over the communication points, or the failure cost; stopped once the
    partial cost exceeds ``threshold`` (checked at the loop's progress points; inf: never)."""
    from hoverfmu.cosim.master.execution import simulate, step_count
    from hoverfmu.cosim.master.slave import FmuCallError

    system = replace(system, observed={"z": "plant.z"})  # the cost reads z alone
    watch = _PartialCost(threshold, z_target)
    try:
        result = simulate(system, paths, step, t_end, pool=_pool(), watch=watch if watch.active else None)
    except _Stopped:
        return watch.partial, "stopped", None, watch.done / step_count(t_end, step)
    except FmuCallError:  # an FMU rejected its set-up
        return failure_cost(t_end, step, 0.0), "failed", 0.0, 0.0
    if result.status != "ok":
        # graded by the communication steps completed: an FMI 3.0 FMU reports the time it reached in the failed
        # step (lastSuccessfulTime), an FMI 2.0 one cannot, and the cost must not depend on the FMI version
        failed_at = min(result.failed_at_s, result.steps * step)
        return failure_cost(t_end, step, failed_at), "failed", failed_at, min(failed_at / t_end, 1.0)
    return float(np.sum((z_target - result.column("z")) ** 2)), "completed", None, 1.0


class _PartialCost:
    """The run's watch (see :func:`hoverfmu.cosim.master.execution.simulate`): sums (z_target - z)^2 over the
    rows recorded so far and stops the run once the sum exceeds ``threshold`` (with a margin of 1e-9 relative
    for the order of summation, so that a stopped candidate's full cost certainly exceeds it)."""

    def __init__(self, threshold, z_target):
        self.threshold, self.z_target = threshold, z_target
        self.active = math.isfinite(threshold)
        self.done, self.partial = 0, 0.0

    def __call__(self, rows):
        self.partial += float(np.sum((self.z_target - rows[:, 0]) ** 2))
        self.done += len(rows)
        if self.partial > self.threshold * (1.0 + 1e-9):
            raise _Stopped


def evaluate_candidate(case, fmus, values, threshold):
    """(cost, outcome, failed_at, share of the run simulated) of one candidate ``values`` of ``case`` on the
    FMUs ``fmus`` (what ``case.worker_fmus()`` gave); stopped once the partial cost exceeds ``threshold`` (inf:
    never).  Values the case's scenario refuses (a ValueError) are a failed simulation."""
    try:
        run = case.candidate_run(values, fmus)
    except ValueError:  # a value a variable table or an FMU's type refuses
        return failure_cost(case.t_end, case.step, 0.0), "failed", 0.0, 0.0
    return run_cost(run.system, run.fmu_paths, case.t_end, case.step, run.z_target, threshold)


def evaluate_batch(case, candidates, thresholds=None):
    """Evaluate ``candidates`` (value tuples) of ``case`` on this Dask worker.

    ``case``: has ``t_end`` and ``step`` (s), ``worker_fmus()`` (on the worker:
    the FMUs its runs need, found once per batch) and ``candidate_run(values,
    fmus)`` (a :class:`CandidateRun`; ValueError for values its scenario refuses).
    ``thresholds[i]``: stop candidate i once its partial cost exceeds it (None
    or inf: run it fully).  Returns [(cost, outcome, failed_at_s, share of the
    run simulated, seconds, CPU seconds)] in order, ``outcome`` one of
    :data:`OUTCOMES`; a stopped candidate's cost is the partial sum at the stop
    (a lower bound).  The CPU seconds are this thread's (time.thread_time): the
    work itself, which other processes on the machine do not inflate.
    """
    fmus = case.worker_fmus()
    thresholds = [math.inf] * len(candidates) if thresholds is None else thresholds
    out = []
    for values, threshold in zip(candidates, thresholds):
        started, cpu = time.perf_counter(), time.thread_time()
        cost, outcome, failed_at, share = evaluate_candidate(case, fmus, tuple(map(float, values)), float(threshold))
        out.append((cost, outcome, failed_at, share, time.perf_counter() - started, time.thread_time() - cpu))
    return out


# --- a generation on the cluster ----------------------------------------------------------------

class BatchEvaluator:
    """Evaluates a generation's candidates of ``case`` on a Dask client, split into batches of about
    :data:`TASK_SECONDS` of work each (sized from the previous generation's measured times; never fewer
    batches than workers while there are candidates for them).  Batching does not change any result."""

    def __init__(self, client, case):
        self.client, self.case = client, case
        self.seconds_per_candidate = None

    def batch_size(self, n):
        workers = max(1, len(self.client.scheduler_info().get("workers", {})))
        spread = -(-n // workers)
        if self.seconds_per_candidate is None:
            return max(1, -(-n // (4 * workers)))
        return int(max(1, min(spread, round(TASK_SECONDS / max(self.seconds_per_candidate, 1e-6)))))

    def __call__(self, candidates, thresholds):
        """:func:`evaluate_batch`'s rows of every candidate, in order."""
        candidates = [tuple(map(float, c)) for c in candidates]
        size = self.batch_size(len(candidates))
        futures = [self.client.submit(evaluate_batch, self.case, candidates[i:i + size], list(thresholds[i:i + size]),
                                      pure=False) for i in range(0, len(candidates), size)]
        try:
            results = [row for batch in self.client.gather(futures) for row in batch]
        finally:
            self.client.cancel(futures)
        self.seconds_per_candidate = float(np.mean([r[4] for r in results]))
        return results


# --- the searches ----------------------------------------------------------------------------------

class GeneticSearch:
    """pymoo's GA over the box ``bounds`` = (lows, highs), driven generation by generation (ask, evaluate,
    tell); picklable for checkpoints.

    :meth:`thresholds` gives each candidate the cost above which it cannot
    survive: the worst cost of the current population (none for the initial
    population); see the module docstring.
    """

    name = "genetic algorithm (pymoo GA)"

    def __init__(self, popsize, seed, bounds):
        from pymoo.algorithms.soo.nonconvex.ga import GA
        from pymoo.core.problem import Problem
        from pymoo.core.termination import NoTermination

        lows, highs = (np.array(b, dtype=float) for b in bounds)
        self.algorithm = GA(pop_size=popsize, eliminate_duplicates=True, seed=seed)
        self.algorithm.setup(Problem(n_var=len(lows), n_obj=1, xl=lows, xu=highs), termination=NoTermination(),
                             seed=seed, verbose=False)
        self.pending = None

    def ask(self):
        self.pending = self.algorithm.ask()
        return self.pending.get("X")

    def thresholds(self, n):
        population = self.algorithm.pop
        if population is None or len(population) == 0:
            return [math.inf] * n
        return [float(np.max(population.get("F")))] * n

    def tell(self, costs):
        self.pending.set("F", np.asarray(costs, dtype=float).reshape(-1, 1))
        self.algorithm.tell(infills=self.pending)
        self.pending = None

    def step(self, evaluate, early_stop):
        """Ask, evaluate with ``evaluate`` and tell one generation; return (candidates, rows)."""
        candidates = self.ask()
        thresholds = self.thresholds(len(candidates)) if early_stop else [math.inf] * len(candidates)
        rows = evaluate(candidates, thresholds)
        self.tell([row[0] for row in rows])
        return candidates, rows


class DifferentialSearch:
    """scipy's differential evolution over the box ``bounds`` = (lows, highs) (scipy's defaults: best1bin,
    mutation dithered in (0.5, 1), recombination 0.7; ``updating="deferred"``, so a generation is evaluated at
    once; no polish; started from a Latin hypercube of exactly ``popsize`` points), one generation per
    :meth:`step`; picklable for checkpoints.

    scipy's solver evaluates through a map it is given: here one that hands the generation to the evaluator
    of the current :meth:`step`, with each trial's threshold the cost of the member it replaces only with a
    cost no higher (its target): a trial past it cannot enter the population, so stopping it early changes
    nothing.  The solver (``DifferentialEvolutionSolver``) is the class ``differential_evolution`` runs; scipy
    does not export it, and its ``population_energies`` are read here.
    """

    name = "differential evolution (scipy)"
    MIN_POPSIZE = 5
    """The smallest population scipy's solver accepts."""

    def __init__(self, popsize, seed, bounds):
        from scipy.optimize._differentialevolution import DifferentialEvolutionSolver
        from scipy.stats import qmc

        lower, upper = map(np.array, bounds)
        start = qmc.scale(qmc.LatinHypercube(d=len(lower), rng=np.random.default_rng(seed)).random(popsize),
                          lower, upper)
        self.map = GenerationMap()
        self.solver = DifferentialEvolutionSolver(unused_cost, list(zip(lower, upper)), init=start, tol=0.0,
                                                  maxiter=10 ** 9, updating="deferred", workers=self.map,
                                                  polish=False, rng=seed)
        self.map.solver = self.solver

    def step(self, evaluate, early_stop):
        """Evaluate one generation (the initial population first) with ``evaluate``; return (candidates, rows)."""
        self.map.evaluate, self.map.early_stop = evaluate, early_stop
        try:
            next(self.solver)
        finally:
            self.map.evaluate = None  # the client is not part of a checkpoint
        return self.map.last


def unused_cost(x):
    """The function scipy's solver requires; :class:`GenerationMap` evaluates instead, so it is never called."""
    raise RuntimeError("evaluated through the generation map")


class GenerationMap:
    """The map scipy's solver evaluates a generation with (see :class:`DifferentialSearch`)."""

    def __init__(self):
        self.evaluate, self.early_stop, self.solver, self.last = None, True, None, None

    def __call__(self, func, items):
        candidates = [tuple(map(float, x)) for x in items]
        targets = self.solver.population_energies  # inf before the initial population is evaluated
        thresholds = list(targets[:len(candidates)]) if self.early_stop else [math.inf] * len(candidates)
        rows = self.evaluate(candidates, thresholds)
        self.last = (candidates, rows)
        return [row[0] for row in rows]


class CmaSearch:
    """CMA-ES (Hansen's ``cma``, the engine of pymoo's CMAES) over the box ``bounds`` = (lows, highs), scaled to
    the unit cube, with restarts of two kinds, one run after the other (one generation per :meth:`step`;
    picklable for checkpoints):

    * **global** runs (IPOP): from the next point of a scrambled Sobol sequence over the cube (space-filling:
      no two start points close), with a step size of :data:`SIGMA0` of the box's side and a population of
      ``popsize`` doubled at each global run;
    * **local** runs: after a global run that found a new best so far, one run from that best with the
      first population and a small step size (:data:`SIGMA_LOCAL`).  A global run converges where most of its
      population went; its best candidate can lie elsewhere (in a narrow basin next to gains that diverge, which
      the run's mean avoids), and a run started there finds that basin's minimum.  Only global runs' bests are
      refined, so local runs cannot hold the budget from global ones (as in BIPOP-CMA-ES, small and large
      runs alternate; here the small ones start at the best so far instead of a random point).

    A run ends when it meets one of cma's stopping criteria (its steps below :data:`TOLX` of the side, for a local
    run :data:`TOLX_LOCAL`; its costs spreading by less than :data:`TOLFUN`; stagnation, ...).  :attr:`runs`
    records (kind, population, step size, evaluations before it) of every run started.

    All random numbers (the Sobol scrambling and cma's normal samples, through its ``randn`` option) come from
    one numpy Generator seeded with ``seed`` and held in the search, so a checkpoint holds them too (cma's own
    seed would seed numpy's global generator, which a checkpoint does not hold).  pymoo's ``CMAES`` runs cma's
    ``fmin`` as a generator, which cannot be pickled, hence cma's ask and tell here.

    No early stopping: CMA-ES weighs the ranks of all candidates of a generation, so a candidate's cost
    cannot be cut short without changing the search.  Failed runs end where they diverge.
    """

    name = "CMA-ES (cma) with global (IPOP, Sobol starts) and local restarts"
    SIGMA0 = 0.25
    """Initial step size of a global run, a share of the box's side (cma's advice: a quarter of the range)."""
    SIGMA_LOCAL = 0.01
    """Initial step size of a local run, a share of the box's side (in log gains: 0.04 decades, 10 %)."""
    TOLX = 1e-4
    """A global run stops once its steps are below this share of the box's side (in log gains: 4e-4 decades)."""
    TOLX_LOCAL = 1e-6
    """... a local run once below this (4e-6 decades, 1e-5 relative in the gains): where the paper's gains lie at
    a minimum (hawkmoth w0 = -0.2, -0.3), costs 2e-8 relative apart are 1e-5 apart in the gains."""
    TOLFUN = 1e-9
    """... or once its costs spread by less than this, m^2."""
    INCPOPSIZE = 2
    STARTS_LOG2 = 6
    """2^6 Sobol start points: more global runs than any budget of doubling populations holds."""

    def __init__(self, popsize, seed, bounds):
        from scipy.stats import qmc

        self.lows, self.highs = (np.array(b, dtype=float) for b in bounds)
        self.rng = np.random.default_rng(seed)
        self.starts = qmc.Sobol(len(self.lows), rng=self.rng).random_base2(self.STARTS_LOG2)
        self.popsize, self.es = popsize, None
        self.best = None  # (cost, point in the unit cube) of the best candidate so far
        self.unrefined = False  # a global run found a best so far that no local run has started from
        self.runs, self.evaluated = [], 0
        self.start_run()

    @property
    def global_runs(self):
        return sum(1 for kind, *_ in self.runs if kind == "global")

    def start_run(self):
        """A local run from the best so far if a global run found it, else the next global run."""
        import cma

        if self.unrefined:
            kind, population, sigma, start = "local", self.popsize, self.SIGMA_LOCAL, self.best[1]
            self.unrefined, tolx = False, self.TOLX_LOCAL
        else:
            kind, sigma, tolx = "global", self.SIGMA0, self.TOLX
            population = self.popsize * self.INCPOPSIZE ** self.global_runs
            start = self.starts[self.global_runs % len(self.starts)]
        options = dict(popsize=population, bounds=[0.0, 1.0], seed=float("nan"), randn=NormalSamples(self.rng),
                       tolx=tolx, tolfun=self.TOLFUN, verbose=-9, verb_disp=0, verb_log=0)
        self.es = cma.CMAEvolutionStrategy(np.array(start, dtype=float), sigma, options)
        self.runs.append((kind, population, sigma, self.evaluated))

    def step(self, evaluate, early_stop):
        """Ask, evaluate with ``evaluate`` (no early stopping) and tell one generation; return (candidates, rows)."""
        asked = self.es.ask()
        unit = [np.clip(x, 0.0, 1.0) for x in asked]  # within the bounds already (cma's BoundTransform)
        candidates = [tuple(map(float, self.lows + x * (self.highs - self.lows))) for x in unit]
        rows = evaluate(candidates, [math.inf] * len(candidates))
        costs = [row[0] for row in rows]
        self.es.tell(asked, costs)
        self.evaluated += len(costs)
        best = int(np.argmin(costs))
        if self.best is None or costs[best] < self.best[0]:
            self.best = (float(costs[best]), unit[best].copy())
            self.unrefined = self.unrefined or self.runs[-1][0] == "global"
        if self.es.stop():
            self.start_run()
        return candidates, rows


class NormalSamples:
    """cma's ``randn`` option: standard normal samples of a given shape from the search's Generator."""

    def __init__(self, rng):
        self.rng = rng

    def __call__(self, *shape):
        return self.rng.standard_normal(shape)


class InLogValues:
    """A search (:class:`GeneticSearch`, :class:`DifferentialSearch`, :class:`CmaSearch`) over log10 of the values:
    each candidate it draws is raised to 10^x before it is evaluated and recorded.  For bounds that span
    decades (the PID gains': four), where a search in the values themselves spends nearly all its candidates
    in the top decade."""

    def __init__(self, search, bounds):
        self.search = search
        self.lows, self.highs = (np.array(b, dtype=float) for b in bounds)
        self.name = f"{search.name}, in log10 values"

    def step(self, evaluate, early_stop):
        evaluated = []

        def in_values(candidates, thresholds):  # clipped: 10^log10(b) may differ from b in the last bit
            evaluated[:] = [tuple(map(float, np.clip(10.0 ** np.asarray(c, dtype=float), self.lows, self.highs)))
                            for c in candidates]
            return evaluate(evaluated, thresholds)
        _, rows = self.search.step(in_values, early_stop)
        return list(evaluated), rows


SEARCHES = {"ga": GeneticSearch, "de": DifferentialSearch, "cmaes": CmaSearch}
SPACES = ("linear", "log")
"""Where a search draws its candidates: in the values, or in their log10 (:class:`InLogValues`)."""


def new_search(algorithm, space, popsize, seed, bounds):
    """The search ``algorithm`` (a key of :data:`SEARCHES`) of ``popsize`` over ``bounds`` in ``space``."""
    if space == "linear":
        return SEARCHES[algorithm](popsize, seed, bounds)
    return InLogValues(SEARCHES[algorithm](popsize, seed, np.log10(np.array(bounds, dtype=float))), bounds)


def search_name(algorithm, space):
    """The name a search's settings record (that of :func:`new_search`'s search)."""
    return SEARCHES[algorithm].name + ("" if space == "linear" else ", in log10 values")


# --- the generation loop and its checkpoints ----------------------------------------------------

class SearchState:
    """What a checkpoint holds: the search (with its random state), the record and the stall count.

    ``evaluations``: (generation, *values, cost, outcome index into :data:`OUTCOMES`, share of its run
    simulated) of every evaluation, generation 0 being the initial population; ``history``: per generation
    (generation, evaluations so far, best cost so far, its values, completed share, stopped share)."""

    def __init__(self, settings, search):
        self.settings, self.search = settings, search
        self.generation, self.stall, self.best = -1, 0, None  # best: (cost, values)
        self.evaluations, self.history, self.message = [], [], ""
        self.cpu_s = 0.0

    @property
    def finished(self):
        return bool(self.message)

    def advance(self, evaluate, budget, early_stop):
        """Ask, evaluate and tell one generation; update the record, the stall count and the stopping message."""
        candidates, rows = self.search.step(evaluate, early_stop)
        self.generation += 1
        g = self.generation
        previous = self.best
        self.cpu_s = getattr(self, "cpu_s", 0.0) + sum(row[5] for row in rows)  # (a checkpoint of before cpu_s)
        for values, (cost, outcome, _, share, *_) in zip(candidates, rows):
            self.evaluations.append((g, *map(float, values), float(cost), OUTCOMES.index(outcome), float(share)))
            if outcome != "stopped" and (self.best is None or cost < self.best[0]):
                self.best = (float(cost), tuple(map(float, values)))
        if g > 0:
            improved = self.best[0] < previous[0] - STALL_TOLERANCE * abs(previous[0])
            self.stall = 0 if improved else self.stall + 1
        outcomes = [row[1] for row in rows]
        self.history.append((g, len(self.evaluations), self.best[0], *self.best[1],
                             outcomes.count("completed") / len(rows), outcomes.count("stopped") / len(rows)))
        if self.stall >= budget.stall:
            self.message = f"stopped: no improvement in {budget.stall} generations (generation {g})"
        elif g >= budget.maxiter:
            self.message = f"stopped: {budget.maxiter} generations"
        elif budget.evaluations is not None and len(self.evaluations) >= budget.evaluations:
            self.message = f"stopped: {len(self.evaluations)} evaluations (generation {g})"


_MOVED = {("hoverfmu.cosim.studies.tuning", "_State"): SearchState,
          ("hoverfmu.cosim.studies.tuning", "GeneticSearch"): GeneticSearch,
          ("hoverfmu.cosim.studies.tuning", "DifferentialSearch"): DifferentialSearch,
          ("hoverfmu.cosim.studies.tuning", "_GenerationMap"): GenerationMap,
          ("hoverfmu.cosim.studies.tuning", "_unused_cost"): unused_cost,
          ("hoverfmu.cosim.studies.parameter_tuning", "BoundedGeneticSearch"): GeneticSearch}
"""Where the classes of checkpoints written before this module existed live now (the same attributes), so
that an interrupted tuning of an earlier hoverfmu resumes."""


class _CheckpointUnpickler(pickle.Unpickler):
    def find_class(self, module, name):
        return _MOVED.get((module, name)) or super().find_class(module, name)


def load_checkpoint(path, settings):
    """The saved :class:`SearchState` at ``path`` when it is of the same settings, else None (a foreign or
    unreadable one is set aside: it cannot be resumed)."""
    if path is None or not os.path.exists(path):
        return None
    try:
        with open(path, "rb") as handle:
            state = _CheckpointUnpickler(handle).load()
        if state.settings == settings:
            return state
    except Exception:  # truncated by hand, another version: start afresh
        pass
    print(f"hoverfmu: {path} holds another tuning; starting afresh", file=sys.stderr)
    return None


def save_checkpoint(path, state):
    """Write ``state`` to ``path`` atomically (a kill at any moment leaves the previous checkpoint or this one).

    cloudpickle (Dask's), because pymoo's operators hold closures that pickle cannot name; the file is read
    back with pickle by the same installation."""
    import cloudpickle

    from hoverfmu.cosim.hover.results import atomic_path

    if path is None:
        return
    with atomic_path(path) as tmp:
        tmp.write_bytes(cloudpickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL))


@dataclass(frozen=True)
class SearchOutcome:
    """A finished search: the best cost and its values, the record (as :class:`SearchState`'s), the number
    of generations after the initial population, the stopping message, the CPU seconds of its evaluations
    on the workers (also those before a resume) and the generation it resumed after (None: started afresh)."""

    cost: float
    values: tuple
    evaluations: list
    history: list
    generations: int
    message: str
    cpu_s: float
    resumed_at: int | None


def run_search(evaluate, settings, new_search, budget, checkpoint=None, early_stop=True, progress=False,
               on_generation=None):
    """Run a search to its end (module docstring); return a :class:`SearchOutcome`.

    ``evaluate(candidates, thresholds)``: the generation's rows (a :class:`BatchEvaluator`); ``new_search()``:
    a :class:`GeneticSearch` or :class:`DifferentialSearch`, unless ``checkpoint`` holds a state of the same
    ``settings`` (a dict of everything that decides the result), which is resumed.  The state is written to
    ``checkpoint`` after every generation (atomically), so an interrupted search run again finishes with the
    result of an uninterrupted one, bit for bit.  ``early_stop`` False runs every candidate to its end (the
    same search, slower).  ``on_generation(state)`` is called after each generation's checkpoint (tests
    interrupt there).  ``progress``: a bar per generation on a terminal's stderr.
    """
    state = load_checkpoint(checkpoint, settings)
    resumed_at = None if state is None else state.generation
    if state is None:
        state = SearchState(settings, new_search())
    bar = GenerationBar(budget.maxiter + 1, progress, state)
    try:
        while not state.finished:
            state.advance(evaluate, budget, early_stop)
            save_checkpoint(checkpoint, state)
            bar.after_generation(state)
            if on_generation is not None:
                on_generation(state)
    finally:
        bar.close()
    cost, values = state.best
    return SearchOutcome(cost, values, list(state.evaluations), list(state.history), state.generation,
                         state.message, getattr(state, "cpu_s", 0.0), resumed_at)


class GenerationBar:
    """tqdm over generations showing the best cost so far and the shares of completed and stopped runs."""

    def __init__(self, total, enabled, state):
        from tqdm import tqdm

        self.bar = tqdm(total=total, unit="gen", dynamic_ncols=True, initial=state.generation + 1,
                        disable=not (enabled and sys.stderr.isatty()))

    def after_generation(self, state):
        _, _, best, *_, completed, stopped = state.history[-1]
        self.bar.set_postfix_str(f"best cost {best:.4g}, completed {completed:.0%}, stopped early {stopped:.0%}, "
                                 f"stall {state.stall}", refresh=False)
        self.bar.update(1)

    def close(self):
        self.bar.close()
