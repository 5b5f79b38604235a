"""``hoverfmu tune``: named parameters of any scenario (a controller FMU from outside too) found by the tuning's GA.

The search is :mod:`hoverfmu.cosim.studies.tuning`'s, unchanged: pymoo's GA with its defaults over
the given bounds, the same budget and stall rule, the same failure cost (graded by how long a
failed run lasted), early stopping of a candidate whose partial cost passes the worst of the
population, checkpoints after every generation and batches on Dask.  What differs from
``tune-pid`` is the case: the parameters are any the scenario takes (``controller.K``,
``plant.kd1``, a controller FMU's own), each within [low, high], and the cost is the sum over every
communication step of (z_target - z)^2, m^2 (z_target 0 by default: the hover point of the ES
loop; 0.1 m for the paper's PID cost).
"""

import math
import time
from dataclasses import dataclass, field

import numpy as np

from hoverfmu.cosim.hover.scenario import Scenario
from hoverfmu.cosim.studies.tuning import (OUTCOMES, STALL_TOLERANCE, BatchEvaluator, Budget, GeneticSearch, _State,
                                           _generation, _generation_bar, _load_checkpoint, _save_checkpoint,
                                           failure_cost, run_cost)


@dataclass(frozen=True)
class ParameterCost:
    """The cost of parameter values for one scenario (``options``: its dict, without the tuned ``names``), on a
    worker holding the FMUs ``fmu_hash``: sum over every step of (z_target - z)^2, m^2."""

    options: dict
    names: tuple
    z_target: float
    fmu_hash: str

    @property
    def native(self):
        return bool(self.options.get("native"))

    def scenario(self, values, controller_fmu=None):
        """The scenario with ``values`` of the tuned names (None: without them), its controller FMU at
        ``controller_fmu`` when given (a worker's copy)."""
        options = {**self.options, "params": dict(self.options.get("params", {}))}
        if values is not None:
            options["params"].update(zip(self.names, map(float, values)))
        if controller_fmu is not None:
            options["controller_fmu"] = controller_fmu
        return Scenario(**options)


def _evaluate(case, paths, values, threshold, controller_fmu):
    """(cost, outcome, failed_at, share simulated) of one candidate; as tuning._evaluate, for any parameters."""
    try:
        scenario = case.scenario(values, controller_fmu)
    except ValueError:  # a value a variable table or an FMU's type refuses: a failed simulation
        return failure_cost(case.options["t_end"], case.options["step"], 0.0), "failed", 0.0, 0.0
    return run_cost(scenario.setup.system, paths, scenario.t_end, scenario.step, case.z_target, threshold)


def evaluate_parameters(case, candidates, thresholds=None):
    """On a Dask worker: [(cost, outcome, failed_at_s, share simulated, seconds, CPU seconds)] of ``candidates``
    (value tuples), as :func:`hoverfmu.cosim.studies.tuning.evaluate_batch`."""
    from hoverfmu.cosim.hover.fmu_store import fmu_paths
    from hoverfmu.cosim.studies.dask_runner import shipped_controller, worker_fmu_dir

    client_path = case.options.get("controller_fmu")
    controller = shipped_controller(case.fmu_hash, client_path) if client_path else None
    scenario = case.scenario(None, controller)  # the models it needs
    paths = fmu_paths(worker_fmu_dir(case.fmu_hash, case.native), scenario.setup.models, native=case.native,
                      fmi=scenario.fmi)
    thresholds = [math.inf] * len(candidates) if thresholds is None else thresholds
    out = []
    for values, threshold in zip(candidates, thresholds):
        started, cpu = time.perf_counter(), time.thread_time()
        cost, outcome, failed_at, share = _evaluate(case, paths, tuple(map(float, values)), float(threshold),
                                                    controller)
        out.append((cost, outcome, failed_at, share, time.perf_counter() - started, time.thread_time() - cpu))
    return out


class _Evaluator(BatchEvaluator):
    """tuning.BatchEvaluator's batches, each evaluated by :func:`evaluate_parameters`."""

    def __call__(self, candidates, thresholds):
        candidates = [tuple(map(float, c)) for c in candidates]
        size = self.batch_size(len(candidates))
        futures = [self.client.submit(evaluate_parameters, self.case, candidates[i:i + size],
                                      list(thresholds[i:i + size]), pure=False)
                   for i in range(0, len(candidates), size)]
        try:
            results = [row for batch in self.client.gather(futures) for row in batch]
        finally:
            self.client.cancel(futures)
        self.seconds_per_candidate = float(np.mean([r[4] for r in results]))
        return results


class BoundedGeneticSearch(GeneticSearch):
    """tuning.GeneticSearch (pymoo's GA at its defaults) over the box ``bounds`` = (lows, highs)."""

    def __init__(self, popsize, seed, bounds):
        from pymoo.algorithms.soo.nonconvex.ga import GA
        from pymoo.core.problem import Problem
        from pymoo.core.termination import NoTermination

        lows, highs = (np.array(b, dtype=float) for b in bounds)
        self.algorithm = GA(pop_size=popsize, eliminate_duplicates=True, seed=seed)
        self.algorithm.setup(Problem(n_var=len(lows), n_obj=1, xl=lows, xu=highs), termination=NoTermination(),
                             seed=seed, verbose=False)
        self.pending = None


@dataclass
class ParameterTuning:
    """The best values found, the search's record (as :class:`hoverfmu.cosim.studies.tuning.TuningResult`) and
    the summary of a run with them."""

    settings: dict
    values: dict
    cost: float
    nfev: int
    nit: int
    message: str
    failure_cost: float
    evaluations: list = field(default_factory=list)
    history: list = field(default_factory=list)
    check: dict = field(default_factory=dict)
    wall_time_s: float = 0.0
    resumed_at: int | None = None


def tune_parameters(client, fmu_hash, scenario, bounds, budget=Budget(), seed=0, z_target=0.0, progress=False,
                    checkpoint=None, early_stop=True):
    """Tune the parameters ``bounds`` {name: (low, high)} of ``scenario`` (module docstring); return a
    :class:`ParameterTuning`.  ``fmu_hash``: the FMUs shipped to ``client`` (a controller FMU from outside
    among them, :func:`hoverfmu.cosim.studies.dask_runner.controller_files`)."""
    started = time.perf_counter()
    names = tuple(bounds)
    lows, highs = zip(*(map(float, bounds[name]) for name in names))
    options = scenario.to_dict()
    case = ParameterCost(options, names, float(z_target), fmu_hash)
    case.scenario(lows)  # the names and the lower corner are values the scenario takes: checked before any work
    failed = failure_cost(scenario.t_end, scenario.step)
    settings = dict(scenario=options, parameters={n: [lo, hi] for n, lo, hi in zip(names, lows, highs)},
                    z_target=float(z_target), popsize=budget.popsize, maxiter=budget.maxiter, stall=budget.stall,
                    seed=seed, fmu_hash=fmu_hash, algorithm=GeneticSearch.name, stall_tolerance=STALL_TOLERANCE)
    state = _load_checkpoint(checkpoint, settings)
    resumed_at = None if state is None else state.generation
    if state is None:
        state = _State(settings, BoundedGeneticSearch(budget.popsize, seed, (lows, highs)))
    evaluate = _Evaluator(client, case)
    bar = _generation_bar(budget.maxiter + 1, failed, progress, state)
    try:
        while not state.finished:
            _generation(state, evaluate, budget, failed, early_stop)
            _save_checkpoint(checkpoint, state)
            bar.after_generation(state)
    finally:
        bar.close()
    cost, best = state.best
    from hoverfmu.cosim.studies.sweep import canonical, run_task

    best_scenario = case.scenario(best)
    check = client.submit(run_task, canonical(best_scenario), fmu_hash, False, pure=False).result()["summary"]
    return ParameterTuning({**settings, "early_stop": early_stop}, dict(zip(names, best)), cost,
                           len(state.evaluations), state.generation, state.message, failed, list(state.evaluations),
                           list(state.history), check, time.perf_counter() - started, resumed_at)


def write_parameter_tuning(out, result):
    """best.json, history.csv, evaluations.csv and convergence.png into ``out`` (each atomically)."""
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hoverfmu.cosim.hover.results import save_figure, write_json, write_trace

    out, names = Path(out), list(result.values)
    write_trace(out / "evaluations.csv", ["generation", *names, "cost", "outcome", "simulated_share"],
                np.array(result.evaluations))
    write_trace(out / "history.csv", ["generation", "evaluations", "best_cost", *names, "completed_share",
                                      "stopped_share"], np.array(result.history))
    write_json(out / "best.json", {
        **result.values, "cost": result.cost,
        "cost_definition": f"sum over every communication step (both ends) of ({result.settings['z_target']:g} - z)^2, "
                           f"m^2; a run failing at t: F x (2 - t / t_end), F = {result.failure_cost:.6g}",
        "outcome_codes": dict(enumerate(OUTCOMES)), "settings": result.settings, "evaluations": result.nfev,
        "generations": result.nit, "message": result.message, "check": result.check,
        "wall_time_s": result.wall_time_s, "resumed_at_generation": result.resumed_at})
    history = np.array(result.history)
    figure, axis = plt.subplots(figsize=(7, 3.5))
    axis.plot(history[:, 0], history[:, 2], marker=".")
    axis.set(yscale="log", xlabel="generation (0 = initial population)", ylabel="best cost [m^2]",
             title=f"tune {', '.join(names)}")
    axis.grid(alpha=0.3)
    figure.tight_layout()
    save_figure(figure, out / "convergence.png")
