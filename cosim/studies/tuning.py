"""PID tuning with a genetic algorithm at the authors' budget, each generation evaluated in batches on Dask.

The paper's authors tuned (kp, ki, kd) with MATLAB's ``ga`` at its defaults
for three variables (docs/conventions.md): a population of 50, up to
300 generations, stopping after 50 generations without improvement, bounds
:data:`hoverfmu.cosim.hover.paper.GA_BOUNDS`, cost = the sum over a 10 s run
of (0.1 - z)^2, a failed simulation scoring infinity.  Here the same budget,
stopping rule, bounds and cost drive pymoo's single-objective ``GA``:

* **samples**: every communication step of the co-simulation, both ends
  included (t_end / step + 1 samples; the step is the scenario's default for
  the PID unless given).  The authors' Simulink sampling is not published,
  so our cost differs from theirs by a scale factor (about the ratio of the
  sample counts); the argmin, not the scale, is what matters.
* **failed runs** (diverged, or an FMU error) cost :func:`failure_cost`
  instead of inf: a finite number larger than the cost of any run that
  completes (every |z| within :data:`hoverfmu.cosim.hover.scenario.Z_BOUND`),
  graded by how long the run lasted (a run failing after completing the
  communication steps up to t costs F x (2 - t / t_end), F the base
  penalty; counted in whole steps, so the same for FMI 2.0 and 3.0 FMUs).  Any completed run still beats
  any failed one, so the argmin is that of the paper's cost; the grading
  tells the search which failures are nearer to stable (over the paper's
  linearly sampled bounds most initial candidates diverge: a PID whose U
  turns negative lifts the body ever harder, lift growing with U^2).
* **search**: pymoo's ``GA`` with its defaults (uniform sampling of the
  bounds, linear as MATLAB's; binary tournament; SBX crossover; polynomial
  mutation; duplicates eliminated; (mu + lambda) survival of the
  ``popsize`` best of parents and offspring), ``popsize`` offspring per
  generation.  Generation 0 is the initial population; then up to
  ``maxiter`` generations, stopping earlier once the best cost has not
  improved by more than a relative :data:`STALL_TOLERANCE` (MATLAB's
  FunctionTolerance) for ``stall`` generations in a row.  Seeded; the costs
  are deterministic, so a seed gives identical gains on any number of
  workers and batches, and after any interruption (:func:`tune_pid`'s
  checkpoint).  The GA is the default as the authors' algorithm; measured
  against scipy's differential evolution with the same population and
  stopping rule, DE found lower costs where both found stable gains, the GA
  found small stable regions (the cranefly's) more often (docs/tuning.md;
  ``benchmarks/compare_tuners.py``).
* **stopped early**: a candidate whose partial cost (the sum so far, checked
  every 1000 steps) already exceeds the cost of the *worst* member of the
  current population is stopped and recorded as ``stopped`` with that
  partial sum, a lower bound of its cost.  This changes nothing in the
  search: survival keeps the ``popsize`` best of parents and offspring,
  sorted stably with the parents first, so an offspring whose cost is at
  least the worst parent's never survives, and whatever cost it would have
  reached, it would have been dropped the same way.  The population, the best
  gains and every decision are those of the run without stopping (tested);
  only the logged costs of stopped candidates are lower bounds.  The
  initial population is never stopped.

The evaluation itself (:func:`evaluate_batch`, on a worker): the FMUs stay
loaded in the worker between candidates (a new instance per candidate from
the same library: the same numbers as loading them anew, tested), only z is
recorded (the cost reads nothing else), and the compiled master loop runs it.
"""

import math
import os
import pickle
import sys
import threading
import time
from dataclasses import dataclass, field, replace

import numpy as np

from hoverfmu.cosim.hover import paper
from hoverfmu.cosim.hover.scenario import Z_BOUND, Scenario

GAIN_NAMES = ("kp", "ki", "kd")
CHECK_T_END = 20.0
"""Length of the runs that report overshoot and settling time of the gains, s
(the paper's tab:ES_optimal_PID_disturbance runs)."""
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

    popsize: int = 50
    maxiter: int = 300
    stall: int = 50

    def __post_init__(self):
        for name in ("popsize", "maxiter", "stall"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        if self.popsize < 2:
            raise ValueError(f"popsize must be >= 2 (a GA mates pairs), got {self.popsize}")

    def text(self):
        return f"population {self.popsize}, up to {self.maxiter} generations, stall {self.stall}"


AUTHORS_BUDGET = Budget(50, 300, 50)
"""MATLAB ga's defaults for three variables, as the authors ran it."""


def pid_scenario(species, w0, t_end, step, gains, native=False, fmi=2):
    """The PID scenario with gains (kp, ki, kd); ``step`` None: the scenario's default for the PID; ``native``
    and ``fmi`` the kind of FMU (fmi = 3: the native FMI 3.0 FMUs)."""
    return Scenario(species=species, controller="pid", w0=w0, t_end=t_end, **({} if step is None else {"step": step}),
                    params={f"controller.{name}": float(value) for name, value in zip(GAIN_NAMES, gains)},
                    native=native, fmi=fmi)


def failure_cost(t_end, step, failed_at=None):
    """Cost of a run that failed at ``failed_at`` s (None: the base penalty F).

    F is more than 10 x the largest cost a completed run can have (every
    sample at |z| = Z_BOUND); a failure at t costs F x (2 - t / t_end), so
    any failure costs at least F and an earlier one more.
    """
    samples = round(t_end / step) + 1
    base = 10.0 * samples * (Z_BOUND + 1.0) ** 2
    return base if failed_at is None else base * (2.0 - min(max(failed_at / t_end, 0.0), 1.0))


# --- one evaluation, on a worker ---------------------------------------------------------------

@dataclass(frozen=True)
class PidCost:
    """The tuning cost of gains (kp, ki, kd) for one case, evaluated on a Dask worker holding the FMUs
    ``fmu_hash`` (of the kind ``native``, FMI version ``fmi``): sum over every communication step of
    (z_desired - z)^2, in m^2 (z_desired is the PID's set point, 0.1 m); :func:`failure_cost` for a failed
    run.  ``cost(gains)`` evaluates one candidate fully; :func:`evaluate_batch` many, with early stopping."""

    species: str
    w0: float
    t_end: float
    step: float
    fmu_hash: str
    native: bool = False
    fmi: int = 2

    def __call__(self, gains):
        return evaluate_batch(self, [gains])[0][0]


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


def _evaluate(case, paths, gains, threshold):
    """(cost, outcome, failed_at, share of the run simulated) of one candidate on the loaded FMUs; stopped once
    the partial cost exceeds ``threshold`` (checked at the loop's progress points; inf: never)."""
    try:
        setup = pid_scenario(case.species, case.w0, case.t_end, case.step, gains, case.native, case.fmi).setup
    except ValueError:  # a gain the FMU's variable table refuses: a failed simulation
        return failure_cost(case.t_end, case.step, 0.0), "failed", 0.0, 0.0
    return run_cost(setup.system, paths, case.t_end, case.step, setup.controller["z_desired"], threshold)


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
    """The run's watch (see :func:`hoverfmu.cosim.master.execution.simulate`): sums (z_desired - z)^2 over the
    rows recorded so far and stops the run once the sum exceeds ``threshold`` (with a margin of 1e-9 relative
    for the order of summation, so that a stopped candidate's full cost certainly exceeds it)."""

    def __init__(self, threshold, z_desired):
        self.threshold, self.z_desired = threshold, z_desired
        self.active = math.isfinite(threshold)
        self.done, self.partial = 0, 0.0

    def __call__(self, rows):
        self.partial += float(np.sum((self.z_desired - rows[:, 0]) ** 2))
        self.done += len(rows)
        if self.partial > self.threshold * (1.0 + 1e-9):
            raise _Stopped


def evaluate_batch(case, candidates, thresholds=None):
    """Evaluate ``candidates`` (gain triples) of ``case`` (a :class:`PidCost`) on this Dask worker.

    ``thresholds[i]``: stop candidate i once its partial cost exceeds it (None
    or inf: run it fully).  Returns [(cost, outcome, failed_at_s, share of the
    run simulated, seconds, CPU seconds)] in order, ``outcome`` one of
    :data:`OUTCOMES`; a stopped candidate's cost is the partial sum at the stop
    (a lower bound).  The CPU seconds are this thread's (time.thread_time): the
    work itself, which other processes on the machine do not inflate.
    """
    from hoverfmu.cosim.hover.fmu_store import fmu_paths
    from hoverfmu.cosim.studies.dask_runner import worker_fmu_dir

    paths = fmu_paths(worker_fmu_dir(case.fmu_hash, case.native, case.fmi), native=case.native, fmi=case.fmi)
    thresholds = [math.inf] * len(candidates) if thresholds is None else thresholds
    out = []
    for gains, threshold in zip(candidates, thresholds):
        started, cpu = time.perf_counter(), time.thread_time()
        cost, outcome, failed_at, share = _evaluate(case, paths, tuple(map(float, gains)), float(threshold))
        out.append((cost, outcome, failed_at, share, time.perf_counter() - started, time.thread_time() - cpu))
    return out


# --- a generation on the cluster ----------------------------------------------------------------

class BatchEvaluator:
    """Evaluates a generation's candidates on a Dask client, split into batches of about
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


# --- the search ----------------------------------------------------------------------------------

def _problem():
    from pymoo.core.problem import Problem

    return Problem(n_var=3, n_obj=1, xl=np.array(paper.GA_BOUNDS[0]), xu=np.array(paper.GA_BOUNDS[1]))


class GeneticSearch:
    """pymoo's GA driven generation by generation (ask, evaluate, tell); picklable for checkpoints.

    :meth:`thresholds` gives each candidate the cost above which it cannot
    survive: the worst cost of the current population (none for the initial
    population); see the module docstring.
    """

    name = "genetic algorithm (pymoo GA)"

    def __init__(self, popsize, seed):
        from pymoo.algorithms.soo.nonconvex.ga import GA
        from pymoo.core.termination import NoTermination

        self.algorithm = GA(pop_size=popsize, eliminate_duplicates=True, seed=seed)
        self.algorithm.setup(_problem(), termination=NoTermination(), seed=seed, verbose=False)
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
    """scipy's differential evolution (scipy's defaults: best1bin, mutation dithered in (0.5, 1), recombination
    0.7; ``updating="deferred"``, so a generation is evaluated at once; no polish; started from a Latin
    hypercube of exactly ``popsize`` points), one generation per :meth:`step`; picklable for checkpoints.

    scipy's solver evaluates through a map it is given: here one that hands the generation to the evaluator
    of the current :meth:`step`, with each trial's threshold the cost of the member it replaces only with a
    cost no higher (its target): a trial past it cannot enter the population, so stopping it early changes
    nothing.  The solver (``DifferentialEvolutionSolver``) is the class ``differential_evolution`` runs; scipy
    does not export it, and its ``population_energies`` are read here.
    """

    name = "differential evolution (scipy)"

    def __init__(self, popsize, seed):
        from scipy.optimize._differentialevolution import DifferentialEvolutionSolver
        from scipy.stats import qmc

        lower, upper = map(np.array, paper.GA_BOUNDS)
        start = qmc.scale(qmc.LatinHypercube(d=3, rng=np.random.default_rng(seed)).random(popsize), lower, upper)
        self.map = _GenerationMap()
        self.solver = DifferentialEvolutionSolver(_unused_cost, list(zip(lower, upper)), init=start, tol=0.0,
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


def _unused_cost(x):  # scipy's solver needs a function; the generation map evaluates instead
    raise RuntimeError("evaluated through the generation map")


class _GenerationMap:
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


SEARCHES = {"ga": GeneticSearch, "de": DifferentialSearch}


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


def paper_gains(species, w0):
    """The paper's GA-optimal gains for (species, w0), or None where none are published."""
    if species == "hawkmoth" and w0 in paper.HAWKMOTH_GA_PID_GAINS:
        return paper.HAWKMOTH_GA_PID_GAINS[w0]
    return paper.GA_PID_GAINS.get(species) if w0 == 0.2 else None


class _State:
    """What a checkpoint holds: the search (with its random state), the record and the stall count."""

    def __init__(self, settings, search):
        self.settings, self.search = settings, search
        self.generation, self.stall, self.best = -1, 0, None  # best: (cost, gains)
        self.evaluations, self.history, self.message = [], [], ""
        self.cpu_s = 0.0

    @property
    def finished(self):
        return bool(self.message)


def _load_checkpoint(path, settings):
    """The saved state at ``path`` when it is of the same settings, else None (a foreign or unreadable one is
    set aside: it cannot be resumed)."""
    if path is None or not os.path.exists(path):
        return None
    try:
        with open(path, "rb") as handle:
            state = pickle.load(handle)
        if state.settings == settings:
            return state
    except Exception:  # truncated by hand, another version: start afresh
        pass
    print(f"hoverfmu: {path} holds another tuning; starting afresh", file=sys.stderr)
    return None


def _save_checkpoint(path, state):
    """Write ``state`` to ``path`` atomically (a kill at any moment leaves the previous checkpoint or this one).

    cloudpickle (Dask's), because pymoo's operators hold closures that pickle cannot name; the file is read
    back with pickle by the same installation."""
    import cloudpickle

    from hoverfmu.cosim.hover.results import atomic_path

    if path is None:
        return
    with atomic_path(path) as tmp:
        tmp.write_bytes(cloudpickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL))


def tune_pid(client, fmu_hash, species, w0=0.2, popsize=50, maxiter=300, stall=50, seed=0, t_end=10.0,
             step=None, check_t_end=CHECK_T_END, progress=False, native=False, checkpoint=None,
             early_stop=True, on_generation=None, algorithm="ga", fmi=2):
    """Tune (kp, ki, kd) for ``species`` at initial velocity ``w0`` (m/s); return a :class:`TuningResult`.

    A GA of ``popsize`` candidates (module docstring): the initial population
    and then up to ``maxiter`` generations of ``popsize`` offspring, stopped
    after ``stall`` generations without improvement; runs of ``t_end`` s at
    the communication step ``step`` (s; None: the scenario's default for the
    PID).  Defaults: the authors' budget (:data:`AUTHORS_BUDGET`).

    ``checkpoint``: a file to which the state is written after every
    generation (atomically), and from which a tuning of the same settings
    resumes: an interrupted tuning run again finishes with the result of an
    uninterrupted one, bit for bit.  ``early_stop`` False runs every
    candidate to its end (the same search, slower).  ``on_generation(state)``
    is called after each generation's checkpoint (tests interrupt there).
    ``progress``: a bar per generation on a terminal's stderr.  ``algorithm``:
    "ga" (:class:`GeneticSearch`) or "de" (:class:`DifferentialSearch`, with
    the same population, budget, stall rule and early stopping).  ``native``
    and ``fmi``: the kind of FMU (shipped under ``fmu_hash``); fmi = 3, the
    native FMI 3.0 FMUs, gives the same costs as the native FMI 2.0 ones.
    """
    started = time.perf_counter()
    budget = Budget(popsize, maxiter, stall)
    if algorithm == "de" and popsize < 5:
        raise ValueError(f"differential evolution needs a population of at least 5, got {popsize}")
    scenario = pid_scenario(species, w0, t_end, step, paper.GA_BOUNDS[0], native, fmi)  # validates, before any work
    step, native = scenario.step, scenario.native
    case = PidCost(species, float(w0), float(t_end), float(step), fmu_hash, native, fmi)
    failed = failure_cost(t_end, step)
    settings = dict(species=species, w0=float(w0), popsize=popsize, maxiter=maxiter, stall=stall, seed=seed,
                    t_end=float(t_end), step=float(step), bounds=paper.GA_BOUNDS, native=native, fmu_hash=fmu_hash,
                    algorithm=SEARCHES[algorithm].name, stall_tolerance=STALL_TOLERANCE,
                    **({} if fmi == 2 else {"fmi": fmi}))  # FMI 2.0's settings as they were: checkpoints resume
    state = _load_checkpoint(checkpoint, settings)
    resumed_at = None if state is None else state.generation
    if state is None:
        state = _State(settings, SEARCHES[algorithm](popsize, seed))
    evaluate = BatchEvaluator(client, case)
    bar = _generation_bar(maxiter + 1, failed, progress, state)
    try:
        while not state.finished:
            _generation(state, evaluate, budget, failed, early_stop)
            _save_checkpoint(checkpoint, state)
            bar.after_generation(state)
            if on_generation is not None:
                on_generation(state)
    finally:
        bar.close()
    cost, gains = state.best
    result = TuningResult({**settings, "early_stop": early_stop}, gains, cost, len(state.evaluations),
                          state.generation, state.message, failed, list(state.evaluations), list(state.history),
                          resumed_at=resumed_at, cpu_s=getattr(state, "cpu_s", 0.0))
    result.checks = _checks(client, case, result.gains, paper_gains(species, w0), check_t_end)
    result.wall_time_s = time.perf_counter() - started
    return result


def _generation(state, evaluate, budget, failed, early_stop):
    """Ask, evaluate and tell one generation; update the record, the stall count and the stopping message."""
    candidates, rows = state.search.step(evaluate, early_stop)
    state.generation += 1
    g = state.generation
    previous = state.best
    state.cpu_s = getattr(state, "cpu_s", 0.0) + sum(row[5] for row in rows)  # (a checkpoint of before cpu_s)
    for gains, (cost, outcome, _, share, *_) in zip(candidates, rows):
        state.evaluations.append((g, *map(float, gains), float(cost), OUTCOMES.index(outcome), float(share)))
        if outcome != "stopped" and (state.best is None or cost < state.best[0]):
            state.best = (float(cost), tuple(map(float, gains)))
    if g > 0:
        improved = state.best[0] < previous[0] - STALL_TOLERANCE * abs(previous[0])
        state.stall = 0 if improved else state.stall + 1
    outcomes = [row[1] for row in rows]
    state.history.append((g, len(state.evaluations), state.best[0], *state.best[1],
                          outcomes.count("completed") / len(rows), outcomes.count("stopped") / len(rows)))
    if state.stall >= budget.stall:
        state.message = f"stopped: no improvement in {budget.stall} generations (generation {g})"
    elif g >= budget.maxiter:
        state.message = f"stopped: {budget.maxiter} generations"


class _generation_bar:
    """tqdm over generations showing the best cost so far and the shares of completed and stopped runs."""

    def __init__(self, total, failed, enabled, state):
        from tqdm import tqdm

        self.bar = tqdm(total=total, unit="gen", dynamic_ncols=True, initial=state.generation + 1,
                        disable=not (enabled and sys.stderr.isatty()))
        self.failed = failed

    def after_generation(self, state):
        _, _, best, *_, completed, stopped = state.history[-1]
        self.bar.set_postfix_str(f"best cost {best:.4g}, completed {completed:.0%}, stopped early {stopped:.0%}, "
                                 f"stall {state.stall}", refresh=False)
        self.bar.update(1)

    def close(self):
        self.bar.close()


def _checks(client, case, found, published, t_end):
    """Tuning cost and a t_end-s run of the found gains and of the paper's (on the cluster)."""
    from hoverfmu.cosim.studies.sweep import canonical, run_task

    cases = {"found": found, **({"paper": published} if published is not None else {})}
    futures = {name: (client.submit(evaluate_batch, case, [tuple(gains)], pure=False),
                      client.submit(run_task, canonical(pid_scenario(case.species, case.w0, t_end, case.step, gains,
                                                                     case.native, case.fmi)),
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
